"""ROS-side plumbing shared by every node: parameters, the airframe, QoS, bad input, executor, main.

Parameters: a node declares its own parameters with defaults read from its section of the shipped
config files (``config/control.yaml`` etc.), so the files are the one source of truth;
``--params-file`` and ``-p`` override them as usual. The airframe is read as a whole from one
airframe file (:func:`declare_airframe`).
"""
from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Mapping, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from hexrotor_control.model.airframe import KEYS as AIRFRAME_KEYS
from hexrotor_control.model.airframe import PREFIX, Airframe, airframe_from_params
from hexrotor_control.model.params import config_dir, default_airframe_path, read_params_file
from hexrotor_control.nodes.convert import InvalidMessage

T = TypeVar("T")
REJECT_LOG_PERIOD = 1.0  # s: at most one rejection warning a second per input and node

# High-rate streams (odom, force_cmd, torque_cmd, rotor_cmd): reliable, keep-last 5, volatile.
# Reliable (not the sensor-data best effort) so the lockstep simulation never loses a sample;
# a best-effort subscriber (e.g. a plotting tool) is still compatible with these publishers.
STREAM_QOS = QoSProfile(depth=5, history=QoSHistoryPolicy.KEEP_LAST,
                        reliability=QoSReliabilityPolicy.RELIABLE,
                        durability=QoSDurabilityPolicy.VOLATILE)
# The simulator's recorded outputs, and recorders' subscriptions: the same, with a deep
# history, so a slow recorder (a demo, a test, a bag) catches up instead of losing samples —
# reliable keep-last only retransmits what the writer (and reader) history still holds. The
# controllers subscribe with STREAM_QOS: for them the newest sample is what matters.
RECORDED_STREAM_QOS = QoSProfile(depth=1000, history=QoSHistoryPolicy.KEEP_LAST,
                                 reliability=QoSReliabilityPolicy.RELIABLE,
                                 durability=QoSDurabilityPolicy.VOLATILE)
# Setpoints: reliable + transient-local, so a setpoint published before the node starts (or
# once from the command line) is still delivered.
SETPOINT_QOS = QoSProfile(depth=1, history=QoSHistoryPolicy.KEEP_LAST,
                          reliability=QoSReliabilityPolicy.RELIABLE,
                          durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# Status streams: reliable, volatile.
STATUS_QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE)


def config_defaults(file_name: str, node_name: str) -> dict[str, Any]:
    """Flattened parameters of ``config/<file_name>`` that apply to ``node_name``."""
    return read_params_file(config_dir() / file_name, node_name)


def declare_from_defaults(node: Node, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Declare each default as a parameter and return the values in force.

    Dynamic typing lets a user's file say ``[0, 0, 0]`` where the default is ``[0.0, 0.0, 0.0]``;
    the core validates the values (and names the bad one) when it builds its objects.
    """
    descriptor = ParameterDescriptor(dynamic_typing=True)
    return {name: node.declare_parameter(name, default, descriptor).value
            for name, default in defaults.items()}


def declare_airframe(node: Node) -> Airframe:
    """Declare ``airframe.*`` and build the Airframe from exactly one airframe file's values.

    The node's ``airframe.*`` parameters (from ``--params-file`` / ``-p``) are taken as a whole:
    a missing required key is an error naming it — the default airframe is never layered under
    them. With no ``airframe.*`` parameter at all the node flies the default airframe file
    (``config/airframes/paper_hexrotor.yaml``), read by the same loader the tools use; its values
    are then set on the node, so ``ros2 param get`` shows what is flown.
    """
    descriptor = ParameterDescriptor(dynamic_typing=True)
    names = [PREFIX + key for key in AIRFRAME_KEYS]
    given = {name: node.declare_parameter(name, None, descriptor).value for name in names}
    given = {name: value for name, value in given.items() if value is not None}
    if given:
        return airframe_from_params(given)
    defaults = {k: v for k, v in read_params_file(default_airframe_path()).items() if k.startswith(PREFIX)}
    airframe = airframe_from_params(defaults)
    node.set_parameters([Parameter(name, value=value) for name, value in defaults.items() if name in names])
    return airframe


def parse_or_reject(node: Node, parse: Callable[[], T], what: str, consequence: str) -> T | None:
    """``parse()``, or — for a message it refuses (:class:`InvalidMessage`) — a warning
    ``"<what> rejected: <reason>; <consequence>"`` (at most one a second per ``what`` and node) and None.
    Every node treats bad input this way: nothing crashes, the last good input is kept."""
    try:
        return parse()
    except InvalidMessage as exc:
        last = node.__dict__.setdefault("_rejection_logged_at", {})
        now = time.monotonic()
        if now - last.get(what, -math.inf) >= REJECT_LOG_PERIOD:
            last[what] = now
            node.get_logger().warning(f"{what} rejected: {exc}; {consequence}")
        return None


def make_executor(context: Any) -> Any:
    """The executor every node and tool spins: EventsExecutor (lower latency and CPU per message than
    SingleThreadedExecutor, docs/architecture.md), spun with ``spin_once`` (see :func:`node_main`)."""
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)


def node_main(node_factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run one node until Ctrl-C/SIGTERM (or the node shuts its context); exit status 0.

    Bad configuration (ValueError/OSError while building the node) -> one line on stderr, 2.
    Spins :func:`make_executor`'s EventsExecutor with a ``spin_once`` loop: in the Jazzy rclpy wheels
    (7.1.6) ``EventsExecutor.spin()`` runs no timers and ignores SIGINT/SIGTERM (it busy-loops at 100 % CPU). The signals are handled
    here, not by rclpy's handler, so the loop ends between callbacks and the node is destroyed
    before the context: no callback ever runs against a shut-down context.
    """
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    status = 0
    try:
        node = node_factory()
        executor = make_executor(node.context)
        executor.add_node(node)
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (ValueError, OSError) as exc:  # bad configuration: say so, no traceback
        name = node.get_name() if node is not None else os.path.basename((args or sys.argv or ["node"])[0])
        print(f"{name}: {exc}", file=sys.stderr)
        status = 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return status


def set_parameters_result(successful: bool, reason: str = "") -> SetParametersResult:
    return SetParametersResult(successful=successful, reason=reason)

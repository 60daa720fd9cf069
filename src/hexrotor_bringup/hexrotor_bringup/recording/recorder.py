"""The session recorder: an rclpy node writing a vehicle's topics to a rosbag2 MCAP bag.

Subscriptions are raw (CDR bytes straight to the file, never deserialized). The vehicle's known
topics (:data:`KNOWN_TOPICS`) are subscribed at start with their types, so nothing is lost
waiting for discovery; every other topic under the namespace is subscribed when the graph shows
it (checked every :data:`DISCOVERY_PERIOD`). QoS follows what the publishers offer, from the
project's profiles (``hexrotor_control.nodes.common``): setpoints reliable + transient-local (a
setpoint published before the recorder started is still delivered), the rest reliable, volatile,
keep-last 1000 (``RECORDED_STREAM_QOS``). A topic enters the bag (an MCAP channel with the QoS its
publishers offer) with its first message. Log time = receive time on the system clock, as
``ros2 bag record`` without ``--use-sim-time``; the publish time is the same (the EventsExecutor
of these wheels gives no message info).

Once the namespace's nodes are discovered (or :data:`NODE_WAIT` s have passed), every node's
parameters are fetched through its ``list_parameters``/``get_parameters`` services and stored as
the attachment ``parameters.yaml`` (:mod:`.session_metadata`).
"""
from __future__ import annotations

import importlib
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import rclpy
from hexrotor_control.nodes.common import RECORDED_STREAM_QOS, SETPOINT_QOS, make_executor
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from hexrotor_bringup.node_set import NODE_NAMES
from hexrotor_bringup.recording import types
from hexrotor_bringup.recording.bag_writer import BagWriter, default_bag_dir
from hexrotor_bringup.recording.session_metadata import (
    AIRFRAME_ATTACHMENT,
    PARAMETERS_ATTACHMENT,
    parameters_yaml,
    resolve_airframe,
    session_custom_data,
)

# The vehicle's topics (relative to its namespace) and their types, as the nodes publish them.
KNOWN_TOPICS: dict[str, str] = {
    "odom": "nav_msgs/msg/Odometry",
    "rotor_cmd": "hexrotor_msgs/msg/RotorCommand",
    "rotor_state": "sensor_msgs/msg/JointState",
    "force_cmd": "geometry_msgs/msg/WrenchStamped",
    "torque_cmd": "geometry_msgs/msg/WrenchStamped",
    "allocation/status": "hexrotor_msgs/msg/AllocationStatus",
    "applied_wrench": "geometry_msgs/msg/WrenchStamped",
    "simulator/status": "diagnostic_msgs/msg/DiagnosticStatus",
    "setpoint/pose": "geometry_msgs/msg/PoseStamped",
    "setpoint/trajectory": "trajectory_msgs/msg/MultiDOFJointTrajectory",
}
LATCHED_TOPICS = frozenset({"setpoint/pose", "setpoint/trajectory"})  # published with SETPOINT_QOS
NOT_DISCOVERED = frozenset({"/rosout", "/parameter_events"})  # never picked up by discovery (name them to record)
NODE_NAME = "hexrotor_recorder"
DISCOVERY_PERIOD = 1.0  # s
NODE_WAIT = 15.0  # s: how long to wait for the node set before fetching whatever parameters are there
# s per node for its parameter services to be found and to answer (slow discovery, a busy node); the
# recording goes on meanwhile
PARAMETER_TIMEOUT = 20.0
FINAL_PARAMETER_WAIT = 3.0  # s: at stop, how long an unfinished parameter fetch may still take
SPIN_TIMEOUT = 0.05  # s


class RecordError(ValueError):
    """A bad recorder setting (namespace, topic name); the message names it."""


def normalize_namespace(namespace: str) -> str:
    """``namespace`` with one leading and no trailing slash; RecordError if ROS would refuse it."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    normalized = "/" + namespace.strip("/")
    try:
        validate_namespace(normalized)
    except InvalidNamespaceException as exc:
        raise RecordError(f"bad namespace {namespace!r}: {exc}") from None
    return normalized


def check_topic_names(namespace: str, topics: Sequence[str]) -> None:
    """RecordError naming the first topic argument that is not a valid ROS topic name."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    for topic in topics:
        try:
            validate_full_topic_name(full_topic_name(namespace, topic))
        except InvalidTopicNameException as exc:
            raise RecordError(f"bad topic name {topic!r}: {exc}") from None


def full_topic_name(namespace: str, name: str) -> str:
    """``name`` resolved in ``namespace`` (absolute names stay as they are)."""
    if name.startswith("/"):
        return name
    return f"{namespace.rstrip('/')}/{name}"


def recorded_qos(reliable: bool = True, transient_local: bool = False) -> QoSProfile:
    """The recorder's subscription QoS: ``RECORDED_STREAM_QOS`` (deep keep-last history), with the
    reliability and durability the publishers offer."""
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST, depth=RECORDED_STREAM_QOS.depth,
        reliability=RECORDED_STREAM_QOS.reliability if reliable else QoSReliabilityPolicy.BEST_EFFORT,
        durability=SETPOINT_QOS.durability if transient_local else RECORDED_STREAM_QOS.durability)


def known_topic_qos(relative_name: str) -> QoSProfile:
    return recorded_qos(transient_local=relative_name in LATCHED_TOPICS)


def adapted_qos(offered: Sequence[QoSProfile]) -> QoSProfile:
    """For a discovered topic: reliable unless a publisher is best effort; transient-local if every
    publisher is (as ``ros2 bag record`` adapts to its publishers)."""
    reliable = all(q.reliability != QoSReliabilityPolicy.BEST_EFFORT for q in offered)
    transient = bool(offered) and all(q.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return recorded_qos(reliable, transient)


def _qos_time(duration: Any) -> QosTime:
    return QosTime(*divmod(int(duration.nanoseconds), 1_000_000_000))


def bag_qos(profile: QoSProfile) -> Qos:
    """An rclpy QoS profile (as a publisher offers it) in rosbags' terms, for the bag's metadata."""
    return Qos(QosHistory(int(profile.history)), int(profile.depth), QosReliability(int(profile.reliability)),
               QosDurability(int(profile.durability)), _qos_time(profile.deadline), _qos_time(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), _qos_time(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def message_class(msgtype: str) -> type:
    """The Python class of ``pkg/msg/Type``."""
    package, kind, name = msgtype.split("/")
    if kind != "msg":
        raise ImportError(f"{msgtype} is not a message type")
    return getattr(importlib.import_module(f"{package}.msg"), name)


@dataclass
class _NodeFetch:
    name: str
    started: float
    list_client: Any
    get_client: Any
    future: Any = None
    names: list[str] = field(default_factory=list)
    values: dict[str, Any] | None = None
    failed: str = ""


class ParameterSnapshot:
    """Fetch every node's parameters in the namespace without blocking the recording loop.

    Waits until all of ``expected`` are in the graph (at most ``wait`` s), then asks each node
    present (services ready, list, get; ``PARAMETER_TIMEOUT`` each). :meth:`poll` drives it.
    """

    def __init__(self, node: Node, expected: Sequence[str], wait: float, log: Callable[[str], None]) -> None:
        self.node = node
        self.expected = tuple(expected)
        self.deadline = time.monotonic() + wait
        self.log = log
        self.fetches: dict[str, _NodeFetch] | None = None
        self.result: dict[str, dict[str, Any]] | None = None
        self.missing: list[str] = []

    @property
    def done(self) -> bool:
        return self.result is not None

    def _namespace_nodes(self) -> list[str]:
        ns = self.node.get_namespace()
        return sorted({name for name, node_ns in self.node.get_node_names_and_namespaces()
                       if node_ns == ns and name != self.node.get_name()})

    def start_fetching(self) -> None:
        if self.fetches is not None:
            return
        present = self._namespace_nodes()
        self.missing = [name for name in self.expected if name not in present]
        prefix = self.node.get_namespace().rstrip("/")
        now = time.monotonic()
        self.fetches = {name: _NodeFetch(name, now,
                                         self.node.create_client(ListParameters, f"{prefix}/{name}/list_parameters"),
                                         self.node.create_client(GetParameters, f"{prefix}/{name}/get_parameters"))
                        for name in present}

    def poll(self, check_graph: bool) -> None:
        """Advance the fetch; ``check_graph``: look at the graph for the expected nodes this time."""
        if self.done:
            return
        if self.fetches is None:
            if not check_graph:
                return
            present = self._namespace_nodes()
            if all(name in present for name in self.expected) or time.monotonic() >= self.deadline:
                self.start_fetching()
            else:
                return
        for fetch in self.fetches.values():
            if fetch.values is None and not fetch.failed:
                self._advance(fetch)
        if all(f.values is not None or f.failed for f in self.fetches.values()):
            self._finish()

    def _advance(self, fetch: _NodeFetch) -> None:
        if time.monotonic() - fetch.started > PARAMETER_TIMEOUT:
            fetch.failed = f"no answer from its parameter services within {PARAMETER_TIMEOUT:g} s"
            return
        if fetch.future is None:
            if fetch.list_client.service_is_ready() and fetch.get_client.service_is_ready():
                fetch.future = fetch.list_client.call_async(ListParameters.Request())
            return
        if not fetch.future.done():
            return
        response = fetch.future.result()
        if response is None:
            fetch.failed = "its parameter service call failed"
        elif isinstance(response, ListParameters.Response):
            fetch.names = list(response.result.names)
            fetch.future = fetch.get_client.call_async(GetParameters.Request(names=fetch.names))
        else:
            fetch.values = {name: parameter_value_to_python(value) for name, value in zip(fetch.names, response.values)}

    def _finish(self) -> None:
        assert self.fetches is not None
        for fetch in self.fetches.values():
            self.node.destroy_client(fetch.list_client)
            self.node.destroy_client(fetch.get_client)
        self.result = {f.name: f.values for f in self.fetches.values() if f.values is not None}
        failed = {f.name: f.failed for f in self.fetches.values() if f.failed}
        if failed:
            self.log("warning: parameters not fetched from " + "; ".join(f"{n} ({why})" for n, why in failed.items()))
        if self.missing:
            self.log(f"warning: {', '.join(self.missing)} not in {self.node.get_namespace()} after waiting: "
                     "recording anyway, without their parameters")


class RecorderNode(Node):
    """Subscribes, writes each message to the :class:`BagWriter`, discovers topics, snapshots parameters."""

    def __init__(self, writer: BagWriter, namespace: str, topics: Sequence[str] | None = None,
                 expected_nodes: Sequence[str] = NODE_NAMES, node_wait: float = NODE_WAIT,
                 log: Callable[[str], None] = print, context: Any = None) -> None:
        super().__init__(NODE_NAME, namespace=namespace, context=context)
        self.writer = writer
        self.log = log
        ns = self.get_namespace()
        self.wanted = {full_topic_name(ns, t) for t in topics} if topics else None
        self._subscribed: dict[str, str] = {}  # full topic name -> type
        self._channels: dict[tuple[str, str], int] = {}
        self._discovered_at = -float("inf")
        self.snapshot = ParameterSnapshot(self, expected_nodes, node_wait, log)
        self.parameters_stored = False
        for relative, msgtype in KNOWN_TOPICS.items():
            name = full_topic_name(ns, relative)
            if self.wanted is None or name in self.wanted:
                self._subscribe(name, msgtype, known_topic_qos(relative))

    @property
    def subscribed(self) -> dict[str, str]:
        return dict(self._subscribed)

    def _subscribe(self, name: str, msgtype: str, qos: QoSProfile) -> bool:
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            self.log(f"warning: not recording {name}: cannot import {msgtype} ({exc})")
            self._subscribed[name] = msgtype  # do not try again
            return False
        if not types.is_known(msgtype):
            self.log(f"warning: not recording {name}: no message definition for {msgtype}")
            self._subscribed[name] = msgtype
            return False
        self.create_subscription(cls, name, lambda data, key=(name, msgtype): self._on_message(key, data), qos, raw=True)
        self._subscribed[name] = msgtype
        return True

    def _on_message(self, key: tuple[str, str], data: bytes) -> None:
        received = time.time_ns()
        channel = self._channels.get(key)
        if channel is None:
            name, msgtype = key
            offered = [bag_qos(info.qos_profile) for info in self.get_publishers_info_by_topic(name)]
            channel = self._channels[key] = self.writer.add_topic(name, msgtype, offered)
            self.log(f"recording {name} [{msgtype}]")
        self.writer.write(channel, received, data)

    def discover(self) -> None:
        """Subscribe to the topics under the namespace (or the named ones) that the graph now shows."""
        ns = self.get_namespace().rstrip("/") + "/"
        for name, type_names in self.get_topic_names_and_types():
            if name in self._subscribed:
                continue
            if self.wanted is not None:
                if name not in self.wanted:
                    continue
            elif not name.startswith(ns) or name in NOT_DISCOVERED:
                continue
            if len(type_names) > 1:
                self.log(f"warning: {name} has several types ({', '.join(type_names)}); recording {type_names[0]}")
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(name)]
            if offered:  # subscribe once a publisher is known, with QoS matching it
                self._subscribe(name, type_names[0], adapted_qos(offered))

    def tick(self) -> None:
        """Called by the loop between callbacks: file housekeeping, discovery, the parameter snapshot."""
        self.writer.tick()
        now = time.monotonic()
        check_graph = now - self._discovered_at >= DISCOVERY_PERIOD
        if check_graph:
            self._discovered_at = now
            self.discover()
        self.snapshot.poll(check_graph)
        if self.snapshot.done and not self.parameters_stored:
            self.store_parameters()

    def store_parameters(self) -> None:
        self.parameters_stored = True
        result = self.snapshot.result or {}
        if not result:
            self.log(f"warning: no node parameters found in {self.get_namespace()}: the bag has no parameters.yaml")
            return
        self.writer.attach(PARAMETERS_ATTACHMENT, parameters_yaml(result))
        self.log(f"stored the parameters of {len(result)} node(s) in {PARAMETERS_ATTACHMENT}: {', '.join(sorted(result))}")


@dataclass
class RecordOptions:
    out_dir: Path | None = None  # default: rosbag2_YYYY_MM_DD-HH_MM_SS in the cwd
    namespace: str = "/hexrotor"
    airframe: str | None = None  # a name in config/airframes or a file
    duration: float | None = None  # s of wall time; None = until SIGINT/SIGTERM
    topics: list[str] | None = None  # None = the vehicle's topics + discovery under the namespace
    node_wait: float = NODE_WAIT
    command_line: str | None = None  # stored as hexrotor.command_line (default: this process's)


def _print(line: str) -> None:
    stream = sys.stderr if line.startswith("warning:") else sys.stdout
    print(line, file=stream, flush=True)


def run_recorder(options: RecordOptions, stop: threading.Event | None = None,
                 log: Callable[[str], None] = _print) -> int:
    """Record until SIGINT/SIGTERM (handled here: the file is finished cleanly), ``stop`` is set, or
    ``options.duration`` has passed; then print a summary. Returns 0.

    Raises FileExistsError for an existing output directory, FileNotFoundError for an unknown airframe,
    RecordError for a bad namespace or topic name: all before anything is created.
    """
    stop = stop or threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        namespace = normalize_namespace(options.namespace)
        check_topic_names(namespace, options.topics or [])
        airframe_file = resolve_airframe(options.airframe) if options.airframe else None
        out_dir = Path(options.out_dir) if options.out_dir else default_bag_dir()
        command_line = options.command_line or shlex.join(["hexrotor", *sys.argv[1:]])
        custom = session_custom_data(namespace, options.airframe, command_line)
        if out_dir.exists():
            raise FileExistsError(f"{out_dir} exists already; not overwriting it (choose another -o)")
        context = rclpy.context.Context()
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        writer = BagWriter(out_dir, custom)
        node = None
        try:
            if airframe_file is not None:
                writer.attach(AIRFRAME_ATTACHMENT, airframe_file.read_bytes())
            node = RecorderNode(writer, namespace, options.topics, node_wait=options.node_wait, log=log,
                                context=context)
            _spin(node, context, stop, options.duration)
        finally:
            if node is not None:
                node.destroy_node()
            writer.close()
            context.try_shutdown()
        _print_summary(writer, log)
        return 0
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _spin(node: RecorderNode, context: Any, stop: threading.Event, duration: float | None) -> None:
    executor = make_executor(context)
    executor.add_node(node)
    if node.wanted is None:
        node.log(f"recording to {node.writer.path}: the {len(node.subscribed)} vehicle topics of {node.get_namespace()}"
                 " and any other topic under it once discovered")
    else:
        node.log(f"recording to {node.writer.path}: {', '.join(sorted(node.wanted))}")
    started = time.monotonic()
    try:
        while not stop.is_set() and context.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
            node.tick()
            if duration is not None and time.monotonic() - started >= duration:
                break
        if not node.parameters_stored:  # stopped early: give the parameter fetch a last chance
            node.snapshot.start_fetching()
            until = time.monotonic() + FINAL_PARAMETER_WAIT
            while not node.snapshot.done and time.monotonic() < until and context.ok():
                executor.spin_once(timeout_sec=SPIN_TIMEOUT)
                node.snapshot.poll(check_graph=False)
            if node.snapshot.done:
                node.store_parameters()
    finally:
        executor.shutdown()


def _print_summary(writer: BagWriter, log: Callable[[str], None]) -> None:
    start, end = writer.start_ns, writer.end_ns
    span = (end - start) * 1e-9 if start is not None else 0.0
    log(f"bag {writer.path}: {writer.message_count} messages on {len(writer.topics)} topics over {span:.1f} s")
    for topic in sorted(writer.topics, key=lambda t: t.name):
        log(f"  {topic.name} [{topic.type}]: {topic.count}")


def recorder_command(out_dir: str | Path, namespace: str, airframe: str | None = None,
                     topics: Sequence[str] | None = None, duration: float | None = None,
                     command_line: str | None = None) -> list[str]:
    """The argv of ``hexrotor record`` (run with this interpreter) for these settings."""
    argv = [sys.executable, "-m", "hexrotor_bringup.cli.main", "record", "-o", str(out_dir), "--namespace", namespace]
    if airframe:
        argv += ["--airframe", str(airframe)]
    if duration is not None:
        argv += ["--duration", f"{duration:g}"]
    if command_line:
        argv += ["--command-line", command_line]
    return [*argv, *(topics or [])]


def start_recorder_process(out_dir: str | Path, namespace: str, airframe: str | None = None,
                           topics: Sequence[str] | None = None, duration: float | None = None,
                           command_line: str | None = None, **popen_kwargs: Any) -> subprocess.Popen:
    """Start ``hexrotor record`` as a child process (its own session unless ``start_new_session`` is
    given). Stop it with SIGINT or SIGTERM: it finishes the bag and exits 0. ``popen_kwargs`` go to
    :class:`subprocess.Popen` (e.g. ``stdout=``)."""
    popen_kwargs.setdefault("start_new_session", True)
    env = dict(popen_kwargs.pop("env", None) or os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return subprocess.Popen(recorder_command(out_dir, namespace, airframe, topics, duration, command_line),
                            env=env, **popen_kwargs)

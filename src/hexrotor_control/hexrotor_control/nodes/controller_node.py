"""What both controller nodes share: setpoints, trajectories, odometry watchdog, live parameters.

:class:`ControllerNode` is the shared node body of ``position_controller`` and
``attitude_controller`` (each keeps only its own publisher, controller and gains): parameters
from ``config/control.yaml`` (live changes validated, refused with the reason, accepted ones
rebuilt), the three subscriptions, bad-input rejection, the staleness timer, and one output per
odometry, stamped with the odometry's stamp (a republished stamp gets the same output again).
The logic without rclpy is in ``control/``: :class:`~hexrotor_control.control.setpoints.SetpointTracker`
(setpoints and trajectories as a reference at an odometry stamp),
:class:`~hexrotor_control.control.setpoints.AttitudeShaper` (step or slew) and
:class:`~hexrotor_control.control.watchdog.ArrivalWatchdog`.

Controller time is the odometry stamp (seconds); the node clock (``use_sim_time``) is only used
for a zero-stamped trajectory that arrives before any odometry.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping

import numpy as np
import rclpy.clock
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexrotor_control.control.parameters import ODOM_TIMEOUT_DEFAULT, check_parameter
from hexrotor_control.control.setpoints import Reference, SetpointTracker
from hexrotor_control.control.watchdog import ArrivalWatchdog, steady_now
from hexrotor_control.model.geometry import reference_plane_normal
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.common import (
    SETPOINT_QOS,
    STREAM_QOS,
    config_defaults,
    declare_airframe,
    declare_from_defaults,
    parse_or_reject,
    set_parameters_result,
)
from hexrotor_control.nodes.convert import (
    odom_from_msg,
    pose_setpoint_from_msg,
    quaternion,
    stamp_ns,
    trajectory_from_msg,
)

DEFAULT_NAMESPACE = "/hexrotor"
KEEPING_SETPOINT = "keeping the last good setpoint"
WATCHDOG_PERIOD = 0.05  # s (20 Hz, steady clock)


# ---------------------------------------------------------------- the shared node body (rclpy)
Apply = Callable[[], None]


class ControllerNode(Node):
    """Base of both controller nodes. A subclass creates its controller, then calls
    :meth:`start`, and implements :meth:`configure` (params -> apply, ValueError if bad),
    :meth:`control` (one odometry -> WrenchStamped) and optionally :meth:`on_stale`."""

    uses_attitude = True  # warn about a normalised setpoint quaternion

    def __init__(self, node_name: str, output_topic: str, extra_defaults: Mapping[str, Any], **kwargs: Any) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(node_name, **kwargs)
        defaults = {"odom_timeout": ODOM_TIMEOUT_DEFAULT, **extra_defaults}
        defaults.update(config_defaults("control.yaml", node_name))  # the file wins over code defaults
        self.parameters = declare_from_defaults(self, defaults)
        for name, value in self.parameters.items():
            check_parameter(name, value)  # a bad file or -p value: ValueError, node_main says which
        self.airframe = declare_airframe(self)
        self.tracker = SetpointTracker(reference_plane_normal(self.airframe))
        self.watchdog = ArrivalWatchdog({"odometry": self.parameters["odom_timeout"]})
        self.output = self.create_publisher(WrenchStamped, output_topic, STREAM_QOS)
        self._steady = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        self._pending: Apply | None = None
        self._last_answer: tuple[int, VehicleState, WrenchStamped] | None = None  # stamp, odometry, output

    # -- subclass interface
    def configure(self, params: Mapping[str, Any]) -> Apply:  # pragma: no cover - abstract
        raise NotImplementedError

    def control(self, stamp: int, t: float, state: VehicleState, reference: Reference) -> WrenchStamped:
        raise NotImplementedError  # pragma: no cover - abstract

    def on_stale(self) -> None:
        """Odometry went stale (outputs stopped)."""

    # -- wiring
    def start(self) -> None:
        """Apply the declared parameters, subscribe the inputs, start the watchdog, take changes."""
        self.configure(self.parameters)()
        self.create_subscription(Odometry, "odom", self._on_odom, STREAM_QOS)
        self.create_subscription(PoseStamped, "setpoint/pose", self._on_pose, SETPOINT_QOS)
        self.create_subscription(MultiDOFJointTrajectory, "setpoint/trajectory", self._on_trajectory, SETPOINT_QOS)
        self.create_timer(WATCHDOG_PERIOD, self._on_watchdog, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.get_logger().info(f"{self.get_name()} running for airframe {self.airframe.name!r}: odom -> "
                               f"{self.output.topic_name}")

    # -- inputs
    def _on_odom(self, msg: Odometry) -> None:
        parsed = parse_or_reject(self, lambda: odom_from_msg(msg), "odom", "no output for it")
        if parsed is None:
            return
        stamp, state = parsed
        if self.watchdog.feed("odometry", steady_now()):
            self.get_logger().info("odom fresh again: output resumed")
        last = self._last_answer
        if last is not None and last[0] == stamp and _same_state(last[1], state):
            self.output.publish(last[2])  # a republished sample (lockstep): the same answer, no new state
            return
        self.tracker.odometry(stamp, state)
        reference = self.tracker.sample(stamp)
        try:
            out = self.control(stamp, stamp * 1e-9, state, reference)
            _check_finite(out)
        except ValueError as exc:
            self.get_logger().warning(f"no output for odom at {stamp * 1e-9:.3f} s: {exc}", throttle_duration_sec=1.0)
            return
        self._last_answer = (stamp, state, out)
        self.output.publish(out)

    def _on_pose(self, msg: PoseStamped) -> None:
        setpoint = parse_or_reject(self, lambda: pose_setpoint_from_msg(msg), "setpoint/pose", KEEPING_SETPOINT)
        if setpoint is None:
            return
        if setpoint.normalised and self.uses_attitude:
            norm = float(np.linalg.norm(quaternion(msg.pose.orientation)))
            self.get_logger().warning(f"setpoint/pose orientation is not a unit quaternion (norm {norm:.6g}): "
                                      "normalised", throttle_duration_sec=1.0)
        self.tracker.set_pose(setpoint.position, setpoint.attitude)

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        points = parse_or_reject(self, lambda: trajectory_from_msg(msg), "setpoint/trajectory", KEEPING_SETPOINT)
        if points is None:
            return
        self.tracker.set_trajectory(points, stamp_ns(msg.header.stamp), self.get_clock().now().nanoseconds)

    def _on_watchdog(self) -> None:
        if self.watchdog.check(steady_now()):
            timeout = self.watchdog.timeouts["odometry"]
            self.get_logger().warning(f"odom stale (none for {timeout:g} s): output stopped")
            self.on_stale()

    # -- live parameters
    def _on_set_parameters(self, parameters: list) -> Any:
        merged = {name: self.get_parameter(name).value for name in self.parameters}
        try:
            for p in parameters:
                if p.name.startswith("airframe."):
                    raise ValueError(f"{p.name}: the airframe is read at start-up (restart the node to change it)")
                check_parameter(p.name, p.value)
                if p.name in merged:
                    merged[p.name] = p.value
            apply_own = self._configure_base(merged)
            apply_node = self.configure(merged)
        except ValueError as exc:
            return set_parameters_result(False, str(exc))

        def apply() -> None:
            apply_own()
            apply_node()
            self.parameters.update(merged)

        self._pending = apply
        return set_parameters_result(True)

    def _on_parameters_set(self, parameters: list) -> None:
        pending, self._pending = self._pending, None
        if pending is not None:
            pending()

    def _configure_base(self, params: Mapping[str, Any]) -> Apply:
        timeout = check_parameter("odom_timeout", params["odom_timeout"])
        return lambda: self.watchdog.timeouts.update(odometry=timeout)


def _same_state(a: VehicleState, b: VehicleState) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("position", "velocity", "attitude",
                                                                       "angular_velocity"))


def _check_finite(msg: WrenchStamped) -> None:
    w = msg.wrench
    values = (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)
    if not all(math.isfinite(v) for v in values):
        raise ValueError("the controller output is not finite")


"""What both controller nodes share: setpoints, trajectories, odometry watchdog, live parameters.

One implementation for ``position_controller`` and ``attitude_controller`` (each node keeps only
its own publisher, controller and gains):

* :class:`SetpointTracker` (no rclpy): the latest ``setpoint/pose`` or ``setpoint/trajectory``
  turned into a 6-DOF :class:`Reference` at a given odometry stamp. Before any setpoint it holds
  the position of the first odometry and the level attitude at that odometry's yaw. An all-zero
  setpoint quaternion means "level, current yaw", resolved once when the setpoint arrives (or at
  the first odometry if it arrives earlier). Trajectory point i applies from
  ``header.stamp + time_from_start_i`` (a zero stamp: the time of receipt, i.e. the latest
  odometry stamp) until the next point; the last point is held. Until its first point is due the
  previous reference stays. The newest setpoint (pose or trajectory) wins.
* :class:`AttitudeShaper` (no rclpy): ``reference.mode`` ``step`` (the raw setpoint, as in the
  paper) or ``slew`` (the setpoint flown as a feasibility-aware slew with Sec. VII feed-forward,
  :class:`~hexrotor_control.attitude_reference.AttitudeSlew`). Trajectory points are used as they
  are in both modes (they carry their own rate and acceleration feed-forward).
* :class:`ArrivalWatchdog` (no rclpy): odometry staleness by arrival time on a steady clock.
* :class:`ControllerNode` (rclpy): the shared node body — parameters from ``config/control.yaml``
  (live changes validated, refused with the reason, accepted ones rebuilt), the three
  subscriptions, bad-input rejection with throttled warnings, the staleness timer and one output
  per odometry, stamped with the odometry's stamp.

Controller time is the odometry stamp (seconds); the node clock (``use_sim_time``) is only used
for a zero-stamped trajectory that arrives before any odometry.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import rclpy.clock
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexrotor_control.attitude_reference import AttitudeSlew, SlewLimits
from hexrotor_control.control import (PARAMETER_NAMES, AttitudeReference, PositionReference, VehicleState,
                                      validate_gain)
from hexrotor_control.frames import level_attitude, level_yaw, reference_plane_normal
from hexrotor_control.ros_common import (SETPOINT_QOS, STREAM_QOS, config_defaults, declare_airframe,
                                         declare_from_defaults, set_parameters_result)
from hexrotor_control.ros_convert import (InvalidMessage, odom_from_msg, pose_setpoint_from_msg, quaternion,
                                          stamp_ns, trajectory_from_msg)

DEFAULT_NAMESPACE = "/hexrotor"
ODOM_TIMEOUT_DEFAULT = 0.5  # s
WATCHDOG_PERIOD = 0.05  # s (20 Hz, steady clock)
REFERENCE_MODES = ("step", "slew")

HOLD, POSE, TRAJECTORY = "hold", "pose", "trajectory"  # Reference.kind


# ---------------------------------------------------------------- parameters (no rclpy)
def check_parameter(name: str, value: Any) -> Any:
    """Validate one controller-node parameter; ValueError with the reason. Unknown names pass."""
    if name in PARAMETER_NAMES:
        return validate_gain(name, value)
    if name == "odom_timeout":
        if isinstance(value, (bool, str)) or not isinstance(value, (int, float)):
            raise ValueError(f"odom_timeout: expected a number of seconds, got {value!r}")
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"odom_timeout: must be finite and > 0 s, got {value!r}")
        return float(value)
    if name == "reference.mode":
        if value not in REFERENCE_MODES:
            raise ValueError(f"reference.mode: expected one of {', '.join(REFERENCE_MODES)}, got {value!r}")
        return value
    return value


def reference_mode(params: Mapping[str, Any]) -> str:
    """The attitude reference mode, ``reference.mode``: ``slew`` (default) or ``step``."""
    return check_parameter("reference.mode", params.get("reference.mode", "slew"))


# ---------------------------------------------------------------- setpoints (no rclpy)
@dataclass(frozen=True)
class Reference:
    """A 6-DOF reference at one instant; ``kind``: hold, pose or trajectory (where it came from)."""

    kind: str
    position: PositionReference
    attitude: AttitudeReference


class SetpointTracker:
    """The latest setpoint as references at odometry stamps (integer ns). See the module text."""

    def __init__(self, normal: np.ndarray | None = None) -> None:
        self._normal = normal  # reference plane normal (body axes); None: (1,1,1)/sqrt 3
        self._state: VehicleState | None = None
        self._last_ns: int | None = None
        self._setpoint: Reference | None = None  # hold or pose
        self._times: list[int] = []  # trajectory point times, ns (empty: no trajectory)
        self._points: list[Reference] = []
        self._unresolved = False  # something arrived before odometry with a zero quaternion
        self.revision = 0  # incremented for every accepted setpoint (tests, diagnostics)

    @property
    def started(self) -> bool:
        """An odometry has been seen (references exist)."""
        return self._state is not None

    @property
    def last_stamp_ns(self) -> int | None:
        return self._last_ns

    def level_here(self) -> np.ndarray:
        """Level attitude at the yaw of the latest odometry."""
        assert self._state is not None
        return level_attitude(level_yaw(self._state.attitude, self._normal), self._normal)

    def _attitude(self, q: np.ndarray | None) -> np.ndarray | None:
        if q is not None:
            return np.asarray(q, dtype=float)
        if self._state is None:
            self._unresolved = True
            return None
        return self.level_here()

    def odometry(self, stamp_ns: int, state: VehicleState) -> None:
        first = self._state is None
        self._state, self._last_ns = state, int(stamp_ns)
        if not first:
            return
        if self._setpoint is None:
            self._setpoint = Reference(HOLD, PositionReference(position=np.array(state.position, dtype=float)),
                                       AttitudeReference(attitude=self.level_here()))
        if self._unresolved:  # zero quaternions that arrived before any odometry
            self._setpoint = _with_attitude(self._setpoint, self.level_here())
            self._points = [_with_attitude(p, self.level_here()) for p in self._points]
            self._unresolved = False

    def set_pose(self, position: np.ndarray, attitude: np.ndarray | None) -> None:
        """A pose setpoint (attitude None = level, current yaw); replaces any trajectory."""
        q = self._attitude(attitude)
        self._setpoint = Reference(POSE, PositionReference(position=np.array(position, dtype=float)),
                                   AttitudeReference(attitude=q) if q is not None else _UNRESOLVED)
        self._times, self._points = [], []
        self.revision += 1

    def set_trajectory(self, points: Sequence[Any], header_ns: int, receipt_ns: int) -> None:
        """Trajectory points (:class:`~hexrotor_control.ros_convert.TrajectoryPoint`).

        Start: ``header_ns``; zero means the time of receipt — the latest odometry stamp, or
        ``receipt_ns`` (the node clock) before any odometry. Until the first point is due, the
        reference in force at receipt (a pose, the hold, or the previous trajectory's point) stays.
        """
        start = int(header_ns) if header_ns else (self._last_ns if self._last_ns is not None else int(receipt_ns))
        if self._last_ns is not None:  # until the new one is due, the reference in force now stays
            self._setpoint = self.sample(self._last_ns)
        self._times = [start + int(p.time_from_start_ns) for p in points]
        self._points = []
        for p in points:
            q = self._attitude(p.attitude)
            self._points.append(Reference(
                TRAJECTORY,
                PositionReference(position=np.array(p.position, float), velocity=np.array(p.velocity, float),
                                  acceleration=np.array(p.acceleration, float)),
                AttitudeReference(attitude=q, angular_velocity=np.array(p.body_rate, float),
                                  angular_acceleration=np.array(p.body_acceleration, float))
                if q is not None else _UNRESOLVED))
        self.revision += 1

    def sample(self, stamp_ns: int) -> Reference | None:
        """The reference at ``stamp_ns``; None before the first odometry."""
        if self._state is None:
            return None
        if self._times and stamp_ns >= self._times[0]:
            return self._points[bisect.bisect_right(self._times, stamp_ns) - 1]
        return self._setpoint


_UNRESOLVED = AttitudeReference(attitude=np.array([0.0, 0.0, 0.0, 1.0]))  # placeholder until odometry


def _with_attitude(reference: Reference, q: np.ndarray) -> Reference:
    if reference.attitude is not _UNRESOLVED:
        return reference
    return Reference(reference.kind, reference.position, AttitudeReference(attitude=q))


class AttitudeShaper:
    """``step``: the tracker's attitude reference as it is. ``slew``: pose/hold targets flown as an
    :class:`AttitudeSlew` that starts from the measured attitude and rate at the first sample (and
    after a switch to slew), and from the last trajectory point when a trajectory is left."""

    def __init__(self, mode: str = "slew", limits: SlewLimits | None = None) -> None:
        self.mode = check_parameter("reference.mode", mode)
        self._limits = SlewLimits(enabled=True, max_rate=(limits or SlewLimits()).max_rate,
                                  max_acceleration=(limits or SlewLimits()).max_acceleration)
        self._slew = AttitudeSlew(self._limits)
        self._started = False
        self._last_t: float | None = None
        self._last_trajectory: AttitudeReference | None = None

    def configure(self, mode: str, limits: SlewLimits) -> None:
        limits = SlewLimits(enabled=True, max_rate=limits.max_rate, max_acceleration=limits.max_acceleration)
        if mode != self.mode:
            self.mode = mode
            self.restart()  # a new slew starts from the measured state
        if limits != self._limits:
            self._limits = limits
            if self._started and self._last_t is not None:
                self._slew.set_limits(self._last_t, limits)
            else:
                self._slew = AttitudeSlew(limits)

    def restart(self) -> None:
        """The next slew sample starts again from the measured attitude and rate (e.g. after a gap)."""
        self._started = False
        self._last_trajectory = None

    def sample(self, t: float, state: VehicleState, reference: Reference) -> AttitudeReference:
        self._last_t = t
        if self.mode == "step":
            return reference.attitude
        if reference.kind == TRAJECTORY:
            self._last_trajectory = reference.attitude
            return reference.attitude
        if not self._started:
            self._slew.reset(t, state.attitude, state.angular_velocity)
            self._started = True
        elif self._last_trajectory is not None:
            self._slew.reset(t, self._last_trajectory.attitude, self._last_trajectory.angular_velocity)
        self._last_trajectory = None
        self._slew.set_target(t, reference.attitude.attitude)
        return self._slew.sample(t)


# ---------------------------------------------------------------- staleness (no rclpy)
class ArrivalWatchdog:
    """Odometry staleness by arrival time (steady clock, seconds). Not stale before the first one."""

    def __init__(self, timeout: float) -> None:
        self.timeout = float(timeout)
        self._last: float | None = None
        self.stale = False

    def feed(self, now: float) -> bool:
        """A good odometry arrived; True if this ends a stale period."""
        self._last = now
        resumed, self.stale = self.stale, False
        return resumed

    def check(self, now: float) -> bool:
        """True exactly once, when the last arrival becomes older than the timeout."""
        if self.stale or self._last is None or now - self._last <= self.timeout:
            return False
        self.stale = True
        return True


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
        self.watchdog = ArrivalWatchdog(self.parameters["odom_timeout"])
        self.output = self.create_publisher(WrenchStamped, output_topic, STREAM_QOS)
        self._steady = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        self._pending: Apply | None = None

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

    def _now_steady(self) -> float:
        return self._steady.now().nanoseconds * 1e-9

    # -- inputs
    def _on_odom(self, msg: Odometry) -> None:
        try:
            stamp, state = odom_from_msg(msg)
        except InvalidMessage as exc:
            self.get_logger().warning(f"odom rejected: {exc}; no output for it", throttle_duration_sec=1.0)
            return
        if self.watchdog.feed(self._now_steady()):
            self.get_logger().info("odom fresh again: output resumed")
        self.tracker.odometry(stamp, state)
        reference = self.tracker.sample(stamp)
        try:
            out = self.control(stamp, stamp * 1e-9, state, reference)
            _check_finite(out)
        except ValueError as exc:
            self.get_logger().warning(f"no output for odom at {stamp * 1e-9:.3f} s: {exc}", throttle_duration_sec=1.0)
            return
        self.output.publish(out)

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            setpoint = pose_setpoint_from_msg(msg)
        except InvalidMessage as exc:
            self.get_logger().warning(f"setpoint/pose rejected: {exc}; keeping the last good setpoint",
                                      throttle_duration_sec=1.0)
            return
        if setpoint.normalised and self.uses_attitude:
            norm = float(np.linalg.norm(quaternion(msg.pose.orientation)))
            self.get_logger().warning(f"setpoint/pose orientation is not a unit quaternion (norm {norm:.6g}): "
                                      "normalised", throttle_duration_sec=1.0)
        self.tracker.set_pose(setpoint.position, setpoint.attitude)

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            points = trajectory_from_msg(msg)
        except InvalidMessage as exc:
            self.get_logger().warning(f"setpoint/trajectory rejected: {exc}; keeping the last good setpoint",
                                      throttle_duration_sec=1.0)
            return
        self.tracker.set_trajectory(points, stamp_ns(msg.header.stamp), self.get_clock().now().nanoseconds)

    def _on_watchdog(self) -> None:
        if self.watchdog.check(self._now_steady()):
            self.get_logger().warning(f"odom stale (none for {self.watchdog.timeout:g} s): output stopped")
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
        return lambda: setattr(self.watchdog, "timeout", timeout)


def _check_finite(msg: WrenchStamped) -> None:
    w = msg.wrench
    values = (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)
    if not all(math.isfinite(v) for v in values):
        raise ValueError("the controller output is not finite")


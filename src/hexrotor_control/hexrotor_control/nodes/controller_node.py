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

Flight envelope: both nodes declare ``envelope.*`` (``config/envelope.yaml``, validated by
:func:`~hexrotor_control.control.envelope.envelope_from_params`, live changes too). A node that
flies positions (``uses_position``: the position controller) clamps a pose setpoint or a
trajectory point outside the fence into it, with a warning naming both positions (a clamped
trajectory point loses its feed-forward). A node that flies attitudes (``uses_attitude``) scales a
trajectory point's body-rate feed-forward above ``envelope.max_attitude_rate`` down to it, with a
warning; ``slew.max_rate`` may not exceed ``envelope.max_attitude_rate``.

Bounded work per message: ``setpoint/pose`` and ``setpoint/trajectory`` are taken as serialized
bytes (``raw=True``). A trajectory with more than ``max_trajectory_points`` points (read from the
CDR header, or larger than :data:`TRAJECTORY_BYTES_PER_POINT` bytes a point) is refused without
being deserialized. Setpoints are coalesced: a callback only keeps the newest message; it is
parsed and applied before the next odometry sample is controlled (or at the next watchdog tick,
20 Hz, when no odometry comes), so at most one setpoint is parsed per control period whatever the
setpoint rate — or two when a trajectory arrived on top of a pose not parsed yet: that pose is
applied first, as the reference that stays until the trajectory's first point is due (as if each
had been parsed on arrival). Newest wins: if that newest message is refused, the reference in force stays. At
most ``max_trajectory_points`` trajectory points are parsed per second (a budget that refills
continuously); a trajectory beyond the budget waits for it.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from typing import Any, Callable, Mapping

import numpy as np
import rclpy.clock
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexrotor_control.control.envelope import FlightEnvelope, envelope_from_params, limit_norm
from hexrotor_control.control.parameters import ODOM_TIMEOUT_DEFAULT, check_parameter
from hexrotor_control.control.setpoints import POSE, TRAJECTORY, Reference, SetpointInbox, SetpointTracker
from hexrotor_control.control.watchdog import ArrivalWatchdog, steady_now
from hexrotor_control.model.geometry import reference_plane_normal
from hexrotor_control.model.state import VehicleState
from hexrotor_control.model.validators import ParameterError, integer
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
    InvalidMessage,
    TrajectoryPoint,
    deserialize,
    odom_from_raw,
    pose_setpoint_from_msg,
    quaternion,
    stamp_ns,
    trajectory_from_msg,
)

DEFAULT_NAMESPACE = "/hexrotor"
KEEPING_SETPOINT = "keeping the last good setpoint"
WATCHDOG_PERIOD = 0.05  # s (20 Hz, steady clock)
MAX_TRAJECTORY_POINTS_DEFAULT = 1000  # 0.1-0.2 s to deserialize, check and store (0.1-0.2 ms a point)
MAX_TRAJECTORY_POINTS_LIMIT = 10000  # upper bound of max_trajectory_points (~1 s of parsing: beyond odom_timeout)
TRAJECTORY_BYTES_PER_POINT = 512  # serialized size allowed per point (one joint takes 184 B, two 336 B)
TRAJECTORY_BYTES_SLACK = 4096  # B, for the header and joint names
FENCE_LOG_PERIOD = 1.0  # s: at most one fence warning a second per input


# ---------------------------------------------------------------- the shared node body (rclpy)
Apply = Callable[[], None]


class ControllerNode(Node):
    """Base of both controller nodes. A subclass creates its controller, then calls
    :meth:`start`, and implements :meth:`configure` (params -> apply, ValueError if bad),
    :meth:`control` (one odometry -> WrenchStamped) and optionally :meth:`on_stale`."""

    uses_attitude = True  # warn about a normalised setpoint quaternion; limit trajectory rates
    uses_position = False  # clamp setpoint positions into the fence, with a warning

    def __init__(self, node_name: str, output_topic: str, extra_defaults: Mapping[str, Any], **kwargs: Any) -> None:
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(node_name, **kwargs)
        defaults = {"odom_timeout": ODOM_TIMEOUT_DEFAULT, "max_trajectory_points": MAX_TRAJECTORY_POINTS_DEFAULT,
                    **extra_defaults}
        defaults.update(config_defaults("envelope.yaml", node_name))
        defaults.update(config_defaults("control.yaml", node_name))  # the files win over code defaults
        self.parameters = declare_from_defaults(self, defaults)
        for name, value in self.parameters.items():
            check_parameter(name, value)  # a bad file or -p value: ValueError, node_main says which
        self.airframe = declare_airframe(self)
        self.envelope: FlightEnvelope
        self.max_trajectory_points: int
        self.envelope, self.max_trajectory_points = self._own_settings(self.parameters)
        self.tracker = SetpointTracker(reference_plane_normal(self.airframe))
        self.watchdog = ArrivalWatchdog({"odometry": self.parameters["odom_timeout"]})
        self.output = self.create_publisher(WrenchStamped, output_topic, STREAM_QOS)
        self._steady = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        self._pending: Apply | None = None
        self._last_answer: tuple[int, VehicleState, WrenchStamped] | None = None  # stamp, odometry, output
        self._inbox = SetpointInbox()  # setpoint messages (_RawSetpoint), not parsed yet
        self._trajectory_budget = _PointBudget(self.max_trajectory_points, steady_now())
        self._warned_at: dict[str, float] = {}
        self.setpoint_parses = 0  # setpoint messages parsed (at most one per control period)
        self.trajectories_refused_unread = 0  # over max_trajectory_points (or its byte size)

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
        self.create_subscription(Odometry, "odom", self._on_odom, STREAM_QOS, raw=True)
        self.create_subscription(PoseStamped, "setpoint/pose", self._on_pose, SETPOINT_QOS, raw=True)
        self.create_subscription(MultiDOFJointTrajectory, "setpoint/trajectory", self._on_trajectory, SETPOINT_QOS,
                                 raw=True)
        self.create_timer(WATCHDOG_PERIOD, self._on_watchdog, clock=self._steady)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.get_logger().info(f"{self.get_name()} running for airframe {self.airframe.name!r}: odom -> "
                               f"{self.output.topic_name}")

    # -- inputs
    def _on_odom(self, raw: bytes) -> None:
        self._apply_setpoint()  # the newest setpoint that arrived before this sample
        parsed = parse_or_reject(self, lambda: odom_from_raw(raw), "odom", "no output for it")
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

    def _on_pose(self, raw: bytes) -> None:
        """Keep the newest message only; it is parsed at the next odometry sample (coalescing)."""
        self._inbox.put(POSE, _RawSetpoint(POSE, raw))

    def _on_trajectory(self, raw: bytes) -> None:
        """Refuse an oversized trajectory unread; else keep it as the newest setpoint (coalescing)."""
        points = parse_or_reject(self, lambda: self._trajectory_size(raw), "setpoint/trajectory", KEEPING_SETPOINT)
        if points is None:
            self.trajectories_refused_unread += 1
            return
        self._inbox.put(TRAJECTORY, _RawSetpoint(TRAJECTORY, raw, points, self.tracker.last_stamp_ns,
                                                 self.get_clock().now().nanoseconds))

    def _trajectory_size(self, raw: bytes) -> int:
        """The point count of a serialized trajectory (an upper bound if its header is not plain CDR);
        :class:`InvalidMessage` above ``max_trajectory_points`` or its byte size, without deserializing."""
        limit = self.max_trajectory_points
        count = cdr_trajectory_point_count(raw, limit)
        if count is not None and count > limit:
            raise InvalidMessage(f"trajectory has {count} points, more than max_trajectory_points ({limit}): "
                                 "refused unread")
        max_bytes = limit * TRAJECTORY_BYTES_PER_POINT + TRAJECTORY_BYTES_SLACK
        if len(raw) > max_bytes:
            raise InvalidMessage(f"trajectory of {len(raw)} bytes is larger than the {max_bytes} bytes "
                                 f"max_trajectory_points ({limit}) allows: refused unread")
        return limit if count is None else count

    def _apply_setpoint(self) -> None:
        """Parse and apply the newest setpoint message, if any (a trajectory once the budget allows);
        first the pose it arrived on top of, if that was not parsed yet."""
        before = self._inbox.take_pose_before()
        if before is not None:
            self.setpoint_parses += 1
            self._apply_pose(before.raw)
        if self._inbox.newest is None:
            return
        pending: _RawSetpoint = self._inbox.newest[1]
        if pending.kind == TRAJECTORY and not self._trajectory_budget.take(pending.points, steady_now()):
            return  # over the parse budget: it waits (a newer setpoint replaces it)
        self._inbox.take_newest()
        self.setpoint_parses += 1
        if pending.kind == POSE:
            self._apply_pose(pending.raw)
        else:
            self._apply_trajectory(pending)

    def _apply_pose(self, raw: bytes) -> None:
        msg = parse_or_reject(self, lambda: deserialize(raw, PoseStamped), "setpoint/pose", KEEPING_SETPOINT)
        if msg is None:
            return
        setpoint = parse_or_reject(self, lambda: pose_setpoint_from_msg(msg), "setpoint/pose", KEEPING_SETPOINT)
        if setpoint is None:
            return
        if setpoint.normalised and self.uses_attitude:
            norm = float(np.linalg.norm(quaternion(msg.pose.orientation)))
            self.get_logger().warning(f"setpoint/pose orientation is not a unit quaternion (norm {norm:.6g}): "
                                      "normalised", throttle_duration_sec=1.0)
        position = setpoint.position
        if self.uses_position:
            position, outside = self.envelope.clamp_to_fence(position)
            if outside:
                self._warn("setpoint/pose", f"setpoint/pose at {_xyz(setpoint.position)} m is outside the fence "
                                            f"{self._fence_text()}: clamped to {_xyz(position)} m")
        self.tracker.set_pose(position, setpoint.attitude)

    def _apply_trajectory(self, pending: _RawSetpoint) -> None:
        what = "setpoint/trajectory"
        msg = parse_or_reject(self, lambda: deserialize(pending.raw, MultiDOFJointTrajectory), what, KEEPING_SETPOINT)
        if msg is None:
            return
        points = parse_or_reject(self, lambda: self._trajectory_points(msg), what, KEEPING_SETPOINT)
        if points is None:
            return
        header_ns = stamp_ns(msg.header.stamp)
        if header_ns == 0 and pending.odometry_ns is not None:
            header_ns = pending.odometry_ns  # zero stamp: from the time of receipt (the latest odometry then)
        self.tracker.set_trajectory(points, header_ns, pending.clock_ns)

    def _trajectory_points(self, msg: MultiDOFJointTrajectory) -> list[TrajectoryPoint]:
        """Checked points (:func:`trajectory_from_msg`), clamped into the envelope; linear in their number."""
        if len(msg.points) > self.max_trajectory_points:  # a header that was not plain CDR
            raise InvalidMessage(f"trajectory has {len(msg.points)} points, more than max_trajectory_points "
                                 f"({self.max_trajectory_points})")
        points = trajectory_from_msg(msg)
        if self.uses_position:
            points = self._fence_points(points)
        if self.uses_attitude:
            points = self._rate_limit_points(points)
        return points

    def _fence_points(self, points: list[TrajectoryPoint]) -> list[TrajectoryPoint]:
        """Points outside the fence clamped into it, their feed-forward dropped; one warning."""
        outside: list[tuple[int, np.ndarray, np.ndarray]] = []
        fenced = []
        for index, point in enumerate(points):
            position, velocity, acceleration, was_outside = self.envelope.fenced(point.position, point.velocity,
                                                                                 point.acceleration)
            if was_outside:
                outside.append((index, point.position, position))
                point = replace(point, position=position, velocity=velocity, acceleration=acceleration)
            fenced.append(point)
        if outside:
            index, requested, clamped = outside[0]
            self._warn("setpoint/trajectory", f"setpoint/trajectory: {len(outside)} of {len(points)} points outside "
                       f"the fence {self._fence_text()} clamped into it (feed-forward dropped), e.g. point {index} at "
                       f"{_xyz(requested)} m clamped to {_xyz(clamped)} m")
        return fenced

    def _rate_limit_points(self, points: list[TrajectoryPoint]) -> list[TrajectoryPoint]:
        """Body-rate feed-forward above ``envelope.max_attitude_rate`` scaled down to it; one warning."""
        limit = self.envelope.max_attitude_rate
        limited, first = [], None
        for index, point in enumerate(points):
            rate = limit_norm(point.body_rate, limit)
            if np.any(rate != point.body_rate):
                first = (index, point.body_rate) if first is None else first
                point = replace(point, body_rate=rate)
            limited.append(point)
        if first is not None:
            self._warn("setpoint/trajectory rate", f"setpoint/trajectory: point {first[0]} body rate {_xyz(first[1])} "
                       f"rad/s is above envelope.max_attitude_rate ({limit:g} rad/s): scaled down to it")
        return limited

    def _fence_text(self) -> str:
        return f"{_xyz(self.envelope.fence_min)}..{_xyz(self.envelope.fence_max)} m"

    def _warn(self, what: str, text: str) -> None:
        """A warning, at most one every :data:`FENCE_LOG_PERIOD` per ``what``."""
        now = steady_now()
        if now - self._warned_at.get(what, -math.inf) >= FENCE_LOG_PERIOD:
            self._warned_at[what] = now
            self.get_logger().warning(text)

    def _on_watchdog(self) -> None:
        self._apply_setpoint()  # a setpoint while no odometry comes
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
        envelope, max_points = self._own_settings(params)

        def apply() -> None:
            self.watchdog.timeouts.update(odometry=timeout)
            self.envelope, self.max_trajectory_points = envelope, max_points
            self._trajectory_budget.capacity = max_points

        return apply

    def _own_settings(self, params: Mapping[str, Any]) -> tuple[FlightEnvelope, int]:
        """The envelope and ``max_trajectory_points`` from ``params``; ParameterError names a bad one."""
        envelope = envelope_from_params(params, self.airframe)
        name = "max_trajectory_points"
        max_points = integer(name, params[name], minimum=1)
        if max_points > MAX_TRAJECTORY_POINTS_LIMIT:
            raise ParameterError(f"{name}: must be <= {MAX_TRAJECTORY_POINTS_LIMIT}; got {max_points}")
        if "slew.max_rate" in params:
            rate = check_parameter("slew.max_rate", params["slew.max_rate"])
            if rate > envelope.max_attitude_rate:
                raise ParameterError(f"slew.max_rate: {rate:g} rad/s is above envelope.max_attitude_rate "
                                     f"({envelope.max_attitude_rate:g} rad/s)")
        return envelope, max_points


# ---------------------------------------------------------------- setpoint messages, unparsed
@dataclass(frozen=True)
class _RawSetpoint:
    """A serialized setpoint waiting for the next control period; a trajectory also carries its
    point count and the latest odometry stamp and node clock when it arrived (its time of receipt)."""

    kind: str
    raw: bytes
    points: int = 0
    odometry_ns: int | None = None
    clock_ns: int = 0


class _PointBudget:
    """At most ``capacity`` trajectory points parsed per second: a bucket of ``capacity`` that refills
    at ``capacity`` a second (steady clock)."""

    def __init__(self, capacity: int, now: float) -> None:
        self.capacity = capacity
        self._level = float(capacity)
        self._at = now

    def take(self, points: int, now: float) -> bool:
        self._level = min(float(self.capacity), self._level + (now - self._at) * self.capacity)
        self._at = now
        if points > self._level and self._level < self.capacity:
            return False
        self._level -= points  # a trajectory larger than the bucket (capacity lowered live) still passes once full
        return True


def cdr_trajectory_point_count(raw: bytes, max_names: int) -> int | None:
    """The number of points of a serialized ``MultiDOFJointTrajectory``, read from its CDR header
    (stamp, frame id, joint names) without deserializing it; None if the encapsulation is not plain
    CDR (XCDR1/2, either byte order). :class:`InvalidMessage` if it is truncated or has more than
    ``max_names`` joint names."""
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1, 6, 7):
        return None
    order = "<" if raw[1] & 1 else ">"
    body = memoryview(raw)[4:]  # alignment counts from here

    def u32(at: int) -> int:
        if at + 4 > len(body):
            raise InvalidMessage("trajectory: truncated message")
        return struct.unpack_from(order + "I", body, at)[0]

    at = 8 + 4 + u32(8)  # builtin_interfaces/Time (8 B), then frame_id: length + characters
    at = (at + 3) & ~3
    names = u32(at)
    if names > max_names:
        raise InvalidMessage(f"trajectory has {names} joint names, more than max_trajectory_points ({max_names})")
    at += 4
    for _ in range(names):
        at = (at + 4 + u32(at) + 3) & ~3
    return u32(at)


def _xyz(values: Any) -> str:
    return "(" + ", ".join(f"{float(v):.6g}" for v in values) + ")"


def _same_state(a: VehicleState, b: VehicleState) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("position", "velocity", "attitude",
                                                                       "angular_velocity"))


def _check_finite(msg: WrenchStamped) -> None:
    w = msg.wrench
    values = (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)
    if not all(math.isfinite(v) for v in values):
        raise ValueError("the controller output is not finite")


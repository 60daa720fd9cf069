"""Messages <-> core arrays: the one boundary where ROS message conventions meet the core.

Every conversion of every message the nodes exchange lives here: odometry, wrenches, pose and
trajectory setpoints, ``hexrotor_msgs/RotorCommand``, ``hexrotor_msgs/AllocationStatus`` and the
simulator's ``rotor_state``, ``/clock`` and status. ``nav_msgs/Odometry`` follows REP-105: pose in ``odom`` (ENU),
twist in the child frame ``base_link`` — so the linear velocity on the wire is body-axes and is
rotated to world here. Quaternions on the wire and in the core are both x, y, z, w (body ->
world): no reordering. Odometry and wrenches are read from their serialized bytes where the nodes take them raw (:mod:`.cdr`, the same checks). Every ``*_from_msg`` validates (finite numbers, unit quaternion, frame
ids: an empty frame id means the expected one, any other is refused) and raises
:class:`InvalidMessage` with a reason, which the node logs (rate-limited) and drops.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Quaternion, Transform, Twist, Vector3, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.frames import normalize_quaternion, rotate_vector, setpoint_quaternion, world_to_body
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.cdr import OdometryFields, WrenchFields, read_odometry, read_wrench_stamped
from hexrotor_msgs.msg import AllocationStatus, RotorCommand

WORLD_FRAME = "odom"
BODY_FRAME = "base_link"
_UNIT_TOLERANCE = 1e-3  # |q| within this of 1 is accepted (and renormalised)
# RotorCommand.mode of each rotor kind (an airframe takes only its own)
COMMAND_MODES = {"fixed_pitch": RotorCommand.MODE_ROTOR_SPEED, "variable_pitch": RotorCommand.MODE_COLLECTIVE_PITCH}


class InvalidMessage(ValueError):
    """A message whose content cannot be used; the text says why."""


def stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def set_stamp(header, ns: int) -> None:
    header.stamp.sec, header.stamp.nanosec = divmod(int(ns), 1_000_000_000)


def vector(v: Vector3) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def quaternion(q: Quaternion) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=float)


def fill_vector(target: Vector3, values: np.ndarray) -> None:
    target.x, target.y, target.z = (float(v) for v in values)


def fill_quaternion(target: Quaternion, q: np.ndarray) -> None:
    target.x, target.y, target.z, target.w = (float(v) for v in q)


def _finite(name: str, values: np.ndarray) -> np.ndarray:
    if not np.isfinite(values).all():
        raise InvalidMessage(f"{name} contains NaN or Inf")
    return values


def unit_quaternion(name: str, q: np.ndarray) -> np.ndarray:
    """``q`` renormalised (:func:`frames.normalize_quaternion`), or :class:`InvalidMessage` naming ``name``."""
    _finite(name, q)
    try:
        return normalize_quaternion(q, _UNIT_TOLERANCE)
    except ValueError:
        raise InvalidMessage(f"{name} is not a unit quaternion (norm {float(np.linalg.norm(q)):.6g})") from None


def deserialize(raw: bytes, message_type: type) -> Any:
    """A serialized message of ``message_type``; :class:`InvalidMessage` if it cannot be read."""
    try:
        return deserialize_message(raw, message_type)
    except Exception as exc:  # noqa: BLE001 - rclpy raises its own error types for bad CDR
        raise InvalidMessage(f"cannot be deserialized ({type(exc).__name__})") from None


def check_frame(name: str, frame: str, expected: str) -> None:
    """An empty frame id means ``expected``; any other frame is refused (no tf lookups here)."""
    if frame and frame != expected:
        raise InvalidMessage(f"{name} is in frame {frame!r}, expected {expected!r}")


def odom_from_msg(msg: Odometry, world_frame: str = WORLD_FRAME, body_frame: str = BODY_FRAME,
                  ) -> tuple[int, VehicleState]:
    """(stamp_ns, validated state); linear velocity rotated from base_link (REP-105) to world."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return _odometry(OdometryFields(stamp_ns(msg.header.stamp), msg.header.frame_id, msg.child_frame_id,
                                    (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), (v.x, v.y, v.z), (w.x, w.y, w.z)),
                     world_frame, body_frame)


def odom_from_raw(raw: bytes, world_frame: str = WORLD_FRAME, body_frame: str = BODY_FRAME,
                  ) -> tuple[int, VehicleState]:
    """:func:`odom_from_msg` of a serialized Odometry, read without deserializing it when it is
    classic CDR (:func:`~hexrotor_control.nodes.cdr.read_odometry`); the same checks."""
    try:
        fields = read_odometry(raw)
    except ValueError as exc:
        raise InvalidMessage(str(exc)) from None
    if fields is None:
        return odom_from_msg(deserialize(raw, Odometry), world_frame, body_frame)
    return _odometry(fields, world_frame, body_frame)


def _odometry(fields: OdometryFields, world_frame: str, body_frame: str) -> tuple[int, VehicleState]:
    check_frame("odom", fields.frame_id, world_frame)
    check_frame("odom child", fields.child_frame_id, body_frame)
    position = _finite("odom position", np.array(fields.position, dtype=float))
    attitude = unit_quaternion("odom orientation", np.array(fields.orientation, dtype=float))
    velocity_body = _finite("odom linear velocity", np.array(fields.linear, dtype=float))
    rate = _finite("odom angular velocity", np.array(fields.angular, dtype=float))
    state = VehicleState(position=position, velocity=rotate_vector(attitude, velocity_body),
                         attitude=attitude, angular_velocity=rate)
    return fields.stamp_ns, state


def odom_to_msg(ns: int, state: VehicleState, msg: Odometry | None = None) -> Odometry:
    """Odometry in ``odom`` (ENU) with twist in ``base_link`` (REP-105)."""
    msg = msg or Odometry()
    set_stamp(msg.header, ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    p = msg.pose.pose.position
    p.x, p.y, p.z = (float(v) for v in state.position)
    fill_quaternion(msg.pose.pose.orientation, state.attitude)
    fill_vector(msg.twist.twist.linear, world_to_body(state.attitude, state.velocity))
    fill_vector(msg.twist.twist.angular, state.angular_velocity)
    return msg


def wrench_from_msg(msg: WrenchStamped, name: str, frame: str | None = None) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp_ns, force, torque) of a WrenchStamped, validated (and its frame, if ``frame`` is given)."""
    f, t = msg.wrench.force, msg.wrench.torque
    return _wrench(WrenchFields(stamp_ns(msg.header.stamp), msg.header.frame_id, (f.x, f.y, f.z), (t.x, t.y, t.z)),
                   name, frame)


def wrench_from_raw(raw: bytes, name: str, frame: str | None = None) -> tuple[int, np.ndarray, np.ndarray]:
    """:func:`wrench_from_msg` of a serialized WrenchStamped (:func:`~hexrotor_control.nodes.cdr.read_wrench_stamped`
    when it is classic CDR); the same checks."""
    try:
        fields = read_wrench_stamped(raw)
    except ValueError as exc:
        raise InvalidMessage(str(exc)) from None
    if fields is None:
        return wrench_from_msg(deserialize(raw, WrenchStamped), name, frame)
    return _wrench(fields, name, frame)


def _wrench(fields: WrenchFields, name: str, frame: str | None) -> tuple[int, np.ndarray, np.ndarray]:
    if frame is not None:
        check_frame(name, fields.frame_id, frame)
    force = _finite(f"{name} force", np.array(fields.force, dtype=float))
    torque = _finite(f"{name} torque", np.array(fields.torque, dtype=float))
    return fields.stamp_ns, force, torque


def wrench_to_msg(ns: int, frame: str, force: np.ndarray, torque: np.ndarray) -> WrenchStamped:
    msg = WrenchStamped()
    set_stamp(msg.header, ns)
    msg.header.frame_id = frame
    fill_vector(msg.wrench.force, force)
    fill_vector(msg.wrench.torque, torque)
    return msg


@dataclass(frozen=True)
class PoseSetpoint:
    position: np.ndarray  # (3,) m, world
    attitude: np.ndarray | None  # (4,) x,y,z,w, or None = "level, current yaw"
    normalised: bool  # the quaternion was not unit and has been normalised (warn)


def pose_setpoint_from_msg(msg: PoseStamped, world_frame: str = WORLD_FRAME) -> PoseSetpoint:
    """An all-zero quaternion (the ``ros2 topic pub`` default) means "level, current yaw"."""
    check_frame("setpoint", msg.header.frame_id, world_frame)
    position = _finite("setpoint position", np.array([msg.pose.position.x, msg.pose.position.y,
                                                      msg.pose.position.z]))
    q = _finite("setpoint orientation", quaternion(msg.pose.orientation))
    try:
        attitude, normalised = setpoint_quaternion(q, _UNIT_TOLERANCE)
    except ValueError as exc:
        raise InvalidMessage(f"setpoint {exc}") from None
    return PoseSetpoint(position, attitude, normalised)


@dataclass(frozen=True)
class TrajectoryPoint:
    """One MultiDOFJointTrajectory point (first joint) as feed-forward for both controllers."""

    time_from_start_ns: int
    position: np.ndarray
    velocity: np.ndarray  # world
    acceleration: np.ndarray  # world
    attitude: np.ndarray | None
    body_rate: np.ndarray  # body axes (REP-105 twist angular, as for odometry)
    body_acceleration: np.ndarray


def trajectory_from_msg(msg: MultiDOFJointTrajectory, world_frame: str = WORLD_FRAME) -> list[TrajectoryPoint]:
    check_frame("trajectory", msg.header.frame_id, world_frame)
    if not msg.points:
        raise InvalidMessage("trajectory has no points")
    points = []
    last = -1
    for index, point in enumerate(msg.points):
        if not point.transforms:
            raise InvalidMessage(f"trajectory point {index} has no transform")
        t = point.transforms[0]
        position = _finite(f"trajectory point {index} position", vector(t.translation))
        q = _finite(f"trajectory point {index} rotation", quaternion(t.rotation))
        attitude = None if not np.any(q) else unit_quaternion(f"trajectory point {index} rotation", q)
        vel = point.velocities[0] if point.velocities else None
        acc = point.accelerations[0] if point.accelerations else None
        zero = np.zeros(3)
        tfs = stamp_ns(point.time_from_start)
        if tfs <= last:
            raise InvalidMessage(f"trajectory point {index}: time_from_start not increasing")
        last = tfs
        points.append(TrajectoryPoint(
            time_from_start_ns=tfs,
            position=position,
            velocity=_finite(f"point {index} velocity", vector(vel.linear)) if vel else zero,
            acceleration=_finite(f"point {index} acceleration", vector(acc.linear)) if acc else zero,
            attitude=attitude,
            body_rate=_finite(f"point {index} angular velocity", vector(vel.angular)) if vel else zero,
            body_acceleration=_finite(f"point {index} angular acceleration", vector(acc.angular)) if acc else zero,
        ))
    return points


def trajectory_to_msg(header_ns: int, points: Sequence[TrajectoryPoint]) -> MultiDOFJointTrajectory:
    """A trajectory setpoint in ``odom``: one joint (``base_link``) per point; point i applies from
    ``header_ns + time_from_start_ns`` (a zero stamp: from its receipt). An attitude None sends the
    all-zero quaternion ("level, current yaw"), as :func:`trajectory_from_msg` reads it."""
    msg = MultiDOFJointTrajectory()
    set_stamp(msg.header, header_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.joint_names = [BODY_FRAME]
    for point in points:
        out = MultiDOFJointTrajectoryPoint()
        transform, velocity, acceleration = Transform(), Twist(), Twist()
        fill_vector(transform.translation, point.position)
        fill_quaternion(transform.rotation, np.zeros(4) if point.attitude is None else point.attitude)
        fill_vector(velocity.linear, point.velocity)
        fill_vector(velocity.angular, point.body_rate)
        fill_vector(acceleration.linear, point.acceleration)
        fill_vector(acceleration.angular, point.body_acceleration)
        out.transforms, out.velocities, out.accelerations = [transform], [velocity], [acceleration]
        out.time_from_start.sec, out.time_from_start.nanosec = divmod(int(point.time_from_start_ns), 1_000_000_000)
        msg.points.append(out)
    return msg


def rotor_command_to_msg(ns: int, frame: str, mode: int, values: np.ndarray) -> RotorCommand:
    """A rotor_cmd: one value per rotor (rad/s or rad), stamped with the odometry it answers."""
    msg = RotorCommand()
    set_stamp(msg.header, ns)
    msg.header.frame_id = frame
    msg.mode = mode
    msg.values = [float(v) for v in values]
    return msg


def rotor_command_from_msg(msg: RotorCommand, airframe: Airframe) -> tuple[int, np.ndarray]:
    """(stamp_ns, commands) of a rotor_cmd for ``airframe``; :class:`InvalidMessage` says why not
    (wrong mode or length, NaN/Inf, a value outside ``command_min``..``command_max``)."""
    expected_mode = COMMAND_MODES[airframe.rotor_kind]
    if msg.mode != expected_mode:
        raise InvalidMessage(f"mode {msg.mode}, but the {airframe.rotor_kind} airframe takes mode {expected_mode}")
    values = np.array(msg.values, dtype=float)
    if values.size != airframe.rotor_count:
        raise InvalidMessage(f"{values.size} values, but the airframe has {airframe.rotor_count} rotors")
    if not np.isfinite(values).all():
        raise InvalidMessage("values contain NaN or Inf")
    # outside the command range (1e-9 of the limits' size allowed for round-off): refused, never clipped
    low, high = airframe.command_min, airframe.command_max
    slack = 1e-9 * np.maximum(np.abs(low), np.abs(high))
    outside = np.flatnonzero((values < low - slack) | (values > high + slack))
    if outside.size:
        unit = "rad" if airframe.rotor_kind == "variable_pitch" else "rad/s"
        raise InvalidMessage("; ".join(f"rotor {i + 1}: {values[i]:.6g} {unit} is outside the airframe's command "
                                       f"range [{low[i]:g}, {high[i]:g}] {unit}" for i in outside))
    return stamp_ns(msg.header.stamp), values


def allocation_status_to_msg(header, demanded: np.ndarray, achieved: np.ndarray, saturated: np.ndarray,
                             feasible: bool, failsafe: bool, method: str, reason: str,
                             solve_time: float, state: str = "nominal") -> AllocationStatus:
    """allocation/status: demanded vs achieved body wrench [f, t], per-rotor saturation, outcome."""
    msg = AllocationStatus()
    msg.header = header
    fill_vector(msg.demanded.force, demanded[:3])
    fill_vector(msg.demanded.torque, demanded[3:])
    fill_vector(msg.achieved.force, achieved[:3])
    fill_vector(msg.achieved.torque, achieved[3:])
    msg.saturated = [bool(v) for v in saturated]
    msg.feasible = bool(feasible)
    msg.failsafe = bool(failsafe)
    msg.method = method
    msg.reason = reason
    msg.solve_time = float(solve_time)
    msg.state = state
    return msg


def rotor_state_to_msg(ns: int, airframe: Airframe, rotors: np.ndarray) -> JointState:
    """rotor_state: ``rotor_1`` .. ``rotor_m``; fixed pitch: actual speed in ``velocity`` (rad/s);
    variable pitch: actual pitch in ``position`` (rad), the fixed speed in ``velocity``."""
    msg = JointState()
    set_stamp(msg.header, ns)
    msg.header.frame_id = BODY_FRAME
    msg.name = [f"rotor_{i + 1}" for i in range(rotors.size)]
    if airframe.rotor_kind == "variable_pitch":
        msg.position = [float(v) for v in rotors]
        msg.velocity = [float(airframe.fixed_speed)] * rotors.size
    else:
        msg.velocity = [float(v) for v in rotors]
    return msg


ROTOR_STATE_SLACK = 0.1  # share of the command range a measured rotor state may lie beyond it


def rotor_state_from_msg(msg: JointState, airframe: Airframe) -> np.ndarray:
    """The actual rotor states of a rotor_state message (rad/s, or rad for variable pitch);
    InvalidMessage when there is not one finite value per rotor, or a value is physically
    impossible (beyond the command range by more than ROTOR_STATE_SLACK of it)."""
    values = np.array(msg.position if airframe.rotor_kind == "variable_pitch" else msg.velocity, dtype=float)
    if values.size != airframe.rotor_count:
        raise InvalidMessage(f"{values.size} values, but the airframe has {airframe.rotor_count} rotors")
    _finite("rotor_state", values)
    slack = ROTOR_STATE_SLACK * (airframe.command_max - airframe.command_min)
    outside = np.flatnonzero((values < airframe.command_min - slack) | (values > airframe.command_max + slack))
    if outside.size:
        i = int(outside[0])
        raise InvalidMessage(f"rotor_{i + 1} state {values[i]:.6g} is far outside the command range "
                             f"[{airframe.command_min[i]:g}, {airframe.command_max[i]:g}]")
    return values


def pose_setpoint_to_msg(position: np.ndarray, attitude: np.ndarray | None, ns: int = 0) -> PoseStamped:
    """A pose setpoint in ``odom``; ``attitude`` None sends the all-zero quaternion ("level, current yaw")."""
    msg = PoseStamped()
    set_stamp(msg.header, ns)
    msg.header.frame_id = WORLD_FRAME
    p = msg.pose.position
    p.x, p.y, p.z = (float(v) for v in position)
    fill_quaternion(msg.pose.orientation, np.zeros(4) if attitude is None else attitude)
    return msg


def clock_to_msg(ns: int) -> ClockMsg:
    msg = ClockMsg()
    msg.clock.sec, msg.clock.nanosec = divmod(int(ns), 1_000_000_000)
    return msg


def diagnostic_status_to_msg(name: str, hardware_id: str, warn: bool, message: str,
                             values: dict[str, str]) -> DiagnosticStatus:
    """A node status: level WARN or OK, a message, key/value pairs."""
    msg = DiagnosticStatus()
    msg.name, msg.hardware_id, msg.message = name, hardware_id, message
    msg.level = DiagnosticStatus.WARN if warn else DiagnosticStatus.OK
    msg.values = [KeyValue(key=key, value=value) for key, value in values.items()]
    return msg

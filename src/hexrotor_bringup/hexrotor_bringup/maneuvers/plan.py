"""A maneuver compiled into what ``hexrotor fly`` publishes and sets (no rclpy).

Determinism in lockstep needs every setpoint delivered before the simulator starts, and the
controllers' :class:`~hexrotor_control.control.setpoints.SetpointTracker` applies trajectory
point i from ``header.stamp + time_from_start_i`` until the next one (the last one held), keeping
the previous reference until the first is due. So a :class:`FlightPlan` is:

* ``initial_pose``: the setpoint at t = 0 (the first pose, the first sample of a trajectory that
  starts at 0, or the start hold), published as a ``PoseStamped`` first;
* ``trajectory_header_ns`` and ``trajectory_points``: everything after t = 0 — later poses as
  single points with zero feed-forward, every trajectory sample, and the end of each trajectory
  (zero feed-forward) — in ONE ``MultiDOFJointTrajectory`` stamped with the time of its first point,
  at most ``max_trajectory_points`` points (:func:`trajectory_point_limit`);
* ``startup_parameters``: ``NODE:NAME:=VALUE`` for ``hexrotor up -p``: the maneuver's
  ``parameters``, its changes at t = 0, the faults, the start, the duration, ``start_hovering``;
* ``parameter_changes``: (t, node, name, value) for t > 0, set live by ``hexrotor fly``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.params import config_dir, read_params_file
from hexrotor_control.nodes.convert import TrajectoryPoint

from hexrotor_bringup.maneuvers.attitudes import resolve_attitude
from hexrotor_bringup.maneuvers.schema import (
    Criterion,
    FigureEight,
    Level,
    Maneuver,
    ManeuverError,
    MinimumJerk,
    PoseSetpoint,
    TrajectorySetpoint,
)
from hexrotor_bringup.maneuvers.trajectories import (
    FigureEightSegment,
    MinimumJerkSegment,
    PolynomialSegment,
    Samples,
    Segment,
)
from hexrotor_bringup.node_set import NODES

CONTROLLERS = ("position_controller", "attitude_controller")
# The controllers' code default when no parameter file sets max_trajectory_points
# (hexrotor_control/nodes/controller_node.py, MAX_TRAJECTORY_POINTS_DEFAULT; a test keeps them equal).
MAX_TRAJECTORY_POINTS_DEFAULT = 1000
ENVELOPE_FILE = "envelope.yaml"  # the /** section both controllers read besides their own file
_ZERO = np.zeros(3)


@dataclass(frozen=True)
class FlightPlan:
    """What one maneuver flight publishes and sets; module text."""

    name: str
    duration: float  # s of simulated time
    initial_pose: tuple[np.ndarray, np.ndarray]  # position (m, ENU), attitude (x, y, z, w)
    trajectory_header_ns: int | None  # None: no trajectory
    trajectory_points: tuple[TrajectoryPoint, ...]
    startup_parameters: tuple[str, ...]
    parameter_changes: tuple[tuple[float, str, str, Any], ...]
    criteria: tuple[Criterion, ...]

    def references(self, stamps_ns: np.ndarray) -> dict[str, np.ndarray]:
        """The reference the controllers apply at each stamp (ns of sim time), as they apply it:
        the initial pose until the first point is due, then the latest due point. Arrays
        ``position``, ``velocity``, ``acceleration`` (N, 3), ``attitude`` (N, 4), ``body_rate``,
        ``body_acceleration`` (N, 3)."""
        stamps = np.atleast_1d(np.asarray(stamps_ns, dtype=np.int64))
        position, attitude = self.initial_pose
        rows = [TrajectoryPoint(0, position, _ZERO, _ZERO, attitude, _ZERO, _ZERO), *self.trajectory_points]
        due = [-1] + ([self.trajectory_header_ns + p.time_from_start_ns for p in self.trajectory_points]
                      if self.trajectory_points else [])
        index = np.searchsorted(np.asarray(due, dtype=np.int64), stamps, side="right") - 1
        return {name: np.array([getattr(rows[i], name) for i in index], dtype=float)
                for name in ("position", "velocity", "acceleration", "attitude", "body_rate", "body_acceleration")}


def node_parameter(maneuver: Maneuver, node: str, name: str, default: Any = None) -> Any:
    """The value ``node`` starts with for ``name`` in this maneuver: its last change at t = 0, else its
    ``parameters``, else the node's shipped parameter files read as the node reads them (``envelope.yaml``
    for the controllers, then the node's own file, later ones win), else ``default``."""
    at_start = [c.value for c in maneuver.parameter_changes if c.t == 0.0 and (c.node, c.name) == (node, name)]
    if at_start:
        return at_start[-1]
    value = maneuver.parameter(node, name)
    if value is not None:
        return value
    files = [ENVELOPE_FILE] if node in CONTROLLERS else []
    files += [f for spec in NODES if spec.name == node for f in spec.config_files]
    found = default
    for file_name in files:
        found = read_params_file(config_dir() / file_name, node).get(name, found)
    return found


def trajectory_point_limit(maneuver: Maneuver) -> int:
    """``max_trajectory_points`` of the stricter controller, as this maneuver starts them."""
    limits = []
    for node in CONTROLLERS:
        value = node_parameter(maneuver, node, "max_trajectory_points", MAX_TRAJECTORY_POINTS_DEFAULT)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ManeuverError(f"{maneuver.source}: parameters.{node}.max_trajectory_points: must be an integer "
                                f">= 1, got {value!r}")
        limits.append(value)
    return min(limits)


def compile_maneuver(maneuver: Maneuver, airframe: Airframe) -> FlightPlan:
    """``maneuver`` flown with ``airframe``: the setpoints to publish, the parameters to set (module text).
    :class:`ManeuverError` for a rotor the airframe does not have, or too many trajectory points."""
    for i, fault in enumerate(maneuver.faults):
        if fault.rotor > airframe.rotor_count:
            raise ManeuverError(f"{maneuver.source}: faults[{i}].fail_rotor: airframe {airframe.name!r} has rotors "
                                f"1..{airframe.rotor_count}, got {fault.rotor}")
    events = _setpoint_events(maneuver, airframe)
    if events and events[0][0] == 0:
        _, first = events.pop(0)
        initial = (first.position, first.attitude)
    else:
        initial = (np.array(maneuver.start.position, dtype=float),
                   resolve_attitude_at_start(maneuver, airframe))
    limit = trajectory_point_limit(maneuver)
    if len(events) > limit:
        raise _too_many_points(maneuver, len(events), limit)
    header = events[0][0] if events else None
    points = tuple(TrajectoryPoint(t - header, p.position, p.velocity, p.acceleration, p.attitude, p.body_rate,
                                   p.body_acceleration) for t, p in events)
    startup = [f"{node}:{name}:={format_value(value)}" for node, name, value in maneuver.parameters]
    startup += [f"{c.node}:{c.name}:={format_value(c.value)}" for c in maneuver.parameter_changes if c.t == 0.0]
    if maneuver.faults:
        startup += [f"simulator:simulation.failure_rotors:={format_value([f.rotor for f in maneuver.faults])}",
                    f"simulator:simulation.failure_times:={format_value([f.t for f in maneuver.faults])}"]
    startup += [f"simulator:simulation.initial_position:={format_value(list(maneuver.start.position))}",
                f"simulator:simulation.initial_yaw:={format_value(math.radians(maneuver.start.yaw_deg))}",
                f"simulator:duration:={format_value(maneuver.duration)}", "simulator:start_hovering:=true"]
    return FlightPlan(maneuver.name, maneuver.duration, initial, header, points, tuple(startup),
                      tuple((c.t, c.node, c.name, c.value) for c in maneuver.parameter_changes if c.t > 0.0),
                      maneuver.criteria)


def resolve_attitude_at_start(maneuver: Maneuver, airframe: Airframe) -> np.ndarray:
    """Level at the start yaw: where the simulator starts hovering."""
    return resolve_attitude(Level(), airframe, maneuver.start.yaw_deg)


def format_value(value: Any) -> str:
    """A parameter value as ``-p NAME:=VALUE`` takes it (YAML): true/false, numbers, [a,b,c]."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(format_value(v) for v in value) + "]"
    return str(value)


# ---------------------------------------------------------------- setpoints -> timed points
def _ns(t: float) -> int:
    return int(round(t * 1e9))


def _setpoint_events(maneuver: Maneuver, airframe: Airframe) -> list[tuple[int, TrajectoryPoint]]:
    """(time ns, point) for every setpoint instant in time order; a point's time_from_start is unused here."""
    position = np.array(maneuver.start.position, dtype=float)
    attitude = resolve_attitude_at_start(maneuver, airframe)
    period_ns = _ns(maneuver.sample_period)
    events: list[tuple[int, TrajectoryPoint]] = []
    setpoints = maneuver.setpoints
    for index, setpoint in enumerate(setpoints):
        start_ns = _ns(setpoint.t)
        if isinstance(setpoint, PoseSetpoint):
            position = position if setpoint.position is None else np.array(setpoint.position, dtype=float)
            if setpoint.attitude is not None:
                attitude = resolve_attitude(setpoint.attitude, airframe, maneuver.start.yaw_deg)
            events.append((start_ns, TrajectoryPoint(0, position, _ZERO, _ZERO, attitude, _ZERO, _ZERO)))
            continue
        segment = build_segment(setpoint, position, attitude, airframe, maneuver.start.yaw_deg)
        duration_ns = _ns(segment.duration)
        taus = np.arange(0, duration_ns, period_ns, dtype=np.int64)
        following = setpoints[index + 1].t if index + 1 < len(setpoints) else None
        samples = segment.sample(taus * 1e-9)
        events += [(start_ns + int(tau), _point(samples, k)) for k, tau in enumerate(taus)]
        end = segment.sample(np.array([segment.duration]))
        position, attitude = end.position[0], end.attitude[0]
        if following is None or _ns(following) != start_ns + duration_ns:  # else the next setpoint takes over then
            events.append((start_ns + duration_ns, TrajectoryPoint(0, position, _ZERO, _ZERO, attitude, _ZERO, _ZERO)))
    return events


def build_segment(setpoint: TrajectorySetpoint, position: np.ndarray, attitude: np.ndarray, airframe: Airframe,
                  start_yaw_deg: float = 0.0) -> Segment:
    """The segment of a trajectory setpoint that starts where the previous one left the vehicle."""
    spec = setpoint.trajectory
    target = attitude if spec.attitude is None else resolve_attitude(spec.attitude, airframe, start_yaw_deg)
    if isinstance(spec, MinimumJerk):
        end = position if spec.position is None else np.array(spec.position, dtype=float)
        return MinimumJerkSegment(spec.duration, np.array(position, dtype=float), end, np.array(attitude, dtype=float),
                                  target)
    if isinstance(spec, FigureEight):
        return FigureEightSegment(np.array(spec.center, dtype=float), spec.size, spec.period, spec.laps, spec.ramp,
                                  target)
    return PolynomialSegment(spec.duration, np.array(position, dtype=float), spec.coefficients, target)


def _point(samples: Samples, k: int) -> TrajectoryPoint:
    return TrajectoryPoint(0, samples.position[k], samples.velocity[k], samples.acceleration[k], samples.attitude[k],
                           samples.body_rate[k], samples.body_acceleration[k])


def _trajectory_point_count(maneuver: Maneuver, period_ns: int) -> int:
    """How many trajectory points :func:`compile_maneuver` makes with ``period_ns`` (module text)."""
    count, setpoints = 0, maneuver.setpoints
    for index, setpoint in enumerate(setpoints):
        if isinstance(setpoint, PoseSetpoint):
            count += 1
            continue
        duration_ns = _ns(setpoint.trajectory.duration)
        count += -(-duration_ns // period_ns)  # samples at 0, period, ... before the end
        following = setpoints[index + 1].t if index + 1 < len(setpoints) else None
        count += following is None or _ns(following) != _ns(setpoint.t) + duration_ns  # its end point
    return count - (1 if setpoints and setpoints[0].t == 0.0 else 0)  # the t = 0 one is the initial pose


def _too_many_points(maneuver: Maneuver, count: int, limit: int) -> ManeuverError:
    text = (f"{maneuver.source}: setpoints: {count} trajectory points, more than the controllers' "
            f"max_trajectory_points ({limit}) allows")
    for period_ms in range(max(1, math.ceil(maneuver.sample_period * 1000.0)), 60_001):
        if _trajectory_point_count(maneuver, period_ms * 1_000_000) <= limit:
            return ManeuverError(f"{text}; make sample_period larger: {period_ms / 1000.0:g} s fits "
                                 f"(now {maneuver.sample_period:g} s)")
    return ManeuverError(f"{text}, whatever the sample_period: fewer setpoints")

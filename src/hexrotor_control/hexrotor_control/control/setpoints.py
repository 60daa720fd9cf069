"""Setpoint tracking for both controllers, and the attitude shaper (no rclpy).

* :class:`SetpointTracker`: the latest ``setpoint/pose`` or ``setpoint/trajectory`` turned into a
  6-DOF :class:`Reference` at a given odometry stamp. Before any setpoint it holds the position of
  the first odometry and the level attitude at that odometry's yaw. An all-zero setpoint
  quaternion means "level, current yaw", resolved once when the setpoint arrives (or at the first
  odometry if it arrives earlier). Trajectory point i applies from ``header.stamp +
  time_from_start_i`` (a zero stamp: the time of receipt, i.e. the latest odometry stamp) until
  the next point; the last point is held. Until its first point is due the previous reference
  stays. The newest setpoint (pose or trajectory) wins. An optional ``attitude_filter`` (injected
  by the attitude controller node: the airframe's hoverable attitudes live in ``allocation``) is
  applied to every attitude once it is resolved — a pose, the hold, every trajectory point — and
  may replace it; a replaced trajectory point's body-rate and body-acceleration feed-forward are
  zeroed (they belonged to the requested attitude). Replacements are counted and the last is kept.
* :class:`SetpointInbox`: the setpoint messages that arrived since the last control period, as a
  controller node coalesces them (and the offline replay of a recording, the same way).
* :class:`AttitudeShaper`: ``reference.mode`` ``step`` (the raw setpoint, as in the paper) or
  ``slew`` (the setpoint flown as a feasibility-aware slew with Sec. VII feed-forward,
  :class:`~hexrotor_control.control.slew.AttitudeSlew`). Trajectory points are used as they are in
  both modes (they carry their own rate and acceleration feed-forward).

Controller time is the odometry stamp (seconds).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from hexrotor_control.control.laws import AttitudeReference, PositionReference
from hexrotor_control.control.parameters import check_parameter
from hexrotor_control.control.slew import AttitudeSlew, SlewLimits
from hexrotor_control.model.geometry import level_attitude, level_yaw
from hexrotor_control.model.state import VehicleState

HOLD, POSE, TRAJECTORY = "hold", "pose", "trajectory"  # Reference.kind
# (N, 4) requested attitudes (x, y, z, w) -> (N, 4) attitudes to fly and an (N,) bool "replaced"
AttitudeFilter = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


# ---------------------------------------------------------------- setpoints (no rclpy)
@dataclass(frozen=True)
class Reference:
    """A 6-DOF reference at one instant; ``kind``: hold, pose or trajectory (where it came from)."""

    kind: str
    position: PositionReference
    attitude: AttitudeReference


@dataclass(frozen=True)
class AttitudeReplacement:
    """The attitudes an :data:`AttitudeFilter` replaced in one setpoint."""

    kind: str  # HOLD, POSE or TRAJECTORY
    indices: np.ndarray  # (k,) which of the setpoint's attitudes (trajectory point numbers, 0-based)
    requested: np.ndarray  # (k, 4)
    flown: np.ndarray  # (k, 4) what replaced them
    total: int  # attitudes checked (the resolved ones of the setpoint)


class SetpointTracker:
    """The latest setpoint as references at odometry stamps (integer ns). See the module text."""

    def __init__(self, normal: np.ndarray | None = None, attitude_filter: AttitudeFilter | None = None) -> None:
        self._normal = normal  # reference plane normal (body axes); None: (1,1,1)/sqrt 3
        self.attitude_filter = attitude_filter  # applies to setpoints resolved after it is set
        self.replacements = 0  # attitudes the filter replaced so far
        self.last_replacement: AttitudeReplacement | None = None
        self._state: VehicleState | None = None
        self._level: tuple[VehicleState, np.ndarray] | None = None  # level_here() of that state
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
        """Level attitude at the yaw of the latest odometry (computed once per odometry sample)."""
        assert self._state is not None
        if self._level is None or self._level[0] is not self._state:
            self._level = (self._state, level_attitude(level_yaw(self._state.attitude, self._normal), self._normal))
        return self._level[1].copy()

    def _attitude(self, q: np.ndarray | None) -> np.ndarray | None:
        if q is not None:
            return np.asarray(q, dtype=float)
        if self._state is None:
            self._unresolved = True
            return None
        return self.level_here()

    def _filtered(self, kind: str, attitudes: np.ndarray,
                  numbers: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(N, 4) resolved attitudes (``numbers``: their trajectory point numbers) -> what to fly and
        which were replaced (counted, recorded)."""
        attitudes = np.asarray(attitudes, dtype=float).reshape(-1, 4)
        if self.attitude_filter is None or len(attitudes) == 0:
            return attitudes, np.zeros(len(attitudes), dtype=bool)
        flown, replaced = self.attitude_filter(attitudes)
        flown, replaced = np.asarray(flown, dtype=float).reshape(-1, 4), np.asarray(replaced, dtype=bool).reshape(-1)
        if replaced.any():
            indices = np.flatnonzero(replaced)
            self.replacements += int(indices.size)
            self.last_replacement = AttitudeReplacement(
                kind, indices if numbers is None else np.asarray(numbers, dtype=int)[indices],
                attitudes[indices], flown[indices], len(attitudes) if numbers is None else len(numbers))
        return flown, replaced

    def _filtered_one(self, kind: str, q: np.ndarray) -> np.ndarray:
        return self._filtered(kind, q)[0][0]

    def odometry(self, stamp_ns: int, state: VehicleState) -> None:
        first = self._state is None
        self._state, self._last_ns = state, int(stamp_ns)
        if not first:
            return
        if self._setpoint is None:
            self._setpoint = Reference(HOLD, PositionReference(position=np.array(state.position, dtype=float)),
                                       AttitudeReference(attitude=self._filtered_one(HOLD, self.level_here())))
        if self._unresolved:  # zero quaternions that arrived before any odometry
            self._setpoint = _with_attitude(self._setpoint, self._filtered_one(self._setpoint.kind, self.level_here()))
            if any(p.attitude is _UNRESOLVED for p in self._points):
                level = self._filtered_one(TRAJECTORY, self.level_here())
                self._points = [_with_attitude(p, level) for p in self._points]
            self._unresolved = False

    def set_pose(self, position: np.ndarray, attitude: np.ndarray | None) -> None:
        """A pose setpoint (attitude None = level, current yaw); replaces any trajectory."""
        q = self._attitude(attitude)
        if q is not None:
            q = self._filtered_one(POSE, q)
        self._setpoint = Reference(POSE, PositionReference(position=np.array(position, dtype=float)),
                                   AttitudeReference(attitude=q) if q is not None else _UNRESOLVED)
        self._times, self._points = [], []
        self.revision += 1

    def set_trajectory(self, points: Sequence[Any], header_ns: int, receipt_ns: int) -> None:
        """Trajectory points (:class:`~hexrotor_control.nodes.convert.TrajectoryPoint`).

        Start: ``header_ns``; zero means the time of receipt — the latest odometry stamp, or
        ``receipt_ns`` (the node clock) before any odometry. Until the first point is due, the
        reference in force at receipt (a pose, the hold, or the previous trajectory's point) stays.
        """
        start = int(header_ns) if header_ns else (self._last_ns if self._last_ns is not None else int(receipt_ns))
        if self._last_ns is not None:  # until the new one is due, the reference in force now stays
            self._setpoint = self.sample(self._last_ns)
        self._times = [start + int(p.time_from_start_ns) for p in points]
        attitudes = [self._attitude(p.attitude) for p in points]
        resolved = [i for i, q in enumerate(attitudes) if q is not None]
        flown, replaced = self._filtered(TRAJECTORY, np.array([attitudes[i] for i in resolved]).reshape(-1, 4),
                                         resolved)
        attitude_references = [_UNRESOLVED] * len(points)
        for i, q, was_replaced in zip(resolved, flown, replaced):
            attitude_references[i] = (
                AttitudeReference(attitude=q) if was_replaced  # the feed-forward was for the requested attitude
                else AttitudeReference(attitude=q, angular_velocity=np.array(points[i].body_rate, float),
                                       angular_acceleration=np.array(points[i].body_acceleration, float)))
        self._points = [
            Reference(TRAJECTORY,
                      PositionReference(position=np.array(p.position, float), velocity=np.array(p.velocity, float),
                                        acceleration=np.array(p.acceleration, float)),
                      attitude_reference)
            for p, attitude_reference in zip(points, attitude_references)]
        self.revision += 1

    def sample(self, stamp_ns: int) -> Reference | None:
        """The reference at ``stamp_ns``; None before the first odometry."""
        if self._state is None:
            return None
        if self._times and stamp_ns >= self._times[0]:
            return self._points[bisect.bisect_right(self._times, stamp_ns) - 1]
        return self._setpoint


class SetpointInbox:
    """Setpoint messages waiting for the next control period: the newest one (pose or trajectory)
    and, when that is a trajectory that arrived on top of a pose not applied yet, that pose — applied
    first, so it is the reference until the trajectory's first point is due (as if each had been
    applied on arrival). Items are opaque: serialized bytes in a node, decoded messages in a replay."""

    def __init__(self) -> None:
        self.newest: tuple[str, Any] | None = None  # (POSE or TRAJECTORY, item)
        self.pose_before: Any | None = None  # a pose under a newer trajectory

    def put(self, kind: str, item: Any) -> None:
        if kind == POSE:
            self.pose_before = None
        elif self.newest is not None and self.newest[0] == POSE:
            self.pose_before = self.newest[1]
        self.newest = (kind, item)

    def take_pose_before(self) -> Any | None:
        before, self.pose_before = self.pose_before, None
        return before

    def take_newest(self) -> tuple[str, Any] | None:
        newest, self.newest = self.newest, None
        return newest

    def take_all(self) -> list[tuple[str, Any]]:
        """Everything waiting, in the order to apply it."""
        before = self.take_pose_before()
        newest = self.take_newest()
        return ([(POSE, before)] if before is not None else []) + ([newest] if newest is not None else [])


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
        self._limits = limits or SlewLimits()
        self._slew = AttitudeSlew(self._limits)
        self._started = False
        self._last_t: float | None = None
        self._last_trajectory: AttitudeReference | None = None

    def configure(self, mode: str, limits: SlewLimits) -> None:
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

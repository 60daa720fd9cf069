"""The setpoint reference at every odometry sample, rebuilt offline from the recorded setpoints.

The recorded ``setpoint/pose`` and ``setpoint/trajectory`` messages and the odometry are replayed
in receive (log-time) order through the controllers' own
:class:`~hexrotor_control.control.setpoints.SetpointTracker` (pure Python, no ROS), the way a
controller node drives it: the newest setpoint received since the last odometry sample is
applied just before that sample (after the pose it arrived on top of: the node's
:class:`~hexrotor_control.control.setpoints.SetpointInbox`), a republished sample (same stamp,
same state) changes nothing, and the reference is sampled at each odometry stamp. The semantics (hold before any setpoint,
"level, current yaw" for an all-zero quaternion, trajectory point i from ``header.stamp +
time_from_start_i``, a zero header stamp meaning the latest odometry stamp at receipt, the
newest setpoint wins) are therefore the tracker's, not a copy of them.

What is not replayed: the position controller's geofence clamp, the attitude controller's
replacement of attitudes the airframe cannot hover at, and the trajectory rate limit — the
reference here is what was asked for. A trajectory with a zero stamp received before any
odometry starts at the first odometry stamp (the node would use its clock, which is not recorded).
On equal log times a setpoint counts as received before the odometry.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hexrotor_control.control.setpoints import POSE, TRAJECTORY, SetpointInbox, SetpointTracker
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.frames import rotate_vector
from hexrotor_control.model.geometry import level_attitude, level_yaw, reference_plane_normal
from hexrotor_control.model.state import VehicleState

from hexrotor_bringup.reporting.session_data import PoseSetpointMsg, SessionData, TrajectoryMsg


@dataclass(frozen=True)
class FlightTrace:
    """One row per odometry stamp (first copy of a republished sample), in stamp order: the measured
    pose and the reference in force at that stamp. ``hold`` is the reference before any setpoint."""

    stamp_ns: np.ndarray  # (n,) int64
    position: np.ndarray  # (n, 3) m, measured
    attitude: np.ndarray  # (n, 4) measured
    reference_position: np.ndarray  # (n, 3)
    reference_attitude: np.ndarray  # (n, 4)
    reference_kind: tuple[str, ...]  # "hold", "pose" or "trajectory" per row
    hold_position: np.ndarray  # (3,) the first odometry's position
    hold_attitude: np.ndarray  # (4,) level at the first odometry's yaw

    @property
    def t(self) -> np.ndarray:
        return self.stamp_ns * 1e-9


CLOCK_TOLERANCE_NS = 1_000_000_000  # a stamp further than this from where its receive time puts it: another clock


def placed_stamps(stamp_ns: np.ndarray, log_ns: np.ndarray, session: SessionData) -> np.ndarray:
    """Each message's time on the odometry clock (ns): its header stamp, unless that is more than
    :data:`CLOCK_TOLERANCE_NS` from where its receive time puts it — the stamp of the latest odometry
    received before it plus the receive time since — in which case that place is used. A node whose
    clock is not the odometry's (the allocator stamps its descent with its own clock once odometry
    has stopped) is thus drawn and measured where it happened."""
    odom = session.odometry
    order = np.argsort(odom.log_ns, kind="stable")
    odom_log, odom_stamp = odom.log_ns[order], odom.stamp_ns[order]
    latest = np.clip(np.searchsorted(odom_log, log_ns, side="right") - 1, 0, odom_log.size - 1)
    by_receipt = odom_stamp[latest] + (np.asarray(log_ns, dtype=np.int64) - odom_log[latest])
    stamps = np.asarray(stamp_ns, dtype=np.int64)
    return np.where(np.abs(stamps - by_receipt) <= CLOCK_TOLERANCE_NS, stamps, by_receipt)


def _state(session: SessionData, i: int) -> VehicleState:
    odom = session.odometry
    q = odom.attitude[i]
    return VehicleState(position=odom.position[i].copy(), velocity=rotate_vector(q, odom.velocity_body[i]),
                        attitude=q.copy(), angular_velocity=odom.angular_velocity[i].copy())


def flight_trace(session: SessionData, airframe: Airframe) -> FlightTrace:
    """Replay the session's setpoints and odometry through a SetpointTracker (see the module text)."""
    normal = reference_plane_normal(airframe)
    tracker = SetpointTracker(normal)
    odom = session.odometry
    # (log time, order on ties: setpoints first, kind, payload)
    events: list[tuple[int, int, str, object]] = [(int(s.log_ns), 0, POSE, s) for s in session.pose_setpoints]
    events += [(int(m.log_ns), 0, TRAJECTORY, m) for m in session.trajectories]
    events += [(int(odom.log_ns[i]), 1, "odom", i) for i in range(odom.stamp_ns.size)]
    events.sort(key=lambda e: (e[0], e[1]))
    inbox = SetpointInbox()  # (message, latest odometry stamp at receipt) since the last odometry
    rows: dict[int, tuple[int, np.ndarray, np.ndarray, str]] = {}  # stamp -> (odom index, ref p, ref q, kind)
    last: tuple[int, int] | None = None  # (stamp, odometry index) of the last sample the tracker took
    for _, _, kind, payload in events:
        if kind != "odom":
            inbox.put(kind, (payload, tracker.last_stamp_ns))
            continue
        i = int(payload)  # type: ignore[arg-type]
        stamp = int(odom.stamp_ns[i])
        for waiting_kind, (message, odometry_at_receipt) in inbox.take_all():
            _apply(tracker, waiting_kind, message, odometry_at_receipt, stamp)
        if last is not None and last[0] == stamp and _same_sample(session, last[1], i):
            continue  # a republished sample: the node answers it again, the tracker is not fed
        tracker.odometry(stamp, _state(session, i))
        last = (stamp, i)
        if stamp not in rows:
            reference = tracker.sample(stamp)
            assert reference is not None
            rows[stamp] = (i, reference.position.position.copy(), reference.attitude.attitude.copy(), reference.kind)
    stamps = np.array(sorted(rows), dtype=np.int64)
    index = np.array([rows[s][0] for s in stamps])
    first = int(np.argmin(odom.log_ns))  # the first sample the tracker took: its hold
    hold_attitude = level_attitude(level_yaw(odom.attitude[first], normal), normal)
    return FlightTrace(
        stamp_ns=stamps, position=odom.position[index], attitude=odom.attitude[index],
        reference_position=np.array([rows[s][1] for s in stamps]).reshape(-1, 3),
        reference_attitude=np.array([rows[s][2] for s in stamps]).reshape(-1, 4),
        reference_kind=tuple(rows[s][3] for s in stamps),
        hold_position=odom.position[first].copy(), hold_attitude=hold_attitude)


def _apply(tracker: SetpointTracker, kind: str, message: object, odometry_at_receipt: int | None, stamp: int) -> None:
    if kind == POSE:
        assert isinstance(message, PoseSetpointMsg)
        tracker.set_pose(message.position, message.attitude)
        return
    assert isinstance(message, TrajectoryMsg)
    header_ns = message.stamp_ns
    if header_ns == 0 and odometry_at_receipt is not None:
        header_ns = odometry_at_receipt  # zero stamp: from the latest odometry at receipt, as the node
    tracker.set_trajectory(list(message.points), header_ns, stamp)


def _same_sample(session: SessionData, a: int, b: int) -> bool:
    odom = session.odometry
    return bool(np.array_equal(odom.position[a], odom.position[b]) and np.array_equal(odom.attitude[a], odom.attitude[b])
                and np.array_equal(odom.velocity_body[a], odom.velocity_body[b])
                and np.array_equal(odom.angular_velocity[a], odom.angular_velocity[b]))

"""The offline reference replay coalesces setpoints as a controller node does (SetpointInbox)."""
from __future__ import annotations

import numpy as np
from hexrotor_bringup.reporting.references import flight_trace
from hexrotor_bringup.reporting.session_data import (
    OdometrySeries,
    PoseSetpointMsg,
    SessionData,
    TrajectoryMsg,
    TrajectoryPointData,
)
from hexrotor_control.control.setpoints import POSE, TRAJECTORY, SetpointInbox
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.params import airframe_path

LEVEL = np.array([0.0, 0.0, 0.0, 1.0])


def test_the_inbox_keeps_the_newest_and_a_pose_under_a_newer_trajectory() -> None:
    inbox = SetpointInbox()
    assert inbox.take_all() == []
    inbox.put(POSE, "p1")
    inbox.put(POSE, "p2")  # a newer pose replaces the older
    assert inbox.take_all() == [(POSE, "p2")]
    inbox.put(POSE, "p3")
    inbox.put(TRAJECTORY, "t1")  # on top of a pose: the pose first
    inbox.put(TRAJECTORY, "t2")  # a newer trajectory: still after that pose
    assert inbox.take_all() == [(POSE, "p3"), (TRAJECTORY, "t2")]
    inbox.put(TRAJECTORY, "t3")
    inbox.put(POSE, "p4")  # a pose on top of a trajectory replaces both
    assert inbox.take_all() == [(POSE, "p4")]
    assert inbox.newest is None and inbox.pose_before is None


def _session(pose_log_ns: int, trajectory_log_ns: int) -> SessionData:
    """Odometry at (0, 0, 5) every 10 ms from log time 1 s; a pose at x = 0.5 and a trajectory to x = 1
    from t = 0.5 s, both received at the given log times."""
    n = 100
    stamps = np.arange(n, dtype=np.int64) * 10_000_000
    odometry = OdometrySeries(stamp_ns=stamps, log_ns=stamps + 1_000_000_000,
                              position=np.tile([0.0, 0.0, 5.0], (n, 1)), attitude=np.tile(LEVEL, (n, 1)),
                              velocity_body=np.zeros((n, 3)), angular_velocity=np.zeros((n, 3)))
    pose = PoseSetpointMsg(log_ns=pose_log_ns, stamp_ns=0, position=np.array([0.5, 0.0, 5.0]), attitude=LEVEL)
    point = TrajectoryPointData(time_from_start_ns=0, position=np.array([1.0, 0.0, 5.0]), velocity=np.zeros(3),
                                acceleration=np.zeros(3), attitude=LEVEL, body_rate=np.zeros(3),
                                body_acceleration=np.zeros(3))
    trajectory = TrajectoryMsg(log_ns=trajectory_log_ns, stamp_ns=500_000_000, points=(point,))
    return SessionData(bag_path="", storage="test", namespace="/v", topics={}, odometry=odometry,
                       pose_setpoints=[pose], trajectories=[trajectory])


def test_a_pose_then_a_trajectory_before_the_same_sample_are_both_applied() -> None:
    airframe = load_airframe(airframe_path("paper_hexrotor"))
    trace = flight_trace(_session(pose_log_ns=100, trajectory_log_ns=200), airframe)
    before, after = trace.t < 0.5, trace.t >= 0.5
    np.testing.assert_allclose(trace.reference_position[before, 0], 0.5)  # the pose until the trajectory is due
    np.testing.assert_allclose(trace.reference_position[after, 0], 1.0)
    assert set(trace.reference_kind) == {POSE, TRAJECTORY}


def test_a_pose_received_after_the_trajectory_replaces_it() -> None:
    airframe = load_airframe(airframe_path("paper_hexrotor"))
    trace = flight_trace(_session(pose_log_ns=200, trajectory_log_ns=100), airframe)
    np.testing.assert_allclose(trace.reference_position[:, 0], 0.5)
    assert set(trace.reference_kind) == {POSE}

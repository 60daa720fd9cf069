"""The message boundary (nodes.convert): frames checked on every input that has one, round trips exact."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("nav_msgs")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from hexrotor_control.model.airframe import load_airframe  # noqa: E402
from hexrotor_control.model.params import airframe_path  # noqa: E402
from hexrotor_control.model.state import VehicleState  # noqa: E402
from hexrotor_control.nodes.convert import (  # noqa: E402
    COMMAND_MODES,
    InvalidMessage,
    TrajectoryPoint,
    allocation_status_to_msg,
    odom_from_msg,
    odom_to_msg,
    pose_setpoint_from_msg,
    pose_setpoint_to_msg,
    rotor_command_from_msg,
    rotor_command_to_msg,
    rotor_state_from_msg,
    rotor_state_to_msg,
    trajectory_from_msg,
    trajectory_to_msg,
    wrench_from_msg,
    wrench_to_msg,
)
from scipy.spatial.transform import Rotation  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint  # noqa: E402

FIXED = load_airframe(airframe_path("paper_hexrotor"))
VARIABLE = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
STATE = VehicleState(position=np.array([1.0, -2.0, 3.0]), velocity=np.array([0.5, 0.25, -1.0]),
                     attitude=Rotation.from_rotvec([0.3, -0.2, 1.0]).as_quat(), angular_velocity=np.array([0.1, 0.2, 0.3]))


def test_odometry_round_trip_and_frames() -> None:
    msg = odom_to_msg(123, STATE)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    stamp, state = odom_from_msg(msg)
    assert stamp == 123
    np.testing.assert_allclose(state.velocity, STATE.velocity, atol=1e-12)  # world -> base_link -> world
    np.testing.assert_array_equal(state.position, STATE.position)
    msg.header.frame_id, msg.child_frame_id = "", ""
    odom_from_msg(msg)  # an empty frame id means the expected one
    msg.header.frame_id = "map"
    with pytest.raises(InvalidMessage, match="odom is in frame 'map', expected 'odom'"):
        odom_from_msg(msg)
    msg.header.frame_id, msg.child_frame_id = "odom", "imu_link"
    with pytest.raises(InvalidMessage, match="odom child is in frame 'imu_link', expected 'base_link'"):
        odom_from_msg(msg)
    odom_from_msg(msg, "odom", "imu_link")  # the allocator passes its configured frames


def test_setpoints_in_another_frame_are_refused() -> None:
    pose = PoseStamped()
    pose.header.frame_id = "base_link"  # a body-frame (0, 0, 0) is not the world origin
    with pytest.raises(InvalidMessage, match="setpoint is in frame 'base_link', expected 'odom'"):
        pose_setpoint_from_msg(pose)
    pose.header.frame_id = ""
    pose.pose.orientation.w = 0.0  # the message default is the identity (w = 1): all-zero must be asked for
    assert pose_setpoint_from_msg(pose).attitude is None  # all-zero: level, current yaw
    trajectory = MultiDOFJointTrajectory()
    trajectory.header.frame_id = "map"
    trajectory.points.append(MultiDOFJointTrajectoryPoint())
    with pytest.raises(InvalidMessage, match="trajectory is in frame 'map', expected 'odom'"):
        trajectory_from_msg(trajectory)


def test_wrench_frame_is_checked_when_given() -> None:
    msg = wrench_to_msg(5, "odom", np.array([1.0, 2.0, 3.0]), np.zeros(3))
    assert wrench_from_msg(msg, "force_cmd", "odom")[0] == 5
    with pytest.raises(InvalidMessage, match="torque_cmd is in frame 'odom', expected 'base_link'"):
        wrench_from_msg(msg, "torque_cmd", "base_link")


@pytest.mark.parametrize("airframe", [FIXED, VARIABLE], ids=["fixed_pitch", "variable_pitch"])
def test_rotor_messages_round_trip(airframe) -> None:
    values = np.linspace(0.1, 0.4, airframe.rotor_count)
    command = rotor_command_to_msg(7, "base_link", COMMAND_MODES[airframe.rotor_kind], values)
    stamp, decoded = rotor_command_from_msg(command, airframe)
    assert stamp == 7 and decoded.tolist() == values.tolist()
    state = rotor_state_to_msg(7, airframe, values)
    assert state.name[0] == "rotor_1" and state.header.frame_id == "base_link"
    assert rotor_state_from_msg(state, airframe).tolist() == values.tolist()
    status = allocation_status_to_msg(command.header, np.arange(6.0), -np.arange(6.0), values > 0.2, True, False,
                                      "exact", "", 1e-4)
    assert status.header.stamp == command.header.stamp and list(status.saturated) == (values > 0.2).tolist()
    assert (status.demanded.torque.z, status.achieved.force.x) == (5.0, -0.0)


def test_pose_setpoint_round_trip_and_the_level_request() -> None:
    q = Rotation.from_rotvec([0.1, 0.2, 0.3]).as_quat()
    msg = pose_setpoint_to_msg([1.0, -1.7, 5.0], q, 42)
    assert msg.header.frame_id == "odom" and msg.header.stamp.nanosec == 42
    decoded = pose_setpoint_from_msg(msg)
    assert decoded.position.tolist() == [1.0, -1.7, 5.0]
    np.testing.assert_allclose(decoded.attitude, q, rtol=0, atol=1e-15)  # renormalised on the way in
    assert pose_setpoint_from_msg(pose_setpoint_to_msg([0.0, 0.0, 1.0], None)).attitude is None  # level, current yaw


@pytest.mark.parametrize("airframe,bad,reason", [
    (FIXED, -900.0, r"rotor 2: -900 rad/s is outside the airframe's command range \[0, 900\] rad/s"),
    (FIXED, 1e6, r"rotor 2: 1e\+06 rad/s is outside the airframe's command range \[0, 900\] rad/s"),
    (FIXED, 900.001, r"rotor 2: 900\.001 rad/s is outside"),
    (VARIABLE, 0.6, r"rotor 2: 0\.6 rad is outside the airframe's command range \[-0\.5, 0\.5\] rad"),
], ids=["negative", "1e6", "just_above", "pitch"])
def test_rotor_command_outside_the_command_range_is_refused(airframe, bad: float, reason: str) -> None:
    values = np.clip(np.full(airframe.rotor_count, 0.3), airframe.command_min, airframe.command_max)
    values[1] = bad
    command = rotor_command_to_msg(7, "base_link", COMMAND_MODES[airframe.rotor_kind], values)
    with pytest.raises(InvalidMessage, match=reason):
        rotor_command_from_msg(command, airframe)


def test_rotor_command_at_the_limits_with_round_off_is_accepted() -> None:
    low, high = FIXED.command_min, FIXED.command_max
    edge = np.where(np.arange(FIXED.rotor_count) % 2 == 0, low - 1e-7, high * (1.0 + 5e-10))  # within 1e-9 of 900
    command = rotor_command_to_msg(7, "base_link", COMMAND_MODES["fixed_pitch"], edge)
    assert rotor_command_from_msg(command, FIXED)[1].tolist() == edge.tolist()  # passed on as sent, not clipped
    command.values[0] = -1e-6  # 0 has no size to be relative to: 1e-9 of the range's larger limit (900) is the slack
    with pytest.raises(InvalidMessage, match="rotor 1: -1e-06 rad/s"):
        rotor_command_from_msg(command, FIXED)
    command.values = [-5.0, 1000.0, 1.0, 1.0, 1.0, 1.0]
    with pytest.raises(InvalidMessage, match=r"rotor 1: -5 rad/s .*; rotor 2: 1000 rad/s"):  # every rotor named
        rotor_command_from_msg(command, FIXED)


def test_trajectory_round_trip_with_feed_forward_and_the_level_request() -> None:
    rng = np.random.default_rng(3)
    points = [TrajectoryPoint(time_from_start_ns=k * 20_000_000 + (1_500_000_000 if k == 2 else 0),
                              position=rng.normal(size=3), velocity=rng.normal(size=3), acceleration=rng.normal(size=3),
                              attitude=None if k == 1 else Rotation.from_rotvec(rng.normal(size=3)).as_quat(),
                              body_rate=rng.normal(size=3), body_acceleration=rng.normal(size=3)) for k in range(3)]
    msg = trajectory_to_msg(4_000_000_001, points)
    assert msg.header.frame_id == "odom" and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (4, 1)
    assert (msg.points[2].time_from_start.sec, msg.points[2].time_from_start.nanosec) == (1, 540_000_000)
    decoded = trajectory_from_msg(msg)
    assert len(decoded) == len(points)
    for sent, got in zip(points, decoded):
        assert got.time_from_start_ns == sent.time_from_start_ns
        for name in ("position", "velocity", "acceleration", "body_rate", "body_acceleration"):
            assert getattr(got, name).tolist() == getattr(sent, name).tolist(), name  # float64 on the wire: exact
        if sent.attitude is None:
            assert got.attitude is None  # sent as the all-zero quaternion: "level, current yaw"
        else:
            np.testing.assert_allclose(got.attitude, sent.attitude, rtol=0, atol=1e-15)

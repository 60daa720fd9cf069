"""The controller nodes' flight envelope, frame checks and bounded work per message (in-process rclpy).

Uses the rig of ``test_controller_nodes.py`` (nodes and a probe in one EventsExecutor spun from
the test thread, own DDS domain, bounded waits).
"""
from __future__ import annotations

import math
import struct
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support import FIXED

rclpy = pytest.importorskip("rclpy")

from hexrotor_control.control.envelope import default_envelope, envelope_params  # noqa: E402
from hexrotor_control.control.laws import PositionController, PositionReference  # noqa: E402
from hexrotor_control.model.geometry import level_attitude, reference_plane_normal  # noqa: E402
from hexrotor_control.nodes.attitude_controller import AttitudeControllerNode  # noqa: E402
from hexrotor_control.nodes.controller_node import (  # noqa: E402
    MAX_TRAJECTORY_POINTS_DEFAULT,
    _PointBudget,
    cdr_trajectory_point_count,
)
from hexrotor_control.nodes.convert import odom_to_msg, pose_setpoint_to_msg  # noqa: E402
from hexrotor_control.nodes.position_controller import PositionControllerNode  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from test_controller_nodes import DT, T0, Rig, force, position_gains, state, trajectory_msg  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402

pytestmark = pytest.mark.ros

ENVELOPE = default_envelope(FIXED)
LEVEL = level_attitude(0.0, reference_plane_normal(FIXED))


@pytest.fixture
def rig(rclpy_context: Any):
    r = Rig(rclpy_context)
    try:
        yield r
    finally:
        r.close()


def limited_force(vehicle, reference: PositionReference, t: float = 0.0) -> np.ndarray:
    """The position law the node flies: eq. 53 within the shipped envelope."""
    return PositionController.from_airframe(FIXED, position_gains(), ENVELOPE).update(t, vehicle, reference).force


def publish_pose(rig: Rig, position, frame: str = "odom") -> None:
    msg = pose_setpoint_to_msg(np.array(position, float), None)
    msg.header.frame_id = frame
    rig.pose.publish(msg)


def accepted(rig: Rig, node: Any, publish) -> None:
    before = node.tracker.revision
    publish()
    rig.spin_until(lambda: node.tracker.revision > before, what="setpoint accepted")


def trajectory_bytes(count: int, period_ns: int = 10_000_000, position=(1.0, 0.0, 1.0)) -> bytes:
    """A serialized trajectory of ``count`` one-joint points ``period_ns`` apart, built fast by
    repeating the CDR bytes of a second point (from the second point on, every point is 184 bytes
    and aligns alike; the first saves 4 bytes of padding)."""
    spec = {"p": position, "v": (0.1, 0.0, 0.0), "q": tuple(LEVEL)}  # explicit attitudes (see the linearity test)
    header, one, two = (serialize_message(trajectory_msg(0, [{"t": float(k), **spec} for k in range(n)]))
                        for n in (0, 1, 2))
    point = two[len(one):]
    later = np.frombuffer(point * (count - 1), dtype=np.uint8).reshape(count - 1, len(point)).copy()
    sec, nanosec = np.divmod(np.arange(1, count, dtype=np.int64) * period_ns, 1_000_000_000)
    later[:, -8:-4] = sec.astype("<i4").view(np.uint8).reshape(-1, 4)  # time_from_start: the last field
    later[:, -4:] = nanosec.astype("<u4").view(np.uint8).reshape(-1, 4)
    at = len(header) - 4  # the point count
    return one[:at] + struct.pack("<I", count) + one[len(header):] + later.tobytes()


# ---------------------------------------------------------------- envelope parameters
def test_both_nodes_declare_the_shipped_envelope(rig: Rig) -> None:
    position = rig.add(PositionControllerNode)
    attitude = rig.add(AttitudeControllerNode)
    for node in (position, attitude):
        for name, value in envelope_params().items():
            assert node.get_parameter(name).value == value
        assert node.envelope == ENVELOPE
        assert node.get_parameter("max_trajectory_points").value == MAX_TRAJECTORY_POINTS_DEFAULT
    assert position.controller.envelope == ENVELOPE


def test_live_envelope_changes_are_validated_and_applied(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    for name, value, reason in (
            ("envelope.fence.max", [50.0, 50.0, -1.0], "envelope.fence.min: z min 0 m must be below envelope.fence.max"),
            ("envelope.max_speed.horizontal", -2.0, "envelope.max_speed.horizontal: must be a positive number"),
            ("envelope.max_acceleration.vertical_up", 40.0, "beyond what airframe 'paper_hexrotor' can give"),
            ("envelope.max_attitude_rate", math.nan, "envelope.max_attitude_rate: is NaN or Inf"),
            ("max_trajectory_points", 0, "max_trajectory_points: must be >= 1"),
            ("max_trajectory_points", 10**6, "max_trajectory_points: must be <= 10000"),
            ("damping_ratio", 0.0, "damping_ratio=0")):  # the stability check refuses it first
        old = node.get_parameter(name).value
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and reason in result.reason, (name, result.reason)
        assert node.get_parameter(name).value == old
    assert node.envelope == ENVELOPE and node.controller.envelope == ENVELOPE
    (result,) = node.set_parameters([Parameter("envelope.max_speed.horizontal", value=1.0)])
    assert result.successful
    assert node.envelope.max_speed_horizontal == 1.0 and node.controller.envelope is node.envelope
    vehicle = state(position=(0.0, 0.0, 1.0))
    rig.send_pose((10.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0))
    (msg,) = rig.send_odom(T0, vehicle)
    # v_sp = 1 m/s: a = 2 xi c (v_sp - 0) along x
    gains = position_gains()
    assert force(msg)[0] == pytest.approx(FIXED.mass * 2.0 * gains.damping_ratio * gains.natural_frequency, rel=1e-12)


def test_slew_rate_above_the_envelope_attitude_rate_is_refused(rig: Rig) -> None:
    node = rig.add(AttitudeControllerNode)
    (result,) = node.set_parameters([Parameter("slew.max_rate", value=5.0)])
    assert not result.successful and "slew.max_rate: 5 rad/s is above envelope.max_attitude_rate (3.84 rad/s)" \
        in result.reason
    (result,) = node.set_parameters([Parameter("envelope.max_attitude_rate", value=0.1)])  # below slew.max_rate 0.5
    assert not result.successful and "slew.max_rate" in result.reason
    assert node.envelope.max_attitude_rate == ENVELOPE.max_attitude_rate


def test_bad_envelope_at_start_names_the_parameter(rig: Rig) -> None:
    with pytest.raises(ValueError, match="^envelope.fence.min: x min 5 m must be below envelope.fence.max x 5 m"):
        rig.add(PositionControllerNode, listens=False,
                parameter_overrides=[Parameter("envelope.fence.min", value=[5.0, -50.0, 0.0]),
                                     Parameter("envelope.fence.max", value=[5.0, 50.0, 30.0])])


# ---------------------------------------------------------------- the fence
def test_pose_outside_the_fence_is_clamped_with_a_warning_naming_both(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    rig.add(AttitudeControllerNode)
    rig.send_pose((1000.0, 20.0, -5.0), (0.0, 0.0, 0.0, 1.0))
    log = rig.wait_log(node, "setpoint/pose at (1000, 20, -5) m is outside the fence")
    assert log.level == Log.WARN and "clamped to (50, 20, 0) m" in log.msg
    assert "(-50, -50, 0)..(50, 50, 30) m" in log.msg
    vehicle = state(position=(0.0, 0.0, 1.0))
    (msg,) = rig.send_odom(T0, vehicle)
    expected = limited_force(vehicle, PositionReference(position=np.array([50.0, 20.0, 0.0])))
    np.testing.assert_allclose(force(msg), expected, rtol=1e-12, atol=1e-9)
    assert not any("outside the fence" in m.msg and m.name.endswith("attitude_controller") for m in rig.logs)


@pytest.mark.parametrize("far", [1e300, 1e308])
def test_absurd_pose_is_clamped_and_the_force_is_finite(rig: Rig, far: float) -> None:
    node = rig.add(PositionControllerNode)
    rig.send_pose((far, -far, far), (0.0, 0.0, 0.0, 1.0))
    rig.wait_log(node, "clamped to (50, -50, 30) m")
    vehicle = state(position=(0.0, 0.0, 1.0))
    (msg,) = rig.send_odom(T0, vehicle)
    assert np.all(np.isfinite(force(msg)))
    np.testing.assert_allclose(force(msg), limited_force(vehicle, PositionReference(np.array([50.0, -50.0, 30.0]))),
                               rtol=1e-12, atol=1e-9)
    acceleration = force(msg) / FIXED.mass - [0.0, 0.0, FIXED.gravity]
    assert math.hypot(*acceleration[:2]) <= ENVELOPE.max_acceleration_horizontal + 1e-9


def test_trajectory_points_outside_the_fence_are_clamped_their_feed_forward_dropped(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    vehicle = state(position=(0.0, 0.0, 1.0))
    rig.send_odom(T0, vehicle)
    points = [{"t": 0.0, "p": (1.0, 0.0, 1.0), "v": (0.5, 0.0, 0.0), "a": (0.1, 0.0, 0.0)},
              {"t": 1.0, "p": (0.0, 80.0, 1.0), "v": (0.0, 2.0, 0.0), "a": (0.0, 0.3, 0.0)}]
    accepted(rig, node, lambda: rig.trajectory.publish(trajectory_msg(T0 + DT, points)))
    log = rig.wait_log(node, "setpoint/trajectory: 1 of 2 points outside the fence")
    assert "point 1 at (0, 80, 1) m clamped to (0, 50, 1) m" in log.msg and "feed-forward dropped" in log.msg
    inside = PositionReference(np.array([1.0, 0.0, 1.0]), np.array([0.5, 0.0, 0.0]), np.array([0.1, 0.0, 0.0]))
    clamped = PositionReference(position=np.array([0.0, 50.0, 1.0]))
    for stamp, reference in ((T0 + DT, inside), (T0 + 101 * DT, clamped)):
        (msg,) = rig.send_odom(stamp, vehicle)
        np.testing.assert_allclose(force(msg), limited_force(vehicle, reference), rtol=1e-12, atol=1e-9)


def test_trajectory_body_rate_above_the_envelope_is_scaled_to_it(rig: Rig) -> None:
    node = rig.add(AttitudeControllerNode)
    rig.send_odom(T0, state(), ("torque_cmd",))
    points = [{"t": 0.0, "p": (0.0, 0.0, 1.0), "q": tuple(LEVEL), "w": (30.0, 40.0, 0.0)}]  # a hoverable attitude
    accepted(rig, node, lambda: rig.trajectory.publish(trajectory_msg(T0 + DT, points)))
    log = rig.wait_log(node, "body rate (30, 40, 0) rad/s is above envelope.max_attitude_rate (3.84 rad/s)")
    assert log.level == Log.WARN
    rate = node.tracker.sample(T0 + DT).attitude.angular_velocity
    np.testing.assert_allclose(rate, np.array([0.6, 0.8, 0.0]) * ENVELOPE.max_attitude_rate, rtol=1e-12)


# ---------------------------------------------------------------- frames
@pytest.mark.parametrize("frame", ["base_link", "map"])
def test_setpoints_in_another_frame_are_refused_with_the_reason(rig: Rig, frame: str) -> None:
    node = rig.add(PositionControllerNode)
    vehicle = state(position=(0.0, 0.0, 2.0))
    rig.send_odom(T0, vehicle)  # holds (0, 0, 2)
    publish_pose(rig, (0.0, 0.0, 0.0), frame)  # a body-frame origin is not the world origin
    assert f"setpoint is in frame '{frame}', expected 'odom'" in rig.wait_log(node, "setpoint/pose rejected").msg
    bad = trajectory_msg(0, [{"t": 0.0, "p": (0.0, 0.0, 0.0)}])
    bad.header.frame_id = frame
    rig.trajectory.publish(bad)
    assert f"trajectory is in frame '{frame}', expected 'odom'" in rig.wait_log(
        node, "setpoint/trajectory rejected").msg
    assert node.tracker.revision == 0
    (msg,) = rig.send_odom(T0 + DT, vehicle)
    np.testing.assert_allclose(force(msg), limited_force(vehicle, PositionReference(np.array([0.0, 0.0, 2.0]))),
                               atol=1e-9)
    accepted(rig, node, lambda: publish_pose(rig, (1.0, 0.0, 2.0), ""))  # an empty frame id is the world frame


# ---------------------------------------------------------------- bounded work per message
def test_point_count_read_from_the_cdr_header_matches() -> None:
    for frame, joints, count in (("", [], 0), ("odom", ["base_link"], 3), ("od", ["a", "bc", "def", ""], 7),
                                 ("odom_frame_x", ["base_link"] * 5, 1)):
        msg = trajectory_msg(0, [{"t": k, "p": (0.0, 0.0, 0.0)} for k in range(count)])
        msg.header.frame_id, msg.joint_names = frame, joints
        assert cdr_trajectory_point_count(serialize_message(msg), 100) == count
    raw = trajectory_bytes(2000)
    assert cdr_trajectory_point_count(raw, 10) == 2000
    assert len(deserialize_message(raw, MultiDOFJointTrajectory).points) == 2000  # the test's bytes are real CDR
    assert cdr_trajectory_point_count(b"\x00\x03" + raw[2:], 10) is None  # not plain CDR: unknown
    with pytest.raises(ValueError, match="truncated"):
        cdr_trajectory_point_count(raw[:30], 10)
    msg = trajectory_msg(0, [])
    msg.joint_names = ["j"] * 50
    with pytest.raises(ValueError, match="50 joint names"):
        cdr_trajectory_point_count(serialize_message(msg), 10)


def test_an_oversized_trajectory_is_refused_unread(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    vehicle = state()
    rig.send_odom(T0, vehicle)
    raw = trajectory_bytes(100_000)  # 18.4 MB
    started = time.perf_counter()
    node._on_trajectory(raw)  # the subscription callback itself
    refuse_time = time.perf_counter() - started
    log = rig.wait_log(node, "setpoint/trajectory rejected")
    assert "trajectory has 100000 points, more than max_trajectory_points (1000): refused unread" in log.msg
    assert refuse_time < 0.05  # the header only: ~20 us, 1-3 ms with the first log line
    assert node.setpoint_parses == 0 and node.tracker.revision == 0 and node.trajectories_refused_unread == 1
    rig.trajectory.publish(trajectory_bytes(1001))  # over DDS, one point too many (its log line is rate-limited)
    rig.spin_until(lambda: node.trajectories_refused_unread == 2, what="refusal of 1001 points")
    rig.trajectory.publish(trajectory_bytes(1000))
    rig.spin_until(lambda: node.tracker.revision == 1, what="1000 points accepted")
    rig.send_odom(T0 + DT, vehicle)


def test_trajectory_check_and_store_is_linear_in_its_size(rig: Rig) -> None:
    node = rig.add(PositionControllerNode, parameter_overrides=[Parameter("max_trajectory_points", value=10000)])
    rig.send_odom(T0, state())

    def apply_time(count: int) -> float:
        raw = trajectory_bytes(count)
        before = node.tracker.revision
        node._on_trajectory(raw)
        node._trajectory_budget = _PointBudget(10000, time.monotonic())  # a full budget for each
        started = time.perf_counter()
        node._apply_setpoint()  # deserialize, check, fence, store
        elapsed = time.perf_counter() - started
        assert node.tracker.revision == before + 1
        return elapsed

    apply_time(500)  # warm-up
    small = min(apply_time(1000) for _ in range(2))
    large = min(apply_time(10000) for _ in range(2))
    print(f"trajectory accept: 1000 points {small * 1e3:.1f} ms, 10000 points {large * 1e3:.1f} ms")
    assert large < 30.0 * small  # linear: x10 (quadratic would be x100); measured x9-11, 0.1-0.18 ms a point
    assert node.tracker.sample(T0 + 10**9 * 99).position.position[0] == 1.0  # the last point is held


def test_trajectory_parse_budget() -> None:
    budget = _PointBudget(1000, now=0.0)
    assert budget.take(1000, 0.0)  # a full bucket takes the largest trajectory
    assert not budget.take(600, 0.5)  # 500 refilled
    assert budget.take(600, 0.6)
    budget.capacity = 100  # lowered live below a waiting trajectory: it passes once the bucket is full
    assert budget.take(600, 10.0) and not budget.take(1, 10.0)


def test_newest_setpoint_wins_and_is_parsed_once_at_the_next_odometry(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    vehicle = state()
    rig.send_odom(T0, vehicle)
    parses = node.setpoint_parses
    node._on_pose(serialize_message(pose_setpoint_to_msg(np.array([5.0, 0.0, 1.0]), None)))
    node._on_trajectory(serialize_message(trajectory_msg(0, [{"t": 0.0, "p": (6.0, 0.0, 1.0)}])))
    node._on_pose(serialize_message(pose_setpoint_to_msg(np.array([7.0, 0.0, 1.0]), None)))
    (msg,) = rig.send_odom(T0 + DT, vehicle)
    assert node.setpoint_parses == parses + 1
    np.testing.assert_allclose(force(msg), limited_force(vehicle, PositionReference(np.array([7.0, 0.0, 1.0]))),
                               atol=1e-9)


def test_a_pose_under_a_newer_trajectory_stays_until_its_first_point(rig: Rig) -> None:
    """Pose, then a trajectory due 1 s later, both before the next odometry (as `hexrotor fly` sends
    them): the pose is flown until the trajectory's first point is due, as if parsed on arrival."""
    node = rig.add(PositionControllerNode)
    vehicle = state()
    rig.send_odom(T0, vehicle)
    parses = node.setpoint_parses
    node._on_pose(serialize_message(pose_setpoint_to_msg(np.array([5.0, 0.0, 1.0]), None)))
    node._on_trajectory(serialize_message(trajectory_msg(T0 + 10**9, [{"t": 0.0, "p": (6.0, 0.0, 1.0)}])))
    rig.send_odom(T0 + DT, vehicle)
    assert node.setpoint_parses == parses + 2  # the pose, then the trajectory
    assert node.tracker.sample(T0 + DT).position.position[0] == 5.0
    assert node.tracker.sample(T0 + 10**9).position.position[0] == 6.0


def test_a_setpoint_flood_is_parsed_once_per_control_period(rclpy_context: Any) -> None:
    """The callbacks themselves, in the order a flood delivers them: 10 poses per odometry sample."""
    node = PositionControllerNode(context=rclpy_context)
    try:
        raws = [serialize_message(pose_setpoint_to_msg(np.array([1.0 + 1e-4 * k, 0.0, 1.0]), None))
                for k in range(2000)]
        pose_time = 0.0
        for k in range(200):
            started = time.perf_counter()
            for raw in raws[10 * k:10 * k + 10]:
                node._on_pose(raw)
            pose_time += time.perf_counter() - started
            stamp = T0 + (k + 1) * 5_000_000
            node._on_odom(serialize_message(odom_to_msg(stamp, state())))  # taken raw
            assert node._last_answer is not None and node._last_answer[0] == stamp  # answered
            assert node.setpoint_parses == k + 1  # one parse per control period, the newest pose
            assert node.tracker.sample(stamp).position.position[0] == pytest.approx(1.0 + 1e-4 * (10 * k + 9))
        print(f"flood callbacks: {pose_time / 2000 * 1e6:.1f} us a pose message")
        assert pose_time / 2000 < 1e-4  # storing the bytes only (measured a few us)
    finally:
        node.destroy_node()


def test_a_setpoint_flood_does_not_starve_odometry(rclpy_context: Any, processes: Any, ros_namespace: str) -> None:
    """2 kHz poses from another process while 200 odometry samples go out at up to 200 Hz, each once
    the previous one is answered (lockstep): every sample answered, promptly."""
    rig = Rig(rclpy_context, namespace=ros_namespace)
    try:
        position = rig.add(PositionControllerNode, namespace=ros_namespace)
        attitude = rig.add(AttitudeControllerNode, namespace=ros_namespace)
        flood = processes.python("flood", str(Path(__file__).with_name("flood_publisher.py")), ros_namespace,
                                 "2000", "200", "200", str(T0))
        rig.spin_until(lambda: flood.poll() is not None, 60.0, what="the flood publisher to finish")
        report = processes.log("flood").split()
        assert flood.returncode == 0 and report[0] == "sent", processes.log("flood")  # no sample lost
        poses, samples, seconds, worst = int(report[1]), int(report[2]), float(report[3]), float(report[4])
        parses = (position.setpoint_parses, attitude.setpoint_parses)
        print(f"flood over DDS: {poses} poses, {samples} odometry samples answered in {seconds:.2f} s "
              f"({samples / seconds:.0f} Hz), worst answer {worst * 1e3:.1f} ms; setpoints parsed {parses}")
        assert samples == 200 and poses >= 2000 * seconds * 0.9
        # Measured: 11-14 ms on a quiet 2-core machine, 0.32 s with every core kept busy (make test-load);
        # parsing every pose instead leaves a sample unanswered for 2 s within the first 10 (the
        # starvation this guards against): the bound sits between, far from both
        assert worst < 1.0
        ticks = (seconds + 3.0) / 0.05  # the watchdog tick (20 Hz) also applies a waiting setpoint
        assert all(count <= samples + ticks for count in parses)  # not one parse per pose
    finally:
        rig.close()

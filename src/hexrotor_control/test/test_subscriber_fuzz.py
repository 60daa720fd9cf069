"""Bounded fuzz of every subscriber of the controllers and the allocator (hypothesis, in-process).

Each node is built once; its subscription callbacks are called directly with generated messages
(NaN/Inf/huge numbers, non-unit and zero quaternions, foreign frames, wrong lengths, arbitrary
stamps, truncated or random bytes for the raw setpoint subscriptions), each followed by a valid
odometry sample so the node answers. Nothing may escape a callback, and every output must be
finite and inside the flight envelope (force) or the command limits (rotor_cmd).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped  # noqa: E402
from hexrotor_control.control.envelope import default_envelope  # noqa: E402
from hexrotor_control.model.airframe import load_airframe  # noqa: E402
from hexrotor_control.model.geometry import level_attitude  # noqa: E402
from hexrotor_control.model.params import default_airframe_path  # noqa: E402
from hexrotor_control.model.state import VehicleState  # noqa: E402
from hexrotor_control.nodes.allocator import AllocatorNode  # noqa: E402
from hexrotor_control.nodes.attitude_controller import AttitudeControllerNode  # noqa: E402
from hexrotor_control.nodes.convert import odom_to_msg, wrench_to_msg  # noqa: E402
from hexrotor_control.nodes.position_controller import PositionControllerNode  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.fuzz]

AIRFRAME = load_airframe(default_airframe_path())
LEVEL = level_attitude(0.0, AIRFRAME)
ENVELOPE = default_envelope(AIRFRAME)
EXAMPLES = 2000  # per subscriber
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

numbers = st.one_of(st.floats(-10.0, 10.0), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 1e300, -1e308, math.inf, -math.inf, math.nan]))
frames = st.one_of(st.sampled_from(["odom", "base_link", "map", "", "world", "odom "]), st.text(max_size=8))
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))


def set_vector(target: Any, values: tuple[float, ...]) -> None:
    target.x, target.y, target.z = values


def set_quaternion(target: Any, values: tuple[float, ...]) -> None:
    target.x, target.y, target.z, target.w = values


vectors = st.tuples(numbers, numbers, numbers)
quaternions = st.one_of(st.tuples(numbers, numbers, numbers, numbers),
                        st.just(tuple(LEVEL)), st.just((0.0, 0.0, 0.0, 0.0)), st.just((0.0, 0.0, 0.0, 1.0)))


@st.composite
def odometry(draw) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = draw(stamps)
    msg.header.frame_id, msg.child_frame_id = draw(frames), draw(frames)
    set_vector(msg.pose.pose.position, draw(vectors))
    set_quaternion(msg.pose.pose.orientation, draw(quaternions))
    set_vector(msg.twist.twist.linear, draw(vectors))
    set_vector(msg.twist.twist.angular, draw(vectors))
    return msg


@st.composite
def odometry_bytes(draw) -> bytes:
    """Odometry as the nodes take it (raw): serialized, or truncated / corrupted / random bytes."""
    return mangle(draw, serialize_message(draw(odometry())))


@st.composite
def pose_bytes(draw) -> bytes:
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = draw(stamps)
    msg.header.frame_id = draw(frames)
    set_vector(msg.pose.position, draw(vectors))
    set_quaternion(msg.pose.orientation, draw(quaternions))
    return mangle(draw, serialize_message(msg))


@st.composite
def trajectory_bytes(draw) -> bytes:
    msg = MultiDOFJointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = draw(stamps)
    msg.header.frame_id = draw(frames)
    msg.joint_names = draw(st.lists(st.sampled_from(["base_link", "x"]), max_size=2))
    for _ in range(draw(st.integers(0, 4))):
        point = MultiDOFJointTrajectoryPoint()
        for _ in range(draw(st.integers(0, 2))):
            transform = Transform()
            set_vector(transform.translation, draw(vectors))
            set_quaternion(transform.rotation, draw(quaternions))
            point.transforms.append(transform)
        for field in ("velocities", "accelerations"):
            for _ in range(draw(st.integers(0, 2))):
                twist = Twist()
                set_vector(twist.linear, draw(vectors))
                set_vector(twist.angular, draw(vectors))
                getattr(point, field).append(twist)
        point.time_from_start.sec = draw(st.integers(0, 100))
        point.time_from_start.nanosec = draw(st.integers(0, 999_999_999))
        msg.points.append(point)
    return mangle(draw, serialize_message(msg))


def mangle(draw, data: bytes) -> bytes:
    """The serialized message, or a truncated / corrupted / random version of it."""
    how = draw(st.sampled_from(["as is", "as is", "truncated", "flipped", "random"]))
    if how == "truncated":
        return data[: draw(st.integers(0, len(data)))]
    if how == "flipped":
        index = draw(st.integers(0, len(data) - 1))
        return data[:index] + bytes([data[index] ^ draw(st.integers(1, 255))]) + data[index + 1:]
    if how == "random":
        return draw(st.binary(max_size=256))
    return data


@st.composite
def wrench(draw) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = draw(stamps)
    msg.header.frame_id = draw(frames)
    set_vector(msg.wrench.force, draw(vectors))
    set_vector(msg.wrench.torque, draw(vectors))
    return msg


@st.composite
def wrench_bytes(draw) -> bytes:
    """A wrench as the allocator takes it (raw): serialized, or truncated / corrupted / random bytes."""
    return mangle(draw, serialize_message(draw(wrench())))


@st.composite
def joint_state(draw) -> JointState:
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = draw(stamps)
    msg.name = [f"rotor_{i + 1}" for i in range(draw(st.integers(0, 8)))]
    msg.velocity = draw(st.lists(numbers, max_size=8))
    msg.position = draw(st.lists(numbers, max_size=8))
    return msg


class Captured:
    """A node's publisher with ``publish`` replaced by a recorder."""

    def __init__(self, publisher: Any) -> None:
        self.messages: list[Any] = []
        publisher.publish = self.messages.append


HOVERING = VehicleState(position=np.array([0.0, 0.0, 2.0]), attitude=LEVEL)


class Clock:
    """Strictly increasing valid odometry stamps, after any fuzzed ones."""

    def __init__(self) -> None:
        self.ns = 10**18

    def next(self) -> int:
        self.ns += 5_000_000
        return self.ns


def check_force(msg: WrenchStamped) -> None:
    f = np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z])
    assert np.all(np.isfinite(f)), f
    acceleration = f / AIRFRAME.mass - np.array([0.0, 0.0, AIRFRAME.gravity])
    slack = 1e-9 + 1e-9 * np.abs(acceleration).max()
    assert np.linalg.norm(acceleration[:2]) <= ENVELOPE.max_acceleration_horizontal + slack, acceleration
    assert -ENVELOPE.max_acceleration_down - slack <= acceleration[2], acceleration
    assert acceleration[2] <= ENVELOPE.max_acceleration_up + slack, acceleration


def check_torque(msg: WrenchStamped) -> None:
    t = np.array([msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z])
    assert np.all(np.isfinite(t)), t


CONTROLLER_INPUTS = {"odom": odometry_bytes(), "setpoint/pose": pose_bytes(), "setpoint/trajectory": trajectory_bytes()}


@pytest.mark.parametrize("topic", sorted(CONTROLLER_INPUTS))
@pytest.mark.parametrize(("node_class", "check"), [(PositionControllerNode, check_force),
                                                   (AttitudeControllerNode, check_torque)],
                         ids=["position_controller", "attitude_controller"])
def test_controller_subscribers_survive_fuzz_and_answer_within_the_envelope(rclpy_context, node_class, check,
                                                                            topic) -> None:
    node = node_class(context=rclpy_context)
    out = Captured(node.output)
    clock = Clock()
    callback = {"odom": node._on_odom, "setpoint/pose": node._on_pose, "setpoint/trajectory": node._on_trajectory}[topic]

    @FUZZ
    @given(CONTROLLER_INPUTS[topic])
    def feed(msg) -> None:
        callback(msg)  # nothing may escape
        before = len(out.messages)
        node._on_odom(serialize_message(odom_to_msg(clock.next(), HOVERING)))
        assert len(out.messages) > before  # a valid odometry is always answered
        for answer in out.messages[before:]:
            check(answer)

    try:
        feed()
    finally:
        node.destroy_node()


ALLOCATOR_INPUTS = {"odom": odometry_bytes(), "force_cmd": wrench_bytes(), "torque_cmd": wrench_bytes(), "rotor_state": joint_state()}


@pytest.mark.parametrize("topic", sorted(ALLOCATOR_INPUTS))
def test_allocator_subscribers_survive_fuzz_and_command_within_limits(rclpy_context, topic: str) -> None:
    node = AllocatorNode(context=rclpy_context, parameter_overrides=[
        rclpy.parameter.Parameter("odom_timeout", value=2.0), rclpy.parameter.Parameter("wrench_timeout", value=2.0),
        rclpy.parameter.Parameter("failsafe.progress_timeout", value=2.0)])
    commands, statuses = Captured(node._rotor_pub), Captured(node._status_pub)
    clock = Clock()
    hover_force = np.array([0.0, 0.0, AIRFRAME.weight])
    callback = {"odom": node._on_odom, "rotor_state": node._on_rotor_state,
                "force_cmd": lambda m: node._on_wrench(m, "force_cmd"),
                "torque_cmd": lambda m: node._on_wrench(m, "torque_cmd")}[topic]

    def valid_sample() -> None:
        stamp = clock.next()
        node._on_odom(serialize_message(odom_to_msg(stamp, HOVERING)))
        node._on_wrench(serialize_message(wrench_to_msg(stamp, "odom", hover_force, np.zeros(3))), "force_cmd")
        node._on_wrench(serialize_message(wrench_to_msg(stamp, "base_link", np.zeros(3), np.zeros(3))), "torque_cmd")

    @FUZZ
    @given(ALLOCATOR_INPUTS[topic])
    def feed(msg) -> None:
        callback(msg)  # nothing may escape
        valid_sample()

    try:
        feed()
        assert commands.messages, "the allocator never answered"
        for command in commands.messages:
            values = np.array(command.values)
            assert values.size == AIRFRAME.rotor_count and np.all(np.isfinite(values))
            assert np.all(values >= AIRFRAME.command_min) and np.all(values <= AIRFRAME.command_max)
        for status in statuses.messages:
            w = status.achieved
            assert all(math.isfinite(v) for v in (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
    finally:
        node.destroy_node()

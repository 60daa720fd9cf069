"""position_controller / attitude_controller nodes: in-process rclpy against the math core.

Each test runs the nodes and a probe node in one EventsExecutor spun from the test thread
(publishing from another thread while an EventsExecutor spins blocks), on its own DDS domain.
Every wait is bounded; graph counts are waited on, never slept for.
"""
from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import control_params

from conftest import NodeRig, wait_for

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Duration  # noqa: E402
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped  # noqa: E402
from hexrotor_control.control.envelope import default_envelope
from hexrotor_control.control.laws import (
    AttitudeController,
    AttitudeGains,
    AttitudeReference,
    PositionController,
    PositionGains,
    PositionReference,
)
from hexrotor_control.control.parameters import ODOM_TIMEOUT_MAX, attitude_gains_from_params, position_gains_from_params
from hexrotor_control.control.setpoints import AttitudeShaper, SetpointTracker
from hexrotor_control.control.slew import AttitudeSlew, SlewLimits
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude, level_yaw, reference_plane_normal
from hexrotor_control.model.params import default_airframe_path
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.attitude_controller import AttitudeControllerNode
from hexrotor_control.nodes.common import SETPOINT_QOS, STREAM_QOS, node_main
from hexrotor_control.nodes.convert import TrajectoryPoint, odom_to_msg, set_stamp, stamp_ns
from hexrotor_control.nodes.position_controller import PositionControllerNode
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint  # noqa: E402

pytestmark = pytest.mark.ros

AIRFRAME = load_airframe(default_airframe_path())
NORMAL = reference_plane_normal(AIRFRAME)
T0 = 1_000_000_000_000  # ns: odometry stamps start at 1000 s
DT = 10_000_000  # ns: 100 Hz
TIMEOUT = 5.0  # s, every bounded wait (discovery is bimodal up to ~2.6 s)
ROSOUT_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


def position_gains() -> PositionGains:
    return position_gains_from_params(control_params("position_controller"))


def attitude_gains() -> AttitudeGains:
    return attitude_gains_from_params(control_params("attitude_controller"))


def tilted(yaw: float, roll: float = 0.2, pitch: float = -0.1) -> np.ndarray:
    """A non-level attitude whose level yaw is near ``yaw``."""
    return (Rotation.from_euler("z", yaw) * Rotation.from_euler("xy", [roll, pitch])
            * Rotation.from_quat(level_attitude(0.0, NORMAL))).as_quat()


def state(position=(0.0, 0.0, 1.0), velocity=(0.0, 0.0, 0.0), attitude=None, rate=(0.0, 0.0, 0.0)) -> VehicleState:
    return VehicleState(position=np.array(position, float), velocity=np.array(velocity, float),
                        attitude=np.array(attitude if attitude is not None else level_attitude(0.0, NORMAL), float),
                        angular_velocity=np.array(rate, float))


class Rig(NodeRig):
    """Controller nodes + a probe (publishers of the inputs, recorders of the outputs and /rosout)."""

    timeout = TIMEOUT

    def __init__(self, context: Any, namespace: str = "/hexrotor") -> None:
        super().__init__(context, namespace)
        self.listening: list[Any] = []
        self.odom = self.probe.create_publisher(Odometry, "odom", STREAM_QOS)
        self.pose = self.probe.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
        self.trajectory = self.probe.create_publisher(MultiDOFJointTrajectory, "setpoint/trajectory", SETPOINT_QOS)
        self.outputs: dict[str, list[WrenchStamped]] = {"force_cmd": [], "torque_cmd": []}
        for topic, received in self.outputs.items():
            self.probe.create_subscription(WrenchStamped, topic, received.append, STREAM_QOS)
        self.logs: list[Log] = []
        self.probe.create_subscription(Log, "/rosout", self.logs.append, ROSOUT_QOS)
        self.executor.add_node(self.probe)

    def add(self, node_class: type, listens: bool = True, **kwargs: Any) -> Any:
        """Start a controller node; ``listens``: it is in the probe's namespace (wait until it hears)."""
        node = self.add_node(node_class(context=self.context, **kwargs))
        if listens:
            self.listening.append(node)
            wait_for(lambda: self.odom.get_subscription_count() >= len(self.listening), TIMEOUT,
                     what="odom subscribers")
        return node

    def answer(self, topic: str, stamp: int) -> WrenchStamped | None:
        for msg in self.outputs[topic]:
            if stamp_ns(msg.header.stamp) == stamp:
                return msg
        return None

    def send_odom(self, stamp: int, vehicle: VehicleState, topics: tuple[str, ...] = ("force_cmd",),
                  msg: Odometry | None = None) -> list[WrenchStamped]:
        """Publish one odometry and return the answer on each topic (republished until matched)."""
        msg = msg or odom_to_msg(stamp, vehicle)
        deadline = time.monotonic() + TIMEOUT
        while True:
            self.odom.publish(msg)
            try:
                self.spin_until(lambda: all(self.answer(t, stamp) for t in topics), 0.5, what="answer")
                return [self.answer(t, stamp) for t in topics]
            except pytest.fail.Exception:
                if time.monotonic() > deadline:
                    raise

    def send_pose(self, position, q_xyzw) -> None:
        msg = PoseStamped()
        msg.header.frame_id = "odom"
        p = msg.pose.position
        p.x, p.y, p.z = (float(v) for v in position)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q_xyzw)
        before = [n.tracker.revision for n in self.listening]
        self.pose.publish(msg)
        self.spin_until(lambda: all(n.tracker.revision > b for n, b in zip(self.listening, before)),
                        what="setpoint accepted")

    def wait_log(self, node: Any, text: str) -> Log:
        name = f"{node.get_namespace().strip('/')}.{node.get_name()}"

        def found() -> Log | None:
            return next((m for m in self.logs if m.name == name and text in m.msg), None)

        self.spin_until(lambda: found() is not None, what=f"log '{text}' from {name}")
        return found()


@pytest.fixture
def rig(rclpy_context: Any):
    r = Rig(rclpy_context)
    try:
        yield r
    finally:
        r.close()


def force(msg: WrenchStamped) -> np.ndarray:
    return np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z])


def torque(msg: WrenchStamped) -> np.ndarray:
    return np.array([msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z])


def step_mode() -> list[Parameter]:
    return [Parameter("reference.mode", value="step")]


def trajectory_msg(start_ns: int, points: list[dict]) -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory()
    set_stamp(msg.header, start_ns)
    msg.header.frame_id = "odom"
    msg.joint_names = ["base_link"]
    for spec in points:
        point = MultiDOFJointTrajectoryPoint()
        tf, vel, acc = Transform(), Twist(), Twist()
        tf.translation.x, tf.translation.y, tf.translation.z = spec["p"]
        tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = spec.get("q", (0.0, 0.0, 0.0, 0.0))
        vel.linear.x, vel.linear.y, vel.linear.z = spec.get("v", (0.0, 0.0, 0.0))
        vel.angular.x, vel.angular.y, vel.angular.z = spec.get("w", (0.0, 0.0, 0.0))
        acc.linear.x, acc.linear.y, acc.linear.z = spec.get("a", (0.0, 0.0, 0.0))
        acc.angular.x, acc.angular.y, acc.angular.z = spec.get("dw", (0.0, 0.0, 0.0))
        point.transforms, point.velocities, point.accelerations = [tf], [vel], [acc]
        point.time_from_start = Duration(sec=int(spec["t"]), nanosec=int(round((spec["t"] % 1) * 1e9)))
        msg.points.append(point)
    return msg


# ---------------------------------------------------------------- outputs = the core
def test_force_cmd_is_the_core_output_stamped_with_the_odometry(rig: Rig) -> None:
    rig.add(PositionControllerNode)
    rig.send_pose((1.0, -2.0, 3.0), level_attitude(0.4, NORMAL))
    vehicle = state(position=(0.5, -1.0, 2.5), velocity=(0.2, 0.1, -0.3), attitude=tilted(0.3))
    (msg,) = rig.send_odom(T0 + 123_456, vehicle)
    expected = PositionController.from_airframe(AIRFRAME, position_gains()).update(
        (T0 + 123_456) * 1e-9, vehicle, PositionReference(position=np.array([1.0, -2.0, 3.0])))
    assert stamp_ns(msg.header.stamp) == T0 + 123_456
    assert msg.header.frame_id == "odom"
    np.testing.assert_allclose(force(msg), expected.force, rtol=1e-12, atol=1e-9)
    assert np.all(torque(msg) == 0.0)


def test_torque_cmd_is_the_core_output_in_step_mode(rig: Rig) -> None:
    rig.add(AttitudeControllerNode, parameter_overrides=step_mode())
    q_d = tilted(1.0, 0.3, 0.1)
    rig.send_pose((0.0, 0.0, 1.0), q_d)
    vehicle = state(attitude=tilted(0.2), rate=(0.3, -0.2, 0.1))
    (msg,) = rig.send_odom(T0, vehicle, ("torque_cmd",))
    expected = AttitudeController.from_airframe(AIRFRAME, attitude_gains()).update(
        T0 * 1e-9, vehicle, AttitudeReference(attitude=q_d))
    assert stamp_ns(msg.header.stamp) == T0 and msg.header.frame_id == "base_link"
    np.testing.assert_allclose(torque(msg), expected.torque, rtol=1e-9, atol=1e-12)
    assert np.all(force(msg) == 0.0)


def test_slew_mode_is_the_config_default_and_feeds_forward_the_slew(rig: Rig) -> None:
    node = rig.add(AttitudeControllerNode)
    assert node.get_parameter("reference.mode").value == control_params("attitude_controller")["reference.mode"]
    assert node.shaper.mode == "slew"
    q0, w0 = tilted(0.2), np.array([0.1, 0.0, -0.1])
    controller = AttitudeController.from_airframe(AIRFRAME, attitude_gains())
    limits = SlewLimits(node.get_parameter("slew.max_rate").value,
                        node.get_parameter("slew.max_acceleration").value)
    slew = AttitudeSlew(limits)  # the node: reset at the first odometry, target = level at its yaw
    slew.reset(T0 * 1e-9, q0, w0)
    slew.set_target(T0 * 1e-9, level_attitude(level_yaw(q0, NORMAL), NORMAL))
    (msg,) = rig.send_odom(T0, state(attitude=q0, rate=w0), ("torque_cmd",))
    np.testing.assert_allclose(torque(msg), controller.update(T0 * 1e-9, state(attitude=q0, rate=w0),
                                                              slew.sample(T0 * 1e-9)).torque, atol=1e-9)
    q_d = tilted(1.2, 0.0, 0.0)
    rig.send_pose((0.0, 0.0, 1.0), q_d)
    t1 = T0 + 50 * DT
    slew.set_target(t1 * 1e-9, q_d)
    reference = slew.sample(t1 * 1e-9 + 0.3)
    assert np.linalg.norm(reference.angular_velocity) > 0.05  # a real feed-forward, not a step
    for stamp in (t1, t1 + 30 * DT):
        vehicle = state(attitude=q0)
        (msg,) = rig.send_odom(stamp, vehicle, ("torque_cmd",))
        expected = controller.update(stamp * 1e-9, vehicle, slew.sample(stamp * 1e-9)).torque
        np.testing.assert_allclose(torque(msg), expected, atol=1e-9)
    step = controller.update(0.0, vehicle, AttitudeReference(attitude=q_d)).torque
    assert np.linalg.norm(torque(msg) - step) > 1e-3


# ---------------------------------------------------------------- setpoint handling
def test_before_any_setpoint_hold_first_position_and_level_at_first_yaw(rig: Rig) -> None:
    rig.add(PositionControllerNode)
    rig.add(AttitudeControllerNode, parameter_overrides=step_mode())
    first = state(position=(3.0, 4.0, 5.0), attitude=tilted(2.0))
    later = state(position=(3.5, 4.0, 4.0), attitude=tilted(-1.0), velocity=(0.1, 0.0, 0.0))
    f0, t0 = rig.send_odom(T0, first, ("force_cmd", "torque_cmd"))
    f1, t1 = rig.send_odom(T0 + DT, later, ("force_cmd", "torque_cmd"))
    position = PositionController.from_airframe(AIRFRAME, position_gains())
    attitude = AttitudeController.from_airframe(AIRFRAME, attitude_gains())
    hold = PositionReference(position=np.array([3.0, 4.0, 5.0]))
    level = AttitudeReference(attitude=level_attitude(level_yaw(first.attitude, NORMAL), NORMAL))
    np.testing.assert_allclose(force(f0), position.update(T0 * 1e-9, first, hold).force, atol=1e-9)
    np.testing.assert_allclose(force(f1), position.update((T0 + DT) * 1e-9, later, hold).force, atol=1e-9)
    np.testing.assert_allclose(torque(t0), attitude.update(0.0, first, level).torque, atol=1e-12)
    np.testing.assert_allclose(torque(t1), attitude.update(0.0, later, level).torque, atol=1e-12)


def test_zero_quaternion_means_level_at_the_yaw_when_it_arrives(rig: Rig) -> None:
    rig.add(AttitudeControllerNode, parameter_overrides=step_mode())
    at_arrival = state(attitude=tilted(0.9))
    rig.send_odom(T0, at_arrival, ("torque_cmd",))
    rig.send_pose((0.0, 0.0, 2.0), (0.0, 0.0, 0.0, 0.0))
    later = state(attitude=tilted(-2.0))  # the vehicle yaws: the setpoint stays resolved
    (msg,) = rig.send_odom(T0 + DT, later, ("torque_cmd",))
    level = level_attitude(level_yaw(at_arrival.attitude, NORMAL), NORMAL)
    expected = AttitudeController.from_airframe(AIRFRAME, attitude_gains()).update(
        0.0, later, AttitudeReference(attitude=level)).torque
    np.testing.assert_allclose(torque(msg), expected, atol=1e-12)


def test_non_unit_quaternion_is_normalised_with_a_warning(rig: Rig) -> None:
    node = rig.add(AttitudeControllerNode, parameter_overrides=step_mode())
    q_d = tilted(0.5)
    rig.send_pose((0.0, 0.0, 1.0), 2.0 * q_d)
    log = rig.wait_log(node, "not a unit quaternion")
    assert log.level == Log.WARN and "normalised" in log.msg
    vehicle = state(attitude=tilted(0.1))
    (msg,) = rig.send_odom(T0, vehicle, ("torque_cmd",))
    expected = AttitudeController.from_airframe(AIRFRAME, attitude_gains()).update(
        0.0, vehicle, AttitudeReference(attitude=q_d)).torque
    np.testing.assert_allclose(torque(msg), expected, atol=1e-12)


def test_nan_setpoints_are_rejected_and_the_last_good_one_kept(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    rig.send_pose((1.0, 1.0, 1.0), (0.0, 0.0, 0.0, 1.0))
    bad = PoseStamped()
    bad.pose.position.x, bad.pose.orientation.w = math.nan, 1.0
    rig.pose.publish(bad)
    assert rig.wait_log(node, "setpoint/pose rejected").level == Log.WARN
    rig.trajectory.publish(trajectory_msg(0, [{"t": 0.0, "p": (math.inf, 0.0, 0.0)}]))
    assert "NaN or Inf" in rig.wait_log(node, "setpoint/trajectory rejected").msg
    vehicle = state()
    (msg,) = rig.send_odom(T0, vehicle)
    expected = PositionController.from_airframe(AIRFRAME, position_gains()).update(
        T0 * 1e-9, vehicle, PositionReference(position=np.ones(3))).force
    np.testing.assert_allclose(force(msg), expected, atol=1e-9)


def test_nan_odometry_is_rejected_without_output(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    rig.send_odom(T0, state(position=(1.0, 2.0, 3.0)))
    bad = odom_to_msg(T0 + DT, state())
    bad.twist.twist.linear.y = math.nan
    rig.odom.publish(bad)
    assert rig.wait_log(node, "odom rejected").level == Log.WARN
    rig.spin_for(0.1)
    assert rig.answer("force_cmd", T0 + DT) is None
    vehicle = state(position=(1.0, 2.0, 3.5))
    (msg,) = rig.send_odom(T0 + 2 * DT, vehicle)  # still holding the first (good) odometry's position
    expected = PositionController.from_airframe(AIRFRAME, position_gains()).update(
        0.0, vehicle, PositionReference(position=np.array([1.0, 2.0, 3.0]))).force
    np.testing.assert_allclose(force(msg), expected, atol=1e-9)


# ---------------------------------------------------------------- staleness
def test_stale_odometry_stops_output_and_fresh_odometry_resumes(rig: Rig) -> None:
    # The longest timeout allowed while odometry flows (a busy machine may be slow between two
    # samples), then a short one set live: only the silence after the last sample can trip it.
    overrides = [Parameter("odom_timeout", value=ODOM_TIMEOUT_MAX), Parameter("use_sim_time", value=True),
                 Parameter("integral_gain", value=1.0)]
    node = rig.add(PositionControllerNode, parameter_overrides=overrides)  # no /clock: ROS time stands still
    rig.send_odom(T0, state(position=(0.0, 0.0, 0.0)))
    rig.send_pose((1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    for k in range(1, 6):
        rig.send_odom(T0 + k * DT, state(position=(0.0, 0.0, 0.0)))
    assert node.controller.integral[0] < 0.0
    (result,) = node.set_parameters([Parameter("odom_timeout", value=0.2)])
    assert result.successful
    count = len(rig.outputs["force_cmd"])
    log = rig.wait_log(node, "output stopped")
    assert log.level == Log.WARN and "0.2 s" in log.msg
    rig.spin_for(0.3)
    assert len(rig.outputs["force_cmd"]) == count
    assert sum("output stopped" in m.msg for m in rig.logs) == 1  # logged once
    assert np.all(node.controller.integral == 0.0)  # no wind-up across the gap
    rig.send_odom(T0 + 100 * DT, state())
    rig.wait_log(node, "output resumed")


# ---------------------------------------------------------------- live parameters
def test_live_gain_changes_are_validated_and_rebuild_the_controller(rig: Rig) -> None:
    node = rig.add(PositionControllerNode)
    (result,) = node.set_parameters([Parameter("natural_frequency", value=2.0)])
    assert result.successful
    for name, value, reason in (("damping_ratio", -0.5, "damping_ratio: must be >= 0"),
                                ("natural_frequency", math.nan, "natural_frequency: is NaN or Inf"),
                                ("odom_timeout", 0.0, "odom_timeout"),
                                ("airframe.mass", 6.0, "restart")):
        old = node.get_parameter(name).value
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and reason in result.reason
        assert node.get_parameter(name).value == old
    vehicle = state(position=(0.2, 0.0, 0.9), velocity=(0.0, 0.3, 0.0))
    (msg,) = rig.send_odom(T0, vehicle)
    gains = PositionGains(damping_ratio=position_gains().damping_ratio, natural_frequency=2.0)
    hold = PositionReference(position=vehicle.position)
    expected = PositionController.from_airframe(AIRFRAME, gains).update(0.0, vehicle, hold).force
    np.testing.assert_allclose(force(msg), expected, atol=1e-9)


def test_live_attitude_parameters_gains_vectors_and_mode(rig: Rig) -> None:
    node = rig.add(AttitudeControllerNode)
    assert not node.set_parameters([Parameter("rate_gain", value=0.0)])[0].successful  # d > 0 (eq. 58)
    assert not node.set_parameters([Parameter("reference.mode", value="smooth")])[0].successful
    assert node.shaper.mode == "slew"
    results = node.set_parameters([Parameter("rate_gain", value=[1.0, 2.0, 3.0]),
                                   Parameter("reference.mode", value="step")])
    assert all(r.successful for r in results)
    assert node.shaper.mode == "step"
    q_d, vehicle = tilted(0.7), state(attitude=tilted(0.0), rate=(0.1, 0.2, 0.3))
    rig.send_pose((0.0, 0.0, 1.0), q_d)
    (msg,) = rig.send_odom(T0, vehicle, ("torque_cmd",))
    gains = AttitudeGains(rate_gain=np.array([1.0, 2.0, 3.0]), attitude_gain=attitude_gains().attitude_gain)
    expected = AttitudeController.from_airframe(AIRFRAME, gains).update(
        0.0, vehicle, AttitudeReference(attitude=q_d)).torque
    np.testing.assert_allclose(torque(msg), expected, atol=1e-12)


def test_live_unstable_gains_and_an_off_watchdog_are_refused_with_the_reason(rig: Rig) -> None:
    position = rig.add(PositionControllerNode)
    attitude = rig.add(AttitudeControllerNode, parameter_overrides=step_mode())
    lag = "with the 0.1 s motor lag"
    for node, name, value, reason in (
        (position, "natural_frequency", 100.0, f"natural_frequency=100 with damping_ratio=0.7, integral_gain=0: the "
                                               f"position loop {lag} is unstable (poles"),
        (position, "odom_timeout", 1e9, "odom_timeout: must be <= 2 (s); got 1000000000.0"),
        (attitude, "rate_gain", 1000.0, f"rate_gain=1000 with attitude_gain=6.28319: the attitude loop {lag} is "
                                        "damped too little (smallest pole damping 0.0343 < 0.1"),
        (attitude, "odom_timeout", 1e9, "odom_timeout: must be <= 2 (s)"),
    ):
        old, gains = node.get_parameter(name).value, node.controller.gains
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and result.reason.startswith(reason), result.reason
        assert node.get_parameter(name).value == old and node.controller.gains == gains  # nothing applied
    assert "natural_frequency <= 9.58" in position.set_parameters([Parameter("natural_frequency", value=100.0)])[0].reason
    assert position.watchdog.timeouts["odometry"] == attitude.watchdog.timeouts["odometry"] == 0.5
    # still flying the shipped gains
    vehicle = state(position=(0.2, 0.0, 0.9), velocity=(0.0, 0.3, 0.0), attitude=tilted(0.0), rate=(0.1, 0.2, 0.3))
    force_msg, torque_msg = rig.send_odom(T0, vehicle, ("force_cmd", "torque_cmd"))
    expected_force = PositionController.from_airframe(AIRFRAME, position_gains()).update(
        0.0, vehicle, PositionReference(position=vehicle.position)).force
    np.testing.assert_allclose(force(force_msg), expected_force, atol=1e-9)
    level = AttitudeReference(attitude=level_attitude(level_yaw(vehicle.attitude, NORMAL), NORMAL))  # no setpoint yet
    expected_torque = AttitudeController.from_airframe(AIRFRAME, attitude_gains()).update(0.0, vehicle, level).torque
    np.testing.assert_allclose(torque(torque_msg), expected_torque, atol=1e-12)


@pytest.mark.parametrize("node_class,argument,reason", [
    (PositionControllerNode, "natural_frequency:=100", "natural_frequency=100 with damping_ratio=0.7"),
    (AttitudeControllerNode, "rate_gain:=1000.0", "rate_gain=1000 with attitude_gain=6.28319"),
    (PositionControllerNode, "odom_timeout:=1e9", "odom_timeout: must be <= 2 (s)"),
], ids=["natural_frequency", "rate_gain", "odom_timeout"])
def test_unstable_gains_at_start_are_one_line_and_exit_status_2(ros_domain_id: int, capsys: Any, node_class: type,
                                                                argument: str, reason: str) -> None:
    status = node_main(node_class, ["controller", "--ros-args", "-p", argument])
    errors = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert status == 2 and len(errors) == 1 and reason in errors[0], errors


# ---------------------------------------------------------------- names
def test_default_namespace_and_remap(rclpy_context: Any) -> None:
    rig = Rig(rclpy_context, namespace="/hex1")
    try:
        default = rig.add(PositionControllerNode, listens=False)
        remapped = rig.add(AttitudeControllerNode, cli_args=["--ros-args", "-r", "__ns:=/hex1"])
        assert default.get_namespace() == "/hexrotor" and default.output.topic_name == "/hexrotor/force_cmd"
        assert remapped.get_namespace() == "/hex1" and remapped.output.topic_name == "/hex1/torque_cmd"
        (msg,) = rig.send_odom(T0, state(), ("torque_cmd",))  # the probe lives in /hex1
        assert not rig.outputs["force_cmd"]  # /hexrotor's controller heard nothing
    finally:
        rig.close()


# ---------------------------------------------------------------- trajectory
def test_trajectory_feed_forward_and_timing(rig: Rig) -> None:
    position_node = rig.add(PositionControllerNode)
    rig.add(AttitudeControllerNode, parameter_overrides=step_mode())
    q1 = tilted(0.3)
    start = T0 + 100 * DT
    points = [{"t": 0.0, "p": (1.0, 0.0, 1.0), "v": (0.5, 0.0, 0.0), "a": (0.1, 0.2, 0.3), "q": tuple(q1),
               "w": (0.1, -0.2, 0.3), "dw": (0.01, 0.02, -0.03)},
              {"t": 1.0, "p": (2.0, 0.0, 1.0), "v": (0.0, 0.5, 0.0), "a": (-0.1, 0.0, 0.0)}]
    vehicle = state(position=(0.0, 0.0, 1.0), attitude=tilted(0.0), rate=(0.05, 0.0, 0.0))
    rig.send_odom(T0, vehicle, ("force_cmd", "torque_cmd"))  # hold (0, 0, 1)
    before = position_node.tracker.revision
    rig.trajectory.publish(trajectory_msg(start, points))
    rig.spin_until(lambda: all(n.tracker.revision > before for n in rig.nodes), what="trajectory accepted")
    position = PositionController.from_airframe(AIRFRAME, position_gains(), default_envelope(AIRFRAME))
    attitude = AttitudeController.from_airframe(AIRFRAME, attitude_gains())
    hold = PositionReference(position=np.array([0.0, 0.0, 1.0]))
    level = AttitudeReference(attitude=level_attitude(level_yaw(vehicle.attitude, NORMAL), NORMAL))
    p0 = PositionReference(np.array([1.0, 0.0, 1.0]), np.array([0.5, 0.0, 0.0]), np.array([0.1, 0.2, 0.3]))
    a0 = AttitudeReference(q1, np.array([0.1, -0.2, 0.3]), np.array([0.01, 0.02, -0.03]))
    p1 = PositionReference(np.array([2.0, 0.0, 1.0]), np.array([0.0, 0.5, 0.0]), np.array([-0.1, 0.0, 0.0]))
    a1 = AttitudeReference(level.attitude)  # all-zero rotation: level at the yaw on receipt
    for stamp, p_ref, a_ref in ((start - DT, hold, level), (start, p0, a0), (start + 99 * DT, p0, a0),
                                (start + 100 * DT, p1, a1), (start + 1000 * DT, p1, a1)):
        f, t = rig.send_odom(stamp, vehicle, ("force_cmd", "torque_cmd"))
        np.testing.assert_allclose(force(f), position.update(0.0, vehicle, p_ref).force, atol=1e-9,
                                   err_msg=f"stamp {stamp}")
        np.testing.assert_allclose(torque(t), attitude.update(0.0, vehicle, a_ref).torque, atol=1e-12,
                                   err_msg=f"stamp {stamp}")
    # a zero header stamp means "from the time of receipt" (the latest odometry stamp)
    now = start + 1000 * DT
    before = position_node.tracker.revision
    rig.trajectory.publish(trajectory_msg(0, [{"t": 0.5, "p": (5.0, 5.0, 5.0)}]))
    rig.spin_until(lambda: position_node.tracker.revision > before, what="trajectory accepted")
    (f,) = rig.send_odom(now + 49 * DT, vehicle)
    np.testing.assert_allclose(force(f), position.update(0.0, vehicle, p1).force, atol=1e-9)
    (f,) = rig.send_odom(now + 50 * DT, vehicle)
    np.testing.assert_allclose(force(f), position.update(0.0, vehicle, PositionReference(np.full(3, 5.0))).force,
                               atol=1e-9)


# ---------------------------------------------------------------- the shared logic without ROS
def test_setpoints_before_the_first_odometry_resolve_at_it() -> None:
    tracker = SetpointTracker(NORMAL)
    tracker.set_pose(np.array([1.0, 2.0, 3.0]), None)  # zero quaternion, no odometry yet
    later = TrajectoryPoint(10**9, np.zeros(3), np.zeros(3), np.zeros(3), None, np.zeros(3), np.zeros(3))
    tracker.set_trajectory([later], header_ns=0, receipt_ns=T0)  # zero stamp, no odometry: node clock
    assert tracker.sample(T0) is None  # nothing before odometry
    first = state(attitude=tilted(1.3))
    tracker.odometry(T0, first)
    level = level_attitude(level_yaw(first.attitude, NORMAL), NORMAL)
    before = tracker.sample(T0 + 10**9 - 1)
    assert before.kind == "pose"
    np.testing.assert_allclose(before.position.position, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(before.attitude.attitude, level)
    due = tracker.sample(T0 + 10**9)
    assert due.kind == "trajectory"
    np.testing.assert_allclose(due.attitude.attitude, level)


def test_slew_restarts_from_the_measured_attitude() -> None:
    shaper = AttitudeShaper("slew", SlewLimits(0.5, 0.5))
    tracker = SetpointTracker(NORMAL)
    tracker.odometry(T0, state(attitude=tilted(0.0)))
    tracker.set_pose(np.zeros(3), tilted(1.0))
    first = shaper.sample(1000.0, state(attitude=tilted(0.0)), tracker.sample(T0))
    np.testing.assert_allclose(first.attitude, tilted(0.0), atol=1e-12)  # starts where the vehicle is
    shaper.restart()
    moved = tilted(0.5)
    again = shaper.sample(1001.0, state(attitude=moved), tracker.sample(T0))
    np.testing.assert_allclose(again.attitude, moved, atol=1e-12)


# ---------------------------------------------------------------- the installed executable
@pytest.mark.system
def test_installed_executable_runs_under_a_remapped_namespace(rclpy_context: Any, processes: Any) -> None:
    processes.start("position_controller", ["hexrotor", "run", "hexrotor_control", "position_controller",
                                            "--ros-args", "-r", "__ns:=/hex1", "-p", "natural_frequency:=2.0"])
    rig = Rig(rclpy_context, namespace="/hex1")
    try:
        wait_for(lambda: rig.odom.get_subscription_count() >= 1 and rig.probe.count_publishers("/hex1/force_cmd") >= 1,
                 15.0, what="the node's odom subscription and force_cmd publisher")
        vehicle = state(position=(0.0, 0.0, 0.0))
        (msg,) = rig.send_odom(T0, vehicle)
        gains = PositionGains(damping_ratio=position_gains().damping_ratio, natural_frequency=2.0)
        expected = PositionController.from_airframe(AIRFRAME, gains).update(
            0.0, vehicle, PositionReference(position=vehicle.position)).force
        np.testing.assert_allclose(force(msg), expected, atol=1e-9)
    finally:
        rig.close()

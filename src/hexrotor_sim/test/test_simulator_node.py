"""simulator node: in-process rclpy against the dynamics core, plus the executable's exit codes.

Each DDS test runs the simulator and a probe node in one EventsExecutor spun from the test thread
(publishing from another thread while an EventsExecutor spins blocks), on its own DDS domain.
Every wait is bounded; graph counts are waited on, never slept for. Lockstep results are compared
bit for bit with the core (``Simulator``) driven by the same command sequence.
"""
from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
import time
from typing import Any, Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import NodeRig

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude  # noqa: E402
from hexrotor_control.model.params import airframe_path, config_dir, default_airframe_path, read_params_file
from hexrotor_control.nodes.common import STATUS_QOS, STREAM_QOS
from hexrotor_control.nodes.convert import InvalidMessage, rotor_command_from_msg, set_stamp, stamp_ns
from hexrotor_sim.command_loss import CommandLossConfig, command_loss_config_from_params, default_command_loss_params
from hexrotor_sim.dynamics import Simulator  # noqa: E402
from hexrotor_sim.sim_config import (  # noqa: E402
    NoiseConfig,
    RunConfig,
    SimulationConfig,
    default_run_params,
    default_simulation_params,
    hover_start_state,
    level_hover_commands,
    run_config_from_params,
    simulation_config_from_params,
)
from hexrotor_sim.simulator_node import SimulatorNode  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hexrotor_msgs.msg import RotorCommand  # noqa: E402

pytestmark = pytest.mark.ros

AIRFRAME = load_airframe(default_airframe_path())
VARIABLE_PITCH = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
PERIOD = 5_000_000  # ns: one control period at the default 200 Hz
TIMEOUT = 5.0  # s, every bounded wait (discovery is bimodal up to ~2.6 s)
HOVER = 532.475  # rad/s, level hover of the paper airframe (Table 1 with restored exponents)
ROSOUT_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


def rotor_cmd(stamp: int, values, mode: int = RotorCommand.MODE_ROTOR_SPEED) -> RotorCommand:
    msg = RotorCommand()
    set_stamp(msg.header, stamp)
    msg.header.frame_id = "base_link"
    msg.mode = mode
    msg.values = [float(v) for v in values]
    return msg


def position(msg: Odometry) -> np.ndarray:
    p = msg.pose.pose.position
    return np.array([p.x, p.y, p.z])


def odometry_vector(msg: Odometry) -> np.ndarray:
    """Every number of an odometry message, for bit-for-bit comparison."""
    pose, twist = msg.pose.pose, msg.twist.twist
    return np.array([stamp_ns(msg.header.stamp), pose.position.x, pose.position.y, pose.position.z,
                     pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w,
                     twist.linear.x, twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y,
                     twist.angular.z])


def status_values(msg: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.values}


def core_run(commands: list[np.ndarray], config: SimulationConfig | None = None, start=None) -> list[np.ndarray]:
    """Measured positions of the core at t_0 .. t_n, each command held one control period."""
    sim = Simulator(AIRFRAME, config or SimulationConfig(), start)
    positions = [sim.measure().position]
    for command in commands:
        sim.advance(command, PERIOD * 1e-9)
        positions.append(sim.measure().position)
    return positions


class Rig(NodeRig):
    """A probe node in ``namespace``: rotor_cmd publisher, recorders of every simulator output."""

    timeout = TIMEOUT

    def __init__(self, context: Any, namespace: str = "/hexrotor") -> None:
        super().__init__(context, namespace)
        self.rotor_cmd = self.probe.create_publisher(RotorCommand, "rotor_cmd", STREAM_QOS)
        self.odom: list[Odometry] = []
        self.rotor_state: list[JointState] = []
        self.applied_wrench: list[WrenchStamped] = []
        self.status: list[DiagnosticStatus] = []
        self.clock: list[ClockMsg] = []
        self.logs: list[Log] = []
        self.on_odom: Callable[[Odometry], None] | None = None
        self.probe.create_subscription(Odometry, "odom", self._odom, STREAM_QOS)
        self.probe.create_subscription(JointState, "rotor_state", self.rotor_state.append, STREAM_QOS)
        self.probe.create_subscription(WrenchStamped, "applied_wrench", self.applied_wrench.append, STREAM_QOS)
        self.probe.create_subscription(DiagnosticStatus, "simulator/status", self.status.append, STATUS_QOS)
        self.probe.create_subscription(ClockMsg, "/clock", self.clock.append, STREAM_QOS)
        self.probe.create_subscription(Log, "/rosout", self.logs.append, ROSOUT_QOS)
        self.executor.add_node(self.probe)

    def _odom(self, msg: Odometry) -> None:
        self.odom.append(msg)
        if self.on_odom is not None:
            self.on_odom(msg)

    def start(self, airframe_params: dict[str, Any] | None = None, cli_args: list[str] | None = None,
              **params: Any) -> SimulatorNode:
        """A simulator with ``params`` overridden; returns once it and the probe are matched both ways."""
        overrides = [Parameter(name, value=value) for name, value in {**(airframe_params or {}), **params}.items()]
        node = self.add_node(SimulatorNode(context=self.context, parameter_overrides=overrides, cli_args=cli_args))
        odom_pub = next(p for p in node.publishers if p.topic_name.endswith("/odom"))
        self.spin_until(lambda: self.rotor_cmd.get_subscription_count() >= 1
                        and odom_pub.get_subscription_count() >= 1, what="simulator and probe to match")
        if node.run.start_subscribers <= 1:
            self.spin_until(lambda: node.started, what="the simulator's first sample")
        return node

    def odom_at(self, stamp: int) -> list[Odometry]:
        return [m for m in self.odom if stamp_ns(m.header.stamp) == stamp]

    def latest_stamp(self) -> int:
        return max((stamp_ns(m.header.stamp) for m in self.odom), default=-1)

    def simulator_logs(self, level: int, text: str) -> list[Log]:
        return [m for m in self.logs if m.name.endswith("simulator") and m.level == level and text in m.msg]


@pytest.fixture
def rig(rclpy_context):
    rig = Rig(rclpy_context)
    yield rig
    rig.close()


# ----------------------------------------------------------------------------- no DDS
def test_rotor_command_validation() -> None:
    stamp, values = rotor_command_from_msg(rotor_cmd(7, [1.0] * 6), AIRFRAME)
    assert stamp == 7 and values.tolist() == [1.0] * 6
    for bad, reason in [
        (rotor_cmd(0, [1.0] * 5), "5 values"),
        (rotor_cmd(0, [1.0] * 7), "7 values"),
        (rotor_cmd(0, [1.0] * 6, RotorCommand.MODE_COLLECTIVE_PITCH), "mode 1"),
        (rotor_cmd(0, [1.0] * 5 + [math.nan]), "NaN"),
        (rotor_cmd(0, [math.inf] + [1.0] * 5), "NaN or Inf"),
        (rotor_cmd(0, [-900.0] + [1.0] * 5), r"rotor 1: -900 rad/s is outside the airframe's command range \[0, 900\]"),
        (rotor_cmd(0, [1.0] * 5 + [1e6]), r"rotor 6: 1e\+06 rad/s is outside"),
    ]:
        with pytest.raises(InvalidMessage, match=reason):
            rotor_command_from_msg(bad, AIRFRAME)
    rotor_command_from_msg(rotor_cmd(0, [0.1] * 6, RotorCommand.MODE_COLLECTIVE_PITCH), VARIABLE_PITCH)
    with pytest.raises(InvalidMessage, match="variable_pitch airframe takes mode 1"):
        rotor_command_from_msg(rotor_cmd(0, [0.1] * 6), VARIABLE_PITCH)


def test_run_config_from_params() -> None:
    assert run_config_from_params({}) == RunConfig()
    assert RunConfig().control_period_ns == PERIOD
    config = run_config_from_params({"mode": "lockstep", "control_rate": 400, "publish_clock": True,
                                     "lockstep_timeout": 0.25, "start_hovering": True, "duration": 2})
    assert config == RunConfig("lockstep", 400.0, True, 0.25, True, 2.0)
    assert (config.control_period_ns, config.duration_ns) == (2_500_000, 2_000_000_000)
    for params, key in [({"mode": "fast"}, "mode"), ({"mode": 1}, "mode"), ({"control_rate": 0.0}, "control_rate"),
                        ({"control_rate": "200"}, "control_rate"), ({"control_rate": math.inf}, "control_rate"),
                        ({"lockstep_timeout": -1.0}, "lockstep_timeout"), ({"duration": -0.1}, "duration"),
                        ({"publish_clock": "yes"}, "publish_clock"), ({"start_hovering": 1}, "start_hovering")]:
        with pytest.raises(ValueError, match=key):
            run_config_from_params(params)
    for params, reason in [({"control_rate": 2001.0}, "control_rate: must be <= 2000 (Hz)"),
                           ({"lockstep_timeout": 61.0}, "lockstep_timeout: must be <= 60 (s)"),
                           ({"duration": 1.1e6}, "duration: must be <= 1e+06 (s (0 = forever))")]:
        with pytest.raises(ValueError, match=re.escape(reason)):
            run_config_from_params(params)
    assert run_config_from_params({"control_rate": 2000.0, "lockstep_timeout": 60.0, "duration": 1e6}).duration == 1e6


def test_simulation_config_upper_bounds() -> None:
    for params, reason in [({"simulation.dt": 0.02}, "simulation.dt: must be <= 0.01 (s)"),
                           ({"simulation.wind": [40.0, 40.0, 0.0]}, "simulation.wind: its speed must be at most 50 m/s"),
                           ({"simulation.gust.std": [0.0, 25.0, 0.0]}, "simulation.gust.std: must be <= 20 (m/s)")]:
        with pytest.raises(ValueError, match=re.escape(reason)):
            simulation_config_from_params(params)
    config = simulation_config_from_params({"simulation.dt": 0.01, "simulation.wind": [30.0, 40.0, 0.0],
                                            "simulation.gust.std": 20.0})
    assert (config.dt, config.wind, config.gust.std) == (0.01, (30.0, 40.0, 0.0), (20.0, 20.0, 20.0))


def test_shipped_simulation_yaml_holds_the_run_defaults() -> None:
    params = read_params_file(config_dir() / "simulation.yaml", node_name="simulator")
    run_keys = {key: value for key, value in params.items()
                if not key.startswith(("simulation.", "rotor_cmd_loss."))}
    assert run_keys == default_run_params()
    assert run_config_from_params(params) == RunConfig()
    loss_keys = {key: value for key, value in params.items() if key.startswith("rotor_cmd_loss.")}
    assert loss_keys == default_command_loss_params()
    assert command_loss_config_from_params(params) == CommandLossConfig()
    assert {key for key in params if key.startswith("simulation.")} == set(default_simulation_params())


@pytest.mark.parametrize("airframe", [AIRFRAME, VARIABLE_PITCH], ids=["fixed_pitch", "variable_pitch"])
def test_hover_start_state_holds_still_in_the_air(airframe) -> None:
    config = SimulationConfig(initial_position=(1.0, -2.0, 3.0), initial_yaw=0.7)
    start = hover_start_state(airframe, config)
    np.testing.assert_allclose(start.attitude, level_attitude(0.7, airframe))
    sim = Simulator(airframe, config, start)
    sim.advance(start.rotor, 2.0)
    np.testing.assert_allclose(sim.state.position, [1.0, -2.0, 3.0], atol=1e-6)
    np.testing.assert_allclose(sim.applied_wrench[3:], 0.0, atol=1e-6)
    # the force carries the weight: R f_b = m g e_z (eq. 52 at rest, ENU)
    np.testing.assert_allclose(Rotation.from_quat(sim.state.attitude).apply(sim.applied_wrench[:3]),
                               [0.0, 0.0, airframe.mass * airframe.gravity], atol=1e-6)
    free_fall = Simulator(airframe, config)  # not hovering: safe command, it drops
    free_fall.advance(free_fall.rotor_speeds, 0.5)
    assert free_fall.state.position[2] < 3.0 - 1.0


def test_level_hover_commands() -> None:
    np.testing.assert_allclose(level_hover_commands(AIRFRAME, level_attitude(0.0, AIRFRAME)), HOVER, atol=1e-3)
    weak = dataclasses.replace(AIRFRAME, command_max=np.full(6, 100.0))
    with pytest.raises(ValueError, match="cannot hover"):
        level_hover_commands(weak, level_attitude(0.0, AIRFRAME))


# ----------------------------------------------------------------------------- realtime
def test_realtime_publishes_odom_at_the_control_rate(rig: Rig) -> None:
    node = rig.start()
    assert node.get_namespace() == "/hexrotor" and node.get_name() == "simulator"
    rig.spin_until(lambda: len(rig.odom) >= 10, what="odometry")
    first_count, started = len(rig.odom), time.monotonic()
    first_stamp = rig.latest_stamp()
    # Over at least 3 s and 300 samples: one short window says little on a busy machine.
    rig.spin_until(lambda: time.monotonic() - started >= 3.0 and len(rig.odom) - first_count >= 300,
                   timeout=60.0, what="300 odometry samples over 3 s")
    wall = time.monotonic() - started
    pace = (rig.latest_stamp() - first_stamp) * 1e-9 / wall  # simulated s per wall s
    rate = (len(rig.odom) - first_count) / wall
    assert pace < 1.05, f"sim time runs ahead of the wall clock ({pace:.2f}x)"  # paced, never faster
    assert 0.2 < pace, f"sim time barely moves ({pace:.2f}x)"  # quiet machine: ~1.0; loaded: lower, not stuck
    assert rate == pytest.approx(pace * 200, rel=0.05)  # one sample per control period of sim time
    stamps = [stamp_ns(m.header.stamp) for m in rig.odom]
    assert all(s % PERIOD == 0 for s in stamps) and stamps == sorted(stamps)
    assert {(m.header.frame_id, m.child_frame_id) for m in rig.odom} == {("odom", "base_link")}
    # resting on the ground with the rotors at the safe command (never commanded)
    np.testing.assert_array_equal(position(rig.odom[-1]), [0.0, 0.0, 0.0])
    rig.spin_until(lambda: rig.rotor_state and rig.applied_wrench and rig.status, what="rotor_state/wrench/status")
    joint = rig.rotor_state[-1]
    assert list(joint.name) == [f"rotor_{i}" for i in range(1, 7)] and list(joint.velocity) == [0.0] * 6
    assert rig.applied_wrench[-1].header.frame_id == "base_link"
    values = status_values(rig.status[-1])
    assert values["mode"] == "realtime" and values["waiting"] == "false" and int(values["steps"]) > 0
    assert not rig.clock  # publish_clock defaults to false


def test_start_hovering_holds_altitude_before_any_command(rig: Rig) -> None:
    node = rig.start(start_hovering=True, **{"simulation.initial_position": [0.5, 0.0, 2.0],
                                             "simulation.initial_yaw": 0.4})
    rig.spin_until(lambda: rig.latest_stamp() >= 100 * PERIOD, what="0.5 s of simulated hover")
    heights = np.array([position(m)[2] for m in rig.odom])
    np.testing.assert_allclose(heights, 2.0, atol=1e-6)
    np.testing.assert_allclose(rig.rotor_state[-1].velocity, HOVER, atol=1e-3)
    assert node.rejected_commands == 0


def test_realtime_is_the_clock_source_with_use_sim_time(rig: Rig) -> None:
    node = rig.start(use_sim_time=True, publish_clock=True)
    rig.spin_until(lambda: len(rig.clock) >= 20 and len(rig.odom) >= 20, what="/clock and odometry")
    clock_stamps = [stamp_ns(m.clock) for m in rig.clock]
    both = min(clock_stamps[-1], rig.latest_stamp())  # /clock goes out just before its odometry
    odom_stamps = sorted(stamp_ns(m.header.stamp) for m in rig.odom if stamp_ns(m.header.stamp) <= both)
    assert [s for s in clock_stamps if s <= both][-10:] == odom_stamps[-10:]  # /clock = odometry time
    rig.spin_until(lambda: 0 < node.get_clock().now().nanoseconds <= node.sim_time_ns, what="node on sim time")
    assert node.get_clock().now().nanoseconds % PERIOD == 0


def test_namespace_remap(rclpy_context) -> None:
    rig = Rig(rclpy_context, namespace="/hex1")
    try:
        node = rig.start(cli_args=["--ros-args", "-r", "__ns:=/hex1"])
        assert node.get_namespace() == "/hex1"
        assert {p.topic_name for p in node.publishers} >= {"/hex1/odom", "/hex1/rotor_state",
                                                           "/hex1/applied_wrench", "/hex1/simulator/status"}
        rig.spin_until(lambda: len(rig.odom) >= 3, what="odometry on /hex1/odom")
        topics = {name for name, _ in node.get_topic_names_and_types()}
        assert "/hexrotor/odom" not in topics
    finally:
        rig.close()


def test_variable_pitch_rotor_state_and_mode(rig: Rig) -> None:
    node = rig.start(read_params_file(airframe_path("paper_hexrotor_variable_pitch")), start_hovering=True,
                     **{"simulation.initial_position": [0.0, 0.0, 1.0]})
    rig.rotor_cmd.publish(rotor_cmd(0, [500.0] * 6, RotorCommand.MODE_ROTOR_SPEED))  # wrong mode for this airframe
    rig.spin_until(lambda: node.rejected_commands == 1 and len(rig.rotor_state) >= 5, what="rejection + rotor_state")
    joint = rig.rotor_state[-1]
    hover_pitch = level_hover_commands(VARIABLE_PITCH, level_attitude(0.0, VARIABLE_PITCH))
    np.testing.assert_allclose(joint.position, hover_pitch, atol=1e-9)
    assert list(joint.velocity) == [VARIABLE_PITCH.fixed_speed] * 6
    np.testing.assert_allclose(position(rig.odom[-1])[2], 1.0, atol=1e-6)  # still hovering: command kept


# ----------------------------------------------------------------------------- lockstep
def test_lockstep_advances_one_period_per_answering_command(rig: Rig) -> None:
    node = rig.start(mode="lockstep", lockstep_timeout=30.0, publish_clock=True)
    a, b, c, d = (np.full(6, v) for v in (600.0, 100.0, 900.0, 540.0))
    rig.rotor_cmd.publish(rotor_cmd(0, a))  # answers odom(t_0)
    rig.spin_until(lambda: rig.odom_at(PERIOD), what="odom(t_1)")
    # b and c must not advance; one writer's samples arrive in order, so when d's answer has been
    # applied, b and c were handled before it: had either advanced, t_2 would not be core_run([a, d]).
    rig.rotor_cmd.publish(rotor_cmd(0, b))  # stale stamp
    rig.rotor_cmd.publish(rotor_cmd(3 * PERIOD, c))  # a stamp that is not the current sample
    rig.rotor_cmd.publish(rotor_cmd(PERIOD, d))  # answers odom(t_1)
    rig.spin_until(lambda: rig.odom_at(2 * PERIOD), what="odom(t_2)")
    assert node.steps == 2 and node.lockstep_timeouts == 0 and node.rejected_commands == 0
    assert len(rig.odom_at(PERIOD)) == len(rig.odom_at(2 * PERIOD)) == 1  # published once each
    # exactly one control period per answer, with the answering command (bit for bit with the core)
    expected = core_run([a, d])
    for k in (1, 2):
        np.testing.assert_array_equal(position(rig.odom_at(k * PERIOD)[0]), expected[k])
    rig.spin_until(lambda: any(stamp_ns(m.clock) == 2 * PERIOD for m in rig.clock), what="/clock at t_2")
    assert [stamp_ns(m.header.stamp) for m in rig.rotor_state][-1] == 2 * PERIOD


def test_lockstep_waits_for_the_chain_then_reports_timeouts(rig: Rig) -> None:
    noise = NoiseConfig(position=0.01, seed=11)  # republishing odom(t_0) must not draw new noise
    node = rig.start(mode="lockstep", lockstep_timeout=0.3, **{"simulation.noise.position": noise.position,
                                                                "simulation.noise.seed": noise.seed})
    rig.spin_until(lambda: len(rig.odom_at(0)) >= 3 and rig.simulator_logs(Log.INFO, "waiting for the control chain"),
                   what="odom(t_0) republished while waiting")
    assert node.steps == 0 and node.lockstep_timeouts == 0 and rig.latest_stamp() == 0  # no advance while waiting
    rig.spin_until(lambda: rig.status and status_values(rig.status[-1])["waiting"] == "true", what="waiting status")
    a, b = np.full(6, 600.0), np.full(6, 450.0)
    rig.rotor_cmd.publish(rotor_cmd(0, a))
    rig.rotor_cmd.publish(rotor_cmd(123, b))  # not an answer: only the latest command
    # No answer for t_1: reported and waited for (republished), never advanced past.
    rig.spin_until(lambda: node.lockstep_timeouts >= 1 and len(rig.odom_at(PERIOD)) >= 2,
                   what="odom(t_1) republished after a timeout")
    assert node.steps == 1 and rig.latest_stamp() == PERIOD
    expected = core_run([a], SimulationConfig(noise=noise))
    assert all(np.array_equal(position(m), expected[0]) for m in rig.odom_at(0))
    assert all(np.array_equal(position(m), expected[1]) for m in rig.odom_at(PERIOD))  # the same sample again
    rig.spin_until(lambda: rig.simulator_logs(Log.WARN, "lockstep timeout"), what="timeout warning")
    assert "waiting on" in rig.simulator_logs(Log.WARN, "lockstep timeout")[0].msg
    rig.spin_until(lambda: any(int(status_values(m)["lockstep_timeouts"]) >= 1 and m.level == DiagnosticStatus.WARN
                               for m in rig.status), what="timeout count in the status")


def test_lockstep_advances_on_a_timeout_only_when_asked_to(rig: Rig) -> None:
    node = rig.start(mode="lockstep", lockstep_timeout=0.3, lockstep_advance_on_timeout=True)
    a, b = np.full(6, 600.0), np.full(6, 450.0)
    rig.rotor_cmd.publish(rotor_cmd(0, a))
    rig.rotor_cmd.publish(rotor_cmd(123, b))  # not an answer: only the latest command
    rig.spin_until(lambda: rig.odom_at(2 * PERIOD), what="odom(t_2) after a timeout")
    assert node.lockstep_timeouts >= 1
    np.testing.assert_array_equal(position(rig.odom_at(2 * PERIOD)[0]), core_run([a, b])[2])  # advanced with b
    rig.spin_until(lambda: rig.simulator_logs(Log.WARN, "advanced with the last command"), what="timeout warning")


def test_bad_rotor_cmd_rejected_and_last_command_kept(rig: Rig) -> None:
    node = rig.start(mode="lockstep", lockstep_timeout=0.4, lockstep_advance_on_timeout=True)  # shows what is kept
    a = np.full(6, 600.0)
    rig.rotor_cmd.publish(rotor_cmd(0, a))
    rig.spin_until(lambda: rig.odom_at(PERIOD), what="odom(t_1)")
    rig.rotor_cmd.publish(rotor_cmd(PERIOD, [0.0] * 5))  # wrong length
    rig.rotor_cmd.publish(rotor_cmd(PERIOD, [0.0] * 6, RotorCommand.MODE_COLLECTIVE_PITCH))  # wrong mode
    rig.rotor_cmd.publish(rotor_cmd(PERIOD, [0.0] * 5 + [math.nan]))  # NaN
    rig.spin_until(lambda: node.rejected_commands == 3, what="three rejections")
    assert node.steps == 1  # a rejected answer does not advance
    rig.spin_until(lambda: rig.odom_at(2 * PERIOD), what="odom(t_2) after the timeout")
    np.testing.assert_array_equal(position(rig.odom_at(2 * PERIOD)[0]), core_run([a, a])[2])  # a was kept
    rig.spin_until(lambda: rig.simulator_logs(Log.WARN, "rotor_cmd rejected"), what="rejection warning")
    rig.spin_until(lambda: any(status_values(m)["rejected_commands"] == "3" for m in rig.status), what="status count")


def test_out_of_range_rotor_cmd_refused_counted_and_last_command_kept(rig: Rig) -> None:
    node = rig.start(mode="lockstep", lockstep_timeout=0.4, lockstep_advance_on_timeout=True)  # shows what is kept
    a = np.full(6, 600.0)
    rig.rotor_cmd.publish(rotor_cmd(0, a))
    rig.spin_until(lambda: rig.odom_at(PERIOD), what="odom(t_1)")
    rig.rotor_cmd.publish(rotor_cmd(PERIOD, [-900.0] + [600.0] * 5))  # the answer to t_1, but below command_min
    rig.rotor_cmd.publish(rotor_cmd(PERIOD, [600.0] * 5 + [1e6]))  # above command_max
    rig.spin_until(lambda: node.rejected_commands == 2, what="two rejections")
    assert node.steps == 1  # neither advanced the lockstep
    rig.spin_until(lambda: rig.odom_at(2 * PERIOD), what="odom(t_2) after the timeout")
    np.testing.assert_array_equal(position(rig.odom_at(2 * PERIOD)[0]), core_run([a, a])[2])  # a kept, not clipped ones
    rig.spin_until(lambda: rig.simulator_logs(Log.WARN, "outside the airframe's command range"), what="the reason")
    assert "rotor 1: -900 rad/s" in rig.simulator_logs(Log.WARN, "outside the airframe's command range")[0].msg
    rig.spin_until(lambda: any(status_values(m)["rejected_commands"] == "2" for m in rig.status), what="status count")


def test_lockstep_is_deterministic(rclpy_context) -> None:
    """Two lockstep runs side by side, scripted commands, odometry noise on: identical odometry."""
    steps = 80
    noise = {"simulation.noise.position": 0.01, "simulation.noise.attitude": 0.01, "simulation.noise.rate": 0.02,
             "simulation.noise.seed": 5}

    def script(k: int) -> np.ndarray:
        return HOVER * (1.0 + 0.03 * np.sin(0.2 * k + np.arange(6)))

    rigs = [Rig(rclpy_context, namespace=f"/run{i}") for i in range(2)]
    try:
        nodes = []
        for rig in rigs:
            answered: set[int] = set()

            def answer(stamp: int, rig: Rig = rig, answered: set[int] = answered) -> None:
                if stamp not in answered and stamp < steps * PERIOD:
                    answered.add(stamp)
                    rig.rotor_cmd.publish(rotor_cmd(stamp, script(stamp // PERIOD)))

            rig.on_odom = lambda msg, answer=answer: answer(stamp_ns(msg.header.stamp))
            nodes.append(rig.start(cli_args=["--ros-args", "-r", f"__ns:={rig.probe.get_namespace()}"],
                                   mode="lockstep", lockstep_timeout=10.0, start_hovering=True,
                                   **{"simulation.initial_position": [0.0, 0.0, 1.0]}, **noise))
            answer(0)  # odom(t_0) may have gone out before the probe matched
        for rig in rigs:
            rig.spin_until(lambda rig=rig: rig.latest_stamp() == steps * PERIOD, what=f"{steps} lockstep steps")
        runs = [np.array([odometry_vector(rig.odom_at(k * PERIOD)[0]) for k in range(1, steps + 1)]) for rig in rigs]
        np.testing.assert_array_equal(runs[0], runs[1])
        assert all(node.lockstep_timeouts == 0 for node in nodes)
        config = SimulationConfig(initial_position=(0.0, 0.0, 1.0), noise=NoiseConfig(
            position=0.01, attitude=0.01, rate=0.02, seed=5))
        expected = core_run([script(k) for k in range(steps)], config, hover_start_state(AIRFRAME, config))
        np.testing.assert_array_equal(runs[0][:, 1:4], np.array(expected[1:]))
        assert np.ptp(runs[0][:, 3]) > 1e-3  # the script and the noise do move the numbers
    finally:
        for rig in rigs:
            rig.close()


# ----------------------------------------------------------------------------- ending the run
def test_duration_ends_the_run(rig: Rig) -> None:
    node = rig.start(duration=0.05)
    rig.spin_until(lambda: not rig.context.ok(), what="the simulator to end the run")
    assert node.finished and node.steps == 10 and node.sim_time_ns == 50_000_000


def _run_simulator(*ros_args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    argv = [sys.executable, "-m", "hexrotor_bringup.cli.main", "run", "hexrotor_sim", "simulator", "--ros-args", *ros_args]
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def test_executable_exits_0_after_duration_and_2_on_bad_params(ros_domain_id: int) -> None:
    done = _run_simulator("-p", "duration:=0.2", "-p", "mode:=realtime")
    assert done.returncode == 0, done.stderr
    assert "duration reached" in done.stderr + done.stdout
    bad = _run_simulator("-p", "mode:=warp")
    assert bad.returncode == 2
    errors = [line for line in bad.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and "mode" in errors[0] and "warp" in errors[0]


def test_live_parameter_changes_are_validated_then_refused(rig: Rig) -> None:
    node = rig.start()
    for name, value, reason in (("mode", "warp", "mode: expected one of realtime, lockstep; got 'warp'"),
                                ("simulation.dt", -0.001, "simulation.dt: must be a positive number"),
                                ("simulation.dt", 0.5, "simulation.dt: must be <= 0.01 (s)"),
                                ("control_rate", 1e5, "control_rate: must be <= 2000 (Hz)"),
                                ("control_rate", 400.0, "control_rate: the simulator reads its parameters at start"),
                                ("airframe.mass", 4.0, "airframe.mass: the simulator reads its parameters at start")):
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and reason in result.reason, (name, result.reason)
    assert node.get_parameter("mode").value == "realtime" and node.run.mode == "realtime"
    assert node.get_parameter("control_rate").value == 200.0

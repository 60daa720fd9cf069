"""allocator node: in-process rclpy against the allocation core (and the installed executable).

Each test runs the allocator and a probe node (publishes odom/force_cmd/torque_cmd, records
rotor_cmd, allocation/status and /rosout) in one EventsExecutor spun from the test thread, on
its own DDS domain. Every wait is bounded and on a condition (graph counts, a received message);
negative checks ("never published") rely on per-writer ordering: a wrong command would have
arrived before the right one that follows it.
"""
from __future__ import annotations

import math
import re
import signal
from typing import Any, Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import NodeRig, wait_for

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude, reference_plane_normal
from hexrotor_control.model.params import config_dir, default_airframe_path, read_params_file
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.allocator import AllocatorNode
from hexrotor_control.nodes.common import STATUS_QOS, STREAM_QOS
from hexrotor_control.nodes.convert import odom_to_msg, stamp_ns, wrench_to_msg
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402

from hexrotor_msgs.msg import AllocationStatus, RotorCommand  # noqa: E402

pytestmark = pytest.mark.ros

AIRFRAME = load_airframe(default_airframe_path())
CORE = Allocator(AIRFRAME)
LEVEL = level_attitude(0.0, reference_plane_normal(AIRFRAME))
HOVER = np.array([0.0, 0.0, AIRFRAME.weight])  # world force holding the weight, N
T0 = 1_000_000_000_000  # ns: stamps start at 1000 s (failsafe output is stamped "now", far later)
DT = 10_000_000  # ns
TIMEOUT = 5.0  # s, every bounded wait (discovery is bimodal up to ~2.6 s)
ROSOUT_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
SLOW_WATCHDOG = [Parameter("odom_timeout", value=2.0), Parameter("wrench_timeout", value=2.0),
                 Parameter("failsafe.progress_timeout", value=2.0)]  # the longest watchdogs allowed


def rotated(q: np.ndarray, axis: str, angle: float) -> np.ndarray:
    """World-axis rotation ``angle`` (rad) applied after attitude ``q``."""
    return (Rotation.from_euler(axis, angle) * Rotation.from_quat(q)).as_quat()


def core(attitude: np.ndarray, force=HOVER, torque=(0.0, 0.0, 0.0), **kwargs: Any):
    """What the allocator should publish: the core allocation of R^T f0 with up = R^T e_z."""
    r_t = Rotation.from_quat(attitude).inv()
    wrench = np.concatenate([r_t.apply(np.asarray(force, float)), np.asarray(torque, float)])
    return CORE.allocate(wrench, up=r_t.apply([0.0, 0.0, 1.0]), **kwargs)


class Rig(NodeRig):
    """The allocator + a probe node in one executor spun from the test thread."""

    timeout = TIMEOUT

    def __init__(self, context: Any, parameters: list[Parameter] | None = None, namespace: str | None = None,
                 cli_args: list[str] | None = None) -> None:
        kwargs: dict[str, Any] = {"context": context, "parameter_overrides": parameters or []}
        if namespace:
            kwargs["namespace"] = namespace
        if cli_args:
            kwargs["cli_args"] = cli_args
        allocator = AllocatorNode(**kwargs)
        super().__init__(context, allocator.get_namespace(), "allocator_probe")
        self.allocator = self.add_node(allocator)
        self.odom = self.probe.create_publisher(Odometry, "odom", STREAM_QOS)
        self.force = self.probe.create_publisher(WrenchStamped, "force_cmd", STREAM_QOS)
        self.torque = self.probe.create_publisher(WrenchStamped, "torque_cmd", STREAM_QOS)
        self.commands: list[RotorCommand] = []
        self.statuses: list[AllocationStatus] = []
        self.logs: list[Log] = []
        subs = [self.probe.create_subscription(RotorCommand, "rotor_cmd", self.commands.append, STREAM_QOS),
                self.probe.create_subscription(AllocationStatus, "allocation/status", self.statuses.append,
                                               STATUS_QOS)]
        self.probe.create_subscription(Log, "/rosout", self.logs.append, ROSOUT_QOS)
        self.executor.add_node(self.probe)
        self.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in (self.odom, self.force, self.torque))
                        and all(s.get_publisher_count() >= 1 for s in subs), what="allocator <-> probe discovery")

    # -- inputs
    def send_odom(self, stamp: int, attitude: np.ndarray) -> None:
        self.odom.publish(odom_to_msg(stamp, VehicleState(attitude=np.asarray(attitude, float))))

    def send_force(self, stamp: int, force=HOVER, frame: str = "odom") -> None:
        self.force.publish(wrench_to_msg(stamp, frame, np.asarray(force, float), np.zeros(3)))

    def send_torque(self, stamp: int, torque=(0.0, 0.0, 0.0)) -> None:
        self.torque.publish(wrench_to_msg(stamp, "base_link", np.zeros(3), np.asarray(torque, float)))

    def send(self, stamp: int, attitude: np.ndarray, force=HOVER, torque=(0.0, 0.0, 0.0)) -> None:
        self.send_odom(stamp, attitude)
        self.send_force(stamp, force)
        self.send_torque(stamp, torque)

    # -- outputs
    def allocated(self) -> list[AllocationStatus]:
        return [s for s in self.statuses if not s.failsafe]

    def allocated_stamps(self) -> list[int]:
        return [stamp_ns(s.header.stamp) for s in self.allocated()]

    def command_at(self, stamp: int) -> RotorCommand | None:
        return next((c for c in self.commands if stamp_ns(c.header.stamp) == stamp), None)

    def status_at(self, stamp: int) -> AllocationStatus | None:
        return next((s for s in self.statuses if stamp_ns(s.header.stamp) == stamp), None)

    def wait_answer(self, stamp: int) -> tuple[RotorCommand, AllocationStatus]:
        self.spin_until(lambda: self.command_at(stamp) is not None and self.status_at(stamp) is not None,
                        what=f"rotor_cmd + status at stamp {stamp}")
        return self.command_at(stamp), self.status_at(stamp)

    def log_lines(self, text: str) -> list[Log]:
        return [entry for entry in self.logs if entry.name.endswith("allocator") and text in entry.msg]


@pytest.fixture
def rig(rclpy_context):
    rigs: list[Rig] = []

    def make(**kwargs: Any) -> Rig:
        rigs.append(Rig(rclpy_context, **kwargs))
        return rigs[-1]

    yield make
    for r in rigs:
        r.close()


def wrench_of(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])


def test_level_hover_publishes_the_core_allocation_with_the_stamp_echoed(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG)
    assert r.allocator.get_fully_qualified_name() == "/hexrotor/allocator"
    r.send(T0, LEVEL)
    command, status = r.wait_answer(T0)
    expected = core(LEVEL)
    assert expected.feasible and expected.method == "exact"
    np.testing.assert_allclose(command.values, expected.commands, rtol=1e-12, atol=1e-9)
    assert command.mode == RotorCommand.MODE_ROTOR_SPEED and command.header.frame_id == "base_link"
    assert status.header.frame_id == "base_link"
    assert status.feasible and not status.failsafe and status.method == "exact" and status.reason == ""
    np.testing.assert_allclose(wrench_of(status.demanded), expected.demanded_wrench, atol=1e-9)
    np.testing.assert_allclose(wrench_of(status.achieved), expected.achieved_wrench, atol=1e-9)
    assert list(status.saturated) == [False] * 6 and status.solve_time > 0.0
    # level: the weight is shared equally by the three pairs (body force along n_xyz)
    np.testing.assert_allclose(status.demanded.force.x, AIRFRAME.weight / math.sqrt(3.0), rtol=1e-9)
    # one rotor_cmd and one status per answered stamp
    r.send(T0 + DT, LEVEL)
    r.wait_answer(T0 + DT)
    assert [stamp_ns(c.header.stamp) for c in r.commands if stamp_ns(c.header.stamp) < 2 * T0] == [T0, T0 + DT]
    assert r.allocated_stamps() == [T0, T0 + DT]


def test_force_and_torque_are_paired_by_stamp(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG)
    s1, s2, s3 = T0, T0 + DT, T0 + 2 * DT
    r.send_odom(s1, LEVEL)
    r.send_odom(s2, LEVEL)
    r.send_force(s1)
    r.send_torque(s2, (0.1, 0.0, 0.0))  # latest force s1, torque s2: no pair
    r.send_force(s2)  # now both s2
    _, status = r.wait_answer(s2)
    np.testing.assert_allclose(wrench_of(status.demanded)[3:], [0.1, 0.0, 0.0])
    r.send_torque(s1)  # late: pairs with force s1, but older than s2, allocated already
    r.send_force(s2)
    r.send_torque(s2)  # s2 again: not newer than the last allocated
    r.send(s3, LEVEL)
    r.wait_answer(s3)
    assert r.allocated_stamps() == [s2, s3]
    assert r.command_at(s1) is None


def test_world_force_is_rotated_with_the_odometry_of_the_answered_stamp(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG)
    tilted = rotated(LEVEL, "x", 0.35)
    yawed = rotated(LEVEL, "z", 1.0)
    s1, s2, s3 = T0, T0 + DT, T0 + 2 * DT
    force, torque = np.array([1.5, -2.0, AIRFRAME.weight]), np.array([0.2, -0.1, 0.05])
    r.send_odom(s1, tilted)
    r.send_odom(s2, yawed)
    r.spin_until(lambda: {s1, s2} <= set(r.allocator.supervisor.pairing.odometry_stamps), what="odometry held")
    r.send_force(s1, force)
    r.send_torque(s1, torque)  # answers s1 although s2 is the latest odometry
    command, status = r.wait_answer(s1)
    expected = core(tilted, force, torque)
    assert expected.feasible
    np.testing.assert_allclose(command.values, expected.commands, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(wrench_of(status.demanded)[:3], Rotation.from_quat(tilted).inv().apply(force),
                               atol=1e-9)
    assert not np.allclose(command.values, core(yawed, force, torque).commands, atol=1.0)
    # commands for s3 overtook its odometry: no answer until it arrives ...
    r.send_force(s3, force)
    r.send_torque(s3, torque)
    r.spin_until(lambda: r.allocator.supervisor.pairing.force_stamp == s3 == r.allocator.supervisor.pairing.torque_stamp,
                 what="s3 commands received")
    assert s3 not in r.allocated_stamps()
    # ... or until a newer odometry shows s3's was lost: then the latest attitude is used
    s4 = T0 + 3 * DT
    r.send_odom(s4, yawed)
    command, _ = r.wait_answer(s3)
    np.testing.assert_allclose(command.values, core(yawed, force, torque).commands, rtol=1e-12, atol=1e-9)


def test_upside_down_hover_is_prioritized_infeasible_and_within_limits(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG)
    upside_down = rotated(LEVEL, "x", math.pi)
    r.send(T0, upside_down)
    command, status = r.wait_answer(T0)
    expected = core(upside_down)
    values = np.array(command.values)
    assert np.all(values >= AIRFRAME.command_min) and np.all(values <= AIRFRAME.command_max)
    np.testing.assert_allclose(values, expected.commands, atol=1e-6)
    assert not status.feasible and not status.failsafe and status.method == "prioritized"
    assert "kept torque" in status.reason and "traded force along up" in status.reason, status.reason
    np.testing.assert_allclose(wrench_of(status.achieved), CORE.model.wrench(values), atol=1e-9)


def test_nothing_is_sent_until_inputs_are_fresh_and_stale_inputs_hold_descend_and_recover(rig) -> None:
    timeout = 0.5
    r = rig(parameters=[Parameter("odom_timeout", value=timeout), Parameter("wrench_timeout", value=timeout),
                        Parameter("failsafe_rate", value=40.0), Parameter("failsafe.odometry_grace", value=0.2)])
    pumping = {"odom": True, "wrench": True}
    stamp = [T0]
    hovering = VehicleState(position=np.array([0.0, 0.0, 2.0]), attitude=LEVEL)

    def pump() -> None:  # 50 Hz inputs, like the simulator + controllers
        stamp[0] += DT
        if pumping["odom"]:
            r.odom.publish(odom_to_msg(stamp[0], hovering))
        if pumping["wrench"]:
            r.send_force(stamp[0])
            r.send_torque(stamp[0])

    # odometry alone: nothing is sent (a restarted allocator must not command a flying vehicle)
    pumping["wrench"] = False
    r.probe.create_timer(0.02, pump, clock=Clock(clock_type=ClockType.STEADY_TIME))
    r.spin_until(lambda: stamp[0] > T0 + 30 * DT, what="odometry pumped for 0.6 s")
    pumping["wrench"] = True
    r.spin_until(lambda: r.statuses, what="the first allocation")
    first = r.statuses[0]  # per-writer ordering: anything sent earlier would have arrived first
    assert first.state == "nominal" and not first.failsafe and first.feasible, first.reason
    assert r.commands[0].header.stamp == first.header.stamp and stamp_ns(first.header.stamp) > T0 + 30 * DT
    hover = core(LEVEL).commands

    def last_state(state: str) -> Callable[[], bool]:
        return lambda: r.statuses and r.statuses[-1].state == state

    # controller output stale, odometry fresh: hold with the allocator's own fallback (not motors off)
    pumping["wrench"] = False
    r.spin_until(last_state("hold"), what="hold after the wrenches stop")
    status = r.statuses[-1]
    assert status.failsafe and status.method == "fallback", status
    # both stopped together: the watchdog tick names both, or (when it falls between their last
    # arrivals, which a loaded machine spreads apart) the one stale first
    assert re.search(r"^hold: force_cmd stale \d+\.\d\d s > 0\.5 s(; torque_cmd stale|$)", status.reason), status.reason
    command = r.command_at(stamp_ns(status.header.stamp))
    np.testing.assert_allclose(command.values, hover, rtol=1e-3)  # at rest at the hold point: the hover commands
    assert stamp_ns(status.header.stamp) <= stamp[0]  # answers an odometry stamp (lockstep keeps stepping)
    pumping["wrench"] = True
    r.spin_until(last_state("nominal"), what="recovery when the wrenches resume")
    assert r.statuses[-1].feasible and not r.statuses[-1].failsafe

    # odometry stale: last command kept for the grace, then the open-loop descent (below the weight)
    pumping["odom"] = False
    r.spin_until(last_state("descent"), what="open-loop descent after odometry stops")
    status = r.statuses[-1]
    assert status.failsafe and status.method == "descent" and "open-loop descent" in status.reason, status.reason
    assert np.all(np.array(r.command_at(stamp_ns(status.header.stamp)).values) < hover)
    pumping["odom"] = True
    r.spin_until(last_state("nominal"), what="recovery when odometry resumes")
    for source, target in (("waiting", "nominal"), ("nominal", "hold"), ("hold", "nominal"),
                           ("nominal", "odometry_grace"), ("odometry_grace", "descent")):
        r.spin_until(lambda: r.log_lines(f"failsafe state {source} -> {target}"), what=f"log {source} -> {target}")


def test_bad_input_is_rejected_and_the_last_good_kept(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG)
    s1, s2, s3, s4 = (T0 + k * DT for k in range(4))
    tilted = rotated(LEVEL, "y", 0.3)
    r.send(s1, LEVEL)
    r.wait_answer(s1)
    r.send_odom(s2, LEVEL)
    r.send_force(s2, (math.nan, 0.0, AIRFRAME.weight))  # rejected: latest force stays s1
    r.send_torque(s2)
    r.send_force(s2, (0.0, 0.0, AIRFRAME.weight), frame="base_link")  # wrong frame: rejected too
    r.send(s3, tilted)
    r.wait_answer(s3)
    bad = odom_to_msg(s4, VehicleState(attitude=LEVEL))
    bad.pose.pose.orientation.w = 2.0  # non-unit quaternion: rejected, the last good (s3) kept
    r.odom.publish(bad)
    r.send_force(s4)
    r.send_torque(s4)
    r.spin_until(lambda: r.log_lines("odom rejected"), what="odom rejection")
    r.send_odom(s4 + DT, tilted)  # the next good odometry: s4 is answered with the latest attitude
    command, _ = r.wait_answer(s4)
    np.testing.assert_allclose(command.values, core(tilted).commands, rtol=1e-12, atol=1e-9)
    assert r.allocated_stamps() == [s1, s3, s4]
    r.spin_until(lambda: r.log_lines("rejected"), what="rejection warning")
    assert any("NaN" in entry.msg for entry in r.log_lines("force_cmd rejected"))
    assert any("unit quaternion" in entry.msg for entry in r.log_lines("odom rejected"))


def test_a_failed_rotor_is_a_failsafe_flown_on_the_thrust_axis_left(rig) -> None:
    r = rig(parameters=[*SLOW_WATCHDOG, Parameter("failed_rotors", value=[2])])
    r.odom.publish(odom_to_msg(T0, VehicleState(position=np.array([0.0, 0.0, 2.0]), attitude=LEVEL)))
    r.send_force(T0)
    r.send_torque(T0)
    command, status = r.wait_answer(T0)
    assert command.values[1] == AIRFRAME.safe_command[1] == 0.0
    assert status.failsafe and status.state == "hold" and status.method == "thrust_axis", status
    assert status.saturated[1] and "rotor(s) [2] marked failed" in status.reason, status.reason
    assert "thrust axis [0.0, 0.707, 0.707]" in status.reason, status.reason
    # the five rotors push along the thrust axis the other two pairs leave
    achieved = wrench_of(status.achieved)
    assert achieved[:3] @ np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0) > 0.5 * AIRFRAME.weight
    result = r.allocator.set_parameters([Parameter("failed_rotors", value=[0])])[0]
    assert not result.successful and "stays failed" in result.reason


def test_parameters_are_validated_at_start_and_live(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG)
    node = r.allocator
    for name, value, text in (("allocation.method", "pseudo", "allocation.method"),
                              ("allocation.up_source", "down", "allocation.up_source"),
                              ("failed_rotors", [7], "failed_rotors"),
                              ("failed_rotors", [1, 2, 3, 4, 5, 6], "every rotor"),
                              ("odom_timeout", -1.0, "odom_timeout"),
                              ("odom_timeout", 1e9, "odom_timeout: must be <= 2"),
                              ("wrench_timeout", 3.0, "wrench_timeout: must be <= 2"),
                              ("failsafe_rate", 0.0, "failsafe_rate"),
                              ("failsafe.land_speed", 10.0, "failsafe.land_speed"),
                              ("failsafe.hold_time", -1.0, "failsafe.hold_time"),
                              ("envelope.fence.min", [0.0, 0.0, -5.0], "restart"),
                              ("airframe.mass", 6.0, "restart")):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and text in result.reason, (name, result.reason)
    assert node.get_parameter("allocation.method").value == "auto"
    assert node.set_parameters([Parameter("failsafe_rate", value=50.0)])[0].successful
    assert node._watchdog.timer_period_ns == 20_000_000  # the steady-clock watchdog was re-made
    upside_down = rotated(LEVEL, "x", math.pi)
    # prioritized on a feasible wrench: still exact, reported as prioritized
    assert node.set_parameters([Parameter("allocation.method", value="prioritized")])[0].successful
    r.send(T0, LEVEL)
    command, status = r.wait_answer(T0)
    assert status.method == "prioritized" and status.feasible
    np.testing.assert_allclose(command.values, core(LEVEL).commands, rtol=1e-6)
    # exact: the clipped baseline (comparison mode) on the infeasible case
    assert node.set_parameters([Parameter("allocation.method", value="exact")])[0].successful
    r.send(T0 + DT, upside_down)
    command, status = r.wait_answer(T0 + DT)
    expected = core(upside_down, method="exact")
    np.testing.assert_allclose(command.values, expected.commands, atol=1e-9)
    assert status.method == "exact" and not status.feasible and "clipped" in status.reason
    r.spin_until(lambda: r.log_lines("comparison mode"), what="exact-mode warning")
    # bad start-up values are refused with the parameter named
    with pytest.raises(ValueError, match="allocation.method"):
        AllocatorNode(context=node.context, parameter_overrides=[Parameter("allocation.method", value="bogus")])


def test_variable_pitch_airframe_commands_collective_pitch(rig) -> None:
    path = config_dir() / "airframes" / "paper_hexrotor_variable_pitch.yaml"
    airframe = load_airframe(path)
    overrides = [Parameter(k, value=v) for k, v in read_params_file(path).items() if k.startswith("airframe.")]
    r = rig(parameters=[*SLOW_WATCHDOG, *overrides])
    level = level_attitude(0.0, reference_plane_normal(airframe))
    force = np.array([0.0, 0.0, airframe.weight])
    r.send(T0, level, force, (0.05, 0.0, -0.02))
    command, status = r.wait_answer(T0)
    r_t = Rotation.from_quat(level).inv()
    expected = Allocator(airframe).allocate(np.concatenate([r_t.apply(force), [0.05, 0.0, -0.02]]),
                                            up=r_t.apply([0.0, 0.0, 1.0]))
    assert command.mode == RotorCommand.MODE_COLLECTIVE_PITCH and status.feasible
    np.testing.assert_allclose(command.values, expected.commands, atol=1e-9)


def test_namespace_is_remappable(rig) -> None:
    r = rig(parameters=SLOW_WATCHDOG, cli_args=["--ros-args", "-r", "__ns:=/hex1"])
    assert r.allocator.get_fully_qualified_name() == "/hex1/allocator"
    names = dict(r.allocator.get_topic_names_and_types())
    assert "/hex1/rotor_cmd" in names and "/hex1/allocation/status" in names
    r.send(T0, LEVEL)  # the probe lives in /hex1 too
    r.wait_answer(T0)


@pytest.mark.system
def test_installed_executable_runs_with_params_file_and_namespace(rclpy_context, processes) -> None:
    """`hexrotor run hexrotor_control allocator` + a params file + __ns remap; exits on Ctrl-C."""
    proc = processes.start("allocator", [
        "hexrotor", "run", "hexrotor_control", "allocator", "--ros-args",
        "--params-file", str(config_dir() / "allocator.yaml"), "-r", "__ns:=/hex2", "-p", "failsafe_rate:=50.0"])
    from rclpy.experimental import EventsExecutor

    probe = rclpy.create_node("probe", namespace="/hex2", context=rclpy_context)
    statuses: list[AllocationStatus] = []
    probe.create_subscription(AllocationStatus, "allocation/status", statuses.append, STATUS_QOS)
    executor = EventsExecutor(context=rclpy_context)
    executor.add_node(probe)
    try:
        # nothing is published while no input is fresh: feed one sample of each and get its answer
        odom = probe.create_publisher(Odometry, "odom", STREAM_QOS)
        force = probe.create_publisher(WrenchStamped, "force_cmd", STREAM_QOS)
        torque = probe.create_publisher(WrenchStamped, "torque_cmd", STREAM_QOS)

        def matched() -> bool:
            executor.spin_once(timeout_sec=0.01)
            return (all(p.get_subscription_count() >= 1 for p in (odom, force, torque))
                    or proc.poll() is not None)

        wait_for(matched, 30.0, interval=0.0, what="the allocator process subscribing")
        odom.publish(odom_to_msg(T0, VehicleState(attitude=LEVEL)))
        force.publish(wrench_to_msg(T0, "odom", HOVER, np.zeros(3)))
        torque.publish(wrench_to_msg(T0, "base_link", np.zeros(3), np.zeros(3)))

        def spun() -> bool:
            executor.spin_once(timeout_sec=0.01)
            return len(statuses) >= 1 or proc.poll() is not None

        wait_for(spun, 30.0, interval=0.0, what="the allocator process answering")
        assert proc.poll() is None, processes.dump_logs()
        assert statuses[0].state == "nominal" and stamp_ns(statuses[0].header.stamp) == T0, statuses[0]
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0, processes.dump_logs()
    finally:
        executor.shutdown()
        probe.destroy_node()


# ---------------------------------------------------------------- one airframe loader
def test_without_airframe_parameters_the_default_file_is_flown_and_shown(rclpy_context: Any) -> None:
    node = AllocatorNode(context=rclpy_context)
    try:
        assert node.airframe.name == AIRFRAME.name
        np.testing.assert_array_equal(node.airframe.positions, AIRFRAME.positions)
        assert node.airframe.motor_time_constant == AIRFRAME.motor_time_constant == 0.1
        assert node.get_parameter("airframe.motor_time_constant").value == 0.1  # what is flown is visible
    finally:
        node.destroy_node()


def test_an_airframe_file_is_not_layered_over_the_default(rclpy_context: Any) -> None:
    # A user's airframe without motor_time_constant: the default's 0.1 s must not fill it in.
    params = read_params_file(default_airframe_path())
    del params["airframe.motor_time_constant"]
    overrides = [Parameter(name, value=value) for name, value in params.items()]
    with pytest.raises(ValueError, match="airframe.motor_time_constant: missing"):
        AllocatorNode(context=rclpy_context, parameter_overrides=overrides)
    with pytest.raises(ValueError, match="airframe.rotor_kind: missing"):  # one key alone is not an airframe
        AllocatorNode(context=rclpy_context, parameter_overrides=[Parameter("airframe.mass", value=4.0)])

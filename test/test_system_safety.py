"""System tests of the flight-safety design: each fault of the safety issue's table, with real processes over DDS.

The four nodes run as separate processes in real time (`hexrotor run ...`, the node set's own
parameter files), the vehicle hovering at 2 m (``start_hovering``). The simulator's odometry is
published as ``odom_raw`` and the position controller's force as ``force_raw``; this test relays
both to ``odom`` and ``force_cmd``, which is where it injects the faults (gaps, frozen stamps,
NaN, a 1 ns offset). What each test measures from the simulator's own odometry: touchdown speed,
altitude lost before a landing began, horizontal excursion, time from the fault to the first
failsafe status. Every wait is bounded and on a condition. ``failsafe.hold_time`` is shortened
to 1 s in the tests that fly a landing to its end, to keep the runs short (the default, 5 s,
only lengthens the hold).
"""
from __future__ import annotations

import math
import os
import signal
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from hexrotor_bringup.node_set import NODES, params_files, ros_arguments
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import config_dir, default_airframe_path, read_params_file
from hexrotor_control.nodes.cdr import read_header_stamp
from hexrotor_control.nodes.common import RECORDED_STREAM_QOS, SETPOINT_QOS, STATUS_QOS, STREAM_QOS, make_executor
from hexrotor_control.nodes.convert import deserialize, odom_from_raw, pose_setpoint_to_msg, stamp_ns
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from scipy.spatial.transform import Rotation
from trajectory_msgs.msg import MultiDOFJointTrajectory

from conftest import ROOT, wait_for
from hexrotor_msgs.msg import AllocationStatus, RotorCommand

pytestmark = pytest.mark.system

PEERS = ROOT / "test" / "peers"
AIRFRAME = load_airframe(default_airframe_path())
LEVEL = level_attitude(0.0, AIRFRAME)
HOVER = np.array([0.0, 0.0, 2.0])
MAX_TOUCHDOWN = 1.0  # m/s
EXCURSION_OVER_DDS = 3.5  # m: a rotor failure's horizontal excursion over DDS in real time (test text)
SPEED_TOLERANCE = 1.03  # flown speed / envelope limit over DDS in real time (quiet: 1.000; loaded CI: up to 1.015)
START_TIMEOUT = 60.0  # s: processes up, discovered, hovering
SPEC = {spec.name: spec for spec in NODES}
OVERRIDES = {
    "simulator": {"start_hovering": "true", "simulation.initial_position": "[0.0,0.0,2.0]"},
    "allocator": {},
    "position_controller": {},
    "attitude_controller": {},
}
# The tests that fly a landing to its end hold 1 s instead of the default 5 s (shorter runs); the
# others keep the default, which also rides out the stalls of a saturated machine without landing.
SHORT_HOLD = {"allocator": {"failsafe.hold_time": "1.0"}, "simulator": {"rotor_cmd_loss.hold_time": "1.0"}}
REMAPS = {"simulator": ["-r", "odom:=odom_raw"], "position_controller": ["-r", "force_cmd:=force_raw"]}


@dataclass
class Faults:
    """What the relay does to odom and force_cmd (changed by the test while it runs)."""

    drop_odometry: bool = False
    frozen_stamp: int | None = None  # odometry republished with this stamp
    freeze_odometry: bool = False
    nan_force: bool = False
    force_offset_ns: int = 0


@dataclass
class Record:
    odometry: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)  # (wall, position, velocity)
    odometry_stamps: list[int] = field(default_factory=list)  # ns, the simulator's sim time, parallel
    statuses: list[tuple[float, AllocationStatus]] = field(default_factory=list)
    rotor_cmd_times: list[float] = field(default_factory=list)
    # (wall, sim-time age of each rotor_cmd as it arrives: the newest odometry stamp minus the odometry
    # stamp the command answers, s) - the loop's delay in the simulator's time, as this observer sees it
    rotor_cmd_ages: list[tuple[float, float]] = field(default_factory=list)
    simulator_status: list[DiagnosticStatus] = field(default_factory=list)


def _stamp(raw: bytes, message_type: type) -> int:
    """The header stamp (ns) of a serialized message."""
    stamp = read_header_stamp(raw)
    return stamp_ns(deserialize(raw, message_type).header.stamp) if stamp is None else stamp


class Flight:
    """The node set hovering at 2 m, a relay for fault injection and an observer, spun from the test thread."""

    def __init__(self, processes, context, namespace: str, extra: dict[str, dict[str, str]] | None = None,
                 relay: bool = True) -> None:
        self.processes, self.namespace = processes, namespace
        self.extra = extra or {}
        self.relay = relay  # False: no fault injection, the nodes talk directly (odom observed as it is)
        self.procs = {}
        self.log_names: dict[str, str] = {}  # node -> its latest process's log name
        for name in ("simulator", "position_controller", "attitude_controller", "allocator"):
            self.start(name)
        self.node = rclpy.create_node("safety_test", namespace=namespace, context=context)
        self.executor = make_executor(context)
        self.executor.add_node(self.node)
        self.faults = Faults()
        self.record = Record()
        n = self.node
        self.odom_pub = n.create_publisher(Odometry, "odom", STREAM_QOS)
        self.force_pub = n.create_publisher(WrenchStamped, "force_cmd", STREAM_QOS)
        self.pose_pub = n.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
        self.trajectory_pub = n.create_publisher(MultiDOFJointTrajectory, "setpoint/trajectory", SETPOINT_QOS)
        self.rotor_cmd_pub = n.create_publisher(RotorCommand, "rotor_cmd", STREAM_QOS)
        # odometry, forces and commands as bytes, read as the chain reads them and relayed as they came
        # unless a fault rewrites them: the observer keeps up at 200 Hz on a busy 2-core machine
        n.create_subscription(Odometry, "odom_raw" if relay else "odom", self._on_odom, RECORDED_STREAM_QOS, raw=True)
        if relay:
            n.create_subscription(WrenchStamped, "force_raw", self._on_force, STREAM_QOS, raw=True)
        n.create_subscription(AllocationStatus, "allocation/status",
                              lambda m: self.record.statuses.append((time.monotonic(), m)), STATUS_QOS)
        n.create_subscription(RotorCommand, "rotor_cmd", self._on_rotor_cmd, STREAM_QOS, raw=True)
        n.create_subscription(DiagnosticStatus, "simulator/status", self.record.simulator_status.append, STATUS_QOS)
        self.spin_until(lambda: self.hovering(), START_TIMEOUT, "the node set hovering under nominal allocation")

    def start(self, name: str):
        spec = SPEC[name]
        overrides = {**OVERRIDES[name], **self.extra.get(name, {})}
        args = ros_arguments(spec, self.namespace, params_files(spec), overrides)
        if self.relay:
            args += REMAPS.get(name, [])
        self.log_names[name] = f"{name}{len(self.processes.procs)}"
        self.procs[name] = self.processes.start(self.log_names[name],
                                                ["hexrotor", "run", spec.package, spec.executable, *args])
        return self.procs[name]

    def kill(self, name: str) -> None:
        os.killpg(self.procs[name].pid, signal.SIGKILL)
        self.procs[name].wait(timeout=10)

    def stop(self) -> None:
        """End this node set (its processes killed, the observer closed)."""
        for name in list(self.procs):
            if self.procs[name].poll() is None:
                self.kill(name)
        self.close()

    def _on_rotor_cmd(self, raw: bytes) -> None:
        now = time.monotonic()
        self.record.rotor_cmd_times.append(now)
        if self.record.odometry_stamps:
            self.record.rotor_cmd_ages.append((now, (self.record.odometry_stamps[-1] - _stamp(raw, RotorCommand)) * 1e-9))

    # -- the relay
    def _on_odom(self, raw: bytes) -> None:
        stamp, state = odom_from_raw(raw)
        self.record.odometry.append((time.monotonic(), state.position.copy(), state.velocity.copy()))
        self.record.odometry_stamps.append(stamp)
        f = self.faults
        if f.drop_odometry or not self.relay:
            return
        if f.freeze_odometry:
            if f.frozen_stamp is None:
                f.frozen_stamp = stamp
            msg = deserialize(raw, Odometry)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(f.frozen_stamp, 1_000_000_000)
            self.odom_pub.publish(msg)
            return
        self.odom_pub.publish(raw)

    def _on_force(self, raw: bytes) -> None:
        f = self.faults
        if not (f.nan_force or f.force_offset_ns):
            self.force_pub.publish(raw)
            return
        msg = deserialize(raw, WrenchStamped)
        if f.nan_force:
            msg.wrench.force.x = math.nan
        if f.force_offset_ns:
            ns = stamp_ns(msg.header.stamp) + f.force_offset_ns
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        self.force_pub.publish(msg)

    # -- waiting
    def spin_until(self, predicate, timeout: float, what: str) -> None:
        def check() -> bool:
            self.executor.spin_once(timeout_sec=0.005)
            return predicate()
        wait_for(check, timeout, interval=0.0, what=what)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() >= end, seconds + 5.0, f"{seconds} s of flight")

    def state(self) -> str:
        return self.record.statuses[-1][1].state if self.record.statuses else ""

    def hovering(self) -> bool:
        odometry = self.record.odometry
        return (self.state() == "nominal" and len(odometry) > 200
                and np.linalg.norm(odometry[-1][1] - HOVER) < 0.02 and np.linalg.norm(odometry[-1][2]) < 0.02)

    def wait_state(self, state: str, timeout: float = 30.0) -> None:
        self.spin_until(lambda: self.state() == state, timeout, f"allocation/status state {state!r}")

    def ends_with(self, t0: float, states: list[str]) -> bool:
        """The states since ``t0`` end with ``states`` (a busy machine may add recoverable episodes before)."""
        return self.states_since(t0)[-len(states):] == states

    def states_since(self, t0: float) -> list[str]:
        """The allocator's states from ``t0`` on, each run of one state once, leading nominal left out."""
        seen: list[str] = []
        for t, status in self.record.statuses:
            if t >= t0 and (not seen or seen[-1] != status.state) and (seen or status.state != "nominal"):
                seen.append(status.state)
        return seen

    def landed_and_still(self) -> bool:
        odometry = self.record.odometry
        return bool(odometry) and odometry[-1][1][2] < 1e-3 and np.linalg.norm(odometry[-1][2]) < 1e-3

    def set_parameter(self, node: str, name: str, value: float) -> tuple[bool, str]:
        client = self.node.create_client(SetParameters, f"{self.namespace}/{node}/set_parameters")
        self.spin_until(client.service_is_ready, 15.0, f"{node}/set_parameters")
        request = SetParameters.Request(parameters=[ParameterMsg(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))])
        future = client.call_async(request)
        self.spin_until(future.done, 15.0, f"set {node} {name}")
        result = future.result().results[0]
        return result.successful, result.reason

    # -- figures
    def outcome(self, fault_time: float, landing: tuple[str, ...] = ("land", "descent", "landed")) -> dict[str, float]:
        """Figures from ``fault_time`` on; the altitude loss counts until a state in ``landing``."""
        rows = [(t, p, v) for t, p, v in self.record.odometry if t >= fault_time]
        p0 = rows[0][1]
        landing_started = next((t for t, s in self.record.statuses if t >= fault_time
                                and s.state in landing), math.inf)
        touchdown = 0.0
        for (_, _, v_before), (_, p, _) in zip(rows, rows[1:]):
            if p[2] <= 1e-4:
                touchdown = abs(float(v_before[2]))
                break
        first = next((t for t, s in self.record.statuses if t >= fault_time and s.failsafe), math.inf)
        return {
            "touchdown_speed": touchdown,
            "altitude_loss": max(float(p0[2] - min((p[2] for t, p, _ in rows if t < landing_started),
                                                   default=p0[2])), 0.0),
            "excursion": max(float(np.linalg.norm(p[:2] - p0[:2])) for _, p, _ in rows),
            "first_failsafe": first - fault_time,
        }

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def flight(processes, rclpy_context, ros_namespace):
    flights: list[Flight] = []

    def make(extra: dict[str, dict[str, str]] | None = None, relay: bool = True) -> Flight:
        # each flight of a test in its own namespace (a test may fly again: see the rotor failure)
        namespace = ros_namespace if not flights else f"{ros_namespace}_{len(flights)}"
        flights.append(Flight(processes, rclpy_context, namespace, extra, relay))
        return flights[-1]

    yield make
    for f in flights:
        f.close()


def report(name: str, figures: dict[str, float]) -> None:
    print(f"{name}: " + ", ".join(f"{k} {v:.3f}" for k, v in figures.items()))


# ------------------------------------------------------------------------- faults that land
@pytest.mark.parametrize("controller", ["position_controller", "attitude_controller"])
def test_a_killed_controller_is_held_through_then_landed_slowly(flight, controller: str) -> None:
    f = flight(SHORT_HOLD, relay=False)
    fault = time.monotonic()
    f.kill(controller)
    f.spin_until(f.landed_and_still, 40.0, "hold, land and rest on the ground")
    f.wait_state("landed")
    figures = f.outcome(fault)
    report(f"{controller} SIGKILL", figures)
    assert f.ends_with(fault, ["hold", "land", "landed"]), f.states_since(fault)
    assert 0.0 < figures["touchdown_speed"] <= MAX_TOUCHDOWN, figures
    assert figures["altitude_loss"] < 0.1 and figures["excursion"] < 0.1, figures
    assert figures["first_failsafe"] < 3.0, figures  # the 0.5 s watchdog (loose: a busy machine)
    status = f.record.statuses[-1][1]
    assert status.method == "safe" and list(status.saturated) == [True] * 6  # motors off on the ground


def test_frozen_odometry_stamp_descends_open_loop_and_stops_on_the_ground(flight) -> None:
    f = flight(SHORT_HOLD)
    fault = time.monotonic()
    f.faults.freeze_odometry = True
    f.spin_until(f.landed_and_still, 40.0, "open-loop descent to the ground")
    f.wait_state("landed", 40.0)
    figures = f.outcome(fault)
    report("frozen odometry stamp", figures)
    assert f.ends_with(fault, ["descent", "landed"]), f.states_since(fault)  # nothing is sent during the grace
    assert 0.0 < figures["touchdown_speed"] <= MAX_TOUCHDOWN, figures


def test_force_stamped_one_ns_off_is_no_progress_held_then_landed(flight) -> None:
    f = flight(SHORT_HOLD)
    fault = time.monotonic()
    f.faults.force_offset_ns = 1
    f.spin_until(f.landed_and_still, 40.0, "hold, land and rest on the ground")
    figures = f.outcome(fault)
    report("force stamped 1 ns off", figures)
    statuses = [s for t, s in f.record.statuses if t >= fault and s.state == "hold"]
    assert statuses and "no allocation for" in statuses[0].reason, statuses[:1]
    assert 0.0 < figures["touchdown_speed"] <= MAX_TOUCHDOWN and figures["excursion"] < 0.1, figures


def test_a_killed_allocator_is_landed_by_the_vehicle_and_a_restarted_one_sends_nothing_stale(flight) -> None:
    f = flight(SHORT_HOLD, relay=False)
    fault = time.monotonic()
    f.kill("allocator")
    f.spin_until(lambda: f.record.simulator_status and "landed" in f.record.simulator_status[-1].message
                 and f.landed_and_still(), 40.0, "the simulated flight controller landing")
    figures = f.outcome(fault)
    del figures["altitude_loss"], figures["first_failsafe"]  # no allocator status: the simulator landed it
    report("allocator SIGKILL", figures)
    assert 0.0 < figures["touchdown_speed"] <= MAX_TOUCHDOWN and figures["excursion"] < 0.1, figures
    assert any("rotor_cmd lost: hold" in s.message for s in f.record.simulator_status)
    restarted = time.monotonic()
    f.start("allocator")
    f.spin_until(lambda: any(t > restarted for t, _ in f.record.statuses), 30.0, "the restarted allocator")

    def transitions() -> list[str]:
        return [line for line in f.processes.log(f.log_names["allocator"]).splitlines() if "failsafe state" in line]

    f.spin_until(transitions, 30.0, "the restarted allocator's first transition")
    # its first transition is waiting -> nominal: nothing was sent before its inputs were fresh (its
    # status topic may be matched by this observer only after the first messages, so the log says it)
    assert "failsafe state waiting -> nominal" in transitions()[0], transitions()


# ------------------------------------------------------------------------- faults recovered
def test_an_odometry_gap_of_one_second_is_flown_through_and_recovered(flight) -> None:
    f = flight()
    fault = time.monotonic()
    f.faults.drop_odometry = True
    f.spin_for(1.0)
    f.faults.drop_odometry = False
    f.spin_until(lambda: f.state() == "nominal" and f.hovering(), 30.0, "back to nominal hover")
    figures = f.outcome(fault, landing=("land", "landed"))  # the short open-loop descent counts as loss
    report("odometry gap 1 s", figures)
    assert "descent" in f.states_since(fault) and figures["touchdown_speed"] == 0.0, (f.states_since(fault), figures)
    assert figures["altitude_loss"] < 0.5 and figures["excursion"] < 0.1, figures


def test_one_second_of_nan_force_is_held_and_recovered(flight) -> None:
    f = flight()
    fault = time.monotonic()
    f.faults.nan_force = True
    f.spin_for(1.0)
    f.faults.nan_force = False
    f.spin_until(lambda: f.state() == "nominal" and f.hovering(), 30.0, "back to nominal hover")
    figures = f.outcome(fault)
    report("NaN force 1 s", figures)
    assert "hold" in f.states_since(fault) and f.state() == "nominal", f.states_since(fault)
    assert figures["touchdown_speed"] == 0.0 and figures["altitude_loss"] < 0.05, figures


# ------------------------------------------------------------------------- rotor failures
ROTOR_FAILURE_AT = 15.0  # s of simulated time (the simulator reads failures at start): hovering by then


ATTEMPTS = 3  # flights, when the loaded machine made a failure a double fault (below)
PREMISE_WINDOW = 1.0  # s before the failure: the allocator nominal throughout, or it was no failure *in hover*


@pytest.mark.parametrize("rotor", [1, 3])
def test_a_rotor_failing_in_hover_is_detected_and_landed(flight, rotor: int) -> None:
    # the short hold: a vehicle that lost a rotor should not linger. The premise is a rotor failing in
    # nominal hover. A saturated machine can starve the allocator of odometry for 0.5 s at any moment
    # (a failsafe episode of its own, recovered from); when that happens within PREMISE_WINDOW of the
    # failure, the failure meets a vehicle already in a fallback - a double fault, not this test's case
    # (CI saw one: a dead rotor flown on the full fallback until detection, 6.7 m away, 4.5 m/s). Such a
    # flight is reported and flown again, at most ATTEMPTS times; the premise is checked on the
    # allocator's own states, never on the outcome.
    for attempt in range(1, ATTEMPTS + 1):
        f, fault, (detected_at, status) = fly_rotor_failure(flight, rotor)
        before = [s.state for t, s in f.record.statuses
                  if fault - PREMISE_WINDOW <= t < detected_at and s.state != "nominal"]
        if not before:
            break
        report(f"rotor {rotor} failure, attempt {attempt}: a double fault (the allocator in {sorted(set(before))} "
               f"within {PREMISE_WINDOW} s of the failure): flying again", {})
        f.stop()
    else:
        pytest.fail(f"every one of {ATTEMPTS} flights met the failure in a failsafe the machine caused")
    assert f"rotor failure detected (rotor {rotor}:" in status.reason and status.method == "thrust_axis", status
    f.spin_until(f.landed_and_still, 40.0, "reorient, hold, land")
    f.wait_state("landed")
    figures = f.outcome(fault)
    landed = next(t for t, s in f.record.statuses if t >= fault and s.state == "landed")
    figures["largest_command_age"] = max(age for t, age in f.record.rotor_cmd_ages if fault <= t < landed)
    figures["attempt"] = attempt
    report(f"rotor {rotor} failure", figures)
    assert f.ends_with(fault, ["hold", "land", "landed"]), f.states_since(fault)
    assert 0.0 < figures["touchdown_speed"] <= MAX_TOUCHDOWN, figures
    # from 2 m: never near the ground; the excursion is the price of a tilt loop gentle enough for
    # 60 ms of loop delay (docs/paper-notes.md, "Losing a rotor"), and it grows with the detection time:
    # 2.05 m in process (85 ms); over DDS 1.45-2.19 m (0.09-0.15 s), on a loaded CI machine 2.63-2.68 m (0.17 s)
    assert figures["altitude_loss"] < 1.5 and figures["excursion"] < EXCURSION_OVER_DDS, figures


def fly_rotor_failure(flight, rotor: int):
    """A node set hovering, rotor ``rotor`` failing at ROTOR_FAILURE_AT: (flight, the failure in wall time,
    (when and which status first reported it))."""
    f = flight({"allocator": SHORT_HOLD["allocator"],
                "simulator": {**SHORT_HOLD["simulator"], "simulation.failure_rotors": f"[{rotor}]",
                              "simulation.failure_times": f"[{ROTOR_FAILURE_AT}]"}}, relay=False)
    assert f.state() == "nominal"

    def detected():
        return next(((t, s) for t, s in f.record.statuses if "rotor failure detected" in s.reason), None)

    # sim time runs behind wall time when a saturated machine makes the simulator miss ticks
    f.spin_until(lambda: f.record.odometry_stamps and f.record.odometry_stamps[-1] >= ROTOR_FAILURE_AT * 1e9,
                 ROTOR_FAILURE_AT * 10.0, "the simulation reaching the failure time")
    f.spin_until(lambda: detected() is not None, 30.0, "the rotor failure detected")
    # the failure in wall time: when the simulator's odometry reached the failure's sim time
    index = next(i for i, ns in enumerate(f.record.odometry_stamps) if ns >= ROTOR_FAILURE_AT * 1e9)
    return f, f.record.odometry[index][0], detected()


# ------------------------------------------------------------------------- bad setpoints and parameters
def hold_figures(f: Flight, since: float) -> dict[str, float]:
    rows = [p for t, p, _ in f.record.odometry if t >= since]
    return {"altitude_error": max(abs(p[2] - HOVER[2]) for p in rows),
            "horizontal_error": max(float(np.linalg.norm(p[:2] - HOVER[:2])) for p in rows)}


def no_landing(f: Flight, since: float) -> bool:
    """No landing began. A saturated machine may add recoverable episodes (a hold, a short
    open-loop descent while odometry stalls): the vehicle is still flown and comes back."""
    return all(s.state not in ("land", "landed") for t, s in f.record.statuses if t >= since)


def test_attitudes_the_airframe_cannot_hover_at_are_replaced_and_never_crash(flight, processes) -> None:
    f = flight(relay=False)
    for name, axis, angle in (("180 deg about x", [1.0, 0.0, 0.0], 180.0),
                              ("50 deg about a diagonal", [1.0, 1.0, 0.0], 50.0)):
        requested = (Rotation.from_rotvec(np.radians(angle) * np.asarray(axis) / np.linalg.norm(axis))
                     * Rotation.from_quat(LEVEL)).as_quat()
        since = time.monotonic()
        f.pose_pub.publish(pose_setpoint_to_msg(HOVER, requested))
        f.spin_for(6.0)
        figures = hold_figures(f, since)
        report(f"attitude {name}", figures)
        assert no_landing(f, since) and figures["altitude_error"] < 0.5, figures  # never near the ground
        assert figures["horizontal_error"] < 2.0, figures  # 0.14-0.21 m on a quiet machine; before: 80 m
    log = processes.log(next(n for n, _, _ in processes.procs if n.startswith("attitude_controller")))
    assert log.count("not hoverable") >= 2 and "replaced by" in log, log[-2000:]


def test_pose_setpoints_in_other_frames_are_refused(flight, processes) -> None:
    f = flight(relay=False)
    position_log = next(n for n, _, _ in processes.procs if n.startswith("position_controller"))
    since = time.monotonic()
    for frame in ("base_link", "map"):
        msg = pose_setpoint_to_msg(np.zeros(3), None)  # (0, 0, 0) in base_link would be "go to the ground"
        msg.header.frame_id = frame
        f.pose_pub.publish(msg)
        f.spin_until(lambda: f"'{frame}'" in processes.log(position_log), 20.0, f"frame {frame} refused")
        f.spin_for(1.0)
    figures = hold_figures(f, since)
    assert figures["altitude_error"] < 0.01 and figures["horizontal_error"] < 0.01, figures
    assert "setpoint/pose rejected" in processes.log(position_log)


def test_unstable_gains_absurd_timeouts_and_out_of_range_rotor_commands_are_refused(flight) -> None:
    f = flight(relay=False)
    since = time.monotonic()
    for node, name, value, text in (("position_controller", "natural_frequency", 100.0, "unstable"),
                                    ("attitude_controller", "rate_gain", 1000.0, "rate_gain"),
                                    ("position_controller", "odom_timeout", 1e9, "must be <= 2"),
                                    ("allocator", "odom_timeout", 1e9, "must be <= 2")):
        ok, reason = f.set_parameter(node, name, value)
        assert not ok and text in reason, (node, name, reason)
    # rotor_cmd of -900 or 1e6 rad/s straight into the simulator: refused and counted, not clipped
    f.spin_until(lambda: f.rotor_cmd_pub.get_subscription_count() >= 1, 20.0, "the simulator subscribing rotor_cmd")
    for bad in (-900.0, 1e6):
        command = RotorCommand(mode=RotorCommand.MODE_ROTOR_SPEED, values=[bad] + [532.0] * 5)
        command.header.frame_id = "base_link"
        f.rotor_cmd_pub.publish(command)

    def counted() -> bool:
        return any(v.key == "rejected_commands" and int(v.value) >= 2 for s in f.record.simulator_status
                   for v in s.values)

    f.spin_until(counted, 20.0, "two rejected commands in simulator/status")
    f.spin_for(1.0)
    figures = hold_figures(f, since)
    assert no_landing(f, since) and figures["altitude_error"] < 0.05, figures
    assert figures["horizontal_error"] < 0.01, figures


# ------------------------------------------------------------------------- the envelope and bounded work
ENVELOPE = read_params_file(config_dir() / "envelope.yaml", "position_controller")


def test_a_setpoint_1000_m_away_is_clamped_to_the_fence_and_flown_at_the_configured_speed(flight, processes) -> None:
    f = flight(relay=False)
    limit = ENVELOPE["envelope.max_speed.horizontal"]
    since = time.monotonic()
    f.pose_pub.publish(pose_setpoint_to_msg(np.array([1000.0, 0.0, 2.0]), None))
    f.spin_for(8.0)
    speeds = [float(np.linalg.norm(v[:2])) for t, _, v in f.record.odometry if t >= since]
    report("setpoint 1000 m away", {"peak_horizontal_speed": max(speeds), "limit": limit})
    # the law's reference never exceeds the limit (pinned in process: at most the limit, test_flight_envelope.py);
    # flown in real time the loop's delay adds a little overshoot when the machine is loaded (CI: 5.015)
    assert max(speeds) <= limit * SPEED_TOLERANCE, max(speeds)
    assert max(speeds) > 0.95 * limit and no_landing(f, since)
    position_log = next(n for n, _, _ in processes.procs if n.startswith("position_controller"))
    assert "outside the fence" in processes.log(position_log) or "clamped" in processes.log(position_log)


def test_setpoints_of_1e300_and_1e308_are_clamped_and_everything_stays_finite(flight) -> None:
    f = flight(relay=False)
    since = time.monotonic()
    f.pose_pub.publish(pose_setpoint_to_msg(np.array([1e308, -1e300, 1e308]), None))
    f.spin_for(4.0)
    statuses = [s for t, s in f.record.statuses if t >= since]
    assert statuses and no_landing(f, since)
    for s in statuses:
        w = s.demanded
        assert all(math.isfinite(v) for v in (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z))
    velocities = [v for t, _, v in f.record.odometry if t >= since]
    assert max(float(np.linalg.norm(v[:2])) for v in velocities) <= ENVELOPE["envelope.max_speed.horizontal"] * SPEED_TOLERANCE
    assert max(float(v[2]) for v in velocities) <= ENVELOPE["envelope.max_speed.vertical_up"] * SPEED_TOLERANCE


def answered_share(f: Flight, start: float, end: float) -> float:
    """rotor_cmd received per odometry received in [start, end] (wall): how much of its input the chain answers."""
    odometry = sum(1 for t, _, _ in f.record.odometry if start <= t <= end)
    return sum(1 for t in f.record.rotor_cmd_times if start <= t <= end) / max(odometry, 1)


def rotor_cmd_gaps(f: Flight, since: float) -> tuple[float, float]:
    times = [t for t in f.record.rotor_cmd_times if t >= since]
    return len(times) / (times[-1] - times[0]), float(np.max(np.diff(times)))


def test_a_100k_point_trajectory_is_refused_unread_and_the_control_path_keeps_its_rate(flight, processes) -> None:
    f = flight(relay=False)
    before = time.monotonic()
    f.spin_for(3.0)  # the baseline: the same rate with no trajectory, on the machine as it is now
    baseline, _ = rotor_cmd_gaps(f, before)
    since = time.monotonic()
    sender = processes.python("big_trajectory", str(PEERS / "big_trajectory.py"), f.namespace, "100000")  # 18 MB
    f.spin_until(lambda: sender.poll() is not None, 60.0, "the 100k-point trajectory sent and acknowledged")
    assert sender.returncode == 0, processes.log("big_trajectory")
    f.spin_for(1.0)
    rate, gap = rotor_cmd_gaps(f, since)
    report("100k-point trajectory", {"rotor_cmd_rate": rate, "largest_gap": gap, "rate_without_it": baseline})
    # Blocking was 32 s in the callback. Quiet: 186 Hz of 200 and gaps of 0.12 s (a slower machine, quiet:
    # 89 Hz, 0.17 s). 18 MB through DDS costs the receivers CPU beside the sender's; on a saturated machine that
    # may trip a recoverable hold (CI: 54 Hz, a 1.24 s gap), never a landing. As for the setpoint flood,
    # the rate is compared with the same machine's rate just before
    assert no_landing(f, since) and rate > 0.25 * baseline and gap < 2.0, (rate, gap, baseline)
    for name in ("position_controller", "attitude_controller"):
        log = processes.log(next(n for n, _, _ in processes.procs if n.startswith(name)))
        assert "refused unread" in log, log[-2000:]
    figures = hold_figures(f, since)
    assert figures["altitude_error"] < 0.05 and figures["horizontal_error"] < 0.05, figures


def test_setpoints_at_2_khz_do_not_starve_the_control_path(flight, processes) -> None:
    f = flight(relay=False)
    before = time.monotonic()
    f.spin_for(4.0)  # the baseline: the same window with no flood, on the machine as it is now
    baseline = answered_share(f, before, time.monotonic())
    flood = processes.python("flood", str(PEERS / "setpoint_flood.py"), f.namespace, "2000", "4", "0.0", "0.0", "2.0")
    since = time.monotonic()
    f.spin_until(lambda: flood.poll() is not None, 30.0, "the 2 kHz flood to end")
    assert flood.returncode == 0, processes.log("flood")
    answered = answered_share(f, since + 0.5, time.monotonic())
    rate, gap = rotor_cmd_gaps(f, since + 0.5)
    report("2 kHz setpoints", {"rotor_cmd_rate": rate, "largest_gap": gap, "odometry_answered": answered,
                               "answered_without_flood": baseline})
    # starving is the chain answering less of the odometry that arrives than it does unflooded. Quiet:
    # 191 Hz of 200, gaps of 0.06 s (before setpoints were parsed once per control period: 72-87 Hz,
    # 0.85 s - pinned in-process by test_controller_envelope_nodes.py). With every core busy the flood's
    # delivery alone takes half to two thirds of the answers (gaps up to 1.1 s seen; docs/architecture.md,
    # "Setpoint floods"): held through, never starved into silence or a landing
    assert no_landing(f, since) and answered > 0.25 * baseline, (rate, gap, answered, baseline)
    figures = hold_figures(f, since)
    assert figures["altitude_error"] < 0.05 and figures["horizontal_error"] < 0.05, figures

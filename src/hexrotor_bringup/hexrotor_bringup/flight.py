"""Fly one plan with the node set as separate processes (DDS), optionally recorded; keep the odometry.

The one runner behind `hexrotor fly`, `make demo` and the system tests. Determinism: controllers and
allocator start first and hold every setpoint (the pose for t = 0 and the one trajectory for later
times, both transient-local and acknowledged, in that order) before the simulator starts, so every
run begins at sim time 0 with the same inputs; in lockstep the run is then bit-for-bit repeatable.
The simulator waits for every odometry reader (the chain, this runner and the recorder when asked
for) before its first step, so the bag holds every sample.
In lockstep the chain's watchdog timeouts are set to their largest (2 s): there a stall means the
simulator waits, and a loaded machine must not trip a failsafe (it would change the flight).
Live parameter changes are set through the parameter services when the odometry passes their time:
in lockstep that moment depends on scheduling, so a plan with changes is repeatable only to a sample.
"""
from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.cdr import read_header_stamp
from hexrotor_control.nodes.common import RECORDED_STREAM_QOS, SETPOINT_QOS, make_executor
from hexrotor_control.nodes.convert import (
    TrajectoryPoint,
    deserialize,
    odom_from_raw,
    pose_setpoint_to_msg,
    rotor_state_from_msg,
    stamp_ns,
    trajectory_to_msg,
)
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexrotor_bringup.analysis.scenarios import START, attitude_step_target
from hexrotor_bringup.processes import stop_process_groups

CHAIN = ("position_controller", "attitude_controller", "allocator")
# Lockstep: a stall of the (wall-clock) stream is the simulator waiting, not a vehicle fault; the
# chain's watchdogs get their largest timeouts so a loaded machine does not trip a failsafe.
LOCKSTEP_WATCHDOGS = ("position_controller:odom_timeout:=2.0", "attitude_controller:odom_timeout:=2.0",
                      "allocator:odom_timeout:=2.0", "allocator:wrench_timeout:=2.0",
                      "allocator:failsafe.progress_timeout:=2.0")
CHAIN_ODOM_READERS = 3  # the two controllers and the allocator
STOP_GRACE = 15.0  # s: a recorder finishing its file, a node flushing its log


@dataclass(frozen=True)
class ParameterChange:
    time: float  # s of sim time
    node: str
    name: str
    value: Any


@dataclass(frozen=True)
class NodeSetPlan:
    """What one flight sends and sets: the t = 0 pose, the later setpoints as one trajectory, the parameters."""

    label: str
    airframe: str  # a name in config/airframes or a file
    duration: float  # s of simulated time
    pose: tuple[np.ndarray, np.ndarray | None]  # the setpoint at t = 0: position, attitude (None: level)
    trajectory_header_ns: int | None = None  # the later setpoints: one trajectory from this stamp
    trajectory: tuple[TrajectoryPoint, ...] = ()
    parameters: tuple[str, ...] = ()  # NODE:NAME:=VALUE for hexrotor up (the mode is added by the runner)
    parameter_changes: tuple[ParameterChange, ...] = ()


@dataclass(frozen=True)
class Flight:
    """A Sec. VIII step flight from level hover at START (the tests' and the paper's maneuvers)."""

    label: str
    airframe: str
    step: np.ndarray
    attitude_step: bool
    params: tuple[str, ...]  # NODE:NAME:=VALUE for hexrotor up
    duration: float  # s of simulated time

    def plan(self) -> NodeSetPlan:
        airframe = load_airframe(airframe_path(self.airframe))
        target = attitude_step_target(airframe) if self.attitude_step else level_attitude(0.0, airframe)
        return NodeSetPlan(self.label, self.airframe, self.duration, (START + self.step, target), parameters=(
            *self.params, f"simulator:duration:={self.duration}", "simulator:start_hovering:=true",
            f"simulator:simulation.initial_position:=[{START[0]},{START[1]},{START[2]}]"))


@dataclass
class FlightOutcome:
    trace: dict[str, Any]  # odometry trace, see fly_plan
    node_failure: str | None = None  # which process died, and how; None when all finished
    recorder_status: int | None = None  # the recorder's exit status (None: not recorded)
    parameter_results: list[str] = field(default_factory=list)  # one line per live parameter change


def _up(only: Sequence[str], airframe: str, params: Sequence[str], namespace: str, log) -> subprocess.Popen:
    argv = ["hexrotor", "up", "--ns", namespace, "--airframe", airframe, "--only", *only]
    for item in params:
        argv += ["-p", item]
    return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def fly_node_set(flight: Flight, namespace: str, log, mode: str = "lockstep") -> dict[str, np.ndarray]:
    """Fly a step ``flight`` under ``namespace`` (node output to ``log``); the odometry trace."""
    outcome = fly_plan(flight.plan(), namespace, log, mode)
    if outcome.node_failure:
        raise RuntimeError(outcome.node_failure)
    return outcome.trace


def fly_plan(plan: NodeSetPlan, namespace: str, log, mode: str = "lockstep",
             recorder: Callable[[], subprocess.Popen] | None = None,
             progress: Callable[[float], None] | None = None) -> FlightOutcome:
    """Fly ``plan`` under ``namespace``; node output to ``log``.

    ``recorder``: starts a recorder process (subscribed before the simulator starts; stopped with
    SIGTERM after the last sample and after the chain, so it finishes its bag). ``progress(sim_time)`` is called as the
    odometry arrives. The trace: one sample per stamp (a republished lockstep sample is one sample) —
    time, position, velocity, attitude, angular velocity — and the first and last rotor states.
    """
    airframe = load_airframe(airframe_path(plan.airframe))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("flight", namespace=namespace, context=context)
    executor = make_executor(context)
    executor.add_node(node)
    samples: dict[int, VehicleState] = {}  # by stamp, the first copy kept
    newest = {"odom": -1, "rotor_state": -1}  # the latest stamp of each stream (ns)

    def on_odom(raw: bytes) -> None:  # read from its bytes, as the chain does: this observer keeps up at 200 Hz
        stamp, state = odom_from_raw(raw)
        newest["odom"] = max(newest["odom"], stamp)
        if samples.setdefault(stamp, state) is state and progress is not None:
            progress(stamp * 1e-9)

    node.create_subscription(Odometry, "odom", on_odom, RECORDED_STREAM_QOS, raw=True)
    rotors: dict[int, bytes] = {}  # serialized rotor states by stamp: the first and the last are read

    def on_rotor_state(raw: bytes) -> None:
        stamp = read_header_stamp(raw, "rotor_state")
        stamp = stamp_ns(deserialize(raw, JointState).header.stamp) if stamp is None else stamp
        newest["rotor_state"] = max(newest["rotor_state"], stamp)
        rotors.setdefault(stamp, raw)

    node.create_subscription(JointState, "rotor_state", on_rotor_state, RECORDED_STREAM_QOS, raw=True)
    pose_pub = node.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
    trajectory_pub = node.create_publisher(MultiDOFJointTrajectory, "setpoint/trajectory", SETPOINT_QOS)
    odom_readers = CHAIN_ODOM_READERS + 1 + (1 if recorder else 0)  # + this observer (+ the recorder)
    params = [*plan.parameters, *(LOCKSTEP_WATCHDOGS if mode == "lockstep" else ()), f"simulator:mode:={mode}",
              f"simulator:start_subscribers:={odom_readers}"]
    outcome = FlightOutcome(trace={})
    started: list[tuple[str, subprocess.Popen]] = []
    record = None
    ended = False  # the last sample arrived: the simulator is finishing by itself
    try:
        if recorder is not None:
            record = recorder()
            started.append(("recorder", record))
        chain = _up(CHAIN, plan.airframe, params, namespace, log)
        started.append(("the controllers and allocator (hexrotor up)", chain))
        _deliver_setpoints(plan, executor, pose_pub, trajectory_pub, started, 2 + (1 if recorder else 0))
        simulator = _up(["simulator"], plan.airframe, params, namespace, log)
        started.append(("simulator", simulator))
        changes = sorted(plan.parameter_changes, key=lambda c: c.time)
        last = round(plan.duration * 1e9)  # the simulator's last stamp: the flight is over once it is here

        def reached_end() -> bool:
            return newest["odom"] >= last and newest["rotor_state"] >= last

        deadline = time.monotonic() + 120.0 + 20.0 * plan.duration
        while not reached_end() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            now = max(newest["odom"], 0) * 1e-9
            while changes and changes[0].time <= now:
                outcome.parameter_results.append(_set_parameter(node, executor, namespace, changes.pop(0)))
            if _died(started):
                break
            if simulator.poll() is not None:  # it exits once every reader acknowledged the last stamp
                deadline = min(deadline, time.monotonic() + 30.0)
        ended = reached_end()
        outcome.node_failure = _died(started) or (None if ended else (
            "the last odometry sample did not arrive" if simulator.poll() is not None
            else "the simulator did not finish in time"))
    finally:
        # The chain first, as soon as the last sample is here: with odometry ended it would enter its
        # failsafe (and the bag would record it). Then the simulator, which exits by itself once every
        # reader (the recorder too) acknowledged its last samples. Then the recorder: it finishes the bag.
        stop_process_groups([p for name, p in started if p is not record and name != "simulator"], grace=STOP_GRACE)
        for name, proc in started:
            if name == "simulator":
                try:
                    proc.wait(timeout=35.0 if ended else 0.1)
                except subprocess.TimeoutExpired:
                    stop_process_groups([proc], grace=STOP_GRACE)
        if record is not None:
            stop_process_groups([record], grace=STOP_GRACE)
            outcome.recorder_status = record.returncode
        node.destroy_node()
        context.try_shutdown()
    stamps = sorted(samples)
    states = [samples[s] for s in stamps]
    outcome.trace = {
        "rotor_start": _rotor_state(rotors[min(rotors)], airframe) if rotors else None,
        "rotor_end": _rotor_state(rotors[max(rotors)], airframe) if rotors else None,
        "rotor_unit": "rad" if airframe.rotor_kind == "variable_pitch" else "rad/s",
        "time": np.array(stamps) * 1e-9, "position": np.array([s.position for s in states]),
        "velocity": np.array([s.velocity for s in states]), "attitude": np.array([s.attitude for s in states]),
        "angular_velocity": np.array([s.angular_velocity for s in states]), "target_attitude": plan.pose[1]}
    return outcome


def _rotor_state(raw: bytes, airframe) -> np.ndarray:
    """The actual rotor states (rad/s, or pitch rad) of a serialized rotor_state."""
    return rotor_state_from_msg(deserialize(raw, JointState), airframe)


def _deliver_setpoints(plan: NodeSetPlan, executor, pose_pub, trajectory_pub, started, readers: int) -> None:
    """The t = 0 pose, then the trajectory, each held (acknowledged) by every reader — both controllers
    and the recorder, ``readers`` in all — before the next. Every reader subscribed first: a late-joining
    transient-local reader gets both, in either order, and a recorder that logged the trajectory before
    the pose would replay the pose as the newer setpoint."""
    _spin_until(executor, lambda: pose_pub.get_subscription_count() >= readers and
                trajectory_pub.get_subscription_count() >= readers, 60.0,
                "the controllers (and the recorder) to subscribe to the setpoints", started)
    pose_pub.publish(pose_setpoint_to_msg(*plan.pose))
    if not pose_pub.wait_for_all_acked(Duration(seconds=60.0)):
        raise RuntimeError("the setpoint's readers did not acknowledge it")
    if plan.trajectory:
        trajectory_pub.publish(trajectory_to_msg(plan.trajectory_header_ns, list(plan.trajectory)))
        if not trajectory_pub.wait_for_all_acked(Duration(seconds=60.0)):
            raise RuntimeError("the trajectory's readers did not acknowledge it")


def _set_parameter(node, executor, namespace: str, change: ParameterChange) -> str:
    """Set one parameter of ``namespace/change.node`` (bounded wait); a line saying what happened."""
    what = f"t = {change.time:g} s: {change.node} {change.name} := {change.value!r}"
    client = node.create_client(SetParameters, f"{namespace}/{change.node}/set_parameters")
    try:
        if not client.wait_for_service(timeout_sec=5.0):
            return f"{what}: no parameter service"
        request = SetParameters.Request(parameters=[_parameter_msg(change.name, change.value)])
        future = client.call_async(request)
        deadline = time.monotonic() + 5.0
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        if not future.done():
            return f"{what}: no answer"
        result = future.result().results[0]
        return f"{what}: {'set' if result.successful else 'refused: ' + result.reason}"
    finally:
        node.destroy_client(client)


def _parameter_msg(name: str, value: Any) -> ParameterMsg:
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (int, float)) for v in value):
        value = [float(v) for v in value]  # a double array, as in the parameter files
    return Parameter(name, value=value).to_parameter_msg()


def _died(started: Sequence[tuple[str, subprocess.Popen]]) -> str | None:
    for name, proc in started:
        code = proc.poll()
        if code is not None and (name != "simulator" or code != 0):
            return f"{name} exited with status {code}"
    return None


def _spin_until(executor, predicate, timeout: float, what: str, started=()) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        failure = _died(started)
        if failure:
            raise RuntimeError(f"{failure} while waiting for {what}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        executor.spin_once(timeout_sec=0.02)


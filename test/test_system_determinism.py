"""System tests: lockstep is deterministic, equals the in-process chain, and real time agrees.

The paper's Sec. VIII.B step (shortened to 8 s of simulated time to keep CI short) is flown
twice in lockstep by the node set as separate processes over DDS: the odometry must be
identical sample for sample, and equal to the in-process chain (hexrotor_sim.closed_loop) to
1e-9 — so the figures `make demo` prints are the figures the in-process tests pin (VIII.C too).
Flown once more in real time, its step figures must match the lockstep ones within a band
(zeta +-0.02, omega_n +-6 %, overshoot +-1 point). That flight holds the start for REAL_TIME_HOLD
first and steps then, the response compared from that step: in real time the clock runs from the
first sample whether or not the chain answers yet, and its first answers are late (seen: 40 ms behind
lockstep 0.3 s into a step at t = 0, quiet; a fit then reads omega_n +5 %, +10 % on a loaded CI
machine) — a start-up effect, not the loop's. What remains is scheduling: a late command held one
more period.
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP, attitude_step_target, step_axis
from hexrotor_bringup.flight import Flight, NodeSetPlan, fly_node_set, fly_plan
from hexrotor_bringup.reporting.steps import uniform_window
from hexrotor_control.control.envelope import default_envelope
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_control.nodes.convert import TrajectoryPoint
from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process
from hexrotor_sim.sim_config import hover_state

from conftest import next_domain_id

pytestmark = pytest.mark.system

FLIGHT = Flight("VIII.B (8 s)", "paper_hexrotor", TRANSLATION_STEP, False,
                ("attitude_controller:reference.mode:=step",), 8.0)
REAL_TIME_HOLD = 1.0  # s at the start before the real-time flight's step (module text)


@pytest.fixture(scope="module")
def lockstep_runs(tmp_path_factory):
    # Module scope runs before the per-test domain fixture: take a domain of its own here.
    with pytest.MonkeyPatch.context() as env, open(tmp_path_factory.mktemp("flights") / "nodes.log", "wb") as log:
        env.setenv("ROS_DOMAIN_ID", str(next_domain_id()))
        env.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        return [fly_node_set(FLIGHT, f"/determinism{os.getpid()}_{i}", log, mode="lockstep") for i in range(2)]


def test_two_lockstep_runs_give_identical_odometry(ros_domain_id, lockstep_runs) -> None:
    first, second = lockstep_runs
    assert len(first["time"]) == len(second["time"]) == 8 * 200 + 1  # every sample, t = 0 .. 8 s
    np.testing.assert_array_equal(first["time"], second["time"])
    np.testing.assert_array_equal(first["position"], second["position"])
    np.testing.assert_array_equal(first["attitude"], second["attitude"])


def held_then_stepped(flight: Flight, hold: float) -> NodeSetPlan:
    """``flight`` with the start held for ``hold`` s and the step then: the step one trajectory point."""
    plan = flight.plan()
    position, attitude = plan.pose
    stepped = TrajectoryPoint(0, position, np.zeros(3), np.zeros(3), attitude, np.zeros(3), np.zeros(3))
    return NodeSetPlan(plan.label, plan.airframe, flight.duration + hold, (START.copy(), attitude),
                       round(hold * 1e9), (stepped,),
                       tuple(p.replace(f"simulator:duration:={flight.duration}",
                                       f"simulator:duration:={flight.duration + hold}") for p in plan.parameters))


def test_real_time_metrics_match_lockstep(ros_domain_id, lockstep_runs, tmp_path) -> None:
    plan = held_then_stepped(FLIGHT, REAL_TIME_HOLD)
    assert any(p == f"simulator:duration:={FLIGHT.duration + REAL_TIME_HOLD}" for p in plan.parameters)
    with open(tmp_path / "nodes.log", "wb") as log:
        outcome = fly_plan(plan, f"/determinism{os.getpid()}_rt", log, mode="realtime")
    assert outcome.node_failure is None, outcome.node_failure
    realtime = outcome.trace
    after = realtime["time"] >= REAL_TIME_HOLD - 1e-9
    t_real = realtime["time"][after] - REAL_TIME_HOLD
    for axis in (0, 1):
        target = START[axis] + TRANSLATION_STEP[axis]
        held = realtime["position"][~after, axis]
        assert np.abs(held - START[axis]).max() <= 1e-3  # the start was held until the step
        t_lock, x_lock = lockstep_runs[0]["time"], lockstep_runs[0]["position"][:, axis]
        lock = step_axis(t_lock, x_lock, START[axis], target)
        # a loaded machine can drop real-time samples; the fit needs equal steps (as the report's)
        t_uniform, x_uniform, _ = uniform_window(t_real, realtime["position"][after, axis])
        real = step_axis(t_uniform, x_uniform, START[axis], target)
        print(f"axis {axis}: real time zeta {real.damping_ratio:.4f} omega_n {real.natural_frequency:.4f} overshoot "
              f"{real.overshoot:.4f}; lockstep {lock.damping_ratio:.4f} {lock.natural_frequency:.4f} "
              f"{lock.overshoot:.4f}")
        assert abs(real.damping_ratio - lock.damping_ratio) <= 0.02
        assert abs(real.natural_frequency - lock.natural_frequency) <= 0.06 * lock.natural_frequency
        assert abs(real.overshoot - lock.overshoot) <= 0.01


def _in_process(flight: Flight) -> dict[str, np.ndarray]:
    """The same maneuver flown by the in-process chain (hexrotor_sim.closed_loop): the demo's numbers
    and the in-process tests' numbers are one set only if the two traces agree."""
    airframe = load_airframe(airframe_path(flight.airframe))
    level = level_attitude(0.0, airframe)
    target = attitude_step_target(airframe) if flight.attitude_step else level
    reference = "slew" if "attitude_controller:reference.mode:=slew" in flight.params else "step"
    return fly_in_process(airframe, [Setpoint(0.0, START + flight.step, target)], flight.duration,
                          LoopSettings(attitude_reference=reference, envelope=default_envelope(airframe)),
                          initial=hover_state(airframe, START, level)).arrays()


def _assert_same_trace(node: dict[str, np.ndarray], core: dict[str, np.ndarray]) -> None:
    assert node["time"].shape == core["time"].shape  # every sample, once
    np.testing.assert_allclose(node["time"], core["time"], rtol=0, atol=1e-12)
    for key in ("position", "velocity", "attitude"):
        np.testing.assert_allclose(node[key], core[key], rtol=0, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(node["angular_velocity"], core["body_rate"], rtol=0, atol=1e-9)


def test_node_chain_equals_the_in_process_chain_viii_b(ros_domain_id, lockstep_runs) -> None:
    _assert_same_trace(lockstep_runs[0], _in_process(FLIGHT))


@pytest.mark.parametrize("flight", [
    Flight("VIII.C bidirectional (5 s)", "paper_hexrotor_variable_pitch", np.zeros(3), True,
           ("attitude_controller:reference.mode:=step",), 5.0),
    Flight("VIII.C one-directional, slew (5 s)", "paper_hexrotor", np.zeros(3), True,
           ("attitude_controller:reference.mode:=slew",), 5.0),
], ids=["viii_c_bidirectional", "viii_c_slew"])
def test_node_chain_equals_the_in_process_chain_viii_c(ros_domain_id, flight: Flight, tmp_path) -> None:
    with open(tmp_path / "nodes.log", "wb") as log:
        node = fly_node_set(flight, f"/chain{os.getpid()}_{flight.airframe}", log, mode="lockstep")
    _assert_same_trace(node, _in_process(flight))

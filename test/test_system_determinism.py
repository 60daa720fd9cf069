"""System tests: lockstep is deterministic, equals the in-process chain, and real time agrees.

The paper's Sec. VIII.B step (shortened to 8 s of simulated time to keep CI short) is flown
twice in lockstep by the node set as separate processes over DDS: the odometry must be
identical sample for sample, and equal to the in-process chain (hexrotor_sim.closed_loop) to
1e-9 — so the figures `make demo` prints are the figures the in-process tests pin (VIII.C too).
Flown once more in real time, its step figures must match the lockstep ones within a band
(zeta +-0.02, omega_n +-6 %, overshoot +-1 point), the responses compared from their onsets: real
time differs by scheduling — the clock runs before the chain's first answers (seen: the response
0.35 s late on a busy machine, which a fit from t = 0 reads as zeta 0.52), and on a loaded 2-core
machine a late command is held one more period (seen: omega_n +1.3 % quiet, +3.4 % under load).
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP, attitude_step_target, step_axis
from hexrotor_bringup.flight import Flight, fly_node_set
from hexrotor_control.control.envelope import default_envelope
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process
from hexrotor_sim.sim_config import hover_state

from conftest import next_domain_id

pytestmark = pytest.mark.system

FLIGHT = Flight("VIII.B (8 s)", "paper_hexrotor", TRANSLATION_STEP, False,
                ("attitude_controller:reference.mode:=step",), 8.0)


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


def onset(t: np.ndarray, y: np.ndarray, initial: float, target: float, share: float = 0.01) -> float:
    """When the response has first covered ``share`` of the step (s)."""
    return float(t[np.argmax(np.abs(y - initial) > share * abs(target - initial))])


def test_real_time_metrics_match_lockstep(ros_domain_id, lockstep_runs, tmp_path) -> None:
    with open(tmp_path / "nodes.log", "wb") as log:
        realtime = fly_node_set(FLIGHT, f"/determinism{os.getpid()}_rt", log, mode="realtime")
    for axis in (0, 1):
        target = START[axis] + TRANSLATION_STEP[axis]
        t_lock, x_lock = lockstep_runs[0]["time"], lockstep_runs[0]["position"][:, axis]
        t_real, x_real = realtime["time"], realtime["position"][:, axis]
        # In real time the clock runs from the first sample, whether or not the chain answers yet: its
        # start-up (slower on a loaded machine) delays the whole response. Compare the responses from
        # their onsets; the delay itself is bounded.
        delay = onset(t_real, x_real, START[axis], target) - onset(t_lock, x_lock, START[axis], target)
        shift = max(0, int(np.searchsorted(t_real, delay - 1e-9)))  # whole samples, the time grid kept
        lock = step_axis(t_lock, x_lock, START[axis], target)
        real = step_axis(t_real[:t_real.size - shift], x_real[shift:], START[axis], target)
        print(f"axis {axis}: real time (onset {delay * 1e3:+.0f} ms) zeta {real.damping_ratio:.4f} omega_n "
              f"{real.natural_frequency:.4f} overshoot {real.overshoot:.4f}; lockstep {lock.damping_ratio:.4f} "
              f"{lock.natural_frequency:.4f} {lock.overshoot:.4f}")
        assert -0.05 <= delay <= 2.0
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

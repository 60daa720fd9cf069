"""The paper's Sec. VIII maneuvers flown by the in-process control chain (no ROS).

Pins the acceptance figures of the closed loop (the node chain computes the same; the system
tests and `make demo` fly it through DDS).
"""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_bringup.analysis.linear_theory import attitude_loop, translational_loop
from hexrotor_bringup.analysis.scenarios import (
    START,
    TRANSLATION_STEP,
    attitude_error_angle,
    attitude_progress,
    attitude_step_target,
    step_axis,
)
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process
from hexrotor_sim.sim_config import hover_state


def _fly(name: str, target_attitude=None, step=np.zeros(3), duration=20.0, **settings):
    airframe = load_airframe(airframe_path(name))
    start_attitude = level_attitude(0.0, airframe)
    target = start_attitude if target_attitude is None else target_attitude(airframe)
    trace = fly_in_process(airframe, [Setpoint(0.0, START + step, target)], duration, LoopSettings(**settings),
                initial=hover_state(airframe, START, start_attitude)).arrays()
    return airframe, trace, target


@pytest.fixture(scope="module")
def translation():
    return _fly("paper_hexrotor", step=TRANSLATION_STEP, duration=15.0)


# The figures README.md prints (make demo flies the node chain, which equals this in-process chain:
# test/test_system_determinism.py). The tolerances are tight on purpose: every figure fails for a
# motor lag of 0.08 s or 0.12 s instead of 0.1 s, and a 5 % change of any Table 3 gain fails at least
# one figure of its loop (docs/paper-notes.md, "What the maneuver tests catch").
@pytest.mark.parametrize("axis", [0, 1])
def test_translation_step_matches_lagged_loop_theory(translation, axis: int) -> None:
    airframe, trace, _ = translation
    theory = translational_loop(0.7, 2 * np.pi * 0.2, airframe.motor_time_constant)
    result = step_axis(trace["time"], trace["position"][:, axis], START[axis], START[axis] + TRANSLATION_STEP[axis])
    assert abs(theory.damping_ratio - 0.693) < 0.001 and abs(theory.natural_frequency - 1.400) < 0.002
    assert abs(result.damping_ratio - 0.693) <= 0.0015  # README 0.693 (paper 0.69)
    assert abs(result.natural_frequency - 1.404) <= 0.004  # README 1.404 (paper 1.4, lagged theory 1.400)
    assert abs(100 * result.overshoot - 4.8) <= 0.05  # README 4.8 %
    assert abs(result.steady_state_error) < 1e-4


def test_translation_holds_altitude_and_attitude(translation) -> None:
    airframe, trace, target = translation
    assert abs(1000 * np.max(np.abs(trace["position"][:, 2] - START[2])) - 5.70) <= 0.1  # README: Z within 5.7 mm
    assert np.degrees(attitude_error_angle(trace["attitude"], target).max()) < 0.5
    assert all(trace["feasible"])


def test_attitude_step_bidirectional_airframe_converges_without_infeasibility() -> None:
    airframe, trace, target = _fly("paper_hexrotor_variable_pitch", attitude_step_target)
    # the attitude step as a scalar (rotation along the step axis) vs the lagged linear theory
    progress, angle = attitude_progress(trace["attitude"], level_attitude(0.0, airframe), target)
    result = step_axis(trace["time"], progress, 0.0, angle)
    theory = attitude_loop(2 * np.pi * 0.2, 2 * np.pi, airframe.motor_time_constant)
    assert abs(theory.damping_ratio - 0.217) < 0.001 and abs(theory.natural_frequency - 2.083) < 0.001
    assert abs(result.damping_ratio - 0.216) <= 0.002  # README 0.216
    assert abs(result.natural_frequency - 2.082) <= 0.004  # README 2.082
    assert abs(100 * result.overshoot - 48.1) <= 0.2  # README 48 %
    error = np.degrees(attitude_error_angle(trace["attitude"], target))
    assert error[-1] < 0.01  # README 0.006 deg
    assert all(trace["feasible"])
    deviation = np.linalg.norm(trace["position"] - START, axis=1)
    assert deviation[-1] < 0.01 < deviation.max()  # the weak coupling the paper reports, then return


def test_attitude_step_plain_clipped_inverse_loses_the_vehicle() -> None:
    # Sec. VIII.C on one-directional rotors with eq. 43 and thrust clipped at zero (docs/paper-notes.md)
    _, trace, target = _fly("paper_hexrotor", attitude_step_target, allocation_method="exact")
    assert np.degrees(attitude_error_angle(trace["attitude"], target)[-1]) > 10.0
    assert np.max(np.linalg.norm(trace["position"] - START, axis=1)) > 2.0


# reference, README figures: excursion m (tolerance), altitude deviation m (tolerance), error after 10 s deg (tol.)
@pytest.mark.parametrize("reference, excursion, altitude, after10", [
    ("step", (2.12, 0.02), (0.021, 0.001), (0.39, 0.02)),  # (a) prioritized allocator
    ("slew", (0.209, 0.005), (0.0034, 0.0003), (0.127, 0.005)),  # (b) the slew, the default
])
def test_attitude_step_one_directional_is_kept(reference: str, excursion, altitude, after10) -> None:
    _, trace, target = _fly("paper_hexrotor", attitude_step_target, allocation_method="auto",
                            attitude_reference=reference)
    t = trace["time"]
    error = np.degrees(attitude_error_angle(trace["attitude"], target))
    assert abs(error[t >= 10.0].max() - after10[0]) <= after10[1]
    assert abs(np.max(np.abs(trace["position"][:, 2] - START[2])) - altitude[0]) <= altitude[1]
    assert abs(np.max(np.linalg.norm(trace["position"] - START, axis=1)) - excursion[0]) <= excursion[1]
    if reference == "slew":
        assert all(trace["feasible"])  # (b): no infeasible command at all
    else:
        assert not all(trace["feasible"])  # (a): the prioritized allocator did trade force

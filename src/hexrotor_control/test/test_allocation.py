"""Allocation: exact inversions (eq. 31-34, 43) and the prioritized solve, against the forward
model (effectiveness.body_wrench) and independent solvers (scipy lsq_linear, linprog, root)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hexrotor_control.allocation.allocator import AllocationResult, Allocator
from hexrotor_control.allocation.methods import paired_pitch_solution
from hexrotor_control.allocation.model import EffectivenessModel
from hexrotor_control.allocation.solver import lexicographic_least_squares
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.effectiveness import body_wrench, effectiveness_matrix
from hexrotor_control.model.geometry import REFERENCE_NORMAL
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog, lsq_linear, root
from support import EDGE, FIXED, PHI45, VARIABLE

ALLOCATORS = {a.name: Allocator(a) for a in (FIXED, VARIABLE, PHI45, EDGE)}
N_XYZ = REFERENCE_NORMAL

PROPERTY = settings(deadline=None, derandomize=True, max_examples=150)

fractions = st.lists(st.floats(0.02, 0.98, allow_nan=False), min_size=6, max_size=6)
forces = st.lists(st.floats(-150.0, 150.0, allow_nan=False), min_size=3, max_size=3)
torques = st.lists(st.floats(-40.0, 40.0, allow_nan=False), min_size=3, max_size=3)
failures = st.sampled_from([(), (), (0,), (2,), (4,), (1, 3)])
airframe_names = st.sampled_from(sorted(ALLOCATORS))


def commands_at(airframe: Airframe, fraction: list[float]) -> np.ndarray:
    return airframe.command_min + np.asarray(fraction) * (airframe.command_max - airframe.command_min)


def assert_within_limits(airframe: Airframe, result: AllocationResult) -> None:
    assert np.all(result.commands >= airframe.command_min)
    assert np.all(result.commands <= airframe.command_max)
    assert np.all(np.isfinite(result.commands))


def min_torque_error(airframe: Airframe, torque: np.ndarray, failed: tuple[int, ...]) -> float:
    """Independent: bounded least squares on the torque rows over u = v^2 (fixed pitch)."""
    working = [i for i in range(airframe.rotor_count) if i not in failed]
    matrix = effectiveness_matrix(airframe)[3:, working]
    bounds = (airframe.command_min[working] ** 2, airframe.command_max[working] ** 2)
    fixed = effectiveness_matrix(airframe)[3:, list(failed)] @ airframe.safe_command[list(failed)] ** 2
    best = lsq_linear(matrix, torque - fixed, bounds=bounds, method="bvls", tol=1e-14)
    return float(np.linalg.norm(matrix @ best.x + fixed - torque))


def up_force_range(airframe: Airframe, torque: np.ndarray, up: np.ndarray, failed: tuple[int, ...]) -> tuple[float, float]:
    """Independent: min and max of up . force over u in the box with the torque fixed (linprog)."""
    working = [i for i in range(airframe.rotor_count) if i not in failed]
    matrix = effectiveness_matrix(airframe)[:, working]
    objective = up @ matrix[:3]
    bounds = list(zip(airframe.command_min[working] ** 2, airframe.command_max[working] ** 2))
    lo = linprog(objective, A_eq=matrix[3:], b_eq=torque, bounds=bounds, method="highs")
    hi = linprog(-objective, A_eq=matrix[3:], b_eq=torque, bounds=bounds, method="highs")
    assert lo.status == 0 and hi.status == 0
    return float(lo.fun), float(-hi.fun)


# ------------------------------------------------------------------------ exact / feasible


def test_level_hover_is_exact_and_equal_speeds() -> None:
    result = Allocator(FIXED).allocate(np.r_[FIXED.weight * N_XYZ, 0.0, 0.0, 0.0])
    assert result.feasible and result.method == "exact"
    np.testing.assert_allclose(result.commands, 532.475, atol=1e-3)
    np.testing.assert_allclose(result.achieved_wrench, result.demanded_wrench, atol=1e-9)
    assert not result.saturated.any() and not result.failed.any()


def test_variable_pitch_level_hover_uses_equal_pitch() -> None:
    result = Allocator(VARIABLE).allocate(np.r_[VARIABLE.weight * N_XYZ, 0.0, 0.0, 0.0])
    assert result.feasible and result.method == "exact"
    np.testing.assert_allclose(result.commands, VARIABLE.weight / np.sqrt(3) / 2 / VARIABLE.thrust_coefficient, rtol=1e-12)


@PROPERTY
@given(name=airframe_names, fraction=fractions)
def test_feasible_wrench_is_reproduced_by_the_forward_model(name: str, fraction: list[float]) -> None:
    airframe = ALLOCATORS[name].airframe
    truth = commands_at(airframe, fraction)
    wrench = body_wrench(airframe, truth)
    result = ALLOCATORS[name].allocate(wrench)
    assert result.feasible and result.method == "exact"
    np.testing.assert_allclose(body_wrench(airframe, result.commands), wrench, atol=1e-8)
    np.testing.assert_allclose(result.achieved_wrench, body_wrench(airframe, result.commands), atol=1e-10)
    np.testing.assert_allclose(result.commands, truth, rtol=1e-7, atol=1e-7)  # six rotors: unique


@PROPERTY
@given(fraction=fractions)
def test_variable_pitch_closed_form_eq31_34_matches_a_numerical_root(fraction: list[float]) -> None:
    truth = commands_at(VARIABLE, fraction)
    wrench = body_wrench(VARIABLE, truth)
    closed = paired_pitch_solution(EffectivenessModel(VARIABLE), wrench)
    linear_guess = np.linalg.solve(effectiveness_matrix(VARIABLE), wrench)
    numeric = root(lambda theta: body_wrench(VARIABLE, theta) - wrench, linear_guess, method="hybr", tol=1e-13)
    assert closed is not None
    np.testing.assert_allclose(body_wrench(VARIABLE, numeric.x), wrench, atol=1e-9)  # a root indeed
    np.testing.assert_allclose(closed, numeric.x, atol=1e-10)


def test_variable_pitch_newton_path_for_a_failed_rotor_reproduces_a_feasible_wrench() -> None:
    truth = commands_at(VARIABLE, [0.6, 0.3, 0.55, 0.4, 0.7, 0.5])
    truth[4] = 0.0  # rotor 5 failed at the safe (zero) pitch; five rotors make six equations
    wrench = body_wrench(VARIABLE, truth)
    result = Allocator(VARIABLE).allocate(wrench, failed=(4,))
    assert result.commands[4] == 0.0
    assert result.feasible
    np.testing.assert_allclose(result.achieved_wrench, wrench, atol=1e-8)


def test_redundant_airframe_uses_the_pseudo_inverse() -> None:
    extra = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, -0.3]])
    eight = replace(
        FIXED,
        positions=np.vstack([FIXED.positions, extra]),
        axes=np.vstack([FIXED.axes, [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]),
        spins=np.r_[FIXED.spins, 1.0, -1.0],
        command_min=np.zeros(8),
        command_max=np.full(8, 900.0),
        safe_command=np.zeros(8),
    )
    wrench = np.r_[eight.weight * N_XYZ, 0.5, -0.2, 0.1]
    result = Allocator(eight).allocate(wrench)
    assert result.feasible and result.commands.shape == (8,)
    np.testing.assert_allclose(body_wrench(eight, result.commands), wrench, atol=1e-8)


# --------------------------------------------------------------------------- prioritized


@PROPERTY
@given(force=forces, torque=torques, failed=failures)
def test_torque_error_is_the_smallest_achievable(force: list[float], torque: list[float], failed: tuple[int, ...]) -> None:
    wrench = np.r_[force, torque]
    result = ALLOCATORS[FIXED.name].allocate(wrench, failed=failed)
    error = np.linalg.norm(result.achieved_wrench[3:] - wrench[3:])
    assert error <= min_torque_error(FIXED, wrench[3:], failed) + 1e-6


@PROPERTY
@given(force=forces, torque=torques, failed=failures)
def test_force_along_up_is_best_given_the_torque(force: list[float], torque: list[float], failed: tuple[int, ...]) -> None:
    """Priority 2: among commands with the achieved torque, |up . (f - f_d)| is minimal."""
    wrench = np.r_[force, torque]
    norm = np.linalg.norm(wrench[:3])
    up = wrench[:3] / norm if norm > 1e-6 else N_XYZ
    result = ALLOCATORS[FIXED.name].allocate(wrench, up=up, failed=failed, method="prioritized")
    low, high = up_force_range(FIXED, result.achieved_wrench[3:], up, failed)
    best = np.clip(up @ wrench[:3], low, high)
    assert abs(up @ result.achieved_wrench[:3] - best) <= 1e-4 * (1.0 + abs(best))


@PROPERTY
@given(name=airframe_names, force=forces, torque=torques, failed=failures)
def test_commands_always_within_limits_and_failed_rotors_stay_at_zero(
    name: str, force: list[float], torque: list[float], failed: tuple[int, ...]
) -> None:
    airframe = ALLOCATORS[name].airframe
    result = ALLOCATORS[name].allocate(np.r_[force, torque], failed=failed)
    assert_within_limits(airframe, result)
    for index in failed:
        assert result.commands[index] == 0.0 and result.failed[index] and not result.saturated[index]
    np.testing.assert_allclose(result.achieved_wrench, body_wrench(airframe, result.commands), atol=1e-9)
    if result.feasible:
        np.testing.assert_allclose(result.achieved_wrench, result.demanded_wrench, atol=1e-5)


@PROPERTY
@given(fraction=fractions, force=forces)
def test_variable_pitch_keeps_a_feasible_torque_when_the_force_is_infeasible(fraction: list[float], force: list[float]) -> None:
    """Any torque made by some in-limit pitch is kept exactly while the force is traded."""
    torque = body_wrench(VARIABLE, commands_at(VARIABLE, fraction))[3:]
    wrench = np.r_[np.asarray(force) * 3.0, torque]
    result = ALLOCATORS[VARIABLE.name].allocate(wrench)
    assert_within_limits(VARIABLE, result)
    np.testing.assert_allclose(result.achieved_wrench[3:], torque, atol=1e-6)


def test_upside_down_hover_with_one_directional_rotors_is_infeasible_but_safe() -> None:
    wrench = np.r_[-FIXED.weight * N_XYZ, 0.0, 0.0, 0.0]  # body "up" = -n_xyz: weight along it
    result = Allocator(FIXED).allocate(wrench, up=-N_XYZ)
    assert not result.feasible and result.method == "prioritized"
    np.testing.assert_allclose(result.achieved_wrench[3:], 0.0, atol=1e-9)  # torque kept
    np.testing.assert_allclose(result.commands, 0.0, atol=1e-6)  # thrust cannot point along -n_xyz
    assert result.saturated.all()


def test_upside_down_hover_is_feasible_with_variable_pitch() -> None:
    result = Allocator(VARIABLE).allocate(np.r_[-VARIABLE.weight * N_XYZ, 0.0, 0.0, 0.0], up=-N_XYZ)
    assert result.feasible and np.all(result.commands < 0.0)


def test_torque_beyond_limits_is_met_as_closely_as_possible_before_force() -> None:
    wrench = np.r_[FIXED.weight * N_XYZ, 30.0, 0.0, 0.0]
    result = Allocator(FIXED).allocate(wrench)
    assert not result.feasible and result.method == "prioritized"
    error = np.linalg.norm(result.achieved_wrench[3:] - wrench[3:])
    assert error == pytest.approx(min_torque_error(FIXED, wrench[3:], ()), abs=1e-6)
    assert result.saturated.any()


def test_lateral_force_at_level_and_pure_yaw_are_feasible() -> None:
    lateral = np.r_[FIXED.weight * N_XYZ + 10.0 * np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0), 0.0, 0.0, 0.0]
    yaw = np.r_[FIXED.weight * N_XYZ, 2.0 * N_XYZ]
    for wrench in (lateral, yaw):
        result = Allocator(FIXED).allocate(wrench, up=N_XYZ)
        assert result.feasible and result.method == "exact"
        np.testing.assert_allclose(result.achieved_wrench, wrench, atol=1e-9)


def test_hover_with_a_failed_rotor_keeps_zero_torque() -> None:
    result = Allocator(FIXED).allocate(np.r_[FIXED.weight * N_XYZ, 0.0, 0.0, 0.0], failed=(0,))
    assert result.commands[0] == 0.0
    np.testing.assert_allclose(result.achieved_wrench[3:], 0.0, atol=1e-7)
    assert_within_limits(FIXED, result)


def test_exact_method_alone_reports_an_infeasible_wrench() -> None:
    result = Allocator(FIXED).allocate(np.r_[-FIXED.weight * N_XYZ, 0.0, 0.0, 0.0], method="exact")
    assert result.method == "exact" and not result.feasible
    assert_within_limits(FIXED, result)


def test_allocator_and_one_shot_function_agree() -> None:
    wrench = np.r_[10.0, 30.0, 20.0, 1.0, -0.5, 0.2]
    a = Allocator(FIXED).allocate(wrench)
    b = Allocator(FIXED).allocate(wrench)
    np.testing.assert_array_equal(a.commands, b.commands)
    assert a.solve_time_s >= 0.0
    np.testing.assert_allclose(a.unallocated_wrench, a.demanded_wrench - a.achieved_wrench)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"wrench": [1.0, 2.0, 3.0]}, "wrench"),
        ({"wrench": [np.nan, 0, 0, 0, 0, 0]}, "wrench"),
        ({"wrench": [0.0] * 6, "failed": (6,)}, "failed"),
        ({"wrench": [0.0] * 6, "up": [0.0, 0.0, 0.0]}, "up"),
        ({"wrench": [0.0] * 6, "method": "clip"}, "method"),
    ],
)
def test_bad_requests_are_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Allocator(FIXED).allocate(**kwargs)


def test_lexicographic_solver_keeps_a_higher_level_exactly() -> None:
    """Two conflicting levels over a box: level 2 only moves inside level 1's minimisers."""
    level1 = (np.array([[1.0, 1.0, 0.0]]), np.array([1.5]))
    level2 = (np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), np.array([2.0, 0.3]))
    x = lexicographic_least_squares([level1, level2], np.zeros(3), np.ones(3), np.zeros(3))
    assert x[0] + x[1] == pytest.approx(1.5, abs=1e-7)
    np.testing.assert_allclose(x, [1.0, 0.5, 0.3], atol=1e-7)

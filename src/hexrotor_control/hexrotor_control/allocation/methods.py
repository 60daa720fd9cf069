"""Allocation methods behind one protocol: the paper's exact inversion and the prioritized solve."""
from __future__ import annotations

from typing import Protocol

import numpy as np

from hexrotor_control.allocation.model import EffectivenessModel, RotorSet
from hexrotor_control.allocation.solver import lexicographic_least_squares

SQP_ITERATIONS = 8  # variable pitch: at most this many re-linearisations of the theta^2 term
SQP_STEP_TOL = 1e-5  # ... stopping after a step below this share of the pitch range
SQP_ERROR_TOL = 1e-5  # ... or when no priority error (N, N m) changed by more than this
NEWTON_ITERATIONS = 30


class AllocationMethod(Protocol):
    """One allocation method: commands for all rotors (within limits) for a demanded wrench."""

    name: str

    def solve(self, model: EffectivenessModel, wrench: np.ndarray, up: np.ndarray | None, rotors: RotorSet) -> np.ndarray:
        ...


class ExactAllocation:
    """The paper's inversion; returns the (clipped) exact solution - feasible iff unclipped."""

    name = "exact"

    def solve(self, model: EffectivenessModel, wrench: np.ndarray, up: np.ndarray | None, rotors: RotorSet) -> np.ndarray:
        variable = self.unconstrained(model, wrench, rotors)
        return model.full_commands(rotors, model.to_commands(variable, rotors.active))

    def unconstrained(self, model: EffectivenessModel, wrench: np.ndarray, rotors: RotorSet) -> np.ndarray:
        """Allocation variable of the working rotors, ignoring limits."""
        failed = rotors.failed
        if not model.variable_pitch:
            target = wrench - model.matrix[:, failed] @ rotors.safe_variable[failed]
            return rotors.pseudo_inverse @ target  # eq. 43: B^-1 (pseudo-inverse if m != 6)
        if not failed.any() and len(model.pairs) == 3 and model.rotor_count == 6:
            theta = paired_pitch_solution(model, wrench)
            if theta is not None:
                return theta
        return self._newton(model, wrench, rotors)

    @staticmethod
    def _newton(model: EffectivenessModel, wrench: np.ndarray, rotors: RotorSet) -> np.ndarray:
        """Gauss-Newton on eq. 26 over the working rotors (failed ones at the safe pitch)."""
        commands = model.full_commands(rotors, np.zeros(rotors.active.size))
        commands[rotors.active] = rotors.pseudo_inverse @ (wrench - model.offset)
        for _ in range(NEWTON_ITERATIONS):
            residual = wrench - model.wrench(commands)
            if np.max(np.abs(residual)) < 1e-12 * (1.0 + np.max(np.abs(wrench))):
                break
            jacobian = model.jacobian(commands)[:, rotors.active]
            commands[rotors.active] += np.linalg.lstsq(jacobian, residual, rcond=None)[0]
        return commands[rotors.active]


def paired_pitch_solution(model: EffectivenessModel, wrench: np.ndarray) -> np.ndarray | None:
    """eq. 31-34 for three opposite-spin pairs (a_j, b_j); None if a matrix is singular.

    Columns of a: force P, torque Q, theta^2 torque S; of b: P, -Q, -S (eq. 26-29).
    """
    a = [i for i, _ in model.pairs]
    b = [j for _, j in model.pairs]
    p = model.matrix[:3, a]  # eq. 27
    q = model.matrix[3:, a]  # eq. 28
    s = model.reaction[3:, a]  # eq. 29
    target = wrench - model.offset  # k0 terms (zero for opposite-spin pairs)
    try:
        sum_ab = np.linalg.solve(p, target[:3])  # P^-1 f_b = u_a + u_b (eq. 31, body-axes force)
        diff_ab = np.linalg.solve(q, target[3:])  # Q^-1 t_b = u_a - u_b (eq. 31)
        u_b = 0.5 * (sum_ab - diff_ab)
        q_inv_s = np.linalg.solve(q, s)
        # eq. 33: theta_b = [I + Q^-1 S diag(u_a+u_b)]^-1 [u_b + 1/2 Q^-1 S (u_a+u_b)^2]
        theta_b = np.linalg.solve(np.eye(3) + q_inv_s * sum_ab[None, :], u_b + 0.5 * q_inv_s @ sum_ab**2)
    except np.linalg.LinAlgError:
        return None
    theta_a = sum_ab - theta_b  # eq. 34
    theta = np.empty(6)
    theta[a], theta[b] = theta_a, theta_b
    return theta


def priority_levels(
    jacobian: np.ndarray, target: np.ndarray, up: np.ndarray | None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(1) torque rows, (2) force along ``up``, (3) force across ``up`` - for a linear model."""
    torque = (jacobian[3:], target[3:])
    if up is None:
        return [torque, (jacobian[:3], target[:3])]
    across = np.eye(3) - np.outer(up, up)
    return [torque, (up @ jacobian[:3], np.atleast_1d(up @ target[:3])), (across @ jacobian[:3], across @ target[:3])]


class PrioritizedAllocation:
    """Hard priorities torque > force along ``up`` > remaining force, within limits."""

    name = "prioritized"

    def __init__(self, start: ExactAllocation | None = None) -> None:
        self._start = start or ExactAllocation()

    def solve(self, model: EffectivenessModel, wrench: np.ndarray, up: np.ndarray | None, rotors: RotorSet) -> np.ndarray:
        return self.solve_from(model, wrench, up, rotors, self._start.unconstrained(model, wrench, rotors))

    def solve_from(
        self, model: EffectivenessModel, wrench: np.ndarray, up: np.ndarray | None, rotors: RotorSet, start: np.ndarray
    ) -> np.ndarray:
        """As :meth:`solve`, starting (and regularising) at the working rotors' variable ``start``."""
        start = np.clip(start, rotors.lower, rotors.upper)
        if not model.variable_pitch:  # eq. 39 is linear in v^2: one lexicographic solve is exact
            levels = priority_levels(model.matrix[:, rotors.active], wrench, up)
            best = lexicographic_least_squares(levels, rotors.lower, rotors.upper, start, rotors.scale)
            return model.full_commands(rotors, model.to_commands(best, rotors.active))
        return self._sequential(model, wrench, up, rotors, start)

    @staticmethod
    def _sequential(
        model: EffectivenessModel, wrench: np.ndarray, up: np.ndarray | None, rotors: RotorSet, start: np.ndarray
    ) -> np.ndarray:
        """Variable pitch: linearise the theta^2 torque of eq. 26 at the current pitch, solve the
        lexicographic problem, and step towards it as far as the true priority errors do not
        get worse (halving the step); the box is convex, so every iterate is within limits."""
        active = rotors.active
        current = start
        commands = model.full_commands(rotors, current)
        errors = priority_errors(model.wrench(commands), wrench, up)
        for _ in range(SQP_ITERATIONS):
            jacobian = model.jacobian(commands)[:, active]
            offset = model.wrench(commands) - jacobian @ current  # w(x) ~ w(x_k) + J (x - x_k)
            target = lexicographic_least_squares(
                priority_levels(jacobian, wrench - offset, up), rotors.lower, rotors.upper, start, rotors.scale
            )
            step = target - current
            small = np.max(np.abs(step) / rotors.scale) < SQP_STEP_TOL
            previous = errors
            for fraction in (1.0, 0.5, 0.25, 0.125):
                trial = np.clip(current + fraction * step, rotors.lower, rotors.upper)
                trial_commands = model.full_commands(rotors, trial)
                trial_errors = priority_errors(model.wrench(trial_commands), wrench, up)
                if not _lexicographically_worse(trial_errors, errors):
                    current, commands, errors = trial, trial_commands, trial_errors
                    break
            else:
                break
            if small:  # Newton-like: what is left after a small step is of its square
                break
            # an unattainable torque makes this a large-residual problem: Gauss-Newton converges
            # only linearly there; stop once no priority error moves by more than SQP_ERROR_TOL
            if max(abs(a - b) for a, b in zip(previous, errors)) < SQP_ERROR_TOL:
                break
        return commands


def priority_errors(achieved: np.ndarray, demanded: np.ndarray, up: np.ndarray | None) -> tuple[float, ...]:
    """(|torque error|, |force error along up|, |force error across up|) - the priority order."""
    error = achieved - demanded
    torque = float(np.linalg.norm(error[3:]))
    if up is None:
        return torque, float(np.linalg.norm(error[:3]))
    along = float(up @ error[:3])
    return torque, abs(along), float(np.linalg.norm(error[:3] - along * up))


def _lexicographically_worse(candidate: tuple[float, ...], reference: tuple[float, ...], tol: float = 1e-9) -> bool:
    for new, old in zip(candidate, reference):
        if new > old + tol * (1.0 + old):
            return True
        if new < old - tol * (1.0 + old):
            return False
    return False


EXACT = ExactAllocation()
PRIORITIZED = PrioritizedAllocation(EXACT)
SOLVERS: dict[str, AllocationMethod] = {EXACT.name: EXACT, PRIORITIZED.name: PRIORITIZED}

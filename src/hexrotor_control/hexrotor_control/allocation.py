"""Control allocation: demanded body wrench -> rotor commands within limits.

Structured like PX4 ``control_allocation``: an *effectiveness source*
(:class:`EffectivenessModel`, built once from an :class:`Airframe`) and interchangeable
*allocation methods* behind one small interface (:class:`AllocationMethod`):

- :class:`ExactAllocation` - the paper's inversions: fixed pitch eq. 43 (B^-1, or the
  pseudo-inverse with failed rotors removed / more than six rotors) then the square root;
  variable pitch eq. 31-34 (closed form for opposite-spin pairs) or Newton on eq. 26.
  Feasible iff the wrench is reproduced within the command limits.
- :class:`PrioritizedAllocation` - when the exact solution violates a limit: a lexicographic
  (hard-priority) bounded least-squares solve, (1) body torque, (2) the force component
  along ``up`` (the one holding the weight), (3) the rest of the force; sequential QPs
  (quadprog), never clipping. Variable pitch: the theta^2 reaction torque is linearised and
  the solve repeated (SQP-like), commands always inside the box.

Wrench ``[fx, fy, fz, tx, ty, tz]`` in body axes (N, N m). No rclpy here.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Iterable, Protocol, Sequence

import numpy as np
import quadprog

from hexrotor_control.airframe import Airframe
from hexrotor_control.effectiveness import (
    constant_wrench,
    effectiveness_matrix,
    reaction_matrix,
)
from hexrotor_control.geometry import rotor_pairs

COMMAND_TOL = 1e-9  # relative to the command range: "within limits"
SATURATION_TOL = 1e-6  # relative to the command range: "at a limit"
WRENCH_TOL = 1e-6  # N or N m (+1e-9 relative): "wrench reproduced"
REGULARIZATION = 1e-9  # relative weight of |x - x_ref|^2 that makes each QP strictly convex
MULTIPLIER_TOL = 1e-7  # a bound with a larger multiplier is active at every optimum
SQP_ITERATIONS = 8  # variable pitch: at most this many re-linearisations of the theta^2 term
SQP_STEP_TOL = 1e-5  # ... stopping after a step below this share of the pitch range
SQP_ERROR_TOL = 1e-5  # ... or when no priority error (N, N m) changed by more than this
NEWTON_ITERATIONS = 30


@dataclass(frozen=True)
class AllocationResult:
    """Outcome of one allocation; ``commands`` are always within the airframe limits."""

    commands: np.ndarray  # (m,) rad/s (fixed pitch) or rad (variable pitch)
    achieved_wrench: np.ndarray  # (6,) forward model (effectiveness.body_wrench) of commands
    demanded_wrench: np.ndarray  # (6,)
    saturated: np.ndarray  # (m,) bool: working rotor at a command limit
    feasible: bool  # demanded wrench reproduced within limits
    method: str  # "exact" or "prioritized"
    solve_time_s: float
    failed: np.ndarray  # (m,) bool: held at the safe command

    @property
    def unallocated_wrench(self) -> np.ndarray:
        return self.demanded_wrench - self.achieved_wrench


@dataclass(frozen=True)
class RotorSet:
    """The working rotors for one set of failures, with precomputed matrices."""

    failed: np.ndarray  # (m,) bool
    active: np.ndarray  # indices of working rotors
    lower: np.ndarray  # (n,) bounds of the allocation variable (v^2 or theta), working rotors
    upper: np.ndarray
    scale: np.ndarray  # (n,) variable scaling for the QPs
    pseudo_inverse: np.ndarray  # (n, 6) of B restricted to the working rotors
    safe_variable: np.ndarray  # (m,) allocation variable of the safe command (used for failed)


class EffectivenessModel:
    """Effectiveness source: B, B_r, w_0 and limits of an airframe (eq. 26 / 39), precomputed."""

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self.variable_pitch = airframe.rotor_kind == "variable_pitch"
        self.matrix = effectiveness_matrix(airframe)  # eq. 39 (or the linear part of eq. 26)
        self.reaction = reaction_matrix(airframe)  # theta^2 part of eq. 26
        self.offset = constant_wrench(airframe)  # k0 part of eq. 23
        if self.variable_pitch:
            self.lower, self.upper = airframe.command_min.copy(), airframe.command_max.copy()
        else:  # u = v^2 (eq. 35), v >= 0
            self.lower, self.upper = airframe.command_min**2, airframe.command_max**2
        self.pairs = rotor_pairs(airframe.positions, airframe.axes, airframe.spins)
        self._rotor_sets: dict[frozenset[int], RotorSet] = {}

    @property
    def rotor_count(self) -> int:
        return self.airframe.rotor_count

    def to_variable(self, commands: np.ndarray) -> np.ndarray:
        """Commands -> allocation variable (v^2, eq. 35, or theta)."""
        return commands if self.variable_pitch else commands**2

    def to_commands(self, variable: np.ndarray, rotors: np.ndarray | None = None) -> np.ndarray:
        """Allocation variable of ``rotors`` (default all) -> commands within limits (eq. 43: sqrt)."""
        index = slice(None) if rotors is None else rotors
        variable = np.clip(variable, self.lower[index], self.upper[index])
        commands = variable if self.variable_pitch else np.sqrt(variable)
        return np.clip(commands, self.airframe.command_min[index], self.airframe.command_max[index])

    def wrench(self, commands: np.ndarray) -> np.ndarray:
        """Forward model (eq. 26 / 39) with the precomputed matrices: equals ``body_wrench``."""
        if self.variable_pitch:
            return self.matrix @ commands + self.reaction @ commands**2 + self.offset  # eq. 26
        return self.matrix @ (commands * np.abs(commands))  # eq. 39

    def jacobian(self, commands: np.ndarray) -> np.ndarray:
        """d wrench / d variable at ``commands``: B (fixed pitch) or B + 2 B_r diag(theta)."""
        if not self.variable_pitch:
            return self.matrix
        return self.matrix + 2.0 * self.reaction * commands[None, :]

    def rotor_set(self, failed: Iterable[int] = ()) -> RotorSet:
        key = frozenset(int(i) for i in failed)
        cached = self._rotor_sets.get(key)
        if cached is not None:
            return cached
        m = self.rotor_count
        if any(i < 0 or i >= m for i in key):
            raise ValueError(f"failed rotor index out of range 0..{m - 1}: {sorted(key)}")
        mask = np.zeros(m, dtype=bool)
        mask[list(key)] = True
        active = np.flatnonzero(~mask)
        if active.size == 0:
            raise ValueError("every rotor has failed")
        lower, upper = self.lower[active], self.upper[active]
        rotor_set = RotorSet(
            failed=mask,
            active=active,
            lower=lower,
            upper=upper,
            scale=np.maximum(np.abs(lower), np.abs(upper)),
            pseudo_inverse=np.linalg.pinv(self.matrix[:, active]),
            safe_variable=self.to_variable(self.airframe.safe_command.astype(float)),
        )
        self._rotor_sets[key] = rotor_set
        return rotor_set

    def full_commands(self, rotors: RotorSet, active_commands: np.ndarray) -> np.ndarray:
        """Commands of all rotors: the working ones given, failed ones at the safe command."""
        commands = self.airframe.safe_command.astype(float).copy()
        commands[rotors.active] = active_commands
        return commands

    def within_limits(self, rotors: RotorSet, variable: np.ndarray) -> bool:
        tol = COMMAND_TOL * (rotors.upper - rotors.lower)
        return bool(np.all(variable >= rotors.lower - tol) and np.all(variable <= rotors.upper + tol))

    def reproduces(self, commands: np.ndarray, wrench: np.ndarray) -> bool:
        error = np.abs(self.wrench(commands) - wrench)
        return bool(np.all(error <= WRENCH_TOL + 1e-9 * np.abs(wrench)))


class AllocationMethod(Protocol):
    """One allocation method: commands for all rotors (within limits) for a demanded wrench."""

    name: str

    def solve(self, model: EffectivenessModel, wrench: np.ndarray, up: np.ndarray | None, rotors: RotorSet) -> np.ndarray:
        ...


# ----------------------------------------------------------------------------- exact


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


# ----------------------------------------------------------------------- prioritized


def lexicographic_least_squares(
    levels: Sequence[tuple[np.ndarray, np.ndarray]],
    lower: np.ndarray,
    upper: np.ndarray,
    reference: np.ndarray,
    scale: np.ndarray | None = None,
) -> np.ndarray:
    """Minimise |A_1 x - b_1|^2, then |A_2 x - b_2|^2 among its minimisers, ... within bounds.

    The minimisers of a level are {x in box : A_k x = A_k x_k} (the image A_k x_k is unique),
    and every bound with a positive multiplier is active at all of them (saddle-point
    property). So after each level the search continues on x = x_k + N z, N an orthonormal
    basis of the null space of the kept rows and those active bounds: each level is one
    strictly convex QP in z with only the box as (inequality) constraints, z = 0 feasible,
    and a tiny pull towards ``reference``. quadprog (Goldfarb-Idnani) solves it.
    """
    n = lower.size
    scale = np.ones(n) if scale is None else scale
    lo, hi = lower / scale, upper / scale
    x = _snap(np.minimum(np.maximum(reference / scale, lo), hi), lo, hi)
    ref = x.copy()
    basis = np.eye(n)  # x = x_k + basis @ z
    movable = np.arange(n)  # variables the basis can still move (the others are determined)
    for level, (matrix, target) in enumerate(levels):
        dim = basis.shape[1]
        if dim == 0:
            break
        a_scaled = np.atleast_2d(matrix) * scale
        a_z = a_scaled @ basis
        flat = a_z.ravel()
        norm = float(np.sqrt(flat @ flat))  # Frobenius: only a normalisation
        if norm <= 1e-12 * max(1.0, float(np.abs(a_scaled).max())):
            continue  # this level cannot change any more
        a_z = a_z / norm
        residual = (np.atleast_1d(target) - a_scaled @ x) / norm
        rows = basis[movable]
        hessian = a_z.T @ a_z + _eye(dim, REGULARIZATION)
        linear = a_z.T @ residual - REGULARIZATION * (rows.T @ (x[movable] - ref[movable]))
        constraints = np.hstack([rows.T, -rows.T])  # lo <= x + N z <= hi
        bounds = np.minimum(np.concatenate([lo[movable] - x[movable], x[movable] - hi[movable]]), 0.0)
        try:
            z, _, _, _, multipliers, _ = quadprog.solve_qp(hessian, linear, constraints, bounds, 0)
        except ValueError:
            break
        x = _snap(np.minimum(np.maximum(x + basis @ z, lo), hi), lo, hi)
        if level == len(levels) - 1:
            break  # no later level needs the remaining freedom
        k = movable.size
        active = movable[(multipliers[:k] > MULTIPLIER_TOL) | (multipliers[k:] > MULTIPLIER_TOL)]
        fixed = np.vstack([a_z, basis[active]])  # directions that may no longer change
        _, singular, vt = np.linalg.svd(fixed, full_matrices=True)
        rank = int(np.count_nonzero(singular > 1e-10 * max(1.0, float(singular[0]))))
        basis = basis @ vt[rank:].T
        movable = np.flatnonzero(np.einsum("ij,ij->i", basis, basis) > 1e-20)
    return x * scale


_EYES: dict[tuple[int, float], np.ndarray] = {}


def _eye(dim: int, value: float) -> np.ndarray:
    """value * I, cached (read-only use)."""
    key = (dim, value)
    if key not in _EYES:
        _EYES[key] = value * np.eye(dim)
    return _EYES[key]


def _snap(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Put regularisation-sized offsets (< 1e-8 of the range) exactly on the bounds: sqrt(v^2)
    would magnify them into visible rotor speeds."""
    snap = 1e-8 * (hi - lo)
    return np.where(x - lo < snap, lo, np.where(hi - x < snap, hi, x))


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
METHODS: dict[str, AllocationMethod] = {EXACT.name: EXACT, PRIORITIZED.name: PRIORITIZED}


# ---------------------------------------------------------------------------- facade


class Allocator:
    """Allocation for one airframe with matrices precomputed (call at the control rate)."""

    def __init__(self, airframe: Airframe) -> None:
        self.model = EffectivenessModel(airframe)

    @property
    def airframe(self) -> Airframe:
        return self.model.airframe

    def allocate(
        self,
        wrench: Sequence[float] | np.ndarray,
        *,
        up: Sequence[float] | np.ndarray | None = None,
        failed: Iterable[int] = (),
        method: str = "auto",
    ) -> AllocationResult:
        """Commands for body ``wrench`` [f; t]; ``up`` (body) is the force direction that holds
        the weight (default: the demanded force direction); ``failed`` rotors stay at the safe
        command. ``method``: "auto" (exact if feasible, else prioritized), "exact", "prioritized".
        """
        started = time.perf_counter()
        demanded = np.asarray(wrench, dtype=float).reshape(-1)
        if demanded.size != 6 or not np.all(np.isfinite(demanded)):
            raise ValueError("wrench: expected 6 finite numbers [fx fy fz tx ty tz]")
        if method not in ("auto", *METHODS):
            raise ValueError(f"method: expected one of auto, {', '.join(METHODS)}; got {method!r}")
        rotors = self.model.rotor_set(failed)
        up_vector = _up_direction(up, demanded[:3])
        if method in ("auto", "exact"):
            variable = EXACT.unconstrained(self.model, demanded, rotors)
            commands = self.model.full_commands(rotors, self.model.to_commands(variable, rotors.active))
            feasible = self.model.within_limits(rotors, variable) and self.model.reproduces(commands, demanded)
            used = EXACT.name
            if method == "auto" and not feasible:
                commands = PRIORITIZED.solve_from(self.model, demanded, up_vector, rotors, variable)
                used = PRIORITIZED.name
                feasible = self.model.reproduces(commands, demanded)
        else:
            commands, used = METHODS[method].solve(self.model, demanded, up_vector, rotors), method
            feasible = self.model.reproduces(commands, demanded)
        return AllocationResult(
            commands=commands,
            achieved_wrench=self.model.wrench(commands),
            demanded_wrench=demanded,
            saturated=self._saturated(commands, rotors),
            feasible=feasible,
            method=used,
            solve_time_s=time.perf_counter() - started,
            failed=rotors.failed.copy(),
        )

    def _saturated(self, commands: np.ndarray, rotors: RotorSet) -> np.ndarray:
        airframe = self.model.airframe
        tol = SATURATION_TOL * (airframe.command_max - airframe.command_min)
        at_limit = (commands <= airframe.command_min + tol) | (commands >= airframe.command_max - tol)
        return at_limit & ~rotors.failed


def _up_direction(up: Sequence[float] | np.ndarray | None, force: np.ndarray) -> np.ndarray | None:
    if up is None:
        norm = np.linalg.norm(force)
        return force / norm if norm > 1e-12 else None
    vector = np.asarray(up, dtype=float).reshape(-1)
    norm = np.linalg.norm(vector)
    if vector.size != 3 or not np.isfinite(norm) or norm < 1e-12:
        raise ValueError("up: expected a non-zero 3-vector (body axes)")
    return vector / norm


_ALLOCATORS: dict[int, tuple[Airframe, Allocator]] = {}


def allocate(
    airframe: Airframe,
    wrench: Sequence[float] | np.ndarray,
    *,
    up: Sequence[float] | np.ndarray | None = None,
    failed: Iterable[int] = (),
    method: str = "auto",
) -> AllocationResult:
    """One-shot :meth:`Allocator.allocate` (the allocator of ``airframe`` is cached)."""
    entry = _ALLOCATORS.get(id(airframe))
    if entry is None or entry[0] is not airframe:
        if len(_ALLOCATORS) > 32:
            _ALLOCATORS.clear()
        entry = (airframe, Allocator(airframe))
        _ALLOCATORS[id(airframe)] = entry
    return entry[1].allocate(wrench, up=up, failed=failed, method=method)

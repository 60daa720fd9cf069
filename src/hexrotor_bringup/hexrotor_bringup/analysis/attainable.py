"""Attainable set: how much force an airframe makes per direction, and at which attitudes it
can hover, within its command limits (effectiveness eq. 26 / 39).

- :func:`max_force` - the largest net rotor force along a body direction with a given body
  torque (zero by default): a linear program over u = v^2 for fixed pitch (scipy linprog),
  a bisection on the exact allocation for variable pitch (eq. 26 is not linear in theta).
- :func:`max_force_world` - the same for world (ENU) directions at the level attitude
  (reference-plane normal n_xyz up, ``geometry.level_attitude``), by default on top of the
  hover force (the manoeuvring margin while holding the weight).
- :func:`hover_feasible_fraction` - the share of attitudes, uniform over SO(3), at which
  hover (rotor force = weight along the body "up" R^T e_z, zero torque) is within limits.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np
from hexrotor_control.allocation.methods import EXACT
from hexrotor_control.allocation.model import COMMAND_TOL, EffectivenessModel, RotorSet
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.frames import UP_ENU
from hexrotor_control.model.geometry import level_attitude
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

HOVER_SAMPLES = 2000
HOVER_SEED = 0


def _unit(vector: np.ndarray) -> np.ndarray:
    vector = np.asarray(vector, dtype=float).reshape(3)
    norm = np.linalg.norm(vector)
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError("direction: expected a non-zero 3-vector")
    return vector / norm


def wrench_feasible(model: EffectivenessModel, wrench: np.ndarray, rotors: RotorSet) -> bool:
    """True if some commands within limits produce ``wrench`` exactly (failed rotors at safe)."""
    if model.variable_pitch or _six_working(model, rotors):
        variable = EXACT.unconstrained(model, wrench, rotors)  # unique for six working rotors
        commands = model.full_commands(rotors, model.to_commands(variable, rotors.active))
        return model.within_limits(rotors, variable) and model.reproduces(commands, wrench)
    matrix = model.matrix[:, rotors.active]
    target = wrench - model.matrix[:, rotors.failed] @ rotors.safe_variable[rotors.failed]
    result = linprog(
        np.zeros(rotors.active.size), A_eq=matrix, b_eq=target,
        bounds=list(zip(rotors.lower, rotors.upper)), method="highs",
    )
    return bool(result.status == 0)


def _six_working(model: EffectivenessModel, rotors: RotorSet) -> bool:
    return model.rotor_count == 6 and rotors.active.size == 6


def max_force(
    airframe: Airframe,
    direction: np.ndarray,
    *,
    base_force: np.ndarray | None = None,
    torque: np.ndarray | None = None,
    failed: Iterable[int] = (),
    model: EffectivenessModel | None = None,
) -> float:
    """Largest s >= 0 with rotor force ``base_force + s * direction`` (body axes, N) and the
    given torque (default zero) within limits; 0 if not even s = 0 is feasible."""
    model = model or EffectivenessModel(airframe)
    rotors = model.rotor_set(failed)
    d = _unit(direction)
    base = np.zeros(3) if base_force is None else np.asarray(base_force, dtype=float).reshape(3)
    torque = np.zeros(3) if torque is None else np.asarray(torque, dtype=float).reshape(3)
    if model.variable_pitch:
        return _max_force_bisection(model, rotors, base, d, torque)
    n = rotors.active.size
    matrix = model.matrix[:, rotors.active]
    fixed = model.matrix[:, rotors.failed] @ rotors.safe_variable[rotors.failed]
    # variables (u, s): maximise s subject to B_f u - s d = base - fixed_f, B_t u = torque - fixed_t (eq. 39)
    a_eq = np.vstack([np.hstack([matrix[:3], -d[:, None]]), np.hstack([matrix[3:], np.zeros((3, 1))])])
    b_eq = np.r_[base - fixed[:3], torque - fixed[3:]]
    bounds = [*zip(rotors.lower, rotors.upper), (0.0, None)]
    cost = np.r_[np.zeros(n), -1.0]
    result = linprog(cost, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return max(0.0, float(result.x[-1])) if result.status == 0 else 0.0


def _max_force_bisection(
    model: EffectivenessModel, rotors: RotorSet, base: np.ndarray, d: np.ndarray, torque: np.ndarray
) -> float:
    """Variable pitch: bisection on s along the ray from ``base`` (eq. 26 is not linear)."""
    if not wrench_feasible(model, np.r_[base, torque], rotors):
        return 0.0
    low, high = 0.0, float(np.sum(np.abs(model.matrix[:3, rotors.active]) @ rotors.scale)) + np.linalg.norm(base)
    for _ in range(60):
        mid = 0.5 * (low + high)
        if wrench_feasible(model, np.r_[base + mid * d, torque], rotors):
            low = mid
        else:
            high = mid
    return low


def max_force_world(
    airframe: Airframe,
    directions: np.ndarray,
    *,
    yaw: float = 0.0,
    hover: bool = True,
    failed: Iterable[int] = (),
) -> np.ndarray:
    """Per world direction d (rows, ENU) at the level attitude, zero torque: the largest s with
    rotor force ``W e_z + s d`` (``hover``: the margin on top of holding the weight) or ``s d``."""
    model = EffectivenessModel(airframe)
    to_body = Rotation.from_quat(level_attitude(yaw, airframe)).inv()
    body = to_body.apply(np.atleast_2d(np.asarray(directions, dtype=float)))
    base = airframe.weight * to_body.apply(UP_ENU) if hover else np.zeros(3)
    return np.array([max_force(airframe, d, base_force=base, failed=failed, model=model) for d in body])


def hover_feasible(airframe: Airframe, up_body: np.ndarray, *, failed: Iterable[int] = (),
                   model: EffectivenessModel | None = None) -> bool:
    """Can the rotors hold the weight along body ``up_body`` with zero torque, within limits?"""
    model = model or EffectivenessModel(airframe)
    wrench = np.r_[airframe.weight * _unit(up_body), np.zeros(3)]
    return wrench_feasible(model, wrench, model.rotor_set(failed))


def hover_feasible_fraction(
    airframe: Airframe,
    *,
    samples: int = HOVER_SAMPLES,
    seed: int = HOVER_SEED,
    failed: Iterable[int] = (),
) -> float:
    """Share of attitudes R ~ uniform on SO(3) (seeded) with hover feasible at up = R^T e_z."""
    model = EffectivenessModel(airframe)
    rotors = model.rotor_set(failed)
    ups = Rotation.random(samples, random_state=seed).inv().apply(UP_ENU)  # body "up" per attitude
    if not model.variable_pitch and _six_working(model, rotors):  # eq. 43 for every sample at once
        wrenches = np.hstack([airframe.weight * ups, np.zeros((samples, 3))])
        variables = wrenches @ rotors.pseudo_inverse.T
        tol = COMMAND_TOL * (rotors.upper - rotors.lower)
        ok = np.all((variables >= rotors.lower - tol) & (variables <= rotors.upper + tol), axis=1)
        return float(np.mean(ok))
    return float(np.mean([hover_feasible(airframe, up, failed=failed, model=model) for up in ups]))

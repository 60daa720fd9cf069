"""Allocation for a vehicle that lost a rotor: thrust along one body axis, torque where it can act.

With a rotor failed the remaining rotors no longer span the six wrench directions: the vehicle
carries its weight along a *thrust axis* (a body direction it can push along with zero torque)
and keeps the axis pointing where its controller wants it, like an under-actuated multirotor.
The torque about the thrust axis itself is left free (the vehicle may spin slowly about it;
docs/paper-notes.md, "Losing a rotor").

* :func:`thrust_axis` - the body direction of the zero-torque force of the working rotors
  closest to level hover: min |u - u_h|^2 s.t. B_t u = 0 within the limits, u_h the level-hover
  allocation of all rotors (a QP on the allocation variable u of eq. 43: v^2, or theta for
  variable pitch, linearised).
* :func:`allocate_along_axis` - commands for a thrust T along the axis and a torque t_d,
  min |P (B_t u - t_d)|^2 + w (a^T B_f u - T)^2 within limits, P = I - a a^T (torque about the
  axis is not demanded).

Wrench [fx fy fz tx ty tz] in body axes (N, N m). No rclpy here.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np
import quadprog

from hexrotor_control.allocation.demand import hover_allocation
from hexrotor_control.allocation.model import EffectivenessModel, RotorSet
from hexrotor_control.model.geometry import level_attitude

THRUST_WEIGHT = 1.0  # weight of the thrust error (N) against the torque error (N m) in the QP
REGULARISATION = 1e-9  # share of the QP's trace added to its diagonal (positive definite)
LINEARISATIONS = 4  # variable pitch: re-linearisations of the theta^2 reaction torque


def _qp(hessian: np.ndarray, linear: np.ndarray, lower: np.ndarray, upper: np.ndarray,
        equality: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """min 1/2 x^T H x - l^T x s.t. [E x = e], lower <= x <= upper (quadprog)."""
    n = lower.size
    hessian = hessian + REGULARISATION * max(np.trace(hessian), 1e-12) * np.eye(n)
    constraints = [np.eye(n), -np.eye(n)]
    bounds = [lower, -upper]
    meq = 0
    if equality is not None:
        constraints.insert(0, equality[0])
        bounds.insert(0, equality[1])
        meq = equality[1].size
    solution = quadprog.solve_qp(hessian, linear, np.vstack(constraints).T, np.concatenate(bounds), meq)[0]
    return np.clip(solution, lower, upper)


def _linear_map(model: EffectivenessModel, rotors: RotorSet, commands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrench ~= offset + A u over the working rotors' variable u, at ``commands`` (exact for fixed pitch)."""
    active = rotors.active
    if not model.variable_pitch:
        offset = model.matrix[:, rotors.failed] @ rotors.safe_variable[rotors.failed]
        return offset, model.matrix[:, active]
    jacobian = model.jacobian(commands)[:, active]
    return model.wrench(commands) - jacobian @ commands[active], jacobian


def thrust_axis(model: EffectivenessModel, failed: Iterable[int]) -> np.ndarray:
    """Unit body direction along which the working rotors push with zero torque (see module text)."""
    rotors = model.rotor_set(failed)
    airframe = model.airframe
    level = level_attitude(0.0, airframe)
    hover = model.variable(hover_allocation(airframe, level).commands)[rotors.active]
    commands = model.full_commands(rotors, model.to_commands(hover, rotors.active))
    for _ in range(1 if not model.variable_pitch else LINEARISATIONS):
        offset, matrix = _linear_map(model, rotors, commands)
        scale = rotors.scale
        equality = (matrix[3:] * scale, -offset[3:])  # B_t u + offset_t = 0, u = scale * x
        x = _qp(np.eye(rotors.active.size), hover / scale, rotors.lower / scale, rotors.upper / scale, equality)
        commands = model.full_commands(rotors, model.to_commands(x * scale, rotors.active))
    force = model.wrench(commands)[:3]
    norm = float(np.linalg.norm(force))
    if norm < 1e-9:
        raise ValueError(f"rotors {sorted(int(i) + 1 for i in failed)} failed: no zero-torque force is left")
    return force / norm


def allocate_along_axis(model: EffectivenessModel, failed: Iterable[int], axis: np.ndarray, thrust: float,
                        torque: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Commands (all rotors, failed ones at the safe command) for ``thrust`` N along the unit body
    ``axis`` and the body ``torque`` perpendicular to it, best effort within the limits."""
    rotors = model.rotor_set(failed)
    axis = np.asarray(axis, dtype=float)
    project = np.eye(3) - np.outer(axis, axis)
    commands = (np.asarray(previous, dtype=float).copy() if previous is not None
                else model.full_commands(rotors, model.to_commands(0.5 * (rotors.lower + rotors.upper), rotors.active)))
    for _ in range(1 if not model.variable_pitch else LINEARISATIONS):
        offset, matrix = _linear_map(model, rotors, commands)
        scale = rotors.scale
        torque_rows = project @ matrix[3:] * scale
        torque_target = project @ (np.asarray(torque, dtype=float) - offset[3:])
        thrust_row = (axis @ matrix[:3]) * scale
        thrust_target = float(thrust) - axis @ offset[:3]
        hessian = torque_rows.T @ torque_rows + THRUST_WEIGHT * np.outer(thrust_row, thrust_row)
        linear = torque_rows.T @ torque_target + THRUST_WEIGHT * thrust_row * thrust_target
        x = _qp(hessian, linear, rotors.lower / scale, rotors.upper / scale)
        commands = model.full_commands(rotors, model.to_commands(x * scale, rotors.active))
    return commands

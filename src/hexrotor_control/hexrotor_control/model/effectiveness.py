"""Forward rotor model: rotor commands -> body wrench (paper eq. 1-5).

Body wrench ``w = [fx, fy, fz, tx, ty, tz]`` (N, N m), body axes.

fixed pitch:     w = B u,  u_i = v_i^2                       (eq. 35, 37, 39)
variable pitch:  w = B theta + B_r theta^2 + w_0             (eq. 16, 23, 26)

Column i of B: force ``c_f n_i`` and torque ``c_f (x_i x n_i) - s_i c_t n_i``
(eq. 2, reaction torque signed by the spin direction s_i), with c_f, c_t the
thrust and torque coefficients. For variable pitch the reaction torque
``s_i (k0 + kT theta_i^2)`` splits into ``B_r`` (the theta^2 part) and the
constant ``w_0`` (zero when the spins cancel in pairs).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the airframe loader checks the rank of B with this module: no import circle
    from hexrotor_control.model.airframe import Airframe


def moment_arms(airframe: Airframe) -> np.ndarray:
    """(m, 3) unit-thrust moment arms ``x_i x n_i`` (the X_r x N_r of eq. 4)."""
    return np.cross(airframe.positions, airframe.axes)


def effectiveness_matrix(airframe: Airframe) -> np.ndarray:
    """6 x m matrix B, linear in the allocation variable (v^2 or theta)."""
    c_f = airframe.thrust_coefficient
    force = c_f * airframe.axes.T  # eq. 3
    torque = c_f * moment_arms(airframe).T  # eq. 4, thrust moments
    if airframe.rotor_kind == "fixed_pitch":
        # eq. 4 with eq. 37: reaction torque -s_i k2 v_i^2 n_i, also linear in v^2
        torque = torque - airframe.torque_coefficient * (airframe.spins[:, None] * airframe.axes).T
    return np.vstack([force, torque])


def reaction_matrix(airframe: Airframe) -> np.ndarray:
    """6 x m matrix B_r of the theta^2 reaction torques (eq. 23-25); zero for fixed pitch."""
    matrix = np.zeros((6, airframe.rotor_count))
    if airframe.rotor_kind == "variable_pitch":
        matrix[3:] = -airframe.torque_coefficient * (airframe.spins[:, None] * airframe.axes).T
    return matrix


def constant_wrench(airframe: Airframe) -> np.ndarray:
    """Wrench at zero command: the k0 residual drag torques (eq. 23); zero for fixed pitch."""
    wrench = np.zeros(6)
    if airframe.rotor_kind == "variable_pitch":
        wrench[3:] = -airframe.torque_offset * (airframe.spins[:, None] * airframe.axes).sum(axis=0)
    return wrench


class ForwardModel:
    """Rotor commands -> body wrench (eq. 26 / 39) with B, B_r and w_0 precomputed.

    The one forward model: the allocator (achieved wrench, feasibility), the simulator (the
    wrench of the actual rotor state) and the tools all evaluate it. A fixed-pitch command is a
    rotor speed v and acts through v |v| (eq. 35: thrust k1 v^2 along n_i for v >= 0; a negative
    speed, which no allocation produces, would reverse it).
    """

    def __init__(self, airframe: Airframe) -> None:
        self.variable_pitch = airframe.rotor_kind == "variable_pitch"
        self.thrust_coefficient = float(airframe.thrust_coefficient)
        self.matrix = effectiveness_matrix(airframe)  # eq. 39 (or the linear part of eq. 26)
        self.reaction = reaction_matrix(airframe)  # theta^2 part of eq. 26
        self.offset = constant_wrench(airframe)  # k0 part of eq. 23

    def variable(self, commands: np.ndarray) -> np.ndarray:
        """The variable B acts on: v |v| (fixed pitch, eq. 35) or theta itself (eq. 16)."""
        commands = np.asarray(commands, dtype=float)
        return commands if self.variable_pitch else commands * np.abs(commands)

    def wrench(self, commands: np.ndarray) -> np.ndarray:
        """Body wrench [f, t] of rotor commands (rad/s, or rad for variable pitch)."""
        if self.variable_pitch:
            return self.matrix @ commands + self.reaction @ (commands * commands) + self.offset  # eq. 26
        return self.matrix @ (commands * np.abs(commands))  # eq. 39

    def jacobian(self, commands: np.ndarray) -> np.ndarray:
        """d wrench / d variable at ``commands``: B (fixed pitch) or B + 2 B_r diag(theta)."""
        if not self.variable_pitch:
            return self.matrix
        return self.matrix + 2.0 * self.reaction * commands[None, :]


def body_wrench(airframe: Airframe, commands: np.ndarray) -> np.ndarray:
    """Body wrench produced by rotor commands (rad/s or rad), eq. 26 / 39: :meth:`ForwardModel.wrench`."""
    return ForwardModel(airframe).wrench(np.asarray(commands, dtype=float))


def rotor_momentum_map(airframe: Airframe) -> np.ndarray:
    """3 x m matrix H of eq. 49: the rotors' angular momentum in body axes is h_r = H v = J_r sum s_i v_i n_i."""
    return float(airframe.rotor_inertia) * (airframe.spins[:, None] * airframe.axes).T

"""One RK4 step of the rigid body with the rotor forward model, compiled (numba) — the simulator's hot path.

The equations are :mod:`hexrotor_sim.dynamics`' (its module text): eq. 52 in ENU, eq. 50 (eq. 48
when J_r = 0), eq. 71, the forward model eq. 26 / 39 at the actual rotor state, and the motor lag
integrated exactly over the step. :class:`~hexrotor_sim.dynamics.Simulator` keeps the bookkeeping
(clipping, failures, gusts, the ground); this module is only the arithmetic, scalar code that numba
compiles once and caches on disk (``cache=True``). Without numba it runs as plain Python.

State y = (r, r', q, w): 13 floats, q = x, y, z, w. No rclpy.
"""
from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a pinned runtime dependency
    def njit(*args, **kwargs):
        return args[0] if args and callable(args[0]) else (lambda f: f)


@njit(cache=True)
def _forward_wrench(matrix: np.ndarray, reaction: np.ndarray, offset: np.ndarray, variable_pitch: bool,
                    rotor: np.ndarray) -> np.ndarray:
    """Body wrench [f, t] of the rotor state: eq. 26 (variable pitch) or eq. 39 (fixed pitch, v |v|)."""
    wrench = np.zeros(6)
    for i in range(6):
        total = 0.0
        for j in range(rotor.size):
            c = rotor[j]
            if variable_pitch:
                total += matrix[i, j] * c + reaction[i, j] * (c * c)
            else:
                total += matrix[i, j] * (c * abs(c))
        wrench[i] = total + offset[i] if variable_pitch else total
    return wrench


@njit(cache=True)
def _derivative(y: np.ndarray, constants: np.ndarray, air: np.ndarray, external_force: np.ndarray,
                drag: float, mass: float, gravity: float, inertia: np.ndarray, inertia_inv: np.ndarray) -> np.ndarray:
    """d/dt (r, r', q, w) with a stage's constants [f_b(3), t_b - h_r'(3), h_r(3)]."""
    vx, vy, vz = y[3], y[4], y[5]
    x, qy, qz, w = y[6], y[7], y[8], y[9]
    wx, wy, wz = y[10], y[11], y[12]
    fx, fy, fz = constants[0], constants[1], constants[2]
    # R(q) f_b; 2/|q|^2 makes R exact for the not-quite-unit stage quaternions
    s = 2.0 / (x * x + qy * qy + qz * qz + w * w)
    ax = (1.0 - s * (qy * qy + qz * qz)) * fx + s * (x * qy - qz * w) * fy + s * (x * qz + qy * w) * fz
    ay = s * (x * qy + qz * w) * fx + (1.0 - s * (x * x + qz * qz)) * fy + s * (qy * qz - x * w) * fz
    az = s * (x * qz - qy * w) * fx + s * (qy * qz + x * w) * fy + (1.0 - s * (x * x + qy * qy)) * fz
    ax, ay, az = ax + external_force[0], ay + external_force[1], az + external_force[2]
    if drag > 0.0:  # linear drag on the velocity relative to the air (not in the paper)
        ax += drag * (air[0] - vx)
        ay += drag * (air[1] - vy)
        az += drag * (air[2] - vz)
    inv_m = 1.0 / mass
    # eq. 52 in ENU: m r'' = R f_b - m g e_z
    ax, ay, az = ax * inv_m, ay * inv_m, az * inv_m - gravity
    # eq. 50: J w' = t_b - h_r' - w x (J w + h_r)
    lx = inertia[0, 0] * wx + inertia[0, 1] * wy + inertia[0, 2] * wz + constants[6]
    ly = inertia[1, 0] * wx + inertia[1, 1] * wy + inertia[1, 2] * wz + constants[7]
    lz = inertia[2, 0] * wx + inertia[2, 1] * wy + inertia[2, 2] * wz + constants[8]
    mx = constants[3] - (wy * lz - wz * ly)
    my = constants[4] - (wz * lx - wx * lz)
    mz = constants[5] - (wx * ly - wy * lx)
    out = np.empty(13)
    out[0], out[1], out[2] = vx, vy, vz
    out[3], out[4], out[5] = ax, ay, az
    # eq. 71: q' = 1/2 q o (0, w), written for x, y, z, w
    out[6] = 0.5 * (w * wx + qy * wz - qz * wy)
    out[7] = 0.5 * (w * wy + qz * wx - x * wz)
    out[8] = 0.5 * (w * wz + x * wy - qy * wx)
    out[9] = -0.5 * (x * wx + qy * wy + qz * wz)
    out[10] = inertia_inv[0, 0] * mx + inertia_inv[0, 1] * my + inertia_inv[0, 2] * mz
    out[11] = inertia_inv[1, 0] * mx + inertia_inv[1, 1] * my + inertia_inv[1, 2] * mz
    out[12] = inertia_inv[2, 0] * mx + inertia_inv[2, 1] * my + inertia_inv[2, 2] * mz
    return out


@njit(cache=True)
def _stage(rotor: np.ndarray, rate: np.ndarray, matrix: np.ndarray, reaction: np.ndarray, offset: np.ndarray,
           variable_pitch: bool, momentum_map: np.ndarray, gyroscopic: bool, constant_momentum: np.ndarray,
           external_torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rotor wrench, stage constants [f_b, t_b - h_r', h_r]) at a rotor state and its rate."""
    wrench = _forward_wrench(matrix, reaction, offset, variable_pitch, rotor)
    constants = np.empty(9)
    for i in range(3):
        constants[i] = wrench[i]
        torque = wrench[3 + i] + external_torque[i]
        if gyroscopic and not variable_pitch:
            momentum = 0.0
            reaction_torque = 0.0
            for j in range(rotor.size):
                momentum += momentum_map[i, j] * rotor[j]  # eq. 49
                reaction_torque += momentum_map[i, j] * rate[j]  # eq. 50: the -h_r' reaction
            constants[3 + i] = torque - reaction_torque
            constants[6 + i] = momentum
        else:
            constants[3 + i] = torque
            constants[6 + i] = constant_momentum[i]  # fixed speed (h_r' = 0), or zero
    return wrench, constants


@njit(cache=True)
def rk4_step(y: np.ndarray, rotor: np.ndarray, command: np.ndarray, h: float, tau: float, matrix: np.ndarray,
             reaction: np.ndarray, offset: np.ndarray, variable_pitch: bool, momentum_map: np.ndarray,
             gyroscopic: bool, constant_momentum: np.ndarray, external_force: np.ndarray,
             external_torque: np.ndarray, drag: float, air: np.ndarray, mass: float, gravity: float,
             inertia: np.ndarray, inertia_inv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One step of ``h`` s with ``command`` held: (new y, new rotor state, rotor wrench and stage constants at
    the step's end). The lag c' = (c_cmd - c)/tau is integrated exactly; the RK4 stages use c at 0, h/2, h."""
    m = rotor.size
    c_half = np.empty(m)
    c_full = np.empty(m)
    rate0 = np.zeros(m)
    rate_half = np.zeros(m)
    rate_full = np.zeros(m)
    if tau > 0.0:
        e_half = math.exp(-0.5 * h / tau)
        e_full = math.exp(-h / tau)
        for j in range(m):
            c_half[j] = command[j] + (rotor[j] - command[j]) * e_half
            c_full[j] = command[j] + (rotor[j] - command[j]) * e_full
            rate0[j] = (command[j] - rotor[j]) / tau
            rate_half[j] = (command[j] - c_half[j]) / tau
            rate_full[j] = (command[j] - c_full[j]) / tau
        start = rotor
    else:  # the rotors jump to the command (the simulator applies the angular impulse first)
        for j in range(m):
            c_half[j] = command[j]
            c_full[j] = command[j]
        start = command
    _, s0 = _stage(start, rate0, matrix, reaction, offset, variable_pitch, momentum_map, gyroscopic,
                   constant_momentum, external_torque)
    _, s1 = _stage(c_half, rate_half, matrix, reaction, offset, variable_pitch, momentum_map, gyroscopic,
                   constant_momentum, external_torque)
    wrench, s2 = _stage(c_full, rate_full, matrix, reaction, offset, variable_pitch, momentum_map, gyroscopic,
                        constant_momentum, external_torque)
    k1 = _derivative(y, s0, air, external_force, drag, mass, gravity, inertia, inertia_inv)
    k2 = _derivative(y + 0.5 * h * k1, s1, air, external_force, drag, mass, gravity, inertia, inertia_inv)
    k3 = _derivative(y + 0.5 * h * k2, s1, air, external_force, drag, mass, gravity, inertia, inertia_inv)
    k4 = _derivative(y + h * k3, s2, air, external_force, drag, mass, gravity, inertia, inertia_inv)
    out = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    norm = math.sqrt(out[6] * out[6] + out[7] * out[7] + out[8] * out[8] + out[9] * out[9])
    for i in range(6, 10):
        out[i] /= norm
    return out, c_full, wrench, s2


@njit(cache=True)
def rk4_steps(steps: int, y: np.ndarray, rotor: np.ndarray, command: np.ndarray, h: float, tau: float,
              matrix: np.ndarray, reaction: np.ndarray, offset: np.ndarray, variable_pitch: bool,
              momentum_map: np.ndarray, gyroscopic: bool, constant_momentum: np.ndarray,
              external_force: np.ndarray, external_torque: np.ndarray, drag: float, wind: np.ndarray,
              gust: np.ndarray, gust_decay: float, gust_kicks: np.ndarray, mass: float, gravity: float,
              inertia: np.ndarray, inertia_inv: np.ndarray,
              floor: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Up to ``steps`` :func:`rk4_step` calls with the same command, stopping after the first step that
    ends at or below ``floor`` (the ground; -inf: none). Step k flies in the air wind + gust, the gust
    then advancing as gust_decay * gust + gust_kicks[k] (the Ornstein-Uhlenbeck step of
    :class:`~hexrotor_sim.disturbances.GustModel`). Returns (steps done, y, rotor, wrench, constants,
    the last step's air, the gust after it)."""
    wrench = np.zeros(6)
    constants = np.zeros(9)
    air = np.empty(3)
    gust = gust.copy()
    done = 0
    while done < steps:
        for i in range(3):
            air[i] = wind[i] + gust[i]
        y, rotor, wrench, constants = rk4_step(y, rotor, command, h, tau, matrix, reaction, offset, variable_pitch,
                                               momentum_map, gyroscopic, constant_momentum, external_force,
                                               external_torque, drag, air, mass, gravity, inertia, inertia_inv)
        for i in range(3):
            gust[i] = gust_decay * gust[i] + gust_kicks[done, i]
        done += 1
        if y[2] <= floor:
            break
    return done, y, rotor, wrench, constants, air, gust

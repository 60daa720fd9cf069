"""Linear theory of the closed loops, to compare simulations with (paper Sec. V, VIII.B-C).

Translational loop per axis (eq. 53 on eq. 52, step in r_d), force through a
first-order motor lag 1 / (tau s + 1)::

    r / r_d = c^2 / (tau s^3 + s^2 + 2 xi c s + c^2)          (tau = 0: eq. 54)

Attitude loop, small angle about one axis: [q_m]_123 ~ (theta_d - theta) / 2, so
eq. 55-58 with w_d = 0 give theta'' = d (e/2 (theta_d - theta) - theta'), and with the lag::

    theta / theta_d = (d e / 2) / (tau s^3 + s^2 + d s + d e / 2)

With tau > 0 the dominant (complex) pair is reported. The polynomials are those the controllers'
gain checks use (:mod:`hexrotor_control.control.stability`). Numbers: docs/paper-notes.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hexrotor_control.control.laws import (
    TABLE3_ATTITUDE_GAIN,
    TABLE3_DAMPING_RATIO,
    TABLE3_NATURAL_FREQUENCY,
    TABLE3_RATE_GAIN,
)
from hexrotor_control.control.stability import attitude_polynomial, translational_polynomial  # also this module's API

MOTOR_TIME_CONSTANT = 0.1  # s (Sec. VIII)


@dataclass(frozen=True)
class LoopTheory:
    """Closed-loop characteristic polynomial (highest power first), its poles, dominant pair."""

    polynomial: np.ndarray
    poles: np.ndarray
    damping_ratio: float
    natural_frequency: float

    @property
    def overshoot(self) -> float:
        """Overshoot of the dominant pair alone, exp(-pi zeta / sqrt(1 - zeta^2))."""
        z = self.damping_ratio
        return math.exp(-math.pi * z / math.sqrt(1.0 - z * z)) if z < 1.0 else 0.0


def dominant_pair(polynomial: np.ndarray) -> LoopTheory:
    """Poles and (zeta, omega_n) of the slowest complex pair (or of the two slowest real poles)."""
    poles = np.roots(np.asarray(polynomial, dtype=float))
    complex_poles = poles[poles.imag > 1e-12]
    if complex_poles.size:
        pole = complex_poles[np.argmax(complex_poles.real)]  # closest to the imaginary axis
        wn = abs(pole)
        zeta = -pole.real / wn
    else:
        slow = np.sort(poles.real)[::-1][:2]  # overdamped: s^2 + (p1 + p2) s + p1 p2
        wn = math.sqrt(slow[0] * slow[1])
        zeta = -(slow[0] + slow[1]) / (2.0 * wn)
    return LoopTheory(polynomial=np.asarray(polynomial, float), poles=poles, damping_ratio=float(zeta), natural_frequency=float(wn))


def translational_loop(
    damping_ratio: float = TABLE3_DAMPING_RATIO,
    natural_frequency: float = TABLE3_NATURAL_FREQUENCY,
    motor_time_constant: float = MOTOR_TIME_CONSTANT,
) -> LoopTheory:
    return dominant_pair(translational_polynomial(damping_ratio, natural_frequency, motor_time_constant))


def attitude_loop(
    rate_gain: float = TABLE3_RATE_GAIN,
    attitude_gain: float = TABLE3_ATTITUDE_GAIN,
    motor_time_constant: float = MOTOR_TIME_CONSTANT,
) -> LoopTheory:
    return dominant_pair(attitude_polynomial(rate_gain, attitude_gain, motor_time_constant))

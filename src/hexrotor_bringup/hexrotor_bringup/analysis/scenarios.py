"""The paper's simulated maneuvers (Sec. VIII.B and VIII.C) and how their results are measured.

Shared by the tests, the closed-loop harness and `make demo`, so every place flies and scores
the same maneuver. Start: level hover (reference plane horizontal, docs/architecture.md) at START.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.geometry import level_attitude
from scipy.spatial.transform import Rotation

from hexrotor_bringup.analysis import metrics

START = np.array([0.0, 0.0, 5.0])  # m, ENU: well above the ground
TRANSLATION_STEP = np.array([1.0, -1.7, 0.0])  # m: Sec. VIII.B, 1 m in X, -1.7 m in Y, 0 in Z
# Sec. VIII.C: rotations pi/8, 0, pi/4 about the body x, y, z axes, applied in turn from level.
ATTITUDE_STEP = Rotation.from_euler("XYZ", [np.pi / 8, 0.0, np.pi / 4])


def attitude_step_target(airframe: Airframe) -> np.ndarray:
    """q_d = q_level o Rx(pi/8) Ry(0) Rz(pi/4) (body-axis rotations in turn)."""
    return (Rotation.from_quat(level_attitude(0.0, airframe)) * ATTITUDE_STEP).as_quat()


@dataclass(frozen=True)
class AxisResult:
    damping_ratio: float
    natural_frequency: float
    overshoot: float  # fraction of the step
    peak_time: float  # s
    settling_time: float  # s, 2 % band
    steady_state_error: float  # m or rad


def step_axis(t: np.ndarray, y: np.ndarray, initial: float, target: float) -> AxisResult:
    """Step-response figures; zeta and omega_n from a least-squares fit of a second-order
    response with one extra real pole (the motor lag) — :func:`metrics.fit_second_order`."""
    figures = metrics.step_metrics(t, y, initial, target)
    fit = metrics.fit_second_order(t, y, initial, target)
    return AxisResult(fit.damping_ratio, fit.natural_frequency, figures.overshoot, figures.peak_time,
                      figures.settling_time, figures.steady_state_error)


def attitude_error_angle(attitudes: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between each attitude and the target."""
    return (Rotation.from_quat(attitudes).inv() * Rotation.from_quat(target)).magnitude()


def attitude_progress(attitudes: np.ndarray, start: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, float]:
    """The attitude step as a scalar response: rotation from ``start`` projected on the step's axis.

    Returns (angle along the axis of the rotation start -> target at each sample, that rotation's
    angle), both rad. Unlike the error magnitude, it is signed: an overshoot goes past the target.
    """
    step = (Rotation.from_quat(start).inv() * Rotation.from_quat(target)).as_rotvec()
    angle = float(np.linalg.norm(step))
    moved = (Rotation.from_quat(start).inv() * Rotation.from_quat(attitudes)).as_rotvec()
    return moved @ (step / angle), angle

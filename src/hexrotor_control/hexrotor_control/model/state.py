"""The measured vehicle state the control side works with: what odometry carries.

World frame ENU (``odom``), body frame ``base_link`` (the paper's body axes); the attitude is a
unit quaternion x, y, z, w rotating body to world; the velocity is in world axes (the message
boundary rotates the REP-105 body-axes twist), the angular velocity in body axes.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hexrotor_control.model.frames import IDENTITY_XYZW


def _zeros() -> np.ndarray:
    return np.zeros(3)


@dataclass(frozen=True)
class VehicleState:
    """Measured state: ENU position (m) and velocity (m/s), body->ENU attitude (x,y,z,w), body rates (rad/s)."""

    position: np.ndarray = field(default_factory=_zeros)
    velocity: np.ndarray = field(default_factory=_zeros)
    attitude: np.ndarray = field(default_factory=lambda: IDENTITY_XYZW.copy())
    angular_velocity: np.ndarray = field(default_factory=_zeros)  # body axes, rad/s

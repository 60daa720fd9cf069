"""Shared test helpers for the core tests: hypothesis strategies, the shipped airframes, and the
paper's eq. 64 Lyapunov function and eq. 71 / Sec. VII quaternion kinematics as independent oracles
(no runtime code needs them: the controllers take body rates, the simulator integrates eq. 71 itself).

(Importable as ``support`` from this directory's tests: pytest puts a test file's folder on
sys.path.)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from hexrotor_control.control.laws import AttitudeGains, AttitudeReference, mismatch_quaternion
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.frames import normalize_quaternion, quat_conjugate, quat_multiply
from hexrotor_control.model.params import config_dir, read_params_file
from hexrotor_control.model.state import VehicleState
from hypothesis import strategies as st

AIRFRAMES = Path(__file__).resolve().parents[3] / "config" / "airframes"
FIXED = load_airframe(AIRFRAMES / "paper_hexrotor.yaml")
VARIABLE = load_airframe(AIRFRAMES / "paper_hexrotor_variable_pitch.yaml")
PHI45 = load_airframe(AIRFRAMES / "face_centred_phi45.yaml")
EDGE = load_airframe(AIRFRAMES / "edge_centred_orthogonal.yaml")


@st.composite
def unit_quaternions(draw: st.DrawFn) -> np.ndarray:
    """Unit quaternions x, y, z, w (a near-zero draw becomes the identity)."""
    raw = np.array([draw(st.floats(-1.0, 1.0, allow_nan=False)) for _ in range(4)])
    if np.linalg.norm(raw) < 1e-2:
        raw = np.array([0.0, 0.0, 0.0, 1.0])
    return raw / np.linalg.norm(raw)


def control_params(node_name: str) -> dict:
    """The shipped config/control.yaml section of ``node_name``, as the nodes read it."""
    return read_params_file(config_dir() / "control.yaml", node_name)


def attitude_lyapunov(state: VehicleState, reference: AttitudeReference, gains: AttitudeGains) -> float:
    """V = |w - w_d|^2 / (2 d) + 2 e (1 - [q_m]_0) (eq. 64); scalar gains only."""
    d = float(np.asarray(gains.rate_gain).reshape(-1)[0])
    e = float(np.asarray(gains.attitude_gain).reshape(-1)[0])
    if np.ndim(gains.rate_gain) or np.ndim(gains.attitude_gain):
        if not (np.allclose(gains.rate_gain, d) and np.allclose(gains.attitude_gain, e)):
            raise ValueError("eq. 64 is defined for scalar gains d, e")
    q_m = mismatch_quaternion(normalize_quaternion(state.attitude), normalize_quaternion(reference.attitude))
    rate_error = np.asarray(state.angular_velocity, float) - np.asarray(reference.angular_velocity, float)
    return float(rate_error @ rate_error / (2.0 * d) + 2.0 * e * (1.0 - q_m[3]))  # eq. 64


def _pure(vector: np.ndarray) -> np.ndarray:
    return np.append(np.asarray(vector, dtype=float), 0.0)


def quaternion_rate(q: np.ndarray, omega_b: np.ndarray) -> np.ndarray:
    """q' = 1/2 q o (0, w_b) (eq. 71), x,y,z,w."""
    return 0.5 * quat_multiply(q, _pure(omega_b))  # eq. 71


def quaternion_second_rate(q: np.ndarray, omega_b: np.ndarray, omega_b_dot: np.ndarray) -> np.ndarray:
    """q'' = 1/2 q' o (0, w_b) + 1/2 q o (0, w'_b): eq. 71 differentiated."""
    return 0.5 * quat_multiply(quaternion_rate(q, omega_b), _pure(omega_b)) + 0.5 * quat_multiply(q, _pure(omega_b_dot))


def body_rates_from_quaternion(q: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(w_b^d, w'_b^d) = (2 [q* o q']_123, 2 [q* o q'']_123) (Sec. VII, from eq. 71).

    Inputs are x,y,z,w (convert paper quaternions with :mod:`frames` first).
    ``q_ddot=None`` gives a zero angular acceleration.
    """
    q_conj = quat_conjugate(np.asarray(q, dtype=float))
    omega = 2.0 * quat_multiply(q_conj, q_dot)[:3]  # Sec. VII: w_b^d = 2 [q_d* o q_d']_123
    if q_ddot is None:
        return omega, np.zeros(3)
    omega_dot = 2.0 * quat_multiply(q_conj, q_ddot)[:3]  # Sec. VII: w'_b^d = 2 [q_d* o q_d'']_123
    return omega, omega_dot


def reference_from_quaternion_trajectory(q: np.ndarray, q_dot: np.ndarray, q_ddot: np.ndarray | None = None) -> AttitudeReference:
    """An :class:`AttitudeReference` from a trajectory designed in quaternion space (Sec. VII)."""
    omega, omega_dot = body_rates_from_quaternion(q, q_dot, q_ddot)
    return AttitudeReference(attitude=normalize_quaternion(q), angular_velocity=omega, angular_acceleration=omega_dot)



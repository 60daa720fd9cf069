"""Frame and quaternion conventions: the one place where conversions happen.

Code conventions (docs/architecture.md, "Frames"):
- world frame ``odom`` is ROS ENU (x east, y north, z up, REP-103);
- body frame is the paper's body axes (= ``base_link``), the characteristic
  force axes (eq. 12): the rotor normals lie along body x, y, z;
- quaternions are scipy/ROS order ``(x, y, z, w)`` and rotate body -> world
  (``R`` maps body vectors to world vectors, like the paper's ``R``, eq. 49/60);
- angular velocity ``omega_b`` is in body axes.

The paper (Sec. IV-VII) is scalar-first ``(w, x, y, z)`` and its Earth frame is
z-down (eq. 52: gravity is ``+m g`` along z). Here it is taken as NED (x north,
y east, z down). The body axes are the same frame in both worlds.

``quat_multiply`` is the single Hamilton-product helper (``p o q`` of the paper)
for x,y,z,w quaternions; everything else uses :class:`scipy.spatial.transform.Rotation`.
"""
from __future__ import annotations

import math

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

ArrayLike = Any

# NED -> ENU for vectors: (e, n, u) = (y_ned, x_ned, -z_ned). Symmetric and its own
# inverse; det = +1, so it is also a proper rotation (pi about (1, 1, 0)/sqrt(2)).
NED_TO_ENU: np.ndarray = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
ENU_TO_NED: np.ndarray = NED_TO_ENU.T.copy()
# FLU <-> FRD body axes (MAVLink/PX4 side): (x, -y, -z); pi about x, its own inverse.
FLU_TO_FRD: np.ndarray = np.diag([1.0, -1.0, -1.0])
UP_ENU: np.ndarray = np.array([0.0, 0.0, 1.0])

_R_NED_TO_ENU = Rotation.from_matrix(NED_TO_ENU)
_R_FLU_TO_FRD = Rotation.from_matrix(FLU_TO_FRD)
IDENTITY_XYZW: np.ndarray = np.array([0.0, 0.0, 0.0, 1.0])


# ---------------------------------------------------------------- vectors
def ned_to_enu(vector: ArrayLike) -> np.ndarray:
    """World vector(s) ``(..., 3)`` from the paper's z-down Earth frame (NED) to ENU."""
    return np.asarray(vector, dtype=float) @ NED_TO_ENU.T


def enu_to_ned(vector: ArrayLike) -> np.ndarray:
    """World vector(s) ``(..., 3)`` from ENU to the paper's z-down Earth frame (NED)."""
    return np.asarray(vector, dtype=float) @ ENU_TO_NED.T


def flu_to_frd(vector: ArrayLike) -> np.ndarray:
    """Body vector(s) from FLU to FRD (and back: the map is its own inverse)."""
    return np.asarray(vector, dtype=float) @ FLU_TO_FRD.T


frd_to_flu = flu_to_frd


def gravity_enu(gravity: float) -> np.ndarray:
    """Gravitational acceleration in ENU: eq. 52's ``(0, 0, +g)`` z-down is ``(0, 0, -g)`` here."""
    return -float(gravity) * UP_ENU


# ---------------------------------------------------------------- quaternions
def scalar_first_to_xyzw(q_wxyz: ArrayLike) -> np.ndarray:
    """Paper order ``(w, x, y, z)`` -> scipy/ROS order ``(x, y, z, w)`` (works on ``(..., 4)``)."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:4], q[..., :1]], axis=-1)


def xyzw_to_scalar_first(q_xyzw: ArrayLike) -> np.ndarray:
    """scipy/ROS order ``(x, y, z, w)`` -> paper order ``(w, x, y, z)``."""
    q = np.asarray(q_xyzw, dtype=float)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def quat_multiply(p: ArrayLike, q: ArrayLike) -> np.ndarray:
    """Hamilton product ``p o q`` of x,y,z,w quaternions (``R(p o q) = R(p) R(q)``).

    Works on non-unit quaternions too (needed for quaternion rates, eq. 71).
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    if p.shape == q.shape == (4,):  # one of each: the control loop's case, in scalars (numpy's overhead dominates)
        px, py, pz, pw1 = p.tolist()
        qx, qy, qz, qw1 = q.tolist()
        return np.array([pw1 * qx + qw1 * px + py * qz - pz * qy, pw1 * qy + qw1 * py + pz * qx - px * qz,
                         pw1 * qz + qw1 * pz + px * qy - py * qx, pw1 * qw1 - px * qx - py * qy - pz * qz])
    pv, pw = p[..., :3], p[..., 3:4]
    qv, qw = q[..., :3], q[..., 3:4]
    vector = pw * qv + qw * pv + np.cross(pv, qv)
    scalar = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([vector, scalar], axis=-1)


def cross3(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """``a x b`` of two 3-vectors, in scalars (``np.cross`` costs ~10 us a call in a loop's hot path)."""
    ax, ay, az = np.asarray(a, dtype=float).tolist()
    bx, by, bz = np.asarray(b, dtype=float).tolist()
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    """``q*`` (x,y,z,w): the inverse rotation of a unit quaternion."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([-q[..., :3], q[..., 3:4]], axis=-1)


def normalize_quaternion(q: ArrayLike, tol: float = 1e-3) -> np.ndarray:
    """Renormalize a nearly-unit quaternion; ValueError for NaN/Inf, zero or far-from-unit input."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.size != 4 or not np.isfinite(q).all():
        raise ValueError(f"quaternion must be 4 finite numbers, got {q!r}")
    norm = math.sqrt(float(q @ q))
    if abs(norm - 1.0) > tol:
        raise ValueError(f"quaternion norm {norm:.6g} is not 1 (tolerance {tol})")
    return q / norm


def setpoint_quaternion(q: ArrayLike, tol: float = 1e-3) -> tuple[np.ndarray | None, bool]:
    """A setpoint's orientation: ``(None, False)`` for all zero ("level, current yaw"); else the unit
    quaternion of its direction and whether its norm was off 1 by more than ``tol`` (normalised).
    Scaled before the norm (the squares of 1e200 overflow, those of 1e-200 underflow); ValueError for
    NaN/Inf or a nearly-zero, not zero, quaternion."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.size != 4 or not np.isfinite(q).all():
        raise ValueError("orientation contains NaN or Inf")
    scale = float(np.max(np.abs(q)))
    if scale == 0.0:
        return None, False
    direction = q / scale
    norm = scale * float(np.linalg.norm(direction))
    if norm < 1e-6:
        raise ValueError(f"orientation is nearly zero (norm {norm:.3g}) but not zero")
    return direction / np.linalg.norm(direction), abs(norm - 1.0) > tol


def canonical_quaternion(q: ArrayLike) -> np.ndarray:
    """The representative of ``+-q`` with non-negative scalar part (shortest rotation)."""
    q = np.asarray(q, dtype=float)
    return -q if q[..., 3] < 0.0 else q.copy()


# ---------------------------------------------------------------- attitudes
def attitude_ned_to_enu(q_xyzw: ArrayLike, body_frd_to_flu: bool = False) -> np.ndarray:
    """Body->world attitude w.r.t. the z-down (NED) Earth frame -> w.r.t. ENU (x,y,z,w).

    ``R_enu = T R_ned`` with ``T`` = :data:`NED_TO_ENU`: the body axes are unchanged
    (the paper's body axes are ``base_link``). ``body_frd_to_flu=True`` also changes the
    body frame from FRD to FLU (``R_enu_flu = T R_ned_frd F``), for MAVLink-style input.
    """
    rot = _R_NED_TO_ENU * Rotation.from_quat(q_xyzw)
    if body_frd_to_flu:
        rot = rot * _R_FLU_TO_FRD
    return rot.as_quat()


def attitude_enu_to_ned(q_xyzw: ArrayLike, body_flu_to_frd: bool = False) -> np.ndarray:
    """Inverse of :func:`attitude_ned_to_enu` (``R_ned = T^T R_enu``)."""
    rot = _R_NED_TO_ENU.inv() * Rotation.from_quat(q_xyzw)
    if body_flu_to_frd:
        rot = rot * _R_FLU_TO_FRD
    return rot.as_quat()


def paper_to_ros_attitude(q_wxyz_ned: ArrayLike) -> np.ndarray:
    """Paper quaternion (scalar-first, body -> z-down Earth) -> code quaternion (x,y,z,w, body -> ENU)."""
    return attitude_ned_to_enu(scalar_first_to_xyzw(q_wxyz_ned))


def ros_to_paper_attitude(q_xyzw_enu: ArrayLike) -> np.ndarray:
    """Code quaternion (x,y,z,w, body -> ENU) -> paper quaternion (scalar-first, body -> z-down Earth)."""
    return xyzw_to_scalar_first(attitude_enu_to_ned(q_xyzw_enu))


def rotation_matrix(q_xyzw: ArrayLike) -> np.ndarray:
    """R(q), body -> world, of a (normalised here) x,y,z,w quaternion; the same matrix as
    scipy's ``Rotation.from_quat(q).as_matrix()``, without its per-call overhead (a loop's hot path)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float).tolist()
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_vector_matrix(rotvec: ArrayLike) -> np.ndarray:
    """The rotation by ``|rotvec|`` rad about ``rotvec`` (Rodrigues), as a matrix."""
    v = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    kx, ky, kz = v / angle
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rotate_vector(q_xyzw: ArrayLike, vector: ArrayLike) -> np.ndarray:
    """R(q) v: a body vector in world axes (q = x, y, z, w, body -> world); stacks of either as scipy's."""
    q, v = np.asarray(q_xyzw, dtype=float), np.asarray(vector, dtype=float)
    if q.shape == (4,) and v.shape == (3,):  # one of each: the control loop's case, without scipy's overhead
        return rotation_matrix(q) @ v
    return Rotation.from_quat(q).apply(v)


def world_to_body(q_xyzw: ArrayLike, vector: ArrayLike) -> np.ndarray:
    """R(q)^T v: a world vector in body axes (q = x, y, z, w, body -> world); stacks of either as scipy's."""
    q, v = np.asarray(q_xyzw, dtype=float), np.asarray(vector, dtype=float)
    if q.shape == (4,) and v.shape == (3,):
        return rotation_matrix(q).T @ v
    return Rotation.from_quat(q).inv().apply(v)


def wrap_angle(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    wrapped = float(np.arctan2(np.sin(angle), np.cos(angle)))
    return np.pi if wrapped == -np.pi else wrapped



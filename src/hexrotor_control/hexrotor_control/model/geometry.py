"""Rotor layouts of the hexrotor taxonomy (paper Sec. II.B-C) and their orthogonality metrics.

Generators return rotor positions, thrust axes and spin signs in body axes; metrics take
those arrays (so they work on any loaded :class:`~hexrotor_control.model.airframe.Airframe`).

Conventions (docs/paper-notes.md):
- Every layout keeps the vehicle reference-plane normal at ``REFERENCE_NORMAL`` = (1,1,1)/sqrt 3
  in body axes, so "level" (n_xyz up) is the same body vector for every shipped airframe and
  the face-centred layout at the orthogonal disk-plane angle *is* eq. 6-7.
- Rotor i and i+3 form a pair: same axis, opposite position, opposite spin (Sec. II.B).
- The principal torque axis of a pair is the thrust-moment direction ``x_i x n_i`` of the
  pair's spin +1 rotor (for the paper layout these are the columns of R_mb, eq. 22).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hexrotor_control.model.frames import UP_ENU, ArrayLike, wrap_angle

REFERENCE_NORMAL = np.ones(3) / np.sqrt(3.0)
# Sec. II.C: disk-plane angle of the orthogonal configuration, arccos(1/sqrt 3) = 54.7356 deg
ORTHOGONAL_DISK_PLANE_ANGLE = float(np.arccos(1.0 / np.sqrt(3.0)))
PAPER_ARM = 0.3  # a, m (Sec. VIII, eq. 6)
PAIRED_SPINS = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # sigma: the only choice that gives eq. 24, 38, 42, 49 (docs/paper-notes.md)


@dataclass(frozen=True)
class RotorLayout:
    """Rotor geometry in body axes: ``positions (m,3)`` m, unit ``axes (m,3)``, ``spins (m,)``."""

    positions: np.ndarray
    axes: np.ndarray
    spins: np.ndarray


def _rotate(vector: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation of ``vector`` about the unit ``axis`` by ``angle`` rad."""
    return (
        vector * np.cos(angle)
        + np.cross(axis, vector) * np.sin(angle)
        + axis * (axis @ vector) * (1.0 - np.cos(angle))
    )


def face_centred_type1(disk_plane_angle: float, arm: float = PAPER_ARM) -> RotorLayout:
    """Face-centred type-I hexrotor with disk-plane angle phi (Sec. II.B-C, Fig. 3a, 4).

    The six hubs lie on the reference plane (normal e = n_xyz) on a hexagon of radius
    l = sqrt(2) a, 60 deg apart, starting at a(1, 0, -1) (eq. 6). Rotor k's axis is tilted by
    phi from e towards the in-plane direction perpendicular to its arm, alternating in sign,
    n_k = cos(phi) e + (-1)^(k+1) sin(phi) (e x p_k/|p_k|), so rotors k and k+3 share an axis.
    ``arm`` is a (eq. 6); at phi = ``ORTHOGONAL_DISK_PLANE_ANGLE`` this is eq. 6-7 exactly.
    """
    e = REFERENCE_NORMAL
    first = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)
    radius = np.sqrt(2.0) * arm  # l = sqrt(2) a (docs/paper-notes.md)
    positions, axes = [], []
    for k in range(6):
        direction = _rotate(first, e, k * np.pi / 3.0)
        tilt = (1.0 if k % 2 == 0 else -1.0) * np.cross(e, direction)
        positions.append(radius * direction)
        axes.append(np.cos(disk_plane_angle) * e + np.sin(disk_plane_angle) * tilt)
    axes_array = np.array(axes)
    axes_array /= np.linalg.norm(axes_array, axis=1, keepdims=True)
    return RotorLayout(np.array(positions), axes_array, PAIRED_SPINS.copy())


def edge_centred_orthogonal(arm: float = PAPER_ARM) -> RotorLayout:
    """Edge-centred orthogonal hexrotor (Fig. 3): hubs at edge midpoints of the cube [-a, a]^3.

    Rotor k's disk lies in a cube face and is centred on an edge of it; the pair axes are the
    body axes (characteristic force axes orthogonal, as in eq. 7, rotors 1/4 along y, 2/5
    along x, 3/6 along z) and the hubs are placed so that each pair's thrust moment is about
    a *different* body axis: rotor 1 (n = y) at a(1,1,0) -> moment a z, rotor 2 (n = x) at
    a(1,0,1) -> a y, rotor 3 (n = z) at a(0,1,1) -> a x; rotors 4-6 are the opposite hubs.
    The principal torque axes are then orthogonal (Sec. II.B: "the torque components for the
    edge-centered arrangement are orthogonal"). Hub distance from the centre is sqrt(2) a,
    as in the face-centred layout; the moment arm is a.
    """
    first_half = arm * np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    first_axes = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return RotorLayout(
        np.vstack([first_half, -first_half]),
        np.vstack([first_axes, first_axes]),
        PAIRED_SPINS.copy(),
    )


# ---------------------------------------------------------------- metrics (any layout)


def rotor_pairs(positions: np.ndarray, axes: np.ndarray, spins: np.ndarray, tol: float = 1e-9) -> list[tuple[int, int]]:
    """Pairs (i, j): same axis, opposite thrust moment, opposite spin; i has spin +1.

    Empty list if the rotors do not all pair up that way (eq. 26's P/Q/S structure needs it).
    """
    positions, axes, spins = (np.asarray(a, dtype=float) for a in (positions, axes, spins))
    moments = np.cross(positions, axes)
    unused = list(range(len(spins)))
    pairs: list[tuple[int, int]] = []
    while unused:
        i = unused.pop(0)
        match = [
            j for j in unused
            if np.allclose(axes[j], axes[i], atol=tol)
            and np.allclose(moments[j], -moments[i], atol=tol)
            and spins[j] == -spins[i]
        ]
        if not match:
            return []
        j = match[0]
        unused.remove(j)
        pairs.append((i, j) if spins[i] > 0 else (j, i))
    return pairs


def _mean_pairwise_angle(vectors: np.ndarray) -> float:
    cosines = [vectors[i] @ vectors[j] for i, j in ((0, 1), (1, 2), (2, 0))]
    return float(np.mean(np.arccos(np.clip(cosines, -1.0, 1.0))))


def force_axes_angle(axes: np.ndarray) -> float:
    """alpha = arccos(n_x . n_y) (eq. 10), rad, mean over the three pairs of force axes."""
    return _mean_pairwise_angle(characteristic_force_axes(axes))


def principal_torque_axes(positions: np.ndarray, axes: np.ndarray, spins: np.ndarray) -> np.ndarray:
    """Unit thrust-moment axes x_i x n_i of each pair's spin +1 rotor (rows; R_mb columns, eq. 22)."""
    pairs = rotor_pairs(positions, axes, spins)
    if len(pairs) != 3:
        raise ValueError("principal torque axes need three opposite-spin rotor pairs")
    moments = np.cross(np.asarray(positions, float), np.asarray(axes, float))
    rows = np.array([moments[i] for i, _ in pairs])
    return rows / np.linalg.norm(rows, axis=1, keepdims=True)


def torque_axes_angle(positions: np.ndarray, axes: np.ndarray, spins: np.ndarray) -> float:
    """beta, rad: angle between principal torque axes of the cross-product part (Sec. II.C)."""
    return _mean_pairwise_angle(principal_torque_axes(positions, axes, spins))


def characteristic_force_axes(axes_or_airframe: Any, tol: float = 1e-6) -> np.ndarray:
    """(3, 3) rows n_x, n_y, n_z: the distinct rotor thrust directions (Sec. II.C, Fig. 4b).

    Accepts an Airframe (its ``axes``), an ``(m, 3)`` array of rotor axes or the
    three axes themselves. Rotors of a pair share a direction; exactly three
    distinct directions must remain, in order of first appearance.
    """
    axes = np.asarray(getattr(axes_or_airframe, "axes", axes_or_airframe), dtype=float)
    if axes.ndim != 2 or axes.shape[1] != 3 or not np.isfinite(axes).all():
        raise ValueError(f"rotor axes must be an (m, 3) array of finite numbers, got shape {axes.shape}")
    distinct: list[np.ndarray] = []
    for axis in axes:
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            raise ValueError("rotor axes: a zero-length axis")
        unit = axis / norm
        if not any(float(unit @ other) > 1.0 - tol for other in distinct):
            distinct.append(unit)
    if len(distinct) != 3:
        raise ValueError(f"rotor axes: expected 3 distinct thrust directions, got {len(distinct)}")
    return np.array(distinct)


def reference_plane_normal(axes_or_airframe: Any) -> np.ndarray:
    """Unit normal n_xyz of the vehicle reference plane, body axes (Sec. II.C).

    x = n_y x n_z, y = n_z x n_x, z = n_x x n_y (eq. 11); n_xyz = (x+y+z)/|x+y+z|
    (the unnumbered equation before eq. 13). The sign is taken so that n_xyz points
    where the rotors thrust (positive dot product with the sum of the rotor axes),
    which makes the result independent of the order of n_x, n_y, n_z. For the
    orthogonal paper airframe (eq. 12) it is (1, 1, 1)/sqrt(3).
    """
    n = characteristic_force_axes(axes_or_airframe)
    if abs(float(np.linalg.det(n))) < 1e-6:
        raise ValueError("rotor axes: the three thrust directions are coplanar (no full force control)")
    x, y, z = np.cross(n[1], n[2]), np.cross(n[2], n[0]), np.cross(n[0], n[1])  # eq. 11
    total = x + y + z
    normal = total / float(np.linalg.norm(total))
    thrust_sum = np.asarray(getattr(axes_or_airframe, "axes", axes_or_airframe), dtype=float).sum(axis=0)
    if float(normal @ thrust_sum) < 0.0:
        normal = -normal
    return normal


def disk_plane_angle(axes_or_airframe: Any) -> float:
    """phi = arccos(n_x . n_xyz) (eq. 13), rad; 54.7 deg for the orthogonal airframe."""
    n = characteristic_force_axes(axes_or_airframe)
    return float(np.arccos(np.clip(n[0] @ reference_plane_normal(axes_or_airframe), -1.0, 1.0)))


def _normal(normal: ArrayLike | None) -> np.ndarray:
    if normal is None:
        return np.ones(3) / np.sqrt(3.0)
    if hasattr(normal, "axes"):  # an Airframe
        return reference_plane_normal(normal)
    n = np.asarray(normal, dtype=float)
    norm = float(np.linalg.norm(n))
    if n.shape != (3,) or not np.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"normal must be a non-zero 3-vector, got {normal!r}")
    return n / norm


def tilt_rotation(normal: ArrayLike | None = None) -> Rotation:
    """R0: the minimal rotation taking the body vector ``normal`` (default (1,1,1)/sqrt 3) to +z."""
    n = _normal(normal)
    cross = np.cross(n, UP_ENU)
    sin_angle = float(np.linalg.norm(cross))
    cos_angle = float(n @ UP_ENU)
    if sin_angle < 1e-12:
        if cos_angle > 0.0:
            return Rotation.identity()
        return Rotation.from_rotvec([np.pi, 0.0, 0.0])  # n = -z: any half-turn about a horizontal axis
    return Rotation.from_rotvec(cross / sin_angle * np.arctan2(sin_angle, cos_angle))


def level_attitude(yaw: float = 0.0, normal: ArrayLike | None = None) -> np.ndarray:
    """Body->ENU quaternion (x,y,z,w) with the reference plane horizontal: R n_xyz = +z.

    R = Rz(yaw) R0, R0 = :func:`tilt_rotation` (``normal`` may be a vector or an Airframe).
    """
    return (Rotation.from_rotvec([0.0, 0.0, float(yaw)]) * tilt_rotation(normal)).as_quat()


def level_yaw(q_xyzw: ArrayLike, normal: ArrayLike | None = None) -> float:
    """Yaw of the level attitude nearest to ``q``: the inverse of :func:`level_attitude`.

    With M = R R0^T (the attitude with the tilt R0 taken out), this is the psi that
    maximises trace(Rz(psi)^T M), i.e. minimises the rotation angle between R and
    Rz(psi) R0; equivalently the twist of M about world z, 2 atan2(q_z, q_w) of M.
    ``level_yaw(level_attitude(psi)) == psi``. Undefined (returns 0) when the
    reference plane normal points straight down.
    """
    m = (Rotation.from_quat(q_xyzw) * tilt_rotation(normal).inv()).as_matrix()
    return wrap_angle(float(np.arctan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])))

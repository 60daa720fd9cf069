"""Lexicographic (hard-priority) bounded least squares: sequential strictly convex QPs (quadprog)."""
from __future__ import annotations

from typing import Sequence

import numpy as np
import quadprog

REGULARIZATION = 1e-9  # relative weight of |x - x_ref|^2 that makes each QP strictly convex
MULTIPLIER_TOL = 1e-7  # a bound with a larger multiplier is active at every optimum


def lexicographic_least_squares(
    levels: Sequence[tuple[np.ndarray, np.ndarray]],
    lower: np.ndarray,
    upper: np.ndarray,
    reference: np.ndarray,
    scale: np.ndarray | None = None,
) -> np.ndarray:
    """Minimise |A_1 x - b_1|^2, then |A_2 x - b_2|^2 among its minimisers, ... within bounds.

    The minimisers of a level are {x in box : A_k x = A_k x_k} (the image A_k x_k is unique),
    and every bound with a positive multiplier is active at all of them (saddle-point
    property). So after each level the search continues on x = x_k + N z, N an orthonormal
    basis of the null space of the kept rows and those active bounds: each level is one
    strictly convex QP in z with only the box as (inequality) constraints, z = 0 feasible,
    and a tiny pull towards ``reference``. quadprog (Goldfarb-Idnani) solves it.
    """
    n = lower.size
    scale = np.ones(n) if scale is None else scale
    lo, hi = lower / scale, upper / scale
    x = _snap(np.minimum(np.maximum(reference / scale, lo), hi), lo, hi)
    ref = x.copy()
    basis = np.eye(n)  # x = x_k + basis @ z
    movable = np.arange(n)  # variables the basis can still move (the others are determined)
    for level, (matrix, target) in enumerate(levels):
        dim = basis.shape[1]
        if dim == 0:
            break
        a_scaled = np.atleast_2d(matrix) * scale
        a_z = a_scaled @ basis
        flat = a_z.ravel()
        norm = float(np.sqrt(flat @ flat))  # Frobenius: only a normalisation
        if norm <= 1e-12 * max(1.0, float(np.abs(a_scaled).max())):
            continue  # this level cannot change any more
        a_z = a_z / norm
        residual = (np.atleast_1d(target) - a_scaled @ x) / norm
        rows = basis[movable]
        hessian = a_z.T @ a_z + _eye(dim, REGULARIZATION)
        linear = a_z.T @ residual - REGULARIZATION * (rows.T @ (x[movable] - ref[movable]))
        constraints = np.hstack([rows.T, -rows.T])  # lo <= x + N z <= hi
        bounds = np.minimum(np.concatenate([lo[movable] - x[movable], x[movable] - hi[movable]]), 0.0)
        try:
            z, _, _, _, multipliers, _ = quadprog.solve_qp(hessian, linear, constraints, bounds, 0)
        except ValueError:
            break
        x = _snap(np.minimum(np.maximum(x + basis @ z, lo), hi), lo, hi)
        if level == len(levels) - 1:
            break  # no later level needs the remaining freedom
        k = movable.size
        active = movable[(multipliers[:k] > MULTIPLIER_TOL) | (multipliers[k:] > MULTIPLIER_TOL)]
        fixed = np.vstack([a_z, basis[active]])  # directions that may no longer change
        _, singular, vt = np.linalg.svd(fixed, full_matrices=True)
        rank = int(np.count_nonzero(singular > 1e-10 * max(1.0, float(singular[0]))))
        basis = basis @ vt[rank:].T
        movable = np.flatnonzero(np.einsum("ij,ij->i", basis, basis) > 1e-20)
    return x * scale


_EYES: dict[tuple[int, float], np.ndarray] = {}


def _eye(dim: int, value: float) -> np.ndarray:
    """value * I, cached (read-only use)."""
    key = (dim, value)
    if key not in _EYES:
        _EYES[key] = value * np.eye(dim)
    return _EYES[key]


def _snap(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Put regularisation-sized offsets (< 1e-8 of the range) exactly on the bounds: sqrt(v^2)
    would magnify them into visible rotor speeds."""
    snap = 1e-8 * (hi - lo)
    return np.where(x - lo < snap, lo, np.where(hi - x < snap, hi, x))

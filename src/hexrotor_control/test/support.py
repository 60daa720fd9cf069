"""Shared test helpers for the core tests: hypothesis strategies and the shipped airframes.

(Importable as ``support`` from this directory's tests: pytest puts a test file's folder on
sys.path.)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from hexrotor_control.model.airframe import load_airframe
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

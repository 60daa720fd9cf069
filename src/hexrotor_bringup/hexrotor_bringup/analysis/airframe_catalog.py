"""The derived airframe files in ``config/airframes/`` and how they are rendered.

``scripts/generate_airframes.py`` writes them; a test checks the shipped files equal this
output, so every variant is reproducible from the geometry generators (geometry.py) and
the parameter choices argued in docs/paper-notes.md. The default ``paper_hexrotor.yaml``
is hand-written; the generator's orthogonal face-centred layout is tested equal to it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from hexrotor_control.model.geometry import (
    ORTHOGONAL_DISK_PLANE_ANGLE,
    RotorLayout,
    edge_centred_orthogonal,
    face_centred_type1,
)

# Sec. VIII mass properties and motor lag, shared by every variant.
MASS = 5.006  # kg
GRAVITY = 9.81  # m/s^2
INERTIA = np.array([[0.2, 0.05, 0.05], [0.05, 0.2, 0.05], [0.05, 0.05, 0.2]])  # kg m^2
MOTOR_TIME_CONSTANT = 0.1  # s
# Table 1 with the exponents restored (docs/paper-notes.md, "Table 1 exponents").
K1 = 5.0e-5  # N/(rad/s)^2
K2 = 1.0e-6  # N m/(rad/s)^2
SPEED_MAX = 900.0  # rad/s: one rotor 40.5 N, a pair 1.65 m g

# Table 2 corrected (docs/paper-notes.md, "Table 2 cannot hover"): the printed values read as
# per-(rad/s)^2 coefficients at the fixed rotor speed Omega = 1000 rad/s.
VP_FIXED_SPEED = 1000.0  # rad/s
VP_K_HAT = 6.40e-5 * VP_FIXED_SPEED**2  # 64 N/rad
VP_K_T = 1.74e-6 * VP_FIXED_SPEED**2  # 1.74 N m/rad^2
VP_K_0 = 0.04  # N m, residual drag at zero pitch (assumed; cancels pairwise, eq. 33-34)
VP_PITCH_MAX = 0.5  # rad: one rotor 32 N, a pair 1.30 m g


@dataclass(frozen=True)
class Field:
    key: str
    value: object
    comment: str = ""


@dataclass(frozen=True)
class AirframeFile:
    file_name: str
    header: tuple[str, ...]
    fields: tuple[Field, ...]


def _number(value: float) -> str:
    text = f"{round(float(value), 12) + 0.0:.12g}"  # 12 decimals: drops 1e-17 rounding noise
    return text if any(c in text for c in ".en") else text + ".0"


def _render_value(key: str, value: object, indent: int) -> list[str]:
    if isinstance(value, str):
        return [value]
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return [_number(float(array))]
    rows = array.reshape(-1, 3) if array.ndim == 2 or key in ("rotor_positions", "rotor_axes") else array[None]
    width = max(len(_number(v)) for v in array.reshape(-1))
    lines = []
    for r, row in enumerate(rows):
        cells = ", ".join(_number(v).rjust(width) for v in row)
        lines.append(("[" if r == 0 else " " * (indent + 1)) + cells + ("]" if r == len(rows) - 1 else ","))
    return lines


def render(airframe_file: AirframeFile) -> str:
    """The params-file text (``/**: ros__parameters: airframe: ...``) with unit comments."""
    lines = [f"# {line}".rstrip() for line in airframe_file.header]
    lines += ["/**:", "  ros__parameters:", "    airframe:"]
    for item in airframe_file.fields:
        prefix = f"      {item.key}: "
        value_lines = _render_value(item.key, item.value, len(prefix))
        if len(value_lines) > 1 and item.comment:  # multi-line lists: comment above
            lines.append(f"      # {item.comment}")
        for n, text in enumerate(value_lines):
            line = (prefix if n == 0 else "") + text
            if len(value_lines) == 1 and item.comment:
                line = f"{line}  # {item.comment}"
            lines.append(line)
    return "\n".join(lines) + "\n"


def _common_fields(name: str, kind: str, layout: RotorLayout, layout_comment: str) -> list[Field]:
    return [
        Field("name", name),
        Field("rotor_kind", kind, "fixed_pitch: thrust k1 v^2 >= 0 (eq. 35); variable_pitch: k_hat theta (eq. 16)"),
        Field("mass", MASS, "kg (Sec. VIII)"),
        Field("gravity", GRAVITY, "m/s^2"),
        Field("inertia", INERTIA, "J_b, body axes, row-major, kg m^2 (Sec. VIII)"),
        Field("rotor_positions", layout.positions, f"m, body axes, rows = rotors 1..6 ({layout_comment})"),
        Field("rotor_axes", layout.axes, "unit thrust axes n_i, body axes, rows = rotors 1..6"),
        Field("rotor_spins", layout.spins, "+1 anticlockwise about n_i; pairs (1,4) (2,5) (3,6) opposite"),
    ]


def _fixed_pitch_fields(k1: float, k2: float, speed_max: float, speed_comment: str) -> list[Field]:
    return [
        Field("thrust_coefficient", k1, "k1, N/(rad/s)^2 (eq. 35)"),
        Field("torque_coefficient", k2, "k2, N m/(rad/s)^2 (eq. 37)"),
        Field("command_min", np.zeros(6), "rad/s"),
        Field("command_max", np.full(6, speed_max), f"rad/s: {speed_comment}"),
        Field("safe_command", np.zeros(6), "rad/s, disarmed / failsafe"),
        Field("motor_time_constant", MOTOR_TIME_CONSTANT, "s (Sec. VIII)"),
        Field("rotor_inertia", 0.0, "kg m^2; the paper's simulation neglects it (eq. 51)"),
    ]


def _geometry_note(phi: float) -> str:
    return f"face-centred type I, disk-plane angle {np.degrees(phi):.4g} deg, a = 0.3 m"


def catalog() -> tuple[AirframeFile, ...]:
    """Every generated file of ``config/airframes/``."""
    paper = face_centred_type1(ORTHOGONAL_DISK_PLANE_ANGLE)
    paper_note = _geometry_note(ORTHOGONAL_DISK_PLANE_ANGLE)
    phi45 = np.radians(45.0)
    pair_max_vp = 2 * VP_K_HAT * VP_PITCH_MAX / (MASS * GRAVITY)
    return (
        AirframeFile(
            "paper_hexrotor_table1_as_printed.yaml",
            (
                "GENERATED by scripts/generate_airframes.py - edit the generator, not this file.",
                "The paper's vehicle with Table 1 exactly as printed: k1 = 5e-3, k2 = 1e-2.",
                "Hover at 53.2 rad/s, and k2 > k1 l against the text (k2 'negligible compared with",
                "k1 l'); kept for comparison only - docs/paper-notes.md, 'Table 1 exponents'.",
                "Speed limit scaled by sqrt(5e-5/5e-3) = 0.1 so a rotor's maximum thrust (40.5 N)",
                "equals the default airframe's.",
            ),
            tuple(
                _common_fields("paper_hexrotor_table1_as_printed", "fixed_pitch", paper, paper_note)
                + _fixed_pitch_fields(5.0e-3, 1.0e-2, 90.0, "a rotor 40.5 N, a pair 1.65 m g")
            ),
        ),
        AirframeFile(
            "paper_hexrotor_variable_pitch.yaml",
            (
                "GENERATED by scripts/generate_airframes.py - edit the generator, not this file.",
                "The paper's vehicle with constant-speed / variable-pitch rotors (Sec. III.A):",
                "thrust k_hat theta (eq. 16, bidirectional), reaction torque k0 + kT theta^2 (eq. 23).",
                "Table 2 as printed (k_hat = 6.40e-5 N/rad) cannot hover; read as per-(rad/s)^2",
                f"coefficients at Omega = {VP_FIXED_SPEED:g} rad/s: k_hat = {VP_K_HAT:g} N/rad, kT = {VP_K_T:g} N m/rad^2.",
                "docs/paper-notes.md, 'Table 2 cannot hover'.",
            ),
            tuple(
                _common_fields("paper_hexrotor_variable_pitch", "variable_pitch", paper, paper_note)
                + [
                    Field("thrust_coefficient", VP_K_HAT, "k_hat, N/rad (eq. 16)"),
                    Field("torque_coefficient", VP_K_T, "kT, N m/rad^2 (eq. 23)"),
                    Field("torque_offset", VP_K_0, "k0, N m (eq. 23), assumed; cancels in opposite-spin pairs"),
                    Field("fixed_speed", VP_FIXED_SPEED, "rad/s, every rotor"),
                    Field("command_min", np.full(6, -VP_PITCH_MAX), "rad, collective pitch"),
                    Field("command_max", np.full(6, VP_PITCH_MAX),
                          f"rad: a rotor {VP_K_HAT * VP_PITCH_MAX:g} N, a pair {pair_max_vp:.2f} m g"),
                    Field("safe_command", np.zeros(6), "rad: zero pitch, zero thrust"),
                    Field("motor_time_constant", MOTOR_TIME_CONSTANT, "s, pitch actuator lag (Sec. VIII motor lag)"),
                    Field("rotor_inertia", 0.0, "kg m^2; constant speed: no gyroscopic change (eq. 48)"),
                ]
            ),
        ),
        AirframeFile(
            "face_centred_phi45.yaml",
            (
                "GENERATED by scripts/generate_airframes.py - edit the generator, not this file.",
                "Face-centred type-I hexrotor with disk-plane angle phi = 45 deg (Sec. II.C, Fig. 5):",
                "alpha = beta = 75.5 deg; reference-plane normal n_xyz = (1,1,1)/sqrt 3 in body axes.",
                "Same arm, mass properties and rotors as paper_hexrotor.yaml.",
            ),
            tuple(
                _common_fields("face_centred_phi45", "fixed_pitch", face_centred_type1(phi45), _geometry_note(phi45))
                + _fixed_pitch_fields(K1, K2, SPEED_MAX, "a rotor 40.5 N")
            ),
        ),
        AirframeFile(
            "edge_centred_orthogonal.yaml",
            (
                "GENERATED by scripts/generate_airframes.py - edit the generator, not this file.",
                "Edge-centred orthogonal hexrotor (Fig. 3): hubs at edge midpoints of the cube [-a, a]^3,",
                "a = 0.3 m, pair axes along body x, y, z, pair thrust moments about z, y, x: force and",
                "torque axes both orthogonal (alpha = beta = 90 deg). Same rotors and mass as the default.",
            ),
            tuple(
                _common_fields("edge_centred_orthogonal", "fixed_pitch", edge_centred_orthogonal(), "edge-centred, a = 0.3 m")
                + _fixed_pitch_fields(K1, K2, SPEED_MAX, "a rotor 40.5 N, a pair 1.65 m g")
            ),
        ),
    )


def rendered_files(names: Sequence[str] | None = None) -> dict[str, str]:
    """``{file_name: text}`` for the catalog (or the named subset)."""
    files = {entry.file_name: render(entry) for entry in catalog()}
    return {k: v for k, v in files.items() if names is None or k in names}

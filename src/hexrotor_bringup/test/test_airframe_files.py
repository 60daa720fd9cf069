"""Shipped airframe files: reproducible from the generator, loadable, and bad files rejected
with a message naming the field."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from hexrotor_bringup.analysis.airframe_catalog import rendered_files
from hexrotor_control.model.airframe import AirframeError, load_airframe
from hexrotor_control.model.effectiveness import effectiveness_matrix, reaction_matrix
from hexrotor_control.model.geometry import REFERENCE_NORMAL, face_centred_type1

AIRFRAMES = Path(__file__).resolve().parents[3] / "config" / "airframes"


@pytest.mark.parametrize("name", sorted(rendered_files()))
def test_shipped_file_equals_generator_output(name: str) -> None:
    assert (AIRFRAMES / name).read_text() == rendered_files()[name], "run scripts/generate_airframes.py"


@pytest.mark.parametrize("path", sorted(AIRFRAMES.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_airframe_loads_with_full_rank(path: Path) -> None:
    airframe = load_airframe(path)
    assert airframe.name == path.stem
    assert np.linalg.matrix_rank(effectiveness_matrix(airframe)) == 6


def test_table1_as_printed_hovers_at_53_rad_s_with_k2_above_k1_l() -> None:
    airframe = load_airframe(AIRFRAMES / "paper_hexrotor_table1_as_printed.yaml")
    wrench = np.r_[airframe.weight * REFERENCE_NORMAL, np.zeros(3)]
    speeds = np.sqrt(np.linalg.solve(effectiveness_matrix(airframe), wrench))
    np.testing.assert_allclose(speeds, 53.2475, atol=1e-3)
    assert airframe.torque_coefficient > airframe.thrust_coefficient * np.sqrt(2.0) * 0.3  # k2 > k1 l


def test_table2_as_printed_cannot_hover_and_the_corrected_values_can() -> None:
    airframe = load_airframe(AIRFRAMES / "paper_hexrotor_variable_pitch.yaml")
    weight = airframe.weight
    # as printed: k_hat = 6.40e-5 N/rad -> one pair at even pi/2 rad of pitch makes 2e-4 N
    assert 2 * 6.40e-5 * (np.pi / 2) < 1e-3 * weight
    # corrected: one pair alone carries the weight, with margin, inside the pitch limits
    pair_max = 2 * airframe.thrust_coefficient * airframe.command_max[0]
    assert pair_max >= 1.25 * weight
    assert np.all(airframe.command_min == -airframe.command_max)  # bidirectional, +-theta_max
    assert airframe.rotor_kind == "variable_pitch" and airframe.fixed_speed > 0
    # reaction torques stay small against the thrust moments (k_T << k_hat l, as k2 << k1 l)
    assert airframe.torque_coefficient < 0.2 * airframe.thrust_coefficient * np.sqrt(2.0) * 0.3
    assert np.any(reaction_matrix(airframe) != 0.0)


def test_variants_share_the_paper_mass_properties() -> None:
    reference = load_airframe(AIRFRAMES / "paper_hexrotor.yaml")
    for name in rendered_files():
        airframe = load_airframe(AIRFRAMES / name)
        assert airframe.mass == reference.mass
        np.testing.assert_array_equal(airframe.inertia, reference.inertia)
        assert airframe.motor_time_constant == reference.motor_time_constant


def test_phi45_file_is_the_generated_layout() -> None:
    airframe = load_airframe(AIRFRAMES / "face_centred_phi45.yaml")
    layout = face_centred_type1(np.radians(45.0))
    np.testing.assert_allclose(airframe.axes, layout.axes, atol=1e-11)
    np.testing.assert_allclose(airframe.positions, layout.positions, atol=1e-11)


# ------------------------------------------------------------------------- rejection


def _write_modified(tmp_path: Path, **changes: object) -> Path:
    document = yaml.safe_load((AIRFRAMES / "paper_hexrotor.yaml").read_text())
    fields = document["/**"]["ros__parameters"]["airframe"]
    for key, value in changes.items():
        if value is None:
            fields.pop(key)
        else:
            fields[key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


PAPER_AXES = [0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]

BAD_FILES = {
    "positions_too_short": ({"rotor_positions": [0.3] * 15}, "airframe.rotor_positions", "expected 18"),
    "axes_too_long": ({"rotor_axes": PAPER_AXES + [1.0, 0.0, 0.0]}, "airframe.rotor_axes", "expected 18"),
    "non_unit_axis": ({"rotor_axes": [0.0, 2.0] + PAPER_AXES[2:]}, "airframe.rotor_axes", "rotor 1"),
    "singular_all_axes_up": ({"rotor_axes": [0.0, 0.0, 1.0] * 6}, "airframe.rotor_axes", "singular"),
    "negative_mass": ({"mass": -5.0}, "airframe.mass", "positive"),
    "missing_mass": ({"mass": None}, "airframe.mass", "missing"),
    "bad_spin": ({"rotor_spins": [1.0, -1.0, 2.0, -1.0, 1.0, -1.0]}, "airframe.rotor_spins", "+1 or -1"),
    "too_few_rotors": ({"rotor_spins": [1.0, -1.0, 1.0, -1.0, 1.0]}, "airframe.rotor_spins", "at least 6"),
    "bad_kind": ({"rotor_kind": "jet"}, "airframe.rotor_kind", "fixed_pitch"),
    "asymmetric_inertia": ({"inertia": [0.2, 0.1, 0.05, 0.05, 0.2, 0.05, 0.05, 0.05, 0.2]}, "airframe.inertia", "symmetric"),
    "min_above_max": ({"command_min": [1000.0] * 6}, "airframe.command_min", "below"),
    "negative_speed": ({"command_min": [-10.0] * 6}, "airframe.command_min", "negative"),
    "wrong_limit_length": ({"command_max": [900.0] * 5}, "airframe.command_max", "expected 6"),
    "safe_outside_limits": ({"safe_command": [950.0] * 6}, "airframe.safe_command", "within"),
    "zero_thrust_coefficient": ({"thrust_coefficient": 0.0}, "airframe.thrust_coefficient", "positive"),
    "text_thrust_coefficient": ({"thrust_coefficient": "big"}, "airframe.thrust_coefficient", "number"),
    "negative_time_constant": ({"motor_time_constant": -0.1}, "airframe.motor_time_constant", "negative"),
    "negative_gravity": ({"gravity": -9.81}, "airframe.gravity", "positive"),
    "nan_position": ({"rotor_positions": [float("nan")] + [0.3] * 17}, "airframe.rotor_positions", "NaN"),
    "variable_pitch_without_speed": ({"rotor_kind": "variable_pitch"}, "airframe.fixed_speed", "missing"),
    "variable_pitch_zero_speed": ({"rotor_kind": "variable_pitch", "fixed_speed": 0.0}, "airframe.fixed_speed",
                                  "positive"),
    # No default airframe is layered under a file: a missing required field is an error.
    "missing_motor_time_constant": ({"motor_time_constant": None}, "airframe.motor_time_constant", "missing"),
    "missing_command_max": ({"command_max": None}, "airframe.command_max", "missing"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_airframe_file_is_rejected_naming_the_field(case: str, tmp_path: Path) -> None:
    changes, field, phrase = BAD_FILES[case]
    path = _write_modified(tmp_path, **changes)
    with pytest.raises(AirframeError) as error:
        load_airframe(path)
    message = str(error.value)
    assert field in message and phrase in message
    assert str(path) in message


def test_planar_layout_is_rejected_as_singular(tmp_path: Path) -> None:
    layout = face_centred_type1(0.0)  # phi = 0: every rotor along n_xyz, a planar hexrotor
    path = _write_modified(
        tmp_path, rotor_positions=layout.positions.ravel().tolist(), rotor_axes=layout.axes.ravel().tolist()
    )
    with pytest.raises(AirframeError, match=r"airframe\.rotor_axes: .*singular \(rank [0-5] < 6\)"):
        load_airframe(path)

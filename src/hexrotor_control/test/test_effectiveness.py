"""The forward model against the paper's closed forms (eq. 8-9, 14-15, 24-29, 39-43, 49).

Sign conventions (docs/paper-notes.md): spins sigma = (+1, -1, +1, -1, +1, -1), reaction torque on the
body -sigma_i tau_i n_i; l = sqrt(2) a (distance of a rotor from its pair's thrust-axis line).
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hexrotor_control.model.airframe import Airframe, load_airframe
from hexrotor_control.model.effectiveness import (
    body_wrench,
    constant_wrench,
    effectiveness_matrix,
    reaction_matrix,
    rotor_momentum_map,
)
from hexrotor_control.model.geometry import (
    ORTHOGONAL_DISK_PLANE_ANGLE,
    REFERENCE_NORMAL,
    disk_plane_angle,
    edge_centred_orthogonal,
    face_centred_type1,
    force_axes_angle,
    principal_torque_axes,
    reference_plane_normal,
    torque_axes_angle,
)

AIRFRAMES = Path(__file__).resolve().parents[3] / "config" / "airframes"
A = 0.3  # arm a, m (eq. 6)
L = np.sqrt(2.0) * A  # l of eq. 19-43




def alpha_closed_form(phi: float) -> float:
    """eq. 14: alpha = arccos(-1/2 sin^2 phi + cos^2 phi)."""
    return float(np.arccos(-0.5 * np.sin(phi) ** 2 + np.cos(phi) ** 2))


def beta_closed_form(phi: float) -> float:
    """eq. 15: beta = pi - arccos(1/2 cos^2 phi - sin^2 phi)."""
    return float(np.pi - np.arccos(0.5 * np.cos(phi) ** 2 - np.sin(phi) ** 2))

@pytest.fixture(scope="module")
def fixed_pitch() -> Airframe:
    return load_airframe(AIRFRAMES / "paper_hexrotor.yaml")


@pytest.fixture(scope="module")
def variable_pitch() -> Airframe:
    return load_airframe(AIRFRAMES / "paper_hexrotor_variable_pitch.yaml")


PERM = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1]], dtype=float)  # eq. 27 / 40 pattern
Q_PATTERN = np.array([[1, 0, 1], [0, -1, 1], [1, -1, 0]], dtype=float)  # eq. 28 / 41
S_PATTERN = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, -1]], dtype=float)  # eq. 29 / 42


def paper_blocks(k_force: float, k_torque: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P, Q, S of eq. 27-29 (or P-bar, Q-bar, S-bar of eq. 40-42) with l = sqrt(2) a."""
    return k_force * PERM, k_force * L / np.sqrt(2.0) * Q_PATTERN, k_torque * S_PATTERN


def test_fixed_pitch_effectiveness_equals_eq39_to_42(fixed_pitch: Airframe) -> None:
    p, q, s = paper_blocks(fixed_pitch.thrust_coefficient, fixed_pitch.torque_coefficient)
    expected = np.block([[p, p], [q + s, -(q + s)]])  # eq. 39
    np.testing.assert_allclose(effectiveness_matrix(fixed_pitch), expected, atol=1e-15)


def test_as_printed_table1_effectiveness_also_equals_eq39() -> None:
    airframe = load_airframe(AIRFRAMES / "paper_hexrotor_table1_as_printed.yaml")
    p, q, s = paper_blocks(5e-3, 1e-2)
    np.testing.assert_allclose(effectiveness_matrix(airframe), np.block([[p, p], [q + s, -(q + s)]]), atol=1e-15)


def test_variable_pitch_linear_part_equals_eq26_to_28(variable_pitch: Airframe) -> None:
    p, q, _ = paper_blocks(variable_pitch.thrust_coefficient, variable_pitch.torque_coefficient)
    np.testing.assert_allclose(effectiveness_matrix(variable_pitch), np.block([[p, p], [q, -q]]), atol=1e-13)


def test_variable_pitch_theta_squared_part_equals_eq29(variable_pitch: Airframe) -> None:
    _, _, s = paper_blocks(variable_pitch.thrust_coefficient, variable_pitch.torque_coefficient)
    zero = np.zeros((3, 3))
    np.testing.assert_allclose(reaction_matrix(variable_pitch), np.block([[zero, zero], [s, -s]]), atol=1e-15)


def test_variable_pitch_k0_cancels_in_opposite_spin_pairs(variable_pitch: Airframe) -> None:
    assert variable_pitch.torque_offset > 0.0
    np.testing.assert_allclose(constant_wrench(variable_pitch), np.zeros(6), atol=1e-15)
    same_spins = replace(variable_pitch, spins=np.ones(6))  # no pairing: k0 no longer cancels
    assert np.linalg.norm(constant_wrench(same_spins)[3:]) > 0.0


def test_reaction_torque_eq24_is_signed_by_spin(variable_pitch: Airframe) -> None:
    theta = np.array([0.1, -0.2, 0.3, 0.05, 0.25, -0.15])
    k_t = variable_pitch.torque_coefficient
    expected = k_t * np.array([theta[1] ** 2 - theta[4] ** 2, theta[3] ** 2 - theta[0] ** 2, theta[5] ** 2 - theta[2] ** 2])
    np.testing.assert_allclose((reaction_matrix(variable_pitch) @ theta**2)[3:], expected, atol=1e-15)


def test_eq8_and_eq9_with_signed_reaction_torque(fixed_pitch: Airframe) -> None:
    speeds = np.array([500.0, 520.0, 540.0, 560.0, 580.0, 600.0])
    f = fixed_pitch.thrust_coefficient * speeds**2  # eq. 35
    tau = fixed_pitch.torque_coefficient * speeds**2 * fixed_pitch.spins  # signed, eq. 37
    force = [f[1] + f[4], f[0] + f[3], f[2] + f[5]]  # eq. 8
    torque = [  # eq. 9 with tau_i -> sigma_i tau_i
        -tau[1] - tau[4] + A * (f[0] - f[3] + f[2] - f[5]),
        -tau[0] - tau[3] + A * (f[4] - f[1] + f[2] - f[5]),
        -tau[2] - tau[5] + A * (f[0] - f[3] + f[4] - f[1]),
    ]
    np.testing.assert_allclose(body_wrench(fixed_pitch, speeds), np.r_[force, torque], rtol=1e-12)


def test_eq43_block_inverse_equals_the_matrix_inverse(fixed_pitch: Airframe) -> None:
    p, q, s = paper_blocks(fixed_pitch.thrust_coefficient, fixed_pitch.torque_coefficient)
    half = 0.5 * np.block([[np.eye(3), np.eye(3)], [np.eye(3), -np.eye(3)]])
    eq43 = half @ np.block([[np.linalg.inv(p), np.zeros((3, 3))], [np.zeros((3, 3)), np.linalg.inv(q + s)]])
    np.testing.assert_allclose(eq43, np.linalg.inv(effectiveness_matrix(fixed_pitch)), rtol=1e-10, atol=1e-9)


def test_level_hover_is_532_rad_s_on_every_rotor(fixed_pitch: Airframe) -> None:
    wrench = np.r_[fixed_pitch.weight * REFERENCE_NORMAL, np.zeros(3)]
    speeds = np.sqrt(np.linalg.solve(effectiveness_matrix(fixed_pitch), wrench))  # eq. 43
    np.testing.assert_allclose(speeds, 532.475, atol=1e-3)


@pytest.mark.parametrize("k2_over_c", [0.0, 0.3, 1.0, 1.9, 2.5, 6.67])
def test_det_of_q_plus_s_below_eq43(k2_over_c: float) -> None:
    k1 = 5e-5
    c = k1 * L / np.sqrt(2.0)
    k2 = k2_over_c * c
    _, q, s = paper_blocks(k1, k2)
    printed = (k1 * L) ** 3 / np.sqrt(2.0) + k2 * (3.0 * (k1 * L) ** 2 / 2.0 - k2**2)
    assert np.linalg.det(q + s) == pytest.approx(printed, rel=1e-9, abs=1e-30)


def test_q_plus_s_singular_exactly_at_k2_equal_sqrt2_k1_l() -> None:
    """The printed sufficient condition k2 < sqrt(3/2) k1 l is conservative: det = 0 at sqrt 2 k1 l."""
    k1 = 5e-5
    _, q, s = paper_blocks(k1, np.sqrt(2.0) * k1 * L)
    assert abs(np.linalg.det(q + s)) < 1e-12 * (k1 * L) ** 3
    _, q, s = paper_blocks(k1, np.sqrt(1.5) * k1 * L)
    assert np.linalg.det(q + s) > 0.1 * (k1 * L) ** 3


def test_rotor_angular_momentum_matches_eq49() -> None:
    airframe = replace(load_airframe(AIRFRAMES / "paper_hexrotor.yaml"), rotor_inertia=2e-4)
    v = np.array([500.0, 510.0, 520.0, 530.0, 540.0, 550.0])
    expected = 2e-4 * np.array([v[4] - v[1], v[0] - v[3], v[2] - v[5]])  # eq. 49
    np.testing.assert_allclose(rotor_momentum_map(airframe) @ v, expected, rtol=1e-12)


# ------------------------------------------------------------- Sec. II.C, generated geometry


def test_generator_at_orthogonal_angle_is_eq6_and_eq7(fixed_pitch: Airframe) -> None:
    layout = face_centred_type1(ORTHOGONAL_DISK_PLANE_ANGLE)
    np.testing.assert_allclose(layout.positions, fixed_pitch.positions, atol=1e-12)
    np.testing.assert_allclose(layout.axes, fixed_pitch.axes, atol=1e-12)
    np.testing.assert_array_equal(layout.spins, fixed_pitch.spins)


@pytest.mark.parametrize("phi_deg", [15.0, 30.0, 45.0, 54.7356103172, 60.0, 75.0])
def test_alpha_and_beta_of_generated_layouts_follow_eq14_and_eq15(phi_deg: float) -> None:
    phi = np.radians(phi_deg)
    layout = face_centred_type1(phi)
    assert disk_plane_angle(layout.axes) == pytest.approx(phi, abs=1e-12)  # eq. 13
    np.testing.assert_allclose(reference_plane_normal(layout.axes), REFERENCE_NORMAL, atol=1e-12)
    assert force_axes_angle(layout.axes) == pytest.approx(alpha_closed_form(phi), abs=1e-12)  # eq. 14
    assert torque_axes_angle(layout.positions, layout.axes, layout.spins) == pytest.approx(beta_closed_form(phi), abs=1e-12)


def test_phi_45_deg_gives_alpha_equal_beta_75_5_deg() -> None:
    airframe = load_airframe(AIRFRAMES / "face_centred_phi45.yaml")
    assert np.degrees(force_axes_angle(airframe.axes)) == pytest.approx(75.5, abs=0.05)
    assert np.degrees(torque_axes_angle(airframe.positions, airframe.axes, airframe.spins)) == pytest.approx(75.5, abs=0.05)


def test_orthogonal_force_axes_at_phi_54_7_deg_with_beta_60_deg(fixed_pitch: Airframe) -> None:
    assert np.degrees(disk_plane_angle(fixed_pitch.axes)) == pytest.approx(54.7, abs=0.05)
    assert np.degrees(force_axes_angle(fixed_pitch.axes)) == pytest.approx(90.0, abs=1e-9)
    assert np.degrees(torque_axes_angle(fixed_pitch.positions, fixed_pitch.axes, fixed_pitch.spins)) == pytest.approx(60.0, abs=1e-9)


def test_principal_torque_axes_are_the_columns_of_r_mb_eq22(fixed_pitch: Airframe) -> None:
    r_mb = np.array([[1, 0, 1], [1, 1, 0], [0, 1, 1]]) / np.sqrt(2.0)  # columns x_m, y_m, z_m
    axes = principal_torque_axes(fixed_pitch.positions, fixed_pitch.axes, fixed_pitch.spins)
    # pair (1,4) -> z_m, (2,5) -> y_m via rotor 5, (3,6) -> x_m (eq. 19-21)
    np.testing.assert_allclose(axes, r_mb.T[[2, 1, 0]], atol=1e-12)


@pytest.mark.parametrize("phi_deg", [30.0, 45.0, 54.7356103172, 70.0])
def test_sum_of_rotor_thrusts_over_net_force_is_one_over_cos_phi(phi_deg: float, fixed_pitch: Airframe) -> None:
    """Sec. II.D: a force along n_xyz costs sum|f_i| = F / cos(phi) (1.7 for the orthogonal layout)."""
    phi = np.radians(phi_deg)
    layout = face_centred_type1(phi)
    airframe = replace(fixed_pitch, positions=layout.positions, axes=layout.axes, spins=layout.spins)
    wrench = np.r_[airframe.weight * reference_plane_normal(layout.axes), np.zeros(3)]
    u = np.linalg.solve(effectiveness_matrix(airframe), wrench)  # eq. 43
    thrusts = airframe.thrust_coefficient * u
    ratio = np.sum(np.abs(thrusts)) / airframe.weight
    assert ratio == pytest.approx(1.0 / np.cos(phi), rel=1e-9)
    if phi_deg > 54.0 and phi_deg < 55.0:
        assert ratio == pytest.approx(1.7, abs=0.05)


def test_edge_centred_layout_has_orthogonal_force_and_torque_axes() -> None:
    layout = edge_centred_orthogonal()
    assert np.degrees(force_axes_angle(layout.axes)) == pytest.approx(90.0, abs=1e-9)
    assert np.degrees(torque_axes_angle(layout.positions, layout.axes, layout.spins)) == pytest.approx(90.0, abs=1e-9)
    # hubs at edge midpoints of the cube [-a, a]^3: two coordinates +-a, one zero
    assert np.all(np.sort(np.abs(layout.positions), axis=1) == np.array([0.0, A, A]))
    airframe = load_airframe(AIRFRAMES / "edge_centred_orthogonal.yaml")
    assert np.linalg.matrix_rank(effectiveness_matrix(airframe)) == 6
    np.testing.assert_allclose(airframe.positions, layout.positions, atol=1e-12)

"""Attainable set: max force per direction (LP / bisection) and hover feasibility over SO(3)."""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_bringup.analysis.attainable import hover_feasible, hover_feasible_fraction, max_force, max_force_world
from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import REFERENCE_NORMAL, level_attitude
from hexrotor_control.model.params import airframe_path
from scipy.spatial.transform import Rotation

FIXED = load_airframe(airframe_path("paper_hexrotor"))
VARIABLE = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
PHI45 = load_airframe(airframe_path("face_centred_phi45"))

PAIR_MAX = 2 * FIXED.thrust_coefficient * 900.0**2  # one pair at full speed, N


def test_level_rotation_puts_n_xyz_up() -> None:
    np.testing.assert_allclose(Rotation.from_quat(level_attitude(0.3, FIXED)).apply(REFERENCE_NORMAL), [0.0, 0.0, 1.0],
                               atol=1e-12)


def test_max_force_along_n_xyz_is_three_pairs_at_full_speed() -> None:
    assert max_force(FIXED, REFERENCE_NORMAL) == pytest.approx(3 * PAIR_MAX / np.sqrt(3.0), rel=1e-7)
    assert max_force(FIXED, [0.0, 1.0, 0.0]) == pytest.approx(PAIR_MAX, rel=1e-7)  # rotors 1 and 4
    assert max_force(FIXED, -REFERENCE_NORMAL) == 0.0  # one-directional thrust


def test_level_hover_margins_in_world_directions() -> None:
    up, down = max_force_world(FIXED, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    assert up == pytest.approx(3 * PAIR_MAX / np.sqrt(3.0) - FIXED.weight, rel=1e-7)
    assert down == pytest.approx(FIXED.weight, rel=1e-7)  # at most: all rotors stopped
    lateral = max_force_world(FIXED, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    assert np.all(lateral > 0.5 * FIXED.weight)
    # without the weight to lean on, one-directional rotors make no purely horizontal force
    np.testing.assert_allclose(max_force_world(FIXED, [[1.0, 0.0, 0.0]], hover=False), 0.0, atol=1e-9)


@pytest.mark.parametrize("airframe", [FIXED, VARIABLE, PHI45], ids=lambda a: a.name)
def test_max_force_is_the_allocation_boundary(airframe) -> None:
    direction = np.array([0.3, 0.9, 0.2])
    direction /= np.linalg.norm(direction)
    base = airframe.weight * REFERENCE_NORMAL
    s = max_force(airframe, direction, base_force=base)
    inside = Allocator(airframe).allocate(np.r_[base + 0.999 * s * direction, np.zeros(3)])
    outside = Allocator(airframe).allocate(np.r_[base + 1.001 * s * direction, np.zeros(3)])
    assert inside.feasible and not outside.feasible


def test_hover_fraction_of_the_paper_airframe_is_one_octant() -> None:
    """Hover needs every pair thrust W up_j >= 0: up in the positive octant, 1/8 of SO(3)."""
    fraction = hover_feasible_fraction(FIXED)  # 2000 samples, seed 0
    assert abs(fraction - 0.125) < 4 * np.sqrt(0.125 * 0.875 / 2000)
    assert hover_feasible_fraction(FIXED) == fraction  # seeded: deterministic


def test_hover_fraction_bidirectional_rotors_hover_at_every_attitude() -> None:
    assert hover_feasible_fraction(VARIABLE, samples=300) == 1.0


def test_flatter_layout_hovers_at_fewer_attitudes() -> None:
    assert hover_feasible_fraction(PHI45) < hover_feasible_fraction(FIXED)


def test_hover_feasible_level_and_upside_down() -> None:
    assert hover_feasible(FIXED, REFERENCE_NORMAL)
    assert not hover_feasible(FIXED, -REFERENCE_NORMAL)
    assert hover_feasible(VARIABLE, -REFERENCE_NORMAL)


def test_one_failed_rotor_cannot_hold_an_exact_hover() -> None:
    """Five rotors span a 5-dimensional wrench set: exact hover with zero torque is measure zero."""
    assert hover_feasible_fraction(FIXED, samples=100, failed=(0,)) == 0.0

"""frames.py: ENU/NED, scalar order, Hamilton product, reference plane, level attitude."""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_control.model import frames, geometry
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.params import default_airframe_path
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from support import unit_quaternions

SETTINGS = settings(deadline=None, derandomize=True, max_examples=60)
finite = st.floats(-10.0, 10.0, allow_nan=False)
vectors = st.tuples(finite, finite, finite).map(np.array)
angles = st.floats(-np.pi, np.pi, allow_nan=False)


def same_rotation(p: np.ndarray, q: np.ndarray, tol: float = 1e-9) -> bool:
    return abs(abs(float(np.dot(p, q))) - 1.0) < tol


# ---------------------------------------------------------------- vectors
def test_ned_enu_axes() -> None:
    np.testing.assert_allclose(frames.ned_to_enu([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])  # north
    np.testing.assert_allclose(frames.ned_to_enu([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0])  # east
    np.testing.assert_allclose(frames.ned_to_enu([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0])  # down
    assert np.isclose(np.linalg.det(frames.NED_TO_ENU), 1.0)


def test_gravity_eq52_converted() -> None:
    # eq. 52: gravity force (0, 0, +m g) in the z-down Earth frame
    np.testing.assert_allclose(frames.gravity_enu(9.81), frames.ned_to_enu([0.0, 0.0, 9.81]))


@SETTINGS
@given(vectors)
def test_vector_round_trips(v: np.ndarray) -> None:
    np.testing.assert_allclose(frames.enu_to_ned(frames.ned_to_enu(v)), v)
    np.testing.assert_allclose(frames.frd_to_flu(frames.flu_to_frd(v)), v)


def test_vectors_batch() -> None:
    batch = np.arange(12.0).reshape(4, 3)
    np.testing.assert_allclose(frames.ned_to_enu(batch)[2], frames.ned_to_enu(batch[2]))


# ---------------------------------------------------------------- quaternions
def test_scalar_order() -> None:
    np.testing.assert_array_equal(frames.scalar_first_to_xyzw([1.0, 2.0, 3.0, 4.0]), [2.0, 3.0, 4.0, 1.0])
    np.testing.assert_array_equal(frames.xyzw_to_scalar_first([2.0, 3.0, 4.0, 1.0]), [1.0, 2.0, 3.0, 4.0])


@SETTINGS
@given(unit_quaternions(), unit_quaternions(), vectors)
def test_hamilton_product_matches_scipy_composition(p: np.ndarray, q: np.ndarray, v: np.ndarray) -> None:
    pq = frames.quat_multiply(p, q)
    expected = (Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat()
    assert same_rotation(pq, expected)
    np.testing.assert_allclose(Rotation.from_quat(pq).apply(v), Rotation.from_quat(p).apply(Rotation.from_quat(q).apply(v)), atol=1e-9)


@SETTINGS
@given(unit_quaternions(), vectors)
def test_eq60_conjugation_rotates_body_to_world(q: np.ndarray, n: np.ndarray) -> None:
    # eq. 60: q o (delta, n) o q* = (delta, R n), R body -> world
    pure = np.append(n, 0.7)
    out = frames.quat_multiply(frames.quat_multiply(q, pure), frames.quat_conjugate(q))
    np.testing.assert_allclose(out[:3], Rotation.from_quat(q).apply(n), atol=1e-9)
    assert np.isclose(out[3], 0.7)


def test_unit_checks() -> None:
    np.testing.assert_allclose(frames.normalize_quaternion([0.0, 0.0, 0.0, 1.0005]), [0, 0, 0, 1])
    for bad in ([0.0, 0.0, 0.0, 0.0], [np.inf, 0, 0, 1], [0.0, 0.0, 0.0, 2.0]):
        with pytest.raises(ValueError):
            frames.normalize_quaternion(bad)
    np.testing.assert_allclose(frames.canonical_quaternion([0.0, 0.0, 0.6, -0.8]), [0.0, 0.0, -0.6, 0.8])


# ---------------------------------------------------------------- attitudes
@SETTINGS
@given(unit_quaternions(), vectors)
def test_attitude_conversion_consistent_with_vectors(q_ned: np.ndarray, v_body: np.ndarray) -> None:
    q_enu = frames.attitude_ned_to_enu(q_ned)
    world_ned = Rotation.from_quat(q_ned).apply(v_body)
    np.testing.assert_allclose(Rotation.from_quat(q_enu).apply(v_body), frames.ned_to_enu(world_ned), atol=1e-9)
    assert same_rotation(frames.attitude_enu_to_ned(q_enu), q_ned)


@SETTINGS
@given(unit_quaternions(), vectors)
def test_attitude_conversion_with_body_frd(q_ned_frd: np.ndarray, v_flu: np.ndarray) -> None:
    q_enu_flu = frames.attitude_ned_to_enu(q_ned_frd, body_frd_to_flu=True)
    world_ned = Rotation.from_quat(q_ned_frd).apply(frames.flu_to_frd(v_flu))
    np.testing.assert_allclose(Rotation.from_quat(q_enu_flu).apply(v_flu), frames.ned_to_enu(world_ned), atol=1e-9)
    assert same_rotation(frames.attitude_enu_to_ned(q_enu_flu, body_flu_to_frd=True), q_ned_frd)


@SETTINGS
@given(unit_quaternions())
def test_paper_attitude_round_trip(q_enu: np.ndarray) -> None:
    paper = frames.ros_to_paper_attitude(q_enu)
    assert same_rotation(frames.paper_to_ros_attitude(paper), q_enu)


def test_paper_identity_is_flipped_in_enu() -> None:
    # the paper's q = (1, 0, 0, 0): body axes = NED axes; in ENU that is the NED->ENU rotation
    q = frames.paper_to_ros_attitude([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), frames.NED_TO_ENU, atol=1e-12)


# ---------------------------------------------------------------- reference plane
def test_reference_plane_normal_paper_airframe() -> None:
    airframe = load_airframe(default_airframe_path())
    np.testing.assert_allclose(geometry.reference_plane_normal(airframe), np.ones(3) / np.sqrt(3.0))
    np.testing.assert_allclose(geometry.reference_plane_normal(airframe.axes), np.ones(3) / np.sqrt(3.0))
    # eq. 13 / Fig. 5: disk plane angle 54.7 deg for the orthogonal case
    assert np.isclose(np.degrees(geometry.disk_plane_angle(airframe)), 54.7356, atol=1e-3)


@pytest.mark.parametrize("order", [(0, 1, 2), (1, 0, 2), (2, 1, 0)])
def test_reference_plane_normal_order_independent(order: tuple[int, int, int]) -> None:
    axes = np.eye(3)[list(order)]
    np.testing.assert_allclose(geometry.reference_plane_normal(axes), np.ones(3) / np.sqrt(3.0))


@pytest.mark.parametrize("phi_deg", [30.0, 45.0, 54.7356103, 70.0])
def test_nonorthogonal_axes_eq13_eq14(phi_deg: float) -> None:
    # three axes equispaced about a symmetry axis s, each at phi from it
    phi = np.radians(phi_deg)
    s = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
    base = Rotation.align_vectors([s], [[0.0, 0.0, 1.0]])[0]
    axes = np.array(
        [base.apply([np.sin(phi) * np.cos(a), np.sin(phi) * np.sin(a), np.cos(phi)]) for a in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    )
    np.testing.assert_allclose(geometry.reference_plane_normal(np.vstack([axes, axes])), s, atol=1e-9)
    assert np.isclose(geometry.disk_plane_angle(axes), phi)
    alpha = np.arccos(axes[0] @ axes[1])
    assert np.isclose(alpha, np.arccos(-0.5 * np.sin(phi) ** 2 + np.cos(phi) ** 2))  # eq. 14


def test_reference_plane_rejects_bad_axes() -> None:
    with pytest.raises(ValueError):
        geometry.reference_plane_normal(np.eye(3)[:2])
    with pytest.raises(ValueError):
        geometry.reference_plane_normal(np.array([[1.0, 0, 0], [0, 1.0, 0], [np.sqrt(0.5), np.sqrt(0.5), 0]]))


# ---------------------------------------------------------------- level attitude
@SETTINGS
@given(angles)
def test_level_attitude_puts_normal_up(yaw: float) -> None:
    q = geometry.level_attitude(yaw)
    n = np.ones(3) / np.sqrt(3.0)
    np.testing.assert_allclose(Rotation.from_quat(q).apply(n), [0.0, 0.0, 1.0], atol=1e-12)
    assert np.isclose(frames.wrap_angle(geometry.level_yaw(q) - yaw), 0.0, atol=1e-9)


def test_level_attitude_zero_yaw_is_minimal_tilt() -> None:
    q = geometry.level_attitude(0.0)
    assert np.isclose(Rotation.from_quat(q).magnitude(), np.arccos(1.0 / np.sqrt(3.0)))
    # the minimal rotation has no component along n or z: its axis is n x z
    axis = Rotation.from_quat(q).as_rotvec()
    assert abs(axis @ np.ones(3)) < 1e-12 and abs(axis[2]) < 1e-12


@SETTINGS
@given(angles, st.tuples(finite, finite, finite).map(np.array))
def test_level_attitude_custom_normal(yaw: float, normal: np.ndarray) -> None:
    if np.linalg.norm(normal) < 1e-2:
        return
    q = geometry.level_attitude(yaw, normal)
    np.testing.assert_allclose(Rotation.from_quat(q).apply(normal / np.linalg.norm(normal)), [0, 0, 1], atol=1e-9)
    assert np.isclose(frames.wrap_angle(geometry.level_yaw(q, normal) - yaw), 0.0, atol=1e-7)


def test_level_attitude_degenerate_normals() -> None:
    np.testing.assert_allclose(geometry.level_attitude(0.0, [0, 0, 1.0]), [0, 0, 0, 1.0])
    q = geometry.level_attitude(0.3, [0, 0, -1.0])
    np.testing.assert_allclose(Rotation.from_quat(q).apply([0, 0, -1.0]), [0, 0, 1.0], atol=1e-12)
    with pytest.raises(ValueError):
        geometry.level_attitude(0.0, [0.0, 0.0, 0.0])


@SETTINGS
@given(angles, angles, st.floats(-0.5, 0.5, allow_nan=False))
def test_level_yaw_is_nearest_level_attitude(yaw: float, tilt_dir: float, tilt: float) -> None:
    # tilt a level attitude a little about a horizontal world axis: the nearest level yaw is close
    tilted = Rotation.from_rotvec(tilt * np.array([np.cos(tilt_dir), np.sin(tilt_dir), 0.0])) * Rotation.from_quat(
        geometry.level_attitude(yaw)
    )
    psi = geometry.level_yaw(tilted.as_quat())
    grid = np.linspace(-np.pi, np.pi, 2001)
    candidates = Rotation.from_rotvec(np.outer(grid, [0.0, 0.0, 1.0])) * Rotation.from_quat(geometry.level_attitude(0.0))
    best = float(np.min((candidates.inv() * tilted).magnitude()))
    assert (Rotation.from_quat(geometry.level_attitude(psi)).inv() * tilted).magnitude() <= best + 1e-6


def test_level_attitude_airframe_normal() -> None:
    airframe = load_airframe(default_airframe_path())
    np.testing.assert_allclose(geometry.level_attitude(0.4, airframe), geometry.level_attitude(0.4))


def test_setpoint_quaternion_resolves_zero_scales_and_refuses_near_zero() -> None:
    from hexrotor_control.model.frames import setpoint_quaternion

    assert setpoint_quaternion([0.0, 0.0, 0.0, 0.0]) == (None, False)  # level, current yaw
    q, normalised = setpoint_quaternion([0.0, 0.0, 0.0, 1.0005])
    np.testing.assert_allclose(q, [0.0, 0.0, 0.0, 1.0])
    assert not normalised
    q, normalised = setpoint_quaternion([1e200, 0.0, 0.0, 1e200])  # no overflow
    np.testing.assert_allclose(q, [2 ** -0.5, 0.0, 0.0, 2 ** -0.5])
    assert normalised
    for bad in ([1e-9, 0.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 1.0], [np.inf, 0.0, 0.0, 0.0]):
        with pytest.raises(ValueError):
            setpoint_quaternion(bad)


def test_rotation_matrices_equal_scipys() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.normal(size=4) * rng.uniform(0.5, 2.0)  # not unit: normalised by both
        np.testing.assert_allclose(frames.rotation_matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)
        v = rng.normal(size=3) * rng.uniform(0.0, 3.0)
        np.testing.assert_allclose(frames.rotation_vector_matrix(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-12)
    np.testing.assert_array_equal(frames.rotation_vector_matrix(np.zeros(3)), np.eye(3))


def test_rotating_one_vector_equals_scipy_and_stacks_still_work() -> None:
    rng = np.random.default_rng(3)
    for _ in range(500):
        q, v = rng.normal(size=4) * rng.uniform(0.5, 2.0), rng.normal(size=3) * 10.0
        np.testing.assert_allclose(frames.rotate_vector(q, v), Rotation.from_quat(q).apply(v), rtol=0, atol=1e-12)
        np.testing.assert_allclose(frames.world_to_body(q, v), Rotation.from_quat(q).inv().apply(v), rtol=0, atol=1e-12)
    qs, vs = rng.normal(size=(5, 4)), rng.normal(size=(5, 3))
    np.testing.assert_allclose(frames.rotate_vector(qs, vs), Rotation.from_quat(qs).apply(vs), atol=1e-12)
    np.testing.assert_allclose(frames.world_to_body(qs[0], vs), Rotation.from_quat(qs[0]).inv().apply(vs), atol=1e-12)


def test_scalar_products_equal_numpys() -> None:
    """The one-of-each fast paths (cross3, quat_multiply) equal the vectorised numpy forms."""
    rng = np.random.default_rng(11)
    for _ in range(500):
        a, b = rng.normal(size=3) * 5.0, rng.normal(size=3) * 5.0
        np.testing.assert_allclose(frames.cross3(a, b), np.cross(a, b), rtol=0, atol=1e-12)
        p, q = rng.normal(size=4), rng.normal(size=4)  # not unit: the product is bilinear
        stacked = frames.quat_multiply(p[None, :], q[None, :])[0]  # the (..., 4) path
        np.testing.assert_allclose(frames.quat_multiply(p, q), stacked, rtol=0, atol=1e-12)
    assert frames.quat_multiply([0.0, 0.0, 0.0, 1.0], [0.1, 0.2, 0.3, 0.9]).tolist() == [0.1, 0.2, 0.3, 0.9]

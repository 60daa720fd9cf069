"""attitude_reference.py: trapezoid profile, SO(3) rates, AttitudeSlew consistent with eq. 71."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_control.control.parameters import validate_gain
from hexrotor_control.control.slew import (
    AttitudeSlew,
    SlewLimits,
    TrapezoidProfile,
    body_rates_from_rotation_vector,
    slew_limits_from_params,
)
from hexrotor_control.model import geometry
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from support import body_rates_from_quaternion, unit_quaternions

SETTINGS = settings(deadline=None, derandomize=True, max_examples=40)
H = 1e-4  # finite-difference step, s


vec = st.tuples(*[st.floats(-1.5, 1.5, allow_nan=False)] * 3).map(np.array)


def fd_rates(sample, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Body rate and acceleration from finite differences of q_d through eq. 71 (Sec. VII)."""
    q, qp, qm = sample(t).attitude, sample(t + H).attitude, sample(t - H).attitude
    qp, qm = (qp if qp @ q > 0 else -qp), (qm if qm @ q > 0 else -qm)
    return body_rates_from_quaternion(q, (qp - qm) / (2 * H), (qp - 2 * q + qm) / H**2)


def is_knot(slew_times: list[float], t: float) -> bool:
    return any(abs(t - k) < 3 * H for k in slew_times)


# ---------------------------------------------------------------- 1-D profile
@SETTINGS
@given(st.floats(-3.0, 3.0, allow_nan=False), st.floats(-1.2, 1.2, allow_nan=False), st.floats(0.1, 1.0), st.floats(0.1, 1.0))
def test_trapezoid_profile(distance: float, v0: float, v_max: float, a_max: float) -> None:
    p = TrapezoidProfile(distance, v0, v_max, a_max)
    if p.duration == 0.0:
        assert distance == 0.0 and v0 == 0.0 and p.sample(-1.0) == (0.0, 0.0, 0.0)
        return
    s, v, a = p.sample(0.0)
    assert s == 0.0 and math.isclose(v, v0)
    s, v, a = p.sample(p.duration)
    assert s == distance and v == 0.0 and a == 0.0
    ts = np.linspace(0.0, p.duration, 400)
    samples = np.array([p.sample(t) for t in ts])
    assert np.all(np.abs(samples[:, 2]) <= a_max + 1e-12)
    assert np.all(np.abs(samples[:, 1]) <= max(v_max, abs(v0)) + 1e-9)
    # continuity of s and v at the end, s' = v, v' = a
    end = p.sample(p.duration * (1 - 1e-9))
    assert abs(end[0] - distance) < 1e-6 and abs(end[1]) < 1e-6
    np.testing.assert_allclose(np.gradient(samples[:, 0], ts), samples[:, 1], atol=0.02)


def test_trapezoid_from_rest_is_time_optimal() -> None:
    p = TrapezoidProfile(2.0, 0.0, 0.5, 0.5)
    assert p.duration == pytest.approx(2.0 / 0.5 + 0.5 / 0.5)  # D/v + v/a
    short = TrapezoidProfile(0.1, 0.0, 0.5, 0.5)  # triangular
    assert short.duration == pytest.approx(2 * math.sqrt(0.1 / 0.5))


# ---------------------------------------------------------------- SO(3) kinematics
@SETTINGS
@given(vec, vec, vec)
def test_rotation_vector_rates_match_eq71(phi: np.ndarray, phi_dot: np.ndarray, phi_ddot: np.ndarray) -> None:
    """w = J_r(phi) phi' and w' agree with eq. 71 applied to q(t) = exp(phi(t)) by finite differences."""
    phi = phi * 1.5  # up to ~2.6 rad... 3.9 rad
    q_of = lambda t: Rotation.from_rotvec(phi + phi_dot * t + 0.5 * phi_ddot * t * t).as_quat()  # noqa: E731
    q, qp, qm = q_of(0.0), q_of(H), q_of(-H)
    qp, qm = (qp if qp @ q > 0 else -qp), (qm if qm @ q > 0 else -qm)
    w_fd, w_dot_fd = body_rates_from_quaternion(q, (qp - qm) / (2 * H), (qp - 2 * q + qm) / H**2)
    w, w_dot = body_rates_from_rotation_vector(phi, phi_dot, phi_ddot)
    np.testing.assert_allclose(w, w_fd, atol=1e-6)
    np.testing.assert_allclose(w_dot, w_dot_fd, atol=1e-4)


@pytest.mark.parametrize("scale", [0.0, 1e-9, 1e-4, 0.05, 0.0999, 0.1001, 1.0])
def test_rotation_vector_rates_small_angles(scale: float) -> None:
    direction = np.array([0.3, -0.5, 0.8])
    phi_dot, phi_ddot = np.array([0.4, 0.1, -0.2]), np.array([-0.1, 0.3, 0.2])
    phi = scale * direction
    w, w_dot = body_rates_from_rotation_vector(phi, phi_dot, phi_ddot)
    if scale == 0.0:
        np.testing.assert_allclose(w, phi_dot)
        np.testing.assert_allclose(w_dot, phi_ddot - 0.5 * np.cross(phi_dot, phi_dot))
    # compare with the closed form evaluated by finite differences as above
    q_of = lambda t: Rotation.from_rotvec(phi + phi_dot * t + 0.5 * phi_ddot * t * t).as_quat()  # noqa: E731
    q, qp, qm = q_of(0.0), q_of(H), q_of(-H)
    w_fd, w_dot_fd = body_rates_from_quaternion(q, (qp - qm) / (2 * H), (qp - 2 * q + qm) / H**2)
    np.testing.assert_allclose(w, w_fd, atol=1e-7)
    np.testing.assert_allclose(w_dot, w_dot_fd, atol=1e-4)


# ---------------------------------------------------------------- slew
def paper_maneuver_target() -> np.ndarray:
    """Sec. VIII.C: [pi/8, 0, pi/4] about body x, y, z from level."""
    return (Rotation.from_quat(geometry.level_attitude(0.0)) * Rotation.from_euler("XYZ", [math.pi / 8, 0.0, math.pi / 4])).as_quat()


def test_slew_from_rest_respects_limits_and_arrives() -> None:
    slew = AttitudeSlew(SlewLimits(max_rate=0.5, max_acceleration=0.5))
    start, target = geometry.level_attitude(0.0), paper_maneuver_target()
    slew.reset(1.0, start)
    slew.set_target(1.0, target)
    angle = (Rotation.from_quat(start).inv() * Rotation.from_quat(target)).magnitude()
    assert slew.end_time == pytest.approx(1.0 + angle / 0.5 + 1.0)  # trapezoid: D/v + v/a
    ts = np.linspace(1.0, slew.end_time + 1.0, 500)
    refs = [slew.sample(t) for t in ts]
    assert max(np.linalg.norm(r.angular_velocity) for r in refs) <= 0.5 + 1e-12
    assert max(np.linalg.norm(r.angular_acceleration) for r in refs) <= 0.5 + 1e-12
    np.testing.assert_allclose(slew.sample(1.0).attitude, start, atol=1e-12)
    np.testing.assert_allclose(refs[-1].attitude, target)
    assert slew.finished(slew.end_time) and not slew.finished(2.0)
    # rotation about a fixed axis: the rate keeps its direction (shortest path)
    axis = (Rotation.from_quat(start).inv() * Rotation.from_quat(target)).as_rotvec() / angle
    for r in refs[1:-60]:
        w = r.angular_velocity
        assert np.linalg.norm(np.cross(w, axis)) < 1e-9 and w @ axis >= 0.0


@SETTINGS
@given(unit_quaternions(), unit_quaternions(), unit_quaternions(), st.floats(0.05, 3.0), st.floats(0.2, 1.0), st.floats(0.2, 1.0))
def test_slew_rates_consistent_with_eq71(start: np.ndarray, first: np.ndarray, second: np.ndarray, t_switch: float, v_max: float, a_max: float) -> None:
    """Finite differences of q_d through eq. 71 reproduce w_d and w'_d, before and after a re-plan."""
    slew = AttitudeSlew(SlewLimits(max_rate=v_max, max_acceleration=a_max))
    slew.reset(0.0, start)
    slew.set_target(0.0, first)
    before = slew.sample(t_switch)
    slew.set_target(t_switch, second)
    after = slew.sample(t_switch)
    # continuity of the re-plan: attitude and rate
    assert abs(abs(float(before.attitude @ after.attitude)) - 1.0) < 1e-12
    np.testing.assert_allclose(after.angular_velocity, before.angular_velocity, atol=1e-12)
    knots = [t_switch + k for k in _knot_times(slew)]
    for t in np.linspace(t_switch + 2 * H, slew.end_time + 0.5, 25):
        if is_knot(knots, t):
            continue  # the acceleration is piecewise constant: skip its jumps
        ref = slew.sample(t)
        w_fd, w_dot_fd = fd_rates(slew.sample, t)
        np.testing.assert_allclose(ref.angular_velocity, w_fd, atol=1e-6)
        np.testing.assert_allclose(ref.angular_acceleration, w_dot_fd, atol=2e-4)
    np.testing.assert_allclose(np.abs(slew.sample(slew.end_time).attitude @ second), 1.0, atol=1e-12)
    assert abs(abs(float(slew.sample(slew.end_time - 1e-7).attitude @ second)) - 1.0) < 1e-9


def _knot_times(slew: AttitudeSlew) -> list[float]:
    times = []
    for component in (slew._along, slew._across):  # noqa: SLF001 (test introspection)
        if component is not None:
            times += [knot[0] for knot in component[1]._knots] + [component[1].duration]
    return times


def test_replan_along_same_axis_keeps_moving() -> None:
    """A farther target on the same great circle mid-slew continues without stopping."""
    slew = AttitudeSlew()
    slew.reset(0.0, np.array([0.0, 0.0, 0.0, 1.0]))
    slew.set_target(0.0, Rotation.from_rotvec([0.0, 0.0, 1.0]).as_quat())
    mid = slew.sample(1.5)
    slew.set_target(1.5, Rotation.from_rotvec([0.0, 0.0, 2.0]).as_quat())
    assert slew.sample(1.5).angular_velocity[2] == pytest.approx(mid.angular_velocity[2])
    rates = [slew.sample(t).angular_velocity[2] for t in np.linspace(1.5, slew.end_time - 0.5, 50)]
    assert min(rates) > 0.2


def test_same_target_again_keeps_the_plan() -> None:
    slew = AttitudeSlew()
    slew.reset(0.0, np.array([0.0, 0.0, 0.0, 1.0]))
    target = Rotation.from_rotvec([0.5, 0.0, 0.0]).as_quat()
    slew.set_target(0.0, target)
    end = slew.end_time
    slew.set_target(0.7, target)
    slew.set_target(0.9, -target)
    assert slew.end_time == end


def test_replan_sideways_brakes_and_arrives() -> None:
    slew = AttitudeSlew(SlewLimits(max_rate=0.5, max_acceleration=0.5))
    slew.reset(0.0, np.array([0.0, 0.0, 0.0, 1.0]))
    slew.set_target(0.0, Rotation.from_rotvec([1.0, 0.0, 0.0]).as_quat())
    slew.set_target(1.5, Rotation.from_rotvec([0.0, 1.0, 0.0]).as_quat())
    refs = [slew.sample(t) for t in np.linspace(1.5, slew.end_time, 300)]
    assert max(np.linalg.norm(r.angular_velocity) for r in refs) <= math.sqrt(2) * 0.5 + 1e-9
    target = Rotation.from_rotvec([0.0, 1.0, 0.0]).as_quat()
    assert abs(abs(float(slew.sample(slew.end_time + 1).attitude @ target)) - 1.0) < 1e-12


def test_reset_with_rate_brakes_to_hold() -> None:
    slew = AttitudeSlew(SlewLimits(max_rate=0.5, max_acceleration=0.5))
    q = geometry.level_attitude(0.2)
    slew.reset(0.0, q, np.array([0.0, 0.0, 0.4]))
    np.testing.assert_allclose(slew.sample(0.0).angular_velocity, [0.0, 0.0, 0.4])
    final = slew.sample(slew.end_time)
    np.testing.assert_allclose(final.angular_velocity, 0.0)
    assert abs(abs(float(final.attitude @ q)) - 1.0) < 1e-12  # comes back to where it was reset


def test_first_target_without_reset_holds_it() -> None:
    slew = AttitudeSlew()
    with pytest.raises(RuntimeError):
        slew.sample(0.0)
    target = geometry.level_attitude(1.0)
    slew.set_target(3.0, target)
    np.testing.assert_allclose(slew.sample(3.0).attitude, target)
    with pytest.raises(ValueError):
        slew.set_target(4.0, np.array([0.0, 0.0, 0.0, 0.0]))


def test_slew_limits_from_params() -> None:
    limits = slew_limits_from_params({"slew.max_rate": 0.8})
    assert limits == SlewLimits(max_rate=0.8, max_acceleration=0.5)
    with pytest.raises(ValueError, match="slew.enabled: unknown"):  # reference.mode is the one switch
        validate_gain("slew.enabled", True)
    with pytest.raises(ValueError, match="slew.max_acceleration"):
        slew_limits_from_params({"slew.max_acceleration": float("nan")})

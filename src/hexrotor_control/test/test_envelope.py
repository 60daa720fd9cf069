"""control/envelope.py and the position law with an envelope: the cascade is eq. 53, limits hold."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_control.control.envelope import (
    PARAMETER_NAMES,
    FlightEnvelope,
    default_envelope,
    envelope_from_params,
    envelope_params,
    vertical_acceleration_capacity,
)
from hexrotor_control.control.laws import PositionController, PositionGains, PositionReference
from hexrotor_control.model.frames import gravity_enu
from hexrotor_control.model.state import VehicleState
from hexrotor_control.model.validators import ParameterError
from support import EDGE, FIXED, PHI45, VARIABLE

MASS, G = 5.006, 9.81
FAR = FlightEnvelope(fence_min=(-1e9, -1e9, -1e9), fence_max=(1e9, 1e9, 1e9), max_speed_horizontal=1e9,
                     max_speed_up=1e9, max_speed_down=1e9, max_acceleration_horizontal=1e9,
                     max_acceleration_up=1e9, max_acceleration_down=1e9, max_attitude_rate=1e9)


def shipped() -> FlightEnvelope:
    return default_envelope(FIXED)


# ---------------------------------------------------------------- the parameters
def test_shipped_envelope_file_holds_every_parameter_and_the_documented_defaults() -> None:
    params = envelope_params()
    assert set(params) == set(PARAMETER_NAMES)
    envelope = envelope_from_params(params)
    assert envelope.fence_min == (-50.0, -50.0, 0.0) and envelope.fence_max == (50.0, 50.0, 30.0)
    assert (envelope.max_speed_horizontal, envelope.max_speed_up, envelope.max_speed_down) == (5.0, 3.0, 1.5)
    assert (envelope.max_acceleration_horizontal, envelope.max_acceleration_up,
            envelope.max_acceleration_down) == (5.0, 4.0, 3.0)
    assert envelope.max_attitude_rate == pytest.approx(math.radians(220.0), abs=0.01)
    for airframe in (FIXED, VARIABLE, PHI45, EDGE):  # every shipped airframe can fly the defaults
        assert envelope_from_params(params, airframe) == envelope


@pytest.mark.parametrize("name, value, reason", [
    ("envelope.fence.min", [-50.0, 60.0, 0.0], "envelope.fence.min: y min 60 m must be below envelope.fence.max y 50 m"),
    ("envelope.fence.max", [50.0, 50.0, 0.0], "envelope.fence.min: z min 0 m must be below"),
    ("envelope.fence.max", [50.0, 50.0], "envelope.fence.max: expected 3 numbers"),
    ("envelope.fence.min", [0.0, math.nan, 0.0], "envelope.fence.min: contains NaN or Inf"),
    ("envelope.max_speed.horizontal", 0.0, "envelope.max_speed.horizontal: must be a positive number (m/s)"),
    ("envelope.max_speed.vertical_down", -1.0, "envelope.max_speed.vertical_down: must be a positive number"),
    ("envelope.max_acceleration.vertical_up", math.inf, "envelope.max_acceleration.vertical_up: is NaN or Inf"),
    ("envelope.max_attitude_rate", "fast", "envelope.max_attitude_rate: expected a number (rad/s)"),
])
def test_bad_envelope_refused_naming_the_parameter(name: str, value: object, reason: str) -> None:
    params = {**envelope_params(), name: value}
    with pytest.raises(ParameterError) as error:
        envelope_from_params(params)
    assert str(error.value).startswith(reason)


def test_missing_parameter_named() -> None:
    params = envelope_params()
    del params["envelope.max_speed.vertical_up"]
    with pytest.raises(ParameterError, match="^envelope.max_speed.vertical_up: missing"):
        envelope_from_params(params)


def test_vertical_acceleration_the_airframe_cannot_give_is_refused() -> None:
    up, down = vertical_acceleration_capacity(FIXED)
    # six rotors at command_max along the reference-plane normal, torque ignored (an upper bound)
    k1, v_max = FIXED.thrust_coefficient, FIXED.command_max
    normal_share = FIXED.axes @ (np.ones(3) / np.sqrt(3.0))
    assert up == pytest.approx(float(np.sum(k1 * v_max**2 * normal_share)) / FIXED.mass - FIXED.gravity, rel=1e-12)
    assert down == pytest.approx(FIXED.gravity)  # fixed pitch, command_min 0: free fall at most
    _, down_variable = vertical_acceleration_capacity(VARIABLE)
    assert down_variable > VARIABLE.gravity  # negative pitch pushes down
    params = envelope_params()
    for name, value in (("envelope.max_acceleration.vertical_up", up + 0.1),
                        ("envelope.max_acceleration.vertical_down", down + 0.1)):
        with pytest.raises(ParameterError, match=f"^{name}: .* beyond what airframe 'paper_hexrotor' can give"):
            envelope_from_params({**params, name: value}, FIXED)
        envelope_from_params({**params, name: value})  # without an airframe: not checked


# ---------------------------------------------------------------- the limits
def test_clamp_to_fence() -> None:
    envelope = shipped()
    inside, outside = envelope.clamp_to_fence([1.0, -2.0, 3.0])
    np.testing.assert_array_equal(inside, [1.0, -2.0, 3.0])
    assert not outside
    on_edge, outside = envelope.clamp_to_fence([50.0, -50.0, 0.0])  # the box is closed
    assert not outside
    clamped, outside = envelope.clamp_to_fence([1000.0, 1.0, -5.0])
    np.testing.assert_array_equal(clamped, [50.0, 1.0, 0.0])
    assert outside
    clamped, outside = envelope.clamp_to_fence([1e300, -math.inf, 1e308])
    np.testing.assert_array_equal(clamped, [50.0, -50.0, 30.0])
    with pytest.raises(ValueError, match="NaN"):
        envelope.clamp_to_fence([math.nan, 0.0, 0.0])


def test_fenced_reference_outside_drops_its_feed_forward() -> None:
    envelope = shipped()
    p, v, a, outside = envelope.fenced([0.0, 0.0, 60.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert outside and np.all(v == 0.0) and np.all(a == 0.0)
    np.testing.assert_array_equal(p, [0.0, 0.0, 30.0])
    p, v, a, outside = envelope.fenced([0.0, 0.0, 6.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    assert not outside and v[0] == 1.0 and a[1] == 1.0


def test_speed_and_acceleration_limits_horizontal_norm_and_vertical_each_way() -> None:
    envelope = shipped()
    limited = envelope.limit_velocity([30.0, 40.0, 10.0])
    np.testing.assert_allclose(limited, [3.0, 4.0, 3.0])  # x-y direction kept, norm 5; climb 3
    np.testing.assert_allclose(envelope.limit_velocity([0.0, 0.0, -10.0]), [0.0, 0.0, -1.5])
    np.testing.assert_array_equal(envelope.limit_velocity([1.0, -2.0, 0.5]), [1.0, -2.0, 0.5])  # within: unchanged
    np.testing.assert_allclose(envelope.limit_acceleration([-1e300, 1e300, -1e300]),
                               [-5.0 / math.sqrt(2.0), 5.0 / math.sqrt(2.0), -3.0])
    np.testing.assert_allclose(envelope.limit_acceleration([math.inf, 0.0, math.inf]), [5.0, 0.0, 4.0])


# ---------------------------------------------------------------- the law
def random_case(rng: np.random.Generator) -> tuple[VehicleState, PositionReference]:
    state = VehicleState(position=rng.uniform(-3, 3, 3), velocity=rng.uniform(-2, 2, 3))
    reference = PositionReference(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3))
    return state, reference


def test_cascade_is_eq53_when_the_limits_are_far() -> None:
    rng = np.random.default_rng(9)
    for _ in range(200):
        gains = PositionGains(damping_ratio=rng.uniform(0.1, 2.0), natural_frequency=rng.uniform(0.2, 5.0),
                              integral_gain=rng.choice([0.0, rng.uniform(0.1, 2.0)]), integral_limit=rng.uniform(0.5, 3.0))
        plain, cascade = PositionController(MASS, G, gains), PositionController(MASS, G, gains, FAR)
        for k in range(3):  # integral state too
            state, reference = random_case(rng)
            t = 0.01 * k
            expected = plain.update(t, state, reference)
            got = cascade.update(t, state, reference)
            np.testing.assert_array_equal(got.integral_force, expected.integral_force)
            assert np.max(np.abs(got.force - expected.force)) <= 1e-12 * max(1.0, np.max(np.abs(expected.force)))


def test_without_an_envelope_eq53_is_computed_as_before_bit_for_bit() -> None:
    rng = np.random.default_rng(53)
    gains = PositionGains(integral_gain=0.5)
    controller = PositionController(MASS, G, gains)
    integral = np.zeros(3)
    for k in range(50):
        state, reference = random_case(rng)
        error = state.position - reference.position
        if k:
            dt = 0.005 * k - 0.005 * (k - 1)  # as the controller computes it
            integral = np.clip(integral + error * dt, -gains.integral_limit / 0.5, gains.integral_limit / 0.5)
        integral_acc = -gains.integral_gain * integral
        expected = -MASS * gravity_enu(G) + MASS * (
            reference.acceleration - 2.0 * gains.damping_ratio * gains.natural_frequency * (state.velocity - reference.velocity)
            - gains.natural_frequency**2 * error + integral_acc)
        np.testing.assert_array_equal(controller.update(0.005 * k, state, reference).force, expected)


def test_far_setpoint_commands_at_most_the_limits() -> None:
    envelope = shipped()
    controller = PositionController(MASS, G, PositionGains(), envelope)
    for target, velocity in (([1000.0, 0.0, 5.0], [0.0, 0.0, 0.0]), ([0.0, 0.0, 1000.0], [0.0, 0.0, 0.0]),
                             ([0.0, 0.0, -1000.0], [0.0, 0.0, 0.0]), ([1e300, -1e300, 1e300], [-10.0, 0.0, 10.0])):
        state = VehicleState(position=np.array([0.0, 0.0, 5.0]), velocity=np.array(velocity))
        force = controller.update(0.0, state, PositionReference(position=np.array(target))).force
        acceleration = force / MASS + gravity_enu(G)
        assert np.all(np.isfinite(force))
        assert math.hypot(*acceleration[:2]) <= envelope.max_acceleration_horizontal + 1e-12
        assert -envelope.max_acceleration_down - 1e-12 <= acceleration[2] <= envelope.max_acceleration_up + 1e-12
    # cruising at the speed limit toward a far setpoint: no more acceleration along the way
    state = VehicleState(position=np.array([0.0, 0.0, 5.0]), velocity=np.array([5.0, 0.0, 0.0]))
    force = controller.update(1.0, state, PositionReference(position=np.array([1000.0, 0.0, 5.0]))).force
    np.testing.assert_allclose(force, [0.0, 0.0, MASS * G], atol=1e-12)


def test_absurd_feed_forward_stays_finite_and_limited() -> None:
    envelope = shipped()
    controller = PositionController(MASS, G, PositionGains(), envelope)
    reference = PositionReference(np.zeros(3) + [0.0, 0.0, 5.0], np.array([1e308, -1e308, 1e308]),
                                  np.array([1e308, 1e308, -1e308]))
    state = VehicleState(position=np.array([0.0, 0.0, 5.0]), velocity=np.array([-1e300, 0.0, 1e300]))
    acceleration = controller.update(0.0, state, reference).force / MASS + gravity_enu(G)
    assert np.all(np.isfinite(acceleration))
    assert math.hypot(*acceleration[:2]) <= 5.0 + 1e-12 and -3.0 - 1e-12 <= acceleration[2] <= 4.0 + 1e-12


def test_reference_outside_the_fence_is_flown_clamped() -> None:
    envelope = shipped()
    limited = PositionController(MASS, G, PositionGains(), envelope)
    plain = PositionController(MASS, G, PositionGains())
    state = VehicleState(position=np.array([49.0, 0.0, 1.0]))
    outside = PositionReference(np.array([80.0, 0.0, -3.0]), np.array([2.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    expected = plain.update(0.0, state, PositionReference(position=np.array([50.0, 0.0, 0.0]))).force
    np.testing.assert_allclose(limited.update(0.0, state, outside).force, expected, atol=1e-12)


def test_cascade_needs_a_positive_damping_ratio() -> None:
    PositionController(MASS, G, PositionGains(damping_ratio=0.0))  # eq. 53 alone: allowed
    with pytest.raises(ValueError, match="^damping_ratio: must be > 0 with a flight envelope"):
        PositionController(MASS, G, PositionGains(damping_ratio=0.0), shipped())
    controller = PositionController(MASS, G, PositionGains(), shipped())
    controller.gains = PositionGains(damping_ratio=0.0)  # set around the check: refused at use
    with pytest.raises(ValueError, match="^damping_ratio"):
        controller.update(0.0, VehicleState(), PositionReference())

"""control/stability.py (lagged closed-loop poles, gain checks) and the bounds of control/parameters.py."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hexrotor_bringup.analysis import linear_theory
from hexrotor_control.control import stability
from hexrotor_control.control.laws import AttitudeGains, PositionGains
from hexrotor_control.control.parameters import (
    ODOM_TIMEOUT_MAX,
    attitude_gains_from_params,
    check_parameter,
    position_gains_from_params,
    validate_gain,
)
from hexrotor_control.control.stability import (
    MIN_POLE_DAMPING,
    attitude_loop_stability,
    check_attitude_gains,
    check_position_gains,
    position_loop_stability,
)
from hexrotor_control.model.validators import ParameterError
from support import EDGE, FIXED, PHI45, VARIABLE, control_params

TAU = 0.1  # s, Sec. VIII motor time constant


def upper_bound(message: str, name: str) -> float:
    """The ``name <= X`` bound an error message offers."""
    return float(re.search(rf"{re.escape(name)} <= ([0-9.e+-]+)", message).group(1))


# ---------------------------------------------------------------- the loops
def test_polynomials_are_linear_theorys_and_the_integral_adds_a_pole() -> None:
    assert linear_theory.translational_polynomial is stability.translational_polynomial  # one implementation
    assert linear_theory.attitude_polynomial is stability.attitude_polynomial
    np.testing.assert_allclose(stability.translational_polynomial(0.7, 2.0, 0.1, integral_gain=0.5),
                               [0.1, 1.0, 2.8, 4.0, 0.5])  # s (tau s^3 + s^2 + 2 xi c s + c^2) + k_i
    gains = PositionGains(integral_gain=0.5)
    assert len(position_loop_stability(gains, TAU).poles) == 4
    assert len(position_loop_stability(PositionGains(), TAU).poles) == 3


def test_table3_gains_pass_comfortably() -> None:
    position = position_loop_stability(PositionGains(), TAU)
    attitude = attitude_loop_stability(AttitudeGains(), TAU)
    assert position.min_damping == pytest.approx(0.6929, abs=5e-4)  # the Sec. VIII.B dominant pair
    assert all(loop.min_damping == pytest.approx(0.2171, abs=5e-4) for loop in attitude)  # Sec. VIII.C
    assert position.min_damping > 6 * MIN_POLE_DAMPING and attitude[0].min_damping > 2 * MIN_POLE_DAMPING
    check_position_gains(PositionGains(), TAU)
    check_attitude_gains(AttitudeGains(), TAU)
    # and with margin in each gain: factors Table 3 can be scaled by and still pass
    check_position_gains(PositionGains(natural_frequency=5 * PositionGains().natural_frequency), TAU)
    check_attitude_gains(AttitudeGains(rate_gain=4 * AttitudeGains().rate_gain), TAU)
    check_attitude_gains(AttitudeGains(rate_gain=AttitudeGains().rate_gain / 4), TAU)
    check_attitude_gains(AttitudeGains(attitude_gain=1.7 * AttitudeGains().attitude_gain), TAU)


@pytest.mark.parametrize("airframe", [FIXED, VARIABLE, PHI45, EDGE], ids=lambda a: a.name)
def test_shipped_gains_pass_for_every_shipped_airframe(airframe) -> None:
    position_gains_from_params(control_params("position_controller"), motor_time_constant=airframe.motor_time_constant)
    attitude_gains_from_params(control_params("attitude_controller"), motor_time_constant=airframe.motor_time_constant)


def test_natural_frequency_100_is_unstable_and_the_message_says_up_to_where() -> None:
    with pytest.raises(ParameterError) as error:
        check_position_gains(PositionGains(natural_frequency=100.0), TAU)
    message = str(error.value)
    assert message.startswith("natural_frequency=100 with damping_ratio=0.7")
    assert "position loop with the 0.1 s motor lag is unstable (poles" in message
    bound = upper_bound(message, "natural_frequency")
    assert 9.0 < bound < 10.0  # Routh: 2 xi c > tau c^2 needs c < 14; the damping margin takes it to ~9.6
    check_position_gains(PositionGains(natural_frequency=bound), TAU)  # the offered bound passes
    with pytest.raises(ParameterError):
        check_position_gains(PositionGains(natural_frequency=1.02 * bound), TAU)  # and is tight


def test_without_motor_lag_eq54_is_stable_for_any_natural_frequency() -> None:
    check_position_gains(PositionGains(natural_frequency=100.0), 0.0)


def test_rate_gain_1000_is_damped_too_little() -> None:
    with pytest.raises(ParameterError) as error:
        check_attitude_gains(AttitudeGains(rate_gain=1000.0), TAU)
    message = str(error.value)
    assert message.startswith("rate_gain=1000 with attitude_gain=6.28319")
    assert "damped too little (smallest pole damping 0.0343 < 0.1" in message
    assert re.search(r"0\.2\d+ <= rate_gain <= 11\d", message), message  # the rate gain is bounded both ways


def test_damping_ratio_005_fails_naming_it() -> None:
    with pytest.raises(ParameterError, match=r"^damping_ratio=0\.05 with .*unstable.*damping_ratio <= 99") as error:
        check_position_gains(PositionGains(damping_ratio=0.05), TAU)
    assert "0.164 <= damping_ratio" in str(error.value)
    assert "natural_frequency <=" not in str(error.value)  # no natural frequency fixes it


def test_attitude_gain_too_high_fails() -> None:
    with pytest.raises(ParameterError, match=r"^attitude_gain=30 with rate_gain=1\.25664: .*attitude_gain <= 11\.1"):
        check_attitude_gains(AttitudeGains(attitude_gain=30.0), TAU)


def test_integral_gain_too_high_fails_and_a_moderate_one_passes() -> None:
    check_position_gains(PositionGains(integral_gain=1.0), TAU)
    with pytest.raises(ParameterError) as error:
        check_position_gains(PositionGains(integral_gain=5.0), TAU)
    message = str(error.value)
    assert "integral_gain=5" in message and "unstable" in message
    bound = upper_bound(message, "integral_gain")
    assert 1.5 < bound < 2.0
    check_position_gains(PositionGains(integral_gain=bound), TAU)


def test_per_axis_gains_are_checked_per_axis() -> None:
    d = AttitudeGains().rate_gain
    check_attitude_gains(AttitudeGains(rate_gain=np.array([d, 2 * d, 3 * d])), TAU)
    with pytest.raises(ParameterError, match=r"^rate_gain \(y\)=1000 with attitude_gain \(y\)=6\.28319: the attitude "
                                             r"loop \(y axis\)"):
        check_attitude_gains(AttitudeGains(rate_gain=np.array([d, 1000.0, d])), TAU)
    with pytest.raises(ParameterError, match=r"^attitude_gain \(z\)=30"):
        check_attitude_gains(AttitudeGains(attitude_gain=np.array([6.0, 6.0, 30.0])), TAU)


def test_a_zero_attitude_gain_leaves_the_rate_loop_only() -> None:
    (loop, _, _) = attitude_loop_stability(AttitudeGains(attitude_gain=0.0), TAU)
    assert len(loop.poles) == 2 and loop.stable_with_margin  # tau s^2 + s + d
    check_attitude_gains(AttitudeGains(attitude_gain=0.0), TAU)


# ---------------------------------------------------------------- parameters.py
def test_gains_from_params_run_the_check_only_for_an_airframe() -> None:
    position_gains_from_params({"natural_frequency": 100.0})  # no airframe: only the per-value bounds
    with pytest.raises(ParameterError, match=r"^natural_frequency=100 .*natural_frequency <= 9\.5"):
        position_gains_from_params({"natural_frequency": 100.0}, motor_time_constant=TAU)
    with pytest.raises(ParameterError, match=r"^rate_gain=1000 "):
        attitude_gains_from_params({"rate_gain": 1000.0}, motor_time_constant=TAU)
    base = PositionGains(damping_ratio=0.05)  # a live change is checked together with the kept gains
    with pytest.raises(ParameterError, match="damping_ratio=0.05"):
        position_gains_from_params({"natural_frequency": 1.0}, base, TAU)


@pytest.mark.parametrize("name,value,reason", [
    ("odom_timeout", 1e9, "odom_timeout: must be <= 2 (s); got 1000000000.0"),
    ("odom_timeout", 2.001, "odom_timeout: must be <= 2 (s)"),
    ("slew.max_rate", 10.5, "slew.max_rate: must be <= 10 (rad/s)"),
    ("slew.max_acceleration", 51.0, "slew.max_acceleration: must be <= 50 (rad/s^2)"),
    ("integral_limit", 10.5, "integral_limit: must be <= 10 (m/s^2)"),
    ("natural_frequency", 101.0, "natural_frequency: must be <= 100 (rad/s)"),
    ("damping_ratio", 11.0, "damping_ratio: must be <= 10"),
    ("integral_gain", 101.0, "integral_gain: must be <= 100 (1/s^3)"),
    ("rate_gain", [1.0, 1001.0, 1.0], "rate_gain (y): must be <= 1000 (1/s)"),
    ("attitude_gain", 1e4, "attitude_gain: must be <= 1000 (1/s)"),
])
def test_upper_bounds_name_the_parameter_and_the_bound(name: str, value: object, reason: str) -> None:
    with pytest.raises(ParameterError) as error:
        check_parameter(name, value)
    assert str(error.value).startswith(reason)


def test_the_bounds_themselves_are_allowed() -> None:
    assert check_parameter("odom_timeout", ODOM_TIMEOUT_MAX) == 2.0
    for name, value in (("slew.max_rate", 10.0), ("slew.max_acceleration", 50.0), ("integral_limit", 10.0)):
        assert validate_gain(name, value) == value
    assert math.isclose(check_parameter("odom_timeout", 0.5), 0.5)

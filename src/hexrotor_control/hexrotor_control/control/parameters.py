"""Controller parameters: validation of every gain and limit, and gains from flattened ROS 2 parameters."""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from hexrotor_control.control.laws import AttitudeGains, PositionGains
from hexrotor_control.control.stability import check_attitude_gains, check_position_gains
from hexrotor_control.model.validators import ParameterError, choice, number, numbers

ODOM_TIMEOUT_DEFAULT = 0.5  # s
# The odometry watchdog must notice a gap (output stopped and logged, the integral reset, a slew
# restarted from the measured attitude) while it still matters: in 2 s of free fall a vehicle drops
# g t^2 / 2 ~ 20 m.
ODOM_TIMEOUT_MAX = 2.0  # s
REFERENCE_MODES = ("step", "slew")


@dataclass(frozen=True)
class _Rule:
    low: float
    low_exclusive: bool
    high: float
    unit: str
    per_axis: bool = False  # a body-axes 3-vector allowed


# The upper bounds of the gains are sanity caps for an airframe without motor lag; with a lag,
# the stability check (control/stability.py, run when the gains are built for an airframe) bounds
# them far lower. The limits' bounds are what the vehicle can fly: 10 m/s^2 of integral action is
# about 1 g, a 10 rad/s slew is ~1.6 turns a second.
_RULES: dict[str, _Rule] = {
    "damping_ratio": _Rule(0.0, False, 10.0, ""),
    "natural_frequency": _Rule(0.0, True, 100.0, "rad/s"),
    "integral_gain": _Rule(0.0, False, 100.0, "1/s^3"),
    "integral_limit": _Rule(0.0, False, 10.0, "m/s^2"),
    "rate_gain": _Rule(0.0, True, 1000.0, "1/s", per_axis=True),  # d > 0: eq. 58 divides by it
    "attitude_gain": _Rule(0.0, False, 1000.0, "1/s", per_axis=True),
    "slew.max_rate": _Rule(0.0, True, 10.0, "rad/s"),
    "slew.max_acceleration": _Rule(0.0, True, 50.0, "rad/s^2"),
}
PARAMETER_NAMES: tuple[str, ...] = tuple(_RULES)


def validate_gain(name: str, value: Any) -> float | np.ndarray:
    """Check one controller gain or slew limit (e.g. a live ROS parameter change); ValueError names it.

    Numbers must be finite and within bounds (d, c, rates > 0; xi, e, k_i, limits >= 0; every one
    below its cap in ``_RULES``); ``rate_gain`` and ``attitude_gain`` may be 3-vectors (body axes).
    Whether gains together are stable is checked when they are built (``motor_time_constant``).
    """
    if name not in _RULES:
        raise ParameterError(f"{name}: unknown controller parameter (known: {', '.join(PARAMETER_NAMES)})")
    rule = _RULES[name]
    bounds = {"minimum": rule.low, "exclusive": rule.low_exclusive, "maximum": rule.high, "unit": rule.unit}
    if rule.per_axis and not np.isscalar(value) and not isinstance(value, (str, bytes)):
        vector = numbers(name, value, 3)
        for axis, component in zip("xyz", vector):
            number(f"{name} ({axis})", float(component), **bounds)
        return vector
    return number(name, value, **bounds)


def check_parameter(name: str, value: Any) -> Any:
    """Validate one controller-node parameter; ValueError with the reason. Unknown names pass."""
    if name in PARAMETER_NAMES:
        return validate_gain(name, value)
    if name == "odom_timeout":
        return number(name, value, minimum=0.0, exclusive=True, maximum=ODOM_TIMEOUT_MAX, unit="s")
    if name == "reference.mode":
        return choice(name, value, REFERENCE_MODES)
    return value


def reference_mode(params: Mapping[str, Any]) -> str:
    """The attitude reference mode, ``reference.mode``: ``slew`` (default) or ``step``."""
    return check_parameter("reference.mode", params.get("reference.mode", "slew"))


def _pick(params: Mapping[str, Any], name: str, default: Any) -> Any:
    return validate_gain(name, params[name]) if name in params else default


def position_gains_from_params(params: Mapping[str, Any], base: PositionGains | None = None,
                               motor_time_constant: float | None = None) -> PositionGains:
    """PositionGains from flattened ``position_controller`` parameters; missing keys keep ``base``.

    With ``motor_time_constant`` (the airframe's, s), ParameterError unless the lagged position
    loop is stable with margin (:func:`~hexrotor_control.control.stability.check_position_gains`).
    """
    base = base or PositionGains()
    gains = replace(
        base,
        damping_ratio=_pick(params, "damping_ratio", base.damping_ratio),
        natural_frequency=_pick(params, "natural_frequency", base.natural_frequency),
        integral_gain=_pick(params, "integral_gain", base.integral_gain),
        integral_limit=_pick(params, "integral_limit", base.integral_limit),
    )
    if motor_time_constant is not None:
        check_position_gains(gains, motor_time_constant)
    return gains


def attitude_gains_from_params(params: Mapping[str, Any], base: AttitudeGains | None = None,
                               motor_time_constant: float | None = None) -> AttitudeGains:
    """AttitudeGains from flattened ``attitude_controller`` parameters; missing keys keep ``base``.

    With ``motor_time_constant`` (the airframe's, s), ParameterError unless the lagged attitude
    loop of every body axis is stable with margin
    (:func:`~hexrotor_control.control.stability.check_attitude_gains`).
    """
    base = base or AttitudeGains()
    gains = replace(
        base,
        rate_gain=_pick(params, "rate_gain", base.rate_gain),
        attitude_gain=_pick(params, "attitude_gain", base.attitude_gain),
    )
    if motor_time_constant is not None:
        check_attitude_gains(gains, motor_time_constant)
    return gains

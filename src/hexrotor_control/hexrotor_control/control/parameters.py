"""Controller parameters: validation of every gain and limit, and gains from flattened ROS 2 parameters."""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from hexrotor_control.control.laws import AttitudeGains, PositionGains
from hexrotor_control.model.validators import ParameterError, choice, number, numbers

ODOM_TIMEOUT_DEFAULT = 0.5  # s
REFERENCE_MODES = ("step", "slew")

# gain/limit name -> (lower bound, bound is exclusive, a body-axes 3-vector allowed)
_RULES: dict[str, tuple[float, bool, bool]] = {
    "damping_ratio": (0.0, False, False),
    "natural_frequency": (0.0, True, False),
    "integral_gain": (0.0, False, False),
    "integral_limit": (0.0, False, False),
    "rate_gain": (0.0, True, True),  # d > 0: eq. 58 divides by it
    "attitude_gain": (0.0, False, True),
    "slew.max_rate": (0.0, True, False),
    "slew.max_acceleration": (0.0, True, False),
}
PARAMETER_NAMES: tuple[str, ...] = tuple(_RULES)


def validate_gain(name: str, value: Any) -> float | np.ndarray:
    """Check one controller gain or slew limit (e.g. a live ROS parameter change); ValueError names it.

    Numbers must be finite and within bounds (d, c, rates > 0; xi, e, k_i, limits >= 0);
    ``rate_gain`` and ``attitude_gain`` may be 3-vectors (body axes).
    """
    if name not in _RULES:
        raise ParameterError(f"{name}: unknown controller parameter (known: {', '.join(PARAMETER_NAMES)})")
    low, exclusive, vector_ok = _RULES[name]
    if vector_ok and not np.isscalar(value) and not isinstance(value, (str, bytes)):
        vector = numbers(name, value, 3)
        for axis, component in zip("xyz", vector):
            number(f"{name} ({axis})", float(component), minimum=low, exclusive=exclusive)
        return vector
    return number(name, value, minimum=low, exclusive=exclusive)


def check_parameter(name: str, value: Any) -> Any:
    """Validate one controller-node parameter; ValueError with the reason. Unknown names pass."""
    if name in PARAMETER_NAMES:
        return validate_gain(name, value)
    if name == "odom_timeout":
        return number(name, value, minimum=0.0, exclusive=True, unit="s")
    if name == "reference.mode":
        return choice(name, value, REFERENCE_MODES)
    return value


def reference_mode(params: Mapping[str, Any]) -> str:
    """The attitude reference mode, ``reference.mode``: ``slew`` (default) or ``step``."""
    return check_parameter("reference.mode", params.get("reference.mode", "slew"))


def _pick(params: Mapping[str, Any], name: str, default: Any) -> Any:
    return validate_gain(name, params[name]) if name in params else default


def position_gains_from_params(params: Mapping[str, Any], base: PositionGains | None = None) -> PositionGains:
    """PositionGains from flattened ``position_controller`` parameters; missing keys keep ``base``."""
    base = base or PositionGains()
    return replace(
        base,
        damping_ratio=_pick(params, "damping_ratio", base.damping_ratio),
        natural_frequency=_pick(params, "natural_frequency", base.natural_frequency),
        integral_gain=_pick(params, "integral_gain", base.integral_gain),
        integral_limit=_pick(params, "integral_limit", base.integral_limit),
    )


def attitude_gains_from_params(params: Mapping[str, Any], base: AttitudeGains | None = None) -> AttitudeGains:
    """AttitudeGains from flattened ``attitude_controller`` parameters; missing keys keep ``base``."""
    base = base or AttitudeGains()
    return replace(
        base,
        rate_gain=_pick(params, "rate_gain", base.rate_gain),
        attitude_gain=_pick(params, "attitude_gain", base.attitude_gain),
    )

"""Controller parameters: validation of every gain and limit, and gains from flattened ROS 2 parameters."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hexrotor_control.control.laws import AttitudeGains, PositionGains

# ---------------------------------------------------------------- parameters
# name -> (lower bound, bound is exclusive, 3-vector allowed, kind)
_RULES: dict[str, tuple[float, bool, bool, str]] = {
    "damping_ratio": (0.0, False, False, "number"),
    "natural_frequency": (0.0, True, False, "number"),
    "integral_gain": (0.0, False, False, "number"),
    "integral_limit": (0.0, False, False, "number"),
    "rate_gain": (0.0, True, True, "number"),  # d > 0: eq. 58 divides by it
    "attitude_gain": (0.0, False, True, "number"),
    "slew.max_rate": (0.0, True, False, "number"),
    "slew.max_acceleration": (0.0, True, False, "number"),
}


PARAMETER_NAMES: tuple[str, ...] = tuple(_RULES)


def validate_gain(name: str, value: Any) -> float | bool | np.ndarray:
    """Check one controller parameter (e.g. a live ROS parameter change); ValueError names it.

    Numbers must be finite and within bounds (d, c, rates > 0; xi, e, k_i, limits >= 0);
    ``rate_gain`` and ``attitude_gain`` may be 3-vectors (body axes).
    """
    if name not in _RULES:
        raise ValueError(f"{name}: unknown controller parameter (known: {', '.join(PARAMETER_NAMES)})")
    low, exclusive, vector_ok, kind = _RULES[name]
    if kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{name}: expected true or false, got {value!r}")
        return bool(value)
    if isinstance(value, (bool, np.bool_, str)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if array.ndim == 0:
        pass
    elif vector_ok and array.shape == (3,):
        pass
    else:
        shape = "a number or 3 numbers" if vector_ok else "a number"
        raise ValueError(f"{name}: expected {shape}, got {value!r}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if np.any(array <= low) if exclusive else np.any(array < low):
        relation = ">" if exclusive else ">="
        raise ValueError(f"{name}: must be {relation} {low:g}, got {value!r}")
    return float(array) if array.ndim == 0 else array.copy()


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


def control_params_path() -> Path:
    """The shipped ``config/control.yaml``."""
    from hexrotor_control.model.params import config_dir

    return config_dir() / "control.yaml"


def load_control_params(node_name: str, path: str | Path | None = None) -> dict[str, Any]:
    """Flattened parameters of ``node_name`` (``position_controller`` / ``attitude_controller``)."""
    from hexrotor_control.model.params import read_params_file

    params = read_params_file(path or control_params_path(), node_name)
    for name, value in params.items():
        if name in _RULES:
            validate_gain(name, value)
    return params

"""Failsafe settings, validated from flattened parameters (``failsafe.*``, config/allocator.yaml)."""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from hexrotor_control.control.laws import AttitudeGains, PositionGains
from hexrotor_control.control.stability import check_attitude_gains, check_position_gains, loop_stability
from hexrotor_control.model.validators import ParameterError, boolean, number

PREFIX = "failsafe."


@dataclass(frozen=True)
class FailsafeConfig:
    """Every number of the failsafe state machine and its fallbacks (units in the field comments)."""

    hold_time: float = 5.0  # s: hold position and attitude this long before landing
    land_speed: float = 0.5  # m/s: descent speed of a closed-loop landing
    odometry_grace: float = 0.2  # s: last command kept after odometry went stale, then open-loop descent
    progress_timeout: float = 0.5  # s: inputs arriving but no allocation made this long -> fault
    # land detector (closed loop): the landing reference this far below the vehicle while its speed
    # stays below land_detect_speed for land_detect_time -> landed, motors off
    land_detect_gap: float = 0.3  # m
    land_detect_speed: float = 0.15  # m/s
    land_detect_time: float = 0.5  # s
    # open-loop descent (no odometry)
    descent_touchdown_speed: float = 0.7  # m/s: aimed-for touchdown speed above the fence floor
    descent_brake_acceleration: float = 1.0  # m/s^2: the last known velocity is braked at this
    descent_max_time: float = 60.0  # s: motors off after this long in any case
    # fallback controllers (fully actuated: eq. 53 and eq. 55/58/59 with these gains)
    position_damping: float = 1.0  # xi
    position_frequency: float = 1.2  # c, rad/s
    attitude_gain: float = 3.0  # e, 1/s
    rate_gain: float = 6.0  # d, 1/s
    # thrust-axis fallback after a rotor failure: tilt of the thrust axis, PD per unit inertia
    tilt_gain: float = 20.0  # 1/s^2
    tilt_rate_gain: float = 9.0  # 1/s
    tilt_lookahead: float = 0.2  # s: the tilt is controlled at the attitude this far ahead (motor lag + latency)
    # rotor-failure detection: |measured - expected| above this share of the command range ...
    rotor_detect: bool = True
    rotor_detect_threshold: float = 0.15
    rotor_detect_time: float = 0.05  # s ... for this long -> the rotor has failed

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in (bool, "bool"):
                boolean(PREFIX + f.name, value)
            else:
                low, high, exclusive = _BOUNDS[f.name]
                number(PREFIX + f.name, value, minimum=low, exclusive=exclusive, maximum=high)


# name -> (minimum, maximum, minimum exclusive)
_BOUNDS: dict[str, tuple[float, float, bool]] = {
    "hold_time": (0.0, 120.0, False),
    "land_speed": (0.1, 3.0, False),
    "odometry_grace": (0.0, 2.0, False),
    "progress_timeout": (0.0, 2.0, True),
    "land_detect_gap": (0.05, 2.0, False),
    "land_detect_speed": (0.01, 1.0, False),
    "land_detect_time": (0.0, 5.0, True),
    "descent_touchdown_speed": (0.1, 2.0, False),
    "descent_brake_acceleration": (0.1, 5.0, False),
    "descent_max_time": (1.0, 600.0, False),
    "position_damping": (0.3, 3.0, False),
    "position_frequency": (0.1, 5.0, False),
    "attitude_gain": (0.1, 20.0, False),
    "rate_gain": (0.1, 30.0, False),
    "tilt_gain": (1.0, 400.0, False),
    "tilt_rate_gain": (1.0, 60.0, False),
    "tilt_lookahead": (0.0, 0.5, False),
    "rotor_detect_threshold": (0.02, 1.0, False),
    "rotor_detect_time": (0.0, 1.0, False),
}


def default_failsafe_params() -> dict[str, Any]:
    """``failsafe.*`` defaults (the config file's values win when a node declares them)."""
    defaults = FailsafeConfig()
    return {PREFIX + f.name: getattr(defaults, f.name) for f in fields(FailsafeConfig)}


def failsafe_config_from_params(params: Mapping[str, Any]) -> FailsafeConfig:
    """FailsafeConfig from flattened parameters; missing keys keep the defaults; ValueError names a bad one."""
    values = {f.name: params[PREFIX + f.name] for f in fields(FailsafeConfig) if PREFIX + f.name in params}
    return FailsafeConfig(**values)


def check_fallback_gains(config: FailsafeConfig, motor_time_constant: float) -> None:
    """The fallback's loops with the airframe's motor lag must be stable with margin, like the
    controllers' (control/stability.py); the thrust-axis tilt loop, per unit inertia with the lag:
    tau s^3 + s^2 + k_d s + k_p. ParameterError names the gains."""
    try:
        check_position_gains(PositionGains(damping_ratio=config.position_damping,
                                           natural_frequency=config.position_frequency), motor_time_constant)
        check_attitude_gains(AttitudeGains(rate_gain=config.rate_gain, attitude_gain=config.attitude_gain),
                             motor_time_constant)
    except ValueError as exc:
        raise ParameterError(f"{PREFIX}: fallback gains: {exc}") from None
    tilt = loop_stability(np.array([motor_time_constant, 1.0, config.tilt_rate_gain, config.tilt_gain]))
    if not tilt.stable_with_margin:
        raise ParameterError(f"{PREFIX}tilt_gain={config.tilt_gain:g}, {PREFIX}tilt_rate_gain={config.tilt_rate_gain:g}: "
                             f"the tilt loop with the {motor_time_constant:g} s motor lag is {tilt.describe()}")

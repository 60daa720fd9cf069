"""Closed-loop poles of the two control loops with the motor lag, and gain checks against them (no rclpy).

Translational loop per axis (eq. 53 on eq. 52, the force through a first-order motor lag
1 / (tau s + 1); an integral term k_i / s adds a pole)::

    tau s^3 + s^2 + 2 xi c s + c^2                        (tau = 0: eq. 54)
    tau s^4 + s^3 + 2 xi c s^2 + c^2 s + k_i              (k_i > 0)

Attitude loop per body axis, small angle: [q_m]_123 ~ (theta_d - theta) / 2, so eq. 55-59 with
w_d = 0 give theta'' = d (e/2 (theta_d - theta) - theta') (eq. 56 + Fig. 11), with the torque
lagged::

    tau s^3 + s^2 + d s + d e / 2

*Stable with margin*: every pole has a negative real part and a damping ratio -Re p / |p| of
at least :data:`MIN_POLE_DAMPING`. A gain of zero switches its loop off (k_i = 0: no integral
pole; e = 0: only the rate loop is closed), so the pole it would leave at the origin is not
counted. The model leaves out the sampling of the controllers and the command limits: passing
is necessary for a flyable gain set, not sufficient.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from hexrotor_control.control.laws import AttitudeGains, PositionGains
from hexrotor_control.model.validators import ParameterError

# Smallest damping ratio any closed-loop pole may have. Table 3's own lagged attitude loop has a
# dominant pair at 0.217 (48 % overshoot in a step, as flown in Sec. VIII.C), so 0.2 would leave
# its attitude_gain an 8 % margin; 0.1 leaves Table 3 a factor ~1.8 in attitude_gain, ~4 in
# rate_gain either way and ~7.6 in natural_frequency, and still refuses an oscillation that
# decays by less than half per cycle (natural_frequency 100 is unstable, rate_gain 1000 has 0.034).
MIN_POLE_DAMPING = 0.1

_SEARCH_FACTORS = np.geomspace(1e-4, 1e4, 161)  # relative values tried for the allowed region
_BISECTIONS = 40


def translational_polynomial(damping_ratio: float, natural_frequency: float, motor_time_constant: float = 0.0,
                             integral_gain: float = 0.0) -> np.ndarray:
    """tau s^3 + s^2 + 2 xi c s + c^2 (eq. 54 for tau = 0); times s, plus k_i, with an integral gain."""
    c = natural_frequency
    # eq. 53 on eq. 52: s^2 + 2 xi c s + c^2, lagged
    poly = _with_lag([1.0, 2.0 * damping_ratio * c, c * c], motor_time_constant)
    if integral_gain < 0.0:
        raise ValueError("integral gain cannot be negative")
    if integral_gain == 0.0:
        return poly
    return np.append(poly, integral_gain)  # s P(s) + k_i: the integral of the position error


def attitude_polynomial(rate_gain: float, attitude_gain: float, motor_time_constant: float = 0.0) -> np.ndarray:
    """tau s^3 + s^2 + d s + d e / 2 (eq. 56 + Fig. 11 outer loop, small angle)."""
    # eq. 55/58/59 on eq. 48, small angle: s^2 + d s + d e / 2, lagged
    return _with_lag([1.0, rate_gain, rate_gain * attitude_gain / 2.0], motor_time_constant)


def _with_lag(second_order: list[float], tau: float) -> np.ndarray:
    if tau < 0.0:
        raise ValueError("motor time constant cannot be negative")
    poly = np.asarray(second_order, dtype=float)
    if tau == 0.0:
        return poly
    # s^2 (tau s + 1) + a1 s + a0
    return np.array([tau, poly[0], poly[1], poly[2]])


@dataclass(frozen=True)
class LoopStability:
    """The closed-loop poles of one loop and the smallest damping ratio among them."""

    poles: np.ndarray
    min_damping: float

    @property
    def stable(self) -> bool:
        return bool(np.all(self.poles.real < 0.0))

    @property
    def stable_with_margin(self) -> bool:
        return self.stable and self.min_damping >= MIN_POLE_DAMPING

    def describe(self) -> str:
        """``unstable (poles ...)`` or ``damped too little (...)``, for an error message."""
        poles = _format_poles(self.poles)
        if not self.stable:
            return f"unstable (poles {poles})"
        return f"damped too little (smallest pole damping {self.min_damping:.3g} < {MIN_POLE_DAMPING:g}; poles {poles})"


def loop_stability(polynomial: np.ndarray) -> LoopStability:
    """Poles of a characteristic polynomial (highest power first; a switched-off loop's zero constant
    term is dropped) and their smallest damping ratio -Re p / |p|."""
    poly = np.trim_zeros(np.asarray(polynomial, dtype=float), "b")
    poles = np.roots(poly)
    damping = -poles.real / np.maximum(np.abs(poles), np.finfo(float).tiny)  # a pole at 0: 0
    return LoopStability(poles=poles, min_damping=float(damping.min()) if damping.size else 1.0)


def position_loop_stability(gains: PositionGains, motor_time_constant: float) -> LoopStability:
    """The lagged translational loop of ``gains`` (every axis is the same)."""
    return loop_stability(translational_polynomial(gains.damping_ratio, gains.natural_frequency,
                                                   motor_time_constant, gains.integral_gain))


def attitude_loop_stability(gains: AttitudeGains, motor_time_constant: float) -> list[LoopStability]:
    """The lagged attitude loop of each body axis x, y, z of ``gains``."""
    d, e = _per_axis(gains)
    return [loop_stability(attitude_polynomial(float(d[i]), float(e[i]), motor_time_constant)) for i in range(3)]


def _per_axis(gains: AttitudeGains) -> tuple[np.ndarray, np.ndarray]:
    """d and e of each body axis (a scalar gain is the same on every axis)."""
    d, e = (np.broadcast_to(np.asarray(g, dtype=float), (3,)) for g in (gains.rate_gain, gains.attitude_gain))
    return d, e


def check_position_gains(gains: PositionGains, motor_time_constant: float) -> None:
    """ParameterError naming the gains, the poles and the allowed region unless the lagged
    translational loop is stable with margin."""
    values = {"natural_frequency": gains.natural_frequency, "damping_ratio": gains.damping_ratio,
              "integral_gain": gains.integral_gain}

    def passes(trial: dict[str, float]) -> bool:
        return loop_stability(translational_polynomial(trial["damping_ratio"], trial["natural_frequency"],
                                                       motor_time_constant, trial["integral_gain"])).stable_with_margin

    _check(values, passes, position_loop_stability(gains, motor_time_constant), "the position loop",
           motor_time_constant)


def check_attitude_gains(gains: AttitudeGains, motor_time_constant: float) -> None:
    """ParameterError naming the gains (and the body axis of a per-axis gain), the poles and the
    allowed region unless the lagged attitude loop of every axis is stable with margin."""
    per_axis = not (np.ndim(gains.rate_gain) == 0 and np.ndim(gains.attitude_gain) == 0)
    d, e = _per_axis(gains)

    for i, loop in enumerate(attitude_loop_stability(gains, motor_time_constant)):
        if loop.stable_with_margin:
            continue
        axis = "xyz"[i]
        rate_name, attitude_name = (f"{n} ({axis})" if per_axis else n for n in ("rate_gain", "attitude_gain"))

        def passes(trial: dict[str, float], rate_name: str = rate_name, attitude_name: str = attitude_name) -> bool:
            return loop_stability(attitude_polynomial(trial[rate_name], trial[attitude_name],
                                                      motor_time_constant)).stable_with_margin

        where = f"the attitude loop ({axis} axis)" if per_axis else "the attitude loop"
        _check({rate_name: float(d[i]), attitude_name: float(e[i])}, passes, loop, where, motor_time_constant)


def _check(values: dict[str, float], passes: Callable[[dict[str, float]], bool], loop: LoopStability,
           where: str, motor_time_constant: float) -> None:
    """Raise for a loop that fails: the message leads with the gain whose smallest change fixes it."""
    if loop.stable_with_margin:
        return
    fixes = []  # (how far, name, region)
    for name, value in values.items():
        if value <= 0.0:
            continue  # a switched-off gain is not proposed as the fix
        interval = _allowed_interval(lambda v, name=name: passes({**values, name: v}), value)
        if interval is not None:
            low, high, bounded_below, bounded_above = interval
            nearest = low if value < low else high
            fixes.append((abs(math.log(nearest / value)), name, _region(name, low, high, bounded_below, bounded_above)))
    fixes.sort()
    names = [name for _, name, _ in fixes] + [name for name in values if name not in {f[1] for f in fixes}]
    given = f"{names[0]}={values[names[0]]:.6g} with " + ", ".join(f"{n}={values[n]:.6g}" for n in names[1:])
    lag = f"with the {motor_time_constant:g} s motor lag" if motor_time_constant > 0.0 else "without motor lag"
    if fixes:
        allowed = f"stable with margin (every pole damped >= {MIN_POLE_DAMPING:g}) for " + ", or ".join(
            region for _, _, region in fixes) + " (the others as given)"
    else:
        allowed = f"no change of a single gain makes every pole damped >= {MIN_POLE_DAMPING:g}"
    raise ParameterError(f"{given}: {where} {lag} is {loop.describe()}; {allowed}")


def _allowed_interval(passes: Callable[[float], bool], value: float) -> tuple[float, float, bool, bool] | None:
    """The passing interval of one gain nearest to ``value`` (searched from 1e-4 to 1e4 times it):
    (low, high, low is a real bound, high is a real bound), each end refined to a passing value."""
    trials = value * _SEARCH_FACTORS
    ok = np.array([passes(float(v)) for v in trials])
    if not ok.any():
        return None
    good = np.flatnonzero(ok)
    start = good[np.argmin(np.abs(good - np.searchsorted(trials, value)))]
    low_i = high_i = start
    while low_i > 0 and ok[low_i - 1]:
        low_i -= 1
    while high_i < len(trials) - 1 and ok[high_i + 1]:
        high_i += 1
    low, high = float(trials[low_i]), float(trials[high_i])
    bounded_below, bounded_above = low_i > 0, high_i < len(trials) - 1
    if bounded_below:
        low = _bisect(passes, float(trials[low_i - 1]), low)
    if bounded_above:
        high = _bisect(passes, float(trials[high_i + 1]), high)
    return low, high, bounded_below, bounded_above


def _bisect(passes: Callable[[float], bool], failing: float, passing: float) -> float:
    """A passing value next to the boundary between ``failing`` and ``passing`` (bisection in log)."""
    for _ in range(_BISECTIONS):
        middle = math.sqrt(failing * passing)
        if passes(middle):
            passing = middle
        else:
            failing = middle
    return passing


def _region(name: str, low: float, high: float, bounded_below: bool, bounded_above: bool) -> str:
    low_text, high_text = _inward(low, up=True), _inward(high, up=False)
    if bounded_below and bounded_above:
        return f"{low_text} <= {name} <= {high_text}"
    if bounded_above:
        return f"{name} <= {high_text}"
    if bounded_below:
        return f"{name} >= {low_text}"
    return f"any {name}"


def _inward(value: float, up: bool) -> str:
    """``value`` to 3 significant digits, rounded into the allowed region (up for a lower bound)."""
    scale = 10.0 ** (math.floor(math.log10(value)) - 2)
    rounded = (math.ceil if up else math.floor)(value / scale) * scale
    return f"{rounded:.3g}"


def _format_poles(poles: np.ndarray) -> str:
    parts = []
    for pole in sorted(poles, key=lambda p: (-p.real, -p.imag)):
        if pole.imag < -1e-12:
            continue
        parts.append(f"{pole.real:.3g}±{pole.imag:.3g}j" if pole.imag > 1e-12 else f"{pole.real:.3g}")
    return ", ".join(parts)

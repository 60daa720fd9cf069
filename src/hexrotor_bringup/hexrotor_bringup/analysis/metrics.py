"""Step-response metrics and damping ratio / natural frequency estimators.

Two estimators of (zeta, omega_n):

- :func:`second_order_from_peak`: classical, from the first peak -- overshoot M gives
  zeta = -ln M / sqrt(pi^2 + ln^2 M), the peak time t_p gives omega_n = pi / (t_p sqrt(1 - zeta^2)).
  Exact for a pure second-order loop; biased when a third (lag) pole is present.
- :func:`fit_second_order`: least-squares fit of the step response of
  K omega_n^2 p / ((s^2 + 2 zeta omega_n s + omega_n^2)(s + p)) (``extra_pole=True``,
  the dominant pair plus one real pole, e.g. the motor lag) or of the pure pair
  (``extra_pole=False``), started from the classical estimate. On an all-pole
  third-order response it recovers the dominant pair (see test_metrics.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal


@dataclass(frozen=True)
class StepMetrics:
    """Overshoot (fraction of the step), peak time and 2 % settling time (s, from the step), final error."""

    overshoot: float
    peak_time: float
    settling_time: float
    steady_state_error: float
    final_value: float


@dataclass(frozen=True)
class SecondOrderFit:
    """zeta, omega_n (rad/s) of the dominant pair; extra real pole (rad/s, inf if none); DC gain; RMS residual."""

    damping_ratio: float
    natural_frequency: float
    extra_pole: float
    gain: float
    rms_residual: float


def _arrays(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    if t.size != y.size or t.size < 3:
        raise ValueError("t and y must be equally long, at least 3 samples")
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("t must be strictly increasing")
    return t, y


def normalized_step(y: np.ndarray, initial: float, target: float) -> np.ndarray:
    """(y - initial) / (target - initial): 0 before, 1 at the target."""
    step = float(target) - float(initial)
    if step == 0.0:
        raise ValueError("target equals initial: no step")
    return (np.asarray(y, dtype=float) - float(initial)) / step


def final_value(y: np.ndarray, tail: float = 0.05) -> float:
    """Mean of the last ``tail`` fraction of the samples (at least one)."""
    y = np.asarray(y, dtype=float).reshape(-1)
    count = max(1, int(round(tail * y.size)))
    return float(np.mean(y[-count:]))


def overshoot(y: np.ndarray, initial: float = 0.0, target: float = 1.0) -> float:
    """Peak excursion beyond the target, as a fraction of the step (0 if none)."""
    return max(0.0, float(np.max(normalized_step(y, initial, target))) - 1.0)


def peak_time(t: np.ndarray, y: np.ndarray, initial: float = 0.0, target: float = 1.0, step_time: float = 0.0) -> float:
    """Time from the step to the first maximum of the normalized response (parabola-refined)."""
    t, y = _arrays(t, y)
    z = normalized_step(y, initial, target)
    index = int(np.argmax(z))
    if 0 < index < z.size - 1:  # refine with a parabola through the three samples
        t0, t1, t2 = t[index - 1 : index + 2]
        z0, z1, z2 = z[index - 1 : index + 2]
        denom = (t0 - t1) * (t0 - t2) * (t1 - t2)
        a = (t2 * (z1 - z0) + t1 * (z0 - z2) + t0 * (z2 - z1)) / denom
        b = (t2 * t2 * (z0 - z1) + t1 * t1 * (z2 - z0) + t0 * t0 * (z1 - z2)) / denom
        if a < 0.0:
            return float(-b / (2.0 * a)) - step_time
    return float(t[index]) - step_time


def settling_time(t: np.ndarray, y: np.ndarray, initial: float = 0.0, target: float = 1.0, band: float = 0.02, step_time: float = 0.0) -> float:
    """Time from the step after which |y - target| stays within ``band`` of the step size.

    The crossing into the band is interpolated linearly; ``inf`` if the last sample is outside.
    """
    t, y = _arrays(t, y)
    error = np.abs(normalized_step(y, initial, target) - 1.0)
    outside = np.nonzero(error > band)[0]
    if outside.size == 0:
        return max(float(t[0]) - step_time, 0.0)
    last = int(outside[-1])
    if last == t.size - 1:
        return math.inf
    e0, e1 = error[last], error[last + 1]
    crossing = t[last] + (t[last + 1] - t[last]) * (e0 - band) / (e0 - e1)
    return float(crossing) - step_time


def rise_time(t: np.ndarray, y: np.ndarray, initial: float = 0.0, target: float = 1.0,
              low: float = 0.1, high: float = 0.9) -> float:
    """Time from the first crossing of ``low`` to the first crossing of ``high`` (fractions of the
    step, default 10 % -> 90 %), each interpolated linearly; ``inf`` if ``high`` is never reached."""
    t, y = _arrays(t, y)
    z = normalized_step(y, initial, target)

    def crossing(level: float) -> float:
        above = np.flatnonzero(z >= level)
        if above.size == 0:
            return math.inf
        i = int(above[0])
        if i == 0:
            return float(t[0])
        return float(t[i - 1] + (t[i] - t[i - 1]) * (level - z[i - 1]) / (z[i] - z[i - 1]))

    end = crossing(high)
    return end - crossing(low) if math.isfinite(end) else math.inf


def steady_state_error(y: np.ndarray, target: float, tail: float = 0.05) -> float:
    """target - final value (mean of the last ``tail`` of the samples)."""
    return float(target) - final_value(y, tail)


def step_metrics(t: np.ndarray, y: np.ndarray, initial: float = 0.0, target: float = 1.0, band: float = 0.02, step_time: float = 0.0) -> StepMetrics:
    """All of the above for one step response."""
    return StepMetrics(
        overshoot=overshoot(y, initial, target),
        peak_time=peak_time(t, y, initial, target, step_time),
        settling_time=settling_time(t, y, initial, target, band, step_time),
        steady_state_error=steady_state_error(y, target),
        final_value=final_value(y),
    )


def second_order_from_peak(overshoot_fraction: float, peak: float) -> tuple[float, float]:
    """Classical (zeta, omega_n) from overshoot M and peak time t_p of an underdamped pair."""
    if not (overshoot_fraction > 0.0 and peak > 0.0):
        raise ValueError("need a positive overshoot and peak time (underdamped response)")
    log_m = math.log(overshoot_fraction)
    zeta = -log_m / math.sqrt(math.pi**2 + log_m**2)
    return zeta, math.pi / (peak * math.sqrt(1.0 - zeta * zeta))


def all_pole_step(polynomial: np.ndarray, t: np.ndarray, gain: float = 1.0) -> np.ndarray:
    """Step response at times ``t`` >= 0 (from the step) of gain * a0 / polynomial(s): DC gain ``gain``.

    ``polynomial`` holds the coefficients, highest power first, a0 last (numpy order)."""
    poly = np.asarray(polynomial, dtype=float)
    tau = np.asarray(t, dtype=float)
    prepend = tau[0] > 0.0  # signal.step starts its simulation at T[0]
    grid = np.concatenate([[0.0], tau]) if prepend else tau
    _, out = signal.step((np.array([gain * poly[-1]]), poly), T=grid)
    return out[1:] if prepend else out


def _all_pole_step(tau: np.ndarray, zeta: float, w: float, p: float, gain: float) -> np.ndarray:
    """Step response at ``tau`` >= 0 of gain w^2 / ((s^2 + 2 zeta w s + w^2)(s / p + 1))."""
    den = np.array([1.0, 2.0 * zeta * w, w * w])
    if math.isfinite(p):
        den = np.polymul(den, [1.0 / p, 1.0])
    return all_pole_step(den, tau, gain)


def fit_second_order(
    t: np.ndarray,
    y: np.ndarray,
    initial: float = 0.0,
    target: float = 1.0,
    step_time: float = 0.0,
    extra_pole: bool = True,
) -> SecondOrderFit:
    """Least-squares (zeta, omega_n) of the dominant pair (plus one real pole if ``extra_pole``).

    Samples before ``step_time`` are ignored; the DC gain is fitted too (steady-state error allowed).
    """
    t, y = _arrays(t, y)
    keep = t >= step_time
    tau, z = t[keep] - step_time, normalized_step(y[keep], initial, target)
    try:
        zeta0, w0 = second_order_from_peak(overshoot(z), peak_time(tau, z))
    except ValueError:
        zeta0, w0 = 0.9, 4.0 / max(settling_time(tau, z), 1e-3)
    if not (math.isfinite(w0) and w0 > 0.0):  # never settled / no usable estimate: start at 1 rad/s
        w0 = 1.0
    if not math.isfinite(zeta0):
        zeta0 = 0.9

    def response(x: np.ndarray) -> np.ndarray:
        pole = math.exp(x[3]) if extra_pole else math.inf  # x = (zeta, log w, gain[, log p])
        return _all_pole_step(tau, x[0], math.exp(x[1]), pole, x[2])

    x0 = [min(max(zeta0, 0.02), 1.9), math.log(w0), final_value(z) or 1.0]
    lower, upper = [0.0, -10.0, -np.inf], [2.0, 10.0, np.inf]
    if extra_pole:
        x0.append(math.log(10.0 * w0))
        lower.append(-10.0)
        upper.append(12.0)
    result = optimize.least_squares(lambda x: response(x) - z, x0, bounds=(lower, upper), xtol=1e-12, ftol=1e-12, gtol=1e-12)
    x = result.x
    residual = float(np.sqrt(np.mean(result.fun**2)))
    return SecondOrderFit(
        damping_ratio=float(x[0]),
        natural_frequency=float(math.exp(x[1])),
        extra_pole=float(math.exp(x[3])) if extra_pole else math.inf,
        gain=float(x[2]),
        rms_residual=residual,
    )

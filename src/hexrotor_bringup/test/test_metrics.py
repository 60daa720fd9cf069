"""metrics.py: step metrics and the (zeta, omega_n) estimators on synthetic responses."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_bringup.analysis import linear_theory, metrics
from hypothesis import given, settings
from hypothesis import strategies as st

SETTINGS = settings(deadline=None, derandomize=True, max_examples=15)


def second_order(t: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    wd = wn * math.sqrt(1 - zeta * zeta)
    return 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta * zeta) * np.sin(wd * t))


def test_metrics_of_pure_second_order() -> None:
    zeta, wn = 0.5, 2.0
    t = np.linspace(0.0, 15.0, 15001)
    y = 3.0 + 2.0 * second_order(t, zeta, wn)  # step from 3 to 5
    m = metrics.step_metrics(t, y, initial=3.0, target=5.0)
    assert m.overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), abs=1e-6)
    assert m.peak_time == pytest.approx(math.pi / (wn * math.sqrt(1 - zeta**2)), abs=1e-5)
    # 2 % settling: the last time |y - 1| crosses 0.02, found on a fine grid
    fine = np.linspace(0.0, 15.0, 1_500_001)
    outside = np.nonzero(np.abs(second_order(fine, zeta, wn) - 1.0) > 0.02)[0]
    assert m.settling_time == pytest.approx(fine[outside[-1]], abs=1e-3)
    assert abs(m.steady_state_error) < 1e-5 and m.final_value == pytest.approx(5.0, abs=1e-5)


def test_steady_state_error_and_no_settling() -> None:
    t = np.linspace(0.0, 10.0, 101)
    assert metrics.steady_state_error(np.full(101, 0.9), 1.0) == pytest.approx(0.1)
    assert metrics.settling_time(t, np.full(101, 0.9)) == math.inf
    assert metrics.overshoot(np.linspace(0, 1, 50)) == 0.0
    with pytest.raises(ValueError):
        metrics.second_order_from_peak(0.0, 1.0)
    with pytest.raises(ValueError):
        metrics.step_metrics(t, t, 1.0, 1.0)


def test_step_time_offset() -> None:
    t = np.linspace(0.0, 12.0, 12001)
    y = np.where(t >= 2.0, second_order(np.maximum(t - 2.0, 0.0), 0.6, 1.5), 0.0)
    m = metrics.step_metrics(t, y, step_time=2.0)
    assert m.peak_time == pytest.approx(math.pi / (1.5 * math.sqrt(1 - 0.36)), abs=1e-4)
    fit = metrics.fit_second_order(t, y, step_time=2.0, extra_pole=False)
    assert fit.damping_ratio == pytest.approx(0.6, abs=1e-4) and fit.natural_frequency == pytest.approx(1.5, rel=1e-4)


@SETTINGS
@given(st.floats(0.15, 0.9), st.floats(0.5, 5.0))
def test_classical_estimator_exact_on_second_order(zeta: float, wn: float) -> None:
    t = np.linspace(0.0, 12.0 / (zeta * wn), 20001)
    m = metrics.step_metrics(t, second_order(t, zeta, wn))
    z, w = metrics.second_order_from_peak(m.overshoot, m.peak_time)
    assert z == pytest.approx(zeta, abs=1e-4) and w == pytest.approx(wn, rel=1e-4)


@pytest.mark.parametrize(
    "loop",
    [linear_theory.translational_loop(), linear_theory.attitude_loop()],
    ids=["translational", "attitude"],
)
def test_fit_recovers_dominant_pair_of_lagged_loop(loop: linear_theory.LoopTheory) -> None:
    """The 3rd-order loops with the 0.1 s lag: zeta within +-0.005, omega_n within 1 %."""
    t = np.linspace(0.0, 25.0, 2501)
    y = metrics.all_pole_step(loop.polynomial, t)
    fit = metrics.fit_second_order(t, y)
    assert abs(fit.damping_ratio - loop.damping_ratio) < 0.005
    assert abs(fit.natural_frequency / loop.natural_frequency - 1.0) < 0.01
    assert fit.extra_pole == pytest.approx(-np.real(loop.poles[np.argmin(np.real(loop.poles))]), rel=0.01)
    # with 0.2 % measurement noise (seeded) it still holds
    noisy = y + 0.002 * np.random.default_rng(7).standard_normal(t.size)
    fit = metrics.fit_second_order(t, noisy)
    assert abs(fit.damping_ratio - loop.damping_ratio) < 0.005
    assert abs(fit.natural_frequency / loop.natural_frequency - 1.0) < 0.01


def test_classical_estimator_is_biased_by_the_lag() -> None:
    """Overshoot/peak-time readings of the lagged attitude loop: ~0.225 / 1.94, not 0.217 / 2.08."""
    loop = linear_theory.attitude_loop()
    t = np.linspace(0.0, 25.0, 25001)
    m = metrics.step_metrics(t, metrics.all_pole_step(loop.polynomial, t))
    z, w = metrics.second_order_from_peak(m.overshoot, m.peak_time)
    assert z == pytest.approx(0.2251, abs=1e-3) and w == pytest.approx(1.944, abs=2e-3)
    assert m.overshoot == pytest.approx(0.484, abs=1e-3)


def test_model_step_matches_theory() -> None:
    t = np.linspace(0.0, 10.0, 501)
    np.testing.assert_allclose(metrics.all_pole_step([1.0, 2 * 0.4 * 1.3, 1.3**2], t), second_order(t, 0.4, 1.3), atol=1e-9)
    np.testing.assert_allclose(metrics.all_pole_step([1.0, 2 * 0.4 * 1.3, 1.3**2], t[1:]), second_order(t[1:], 0.4, 1.3), atol=1e-9)

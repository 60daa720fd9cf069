"""linear_theory.py: the numbers simulations are compared with (docs/paper-notes.md)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_bringup.analysis import linear_theory as lt
from hexrotor_bringup.analysis.metrics import all_pole_step


def test_translational_without_lag_is_table3() -> None:
    loop = lt.translational_loop(motor_time_constant=0.0)
    assert loop.damping_ratio == pytest.approx(0.7)
    assert loop.natural_frequency == pytest.approx(2 * math.pi * 0.2)  # 1.257 rad/s


def test_translational_with_lag_reproduces_paper_069_14() -> None:
    """Sec. VIII.B reports zeta = 0.69, omega_n = 1.4: the dominant pair with the 0.1 s motor lag."""
    loop = lt.translational_loop()
    assert loop.damping_ratio == pytest.approx(0.6929, abs=5e-4)
    assert loop.natural_frequency == pytest.approx(1.3997, abs=5e-4)
    assert round(loop.damping_ratio, 2) == 0.69 and round(loop.natural_frequency, 1) == 1.4
    assert len(loop.poles) == 3 and np.all(loop.poles.real < 0)


def test_attitude_loop_theory_with_and_without_lag_differs_from_the_paper() -> None:
    """Small-angle attitude loop: no lag 0.316 / 1.987; lag 0.217 / 2.083; paper reports 0.25 / 1.85."""
    no_lag = lt.attitude_loop(motor_time_constant=0.0)
    assert no_lag.damping_ratio == pytest.approx(1 / math.sqrt(10))  # d / (2 sqrt(d e / 2)) = sqrt(d / 2e)
    assert no_lag.natural_frequency == pytest.approx(math.sqrt(2 * math.pi * 0.2 * 2 * math.pi / 2))
    lag = lt.attitude_loop()
    assert lag.damping_ratio == pytest.approx(0.2171, abs=5e-4)
    assert lag.natural_frequency == pytest.approx(2.0834, abs=5e-4)
    # neither matches 0.25 / 1.85 exactly; see test_metrics for the classical reading (0.225 / 1.94)
    assert abs(lag.damping_ratio - 0.25) > 0.02


def test_polynomials() -> None:
    np.testing.assert_allclose(lt.translational_polynomial(0.7, 2.0, 0.1), [0.1, 1.0, 2.8, 4.0])
    np.testing.assert_allclose(lt.attitude_polynomial(1.0, 4.0, 0.0), [1.0, 1.0, 2.0])
    with pytest.raises(ValueError):
        lt.translational_polynomial(0.7, 2.0, -0.1)


def test_overdamped_dominant_pair() -> None:
    loop = lt.dominant_pair(np.polymul([1.0, 1.0], [1.0, 4.0]))  # poles -1, -4
    assert loop.natural_frequency == pytest.approx(2.0) and loop.damping_ratio == pytest.approx(1.25)
    assert loop.overshoot == 0.0


def test_step_response_unit_dc_gain() -> None:
    t = np.linspace(0.0, 40.0, 401)
    y = all_pole_step(lt.attitude_polynomial(1.2566, 6.2832, 0.1), t)
    assert y[0] == pytest.approx(0.0) and y[-1] == pytest.approx(1.0, abs=1e-3)

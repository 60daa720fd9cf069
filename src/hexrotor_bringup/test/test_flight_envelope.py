"""The flight envelope flown by the in-process control chain (no ROS): far setpoints at the
configured speed, the fence held, and the paper's Sec. VIII maneuvers unchanged by the defaults."""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_bringup.analysis.attainable import max_force
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP, attitude_step_target
from hexrotor_control.control.envelope import default_envelope, vertical_acceleration_capacity
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude, reference_plane_normal
from hexrotor_control.model.params import airframe_path
from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process
from hexrotor_sim.sim_config import hover_state

FIXED = load_airframe(airframe_path("paper_hexrotor"))
ENVELOPE = default_envelope(FIXED)


def fly(target: np.ndarray, duration: float, envelope=ENVELOPE, airframe=FIXED, attitude=None) -> dict:
    level = level_attitude(0.0, airframe)
    q_d = level if attitude is None else attitude
    return fly_in_process(airframe, [Setpoint(0.0, np.asarray(target, float), q_d)], duration,
                          LoopSettings(envelope=envelope), initial=hover_state(airframe, START, level)).arrays()


def test_far_setpoint_is_flown_at_the_configured_speed_and_held_at_the_fence() -> None:
    trace = fly([1000.0, 0.0, 1000.0], 20.0)  # 1 km east and 1 km up: beyond the fence both ways
    v, p = trace["velocity"], trace["position"]
    horizontal = np.hypot(v[:, 0], v[:, 1])
    assert horizontal.max() <= ENVELOPE.max_speed_horizontal  # measured 4.99999999 m/s (no overshoot)
    assert horizontal.max() > 0.999 * ENVELOPE.max_speed_horizontal  # and it does cruise at it
    assert v[:, 2].max() <= ENVELOPE.max_speed_up  # measured 2.9999999 m/s
    assert v[:, 2].max() > 0.999 * ENVELOPE.max_speed_up
    np.testing.assert_allclose(p[-1], [50.0, 0.0, 30.0], atol=0.01)  # the fence corner, held
    overshoot = p.max(axis=0) - [50.0, 0.0, 30.0]
    assert overshoot[0] < 0.45 and overshoot[2] < 0.3  # eq. 53's own overshoot (xi 0.7 + motor lag): 0.37, 0.22 m
    assert all(trace["feasible"])


def test_setpoint_below_the_ground_descends_at_the_limit_and_stops_at_the_fence_floor() -> None:
    trace = fly([0.0, 0.0, -1000.0], 7.0)
    v, p = trace["velocity"], trace["position"]
    assert v[:, 2].min() >= -ENVELOPE.max_speed_down  # measured -1.4966 m/s
    assert p[:, 2].min() >= -1e-3  # z min of the fence is the ground: landed there, not below
    assert np.all(np.isfinite(p))


def test_absurd_setpoint_is_flown_to_the_fence_corner() -> None:
    trace = fly([1e300, -1e300, 1e300], 3.0)
    v = trace["velocity"]
    assert np.all(np.isfinite(trace["rotor_cmd"])) and all(trace["feasible"])
    assert np.hypot(v[:, 0], v[:, 1]).max() <= ENVELOPE.max_speed_horizontal
    assert np.all(v[-1, :2] * [1.0, -1.0] > 0.0)  # heading for (50, -50, 30)


def test_default_envelope_leaves_the_translation_step_unchanged() -> None:
    step = START + TRANSLATION_STEP  # Sec. VIII.B: peaks 1.26 m/s, 3.1 m/s^2 commanded at the onset
    limited, plain = fly(step, 8.0), fly(step, 8.0, envelope=None)
    np.testing.assert_allclose(limited["position"], plain["position"], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(limited["rotor_cmd"], plain["rotor_cmd"], rtol=1e-12, atol=1e-9)


def test_default_envelope_leaves_the_attitude_step_unchanged() -> None:
    variable = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
    target = attitude_step_target(variable)  # Sec. VIII.C: peak body rate 1.30 rad/s
    envelope = default_envelope(variable)
    limited = fly(START, 6.0, envelope=envelope, airframe=variable, attitude=target)
    plain = fly(START, 6.0, envelope=None, airframe=variable, attitude=target)
    np.testing.assert_allclose(limited["position"], plain["position"], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(limited["attitude"], plain["attitude"], rtol=0.0, atol=1e-12)
    assert np.linalg.norm(plain["body_rate"], axis=1).max() < envelope.max_attitude_rate


@pytest.mark.parametrize("name", ["paper_hexrotor", "paper_hexrotor_variable_pitch", "face_centred_phi45"])
def test_vertical_capacity_bounds_the_attainable_force(name: str) -> None:
    airframe = load_airframe(airframe_path(name))
    up, _ = vertical_acceleration_capacity(airframe)
    attainable = max_force(airframe, reference_plane_normal(airframe))  # with zero torque (an LP)
    assert attainable / airframe.mass - airframe.gravity <= up * (1.0 + 1e-6)  # variable pitch: a bisection
    assert attainable / airframe.mass - airframe.gravity > 0.9 * up  # and the bound is close

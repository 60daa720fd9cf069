"""Faults flown in-process through the allocator's supervisor (hexrotor_sim.supervised_loop).

The same faults as the system tests (test/test_system_safety.py), without DDS: hovering at 2 m,
then the fault; what is pinned is the outcome - touchdown speed, altitude lost before a landing
began, horizontal excursion, time to the first failsafe command - and the path of states.
"""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path, default_airframe_path
from hexrotor_control.safety.config import FailsafeConfig
from hexrotor_sim.closed_loop import Setpoint
from hexrotor_sim.command_loss import CommandLossConfig, CommandLossFailsafe
from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import RotorFailure, SimulationConfig, hover_state
from hexrotor_sim.supervised_loop import NEVER, Faults, fly_supervised, outcome

AIRFRAME = load_airframe(default_airframe_path())
LEVEL = level_attitude(0.0, AIRFRAME)
HOVER_AT = np.array([0.0, 0.0, 2.0])
FAULT = 2.0  # s
CONFIG = FailsafeConfig(hold_time=1.0)  # a short hold keeps the runs short; the default is 5 s
MAX_TOUCHDOWN = 1.0  # m/s (issue target: no fall faster than this)


def fly(faults: Faults, duration: float, sim_config: SimulationConfig | None = None, airframe=AIRFRAME,
        delay_periods: int = 0, config: FailsafeConfig = CONFIG):
    level = level_attitude(0.0, airframe)
    trace = fly_supervised(airframe, Setpoint(0.0, HOVER_AT, level), duration, faults, failsafe=config,
                           sim_config=sim_config, initial=hover_state(airframe, HOVER_AT, level),
                           delay_periods=delay_periods)
    return trace, outcome(trace, FAULT)


def path(trace) -> list[str]:
    return [target for _, _, target, _ in trace.transitions]


@pytest.mark.parametrize(("name", "faults", "states", "first_failsafe"), [
    ("controllers dead", Faults(controllers_dead=FAULT), ["nominal", "hold", "land", "landed"], 0.5),
    ("force stamped 1 ns off", Faults(force_stamp_offset=FAULT), ["nominal", "hold", "land", "landed"], 0.5),
    ("odometry stamp frozen", Faults(odometry_frozen=FAULT), ["nominal", "odometry_grace", "descent", "landed"], 0.75),
    ("odometry lost for good", Faults(odometry_gap=(FAULT, NEVER)), ["nominal", "odometry_grace", "descent", "landed"],
     0.75),
])
def test_a_fault_that_lasts_ends_in_a_slow_landing(name, faults, states, first_failsafe) -> None:
    trace, result = fly(faults, 18.0)  # the descent: motors off after the brake + 2 T_s + 1 s
    assert path(trace) == states, trace.transitions
    assert result.final_state == "landed"
    assert 0.2 < result.touchdown_speed <= MAX_TOUCHDOWN, result
    assert result.altitude_loss < 0.05 and result.excursion < 0.05, result  # held still until the landing
    assert result.first_failsafe == pytest.approx(first_failsafe, abs=0.02), result
    assert trace.position[-1][2] < 1e-3  # on the ground, motors off


@pytest.mark.parametrize(("name", "faults", "states"), [
    ("odometry gap of 1 s", Faults(odometry_gap=(FAULT, FAULT + 1.0)),
     ["nominal", "odometry_grace", "descent", "hold", "nominal"]),
    ("1 s of NaN force", Faults(nan_wrench=(FAULT, FAULT + 1.0)), ["nominal", "hold", "nominal"]),
    ("controller restarted after 1 s", Faults(controllers_dead=FAULT, controllers_back=FAULT + 1.0),
     ["nominal", "hold", "nominal"]),
])
def test_a_short_fault_is_held_through_and_recovered(name, faults, states) -> None:
    trace, result = fly(faults, 6.0)
    assert path(trace)[: len(states)] == states, trace.transitions
    assert result.final_state == "nominal"
    assert result.touchdown_speed == 0.0 and result.altitude_loss < 0.25 and result.excursion < 0.05, result
    np.testing.assert_allclose(trace.position[-1], HOVER_AT, atol=0.05)  # back at the setpoint


@pytest.mark.parametrize(("rotor", "delay"), [*((r, 0) for r in range(1, 7)), (1, 1), (3, 4), (5, 12)])
def test_any_single_rotor_failure_is_detected_and_landed_on_the_thrust_axis(rotor: int, delay: int) -> None:
    """Every rotor; a few also with the commands acting 1, 4 and 12 control periods (5, 20, 60 ms) late:
    real time has about one, a loaded machine more."""
    # the default 5 s hold: the altitude lost while the vehicle reorients is all before the landing
    trace, result = fly(Faults(), 16.0, SimulationConfig(failures=(RotorFailure(rotor, FAULT),)), delay_periods=delay,
                        config=FailsafeConfig())
    assert path(trace) == ["nominal", "hold", "land", "landed"], trace.transitions
    detected = [why for _, _, target, why in trace.transitions if target == "hold"][0]
    assert f"rotor failure detected (rotor {rotor}:" in detected and "thrust axis" in detected
    assert result.first_failsafe < 0.15, result  # detection within 150 ms of the failure
    assert result.touchdown_speed <= MAX_TOUCHDOWN, result
    # from 2 m: never near the ground; the excursion is the price of a tilt loop that tolerates 60 ms
    assert result.altitude_loss < 1.0 and result.excursion < 2.5, result
    print(f"rotor {rotor} (delay {delay}): detected after {result.first_failsafe:.3f} s, altitude loss {result.altitude_loss:.2f} m, "
          f"excursion {result.excursion:.2f} m, touchdown {result.touchdown_speed:.2f} m/s")


def test_the_tilt_lookahead_is_what_tolerates_a_late_loop() -> None:
    """60 ms of loop delay: landed slowly with the shipped lookahead, a crash without it (the vehicle
    spins about its thrust axis while the motors lag; the tilt must be controlled where it will be)."""
    failure = SimulationConfig(failures=(RotorFailure(1, FAULT),))
    _, ahead = fly(Faults(), 10.0, failure, delay_periods=12)
    _, now = fly(Faults(), 10.0, failure, delay_periods=12, config=FailsafeConfig(hold_time=1.0, tilt_lookahead=0.0))
    assert ahead.touchdown_speed <= MAX_TOUCHDOWN and ahead.altitude_loss < 1.0, ahead
    assert now.touchdown_speed > 2.0 * MAX_TOUCHDOWN, now


def test_the_open_loop_descent_from_higher_up_still_touches_down_slowly() -> None:
    level = level_attitude(0.0, AIRFRAME)
    start = np.array([3.0, -1.0, 8.0])
    trace = fly_supervised(AIRFRAME, Setpoint(0.0, start, level), 40.0, Faults(odometry_gap=(FAULT, NEVER)),
                           failsafe=CONFIG, initial=hover_state(AIRFRAME, start, level))
    result = outcome(trace, FAULT)
    assert result.final_state == "landed" and 0.3 < result.touchdown_speed <= MAX_TOUCHDOWN, result


@pytest.mark.parametrize(("action", "final"), [("land", "landed"), ("stop", "stopped"), ("hold", "holding_last")])
def test_the_simulated_flight_controller_on_rotor_cmd_loss(action: str, final: str) -> None:
    config = CommandLossConfig(action=action, hold_time=1.0)
    loss = CommandLossFailsafe(AIRFRAME, config)
    simulator = Simulator(AIRFRAME, None, hover_state(AIRFRAME, HOVER_AT, LEVEL))
    last = simulator.rotor_speeds
    period, lowest_speed = 0.005, 0.0
    for k in range(int(12.0 / period)):
        t = k * period
        if t < FAULT:
            loss.received(t)  # the allocator's hover commands keep arriving
        command = loss.commands(t, t, simulator.state.vehicle_state(), last)
        if simulator.state.position[2] > 1e-3:
            lowest_speed = min(lowest_speed, float(simulator.state.velocity[2]))
        simulator.advance(command, period)
    assert loss.state == final
    states = [t.target for t in loss.transitions]
    if action == "land":
        assert states == ["nominal", "hold", "land", "landed"]
        assert simulator.state.position[2] < 1e-3 and lowest_speed > -MAX_TOUCHDOWN
    elif action == "stop":
        assert simulator.state.position[2] < 1e-3 and lowest_speed < -3.0  # the ESCs stopped: it fell
    else:
        np.testing.assert_allclose(simulator.state.position, HOVER_AT, atol=1e-6)  # open loop, at rest


def test_fallback_holds_a_variable_pitch_airframe_too() -> None:
    airframe = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
    trace, result = fly(Faults(controllers_dead=FAULT), 10.0, airframe=airframe)
    assert path(trace) == ["nominal", "hold", "land", "landed"]
    assert result.touchdown_speed <= MAX_TOUCHDOWN and result.excursion < 0.05, result

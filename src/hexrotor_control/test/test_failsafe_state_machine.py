"""Every transition of the failsafe state machine (the diagram in docs/architecture.md, "Failsafes")."""
from __future__ import annotations

import pytest
from hexrotor_control.safety.config import FailsafeConfig, check_fallback_gains, failsafe_config_from_params
from hexrotor_control.safety.state_machine import (
    DESCENT,
    HOLD,
    LAND,
    LANDED,
    NOMINAL,
    ODOMETRY_GRACE,
    WAITING,
    FailsafeStateMachine,
)

OK = {"odometry_ok": True, "commands_ok": True}
NO_COMMANDS = {"odometry_ok": True, "commands_ok": False, "why": "force_cmd stale"}
NO_ODOMETRY = {"odometry_ok": False, "commands_ok": False, "why": "odometry stale"}


def machine(state: str = WAITING) -> FailsafeStateMachine:
    return FailsafeStateMachine(hold_time=2.0, odometry_grace=0.2, start=state)


def in_state(state: str, **via) -> FailsafeStateMachine:
    """A machine brought to ``state`` through real transitions (t = 10 s)."""
    m = machine()
    m.update(0.0, 10.0, **OK)
    if state == NOMINAL:
        return m
    if state in (HOLD, LAND, LANDED):
        m.update(0.1, 10.1, **NO_COMMANDS)
        if state in (LAND, LANDED):
            m.update(0.2, 12.1, **NO_COMMANDS)
        if state == LANDED:
            m.update(0.3, 12.2, **NO_COMMANDS, landed=True)
        assert m.state == state
        return m
    m.update(0.1, 10.1, **NO_ODOMETRY)
    if state == DESCENT:
        m.update(0.35, None, **NO_ODOMETRY)
    assert m.state == state
    return m


def test_waiting_sends_nothing_until_both_inputs_are_fresh() -> None:
    m = machine()
    assert m.update(0.0, 1.0, odometry_ok=True, commands_ok=False) is None and m.state == WAITING
    assert m.update(0.0, None, odometry_ok=False, commands_ok=True) is None and m.state == WAITING
    t = m.update(0.1, 1.1, **OK)
    assert (t.source, t.target) == (WAITING, NOMINAL) and not m.failsafe


def test_waiting_with_a_failed_rotor_goes_to_hold_not_nominal() -> None:
    m = machine()
    m.degrade("rotor 3 failed")
    t = m.update(0.0, 1.0, **OK)
    assert t.target == HOLD and t.reason == "rotor 3 failed"


def test_nominal_to_hold_on_stale_controller_output_and_back() -> None:
    m = in_state(NOMINAL)
    t = m.update(1.0, 11.0, **NO_COMMANDS)
    assert (t.source, t.target, t.reason) == (NOMINAL, HOLD, "force_cmd stale") and m.failsafe
    t = m.update(1.5, 11.5, **OK)
    assert (t.source, t.target) == (HOLD, NOMINAL)


def test_hold_lands_after_hold_time_on_the_odometry_clock() -> None:
    m = in_state(HOLD)  # entered at odometry time 10.1 s
    assert m.update(100.0, 12.0, **NO_COMMANDS) is None  # 1.9 s of odometry time, whatever the wall clock
    t = m.update(100.1, 12.1, **NO_COMMANDS)
    assert (t.source, t.target) == (HOLD, LAND) and "held 2 s" in t.reason


def test_land_is_latched_and_ends_landed_which_is_terminal() -> None:
    m = in_state(LAND)
    assert m.update(1.0, 13.0, **OK) is None and m.state == LAND  # controllers back: still landing
    t = m.update(1.1, 13.1, **OK, landed=True)
    assert (t.source, t.target) == (LAND, LANDED) and "motors off" in t.reason
    for facts in (OK, NO_COMMANDS, NO_ODOMETRY):
        assert m.update(9.0, 20.0, **facts) is None and m.state == LANDED


def test_a_rotor_failure_ends_nominal_flight_for_good() -> None:
    m = in_state(NOMINAL)
    m.degrade("rotor 1 failed")
    t = m.update(1.0, 11.0, **OK)
    assert (t.source, t.target, t.reason) == (NOMINAL, HOLD, "rotor 1 failed")
    assert m.update(1.1, 11.1, **OK) is None and m.state == HOLD  # fresh commands do not bring nominal back
    assert m.update(1.2, 13.1, **OK).target == LAND


@pytest.mark.parametrize("source", [NOMINAL, HOLD, LAND])
def test_stale_odometry_keeps_the_last_command_for_the_grace(source: str) -> None:
    m = in_state(source)
    t = m.update(5.0, 12.15, **NO_ODOMETRY)
    assert (t.source, t.target, t.reason) == (source, ODOMETRY_GRACE, "odometry stale")
    assert m.update(5.19, None, **NO_ODOMETRY) is None
    t = m.update(5.2, None, **NO_ODOMETRY)
    assert (t.source, t.target) == (ODOMETRY_GRACE, DESCENT) and "open-loop descent" in t.reason


@pytest.mark.parametrize(("source", "commands_ok", "target"), [
    (NOMINAL, True, NOMINAL),  # a short gap: back to nominal
    (NOMINAL, False, HOLD),  # the controllers have not answered yet
    (HOLD, True, HOLD),  # back to where it was (hold then recovers on its own rules)
    (LAND, True, LAND),
])
def test_odometry_back_during_the_grace(source: str, commands_ok: bool, target: str) -> None:
    m = in_state(source)
    m.update(5.0, 12.15, **NO_ODOMETRY)
    t = m.update(5.1, 12.3, odometry_ok=True, commands_ok=commands_ok)
    assert (t.source, t.target, t.reason) == (ODOMETRY_GRACE, target, "odometry fresh again")


@pytest.mark.parametrize(("resume", "target"), [(NOMINAL, HOLD), (LAND, LAND)])
def test_odometry_back_during_the_descent_is_closed_loop_again(resume: str, target: str) -> None:
    m = in_state(resume)
    m.update(5.0, 12.15, **NO_ODOMETRY)
    m.update(5.3, None, **NO_ODOMETRY)
    assert m.state == DESCENT
    t = m.update(6.0, 14.0, **OK)
    assert (t.source, t.target) == (DESCENT, target)


def test_the_descent_ends_with_the_motors_off() -> None:
    m = in_state(DESCENT)
    assert m.update(6.0, None, **NO_ODOMETRY) is None
    t = m.update(7.0, None, **NO_ODOMETRY, descent_over=True)
    assert (t.source, t.target) == (DESCENT, LANDED)


def test_failsafe_config_is_validated_with_bounds() -> None:
    assert failsafe_config_from_params({}) == FailsafeConfig()
    for name, value in (("hold_time", -1.0), ("land_speed", 10.0), ("odometry_grace", 5.0),
                        ("progress_timeout", 0.0), ("tilt_gain", float("nan")), ("tilt_lookahead", 0.6),
                        ("rotor_detect", 1.0)):
        with pytest.raises(ValueError, match=f"failsafe.{name}"):
            failsafe_config_from_params({f"failsafe.{name}": value})


def test_fallback_gains_must_keep_the_lagged_loops_stable() -> None:
    check_fallback_gains(FailsafeConfig(), 0.1)  # the shipped gains pass with the paper's 0.1 s lag
    with pytest.raises(ValueError, match="tilt_gain=400.*tilt loop with the 0.1 s motor lag is unstable"):
        check_fallback_gains(FailsafeConfig(tilt_gain=400.0, tilt_rate_gain=20.0), 0.1)  # needs k_d > tau k_p
    with pytest.raises(ValueError, match="fallback gains: .*rate_gain"):
        check_fallback_gains(FailsafeConfig(rate_gain=30.0, attitude_gain=20.0), 0.1)

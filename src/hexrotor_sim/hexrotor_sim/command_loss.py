"""What the simulated vehicle does when ``rotor_cmd`` stops: its flight controller's signal-loss failsafe.

A real vehicle never "holds the last command forever": the ESCs stop after their signal timeout,
or the flight controller takes over (PX4 lands on offboard loss; ArduPilot falls back from RC
override). ``rotor_cmd_loss.action`` chooses which the simulator models:

* ``land`` (default): the flight controller holds position and attitude for ``hold_time``, then
  lands at ``land_speed`` and stops the motors on the ground - the same fallback the allocator
  flies (:class:`~hexrotor_control.safety.fallback.FallbackController`), from the true state. A
  command that arrives again while holding takes over again; a landing is latched.
* ``stop``: the ESCs stop (the airframe's safe_command) - what bare ESCs do.
* ``hold``: the last command is kept (a comparison mode: it flies on open loop).

Stale = no valid rotor_cmd for ``timeout`` s on the steady clock (realtime only: in lockstep the
simulator waits for its commands). Before the first command the vehicle keeps its initial state.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.state import VehicleState
from hexrotor_control.model.validators import choice, number
from hexrotor_control.safety.config import FailsafeConfig
from hexrotor_control.safety.fallback import FallbackController
from hexrotor_control.safety.state_machine import HOLD, LAND, LANDED, NOMINAL, FailsafeStateMachine, Transition

ACTIONS = ("land", "stop", "hold")
PREFIX = "rotor_cmd_loss."
STOPPED, HOLDING_LAST = "stopped", "holding_last"  # states of the stop and hold actions


@dataclass(frozen=True)
class CommandLossConfig:
    timeout: float = 0.5  # s without a valid rotor_cmd
    action: str = "land"
    hold_time: float = 2.0  # s (land)
    land_speed: float = 0.5  # m/s (land)

    def __post_init__(self) -> None:
        number(PREFIX + "timeout", self.timeout, minimum=0.0, exclusive=True, maximum=5.0, unit="s")
        choice(PREFIX + "action", self.action, ACTIONS)
        number(PREFIX + "hold_time", self.hold_time, minimum=0.0, maximum=120.0, unit="s")
        number(PREFIX + "land_speed", self.land_speed, minimum=0.1, maximum=3.0, unit="m/s")


def default_command_loss_params() -> dict[str, Any]:
    c = CommandLossConfig()
    return {PREFIX + name: getattr(c, name) for name in ("timeout", "action", "hold_time", "land_speed")}


def command_loss_config_from_params(params: Mapping[str, Any]) -> CommandLossConfig:
    return CommandLossConfig(**{name: params[PREFIX + name] for name in ("timeout", "action", "hold_time", "land_speed")
                                if PREFIX + name in params})


class CommandLossFailsafe:
    """Chooses the rotor commands the simulated vehicle applies: the received ones or the failsafe's."""

    def __init__(self, airframe: Airframe, config: CommandLossConfig) -> None:
        self.airframe = airframe
        self.config = config
        fallback_config = FailsafeConfig(hold_time=config.hold_time, land_speed=config.land_speed)
        self.machine = FailsafeStateMachine(config.hold_time, 0.0)
        self.fallback = FallbackController(airframe, fallback_config)
        self._received: float | None = None
        self.transitions: list[Transition] = []

    @property
    def state(self) -> str:
        return self.machine.state

    def received(self, now: float) -> None:
        """A valid rotor_cmd arrived at steady time ``now``."""
        self._received = now

    def _stale(self, now: float) -> bool:
        return self._received is not None and now - self._received > self.config.timeout

    def commands(self, now: float, t: float, state: VehicleState, last: np.ndarray) -> np.ndarray:
        """Commands to apply for the next period (``t``: sim time s, ``state``: the true state)."""
        fresh = self._received is not None and not self._stale(now)
        why = f"no rotor_cmd for {now - self._received:.2f} s > {self.config.timeout:g} s" if self._stale(now) else ""
        if self.config.action != "land":
            return self._simple(fresh, why, last)
        machine = self.machine
        transition = machine.update(now, t, odometry_ok=True, commands_ok=fresh, why=why,
                                    landed=machine.state == LAND and self.fallback.landed(t, state))
        if transition is not None:
            self.transitions.append(transition)
            if transition.target == HOLD:
                self.fallback.hold(state)
            elif transition.target == LAND:
                self.fallback.land(t, state)
        if machine.state in (HOLD, LAND):
            return self.fallback.command(t, state).commands
        if machine.state == LANDED:
            return self.airframe.safe_command.astype(float)
        return last

    def _simple(self, fresh: bool, why: str, last: np.ndarray) -> np.ndarray:
        machine = self.machine
        target = machine.state
        if machine.state != "waiting" or fresh:
            target = NOMINAL if fresh else (STOPPED if self.config.action == "stop" else HOLDING_LAST)
        if target != machine.state:
            self.transitions.append(Transition(machine.state, target, why or "rotor_cmd fresh again"))
            machine.state, machine.reason = target, why
        if machine.state == STOPPED:
            return self.airframe.safe_command.astype(float)
        return last

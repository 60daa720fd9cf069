"""What the allocator node decides, without rclpy: pairing, allocation, watchdogs and failsafes.

The node converts messages and calls :class:`AllocationSupervisor` once per input (odometry,
force_cmd, torque_cmd, rotor_state) and on a steady timer; every call returns the outputs to
publish (rotor commands + what goes into ``allocation/status``) and queues the state
transitions and events for the log. Facts it works from:

* odometry fresh: it arrived within ``odom_timeout`` and its stamp is not frozen (a stamp
  already answered and not followed by a newer one within ``odom_timeout``);
* controller output fresh: force_cmd and torque_cmd arrived within ``wrench_timeout`` and a
  paired demand (same stamp, the odometry they answer) was allocated within
  ``failsafe.progress_timeout`` - stamps that never pair (frozen, mismatched) are a fault;
* a rotor failed: :class:`~hexrotor_control.safety.rotor_monitor.RotorMonitor` on ``rotor_state``,
  or the ``failed_rotors`` parameter.

States and transitions: :mod:`hexrotor_control.safety.state_machine`. In ``waiting`` nothing is
published; ``nominal`` allocates the controllers' demand (eq. 43); ``hold``/``land`` answer every
odometry with the fallback (:mod:`~hexrotor_control.safety.fallback`, stamped like the odometry,
so lockstep keeps stepping); ``odometry_grace`` publishes nothing (the last command stays);
``descent`` publishes the open-loop descent and ``landed`` the safe command, both on the timer.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.allocation.demand import body_wrench_demand, up_direction
from hexrotor_control.allocation.model import at_limits
from hexrotor_control.allocation.pairing import WrenchPairing
from hexrotor_control.allocation.settings import AllocatorSettings
from hexrotor_control.allocation.status import infeasibility_reason
from hexrotor_control.control.watchdog import ArrivalWatchdog
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.state import VehicleState
from hexrotor_control.safety.config import FailsafeConfig
from hexrotor_control.safety.descent import DescentPlan, plan_descent
from hexrotor_control.safety.fallback import FallbackCommand, FallbackController
from hexrotor_control.safety.rotor_monitor import RotorMonitor
from hexrotor_control.safety.state_machine import (
    DESCENT,
    HOLD,
    LAND,
    LANDED,
    NOMINAL,
    WAITING,
    FailsafeStateMachine,
    Transition,
)

WRENCH_STREAMS = ("force_cmd", "torque_cmd")


@dataclass(frozen=True)
class Output:
    """One rotor command and its allocation/status content."""

    stamp_ns: int | None  # None: stamp with the node clock (timer outputs)
    commands: np.ndarray
    demanded: np.ndarray
    achieved: np.ndarray
    saturated: np.ndarray
    feasible: bool
    failsafe: bool
    state: str
    method: str
    reason: str
    solve_time: float


_COMMAND_STREAMS = ("force_cmd", "torque_cmd")


class AllocationSupervisor:
    def __init__(self, airframe: Airframe, settings: AllocatorSettings, config: FailsafeConfig,
                 floor: float = 0.0) -> None:
        self.airframe = airframe
        self.allocator = Allocator(airframe)
        self.floor = float(floor)
        self.pairing = WrenchPairing()
        self.events: list[str] = []  # log lines for the node (drained by it)
        self.transitions: list[Transition] = []
        self.arrivals = ArrivalWatchdog({})
        self._configure(settings, config)
        self.machine = FailsafeStateMachine(config.hold_time, config.odometry_grace)
        self.fallback = FallbackController(airframe, config, self.allocator)
        self.monitor = RotorMonitor(airframe, config)
        self._odometry: tuple[int, VehicleState] | None = None
        self._odometry_since = 0.0  # steady s when the latest stamp first arrived
        self._answered: int | None = None  # last odometry stamp answered
        self._progress: float | None = None  # steady s of the last paired demand
        self._descent: DescentPlan | None = None
        self._told_failed: tuple[int, ...] = ()
        self.set_told_failed(settings.failed_rotors)

    # ------------------------------------------------------------------ settings
    def _configure(self, settings: AllocatorSettings, config: FailsafeConfig) -> None:
        self.settings, self.config = settings, config
        self.arrivals.timeouts = {"odometry": settings.odom_timeout,
                                  **{stream: settings.wrench_timeout for stream in _COMMAND_STREAMS}}

    def reconfigure(self, settings: AllocatorSettings, config: FailsafeConfig) -> None:
        self._configure(settings, config)
        self.machine.hold_time, self.machine.odometry_grace = config.hold_time, config.odometry_grace
        self.fallback.config = self.monitor.config = self.fallback.land_detector.config = config
        self.set_told_failed(settings.failed_rotors)

    def set_told_failed(self, failed: Iterable[int]) -> None:
        told = tuple(sorted(failed))
        new = [i for i in told if i not in self._told_failed and i not in self.monitor.failed]
        self._told_failed = told
        if new:
            self._rotors_failed(new, f"failed_rotors: rotor(s) {[i + 1 for i in new]} marked failed")

    @property
    def told_failed(self) -> tuple[int, ...]:
        """Rotors marked failed by the ``failed_rotors`` parameter (0-based)."""
        return self._told_failed

    @property
    def failed_rotors(self) -> tuple[int, ...]:
        return tuple(sorted(set(self._told_failed) | self.monitor.failed))

    @property
    def state(self) -> str:
        return self.machine.state

    def waiting_for(self, now: float) -> str:
        """In ``waiting``: what is not fresh yet (odometry first); else empty."""
        if self.machine.state != WAITING:
            return ""
        return self._odometry_problem(now) or self._command_problem(now)

    # ------------------------------------------------------------------ inputs
    def odometry(self, now: float, stamp_ns: int, state: VehicleState) -> list[Output]:
        if self.pairing.add_odometry(stamp_ns, state.attitude):
            self.events.append("odometry stamp went back in time: pairing restarted")
        if self._odometry is None or stamp_ns != self._odometry[0]:
            self._odometry_since = now
        self._odometry = (stamp_ns, state)
        self.arrivals.feed("odometry", now)
        outputs = self._take_and_allocate(now)
        if self.machine.state in (HOLD, LAND) and not outputs:
            outputs = self._fallback_answer(now)
        outputs += self._landed_check(now)
        if self.machine.state == LANDED and not any(o.stamp_ns == stamp_ns for o in outputs):
            outputs.append(self._safe_output(stamp_ns))  # answered, so a lockstep simulation keeps stepping
        return outputs

    def wrench(self, now: float, stream: str, stamp_ns: int, vector: np.ndarray) -> list[Output]:
        """``stream`` force_cmd (world force, N) or torque_cmd (body torque, N m)."""
        self.arrivals.feed(stream, now)
        if stream == "force_cmd":
            self.pairing.add_force(stamp_ns, vector)
        else:
            self.pairing.add_torque(stamp_ns, vector)
        return self._take_and_allocate(now)

    def rotor_state(self, now: float, stamp_ns: int, values: np.ndarray) -> list[Output]:
        if not self.config.rotor_detect or self.machine.state == LANDED:
            return []
        newly = self.monitor.measured(stamp_ns * 1e-9, values)
        if not newly:
            return []
        expected = self.monitor.expected
        details = ", ".join(f"rotor {i + 1}: expected {expected[i]:.4g}, measured {values[i]:.4g}" for i in newly)
        self._rotors_failed(newly, f"rotor failure detected ({details})")
        outputs = self._evaluate(now)
        if self.machine.state in (HOLD, LAND) and not outputs:
            outputs = self._fallback_answer(now)
        return outputs

    def tick(self, now: float) -> list[Output]:
        """The steady timer: staleness transitions, open-loop descent, motors off after landing."""
        outputs = self._evaluate(now)
        state = self.machine.state
        if state == DESCENT and self._descent is not None:
            outputs.append(self._fallback_output(None, self.fallback.open_loop(self._descent.attitude,
                                                                              self._descent.force(now))))
        elif state == LANDED and not outputs:
            outputs.append(self._safe_output(None))
        return outputs

    # ------------------------------------------------------------------ facts
    def _odometry_problem(self, now: float) -> str:
        arrival = self.arrivals.stale_reason(now, ("odometry",))
        if arrival:
            return arrival
        if (self._odometry is not None and self._answered == self._odometry[0]
                and now - self._odometry_since > self.settings.odom_timeout):
            return (f"odometry stamp frozen at {self._odometry[0] * 1e-9:.3f} s for "
                    f"{now - self._odometry_since:.2f} s > {self.settings.odom_timeout:g} s")
        return ""

    def _command_problem(self, now: float) -> str:
        stale = self.arrivals.stale_reason(now, _COMMAND_STREAMS)
        if stale:
            return stale
        if self._progress is None:
            return "no paired force_cmd/torque_cmd yet"
        if now - self._progress > self.config.progress_timeout:
            p = self.pairing
            def fmt(ns: int | None) -> str:
                return "none" if ns is None else f"{ns * 1e-9:.9f}"
            odometry = fmt(self._odometry[0] if self._odometry else None)
            return (f"no allocation for {now - self._progress:.2f} s > {self.config.progress_timeout:g} s while "
                    f"inputs arrive (stamps: force_cmd {fmt(p.force_stamp)}, torque_cmd {fmt(p.torque_stamp)}, "
                    f"odometry {odometry})")
        return ""

    # ------------------------------------------------------------------ state machine
    def _evaluate(self, now: float, landed: bool = False) -> list[Output]:
        outputs: list[Output] = []
        for _ in range(4):  # a chain of transitions settles in a few steps
            odometry_problem = self._odometry_problem(now)
            command_problem = self._command_problem(now)
            t = self._odometry[0] * 1e-9 if self._odometry else None
            transition = self.machine.update(
                now, t, odometry_ok=not odometry_problem, commands_ok=not command_problem,
                why=odometry_problem or command_problem, landed=landed,
                descent_over=self._descent is not None and self._descent.over(now))
            if transition is None:
                break
            self.transitions.append(transition)
            outputs += self._enter(now, transition)
        return outputs

    def _enter(self, now: float, transition: Transition) -> list[Output]:
        target = transition.target
        if target in (HOLD, LAND):
            stamp, state = self._odometry
            if target == HOLD:
                self.fallback.hold(state)
            else:
                self.fallback.land(stamp * 1e-9, state)
            self._descent = None
            return self._fallback_answer(now)
        if target == DESCENT:
            stamp, state = self._odometry
            self._descent = plan_descent(now, state, self.airframe.mass, self.airframe.gravity, self.floor,
                                         self.config)
            self.events.append(f"open-loop descent from z = {state.position[2]:.2f} m: "
                               f"{self._descent.duration:.1f} s until motors off")
        if target == LANDED:
            return [self._safe_output(self._odometry[0] if self._odometry and transition.source == LAND else None)]
        return []

    def _landed_check(self, now: float) -> list[Output]:
        if self.machine.state != LAND or self._odometry is None:
            return []
        stamp, state = self._odometry
        if not self.fallback.landed(stamp * 1e-9, state):
            return []
        return self._evaluate(now, landed=True)

    def _rotors_failed(self, rotors: list[int], reason: str) -> None:
        self.events.append(reason)
        self.fallback.set_failed(self.failed_rotors)
        axis = self.fallback.axis
        if axis is not None:
            flying = f"; flying on thrust axis {np.round(axis, 3).tolist()} (body)"
        else:
            flying = "; no zero-torque thrust axis is left: best-effort allocation (torque first), landing"
        self.machine.degrade(reason + flying)

    # ------------------------------------------------------------------ outputs
    def _take_and_allocate(self, now: float) -> list[Output]:
        demand = self.pairing.take()
        if demand is not None:
            self._progress = now
        outputs = self._evaluate(now)
        if demand is None or self.machine.state != NOMINAL:
            return outputs
        s = self.settings
        up = up_direction(s.up_source, demand.attitude)
        wrench = body_wrench_demand(demand.attitude, demand.world_force, demand.torque)  # eq. 43: R^T f0
        result = self.allocator.allocate(wrench, up=up, failed=self.failed_rotors, method=s.method)
        self._sent(demand.stamp_ns, result.commands)
        return outputs + [Output(demand.stamp_ns, result.commands, result.demanded_wrench, result.achieved_wrench,
                                 result.saturated | result.failed, result.feasible, False, NOMINAL, result.method,
                                 infeasibility_reason(result, up), result.solve_time_s)]

    def _fallback_answer(self, now: float) -> list[Output]:
        stamp, state = self._odometry
        command = self.fallback.command(stamp * 1e-9, state)
        return [self._fallback_output(stamp, command)]

    def _fallback_output(self, stamp_ns: int | None, command: FallbackCommand) -> Output:
        model = self.allocator.model
        achieved = model.wrench(command.commands)
        failed = np.zeros(self.airframe.rotor_count, dtype=bool)
        failed[list(self.failed_rotors)] = True
        self._sent(stamp_ns, command.commands)
        return Output(stamp_ns, command.commands, command.demanded_wrench, achieved,
                      at_limits(self.airframe, command.commands) | failed, model.reproduces(command.commands,
                                                                                            command.demanded_wrench),
                      True, self.machine.state, command.method, self._reason(), 0.0)

    def _safe_output(self, stamp_ns: int | None) -> Output:
        safe = self.airframe.safe_command.astype(float)
        failed = np.zeros(self.airframe.rotor_count, dtype=bool)
        failed[list(self.failed_rotors)] = True
        self._sent(stamp_ns, safe)
        return Output(stamp_ns, safe, np.zeros(6), self.allocator.model.wrench(safe),
                      at_limits(self.airframe, safe) | failed, False, True, LANDED, "safe", self._reason(), 0.0)

    def _reason(self) -> str:
        reason = f"{self.machine.state}: {self.machine.reason}"
        if self.machine.degraded and self.machine.degraded not in reason:
            reason += f" [{self.machine.degraded}]"
        return reason

    def _sent(self, stamp_ns: int | None, commands: np.ndarray) -> None:
        if stamp_ns is not None:
            self._answered = stamp_ns
        self.monitor.commanded(commands)

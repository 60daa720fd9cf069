"""The failsafe state machine of the allocator (and of the simulated flight controller).

States (docs/architecture.md, "Failsafes", has the diagram)::

    waiting ──inputs fresh──► nominal ──controller output stale / no progress / rotor failed──► hold
    hold ──controller output fresh again (no rotor failed)──► nominal
    hold ──hold_time──► land ──landed──► landed (motors off; terminal)
    nominal, hold, land ──odometry stale──► odometry_grace (last command kept)
    odometry_grace ──odometry fresh──► back (nominal only if the controllers are fresh too)
    odometry_grace ──odometry_grace s──► descent (open loop) ──odometry fresh──► hold (land if it was landing)
    descent ──descent time over──► landed

``landed`` is terminal: the motors stay off until the node is restarted (as a flight controller
disarms after a failsafe landing). ``land`` is latched: the controllers coming back do not take
over a landing. A failed rotor (``degraded``) is latched too: never ``nominal`` again.
Hold and land times run on the odometry clock (sim time in lockstep), the rest on the steady clock.
"""
from __future__ import annotations

from dataclasses import dataclass

WAITING = "waiting"
NOMINAL = "nominal"
HOLD = "hold"
LAND = "land"
ODOMETRY_GRACE = "odometry_grace"
DESCENT = "descent"
LANDED = "landed"
STATES = (WAITING, NOMINAL, HOLD, LAND, ODOMETRY_GRACE, DESCENT, LANDED)
FAILSAFE_STATES = frozenset({HOLD, LAND, ODOMETRY_GRACE, DESCENT, LANDED})


@dataclass(frozen=True)
class Transition:
    source: str
    target: str
    reason: str


class FailsafeStateMachine:
    """One vehicle's failsafe state. Call :meth:`update` whenever an input changes or on a timer."""

    def __init__(self, hold_time: float, odometry_grace: float, start: str = WAITING) -> None:
        self.hold_time = float(hold_time)
        self.odometry_grace = float(odometry_grace)
        self.state = start
        self.reason = ""
        self.degraded = ""  # why the vehicle can no longer fly nominally (a failed rotor); latched
        self._entered_steady = 0.0
        self._entered_odometry: float | None = None
        self._resume = NOMINAL  # the state odometry_grace/descent return to

    @property
    def failsafe(self) -> bool:
        return self.state in FAILSAFE_STATES

    def degrade(self, reason: str) -> None:
        """A permanent loss (e.g. a rotor): nominal flight ends at the next update."""
        if not self.degraded:
            self.degraded = reason

    def _go(self, target: str, reason: str, now: float, odometry_time: float | None) -> Transition:
        transition = Transition(self.state, target, reason)
        self.state, self.reason = target, reason
        self._entered_steady, self._entered_odometry = now, odometry_time
        return transition

    def time_in_state(self, now: float) -> float:
        return now - self._entered_steady

    def update(self, now: float, odometry_time: float | None, *, odometry_ok: bool, commands_ok: bool,
               why: str = "", landed: bool = False, descent_over: bool = False) -> Transition | None:
        """Advance on the current facts; ``now`` steady s, ``odometry_time`` the latest odometry stamp (s).

        ``why``: what is wrong with the inputs (for the reason of a transition into failsafe).
        """
        s = self.state
        if s == LANDED:
            return None
        if s == WAITING:
            if odometry_ok and commands_ok:
                if self.degraded:
                    return self._go(HOLD, self.degraded, now, odometry_time)
                return self._go(NOMINAL, "inputs fresh: allocating", now, odometry_time)
            return None
        if not odometry_ok:
            if s in (NOMINAL, HOLD, LAND):
                self._resume = s
                return self._go(ODOMETRY_GRACE, why or "odometry stale", now, odometry_time)
            if s == ODOMETRY_GRACE and self.time_in_state(now) >= self.odometry_grace:
                return self._go(DESCENT, f"no odometry for {self.odometry_grace:g} s more: open-loop descent",
                                now, odometry_time)
            if s == DESCENT and descent_over:
                return self._go(LANDED, "open-loop descent over: motors off", now, odometry_time)
            return None
        if s in (ODOMETRY_GRACE, DESCENT):
            target = self._resume if s == ODOMETRY_GRACE else (LAND if self._resume == LAND else HOLD)
            if target == NOMINAL and (not commands_ok or self.degraded):
                target = HOLD
            return self._go(target, "odometry fresh again", now, odometry_time)
        if s == NOMINAL and self.degraded:
            return self._go(HOLD, self.degraded, now, odometry_time)
        if s == NOMINAL and not commands_ok:
            return self._go(HOLD, why or "controller output stale", now, odometry_time)
        if s == HOLD:
            if commands_ok and not self.degraded:
                return self._go(NOMINAL, "controller output fresh again: allocating", now, odometry_time)
            held = (odometry_time - self._entered_odometry
                    if odometry_time is not None and self._entered_odometry is not None else 0.0)
            if held >= self.hold_time:
                return self._go(LAND, f"held {self.hold_time:g} s: landing", now, odometry_time)
        if s == LAND and landed:
            return self._go(LANDED, "landed: motors off", now, odometry_time)
        return None

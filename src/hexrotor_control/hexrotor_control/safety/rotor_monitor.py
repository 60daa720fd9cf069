"""Rotor-failure detection: commanded vs measured rotor state.

Each rotor is expected to follow its command through the airframe's first-order motor lag
(time constant tau, the same lag the simulator and Sec. VIII use): x_e <- x_e + (u - x_e)(1 - e^(-dt/tau)).
The commands may reach the rotors late (transport, a busy machine), so two expectations are
kept: with the commands acting at once, and with them acting ``COMMAND_DELAY`` later. A rotor
whose measured state (``rotor_state``: speed, or pitch for variable pitch) differs from both by
more than ``rotor_detect_threshold`` of its command range for ``rotor_detect_time`` has failed.
Detection is latched and stops after the first failed rotor: the fallback is designed for one
(docs/paper-notes.md, "Losing a rotor"), and its own large command changes must not be taken
for more failures. No rclpy.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from hexrotor_control.model.airframe import Airframe
from hexrotor_control.safety.config import FailsafeConfig

COMMAND_DELAY = 0.1  # s: commands acting this much later than sent still count as followed


class RotorMonitor:
    def __init__(self, airframe: Airframe, config: FailsafeConfig) -> None:
        self.tau = float(airframe.motor_time_constant)
        self.range = np.asarray(airframe.command_max - airframe.command_min, dtype=float)
        self.config = config
        self.expected: np.ndarray | None = None
        self.expected_late: np.ndarray | None = None  # with the commands acting COMMAND_DELAY later
        self.failed: set[int] = set()
        self.residual = np.zeros(airframe.rotor_count)  # last |measured - expected| / range
        self._last_t: float | None = None
        self._command: np.ndarray | None = None
        self._sent: deque[tuple[float, np.ndarray]] = deque()  # (time of the last sample, command)
        self._late_command: np.ndarray | None = None
        self._over_since: dict[int, float] = {}

    def commanded(self, commands: np.ndarray) -> None:
        """The rotor commands just sent (they act from now on)."""
        self._command = np.array(commands, dtype=float)
        self._sent.append((self._last_t if self._last_t is not None else -math.inf, self._command))

    def reset(self) -> None:
        """Forget the expected state (e.g. after a gap in rotor_state); detection restarts from measurement."""
        self.expected, self.expected_late, self._last_t = None, None, None
        self._over_since.clear()

    def _command_at(self, t: float) -> np.ndarray | None:
        """The latest command sent at or before ``t`` (the delayed expectation's input)."""
        while len(self._sent) > 1 and self._sent[1][0] <= t:
            self._sent.popleft()
        if self._sent and self._sent[0][0] <= t:
            self._late_command = self._sent[0][1]
        return self._late_command

    def measured(self, t: float, state: np.ndarray) -> list[int]:
        """A rotor_state sample at time ``t`` (s); returns rotors (0-based) newly detected as failed."""
        state = np.asarray(state, dtype=float)
        if self.failed:
            return []  # one failed rotor is what the fallback flies with; no further detection
        if self.expected is None or self._command is None or self._last_t is None or t <= self._last_t:
            if self._last_t is None or t > self._last_t:
                self.expected, self.expected_late, self._last_t = state.copy(), state.copy(), t
            return []
        dt = t - self._last_t
        late = self._command_at(t - COMMAND_DELAY)
        self.expected = self._lagged(self.expected, self._command, dt)
        self.expected_late = self._lagged(self.expected_late, late if late is not None else self.expected_late, dt)
        self._last_t = t
        self.residual = np.minimum(np.abs(state - self.expected), np.abs(state - self.expected_late)) / self.range
        newly = []
        for i in np.flatnonzero(self.residual > self.config.rotor_detect_threshold):
            i = int(i)
            if i in self.failed:
                continue
            since = self._over_since.setdefault(i, t)
            if t - since >= self.config.rotor_detect_time:
                self.failed.add(i)
                newly.append(i)
        for i in list(self._over_since):
            if self.residual[i] <= self.config.rotor_detect_threshold:
                del self._over_since[i]
        if len(newly) > 1:  # the one that deviates most is the failed one
            newly = [max(newly, key=lambda i: self.residual[i])]
            self.failed = set(newly)
        return newly

    def _lagged(self, expected: np.ndarray, command: np.ndarray, dt: float) -> np.ndarray:
        if self.tau <= 0.0:
            return np.array(command, dtype=float)
        return expected + (command - expected) * (1.0 - math.exp(-dt / self.tau))

"""Rotor-failure detection: commanded vs measured rotor state.

Each rotor is expected to follow its command through the airframe's first-order motor lag
(time constant tau, the same lag the simulator and Sec. VIII use): x_e <- x_e + (u - x_e)(1 - e^(-dt/tau)).
A rotor whose measured state (``rotor_state``: speed, or pitch for variable pitch) differs from
x_e by more than ``rotor_detect_threshold`` of its command range for ``rotor_detect_time`` has
failed. Detection is latched (a failed rotor stays failed). No rclpy.
"""
from __future__ import annotations

import math

import numpy as np

from hexrotor_control.model.airframe import Airframe
from hexrotor_control.safety.config import FailsafeConfig


class RotorMonitor:
    def __init__(self, airframe: Airframe, config: FailsafeConfig) -> None:
        self.tau = float(airframe.motor_time_constant)
        self.range = np.asarray(airframe.command_max - airframe.command_min, dtype=float)
        self.config = config
        self.expected: np.ndarray | None = None
        self.failed: set[int] = set()
        self.residual = np.zeros(airframe.rotor_count)  # last |measured - expected| / range
        self._last_t: float | None = None
        self._command: np.ndarray | None = None
        self._over_since: dict[int, float] = {}

    def commanded(self, commands: np.ndarray) -> None:
        """The rotor commands just sent (they act from now on)."""
        self._command = np.array(commands, dtype=float)

    def reset(self) -> None:
        """Forget the expected state (e.g. after a gap in rotor_state); detection restarts from measurement."""
        self.expected, self._last_t = None, None
        self._over_since.clear()

    def measured(self, t: float, state: np.ndarray) -> list[int]:
        """A rotor_state sample at time ``t`` (s); returns rotors (0-based) newly detected as failed."""
        state = np.asarray(state, dtype=float)
        if self.expected is None or self._command is None or self._last_t is None or t <= self._last_t:
            if self._last_t is None or t > self._last_t:
                self.expected, self._last_t = state.copy(), t
            return []
        dt = t - self._last_t
        if self.tau > 0.0:
            self.expected = self.expected + (self._command - self.expected) * (1.0 - math.exp(-dt / self.tau))
        else:
            self.expected = self._command.copy()
        self._last_t = t
        self.residual = np.abs(state - self.expected) / self.range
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
        return newly

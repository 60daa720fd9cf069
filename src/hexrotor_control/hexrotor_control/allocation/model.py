"""Effectiveness source for allocation: B, B_r, w_0 and the command limits of an airframe, precomputed per set of working rotors."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.effectiveness import ForwardModel
from hexrotor_control.model.geometry import rotor_pairs

COMMAND_TOL = 1e-9  # relative to the command range: "within limits"
SATURATION_TOL = 1e-6  # relative to the command range: "at a limit"
WRENCH_TOL = 1e-6  # N or N m (+1e-9 relative): "wrench reproduced"


def at_limits(airframe: Airframe, commands: np.ndarray) -> np.ndarray:
    """Per rotor: command at command_min or command_max (within SATURATION_TOL of the range)."""
    tol = SATURATION_TOL * (airframe.command_max - airframe.command_min)
    return (commands <= airframe.command_min + tol) | (commands >= airframe.command_max - tol)


@dataclass(frozen=True)
class RotorSet:
    """The working rotors for one set of failures, with precomputed matrices."""

    failed: np.ndarray  # (m,) bool
    active: np.ndarray  # indices of working rotors
    lower: np.ndarray  # (n,) bounds of the allocation variable (v^2 or theta), working rotors
    upper: np.ndarray
    scale: np.ndarray  # (n,) variable scaling for the QPs
    pseudo_inverse: np.ndarray  # (n, 6) of B restricted to the working rotors
    safe_variable: np.ndarray  # (m,) allocation variable of the safe command (used for failed)


class EffectivenessModel(ForwardModel):
    """Effectiveness source: the forward model (eq. 26 / 39) with the command limits of an airframe."""

    def __init__(self, airframe: Airframe) -> None:
        super().__init__(airframe)
        self.airframe = airframe
        if self.variable_pitch:
            self.lower, self.upper = airframe.command_min.copy(), airframe.command_max.copy()
        else:  # u = v^2 (eq. 35), v >= 0
            self.lower, self.upper = airframe.command_min**2, airframe.command_max**2
        self.pairs = rotor_pairs(airframe.positions, airframe.axes, airframe.spins)
        self._rotor_sets: dict[frozenset[int], RotorSet] = {}

    @property
    def rotor_count(self) -> int:
        return self.airframe.rotor_count

    def to_commands(self, variable: np.ndarray, rotors: np.ndarray | None = None) -> np.ndarray:
        """Allocation variable of ``rotors`` (default all) -> commands within limits (eq. 43: sqrt)."""
        index = slice(None) if rotors is None else rotors
        variable = np.clip(variable, self.lower[index], self.upper[index])
        commands = variable if self.variable_pitch else np.sqrt(variable)
        return np.clip(commands, self.airframe.command_min[index], self.airframe.command_max[index])

    def rotor_set(self, failed: Iterable[int] = ()) -> RotorSet:
        key = frozenset(int(i) for i in failed)
        cached = self._rotor_sets.get(key)
        if cached is not None:
            return cached
        m = self.rotor_count
        if any(i < 0 or i >= m for i in key):
            raise ValueError(f"failed rotor index out of range 0..{m - 1}: {sorted(key)}")
        mask = np.zeros(m, dtype=bool)
        mask[list(key)] = True
        active = np.flatnonzero(~mask)
        if active.size == 0:
            raise ValueError("every rotor has failed")
        lower, upper = self.lower[active], self.upper[active]
        rotor_set = RotorSet(
            failed=mask,
            active=active,
            lower=lower,
            upper=upper,
            scale=np.maximum(np.abs(lower), np.abs(upper)),
            pseudo_inverse=np.linalg.pinv(self.matrix[:, active]),
            safe_variable=self.variable(self.airframe.safe_command.astype(float)),
        )
        self._rotor_sets[key] = rotor_set
        return rotor_set

    def full_commands(self, rotors: RotorSet, active_commands: np.ndarray) -> np.ndarray:
        """Commands of all rotors: the working ones given, failed ones at the safe command."""
        commands = self.airframe.safe_command.astype(float).copy()
        commands[rotors.active] = active_commands
        return commands

    def within_limits(self, rotors: RotorSet, variable: np.ndarray) -> bool:
        tol = COMMAND_TOL * (rotors.upper - rotors.lower)
        return bool((variable >= rotors.lower - tol).all() and (variable <= rotors.upper + tol).all())

    def reproduces(self, commands: np.ndarray, wrench: np.ndarray, achieved: np.ndarray | None = None) -> bool:
        """The commands' wrench (``achieved``, if computed already) is ``wrench`` within WRENCH_TOL."""
        error = np.abs((self.wrench(commands) if achieved is None else achieved) - wrench)
        return bool((error <= WRENCH_TOL + 1e-9 * np.abs(wrench)).all())

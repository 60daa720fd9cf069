"""Control allocation: demanded body wrench -> rotor commands within limits.

Structured like PX4 ``control_allocation``: an *effectiveness source*
(:class:`EffectivenessModel`, built once from an :class:`Airframe`) and interchangeable
*allocation methods* behind one small interface (:class:`AllocationMethod`):

- :class:`ExactAllocation` - the paper's inversions: fixed pitch eq. 43 (B^-1, or the
  pseudo-inverse with failed rotors removed / more than six rotors) then the square root;
  variable pitch eq. 31-34 (closed form for opposite-spin pairs) or Newton on eq. 26.
  Feasible iff the wrench is reproduced within the command limits.
- :class:`PrioritizedAllocation` - when the exact solution violates a limit: a lexicographic
  (hard-priority) bounded least-squares solve, (1) body torque, (2) the force component
  along ``up`` (the one holding the weight), (3) the rest of the force; sequential QPs
  (quadprog), never clipping. Variable pitch: the theta^2 reaction torque is linearised and
  the solve repeated (SQP-like), commands always inside the box.

Wrench ``[fx, fy, fz, tx, ty, tz]`` in body axes (N, N m). No rclpy here.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from hexrotor_control.allocation.methods import EXACT, PRIORITIZED, SOLVERS
from hexrotor_control.allocation.model import EffectivenessModel, RotorSet, at_limits
from hexrotor_control.model.airframe import Airframe

# "auto": exact when within limits, else prioritized (the allocator node's allocation.method)
METHOD_NAMES: tuple[str, ...] = ("auto", *SOLVERS)


@dataclass(frozen=True)
class AllocationResult:
    """Outcome of one allocation; ``commands`` are always within the airframe limits."""

    commands: np.ndarray  # (m,) rad/s (fixed pitch) or rad (variable pitch)
    achieved_wrench: np.ndarray  # (6,) forward model (effectiveness.body_wrench) of commands
    demanded_wrench: np.ndarray  # (6,)
    saturated: np.ndarray  # (m,) bool: working rotor at a command limit
    feasible: bool  # demanded wrench reproduced within limits
    method: str  # "exact" or "prioritized"
    solve_time_s: float
    failed: np.ndarray  # (m,) bool: held at the safe command

    @property
    def unallocated_wrench(self) -> np.ndarray:
        return self.demanded_wrench - self.achieved_wrench


# ----------------------------------------------------------------------------- exact


# ----------------------------------------------------------------------- prioritized


# ---------------------------------------------------------------------------- facade


class Allocator:
    """Allocation for one airframe with matrices precomputed (call at the control rate)."""

    def __init__(self, airframe: Airframe) -> None:
        self.model = EffectivenessModel(airframe)

    @property
    def airframe(self) -> Airframe:
        return self.model.airframe

    def allocate(
        self,
        wrench: Sequence[float] | np.ndarray,
        *,
        up: Sequence[float] | np.ndarray | None = None,
        failed: Iterable[int] = (),
        method: str = "auto",
    ) -> AllocationResult:
        """Commands for body ``wrench`` [f; t]; ``up`` (body) is the force direction that holds
        the weight (default: the demanded force direction); ``failed`` rotors stay at the safe
        command. ``method``: "auto" (exact if feasible, else prioritized), "exact", "prioritized".
        """
        started = time.perf_counter()
        demanded = np.asarray(wrench, dtype=float).reshape(-1)
        if demanded.size != 6 or not np.isfinite(demanded).all():
            raise ValueError("wrench: expected 6 finite numbers [fx fy fz tx ty tz]")
        if method not in METHOD_NAMES:
            raise ValueError(f"method: expected one of {', '.join(METHOD_NAMES)}; got {method!r}")
        rotors = self.model.rotor_set(failed)
        up_vector = _up_direction(up, demanded[:3])
        if method in ("auto", "exact"):
            variable = EXACT.unconstrained(self.model, demanded, rotors)
            commands = self.model.full_commands(rotors, self.model.to_commands(variable, rotors.active))
            achieved = self.model.wrench(commands)
            feasible = self.model.within_limits(rotors, variable) and self.model.reproduces(commands, demanded, achieved)
            used = EXACT.name
            if method == "auto" and not feasible:
                commands = PRIORITIZED.solve_from(self.model, demanded, up_vector, rotors, variable)
                used = PRIORITIZED.name
                achieved = self.model.wrench(commands)
                feasible = self.model.reproduces(commands, demanded, achieved)
        else:
            commands, used = SOLVERS[method].solve(self.model, demanded, up_vector, rotors), method
            achieved = self.model.wrench(commands)
            feasible = self.model.reproduces(commands, demanded, achieved)
        return AllocationResult(
            commands=commands,
            achieved_wrench=achieved,
            demanded_wrench=demanded,
            saturated=self._saturated(commands, rotors),
            feasible=feasible,
            method=used,
            solve_time_s=time.perf_counter() - started,
            failed=rotors.failed.copy(),
        )

    def _saturated(self, commands: np.ndarray, rotors: RotorSet) -> np.ndarray:
        return at_limits(self.model.airframe, commands) & ~rotors.failed


def _up_direction(up: Sequence[float] | np.ndarray | None, force: np.ndarray) -> np.ndarray | None:
    if up is None:
        norm = np.linalg.norm(force)
        return force / norm if norm > 1e-12 else None
    vector = np.asarray(up, dtype=float).reshape(-1)
    norm = np.linalg.norm(vector)
    if vector.size != 3 or not np.isfinite(norm) or norm < 1e-12:
        raise ValueError("up: expected a non-zero 3-vector (body axes)")
    return vector / norm

"""What an allocation status says when a wrench is infeasible: which priority was kept, which traded, by how much."""
from __future__ import annotations

from typing import Iterable

import numpy as np

from hexrotor_control.allocation.allocator import AllocationResult
from hexrotor_control.allocation.methods import priority_errors
from hexrotor_control.allocation.model import WRENCH_TOL

TRADED_TOL = 10.0 * WRENCH_TOL  # N or N m: a priority level with a larger error was traded


def _rotor_list(indices: Iterable[int]) -> str:
    return ", ".join(str(i + 1) for i in indices)


def infeasibility_reason(result: AllocationResult, up: np.ndarray | None) -> str:
    """'' when feasible; else which priority level was kept and which traded, and by how much.

    ``up`` is the weight-holding direction passed to the allocator (None: the demanded force
    direction, as the allocator does).
    """
    if result.feasible:
        return ""
    demanded, achieved = result.demanded_wrench, result.achieved_wrench
    if up is None:
        norm = float(np.linalg.norm(demanded[:3]))
        up = demanded[:3] / norm if norm > 1e-12 else None
    errors = priority_errors(achieved, demanded, up)
    names = ("torque", "force along up", "force across up") if up is not None else ("torque", "force")
    units = ("N m", "N", "N")
    limited = np.flatnonzero(result.saturated & ~result.failed)
    if result.method == "exact":
        unallocated = demanded - achieved
        text = (f"exact inverse (eq. 43) clipped to the limits: {np.linalg.norm(unallocated[3:]):.3g} N m torque "
                f"and {np.linalg.norm(unallocated[:3]):.3g} N force unallocated")
    else:
        kept = [n for n, e in zip(names, errors) if e <= TRADED_TOL]
        traded = [f"{n} ({e:.3g} {u} unallocated)" for n, e, u in zip(names, errors, units) if e > TRADED_TOL]
        text = f"{result.method}: kept {', '.join(kept) if kept else 'nothing'}; traded {', '.join(traded)}"
    if limited.size:
        text += f"; rotors at limits: {_rotor_list(limited)}"
    if result.failed.any():
        text += f"; failed rotors: {_rotor_list(np.flatnonzero(result.failed))}"
    return text

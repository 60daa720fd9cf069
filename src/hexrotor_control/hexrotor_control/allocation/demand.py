"""The allocation demand in body axes: eq. 43's rotation of the world force, and the weight-holding direction."""
from __future__ import annotations

import numpy as np

from hexrotor_control.allocation.settings import UP_SOURCES
from hexrotor_control.model.frames import world_to_body

WORLD_UP = np.array([0.0, 0.0, 1.0])  # ENU vertical


def up_direction(source: str, attitude: np.ndarray) -> np.ndarray | None:
    """Body-axes direction of the weight-holding force for the priorities: ``weight`` = the world
    vertical R^T e_z; ``force`` = None (the allocator then uses the demanded force direction)."""
    if source == "weight":
        return world_to_body(attitude, WORLD_UP)
    if source == "force":
        return None
    raise ValueError(f"allocation.up_source: expected one of {', '.join(UP_SOURCES)}; got {source!r}")

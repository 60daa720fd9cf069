"""The allocation demand in body axes: eq. 43's rotation of the world force, the weight-holding
direction, and the demand (and commands) of hovering at an attitude.

Quaternions x, y, z, w, body -> world (ENU); forces N, torques N m.
"""
from __future__ import annotations

import numpy as np

from hexrotor_control.allocation.allocator import AllocationResult, Allocator
from hexrotor_control.allocation.settings import UP_SOURCES
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.frames import UP_ENU, world_to_body


def body_wrench_demand(attitude: np.ndarray, world_force: np.ndarray, body_torque: np.ndarray) -> np.ndarray:
    """[R^T f0, t_b]: the world force of eq. 53 in body axes (eq. 43), beside the body torque."""
    return np.concatenate([world_to_body(attitude, world_force), np.asarray(body_torque, dtype=float)])


def up_direction(source: str, attitude: np.ndarray) -> np.ndarray | None:
    """Body-axes direction of the weight-holding force for the priorities: ``weight`` = the world
    vertical R^T e_z; ``force`` = None (the allocator then uses the demanded force direction)."""
    if source == "weight":
        return world_to_body(attitude, UP_ENU)
    if source == "force":
        return None
    raise ValueError(f"allocation.up_source: expected one of {', '.join(UP_SOURCES)}; got {source!r}")


def hover_demand(airframe: Airframe, attitude: np.ndarray) -> np.ndarray:
    """Body wrench that holds the vehicle still at ``attitude``: [R^T (m g e_z), 0] (eq. 52 at rest)."""
    return body_wrench_demand(attitude, airframe.weight * UP_ENU, np.zeros(3))


def hover_allocation(airframe: Airframe, attitude: np.ndarray, allocator: Allocator | None = None) -> AllocationResult:
    """The allocation of :func:`hover_demand` (eq. 43, or eq. 31-34 for variable pitch); check
    ``feasible`` before using its commands."""
    allocator = allocator or Allocator(airframe)
    return allocator.allocate(hover_demand(airframe, attitude), up=up_direction("weight", attitude))

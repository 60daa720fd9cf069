"""Estimated vehicle state as the controllers and the allocator see it (no rclpy)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Odom:
    """One odometry sample. World = ENU (``odom``), body = ``base_link``."""

    stamp_ns: int  # sample time, ns (ROS time: sim time under use_sim_time)
    position: np.ndarray  # (3,) m, world
    velocity: np.ndarray  # (3,) m/s, world
    attitude: np.ndarray  # (4,) unit quaternion x, y, z, w, body -> world
    body_rate: np.ndarray  # (3,) rad/s, body axes

    @property
    def time(self) -> float:
        return self.stamp_ns * 1e-9

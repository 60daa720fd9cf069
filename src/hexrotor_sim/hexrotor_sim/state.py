"""The simulator's true state of the vehicle: rigid body plus the actual rotor states (no rclpy).

Conventions (docs/architecture.md): world = ROS ENU (z up); body = the paper's body
axes (base_link); quaternion x, y, z, w (scipy order), body -> world; body rate
in body axes. Flat vector layout (:meth:`SimulatorState.to_vector`):
``[position(3), velocity(3), attitude(4), body_rate(3), rotor(m)]``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hexrotor_control.model.state import VehicleState

POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
ATTITUDE = slice(6, 10)
BODY_RATE = slice(10, 13)
RIGID_BODY_SIZE = 13


@dataclass
class SimulatorState:
    """True (or measured) state of the vehicle.

    ``rotor`` is the *actual* rotor state after the motor lag: rotor speed in
    rad/s (fixed pitch) or collective pitch in rad (variable pitch).
    """

    position: np.ndarray  # (3,) m, ENU
    velocity: np.ndarray  # (3,) m/s, ENU
    attitude: np.ndarray  # (4,) unit quaternion x, y, z, w, body -> world
    body_rate: np.ndarray  # (3,) rad/s, body axes
    rotor: np.ndarray  # (m,) rad/s or rad

    def __post_init__(self) -> None:
        self.position = np.array(self.position, dtype=float).reshape(3)
        self.velocity = np.array(self.velocity, dtype=float).reshape(3)
        self.attitude = np.array(self.attitude, dtype=float).reshape(4)
        self.body_rate = np.array(self.body_rate, dtype=float).reshape(3)
        self.rotor = np.array(self.rotor, dtype=float).reshape(-1)

    def to_vector(self) -> np.ndarray:
        return np.concatenate([self.position, self.velocity, self.attitude, self.body_rate, self.rotor])

    @classmethod
    def from_vector(cls, vector: np.ndarray) -> "SimulatorState":
        vector = np.asarray(vector, dtype=float)
        return cls(
            position=vector[POSITION],
            velocity=vector[VELOCITY],
            attitude=vector[ATTITUDE],
            body_rate=vector[BODY_RATE],
            rotor=vector[RIGID_BODY_SIZE:],
        )

    def copy(self) -> "SimulatorState":
        return SimulatorState.from_vector(self.to_vector())

    def vehicle_state(self) -> VehicleState:
        """What odometry carries of it (the control side's state: ``body_rate`` is ``angular_velocity``)."""
        return VehicleState(position=self.position, velocity=self.velocity, attitude=self.attitude,
                            angular_velocity=self.body_rate)

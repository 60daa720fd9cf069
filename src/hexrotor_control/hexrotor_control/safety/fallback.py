"""The fallback the allocator flies by itself from odometry: hold, then land, then motors off.

* Fully actuated (every rotor working): eq. 53 toward the hold point (the position where the
  fault began; while landing the reference sinks at ``land_speed``), eq. 55/58/59 toward the level
  attitude at the current heading, allocated like the controllers' wrench (eq. 43: R^T f0).
* Thrust axis (a rotor failed, :mod:`hexrotor_control.allocation.thrust_axis`): the same eq. 53
  force f; the body thrust axis a is tilted toward f (PD on the tilt a x R^T f/|f|, damping only
  the body rate across the axis) and the thrust is f . R a - an under-actuated multirotor, free
  to spin about its thrust axis. R is the attitude predicted ``tilt_lookahead`` s ahead at the
  measured body rate: the spin turns the body while the motors lag and the loop is late.
* :class:`LandDetector`: landed when the landing reference is ``land_detect_gap`` below the
  vehicle and its speed stays below ``land_detect_speed`` for ``land_detect_time`` (the vehicle
  stopped though it is told to sink: it is on the ground).

Time is the odometry stamp (s). No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.allocation.demand import body_wrench_demand, up_direction
from hexrotor_control.allocation.thrust_axis import allocate_along_axis, thrust_axis
from hexrotor_control.control.laws import (
    AttitudeController,
    AttitudeGains,
    AttitudeReference,
    PositionController,
    PositionGains,
    PositionReference,
)
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.frames import cross3, rotate_vector, rotation_matrix, rotation_vector_matrix
from hexrotor_control.model.geometry import level_attitude, level_yaw
from hexrotor_control.model.state import VehicleState
from hexrotor_control.safety.config import FailsafeConfig


@dataclass(frozen=True)
class FallbackCommand:
    """Rotor commands of the fallback and what they were meant to produce (body wrench)."""

    commands: np.ndarray
    demanded_wrench: np.ndarray
    method: str  # "fallback" (fully actuated) or "thrust_axis"


class LandDetector:
    def __init__(self, config: FailsafeConfig) -> None:
        self.config = config
        self._since: float | None = None

    def reset(self) -> None:
        self._since = None

    def update(self, t: float, state: VehicleState, reference_height: float) -> bool:
        c = self.config
        still = float(np.linalg.norm(state.velocity)) < c.land_detect_speed
        if reference_height <= state.position[2] - c.land_detect_gap and still:
            if self._since is None:
                self._since = t
            return t - self._since >= c.land_detect_time
        self._since = None
        return False


class FallbackController:
    """Hold and land from odometry alone; one instance per allocator (or simulated flight controller)."""

    def __init__(self, airframe: Airframe, config: FailsafeConfig, allocator: Allocator | None = None) -> None:
        self.airframe = airframe
        self.config = config
        self.allocator = allocator or Allocator(airframe)
        self.position_controller = PositionController.from_airframe(
            airframe, PositionGains(damping_ratio=config.position_damping, natural_frequency=config.position_frequency))
        self.attitude_controller = AttitudeController.from_airframe(
            airframe, AttitudeGains(rate_gain=config.rate_gain, attitude_gain=config.attitude_gain))
        self.land_detector = LandDetector(config)
        self.failed: tuple[int, ...] = ()
        self.axis: np.ndarray | None = None  # body thrust axis when a rotor has failed
        self._hold_position: np.ndarray | None = None
        self._hold_attitude: np.ndarray | None = None
        self._land_start: tuple[float, float] | None = None  # (t, height)
        self._last: np.ndarray | None = None

    def set_failed(self, failed: Iterable[int]) -> None:
        """Rotors (0-based) that no longer work; with any, fly about the thrust axis they leave."""
        self.failed = tuple(sorted(set(int(i) for i in failed)))
        try:
            self.axis = thrust_axis(self.allocator.model, self.failed) if self.failed else None
        except ValueError:  # no zero-torque force left (several rotors): best effort, torque first
            self.axis = None

    def hold(self, state: VehicleState) -> None:
        """Hold where the vehicle is now, level at its heading."""
        self._hold_position = np.array(state.position, dtype=float)
        self._hold_attitude = level_attitude(level_yaw(state.attitude, self.airframe), self.airframe)
        self._land_start = None
        self.land_detector.reset()
        self.position_controller.reset()

    def land(self, t: float, state: VehicleState) -> None:
        """Sink from here at ``land_speed`` (the hold point's horizontal position is kept)."""
        if self._hold_position is None:
            self.hold(state)
        self._land_start = (float(t), float(state.position[2]))
        self.land_detector.reset()

    @property
    def holding(self) -> bool:
        return self._hold_position is not None

    def reference(self, t: float) -> PositionReference:
        assert self._hold_position is not None
        position = self._hold_position.copy()
        velocity = np.zeros(3)
        if self._land_start is not None:
            t0, z0 = self._land_start
            position[2] = z0 - self.config.land_speed * max(t - t0, 0.0)
            velocity[2] = -self.config.land_speed
        return PositionReference(position=position, velocity=velocity)

    def landed(self, t: float, state: VehicleState) -> bool:
        return self._land_start is not None and self.land_detector.update(t, state, self.reference(t).position[2])

    def command(self, t: float, state: VehicleState) -> FallbackCommand:
        """Rotor commands for odometry ``state`` at time ``t`` (s)."""
        if self._hold_position is None:
            self.hold(state)
        force = self.position_controller.update(t, state, self.reference(t)).force  # eq. 53 (world)
        if self.axis is None:
            torque = self.attitude_controller.update(t, state, AttitudeReference(attitude=self._hold_attitude)).torque
            wrench = body_wrench_demand(state.attitude, force, torque)  # eq. 43: R^T f0
            result = self.allocator.allocate(wrench, up=up_direction("weight", state.attitude),
                                             failed=self.failed)
            self._last = result.commands
            return FallbackCommand(result.commands, wrench, "fallback")
        return self._thrust_axis_command(state, force)

    def _thrust_axis_command(self, state: VehicleState, force: np.ndarray) -> FallbackCommand:
        axis = self.axis
        c = self.config
        omega = np.asarray(state.angular_velocity, dtype=float)
        # the attitude when these commands will have acted: the vehicle spins about its axis while
        # the motors lag (and the loop is late), so the tilt is controlled tilt_lookahead s ahead
        ahead = rotation_matrix(state.attitude) @ rotation_vector_matrix(omega * c.tilt_lookahead)
        thrust = max(float(force @ (ahead @ axis)), 0.0)
        direction = ahead.T @ (force / max(float(np.linalg.norm(force)), 1e-9))
        across = omega - (omega @ axis) * axis  # the spin about the thrust axis is left free
        J = self.airframe.inertia
        torque = cross3(omega, J @ omega) + J @ (c.tilt_gain * cross3(axis, direction) - c.tilt_rate_gain * across)
        commands = allocate_along_axis(self.allocator.model, self.failed, axis, thrust, torque, self._last)
        self._last = commands
        return FallbackCommand(commands, np.concatenate([axis * thrust, torque]), "thrust_axis")

    def open_loop(self, attitude: np.ndarray, world_force: np.ndarray) -> FallbackCommand:
        """Commands for a world force at a (last known) attitude with zero torque: the open-loop descent."""
        if self.axis is None:
            wrench = body_wrench_demand(attitude, world_force, np.zeros(3))
            result = self.allocator.allocate(wrench, up=up_direction("weight", attitude), failed=self.failed)
            return FallbackCommand(result.commands, wrench, "descent")
        thrust = max(float(world_force @ rotate_vector(attitude, self.axis)), 0.0)
        commands = allocate_along_axis(self.allocator.model, self.failed, self.axis, thrust, np.zeros(3), self._last)
        return FallbackCommand(commands, np.concatenate([self.axis * thrust, np.zeros(3)]), "descent")

"""Open-loop descent when odometry is gone: brake the last known velocity, then sink slowly.

From the last odometry (position p0, velocity v0, attitude q0) and the height of the fence
floor z_f (the ground, as far as the vehicle knows):

1. brake: world force m (g e_z - v0 / T_b) for T_b = |v0| / a_b (a_b = ``descent_brake_acceleration``);
2. sink: thrust (1 - eps) m g along world up, eps = v_t^2 / (2 g h) for the height h left above
   the floor (v_t = ``descent_touchdown_speed``; eps within [EPS_MIN, EPS_MAX]): the vehicle
   reaches the floor at about v_t after T_s = sqrt(2 h / (eps g));
3. over after T_b + DESCENT_MARGIN * T_s + 1 s (at most ``descent_max_time``): motors off. The
   margin is twice the sink: without odometry nothing tells the vehicle it is down, and a descent
   interrupted on the way (its commands late on a starved machine, and the flight controller's own
   hold arresting the sink meanwhile) arrives later than planned; motors off in the air would drop
   it. The price: up to T_s + 1 s on the ground at (1 - eps) of the hover thrust.

Zero torque throughout (the attitude stays where it was). The world force is turned into the
body axes with the last known attitude. No rclpy.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hexrotor_control.model.frames import UP_ENU
from hexrotor_control.model.state import VehicleState
from hexrotor_control.safety.config import FailsafeConfig

EPS_MIN = 0.005  # thrust deficit share of the weight: at least this (it always sinks)
EPS_MAX = 0.1  # and at most this
DESCENT_MARGIN = 2.0  # the sinking phase is given this many times its planned time before motors off
BRAKE_MIN_SPEED = 0.05  # m/s: slower than this is not braked


@dataclass(frozen=True)
class DescentPlan:
    start: float  # steady s
    attitude: np.ndarray
    brake_force: np.ndarray  # N, world
    brake_time: float  # s
    sink_force: np.ndarray  # N, world
    duration: float  # s until motors off

    def force(self, now: float) -> np.ndarray:
        return self.brake_force if now - self.start < self.brake_time else self.sink_force

    def over(self, now: float) -> bool:
        return now - self.start >= self.duration


def plan_descent(now: float, state: VehicleState, mass: float, gravity: float, floor: float,
                 config: FailsafeConfig) -> DescentPlan:
    """The open-loop descent from the last odometry ``state`` (see the module text)."""
    velocity = np.asarray(state.velocity, dtype=float)
    speed = float(np.linalg.norm(velocity))
    weight = mass * gravity * UP_ENU
    if speed > BRAKE_MIN_SPEED:
        brake_time = speed / config.descent_brake_acceleration
        brake_force = weight - mass * velocity / brake_time
    else:
        brake_time, brake_force = 0.0, weight
    height = max(float(state.position[2]) + 0.5 * float(velocity[2]) * brake_time - floor, 0.0)
    eps = EPS_MAX if height <= 0.0 else min(max(config.descent_touchdown_speed**2 / (2.0 * gravity * height), EPS_MIN),
                                            EPS_MAX)
    sink_time = float(np.sqrt(2.0 * height / (eps * gravity)))
    duration = min(brake_time + DESCENT_MARGIN * sink_time + 1.0, config.descent_max_time)
    return DescentPlan(start=now, attitude=np.array(state.attitude, dtype=float), brake_force=brake_force,
                       brake_time=brake_time, sink_force=(1.0 - eps) * weight, duration=duration)

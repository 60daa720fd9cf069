"""Rigid-body dynamics of the hexrotor with motor lag, fixed-step RK4 (no rclpy).

Equations (paper Sec. IV, written in the ENU world frame and the paper's body axes):

* translation, eq. 52 in ENU:  m r'' = R f_b - m g e_z + f_drag + f_ext
* rotation, eq. 48/50:        J w' = t_b - w x (J w + h_r) - h_r'
  with the rotor angular momentum h_r = J_r sum_i s_i v_i n_i (eq. 49, body axes;
  for the paper's rotors this is J_r (v5 - v2, v1 - v4, v3 - v6)). Fixed pitch:
  v_i is the actual rotor speed and h_r' follows from the motor-lag rate.
  Variable pitch: the rotors turn at ``fixed_speed``, so h_r is constant
  (zero for paired spins) and h_r' = 0.
* attitude kinematics, eq. 71:  q' = 1/2 q o (0, w)  (written here for x, y, z, w)
* motor lag (Sec. VIII's 0.1 s motor time constant): c' = (c_cmd - c)/tau,
  c_cmd clipped to [command_min, command_max]; tau = 0 -> c = c_cmd.

The rotor wrench t_b, f_b is the forward model of ``hexrotor_control.model.effectiveness``
(eq. 26 / 39) evaluated at the *actual* rotor state.

Integration: classical RK4 on (r, r', q, w) with the rotor command held over the
step (zero-order hold). The motor lag is linear with a constant input, so within
a step it is integrated exactly, c(s) = c_cmd + (c0 - c_cmd) exp(-s/tau), and
the RK4 stages use c at s = 0, h/2, h (stable for any tau/h). The quaternion is
renormalised after every step.

Additions that are not in the paper (documented in docs/paper-notes.md): the
ground plane, drag, wind and gusts, external wrenches, rotor failures, and odometry
noise (:mod:`hexrotor_sim.disturbances`, :mod:`hexrotor_sim.sim_config`).

Ground model (simple on purpose): a plane at ENU z = ``ground.height``. After each
step, if the vehicle is at or below it, z is clamped to the plane; if the net
vertical force (rotors + disturbances - weight, at rest) points down, the vehicle
*rests*: velocity and body rate are zeroed (infinite static friction, no bounce,
no tipping). Otherwise it lifts off with its vertical velocity floored at 0.
A landed vehicle with its motors off therefore stays at z = height, at rest.
"""
from __future__ import annotations

import math

import numpy as np
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.effectiveness import ForwardModel, rotor_momentum_map
from hexrotor_control.model.frames import rotate_vector, world_to_body
from hexrotor_control.model.geometry import level_attitude

from hexrotor_sim.disturbances import FailureSchedule, GustModel, OdometryNoise
from hexrotor_sim.rk4_kernel import rk4_step, rk4_steps
from hexrotor_sim.sim_config import SimulationConfig
from hexrotor_sim.state import ATTITUDE, BODY_RATE, RIGID_BODY_SIZE, VELOCITY, SimulatorState


class Simulator:
    """One vehicle: airframe + simulation settings + true state and time.

    ``step(rotor_cmd, dt)`` advances one RK4 step; ``advance(rotor_cmd, duration)``
    runs equal substeps no longer than ``config.dt``. ``rotor_cmd`` is one command
    per rotor (rad/s for fixed pitch, rad for variable pitch), held over the step.
    """

    def __init__(
        self,
        airframe: Airframe,
        config: SimulationConfig | None = None,
        state: SimulatorState | None = None,
    ) -> None:
        self.airframe = airframe
        self.config = config if config is not None else SimulationConfig()
        m = airframe.rotor_count
        self._rotor_count = m
        self._variable_pitch = airframe.rotor_kind == "variable_pitch"
        self._mass = float(airframe.mass)
        self._gravity = float(airframe.gravity)
        self._inertia = np.array(airframe.inertia, dtype=float)
        self._inertia_inv = np.linalg.inv(self._inertia)
        self._tau = float(airframe.motor_time_constant)
        self._command_min = np.asarray(airframe.command_min, dtype=float)
        self._command_max = np.asarray(airframe.command_max, dtype=float)
        safe = np.asarray(airframe.safe_command, dtype=float)
        if safe.size != m:
            safe = np.zeros(m)
        self._safe = np.clip(safe, self._command_min, self._command_max)
        self._forward = ForwardModel(airframe)  # eq. 26 / 39: w = B a(c) + B_r c^2 + w_0
        # eq. 49: h_r = J_r sum_i s_i v_i n_i = H v (body axes)
        self._momentum_map = rotor_momentum_map(airframe)  # eq. 49: h_r = H v
        self._gyroscopic = airframe.rotor_inertia > 0.0
        self._constant_momentum = self._momentum_map @ np.full(m, float(airframe.fixed_speed))
        self._wind = np.asarray(self.config.wind, dtype=float)
        self._external_force = np.asarray(self.config.external_force, dtype=float)
        self._external_torque = np.asarray(self.config.external_torque, dtype=float)
        self._drag = float(self.config.drag)
        self._ground_enabled = bool(self.config.ground.enabled)
        self._ground_height = float(self.config.ground.height)
        self._gust = GustModel(self.config.gust)
        self._gusty = self._gust.active
        self._noise = OdometryNoise(self.config.noise)
        self._failures = FailureSchedule(self.config.failures, m)
        self.reset(state)

    # ------------------------------------------------------------------ state
    def initial_state(self) -> SimulatorState:
        """At ``initial_position``, level (reference plane horizontal) at ``initial_yaw``, at rest, motors at the safe command."""
        return SimulatorState(
            position=self.config.initial_position,
            velocity=np.zeros(3),
            attitude=level_attitude(self.config.initial_yaw, self.airframe),
            body_rate=np.zeros(3),
            rotor=self._safe.copy(),
        )

    def reset(self, state: SimulatorState | None = None, time: float = 0.0) -> None:
        """Restart at ``state`` (default :meth:`initial_state`) and ``time``; reseeds gusts and noise."""
        state = self.initial_state() if state is None else state
        vector = state.to_vector()
        if vector.size != RIGID_BODY_SIZE + self._rotor_count:
            raise ValueError(f"state: expected {self._rotor_count} rotor states, got {vector.size - RIGID_BODY_SIZE}")
        if not np.isfinite(vector).all():
            raise ValueError("state: contains NaN or Inf")
        norm = np.linalg.norm(vector[ATTITUDE])
        if norm < 1e-9:
            raise ValueError("state: attitude quaternion has zero norm")
        vector[ATTITUDE] /= norm
        self._rigid = vector[:RIGID_BODY_SIZE].copy()
        self._rotor = vector[RIGID_BODY_SIZE:].copy()
        self._time = float(time)
        self._command = self._rotor.copy()
        self._gust.reset()
        self._noise.reset()
        self._on_ground = False
        self._rotor_wrench = self._forward.wrench(self._rotor)
        self._applied_inputs: tuple | None = None  # the last step's wrench inputs (applied_wrench)
        self._contact()

    @property
    def state(self) -> SimulatorState:
        """A copy of the true state."""
        return SimulatorState.from_vector(np.concatenate([self._rigid, self._rotor]))

    @property
    def time(self) -> float:
        return self._time

    @property
    def rotor_speeds(self) -> np.ndarray:
        """Actual rotor states after the motor lag (rad/s, or rad for variable pitch)."""
        return self._rotor.copy()

    @property
    def rotor_command(self) -> np.ndarray:
        """The command of the last step after clipping and failures."""
        return self._command.copy()

    @property
    def rotor_wrench(self) -> np.ndarray:
        """Aerodynamic body wrench [f, t] of the rotors at the end of the last step (eq. 26 / 39)."""
        return self._rotor_wrench.copy()

    @property
    def applied_wrench(self) -> np.ndarray:
        """Body wrench [f, t] at the end of the last step: rotors (incl. the -h_r' motor reaction)
        plus drag and external disturbances; no gravity, no ground reaction, no inertial terms."""
        if self._applied_inputs is None:
            return self._rotor_wrench.copy()
        return self._disturbed_wrench(*self._applied_inputs)

    @property
    def on_ground(self) -> bool:
        return self._on_ground

    @property
    def wind(self) -> np.ndarray:
        """Air velocity (ENU, m/s) used in the next step: constant wind + gust."""
        return self._wind + self._gust.velocity

    def failed_rotors(self) -> np.ndarray:
        """Boolean mask of rotors failed at the current time."""
        return self._failures.failed(self._time)

    def measure(self, state: SimulatorState | None = None) -> SimulatorState:
        """Noisy odometry of ``state`` (default: the true state); the true state is unchanged."""
        return self._noise.measure(self.state if state is None else state)

    # ------------------------------------------------------------- integrate
    def advance(self, rotor_cmd: np.ndarray, duration: float) -> SimulatorState:
        """Hold ``rotor_cmd`` for ``duration`` s in equal substeps no longer than ``config.dt``."""
        duration = float(duration)
        if not math.isfinite(duration) or duration < 0.0:
            raise ValueError(f"duration: must be finite and non-negative, got {duration}")
        steps = max(1, math.ceil(duration / self.config.dt - 1e-9)) if duration > 0.0 else 0
        if steps:
            command = self._checked_command(rotor_cmd)
            h = duration / steps
            if (self._tau <= 0.0 and self._gyroscopic) or self._failure_starts_within(h, steps):
                for _ in range(steps):  # what changes between steps is handled here
                    self._step(command, h)
            else:
                command = self._with_failures(command)
                while steps:  # one compiled loop until the end or a ground contact
                    steps -= self._steps(command, h, steps)
        return self.state

    def step(self, rotor_cmd: np.ndarray, dt: float | None = None) -> SimulatorState:
        """One RK4 step of ``dt`` s (default ``config.dt``) with ``rotor_cmd`` held; returns the new state."""
        h = self.config.dt if dt is None else float(dt)
        if not math.isfinite(h) or h <= 0.0:
            raise ValueError(f"dt: must be positive and finite, got {h}")
        self._step(self._checked_command(rotor_cmd), h)
        return self.state

    def _failure_starts_within(self, h: float, steps: int) -> bool:
        """A rotor failure begins at one of the next ``steps`` step starts (so the command changes)."""
        if not self._failures.scheduled:
            return False
        return bool(np.any(self._failures.failed(self._time) != self._failures.failed(self._time + (steps - 1) * h)))

    def _steps(self, command: np.ndarray, h: float, steps: int) -> int:
        """Up to ``steps`` steps with one command (no failure beginning, no rotor jump) in one compiled
        call that stops at a ground contact; returns the steps done. The gusts' random draws for the
        steps are made first, and made again for the steps flown if a contact cut the loop short."""
        f = self._forward
        floor = self._ground_height if self._ground_enabled else -math.inf
        gust = self._gust
        before = (gust.velocity, gust.rng_state) if self._gusty else None
        decay, kicks = gust.kicks(steps, h)
        done, y, c_full, wrench, constants, air, velocity = rk4_steps(  # compiled: hexrotor_sim/rk4_kernel.py
            steps, self._rigid, self._rotor, command, h, self._tau, f.matrix, f.reaction, f.offset,
            self._variable_pitch, self._momentum_map, self._gyroscopic, self._constant_momentum,
            self._external_force, self._external_torque, self._drag, self._wind, gust.velocity, decay, kicks,
            self._mass, self._gravity, self._inertia, self._inertia_inv, floor)
        if before is not None:
            if done < steps:  # draw again exactly what the steps flown used
                gust.velocity, gust.rng_state = before
                gust.kicks(done, h)
            gust.velocity = velocity
        self._finish(y, c_full, command, wrench, constants, air, h, done)
        return done

    def _step(self, checked: np.ndarray, h: float) -> None:
        """One step with a checked, clipped command (the failures of the step's start time applied here)."""
        command = self._with_failures(checked)
        if self._tau <= 0.0 and self._gyroscopic and not self._variable_pitch:
            # tau = 0: the rotors jump; a jump of h_r is an angular impulse on the body,
            # J dw = -dh_r (eq. 50 integrated over the jump: total angular momentum kept).
            self._rigid[BODY_RATE] -= self._inertia_inv @ (self._momentum_map @ (command - self._rotor))
        air = self._wind + self._gust.velocity if self._gusty else self._wind  # held over the step
        f = self._forward
        y, c_full, wrench, constants = rk4_step(  # compiled: hexrotor_sim/rk4_kernel.py
            self._rigid, self._rotor, command, h, self._tau, f.matrix, f.reaction, f.offset, self._variable_pitch,
            self._momentum_map, self._gyroscopic, self._constant_momentum, self._external_force,
            self._external_torque, self._drag, air, self._mass, self._gravity, self._inertia,
            self._inertia_inv)
        self._finish(y, c_full, command, wrench, constants, air, h, 1)
        if self._gusty:
            self._gust.advance(h)

    def _finish(self, y: np.ndarray, rotor: np.ndarray, command: np.ndarray, wrench: np.ndarray,
                constants: np.ndarray, air: np.ndarray, h: float, steps: int) -> None:
        """Take the state after ``steps`` steps of ``h``; the ground contact after the last one."""
        self._rigid = y
        self._rotor = rotor
        self._command = command
        for _ in range(steps):
            self._time += h  # summed step by step, as the failure times are compared with it
        self._rotor_wrench = wrench
        if self._ground_enabled and y[2] <= self._ground_height:
            self._applied_inputs = ((wrench, constants), air, y.copy())  # before contact changes the state
            self._contact()
        else:
            self._applied_inputs = ((wrench, constants), air, y)
            self._on_ground = False

    # --------------------------------------------------------------- helpers
    def _checked_command(self, rotor_cmd: np.ndarray) -> np.ndarray:
        """The command as floats, checked (count, finite) and clipped to the command range."""
        command = np.asarray(rotor_cmd, dtype=float).reshape(-1)
        if command.size != self._rotor_count:
            raise ValueError(f"rotor_cmd: expected {self._rotor_count} commands, got {command.size}")
        if not np.isfinite(command).all():
            raise ValueError("rotor_cmd: contains NaN or Inf")
        return np.clip(command, self._command_min, self._command_max)

    def _with_failures(self, command: np.ndarray) -> np.ndarray:
        """A failed rotor gets the safe command; its speed decays with the lag."""
        if not self._failures.scheduled:
            return command
        failed = self._failures.failed(self._time)
        return np.where(failed, self._safe, command) if failed.any() else command

    def _disturbed_wrench(self, stage: tuple[np.ndarray, np.ndarray], air: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Rotor wrench plus drag and the external force, in body axes (computed when asked for)."""
        wrench, constants = stage
        torque = constants[3:6].copy()
        force_world = self._external_force + self.config.drag * (air - y[VELOCITY])
        return np.concatenate([wrench[:3] + world_to_body(y[ATTITUDE], force_world), torque])

    def _contact(self) -> None:
        """Ground plane (not in the paper): clamp, then rest or lift off (module docstring)."""
        ground = self.config.ground
        if not ground.enabled or self._rigid[2] > ground.height:
            self._on_ground = False
            return
        self._rigid[2] = ground.height
        at_rest = self.config.drag * self.wind[2]  # drag on a vehicle at rest
        lift = rotate_vector(self._rigid[ATTITUDE], self._rotor_wrench[:3])[2] + self._external_force[2] + at_rest
        if lift <= self._mass * self._gravity:
            self._rigid[VELOCITY] = 0.0
            self._rigid[BODY_RATE] = 0.0
            self._on_ground = True
        else:
            self._rigid[5] = max(self._rigid[5], 0.0)
            self._on_ground = False


def warm_up() -> None:
    """Compile the RK4 kernels with the simulator's argument types into numba's on-disk cache (or load them
    from it): ``make setup`` runs this, so a simulator's first start does not pay the compilation (~3 s)."""
    from hexrotor_control.model.airframe import load_airframe
    from hexrotor_control.model.params import default_airframe_path

    simulator = Simulator(load_airframe(default_airframe_path()))
    command = simulator.rotor_speeds
    simulator.advance(command, 0.002)  # rk4_steps
    simulator.step(command)  # rk4_step


if __name__ == "__main__":
    warm_up()

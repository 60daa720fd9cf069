"""Position and attitude control laws (paper Sec. V-VII), RotorPy style.

``controller.update(t, state, reference) -> command``; no rclpy, no simulator.
World frame ENU, body frame = the paper's body axes, quaternions x,y,z,w
body -> world (see :mod:`hexrotor_control.model.frames`, the only place where the
paper's z-down, scalar-first conventions are converted).

Position (eq. 53, with the desired *acceleration* as feed-forward, docs/paper-notes.md)::

    f0 = m g e_z + m [ r''_d - 2 xi c (r' - r'_d) - c^2 (r - r_d) - k_i I ],  I = int (r - r_d) dt

With a flight envelope (:mod:`hexrotor_control.control.envelope`) the same law is flown as the
cascade it is — v_sp = r'_d - c/(2 xi) (r - r_d), a = r''_d - 2 xi c (r' - v_sp) - k_i I,
f0 = m g e_z + m a — with r_d clamped into the fence, v_sp limited to the speeds and a to the
accelerations; far from the limits it is eq. 53 (to rounding).

Attitude (eq. 55, 58, 59 and Fig. 11)::

    q_m = q* o q_d                 (shortest: -q_m if its scalar part is negative)
    w_ref = e [q_m]_123 + w_d + w'_d / d
    t_b = w x (J w) + J d (w_ref - w)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from hexrotor_control.control.envelope import FlightEnvelope
from hexrotor_control.model.frames import (
    IDENTITY_XYZW,
    canonical_quaternion,
    cross3,
    gravity_enu,
    normalize_quaternion,
    quat_conjugate,
    quat_multiply,
)
from hexrotor_control.model.state import VehicleState

Gain = Union[float, np.ndarray]  # a scalar or a per-axis 3-vector (body axes)

# Table 3
TABLE3_DAMPING_RATIO = 0.7  # xi
TABLE3_NATURAL_FREQUENCY = 2.0 * math.pi * 0.2  # c, rad/s
TABLE3_RATE_GAIN = 2.0 * math.pi * 0.2  # d, 1/s
TABLE3_ATTITUDE_GAIN = 2.0 * math.pi  # e, 1/s

# An integrator step longer than this (a pause, a clock jump) is not integrated.
MAX_INTEGRATION_STEP = 0.5  # s


def _zeros() -> np.ndarray:
    return np.zeros(3)


def _vec3(value: Any, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.size != 3 or not np.isfinite(array).all():
        raise ValueError(f"{name}: expected 3 finite numbers, got {value!r}")
    return array


@dataclass(frozen=True)
class PositionReference:
    """r_d, r'_d, r''_d in ENU (eq. 53-54)."""

    position: np.ndarray = field(default_factory=_zeros)
    velocity: np.ndarray = field(default_factory=_zeros)
    acceleration: np.ndarray = field(default_factory=_zeros)


@dataclass(frozen=True)
class AttitudeReference:
    """q_d (x,y,z,w, body->ENU), w_d and w'_d in body axes (eq. 58, 71)."""

    attitude: np.ndarray = field(default_factory=lambda: IDENTITY_XYZW.copy())
    angular_velocity: np.ndarray = field(default_factory=_zeros)
    angular_acceleration: np.ndarray = field(default_factory=_zeros)


@dataclass(frozen=True)
class PositionGains:
    """xi, c (Table 3) and an optional integral term (off by default; the paper has none)."""

    damping_ratio: float = TABLE3_DAMPING_RATIO  # xi
    natural_frequency: float = TABLE3_NATURAL_FREQUENCY  # c, rad/s
    integral_gain: float = 0.0  # k_i, 1/s^3 (acceleration per metre-second of error)
    integral_limit: float = 2.0  # m/s^2 per axis: |k_i I| is clamped to this (anti-windup)


@dataclass(frozen=True)
class AttitudeGains:
    """d (rate loop, eq. 55-56) and e (attitude loop, Fig. 11): scalars or body-axis 3-vectors."""

    rate_gain: Gain = TABLE3_RATE_GAIN  # d, 1/s
    attitude_gain: Gain = TABLE3_ATTITUDE_GAIN  # e, 1/s


@dataclass(frozen=True)
class ForceCommand:
    """World (ENU) force f0 (N) and the part of it due to the integral term."""

    force: np.ndarray
    integral_force: np.ndarray


@dataclass(frozen=True)
class TorqueCommand:
    """Body torque t_b (N m), the rate reference (eq. 58) and the mismatch q_m (eq. 59, x,y,z,w)."""

    torque: np.ndarray
    rate_reference: np.ndarray
    mismatch: np.ndarray


# ---------------------------------------------------------------- position
class PositionController:
    """Eq. 53 in ENU with acceleration feed-forward; closes to eq. 54 on m r'' = f0 + m g."""

    def __init__(self, mass: float, gravity: float, gains: PositionGains | None = None,
                 envelope: FlightEnvelope | None = None) -> None:
        if not (mass > 0.0 and math.isfinite(mass)):
            raise ValueError(f"mass must be positive, got {mass}")
        self.mass = float(mass)
        self.gravity = float(gravity)
        self.gains = gains or PositionGains()
        self.envelope = envelope  # None: eq. 53 as it is; else the limited cascade (module text)
        self.check_gains(self.gains, envelope)
        self._integral = np.zeros(3)  # int (r - r_d) dt, m s
        self._last_t: float | None = None

    @classmethod
    def from_airframe(cls, airframe: Any, gains: PositionGains | None = None,
                      envelope: FlightEnvelope | None = None) -> "PositionController":
        return cls(airframe.mass, airframe.gravity, gains, envelope)

    @staticmethod
    def check_gains(gains: PositionGains, envelope: FlightEnvelope | None) -> None:
        """ValueError if the gains cannot fly the cascade: with an envelope, xi must be > 0 (c / (2 xi))."""
        if envelope is not None and not gains.damping_ratio > 0.0:
            raise ValueError(f"damping_ratio: must be > 0 with a flight envelope (the velocity loop gain is "
                             f"c / (2 xi)); got {gains.damping_ratio}")

    @property
    def integral(self) -> np.ndarray:
        return self._integral.copy()

    def reset(self) -> None:
        """Forget the integral state and the last time stamp."""
        self._integral = np.zeros(3)
        self._last_t = None

    def _integrate(self, t: float, error: np.ndarray) -> None:
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        gains = self.gains
        if gains.integral_gain <= 0.0:
            self._integral = np.zeros(3)
            return
        if 0.0 < dt <= MAX_INTEGRATION_STEP:
            self._integral = self._integral + error * dt
        bound = gains.integral_limit / gains.integral_gain  # anti-windup: clamp |k_i I| <= limit
        self._integral = np.clip(self._integral, -bound, bound)

    def update(self, t: float, state: VehicleState, reference: PositionReference) -> ForceCommand:
        """World force f0 (N, ENU); within the envelope if there is one (:meth:`_limited`)."""
        if self.envelope is not None:
            return self._limited(float(t), state, reference, self.envelope)
        g = self.gains
        error = _vec3(state.position, "state.position") - _vec3(reference.position, "reference.position")
        rate_error = _vec3(state.velocity, "state.velocity") - _vec3(reference.velocity, "reference.velocity")
        acceleration = _vec3(reference.acceleration, "reference.acceleration")
        self._integrate(float(t), error)
        integral_acc = -g.integral_gain * self._integral
        # eq. 53 (ENU: -gravity = +m g e_z; feed-forward r''_d, docs/paper-notes.md)
        force = -self.mass * gravity_enu(self.gravity) + self.mass * (
            acceleration - 2.0 * g.damping_ratio * g.natural_frequency * rate_error - g.natural_frequency**2 * error + integral_acc
        )
        return ForceCommand(force=force, integral_force=self.mass * integral_acc)

    def _limited(self, t: float, state: VehicleState, reference: PositionReference,
                 envelope: FlightEnvelope) -> ForceCommand:
        """Eq. 53 as the cascade it is (algebraically the same law), within ``envelope``: the
        reference clamped into the fence, v_sp to the speeds, the acceleration to the accelerations."""
        g = self.gains
        self.check_gains(g, envelope)
        position, velocity_ff, acceleration_ff, _ = envelope.fenced(
            _vec3(reference.position, "reference.position"), _vec3(reference.velocity, "reference.velocity"),
            _vec3(reference.acceleration, "reference.acceleration"))
        error = _vec3(state.position, "state.position") - position
        velocity = _vec3(state.velocity, "state.velocity")
        self._integrate(t, error)
        integral_acc = -g.integral_gain * self._integral
        # eq. 53, outer loop: v_sp = r'_d - c / (2 xi) (r - r_d), limited to the speeds
        velocity_setpoint = envelope.limit_velocity(velocity_ff - g.natural_frequency / (2.0 * g.damping_ratio) * error)
        # eq. 53, inner loop: a = r''_d - 2 xi c (r' - v_sp) - k_i I, limited to the accelerations
        commanded = envelope.limit_acceleration(
            acceleration_ff - 2.0 * g.damping_ratio * g.natural_frequency * (velocity - velocity_setpoint) + integral_acc)
        force = -self.mass * gravity_enu(self.gravity) + self.mass * commanded  # eq. 53 (ENU: -gravity = m g e_z)
        return ForceCommand(force=force, integral_force=self.mass * integral_acc)


# ---------------------------------------------------------------- attitude
def mismatch_quaternion(attitude: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """q_m = q* o q_d (eq. 59), x,y,z,w, with non-negative scalar part (shortest rotation)."""
    return canonical_quaternion(quat_multiply(quat_conjugate(attitude), desired))


class AttitudeController:
    """Eq. 55 (rate loop with Coriolis compensation) + eq. 58/59 (Fig. 11 attitude loop)."""

    def __init__(self, inertia: np.ndarray, gains: AttitudeGains | None = None) -> None:
        inertia = np.asarray(inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.isfinite(inertia).all():
            raise ValueError("inertia must be a finite 3x3 matrix")
        self.inertia = inertia
        self.gains = gains or AttitudeGains()

    @classmethod
    def from_airframe(cls, airframe: Any, gains: AttitudeGains | None = None) -> "AttitudeController":
        return cls(airframe.inertia, gains)

    def update(self, t: float, state: VehicleState, reference: AttitudeReference) -> TorqueCommand:
        """Body torque t_b (N m). ``t`` is unused (the law is static) but kept for the common interface."""
        d = np.asarray(self.gains.rate_gain, dtype=float)
        e = np.asarray(self.gains.attitude_gain, dtype=float)
        q = normalize_quaternion(state.attitude)
        q_d = normalize_quaternion(reference.attitude)
        omega = _vec3(state.angular_velocity, "state.angular_velocity")
        omega_d = _vec3(reference.angular_velocity, "reference.angular_velocity")
        omega_d_dot = _vec3(reference.angular_acceleration, "reference.angular_acceleration")
        q_m = mismatch_quaternion(q, q_d)  # eq. 59
        correction = e * q_m[:3]  # Fig. 11: omega_b^correction = e [q_m]_123, already body axes
        rate_reference = correction + omega_d + omega_d_dot / d  # eq. 58
        J = self.inertia
        torque = cross3(omega, J @ omega) + J @ (d * (rate_reference - omega))  # eq. 55, s(w) J w = w x J w
        return TorqueCommand(torque=torque, rate_reference=rate_reference, mismatch=q_m)

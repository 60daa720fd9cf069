"""Feasibility-aware attitude reference: a step setpoint flown as a rate/acceleration-limited slew.

A step in the attitude setpoint fed straight to eq. 58 asks for e [q_m]_123 of
rate at once and, with the 0.1 s motor lag, overshoots ~48 % (linear theory);
on one-directional rotors the paper's Sec. VIII.C maneuver then needs negative
thrust (docs/paper-notes.md). :class:`AttitudeSlew` instead moves the reference along the
shortest rotation from the current reference to the target with bounded rate and
acceleration, and hands the attitude controller a consistent (q_d, w_d, w'_d)
(eq. 71), so the loop tracks a feasible trajectory instead of a step.

The plan, from reference state (q0, w0) at t0 to target q_T::

    q_d(t) = q0 o exp(phi(t)),   phi(t) = u s(t) + w p(t)   (rotation vector, q0 body axes)

u: unit axis of log(q0* o q_T); s: trapezoidal profile 0 -> |log(q0* o q_T)| starting
with rate w0.u; w, p: the part of w0 across u, braked to rest and brought back to 0.
With the right Jacobian J_r of SO(3): w_d = J_r(phi) phi', w'_d = J_r phi'' + J_r' phi'
(the same as 2[q_d* o q_d']_123 and 2[q_d* o q_d'']_123 of eq. 71). At t0 phi = 0 and
phi' = w0, so a re-plan is continuous in attitude and rate. From rest (or moving along
u) the rate and acceleration bounds hold exactly; with an initial rate across u the
two components superpose (bounds within a factor sqrt(2) plus a curvature term).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from scipy.spatial.transform import Rotation

from hexrotor_control.control.laws import AttitudeReference
from hexrotor_control.control.parameters import validate_gain
from hexrotor_control.model.frames import (
    canonical_quaternion,
    cross3,
    normalize_quaternion,
    quat_conjugate,
    quat_multiply,
)

_EPS = 1e-12


@dataclass(frozen=True)
class SlewLimits:
    """The slew's limits (defaults keep the Sec. VIII.C maneuver gentle); ``reference.mode`` of the
    attitude controller decides whether a slew is flown at all."""

    max_rate: float = 0.5  # rad/s
    max_acceleration: float = 0.5  # rad/s^2


def slew_limits_from_params(params: Mapping[str, Any], base: SlewLimits | None = None) -> SlewLimits:
    """SlewLimits from flattened ``attitude_controller`` parameters (``slew.*``); missing keys keep ``base``."""
    base = base or SlewLimits()
    values = {}
    for key, attr in (("slew.max_rate", "max_rate"), ("slew.max_acceleration", "max_acceleration")):
        values[attr] = validate_gain(key, params[key]) if key in params else getattr(base, attr)
    return SlewLimits(**values)


# ---------------------------------------------------------------- 1-D profile
class TrapezoidProfile:
    """Time-optimal 1-D move from s = 0 (rate v0) to s = distance at rest, |v| <= v_max, |a| <= a_max.

    Piecewise-constant acceleration: brake if moving away or too fast, overshoot and
    come back if it cannot stop in time, else accelerate / cruise / decelerate.
    """

    def __init__(self, distance: float, v0: float, v_max: float, a_max: float) -> None:
        if not (v_max > 0.0 and a_max > 0.0):
            raise ValueError("v_max and a_max must be positive")
        self.distance = float(distance)
        self.v0 = float(v0)
        self._segments: list[tuple[float, float]] = []  # (duration, acceleration)
        self._plan(self.distance, self.v0, float(v_max), float(a_max))
        # knots: start time, position, rate of each segment
        self._knots: list[tuple[float, float, float]] = []
        t, s, v = 0.0, 0.0, self.v0
        for duration, acc in self._segments:
            self._knots.append((t, s, v))
            t, s, v = t + duration, s + v * duration + 0.5 * acc * duration**2, v + acc * duration
        self.duration = t

    def _add(self, duration: float, acc: float) -> None:
        if duration > 0.0:
            self._segments.append((duration, acc))

    def _plan(self, distance: float, v: float, v_max: float, a_max: float) -> None:
        sign = 1.0 if distance >= 0.0 else -1.0  # mirror so that the move is towards +
        remaining, v = abs(distance), sign * v
        if v < 0.0:  # moving away: brake to rest first
            self._add(-v / a_max, sign * a_max)
            remaining += v * v / (2.0 * a_max)
            v = 0.0
        if v > v_max:  # too fast: slow to v_max
            duration = (v - v_max) / a_max
            self._add(duration, -sign * a_max)
            remaining -= v * duration - 0.5 * a_max * duration**2
            v = v_max
        stop = v * v / (2.0 * a_max)
        if stop > remaining + 1e-12:  # cannot stop in time: brake, then come back from rest
            self._add(v / a_max, -sign * a_max)
            self._plan(sign * (remaining - stop), 0.0, v_max, a_max)
            return
        peak = min(v_max, math.sqrt(max(a_max * remaining + 0.5 * v * v, 0.0)))
        accel_distance = (peak * peak - v * v) / (2.0 * a_max)
        decel_distance = peak * peak / (2.0 * a_max)
        self._add((peak - v) / a_max, sign * a_max)
        if peak > 0.0:
            self._add(max(remaining - accel_distance - decel_distance, 0.0) / peak, 0.0)
        self._add(peak / a_max, -sign * a_max)

    def sample(self, tau: float) -> tuple[float, float, float]:
        """(s, s', s'') at time ``tau`` after the start (held at the end, clamped before it)."""
        if tau >= self.duration or not self._knots:
            return self.distance, 0.0, 0.0
        tau = max(tau, 0.0)
        index = len(self._knots) - 1
        while index > 0 and self._knots[index][0] > tau:
            index -= 1
        t0, s0, v0 = self._knots[index]
        acc = self._segments[index][1]
        dt = tau - t0
        return s0 + v0 * dt + 0.5 * acc * dt * dt, v0 + acc * dt, acc


# ---------------------------------------------------------------- SO(3) kinematics
def _jacobian_coefficients(theta: float) -> tuple[float, float, float, float]:
    """a = (1-cos)/th^2, b = (th-sin)/th^3 and a'/th, b'/th (series near 0)."""
    t2 = theta * theta
    if theta < 0.1:
        a = 0.5 - t2 / 24.0 + t2 * t2 / 720.0 - t2**3 / 40320.0
        b = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0 - t2**3 / 362880.0
        da = -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0
        db = -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0
        return a, b, da, db
    s, c = math.sin(theta), math.cos(theta)
    a = (1.0 - c) / t2
    b = (theta - s) / (t2 * theta)
    da = (theta * s - 2.0 * (1.0 - c)) / (t2 * t2)
    db = ((1.0 - c) * theta - 3.0 * (theta - s)) / (t2 * t2 * theta)
    return a, b, da, db


def body_rates_from_rotation_vector(phi: np.ndarray, phi_dot: np.ndarray, phi_ddot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body rate and acceleration of q0 o exp(phi(t)): w = J_r(phi) phi', w' = d/dt (J_r phi').

    J_r(phi) x = x - a phi x x + b phi x (phi x x) (right Jacobian of SO(3)).
    """
    theta = float(np.linalg.norm(phi))
    a, b, da, db = _jacobian_coefficients(theta)
    cross_v = cross3(phi, phi_dot)
    omega = phi_dot - a * cross_v + b * cross3(phi, cross_v)
    radial = float(phi @ phi_dot)  # theta theta'
    a_dot, b_dot = da * radial, db * radial
    omega_dot = (
        phi_ddot
        - a_dot * cross_v
        - a * cross3(phi, phi_ddot)
        + b_dot * cross3(phi, cross_v)
        + b * (cross3(phi_dot, cross_v) + cross3(phi, cross3(phi, phi_ddot)))
    )
    return omega, omega_dot


# ---------------------------------------------------------------- slew
class AttitudeSlew:
    """Attitude reference generator: ``set_target(t, q)``, then ``sample(t)`` each control step.

    A new target mid-slew re-plans from the reference state at that instant
    (continuous attitude and rate). Before any :meth:`reset`, the first target is
    taken as the current reference (no slew): call :meth:`reset` with the measured
    attitude when the controller starts.
    """

    def __init__(self, limits: SlewLimits | None = None) -> None:
        self._limits = limits or SlewLimits()
        self._target: np.ndarray | None = None
        self._start = 0.0
        self._q0 = np.array([0.0, 0.0, 0.0, 1.0])
        self._along: tuple[np.ndarray, TrapezoidProfile] | None = None
        self._across: tuple[np.ndarray, TrapezoidProfile] | None = None
        self._end = 0.0

    @property
    def limits(self) -> SlewLimits:
        return self._limits

    @property
    def target(self) -> np.ndarray | None:
        return None if self._target is None else self._target.copy()

    @property
    def end_time(self) -> float:
        """When the current plan reaches the target at rest."""
        return self._end

    def finished(self, t: float) -> bool:
        return t >= self._end

    def reset(self, t: float, attitude: np.ndarray, angular_velocity: np.ndarray | None = None) -> None:
        """Start from ``attitude`` (and body rate) at ``t``, holding there (braking a non-zero rate first)."""
        q = normalize_quaternion(attitude)
        omega = np.zeros(3) if angular_velocity is None else np.asarray(angular_velocity, dtype=float)
        self._plan(float(t), q, omega, q)

    def set_limits(self, t: float, limits: SlewLimits) -> None:
        """Change limits; the remaining motion is re-planned from the reference state at ``t``."""
        current = self.sample(t) if self._target is not None else None
        self._limits = limits
        if current is not None and self._target is not None:
            self._plan(float(t), current.attitude, current.angular_velocity, self._target)

    def set_target(self, t: float, target: np.ndarray) -> None:
        """New attitude setpoint (x,y,z,w, body->ENU). ValueError for a non-unit quaternion."""
        q_target = normalize_quaternion(target)
        if self._target is None:
            self._plan(float(t), q_target, np.zeros(3), q_target)
            return
        if abs(abs(float(q_target @ self._target)) - 1.0) < 1e-15:
            return  # same setpoint again: keep the plan
        current = self._sample_plan(float(t))
        self._plan(float(t), current.attitude, current.angular_velocity, q_target)

    def _plan(self, t: float, q0: np.ndarray, omega0: np.ndarray, target: np.ndarray) -> None:
        limits = self._limits
        self._start, self._q0, self._target = t, q0.copy(), target.copy()
        rel = canonical_quaternion(quat_multiply(quat_conjugate(q0), target))
        rotvec = Rotation.from_quat(rel).as_rotvec()
        distance = float(np.linalg.norm(rotvec))
        axis = rotvec / distance if distance > _EPS else None
        if axis is None:  # no rotation to do: brake the rate (if any) about its own axis
            speed = float(np.linalg.norm(omega0))
            axis = omega0 / speed if speed > _EPS else np.array([1.0, 0.0, 0.0])
        along_rate = float(omega0 @ axis)
        across = omega0 - along_rate * axis
        across_rate = float(np.linalg.norm(across))
        self._along = (axis, TrapezoidProfile(distance, along_rate, limits.max_rate, limits.max_acceleration))
        self._across = None
        if across_rate > _EPS:
            self._across = (across / across_rate, TrapezoidProfile(0.0, across_rate, limits.max_rate, limits.max_acceleration))
        self._end = t + max(self._along[1].duration, self._across[1].duration if self._across else 0.0)

    def _sample_plan(self, t: float) -> AttitudeReference:
        assert self._target is not None and self._along is not None
        if t >= self._end:
            return AttitudeReference(attitude=self._target.copy())
        tau = t - self._start
        phi, phi_dot, phi_ddot = np.zeros(3), np.zeros(3), np.zeros(3)
        for component in (self._along, self._across):
            if component is None:
                continue
            direction, profile = component
            s, v, acc = profile.sample(tau)
            phi, phi_dot, phi_ddot = phi + s * direction, phi_dot + v * direction, phi_ddot + acc * direction
        omega, omega_dot = body_rates_from_rotation_vector(phi, phi_dot, phi_ddot)
        attitude = quat_multiply(self._q0, Rotation.from_rotvec(phi).as_quat())
        return AttitudeReference(attitude=attitude / np.linalg.norm(attitude), angular_velocity=omega, angular_acceleration=omega_dot)

    def sample(self, t: float) -> AttitudeReference:
        """(q_d, w_d, w'_d) at ``t`` (body axes), for :class:`~hexrotor_control.control.laws.AttitudeController`."""
        if self._target is None:
            raise RuntimeError("AttitudeSlew: no target yet (call reset() or set_target() first)")
        return self._sample_plan(float(t))

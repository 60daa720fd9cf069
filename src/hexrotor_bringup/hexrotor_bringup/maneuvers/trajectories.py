"""Trajectory segments, sampled with full feed-forward (no rclpy).

Each segment is a function of tau (s from its start, 0..duration) giving position, velocity and
acceleration (world, ENU) and attitude (x, y, z, w, body -> world), body rate and body angular
acceleration (body axes, as the controllers take them):

* :class:`MinimumJerkSegment`: rest to rest; position p0 + (p1 - p0) s(tau/T) and attitude
  q0 o exp(s(tau/T) phi) with phi the rotation vector (body axes) of q0^-1 q1 and s the
  minimum-jerk profile 10 u^3 - 15 u^4 + 6 u^5: the body rate is s'/T phi, its axis fixed.
* :class:`PolynomialSegment`: the start position plus a polynomial offset per axis; attitude held.
* :class:`FigureEightSegment`: a lemniscate of Gerono whose phase rate rises and falls smoothly
  (a minimum-jerk time warp), so it starts and ends at rest; attitude held.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.polynomial import polynomial
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Samples:
    """A segment sampled at N instants; arrays of shape (N, 3), attitudes (N, 4)."""

    tau: np.ndarray  # (N,) s from the segment's start
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    attitude: np.ndarray
    body_rate: np.ndarray
    body_acceleration: np.ndarray


class Segment(Protocol):
    duration: float

    def sample(self, tau: np.ndarray) -> Samples: ...


def minimum_jerk(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/du, d2s/du2, d3s/du3 of s(u) = 10 u^3 - 15 u^4 + 6 u^5, u clipped to [0, 1]:
    s(0) = 0, s(1) = 1, with zero first and second derivatives at both ends."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    v = np.minimum(u, 1.0 - u)  # s(u) = 1 - s(1 - u): evaluated on the nearer half, so 0 <= s <= 1 exactly
    half = v ** 3 * (10.0 + v * (-15.0 + 6.0 * v))
    return (np.where(u <= 0.5, half, 1.0 - half), 30.0 * u ** 2 * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u), 60.0 * (1.0 - 6.0 * u + 6.0 * u ** 2))


def _constant_attitude(attitude: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.tile(np.asarray(attitude, dtype=float), (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))


def _taus(tau: np.ndarray, duration: float) -> np.ndarray:
    return np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, duration)


@dataclass(frozen=True)
class MinimumJerkSegment:
    """Rest to rest in ``duration`` s: start_position -> end_position, start_attitude -> end_attitude."""

    duration: float
    start_position: np.ndarray
    end_position: np.ndarray
    start_attitude: np.ndarray
    end_attitude: np.ndarray

    def sample(self, tau: np.ndarray) -> Samples:
        tau = _taus(tau, self.duration)
        T = self.duration
        s, ds, dds, _ = minimum_jerk(tau / T)
        p0, delta = np.asarray(self.start_position, float), np.asarray(self.end_position, float) - self.start_position
        start = Rotation.from_quat(self.start_attitude)
        phi = (start.inv() * Rotation.from_quat(self.end_attitude)).as_rotvec()  # body axes, |phi| <= pi
        attitude = (start * Rotation.from_rotvec(s[:, None] * phi)).as_quat()
        attitude[tau >= T] = np.asarray(self.end_attitude, float)  # the target exactly, not q0 o exp(phi)
        return Samples(tau, p0 + s[:, None] * delta, (ds / T)[:, None] * delta, (dds / T ** 2)[:, None] * delta,
                       attitude, (ds / T)[:, None] * phi, (dds / T ** 2)[:, None] * phi)


@dataclass(frozen=True)
class PolynomialSegment:
    """``start_position + sum_k coefficients[axis][k] tau^k`` for ``duration`` s at a held ``attitude``."""

    duration: float
    start_position: np.ndarray
    coefficients: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]  # x, y, z
    attitude: np.ndarray

    def sample(self, tau: np.ndarray) -> Samples:
        tau = _taus(tau, self.duration)
        columns = [[], [], []]
        for c in self.coefficients:
            c = np.asarray(c if len(c) else [0.0], dtype=float)
            for order, column in enumerate(columns):
                column.append(polynomial.polyval(tau, polynomial.polyder(c, order) if order else c))
        position, velocity, acceleration = (np.column_stack(column) for column in columns)
        return Samples(tau, np.asarray(self.start_position, float) + position, velocity, acceleration,
                       *_constant_attitude(self.attitude, tau.size))


@dataclass(frozen=True)
class FigureEightSegment:
    """x = cx + a sin(phi), y = cy + b sin(2 phi), z = cz (a, b half the size), at a held ``attitude``.

    The phase rate rises from 0 to w = 2 pi/period as s(t/ramp) (minimum-jerk), stays at w, and falls
    the same way; phi runs from 0 to 2 pi laps, so it starts and ends at rest at the center.
    ``duration`` = laps period + ramp (each ramp covers half the phase it would at full rate).
    """

    center: np.ndarray
    size: tuple[float, float]
    period: float
    laps: int
    ramp: float
    attitude: np.ndarray

    @property
    def duration(self) -> float:
        return self.laps * self.period + self.ramp

    def phase(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """phi, phi', phi'' at ``tau`` (s from the start)."""
        tau = _taus(tau, self.duration)
        w, r, total = 2.0 * np.pi / self.period, self.ramp, 2.0 * np.pi * self.laps

        def ramp_up(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            u = np.clip(t / r, 0.0, 1.0)
            s, ds, _, _ = minimum_jerk(u)
            integral = u ** 4 * (2.5 + u * (-3.0 + u))  # int_0^u s, = 1/2 at u = 1
            return w * r * integral, w * s, w * ds / r

        up, down = tau < r, tau > self.duration - r
        phi, rate, acceleration = w * r / 2.0 + w * (tau - r), np.full(tau.shape, w), np.zeros(tau.shape)
        a, b, c = ramp_up(tau)
        phi, rate, acceleration = np.where(up, a, phi), np.where(up, b, rate), np.where(up, c, acceleration)
        a, b, c = ramp_up(self.duration - tau)
        phi, rate = np.where(down, total - a, phi), np.where(down, b, rate)
        acceleration = np.where(down, -c, acceleration)
        return phi, rate, acceleration

    def sample(self, tau: np.ndarray) -> Samples:
        tau = _taus(tau, self.duration)
        phi, rate, phase_acceleration = self.phase(tau)
        a, b = self.size[0] / 2.0, self.size[1] / 2.0
        zero = np.zeros(tau.size)
        position = np.column_stack([a * np.sin(phi), b * np.sin(2.0 * phi), zero]) + np.asarray(self.center, float)
        velocity = np.column_stack([a * np.cos(phi) * rate, 2.0 * b * np.cos(2.0 * phi) * rate, zero])
        acceleration = np.column_stack([
            a * (np.cos(phi) * phase_acceleration - np.sin(phi) * rate ** 2),
            2.0 * b * (np.cos(2.0 * phi) * phase_acceleration - 2.0 * np.sin(2.0 * phi) * rate ** 2), zero])
        return Samples(tau, position, velocity, acceleration, *_constant_attitude(self.attitude, tau.size))

"""Disturbances and sensor noise for the simulator (none of them are in the paper).

* :class:`GustModel` - gusting wind, an Ornstein-Uhlenbeck process per ENU axis,
  deterministic for a given seed and step sequence.
* :class:`OdometryNoise` - seeded Gaussian noise on a *copy* of the state
  (``measure(state) -> noisy state``); the true state is never touched.
* :class:`FailureSchedule` - which rotors have failed at a given time.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hexrotor_sim.sim_config import PREFIX, GustConfig, NoiseConfig, RotorFailure
from hexrotor_sim.state import SimulatorState


class GustModel:
    """Zero-mean gust velocity g (ENU, m/s), each axis an Ornstein-Uhlenbeck process.

    dg = -g/T dt + std sqrt(2/T) dW, advanced with its exact discretisation
    g' = a g + std sqrt(1 - a^2) n, a = exp(-h/T), n ~ N(0, 1): the stationary
    std dev is ``std`` whatever the step h. Starts from calm air (g = 0).
    """

    def __init__(self, config: GustConfig) -> None:
        self._std = np.asarray(config.std, dtype=float)
        self.active = bool(np.any(self._std > 0.0))  # any axis gusting; a calm model never changes its velocity
        self._time_constant = config.time_constant
        self._seed = config.seed
        self.reset()


    @property
    def rng_state(self) -> dict:
        """The random stream's position (to put back draws that were not used)."""
        return self._rng.bit_generator.state

    @rng_state.setter
    def rng_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state

    def reset(self) -> None:
        self._rng = np.random.default_rng(self._seed)
        self.velocity = np.zeros(3)

    def advance(self, dt: float) -> np.ndarray:
        if self.active:
            decay = np.exp(-dt / self._time_constant)
            self.velocity = decay * self.velocity + self._std * np.sqrt(1.0 - decay**2) * self._rng.standard_normal(3)
        return self.velocity

    def kicks(self, steps: int, dt: float) -> tuple[float, np.ndarray]:
        """(a, kicks) for ``steps`` steps of ``dt``: step k advances g to a g + kicks[k] - the same values and
        draws as ``steps`` calls of :meth:`advance` (one draw of steps x 3; zeros when calm)."""
        if not self.active:
            return 1.0, np.zeros((steps, 3))
        decay = float(np.exp(-dt / self._time_constant))
        return decay, self._std * np.sqrt(1.0 - decay**2) * self._rng.standard_normal((steps, 3))


class OdometryNoise:
    """Adds seeded Gaussian noise to a copy of a state (position, velocity, attitude, rate).

    Attitude noise is a small body-axes rotation vector d ~ N(0, std^2 I):
    q_measured = q * exp(d). Rotor states are passed through unchanged.
    """

    def __init__(self, config: NoiseConfig) -> None:
        self._config = config
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self._config.seed)

    def measure(self, state: SimulatorState) -> SimulatorState:
        noisy = state.copy()
        c = self._config
        if not c.enabled:
            return noisy
        n = self._rng.standard_normal(12)  # fixed draw count per call: reproducible streams
        noisy.position = noisy.position + c.position * n[0:3]
        noisy.velocity = noisy.velocity + c.velocity * n[3:6]
        if c.attitude > 0.0:
            q = (Rotation.from_quat(state.attitude) * Rotation.from_rotvec(c.attitude * n[6:9])).as_quat()
            noisy.attitude = q if q @ state.attitude >= 0.0 else -q  # keep the caller's hemisphere
        noisy.body_rate = noisy.body_rate + c.rate * n[9:12]
        return noisy

    __call__ = measure


class FailureSchedule:
    """Rotor failures: rotor i (1-based) is failed from its failure time on."""

    def __init__(self, failures: tuple[RotorFailure, ...], rotor_count: int) -> None:
        for failure in failures:
            if not 1 <= failure.rotor <= rotor_count:
                raise ValueError(
                    f"{PREFIX}failure_rotors: rotor {failure.rotor} does not exist (rotors are 1..{rotor_count})"
                )
        self._failures = tuple(sorted(failures, key=lambda f: f.time))
        self._rotor_count = rotor_count
        self.scheduled = bool(self._failures)  # any failure at all (else every mask is all False)

    def failed(self, time: float) -> np.ndarray:
        """Boolean mask (m,) of the rotors failed at ``time`` (s)."""
        mask = np.zeros(self._rotor_count, dtype=bool)
        for failure in self._failures:
            if time >= failure.time - 1e-9:  # tolerate round-off in the summed step times
                mask[failure.rotor - 1] = True
        return mask

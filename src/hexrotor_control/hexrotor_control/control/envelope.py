"""The flight envelope: a geofence box, speed, acceleration and attitude-rate limits (no rclpy).

Values: ``config/envelope.yaml`` (``envelope.*``, in the ``/**`` section every node reads),
checked by :func:`envelope_from_params`. The position law applies them
(:class:`~hexrotor_control.control.laws.PositionController` with an envelope): the reference
position is clamped into the fence (:meth:`FlightEnvelope.fenced`), the velocity setpoint of
eq. 53 written as a cascade to the speed limits and the commanded acceleration to the
acceleration limits (:meth:`FlightEnvelope.limit_velocity`, :meth:`FlightEnvelope.limit_acceleration`:
the horizontal norm, the vertical up and down separately). World frame ENU, z up.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from hexrotor_control.model.effectiveness import ForwardModel
from hexrotor_control.model.geometry import reference_plane_normal
from hexrotor_control.model.params import config_dir, read_params_file
from hexrotor_control.model.validators import ParameterError, number, numbers

if TYPE_CHECKING:
    from hexrotor_control.model.airframe import Airframe

ENVELOPE_FILE = "envelope.yaml"  # in config/
PREFIX = "envelope."
FENCE_MIN, FENCE_MAX = "envelope.fence.min", "envelope.fence.max"
# field of FlightEnvelope -> (parameter name, unit)
_LIMITS: dict[str, tuple[str, str]] = {
    "max_speed_horizontal": ("envelope.max_speed.horizontal", "m/s"),
    "max_speed_up": ("envelope.max_speed.vertical_up", "m/s"),
    "max_speed_down": ("envelope.max_speed.vertical_down", "m/s"),
    "max_acceleration_horizontal": ("envelope.max_acceleration.horizontal", "m/s^2"),
    "max_acceleration_up": ("envelope.max_acceleration.vertical_up", "m/s^2"),
    "max_acceleration_down": ("envelope.max_acceleration.vertical_down", "m/s^2"),
    "max_attitude_rate": ("envelope.max_attitude_rate", "rad/s"),
}
PARAMETER_NAMES: tuple[str, ...] = (FENCE_MIN, FENCE_MAX, *(name for name, _ in _LIMITS.values()))

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class FlightEnvelope:
    """Geofence box (ENU, m) and limits; speeds m/s, accelerations m/s^2, attitude rate rad/s."""

    fence_min: Vector3
    fence_max: Vector3
    max_speed_horizontal: float
    max_speed_up: float
    max_speed_down: float
    max_acceleration_horizontal: float
    max_acceleration_up: float
    max_acceleration_down: float
    max_attitude_rate: float

    def clamp_to_fence(self, position: Any) -> tuple[np.ndarray, bool]:
        """(the nearest point of the fence box, whether ``position`` was outside it). ±Inf is
        clamped like any far value; NaN is refused (ValueError)."""
        position = np.asarray(position, dtype=float).reshape(3)
        if np.any(np.isnan(position)):
            raise ValueError(f"position is NaN: {position.tolist()}")
        clamped = np.clip(position, self.fence_min, self.fence_max)
        return clamped, bool(np.any(clamped != position))

    def fenced(self, position: Any, velocity: Any, acceleration: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """A reference (position, velocity, acceleration) inside the fence: a position outside it
        is clamped and its feed-forward dropped (the clamped point is held, not flown through)."""
        clamped, outside = self.clamp_to_fence(position)
        if outside:
            return clamped, np.zeros(3), np.zeros(3), True
        return clamped, np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float), False

    def limit_velocity(self, velocity: Any) -> np.ndarray:
        """``velocity`` (ENU) within the speed limits: x-y norm, climb and descent."""
        return _limit(velocity, self.max_speed_horizontal, self.max_speed_up, self.max_speed_down)

    def limit_acceleration(self, acceleration: Any) -> np.ndarray:
        """``acceleration`` (ENU, without gravity) within the acceleration limits."""
        return _limit(acceleration, self.max_acceleration_horizontal, self.max_acceleration_up,
                      self.max_acceleration_down)


def _limit(vector: Any, horizontal: float, up: float, down: float) -> np.ndarray:
    """x-y part scaled to norm <= ``horizontal`` (direction kept), z clipped to [-down, up]."""
    v = np.asarray(vector, dtype=float).reshape(3)
    return np.array([*limit_norm(v[:2], horizontal), min(max(float(v[2]), -down), up)])


def limit_norm(vector: Any, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if longer (direction kept); without overflow
    (1e308) and for +-Inf components (the infinite ones give the direction)."""
    vector = np.asarray(vector, dtype=float)
    infinite = np.isinf(vector)
    if np.any(infinite):
        direction = np.where(infinite, np.sign(vector), 0.0)
        return direction * (limit / float(np.linalg.norm(direction)))
    largest = float(np.max(np.abs(vector))) if vector.size else 0.0
    if largest == 0.0:
        return vector.copy()
    unit = vector / largest  # components within [-1, 1]: its norm cannot overflow
    norm = float(np.linalg.norm(unit))
    if largest * norm > limit:  # an overflow to Inf compares as it should
        return unit * (limit / norm)
    return vector.copy()


def vertical_acceleration_capacity(airframe: Airframe) -> tuple[float, float]:
    """(up, down) accelerations (m/s^2) the rotors can give at level hover, upper bounds.

    Each rotor contributes its largest (smallest) force along the level attitude's up direction,
    the reference-plane normal (eq. 3, 35 / 16; torque balance ignored, so the true capacity is at
    most this): up = F_max / m - g, down = g - F_min / m.
    """
    model = ForwardModel(airframe)
    up_per_unit = model.matrix[:3].T @ reference_plane_normal(airframe)  # N per unit of v|v| or theta
    low, high = up_per_unit * model.variable(airframe.command_min), up_per_unit * model.variable(airframe.command_max)
    force_max, force_min = float(np.maximum(low, high).sum()), float(np.minimum(low, high).sum())
    return force_max / airframe.mass - airframe.gravity, airframe.gravity - force_min / airframe.mass


def envelope_from_params(params: Mapping[str, Any], airframe: Airframe | None = None) -> FlightEnvelope:
    """The envelope from flattened ``envelope.*`` parameters, validated; ParameterError names the bad one.

    Every parameter is required (defaults: ``config/envelope.yaml``). The fence needs min < max on
    each axis; every limit is a positive number. With ``airframe``, a vertical acceleration limit
    beyond :func:`vertical_acceleration_capacity` is refused (no horizontal check: that capacity
    depends on the attitude and is the allocator's to report).
    """
    missing = [name for name in PARAMETER_NAMES if name not in params]
    if missing:
        raise ParameterError(f"{missing[0]}: missing (defaults: config/{ENVELOPE_FILE})")
    low, high = numbers(FENCE_MIN, params[FENCE_MIN], 3), numbers(FENCE_MAX, params[FENCE_MAX], 3)
    for axis, a, b in zip("xyz", low, high):
        if not a < b:
            raise ParameterError(f"{FENCE_MIN}: {axis} min {a:g} m must be below {FENCE_MAX} {axis} {b:g} m")
    limits = {field: number(name, params[name], minimum=0.0, exclusive=True, unit=unit)
              for field, (name, unit) in _LIMITS.items()}
    if airframe is not None:
        up, down = vertical_acceleration_capacity(airframe)
        for field, capacity in (("max_acceleration_up", up), ("max_acceleration_down", down)):
            name = _LIMITS[field][0]
            if limits[field] > capacity:
                raise ParameterError(f"{name}: {limits[field]:g} m/s^2 is beyond what airframe {airframe.name!r} "
                                     f"can give at level hover ({capacity:.3g} m/s^2)")
    return FlightEnvelope(fence_min=tuple(float(v) for v in low), fence_max=tuple(float(v) for v in high), **limits)


def envelope_params(node_name: str | None = None) -> dict[str, Any]:
    """The shipped ``envelope.*`` parameters (``config/envelope.yaml``)."""
    return {k: v for k, v in read_params_file(config_dir() / ENVELOPE_FILE, node_name).items() if k.startswith(PREFIX)}


def default_envelope(airframe: Airframe | None = None) -> FlightEnvelope:
    """The envelope of ``config/envelope.yaml``, checked against ``airframe`` if given."""
    return envelope_from_params(envelope_params(), airframe)

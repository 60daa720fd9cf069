"""Airframe description: geometry, rotor model, limits, mass properties.

An airframe is read from a ROS 2 parameter file (``config/airframes/*.yaml``)
under the ``airframe.`` prefix, so nodes (declared parameters) and tools
(:func:`load_airframe`) read exactly the same names. Body axes are the paper's
body axes (the characteristic force axes, eq. 12); they are the ``base_link``
frame of the ROS side. Units: SI, angles in rad, rotor speed in rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np

from hexrotor_control.model.effectiveness import effectiveness_matrix
from hexrotor_control.model.params import read_params_file
from hexrotor_control.model.validators import ParameterError, number, numbers

RotorKind = Literal["fixed_pitch", "variable_pitch"]
ROTOR_KINDS: tuple[str, ...] = ("fixed_pitch", "variable_pitch")
PREFIX = "airframe."
DEFAULT_GRAVITY = 9.81  # m/s^2, when the file gives none
# Every key of an airframe file (under ``airframe.``). Required: all but ``name``, ``gravity``,
# ``safe_command`` (default: 0 clipped into the command range), ``rotor_inertia`` and ``torque_offset``
# (default 0); ``fixed_speed`` only for variable pitch. Nodes declare exactly these.
KEYS: tuple[str, ...] = (
    "name", "rotor_kind", "mass", "gravity", "inertia", "rotor_positions", "rotor_axes", "rotor_spins",
    "thrust_coefficient", "torque_coefficient", "command_min", "command_max", "safe_command",
    "motor_time_constant", "rotor_inertia", "torque_offset", "fixed_speed",
)


class AirframeError(ParameterError):
    """An airframe description that is malformed; the message names the field."""


@dataclass(frozen=True)
class Airframe:
    """A multirotor with ``rotor_count`` fixed rotors (paper Sec. II.A).

    Rotor i sits at ``positions[i]`` (body, m), pushes along the unit axis
    ``axes[i]`` (body) and spins with sign ``spins[i]`` (+1 anticlockwise about
    ``axes[i]``); its reaction torque on the body is ``-spins[i] * tau_i * axes[i]``.

    ``fixed_pitch``: command = rotor speed v (rad/s), thrust = k1 v^2 (eq. 35),
    reaction torque magnitude = k2 v^2 (eq. 37); ``thrust_coefficient`` = k1,
    ``torque_coefficient`` = k2.
    ``variable_pitch``: command = collective pitch theta (rad), thrust = k_hat theta
    (eq. 16), reaction torque magnitude = k0 + kT theta^2 (eq. 23);
    ``thrust_coefficient`` = k_hat, ``torque_coefficient`` = kT,
    ``torque_offset`` = k0; the rotors turn at ``fixed_speed`` rad/s.
    """

    name: str
    mass: float
    gravity: float
    inertia: np.ndarray  # (3, 3) body inertia tensor J_b, kg m^2
    rotor_kind: RotorKind
    positions: np.ndarray  # (m, 3) rotor hub positions, body axes, m
    axes: np.ndarray  # (m, 3) unit thrust axes n_i, body axes
    spins: np.ndarray  # (m,) +1 / -1
    thrust_coefficient: float
    torque_coefficient: float
    command_min: np.ndarray  # (m,) rad/s (fixed pitch) or rad (variable pitch)
    command_max: np.ndarray  # (m,)
    motor_time_constant: float = 0.0  # s, first-order actuator lag
    rotor_inertia: float = 0.0  # kg m^2, one rotor about its shaft (J_r, eq. 49)
    torque_offset: float = 0.0  # k0, N m (variable pitch only)
    fixed_speed: float = 0.0  # rad/s (variable pitch only)
    safe_command: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (m,) disarmed/failsafe

    @property
    def rotor_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def weight(self) -> float:
        return self.mass * self.gravity


def _vector(params: Mapping[str, Any], key: str, length: int | None = None) -> np.ndarray:
    if PREFIX + key not in params:
        raise AirframeError(f"airframe.{key}: missing")
    try:
        return numbers(PREFIX + key, params[PREFIX + key], length)
    except ParameterError as exc:
        raise AirframeError(str(exc)) from None


def _scalar(params: Mapping[str, Any], key: str, default: float | None = None, **bounds: Any) -> float:
    if PREFIX + key not in params:
        if default is None:
            raise AirframeError(f"airframe.{key}: missing")
        return float(default)
    try:
        return number(PREFIX + key, params[PREFIX + key], **bounds)
    except ParameterError as exc:
        raise AirframeError(str(exc)) from None


def airframe_from_params(params: Mapping[str, Any]) -> Airframe:
    """Build an :class:`Airframe` from flattened ``airframe.*`` parameters."""
    if PREFIX + "rotor_kind" not in params:
        raise AirframeError("airframe.rotor_kind: missing")
    kind = str(params[PREFIX + "rotor_kind"])
    if kind not in ROTOR_KINDS:
        raise AirframeError(f"airframe.rotor_kind: expected one of {ROTOR_KINDS}, got {kind!r}")
    spins = _vector(params, "rotor_spins")
    count = spins.size
    if count < 6:
        raise AirframeError(f"airframe.rotor_spins: need at least 6 rotors for a full wrench, got {count}")
    positions = _vector(params, "rotor_positions", 3 * count).reshape(count, 3)
    axes = _vector(params, "rotor_axes", 3 * count).reshape(count, 3)
    norms = np.linalg.norm(axes, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-6):
        bad = int(np.argmax(np.abs(norms - 1.0)))
        raise AirframeError(f"airframe.rotor_axes: axis of rotor {bad + 1} has norm {norms[bad]:.6g}, expected 1")
    if not np.all(np.isin(spins, (-1.0, 1.0))):
        raise AirframeError("airframe.rotor_spins: each spin must be +1 or -1")
    inertia = _vector(params, "inertia", 9).reshape(3, 3)
    if not np.allclose(inertia, inertia.T):
        raise AirframeError("airframe.inertia: must be symmetric")
    if np.any(np.linalg.eigvalsh(inertia) <= 0.0):
        raise AirframeError("airframe.inertia: must be positive definite")
    mass = _scalar(params, "mass", minimum=0.0, exclusive=True, unit="kg")
    command_min = _vector(params, "command_min", count)
    command_max = _vector(params, "command_max", count)
    if np.any(command_min >= command_max):
        raise AirframeError("airframe.command_min: each must be below airframe.command_max")
    if kind == "fixed_pitch" and np.any(command_min < 0.0):
        raise AirframeError("airframe.command_min: a fixed-pitch rotor speed cannot be negative")
    safe_default = np.clip(np.zeros(count), command_min, command_max)
    safe = _vector(params, "safe_command", count) if PREFIX + "safe_command" in params else safe_default
    positive = {"minimum": 0.0, "exclusive": True}
    not_negative = {"minimum": 0.0}
    if np.any(safe < command_min) or np.any(safe > command_max):
        raise AirframeError("airframe.safe_command: must lie within airframe.command_min..command_max")
    if kind == "variable_pitch" and PREFIX + "fixed_speed" not in params:
        raise AirframeError("airframe.fixed_speed: missing (a variable-pitch rotor turns at a fixed speed, rad/s)")
    airframe = Airframe(
        name=str(params.get(PREFIX + "name", "unnamed")),
        mass=mass,
        gravity=_scalar(params, "gravity", DEFAULT_GRAVITY, **positive, unit="m/s^2"),
        inertia=inertia,
        rotor_kind=kind,  # type: ignore[arg-type]
        positions=positions,
        axes=axes,
        spins=spins,
        thrust_coefficient=_scalar(params, "thrust_coefficient", **positive),
        torque_coefficient=_scalar(params, "torque_coefficient", **positive),
        command_min=command_min,
        command_max=command_max,
        motor_time_constant=_scalar(params, "motor_time_constant", **not_negative, unit="s"),
        rotor_inertia=_scalar(params, "rotor_inertia", 0.0, **not_negative, unit="kg m^2"),
        torque_offset=_scalar(params, "torque_offset", 0.0, **not_negative, unit="N m"),
        fixed_speed=_scalar(params, "fixed_speed", 0.0, **(positive if kind == "variable_pitch" else not_negative),
                            unit="rad/s"),
        safe_command=safe,
    )
    _check_full_rank(airframe)
    return airframe


def _check_full_rank(airframe: Airframe) -> None:
    """Reject a layout whose effectiveness matrix cannot make every wrench (eq. 43 needs B^-1)."""
    matrix = effectiveness_matrix(airframe)
    singular = np.linalg.svd(matrix, compute_uv=False)
    if singular[-1] <= 1e-9 * singular[0]:
        rank = int(np.sum(singular > 1e-9 * singular[0]))
        raise AirframeError(
            f"airframe.rotor_axes: with these rotor_positions/rotor_spins the effectiveness matrix "
            f"is singular (rank {rank} < 6): not every force and torque can be produced"
        )


def load_airframe(path: str | Path) -> Airframe:
    """Load an airframe from a ROS 2 parameter file; errors name the file and field."""
    try:
        return airframe_from_params(read_params_file(path))
    except AirframeError as exc:
        raise AirframeError(f"{path}: {exc}") from None

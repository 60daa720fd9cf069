"""Simulation settings: step size, ground plane, disturbances; node run settings; hover start (no rclpy).

Read from flattened ROS 2 parameters under ``simulation.`` (``config/simulation.yaml``,
section ``simulator:``), so the simulator node (declared parameters) and tools
(:func:`simulation_config_from_params`) see the same names. Every disturbance is
off by default. None of this is in the paper: the paper's model (Sec. IV) has
no drag, wind, sensor noise, ground or failures.

Keys (SI units; defaults in :func:`default_simulation_params`):

``simulation.dt``                      s, RK4 step (default 0.001 = 1 kHz; at most 0.01)
``simulation.ground.enabled``          bool, ground plane on (default true)
``simulation.ground.height``           m, ENU z of the ground plane (default 0)
``simulation.drag``                    N/(m/s), linear drag on velocity relative to the air
``simulation.wind``                    [3] m/s, constant wind, ENU (at most 50 m/s)
``simulation.gust.std``                [3] m/s, stationary std dev of the gust per ENU axis (at most 20)
``simulation.gust.time_constant``      s, correlation time of the gust (Ornstein-Uhlenbeck)
``simulation.gust.seed``               int, gust random seed
``simulation.noise.position``          m, odometry position noise std dev (per axis)
``simulation.noise.velocity``          m/s, odometry velocity noise std dev (per axis)
``simulation.noise.attitude``          rad, odometry attitude noise std dev (per body axis)
``simulation.noise.rate``              rad/s, odometry body-rate noise std dev (per axis)
``simulation.noise.seed``              int, odometry noise random seed
``simulation.failure_rotors``          [k] int, rotors that fail, numbered 1..m as in the
                                       paper; 0 = no failure (ROS 2 parameter files cannot
                                       hold an empty list, so "none" is ``[0]``)
``simulation.failure_times``           [k] s, when each listed rotor fails (parallel list)
``simulation.external_force``          [3] N, constant extra force, ENU (world)
``simulation.external_torque``         [3] N m, constant extra torque, body axes
``simulation.initial_position``        [3] m, ENU start position
``simulation.initial_yaw``             rad, start heading about world up, applied to the
                                       level attitude (reference plane horizontal)

How the simulator node runs (no ``simulation.`` prefix; :class:`RunConfig`,
:func:`run_config_from_params`, defaults in :func:`default_run_params`):

``mode``              ``realtime`` (a wall timer paces the physics) or ``lockstep`` (one control
                      period per answering ``rotor_cmd``); default ``realtime``
``control_rate``      Hz, odometry publish rate = one control period (default 200, at most 2000); the period
                      is rounded to whole nanoseconds so that stamps are exact
``publish_clock``     bool, publish ``/clock`` (sim time) (default false)
``lockstep_timeout``  s wall, lockstep: after this long without an answer the sample is republished
                      and the wait reported (default 1.0, at most 60)
``lockstep_advance_on_timeout``  bool, lockstep: advance with the latest command after a timeout
                      instead of waiting on (default false: runs stay deterministic)
``start_hovering``    bool, start with the rotors at the level-hover commands of the initial
                      attitude (:func:`hover_start_state`) (default false)
``duration``          s sim time after which the node exits 0; 0 = run forever (default 0, at most 1e6)
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.validators import boolean, choice, integer, number, numbers

from hexrotor_sim.state import SimulatorState

if TYPE_CHECKING:  # no import cost (and no allocation/quadprog dependency) for the core
    from hexrotor_control.model.airframe import Airframe

PREFIX = "simulation."
Vector3 = tuple[float, float, float]

# Upper bounds (a value above one is refused, naming the key)
MAX_DT = 0.01  # s: a tenth of the shipped airframes' 0.1 s motor lag; a longer step blurs it
MAX_WIND_SPEED = 50.0  # m/s: above a hurricane's mean wind (33 m/s)
MAX_GUST_STD = 20.0  # m/s per axis
MAX_CONTROL_RATE = 2000.0  # Hz: ten times the default (a 0.5 ms control period)
MAX_LOCKSTEP_TIMEOUT = 60.0  # s wall
MAX_DURATION = 1e6  # s sim time (~11.6 days)


@dataclass(frozen=True)
class GroundConfig:
    """Flat ground at ENU ``z = height`` (not in the paper)."""

    enabled: bool = True
    height: float = 0.0


@dataclass(frozen=True)
class GustConfig:
    """Gusting wind: per-axis Ornstein-Uhlenbeck process, zero mean (not in the paper)."""

    std: Vector3 = (0.0, 0.0, 0.0)  # m/s, stationary std dev per ENU axis
    time_constant: float = 2.0  # s
    seed: int = 0

    @property
    def enabled(self) -> bool:
        return any(s > 0.0 for s in self.std)


@dataclass(frozen=True)
class NoiseConfig:
    """Odometry noise std devs; applied to measurements only, never to the true state."""

    position: float = 0.0  # m
    velocity: float = 0.0  # m/s
    attitude: float = 0.0  # rad, small rotation about each body axis
    rate: float = 0.0  # rad/s
    seed: int = 0

    @property
    def enabled(self) -> bool:
        return max(self.position, self.velocity, self.attitude, self.rate) > 0.0


@dataclass(frozen=True)
class RotorFailure:
    """Rotor ``rotor`` (1-based, paper numbering) stops at simulation time ``time`` (s)."""

    rotor: int
    time: float


@dataclass(frozen=True)
class SimulationConfig:
    """Everything about a simulation run that is not the airframe."""

    dt: float = 0.001  # s, RK4 step
    ground: GroundConfig = field(default_factory=GroundConfig)
    drag: float = 0.0  # N/(m/s), world frame, relative to the air
    wind: Vector3 = (0.0, 0.0, 0.0)  # m/s ENU
    gust: GustConfig = field(default_factory=GustConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    failures: tuple[RotorFailure, ...] = ()
    external_force: Vector3 = (0.0, 0.0, 0.0)  # N, ENU
    external_torque: Vector3 = (0.0, 0.0, 0.0)  # N m, body axes
    initial_position: Vector3 = (0.0, 0.0, 0.0)  # m, ENU
    initial_yaw: float = 0.0  # rad, about world up, from the level attitude

    def __post_init__(self) -> None:
        number(PREFIX + "dt", self.dt, minimum=0.0, exclusive=True, maximum=MAX_DT, unit="s")
        _check_finite("ground.height", self.ground.height)
        _check_nonnegative("drag", self.drag)
        for key in ("wind", "external_force", "external_torque", "initial_position"):
            for value in getattr(self, key):
                _check_finite(key, value)
        wind_speed = float(np.linalg.norm(self.wind))
        if wind_speed > MAX_WIND_SPEED:
            raise ValueError(f"{PREFIX}wind: its speed must be at most {MAX_WIND_SPEED:g} m/s; got {wind_speed:g} m/s "
                             f"({list(self.wind)})")
        for value in self.gust.std:
            number(PREFIX + "gust.std", value, minimum=0.0, maximum=MAX_GUST_STD, unit="m/s")
        _check_positive("gust.time_constant", self.gust.time_constant)
        for key in ("position", "velocity", "attitude", "rate"):
            _check_nonnegative(f"noise.{key}", getattr(self.noise, key))
        for failure in self.failures:
            if failure.rotor < 1:
                raise ValueError(f"{PREFIX}failure_rotors: rotor numbers start at 1, got {failure.rotor}")
            _check_nonnegative("failure_times", failure.time)
        _check_finite("initial_yaw", self.initial_yaw)


def _check_finite(key: str, value: float) -> None:
    number(PREFIX + key, value)


def _check_nonnegative(key: str, value: float) -> None:
    number(PREFIX + key, value, minimum=0.0)


def _check_positive(key: str, value: float) -> None:
    number(PREFIX + key, value, minimum=0.0, exclusive=True)


def default_simulation_params() -> dict[str, Any]:
    """Flattened defaults of every ``simulation.*`` key (what a node declares)."""
    return {
        "simulation.dt": 0.001,
        "simulation.ground.enabled": True,
        "simulation.ground.height": 0.0,
        "simulation.drag": 0.0,
        "simulation.wind": [0.0, 0.0, 0.0],
        "simulation.gust.std": [0.0, 0.0, 0.0],
        "simulation.gust.time_constant": 2.0,
        "simulation.gust.seed": 0,
        "simulation.noise.position": 0.0,
        "simulation.noise.velocity": 0.0,
        "simulation.noise.attitude": 0.0,
        "simulation.noise.rate": 0.0,
        "simulation.noise.seed": 0,
        "simulation.failure_rotors": [0],
        "simulation.failure_times": [0.0],
        "simulation.external_force": [0.0, 0.0, 0.0],
        "simulation.external_torque": [0.0, 0.0, 0.0],
        "simulation.initial_position": [0.0, 0.0, 0.0],
        "simulation.initial_yaw": 0.0,
    }


def _get(params: Mapping[str, Any], key: str) -> Any:
    return params.get(PREFIX + key, default_simulation_params()[PREFIX + key])


def _number(params: Mapping[str, Any], key: str) -> float:
    return number(PREFIX + key, _get(params, key))


def _vector3(params: Mapping[str, Any], key: str) -> Vector3:
    x, y, z = numbers(PREFIX + key, _get(params, key), 3, broadcast=True)  # a scalar fills every axis
    return (x, y, z)


def _integer(params: Mapping[str, Any], key: str) -> int:
    return integer(PREFIX + key, _get(params, key), minimum=0)


def _boolean(params: Mapping[str, Any], key: str) -> bool:
    return boolean(PREFIX + key, _get(params, key))


def _failures(params: Mapping[str, Any]) -> tuple[RotorFailure, ...]:
    rotors = numbers(PREFIX + "failure_rotors", _get(params, "failure_rotors"))
    times = numbers(PREFIX + "failure_times", _get(params, "failure_times"))
    if len(rotors) != len(times):
        raise ValueError(
            f"{PREFIX}failure_rotors: {len(rotors)} entries but {PREFIX}failure_times has {len(times)}"
        )
    failures = []
    for rotor, time in zip(rotors, times):
        if not rotor.is_integer() or rotor < 0:
            raise ValueError(f"{PREFIX}failure_rotors: expected rotor numbers 1..m (0 = none), got {rotor}")
        _check_nonnegative("failure_times", time)
        if rotor > 0:
            failures.append(RotorFailure(rotor=int(rotor), time=time))
    return tuple(failures)


def simulation_config_from_params(params: Mapping[str, Any]) -> SimulationConfig:
    """Build a :class:`SimulationConfig` from flattened ``simulation.*`` parameters.

    Missing keys take their defaults; NaN/Inf, negative (where meaningless) or
    malformed values raise ``ValueError`` naming the key. Other keys are ignored.
    """
    return SimulationConfig(
        dt=_number(params, "dt"),
        ground=GroundConfig(
            enabled=_boolean(params, "ground.enabled"),
            height=_number(params, "ground.height"),
        ),
        drag=_number(params, "drag"),
        wind=_vector3(params, "wind"),
        gust=GustConfig(
            std=_vector3(params, "gust.std"),
            time_constant=_number(params, "gust.time_constant"),
            seed=_integer(params, "gust.seed"),
        ),
        noise=NoiseConfig(
            position=_number(params, "noise.position"),
            velocity=_number(params, "noise.velocity"),
            attitude=_number(params, "noise.attitude"),
            rate=_number(params, "noise.rate"),
            seed=_integer(params, "noise.seed"),
        ),
        failures=_failures(params),
        external_force=_vector3(params, "external_force"),
        external_torque=_vector3(params, "external_torque"),
        initial_position=_vector3(params, "initial_position"),
        initial_yaw=_number(params, "initial_yaw"),
    )


# ------------------------------------------------------------------ running the node
RUN_MODES: tuple[str, ...] = ("realtime", "lockstep")


@dataclass(frozen=True)
class RunConfig:
    """How the simulator node paces and ends a run (module docstring for the keys)."""

    mode: str = "realtime"  # realtime | lockstep
    control_rate: float = 200.0  # Hz, odometry rate = one control period
    publish_clock: bool = False
    lockstep_timeout: float = 1.0  # s wall
    start_hovering: bool = False
    duration: float = 0.0  # s sim time, 0 = forever
    start_subscribers: int = 0  # wait for this many odom subscribers before the first sample
    lockstep_advance_on_timeout: bool = False  # explicit opt-in: a late answer then changes the run

    def __post_init__(self) -> None:
        """The one check of every run key (from parameters or built directly); values normalised to their types."""
        checked = {
            "mode": choice("mode", self.mode, RUN_MODES),
            "control_rate": number("control_rate", self.control_rate, minimum=0.0, exclusive=True,
                                   maximum=MAX_CONTROL_RATE, unit="Hz"),
            "publish_clock": boolean("publish_clock", self.publish_clock),
            "lockstep_timeout": number("lockstep_timeout", self.lockstep_timeout, minimum=0.0, exclusive=True,
                                       maximum=MAX_LOCKSTEP_TIMEOUT, unit="s"),
            "start_hovering": boolean("start_hovering", self.start_hovering),
            "duration": number("duration", self.duration, minimum=0.0, maximum=MAX_DURATION, unit="s (0 = forever)"),
            "start_subscribers": integer("start_subscribers", self.start_subscribers, minimum=0),
            "lockstep_advance_on_timeout": boolean("lockstep_advance_on_timeout", self.lockstep_advance_on_timeout),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)  # frozen: set once, here

    @property
    def control_period_ns(self) -> int:
        """One control period in whole nanoseconds: odometry stamp k is exactly k times this."""
        return round(1e9 / self.control_rate)

    @property
    def duration_ns(self) -> int:
        """``duration`` in nanoseconds (0 = forever)."""
        return round(self.duration * 1e9)


def default_run_params() -> dict[str, Any]:
    """Defaults of the node's own (unprefixed) keys: the fields of :class:`RunConfig`."""
    return asdict(RunConfig())


def run_config_from_params(params: Mapping[str, Any]) -> RunConfig:
    """Build a :class:`RunConfig`; missing keys take their defaults, bad ones raise ``ValueError``."""
    defaults = default_run_params()
    return RunConfig(**{key: params.get(key, default) for key, default in defaults.items()})


# ------------------------------------------------------------------ hover start
def level_hover_commands(airframe: "Airframe", attitude: np.ndarray) -> np.ndarray:
    """Rotor commands that hold the vehicle still at ``attitude`` (x, y, z, w, body -> world):
    :func:`hexrotor_control.allocation.demand.hover_allocation`. Raises ``ValueError`` if the
    airframe cannot hover there within its limits."""
    from hexrotor_control.allocation.demand import hover_allocation  # lazy: quadprog only when hovering

    result = hover_allocation(airframe, attitude)
    if not result.feasible:
        raise ValueError(
            f"start_hovering: airframe {airframe.name!r} cannot hover at its initial attitude within its "
            f"command limits (unallocated wrench {np.round(result.unallocated_wrench, 6).tolist()})"
        )
    return result.commands


def hover_state(airframe: "Airframe", position: np.ndarray, attitude: np.ndarray) -> SimulatorState:
    """At rest at ``position``/``attitude`` with the rotors already at :func:`level_hover_commands`."""
    return SimulatorState(position=position, velocity=np.zeros(3), attitude=attitude, body_rate=np.zeros(3),
                          rotor=level_hover_commands(airframe, attitude))


def hover_start_state(airframe: "Airframe", config: SimulationConfig) -> SimulatorState:
    """Initial state for ``start_hovering``: at ``initial_position`` (may be above the ground),
    level at ``initial_yaw``, at rest, rotors already at :func:`level_hover_commands`."""
    return hover_state(airframe, np.asarray(config.initial_position, dtype=float),
                       level_attitude(config.initial_yaw, airframe))

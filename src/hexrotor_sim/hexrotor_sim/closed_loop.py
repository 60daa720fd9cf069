"""The control chain in one process, without ROS: the same calls the nodes make, in order.

Each control period (one odometry sample): position controller (eq. 53) -> world force;
attitude controller (eq. 55/58/59, optionally behind the feasibility-aware slew) -> body
torque; allocator (eq. 43: body force = R^T f0) -> rotor commands; the simulator holds them
for one period. This is what the lockstep node chain computes, so tests and tuning can run
here in a fraction of the time, and the node chain can be checked against it.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Callable

import numpy as np
from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.allocation.demand import body_wrench_demand, up_direction
from hexrotor_control.allocation.hover_attitudes import DEFAULT_MARGIN, hover_envelope
from hexrotor_control.control.envelope import FlightEnvelope
from hexrotor_control.control.laws import (
    AttitudeController,
    AttitudeGains,
    AttitudeReference,
    PositionController,
    PositionGains,
    PositionReference,
)
from hexrotor_control.control.slew import AttitudeSlew, SlewLimits
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.state import VehicleState

from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import SimulationConfig
from hexrotor_sim.state import SimulatorState


@dataclass(frozen=True)
class Setpoint:
    """From ``time`` on: desired position (world) and attitude (x,y,z,w, body -> world)."""

    time: float
    position: np.ndarray
    attitude: np.ndarray


@dataclass(frozen=True)
class LoopSettings:
    control_rate: float = 200.0  # Hz: odometry rate = one control period
    allocation_method: str = "auto"  # auto | exact (clipped eq. 43) | prioritized
    attitude_reference: str = "step"  # step (the paper) | slew (feasibility-aware)
    slew_limits: SlewLimits = field(default_factory=SlewLimits)
    position_gains: PositionGains = field(default_factory=PositionGains)
    attitude_gains: AttitudeGains = field(default_factory=AttitudeGains)
    envelope: FlightEnvelope | None = None  # None: eq. 53 unlimited; else the position law's limits
    # the attitude controller's filter (allocation/hover_attitudes.py): a setpoint attitude without
    # this hover margin is flown as the nearest one with it; None: every attitude as given
    attitude_margin: float | None = DEFAULT_MARGIN


@dataclass
class Trace:
    """One row per control period (the odometry sample and what the chain answered)."""

    time: list[float] = field(default_factory=list)
    position: list[np.ndarray] = field(default_factory=list)
    velocity: list[np.ndarray] = field(default_factory=list)
    attitude: list[np.ndarray] = field(default_factory=list)
    body_rate: list[np.ndarray] = field(default_factory=list)
    rotor: list[np.ndarray] = field(default_factory=list)  # actual (after the motor lag)
    rotor_cmd: list[np.ndarray] = field(default_factory=list)
    attitude_reference: list[np.ndarray] = field(default_factory=list)
    feasible: list[bool] = field(default_factory=list)
    method: list[str] = field(default_factory=list)

    def record(self, t: float, state: SimulatorState, commands: np.ndarray, feasible: bool, method: str,
               reference: AttitudeReference | None) -> None:
        """Append one row: the sample ``state``, the rotor commands answered and the attitude reference flown."""
        self.time.append(t)
        self.position.append(state.position.copy())
        self.velocity.append(state.velocity.copy())
        self.attitude.append(state.attitude.copy())
        self.body_rate.append(state.body_rate.copy())
        self.rotor.append(state.rotor.copy())
        self.rotor_cmd.append(np.asarray(commands, dtype=float).copy())
        self.attitude_reference.append(np.asarray(reference.attitude if reference else state.attitude).copy())
        self.feasible.append(bool(feasible))
        self.method.append(str(method))

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows as arrays, one per field of :class:`Trace` (a subclass adds its own)."""
        return {f.name: np.asarray(getattr(self, f.name)) for f in fields(Trace)}


class ControlChain:
    """Position controller + attitude controller (+ slew) + allocator, one call per sample."""

    def __init__(self, airframe: Airframe, settings: LoopSettings) -> None:
        self.settings = settings
        self.position_controller = PositionController.from_airframe(airframe, settings.position_gains,
                                                                    settings.envelope)
        self.attitude_controller = AttitudeController.from_airframe(airframe, settings.attitude_gains)
        self.allocator = Allocator(airframe)
        self.slew = AttitudeSlew(settings.slew_limits) if settings.attitude_reference == "slew" else None
        self._hover = hover_envelope(airframe) if settings.attitude_margin is not None else None
        self._requested: np.ndarray | None = None  # the last setpoint attitude, and what is flown for it
        self._flown: np.ndarray | None = None
        self._target: np.ndarray | None = None
        self.last_reference: AttitudeReference | None = None

    def start(self, t: float, attitude: np.ndarray) -> None:
        if self.slew is not None:
            self.slew.reset(t, attitude)

    def flown_attitude(self, requested: np.ndarray) -> np.ndarray:
        """The setpoint attitude as the attitude controller flies it (the nearest hoverable one)."""
        if self._hover is None:
            return requested
        if self._requested is None or not np.array_equal(self._requested, requested):
            self._requested = np.array(requested, dtype=float)
            self._flown = self._hover.nearest(self._requested[None, :], self.settings.attitude_margin)[0][0]
        return self._flown

    def demand(self, t: float, state: VehicleState, setpoint: Setpoint) -> tuple[np.ndarray, np.ndarray]:
        """The controllers' answer to one sample, unallocated: (world force f0, eq. 53; body torque, eq. 55)."""
        position_ref = PositionReference(position=setpoint.position)
        attitude = self.flown_attitude(setpoint.attitude)
        if self.slew is not None:
            if self._target is None or not np.array_equal(self._target, attitude):
                self.slew.set_target(t, attitude)
                self._target = attitude
            attitude_ref = self.slew.sample(t)
        else:
            attitude_ref = AttitudeReference(attitude=attitude)
        self.last_reference = attitude_ref
        force_world = self.position_controller.update(t, state, position_ref).force  # eq. 53
        torque = self.attitude_controller.update(t, state, attitude_ref).torque  # eq. 55
        return force_world, torque

    def update(self, t: float, state: VehicleState, setpoint: Setpoint):
        """:meth:`demand`, then the allocator's rotor commands for it."""
        force_world, torque = self.demand(t, state, setpoint)
        wrench = body_wrench_demand(state.attitude, force_world, torque)  # eq. 43: R^T f0
        return self.allocator.allocate(wrench, up=up_direction("weight", state.attitude),
                                       method=self.settings.allocation_method)


def fly_in_process(airframe: Airframe, setpoints: list[Setpoint] | Callable[[float], Setpoint], duration: float,
        settings: LoopSettings | None = None, sim_config: SimulationConfig | None = None,
        initial: SimulatorState | None = None) -> Trace:
    """Fly ``setpoints`` (a schedule, or a function of time) for ``duration`` seconds."""
    settings = settings or LoopSettings()
    simulator = Simulator(airframe, sim_config, initial)
    chain = ControlChain(airframe, settings)
    period = 1.0 / settings.control_rate
    schedule = setpoints if callable(setpoints) else _schedule(setpoints)
    trace = Trace()
    steps = int(round(duration * settings.control_rate))
    chain.start(0.0, simulator.state.attitude)
    for k in range(steps + 1):
        t = k * period
        measured = simulator.measure()
        result = chain.update(t, measured.vehicle_state(), schedule(t))
        trace.record(t, measured, result.commands, result.feasible, result.method, chain.last_reference)
        if k < steps:
            simulator.advance(result.commands, period)
    return trace


def _schedule(setpoints: list[Setpoint]) -> Callable[[float], Setpoint]:
    ordered = sorted(setpoints, key=lambda s: s.time)
    if not ordered:
        raise ValueError("setpoints: need at least one")

    def at(t: float) -> Setpoint:
        active = ordered[0]
        for setpoint in ordered:
            if setpoint.time <= t + 1e-12:
                active = setpoint
        return active

    return at

"""The control chain in one process *with the allocator's supervisor*, and faults injected on purpose.

What the node set does, minus DDS: each control period the simulator's odometry and rotor state
go to the supervisor (:class:`~hexrotor_control.safety.supervisor.AllocationSupervisor`, the
allocator node's core), the controllers (:meth:`~hexrotor_sim.closed_loop.ControlChain.demand`)
answer the odometry (unless a fault silences or corrupts them), the supervisor answers with rotor
commands, and its timer ticks at ``failsafe_rate``.
The supervisor's steady clock is the simulation time here. Faults (:class:`Faults`) reproduce the
issue's fault table in-process; the system tests do the same with real processes.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from hexrotor_control.allocation.settings import AllocatorSettings
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.safety.config import FailsafeConfig
from hexrotor_control.safety.supervisor import AllocationSupervisor, Output

from hexrotor_sim.closed_loop import ControlChain, LoopSettings, Setpoint, Trace
from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import SimulationConfig
from hexrotor_sim.state import SimulatorState

NEVER = float("inf")


@dataclass(frozen=True)
class Faults:
    """Times (s of simulation) of injected faults; NEVER = not injected."""

    controllers_dead: float = NEVER  # both controllers stop answering from then on
    controllers_back: float = NEVER  # ... and answer again from then on
    odometry_gap: tuple[float, float] = (NEVER, NEVER)  # no odometry reaches anyone in [start, end)
    odometry_frozen: float = NEVER  # odometry keeps arriving with its stamp frozen from then on
    force_stamp_offset: float = NEVER  # force_cmd stamped 1 ns off from then on
    nan_wrench: tuple[float, float] = (NEVER, NEVER)  # force_cmd is NaN in [start, end) (rejected upstream)


@dataclass
class SupervisedTrace(Trace):
    """A :class:`~hexrotor_sim.closed_loop.Trace` (rotor_cmd, feasible, method: the last published output's)
    plus the supervisor's side."""

    state: list[str] = field(default_factory=list)  # one per row
    on_ground: list[bool] = field(default_factory=list)  # one per row
    outputs: list[tuple[float, Output]] = field(default_factory=list)  # (time published, output)
    transitions: list[tuple[float, str, str, str]] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows as arrays (:meth:`Trace.arrays` and ``on_ground``)."""
        return {**super().arrays(), "on_ground": np.asarray(self.on_ground)}


def fly_supervised(airframe: Airframe, setpoint: Setpoint, duration: float, faults: Faults = Faults(),
                   settings: AllocatorSettings | None = None, failsafe: FailsafeConfig | None = None,
                   sim_config: SimulationConfig | None = None, initial: SimulatorState | None = None,
                   loop: LoopSettings | None = None, failsafe_rate: float = 20.0, floor: float = 0.0,
                   delay_periods: int = 0) -> SupervisedTrace:
    """Fly a constant ``setpoint`` for ``duration`` s with the faults injected; the commands act
    ``delay_periods`` control periods late (0: at once, as in lockstep; real time is about 1).
    ``loop``'s slew and hoverable-attitude filter apply too; the default has neither."""
    loop = loop or LoopSettings(attitude_reference="step", attitude_margin=None)  # no slew, no filter: as pinned
    settings = settings or AllocatorSettings()
    supervisor = AllocationSupervisor(airframe, settings, failsafe or FailsafeConfig(), floor=floor)
    simulator = Simulator(airframe, sim_config, initial)
    chain = ControlChain(airframe, loop)
    chain.start(0.0, simulator.state.attitude)
    period = 1.0 / loop.control_rate
    tick_period = 1.0 / failsafe_rate
    next_tick = 0.0
    commands = simulator.rotor_speeds
    published: Output | None = None  # the last output (its commands are held)
    pending = [commands] * delay_periods
    frozen_stamp: int | None = None
    trace = SupervisedTrace()
    steps = int(round(duration * loop.control_rate))
    for k in range(steps + 1):
        t = k * period
        measured = simulator.measure()
        vehicle = measured.vehicle_state()
        stamp = int(round(t * 1e9))
        outputs: list[Output] = []
        odometry_arrives = not (faults.odometry_gap[0] <= t < faults.odometry_gap[1])
        if odometry_arrives:
            if t >= faults.odometry_frozen:
                frozen_stamp = stamp if frozen_stamp is None else frozen_stamp
                stamp = frozen_stamp
            outputs += supervisor.rotor_state(t, stamp, simulator.rotor_speeds)
            outputs += supervisor.odometry(t, stamp, vehicle)
            alive = not (faults.controllers_dead <= t < faults.controllers_back)
            if alive:
                result_force, torque = chain.demand(t, vehicle, setpoint)  # eq. 53, eq. 55
                nan = faults.nan_wrench[0] <= t < faults.nan_wrench[1]
                if not nan:  # a NaN wrench is rejected by the node's message boundary: nothing arrives
                    force_stamp = stamp + 1 if t >= faults.force_stamp_offset else stamp
                    outputs += supervisor.wrench(t, "force_cmd", force_stamp, result_force)
                outputs += supervisor.wrench(t, "torque_cmd", stamp, torque)
        while next_tick <= t + 1e-12:
            outputs += supervisor.tick(next_tick)
            next_tick += tick_period
        for out in outputs:
            commands = out.commands
            published = out
            trace.outputs.append((t, out))
        for tr in supervisor.transitions:
            trace.transitions.append((t, tr.source, tr.target, tr.reason))
        supervisor.transitions.clear()
        trace.events += [(t, e) for e in supervisor.events]
        supervisor.events.clear()
        trace.record(t, measured, commands, published.feasible if published else False,
                     published.method if published else "none", chain.last_reference)
        trace.state.append(supervisor.state)
        trace.on_ground.append(simulator.on_ground)
        if k < steps:
            pending.append(commands)
            simulator.advance(pending.pop(0), period)
    return trace


@dataclass(frozen=True)
class Outcome:
    """What a fault did: the figures the safety tests pin."""

    touchdown_speed: float  # m/s, vertical speed just before the first ground contact after the fault (0: none)
    altitude_loss: float  # m, peak drop below the altitude at the fault before a landing began
    excursion: float  # m, peak horizontal distance from the position at the fault
    first_failsafe: float  # s from the fault to the first failsafe command (inf: none)
    final_state: str


CONTACT_HEIGHT = 1e-4  # m above the ground: in contact


def outcome(trace: SupervisedTrace, fault_time: float, ground: float = 0.0) -> Outcome:
    """Figures of ``trace`` from ``fault_time`` on (``ground``: the ground plane height)."""
    a = trace.arrays()
    after = a["time"] >= fault_time
    start = int(np.argmax(after))
    p0 = a["position"][start]
    positions = a["position"][after]
    velocities = a["velocity"][after]
    states = np.asarray(trace.state)[after]
    contact = positions[:, 2] <= ground + CONTACT_HEIGHT
    touchdown = 0.0
    if contact.any():
        first = int(np.argmax(contact))
        touchdown = float(abs(velocities[max(first - 1, 0)][2]))
    landing = np.isin(states, ("land", "descent", "landed"))
    before_landing = positions[: int(np.argmax(landing))] if landing.any() else positions
    failsafe_times = [t for t, out in trace.outputs if out.failsafe and t >= fault_time]
    return Outcome(
        touchdown_speed=touchdown,
        altitude_loss=float(max(p0[2] - before_landing[:, 2].min(), 0.0)) if len(before_landing) else 0.0,
        excursion=float(np.max(np.linalg.norm(positions[:, :2] - p0[:2], axis=1))),
        first_failsafe=(failsafe_times[0] - fault_time) if failsafe_times else NEVER,
        final_state=trace.state[-1])

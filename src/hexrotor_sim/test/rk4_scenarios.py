"""One-step cases that pin the simulator's RK4 step (test_rk4_kernel.py), and the script that wrote
``data/rk4_reference.npz``. The file was written by the pure-Python RK4 core this project had before
the compiled kernel; running this module rewrites it with the current core - only when the model
itself changes on purpose:

    python3 src/hexrotor_sim/test/rk4_scenarios.py
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from hexrotor_control.allocation.demand import hover_allocation
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_sim.sim_config import GroundConfig, GustConfig, RotorFailure, SimulationConfig
from hexrotor_sim.state import SimulatorState
from scipy.spatial.transform import Rotation

REFERENCE = Path(__file__).with_name("data") / "rk4_reference.npz"
CASES = 100  # random states and commands per scenario


def scenarios():
    """name -> (airframe, simulation config)."""
    fixed = load_airframe(airframe_path("paper_hexrotor"))
    variable = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
    disturbed = SimulationConfig(drag=0.3, wind=np.array([1.0, -2.0, 0.5]), external_force=np.array([0.5, 0.0, -1.0]),
                                 external_torque=np.array([0.01, 0.02, -0.01]), ground=GroundConfig(enabled=False))
    return {
        "fixed": (fixed, SimulationConfig(ground=GroundConfig(enabled=False))),
        "fixed_disturbed_gyroscopic": (dataclasses.replace(fixed, rotor_inertia=6e-5), disturbed),
        "fixed_no_lag_gyroscopic": (dataclasses.replace(fixed, rotor_inertia=6e-5, motor_time_constant=0.0),
                                    disturbed),
        "fixed_failure": (fixed, SimulationConfig(failures=(RotorFailure(3, 0.0),), ground=GroundConfig(enabled=False))),
        "fixed_ground": (fixed, SimulationConfig()),
        "fixed_gusts_ground": (fixed, SimulationConfig(drag=0.3, gust=GustConfig(std=(1.0, 1.0, 0.3), seed=3))),
        "variable": (variable, disturbed),
    }


def cases(airframe, seed: int = 5) -> list[tuple[SimulatorState, np.ndarray]]:
    """Random states (tumbling, moving, some below z = 0.05) and commands around hover, within the limits."""
    rng = np.random.default_rng(seed)
    hover = hover_allocation(airframe, level_attitude(0.0, airframe)).commands
    low, high = np.asarray(airframe.command_min, float), np.asarray(airframe.command_max, float)
    out = []
    for k in range(CASES):
        state = SimulatorState(position=rng.normal(0.0, 1.0, 3) + np.array([0.0, 0.0, 0.04 if k % 4 == 0 else 2.0]),
                               velocity=rng.normal(0.0, 2.0, 3), attitude=Rotation.random(random_state=seed + k).as_quat(),
                               body_rate=rng.normal(0.0, 2.0, 3),
                               rotor=np.clip(hover + rng.normal(0.0, 0.2, hover.size) * (high - low), low, high))
        command = np.clip(hover + rng.normal(0.0, 0.3, hover.size) * (high - low), low, high)
        out.append((state, command))
    return out


def one_steps(simulator_class, airframe, config) -> np.ndarray:
    """Per case: [state after one 1 ms step, after advance(5 ms), applied wrench after it]."""
    rows = []
    for state, command in cases(airframe):
        simulator = simulator_class(airframe, config, state)
        after_step = simulator.step(command, 0.001).to_vector()
        after_advance = simulator.advance(command, 0.005).to_vector()
        rows.append(np.concatenate([after_step, after_advance, simulator.applied_wrench]))
    return np.array(rows)


if __name__ == "__main__":
    from hexrotor_sim.dynamics import Simulator

    REFERENCE.parent.mkdir(exist_ok=True)
    np.savez_compressed(REFERENCE, **{name: one_steps(Simulator, *spec) for name, spec in scenarios().items()})
    print(f"wrote {REFERENCE}")

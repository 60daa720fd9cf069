"""The compiled RK4 kernel (hexrotor_sim/rk4_kernel.py) against the pure-Python core it replaced."""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.params import default_airframe_path
from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import RotorFailure, SimulationConfig
from rk4_scenarios import REFERENCE, one_steps, scenarios

from hexrotor_sim import rk4_kernel

REFERENCE_DATA = np.load(REFERENCE)


@pytest.mark.parametrize("name", sorted(scenarios()))
def test_one_step_equals_the_pure_python_core(name: str) -> None:
    """100 random states and commands per scenario (tumbling, fast, near and on the ground, a failed rotor,
    disturbances, rotor inertia, no motor lag, variable pitch): the step, a 5 ms advance and the applied
    wrench equal the former core's to 1e-12."""
    airframe, config = scenarios()[name]
    np.testing.assert_allclose(one_steps(Simulator, airframe, config), REFERENCE_DATA[name], rtol=0.0, atol=1e-12)


def test_the_kernels_are_compiled() -> None:
    Simulator(load_airframe(default_airframe_path())).advance(np.full(6, 532.0), 0.002)
    assert rk4_kernel.rk4_step.signatures and rk4_kernel.rk4_steps.signatures  # numba, not the plain-Python fallback


def test_the_compiled_loop_equals_step_by_step() -> None:
    """advance() runs its substeps in one compiled loop unless something changes between them (a failure
    scheduled forces step by step): the same arithmetic, bit for bit."""
    airframe = load_airframe(default_airframe_path())
    command = np.array([500.0, 560.0, 530.0, 540.0, 520.0, 550.0])
    looped = Simulator(airframe, SimulationConfig())
    stepped = Simulator(airframe, SimulationConfig(failures=(RotorFailure(1, 1e6),)))
    for _ in range(50):
        np.testing.assert_array_equal(looped.advance(command, 0.005).to_vector(), stepped.advance(command, 0.005).to_vector())
    assert looped.time == stepped.time

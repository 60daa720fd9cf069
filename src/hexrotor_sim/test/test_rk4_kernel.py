"""The compiled RK4 kernel (hexrotor_sim/rk4_kernel.py) against the pure-Python core it replaced."""
from __future__ import annotations

import numpy as np
import pytest
from hexrotor_control.model import frames
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.effectiveness import ForwardModel
from hexrotor_control.model.params import airframe_path, default_airframe_path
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


@pytest.mark.parametrize("name", ["paper_hexrotor", "paper_hexrotor_variable_pitch"])
def test_the_kernels_scalar_twins_equal_the_models_they_repeat(name: str) -> None:
    """The kernel writes the forward model (eq. 26 / 39), R(q) and eq. 71 out in scalars (numba cannot call
    the numpy versions cheaply): pinned here to ForwardModel.wrench, frames.rotation_matrix and
    frames.quat_multiply."""
    airframe = load_airframe(airframe_path(name))
    model = ForwardModel(airframe)
    rng = np.random.default_rng(5)
    gravity, mass = airframe.gravity, airframe.mass
    for _ in range(100):
        rotor = rng.uniform(airframe.command_min, airframe.command_max)
        np.testing.assert_allclose(
            rk4_kernel._forward_wrench(model.matrix, model.reaction, model.offset, model.variable_pitch, rotor),
            model.wrench(rotor), rtol=1e-12, atol=1e-9)
        q = rng.normal(size=4) * rng.uniform(0.9, 1.1)  # a stage's not-quite-unit quaternion
        omega, force = rng.normal(size=3), rng.normal(size=3) * 20.0
        y = np.concatenate([np.zeros(3), rng.normal(size=3), q, omega])
        constants = np.concatenate([force, np.zeros(6)])
        derivative = rk4_kernel._derivative(y, constants, np.zeros(3), np.zeros(3), 0.0, mass, gravity,
                                            airframe.inertia, np.linalg.inv(airframe.inertia))
        np.testing.assert_allclose(derivative[3:6], frames.rotation_matrix(q) @ force / mass - [0.0, 0.0, gravity],
                                   rtol=0.0, atol=1e-12)  # eq. 52 in ENU
        np.testing.assert_allclose(derivative[6:10], 0.5 * frames.quat_multiply(q, np.append(omega, 0.0)),
                                   rtol=0.0, atol=1e-12)  # eq. 71

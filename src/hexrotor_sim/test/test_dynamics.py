"""Dynamics core: RK4 against an independent solve_ivp model, physics invariants,
ground, motor lag, disturbances, failures, configuration. Deterministic; no timing."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hexrotor_control.model.airframe import Airframe, load_airframe
from hexrotor_control.model.effectiveness import body_wrench, rotor_momentum_map
from hexrotor_control.model.params import config_dir, default_airframe_path, read_params_file
from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import (
    GroundConfig,
    GustConfig,
    NoiseConfig,
    RotorFailure,
    SimulationConfig,
    default_simulation_params,
    simulation_config_from_params,
)
from hexrotor_sim.state import SimulatorState
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

HOVER = 532.475  # rad/s, all six rotors (Table 1 with restored exponents)
NO_GROUND = SimulationConfig(ground=GroundConfig(enabled=False))


@pytest.fixture(scope="module")
def airframe() -> Airframe:
    return load_airframe(default_airframe_path())


def level_quaternion_scipy(yaw: float = 0.0) -> np.ndarray:
    """Body (1,1,1)/sqrt(3) -> world up, built independently with scipy."""
    level, _ = Rotation.align_vectors([[0.0, 0.0, 1.0]], [np.ones(3) / math.sqrt(3.0)])
    return (Rotation.from_euler("z", yaw) * level).as_quat()


def make_state(airframe: Airframe, z: float = 0.0, rotor: float = 0.0, rate=(0.0, 0.0, 0.0), attitude=None) -> SimulatorState:
    return SimulatorState(
        position=[0.0, 0.0, z],
        velocity=np.zeros(3),
        attitude=level_quaternion_scipy() if attitude is None else attitude,
        body_rate=rate,
        rotor=np.full(airframe.rotor_count, rotor),
    )


def silent(airframe: Airframe, **changes) -> Airframe:
    """The airframe with its rotors producing no aerodynamic wrench (internal dynamics only)."""
    return dataclasses.replace(airframe, thrust_coefficient=0.0, torque_coefficient=0.0, **changes)


def attitude_error(q: np.ndarray, rotation: np.ndarray) -> float:
    """Angle (rad) between a quaternion's rotation and a rotation matrix."""
    return float(Rotation.from_matrix(Rotation.from_quat(q).as_matrix().T @ rotation).magnitude())


# --------------------------------------------------------------------------- reference model
def reference_rhs(airframe: Airframe, command: np.ndarray):
    """Independent model: rotation *matrix* kinematics R' = R s(w) (eq. 46), Euler equations
    with rotor momentum (eq. 50), translation eq. 52 in ENU, first-order lag per rotor."""
    tau = airframe.motor_time_constant
    inertia = airframe.inertia
    e_z = np.array([0.0, 0.0, 1.0])

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        velocity, rotation, rate, rotor = y[3:6], y[6:15].reshape(3, 3), y[15:18], y[18:]
        rotor_rate = (command - rotor) / tau
        wrench = body_wrench(airframe, rotor)
        momentum = rotor_momentum_map(airframe) @ rotor
        momentum_rate = rotor_momentum_map(airframe) @ rotor_rate
        accel = rotation @ wrench[:3] / airframe.mass - airframe.gravity * e_z
        skew = np.array([[0.0, -rate[2], rate[1]], [rate[2], 0.0, -rate[0]], [-rate[1], rate[0], 0.0]])
        rotation_rate = rotation @ skew
        rate_rate = np.linalg.solve(inertia, wrench[3:] - momentum_rate - skew @ (inertia @ rate + momentum))
        return np.concatenate([velocity, accel, rotation_rate.ravel(), rate_rate, rotor_rate])

    return rhs


def wavy_command(airframe: Airframe, t: float) -> np.ndarray:
    """Rotor commands around hover, different frequency and phase per rotor (a 100 Hz controller)."""
    i = np.arange(airframe.rotor_count)
    return HOVER + 45.0 * np.sin(2.0 * np.pi * (0.4 + 0.23 * i) * t + 1.1 * i) + 15.0 * np.cos(5.0 * t + i)


def run_pair(airframe: Airframe, duration: float, dt: float, segment: float = 0.01):
    """Simulator and solve_ivp over the same zero-order-hold command sequence."""
    start = make_state(airframe, z=100.0, rotor=HOVER, rate=(0.4, -0.3, 0.2))
    start.velocity[:] = [0.5, -0.2, 0.1]
    sim = Simulator(airframe, dataclasses.replace(NO_GROUND, dt=dt), start)
    y = np.concatenate(
        [start.position, start.velocity, Rotation.from_quat(start.attitude).as_matrix().ravel(), start.body_rate, start.rotor]
    )
    for k in range(round(duration / segment)):
        command = wavy_command(airframe, k * segment)
        sim.advance(command, segment)
        solution = solve_ivp(reference_rhs(airframe, command), (0.0, segment), y, method="DOP853", rtol=1e-10, atol=1e-12)
        y = solution.y[:, -1]
    return sim, y


def errors(sim: Simulator, y: np.ndarray) -> dict[str, float]:
    state = sim.state
    return {
        "position": float(np.linalg.norm(state.position - y[0:3])),
        "velocity": float(np.linalg.norm(state.velocity - y[3:6])),
        "attitude": attitude_error(state.attitude, y[6:15].reshape(3, 3)),
        "rate": float(np.linalg.norm(state.body_rate - y[15:18])),
        "rotor": float(np.max(np.abs(state.rotor - y[18:]))),
    }


def test_rk4_matches_independent_solve_ivp(airframe):
    """4 s, time-varying commands, motor lag and (exaggerated) rotor inertia on.

    Bound: RK4's global error is O(h^4); at h = 1 ms, with the fastest time scales
    here (0.1 s motor lag, body rates up to ~5 rad/s), it measured 2.4e-10 m,
    2.2e-10 m/s, 5.6e-11 rad, 3.8e-11 rad/s (the rtol 1e-10 reference is at the same
    level). The bounds leave ~40x margin and sit 6+ orders below a modelling error
    (dropping the rotor inertia alone moves the attitude by > 1e-2 rad, checked below).
    """
    vehicle = dataclasses.replace(airframe, rotor_inertia=2e-3)
    sim, y = run_pair(vehicle, duration=4.0, dt=1e-3)
    err = errors(sim, y)
    assert err["position"] < 1e-8, err
    assert err["velocity"] < 1e-8, err
    assert err["attitude"] < 2e-9, err
    assert err["rate"] < 2e-9, err
    assert err["rotor"] < 1e-8, err  # the lag is integrated exactly in the simulator
    # the run is nontrivial: the vehicle tumbled and the rotor inertia mattered
    assert attitude_error(sim.state.attitude, Rotation.from_quat(level_quaternion_scipy()).as_matrix()) > 0.3
    no_gyro, _ = run_pair(dataclasses.replace(airframe, rotor_inertia=0.0), duration=4.0, dt=1e-3, segment=0.01)
    assert attitude_error(no_gyro.state.attitude, y[6:15].reshape(3, 3)) > 1e-2


def test_rk4_error_is_fourth_order(airframe):
    """Halving the step divides the error by ~2^4 = 16 (RK4), so the match above is truncation, not luck."""
    vehicle = dataclasses.replace(airframe, rotor_inertia=2e-3)
    coarse = errors(*run_pair(vehicle, duration=1.0, dt=8e-3, segment=0.04))
    fine = errors(*run_pair(vehicle, duration=1.0, dt=4e-3, segment=0.04))
    for key in ("position", "attitude", "rate"):
        ratio = coarse[key] / fine[key]
        assert 10.0 < ratio < 24.0, (key, coarse[key], fine[key], ratio)


def test_rotor_wrench_is_the_effectiveness_forward_model(airframe):
    sim = Simulator(airframe, NO_GROUND, make_state(airframe, z=5.0, rotor=HOVER))
    sim.step(wavy_command(airframe, 0.3))
    np.testing.assert_allclose(sim.rotor_wrench, body_wrench(airframe, sim.rotor_speeds), rtol=1e-12, atol=1e-12)


def test_variable_pitch_wrench_and_constant_rotor_momentum(airframe):
    vp = dataclasses.replace(
        airframe,
        rotor_kind="variable_pitch",
        thrust_coefficient=60.0,
        torque_coefficient=1.7,
        torque_offset=0.05,
        fixed_speed=500.0,
        rotor_inertia=1e-3,
        command_min=np.full(6, -0.4),
        command_max=np.full(6, 0.4),
    )
    start = make_state(vp, z=5.0, rotor=0.1, rate=(0.5, 0.0, 0.0))
    sim = Simulator(vp, NO_GROUND, start)
    sim.step(np.array([0.2, 0.1, 0.0, -0.1, 0.15, 0.3]))
    np.testing.assert_allclose(sim.rotor_wrench, body_wrench(vp, sim.rotor_speeds), rtol=1e-12, atol=1e-12)
    # fixed speed, paired spins: h_r = 0 -> the body's rotation equals the J_r = 0 model's
    ref = Simulator(dataclasses.replace(vp, rotor_inertia=0.0), NO_GROUND, start)
    ref.step(np.array([0.2, 0.1, 0.0, -0.1, 0.15, 0.3]))
    np.testing.assert_allclose(sim.state.body_rate, ref.state.body_rate, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- hover and ground
def test_level_attitude_default_is_reference_plane_up(airframe):
    sim = Simulator(airframe)
    q = sim.state.attitude
    expected = level_quaternion_scipy()
    assert min(np.linalg.norm(q - expected), np.linalg.norm(q + expected)) < 1e-12
    np.testing.assert_allclose(Rotation.from_quat(sim.state.attitude).as_matrix() @ (np.ones(3) / math.sqrt(3.0)), [0, 0, 1], atol=1e-12)
    yawed = Simulator(airframe, SimulationConfig(initial_yaw=0.7)).state.attitude
    np.testing.assert_allclose(abs(yawed @ level_quaternion_scipy(0.7)), 1.0, atol=1e-12)


def test_hover_at_532_rad_s_stays_put(airframe):
    """All rotors at 532.475 rad/s, level attitude: thrust = weight to 1e-5 relative.

    Exact hover is sqrt(m g / (2 sqrt(3) k1)) = 532.47548 rad/s; the 0.00048 rad/s
    shortfall sinks the vehicle by 0.5 * 1.77e-5 m/s^2 * (10 s)^2 = 0.9 mm.
    Equal speeds give zero torque (paired spins, symmetric arms): attitude holds.
    """
    start = make_state(airframe, z=2.0, rotor=HOVER)
    sim = Simulator(airframe, SimulationConfig(), start)
    sim.advance(np.full(6, HOVER), 10.0)
    state = sim.state
    assert sim.time == pytest.approx(10.0, abs=1e-9)
    assert abs(state.position[2] - 2.0) < 2e-3
    np.testing.assert_allclose(state.position[:2], 0.0, atol=1e-9)
    assert np.linalg.norm(state.velocity) < 5e-4
    assert attitude_error(state.attitude, Rotation.from_quat(start.attitude).as_matrix()) < 1e-9
    assert np.linalg.norm(state.body_rate) < 1e-9


def test_free_fall_from_10_m_hits_and_rests(airframe):
    sim = Simulator(airframe, SimulationConfig(), make_state(airframe, z=10.0))
    g = airframe.gravity
    sim.advance(np.zeros(6), 1.0)
    assert sim.state.position[2] == pytest.approx(10.0 - 0.5 * g, abs=1e-9)  # RK4 is exact on a parabola
    assert sim.state.velocity[2] == pytest.approx(-g, abs=1e-9)
    landed_at = None
    for _ in range(2000):
        state = sim.step(np.zeros(6))
        assert state.position[2] >= 0.0
        if landed_at is None and sim.on_ground:
            landed_at = sim.time
    assert landed_at == pytest.approx(math.sqrt(2.0 * 10.0 / g), abs=1.5e-3)
    state = sim.state
    assert state.position[2] == 0.0 and sim.on_ground
    np.testing.assert_array_equal(state.velocity, 0.0)
    np.testing.assert_array_equal(state.body_rate, 0.0)


def test_landed_vehicle_with_motors_off_stays_at_rest(airframe):
    sim = Simulator(airframe)  # default: on the ground, level, motors at the safe command
    start = sim.state
    sim.advance(np.zeros(6), 5.0)
    state = sim.state
    assert sim.on_ground
    np.testing.assert_array_equal(state.position, start.position)
    np.testing.assert_array_equal(state.velocity, 0.0)
    np.testing.assert_array_equal(state.body_rate, 0.0)
    np.testing.assert_allclose(state.attitude, start.attitude, atol=1e-15)


def test_ground_holds_until_thrust_exceeds_weight_then_lifts_off(airframe):
    sim = Simulator(airframe, SimulationConfig(ground=GroundConfig(height=1.5)), make_state(airframe, z=1.5))
    sim.advance(np.full(6, 0.9 * HOVER), 1.0)  # spun up, below hover thrust
    assert sim.on_ground and sim.state.position[2] == 1.5
    sim.advance(np.full(6, 1.1 * HOVER), 2.0)
    assert not sim.on_ground
    assert sim.state.position[2] > 1.6 and sim.state.velocity[2] > 0.0


def test_ground_can_be_disabled(airframe):
    sim = Simulator(airframe, NO_GROUND, make_state(airframe, z=0.0))
    sim.advance(np.zeros(6), 1.0)
    assert sim.state.position[2] == pytest.approx(-0.5 * airframe.gravity, abs=1e-9)


# --------------------------------------------------------------------------- motor lag
def test_motor_lag_reaches_63_percent_at_tau(airframe):
    tau = airframe.motor_time_constant
    sim = Simulator(airframe)
    sim.advance(np.full(6, 500.0), tau)
    np.testing.assert_allclose(sim.rotor_speeds, 500.0 * (1.0 - math.exp(-1.0)), rtol=1e-12)
    assert sim.rotor_speeds[0] / 500.0 == pytest.approx(0.632, abs=1e-3)


def test_commands_are_clipped_before_the_lag(airframe):
    sim = Simulator(airframe)
    sim.advance(np.full(6, 5000.0), 2.0)
    np.testing.assert_allclose(sim.rotor_command, airframe.command_max)
    np.testing.assert_allclose(sim.rotor_speeds, airframe.command_max * (1.0 - math.exp(-20.0)), rtol=1e-12)


def test_zero_time_constant_means_actual_equals_command(airframe):
    sim = Simulator(dataclasses.replace(airframe, motor_time_constant=0.0))
    sim.step(np.full(6, 400.0))
    np.testing.assert_array_equal(sim.rotor_speeds, 400.0)


def test_bad_commands_are_rejected(airframe):
    sim = Simulator(airframe)
    with pytest.raises(ValueError, match="NaN"):
        sim.step(np.array([np.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="6 commands"):
        sim.step(np.zeros(5))
    with pytest.raises(ValueError, match="dt"):
        sim.step(np.zeros(6), -1e-3)


def test_advance_uses_equal_substeps_no_longer_than_dt(airframe):
    sim = Simulator(airframe)
    sim.advance(np.zeros(6), 0.0105)
    assert sim.time == pytest.approx(0.0105, abs=1e-15)
    sim.advance(np.zeros(6), 0.0)
    assert sim.time == pytest.approx(0.0105, abs=1e-15)


# --------------------------------------------------------------------------- invariants
def kinetic_energy_and_world_momentum(airframe: Airframe, state: SimulatorState) -> tuple[float, np.ndarray]:
    rate = state.body_rate
    body_momentum = airframe.inertia @ rate + rotor_momentum_map(airframe) @ state.rotor
    return 0.5 * rate @ airframe.inertia @ rate, Rotation.from_quat(state.attitude).as_matrix() @ body_momentum


def test_torque_free_body_conserves_energy_and_angular_momentum(airframe):
    """No torque, no rotor inertia: eq. 48 with t_b = 0 keeps 1/2 w.J w and R J w (world) constant,
    while w itself wanders (the products of inertia make the w x J w term nonzero)."""
    body = silent(airframe, rotor_inertia=0.0)
    start = make_state(body, z=50.0, rate=(1.0, -2.0, 0.5))
    sim = Simulator(body, NO_GROUND, start)
    energy0, momentum0 = kinetic_energy_and_world_momentum(body, start)
    sim.advance(np.zeros(6), 10.0)
    energy, momentum = kinetic_energy_and_world_momentum(body, sim.state)
    assert abs(energy - energy0) / energy0 < 1e-9
    assert np.linalg.norm(momentum - momentum0) / np.linalg.norm(momentum0) < 1e-9
    assert np.linalg.norm(sim.state.body_rate - start.body_rate) > 0.1  # precessed: nontrivial


def test_total_angular_momentum_is_conserved_with_rotors_accelerating(airframe):
    """Rotor torques are internal: with no aerodynamic wrench, R (J w + h_r) is constant in the world
    even while the rotors spin up and down. This pins the signs of both rotor terms of eq. 50
    (w x h_r and h_r') from physics rather than from the paper's typesetting.

    Bound: the body reaches ~16 rad/s here, and RK4 does not conserve momentum exactly;
    the drift is truncation (measured 1.0e-7, 6.4e-9, 4.0e-10 at h = 2, 1, 0.5 ms: h^4).
    A sign error in either rotor term gives an O(1) drift."""
    body = silent(airframe, rotor_inertia=5e-3)
    start = make_state(body, z=50.0, rotor=300.0, rate=(0.3, 0.1, -0.2))
    sim = Simulator(body, NO_GROUND, start)
    _, momentum0 = kinetic_energy_and_world_momentum(body, start)
    for k in range(300):
        sim.advance(np.array([600.0, 100.0, 450.0, 50.0, 700.0, 200.0]) if (k // 50) % 2 else np.full(6, 300.0), 0.01)
    _, momentum = kinetic_energy_and_world_momentum(body, sim.state)
    assert np.linalg.norm(momentum - momentum0) / np.linalg.norm(momentum0) < 5e-8
    assert np.linalg.norm(sim.state.body_rate - start.body_rate) > 0.5  # the rotors did spin the body


def test_tau_zero_rotor_jump_keeps_total_angular_momentum(airframe):
    body = silent(airframe, rotor_inertia=5e-3, motor_time_constant=0.0)
    start = make_state(body, z=50.0, rotor=300.0, rate=(0.3, 0.1, -0.2))
    sim = Simulator(body, NO_GROUND, start)
    _, momentum0 = kinetic_energy_and_world_momentum(body, start)
    sim.step(np.array([600.0, 100.0, 450.0, 50.0, 700.0, 200.0]))
    _, momentum = kinetic_energy_and_world_momentum(body, sim.state)
    np.testing.assert_allclose(momentum, momentum0, rtol=1e-9)


def test_gyroscopic_torque_sign_per_eq_50(airframe):
    """Rotor 1 (axis +y, spin +1) at v: h_r = J_r v e_y (eq. 49: J_r (v1 - v4) on y).
    Body rate W e_x: eq. 50 gives J w' = ... - w x h_r = ... - W J_r v e_z, i.e. the body
    precesses about -z (a gyroscope turned about x pushes back about -z)."""
    rotor_inertia, speed, rate = 1e-3, 500.0, 2.0
    base = dataclasses.replace(airframe, inertia=np.diag([0.2, 0.2, 0.2]))
    start = make_state(base, z=50.0, rate=(rate, 0.0, 0.0))
    start.rotor[0] = speed
    command = start.rotor.copy()
    dt = 1e-6
    accelerations = []
    for j_r in (rotor_inertia, 0.0):
        sim = Simulator(dataclasses.replace(base, rotor_inertia=j_r), dataclasses.replace(NO_GROUND, dt=dt), start)
        sim.step(command)
        accelerations.append(base.inertia @ (sim.state.body_rate - start.body_rate) / dt)
    gyroscopic = accelerations[0] - accelerations[1]
    expected = -rotor_inertia * speed * rate  # N m about z
    assert gyroscopic[2] < 0.0
    assert gyroscopic[2] == pytest.approx(expected, rel=1e-4)
    assert abs(gyroscopic[0]) < 1e-3 * abs(expected)


def test_rotor_spin_up_reaction_torque_sign(airframe):
    """Spinning rotor 1 (spin +1 about +y) up gives it momentum +y; the body gets -y (eq. 50's -J_r v1')."""
    base = dataclasses.replace(silent(airframe), inertia=np.diag([0.2, 0.2, 0.2]), rotor_inertia=1e-3)
    sim = Simulator(base, NO_GROUND, make_state(base, z=50.0))
    sim.step(np.array([500.0, 0, 0, 0, 0, 0]))
    assert sim.state.body_rate[1] < 0.0
    assert abs(sim.state.body_rate[0]) < 1e-12 and abs(sim.state.body_rate[2]) < 1e-12


# --------------------------------------------------------------------------- disturbances
def test_drag_relaxes_velocity_to_the_wind(airframe):
    body = silent(airframe, gravity=0.0)
    drag, wind = 2.0, np.array([3.0, -1.0, 0.5])
    config = SimulationConfig(ground=GroundConfig(enabled=False), drag=drag, wind=tuple(wind))
    sim = Simulator(body, config, make_state(body, z=10.0))
    sim.advance(np.zeros(6), 3.0)
    expected = wind * (1.0 - math.exp(-drag * 3.0 / body.mass))
    np.testing.assert_allclose(sim.state.velocity, expected, rtol=1e-9)


def test_external_force_and_applied_wrench(airframe):
    body = silent(airframe)
    config = SimulationConfig(ground=GroundConfig(enabled=False), external_force=(0.0, 0.0, body.weight))
    sim = Simulator(body, config, make_state(body, z=10.0))
    sim.advance(np.zeros(6), 1.0)
    np.testing.assert_allclose(sim.state.position, [0, 0, 10.0], atol=1e-9)  # the extra force carries the weight
    world = Rotation.from_quat(sim.state.attitude).as_matrix() @ sim.applied_wrench[:3]
    np.testing.assert_allclose(world, [0, 0, body.weight], atol=1e-9)


def gust_run(airframe: Airframe, seed: int, duration: float = 2.0) -> np.ndarray:
    config = SimulationConfig(
        ground=GroundConfig(enabled=False), drag=1.0, gust=GustConfig(std=(2.0, 2.0, 0.5), time_constant=0.5, seed=seed)
    )
    sim = Simulator(airframe, config, make_state(airframe, z=10.0, rotor=HOVER))
    sim.advance(np.full(6, HOVER), duration)
    return sim.state.to_vector()


def test_gusts_are_deterministic_given_the_seed(airframe):
    np.testing.assert_array_equal(gust_run(airframe, 7), gust_run(airframe, 7))
    assert np.linalg.norm(gust_run(airframe, 7)[:3] - gust_run(airframe, 8)[:3]) > 1e-3
    calm = SimulationConfig(ground=GroundConfig(enabled=False), drag=1.0)
    sim = Simulator(airframe, calm, make_state(airframe, z=10.0, rotor=HOVER))
    sim.advance(np.full(6, HOVER), 2.0)
    assert np.linalg.norm(gust_run(airframe, 7)[:3] - sim.state.position) > 1e-3  # gusts pushed it


def test_gust_statistics(airframe):
    from hexrotor_sim.disturbances import GustModel

    gust = GustModel(GustConfig(std=(2.0, 1.0, 0.5), time_constant=0.2, seed=3))
    samples = np.array([gust.advance(0.01).copy() for _ in range(40000)])[1000:]
    np.testing.assert_allclose(samples.std(axis=0), [2.0, 1.0, 0.5], rtol=0.1)
    lag = round(0.2 / 0.01)  # autocorrelation at one time constant is exp(-1)
    corr = np.corrcoef(samples[:-lag, 0], samples[lag:, 0])[0, 1]
    assert corr == pytest.approx(math.exp(-1.0), abs=0.08)


def test_odometry_noise_is_seeded_and_leaves_the_true_state_alone(airframe):
    noise = NoiseConfig(position=0.1, velocity=0.05, attitude=0.01, rate=0.02, seed=11)
    config = SimulationConfig(noise=noise)
    a, b = Simulator(airframe, config), Simulator(airframe, config)
    true = a.state
    measured_a = [a.measure() for _ in range(2000)]
    measured_b = [b.measure() for _ in range(2000)]
    for x, y in zip(measured_a[:5], measured_b[:5]):
        np.testing.assert_array_equal(x.to_vector(), y.to_vector())
    np.testing.assert_array_equal(a.state.to_vector(), true.to_vector())
    positions = np.array([m.position for m in measured_a])
    np.testing.assert_allclose(positions.std(axis=0), 0.1, rtol=0.1)
    angles = [attitude_error(m.attitude, Rotation.from_quat(true.attitude).as_matrix()) for m in measured_a]
    assert np.sqrt(np.mean(np.square(angles))) == pytest.approx(0.01 * math.sqrt(3.0), rel=0.1)
    assert all(abs(np.linalg.norm(m.attitude) - 1.0) < 1e-12 for m in measured_a)
    other = Simulator(airframe, SimulationConfig(noise=dataclasses.replace(noise, seed=12))).measure()
    assert np.linalg.norm(other.position - measured_a[0].position) > 1e-6
    quiet = Simulator(airframe).measure()
    np.testing.assert_array_equal(quiet.to_vector(), true.to_vector())


def test_rotor_failure_stops_the_rotor_with_the_motor_lag(airframe):
    tau = airframe.motor_time_constant
    config = SimulationConfig(ground=GroundConfig(enabled=False), failures=(RotorFailure(rotor=2, time=0.5),))
    sim = Simulator(airframe, config, make_state(airframe, z=20.0, rotor=HOVER))
    command = np.full(6, HOVER)
    sim.advance(command, 0.5)
    np.testing.assert_allclose(sim.rotor_speeds, HOVER, rtol=1e-12)
    assert sim.rotor_command[1] == HOVER  # the last step started at 0.499 s: still healthy
    sim.advance(command, tau)
    assert sim.failed_rotors().tolist() == [False, True, False, False, False, False]
    assert sim.rotor_command[1] == 0.0
    assert sim.rotor_speeds[1] == pytest.approx(HOVER * math.exp(-1.0), rel=1e-9)
    np.testing.assert_allclose(np.delete(sim.rotor_speeds, 1), HOVER, rtol=1e-12)
    sim.advance(command, 1.0)
    assert sim.state.velocity[2] < -1.0  # lost a sixth of its thrust: it sinks


def test_failure_of_a_missing_rotor_is_rejected(airframe):
    with pytest.raises(ValueError, match="failure_rotors"):
        Simulator(airframe, SimulationConfig(failures=(RotorFailure(rotor=7, time=1.0),)))


# --------------------------------------------------------------------------- configuration
def test_shipped_simulation_yaml_is_the_defaults():
    params = read_params_file(config_dir() / "simulation.yaml", node_name="simulator")
    # the node's own run keys (mode, control_rate, ...) are checked by test_simulator_node.py
    assert {k for k in params if k.startswith("simulation.")} == set(default_simulation_params())
    assert simulation_config_from_params(params) == SimulationConfig()
    assert simulation_config_from_params({}) == SimulationConfig()


def test_params_are_read():
    config = simulation_config_from_params(
        {
            "simulation.dt": 0.002,
            "simulation.ground.enabled": False,
            "simulation.ground.height": -1.0,
            "simulation.drag": 0.5,
            "simulation.wind": [1, 2, 0],
            "simulation.gust.std": 0.7,
            "simulation.gust.time_constant": 3.0,
            "simulation.gust.seed": 5,
            "simulation.noise.position": 0.01,
            "simulation.noise.seed": 9,
            "simulation.failure_rotors": [3, 0, 1],
            "simulation.failure_times": [2.0, 0.0, 4.5],
            "simulation.external_force": [0.0, 1.0, 0.0],
            "simulation.initial_position": [1.0, 2.0, 0.0],
            "simulation.initial_yaw": 0.5,
            "simulation.unrelated": "ignored",
        }
    )
    assert config.dt == 0.002 and config.ground == GroundConfig(enabled=False, height=-1.0)
    assert config.drag == 0.5 and config.wind == (1.0, 2.0, 0.0)
    assert config.gust == GustConfig(std=(0.7, 0.7, 0.7), time_constant=3.0, seed=5)
    assert config.noise == NoiseConfig(position=0.01, seed=9)
    assert config.failures == (RotorFailure(3, 2.0), RotorFailure(1, 4.5))
    assert config.initial_position == (1.0, 2.0, 0.0) and config.initial_yaw == 0.5


@pytest.mark.parametrize(
    "key, value",
    [
        ("simulation.dt", float("nan")),
        ("simulation.dt", 0.0),
        ("simulation.dt", -0.001),
        ("simulation.drag", -1.0),
        ("simulation.wind", [0.0, float("nan"), 0.0]),
        ("simulation.wind", [1.0, 2.0]),
        ("simulation.gust.std", [-1.0, 0.0, 0.0]),
        ("simulation.gust.time_constant", 0.0),
        ("simulation.gust.seed", -1),
        ("simulation.gust.seed", 1.5),
        ("simulation.noise.position", -0.1),
        ("simulation.noise.attitude", float("inf")),
        ("simulation.noise.seed", "x"),
        ("simulation.ground.enabled", "yes"),
        ("simulation.ground.height", float("nan")),
        ("simulation.failure_rotors", [1.5]),
        ("simulation.failure_rotors", [-1]),
        ("simulation.failure_times", [-2.0]),
        ("simulation.external_torque", "abc"),
        ("simulation.initial_yaw", float("nan")),
    ],
)
def test_bad_params_name_the_key(key, value):
    params = dict(default_simulation_params())
    params[key] = value
    if key == "simulation.failure_times":
        params["simulation.failure_rotors"] = [1]
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        simulation_config_from_params(params)


def test_failure_lists_must_be_parallel():
    with pytest.raises(ValueError, match="failure_times"):
        simulation_config_from_params({"simulation.failure_rotors": [1, 2], "simulation.failure_times": [1.0]})

"""control.py: eq. 53 position law, eq. 55/58/59 attitude law, eq. 64 Lyapunov, eq. 71, gains."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hexrotor_bringup.analysis.metrics import fit_second_order, second_order_from_peak, step_metrics
from hexrotor_control.control.laws import (
    AttitudeController,
    AttitudeGains,
    AttitudeReference,
    PositionController,
    PositionGains,
    PositionReference,
    mismatch_quaternion,
)
from hexrotor_control.control.parameters import attitude_gains_from_params, position_gains_from_params, validate_gain
from hexrotor_control.control.slew import AttitudeSlew, SlewLimits, slew_limits_from_params
from hexrotor_control.model import frames, geometry
from hexrotor_control.model.state import VehicleState
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation
from support import (
    attitude_lyapunov,
    body_rates_from_quaternion,
    control_params,
    quaternion_rate,
    quaternion_second_rate,
    reference_from_quaternion_trajectory,
    unit_quaternions,
)

SETTINGS = settings(deadline=None, derandomize=True, max_examples=40)
MASS, G = 5.006, 9.81
J = np.array([[0.2, 0.05, 0.05], [0.05, 0.2, 0.05], [0.05, 0.05, 0.2]])  # Sec. VIII


small_vectors = st.tuples(*[st.floats(-2.0, 2.0, allow_nan=False)] * 3).map(np.array)


# ---------------------------------------------------------------- position
def simulate_point_mass(controller: PositionController, reference_fn, x0: np.ndarray, t_end: float, plant_mass: float = MASS, t_eval=None):
    """m r'' = f0 + m g (eq. 52 in ENU), f0 from the controller."""

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        state = VehicleState(position=x[:3], velocity=x[3:])
        force = controller.update(t, state, reference_fn(t)).force
        return np.concatenate([x[3:], force / plant_mass + frames.gravity_enu(G)])

    return solve_ivp(rhs, (0.0, t_end), x0, t_eval=t_eval, rtol=1e-10, atol=1e-12, max_step=0.01)


def test_eq53_hover_force_is_weight() -> None:
    ctrl = PositionController(MASS, G)
    force = ctrl.update(0.0, VehicleState(), PositionReference()).force
    np.testing.assert_allclose(force, [0.0, 0.0, MASS * G])  # ENU: lift up


def test_eq53_closes_to_eq54_step() -> None:
    """Step of 1 m in x, -1.7 m in y (Sec. VIII.B): each axis is eq. 54, zeta = 0.7, wn = c."""
    ctrl = PositionController(MASS, G)
    target = np.array([1.0, -1.7, 0.0])
    t = np.linspace(0.0, 20.0, 4001)
    sol = simulate_point_mass(ctrl, lambda _t: PositionReference(position=target), np.zeros(6), 20.0, t_eval=t)
    xi, c = 0.7, 2 * math.pi * 0.2
    wd = c * math.sqrt(1 - xi * xi)
    analytic = 1.0 - np.exp(-xi * c * t) * (np.cos(wd * t) + xi / math.sqrt(1 - xi * xi) * np.sin(wd * t))
    for axis in (0, 1):
        np.testing.assert_allclose(sol.y[axis] / target[axis], analytic, atol=1e-7)
        fit = fit_second_order(t, sol.y[axis], 0.0, target[axis], extra_pole=False)
        assert abs(fit.damping_ratio - 0.7) < 1e-4
        assert abs(fit.natural_frequency / c - 1.0) < 1e-4
    np.testing.assert_allclose(sol.y[2], 0.0, atol=1e-9)
    metrics = step_metrics(t, sol.y[0], 0.0, 1.0)
    assert abs(metrics.overshoot - math.exp(-math.pi * xi / math.sqrt(1 - xi * xi))) < 1e-4


def test_eq53_acceleration_feedforward_tracks_exactly() -> None:
    """With r''_d in eq. 53, a trajectory started on the reference is followed exactly (eq. 54)."""
    ctrl = PositionController(MASS, G)

    def ref(t: float) -> PositionReference:
        w = 0.8
        return PositionReference(
            position=np.array([np.sin(w * t), np.cos(w * t), 0.2 * t * t]),
            velocity=np.array([w * np.cos(w * t), -w * np.sin(w * t), 0.4 * t]),
            acceleration=np.array([-w * w * np.sin(w * t), -w * w * np.cos(w * t), 0.4]),
        )

    r0 = ref(0.0)
    sol = simulate_point_mass(ctrl, ref, np.concatenate([r0.position, r0.velocity]), 10.0)
    final = ref(sol.t[-1])
    np.testing.assert_allclose(sol.y[:3, -1], final.position, atol=1e-6)
    # without the acceleration feed-forward the same trajectory leaves a tracking error
    ctrl_no_ff = PositionController(MASS, G)
    no_ff = simulate_point_mass(
        ctrl_no_ff, lambda t: PositionReference(ref(t).position, ref(t).velocity), np.concatenate([r0.position, r0.velocity]), 10.0
    )
    assert np.linalg.norm(no_ff.y[:3, -1] - final.position) > 0.05


def test_integral_term_removes_mass_mismatch_offset() -> None:
    heavier = 1.1 * MASS  # model error: the controller under-estimates the weight
    no_integral = PositionController(MASS, G)
    sol = simulate_point_mass(no_integral, lambda _t: PositionReference(), np.zeros(6), 30.0, plant_mass=heavier)
    offset = sol.y[2, -1]
    assert offset == pytest.approx(-0.1 * G / (2 * math.pi * 0.2) ** 2, rel=1e-3)  # m c^2 e = (m - M) g

    # fixed step with the integral (the controller integrates between update() calls)
    gains = PositionGains(integral_gain=0.5, integral_limit=3.0)
    ctrl = PositionController(MASS, G, gains)
    x, dt = np.zeros(6), 0.002
    for k in range(int(60.0 / dt)):
        force = ctrl.update(k * dt, VehicleState(position=x[:3], velocity=x[3:]), PositionReference()).force
        acc = force / heavier + frames.gravity_enu(G)
        x = np.concatenate([x[:3] + x[3:] * dt + 0.5 * acc * dt * dt, x[3:] + acc * dt])
    assert abs(x[2]) < 1e-3 * abs(offset)


def test_integral_anti_windup_clamp() -> None:
    gains = PositionGains(integral_gain=2.0, integral_limit=1.0)
    ctrl = PositionController(MASS, G, gains)
    far = VehicleState(position=np.array([10.0, 0.0, 0.0]))
    for k in range(1000):
        cmd = ctrl.update(0.01 * k, far, PositionReference())
    assert ctrl.integral[0] == pytest.approx(1.0 / 2.0)  # |k_i I| <= limit
    assert cmd.integral_force[0] == pytest.approx(-MASS * 1.0)
    ctrl.reset()
    assert ctrl.integral[0] == 0.0
    near = VehicleState(position=np.array([1.0, 0.0, 0.0]))
    ctrl.update(0.1, near, PositionReference())
    ctrl.update(0.2, near, PositionReference())
    assert ctrl.integral[0] == pytest.approx(0.1)  # integrates again after a reset
    ctrl.update(2.0, near, PositionReference())  # a 1.8 s gap is not integrated
    assert ctrl.integral[0] == pytest.approx(0.1)


def test_integral_off_by_default() -> None:
    ctrl = PositionController(MASS, G)
    for k in range(100):
        cmd = ctrl.update(0.01 * k, VehicleState(position=np.ones(3)), PositionReference())
    np.testing.assert_array_equal(ctrl.integral, 0.0)
    np.testing.assert_array_equal(cmd.integral_force, 0.0)


def test_position_rejects_nan() -> None:
    ctrl = PositionController(MASS, G)
    with pytest.raises(ValueError, match="state.position"):
        ctrl.update(0.0, VehicleState(position=np.array([np.nan, 0.0, 0.0])), PositionReference())
    with pytest.raises(ValueError):
        PositionController(0.0, G)


# ---------------------------------------------------------------- attitude
def simulate_rigid_body(controller: AttitudeController, reference_fn, q0: np.ndarray, w0: np.ndarray, t_end: float, t_eval=None, lag: float = 0.0):
    """Euler eq. 48 with Coriolis, q' = 1/2 q o (0, w) (eq. 71); optional first-order torque lag.

    State: q (4), w (3), applied torque (3, used with ``lag``), int |w - w_d|^2 dt (1).
    """

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q = x[:4] / np.linalg.norm(x[:4])
        w = x[4:7]
        command = controller.update(t, VehicleState(attitude=q, angular_velocity=w), reference_fn(t)).torque
        torque = x[7:10] if lag > 0.0 else command
        dw = np.linalg.solve(J, torque - np.cross(w, J @ w))  # eq. 48
        dtorque = (command - x[7:10]) / lag if lag > 0.0 else np.zeros(3)
        rate_error = w - reference_fn(t).angular_velocity
        return np.concatenate([quaternion_rate(q, w), dw, dtorque, [rate_error @ rate_error]])

    x0 = np.concatenate([q0, w0, np.zeros(3), [0.0]])  # lagged torque starts at 0 (at rest before t = 0)
    return solve_ivp(rhs, (0.0, t_end), x0, t_eval=t_eval, rtol=1e-10, atol=1e-12, max_step=0.02)


def attitude_error(q: np.ndarray, q_d: np.ndarray) -> float:
    return float((Rotation.from_quat(q).inv() * Rotation.from_quat(q_d)).magnitude())


def test_eq55_rate_loop_is_first_order_eq56() -> None:
    """With e = 0 and a constant rate reference, w' = d (w_ref - w) exactly (eq. 56), despite J's products."""
    ctrl = AttitudeController(J, AttitudeGains(attitude_gain=0.0))
    w_d = np.array([0.3, -0.2, 0.5])
    ref = AttitudeReference(angular_velocity=w_d)
    state = VehicleState(angular_velocity=np.array([1.0, 0.5, -0.7]))
    torque = ctrl.update(0.0, state, ref).torque
    w = state.angular_velocity
    w_dot = np.linalg.solve(J, torque - np.cross(w, J @ w))
    np.testing.assert_allclose(w_dot, 2 * math.pi * 0.2 * (w_d - w), atol=1e-12)


def test_attitude_converges_from_large_error() -> None:
    ctrl = AttitudeController(J)
    q_d = geometry.level_attitude(0.5)
    q0 = (Rotation.from_rotvec([2.0, -1.5, 1.0]) * Rotation.from_quat(q_d)).as_quat()  # ~151 deg
    assert attitude_error(q0, q_d) > math.radians(140)
    sol = simulate_rigid_body(ctrl, lambda _t: AttitudeReference(attitude=q_d), q0, np.array([0.5, -0.5, 0.3]), 30.0)
    q_end = sol.y[:4, -1] / np.linalg.norm(sol.y[:4, -1])
    assert attitude_error(q_end, q_d) < 1e-4
    assert np.linalg.norm(sol.y[4:7, -1]) < 1e-4


@SETTINGS
@given(unit_quaternions(), unit_quaternions(), small_vectors)
def test_sign_of_desired_quaternion_does_not_matter(q: np.ndarray, q_d: np.ndarray, w: np.ndarray) -> None:
    if abs(float(q @ q_d)) < 1e-6:
        return  # a half-turn error: both directions are equally short
    ctrl = AttitudeController(J)
    state = VehicleState(attitude=q, angular_velocity=w)
    a = ctrl.update(0.0, state, AttitudeReference(attitude=q_d))
    b = ctrl.update(0.0, state, AttitudeReference(attitude=-q_d))
    c = ctrl.update(0.0, VehicleState(attitude=-q, angular_velocity=w), AttitudeReference(attitude=q_d))
    np.testing.assert_allclose(a.torque, b.torque, atol=1e-12)
    np.testing.assert_allclose(a.torque, c.torque, atol=1e-12)
    assert a.mismatch[3] >= 0.0


def test_shortest_rotation_is_chosen() -> None:
    """A 200 deg error about +z is corrected by turning -160 deg (about -z)."""
    q = np.array([0.0, 0.0, 0.0, 1.0])
    q_d = Rotation.from_rotvec([0.0, 0.0, math.radians(200)]).as_quat()
    for desired in (q_d, -q_d):
        cmd = AttitudeController(J).update(0.0, VehicleState(attitude=q), AttitudeReference(attitude=desired))
        assert cmd.rate_reference[2] < 0.0
        assert cmd.mismatch[3] >= 0.0
        np.testing.assert_allclose(cmd.rate_reference, 2 * math.pi * math.sin(math.radians(-80)) * np.array([0, 0, 1.0]), atol=1e-12)


def test_eq59_body_mismatch_equals_rotated_eq57_world_error() -> None:
    """[q_m]_123 = R^T [q_e]_123 (eq. 60-62): Fig. 11 equals Fig. 10."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, q_d = Rotation.random(random_state=rng).as_quat(), Rotation.random(random_state=rng).as_quat()
        q_e = frames.quat_multiply(q_d, frames.quat_conjugate(q))  # eq. 57 (world)
        q_m = frames.quat_multiply(frames.quat_conjugate(q), q_d)  # eq. 59 (body)
        np.testing.assert_allclose(q_m[:3], Rotation.from_quat(q).inv().apply(q_e[:3]), atol=1e-12)
        assert math.isclose(q_m[3], q_e[3], abs_tol=1e-12)
        np.testing.assert_allclose(mismatch_quaternion(q, q_d), frames.canonical_quaternion(q_m))


def lyapunov_along(sol, ctrl: AttitudeController, reference_fn) -> np.ndarray:
    values = []
    for k, t in enumerate(sol.t):
        q = sol.y[:4, k] / np.linalg.norm(sol.y[:4, k])
        values.append(attitude_lyapunov(VehicleState(attitude=q, angular_velocity=sol.y[4:7, k]), reference_fn(t), ctrl.gains))
    return np.array(values)


def test_lyapunov_eq64_non_increasing_with_constant_reference() -> None:
    ctrl = AttitudeController(J)
    q_d = geometry.level_attitude(0.0)
    ref = lambda _t: AttitudeReference(attitude=q_d)  # noqa: E731  (w_d = 0)
    q0 = (Rotation.from_rotvec([1.2, 0.4, -0.9]) * Rotation.from_quat(q_d)).as_quat()
    t = np.linspace(0.0, 15.0, 1501)
    sol = simulate_rigid_body(ctrl, ref, q0, np.array([0.8, -0.6, 0.4]), 15.0, t_eval=t)
    v = lyapunov_along(sol, ctrl, ref)
    assert np.all(np.diff(v) <= 1e-9)
    assert v[-1] < 1e-3 * v[0]
    # eq. 63-70: V' = -|w - w_d|^2 exactly
    np.testing.assert_allclose(v[0] - v, sol.y[10], atol=1e-7)


def test_lyapunov_eq64_with_moving_reference() -> None:
    """The eq. 58 feed-forward keeps V' = -|w - w_d|^2 <= 0 also for a time-varying q_d."""
    ctrl = AttitudeController(J)
    slew = AttitudeSlew(SlewLimits(max_rate=0.8, max_acceleration=0.6))
    q_start = geometry.level_attitude(0.0)
    slew.reset(0.0, q_start)
    slew.set_target(0.0, (Rotation.from_quat(q_start) * Rotation.from_euler("XYZ", [math.pi / 8, 0, math.pi / 4])).as_quat())
    q0 = (Rotation.from_rotvec([0.3, -0.2, 0.1]) * Rotation.from_quat(q_start)).as_quat()
    t = np.linspace(0.0, 8.0, 801)
    sol = simulate_rigid_body(ctrl, slew.sample, q0, np.zeros(3), 8.0, t_eval=t)
    v = lyapunov_along(sol, ctrl, slew.sample)
    assert np.all(np.diff(v) <= 1e-9)
    np.testing.assert_allclose(v[0] - v, sol.y[10], atol=1e-7)


def test_attitude_feedforward_tracks_slew() -> None:
    """Started on a slew, the loop follows it with w_d, w'_d feed-forward; without, it lags."""
    q_start = geometry.level_attitude(0.0)
    target = (Rotation.from_quat(q_start) * Rotation.from_euler("XYZ", [math.pi / 8, 0, math.pi / 4])).as_quat()
    slew = AttitudeSlew()
    slew.reset(0.0, q_start)
    slew.set_target(0.0, target)
    t = np.linspace(0.0, 6.0, 601)
    ctrl = AttitudeController(J)
    ff = simulate_rigid_body(ctrl, slew.sample, q_start, np.zeros(3), 6.0, t_eval=t)
    no_ff = simulate_rigid_body(ctrl, lambda s: AttitudeReference(attitude=slew.sample(s).attitude), q_start, np.zeros(3), 6.0, t_eval=t)
    ff_err = max(attitude_error(ff.y[:4, k] / np.linalg.norm(ff.y[:4, k]), slew.sample(s).attitude) for k, s in enumerate(t))
    no_ff_err = max(attitude_error(no_ff.y[:4, k] / np.linalg.norm(no_ff.y[:4, k]), slew.sample(s).attitude) for k, s in enumerate(t))
    assert ff_err < 1e-5  # exact model: exact tracking
    assert no_ff_err > 0.05
    # with the 0.1 s motor lag the error stays small (the step of Sec. VIII.C overshoots ~24 deg)
    lagged = simulate_rigid_body(ctrl, slew.sample, q_start, np.zeros(3), 15.0, t_eval=np.linspace(0, 15, 1501), lag=0.1)
    lag_err = [attitude_error(lagged.y[:4, k] / np.linalg.norm(lagged.y[:4, k]), slew.sample(s).attitude) for k, s in enumerate(lagged.t)]
    assert max(lag_err) < math.radians(2.5)
    assert lag_err[-1] < 5e-4


def test_step_without_slew_overshoots_about_48_percent_with_lag() -> None:
    """Sec. VIII.C step fed straight to eq. 58 with the motor lag: ~48 % overshoot (docs/paper-notes.md, Sec. VIII.C)."""
    q_start = geometry.level_attitude(0.0)
    step = Rotation.from_euler("XYZ", [math.pi / 8, 0, math.pi / 4])
    target = (Rotation.from_quat(q_start) * step).as_quat()
    t = np.linspace(0.0, 20.0, 2001)
    sol = simulate_rigid_body(AttitudeController(J), lambda _t: AttitudeReference(attitude=target), q_start, np.zeros(3), 20.0, t_eval=t, lag=0.1)
    rotvec = step.as_rotvec()
    angle = np.linalg.norm(rotvec)
    progress = [(Rotation.from_quat(q_start).inv() * Rotation.from_quat(sol.y[:4, k])).as_rotvec() @ rotvec / angle**2 for k in range(t.size)]
    overshoot = max(progress) - 1.0
    assert 0.44 < overshoot < 0.50


def test_yaw_channel_classical_reading_is_0_235_1_90_not_the_papers_0_25_1_85() -> None:
    """Sec. VIII.C reports zeta 0.25, omega_n 1.85. Overshoot + peak time of the yaw (pi/4) channel of the
    full nonlinear step with the 0.1 s lag read 0.235 / 1.90 (closer to the paper than the dominant pair,
    0.217 / 2.08, but not equal to it: docs/paper-notes.md)."""
    q_start = geometry.level_attitude(0.0)
    euler = [math.pi / 8, 0.0, math.pi / 4]
    target = (Rotation.from_quat(q_start) * Rotation.from_euler("XYZ", euler)).as_quat()
    t = np.linspace(0.0, 20.0, 4001)
    sol = simulate_rigid_body(AttitudeController(J), lambda _t: AttitudeReference(attitude=target), q_start, np.zeros(3), 20.0, t_eval=t, lag=0.1)
    relative = Rotation.from_quat(q_start).inv() * Rotation.from_quat(sol.y[:4].T)
    yaw = relative.as_euler("XYZ")[:, 2]
    m = step_metrics(t, yaw, 0.0, euler[2])
    zeta, wn = second_order_from_peak(m.overshoot, m.peak_time)
    assert 0.23 < zeta < 0.24 and 1.88 < wn < 1.92
    assert abs(zeta - 0.25) > 0.01 and abs(wn - 1.85) > 0.03  # the paper's figures are not reproduced
    fit = fit_second_order(t, yaw, 0.0, euler[2])
    assert abs(fit.damping_ratio - 0.217) < 0.01 and abs(fit.natural_frequency - 2.08) < 0.03


# ---------------------------------------------------------------- eq. 71
@SETTINGS
@given(unit_quaternions(), small_vectors, small_vectors)
def test_eq71_round_trip(q: np.ndarray, w: np.ndarray, w_dot: np.ndarray) -> None:
    q_dot = quaternion_rate(q, w)
    q_ddot = quaternion_second_rate(q, w, w_dot)
    w2, w_dot2 = body_rates_from_quaternion(q, q_dot, q_ddot)
    np.testing.assert_allclose(w2, w, atol=1e-12)
    np.testing.assert_allclose(w_dot2, w_dot, atol=1e-12)
    assert abs(float(q @ q_dot)) < 1e-12  # unit norm preserved


def test_eq71_on_analytic_quaternion_trajectory() -> None:
    """q(t) = Rz(t^2/2) Rx(sin t): finite differences of q through Sec. VII give the body rates."""

    def q_of(t: float) -> np.ndarray:
        return (Rotation.from_rotvec([0, 0, 0.5 * t * t]) * Rotation.from_rotvec([np.sin(t), 0, 0])).as_quat()

    t, h = 0.7, 1e-4
    q, qp, qm = q_of(t), q_of(t + h), q_of(t - h)
    qp, qm = (qp if qp @ q > 0 else -qp), (qm if qm @ q > 0 else -qm)
    ref = reference_from_quaternion_trajectory(q, (qp - qm) / (2 * h), (qp - 2 * q + qm) / h**2)
    # analytic: w_body = Rx(-sin t) (0, 0, t) + (cos t, 0, 0)
    rx = Rotation.from_rotvec([np.sin(t), 0, 0])
    w = rx.inv().apply([0, 0, t]) + np.array([np.cos(t), 0, 0])
    np.testing.assert_allclose(ref.angular_velocity, w, atol=1e-7)
    wp = Rotation.from_rotvec([np.sin(t + h), 0, 0]).inv().apply([0, 0, t + h]) + np.array([np.cos(t + h), 0, 0])
    wm = Rotation.from_rotvec([np.sin(t - h), 0, 0]).inv().apply([0, 0, t - h]) + np.array([np.cos(t - h), 0, 0])
    np.testing.assert_allclose(ref.angular_acceleration, (wp - wm) / (2 * h), atol=1e-5)


def test_eq71_paper_scalar_first_input() -> None:
    """A paper (w,x,y,z) quaternion trajectory converts with frames, then eq. 71 as usual."""
    q_paper = np.array([np.cos(0.2), np.sin(0.2), 0.0, 0.0])  # 0.4 rad about body x
    q_dot_paper = np.array([-np.sin(0.2), np.cos(0.2), 0.0, 0.0]) * 0.5  # rate 1 rad/s about x
    w, _ = body_rates_from_quaternion(frames.scalar_first_to_xyzw(q_paper), frames.scalar_first_to_xyzw(q_dot_paper))
    np.testing.assert_allclose(w, [1.0, 0.0, 0.0], atol=1e-12)


# ---------------------------------------------------------------- gains
def test_shipped_config_has_table3_defaults() -> None:
    pos = control_params("position_controller")
    att = control_params("attitude_controller")
    pg, ag, sl = position_gains_from_params(pos), attitude_gains_from_params(att), slew_limits_from_params(att)
    assert pg == PositionGains()
    assert pg.damping_ratio == 0.7 and pg.natural_frequency == pytest.approx(2 * math.pi * 0.2)
    assert ag.rate_gain == pytest.approx(2 * math.pi * 0.2) and ag.attitude_gain == pytest.approx(2 * math.pi)
    assert pg.integral_gain == 0.0
    assert sl == SlewLimits(max_rate=0.5, max_acceleration=0.5)
    assert "control_rate" not in pos and "control_rate" not in att  # the controllers run per odometry sample


@pytest.mark.parametrize(
    "name,value",
    [
        ("damping_ratio", -0.1),
        ("natural_frequency", 0.0),
        ("natural_frequency", float("nan")),
        ("integral_gain", -1.0),
        ("integral_limit", float("inf")),
        ("rate_gain", 0.0),
        ("rate_gain", [1.0, -1.0, 1.0]),
        ("rate_gain", [1.0, 1.0]),
        ("attitude_gain", -2.0),
        ("attitude_gain", "fast"),
        ("slew.max_rate", -0.5),
        ("damping_ratio", True),
    ],
)
def test_bad_gains_rejected_naming_the_parameter(name: str, value: object) -> None:
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        validate_gain(name, value)
    loader = {
        "damping_ratio": position_gains_from_params,
        "natural_frequency": position_gains_from_params,
        "integral_gain": position_gains_from_params,
        "integral_limit": position_gains_from_params,
        "rate_gain": attitude_gains_from_params,
        "attitude_gain": attitude_gains_from_params,
    }.get(name, slew_limits_from_params)
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        loader({name: value})


def test_unknown_parameter_rejected() -> None:
    with pytest.raises(ValueError, match="unknown"):
        validate_gain("xi", 0.7)


def test_vector_gains() -> None:
    gains = attitude_gains_from_params({"rate_gain": [1.0, 2.0, 3.0], "attitude_gain": [4, 5, 6]})
    np.testing.assert_allclose(gains.rate_gain, [1.0, 2.0, 3.0])
    ctrl = AttitudeController(J, gains)
    w_d_dot = np.array([0.3, 0.3, 0.3])
    cmd = ctrl.update(0.0, VehicleState(), AttitudeReference(angular_acceleration=w_d_dot))
    np.testing.assert_allclose(cmd.rate_reference, w_d_dot / np.array([1.0, 2.0, 3.0]))  # eq. 58 per axis
    np.testing.assert_allclose(cmd.torque, J @ w_d_dot)  # w' = D (w_ref - w) = w'_d


def test_live_update_keeps_other_gains() -> None:
    base = PositionGains(damping_ratio=0.9)
    updated = position_gains_from_params({"natural_frequency": 2.0}, base=base)
    assert updated.damping_ratio == 0.9 and updated.natural_frequency == 2.0

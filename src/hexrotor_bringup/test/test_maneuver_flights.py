"""The shipped maneuvers that fly trajectories, and the rotor failure, flown in process (no ROS).

The compiled plan goes through what the controller nodes run, in order, per odometry sample: a
SetpointTracker each (the attitude controller's with the hover-attitude filter it builds from
``attitude_margin``), the attitude shaper, the eq. 53 law within the flight envelope, the eq. 55/58/59
law, eq. 43's demand and the allocator. (The nodes also clamp trajectory points into the fence and
scale body rates above ``envelope.max_attitude_rate``: the plans are checked not to need either.)
The rotor failure flies through the allocator's supervisor (hexrotor_sim.supervised_loop).
"""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from hexrotor_bringup.analysis.scenarios import attitude_error_angle
from hexrotor_bringup.maneuvers import compile_maneuver, load_maneuver, maneuver_path, node_parameter
from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.allocation.demand import body_wrench_demand, up_direction
from hexrotor_control.allocation.hover_attitudes import HoverEnvelope
from hexrotor_control.control.envelope import envelope_from_params
from hexrotor_control.control.laws import AttitudeController, PositionController
from hexrotor_control.control.parameters import attitude_gains_from_params, position_gains_from_params
from hexrotor_control.control.setpoints import AttitudeShaper, SetpointTracker
from hexrotor_control.control.slew import slew_limits_from_params
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude, reference_plane_normal
from hexrotor_control.model.params import airframe_path, config_dir, read_params_file
from hexrotor_sim.closed_loop import Setpoint
from hexrotor_sim.dynamics import Simulator
from hexrotor_sim.sim_config import default_simulation_params, hover_state, simulation_config_from_params
from hexrotor_sim.supervised_loop import fly_supervised, outcome

CONTROL_RATE = 200.0  # Hz, config/simulation.yaml control_rate


def node_params(maneuver, node: str) -> dict:
    """What a controller node starts with: envelope.yaml, control.yaml, the maneuver's parameters."""
    params = read_params_file(config_dir() / "envelope.yaml", node)
    params.update(read_params_file(config_dir() / "control.yaml", node))
    params.update({name: value for n, name, value in maneuver.parameters if n == node})
    return params


def fly_plan_in_process(name: str) -> dict:
    maneuver = load_maneuver(maneuver_path(name))
    airframe = load_airframe(airframe_path(maneuver.airframe))
    plan = compile_maneuver(maneuver, airframe)
    position_params, attitude_params = node_params(maneuver, "position_controller"), node_params(maneuver,
                                                                                                 "attitude_controller")
    tau = airframe.motor_time_constant
    envelope = envelope_from_params(position_params, airframe)
    points = plan.trajectory_points
    assert all(np.all(p.position >= envelope.fence_min) and np.all(p.position <= envelope.fence_max) for p in points)
    assert all(np.linalg.norm(p.body_rate) <= envelope.max_attitude_rate for p in points)
    position_law = PositionController.from_airframe(
        airframe, position_gains_from_params(position_params, motor_time_constant=tau), envelope)
    attitude_law = AttitudeController.from_airframe(
        airframe, attitude_gains_from_params(attitude_params, motor_time_constant=tau))
    shaper = AttitudeShaper(attitude_params["reference.mode"], slew_limits_from_params(attitude_params))
    hover, margin = HoverEnvelope(airframe), float(attitude_params["attitude_margin"])
    normal = reference_plane_normal(airframe)
    position_tracker = SetpointTracker(normal)
    attitude_tracker = SetpointTracker(normal, attitude_filter=lambda q: hover.nearest(q, margin))
    for tracker in (position_tracker, attitude_tracker):  # delivered before the simulator starts
        tracker.set_pose(*plan.initial_pose)
        tracker.set_trajectory(list(points), plan.trajectory_header_ns, 0)
    allocator = Allocator(airframe)
    method = node_parameter(maneuver, "allocator", "allocation.method")
    start = np.array(maneuver.start.position, dtype=float)
    simulator = Simulator(airframe, None, hover_state(airframe, start,
                                                      level_attitude(np.radians(maneuver.start.yaw_deg), airframe)))
    period_ns = round(1e9 / CONTROL_RATE)
    rows: dict[str, list] = {"time_ns": [], "position": [], "attitude": [], "feasible": [], "saturated": []}
    steps = round(maneuver.duration * CONTROL_RATE)
    for k in range(steps + 1):
        stamp = k * period_ns
        state = simulator.measure().vehicle_state()
        for tracker in (position_tracker, attitude_tracker):
            tracker.odometry(stamp, state)
        t = stamp * 1e-9
        force = position_law.update(t, state, position_tracker.sample(stamp).position).force
        torque = attitude_law.update(t, state, shaper.sample(t, state, attitude_tracker.sample(stamp))).torque
        result = allocator.allocate(body_wrench_demand(state.attitude, force, torque),
                                    up=up_direction("weight", state.attitude), method=method)
        for key, value in (("time_ns", stamp), ("position", state.position.copy()), ("attitude", state.attitude.copy()),
                           ("feasible", result.feasible), ("saturated", bool(np.any(result.saturated)))):
            rows[key].append(value)
        if k < steps:
            simulator.advance(result.commands, 1.0 / CONTROL_RATE)
    trace = {key: np.asarray(value) for key, value in rows.items()}
    reference = plan.references(trace["time_ns"])
    trace["position_error"] = np.linalg.norm(trace["position"] - reference["position"], axis=1)
    trace["attitude_error_deg"] = np.degrees(attitude_error_angle(trace["attitude"], reference["attitude"]))
    trace["replacements"] = attitude_tracker.replacements
    trace["criteria"] = {c.metric: c for c in maneuver.criteria}
    return trace


@pytest.mark.parametrize("name, position_error, attitude_error", [
    ("figure_eight", 0.20, 0.01),  # measured 0.165 m (against the held sample), 0.000 deg
    ("hover_tilted", 0.15, 1.0),  # measured 0.118 m, 0.65 deg (the 25 deg roll through the motor lag)
])
def test_a_trajectory_maneuver_is_flown_within_its_criteria_without_saturating(
        name: str, position_error: float, attitude_error: float) -> None:
    trace = fly_plan_in_process(name)
    position, attitude = trace["position_error"], trace["attitude_error_deg"]
    print(f"{name}: position error max {position.max():.4f} m, final {position[-1]:.4f} m; attitude error max "
          f"{attitude.max():.3f} deg, final {attitude[-1]:.4f} deg")
    assert trace["replacements"] == 0  # every attitude hoverable with the margin: none replaced
    assert trace["feasible"].all() and not trace["saturated"].any()  # no rotor ever at a limit
    assert position.max() < position_error and attitude.max() < attitude_error
    criteria = trace["criteria"]
    for metric, value in (("position_error.max", position.max()), ("position_error.final", position[-1]),
                          ("attitude_error_deg.max", attitude.max()), ("attitude_error_deg.final", attitude[-1])):
        if metric in criteria:
            assert criteria[metric].check(value), (metric, value, criteria[metric])


def test_rotor_failure_is_held_on_the_thrust_axis_and_landed_within_the_maneuver() -> None:
    maneuver = load_maneuver(maneuver_path("rotor_failure"))
    airframe = load_airframe(airframe_path(maneuver.airframe))
    plan = compile_maneuver(maneuver, airframe)
    params = default_simulation_params()
    for item in plan.startup_parameters:
        node, rest = item.split(":", 1)
        key, value = rest.split(":=", 1)
        if node == "simulator" and key in params:
            params[key] = yaml.safe_load(value)
    config = simulation_config_from_params(params)
    start = np.asarray(config.initial_position, dtype=float)
    trace = fly_supervised(airframe, Setpoint(0.0, *plan.initial_pose), maneuver.duration, sim_config=config,
                           initial=hover_state(airframe, start, level_attitude(config.initial_yaw, airframe)))
    fault = maneuver.faults[0].t
    result = outcome(trace, fault)
    states = [(t, target) for t, _, target, _ in trace.transitions]
    landed_at = next(t for t, target in states if target == "landed")
    failsafe_from = next(t for t, target in states if target == "hold")
    print(f"rotor_failure: detected after {result.first_failsafe:.3f} s, landed at {landed_at:.2f} s, touchdown "
          f"{result.touchdown_speed:.2f} m/s, altitude lost {result.altitude_loss:.2f} m, "
          f"excursion {result.excursion:.2f} m")
    assert [target for _, target in states] == ["nominal", "hold", "land", "landed"]
    assert result.first_failsafe < 0.15 and result.touchdown_speed <= 1.0
    assert landed_at < maneuver.duration - 5.0  # on the ground with room to spare
    assert trace.position[-1][2] < 1e-3
    failsafe_seconds = maneuver.duration - failsafe_from
    assert {c.metric: c for c in maneuver.criteria}["failsafe.seconds"].check(failsafe_seconds)

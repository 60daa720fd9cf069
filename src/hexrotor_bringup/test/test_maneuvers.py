"""Maneuver files: the schema and its errors, attitude specs, trajectories, and the compiled plans.

No ROS runtime: files are read, validated and compiled into setpoints and parameters; the flights
themselves are in test_maneuver_flights.py.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP, attitude_step_target
from hexrotor_bringup.maneuvers import (
    ManeuverError,
    compile_maneuver,
    list_maneuvers,
    load_maneuver,
    maneuver_path,
    maneuvers_dir,
    node_parameter,
    trajectory_point_limit,
)
from hexrotor_bringup.maneuvers.attitudes import resolve_attitude
from hexrotor_bringup.maneuvers.plan import MAX_TRAJECTORY_POINTS_DEFAULT
from hexrotor_bringup.maneuvers.schema import FromLevel, Level, QuaternionAttitude, Tilted, parse_maneuver
from hexrotor_bringup.maneuvers.trajectories import (
    FigureEightSegment,
    MinimumJerkSegment,
    PolynomialSegment,
    minimum_jerk,
)
from hexrotor_control.allocation.hover_attitudes import HoverEnvelope, tilt_from_level
from hexrotor_control.control.envelope import envelope_from_params
from hexrotor_control.control.setpoints import SetpointTracker
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude, reference_plane_normal
from hexrotor_control.model.params import airframe_path, config_dir, read_params_file
from hexrotor_control.model.state import VehicleState
from hexrotor_sim.sim_config import default_simulation_params, simulation_config_from_params
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

SHIPPED = ["figure_eight", "hover_tilted", "paper_viii_b", "paper_viii_c", "paper_viii_c_clipped",
           "paper_viii_c_prioritized", "paper_viii_c_slew", "rotor_failure"]
PAPER = load_airframe(airframe_path("paper_hexrotor"))
VARIABLE = load_airframe(airframe_path("paper_hexrotor_variable_pitch"))
AIRFRAMES = {"paper_hexrotor": PAPER, "paper_hexrotor_variable_pitch": VARIABLE}


def compiled(name: str):
    maneuver = load_maneuver(maneuver_path(name))
    return maneuver, compile_maneuver(maneuver, AIRFRAMES[maneuver.airframe])


def startup_dict(items) -> dict[tuple[str, str], object]:
    """NODE:NAME:=VALUE items -> {(node, name): value as ROS 2 reads it (YAML)}."""
    result = {}
    for item in items:
        node, rest = item.split(":", 1)
        name, value = rest.split(":=", 1)
        result[(node, name)] = yaml.safe_load(value)
    return result


def figure_eight_document() -> dict:
    return yaml.safe_load(maneuver_path("figure_eight").read_text())


def parse(document: dict, source: str = "figure_eight.yaml"):
    return parse_maneuver(document, source, Path(source).stem)


# ---------------------------------------------------------------- the shipped files
def test_the_shipped_maneuvers_are_listed_found_and_commented() -> None:
    assert list_maneuvers() == SHIPPED
    for name in SHIPPED:
        path = maneuver_path(name)
        assert path == maneuvers_dir() / f"{name}.yaml"
        assert path.read_text().startswith("# "), f"{name}: the header comment says what it flies"
        maneuver, plan = compiled(name)
        assert maneuver.name == name and plan.duration == maneuver.duration and maneuver.criteria
        assert maneuver_path(str(path)) == path  # a path is taken as given
    with pytest.raises(ManeuverError, match="no maneuver named 'nope' in .* \\(shipped: figure_eight, hover_tilted"):
        maneuver_path("nope")
    with pytest.raises(ManeuverError, match="no_such.yaml: no such maneuver file"):
        maneuver_path("/tmp/no_such.yaml")


# The flights scripts/demo.py flies (FLIGHTS, through flight.Flight): the airframe, the pose published
# at t = 0 (START + step, the level or the Sec. VIII.C target attitude) and the NODE:NAME:=VALUE items.
STEP_PARAMS = ("attitude_controller:reference.mode:=step",)
DEMO_FLIGHTS = {
    "paper_viii_b": ("paper_hexrotor", TRANSLATION_STEP, False, STEP_PARAMS, 15.0),
    "paper_viii_c": ("paper_hexrotor_variable_pitch", np.zeros(3), True, STEP_PARAMS, 20.0),
    "paper_viii_c_clipped": ("paper_hexrotor", np.zeros(3), True,
                             (*STEP_PARAMS, "allocator:allocation.method:=exact"), 20.0),
    "paper_viii_c_prioritized": ("paper_hexrotor", np.zeros(3), True,
                                 (*STEP_PARAMS, "allocator:allocation.method:=auto"), 20.0),
    "paper_viii_c_slew": ("paper_hexrotor", np.zeros(3), True,
                          ("attitude_controller:reference.mode:=slew", "allocator:allocation.method:=auto"), 20.0),
}


@pytest.mark.parametrize("name", sorted(DEMO_FLIGHTS))
def test_the_paper_files_compile_to_the_demo_flights(name: str) -> None:
    airframe_name, step, attitude_step, params, duration = DEMO_FLIGHTS[name]
    maneuver, plan = compiled(name)
    airframe = AIRFRAMES[airframe_name]
    assert maneuver.airframe == airframe_name and maneuver.duration == duration
    position, attitude = plan.initial_pose
    assert position.tolist() == (START + step).tolist()
    target = attitude_step_target(airframe) if attitude_step else level_attitude(0.0, airframe)
    np.testing.assert_allclose(attitude, target, rtol=0, atol=1e-12)
    assert plan.trajectory_header_ns is None and plan.trajectory_points == () and plan.parameter_changes == ()
    demo = startup_dict([*params, f"simulator:duration:={duration}", "simulator:start_hovering:=true",
                         f"simulator:simulation.initial_position:=[{START[0]},{START[1]},{START[2]}]"])
    ours = startup_dict(plan.startup_parameters)
    # one more: the start yaw, which the demo leaves at the simulator's default
    assert ours.pop(("simulator", "simulation.initial_yaw")) == 0.0
    assert read_params_file(config_dir() / "simulation.yaml", "simulator")["simulation.initial_yaw"] == 0.0
    assert ours == demo
    assert all(isinstance(v, float) for (n, k), v in ours.items() if k in ("duration",))  # 15.0, not 15


@pytest.mark.parametrize("name", SHIPPED)
def test_no_attitude_of_a_shipped_maneuver_is_replaced_by_the_attitude_filter(name: str) -> None:
    """Every attitude the controllers receive can be hovered at with the margin the attitude
    controller starts with: none is replaced (the filter the node builds from attitude_margin)."""
    maneuver, plan = compiled(name)
    airframe = AIRFRAMES[maneuver.airframe]
    margin = float(node_parameter(maneuver, "attitude_controller", "attitude_margin"))
    assert margin == 0.05  # config/control.yaml
    attitudes = np.array([plan.initial_pose[1], *(p.attitude for p in plan.trajectory_points)])
    _, replaced = HoverEnvelope(airframe).nearest(attitudes, margin)
    assert not replaced.any()


def test_hover_tilted_holds_a_tilt_a_conventional_multirotor_cannot() -> None:
    maneuver, plan = compiled("hover_tilted")
    tilts = np.degrees(tilt_from_level(PAPER, np.array([p.attitude for p in plan.trajectory_points])))
    assert tilts.max() == pytest.approx(25.0, abs=1e-9)
    held = plan.references(np.arange(9, 16) * 1_000_000_000)
    assert np.degrees(tilt_from_level(PAPER, held["attitude"])) == pytest.approx(np.full(7, 25.0), abs=1e-9)
    assert np.abs(held["velocity"]).max() == 0.0 and held["position"].tolist() == [[2.0, 1.0, 5.0]] * 7
    # entered with a minimum-jerk attitude trajectory: body-rate feed-forward, zero at both ends
    rates = np.linalg.norm([p.body_rate for p in plan.trajectory_points], axis=1)
    assert rates.max() == pytest.approx(np.radians(25.0) * 1.875 / 4.0, rel=1e-3)  # peak of s' = 1.875
    assert HoverEnvelope(PAPER).margins(held["attitude"][0]) > 0.05


def test_figure_eight_is_within_the_flight_envelope_and_starts_and_ends_at_rest() -> None:
    maneuver, plan = compiled("figure_eight")
    envelope = envelope_from_params(read_params_file(config_dir() / "envelope.yaml", "position_controller"), PAPER)
    velocity = np.array([p.velocity for p in plan.trajectory_points])
    acceleration = np.array([p.acceleration for p in plan.trajectory_points])
    positions = np.array([p.position for p in plan.trajectory_points])
    horizontal_speed = np.linalg.norm(velocity[:, :2], axis=1)
    assert 2.0 < horizontal_speed.max() <= 0.8 * envelope.max_speed_horizontal
    assert np.linalg.norm(acceleration[:, :2], axis=1).max() <= 0.8 * envelope.max_acceleration_horizontal
    assert np.abs(velocity[:, 2]).max() == 0.0 and np.abs(acceleration[:, 2]).max() == 0.0
    assert np.all(positions >= envelope.fence_min) and np.all(positions <= envelope.fence_max)
    assert maneuver.duration <= 30.0
    first, last = plan.trajectory_points[0], plan.trajectory_points[-1]
    for point in (first, last):
        assert np.abs(point.velocity).max() < 1e-12 and np.abs(point.acceleration).max() < 1e-12
        np.testing.assert_allclose(point.position, maneuver.start.position, atol=1e-12)
    level = level_attitude(0.0, PAPER)
    assert all(np.array_equal(p.attitude, level) for p in plan.trajectory_points)
    assert np.ptp(positions[:, 0]) == pytest.approx(6.0, abs=1e-3)
    assert np.ptp(positions[:, 1]) == pytest.approx(3.0, abs=1e-3)


def test_rotor_failure_sets_the_simulator_failure_the_simulator_reads() -> None:
    maneuver, plan = compiled("rotor_failure")
    params = default_simulation_params()
    for (node, name), value in startup_dict(plan.startup_parameters).items():
        if node == "simulator" and name in params:
            params[name] = value
    config = simulation_config_from_params(params)
    assert [(f.rotor, f.time) for f in config.failures] == [(3, 8.0)]
    assert config.initial_position == (0.0, 0.0, 3.0) and maneuver.duration <= 40.0
    bad = yaml.safe_load(maneuver_path("rotor_failure").read_text())
    bad["faults"][0]["fail_rotor"] = 7
    with pytest.raises(ManeuverError, match=r"^rotor_failure.yaml: faults\[0\].fail_rotor: airframe 'paper_hexrotor' "
                                            r"has rotors 1..6, got 7$"):
        compile_maneuver(parse(bad, "rotor_failure.yaml"), PAPER)


# ---------------------------------------------------------------- validation
def _set(path: list, value):
    def change(document: dict) -> None:
        target = document
        for key in path[:-1]:
            target = target[key]
        if value is _DELETE:
            del target[path[-1]]
        elif isinstance(target, list) and path[-1] == len(target):
            target.append(value)
        else:
            target[path[-1]] = value
    return change


_DELETE = object()
EIGHT = ["setpoints", 1, "trajectory", "figure_eight"]


@pytest.mark.parametrize("change, message", [
    (_set([*EIGHT, "period"], -1), "setpoints[1].trajectory.figure_eight.period: must be a positive number, got -1"),
    (_set([*EIGHT, "periode"], 1), "setpoints[1].trajectory.figure_eight.periode: unknown key (allowed here: "
                                   "attitude, center, laps, period, ramp, size)"),
    (_set([*EIGHT, "laps"], 1.5), "setpoints[1].trajectory.figure_eight.laps: must be an integer >= 1, got 1.5"),
    (_set([*EIGHT, "ramp"], 25.0), "setpoints[1].trajectory.figure_eight.ramp: 25 s is longer than the laps at "
                                   "full speed take (laps x period = 20 s)"),
    (_set([*EIGHT, "size"], [6.0]),
     "setpoints[1].trajectory.figure_eight.size: must be a list of 2 numbers, got [6.0]"),
    (_set(["setpoints", 1, "trajectory"], {"spiral": {}}),
     "setpoints[1].trajectory.spiral: unknown key (one of: figure_eight, minimum_jerk, polynomial)"),
    (_set(["setpoints", 1, "trajectory"], {"minimum_jerk": {"duration": 1.0}}),
     "setpoints[1].trajectory.minimum_jerk: needs a position, an attitude or both (the target)"),
    (_set(["name"], "eight"), "name: must equal the file name without .yaml ('figure_eight'), got 'eight'"),
    (_set(["airframe"], "no_such_airframe"), "airframe: no airframe file"),
    (_set(["duration"], "27"), "duration: must be a positive number, got '27'"),
    (_set(["duration"], 20.0),
     "setpoints[1].trajectory: runs until 24 s, past the end of the maneuver (duration 20 s)"),
    (_set(["start", "position"], [0, 0]), "start.position: must be a list of 3 numbers, got [0, 0]"),
    (_set(["start", "heading"], 0), "start.heading: unknown key (allowed here: position, yaw_deg)"),
    (_set(["start"], _DELETE), "start: missing"),
    (_set(["colour"], "red"), "colour: unknown key (allowed here: airframe, criteria, description, duration, faults, "
                              "name, parameter_changes, parameters, sample_period, setpoints, start)"),
    (_set(["sample_period"], 0), "sample_period: must be a positive number, got 0"),
    (_set(["setpoints", 1, "t"], 0.0), "setpoints[1].t: 0 s is not after the previous setpoint's 0 s"),
    (_set(["setpoints", 1, "t"], 27.0), "setpoints[1].t: 27 s is not before the end of the maneuver (duration 27 s)"),
    (_set(["setpoints", 2], {"t": 10.0, "pose": {"position": [0, 0, 1]}}),
     "setpoints[2].t: 10 s is before the trajectory of setpoints[1] ends (24 s)"),
    (_set(["setpoints", 2], {"t": 25.0}), "setpoints[2]: needs exactly one of pose, trajectory"),
    (_set(["setpoints", 0, "pose", "attitude"], "levl"),
     "setpoints[0].pose.attitude: unknown attitude 'levl' (level, or a mapping with one of from_level, level, "
     "quaternion_xyzw, tilted)"),
    (_set(["setpoints", 0, "pose", "attitude"], {"quaternion_xyzw": [0, 0, 0, 2]}),
     "setpoints[0].pose.attitude.quaternion_xyzw: must be a unit quaternion (norm within 0.001 of 1), got norm 2"),
    (_set(["setpoints", 0, "pose", "attitude"], {"from_level": {"body_xyz_deg": [1, 2]}}),
     "setpoints[0].pose.attitude.from_level.body_xyz_deg: must be a list of 3 numbers, got [1, 2]"),
    (_set(["setpoints", 0, "pose", "attitude"], {"tilted": {"rol_deg": 20}}),
     "setpoints[0].pose.attitude.tilted.rol_deg: unknown key (allowed here: pitch_deg, roll_deg, yaw_deg)"),
    (_set(["parameters"], {"simulatr": {"drag": 1.0}}),
     "parameters.simulatr: unknown node 'simulatr' (the node set: simulator, position_controller, "
     "attitude_controller, allocator)"),
    (_set(["parameters"], {"simulator": {"duration": 5.0}}), "parameters.simulator.duration: is set by the maneuver "
                                                             "itself: use duration"),
    (_set(["parameters"], {"simulator": {"simulation": {"failure_rotors": [1]}}}),
     "parameters.simulator.simulation.failure_rotors: is set by the maneuver itself: use faults"),
    (_set(["parameters"], {"allocator": {"failed_rotors": [1, "a"]}}),
     "parameters.allocator.failed_rotors: must be a bool, number, string or a non-empty list of one of them"),
    (_set(["parameter_changes"], [{"t": 2.0, "node": "allocator", "name": "x", "value": 1},
                                  {"t": 1.0, "node": "allocator", "name": "x", "value": 2}]),
     "parameter_changes[1].t: 1 s is before the previous change's 2 s (in time order)"),
    (_set(["parameter_changes"], [{"t": 2.0, "node": "allocator", "name": "x"}]),
     "parameter_changes[0].value: missing"),
    (_set(["parameter_changes"], [{"t": 2.0, "node": "simulator", "name": "control_rate", "value": 100.0}]),
     "parameter_changes[0].node: the simulator reads its parameters at start only: set it under parameters "
     "(or at t = 0)"),
    (_set(["faults"], [{"t": 8.0, "fail_rotor": 0}]), "faults[0].fail_rotor: must be an integer >= 1, got 0"),
    (_set(["faults"], [{"t": 8.0, "fail_rotor": 2}, {"t": 9.0, "fail_rotor": 2}]),
     "faults[1].fail_rotor: rotor 2 already fails earlier in the list"),
    (_set(["faults"], [{"t": 30.0, "fail_rotor": 2}]), "faults[0].t: 30 s is not before the end of the maneuver"),
    (_set(["criteria"], [{"metric": "position_error.max"}]), "criteria[0]: needs min, max or both"),
    (_set(["criteria"], [{"metric": "", "max": 1}]), "criteria[0].metric: must be a non-empty string, got ''"),
    (_set(["criteria"], [{"metric": "a", "min": 2, "max": 1}]), "criteria[0]: min 2 is above max 1"),
])
def test_a_bad_field_is_named_with_its_path(change, message: str) -> None:
    document = figure_eight_document()
    change(document)
    with pytest.raises(ManeuverError) as raised:
        parse(document)
    assert str(raised.value).startswith(f"figure_eight.yaml: {message}"), str(raised.value)


def test_the_file_is_read_as_a_parameter_file_is_and_duplicate_keys_are_refused(tmp_path: Path) -> None:
    text = maneuver_path("figure_eight").read_text().replace("sample_period: 0.025", "sample_period: 25e-3")
    (tmp_path / "figure_eight.yaml").write_text(text)
    assert load_maneuver(tmp_path / "figure_eight.yaml").sample_period == 0.025  # YAML 1.2: a number
    (tmp_path / "figure_eight.yaml").write_text(text + "duration: 10.0\n")
    with pytest.raises(ManeuverError, match="figure_eight.yaml: not valid YAML: .*duplicate key 'duration'"):
        load_maneuver(tmp_path / "figure_eight.yaml")
    (tmp_path / "other.yaml").write_text(text)
    with pytest.raises(ManeuverError, match="other.yaml: name: must equal the file name"):
        load_maneuver(tmp_path / "other.yaml")


def test_too_many_trajectory_points_says_how_many_and_which_sample_period_fits() -> None:
    document = figure_eight_document()
    document["sample_period"] = 0.02
    maneuver = parse(document)
    limit = trajectory_point_limit(maneuver)
    assert limit == MAX_TRAJECTORY_POINTS_DEFAULT  # no parameter file sets it: the controllers' default
    with pytest.raises(ManeuverError) as raised:
        compile_maneuver(maneuver, PAPER)
    assert str(raised.value) == ("figure_eight.yaml: setpoints: 1151 trajectory points, more than the controllers' "
                                 "max_trajectory_points (1000) allows; make sample_period larger: 0.024 s fits "
                                 "(now 0.02 s)")
    document["sample_period"] = 0.024
    assert len(compile_maneuver(parse(document), PAPER).trajectory_points) <= limit
    document["sample_period"] = 0.023
    with pytest.raises(ManeuverError, match="1001 trajectory points"):
        compile_maneuver(parse(document), PAPER)
    # a controller started with a larger limit takes more (the stricter of the two counts)
    document["sample_period"] = 0.02
    document["parameters"] = {"position_controller": {"max_trajectory_points": 2000},
                              "attitude_controller": {"max_trajectory_points": 1200}}
    maneuver = parse(document)
    assert trajectory_point_limit(maneuver) == 1200
    assert len(compile_maneuver(maneuver, PAPER).trajectory_points) == 1151


def test_the_default_point_limit_is_the_controllers() -> None:
    pytest.importorskip("rclpy")
    from hexrotor_control.nodes.controller_node import MAX_TRAJECTORY_POINTS_DEFAULT as NODE_DEFAULT

    assert MAX_TRAJECTORY_POINTS_DEFAULT == NODE_DEFAULT
    for node in ("position_controller", "attitude_controller"):  # what the node would read instead
        for file_name in ("envelope.yaml", "control.yaml"):
            value = read_params_file(config_dir() / file_name, node).get("max_trajectory_points")
            assert value is None or trajectory_point_limit(load_maneuver(maneuver_path("figure_eight"))) <= value


def test_node_parameter_reads_the_maneuver_then_the_shipped_files() -> None:
    maneuver = load_maneuver(maneuver_path("paper_viii_c_slew"))
    assert node_parameter(maneuver, "attitude_controller", "reference.mode") == "slew"  # the maneuver's
    assert node_parameter(maneuver, "allocator", "failsafe.hold_time") == 5.0  # allocator.yaml
    assert node_parameter(maneuver, "position_controller", "envelope.max_speed.horizontal") == 5.0  # envelope.yaml
    assert node_parameter(maneuver, "simulator", "control_rate") == 200.0  # simulation.yaml
    assert node_parameter(maneuver, "simulator", "no_such", "fallback") == "fallback"


# ---------------------------------------------------------------- compiling setpoints
def _document(setpoints: list, duration: float = 12.0, **extra) -> dict:
    return {"name": "case", "airframe": "paper_hexrotor", "duration": duration,
            "start": {"position": [1.0, 2.0, 3.0], "yaw_deg": 30.0}, "setpoints": setpoints, **extra}


def test_the_t0_setpoint_is_the_pose_and_everything_later_one_trajectory() -> None:
    maneuver = parse(_document([
        {"t": 0.0, "pose": {"position": [1.0, 2.0, 4.0]}},
        {"t": 2.0, "pose": {"attitude": {"tilted": {"roll_deg": 10.0}}}},
        {"t": 3.0, "trajectory": {"minimum_jerk": {"duration": 1.0, "position": [2.0, 2.0, 4.0]}}},
        {"t": 4.0, "trajectory": {"polynomial": {"duration": 0.5, "coefficients": {"z": [0.0, 1.0]}}}},
    ], sample_period=0.25), "case.yaml")
    plan = compile_maneuver(maneuver, PAPER)
    level30 = level_attitude(np.radians(30.0), PAPER)
    assert plan.initial_pose[0].tolist() == [1.0, 2.0, 4.0]
    np.testing.assert_array_equal(plan.initial_pose[1], level30)  # no attitude given: the start's level
    assert plan.trajectory_header_ns == 2_000_000_000  # the first point after t = 0
    times = [p.time_from_start_ns for p in plan.trajectory_points]
    # the pose at 2 s; the minimum-jerk samples 3.0..3.75 (its end at 4 s is the polynomial's first
    # sample, so the next setpoint takes over there); the polynomial 4.0, 4.25 and its end at 4.5 s
    assert times == [0, 1_000_000_000, 1_250_000_000, 1_500_000_000, 1_750_000_000, 2_000_000_000,
                     2_250_000_000, 2_500_000_000]
    pose = plan.trajectory_points[0]
    assert pose.position.tolist() == [1.0, 2.0, 4.0] and np.abs(pose.velocity).max() == 0.0
    np.testing.assert_allclose(tilt_from_level(PAPER, pose.attitude), np.radians(10.0), atol=1e-12)
    assert all(np.array_equal(p.attitude, pose.attitude) for p in plan.trajectory_points)  # kept
    polynomial_start, polynomial_end = plan.trajectory_points[5], plan.trajectory_points[-1]
    np.testing.assert_allclose(polynomial_start.position, [2.0, 2.0, 4.0], atol=1e-12)
    assert polynomial_start.velocity.tolist() == [0.0, 0.0, 1.0]
    np.testing.assert_allclose(polynomial_end.position, [2.0, 2.0, 4.5], atol=1e-12)
    assert polynomial_end.velocity.tolist() == [0.0, 0.0, 0.0]  # a trajectory's end is held at rest
    startup = startup_dict(plan.startup_parameters)
    assert startup[("simulator", "simulation.initial_yaw")] == pytest.approx(np.radians(30.0), abs=1e-15)
    assert startup[("simulator", "simulation.initial_position")] == [1.0, 2.0, 3.0]


def test_without_a_setpoint_at_t0_the_start_is_held_and_a_trajectory_at_t0_begins_with_its_first_sample() -> None:
    held = compile_maneuver(parse(_document([{"t": 1.0, "pose": {"position": [0.0, 0.0, 5.0]}}]), "case.yaml"), PAPER)
    assert held.initial_pose[0].tolist() == [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(held.initial_pose[1], level_attitude(np.radians(30.0), PAPER))
    assert held.trajectory_header_ns == 1_000_000_000 and len(held.trajectory_points) == 1
    moving = compile_maneuver(parse(_document([{"t": 0.0, "trajectory": {"minimum_jerk": {
        "duration": 1.0, "position": [2.0, 2.0, 3.0]}}}]), "case.yaml"), PAPER)
    assert moving.initial_pose[0].tolist() == [1.0, 2.0, 3.0]  # the first sample: still at the start
    assert moving.trajectory_header_ns == 20_000_000 and moving.trajectory_points[0].time_from_start_ns == 0
    assert len(moving.trajectory_points) == 50  # 0.02 .. 0.98 s, and the end at 1 s
    assert moving.trajectory_points[-1].position.tolist() == [2.0, 2.0, 3.0]


def test_parameter_changes_at_t0_start_with_the_nodes_and_later_ones_are_set_live() -> None:
    maneuver = parse(_document([], parameter_changes=[
        {"t": 0.0, "node": "attitude_controller", "name": "slew.max_rate", "value": 0.3},
        {"t": 5.0, "node": "position_controller", "name": "damping_ratio", "value": 0.9},
        {"t": 6.0, "node": "allocator", "name": "failed_rotors", "value": [2]}],
        parameters={"attitude_controller": {"reference": {"mode": "step"}}, "simulator": {"drag": 0.5}},
        faults=[{"t": 8.0, "fail_rotor": 3}, {"t": 9.5, "fail_rotor": 1}]), "case.yaml")
    plan = compile_maneuver(maneuver, PAPER)
    assert node_parameter(maneuver, "attitude_controller", "slew.max_rate") == 0.3  # control.yaml has 0.5
    assert node_parameter(maneuver, "attitude_controller", "reference.mode") == "step"
    assert plan.parameter_changes == ((5.0, "position_controller", "damping_ratio", 0.9),
                                      (6.0, "allocator", "failed_rotors", [2]))
    assert list(plan.startup_parameters[:5]) == [
        "attitude_controller:reference.mode:=step", "simulator:drag:=0.5", "attitude_controller:slew.max_rate:=0.3",
        "simulator:simulation.failure_rotors:=[3,1]", "simulator:simulation.failure_times:=[8.0,9.5]"]
    assert plan.startup_parameters[-2:] == ("simulator:duration:=12.0", "simulator:start_hovering:=true")
    assert plan.trajectory_header_ns is None and plan.initial_pose[0].tolist() == [1.0, 2.0, 3.0]


def test_the_plan_references_are_what_the_controllers_setpoint_tracker_applies() -> None:
    _, plan = compiled("hover_tilted")
    tracker = SetpointTracker(reference_plane_normal(PAPER))
    tracker.set_pose(*plan.initial_pose)  # delivered before the first odometry, as hexrotor fly does
    tracker.set_trajectory(list(plan.trajectory_points), plan.trajectory_header_ns, 0)
    start = plan.initial_pose[0]
    tracker.odometry(0, VehicleState(position=start, velocity=np.zeros(3), attitude=plan.initial_pose[1],
                                     angular_velocity=np.zeros(3)))
    stamps = np.arange(0, 24_000_000_001, 5_000_000)  # every odometry stamp at 200 Hz
    expected = plan.references(stamps)
    for k, stamp in enumerate(stamps):
        reference = tracker.sample(int(stamp))
        assert reference.position.position.tolist() == expected["position"][k].tolist()
        assert reference.position.velocity.tolist() == expected["velocity"][k].tolist()
        assert reference.attitude.attitude.tolist() == expected["attitude"][k].tolist()
        assert reference.attitude.angular_velocity.tolist() == expected["body_rate"][k].tolist()


def test_a_compiled_trajectory_survives_the_message_boundary() -> None:
    pytest.importorskip("trajectory_msgs")
    from hexrotor_control.nodes.convert import trajectory_from_msg, trajectory_to_msg

    _, plan = compiled("figure_eight")
    msg = trajectory_to_msg(plan.trajectory_header_ns, plan.trajectory_points)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 0)
    decoded = trajectory_from_msg(msg)
    assert [p.time_from_start_ns for p in decoded] == [p.time_from_start_ns for p in plan.trajectory_points]
    assert all(np.array_equal(a.position, b.position) and np.array_equal(a.acceleration, b.acceleration)
               for a, b in zip(decoded, plan.trajectory_points))


# ---------------------------------------------------------------- attitude specs
def test_attitude_specs() -> None:
    level = level_attitude(0.0, PAPER)
    assert not np.allclose(np.abs(level), [0, 0, 0, 1])  # level is not the identity
    np.testing.assert_array_equal(resolve_attitude(Level(), PAPER, 0.0), level)
    np.testing.assert_allclose(resolve_attitude(Level(), PAPER, 90.0), level_attitude(np.pi / 2, PAPER), atol=1e-15)
    np.testing.assert_allclose(resolve_attitude(Level(45.0), PAPER, 90.0), level_attitude(np.pi / 4, PAPER), atol=1e-15)
    np.testing.assert_allclose(resolve_attitude(FromLevel((22.5, 0.0, 45.0)), VARIABLE),
                               attitude_step_target(VARIABLE), rtol=0, atol=1e-12)
    tilted = resolve_attitude(Tilted(roll_deg=20.0, pitch_deg=-15.0, yaw_deg=40.0), PAPER)
    expected_tilt = math.acos(math.cos(np.radians(20)) * math.cos(np.radians(15)))
    assert tilt_from_level(PAPER, tilted) == pytest.approx(expected_tilt)
    np.testing.assert_allclose(resolve_attitude(Tilted(yaw_deg=40.0), PAPER), level_attitude(np.radians(40.0), PAPER),
                               atol=1e-15)
    rolled = Rotation.from_quat(resolve_attitude(Tilted(roll_deg=25.0), PAPER))  # about the world x axis at yaw 0
    normal_up = rolled.apply(reference_plane_normal(PAPER))
    np.testing.assert_allclose(normal_up, [0.0, -np.sin(np.radians(25)), np.cos(np.radians(25))], atol=1e-12)
    np.testing.assert_array_equal(resolve_attitude(QuaternionAttitude((0.0, 0.0, 0.0, 1.0)), PAPER), [0, 0, 0, 1])
    document = _document([{"t": 0.0, "pose": {"attitude": {"quaternion_xyzw": [0.0, 0.0, 0.6, 0.8005]}}}])
    attitude = parse(document, "case.yaml").setpoints[0].attitude
    assert math.isclose(np.linalg.norm(attitude.xyzw), 1.0, abs_tol=1e-15)  # near unit: normalised


# ---------------------------------------------------------------- trajectories (properties)
FINITE = st.floats(-20.0, 20.0, allow_nan=False)
VECTOR = st.tuples(FINITE, FINITE, FINITE)
ROTVEC = st.tuples(*(st.floats(-2.0, 2.0, allow_nan=False),) * 3)
DURATION = st.floats(0.2, 20.0, allow_nan=False)
H = 1e-6  # s, central differences


def _central(segment, tau: np.ndarray, name: str) -> np.ndarray:
    return (getattr(segment.sample(tau + H), name) - getattr(segment.sample(tau - H), name)) / (2 * H)


@given(st.floats(0.0, 1.0, allow_nan=False))
def test_minimum_jerk_profile_boundaries_and_derivatives(u: float) -> None:
    assert [v.tolist() for v in minimum_jerk(np.array([0.0, 1.0]))[:3]] == [[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]]
    s, ds, dds, ddds = (float(v) for v in minimum_jerk(np.array(u)))
    assert 0.0 <= s <= 1.0 and ds >= 0.0
    h = 1e-6
    if h < u < 1.0 - h:
        for value, derivative in ((0, ds), (1, dds), (2, ddds)):
            numeric = (minimum_jerk(np.array(u + h))[value] - minimum_jerk(np.array(u - h))[value]) / (2 * h)
            assert float(numeric) == pytest.approx(derivative, abs=1e-5)


@settings(max_examples=60, deadline=None)
@given(VECTOR, VECTOR, ROTVEC, ROTVEC, DURATION)
def test_minimum_jerk_segment_rest_to_rest_with_consistent_feed_forward(p0, p1, r0, r1, duration) -> None:
    q0, q1 = Rotation.from_rotvec(r0).as_quat(), Rotation.from_rotvec(r1).as_quat()
    segment = MinimumJerkSegment(duration, np.array(p0), np.array(p1), q0, q1)
    ends = segment.sample(np.array([0.0, duration]))
    np.testing.assert_allclose(ends.position, [p0, p1], atol=1e-9)
    np.testing.assert_allclose(ends.attitude[0], q0, atol=1e-12)
    assert ends.attitude[1].tolist() == q1.tolist()
    for name in ("velocity", "acceleration", "body_rate", "body_acceleration"):
        assert np.abs(getattr(ends, name)).max() < 1e-9, name
    tau = np.linspace(0.05, 0.95, 7) * duration
    inner = segment.sample(tau)
    scale = max(1.0, float(np.linalg.norm(np.subtract(p1, p0))))
    np.testing.assert_allclose(_central(segment, tau, "position"), inner.velocity, atol=1e-5 * scale)
    np.testing.assert_allclose(_central(segment, tau, "velocity"), inner.acceleration, atol=1e-5 * scale)
    np.testing.assert_allclose(_central(segment, tau, "body_rate"), inner.body_acceleration, atol=1e-5)
    # the body rate is what the attitude does: q(t + h) = q(t - h) o exp(2 w h), body axes (the axis is fixed)
    before, after = segment.sample(tau - H).attitude, segment.sample(tau + H).attitude
    moved = (Rotation.from_quat(before).inv() * Rotation.from_quat(after)).as_rotvec() / (2 * H)
    np.testing.assert_allclose(moved, inner.body_rate, atol=1e-5)


@settings(max_examples=60, deadline=None)
@given(VECTOR, st.tuples(st.floats(0.5, 20.0), st.floats(0.5, 20.0)), st.floats(2.0, 30.0),
       st.integers(1, 3), st.floats(0.05, 1.0))
def test_figure_eight_starts_and_ends_at_rest_with_consistent_feed_forward(center, size, period, laps, share) -> None:
    level = level_attitude(0.0, PAPER)
    segment = FigureEightSegment(np.array(center), size, period, laps, share * laps * period, level)
    ends = segment.sample(np.array([0.0, segment.duration]))
    np.testing.assert_allclose(ends.position, [center, center], atol=1e-9 * max(size))
    assert np.abs(ends.velocity).max() < 1e-12 and np.abs(ends.acceleration).max() < 1e-12
    tau = np.linspace(0.01, 0.99, 23) * segment.duration
    inner = segment.sample(tau)
    scale = max(size) * (2 * np.pi / period) ** 2
    np.testing.assert_allclose(_central(segment, tau, "position"), inner.velocity, atol=1e-6 * max(1.0, scale))
    np.testing.assert_allclose(_central(segment, tau, "velocity"), inner.acceleration, atol=1e-6 * max(1.0, scale))
    phase, rate, _ = segment.phase(np.linspace(0.0, segment.duration, 400))
    assert np.all(np.diff(phase) >= 0.0) and rate.max() == pytest.approx(2 * np.pi / period)
    assert phase[-1] == pytest.approx(2 * np.pi * laps)
    np.testing.assert_array_equal(inner.attitude, np.tile(level, (tau.size, 1)))
    assert not inner.body_rate.any() and not inner.body_acceleration.any()


@settings(max_examples=40, deadline=None)
@given(VECTOR, st.lists(st.lists(st.floats(-3.0, 3.0), max_size=5), min_size=3, max_size=3), DURATION)
def test_polynomial_segment_feed_forward_is_its_derivatives(start, coefficients, duration) -> None:
    segment = PolynomialSegment(duration, np.array(start), tuple(tuple(c) for c in coefficients),
                                np.array([0.0, 0.0, 0.0, 1.0]))
    tau = np.linspace(0.1, 0.9, 5) * duration
    inner = segment.sample(tau)
    scale = max(1.0, duration) ** 4 * 3.0
    np.testing.assert_allclose(_central(segment, tau, "position"), inner.velocity, rtol=1e-5, atol=1e-5 * scale)
    np.testing.assert_allclose(_central(segment, tau, "velocity"), inner.acceleration, rtol=1e-5, atol=1e-5 * scale)
    np.testing.assert_allclose(segment.sample(np.array([0.0])).position[0],
                               np.add(start, [c[0] if c else 0.0 for c in coefficients]), atol=1e-12)

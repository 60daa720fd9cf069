"""Feasible attitudes only (issue 9): hover margins, the nearest hoverable attitude, the setpoint
filter of the attitude controller, and the closed loop with and without it."""
from __future__ import annotations

import time
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hexrotor_control.allocation.demand import hover_demand
from hexrotor_control.allocation.hover_attitudes import (
    DEFAULT_MARGIN,
    MARGIN_TOL,
    HoverEnvelope,
    body_up,
    can_hover,
    fibonacci_sphere,
    hover_envelope,
    hover_margin,
    nearest_hoverable_attitude,
    tilt_from_level,
)
from hexrotor_control.allocation.methods import EXACT
from hexrotor_control.allocation.model import EffectivenessModel
from hexrotor_control.control.setpoints import POSE, TRAJECTORY, SetpointTracker
from hexrotor_control.model.airframe import airframe_from_params, load_airframe
from hexrotor_control.model.effectiveness import body_wrench
from hexrotor_control.model.geometry import level_attitude, level_yaw, reference_plane_normal
from hexrotor_control.model.params import read_params_file
from hexrotor_control.model.state import VehicleState
from hypothesis import given, settings
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation
from support import AIRFRAMES, FIXED, VARIABLE, unit_quaternions

AIRFRAME_FILES = sorted(AIRFRAMES.glob("*.yaml"))
LEVEL = Rotation.from_quat(level_attitude(0.0, FIXED))
DIAGONAL = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
# the issue's examples: the level attitude turned 180 deg about world x / body x, 50 deg about a diagonal
FLIPPED_WORLD_X = (Rotation.from_rotvec([np.pi, 0.0, 0.0]) * LEVEL).as_quat()
FLIPPED_BODY_X = (LEVEL * Rotation.from_rotvec([np.pi, 0.0, 0.0])).as_quat()
TILTED_50_DIAGONAL = (Rotation.from_rotvec(np.radians(50.0) * DIAGONAL) * LEVEL).as_quat()
ISSUE_EXAMPLES = {"180 deg about world x": FLIPPED_WORLD_X, "180 deg about body x": FLIPPED_BODY_X,
                  "50 deg about the world diagonal (1,1,0)": TILTED_50_DIAGONAL}


def angle_between(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation angle(s), rad, between attitudes (rows)."""
    return (Rotation.from_quat(np.atleast_2d(p)).inv() * Rotation.from_quat(np.atleast_2d(q))).magnitude()


def margin_of_variables(model: EffectivenessModel, variables: np.ndarray) -> float:
    """The margin definition written out once more, for one allocation variable vector."""
    share = np.minimum(variables - model.lower, model.upper - variables) / (model.upper - model.lower)
    return float(np.min(share))


# ---------------------------------------------------------------- margins
@pytest.mark.parametrize("path", AIRFRAME_FILES, ids=lambda p: p.stem)
def test_level_is_hoverable_with_the_default_margin_for_every_airframe_file(path) -> None:
    airframe = load_airframe(path)
    for yaw in (0.0, 1.0, -2.5):
        assert can_hover(airframe, level_attitude(yaw, airframe), DEFAULT_MARGIN)
    HoverEnvelope(airframe).check_level(DEFAULT_MARGIN)


def test_both_rotor_kinds_are_among_the_airframe_files() -> None:
    assert {load_airframe(p).rotor_kind for p in AIRFRAME_FILES} == {"fixed_pitch", "variable_pitch"}


def test_level_margin_of_the_paper_airframe_is_the_hover_share_of_v_squared() -> None:
    # level hover: every rotor at 532.475 rad/s of 0..900 rad/s, so u = v^2 is 0.350 of its range
    assert hover_margin(FIXED, LEVEL.as_quat()) == pytest.approx((532.475 / 900.0) ** 2, rel=1e-5)
    # variable pitch: 0.2215 rad of -0.5..0.5 rad: 0.2785 from the upper limit
    assert hover_margin(VARIABLE, level_attitude(0.0, VARIABLE)) == pytest.approx(0.5 - 0.22151, abs=1e-4)


@pytest.mark.parametrize("name", ISSUE_EXAMPLES)
def test_the_issue_examples_cannot_hover_on_the_fixed_pitch_paper_airframe(name: str) -> None:
    q = ISSUE_EXAMPLES[name]
    assert hover_margin(FIXED, q) < 0.0
    assert not can_hover(FIXED, q, 0.0)
    assert can_hover(VARIABLE, q, DEFAULT_MARGIN)  # two-way thrust: any attitude


def test_upside_down_mirrors_level_for_one_directional_rotors() -> None:
    envelope = HoverEnvelope(FIXED)
    assert envelope.upside_down_margin() == pytest.approx(-envelope.level_margin(), abs=1e-12)


@pytest.mark.parametrize("airframe", [FIXED, VARIABLE], ids=["fixed", "variable"])
def test_vectorised_margins_equal_the_exact_allocation_per_attitude(airframe) -> None:
    attitudes = Rotation.random(300, random_state=4).as_quat()
    vectorised = hover_margin(airframe, attitudes)
    model = EffectivenessModel(airframe)
    rotors = model.rotor_set()
    one_by_one = [hover_margin(airframe, q) for q in attitudes]
    exact = [margin_of_variables(model, EXACT.unconstrained(model, hover_demand(airframe, q), rotors))
             for q in attitudes]  # eq. 43 / eq. 31-34 per attitude
    np.testing.assert_allclose(vectorised, one_by_one, atol=1e-12)
    np.testing.assert_allclose(vectorised, exact, atol=1e-9)
    assert np.any(vectorised < 0.0) == (airframe is FIXED)


def test_ten_thousand_attitudes_are_checked_in_milliseconds() -> None:
    attitudes = Rotation.random(10_000, random_state=0).as_quat()
    envelope = hover_envelope(FIXED)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        margins = envelope.margins(attitudes)
        best = min(best, time.perf_counter() - start)
    print(f"10 000 hover margins: {1e3 * best:.2f} ms")
    assert margins.shape == (10_000,)
    assert best < 0.25  # measured 1.5-3.5 ms; one solve per attitude takes about a second


@pytest.mark.parametrize("airframe", [FIXED, VARIABLE], ids=["fixed", "variable"])
def test_hover_commands_at_a_feasible_attitude_reproduce_the_hover_wrench(airframe) -> None:
    envelope = HoverEnvelope(airframe)
    for q in Rotation.random(50, random_state=7).as_quat():
        q = nearest_hoverable_attitude(airframe, q, DEFAULT_MARGIN)
        commands = envelope.hover_commands(q)
        assert np.all(commands >= airframe.command_min) and np.all(commands <= airframe.command_max)
        np.testing.assert_allclose(body_wrench(airframe, commands), hover_demand(airframe, q), atol=1e-6)


def test_more_than_six_rotors_maximise_the_margin_by_linear_programming() -> None:
    params = read_params_file(AIRFRAMES / "paper_hexrotor.yaml")
    twelve = dict(params)
    for key in ("rotor_positions", "rotor_axes", "rotor_spins", "command_min", "command_max", "safe_command"):
        twelve[f"airframe.{key}"] = list(params[f"airframe.{key}"]) * 2  # every rotor doubled
    doubled = airframe_from_params(twelve)
    q = (Rotation.from_rotvec([0.2, -0.1, 0.3]) * LEVEL).as_quat()
    u = EXACT.unconstrained(EffectivenessModel(FIXED), hover_demand(FIXED, q), EffectivenessModel(FIXED).rotor_set())
    share = 0.5 * u / 900.0**2  # the best split gives each twin half (the margin is concave)
    assert hover_margin(doubled, q) == pytest.approx(np.min(np.minimum(share, 1.0 - share)), abs=1e-7)


# ---------------------------------------------------------------- failed rotors
def test_a_failed_rotor_hovers_only_where_the_other_five_make_the_wrench_exactly() -> None:
    envelope = hover_envelope(FIXED, failed=(3,))
    assert envelope.level_margin() == -np.inf  # five rotors cannot make zero torque with the weight at level
    q = nearest_hoverable_attitude(FIXED, LEVEL.as_quat(), 0.0, failed=(3,))
    commands = envelope.hover_commands(q)
    assert commands[3] == FIXED.safe_command[3]
    np.testing.assert_allclose(body_wrench(FIXED, commands), hover_demand(FIXED, q), atol=1e-6)
    # independent check: the LP of "some commands within limits make it" with rotor 4 at zero
    model = EffectivenessModel(FIXED)
    active = [0, 1, 2, 4, 5]
    lp = linprog(np.zeros(5), A_eq=model.matrix[:, active], b_eq=hover_demand(FIXED, q),
                 bounds=list(zip(model.lower[active], model.upper[active])), method="highs")
    assert lp.status == 0
    print(f"rotor 4 failed: hoverable {np.degrees(tilt_from_level(FIXED, q)):.1f} deg from level, "
          f"margin {envelope.margins(q):.2e} (its pair partner, rotor 1, runs at {commands[0]:.1f} rad/s)")
    with pytest.raises(ValueError, match="cannot hover at any attitude with rotors \\[4\\] failed"):
        nearest_hoverable_attitude(FIXED, LEVEL.as_quat(), DEFAULT_MARGIN, failed=(3,))


# ---------------------------------------------------------------- nearest
@pytest.mark.parametrize("name", ISSUE_EXAMPLES)
def test_nearest_of_the_issue_examples_has_the_margin_and_is_closer_than_level(name: str) -> None:
    q = ISSUE_EXAMPLES[name]
    nearest = nearest_hoverable_attitude(FIXED, q, DEFAULT_MARGIN)
    assert hover_margin(FIXED, nearest) >= DEFAULT_MARGIN - MARGIN_TOL
    same_heading_level = level_attitude(level_yaw(q, FIXED), FIXED)
    moved = angle_between(q, nearest)[0]
    assert moved < angle_between(q, same_heading_level)[0] - np.radians(1.0)
    assert moved < tilt_from_level(FIXED, q)  # closer than every level attitude
    print(f"{name}: {np.degrees(tilt_from_level(FIXED, q)):.1f} deg from level -> "
          f"{np.degrees(tilt_from_level(FIXED, nearest)):.1f} deg from level, moved {np.degrees(moved):.1f} deg")


@pytest.mark.parametrize("airframe", [FIXED, load_airframe(AIRFRAMES / "face_centred_phi45.yaml")],
                         ids=["paper", "phi45"])
def test_nearest_is_the_smallest_rotation_to_a_hoverable_attitude(airframe) -> None:
    attitudes = Rotation.random(200, random_state=11).as_quat()
    envelope = HoverEnvelope(airframe)
    nearest, replaced = envelope.nearest(attitudes, DEFAULT_MARGIN)
    # oracle: the smallest rotation to an attitude with body up b' is the angle between the ups
    dense = fibonacci_sphere(400_000)  # 0.3 deg apart
    hoverable = dense[envelope.up_margins(dense) >= DEFAULT_MARGIN]
    oracle = np.arccos(np.clip(np.max(body_up(attitudes[replaced]) @ hoverable.T, axis=1), -1.0, 1.0))
    moved = angle_between(attitudes[replaced], nearest[replaced])
    assert np.all(moved <= oracle + np.radians(0.05))
    assert np.all(moved >= oracle - np.radians(0.4))  # the oracle's own resolution (0.3 deg spacing)
    np.testing.assert_array_equal(nearest[~replaced], attitudes[~replaced])
    assert np.all(envelope.margins(nearest) >= DEFAULT_MARGIN - MARGIN_TOL)


def test_nearest_only_tilts_about_a_horizontal_axis_so_the_heading_is_kept() -> None:
    attitudes = Rotation.random(100, random_state=2).as_quat()
    nearest, replaced = hover_envelope(FIXED).nearest(attitudes, DEFAULT_MARGIN)
    correction = Rotation.from_quat(nearest[replaced]) * Rotation.from_quat(attitudes[replaced]).inv()
    axes = correction.as_rotvec()  # world axes
    assert np.max(np.abs(axes[:, 2]) / np.linalg.norm(axes, axis=1)) < 1e-9


def test_vectorised_nearest_equals_one_at_a_time() -> None:
    attitudes = Rotation.random(40, random_state=9).as_quat()
    together, _ = hover_envelope(FIXED).nearest(attitudes, DEFAULT_MARGIN)
    alone = np.array([nearest_hoverable_attitude(FIXED, q, DEFAULT_MARGIN) for q in attitudes])
    np.testing.assert_allclose(angle_between(together, alone), 0.0, atol=1e-9)


def test_a_margin_level_cannot_keep_is_refused_naming_the_parameter() -> None:
    with pytest.raises(ValueError, match="^attitude_margin: airframe 'paper_hexrotor' cannot hover level"):
        HoverEnvelope(FIXED).check_level(0.4, "attitude_margin")


@settings(max_examples=150, deadline=None)
@given(q=unit_quaternions())
def test_property_the_nearest_hoverable_attitude_is_always_hoverable(q: np.ndarray) -> None:
    for airframe in (FIXED, VARIABLE):
        nearest = nearest_hoverable_attitude(airframe, q, DEFAULT_MARGIN)
        assert can_hover(airframe, nearest, DEFAULT_MARGIN)
        assert abs(np.linalg.norm(nearest) - 1.0) < 1e-12
        if can_hover(airframe, q, DEFAULT_MARGIN):
            np.testing.assert_array_equal(nearest, q)


# ---------------------------------------------------------------- reported facts
def test_hoverable_tilts_of_the_paper_airframe_follow_from_the_octant() -> None:
    # orthogonal pairs: hover needs u_j = W b_j / (2 k1) per rotor of pair j; margin m needs
    # b_j >= h = m / (level margin * sqrt 3). Tilting towards a face of the octant reaches it at
    # arccos(h) - arccos(1/sqrt 3); towards a pair axis at t with cos t / sqrt 3 - sin t / sqrt 6 = h.
    envelope = HoverEnvelope(FIXED)
    h = DEFAULT_MARGIN / (envelope.level_margin() * np.sqrt(3.0))
    towards_face = np.arccos(h) - np.arccos(1.0 / np.sqrt(3.0))
    angles = np.linspace(0.0, np.pi / 2, 200_001)
    towards_axis = angles[np.argmax(np.cos(angles) / np.sqrt(3.0) - np.sin(angles) / np.sqrt(6.0) < h)]
    tilts = envelope.hoverable_tilts(DEFAULT_MARGIN, directions=360)
    assert np.degrees(tilts.min()) == pytest.approx(np.degrees(towards_face), abs=0.05)
    assert np.degrees(tilts.max()) == pytest.approx(np.degrees(towards_axis), abs=0.05)
    assert np.all(HoverEnvelope(VARIABLE).hoverable_tilts(DEFAULT_MARGIN) == np.pi)


# ---------------------------------------------------------------- the tracker's filter
def vehicle(attitude: np.ndarray) -> VehicleState:
    return VehicleState(position=np.array([0.0, 0.0, 2.0]), velocity=np.zeros(3), attitude=np.asarray(attitude),
                        angular_velocity=np.zeros(3))


def hover_filter(attitudes: np.ndarray):
    return hover_envelope(FIXED).nearest(attitudes, DEFAULT_MARGIN)


def point(t: float, q: Any, rate=(0.1, 0.2, 0.3), acceleration=(0.01, 0.02, 0.03)) -> SimpleNamespace:
    return SimpleNamespace(time_from_start_ns=int(t * 1e9), position=np.zeros(3), velocity=np.zeros(3),
                           acceleration=np.zeros(3), attitude=None if q is None else np.asarray(q, float),
                           body_rate=np.array(rate, float), body_acceleration=np.array(acceleration, float))


def test_tracker_replaces_a_pose_attitude_and_reports_it() -> None:
    tracker = SetpointTracker(reference_plane_normal(FIXED), hover_filter)
    tracker.odometry(0, vehicle(LEVEL.as_quat()))
    tracker.set_pose(np.zeros(3), FLIPPED_WORLD_X)
    flown = tracker.sample(1).attitude.attitude
    np.testing.assert_allclose(flown, nearest_hoverable_attitude(FIXED, FLIPPED_WORLD_X), atol=1e-12)
    assert tracker.replacements == 1
    record = tracker.last_replacement
    assert record.kind == POSE and record.total == 1 and list(record.indices) == [0]
    np.testing.assert_array_equal(record.requested[0], FLIPPED_WORLD_X)
    tracker.set_pose(np.zeros(3), LEVEL.as_quat())  # hoverable: kept, not counted
    np.testing.assert_array_equal(tracker.sample(2).attitude.attitude, LEVEL.as_quat())
    assert tracker.replacements == 1


def test_tracker_without_a_filter_flies_what_it_is_given() -> None:
    tracker = SetpointTracker(reference_plane_normal(FIXED))  # the position controller's
    tracker.odometry(0, vehicle(LEVEL.as_quat()))
    tracker.set_pose(np.zeros(3), FLIPPED_WORLD_X)
    np.testing.assert_array_equal(tracker.sample(1).attitude.attitude, FLIPPED_WORLD_X)
    assert tracker.replacements == 0 and tracker.last_replacement is None


def test_tracker_replaces_trajectory_points_and_drops_their_feed_forward() -> None:
    tracker = SetpointTracker(reference_plane_normal(FIXED), hover_filter)
    good = (Rotation.from_rotvec([0.0, 0.0, 0.3]) * LEVEL).as_quat()
    tracker.set_trajectory([point(0.0, good), point(1.0, None), point(2.0, TILTED_50_DIAGONAL),
                            point(3.0, FLIPPED_BODY_X)], header_ns=10, receipt_ns=0)
    assert tracker.replacements == 2  # checked at arrival; the zero quaternion waits for odometry
    assert list(tracker.last_replacement.indices) == [2, 3] and tracker.last_replacement.kind == TRAJECTORY
    tracker.odometry(10, vehicle(good))
    references = [tracker.sample(10 + int(t * 1e9)).attitude for t in (0.0, 1.0, 2.0, 3.0)]
    np.testing.assert_array_equal(references[0].attitude, good)
    np.testing.assert_allclose(references[0].angular_velocity, (0.1, 0.2, 0.3))  # kept point: feed-forward kept
    np.testing.assert_allclose(references[1].attitude, level_attitude(0.3, FIXED), atol=1e-12)  # resolved level
    for replaced, requested in zip(references[2:], (TILTED_50_DIAGONAL, FLIPPED_BODY_X)):
        assert can_hover(FIXED, replaced.attitude, DEFAULT_MARGIN)
        np.testing.assert_allclose(replaced.attitude, nearest_hoverable_attitude(FIXED, requested), atol=1e-9)
        np.testing.assert_array_equal(replaced.angular_velocity, np.zeros(3))
        np.testing.assert_array_equal(replaced.angular_acceleration, np.zeros(3))
    assert tracker.replacements == 2


# ---------------------------------------------------------------- closed loop, in process (no ROS)
def fly(attitude: np.ndarray, duration: float = 12.0, margin: float | None = None) -> dict[str, np.ndarray]:
    """In process; ``margin`` None: the setpoint flown as given (no attitude filter)."""
    from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process
    from hexrotor_sim.sim_config import hover_state

    hold = np.array([0.0, 0.0, 2.0])
    settings = LoopSettings(attitude_reference="slew", attitude_margin=margin)  # slew: the controller's default
    return fly_in_process(FIXED, [Setpoint(0.0, hold, attitude)], duration, settings,
                          initial=hover_state(FIXED, hold, LEVEL.as_quat())).arrays()


@pytest.mark.parametrize("name", ["180 deg about world x", "50 deg about the world diagonal (1,1,0)"])
def test_an_infeasible_attitude_is_lost_as_given_and_held_once_replaced(name: str) -> None:
    requested = ISSUE_EXAMPLES[name]
    given_trace = fly(requested)
    position = given_trace["position"]
    drift = np.linalg.norm(position[:, :2], axis=1)
    landed = np.flatnonzero(position[:, 2] <= 1e-6)
    touchdown = (f"ground at t = {given_trace['time'][landed[0]]:.2f} s, "
                 f"{np.linalg.norm(given_trace['velocity'][landed[0] - 1]):.1f} m/s" if landed.size else "no ground")
    print(f"{name} as given: {touchdown}, {drift.max():.1f} m away, lowest {position[:, 2].min():.2f} m")
    assert landed.size or drift.max() > 10.0  # crashed or ran away

    replaced = nearest_hoverable_attitude(FIXED, requested, DEFAULT_MARGIN)
    trace = fly(requested, margin=DEFAULT_MARGIN)  # the in-process chain filters as the attitude controller does
    error = trace["position"] - np.array([0.0, 0.0, 2.0])
    horizontal = np.linalg.norm(error[:, :2], axis=1)
    print(f"{name} replaced ({np.degrees(tilt_from_level(FIXED, replaced)):.1f} deg from level): altitude "
          f"within {np.abs(error[:, 2]).max():.3f} m, horizontal within {horizontal.max():.3f} m, "
          f"final attitude error {np.degrees(angle_between(trace['attitude'][-1], replaced)[0]):.2f} deg")
    assert np.abs(error[:, 2]).max() < 0.5 and horizontal.max() < 0.5
    assert angle_between(trace["attitude"][-1], replaced)[0] < np.radians(1.0)  # it holds the attitude


# ---------------------------------------------------------------- the attitude controller node (in-process rclpy)
@pytest.fixture
def node_rig(rclpy_context: Any):
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import PoseStamped
    from hexrotor_control.nodes.common import SETPOINT_QOS
    from rcl_interfaces.msg import Log
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

    from conftest import NodeRig

    rig = NodeRig(rclpy_context, "/hexrotor")
    rig.pose = rig.probe.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
    rig.logs = []
    rig.probe.create_subscription(Log, "/rosout", rig.logs.append, QoSProfile(
        depth=1000, reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    rig.executor.add_node(rig.probe)

    def send_pose(q: np.ndarray) -> None:
        msg = PoseStamped()
        msg.header.frame_id = "odom"
        msg.pose.position.z = 2.0
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        rig.pose.publish(msg)

    rig.send_pose = send_pose
    try:
        yield rig
    finally:
        rig.close()


@pytest.mark.ros
def test_attitude_controller_replaces_an_infeasible_pose_with_a_warning_naming_both(node_rig: Any) -> None:
    from hexrotor_control.nodes.attitude_controller import AttitudeControllerNode

    node = node_rig.add_node(AttitudeControllerNode(context=node_rig.context))
    assert node.get_parameter("attitude_margin").value == DEFAULT_MARGIN  # config/control.yaml
    node_rig.spin_until(lambda: node_rig.pose.get_subscription_count() >= 1, what="setpoint subscriber")
    node_rig.send_pose(FLIPPED_WORLD_X)
    node_rig.spin_until(lambda: node.tracker.replacements == 1, what="the setpoint replaced")
    replacement = node.tracker.last_replacement
    np.testing.assert_allclose(replacement.flown[0], nearest_hoverable_attitude(FIXED, FLIPPED_WORLD_X), atol=1e-9)

    def warning() -> Any:
        return next((m for m in node_rig.logs if "not hoverable" in m.msg), None)

    node_rig.spin_until(lambda: warning() is not None, what="the warning")
    text = warning().msg
    assert "180.0 deg from level" in text and "48.0 deg from level" in text and "attitude_margin 0.05" in text
    assert text.count("(") >= 4 and "replaced by" in text  # both quaternions, with their angles


@pytest.mark.ros
def test_attitude_margin_is_validated_live_and_a_new_margin_applies_to_new_setpoints(node_rig: Any) -> None:
    from hexrotor_control.nodes.attitude_controller import AttitudeControllerNode
    from rclpy.parameter import Parameter

    node = node_rig.add_node(AttitudeControllerNode(context=node_rig.context))
    for value, reason in ((0.5, "attitude_margin: must be < 0.5"), (-0.1, "attitude_margin: must be >= 0"),
                          (0.4, "attitude_margin: airframe 'paper_hexrotor' cannot hover level")):
        (result,) = node.set_parameters([Parameter("attitude_margin", value=value)])
        assert not result.successful and reason in result.reason, result.reason
    tilted_20 = (Rotation.from_rotvec(np.radians(20.0) * DIAGONAL) * LEVEL).as_quat()  # margin 0.18
    assert can_hover(FIXED, tilted_20, DEFAULT_MARGIN) and not can_hover(FIXED, tilted_20, 0.2)
    node.tracker.set_pose(np.zeros(3), tilted_20)
    assert node.tracker.replacements == 0
    assert node.set_parameters([Parameter("attitude_margin", value=0.2)])[0].successful
    node.tracker.set_pose(np.zeros(3), tilted_20)
    assert node.tracker.replacements == 1
    assert hover_margin(FIXED, node.tracker.last_replacement.flown[0]) >= 0.2 - MARGIN_TOL


@pytest.mark.ros
def test_a_bad_attitude_margin_at_start_is_one_line_and_exit_status_2(ros_domain_id: int, capsys: Any) -> None:
    pytest.importorskip("rclpy")
    from hexrotor_control.nodes.attitude_controller import AttitudeControllerNode
    from hexrotor_control.nodes.common import node_main

    status = node_main(AttitudeControllerNode, ["attitude_controller", "--ros-args", "-p", "attitude_margin:=0.45"])
    errors = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert status == 2 and len(errors) == 1 and "attitude_margin: airframe 'paper_hexrotor' cannot hover level" in errors[0]


@pytest.mark.ros
def test_the_position_controller_does_not_filter_attitudes(rclpy_context: Any) -> None:
    pytest.importorskip("rclpy")
    from hexrotor_control.nodes.position_controller import PositionControllerNode

    node = PositionControllerNode(context=rclpy_context)
    try:
        assert node.tracker.attitude_filter is None and not node.has_parameter("attitude_margin")
    finally:
        node.destroy_node()

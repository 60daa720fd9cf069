"""hexrotor report: bags with known content -> steps, episodes, topics, figures, metrics, criteria, CLI.

Two bags with the same messages, written by two different tools: a rosbag2 directory (rosbags'
Writer, MCAP storage) and a lone .mcap file (mcap_ros2's Writer, with the attachments and
metadata record a recorder stores). The odometry is a synthetic step response of
wn^2 p / ((s^2 + 2 zeta wn s + wn^2)(s + p)) generated with scipy: X and Y step at 2.01 s
(zeta 0.69, wn 1.4, p = 10 rad/s, the 0.1 s motor lag), an attitude step at 15.01 s (zeta 0.25,
wn 1.85), a trajectory from 27.5 s. allocation/status holds one saturated episode (5-6 s), one
infeasible (5.5-6 s) and one failsafe (8-9.5 s, hold then land).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from hexrotor_bringup.analysis import metrics
from hexrotor_bringup.analysis.scenarios import attitude_progress, attitude_step_target, step_axis
from hexrotor_bringup.cli.main import main as hexrotor_main
from hexrotor_bringup.reporting.bag_reader import BagError, read_session
from hexrotor_bringup.reporting.references import FlightTrace
from hexrotor_bringup.reporting.report import build_report, evaluate_criteria
from hexrotor_bringup.reporting.steps import detect_steps
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype
from scipy import signal
from scipy.spatial.transform import Rotation

MSG_DIR = Path(__file__).resolve().parents[2] / "hexrotor_msgs" / "msg"
NS = "/hexrotor"
DT_NS = 10_000_000  # 100 Hz odometry
SAMPLES = 3001  # 0 .. 30 s
ZETA, WN = 0.69, 1.4  # translational (the paper's Sec. VIII.B figures)
ATT_ZETA, ATT_WN = 0.25, 1.85  # attitude (Sec. VIII.C)
LAG = 10.0  # rad/s: the 0.1 s motor lag
STEP_1_NS, STEP_2_NS = 2_010_000_000, 15_010_000_000  # the odometry samples the setpoints apply at
TRAJECTORY_START_NS = 27_000_000_000  # zero header stamp: the latest odometry when it is received
START = np.array([0.0, 0.0, 5.0])
TARGET = np.array([1.0, -1.7, 5.0])
ROTORS = 6


def lagged_step(tau: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    """Unit step response (tau >= 0, uniform) of wn^2 p / ((s^2 + 2 zeta wn s + wn^2)(s + p))."""
    den = np.polymul([1.0, 2.0 * zeta * wn, wn * wn], [1.0, LAG])
    return signal.step(([wn * wn * LAG], den), T=tau)[1]


def response(stamps_ns: np.ndarray, start_ns: int, zeta: float, wn: float) -> np.ndarray:
    out = np.zeros(stamps_ns.size)
    after = stamps_ns >= start_ns
    out[after] = lagged_step((stamps_ns[after] - start_ns) * 1e-9, zeta, wn)
    return out


def stamp(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def header(ns: int, frame: str = "odom") -> dict:
    return {"stamp": stamp(ns), "frame_id": frame}


def xyz(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def xyzw(q) -> dict:
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


class Flight:
    """The synthetic session: arrays, and the messages (topic, type, log_ns, dict) in log order."""

    def __init__(self) -> None:
        airframe = load_airframe(airframe_path("paper_hexrotor"))
        self.level = level_attitude(0.0, airframe)
        self.attitude_target = attitude_step_target(airframe)
        self.stamps = np.arange(SAMPLES, dtype=np.int64) * DT_NS
        t = self.stamps * 1e-9
        s = response(self.stamps, STEP_1_NS, ZETA, WN)
        self.position = START + np.outer(s, TARGET - START)
        rotvec = (Rotation.from_quat(self.level).inv() * Rotation.from_quat(self.attitude_target)).as_rotvec()
        self.angle = float(np.linalg.norm(rotvec))
        p = response(self.stamps, STEP_2_NS, ATT_ZETA, ATT_WN)
        self.attitude = (Rotation.from_quat(self.level) * Rotation.from_rotvec(np.outer(p, rotvec))).as_quat()
        in_ = lambda a, b: (t >= a - 1e-9) & (t < b - 1e-9)  # noqa: E731
        self.saturated, self.infeasible = in_(5.0, 6.0), in_(5.5, 6.0)
        self.hold, self.land = in_(8.0, 9.0), in_(9.0, 9.5)
        self.commands = 420.0 + 5.0 * np.sin(np.outer(t, np.ones(ROTORS)) + np.arange(ROTORS))
        self.commands[self.saturated, 2] = 900.0
        self.rotor_state_kept = ~in_(20.01, 20.30)  # a 0.3 s stall of rotor_state
        messages = []
        for k, ns in enumerate(self.stamps):
            ns = int(ns)
            odom = {"header": header(ns), "child_frame_id": "base_link",
                    "pose": {"pose": {"position": xyz(self.position[k]), "orientation": xyzw(self.attitude[k])}},
                    "twist": {"twist": {"linear": xyz([0.0, 0.0, 0.0]), "angular": xyz([0.0, 0.0, 0.0])}}}
            messages.append((f"{NS}/odom", "nav_msgs/msg/Odometry", ns + 200_000, odom))
            if ns == 10_000_000_000:  # a republished sample (lockstep): same stamp, same state
                messages.append((f"{NS}/odom", "nav_msgs/msg/Odometry", ns + 300_000, odom))
            messages.append((f"{NS}/force_cmd", "geometry_msgs/msg/WrenchStamped", ns + 300_000,
                             {"header": header(ns), "wrench": {"force": xyz([0, 0, 49.1]), "torque": xyz([0, 0, 0])}}))
            messages.append((f"{NS}/torque_cmd", "geometry_msgs/msg/WrenchStamped", ns + 400_000,
                             {"header": header(ns, "base_link"), "wrench": {"force": xyz([0, 0, 0]),
                                                                            "torque": xyz([0.0, 0.01, 0])}}))
            messages.append((f"{NS}/rotor_cmd", "hexrotor_msgs/msg/RotorCommand", ns + 1_000_000,
                             {"header": header(ns, "base_link"), "mode": 0, "values": list(self.commands[k])}))
            if self.rotor_state_kept[k]:
                messages.append((f"{NS}/rotor_state", "sensor_msgs/msg/JointState", ns + 500_000,
                                 {"header": header(ns, "base_link"), "name": [f"rotor_{i + 1}" for i in range(ROTORS)],
                                  "velocity": list(self.commands[k] - 1.0)}))
            failsafe = bool(self.hold[k] or self.land[k])
            state = "hold" if self.hold[k] else "land" if self.land[k] else "nominal"
            reason = {"hold": "hold: torque_cmd stale", "land": "land: hold time over"}.get(state, "")
            if self.infeasible[k] and not reason:
                reason = "torque traded"
            demanded = [0.0, 0.0, 49.1, 0.0, 0.01, 0.0]
            achieved = [0.0, 0.0, 45.0 if self.saturated[k] else 49.1, 0.0, 0.01, 0.0]
            messages.append((f"{NS}/allocation/status", "hexrotor_msgs/msg/AllocationStatus", ns + 1_100_000, {
                "header": header(ns, "base_link"),
                "demanded": {"force": xyz(demanded[:3]), "torque": xyz(demanded[3:])},
                "achieved": {"force": xyz(achieved[:3]), "torque": xyz(achieved[3:])},
                "saturated": [bool(self.saturated[k] and i == 2) for i in range(ROTORS)],
                "feasible": not bool(self.infeasible[k]), "failsafe": failsafe, "state": state,
                "method": "fallback" if failsafe else "prioritized" if self.saturated[k] else "exact",
                "reason": reason, "solve_time": 1e-4}))
        for k in range(10):  # after the odometry stopped: the allocator's descent, stamped by its own clock
            log_ns = int(self.stamps[-1]) + 200_000_000 + k * 50_000_000
            messages.append((f"{NS}/allocation/status", "hexrotor_msgs/msg/AllocationStatus", log_ns, {
                "header": header(1_765_000_000_000_000_000 + log_ns, "base_link"), "saturated": [False] * ROTORS,
                "feasible": True, "failsafe": True, "state": "descent", "method": "descent",
                "reason": "descent: no odometry for 0.2 s more: open-loop descent"}))
        pose = "geometry_msgs/msg/PoseStamped"
        messages.append((f"{NS}/setpoint/pose", pose, STEP_1_NS - DT_NS + 500_000,
                         {"header": header(0), "pose": {"position": xyz(TARGET), "orientation": xyzw([0, 0, 0, 0])}}))
        messages.append((f"{NS}/setpoint/pose", pose, STEP_2_NS - DT_NS + 500_000,
                         {"header": header(0), "pose": {"position": xyz(TARGET),
                                                        "orientation": xyzw(self.attitude_target)}}))
        points = [{"transforms": [{"translation": xyz(TARGET + [0, 0, dz]), "rotation": xyzw([0, 0, 0, 0])}],
                   "time_from_start": stamp(tfs)} for dz, tfs in ((0.2, 500_000_000), (0.4, 1_000_000_000))]
        messages.append((f"{NS}/setpoint/trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory",
                         TRAJECTORY_START_NS + 500_000, {"header": header(0), "joint_names": ["base_link"],
                                                         "points": points}))
        self.messages = sorted(messages, key=lambda m: m[2])

    def window(self, start_ns: int, end_ns: int) -> slice:
        return slice(int(np.searchsorted(self.stamps, start_ns)), int(np.searchsorted(self.stamps, end_ns)))


def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"hexrotor_msgs/msg/{path.stem}"))
    store.register(types)
    return store


_NUMPY = {"float64": np.float64, "float32": np.float32, "bool": np.bool_, "uint8": np.uint8, "int8": np.int8,
          "uint32": np.uint32, "int32": np.int32, "uint64": np.uint64, "int64": np.int64}


def build(store, typename: str, value: dict):
    """A rosbags message object of ``typename`` from a dict (missing fields: zero/empty)."""
    _, fields = store.fielddefs[typename]
    return store.types[typename](**{name: _field(store, kind, spec, (value or {}).get(name))
                                    for name, (kind, spec) in fields})


def _field(store, kind, spec, value):
    if kind == Nodetype.NAME:
        return build(store, spec, value or {})
    if kind == Nodetype.BASE:
        base = spec[0]
        if base == "string":
            return value or ""
        if base == "bool":
            return bool(value)
        return float(value or 0.0) if base.startswith("float") else int(value or 0)
    (sub_kind, sub_spec), length = spec
    items = list(value) if value is not None else ([None] * length if kind == Nodetype.ARRAY else [])
    if sub_kind == Nodetype.BASE and sub_spec[0] in _NUMPY:
        return np.array([0 if v is None else v for v in items], dtype=_NUMPY[sub_spec[0]])
    return [_field(store, sub_kind, sub_spec, v) for v in items]


def write_rosbag2(path: Path, messages, custom_data: dict[str, str] | None = None) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for key, value in (custom_data or {}).items():
            writer.set_custom_data(key, value)
        connections = {}
        for topic, typename, log_ns, value in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, typename, typestore=store)
            writer.write(connections[topic], log_ns, store.serialize_cdr(build(store, typename, value), typename))
    return path


PARAMETERS = {f"{NS}/allocator": {"allocation.method": "auto", "airframe.command_min": [0.0] * ROTORS,
                                  "airframe.command_max": [850.0] * ROTORS},
              f"{NS}/attitude_controller": {"reference.mode": "step", "attitude_gain": 6.283185307179586}}


def write_mcap(path: Path, messages) -> Path:
    from mcap_ros2.writer import Writer

    store = typestore()
    with open(path, "wb") as stream:
        writer = Writer(stream)
        schemas = {}
        for topic, typename, log_ns, value in messages:
            if typename not in schemas:
                schemas[typename] = writer.register_msgdef(typename, store.generate_msgdef(typename, ros_version=2)[0])
            writer.write_message(topic, schemas[typename], value, log_time=log_ns, publish_time=log_ns)
        writer.add_attachment(0, 0, "parameters.yaml", "application/yaml", yaml.safe_dump(PARAMETERS).encode())
        writer.add_attachment(0, 0, "airframe.yaml", "application/yaml", airframe_path("paper_hexrotor").read_bytes())
        writer.add_metadata("hexrotor", {"hexrotor.git_dirty": "false", "hexrotor.git_revision": "abc123"})
        writer.finish()
    return path


@pytest.fixture(scope="module")
def flight() -> Flight:
    return Flight()


@pytest.fixture(scope="module")
def bags(flight: Flight, tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("bags")
    return {"rosbag2": write_rosbag2(root / "session", flight.messages, {"hexrotor.git_revision": "def456"}),
            "mcap": write_mcap(root / "other_tool.mcap", flight.messages)}


@pytest.fixture(scope="module")
def reports(bags: dict[str, Path], tmp_path_factory) -> dict[str, tuple[dict, Path]]:
    out = {}
    for kind, bag in bags.items():  # the figures once: drawing them is the slow part
        directory = tmp_path_factory.mktemp(f"report_{kind}")
        out[kind] = (build_report(bag, directory, figures=kind == "mcap"), directory)
    return out


# ---------------------------------------------------------------- reading
def test_both_bags_read_alike_with_either_reader(bags: dict[str, Path], flight: Flight) -> None:
    sessions = [read_session(bags["rosbag2"]), read_session(bags["mcap"]), read_session(bags["mcap"], reader="mcap"),
                read_session(bags["rosbag2"], reader="mcap")]
    for session in sessions:
        assert session.namespace == NS
        np.testing.assert_array_equal(np.unique(session.odometry.stamp_ns), flight.stamps)
        assert session.odometry.stamp_ns.size == SAMPLES + 1  # the republished sample is kept as received
        np.testing.assert_allclose(session.odometry.attitude[-1], flight.attitude[-1], atol=1e-12)
        assert len(session.pose_setpoints) == 2 and session.pose_setpoints[0].attitude is None
        assert session.trajectories[0].stamp_ns == 0 and len(session.trajectories[0].points) == 2
        assert session.rotor_cmd.values.shape == (SAMPLES, ROTORS)
        assert session.status.saturated.shape == (SAMPLES + 10, ROTORS) and session.status.state[800] == "hold"
        np.testing.assert_allclose(session.rotor_state.velocity[0], flight.commands[0] - 1.0)
        assert session.missing_topics() == []
    assert sessions[0].storage == "rosbag2 directory" and sessions[1].storage == "mcap file"
    assert sessions[0].custom_data == {"hexrotor.git_revision": "def456"}
    assert set(sessions[1].attachments) == {"parameters.yaml", "airframe.yaml"}
    assert sessions[1].mcap_metadata["hexrotor"]["hexrotor.git_revision"] == "abc123"


def test_a_path_that_is_no_bag_is_refused_clearly(tmp_path: Path, flight: Flight) -> None:
    with pytest.raises(BagError, match="no such file or directory"):
        read_session(tmp_path / "absent")
    with pytest.raises(BagError, match="without metadata.yaml"):
        read_session(tmp_path)
    (tmp_path / "notes.txt").write_text("not a bag")
    with pytest.raises(BagError, match="neither a rosbag2 directory"):
        read_session(tmp_path / "notes.txt")
    no_odometry = [m for m in flight.messages[:200] if not m[0].endswith("/odom")]
    with pytest.raises(BagError, match="no odometry"):
        read_session(write_rosbag2(tmp_path / "no_odom", no_odometry))


def test_several_vehicles_need_a_namespace(tmp_path: Path, flight: Flight) -> None:
    odometry = [m for m in flight.messages[:400] if m[0].endswith("/odom")]
    second = [(m[0].replace(NS, "/hex2"), *m[1:]) for m in odometry]
    bag = write_rosbag2(tmp_path / "two", sorted(odometry + second, key=lambda m: m[2]))
    with pytest.raises(BagError, match="--namespace"):
        read_session(bag)
    assert read_session(bag, namespace="hex2").namespace == "/hex2"
    with pytest.raises(BagError, match="/hex3/odom"):
        read_session(bag, namespace="/hex3")


# ---------------------------------------------------------------- steps
@pytest.mark.parametrize("kind", ["rosbag2", "mcap"])
def test_translation_step_figures_are_step_axis_on_the_same_samples(reports, flight: Flight, kind: str) -> None:
    report, _ = reports[kind]
    m = report["metrics"]
    assert m["steps.count"] == 2
    assert m["step1.time"] == pytest.approx(STEP_1_NS * 1e-9)
    window = flight.window(STEP_1_NS, STEP_2_NS)
    tau = (flight.stamps[window] - STEP_1_NS) * 1e-9
    for axis, name in ((0, "position_x"), (1, "position_y")):
        y = flight.position[window, axis]
        same = step_axis(tau, y, START[axis], TARGET[axis])
        assert m[f"step1.{name}.damping_ratio"] == pytest.approx(same.damping_ratio, rel=1e-9)
        assert m[f"step1.{name}.natural_frequency"] == pytest.approx(same.natural_frequency, rel=1e-9)
        assert m[f"step1.{name}.overshoot"] == pytest.approx(same.overshoot, rel=1e-9)
        assert m[f"step1.{name}.settling_time"] == pytest.approx(same.settling_time, rel=1e-9)
        assert m[f"step1.{name}.rise_time"] == pytest.approx(metrics.rise_time(tau, y, START[axis], TARGET[axis]))
        # and the known loop, within the fit's accuracy on a noise-free third-order response
        assert m[f"step1.{name}.damping_ratio"] == pytest.approx(ZETA, abs=0.005)
        assert m[f"step1.{name}.natural_frequency"] == pytest.approx(WN, rel=0.01)
        assert m[f"step1.{name}.step"] == pytest.approx(TARGET[axis] - START[axis])
    assert "step1.position_z.damping_ratio" not in m  # Z did not step
    assert "step1.attitude.damping_ratio" not in m  # "level, current yaw" = the hold's attitude


@pytest.mark.parametrize("kind", ["rosbag2", "mcap"])
def test_attitude_step_figures_are_step_axis_of_the_progress(reports, flight: Flight, kind: str) -> None:
    m = reports[kind][0]["metrics"]
    assert m["step2.time"] == pytest.approx(STEP_2_NS * 1e-9)
    window = flight.window(STEP_2_NS, TRAJECTORY_START_NS + 500_000_000)  # until the trajectory's first point
    tau = (flight.stamps[window] - STEP_2_NS) * 1e-9
    progress, angle = attitude_progress(flight.attitude[window], flight.level, flight.attitude_target)
    same = step_axis(tau, progress, 0.0, angle)
    assert m["step2.attitude.step"] == pytest.approx(angle)
    assert m["step2.attitude.damping_ratio"] == pytest.approx(same.damping_ratio, rel=1e-9)
    assert m["step2.attitude.natural_frequency"] == pytest.approx(same.natural_frequency, rel=1e-9)
    assert m["step2.attitude.overshoot"] == pytest.approx(same.overshoot, rel=1e-9)
    assert m["step2.attitude.damping_ratio"] == pytest.approx(ATT_ZETA, abs=0.005)
    assert m["step2.attitude.natural_frequency"] == pytest.approx(ATT_WN, rel=0.01)
    assert m["step2.window"] == pytest.approx(27.49 - 15.01)
    assert not any(name.startswith("step2.position") for name in m)


def test_the_trajectory_is_the_reference_but_not_a_step(reports) -> None:
    report = reports["rosbag2"][0]
    assert len(report["steps"]) == 2
    # the last trajectory point (z 5.4) is held: the vehicle stayed at 5.0
    assert report["metrics"]["position_error.final"] == pytest.approx(0.4, abs=1e-6)
    assert report["metrics"]["position_error.max"] == pytest.approx(float(np.linalg.norm(TARGET - START)), rel=1e-6)


def test_windows_with_a_dropped_sample_are_resampled_for_the_fit() -> None:
    stamps = np.delete(np.arange(1501, dtype=np.int64) * DT_NS, [400, 401, 402])  # 30 ms missing
    s = np.interp(stamps * 1e-9, np.arange(1501) * 0.01, lagged_step(np.arange(1501) * 0.01, ZETA, WN))
    n = stamps.size
    position = np.outer(s, [1.0, 0.0, 0.0])
    level = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    trace = FlightTrace(stamps, position, level, np.tile([1.0, 0.0, 0.0], (n, 1)), level, ("pose",) * n,
                        np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    (step,) = detect_steps(trace, stamps * 1e-9)
    (axis,) = step.axes
    assert axis.resampled == pytest.approx(0.01)
    assert axis.figures["damping_ratio"] == pytest.approx(ZETA, abs=0.01)
    assert axis.figures["natural_frequency"] == pytest.approx(WN, rel=0.02)


# ---------------------------------------------------------------- episodes, topics, what flew
@pytest.mark.parametrize("kind", ["rosbag2", "mcap"])
def test_episodes_are_the_recorded_intervals(reports, kind: str) -> None:
    report = reports[kind][0]
    by_kind = {e["kind"]: e for e in report["episodes"]}
    assert len(report["episodes"]) == 3
    assert (by_kind["saturated"]["start"], by_kind["saturated"]["end"]) == pytest.approx((5.0, 6.0))
    assert by_kind["saturated"]["rotors"] == [3]
    assert (by_kind["infeasible"]["start"], by_kind["infeasible"]["end"]) == pytest.approx((5.5, 6.0))
    assert by_kind["infeasible"]["reasons"] == ["torque traded"]
    failsafe = by_kind["failsafe"]
    assert (failsafe["start"], failsafe["end"]) == pytest.approx((8.0, 9.5))
    assert failsafe["states"] == ["hold", "land"] and failsafe["methods"] == ["fallback"]
    assert failsafe["reasons"] == ["hold: torque_cmd stale", "land: hold time over"]
    m = report["metrics"]
    assert (m["saturated.seconds"], m["infeasible.seconds"], m["failsafe.seconds"]) == pytest.approx((1.0, 0.5, 1.5))
    assert m["failsafe.episodes"] == 1
    # the descent after the last odometry, stamped on another clock, is placed by its receive time, apart
    (after,) = report["episodes_after_odometry"]
    assert after["kind"] == "failsafe" and after["states"] == ["descent"] and after["open_ended"]
    assert (after["start"], after["end"]) == pytest.approx((30.2, 30.65), abs=1e-3)
    assert m["after_odometry.failsafe.seconds"] == pytest.approx(0.45, abs=1e-3)
    assert m["after_odometry.saturated.seconds"] == 0.0


def test_topic_counts_rates_and_gaps(reports) -> None:
    report = reports["rosbag2"][0]
    m = report["metrics"]
    assert m["odom.count"] == SAMPLES + 1 and m["odometry.samples"] == SAMPLES
    assert m["odom.rate"] == pytest.approx(SAMPLES / 30.0, rel=1e-3)
    assert m["odom.longest_gap"] == 0.0
    assert m["rotor_state.count"] == SAMPLES - 29
    assert m["rotor_state.longest_gap"] == pytest.approx(0.30, abs=1e-6)
    assert (m["setpoint_pose.count"], m["setpoint_trajectory.count"], m["allocation_status.count"]) == (2, 1,
                                                                                                      SAMPLES + 10)
    rows = {row["topic"]: row for row in report["topics"]}
    assert rows[f"{NS}/rotor_cmd"]["type"] == "hexrotor_msgs/msg/RotorCommand"
    assert m["duration"] == pytest.approx(30.0)


def test_what_flew_comes_from_the_bag(reports) -> None:
    flown = reports["mcap"][0]["flown"]
    assert flown["git_revision"] == "abc123"
    assert flown["airframe"]["name"] == "paper_hexrotor" and flown["airframe"]["source"] == "bag attachment airframe.yaml"
    assert flown["command_limits"]["max"] == [850.0] * ROTORS
    assert flown["command_limits"]["source"] == "allocator parameters in the bag"
    assert flown["parameters"]["allocator"] == {"allocation.method": "auto"}
    assert flown["parameters"]["attitude_controller"]["reference.mode"] == "step"
    other = reports["rosbag2"][0]["flown"]
    assert other["git_revision"] == "def456" and other["airframe"]["source"].startswith("default")
    assert other["command_limits"]["max"] == [900.0] * ROTORS and other["parameters"] == {}


def test_the_airframe_comes_from_the_bag_else_the_name_else_the_default(tmp_path: Path) -> None:
    from hexrotor_bringup.reporting.report import resolve_airframe
    from hexrotor_bringup.reporting.session_data import SessionData

    session = SessionData("bag", "mcap file", NS, {}, None)  # type: ignore[arg-type]
    variable = airframe_path("paper_hexrotor_variable_pitch").read_bytes()
    session.attachments["airframe.yaml"] = variable
    assert resolve_airframe(session, None, {})[0].rotor_kind == "variable_pitch"
    assert resolve_airframe(session, "paper_hexrotor", {})[0].rotor_kind == "fixed_pitch"  # the name wins
    session.attachments["airframe.yaml"] = b"airframe: {mass: -1}"
    flat = yaml.safe_load(variable)["/**"]["ros__parameters"]["airframe"]
    allocator = {"allocator": {f"airframe.{k}": v for k, v in flat.items()}}
    frame, source = resolve_airframe(session, None, allocator)
    assert frame.rotor_kind == "variable_pitch" and source.startswith("bag parameters")
    assert "not a usable airframe" in session.notes[-1]
    frame, source = resolve_airframe(session, None, {})
    assert frame.name == "paper_hexrotor" and source.startswith("default")


# ---------------------------------------------------------------- outputs
METRIC_NAMES = ["duration", "position_error.max", "position_error.final", "position_error.rms",
                "attitude_error_deg.max", "attitude_error_deg.final", "attitude_error_deg.rms",
                "saturated.seconds", "saturated.episodes", "infeasible.seconds", "failsafe.seconds",
                "failsafe.episodes", "steps.count", "step1.time", "step1.window", "step1.position_x.step",
                *(f"step1.position_x.{n}" for n in ("damping_ratio", "natural_frequency", "overshoot", "peak_time",
                                                     "settling_time", "rise_time", "steady_state_error")),
                "step2.attitude.natural_frequency", "odom.count", "odom.rate", "odom.longest_gap",
                "rotor_cmd.rate", "torque_cmd.longest_gap"]


def test_report_files_figures_and_metric_names(reports) -> None:
    report, directory = reports["mcap"]
    on_disk = json.loads((directory / "report.json").read_text())
    assert on_disk == report
    assert set(METRIC_NAMES) <= set(report["metrics"])
    assert all(v is None or isinstance(v, (int, float)) for v in report["metrics"].values())
    drawn = {f["name"]: f for f in report["figures"]}
    assert set(drawn) == {"position", "attitude", "errors", "rotor_commands", "rotor_tracking", "wrench",
                          "step_responses"}
    for figure in drawn.values():
        png = directory / figure["file"]
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000, figure
    markdown = (directory / "report.md").read_text()
    assert "## Steps" in markdown and "![Position setpoint vs estimate](position.png)" in markdown
    assert "step1.position_x.damping_ratio" in markdown and "hold → land" in markdown


def test_plotjuggler_layout_names_the_same_curves(reports) -> None:
    report, directory = reports["rosbag2"]
    root = ET.parse(directory / report["plotjuggler_layout"]).getroot()
    curves = {c.get("name") for c in root.iter("curve")}
    assert {f"{NS}/odom/pose/pose/position/x", f"{NS}/setpoint/pose/pose/position/x", f"{NS}/rotor_cmd/values[2]",
            f"{NS}/rotor_state/rotor_3/velocity", f"{NS}/allocation/status/achieved/force/z",
            f"{NS}/allocation/status/saturated[5]"} <= curves
    assert {t.get("tab_name") for t in root.iter("Tab")} >= {"position", "rotor tracking", "wrench"}


WALL_CLOCK_NS = 1_765_000_000_000_000_000  # a December 2025 epoch time


def on_wall_clock(message: tuple) -> tuple:
    """The message as a real vehicle would stamp it: odometry stamps and log times on the epoch clock."""
    topic, typename, log_ns, value = message
    if topic.endswith("/odom"):
        ns = value["header"]["stamp"]["sec"] * 1_000_000_000 + value["header"]["stamp"]["nanosec"]
        value = {**value, "header": header(ns + WALL_CLOCK_NS)}
    return topic, typename, log_ns + WALL_CLOCK_NS, value


def test_missing_topics_are_reported_and_the_rest_still_is(tmp_path: Path, flight: Flight) -> None:
    kept = [on_wall_clock(m) for m in flight.messages if m[0].endswith(("/odom", "/setpoint/pose")) and m[2] < 14e9]
    report = build_report(write_rosbag2(tmp_path / "bare", kept), tmp_path / "out")
    assert report["bag"]["time_origin_ns"] == WALL_CLOCK_NS  # times shown from the first odometry
    assert report["metrics"]["step1.time"] == pytest.approx(STEP_1_NS * 1e-9, abs=1e-6)
    assert set(report["missing_topics"]) == {"setpoint/trajectory", "rotor_cmd", "rotor_state", "allocation/status",
                                             "force_cmd", "torque_cmd"}
    skipped = {f["name"]: f["skipped"] for f in report["figures"] if f["file"] is None}
    assert skipped == {"rotor_commands": "no rotor_cmd", "rotor_tracking": "no rotor_cmd and no rotor_state",
                       "wrench": "no allocation/status"}
    m = report["metrics"]
    assert m["saturated.seconds"] is None and m["rotor_cmd.count"] == 0 and "rotor_cmd.rate" not in m
    assert m["step1.position_x.damping_ratio"] == pytest.approx(ZETA, abs=0.005)
    results = evaluate_criteria(m, [{"metric": "saturated.seconds", "max": 0.1}, {"metric": "rotor_cmd.rate", "min": 1}])
    assert [r.passed for r in results] == [False, False]
    assert "no value" in results[0].message and "not in the report" in results[1].message
    assert "missing topics" in (tmp_path / "out" / "report.md").read_text()


# ---------------------------------------------------------------- criteria
def test_evaluate_criteria() -> None:
    values = {"step1.position_x.damping_ratio": 0.69, "failsafe.seconds": 1.5, "step1.position_x.settling_time": math.inf}
    results = evaluate_criteria(values, [
        {"metric": "step1.position_x.damping_ratio", "min": 0.6, "max": 0.8},
        {"metric": "failsafe.seconds", "max": 0.0},
        {"metric": "step1.position_x.settling_time", "max": 10.0},
        {"metric": "step9.attitude.overshoot", "max": 0.2},
        {"metric": "failsafe.seconds", "min": 1.5},
    ])
    assert [r.passed for r in results] == [True, False, False, False, True]
    assert "above the maximum 0" in results[1].message and "not in the report" in results[3].message
    assert results[3].value is None and results[0].value == pytest.approx(0.69)
    with pytest.raises(ValueError, match="'metric'"):
        evaluate_criteria(values, [{"max": 1}])
    with pytest.raises(ValueError, match="must be a number"):
        evaluate_criteria(values, [{"metric": "failsafe.seconds", "max": "1"}])
    with pytest.raises(ValueError, match="unknown keys"):
        evaluate_criteria(values, [{"metric": "failsafe.seconds", "maximum": 1}])


def test_rise_time() -> None:
    t = np.linspace(0.0, 10.0, 10001)
    assert metrics.rise_time(t, 1.0 - np.exp(-t / 0.5)) == pytest.approx(0.5 * math.log(9.0), abs=1e-5)
    y = 3.0 - 2.0 * (1.0 - np.exp(-t))  # a step down from 3 to 1
    assert metrics.rise_time(t, y, 3.0, 1.0) == pytest.approx(math.log(9.0), abs=1e-5)
    assert metrics.rise_time(t, 0.5 * (1.0 - np.exp(-t))) == math.inf  # never reaches 90 %


# ---------------------------------------------------------------- the command
def test_cli_report_writes_the_report(bags: dict[str, Path], tmp_path: Path, capsys) -> None:
    assert hexrotor_main(["report", str(bags["rosbag2"]), "-o", str(tmp_path / "r"), "--no-figures"]) == 0
    assert "2 step(s)" in capsys.readouterr().out
    assert json.loads((tmp_path / "r" / "report.json").read_text())["metrics"]["steps.count"] == 2


def test_cli_missing_bag_and_help(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere"
    done = subprocess.run([sys.executable, "-m", "hexrotor_bringup.cli.main", "report", str(missing)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip() == f"hexrotor: {missing}: no such file or directory"
    helped = subprocess.run([sys.executable, "-m", "hexrotor_bringup.cli.main", "report", "--help"],
                            capture_output=True, text=True, timeout=120)
    assert helped.returncode == 0 and "rosbag2 directory" in helped.stdout and "--airframe" in helped.stdout

"""System test: `hexrotor record` beside the node set (`hexrotor up`, real time), as processes.

A recorder killed with SIGKILL leaves a bag that `hexrotor bag info` reads and `hexrotor bag
repair` completes, losing at most about a second (measured against an observer subscribed to the
same odometry). A recorder stopped with SIGTERM leaves a complete bag with every node's
parameters and the setpoint published before it started."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from hexrotor_bringup.node_set import NODE_NAMES
from hexrotor_bringup.recording.bag_files import recorded_counts
from hexrotor_bringup.recording.session_metadata import read_session_metadata
from hexrotor_control.nodes.common import RECORDED_STREAM_QOS, SETPOINT_QOS
from hexrotor_control.nodes.convert import pose_setpoint_to_msg, stamp_ns
from nav_msgs.msg import Odometry
from rosbags.highlevel import AnyReader

from conftest import wait_for

pytestmark = pytest.mark.system

ODOM_RATE = 200.0  # Hz, config/simulation.yaml control_rate
RECORDED_SECONDS = 4.0  # of odometry in the bag before the recorder is stopped
HOVER = ["-p", "simulator:start_hovering:=true", "-p", "simulator:simulation.initial_position:=[0.0,0.0,2.0]",
         "-p", "simulator:duration:=120"]  # the node set ends by itself whatever happens to the test


def _bag_odometry_stamps(bag: Path, topic: str) -> list[int]:
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [stamp_ns(reader.deserialize(raw, c.msgtype).header.stamp)
                for c, _, raw in reader.messages(connections=connections)]


def _hexrotor(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["hexrotor", *args], capture_output=True, text=True, timeout=120)


class Observer:
    """An rclpy node outside the vehicle namespace (the recorder never asks it for parameters)."""

    def __init__(self, context, namespace: str) -> None:
        from rclpy.experimental import EventsExecutor

        self.node = rclpy.create_node("recording_observer", context=context)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(self.node)
        self.odom: list[tuple[int, int]] = []  # (stamp ns, receive time ns)
        self.node.create_subscription(Odometry, f"{namespace}/odom", lambda m: self.odom.append(
            (stamp_ns(m.header.stamp), time.time_ns())), RECORDED_STREAM_QOS)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def spin_until(self, predicate, timeout: float, what: str, procs=()) -> None:
        """Spin, checking ``predicate`` every 0.1 s (it may read files: the observer must keep up)."""
        def check() -> bool:
            self.spin_for(0.1)
            for name, proc in procs:
                assert proc.poll() is None, f"{name} exited with {proc.returncode}"
            return predicate()
        wait_for(check, timeout, interval=0.0, what=what)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def test_a_killed_recorder_loses_at_most_about_a_second(processes, rclpy_context, ros_namespace, tmp_path) -> None:
    ns, bag = ros_namespace, tmp_path / "session"
    up = processes.start("up", ["hexrotor", "up", "--ns", ns, *HOVER])
    observer = Observer(rclpy_context, ns)
    try:
        observer.spin_until(lambda: len(observer.odom) > 20, 60.0, "odometry from the node set", [("up", up)])
        recorder = processes.start("record", ["hexrotor", "record", "-o", str(bag), "--namespace", ns])
        wanted = int(RECORDED_SECONDS * ODOM_RATE)
        observer.spin_until(lambda: recorded_counts(bag).get(f"{ns}/odom", 0) >= wanted, 60.0,
                            f"{RECORDED_SECONDS:g} s of odometry in the bag", [("up", up), ("record", recorder)])
        killed_at = time.time_ns()
        os.kill(recorder.pid, signal.SIGKILL)
        assert recorder.wait(timeout=10) == -signal.SIGKILL
        observer.spin_for(1.0)  # what was published before the kill, even if the observer lags
    finally:
        observer.close()

    info = _hexrotor("bag", "info", str(bag), "--json")
    assert info.returncode == 0, info.stderr
    figures = json.loads(info.stdout)
    assert not figures["complete"] and "no summary or footer" in figures["incomplete_reason"]
    odom_count = next(t["count"] for t in figures["topics"] if t["name"] == f"{ns}/odom")
    assert odom_count >= wanted
    text = _hexrotor("bag", "info", str(bag))
    assert f"Topic: {ns}/odom | Type: nav_msgs/msg/Odometry | Count: {odom_count}" in text.stdout
    assert "incomplete" in text.stdout and "hexrotor bag repair" in text.stdout

    repaired = _hexrotor("bag", "repair", str(bag))
    assert repaired.returncode == 0, repaired.stderr
    assert f"{ns}/odom [nav_msgs/msg/Odometry]: {odom_count}" in repaired.stdout
    assert (bag / f"{bag.name}_0.mcap.damaged").is_file()
    in_bag = _bag_odometry_stamps(bag, f"{ns}/odom")
    assert len(in_bag) == odom_count

    # Loss: the samples published while the recorder was recording (from the bag's first sample to
    # the kill) that the observer has and the bag has not. Publish time = stamp + offset, the offset
    # (sim time -> wall time, real-time mode) taken from the fastest delivery in the last second.
    recent = [(stamp, received) for stamp, received in observer.odom if killed_at - 1e9 <= received <= killed_at]
    offset = min(received - stamp for stamp, received in recent)
    window = {stamp for stamp, _ in observer.odom if in_bag[0] <= stamp and stamp + offset <= killed_at}
    lost = window - set(in_bag)
    lost_s = len(lost) / ODOM_RATE
    print(f"kill -9 after {len(in_bag) / ODOM_RATE:.2f} s of odometry: {len(lost)} of {len(window)} samples the "
          f"observer saw are not in the bag ({lost_s:.3f} s worth)")
    assert len(window) >= wanted
    assert lost_s <= 1.0, f"the killed recorder lost {lost_s:.2f} s of odometry"
    assert len(set(in_bag) - {stamp for stamp, _ in observer.odom}) <= 0.01 * len(in_bag)  # the same stream

    # What is left is reportable: `hexrotor report` on the repaired bag.
    reported = _hexrotor("report", str(bag), "-o", str(tmp_path / "report"))
    assert reported.returncode == 0, reported.stderr
    metrics = json.loads((tmp_path / "report" / "report.json").read_text())["metrics"]
    assert metrics["odometry.samples"] == odom_count
    assert metrics["position_error.max"] < 0.05  # hovering at its start throughout
    assert (tmp_path / "report" / "position.png").stat().st_size > 10_000


def test_a_stopped_recorder_leaves_a_complete_bag_with_what_flew(processes, rclpy_context, ros_namespace,
                                                                 tmp_path) -> None:
    ns, bag = ros_namespace, tmp_path / "session"
    up = processes.start("up", ["hexrotor", "up", "--ns", ns, *HOVER])
    observer = Observer(rclpy_context, ns)
    try:
        observer.spin_until(lambda: len(observer.odom) > 20, 60.0, "odometry from the node set", [("up", up)])
        setpoint = observer.node.create_publisher(PoseStamped, f"{ns}/setpoint/pose", SETPOINT_QOS)
        setpoint.publish(pose_setpoint_to_msg([0.5, -0.25, 2.0], None, time.time_ns()))  # before the recorder starts
        recorder = processes.start("record", ["hexrotor", "record", "-o", str(bag), "--namespace", ns,
                                              "--airframe", "paper_hexrotor"])
        observer.spin_until(lambda: "stored the parameters of 4 node(s)" in processes.log("record")
                            and recorded_counts(bag).get(f"{ns}/odom", 0) >= 100
                            and recorded_counts(bag).get(f"{ns}/setpoint/pose", 0) == 1, 60.0,
                            "the parameters, odometry and the setpoint in the bag",
                            [("up", up), ("record", recorder)])
        os.kill(recorder.pid, signal.SIGTERM)
        assert recorder.wait(timeout=20) == 0, processes.log("record")
    finally:
        observer.close()

    log = processes.log("record")
    assert "Traceback" not in log
    assert re.search(rf"bag {re.escape(str(bag))}: \d+ messages on \d+ topics", log)  # the summary
    with AnyReader([bag]) as reader:  # complete: no repair needed
        topics = {c.topic: c for c in reader.connections}
        assert reader.message_count > 0
        pose_connection = topics[f"{ns}/setpoint/pose"]
        poses = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=[pose_connection])]
    assert len(poses) == 1
    assert np.allclose([poses[0].pose.position.x, poses[0].pose.position.y, poses[0].pose.position.z],
                       [0.5, -0.25, 2.0])
    assert {f"{ns}/{t}" for t in ("odom", "rotor_cmd", "force_cmd", "torque_cmd", "allocation/status")} <= set(topics)

    session = read_session_metadata(bag)
    assert set(session["parameters"]) == set(NODE_NAMES)
    assert session["parameters"]["simulator"]["control_rate"] == ODOM_RATE
    assert session["parameters"]["simulator"]["start_hovering"] is True
    assert "airframe.mass" in session["parameters"]["allocator"]
    assert "airframe:" in session["airframe_yaml"]
    custom = session["custom_data"]
    assert custom["hexrotor.airframe"] == "paper_hexrotor" and custom["hexrotor.namespace"] == ns
    assert re.fullmatch(r"[0-9a-f]{40}|unknown", custom["hexrotor.git_revision"])
    assert custom["hexrotor.command_line"].startswith("hexrotor record -o")
    info = json.loads(_hexrotor("bag", "info", str(bag), "--json").stdout)
    assert info["complete"] and info["has_summary"]

"""System test: the four nodes as separate processes (`hexrotor up`, real time), a setpoint sent
from the command line (`hexrotor setpoint`), and the vehicle gets there and holds.

The vehicle starts on the ground, as a real one does (the allocator sends nothing until every
input is fresh, and the simulator keeps the rotors stopped until then): the setpoint is a
take-off to a point 2.5 m up and across."""
from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest
import rclpy
from hexrotor_control.nodes.common import STREAM_QOS
from hexrotor_control.nodes.convert import odom_from_msg
from nav_msgs.msg import Odometry

from conftest import wait_for

pytestmark = pytest.mark.system

START = [0.0, 0.0, 0.0]
TARGET = np.array([1.0, -0.5, 2.5])


def test_node_set_flies_to_a_command_line_setpoint_and_holds(processes, rclpy_context, ros_namespace) -> None:
    NS = ros_namespace  # noqa: N806 (the vehicle namespace, as in the other system tests)
    up = processes.start("up", ["hexrotor", "up", "--ns", NS])
    node = rclpy.create_node("observer", namespace=NS, context=rclpy_context)
    executor = rclpy.executors.SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    latest: list[np.ndarray] = []
    node.create_subscription(Odometry, "odom", lambda m: latest.append(odom_from_msg(m)[1].position), STREAM_QOS)

    def spin_until(predicate, timeout, what):
        def check():
            executor.spin_once(timeout_sec=0.02)
            assert up.poll() is None, f"hexrotor up exited with {up.returncode}\n{processes.dump_logs()}"
            return predicate()
        wait_for(check, timeout, interval=0.0, what=what)

    spin_until(lambda: len(latest) > 20, 30.0, "odometry from the simulator")
    hover = latest[-1]  # resting on the ground at the start
    assert np.linalg.norm(hover - START) < 1e-6, f"the vehicle should rest on the ground, is at {hover}"

    sent = subprocess.run(["hexrotor", "setpoint", "--ns", NS, "--position", *map(str, TARGET)],
                          capture_output=True, text=True, timeout=60)
    assert sent.returncode == 0, sent.stderr
    assert "2 subscriber(s)" in sent.stdout  # both controllers

    arrived_at: list[float] = []

    def settled_for_two_seconds() -> bool:
        near = np.linalg.norm(latest[-1] - TARGET) < 0.03
        if not near:
            arrived_at.clear()
        elif not arrived_at:
            arrived_at.append(time.monotonic())
        return bool(arrived_at) and time.monotonic() - arrived_at[0] > 2.0

    spin_until(settled_for_two_seconds, 45.0, "the vehicle to reach the setpoint and hold it for 2 s")
    held = np.array(latest[-100:])
    assert np.max(np.linalg.norm(held - TARGET, axis=1)) < 0.03

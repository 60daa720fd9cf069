"""Fly one maneuver with the node set as separate processes (DDS), and record the odometry.

Used by `make demo` and the system tests. Determinism: controllers and allocator start first
and receive the setpoint (transient-local) before the simulator starts, so every run begins at
sim time 0 with the same inputs; in lockstep the run is then bit-for-bit repeatable.
"""
from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import airframe_path
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.common import RECORDED_STREAM_QOS, SETPOINT_QOS
from hexrotor_control.nodes.convert import odom_from_msg, pose_setpoint_to_msg, rotor_state_from_msg, stamp_ns
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from sensor_msgs.msg import JointState

from hexrotor_bringup.analysis.scenarios import START, attitude_step_target
from hexrotor_bringup.processes import stop_process_groups


@dataclass(frozen=True)
class Flight:
    label: str
    airframe: str
    step: np.ndarray
    attitude_step: bool
    params: tuple[str, ...]  # NODE:NAME:=VALUE for hexrotor up
    duration: float  # s of simulated time


def _up(only: list[str], airframe: str, params: list[str], namespace: str, log) -> subprocess.Popen:
    argv = ["hexrotor", "up", "--ns", namespace, "--airframe", airframe, "--only", *only]
    for item in params:
        argv += ["-p", item]
    return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    stop_process_groups([proc], grace=15.0)


def fly_node_set(flight: Flight, namespace: str, log, mode: str = "lockstep") -> dict[str, np.ndarray]:
    """Fly ``flight`` under ``namespace``; node output to ``log``; returns the odometry trace (one sample per
    stamp: time, position, velocity, attitude, angular velocity) and the first and last rotor states."""
    airframe = load_airframe(airframe_path(flight.airframe))
    target_attitude = attitude_step_target(airframe) if flight.attitude_step else level_attitude(0.0, airframe)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("demo", namespace=namespace, context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    # By stamp, the first copy kept: a republished sample (lockstep) is one sample.
    samples: dict[int, VehicleState] = {}
    node.create_subscription(Odometry, "odom", lambda m: samples.setdefault(*odom_from_msg(m)), RECORDED_STREAM_QOS)
    rotors: dict[int, np.ndarray] = {}  # actual rotor states (rad/s, or pitch rad)
    pitch = airframe.rotor_kind == "variable_pitch"
    node.create_subscription(JointState, "rotor_state", lambda m: rotors.setdefault(
        stamp_ns(m.header.stamp), rotor_state_from_msg(m, airframe)), RECORDED_STREAM_QOS)
    setpoint = node.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
    setpoint.publish(pose_setpoint_to_msg(START + flight.step, target_attitude))
    params = [*flight.params, f"simulator:duration:={flight.duration}", f"simulator:mode:={mode}",
              "simulator:start_hovering:=true", "simulator:start_subscribers:=4",
              f"simulator:simulation.initial_position:=[{START[0]},{START[1]},{START[2]}]"]
    chain = _up(["position_controller", "attitude_controller", "allocator"], flight.airframe, params, namespace, log)
    simulator = None
    try:
        _spin_until(executor, lambda: setpoint.get_subscription_count() >= 2, 60.0, "controllers to subscribe")
        # Both controllers hold the setpoint (reliable: acknowledged) before the first odometry exists.
        if not setpoint.wait_for_all_acked(Duration(seconds=60.0)):
            raise RuntimeError("the controllers did not acknowledge the setpoint")
        simulator = _up(["simulator"], flight.airframe, params, namespace, log)
        deadline = time.monotonic() + 120.0 + 20.0 * flight.duration
        while simulator.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if simulator.poll() is None:
            raise RuntimeError("simulator did not finish in time")
        last = round(flight.duration * 1e9)  # the simulator exits once it has published this stamp
        _spin_until(executor, lambda: samples and max(samples) >= last and rotors and max(rotors) >= last, 30.0,
                    "the last odometry sample")
    finally:
        if simulator is not None:
            _stop(simulator)
        _stop(chain)
        node.destroy_node()
        context.try_shutdown()
    stamps = sorted(samples)
    states = [samples[s] for s in stamps]
    return {"rotor_start": rotors[min(rotors)] if rotors else None, "rotor_end": rotors[max(rotors)] if rotors else None,
            "rotor_unit": "rad" if pitch else "rad/s", "time": np.array(stamps) * 1e-9,
            "position": np.array([s.position for s in states]), "velocity": np.array([s.velocity for s in states]),
            "attitude": np.array([s.attitude for s in states]),
            "angular_velocity": np.array([s.angular_velocity for s in states]), "target_attitude": target_attitude}


def _spin_until(executor, predicate, timeout: float, what: str | None) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            if what:
                raise RuntimeError(f"timed out waiting for {what}")
            return
        executor.spin_once(timeout_sec=0.02)

#!/usr/bin/env python3
"""make demo: fly the paper's Sec. VIII maneuvers with the node set in lockstep simulation.

The nodes run as separate processes talking DDS (`hexrotor up`); this script publishes the
setpoint, records the odometry, and prints measured vs paper vs linear-theory figures.
Determinism: controllers and allocator start first and receive the setpoint (transient-local)
before the simulator starts, so every run begins at sim time 0 with the same inputs.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from hexrotor_control.airframe import load_airframe
from hexrotor_control.config_paths import airframe_path
from hexrotor_control.linear_theory import attitude_loop, translational_loop
from hexrotor_control.ros_common import SETPOINT_QOS, STREAM_QOS
from hexrotor_control.ros_convert import fill_quaternion, odom_from_msg, stamp_ns
from hexrotor_sim.scenarios import (START, TRANSLATION_STEP, attitude_error_angle, attitude_step_target, level,
                                    step_axis)


@dataclass(frozen=True)
class Flight:
    label: str
    airframe: str
    step: np.ndarray
    attitude_step: bool
    params: tuple[str, ...]  # NODE:NAME:=VALUE for hexrotor up
    duration: float


FLIGHTS = (
    Flight("VIII.B translation step", "paper_hexrotor", TRANSLATION_STEP, False,
           ("attitude_controller:reference.mode:=step",), 15.0),
    Flight("VIII.C attitude step, bidirectional", "paper_hexrotor_variable_pitch", np.zeros(3), True,
           ("attitude_controller:reference.mode:=step",), 20.0),
    Flight("VIII.C one-directional, plain eq. 43 (clipped)", "paper_hexrotor", np.zeros(3), True,
           ("attitude_controller:reference.mode:=step", "allocator:allocation.method:=exact"), 20.0),
    Flight("VIII.C one-directional, (a) prioritized", "paper_hexrotor", np.zeros(3), True,
           ("attitude_controller:reference.mode:=step", "allocator:allocation.method:=auto"), 20.0),
    Flight("VIII.C one-directional, (b) slew reference", "paper_hexrotor", np.zeros(3), True,
           ("attitude_controller:reference.mode:=slew", "allocator:allocation.method:=auto"), 20.0),
)


def _up(only: list[str], airframe: str, params: list[str], namespace: str, log) -> subprocess.Popen:
    argv = ["hexrotor", "up", "--ns", namespace, "--airframe", airframe, "--only", *only]
    for item in params:
        argv += ["-p", item]
    return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def fly(flight: Flight, namespace: str, log) -> dict[str, np.ndarray]:
    airframe = load_airframe(airframe_path(flight.airframe))
    target_attitude = attitude_step_target(airframe) if flight.attitude_step else level(airframe)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("demo", namespace=namespace, context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    samples: list[tuple[int, np.ndarray, np.ndarray]] = []
    node.create_subscription(Odometry, "odom", lambda m: samples.append(_sample(m)), STREAM_QOS)
    setpoint = node.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
    msg = PoseStamped()
    msg.header.frame_id = "odom"
    p = START + flight.step
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
    fill_quaternion(msg.pose.orientation, target_attitude)
    setpoint.publish(msg)
    params = [*flight.params, f"simulator:duration:={flight.duration}", "simulator:mode:=lockstep",
              "simulator:start_hovering:=true",
              f"simulator:simulation.initial_position:=[{START[0]},{START[1]},{START[2]}]"]
    chain = _up(["position_controller", "attitude_controller", "allocator"], flight.airframe, params, namespace, log)
    simulator = None
    try:
        _spin_until(executor, lambda: setpoint.get_subscription_count() >= 2, 20.0, "controllers to subscribe")
        _spin_until(executor, lambda: False, 0.5, None)  # let the transient-local setpoint be delivered
        simulator = _up(["simulator"], flight.airframe, params, namespace, log)
        deadline = time.monotonic() + 60.0 + 10.0 * flight.duration
        while simulator.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        _spin_until(executor, lambda: False, 0.3, None)
        if simulator.poll() is None:
            raise RuntimeError("simulator did not finish in time")
    finally:
        if simulator is not None:
            _stop(simulator)
        _stop(chain)
        node.destroy_node()
        context.try_shutdown()
    t = np.array([s[0] for s in samples]) * 1e-9
    order = np.argsort(t, kind="stable")
    return {"time": t[order], "position": np.array([s[1] for s in samples])[order],
            "attitude": np.array([s[2] for s in samples])[order], "target_attitude": target_attitude}


def _sample(msg: Odometry) -> tuple[int, np.ndarray, np.ndarray]:
    _, state = odom_from_msg(msg)
    return stamp_ns(msg.header.stamp), state.position, state.attitude


def _spin_until(executor, predicate, timeout: float, what: str | None) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            if what:
                raise RuntimeError(f"timed out waiting for {what}")
            return
        executor.spin_once(timeout_sec=0.02)


def report(flight: Flight, trace: dict[str, np.ndarray]) -> list[str]:
    t, position, attitude = trace["time"], trace["position"], trace["attitude"]
    lines = [f"\n## {flight.label} ({flight.airframe}; {len(t)} odometry samples to t = {t[-1]:.2f} s)"]
    if not flight.attitude_step:
        theory = translational_loop()
        lines.append("| axis | zeta | omega_n rad/s | overshoot % | peak s | settling 2 % s | ss error m |")
        lines.append("|---|---|---|---|---|---|---|")
        for axis, name in ((0, "X"), (1, "Y")):
            r = step_axis(t, position[:, axis], START[axis], START[axis] + flight.step[axis])
            lines.append(f"| {name} measured | {r.damping_ratio:.3f} | {r.natural_frequency:.3f} | {100 * r.overshoot:.1f}"
                         f" | {r.peak_time:.2f} | {r.settling_time:.2f} | {r.steady_state_error:.1e} |")
        lines.append(f"| paper | 0.69 | 1.4 | | | | |")
        lines.append(f"| linear theory (with 0.1 s lag) | {theory.damping_ratio:.3f} | {theory.natural_frequency:.3f}"
                     f" | {100 * theory.overshoot:.1f} | | | |")
        lines.append(f"largest Z deviation {1000 * np.max(np.abs(position[:, 2] - START[2])):.2f} mm; largest attitude"
                     f" deviation {np.degrees(attitude_error_angle(attitude, trace['target_attitude']).max()):.4f} deg")
    else:
        error = attitude_error_angle(attitude, trace["target_attitude"])
        angle0 = float(error[0])
        deviation = np.linalg.norm(position - START, axis=1)
        after10 = error[t >= 10.0]
        r = step_axis(t, angle0 - error, 0.0, angle0)
        theory = attitude_loop()
        lines.append(f"| zeta | omega_n rad/s | overshoot % | attitude error after 10 s (max) | final attitude error |"
                     f" peak position deviation | final position deviation | max Z deviation |")
        lines.append("|---|---|---|---|---|---|---|---|")
        lines.append(f"| {r.damping_ratio:.3f} | {r.natural_frequency:.3f} | {100 * r.overshoot:.1f} |"
                     f" {np.degrees(after10.max()) if after10.size else float('nan'):.3f} deg | {np.degrees(error[-1]):.4f} deg |"
                     f" {deviation.max():.3f} m at {t[np.argmax(deviation)]:.2f} s | {deviation[-1]:.4f} m |"
                     f" {np.max(np.abs(position[:, 2] - START[2])):.4f} m |")
        lines.append(f"paper: zeta 0.25, omega_n 1.85; linear theory (with lag) zeta {theory.damping_ratio:.3f},"
                     f" omega_n {theory.natural_frequency:.3f}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", type=int, nargs="+", help="flight numbers to fly (1-5), default all")
    parser.add_argument("--log", default="ros2_ws/log/demo_nodes.log", help="node output goes here")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 40))
    os.makedirs(os.path.dirname(args.log), exist_ok=True)
    chosen = [f for i, f in enumerate(FLIGHTS, 1) if not args.only or i in args.only]
    print(f"# hexrotor demo: the paper's Sec. VIII maneuvers, node set in lockstep (node logs: {args.log})")
    with open(args.log, "wb") as log:
        for index, flight in enumerate(chosen):
            started = time.monotonic()
            trace = fly(flight, f"/demo{index}", log)
            for line in report(flight, trace):
                print(line)
            print(f"(flown in {time.monotonic() - started:.1f} s wall)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

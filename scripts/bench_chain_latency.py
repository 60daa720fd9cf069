#!/usr/bin/env python3
"""Benchmark: control-chain latency (odometry -> rotor_cmd) and achieved rate, real-time mode.

The node set runs as separate processes (`hexrotor up`, real time, default control rate). An
observer process subscribes to `odom` and `rotor_cmd`; the allocator stamps each rotor_cmd with
the odometry stamp it answers, so latency = arrival of rotor_cmd(s) - arrival of odom(s), both
on the observer's monotonic clock (the chain: simulator -> 2 controllers -> allocator, 2 DDS hops
after the odometry). Baseline in the same run: one in-process DDS hop (publish -> callback of an
Odometry in the observer), measured the same way; the ratios are the portable numbers.
Writes docs/benchmarks/chain_latency.md.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import rclpy
from hexrotor_bringup.processes import stop_process_groups
from hexrotor_control.nodes.common import STREAM_QOS
from hexrotor_control.nodes.convert import stamp_ns
from nav_msgs.msg import Odometry

from hexrotor_msgs.msg import RotorCommand

ROOT = Path(__file__).resolve().parents[1]


def percentiles(values: list[float]) -> tuple[float, float, float]:
    array = np.asarray(values) * 1e3
    return float(np.median(array)), float(np.percentile(array, 99)), float(array.max())


def measure_baseline(node, executor, samples: int = 2000) -> list[float]:
    """One in-process DDS hop: publish an Odometry, time until its callback runs."""
    arrivals: dict[int, float] = {}
    node.create_subscription(Odometry, "bench/baseline", lambda m: arrivals.setdefault(
        stamp_ns(m.header.stamp), time.monotonic()), STREAM_QOS)
    pub = node.create_publisher(Odometry, "bench/baseline", STREAM_QOS)
    deadline = time.monotonic() + 10
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    latencies = []
    msg = Odometry()
    for k in range(1, samples + 1):
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0, k
        sent = time.monotonic()
        pub.publish(msg)
        until = time.monotonic() + 1.0
        while k not in arrivals and time.monotonic() < until:
            executor.spin_once(timeout_sec=0.001)
        if k in arrivals:
            latencies.append(arrivals[k] - sent)
    return latencies


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time measured (default 20)")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/chain_latency.md"))
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(80 + os.getpid() % 20))
    ns = "/bench"
    up = subprocess.Popen(["hexrotor", "up", "--ns", ns, "-p", "simulator:start_hovering:=true",
                           "-p", "simulator:simulation.initial_position:=[0.0,0.0,2.0]"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    rclpy.init()
    node = rclpy.create_node("bench_observer", namespace=ns)
    try:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    except ImportError:
        executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    odom_arrival: dict[int, float] = {}
    cmd_arrival: dict[int, float] = {}
    node.create_subscription(Odometry, "odom", lambda m: odom_arrival.setdefault(stamp_ns(m.header.stamp),
                                                                                   time.monotonic()), STREAM_QOS)
    node.create_subscription(RotorCommand, "rotor_cmd", lambda m: cmd_arrival.setdefault(
        stamp_ns(m.header.stamp), time.monotonic()), STREAM_QOS)
    try:
        deadline = time.monotonic() + 60
        while len(cmd_arrival) < 50 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if up.poll() is not None:
                raise RuntimeError(f"hexrotor up exited with {up.returncode}")
        if len(cmd_arrival) < 50:
            raise RuntimeError("no rotor commands from the node set within 60 s")
        odom_arrival.clear()
        cmd_arrival.clear()
        start = time.monotonic()
        while time.monotonic() - start < args.seconds:
            executor.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - start
        odom_rate = len(odom_arrival) / elapsed
        cmd_rate = len(cmd_arrival) / elapsed
        stamps = sorted(set(odom_arrival) | set(cmd_arrival))
        period_ns = min(np.diff(stamps)) if len(stamps) > 1 else 1
        produced_rate = ((stamps[-1] - stamps[0]) / period_ns + 1) / elapsed  # samples the simulator made
        chain = [cmd_arrival[s] - odom_arrival[s] for s in cmd_arrival if s in odom_arrival]
        answered = len(chain) / max(1, len(odom_arrival))
        baseline = measure_baseline(node, executor)
    finally:
        stop_process_groups([up], grace=15.0)
        node.destroy_node()
        rclpy.try_shutdown()
    c50, c99, cmax = percentiles(chain)
    b50, b99, bmax = percentiles(baseline)
    lines = [
        "# Control-chain latency (odometry -> rotor_cmd), real-time mode",
        "",
        f"Command: `python3 scripts/bench_chain_latency.py --seconds {args.seconds:g}` (after `source ros2_ws/activate`).",
        "The node set runs as 4 processes (`hexrotor up`, real time); latency is measured on the observer's clock",
        "from the arrival of odometry sample s to the arrival of the rotor_cmd stamped s.",
        "",
        "| measure | median ms | p99 ms | max ms | samples |",
        "|---|---:|---:|---:|---:|",
        f"| chain: odom -> 2 controllers -> allocator -> rotor_cmd | {c50:.3f} | {c99:.3f} | {cmax:.3f} | {len(chain)} |",
        f"| baseline: one in-process DDS hop (same run) | {b50:.3f} | {b99:.3f} | {bmax:.3f} | {len(baseline)} |",
        f"| ratio chain / baseline | {c50 / b50:.1f}x | {c99 / b99:.1f}x | | |",
        "",
        f"Achieved control rate (odometry samples the simulator produced per wall second, from their stamps):"
        f" {produced_rate:.1f} Hz at a configured 200 Hz. Received by the observer: odometry {odom_rate:.1f} Hz,"
        f" rotor_cmd {cmd_rate:.1f} Hz; of the odometry samples it received, {100 * answered:.1f} % were answered.",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

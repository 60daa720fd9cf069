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
from dataclasses import dataclass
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


NODE_SET_ARGS = ["-p", "simulator:start_hovering:=true", "-p", "simulator:simulation.initial_position:=[0.0,0.0,2.0]"]


def start_node_set(ns: str) -> subprocess.Popen:
    """`hexrotor up` in real time, hovering at 2 m, as its own process group."""
    return subprocess.Popen(["hexrotor", "up", "--ns", ns, *NODE_SET_ARGS],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)


def create_observer(ns: str):
    """``(node, executor)``: the observer node in ``ns`` on an EventsExecutor (rclpy initialised here)."""
    rclpy.init()
    node = rclpy.create_node("bench_observer", namespace=ns)
    try:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    except ImportError:
        executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    return node, executor


@dataclass
class ChainSample:
    """One measurement window: chain latencies (s) and rates."""

    chain: list[float]
    odom_rate: float  # Hz received by the observer
    cmd_rate: float
    produced_rate: float  # Hz the simulator produced, from the stamps
    answered: float  # share of the received odometry samples answered by a rotor_cmd


class ChainProbe:
    """Arrival times (observer's monotonic clock) of `odom` and `rotor_cmd`, by stamp."""

    def __init__(self, node, executor) -> None:
        self.executor = executor
        self.odom_arrival: dict[int, float] = {}
        self.cmd_arrival: dict[int, float] = {}
        node.create_subscription(Odometry, "odom", lambda m: self.odom_arrival.setdefault(
            stamp_ns(m.header.stamp), time.monotonic()), STREAM_QOS)
        node.create_subscription(RotorCommand, "rotor_cmd", lambda m: self.cmd_arrival.setdefault(
            stamp_ns(m.header.stamp), time.monotonic()), STREAM_QOS)

    def wait_for_commands(self, up: subprocess.Popen, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while len(self.cmd_arrival) < 50 and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if up.poll() is not None:
                raise RuntimeError(f"hexrotor up exited with {up.returncode}")
        if len(self.cmd_arrival) < 50:
            raise RuntimeError(f"no rotor commands from the node set within {timeout:g} s")

    def measure(self, seconds: float) -> ChainSample:
        self.odom_arrival.clear()
        self.cmd_arrival.clear()
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            self.executor.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - start
        odom_arrival, cmd_arrival = self.odom_arrival, self.cmd_arrival
        stamps = sorted(set(odom_arrival) | set(cmd_arrival))
        period_ns = min(np.diff(stamps)) if len(stamps) > 1 else 1
        produced_rate = ((stamps[-1] - stamps[0]) / period_ns + 1) / elapsed  # samples the simulator made
        chain = [cmd_arrival[s] - odom_arrival[s] for s in cmd_arrival if s in odom_arrival]
        return ChainSample(chain, len(odom_arrival) / elapsed, len(cmd_arrival) / elapsed, produced_rate,
                           len(chain) / max(1, len(odom_arrival)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time measured (default 20)")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/chain_latency.md"))
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(80 + os.getpid() % 20))
    ns = "/bench"
    up = start_node_set(ns)
    node, executor = create_observer(ns)
    probe = ChainProbe(node, executor)
    try:
        probe.wait_for_commands(up)
        sample = probe.measure(args.seconds)
        chain, odom_rate, cmd_rate = sample.chain, sample.odom_rate, sample.cmd_rate
        produced_rate, answered = sample.produced_rate, sample.answered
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
        machine_line(),
    ]
    publish(lines, args.out)
    return 0


def machine_line() -> str:
    """The closing line of every benchmark table: where and when it was measured."""
    return (f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
            f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC.")


def publish(lines: list[str], out: str | Path) -> None:
    """Print a benchmark's table and write it to ``out`` (docs/benchmarks/...)."""
    text = "\n".join(lines) + "\n"
    print(text)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(text)


if __name__ == "__main__":
    sys.exit(main())

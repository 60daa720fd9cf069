#!/usr/bin/env python3
"""Benchmark: the lockstep node chain through DDS against a bare rclpy lockstep chain, real-time factor.

The node set (`hexrotor up`: simulator + 2 controllers + allocator, separate processes) flies the
paper's VIII.B translation step in lockstep for ``--seconds`` of simulated time at 200 Hz: the
simulator publishes sample k+1 as soon as the rotor_cmd answering sample k arrives. An observer
takes the odometry and measures the wall time from the first to the last sample. Baseline in the
same run: a bare rclpy lockstep chain of the same topology (scripts/bare_chain_node.py: a source
publishing the next Odometry when the RotorCommand answering the last arrives -> two relays -> a
joiner; same messages, QoS and executor loop, no work), the same number of steps, measured the same
way. Their ratio is the portable number. Writes docs/benchmarks/lockstep.md.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_chain_latency, beside this file
from bench_chain_latency import BARE_CHAIN, ChainProbe, create_observer, machine_line, publish  # noqa: E402
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP  # noqa: E402
from hexrotor_bringup.processes import stop_process_groups  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RATE = 200.0  # Hz, the simulator's default control rate
WATCHDOGS = ("position_controller:odom_timeout:=2.0", "attitude_controller:odom_timeout:=2.0",
             "allocator:odom_timeout:=2.0", "allocator:wrench_timeout:=2.0", "allocator:failsafe.progress_timeout:=2.0")


def _xyz(v) -> str:
    return "[" + ",".join(f"{float(x):g}" for x in v) + "]"


def start_node_set(ns: str, seconds: float) -> subprocess.Popen:
    """VIII.B in lockstep: hovering at the start point, the setpoint the step away (the node set's parameters)."""
    target = START + TRANSLATION_STEP
    params = ["simulator:mode:=lockstep", f"simulator:duration:={seconds:g}", "simulator:start_subscribers:=4",
              "simulator:start_hovering:=true", f"simulator:simulation.initial_position:={_xyz(START)}", *WATCHDOGS]
    argv = ["hexrotor", "up", "--ns", ns]
    for p in params:
        argv += ["-p", p]
    up = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    setpoint = subprocess.Popen(["hexrotor", "setpoint", "--ns", ns, "--position", *(f"{x:g}" for x in target)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    return up, setpoint


def start_bare_chain(ns: str, steps: int) -> subprocess.Popen:
    ros = f"--ros-args -r __ns:={ns}"
    py = f"{sys.executable} {BARE_CHAIN}"
    script = (f"{py} joiner {ros} & {py} relay --output force_cmd {ros} & {py} relay --output torque_cmd {ros} & "
              f"{py} source --rate {RATE:g} --lockstep {steps} --subscribers 3 {ros} & wait")
    return subprocess.Popen(["bash", "-c", script], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)


def lockstep_wall(probe: ChainProbe, steps: int, process: subprocess.Popen, timeout: float) -> tuple[float, int]:
    """(wall s, steps) from the first to the last odometry sample the observer took, on its clock; the
    steps from the samples' stamps (a sample the observer missed still counts). Waits for ``steps``
    samples, or for the chain to end (its process gone, nothing new for 2 s), at most ``timeout``."""
    probe.odom_arrival.clear()
    deadline = time.monotonic() + timeout
    last_new, count = time.monotonic(), 0
    while len(probe.odom_arrival) < steps and time.monotonic() < deadline:
        probe.executor.spin_once(timeout_sec=0.05)
        if len(probe.odom_arrival) != count:
            last_new, count = time.monotonic(), len(probe.odom_arrival)
        elif process.poll() is not None and time.monotonic() - last_new > 2.0:
            break
    if len(probe.odom_arrival) < 2:
        raise RuntimeError(f"only {len(probe.odom_arrival)} lockstep samples within {timeout:g} s")
    stamps = sorted(probe.odom_arrival)
    arrivals = sorted(probe.odom_arrival.values())
    period_ns = round(1e9 / RATE)
    return arrivals[-1] - arrivals[0], round((stamps[-1] - stamps[0]) / period_ns)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=15.0, help="simulated seconds (default 15: VIII.B)")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/lockstep.md"))
    args = parser.parse_args()
    if args.seconds <= 0:
        parser.error("--seconds: positive")
    os.environ.setdefault("ROS_DOMAIN_ID", str(60 + os.getpid() % 20))
    steps = round(args.seconds * RATE)  # samples 1..steps (the node set's first is at t = 0: one more)
    node, executor = create_observer("/bench_lockstep")
    probe = ChainProbe(node, executor)
    import rclpy

    bare_node = rclpy.create_node("bench_observer", namespace="/bare_lockstep")
    executor.add_node(bare_node)
    bare_probe = ChainProbe(bare_node, executor)
    try:
        up, setpoint = start_node_set("/bench_lockstep", args.seconds)
        try:
            project, project_steps = lockstep_wall(probe, steps + 1, up, 120.0 + 20.0 * args.seconds)
        finally:
            stop_process_groups([setpoint, up], grace=15.0)
        bare_chain = start_bare_chain("/bare_lockstep", steps)
        try:
            bare, bare_steps = lockstep_wall(bare_probe, steps, bare_chain, 120.0 + 20.0 * args.seconds)
        finally:
            stop_process_groups([bare_chain], grace=15.0)
    finally:
        node.destroy_node()
        bare_node.destroy_node()
        rclpy.try_shutdown()
    project_step, bare_step = project / project_steps, bare / bare_steps
    lines = [
        "# Lockstep through DDS (Sec. VIII.B)",
        "",
        f"Command: `python3 scripts/bench_lockstep.py --seconds {args.seconds:g}` (after `source ros2_ws/activate`).",
        f"The node set (`hexrotor up`, 4 processes, lockstep at {RATE:g} Hz) flies VIII.B for {args.seconds:g} s of",
        "simulated time (hovering at the start point, the step as soon as `hexrotor setpoint` delivered it), no",
        "recorder; an observer takes the odometry and times the first to the last sample.",
        "Baseline, same run: a bare rclpy lockstep chain of the same topology (`scripts/bare_chain_node.py`:",
        "source -> two relays -> joiner -> source, same messages, QoS and executor loop, no work), the same steps.",
        "",
        "| chain | steps | wall s | per step ms | real-time factor | ratio to the bare chain |",
        "|---|---:|---:|---:|---:|---:|",
        f"| project (simulator, 2 controllers, allocator) | {project_steps} | {project:.2f} | {project_step * 1e3:.3f} | "
        f"{1.0 / (project_step * RATE):.2f}x | {project_step / bare_step:.2f}x |",
        f"| bare rclpy lockstep chain | {bare_steps} | {bare:.2f} | {bare_step * 1e3:.3f} | "
        f"{1.0 / (bare_step * RATE):.2f}x | 1 |",
        "",
        machine_line(),
    ]
    publish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

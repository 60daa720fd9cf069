#!/usr/bin/env python3
"""Benchmark: what `hexrotor record` costs the control chain (odometry -> rotor_cmd latency), real time.

The node set runs as separate processes (`hexrotor up`, real time, hovering), and the chain latency
is measured as scripts/bench_chain_latency.py measures it (an observer process: arrival of
rotor_cmd(s) - arrival of odom(s)). Windows without and with `hexrotor record` recording the
namespace alternate (without, with, without, with ...); the ratios are against the windows without
the recorder in the same run (the baseline). Also reported: the recorder's CPU time and what it wrote.
Writes docs/benchmarks/recording_overhead.md.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_chain_latency, beside this file

import rclpy  # noqa: E402
from bench_chain_latency import ChainProbe, create_observer, machine_line, percentiles, publish, start_node_set  # noqa: E402
from hexrotor_bringup.processes import stop_process_groups  # noqa: E402
from hexrotor_bringup.recording.bag_files import bag_info, recorded_counts  # noqa: E402
from hexrotor_bringup.recording.recorder import start_recorder_process  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NS = "/bench_rec"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def spin_until(probe: ChainProbe, predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")
        end = time.monotonic() + 0.1
        while time.monotonic() < end:
            probe.executor.spin_once(timeout_sec=0.01)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="wall time of each window (default 10)")
    parser.add_argument("--repeats", type=int, default=2, help="pairs of windows without/with (default 2)")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/recording_overhead.md"))
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(80 + os.getpid() % 20))
    work = Path(tempfile.mkdtemp(prefix="bench_recording_"))
    up = start_node_set(NS, 200.0)
    node, executor = create_observer(NS)
    probe = ChainProbe(node, executor)
    without, with_recorder, recorder_cpu, written, recorded_time = [], [], 0.0, 0, 0.0
    rates = {"without": [], "with": []}
    recorders = []
    try:
        probe.wait_for_commands(up)
        for k in range(args.repeats):
            sample = probe.measure(args.seconds, up.pid)
            without += sample.chain
            rates["without"].append(sample.produced_rate)
            bag = work / f"bag{k}"
            log_path = work / f"record{k}.log"
            with open(log_path, "wb") as log:
                recorder = start_recorder_process(bag, NS, stdout=log, stderr=subprocess.STDOUT)
            recorders.append(recorder)
            spin_until(probe, lambda: "stored the parameters" in log_path.read_text()
                       and recorded_counts(bag).get(f"{NS}/odom", 0) > 0, 60.0, "the recorder to be recording")
            cpu_before = cpu_seconds(recorder.pid)
            sample = probe.measure(args.seconds, up.pid)
            recorder_cpu += cpu_seconds(recorder.pid) - cpu_before
            with_recorder += sample.chain
            rates["with"].append(sample.produced_rate)
            recorder.send_signal(signal.SIGINT)
            if recorder.wait(timeout=30) != 0:
                raise RuntimeError(f"hexrotor record exited with {recorder.returncode}:\n{log_path.read_text()}")
            info = bag_info(bag)
            written += info["message_count"]
            recorded_time += info["duration_s"]
    finally:
        stop_process_groups([up, *recorders], grace=15.0)
        node.destroy_node()
        rclpy.try_shutdown()
        shutil.rmtree(work, ignore_errors=True)
    a50, a99, amax = percentiles(without)
    b50, b99, bmax = percentiles(with_recorder)
    window = args.seconds * args.repeats
    lines = [
        "# Recording overhead: control-chain latency with and without `hexrotor record`, real-time mode",
        "",
        f"Command: `python3 scripts/bench_recording_overhead.py --seconds {args.seconds:g} --repeats {args.repeats}`"
        " (after `source ros2_ws/activate`).",
        "The node set runs as 4 processes (`hexrotor up`, real time, hovering); latency is measured on an observer's",
        "clock from the arrival of odometry sample s to the arrival of the rotor_cmd stamped s",
        f"(as `scripts/bench_chain_latency.py`). {args.repeats} windows of {args.seconds:g} s without the recorder",
        f"alternate with {args.repeats} windows of {args.seconds:g} s while `hexrotor record` records the namespace",
        "(started before its window, stopped with SIGINT after it).",
        "",
        "| measure | median ms | p99 ms | max ms | samples |",
        "|---|---:|---:|---:|---:|",
        f"| chain without the recorder (baseline, same run) | {a50:.3f} | {a99:.3f} | {amax:.3f} | {len(without)} |",
        f"| chain while `hexrotor record` runs | {b50:.3f} | {b99:.3f} | {bmax:.3f} | {len(with_recorder)} |",
        f"| ratio with / without | {b50 / a50:.2f}x | {b99 / a99:.2f}x | | |",
        "",
        f"Achieved control rate (from the odometry stamps): {sum(rates['without']) / len(rates['without']):.1f} Hz"
        f" without, {sum(rates['with']) / len(rates['with']):.1f} Hz with the recorder (configured 200 Hz).",
        f"The recorder used {100 * recorder_cpu / window:.1f} % of one CPU while recording"
        f" and wrote {written} messages over {recorded_time:.1f} s of bag ({written / max(recorded_time, 1e-9):.0f}"
        " messages/s, every topic of the namespace).",
        "",
        machine_line(),
    ]
    publish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Benchmark: control-chain latency (odometry -> rotor_cmd), answered share and CPU, real-time mode.

For each ``--rate``: the node set runs as separate processes (`hexrotor up`, real time, the
simulator's ``control_rate`` set to the rate). An observer subscribes to `odom` and `rotor_cmd`;
the allocator stamps each rotor_cmd with the odometry stamp it answers, so latency = arrival of
rotor_cmd(s) - arrival of odom(s), both on the observer's monotonic clock (simulator -> 2
controllers -> allocator: 2 DDS hops after the odometry). Baseline in the same run and at the same
rate: a bare rclpy chain of the same topology (scripts/bare_chain_node.py: a source publishing
Odometry from a steady timer -> two relays answering with WrenchStamped -> a joiner answering the
pair with RotorCommand; the same QoS, messages and executor loop, no work), measured by the same
observer the same way. The ratios to it are the portable numbers. CPU per process: user + system
time over the window (/proc), as a share of one core. Writes docs/benchmarks/chain_latency.md.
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
from typing import Callable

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


NODE_SET_ARGS = ["-p", "simulator:start_hovering:=true", "-p", "simulator:simulation.initial_position:=[0.0,0.0,2.0]"]
BARE_CHAIN = ROOT / "scripts" / "bare_chain_node.py"


def start_node_set(ns: str, rate: float) -> subprocess.Popen:
    """`hexrotor up` in real time at ``rate``, hovering at 2 m, as its own process group."""
    return subprocess.Popen(["hexrotor", "up", "--ns", ns, *NODE_SET_ARGS, "-p", f"simulator:control_rate:={rate:g}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)


def start_bare_chain(ns: str, rate: float) -> subprocess.Popen:
    """The bare chain's four processes in one new process group (a shell that waits for them)."""
    ros = f"--ros-args -r __ns:={ns}"
    script = (f"{sys.executable} {BARE_CHAIN} joiner {ros} & {sys.executable} {BARE_CHAIN} relay --output force_cmd {ros} & "
              f"{sys.executable} {BARE_CHAIN} relay --output torque_cmd {ros} & sleep 1; "
              f"{sys.executable} {BARE_CHAIN} source --rate {rate:g} {ros} & wait")
    return subprocess.Popen(["bash", "-c", script], stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)


def tree_cpu(root: int) -> dict[str, float]:
    """CPU seconds (user + system) so far of process ``root`` and its descendants, by name (the node
    executables, the bare chain's roles; a launcher shell or ``hexrotor up`` itself is included)."""
    ticks = os.sysconf("SC_CLK_TCK")
    table: dict[int, tuple[int, float, list[str]]] = {}  # pid -> (parent, cpu s, argv)
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            argv = [a.decode() for a in (entry / "cmdline").read_bytes().split(b"\0") if a]
        except OSError:
            continue
        table[int(entry.name)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / ticks, argv)
    family, frontier = set(), [root]
    while frontier:
        pid = frontier.pop()
        family.add(pid)
        frontier += [child for child, (parent, _, _) in table.items() if parent == pid and child not in family]
    seconds: dict[str, float] = {}
    for pid in family & table.keys():
        _, used, argv = table[pid]
        if argv:
            name = _process_name(argv)
            seconds[name] = seconds.get(name, 0.0) + used
    return seconds


def _process_name(argv: list[str]) -> str:
    """A process's name from its command line: the node executable, the bare chain's role (+ relay
    output), ``hexrotor up``, or the program."""
    if any(a.endswith(BARE_CHAIN.name) for a in argv):
        rest = argv[[i for i, a in enumerate(argv) if a.endswith(BARE_CHAIN.name)][0] + 1:]
        role = rest[0] if rest else "?"
        return f"{role} {rest[2]}" if role == "relay" and len(rest) > 2 else role
    if "hexrotor_bringup.cli.main" in " ".join(argv[:3]):
        return "hexrotor up"
    if Path(argv[0]).name.startswith("python") and len(argv) > 1 and not argv[1].startswith("-"):
        return Path(argv[1]).name
    return Path(argv[0]).name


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
    cpu: dict[str, float]  # share of one core, by process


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
        self.odom_arrival.clear()
        self.cmd_arrival.clear()
        deadline = time.monotonic() + timeout
        while len(self.cmd_arrival) < 50 and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if up.poll() is not None:
                raise RuntimeError(f"{up.args[0]} exited with {up.returncode}")
        if len(self.cmd_arrival) < 50:
            raise RuntimeError(f"no rotor commands from {up.args[0]} within {timeout:g} s")

    def measure(self, seconds: float, root: int) -> ChainSample:
        self.odom_arrival.clear()
        self.cmd_arrival.clear()
        cpu_before = tree_cpu(root)
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            self.executor.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - start
        cpu = {name: (used - cpu_before.get(name, 0.0)) / elapsed for name, used in tree_cpu(root).items()}
        odom_arrival, cmd_arrival = self.odom_arrival, self.cmd_arrival
        stamps = sorted(set(odom_arrival) | set(cmd_arrival))
        period_ns = min(np.diff(stamps)) if len(stamps) > 1 else 1
        produced_rate = ((stamps[-1] - stamps[0]) / period_ns + 1) / elapsed  # samples the simulator made
        chain = [cmd_arrival[s] - odom_arrival[s] for s in cmd_arrival if s in odom_arrival]
        return ChainSample(chain, len(odom_arrival) / elapsed, len(cmd_arrival) / elapsed, produced_rate,
                           len(chain) / max(1, len(odom_arrival)), cpu)


def measure_chain(start: Callable[[str, float], subprocess.Popen], ns: str, rate: float, seconds: float,
                  probe: ChainProbe) -> ChainSample:
    chain = start(ns, rate)
    try:
        probe.wait_for_commands(chain)
        probe.measure(1.0, chain.pid)  # settle: discovery bursts and start-up work out of the window
        return probe.measure(seconds, chain.pid)
    finally:
        stop_process_groups([chain], grace=15.0)


def rate_rows(rate: float, project: ChainSample, bare: ChainSample) -> list[str]:
    p50, p99, pmax = percentiles(project.chain)
    b50, b99, bmax = percentiles(bare.chain)
    cpu = ", ".join(f"{name} {100 * share:.0f} %" for name, share in sorted(project.cpu.items()) if share >= 0.005)
    bare_cpu = ", ".join(f"{name} {100 * share:.0f} %" for name, share in sorted(bare.cpu.items()) if share >= 0.005)
    return [
        f"| {rate:g} | project | {project.produced_rate:.1f} | {100 * project.answered:.2f} % | {p50:.3f} | {p99:.3f} "
        f"| {pmax:.3f} | {p50 / b50:.2f}x | {p99 / b99:.2f}x | {cpu} |",
        f"| {rate:g} | bare chain | {bare.produced_rate:.1f} | {100 * bare.answered:.2f} % | {b50:.3f} | {b99:.3f} "
        f"| {bmax:.3f} | 1 | 1 | {bare_cpu} |",
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, nargs="+", default=[200.0, 400.0, 500.0], metavar="HZ",
                        help="control (odometry) rates to measure, Hz (default 200 400 500)")
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time measured per chain and rate (default 20)")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/chain_latency.md"))
    args = parser.parse_args()
    if any(not 1.0 <= r <= 2000.0 for r in args.rate) or args.seconds <= 0:
        parser.error("--rate: 1..2000 Hz; --seconds: positive")
    os.environ.setdefault("ROS_DOMAIN_ID", str(80 + os.getpid() % 20))
    node, executor = create_observer("/bench")
    bare_node = rclpy.create_node("bench_observer", namespace="/bare")
    executor.add_node(bare_node)
    probe, bare_probe = ChainProbe(node, executor), ChainProbe(bare_node, executor)
    rows: list[str] = []
    try:
        for rate in args.rate:
            project = measure_chain(start_node_set, "/bench", rate, args.seconds, probe)
            bare = measure_chain(start_bare_chain, "/bare", rate, args.seconds, bare_probe)
            rows += rate_rows(rate, project, bare)
    finally:
        node.destroy_node()
        bare_node.destroy_node()
        rclpy.try_shutdown()
    rates = " ".join(f"{r:g}" for r in args.rate)
    lines = [
        "# Control-chain latency (odometry -> rotor_cmd), real-time mode",
        "",
        f"Command: `python3 scripts/bench_chain_latency.py --rate {rates} --seconds {args.seconds:g}` "
        "(after `source ros2_ws/activate`).",
        "The node set runs as 4 processes (`hexrotor up`, real time, the simulator at the rate); latency is measured",
        "on an observer's clock from the arrival of odometry sample s to the arrival of the rotor_cmd stamped s.",
        "Baseline, same run, same rate: a bare rclpy chain of the same topology (`scripts/bare_chain_node.py`:",
        "a source -> two relays -> a joiner; same topics, messages, QoS and executor loop, no work).",
        "Produced: odometry samples per wall second, from their stamps; answered: share of the odometry samples",
        "the observer received that a rotor_cmd answered; CPU: user + system time over the window, per process,",
        "as a share of one core. Ratios: project / bare chain of the same rate.",
        "",
        "| rate Hz | chain | produced Hz | answered | p50 ms | p99 ms | max ms | p50 ratio | p99 ratio | CPU |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---|",
        *rows,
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

#!/usr/bin/env python3
"""Benchmark of the in-process closed loop (hexrotor_sim.closed_loop.fly_in_process), not a test.

Flies the paper's Sec. VIII.B translation step (15 s simulated: position controller, attitude
controller, allocator at 200 Hz, RK4 at 1 kHz, as the node chain computes it) and reports the
real-time factor and the wall time per control period, best of ``--repeat`` runs, with the
ratio to a bare Python loop of the same number of periods doing one tiny numpy operation, timed in
the same run (the portable number). Writes docs/benchmarks/closed_loop.md.

    python3 scripts/bench_closed_loop.py [--seconds 15] [--repeat 3] [--out FILE]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_chain_latency, beside this file
from bench_chain_latency import machine_line, publish  # noqa: E402
from hexrotor_bringup.analysis.scenarios import START, TRANSLATION_STEP  # noqa: E402
from hexrotor_control.model.airframe import load_airframe  # noqa: E402
from hexrotor_control.model.geometry import level_attitude  # noqa: E402
from hexrotor_control.model.params import default_airframe_path  # noqa: E402
from hexrotor_sim.closed_loop import LoopSettings, Setpoint, fly_in_process  # noqa: E402
from hexrotor_sim.sim_config import hover_state  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def fly_viii_b(seconds: float) -> float:
    """Wall seconds to fly ``seconds`` of VIII.B in process."""
    airframe = load_airframe(default_airframe_path())
    level = level_attitude(0.0, airframe)
    start = time.perf_counter()
    fly_in_process(airframe, [Setpoint(0.0, START + TRANSLATION_STEP, level)], seconds,
                   initial=hover_state(airframe, START, level))
    return time.perf_counter() - start


def bare_loop(periods: int) -> float:
    x = np.zeros(19)
    start = time.perf_counter()
    for _ in range(periods):
        np.add(x, 0.0, out=x)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=15.0, help="simulated seconds (default 15: VIII.B)")
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs (default 3)")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/closed_loop.md"))
    args = parser.parse_args()
    if args.seconds <= 0 or args.repeat < 1:
        parser.error("--seconds: positive; --repeat: at least 1")
    fly_viii_b(0.1)  # kernels compiled or loaded, modules imported: outside the timing
    wall = min(fly_viii_b(args.seconds) for _ in range(args.repeat))
    periods = round(args.seconds * LoopSettings().control_rate) + 1
    bare = min(bare_loop(periods) for _ in range(args.repeat))
    lines = [
        "# In-process closed loop (Sec. VIII.B)",
        "",
        f"Command: `python3 scripts/bench_closed_loop.py --seconds {args.seconds:g} --repeat {args.repeat}` "
        "(after `source ros2_ws/activate`).",
        "`fly_in_process`: position controller (eq. 53), attitude controller (eq. 55), allocator (eq. 43, auto)",
        "at 200 Hz and the RK4 dynamics at 1 kHz, the calls the node chain makes, in one process. Best of the runs.",
        "Baseline, same run: a bare Python loop of the same number of control periods, one tiny numpy operation each.",
        "",
        "| measure | value |",
        "|---|---:|",
        f"| simulated | {args.seconds:g} s, {periods} control periods |",
        f"| wall | {wall:.3f} s |",
        f"| real-time factor | {args.seconds / wall:.1f}x |",
        f"| per control period | {wall / periods * 1e6:.0f} µs |",
        f"| bare loop per period (baseline) | {bare / periods * 1e6:.2f} µs |",
        f"| ratio to the baseline | {wall / bare:.0f}x |",
        "",
        machine_line(),
    ]
    publish(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

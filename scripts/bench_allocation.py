#!/usr/bin/env python3
"""Allocation solve times: exact and prioritized path, against a bare np.linalg.solve on B.

    python scripts/bench_allocation.py                    # 10,000 wrenches, seed 0, writes docs/benchmarks/allocation.md
    python scripts/bench_allocation.py --count 2000 --no-write

Exact path: wrenches made by random in-limit commands (feasible; ``method="exact"``).
Prioritized path: random wrenches well outside the attainable set (``method="prioritized"``).
Baseline: ``np.linalg.solve(B, w)`` on the same wrenches, timed the same way in the same run.
Times are wall-clock per call (time.perf_counter), single thread; each wrench is solved three
times in a row and the best is kept (median, p99 and ratios); the single-pass p99 (first call
only) is shown too - on a loaded machine it is dominated by preemption. Not a test.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "hexrotor_control"))

from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.effectiveness import body_wrench, effectiveness_matrix
from hexrotor_control.model.params import airframe_path

OUTPUT = ROOT / "docs" / "benchmarks" / "allocation.md"


def _timed(function, inputs, repeats: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(first call, best of ``repeats`` calls) per input, s. The best-of is the intrinsic cost with
    scheduler preemption (which only ever adds time) filtered out, per input."""
    first = np.empty(len(inputs))
    best = np.empty(len(inputs))
    for i, item in enumerate(inputs):
        samples = []
        for _ in range(repeats):
            start = time.perf_counter()
            function(item)
            samples.append(time.perf_counter() - start)
        first[i], best[i] = samples[0], min(samples)
    return first, best


def bench(name: str, count: int, seed: int) -> list[dict]:
    airframe = load_airframe(airframe_path(name))
    allocator = Allocator(airframe)
    matrix = effectiveness_matrix(airframe)
    rng = np.random.default_rng(seed)
    span = airframe.command_max - airframe.command_min
    feasible = [body_wrench(airframe, airframe.command_min + rng.uniform(0.02, 0.98, 6) * span) for _ in range(count)]
    scale = np.r_[np.full(3, 3.0 * airframe.weight), np.full(3, 40.0)]
    infeasible = [rng.normal(0.0, 1.0, 6) * scale for _ in range(count)]
    allocator.allocate(feasible[0])  # warm caches (rotor-set matrices)
    rows = []
    for path, wrenches, method in (("exact", feasible, "exact"), ("prioritized", infeasible, "prioritized")):
        baseline_first, baseline = _timed(lambda w: np.linalg.solve(matrix, w), wrenches)
        first, times = _timed(lambda w: allocator.allocate(w, method=method), wrenches)
        results = [allocator.allocate(w, method=method) for w in wrenches[:200]]
        rows.append({
            "airframe": name,
            "path": path,
            "median_us": 1e6 * np.median(times),
            "p99_us": 1e6 * np.percentile(times, 99),
            "raw_p99_us": 1e6 * np.percentile(first, 99),
            "baseline_median_us": 1e6 * np.median(baseline),
            "baseline_p99_us": 1e6 * np.percentile(baseline, 99),
            "feasible_share": np.mean([r.feasible for r in results]),
        })
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "| airframe | path | median (µs) | p99 (µs) | p99 single pass (µs) | baseline solve median / p99 (µs) "
        "| median ratio | p99 ratio | feasible (first 200) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['airframe']} | {r['path']} | {r['median_us']:.1f} | {r['p99_us']:.1f} | {r['raw_p99_us']:.0f} | "
            f"{r['baseline_median_us']:.1f} / {r['baseline_p99_us']:.1f} | "
            f"{r['median_us'] / r['baseline_median_us']:.0f}x | {r['p99_us'] / r['baseline_p99_us']:.0f}x | "
            f"{100 * r['feasible_share']:.0f} % |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--airframe", action="append", help="shipped name or file (repeatable)")
    parser.add_argument("--output", type=Path, default=OUTPUT)
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    names = args.airframe or ["paper_hexrotor", "paper_hexrotor_variable_pitch"]
    load_before = os.getloadavg()
    rows = [row for name in names for row in bench(name, args.count, args.seed)]
    text = table(rows)
    print(text)
    if not args.no_write:
        from importlib.metadata import version

        import quadprog  # noqa: F401  (version for the record)

        command = "python scripts/bench_allocation.py" + (f" --count {args.count}" if args.count != 10_000 else "")
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(
            "# Allocation benchmark\n\n"
            f"Command: `{command}` (seed {args.seed}, {args.count} wrenches per path).\n\n"
            "Exact path: feasible wrenches from random in-limit commands, `method=\"exact\"` "
            "(eq. 43 B^-1 + sqrt; variable pitch eq. 31-34). Prioritized path: wrenches far outside the "
            "attainable set, `method=\"prioritized\"` (lexicographic torque > force along up > rest, "
            "sequential quadprog QPs; variable pitch adds up to 8 linearisations of the theta^2 torque). "
            "Baseline: a bare `np.linalg.solve(B, w)` on the same wrenches, timed the same way in the same "
            "run. Wall-clock per call including the Python call overhead and the result object "
            "(forward-model wrench, saturation flags); each wrench timed three times in a row, best kept "
            "(median, p99, ratios); \"p99 single pass\" is the first call only.\n\n"
            f"{text}\n\n"
            f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
            f"numpy {np.__version__}, quadprog {version('quadprog')}; "
            f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, load average before/after "
            f"{load_before[0]:.2f} / {os.getloadavg()[0]:.2f}. On a shared machine p99 carries scheduler noise "
            "(a preempted call counts its wait); the medians and the ratio to the baseline of the same run are "
            "the portable numbers.\n"
        )
        print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

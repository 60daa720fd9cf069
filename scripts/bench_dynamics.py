#!/usr/bin/env python3
"""Benchmark of the simulator's RK4 step (hexrotor_sim.dynamics), not a test.

Runs 10 s of simulated flight at 1 kHz (10 000 steps) with time-varying rotor
commands, rotor inertia on and every cheap disturbance enabled, and reports
steps/s and the real-time factor of one ``step()`` call per step, the real-time
factor of one ``advance()`` per control period (``--period``, as the simulator node
calls it: its substeps run in one compiled loop), and the ratio to a bare numpy
no-op loop timed in the same process (so the number can be compared across
machines). Best of ``--repeat`` runs; the kernels are compiled before the timing.

    python3 scripts/bench_dynamics.py [--seconds 10] [--rate 1000] [--period 0.005] [--repeat 3] [--json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for package in ("hexrotor_control", "hexrotor_sim"):  # run from a checkout without installing
    sys.path.insert(0, str(ROOT / "src" / package))

import numpy as np  # noqa: E402
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.params import default_airframe_path
from hexrotor_sim.dynamics import Simulator  # noqa: E402
from hexrotor_sim.sim_config import GroundConfig, GustConfig, SimulationConfig  # noqa: E402

HOVER = 532.475  # rad/s


def bench_dynamics(steps: int, dt: float, period: float | None = None) -> float:
    """Seconds for ``steps`` RK4 steps (commands precomputed, outside the timing): one ``step`` call each,
    or (``period``) one ``advance`` per control period of that many seconds, as the simulator node does."""
    airframe = dataclasses.replace(load_airframe(default_airframe_path()), rotor_inertia=6e-5)
    config = SimulationConfig(
        dt=dt,
        ground=GroundConfig(enabled=True, height=-1000.0),
        drag=0.3,
        wind=(1.0, 0.0, 0.0),
        gust=GustConfig(std=(1.0, 1.0, 0.3), time_constant=2.0, seed=1),
    )
    sim = Simulator(airframe, config)
    i = np.arange(airframe.rotor_count)
    commands = [HOVER + 20.0 * np.sin(2.0 * math.pi * 0.5 * k * dt + i) for k in range(steps)]
    start = time.perf_counter()
    if period is None:
        for command in commands:
            sim.step(command)
    else:  # as the simulator node calls it: one advance per control period
        per = max(1, round(period / dt))
        for command in commands[::per]:
            sim.advance(command, per * dt)
    return time.perf_counter() - start


def bench_noop(steps: int) -> float:
    """Seconds for ``steps`` iterations of a bare loop doing one tiny numpy operation."""
    x = np.zeros(19)
    start = time.perf_counter()
    for _ in range(steps):
        np.add(x, 0.0, out=x)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--rate", type=float, default=1000.0, help="step rate, Hz (default 1000)")
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs (default 3)")
    parser.add_argument("--period", type=float, default=0.005,
                        help="control period of the advance() figure, s (default 0.005: 200 Hz)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    dt = 1.0 / args.rate
    steps = round(args.seconds * args.rate)
    bench_dynamics(10, dt)  # compile (or load) the kernels outside the timing
    dynamics = min(bench_dynamics(steps, dt) for _ in range(args.repeat))
    advancing = min(bench_dynamics(steps, dt, args.period) for _ in range(args.repeat))
    noop = min(bench_noop(steps) for _ in range(args.repeat))
    result = {
        "simulated_s": args.seconds,
        "rate_hz": args.rate,
        "steps": steps,
        "wall_s": round(dynamics, 4),
        "steps_per_s": round(steps / dynamics, 1),
        "real_time_factor": round(args.seconds / dynamics, 2),
        "control_period_s": args.period,
        "advance_real_time_factor": round(args.seconds / advancing, 2),
        "noop_steps_per_s": round(steps / noop, 1),
        "cost_vs_noop": round(dynamics / noop, 1),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"RK4 dynamics step: {result['steps_per_s']:.0f} steps/s "
              f"({steps} steps = {args.seconds:g} s simulated at {args.rate:g} Hz in {dynamics:.3f} s wall, "
              f"{result['real_time_factor']:.1f}x real time)")
        print(f"advance() per {args.period * 1e3:g} ms control period (the simulator node's call): "
              f"{result['advance_real_time_factor']:.1f}x real time")
        print(f"bare numpy no-op loop: {result['noop_steps_per_s']:.0f} iterations/s; "
              f"one dynamics step costs {result['cost_vs_noop']:.0f} no-op iterations")
    return 0


if __name__ == "__main__":
    sys.exit(main())

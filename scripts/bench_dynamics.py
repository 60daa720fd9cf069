#!/usr/bin/env python3
"""Benchmark of the simulator's RK4 step (hexrotor_sim.dynamics), not a test.

Runs 10 s of simulated flight at 1 kHz (10 000 steps) with time-varying rotor
commands, rotor inertia on and every cheap disturbance enabled, and reports
steps/s and the real-time factor of one ``step()`` call per step, the real-time
factor of one ``advance()`` per control period (``--period``, as the simulator node
calls it: its substeps run in one compiled loop), and the ratio to a bare numpy
no-op loop timed in the same process (so the number can be compared across
machines). Best of ``--repeat`` runs; the kernels are compiled before the timing.

Side by side, in the same run: RotorPy 3.0.0 (``rotorpy.vehicles.multirotor.Multirotor``, its
Hummingbird quadrotor, scipy ``solve_ivp`` RK45 limited to the same step) and this simulator (the
paper hexrotor, RK4), both flying the same hover-and-step at the same step size — hover for the
first half, then every rotor 2 % faster — one ``step()`` call per step each, no drag, no wind.
RotorPy is a benchmark-only dependency (requirements/bench.txt, installed by ``make bench``);
without it that row is skipped, saying so.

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


def hover_and_step(steps: int, hover: float) -> list[float]:
    """The rotor speed of each step: ``hover`` for the first half, then 2 % more."""
    return [hover if k < steps // 2 else 1.02 * hover for k in range(steps)]


def bench_hover_and_step(steps: int, dt: float) -> float:
    """Seconds for ``steps`` of the hover-and-step, this simulator (one ``step`` per step)."""
    airframe = load_airframe(default_airframe_path())
    sim = Simulator(airframe, SimulationConfig(dt=dt, ground=GroundConfig(enabled=False)))
    commands = [np.full(airframe.rotor_count, v) for v in hover_and_step(steps, HOVER)]
    start = time.perf_counter()
    for command in commands:
        sim.step(command)
    return time.perf_counter() - start


def bench_rotorpy(steps: int, dt: float) -> float | None:
    """Seconds for ``steps`` of the hover-and-step in RotorPy's Multirotor; None without RotorPy."""
    try:
        from rotorpy.vehicles.hummingbird_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        return None
    vehicle = Multirotor(quad_params, control_abstraction="cmd_motor_speeds", aero=False,
                         integrator_kwargs={"method": "RK45", "first_step": dt, "max_step": dt})
    rotors = quad_params["num_rotors"]
    hover = math.sqrt(quad_params["mass"] * 9.81 / (rotors * quad_params["k_eta"]))
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
             "wind": np.zeros(3), "rotor_speeds": np.full(rotors, hover)}
    controls = [{"cmd_motor_speeds": np.full(rotors, v)} for v in hover_and_step(steps, hover)]
    start = time.perf_counter()
    for control in controls:
        state = vehicle.step(state, control, dt)
    return time.perf_counter() - start


def bench_noop(steps: int) -> float:
    """Seconds for ``steps`` iterations of a bare loop doing one tiny numpy operation."""
    x = np.zeros(19)
    start = time.perf_counter()
    for _ in range(steps):
        np.add(x, 0.0, out=x)
    return time.perf_counter() - start


def write_table(args: argparse.Namespace, result: dict, steps: int) -> None:
    sys.path.insert(0, str(ROOT / "scripts"))
    from bench_chain_latency import machine_line

    rotorpy = ("| RotorPy (not installed: `pip install --no-deps -r requirements/bench.txt`) | | |"
               if result["rotorpy_steps_per_s"] is None else
               f"| RotorPy {rotorpy_version()} Multirotor (Hummingbird), hover-and-step, `step()` per step (RK45, "
               f"max step {1e3 / args.rate:g} ms) | {result['rotorpy_steps_per_s']:.0f} | "
               f"{result['rotorpy_steps_per_s'] / args.rate:.1f}x |")
    lines = [
        "# Simulator dynamics core",
        "",
        f"Command: `python3 scripts/bench_dynamics.py --seconds {args.seconds:g} --rate {args.rate:g} "
        f"--period {args.period:g} --repeat {args.repeat}` (after `source ros2_ws/activate`; see its docstring).",
        f"{steps} RK4 steps at {args.rate:g} Hz, best of {args.repeat}. Baseline, same run: a bare numpy no-op loop.",
        "",
        "| what | steps/s | real-time factor |",
        "|---|---:|---:|",
        f"| this simulator, time-varying commands, gusts, drag, rotor inertia: `step()` per step | "
        f"{result['steps_per_s']:.0f} | {result['real_time_factor']:.1f}x |",
        f"| the same, one `advance()` per {args.period * 1e3:g} ms control period (the simulator node's call) | "
        f"{result['advance_real_time_factor'] * args.rate:.0f} | {result['advance_real_time_factor']:.1f}x |",
        f"| this simulator (paper hexrotor), hover-and-step, `step()` per step | "
        f"{result['hover_and_step_steps_per_s']:.0f} | {result['hover_and_step_steps_per_s'] / args.rate:.1f}x |",
        rotorpy,
        f"| bare numpy no-op loop (baseline) | {result['noop_steps_per_s']:.0f} | |",
        "",
        f"One step costs {result['cost_vs_noop']:.0f} no-op iterations"
        + ("." if result["ratio_to_rotorpy"] is None else
           f"; the hover-and-step runs {result['ratio_to_rotorpy']:.0f}x as many steps per second as RotorPy's."),
        "",
        machine_line(),
    ]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(lines) + "\n")


def rotorpy_version() -> str:
    from importlib.metadata import version
    return version("rotorpy")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--rate", type=float, default=1000.0, help="step rate, Hz (default 1000)")
    parser.add_argument("--repeat", type=int, default=3, help="best of N runs (default 3)")
    parser.add_argument("--period", type=float, default=0.005,
                        help="control period of the advance() figure, s (default 0.005: 200 Hz)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", default=str(ROOT / "docs/benchmarks/dynamics.md"), help="the table written")
    args = parser.parse_args()
    dt = 1.0 / args.rate
    steps = round(args.seconds * args.rate)
    bench_dynamics(10, dt)  # compile (or load) the kernels outside the timing
    dynamics = min(bench_dynamics(steps, dt) for _ in range(args.repeat))
    advancing = min(bench_dynamics(steps, dt, args.period) for _ in range(args.repeat))
    noop = min(bench_noop(steps) for _ in range(args.repeat))
    ours = min(bench_hover_and_step(steps, dt) for _ in range(args.repeat))
    rotorpy_runs = [bench_rotorpy(steps, dt) for _ in range(args.repeat)]
    rotorpy = None if rotorpy_runs[0] is None else min(rotorpy_runs)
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
        "hover_and_step_steps_per_s": round(steps / ours, 1),
        "rotorpy_steps_per_s": None if rotorpy is None else round(steps / rotorpy, 1),
        "ratio_to_rotorpy": None if rotorpy is None else round(rotorpy / ours, 1),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
    }
    write_table(args, result, steps)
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
        if rotorpy is None:
            print("RotorPy: not installed (pip install --no-deps -r requirements/bench.txt): side by side skipped")
        else:
            print(f"hover-and-step at {args.rate:g} Hz, one step() per step: this simulator "
                  f"{result['hover_and_step_steps_per_s']:.0f} steps/s, RotorPy {rotorpy_version()} "
                  f"{result['rotorpy_steps_per_s']:.0f} steps/s: {result['ratio_to_rotorpy']:.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())

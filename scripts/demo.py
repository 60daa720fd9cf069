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
import sys
import time

import numpy as np
from hexrotor_bringup.analysis.linear_theory import attitude_loop, translational_loop
from hexrotor_bringup.analysis.scenarios import (
    START,
    TRANSLATION_STEP,
    attitude_error_angle,
    attitude_progress,
    step_axis,
)
from hexrotor_bringup.flight import Flight, fly_node_set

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
        lines.append("| paper | 0.69 | 1.4 | | | | |")
        lines.append(f"| linear theory (with 0.1 s lag) | {theory.damping_ratio:.3f} | {theory.natural_frequency:.3f}"
                     f" | {100 * theory.overshoot:.1f} | | | |")
        lines.append(f"largest Z deviation {1000 * np.max(np.abs(position[:, 2] - START[2])):.2f} mm; largest attitude"
                     f" deviation {np.degrees(attitude_error_angle(attitude, trace['target_attitude']).max()):.4f} deg")
    else:
        error = attitude_error_angle(attitude, trace["target_attitude"])
        progress, angle = attitude_progress(attitude, attitude[0], trace["target_attitude"])
        deviation = np.linalg.norm(position - START, axis=1)
        after10 = error[t >= 10.0]
        r = step_axis(t, progress, 0.0, angle)
        theory = attitude_loop()
        lines.append("| zeta | omega_n rad/s | overshoot % | attitude error after 10 s (max) | final attitude error |"
                     " peak position deviation | final position deviation | max Z deviation |")
        lines.append("|---|---|---|---|---|---|---|---|")
        lines.append(f"| {r.damping_ratio:.3f} | {r.natural_frequency:.3f} | {100 * r.overshoot:.1f} |"
                     f" {np.degrees(after10.max()) if after10.size else float('nan'):.3f} deg | {np.degrees(error[-1]):.4f} deg |"
                     f" {deviation.max():.3f} m at {t[np.argmax(deviation)]:.2f} s | {deviation[-1]:.4f} m |"
                     f" {np.max(np.abs(position[:, 2] - START[2])):.4f} m |")
        lines.append(f"paper: zeta 0.25, omega_n 1.85; linear theory (with lag) zeta {theory.damping_ratio:.3f},"
                     f" omega_n {theory.natural_frequency:.3f}")
        if trace["rotor_start"] is not None:
            fmt = lambda v: " ".join(f"{x:.3f}" for x in v)  # noqa: E731
            lines.append(f"rotors ({trace['rotor_unit']}) at the start: {fmt(trace['rotor_start'])}; "
                         f"at the end: {fmt(trace['rotor_end'])}")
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
            trace = fly_node_set(flight, f"/demo{index}", log)
            for line in report(flight, trace):
                print(line)
            print(f"(flown in {time.monotonic() - started:.1f} s wall)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

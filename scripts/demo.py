#!/usr/bin/env python3
"""make demo: fly the paper's Sec. VIII maneuvers with `hexrotor fly` (node set, lockstep, recorded).

Each maneuver file in config/maneuvers is flown by the node set as separate processes talking DDS,
recorded into a rosbag2 (MCAP) bag, and reported on from the bag alone (figures, report.md,
report.json). The table printed here is read from those reports: measured vs paper vs linear theory.
Lockstep is deterministic: a busy machine makes the demo slower, never different.
"""
from __future__ import annotations

import argparse
import os
import sys
from datetime import datetime
from pathlib import Path

from hexrotor_bringup.analysis.linear_theory import attitude_loop, translational_loop
from hexrotor_bringup.session import SESSIONS_DIR, fly_session

MANEUVERS = (
    ("paper_viii_b", "VIII.B translation step"),
    ("paper_viii_c", "VIII.C attitude step, bidirectional"),
    ("paper_viii_c_clipped", "VIII.C one-directional, plain eq. 43 (clipped)"),
    ("paper_viii_c_prioritized", "VIII.C one-directional, (a) prioritized"),
    ("paper_viii_c_slew", "VIII.C one-directional, (b) slew reference"),
)
PAPER = {"paper_viii_b": "zeta 0.69, omega_n 1.4", "paper_viii_c": "zeta 0.25, omega_n 1.85"}


def _figure(metrics: dict, name: str, fmt: str = ".3f", scale: float = 1.0) -> str:
    value = metrics.get(name)
    return "n/a" if value is None else f"{scale * value:{fmt}}"


def table(label: str, name: str, report: dict) -> list[str]:
    m = report["metrics"]
    lines = [f"\n## {label} ({name}; report: {report.get('report_dir', '')})"]
    if name == "paper_viii_b":
        theory = translational_loop()
        lines.append("| axis | zeta | omega_n rad/s | overshoot % | peak s | settling 2 % s | ss error m |")
        lines.append("|---|---|---|---|---|---|---|")
        for axis in ("x", "y"):
            key = f"step1.position_{axis}"
            lines.append(f"| {axis.upper()} measured | {_figure(m, key + '.damping_ratio')} |"
                         f" {_figure(m, key + '.natural_frequency')} | {_figure(m, key + '.overshoot', '.1f', 100)} |"
                         f" {_figure(m, key + '.peak_time', '.2f')} | {_figure(m, key + '.settling_time', '.2f')} |"
                         f" {_figure(m, key + '.steady_state_error', '.1e')} |")
        lines.append(f"| paper | 0.69 | 1.4 | | | | |")
        lines.append(f"| linear theory (with 0.1 s lag) | {theory.damping_ratio:.3f} | {theory.natural_frequency:.3f}"
                     f" | {100 * theory.overshoot:.1f} | | | |")
    else:
        theory = attitude_loop()
        lines.append("| zeta | omega_n rad/s | overshoot % | attitude error max / final deg |"
                     " position error max / final m | saturated s | infeasible s | failsafe s |")
        lines.append("|---|---|---|---|---|---|---|---|")
        lines.append(f"| {_figure(m, 'step1.attitude.damping_ratio')} | {_figure(m, 'step1.attitude.natural_frequency')}"
                     f" | {_figure(m, 'step1.attitude.overshoot', '.1f', 100)} |"
                     f" {_figure(m, 'attitude_error_deg.max', '.2f')} / {_figure(m, 'attitude_error_deg.final', '.4f')} |"
                     f" {_figure(m, 'position_error.max', '.3f')} / {_figure(m, 'position_error.final', '.4f')} |"
                     f" {_figure(m, 'saturated.seconds', '.2f')} | {_figure(m, 'infeasible.seconds', '.2f')} |"
                     f" {_figure(m, 'failsafe.seconds', '.2f')} |")
        if name == "paper_viii_c":
            lines.append(f"paper: {PAPER[name]}; linear theory (with lag) zeta {theory.damping_ratio:.3f},"
                         f" omega_n {theory.natural_frequency:.3f}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="+", metavar="MANEUVER", choices=[n for n, _ in MANEUVERS],
                        help="maneuvers to fly (default all)")
    parser.add_argument("-o", "--output", type=Path, help="where the sessions go (default sessions/demo_DATE)")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 40))
    root = args.output or SESSIONS_DIR / f"demo_{datetime.now().strftime('%Y_%m_%d-%H_%M_%S')}"
    print(f"# hexrotor demo: the paper's Sec. VIII maneuvers, flown with `hexrotor fly` in lockstep (sessions: {root})")
    failed = []
    for index, (name, label) in enumerate(MANEUVERS):
        if args.only and name not in args.only:
            continue
        result = fly_session(name, directory=root / name, namespace=f"/demo{os.getpid()}_{index}")
        if result.report is not None:
            result.report["report_dir"] = str(result.report_dir)
            for line in table(label, name, result.report):
                print(line)
        for criterion in result.criteria:
            print(f"{'PASS' if criterion.passed else 'FAIL'} {criterion.message}")
        if not result.passed:
            failed.append(f"{name}: {'; '.join(result.problems)}")
        print(f"(flown and reported in {result.wall_time:.1f} s wall; bag {result.bag})", flush=True)
    print(f"\nbags, figures and reports: {root}/<maneuver>/bag and .../report")
    for line in failed:
        print(f"demo: {line}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

"""`hexrotor fly MANEUVER`: fly a maneuver file with the node set, record it, and report on it.

Starts the controllers, the allocator and the recorder, delivers the maneuver's setpoints, starts
the simulator, and when the maneuver's duration has been simulated stops everything cleanly and
writes the session directory: bag/ (rosbag2, MCAP), report/ (figures, report.md, report.json) and
nodes.log. Exit status: 0 when every process finished and every criterion of the maneuver file
passed; 1 otherwise (the failures are printed); 2 for a bad maneuver file or argument.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from hexrotor_bringup.cli.ament import CliError


def register(subparsers: argparse._SubParsersAction) -> None:
    fly = subparsers.add_parser(
        "fly", help="fly a maneuver file in simulation, record it and write its report",
        description=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    fly.add_argument("maneuver", nargs="?", help="a name in config/maneuvers (e.g. paper_viii_b) or a file")
    fly.add_argument("--list", action="store_true", help="list the shipped maneuvers and exit")
    fly.add_argument("--airframe", help="airframe name or file (default: the maneuver file's)")
    fly.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                     help="lockstep: repeatable, as fast as the chain answers (default); realtime: wall-clock paced")
    fly.add_argument("-o", "--output", type=Path, metavar="DIR",
                     help="session directory (default sessions/MANEUVER_YYYY_MM_DD-HH_MM_SS); must not exist, or be empty")
    fly.add_argument("--namespace", "--ns", default="/hexrotor", help="vehicle namespace (default /hexrotor)")
    fly.set_defaults(func=run_fly)


class _Progress:
    """A bar on a terminal, a plain line per tenth of the maneuver otherwise."""

    def __init__(self, duration: float, stream=sys.stdout) -> None:
        self.duration, self.stream = duration, stream
        self.tty = stream.isatty()
        self._shown = -1

    def __call__(self, sim_time: float) -> None:
        fraction = min(1.0, sim_time / self.duration) if self.duration > 0 else 1.0
        step = int(fraction * (40 if self.tty else 10))
        if step == self._shown:
            return
        self._shown = step
        if self.tty:
            bar = "#" * step + "-" * (40 - step)
            self.stream.write(f"\r[{bar}] {sim_time:6.2f} / {self.duration:g} s sim")
            if fraction >= 1.0:
                self.stream.write("\n")
        else:
            self.stream.write(f"sim time {sim_time:.2f} / {self.duration:g} s\n")
        self.stream.flush()


def run_fly(args: argparse.Namespace) -> int:
    from hexrotor_bringup.maneuvers import ManeuverError, list_maneuvers
    from hexrotor_bringup.session import fly_session, node_set_plan

    if args.list:
        for name in list_maneuvers():
            print(name)
        return 0
    if not args.maneuver:
        raise CliError("fly: a MANEUVER is required (hexrotor fly --list shows the shipped ones)")
    try:
        plan, _ = node_set_plan(args.maneuver, args.airframe)
    except (ManeuverError, FileNotFoundError, ValueError) as exc:
        raise CliError(str(exc)) from None
    if args.output is not None and args.output.exists() and any(args.output.iterdir()):
        raise CliError(f"session directory {args.output} exists and is not empty")
    print(f"flying {plan.label} ({plan.airframe}, {args.mode}, {plan.duration:g} s) in {args.namespace}", flush=True)
    result = fly_session(args.maneuver, args.airframe, args.mode, args.output, args.namespace,
                         progress=_Progress(plan.duration), command_line=shlex.join(["hexrotor", *sys.argv[1:]]))
    for line in result.outcome.parameter_results:
        print(f"parameter change {line}")
    for criterion in result.criteria:
        print(f"{'PASS' if criterion.passed else 'FAIL'} {criterion.message}")
    print(f"session: {result.directory} (bag: {result.bag}, report: {result.report_dir / 'report.md'}, "
          f"node output: {result.directory / 'nodes.log'}); {result.wall_time:.1f} s wall")
    for problem in result.problems:
        print(f"hexrotor fly: {problem}", file=sys.stderr)
    return 0 if result.passed else 1

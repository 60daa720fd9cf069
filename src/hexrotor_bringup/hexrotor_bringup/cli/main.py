"""The ``hexrotor`` command-line tool.

On a real ROS 2 install the ``ros2`` tools do the ROS tasks; in the bare (PyPI wheels) mode,
where there is no ros2cli, this tool provides thin equivalents built on the same libraries
(``hexrotor run`` finds executables through the ament index exactly as ``ros2 run`` does).
The math subcommands (``airframe info``, ``allocate``) work in both modes.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
from typing import Sequence

from hexrotor_bringup.cli import bag, fly, math_commands, record, report, setpoint, up
from hexrotor_bringup.cli.ament import CliError, find_executable, package_executables

# Subcommand modules, each with ``register(subparsers)``; handlers return an exit status.
SUBCOMMANDS = (math_commands, up, setpoint, fly, record, bag, report)


def _cmd_run(args: argparse.Namespace) -> int:
    path = find_executable(args.package, args.executable)
    argv = [path, *args.argv]
    if args.prefix:
        argv = [*shlex.split(args.prefix), *argv]
    sys.stdout.flush()
    os.execvp(argv[0], argv)  # replaces this process: signals and exit status are the node's
    return 0  # not reached


def _cmd_executables(args: argparse.Namespace) -> int:
    """List packages' executables (the ``ros2 pkg executables`` equivalent)."""
    for package in args.packages:
        for name in package_executables(package)[1]:
            print(f"{package} {name}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexrotor",
        description="hexrotor: run nodes, inspect airframes, allocate wrenches (see README.md).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = sub.add_parser(
        "run",
        help="run an installed node executable (the 'ros2 run' equivalent)",
        description="Run EXECUTABLE of PACKAGE, found through the ament index as 'ros2 run' does. "
        "Arguments after it go to the node, e.g. --ros-args --params-file f.yaml -r __ns:=/hex1.",
    )
    run.add_argument("--prefix", help="command prefix, e.g. 'gdb -ex run --args' (as ros2 run --prefix)")
    run.add_argument("package", help="package name, e.g. hexrotor_control")
    run.add_argument("executable", help="executable name, e.g. position_controller")
    run.add_argument("argv", nargs=argparse.REMAINDER, help="arguments passed to the executable")
    run.set_defaults(func=_cmd_run)

    exe = sub.add_parser("executables", help="list the executables of packages ('ros2 pkg executables')")
    exe.add_argument("packages", nargs="+", metavar="PACKAGE")
    exe.set_defaults(func=_cmd_executables)

    for command in SUBCOMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"hexrotor: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())

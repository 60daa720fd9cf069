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


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def package_executables(package: str) -> tuple[str, list[str]]:
    """``(lib_dir, names)``: the executables in ``<prefix>/lib/<package>`` (what ``ros2 run`` sees)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise CliError(f"Package '{package}' not found (is the workspace sourced? source ros2_ws/activate)") from None
    except (OSError, ValueError) as exc:  # AMENT_PREFIX_PATH unset
        raise CliError(f"cannot search the ament index: {exc} (source ros2_ws/activate)") from None
    lib_dir = os.path.join(prefix, "lib", package)
    if not os.path.isdir(lib_dir):
        return lib_dir, []
    names = sorted(
        name for name in os.listdir(lib_dir)
        if os.path.isfile(os.path.join(lib_dir, name)) and os.access(os.path.join(lib_dir, name), os.X_OK)
    )
    return lib_dir, names


def find_executable(package: str, executable: str) -> str:
    """Locate ``lib/<package>/<executable>`` under the package's ament prefix, as ``ros2 run``."""
    lib_dir, names = package_executables(package)
    if executable not in names:
        known = ", ".join(names) or "none"
        raise CliError(f"No executable '{executable}' found in package '{package}' (executables: {known})")
    return os.path.join(lib_dir, executable)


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

    for module in _PLUGIN_MODULES:
        try:
            plugin = __import__(module, fromlist=["register"])
        except ImportError as exc:
            if getattr(exc, "name", None) != module:
                raise
            continue
        plugin.register(sub)
    return parser


# Subcommand modules, each with ``register(subparsers)``; handlers return an exit status.
_PLUGIN_MODULES: tuple[str, ...] = (
    "hexrotor_control.cli_math",
    "hexrotor_control.cli_up",
    "hexrotor_control.cli_setpoint",
)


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

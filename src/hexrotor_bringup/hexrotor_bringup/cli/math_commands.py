"""``hexrotor airframe info`` and ``hexrotor allocate``: the math core on the command line.

``register(subparsers)`` adds both to the ``hexrotor`` dispatcher (cli.py); each handler
returns an exit status: 0 on success, 2 on bad input (one line on stderr, no traceback).
Rotors are numbered 1..m on the command line, as in the paper.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from hexrotor_control.allocation.allocator import Allocator
from hexrotor_control.model.airframe import Airframe, AirframeError, load_airframe
from hexrotor_control.model.params import ParamsFileError, airframe_path, config_dir, default_airframe_path

from hexrotor_bringup.analysis.airframe_report import (
    airframe_report,
    allocation_report,
    format_airframe_report,
    format_allocation_report,
)
from hexrotor_bringup.analysis.attainable import HOVER_SAMPLES


class InputError(Exception):
    """Bad user input: reported as one line on stderr, exit status 2."""


# ------------------------------------------------------------------------- helpers


def resolve_airframe(name_or_path: str | None) -> tuple[Airframe, Path]:
    """Load a shipped airframe by name (``paper_hexrotor``) or a params file by path."""
    path = default_airframe_path() if name_or_path is None else airframe_path(name_or_path)
    if not path.is_file():
        shipped = sorted(p.stem for p in (config_dir() / "airframes").glob("*.yaml"))
        raise InputError(f"no airframe file {path} (shipped airframes: {', '.join(shipped) or 'none'})")
    try:
        return load_airframe(path), path
    except (AirframeError, ParamsFileError) as exc:
        raise InputError(str(exc)) from None


def to_json(report: dict[str, Any]) -> str:
    """Indented JSON with every innermost list of numbers on one line."""
    text = json.dumps(report, indent=2)
    return re.sub(r"\[\s+([^\[\]{}\"]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)


def _handle(function: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    def run(args: argparse.Namespace) -> int:
        try:
            return function(args)
        except (InputError, ValueError) as exc:
            message = " ".join(str(exc).split())  # one line, whatever the library wrote
            print(f"hexrotor {getattr(args, 'label', '')}: error: {message}", file=sys.stderr)
            return 2

    return run


# ---------------------------------------------------------------------- airframe info


@_handle
def cmd_airframe_info(args: argparse.Namespace) -> int:
    airframe, path = resolve_airframe(args.airframe)
    if args.samples < 1:
        raise InputError("--samples must be at least 1")
    report = airframe_report(airframe, path, samples=args.samples)
    print(to_json(report) if args.json else format_airframe_report(report))
    return 0


# -------------------------------------------------------------------------- allocate


@_handle
def cmd_allocate(args: argparse.Namespace) -> int:
    airframe, _ = resolve_airframe(args.airframe)
    values = [*args.force, *args.torque, *(args.up or [])]
    if not np.isfinite(values).all():
        raise InputError("--force/--torque/--up must be finite numbers")
    failed = []
    for number in args.failed or []:
        if not 1 <= number <= airframe.rotor_count:
            raise InputError(f"--failed: rotor numbers are 1..{airframe.rotor_count}, got {number}")
        failed.append(number - 1)
    up = None if args.up is None else np.asarray(args.up, dtype=float)
    result = Allocator(airframe).allocate(np.r_[args.force, args.torque], up=up, failed=failed, method=args.method)
    shown_up = up / np.linalg.norm(up) if up is not None else None
    report = allocation_report(airframe, result, shown_up)
    print(to_json(report) if args.json else format_allocation_report(report))
    return 0


# -------------------------------------------------------------------------- register


def _add_airframe_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--airframe", metavar="FILE_OR_NAME", default=None,
        help="airframe params file, or a shipped name such as paper_hexrotor_variable_pitch "
        "(default: paper_hexrotor)",
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``airframe info`` and ``allocate`` to a ``hexrotor`` subparsers object."""
    airframe = subparsers.add_parser("airframe", help="inspect an airframe (effectiveness, hover, orthogonality)")
    actions = airframe.add_subparsers(dest="airframe_action", metavar="ACTION", required=True)
    info = actions.add_parser(
        "info", help="rotor layout, effectiveness matrix, level hover, disk-plane angle, hover share",
        description="Print an airframe's rotor layout, effectiveness matrix B (eq. 26/39), condition number, "
        "level-hover commands, disk-plane angle and force/torque orthogonality (eq. 13-15), and the share "
        "of attitudes at which it can hover within its limits.",
    )
    _add_airframe_option(info)
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.add_argument("--samples", type=int, default=HOVER_SAMPLES, help="attitudes sampled for the hover share")
    info.set_defaults(func=cmd_airframe_info, label="airframe info")

    allocate = subparsers.add_parser(
        "allocate", help="rotor commands for a body wrench (exact, or prioritized when infeasible)",
        description="Allocate a body-axes force and torque to rotor commands within limits: exact inversion "
        "(eq. 43 / 31-34) when feasible, else hard priorities torque > force along --up > rest of the force.",
    )
    _add_airframe_option(allocate)
    allocate.add_argument("--force", nargs=3, type=float, required=True, metavar=("FX", "FY", "FZ"), help="body force, N")
    allocate.add_argument("--torque", nargs=3, type=float, required=True, metavar=("TX", "TY", "TZ"), help="body torque, N m")
    allocate.add_argument("--up", nargs=3, type=float, metavar=("UX", "UY", "UZ"),
                          help="body direction holding the weight (default: the force direction)")
    allocate.add_argument("--failed", nargs="+", type=int, metavar="I", help="failed rotor numbers (1..m), held at the safe command")
    allocate.add_argument("--method", choices=("auto", "exact", "prioritized"), default="auto")
    allocate.add_argument("--json", action="store_true", help="machine-readable output")
    allocate.set_defaults(func=cmd_allocate, label="allocate")


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry (tests, ``python -m hexrotor_bringup.cli.math_commands``): only these subcommands."""
    parser = argparse.ArgumentParser(prog="hexrotor")
    register(parser.add_subparsers(dest="command", metavar="COMMAND", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())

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

from hexrotor_control.airframe import Airframe, AirframeError, load_airframe
from hexrotor_control.allocation import AllocationResult, Allocator
from hexrotor_control.attainable import HOVER_SAMPLES, HOVER_SEED, hover_feasible_fraction, max_force_world
from hexrotor_control.config_paths import airframe_path, config_dir, default_airframe_path
from hexrotor_control.effectiveness import effectiveness_matrix, reaction_matrix
from hexrotor_control.geometry import (
    characteristic_force_axes,
    disk_plane_angle,
    force_axes_angle,
    reference_normal,
    rotor_pairs,
    torque_axes_angle,
)
from hexrotor_control.params_file import ParamsFileError

WORLD_DIRECTIONS = {
    "up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0),
    "east": (1.0, 0.0, 0.0), "north": (0.0, 1.0, 0.0), "west": (-1.0, 0.0, 0.0), "south": (0.0, -1.0, 0.0),
}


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


def _clean(value: Any) -> Any:
    """JSON-ready: numpy -> lists/floats, -0.0 -> 0.0."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) + 0.0
    return value


def to_json(report: dict[str, Any]) -> str:
    """Indented JSON with every innermost list of numbers on one line."""
    text = json.dumps(report, indent=2)
    return re.sub(r"\[\s+([^\[\]{}\"]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)


def _optional_degrees(compute: Callable[[], float]) -> float | None:
    try:
        return float(np.degrees(compute()))
    except ValueError:  # not three force axes / not three opposite-spin pairs
        return None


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


def airframe_report(airframe: Airframe, path: Path | None = None, *, samples: int = HOVER_SAMPLES) -> dict[str, Any]:
    """Everything ``airframe info`` prints, as plain data."""
    matrix = effectiveness_matrix(airframe)
    allocator = Allocator(airframe)
    axes, positions, spins = airframe.axes, airframe.positions, airframe.spins
    try:
        normal = reference_normal(axes)
    except ValueError:
        normal = None
    hover = allocator.allocate(np.r_[airframe.weight * normal, np.zeros(3)]) if normal is not None else None
    report: dict[str, Any] = {
        "name": airframe.name,
        "airframe_file": str(path) if path else None,
        "rotor_kind": airframe.rotor_kind,
        "rotor_count": airframe.rotor_count,
        "command_unit": "rad" if airframe.rotor_kind == "variable_pitch" else "rad/s",
        "mass": airframe.mass,
        "weight": airframe.weight,
        "rotors": [
            {
                "number": i + 1,
                "position": positions[i],
                "axis": axes[i],
                "spin": int(spins[i]),
                "command_min": airframe.command_min[i],
                "command_max": airframe.command_max[i],
            }
            for i in range(airframe.rotor_count)
        ],
        "rotor_pairs": sorted(sorted([i + 1, j + 1]) for i, j in rotor_pairs(positions, axes, spins)),
        "thrust_coefficient": airframe.thrust_coefficient,
        "torque_coefficient": airframe.torque_coefficient,
        "effectiveness": matrix,
        "condition_number": float(np.linalg.cond(matrix)),
        "reference_plane_normal": normal,
        "level_hover_commands": hover.commands if hover is not None else None,
        "level_hover_feasible": bool(hover.feasible) if hover is not None else False,
        "disk_plane_angle_deg": _optional_degrees(lambda: disk_plane_angle(axes)),
        "alpha_deg": _optional_degrees(lambda: _alpha(axes)),
        "beta_deg": _optional_degrees(lambda: torque_axes_angle(positions, axes, spins)),
        "hover_feasible_fraction": hover_feasible_fraction(airframe, samples=samples, seed=HOVER_SEED),
        "hover_samples": samples,
        "hover_seed": HOVER_SEED,
    }
    if normal is not None:
        margins = max_force_world(airframe, np.array(list(WORLD_DIRECTIONS.values())))
        report["max_extra_force_at_level_hover_N"] = dict(zip(WORLD_DIRECTIONS, margins))
    if airframe.rotor_kind == "variable_pitch":
        report["reaction_effectiveness"] = reaction_matrix(airframe)
        report["torque_offset"] = airframe.torque_offset
        report["fixed_speed"] = airframe.fixed_speed
    return _clean(report)


def _alpha(axes: np.ndarray) -> float:
    if len(characteristic_force_axes(axes)) != 3:
        raise ValueError("not three characteristic force axes")
    return force_axes_angle(axes)


def _matrix_lines(matrix: list[list[float]], indent: str = "    ") -> list[str]:
    return [indent + " ".join(f"{v: .4e}" for v in row) for row in matrix]


def format_airframe_report(report: dict[str, Any]) -> str:
    unit = report["command_unit"]

    def deg(key: str) -> str:
        return "n/a" if report[key] is None else f"{report[key]:.2f} deg"

    lines = [
        f"airframe         {report['name']}  ({report['airframe_file']})",
        f"rotor kind       {report['rotor_kind']}, {report['rotor_count']} rotors, pairs {report['rotor_pairs']}",
        f"mass / weight    {report['mass']:g} kg / {report['weight']:.3f} N",
        f"coefficients     thrust {report['thrust_coefficient']:g}, torque {report['torque_coefficient']:g}"
        + (f", k0 {report['torque_offset']:g} N m, speed {report['fixed_speed']:g} rad/s" if "fixed_speed" in report else ""),
        "",
        " #   position (m)              axis                     spin  limits (" + unit + ")",
    ]
    for rotor in report["rotors"]:
        pos = " ".join(f"{v:+.3f}" for v in rotor["position"])
        axis = " ".join(f"{v:+.3f}" for v in rotor["axis"])
        lines.append(
            f"{rotor['number']:2d}   {pos:24s}  {axis:24s}  {rotor['spin']:+d}   "
            f"{rotor['command_min']:g} .. {rotor['command_max']:g}"
        )
    lines += ["", "effectiveness B (rows fx fy fz tx ty tz):", *_matrix_lines(report["effectiveness"])]
    if "reaction_effectiveness" in report:
        lines += ["theta^2 reaction part B_r:", *_matrix_lines(report["reaction_effectiveness"])]
    hover = report["level_hover_commands"]
    lines += [
        "",
        f"condition number {report['condition_number']:.4g}",
        f"n_xyz (body)     {report['reference_plane_normal']}",
        f"disk-plane angle {deg('disk_plane_angle_deg')}, alpha {deg('alpha_deg')}, beta {deg('beta_deg')}",
        "level hover      " + ("n/a" if hover is None else " ".join(f"{v:.3f}" for v in hover) + f" {unit}"
                               + ("" if report["level_hover_feasible"] else " (NOT feasible)")),
        f"hover feasible   {100 * report['hover_feasible_fraction']:.1f} % of attitudes "
        f"({report['hover_samples']} uniform samples, seed {report['hover_seed']})",
    ]
    margins = report.get("max_extra_force_at_level_hover_N")
    if margins:
        lines.append("extra force at level hover (N): " + ", ".join(f"{k} {v:.1f}" for k, v in margins.items()))
    return "\n".join(lines)


@_handle
def cmd_airframe_info(args: argparse.Namespace) -> int:
    airframe, path = resolve_airframe(args.airframe)
    if args.samples < 1:
        raise InputError("--samples must be at least 1")
    report = airframe_report(airframe, path, samples=args.samples)
    print(to_json(report) if args.json else format_airframe_report(report))
    return 0


# -------------------------------------------------------------------------- allocate


def allocation_report(airframe: Airframe, result: AllocationResult, up: np.ndarray | None) -> dict[str, Any]:
    return _clean({
        "airframe": airframe.name,
        "method": result.method,
        "feasible": result.feasible,
        "command_unit": "rad" if airframe.rotor_kind == "variable_pitch" else "rad/s",
        "rotor_commands": result.commands,
        "saturated": result.saturated,
        "failed_rotors": [int(i) + 1 for i in np.flatnonzero(result.failed)],
        "demanded_force": result.demanded_wrench[:3],
        "demanded_torque": result.demanded_wrench[3:],
        "achieved_force": result.achieved_wrench[:3],
        "achieved_torque": result.achieved_wrench[3:],
        "unallocated_force": result.unallocated_wrench[:3],
        "unallocated_torque": result.unallocated_wrench[3:],
        "up": up,
        "solve_time_s": result.solve_time_s,
    })


def format_allocation_report(report: dict[str, Any]) -> str:
    def vec(key: str) -> str:
        return " ".join(f"{v:+10.4f}" for v in report[key])

    status = "feasible" if report["feasible"] else "INFEASIBLE (priorities: torque, force along up, rest)"
    lines = [
        f"airframe {report['airframe']}: {report['method']}, {status}, {1e6 * report['solve_time_s']:.0f} us",
        "",
        " #   command (" + report["command_unit"] + ")   saturated",
    ]
    for i, (command, saturated) in enumerate(zip(report["rotor_commands"], report["saturated"])):
        flag = "failed" if (i + 1) in report["failed_rotors"] else ("yes" if saturated else "")
        lines.append(f"{i + 1:2d}   {command:12.4f}    {flag}")
    lines += [
        "",
        f"force  demanded {vec('demanded_force')}   achieved {vec('achieved_force')}  N",
        f"torque demanded {vec('demanded_torque')}   achieved {vec('achieved_torque')}  N m",
    ]
    return "\n".join(lines)


@_handle
def cmd_allocate(args: argparse.Namespace) -> int:
    airframe, _ = resolve_airframe(args.airframe)
    values = [*args.force, *args.torque, *(args.up or [])]
    if not np.all(np.isfinite(values)):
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
    """Stand-alone entry (tests, ``python -m hexrotor_control.cli_math``): only these subcommands."""
    parser = argparse.ArgumentParser(prog="hexrotor")
    register(parser.add_subparsers(dest="command", metavar="COMMAND", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())

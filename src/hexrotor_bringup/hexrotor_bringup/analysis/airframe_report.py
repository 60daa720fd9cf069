"""What ``hexrotor airframe info`` and ``hexrotor allocate`` report, as plain data and as text."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np
from hexrotor_control.allocation.allocator import AllocationResult, Allocator
from hexrotor_control.allocation.demand import hover_allocation
from hexrotor_control.allocation.hover_attitudes import DEFAULT_MARGIN, HoverEnvelope
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.effectiveness import effectiveness_matrix, reaction_matrix
from hexrotor_control.model.geometry import (
    characteristic_force_axes,
    disk_plane_angle,
    force_axes_angle,
    level_attitude,
    reference_plane_normal,
    rotor_pairs,
    torque_axes_angle,
)

from hexrotor_bringup.analysis.attainable import HOVER_SAMPLES, HOVER_SEED, hover_feasible_fraction, max_force_world

TILT_DIRECTIONS = 36  # tilt directions about the reference-plane normal for the "can carry" line
WORLD_DIRECTIONS = {
    "up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0),
    "east": (1.0, 0.0, 0.0), "north": (0.0, 1.0, 0.0), "west": (-1.0, 0.0, 0.0), "south": (0.0, -1.0, 0.0),
}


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


def _optional_degrees(compute: Callable[[], float]) -> float | None:
    try:
        return float(np.degrees(compute()))
    except ValueError:  # not three force axes / not three opposite-spin pairs
        return None


def airframe_report(airframe: Airframe, path: Path | None = None, *, samples: int = HOVER_SAMPLES) -> dict[str, Any]:
    """Everything ``airframe info`` prints, as plain data."""
    matrix = effectiveness_matrix(airframe)
    allocator = Allocator(airframe)
    axes, positions, spins = airframe.axes, airframe.positions, airframe.spins
    try:
        normal = reference_plane_normal(axes)
    except ValueError:
        normal = None
    hover = hover_allocation(airframe, level_attitude(0.0, airframe), allocator) if normal is not None else None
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
        report["can_carry"] = _can_carry(airframe)
    if airframe.rotor_kind == "variable_pitch":
        report["reaction_effectiveness"] = reaction_matrix(airframe)
        report["torque_offset"] = airframe.torque_offset
        report["fixed_speed"] = airframe.fixed_speed
    return _clean(report)


def _can_carry(airframe: Airframe) -> dict[str, Any]:
    """The attitudes it can hover at with the attitude controller's default margin: per tilt
    direction the largest tilt from level up to which every tilt can (min and max over the
    directions), and whether it can upside down (reference-plane normal pointing down)."""
    envelope = HoverEnvelope(airframe)
    tilts = np.degrees(envelope.hoverable_tilts(DEFAULT_MARGIN, TILT_DIRECTIONS))
    upside_down = envelope.upside_down_margin()
    return {"margin": DEFAULT_MARGIN, "level_margin": envelope.level_margin(), "tilt_directions": TILT_DIRECTIONS,
            "max_tilt_deg_min": tilts.min(), "max_tilt_deg_max": tilts.max(),
            "upside_down_margin": upside_down, "upside_down": bool(upside_down >= DEFAULT_MARGIN)}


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
    carry = report.get("can_carry")
    if carry:
        margin = f"margin {carry['margin']:g} of each rotor's range, level has {carry['level_margin']:.3f}"
        if carry["max_tilt_deg_min"] >= 180.0:
            lines.append(f"can carry        any attitude ({margin})")
        else:
            lines.append(
                f"can carry        tilts from level up to {carry['max_tilt_deg_min']:.1f} .. "
                f"{carry['max_tilt_deg_max']:.1f} deg ({carry['tilt_directions']} directions; {margin}); upside down: "
                + ("yes" if carry["upside_down"] else f"no (margin {carry['upside_down_margin']:.3f})"))
    return "\n".join(lines)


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

"""Maneuver files: what a test session flies (``config/maneuvers/*.yaml``, docs/maneuvers.md).

:func:`load_maneuver` reads and validates one file, :func:`compile_maneuver` turns it into a
:class:`FlightPlan` (the setpoints to publish and the parameters to set, for ``hexrotor fly``).
No rclpy here.
"""
from __future__ import annotations

import os
from pathlib import Path

from hexrotor_control.model.params import config_dir

from hexrotor_bringup.maneuvers.plan import FlightPlan, compile_maneuver, node_parameter, trajectory_point_limit
from hexrotor_bringup.maneuvers.schema import Criterion, Maneuver, ManeuverError, load_maneuver

__all__ = ["Criterion", "FlightPlan", "Maneuver", "ManeuverError", "compile_maneuver", "list_maneuvers",
           "load_maneuver", "maneuver_path", "maneuvers_dir", "node_parameter", "trajectory_point_limit"]


def maneuvers_dir() -> Path:
    """The shipped maneuver files: ``config_dir()/maneuvers``."""
    return config_dir() / "maneuvers"


def list_maneuvers() -> list[str]:
    """Names of the shipped maneuvers, sorted."""
    directory = maneuvers_dir()
    return sorted(path.stem for path in directory.glob("*.yaml")) if directory.is_dir() else []


def maneuver_path(name_or_path: str | Path) -> Path:
    """A shipped maneuver by name (``paper_viii_b``) or a file as given (ends in .yaml/.yml or has a
    directory); :class:`ManeuverError` if there is no such file."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or os.sep in text:
        path = Path(text)
        if not path.is_file():
            raise ManeuverError(f"{path}: no such maneuver file")
        return path
    path = maneuvers_dir() / f"{text}.yaml"
    if not path.is_file():
        shipped = ", ".join(list_maneuvers()) or "none"
        raise ManeuverError(f"no maneuver named {text!r} in {maneuvers_dir()} (shipped: {shipped})")
    return path

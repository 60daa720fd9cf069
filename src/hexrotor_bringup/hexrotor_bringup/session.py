"""A recorded flight session: a maneuver file flown by the node set, its bag, its report, its verdict.

`hexrotor fly` and `make demo` call :func:`fly_session`. A session directory holds ``bag/`` (the
rosbag2 MCAP bag), ``report/`` (figures, report.md, report.json) and ``nodes.log`` (every node's
output). The verdict fails when a process died, the recorder did not finish its bag, or a
criterion of the maneuver file failed.
"""
from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Callable

from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.params import airframe_path

from hexrotor_bringup.flight import FlightOutcome, NodeSetPlan, ParameterChange, fly_plan
from hexrotor_bringup.maneuvers import compile_maneuver, load_maneuver, maneuver_path
from hexrotor_bringup.recording.recorder import start_recorder_process
from hexrotor_bringup.reporting.report import build_report, evaluate_criteria

SESSIONS_DIR = Path("sessions")


@dataclass
class SessionResult:
    directory: Path
    bag: Path
    report_dir: Path
    outcome: FlightOutcome
    report: dict[str, Any] | None = None
    criteria: list[Any] = field(default_factory=list)  # reporting CriterionResult
    problems: list[str] = field(default_factory=list)  # why the session failed; empty when it passed
    wall_time: float = 0.0

    @property
    def passed(self) -> bool:
        return not self.problems


def default_directory(maneuver: str) -> Path:
    return SESSIONS_DIR / f"{maneuver}_{datetime.now().strftime('%Y_%m_%d-%H_%M_%S')}"


def node_set_plan(maneuver_name: str, airframe: str | None = None) -> tuple[NodeSetPlan, Any]:
    """The maneuver file compiled for the node set; and the maneuver (its criteria, its name)."""
    maneuver = load_maneuver(maneuver_path(maneuver_name))
    airframe_name = airframe or maneuver.airframe
    compiled = compile_maneuver(maneuver, load_airframe(airframe_path(airframe_name)))
    plan = NodeSetPlan(
        label=maneuver.name, airframe=airframe_name, duration=maneuver.duration, pose=compiled.initial_pose,
        trajectory_header_ns=compiled.trajectory_header_ns, trajectory=tuple(compiled.trajectory_points),
        parameters=tuple(compiled.startup_parameters),
        parameter_changes=tuple(ParameterChange(t, node, name, value)
                                for t, node, name, value in compiled.parameter_changes))
    return plan, maneuver


def fly_session(maneuver_name: str, airframe: str | None = None, mode: str = "lockstep",
                directory: Path | None = None, namespace: str = "/hexrotor",
                progress: Callable[[float], None] | None = None, command_line: str | None = None) -> SessionResult:
    """Fly ``maneuver_name`` (a name in config/maneuvers or a file), record it, report on it."""
    plan, maneuver = node_set_plan(maneuver_name, airframe)
    directory = Path(directory) if directory else default_directory(maneuver.name)
    if directory.exists() and any(directory.iterdir()):
        raise FileExistsError(f"session directory {directory} exists and is not empty")
    directory.mkdir(parents=True, exist_ok=True)
    bag, report_dir = directory / "bag", directory / "report"
    started = time.monotonic()
    with open(directory / "nodes.log", "wb") as log:
        outcome = fly_plan(plan, namespace, log, mode, progress=progress,
                           recorder=lambda: start_recorder_process(
                               bag, namespace, plan.airframe, command_line=command_line, stdout=log,
                               stderr=subprocess.STDOUT))
    result = SessionResult(directory, bag, report_dir, outcome)
    if outcome.node_failure:
        result.problems.append(outcome.node_failure)
    if outcome.recorder_status != 0:
        result.problems.append(f"the recorder exited with status {outcome.recorder_status}")
    if bag.is_dir():
        result.report = build_report(bag, report_dir, airframe=plan.airframe, namespace=namespace)
        result.criteria = evaluate_criteria(result.report["metrics"], list(maneuver.criteria))
        result.problems += [f"criterion failed: {c.message}" for c in result.criteria if not c.passed]
    else:
        result.problems.append(f"no bag was written ({bag})")
    result.wall_time = time.monotonic() - started
    return result

"""The report's figures: PNG files drawn with matplotlib (Agg backend, no display needed).

Every figure has a title, labelled axes with units, and the saturation / infeasible / failsafe
episodes shaded (legend at the bottom). A figure whose data is missing is skipped with a reason.
Attitudes are shown as roll, pitch, yaw (ZYX Euler angles, deg) of R R0^-1, R0 being the
airframe's level tilt (:func:`geometry.tilt_rotation`): a level vehicle shows roll = pitch = 0 and
its heading as yaw, whatever the airframe's level quaternion is.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import matplotlib
import numpy as np
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.geometry import tilt_rotation
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from scipy.spatial.transform import Rotation

from hexrotor_bringup.analysis.metrics import normalized_step
from hexrotor_bringup.analysis.scenarios import attitude_error_angle, attitude_progress
from hexrotor_bringup.reporting.episodes import KINDS, Episodes
from hexrotor_bringup.reporting.references import FlightTrace
from hexrotor_bringup.reporting.session_data import SessionData
from hexrotor_bringup.reporting.steps import Step

matplotlib.use("Agg")  # files only, never a display

# How each episode kind is shaded (fill or hatch, so that overlapping kinds stay apart) and named.
EPISODE_STYLE = {
    "saturated": ({"facecolor": "#f4a261", "alpha": 0.3}, "rotor saturated"),
    "infeasible": ({"facecolor": "none", "edgecolor": "#e63946", "hatch": "///", "alpha": 0.55}, "infeasible"),
    "failsafe": ({"facecolor": "#7b2cbf", "alpha": 0.22}, "failsafe"),
}
SETPOINT_STYLE = {"color": "#d62828", "linestyle": "--", "linewidth": 1.4, "drawstyle": "steps-post"}
ESTIMATE_STYLE = {"color": "#1d3557", "linewidth": 1.2}
DPI = 110


@dataclass(frozen=True)
class FigureResult:
    name: str  # file stem, e.g. "position"
    title: str
    file: str | None  # file name in the output directory; None when skipped
    skipped: str | None = None  # why there is no figure
    description: str = ""  # how to read it


@dataclass(frozen=True)
class FigureInputs:
    """What the figures draw, on the report's time axis (s)."""

    session: SessionData
    trace: FlightTrace
    t: np.ndarray  # time of each trace row
    origin_ns: int  # report time 0 in stamp ns
    time_label: str
    airframe: Airframe
    command_min: np.ndarray
    command_max: np.ndarray
    limits_source: str
    episodes: Episodes  # to shade: during the flight and after the last odometry
    steps: list[Step]
    series_t: dict[str, np.ndarray]  # report time (s) of each rotor_cmd, rotor_state, allocation/status message

    @property
    def after_odometry(self) -> bool:
        """Some stream goes on after the last odometry sample (marked in the figures)."""
        return any(t.size and float(np.max(t)) > float(self.t[-1]) + 1e-6 for t in self.series_t.values())


def attitude_rpy_from_level(attitudes: np.ndarray, airframe: Airframe) -> np.ndarray:
    """(n, 3) roll, pitch, yaw in deg (ZYX Euler angles of R R0^-1), each unwrapped over time."""
    relative = Rotation.from_quat(np.asarray(attitudes).reshape(-1, 4)) * tilt_rotation(airframe).inv()
    with np.errstate(all="ignore"):
        yaw_pitch_roll = relative.as_euler("ZYX")
    return np.degrees(np.unwrap(yaw_pitch_roll[:, ::-1], axis=0))


def _new_figure(rows: int, cols: int, height_per_row: float = 2.2) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(11.0 if cols > 1 else 10.0, 1.2 + height_per_row * rows), dpi=DPI, layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).reshape(rows, cols)
    return fig, axes


def _shade(ax, episodes: Episodes, start: float = -math.inf, end: float = math.inf, shift: float = 0.0) -> set[str]:
    """Shade the episodes overlapping [start, end] (moved by -shift); the kinds shaded."""
    shaded = set()
    for episode in episodes.all():
        if episode.end < start or episode.start > end:
            continue
        style, _ = EPISODE_STYLE[episode.kind]
        stop = episode.end if episode.end > episode.start else episode.start + 1e-3
        ax.axvspan(max(episode.start, start) - shift, min(stop, end) - shift, linewidth=0, zorder=0, **style)
        shaded.add(episode.kind)
    return shaded


def _bottom_legend(fig: Figure, handles: list, shaded: set[str]) -> None:
    """One legend under the plots: the curves (if given) and the shaded episode kinds."""
    handles = list(handles) + [Patch(linewidth=0, label=f"shaded: {EPISODE_STYLE[k][1]}", **EPISODE_STYLE[k][0])
                               for k in KINDS if k in shaded]
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5), fontsize=9)


def _decorate(fig: Figure, axes: np.ndarray, inputs: FigureInputs, title: str, shared_lines: bool = True) -> None:
    """Title, x labels on the bottom row, grid, episodes shaded, step marks, and the legend under the
    plots (with the curves of the first plot when every plot draws the same ones)."""
    fig.suptitle(title, fontsize=13)
    shaded: set[str] = set()
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        shaded |= _shade(ax, inputs.episodes)
        for step in inputs.steps:
            ax.axvline(step.time, color="0.45", linestyle=":", linewidth=1.0, zorder=1)
        if inputs.after_odometry:
            ax.axvline(inputs.t[-1], color="k", linestyle="--", linewidth=0.9, zorder=1)
    for ax in axes[-1]:
        ax.set_xlabel(inputs.time_label)
    for ax in axes[0]:
        if inputs.after_odometry:
            ax.annotate("odometry ends", (inputs.t[-1], 1.0), xycoords=("data", "axes fraction"), xytext=(0, 2),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8)
        for step in inputs.steps:
            ax.annotate(f"step {step.number}", (step.time, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(0, 2), textcoords="offset points", ha="center", va="bottom", fontsize=8, color="0.3")
    handles = axes.flat[0].get_legend_handles_labels()[0] if shared_lines else []
    _bottom_legend(fig, handles, shaded)


def _save(fig: Figure, out_dir: Path, name: str) -> str:
    file = f"{name}.png"
    fig.savefig(out_dir / file)
    return file


# ---------------------------------------------------------------- one function per figure
def position_figure(inputs: FigureInputs, out_dir: Path) -> str:
    fig, axes = _new_figure(3, 1)
    trace = inputs.trace
    for a, label in enumerate("xyz"):
        ax = axes[a, 0]
        ax.plot(inputs.t, trace.reference_position[:, a], label="setpoint", **SETPOINT_STYLE)
        ax.plot(inputs.t, trace.position[:, a], label="estimate (odom)", **ESTIMATE_STYLE)
        ax.set_ylabel(f"{label} (m)")
    _decorate(fig, axes, inputs, "Position: setpoint vs estimate (world frame odom, ENU)")
    return _save(fig, out_dir, "position")


def attitude_figure(inputs: FigureInputs, out_dir: Path) -> str:
    fig, axes = _new_figure(3, 1)
    measured = attitude_rpy_from_level(inputs.trace.attitude, inputs.airframe)
    reference = attitude_rpy_from_level(inputs.trace.reference_attitude, inputs.airframe)
    for a, label in enumerate(("roll", "pitch", "yaw")):
        ax = axes[a, 0]
        ax.plot(inputs.t, reference[:, a], label="setpoint", **SETPOINT_STYLE)
        ax.plot(inputs.t, measured[:, a], label="estimate (odom)", **ESTIMATE_STYLE)
        ax.set_ylabel(f"{label} (deg)")
    _decorate(fig, axes, inputs, "Attitude relative to level: setpoint vs estimate (ZYX Euler of R R0⁻¹)")
    return _save(fig, out_dir, "attitude")


def error_figure(inputs: FigureInputs, out_dir: Path) -> str:
    fig, axes = _new_figure(2, 1, 2.6)
    trace = inputs.trace
    error = trace.position - trace.reference_position
    ax = axes[0, 0]
    for a, (label, color) in enumerate(zip("xyz", ("#1f77b4", "#2ca02c", "#ff7f0e"))):
        ax.plot(inputs.t, error[:, a], color=color, linewidth=1.0, label=f"{label}")
    ax.plot(inputs.t, np.linalg.norm(error, axis=1), color="k", linewidth=1.4, label="|error|")
    ax.set_ylabel("position error (m)")
    ax.legend(loc="best", fontsize=8, ncols=4)
    ax = axes[1, 0]
    ax.plot(inputs.t, np.degrees(attitude_error_angle(trace.attitude, trace.reference_attitude)), color="k",
            linewidth=1.2, label="rotation angle estimate -> setpoint")
    ax.set_ylabel("attitude error (deg)")
    ax.legend(loc="best", fontsize=8)
    _decorate(fig, axes, inputs, "Tracking error: position (estimate − setpoint) and attitude error angle",
              shared_lines=False)
    return _save(fig, out_dir, "errors")


def _rotor_unit(inputs: FigureInputs) -> str:
    return "rad" if inputs.airframe.rotor_kind == "variable_pitch" else "rad/s"


def _rotor_colors(count: int) -> list:
    from matplotlib import colormaps

    palette = colormaps["tab10"]
    return [palette(i % 10) for i in range(count)]


def rotor_command_figure(inputs: FigureInputs, out_dir: Path) -> str:
    cmd = inputs.session.rotor_cmd
    assert cmd is not None
    fig, axes = _new_figure(1, 1, 4.2)
    ax = axes[0, 0]
    t = inputs.series_t["rotor_cmd"]
    colors = _rotor_colors(cmd.values.shape[1])
    for i in range(cmd.values.shape[1]):
        ax.plot(t, cmd.values[:, i], color=colors[i], linewidth=1.0, label=f"rotor {i + 1}")
    low, high = inputs.command_min, inputs.command_max
    shared = np.all(low == low[0]) and np.all(high == high[0])
    for i in range(1 if shared else low.size):
        color = "k" if shared else colors[i]
        ax.axhline(low[i], color=color, linestyle="--", linewidth=1.0, label="command_min" if i == 0 else None)
        ax.axhline(high[i], color=color, linestyle="-.", linewidth=1.0, label="command_max" if i == 0 else None)
    bottom = min(float(np.min(low)), float(np.nanmin(cmd.values)))
    top = max(float(np.max(high)), float(np.nanmax(cmd.values)))
    ax.set_ylim(bottom - 0.05 * (top - bottom), top + 0.05 * (top - bottom))
    ax.set_ylabel(f"rotor command ({_rotor_unit(inputs)})")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    _decorate(fig, axes, inputs, f"Rotor commands (rotor_cmd) and their limits ({inputs.limits_source})",
              shared_lines=False)
    return _save(fig, out_dir, "rotor_commands")


def rotor_state_values(inputs: FigureInputs) -> np.ndarray:
    """The actual rotor states: fixed pitch speeds from ``velocity``, variable pitch from ``position``."""
    state = inputs.session.rotor_state
    assert state is not None
    return state.position if inputs.airframe.rotor_kind == "variable_pitch" else state.velocity


def rotor_tracking_figure(inputs: FigureInputs, out_dir: Path) -> str:
    cmd, state = inputs.session.rotor_cmd, inputs.session.rotor_state
    assert cmd is not None and state is not None
    count = cmd.values.shape[1]
    actual = rotor_state_values(inputs)
    rows = math.ceil(count / 2)
    fig, axes = _new_figure(rows, 2, 1.9)
    t_cmd, t_state = inputs.series_t["rotor_cmd"], inputs.series_t["rotor_state"]
    unit = _rotor_unit(inputs)
    for i in range(rows * 2):
        ax = axes.flat[i]
        if i >= count:
            ax.set_visible(False)
            continue
        ax.plot(t_cmd, cmd.values[:, i], label="command", **{**SETPOINT_STYLE, "linewidth": 1.1})
        if i < actual.shape[1]:
            ax.plot(t_state, actual[:, i], label="actual (rotor_state)", **ESTIMATE_STYLE)
        ax.set_ylabel(f"rotor {i + 1} ({unit})")
    _decorate(fig, axes, inputs, "Rotor commands vs actual rotor state")
    return _save(fig, out_dir, "rotor_tracking")


def wrench_figure(inputs: FigureInputs, out_dir: Path) -> str:
    status = inputs.session.status
    assert status is not None
    fig, axes = _new_figure(3, 2, 2.0)
    t = inputs.series_t["allocation/status"]
    for j in range(6):
        ax = axes[j % 3, j // 3]
        axis = "xyz"[j % 3]
        ax.plot(t, status.demanded[:, j], label="demanded", **{**SETPOINT_STYLE, "drawstyle": "default"})
        ax.plot(t, status.achieved[:, j], label="achieved", **ESTIMATE_STYLE)
        ax.set_ylabel(f"body force {axis} (N)" if j < 3 else f"body torque {axis} (N m)")
    _decorate(fig, axes, inputs, "Body wrench (body axes): demanded vs achieved (allocation/status)")
    return _save(fig, out_dir, "wrench")


def step_response_figure(inputs: FigureInputs, out_dir: Path) -> str:
    steps = [s for s in inputs.steps if s.axes]
    fig, axes = _new_figure(len(steps), 1, 2.4)
    trace = inputs.trace
    shaded: set[str] = set()
    for ax, step in zip(axes[:, 0], steps):
        tau = inputs.t[step.start:step.end] - step.time
        for axis in step.axes:
            if axis.name == "attitude":
                y, _ = attitude_progress(trace.attitude[step.start:step.end], step.attitude_from, step.attitude_to)
            else:
                y = trace.position[step.start:step.end, "xyz".index(axis.name[-1])]
            figures = axis.figures
            label = axis.name if figures is None else (
                f"{axis.name}: ζ {figures['damping_ratio']:.2f}, ωn {figures['natural_frequency']:.2f} rad/s, "
                f"overshoot {100 * figures['overshoot']:.1f} %")
            ax.plot(tau, normalized_step(y, axis.initial, axis.target), linewidth=1.2, label=label)
        ax.axhline(1.0, color="k", linewidth=0.8)
        ax.axhspan(0.98, 1.02, color="0.6", alpha=0.25, linewidth=0, label="2 % band")
        shaded |= _shade(ax, inputs.episodes, step.time, step.end_time, shift=step.time)
        ax.set_ylabel(f"step {step.number} at {step.time:.2f} s\n(share of the step)")
        ax.legend(loc="lower right", fontsize=8)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time since the step (s)")
    fig.suptitle("Step responses, normalised: 0 = before the step, 1 = the setpoint", fontsize=13)
    _bottom_legend(fig, [], shaded)
    return _save(fig, out_dir, "step_responses")


# ---------------------------------------------------------------- all of them
FIGURES: tuple[tuple[str, str, Callable[[FigureInputs], str | None], Callable[[FigureInputs, Path], str], str], ...] = (
    ("position", "Position setpoint vs estimate", lambda i: None, position_figure,
     "x, y, z of the setpoint (dashed, steps) and the odometry estimate, world frame."),
    ("attitude", "Attitude setpoint vs estimate", lambda i: None, attitude_figure,
     "roll, pitch, yaw relative to level (ZYX Euler angles of R R0^-1, deg); level = 0 roll, 0 pitch."),
    ("errors", "Position and attitude error", lambda i: None, error_figure,
     "position error per axis and its norm (m); attitude error as the rotation angle to the setpoint (deg)."),
    ("rotor_commands", "Rotor commands with limits",
     lambda i: None if i.session.rotor_cmd is not None else "no rotor_cmd", rotor_command_figure,
     "every rotor's command with command_min (dashed) and command_max (dash-dot)."),
    ("rotor_tracking", "Rotor commands vs actual rotor state",
     lambda i: None if i.session.rotor_cmd is not None and i.session.rotor_state is not None
     else "no " + " and no ".join(n for n, s in (("rotor_cmd", i.session.rotor_cmd),
                                                 ("rotor_state", i.session.rotor_state)) if s is None),
     rotor_tracking_figure, "per rotor: the command (dashed) and the measured rotor state (solid)."),
    ("wrench", "Body wrench demanded vs achieved",
     lambda i: None if i.session.status is not None else "no allocation/status", wrench_figure,
     "force (N) and torque (N m) in body axes: what the allocator was asked for and what its commands give."),
    ("step_responses", "Step responses (normalised)",
     lambda i: None if any(s.axes for s in i.steps) else "no step in the reference", step_response_figure,
     "each step's axes normalised to 0 (before) .. 1 (setpoint), with the 2 % band and the fitted zeta, omega_n."),
)


def write_figures(inputs: FigureInputs, out_dir: Path) -> list[FigureResult]:
    """Draw every figure into ``out_dir``; a figure without its data is listed as skipped."""
    results = []
    for name, title, missing, draw, description in FIGURES:
        reason = missing(inputs)
        if reason is not None:
            results.append(FigureResult(name, title, None, reason, description))
            continue
        results.append(FigureResult(name, title, draw(inputs, out_dir), None, description))
    return results

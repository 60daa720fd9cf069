"""Steps in the reference, and the step-response figures of each (the demo's estimators).

A step is a reference change, at an odometry sample, to a pose setpoint that moves the position
by more than :data:`POSITION_STEP` on an axis or the attitude by more than :data:`ATTITUDE_STEP`
from the reference in force just before (before the first setpoint: the hold, i.e. the first
odometry's position, level at its yaw). A trajectory is never a step. The window of a step runs
from its sample to the next reference change (any change above :data:`CHANGE_TOLERANCE`), or to
the end of the odometry.

Per position axis that stepped, and for the attitude (the rotation about the step's axis,
:func:`scenarios.attitude_progress`), the figures are those of :func:`scenarios.step_axis` — as in
``scripts/demo.py`` — plus the 10-90 % rise time (:func:`metrics.rise_time`), with time measured
from the step's sample. The fit simulates on the sample times, which must be equally spaced: a
window whose odometry stamps are not (a dropped sample) is first interpolated linearly onto a
uniform grid at its median period, and the step says so (``resampled``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from hexrotor_bringup.analysis import metrics
from hexrotor_bringup.analysis.scenarios import attitude_progress, step_axis
from hexrotor_bringup.reporting.references import FlightTrace

POSITION_STEP = 0.01  # m, on one axis
ATTITUDE_STEP = math.radians(1.0)  # rad
CHANGE_TOLERANCE = 1e-6  # m or rad: a smaller difference is the same reference
MIN_SAMPLES = 10  # a window with fewer odometry samples gets no figures
AXES = ("x", "y", "z")
FIGURE_NAMES = ("damping_ratio", "natural_frequency", "overshoot", "peak_time", "settling_time",
                "rise_time", "steady_state_error")


@dataclass(frozen=True)
class AxisFigures:
    """Step-response figures of one axis of one step; ``problem`` says why there are none."""

    name: str  # position_x, position_y, position_z or attitude
    initial: float  # m (position) or 0 (attitude: progress along the step axis, rad)
    target: float  # m, or the step's rotation angle, rad
    figures: dict[str, float] | None  # FIGURE_NAMES -> value (s, fraction, rad/s, m or rad)
    problem: str | None = None
    resampled: float | None = None  # the uniform period (s) the window was resampled onto, if it was


@dataclass(frozen=True)
class Step:
    number: int  # 1, 2, ... in time order
    start: int  # first row of the window in the FlightTrace
    end: int  # one past its last row
    time: float  # s, of the step's sample (on the report's time axis)
    end_time: float  # s, of the window's last sample
    position_from: np.ndarray
    position_to: np.ndarray
    attitude_from: np.ndarray
    attitude_to: np.ndarray
    attitude_angle: float  # rad
    axes: tuple[AxisFigures, ...]


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude()


def reference_changes(trace: FlightTrace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row: (changed, largest position change per axis (n, 3), attitude change rad) against the
    row before (row 0: against the hold)."""
    before_p = np.vstack([trace.hold_position, trace.reference_position[:-1]])
    before_q = np.vstack([trace.hold_attitude, trace.reference_attitude[:-1]])
    dp = np.abs(trace.reference_position - before_p)
    dq = _angles(before_q, trace.reference_attitude) if len(before_q) else np.zeros(0)
    changed = (dp.max(axis=1, initial=0.0) > CHANGE_TOLERANCE) | (dq > CHANGE_TOLERANCE)
    return changed, dp, dq


def _figures(t: np.ndarray, y: np.ndarray, initial: float, target: float) -> dict[str, float]:
    result = step_axis(t, y, initial, target)
    values = {name: float(getattr(result, name)) for name in FIGURE_NAMES if name != "rise_time"}
    values["rise_time"] = metrics.rise_time(t, y, initial, target)
    return {name: values[name] for name in FIGURE_NAMES}


def uniform_window(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float | None]:
    """(t, y, None) if the samples are equally spaced (what the fit's simulation needs), else ``y``
    interpolated linearly onto a uniform grid at the median period: (grid, values, period)."""
    intervals = np.diff(t)
    if intervals.size == 0 or np.allclose(intervals, intervals[0]):
        return t, y, None
    period = float(np.median(intervals))
    grid = t[0] + period * np.arange(int(math.floor((t[-1] - t[0]) / period + 1e-9)) + 1)
    return grid, np.interp(grid, t, y), period


def _axis(name: str, t: np.ndarray, y: np.ndarray, initial: float, target: float) -> AxisFigures:
    if t.size < MIN_SAMPLES:
        return AxisFigures(name, initial, target, None, f"window of {t.size} samples (< {MIN_SAMPLES})")
    t, y, period = uniform_window(t, y)
    try:
        with np.errstate(all="ignore"):
            return AxisFigures(name, initial, target, _figures(t, y, initial, target), resampled=period)
    except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
        return AxisFigures(name, initial, target, None, f"no fit: {exc}", period)


def detect_steps(trace: FlightTrace, t: np.ndarray) -> list[Step]:
    """The steps of ``trace`` with their figures; ``t`` is the report's time (s) of each row."""
    changed, dp, dq = reference_changes(trace)
    change_rows = np.flatnonzero(changed)
    steps: list[Step] = []
    for k, row in enumerate(change_rows):
        row = int(row)
        moved = [a for a in range(3) if dp[row, a] > POSITION_STEP]
        turned = bool(dq[row] > ATTITUDE_STEP)
        if trace.reference_kind[row] != "pose" or not (moved or turned):
            continue
        end = int(change_rows[k + 1]) if k + 1 < change_rows.size else len(t)
        before_p = trace.hold_position if row == 0 else trace.reference_position[row - 1]
        before_q = trace.hold_attitude if row == 0 else trace.reference_attitude[row - 1]
        after_p, after_q = trace.reference_position[row], trace.reference_attitude[row]
        tau = t[row:end] - t[row]
        axes = [_axis(f"position_{AXES[a]}", tau, trace.position[row:end, a], float(before_p[a]), float(after_p[a]))
                for a in moved]
        if turned:
            progress, angle = attitude_progress(trace.attitude[row:end], before_q, after_q)
            axes.append(_axis("attitude", tau, progress, 0.0, angle))
        steps.append(Step(len(steps) + 1, row, end, float(t[row]), float(t[end - 1]), before_p.copy(),
                          after_p.copy(), before_q.copy(), after_q.copy(), float(dq[row]), tuple(axes)))
    return steps


def step_metrics(steps: list[Step]) -> dict[str, float | None]:
    """Flat metrics ``step<n>.time``, ``step<n>.<axis>.step`` and ``step<n>.<axis>.<figure>``."""
    out: dict[str, float | None] = {"steps.count": float(len(steps))}
    for step in steps:
        prefix = f"step{step.number}"
        out[f"{prefix}.time"] = step.time
        out[f"{prefix}.window"] = step.end_time - step.time
        for axis in step.axes:
            out[f"{prefix}.{axis.name}.step"] = axis.target - axis.initial
            for name in FIGURE_NAMES:
                out[f"{prefix}.{axis.name}.{name}"] = None if axis.figures is None else axis.figures[name]
    return out

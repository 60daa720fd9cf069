"""The flight report: ``report.json``, ``report.md``, the figures and a PlotJuggler layout, from a bag alone.

:func:`build_report` reads the bag (:mod:`bag_reader`), rebuilds the reference
(:mod:`references`), finds the steps (:mod:`steps`) and episodes (:mod:`episodes`), draws the
figures (:mod:`figures`) and writes everything to the output directory. ``report.json`` has a
flat ``metrics`` dict of stable dotted names (docs/reports.md lists them) that
:func:`evaluate_criteria` checks against pass/fail bounds. A value that is not a finite number
(a response that never settled, a metric of a topic that is missing) is ``null`` in the JSON.
"""
from __future__ import annotations

import json
import math
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml
from hexrotor_control.model.airframe import Airframe, AirframeError, airframe_from_params, load_airframe
from hexrotor_control.model.params import ParamsFileError, airframe_path, flatten

from hexrotor_bringup.analysis.scenarios import attitude_error_angle
from hexrotor_bringup.reporting.bag_reader import read_session
from hexrotor_bringup.reporting.episodes import (
    KINDS,
    Episodes,
    episode_metrics,
    find_episodes,
    metric_topic_name,
    topic_table,
)
from hexrotor_bringup.reporting.figures import FIGURES, FigureInputs, write_figures
from hexrotor_bringup.reporting.plotjuggler import write_layout
from hexrotor_bringup.reporting.references import flight_trace, placed_stamps
from hexrotor_bringup.reporting.session_data import VEHICLE_TOPICS, SessionData
from hexrotor_bringup.reporting.steps import Step, detect_steps, step_metrics

FORMAT = "hexrotor-report/1"
PARAMETERS_ATTACHMENT = "parameters.yaml"
AIRFRAME_ATTACHMENT = "airframe.yaml"
DEFAULT_AIRFRAME = "paper_hexrotor"
SIM_CLOCK_LIMIT_NS = 10**15  # stamps below ~11.6 days: a simulation clock, shown as they are
LAYOUT_FILE = "plotjuggler_layout.xml"
# Parameters shown under "what flew", per node (when the bag's parameters attachment has them).
KEY_PARAMETERS = {
    "position_controller": ("damping_ratio", "natural_frequency", "integral_gain"),
    "attitude_controller": ("rate_gain", "attitude_gain", "reference.mode", "attitude_margin"),
    "allocator": ("allocation.method", "allocation.up_source", "failed_rotors"),
    "simulator": ("mode", "control_rate", "duration"),
}
PROVENANCE_WORDS = ("revision", "commit", "git")  # in this order of preference


# ---------------------------------------------------------------- pass/fail criteria
@dataclass(frozen=True)
class CriterionResult:
    metric: str
    value: float | None
    min: float | None
    max: float | None
    passed: bool
    message: str


def _bound(criterion: Mapping[str, Any], key: str) -> float | None:
    value = criterion.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ValueError(f"criterion {dict(criterion)!r}: {key} must be a number, got {value!r}")
    return float(value)


def _as_mapping(criterion: Any) -> Any:
    """A criterion object with ``metric``/``min``/``max`` attributes (e.g. a parsed maneuver file's) as a dict."""
    if isinstance(criterion, Mapping) or not hasattr(criterion, "metric"):
        return criterion
    return {key: getattr(criterion, key) for key in ("metric", "min", "max") if getattr(criterion, key, None) is not None}


def evaluate_criteria(metrics: Mapping[str, Any], criteria: Sequence[Mapping[str, Any]]) -> list[CriterionResult]:
    """Check each criterion ``{"metric": name, "min": x?, "max": y?}`` (bounds inclusive) on ``metrics``.

    A metric that is absent, or has no value (None, NaN), fails with a message saying so; an
    infinite value is compared as it is. An object with ``metric``, ``min`` and ``max`` attributes
    counts as the mapping of them. A malformed criterion raises ValueError.
    """
    results = []
    for criterion in map(_as_mapping, criteria):
        if not isinstance(criterion, Mapping) or not isinstance(criterion.get("metric"), str):
            raise ValueError(f"a criterion must be a mapping with a 'metric' name, got {criterion!r}")
        unknown = set(criterion) - {"metric", "min", "max"}
        if unknown:
            raise ValueError(f"criterion for {criterion['metric']}: unknown keys {sorted(unknown)}")
        name, low, high = criterion["metric"], _bound(criterion, "min"), _bound(criterion, "max")
        if name not in metrics:
            results.append(CriterionResult(name, None, low, high, False, f"{name}: not in the report's metrics"))
            continue
        value = metrics[name]
        if value is None or (isinstance(value, float) and math.isnan(value)):
            results.append(CriterionResult(name, None, low, high, False, f"{name}: has no value in this report"))
            continue
        value = float(value)
        failures = []
        if low is not None and not value >= low:
            failures.append(f"below the minimum {low:g}")
        if high is not None and not value <= high:
            failures.append(f"above the maximum {high:g}")
        bounds = " and ".join(p for p in (f">= {low:g}" if low is not None else "",
                                          f"<= {high:g}" if high is not None else "") if p) or "no bound"
        message = f"{name} = {value:.6g}: " + ("; ".join(failures) if failures else f"ok ({bounds})")
        results.append(CriterionResult(name, value, low, high, not failures, message))
    return results


# ---------------------------------------------------------------- what flew
def node_parameters(session: SessionData) -> dict[str, dict[str, Any]]:
    """The ``parameters.yaml`` attachment as {node short name: {flattened name: value}} (empty if absent)."""
    raw = session.attachments.get(PARAMETERS_ATTACHMENT)
    if raw is None:
        return {}
    try:
        document = yaml.safe_load(raw.decode())
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        session.notes.append(f"attachment {PARAMETERS_ATTACHMENT} is not YAML ({exc}): parameters not used")
        return {}
    if not isinstance(document, dict):
        session.notes.append(f"attachment {PARAMETERS_ATTACHMENT} is not a mapping of nodes: parameters not used")
        return {}
    nodes: dict[str, dict[str, Any]] = {}
    for node, values in document.items():
        if not isinstance(values, dict):
            continue
        if isinstance(values.get("ros__parameters"), dict):
            values = values["ros__parameters"]
        nodes[str(node).strip("/").split("/")[-1]] = flatten(values)
    return nodes


def _airframe_from_attachment(raw: bytes) -> Airframe:
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / AIRFRAME_ATTACHMENT
        path.write_bytes(raw)
        try:
            return load_airframe(path)
        except ParamsFileError:  # not a ROS 2 parameter file: a plain {airframe: {...}} mapping
            document = yaml.safe_load(raw.decode())
            if not isinstance(document, dict):
                raise
            return airframe_from_params(flatten(document))


def resolve_airframe(session: SessionData, name: str | None,
                     parameters: Mapping[str, Mapping[str, Any]]) -> tuple[Airframe, str]:
    """(airframe, where it came from): ``name`` if given; else the bag's ``airframe.yaml``; else the
    allocator's ``airframe.*`` parameters in the bag; else the default airframe file."""
    if name is not None:
        return load_airframe(airframe_path(name)), f"--airframe {name}"
    raw = session.attachments.get(AIRFRAME_ATTACHMENT)
    if raw is not None:
        try:
            return _airframe_from_attachment(raw), f"bag attachment {AIRFRAME_ATTACHMENT}"
        except (AirframeError, ParamsFileError, yaml.YAMLError, UnicodeDecodeError) as exc:
            session.notes.append(f"attachment {AIRFRAME_ATTACHMENT} is not a usable airframe ({exc})")
    allocator = {k: v for k, v in parameters.get("allocator", {}).items() if k.startswith("airframe.")}
    if allocator:
        try:
            return airframe_from_params(allocator), "bag parameters (allocator airframe.*)"
        except AirframeError as exc:
            session.notes.append(f"the allocator's airframe.* parameters are not a usable airframe ({exc})")
    return load_airframe(airframe_path(DEFAULT_AIRFRAME)), f"default ({DEFAULT_AIRFRAME}; the bag names none)"


def command_limits(airframe: Airframe, parameters: Mapping[str, Mapping[str, Any]]) -> tuple[np.ndarray, np.ndarray, str]:
    """command_min/max: the allocator's parameters in the bag, else the airframe's."""
    allocator = parameters.get("allocator", {})
    try:
        low = np.asarray(allocator["airframe.command_min"], dtype=float).reshape(-1)
        high = np.asarray(allocator["airframe.command_max"], dtype=float).reshape(-1)
        if low.size == high.size == airframe.rotor_count:
            return low, high, "allocator parameters in the bag"
    except (KeyError, TypeError, ValueError):
        pass
    return airframe.command_min.copy(), airframe.command_max.copy(), f"airframe {airframe.name}"


def provenance(session: SessionData) -> dict[str, Any]:
    """What the bag says about its source: the git revision is the value of the first custom_data (then
    MCAP metadata) key containing "revision", else "commit", else "git"."""
    candidates = list(session.custom_data.items())
    candidates += [(f"{name}.{key}", value) for name, record in session.mcap_metadata.items() if name != "rosbag2"
                   for key, value in record.items()]
    revision = next((value for word in PROVENANCE_WORDS for key, value in candidates if word in key.lower()), None)
    return {"git_revision": revision, "custom_data": dict(session.custom_data),
            "mcap_metadata": {k: v for k, v in session.mcap_metadata.items() if k != "rosbag2"},
            "attachments": sorted(session.attachments)}


# ---------------------------------------------------------------- assembling the report
def _finite(value: Any) -> Any:
    """JSON-safe: numpy scalars and arrays to Python, inf/NaN to None, recursively."""
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, np.ndarray):
        return _finite(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    return value


def _summary(values: np.ndarray) -> dict[str, float]:
    return {"max": float(np.max(values)), "final": float(values[-1]), "rms": float(np.sqrt(np.mean(values**2)))}


def _step_dict(step: Step) -> dict[str, Any]:
    return {"number": step.number, "time": step.time, "end_time": step.end_time,
            "position_from": step.position_from, "position_to": step.position_to,
            "attitude_from": step.attitude_from, "attitude_to": step.attitude_to,
            "attitude_angle_deg": math.degrees(step.attitude_angle),
            "axes": [{"name": a.name, "initial": a.initial, "target": a.target, "figures": a.figures,
                      "problem": a.problem, "resampled": a.resampled} for a in step.axes]}


def default_output(bag_path: str | Path) -> Path:
    """``BAG/report`` for a rosbag2 directory, ``<name>_report`` beside an ``.mcap`` file."""
    path = Path(bag_path)
    if path.name == "metadata.yaml":
        path = path.parent
    return path / "report" if path.is_dir() else path.with_name(f"{path.stem}_report")


def _stream_times(session: SessionData, origin_ns: int) -> dict[str, np.ndarray]:
    """Report time (s) of every rotor_cmd, rotor_state and allocation/status message, placed on the
    odometry clock (:func:`references.placed_stamps`)."""
    times = {}
    for name, series in (("rotor_cmd", session.rotor_cmd), ("rotor_state", session.rotor_state),
                         ("allocation/status", session.status)):
        if series is not None:
            times[name] = (placed_stamps(series.stamp_ns, series.log_ns, session) - origin_ns) * 1e-9
    return times


def _episodes(session: SessionData, status_t: np.ndarray | None, end: float) -> tuple[Episodes, Episodes]:
    """(episodes up to the last odometry sample at ``end`` s, episodes of the status messages after it)."""
    if status_t is None:
        return Episodes(), Episodes()
    in_flight = status_t <= end + 1e-9
    placed = np.round(status_t * 1e9).astype(np.int64)
    during, after = find_episodes(session.status, 0, placed, in_flight), find_episodes(session.status, 0, placed,
                                                                                         ~in_flight)
    if after.all():
        states = sorted(set(np.asarray(session.status.state)[~in_flight]))
        session.notes.append(f"{int(np.count_nonzero(~in_flight))} allocation/status message(s) after the last "
                             f"odometry, states {', '.join(states)}: their episodes are listed apart (after_odometry)")
    return during, after


def _topic_metrics(session: SessionData, topics: list[dict]) -> dict[str, float]:
    """``<topic>.count`` of every vehicle topic the report reads (0 when missing), ``.rate`` and
    ``.longest_gap`` when present; the same three for the vehicle's other topics."""
    out: dict[str, float] = {}
    by_name = {row["topic"]: row for row in topics}
    for relative in VEHICLE_TOPICS:
        row = by_name.get(session.topic(relative))
        name = relative.replace("/", "_")
        out[f"{name}.count"] = float(row["count"]) if row else 0.0
        if row and row["count"] > 0:
            out[f"{name}.rate"], out[f"{name}.longest_gap"] = row["rate"], row["longest_gap"]
    for row in topics:
        if row["vehicle"] and _relative(session, row["topic"]) not in VEHICLE_TOPICS:
            name = metric_topic_name(session, row["topic"])
            out.update({f"{name}.count": float(row["count"]), f"{name}.rate": row["rate"],
                        f"{name}.longest_gap": row["longest_gap"]})
    return out


def build_report(bag_path: str | Path, out_dir: str | Path | None = None, airframe: str | None = None,
                 namespace: str | None = None, figures: bool = True, plotjuggler: bool = True) -> dict[str, Any]:
    """Read ``bag_path``, write report.json, report.md, the figures (``figures``) and the PlotJuggler
    layout (``plotjuggler``) into ``out_dir`` (default :func:`default_output`); return the report as
    written to report.json. Raises :class:`bag_reader.BagError` for an unusable bag, and the
    airframe loader's errors for an unusable ``airframe`` name or file."""
    session = read_session(bag_path, namespace)
    out = Path(out_dir) if out_dir is not None else default_output(bag_path)
    out.mkdir(parents=True, exist_ok=True)
    parameters = node_parameters(session)
    frame, airframe_source = resolve_airframe(session, airframe, parameters)
    low, high, limits_source = command_limits(frame, parameters)

    trace = flight_trace(session, frame)
    first = int(trace.stamp_ns[0])
    origin = 0 if first < SIM_CLOCK_LIMIT_NS else first
    time_label = "time (s, odometry stamps)" if origin == 0 else "time since the first odometry (s)"
    t = (trace.stamp_ns - origin) * 1e-9
    steps = detect_steps(trace, t)
    stream_t = _stream_times(session, origin)
    episodes, after = _episodes(session, stream_t.get("allocation/status"), float(t[-1]))
    topics = topic_table(session)

    position_error = np.linalg.norm(trace.position - trace.reference_position, axis=1)
    attitude_error = np.degrees(attitude_error_angle(trace.attitude, trace.reference_attitude))
    errors = {"position_error": _summary(position_error), "attitude_error_deg": _summary(attitude_error)}
    metrics: dict[str, Any] = {"duration": float(t[-1] - t[0]), "odometry.samples": float(t.size)}
    for group, values in errors.items():
        metrics.update({f"{group}.{k}": v for k, v in values.items()})
    metrics.update(episode_metrics(episodes))
    metrics.update(episode_metrics(after, "after_odometry."))
    metrics.update(step_metrics(steps))
    metrics.update(_topic_metrics(session, topics))

    for name, *_ in FIGURES:  # a figure of an earlier run must not pass for this one's
        (out / f"{name}.png").unlink(missing_ok=True)
    figure_results = []
    if figures:
        shaded = Episodes({kind: episodes.by_kind[kind] + after.by_kind[kind] for kind in KINDS}, episodes.available)
        inputs = FigureInputs(session, trace, t, origin, time_label, frame, low, high, limits_source, shaded, steps,
                              stream_t)
        figure_results = [asdict(f) for f in write_figures(inputs, out)]
    layout = None
    if plotjuggler:
        rotor_field = "position" if frame.rotor_kind == "variable_pitch" else "velocity"
        layout = write_layout(out / LAYOUT_FILE, session, rotor_field, frame.rotor_count).name

    flown = provenance(session)
    flown["airframe"] = {"name": frame.name, "rotor_kind": frame.rotor_kind, "rotors": frame.rotor_count,
                         "source": airframe_source}
    flown["command_limits"] = {"min": low, "max": high, "source": limits_source}
    flown["parameters"] = {node: {k: values[k] for k in keys if k in values}
                           for node, keys in KEY_PARAMETERS.items() if (values := parameters.get(node))}
    flown["nodes_with_parameters"] = sorted(parameters)
    odom_log = session.odometry.log_ns
    report = {
        "format": FORMAT,
        "bag": {"path": str(session.bag_path), "storage": session.storage, "namespace": session.namespace,
                "duration": float(t[-1] - t[0]), "start": float(t[0]), "end": float(t[-1]),
                "time_origin_ns": origin, "time_axis": time_label,
                "odometry_receive_span": float((odom_log.max() - odom_log.min()) * 1e-9)},
        "flown": flown,
        "missing_topics": session.missing_topics(),
        "steps": [_step_dict(s) for s in steps],
        "errors": errors,
        "episodes": [e.as_dict() for e in episodes.all()],
        "episodes_after_odometry": [e.as_dict() for e in after.all()],
        "episodes_available": episodes.available,
        "topics": topics,
        "figures": figure_results,
        "plotjuggler_layout": layout,
        "notes": list(session.notes),
        "metrics": metrics,
    }
    report = _finite(report)
    (out / "report.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n")
    (out / "report.md").write_text(render_markdown(report))
    return report


def _relative(session: SessionData, topic: str) -> str:
    prefix = session.namespace + "/"
    return topic[len(prefix):] if topic.startswith(prefix) else topic


# ---------------------------------------------------------------- report.md
def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c) if not isinstance(c, str) else c for c in row) + " |" for row in rows]
    return lines


def render_markdown(report: Mapping[str, Any]) -> str:
    """report.md from the report dict (as in report.json)."""
    bag, flown = report["bag"], report["flown"]
    air = flown["airframe"]
    lines = [f"# Flight report: {Path(bag['path']).name}", "",
             f"- bag: `{bag['path']}` ({bag['storage']}), vehicle namespace `{bag['namespace'] or '/'}`",
             f"- duration: {bag['duration']:.3f} s of odometry, " + (
                 f"stamps {bag['start']:.3f} .. {bag['end']:.3f} s" if bag["time_origin_ns"] == 0 else
                 f"times in s after the first odometry stamp ({bag['time_origin_ns']} ns)"),
             f"- git revision: {flown['git_revision'] or 'not recorded'}",
             f"- airframe: {air['name']} ({air['rotor_kind']}, {air['rotors']} rotors), from {air['source']}",
             f"- command limits: {flown['command_limits']['source']}"]
    if report["missing_topics"]:
        lines.append(f"- **missing topics**: {', '.join(report['missing_topics'])} (what needs them is left out)")
    if flown["parameters"]:
        lines += ["", "## Key parameters", ""]
        lines += _table(["node", "parameter", "value"], [(node, k, json.dumps(v)) for node, values
                                                         in flown["parameters"].items() for k, v in values.items()])
    elif not flown["nodes_with_parameters"]:
        lines += ["", "No parameters stored in the bag."]

    lines += ["", "## Steps", ""]
    if not report["steps"]:
        lines.append("No step in the reference (a pose setpoint moving > 1 cm on an axis or turning > 1°).")
    for step in report["steps"]:
        lines.append(f"**Step {step['number']}** at {step['time']:.3f} s (window to {step['end_time']:.3f} s): "
                     f"position {_vec(step['position_from'])} → {_vec(step['position_to'])} m, "
                     f"attitude turned {step['attitude_angle_deg']:.2f}°")
        lines.append("")
        rows = []
        for axis in step["axes"]:
            f = axis["figures"] or {}
            rows.append((axis["name"], f"{axis['initial']:.4g} → {axis['target']:.4g}", f.get("damping_ratio"),
                         f.get("natural_frequency"), None if f.get("overshoot") is None else 100 * f["overshoot"],
                         f.get("rise_time"), f.get("peak_time"), f.get("settling_time"), f.get("steady_state_error"),
                         axis["problem"] or ""))
        lines += _table(["axis", "from → to (m or rad)", "ζ", "ωn rad/s", "overshoot %", "rise 10-90 % s", "peak s",
                         "settling 2 % s", "ss error", "note"], rows)
        lines.append("")

    errors = report["errors"]
    lines += ["## Tracking errors (whole flight)", ""]
    lines += _table(["", "max", "final", "RMS"],
                    [("position error (m)", *(errors["position_error"][k] for k in ("max", "final", "rms"))),
                     ("attitude error (deg)", *(errors["attitude_error_deg"][k] for k in ("max", "final", "rms")))])

    lines += ["", "## Episodes (from allocation/status)", ""]
    metrics = report["metrics"]
    if not report["episodes_available"]:
        lines.append("allocation/status was not recorded: no saturation, infeasible or failsafe episodes known.")
    else:
        lines.append(f"saturated {_fmt(metrics['saturated.seconds'])} s, infeasible "
                     f"{_fmt(metrics['infeasible.seconds'])} s, failsafe {_fmt(metrics['failsafe.seconds'])} s.")
        for title, key in ((None, "episodes"), ("After the last odometry sample (not counted above):",
                                                "episodes_after_odometry")):
            if report[key]:
                lines += [""] + ([title, ""] if title else [])
                lines += _table(["kind", "start s", "end s", "duration s", "detail"],
                                [(e["kind"], e["start"], e["end"], e["duration"], _episode_detail(e))
                                 for e in report[key]])

    lines += ["", "## Topics (receive times)", ""]
    lines += _table(["topic", "type", "count", "rate Hz", "longest gap s"],
                    [(f"`{r['topic']}`", r["type"], r["count"], r["rate"], r["longest_gap"]) for r in report["topics"]])

    lines += ["", "## Figures", ""]
    for figure in report["figures"]:
        if figure["file"]:
            lines += [f"### {figure['title']}", "", figure["description"], "", f"![{figure['title']}]({figure['file']})",
                      ""]
        else:
            lines.append(f"- {figure['title']}: not drawn ({figure['skipped']})")
    if report["plotjuggler_layout"]:
        lines += ["", f"PlotJuggler layout with the same curves: `{report['plotjuggler_layout']}`."]
    if report["notes"]:
        lines += ["", "## Notes", ""] + [f"- {note}" for note in report["notes"]]
    lines += ["", "## Metrics", ""]
    lines += _table(["metric", "value"], [(f"`{k}`", v) for k, v in metrics.items()])
    return "\n".join(lines) + "\n"


def _vec(values: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in values) + ")"


def _episode_detail(episode: Mapping[str, Any]) -> str:
    parts = []
    if episode["rotors"]:
        parts.append("rotors " + ", ".join(str(r) for r in episode["rotors"]))
    if episode["states"]:
        parts.append("states " + " → ".join(episode["states"]))
    if episode["reasons"]:
        more = f" (and {episode['more_reasons']} more kinds)" if episode["more_reasons"] else ""
        parts.append("reasons: " + "; ".join(episode["reasons"]) + more)
    if episode["open_ended"]:
        parts.append("until the end")
    return ", ".join(parts).replace("|", "/")


__all__ = ["CriterionResult", "build_report", "default_output", "evaluate_criteria", "render_markdown"]

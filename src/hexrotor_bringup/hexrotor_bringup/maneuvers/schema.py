"""Maneuver files (``config/maneuvers/*.yaml``): load and validate one into frozen dataclasses.

Every error is a :class:`ManeuverError` naming the file and the field path, e.g.
``figure_eight.yaml: setpoints[2].trajectory.figure_eight.period: must be a positive number, got -1``.
Unknown keys are errors. The schema, field by field: docs/maneuvers.md. Checks that need the
airframe (rotor numbers) are made when the maneuver is compiled (:mod:`.plan`).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Union

import yaml
from hexrotor_control.model.params import airframe_path, flatten

from hexrotor_bringup.node_set import NODE_NAMES

DEFAULT_SAMPLE_PERIOD = 0.02  # s
# Simulator parameters the maneuver sets itself (from start, duration, faults) or the runner sets
# (mode, start_subscribers): naming them under ``parameters`` is an error that says where they go.
RESERVED_PARAMETERS = {
    "simulator": {
        "duration": "duration", "start_hovering": "start (the simulator always starts hovering)",
        "simulation.initial_position": "start.position", "simulation.initial_yaw": "start.yaw_deg",
        "simulation.failure_rotors": "faults", "simulation.failure_times": "faults",
        "mode": "hexrotor fly --mode", "start_subscribers": "hexrotor fly (it counts the odometry readers)",
    },
}


class ManeuverError(ValueError):
    """A maneuver file that cannot be flown; the message names the file and the field."""


# ---------------------------------------------------------------- the dataclasses
@dataclass(frozen=True)
class Level:
    """The airframe's level attitude (reference plane horizontal) at ``yaw_deg`` (None: the start yaw)."""

    yaw_deg: float | None = None


@dataclass(frozen=True)
class FromLevel:
    """Level (at ``yaw_deg``, None: the start yaw) composed with rotations about the body x, y, z axes in turn."""

    body_xyz_deg: tuple[float, float, float]
    yaw_deg: float | None = None


@dataclass(frozen=True)
class Tilted:
    """The reference plane rolled and pitched like a conventional multirotor: Rz(yaw) Ry(pitch) Rx(roll) o level(0)."""

    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float | None = None


@dataclass(frozen=True)
class QuaternionAttitude:
    """A body -> world (ENU) quaternion x, y, z, w, normalised."""

    xyzw: tuple[float, float, float, float]


Attitude = Union[Level, FromLevel, Tilted, QuaternionAttitude]
Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class Start:
    position: Vector3  # m, ENU
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class MinimumJerk:
    """From where the previous setpoint left the vehicle, at rest, to ``position``/``attitude``, at rest."""

    duration: float  # s
    position: Vector3 | None = None  # None: stay
    attitude: Attitude | None = None  # None: keep


@dataclass(frozen=True)
class Polynomial:
    """Offset from the segment's start position: sum_k coefficients[axis][k] tau^k (tau s from its start)."""

    duration: float  # s
    coefficients: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]  # x, y, z; m/s^k
    attitude: Attitude | None = None  # held over the segment; None: keep


@dataclass(frozen=True)
class FigureEight:
    """x = cx + size_x/2 sin(phi), y = cy + size_y/2 sin(2 phi), z = cz; phi runs 2 pi laps, its rate
    rising smoothly (minimum-jerk) from 0 to 2 pi/period over ``ramp`` s and falling the same way."""

    center: Vector3
    size: tuple[float, float]  # m, full extent in x and y
    period: float  # s per lap at full speed
    laps: int
    ramp: float  # s
    attitude: Attitude | None = None  # held over the segment; None: keep

    @property
    def duration(self) -> float:
        return self.laps * self.period + self.ramp


Trajectory = Union[MinimumJerk, Polynomial, FigureEight]


@dataclass(frozen=True)
class PoseSetpoint:
    t: float
    position: Vector3 | None  # None: keep
    attitude: Attitude | None  # None: keep


@dataclass(frozen=True)
class TrajectorySetpoint:
    t: float
    trajectory: Trajectory

    @property
    def end(self) -> float:
        return self.t + self.trajectory.duration


Setpoint = Union[PoseSetpoint, TrajectorySetpoint]


@dataclass(frozen=True)
class ParameterChange:
    t: float  # s
    node: str
    name: str
    value: Any


@dataclass(frozen=True)
class RotorFault:
    t: float  # s
    rotor: int  # 1..m, as simulation.failure_rotors


@dataclass(frozen=True)
class Criterion:
    metric: str
    min: float | None = None
    max: float | None = None

    def check(self, value: float) -> bool:
        """Whether ``value`` lies within [min, max] (NaN never does)."""
        value = float(value)
        if math.isnan(value):
            return False
        return (self.min is None or value >= self.min) and (self.max is None or value <= self.max)


@dataclass(frozen=True)
class Maneuver:
    name: str
    description: str
    airframe: str  # name in config/airframes or a path
    duration: float  # s of simulated time
    start: Start
    parameters: tuple[tuple[str, str, Any], ...]  # (node, name, value), set at start
    sample_period: float  # s
    setpoints: tuple[Setpoint, ...]
    parameter_changes: tuple[ParameterChange, ...]
    faults: tuple[RotorFault, ...]
    criteria: tuple[Criterion, ...]
    source: str  # the file name, for messages

    def parameter(self, node: str, name: str) -> Any:
        """The value ``parameters`` sets for ``node``'s ``name``, or None."""
        for n, key, value in self.parameters:
            if (n, key) == (node, name):
                return value
        return None


# ---------------------------------------------------------------- YAML as parameter files read it
class _Loader(yaml.SafeLoader):
    """YAML 1.2 floats (``5e-05`` is a number, as for ROS 2 parameter files); duplicate keys refused."""


_Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                              re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
                              list("-+0123456789"))


def _mapping_without_duplicates(loader: _Loader, node: yaml.MappingNode) -> dict:
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        if key in keys:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        keys.add(key)
    return loader.construct_mapping(node)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_without_duplicates)


# ---------------------------------------------------------------- field checks
class _Fields:
    """Typed reads of one file's values; every error names the file and the field path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, path: str, text: str) -> ManeuverError:
        return ManeuverError(f"{self.source}: {path}: {text}" if path else f"{self.source}: {text}")

    def mapping(self, path: str, value: Any, required: set[str], optional: set[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(path, f"must be a mapping, got {_show(value)}")
        unknown = [str(k) for k in value if k not in required | optional]
        if unknown:
            allowed = ", ".join(sorted(required | optional))
            raise self.error(_join(path, unknown[0]), f"unknown key (allowed here: {allowed})")
        missing = sorted(required - set(value))
        if missing:
            raise self.error(_join(path, missing[0]), "missing")
        return value

    def one_of(self, path: str, value: Any, choices: set[str]) -> tuple[str, Any]:
        """A mapping with exactly one key out of ``choices``: (key, its value)."""
        if not isinstance(value, Mapping) or len(value) != 1:
            raise self.error(path, f"must be a mapping with exactly one of {', '.join(sorted(choices))}, "
                                   f"got {_show(value)}")
        (key, body), = value.items()
        if key not in choices:
            raise self.error(_join(path, str(key)), f"unknown key (one of: {', '.join(sorted(choices))})")
        return key, body

    def number(self, path: str, value: Any, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(path, f"must be a {'positive ' if positive else ''}number, got {_show(value)}")
        if positive and value <= 0:
            raise self.error(path, f"must be a positive number, got {_show(value)}")
        if nonnegative and value < 0:
            raise self.error(path, f"must be a number >= 0, got {_show(value)}")
        return float(value)

    def integer(self, path: str, value: Any, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(path, f"must be an integer >= {minimum}, got {_show(value)}")
        return int(value)

    def vector(self, path: str, value: Any, size: int, positive: bool = False) -> tuple[float, ...]:
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise self.error(path, f"must be a list of {size} numbers, got {_show(value)}")
        return tuple(self.number(f"{path}[{i}]", v, positive=positive) for i, v in enumerate(value))

    def text(self, path: str, value: Any, nonempty: bool = True) -> str:
        if not isinstance(value, str) or (nonempty and not value.strip()):
            raise self.error(path, f"must be a {'non-empty ' if nonempty else ''}string, got {_show(value)}")
        return value

    def node(self, path: str, value: Any) -> str:
        if value not in NODE_NAMES:
            raise self.error(path, f"unknown node {_show(value)} (the node set: {', '.join(NODE_NAMES)})")
        return value

    def parameter_value(self, path: str, value: Any) -> Any:
        """A ROS 2 parameter value: a bool, number or string, or a list of one kind of them."""
        scalar = (bool, int, float, str)
        if isinstance(value, scalar):
            if isinstance(value, float) and not math.isfinite(value):
                raise self.error(path, f"must be finite, got {value!r}")
            return value
        if isinstance(value, list) and value:
            kinds = {bool if isinstance(v, bool) else float if isinstance(v, (int, float)) else type(v) for v in value}
            if len(kinds) == 1 and kinds <= {bool, float, str}:
                return list(value)
        raise self.error(path, f"must be a bool, number, string or a non-empty list of one of them, got {_show(value)}")


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _show(value: Any) -> str:
    text = repr(value) if isinstance(value, str) else yaml.safe_dump(value, default_flow_style=True).strip()
    text = text.removesuffix("\n...").removesuffix("...").strip()
    return text if len(text) <= 60 else text[:57] + "..."


# ---------------------------------------------------------------- the file
TOP_REQUIRED = {"name", "airframe", "duration", "start", "setpoints"}
TOP_OPTIONAL = {"description", "parameters", "sample_period", "parameter_changes", "faults", "criteria"}
ATTITUDE_KINDS = {"level", "from_level", "tilted", "quaternion_xyzw"}
TRAJECTORY_KINDS = {"minimum_jerk", "polynomial", "figure_eight"}
UNIT_TOLERANCE = 1e-3  # |q| within this of 1 is accepted (and normalised), as for a setpoint message


def load_maneuver(path: str | Path) -> Maneuver:
    """Read and validate one maneuver file; :class:`ManeuverError` names the file and the bad field."""
    path = Path(path)
    fields = _Fields(path.name)
    try:
        document = yaml.load(path.read_text(), Loader=_Loader)
    except FileNotFoundError:
        raise ManeuverError(f"{path}: no such maneuver file") from None
    except yaml.YAMLError as exc:
        raise fields.error("", f"not valid YAML: {exc}") from None
    return parse_maneuver(document, path.name, path.stem)


def parse_maneuver(document: Any, source: str, stem: str | None = None) -> Maneuver:
    """Validate a maneuver already read from YAML (``source`` names it in messages; ``name`` must equal ``stem``)."""
    f = _Fields(source)
    top = f.mapping("", document, TOP_REQUIRED, TOP_OPTIONAL)
    name = f.text("name", top["name"])
    if stem is not None and name != stem:
        raise f.error("name", f"must equal the file name without .yaml ({stem!r}), got {name!r}")
    airframe = f.text("airframe", top["airframe"])
    if not airframe_path(airframe).is_file():
        raise f.error("airframe", f"no airframe file {airframe_path(airframe)}")
    duration = f.number("duration", top["duration"], positive=True)
    start_body = f.mapping("start", top["start"], {"position"}, {"yaw_deg"})
    start = Start(f.vector("start.position", start_body["position"], 3),
                  f.number("start.yaw_deg", start_body.get("yaw_deg", 0.0)))
    sample_period = f.number("sample_period", top.get("sample_period", DEFAULT_SAMPLE_PERIOD), positive=True)
    setpoints = _setpoints(f, top["setpoints"], duration)
    return Maneuver(
        name=name, description=f.text("description", top.get("description", ""), nonempty=False), airframe=airframe,
        duration=duration, start=start, parameters=_parameters(f, top.get("parameters") or {}),
        sample_period=sample_period, setpoints=setpoints,
        parameter_changes=_parameter_changes(f, top.get("parameter_changes") or [], duration),
        faults=_faults(f, top.get("faults") or [], duration), criteria=_criteria(f, top.get("criteria") or []),
        source=source)


def _list(f: _Fields, path: str, value: Any) -> list:
    if not isinstance(value, list):
        raise f.error(path, f"must be a list, got {_show(value)}")
    return value


def _time(f: _Fields, path: str, value: Any, duration: float) -> float:
    t = f.number(path, value, nonnegative=True)
    if t >= duration:
        raise f.error(path, f"{t:g} s is not before the end of the maneuver (duration {duration:g} s)")
    return t


def _setpoints(f: _Fields, value: Any, duration: float) -> tuple[Setpoint, ...]:
    items = _list(f, "setpoints", value)
    result: list[Setpoint] = []
    for i, item in enumerate(items):
        path = f"setpoints[{i}]"
        body = f.mapping(path, item, {"t"}, {"pose", "trajectory"})
        t = _time(f, f"{path}.t", body["t"], duration)
        if ("pose" in body) == ("trajectory" in body):
            raise f.error(path, "needs exactly one of pose, trajectory")
        if result:
            previous = result[-1]
            if t <= previous.t:
                raise f.error(f"{path}.t", f"{t:g} s is not after the previous setpoint's {previous.t:g} s "
                                           "(setpoints are in time order)")
            if isinstance(previous, TrajectorySetpoint) and t < previous.end - 1e-9:
                raise f.error(f"{path}.t", f"{t:g} s is before the trajectory of setpoints[{i - 1}] ends "
                                           f"({previous.end:g} s)")
        if "pose" in body:
            pose = f.mapping(f"{path}.pose", body["pose"], set(), {"position", "attitude"})
            if not pose:
                raise f.error(f"{path}.pose", "needs a position, an attitude or both")
            result.append(PoseSetpoint(
                t, f.vector(f"{path}.pose.position", pose["position"], 3) if "position" in pose else None,
                _attitude(f, f"{path}.pose.attitude", pose["attitude"]) if "attitude" in pose else None))
        else:
            trajectory = _trajectory(f, f"{path}.trajectory", body["trajectory"])
            setpoint = TrajectorySetpoint(t, trajectory)
            if setpoint.end > duration + 1e-9:
                raise f.error(f"{path}.trajectory", f"runs until {setpoint.end:g} s, past the end of the maneuver "
                                                    f"(duration {duration:g} s)")
            result.append(setpoint)
    return tuple(result)


def _trajectory(f: _Fields, path: str, value: Any) -> Trajectory:
    kind, body = f.one_of(path, value, TRAJECTORY_KINDS)
    path = f"{path}.{kind}"
    if kind == "minimum_jerk":
        b = f.mapping(path, body, {"duration"}, {"position", "attitude"})
        if "position" not in b and "attitude" not in b:
            raise f.error(path, "needs a position, an attitude or both (the target)")
        return MinimumJerk(f.number(f"{path}.duration", b["duration"], positive=True),
                           f.vector(f"{path}.position", b["position"], 3) if "position" in b else None,
                           _attitude(f, f"{path}.attitude", b["attitude"]) if "attitude" in b else None)
    if kind == "polynomial":
        b = f.mapping(path, body, {"duration", "coefficients"}, {"attitude"})
        c = f.mapping(f"{path}.coefficients", b["coefficients"], set(), {"x", "y", "z"})
        axes = []
        for axis in "xyz":
            values = _list(f, f"{path}.coefficients.{axis}", c.get(axis, []))
            axes.append(tuple(f.number(f"{path}.coefficients.{axis}[{k}]", v) for k, v in enumerate(values)))
        return Polynomial(f.number(f"{path}.duration", b["duration"], positive=True), tuple(axes),
                          _attitude(f, f"{path}.attitude", b["attitude"]) if "attitude" in b else None)
    b = f.mapping(path, body, {"center", "size", "period", "laps"}, {"ramp", "attitude"})
    period = f.number(f"{path}.period", b["period"], positive=True)
    laps = f.integer(f"{path}.laps", b["laps"], 1)
    ramp = f.number(f"{path}.ramp", b.get("ramp", period / 2.0), positive=True)
    if ramp > laps * period:
        raise f.error(f"{path}.ramp", f"{ramp:g} s is longer than the laps at full speed take "
                                      f"(laps x period = {laps * period:g} s)")
    return FigureEight(f.vector(f"{path}.center", b["center"], 3),
                       f.vector(f"{path}.size", b["size"], 2, positive=True), period, laps, ramp,
                       _attitude(f, f"{path}.attitude", b["attitude"]) if "attitude" in b else None)


def _attitude(f: _Fields, path: str, value: Any) -> Attitude:
    if value == "level":
        return Level()
    if isinstance(value, str):
        raise f.error(path, f"unknown attitude {value!r} (level, or a mapping with one of "
                            f"{', '.join(sorted(ATTITUDE_KINDS))})")
    kind, body = f.one_of(path, value, ATTITUDE_KINDS)
    path = f"{path}.{kind}"
    if kind == "quaternion_xyzw":
        q = f.vector(path, body, 4)
        norm = math.sqrt(sum(v * v for v in q))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            raise f.error(path, f"must be a unit quaternion (norm within {UNIT_TOLERANCE:g} of 1), got norm {norm:.6g}")
        return QuaternionAttitude(tuple(v / norm for v in q))
    body = {} if body is None else body
    if kind == "level":
        b = f.mapping(path, body, set(), {"yaw_deg"})
        return Level(f.number(f"{path}.yaw_deg", b["yaw_deg"]) if "yaw_deg" in b else None)
    if kind == "from_level":
        b = f.mapping(path, body, {"body_xyz_deg"}, {"yaw_deg"})
        return FromLevel(f.vector(f"{path}.body_xyz_deg", b["body_xyz_deg"], 3),
                         f.number(f"{path}.yaw_deg", b["yaw_deg"]) if "yaw_deg" in b else None)
    b = f.mapping(path, body, set(), {"roll_deg", "pitch_deg", "yaw_deg"})
    return Tilted(f.number(f"{path}.roll_deg", b.get("roll_deg", 0.0)),
                  f.number(f"{path}.pitch_deg", b.get("pitch_deg", 0.0)),
                  f.number(f"{path}.yaw_deg", b["yaw_deg"]) if "yaw_deg" in b else None)


def _parameters(f: _Fields, value: Any) -> tuple[tuple[str, str, Any], ...]:
    if not isinstance(value, Mapping):
        raise f.error("parameters", f"must be a mapping of node names to parameters, got {_show(value)}")
    result = []
    for node, body in value.items():
        path = f"parameters.{node}"
        f.node(path, node)
        if not isinstance(body, Mapping) or not body:
            raise f.error(path, f"must be a non-empty mapping of parameter names to values, got {_show(body)}")
        flat = flatten(body)
        if not flat:
            raise f.error(path, f"sets no parameter, got {_show(body)}")
        for name, v in flat.items():
            _check_not_reserved(f, f"{path}.{name}", node, name)
            result.append((node, name, f.parameter_value(f"{path}.{name}", v)))
    return tuple(result)


def _check_not_reserved(f: _Fields, path: str, node: str, name: str) -> None:
    where = RESERVED_PARAMETERS.get(node, {}).get(name)
    if where is not None:
        raise f.error(path, f"is set by the maneuver itself: use {where}")


def _parameter_changes(f: _Fields, value: Any, duration: float) -> tuple[ParameterChange, ...]:
    result: list[ParameterChange] = []
    for i, item in enumerate(_list(f, "parameter_changes", value)):
        path = f"parameter_changes[{i}]"
        b = f.mapping(path, item, {"t", "node", "name", "value"}, set())
        t = _time(f, f"{path}.t", b["t"], duration)
        if result and t < result[-1].t:
            raise f.error(f"{path}.t", f"{t:g} s is before the previous change's {result[-1].t:g} s (in time order)")
        node = f.node(f"{path}.node", b["node"])
        name = f.text(f"{path}.name", b["name"])
        _check_not_reserved(f, f"{path}.name", node, name)
        if node == "simulator" and t > 0.0:  # it validates, then refuses, every live change
            raise f.error(f"{path}.node", "the simulator reads its parameters at start only: set it under "
                                          "parameters (or at t = 0)")
        result.append(ParameterChange(t, node, name, f.parameter_value(f"{path}.value", b["value"])))
    return tuple(result)


def _faults(f: _Fields, value: Any, duration: float) -> tuple[RotorFault, ...]:
    result: list[RotorFault] = []
    for i, item in enumerate(_list(f, "faults", value)):
        path = f"faults[{i}]"
        b = f.mapping(path, item, {"t", "fail_rotor"}, set())
        fault = RotorFault(_time(f, f"{path}.t", b["t"], duration), f.integer(f"{path}.fail_rotor", b["fail_rotor"], 1))
        if any(other.rotor == fault.rotor for other in result):
            raise f.error(f"{path}.fail_rotor", f"rotor {fault.rotor} already fails earlier in the list")
        result.append(fault)
    return tuple(result)


def _criteria(f: _Fields, value: Any) -> tuple[Criterion, ...]:
    result = []
    for i, item in enumerate(_list(f, "criteria", value)):
        path = f"criteria[{i}]"
        b = f.mapping(path, item, {"metric"}, {"min", "max"})
        if "min" not in b and "max" not in b:
            raise f.error(path, "needs min, max or both")
        low = f.number(f"{path}.min", b["min"]) if "min" in b else None
        high = f.number(f"{path}.max", b["max"]) if "max" in b else None
        if low is not None and high is not None and low > high:
            raise f.error(path, f"min {low:g} is above max {high:g}")
        result.append(Criterion(f.text(f"{path}.metric", b["metric"]), low, high))
    return tuple(result)

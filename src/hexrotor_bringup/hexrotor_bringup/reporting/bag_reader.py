"""A recorded session -> :class:`SessionData`, without the ROS runtime (CDR decoded with rosbags).

Reads a rosbag2 directory (``metadata.yaml`` + storage files) or a lone ``.mcap`` file with
rosbags' ``AnyReader``, the message types taken from the schemas embedded in the bag (so custom
``hexrotor_msgs`` need no install). When AnyReader refuses an MCAP file, its messages are read
with the ``mcap`` reader and decoded with a rosbags typestore built from the file's own schemas.
MCAP attachments (``parameters.yaml``, ``airframe.yaml``) and metadata records are read with the
``mcap`` reader; rosbag2 ``custom_data`` from ``metadata.yaml`` (or the MCAP ``rosbag2`` record).

The vehicle namespace is the prefix of the ``.../odom`` topic of type nav_msgs/msg/Odometry.
Messages the nodes would refuse (NaN, a non-unit odometry quaternion, a setpoint in a frame
other than ``odom``) are skipped and counted in ``SessionData.notes``.
"""
from __future__ import annotations

import contextlib
import heapq
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import yaml
from hexrotor_control.model.frames import setpoint_quaternion

from hexrotor_bringup.recording.bag_files import BagError, custom_data_of, read_metadata_file, scan_bag
from hexrotor_bringup.reporting.session_data import (
    ALLOCATION_STATUS,
    FORCE_CMD,
    ODOM,
    ROTOR_CMD,
    ROTOR_STATE,
    SETPOINT_POSE,
    SETPOINT_TRAJECTORY,
    TORQUE_CMD,
    OdometrySeries,
    PoseSetpointMsg,
    RotorCommandSeries,
    RotorStateSeries,
    SessionData,
    StatusSeries,
    TopicInfo,
    TrajectoryMsg,
    TrajectoryPointData,
    WrenchSeries,
)

ODOMETRY_TYPE = "nav_msgs/msg/Odometry"
EXPECTED_TYPES = {
    ODOM: ODOMETRY_TYPE,
    SETPOINT_POSE: "geometry_msgs/msg/PoseStamped",
    SETPOINT_TRAJECTORY: "trajectory_msgs/msg/MultiDOFJointTrajectory",
    ROTOR_CMD: "hexrotor_msgs/msg/RotorCommand",
    ROTOR_STATE: "sensor_msgs/msg/JointState",
    ALLOCATION_STATUS: "hexrotor_msgs/msg/AllocationStatus",
    FORCE_CMD: "geometry_msgs/msg/WrenchStamped",
    TORQUE_CMD: "geometry_msgs/msg/WrenchStamped",
}
WORLD_FRAME = "odom"
MCAP_MAGIC = b"\x89MCAP0\r\n"
UNIT_TOLERANCE = 1e-3  # as the nodes: |q| within this of 1 is accepted and renormalised


# ---------------------------------------------------------------- where the messages come from
@dataclass(frozen=True)
class _Source:
    storage: str
    connections: list[tuple[str, str]]  # (topic, msgtype), msgtype as pkg/msg/Name
    messages: Callable[[], Iterator[tuple[str, str, int, bytes]]]  # (topic, msgtype, log_ns, raw), log order
    deserialize: Callable[[bytes, str], Any]


def _normalised_type(name: str) -> str:
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def _kind_of(path: Path) -> str:
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag2 directory"
        raise BagError(f"{path}: a directory without metadata.yaml is not a rosbag2 bag "
                       "(expected DIR/metadata.yaml and DIR/<name>_0.mcap, or a .mcap file)")
    with open(path, "rb") as stream:
        magic = stream.read(len(MCAP_MAGIC))
    if magic == MCAP_MAGIC:
        return "mcap file"
    raise BagError(f"{path}: neither a rosbag2 directory (with metadata.yaml) nor an MCAP file "
                   f"(its first bytes are not the MCAP magic)")


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    info = _bag_info(path)
    listed = [path / Path(name).name for name in info.get("relative_file_paths") or []]
    files = [p for p in listed if p.suffix == ".mcap" and p.is_file()]
    return files or sorted(path.glob("*.mcap"))


def _bag_info(directory: Path) -> dict[str, Any]:
    info = read_metadata_file(directory)  # BagError for a metadata.yaml that is not one
    if info is None:
        raise BagError(f"{directory / 'metadata.yaml'}: cannot be read")
    return info


@contextlib.contextmanager
def _anyreader_source(path: Path, storage: str) -> Iterator[_Source]:
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        connections = [(c.topic, _normalised_type(c.msgtype)) for c in reader.connections]

        def messages() -> Iterator[tuple[str, str, int, bytes]]:
            for connection, log_ns, raw in reader.messages():
                yield connection.topic, _normalised_type(connection.msgtype), int(log_ns), raw

        yield _Source(storage, connections, messages, reader.deserialize)


@contextlib.contextmanager
def _mcap_source(files: list[Path], storage: str) -> Iterator[_Source]:
    """The ``mcap`` reader, with CDR decoded by a typestore built from the files' own schemas."""
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    with contextlib.ExitStack() as stack:
        readers = [make_reader(stack.enter_context(open(f, "rb"))) for f in files]
        types: dict[str, Any] = {}
        connections: dict[str, str] = {}
        for reader in readers:
            summary = reader.get_summary()
            if summary is not None:
                schemas, channels = summary.schemas, summary.channels.values()
            else:  # no summary: find the channels by reading the file once
                seen = {(s.id if s else 0, c.id): (s, c) for s, c, _ in reader.iter_messages(log_time_order=False)}
                schemas = {s.id: s for s, _ in seen.values() if s is not None}
                channels = [c for _, c in seen.values()]
            for schema in schemas.values():
                name = _normalised_type(schema.name)
                text = schema.data.decode()
                if schema.encoding == "ros2msg":
                    types.update(get_types_from_msg(text, name))
                elif schema.encoding == "ros2idl":
                    types.update(get_types_from_idl(text))
            for channel in channels:
                schema = schemas.get(channel.schema_id)
                if schema is not None and channel.message_encoding == "cdr":
                    connections[channel.topic] = _normalised_type(schema.name)
        typestore = get_typestore(Stores.EMPTY)
        typestore.register(types)

        def messages() -> Iterator[tuple[str, str, int, bytes]]:
            streams = [reader.iter_messages(log_time_order=True) for reader in readers]
            merged = heapq.merge(*streams, key=lambda item: item[2].log_time)
            for schema, channel, message in merged:
                if schema is not None and channel.message_encoding == "cdr":
                    yield channel.topic, _normalised_type(schema.name), int(message.log_time), message.data

        yield _Source(storage, sorted(connections.items()), messages, typestore.deserialize_cdr)


@contextlib.contextmanager
def _open_source(path: Path, reader: str) -> Iterator[_Source]:
    storage = _kind_of(path)
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag2 import ReaderError

    stack = contextlib.ExitStack()
    refused: Exception | None = None
    if reader == "auto":
        try:
            source = stack.enter_context(_anyreader_source(path, storage))
        except (AnyReaderError, ReaderError, KeyError, ValueError) as exc:
            refused = exc
    if reader != "auto" or refused is not None:
        files = _mcap_files(path)
        if not files:
            raise BagError(f"{path}: rosbags cannot read it ({refused}) and it holds no .mcap file")
        try:
            source = stack.enter_context(_mcap_source(files, storage))
        except Exception as exc:  # noqa: BLE001 - a damaged file: say what the readers said
            said = f"rosbags: {refused}; " if refused is not None else ""
            raise BagError(f"{path}: cannot be read: {said}mcap: {exc} (a recording cut short can be "
                           "completed with `hexrotor bag repair`)") from None
    with stack:
        yield source


# ---------------------------------------------------------------- attachments and provenance
def _extras(path: Path, session: SessionData) -> None:
    """Attachments, metadata records and custom_data, read as `hexrotor bag info` reads them (whole
    records, so a cut-short file gives what it holds)."""
    info = _bag_info(path) if path.is_dir() else None
    for file in _mcap_files(path):
        try:
            scan = scan_bag(file)
        except (BagError, OSError) as exc:  # the messages were readable; report what is not
            session.notes.append(f"{file.name}: attachments/metadata not readable: {exc}")
            continue
        session.attachments.update({a.name: a.data for a in scan.attachments})
        session.mcap_metadata.update({name: dict(record) for name, record in scan.metadata.items()})
        session.custom_data.update(custom_data_of(scan, info))
    serialized = session.mcap_metadata.get("rosbag2", {}).get("serialized_metadata")
    if serialized and not path.is_dir():  # a file copied out of a rosbag2 directory keeps its custom_data
        try:
            copied = (yaml.safe_load(serialized) or {}).get("rosbag2_bagfile_information", {})
            session.custom_data.update({str(k): str(v) for k, v in (copied.get("custom_data") or {}).items()})
        except (yaml.YAMLError, AttributeError):
            pass


# ---------------------------------------------------------------- message -> values
def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _xyz(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


def _xyzw(q: Any) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w], dtype=float)


def _unit(q: np.ndarray) -> np.ndarray | None:
    norm = float(np.linalg.norm(q))
    return q / norm if np.isfinite(q).all() and abs(norm - 1.0) <= UNIT_TOLERANCE else None


def _setpoint_attitude(q: np.ndarray) -> tuple[bool, np.ndarray | None]:
    """(accepted, attitude): all zero = None ("level, current yaw"); else normalised, as the nodes."""
    try:
        return True, setpoint_quaternion(q, UNIT_TOLERANCE)[0]
    except ValueError:
        return False, None


def _frame_ok(frame: str) -> bool:
    return frame in ("", WORLD_FRAME)


class _Collector:
    """Turns decoded messages of the vehicle's topics into rows; counts what it skips."""

    def __init__(self) -> None:
        self.rows: dict[str, list[tuple]] = defaultdict(list)
        self.skipped: Counter[str] = Counter()

    def add(self, relative: str, log_ns: int, msg: Any) -> None:
        handler = getattr(self, "_" + relative.replace("/", "_"))
        row = handler(log_ns, msg)
        if row is None:
            self.skipped[relative] += 1
        else:
            self.rows[relative].append(row)

    def _odom(self, log_ns: int, msg: Any) -> tuple | None:
        pose, twist = msg.pose.pose, msg.twist.twist
        q = _unit(_xyzw(pose.orientation))
        values = np.array([*_xyz(pose.position), *_xyz(twist.linear), *_xyz(twist.angular)])
        if q is None or not np.isfinite(values).all():
            return None
        return _ns(msg.header.stamp), log_ns, values[:3], q, values[3:6], values[6:]

    def _setpoint_pose(self, log_ns: int, msg: Any) -> PoseSetpointMsg | None:
        position = np.array(_xyz(msg.pose.position))
        accepted, attitude = _setpoint_attitude(_xyzw(msg.pose.orientation))
        if not (accepted and _frame_ok(msg.header.frame_id) and np.isfinite(position).all()):
            return None
        return PoseSetpointMsg(log_ns, _ns(msg.header.stamp), position, attitude)

    def _setpoint_trajectory(self, log_ns: int, msg: Any) -> TrajectoryMsg | None:
        if not (_frame_ok(msg.header.frame_id) and msg.points):
            return None
        points, last = [], -1
        zero = np.zeros(3)
        for point in msg.points:
            if not point.transforms:
                return None
            transform = point.transforms[0]
            q = _xyzw(transform.rotation)
            attitude = None if not np.any(q) else _unit(q)
            tfs = _ns(point.time_from_start)
            if (np.any(q) and attitude is None) or tfs <= last:
                return None
            last = tfs
            vel = point.velocities[0] if len(point.velocities) else None
            acc = point.accelerations[0] if len(point.accelerations) else None
            data = TrajectoryPointData(
                time_from_start_ns=tfs, position=np.array(_xyz(transform.translation)),
                velocity=np.array(_xyz(vel.linear)) if vel else zero,
                acceleration=np.array(_xyz(acc.linear)) if acc else zero, attitude=attitude,
                body_rate=np.array(_xyz(vel.angular)) if vel else zero,
                body_acceleration=np.array(_xyz(acc.angular)) if acc else zero)
            if not all(np.isfinite(v).all() for v in (data.position, data.velocity, data.acceleration,
                                                       data.body_rate, data.body_acceleration)):
                return None
            points.append(data)
        return TrajectoryMsg(log_ns, _ns(msg.header.stamp), tuple(points))

    def _rotor_cmd(self, log_ns: int, msg: Any) -> tuple:
        return _ns(msg.header.stamp), log_ns, int(msg.mode), np.asarray(msg.values, dtype=float)

    def _rotor_state(self, log_ns: int, msg: Any) -> tuple:
        names = list(msg.name)
        order = None
        if names and all(n.startswith("rotor_") and n[6:].isdigit() for n in names):
            order = np.argsort([int(n[6:]) for n in names], kind="stable")
        count = len(names) or max(len(msg.position), len(msg.velocity))

        def field(values: Any) -> np.ndarray:
            array = np.asarray(values, dtype=float)
            if array.size != count:
                return np.full(count, np.nan)
            return array[order] if order is not None else array

        return _ns(msg.header.stamp), log_ns, field(msg.position), field(msg.velocity)

    def _allocation_status(self, log_ns: int, msg: Any) -> tuple:
        demanded = [*_xyz(msg.demanded.force), *_xyz(msg.demanded.torque)]
        achieved = [*_xyz(msg.achieved.force), *_xyz(msg.achieved.torque)]
        return (_ns(msg.header.stamp), log_ns, np.array(demanded), np.array(achieved),
                np.asarray(msg.saturated, dtype=bool), bool(msg.feasible), bool(msg.failsafe),
                str(msg.state), str(msg.method), str(msg.reason))

    def _force_cmd(self, log_ns: int, msg: Any) -> tuple:
        return _ns(msg.header.stamp), log_ns, np.array(_xyz(msg.wrench.force)), np.array(_xyz(msg.wrench.torque))

    _torque_cmd = _force_cmd


def _modal_length(rows: list[tuple], index: int) -> list[tuple]:
    """The rows whose array ``index`` has the most common length (a stray wrong-length message dropped)."""
    if not rows:
        return rows
    length = Counter(len(r[index]) for r in rows).most_common(1)[0][0]
    return [r for r in rows if len(r[index]) == length]


def _int64(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=np.int64)


def _series(collector: _Collector, session: SessionData) -> None:
    rows = collector.rows
    if rows[ROTOR_CMD]:
        kept = _modal_length(rows[ROTOR_CMD], 3)
        collector.skipped[ROTOR_CMD] += len(rows[ROTOR_CMD]) - len(kept)
        session.rotor_cmd = RotorCommandSeries(_int64([r[0] for r in kept]), _int64([r[1] for r in kept]),
                                               np.array([r[2] for r in kept], dtype=np.uint8),
                                               np.array([r[3] for r in kept]))
    if rows[ROTOR_STATE]:
        kept = _modal_length(rows[ROTOR_STATE], 3)
        collector.skipped[ROTOR_STATE] += len(rows[ROTOR_STATE]) - len(kept)
        session.rotor_state = RotorStateSeries(_int64([r[0] for r in kept]), _int64([r[1] for r in kept]),
                                               np.array([r[2] for r in kept]), np.array([r[3] for r in kept]))
    if rows[ALLOCATION_STATUS]:
        kept = _modal_length(rows[ALLOCATION_STATUS], 4)
        collector.skipped[ALLOCATION_STATUS] += len(rows[ALLOCATION_STATUS]) - len(kept)
        session.status = StatusSeries(
            _int64([r[0] for r in kept]), _int64([r[1] for r in kept]), np.array([r[2] for r in kept]),
            np.array([r[3] for r in kept]), np.array([r[4] for r in kept], dtype=bool).reshape(len(kept), -1),
            np.array([r[5] for r in kept], dtype=bool), np.array([r[6] for r in kept], dtype=bool),
            tuple(r[7] for r in kept), tuple(r[8] for r in kept), tuple(r[9] for r in kept))
    for name in (FORCE_CMD, TORQUE_CMD):
        if rows[name]:
            series = WrenchSeries(_int64([r[0] for r in rows[name]]), _int64([r[1] for r in rows[name]]),
                                  np.array([r[2] for r in rows[name]]), np.array([r[3] for r in rows[name]]))
            setattr(session, name, series)
    session.pose_setpoints = list(rows[SETPOINT_POSE])
    session.trajectories = list(rows[SETPOINT_TRAJECTORY])


# ---------------------------------------------------------------- the one entry point
def find_namespace(connections: list[tuple[str, str]], namespace: str | None = None) -> str:
    """The vehicle namespace: the prefix of the topic ``<ns>/odom`` of type nav_msgs/msg/Odometry."""
    odometry = sorted({topic for topic, msgtype in connections if msgtype == ODOMETRY_TYPE
                       and (topic == "/odom" or topic.endswith("/odom"))})
    found = [topic[: -len("/odom")] for topic in odometry]
    if namespace is not None:
        wanted = "/" + namespace.strip("/") if namespace.strip("/") else ""
        if wanted not in found:
            raise BagError(f"no odometry topic {wanted}/odom (nav_msgs/msg/Odometry) in the bag; "
                           f"odometry topics: {', '.join(odometry) or 'none'}")
        return wanted
    if not found:
        topics = ", ".join(sorted({t for t, _ in connections})) or "none"
        raise BagError(f"the bag has no odometry (a topic .../odom of type {ODOMETRY_TYPE}); its topics: {topics}")
    if len(found) > 1:
        raise BagError(f"the bag holds several vehicles ({', '.join(odometry)}): choose one with --namespace")
    return found[0]


def read_session(bag_path: str | Path, namespace: str | None = None, reader: str = "auto") -> SessionData:
    """Read a rosbag2 directory or an ``.mcap`` file into a :class:`SessionData` (:class:`BagError` if it cannot).

    ``namespace``: the vehicle to read when the bag holds several. ``reader``: ``auto`` (rosbags
    AnyReader, the ``mcap`` reader if AnyReader refuses the bag) or ``mcap`` (the ``mcap`` reader only).
    """
    if reader not in ("auto", "mcap"):
        raise ValueError(f"reader must be 'auto' or 'mcap', got {reader!r}")
    path = Path(bag_path)
    if path.name == "metadata.yaml" and path.is_file():
        path = path.parent
    with _open_source(path, reader) as source:
        vehicle = find_namespace(source.connections, namespace)
        wanted: dict[str, str] = {}  # full topic -> relative name, for topics of the expected type
        notes: list[str] = []
        types_of = defaultdict(set)
        for topic, msgtype in source.connections:
            types_of[topic].add(msgtype)
        for relative, msgtype in EXPECTED_TYPES.items():
            topic = f"{vehicle}/{relative}"
            if topic in types_of:
                if msgtype in types_of[topic]:
                    wanted[topic] = relative
                else:
                    notes.append(f"{topic} is {', '.join(sorted(types_of[topic]))}, expected {msgtype}: not used")
        log_times: dict[str, list[int]] = defaultdict(list)
        collector = _Collector()
        for topic, msgtype, log_ns, raw in source.messages():
            log_times[topic].append(log_ns)
            relative = wanted.get(topic)
            if relative is not None and msgtype == EXPECTED_TYPES[relative]:
                try:
                    msg = source.deserialize(raw, msgtype)
                except Exception:  # noqa: BLE001 - one undecodable message is skipped and counted, not fatal
                    collector.skipped[relative] += 1
                    continue
                collector.add(relative, log_ns, msg)
    topics = {topic: TopicInfo(topic, "/".join(sorted(types_of[topic])), _int64(log_times.get(topic, [])))
              for topic in types_of}
    rows = collector.rows[ODOM]
    if not rows:
        raise BagError(f"{path}: {vehicle}/odom has no usable odometry message")
    odometry = OdometrySeries(_int64([r[0] for r in rows]), _int64([r[1] for r in rows]),
                              np.array([r[2] for r in rows]), np.array([r[3] for r in rows]),
                              np.array([r[4] for r in rows]), np.array([r[5] for r in rows]))
    session = SessionData(str(path), source.storage, vehicle, topics, odometry)
    _series(collector, session)
    session.notes.extend(notes)
    session.notes.extend(f"{vehicle}/{name}: {count} message(s) skipped (invalid or not accepted by the nodes)"
                         for name, count in sorted(collector.skipped.items()) if count)
    _extras(path, session)
    return session

"""A crash-safe rosbag2 (MCAP storage) writer, without rclpy.

The layout is what ``ros2 bag record -s mcap`` writes on Jazzy: ``DIR/metadata.yaml`` (rosbag2
metadata version 9) and ``DIR/<basename(DIR)>_0.mcap`` (profile ``ros2``; one schema per type,
encoding ``ros2msg`` with the full concatenated definition; channels with message encoding ``cdr``
and the metadata ``offered_qos_profiles`` and ``topic_type_hash``). The field set follows rosbags'
own rosbag2 writer (``rosbags.rosbag2.writer``), with ``ros_distro: jazzy``.

Crash safety: messages are written unchunked (each one a whole MCAP record, as rosbag2's
``fastwrite`` preset does) to a file that :meth:`BagWriter.tick` flushes every
:data:`FLUSH_PERIOD` and fsyncs every :data:`FSYNC_PERIOD`, and ``metadata.yaml`` is rewritten
atomically (temp file + rename) every :data:`METADATA_PERIOD` with the counts so far. A killed
writer leaves a file that is readable up to the last flushed record; ``hexrotor bag repair``
(:mod:`.bag_files`) adds the summary. :meth:`BagWriter.close` writes the summary and footer and
the final ``metadata.yaml``.
"""
from __future__ import annotations

import io
import os
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import yaml
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9

from hexrotor_bringup.recording import types

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE_IDENTIFIER = "mcap"
SERIALIZATION_FORMAT = "cdr"
PROFILE = "ros2"
LIBRARY = f"hexrotor recorder ({LIBRARY_IDENTIFIER})"
ROSBAG2_METADATA_RECORD = "rosbag2"  # what rosbag2 (and rosbags) store the metadata under at close
CUSTOM_DATA_RECORD = "hexrotor"  # the MCAP metadata record holding custom_data, written at the start
METADATA_FILE = "metadata.yaml"
FLUSH_PERIOD = 0.1  # s: buffered records reach the OS at least this often (what a kill -9 can lose)
FSYNC_PERIOD = 1.0  # s: and the disk (what a power loss can lose)
METADATA_PERIOD = 1.0  # s: metadata.yaml rewritten with the counts so far
_BUFFER_SIZE = 64 * 1024


def mcap_file_name(bag_dir: str | Path) -> str:
    """``<basename(DIR)>_0.mcap``, the name rosbag2 gives the first (here: only) file of a bag."""
    return f"{Path(bag_dir).resolve().name}_0.mcap"


def default_bag_dir(now: datetime | None = None) -> Path:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the current directory, as ``ros2 bag record`` names it."""
    return Path.cwd() / (now or datetime.now()).strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def qos_profiles_yaml(offered_qos: Sequence[Qos]) -> str:
    """The channel metadata ``offered_qos_profiles``: the v9 QoS list as a YAML block string."""
    return yaml.safe_dump(dump_qos_v9(list(offered_qos)), sort_keys=False, default_flow_style=False).strip()


@dataclass
class TopicRecord:
    """One recorded topic (one MCAP channel): what metadata.yaml lists for it."""

    name: str
    type: str
    offered_qos: list[Qos]
    type_hash: str
    count: int = 0
    channel_id: int = 0


@dataclass
class BagSummary:
    """What metadata.yaml is built from: the topics with their counts and the time range."""

    topics: list[TopicRecord]
    start_ns: int | None  # first message log time; None without messages
    end_ns: int | None
    file_name: str
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(topic.count for topic in self.topics)


def bag_metadata(summary: BagSummary) -> dict[str, Any]:
    """The ``metadata.yaml`` document (rosbag2 version 9, the fields rosbags' writer emits)."""
    start = summary.start_ns or 0
    duration = (summary.end_ns - summary.start_ns) if summary.start_ns is not None else 0
    count = summary.message_count
    return {"rosbag2_bagfile_information": {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "relative_file_paths": [summary.file_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic.name, "type": topic.type,
                                "serialization_format": SERIALIZATION_FORMAT,
                                "offered_qos_profiles": dump_qos_v9(topic.offered_qos),
                                "type_description_hash": topic.type_hash},
             "message_count": topic.count}
            for topic in summary.topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": summary.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": dict(summary.custom_data),
        "ros_distro": ROS_DISTRO,
    }}


def dump_metadata(document: Mapping[str, Any]) -> str:
    return yaml.safe_dump(dict(document), sort_keys=False, default_flow_style=False)


def write_metadata_file(bag_dir: str | Path, summary: BagSummary) -> Path:
    """Write ``DIR/metadata.yaml`` atomically (temp file, fsync, rename): a reader never sees half a file."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    with open(tmp, "w", encoding="utf-8") as out:
        out.write(dump_metadata(bag_metadata(summary)))
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    return path


class BagWriter:
    """Write one rosbag2 MCAP bag, crash-safe (see the module docstring). Single-threaded.

    ``custom_data`` goes into metadata.yaml ``custom_data`` and, at the start of the file, into the
    MCAP metadata record :data:`CUSTOM_DATA_RECORD` (so a bag whose metadata.yaml is lost still
    says what it is, and a repair restores it). Refuses an existing ``bag_dir``. Call :meth:`tick` regularly (every few tens of ms) and :meth:`close` at the end.
    """

    def __init__(self, bag_dir: str | Path, custom_data: Mapping[str, str] | None = None, *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.path = Path(bag_dir)
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already; not overwriting it (choose another output directory)")
        self.path.mkdir(parents=True)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.mcap_path = self.path / mcap_file_name(self.path)
        self._file = io.FileIO(self.mcap_path, "xb")
        self._stream = io.BufferedWriter(self._file, buffer_size=_BUFFER_SIZE)
        self._mcap = Writer(self._stream, use_chunking=False, compression=CompressionType.NONE,
                            index_types=IndexType.ALL, repeat_schemas=True, repeat_channels=True)
        self._mcap.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._topics: dict[tuple[str, str], TopicRecord] = {}
        self._by_channel: dict[int, TopicRecord] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self._clock = clock
        now = clock()
        self._flushed_at = self._synced_at = self._metadata_at = now
        self._dirty = False
        self.closed = False
        if self.custom_data:
            self._mcap.add_metadata(CUSTOM_DATA_RECORD, self.custom_data)
        self.write_metadata()

    @property
    def topics(self) -> list[TopicRecord]:
        return list(self._topics.values())

    @property
    def message_count(self) -> int:
        return sum(topic.count for topic in self._topics.values())

    def summary(self) -> BagSummary:
        return BagSummary(self.topics, self.start_ns, self.end_ns, self.mcap_path.name, self.custom_data)

    def add_topic(self, name: str, msgtype: str, offered_qos: Sequence[Qos] = ()) -> int:
        """Register a topic (an MCAP channel, and the type's schema if new); returns its channel id."""
        if (name, msgtype) in self._topics:
            raise ValueError(f"topic {name} with type {msgtype} is already in the bag")
        digest = types.type_hash(msgtype)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._mcap.register_schema(
                msgtype, "ros2msg", types.message_definition(msgtype).encode())
        offered = list(offered_qos)
        channel = self._mcap.register_channel(
            name, SERIALIZATION_FORMAT, self._schemas[msgtype],
            {"offered_qos_profiles": qos_profiles_yaml(offered), "topic_type_hash": digest})
        record = TopicRecord(name, msgtype, offered, digest, 0, channel)
        self._topics[(name, msgtype)] = record
        self._by_channel[channel] = record
        self._dirty = True
        return channel

    def write(self, channel: int, log_time_ns: int, data: bytes, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message. Log times are kept non-decreasing (a clock stepped
        back is held at the last time), so the unindexed file stays in time order."""
        record = self._by_channel[channel]
        if self.end_ns is not None and log_time_ns < self.end_ns:
            log_time_ns = self.end_ns
        self._mcap.add_message(channel, log_time_ns, bytes(data),
                               log_time_ns if publish_time_ns is None else publish_time_ns, record.count)
        record.count += 1
        if self.start_ns is None:
            self.start_ns = log_time_ns
        self.end_ns = log_time_ns
        self._dirty = True

    def attach(self, name: str, data: bytes, media_type: str = "application/yaml") -> None:
        """Store a file (e.g. ``parameters.yaml``) as an MCAP attachment."""
        now = time.time_ns()
        self._mcap.add_attachment(now, now, name, media_type, bytes(data))

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """Store a string map as an MCAP metadata record."""
        self._mcap.add_metadata(name, {str(k): str(v) for k, v in values.items()})

    def tick(self) -> None:
        """Flush, fsync and rewrite metadata.yaml when each is due. Cheap when nothing is."""
        now = self._clock()
        if now - self._flushed_at >= FLUSH_PERIOD:
            self._stream.flush()
            self._flushed_at = now
        if now - self._synced_at >= FSYNC_PERIOD:
            self._stream.flush()
            os.fsync(self._file.fileno())
            self._synced_at = now
        if self._dirty and now - self._metadata_at >= METADATA_PERIOD:
            self.write_metadata()
            self._metadata_at = now

    def write_metadata(self) -> None:
        write_metadata_file(self.path, self.summary())
        self._dirty = False

    def close(self) -> None:
        """Finish the file (summary, indexes, footer), fsync it, write the final metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        serialized = dump_metadata(bag_metadata(self.summary())["rosbag2_bagfile_information"]).strip()
        self._mcap.add_metadata(ROSBAG2_METADATA_RECORD, {"serialized_metadata": serialized})
        self._mcap.finish()
        self._stream.flush()
        os.fsync(self._file.fileno())
        self._stream.close()
        self.write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

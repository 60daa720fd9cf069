"""Read what a rosbag2 MCAP bag holds, complete or cut short, and repair a cut-short one (no rclpy).

:func:`scan_bag` reads the MCAP file record by record (mcap's ``StreamReader``), so it works on
a bag whose recorder was killed (no summary, no footer, a partial record at the tail): it stops
cleanly at the first record that is not whole and says how many bytes it left. :func:`bag_info`
turns a scan into the figures ``hexrotor bag info`` prints (rates and gaps from
:func:`hexrotor_bringup.analysis.topic_stats.topic_stats`). :func:`repair_bag` rewrites a
cut-short file from its whole records as a complete, indexed MCAP (summary, chunk and message
indexes), keeps the original as ``*.mcap.damaged`` and rewrites ``metadata.yaml``.
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Iterator

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Attachment, Channel, DataEnd, Footer, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer
from rosbags.rosbag2.metadata import parse_qos

from hexrotor_bringup.analysis.topic_stats import topic_stats
from hexrotor_bringup.recording import types
from hexrotor_bringup.recording.bag_writer import (
    CUSTOM_DATA_RECORD,
    METADATA_FILE,
    ROSBAG2_METADATA_RECORD,
    BagSummary,
    TopicRecord,
    bag_metadata,
    dump_metadata,
    write_metadata_file,
)

DAMAGED_SUFFIX = ".damaged"
REPAIR_CHUNK_SIZE = 1024 * 1024


class BagError(ValueError):
    """A path that is not a readable bag (the message names it and why)."""


@dataclass
class ScannedTopic:
    """One topic of a scanned file (all channels with this name and type)."""

    name: str
    type: str
    offered_qos_profiles: str  # the channel metadata YAML string ("" if absent)
    type_hash: str  # channel metadata topic_type_hash ("" if absent)
    times_ns: list[int] = field(default_factory=list)  # log times, file order

    @property
    def count(self) -> int:
        return len(self.times_ns)


@dataclass
class ScannedAttachment:
    name: str
    media_type: str
    data: bytes


@dataclass
class BagScan:
    """What one MCAP file holds, read record by record."""

    path: Path
    size: int  # bytes on disk
    profile: str
    library: str
    topics: list[ScannedTopic]
    attachments: list[ScannedAttachment]
    metadata: dict[str, dict[str, str]]  # MCAP metadata records by name (the last of each name)
    complete: bool  # footer and closing magic present
    has_summary: bool  # the footer points at a summary section
    whole_bytes: int  # offset just past the last whole record
    stop_reason: str  # why reading stopped early ("" when complete)

    @property
    def dropped_bytes(self) -> int:
        """Bytes at the tail that are not whole records (0 for a complete file)."""
        return 0 if self.complete else self.size - self.whole_bytes

    @property
    def message_count(self) -> int:
        return sum(topic.count for topic in self.topics)

    @property
    def start_ns(self) -> int | None:
        firsts = [min(t.times_ns) for t in self.topics if t.times_ns]
        return min(firsts) if firsts else None

    @property
    def end_ns(self) -> int | None:
        lasts = [max(t.times_ns) for t in self.topics if t.times_ns]
        return max(lasts) if lasts else None

    def topic(self, name: str) -> ScannedTopic | None:
        """The topic called ``name`` (first one, if it was recorded with several types)."""
        return next((t for t in self.topics if t.name == name), None)

    def attachment(self, name: str) -> ScannedAttachment | None:
        return next((a for a in reversed(self.attachments) if a.name == name), None)


class _WholeReads:
    """A file whose ``read(n)`` returns exactly n bytes or raises EndOfFile: a short read means the
    record being read is cut off, and mcap's stream reader would otherwise parse half a record."""

    def __init__(self, stream: BinaryIO) -> None:
        self._stream = stream
        self.offset = 0

    def read(self, size: int = -1) -> bytes:
        data = self._stream.read(size)
        self.offset += len(data)
        if size >= 0 and len(data) < size:
            raise EndOfFile()
        return data


class _RecordReader:
    """Iterate the whole records of one MCAP file; afterwards ``complete``, ``whole_bytes`` and
    ``stop_reason`` say where and why it stopped."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.complete = False
        self.whole_bytes = 0
        self.stop_reason = ""
        self.footer: Footer | None = None

    def __iter__(self) -> Iterator[McapRecord]:
        with open(self.path, "rb") as raw:
            source = _WholeReads(raw)
            reader = StreamReader(source, record_size_limit=os.path.getsize(self.path))
            records = reader.records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    self.complete = self.footer is not None
                    self.whole_bytes = source.offset
                    return
                except (EndOfFile, McapError, struct.error, UnicodeDecodeError, ValueError) as exc:
                    if self.whole_bytes == 0 and source.offset <= 8:
                        raise BagError(f"{self.path}: not an MCAP file ({exc or 'too short'})") from None
                    if self.footer is not None:  # cut inside the closing magic
                        self.stop_reason = "the closing magic is cut off"
                    else:
                        self.stop_reason = ("no summary or footer: the writer did not finish the file"
                                            if isinstance(exc, EndOfFile) else f"unreadable record ({exc})")
                    return
                self.whole_bytes = source.offset
                if isinstance(record, Footer):
                    self.footer = record
                yield record


def read_metadata_file(bag_dir: str | Path) -> dict[str, Any] | None:
    """``rosbag2_bagfile_information`` of ``DIR/metadata.yaml``, or None if there is none."""
    path = Path(bag_dir) / METADATA_FILE
    if not path.is_file():
        return None
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise BagError(f"{path}: not valid YAML: {exc}") from None
    info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path}: no rosbag2_bagfile_information mapping")
    return info


def find_mcap_file(path: str | Path) -> Path:
    """The MCAP file of a bag: ``path`` itself if it is a file, else the one ``DIR/metadata.yaml`` names
    (or the only ``*.mcap`` in DIR)."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise BagError(f"{path}: no such bag directory or .mcap file")
    info = read_metadata_file(path)
    if info is not None:
        if info.get("storage_identifier") not in (None, "mcap"):
            raise BagError(f"{path}: storage '{info.get('storage_identifier')}', only mcap bags are supported")
        files = info.get("relative_file_paths") or []
        if len(files) > 1:
            raise BagError(f"{path}: split into {len(files)} files; only single-file bags are supported")
        if files and (path / files[0]).is_file():
            return path / files[0]
    found = sorted(path.glob("*.mcap"))
    if len(found) != 1:
        raise BagError(f"{path}: {'no' if not found else len(found)} .mcap file(s) (expected one)")
    return found[0]


def bag_directory(path: str | Path) -> Path | None:
    """The bag directory (with metadata.yaml) of ``path``, a bag directory or its MCAP file; None for a
    lone MCAP file."""
    path = Path(path)
    if path.is_dir():
        return path
    info = read_metadata_file(path.parent) if (path.parent / METADATA_FILE).is_file() else None
    if info is not None and path.name in (info.get("relative_file_paths") or []):
        return path.parent
    return None


def scan_bag(path: str | Path) -> BagScan:
    """Read every whole record of a bag's MCAP file (``path``: bag directory or .mcap file)."""
    mcap_path = find_mcap_file(path)
    reader = _RecordReader(mcap_path)
    schemas: dict[int, Schema] = {}
    channel_topic: dict[int, ScannedTopic] = {}
    topics: dict[tuple[str, str], ScannedTopic] = {}
    attachments: list[ScannedAttachment] = []
    metadata: dict[str, dict[str, str]] = {}
    header = Header(profile="", library="")
    in_summary = False
    for record in reader:
        if isinstance(record, DataEnd):
            in_summary = True  # what follows repeats the data section's schemas and channels
        elif in_summary:
            continue
        elif isinstance(record, Message):
            topic = channel_topic.get(record.channel_id)
            if topic is not None:
                topic.times_ns.append(record.log_time)
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            schema = schemas.get(record.schema_id)
            key = (record.topic, schema.name if schema else "")
            if key not in topics:
                topics[key] = ScannedTopic(record.topic, key[1], record.metadata.get("offered_qos_profiles", ""),
                                           record.metadata.get("topic_type_hash", ""))
            channel_topic[record.id] = topics[key]
        elif isinstance(record, Attachment):
            attachments.append(ScannedAttachment(record.name, record.media_type, bytes(record.data)))
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Header):
            header = record
    footer = reader.footer
    return BagScan(mcap_path, mcap_path.stat().st_size, header.profile, header.library, list(topics.values()),
                   attachments, metadata, reader.complete, bool(footer and footer.summary_start),
                   reader.whole_bytes, reader.stop_reason)


def bag_info(path: str | Path) -> dict[str, Any]:
    """What ``hexrotor bag info --json`` prints: files, size, storage, times, counts, per-topic rates and gaps."""
    scan = scan_bag(path)
    bag_dir = bag_directory(path)
    info = read_metadata_file(bag_dir) if bag_dir else None
    start, end = scan.start_ns, scan.end_ns
    size = scan.size + ((bag_dir / METADATA_FILE).stat().st_size if info is not None else 0)
    topics = []
    for topic in sorted(scan.topics, key=lambda t: t.name):
        stats = topic_stats(topic.times_ns)
        topics.append({"name": topic.name, "type": topic.type, "count": stats.count, "serialization_format": "cdr",
                       "rate_hz": stats.rate, "duration_s": stats.duration, "median_period_s": stats.median_period,
                       "gaps": [{"start_ns": round(g.start * 1e9), "length_s": g.length} for g in stats.gaps],
                       "longest_gap_s": stats.longest_gap})
    return {
        "path": str(Path(path)),
        "files": [str(scan.path.name)],
        "bag_size_bytes": size,
        "storage_identifier": "mcap",
        "ros_distro": (info or {}).get("ros_distro"),
        "complete": scan.complete,
        "has_summary": scan.has_summary,
        "incomplete_reason": scan.stop_reason,
        "dropped_bytes": scan.dropped_bytes,
        "duration_s": (end - start) * 1e-9 if start is not None else 0.0,
        "start_ns": start,
        "end_ns": end,
        "message_count": scan.message_count,
        "topics": topics,
        "attachments": [{"name": a.name, "media_type": a.media_type, "size_bytes": len(a.data)}
                        for a in scan.attachments],
        "custom_data": custom_data_of(scan, info),
    }


def custom_data_of(scan: BagScan, info: dict[str, Any] | None) -> dict[str, str]:
    """The bag's custom_data: metadata.yaml's if it has one, else the MCAP metadata record's."""
    from_yaml = (info or {}).get("custom_data")
    if isinstance(from_yaml, dict) and from_yaml:
        return {str(k): str(v) for k, v in from_yaml.items()}
    return dict(scan.metadata.get(CUSTOM_DATA_RECORD, {}))


def recorded_counts(bag_dir: str | Path) -> dict[str, int]:
    """Messages per topic so far, from metadata.yaml (rewritten about once a second while recording);
    {} before the first one. Cheap: for polling a running recorder."""
    try:
        info = read_metadata_file(bag_dir)
    except BagError:  # cannot happen with the atomic rewrite, but a foreign file may be anything
        return {}
    counts: dict[str, int] = {}
    for entry in (info or {}).get("topics_with_message_count") or []:
        name = entry["topic_metadata"]["name"]
        counts[name] = counts.get(name, 0) + int(entry["message_count"])
    return counts


def summary_of(scan: BagScan, custom_data: dict[str, str]) -> BagSummary:
    """metadata.yaml's content for a scanned file."""
    records = []
    for topic in scan.topics:
        digest = topic.type_hash or (types.type_hash(topic.type) if types.is_known(topic.type) else "")
        records.append(TopicRecord(topic.name, topic.type, parse_qos(topic.offered_qos_profiles), digest, topic.count))
    return BagSummary(records, scan.start_ns, scan.end_ns, scan.path.name, custom_data)


@dataclass
class RepairResult:
    mcap_path: Path
    repaired: bool  # the MCAP file was rewritten
    metadata_rewritten: bool
    damaged_path: Path | None  # where the original went
    dropped_bytes: int  # bytes of the original's tail that were not whole records
    reason: str  # why the original was incomplete ("" if it was not)
    scan: BagScan  # of the file as it is now


def _free_name(path: Path) -> Path:
    candidate, n = path, 1
    while candidate.exists():
        n += 1
        candidate = path.with_name(f"{path.name}.{n}")
    return candidate


def _copy_whole_records(source: Path, target: Path, library_note: str, summary: BagSummary) -> None:
    """Write the whole records of ``source`` to ``target`` as a complete, chunked, indexed MCAP, with
    rosbag2's metadata record made from ``summary``."""
    reader = _RecordReader(source)
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    with open(target, "xb") as out:
        writer = Writer(out, chunk_size=REPAIR_CHUNK_SIZE, compression=CompressionType.NONE, index_types=IndexType.ALL)
        started = False
        for record in reader:
            if isinstance(record, DataEnd):
                break
            if isinstance(record, Header):
                writer.start(profile=record.profile, library=f"{record.library}; {library_note}")
                started = True
                continue
            if not started:
                writer.start(profile="ros2", library=library_note)
                started = True
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0), dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)
            elif isinstance(record, Metadata) and record.name != ROSBAG2_METADATA_RECORD:
                writer.add_metadata(record.name, dict(record.metadata))
        if not started:
            writer.start(profile="ros2", library=library_note)
        serialized = dump_metadata(bag_metadata(summary)["rosbag2_bagfile_information"]).strip()
        writer.add_metadata(ROSBAG2_METADATA_RECORD, {"serialized_metadata": serialized})
        writer.finish()
        out.flush()
        os.fsync(out.fileno())


def _metadata_matches(info: dict[str, Any] | None, scan: BagScan) -> bool:
    if info is None:
        return False
    listed = {}
    for entry in info.get("topics_with_message_count") or []:
        meta = entry.get("topic_metadata") or {}
        listed[(meta.get("name"), meta.get("type"))] = entry.get("message_count")
    return (listed == {(t.name, t.type): t.count for t in scan.topics}
            and info.get("message_count") == scan.message_count
            and scan.path.name in (info.get("relative_file_paths") or []))


def repair_bag(path: str | Path) -> RepairResult:
    """Make a cut-short bag complete; leave a complete one as it is.

    Incomplete MCAP: its whole records are written to a new file (complete: summary, indexes),
    the original is renamed ``<name>.mcap.damaged`` (nothing is deleted) and the new file takes
    its name; ``metadata.yaml`` is rewritten from what was recovered. Complete MCAP: only a
    missing or disagreeing ``metadata.yaml`` is rewritten.
    """
    mcap_path = find_mcap_file(path)
    bag_dir = bag_directory(path)
    before = scan_bag(mcap_path)
    info = read_metadata_file(bag_dir) if bag_dir else None
    custom_data = custom_data_of(before, info)
    if before.complete:
        rewrite = bag_dir is not None and not _metadata_matches(info, before)
        if rewrite:
            write_metadata_file(bag_dir, summary_of(before, custom_data))
        return RepairResult(mcap_path, False, rewrite, None, 0, "", before)
    tmp = mcap_path.with_name(mcap_path.name + ".repairing")
    if tmp.exists():
        raise BagError(f"{tmp} exists (an interrupted repair?); move it away and run the repair again")
    _copy_whole_records(mcap_path, tmp, "repaired by hexrotor bag repair", summary_of(before, custom_data))
    damaged = _free_name(mcap_path.with_name(mcap_path.name + DAMAGED_SUFFIX))
    os.replace(mcap_path, damaged)
    os.replace(tmp, mcap_path)
    after = scan_bag(mcap_path)
    if bag_dir is not None:
        write_metadata_file(bag_dir, summary_of(after, custom_data))
    return RepairResult(mcap_path, True, bag_dir is not None, damaged, before.dropped_bytes, before.stop_reason, after)

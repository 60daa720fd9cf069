"""`hexrotor bag info` and `hexrotor bag repair`: inspect and complete rosbag2 MCAP bags.

`bag info BAG` prints what `ros2 bag info` prints (files, size, storage, duration, start, end,
message count, per topic type and count), plus each topic's rate and gaps, read from the MCAP
file itself, so it also works on a bag whose recorder was killed (it then says the file is
incomplete). `bag repair BAG` rewrites a cut-short MCAP from its whole records as a complete,
indexed file, keeps the original as *.mcap.damaged, rewrites metadata.yaml and prints what it
recovered; a complete bag is left as it is. BAG is a bag directory or a .mcap file.
"""
from __future__ import annotations

import argparse
import json
from datetime import datetime

from hexrotor_bringup.cli.ament import CliError


def register(subparsers: argparse._SubParsersAction) -> None:
    bag = subparsers.add_parser("bag", help="inspect ('ros2 bag info') and repair rosbag2 MCAP bags",
                                description=__doc__.split("\n\n", 1)[1])
    sub = bag.add_subparsers(dest="bag_command", metavar="COMMAND", required=True)
    info = sub.add_parser("info", help="files, duration, message counts, per-topic rate and gaps",
                          description="Print what a bag holds (read from its MCAP file: works on an incomplete bag too).")
    info.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    info.add_argument("--json", action="store_true", help="print JSON (times in ns since the epoch, durations in s)")
    info.set_defaults(func=run_info)
    repair = sub.add_parser("repair", help="complete a bag whose recorder was killed (keeps the original)",
                            description="Rewrite a cut-short MCAP from its whole records (complete, indexed), keep "
                                        "the original as *.mcap.damaged and rewrite metadata.yaml. A complete bag is "
                                        "left untouched.")
    repair.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    repair.set_defaults(func=run_repair)


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n} B"  # not reached


def _time(ns: int | None) -> str:
    if ns is None:
        return "-"
    seconds, rest = divmod(ns, 1_000_000_000)
    return f"{datetime.fromtimestamp(seconds):%b %d %Y %H:%M:%S}.{rest:09d} ({seconds}.{rest:09d})"


def _gaps(topic: dict) -> str:
    if not topic["gaps"]:
        return "none"
    return f"{len(topic['gaps'])} (longest {topic['longest_gap_s']:.3f} s)"


def format_info(info: dict) -> str:
    """``hexrotor bag info``'s text, from :func:`hexrotor_bringup.recording.bag_files.bag_info`."""
    width = 19
    lines = [
        f"{'Files:':<{width}}{', '.join(info['files'])}",
        f"{'Bag size:':<{width}}{_size(info['bag_size_bytes'])}",
        f"{'Storage id:':<{width}}{info['storage_identifier']}",
        f"{'ROS Distro:':<{width}}{info['ros_distro'] or 'unknown'}",
        f"{'Duration:':<{width}}{info['duration_s']:.9f}s",
        f"{'Start:':<{width}}{_time(info['start_ns'])}",
        f"{'End:':<{width}}{_time(info['end_ns'])}",
        f"{'Messages:':<{width}}{info['message_count']}",
    ]
    label = "Topic information:"
    for topic in info["topics"]:
        lines.append(f"{label:<{width}}Topic: {topic['name']} | Type: {topic['type']} | Count: {topic['count']} | "
                     f"Serialization Format: {topic['serialization_format']} | Rate: {topic['rate_hz']:.1f} Hz | "
                     f"Gaps: {_gaps(topic)}")
        label = ""
    if not info["topics"]:
        lines.append(f"{label:<{width}}none")
    attachments = ", ".join(f"{a['name']} ({_size(a['size_bytes'])})" for a in info["attachments"])
    lines.append(f"{'Attachments:':<{width}}{attachments or 'none'}")
    custom = info["custom_data"]
    if custom:
        lines.append(f"{'Custom data:':<{width}}" + f"\n{'':<{width}}".join(f"{k}: {v}" for k, v in custom.items()))
    if info["complete"]:
        lines.append(f"{'Status:':<{width}}complete")
    else:
        lines.append(f"{'Status:':<{width}}incomplete: {info['incomplete_reason']}; {info['dropped_bytes']} byte(s) at "
                     f"the tail are not whole records: run hexrotor bag repair {info['path']}")
    return "\n".join(lines)


def run_info(args: argparse.Namespace) -> int:
    from hexrotor_bringup.recording.bag_files import BagError, bag_info

    try:
        info = bag_info(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0


def run_repair(args: argparse.Namespace) -> int:
    from hexrotor_bringup.recording.bag_files import BagError, repair_bag

    try:
        result = repair_bag(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    scan = result.scan
    if not result.repaired:
        note = "; metadata.yaml was missing or disagreed with it and has been rewritten" if result.metadata_rewritten else ""
        print(f"nothing to repair: {result.mcap_path} is complete ({scan.message_count} messages){note}")
        return 0
    span = (scan.end_ns - scan.start_ns) * 1e-9 if scan.start_ns is not None else 0.0
    print(f"repaired {result.mcap_path}: recovered {scan.message_count} messages over {span:.3f} s "
          f"({_time(scan.start_ns)} .. {_time(scan.end_ns)})")
    for topic in sorted(scan.topics, key=lambda t: t.name):
        print(f"  {topic.name} [{topic.type}]: {topic.count}")
    print(f"dropped {result.dropped_bytes} byte(s) at the tail ({result.reason})")
    print(f"the damaged original is kept as {result.damaged_path}"
          + ("; metadata.yaml rewritten" if result.metadata_rewritten else ""))
    return 0

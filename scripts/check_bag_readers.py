#!/usr/bin/env python3
"""Read bags with two independent readers and compare their counts with `hexrotor bag info`.

Reader 1: rosbags' AnyReader (the rosbag2 directory: metadata.yaml + MCAP), deserialising every
message with the types the bag itself carries. Reader 2: the `mcap` library's reader with the
`mcap_ros2` decoder, on the MCAP file alone. Exit 0 when, for every bag and every topic, the three
counts agree and every message decoded; prints one table per bag.

    python3 scripts/check_bag_readers.py sessions/demo_*/*/bag
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader


def rosbags_counts(bag: Path) -> Counter:
    counts: Counter = Counter()
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] += 1
    return counts


def mcap_counts(bag: Path) -> Counter:
    counts: Counter = Counter()
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as stream:
            for _, channel, _, decoded in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                assert decoded is not None
                counts[channel.topic] += 1
    return counts


def info_counts(bag: Path) -> Counter:
    shown = subprocess.run(["hexrotor", "bag", "info", str(bag), "--json"], capture_output=True, text=True,
                           check=True, timeout=120)
    info = json.loads(shown.stdout)
    return Counter({topic["name"]: topic["count"] for topic in info["topics"]})


def check(bag: Path) -> bool:
    readers = {"rosbags AnyReader": rosbags_counts(bag), "mcap + mcap_ros2": mcap_counts(bag),
               "hexrotor bag info": info_counts(bag)}
    topics = sorted(set().union(*readers.values()))
    print(f"\n{bag}\n| topic | {' | '.join(readers)} |\n|---|{'---|' * len(readers)}")
    same = True
    for topic in topics:
        counts = [readers[name][topic] for name in readers]
        same &= len(set(counts)) == 1
        print(f"| {topic} | {' | '.join(str(c) for c in counts)} |{'' if len(set(counts)) == 1 else ' DIFFERENT'}")
    return same and bool(topics)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bags", nargs="+", type=Path, help="rosbag2 directories (metadata.yaml + .mcap)")
    args = parser.parse_args()
    results = [check(bag) for bag in args.bags]
    print(f"\n{sum(results)} of {len(results)} bag(s): all readers agree")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""One node of the bare rclpy chain that bench_chain_latency.py measures beside the project's.

The same topology, topics, message types, QoS and executor loop as the node set, and no work:
``source`` publishes an empty ``nav_msgs/Odometry`` on ``odom`` at ``--rate`` from a steady-clock
timer (as the real-time simulator does); ``relay`` answers each odometry sample with a
``geometry_msgs/WrenchStamped`` of the same stamp on ``--output`` (as each controller does);
``joiner`` publishes a ``hexrotor_msgs/RotorCommand`` stamped s once ``force_cmd`` and
``torque_cmd`` of stamp s have both arrived (as the allocator does). Spun by the nodes' own
``node_main`` (EventsExecutor, ``spin_once`` loop).
"""
from __future__ import annotations

import argparse
import sys

from geometry_msgs.msg import WrenchStamped
from hexrotor_control.nodes.common import STREAM_QOS, node_main
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from hexrotor_msgs.msg import RotorCommand


def source(rate: float) -> Node:
    node = Node("bare_source")
    pub = node.create_publisher(Odometry, "odom", STREAM_QOS)
    msg = Odometry()
    tick = [0]
    period_ns = round(1e9 / rate)

    def publish() -> None:
        tick[0] += 1
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(tick[0] * period_ns, 1_000_000_000)
        pub.publish(msg)

    node.create_timer(1.0 / rate, publish, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return node


def relay(output: str) -> Node:
    node = Node(f"bare_relay_{output}")
    pub = node.create_publisher(WrenchStamped, output, STREAM_QOS)

    def answer(msg: Odometry) -> None:
        out = WrenchStamped()
        out.header = msg.header
        pub.publish(out)

    node.create_subscription(Odometry, "odom", answer, STREAM_QOS)
    return node


def joiner(rotors: int = 6) -> Node:
    node = Node("bare_joiner")
    pub = node.create_publisher(RotorCommand, "rotor_cmd", STREAM_QOS)
    latest: dict[str, tuple[int, int]] = {}

    def on_wrench(msg: WrenchStamped, topic: str) -> None:
        latest[topic] = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if latest.get("force_cmd") == latest.get("torque_cmd"):
            out = RotorCommand()
            out.header = msg.header
            out.values = [0.0] * rotors
            pub.publish(out)

    for topic in ("force_cmd", "torque_cmd"):
        node.create_subscription(WrenchStamped, topic, lambda m, t=topic: on_wrench(m, t), STREAM_QOS)
    return node


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("role", choices=("source", "relay", "joiner"))
    parser.add_argument("--rate", type=float, default=200.0, help="source: odometry rate, Hz (default 200)")
    parser.add_argument("--output", choices=("force_cmd", "torque_cmd"), default="force_cmd",
                        help="relay: the topic it answers on")
    args, ros_args = parser.parse_known_args()
    factory = {"source": lambda: source(args.rate), "relay": lambda: relay(args.output), "joiner": joiner}[args.role]
    return node_main(factory, [sys.argv[0], *ros_args])


if __name__ == "__main__":
    sys.exit(main())

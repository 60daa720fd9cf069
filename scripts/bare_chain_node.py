#!/usr/bin/env python3
"""One node of the bare rclpy chain that bench_chain_latency.py measures beside the project's.

The same topology, topics, message types, QoS and executor loop as the node set, and no work:
``source`` publishes an empty ``nav_msgs/Odometry`` on ``odom`` at ``--rate`` from a steady-clock
timer (as the real-time simulator does), or with ``--lockstep STEPS`` the next sample as soon as the
``rotor_cmd`` answering the last one arrives (as the lockstep simulator does; the first once
``--subscribers`` readers matched, a sample republished after 0.5 s unanswered), exiting after STEPS; ``relay`` answers each odometry sample with a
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


def lockstep_source(rate: float, steps: int, subscribers: int) -> Node:
    node = Node("bare_source")
    pub = node.create_publisher(Odometry, "odom", STREAM_QOS)
    msg = Odometry()
    period_ns = round(1e9 / rate)
    state = {"tick": 0, "sent": 0.0}
    steady = Clock(clock_type=ClockType.STEADY_TIME)

    def publish(tick: int) -> None:
        state["tick"], state["sent"] = tick, steady.now().nanoseconds * 1e-9
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(tick * period_ns, 1_000_000_000)
        pub.publish(msg)

    def on_answer(answer: RotorCommand) -> None:
        stamp = answer.header.stamp.sec * 1_000_000_000 + answer.header.stamp.nanosec
        if state["tick"] and stamp == state["tick"] * period_ns:
            if state["tick"] >= steps:
                node.context.try_shutdown()
                return
            publish(state["tick"] + 1)

    def watchdog() -> None:
        if not state["tick"]:
            if pub.get_subscription_count() >= subscribers:
                publish(1)
        elif steady.now().nanoseconds * 1e-9 - state["sent"] > 0.5:
            publish(state["tick"])  # the first samples may go out before the answer path matched

    node.create_subscription(RotorCommand, "rotor_cmd", on_answer, STREAM_QOS)
    node.create_timer(0.01, watchdog, clock=steady)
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
    parser.add_argument("--lockstep", type=int, metavar="STEPS", help="source: lockstep for STEPS samples, then exit")
    parser.add_argument("--subscribers", type=int, default=3, help="source, lockstep: odom readers to wait for (default 3)")
    parser.add_argument("--output", choices=("force_cmd", "torque_cmd"), default="force_cmd",
                        help="relay: the topic it answers on")
    args, ros_args = parser.parse_known_args()
    def make_source() -> Node:
        return source(args.rate) if args.lockstep is None else lockstep_source(args.rate, args.lockstep, args.subscribers)

    factory = {"source": make_source, "relay": lambda: relay(args.output), "joiner": joiner}[args.role]
    return node_main(factory, [sys.argv[0], *ros_args])


if __name__ == "__main__":
    sys.exit(main())

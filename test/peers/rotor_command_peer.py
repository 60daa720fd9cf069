"""A standalone process on one end of a RotorCommand exchange over DDS (used by system tests).

publish:   wait (bounded) for a subscriber, then publish the message given as JSON every 0.1 s
           until stopped or --timeout passes.
subscribe: print the first message received as JSON on stdout and exit 0; exit 1 on --timeout.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from hexrotor_msgs.msg import RotorCommand

QOS = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE,
                 durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


def to_dict(msg: RotorCommand) -> dict:
    return {
        "stamp": [msg.header.stamp.sec, msg.header.stamp.nanosec],
        "frame_id": msg.header.frame_id,
        "mode": msg.mode,
        "values": [float(v).hex() for v in msg.values],
    }


def from_dict(data: dict) -> RotorCommand:
    msg = RotorCommand()
    msg.header.stamp.sec, msg.header.stamp.nanosec = data["stamp"]
    msg.header.frame_id = data["frame_id"]
    msg.mode = data["mode"]
    msg.values = [float.fromhex(v) for v in data["values"]]
    return msg


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("role", choices=["publish", "subscribe"])
    parser.add_argument("--topic", default="/hexrotor/rotor_cmd")
    parser.add_argument("--message", help="JSON of the message to publish (publish role)")
    parser.add_argument("--timeout", type=float, default=20.0)
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node(f"rotor_command_{args.role}")
    deadline = time.monotonic() + args.timeout
    status = 1
    try:
        if args.role == "publish":
            pub = node.create_publisher(RotorCommand, args.topic, QOS)
            msg = from_dict(json.loads(args.message))
            while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            while time.monotonic() < deadline:
                pub.publish(msg)
                rclpy.spin_once(node, timeout_sec=0.1)
            status = 0
        else:
            received: list[RotorCommand] = []
            node.create_subscription(RotorCommand, args.topic, received.append, QOS)
            while not received and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            if received:
                print(json.dumps(to_dict(received[0])), flush=True)
                status = 0
            else:
                print("no RotorCommand received before the timeout", file=sys.stderr)
    except KeyboardInterrupt:
        status = 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())

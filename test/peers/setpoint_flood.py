"""A pose-setpoint flood, as its own process (test_system_safety).

``python3 setpoint_flood.py NAMESPACE RATE SECONDS X Y Z``: waits until both controllers have
subscribed to ``setpoint/pose``, then publishes a pose at (X, Y, Z) (level, current yaw; a
different 0.1 mm offset each time, so none is a repeat) at RATE Hz for SECONDS, pre-serialized.
Prints ``sent N in S s`` and exits 0; 1 when the controllers never matched.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from hexrotor_control.nodes.common import SETPOINT_QOS
from hexrotor_control.nodes.convert import pose_setpoint_to_msg
from rclpy.serialization import serialize_message


def main(namespace: str, rate: float, seconds: float, target: np.ndarray) -> int:
    rclpy.init()
    node = rclpy.create_node("setpoint_flood", namespace=namespace)
    poses = node.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
    deadline = time.monotonic() + 20.0
    while poses.get_subscription_count() < 2:
        if time.monotonic() > deadline:
            print("the controllers never matched", flush=True)
            return 1
        time.sleep(0.01)
    messages = [serialize_message(pose_setpoint_to_msg(target + np.array([1e-4 * (k % 10), 0.0, 0.0]), None))
                for k in range(10)]
    period, sent = 1.0 / rate, 0
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        poses.publish(messages[sent % len(messages)])
        sent += 1
        next_time = start + sent * period
        pause = next_time - time.monotonic()
        if pause > 0:
            time.sleep(pause)
    print(f"sent {sent} in {time.monotonic() - start:.2f} s", flush=True)
    poses.publish(serialize_message(pose_setpoint_to_msg(target, None)))  # the last one: exactly the target
    time.sleep(0.5)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    ns, hz, secs, x, y, z = sys.argv[1:7]
    raise SystemExit(main(ns, float(hz), float(secs), np.array([float(x), float(y), float(z)])))

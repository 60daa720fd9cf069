"""Publish one very large MultiDOFJointTrajectory, as its own process (test_system_safety).

``python3 big_trajectory.py NAMESPACE POINTS``: waits until both controllers have subscribed to
``setpoint/trajectory``, publishes one trajectory of POINTS identical points (frame ``odom``),
waits until every reader has acknowledged it (at most 30 s), prints ``sent <bytes> bytes`` and
exits 0; 1 when the controllers never matched or never acknowledged.
"""
from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import Transform, Twist
from hexrotor_control.nodes.common import SETPOINT_QOS
from rclpy.duration import Duration
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint


def main(namespace: str, points: int) -> int:
    rclpy.init()
    node = rclpy.create_node("big_trajectory", namespace=namespace)
    publisher = node.create_publisher(MultiDOFJointTrajectory, "setpoint/trajectory", SETPOINT_QOS)
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = "odom"
    msg.joint_names = ["base_link"]
    point = MultiDOFJointTrajectoryPoint()
    point.transforms, point.velocities, point.accelerations = [Transform()], [Twist()], [Twist()]
    msg.points = [point] * points
    data = serialize_message(msg)
    deadline = time.monotonic() + 20.0
    while publisher.get_subscription_count() < 2:
        if time.monotonic() > deadline:
            print("the controllers never matched", flush=True)
            return 1
        time.sleep(0.01)
    publisher.publish(data)
    acked = publisher.wait_for_all_acked(Duration(seconds=30))
    print(f"sent {len(data)} bytes" + ("" if acked else ", not acknowledged"), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0 if acked else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], int(sys.argv[2])))

"""A setpoint flood beside a lockstep odometry stream, as its own process (for
test_controller_envelope_nodes).

``python3 flood_publisher.py NAMESPACE POSE_RATE ODOM_RATE SAMPLES T0_NS``: waits until both
controllers have subscribed, then publishes ``setpoint/pose`` at POSE_RATE (each pose a new
position, pre-serialized) for as long as it takes to have SAMPLES odometry samples answered. Odometry
is paced like the lockstep simulator: sample k (stamp T0 + k / ODOM_RATE) goes out once sample k - 1
has its ``force_cmd`` and ``torque_cmd``, and not before k / ODOM_RATE (wall clock). A sample not
answered within 2 s is reported lost (exit status 1). Prints ``sent <poses> <samples> <seconds>
<worst answer latency, s>``.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from hexrotor_control.model.airframe import load_airframe
from hexrotor_control.model.geometry import level_attitude
from hexrotor_control.model.params import default_airframe_path
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.common import SETPOINT_QOS, STREAM_QOS
from hexrotor_control.nodes.convert import odom_to_msg, pose_setpoint_to_msg, stamp_ns
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message

LOST_AFTER = 2.0  # s


def main(namespace: str, pose_rate: float, odom_rate: float, samples: int, t0_ns: int) -> int:
    rclpy.init()
    node = rclpy.create_node("flood", namespace=namespace)
    poses = node.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
    odometry = node.create_publisher(Odometry, "odom", STREAM_QOS)
    answered: dict[str, set[int]] = {"force_cmd": set(), "torque_cmd": set()}
    for topic, stamps in answered.items():
        node.create_subscription(WrenchStamped, topic, lambda m, s=stamps: s.add(stamp_ns(m.header.stamp)),
                                 STREAM_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 20.0
    while (poses.get_subscription_count() < 2 or odometry.get_subscription_count() < 2
           or node.count_publishers("force_cmd") < 1 or node.count_publishers("torque_cmd") < 1):
        if time.monotonic() > deadline:
            print("the controllers never matched", flush=True)
            return 1
        executor.spin_once(timeout_sec=0.01)
    spin_until = time.monotonic() + 0.5  # discovery completes both ways
    while time.monotonic() < spin_until:
        executor.spin_once(timeout_sec=0.01)
    hover = VehicleState(position=np.array([0.0, 0.0, 1.0]),
                         attitude=level_attitude(0.0, load_airframe(default_airframe_path())))
    pose_bytes = [serialize_message(pose_setpoint_to_msg(np.array([1.0 + 1e-4 * (k % 1000), 0.0, 1.0]), None))
                  for k in range(1000)]
    sent_poses, sent, waiting, worst = 0, 0, None, 0.0
    start = time.monotonic()
    while True:
        now = time.monotonic()
        while sent_poses / pose_rate <= now - start:
            poses.publish(pose_bytes[sent_poses % 1000])
            sent_poses += 1
        if waiting is not None and all(waiting[0] in stamps for stamps in answered.values()):
            worst = max(worst, now - waiting[1])
            waiting = None
            if sent == samples:
                break
        if waiting is not None and now - waiting[1] > LOST_AFTER:
            print(f"lost odometry sample {sent} (no answer within {LOST_AFTER:g} s)", flush=True)
            return 1
        if waiting is None and sent / odom_rate <= now - start:
            sent += 1
            stamp = t0_ns + int(round(sent * 1e9 / odom_rate))
            odometry.publish(odom_to_msg(stamp, hover))
            waiting = (stamp, time.monotonic())
        executor.spin_once(timeout_sec=min(0.5 / pose_rate, 0.001))
    print(f"sent {sent_poses} {sent} {time.monotonic() - start:.3f} {worst:.4f}", flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])))

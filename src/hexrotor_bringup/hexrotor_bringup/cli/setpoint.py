"""`hexrotor setpoint`: publish one pose setpoint (the bare-mode `ros2 topic pub --once`).

On a real install the same is `ros2 topic pub --once /hexrotor/setpoint/pose
geometry_msgs/msg/PoseStamped "{pose: {position: {x: 1.0, y: -1.7, z: 5.0}}}"` — an all-zero
orientation (the default) means "level, current yaw". The setpoint topic is transient-local,
so a controller that starts later still receives it while this command runs.
"""
from __future__ import annotations

import argparse
import math
import time

from hexrotor_bringup.cli.ament import CliError


def register(subparsers: argparse._SubParsersAction) -> None:
    cmd = subparsers.add_parser("setpoint", help="publish a position/attitude setpoint (geometry_msgs/PoseStamped)",
                                description=__doc__.split("\n\n", 1)[1])
    cmd.add_argument("--ns", "--namespace", dest="namespace", default="/hexrotor", help="vehicle namespace")
    cmd.add_argument("--position", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                     help="desired position, m, world frame odom (ENU)")
    cmd.add_argument("--attitude", nargs=4, type=float, metavar=("QX", "QY", "QZ", "QW"),
                     help="desired attitude quaternion x y z w (body -> world); omit for level, current yaw")
    cmd.add_argument("--expect", type=int, default=2, metavar="N",
                     help="subscribers to wait for (default 2: both controllers)")
    cmd.add_argument("--wait", type=float, default=10.0, help="s to wait for them (default 10)")
    cmd.set_defaults(func=run_setpoint)


def run_setpoint(args: argparse.Namespace) -> int:
    values = [*args.position, *(args.attitude or [])]
    if not all(math.isfinite(v) for v in values):
        raise CliError("setpoint values must be finite numbers")
    if args.attitude and math.fsum(v * v for v in args.attitude) == 0.0:
        args.attitude = None
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from hexrotor_control.nodes.common import SETPOINT_QOS
    from hexrotor_control.nodes.convert import pose_setpoint_to_msg

    rclpy.init()
    node = rclpy.create_node("hexrotor_setpoint", namespace=args.namespace)
    try:
        publisher = node.create_publisher(PoseStamped, "setpoint/pose", SETPOINT_QOS)
        msg = pose_setpoint_to_msg(args.position, args.attitude, node.get_clock().now().nanoseconds)
        publisher.publish(msg)  # no --attitude: all-zero quaternion, "level, current yaw"
        deadline = time.monotonic() + args.wait
        while publisher.get_subscription_count() < args.expect and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        count = publisher.get_subscription_count()
        linger = time.monotonic() + 1.0  # let the reliable, transient-local sample be delivered
        while time.monotonic() < linger:
            rclpy.spin_once(node, timeout_sec=0.05)
        topic = node.resolve_topic_name("setpoint/pose")
        if count < args.expect:
            raise CliError(f"{count} subscriber(s) on {topic} after {args.wait:g} s, expected {args.expect}"
                           " (is the node set running? --expect sets how many)")
        print(f"published setpoint to {topic} ({count} subscriber(s))")
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()

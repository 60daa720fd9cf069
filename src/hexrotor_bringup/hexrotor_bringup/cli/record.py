"""`hexrotor record`: record a vehicle's topics to a rosbag2 bag (MCAP) that `ros2 bag info/play` read.

Without TOPIC arguments it records the vehicle's topics in the namespace (odom, rotor_cmd,
rotor_state, force_cmd, torque_cmd, allocation/status, applied_wrench, simulator/status,
setpoint/pose, setpoint/trajectory; subscribed at start, so nothing waits for discovery) and any
other topic that appears under the namespace. TOPIC arguments record just those (relative names
resolve in the namespace). The bag also stores what flew: every node's parameters
(parameters.yaml), the --airframe file (airframe.yaml), the git revision and this command line.
Ctrl-C or SIGTERM finishes the bag cleanly; after a kill -9 at most about the last second is
lost and `hexrotor bag repair DIR` completes the file. See docs/recording.md.
"""
from __future__ import annotations

import argparse
import math

from hexrotor_bringup.cli.ament import CliError


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, not {text!r}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    cmd = subparsers.add_parser("record", help="record the vehicle's topics to a rosbag2 MCAP bag ('ros2 bag record')",
                                description=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    cmd.add_argument("-o", "--output", metavar="DIR",
                     help="bag directory to create (default: rosbag2_YYYY_MM_DD-HH_MM_SS here); never overwritten")
    cmd.add_argument("--namespace", "--ns", dest="namespace", default="/hexrotor",
                     help="vehicle namespace (default /hexrotor)")
    cmd.add_argument("--airframe", metavar="NAME_OR_FILE",
                     help="the airframe flown (a name in config/airframes or a file): stored as airframe.yaml")
    cmd.add_argument("--duration", type=_positive_seconds, metavar="S", help="stop after S s of wall time")
    cmd.add_argument("--node-wait", type=_positive_seconds, default=None, metavar="S",
                     help="s to wait for the node set before fetching the parameters of the nodes present (default 15)")
    cmd.add_argument("--command-line", metavar="TEXT",
                     help="command line stored as the session's (default: this one; for tools that start the recorder)")
    cmd.add_argument("topics", nargs="*", metavar="TOPIC", help="record only these topics (relative: in the namespace)")
    cmd.set_defaults(func=run_record)


def run_record(args: argparse.Namespace) -> int:
    from hexrotor_bringup.recording.recorder import NODE_WAIT, RecordError, RecordOptions, run_recorder

    options = RecordOptions(out_dir=args.output, namespace=args.namespace, airframe=args.airframe,
                            duration=args.duration, topics=args.topics or None,
                            node_wait=args.node_wait or NODE_WAIT, command_line=args.command_line)
    try:
        return run_recorder(options)
    except (FileExistsError, FileNotFoundError, RecordError) as exc:
        raise CliError(str(exc)) from None

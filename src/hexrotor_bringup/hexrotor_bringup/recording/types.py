"""The message types a bag can hold, without rclpy: rosbags' ROS 2 Jazzy typestore plus hexrotor_msgs.

hexrotor_msgs are registered from the installed ``.msg`` files (``share/hexrotor_msgs/msg``, found
through the ament index; the source tree's ``src/hexrotor_msgs/msg`` when the workspace is not
sourced), so the bag's message definitions and RIHS01 type hashes are those of the interfaces the
nodes were built with.
"""
from __future__ import annotations

import functools
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

HEXROTOR_MSGS = "hexrotor_msgs"
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[3] / HEXROTOR_MSGS / "msg"


def hexrotor_msgs_dir() -> Path:
    """The directory of the installed hexrotor_msgs ``.msg`` files."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            installed = Path(get_package_share_directory(HEXROTOR_MSGS)) / "msg"
            if installed.is_dir():
                return installed
        except (PackageNotFoundError, OSError, ValueError):  # not installed / AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    if _SOURCE_MSG_DIR.is_dir():
        return _SOURCE_MSG_DIR
    raise FileNotFoundError(f"no {HEXROTOR_MSGS} message files: not in the ament index (source ros2_ws/activate)"
                            f" nor at {_SOURCE_MSG_DIR}")


@functools.lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The Jazzy standard types plus every hexrotor_msgs message (built once per process)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(hexrotor_msgs_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{HEXROTOR_MSGS}/msg/{path.stem}"))
    store.register(types)
    return store


def is_known(msgtype: str) -> bool:
    """Whether ``msgtype`` (``pkg/msg/Type``) has a definition in the typestore."""
    return msgtype in typestore().fielddefs


def message_definition(msgtype: str) -> str:
    """The full ``ros2msg`` definition rosbag2 stores as the MCAP schema: the type's own fields, then
    each dependency after a ``=====``/``MSG: pkg/Type`` separator."""
    if not is_known(msgtype):
        raise KeyError(f"unknown message type {msgtype!r} (not a Jazzy standard type nor in {HEXROTOR_MSGS})")
    return typestore().generate_msgdef(msgtype, ros_version=2)[0]


def type_hash(msgtype: str) -> str:
    """The type's RIHS01 hash (``RIHS01_<sha256>``), as rosidl computes it."""
    if not is_known(msgtype):
        raise KeyError(f"unknown message type {msgtype!r} (not a Jazzy standard type nor in {HEXROTOR_MSGS})")
    return typestore().hash_rihs01(msgtype)

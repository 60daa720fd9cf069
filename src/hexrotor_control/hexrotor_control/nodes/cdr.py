"""The fields of a serialized ``nav_msgs/Odometry`` or ``geometry_msgs/WrenchStamped`` read
straight from its CDR bytes.

rclpy's deserialization builds the whole Python message (for odometry two 36-element covariance
arrays and a dozen nested objects, ~55 us; a wrench ~23 us); the nodes need a few numbers and the
frame ids, several times per control period. :func:`read_odometry`, :func:`read_wrench_stamped`
(and :func:`read_header_stamp`, of any message that starts with a header) read them with ``struct`` from classic CDR (XCDR1, either byte order: what rmw_fastrtps writes);
any other encoding returns None and the caller deserializes. A malformed buffer raises
:class:`ValueError`. Layout (after the 4-byte encapsulation header, alignment counted from its
end): header (stamp: int32 sec, uint32 nanosec; frame_id: uint32 length incl. NUL + bytes); then
for odometry child_frame_id, pose (position 3 x float64 at an 8-byte boundary, orientation 4,
covariance 36), twist (linear 3, angular 3, covariance 36); for a wrench force 3, torque 3.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

CDR_BE, CDR_LE = 0x00, 0x01  # representation identifiers of classic CDR (the second byte; the first is 0)
_DOUBLES_AFTER_FRAMES = 3 + 4 + 36 + 3 + 3 + 36


class OdometryFields(NamedTuple):
    stamp_ns: int
    frame_id: str
    child_frame_id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]  # x, y, z, w
    linear: tuple[float, float, float]  # twist, child frame
    angular: tuple[float, float, float]


class WrenchFields(NamedTuple):
    stamp_ns: int
    frame_id: str
    force: tuple[float, float, float]
    torque: tuple[float, float, float]


def read_odometry(raw: bytes) -> OdometryFields | None:
    """The fields of a serialized Odometry; None if it is not classic CDR; ValueError if malformed."""
    header = _header(raw, "odometry")
    if header is None:
        return None
    body, order, stamp, frame_id, at = header
    child_frame_id, at = _string(body, (at + 3) & ~3, order)
    at = (at + 7) & ~7
    if at + 8 * _DOUBLES_AFTER_FRAMES > len(body):
        raise ValueError("odometry: truncated message")
    pose = struct.unpack_from(order + "7d", body, at)
    twist = struct.unpack_from(order + "6d", body, at + 8 * (7 + 36))
    return OdometryFields(stamp, frame_id, child_frame_id, pose[:3], pose[3:7], twist[:3], twist[3:])


def read_wrench_stamped(raw: bytes) -> WrenchFields | None:
    """The fields of a serialized WrenchStamped; None if it is not classic CDR; ValueError if malformed."""
    header = _header(raw, "wrench")
    if header is None:
        return None
    body, order, stamp, frame_id, at = header
    at = (at + 7) & ~7
    if at + 8 * 6 > len(body):
        raise ValueError("wrench: truncated message")
    values = struct.unpack_from(order + "6d", body, at)
    return WrenchFields(stamp, frame_id, values[:3], values[3:])


def read_header_stamp(raw: bytes, what: str = "message") -> int | None:
    """The header stamp (ns) of any serialized stamped message; None if not classic CDR; ValueError if malformed."""
    header = _header(raw, what)
    return None if header is None else header[2]


def _header(raw: bytes, what: str) -> tuple[memoryview, str, int, str, int] | None:
    """(body, byte order, stamp ns, frame id, end) of a std_msgs/Header at the start; None if not classic CDR."""
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in (CDR_BE, CDR_LE):
        return None
    order = "<" if raw[1] == CDR_LE else ">"
    body = memoryview(raw)[4:]
    if len(body) < 12:
        raise ValueError(f"{what}: truncated message")
    sec, nanosec = struct.unpack_from(order + "iI", body, 0)
    frame_id, at = _string(body, 8, order, what)
    return body, order, sec * 1_000_000_000 + nanosec, frame_id, at


def _string(body: memoryview, at: int, order: str, what: str = "odometry") -> tuple[str, int]:
    """A CDR string at ``at`` (uint32 length including the NUL, then the bytes); (text, end)."""
    if at + 4 > len(body):
        raise ValueError(f"{what}: truncated message")
    (length,) = struct.unpack_from(order + "I", body, at)
    end = at + 4 + length
    if length == 0 or end > len(body) or body[end - 1] != 0:
        raise ValueError(f"{what}: malformed string")
    return bytes(body[at + 4:end - 1]).decode("utf-8"), end

"""nodes.cdr reads a serialized Odometry / WrenchStamped as rclpy deserializes it; the *_from_raw
conversions check as the *_from_msg ones."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from hexrotor_control.model.state import VehicleState
from hexrotor_control.nodes.cdr import read_header_stamp, read_odometry, read_wrench_stamped
from hexrotor_control.nodes.convert import (
    InvalidMessage,
    odom_from_msg,
    odom_from_raw,
    odom_to_msg,
    wrench_from_raw,
    wrench_to_msg,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from rclpy.serialization import serialize_message

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
frames = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=12)


@settings(max_examples=300, deadline=None)
@given(sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 999_999_999), frame=frames, child=frames,
       values=st.lists(finite, min_size=13, max_size=13), covariance=st.lists(finite, min_size=36, max_size=36))
def test_read_odometry_equals_rclpys_deserialization(sec, nanosec, frame, child, values, covariance) -> None:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, msg.child_frame_id = sec, nanosec, frame, child
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values[:7]
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = values[7:]
    msg.pose.covariance = covariance
    msg.twist.covariance = covariance[::-1]
    fields = read_odometry(serialize_message(msg))
    assert fields is not None
    assert fields.stamp_ns == sec * 1_000_000_000 + nanosec
    assert (fields.frame_id, fields.child_frame_id) == (frame, child)
    assert list(fields.position + fields.orientation + fields.linear + fields.angular) == values


@settings(max_examples=200, deadline=None)
@given(sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 999_999_999), frame=frames,
       names=st.lists(frames, max_size=6), values=st.lists(finite, max_size=6))
def test_read_header_stamp_of_any_stamped_message(sec, nanosec, frame, names, values) -> None:
    msg = JointState(name=names, position=values, velocity=values[::-1])
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    raw = serialize_message(msg)
    assert read_header_stamp(raw) == sec * 1_000_000_000 + nanosec
    assert read_header_stamp(b"\x00\x20" + raw[2:]) is None  # not classic CDR: left to rclpy
    with pytest.raises(ValueError, match="truncated"):
        read_header_stamp(raw[:10], "rotor_state")


def test_big_endian_cdr_is_read_and_other_encodings_are_left_to_rclpy() -> None:
    msg = odom_to_msg(1_500_000_000, VehicleState(position=np.array([1.0, 2.0, 3.0])))
    little = serialize_message(msg)
    assert little[:2] == b"\x00\x01"
    body = bytearray(little[4:])  # swap every field of the same layout to big endian
    big = read_odometry(little)
    struct.pack_into(">iI", body, 0, 1, 500_000_000)
    for at in (8, (8 + 4 + len(b"odom\x00") + 3) & ~3):  # the two string lengths
        (length,) = struct.unpack_from("<I", little, 4 + at)
        struct.pack_into(">I", body, at, length)
    start = len(body) - 8 * (7 + 36 + 6 + 36)
    count = (len(body) - start) // 8
    struct.pack_into(f">{count}d", body, start, *struct.unpack_from(f"<{count}d", little, 4 + start))
    assert read_odometry(b"\x00\x00\x00\x00" + bytes(body)) == big
    assert read_odometry(b"\x00\x07\x00\x00" + bytes(body)) is None  # XCDR2: not read here


@pytest.mark.parametrize("cut", [3, 10, 30, 100, 600])
def test_a_truncated_odometry_is_refused_with_a_reason(cut: int) -> None:
    raw = serialize_message(odom_to_msg(1, VehicleState()))
    with pytest.raises(InvalidMessage, match="truncated|malformed|deserialized"):
        odom_from_raw(raw[:cut])


def test_odom_from_raw_equals_odom_from_msg_and_checks_the_same() -> None:
    state = VehicleState(position=np.array([1.0, -2.0, 3.0]), velocity=np.array([0.3, 0.2, -0.1]),
                         attitude=np.array([0.1, -0.2, 0.3, 0.9]) / np.linalg.norm([0.1, -0.2, 0.3, 0.9]),
                         angular_velocity=np.array([0.5, -0.4, 0.3]))
    msg = odom_to_msg(2_000_000_005, state)
    stamp, parsed = odom_from_raw(serialize_message(msg))
    stamp_msg, parsed_msg = odom_from_msg(msg)
    assert stamp == stamp_msg == 2_000_000_005
    for name in ("position", "velocity", "attitude", "angular_velocity"):
        np.testing.assert_array_equal(getattr(parsed, name), getattr(parsed_msg, name))
    msg.header.frame_id = "map"
    with pytest.raises(InvalidMessage, match="frame 'map'"):
        odom_from_raw(serialize_message(msg))
    msg.header.frame_id = ""
    msg.pose.pose.orientation.w = float("nan")
    with pytest.raises(InvalidMessage, match="NaN"):
        odom_from_raw(serialize_message(msg))


@settings(max_examples=200, deadline=None)
@given(sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 999_999_999), frame=frames,
       values=st.lists(finite, min_size=6, max_size=6))
def test_read_wrench_stamped_equals_rclpys_deserialization(sec, nanosec, frame, values) -> None:
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = values
    fields = read_wrench_stamped(serialize_message(msg))
    assert fields is not None and fields.stamp_ns == sec * 1_000_000_000 + nanosec and fields.frame_id == frame
    assert list(fields.force + fields.torque) == values


def test_wrench_from_raw_checks_as_wrench_from_msg() -> None:
    msg = wrench_to_msg(5, "odom", np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3]))
    stamp, force, torque = wrench_from_raw(serialize_message(msg), "force_cmd", "odom")
    assert stamp == 5 and force.tolist() == [1.0, 2.0, 3.0] and torque.tolist() == [0.1, 0.2, 0.3]
    with pytest.raises(InvalidMessage, match="frame 'odom'"):
        wrench_from_raw(serialize_message(msg), "torque_cmd", "base_link")
    msg.wrench.force.x = float("inf")
    with pytest.raises(InvalidMessage, match="NaN or Inf"):
        wrench_from_raw(serialize_message(msg), "force_cmd", "odom")
    with pytest.raises(InvalidMessage, match="truncated|malformed|deserialized"):
        wrench_from_raw(serialize_message(msg)[:30], "force_cmd", "odom")

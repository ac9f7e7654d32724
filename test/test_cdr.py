"""The shared CDR codec (liepc_guidance.cdr) against rclpy's own serializer."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liepc_guidance import cdr

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

serialize_message = rclpy_serialization.serialize_message
deserialize_message = rclpy_serialization.deserialize_message

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
# ROS strings are C strings: no NUL inside
frames = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)),
                 max_size=12)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 999_999_999))


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or struct.pack("<d", a) == struct.pack("<d", b)


def _odometry(stamp, frame, child, values, cov) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id, msg.child_frame_id = frame, child
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    (p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z) = values
    msg.pose.covariance = [cov] * 36
    msg.twist.covariance = [-cov] * 36
    return msg


@settings(max_examples=200, deadline=None)
@given(stamps, frames, frames, st.lists(floats, min_size=13, max_size=13), floats)
def test_odometry_decoder_matches_rclpy(stamp, frame, child, values, cov):
    raw = serialize_message(_odometry(stamp, frame, child, values, cov))
    ns, got_frame, got_child, got = cdr.decode_odometry(raw)
    assert ns == stamp[0] * 1_000_000_000 + stamp[1]
    assert (got_frame, got_child) == (frame, child)
    assert all(_same(a, b) for a, b in zip(got, values, strict=True))
    # The control path's decoder: the same, without the child frame.
    pose_ns, pose_frame, pose_values = cdr.decode_odometry_pose(raw)
    assert (pose_ns, pose_frame) == (ns, frame)
    assert all(_same(a, b) for a, b in zip(pose_values, values, strict=True))


def _odometry_values(msg: Odometry) -> tuple[float, ...]:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return (p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z)


# rclpy leaves alignment padding uninitialised, so the encoders are checked by what rclpy
# reads back (every field) and by the length, not byte for byte.
@settings(max_examples=200, deadline=None)
@given(stamps, frames, frames, st.lists(floats, min_size=13, max_size=13))
def test_odometry_encoder_is_read_back_by_rclpy(stamp, frame, child, values):
    ns = stamp[0] * 1_000_000_000 + stamp[1]
    raw = cdr.OdometryEncoder(frame, child).encode(ns, tuple(values[:7]), tuple(values[7:]))
    assert len(raw) == len(serialize_message(_odometry(stamp, frame, child, values, 0.0)))
    back = deserialize_message(raw, Odometry)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == stamp
    assert (back.header.frame_id, back.child_frame_id) == (frame, child)
    assert all(_same(a, b) for a, b in zip(_odometry_values(back), values, strict=True))
    assert list(back.pose.covariance) == [0.0] * 36 == list(back.twist.covariance)


@settings(max_examples=200, deadline=None)
@given(stamps, frames, floats, floats, floats)
def test_vector3_stamped_codec_matches_rclpy(stamp, frame, x, y, z):
    msg = Vector3Stamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    msg.vector.x, msg.vector.y, msg.vector.z = x, y, z
    ns = stamp[0] * 1_000_000_000 + stamp[1]
    raw = cdr.Vector3StampedEncoder(frame).encode(ns, x, y, z)
    assert len(raw) == len(serialize_message(msg))
    back = deserialize_message(raw, Vector3Stamped)
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == (
        *stamp, frame)
    assert all(_same(a, b) for a, b in zip((back.vector.x, back.vector.y, back.vector.z),
                                           (x, y, z), strict=True))
    got_ns, got_frame, got = cdr.decode_vector3_stamped(serialize_message(msg))
    assert (got_ns, got_frame) == (ns, frame)
    assert all(_same(a, b) for a, b in zip(got, (x, y, z), strict=True))


@settings(max_examples=100, deadline=None)
@given(stamps)
def test_the_clock_encoder_matches_rclpy(stamp):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = stamp
    raw = cdr.encode_clock(stamp[0] * 1_000_000_000 + stamp[1])
    assert raw == serialize_message(msg)
    back = deserialize_message(raw, Clock)
    assert (back.clock.sec, back.clock.nanosec) == stamp


def test_big_endian_odometry_is_decoded():
    values = tuple(float(i) + 0.5 for i in range(13))
    le = cdr.OdometryEncoder("map", "base_link").encode(3_000_000_007, values[:7], values[7:])
    # the same message in big-endian CDR: swap every field by hand
    be = bytearray(le)
    be[1] = 0
    be[4:12] = struct.pack(">iI", 3, 7)
    for start in (12, 20):
        size = struct.unpack_from("<I", le, start)[0]
        be[start:start + 4] = struct.pack(">I", size)
    first = 4 + 32   # body: stamp 8, "map" 4+4 ends at 16, "base_link" 4+10 at 30, 8-aligned
    for i in range(85):
        be[first + 8 * i:first + 8 * i + 8] = le[first + 8 * i:first + 8 * i + 8][::-1]
    assert cdr.decode_odometry(bytes(be)) == (3_000_000_007, "map", "base_link", values)


@pytest.mark.parametrize("raw", [b"", b"\x00\x01\x00\x00", b"\x01\x01\x00\x00" + bytes(200),
                                 b"\x00\x01\x00\x00" + bytes(8) + b"\xff\xff\x00\x00" + bytes(40)])
def test_garbage_is_a_cdr_error(raw):
    with pytest.raises(cdr.CdrError):
        cdr.decode_odometry(raw)
    with pytest.raises(cdr.CdrError):
        cdr.decode_odometry_pose(raw)
    with pytest.raises(cdr.CdrError):
        cdr.decode_vector3_stamped(raw)


def test_truncated_odometry_is_a_cdr_error():
    raw = cdr.OdometryEncoder("map", "base_link").encode(1, (0.0,) * 7, (0.0,) * 6)
    with pytest.raises(cdr.CdrError, match="truncated"):
        cdr.decode_odometry(raw[:-1])
    with pytest.raises(cdr.CdrError, match="truncated"):
        cdr.decode_odometry_pose(raw[:-1])

"""Fixed-layout CDR codec of the control-path messages (ROS-free, stdlib only).

One home for the byte layout of ``nav_msgs/msg/Odometry``,
``geometry_msgs/msg/Vector3Stamped`` and ``rosgraph_msgs/msg/Clock`` as the rmw serializes
them (XCDR1 plain CDR with its 4-byte encapsulation header): the bag reader decodes
recorded messages with it, the guidance node decodes ``odom`` and encodes ``cmd`` with it
(``raw=True`` subscriptions, bytes given to ``publish``), the plant node does the reverse
(and encodes ``/clock``). A test checks every function against rclpy's
``serialize_message``/``deserialize_message`` for random messages.

Why: a full Odometry as Python objects (``deserialize_message``, then attribute access, 85
float fields of which we use 13) costs tens of microseconds per message in rclpy; reading the
stamp, the two frame ids and 13 doubles with ``struct`` costs about 2 us.

Layout (offsets after the encapsulation header, alignment relative to it): header.stamp
(int32 sec, uint32 nanosec), header.frame_id (uint32 length incl. NUL, bytes), for Odometry
child_frame_id (4-aligned), then float64 fields 8-aligned: Odometry pose position xyz,
orientation xyzw, 36 covariance, twist linear xyz, angular xyz, 36 covariance;
Vector3Stamped x y z. Clock: the stamp alone (int32 sec, uint32 nanosec).
"""

from __future__ import annotations

import struct

NS_PER_S = 1_000_000_000
ODOMETRY_FLOATS = 13
"""Floats :func:`decode_odometry` returns: position 3, orientation 4, linear 3, angular 3."""
ODOM_TWIST_OFFSET = 7 * 8 + 36 * 8
"""Bytes from the first pose float to the first twist float (pose + pose covariance)."""
_ODOM_FLOATS_SIZE = (7 + 36 + 6 + 36) * 8   # pose, covariance, twist, covariance

_HEADER = {1: b"\x00\x01\x00\x00", 0: b"\x00\x00\x00\x00"}   # CDR_LE, CDR_BE
_ORDER = {1: "<", 0: ">"}
_U32 = {e: struct.Struct(o + "I") for e, o in _ORDER.items()}
_STAMP = {e: struct.Struct(o + "iI") for e, o in _ORDER.items()}
_POSE = {e: struct.Struct(o + "7d") for e, o in _ORDER.items()}
_TWIST = {e: struct.Struct(o + "6d") for e, o in _ORDER.items()}
_VEC3 = {e: struct.Struct(o + "3d") for e, o in _ORDER.items()}
_ZERO_COVARIANCE = bytes(36 * 8)


class CdrError(ValueError):
    """The bytes are not a CDR message of the expected type (truncated, bad header...)."""


def endianness(data: bytes | memoryview) -> int:
    """1 for little-endian CDR, 0 for big-endian; raises :class:`CdrError` otherwise."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise CdrError("not a CDR-encapsulated message")
    return data[1]


def string_end(data: bytes | memoryview, offset: int, little: int = 1) -> int:
    """Offset just after a CDR string at body ``offset`` (4-aligned length, then bytes)."""
    offset = (offset + 3) & ~3
    if 8 + offset > len(data):
        raise CdrError(f"truncated before the string at byte {offset}")
    end = offset + 4 + _U32[little].unpack_from(data, 4 + offset)[0]
    if 4 + end > len(data):
        raise CdrError(f"string at byte {offset} runs past the {len(data)}-byte message")
    return end


def _string(data, offset: int, end: int) -> str:
    # the length counts the terminating NUL
    return bytes(data[4 + offset + 4:4 + end - 1]).decode("utf-8", errors="replace")


def stamp_ns(data: bytes | memoryview, little: int = 1) -> int:
    """header.stamp of a stamped message, integer ns."""
    sec, nsec = _STAMP[little].unpack_from(data, 4)
    return sec * NS_PER_S + nsec


def decode_odometry(data: bytes | memoryview) -> tuple[int, str, str, tuple[float, ...]]:
    """(stamp ns, frame_id, child_frame_id, 13 floats) of a serialized Odometry.

    The floats are position xyz, orientation xyzw, twist linear xyz, twist angular xyz.
    Raises :class:`CdrError` for bytes that are not such a message.
    """
    e = endianness(data)
    frame_end = string_end(data, 8, e)
    child_end = string_end(data, frame_end, e)
    first = 4 + ((child_end + 7) & ~7)
    if first + _ODOM_FLOATS_SIZE > len(data):
        raise CdrError(f"Odometry truncated at {len(data)} bytes")
    return (stamp_ns(data, e), _string(data, 8, frame_end),
            _string(data, (frame_end + 3) & ~3, child_end),
            _POSE[e].unpack_from(data, first)
            + _TWIST[e].unpack_from(data, first + ODOM_TWIST_OFFSET))


def decode_odometry_pose(data: bytes | memoryview) -> tuple[int, str, tuple[float, ...]]:
    """(stamp ns, frame_id, 13 floats) of a serialized Odometry.

    :func:`decode_odometry` without the child frame's text (the control path does not read
    it; checked the same).
    """
    e = endianness(data)
    frame_end = string_end(data, 8, e)
    first = 4 + ((string_end(data, frame_end, e) + 7) & ~7)
    if first + _ODOM_FLOATS_SIZE > len(data):
        raise CdrError(f"Odometry truncated at {len(data)} bytes")
    return (stamp_ns(data, e), _string(data, 8, frame_end),
            _POSE[e].unpack_from(data, first)
            + _TWIST[e].unpack_from(data, first + ODOM_TWIST_OFFSET))


def decode_vector3_stamped(data: bytes | memoryview) -> tuple[int, str, tuple[float, ...]]:
    """(stamp ns, frame_id, (x, y, z)) of a serialized Vector3Stamped."""
    e = endianness(data)
    frame_end = string_end(data, 8, e)
    first = 4 + ((frame_end + 7) & ~7)
    if first + 24 > len(data):
        raise CdrError(f"Vector3Stamped truncated at {len(data)} bytes")
    return stamp_ns(data, e), _string(data, 8, frame_end), _VEC3[e].unpack_from(data, first)


def _string_bytes(text: str, offset: int) -> tuple[bytes, int]:
    """A CDR string written at body ``offset`` (padding first), and the offset after it."""
    raw = text.encode("utf-8") + b"\x00"
    pad = -offset % 4
    out = bytes(pad) + struct.pack("<I", len(raw)) + raw
    return out, offset + len(out)


class Vector3StampedEncoder:
    """Serializes Vector3Stamped messages of one frame_id (little-endian CDR)."""

    def __init__(self, frame_id: str) -> None:
        frame, end = _string_bytes(frame_id, 8)
        self._frame = frame + bytes(-end % 8)

    def encode(self, stamp: int, x: float, y: float, z: float) -> bytes:
        """The bytes of a message stamped ``stamp`` ns holding (x, y, z)."""
        sec, nsec = divmod(int(stamp), NS_PER_S)
        return b"".join((_HEADER[1], _STAMP[1].pack(sec, nsec), self._frame,
                         _VEC3[1].pack(x, y, z)))


class OdometryEncoder:
    """Serializes Odometry messages of fixed frame ids, zero covariances, (LE CDR)."""

    def __init__(self, frame_id: str, child_frame_id: str) -> None:
        frame, end = _string_bytes(frame_id, 8)
        child, end = _string_bytes(child_frame_id, end)
        self._frames = frame + child + bytes(-end % 8)

    def encode(self, stamp: int, pose: tuple[float, ...], twist: tuple[float, ...]) -> bytes:
        """Message bytes; ``pose``: position, orientation xyzw; ``twist``: linear, angular."""
        sec, nsec = divmod(int(stamp), NS_PER_S)
        return b"".join((_HEADER[1], _STAMP[1].pack(sec, nsec), self._frames,
                         _POSE[1].pack(*pose), _ZERO_COVARIANCE, _TWIST[1].pack(*twist),
                         _ZERO_COVARIANCE))


def encode_clock(stamp: int) -> bytes:
    """The bytes of a rosgraph_msgs/Clock at ``stamp`` ns (the plant's ``/clock``)."""
    sec, nsec = divmod(int(stamp), NS_PER_S)
    return _HEADER[1] + _STAMP[1].pack(sec, nsec)

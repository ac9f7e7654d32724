"""Conversions between ROS messages and the core's types (message level, no nodes).

Conventions (docs/NODES.md): ``odom`` is in frame ``map`` (ENU, REP-103) with child
``base_link`` (FLU). The orientation is roll = bank with the ROS sign (positive = right wing
down, a clockwise turn; the negative of the paper's phi), pitch = -gamma (nose up is a
negative pitch about the left-pointing y axis), yaw = psi. The twist is in ``base_link``.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry, Path

from liepc_guidance.core.events import Event
from liepc_guidance.core.mission import mission_id as mission_id  # re-exported for the CLIs
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.types import AircraftState, velocity_angles

NS_PER_S = 1_000_000_000


class OdometryError(ValueError):
    """An odometry message cannot be used; ``reason`` is a short counter key."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


# -- time --------------------------------------------------------------------------------------
def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def set_stamp(stamp, ns: int) -> None:
    """Write integer nanoseconds into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), NS_PER_S)


# -- quaternions -------------------------------------------------------------------------------
def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float,
                                                                          float]:
    """(x, y, z, w) of the intrinsic Z-Y-X rotation yaw, pitch, roll (rad)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def euler_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad of a unit quaternion (Z-Y-X convention)."""
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """3x3 matrix taking body (FLU) vectors into the map (ENU) frame."""
    return np.array(rotation_rows(roll, pitch, yaw))


def rotation_rows(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """The rows of :func:`rotation_matrix` as plain floats (the odometry path's)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


# -- odometry ----------------------------------------------------------------------------------
def odometry_fields(state: np.ndarray, bank_paper: float, ground_velocity: np.ndarray
                    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(pose, twist) floats of the kinematic plant state as the Odometry carries them.

    ``state`` = [x, y, z, psi, gamma] (m, rad), ``bank_paper`` in the paper's sign,
    ``ground_velocity`` (vx, vy, vz) in the map frame, m/s. The attitude is
    (-bank, -gamma, psi): the kinematic model has no sideslip or angle of attack.
    """
    return odometry_pose_fields(state[:3], (-bank_paper, -float(state[4]), float(state[3])),
                                ground_velocity)


def odometry_pose_fields(position: np.ndarray, attitude: tuple[float, float, float],
                         ground_velocity: np.ndarray
                         ) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(pose, twist) floats of position, attitude and earth-relative velocity.

    ``attitude`` = (roll, pitch, yaw) of base_link (FLU) in map (ENU), rad. ``pose`` =
    position xyz + orientation xyzw; ``twist`` = the velocity (map frame, m/s) rotated into
    base_link, as REP-103 wants, + angular xyz (zero). The order of
    :class:`liepc_guidance.cdr.OdometryEncoder`.
    """
    roll, pitch, yaw = attitude
    roll, pitch, yaw = float(roll), float(pitch), float(yaw)
    # R^T v in plain floats (the plant's loop: 3x3 arrays cost more to build than to use;
    # no generators either: ~1 us of the plant node's step).
    r0, r1, r2 = rotation_rows(roll, pitch, yaw)
    vx, vy, vz = float(ground_velocity[0]), float(ground_velocity[1]), float(ground_velocity[2])
    pose = (float(position[0]), float(position[1]), float(position[2]),
            *quaternion_from_euler(roll, pitch, yaw))
    return pose, (r0[0] * vx + r1[0] * vy + r2[0] * vz, r0[1] * vx + r1[1] * vy + r2[1] * vz,
                  r0[2] * vx + r1[2] * vy + r2[2] * vz, 0.0, 0.0, 0.0)


def fill_odometry(msg: Odometry, stamp_ns: int, state: np.ndarray, bank_paper: float,
                  ground_velocity: np.ndarray) -> None:
    """Write the kinematic plant state into a preallocated Odometry (frames set by the caller).

    Arguments as :func:`odometry_fields`.
    """
    fill_odometry_pose(msg, stamp_ns, state[:3], (-bank_paper, -float(state[4]),
                                                  float(state[3])), ground_velocity)


def fill_odometry_pose(msg: Odometry, stamp_ns: int, position: np.ndarray,
                       attitude: tuple[float, float, float],
                       ground_velocity: np.ndarray) -> None:
    """Write position, attitude and earth-relative velocity into a preallocated Odometry.

    Arguments as :func:`odometry_pose_fields`; the angular twist is left as it is.
    """
    set_stamp(msg.header.stamp, stamp_ns)
    pose, twist = odometry_pose_fields(position, attitude, ground_velocity)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = pose
    lin = msg.twist.twist.linear
    lin.x, lin.y, lin.z = twist[:3]


def odometry_to_state(msg: Odometry, frame_id: str = "map",
                      angles_from_velocity: bool = False) -> AircraftState:
    """Validated AircraftState of an Odometry message; raises :class:`OdometryError`.

    As :func:`state_from_odometry`, from the message's fields.
    """
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    v = msg.twist.twist.linear
    return state_from_odometry(msg.header.frame_id,
                               (p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z), frame_id,
                               angles_from_velocity)


def state_from_odometry(frame: str, values: tuple[float, ...], frame_id: str = "map",
                        angles_from_velocity: bool = False) -> AircraftState:
    """Validated AircraftState of decoded Odometry fields; raises :class:`OdometryError`.

    ``values`` starts with position xyz, orientation xyzw, body linear velocity xyz (the
    order of :func:`liepc_guidance.cdr.decode_odometry`; further values are ignored).
    Checked: frame, finite position/orientation/velocity, non-zero quaternion norm.
    psi and gamma are yaw and -pitch of the pose, or with ``angles_from_velocity`` the
    course and flight-path angle of the twist's earth-relative velocity (when it is not
    near zero; :func:`liepc_guidance.core.types.velocity_angles`). The measured bank is
    -roll of the pose (the paper's sign; ``AircraftState.bank``).
    """
    if frame != frame_id:
        raise OdometryError("wrong_frame", f"frame_id {frame!r}, expected {frame_id!r}")
    px, py, pz, qx, qy, qz, qw, vx, vy, vz = values[:10]
    if not all(map(math.isfinite, values[:10])):
        raise OdometryError("not_finite", "NaN or infinite field")
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if norm < 1e-6:
        raise OdometryError("bad_quaternion", f"quaternion norm {norm:.3g}")
    roll, pitch, yaw = euler_from_quaternion(qx / norm, qy / norm, qz / norm, qw / norm)
    # Plain floats: a 3x3 numpy product and its arrays cost more than the sums.
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = rotation_rows(roll, pitch, yaw)
    velocity = [a0 * vx + a1 * vy + a2 * vz, b0 * vx + b1 * vy + b2 * vz,
                c0 * vx + c1 * vy + c2 * vz]
    angles = velocity_angles(*velocity) if angles_from_velocity else None
    psi, gamma = (yaw, -pitch) if angles is None else angles
    return AircraftState.of_floats([px, py, pz, psi, gamma], velocity, -roll)


# -- missions ----------------------------------------------------------------------------------
def string_from_cdr(raw: bytes) -> bytes:
    """The payload bytes of a serialized std_msgs/String, not decoded (may be non-UTF-8).

    Raises ValueError when the buffer is not a CDR-encoded string.
    """
    if len(raw) < 8 or raw[0] != 0 or raw[1] not in (0, 1):
        raise ValueError("not a CDR-encapsulated message")
    size = int.from_bytes(raw[4:8], "little" if raw[1] == 1 else "big")
    if size < 1 or 8 + size > len(raw):
        raise ValueError(f"string length {size} does not fit the {len(raw)}-byte message")
    return raw[8:8 + size - 1]


def path_to_document(path: Path, frame_id: str = "map") -> bytes:
    """A waypoint-only mission document (YAML bytes) from a nav_msgs/Path.

    Raises ValueError for a wrong frame, an empty path or non-finite positions.
    """
    if path.header.frame_id != frame_id:
        raise ValueError(f"path frame_id {path.header.frame_id!r}, expected {frame_id!r}")
    if not path.poses:
        raise ValueError("path has no poses")
    points = [[float(ps.pose.position.x), float(ps.pose.position.y), float(ps.pose.position.z)]
              for ps in path.poses]
    if not all(math.isfinite(c) for p in points for c in p):
        raise ValueError("path has a NaN or infinite position")
    doc = {"name": "path", "legs": [{"type": "waypoints", "waypoints": points}]}
    return yaml.safe_dump(doc, sort_keys=False).encode("utf-8")


# -- status ------------------------------------------------------------------------------------
_STATUS_KEYS = ("mission_id", "state", "reason", "leg", "waypoint", "legs_completed",
                "waypoints_completed", "name", "event", "warning", "stamp_ns")


def status_to_msg(status: MissionStatus) -> DiagnosticStatus:
    """The ``mission/status`` message (name ``mission``, fields as key-values)."""
    values = {k: str(getattr(status, k)) for k in _STATUS_KEYS}
    if status.mission_event is not None:
        values.update(status.mission_event.to_fields())
    return DiagnosticStatus(
        level=bytes([int(status.level)]), name="mission",
        message=status.message or status.state, hardware_id=status.mission_id,
        values=[KeyValue(key=k, value=v) for k, v in values.items()])


def status_from_msg(msg: DiagnosticStatus) -> MissionStatus:
    """Parse a DiagnosticStatus published by the guidance node (unknown keys ignored)."""
    values = {kv.key: kv.value for kv in msg.values}
    out = MissionStatus(message=msg.message, mission_event=Event.from_fields(values))
    for key, default in vars(MissionStatus()).items():
        if key in values and key not in ("message", "mission_event"):
            raw = values[key]
            with contextlib.suppress(ValueError):  # a malformed number keeps the default
                setattr(out, key, int(raw) if isinstance(default, int) else raw)
    return out

"""Writing rosbag2 bags with ``rosbags``: split storage files, and offline runs as bags.

:class:`SplitBagWriter` is the recorder's storage (ROS-free). It writes ONE rosbag2 bag
directory laid out the way ``ros2 bag record --max-bag-duration/--max-bag-size`` lays it
out::

    BAG/metadata.yaml       rosbag2 version 9, lists every closed storage file
    BAG/BAG_0.mcap          closed splits: complete, indexed, self-describing files
    BAG/BAG_1.mcap
    BAG/BAG_2/BAG_2.mcap    the split being written (a staging folder, see below)

``rosbags`` 0.11 has no splitting of its own: its ``Writer`` writes one storage file named
after its directory and a ``metadata.yaml`` at ``close()``. Each split is therefore written
by its own ``Writer`` into a staging folder ``BAG/BAG_<i>/``; when the split is closed its
file (already complete: MCAP summary and footer, or a committed SQLite database) is moved
to ``BAG/BAG_<i>.<ext>``, the staging folder is removed, and ``BAG/metadata.yaml`` is
rewritten atomically (write to a temporary file, fsync, rename) to list all closed files
with their per-file and per-topic message counts. Readers (``rosbags``, ``ros2 bag``)
open only the files metadata.yaml lists, so at every moment the bag opens and holds every
closed split. A hard kill (SIGKILL, power loss) loses at most the split being written; its
partial file stays in the staging folder (``mcap recover`` can salvage the complete
chunks of an MCAP split; an SQLite split is rolled back to empty).

A split closes when the next message's timestamp is ``max_duration`` seconds or more
after the split's first message (bag time, i.e. the recorder's clock: simulated time
under ``use_sim_time``, as in ros2 bag), or when the split's message payload reaches
``max_bytes``. Zero disables a limit.

:func:`write_flight_bag` writes a :class:`~liepc_guidance.core.metrics.FlightSeries` (e.g. an
offline ``simulate()`` run) with the message layout of a recorded closed-loop flight,
so ``liepc-analyze`` works on offline runs and tests can compare the two paths.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from liepc_guidance import interfaces
from liepc_guidance.bags.qos import rosbags_qos
from liepc_guidance.core.events import Event, EventKind, mission_completed
from liepc_guidance.core.metrics import FlightSeries

STORAGES = {"mcap": (StoragePlugin.MCAP, ".mcap"), "sqlite3": (StoragePlugin.SQLITE3, ".db3")}
"""Storage plugin and file extension per ``--storage`` choice."""

COMPRESSIONS = ("none", "zstd")
"""``--compression`` choices: zstd compresses each MCAP chunk (the MCAP standard's own
compression, read by every MCAP reader and ``ros2 bag``); SQLite splits are never compressed."""

ROSBAG2_VERSION = 9
"""metadata.yaml version written (the latest, Jazzy's)."""

LOSS_KEY = "liepc.recorder.lost"
"""metadata.yaml ``custom_data`` key where the recorder writes its losses: JSON
``{topic: messages published but never received}`` for every recorded topic."""

BEFORE_FIRST_KEY = "liepc.recorder.before_first"
"""metadata.yaml ``custom_data`` key: JSON ``{topic: messages its sole publisher sent before
the first one the recorder received}`` (topics where that is known and not zero)."""

MESSAGE_OVERHEAD = 31
"""Bytes an MCAP message record adds to a payload (counted towards ``max_bytes``)."""


class BagWriteError(RuntimeError):
    """The bag cannot be created or written; the message says why."""


_TYPESTORE: Typestore | None = None


def jazzy_typestore() -> Typestore:
    """The ROS 2 Jazzy typestore of ``rosbags`` (message definitions and hashes)."""
    global _TYPESTORE  # built once: building it parses every Jazzy message definition
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: tuple[Qos, ...]
    count: int = 0


class SplitBagWriter:
    """A rosbag2 bag written as a sequence of closed splits (see the module docstring).

    Use ``open()``, ``add_topic()``, ``write()`` and ``close()`` (or a ``with`` block).
    Not thread-safe: call it from one thread (the recorder's writer thread).

    Args:
        path: the bag directory to create; it must not exist or be empty.
        storage: ``mcap`` or ``sqlite3``.
        max_duration: split length in bag time, s (0 = no split by duration).
        max_bytes: split size in payload bytes (0 = no split by size).
        typestore: message definitions; the Jazzy typestore by default.
        compression: ``zstd`` (MCAP chunk compression) or ``none``.
    """

    def __init__(self, path: str | Path, storage: str = "mcap", max_duration: float = 0.0,
                 max_bytes: int = 0, typestore: Typestore | None = None,
                 compression: str = "none") -> None:
        if storage not in STORAGES:
            raise BagWriteError(f"unknown storage {storage!r}; expected one of {list(STORAGES)}")
        if compression not in COMPRESSIONS:
            raise BagWriteError(f"unknown compression {compression!r}; expected one of "
                                f"{list(COMPRESSIONS)}")
        if compression != "none" and storage != "mcap":
            raise BagWriteError(f"compression {compression} needs the mcap storage")
        self.compression = compression
        if max_duration < 0 or max_bytes < 0:
            raise BagWriteError("max bag duration and size must be >= 0")
        self.path = Path(path)
        self.storage = storage
        self.max_duration_ns = int(round(max_duration * 1e9))
        self.max_bytes = int(max_bytes)
        self.typestore = typestore or jazzy_typestore()
        self.topics: list[_Topic] = []
        self.files: list[dict] = []
        self._merged: dict | None = None
        self._writer: Writer | None = None
        self._connections: list[Connection] = []
        self._split_index = 0
        self._split_first: int | None = None
        self._split_bytes = 0
        self._split_messages = 0
        self.custom_data: dict[str, str] = {}

    # -- lifecycle ---------------------------------------------------------------------
    def open(self) -> None:
        """Create the bag directory, an empty metadata.yaml and the first split."""
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagWriteError(f"{self.path} exists and is not an empty directory; "
                                "choose a new output path")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagWriteError(f"cannot create bag directory {self.path}: "
                                f"{exc.strerror}") from None
        self._write_metadata(self._empty_metadata())
        self._open_split()

    def close(self) -> dict[str, int]:
        """Close the last split and finish metadata.yaml; returns messages per topic."""
        if self._writer is not None:
            if self._split_messages == 0 and self.files:
                self._discard_split()  # an empty trailing split adds nothing
                if self._merged is not None and self.custom_data:
                    self._merged["custom_data"] = dict(self.custom_data)
                    self._write_metadata(self._merged)
            else:
                self._close_split()
        return self.counts

    def set_custom_data(self, key: str, value: str) -> None:
        """Set a ``custom_data`` entry of metadata.yaml (rosbag2's string map).

        Written at the next split close and at :meth:`close` (the recorder's loss counts).
        """
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagWriteError(f"custom_data takes strings, not {key!r}: {value!r}")
        self.custom_data[key] = value

    def __enter__(self) -> SplitBagWriter:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- topics and messages -----------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic (all splits)."""
        return {t.name: t.count for t in self.topics}

    @property
    def split_count(self) -> int:
        """Number of closed splits."""
        return len(self.files)

    def add_topic(self, name: str, msgtype: str, offered_qos: Sequence[Qos] = ()) -> int:
        """Register a topic (once); returns the handle to pass to :meth:`write`."""
        for i, topic in enumerate(self.topics):
            if topic.name == name:
                if topic.msgtype != msgtype:
                    raise BagWriteError(f"topic {name} already recorded as {topic.msgtype}, "
                                        f"not {msgtype}")
                return i
        if msgtype not in self.typestore.fielddefs:
            raise BagWriteError(f"message type {msgtype!r} of topic {name} is unknown to the "
                                "ROS 2 Jazzy typestore")
        self.topics.append(_Topic(name, msgtype, tuple(offered_qos)))
        self._connections.append(self._register(self.topics[-1]))
        return len(self.topics) - 1

    def write(self, handle: int, timestamp: int, data: bytes | memoryview) -> None:
        """Write one serialized (CDR) message at ``timestamp`` (ns, bag time)."""
        if self._writer is None:
            raise BagWriteError("bag is not open")
        if self._split_messages and self._split_due(timestamp):
            self._close_split()
            self._open_split()
        if self._split_first is None:
            self._split_first = timestamp
        self._writer.write(self._connections[handle], timestamp, data)
        self._split_bytes += len(data) + MESSAGE_OVERHEAD
        self._split_messages += 1
        self.topics[handle].count += 1

    # -- splits ------------------------------------------------------------------------
    def _split_due(self, timestamp: int) -> bool:
        if self.max_duration_ns and timestamp - self._split_first >= self.max_duration_ns:
            return True
        return bool(self.max_bytes) and self._split_bytes >= self.max_bytes

    def _split_name(self, index: int) -> str:
        return f"{self.path.name}_{index}"

    def _open_split(self) -> None:
        plugin, _ = STORAGES[self.storage]
        staging = self.path / self._split_name(self._split_index)
        self._writer = Writer(staging, version=ROSBAG2_VERSION, storage_plugin=plugin)
        if self.compression == "zstd":
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._connections = [self._register(topic) for topic in self.topics]
        self._split_first = None
        self._split_bytes = 0
        self._split_messages = 0

    def _register(self, topic: _Topic) -> Connection:
        return self._writer.add_connection(topic.name, topic.msgtype, typestore=self.typestore,
                                           offered_qos_profiles=list(topic.qos))

    def _close_split(self) -> None:
        writer, self._writer = self._writer, None
        writer.close()
        staging = writer.path
        _, ext = STORAGES[self.storage]
        name = self._split_name(self._split_index) + ext
        split_meta = yaml.safe_load((staging / "metadata.yaml").read_text(encoding="utf-8"))
        _fsync_file(staging / name)
        os.replace(staging / name, self.path / name)
        shutil.rmtree(staging)
        self._merge(split_meta["rosbag2_bagfile_information"])
        self._split_index += 1

    def _discard_split(self) -> None:
        writer, self._writer = self._writer, None
        writer.close()
        shutil.rmtree(writer.path)

    # -- metadata.yaml -----------------------------------------------------------------
    def _empty_metadata(self) -> dict:
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": self.storage,
            "relative_file_paths": [],
            "duration": {"nanoseconds": 0},
            "starting_time": {"nanoseconds_since_epoch": 0},
            "message_count": 0,
            "topics_with_message_count": [],
            "compression_format": "",
            "compression_mode": "",
            "files": [],
            "custom_data": None,
            "ros_distro": "rosbags",
        }

    def _merge(self, split: dict) -> None:
        """Fold one closed split's metadata (written by rosbags) into the bag's."""
        merged = self._merged or {**split, "relative_file_paths": [], "files": [],
                                  "topics_with_message_count": [], "message_count": 0}
        merged["relative_file_paths"] = [*merged["relative_file_paths"],
                                         *split["relative_file_paths"]]
        if split["message_count"]:
            merged["files"] = [*merged["files"], *split["files"]]
        else:  # rosbags writes an empty file's start as 2**63 - 1: describe it as 0 s at 0
            empty = {**split["files"][0], "starting_time": {"nanoseconds_since_epoch": 0},
                     "duration": {"nanoseconds": 0}}
            merged["files"] = [*merged["files"], empty]
        counted = {t["topic_metadata"]["name"]: t for t in merged["topics_with_message_count"]}
        for entry in split["topics_with_message_count"]:
            name = entry["topic_metadata"]["name"]
            if name in counted:
                counted[name]["message_count"] += entry["message_count"]
            else:
                counted[name] = entry
        merged["topics_with_message_count"] = list(counted.values())
        merged["message_count"] += split["message_count"]
        spans = [(f["starting_time"]["nanoseconds_since_epoch"], f["duration"]["nanoseconds"])
                 for f in merged["files"] if f["message_count"]]
        start = min((s for s, _ in spans), default=0)
        end = max((s + d for s, d in spans), default=0)
        merged["starting_time"] = {"nanoseconds_since_epoch": start}
        merged["duration"] = {"nanoseconds": end - start}
        merged["custom_data"] = dict(self.custom_data) or None
        self._merged = merged
        self.files = merged["files"]
        self._write_metadata(merged)

    def _write_metadata(self, info: dict) -> None:
        text = yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)
        tmp = self.path / "metadata.yaml.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / "metadata.yaml")


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


# -- offline runs as bags ------------------------------------------------------------------


def quaternion_from_euler(roll: np.ndarray, pitch: np.ndarray,
                          yaw: np.ndarray) -> np.ndarray:
    """Quaternions (n x 4, x y z w) of ZYX Euler angles (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=-1)


def body_velocity(roll: float, pitch: float, yaw: float, v_map: np.ndarray) -> np.ndarray:
    """``v_map`` (ENU) rotated into the body frame (FLU) of attitude roll/pitch/yaw, m/s."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rot = np.array([  # body -> map, ZYX
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr]])
    return rot.T @ v_map


def mission_id(document: bytes) -> str:
    """The interface's mission id: first 12 hex chars of the sha256 of the document bytes."""
    return hashlib.sha256(document).hexdigest()[:12]


class _FlightMessages:
    """Builds the typestore messages of a flight (the team's message layout)."""

    def __init__(self, typestore: Typestore) -> None:
        self.ts = typestore
        self.t = typestore.types

    def stamp(self, ns: int) -> Any:
        return self.t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

    def header(self, ns: int, frame: str) -> Any:
        return self.t["std_msgs/msg/Header"](stamp=self.stamp(ns), frame_id=frame)

    def odometry(self, ns: int, position: np.ndarray, quat: np.ndarray,
                 v_body: np.ndarray) -> Any:
        t = self.t
        zero36 = np.zeros(36)
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=position[0], y=position[1], z=position[2]),
            orientation=t["geometry_msgs/msg/Quaternion"](x=quat[0], y=quat[1], z=quat[2],
                                                          w=quat[3]))
        twist = t["geometry_msgs/msg/Twist"](
            linear=t["geometry_msgs/msg/Vector3"](x=v_body[0], y=v_body[1], z=v_body[2]),
            angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
        return t["nav_msgs/msg/Odometry"](
            header=self.header(ns, "map"), child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=zero36),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=zero36))

    def vector3_stamped(self, ns: int, frame: str, x: float, y: float, z: float) -> Any:
        return self.t["geometry_msgs/msg/Vector3Stamped"](
            header=self.header(ns, frame),
            vector=self.t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z))

    def pose_stamped(self, ns: int, position: np.ndarray, quat: np.ndarray) -> Any:
        t = self.t
        return t["geometry_msgs/msg/PoseStamped"](
            header=self.header(ns, "map"),
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=position[0], y=position[1], z=position[2]),
                orientation=t["geometry_msgs/msg/Quaternion"](x=quat[0], y=quat[1], z=quat[2],
                                                              w=quat[3])))

    def status(self, values: dict[str, str], level: int, message: str) -> Any:
        kv = self.t["diagnostic_msgs/msg/KeyValue"]
        return self.t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=level, name="mission", message=message, hardware_id=values["mission_id"],
            values=[kv(key=k, value=v) for k, v in values.items()])

    def string(self, text: str) -> Any:
        return self.t["std_msgs/msg/String"](data=text)

    def clock(self, ns: int) -> Any:
        return self.t["rosgraph_msgs/msg/Clock"](clock=self.stamp(ns))

    def serialize(self, msg: Any) -> bytes:
        return bytes(self.ts.serialize_cdr(msg, msg.__msgtype__))


def _status_rows(series: FlightSeries) -> list[tuple[int, Event | None]]:
    """(row, event) of each status the guidance node would publish, in row order.

    Like the node: one status per event (an update with two events publishes two), and
    one without an event when the leg or waypoint index changed without one.
    """
    rows: dict[int, list[Event | None]] = {0: []}
    event_rows = np.searchsorted(series.t, [t for t, _ in series.events], side="left")
    for row, (_, event) in zip(event_rows.tolist(), series.events, strict=True):
        rows.setdefault(min(row, len(series) - 1), []).append(event)
    change = np.flatnonzero((np.diff(series.leg) != 0) | (np.diff(series.waypoint) != 0)) + 1
    for row in change.tolist():
        rows.setdefault(row, [])
    return [(row, event) for row in sorted(rows) for event in (rows[row] or [None])]


def write_flight_bag(path: str | Path, series: FlightSeries, mission_document: str,
                     storage: str = "mcap", namespace: str = "", max_duration: float = 0.0,
                     start_ns: int = 0, attitude: np.ndarray | None = None,
                     velocity: np.ndarray | None = None) -> dict[str, int]:
    """Write ``series`` as a recorded flight: odom, cmd, guidance/*, mission, status, /clock.

    Message layout as the team's interfaces: odometry at each update (roll = the bank in
    effect, ROS sign; pitch = -gamma; yaw = psi; body-frame twist), ``cmd`` with the ROS
    bank sign, ``guidance/reference`` and ``guidance/error`` while tracking, ``mission``
    and ``mission/active`` once, ``mission/status`` on every change. Bag time = the
    update time (+ ``start_ns``). Returns messages per topic.

    ``attitude`` (n x 3: roll, pitch, yaw of base_link in map, REP-103) and ``velocity``
    (n x 3, earth-relative ENU, m/s) replace the pose's attitude and the twist by what a
    6-DOF plant reports (sim_node with JSBSim: the true attitude, pitch including the
    angle of attack).
    """
    ts = jazzy_typestore()
    build = _FlightMessages(ts)
    spec = {s.name: s for s in interfaces.DEFAULT_TOPICS}
    doc_bytes = mission_document.encode("utf-8")
    ident = mission_id(doc_bytes)
    with SplitBagWriter(path, storage, max_duration=max_duration) as bag:
        h = {name: bag.add_topic(s.resolved(namespace), s.msgtype, [rosbags_qos(s)])
             for name, s in spec.items() if name != "/diagnostics"}
        ns = (np.round(series.t * 1e9).astype(np.int64) + start_ns).tolist()
        bag.write(h["mission"], ns[0], build.serialize(build.string(mission_document)))
        bag.write(h["mission/active"], ns[0], build.serialize(build.string(mission_document)))
        statuses = _status_rows(series)
        bank_in_effect = np.concatenate([[0.0], series.bank[:-1]])
        roll = -bank_in_effect  # ROS sign
        att = (np.column_stack([roll, -series.state[:, 4], series.state[:, 3]])
               if attitude is None else np.asarray(attitude, dtype=float))
        quat = quaternion_from_euler(att[:, 0], att[:, 1], att[:, 2])
        ref = series.reference
        ref_quat = quaternion_from_euler(np.zeros(len(series)), -ref[:, 4], ref[:, 3])
        speed = _speed_estimate(series)
        legs_done = 0
        s_index = 0
        for k in range(len(series)):
            x = series.state[k]
            # the twist's flight-path angle is the state's gamma (the reader takes it there)
            v_map = (speed * np.array([math.cos(x[3]), math.sin(x[3]), math.tan(x[4])])
                     if velocity is None else np.asarray(velocity[k], dtype=float))
            bag.write(h["/clock"], ns[k], build.serialize(build.clock(ns[k])))
            bag.write(h["odom"], ns[k], build.serialize(build.odometry(
                ns[k], x[:3], quat[k], body_velocity(*att[k], v_map))))
            bag.write(h["cmd"], ns[k], build.serialize(build.vector3_stamped(
                ns[k], "base_link", -series.bank[k], series.gamma_rate[k], 0.0)))
            if np.isfinite(ref[k]).all():
                bag.write(h["guidance/reference"], ns[k], build.serialize(
                    build.pose_stamped(ns[k], ref[k, :3], ref_quat[k])))
                bag.write(h["guidance/error"], ns[k], build.serialize(build.vector3_stamped(
                    ns[k], "map", series.point_error[k], series.cross_track[k], series.h[k])))
            while s_index < len(statuses) and statuses[s_index][0] == k:
                event = statuses[s_index][1]
                legs_done += event is not None and event.kind is EventKind.LEG_COMPLETED
                values = {**_status_values(series, k, event, ident, legs_done,
                                           mission_name=_mission_name(mission_document)),
                          "stamp_ns": str(ns[k])}
                text = str(event) if event is not None else "tracking"
                bag.write(h["mission/status"], ns[k], build.serialize(
                    build.status(values, 0, f"{values['state']}: {text}")))
                s_index += 1
        return bag.counts


def _speed_estimate(series: FlightSeries) -> float:
    if len(series) < 2:
        return 0.0
    step = np.linalg.norm(np.diff(series.state[:, :2], axis=0), axis=1)
    dt = np.diff(series.t)
    return float(np.median(step / np.where(dt > 0, dt, np.nan)))


def _mission_name(document: str) -> str:
    try:
        doc = yaml.safe_load(document)
    except yaml.YAMLError:
        return ""
    return str(doc.get("name", "")) if isinstance(doc, dict) else ""


def _status_values(series: FlightSeries, k: int, event: Event | None, ident: str,
                   legs_done: int, mission_name: str) -> dict[str, str]:
    past = [e for t, e in series.events if t <= series.t[k]]
    completed = mission_completed(past)
    waypoint = int(series.waypoint[k])
    wp_done = 0  # in the active leg: counted since the last completed leg
    for e in past:
        wp_done = 0 if e.kind is EventKind.LEG_COMPLETED else wp_done + e.kind.is_waypoint
    return {"mission_id": ident, "state": "completed" if completed else "active", "reason": "",
            "leg": str(int(series.leg[k])), "waypoint": str(waypoint),
            "legs_completed": str(legs_done), "waypoints_completed": str(wp_done),
            "name": mission_name, "event": "" if event is None else str(event),
            **({} if event is None else event.to_fields())}

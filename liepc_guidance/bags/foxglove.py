"""A copy of a bag for Foxglove (or RViz via ``ros2 bag play``): /tf, the plan, markers, GPS.

``liepc-analyze BAG --foxglove OUT`` writes OUT, a rosbag2 bag (MCAP, zstd-compressed
chunks) holding every message of BAG plus, from the recorded topics:

* ``/tf`` (tf2_msgs/TFMessage): ``map -> base_link`` at every odometry message, so a 3D
  panel follows the aircraft;
* ``<ns>/mission/plan`` (nav_msgs/Path) and ``<ns>/mission/markers``
  (visualization_msgs/MarkerArray) at every ``mission/active`` message, offered
  transient_local like the live node's latched topics (core/plan_geometry.py);
* ``<ns>/navsat`` (sensor_msgs/NavSatFix) at <= 10 Hz from the odometry and the mission's
  geodetic origin (or ``--origin``), for the Map panel; none without an origin.

ROS-free (rosbags' Jazzy typestore has all of these types; tf2_msgs is not installable as a
wheel here, the typestore still encodes it).
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from liepc_guidance.bags.reader import BagError
from liepc_guidance.bags.writer import ROSBAG2_VERSION, jazzy_typestore
from liepc_guidance.core.geodetic import Origin
from liepc_guidance.core.mission import Mission, MissionError, parse_mission
from liepc_guidance.core.models import GRAVITY
from liepc_guidance.core.plan_geometry import Shape, ShapeKind, plan_points, plan_shapes

NAVSAT_PERIOD_NS = 100_000_000
"""At most one NavSatFix per 0.1 s of bag time."""


@dataclass
class FoxgloveCopy:
    """What :func:`write_foxglove_copy` wrote (message counts per added topic)."""

    path: Path
    copied: int = 0
    added: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _latched() -> list[Qos]:
    from rosbags.interfaces import (
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    forever = QosTime(sec=2**31 - 1, nsec=0)
    return [Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE,
                QosDurability.TRANSIENT_LOCAL, forever, forever, QosLiveliness.AUTOMATIC,
                forever, False)]


class _Messages:
    """Typestore messages of the added topics."""

    def __init__(self, typestore) -> None:
        self.t = typestore.types

    def _vec(self, x=0.0, y=0.0, z=0.0) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def _pose(self, x=0.0, y=0.0, z=0.0) -> Any:
        t = self.t
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))

    def tf(self, odom) -> Any:
        t = self.t
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        transform = t["geometry_msgs/msg/Transform"](
            translation=self._vec(p.x, p.y, p.z), rotation=q)
        return t["tf2_msgs/msg/TFMessage"](transforms=[t["geometry_msgs/msg/TransformStamped"](
            header=odom.header, child_frame_id=odom.child_frame_id, transform=transform)])

    def path(self, header, points: np.ndarray) -> Any:
        t = self.t
        poses = [t["geometry_msgs/msg/PoseStamped"](header=header, pose=self._pose(*map(float, p)))
                 for p in points]
        return t["nav_msgs/msg/Path"](header=header, poses=poses)

    def marker(self, header, shape: Shape | None) -> Any:
        t = self.t
        fields = dict(
            header=header, ns="", id=0, type=0, action=3, pose=self._pose(),
            scale=self._vec(1.0, 1.0, 1.0),
            color=t["std_msgs/msg/ColorRGBA"](r=1.0, g=1.0, b=1.0, a=1.0),
            lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
            points=[], colors=[], texture_resource="",
            texture=t["sensor_msgs/msg/CompressedImage"](header=header, format="",
                                                         data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=t["visualization_msgs/msg/MeshFile"](filename="",
                                                           data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)
        if shape is not None:  # else DELETEALL (action 3)
            r, g, b, a = shape.color
            fields.update(ns=shape.ns, id=shape.ident, type=shape.kind.value, action=0,
                          color=t["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=a), text=shape.text)
            if shape.kind is ShapeKind.LINE_STRIP:
                fields["scale"] = self._vec(shape.size, 0.0, 0.0)
                fields["points"] = [t["geometry_msgs/msg/Point"](x=x, y=y, z=z)
                                    for x, y, z in shape.points]
            else:
                fields["pose"] = self._pose(*shape.points[0])
                fields["scale"] = self._vec(shape.size, shape.size, shape.size)
        return t["visualization_msgs/msg/Marker"](**fields)

    def markers(self, header, shapes: list[Shape]) -> Any:
        return self.t["visualization_msgs/msg/MarkerArray"](
            markers=[self.marker(header, None)] + [self.marker(header, s) for s in shapes])

    def navsat(self, header, lat: float, lon: float, alt: float) -> Any:
        t = self.t
        return t["sensor_msgs/msg/NavSatFix"](
            header=t["std_msgs/msg/Header"](stamp=header.stamp, frame_id="base_link"),
            status=t["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
            latitude=lat, longitude=lon, altitude=alt, position_covariance=np.zeros(9),
            position_covariance_type=0)


def _namespace(topic: str, leaf: str) -> str:
    return topic[: -len(leaf)].rstrip("/")


def _min_turn_radius(speed: float, bank_max: float) -> float:
    return speed * speed / (GRAVITY * math.tan(bank_max))


class _Copier:
    """State of one copy: writer, connections of the added topics, last mission, origin."""

    def __init__(self, writer: Writer, typestore, origin: Origin | None, bank_max: float):
        self.w, self.ts, self.msgs = writer, typestore, _Messages(typestore)
        self.origin_arg, self.origin = origin, origin
        self.bank_max = bank_max
        self.conns: dict[str, Any] = {}
        self.result: dict[str, int] = {}
        self.mission: Mission | None = None
        self.pending: tuple[str, Mission] | None = None   # waits for a speed from odometry
        self.speed = 0.0
        self._last_fix: dict[str, int] = {}

    def _write(self, topic: str, msgtype: str, ns: int, msg: Any, latched=False) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.w.add_connection(
                topic, msgtype, typestore=self.ts,
                offered_qos_profiles=_latched() if latched else [])
        self.w.write(self.conns[topic], ns, self.ts.serialize_cdr(msg, msgtype))
        self.result[topic] = self.result.get(topic, 0) + 1

    def on_odom(self, topic: str, ns: int, odom) -> None:
        self._write("/tf", "tf2_msgs/msg/TFMessage", ns, self.msgs.tf(odom))
        v = odom.twist.twist.linear
        self.speed = max(self.speed, math.sqrt(v.x * v.x + v.y * v.y + v.z * v.z))
        if self.pending is not None:
            self.write_plan(ns)
        base = _namespace(topic, "odom")
        if self.origin is None or ns - self._last_fix.get(base, -NAVSAT_PERIOD_NS) \
                < NAVSAT_PERIOD_NS:
            return
        self._last_fix[base] = ns
        p = odom.pose.pose.position
        lat, lon, alt = self.origin.to_geodetic(p.x, p.y, p.z)
        self._write(f"{base}/navsat", "sensor_msgs/msg/NavSatFix", ns,
                    self.msgs.navsat(odom.header, lat, lon, alt))

    def on_mission(self, topic: str, ns: int, text: str) -> None:
        """Remember the mission; its plan and markers go out with the next odometry."""
        try:
            mission = parse_mission(text, origin=self.origin_arg)
        except MissionError:
            return  # a foreign document on the topic: nothing to draw
        self.mission = mission
        if self.origin_arg is None and mission.origin is not None:
            self.origin = mission.origin
        if self.pending is not None:
            self.write_plan(ns)
        self.pending = (_namespace(topic, "mission/active"), mission)

    def write_plan(self, ns: int) -> None:
        """The pending mission's plan and markers at bag time ``ns``."""
        base, mission = self.pending
        self.pending = None
        stamp = self.ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                             nanosec=ns % 10**9)
        header = self.ts.types["std_msgs/msg/Header"](stamp=stamp, frame_id="map")
        self._write(f"{base}/mission/plan", "nav_msgs/msg/Path", ns,
                    self.msgs.path(header, plan_points(mission)), latched=True)
        r_min = _min_turn_radius(self.speed or 150.0, self.bank_max)
        self._write(f"{base}/mission/markers", "visualization_msgs/msg/MarkerArray", ns,
                    self.msgs.markers(header, plan_shapes(mission, r_min)), latched=True)


def write_foxglove_copy(src: str | Path, dst: str | Path, origin: Origin | None = None,
                        bank_max: float = math.radians(80.0),
                        speed: float | None = None) -> FoxgloveCopy:
    """Copy bag ``src`` to ``dst`` (new) with /tf, plan, markers and NavSatFix added.

    ``speed`` (m/s; default: the fastest odometry twist seen before the mission message, or
    150) and ``bank_max`` (rad) give the R_min of the switch circles.
    """
    src, dst = Path(src), Path(dst)
    if dst.exists():
        raise BagError(f"{dst} exists: choose a new output path for the Foxglove copy")
    typestore = jazzy_typestore()
    writer = Writer(dst, version=ROSBAG2_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    out = FoxgloveCopy(path=dst)
    try:
        with AnyReader([src], default_typestore=typestore) as reader:
            writer.open()
            copier = _Copier(writer, typestore, origin, bank_max)
            copier.speed = speed or 0.0
            conns = {c.id: writer.add_connection(
                c.topic, c.msgtype, typestore=typestore,
                offered_qos_profiles=list(getattr(c.ext, "offered_qos_profiles", []) or []))
                for c in reader.connections}
            last = 0
            for conn, ns, raw in reader.messages():
                last = ns
                writer.write(conns[conn.id], ns, raw)
                out.copied += 1
                if conn.msgtype == "nav_msgs/msg/Odometry":
                    copier.on_odom(conn.topic, ns, reader.deserialize(raw, conn.msgtype))
                elif conn.topic.endswith("mission/active"):
                    text = reader.deserialize(raw, conn.msgtype).data
                    copier.on_mission(conn.topic, ns, text)
            if copier.pending is not None:
                copier.write_plan(last)
            writer.close()
    except BagError:
        raise
    except Exception as exc:
        shutil.rmtree(dst, ignore_errors=True)
        raise BagError(f"cannot write the Foxglove copy of {src}: {exc}") from exc
    out.added = copier.result
    if copier.origin is None:
        out.notes.append("no geodetic origin (mission without 'origin', no --origin): "
                         "no NavSatFix, Foxglove's Map panel stays empty")
    if copier.mission is None:
        out.notes.append("no mission/active in the bag: no plan or markers")
    return out

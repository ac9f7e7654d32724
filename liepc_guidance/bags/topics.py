"""The topics our bags hold: names, message types and the QoS their publishers offer.

One table (:data:`KNOWN_TOPICS`) shared by the recorder (what to subscribe to, with which
QoS), the offline bag writer (what an offline run writes, so that it looks like a recorded
flight) and the bag reader (which topic is which). ROS-free: QoS is described by
:class:`TopicSpec` and converted to ``rosbags`` QoS here; the recorder converts it to
``rclpy`` QoS itself.

Names are relative (resolved in the node's namespace) except ``/clock`` and
``/diagnostics``, as in the team's interface table.
"""

from __future__ import annotations

from dataclasses import dataclass

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

INFINITE = QosTime(sec=9223372036, nsec=854775807)
"""How rosbag2 writes an unset (infinite) QoS duration in metadata.yaml."""


@dataclass(frozen=True)
class TopicSpec:
    """A topic as the team's interfaces define it.

    Attributes:
        name: topic name, relative unless it starts with ``/``.
        msgtype: ROS 2 type name, e.g. ``nav_msgs/msg/Odometry``.
        reliable: reliable (True) or best effort (False).
        transient_local: latched topics (the last ``depth`` messages reach late joiners).
        depth: keep-last history depth.
    """

    name: str
    msgtype: str
    reliable: bool = True
    transient_local: bool = False
    depth: int = 50

    def resolved(self, namespace: str = "") -> str:
        """Absolute topic name in ``namespace`` (``/`` or ``""`` = the root)."""
        return resolve_topic(self.name, namespace)

    def rosbags_qos(self) -> Qos:
        """The QoS profile the publisher offers, in ``rosbags`` form (for metadata.yaml)."""
        return Qos(
            history=QosHistory.KEEP_LAST,
            depth=self.depth,
            reliability=QosReliability.RELIABLE if self.reliable else QosReliability.BEST_EFFORT,
            durability=(QosDurability.TRANSIENT_LOCAL if self.transient_local
                        else QosDurability.VOLATILE),
            deadline=INFINITE,
            lifespan=INFINITE,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=INFINITE,
            avoid_ros_namespace_conventions=False,
        )


ODOM = TopicSpec("odom", "nav_msgs/msg/Odometry")
CMD = TopicSpec("cmd", "geometry_msgs/msg/Vector3Stamped")
MISSION = TopicSpec("mission", "std_msgs/msg/String", transient_local=True, depth=1)
MISSION_PATH = TopicSpec("mission/path", "nav_msgs/msg/Path", transient_local=True, depth=1)
MISSION_STATUS = TopicSpec("mission/status", "diagnostic_msgs/msg/DiagnosticStatus",
                           transient_local=True, depth=10)
MISSION_ACTIVE = TopicSpec("mission/active", "std_msgs/msg/String", transient_local=True,
                           depth=1)
REFERENCE = TopicSpec("guidance/reference", "geometry_msgs/msg/PoseStamped")
ERROR = TopicSpec("guidance/error", "geometry_msgs/msg/Vector3Stamped")
# /clock is subscribed best effort: that matches a reliable and a best-effort publisher.
CLOCK = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", reliable=False)
DIAGNOSTICS = TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", depth=10)

# Visualisation and the MAVLink bridge (issue 15): known, not recorded by default
# (liepc-analyze --foxglove rebuilds the plan and markers from mission/active).
MISSION_PLAN = TopicSpec("mission/plan", "nav_msgs/msg/Path", transient_local=True, depth=1)
MISSION_MARKERS = TopicSpec("mission/markers", "visualization_msgs/msg/MarkerArray",
                            transient_local=True, depth=1)
TRACK = TopicSpec("guidance/track", "nav_msgs/msg/Path", depth=10)
MAVLINK_STATUS = TopicSpec("mavlink/status", "diagnostic_msgs/msg/DiagnosticStatus",
                           transient_local=True, depth=10)
NAVSAT = TopicSpec("mavlink/navsat", "sensor_msgs/msg/NavSatFix")

DEFAULT_TOPICS: tuple[TopicSpec, ...] = (
    ODOM, CMD, MISSION, MISSION_STATUS, MISSION_ACTIVE, REFERENCE, ERROR, CLOCK, DIAGNOSTICS,
)
"""What ``recorder`` records when no ``--topics`` are given."""

KNOWN_TOPICS: dict[str, TopicSpec] = {
    s.name: s for s in (*DEFAULT_TOPICS, MISSION_PATH, MISSION_PLAN, MISSION_MARKERS, TRACK,
                        MAVLINK_STATUS, NAVSAT)}
"""Every topic of the interface table, by its (relative or absolute) name."""


def resolve_topic(name: str, namespace: str = "") -> str:
    """Absolute name of topic ``name`` in ``namespace``; absolute names pass through."""
    if name.startswith("/"):
        return name
    ns = namespace.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


def spec_for(resolved_name: str, namespace: str = "") -> TopicSpec | None:
    """The interface-table entry for an absolute topic name in ``namespace``, or None."""
    for spec in KNOWN_TOPICS.values():
        if spec.resolved(namespace) == resolved_name:
            return spec
    return None

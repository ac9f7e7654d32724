"""The interface table: every topic of the package, its message type and its QoS, as data.

One table, ROS-free, used by every node (guidance_node, sim_node, recorder), the mission
CLI, soak, bench's DDS harness, the bag writer/reader and the tests. QoS is described by
:class:`QosSpec`; :mod:`liepc_guidance.ros.qos` turns it into ``rclpy`` profiles and
:mod:`liepc_guidance.bags.qos` into ``rosbags`` metadata. No other module spells a topic
name or builds a QoS profile.

Names are relative (resolved in the node's namespace) except ``/clock`` and
``/diagnostics``, as in the team's interface table (docs/NODES.md).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class QosSpec:
    """A keep-last QoS profile.

    Attributes:
        depth: keep-last history depth.
        reliable: reliable (True) or best effort (False).
        transient_local: latched (the last ``depth`` messages reach late joiners).
    """

    depth: int = 50
    reliable: bool = True
    transient_local: bool = False


@dataclass(frozen=True)
class TopicSpec:
    """A topic as the team's interfaces define it.

    Attributes:
        name: topic name, relative unless it starts with ``/``.
        msgtype: ROS 2 type name, e.g. ``nav_msgs/msg/Odometry``.
        reliable, transient_local, depth: the QoS subscribers ask for, and that bags
            record (see :attr:`qos`).
        publisher: the QoS the package's publisher offers where it differs (a deeper
            history, or reliable where readers may be best effort); None = :attr:`qos`.
    """

    name: str
    msgtype: str
    reliable: bool = True
    transient_local: bool = False
    depth: int = 50
    publisher: QosSpec | None = None

    @property
    def qos(self) -> QosSpec:
        """The subscribers' (and the bags') QoS."""
        return QosSpec(self.depth, self.reliable, self.transient_local)

    @property
    def publisher_qos(self) -> QosSpec:
        """The QoS the package's publisher of this topic offers."""
        return self.publisher or self.qos

    def resolved(self, namespace: str = "") -> str:
        """Absolute topic name in ``namespace`` (``/`` or ``""`` = the root)."""
        return resolve_topic(self.name, namespace)


SENSOR_DATA = QosSpec(depth=10, reliable=False)
"""Sensor-data QoS (best effort, volatile), as MAVROS publishes its odometry."""

ODOM = TopicSpec("odom", "nav_msgs/msg/Odometry",
                 # A deep writer history: in lockstep the loop runs at about 1 kHz, and a
                 # reliable reader that falls behind for a moment (the recorder on a loaded
                 # machine) recovers what the writer still holds. Readers keep 50.
                 publisher=QosSpec(depth=1000))
CMD = TopicSpec("cmd", "geometry_msgs/msg/Vector3Stamped",
                # As deep as odom's: a composed lockstep (liepc-bringup --compose) runs at
                # ~2.5-5 kHz; a reader in another process (recorder, test observer) that
                # fell 50 commands behind lost them for good.
                publisher=QosSpec(depth=1000))
MISSION = TopicSpec("mission", "std_msgs/msg/String", transient_local=True, depth=1)
MISSION_PATH = TopicSpec("mission/path", "nav_msgs/msg/Path", transient_local=True, depth=1)
MISSION_STATUS = TopicSpec("mission/status", "diagnostic_msgs/msg/DiagnosticStatus",
                           transient_local=True, depth=10)
MISSION_ACTIVE = TopicSpec("mission/active", "std_msgs/msg/String", transient_local=True,
                           depth=1)
REFERENCE = TopicSpec("guidance/reference", "geometry_msgs/msg/PoseStamped")
ERROR = TopicSpec("guidance/error", "geometry_msgs/msg/Vector3Stamped")
# /clock is subscribed best effort: that matches a reliable and a best-effort publisher.
# The plant publishes it reliable (as rclpy's default profile).
CLOCK = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", reliable=False,
                  publisher=QosSpec(depth=10))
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

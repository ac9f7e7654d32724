"""Live visualisation topics: the accepted mission, its markers, the flown track, and /tf.

Message builders (no node) plus :class:`MissionVisualizer`, which a node owns to publish

* ``mission/plan``     nav_msgs/Path, latched: the accepted mission as one polyline
  (waypoint legs and one lap of each loiter pattern);
* ``mission/markers``  visualization_msgs/MarkerArray, latched: waypoints with acceptance and
  switch circles, loiter patterns and centres, labels (core/plan_geometry.py);
* ``guidance/track``   nav_msgs/Path at 1 Hz: the flown track, one pose per ``TRACK_SPACING``
  m (at most ``TRACK_POSES``, oldest dropped).

RViz: add Path and MarkerArray displays on these topics, fixed frame ``map``. Foxglove: a 3D
panel shows the same; ``liepc-analyze --foxglove`` writes them into a bag copy.
"""

from __future__ import annotations

import collections
import math

from geometry_msgs.msg import Point, PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from visualization_msgs.msg import Marker, MarkerArray

from liepc_guidance.core.mission import Mission
from liepc_guidance.core.plan_geometry import Shape, ShapeKind, plan_points, plan_shapes
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.ros.conversions import set_stamp
from liepc_guidance.ros.qos import LATCHED_QOS

TRACK_SPACING = 5.0
"""m between poses of the flown track."""
TRACK_POSES = 5000
"""Poses kept in the flown track (25 km at 5 m)."""


def plan_path(mission: Mission, frame_id: str, stamp) -> Path:
    """The mission as a nav_msgs/Path (orientations: identity)."""
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    for x, y, z in plan_points(mission):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(x), float(y), float(z))
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def shape_marker(shape: Shape, frame_id: str, stamp) -> Marker:
    """One core Shape as a visualization_msgs/Marker."""
    m = Marker()
    m.header.frame_id, m.header.stamp = frame_id, stamp
    m.ns, m.id, m.type, m.action = shape.ns, shape.ident, shape.kind.value, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b, m.color.a = shape.color
    if shape.kind is ShapeKind.LINE_STRIP:
        m.scale.x = shape.size
        m.points = [Point(x=x, y=y, z=z) for x, y, z in shape.points]
    else:
        (x, y, z), = shape.points
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
        m.scale.x = m.scale.y = m.scale.z = shape.size
        m.text = shape.text
    return m


def plan_markers(mission: Mission, min_turn_radius: float, switch: SwitchParams,
                 frame_id: str, stamp) -> MarkerArray:
    """DELETEALL, then every marker of the mission (a new mission replaces the old)."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    return MarkerArray(markers=[clear] + [shape_marker(s, frame_id, stamp)
                                          for s in plan_shapes(mission, min_turn_radius,
                                                               switch)])


def serialized_visuals(mission: Mission, min_turn_radius: float, switch: SwitchParams,
                       frame_id: str) -> tuple[bytes, bytes]:
    """``mission/plan`` and ``mission/markers`` of ``mission``, serialized, stamp 0.

    Built in the parse worker process so the node only copies bytes; stamp 0 (no time
    there to stamp with) makes a viewer use the latest transform.
    """
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    return (serialize_message(plan_path(mission, frame_id, Time())),
            serialize_message(plan_markers(mission, min_turn_radius, switch, frame_id,
                                           Time())))


def transform_from_pose(stamp_ns: int, frame_id: str, child_frame_id: str,
                        pose: tuple[float, ...]) -> TransformStamped:
    """frame_id -> child_frame_id at ``pose`` (position xyz, orientation xyzw) for /tf."""
    t = TransformStamped()
    set_stamp(t.header.stamp, stamp_ns)
    t.header.frame_id, t.child_frame_id = frame_id, child_frame_id
    tr, q = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w = pose
    return t


def transform_from_odometry(odom: Odometry) -> TransformStamped:
    """map -> base_link of an odometry message (for /tf)."""
    t = TransformStamped()
    t.header = odom.header
    t.child_frame_id = odom.child_frame_id
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
        p.x, p.y, p.z)
    t.transform.rotation = q
    return t


class MissionVisualizer:
    """Publishes ``mission/plan``, ``mission/markers`` and ``guidance/track`` for ``node``.

    :meth:`on_position` may be called from another thread than the node's (the guidance
    node's control path): it only appends a tuple to a bounded deque (atomic in CPython);
    the track's messages are built from it at 1 Hz on the node's thread, and only while
    someone listens.
    """

    def __init__(self, node, frame_id: str = "map") -> None:
        self.node, self.frame_id = node, frame_id
        # No default QoS-event handlers: each is two entries more in the wait set the
        # node's executor rebuilds for every message.
        pub = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
        self._plan_pub = node.create_publisher(Path, "mission/plan", LATCHED_QOS, **pub)
        self._markers_pub = node.create_publisher(MarkerArray, "mission/markers", LATCHED_QOS,
                                                  **pub)
        self._track_pub = node.create_publisher(Path, "guidance/track", 10, **pub)
        self._track = Path()
        self._track.header.frame_id = frame_id
        self._last: tuple[float, float, float] | None = None
        # (stamp ns, x, y, z) not yet in the track message
        self._pending: collections.deque = collections.deque(maxlen=TRACK_POSES)
        node.create_timer(1.0, self._publish_track,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def on_mission(self, mission: Mission, min_turn_radius: float,
                   switch: SwitchParams, visuals: tuple[bytes, bytes] | None = None) -> None:
        """A mission was accepted: publish its plan and markers; restart the track.

        ``visuals``: the two messages already built and serialized elsewhere
        (:func:`serialized_visuals`, in the parse worker: 50 ms for 100 waypoints).
        """
        if visuals is not None:
            self._plan_pub.publish(visuals[0])
            self._markers_pub.publish(visuals[1])
        else:
            stamp = self.node.get_clock().now().to_msg()
            self._plan_pub.publish(plan_path(mission, self.frame_id, stamp))
            self._markers_pub.publish(plan_markers(mission, min_turn_radius, switch,
                                                   self.frame_id, stamp))
        self._pending.clear()
        self._track.poses.clear()
        self._last = None

    def on_position(self, stamp_ns: int, x: float, y: float, z: float) -> None:
        """Odometry position (m) stamped ``stamp_ns``: kept every ``TRACK_SPACING`` m."""
        if self._last is not None and math.dist(self._last, (x, y, z)) < TRACK_SPACING:
            return
        self._last = (x, y, z)
        self._pending.append((stamp_ns, x, y, z))

    def _publish_track(self) -> None:
        if not self._pending or self._track_pub.get_subscription_count() == 0:
            return
        poses = self._track.poses
        while self._pending:
            stamp_ns, x, y, z = self._pending.popleft()
            pose = PoseStamped()
            pose.header.frame_id = self.frame_id
            set_stamp(pose.header.stamp, stamp_ns)
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
            pose.pose.orientation.w = 1.0
            poses.append(pose)
        if len(poses) > TRACK_POSES:
            del poses[: len(poses) - TRACK_POSES]
        self._track.header.stamp = poses[-1].header.stamp
        self._track_pub.publish(self._track)

"""The interface table's QoS (:mod:`liepc_guidance.interfaces`) as ``rclpy`` profiles."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from liepc_guidance import interfaces
from liepc_guidance.interfaces import QosSpec, TopicSpec


def profile(q: QosSpec) -> QoSProfile:
    """The rclpy profile of ``q`` (keep last)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=q.depth,
        reliability=ReliabilityPolicy.RELIABLE if q.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.transient_local
                    else DurabilityPolicy.VOLATILE))


def publisher_qos(spec: TopicSpec) -> QoSProfile:
    """What the package's publisher of ``spec`` offers."""
    return profile(spec.publisher_qos)


def subscription_qos(spec: TopicSpec, depth: int | None = None) -> QoSProfile:
    """What a subscriber of ``spec`` asks for; ``depth`` = a deeper reader queue (observers)."""
    q = spec.qos
    return profile(q if depth is None else QosSpec(depth, q.reliable, q.transient_local))


DATA_QOS = profile(interfaces.CMD.qos)
"""Reliable keep-last 50: the package's data topics (cmd, guidance/*, odom readers)."""
LATCHED_QOS = profile(interfaces.MISSION.qos)
"""Reliable, transient local, depth 1: mission documents and plans."""
STATUS_QOS = profile(interfaces.MISSION_STATUS.qos)
"""Reliable, transient local, depth 10: mission/status."""
SENSOR_QOS = profile(interfaces.SENSOR_DATA)
"""Sensor-data QoS (rclpy's qos_profile_sensor_data, MAVROS's odometry): best effort,
volatile. A best-effort reader matches best-effort and reliable writers alike."""
ODOM_QOS = {"sensor_data": SENSOR_QOS, "reliable": subscription_qos(interfaces.ODOM)}
"""The guidance node's ``odom_qos`` choices."""
CMD_LATEST_QOS = profile(QosSpec(depth=5, reliable=False))
"""A best-effort reader of ``cmd`` that wants only the latest setpoints (mavlink_bridge)."""

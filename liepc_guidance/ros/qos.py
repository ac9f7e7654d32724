"""The interface table's QoS (:mod:`liepc_guidance.interfaces`) as ``rclpy`` profiles."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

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

"""The interface table's QoS in ``rosbags`` form (for metadata.yaml)."""

from __future__ import annotations

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from liepc_guidance.interfaces import TopicSpec

INFINITE = QosTime(sec=9223372036, nsec=854775807)
"""How rosbag2 writes an unset (infinite) QoS duration in metadata.yaml."""


def rosbags_qos(spec: TopicSpec) -> Qos:
    """The QoS a bag records for ``spec`` (:attr:`TopicSpec.qos`), in ``rosbags`` form."""
    q = spec.qos
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=q.depth,
        reliability=QosReliability.RELIABLE if q.reliable else QosReliability.BEST_EFFORT,
        durability=(QosDurability.TRANSIENT_LOCAL if q.transient_local
                    else QosDurability.VOLATILE),
        deadline=INFINITE,
        lifespan=INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE,
        avoid_ros_namespace_conventions=False,
    )

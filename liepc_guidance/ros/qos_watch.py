"""Incompatible-QoS warnings from a graph poll instead of per-subscription event handlers.

rclpy's default QoS-event handlers are Python waitables: every one is added to, and checked
in, the wait set the executor rebuilds on each spin, i.e. on every odometry message of the
control loop. :class:`QosWatch` gives the same warning (a publisher whose QoS cannot reach
our subscription) from a poll of the ROS graph, run from a slow timer.
"""

from __future__ import annotations

from rclpy.qos import QoSCompatibility, QoSProfile, qos_check_compatible


class QosWatch:
    """Warns once per publisher whose QoS is incompatible with one of ``topics``.

    ``topics``: (topic name as given to ``create_subscription``, our subscription's QoS).
    """

    def __init__(self, node, topics: list[tuple[str, QoSProfile]]) -> None:
        self.node = node
        self.topics = [(node.resolve_topic_name(name), qos) for name, qos in topics]
        self._warned: set[tuple[str, bytes]] = set()
        self.incompatible = 0
        """Incompatible publishers seen so far (each counted once)."""

    def check(self) -> None:
        """Poll the graph; log each newly seen incompatible publisher."""
        for topic, qos in self.topics:
            for info in self.node.get_publishers_info_by_topic(topic):
                key = (topic, bytes(info.endpoint_gid))
                if key in self._warned:
                    continue
                compatibility, reason = qos_check_compatible(info.qos_profile, qos)
                if compatibility == QoSCompatibility.ERROR:
                    self._warned.add(key)
                    self.incompatible += 1
                    self.node.get_logger().warning(
                        f"publisher {info.node_namespace.rstrip('/')}/{info.node_name} on "
                        f"{topic} has an incompatible QoS, its messages will not arrive: "
                        f"{reason}")

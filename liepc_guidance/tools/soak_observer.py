"""The soak runner's in-process observer: it sends missions and watches the nodes' traffic.

It takes every odometry and command as raw CDR (only the stamps are read) and matches
them. Being a third process on a shared machine, it can itself lose samples: the writers
are reliable keep-last (``cmd`` keeps 50), so a reader descheduled for longer than the
writer's history loses what it had not taken. It measures that loss from the writers'
publication sequence numbers (one writer per topic in a soak run: the plant's odometry,
the guidance's control path), so a command the observer missed is not mistaken for a
command the guidance never sent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from liepc_guidance import interfaces
from liepc_guidance.cdr import endianness, stamp_ns


@dataclass
class SequenceGaps:
    """Samples one reader missed of one writer, from publication sequence numbers.

    Attributes:
        last: the last sequence number taken (None before the first).
        missed: samples skipped between consecutive takes since counting began.
    """

    last: int | None = None
    missed: int = 0

    def take(self, sequence: int | None, counting: bool) -> None:
        """Note a taken sample; ``counting`` False only follows the sequence.

        A sequence number that does not grow starts over (a new writer), and a missing
        one (a middleware without them) counts nothing.
        """
        if sequence is None:
            return
        if counting and self.last is not None and sequence > self.last:
            self.missed += sequence - self.last - 1
        self.last = sequence


def stamp_of(raw: bytes) -> int:
    """header.stamp (ns) of a raw CDR message that starts with a std_msgs/Header."""
    return stamp_ns(raw, endianness(raw))


class Observer:
    """In-process node: sends missions, watches statuses, stamps odometry and commands."""

    def __init__(self, namespace: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from geometry_msgs.msg import Vector3Stamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from liepc_guidance.ros.conversions import status_from_msg
        from liepc_guidance.ros.qos import publisher_qos, subscription_qos

        self._status_from_msg, self._string = status_from_msg, String
        if not rclpy.ok():
            rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("liepc_soak_observer", namespace=namespace)
        self.statuses: list = []
        self.counters: dict[str, dict[str, str]] = {}
        self.waiting: dict[int, float] = {}    # odometry stamp -> wall time, not answered yet
        self.early: set[int] = set()           # command stamps seen before their odometry
        self.last_stamp = 0
        self.last_wall: float | None = None
        self.armed_at: int | None = None       # stamp of the first answered odometry
        self.odometry = self.commands = self.unanswered = self.unmatched = 0
        self.odometry_gaps, self.command_gaps = SequenceGaps(), SequenceGaps()
        self.periods: list[float] = []         # of the current bucket, ms
        self.latencies: list[float] = []
        n, t = self.node, interfaces
        # A deep queue: the observer must not lose what the nodes exchange when it is
        # briefly descheduled (three processes share two cores on CI).
        n.create_subscription(Odometry, t.ODOM.name, self._on_odom,
                              subscription_qos(t.ODOM, depth=1000), raw=True)
        n.create_subscription(Vector3Stamped, t.CMD.name, self._on_cmd,
                              subscription_qos(t.CMD, depth=1000), raw=True)
        n.create_subscription(DiagnosticStatus, t.MISSION_STATUS.name, self._on_status,
                              subscription_qos(t.MISSION_STATUS))
        n.create_subscription(DiagnosticArray, t.DIAGNOSTICS.name, self._on_diagnostics,
                              subscription_qos(t.DIAGNOSTICS))
        self.pub = n.create_publisher(String, t.MISSION.name, publisher_qos(t.MISSION))
        self.prefix = n.get_namespace().rstrip("/")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)

    @property
    def armed(self) -> bool:
        """True once a command has answered an odometry (a mission has started)."""
        return self.armed_at is not None

    def _arm(self, stamp: int) -> None:
        if self.armed_at is None:
            self.armed_at = stamp

    def _on_odom(self, raw: bytes, info: dict) -> None:
        now = time.monotonic()
        stamp = stamp_of(raw)
        self.odometry += 1
        self.odometry_gaps.take(info.get("publication_sequence_number"), self.armed)
        if stamp > self.last_stamp and self.last_wall is not None and self.armed:
            self.periods.append((now - self.last_wall) * 1e3)
        if stamp > self.last_stamp or self.last_wall is None:
            self.last_stamp, self.last_wall = stamp, now
        if stamp in self.early:
            self.early.discard(stamp)
            self._arm(stamp)
        else:
            self.waiting.setdefault(stamp, now)

    def _on_cmd(self, raw: bytes, info: dict) -> None:
        now = time.monotonic()
        stamp = stamp_of(raw)
        self.commands += 1
        self.command_gaps.take(info.get("publication_sequence_number"), self.armed)
        sent = self.waiting.pop(stamp, None)
        if sent is not None:
            self.latencies.append((now - sent) * 1e3)
            self._arm(stamp)
        else:
            self.early.add(stamp)

    def settle(self, margin_ns: int = 1_000_000_000) -> None:
        """Judge stamps a simulated second older than the newest: unanswered/unmatched.

        Only stamps after the first answered one count (before it the guidance is silent
        by design, and the observer may have joined after the plant's first message).
        """
        old = self.last_stamp - margin_ns
        start = self.armed_at if self.armed_at is not None else self.last_stamp
        for stamp in [s for s in self.waiting if s < old]:
            del self.waiting[stamp]
            self.unanswered += stamp > start
        for stamp in [s for s in self.early if s < old]:
            self.early.discard(stamp)
            self.unmatched += stamp > start

    def _on_status(self, msg) -> None:
        if msg.name == "mission":
            self.statuses.append(self._status_from_msg(msg))

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            for node in ("sim_node", "guidance_node"):
                if status.name == f"{self.prefix}/{node}: counters":
                    self.counters[node] = {kv.key: kv.value for kv in status.values}

    def publish(self, document: str) -> None:
        """Publish a mission document (latched)."""
        self.pub.publish(self._string(data=document))

    def spin(self, seconds: float) -> None:
        """Process callbacks for up to ``seconds``."""
        self.executor.spin_once(timeout_sec=seconds)

    def subscribed(self) -> bool:
        """Both nodes are up: the plant publishes odom, the guidance subscribes mission."""
        t = interfaces
        return (self.node.count_publishers(t.ODOM.name) > 0
                and self.node.count_subscribers(t.MISSION.name) > 0
                and self.node.count_publishers(t.CMD.name) > 0)

    def close(self) -> None:
        """Destroy the node (rclpy itself is shut down by the caller)."""
        self.executor.shutdown()
        self.node.destroy_node()

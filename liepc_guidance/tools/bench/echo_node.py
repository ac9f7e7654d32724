"""The latency floor of the benchmark: the most trivial rclpy answer to odometry.

``python -m liepc_guidance.tools.bench.echo_node [--raw] --ros-args -r __ns:=/x``
subscribes ``odom`` and publishes on ``cmd`` a Vector3Stamped with the same stamp. It
runs in the same spin loop as our nodes (:func:`liepc_guidance.ros.runtime.run_node`), so
the difference between it and the guidance node is what the guidance does per message.

Default: message objects (Odometry in, Vector3Stamped out: what a plain rclpy node does).
``--raw``: CDR bytes in and out (the stamp copied from the odometry bytes, the
:mod:`liepc_guidance.cdr` encoder): the floor of a node that skips message objects too.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from liepc_guidance.cdr import Vector3StampedEncoder, stamp_ns
from liepc_guidance.ros.qos import DATA_QOS
from liepc_guidance.ros.runtime import run_node


class EchoNode(Node):
    """odom -> cmd with the same stamp, nothing else."""

    def __init__(self, raw: bool) -> None:
        super().__init__("liepc_echo", parameter_overrides=[
            Parameter("start_type_description_service", value=False)])
        self._pub = self.create_publisher(Vector3Stamped, "cmd", DATA_QOS)
        self._encoder = Vector3StampedEncoder("base_link")
        self._cmd = Vector3Stamped()
        self._cmd.header.frame_id = "base_link"
        self.create_subscription(Odometry, "odom", self._on_raw if raw else self._on_msg,
                                 DATA_QOS, raw=raw)

    def _on_msg(self, msg: Odometry) -> None:
        self._cmd.header.stamp = msg.header.stamp
        self._pub.publish(self._cmd)

    def _on_raw(self, raw: bytes) -> None:
        self._pub.publish(self._encoder.encode(stamp_ns(raw), 0.0, 0.0, 0.0))


def main(args: list[str] | None = None) -> int:
    """Entry point (``--raw`` before ``--ros-args``)."""
    args = sys.argv if args is None else args
    raw = "--raw" in args
    return run_node(lambda: EchoNode(raw), "liepc_echo", [a for a in args if a != "--raw"])


if __name__ == "__main__":
    sys.exit(main())

"""The true lockstep floor: two trivial rclpy processes ping-ponging ``odom`` and ``cmd``.

    python -m liepc_guidance.tools.bench.pingpong ping --ros-args -r __ns:=/x -p max_sim_time:=60.0
    python -m liepc_guidance.tools.bench.pingpong pong --ros-args -r __ns:=/x

``ping`` plays a lockstep plant with no plant: it publishes Odometry bytes (the size and
QoS of ``sim_node``'s) stamped with the next step, and a ``/clock`` every 0.1 s simulated
(as a lockstep ``sim_node``), each time the ``cmd`` answering the last stamp arrives;
``pong`` answers each ``odom`` with a ``cmd`` of the same stamp. Both are
:class:`~liepc_guidance.ros.runtime.LeanNode` parts spun by
:func:`~liepc_guidance.ros.runtime.run_node` (on the lean parts' executor, as the nodes'
control paths: rclpy's EventsExecutor, or ``LIEPC_LEAN_EXECUTOR=single``), so their
speed is what two Python processes exchanging these messages over DDS can reach here:
the ceiling of ``sim_node`` + ``guidance_node`` in lockstep. ``liepc-bench --ros`` reads
it from ``/clock`` like the other lockstep runs (``ros_harness.ros_lockstep``).
"""

from __future__ import annotations

import os
import sys

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg

from liepc_guidance import interfaces
from liepc_guidance.cdr import OdometryEncoder, Vector3StampedEncoder, stamp_ns
from liepc_guidance.ros.conversions import set_stamp
from liepc_guidance.ros.qos import publisher_qos, subscription_qos
from liepc_guidance.ros.runtime import (
    NO_PUBLISHER_EVENTS,
    NO_SUBSCRIPTION_EVENTS,
    LeanNode,
    run_node,
)

RATE = 50.0
"""Simulated steps per simulated second (sim_node's default rate), Hz."""
CLOCK_EVERY = 5
"""Steps between /clock messages (0.1 s simulated at 50 Hz, as bringup's lockstep plant)."""
EXPERIMENT_QOS_ENV = "LIEPC_PINGPONG_BEST_EFFORT"
"""Set to 1: odom and cmd best effort (an experiment: what reliability costs per step)."""
_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
_TWIST = (150.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _qos(profile):
    """``profile``, or its best-effort twin under :data:`EXPERIMENT_QOS_ENV`."""
    if os.environ.get(EXPERIMENT_QOS_ENV) == "1":
        from rclpy.qos import ReliabilityPolicy
        profile.reliability = ReliabilityPolicy.BEST_EFFORT
    return profile


class Ping(LeanNode):
    """A lockstep 'plant' that does nothing but step when answered."""

    def __init__(self, max_sim_time: float) -> None:
        super().__init__("liepc_ping")
        t = interfaces
        self._dt_ns = round(1e9 / RATE)
        self._last_k = round(max_sim_time * RATE)
        self._k = 0
        self._encoder = OdometryEncoder("map", "base_link")
        self._clock = ClockMsg()
        self._odom_pub = self.create_publisher(Odometry, t.ODOM.name, _qos(publisher_qos(t.ODOM)),
                                               **NO_PUBLISHER_EVENTS)
        self._clock_pub = self.create_publisher(ClockMsg, t.CLOCK.name, publisher_qos(t.CLOCK),
                                                **NO_PUBLISHER_EVENTS)
        self.create_subscription(Vector3Stamped, t.CMD.name, self._on_cmd,
                                 _qos(subscription_qos(t.CMD)), raw=True, **NO_SUBSCRIPTION_EVENTS)
        self.started = False
        # Offer the first state until someone answers (the pong may start later).
        self._offer = self.create_timer(0.2, self.publish_state,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publish_state(self) -> None:
        """Publish the current step's odometry (and /clock every CLOCK_EVERY steps)."""
        stamp = self._k * self._dt_ns
        if self._k % CLOCK_EVERY == 0 or self._k >= self._last_k:
            set_stamp(self._clock.clock, stamp)
            self._clock_pub.publish(self._clock)
        self._odom_pub.publish(self._encoder.encode(stamp, _POSE, _TWIST))

    def _on_cmd(self, raw: bytes) -> None:
        if stamp_ns(raw) != self._k * self._dt_ns or self._k >= self._last_k:
            return
        if not self.started:
            self.started = True
            self._offer.cancel()
        self._k += 1
        self.publish_state()


class Pong(LeanNode):
    """``odom`` -> ``cmd`` with the same stamp (the raw echo as a lean node)."""

    def __init__(self) -> None:
        super().__init__("liepc_pong")
        t = interfaces
        self._encoder = Vector3StampedEncoder("base_link")
        self._pub = self.create_publisher(Vector3Stamped, t.CMD.name, _qos(publisher_qos(t.CMD)),
                                          **NO_PUBLISHER_EVENTS)
        self.create_subscription(Odometry, t.ODOM.name, self._on_odom,
                                 _qos(subscription_qos(t.ODOM)), raw=True, **NO_SUBSCRIPTION_EVENTS)

    def _on_odom(self, raw: bytes) -> None:
        self._pub.publish(self._encoder.encode(stamp_ns(raw), 0.0, 0.0, 0.0))


def spin_wait_set(node: Ping | Pong) -> None:
    """An experiment outside the house rule (SingleThreadedExecutor): a hand-made wait set.

    One rcl wait set built once, waited on, the sample taken and handed to the callback:
    what rclpy's executor costs per message is the difference to the executor's run.
    ``ping`` re-offers its first state every 0.2 s until answered, as with the executor.
    """
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    sub = next(iter(node.subscriptions))
    callback = sub.callback
    wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
    offer = isinstance(node, Ping)
    while node.context.ok():
        wait_set.clear_entities()
        wait_set.add_subscription(sub.handle)
        wait_set.wait(200_000_000)
        if not wait_set.get_ready_entities("subscription"):
            if offer and not node.started:
                node.publish_state()
            continue
        taken = sub.handle.take_message(sub.msg_type, True)
        if taken is not None:
            callback(taken[0])
    rclpy.try_shutdown()


def _max_sim_time(args: list[str]) -> tuple[float, list[str]]:
    """``-p max_sim_time:=S`` taken out of the ROS arguments (a LeanNode has no parameters).

    Returns S (60 s if absent) and the other arguments.
    """
    for i, arg in enumerate(args[:-1]):
        if arg == "-p" and args[i + 1].startswith("max_sim_time:="):
            return float(args[i + 1].split(":=", 1)[1]), args[:i] + args[i + 2:]
    return 60.0, args


def main(args: list[str] | None = None) -> int:
    """Entry point: ``ping`` or ``pong``, then ``--ros-args``."""
    args = sys.argv[1:] if args is None else args
    if not args or args[0] not in ("ping", "pong"):
        print("usage: pingpong.py ping|pong [--ros-args ...]", file=sys.stderr)
        return 2
    role, rest = args[0], [a for a in args[1:] if a != "--wait-set"]
    if "--wait-set" in args:
        return _run_wait_set(role, rest)
    if role == "ping":
        duration, rest = _max_sim_time(rest)
        factory = lambda: Ping(duration)   # noqa: E731
    else:
        factory = Pong
    return run_node(factory, f"liepc_{role}", rest)


def _run_wait_set(role: str, rest: list[str]) -> int:
    """``--wait-set``: the node spun by :func:`spin_wait_set` instead of the executor."""
    import rclpy

    from liepc_guidance.ros.environment import ensure_localhost_discovery
    ensure_localhost_discovery()
    duration, rest = _max_sim_time(rest)
    rclpy.init(args=["x", *rest])
    node = Ping(duration) if role == "ping" else Pong()
    try:
        spin_wait_set(node)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

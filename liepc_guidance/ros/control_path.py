"""The guidance node's control path, odometry -> command, as a lean node of its own (issue 17).

rclpy's SingleThreadedExecutor rebuilds its wait set for every message: for the whole
guidance node (parameter services, mission subscriptions, timers, guard conditions, the
/clock subscription...) that cost about twice the guidance step. :class:`ControlPath` is a
:class:`~liepc_guidance.ros.runtime.LeanNode` with one subscription (``odom``, raw CDR) and
the per-step publishers (``cmd`` raw CDR, ``guidance/reference`` and ``guidance/error``
only while someone listens); :func:`~liepc_guidance.ros.runtime.run_node` spins it in a
thread of its own (rclpy's EventsExecutor, a lean part's default), next to the guidance
node proper (parameters, missions, status, diagnostics, timers) in another.

Hand-offs, both ways without waiting on the other executor:

* the :class:`~liepc_guidance.core.supervisor.MissionSupervisor` is one state machine that
  both threads call: every call holds ``lock`` (the node's calls are short and rare:
  timers, missions, parameter changes; under the GIL the two threads never run Python at
  the same time anyway, so the lock adds no waiting the single-threaded node did not have);
* what a step returns besides the command (mission status, the active mission) is handed to
  the guidance node's thread by ``hand_off`` (a queue and a guard condition, filled under
  ``lock`` so in call order): building and publishing those messages, and writing the
  resume file (``Outputs.saves``), is off the control path.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock
from rosgraph_msgs.msg import Clock as ClockMsg

from liepc_guidance import interfaces
from liepc_guidance.cdr import CdrError, Vector3StampedEncoder, decode_odometry_pose
from liepc_guidance.core.supervisor import MissionSupervisor
from liepc_guidance.core.supervisor_io import Command, Outputs
from liepc_guidance.ros.conversions import (
    NS_PER_S,
    OdometryError,
    quaternion_from_euler,
    set_stamp,
    state_from_odometry,
)
from liepc_guidance.ros.qos import ODOM_QOS, publisher_qos, subscription_qos
from liepc_guidance.ros.runtime import NO_PUBLISHER_EVENTS, NO_SUBSCRIPTION_EVENTS, LeanNode

CONTROL_SUFFIX = "_control"
"""The control path's node name is the guidance node's name with this suffix."""
LISTENERS_RECHECK_S = 0.05
"""Wall seconds the analysis topics' subscriber counts are reused before they are asked again
(two middleware calls per step otherwise; a listener that joins waits at most this long)."""


class ControlPath(LeanNode):
    """``odom`` -> :meth:`MissionSupervisor.on_odometry` -> ``cmd``, nothing else.

    ``clock``: the guidance node's clock when it runs on sim time (the gate reads the
    simulated time now every step), else None. ``on_position(stamp_ns, x, y, z)``: every
    decoded odometry position (the track). ``hand_off(outputs)``: a
    step's outputs other than the command, for the guidance node's thread. ``log`` is the
    guidance node's throttled log (level, text, throttle s, key). ``on_clock``: the
    guidance node's time source callback, when it runs on sim time: ``/clock`` is then
    subscribed here (and not by the guidance node). ``kwargs`` go to the node (``context``).
    """

    def __init__(self, name: str, sup: MissionSupervisor, lock: threading.Lock, *,
                 clock: Clock | None, on_position: Callable[..., None],
                 hand_off: Callable[[Outputs], None], log: Callable[..., None],
                 on_clock: Callable[[ClockMsg], None] | None = None, **kwargs) -> None:
        super().__init__(name + CONTROL_SUFFIX, **kwargs)
        self.sup, self.lock = sup, lock
        self._clock, self._on_position = clock, on_position
        self._time_source_callback = on_clock
        self._clock_seen: int | None = None   # the last /clock handed to the time source, ns
        self._hand_off, self._log = hand_off, log
        self._position: tuple[int, float, float, float] | None = None   # for on_position
        t = interfaces
        self._cmd = Vector3StampedEncoder("base_link")
        self._cmd_pub = self.create_publisher(Vector3Stamped, t.CMD.name,
                                              publisher_qos(t.CMD), **NO_PUBLISHER_EVENTS)
        self._ref = PoseStamped()
        self._ref.header.frame_id = "map"
        self._err = Vector3Stamped()
        self._err.header.frame_id = "map"
        self._ref_pub = self.create_publisher(PoseStamped, t.REFERENCE.name,
                                              publisher_qos(t.REFERENCE), **NO_PUBLISHER_EVENTS)
        self._err_pub = self.create_publisher(Vector3Stamped, t.ERROR.name,
                                              publisher_qos(t.ERROR), **NO_PUBLISHER_EVENTS)
        self._listened = False                 # someone subscribes reference or error
        self._listened_at = -LISTENERS_RECHECK_S   # monotonic s of that answer
        self.create_info_subscription(Odometry, t.ODOM.name, self._on_odom,
                                      ODOM_QOS[sup.settings.odom_qos], raw=True,
                                      **NO_SUBSCRIPTION_EVENTS)
        if on_clock is not None:
            # On this thread, so a /clock message never makes the control path wait for the
            # GIL while the other thread handles it (best effort, like rclpy's TimeSource).
            self.create_subscription(ClockMsg, t.CLOCK.name, self._on_clock,
                                     subscription_qos(t.CLOCK), **NO_SUBSCRIPTION_EVENTS)

    def _on_clock(self, msg: ClockMsg) -> None:
        self._clock_seen = msg.clock.sec * NS_PER_S + msg.clock.nanosec
        self._time_source_callback(msg)   # the clock's ROS time override: the same value

    def sim_now_ns(self) -> int | None:
        """The guidance node's clock now, ns, on sim time (None on wall time).

        While its ROS time override is active the clock reads the last ``/clock`` this
        thread handed to the time source, kept here: the same integer without
        ``Clock.now()`` (~5 us per step against ~1 us for the activity flag). Before the
        first ``/clock``, or if ``use_sim_time`` was switched off since, the clock itself.
        """
        clock = self._clock
        if clock is None:
            return None
        if self._clock_seen is not None and clock.ros_time_is_active:
            return self._clock_seen
        return clock.now().nanoseconds

    def _on_odom(self, raw: bytes, info: dict) -> None:
        try:
            with self.lock:
                self._position = None
                out = self._odometry(raw, info)
                if out is not None and out.command is not None:
                    # Under the lock: in order with a safe command of the node's stale timer.
                    self.publish_command(out.command)
                if self._position is not None:   # the track: after the command, it can wait
                    self._on_position(*self._position)
                if out is not None and (out.active is not None or out.statuses):
                    # Under the lock (a queue put): in call order with the node's own calls,
                    # so their resume file writes are too (the latest progress wins).
                    self._hand_off(out)
        except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
            self._log(logging.ERROR, f"odometry callback failed: {exc!r}", 2.0,
                      "odometry callback")

    def _odometry(self, raw: bytes, info: dict) -> Outputs | None:
        sup = self.sup
        settings = sup.settings
        max_age = settings.values.get("odom_max_age", 0.0)
        source = info.get("source_timestamp") or 0
        if max_age > 0.0 and source > 0 and time.time_ns() - source > max_age * 1e9:
            # A backlog (DDS queued it while the node started or stalled): a position that
            # old is no base for a command; the fresh ones behind it are.
            sup.on_odometry_error("late", f"sample {(time.time_ns() - source) * 1e-9:.2f}"
                                          " s old (source timestamp)")
            return None
        try:
            stamp, frame, values = decode_odometry_pose(raw)
            state = state_from_odometry(frame, values, settings.odom_frame,
                                        settings.angles_from_velocity)
        except OdometryError as exc:
            sup.on_odometry_error(exc.reason, str(exc))
            return None
        except CdrError as exc:
            sup.on_odometry_error("undecodable", str(exc))
            return None
        self._position = (stamp, *values[:3])
        # rclpy's message info carries no publisher GID (7.1.6): publisher pinning is the
        # gate's, not available here; the number of odom publishers is on /diagnostics.
        return sup.on_odometry(stamp, state, time.monotonic(), clock_ns=self.sim_now_ns())

    def publish_command(self, command: Command) -> None:
        """Publish ``command`` on ``cmd`` (and the analysis topics if anyone listens).

        Call with ``lock`` held (either thread).
        """
        # ROS sign: positive x = right wing down. Bytes: rclpy publishes them as they are.
        self._cmd_pub.publish(self._cmd.encode(command.stamp_ns, -command.bank,
                                               command.gamma_rate, 0.0))
        out = command.output
        # Each publish costs ~0.1 ms of this loop even with nobody listening; the analysis
        # topics are only built and sent to matched subscribers (a recorder, a plotter).
        if out is None or out.hold or not self._analysis_listened():
            return
        ref, err = self._ref, self._err
        set_stamp(ref.header.stamp, command.stamp_ns)
        r = out.reference
        p, q = ref.pose.position, ref.pose.orientation
        p.x, p.y, p.z = float(r[0]), float(r[1]), float(r[2])
        q.x, q.y, q.z, q.w = quaternion_from_euler(0.0, -float(r[4]), float(r[3]))
        self._ref_pub.publish(ref)
        err.header.stamp = ref.header.stamp
        err.vector.x, err.vector.y, err.vector.z = out.point_error, out.cross_track, out.h
        self._err_pub.publish(err)

    def _analysis_listened(self) -> bool:
        """Whether ``guidance/reference`` or ``guidance/error`` has a subscriber.

        The counts are asked at most every :data:`LISTENERS_RECHECK_S` wall seconds: at
        lockstep rates (~2000 steps per wall s) that is one pair of middleware calls per
        ~100 steps instead of every step.
        """
        now = time.monotonic()
        if now - self._listened_at >= LISTENERS_RECHECK_S:
            self._listened_at = now
            self._listened = (self._ref_pub.get_subscription_count() > 0
                              or self._err_pub.get_subscription_count() > 0)
        return self._listened

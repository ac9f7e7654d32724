"""The mission intake: ``mission`` and ``mission/path`` taken in the parse worker process.

Issue 16: a 100 MB ``mission`` sample stalled the guidance node for ~3 s, because Fast DDS
reassembles and rclpy copies the whole sample into the subscribing process before any
Python code sees its size. So the guidance node does not subscribe these topics at all:
the parse worker process (:mod:`liepc_guidance.ros.parse_worker`, ``SCHED_IDLE``) runs
its own rclpy node, ``<guidance node>_intake`` in the same namespace, subscribed to the
topic names the guidance node resolved (its remaps included), with the same QoS, raw.
There each sample is

* size-checked on its raw bytes (above ``max_mission_bytes`` it is rejected, never
  decoded: :func:`oversized`),
* decoded (a ``std_msgs/String`` payload, not necessarily UTF-8) or kept as a serialized
  ``nav_msgs/Path``,
* put in a latest-wins slot of depth 1 (a sample arriving while one is parsed replaces the
  waiting one, counted as superseded) and parsed on the intake's own thread
  (:func:`~liepc_guidance.ros.parse_jobs.run_job`), with the settings the node sent last.

The node gets typed results over the worker's pipe: :class:`IntakeResult` (the parse, with
the settings version it was parsed with), :class:`IntakeRejected` (a sample rejected
before parsing), :class:`IntakeBusy` (a parse started or ended, for the node's parse
timeout), and for the hand-over from the node's early subscriptions
(:mod:`liepc_guidance.ros.early_intake`) :class:`IntakeUp` and :class:`IntakeMatched`.
Results carry the sample's DDS source timestamp (:func:`sample_stamp`). The statuses the
supervisor publishes for them are those of before (the same rejection reasons,
``mission already loaded`` for the latched mission after a restart).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from liepc_guidance import interfaces
from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros.conversions import string_from_cdr
from liepc_guidance.ros.parse_jobs import ParseJob, ParseResult, run_job

CDR_OVERHEAD = 12
"""Bytes of a serialized std_msgs/String beyond its text (header, length, NUL, padding)."""
ID_PREFIX = 4096
"""A very large message is identified by the hash of its first bytes only (no full copy)."""
HASH_FACTOR = 16
"""Up to this multiple of the size limit an oversized message is hashed whole."""
SEQ_BASE = 1 << 40
"""Intake parses are numbered from here (the node numbers its own jobs from 1)."""


@dataclass(frozen=True)
class IntakeSettings:
    """What the intake parses with: the node's settings, numbered, and ids to skip."""

    version: int
    settings: SupervisorSettings
    skip: frozenset[str] = field(default_factory=frozenset)
    """Documents whose parse timed out (the restarted worker must not hang on them again)."""


@dataclass(frozen=True)
class IntakeSpec:
    """Where the intake subscribes: its node name and namespace, the resolved topics."""

    node_name: str
    namespace: str
    mission_topic: str
    path_topic: str
    settings: IntakeSettings


@dataclass(frozen=True)
class IntakeResult:
    """A parse of a received sample; ``superseded`` samples were dropped before it."""

    version: int
    result: ParseResult
    superseded: int
    stamp: int = 0
    """The sample's DDS source timestamp, ns (:func:`sample_stamp`)."""


@dataclass(frozen=True)
class IntakeRejected:
    """A sample rejected before parsing (too large, not a String)."""

    mid: str
    reason: str
    superseded: int = 0
    stamp: int = 0
    """The sample's DDS source timestamp, ns (0: not a sample's, e.g. a parse timeout)."""


@dataclass(frozen=True)
class IntakeUp:
    """The intake's subscriptions exist (the node may drop its own early ones)."""


@dataclass(frozen=True)
class IntakeMatched:
    """The intake's ``kind`` ("mission"/"path") reader has matched ``count`` writers."""

    kind: str
    count: int


@dataclass(frozen=True)
class IntakeBusy:
    """The intake started parsing ``mid`` at ``since`` (time.monotonic), or ended ("")."""

    mid: str
    source: str
    since: float


def sample_stamp(info: dict) -> int:
    """The DDS source timestamp (ns) of a sample, from rclpy's message info.

    Set by the writer, so the same sample taken by two subscriptions (the node's early
    ones and the intake's) has the same stamp, and a document sent again has a new one:
    with the document id it tells a second copy from a new sample
    (:meth:`~liepc_guidance.ros.early_intake.EarlyIntake.first`).
    """
    return int(info.get("source_timestamp", 0))


def oversized(raw: bytes, limit: int, what: str) -> IntakeRejected | None:
    """The rejection of a message larger than ``limit`` bytes (None if it is not).

    Identified like any document up to ``HASH_FACTOR`` times the limit; beyond, by the
    hash of its first ``ID_PREFIX`` bytes only.
    """
    if len(raw) <= limit:
        return None
    if len(raw) <= HASH_FACTOR * limit:
        try:
            mid = mission_id(string_from_cdr(raw) if what == "mission" else raw)
        except ValueError:
            mid = mission_id(raw)
    else:
        mid = mission_id(raw[:ID_PREFIX])
    return IntakeRejected(mid, f"{what} message is {len(raw)} bytes, limit {limit} "
                               "(not decoded)")


def screen(kind: str, raw: bytes, settings: SupervisorSettings) -> bytes | IntakeRejected:
    """The payload to parse (a document, or a serialized Path), or its rejection."""
    limit = settings.limits.max_bytes
    if kind == "path":   # the same byte limit as a document (1000 poses are about 80 KB)
        return oversized(raw, limit, "mission/path") or raw
    too_big = oversized(raw, limit + CDR_OVERHEAD, "mission")
    if too_big is not None:
        return too_big
    try:
        return string_from_cdr(raw)
    except ValueError as exc:
        return IntakeRejected(mission_id(raw), f"undecodable mission message: {exc}")


class MissionIntake:
    """The worker process's rclpy node for ``mission`` and ``mission/path`` (see module).

    ``send`` (thread-safe) delivers results to the guidance node.
    """

    def __init__(self, spec: IntakeSpec, send: Callable[[object], None]) -> None:
        self.spec, self._send = spec, send
        self._settings = spec.settings
        self._lock = threading.Condition()
        self._waiting: tuple[str, bytes, int] | None = None
        self._superseded = 0
        self._seq = SEQ_BASE

    def update(self, settings: IntakeSettings) -> None:
        """New settings from the node (used from the next sample on)."""
        with self._lock:
            self._settings = settings

    def start(self) -> None:
        """Start the node's spin thread and the parse thread (daemons)."""
        threading.Thread(target=self._spin, name="intake-spin", daemon=True).start()
        threading.Thread(target=self._parse_loop, name="intake-parse", daemon=True).start()

    # -- DDS side ------------------------------------------------------------------------------
    def _spin(self) -> None:
        import rclpy
        from nav_msgs.msg import Path
        from rclpy.event_handler import SubscriptionEventCallbacks
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from liepc_guidance.ros.qos import subscription_qos

        context = rclpy.Context()
        rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node(self.spec.node_name, namespace=self.spec.namespace,
                                 context=context, start_parameter_services=False)

        def subscribe(kind: str, msg_type, topic: str, spec: interfaces.TopicSpec) -> None:
            # The matched counts tell the node when its own subscriptions may close.
            events = SubscriptionEventCallbacks(
                use_default_callbacks=False,
                matched=lambda e: self._send(IntakeMatched(kind, e.current_count)))
            node.create_subscription(msg_type, topic,
                                     lambda raw, info: self._on_sample(kind, raw, info),
                                     subscription_qos(spec), raw=True, event_callbacks=events)

        subscribe("mission", String, self.spec.mission_topic, interfaces.MISSION)
        subscribe("path", Path, self.spec.path_topic, interfaces.MISSION_PATH)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        self._send(IntakeUp())
        while context.ok():
            executor.spin_once(timeout_sec=0.5)

    def _on_sample(self, kind: str, raw: bytes, info: dict) -> None:
        with self._lock:
            settings = self._settings
        screened, stamp = screen(kind, raw, settings.settings), sample_stamp(info)
        if isinstance(screened, IntakeRejected):
            with self._lock:
                superseded, self._superseded = self._superseded, 0
            self._send(IntakeRejected(screened.mid, screened.reason, superseded, stamp))
            return
        with self._lock:
            if self._waiting is not None:
                self._superseded += 1
            self._waiting = (kind, screened, stamp)
            self._lock.notify()

    # -- parsing ---------------------------------------------------------------------------------
    def _parse_loop(self) -> None:
        source = {"mission": "mission", "path": "mission/path"}
        while True:
            with self._lock:
                while self._waiting is None:
                    self._lock.wait()
                (kind, payload, stamp), self._waiting = self._waiting, None
                settings, superseded, self._superseded = self._settings, self._superseded, 0
                self._seq += 1
                seq = self._seq
            mid = mission_id(payload)
            if mid in settings.skip:
                continue   # its parse timed out before: the node rejected it then
            self._send(IntakeBusy(mid, source[kind], time.monotonic()))
            result = run_job(ParseJob(seq, kind, payload, settings.settings, source[kind]))
            self._send(IntakeResult(settings.version, result, superseded, stamp))
            self._send(IntakeBusy("", "", time.monotonic()))

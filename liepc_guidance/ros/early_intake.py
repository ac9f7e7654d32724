"""The guidance node's own mission subscriptions until its worker's intake is up (issue 16).

The parse worker's intake (:mod:`liepc_guidance.ros.mission_intake`) subscribes ``mission``
and ``mission/path`` 1-3 s after the node starts (the worker's imports, its DDS
participant): a *volatile* mission published in that window was missed. So the node
subscribes both topics itself, raw, from its start until ``OVERLAP`` seconds after the
intake reported :class:`~liepc_guidance.ros.mission_intake.IntakeUp` (time for DDS to
match the intake with the publishers). A sample taken here is only size-checked and
unwrapped (:func:`~liepc_guidance.ros.mission_intake.screen`, no YAML, no Path
deserialised) on the node's thread, never the control path's, and parsed by the worker as
a job of the node. During the overlap a sample may arrive on both ways (a latched one
always does): :meth:`EarlyIntake.first` lets the first result of a document through and
drops the other way's.

Where we lose: a 100 MB sample in this window is still reassembled and copied into the
node's process (rclpy's raw take) before its size is checked.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from std_msgs.msg import String

from liepc_guidance import interfaces
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros.mission_intake import IntakeRejected, screen
from liepc_guidance.ros.qos import subscription_qos
from liepc_guidance.ros.runtime import NO_SUBSCRIPTION_EVENTS

OVERLAP = 2.0
"""Seconds the node's subscriptions outlive the intake's start (discovery, matching)."""
DEDUPE = 30.0
"""Seconds after that during which results that arrive both ways are still matched up
(a parse started in the overlap may end late)."""
SOURCES = {"mission": "mission", "path": "mission/path"}


class EarlyIntake:
    """Raw ``mission`` and ``mission/path`` subscriptions of ``node`` (see the module).

    ``settings()``: the settings in force; ``submit(kind, payload, source)`` hands a
    screened sample to the worker; ``reject(message)`` a sample refused before parsing
    (called on the node's thread, like every callback here).
    """

    def __init__(self, node, settings: Callable[[], SupervisorSettings],
                 submit: Callable[[str, bytes, str], None],
                 reject: Callable[[IntakeRejected], None]) -> None:
        self._node, self._settings = node, settings
        self._submit, self._reject = submit, reject
        t = interfaces
        self._subs = [
            node.create_subscription(String, t.MISSION.name,
                                     lambda raw: self._on_sample("mission", raw),
                                     subscription_qos(t.MISSION), raw=True,
                                     **NO_SUBSCRIPTION_EVENTS),
            node.create_subscription(Path, t.MISSION_PATH.name,
                                     lambda raw: self._on_sample("path", raw),
                                     subscription_qos(t.MISSION_PATH), raw=True,
                                     **NO_SUBSCRIPTION_EVENTS)]
        self._timer = None
        self._until = float("inf")     # time.monotonic() until which results are matched up
        self._seen: dict[str, str] = {}   # document id -> the way it came first
        self.taken = 0
        """Samples taken here (counted for the tests and diagnostics)."""

    @property
    def subscribed(self) -> bool:
        """True while the node's own subscriptions exist."""
        return bool(self._subs)

    def _on_sample(self, kind: str, raw: bytes) -> None:
        if not self._subs:
            return   # a sample already queued when they were destroyed
        self.taken += 1
        screened = screen(kind, raw, self._settings())
        if isinstance(screened, IntakeRejected):
            if self.first("early", screened.mid):
                self._reject(screened)
            return
        self._submit(kind, screened, SOURCES[kind])

    def intake_up(self) -> None:
        """The worker's intake is subscribed: drop ours ``OVERLAP`` s from now."""
        if self._subs and self._timer is None:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._timer = self._node.create_timer(OVERLAP, self._close, clock=steady)

    def _close(self) -> None:
        for sub in self._subs:
            self._node.destroy_subscription(sub)
        self._subs = []
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        self._until = time.monotonic() + DEDUPE

    def first(self, way: str, mid: str) -> bool:
        """False if document ``mid`` came the other ``way`` already ("early"/"intake").

        Only while the subscriptions exist and ``DEDUPE`` s after; a document sent
        again the same way is not dropped (the supervisor says it is already loaded).
        """
        if time.monotonic() > self._until:
            self._seen.clear()
            return True
        if self._seen.get(mid, way) != way:
            del self._seen[mid]
            return False
        self._seen[mid] = way
        return True

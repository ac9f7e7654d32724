"""The guidance node's own mission subscriptions until its worker's intake is up (issue 16).

The parse worker's intake (:mod:`liepc_guidance.ros.mission_intake`) subscribes ``mission``
and ``mission/path`` 1-3 s after the node starts (the worker's imports, its DDS
participant): a *volatile* mission published in that window was missed. So the node
subscribes both topics itself, raw, from its start until the intake has taken over. A
sample taken here is only size-checked and unwrapped
(:func:`~liepc_guidance.ros.mission_intake.screen`, no YAML, no Path deserialised) on the
node's thread, never the control path's, and parsed by the worker as a job of the node.

The hand-over (docs/RELIABILITY.md, "The early intake's hand-over"):

* **When to close.** A subscription that exists is not yet one that receives: a reader
  gets a writer's samples only once *it* has matched that writer, which took from 0.1 s
  to more than 2 s after the intake reported :class:`IntakeUp`. So the node's
  subscriptions stay until, for each topic, the intake's readers have matched at least
  as many writers as the node's (both counted from the readers' *matched* events; the
  intake reports its counts as :class:`IntakeMatched`), and at least ``OVERLAP`` s after
  :class:`IntakeUp`; at most ``LONGEST`` s (a writer the intake never matches).
* **Nothing queued is dropped.** The samples still queued in the node's readers when they
  close are taken first (a close timer and a sample ready in the same wait: rclpy runs
  the timer first, and the destroyed subscription's sample was gone).
* **A copy is a copy, a re-send is a mission.** During the overlap one sample may arrive
  both ways (a latched one always does): :meth:`EarlyIntake.first` drops the second copy
  of a *sample*, told by its document id and its DDS source timestamp
  (:func:`~liepc_guidance.ros.mission_intake.sample_stamp`). The same document sent again
  is a new sample and goes through (by id alone, a mission sent again within 30 s by the
  other way, after another one, was dropped without a word).

Where we lose: a 100 MB sample in this window is still reassembled and copied into the
node's process (rclpy's raw take) before its size is checked. Matched *counts* are
compared, not writers: with two writers, one matched only here and another only by the
intake, the node's subscriptions close early. A sender that leaves before the node's
readers matched its writer is lost to any subscriber (``wait_for_all_acked`` on the
sender's side tells).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from std_msgs.msg import String

from liepc_guidance import interfaces
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros.mission_intake import IntakeRejected, sample_stamp, screen
from liepc_guidance.ros.qos import subscription_qos

OVERLAP = 2.0
"""Seconds the node's subscriptions outlive the intake's start at least."""
LONGEST = 30.0
"""Seconds after the intake's start they close whatever the intake matched."""
CHECK = 0.25
"""Seconds between checks of the hand-over."""
DEDUPE = 30.0
"""Seconds after that during which samples that arrive both ways are still matched up
(a parse started in the overlap may end late)."""
SOURCES = {"mission": "mission", "path": "mission/path"}
KINDS = tuple(SOURCES)


def take_pending(sub) -> list[tuple[bytes, dict]]:
    """The (raw sample, message info) still queued in ``sub``'s reader, taken now.

    What the executor would take next (``Executor._take_subscription``), before the
    subscription is destroyed.
    """
    taken = []
    with sub.handle:
        while (sample := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
            taken.append(sample)
    return taken


class EarlyIntake:
    """Raw ``mission`` and ``mission/path`` subscriptions of ``node`` (see the module).

    ``settings()``: the settings in force; ``submit(kind, payload, source, stamp)`` hands
    a screened sample to the worker; ``reject(message)`` a sample refused before parsing
    (called on the node's thread, like every callback here). ``take`` and ``clock``
    (seconds) are replaced in tests.
    """

    def __init__(self, node, settings: Callable[[], SupervisorSettings],
                 submit: Callable[[str, bytes, str, int], None],
                 reject: Callable[[IntakeRejected], None],
                 take: Callable[[object], list[tuple[bytes, dict]]] = take_pending,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._node, self._settings = node, settings
        self._submit, self._reject = submit, reject
        self._take, self._clock = take, clock
        self._matched = {kind: 0 for kind in KINDS}          # writers our readers matched
        self._intake_matched = {kind: 0 for kind in KINDS}   # and the intake's readers
        self._subs = [self._subscribe(kind) for kind in KINDS]
        self._timer = None
        self._up = float("inf")        # when the intake reported its subscriptions
        self._until = float("inf")     # clock() until which samples are matched up
        self._seen: dict[tuple[str, int], str] = {}   # (document id, stamp) -> first way
        self._newest = 0               # source stamp of the newest sample applied, ns
        self.taken = 0
        """Samples taken here (counted for the tests and diagnostics)."""

    def _subscribe(self, kind: str):
        t = interfaces.MISSION if kind == "mission" else interfaces.MISSION_PATH
        events = SubscriptionEventCallbacks(use_default_callbacks=False,
                                            matched=lambda e: self._on_matched(kind, e))
        return kind, self._node.create_subscription(
            String if kind == "mission" else Path, t.name,
            lambda raw, info: self._on_sample(kind, raw, info),
            subscription_qos(t), raw=True, event_callbacks=events)

    @property
    def subscribed(self) -> bool:
        """True while the node's own subscriptions exist."""
        return bool(self._subs)

    def _on_matched(self, kind: str, event) -> None:
        self._matched[kind] = event.current_count

    def _on_sample(self, kind: str, raw: bytes, info: dict) -> None:
        if not self._subs:
            return   # cannot happen (destroyed subscriptions are not taken): defensive
        self.taken += 1
        stamp = sample_stamp(info)
        screened = screen(kind, raw, self._settings())
        if isinstance(screened, IntakeRejected):
            if self.first("early", screened.mid, stamp):
                self._reject(screened)
            return
        self._submit(kind, screened, SOURCES[kind], stamp)

    def intake_up(self) -> None:
        """The worker's intake is subscribed: hand over (see the module)."""
        if self._subs and self._timer is None:
            self._up = self._clock()
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._timer = self._node.create_timer(CHECK, self.check, clock=steady)

    def intake_matched(self, kind: str, count: int) -> None:
        """The intake's ``kind`` reader has matched ``count`` writers."""
        self._intake_matched[kind] = count

    def check(self) -> None:
        """Close the node's subscriptions once the intake has taken over (timer)."""
        age = self._clock() - self._up
        if age >= LONGEST or (age >= OVERLAP and all(
                self._intake_matched[kind] >= self._matched[kind] for kind in KINDS)):
            self._close()

    def _close(self) -> None:
        for kind, sub in self._subs:
            for raw, info in self._take(sub):   # queued: taken, not destroyed with it
                self._on_sample(kind, raw, info)
        for _, sub in self._subs:
            self._node.destroy_subscription(sub)
        self._subs = []
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        self._until = self._clock() + DEDUPE

    def in_order(self, stamp: int) -> bool:
        """False if a sample sent after this one (a later source ``stamp``) was applied.

        A sample taken here waits for the worker's start while the intake may parse a
        newer one: applied in arrival order, the older document would replace the newer.
        Call for a parsed sample about to be applied (after :meth:`first`); True records
        it as the newest. Only while the subscriptions exist and ``DEDUPE`` s after (one
        host's clock: the samples of that window); stamp 0 (none) always passes.
        """
        if stamp <= 0 or self._clock() > self._until:
            return True
        if stamp < self._newest:
            return False
        self._newest = stamp
        return True

    def first(self, way: str, mid: str, stamp: int) -> bool:
        """False if this sample (document ``mid``, source ``stamp``) came the other way.

        ``way``: "early" or "intake". Only while the subscriptions exist and ``DEDUPE`` s
        after; a sample of the same document sent again has another stamp and passes
        (the supervisor says it is already loaded, or applies it again after another).
        """
        if self._clock() > self._until:
            self._seen.clear()
            return True
        key = (mid, stamp)
        if self._seen.get(key, way) != way:
            del self._seen[key]
            return False
        self._seen[key] = way
        return True

"""The node's early mission subscriptions (ros/early_intake.py) without DDS: a fake node.

The hand-over to the worker's intake is driven here with scripted interleavings (a fake
node, a fake clock, the samples still queued in a reader); the DDS side (a mission sent
before the worker's intake is up) is in test_safety.py.
"""

import pytest

pytest.importorskip("rclpy")

from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros import early_intake
from liepc_guidance.ros.early_intake import EarlyIntake
from liepc_guidance.ros.mission_intake import IntakeMatched, IntakeUp
from liepc_guidance.ros.parse_worker import READY, ParseWorker

GOOD = b"name: real\nlegs:\n  - type: waypoints\n    waypoints: [[1000, 0, 0]]\n"
OTHER = GOOD + b"# another\n"


def cdr(payload: bytes) -> bytes:
    raw = b"\x00\x01\x00\x00" + (len(payload) + 1).to_bytes(4, "little") + payload + b"\x00"
    return raw + b"\x00" * (-len(raw) % 4)


def info(stamp: int) -> dict:
    return {"source_timestamp": stamp, "received_timestamp": stamp + 1000}


class Matched:
    def __init__(self, count):
        self.current_count = count


class FakeNode:
    """Subscriptions by topic (callback, matched-event callback, queued samples)."""

    def __init__(self):
        self.subs, self.timers = {}, []

    def create_subscription(self, kind, topic, callback, qos, **kwargs):
        assert kwargs["raw"] is True        # never deserialised on the node's thread
        self.subs[topic] = {"callback": callback, "queued": [],
                            "matched": kwargs["event_callbacks"].matched}
        return topic

    def destroy_subscription(self, sub):
        self.subs[sub]["queued"].clear()    # a destroyed reader's samples are gone
        del self.subs[sub]

    def create_timer(self, period, callback, clock=None):
        self.timers.append((period, callback))
        return callback

    def destroy_timer(self, timer):
        self.timers = [t for t in self.timers if t[1] is not timer]

    def take(self, topic):
        """What the executor would take next from the reader (early_intake.take_pending)."""
        queued, self.subs[topic]["queued"] = self.subs[topic]["queued"], []
        return queued

    def deliver(self, topic, raw, stamp):
        """A sample arrives and the executor takes it."""
        self.subs[topic]["callback"](raw, info(stamp))


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def make():
    node, clock, submitted, rejected = FakeNode(), Clock(), [], []
    early = EarlyIntake(node, SupervisorSettings, lambda *a: submitted.append(a),
                        rejected.append, take=node.take, clock=clock)
    return node, clock, early, submitted, rejected


def test_samples_are_screened_and_handed_to_the_worker_until_the_intake_is_up():
    node, clock, early, submitted, rejected = make()
    assert set(node.subs) == {"mission", "mission/path"}
    node.deliver("mission", cdr(GOOD), 7)
    assert submitted == [("mission", GOOD, "mission", 7)]   # with its source stamp
    limit = SupervisorSettings().limits.max_bytes
    node.deliver("mission", cdr(b"x" * (limit + 100)), 8)  # too large: rejected, not parsed
    assert len(submitted) == 1 and "not decoded" in rejected[0].reason
    early.intake_up()
    (period, check), = node.timers
    assert period == early_intake.CHECK and early.subscribed
    clock.now += early_intake.OVERLAP
    check()                                               # nothing matched either side
    assert node.subs == {} and node.timers == [] and not early.subscribed


def test_a_sample_still_queued_when_the_subscriptions_close_is_taken():
    """The close timer and a sample ready in the same wait: rclpy runs the timer first.

    Before the fix the subscription was destroyed with the sample in its reader (and an
    intake that had not matched that writer yet never got it): the mission was lost.
    """
    node, clock, early, submitted, _ = make()
    early.intake_up()
    clock.now += early_intake.OVERLAP
    node.subs["mission"]["queued"].append((cdr(GOOD), info(42)))   # arrived, not taken
    node.timers[0][1]()                                            # the timer goes first
    assert not early.subscribed
    assert submitted == [("mission", GOOD, "mission", 42)]


def test_the_subscriptions_stay_until_the_intake_matched_the_writers():
    """IntakeUp says the intake's readers exist, not that they receive.

    Before the fix the node's subscriptions closed 2 s after IntakeUp whatever the intake
    had matched: a volatile sample published after that, before the intake's reader
    matched its writer, reached no one.
    """
    node, clock, early, submitted, _ = make()
    node.subs["mission"]["matched"](Matched(1))        # the sender's writer, matched here
    early.intake_up()
    check = node.timers[0][1]
    clock.now += early_intake.OVERLAP + 1.0
    check()
    assert early.subscribed                            # the intake has not matched it yet
    node.deliver("mission", cdr(GOOD), 5)              # so a sample sent now is taken here
    assert [s[3] for s in submitted] == [5]
    early.intake_matched("mission", 1)
    check()
    assert not early.subscribed                        # now the intake takes over
    # A writer the intake never matches does not keep them for ever.
    node, clock, early, _, _ = make()
    node.subs["mission/path"]["matched"](Matched(2))
    early.intake_up()
    clock.now += early_intake.LONGEST - 0.1
    node.timers[0][1]()
    assert early.subscribed
    clock.now += 0.2
    node.timers[0][1]()
    assert not early.subscribed


def test_a_sample_arriving_both_ways_is_applied_once():
    _, clock, early, _, _ = make()
    a, b = mission_id(GOOD), mission_id(OTHER)
    assert early.first("early", a, 1) and not early.first("intake", a, 1)  # the intake's copy
    assert early.first("intake", b, 2) and not early.first("early", b, 2)  # either order
    assert early.first("intake", b, 3) and early.first("intake", b, 4)     # sent again


def test_a_document_sent_again_the_other_way_after_another_is_applied():
    """A, then B, then A again: the second A is a new sample, not a copy of the first.

    Before the fix the copies were matched up by document id alone: the second A (sent
    again by the operator within the 30 s window) was dropped without a status, and the
    aircraft flew on with B.
    """
    node, clock, early, _, _ = make()
    a, b = mission_id(GOOD), mission_id(OTHER)
    assert early.first("early", a, 10)       # A taken here
    assert early.first("intake", b, 20)      # B, sent later, taken by the intake only
    assert early.first("intake", a, 30)      # A sent again: applied
    assert not early.first("intake", a, 10)  # the intake's late copy of the first A


def test_an_older_sample_is_not_applied_after_a_newer_one():
    """A taken here waits for the worker's start; B, sent later, comes back first.

    Applied in arrival order (before), A replaced B. Now A is dropped as superseded
    while the samples of the hand-over window are compared (their source stamps); after
    the window every result applies.
    """
    node, clock, early, _, _ = make()
    a, b = mission_id(GOOD), mission_id(OTHER)
    assert early.first("intake", b, 20) and early.in_order(20)   # B applied first
    assert early.first("early", a, 10)                           # not a copy of B...
    assert not early.in_order(10)                                # ...but sent before it
    assert early.in_order(30) and early.in_order(0)              # newer; no stamp
    early.intake_up()
    (_, check), = node.timers
    clock.now += early_intake.OVERLAP
    check()                                                      # subscriptions closed
    assert not early.in_order(25)                                # still in the window
    clock.now += early_intake.DEDUPE + 1.0
    assert early.in_order(5)                                     # after it: one way only


def test_intake_messages_before_ready_are_not_a_failed_start():
    """The intake's threads start before the worker sends READY: IntakeUp may come first.

    Before the fix any first message but READY counted as a failed start: the worker
    was killed and restarted, with the intake's sample it may already have taken.
    """
    got = []

    class Conn:
        def __init__(self, messages):
            self.messages = list(messages)

        def poll(self, timeout):
            return bool(self.messages)

        def recv(self):
            return self.messages.pop(0)

    class Priority:
        def update(self, age):
            pass

        def cpu(self):
            return 0.0

    worker = ParseWorker(got.append)          # not started: its start-up is scripted
    worker._conn = Conn([IntakeUp(), IntakeMatched("mission", 1), READY])
    worker.priority, worker._started_at = Priority(), 0.0
    assert worker._await_ready()
    assert got == [IntakeUp(), IntakeMatched("mission", 1)]

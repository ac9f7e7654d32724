"""The node's early mission subscriptions (ros/early_intake.py) without DDS: a fake node.

The DDS side (a mission sent before the worker's intake is up) is in test_safety.py.
"""

import pytest

pytest.importorskip("rclpy")

from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros import early_intake
from liepc_guidance.ros.early_intake import EarlyIntake

GOOD = b"name: real\nlegs:\n  - type: waypoints\n    waypoints: [[1000, 0, 0]]\n"


def cdr(payload: bytes) -> bytes:
    raw = b"\x00\x01\x00\x00" + (len(payload) + 1).to_bytes(4, "little") + payload + b"\x00"
    return raw + b"\x00" * (-len(raw) % 4)


class FakeNode:
    def __init__(self):
        self.subs, self.timers = [], []

    def create_subscription(self, kind, topic, callback, qos, **kwargs):
        assert kwargs["raw"] is True        # never deserialised on the node's thread
        self.subs.append((topic, callback))
        return topic

    def destroy_subscription(self, sub):
        self.subs = [s for s in self.subs if s[0] != sub]

    def create_timer(self, period, callback, clock=None):
        self.timers.append((period, callback))
        return callback

    def destroy_timer(self, timer):
        self.timers = [t for t in self.timers if t[1] is not timer]


def make():
    node, submitted, rejected = FakeNode(), [], []
    early = EarlyIntake(node, SupervisorSettings, lambda *a: submitted.append(a),
                        rejected.append)
    return node, early, submitted, rejected


def test_samples_are_screened_and_handed_to_the_worker_until_the_intake_is_up():
    node, early, submitted, rejected = make()
    on = dict(node.subs)
    assert set(on) == {"mission", "mission/path"}
    on["mission"](cdr(GOOD))
    assert submitted == [("mission", GOOD, "mission")]
    limit = SupervisorSettings().limits.max_bytes
    on["mission"](cdr(b"x" * (limit + 100)))             # too large: rejected, not parsed
    assert len(submitted) == 1 and "not decoded" in rejected[0].reason
    early.intake_up()
    (period, close), = node.timers
    assert period == early_intake.OVERLAP and early.subscribed
    close()                                               # the overlap is over
    assert node.subs == [] and node.timers == [] and not early.subscribed
    on["mission"](cdr(GOOD + b"# late\n"))                # queued before: ignored
    assert len(submitted) == 1


def test_a_document_arriving_both_ways_is_applied_once():
    _, early, _, _ = make()
    a, b = mission_id(GOOD), mission_id(GOOD + b"# b\n")
    assert early.first("early", a) and not early.first("intake", a)   # the intake's copy
    assert early.first("intake", b) and not early.first("early", b)   # either order
    assert early.first("intake", b) and early.first("intake", b)      # sent again: applied

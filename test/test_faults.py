"""Faults and hostile input against the real nodes (separate processes, real DDS, loopback).

Each scenario checks the same four things: the node keeps running, every command it
publishes is finite and within the bounds, what it refused is reported (status reason or
a diagnostics counter), and the running mission is unchanged unless a valid one replaced
it. docs/RELIABILITY.md lists every row and the test that shows it.

The test process plays the missing parts with rclpy: it publishes crafted odometry and
missions (also raw CDR, for bytes a ``String`` cannot hold) and reads ``cmd``,
``mission/status``, ``guidance/reference`` and ``/diagnostics``. Every test has its own
namespace; the session has its own ROS_DOMAIN_ID (conftest.py). Timeouts are generous
and no assertion is on timing beyond "within seconds".
"""

import math
import os
import signal
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml

from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.ros.conversions import fill_odometry, status_from_msg, status_to_msg

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped, Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from node_processes import NodeClient, Proc, node_processes, own_node  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from liepc_guidance import interfaces as topics  # noqa: E402
from liepc_guidance.ros.qos import publisher_qos, subscription_qos  # noqa: E402

pytestmark = pytest.mark.ros
CONFIG = Path(__file__).resolve().parent.parent / "config"
BANK_MAX = math.radians(80.0)
GAMMA_RATE_MAX = math.radians(30.0)
# Far away, so that no mission here completes by accident while it is being attacked.
FAR_DOC = "name: far\nlegs:\n  - type: waypoints\n    waypoints: [[20000, 0, 0]]\n"
DEEP = 5000
"""Reader history of the observed data topics: this observer must not lose commands."""


# -- processes -----------------------------------------------------------------------------------


@pytest.fixture
def procs(tmp_path):
    """Start node processes; all are stopped (SIGINT, then SIGKILL) at the end."""
    # reliable odometry, as these tests' plant and the lockstep runs (the node's best-effort
    # default is tested in test_guidance_interfaces.py)
    yield from node_processes(tmp_path, CONFIG, {"odom_qos": "reliable"})


# -- the test's side of the wire -----------------------------------------------------------------


class Link(NodeClient):
    """Publishers and collectors of one namespace."""

    def __init__(self, node, executor, ns: str) -> None:
        self.node, self.executor, self.ns = node, executor, ns
        self.cmds: list[tuple[float, int, float, float]] = []   # (wall, stamp, x, y)
        self.statuses: list[MissionStatus] = []
        self.refs: list[tuple[float, float, float]] = []
        self.ref_stamps: list[int] = []
        self.odom_stamps: list[int] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.diagnostics_stamps: dict[str, int] = {}   # node -> header stamp, ns
        def sub(kind, spec, callback, depth=None):
            return node.create_subscription(kind, spec.resolved(ns), callback,
                                            subscription_qos(spec, depth))

        self._subs = [
            sub(Vector3Stamped, topics.CMD, self._on_cmd, DEEP),
            sub(PoseStamped, topics.REFERENCE, self._on_ref, DEEP),
            sub(Odometry, topics.ODOM, self._on_odom, DEEP),
            sub(DiagnosticStatus, topics.MISSION_STATUS,
                lambda m: self.statuses.append(status_from_msg(m))),
            sub(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag),
        ]
        self.mission_pub = self.publisher(String, topics.MISSION)
        self.path_pub = self.publisher(PathMsg, topics.MISSION_PATH)
        self._pubs = [self.mission_pub, self.path_pub]

    def publisher(self, kind, spec):
        """A publisher of ``spec`` in this namespace, with the QoS the package offers."""
        return self.node.create_publisher(kind, spec.resolved(self.ns), publisher_qos(spec))

    def _on_cmd(self, msg) -> None:
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.cmds.append((time.monotonic(), stamp, msg.vector.x, msg.vector.y))

    def _on_ref(self, msg) -> None:
        p = msg.pose.position
        self.refs.append((p.x, p.y, p.z))
        self.ref_stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)

    def _on_odom(self, msg) -> None:
        self.odom_stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name.startswith(f"/{self.ns}/"):
                node = status.name.split("/")[-1].split(":")[0]
                self.diagnostics[node] = {kv.key: kv.value for kv in status.values}
                self.diagnostics_stamps[node] = (msg.header.stamp.sec * 10**9
                                                 + msg.header.stamp.nanosec)

    def odometry_publisher(self):
        pub = self.publisher(Odometry, topics.ODOM)
        self._pubs.append(pub)
        self.spin_until(lambda: pub.get_subscription_count() > 0, 20, "an odom subscriber")
        return pub

    def status_of(self, mid: str, states=None) -> MissionStatus | None:
        return next((s for s in reversed(self.statuses) if s.mission_id == mid
                     and (states is None or s.state in states)), None)

    def counter(self, node: str, key: str) -> int:
        return int(self.diagnostics.get(node, {}).get(key, "-1"))

    def fresh_counters(self, node: str, timeout: float = 10.0) -> dict[str, int]:
        """Counters from a diagnostics message published after this call.

        Judged by the message's header stamp (the node takes it before its counters, on
        this machine's clock), not by its arrival: a message the node built before the
        call can still be taken here after it (it waited in this reader's queue while a
        later ``cmd`` was taken; seen on a loaded machine as a bad sample not counted).
        """
        since = time.time_ns()
        self.diagnostics.pop(node, None)
        self.spin_until(lambda: self.diagnostics_stamps.get(node, 0) >= since, timeout,
                        f"{node} diagnostics")
        return {k: int(v) for k, v in self.diagnostics[node].items() if v.lstrip("-").isdigit()}

    def send(self, document: str) -> str:
        self.mission_pub.publish(String(data=document))
        return mission_id(document.encode("utf-8"))

    def send_raw(self, payload: bytes) -> str:
        """Publish a std_msgs/String whose bytes are ``payload`` exactly (may be non-UTF-8)."""
        size = len(payload) + 1
        cdr = b"\x00\x01\x00\x00" + size.to_bytes(4, "little") + payload + b"\x00"
        self.mission_pub.publish(cdr + b"\x00" * (-len(cdr) % 4))
        return mission_id(payload)

    def send_path(self, msg: PathMsg) -> None:
        """Publish a mission/path (a path that yields no document has no defined id)."""
        self.path_pub.publish(msg)



@pytest.fixture(scope="module")
def ros_node():
    yield from own_node("test_faults")


@pytest.fixture
def link(ros_node):
    lk = Link(*ros_node, f"f{uuid.uuid4().hex[:8]}")
    yield lk
    lk.close()


def odom(t_ns: int, state, frame: str = "map") -> Odometry:
    msg = Odometry()
    msg.header.frame_id = frame
    msg.child_frame_id = "base_link"
    s = np.asarray(state, dtype=float)
    v = 150.0 * np.array([math.cos(s[3]), math.sin(s[3]), s[4]])
    fill_odometry(msg, t_ns, s, 0.0, v)
    return msg


def straight(t_ns: int) -> list[float]:
    """The state of an aircraft flying east at 150 m/s, level, at time t."""
    return [150.0 * t_ns * 1e-9, 0.0, 500.0, 0.0, 0.0]


def start_guidance(procs, link, **params) -> Proc:
    """A guidance node; returns once its first status (idle or resumed) arrived."""
    n = len(link.statuses)
    proc = procs("liepc_guidance.ros.guidance_node", link.ns, **params)
    link.spin_until(lambda: len(link.statuses) > n, 30, "the guidance node's first status")
    return proc


def assert_bounded(cmds) -> None:
    for _, _, x, y in cmds:
        assert math.isfinite(x) and abs(x) <= BANK_MAX + 1e-9, x
        assert math.isfinite(y) and abs(y) <= GAMMA_RATE_MAX + 1e-9, y


def accept(link, pub, document: str, t_ns: int) -> str:
    """Send a mission and one odometry; return its id once it is active."""
    mid = link.send(document)
    link.spin_until(lambda: link.status_of(mid) is not None, 15, "acceptance")
    pub.publish(odom(t_ns, straight(t_ns)))
    link.spin_until(lambda: link.status_of(mid, ("active",)) is not None, 15, "active")
    return mid


class Flight:
    """Crafted odometry along a straight line at ``rate`` Hz, as long as asked."""

    def __init__(self, link, pub, rate: float = 50.0, t0_ns: int = 10**9) -> None:
        self.link, self.pub, self.dt, self.t = link, pub, round(1e9 / rate), t0_ns

    def fly(self, seconds: float) -> None:
        for _ in range(max(1, round(seconds * 1e9 / self.dt))):
            self.t += self.dt
            self.pub.publish(odom(self.t, straight(self.t)))
            self.link.spin_for(self.dt * 1e-9)


# -- odometry ------------------------------------------------------------------------------------


@pytest.fixture
def echo(link, tmp_path):
    """The bench's echo (odom -> ``echo_cmd``, same stamp, nothing else) in ``link.ns``.

    Yields the stamps it answered: a reference taken side by side with the guidance node,
    same reader QoS (reliable, keep last 50), same machine, same minute. Message objects,
    not ``--raw``: per step it costs about what the guidance's step does (274 against
    384 us, docs "session 7" bench), so it loses about as much to a loaded machine.
    """
    import sys
    stamps: list[int] = []
    argv = [sys.executable, "-m", "liepc_guidance.tools.bench.echo_node",
            "--ros-args", "-r", f"__ns:=/{link.ns}", "-r", "cmd:=echo_cmd"]
    proc = Proc(argv, tmp_path / "echo.log")
    sub = link.node.create_subscription(
        Vector3Stamped, f"/{link.ns}/echo_cmd",
        lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        subscription_qos(topics.CMD, DEEP))
    link._subs.append(sub)
    link.spin_until(lambda: sub.get_publisher_count() > 0, 30, "the echo")
    yield stamps
    proc.stop()
    assert "Traceback" not in proc.output(), proc.output()[-3000:]


def test_odometry_burst_at_1khz_is_answered_in_order_and_bounded(procs, link, echo):
    start_guidance(procs, link, stale_odometry_timeout=5.0)
    pub = link.odometry_publisher()
    accept(link, pub, FAR_DOC, 10**9)
    link.spin_until(lambda: pub.get_subscription_count() >= 3, 20, "the echo's odom reader")
    before = link.fresh_counters("guidance_node")
    e0 = len(echo)
    sent, n0 = [], len(link.cmds)
    t = 10**9
    start = time.monotonic()
    for k in range(2000):                       # 2 s of odometry at 1 kHz (1 ms stamps)
        t += 1_000_000
        pub.publish(odom(t, straight(t)))
        sent.append(t)
        while time.monotonic() < start + (k + 1) * 1e-3:
            link.executor.spin_once(timeout_sec=0.0)
    link.spin_for(1.0)
    after = link.fresh_counters("guidance_node")
    cmds = link.cmds[n0:]
    stamps = [c[1] for c in cmds]
    received = after["odom_received"] - before["odom_received"]
    published = after["commands_published"] - before["commands_published"]
    reference = len(echo) - e0
    print(f"burst: {len(sent)} sent, {received} received by the node, {published} answered, "
          f"{len(cmds)} commands seen here; the echo answered {reference} "
          f"(load {os.getloadavg()[0]:.1f})")
    # Every message it took was answered (a backlog older than odom_max_age is not taken).
    late = after["odom_dropped_late"] - before["odom_dropped_late"]
    # Throughput: half of what the echo beside it answered (2000 of 2000 quiet). On a
    # loaded machine a reader that cannot run loses what overflows its history (keep last
    # 50) whatever it does; the echo, with the same reader and nothing to do, measures how
    # much of the burst this machine let a node take in this minute.
    floor = 0.5 * min(len(sent), reference)
    assert published == received - late >= floor - late
    assert len(cmds) >= floor
    assert stamps == sorted(set(stamps)) and set(stamps) <= set(sent)
    assert_bounded(cmds)
    # No backlog afterwards: a new odometry is answered at once.
    t += 20_000_000
    pub.publish(odom(t, straight(t)))
    link.spin_until(lambda: link.cmds[-1][1] == t, 5, "the answer after the burst")


def test_undecodable_and_bad_odometry_bytes_are_counted_and_the_next_one_answered(procs, link):
    # The node takes odometry as raw CDR (liepc_guidance.cdr): bytes that are no Odometry
    # (truncated, garbage), a wrong frame or a NaN must be dropped with their reason and
    # cost no answer to the valid message after them.
    from rclpy.serialization import serialize_message
    start_guidance(procs, link, stale_odometry_timeout=5.0)
    pub = link.odometry_publisher()
    t = 10**9
    accept(link, pub, FAR_DOC, t)
    before = link.fresh_counters("guidance_node")
    good = serialize_message(odom(t + 20_000_000, straight(t + 20_000_000)))
    nan_state = straight(t + 40_000_000)
    nan_state[1] = math.nan
    for raw in (good[:100], b"\x00\x01\x00\x00" + bytes(range(256)),
                serialize_message(odom(t + 30_000_000, straight(t + 30_000_000), "odom")),
                serialize_message(odom(t + 40_000_000, nan_state))):
        pub.publish(raw)
    t += 60_000_000
    pub.publish(odom(t, straight(t)))
    link.spin_until(lambda: link.cmds and link.cmds[-1][1] == t, 10, "the answer after them")
    after = link.fresh_counters("guidance_node")
    assert after["odom_dropped_undecodable"] - before["odom_dropped_undecodable"] == 2
    assert after["odom_dropped_wrong_frame"] - before["odom_dropped_wrong_frame"] == 1
    assert after["odom_dropped_not_finite"] - before["odom_dropped_not_finite"] == 1
    assert all(math.isfinite(c[2]) and math.isfinite(c[3]) for c in link.cmds)


# -- missions ------------------------------------------------------------------------------------


def alias_bomb() -> str:
    rows = ["  - &a [" + ", ".join(["1"] * 20) + "]"]
    rows += [f"  - &{n} [" + ", ".join([f"*{p}"] * 20) + "]" for p, n in zip("abcde", "bcdef",
                                                                            strict=True)]
    return "legs: [{type: waypoints, waypoints: [[1, 2, 3]]}]\ndescription:\n" + "\n".join(rows)


HOSTILE_MISSIONS = {
    # name: (payload, a word the rejection reason must contain)
    "huge": (("name: big\ndescription: '" + "x" * 300_000 + "'\nlegs: []\n").encode(), "bytes"),
    "deep": (("legs: " + "[" * 60 + "]" * 60).encode(), "deeper"),
    "thousands_of_waypoints": (yaml.safe_dump({"legs": [{"type": "waypoints", "waypoints": [
        [float(i), 0.0, 0.0] for i in range(1, 3001)]}]}).encode(), "3000"),
    "non_utf8": (b"name: \xff\xfe\xfd\nlegs: [{type: waypoints, waypoints: [[1, 2, 3]]}]\n",
                 "UTF-8"),
    "binary_garbage": (bytes(range(1, 256)) * 4, "UTF-8"),
    "not_yaml": (b"legs: [{type: waypoints, waypoints: [[1, 2, 3]]", "neither"),
    "not_a_mapping": (b"- just\n- a list\n", "mapping"),
    "empty": (b"", "empty"),
    "alias_bomb": (alias_bomb().encode(), "values"),
    "python_tag": (b"legs: !!python/object/apply:os.system ['true']\n", "neither"),
    "nan_waypoint": (b'{"legs": [{"type": "waypoints", "waypoints": [[NaN, 0, 0]]}]}', "finite"),
    "too_far": (b"legs: [{type: waypoints, waypoints: [[1.0e+9, 0, 0]]}]", "limit"),
    "loiter_too_tight": (b"legs: [{type: loiter, pattern: circle, center: [0, 0], radius: 50,"
                         b" altitude: 0}]", "R_min"),
    "unknown_field": (b"legs: [{type: waypoints, waypoints: [[1, 2, 3]], speed: 9000}]",
                      "unknown"),
}


def bad_paths() -> dict[str, tuple[PathMsg, str]]:
    """mission/path messages the node must refuse, with a word of the reason."""
    out = {"empty": (PathMsg(), "no poses")}
    out["empty"][0].header.frame_id = "map"
    for name, frame, value in (("nan", "map", math.nan), ("inf", "map", math.inf),
                               ("wrong_frame", "odom", 100.0)):
        msg = PathMsg()
        msg.header.frame_id = frame
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = 1000.0, value
        msg.poses = [pose]
        out[name] = (msg, "NaN" if frame == "map" else "frame")
    return out


def test_hostile_missions_are_rejected_while_the_running_one_flies_on(procs, link):
    start_guidance(procs, link, stale_odometry_timeout=5.0)
    pub = link.odometry_publisher()
    running = accept(link, pub, FAR_DOC, 10**9)
    flight = Flight(link, pub)
    flight.fly(0.2)
    n0 = len(link.cmds)
    attacks = [(name, lambda p=payload: link.send_raw(p), word)
               for name, (payload, word) in HOSTILE_MISSIONS.items()]
    attacks += [(f"path_{name}", lambda m=msg: link.send_path(m), word)
                for name, (msg, word) in bad_paths().items()]
    for name, send, word in attacks:
        n_status = len(link.statuses)
        mid = send()

        def rejection(mid=mid, n_status=n_status):
            new = [s for s in link.statuses[n_status:] if s.state == "rejected"]
            return next((s for s in new if mid is None or s.mission_id == mid), None)

        deadline = time.monotonic() + 15
        while rejection() is None:  # odometry keeps flowing meanwhile
            assert time.monotonic() < deadline, f"{name} was not rejected"
            flight.fly(0.05)
        reason = rejection().reason
        assert word in reason, (name, reason)
        # The latest status describes the mission still flying.
        link.spin_until(lambda: link.statuses[-1].mission_id == running, 5, "status back")
    flight.fly(0.5)
    cmds = link.cmds[n0:]
    assert_bounded(cmds)
    gaps = np.diff([c[0] for c in cmds])
    assert gaps.max() < 2.0, f"commands stopped for {gaps.max():.2f} s during an attack"
    # Never flew anything else: every reference is the leg's carrot, on the leg towards
    # (20000, 0) (issue 13: the law tracks a carrot at a bounded look-ahead distance).
    assert all(abs(r[1]) < 1e-6 and 0.0 <= r[0] <= 20000.0 for r in link.refs), link.refs[:3]
    status = link.statuses[-1]
    assert (status.mission_id, status.state) == (running, "active")
    counters = link.fresh_counters("guidance_node")
    assert counters["missions_rejected"] == len(attacks)
    assert counters["missions_accepted"] == 1


ROUTE = {"name": "route", "legs": [{"type": "waypoints", "waypoints": [
    [3000.0, 0.0, 500.0], [3000.0, 3000.0, 500.0], [0.0, 3000.0, 500.0]]}]}


# -- processes killed ----------------------------------------------------------------------------


def test_plant_killed_and_restarted_gives_the_safe_command_then_resumes(procs, link):
    start_guidance(procs, link)                     # stale after 0.5 s, safe command at 10 Hz
    sim = procs("sim_node.sim_node", link.ns, lockstep=True, realtime_factor=2.0)
    mid = link.send(FAR_DOC)
    link.spin_until(lambda: link.status_of(mid, ("active",)) is not None, 30, "active")
    link.spin_until(lambda: len(link.cmds) > 100, 30, "100 commands")
    sim.stop(signal.SIGKILL)
    link.spin_until(lambda: link.statuses[-1].state == "stale_odometry", 10, "stale status")
    stale = link.statuses[-1]
    assert stale.mission_id == mid and stale.reason.startswith("no valid odometry for 0.5 s")
    n = len(link.cmds)
    # The safe command comes from a wall-clock timer (10 Hz), not from odometry.
    link.spin_until(lambda: len(link.cmds) >= n + 8, 15, "8 safe commands")
    safe = link.cmds[n:]
    assert all(x == 0.0 for _, _, x, _ in safe)     # wings level
    stamps = [c[1] for c in safe]
    assert stamps == sorted(set(stamps))            # stamped forward from the last odometry
    assert_bounded(safe)
    # A new plant: odometry starts again from t = 0 (a clock reset) at the initial state.
    n_odom = len(link.odom_stamps)
    procs("sim_node.sim_node", link.ns, lockstep=True, realtime_factor=2.0)
    link.spin_until(lambda: link.statuses[-1].state == "active", 30, "active again")
    assert link.statuses[-1].mission_id == mid
    assert any(s.event == "odometry back" for s in link.statuses if s.mission_id == mid)
    link.spin_until(lambda: len(link.odom_stamps) > n_odom + 50, 30, "the new plant stepping")
    new_odom = set(link.odom_stamps[n_odom:])
    answered = [c for c in link.cmds[n + len(safe):] if c[1] in new_odom]
    assert len(answered) >= 40                      # lockstep: it steps only when answered
    assert_bounded(link.cmds)
    counters = link.fresh_counters("guidance_node")
    assert counters["stale_events"] >= 1 and counters["clock_resets"] >= 1


def test_guidance_killed_and_restarted_resumes_at_the_first_unfinished_waypoint(
        procs, link, tmp_path):
    progress = tmp_path / "progress.json"
    guidance = start_guidance(procs, link, resume_file=str(progress))
    # Lockstep as fast as possible. While no guidance answers, the plant steps on its
    # own once a second with the last command held (counted as a lockstep timeout): the
    # aircraft flies on, and a restarted guidance gets fresh odometry.
    procs("sim_node.sim_node", link.ns, lockstep=True, realtime_factor=0.0,
          lockstep_timeout=1.0)
    doc = yaml.safe_dump({"name": "resume", "legs": [
        {"type": "waypoints", "waypoints": [[2000.0, 0.0, 0.0], [2000.0, 2000.0, 0.0]]},
        {"type": "waypoints", "waypoints": [[0.0, 2000.0, 0.0]]}]})
    mid = link.send(doc)
    link.spin_until(lambda: (s := link.status_of(mid, ("active",))) is not None
                    and s.waypoint == 1, 60, "waypoint 1 active")
    guidance.stop(signal.SIGKILL)
    link.statuses.clear()
    start_guidance(procs, link, resume_file=str(progress))
    link.spin_until(lambda: link.status_of(mid, ("active", "completed")) is not None, 30,
                    "the mission resumed")
    resumed = [s for s in link.statuses if s.mission_id == mid and s.state == "active"]
    assert (resumed[0].leg, resumed[0].waypoint) == (0, 1), resumed[0]
    assert "resumed at leg 0 waypoint 1" in resumed[0].event
    link.spin_until(lambda: link.status_of(mid, ("completed",)) is not None, 120,
                    "completion of the resumed mission")
    assert not any((s.leg, s.waypoint) == (0, 0) for s in link.statuses if s.mission_id == mid)
    # The plant stepped unanswered only while no guidance was running (a few seconds).
    assert 1 <= link.fresh_counters("sim_node")["lockstep_timeouts"] <= 30


def test_guidance_restarted_without_resume_file_resumes_from_relayed_progress(procs, link):
    """No resume file: the progress comes from a latched status another participant keeps.

    The dead node's own latched statuses die with it (transient-local data is held by the
    writer), so here the test plays a ground station that re-latches the last one.
    """
    # The user names the relaying ground station as a resume source (off by default: a
    # forged latched status must not skip waypoints); no resume file of its own.
    # The crafted odometry teleports to the waypoint 1 s later: the gate's kinematic
    # checks are off and a 1 s step is no new time base here.
    relayed = {"resume_file": "", "resume_from_status_history": True,
               "odom_plausibility": False, "odom_max_step": 10.0}
    first = start_guidance(procs, link, stale_odometry_timeout=5.0, **relayed)
    pub = link.odometry_publisher()
    doc = yaml.safe_dump(ROUTE)
    mid = accept(link, pub, doc, 10**9)
    pub.publish(odom(2 * 10**9, [3000.0, 0.0, 500.0, 1.57, 0.0]))   # waypoint 0 reached
    link.spin_until(lambda: link.statuses[-1].waypoint == 1, 10, "waypoint 1 active")
    # The ground station has kept the latest progress latched all along.
    relay = link.publisher(DiagnosticStatus, topics.MISSION_STATUS)
    link._pubs.append(relay)
    relay.publish(status_to_msg(link.statuses[-1]))
    first.stop(signal.SIGKILL)
    link.statuses.clear()
    start_guidance(procs, link, stale_odometry_timeout=5.0, **relayed)
    link.spin_until(lambda: link.status_of(mid, ("accepted",)) is not None, 15,
                    "the latched mission accepted")
    n = len(link.statuses)
    # Mission and progress reach the new node in either order, and before or after its
    # first odometry: it resumes at waypoint 1 either way.
    t = 3 * 10**9
    # Generous: under a loaded CI machine the relay's latched sample can take seconds to
    # be discovered (the node listens for HISTORY_WINDOW = 15 s after start-up).
    deadline = time.monotonic() + 10.0
    while not any(s.mission_id == mid and s.state == "active" and s.waypoint == 1
                  and "resumed" in s.event for s in link.statuses[n:]):  # not the relay's
        assert time.monotonic() < deadline, link.statuses[n:]
        t += 20_000_000
        pub.publish(odom(t, [3000.0, 200.0, 500.0, 1.57, 0.0]))
        link.spin_for(0.05)
    t += 20_000_000
    pub.publish(odom(t, [3000.0, 200.0, 500.0, 1.57, 0.0]))
    link.spin_until(lambda: link.cmds and link.cmds[-1][1] == t, 10, "a command")
    # The reference of that same step (its own topic: it may arrive after the command).
    link.spin_until(lambda: t in link.ref_stamps, 10, "the reference of that step")
    # Flying to waypoint 1: the reference is the carrot on the leg (3000, 0) -> (3000, 3000)
    # (ahead of the aircraft, not back towards waypoint 0), within 0.5 m of the leg's line:
    # once (a suite run under load) it was 2 cm off (x = 2999.98), not reproduced in three
    # reruns; the odometry's heading is 1.57, not pi/2 (2 cm at 25 m), a likely reading.
    x, y = link.refs[link.ref_stamps.index(t)][:2]
    assert x == pytest.approx(3000.0, abs=0.5) and 200.0 < y <= 3000.0
    assert link.statuses[-1].waypoint == 1

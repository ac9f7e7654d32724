"""Issue 16 over real DDS: stale setpoints, hostile input, odometry takeover, restarts.

Stale setpoints time out, hostile input never stalls the loop, odometry takeover attempts
do not move the aircraft, restarted nodes resume or hold.

Nodes run as separate processes (test/node_processes.py); the test process plays the
ground station and the attacker with rclpy. Gaps between commands are measured from the
DDS source timestamps of the ``cmd`` samples (message_info), with the plant's own odometry
gaps, measured the same way, as the control for stalls of the machine itself.
"""

import math
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from liepc_guidance.ros.conversions import euler_from_quaternion, stamp_to_ns

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from node_processes import NodeClient, node_processes, own_node  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from liepc_guidance.core.status import MissionStatus  # noqa: E402
from liepc_guidance.interfaces import QosSpec  # noqa: E402
from liepc_guidance.ros.conversions import status_from_msg  # noqa: E402
from liepc_guidance.ros.qos import DATA_QOS, LATCHED_QOS, STATUS_QOS, profile  # noqa: E402

pytestmark = pytest.mark.ros
CONFIG = Path(__file__).resolve().parent.parent / "config"
DEEP_QOS = profile(QosSpec(depth=5000))  # an observer that must not drop any sample


@pytest.fixture
def procs(tmp_path):
    """Start node processes; all are stopped (SIGINT, then SIGKILL) at the end."""
    yield from node_processes(tmp_path, CONFIG)


class Station(NodeClient):
    """The test's side of one namespace: what it hears (with source timestamps) and says."""

    def __init__(self, node, executor, ns: str) -> None:
        self.node, self.executor, self.ns = node, executor, ns
        self.cmds: list[tuple[int, int, float, float]] = []   # (source ns, stamp, x, y)
        self.odom: list[tuple[int, int, float, tuple]] = []   # (source ns, stamp, roll, xyz)
        self.odom_taken: list[tuple[int, int]] = []          # (source ns, taken here ns)
        self.statuses: list[MissionStatus] = []
        self.status_wall: list[int] = []                      # receipt time, ns
        self.diagnostics: dict[str, dict[str, str]] = {}
        t = f"/{ns}/"
        self._subs = [
            node.create_subscription(Vector3Stamped, t + "cmd", self._on_cmd, DEEP_QOS),
            node.create_subscription(Odometry, t + "odom", self._on_odom, DEEP_QOS),
            node.create_subscription(DiagnosticStatus, t + "mission/status",
                                     self._on_status,
                                     STATUS_QOS),
            node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10),
        ]
        self.cmd_pub = node.create_publisher(Vector3Stamped, t + "cmd", DATA_QOS)
        self.mission_pub = node.create_publisher(String, t + "mission", LATCHED_QOS)
        self._pubs = [self.cmd_pub, self.mission_pub]

    def _on_cmd(self, msg, info) -> None:
        self.cmds.append((info["source_timestamp"], stamp_to_ns(msg.header.stamp),
                          msg.vector.x, msg.vector.y))

    def _on_status(self, msg) -> None:
        self.statuses.append(status_from_msg(msg))
        self.status_wall.append(time.time_ns())

    def _on_odom(self, msg, info) -> None:
        q, p = msg.pose.pose.orientation, msg.pose.pose.position
        roll = euler_from_quaternion(q.x, q.y, q.z, q.w)[0]
        self.odom.append((info["source_timestamp"], stamp_to_ns(msg.header.stamp), roll,
                          (p.x, p.y, p.z)))
        self.odom_taken.append((info["source_timestamp"], time.time_ns()))

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name.startswith(f"/{self.ns}/"):
                values = {kv.key: kv.value for kv in status.values}
                self.diagnostics[status.name.split("/")[-1].split(":")[0]] = values

    def fresh_diagnostics(self, node: str, timeout: float = 10.0) -> dict[str, str]:
        self.diagnostics.pop(node, None)
        self.spin_until(lambda: node in self.diagnostics, timeout, f"{node} diagnostics")
        return self.diagnostics[node]



@pytest.fixture(scope="module")
def ros_node():
    yield from own_node("test_safety")


@pytest.fixture
def station(ros_node):
    st = Station(*ros_node, f"s{uuid.uuid4().hex[:8]}")
    yield st
    st.close()


def worst_gap_ms(source_ns: list[int]) -> float:
    """Largest gap between consecutive source timestamps, ms."""
    return max((b - a) * 1e-6 for a, b in zip(source_ns, source_ns[1:], strict=False))


# -- stale setpoints: the plant's failsafe -------------------------------------------------------


def test_plant_levels_the_wings_when_commands_stop(procs, station):
    """One 80 deg bank command, then silence: wings level within command_timeout."""
    timeout, rtf = 0.5, 2.0
    procs("sim_node.sim_node", station.ns, realtime_factor=rtf, command_timeout=timeout,
          initial_state="[0.0, 0.0, 500.0, 0.0, 0.0]")
    station.spin_until(lambda: len(station.odom) > 5, 30, "odometry")
    cmd = Vector3Stamped()
    cmd.vector.x = -math.radians(80.0)              # ROS sign: left wing down
    for _ in range(10):
        station.cmd_pub.publish(cmd)
        station.spin_for(0.02)
    station.spin_until(lambda: any(abs(o[2]) > math.radians(79) for o in station.odom), 10,
                       "the commanded bank")
    last_cmd_stamp = station.odom[-1][1]          # the plant's time when the last one was sent
    station.spin_for(timeout / rtf + 1.0)
    banked = [o for o in station.odom if abs(o[2]) > math.radians(1.0)]
    level = [o for o in station.odom if o[1] > banked[-1][1]]
    held = (banked[-1][1] - last_cmd_stamp) * 1e-9
    print(f"bank held {held:.3f} s (sim) after the last command, timeout {timeout} s")
    assert level and all(abs(o[2]) < 1e-6 for o in level)
    assert held <= timeout + 0.1                   # + delivery of the last command
    diag = station.fresh_diagnostics("sim_node")
    assert diag["failsafe"] == "True" and diag["command_timeouts"] == "1"
    station.diagnostics.pop("sim_node", None)
    deadline = time.monotonic() + 10.0             # fresh commands end the failsafe
    while station.diagnostics.get("sim_node", {}).get("failsafe") != "False":
        assert time.monotonic() < deadline, "failsafe still on with fresh commands"
        station.cmd_pub.publish(cmd)
        station.spin_for(0.05)


# -- authentication: DDS-Security with these wheels ----------------------------------------------

SECURITY_FILES = ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem",
                  "governance.p7s", "permissions.p7s")


def test_the_wheels_fast_dds_has_no_security_plugins(tmp_path):
    """SROS2 needs Fast DDS built with -DSECURITY=ON; the PyPI wheels here are not.

    With ROS_SECURITY_ENABLE=true and Enforce, rmw_fastrtps refuses to create the node
    (it never falls back to an unsecured participant). If this test fails, the wheels
    gained the plugins: add the secured setup of docs/RELIABILITY.md ("Authentication").
    """
    enclave = tmp_path / "keystore" / "enclaves" / "probe"
    enclave.mkdir(parents=True)
    for name in SECURITY_FILES:
        (enclave / name).write_text("")
    code = ("import rclpy\nrclpy.init(args=['--ros-args', '--enclave', '/probe'])\n"
            "rclpy.create_node('probe')\nprint('NODE CREATED')\n")
    env = {**os.environ, "ROS_SECURITY_KEYSTORE": str(tmp_path / "keystore"),
           "ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": "Enforce"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=60)
    assert "NODE CREATED" not in out.stdout
    assert "doesn't have the security libraries" in out.stderr, out.stderr[-2000:]


# -- hostile input never stalls the control loop -------------------------------------------------

LOITER_DOC = ("name: circle\nlegs:\n  - type: loiter\n    pattern: circle\n"
              "    center: [0, 3000]\n    radius: 2000\n    altitude: 500\n")
SIM_FREE = dict(realtime_factor=1.0, initial_state="[0.0, 0.0, 500.0, 0.0, 0.0]")


def flying(procs, station, **guidance):
    """A free-running 50 Hz plant and a guidance node flying LOITER_DOC, commands flowing."""
    procs("sim_node.sim_node", station.ns, **SIM_FREE)
    procs("liepc_guidance.ros.guidance_node", station.ns, **guidance)
    station.spin_until(lambda: station.mission_pub.get_subscription_count() > 0, 30,
                       "the guidance node")
    station.mission_pub.publish(String(data=LOITER_DOC))
    # The node holds (and commands) before its worker's intake has the mission: wait for it.
    station.spin_until(lambda: mission_flying(station), 60, "the mission flying")
    station.spin_until(lambda: len(station.cmds) > 100, 60, "commands")


def mission_flying(station) -> bool:
    return any(s.state == "active" and s.name == "circle" for s in station.statuses)


def raw_string(payload: bytes) -> bytes:
    """A serialized std_msgs/String holding exactly ``payload``."""
    cdr = b"\x00\x01\x00\x00" + (len(payload) + 1).to_bytes(4, "little") + payload + b"\x00"
    return cdr + b"\x00" * (-len(cdr) % 4)


def heavy_mission(size: int) -> bytes:
    """A valid flow-list mission of ``size`` bytes: seconds of pure-Python YAML at 256 KiB."""
    head = b"{legs: [{type: loiter, pattern: circle, center: [0, 3000], radius: 2000, " \
           b"altitude: 500}], description: ["
    body = b"0, " * ((size - len(head) - 2) // 3)
    return head + body[:-2] + b"]}"


def big_path(n: int):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg

    msg = PathMsg()
    msg.header.frame_id = "map"
    poses = []
    for i in range(n):
        ps = PoseStamped()
        ps.header.frame_id = "map"
        ps.pose.position.x = 1000.0 + i
        poses.append(ps)
    msg.poses = poses
    return msg


def measure_gaps(station, attack, seconds: float,
                 until=None) -> tuple[float, float, float, float]:
    """Worst command gap, odometry gap, answer latency and reference delay around ``attack``, ms.

    All from DDS source timestamps: a command's latency is its source time minus that of
    the odometry it answers (same stamp), the guidance node's own delay; the odometry gap
    is the plant's, the control for stalls of the machine itself. Observed for
    ``seconds``, and with ``until`` (a predicate: the attack's work is done, e.g. a
    route built in the worker) on until it holds (at most ``UNTIL_TIMEOUT_S``) and one
    second more, so that the moment the work lands in the loop is measured too, however
    slow the machine.

    The reference delay is the worst delay from an odometry's source time to this test
    process taking it, over the same window from the moment ``attack()`` returned (before,
    this process was busy sending it): the scheduling delay a DDS reader on this machine
    had in that minute, without any guidance work (the node's answer latency is such a
    delay plus its step, ~1 ms).
    """
    station.spin_for(0.5)
    t0 = time.time_ns() - 200_000_000
    attack()
    sent_at = time.time_ns()
    station.spin_for(seconds)
    if until is not None:
        station.spin_until(until, UNTIL_TIMEOUT_S, "the attack's work to be done")
        station.spin_for(1.0)
    t1 = time.time_ns()
    cmds = [c for c in station.cmds if t0 <= c[0] <= t1]
    odom = [o for o in station.odom if t0 <= o[0] <= t1]
    sent = {o[1]: o[0] for o in station.odom}
    latency = max((c[0] - sent[c[1]]) * 1e-6 for c in cmds if c[1] in sent)
    reference = max(((taken - source) * 1e-6 for source, taken in station.odom_taken
                     if sent_at <= source <= t1), default=0.0)
    return (worst_gap_ms([c[0] for c in cmds]), worst_gap_ms([o[0] for o in odom]), latency,
            reference)


def path_attack(n: int):
    from nav_msgs.msg import Path as PathMsg

    def attack(station):
        msg = big_path(n)
        pub = station.node.create_publisher(PathMsg, f"/{station.ns}/mission/path", LATCHED_QOS)
        station._pubs.append(pub)
        station.spin_until(lambda: pub.get_subscription_count() > 0, 10, "path subscriber")
        return lambda: pub.publish(msg)
    return attack


def mission_attack(payload_of, count: int = 1):
    def attack(station):
        raws = [raw_string(payload_of(k)) for k in range(count)]

        def go():
            for raw in raws:
                station.mission_pub.publish(raw)
        return go
    return attack


def route_attack(n: int):
    import numpy as np
    import yaml

    rng = np.random.default_rng(5)
    wps = np.column_stack((rng.uniform(-20000, 20000, (n, 2)), rng.uniform(400, 600, n)))
    doc = yaml.safe_dump({"name": f"route{n}", "legs": [{"type": "waypoints",
                          "reference": "route", "waypoints": wps.tolist()}]}).encode()
    return mission_attack(lambda k: doc)


def second_leg_route_attack(n: int):
    """A short loiter about the aircraft, then a route of ``n`` waypoints (built mid-flight)."""
    import numpy as np
    import yaml

    rng = np.random.default_rng(6)
    wps = np.column_stack((rng.uniform(-20000, 20000, (n, 2)), rng.uniform(400, 600, n)))
    doc = yaml.safe_dump({"name": f"second_leg_route{n}", "legs": [
        {"type": "loiter", "pattern": "circle", "center": [0, 3000], "radius": 2000,
         "altitude": 500, "duration": 1.0},
        {"type": "waypoints", "reference": "route", "waypoints": wps.tolist()}]}).encode()
    return mission_attack(lambda k: doc)


ATTACKS = {
    # name: (attack factory, seconds observed after it)
    "path_20k_poses": (path_attack(20_000), 4.0),
    "flow_list_32KiB": (mission_attack(lambda k: heavy_mission(32 * 1024)), 4.0),
    "heavy_x20_then_real": (mission_attack(lambda k: heavy_mission(16 * 1024) + b" " * k, 20),
                            4.0),
    "document_8MB": (mission_attack(lambda k: b"x" * (8 << 20)), 3.0),
    "route_100_waypoints": (route_attack(100), 5.0),
    "route_1000_as_second_leg": (second_leg_route_attack(1000), 8.0),
}
SLOW_ATTACKS = {
    "path_100k_poses": (path_attack(100_000), 10.0),
    "flow_list_256KiB": (mission_attack(lambda k: heavy_mission(256 * 1024 - 64)), 15.0),
    "heavy_256KiB_x20": (mission_attack(lambda k: heavy_mission(256 * 1024 - 64) + b" " * k,
                                        20), 15.0),
    "document_100MB": (mission_attack(lambda k: b"x" * (100 << 20)), 8.0),
    "route_1000_waypoints": (route_attack(1000), 20.0),
}


# The goal (docs/RELIABILITY.md) is 50 ms, one missed period at 50 Hz, measured on a quiet
# machine with the full-size attacks. The default run is also CI's on a shared machine, so
# it asserts the bound that separates "never waits on input" from the old node (220 ms to
# 1.4 s per attack) with room for scheduling noise; the printed numbers are the result.
DEFAULT_RUN_BOUND_MS = 150.0
REFERENCE_CAP_MS = 200.0
"""Most a loaded machine's reader delay may lift the bound to: below the old node's 220 ms."""


UNTIL_TIMEOUT_S = 120.0
"""Longest wait for an attack's work (a 1000-waypoint route: seconds of the worker's CPU,
several times that when the machine is shared), s."""


def route_built(station) -> bool:
    """The second-leg route was built and is flown (the node said so)."""
    return any(s.name.startswith("second") and (s.state, s.event) == ("active", "route built")
               for s in station.statuses)


def run_gap_attack(procs, station, name, factory, seconds, bound=50.0, until=None):
    flying(procs, station)
    station.spin_for(3.0)   # the parse worker process has started (imports take seconds)
    go = factory(station)
    cmd_gap, odom_gap, latency, reference = measure_gaps(
        station, go, seconds, None if until is None else lambda: until(station))
    print(f"GAP {name}: worst command gap {cmd_gap:.1f} ms, worst odometry gap {odom_gap:.1f} ms"
          f", worst answer latency {latency:.1f} ms, worst delay to this test's reader"
          f" {reference:.1f} ms (load {os.getloadavg()[0]:.1f})")
    # A stall of the machine itself shows as an odometry gap too (the plant descheduled),
    # or as a delay of this process's own reader (the readers descheduled: 179 ms answer
    # latency at load 6.7 once). The node is judged on what it adds to the latter: a
    # node that waits on input adds its wait (220 ms to 1.4 s per attack, old node),
    # while this process, waiting on nothing, takes odometry late only when the machine
    # holds it (a few ms on a quiet machine, so the bound stays as it was there). The
    # allowance is capped below the old node's shortest stall (REFERENCE_CAP_MS): this
    # process's delay reached 1.6 s once at load 8.3 (path_20k_poses), no base for a bound.
    allowed = max(bound, odom_gap, min(bound + reference, REFERENCE_CAP_MS))
    assert latency <= allowed, (cmd_gap, odom_gap, latency, reference)
    assert cmd_gap <= max(bound, odom_gap + 50.0, min(bound + reference, REFERENCE_CAP_MS)), \
        (cmd_gap, odom_gap, latency, reference)


@pytest.mark.parametrize("name", list(ATTACKS))
def test_hostile_input_does_not_stall_the_commands(procs, station, name):
    # the route of the second leg is built in the worker, seconds under load: measured
    # until it is flown (it failed at 8 s with four CPU hogs on the two cores)
    until = route_built if name == "route_1000_as_second_leg" else None
    run_gap_attack(procs, station, name, *ATTACKS[name], bound=DEFAULT_RUN_BOUND_MS,
                   until=until)
    if name == "route_1000_as_second_leg":   # the route was built, mid-flight, and flown
        events = [(s.state, s.event) for s in station.statuses if s.name.startswith("second")]
        assert ("hold", "building the route") in events and ("active", "route built") in events


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SLOW_ATTACKS))
def test_hostile_input_does_not_stall_the_commands_full_size(procs, station, name):
    run_gap_attack(procs, station, name, *SLOW_ATTACKS[name])


# -- a volatile mission at the node's start (the worker's intake is not up yet) -----------------


def test_a_mission_sent_before_the_intake_is_up_is_taken_once(procs, station):
    """A sender that publishes at the node's start and leaves before the worker is up.

    The node takes the mission topics itself until its worker's intake is up
    (ros/early_intake.py); before, such a mission was missed (the intake subscribes 1-3 s
    after the start and the sender's latched sample was gone with it).

    The sender leaves once its sample is acknowledged, not after a fixed time: a
    subscription count above 0 says this *writer* matched a reader, while the reader
    receives only once it has matched the writer, which took more than 1 s after the
    publish in some runs (with 0.3 s the sample was never acknowledged and lost to every
    subscriber: 4 of 22 runs; docs/RELIABILITY.md "The early intake's hand-over").
    """
    from rclpy.duration import Duration

    procs("sim_node.sim_node", station.ns, **SIM_FREE)
    procs("liepc_guidance.ros.guidance_node", station.ns)
    pub = station.node.create_publisher(String, f"/{station.ns}/mission", LATCHED_QOS)
    station._pubs.append(pub)

    def intake_up() -> bool:
        return ("guidance_node_intake", f"/{station.ns}") in \
            station.node.get_node_names_and_namespaces()
    station.spin_until(lambda: pub.get_subscription_count() > 0, 30, "a mission subscriber")
    before = not intake_up()
    pub.publish(String(data=LOITER_DOC))
    acked = pub.wait_for_all_acked(Duration(seconds=10))
    station.node.destroy_publisher(pub)          # the sender is gone
    station._pubs.remove(pub)
    assert acked, "the mission was not acknowledged within 10 s (DDS discovery)"
    station.spin_until(lambda: mission_flying(station), 60, "the mission flying")
    station.spin_until(intake_up, 30, "the worker's intake")
    station.spin_for(3.0)                        # past the overlap of the two subscriptions
    events = [s.event for s in station.statuses if s.name == "circle"]
    early = station.fresh_diagnostics("guidance_node")["missions_taken_early"]
    print(f"EARLY: sent before the intake was up: {before}; taken early: {early}; "
          f"events {events}")
    assert before                                # what this test is about
    assert not any("already loaded" in e for e in events)
    assert not [s for s in station.statuses if s.state == "rejected"]
    assert station.mission_pub.get_subscription_count() == 1   # the intake's alone now


# -- odometry takeover over DDS --------------------------------------------------------------------


def forged(msg_state, stamp_ns: int, dx: float = 0.0, dy: float = 0.0) -> Odometry:
    from liepc_guidance.ros.conversions import fill_odometry

    x, y, z = msg_state
    msg = Odometry()
    msg.header.frame_id = "map"
    msg.child_frame_id = "base_link"
    fill_odometry(msg, stamp_ns, [x + dx, y + dy, z, 0.0, 0.0], 0.0, [150.0, 0.0, 0.0])
    return msg


# Forged stamps are never multiples of the plant's 20 ms period (+0.5 ms), so every
# answered stamp tells whose odometry it answered.
TAKEOVERS = {
    # name: (forged samples per real one, lambda real_stamp, k -> (stamp, dx, dy))
    "ahead_0.9s_50Hz": (1, lambda t, k: (t + 900_500_000, 0.0, 150.0)),
    "behind_2s_50Hz": (1, lambda t, k: (t - 1_999_500_000, 0.0, 300.0)),
    "far_20km_1kHz": (19, lambda t, k: (t + k * 1_000_000 + 500_000, 20_000.0, 0.0)),
    "real_plus_300m_1kHz": (19, lambda t, k: (t + k * 1_000_000 + 500_000, 0.0, 300.0)),
}
PERIOD_NS = 20_000_000


@pytest.mark.parametrize("name", list(TAKEOVERS))
def test_odometry_takeover_attempts_do_not_reach_the_guidance(procs, station, name):
    """A second odom publisher: not one forged sample is answered.

    So the commands, and hence the aircraft's path, are those of the real odometry alone:
    the attack moves the aircraft 0 m.
    """
    per_real, forge = TAKEOVERS[name]
    flying(procs, station)
    pub = station.node.create_publisher(Odometry, f"/{station.ns}/odom", DATA_QOS)
    station._pubs.append(pub)
    station.spin_until(lambda: pub.get_subscription_count() > 0, 10, "odom subscriber")
    before = {k: int(v) for k, v in station.fresh_diagnostics("guidance_node").items()
              if v.isdigit()}
    n_cmd, sent, seen = len(station.cmds), set(), None
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        station.executor.spin_once(timeout_sec=0.001)
        last = next(o for o in reversed(station.odom) if o[1] % PERIOD_NS == 0)  # the plant's
        if last[1] == seen:
            continue
        seen = last[1]
        for k in range(per_real):
            stamp, dx, dy = forge(last[1], k)
            pub.publish(forged(last[3], stamp, dx, dy))
            sent.add(stamp)
    station.spin_for(0.5)
    after = {k: int(v) for k, v in station.fresh_diagnostics("guidance_node").items()
             if v.isdigit()}
    answered = [c[1] for c in station.cmds[n_cmd:]]
    dropped = sum(after[k] - before.get(k, 0) for k in after if k.startswith("odom_dropped_"))
    forged_answered = sum(s % PERIOD_NS != 0 for s in answered)
    print(f"TAKEOVER {name}: {len(sent)} forged sent, {dropped} dropped, {forged_answered} "
          f"answered; {len(answered)} commands, odom publishers {after['odom_publishers']}"
          f" (load {os.getloadavg()[0]:.1f})")
    assert forged_answered == 0 and not set(answered) & sent
    assert len(answered) >= 0.5 * 3.0 * 50          # the real stream is still followed
    assert dropped > 0                               # (a loaded reader also loses some)
    assert after["odom_publishers"] == 2


# -- restarts --------------------------------------------------------------------------------------


def kill(proc) -> None:
    import signal

    proc.stop(signal.SIGKILL)


def first_answer_after(station, n_status: int) -> tuple[float, float]:
    """(s from the restarted node's first status to its first command, latency of it, s).

    The first status is published when the node is up; the time to its first command
    includes DDS discovery of the plant (not observable from outside), so it bounds the
    time from the node's first odometry to its first command from above.
    """
    up = station.status_wall[n_status]
    cmd = next(c for c in station.cmds if c[0] > up)
    odom = next(o[0] for o in station.odom if o[1] == cmd[1])
    return (cmd[0] - up) * 1e-9, (cmd[0] - odom) * 1e-9


@pytest.mark.parametrize("scenario", ["sender_still_latching", "sender_gone", "no_state_file"])
def test_a_restarted_guidance_resumes_or_holds_within_a_second(procs, station, scenario):
    # A free-running plant on this host: a start-up backlog older than 0.5 s is dropped
    # (odom_max_age), so the first answer is to fresh odometry.
    params = {"odom_max_age": 0.5}
    if scenario == "no_state_file":
        params["resume_file"] = ""
    procs("sim_node.sim_node", station.ns, **SIM_FREE)
    guidance = procs("liepc_guidance.ros.guidance_node", station.ns, **params)
    station.spin_until(lambda: station.mission_pub.get_subscription_count() > 0, 30, "guidance")
    station.mission_pub.publish(String(data=LOITER_DOC))
    station.spin_until(lambda: mission_flying(station), 60, "the mission flying")
    n_cmds = len(station.cmds)
    station.spin_until(lambda: len(station.cmds) > n_cmds + 150, 60, "commands")
    kill(guidance)
    killed = time.time_ns()
    if scenario != "sender_still_latching":
        station.node.destroy_publisher(station.mission_pub)   # the liepc-mission CLI exited
        station._pubs.remove(station.mission_pub)
    station.spin_for(2.0)
    banked_after = [o for o in station.odom if o[0] > killed + 10**9 and abs(o[2]) > 0.02]
    n_status = len(station.statuses)
    procs("liepc_guidance.ros.guidance_node", station.ns, **params)
    station.spin_until(lambda: len(station.statuses) > n_status, 60, "the node's first status")
    up = station.status_wall[n_status]
    station.spin_until(lambda: any(c[0] > up for c in station.cmds), 60, "a command")
    station.spin_for(1.0)
    took, latency = first_answer_after(station, n_status)
    news = station.statuses[n_status:]
    states = [(s.state, s.event, s.reason) for s in news]
    print(f"RESTART {scenario}: first command {took * 1e3:.0f} ms after the node was up "
          f"(discovery included), {latency * 1e3:.1f} ms after the odometry it answers; "
          f"statuses {states[:4]}")
    # The goal: the first command within 1 s of the first odometry (the hold needs a second
    # one, 20 ms later); discovery on a loaded machine adds seconds before that.
    assert latency <= 1.0 - 0.02 and took <= 8.0
    assert not banked_after            # the plant's failsafe: wings level within 1 s
    if scenario == "no_state_file":
        assert any(s.state == "hold" and "no mission" in s.reason for s in news)
    else:
        assert any(s.event == "from resume file" or "resume" in s.event for s in news), states
        assert station.statuses[-1].state == "active" and station.statuses[-1].name == "circle"

"""The nodes over real DDS (loopback, the session's ROS_DOMAIN_ID), in separate processes.

Each test uses its own namespace so that tests cannot see each other's topics. The test
process plays the missing parts with rclpy: it publishes crafted odometry and missions,
and reads commands, statuses and diagnostics.
"""

import math
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core.mission import mission_id, parse_mission
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.ros.conversions import fill_odometry, status_from_msg
from liepc_guidance.tools.simulator import simulate

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped, Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from node_processes import NodeClient, Proc, composed_argv, node_argv, own_node  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from liepc_guidance import interfaces as topics  # noqa: E402
from liepc_guidance.ros.params import STATE_DIR_ENV  # noqa: E402
from liepc_guidance.ros.qos import publisher_qos, subscription_qos  # noqa: E402
from liepc_guidance.tools.bench.proc_stats import descendants  # noqa: E402

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
WAYPOINT_DOC = ("name: wp\nlegs:\n  - type: waypoints\n"
                "    waypoints: [[3000, 0, 0], [3000, 3000, 0]]\n")


# -- processes ---------------------------------------------------------------------------------
@pytest.fixture
def procs(tmp_path):
    started: list[Proc] = []

    def launch(argv: list[str], name: str) -> Proc:
        proc = Proc(argv, tmp_path / f"{name}-{len(started)}.log")
        started.append(proc)
        return proc

    def start(module: str, ns: str, params_file: Path, **params) -> Proc:
        return launch(node_argv(module, ns, params_file, **params), module.rsplit(".", 1)[-1])

    start.launch = launch   # any command line (a composed process)
    yield start
    for proc in started:
        proc.stop()


# -- the test's own node -----------------------------------------------------------------------
class Harness(NodeClient):
    """Publishers and collectors in one namespace."""

    def __init__(self, node, executor, ns: str) -> None:
        self.node, self.executor, self.ns = node, executor, ns
        self.cmds: list[Vector3Stamped] = []
        self.statuses: list[MissionStatus] = []
        self.refs: list[PoseStamped] = []
        self.odoms: list[Odometry] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.active: list[str] = []
        def sub(kind, spec, callback, depth=None):
            return node.create_subscription(kind, spec.resolved(ns), callback,
                                            subscription_qos(spec, depth))

        # A deep reader history: this Python observer falls behind a lockstep run at ~1 kHz.
        deep = 20000
        self._subs = [
            sub(Vector3Stamped, topics.CMD, self.cmds.append, deep),
            sub(PoseStamped, topics.REFERENCE, self.refs.append, deep),
            sub(Odometry, topics.ODOM, self.odoms.append, deep),
            sub(DiagnosticStatus, topics.MISSION_STATUS,
                lambda m: self.statuses.append(status_from_msg(m))),
            sub(String, topics.MISSION_ACTIVE, lambda m: self.active.append(m.data)),
            sub(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag),
        ]
        self.mission_pub = node.create_publisher(String, topics.MISSION.resolved(ns),
                                                 publisher_qos(topics.MISSION))
        self._pubs = [self.mission_pub]

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name.startswith(f"/{self.ns}/"):
                self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def odometry_publisher(self):
        pub = self.node.create_publisher(Odometry, topics.ODOM.resolved(self.ns),
                                         publisher_qos(topics.ODOM))
        self._pubs.append(pub)
        return pub

    def status_of(self, mid: str, states=None) -> MissionStatus | None:
        return next((s for s in reversed(self.statuses) if s.mission_id == mid
                     and (states is None or s.state in states)), None)

    def counter(self, node_name: str, key: str) -> int:
        values = self.diagnostics.get(f"/{self.ns}/{node_name}: counters", {})
        return int(values.get(key, -1))



@pytest.fixture(scope="module")
def ros_node():
    yield from own_node("test_nodes")


@pytest.fixture
def harness(ros_node):
    ns = f"t{uuid.uuid4().hex[:8]}"
    h = Harness(*ros_node, ns)
    yield h
    h.close()


def odom_msg(t: float, state, bank=0.0) -> Odometry:
    msg = Odometry()
    msg.header.frame_id = "map"
    msg.child_frame_id = "base_link"
    s = np.asarray(state, dtype=float)
    v = 150.0 * np.array([math.cos(s[3]), math.sin(s[3]), s[4]])
    fill_odometry(msg, round(t * 1e9), s, bank, v)
    return msg


def start_guidance(procs, harness, composed_with: dict | None = None, **params) -> Proc:
    """Start a guidance node and wait for its first status (idle, or a resumed mission).

    ``composed_with``: the parameters of a sim_node to run in the same process with it
    (``liepc_guidance.ros.composed``), else the guidance node runs alone.
    """
    n = len(harness.statuses)
    # This harness plays a reliable plant (and lockstep): the node's best-effort default is
    # tested in test_guidance_interfaces.py.
    params.setdefault("odom_qos", "reliable")
    module = "liepc_guidance.ros.guidance_node"
    if composed_with is None:
        proc = procs(module, harness.ns, CONFIG / "guidance.yaml", **params)
    else:
        proc = procs.launch(composed_argv({
            "sim_node": node_argv("sim_node.sim_node", harness.ns, CONFIG / "sim.yaml",
                                  **composed_with),
            "guidance_node": node_argv(module, harness.ns, CONFIG / "guidance.yaml",
                                       **params)}), "composed")
    harness.spin_until(lambda: len(harness.statuses) > n, 20, "the guidance node's status")
    return proc


def send(harness, document: str) -> str:
    harness.mission_pub.publish(String(data=document))
    return mission_id(document.encode())


# -- tests -------------------------------------------------------------------------------------
@pytest.mark.parametrize("composed", [False, True], ids=["processes", "composed"])
def test_lockstep_run_equals_the_offline_simulator(procs, harness, composed):
    doc = ("name: short\nlegs:\n  - type: waypoints\n    waypoints: [[1000, 0, 0], "
           "[1000, 1000, 200]]\n  - type: loiter\n    pattern: circle\n    center: [0, 0]\n"
           "    radius: 1000\n    altitude: 200\n    duration: 10\n")
    config = GuidanceConfig()
    # The guidance node takes psi and gamma from the odometry's velocity by default
    # (angles_from_velocity): on the small-angle plant gamma is then atan(gamma).
    offline = simulate(parse_mission(doc, config.params.min_turn_radius), config,
                       np.zeros(5), t_max=400.0, angles_from_velocity=True)
    assert offline.completed
    # A long lockstep timeout: a timeout (a stall of the loaded test machine) would step
    # the plant with a stale command and break the equality; it is checked below.
    sim = {"lockstep": True, "realtime_factor": 0.0, "lockstep_timeout": 30.0}
    if composed:   # one process (liepc-bringup --compose): odom and cmd intraprocess
        start_guidance(procs, harness, composed_with=sim)
    else:
        procs("sim_node.sim_node", harness.ns, CONFIG / "sim.yaml", **sim)
        start_guidance(procs, harness)
    # The plant re-offers t = 0 until answered: once this observer has it, it is matched.
    harness.spin_until(lambda: harness.odoms, 10, "the plant's initial state")
    mid = send(harness, doc)
    harness.spin_until(lambda: harness.status_of(mid, ("completed",)) is not None, 60,
                       "mission completion")
    n = len(offline.t)

    def received() -> set[int]:
        return {_ns(m) // 20_000_000 for m in harness.odoms} & set(range(n))

    # One odometry per control step, from t = 0, with no gaps (the observer may lag).
    harness.spin_until(lambda: len(received()) == n, 30, "every odometry of the run")
    by_stamp = {}
    for m in harness.odoms:
        by_stamp.setdefault(_ns(m), m)
    ks = sorted(s // 20_000_000 for s in by_stamp if s // 20_000_000 < len(offline.t))
    assert ks == list(range(len(offline.t)))
    stamps = [k * 20_000_000 for k in ks]
    ros = np.array([[by_stamp[s].pose.pose.position.x, by_stamp[s].pose.pose.position.y,
                     by_stamp[s].pose.pose.position.z] for s in stamps])
    diff = np.max(np.abs(ros - offline.state[ks, :3]), axis=1)
    first = int(np.argmax(diff > 1e-9))
    assert diff.max() < 1e-6, (first, offline.t[first], offline.events)
    # The commands answer those states with the offline commands (ROS sign = -paper sign).
    harness.spin_until(lambda: {_ns(c) for c in harness.cmds} >= set(stamps), 30,
                       "every command of the run")
    cmd = {_ns(c): c for c in harness.cmds}
    bank = np.array([-cmd[s].vector.x for s in stamps])
    assert np.max(np.abs(bank - offline.bank[ks])) < 1e-6
    harness.spin_until(lambda: harness.counter("sim_node", "steps") >= len(ks) - 1, 5,
                       "plant diagnostics")
    assert harness.counter("sim_node", "lockstep_timeouts") == 0


@pytest.mark.parametrize("mission", [
    "waypoints_three",                                       # 37 s simulated
    pytest.param("paper_mission", marks=pytest.mark.slow),  # 278 s simulated
])
def test_bringup_flies_a_mission_and_leaves_no_process(tmp_path, mission):
    ns = f"b{uuid.uuid4().hex[:8]}"
    # One state folder for every run, as ~/.ros is for a user: each run is a new flight.
    env = {**os.environ, STATE_DIR_ENV: str(tmp_path / "state")}
    runs = 2 if mission == "waypoints_three" else 1
    for _ in range(runs):
        out = subprocess.run(
            [sys.executable, "-m", "liepc_guidance.ros.bringup", "--mission",
             str(CONFIG / "missions" / f"{mission}.yaml"), "--lockstep", "--namespace", ns,
             "--wall-timeout", "150"],
            capture_output=True, text=True, timeout=200, env=env)
        assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
        # Flown, not resumed as "already completed" from the run before.
        assert "from resume file" not in out.stdout, out.stdout[-3000:]
        assert "already completed" not in out.stdout, out.stdout[-3000:]
    assert "mission completed" in out.stdout
    assert "[sim_node]" in out.stdout and "[guidance_node]" in out.stdout
    assert "Traceback" not in out.stdout + out.stderr
    assert "sim_node exited with 0" in out.stdout
    assert "guidance_node exited with 0" in out.stdout
    assert _processes_mentioning(ns) == []


def test_bringup_compose_flies_a_mission_in_one_process_and_leaves_none(tmp_path):
    ns = f"c{uuid.uuid4().hex[:8]}"
    env = {**os.environ, STATE_DIR_ENV: str(tmp_path / "state")}
    out = subprocess.run(
        [sys.executable, "-m", "liepc_guidance.ros.bringup", "--mission",
         str(CONFIG / "missions" / "waypoints_three.yaml"), "--lockstep", "--compose",
         "--namespace", ns, "--wall-timeout", "150"],
        capture_output=True, text=True, timeout=200, env=env)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "mission completed" in out.stdout
    assert "starting composed" in out.stdout and "starting sim_node" not in out.stdout
    assert f"[{ns}.sim_node]" in out.stdout and f"[{ns}.guidance_node]" in out.stdout
    assert "composed exited with 0" in out.stdout
    assert "Traceback" not in out.stdout + out.stderr
    assert _processes_mentioning(ns) == []


def _processes_mentioning(text: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text.encode() in (entry / "cmdline").read_bytes():
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


def _cli(harness, *args, timeout=5.0):
    return subprocess.run([sys.executable, "-m", "liepc_guidance.ros.mission_cli", *args,
                           "--namespace", harness.ns, "--timeout", str(timeout)],
                          capture_output=True, text=True, timeout=60)


def test_mission_cli_accepted_rejected_and_no_answer(procs, harness):
    no_answer = _cli(harness, "waypoints", "500,1000,0", timeout=1.5)
    assert no_answer.returncode == 3, no_answer.stderr
    assert "no answer" in no_answer.stderr
    start_guidance(procs, harness)
    ok = _cli(harness, "waypoints", "500,1000,0", "2500,1000,0")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "accepted" in ok.stdout
    bad = _cli(harness, "loiter", "--center", "0", "0", "--radius", "100", "--altitude", "0",
               "--turns", "1")
    assert bad.returncode == 1
    assert "minimum turn radius" in bad.stderr
    status = _cli(harness, "status")
    assert status.returncode == 0 and "waypoints" in status.stdout
    # The rejected one did not replace the accepted one: the latest status is about it.
    harness.spin_until(lambda: harness.statuses and harness.statuses[-1].name == "waypoints",
                       10, "the accepted mission's status after the rejection")


def test_late_joining_guidance_gets_the_latched_mission(procs, harness):
    mid = send(harness, WAYPOINT_DOC)
    harness.spin_for(0.3)
    start_guidance(procs, harness)
    harness.spin_until(lambda: harness.status_of(mid, ("accepted",)) is not None, 10,
                       "acceptance of the latched mission")
    harness.spin_until(lambda: harness.active, 5, "mission/active")
    assert harness.active[-1] == WAYPOINT_DOC


def _set_parameters(harness, **values):
    client = harness.node.create_client(SetParameters, f"/{harness.ns}/guidance_node/"
                                                       "set_parameters")
    try:
        assert client.wait_for_service(timeout_sec=10)
        params = []
        for name, value in values.items():
            pv = (ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
                  if isinstance(value, float) else
                  ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))
            params.append(ParameterMsg(name=name, value=pv))
        future = client.call_async(SetParameters.Request(parameters=params))
        harness.spin_until(future.done, 10, "set_parameters")
        return future.result().results[0]
    finally:
        harness.node.destroy_client(client)


def test_runtime_parameters_apply_or_are_refused(procs, harness):
    start_guidance(procs, harness)
    pub = harness.odometry_publisher()
    harness.spin_until(lambda: pub.get_subscription_count() > 0, 10, "odom subscriber")
    mid = send(harness, WAYPOINT_DOC)
    harness.spin_until(lambda: harness.status_of(mid) is not None, 10, "acceptance")
    pub.publish(odom_msg(0.02, [0, 0, 0, 0, 0]))
    harness.spin_until(lambda: harness.status_of(mid, ("active",)), 10, "active")
    assert _set_parameters(harness, h=0.7).successful
    refused = _set_parameters(harness, model="planar")
    assert not refused.successful and "during a mission" in refused.reason
    assert not _set_parameters(harness, h=50.0).successful  # outside its range
    assert not _set_parameters(harness, control_rate=10.0).successful  # read-only
    narrow = _set_parameters(harness, fence_radius=1000.0)
    assert not narrow.successful and "running mission would be rejected" in narrow.reason
    pub.publish(odom_msg(0.04, [0, 0, 0, 0, 0]))
    harness.spin_until(lambda: len(harness.cmds) >= 2, 10, "commands after the changes")
    assert harness.statuses[-1].mission_id == mid


def _ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_nodes_shut_down_cleanly_on_signals(procs, harness, sig):
    sim = procs("sim_node.sim_node", harness.ns, CONFIG / "sim.yaml")
    guidance = start_guidance(procs, harness)
    harness.spin_until(lambda: len(harness.odoms) > 5, 10, "odometry from the free-running plant")
    for proc in (sim, guidance):
        assert proc.stop(sig) == 0, proc.output()[-3000:]
        assert "Traceback" not in proc.output()
        assert not Path(f"/proc/{proc.p.pid}").exists()


def _get_parameter(harness, node: str, name: str):
    client = harness.node.create_client(GetParameters, f"/{harness.ns}/{node}/get_parameters")
    try:
        assert client.wait_for_service(timeout_sec=10.0), f"{node}'s parameter services"
        future = client.call_async(GetParameters.Request(names=[name]))
        harness.spin_until(future.done, 10, "get_parameters")
        return future.result().values[0]
    finally:
        harness.node.destroy_client(client)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_composed_nodes_keep_their_names_parameters_and_topics_and_stop_cleanly(
        procs, harness, sig):
    # The plant free-running from x = 500 m (its parameter), the guidance on sim time (its
    # own, not the plant's use_sim_time false), both in the harness's namespace.
    proc = start_guidance(procs, harness, composed_with={
        "initial_state": "[500.0, 0.0, 0.0, 0.0, 0.0]", "use_sim_time": False},
        use_sim_time=True)
    harness.spin_until(lambda: len(harness.odoms) > 5, 10, "odometry from the composed plant")
    first = harness.odoms[0]   # at 150 m/s from (500, 0): within 150 m/s x t of it
    p = first.pose.pose.position
    assert math.hypot(p.x - 500.0, p.y) <= 150.0 * _ns(first) * 1e-9 + 1e-6
    names = set(harness.node.get_node_names_and_namespaces())
    expected = {"sim_node", "sim_node_io", "guidance_node", "guidance_node_control",
                "guidance_node_intake"}   # the last: the parse worker's, another process
    harness.spin_until(lambda: {(n, f"/{harness.ns}") for n in expected}
                       <= set(harness.node.get_node_names_and_namespaces()), 10,
                       f"the nodes in /{harness.ns} (saw {sorted(names)})")
    assert _get_parameter(harness, "guidance_node", "use_sim_time").bool_value is True
    assert _set_parameters(harness, control_rate=10.0).successful is False   # read-only
    for spec in (topics.ODOM, topics.CMD):
        assert harness.node.count_publishers(spec.resolved(harness.ns)) == 1, spec.name
    tree = descendants([proc.p.pid])   # the process and the guidance's parse worker
    assert len(tree) >= 2
    assert proc.stop(sig) == 0
    assert "Traceback" not in proc.output()
    deadline = time.monotonic() + 5.0   # the worker's resource tracker ends on its own
    while [pid for pid in tree if _running(pid)] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in tree if _running(pid)]


def _running(pid: int) -> bool:
    """Whether ``pid`` runs (is not a zombie).

    The parse worker's resource tracker, once ended, is reparented to init, which may reap
    it later: the same for a guidance node in a process of its own.
    """
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def test_timer_control_mode_answers_the_latest_odometry_at_its_rate(procs, harness):
    # The quiet period below must stay well inside the stale timeout, or the safe command
    # (stamped after the last odometry) would be answered too.
    start_guidance(procs, harness, control_mode="timer", control_rate=20.0,
                   stale_odometry_timeout=5.0)
    pub = harness.odometry_publisher()
    harness.spin_until(lambda: pub.get_subscription_count() > 0, 10, "odom subscriber")
    mid = send(harness, WAYPOINT_DOC)
    harness.spin_until(lambda: harness.status_of(mid) is not None, 10, "acceptance")
    # A burst of 200 odometry messages, as fast as they go, then 0.5 s of quiet: the
    # timer answers the latest at 20 Hz, not each message.
    sent = []
    start = time.monotonic()
    for k in range(1, 201):
        msg = odom_msg(0.001 * k, [0, 0, 0, 0, 0])
        sent.append(_ns(msg))
        pub.publish(msg)
        harness.executor.spin_once(timeout_sec=0)
    harness.spin_for(0.5)
    elapsed = time.monotonic() - start
    stamps = [_ns(c) for c in harness.cmds]
    assert 1 <= len(stamps) <= 20 * elapsed + 3, (len(stamps), elapsed)
    assert set(stamps) <= set(sent) and len(set(stamps)) == len(stamps)
    assert stamps[-1] == sent[-1]  # the latest odometry was answered

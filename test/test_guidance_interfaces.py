"""Interfaces of issue 15 on the real guidance node over DDS.

Best-effort odometry (MAVROS style) drives it, integer literals for double parameters work,
the plan and markers are latched, the flown track is published, `liepc-mission loiter` flies
at the odometry's altitude, and a lockstep run prints no warning.
"""

import json
import math
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml

from liepc_guidance.ros.conversions import fill_odometry, mission_id, status_from_msg

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from node_processes import Proc, node_argv, own_node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from liepc_guidance.ros.qos import DATA_QOS, LATCHED_QOS, STATUS_QOS  # noqa: E402

pytestmark = pytest.mark.ros
CONFIG = Path(__file__).resolve().parent.parent / "config"
DOC = "name: far\nlegs:\n  - type: waypoints\n    waypoints: [[20000, 0, 123]]\n"


@pytest.fixture(scope="module")
def ros():
    yield from own_node("interfaces")


class Rig:
    def __init__(self, node, executor, ns: str) -> None:
        self.node, self.executor, self.ns = node, executor, ns
        t = f"/{ns}/"
        self.cmds, self.statuses, self.plans, self.markers, self.tracks = [], [], [], [], []
        self.active: list[str] = []
        self.subs = [
            node.create_subscription(Vector3Stamped, t + "cmd", self.cmds.append, DATA_QOS),
            node.create_subscription(DiagnosticStatus, t + "mission/status",
                                     lambda m: self.statuses.append(status_from_msg(m)),
                                     STATUS_QOS),
            node.create_subscription(PathMsg, t + "mission/plan", self.plans.append,
                                     LATCHED_QOS),
            node.create_subscription(MarkerArray, t + "mission/markers", self.markers.append,
                                     LATCHED_QOS),
            node.create_subscription(PathMsg, t + "guidance/track", self.tracks.append, 10),
            node.create_subscription(String, t + "mission/active",
                                     lambda m: self.active.append(m.data), LATCHED_QOS)]
        self._odom_topic = t + "odom"
        self._odom_pub = None
        self.mission_pub = node.create_publisher(String, t + "mission", LATCHED_QOS)

    @property
    def odom_pub(self):
        """A best-effort odometry publisher, as MAVROS's local_position/odom (made on use)."""
        if self._odom_pub is None:
            self._odom_pub = self.node.create_publisher(Odometry, self._odom_topic,
                                                        qos_profile_sensor_data)
        return self._odom_pub

    def spin(self, seconds: float, until=None, odom_z: float | None = None) -> bool:
        deadline, k = time.monotonic() + seconds, 0
        while time.monotonic() < deadline:
            if odom_z is not None:
                k += 1
                msg = Odometry()
                msg.header.frame_id, msg.child_frame_id = "map", "base_link"
                x = 3.0 * k
                fill_odometry(msg, time.monotonic_ns(), np.array([x, 0.0, odom_z, 0.0, 0.0]),
                              0.0, np.array([150.0, 0.0, 0.0]))
                self.odom_pub.publish(msg)
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return until is None or until()

    def close(self) -> None:
        for s in self.subs:
            self.node.destroy_subscription(s)
        if self._odom_pub is not None:
            self.node.destroy_publisher(self._odom_pub)
        self.node.destroy_publisher(self.mission_pub)


@pytest.fixture
def rig(ros):
    r = Rig(*ros, f"if{uuid.uuid4().hex[:6]}")
    yield r
    r.close()


def _guidance(rig, tmp_path, **params) -> Proc:
    return Proc(node_argv("liepc_guidance.ros.guidance_node", rig.ns,
                          CONFIG / "guidance.yaml", **params), tmp_path / "guidance.log")


def test_best_effort_odometry_drives_the_node_with_integer_parameters(rig, tmp_path):
    # integer literals for double parameters, scalar and array (issue 15: "-p speed:=150")
    proc = _guidance(rig, tmp_path, speed=150, acceptance_radius=60, fence_home="[0, 0]")
    try:
        assert rig.spin(20.0, lambda: rig.statuses), proc.output()[-2000:]
        rig.mission_pub.publish(String(data=DOC))
        mid = mission_id(DOC.encode())
        assert rig.spin(10.0, lambda: any(s.mission_id == mid for s in rig.statuses))
        n = len(rig.cmds)
        assert rig.spin(10.0, lambda: len(rig.cmds) > n + 20, odom_z=123.0), \
            proc.output()[-2000:]
        assert any(s.state == "active" for s in rig.statuses if s.mission_id == mid)
        assert "incompatible" not in proc.output().lower()
        # the latched plan and markers of the accepted mission
        assert rig.spin(5.0, lambda: rig.plans and rig.markers)
        plan = rig.plans[-1]
        assert plan.header.frame_id == "map"
        assert (plan.poses[-1].pose.position.x, plan.poses[-1].pose.position.z) == (
            20000.0, 123.0)
        namespaces = {m.ns for m in rig.markers[-1].markers}
        assert {"plan", "waypoints", "acceptance", "labels"} <= namespaces
        # the flown track, a pose every 5 m at 1 Hz
        assert rig.spin(4.0, lambda: rig.tracks, odom_z=123.0)
        track = rig.tracks[-1].poses
        assert len(track) >= 2
        gaps = [math.dist((a.pose.position.x, a.pose.position.y),
                          (b.pose.position.x, b.pose.position.y))
                for a, b in zip(track, track[1:], strict=False)]
        assert min(gaps) >= 5.0
        # loiter without --altitude: the CLI reads odom for it
        cli = subprocess.Popen(
            [sys.executable, "-m", "liepc_guidance.ros.mission_cli", "loiter", "--center",
             "0", "0", "--radius", "1000", "--turns", "1", "--namespace", rig.ns,
             "--timeout", "10"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        rig.spin(30.0, lambda: cli.poll() is not None, odom_z=123.0)
        out = cli.communicate(timeout=10)[0]
        assert cli.returncode == 0, out
        assert "loiter altitude 123.0 m (from odom)" in out
        assert rig.spin(5.0, lambda: rig.active and "loiter" in rig.active[-1])
        assert yaml.safe_load(rig.active[-1])["legs"][0]["altitude"] == 123.0
        # export the node's mission/active as a QGC plan
        plan_file = tmp_path / "active.plan"
        exported = subprocess.run(
            [sys.executable, "-m", "liepc_guidance.ros.mission_cli", "export", "-o",
             str(plan_file), "--origin", "47.4", "8.5", "500", "--namespace", rig.ns,
             "--timeout", "10"], capture_output=True, text=True, timeout=60)
        assert exported.returncode == 0, exported.stdout + exported.stderr
        items = json.loads(plan_file.read_text())["mission"]["items"]
        assert [(i["command"], i["params"][0], i["params"][2]) for i in items] == [
            (18, 1.0, -1000.0)]                       # 1 turn, radius 1000 m, ccw
    finally:
        assert proc.stop() == 0
    assert "Traceback" not in proc.output()


def test_reliable_odom_qos_does_not_match_a_best_effort_publisher(rig, tmp_path):
    proc = _guidance(rig, tmp_path, odom_qos="reliable")
    try:
        assert rig.spin(20.0, lambda: rig.statuses), proc.output()[-2000:]
        rig.mission_pub.publish(String(data=DOC))
        rig.spin(3.0, odom_z=100.0)
        assert not rig.cmds            # the symptom, now only when asked for
        assert rig.odom_pub.get_subscription_count() == 0
    finally:
        proc.stop()


def test_a_lockstep_run_prints_no_warning(rig, tmp_path):
    sim = Proc(node_argv("sim_node.sim_node", rig.ns, CONFIG / "sim.yaml", lockstep=True,
                         realtime_factor=0.0), tmp_path / "sim.log")
    proc = _guidance(rig, tmp_path, odom_qos="reliable")
    try:
        assert rig.spin(20.0, lambda: rig.statuses), proc.output()[-2000:]
        rig.spin(1.5)  # the plant re-offers its initial state meanwhile (same stamp)
        doc = "name: short\nlegs:\n  - type: waypoints\n    waypoints: [[2000, 0, 0]]\n"
        rig.mission_pub.publish(String(data=doc))
        mid = mission_id(doc.encode())
        assert rig.spin(60.0, lambda: any(s.mission_id == mid and s.state == "completed"
                                          for s in rig.statuses)), proc.output()[-2000:]
    finally:
        assert proc.stop() == 0 and sim.stop() == 0
    for log in (proc.output(), sim.output()):
        # A lockstep timeout is the plant reporting a host stall (a loaded machine), not a
        # warning of a normal run; anything else is.
        warnings = [line for line in log.splitlines() if ("WARN" in line or "ERROR" in line)
                    and "lockstep: no command for" not in line]
        assert not warnings, warnings


def test_an_incompatible_odometry_publisher_is_named_in_a_warning(rig, tmp_path):
    # The odom subscription has no per-spin QoS-event handlers (issue 17: they are wait-set
    # entries on every odometry): the node's 1 Hz graph poll must still say why a
    # best-effort publisher cannot reach a reliable subscription.
    proc = _guidance(rig, tmp_path, odom_qos="reliable")
    try:
        assert rig.spin(20.0, lambda: rig.statuses), proc.output()[-2000:]
        assert rig.odom_pub is not None
        assert rig.spin(10.0, lambda: "incompatible qos" in proc.output().lower()), \
            proc.output()[-2000:]
        assert f"/{rig.ns}/odom" in proc.output()
    finally:
        proc.stop()

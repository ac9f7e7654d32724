"""The closed loop through MAVLink, on a geodetic mission.

guidance_node -> mavlink_bridge -> (UDP, 127.0.0.1) -> a pymavlink plant playing ArduPlane
-> mavlink_bridge -> guidance_node.

A sign error anywhere (bank, yaw, ENU/NED, lat/lon) turns the aircraft away from the
waypoint; the short test checks the first turn, the slow one flies the mission to its end.
"""

import math
import socket
import sys
import time
import uuid
from pathlib import Path

import pytest
import yaml

from liepc_guidance.core.geodetic import Origin

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from fake_autopilot import FakeAutopilot  # noqa: E402
from node_processes import Proc, own_node  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from liepc_guidance.core.status import MissionStatus  # noqa: E402
from liepc_guidance.ros.conversions import mission_id, status_from_msg  # noqa: E402
from liepc_guidance.ros.qos import LATCHED_QOS, STATUS_QOS  # noqa: E402

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parent.parent
HOME = Origin(47.397742, 8.545594, 488.0)
SPEED, BANK_DEG, TRIM = 22.0, 35.0, math.radians(2.0)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _mission() -> str:
    east = HOME.to_geodetic(400.0, 300.0, 110.0)      # to the right of a northbound start
    back = HOME.to_geodetic(0.0, 700.0, 110.0)
    return yaml.safe_dump({"name": "geo_loop", "origin": HOME.as_dict(), "legs": [
        {"type": "waypoints", "waypoints_lla": [list(east), list(back)],
         "acceptance_radius": 40}]}, sort_keys=False)


@pytest.fixture(scope="module")
def ros():
    yield from own_node("mavlink_loop")


@pytest.fixture
def loop(ros, tmp_path):
    node, executor = ros
    port, ns = _free_port(), f"loop{uuid.uuid4().hex[:6]}"
    common = ["--ros-args", "-r", f"__ns:=/{ns}"]
    bridge = Proc([sys.executable, "-m", "liepc_guidance.ros.mavlink_bridge", *common,
                   "-p", f"connection:=udpin:127.0.0.1:{port}", "-p", "trim_pitch_deg:=2.0",
                   "-p", "telemetry_rate:=0.0"], tmp_path / "bridge.log")
    guidance = Proc([sys.executable, "-m", "liepc_guidance.ros.guidance_node", *common,
                     "--params-file", str(ROOT / "config" / "guidance.yaml"),
                     "-p", f"speed:={SPEED}", "-p", f"bank_max_deg:={BANK_DEG}",
                     "-p", "control_rate:=25.0", "-p", "gamma_max_deg:=5.0",
                     # these tests judge the first turn after the mission from a straight
                     # start: no hold loiter while the mission is on its way
                     "-p", "idle_hold:=false"],
                    tmp_path / "guidance.log")
    fake = FakeAutopilot(port, HOME, enu=(0.0, 0.0, 100.0), attitude=(0.0, TRIM, 0.0),
                         velocity_ned=(SPEED, 0.0, 0.0), airspeed=SPEED, fly=True,
                         trim_pitch=TRIM)
    statuses: list[MissionStatus] = []
    sub = node.create_subscription(
        DiagnosticStatus, f"/{ns}/mission/status",
        lambda m: statuses.append(status_from_msg(m)) if m.name == "mission" else None,
        STATUS_QOS)
    pub = node.create_publisher(String, f"/{ns}/mission", LATCHED_QOS)

    def spin(seconds: float, until=None) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            fake.pump()
            executor.spin_once(timeout_sec=0.002)
            if until is not None and until():
                return True
        return until is None or until()

    yield fake, statuses, pub, spin, (bridge, guidance)
    node.destroy_subscription(sub)
    node.destroy_publisher(pub)
    for proc in (guidance, bridge):
        assert proc.stop() == 0, proc.output()[-2000:]
        assert "Traceback" not in proc.output(), proc.output()[-3000:]
    fake.close()


def _start(loop) -> str:
    fake, statuses, pub, spin, procs = loop
    assert spin(30.0, lambda: statuses), [p.output()[-1500:] for p in procs]
    doc = _mission()
    pub.publish(String(data=doc))
    mid = mission_id(doc.encode())
    assert spin(20.0, lambda: any(s.mission_id == mid and s.state == "active"
                                  for s in statuses)), [p.output()[-1500:] for p in procs]
    return mid


def test_the_first_turn_is_toward_the_waypoint(loop):
    fake, statuses, pub, spin, procs = loop
    _start(loop)
    yaw0 = fake.yaw
    assert spin(15.0, lambda: fake.targets and math.remainder(fake.yaw - yaw0, 2 * math.pi)
                > math.radians(20)), (fake.yaw, [p.output()[-1500:] for p in procs])
    # a right turn: positive roll targets (FRD), heading clockwise from north toward east
    from liepc_guidance.core.autopilot import euler_from_wxyz
    rolls = [euler_from_wxyz(*m.q)[0] for _, m in fake.targets[-20:]]
    assert max(rolls) > math.radians(5), rolls
    assert fake.enu[0] > 0.0


@pytest.mark.slow
def test_a_geodetic_mission_is_flown_to_completion_through_mavlink(loop):
    fake, statuses, pub, spin, procs = loop
    mid = _start(loop)
    start = time.monotonic()
    assert spin(150.0, lambda: any(s.mission_id == mid and s.state == "completed"
                                   for s in statuses)), (fake.enu, statuses[-1])
    zs = [z for _, _, _, z in fake.trace]
    print(f"altitude min {min(zs):.1f} max {max(zs):.1f}; trace every 2 s:",
          [round(z) for z in zs[::200]])
    print(f"flown in {time.monotonic() - start:.1f} s; end at ENU "
          f"({fake.enu[0]:.0f}, {fake.enu[1]:.0f}, {fake.enu[2]:.0f})")
    assert math.dist(fake.enu[:2], (0.0, 700.0)) < 120.0
    # the altitude is held about the waypoints' 110 m once captured (lags of the plant and
    # of this loaded machine give a few metres)
    late = [z for t, _, _, z in fake.trace if t > fake.trace[0][0] + 15.0]
    assert min(late) > 95.0 and max(late) < 125.0, (min(late), max(late))

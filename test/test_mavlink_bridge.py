"""mavlink_bridge over real UDP on 127.0.0.1 against a pymavlink endpoint playing the autopilot.

The bridge runs as its own process; this test's node speaks DDS to it (cmd in, odom out).
"""

import math
import os
import socket
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core.autopilot import euler_from_wxyz
from liepc_guidance.core.geodetic import Origin
from liepc_guidance.ros.conversions import euler_from_quaternion, rotation_matrix

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from fake_autopilot import FakeAutopilot  # noqa: E402
from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from node_processes import Proc, own_node  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from liepc_guidance.ros.qos import DATA_QOS, STATUS_QOS  # noqa: E402

pytestmark = pytest.mark.ros
ORIGIN = Origin(47.397742, 8.545594, 488.0)
ENU = (50.0, 100.0, 120.0)            # where the fake autopilot says it is
ROLL, PITCH, YAW = 0.1, 0.05, 0.5     # ATTITUDE, FRD/NED
VEL_NED = (10.0, 5.0, -1.0)           # m/s: north, east, climbing 1 m/s
AIRSPEED = 18.0
TRIM_DEG = 3.0


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ros():
    yield from own_node("mavlink_test")


BRIDGE = {"thrust_mode": "airspeed", "airspeed": 20.0, "trim_pitch_deg": TRIM_DEG,
          "setpoint_rate": 20.0, "link_timeout": 1.0, "cmd_timeout": 0.3}
EKF_ORIGIN = Origin(*ORIGIN.to_geodetic(-150.0, 200.0, -8.0))


@pytest.fixture(params=["global", "local"])
def rig(request, ros, tmp_path):
    """The bridge and a fake ArduPlane.

    ``global``: origin parameter, GLOBAL_POSITION_INT. ``local``: no origin parameter
    (HOME_POSITION is asked for), LOCAL_POSITION_NED about an EKF origin 250 m away
    (GPS_GLOBAL_ORIGIN is asked for).
    """
    node, executor = ros
    port = free_udp_port()
    ns = f"mav{uuid.uuid4().hex[:6]}"
    params = {"connection": f"udpin:127.0.0.1:{port}", **BRIDGE}
    if request.param == "global":
        params["origin"] = list(ORIGIN.as_dict().values())
    else:
        params["position_source"] = "local"
    argv = [os.sys.executable, "-m", "liepc_guidance.ros.mavlink_bridge", "--ros-args",
            "-r", f"__ns:=/{ns}"]
    for k, v in params.items():
        argv += ["-p", f"{k}:={v}"]
    proc = Proc(argv, Path(tmp_path) / "bridge.log")
    fake = FakeAutopilot(port, ORIGIN, ENU, (ROLL, PITCH, YAW), VEL_NED, AIRSPEED,
                         ekf_origin=EKF_ORIGIN if request.param == "local" else None)
    odoms, statuses = [], []
    cmd_pub = node.create_publisher(Vector3Stamped, f"/{ns}/cmd", DATA_QOS)
    subs = [node.create_subscription(Odometry, f"/{ns}/odom", odoms.append, DATA_QOS),
            node.create_subscription(DiagnosticStatus, f"/{ns}/mavlink/status", statuses.append,
                                     STATUS_QOS)]
    cmd = {"bank": 0.0, "rate": 0.0, "on": True}
    next_cmd = [0.0]

    def spin(seconds: float, until=None) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            fake.pump()
            now = time.monotonic()
            if cmd["on"] and now >= next_cmd[0]:
                next_cmd[0] = now + 0.02
                msg = Vector3Stamped()
                msg.vector.x, msg.vector.y = cmd["bank"], cmd["rate"]
                cmd_pub.publish(msg)
            executor.spin_once(timeout_sec=0.002)
            if until is not None and until():
                return True
        return until is None or until()

    yield fake, odoms, statuses, cmd, spin, proc
    for sub in subs:
        node.destroy_subscription(sub)
    node.destroy_publisher(cmd_pub)
    assert proc.stop() == 0, proc.output()[-2000:]
    assert "Traceback" not in proc.output(), proc.output()[-3000:]
    fake.close()


def _status(statuses, key):
    return {kv.key: kv.value for kv in statuses[-1].values}[key] if statuses else None


def test_bridge_odometry_setpoints_rates_and_link_loss(rig):
    fake, odoms, statuses, cmd, spin, proc = rig
    assert spin(30.0, lambda: odoms and fake.targets), proc.output()[-2000:]

    # odom: ENU about the origin, the guidance's attitude contract, body twist
    o = odoms[-1]
    assert (o.header.frame_id, o.child_frame_id) == ("map", "base_link")
    p = o.pose.pose.position
    assert math.dist((p.x, p.y, p.z), ENU) < 0.02   # 1e-7 deg of lat/lon is 1.1 cm
    # the telemetry was asked for: ATTITUDE, the position message, VFR_HUD at 25 Hz
    assert spin(5.0, lambda: len([c for c in fake.commands if c.command == 511]) >= 3)
    intervals = {int(c.param1): c.param2 for c in fake.commands if c.command == 511}
    assert {30, 74} <= set(intervals) and (33 in intervals or 32 in intervals)
    assert set(intervals.values()) == {40000.0}
    q = o.pose.pose.orientation
    roll, pitch, yaw = euler_from_quaternion(q.x, q.y, q.z, q.w)
    gamma = math.atan2(1.0, math.hypot(10.0, 5.0))
    assert roll == pytest.approx(ROLL, abs=1e-6)            # right wing down stays positive
    assert yaw == pytest.approx(math.pi / 2 - YAW, abs=1e-6)
    assert pitch == pytest.approx(-gamma, abs=1e-3)         # -gamma, not the body pitch
    v = o.twist.twist.linear
    world = rotation_matrix(roll, pitch, yaw) @ np.array([v.x, v.y, v.z])
    np.testing.assert_allclose(world, [5.0, 10.0, 1.0], atol=0.02)

    # SET_ATTITUDE_TARGET field by field, for a right bank and then a left bank
    for bank in (0.3, -0.3):
        cmd["bank"] = bank
        start = time.monotonic()
        spin(1.0)
        msgs = [m for t, m in fake.targets if t > start + 0.3]
        assert msgs
        m = msgs[-1]
        r, pt, y = euler_from_wxyz(*m.q)
        assert r == pytest.approx(bank, abs=1e-5), "roll = bank, ROS sign = FRD sign"
        assert pt == pytest.approx(gamma + math.radians(TRIM_DEG), abs=2e-3)
        assert y == pytest.approx(YAW, abs=1e-5)
        assert (m.target_system, m.target_component) == (1, 1)
        assert m.type_mask == 7                          # body rates ignored, thrust sent
        assert m.thrust == pytest.approx(0.5 + 0.05 * (20.0 - AIRSPEED) + math.sin(gamma),
                                         abs=2e-3)
        assert m.body_roll_rate == m.body_pitch_rate == m.body_yaw_rate == 0.0

    # the rate: 20 Hz asked, >= 10 Hz required
    start = time.monotonic()
    spin(2.0)
    stamps = [t for t, _ in fake.targets if t > start]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    print(f"SET_ATTITUDE_TARGET rate {rate:.2f} Hz over {len(stamps)} messages")
    # (the lower bound is the requirement, not the 20 Hz asked: the count is taken by this
    # process, which a loaded machine deschedules as much as the bridge)
    assert 10.0 <= rate <= 25.0, rate
    boot = [m.time_boot_ms for t, m in fake.targets if t > start]
    assert boot == sorted(boot)
    # The gap is judged on the bridge's own send clock (time_boot_ms, its monotonic ms),
    # not on this process's receipt stamps: those add the fake's reader thread's own
    # scheduling (a 0.57 s receipt gap at load 6-8 once, with the bridge not in question).
    # A bridge that stalls (or a timer that skips) still shows here.
    print(f"worst gap: {max(np.diff(boot))} ms sent, {max(np.diff(stamps)) * 1e3:.0f} ms "
          f"received (load {os.getloadavg()[0]:.1f})")
    assert max(np.diff(boot)) < 500, max(np.diff(boot))

    # the gamma rate is integrated: 0.05 rad/s for 1 s raises the pitch by 0.05 rad
    before = euler_from_wxyz(*fake.targets[-1][1].q)[1]
    cmd["rate"] = 0.05
    spin(1.0)
    cmd["rate"] = 0.0
    spin(0.3)
    after = euler_from_wxyz(*fake.targets[-1][1].q)[1]
    # (the 1 s is this process's wall clock: on a loaded machine the commands it publishes
    # cover less of it, so the band is wide; a missing or wrong-signed integration fails)
    assert after - before == pytest.approx(0.05, abs=0.03)

    # our heartbeat: an onboard controller
    assert fake.bridge_heartbeats
    hb = fake.bridge_heartbeats[-1]
    assert hb.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER
    assert spin(3.0, lambda: _status(statuses, "in_control") == "true")
    assert _status(statuses, "mode") == "GUIDED"

    # link loss: the autopilot goes silent -> setpoints stop, status says lost
    fake.heartbeats = False
    lost_at = time.monotonic()
    assert spin(5.0, lambda: _status(statuses, "link") == "lost")
    assert time.monotonic() - lost_at < 2.5
    # The fake stamps a setpoint when its reader thread takes it from the socket: one the
    # bridge sent just before the loss can be stamped a moment after we saw the status
    # (seen once in CI, at load 2-3). Drain 0.5 s, then nothing may arrive for 1 s.
    spin(0.5)
    quiet = time.monotonic()
    spin(1.0)
    assert not [t for t, _ in fake.targets if t > quiet], "setpoints sent over a lost link"
    assert "link lost" in proc.output()
    # back: heartbeats resume -> setpoints resume
    fake.heartbeats = True
    assert spin(5.0, lambda: [t for t, _ in fake.targets if t > quiet + 1.0])
    assert _status(statuses, "link") == "up"

    # the guidance goes silent -> setpoints stop within cmd_timeout
    cmd["on"] = False
    spin(0.6)
    silent = time.monotonic()
    spin(1.0)
    assert not [t for t, _ in fake.targets if t > silent]

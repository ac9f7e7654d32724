"""Message-level conversions, parameter mapping and CLI argument handling (no DDS)."""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from liepc_guidance.core.mission import mission_id, parse_mission
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.types import AircraftState
from liepc_guidance.ros import bringup, mission_cli
from liepc_guidance.ros import params as node_params
from liepc_guidance.ros.conversions import (
    OdometryError,
    euler_from_quaternion,
    fill_odometry,
    odometry_to_state,
    path_to_document,
    quaternion_from_euler,
    rotation_matrix,
    stamp_to_ns,
    status_from_msg,
    status_to_msg,
    string_from_cdr,
)

angles = st.floats(-3.1, 3.1)


@settings(max_examples=200, deadline=None)
@given(roll=angles, pitch=st.floats(-1.5, 1.5), yaw=angles)
def test_quaternion_round_trip(roll, pitch, yaw):
    q = quaternion_from_euler(roll, pitch, yaw)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    r2, p2, y2 = euler_from_quaternion(*q)
    assert rotation_matrix(r2, p2, y2) == pytest.approx(rotation_matrix(roll, pitch, yaw),
                                                        abs=1e-9)


def _odom(state, bank=0.0, velocity=(150.0, 0.0, 0.0), stamp_ns=1_500_000_000):
    msg = Odometry()
    msg.header.frame_id = "map"
    fill_odometry(msg, stamp_ns, np.asarray(state, dtype=float), bank, np.asarray(velocity))
    return msg


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-1e5, 1e5), psi=angles, gamma=st.floats(-0.5, 0.5), bank=st.floats(-1.4, 1.4),
       vx=st.floats(-200, 200), vy=st.floats(-200, 200), vz=st.floats(-50, 50))
def test_odometry_round_trip(x, psi, gamma, bank, vx, vy, vz):
    state = [x, -2 * x, 500.0, psi, gamma]
    out = odometry_to_state(_odom(state, bank, (vx, vy, vz)))
    assert out.full[:3] == pytest.approx(state[:3], abs=1e-9)
    assert math.remainder(out.full[3] - psi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert out.full[4] == pytest.approx(gamma, abs=1e-9)
    assert out.ground_velocity == pytest.approx([vx, vy, vz], abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(psi=angles, gamma=st.floats(-0.5, 0.5), bank=st.floats(-1.4, 1.4),
       vx=st.floats(-200, 200), vy=st.floats(-200, 200), vz=st.floats(-50, 50),
       slow=st.booleans())
def test_the_plain_float_state_is_the_matrix_one(psi, gamma, bank, vx, vy, vz, slow):
    # The odometry path rotates with floats; the matrix product and with_velocity_angles
    # are the reference (a slow aircraft, < 1 m/s horizontal, keeps its attitude angles).
    v = (vx * 1e-3, vy * 1e-3, vz) if slow else (vx, vy, vz)
    msg = _odom([10.0, -20.0, 500.0, psi, gamma], bank, v)
    q, t = msg.pose.pose.orientation, msg.twist.twist.linear
    roll, pitch, yaw = euler_from_quaternion(q.x, q.y, q.z, q.w)
    world = rotation_matrix(roll, pitch, yaw) @ np.array([t.x, t.y, t.z])
    # At the course threshold (1 m/s horizontal) the two rotations' last bits decide which
    # side a speed falls on, and either answer is right (hypothesis found vx = 1, level).
    assume(abs(math.hypot(world[0], world[1]) - 1.0) > 1e-9)
    reference = AircraftState(np.array([10.0, -20.0, 500.0, yaw, -pitch]), world)
    for from_velocity in (False, True):
        out = odometry_to_state(msg, angles_from_velocity=from_velocity)
        ref = reference.with_velocity_angles() if from_velocity else reference
        assert out.ground_velocity == pytest.approx(world, rel=1e-12, abs=1e-9)
        keep = [0, 1, 2, 4]   # psi modulo 2 pi: atan2(-0.0, -1) is -pi, atan2(0.0, -1) pi
        assert out.full[keep] == pytest.approx(ref.full[keep], rel=1e-12, abs=1e-9)
        assert math.remainder(out.full[3] - ref.full[3], 2 * math.pi) == pytest.approx(
            0.0, abs=1e-9)


def test_orientation_signs_follow_the_interface():
    # Paper-sign bank +0.3 (left turn) is ROS roll -0.3; gamma +0.05 (climb) is pitch -0.05.
    msg = _odom([0, 0, 0, 0.7, 0.05], bank=0.3)
    q = msg.pose.pose.orientation
    roll, pitch, yaw = euler_from_quaternion(q.x, q.y, q.z, q.w)
    assert (roll, pitch, yaw) == pytest.approx((-0.3, -0.05, 0.7), abs=1e-12)
    assert stamp_to_ns(msg.header.stamp) == 1_500_000_000
    # The measured bank is -roll: the paper's sign again (FlyableParams.bank_measurement_time).
    assert odometry_to_state(msg).bank == pytest.approx(0.3, abs=1e-12)
    assert odometry_to_state(_odom([0, 0, 0, 2.0, -0.04], bank=-0.6),
                             angles_from_velocity=True).bank == pytest.approx(-0.6, abs=1e-12)
    # The twist is in base_link: flying along the body x axis.
    body = _odom([0, 0, 0, 0.7, 0.0], velocity=(150 * math.cos(0.7), 150 * math.sin(0.7), 0))
    assert body.twist.twist.linear.x == pytest.approx(150.0)
    assert body.twist.twist.linear.y == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("mutate, reason", [
    (lambda m: setattr(m.header, "frame_id", "odom"), "wrong_frame"),
    (lambda m: setattr(m.pose.pose.position, "x", math.nan), "not_finite"),
    (lambda m: setattr(m.twist.twist.linear, "z", math.inf), "not_finite"),
    (lambda m: [setattr(m.pose.pose.orientation, k, 0.0) for k in "xyzw"], "bad_quaternion"),
])
def test_bad_odometry_is_refused_with_a_reason(mutate, reason):
    msg = _odom([1, 2, 3, 0.1, 0.0])
    mutate(msg)
    with pytest.raises(OdometryError) as info:
        odometry_to_state(msg)
    assert info.value.reason == reason


def test_string_payload_from_cdr_keeps_raw_bytes():
    raw = serialize_message(String(data="héllo"))
    assert string_from_cdr(raw) == "héllo".encode()
    crafted = raw[:8] + b"\xff\xfe" + raw[10:]  # same length, not UTF-8
    assert string_from_cdr(crafted) == b"\xff\xfe\xa9llo"
    with pytest.raises(ValueError):
        string_from_cdr(raw[:6])
    with pytest.raises(ValueError):
        string_from_cdr(raw[:4] + (1000).to_bytes(4, "little") + raw[8:])


def test_mission_id_is_sha256_prefix_of_the_bytes():
    assert mission_id(b"abc") == "ba7816bf8f01"
    assert mission_id(b"abc ") != mission_id(b"abc")


def test_path_becomes_a_waypoint_mission():
    path = Path()
    path.header.frame_id = "map"
    for x, y, z in [(500, 1000, 0), (2500, 1000, 100)]:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = x, y, z
        path.poses.append(ps)
    mission = parse_mission(path_to_document(path))
    assert mission.legs[0].waypoints.tolist() == [[500, 1000, 0], [2500, 1000, 100]]
    path.header.frame_id = "odom"
    with pytest.raises(ValueError, match="frame"):
        path_to_document(path)
    with pytest.raises(ValueError, match="no poses"):
        path_to_document(Path(header=path.header.__class__(frame_id="map")))


def test_status_message_round_trip_and_levels():
    st_ = MissionStatus(mission_id="0123456789ab", state="active", leg=1, waypoint=2,
                        legs_completed=1, waypoints_completed=2, name="m", event="e")
    msg = status_to_msg(st_)
    assert msg.name == "mission" and msg.hardware_id == "0123456789ab"
    keys = {kv.key for kv in msg.values}
    assert {"mission_id", "state", "reason", "leg", "waypoint", "legs_completed",
            "waypoints_completed", "name", "event"} <= keys
    back = status_from_msg(msg)
    assert (back.state, back.leg, back.waypoint, back.legs_completed) == ("active", 1, 2, 1)
    assert status_from_msg(status_to_msg(MissionStatus(stamp_ns=1_234_567_890_123))).stamp_ns \
        == 1_234_567_890_123
    levels = {state: status_to_msg(MissionStatus(state=state)).level
              for state in ("active", "rejected", "stale_odometry", "outside_fence", "hold")}
    assert levels == {"active": DiagnosticStatus.OK, "rejected": DiagnosticStatus.ERROR,
                      "stale_odometry": DiagnosticStatus.WARN,
                      "outside_fence": DiagnosticStatus.WARN, "hold": DiagnosticStatus.OK}
    warned = status_to_msg(MissionStatus(state="active", warning="leg 1: wind"))
    assert warned.level == DiagnosticStatus.WARN
    assert status_from_msg(warned).warning == "leg 1: wind"


def _defaults(**changes):
    values = {s.name: (None if isinstance(s.value, type(node_params.SPECS["q_coeff"].value))
                       else s.value) for s in node_params.GUIDANCE_PARAMETERS}
    values.update(changes)
    return values


def test_parameter_defaults_map_to_the_core_config():
    s = node_params.settings_from(_defaults())
    assert s.config.model == "3d" and s.config.weights is None and s.fence is None
    assert s.config.params.bank_max == pytest.approx(math.radians(80))
    assert s.return_radius == pytest.approx(2 * s.config.params.min_turn_radius)
    s = node_params.settings_from(_defaults(model="planar", q_coeff=[1, 1, 0.02],
                                            q_h_power=[0, 0, 2], r_diag=[1.0],
                                            fence_radius=5000.0, fence_altitude_max=3000.0))
    assert s.config.weights.q_coeff == (1.0, 1.0, 0.02)
    assert s.fence.radius == 5000 and s.fence.altitude_max == 3000


@pytest.mark.parametrize("changes, words", [
    ({"model": "4d"}, "model"),
    ({"q_coeff": [1.0, 1.0]}, "needs 5 Q values"),
    ({"r_diag": [1.0, 1.0]}, "without q_coeff"),
    ({"h": 5.0}, "outside [h_min, h_max]"),
    ({"fence_polygon": [0.0, 0.0, 1.0]}, "fence_polygon"),
    ({"fence_altitude_min": 10.0, "fence_altitude_max": 0.0}, "fence_altitude_min"),
    ({"h_min": 1.0, "h_max": 0.5}, "h_min"),
])
def test_bad_parameters_are_named(changes, words):
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        node_params.settings_from(_defaults(**changes))


def test_every_parameter_has_a_described_descriptor():
    for spec in node_params.GUIDANCE_PARAMETERS:
        d = node_params.descriptor(spec)
        assert d.description
        if spec.bounds and not isinstance(spec.value, bool):
            assert d.floating_point_range or d.integer_range


def test_cli_builds_valid_documents():
    parser = mission_cli.build_parser()
    args = parser.parse_args(["waypoints", "500,1000,0", "2500,1000,100", "--timeout", "1"])
    mission = parse_mission(mission_cli.document_from_args(args))
    assert mission.legs[0].waypoints.shape == (2, 3)
    args = parser.parse_args(["loiter", "--pattern", "racetrack", "--center", "0", "0",
                              "--radius", "600", "--length", "1000", "--altitude", "300",
                              "--direction", "cw", "--turns", "2"])
    leg = parse_mission(mission_cli.document_from_args(args), 404.0).legs[0]
    assert (leg.pattern, leg.direction, leg.turns, leg.altitude) == ("racetrack", "cw", 2, 300)
    with pytest.raises(SystemExit):
        parser.parse_args(["waypoints", "1,2"])


def test_cli_and_bringup_refuse_bad_files_before_any_ros(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("legs: [{type: loiter}]\n")
    assert mission_cli.main(["send", str(bad)]) == 2
    assert "invalid mission" in capsys.readouterr().err
    assert mission_cli.main(["send", str(tmp_path / "missing.yaml")]) == 2
    assert bringup.main(["--mission", str(bad)]) == 2
    assert bringup.main(["--mission", str(tmp_path / "missing.yaml")]) == 2
    assert bringup.main(["--mission", str(bad), "--realtime-factor", "0"]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_bag_reader_puts_a_status_on_its_own_update_whatever_the_receive_order():
    """A status recorded before its command still belongs to its own update.

    Status and command are two publishers with no order between them at a recorder; a
    status without a stamp (an older bag) falls back to the bag order.
    """
    from types import SimpleNamespace

    import numpy as np

    from liepc_guidance.bags.reader import Stamped, _status_records
    origin = 10_000_000_000
    cmds = Stamped(seq=np.array([1, 3, 5]), bag_ns=np.zeros(3, np.int64),
                   stamp_ns=origin + np.array([0, 20, 40]) * 1_000_000,
                   values=np.zeros((3, 3)))
    def as_read(status):   # as rosbags deserialises it (level an int, not bytes)
        msg = status_to_msg(status)
        return SimpleNamespace(level=msg.level[0], message=msg.message, values=msg.values)

    early = as_read(MissionStatus(state="active", stamp_ns=origin + 40_000_000))
    old = as_read(MissionStatus(state="active"))   # no stamp: an older bag
    records = _status_records([(4, early), (4, old)], cmds, origin)
    assert [round(r.t, 3) for r in records] == [0.04, 0.02]


def test_bringup_pins_a_lockstep_pair_to_a_cpu_each_when_told(monkeypatch):
    from liepc_guidance import processes
    monkeypatch.setattr(bringup, "lockstep_cpus", lambda: ("0", "1"))
    parse = bringup.build_parser().parse_args
    args = ["--mission", "m.yaml"]
    assert bringup.Bringup(parse([*args, "--lockstep", "--pin"]))._pins() == {
        "sim_node": "0", "guidance_node": "1"}
    assert bringup.Bringup(parse([*args, "--lockstep"]))._pins() == {}   # the default
    assert bringup.Bringup(parse([*args, "--pin"]))._pins() == {}   # free-running: not pinned
    monkeypatch.setattr(bringup, "lockstep_cpus", lambda: None)   # one CPU
    assert bringup.Bringup(parse([*args, "--lockstep", "--pin"]))._pins() == {}
    assert processes.CPU_AFFINITY_ENV == bringup.CPU_AFFINITY_ENV

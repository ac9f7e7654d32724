"""liepc-analyze and the bag reader: plots, metrics vs the offline simulator, bad input."""

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

from liepc_guidance.bags import analysis
from liepc_guidance.bags.reader import (
    decode_batch,
    decode_stamped_floats,
    read_bag,
    yaw_pitch_roll,
)
from liepc_guidance.bags.writer import (
    SplitBagWriter,
    _FlightMessages,
    jazzy_typestore,
    quaternion_from_euler,
    write_flight_bag,
)
from liepc_guidance.core.metrics import FlightSeries, compute_metrics
from liepc_guidance.core.mission import load_mission_file
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.simulator import simulate

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def paper_run(repo_root):
    """The paper mission flown offline (3D model): mission text, mission and result."""
    path = repo_root / "config/missions/paper_mission.yaml"
    mission = load_mission_file(str(path))
    result = simulate(mission, GuidanceConfig(model="3d"), np.zeros(5), t_max=400)
    assert result.completed
    return path.read_text(encoding="utf-8"), mission, result


@pytest.fixture(scope="module")
def paper_bag(paper_run, tmp_path_factory):
    """The paper run written as a recorded flight, split every 60 s (several files)."""
    doc, _, result = paper_run
    bag = tmp_path_factory.mktemp("bags") / "paper"
    write_flight_bag(bag, FlightSeries.from_sim_result(result), doc, max_duration=60.0)
    return bag


@pytest.fixture(scope="module")
def report(paper_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert analysis.main([str(paper_bag), "--out", str(out), "--no-progress"]) == 0
    return out


# -- decoding ------------------------------------------------------------------------------


@pytest.mark.parametrize("frames", [("map", "base_link"), ("", ""), ("world_enu", "uav1/base")])
def test_fast_decoder_matches_the_rosbags_deserializer(frames):
    ts = jazzy_typestore()
    build = _FlightMessages(ts)
    rng = np.random.default_rng(1)
    quat = quaternion_from_euler(*rng.uniform(-1, 1, (3, 1)))[0]
    odom = build.odometry(123_456_789_012, rng.normal(size=3), quat, rng.normal(size=3))
    odom.header.frame_id, odom.child_frame_id = frames
    odom.twist.twist.angular.z = 0.25
    raw = build.serialize(odom)
    stamp, values = decode_stamped_floats(raw, "nav_msgs/msg/Odometry")
    back = ts.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
    p, q = back.pose.pose.position, back.pose.pose.orientation
    assert stamp == 123_456_789_012
    assert values[:7] == (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    assert values[7:10] == tuple(odom.twist.twist.linear.__dict__[k] for k in "xyz")
    assert values[12] == 0.25
    vec = build.serialize(build.vector3_stamped(5, frames[0], 1.5, -2.5, 3.5))
    assert decode_stamped_floats(vec, "geometry_msgs/msg/Vector3Stamped") == (5, (1.5, -2.5, 3.5))


def test_batch_decoder_handles_mixed_layouts():
    build = _FlightMessages(jazzy_typestore())
    msgs = []
    for i, frame in enumerate(["map", "map", "a_longer_frame", "map", "m"]):
        msgs.append(build.serialize(build.vector3_stamped(i * 10**9 + i, frame, i, -i, 0.5 * i)))
    stamps, values = decode_batch(msgs, "geometry_msgs/msg/Vector3Stamped")
    assert stamps.tolist() == [i * 10**9 + i for i in range(5)]
    assert values.tolist() == [[i, -i, 0.5 * i] for i in range(5)]


def test_quaternion_round_trip():
    rng = np.random.default_rng(2)
    roll, pitch, yaw = rng.uniform(-1.4, 1.4, (3, 50))
    y, p, r = yaw_pitch_roll(quaternion_from_euler(roll, pitch, yaw))
    np.testing.assert_allclose(np.c_[y, p, r], np.c_[yaw, pitch, roll], atol=1e-12)


# -- reading a flight back ----------------------------------------------------------------


def test_bag_reproduces_the_simulated_series(paper_run, paper_bag):
    _, _, result = paper_run
    flight = read_bag(paper_bag, progress=False)
    s = flight.series
    assert len(s) == len(result.t)
    np.testing.assert_allclose(s.t, result.t, atol=1e-9)  # integer ns stamps
    np.testing.assert_allclose(s.state[:, :3], result.state[:, :3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.state[:, 4], result.state[:, 4], atol=1e-12)
    wrapped = np.angle(np.exp(1j * (s.state[:, 3] - result.state[:, 3])))
    assert np.abs(wrapped).max() < 1e-12
    np.testing.assert_array_equal(s.bank, result.bank)  # negated twice, exactly
    np.testing.assert_array_equal(s.gamma_rate, result.gamma_rate)
    np.testing.assert_array_equal(np.isnan(s.point_error), np.isnan(result.point_error))
    np.testing.assert_array_equal(s.leg, result.leg)
    np.testing.assert_array_equal(s.waypoint, result.waypoint)
    assert flight.mission().name == "paper_mission"
    assert len(list(paper_bag.glob("paper_*.mcap"))) >= 4  # 278 s in 60 s splits


def _numbers(a, b, path=""):
    """Yield (path, x, y) for every leaf of two metric dicts."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            yield from _numbers(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            yield from _numbers(x, y, f"{path}[{i}]")
    else:
        yield path, a, b


def test_analysis_metrics_agree_with_the_offline_simulator(paper_run, report):
    """Same metric functions on both paths; only the bag's rounding differs.

    Tolerance: times are stored as integer nanoseconds (error <= 0.5 ns, plus float noise
    on sums like t_start = 200.64000000000001), positions and commands as float64 (exact),
    angles go through quaternions (about 1e-14 rad). So times to 1e-6 s, distances and
    angles to 1e-9 relative, and every count exactly.
    """
    _, mission, result = paper_run
    offline = compute_metrics(FlightSeries.from_sim_result(result, name="paper"), mission)
    recorded = json.loads((report / "metrics.json").read_text())["bags"][0]["metrics"]
    expected = json.loads(json.dumps(offline.to_dict()))
    compared = 0
    for path, x, y in _numbers(expected, recorded):
        if path == ".name":
            continue
        if isinstance(x, bool | int | str) or x is None:
            assert x == y, path
        else:
            assert y == pytest.approx(x, rel=1e-9, abs=1e-6), path
        compared += 1
    assert compared > 50
    legs = recorded["legs"]
    assert [leg["kind"] for leg in legs] == ["waypoints", "loiter", "waypoints"]
    assert recorded["waypoints_reached"] == result.waypoints_reached() == 3
    assert recorded["finish_time"] == pytest.approx(result.finish_time(), abs=1e-6)
    assert legs[1]["time_to_capture"] is not None


def test_every_plot_is_a_png(report):
    for name in analysis.PLOTS:
        data = (report / name).read_bytes()
        assert data.startswith(PNG), name
        assert len(data) > 10_000, name  # a real figure, not an empty canvas
    summary = (report / "summary.md").read_text()
    assert "| 1 | loiter |" in summary and "paper_mission" in summary


def test_several_bags_are_overlaid(paper_bag, repo_root, tmp_path):
    mission_file = repo_root / "config/missions/waypoint_single.yaml"
    mission = load_mission_file(str(mission_file))
    result = simulate(mission, GuidanceConfig(model="planar", h=0.8), np.zeros(5), t_max=60)
    other = tmp_path / "other" / "paper"  # same directory name: labels must still differ
    write_flight_bag(other, FlightSeries.from_sim_result(result), mission_file.read_text(),
                     storage="sqlite3")
    out = tmp_path / "overlay"
    report = analysis.analyze([paper_bag, other], out, progress=False)
    names = [b["name"] for b in report["bags"]]
    assert len(set(names)) == 2 and all(n.endswith("paper") for n in names)
    assert report["bags"][1]["metrics"]["waypoints_reached"] == 1
    assert report["bags"][1]["mission"] == "waypoint_single"
    for name in analysis.PLOTS:
        assert (out / name).read_bytes().startswith(PNG)


# -- bad input -----------------------------------------------------------------------------


def _fails(capsys, args):
    code = analysis.main([*args, "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("liepc-analyze: error: "), err
    return lines[0]


def test_not_a_bag(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("hello")
    assert "not a rosbag2 bag" in _fails(capsys, [str(tmp_path), "--out", str(tmp_path / "o")])
    assert "not a rosbag2 bag" in _fails(capsys, [str(tmp_path / "notes.txt"), "--out",
                                                  str(tmp_path / "o")])
    assert "no such file" in _fails(capsys, [str(tmp_path / "missing"), "--out",
                                             str(tmp_path / "o")])


def test_bag_without_odometry(tmp_path, capsys):
    build = _FlightMessages(jazzy_typestore())
    with SplitBagWriter(tmp_path / "cmd_only") as bag:
        h = bag.add_topic("/cmd", "geometry_msgs/msg/Vector3Stamped")
        bag.write(h, 0, build.serialize(build.vector3_stamped(0, "base_link", 0.1, 0, 0)))
    line = _fails(capsys, [str(tmp_path / "cmd_only"), "--out", str(tmp_path / "o")])
    assert "no odometry topic" in line and "/cmd" in line


def test_bag_with_a_wrongly_typed_topic(tmp_path, capsys):
    build = _FlightMessages(jazzy_typestore())
    with SplitBagWriter(tmp_path / "typed") as bag:
        h = bag.add_topic("/odom", "nav_msgs/msg/Odometry")
        bag.write(h, 0, build.serialize(build.odometry(0, np.zeros(3), np.r_[0, 0, 0, 1.0],
                                                       np.zeros(3))))
        bag.add_topic("/cmd", "std_msgs/msg/String")
    line = _fails(capsys, [str(tmp_path / "typed"), "--out", str(tmp_path / "o")])
    assert "/cmd has type std_msgs/msg/String" in line


def test_truncated_split_is_a_clear_error_not_a_traceback(paper_bag, tmp_path):
    bag = tmp_path / "paper"
    shutil.copytree(paper_bag, bag)
    split = bag / "paper_1.mcap"
    split.write_bytes(split.read_bytes()[: split.stat().st_size // 2])
    proc = subprocess.run([sys.executable, "-m", "liepc_guidance.bags.analysis", str(bag), "--out",
                           str(tmp_path / "o"), "--no-progress"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("liepc-analyze: error: ") and str(bag) in proc.stderr
    assert "paper_1.mcap is truncated or corrupt" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_bad_options_exit_2(paper_bag, tmp_path, capsys):
    assert analysis.main([str(paper_bag)]) == 2  # --out missing
    assert analysis.main([str(paper_bag), "--out", str(tmp_path), "--bank-max-deg", "-5"]) == 2
    assert "bounds must be positive" in capsys.readouterr().err


def test_bounds_options_change_the_violation_count(paper_run, paper_bag):
    args = analysis.parse_args([str(paper_bag), "--out", "x", "--bank-max-deg", "60"])
    bounds = analysis.Bounds(math.radians(args.bank_max_deg), math.radians(args.gamma_max_deg),
                             math.radians(args.gamma_rate_max_deg))
    flight = read_bag(paper_bag, progress=False)
    tight = compute_metrics(flight.series, flight.mission(), bounds)
    paper = compute_metrics(flight.series, flight.mission())
    assert paper.violations.bank == 0
    banked = np.count_nonzero(np.abs(paper_run[2].bank) > math.radians(60) + 1e-6)
    assert tight.violations.bank == banked > 0  # it banks at 80 deg


# -- a real closed loop ----------------------------------------------------------------------


def _node_config(repo_root):
    """The GuidanceConfig the guidance node builds from config/guidance.yaml."""
    import yaml

    from liepc_guidance.ros.params import GUIDANCE_PARAMETERS, settings_from

    values = {p.name: p.value for p in GUIDANCE_PARAMETERS if not hasattr(p.value, "name")}
    params = yaml.safe_load((repo_root / "config/guidance.yaml").read_text())
    values.update(params["/**"]["ros__parameters"])
    return settings_from(values).config


@pytest.mark.slow
@pytest.mark.ros
def test_closed_loop_bag_agrees_with_the_offline_simulator(repo_root, tmp_path):
    """liepc-bringup --lockstep --record --report against simulate() with the node's config.

    Lockstep is deterministic, so the flights are the same up to the mission start (the
    node starts the mission at the first odometry after accepting it: at most a control
    period or two later). Tolerance: times within 2 periods (0.04 s); cross-track RMS
    within 5 % (a recorder that falls behind on a loaded machine loses a few messages,
    which the reader reports as a warning; the samples it has are exact); counts exactly.
    """
    pytest.importorskip("liepc_guidance.ros.bringup")
    mission_file = repo_root / "config/missions/paper_mission.yaml"
    bag, report = tmp_path / "bag", tmp_path / "report"
    proc = subprocess.run(
        [sys.executable, "-m", "liepc_guidance.ros.bringup", "--mission", str(mission_file),
         "--lockstep", "--record", str(bag), "--report", str(report), "--wall-timeout", "400"],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    for name in analysis.PLOTS:
        assert (report / name).read_bytes().startswith(PNG)
    recorded = json.loads((report / "metrics.json").read_text())["bags"][0]["metrics"]
    mission = load_mission_file(str(mission_file))
    result = simulate(mission, _node_config(repo_root), np.zeros(5), t_max=400)
    offline = compute_metrics(FlightSeries.from_sim_result(result), mission).to_dict()
    assert recorded["completed"] and offline["completed"]
    assert recorded["waypoints_reached"] == offline["waypoints_reached"] == 3
    assert recorded["finish_time"] == pytest.approx(offline["finish_time"], abs=0.041)
    for got, want in zip(recorded["legs"], offline["legs"], strict=True):
        assert (got["kind"], got["completed"], got["waypoints_reached"]) == (
            want["kind"], want["completed"], want["waypoints_reached"])
        for key in ("t_start", "time_to_capture"):
            assert (got[key] is None) == (want[key] is None), key
            if want[key] is not None:
                assert got[key] == pytest.approx(want[key], abs=0.041), key
        for key in ("cross_track_rms", "cross_track_max"):
            if want[key] is not None:
                assert got[key] == pytest.approx(want[key], rel=0.05), key
        assert got["violations"]["total"] == want["violations"]["total"] == 0


def test_gamma_of_a_jsbsim_bag_is_the_flight_path_angle_not_the_pitch(tmp_path):
    """The reader's gamma of a JSBSim bag is the flight-path angle, not the pitch.

    The pose carries the true attitude (pitch = theta, with the angle of attack); the
    reader takes gamma from the twist, the earth-relative velocity.
    """
    pytest.importorskip("jsbsim")
    from liepc_guidance.core.metrics import Bounds
    from liepc_guidance.share import airframe
    from sim_node.backend import make_plant
    from sim_node.jsbsim_plant import JSBSimParams
    frame = airframe("c172x")
    plant = make_plant(JSBSimParams(airframe=frame), np.zeros(5))
    rows, attitude, velocity = [], [], []
    for k in range(50 * 20):  # 4 s level, then a gentle climb at 4.5 deg
        rate = math.radians(1.5) if 200 <= k < 350 else 0.0
        m = plant.measurement()
        rows.append((k / 50.0, *plant.state[:5], rate))
        attitude.append(m.attitude)
        velocity.append(m.velocity)
        plant.step(0.02, 0.0, rate)
    rows = np.array(rows)
    n = len(rows)
    nan = np.full(n, np.nan)
    series = FlightSeries(t=rows[:, 0], state=rows[:, 1:6], reference=np.full((n, 5), np.nan),
                          bank=np.zeros(n), gamma_rate=rows[:, 6], h=nan, point_error=nan,
                          cross_track=nan, leg=np.zeros(n, int), waypoint=np.zeros(n, int),
                          events=[], name="jsbsim")
    bag = tmp_path / "jsbsim"
    doc = "legs:\n  - type: waypoints\n    waypoints: [[2000, 0, 100]]\n"
    write_flight_bag(bag, series, doc, attitude=np.array(attitude), velocity=np.array(velocity))
    flight = read_bag(bag).series
    true_gamma = rows[:, 5]
    assert np.max(np.abs(flight.state[:, 4] - true_gamma)) < 1e-9
    # the pose's -pitch is not gamma: it is several degrees off (angle of attack) ...
    pitch = -np.array(attitude)[:, 1]
    assert np.max(np.abs(pitch - true_gamma)) > math.radians(1.0)
    # ... and would have counted violations of the 5 deg bound the real gamma never left
    bounds = Bounds(frame.bank_max, frame.gamma_max, frame.gamma_rate_max)
    assert np.max(np.abs(true_gamma)) < frame.gamma_max + math.radians(0.5)
    assert np.count_nonzero(np.abs(pitch) > bounds.gamma_max) > 0
    assert np.count_nonzero(np.abs(flight.state[:, 4]) > bounds.gamma_max
                            + math.radians(0.5)) == 0

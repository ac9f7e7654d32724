"""liepc-bench: the quick run, its JSON structure, the metrics and the CLI errors."""

import json
import math
import re

import numpy as np
import pytest

from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.tools import bench, scenarios
from liepc_guidance.tools.bench import goals as bench_goals
from liepc_guidance.tools.bench.l1_sweep import SWEEP_METRICS, sweep_rank_sums
from liepc_guidance.tools.bench.quality import line_quality, true_bank_beyond, turn_overshoots
from liepc_guidance.tools.bench.report import markdown
from liepc_guidance.tools.bench.ros_harness import ros_section
from liepc_guidance.tools.simulator import SimResult

P = ModelParams()


@pytest.fixture(scope="module")
def quick_report(capsys_module=None):
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = bench.main(["--quick", "--json", "--repeats", "1", "--jobs", "1",
                           "--scenarios", "waypoint_single"])
    assert code == 0
    return json.loads(out.getvalue())


def test_quick_json_has_every_section(quick_report):
    r = quick_report
    assert set(r) >= {"meta", "compute", "quality", "bounds", "ros", "goals"}
    assert r["meta"]["quick"] is True
    steps = r["compute"]["steps"]
    assert set(steps) == {"liepc_planar", "liepc_3d", "liepc_3d_adaptive", "l1", "plant"}
    assert all(v["median_us"] > 0 for v in steps.values())
    sweep = r["compute"]["sweep"]
    assert len(sweep["wall_s"]) == len(sweep["runs"]) >= 2
    assert sweep["wall_s"] == sorted(sweep["wall_s"])  # cumulative wall time grows
    assert r["compute"]["mission"]["liepc_best"]["updates"] > 1000


def test_quick_quality_compares_every_controller(quick_report):
    q = quick_report["quality"]["waypoint_single"]
    scenario = scenarios.select(["waypoint_single"])[0]
    assert set(q) == {c.key for c in scenarios.CONTROLLERS if c.flies(scenario)} >= {
        "liepc_paper", "liepc_best", "l1"}
    for m in q.values():
        assert m["completed"] and m["waypoints_reached"] == m["waypoints_total"] == 1
        assert m["violations"] == 0
    b = quick_report["bounds"]["waypoint_single"]
    assert b["metric"] == "finish_s" and b["bound_s"] > 0
    # No flight can beat the physical bound (a law's own-switch bound is an estimate).
    own = b.get("controller_bounds_s", {})
    assert all(ratio >= 1.0 for key, ratio in b["ratios"].items() if key not in own)
    assert all(b["ratios"][key] >= 0.97 for key in own)
    assert b["below_bound"] == []
    assert quick_report["ros"]["measured"] is False


def test_goals_say_met_and_margin(quick_report):
    goals = quick_report["goals"]
    assert goals, "no goal evaluated"
    for g in goals:
        assert set(g) >= {"goal", "controller", "value", "target", "met", "margin"}
        if g["value"] is not None:
            assert g["met"] == (g["margin"] >= 0)


def test_goal_margin_sign():
    g = bench_goals.Goal("x", "c", 3.0, 5.0, "<=", "m").to_dict()
    assert g["met"] and g["margin"] == 2.0
    g = bench_goals.Goal("x", "c", 1.0, 2.0, ">=", "wp").to_dict()
    assert not g["met"] and g["margin"] == -1.0


def test_markdown_has_the_four_tables(quick_report):
    text = markdown(quick_report)
    for heading in ("## 1. Compute", "## 2. Guidance quality", "## 3. Bounds", "## 4. ROS",
                    "## Goals"):
        assert heading in text
    assert "Not measured" in text
    assert "| scenario | bank TV deg/s | reversals > 20 deg |" in text
    q = quick_report["quality"]["waypoint_single"]["liepc_best"]["smoothness"]
    smooth = text[text.index("| scenario | bank TV deg/s"):]
    row = next(line for line in smooth.splitlines() if line.startswith("| waypoint_single |"))
    keys = [c.key for c in scenarios.CONTROLLERS]
    cells = row.split("|")[3].split("/")
    assert cells[keys.index("liepc_best")].strip() == str(q["bank_reversals"])


def _result(xy: np.ndarray, waypoint: np.ndarray) -> SimResult:
    k = len(xy)
    state = np.zeros((k, 5))
    state[:, :2] = xy
    nan = np.full(k, np.nan)
    return SimResult(t=np.arange(k) * 0.02, state=state, reference=np.zeros((k, 5)),
                     bank=np.zeros(k), gamma_rate=np.zeros(k), h=nan, point_error=nan,
                     cross_track=nan, leg=np.zeros(k, int), waypoint=waypoint)


def test_line_capture_is_timed_from_the_flight_start_on_the_measured_leg():
    mission = parse_mission({"legs": [{"type": "waypoints",
                                       "waypoints": [[500, 0, 0], [9000, 0, 0]]}]}, 0.0)
    k = 1000                                    # 20 s at 50 Hz
    t = np.arange(k) * 0.02
    x = 100.0 * t
    y = -100.0 * np.exp(-t / 2.0)               # 100 m off, closing with a 2 s time constant
    y[800:] += 0.5                              # a standing 0.5 m offset from 16 s
    wp = (t >= 2.0).astype(int)                 # the long leg from 2 s
    out = line_quality(mission, _result(np.column_stack([x, y]), wp), 1)
    assert out["leg_start_s"] == pytest.approx(2.0)
    assert out["start_offset_m"] == pytest.approx(100.0 * math.exp(-1.0), rel=1e-6)
    # |y| < 20 m for good from t = 2 ln 5 = 3.22 s (the flight's clock, not the leg's)
    assert out["capture_s"] == pytest.approx(2.0 * math.log(5.0), abs=0.03)
    assert out["xt_max_m"] == pytest.approx(20.0, abs=0.2)
    # 11-20 s: the last 0.4 m of the approach, then the standing 0.5 m for 4 of 9 s
    assert 0.3 < out["xt_rms_second_half_m"] < 0.4
    # a pass through the band that leaves it again is no capture; never within: None
    wobble = np.column_stack([x, 30.0 * np.sin(t)])
    assert line_quality(mission, _result(wobble, wp), 1)["capture_s"] is None
    assert line_quality(mission, _result(wobble, np.zeros(k, int)), 1) == {"capture_s": None}


def test_overshoot_is_the_swing_beyond_the_outgoing_leg():
    mission = parse_mission({"legs": [{"type": "waypoints",
                                       "waypoints": [[1000, 0, 0], [1000, 1000, 0]]}]}, 0.0)
    # East along y = 0 to x = 900, then a swing out to x = 1030 while heading north.
    approach = np.column_stack([np.linspace(0, 900, 50), np.zeros(50)])
    swing = np.column_stack([1000 + 30 * np.sin(np.linspace(0, math.pi, 50)),
                             np.linspace(0, 800, 50)])
    xy = np.vstack([approach, swing])
    wp = np.r_[np.zeros(50, int), np.ones(50, int)]
    assert turn_overshoots(mission, _result(xy, wp), P.gamma_max) == [
        pytest.approx(30.0, abs=0.1)]
    # A turn inside the corner scores nothing.
    inside = np.column_stack([900 + 80 * np.sin(np.linspace(0, math.pi / 2, 50)),
                              np.linspace(0, 800, 50)])
    xy = np.vstack([approach, inside])
    assert turn_overshoots(mission, _result(xy, wp), P.gamma_max) == [0.0]


def test_climbing_turns_are_not_overshoots():
    mission = parse_mission({"legs": [{"type": "waypoints",
                                       "waypoints": [[1000, 0, 0], [1000, 1000, 1000]]}]}, 0.0)
    xy = np.column_stack([np.linspace(0, 2000, 20), np.zeros(20)])
    assert turn_overshoots(mission, _result(xy, np.ones(20, int)), P.gamma_max) == []


def test_cli_rejects_bad_arguments(capsys):
    assert bench.main(["--scenarios", "no_such_scenario", "--no-compute"]) == 2
    assert "no_such_scenario" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        bench.main(["--repeats", "0"])
    assert exc.value.code == 2


def test_scenario_set_covers_the_issue():
    names = {s.name for s in scenarios.scenarios()}
    assert {"loiter_paper", "loiter_outside", "loiter_tight_centre", "racetrack", "figure8",
            "waypoints_three", "route_sharp", "climb_3d", "paper_mission"} <= names
    wind = [s for s in scenarios.scenarios() if s.name.endswith("_wind")]
    assert wind and all(math.hypot(*s.wind) == pytest.approx(10.0) and s.bank_tau == 0.5
                        for s in wind)
    for s in scenarios.scenarios():  # every mission document parses for every controller
        for c in scenarios.CONTROLLERS:
            s.mission(s.configure(c.config(s.model), c.knows_lag).params, c.loiter,
                      c.waypoints)


@pytest.mark.ros
@pytest.mark.slow
def test_ros_section_measures_the_real_nodes():
    import os
    from pathlib import Path
    state = Path(os.environ["LIEPC_STATE_DIR"])    # the session's (conftest)
    files = set(state.iterdir())
    r = ros_section(True, 2.0, 10.0)
    # its guidance nodes kept their resume files in a folder of their own, now removed
    assert os.environ["LIEPC_STATE_DIR"] == str(state) and set(state.iterdir()) == files
    if not r["measured"] and r["reason"].startswith("nodes not available"):
        pytest.skip(r["reason"])
    assert r["measured"], r
    v = r["values"]
    for node in ("guidance", "echo", "echo_raw"):
        assert v[f"latency_{node}_samples"] > 20
        assert (0 < v[f"latency_{node}_p50_ms"] <= v[f"latency_{node}_p99_ms"]
                <= v[f"latency_{node}_max_ms"])
        assert v[f"latency_{node}_cpu_us_per_msg"] > 0
    assert v["lockstep_simulated_s"] > 0 and v["lockstep_x_real_time"] > 0
    assert v["lockstep_cpu_ms_per_sim_s"] > 0 and v["lockstep_floor_cpu_ms_per_sim_s"] > 0
    # the true floor, and what each process costs per step
    assert v["lockstep_pingpong_x_real_time"] > 0
    if len(os.sched_getaffinity(0)) >= 2:   # bringup --pin next to it (a CPU each)
        assert v["lockstep_pinned_x_real_time"] > 0 and "lockstep_pinned_error" not in v
        assert v["lockstep_pinned_per_step_sim_node_cpu_us"] > 0
    # the composed lockstep (one process) next to the separate processes, for both plants
    assert v["lockstep_composed_x_real_time"] > 0 and "lockstep_composed_error" not in v
    for key in ("lockstep_per_step_sim_node_cpu_us", "lockstep_per_step_guidance_node_cpu_us",
                "lockstep_composed_per_step_composed_cpu_us",
                "lockstep_pingpong_per_step_pingpong_ping_cpu_us"):
        assert v[key] > 0, key
    import importlib.util
    if importlib.util.find_spec("jsbsim") is not None:   # both plants in one run
        assert v["lockstep_jsbsim_plant"] == "jsbsim c172x"
        assert v["lockstep_jsbsim_x_real_time"] > 0 and v["lockstep_jsbsim_floor_x_real_time"] > 0
        assert v["lockstep_jsbsim_composed_per_step_composed_cpu_us"] > 0
    # this machine only: LOCALHOST, or (the default since the loopback UDP transport)
    # SYSTEM_DEFAULT with the package's loopback profile (ros/environment.py)
    assert r["discovery_range"] == "LOCALHOST" or (
        r["discovery_range"] == "SYSTEM_DEFAULT"
        and os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("fastdds_udp_loopback.xml"))


def test_tree_cpu_counts_a_process_and_its_descendants():
    import subprocess
    import sys

    from liepc_guidance.tools.bench.ros_harness import tree_cpu_s

    # a child that starts a CPU-burning grandchild, then sleeps
    burn = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.3: pass\n" \
           "print('done', flush=True)\ntime.sleep(60)"
    child = subprocess.Popen(
        [sys.executable, "-c", "import subprocess, sys, time\n"
         f"g = subprocess.Popen([sys.executable, '-c', {burn!r}], stdout=sys.stdout)\n"
         "time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "done"   # the grandchild burnt 0.3 s
        cpu = tree_cpu_s([child.pid, 1 << 30])
        assert cpu[child.pid] >= 0.29      # its own CPU is ~0: the grandchild's counts
        assert cpu[1 << 30] == 0.0         # no such process
    finally:
        subprocess.run(["pkill", "-KILL", "-P", str(child.pid)], check=False)
        child.kill()
        child.wait()


def test_sweep_rank_sums_prefer_the_better_period():
    good = dict.fromkeys(SWEEP_METRICS, 1.0)
    bad = dict.fromkeys(SWEEP_METRICS, 2.0)
    result = {"l1_T5": {"calm": good, "wind": good}, "l1_T9": {"calm": bad, "wind": bad}}
    sums = sweep_rank_sums(result)
    n = 2 * len(SWEEP_METRICS)
    assert sums == {"l1_T5": n * 1.0, "l1_T9": n * 2.0}
    tie = {"l1_T5": {"calm": good, "wind": good}, "l1_T9": {"calm": good, "wind": good}}
    assert sweep_rank_sums(tie) == {"l1_T5": n * 1.5, "l1_T9": n * 1.5}


def _flight(**values):
    return {"waypoints_total": 3, "waypoints_reached": 3, "violations": 0, **values}


def test_goals_from_the_file_are_judged_on_a_known_table():
    book = bench_goals.parse_goals({
        "flights": {"controllers": ["a", "b"], "groups": [
            {"scenarios": ["route", "missing"], "checks": [
                {"goal": "waypoints reached", "value": "waypoints_reached",
                 "target": "waypoints_total", "sense": ">=", "unit": "wp"},
                {"goal": "below ref ({target:.1f} m)", "value": "overshoot_max_m",
                 "target": {"controller": "ref", "value": "overshoot_max_m"}, "sense": "<=",
                 "unit": "m", "optional": True}]},
            {"scenarios": ["loiter"], "requires": "loiter", "checks": [
                {"goal": "ratio", "value": "bound_ratio", "target": 1.1, "sense": "<=",
                 "unit": "x"},
                {"goal": "rms", "value": "loiter.xt_rms_m", "target": 0.5, "sense": "<=",
                 "unit": "m"}]}]},
        "compute": [{"goal": "step", "controller": "c", "value": "steps.x.median_us",
                     "target": 25, "sense": "<=", "unit": "us"}]})
    table = {"route": {"a": _flight(waypoints_reached=2, overshoot_max_m=3.0),
                       "b": _flight(), "ref": _flight(overshoot_max_m=4.0)},
             "loiter": {"a": _flight(loiter={"capture_s": None}), "b": _flight()}}
    bound = {"loiter": {"ratios": {"a": 1.5}}}
    goals = bench_goals.evaluate(book, table, bound, {"steps": {"x": {"median_us": 20.0}}})
    got = [(g["goal"], g["controller"], g["value"], g["target"], g["met"]) for g in goals]
    assert got == [
        ("route: waypoints reached", "a", 2.0, 3.0, False),
        ("route: below ref (4.0 m)", "a", 3.0, 4.0, True),
        ("loiter: ratio", "a", 1.5, 1.1, False),
        ("loiter: rms", "a", None, 0.5, None),  # not captured: reported, not met
        ("route: waypoints reached", "b", 3.0, 3.0, True),  # b has no overshoot: left out
        ("step", "c", 20.0, 25.0, True),  # b's loiter flight has no loiter section
    ]


def test_goals_of_a_plant_group_judge_that_plant_only():
    book = bench_goals.parse_goals({"flights": {"controllers": ["a", "b"], "groups": [
        {"scenarios": ["loiter"], "plant": "jsbsim:c172x", "controllers": ["b", "c"],
         "checks": [
             {"goal": "ratio", "value": "bound_ratio", "target": 1.2, "sense": "<=",
              "unit": "x"},
             {"goal": "xt below npfg ({target:.1f} m)", "value": "xt",
              "target": {"controller": "npfg", "value": "xt"}, "sense": "<=",
              "unit": "m"}]}]}})
    assert book.groups[0].plant == "jsbsim:c172x"
    kinematic = {"loiter": {"b": _flight(xt=0.1), "npfg": _flight(xt=9.0)}}
    jsbsim = {"loiter": {"a": _flight(xt=0.1), "b": _flight(xt=2.0), "c": _flight(xt=0.5),
                         "npfg": _flight(xt=1.0)}}
    bounds = {"jsbsim:c172x": {"loiter": {"ratios": {"b": 1.1, "c": 1.3}}}}
    goals = bench_goals.evaluate(book, kinematic, {}, None, {"jsbsim:c172x": jsbsim}, bounds)
    got = [(g["goal"], g["controller"], g["value"], g["target"], g["met"]) for g in goals]
    assert got == [  # a is not judged by this group; c only here; the kinematic table unused
        ("jsbsim:c172x loiter: ratio", "b", 1.1, 1.2, True),
        ("jsbsim:c172x loiter: xt below npfg (1.0 m)", "b", 2.0, 1.0, False),
        ("jsbsim:c172x loiter: ratio", "c", 1.3, 1.2, False),
        ("jsbsim:c172x loiter: xt below npfg (1.0 m)", "c", 0.5, 1.0, True),
    ]
    # a plant that was not flown gives no goals
    assert bench_goals.evaluate(book, kinematic, {}, None) == []
    with pytest.raises(bench_goals.GoalFileError, match="'controllers' must be a list"):
        bench_goals.parse_goals({"flights": {"controllers": [], "groups": [
            {"scenarios": [], "checks": [], "controllers": "b"}]}})


@pytest.mark.parametrize(("doc", "message"), [
    ({"flights": {"controllers": []}}, "missing 'groups'"),
    ({"flights": {"controllers": [], "groups": [{"scenarios": [], "checks": [
        {"goal": "g", "value": "v", "target": 1, "sense": "<", "unit": "m"}]}]}},
     "'sense' must be one of"),
    ({"flights": {"controllers": [], "groups": [{"scenarios": [], "checks": [
        {"goal": "g", "value": "v", "target": 1, "sense": "<=", "unit": "m", "x": 1}]}]}},
     "unknown key(s) ['x']"),
    ({"flights": {"controllers": [], "groups": [{"scenarios": [], "checks": [
        {"goal": "g", "value": "v", "target": True, "sense": "<=", "unit": "m"}]}]}},
     "'target' must be"),
    ({"compute": [{"goal": "g", "value": "v", "target": "path", "sense": "<=", "unit": "m",
                   "controller": "c"}]}, "'target' must be a number"),
    (["not", "a", "mapping"], "expected a mapping"),
])
def test_bad_goals_documents_are_named(doc, message):
    with pytest.raises(bench_goals.GoalFileError, match=re.escape(message)):
        bench_goals.parse_goals(doc, "goals.yaml")


def test_the_installed_goals_file_loads():
    book = bench_goals.load_goals()
    assert "liepc_best" in book.controllers and book.groups and book.compute
    # issue 13's airframe goals: every one of its JSBSim scenarios is judged on its plant
    from liepc_guidance.tools import scenarios
    judged = {(g.plant, name) for g in book.groups for name in g.scenarios}
    for name in scenarios.AIRFRAME_GOALS:
        frame = scenarios.select([name])[0].airframe
        assert (f"jsbsim:{frame}", name) in judged, name


def test_cli_rejects_a_bad_goals_file_before_flying(tmp_path, capsys):
    bad = tmp_path / "goals.yaml"
    bad.write_text("flights: [1, 2\n")
    assert bench.main(["--goals", str(bad), "--no-compute", "--scenarios", "loiter_paper"]) == 2
    assert "is not YAML" in capsys.readouterr().err
    assert bench.main(["--goals", str(tmp_path / "none.yaml"), "--no-compute"]) == 2
    assert "cannot read goals file" in capsys.readouterr().err


def test_plant_names_are_checked_before_any_flight(capsys):
    from liepc_guidance.tools.bench.plants import choice_of
    assert choice_of("kinematic").kind == "kinematic"
    assert choice_of("jsbsim:c172x").aircraft == "c172x"
    for bad in ("jsbsim", "jsbsim:", "jsbsim:no_such_airframe", "x-plane"):
        with pytest.raises(ValueError, match="plant"):
            choice_of(bad)
    assert bench.main(["--no-compute", "--plants", "jsbsim:no_such_airframe"]) == 2
    assert "no_such_airframe" in capsys.readouterr().err


def test_true_bank_beyond_the_bound_counts_the_roll_not_the_command():
    k = 200
    result = _result(np.zeros((k, 2)), np.zeros(k, int))
    bank_max = math.radians(45.0)
    assert true_bank_beyond(result, bank_max) == {}        # no true bank recorded
    roll = np.full(k, 44.0)
    roll[50:100] = 45.4       # within the 0.5 deg tolerance: not beyond
    roll[120:150] = -46.0     # 30 updates of 0.02 s beyond, right turn (paper sign < 0)
    roll[160] = 47.5
    result.bank_true = np.radians(roll)
    out = true_bank_beyond(result, bank_max)
    assert out["true_bank_over_s"] == pytest.approx(31 * 0.02)
    assert out["true_bank_max_deg"] == pytest.approx(47.5)


def test_the_simulator_records_the_plants_true_bank():
    # the kinematic plant with a 0.5 s roll lag: its bank follows the command late (first
    # order: the step from 0 towards the first command), never beyond the bound
    lagged, = scenarios.select(["racetrack_tight_lag"])
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    mission, result, flown = bench.quality.fly(lagged, best)
    assert flown.bank_lag == 0.5 and result.bank_true.shape == result.bank.shape
    assert result.bank_true[0] == 0.0
    assert result.bank_true[1] == pytest.approx(result.bank[0] * (1 - math.exp(-0.02 / 0.5)),
                                                rel=1e-6)
    assert np.max(np.abs(result.bank_true)) <= flown.params.bank_max + 1e-9


def test_jsbsim_plant_flies_the_airframe_and_skips_what_it_cannot_fly():
    from liepc_guidance.tools.bench.plants import plant_for
    from liepc_guidance.tools.bench.quality import quality_table
    from sim_node.jsbsim_plant import JSBSimParams

    single, tight = scenarios.select(["waypoint_single", "loiter_tight_centre"])
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    flight = plant_for("jsbsim:f16", single, single.configure(best.config("planar"), True),
                       True, (3, 9))
    assert isinstance(flight.spec, JSBSimParams) and flight.angles_from_velocity
    assert flight.spec.turbulence_severity == 3 and flight.spec.turbulence_seed == 9
    assert flight.config.params.speed == pytest.approx(150.0)  # the f16's cruise speed
    assert flight.config.npfg_roll_tc == flight.config.bank_lag > 0  # told its roll lag
    paper = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_paper")
    untold = plant_for("jsbsim:f16", single, paper.config("planar"), False)
    assert untold.config.bank_lag == 0.0  # the paper's law is not told the lag
    skipped: dict = {}
    table = quality_table([tight], 1, False, "jsbsim:f16", skipped)
    assert table == {"loiter_tight_centre": {}}  # R = 500 m < the f16's R_min
    assert all("minimum turn radius" in why for why in skipped.values()) and skipped


def test_scenarios_are_checked_against_their_own_wind():
    """A circle the bank limit cannot hold downwind is refused for the airframe, not flown."""
    from liepc_guidance.core.mission import MissionError

    windy, calm = scenarios.select(["loiter_outside_wind", "loiter_outside"])
    f16 = scenarios.airframe_of("f16").model_params()
    with pytest.raises(MissionError, match=r"10\.0 m/s wind.* below 1124\.4 m"):
        windy.mission(f16)  # R = 1000 m; downwind at 160 m/s the f16 needs 1124 m
    assert calm.mission(f16).legs  # the same circle in calm air: R_min 988 m
    assert windy.mission(ModelParams()).legs  # the paper aircraft: 460 m in that wind


def test_render_prints_the_markdown_of_a_saved_report(quick_report, tmp_path, capsys):
    saved = tmp_path / "bench.json"
    saved.write_text(json.dumps(quick_report))
    assert bench.main(["--render", str(saved)]) == 0
    assert capsys.readouterr().out == markdown(quick_report)
    (tmp_path / "bad.json").write_text("[1, 2]")
    assert bench.main(["--render", str(tmp_path / "bad.json")]) == 2
    assert "not a liepc-bench JSON report" in capsys.readouterr().err


def test_compare_tells_a_changed_flight_from_a_new_run(quick_report, tmp_path, capsys):
    """Wall times and meta data differ between any two runs; a flight result must not."""
    import copy
    rerun = copy.deepcopy(quick_report)
    rerun["meta"]["date"] = "another day"
    for row in rerun["quality"]["waypoint_single"].values():
        row["wall_s"] = row.get("wall_s", 0.0) + 1.0
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(quick_report))
    b.write_text(json.dumps(rerun))
    assert bench.main(["--compare", str(a), str(b)]) == 0
    assert "flight results identical" in capsys.readouterr().out
    # one metric of one controller moves by 1e-9 relative: a difference, unless tolerated
    row = rerun["quality"]["waypoint_single"]["liepc_best"]
    key = next(k for k, v in row.items() if isinstance(v, float) and v and k != "wall_s")
    row[key] *= 1.0 + 1e-9
    b.write_text(json.dumps(rerun))
    assert bench.main(["--compare", str(a), str(b)]) == 1
    assert f"quality/waypoint_single/liepc_best/{key}" in capsys.readouterr().out
    assert bench.main(["--compare", str(a), str(b), "--tolerance", "1e-6"]) == 0
    capsys.readouterr()
    (tmp_path / "bad.json").write_text("{}")
    assert bench.main(["--compare", str(a), str(tmp_path / "bad.json")]) == 2
    assert "not a liepc-bench --json benchmark report" in capsys.readouterr().err

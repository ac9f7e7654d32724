"""The JSBSim plant (sim_node/jsbsim_plant.py) and the airframe files, without ROS.

Trim of every shipped airframe, the inner loop's step responses against the limits that
docs/PLANT.md documents, frames and signs, determinism, atmosphere options, errors, and a
short closed-loop flight of the guidance through the offline simulator.
"""

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core.airframe import AirframeError, find_airframe, load_airframe
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.types import AircraftState, FlyableParams, GuidanceConfig
from liepc_guidance.share import airframe, airframes_dir
from liepc_guidance.tools.simulator import simulate
from sim_node import step_response
from sim_node.backend import make_plant
from sim_node.jsbsim_plant import JSBSimParams, PlantError
from sim_node.plant import GRAVITY, Plant, PlantParams

pytest.importorskip("jsbsim")
ROOT = Path(__file__).resolve().parent.parent
ALL_FILES = sorted(p.stem for p in (ROOT / "config" / "airframes").glob("*.yaml"))
SHIPPED = [name for name in ALL_FILES if not airframe(name).kinematic_only]
"""The shipped airframes with a JSBSim model (slow25 is kinematic only)."""

# The step-response limits docs/PLANT.md documents (measured values there, with margin):
# bank step t63 and t90 (s), bank overshoot (deg); gamma step t90 (s), overshoot (deg).
DOCUMENTED = {
    "c172x": {"bank_t63": 0.8, "bank_t90": 1.2, "bank_overshoot": 1.5, "gamma_t90": 1.2,
              "gamma_overshoot": 1.2, "turn_t63": 1.1},
    "f16": {"bank_t63": 1.0, "bank_t90": 1.7, "bank_overshoot": 1.5, "gamma_t90": 1.6,
            "gamma_overshoot": 1.8, "turn_t63": 2.3},
}


def plant(name="c172x", initial=(0.0, 0.0, 0.0, 0.0, 0.0), **options):
    return make_plant(JSBSimParams(airframe=airframe(name), **options), np.array(initial))


def fly(p, seconds, bank=0.0, gamma_rate=0.0, rate=50.0):
    rows = []
    for _ in range(int(round(seconds * rate))):
        p.step(1.0 / rate, bank, gamma_rate)
        rows.append(np.concatenate([p.state, p.ground_velocity()]))
    return np.array(rows)


def test_every_shipped_airframe_is_documented_and_installed():
    assert sorted(DOCUMENTED) == SHIPPED and {"c172x", "f16"} <= set(SHIPPED)
    doc = (ROOT / "docs" / "PLANT.md").read_text(encoding="utf-8")
    for name in ALL_FILES:
        assert f"| {name} |" in doc
    assert airframes_dir().is_dir()


@pytest.mark.parametrize("name", SHIPPED)
def test_trim_succeeds_and_holds_level_flight(name):
    frame = airframe(name)
    p = plant(name)
    assert set(p.trim) == {"ail", "elev", "rud", "thr"}
    assert all(-1.0 <= v <= 1.0 for v in p.trim.values()) and 0.0 < p.trim["thr"] < 1.0
    rows = fly(p, 10.0)
    assert abs(p.airspeed - frame.cruise_speed) < 0.5
    assert np.max(np.abs(rows[:, 2])) < 2.0          # altitude held within 2 m
    assert np.max(np.abs(np.degrees(rows[:, 5]))) < 1.0  # wings level
    # flying east (psi = 0 in ENU): x grows at V, y stays
    assert rows[-1, 0] == pytest.approx(10.0 * frame.cruise_speed, rel=0.01)
    assert abs(rows[-1, 1]) < 5.0


@pytest.mark.parametrize("name", SHIPPED)
def test_step_responses_within_documented_rise_time_and_overshoot(name):
    res = step_response.responses(airframe(name))
    lim = DOCUMENTED[name]
    bank, gamma, turn = res["bank"], res["gamma"], res["turn_rate"]
    assert 0.1 < bank.t63 <= lim["bank_t63"] and bank.t90 <= lim["bank_t90"]
    assert bank.overshoot <= lim["bank_overshoot"]
    assert gamma.t90 <= lim["gamma_t90"] and gamma.overshoot <= lim["gamma_overshoot"]
    assert bank.t63 < turn.t63 <= lim["turn_t63"]  # the turn lags the bank
    # the documented lag of the airframe file is the flown one, not the bank's t63
    assert airframe(name).roll_time_constant >= turn.t63 * 0.9
    # the bank settles on the command
    settled = np.array(bank.response)[np.array(bank.t) > 6.0]
    assert np.max(np.abs(settled - bank.step)) < 1.0


def test_paper_sign_left_turn_and_bank_limit():
    p = plant("c172x")
    rows = fly(p, 6.0, bank=math.radians(80.0))  # beyond the 45 deg limit
    assert math.degrees(p.bank) == pytest.approx(45.0, abs=1.0)
    course = np.unwrap(rows[:, 3])
    assert course[-1] - course[-50] > 0.1  # positive bank = left turn: psi increasing
    # steady turn rate g tan(phi) / V, from the velocity
    rate = (course[-1] - course[-51]) / 1.0
    assert rate == pytest.approx(9.80665 * math.tan(p.bank) / p.airspeed, rel=0.08)


def test_gamma_bound_is_enforced_on_the_commanded_climb():
    frame = airframe("c172x")
    p = plant("c172x")
    rows = fly(p, 20.0, gamma_rate=frame.gamma_rate_max)
    gamma = rows[:, 4]
    assert math.degrees(gamma[-1]) == pytest.approx(math.degrees(frame.gamma_max), abs=0.3)
    assert np.max(gamma) < frame.gamma_max + math.radians(1.0)
    assert abs(p.airspeed - frame.cruise_speed) < 3.0  # the autothrottle holds on in the climb


def test_initial_state_is_placed_in_enu_about_the_origin():
    p = plant("c172x", initial=(1500.0, -700.0, 120.0, math.radians(30.0), 0.0))
    assert p.state[:3] == pytest.approx([1500.0, -700.0, 120.0], abs=0.02)
    assert p.state[3] == pytest.approx(math.radians(30.0), abs=2e-3)
    v = p.ground_velocity()
    assert math.hypot(v[0], v[1]) == pytest.approx(50.0, abs=0.1)


def test_measurement_has_the_true_attitude_and_velocity_angles():
    p = plant("c172x")
    fly(p, 4.0, bank=math.radians(30.0))
    m = p.measurement()
    roll, pitch, yaw = m.attitude
    assert roll == pytest.approx(-p.bank)  # ROS sign: right wing down positive
    v = m.velocity
    assert m.state[3] == math.atan2(v[1], v[0])
    assert m.state[4] == math.atan2(v[2], math.hypot(v[0], v[1]))
    # the same as the guidance's velocity angles, bit for bit
    seen = AircraftState(m.state, m.velocity).with_velocity_angles()
    assert np.array_equal(seen.full, m.state)
    # body yaw differs from the course by the sideslip/wind (small here, but not zero)
    assert abs(math.remainder(yaw - m.state[3], 2 * math.pi)) < math.radians(5.0)


def test_measurement_noise_is_seeded_and_leaves_the_truth_alone():
    a = plant("c172x", noise_position=2.0, noise_angle=math.radians(1.0), noise_seed=4)
    b = plant("c172x", noise_position=2.0, noise_angle=math.radians(1.0), noise_seed=4)
    ms = [a.measurement() for _ in range(400)]
    assert np.array_equal(ms[0].state, b.measurement().state)
    err = np.array([m.state[:3] - a.state[:3] for m in ms])
    assert np.std(err) == pytest.approx(2.0, rel=0.15)
    course = np.array([m.state[3] - a.state[3] for m in ms])
    assert np.degrees(np.std(course)) == pytest.approx(1.0, rel=0.15)
    speed = [np.linalg.norm(m.velocity) for m in ms]
    assert np.ptp(speed) < 1e-9  # noise turns the velocity, keeps its magnitude


def test_jsbsim_is_deterministic_and_turbulence_is_seeded():
    def run(**kw):
        return fly(plant("c172x", **kw), 5.0, bank=math.radians(20.0))

    calm = run()
    assert np.array_equal(calm, run())
    turb = run(turbulence_severity=4, turbulence_seed=1)
    assert np.array_equal(turb, run(turbulence_severity=4, turbulence_seed=1))
    other = run(turbulence_severity=4, turbulence_seed=2)
    assert not np.array_equal(turb, other)
    assert np.max(np.abs(turb[:, 5] - calm[:, 5])) > math.radians(0.05)


def test_steady_wind_is_the_ground_minus_the_air_velocity():
    p = plant("c172x", wind=(0.0, 10.0))  # 10 m/s toward the north, across the track
    fly(p, 10.0)
    ground = p.ground_velocity()
    assert abs(p.airspeed - 50.0) < 1.0
    # the air mass moves at the wind: |ground - wind| is the airspeed, |ground| is not
    assert np.linalg.norm(ground - [0.0, 10.0, 0.0]) == pytest.approx(p.airspeed, abs=0.3)
    assert abs(np.linalg.norm(ground) - p.airspeed) > 0.5
    # the yaw damper points the nose into the relative wind: heading south of the course
    _, _, yaw = p.attitude()
    assert math.degrees(math.remainder(yaw - p.state[3], 2 * math.pi)) < -5.0


def test_kinematic_plant_measurement_is_its_measure():
    params = PlantParams(noise_position=1.0, noise_angle=0.01, noise_seed=3)
    a, b = Plant(params, np.zeros(5)), Plant(params, np.zeros(5))
    a.step(0.02, 0.3, 0.01)
    b.step(0.02, 0.3, 0.01)
    m = a.measurement()
    assert np.array_equal(m.state, b.measure())
    # The roll is measured with the angle noise too, from a stream of its own (the pose's
    # draws are those of measure()): sensor-noise flights of a guidance reading the bank.
    roll_noise = float(np.random.default_rng([3, 1]).normal(0.0, 0.01))
    assert m.attitude == (-a.bank + roll_noise, -m.state[4], m.state[3])
    assert np.array_equal(m.velocity, a.ground_velocity())


def test_airframe_configures_the_guidance():
    frame = airframe("c172x")
    config = frame.configure(GuidanceConfig(h=1.0))
    assert config.params.speed == 50.0 and config.h == 1.0
    assert config.params.bank_max == pytest.approx(math.radians(45.0))
    assert config.bank_lag == frame.roll_time_constant
    # the model's g is the turn it really flies: R_min grows by 1 / turn_rate_factor
    assert config.params.gravity == pytest.approx(9.80665 * frame.turn_rate_factor)
    assert frame.min_turn_radius == pytest.approx(
        50.0**2 / (9.80665 * frame.turn_rate_factor * 1.0), rel=1e-3)
    # the flyable defaults come from the file; the paper's law (off) stays off
    assert config.flyable.bank_rate_max == pytest.approx(math.radians(60.0))
    assert frame.configure(GuidanceConfig(flyable=FlyableParams.off())).flyable == \
        FlyableParams.off()


def test_airframe_guidance_defaults_are_validated_and_applied(tmp_path):
    text = (ROOT / "config" / "airframes" / "c172x.yaml").read_text()
    for unset in ("lag_h_factor", "climb_fraction"):
        assert unset not in text
    text = text.replace("  bank_rate_max_deg: 60.0", "  bank_rate_max_deg: 40.0\n"
                        "  lag_h_factor: 3.0\n  climb_fraction: 0.8")
    text = text.replace("join_radius_factor: 1.0", "join_radius_factor: 1.3")
    text = text.replace("turn_h_factor: 0.3", "turn_h_factor: 0.7")
    frame = load_airframe(_write(tmp_path, text))
    config = frame.configure(GuidanceConfig())
    fly = config.flyable
    assert (fly.lag_h_factor, fly.turn_h_factor, fly.climb_fraction) == (3.0, 0.7, 0.8)
    assert fly.bank_rate_max == pytest.approx(math.radians(40.0))
    assert fly.join_radius_factor == frame.join_radius_factor == 1.3
    # both airframes plan their loiter join from the led pose (the default: their own)
    assert fly.join_lead_factor == frame.join_lead_factor == 1.0
    assert airframe("f16").configure(GuidanceConfig()).flyable.join_lead_factor == 1.0
    assert FlyableParams().join_lead_factor == 0.0
    # the f16 costs its join's arrival drift by its own share (0: the planner's default)
    assert airframe("f16").configure(GuidanceConfig()).flyable.join_drift_share == 1.75
    assert fly.join_drift_share == FlyableParams().join_drift_share == 0.0
    assert frame.join_drift_share is None
    assert config.wind_filter_time == frame.wind_filter_time == 0.05
    # the c172x takes the measured flight-path angle (its pitch loop follows late)
    assert fly.gamma_filter_factor == frame.gamma_filter_factor == 0.0
    assert airframe("f16").configure(GuidanceConfig()).flyable.gamma_filter_factor == \
        FlyableParams().gamma_filter_factor == 1.0
    # the c172x's altitude channel has its own prediction interval, the f16's is h
    assert fly.altitude_h == frame.altitude_h == 0.4
    assert airframe("f16").configure(GuidanceConfig()).flyable.altitude_h == \
        FlyableParams().altitude_h == 0.0
    # unset: the guidance defaults (the c172x file sets no lag_h_factor)
    shipped = airframe("c172x").configure(GuidanceConfig())
    assert shipped.flyable.lag_h_factor == FlyableParams().lag_h_factor
    assert shipped.flyable.climb_fraction == FlyableParams().climb_fraction
    # the baselines get the airframe's wind filter too (it is the guidance's estimate)
    assert airframe("c172x").configure(GuidanceConfig(law="npfg")).wind_filter_time == 0.05
    for bad, field in (("turn_rate_factor: 0.98", "turn_rate_factor: 2.0"),
                       ("bank_rate_max_deg: 60.0", "bank_rate_max_deg: -1.0"),
                       ("wind_filter_time: 0.05", "wind_filter_time: 0.0"),
                       ("join_radius_factor: 1.0", "join_radius_factor: 0.9"),
                       ("join_lead_factor: 1.0", "join_lead_factor: 6.0"),
                       ("gamma_filter_factor: 0.0", "gamma_filter_factor: -1.0"),
                       ("altitude_h: 0.4", "altitude_h: 11.0"),
                       ("join_lead_factor: 1.0", "join_drift_share: 0.2\n  join_lead_factor: 1.0")):
        broken = (ROOT / "config" / "airframes" / "c172x.yaml").read_text().replace(bad, field)
        with pytest.raises(AirframeError, match=f"guidance.{field.split(':')[0]}"):
            load_airframe(_write(tmp_path, broken))


def test_kinematic_only_airframe_is_refused_by_the_jsbsim_plant():
    frame = airframe("slow25")
    assert frame.kinematic_only and frame.cruise_speed == 25.0
    with pytest.raises(AirframeError, match="no jsbsim section"):
        JSBSimParams(airframe=frame)


@pytest.mark.parametrize("name", SHIPPED)
def test_turn_rate_factor_is_the_flown_one(name):
    """The file's turn_rate_factor is the steady turn rate over g tan(bank) / V, within 2 %."""
    frame = airframe(name)
    p = plant(name)
    bank = 0.6 * frame.bank_max
    rows = fly(p, 25.0, bank=bank)
    last = rows[-500:]  # the last 10 s: a steady turn
    rate = (np.unwrap(last[:, 3])[-1] - np.unwrap(last[:, 3])[0]) / (len(last) / 50.0)
    model = 9.80665 * math.tan(np.mean(last[:, 5])) / p.airspeed
    assert rate / model == pytest.approx(frame.turn_rate_factor, abs=0.02)


# -- errors ------------------------------------------------------------------------------------
def _write(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("edit", "message"), [
    (lambda s: s.replace("  cruise_speed: 50.0", ""), "guidance.cruise_speed is missing"),
    (lambda s: s.replace("bank_max_deg: 45.0", "bank_max_deg: 95.0"), "guidance.bank_max_deg"),
    (lambda s: s.replace("gamma_max_deg: 5.0", "gamma_max_deg: fast"), "guidance.gamma_max_deg"),
    (lambda s: s.replace("lat_deg: 37.6189", "lat_deg: 137.6"), "guidance.origin.lat_deg"),
    (lambda s: s.replace("roll_time_constant", "roll_tau"), "guidance.roll_time_constant"),
    (lambda s: s + "extra: 1\n", "unknown top-level field"),
])
def test_bad_airframe_file_names_the_field(tmp_path, edit, message):
    text = (ROOT / "config" / "airframes" / "c172x.yaml").read_text()
    with pytest.raises(AirframeError, match=message):
        load_airframe(_write(tmp_path, edit(text)))


@pytest.mark.parametrize(("edit", "message"), [
    (lambda s: s.replace("    k_q: 4.0", ""), r"jsbsim.gains: missing \['k_q'\]"),
    (lambda s: s.replace("k_phi: 3.0", "k_phi: .nan"), "jsbsim.gains.k_phi"),
    (lambda s: s.replace("rate_hz: 120.0", "rate_hz: 1.0"), "jsbsim.rate_hz"),
    (lambda s: s.replace("    k_q: 4.0", "    k_q: 4.0\n    roll_integral_max: 1.5"),
     "jsbsim.gains.roll_integral_max"),
    (lambda s: s.replace("    k_q: 4.0", "    k_q: 4.0\n    roll_integral_lead: -0.1"),
     "jsbsim.gains.roll_integral_lead"),
])
def test_bad_jsbsim_section_names_the_field(tmp_path, edit, message):
    text = (ROOT / "config" / "airframes" / "c172x.yaml").read_text()
    frame = load_airframe(_write(tmp_path, edit(text)))
    with pytest.raises(AirframeError, match=message):
        JSBSimParams(airframe=frame)


def test_unknown_airframe_and_unreadable_yaml(tmp_path):
    with pytest.raises(AirframeError, match="unknown airframe 'b52'.*shipped: c172x, f16, slow25"):
        airframe("b52")
    with pytest.raises(AirframeError, match="no such file"):
        find_airframe(str(tmp_path / "none.yaml"), airframes_dir())
    with pytest.raises(AirframeError, match="not valid YAML"):
        load_airframe(_write(tmp_path, "guidance: [unclosed\n"))


def test_missing_jsbsim_model_is_a_clear_error(tmp_path):
    text = (ROOT / "config" / "airframes" / "c172x.yaml").read_text()
    frame = load_airframe(_write(tmp_path, text.replace("model: c172x", "model: c999")))
    with pytest.raises(PlantError, match="JSBSim model 'c999' not found"):
        JSBSimParams(airframe=frame).build(np.zeros(5))


def test_failed_trim_is_a_clear_error():
    slow = dataclasses.replace(airframe("c172x"), cruise_speed=15.0)  # below the stall
    with pytest.raises(PlantError, match="trim failed at V=15 m/s"):
        JSBSimParams(airframe=slow).build(np.zeros(5))


def test_cli_rejects_a_bad_aircraft():
    for module in ("liepc_guidance.tools.bench", "sim_node.step_response"):
        out = subprocess.run([sys.executable, "-m", module, "--aircraft", "b52", "--output",
                              "/tmp/unused-liepc", *(["--plant", "jsbsim", "--quick"]
                                                     if module.endswith("bench") else [])],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, out.stderr
        assert "unknown airframe 'b52'" in out.stderr
    out = subprocess.run([sys.executable, "-m", "liepc_guidance.tools.airframe_flights",
                          "--aircraft", "b52"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "unknown airframe 'b52'" in out.stderr


def test_kinematic_paths_do_not_import_jsbsim():
    code = ("import sys, numpy as np\n"
            "import sim_node.sim_node, liepc_guidance.tools.bench, liepc_guidance.ros.bringup\n"
            "from liepc_guidance.tools.simulator import simulate\n"
            "from liepc_guidance.core.mission import parse_mission\n"
            "from liepc_guidance.core.types import GuidanceConfig\n"
            "m = parse_mission({'legs': [{'type': 'waypoints', 'waypoints': [[900, 0, 0]]}]})\n"
            "simulate(m, GuidanceConfig(), np.zeros(5), 10.0)\n"
            "assert 'jsbsim' not in sys.modules\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr


# -- closed loop, offline ----------------------------------------------------------------------
def test_guidance_flies_a_short_c172x_loiter_offline():
    frame = airframe("c172x")
    config = frame.configure(GuidanceConfig())
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 600,
                     "altitude": 0, "duration": 60}]}
    result = simulate(parse_mission(doc, config.params.min_turn_radius), config, np.zeros(5),
                      200.0, plant=JSBSimParams(airframe=frame), angles_from_velocity=True)
    assert result.completed
    last = result.t > result.t[-1] - 20.0
    radial = np.hypot(result.state[last, 0], result.state[last, 1]) - 600.0
    assert np.sqrt(np.mean(radial**2)) < 5.0
    assert np.max(np.abs(result.state[last, 2])) < 5.0


# -- the plant choice of the tools, the guidance node's parameters, the odometry ----------------
def test_plant_choice_of_the_tools_flies_the_airframe():
    import argparse
    import pickle

    from liepc_guidance.tools.tuner.objective import Settings
    from sim_node import plant_args
    parser = argparse.ArgumentParser()
    plant_args.add_plant_arguments(parser)
    assert plant_args.plant_from_args(parser.parse_args([])).kind == "kinematic"
    choice = plant_args.plant_from_args(parser.parse_args(["--plant", "jsbsim", "--aircraft",
                                                           "c172x", "--turbulence", "2"]))
    with pytest.raises(ValueError, match="--aircraft b52: unknown airframe"):
        plant_args.plant_from_args(parser.parse_args(["--plant", "jsbsim", "--aircraft", "b52"]))
    with pytest.raises(ValueError, match="no jsbsim section"):
        plant_args.plant_from_args(parser.parse_args(["--plant", "jsbsim", "--aircraft",
                                                      "slow25"]))
    # a tool's kinematic scenario, flown on the c172x: V = 50 m/s, the scenario's wind kept
    config, spec, from_velocity = choice.apply(GuidanceConfig(), PlantParams(wind=(3.0, 1.0)))
    assert config.params.speed == 50.0 and from_velocity
    assert spec.wind == (3.0, 1.0) and spec.turbulence_severity == 2
    doc = {"legs": [{"type": "waypoints", "waypoints": [[600, 0, 0]]}]}
    res = simulate(parse_mission(doc), GuidanceConfig(), np.zeros(5), 30.0,
                   choice=dataclasses.replace(choice, turbulence_severity=0))
    assert res.completed and res.finish_time() == pytest.approx(600 / 50.0, rel=0.1)
    # the choice is an argument, not a global: the same call without it flies at 150 m/s
    res = simulate(parse_mission(doc), GuidanceConfig(), np.zeros(5), 30.0)
    assert res.completed and res.finish_time() == pytest.approx(600 / 150.0, rel=0.1)
    # worker processes get it with their job (pickled): the tuner's settings carry it
    settings = pickle.loads(pickle.dumps(Settings(plant=choice)))
    assert settings.plant == choice


def test_guidance_node_takes_the_airframe_file():
    pytest.importorskip("rclpy")
    from liepc_guidance.ros.params import GUIDANCE_PARAMETERS, settings_from
    values = {spec.name: spec.value for spec in GUIDANCE_PARAMETERS}
    values = {k: (None if not isinstance(v, (int, float, str, bool, list)) else v)
              for k, v in values.items()}
    settings = settings_from({**values, "aircraft": "f16"})
    assert settings.config.params.speed == 150.0
    assert settings.config.params.bank_max == pytest.approx(math.radians(70.0))
    assert settings.config.bank_lag == airframe("f16").roll_time_constant
    assert settings.angles_from_velocity
    with pytest.raises(ValueError, match="unknown airframe 'b52'"):
        settings_from({**values, "aircraft": "b52"})


def test_odometry_angles_from_the_velocity_or_the_attitude():
    pytest.importorskip("rclpy")
    from nav_msgs.msg import Odometry

    from liepc_guidance.ros.conversions import fill_odometry_pose, odometry_to_state
    p = plant("c172x")
    fly(p, 3.0, bank=math.radians(30.0), gamma_rate=math.radians(3.0))
    m = p.measurement()
    msg = Odometry()
    msg.header.frame_id = "map"
    fill_odometry_pose(msg, 0, m.state, m.attitude, m.velocity)
    by_velocity = odometry_to_state(msg, angles_from_velocity=True)
    by_attitude = odometry_to_state(msg)
    assert by_velocity.full == pytest.approx(m.state, abs=1e-12)
    assert by_velocity.ground_velocity == pytest.approx(m.velocity, abs=1e-12)
    roll, pitch, yaw = m.attitude
    assert by_attitude.full[3] == pytest.approx(yaw, abs=1e-12)
    assert by_attitude.full[4] == pytest.approx(-pitch, abs=1e-12)
    # on a real airframe pitch is not the flight-path angle: the angle of attack
    assert abs(by_attitude.full[4] - by_velocity.full[4]) > math.radians(0.5)


def test_load_factor_feed_forward_is_optional_and_validated(tmp_path):
    assert JSBSimParams(airframe=airframe("c172x")).model.gains.k_n == 0.0  # not in its file
    assert JSBSimParams(airframe=airframe("f16")).model.gains.k_n > 0.0
    text = (ROOT / "config" / "airframes" / "c172x.yaml").read_text()
    text = text.replace("    k_q: 4.0", "    k_q: 4.0\n    k_n: x")
    frame = load_airframe(_write(tmp_path, text))
    with pytest.raises(AirframeError, match="jsbsim.gains.k_n"):
        JSBSimParams(airframe=frame)


def _roll_in(k_n, bank_deg=61.0, rate_deg=25.0, rate=50.0):
    """The f16 rolled from wings level into its loiter bank at the bank-rate limit.

    Returns t, gamma, the course rate and g tan(true bank) / V with the turn-rate factor
    (s, rad, rad/s).
    """
    params = JSBSimParams(airframe=airframe("f16"))
    gains = dataclasses.replace(params.model.gains, k_n=k_n)
    params.model = dataclasses.replace(params.model, gains=gains)
    p = make_plant(params, np.zeros(5))
    rows, bank = [], 0.0
    for k in range(int(16.0 * rate)):
        if k >= 2.0 * rate:
            bank = min(bank + math.radians(rate_deg) / rate, math.radians(bank_deg))
        p.step(1.0 / rate, bank, 0.0)
        rows.append((p.t, p.state[3], p.state[4], p.state[5]))
    t, course, gamma, true_bank = np.array(rows).T
    frame = airframe("f16")
    return t, gamma, np.gradient(np.unwrap(course), t), \
        9.80665 * frame.turn_rate_factor * np.tan(true_bank) / frame.cruise_speed


def test_load_factor_feed_forward_builds_the_turn_with_the_roll():
    # Without it the f16's pitch loop builds the 2 g late in a roll-in: the flight path sags
    # (-1.1 deg) and the turn rate overshoots g tan(bank)/V by ~20 % (docs/PLANT.md).
    k_n = JSBSimParams(airframe=airframe("f16")).model.gains.k_n
    for gain, sag, overshoot in ((0.0, (-2.0, -0.8), (1.15, 1.5)), (k_n, (-0.5, 0.5), (0.9, 1.1))):
        t, gamma, turn, ideal = _roll_in(gain)
        after = (t > 4.0) & (t < 14.0)
        steady = turn[t > 13.0].mean()
        assert sag[0] < math.degrees(gamma[after].min()) < sag[1], gain
        assert overshoot[0] < turn[after].max() / steady < overshoot[1], gain
        assert steady == pytest.approx(ideal[t > 13.0].mean(), rel=0.03)


def test_the_enu_frame_is_geodetic2enu_bit_for_bit():
    """The plant's ENU conversion (origin kept) returns pymap3d.geodetic2enu's floats."""
    import pymap3d

    from sim_node.jsbsim_plant import EnuFrame

    rng = np.random.default_rng(7)
    for lat0, lon0, h0 in ((47.3977, 8.5456, 500.0), (-33.9, 151.2, 10.0), (0.0, -179.9, 0.0)):
        frame = EnuFrame(pymap3d, lat0, lon0, h0)
        for _ in range(500):
            lat = lat0 + rng.normal(0.0, 0.05)
            lon = lon0 + rng.normal(0.0, 0.05)
            h = h0 + rng.normal(0.0, 300.0)
            want = pymap3d.geodetic2enu(lat, lon, h, lat0, lon0, h0)
            got = frame.from_geodetic(lat, lon, h)
            assert [float(v) for v in got] == [float(v) for v in want]


def _reference_frame(p, phi_c, gamma_rate_c):
    """One frame of the inner loop as docs/PLANT.md writes it (builtins, property by name)."""
    g, k, a, h, fdm = GRAVITY, p.model.gains, p.airframe, p._frame_dt, p._fdm
    phi, theta = fdm["attitude/phi-rad"], fdm["attitude/theta-rad"]
    v = max(fdm["velocities/vtrue-fps"] * 0.3048, 1.0)
    vn, ve, vd = (fdm[f"velocities/v-{c}-fps"] for c in ("north", "east", "down"))
    rates = [fdm[f"velocities/{c}-rad_sec"] for c in "pqr"]
    gamma = math.atan2(-vd, math.hypot(vn, ve))
    cphi, lim = max(math.cos(phi), 0.2), p.model.integral_limit
    e_phi = phi_c - phi
    ail = p.trim["ail"] + k.k_phi * e_phi + k.ki_phi * p._i_phi - k.k_p * rates[0]
    phi_dot = rates[0] + math.tan(theta) * (rates[1] * math.sin(phi) + rates[2] * math.cos(phi))
    drive = e_phi - k.roll_integral_lead * phi_dot if k.roll_integral_lead else e_phi
    if not (ail >= 1.0 and drive >= 0.0 or ail <= -1.0 and drive <= 0.0):
        roll_lim = k.roll_integral_max / k.ki_phi
        p._i_phi = min(max(p._i_phi + drive * h, -roll_lim), roll_lim)
    rud = (p.trim["rud"] + k.k_beta * fdm["aero/beta-rad"]
           - k.k_r * (rates[2] - g * math.sin(phi) / v))
    # the setpoint holds once it leads gamma by gamma_lead_max while the last elevator
    # command is on the stop it would push further
    lead, lead_max = p._gamma_c - gamma, k.gamma_lead_max
    held = (p._elev <= -1.0 and gamma_rate_c * h > 0.0 and lead >= lead_max
            or p._elev >= 1.0 and gamma_rate_c * h < 0.0 and -lead >= lead_max)
    if not held:
        p._gamma_c = min(max(p._gamma_c + gamma_rate_c * h, -a.gamma_max), a.gamma_max)
    rate_des = ((gamma_rate_c if abs(p._gamma_c) < a.gamma_max and not held else 0.0)
                + k.k_gamma * (p._gamma_c - gamma))
    q_des = (g / v * (math.cos(gamma) / cphi - math.cos(theta) * cphi) + rate_des / cphi
             + (k.k_n * (math.cos(gamma) * math.sin(phi) / (cphi * cphi) * phi_dot)
                if k.k_n else 0.0))
    q_des = min(max(q_des, -k.q_max), k.q_max)
    e_q = q_des - rates[1]
    elev = p.trim["elev"] - (k.k_q * e_q + k.ki_q * p._i_q + k.k_ff * q_des)
    if abs(elev) < 1.0:
        p._i_q = min(max(p._i_q + e_q * h, -lim), lim)
    p._elev = elev
    e_v = a.cruise_speed - v
    thr = (p.trim["thr"] + k.k_v * e_v + k.ki_v * p._i_v + k.k_climb * math.sin(p._gamma_c)
           + k.k_turn * (1.0 / cphi - 1.0))
    if 0.0 < thr < 1.0:
        p._i_v = min(max(p._i_v + e_v * h, -100.0 * lim), 100.0 * lim)
    for name, value, low in (("aileron", ail, -1.0), ("rudder", rud, -1.0),
                             ("elevator", elev, -1.0), ("throttle", thr, 0.0)):
        fdm[f"fcs/{name}-cmd-norm"] = min(max(value, low), 1.0)
    assert fdm.run()


@pytest.mark.parametrize("name", SHIPPED)
def test_the_fast_inner_loop_is_the_documented_one_bit_for_bit(name):
    """The plant's frames (locals, comparisons for min/max, issue 17) fly the same floats."""
    options = {"wind": (4.0, -3.0), "turbulence_severity": 3, "turbulence_seed": 5}
    fast, slow = plant(name, **options), plant(name, **options)
    slow._frames = lambda n, phi_c, rate: [_reference_frame(slow, phi_c, rate)
                                           for _ in range(n)]
    for k in range(400):   # gentle, then saturating commands; a NaN, another dt
        bank = (0.3 if k < 250 else 1.5) * math.sin(0.05 * k)
        rate = (0.02 if k < 250 else 0.3) * (1.0 if k % 100 < 50 else -1.0)
        dt = 0.013 if k % 150 == 149 else 0.02
        rate = float("nan") if k == 77 else rate
        assert fast.step(dt, bank, rate).tolist() == slow.step(dt, bank, rate).tolist(), k
        assert (fast._i_phi, fast._i_q, fast._i_v, fast._gamma_c, fast._elev) == (
            slow._i_phi, slow._i_q, slow._i_v, slow._gamma_c, slow._elev)
    assert fast.state.tolist() == slow.state.tolist()




def test_the_f16_holds_its_loiter_bank_both_ways():
    """The stock f16 needs ~0.079 aileron of trim in a 62.5 deg right turn (0.049 left).

    Its roll integral (ki_phi 2.0, at most 0.15 aileron, driven by the error beyond a 0.7 s
    first-order roll) trims both ways within 20 s. The roll loop before (ki_phi 0.1, plain
    error, bounded at 0.05 aileron) flew the right turn 1.3 deg short for good.
    """
    frame = airframe("f16")
    for bank in (-62.5, 62.5):
        errors = step_response.bank_hold(frame, bank)
        assert errors[0] < 1.0 and errors[1] < 0.1 and errors[2] < 0.05, (bank, errors)
    before = step_response.with_gains(frame, {"ki_phi": 0.1, "roll_integral_max": 0.05,
                                              "roll_integral_lead": 0.0})
    assert min(step_response.bank_hold(before, -62.5)) > 1.0


def test_the_c172x_holds_its_bank_bound_without_passing_it():
    """The c172x rolled to its 45 deg bound at its 60 deg/s limit, right and left.

    Its roll integral (ki_phi 0.8, at most 0.2 aileron, driven by the error beyond a 0.6 s
    first-order roll) does not wind up in the roll-in. The loop before (ki_phi 0.1, plain
    error, 0.05 aileron: a 30 s trim) wound up to right aileron in the roll-in while the
    right turn needs left (the model overbanks) and held the right turn 1.4 deg beyond the
    bound at 10 s, 0.8 deg at 20 s: beyond the bench's 0.5 deg for every guidance law.
    """
    frame = airframe("c172x")
    for bank in (-45.0, 45.0):
        errors = step_response.bank_hold(frame, bank)
        assert max(errors) < 0.3, (bank, errors)
    before = step_response.with_gains(frame, {"ki_phi": 0.1, "roll_integral_max": 0.05,
                                              "roll_integral_lead": 0.0})
    assert step_response.bank_hold(before, -45.0)[0] > 1.0


def _bank_limit_overshoot(frame, sign, rate_deg_s, seconds=20.0):
    """(s beyond the bank bound + 0.5 deg, largest |bank| - bound in deg) of a roll-in.

    From level to ``sign`` x the bound, at ``rate_deg_s`` (at once if None), then held.
    """
    bound = frame.bank_max
    p = JSBSimParams(airframe=frame).build(np.zeros(5))
    step = math.radians(rate_deg_s) / 50.0 if rate_deg_s else bound
    command, bank = 0.0, []
    for _ in range(int(seconds * 50)):
        command = math.copysign(min(abs(command) + step, bound), sign)
        p.step(0.02, command, 0.0)
        bank.append(abs(p.bank))
    bank = np.degrees(np.array(bank)) - math.degrees(bound)
    return float(np.count_nonzero(bank > 0.5)) / 50.0, float(bank.max())


def test_the_f16_holds_its_bank_bound_without_passing_it():
    """The f16 rolled to its 70 deg bound, at once and at its 25 deg/s limit, both ways.

    Its right roll-in needs far more aileron than the right turn's steady 0.12 (the FCS's
    roll surface is saturated from 51 to 65 deg), so the integral builds it and then has to
    unwind it past the bound. With ki_phi 2.0 and at most 0.15 aileron it does not pass the
    bench's 0.5 deg; the loop before (0.8, 0.2) held the right turn 1.3 deg beyond, 4.4 s
    beyond the 0.5 deg, for every guidance law at its bound (docs/PLANT.md).
    """
    frame = airframe("f16")
    for sign in (-1.0, 1.0):
        for rate in (None, 25.0):
            beyond, peak = _bank_limit_overshoot(frame, sign, rate)
            assert beyond == 0.0 and peak < 0.5, (sign, rate, peak)
    before = step_response.with_gains(frame, {"ki_phi": 0.8, "roll_integral_max": 0.2})
    assert _bank_limit_overshoot(before, -1.0, None)[0] > 3.0


def test_the_roll_integral_does_not_wind_up_in_a_bank_step():
    """The f16's 47 deg bank step, with and without the integral's lead.

    With the plain error integrated at its ki_phi the rise winds the integral up and the
    bank overshoots several degrees; with the 0.7 s lead it does not overshoot.
    """
    frame = airframe("f16")
    plain = step_response.bank_step(step_response.with_gains(frame, {"roll_integral_lead": 0.0}),
                                    47.0)[0]
    lead = step_response.bank_step(frame, 47.0)[0]
    assert lead.overshoot < 0.5 and plain.overshoot > 3.0
    assert step_response.settled_error(lead) < 0.3


def test_the_flight_path_setpoint_does_not_wind_up_against_the_elevator_stop():
    """A 70 deg right bank step of the f16 with a climb command held against full pull.

    The roll-in's load factor puts the elevator on its pull stop; the commanded
    +2 deg/s for 3 s must not wind the setpoint ``gamma_c`` up meanwhile (ArduPilot's
    TECS holds its height demand the same way) beyond ``gamma_lead_max`` (1.5 deg) over
    the flown gamma. The old loop integrated it to the 5 deg bound by 3 s and the
    elevator stayed at full pull to the end (537 of 600 steps, z +54 m at 12 s); now
    gamma_c is 1.87 deg at 3 s and the elevator at full pull for 195 steps (z +34 m).
    """
    p, on_stop = plant("f16"), []
    for k in range(600):
        t = k * 0.02
        p.step(0.02, math.radians(-70.0), math.radians(2.0) if t < 3.0 else 0.0)
        on_stop.append(p._fdm["fcs/elevator-cmd-norm"] <= -1.0)
        if k == 149:
            assert on_stop[-1] and math.degrees(p._gamma_c) < 2.5
    assert not any(on_stop[400:]) and sum(on_stop) < 300
    assert abs(math.degrees(p._gamma_c - p.state[4])) < 1.0


def test_step_response_cli_replaces_gains_and_names_a_bad_one(tmp_path, capsys):
    assert step_response.main(["--aircraft", "f16", "--output", str(tmp_path),
                               "--gain", "ki_phi=0.1", "--gain", "roll_integral_max=0.05",
                               "--gain", "roll_integral_lead=0"]) == 0
    row = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| f16")]
    assert "0.84 / 1.44 s" in row[0]  # the f16's step before the retune (docs/PLANT.md)
    assert step_response.main(["--aircraft", "f16", "--output", str(tmp_path),
                               "--gain", "ki_psi=1"]) == 1
    assert "ki_psi" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        step_response.main(["--aircraft", "f16", "--output", str(tmp_path), "--gain", "ki_phi"])

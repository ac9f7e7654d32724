"""Issue 13's per-airframe goals on the JSBSim plant, flown as the benchmark flies them.

The airframe files (config/airframes) drive V, limits, lag and the guidance defaults; these
tests fly the benchmark's airframe scenarios (``scenarios.AIRFRAME_GOALS``) with LiePC's
defaults on ``jsbsim:<airframe>`` and hold them to the goals they meet (the benchmark's
goal table, config/bench/goals.yaml, has the issue's targets, also those not met). The
c172x route is in the default run; the longer flights are marked slow.
"""

import math

import pytest

from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import quality
from liepc_guidance.tools.bench.ratios import scenario_bound

pytest.importorskip("jsbsim")
BEST = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
NPFG = next(c for c in scenarios.CONTROLLERS if c.key == "npfg")
L1 = next(c for c in scenarios.CONTROLLERS if c.key == "l1")


def _fly(name: str, controller=BEST) -> dict:
    scenario = scenarios.select([name])[0]
    return quality(scenario, controller, f"jsbsim:{scenario.airframe}")


def _within_bounds(m: dict) -> None:
    assert m["command_violations"] == 0
    assert m["gamma_excess_deg"] <= 0.5  # the real flight-path angle, bound + 0.5 deg


def test_c172x_route_turns_without_overshoot_and_flies_quiet_straight_legs():
    m = _fly("c172x_route")
    assert m["waypoints_reached"] == m["waypoints_total"] == 3
    # 90 and 150 deg turns. 0.19 m with the bank estimate corrected by the odometry's roll
    # (airframe file, bank_measurement_time 1 s), 4.5 m with the commands' roll model alone
    # (docs/GUIDANCE.md "Measured bank").
    assert m["overshoot_max_m"] <= 1.0
    assert m["straight_bank_rms_deg"] <= 2.0
    _within_bounds(m)


def test_c172x_straight_leg_bank_is_quieter_than_npfgs():
    """The altitude channel's own interval (altitude_h) quiets the straight leg.

    It stops the pitch loop's limit cycle (elevator backlash) from shaking the course.
    """
    m = _fly("c172x_straight")
    assert m["waypoints_reached"] == 1
    assert m["straight_bank_rms_deg"] <= 0.9 * _fly("c172x_straight", NPFG)[
        "straight_bank_rms_deg"]
    _within_bounds(m)


@pytest.mark.slow
def test_c172x_loiter_capture_steady_track_and_altitude():
    m = _fly("c172x_loiter")
    bound = scenario_bound(scenarios.select(["c172x_loiter"])[0])["bound_s"]
    loiter = m["loiter"]
    assert loiter["capture_s"] <= 1.2 * bound
    assert loiter["xt_rms_second_half_m"] <= 0.5
    assert loiter["altitude_error_max_m"] <= 5.0
    _within_bounds(m)


def test_c172x_loiter_holds_its_circle_closer_than_npfg_with_its_own_altitude_interval(
        monkeypatch):
    """The altitude channel's own prediction interval (airframe ``altitude_h``) is what holds it.

    At the loiter's h of 2 s the altitude loop swung at about 3 s with the c172x's pitch
    loop and the lift's tilt took the circle with it (0.18 m, NPFG 0.11 m; 0.14 m since the
    law's lead on the pattern, ``loiter_lead_factor`` 1.5, damps that loop too: branch
    c172trim16, ours 0.049 m; 0.125 m with the measured bank as well, session 14). Without
    it the circle is no longer held closer than NPFG's, and is more than twice ours.
    """
    ours = _fly("c172x_loiter")["loiter"]["xt_rms_second_half_m"]
    npfg = _fly("c172x_loiter", NPFG)["loiter"]["xt_rms_second_half_m"]
    assert ours <= min(0.1, npfg)
    import liepc_guidance.core.laws as laws
    shared = laws.LiePredictiveController

    def one_interval(*args, **kwargs):
        return shared(*args, **{**kwargs, "altitude_h": 0.0})

    monkeypatch.setattr(laws, "LiePredictiveController", one_interval)
    without = _fly("c172x_loiter")["loiter"]["xt_rms_second_half_m"]
    assert without > npfg and without > 2.0 * ours


@pytest.mark.slow
def test_c172x_loiter_in_moderate_turbulence_holds_two_metres():
    m = _fly("c172x_loiter_turb")
    assert m["loiter"]["xt_rms_second_half_m"] <= 2.0
    _within_bounds(m)


TURBULENCE_SEEDS = (1, 2, 3, 4, 5)
"""Seeds of the turbulence comparison with L1 (1 is the bench's)."""


@pytest.mark.slow
def test_c172x_loiter_in_moderate_turbulence_beats_l1_over_five_seeds():
    """Ours below L1's second-half XT on the mean over five turbulence seeds.

    Over seeds, not on one: on the c172x's roll loop of branch c172bank14 ours was below L1
    on 4 of these 5 (0.390 m against 0.364 m on the bench's seed, docs/PLANT.md "The c172x's
    roll integrator"); with tight14's trim anti-wind-up on 5 of 5 (ours 0.357 / 0.402 /
    0.425 / 0.385 / 0.452 m, mean 0.404; L1 0.364 / 0.468 / 0.539 / 0.515 / 0.541 m, mean
    0.485). The loiter trim (airframe loiter_trim_time / _gain) is what beats L1 here
    (without it 0.79 m against L1's 0.42 m on the old roll loop).
    """
    scenario = scenarios.select(["c172x_loiter_turb"])[0]

    def mean_xt(controller) -> float:
        return sum(quality(scenario, controller, "jsbsim:c172x",
                           (scenario.turbulence, seed))["loiter"]["xt_rms_second_half_m"]
                   for seed in TURBULENCE_SEEDS) / len(TURBULENCE_SEEDS)

    assert mean_xt(BEST) < mean_xt(L1)


@pytest.mark.slow
@pytest.mark.parametrize("name, drop", [("c172x_climb", 5.0), ("f16_climb", 15.0)])
def test_climbs_keep_gamma_in_its_bound_and_the_airspeed(name, drop):
    m = _fly(name)
    assert m["waypoints_reached"] == m["waypoints_total"]
    assert m["airspeed_drop_mps"] <= drop  # 10 % of V
    _within_bounds(m)


@pytest.mark.slow
def test_f16_route_every_waypoint_small_overshoot():
    m = _fly("f16_route")
    assert m["waypoints_reached"] == m["waypoints_total"] == 4
    assert m["overshoot_max_m"] <= 50.0
    _within_bounds(m)


@pytest.mark.slow
def test_f16_loiter_is_captured_within_the_goal_and_held():
    """Captured within the issue's 1.5x the Dubins bound, held <= 3 m (docs/GUIDANCE.md).

    Since the plant's load-factor feed-forward (f16 ``k_n``) NPFG captures too (1.18x,
    36.88 s; ours 36.26 s with the join replanned every tau, since the roll loop's retune,
    docs/PLANT.md "Roll integrator"); without it NPFG never did.
    """
    m = _fly("f16_loiter")
    bound = scenario_bound(scenarios.select(["f16_loiter"])[0])["bound_s"]
    loiter = m["loiter"]
    assert loiter["capture_s"] <= 1.5 * bound
    assert loiter["xt_rms_m"] <= 3.0
    _within_bounds(m)
    npfg = _fly("f16_loiter", NPFG)["loiter"]
    assert npfg["capture_s"] is not None and npfg["capture_s"] <= 1.5 * bound
    assert math.isfinite(loiter["xt_rms_second_half_m"])


@pytest.mark.slow
def test_f16_right_circle_is_held_without_a_standing_error():
    """The f16's right circle is held without a standing error, by every law.

    The stock f16 needs ~0.08 aileron of trim in its right turns (its flaperons); its
    roll integrator had 0.05 and flew them ~1.3 deg of bank short: 2nd-half XT ours
    0.15 m (the loiter trim's shift), NPFG 14.6, L1 8.3 m. With the roll loop's retune
    (docs/PLANT.md "Roll integrator") the plant holds the bank: ours 0.29, L1 1.02 m.
    """
    m = _fly("f16_loiter_cw")
    bound = scenario_bound(scenarios.select(["f16_loiter_cw"])[0])["bound_s"]
    loiter = m["loiter"]
    assert loiter["capture_s"] <= 1.5 * bound
    assert loiter["xt_rms_second_half_m"] <= 1.0 and loiter["xt_rms_m"] <= 3.0
    l1 = _fly("f16_loiter_cw", L1)["loiter"]
    assert l1["xt_rms_second_half_m"] <= 1.5  # 8.3 m when the plant flew short
    _within_bounds(m)

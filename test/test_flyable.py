"""Flyable guidance (issue 13): the math of each feature, then closed loops with thresholds.

* The carrot's linearised heading gain is the law's own (finite differences of the real
  controller), the look-ahead distance solves the step-gain and damping equations, and
  a closed loop at step gain K <= 1 never alternates sign.
* The bank estimate integrates a first-order roll exactly; the lead state obeys the
  lag-free dynamics (finite differences along a lagging plant's trajectory).
* The state filter follows a noise-free flight with no error and cuts 3 m noise ~10x.
* Closed loops: no bank reversal > 20 deg on straight approaches 100 m - 50 km at
  20-250 m/s (the paper's law chatters on the same sweep); a zero standing error on an
  ideal circle; the noisy loiter against L1; a spiral climb still reaches its waypoint.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.controller import LiePredictiveController, paper_weights
from liepc_guidance.core.estimation import BankEstimate, StateFilter, lead_state
from liepc_guidance.core.lookahead import (
    cross_track_loop,
    heading_gain,
    lookahead_distance,
    step_gain,
)
from liepc_guidance.core.metrics import bank_rate_rms, bank_reversals
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import GRAVITY, ModelParams, make_model
from liepc_guidance.core.references import RefSample
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.core.waypoint_reference import carrot
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.simulator import simulate
from sim_node.plant import Plant, PlantParams

DT = 0.02


# -- carrot math -----------------------------------------------------------------------------
@pytest.mark.parametrize("model_name, psi_index", [("planar", 2), ("3d", 3)])
@pytest.mark.parametrize("h, speed, distance", [(0.5, 150.0, 3000.0), (1.75, 50.0, 400.0),
                                                 (1.0, 25.0, 120.0)])
def test_heading_gain_is_the_laws_own_derivative(model_name, psi_index, h, speed, distance):
    params = ModelParams(speed=speed)
    model = make_model(model_name, params)
    weights = paper_weights(model_name)
    ctrl = LiePredictiveController(model, weights, h=h)

    def u_at(beta: float) -> float:
        # Aircraft at the origin heading +x, a constant target at bearing beta, distance L.
        full = np.zeros(5)
        derivs = np.zeros((3, 5))
        derivs[0] = (distance * math.cos(beta), distance * math.sin(beta), 0.0, beta, 0.0)
        return float(ctrl.compute(0.0, model.from_full(full), RefSample(derivs), 0.0)
                     .u_unsaturated[0])

    eps = 1e-6
    numeric = (u_at(eps) - u_at(-eps)) / (2 * eps)
    assert numeric == pytest.approx(heading_gain(weights, psi_index, h, speed, GRAVITY,
                                                 distance), rel=1e-6)


@pytest.mark.parametrize("speed", [20.0, 50.0, 150.0, 250.0])
@pytest.mark.parametrize("h", [0.5, 1.75])
def test_lookahead_solves_the_gain_and_damping_equations(speed, h):
    w = paper_weights("3d")
    by_gain = lookahead_distance(w, 3, h, speed, GRAVITY, DT, gain=0.5)
    assert step_gain(w, 3, h, speed, GRAVITY, by_gain, DT) == pytest.approx(0.5, rel=1e-9)
    by_damping = lookahead_distance(w, 3, h, speed, GRAVITY, DT, gain=1.9, damping=1.0)
    assert cross_track_loop(w, 3, h, speed, GRAVITY, by_damping)[1] == pytest.approx(1.0,
                                                                                     rel=1e-9)
    both = lookahead_distance(w, 3, h, speed, GRAVITY, DT, gain=0.5, damping=1.0)
    assert both == pytest.approx(min(by_gain, by_damping))


def test_paper_chatter_distance_is_where_the_step_gain_reaches_two():
    # The D* = 2V(a^2+1)/(g dt a) for h = 0.5 s (3.1 km at 150 m/s): K(D*) ~ 2.
    w, h, v = paper_weights("3d"), 0.5, 150.0
    a = GRAVITY * h * h / 2
    d_star = 2 * v * (a * a + 1) / (GRAVITY * DT * a)
    assert 3000 < d_star < 3200
    assert step_gain(w, 3, h, v, GRAVITY, d_star, DT) == pytest.approx(2.0, rel=0.02)


def test_discrete_heading_loop_never_alternates_at_step_gain_below_one():
    # beta[k+1] = beta[k] - dt g/V sat(k beta[k]): monotone for K <= 1, sign flips for K > 1.
    w, h, v = paper_weights("3d"), 0.5, 150.0
    umax = math.tan(math.radians(80))
    for gain, alternates in ((0.5, False), (1.0, False), (1.5, True)):
        k = heading_gain(w, 3, h, v, GRAVITY, lookahead_distance(w, 3, h, v, GRAVITY, DT, gain))
        beta, signs = math.radians(30.0), []
        for _ in range(2000):
            beta -= DT * GRAVITY / v * min(max(k * beta, -umax), umax)
            signs.append(math.copysign(1.0, beta) if abs(beta) > 1e-12 else 0.0)
        flips = sum(1 for a, b in zip(signs, signs[1:], strict=False) if a * b < 0)
        assert (flips > 0) == alternates, (gain, flips)


def test_carrot_is_on_the_leg_and_never_farther_than_the_lookahead():
    rng = np.random.default_rng(3)
    origin, wp = np.array([0.0, 0.0, 0.0]), np.array([10000.0, 2000.0, 0.0])
    for _ in range(500):
        p = rng.uniform(-3000, 12000, 2)
        look = rng.uniform(50, 2000)
        cx, cy = carrot(p, origin, wp, look)
        assert math.hypot(cx - p[0], cy - p[1]) <= look + 1e-6
        to_wp = math.hypot(wp[0] - p[0], wp[1] - p[1])
        if to_wp <= look:
            assert (cx, cy) == (wp[0], wp[1])
        leg = math.hypot(10000, 2000)
        cross = abs(-(p[0]) * 2000 + p[1] * 10000) / leg
        along = (p[0] * 10000 + p[1] * 2000) / leg
        ahead = along + math.sqrt(max(look * look - cross * cross, 0.0))
        if cross < look and to_wp > look and ahead <= leg:  # on the leg, ahead of the aircraft
            assert abs(-cx * 2000 + cy * 10000) / math.hypot(10000, 2000) < 1e-6
            assert math.hypot(cx - p[0], cy - p[1]) == pytest.approx(look)


# -- bank estimate, lead, filter -------------------------------------------------------------
def test_bank_estimate_matches_a_lagging_plant():
    tau = 0.7
    plant = Plant(PlantParams(bank_tau=tau), np.zeros(5))
    est = BankEstimate(tau)
    rng = np.random.default_rng(0)
    for _ in range(300):
        cmd = float(rng.uniform(-1.0, 1.0))
        est.set_command(cmd)
        plant.step(DT, cmd, 0.0)
        est.advance(DT)
        assert est.bank == pytest.approx(plant.bank, abs=1e-9)


def test_bank_estimate_correction_pulls_towards_the_measurement_and_keeps_the_model():
    # A plant rolling slower than the model (tau 1.5 s against 0.5 s), measured exactly:
    # the corrected estimate follows the plant's bank within the correction's lag, the
    # commands' model (for the bank trim) stays the uncorrected first-order one.
    plant = Plant(PlantParams(bank_tau=1.5), np.zeros(5))
    est, model, replaced = BankEstimate(0.5), BankEstimate(0.5), BankEstimate(0.5)
    errors, model_errors = [], []
    for k in range(int(6.0 / DT)):
        cmd = 0.8 if k * DT < 3.0 else -0.4
        for e in (est, model, replaced):
            e.set_command(cmd)
            e.advance(DT)
        plant.step(DT, cmd, 0.0)
        est.correct(plant.bank, DT, 0.2)
        replaced.correct(plant.bank, DT, 0.0)
        assert replaced.bank == plant.bank
        assert est.modelled == pytest.approx(model.bank, abs=1e-12)
        errors.append(est.bank - plant.bank)
        model_errors.append(model.bank - plant.bank)
    # The complementary filter leaves a lag of its 0.2 s on the model error (0.08 rad RMS
    # against the model's 0.26).
    assert np.sqrt(np.mean(np.square(errors))) < 0.4 * np.sqrt(np.mean(np.square(model_errors)))
    # Uncorrected, the model is the estimate.
    assert model.modelled == model.bank
    # Steady (a held command, the plant settled): the correction leaves the measurement.
    for _ in range(int(10.0 / DT)):
        est.advance(DT)
        plant.step(DT, -0.4, 0.0)
        est.correct(plant.bank, DT, 0.2)
    assert est.bank == pytest.approx(plant.bank, abs=1e-4)


@pytest.mark.parametrize("lag, time, expected", [
    (1.0, 0.0, 0.4),     # a real lag, the measurement taken as it is
    (1.0, None, 0.0),    # not read: the commands' model (wings level held)
    (0.0, 0.0, 0.0),     # an instant roll: the virtual lag's filter is what is sent
])
def test_guidance_reads_the_measured_bank_when_asked_with_a_real_lag(lag, time, expected):
    from liepc_guidance.core.guidance import Guidance
    from liepc_guidance.core.types import AircraftState
    guidance = Guidance(GuidanceConfig(bank_lag=lag,
                                       flyable=FlyableParams(bank_measurement_time=time)))
    for k in range(3):
        state = AircraftState(np.array([25.0 * k * DT, 0.0, 100.0, 0.0, 0.0]),
                              np.array([25.0, 0.0, 0.0]), bank=0.4)
        guidance.step(k * DT, state, DT)
    assert guidance._bank.bank == pytest.approx(expected, abs=1e-12)


def test_lead_state_is_the_state_tau_ahead_on_a_steady_turn_and_x_plus_tau_xdot_straight():
    tau, v = 0.8, 150.0
    params = ModelParams(speed=v)
    bank = 0.5
    plant = Plant(PlantParams(speed=v), np.array([100.0, -50.0, 10.0, 0.3, 0.0]))
    z = lead_state(plant.state[:5], params, bank, tau)
    for _ in range(80):  # fly tau = 0.8 s at that bank
        plant.step(0.01, bank, 0.0)
    np.testing.assert_allclose(z, plant.state[:5], atol=1e-6)
    # Straight flight: exactly x + tau x'.
    z = lead_state(np.array([0.0, 0.0, 0.0, 0.4, 0.02]), params, 0.0, tau)
    np.testing.assert_allclose(z, [tau * v * math.cos(0.4), tau * v * math.sin(0.4),
                                   tau * v * 0.02, 0.4, 0.02], atol=1e-12)


def test_lead_cancels_the_roll_lag_in_a_heading_loop():
    # psi' = g/V tan(phi), phi' = (u - phi)/tau, u = -k psi_led: with the lead the loop
    # has the lag-free pole -k g/V and the lag's own pole -1/tau (no oscillation);
    # without it the same gain oscillates.
    tau, v, k = 1.0, 50.0, 20.0
    params = ModelParams(speed=v)
    for lead, oscillates in ((True, False), (False, True)):
        plant = Plant(PlantParams(speed=v, bank_tau=tau, bank_max=1.5), np.array(
            [0.0, 0.0, 0.0, 0.2, 0.0]))
        psis = []
        for _ in range(1500):
            psi = (lead_state(plant.state[:5], params, plant.bank, tau)[3] if lead
                   else plant.state[3])
            plant.step(DT, float(np.clip(math.atan(-k * psi), -1.5, 1.5)), 0.0)
            psis.append(plant.state[3])
        crossings = int(np.sum(np.diff(np.sign(psis)) != 0))
        assert (crossings > 2) == oscillates, (lead, crossings)
        assert abs(psis[-1]) < 1e-3


def _circle_flight(noise: float, angle_noise: float, seconds: float = 60.0):
    plant = Plant(PlantParams(noise_position=noise, noise_angle=angle_noise, noise_seed=2),
                  np.zeros(5))
    params = ModelParams()
    filt, est = StateFilter(1.0), BankEstimate(0.0)
    bank = math.atan(150.0**2 / (GRAVITY * 1000.0))
    errors = []
    for k in range(int(seconds / DT)):
        out = filt.update(k * DT, plant.measure(), plant.ground_velocity(), params,
                          est.advance(DT if k else 0.0), 0.0)
        errors.append(out - plant.state[:5])
        est.set_command(bank)
        plant.step(DT, bank, 0.0)
    return np.array(errors)


def test_filter_follows_a_noise_free_turn_without_error():
    err = _circle_flight(0.0, 0.0)
    # Trapezoid against the plant's RK4 over a 60 s turn: 0.1 mm.
    assert np.max(np.abs(err[:, :3])) < 1e-3 and np.max(np.abs(err[:, 3])) < 1e-9


def test_filter_cuts_position_and_heading_noise_tenfold():
    err = _circle_flight(3.0, math.radians(0.5))[500:]
    assert np.std(err[:, 0]) < 0.3 and np.std(err[:, 1]) < 0.3
    assert np.std(err[:, 3]) < math.radians(0.06)  # sqrt(dt / 2T) of 0.5 deg: 0.05 deg


def test_gamma_filter_factor_sets_the_flight_path_angle_correction():
    # A pitch loop that does not follow the commanded gamma rate: gamma is measured at
    # 1 deg, the filter is told it climbs at 2 deg/s. Factor 1 (the default): the estimate
    # runs ahead (about 2 deg/s x T = 2 deg); 0: it is the measurement.
    params = ModelParams()
    gamma = math.radians(1.0)
    meas = np.array([0.0, 0.0, 0.0, 0.0, gamma])
    for factor, expected in ((1.0, gamma + math.radians(2.0)), (0.0, gamma)):
        filt = StateFilter(1.0, gamma_factor=factor)
        for k in range(int(20.0 / DT)):
            out = filt.update(k * DT, meas, np.array([150.0, 0.0, 0.0]), params, 0.0,
                              math.radians(2.0))
        assert out[4] == pytest.approx(expected, abs=math.radians(0.05)), factor
        assert out[0] == pytest.approx(150.0 * 1.0, rel=0.02)  # position: T, factor or not
    with pytest.raises(ValueError, match="gamma filter factor"):
        StateFilter(1.0, gamma_factor=-0.5)


def test_filter_resets_on_a_jump():
    filt = StateFilter(1.0)
    params = ModelParams()
    filt.update(0.0, np.zeros(5), np.array([150.0, 0, 0]), params, 0.0, 0.0)
    out = filt.update(DT, np.array([5000.0, 0, 0, 0, 0]), np.array([150.0, 0, 0]), params,
                      0.0, 0.0)
    assert out[0] == 5000.0


def test_flyable_params_reject_an_unstable_carrot_gain():
    with pytest.raises(ValueError, match="unstable"):
        FlyableParams(carrot_gain=2.0)
    with pytest.raises(ValueError, match="filter_time"):
        FlyableParams(filter_time=-1.0)


# -- closed loops ----------------------------------------------------------------------------
def _approach(config: GuidanceConfig, speed: float, distance: float, offset_deg: float,
              seconds: float = 40.0):
    bank_max = math.radians(45.0 if speed < 100 else 70.0)
    config = replace(config, params=replace(config.params, speed=speed, bank_max=bank_max))
    off = math.radians(offset_deg)
    doc = {"legs": [{"type": "waypoints",
                     "waypoints": [[distance * math.cos(off), distance * math.sin(off), 0]]}]}
    mission = parse_mission(doc, config.params.min_turn_radius)
    t_max = min(seconds, 0.9 * distance / speed + 5.0)
    return simulate(mission, config, np.zeros(5), t_max,
                    plant=PlantParams(speed=speed, bank_max=bank_max))


SPEEDS = (20.0, 50.0, 150.0, 250.0)
DISTANCES = (100.0, 1000.0, 3000.0, 10000.0, 50000.0)


@pytest.mark.parametrize("speed", SPEEDS)
def test_no_bank_reversals_on_straight_approaches_at_any_distance(speed):
    for distance in DISTANCES:
        result = _approach(scenarios.best_config("3d"), speed, distance, 0.1)
        assert bank_reversals(result.bank) == 0, (speed, distance)
        # A 5 deg heading error is corrected with at most the one roll-in/roll-out.
        result = _approach(scenarios.best_config("3d"), speed, distance, 5.0)
        assert bank_reversals(result.bank) <= 1, (speed, distance)


def test_the_paper_law_chatters_on_the_same_sweep():
    # The same check fails the paper's law beyond D* (so the test above can fail).
    result = _approach(scenarios.paper_config("3d"), 150.0, 10000.0, 0.1)
    assert bank_reversals(result.bank) > 100


def test_ideal_circle_has_no_standing_cross_track_error():
    leg = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 500,
           "altitude": 0, "duration": 150}
    config = scenarios.best_config("3d")
    result = simulate(parse_mission({"legs": [leg]}, config.params.min_turn_radius), config,
                      np.array([0, 0, 0, math.pi / 2, 0]), 150.0)
    late = result.t > 100.0
    true_ct = np.abs(np.hypot(result.state[late, 0], result.state[late, 1]) - 500.0)
    assert np.max(true_ct) <= 0.02  # issue 13 goal; with R u^2 (feedforward off) ~0.3 m
    off = replace(config, flyable=replace(config.flyable, feedforward=False))
    result = simulate(parse_mission({"legs": [leg]}, off.params.min_turn_radius), off,
                      np.array([0, 0, 0, math.pi / 2, 0]), 150.0)
    late = result.t > 100.0
    assert np.max(np.abs(np.hypot(result.state[late, 0], result.state[late, 1]) - 500)) > 0.05


def _noisy_loiter(config: GuidanceConfig, seconds: float):
    leg = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
           "altitude": 0, "duration": seconds}
    plant = PlantParams(noise_position=3.0, noise_angle=math.radians(0.5), noise_seed=1)
    return simulate(parse_mission({"legs": [leg]}, config.params.min_turn_radius), config,
                    np.zeros(5), seconds, plant=plant)


def test_noisy_loiter_is_at_least_as_quiet_as_l1():
    best = _noisy_loiter(scenarios.best_config("planar"), 120.0)
    l1 = _noisy_loiter(scenarios.l1_config("planar"), 120.0)
    assert bank_reversals(best.bank) <= max(2 * bank_reversals(l1.bank), 2)
    assert bank_rate_rms(best.t, best.bank) <= bank_rate_rms(l1.t, l1.bank)
    late = best.t > 60.0
    true_ct = np.abs(np.hypot(best.state[late, 0], best.state[late, 1]) - 1000.0)
    assert np.sqrt(np.mean(true_ct**2)) < 3.0


def test_climb_to_a_waypoint_above_the_gamma_bound_spirals_and_reaches_it():
    doc = {"legs": [{"type": "waypoints", "waypoints": [[1000, 0, 0], [1000, 1000, 1000]]}]}
    config = scenarios.best_config("3d")
    result = simulate(parse_mission(doc, config.params.min_turn_radius), config, np.zeros(5),
                      300.0)
    assert result.completed and result.waypoints_reached() == 2
    assert np.max(np.abs(result.state[:, 4])) <= config.params.gamma_max + 1e-9
    # Smooth altitude: the gamma-rate command is not bang-bang between its limits.
    at_limit = np.abs(result.gamma_rate) >= 0.99 * config.params.gamma_rate_max
    assert np.mean(at_limit) < 0.02


# -- fly-over waypoints ----------------------------------------------------------------------
def test_fly_over_schema_and_errors():
    from liepc_guidance.core.mission import MissionError

    base = {"type": "waypoints", "waypoints": [[1000, 0, 0], [1000, 1000, 0], [0, 1000, 0]]}
    assert parse_mission({"legs": [base]}).legs[0].fly_over == (False, False, False)
    assert parse_mission({"legs": [{**base, "fly_over": True}]}).legs[0].fly_over == (True,) * 3
    assert parse_mission({"legs": [{**base, "fly_over": [1]}]}).legs[0].fly_over == (
        False, True, False)
    for bad, why in (([3], "0..2"), ([1, 1], "twice"), ("yes", "list of waypoint")):
        with pytest.raises(MissionError, match=why):
            parse_mission({"legs": [{**base, "fly_over": bad}]})


@pytest.mark.parametrize("reference", ["waypoint", "route"])
def test_fly_over_waypoints_are_reached_within_the_acceptance_radius(reference):
    # Short legs (600 m < 2 R_min): fly-by "passes" some; fly-over comes back for each.
    doc = {"legs": [{"type": "waypoints", "waypoints": scenarios.SHORT_LEGS,
                     "fly_over": True, "reference": reference}]}
    config = scenarios.best_config("planar")
    result = simulate(parse_mission(doc, config.params.min_turn_radius), config, np.zeros(5),
                      400.0)
    left = [e for _, e in result.events if e.kind.is_waypoint]
    assert result.completed and len(left) == len(scenarios.SHORT_LEGS)
    assert all(e.kind.counts_as_reached for e in left), [str(e) for e in left]
    assert max(e.closest_approach for e in left) < 50.0

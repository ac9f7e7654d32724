"""The carrot's slower heading pole (``FlyableParams.carrot_h_factor``, core.lookahead).

* The math: the carrot chosen at the leg's h keeps its length while the law predicts
  over f h; the linearised loop's damping drops by about f and its heading pole (the
  sum of its poles, g k / V) by about f^2 (closed forms of core.lookahead, which
  test_flyable checks against the controller); the step-gain bound holds at the law's
  own interval. The altitude channel keeps the leg's h (``hold_altitude``: the same
  commands as a controller built with that ``altitude_h``).
* Where: on waypoint legs flown to the carrot (not route legs, not planned turns, not
  without a carrot), the leg's h at a switch and through a fly-by turn's roll-out, the
  factor CARROT_BLEND R_min away, linear between.
* Closed loop: a far waypoint 2 deg off the nose asks for a bank of about 30 deg, not
  the 66 deg of the leg's own h, and its bank-rate RMS is a quarter of it.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.controller import LiePredictiveController, Weights, paper_weights
from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.lookahead import (
    CARROT_BLEND,
    CarrotDistance,
    CarrotHorizon,
    carrot_lookahead,
    cross_track_loop,
    heading_gain,
    lookahead_distance,
    step_bound_floor,
    step_gain,
)
from liepc_guidance.core.metrics import bank_rate_rms
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import GRAVITY, ModelParams, make_model
from liepc_guidance.core.references import RefSample
from liepc_guidance.core.switching import SwitchParams, WaypointSwitcher
from liepc_guidance.core.turnaround import turn_anticipation
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.tools.simulator import simulate

DT = 0.02


def _pole_sum(w, h: float, speed: float, distance: float) -> float:
    """Sum of the linearised carrot loop's poles, g k / V (the heading pole), rad/s."""
    omega, zeta = cross_track_loop(w, 3, h, speed, GRAVITY, distance)
    return 2.0 * zeta * omega


@pytest.mark.parametrize("speed, h", [(150.0, 1.35), (50.0, 1.98), (25.0, 1.0)])
def test_the_carrot_keeps_its_length_and_the_heading_pole_slows_by_f_squared(speed, h):
    w = paper_weights("3d")
    base = lookahead_distance(w, 3, h, speed, GRAVITY, DT, 0.5, 2.0)
    slow = carrot_lookahead(w, 3, 2.0 * h, 2.0, speed, GRAVITY, DT, 0.5, 2.0)
    assert slow == pytest.approx(base, rel=1e-12)   # the damping bound binds here
    zeta_base = cross_track_loop(w, 3, h, speed, GRAVITY, base)[1]
    zeta_slow = cross_track_loop(w, 3, 2.0 * h, speed, GRAVITY, slow)[1]
    assert zeta_base == pytest.approx(2.0, rel=1e-9)
    assert zeta_slow == pytest.approx(1.0, rel=0.1)
    ratio = _pole_sum(w, h, speed, base) / _pole_sum(w, 2.0 * h, speed, slow)
    assert 3.5 < ratio < 4.5
    # The bank asked for a small heading error (u = k beta) shrinks as much.
    k_base = heading_gain(w, 3, h, speed, GRAVITY, base)
    k_slow = heading_gain(w, 3, 2.0 * h, speed, GRAVITY, slow)
    assert 3.5 < k_base / k_slow < 4.5


def test_factor_one_or_less_is_the_plain_lookahead():
    w = paper_weights("3d")
    for factor in (0.0, 1.0):
        assert carrot_lookahead(w, 3, 1.35, factor, 150.0, GRAVITY, DT, 0.5, 2.0) == \
            lookahead_distance(w, 3, 1.35, 150.0, GRAVITY, DT, 0.5, 2.0)


@pytest.mark.parametrize("speed, h", [(250.0, 0.3), (150.0, 0.5), (20.0, 0.2)])
def test_the_step_gain_bound_holds_at_the_laws_own_interval(speed, h):
    w = paper_weights("3d")
    for gain in (0.2, 0.5, 1.0):
        for damping in (0.0, 2.0, 10.0):
            distance = carrot_lookahead(w, 3, h, 2.0, speed, GRAVITY, DT, gain, damping)
            assert step_gain(w, 3, h, speed, GRAVITY, distance, DT) <= gain * (1 + 1e-9)


WEIGHTS = [(paper_weights("3d"), 3), (paper_weights("planar"), 2),
           (Weights(q_coeff=(1.0, 0.5, 0.1, 100.0, 1.0), q_h_power=(1.0, 0.0, 0.0, 0.0, 2.0),
                    r_diag=(50.0, 1.0), q_error_power=(0.0, 0.0, 1.0, 1.0, 0.0)), 3)]


@pytest.mark.parametrize("weights, psi", WEIGHTS)
def test_the_step_bound_floor_is_below_the_step_gain_bound(weights, psi):
    rng = np.random.default_rng(3)
    for h, speed, gain in zip(rng.uniform(0.05, 4.0, 300), rng.uniform(15.0, 250.0, 300),
                              rng.uniform(0.05, 1.5, 300), strict=True):
        exact = lookahead_distance(weights, psi, h, speed, GRAVITY, DT, gain,
                                   minimum=-math.inf)
        assert step_bound_floor(weights, psi, h, speed, GRAVITY, DT, gain) <= exact


@pytest.mark.parametrize("speed, leg_h", [(150.0, 1.35), (25.0, 1.0), (250.0, 0.3),
                                          (20.0, 0.2)])
@pytest.mark.parametrize("damping", [2.0, 0.0])
@pytest.mark.parametrize("weights, psi", WEIGHTS)
def test_the_remembered_carrot_is_carrot_lookahead_through_a_blend(weights, psi, damping,
                                                                    speed, leg_h, monkeypatch):
    from liepc_guidance.core import lookahead

    scales = [float(s) for s in np.concatenate([np.linspace(1.0, 2.0, 400),
                                                np.linspace(2.0, 1.0, 400)])]
    hs = [leg_h * scale for scale in scales]   # as LiePCLaw.predict_over sets it
    expected = [carrot_lookahead(weights, psi, h, scale, speed, GRAVITY, DT, 0.5, damping)
                for h, scale in zip(hs, scales, strict=True)]
    calls = []
    plain = lookahead.lookahead_distance
    monkeypatch.setattr(lookahead, "lookahead_distance",
                        lambda *a, **k: calls.append(a[2]) or plain(*a, **k))
    memo = CarrotDistance(weights, psi)
    got = [memo.distance(h, scale, speed, GRAVITY, DT, 0.5, damping)
           for h, scale in zip(hs, scales, strict=True)]
    assert got == expected   # bit for bit
    if weights is WEIGHTS[0][0] and speed == 150.0 and damping:
        # the paper aircraft: only the leg's damping bound is computed (for a few ulps of
        # h / scale), and the step-gain bound (6x longer) only at the blend's ends
        assert len(set(calls)) <= 8 and len(calls) < 12


def _mission(reference: str = "waypoint"):
    leg = {"type": "waypoints", "waypoints": [[3000.0, 0.0, 0.0], [3000.0, 3000.0, 0.0]],
           "reference": reference}
    return parse_mission({"name": "l", "legs": [leg]}, R_MIN)


R_MIN = 404.0


def _switcher(index: int = 0) -> WaypointSwitcher:
    sw = WaypointSwitcher(np.array([[3000.0, 0.0, 0.0], [3000.0, 3000.0, 0.0]]),
                          np.zeros(3), R_MIN, SwitchParams())
    sw.index = index
    sw.radius = 50.0 if index else 600.0
    return sw


def test_the_factor_applies_away_from_the_turns_of_carrot_legs_only():
    fly, leg = FlyableParams(), _mission().legs[0]
    assert fly.carrot_h_factor == 2.0
    sw = _switcher()
    # 3000 m from the first waypoint, whose switch is 600 m before it: 2400 m away.
    assert CarrotHorizon().scale(fly, leg, sw, [0.0, 0.0, 0.0], False) == 2.0
    # At the switch the leg's h, and linear over CARROT_BLEND R_min before it.
    assert CarrotHorizon().scale(fly, leg, sw, [2400.0, 0.0, 0.0], False) == pytest.approx(1.0)
    half = 2400.0 - 0.5 * CARROT_BLEND * R_MIN
    assert CarrotHorizon().scale(fly, leg, sw, [half, 0.0, 0.0], False) == pytest.approx(1.5)
    # Not on a planned turn, a route leg, without a carrot or with the paper's law.
    assert CarrotHorizon().scale(fly, leg, sw, [0.0, 0.0, 0.0], True) == 1.0
    assert CarrotHorizon().scale(fly, _mission("route").legs[0], sw, [0.0, 0.0, 0.0], False) == 1.0
    assert CarrotHorizon().scale(replace(fly, carrot_gain=0.0), leg, sw, [0.0, 0.0, 0.0],
                          False) == 1.0
    assert CarrotHorizon().scale(FlyableParams.off(), leg, sw, [0.0, 0.0, 0.0], False) == 1.0
    assert CarrotHorizon().scale(fly, leg, None, [0.0, 0.0, 0.0], False) == 1.0


def test_after_a_fly_by_turn_the_factor_waits_for_its_roll_out():
    fly, leg, sw = FlyableParams(), _mission().legs[0], _switcher(1)
    horizon = CarrotHorizon()   # one, as a guidance keeps it: its memo must see the lead
    # The 90 deg turn at (3000, 0) began R tan(45 deg) = R before it and rolls out as far
    # after it: the leg's h up to there, then the blend.
    out = turn_anticipation(np.zeros(3), sw.waypoints[0], sw.waypoints[1], sw.turn_radius)
    assert out == pytest.approx(R_MIN)
    assert horizon.scale(fly, leg, sw, [3000.0, out, 0.0], False) == pytest.approx(1.0)
    mid = out + 0.5 * CARROT_BLEND * R_MIN
    assert horizon.scale(fly, leg, sw, [3000.0, mid, 0.0], False) == pytest.approx(1.5)
    sw.lead_distance = 100.0   # a lagging roll: the switch and the roll-out come later
    assert horizon.scale(fly, leg, sw, [3000.0, mid, 0.0], False) == pytest.approx(
        1.0 + (0.5 * CARROT_BLEND * R_MIN - 100.0) / (CARROT_BLEND * R_MIN))


def test_the_line_damping_applies_while_heading_along_the_leg():
    fly, leg = replace(FlyableParams(), carrot_line_damping=1.0), _mission().legs[0]
    assert FlyableParams().carrot_line_damping == 0.0   # off by default (the f16 sets 1)
    assert fly.carrot_damping == 2.0
    band = fly.carrot_line_heading
    horizon = CarrotHorizon()
    first, second = _switcher(), _switcher(1)   # legs east (course 0), then north
    assert horizon.damping(fly, leg, first, 0.0, False) == 1.0
    assert horizon.damping(fly, leg, first, -0.9 * band, False) == 1.0
    assert horizon.damping(fly, leg, first, 1.5 * band, False) == pytest.approx(1.5)
    assert horizon.damping(fly, leg, first, 2.0 * band, False) == 2.0
    assert horizon.damping(fly, leg, first, math.pi, False) == 2.0          # a turn
    assert horizon.damping(fly, leg, second, math.pi / 2 + 2 * math.pi, False) == 1.0
    assert horizon.damping(fly, leg, second, 0.0, False) == 2.0             # 90 deg off
    # The turn's damping on a planned turn, a route leg, off, without a switcher.
    assert horizon.damping(fly, leg, first, 0.0, True) == 2.0
    assert horizon.damping(fly, _mission("route").legs[0], first, 0.0, False) == 2.0
    assert horizon.damping(FlyableParams(), leg, first, 0.0, False) == 2.0
    assert horizon.damping(FlyableParams.off(), leg, first, 0.0, False) == 0.0
    assert horizon.damping(fly, leg, None, 0.0, False) == 2.0


def test_flyable_params_reject_a_factor_below_one():
    with pytest.raises(ValueError, match="carrot_h_factor"):
        FlyableParams(carrot_h_factor=0.5)
    with pytest.raises(ValueError, match="carrot_h_factor"):
        FlyableParams(carrot_h_factor=11.0)


def _far_flight(factor: float) -> tuple[float, float]:
    """(largest bank deg, bank-rate RMS deg/s) of 20 s towards a waypoint 2 deg off."""
    # the h factor alone: the line damping (a shorter carrot within 10 deg of the leg's
    # course) would also soften the stiff flight (66 -> 50 deg)
    config = GuidanceConfig(model="3d", flyable=replace(FlyableParams(), carrot_h_factor=factor,
                                                        carrot_line_damping=0.0))
    off = math.radians(2.0)
    mission = parse_mission({"name": "far", "legs": [{"type": "waypoints", "waypoints": [
        [5000.0 * math.cos(off), 5000.0 * math.sin(off), 0.0]]}]}, 404.0)
    result = simulate(mission, config, np.zeros(5), 20.0, 1.0 / DT)
    # 4.8 km from the waypoint: the law predicts over the factor times the leg's h.
    assert result.h[0] == pytest.approx(max(factor, 1.0) * Guidance(config).leg_h(
        mission.legs[0]))
    return (math.degrees(float(np.max(np.abs(result.bank)))),
            bank_rate_rms(result.t, result.bank))


def test_a_small_heading_error_asks_for_a_small_bank():
    slow_bank, slow_rate = _far_flight(2.0)
    stiff_bank, stiff_rate = _far_flight(1.0)
    assert stiff_bank > 60.0          # the leg's own h: 66 deg for 2 deg of heading
    assert slow_bank < 35.0
    assert slow_rate < 0.35 * stiff_rate


def test_the_held_altitude_channel_is_the_controller_with_its_own_altitude_h():
    model = make_model("3d", ModelParams())
    weights = paper_weights("3d")
    held = LiePredictiveController(model, weights, h=2.7)
    own = LiePredictiveController(model, weights, h=2.7, altitude_h=1.35)
    plain = LiePredictiveController(model, weights, h=2.7)
    derivs = np.zeros((3, 5))
    derivs[0] = (800.0, 150.0, 120.0, 0.2, 0.05)     # off to the left and above
    x = model.from_full(np.array([0.0, 0.0, 0.0, 0.0, 0.0]))

    def u(ctrl: LiePredictiveController) -> np.ndarray:
        return ctrl.compute(0.0, x, RefSample(derivs), 0.0).u_unsaturated

    before = u(held)
    np.testing.assert_array_equal(before, u(plain))
    held.hold_altitude(1.35)
    assert held.altitude_interval == 1.35 and plain.altitude_interval == 2.7
    np.testing.assert_allclose(u(held), u(own), rtol=1e-12, atol=1e-12)
    assert abs(u(held)[1] - before[1]) > 1e-3      # the gamma rate is another one
    held.hold_altitude(None)
    np.testing.assert_array_equal(u(held), before)
    own.hold_altitude(0.5)                           # its own altitude_h wins
    assert own.altitude_interval == 1.35

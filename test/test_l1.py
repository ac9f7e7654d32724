"""The L1 baseline guidance law (Park, Deyst & How 2004; PX4/ArduPlane logic)."""

import math

import numpy as np
import pytest

from liepc_guidance.core.bounds import capture_time
from liepc_guidance.core.guidance import AircraftState
from liepc_guidance.core.l1 import L1Config, L1Law, L1Params
from liepc_guidance.core.metrics import time_to_capture
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import (
    CircleTrack,
    LoiterReference,
    pattern_path,
)
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.core.waypoint_reference import WaypointReference
from liepc_guidance.tools.simulator import simulate
from sim_node.plant import PlantParams

V = ModelParams().speed


def law(period=10.0, damping=0.75, **kw):
    return L1Law(L1Config(model="3d", l1_period=period, l1_damping=damping, **kw))


def velocity(heading_deg, speed=V):
    a = math.radians(heading_deg)
    return np.array([speed * math.cos(a), speed * math.sin(a)])


def test_l1_distance_and_gain_follow_the_published_formulas():
    p = L1Params(period=20.0, damping=0.75)
    assert p.distance(150.0) == pytest.approx(0.75 * 20.0 * 150.0 / math.pi)
    assert p.gain == pytest.approx(4 * 0.75**2)
    # zeta = 1/sqrt(2) gives Park's a = 2 V^2 / L1 sin(eta).
    assert L1Params(damping=math.sqrt(0.5)).gain == pytest.approx(2.0)


def test_on_the_line_and_aligned_commands_nothing():
    a = law().segment(np.zeros(2), np.array([5000.0, 0.0]), np.array([1000.0, 0.0]),
                      velocity(0))
    assert a == pytest.approx(0.0, abs=1e-9)


def test_heading_error_gives_the_l1_acceleration():
    lw = law(period=12.0)
    a = lw.segment(np.zeros(2), np.array([5000.0, 0.0]), np.array([1000.0, 0.0]),
                   velocity(10))
    l1 = 0.75 * 12.0 * V / math.pi
    # Heading 10 deg left of the track: eta = -10 deg, turn right (negative, paper sign).
    assert a == pytest.approx(4 * 0.75**2 * V**2 / l1 * math.sin(math.radians(-10)))


@pytest.mark.parametrize("offset, sign", [(-200.0, 1.0), (200.0, -1.0)])
def test_cross_track_steers_back_towards_the_line(offset, sign):
    """Right of an eastbound track (y < 0) the law turns left (positive), and vice versa."""
    a = law().segment(np.zeros(2), np.array([5000.0, 0.0]), np.array([1000.0, offset]),
                      velocity(0))
    assert math.copysign(1.0, a) == sign
    # The capture angle is limited to 45 deg: a huge offset asks no more than that.
    far = law().segment(np.zeros(2), np.array([5000.0, 0.0]), np.array([1000.0, 50 * offset]),
                        velocity(0))
    l1 = L1Params(period=10.0).distance(V)
    assert abs(far) == pytest.approx(4 * 0.75**2 * V**2 / l1 * math.sqrt(0.5))


def test_far_behind_the_segment_start_flies_to_it():
    """Behind A and beyond L1 (heading away from the segment) the law turns back to A."""
    lw = law()
    a = lw.segment(np.zeros(2), np.array([5000.0, 0.0]), np.array([-3000.0, 100.0]),
                   velocity(90))
    # A is to the south-east of an aircraft heading north: a right turn (negative).
    assert a < 0
    # Beyond B (B behind the aircraft) it turns back to B.
    b = lw.segment(np.zeros(2), np.array([5000.0, 0.0]), np.array([5600.0, -50.0]),
                   velocity(0))
    assert abs(b) > 0


@pytest.mark.parametrize("clockwise", [False, True])
def test_on_the_circle_the_circle_law_is_the_centripetal_acceleration(clockwise):
    lw = law()
    r = 1000.0
    direction = -1.0 if clockwise else 1.0
    # At (r, 0) flying tangentially in the loiter direction.
    a = lw.circle(np.zeros(2), r, direction, np.array([r, 0.0]), velocity(90 * direction))
    assert a == pytest.approx(direction * V**2 / r, rel=1e-9)


def test_bank_is_limited_to_the_roll_limit():
    lw = law(period=2.0)
    target = WaypointReference(np.array([0.0, 5000.0, 0.0]), np.zeros(3), math.radians(5))
    state = AircraftState(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), None)
    u = lw.control(0.0, state, target, target.sample(0.0, state.full), 0.02, False)
    assert abs(u[0]) == pytest.approx(math.tan(ModelParams().bank_max))


def test_altitude_law_climbs_within_the_bounds():
    lw = law()
    p = ModelParams()
    target = WaypointReference(np.array([5000.0, 0.0, 1000.0]), np.zeros(3), p.gamma_max)
    gamma = p.gamma_max - 1e-4
    state = AircraftState(np.array([0.0, 0.0, 0.0, 0.0, gamma]), None)
    rate = lw.control(0.0, state, target, target.sample(0.0, state.full), 0.02, False)[1]
    assert 0.0 <= rate <= p.gamma_rate_max
    assert gamma + 0.02 * rate <= p.gamma_max + 1e-12
    below = AircraftState(np.array([0.0, 0.0, 2000.0, 0.0, 0.0]), None)
    assert lw.control(0.0, below, target, target.sample(0.0, below.full), 0.02, False)[1] < 0


def test_px4_switch_is_the_navigator_acceptance_max_of_acceptance_and_l1():
    """PX4: switch_distance(500) = min(500, L1), accepted within max(NAV_ACC_RAD, that)."""
    l1 = L1Params(period=10.0).distance(V)
    sp = SwitchParams(acceptance_radius=50.0, variable_range=True)
    out = law(period=10.0).switch_params(sp, V)
    assert out.acceptance_radius == pytest.approx(l1)
    assert out.variable_range is False
    # A larger acceptance radius wins; the L1 distance is capped at 500 m.
    assert law(period=10.0).switch_params(replace_acc(sp, 2000.0), V).acceptance_radius \
        == pytest.approx(2000.0)
    assert law(period=60.0).switch_params(sp, V).acceptance_radius == pytest.approx(500.0)
    # The L1 distance is taken at the ground speed.
    assert law(period=10.0).switch_params(sp, 2 * V).acceptance_radius == pytest.approx(
        min(500.0, 2 * l1))


def replace_acc(sp, radius):
    return SwitchParams(**{**vars(sp), "acceptance_radius": radius})


def test_arduplane_switch_scales_the_turn_distance_with_the_turn_angle():
    """turn_distance = min(WP_RADIUS, L1) * min(|turn|, 90 deg) / 90 deg."""
    from liepc_guidance.core.switching import switch_distance

    l1 = L1Params(period=10.0).distance(V)
    rmin = ModelParams().min_turn_radius
    a, b = np.zeros(3), np.array([3000.0, 0.0, 0.0])
    for wp_radius, distance_90 in ((0.0, l1), (100.0, 100.0)):
        sp = law(period=10.0, l1_switching="arduplane", l1_wp_radius=wp_radius).switch_params(
            SwitchParams(), V)
        assert sp.acceptance_radius == pytest.approx(distance_90)
        for turn_deg in (0.0, 30.0, 60.0, 90.0, 135.0, -45.0):
            t = math.radians(turn_deg)
            c = b + 1000.0 * np.array([math.cos(t), math.sin(t), 0.0])
            expected = distance_90 * min(abs(turn_deg), 90.0) / 90.0
            assert switch_distance(a, b, c, rmin, sp) == pytest.approx(expected, abs=1e-6)
        assert switch_distance(a, b, None, rmin, sp) == pytest.approx(distance_90)


def test_mission_switching_is_kept_when_asked():
    sp = SwitchParams(acceptance_radius=2000.0, variable_range=True)
    assert law(l1_switching="mission").switch_params(sp, V) == sp


def test_period_lower_bound_follows_the_known_bank_lag():
    """NPFG's bound: pi tau / zeta on lines, 4 pi tau zeta on curved tracks; off = the stacks'."""
    p = L1Params(period=6.0, damping=0.75, bank_lag=1.0)
    assert p.effective_period(curved=True) == pytest.approx(4 * math.pi * 0.75)
    assert p.effective_period(curved=False) == pytest.approx(6.0)  # pi/0.75 = 4.19 < 6
    assert L1Params(period=6.0, bank_lag=2.0).effective_period(False) == pytest.approx(
        math.pi * 2.0 / 0.75)
    assert L1Params(period=6.0).effective_period(True) == 6.0
    cfg = L1Config(model="planar", l1_period=6.0, bank_lag=1.0, l1_period_lb=False)
    assert L1Law(cfg).params.effective_period(True) == 6.0


def test_l1_acceleration_matches_the_brute_force_l1_point():
    """a = K V^2 / L1 sin(eta), eta = angle from the velocity to the point of the line at L1.

    The point is found by brute force on a fine sampling of the line; zeta = 1/sqrt 2 is
    Park's 2 V^2 / L1 sin(eta).
    """
    rng = np.random.default_rng(3)
    for damping in (math.sqrt(0.5), 0.75):
        lw = law(period=12.0, damping=damping)
        l1 = lw.params.distance(V)
        line = np.column_stack((np.linspace(-2000.0, 8000.0, 400001), np.zeros(400001)))
        for _ in range(20):
            pos = np.array([rng.uniform(500.0, 3000.0), rng.uniform(-0.65, 0.65) * l1])
            vel = velocity(rng.uniform(-60.0, 60.0))
            dist = np.hypot(*(line - pos).T)
            ahead = line[:, 0] > pos[0]
            point = line[ahead][np.argmin(np.abs(dist[ahead] - l1))]
            d = point - pos
            eta = math.atan2(vel[0] * d[1] - vel[1] * d[0], vel @ d)
            expected = 4 * damping**2 * V**2 / l1 * math.sin(max(min(eta, math.pi / 2),
                                                                  -math.pi / 2))
            got = lw.segment(np.zeros(2), np.array([10000.0, 0.0]), pos, vel)
            assert got == pytest.approx(expected, rel=1e-3, abs=0.05)  # 2.5 cm sampling


def test_lookahead_on_a_circle_is_parks_centripetal_acceleration():
    """On the circle, aligned: the L1 chord gives eta = asin(L1 / 2R), a = K V^2 / (2R)."""
    r = 1500.0
    for damping in (math.sqrt(0.5), 0.75):
        lw = law(period=10.0, damping=damping, l1_path_law="lookahead")
        path = pattern_path("circle", (0.0, 0.0), r, 0.0, 0.0, False)
        a = lw.along_path(path, np.array([r, 0.0]), velocity(90.0))
        assert a == pytest.approx(4 * damping**2 * V**2 / (2 * r), rel=1e-4)
        if damping == math.sqrt(0.5):
            assert a == pytest.approx(V**2 / r, rel=1e-4)  # Park: exactly V^2 / R
def test_parameters_are_validated():
    with pytest.raises(ValueError, match="period"):
        L1Params(period=0.0)
    with pytest.raises(ValueError, match="damping"):
        L1Params(damping=-1.0)
    with pytest.raises(ValueError, match="path law"):
        L1Params(path_law="magic")
    with pytest.raises(ValueError, match="switching"):
        L1Config(l1_switching="sometimes")
    with pytest.raises(ValueError, match="bank lag"):
        L1Params(bank_lag=-1.0)
    with pytest.raises(ValueError, match="l1_wp_radius"):
        L1Config(l1_wp_radius=-5.0)
    with pytest.raises(ValueError, match="law"):
        GuidanceConfig(law="pid")


def _fly(doc, initial, t_max, **kw):
    cfg = L1Config(model="planar", l1_period=10.0, **kw)
    return simulate(parse_mission(doc, cfg.params.min_turn_radius), cfg, np.asarray(initial,
                                                                                   float), t_max)


def test_closed_loop_captures_a_circle_from_outside():
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                     "altitude": 0, "duration": 90}]}
    r = _fly(doc, [-3000, -1000, 0, 0, 0], 90)
    assert r.cross_track[0] > 1000
    assert np.nanmax(r.cross_track[-1000:]) < 1.0


@pytest.mark.parametrize("path_law", ["tangent", "lookahead"])
def test_closed_loop_follows_a_figure8_through_its_crossing(path_law):
    """Both loops are flown: progress tracking keeps the crossing from confusing the law."""
    doc = {"legs": [{"type": "loiter", "pattern": "figure8", "center": [0, 0], "radius": 600,
                     "length": 3000, "altitude": 0, "duration": 150}]}
    r = _fly(doc, [0, -1500, 0, math.pi / 2, 0], 150, l1_path_law=path_law)
    late = r.t > 60
    assert np.nanmax(r.cross_track[late]) < 60.0
    # Both circles visited: the aircraft is east of the right loop's centre-line and west
    # of the left one's at some time after capture.
    x = r.state[late, 0]
    assert x.max() > 1500 and x.min() < -1500


def test_targets_are_told_apart_by_their_typed_track():
    path = pattern_path("circle", (100.0, -50.0), 800.0, 0.0, 0.0, True)
    ref = LoiterReference(path, 0.0, V)
    track = ref.track()
    assert isinstance(track, CircleTrack)
    assert track.direction == -1.0 and track.radius == pytest.approx(800.0)
    lw = law()
    on = np.array([100.0 + 800.0, -50.0])
    a = lw.lateral_acceleration(track, on, velocity(-90))
    assert a == pytest.approx(-V**2 / 800.0, rel=1e-6)
    with pytest.raises(TypeError, match="cannot follow"):
        lw.lateral_acceleration(object(), on, velocity(0))


CIRCLE_R = 1000.0


def _circle_doc(radius, duration):
    return {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0],
                      "radius": radius, "altitude": 0, "direction": "ccw",
                      "duration": duration}]}


def _lagged(cfg, start, t_max, tau, radius=CIRCLE_R):
    plant = PlantParams(speed=cfg.params.speed, bank_tau=tau)
    return simulate(parse_mission(_circle_doc(radius, t_max), cfg.params.min_turn_radius),
                    cfg, np.asarray(start, float), t_max, plant=plant)


@pytest.mark.parametrize("start", [[0, 0, 0, 0, 0], [-4000, -1500, 0, 0, 0]],
                         ids=["centre", "outside"])
def test_circle_with_a_one_second_bank_lag_is_held(start):
    """T = 6 s, tau = 1 s: the L1 told the lag holds the circle (the stacks' L1 does not).

    L1/V = 1.4 s > tau keeps the linearised loop stable (Routh), but after
    the capture the saturated loop cycles bank to bank; the period raised to NPFG's bound
    4 pi tau zeta = 9.4 s removes the cycle.
    """
    known = L1Config(model="planar", l1_period=6.0, bank_lag=1.0)
    held = _lagged(known, start, 150.0, 1.0)
    late = held.t > 100.0
    assert np.sqrt(np.nanmean(held.cross_track[late] ** 2)) < 2.0
    stacks = _lagged(L1Config(model="planar", l1_period=6.0), start, 150.0, 1.0)
    assert np.sqrt(np.nanmean(stacks.cross_track[stacks.t > 100.0] ** 2)) > 100.0


def test_wrong_way_start_on_a_tight_circle_reverses_near_the_dubins_bound():
    """On the circle (R = 1.05 R_min) heading the wrong way: captured within 2x Dubins.

    The capture towards the centre used to hold it the wrong way round (5.7x the bound).
    """
    p = ModelParams()
    r = 1.05 * p.min_turn_radius
    cfg = L1Config(model="planar", l1_period=6.0)
    start = [r, 0.0, 0.0, -math.pi / 2, 0.0]
    result = _lagged(cfg, start, 120.0, 0.0, radius=r)
    bound = capture_time((r, 0.0, -math.pi / 2), pattern_path("circle", (0, 0), r, 0, 0, False),
                         p)
    capture = time_to_capture(result.t, result.cross_track, 20.0)
    assert capture is not None
    assert bound < capture < 2.0 * bound

"""The L1 baseline guidance law (Park, Deyst & How 2004; PX4/ArduPlane logic)."""

import math

import numpy as np
import pytest

from liepc_guidance.core.guidance import AircraftState, Guidance
from liepc_guidance.core.l1 import L1Config, L1Law, L1Params
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import (
    LoiterReference,
    RefSample,
    WaypointReference,
    pattern_path,
)
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.tools.simulator import simulate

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


def test_switching_is_at_min_acceptance_l1_unless_told_to_keep_the_missions():
    sp = SwitchParams(acceptance_radius=2000.0, variable_range=True)
    out = law(period=10.0).switch_params(sp)
    assert out.acceptance_radius == pytest.approx(L1Params(period=10.0).distance(V))
    assert out.variable_range is False
    assert law(l1_switching="mission").switch_params(sp) == sp


def test_guidance_uses_the_l1_switch():
    mission = parse_mission({"legs": [{"type": "waypoints", "switching": "variable_range",
                                       "waypoints": [[3000, 0, 0], [3000, 3000, 0]]}]},
                            ModelParams().min_turn_radius)
    g = Guidance(L1Config(model="planar"))
    g.start(mission, 0.0, AircraftState(np.zeros(5)))
    assert g._switcher.radius == pytest.approx(50.0)


def test_parameters_are_validated():
    with pytest.raises(ValueError, match="period"):
        L1Params(period=0.0)
    with pytest.raises(ValueError, match="damping"):
        L1Params(damping=-1.0)
    with pytest.raises(ValueError, match="path law"):
        L1Params(path_law="magic")
    with pytest.raises(ValueError, match="switching"):
        L1Config(l1_switching="sometimes")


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


def test_unknown_target_flies_to_the_reference_point():
    class PointOnly:
        def cross_track(self, position):
            return 0.0

    derivs = np.zeros((3, 5))
    derivs[0, :2] = (0.0, 3000.0)
    a = law().lateral_acceleration(PointOnly(), RefSample(derivs), np.zeros(2), velocity(0))
    assert a > 0  # the point is to the left (north) of an eastbound aircraft


def test_circle_loiter_reference_is_detected():
    path = pattern_path("circle", (100.0, -50.0), 800.0, 0.0, 0.0, True)
    ref = LoiterReference(path, 0.0, V)
    lw = law()
    on = np.array([100.0 + 800.0, -50.0])
    a = lw.lateral_acceleration(ref, ref.sample(0.0, on), on, velocity(-90))
    assert a == pytest.approx(-V**2 / 800.0, rel=1e-6)

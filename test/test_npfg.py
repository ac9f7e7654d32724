"""NPFG, the second baseline (Stastny & Siegwart; PX4 lib/npfg behaviour)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.guidance import AircraftState, Guidance
from liepc_guidance.core.laws import make_law
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.npfg import NPFG, NPFGLaw, NPFGParams
from liepc_guidance.core.references import CircleTrack, LineTrack, RefSample
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.simulator import simulate
from sim_node.plant import Plant, PlantParams

V = ModelParams().speed
EAST = np.array([1.0, 0.0])


def unit(deg):
    a = math.radians(deg)
    return np.array([math.cos(a), math.sin(a)])


def npfg(**kw):
    return NPFG(NPFGParams(**kw))


def test_gains_and_track_error_bound_follow_period_and_damping():
    law = npfg(period=12.0, damping=0.7)
    assert law.p_gain(12.0) == pytest.approx(4 * math.pi * 0.7 / 12.0)
    assert law.time_constant(12.0) == pytest.approx(8.4)
    assert law.track_error_bound(V, 8.4) == pytest.approx(V * 8.4)
    # Below 1 m/s the bound stays positive and meets V T_c at 1 m/s.
    assert law.track_error_bound(0.0, 8.4) == pytest.approx(4.2)
    assert law.track_error_bound(1.0, 8.4) == pytest.approx(8.4)


def test_look_ahead_bearing_is_the_tangent_on_track_and_the_normal_at_the_bound():
    law = npfg()
    assert law.look_ahead_angle(0.0) == pytest.approx(math.pi / 2)
    assert law.look_ahead_angle(1.0) == 0.0
    calm = np.zeros(2)
    on = law.evaluate(V * EAST, V * EAST, calm, EAST, 0.0, 0.0)
    assert on.bearing == pytest.approx(EAST)
    assert on.track_proximity == pytest.approx(1.0)
    assert on.lateral_accel == pytest.approx(0.0, abs=1e-9)
    for error, normal in ((5000.0, [0.0, -1.0]), (-5000.0, [0.0, 1.0])):
        far = law.evaluate(V * EAST, V * EAST, calm, EAST, error, 0.0)
        assert far.bearing == pytest.approx(np.array(normal), abs=1e-12)
        # Left of the line (error > 0) the law turns right (negative), and vice versa.
        assert math.copysign(1.0, far.lateral_accel) == -math.copysign(1.0, error)


def test_lateral_acceleration_is_the_gain_times_the_heading_error():
    """a = k_p V_a sin(angle to the reference), the largest beyond 90 deg."""
    law = npfg(period=10.0, damping=0.7)
    calm = np.zeros(2)
    gain = law.p_gain(10.0)
    for heading in (-80.0, -20.0, 5.0, 60.0):
        out = law.evaluate(V * unit(heading), V * unit(heading), calm, EAST, 0.0, 0.0)
        assert out.lateral_accel == pytest.approx(gain * V * math.sin(math.radians(-heading)))
    back = law.evaluate(V * unit(150.0), V * unit(150.0), calm, EAST, 0.0, 0.0)
    assert back.lateral_accel == pytest.approx(-gain * V)


def test_wind_triangle_flies_the_bearing_over_the_ground():
    law = npfg()
    rng = np.random.default_rng(7)
    for _ in range(200):
        bearing = unit(rng.uniform(-180, 180))
        wind = rng.uniform(-0.9, 0.9, 2) * 20.0
        air = law.air_velocity_ref(wind, bearing, 20.0)
        ground = air + wind
        assert np.hypot(*air) == pytest.approx(20.0)
        if law.bearing_feasible(float(bearing[0] * wind[1] - bearing[1] * wind[0]),
                                float(wind @ bearing), 20.0, float(np.hypot(*wind))):
            assert ground[0] * bearing[1] - ground[1] * bearing[0] == pytest.approx(0.0, abs=1e-9)
            assert ground @ bearing > 0.0


def test_run_away_law_heads_into_an_excess_head_wind_for_the_slowest_drift():
    """Wind 18 m/s against a 15 m/s bearing: the reference points into the wind.

    That is the heading of least drift (brute force over all headings).
    """
    law = npfg()
    wind = np.array([18.0, 0.0])
    bearing = np.array([-1.0, 0.0])
    air = law.air_velocity_ref(wind, bearing, 15.0)
    assert air == pytest.approx(np.array([-15.0, 0.0]))
    headings = np.linspace(-math.pi, math.pi, 3601)
    drift = np.hypot(15.0 * np.cos(headings) + 18.0, 15.0 * np.sin(headings))
    assert np.hypot(*(air + wind)) == pytest.approx(drift.min(), abs=1e-3)


def test_bearing_feasibility_is_continuous_from_feasible_to_infeasible():
    law = npfg()
    assert law.feasibility(0.0, 0.0, 15.0, 0.0) == 1.0
    assert law.feasibility(16.0, 0.0, 15.0, 16.0) == 0.0
    # A head wind stronger than the airspeed is infeasible whatever its cross component.
    assert law.feasibility(0.0, -18.0, 15.0, 18.0) == 0.0
    cross = np.linspace(12.0, 16.0, 401)
    feas = np.array([law.feasibility(c, 1.0, 15.0, math.hypot(c, 1.0)) for c in cross])
    assert np.all(np.diff(feas) <= 1e-12)
    assert np.max(np.abs(np.diff(feas))) < 0.02  # no jump in the 1.5 m/s buffer
    assert feas[0] == 1.0 and feas[-1] == 0.0


def test_on_a_circle_the_feed_forward_is_the_centripetal_acceleration():
    law = NPFGLaw(GuidanceConfig(model="planar", law="npfg"))
    r = 1000.0
    for direction in (1.0, -1.0):
        state = AircraftState(np.array([r, 0.0, 0.0, direction * math.pi / 2, 0.0]), None)
        out = law.evaluate(CircleTrack(np.zeros(2), r, direction), state)
        assert out.track_error == pytest.approx(0.0)
        assert out.lateral_accel == pytest.approx(direction * V**2 / r, rel=1e-9)


def test_period_is_bounded_below_by_the_roll_lag_and_above_for_track_keeping():
    law = npfg(period=2.0, damping=0.7, roll_time_constant=1.0, period_safety_factor=1.5)
    lower = 1.5 * math.pi * 1.0 / 0.7
    assert law.adapted_period(15.0, 0.0, 15.0, 0.0, 0.0, 1.0) == pytest.approx(lower)
    assert npfg(period=2.0, lb_period=False).adapted_period(15.0, 0.0, 15.0, 0.0, 0.0, 1.0) == 2.0
    # On a curved path in wind, on track, a long period is lowered to the track-keeping
    # bound 4 pi zeta / (|kappa| V_a w_f f) (but not below the lower bound).
    slow = npfg(period=120.0, damping=0.7, roll_time_constant=0.5)
    wind_factor = 2.0 * (1.0 - math.sqrt(1.0 - 10.0 / 15.0))
    upper = 4 * math.pi * 0.7 / (15.0 / 100.0 * wind_factor)
    assert slow.adapted_period(15.0, 10.0, 15.0, 0.0, 1 / 100.0, 1.0) == pytest.approx(upper)
    assert slow.adapted_period(15.0, 0.0, 15.0, 0.0, 1 / 100.0, 1.0) == 120.0  # calm: none
    assert npfg(period=120.0, ub_period=False).adapted_period(15.0, 10.0, 15.0, 0.0, 0.01,
                                                              1.0) == 120.0


def test_switch_distance_is_a_fraction_of_the_track_error_bound():
    law = NPFGLaw(GuidanceConfig(model="planar", law="npfg", npfg_period=10.0,
                                 npfg_damping=0.7))
    bound = V * 0.7 * 10.0
    assert law.switch_distance(V) == pytest.approx(min(500.0, 0.32 * bound))
    sp = law.switch_params(SwitchParams(acceptance_radius=50.0, variable_range=True), V)
    assert sp.variable_range is False
    assert sp.acceptance_radius == pytest.approx(0.32 * bound)
    assert law.switch_params(SwitchParams(acceptance_radius=900.0), V).acceptance_radius == 900.0
    slow = NPFGLaw(GuidanceConfig(model="planar", law="npfg", npfg_period=2.0))
    assert slow.switch_distance(20.0) == pytest.approx(0.32 * 20.0 * 0.7 * 2.0)
    # In flight the switcher takes it every step.
    mission = parse_mission({"legs": [{"type": "waypoints",
                                       "waypoints": [[3000, 0, 0], [3000, 3000, 0]]}]},
                            ModelParams().min_turn_radius)
    g = Guidance(GuidanceConfig(model="planar", law="npfg"))
    g.start(mission, 0.0, AircraftState(np.zeros(5)))
    g.step(0.0, AircraftState(np.zeros(5), np.array([V, 0.0, 0.0])), 0.02)
    assert g._switcher.radius == pytest.approx(0.32 * bound)


def test_parameters_are_validated_and_the_law_is_built_by_name():
    for kw in ({"period": 0.0}, {"damping": 1.5}, {"roll_time_constant": -1.0},
               {"switch_distance_multiplier": 0.0}, {"period_safety_factor": 0.5}):
        with pytest.raises(ValueError, match="NPFG"):
            NPFGParams(**kw)
    assert isinstance(make_law(GuidanceConfig(law="npfg")), NPFGLaw)
    with pytest.raises(TypeError, match="cannot follow"):
        NPFGLaw(GuidanceConfig(law="npfg")).evaluate(object(), AircraftState(np.zeros(5)))


# -- closed loops on the kinematic plant ------------------------------------------------------
def _fly(doc, initial, t_max, params=None, plant=None, stop=True, **kw):
    params = params or ModelParams()
    cfg = GuidanceConfig(model="planar", law=kw.pop("law", "npfg"), params=replace(params),
                         **kw)
    plant = plant or PlantParams(speed=params.speed, bank_max=params.bank_max)
    return simulate(parse_mission(doc, params.min_turn_radius), cfg,
                    np.asarray(initial, float), t_max, plant=plant, stop_when_done=stop)


def _loiter(pattern, radius, duration, length=0.0):
    return {"legs": [{"type": "loiter", "pattern": pattern, "center": [0, 0], "radius": radius,
                      "length": length, "altitude": 0, "direction": "ccw",
                      "duration": duration}]}


class _Line:
    """A bare line target A -> B (the Target protocol), for a loop without a mission."""

    wind = (0.0, 0.0)

    def __init__(self, a, b):
        self.a, self.b = np.asarray(a, float), np.asarray(b, float)

    def track(self):
        return LineTrack(self.a, self.b)

    def sample(self, t, position):
        return RefSample(np.zeros((3, 5)))

    def cross_track(self, position):
        d = (self.b - self.a) / np.hypot(*(self.b - self.a))
        return abs(d[0] * (position[1] - self.a[1]) - d[1] * (position[0] - self.a[0]))


def test_line_is_captured_in_calm_air():
    """1500 m off the line, flying along it: turned at most normal to it, then on it."""
    law = NPFGLaw(GuidanceConfig(model="planar", law="npfg"))
    plant = Plant(PlantParams(), np.array([0.0, -1500.0, 0.0, 0.0, 0.0]))
    target = _Line([-10000.0, 0.0], [90000.0, 0.0])
    ys, headings = [], []
    for k in range(6000):
        state = AircraftState(plant.measure(), plant.ground_velocity())
        u = law.control(k * 0.02, state, target, target.sample(0.0, state.full), 0.02, False)
        plant.step(0.02, math.atan(u[0]), u[1])
        ys.append(plant.state[1])
        headings.append(plant.state[3])
    ys, headings = np.array(ys), np.array(headings)
    assert np.max(np.abs(ys[3000:])) < 0.5
    assert np.all(np.cos(headings) > -0.05)


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, 8.0)], ids=["calm", "wind"])
def test_circle_is_held_in_calm_and_wind(wind):
    plant = PlantParams(wind=wind, bank_tau=0.5)
    r = _fly(_loiter("circle", 1000, 150), [-4000, -1500, 0, 0, 0], 150, plant=plant)
    late = r.t > 90
    assert np.sqrt(np.nanmean(r.cross_track[late] ** 2)) < 2.0


def test_circle_with_a_one_second_bank_lag_is_held():
    plant = PlantParams(bank_tau=1.0)
    r = _fly(_loiter("circle", 1000, 150), [-4000, -1500, 0, 0, 0], 150, plant=plant,
             npfg_roll_tc=1.0)
    assert np.sqrt(np.nanmean(r.cross_track[r.t > 100] ** 2)) < 1.0


@pytest.mark.parametrize("pattern", ["racetrack", "figure8"])
def test_patterns_are_followed(pattern):
    r = _fly(_loiter(pattern, 600, 200, length=3000), [0, -3000, 0, math.pi / 2, 0], 200)
    late = r.t > 100
    assert np.nanmax(r.cross_track[late]) < 5.0
    if pattern == "figure8":  # both loops are flown
        x = r.state[late, 0]
        assert x.max() > 1500 and x.min() < -1500


SLOW = ModelParams(speed=15.0, bank_max=math.radians(45.0))


def test_wind_above_airspeed_does_not_blow_the_aircraft_away():
    """18 m/s across a north-bound line, airspeed 15 m/s: no law can hold the line.

    NPFG points into the wind and drifts at the least possible speed, w - V_a = 3 m/s;
    L1, steering its ground velocity at a bearing it cannot reach, circles and is blown
    downwind at several times that.
    """
    doc = {"legs": [{"type": "waypoints", "switching": "acceptance",
                     "waypoints": [[0, 100000, 0]]}]}
    plant = PlantParams(speed=15.0, bank_max=SLOW.bank_max, wind=(18.0, 0.0))
    drift = {}
    for law in ("npfg", "l1"):
        r = _fly(doc, [0, 0, 0, math.pi / 2, 0], 120, params=SLOW, plant=plant, law=law,
                 l1_period=10.0)
        k = np.searchsorted(r.t, 60.0)
        drift[law] = (r.state[-1, 0] - r.state[k, 0]) / (r.t[-1] - r.t[k])
        if law == "npfg":
            heading = r.state[k:, 3]
            assert np.all(np.cos(heading) < -0.99)  # into the wind
    assert drift["npfg"] == pytest.approx(3.0, abs=0.1)
    assert drift["l1"] > 3.0 * drift["npfg"]


def test_cross_wind_below_airspeed_holds_the_line_by_crabbing():
    doc = {"legs": [{"type": "waypoints", "switching": "acceptance",
                     "waypoints": [[0, 0, 0], [0, 100000, 0]]}]}
    plant = PlantParams(speed=15.0, bank_max=SLOW.bank_max, wind=(10.0, 0.0))
    r = _fly(doc, [300, 0, 0, math.pi / 2, 0], 150, params=SLOW, plant=plant)
    late = r.t > 100
    assert np.max(np.abs(r.state[late, 0])) < 1.0
    crab = math.asin(10.0 / 15.0)  # heading west of north by the wind-correction angle
    assert r.state[late, 3] == pytest.approx(math.pi / 2 + crab, abs=0.01)


def test_line_track_is_a_segment_before_its_start():
    """Before A, the bearing to A is flown while it is shallower than the one to the line."""
    law = NPFGLaw(GuidanceConfig(model="planar", law="npfg"))
    track = LineTrack(np.array([0.0, 0.0]), np.array([5000.0, 0.0]))
    state = AircraftState(np.array([-3000.0, 10.0, 0.0, 0.0, 0.0]), None)
    out = law.evaluate(track, state)
    to_a = np.array([3000.0, -10.0]) / math.hypot(3000.0, 10.0)
    assert out.bearing == pytest.approx(to_a)


def test_wrong_way_start_on_a_tight_circle_is_captured_near_the_dubins_bound():
    """On the circle (R = 1.05 R_min) heading the wrong way: captured within 1.5x Dubins."""
    from liepc_guidance.core.bounds import capture_time
    from liepc_guidance.core.metrics import time_to_capture
    from liepc_guidance.core.references import pattern_path

    p = ModelParams()
    r = 1.05 * p.min_turn_radius
    result = _fly(_loiter("circle", r, 120), [r, 0.0, 0.0, -math.pi / 2, 0.0], 120)
    bound = capture_time((r, 0.0, -math.pi / 2), pattern_path("circle", (0, 0), r, 0, 0, False),
                         p)
    capture = time_to_capture(result.t, result.cross_track, 20.0)
    assert capture is not None and bound < capture < 1.5 * bound

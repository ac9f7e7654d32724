"""Turns in wind (issue 13): routes planned for the wind, the carrot aimed in the air frame.

Three mechanisms, each failing without its fix:

* the route check judges R_din at the ground turn radius the flying switcher uses (it used
  R_min, so in a 15-20 m/s wind the fillets of the sharp route's 134 / 149 deg turns
  "failed" and were flown over: 1000-1067 m beyond the next leg);
* a fillet that does not fit at the route's radius shrinks to fit, down to R_min over the
  ground, before the waypoint is flown over (waypoints_three_wind's first waypoint: 543 m);
* the waypoint carrot is rotated by the wind-correction angle about the predicted point,
  so a cross wind leaves no standing offset downwind of the leg (47.5 m at 20 m/s);
* after a fly-over the route flies the planned turn-around onto the next leg (a hairpin in
  a 15 m/s tail wind: 1075 m beyond the next leg before).
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import wind_track
from liepc_guidance.core.route_geometry import build_route
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.waypoint_reference import WaypointReference
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly, turn_overshoots

PARAMS = ModelParams()
RMIN = PARAMS.min_turn_radius
V = PARAMS.speed
SHARP = np.asarray(scenarios.SHARP_ROUTE, dtype=float)
THREE = np.array([[500.0, 1000, 0], [2500, 1000, 0], [3000, -1500, 0]])


def _controller(key: str) -> scenarios.Controller:
    return next(c for c in scenarios.CONTROLLERS if c.key == key)


def _overshoots(name: str, key: str, **changes) -> list[float]:
    scenario = replace(scenarios.select([name])[0], **changes)
    mission, result, config = fly(scenario, _controller(key))
    assert result.completed
    assert all(e.kind.counts_as_reached for _, e in result.events if e.kind.is_waypoint)
    return turn_overshoots(mission, result, config.params.gamma_max)


def _ground_radius(wind: float) -> float:
    return RMIN * ((V + wind) / V) ** 2


@pytest.mark.parametrize("wind", [0.0, 5.0, 10.0, 15.0, 20.0])
def test_the_sharp_route_is_filleted_in_tail_winds_up_to_20_mps(wind):
    geometry = build_route(np.zeros(4), SHARP, PARAMS, SwitchParams(), wind_speed=wind)
    # Turns of 90-149 deg between 3-4 km legs: every one a fillet (the last waypoint has
    # no turn); before, the check's still-air R_din flew the 149 and 134 deg turns over.
    assert geometry.fly_over == [False, False, False, False, True]
    assert geometry.unserved == []


def test_a_fillet_shrinks_to_fit_but_never_below_the_ground_turn_radius():
    wind = 10.0
    geometry = build_route(np.zeros(4), THREE, PARAMS, SwitchParams(), wind_speed=wind)
    assert geometry.fly_over[:2] == [False, False]   # before: the first one flown over
    kappa = max(abs(seg.kappa) for seg in geometry.path.segments)
    assert 1.0 / kappa >= _ground_radius(wind) * (1 - 1e-9)
    assert 1.0 / kappa < geometry.radius   # the first fillet is the shrunk one
    # In any wind no arc of the route is tighter than R_min over the ground.
    for w in np.linspace(0.0, 40.0, 17):
        built = build_route(np.zeros(4), THREE, PARAMS, SwitchParams(), wind_speed=w)
        tightest = 1.0 / max(abs(seg.kappa) for seg in built.path.segments)
        assert tightest >= _ground_radius(w) * (1 - 1e-9)


def test_calm_fillets_keep_the_routes_radius():
    geometry = build_route(np.zeros(4), THREE, PARAMS, SwitchParams())
    kappa = max(abs(seg.kappa) for seg in geometry.path.segments)
    assert 1.0 / kappa == pytest.approx(geometry.radius)


@pytest.mark.parametrize("course_deg", [45.0, 90.0, -138.0])
def test_on_the_leg_in_a_cross_wind_the_carrot_asks_for_no_turn(course_deg):
    # The law's predicted error e = carrot - (p + h v_ground) with the heading crabbed into
    # the wind: its component normal to the heading is what the law turns for.
    wind, h = (20.0, 0.0), 1.35
    course = math.radians(course_deg)
    u = np.array([math.cos(course), math.sin(course)])
    ref = WaypointReference(np.array([*(5000.0 * u), 0.0]), np.zeros(3), PARAMS.gamma_max, V)
    ref.lookahead = 600.0
    ref.set_wind(wind)
    crab = wind_track(V, u[0], u[1], wind)[1]
    heading = course + crab
    position = np.array([*(1000.0 * u), 0.0])
    ground = V * np.array([math.cos(heading), math.sin(heading)]) + np.array(wind)
    normal = np.array([-math.sin(heading), math.cos(heading)])

    def lateral() -> float:
        q = ref.sample(0.0, position).q
        return float((q[:2] - position[:2] - h * ground) @ normal)

    ref.heading = heading
    assert abs(lateral()) > 30.0   # the carrot on the leg, seen along a crabbed heading
    ref.horizon = h
    assert abs(lateral()) < 1e-6
    assert ref.sample(0.0, position).q[3] == pytest.approx(course + crab)


def test_no_wind_leaves_the_carrot_where_it_was():
    ref = WaypointReference(np.array([3000.0, 0, 0]), np.zeros(3), PARAMS.gamma_max, V)
    ref.lookahead, ref.heading, ref.horizon = 600.0, 0.3, 1.35
    before = ref.sample(0.0, np.array([100.0, 40.0, 0.0])).q.copy()
    ref.set_wind((0.0, 0.0))
    assert np.array_equal(ref.sample(0.0, np.array([100.0, 40.0, 0.0])).q, before)


def test_20_mps_tail_and_cross_winds_liepc_overshoots_at_most_10_m():
    # Before: 47.5 and 35.1 m, a standing offset downwind of the 90 deg and last legs.
    assert max(_overshoots("route_tailwind_20", "liepc_best")) <= 10.0


def test_20_mps_route_reference_fillets_every_turn():
    # Before: 1062 and 1067 m (the 149 / 134 deg turns flown over).
    assert max(_overshoots("route_tailwind_20", "liepc_route")) <= 15.0


def test_the_route_flies_a_hairpin_in_a_tail_wind_as_a_turn_around():
    # Before: 1075 m (flown over, then turned straight at the next waypoint).
    assert max(_overshoots("hairpin_tailwind", "liepc_route")) <= 10.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["route_tailwind_5", "route_tailwind", "route_sharp_wind",
                                  "waypoints_three_wind"])
def test_turns_in_tail_winds_beat_npfg_and_l1(name):
    npfg = max(_overshoots(name, "npfg"))
    l1 = max(_overshoots(name, "l1"))
    for key in ("liepc_best", "liepc_route"):
        assert max(_overshoots(name, key)) <= min(npfg, l1), key


@pytest.mark.slow
@pytest.mark.parametrize("wind", [(5.0, 0.0), (20.0, 0.0), (-20.0, 0.0)])
def test_a_hairpin_in_tail_and_head_winds_overshoots_at_most_20_m(wind):
    assert max(_overshoots("hairpin_175", "liepc_best", wind=wind, bank_tau=0.5)) <= 20.0


def test_waypoints_three_in_wind_meets_the_5_m_goal():
    # Before: 15.6 m at the end of the second leg (the carrot's downwind offset).
    assert max(_overshoots("waypoints_three_wind", "liepc_best")) <= 5.0


def test_with_a_roll_lag_the_approach_arc_is_ramped_and_meets_the_5_m_goal():
    # The 149 deg fly-over's approach arc at 1.2 ground R_min was flown at the 80 deg bank
    # limit with the 0.5 s roll lag: 11.46 m beyond the next leg; at 1.2 * 1.2 / 1.1
    # (the route fillets' lag margin) 8.91 m; with curvature ramps on the planned turns
    # (core/turnaround_ramps.py) 3.73 m.
    assert max(_overshoots("route_sharp_wind", "liepc_best")) <= 5.0

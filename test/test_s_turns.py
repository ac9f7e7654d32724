"""S-turns and the switch on routes (issue 13: turn geometry the aircraft can fly).

* An S-turn (a turn toward a waypoint, then its fillet the other way) whose ramped fillet
  has no room is planned as one pair (``core.route_s_turn``): checked against a brute
  force built from ``SegmentPath`` alone, and in flight: waypoints_three_wind's
  route overshoot was 204.5 m (the plain arcs at 506 / 481 m, the aircraft at its bank
  limit 100 m outside the first turn, then swung beyond the leg after the reversal).
* On a route the switcher's R_din is taken at the route's own radius, so it switches
  where the fillet starts (route_sharp: 7.5 m of the next fillet counted as overshoot
  while the switcher waited for R_min tan), and the route check rides the route with
  the flying switcher's lag lead (``RouteParams.switch_lead``).
"""

import numpy as np
import pytest
from route_check_reference import dense_walk_failures

from liepc_guidance.core.clothoid import fillet_moves, turn_moves
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.route_check import switch_failures
from liepc_guidance.core.route_geometry import RouteParams, build_route
from liepc_guidance.core.route_s_turn import MAX_GROWTH, SPair, s_turn_onto
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly, turn_overshoots

PARAMS = ModelParams()
RMIN = PARAMS.min_turn_radius
V = PARAMS.speed
THREE = np.array([[500.0, 1000, 0], [2500, 1000, 0], [3000, -1500, 0]])
RAMP = 4.0 * 0.5 * V   # the guidance's ramp for a 0.5 s roll lag
LEAD = 3.0 * 0.5 * (V - 10.0)   # the guidance's switch lead for it, 10 m/s of wind


def _pair(radius: float) -> SPair:
    return SPair(np.zeros(3), THREE[0], THREE[1], radius, radius, SwitchParams(), 10.0)


def _offset_after(pose, theta, straight, radius, ramp, side):
    """Brute force: (distance off the leg y = 1000, heading) after turn, straight, fillet."""
    first = turn_moves(radius, side * theta, ramp)
    path = SegmentPath(*pose, first, closed=False)
    end = path.pose(path.length)
    moves = [("line", straight)] if straight > 0 else []
    moves += fillet_moves(radius, -side * theta, ramp)[0]   # back to the leg's course 0
    second = SegmentPath(end.x, end.y, end.psi, moves, closed=False)
    out = second.pose(second.length)
    return out.y - 1000.0, out.psi


def _straight_needed(theta, radius, ramp):
    """Brute force: the straight that puts the fillet's end on the leg (bisection), m."""
    lo, hi = -2000.0, 2000.0
    f_lo = _offset_after((0.0, 0.0, 0.0), theta, 0.0, radius, ramp, 1.0)[0]
    if f_lo > 0.0:
        return -1.0   # even with no straight the pair ends beyond the leg
    for _ in range(60):
        mid = 0.5 * (max(lo, 0.0) + hi)
        f = _offset_after((0.0, 0.0, 0.0), theta, mid, radius, ramp, 1.0)[0]
        lo, hi = (mid, hi) if f < 0.0 else (lo, mid)
    return hi


@pytest.mark.parametrize("radius,ramp", [(506.33, 300.0), (560.0, 150.0), (650.0, 0.0)])
def test_the_s_turn_is_the_widest_sweep_whose_fillet_still_fits(radius, ramp):
    got = s_turn_onto((0.0, 0.0, 0.0), _pair(radius), radius, ramp)
    assert got is not None
    first, corner, sweep, fillet, tangent = got
    theta = sum(a for _, _, a in first)
    assert sweep == pytest.approx(-theta)   # back to the leg's course (0) the other way
    assert corner - tangent == pytest.approx(0.0, abs=1e-3)   # no straight between them
    # The pair as SegmentPaths: it ends on the leg with its course.
    off, psi = _offset_after((0.0, 0.0, 0.0), theta, 0.0, radius, ramp, 1.0)
    assert off == pytest.approx(0.0, abs=0.05)
    assert psi == pytest.approx(0.0, abs=1e-9)
    # Brute force over the first turn's sweep: a wider sweep needs a negative straight.
    assert _straight_needed(theta - 0.02, radius, ramp) > 0.0
    assert _straight_needed(theta + 0.02, radius, ramp) < 0.0


def test_no_s_turn_when_both_turns_go_the_same_way():
    # The first waypoint ahead-left, then a left turn: an ordinary turn and fillet.
    pair = SPair(np.zeros(3), np.array([500.0, 1000, 0]), np.array([-1500.0, 1000, 0]),
                 506.33, 506.33, SwitchParams(), 10.0)
    assert s_turn_onto((0.0, 0.0, 0.0), pair, 506.33, 300.0) is None


def _three_wind(**route):
    return build_route(np.zeros(4), THREE, PARAMS, SwitchParams(), wind_speed=10.0,
                       route=RouteParams(transition=RAMP, **route))


@pytest.mark.parametrize("lead", [0.0, LEAD])
def test_waypoints_three_in_wind_is_one_wide_s_turn_onto_its_first_leg(lead):
    geometry = _three_wind(switch_lead=lead)
    assert geometry.fly_over == [False, False, True] and geometry.unserved == []
    kappas = [seg.kappa for seg in geometry.path.segments]
    left = next(k for k, kappa in enumerate(kappas) if kappa <= 0.0)
    right = next(k for k, kappa in enumerate(kappas[left:], left) if kappa >= 0.0)
    assert left > 0 and kappas[left] < 0.0   # the left turn, then at once the right one
    # Before: a 506 m left turn, then a 481 m right fillet (tighter than the route).
    for turn in (kappas[:left], kappas[left:right]):
        peak = 1.0 / max(abs(kappa) for kappa in turn)
        assert geometry.radius * (1 - 1e-9) <= peak <= MAX_GROWTH * geometry.radius * (1 + 1e-9)
    assert kappas[right] == 0.0   # then the leg
    ground = RMIN * ((V + 10.0) / V) ** 2
    assert switch_failures(geometry, THREE, np.zeros(3), RMIN, SwitchParams(), 10.0, 10.0,
                           tuple(geometry.fly_over), turn_radius=geometry.radius,
                           lead=lead) == []
    assert geometry.radius == pytest.approx(1.1 * ground)


def test_the_lead_lets_the_s_turn_be_wider():
    narrow, wide = _three_wind(), _three_wind(switch_lead=LEAD)
    assert abs(wide.path.segments[0].kappa) < abs(narrow.path.segments[0].kappa)


@pytest.mark.parametrize("lead", [0.0, 50.0, 225.0])
def test_the_route_check_with_a_lead_is_the_dense_walk_with_it(lead):
    rng = np.random.default_rng(7)
    for _ in range(6):
        wps = np.column_stack((rng.uniform(-3000, 3000, (6, 2)), np.zeros(6)))
        geometry = build_route(np.zeros(4), wps, PARAMS, SwitchParams(),
                               route=RouteParams(switch_margin=0.0))
        fast = switch_failures(geometry, wps, np.zeros(3), RMIN, SwitchParams(), 5.0, 0.0,
                               tuple(geometry.fly_over), lead=lead)
        dense = dense_walk_failures(geometry, wps, np.zeros(3), RMIN, SwitchParams(), 5.0,
                                    tuple(geometry.fly_over), lead=lead)
        assert fast == dense


def _route_overshoots(name: str) -> list[float]:
    controller = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_route")
    mission, result, config = fly(scenarios.select([name])[0], controller)
    assert result.completed
    assert all(e.kind.counts_as_reached for _, e in result.events if e.kind.is_waypoint)
    return turn_overshoots(mission, result, config.params.gamma_max)


def test_waypoints_three_wind_route_overshoots_at_most_5_m():
    # Before: 204.5 m beyond the second leg after the S-turn onto it.
    assert max(_route_overshoots("waypoints_three_wind")) <= 5.0


def test_route_sharp_switches_where_its_fillets_start():
    # Before: 7.5 m at the 149 deg turn: the 134 deg fillet after it began ~95 m before
    # the switcher, at R_min tan(67 deg), moved on to its waypoint.
    assert max(_route_overshoots("route_sharp")) <= 1.0

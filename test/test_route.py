"""Route reference: geometry, derivatives, phase, switching, and a flown route."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from liepc_guidance.core import route_geometry
from liepc_guidance.core.controller import AdaptiveStep
from liepc_guidance.core.events import EventKind
from liepc_guidance.core.mission import Mission, WaypointLeg, load_mission_file
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.route import RouteReference, RouteRequest, UnservableRouteError
from liepc_guidance.core.route_check import switch_failures
from liepc_guidance.core.route_geometry import RouteParams, build_route
from liepc_guidance.core.switching import SwitchParams, WaypointSwitcher
from liepc_guidance.core.types import AircraftState, FlyableParams, GuidanceConfig
from liepc_guidance.tools.simulator import simulate

PARAMS = ModelParams()
RMIN = PARAMS.min_turn_radius
V = PARAMS.speed

PAPER_CLIMB = np.array([[1000.0, 0, 0], [1000, 1000, 1000]])
THREE = np.array([[500.0, 1000, 0], [2500, 1000, 0], [3000, -1500, 0]])


def route_for(waypoints, start=(0.0, 0.0, 0.0, 0.0), **kwargs):
    geometry = build_route(np.array(start), np.asarray(waypoints, float), PARAMS, SwitchParams(),
                           **kwargs)
    return RouteReference(geometry, V)


def breakpoints(ref: RouteReference) -> np.ndarray:
    """Arc lengths where curvature or the gamma slope may jump."""
    return np.concatenate((ref._starts, ref.geometry.profile.s))


def check_geometry(ref: RouteReference, step: float = 2.0) -> None:
    """Continuity of position, altitude, heading and gamma; curvature and gamma bounds."""
    length = ref.geometry.path.length
    s = np.arange(0.0, length, step)
    q = np.array([ref.state_at(float(x)).q for x in s])
    dpos = np.hypot(np.diff(q[:, 0]), np.diff(q[:, 1]))
    assert np.all(dpos <= step + 1e-6), "horizontal position jumps"
    assert np.all(np.abs(np.diff(q[:, 2])) <= PARAMS.gamma_max * step + 1e-6), "altitude jumps"
    kappas = np.array([seg.kappa for seg in ref.geometry.path.segments])
    assert np.all(np.abs(kappas) <= 1.0 / RMIN + 1e-12), "turn tighter than R_min"
    assert np.all(np.abs(np.diff(q[:, 3])) <= step / RMIN + 1e-6), "heading jumps"
    assert np.all(np.abs(q[:, 4]) <= PARAMS.gamma_max + 1e-12), "gamma outside its bound"
    ramp = step * np.max(np.abs(ref.geometry.profile.slope))
    assert np.all(np.abs(np.diff(q[:, 4])) <= ramp + 1e-9), "gamma jumps"


@pytest.mark.parametrize("waypoints", [PAPER_CLIMB, THREE], ids=["climb", "three"])
def test_route_is_continuous_and_within_bounds(waypoints):
    ref = route_for(waypoints)
    check_geometry(ref)
    # The route starts at the aircraft with its heading.
    q0 = ref.state_at(0.0).q
    np.testing.assert_allclose(q0[[0, 1, 2, 3]], [0, 0, 0, 0], atol=1e-9)


def test_climb_needs_a_helix_and_meets_the_waypoint_altitudes():
    ref = route_for(PAPER_CLIMB)
    geo = ref.geometry
    assert geo.loops[1] >= 1, "1000 m at <= 4 deg needs ~14 km, the leg has 1 km"
    for i, (wp, s) in enumerate(zip(PAPER_CLIMB, geo.waypoint_s, strict=True)):
        q = ref.state_at(float(s)).q
        assert math.hypot(q[0] - wp[0], q[1] - wp[1]) < 0.5 * RMIN
        if i == 0:   # the climb starts at once: passed higher, within half its switch (90 deg)
            assert 0.0 < q[2] - wp[2] <= 0.5 * geo.radius
        else:
            assert abs(q[2] - wp[2]) < 5.0
    gammas = [ref.state_at(float(x)).q[4] for x in np.linspace(0, geo.route_length, 500)]
    assert max(gammas) <= RouteParams().climb_fraction * PARAMS.gamma_max + 1e-12
    assert max(gammas) > 0.5 * PARAMS.gamma_max  # it does climb


def test_derivatives_equal_finite_differences():
    ref = route_for(np.array([[1500.0, 800, 300], [2500, -1500, 0], [0, -2500, 200]]))
    knots = breakpoints(ref)
    dt = 1e-3
    rng = np.random.default_rng(1)
    checked = 0
    for s in rng.uniform(0.0, ref.geometry.path.length - 100.0, 400):
        if np.min(np.abs(knots - s)) < 2 * V * dt:
            continue  # q'' jumps at segment and ramp ends
        t = s / V
        d = ref.state_at(s).derivs
        qm, qp = ref.state_at(V * (t - dt)).derivs, ref.state_at(V * (t + dt)).derivs
        np.testing.assert_allclose((qp[0] - qm[0]) / (2 * dt), d[1], atol=1e-4 * V)
        np.testing.assert_allclose((qp[1] - qm[1]) / (2 * dt), d[2], atol=1e-3)
        np.testing.assert_allclose(d[1][2], V * d[0][4], rtol=1e-12)  # z' = V gamma
        checked += 1
    assert checked > 300


def test_wind_reference_keeps_climb_consistent_and_crabs():
    ref = route_for(PAPER_CLIMB)
    ref.wind = (0.0, 20.0)  # from the south: crosswind on the first (eastward) straight
    d = ref.state_at(300.0).derivs
    assert d[0][3] < 0.0  # crab into the wind (to the right of the eastward course)
    assert d[1][2] == pytest.approx(V * d[0][4])


# Waypoints at least 2.5 R apart: a waypoint inside the turn circle of the previous point
# cannot be entered and is the switcher's documented pass-by case (see the next test).
SPACING = 2.5 * 1.1 * RMIN
waypoint_lists = st.lists(
    st.tuples(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(0, 600)),
    min_size=1, max_size=4,
).filter(lambda pts: math.hypot(*pts[0][:2]) > SPACING
         and all(math.dist(pts[i][:2], pts[i + 1][:2]) > SPACING for i in range(len(pts) - 1)))


# Derandomized: the same 25 examples in every run (CI must not fail on a newly drawn one);
# with derandomize=False it explores and finds routes like UNSERVED below.
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True, database=None)
@given(waypoint_lists, st.floats(-math.pi, math.pi))
def test_any_route_is_flyable_and_every_waypoint_is_switched(points, heading):
    wps = np.array(points)
    ref = route_for(wps, start=(0.0, 0.0, 0.0, heading))
    check_geometry(ref, step=5.0)
    # The flying switcher adopts the route's fly-over decisions (RouteReference.from_request).
    failed = switch_failures(ref.geometry, wps, np.zeros(3), RMIN, SwitchParams(), 5.0, 0.0,
                             tuple(ref.geometry.fly_over))
    assert failed == []
    assert ref.geometry.unserved == []


# Found by the property test above: the route climbs in a loop towards waypoint 1 and
# flies over every waypoint; a switcher that ignored that switched 1 and 2 about 560 m
# early and "passed" 3 (above waypoint 1) at 46 s, with 8 km of the route still unflown.
RETURN_CLIMB = np.array([(1186.0, 1.0, 0.0), (0.0, 0.0, 336.0), (975.0, 536.0, 257.0),
                         (0.0, 0.0, 381.0)])


def test_the_switcher_flies_over_what_the_route_flies_over():
    result = simulate(Mission([WaypointLeg(RETURN_CLIMB, reference="route")]),
                      GuidanceConfig(), np.zeros(5), 300.0)
    waypoint_events = [e for _, e in result.events if e.waypoint >= 0]
    assert [e.waypoint for e in waypoint_events] == [0, 1, 2, 3]
    assert all(e.kind == EventKind.WAYPOINT_REACHED for e in waypoint_events)
    assert max(e.closest_approach for e in waypoint_events) <= 50.0
    done = [t for t, e in result.events if e.kind == EventKind.MISSION_COMPLETED]
    route = RouteReference.for_leg(WaypointLeg(RETURN_CLIMB, reference="route"),
                                   WaypointSwitcher(RETURN_CLIMB, np.zeros(3), RMIN,
                                                    SwitchParams()),
                                   AircraftState(np.zeros(5)), PARAMS)
    assert done and done[0] >= 0.95 * route.geometry.route_length / V


def test_waypoint_inside_the_turn_circle_is_flown_over_by_a_loop():
    # Checked as the switcher flies it (fly-over adopted): served by a 2.9 km loop.
    ref = route_for([[64.0, 77.0, 0.0]])
    assert ref.geometry.fly_over == [True] and ref.geometry.unserved == []
    assert ref.geometry.waypoint_s[0] > 2.0 * math.pi * RMIN
    assert route_for(THREE).geometry.unserved == []


# Found by the property test: waypoint 2 comes 1.1 km after a turn-around at waypoint 1.
# The 135 deg fillet at 1 comes no closer than 734 m to it (its switching distance, capped
# at half the 1.5 km leg, is 746 m: the margin check passes it), and the switcher riding
# the route, whose approach course leaves the leg's on the fillet, does not switch there:
# it switched 1 only when the route came back 735 m from it, 2 km after flying over 2, and
# then waited at 2 forever. The builder now flies the waypoint before a missed one over,
# and after a flown-over waypoint the planned turn-around joins the next leg (issue 13).
UNSERVED = np.array([(0.0, -1332.0, 0.0), (26.0, 160.0, 0.0), (-1075.0, 0.0, 0.0),
                     (0.0, 287.0, 0.0)])


def test_a_turn_around_serves_the_waypoint_after_it():
    geometry = route_for(UNSERVED).geometry
    assert geometry.unserved == []
    assert switch_failures(geometry, UNSERVED, np.zeros(3), RMIN, SwitchParams(), 5.0, 0.0,
                           tuple(geometry.fly_over)) == []


SHARP_TURNS = np.array([[3000.0, 0, 0], [3000, 3000, 0], [0, 1500, 0], [4000, 1200, 0]])


def _missed_once(real, waypoint: int):
    """A route check whose first answer: ``waypoint`` missed though flown over."""
    calls = []

    def check(trial, wps, *args, **kwargs):
        calls.append(args[5])   # the fly-over flags the check was given
        return [waypoint] if len(calls) == 1 else real(trial, wps, *args, **kwargs)
    return check, calls


def test_a_waypoint_missed_though_flown_over_makes_the_fly_by_one_before_it_flown_over(
        monkeypatch):
    # The switcher misses a flown-over waypoint when it is still on the fly-by one before
    # it as the route passes (UNSERVED did so until the turn-around served it): the builder
    # flies that one over too and checks again.
    check, calls = _missed_once(switch_failures, 2)
    monkeypatch.setattr(route_geometry, "switch_failures", check)
    required = (False, False, True, False)
    geometry = build_route(np.zeros(4), SHARP_TURNS, PARAMS, SwitchParams(),
                           required=required)
    assert calls[0][:3] == required[:3] and geometry.fly_over[:3] == [False, True, True]
    assert geometry.unserved == [] and len(calls) == 2
    monkeypatch.setattr(route_geometry, "_last_fly_by", lambda fly_over, index: None)
    check, calls = _missed_once(switch_failures, 2)
    monkeypatch.setattr(route_geometry, "switch_failures", check)
    assert build_route(np.zeros(4), SHARP_TURNS, PARAMS, SwitchParams(),
                       required=required).unserved == [2]   # without it: missed, flown


def test_the_route_once_unserved_is_flown_to_every_waypoint():
    result = simulate(Mission([WaypointLeg(UNSERVED, reference="route")]), GuidanceConfig(),
                      np.zeros(5), 200.0)
    waypoint_events = [e for _, e in result.events if e.waypoint >= 0]
    assert [e.waypoint for e in waypoint_events] == [0, 1, 2, 3]
    assert all(e.kind.counts_as_reached for e in waypoint_events)
    assert result.completed


# A waypoint 229 m above and 137 m ahead needs climbing circles about it; a switcher that
# abandons after half a turn without getting 150 m closer gives it up on them.
CLIMB_ABOUT = np.array([(37.0, 132.0, 229.0), (-208.0, 128.0, 204.0), (-343.0, -85.0, 288.0)])
IMPATIENT = SwitchParams(acceptance_radius=150.0, max_orbits=0.5)


def _climb_about_request(first: int = 0) -> RouteRequest:
    start = np.array([0.0, 0.0, 0.0, -2.15])
    return RouteRequest(1, start, CLIMB_ABOUT, PARAMS, IMPATIENT, start[:3], None, 0.0,
                        (False,) * 3, first)


def test_a_route_that_cannot_serve_a_waypoint_is_refused_with_the_waypoint_and_why():
    request = _climb_about_request(first=4)
    geometry = build_route(request.start, CLIMB_ABOUT, PARAMS, IMPATIENT)
    assert geometry.unserved == [0] and all(geometry.fly_over)
    with pytest.raises(UnservableRouteError, match="waypoint 4 cannot be served") as err:
        request.build()
    assert err.value.index == 4 and "orbit rule: 0.5 turns" in str(err.value)
    with pytest.raises(UnservableRouteError):   # the leg does not start
        RouteReference.for_leg(WaypointLeg(CLIMB_ABOUT, reference="route"),
                               WaypointSwitcher(CLIMB_ABOUT, np.zeros(3), RMIN, IMPATIENT),
                               AircraftState(request.start.tolist() + [0.0]), PARAMS)


def test_phase_waits_for_an_aircraft_that_is_behind():
    ref = route_for(THREE)
    # Aircraft keeps sitting at the start: the reference must not run away.
    for k in range(100):
        ref.sample(0.02 * k, np.zeros(3))
    assert ref._s_ref == pytest.approx(0.0, abs=1e-6)
    # Aircraft on the route: the reference is at its projection.
    p = ref.geometry.path.pose(1200.0)
    ref.sample(3.0, np.array([p.x, p.y, ref.geometry.profile.at(1200.0)[0]]))
    assert ref._s_ref == pytest.approx(1200.0, abs=1.0)


def test_projection_follows_the_right_turn_of_a_helix():
    ref = route_for(PAPER_CLIMB)
    geo = ref.geometry
    assert geo.loops[1] >= 3
    # Walk the aircraft along the ideal route: the projection never jumps a turn.
    for s in np.arange(0.0, geo.route_length, 25.0):
        p = geo.path.pose(float(s))
        z = geo.profile.at(float(s))[0]
        s_near, dist = ref.project(np.array([p.x + 3.0, p.y, z + 10.0]))
        assert abs(s_near - s) < 10.0
        assert dist < 4.0


def test_for_leg_resumes_at_the_active_waypoint():
    switcher = WaypointSwitcher(THREE, np.zeros(3), RMIN, SwitchParams())
    switcher.index = 1
    switcher._begin_waypoint()
    state = AircraftState(np.array([600.0, 1000, 0, 0, 0]))
    ref = RouteReference.for_leg(WaypointLeg(THREE, reference="route"), switcher, state, PARAMS)
    assert len(ref.geometry.waypoint_s) == 2
    q = ref.state_at(0.0).q
    np.testing.assert_allclose(q[:2], [600, 1000])


def test_bad_route_parameters_are_rejected():
    with pytest.raises(ValueError, match="radius_factor"):
        RouteParams(radius_factor=0.9)
    with pytest.raises(ValueError, match="climb_fraction"):
        RouteParams(climb_fraction=0.0)


def test_route_with_adaptive_h_reaches_every_waypoint(repo_root):
    mission = load_mission_file(str(repo_root / "config/missions/route_adaptive.yaml"), RMIN)
    leg = mission.legs[0]
    assert leg.reference == "route" and leg.adaptive is True
    # The adaptive rule of the paper's law (flyable features off: with them h starts at
    # the airframe's 1.35 s, and the feed-forward cost leaves almost no gradient -- h
    # moves by 0.016 s on this route).
    config = GuidanceConfig(model="3d", adaptive=AdaptiveStep(
        enabled=True, h_min=0.3, h_max=1.5, max_change=0.005),
        flyable=FlyableParams.off())
    result = simulate(mission, config, np.zeros(5), t_max=400.0)
    assert result.completed
    reached = [e for _, e in result.events if e.kind.counts_as_reached]
    assert len(reached) == len(leg.waypoints)
    assert result.waypoints_reached() == len(leg.waypoints)
    assert np.ptp(result.h) > 0.1, "h should adapt along the route"
    tracking = np.isfinite(result.cross_track)
    assert np.max(result.cross_track[tracking]) < 50.0


def test_route_replans_wider_turns_when_the_wind_estimate_grows():
    switcher = WaypointSwitcher(THREE, np.zeros(3), RMIN, SwitchParams())
    params = ModelParams()
    ref = RouteReference.for_leg(WaypointLeg(THREE, reference="route"), switcher,
                                 AircraftState(np.zeros(5)), params)
    radius = ref.geometry.radius
    p = ref.geometry.path.pose(300.0)
    pos = np.array([p.x, p.y, 0.0])
    before = ref.sample(1.0, pos).q
    ref.wind = (0.0, 10.0)
    after = ref.sample(1.02, pos).q
    assert ref.replans == 1
    assert ref.geometry.radius == pytest.approx(radius * (160.0 / 150.0) ** 2)
    np.testing.assert_allclose(after[:3], before[:3], atol=1e-6)  # the reference is continuous
    ref.sample(1.04, pos)
    assert ref.replans == 1  # no new replan while the wind stays put


def test_a_replan_in_wind_is_built_elsewhere_while_the_old_route_flies():
    switcher = WaypointSwitcher(THREE, np.zeros(3), RMIN, SwitchParams())
    ref = RouteReference.for_leg(WaypointLeg(THREE, reference="route"), switcher,
                                 AircraftState(np.zeros(5)), ModelParams())
    requests = []
    ref.builder = requests.append
    radius, old = ref.geometry.radius, ref.geometry
    p = ref.geometry.path.pose(300.0)
    pos = np.array([p.x, p.y, 0.0])
    ref.sample(1.0, pos)
    ref.wind = (0.0, 10.0)
    ref.sample(1.02, pos)
    ref.sample(1.04, pos)
    assert ref.geometry is old and ref.replans == 0 and len(requests) == 1   # asked once
    ref.install_replan(requests[0].build())
    assert ref.replans == 1
    assert ref.geometry.radius == pytest.approx(radius * (160.0 / 150.0) ** 2)


RAMP = 4.0 * 0.5 * V   # the guidance's ramp: ramp_lag_factor * tau * V, 0.5 s lag


def _curvature_steps(geometry) -> np.ndarray:
    kappas = np.array([0.0] + [seg.kappa for seg in geometry.path.segments] + [0.0])
    return np.abs(np.diff(kappas))


def test_ramped_fillets_step_the_curvature_by_an_eighth_and_keep_the_waypoints():
    # route_sharp (turns of 90-149 deg) from a start heading at its first waypoint.
    from liepc_guidance.tools.scenarios import SHARP_ROUTE
    wps = np.array(SHARP_ROUTE, dtype=float)
    plain = route_for(wps)
    ramped = route_for(wps, route=RouteParams(transition=RAMP))
    assert ramped.geometry.fly_over == plain.geometry.fly_over
    radius = ramped.geometry.radius
    # Without ramps every fillet steps 0 <-> 1/R; with them by 1/(8 R) at most.
    assert _curvature_steps(plain.geometry).max() == pytest.approx(1.0 / radius)
    assert _curvature_steps(ramped.geometry).max() <= 1.0 / (8.0 * radius) + 1e-12
    check_geometry(ramped, step=5.0)
    # Each waypoint's arc length is still the route's closest point to it, about the
    # clothoid shift L^2 / 24 R / cos(half turn) farther than the plain fillet's.
    for ref in (plain, ramped):
        for w, s in zip(wps[:-1, :2], ref.geometry.waypoint_s[:-1], strict=True):
            grid = np.arange(s - 300.0, s + 300.0, 1.0)
            poses = [ref.geometry.path.pose(float(x)) for x in grid]
            d = [math.dist(w, (q.x, q.y)) for q in poses]
            assert abs(grid[int(np.argmin(d))] - s) <= 1.0
    assert switch_failures(ramped.geometry, wps, np.zeros(3), RMIN, SwitchParams(), 5.0, 0.0,
                           tuple(ramped.geometry.fly_over)) == []


def test_a_turn_onto_the_first_waypoint_is_ramped_in_and_out():
    wps = np.array([[0.0, 4000.0, 0.0], [0.0, 8000.0, 0.0]])   # 90 deg left off the nose
    ref = route_for(wps, route=RouteParams(transition=RAMP))
    assert _curvature_steps(ref.geometry).max() <= 1.0 / (8.0 * ref.geometry.radius) + 1e-12
    # the turn done (17 arcs: ramp, arc, ramp), the straight heads at the waypoint
    segments = ref.geometry.path.segments
    assert all(seg.kappa > 0 for seg in segments[:17])
    seg = segments[17]
    assert seg.kappa == 0.0 and seg.psi0 == pytest.approx(ref.geometry.approach[0])
    assert math.atan2(4000.0 - seg.y0, -seg.x0) == pytest.approx(seg.psi0, abs=1e-9)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True, database=None)
@given(waypoint_lists, st.floats(-math.pi, math.pi))
def test_any_ramped_route_is_flyable_and_every_waypoint_is_switched(points, heading):
    wps = np.array(points)
    ref = route_for(wps, start=(0.0, 0.0, 0.0, heading), route=RouteParams(transition=RAMP))
    check_geometry(ref, step=5.0)
    failed = switch_failures(ref.geometry, wps, np.zeros(3), RMIN, SwitchParams(), 5.0, 0.0,
                             tuple(ref.geometry.fly_over))
    assert failed == [] and ref.geometry.unserved == []
    # never more fly-overs than the plain route
    plain = route_for(wps, start=(0.0, 0.0, 0.0, heading))
    assert sum(ref.geometry.fly_over) <= sum(plain.geometry.fly_over)


def test_a_replan_on_a_curve_turns_at_once_and_ramps_out_only():
    # A replan starts on the replaced route's curve (RouteRequest.start_kappa): ramping in
    # from straight flight there turned late (f16_route on JSBSim: 554 m beyond its leg).
    wps = np.array([[0.0, 4000.0, 0.0], [0.0, 8000.0, 0.0]])
    ramped = build_route(np.zeros(4), wps, PARAMS, SwitchParams(),
                         route=RouteParams(transition=RAMP), start_kappa=0.5 / RMIN)
    segments = ramped.path.segments
    radius = ramped.radius
    assert segments[0].kappa == pytest.approx(1.0 / radius)   # no ramp in
    turn = next(i for i, seg in enumerate(segments) if seg.kappa == 0.0)
    assert turn == 1 + 8   # the arc, then the eight arcs of the ramp out
    steps = np.abs(np.diff([seg.kappa for seg in segments[:turn + 1]]))
    assert steps.max() <= 1.0 / (8.0 * radius) + 1e-12
    seg = segments[turn]
    assert math.atan2(4000.0 - seg.y0, -seg.x0) == pytest.approx(seg.psi0, abs=1e-9)

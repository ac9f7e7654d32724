"""Variable-range waypoint switching: R_min, R_din, the switch distance, pass-by, abandon.

Hand-computed values (V = 150 m/s, g = 9.80665 m/s^2, phi_max = 80 deg):
R_min = 150^2 / (9.80665 * tan 80 deg) = 22500 / 55.6163 = 404.558 m.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.controller import paper_weights
from liepc_guidance.core.events import EventKind
from liepc_guidance.core.mission import load_mission_file, parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.switching import SwitchParams, WaypointSwitcher, course, switch_distance
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.tools.simulator import simulate

R_MIN = 404.558  # m, by hand (module docstring)
PARAMS = SwitchParams()


def test_min_turn_radius_by_hand():
    assert ModelParams().min_turn_radius == pytest.approx(R_MIN, abs=1e-3)
    assert ModelParams(speed=75.0).min_turn_radius == pytest.approx(R_MIN / 4, abs=1e-3)


def turn(angle_deg: float, leg: float = 5000.0):
    """A -> B -> C with a course change of angle_deg at B (positive = left)."""
    a = np.array([-leg, 0.0, 0.0])
    b = np.zeros(3)
    c = 3000.0 * np.array([math.cos(math.radians(angle_deg)),
                           math.sin(math.radians(angle_deg)), 0.0])
    return a, b, c


@pytest.mark.parametrize("angle_deg, expected", [
    (90.0, R_MIN),                                  # tan 45 deg = 1
    (-90.0, R_MIN),                                 # right turns alike
    (60.0, R_MIN * math.tan(math.radians(30.0))),   # 233.57 m
    (120.0, R_MIN * math.sqrt(3.0)),                # tan 60 deg: 700.71 m
    (-150.0, R_MIN * math.tan(math.radians(75.0))),  # 1509.8 m
])
def test_switch_distance_is_r_din_for_hand_computed_turns(angle_deg, expected):
    a, b, c = turn(angle_deg)
    assert switch_distance(a, b, c, R_MIN, PARAMS) == pytest.approx(expected, rel=1e-9)


def test_switch_distance_is_at_least_the_acceptance_radius():
    a, b, c = turn(10.0)  # R_din = 404.6 tan 5 deg = 35.4 m < 50 m
    assert R_MIN * math.tan(math.radians(5.0)) < 50.0
    assert switch_distance(a, b, c, R_MIN, PARAMS) == 50.0
    a, b, c = turn(0.0)
    assert switch_distance(a, b, c, R_MIN, PARAMS) == 50.0
    assert switch_distance(a, b, c, R_MIN, SwitchParams(acceptance_radius=80.0)) == 80.0


def test_switch_distance_without_a_next_waypoint_or_variable_range():
    a, b, c = turn(90.0)
    assert switch_distance(a, b, None, R_MIN, PARAMS) == 50.0
    assert switch_distance(a, b, c, R_MIN, SwitchParams(variable_range=False)) == 50.0


def test_switch_distance_is_capped_by_the_incoming_leg():
    a, b, c = turn(90.0, leg=500.0)  # half the 500 m leg: 250 m < R_min
    assert switch_distance(a, b, c, R_MIN, PARAMS) == pytest.approx(250.0)
    a, b, c = turn(180.0)  # a reversal would switch at infinity
    assert switch_distance(a, b, c, R_MIN, PARAMS) == pytest.approx(2500.0)
    assert course(a, b) == pytest.approx(0.0)


def test_coincident_points_fall_back_to_the_acceptance_radius():
    b = np.zeros(3)
    assert switch_distance(b, b, np.array([1000.0, 0, 0]), R_MIN, PARAMS) == 50.0
    assert switch_distance(np.array([-1000.0, 0, 0]), b, b, R_MIN, PARAMS) == 50.0


# -- the switcher on prescribed trajectories ----------------------------------------------
def straight(start, end, step: float = 3.0):
    start, end = np.asarray(start, float), np.asarray(end, float)
    n = int(np.linalg.norm(end - start) / step)
    return [start + (end - start) * k / n for k in range(n + 1)]


def test_switches_at_r_din_reaches_at_acceptance_and_finishes():
    waypoints = np.array([[2000.0, 0, 0], [2000.0, 2000.0, 0], [0.0, 2000.0, 0]])
    sw = WaypointSwitcher(waypoints, np.zeros(3), R_MIN, PARAMS)
    assert sw.radius == pytest.approx(R_MIN)  # 90 deg left turn at waypoint 0
    events = []
    for p in straight([0, 0, 0], [2000, 0, 0]):
        event = sw.update(p)
        if event:
            events.append((event, float(np.linalg.norm(p - waypoints[0]))))
    assert len(events) == 1
    event, distance = events[0]
    assert event is EventKind.WAYPOINT_SWITCHED
    assert R_MIN - 3.0 < distance < R_MIN  # the first sample inside R_din
    assert sw.index == 1 and sw.radius == pytest.approx(R_MIN)
    # Straight at waypoint 1 ... switched at R_min; the last waypoint needs acceptance.
    for p in straight([2000, 0, 0], [2000, 2000, 0]):
        if sw.update(p):
            break
    assert sw.index == 2 and sw.radius == 50.0
    for p in straight([2000, 2000, 0], [0, 2000, 0]):
        if (event := sw.update(p)) is not None:
            assert event is EventKind.WAYPOINT_REACHED
            assert np.linalg.norm(p - waypoints[2]) < 50.0
            break
    assert sw.done
    assert sw.update(np.zeros(3)) is None  # a finished route stays finished


def test_acceptance_is_three_dimensional():
    sw = WaypointSwitcher(np.array([[1000.0, 0, 500.0]]), np.zeros(3), R_MIN, PARAMS)
    for p in straight([0, 0, 0], [2000, 0, 0]):
        assert sw.update(p) in (None, EventKind.WAYPOINT_PASSED, EventKind.WAYPOINT_ABANDONED)
        assert sw.update(p) is not EventKind.WAYPOINT_REACHED
    assert not sw.done  # passing 500 m below is not reaching (and not a level pass-by)


def circle_points(centre, radius, start_angle, sweep, z=0.0, climb=0.0, step=3.0):
    n = int(abs(sweep) * radius / step)
    out = []
    for k in range(n + 1):
        a = start_angle + sweep * k / n
        out.append(np.array([centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a),
                             z + climb * k / n]))
    return out


def test_pass_by_rule_for_a_waypoint_inside_the_turn_circle():
    # Heading east at the origin, the waypoint 150 m to the left lies inside the left turn
    # circle (centre (0, R_min)): flown at R_min the closest approach is R_min - 254 = 150 m.
    b = np.array([0.0, 150.0, 0.0])
    # The next waypoint is straight on along the leg, so the paper's R_din (leg course) is 0
    # and only acceptance would switch. (With the approach course the circling aircraft's
    # bearing to B makes R_din large and it is 'switched' instead: see the next test.)
    sw = WaypointSwitcher(np.array([b, [0.0, 5000.0, 0.0]]), np.array([0.0, -1000.0, 0.0]),
                          R_MIN, SwitchParams(approach_course=False))
    assert sw.radius == 50.0
    path = circle_points((0.0, R_MIN), R_MIN, -math.pi / 2, 2 * math.pi)
    events = [(k, e) for k, p in enumerate(path) if (e := sw.update(p))]
    assert events and events[0][1] is EventKind.WAYPOINT_PASSED
    k = events[0][0]
    distances = [math.hypot(*(p[:2] - b[:2])) for p in path]
    closest = int(np.argmin(distances[:k + 1]))
    assert distances[closest] == pytest.approx(150.0, abs=1.0)
    # Reported right after the aircraft has passed B (beyond the line through B normal
    # to the leg, the distance growing again), not an orbit later.
    assert path[k][1] > b[1]
    assert k - closest < 0.5 * math.pi * R_MIN / 3.0
    assert sw.index == 1


def test_no_pass_by_while_still_approaching_or_far_away():
    b = np.array([0.0, 150.0, 0.0])
    sw = WaypointSwitcher(np.array([b]), np.array([0.0, -1000.0, 0.0]), R_MIN, PARAMS)
    # Approaching from the south on a line that misses B by 1000 m: it recedes beyond B,
    # but the closest approach is outside the pass radius (2 R_min).
    for p in straight([1000.0, -1000.0, 0.0], [1000.0, 3000.0, 0.0]):
        assert sw.update(p) is None


def test_abandon_rule_for_an_orbit_without_progress():
    # The waypoint is 600 m above the orbit: no pass-by (not level), no progress.
    b = np.array([0.0, 0.0, 600.0])
    sw = WaypointSwitcher(np.array([b, [9000.0, 0, 0]]), np.array([-3000.0, 0.0, 0.0]),
                          R_MIN, SwitchParams(max_orbits=3.0))
    path = circle_points((0.0, 0.0), 500.0, 0.0, 2 * math.pi * 4)
    events = [(k, e) for k, p in enumerate(path) if (e := sw.update(p))]
    assert events and events[0][1] is EventKind.WAYPOINT_ABANDONED
    turns = events[0][0] / (len(path) - 1) * 4
    assert turns == pytest.approx(3.0, abs=0.01)
    assert sw.index == 1


def test_a_climbing_spiral_is_never_abandoned():
    # Three turns about the waypoint's vertical while climbing to it and tightening the
    # orbit: the bearing winds 6 pi but every turn makes progress, so with max_orbits = 1
    # it is reached, not abandoned.
    b = np.array([0.0, 0.0, 1000.0])
    sw = WaypointSwitcher(np.array([b]), np.array([-3000.0, 0.0, 0.0]), R_MIN,
                          SwitchParams(max_orbits=1.0))
    n = 3000
    path = [np.array([500.0 * (1 - k / n) * math.cos(6 * math.pi * k / n),
                      500.0 * (1 - k / n) * math.sin(6 * math.pi * k / n), 1000.0 * k / n])
            for k in range(n + 1)]
    events = [e for p in path if (e := sw.update(p))]
    assert events == [EventKind.WAYPOINT_REACHED]
    # The same orbit without the climb and the tightening is abandoned after one turn.
    sw = WaypointSwitcher(np.array([b]), np.array([-3000.0, 0.0, 0.0]), R_MIN,
                          SwitchParams(max_orbits=1.0))
    flat = circle_points((0.0, 0.0), 500.0, 0.0, 6 * math.pi)
    events = [(k, e) for k, p in enumerate(flat) if (e := sw.update(p))]
    assert events[0][1] is EventKind.WAYPOINT_ABANDONED
    assert events[0][0] / (len(flat) - 1) * 3 == pytest.approx(1.0, abs=0.01)


# -- closed loop ----------------------------------------------------------------------
def fly(doc_or_path, model: str, t_max: float, initial=None):
    rmin = ModelParams().min_turn_radius
    mission = (load_mission_file(str(doc_or_path), rmin) if not isinstance(doc_or_path, dict)
               else parse_mission(doc_or_path, rmin))
    # The paper's switching rule (course change from the leg course A->B).
    config = GuidanceConfig(model=model, weights=paper_weights(model), h=0.5, loiter_h=None,
                            switch=SwitchParams(approach_course=False),
                            flyable=FlyableParams.off())
    start = np.zeros(5) if initial is None else np.asarray(initial, float)
    return mission, simulate(mission, config, start, t_max)


def test_closed_loop_switches_at_the_right_distance(repo_root):
    mission, result = fly(repo_root / "config/missions/waypoints_three.yaml", "planar", 200.0)
    assert result.completed
    wps = mission.legs[0].waypoints
    # By hand: origin (0,0) -> (500,1000): course 63.43 deg; -> (2500,1000): 0 deg;
    # -> (3000,-1500): -78.69 deg. R_din = R_min tan(63.43/2) = 250.0 m and
    # R_min tan(78.69/2) = 331.6 m.
    expected = [R_MIN * math.tan(math.atan2(1000, 500) / 2),
                R_MIN * math.tan(math.atan2(2500, 500) / 2)]
    assert expected == pytest.approx([250.0, 331.6], abs=0.1)
    switched = [(t, e) for t, e in result.events if e.kind is EventKind.WAYPOINT_SWITCHED]
    assert [str(e) for _, e in switched] == ["waypoint 0 switched", "waypoint 1 switched"]
    for (t, _), wp, r_din in zip(switched, wps, expected, strict=False):
        k = int(np.flatnonzero(result.t == t)[0])
        at = math.hypot(*(result.state[k, :2] - wp[:2]))
        before = math.hypot(*(result.state[k - 1, :2] - wp[:2]))
        step = 150.0 / 50.0  # one control period at V
        assert r_din - step <= at < r_din
        assert before >= r_din
    assert str(result.events[-3][1]) == "waypoint 2 reached"


def test_closed_loop_3d_climb_switches_at_r_min_in_3d_distance(repo_root):
    # (0,0,0) -> (1000,0,0) -> (1000,1000,1000): a 90 deg course change, R_din = R_min,
    # judged on the 3D distance (waypoint 0 is at the start altitude).
    mission, result = fly(repo_root / "config/missions/climb_3d.yaml", "3d", 300.0)
    t, event = result.events[0]
    assert str(event) == "waypoint 0 switched"
    k = int(np.flatnonzero(result.t == t)[0])
    wp = mission.legs[0].waypoints[0]
    assert R_MIN - 3.0 <= np.linalg.norm(result.state[k, :3] - wp) < R_MIN
    assert np.linalg.norm(result.state[k - 1, :3] - wp) >= R_MIN


def test_closed_loop_pass_by_does_not_orbit_forever():
    # The waypoint lies inside the aircraft's turn circle at the start.
    doc = {"legs": [{"type": "waypoints", "waypoints": [[0, 150, 0], [3000, 3000, 0]]}]}
    _, result = fly(doc, "planar", 300.0)
    assert result.completed
    events = [str(e) for _, e in result.events]
    assert events[0] == "waypoint 0 passed"
    assert "waypoint 1 reached" in events
    t_pass = result.events[0][0]
    assert t_pass < 2 * math.pi * R_MIN / 150.0  # within one turn of the circle (17 s)


@pytest.mark.parametrize("model", ["planar", "3d"])
def test_closed_loop_unreachable_altitude_is_abandoned_not_orbited(model):
    # The planar model cannot climb: a waypoint 500 m up is circled, then abandoned.
    # The 3D model climbs to it.
    doc = {"legs": [{"type": "waypoints", "waypoints": [[300, 0, 500], [3000, 3000, 0]]}]}
    _, result = fly(doc, model, 400.0)
    assert result.completed
    first = str(result.events[0][1])
    if model == "planar":
        assert first == "waypoint 0 abandoned"
        assert result.events[0][0] < 120.0
    else:
        assert first in ("waypoint 0 switched", "waypoint 0 reached")


def test_approach_course_switch_distance_uses_the_bearing_to_the_waypoint():
    # Leg A->B runs north, but the aircraft approaches B from the south-west at 45 deg;
    # C lies east of B. The leg course gives a 90 deg turn (R_din = R_min); the course
    # actually flown gives a 45 deg turn (R_din = R_min tan 22.5 deg).
    a, b, c = np.array([0.0, 0, 0]), np.array([0.0, 3000, 0]), np.array([3000.0, 3000, 0])
    sw_leg = WaypointSwitcher(np.array([b, c]), a, R_MIN, SwitchParams(approach_course=False))
    sw_app = WaypointSwitcher(np.array([b, c]), a, R_MIN, SwitchParams())
    p = b - np.array([1000.0, 1000.0, 0.0])
    heading = math.radians(45.0)  # established on the approach: flying at B
    assert sw_leg.update(p, heading) is None and sw_app.update(p, heading) is None
    assert sw_leg.radius == pytest.approx(R_MIN)
    assert sw_app.radius == pytest.approx(R_MIN * math.tan(math.radians(22.5)))
    # Not yet established (heading east, 45 deg off the bearing): the leg course is used.
    sw_app.update(p, 0.0)
    assert sw_app.radius == pytest.approx(R_MIN)


def test_lead_distance_is_added_only_where_there_is_a_turn():
    a, b = np.array([0.0, 0, 0]), np.array([3000.0, 0, 0])
    turn, straight = np.array([3000.0, 3000, 0]), np.array([6000.0, 0, 0])
    assert switch_distance(a, b, turn, R_MIN, PARAMS, lead=225.0) == pytest.approx(R_MIN + 225)
    assert switch_distance(a, b, straight, R_MIN, PARAMS, lead=225.0) == PARAMS.acceptance_radius


def test_known_bank_lag_switches_earlier_and_removes_the_overshoot(repo_root):
    # A plant that rolls with tau = 0.5 s: told the lag, the guidance switches 3 tau of
    # ground speed earlier and the lagging roll-in still turns inside both corners.
    from liepc_guidance.tools.bench.quality import turn_overshoots
    from sim_node.plant import PlantParams

    mission = load_mission_file(str(repo_root / "config/missions/waypoints_three.yaml"), R_MIN)
    overshoot = {}
    for lag in (0.0, 0.5):
        # The switching rule itself, with the law of main before issue 13 (flyable off):
        # the flyable defaults overshoot this paper route by ~180 m with the lag (see
        # docs/GUIDANCE.md, "where we lose").
        config = GuidanceConfig(model="planar", bank_lag=lag, flyable=FlyableParams.off())
        result = simulate(mission, config, np.zeros(5), 200.0, plant=PlantParams(bank_tau=0.5))
        assert result.completed and result.waypoints_reached() == 3
        overshoot[lag] = max(turn_overshoots(mission, result, math.radians(5.0)))
    assert overshoot[0.0] > 100.0       # unaware of the lag: swings out by ~170 m
    assert overshoot[0.5] < 5.0         # measured 0.0 m


def test_px4_altitude_acceptance_waits_for_the_altitude():
    """NAV_FW_ALT_RAD: horizontally inside the radius is not enough 50 m below the waypoint."""
    wps = np.array([[1000.0, 0.0, 100.0], [1000.0, 3000.0, 100.0]])
    params = SwitchParams(acceptance_radius=200.0, variable_range=False,
                          altitude_acceptance=10.0)
    sw = WaypointSwitcher(wps, np.zeros(3), 400.0, params)
    assert sw.update(np.array([950.0, 0.0, 50.0])) is None
    assert sw.update(np.array([960.0, 0.0, 95.0])) == EventKind.WAYPOINT_REACHED
    # The 3D rule (None) would have taken the first point: 71 m < 200 m.
    sw3 = WaypointSwitcher(wps, np.zeros(3), 400.0, replace(params, altitude_acceptance=None))
    assert sw3.update(np.array([950.0, 0.0, 50.0])) == EventKind.WAYPOINT_REACHED


def test_a_fly_by_waypoint_flown_over_counts_within_the_roll_tolerance():
    """A fly-by waypoint flown over counts within one roll time constant of flight.

    The mission's own fly-over waypoints need the acceptance radius; a fly-by one that the
    guidance flies over (its turn cannot be flown by) counts within ``fly_by_tolerance``.
    """
    b = np.array([3000.0, 0.0, 0.0])
    route = np.array([b, [0.0, 300.0, 0.0]])
    # a straight pass 120 m abeam of B, heading east
    path = [np.array([x, 120.0, 0.0]) for x in np.arange(0.0, 6000.0, 10.0)]

    def first_event(strict):
        sw = WaypointSwitcher(route, np.zeros(3), R_MIN, PARAMS, fly_over=(True, False),
                              strict=strict)
        sw.fly_by_tolerance = 300.0   # an f16: 150 m/s x 2 s
        return next(((k, e) for k, p in enumerate(path) if (e := sw.update(p))), None)

    k, event = first_event(strict=(False, False))
    assert event is EventKind.WAYPOINT_REACHED
    assert math.hypot(*(path[k][:2] - b[:2])) < 300.0
    # strict (the mission said fly-over): 120 m is a miss, and it is not passed by either
    assert first_event(strict=(True, False)) is None
    # the default: every fly-over waypoint is strict
    sw = WaypointSwitcher(route, np.zeros(3), R_MIN, PARAMS, fly_over=(True, False))
    sw.fly_by_tolerance = 300.0
    assert not any(sw.update(p) for p in path)

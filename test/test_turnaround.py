"""Turn planning on waypoint legs (core/turnaround.py).

Geometry against brute force, and closed-loop flights of issue 13's turn scenarios with
the default configuration.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from turn_cases import (
    assert_plans_agree,
    exhaustive_plan,
    plain_next_cost,
    random_geometries,
)

from liepc_guidance.core.dubins import dubins_length, dubins_paths, dubins_words, word_moves
from liepc_guidance.core.events import EventKind
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.turn_overshoot import beyond as _beyond
from liepc_guidance.core.turn_overshoot import overshoot as _overshoot
from liepc_guidance.core.turn_overshoot import walk as _walk
from liepc_guidance.core.turnaround import (
    OVERSHOOT_WEIGHT,
    TurnGeometry,
    fly_over_flags,
    plan_turn,
    turn_toward,
)
from liepc_guidance.core.types import FlyableParams
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly, turn_overshoots

RHO = 486.0
BEST = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")


def _dense(pose, moves, step: float = 1.0) -> np.ndarray:
    """Points of the path every ``step`` m (brute force)."""
    path = SegmentPath(pose[0], pose[1], pose[2], moves, closed=False)
    return np.array([(p.x, p.y) for p in (path.pose(s) for s in
                                         np.arange(0.0, path.length + step, step))])


def _beyond_dense(points: np.ndarray, b, c, side: float) -> float:
    u = (np.asarray(c[:2]) - b[:2]) / np.linalg.norm(np.asarray(c[:2]) - b[:2])
    d = points - b[:2]
    return max(0.0, float(np.max(-side * (u[0] * d[:, 1] - u[1] * d[:, 0]))))


@pytest.mark.parametrize("goal", [(1000.0, 300.0, 2.0), (-200.0, 100.0, -2.5),
                                  (50.0, 900.0, math.pi), (3000.0, 0.0, 0.0)])
def test_every_dubins_word_ends_at_the_goal_and_the_shortest_is_dubins_length(goal):
    start = (10.0, -20.0, 0.3)
    words = dubins_paths(start, goal, RHO)
    assert words
    for _, length, moves in words:
        path = SegmentPath(*start, moves, closed=False)
        end = path.pose(path.length)
        assert math.hypot(end.x - goal[0], end.y - goal[1]) < 1e-6
        assert abs(math.remainder(end.psi - goal[2], 2 * math.pi)) < 1e-9
        assert path.length == pytest.approx(length, rel=1e-9)
    assert min(w[1] for w in words) == pytest.approx(dubins_length(start, goal, RHO))


def test_dubins_words_are_the_paths_with_their_moves_made_later():
    rng = np.random.default_rng(11)
    for _ in range(30):
        start = (*rng.uniform(-1000.0, 1000.0, 2), float(rng.uniform(-math.pi, math.pi)))
        goal = (*rng.uniform(-1000.0, 1000.0, 2), float(rng.uniform(-math.pi, math.pi)))
        words = [(w, length, word_moves(w, lengths, RHO))
                 for w, length, lengths in dubins_words(start, goal, RHO)]
        assert words == dubins_paths(start, goal, RHO)


def test_sampled_overshoot_matches_a_dense_brute_force():
    rng = np.random.default_rng(3)
    b, c = np.array([0.0, 0.0]), np.array([-3000.0, 200.0])
    for _ in range(40):
        start = (float(rng.uniform(-500, 500)), float(rng.uniform(-500, 500)),
                 float(rng.uniform(-math.pi, math.pi)))
        goal = (float(rng.uniform(-3000, 0)), float(rng.uniform(-800, 800)),
                float(rng.uniform(-math.pi, math.pi)))
        for _, _, moves in dubins_paths(start, goal, RHO):
            points, _ = _walk(start, moves)
            for side in (1.0, -1.0):
                sampled = _beyond(points, b, c, side)
                dense = _beyond_dense(_dense(start, moves), b, c, side)
                # 10 deg arc sampling: at most rho (1 - cos 5 deg) = 1.9 m short.
                assert dense - 2.0 <= sampled <= dense + 1.0  # dense: 1 m steps


def test_turn_toward_heads_at_the_target_and_ends_on_it():
    for target in ([2000.0, 500.0], [0.0, 300.0], [-1500.0, -40.0], [100.0, -2000.0]):
        pose = (0.0, 0.0, 0.0)
        moves = turn_toward(pose, np.array(target), RHO)
        _, end = _walk(pose, moves)
        assert math.hypot(end[0] - target[0], end[1] - target[1]) < 1e-6
        if moves[-1][0] == "line":  # the straight points at the target
            bearing = math.atan2(target[1] - (end[1] - moves[-1][1] * math.sin(end[2])),
                                 target[0] - (end[0] - moves[-1][1] * math.cos(end[2])))
            assert abs(math.remainder(bearing - end[2], 2 * math.pi)) < 1e-6


def test_fly_over_flags_mark_turns_that_cannot_be_flown_by():
    r = 404.6
    cap = 0.5
    hairpin = np.array(scenarios._hairpin(), dtype=float)
    assert fly_over_flags(np.zeros(3), hairpin, r, cap, math.radians(120)) == (
        True, True, False)
    sharp = np.array(scenarios.SHARP_ROUTE, dtype=float)  # 90, 117, 149, 134 deg
    assert fly_over_flags(np.zeros(3), sharp, r, cap, math.radians(120)) == (
        False, False, True, True, False)
    assert fly_over_flags(np.zeros(3), sharp, r, cap, math.pi) == (False,) * 5
    short = np.array(scenarios.SHORT_LEGS, dtype=float)  # anticipation R > half a leg
    assert fly_over_flags(np.zeros(3), short, r, cap, math.pi) == (True,) * 6 + (False,)
    # The mission's own fly-over waypoints stay fly-over.
    assert fly_over_flags(np.zeros(3), sharp, r, cap, math.pi, (True,) + (False,) * 4)[0]


def test_a_waypoint_higher_than_the_leg_in_can_climb_to_is_flown_over():
    r, cap, gamma = 404.6, 0.5, math.radians(5.0)
    # 90 deg turns that fit fly-by; the second waypoint is 1000 m up after a 1000 m leg
    # (87 m at 5 deg): its fly-by switch came 359 m below it (the switch distance is 3D)
    climb = np.array([[2000.0, 0, 0], [2000.0, 1000, 1000], [4000.0, 1000, 1000],
                      [4000.0, 3000, 1000]])
    assert fly_over_flags(np.zeros(3), climb, r, cap, math.radians(120)) == (False,) * 4
    assert fly_over_flags(np.zeros(3), climb, r, cap, math.radians(120), climb=gamma) == (
        False, True, False, False)
    # a climb the leg in can make (80 m over 1000 m at 5 deg: 87 m) stays fly-by
    gentle = climb.copy()
    gentle[1:, 2] = 80.0
    assert fly_over_flags(np.zeros(3), gentle, r, cap, math.radians(120),
                          climb=gamma) == (False,) * 4


def _reversal_geometry():
    wps = np.array([[5000.0, 0, 0], [0.0, 0, 0], [0.0, 3000, 0]])
    # The 90 deg turn at C is flown by: the plan joins the leg before C's anticipation.
    return TurnGeometry(wps[1], wps[0], np.zeros(3), wps[2], wps[0], False,
                        anticipation=RHO / 1.2)


def test_a_reversal_is_planned_as_a_turn_around_that_joins_the_leg_from_the_inside():
    geo = _reversal_geometry()
    pose = (4950.0, 0.0, 0.0)
    plan = plan_turn(pose, geo, RHO)
    end = plan.pose(plan.length)
    # Ends on the new leg (y = 0), with its course (west), before the next waypoint.
    assert abs(end.y) < 1e-6 and 0.0 < end.x < 5000.0
    assert abs(math.remainder(end.psi - math.pi, 2 * math.pi)) < 1e-9
    points = np.array([(p.x, p.y) for p in (plan.pose(s) for s in
                                           np.arange(0.0, plan.length, 1.0))])
    # The side of A (on the line) is the left of B->C: the plan never goes north of it.
    assert points[:, 1].max() < 1e-6
    # Brute force over the join point (every 10 m of the leg), every Dubins word: no
    # path that stays inside is much shorter than the plan.
    best = math.inf
    for x in np.arange(4990.0, geo.anticipation + RHO, -10.0):
        for _, length, moves in dubins_paths(pose, (float(x), 0.0, math.pi), RHO):
            if _dense(pose, moves, 5.0)[:, 1].max() < 1.0:
                best = min(best, length + x)  # + the leg flown from the join to C
    assert plan.length + end.x <= best * 1.15


def _exhaustive_plan(pose, geo: TurnGeometry, rho: float) -> list[tuple] | None:
    """The first least-cost candidate, every candidate's cost measured in full."""
    return exhaustive_plan(pose, geo, rho, lambda heading: plain_next_cost(geo, heading, rho))


def test_pruned_planner_is_the_exhaustive_search():
    # The planner takes candidates cheapest first and measures the cost after W and the
    # overshoot only where they can still win: the same plan as measuring them all.
    for pose, geo in random_geometries(25, seed=3):
        assert_plans_agree(plan_turn(pose, geo, RHO), pose, _exhaustive_plan(pose, geo, RHO))


def test_overshoot_walk_is_the_sampled_overshoot_and_stops_at_its_limit():
    rng = np.random.default_rng(5)
    for _ in range(50):
        pose = (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
        goal = (*rng.uniform(-2000.0, 2000.0, 2), float(rng.uniform(-math.pi, math.pi)))
        lines = [(np.zeros(3), np.array([1000.0, 500.0, 0.0]), 1.0),
                 (np.array([0.0, 300.0, 0.0]), np.array([-800.0, 900.0, 0.0]), -1.0)]
        for _, _, moves in dubins_paths(pose, goal, RHO):
            points, _ = _walk(pose, moves)
            full = sum(_beyond(points, *line) for line in lines)
            assert _overshoot(pose, moves, lines, OVERSHOOT_WEIGHT) == full  # the same floats
            if full > 0.0:
                assert _overshoot(pose, moves, lines, OVERSHOOT_WEIGHT, 10.0,
                                  10.0 + OVERSHOOT_WEIGHT * full) \
                    == math.inf
                assert _overshoot(pose, moves, lines, OVERSHOOT_WEIGHT, 10.0,
                                  math.nextafter(10.0 + OVERSHOOT_WEIGHT * full, math.inf)) \
                    == full


def test_a_plain_turn_to_the_next_leg_would_overshoot_by_the_turn_diameter():
    # What the carrot does after the reversal: turn at once towards C.
    geo = _reversal_geometry()
    pose = (4950.0, 0.0, 0.0)
    moves = turn_toward(pose, geo.after, RHO)
    points, _ = _walk(pose, moves)
    assert _beyond(points, geo.previous, geo.target, 1.0) > 1.9 * RHO


def _flight(name: str, **changes):
    scenario = replace(scenarios.select([name])[0], **changes)
    mission, result, config = fly(scenario, BEST)
    left = [e for _, e in result.events if e.kind.is_waypoint]
    return mission, result, config, left


@pytest.mark.parametrize("name", ["hairpin_175", "reversal_180", "abeam_waypoint",
                                  "short_legs"])
def test_turn_scenarios_visit_every_waypoint_and_overshoot_at_most_50_m(name):
    mission, result, config, left = _flight(name)
    total = sum(len(leg.waypoints) for leg in mission.legs)
    assert result.completed and len(left) == total
    assert all(e.kind.counts_as_reached for e in left), [str(e) for e in left]
    # Fly-over waypoints are reached within the acceptance radius; nothing is "switched"
    # kilometres away (the 2.5 km of the hairpin before).
    over = [e for e in left if e.kind is EventKind.WAYPOINT_REACHED]
    assert over and max(e.closest_approach for e in over) < 50.0
    assert max(turn_overshoots(mission, result, config.params.gamma_max)) <= 50.0


def test_the_first_turn_in_wind_and_lag_is_not_a_teardrop_loop():
    # waypoints_three_wind: the teardrop rule (1.3 R margin) looped at the first waypoint
    # (667 m overshoot); without it the turn is a plain fly-by.
    mission, result, config, left = _flight("waypoints_three_wind")
    assert all(e.kind.counts_as_reached for e in left)
    assert max(turn_overshoots(mission, result, config.params.gamma_max)) <= 50.0


def test_the_papers_law_keeps_its_switching():
    assert FlyableParams.off().turn_planning is False
    config = scenarios.paper_config("planar")
    assert config.flyable.turn_planning is False


@pytest.mark.slow
@pytest.mark.parametrize("name,changes", [
    ("route_sharp", {}), ("route_sharp", {"bank_tau": 0.5}),
    ("waypoints_three", {"bank_tau": 0.5}), ("hairpin_175", {"bank_tau": 0.5}),
    ("reversal_180", {"bank_tau": 0.5}), ("short_legs", {"bank_tau": 0.5}),
    ("route_tailwind_5", {}), ("route_tailwind", {}), ("route_tailwind_20", {}),
    ("hairpin_175", {"wind": (15.0, 0.0)}), ("hairpin_175", {"wind": (-15.0, 0.0)}),
    ("reversal_180", {"wind": (0.0, 15.0)}), ("route_sharp_wind", {}),
])
def test_turns_with_lag_and_wind_overshoot_at_most_50_m(name, changes):
    mission, result, config, left = _flight(name, **changes)
    assert result.completed
    assert all(e.kind.counts_as_reached for e in left), [str(e) for e in left]
    assert max(turn_overshoots(mission, result, config.params.gamma_max)) <= 50.0


def test_a_plan_is_not_dropped_when_the_aircraft_trails_the_led_state():
    """The law samples the plan at its led state, the cross-track is the aircraft's.

    On the f16 the aircraft trails the led state by ~170 m; with one progress tracker for
    both, the aircraft's projection fell behind the 100 m back window and the search
    jumped to a far segment (route_sharp: the plan after waypoint 1 dropped at once).
    """
    from liepc_guidance.core.planned_turn import PlannedTurn
    from liepc_guidance.core.waypoint_reference import WaypointReference

    moves = [("arc", 1300.0, -4.0), ("line", 3000.0), ("arc", 1300.0, -2.0)]
    plan = SegmentPath(0.0, 0.0, 0.0, moves, closed=False)
    ref = WaypointReference(np.array([0.0, 5000.0, 0.0]), np.array([0.0, 0.0, 0.0]),
                            math.radians(5.0), 150.0)
    target = PlannedTurn(plan, ref, 150.0)
    for s in np.arange(0.0, 1500.0, 3.0):
        led = plan.pose(s)
        trail = plan.pose(max(0.0, s - 170.0))
        behind = np.array([trail.x, trail.y, 0.0]) if s >= 170.0 else \
            np.array([s - 170.0, 0.0, 0.0])   # behind the plan's start, on its tangent
        sample = target.sample(0.0, np.array([led.x, led.y, 0.0]))
        assert not target.finished
        assert math.dist(sample.q_values()[:2], (led.x, led.y)) < 1.0
        assert target.cross_track(behind) < 1.0 + max(0.0, 170.0 - s)


def test_a_short_last_leg_is_not_joined_by_a_full_loop():
    """A last leg shorter than 1.5 plan radii: the plan may end at its waypoint.

    Its only join station is the leg's start, just flown over; the plan used to be a full
    loop back to it (kinematic short_legs: 3088 m to a waypoint 600 m away).
    """
    geo = TurnGeometry(np.array([600.0, 0.0]), np.array([0.0, 0.0]), np.array([0.0, -600.0]),
                       None, np.array([0.0, 0.0]), False, free_last=True)
    plan = plan_turn((0.0, 10.0, math.radians(20.0)), geo, 580.0)   # turning onto it
    end = plan.pose(plan.length)
    assert math.dist((end.x, end.y), (600.0, 0.0)) < 1e-6
    assert plan.length < 2.0 * 600.0

"""The approach plans' overshoot counted from the reach (core/turn_reach.py, finish12).

Checked against an independent dense sampling of the same path (core.references'
SegmentPath), and the planner with ``reach`` against the exhaustive search.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from turn_cases import (
    assert_plans_agree,
    exhaustive_plan,
    plain_next_cost,
    random_geometries,
)

from liepc_guidance.core.dubins import dubins_paths
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.turn_overshoot import beyond as _beyond
from liepc_guidance.core.turn_overshoot import walk as _walk
from liepc_guidance.core.turn_reach import (
    REACH_OVERSHOOT_WEIGHT,
    REACH_STEP,
    path_points,
    reach_overshoot,
)
from liepc_guidance.core.turnaround import (
    TurnGeometry,
    _side,
    plan_turn,
)

RHO = 486.0


def _random_paths(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        pose = (*rng.uniform(-500.0, 500.0, 2), float(rng.uniform(-math.pi, math.pi)))
        goal = (*rng.uniform(-2500.0, 2500.0, 2), float(rng.uniform(-math.pi, math.pi)))
        for _, _, moves in dubins_paths(pose, goal, RHO):
            if moves:
                yield pose, goal, moves


def _dense(pose, moves, ds: float = 0.05) -> np.ndarray:
    path = SegmentPath(pose[0], pose[1], pose[2], moves, closed=False)
    out = []
    for s in np.arange(0.0, path.length + ds, ds):
        p = path.pose(min(float(s), path.length))
        out.append((p.x, p.y))
    return np.array(out)


def test_path_points_follow_the_path_at_most_a_step_apart():
    for pose, _, moves in _random_paths(6, seed=1):
        pts = path_points(pose, moves)
        path = SegmentPath(pose[0], pose[1], pose[2], moves, closed=False)
        gaps = np.hypot(*np.diff(pts, axis=0).T)
        assert gaps.max() <= REACH_STEP + 1e-9
        for x, y in pts[:: max(1, len(pts) // 40)]:
            assert path.nearest(float(x), float(y))[1] < 1e-6  # on the path
        end = path.pose(path.length)
        assert math.hypot(pts[-1, 0] - end.x, pts[-1, 1] - end.y) < 1e-6
        assert len(pts) >= path.length / REACH_STEP


def test_reach_overshoot_is_the_densely_sampled_one():
    rng = np.random.default_rng(2)
    count = 0
    for pose, goal, moves in _random_paths(8, seed=4):
        w = np.array([goal[0], goal[1], 0.0])   # the path ends at w, as a plan does
        n = w + np.append(rng.uniform(-2000.0, 2000.0, 2), 0.0)
        side = float(rng.choice([-1.0, 1.0]))
        reach = float(rng.uniform(30.0, 300.0))
        pts = _dense(pose, moves)
        first = np.flatnonzero(np.hypot(pts[:, 0] - w[0], pts[:, 1] - w[1]) < reach)[0]
        u = (n[:2] - w[:2]) / np.linalg.norm(n[:2] - w[:2])
        rest = pts[first:] - w[:2]
        brute = max(0.0, float((-side * (u[0] * rest[:, 1] - u[1] * rest[:, 0])).max()))
        got = reach_overshoot(pose, moves, w, n, side, reach)
        # The first sample inside the disk is up to a step later than the dense one's.
        assert brute - REACH_STEP - 1e-6 <= got <= brute + 1e-6
        count += got > 0.0
    assert count > 3  # the cases did reach beyond the line


def test_a_path_beyond_the_line_only_before_the_reach_has_none():
    # Hairpin: the approach swings out beyond W->N and is back on the inside within 50 m.
    w, n = np.array([5000.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0])
    moves = [("line", 1000.0), ("arc", 400.0, -math.pi)]   # from the far side, clockwise
    pose = (4000.0, 800.0, 0.0)                            # ends at (5000, 0) heading west
    points, end = _walk(pose, moves)
    assert math.hypot(end[0] - w[0], end[1] - w[1]) < 1e-6
    # side +1: the path belongs left of W->N (west), i.e. south; it comes from the north.
    assert _beyond(points, w, n, 1.0) > 799.0              # the whole path: 800 m beyond
    beyond_reach = reach_overshoot(pose, moves, w, n, 1.0, 50.0)
    # Within 50 m of W the arc (centre (5000, 400)) is at most 400 (1 - cos(50 / 400))
    # = 3.1 m north of the line.
    assert 2.5 < beyond_reach < 3.2


def _exhaustive_plan(pose, geo: TurnGeometry, rho: float) -> list[tuple] | None:
    """Every candidate measured in full, the after-line judged from the reach on."""
    side = _side(geo.origin, geo.target, geo.after)
    return exhaustive_plan(
        pose, geo, rho, lambda heading: plain_next_cost(geo, heading, rho),
        lambda p, moves: REACH_OVERSHOOT_WEIGHT * reach_overshoot(p, moves, geo.target,
                                                                  geo.after, side, geo.reach))


def test_planner_with_a_reach_is_the_exhaustive_search():
    checked = 0
    for pose, geo in random_geometries(30, seed=11):
        if geo.join:
            continue
        geo = replace(geo, reach=50.0)
        checked += assert_plans_agree(plan_turn(pose, geo, RHO), pose,
                                      _exhaustive_plan(pose, geo, RHO))
    assert checked >= 5

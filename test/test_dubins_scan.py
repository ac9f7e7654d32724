"""The loiter scans' numpy prefilter (core.dubins_scan) makes the exhaustive scans' choice."""

import math
import random

import numpy as np
import pytest

from liepc_guidance.core import dubins_scan
from liepc_guidance.core.dubins import (
    RollLimits,
    dubins_length,
    dubins_paths,
    flyable_join,
    two_arc_join,
    without_slivers,
)
from liepc_guidance.core.references import LoiterReference, SegmentPath

R = 800.0
PATHS = [SegmentPath(R, 0.0, math.pi / 2, [("arc", R, 2 * math.pi)], True),
         SegmentPath(R, 0.0, -math.pi / 2, [("arc", R, -2 * math.pi)], True),
         SegmentPath(0.0, -R, 0.0, [("line", 2000.0), ("arc", R, math.pi), ("line", 2000.0),
                                    ("arc", R, math.pi)], True),
         SegmentPath(0.0, 0.0, 0.3, [("arc", 500.0, 2 * math.pi - 0.6), ("line", 300.0),
                                     ("arc", 500.0, -(2 * math.pi - 0.6)), ("line", 300.0)],
                     True)]
ROLL = RollLimits(200.0, 9.81, math.radians(25.0))


def _entry(path, pose, rho, samples=360):
    """The exhaustive Dubins entry scan (LoiterReference.dubins_entry before the filter)."""
    best_s, best_len = 0.0, math.inf
    for i in range(samples):
        p = path.pose(path.length * i / samples)
        length = dubins_length(pose, (p.x, p.y, p.psi), rho)
        if length < best_len:
            best_s, best_len = path.length * i / samples, length
    return best_s - best_len, best_len


def _flyable(start, path, rho, roll, start_kappa, samples=360):
    """The exhaustive flyable_join (every word and two-arc join to every pose)."""
    best, best_cost = [], math.inf
    for i in range(samples):
        p = path.pose(path.length * i / samples)
        goal = (p.x, p.y, p.psi)
        joins = [(length, moves) for _, length, moves in dubins_paths(start, goal, rho)]
        joins += [j for j in (two_arc_join(start, goal, rho, s) for s in (1.0, -1.0)) if j]
        for length, moves in joins:
            cost = length / roll.speed + roll.roll_time(moves, start_kappa, p.kappa, rho)
            if cost < best_cost:
                best, best_cost = moves, cost
    return without_slivers(best, rho, start_kappa)


def _poses(seed, count):
    rng = random.Random(seed)
    for _ in range(count):
        path = rng.choice(PATHS)
        if rng.random() < 0.3:   # on the pattern: exact tangents, reversed headings
            p = path.pose(rng.random() * path.length)
            pose = (p.x + rng.choice([0.0, 1e-9, 5.0]), p.y,
                    p.psi + rng.choice([0.0, math.pi, 1e-12]))
        else:
            pose = (rng.uniform(-4000, 4000), rng.uniform(-4000, 4000), rng.uniform(-4, 4))
        yield path, pose, rng.choice([R, 1.1 * R, 300.0, 1000.0]), rng.choice(
            [0.0, 1 / 900.0, -1 / 700.0])


@pytest.mark.parametrize("seed", [0, 1])
def test_filtered_scans_choose_as_the_exhaustive_scans(seed):
    for path, pose, rho, kappa in _poses(seed, 12):
        ref = LoiterReference(path, 0.0, 200.0, phase="path")
        assert ref.dubins_entry(pose, rho) == _entry(path, pose, rho)
        assert flyable_join(pose, path, rho, ROLL, start_kappa=kappa) == _flyable(
            pose, path, rho, ROLL, kappa)


def test_bounds_are_below_the_exact_costs():
    path = PATHS[2]
    goals = dubins_scan.pattern_samples(path, 90)
    assert dubins_scan.pattern_samples(path, 90) is goals   # once per path
    bound = dubins_scan.RollBound(ROLL.speed, ROLL.gravity, 1.0 / ROLL.bank_rate_max, 0.02)
    for _, pose, rho, kappa in _poses(3, 6):
        entry = dubins_scan.entry_bounds(pose, goals, rho)
        joins = dubins_scan.join_cost_bounds(pose, goals, rho, bound, kappa)
        for i, p in enumerate(goals.poses):
            assert entry[i] <= dubins_length(pose, p[:3], rho)
            exact = [length / ROLL.speed + ROLL.roll_time(m, kappa, p.kappa, rho)
                     for _, length, m in dubins_paths(pose, p[:3], rho)]
            exact += [j[0] / ROLL.speed + ROLL.roll_time(j[1], kappa, p.kappa, rho)
                      for j in (two_arc_join(pose, p[:3], rho, s) for s in (1.0, -1.0)) if j]
            assert joins[i] <= min(exact)


def test_candidates_keep_every_goal_that_may_be_cheapest():
    bounds = np.array([3.0, 1.0, np.nan, 1.0, 5.0])
    costs = [3.5, 2.0, 9.0, 1.5, 6.0]
    planned = dubins_scan.candidates(bounds, lambda i: costs[i], float)
    # the NaN bound is planned first; 3.0 > 1.5 stops the search
    assert [i for i, _ in planned] == [1, 2, 3]

"""The loiter join's arrival ramp (core.join_ramp).

The ramp's start pose runs back along the ramp to the pattern pose it ends at; the f16's
join from outside its circle at the bank limit arrives on the ramp and ends tangent on the
circle; without a rate limit the join is flyable_join's.
"""

from __future__ import annotations

import math
import random

import pytest

from liepc_guidance.core.dubins import (
    RollLimits,
    dubins_paths,
    flyable_join,
    two_arc_join,
    without_slivers,
)
from liepc_guidance.core.join_ramp import (
    RAMP_MIN_BANK,
    against,
    open_end,
    ramp_length,
    ramp_shape,
    ramp_start,
    ramped_join,
)
from liepc_guidance.core.references import pattern_path

V, G = 150.0, 9.81 * 0.845
ROLL = RollLimits(V, G, math.radians(25.0), 1.75)


def circle(radius: float, sign: float = 1.0):
    return pattern_path("circle", (0.0, 0.0), radius, 0.0, 0.0, clockwise=sign < 0)


@pytest.mark.parametrize("kappa", [1e-3, -1e-3, 4e-3])
def test_ramp_start_runs_the_ramp_back_to_its_goal(kappa):
    length = ramp_length(kappa, ROLL, 1.8)
    moves, end = ramp_shape(kappa, length)
    goal = (300.0, -200.0, 0.7)
    assert open_end(ramp_start(goal, end), list(moves)) == pytest.approx(goal, abs=1e-6)
    # 70 deg / 25 deg/s + 1.8 s at 150 m/s for the f16's circle at its limit
    if kappa == 1e-3:
        bank = math.atan(V * V * kappa / G)
        assert length == pytest.approx(V * (bank / math.radians(25.0) + 1.8))


def test_the_f16_from_outside_arrives_on_a_ramp_tangent_to_its_circle():
    path = circle(1000.0)
    start = (3500.0, 0.0, math.pi / 2.0)
    moves = ramped_join(start, path, 988.0, ROLL, 1.8, samples=120)
    assert moves != flyable_join(start, path, 988.0, ROLL, samples=120)
    x, y, psi = open_end(start, moves)
    assert math.hypot(x, y) == pytest.approx(1000.0, abs=1.0)
    assert math.cos(psi - (math.atan2(y, x) + math.pi / 2.0)) == pytest.approx(1.0, abs=1e-4)
    last = moves[-8:]
    assert all(m[0] == "arc" and m[2] > 0 for m in last)
    assert [1.0 / m[1] for m in last] == sorted(1.0 / m[1] for m in last)


def test_no_rate_limit_no_ramp():
    path = circle(1000.0)
    start = (3500.0, 0.0, math.pi / 2.0)
    roll = RollLimits(V, G, 0.0)
    assert ramped_join(start, path, 988.0, roll, 1.8, samples=60) == \
        flyable_join(start, path, 988.0, roll, samples=60)


def test_a_turn_against_the_pattern_is_a_reversal():
    assert against([("arc", 988.0, -1.0)], 1e-3, 988.0)
    assert not against([("arc", 988.0, -1.0), ("line", 100.0)], 1e-3, 988.0)
    assert not against([("arc", 988.0, 1.0), ("arc", 988.0, -1e-4)], 1e-3, 988.0)


def _exhaustive(start, path, rho, roll, lag, samples, start_kappa):
    """ramped_join before its prefilter: every ramp start planned exactly."""
    plain = flyable_join(start, path, rho, roll, samples, start_kappa)
    end = open_end(start, plain)
    goal_kappa = path.pose(path.nearest(end[0], end[1])[0]).kappa
    length = sum(abs(m[1] * m[2]) if m[0] == "arc" else m[1] for m in plain)
    best = plain
    best_cost = length / roll.speed + roll.roll_time(plain, start_kappa, goal_kappa, rho)
    for i in range(samples):
        p = path.pose(path.length * i / samples)
        if abs(math.atan(roll.speed ** 2 * p.kappa / roll.gravity)) < RAMP_MIN_BANK:
            continue
        ramp_m = ramp_length(p.kappa, roll, lag)
        ramp, shape_end = ramp_shape(p.kappa, ramp_m)
        pre = ramp_start((p.x, p.y, p.psi), shape_end)
        joins = [(n, m) for _, n, m in dubins_paths(start, pre, rho)]
        joins += [j for j in (two_arc_join(start, pre, rho, s) for s in (1.0, -1.0)) if j]
        for n, moves in joins:
            if against(moves, p.kappa, rho):
                continue
            cost = (n + ramp_m) / roll.speed + roll.roll_time(moves, start_kappa, 0.0, rho)
            if cost < best_cost:
                best, best_cost = without_slivers(moves, rho, start_kappa) + list(ramp), cost
    return best


PATTERNS = [circle(1000.0), circle(1500.0, -1.0),
            pattern_path("racetrack", (0.0, 0.0), 1200.0, 3000.0, 0.4, False),
            pattern_path("figure8", (0.0, 0.0), 1100.0, 4000.0, -0.7, True)]


@pytest.mark.parametrize("seed", [0, 1])
def test_the_prefiltered_ramp_scan_chooses_as_the_exhaustive_one(seed):
    rng = random.Random(seed)
    for _ in range(10):
        path = rng.choice(PATTERNS)
        if rng.random() < 0.3:   # on or next to the pattern, either way round
            p = path.pose(rng.random() * path.length)
            start = (p.x + rng.choice([0.0, 5.0, -300.0]), p.y,
                     p.psi + rng.choice([0.0, math.pi]))
        else:
            start = (rng.uniform(-6000, 6000), rng.uniform(-6000, 6000), rng.uniform(-4, 4))
        kappa = rng.choice([0.0, 1 / 1200.0, -1 / 2000.0])
        rho = rng.choice([988.0, 1100.0])
        assert ramped_join(start, path, rho, ROLL, 1.8, 120, kappa) == \
            _exhaustive(start, path, rho, ROLL, 1.8, 120, kappa)

"""Curvature ramps on planned turns (core/turnaround_ramps.py, core/turnaround.py).

Geometry against the poses it must join (every ramped word walked to its end), the
curvature steps a lagging bank must follow, and the ramped planner against the exhaustive
search of the ramped candidates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from turn_cases import exhaustive_best, exhaustive_next_cost, random_geometries

from liepc_guidance.core.clothoid import TRANSITION_STEPS, transition_offsets
from liepc_guidance.core.dubins import dubins_words
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.turn_overshoot import walk as _walk
from liepc_guidance.core.turnaround import (
    TurnGeometry,
    _length,
    _next_cost,
    _toward,
    plan_turn,
    scored_plan,
)
from liepc_guidance.core.turnaround_ramps import Ramps

RHO = 530.0
RAMP = 300.0   # 4 tau V at 150 m/s, tau = 0.5 s (route_sharp with the lag)


def _curvatures(moves: list[tuple]) -> list[float]:
    return [0.0 if m[0] == "line" else math.copysign(1.0, m[2]) / m[1] for m in moves]


def _poses(rng, count: int):
    for _ in range(count):
        start = (*rng.uniform(-500.0, 500.0, 2), float(rng.uniform(-math.pi, math.pi)))
        goal = (*rng.uniform(-3000.0, 3000.0, 2), float(rng.uniform(-math.pi, math.pi)))
        yield tuple(float(v) for v in start), tuple(float(v) for v in goal)


@pytest.mark.parametrize("side", [0.0, 1.0, -1.0])
def test_ramped_words_end_at_the_goal_with_small_curvature_steps(side):
    ramps = Ramps(RHO, RAMP, side)
    rng = np.random.default_rng(7)
    count = 0
    for start, goal in _poses(rng, 60):
        for word, _, lengths in dubins_words(ramps.virtual_start(start),
                                             ramps.virtual_end(goal), ramps.plan_radius):
            moves = ramps.moves(word, lengths)
            if moves is None:
                continue
            count += 1
            assert ramps.length(word, lengths) == pytest.approx(_length(moves), rel=1e-9)
            _, end = _walk(start, moves)
            assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 1e-6
            assert abs(math.remainder(end[2] - goal[2], 2.0 * math.pi)) < 1e-9
            kappa = _curvatures(moves)
            # From the start's curvature (the plan's when in a turn) to wings level at the
            # end: no step larger than one stair of a ramp into the plan circle.
            steps = np.abs(np.diff([side / RHO, *kappa, 0.0]))
            assert steps.max() <= 1.0 / (TRANSITION_STEPS * RHO) * (1.0 + 1e-9)
            if side != 0.0:
                assert moves[0][0] == "arc" and moves[0][1] == RHO
                assert math.copysign(1.0, moves[0][2]) == side
    assert count > 60


def test_ramped_turns_eat_along_of_each_straight_and_sit_across_from_the_centre():
    # A 90 deg left turn between two long straights: the plain arc of radius ``across``
    # is replaced by ramp-arc-ramp starting ``along`` earlier.
    along, across, turn = transition_offsets(RHO, RAMP)
    ramps = Ramps(RHO, RAMP)
    moves = ramps.moves("LSL", (math.pi / 2.0, 2000.0 / across, 0.0))
    assert moves[0][0] == "arc"  # the ramp starts at the start: its first straight eaten
    arcs = [m for m in moves if m[0] == "arc"]
    assert len(arcs) == 2 * TRANSITION_STEPS + 1
    assert sum(m[2] for m in arcs) == pytest.approx(math.pi / 2.0)
    assert arcs[TRANSITION_STEPS] == ("arc", RHO, pytest.approx(math.pi / 2.0 - 2.0 * turn))
    lines = [m[1] for m in moves if m[0] == "line"]
    assert lines == [pytest.approx(2000.0 - along), pytest.approx(along)]
    # The clothoid's shift, L^2 / 24 R, to a few per cent (the staircase's is 3 % more).
    assert across - RHO == pytest.approx(RAMP ** 2 / (24.0 * RHO), rel=0.05)


def test_a_ccc_word_and_a_banked_start_the_other_way_are_not_ramped():
    ramps = Ramps(RHO, RAMP, 1.0)
    assert ramps.moves("LRL", (1.0, 1.0, 1.0)) is None
    assert ramps.moves("RSR", (1.0, 3.0, 1.0)) is None
    assert ramps.moves("LSL", (0.0, 3.0, 1.0)) is None
    assert ramps.moves("LSL", (1.0, 3.0, 1.0)) is not None


def test_ramped_turn_toward_ends_on_the_target():
    ramps = Ramps(RHO, RAMP)
    rng = np.random.default_rng(11)
    for start, goal in _poses(rng, 40):
        target = np.array([goal[0] * 2.0, goal[1] * 2.0, 0.0])
        moves = _toward(start, target, RHO, ramps)
        _, end = _walk(start, moves)
        assert math.hypot(end[0] - target[0], end[1] - target[1]) < 1e-6


def _ramped_candidates(rho: float, ramps: Ramps):
    """Every ramped word from a pose to another as (length, moves), its length checked."""
    from liepc_guidance.core.turnaround import _path_moves, _words

    def candidates(pose, goal):
        for length, word in _words(pose, goal, rho, ramps):
            path = _path_moves(word, rho, ramps)
            assert length == pytest.approx(_length(path), rel=1e-9)
            yield length, path

    return candidates


def _exhaustive_next_cost(geo: TurnGeometry, heading: float, rho: float,
                          ramps: Ramps) -> float:
    """_next_cost with ramps, every candidate measured (the same candidates)."""
    return exhaustive_next_cost(geo, heading, rho,
                                lambda pose, n: _toward(pose, n, rho, ramps),
                                _ramped_candidates(rho, ramps))


def test_ramped_next_cost_is_its_exhaustive_search():
    ramps = Ramps(RHO, RAMP)
    for _, geo in random_geometries(6, seed=4):
        for heading in (0.0, 1.0, -2.0):
            assert _next_cost(geo, heading, RHO, ramps) == pytest.approx(
                _exhaustive_next_cost(geo, heading, RHO, ramps), rel=1e-12)


@pytest.mark.parametrize("side", [0.0, -1.0])
def test_ramped_planner_is_the_exhaustive_search_of_the_ramped_candidates(side):
    ramps = Ramps(RHO, RAMP, side)
    tail = Ramps(RHO, RAMP)
    for pose, geo in random_geometries(8, seed=9):
        planned, plan = scored_plan(pose, geo, RHO, ramps)
        path = plan_turn(pose, geo, RHO, ramps)
        assert (path is None) == (plan is None)
        assert path is None or path.length == plan.length
        best = exhaustive_best(
            pose, geo, RHO, lambda heading, geo=geo: _exhaustive_next_cost(geo, heading, RHO, tail),
            _ramped_candidates(RHO, ramps))
        assert (plan is None) == (best is None)
        if plan is not None:
            assert planned == pytest.approx(best[0], rel=1e-9)
            reference = SegmentPath(pose[0], pose[1], pose[2], best[1], closed=False)
            assert plan.length == pytest.approx(reference.length, rel=1e-9)
            end, ref_end = plan.pose(plan.length), reference.pose(reference.length)
            assert (end.x, end.y) == pytest.approx((ref_end.x, ref_end.y), abs=1e-6)


def test_a_limit_keeps_only_plans_that_cost_at_most_it():
    ramps = Ramps(RHO, RAMP)
    for pose, geo in random_geometries(6, seed=2):
        cost, plan = scored_plan(pose, geo, RHO, ramps)
        if plan is None:
            continue
        assert scored_plan(pose, geo, RHO, ramps, cost)[0] == cost
        assert scored_plan(pose, geo, RHO, ramps, math.nextafter(cost, 0.0)) == (math.inf, None)

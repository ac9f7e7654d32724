"""The turn planner's limits and prefilters against its exhaustive search (core/turnaround.py).

``scored_plan`` searches the cost after W (``_next_cost``) only as far as a candidate can
still win (a limit), and ``_next_cost`` plans a join station's words only when the
station's lower bound (the straight distance, the heading change at the plan radius) is
below that limit (docs/GUIDANCE.md, "Control step time: the waypoint turn-arounds"). On
random cases: below its limit ``_next_cost`` is the full search's value, at or above it
at least the limit; the planner picks what measuring every candidate in full picks, plain,
ramped and with a reach.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from test_turn_reach import _exhaustive_plan as _exhaustive_reach_plan
from test_turnaround_ramps import _exhaustive_next_cost, _ramped_candidates
from turn_cases import (
    assert_plans_agree,
    exhaustive_best,
    exhaustive_plan,
    plain_next_cost,
    random_geometries,
)

from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.turnaround import _next_cost, plan_turn, scored_plan
from liepc_guidance.core.turnaround_ramps import Ramps

RHO = 486.0
RAMP = 300.0


@pytest.mark.parametrize("ramped", [False, True])
def test_next_cost_is_exact_below_its_limit_and_at_least_it_above(ramped):
    ramps = Ramps(RHO, RAMP) if ramped else None
    rng = np.random.default_rng(23)
    for _, geo in random_geometries(12, seed=31):
        for heading in rng.uniform(-math.pi, math.pi, 4):
            heading = float(heading)
            full = _next_cost(geo, heading, RHO, ramps)
            reference = (_exhaustive_next_cost(geo, heading, RHO, ramps) if ramped
                         else plain_next_cost(geo, heading, RHO))
            assert full == pytest.approx(reference, rel=1e-12)
            for limit in (0.5 * full, math.nextafter(full, 0.0), full,
                          math.nextafter(full, math.inf), 1.01 * full, math.inf):
                capped = _next_cost(geo, heading, RHO, ramps, limit)
                if full < limit:
                    assert capped == full  # the same float
                else:
                    assert capped >= limit


def test_prefiltered_planner_picks_the_exhaustive_plan():
    planned = 0
    for pose, geo in random_geometries(60, seed=41):
        exhaustive = exhaustive_plan(pose, geo, RHO,
                                     lambda heading, geo=geo: plain_next_cost(geo, heading, RHO))
        planned += assert_plans_agree(plan_turn(pose, geo, RHO), pose, exhaustive)
        if not geo.join:
            geo = replace(geo, reach=60.0)
            assert_plans_agree(plan_turn(pose, geo, RHO), pose,
                               _exhaustive_reach_plan(pose, geo, RHO))
    assert planned >= 40


@pytest.mark.parametrize("side", [0.0, 1.0])
def test_prefiltered_ramped_planner_picks_the_exhaustive_plan(side):
    ramps, tail = Ramps(RHO, RAMP, side), Ramps(RHO, RAMP)
    for pose, geo in random_geometries(15, seed=43):
        cost, plan = scored_plan(pose, geo, RHO, ramps)
        best = exhaustive_best(
            pose, geo, RHO, lambda heading, geo=geo: _exhaustive_next_cost(geo, heading, RHO, tail),
            _ramped_candidates(RHO, ramps))
        assert (plan is None) == (best is None)
        if plan is None:
            continue
        assert cost == pytest.approx(best[0], rel=1e-9)
        reference = SegmentPath(pose[0], pose[1], pose[2], best[1], closed=False)
        assert plan.length == pytest.approx(reference.length, rel=1e-9)
        end, ref_end = plan.pose(plan.length), reference.pose(reference.length)
        assert (end.x, end.y) == pytest.approx((ref_end.x, ref_end.y), abs=1e-6)

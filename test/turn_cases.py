"""Brute force for the turn planner's tests (turnaround, turnaround_ramps, turn_reach).

The random turn geometries the files check the planner on, and the plan and
``_next_cost`` with every candidate measured. The plain planner is checked against
``turn_toward`` and ``dubins_paths`` (:func:`plain_next_cost`, not the planner's own word
list); the ramped test names the ramped words, which have no other source.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator

import numpy as np

from liepc_guidance.core.dubins import dubins_paths
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.turn_overshoot import beyond as _beyond
from liepc_guidance.core.turn_overshoot import walk as _walk
from liepc_guidance.core.turnaround import (
    JOIN_STATIONS,
    OFF_LEG_WEIGHT,
    OVERSHOOT_WEIGHT,
    TurnGeometry,
    _ends,
    _forbidden_lines,
    _length,
    _side,
    turn_toward,
)

Pose = tuple[float, float, float]
Toward = Callable[[Pose, np.ndarray], list[tuple]]
"""The moves that head from a pose at a point and reach it."""
Candidates = Callable[[Pose, Pose], Iterable[tuple[float, list[tuple]]]]
"""Every (length m, moves) from a pose to another."""
NextCost = Callable[[float], float]
"""The cost after the target when it is left at a heading (rad)."""
ExtraCost = Callable[[Pose, list[tuple]], float]
"""A cost a planner adds to a candidate's (from the pose, its moves)."""


def assert_plans_agree(plan, pose: Pose, moves: list[tuple] | None) -> bool:
    """The planner's ``plan`` (a SegmentPath or None) is the brute force's ``moves``.

    True when both planned (segments equal field by field), False when neither did.
    """
    assert (plan is None) == (moves is None)
    if plan is None:
        return False
    reference = SegmentPath(pose[0], pose[1], pose[2], moves, closed=False)
    assert [vars(s) for s in plan.segments] == [vars(s) for s in reference.segments]
    return True


def dubins_candidates(rho: float) -> Candidates:
    """Every non-empty Dubins path at ``rho`` from a pose to another, as (length, moves)."""
    return lambda a, b: [(length, m) for _, length, m in dubins_paths(a, b, rho) if m]


def exhaustive_best(pose: Pose, geo: TurnGeometry, rho: float, next_cost: NextCost,
                    candidates: Candidates | None = None,
                    extra: ExtraCost | None = None) -> tuple[float, list[tuple]] | None:
    """(cost, moves) of the planner's first least-cost candidate, every cost in full.

    Each end of ``_ends`` by every candidate path to it (``candidates``, by default
    :func:`dubins_candidates`): its length off the leg, the straight after it,
    ``next_cost`` of its heading, the overshoot over the forbidden lines, and ``extra``
    (e.g. the reach rule's overshoot).
    """
    candidates = candidates or dubins_candidates(rho)
    lines = _forbidden_lines(geo)
    best = None
    for end, straight, heading in _ends(geo, rho):
        tail = 0.0 if heading is None else next_cost(heading)
        for length, moves in candidates(pose, end):
            cost = OFF_LEG_WEIGHT * length + straight + tail
            if lines:
                points, _ = _walk(pose, moves)
                cost += OVERSHOOT_WEIGHT * sum(_beyond(points, *line) for line in lines)
            if extra is not None:
                cost += extra(pose, moves)
            if best is None or cost < best[0]:
                best = (cost, moves)
    return best


def exhaustive_plan(pose: Pose, geo: TurnGeometry, rho: float, next_cost: NextCost,
                    extra: ExtraCost | None = None) -> list[tuple] | None:
    """The moves of :func:`exhaustive_best` over the Dubins candidates (None: no plan)."""
    best = exhaustive_best(pose, geo, rho, next_cost, extra=extra)
    return None if best is None else best[1]


def plain_next_cost(geo: TurnGeometry, heading: float, rho: float) -> float:
    """``_next_cost`` of the plain planner, every candidate measured.

    The candidates are ``turn_toward`` and ``dubins_paths``, not the planner's word list.
    """
    return exhaustive_next_cost(geo, heading, rho, lambda pose, n: turn_toward(pose, n, rho),
                                dubins_candidates(rho))


def exhaustive_next_cost(geo: TurnGeometry, heading: float, rho: float, toward: Toward,
                         candidates: Candidates) -> float:
    """``_next_cost`` with every candidate measured (no bound, no order).

    Leaving the target at ``heading``: the turn toward the waypoint after it (``toward``),
    or a path (``candidates``) to a join on the next leg at each of ``JOIN_STATIONS``.
    """
    if geo.after is None:
        return 0.0
    w, n = geo.target, geo.after
    pose = (float(w[0]), float(w[1]), heading)
    side = _side(geo.origin, w, n)
    moves = toward(pose, n)
    arc = sum(m[1] * abs(m[2]) for m in moves if m[0] == "arc")
    costs = [OFF_LEG_WEIGHT * arc + (_length(moves) - arc)
             + OVERSHOOT_WEIGHT * _beyond(_walk(pose, moves)[0], w, n, side)]
    leg = math.hypot(*(n[:2] - w[:2]))
    course = math.atan2(n[1] - w[1], n[0] - w[0])
    for station in JOIN_STATIONS:
        s = station * rho
        if s > leg - rho:
            break
        j = w[:2] + (n[:2] - w[:2]) * (s / leg)
        for length, path in candidates(pose, (float(j[0]), float(j[1]), course)):
            costs.append(OFF_LEG_WEIGHT * length + leg - s
                         + OVERSHOOT_WEIGHT * _beyond(_walk(pose, path)[0], w, n, side))
    return min(costs)


def random_geometries(count: int, seed: int) -> Iterator[tuple[Pose, TurnGeometry]]:
    """``count`` random (start pose, turn geometry) of the three kinds the planner plans."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        wps = rng.uniform(-3000.0, 3000.0, (4, 3)) * [1, 1, 0]
        previous, target, after = wps[0], wps[1], wps[2]
        kind = rng.integers(3)
        if kind == 0:    # turn-around after a fly-over waypoint, target flown by
            geo = TurnGeometry(target, previous, wps[3], after, previous, False,
                               anticipation=float(rng.uniform(0.0, 600.0)))
        elif kind == 1:  # ... target flown over too (short legs)
            geo = TurnGeometry(target, previous, wps[3], after, previous, True)
        else:            # the approach to a fly-over waypoint
            geo = TurnGeometry(target, previous, wps[3], after, previous, True, join=False)
        heading = float(rng.uniform(-math.pi, math.pi))
        start = previous[:2] + rng.uniform(-300.0, 300.0, 2)
        yield (float(start[0]), float(start[1]), heading), geo

"""Curvature ramps (clothoids as arc staircases) between straights and turns.

A path made of straights and arcs has curvature steps at its junctions; an aircraft whose
bank lags its command (time constant tau) cannot follow a step and swings out (a
race-track at 1.24 R_min with a 0.5 s lag: 32 m, issue 13). A ramp of curvature over a
length L (a clothoid) asks for the bank progressively. Paths here are
:class:`~liepc_guidance.core.references.SegmentPath` moves (lines and arcs), so the ramp is
a staircase of ``TRANSITION_STEPS`` arcs whose curvatures are the ramp's mid-values: the
same heading change and, to within ``L^2 / (24 R N^2)``, the same shape. Every consumer of
segment paths (the laws, L1/NPFG, the bench) flies it unchanged.
"""

from __future__ import annotations

import math
from functools import lru_cache

TRANSITION_STEPS = 8
"""Arcs of the curvature staircase that stands for a clothoid (:func:`transition_moves`)."""


def transition_moves(radius: float, length: float, sign: float) -> list[tuple]:
    """A curvature ramp from 0 to ``sign / radius`` over ``length`` m, as arcs.

    A clothoid (curvature linear in arc length) approximated by ``TRANSITION_STEPS`` arcs of
    equal length whose curvatures are the ramp's mid-values: every step is 1/N of the
    arc's curvature, which a lagging bank follows where it could not follow the whole
    step (issue 13: race-tracks and figure-8s with bank lag).
    """
    n = TRANSITION_STEPS
    piece = length / n
    return [("arc", radius * n / (k + 0.5), sign * piece * (k + 0.5) / (n * radius))
            for k in range(n)]


@lru_cache(maxsize=256)   # a route asks for the same (radius, ramp) at every fillet
def transition_offsets(radius: float, length: float) -> tuple[float, float, float]:
    """(along, across, turn) of a left ramp into a circle of ``radius``, from its start.

    ``along``/``across``: where the circle's centre is (m) in the frame of the ramp's
    start (heading +x); ``turn``: the heading the ramp turns, rad. Without a ramp the
    centre is (0, radius) and the turn 0; with one the circle sits ``across - radius``
    (about ``length^2 / 24 radius``) farther from the straight.
    """
    x = y = psi = 0.0
    for _, r, sweep in transition_moves(radius, length, 1.0):
        x, y = x + r * (math.sin(psi + sweep) - math.sin(psi)), \
            y - r * (math.cos(psi + sweep) - math.cos(psi))
        psi += sweep
    return x - radius * math.sin(psi), y + radius * math.cos(psi), psi


def turn_moves(radius: float, sweep: float, transition: float) -> list[tuple]:
    """A turn of signed ``sweep``: ramp in, arc, ramp out (no ramps when 0)."""
    sign = 1.0 if sweep > 0 else -1.0
    if transition <= 0.0:
        return [("arc", radius, sweep)]
    ramp = transition_moves(radius, transition, sign)
    turn = transition_offsets(radius, transition)[2]
    exit_ramp = [("arc", r, a) for _, r, a in reversed(ramp)]
    return ramp + [("arc", radius, sweep - 2.0 * sign * turn)] + exit_ramp




def fillet_moves(radius: float, sweep: float, transition: float) -> tuple[list[tuple], float]:
    """A route fillet of signed ``sweep`` between two straights: (moves, tangent length).

    ``tangent``: the distance from where the fillet leaves the straight in to the
    straights' intersection (m; ``radius tan(|sweep| / 2)`` without ramps). With ramps of
    ``transition`` m the circle moves ``across - radius`` off both straights and the
    fillet starts ``along`` earlier (:func:`transition_offsets`). A turn too small for two
    ramps and an arc (``transition > radius |sweep|``) keeps the ramps' curvature rate
    and peaks below ``1 / radius``: two ramps of ``sqrt(|sweep| radius transition)`` m.
    """
    half = abs(sweep) / 2.0
    if transition <= 0.0 or sweep == 0.0:   # no ramp, or no turn (collinear waypoints)
        return [("arc", radius, sweep)], radius * math.tan(half)
    if transition < radius * abs(sweep):
        moves = turn_moves(radius, sweep, transition)
    else:   # no arc between the ramps (turn_moves' would be empty, its sign rounding's)
        length = math.sqrt(abs(sweep) * radius * transition)
        radius, transition = radius * transition / length, length
        ramp = transition_moves(radius, transition, 1.0 if sweep > 0 else -1.0)
        moves = ramp + ramp[::-1]
    along, across, _ = transition_offsets(radius, transition)
    return moves, along + across * math.tan(half)

"""S-turns on routes: a turn toward a waypoint and its fillet planned together.

An S-turn is a turn toward a fly-by waypoint W followed by W's fillet the other way
(the route's first waypoint 1.1 km ahead and 1 km to the side of the start, then a leg
parallel to the start's heading: waypoints_three_wind). When the straight between the
two is too short for the fillet and its curvature ramps (``RouteParams.transition``),
the route builder used to shrink the fillet below the route's radius with no ramps: the
aircraft, near its bank limit, swung 100 m outside the first turn and 204 m beyond the
leg after the reversal (issue 13).

Here the pair is one path (:func:`fly_s_turn`): the first turn (ramp in, arc, ramp out:
``core.clothoid.turn_moves``) as long as it can be while the second, a symmetric
fillet (``core.clothoid.fillet_moves``), still fits between its end and the leg out of
W with no straight between them (the S that passes closest to W). Of those pairs it
takes the widest that passes within the switching distance the route check will ask
for (R_din on the pair's approach course, less ``RouteParams.switch_margin``), up to
``MAX_GROWTH`` route radii, with the longest of ``RAMPS`` at that width. Width first:
near the bank limit a radius's margin is what leaves the law authority to correct a
lag. Measured on waypoints_three_wind (overshoot beyond the leg out of W, offline,
route radius 1.1 ground turn radii, no switch lead in the check): ramps of 225 m at the
route's 506 m 53 m, 150 m at 560 m 20 m, 75 m at 600 m 11 m, plain arcs at 650 m 6.6 m
(the old plain arcs at 506 / 481 m: 204 m). With the switcher's lead in the check
(``RouteParams.switch_lead``) and the lagged radius (``FlyableParams.lag_radius_factor``)
the S is wider still: 3.8 m (docs/GUIDANCE.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from liepc_guidance.core.clothoid import fillet_moves, transition_offsets, turn_moves
from liepc_guidance.core.references import wrap_angle
from liepc_guidance.core.route_turtle import Turtle
from liepc_guidance.core.switching import SwitchParams, switch_distance

RAMPS = (1.0, 0.5, 0.25, 0.0)
"""Ramps an S-turn's turns are tried with, as fractions of the route's."""

MAX_GROWTH = 1.5
"""Widest S-turn radius, in route radii."""

BISECTIONS = 12
"""Bisection steps of an S-turn's radius (to 1/4096 of its range)."""

SCAN = 32
"""Sweeps of the first turn scanned before the bisection (:func:`s_turn_onto`)."""

CLOSEST_STEP = 5.0
"""Sampling of an S-turn's fillet for its closest approach to the waypoint, m."""

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class SPair:
    """The waypoints of one S-turn and what the route check asks of it.

    Attributes:
        previous: where the leg into W starts (the origin or the waypoint before), m.
        target: W, m.
        after: the waypoint after W, m.
        radius: the route's radius, m (the narrowest S tried).
        turn_radius: the switcher's R_din radius on routes (the route's radius), m.
        switch: the switcher's rules.
        margin: how far inside its switching distance the pair must pass W, m.
        lead: the switcher's lag lead, m (``RouteParams.switch_lead``).
    """

    previous: np.ndarray
    target: np.ndarray
    after: np.ndarray
    radius: float
    turn_radius: float
    switch: SwitchParams
    margin: float
    lead: float = 0.0

    @property
    def course(self) -> float:
        """Course of the leg out of W, rad."""
        return math.atan2(float(self.after[1] - self.target[1]),
                          float(self.after[0] - self.target[0]))

    @property
    def leg_out(self) -> float:
        """Length of the leg out of W, m."""
        return math.hypot(*(self.after[:2] - self.target[:2]))


def _walk(pose: Pose, moves: list[tuple]) -> Pose:
    """The pose after the arcs ``moves`` from ``pose``."""
    x, y, psi = pose
    for _, r, a in moves:
        end = psi + a
        k = math.copysign(1.0 / r, a)
        x, y, psi = x + (math.sin(end) - math.sin(psi)) / k, \
            y - (math.cos(end) - math.cos(psi)) / k, end
    return x, y, psi


def _pair(pose: Pose, side: float, theta: float, pair: SPair, radius: float,
          ramp: float) -> tuple[float, tuple] | None:
    """(room left for the fillet, the pair) with a first turn of ``theta``; None: no S.

    The room is the distance from the first turn's end to the corner of its line and
    the leg out of W, less the fillet's tangent length (< 0: the fillet does not fit).
    """
    moves = turn_moves(radius, side * theta, ramp)
    x, y, psi = _walk(pose, moves)
    course = pair.course
    sweep = wrap_angle(course - psi)
    if sweep * side >= 0.0:
        return None   # the first turn did not pass the leg's course: no S
    ca, sa, c1, s1 = math.cos(psi), math.sin(psi), math.cos(course), math.sin(course)
    det = ca * s1 - sa * c1
    wx, wy = float(pair.target[0]) - x, float(pair.target[1]) - y
    corner = (wx * s1 - wy * c1) / det          # along the first turn's line
    beyond = (wx * sa - wy * ca) / det          # the corner along the leg, from W
    fillet, tangent = fillet_moves(radius, sweep, ramp)
    if beyond + tangent >= pair.leg_out:
        return None   # the pair would join the leg beyond its end
    return corner - tangent, (moves, corner, sweep, fillet, tangent)


def s_turn_onto(pose: Pose, pair: SPair, radius: float, ramp: float) -> tuple | None:
    """The S closest to W at ``radius`` with ramps of ``ramp`` m (no straight), or None.

    (first turn's moves, distance from its end to the fillet's corner, the fillet's
    signed sweep, its moves, its tangent length). The sweeps of the first turn for
    which the fillet fits are an interval (below it the pair joins the leg too far
    along, above it the fillet has no room); its upper end by a scan, then bisection.
    """
    x0, y0, psi0 = pose
    dx, dy = float(pair.target[0]) - x0, float(pair.target[1]) - y0
    side = 1.0 if math.cos(psi0) * dy - math.sin(psi0) * dx > 0 else -1.0
    delta = side * wrap_angle(pair.course - psi0)   # the course change, in the turn's sense
    lo = max(2.0 * transition_offsets(radius, ramp)[2], delta) + 1e-6
    hi = min(math.pi, delta + math.pi) - 1e-6
    if hi <= lo:
        return None
    fits, last, theta = None, lo, hi
    for k in range(SCAN + 1):
        theta = lo + (hi - lo) * k / SCAN
        got = _pair(pose, side, theta, pair, radius, ramp)
        if got is not None and got[0] >= 0.0:
            last, fits = theta, got
        elif fits is not None:
            break
    if fits is None or last >= hi:
        return None
    a, b = last, theta
    for _ in range(30):
        mid = 0.5 * (a + b)
        got = _pair(pose, side, mid, pair, radius, ramp)
        if got is not None and got[0] >= 0.0:
            a, fits = mid, got
        else:
            b = mid
    return fits[1]


def closest(pose: Pose, moves: list[tuple], w: np.ndarray) -> float:
    """Closest distance of the arcs ``moves`` flown from ``pose`` to ``w``, m (sampled)."""
    x, y, psi = pose
    wx, wy = float(w[0]), float(w[1])
    best = math.hypot(wx - x, wy - y)
    for _, r, sweep in moves:
        pieces = max(1, math.ceil(abs(sweep) * r / CLOSEST_STEP))
        for _ in range(pieces):
            x, y, psi = _walk((x, y, psi), [("arc", r, sweep / pieces)])
            best = min(best, math.hypot(wx - x, wy - y))
    return best


def _passing(pose: Pose, pair: SPair, radius: float, ramp: float) -> tuple | None:
    """:func:`s_turn_onto` if it passes within the switching distance, else None.

    Within it less the margin on both approach courses the switcher may take (the
    pair's, and the leg's when its heading never comes near the bearing to W): a pair at
    the edge of the bearing's tolerance fails the route check on its coarser samples.
    """
    got = s_turn_onto(pose, pair, radius, ramp)
    if got is None:
        return None
    end = _walk(pose, got[0])
    reach = min(switch_distance(pair.previous, pair.target, pair.after, pair.turn_radius,
                                pair.switch, course, pair.lead)
                for course in (end[2], None))
    return got if closest(end, got[3], pair.target) <= reach - pair.margin else None


def widest(pose: Pose, pair: SPair, ramp: float) -> tuple[float, float] | None:
    """(radius, ramp length) of the widest passing S-turn (module docstring), or None."""
    best: tuple[float, float] | None = None
    for scale in RAMPS:
        length = scale * ramp
        lo, hi = pair.radius, MAX_GROWTH * pair.radius
        if _passing(pose, pair, lo, length) is None:
            continue
        if _passing(pose, pair, hi, length) is not None:
            lo = hi
        else:
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _passing(pose, pair, mid, length) is not None \
                    else (lo, mid)
        if best is None or lo > best[0]:
            best = (lo, length)
    return best


def fly_s_turn(turtle: Turtle, mark: tuple, pair: SPair,
               ramp: float) -> tuple[float, tuple] | None:
    """Fly the first turn of W's S-turn from ``mark``: (corner distance, W's fillet).

    ``mark``: the turtle's (x, y, psi, s, number of moves) before the turn toward W; the
    turtle has turned toward W from there since. The fillet is (radius, signed sweep,
    moves, tangent length), as the route builder's ``_fly_fillet`` flies it. None (the
    turtle back at ``mark``) when the two do not turn opposite ways or no S passes.
    """
    pose = (mark[0], mark[1], mark[2])
    turned = wrap_angle(turtle.psi - mark[2])
    out = wrap_angle(pair.course - turtle.psi)
    turtle.x, turtle.y, turtle.psi, turtle.s = mark[:4]
    del turtle.moves[mark[4]:]
    if turned == 0.0 or turned * out >= 0.0:
        return None   # no S-turn: the two turn the same way (or there is no first turn)
    shape = widest(pose, pair, ramp)
    got = None if shape is None else _passing(pose, pair, *shape)
    if got is None:
        return None
    first, corner, sweep, fillet, tangent = got
    turtle.arcs(first)
    return corner, (shape[0], sweep, fillet, tangent)

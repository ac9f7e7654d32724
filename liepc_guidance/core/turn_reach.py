"""Overshoot of an approach plan counted from where its waypoint is reached (issue 13).

An approach plan (core.turnaround, ``TurnGeometry.join`` False) ends at a fly-over
waypoint W with the heading best for the turn after it. Its overshoot beyond the leg
after W, W->N, used to be counted over the whole path, so the plan could never swing out
beyond that line before W. On a hairpin or a reversal that swing is the time-optimal
fly-over turn: the arc whose far point is W starts on the outside of the inbound leg
(an S-jog of one turn radius early on the leg), passes over W and comes out on the
inside, instead of passing W and then looping a full turn radius to the inside
(hairpin_175: 105.1 s against a least 91.5 s for our visiting rule, finish12 in
docs/GUIDANCE.md).

What the aircraft does before it *reaches* W is no overshoot: the switcher moves on to N
when it comes within W's reach radius (the acceptance radius, or the fly-by tolerance),
and the benchmark measures the overshoot from then on (tools/bench/quality.py). So with
``TurnGeometry.reach`` > 0 the line W->N is judged only from the first point of the path
within ``reach`` of W (:func:`reach_overshoot`): everything from there to W, where the
cost of going on after W (with its own overshoot) takes over. That part is weighed at
``REACH_OVERSHOOT_WEIGHT``: the swing-out is time-optimal but overshoots ~40 m from the
reach on, more than the turn goals allow, and the rule is kept for what it frees without
that (the short legs' approaches may cross the next leg before their waypoint).

Lengths in m, angles in rad, ENU.
"""

from __future__ import annotations

import math

import numpy as np

REACH_OVERSHOOT_WEIGHT = 40.0
"""Metres of path an approach plan pays for one metre beyond the leg after W, within W's
reach disk: twice the planner's ``OVERSHOOT_WEIGHT``. At 20 the hairpins swung out
(hairpin_175 101.2 s instead of 105.1 s) and overshot 39-42 m from the reach on
(hairpin_tailwind 38.9 m, its goal 10 m); at 40 no swing-out pays, and the short legs keep
their gain (short_legs 141.7 -> 135.5 s; finish12 in docs/GUIDANCE.md)."""

REACH_STEP = 2.0
"""Spacing of the path samples that find where the path enters the reach disk, m."""


def path_points(pose: tuple[float, float, float], moves: list[tuple],
                step: float = REACH_STEP) -> np.ndarray:
    """Points along the path of ``moves`` from ``pose``, at most ``step`` m apart (k x 2).

    Moves as core.dubins.word_moves makes them: ``("line", length)`` and ``("arc",
    radius, sweep)`` (sweep > 0 a left turn). The start and the end are included.
    """
    x, y, psi = pose
    chunks = [np.array([[x, y]])]
    for move in moves:
        if move[0] == "line":
            n = max(1, math.ceil(move[1] / step))
            s = np.linspace(0.0, move[1], n + 1)[1:]
            chunks.append(np.column_stack((x + s * math.cos(psi), y + s * math.sin(psi))))
            x += move[1] * math.cos(psi)
            y += move[1] * math.sin(psi)
            continue
        rho, sweep = move[1], move[2]
        side = 1.0 if sweep > 0 else -1.0
        cx, cy = x - side * rho * math.sin(psi), y + side * rho * math.cos(psi)
        n = max(1, math.ceil(abs(sweep) * rho / step))
        h = psi + sweep * np.linspace(0.0, 1.0, n + 1)[1:]
        chunks.append(np.column_stack((cx + side * rho * np.sin(h),
                                       cy - side * rho * np.cos(h))))
        psi += sweep
        x = cx + side * rho * math.sin(psi)
        y = cy - side * rho * math.cos(psi)
    return np.vstack(chunks)


def reach_overshoot(pose: tuple[float, float, float], moves: list[tuple], w: np.ndarray,
                    n: np.ndarray, side: float, reach: float,
                    step: float = REACH_STEP) -> float:
    """How far the path goes beyond the line w->n once it is within ``reach`` of w, m.

    The largest distance beyond the line, on the side ``-side``, of the path from the
    first of its points within ``reach`` of ``w`` to its end (0: never beyond).

    ``side`` is the side the path belongs on (+1 left of w->n, as core.turnaround._side).
    A path that never comes within ``reach`` of ``w`` has nothing counted (it does not
    reach w; the planner's paths end at w).
    """
    pts = path_points(pose, moves, step)
    d = np.hypot(pts[:, 0] - float(w[0]), pts[:, 1] - float(w[1]))
    inside = np.flatnonzero(d < reach)
    if inside.size == 0:
        return 0.0
    ux, uy = float(n[0] - w[0]), float(n[1] - w[1])
    norm = math.hypot(ux, uy)
    if norm == 0.0:
        return 0.0
    rest = pts[inside[0]:]
    beyond = -side * (ux * (rest[:, 1] - float(w[1])) - uy * (rest[:, 0] - float(w[0]))) / norm
    return max(0.0, float(beyond.max()))

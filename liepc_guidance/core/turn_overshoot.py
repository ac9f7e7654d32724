"""How far a candidate turn path goes beyond a line: the planned turns' overshoot walks.

core.turnaround costs each candidate path by how far it goes beyond the next leg (the
benchmark's overshoot, tools/bench/quality.py): the path is walked move by move, its
lines' ends and its arcs sampled every ``ARC_STEP`` (:func:`walk`), and the farthest
point beyond each line is taken (:func:`beyond`, :func:`overshoot`, which stops once the
candidate costs too much). Poses are (x m, y m, course rad), ENU.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi

Pose = tuple[float, float, float]
"""Planar pose (x m, y m, course rad)."""

ARC_STEP = math.radians(10.0)
"""Sampling of arcs when measuring how far a path goes (rad)."""


def walk(pose: Pose, moves: list[tuple]) -> tuple[list[tuple[float, float]], Pose]:
    """Points where a path can go farthest from a line (line ends, arc samples); end pose."""
    x, y, psi = pose
    points = [(x, y)]
    for move in moves:
        if move[0] == "line":
            x += move[1] * math.cos(psi)
            y += move[1] * math.sin(psi)
            points.append((x, y))
            continue
        rho, sweep = move[1], move[2]
        side = 1.0 if sweep > 0 else -1.0
        cx, cy = x - side * rho * math.sin(psi), y + side * rho * math.cos(psi)
        n = max(1, math.ceil(abs(sweep) / ARC_STEP))
        for k in range(1, n + 1):
            h = psi + sweep * k / n
            points.append((cx + side * rho * math.sin(h), cy - side * rho * math.cos(h)))
        psi += sweep
        x, y = points[-1]
    return points, (x, y, psi)


def beyond(points: list[tuple[float, float]], b: np.ndarray, c: np.ndarray,
            side: float) -> float:
    """Largest distance of ``points`` beyond the line b->c on the side ``-side``, m."""
    ux, uy = float(c[0] - b[0]), float(c[1] - b[1])
    norm = math.hypot(ux, uy)
    if norm == 0.0:
        return 0.0
    ux, uy = ux / norm, uy / norm
    bx, by = float(b[0]), float(b[1])
    worst = max(-side * (ux * (py - by) - uy * (px - bx)) for px, py in points)
    return max(0.0, worst)


def overshoot(pose: Pose, moves: list[tuple], lines: list[tuple], weight: float,
              base: float = 0.0, limit: float = math.inf) -> float:
    """``sum(beyond(walk(pose, moves)[0], *line) for line in lines)``, the same floats.

    Walked move by move; ``math.inf`` as soon as ``base + weight * partial``
    (partial: the overshoot of the moves walked so far, a lower bound of the total)
    reaches ``limit``: the caller drops a candidate costing that much anyway.
    """
    units = []
    for b, c, side in lines:
        ux, uy = float(c[0] - b[0]), float(c[1] - b[1])
        norm = math.hypot(ux, uy)
        units.append(None if norm == 0.0 else
                     (ux / norm, uy / norm, float(b[0]), float(b[1]), side))
    worst = [-math.inf] * len(units)
    x, y, psi = pose
    points = [(x, y)]
    for move in (*moves, None):
        for i, u in enumerate(units):
            if u is not None:
                ux, uy, bx, by, side = u
                far = max(-side * (ux * (py - by) - uy * (px - bx)) for px, py in points)
                worst[i] = max(worst[i], far)
        total = sum(0.0 if u is None else max(0.0, w) for u, w in zip(units, worst, strict=True))
        if base + weight * total >= limit:
            return math.inf
        if move is None:
            return total
        if move[0] == "arc" and _arc_below(x, y, psi, move, units, worst):
            points, (x, y, psi) = _arc_end(x, y, psi, move)
            continue
        points, (x, y, psi) = walk((x, y, psi), [move])
        points = points[1:]


_ARC_MARGIN = 1e-6
"""m (and rad): the margins of :func:`_arc_below` against rounding."""


def _arc_below(x: float, y: float, psi: float, move: tuple, units: list,
               worst: list[float]) -> bool:
    """True if only the last sample of the arc ``move`` from (x, y, psi) can matter.

    A point of the arc at heading h is ``d(centre) + side_line side_arc rho cos(h -
    course of the line)`` beyond a line. Where that peaks outside the arc (by more than a
    margin), the arc's samples lie below its ends by far more than rounding: the start is
    counted already and the last sample is taken. Where it peaks inside, the samples are
    needed unless even the peak, ``d(centre) + rho``, is below ``max(0, worst)``.
    """
    rho, sweep = move[1], move[2]
    side = 1.0 if sweep > 0 else -1.0
    cx, cy = x - side * rho * math.sin(psi), y + side * rho * math.cos(psi)
    for u, w in zip(units, worst, strict=True):
        if u is None:
            continue
        ux, uy, bx, by, line_side = u
        peak = math.atan2(uy, ux) + (0.0 if line_side * side > 0 else math.pi)
        along = ((peak - psi) * side) % TWO_PI  # from the start, in the arc's direction
        inside = along <= abs(sweep) + _ARC_MARGIN or along >= TWO_PI - _ARC_MARGIN
        far = -line_side * (ux * (cy - by) - uy * (cx - bx)) + rho
        if inside and far >= max(0.0, w) - _ARC_MARGIN:
            return False
    return True


def _arc_end(x: float, y: float, psi: float,
             move: tuple) -> tuple[list[tuple[float, float]], Pose]:
    """The last sample of the arc ``move`` and the pose there, as :func:`walk` makes them."""
    rho, sweep = move[1], move[2]
    side = 1.0 if sweep > 0 else -1.0
    cx, cy = x - side * rho * math.sin(psi), y + side * rho * math.cos(psi)
    n = max(1, math.ceil(abs(sweep) / ARC_STEP))
    h = psi + sweep * n / n
    end = (cx + side * rho * math.sin(h), cy - side * rho * math.cos(h))
    return [end], (end[0], end[1], psi + sweep)

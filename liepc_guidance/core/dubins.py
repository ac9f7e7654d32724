"""Shortest Dubins path length between two planar poses (Dubins, 1957).

Used for the physical lower bound on loiter capture time and for choosing the
loiter entry phase. Poses are (x, y, psi) in ENU metres and radians, psi from +x
counter-clockwise; ``rho`` is the minimum turn radius.

The six words LSL, RSR, LSR, RSL, RLR, LRL are evaluated in the normalised frame of
Shkel & Lumelsky (2001), "Classification of the Dubins set".
"""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi


def _mod2pi(a: float) -> float:
    return a % TWO_PI


def _words(alpha: float, beta: float, d: float) -> list[tuple[str, float, float, float]]:
    """Feasible Dubins words as (word, t, p, q), segment lengths normalised by rho."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    out: list[tuple[str, float, float, float]] = []

    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod2pi(-alpha + tmp), math.sqrt(p2), _mod2pi(beta - tmp)))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod2pi(alpha - tmp), math.sqrt(p2), _mod2pi(-beta + tmp)))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod2pi(-alpha + tmp), p, _mod2pi(-beta + tmp)))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod2pi(alpha - tmp), p, _mod2pi(beta - tmp)))
    c = (6.0 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8.0
    if abs(c) <= 1:
        p = _mod2pi(TWO_PI - math.acos(c))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append(("RLR", t, p, _mod2pi(alpha - beta - t + p)))
    c = (6.0 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8.0
    if abs(c) <= 1:
        p = _mod2pi(TWO_PI - math.acos(c))
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out.append(("LRL", t, p, _mod2pi(_mod2pi(beta) - alpha - t + p)))
    return out


def _normalised(start: tuple[float, float, float], goal: tuple[float, float, float],
                rho: float) -> tuple[float, float, float]:
    if rho <= 0:
        raise ValueError(f"turn radius must be positive, got {rho}")
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / rho
    theta = _mod2pi(math.atan2(dy, dx)) if d > 0 else 0.0
    return _mod2pi(start[2] - theta), _mod2pi(goal[2] - theta), d


def _moves(word: str, lengths: tuple[float, float, float], rho: float) -> list[tuple]:
    """Turtle moves of one Dubins word with normalised segment ``lengths``."""
    moves: list[tuple] = []
    for letter, length in zip(word, lengths, strict=True):
        if length <= 1e-9:
            continue
        if letter == "S":
            moves.append(("line", length * rho))
        else:
            moves.append(("arc", rho, length if letter == "L" else -length))
    return moves


def dubins_path(start: tuple[float, float, float], goal: tuple[float, float, float],
                rho: float) -> list[tuple]:
    """The shortest Dubins path as turtle moves for :class:`references.SegmentPath`.

    Moves are ``("arc", rho, signed_sweep)`` (positive = left) and ``("line", length)``;
    zero-length pieces are left out.
    """
    word, t, p, q = min(_words(*_normalised(start, goal, rho)), key=lambda w: sum(w[1:]))
    return _moves(word, (t, p, q), rho)


def dubins_paths(start: tuple[float, float, float], goal: tuple[float, float, float],
                 rho: float) -> list[tuple[str, float, list[tuple]]]:
    """Every feasible Dubins word from ``start`` to ``goal``: (word, length m, moves).

    Not only the shortest: a turn planner that also cares where the path goes (which side
    of a line it stays on) chooses among them.
    """
    return [(w[0], sum(w[1:]) * rho, _moves(w[0], w[1:], rho))
            for w in _words(*_normalised(start, goal, rho))]


def dubins_length(start: tuple[float, float, float], goal: tuple[float, float, float],
                  rho: float) -> float:
    """Length (m) of the shortest Dubins path from ``start`` to ``goal`` with radius ``rho``."""
    return min(sum(w[1:]) for w in _words(*_normalised(start, goal, rho))) * rho

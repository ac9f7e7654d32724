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


def _words(alpha: float, beta: float, d: float) -> list[float]:
    """Normalised lengths (t + p + q) of the feasible Dubins words."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    cab = math.cos(alpha - beta)
    out: list[float] = []

    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)  # LSL
    if p2 >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(_mod2pi(-alpha + tmp) + math.sqrt(p2) + _mod2pi(beta - tmp))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)  # RSR
    if p2 >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(_mod2pi(alpha - tmp) + math.sqrt(p2) + _mod2pi(-beta + tmp))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)  # LSR
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(_mod2pi(-alpha + tmp) + p + _mod2pi(-beta + tmp))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)  # RSL
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(_mod2pi(alpha - tmp) + p + _mod2pi(beta - tmp))
    c = (6.0 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8.0  # RLR
    if abs(c) <= 1:
        p = _mod2pi(TWO_PI - math.acos(c))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append(t + p + _mod2pi(alpha - beta - t + p))
    c = (6.0 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8.0  # LRL
    if abs(c) <= 1:
        p = _mod2pi(TWO_PI - math.acos(c))
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out.append(t + p + _mod2pi(_mod2pi(beta) - alpha - t + p))
    return out


def dubins_length(start: tuple[float, float, float], goal: tuple[float, float, float],
                  rho: float) -> float:
    """Length (m) of the shortest Dubins path from ``start`` to ``goal`` with radius ``rho``."""
    if rho <= 0:
        raise ValueError(f"turn radius must be positive, got {rho}")
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / rho
    theta = _mod2pi(math.atan2(dy, dx)) if d > 0 else 0.0
    alpha = _mod2pi(start[2] - theta)
    beta = _mod2pi(goal[2] - theta)
    return min(_words(alpha, beta, d)) * rho

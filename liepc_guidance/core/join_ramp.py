"""The loiter join's arrival as a curvature ramp onto the pattern (issue 13).

A join that arrives on a straight or a wide arc ends with a curvature step onto the
pattern. An airframe that rolls at most ``bank_rate_max`` with a roll time constant tau
cannot follow it: the f16 on JSBSim (25 deg/s, 1.8 s) onto its loiter_outside circle at
R = 1000 m (feed-forward bank 70 deg, the limit) rolls in over 2.8 s after the join ends,
its lag lead covers the lag and not the rate limit, and it swings 175 m outside. Here the
join may end with a ramp (``core.clothoid`` staircase) from wings level to the pattern's
curvature, ``V (|bank| / bank_rate_max + tau)`` long, that ends tangent on the pattern: the
roll-in starts before the pattern and ends on it. The arrival tangent point moves: the
join is planned to the pose where the ramp starts (the pattern pose run back along the
ramp), and the ramp costs its flight time only (it is flown at a curvature rate the
airframe follows). :func:`ramped_join` flies it when it is cheaper than
``dubins.flyable_join``'s join by that join's own cost (:class:`~dubins.RollLimits`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from liepc_guidance.core import dubins_scan
from liepc_guidance.core.clothoid import transition_moves
from liepc_guidance.core.dubins import (
    NEGLIGIBLE_MOVE,
    RollLimits,
    dubins_paths,
    flyable_join_steps,
    two_arc_join,
    without_slivers,
)
from liepc_guidance.core.search_steps import Steps, finish

RAMP_MIN_BANK = math.radians(5.0)
"""rad: a pattern flown at less bank than this gets no arrival ramp (its step is small)."""


def ramp_length(kappa: float, roll: RollLimits, lag: float) -> float:
    """Length of the arrival ramp onto curvature ``kappa`` (1/m), m: V (|bank| / rate + tau)."""
    bank = abs(math.atan(roll.speed * roll.speed * kappa / roll.gravity))
    return roll.speed * (bank / roll.bank_rate_max + lag)


@lru_cache(maxsize=64)   # a circle asks for the same ramp at every sampled pose
def ramp_shape(kappa: float, length: float) -> tuple[tuple, tuple[float, float, float]]:
    """(moves, end pose in the ramp start's frame) of a ramp from 0 to ``kappa`` (1/m)."""
    moves = tuple(transition_moves(1.0 / abs(kappa), length, math.copysign(1.0, kappa)))
    return moves, open_end((0.0, 0.0, 0.0), list(moves))


def ramp_start(goal: tuple[float, float, float],
               end: tuple[float, float, float]) -> tuple[float, float, float]:
    """The pose a ramp with end pose ``end`` (its start's frame) starts at to end at ``goal``."""
    psi = goal[2] - end[2]
    c, s = math.cos(psi), math.sin(psi)
    return goal[0] - c * end[0] + s * end[1], goal[1] - s * end[0] - c * end[1], psi


def _join_cost(moves: list[tuple], start_kappa: float, end_kappa: float, rho: float,
               roll: RollLimits) -> float:
    length = sum(abs(m[1] * m[2]) if m[0] == "arc" else m[1] for m in moves)
    return length / roll.speed + roll.roll_time(moves, start_kappa, end_kappa, rho)


def ramped_join(start: tuple[float, float, float], path, rho: float, roll: RollLimits,
                lag: float, samples: int = 360, start_kappa: float = 0.0) -> list[tuple]:
    """:func:`ramped_join_steps` run at once."""
    return finish(ramped_join_steps(start, path, rho, roll, lag, samples, start_kappa))


def ramped_join_steps(start: tuple[float, float, float], path, rho: float,
                      roll: RollLimits, lag: float, samples: int = 360,
                      start_kappa: float = 0.0) -> Steps[list[tuple]]:
    """``dubins.flyable_join``'s join, or one ending with an arrival ramp if cheaper.

    ``lag``: the roll time constant, s (the ramp's length, :func:`ramp_length`). The ramped
    candidates are every Dubins word and two-arc join to every sampled pattern pose's
    :func:`ramp_start`, costed as their flight time plus ``RollLimits.roll_time`` onto
    the ramp's straight start, plus the ramp's flight time; the first cheapest of those
    cheaper than the plain join wins. Only the ramp starts whose lower bound
    (``core.dubins_scan``) is below the plain join's cost and not above the cheapest
    exact cost reached are planned exactly: the exhaustive scan's choice and floats
    (test_join_ramp.py), at a fraction of its 360 exact plans. In steps
    (core.search_steps): the plain scan's, then the ramp starts' bounds and each planned.
    """
    plain = yield from flyable_join_steps(start, path, rho, roll, samples, start_kappa)
    if roll.bank_rate_max <= 0.0 or not plain:
        return plain
    end = open_end(start, plain)
    goal_kappa = path.pose(path.nearest(end[0], end[1])[0]).kappa
    plain_cost = _join_cost(plain, start_kappa, goal_kappa, rho, roll)
    ramps = _cached_ramp_starts(path, samples, roll, lag)
    if ramps is None:
        return plain
    bound = dubins_scan.RollBound(roll.speed, roll.gravity, 1.0 / roll.bank_rate_max,
                                  NEGLIGIBLE_MOVE)
    low = (dubins_scan.join_cost_bounds(start, ramps.starts, rho, bound, start_kappa)
           + ramps.seconds)
    yield dubins_scan.bound_evaluations(ramps.starts)
    # Only a ramped join cheaper than the plain one is flown: the others need no plan
    # (a NaN bound, none, is kept: ``candidates`` plans it first).
    competing = np.flatnonzero(~(low >= plain_cost))
    planned = yield from dubins_scan.candidate_steps(
        low[competing], lambda k: _ramped(start, ramps, int(competing[k]), rho, roll,
                                          start_kappa),
        lambda joins: min((cost for cost, _ in joins), default=math.inf))
    best, best_cost = plain, plain_cost
    for _, joins in planned:
        for cost, moves in joins:
            if cost < best_cost:
                best, best_cost = moves, cost
    return best


@dataclass(frozen=True)
class RampStarts:
    """The arrival ramps onto a pattern's sampled poses (those banked enough for one).

    ``starts``: the ramps' start poses as scan goals (curvature 0: a ramp starts wings
    level); ``ramps``: each one's moves; ``kappas``: the pattern's curvature it ends on,
    1/m; ``lengths``: m; ``seconds``: its flight time, s (arrays over the goals).
    """

    starts: dubins_scan.PatternSamples
    ramps: tuple
    kappas: tuple
    lengths: np.ndarray
    seconds: np.ndarray


_RAMPS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _cached_ramp_starts(path, samples: int, roll: RollLimits,
                        lag: float) -> RampStarts | None:
    """:func:`_ramp_starts` of ``path``'s samples, once per path, count, airframe and lag.

    A pattern does not change during its leg: its start and every join replan ask for the
    same ramps (as ``dubins_scan.pattern_samples`` keeps the same poses).
    """
    per_path = _RAMPS.setdefault(path, {})
    key = (samples, roll.speed, roll.gravity, roll.bank_rate_max, lag)
    if key not in per_path:
        per_path[key] = _ramp_starts(dubins_scan.pattern_samples(path, samples), roll, lag)
    return per_path[key]


def _ramp_starts(goals: dubins_scan.PatternSamples, roll: RollLimits,
                 lag: float) -> RampStarts | None:
    """:class:`RampStarts` of the sampled ``goals`` banked beyond ``RAMP_MIN_BANK``."""
    poses, ramps, kappas, lengths = [], [], [], []
    for p in goals.poses:
        if abs(math.atan(roll.speed ** 2 * p.kappa / roll.gravity)) < RAMP_MIN_BANK:
            continue
        length = ramp_length(p.kappa, roll, lag)
        ramp, shape_end = ramp_shape(p.kappa, length)
        poses.append(ramp_start((p.x, p.y, p.psi), shape_end))
        ramps.append(ramp)
        kappas.append(p.kappa)
        lengths.append(length)
    if not poses:
        return None
    cols = np.array(poses, dtype=float).T
    starts = dubins_scan.PatternSamples(tuple(poses), cols[0], cols[1], cols[2],
                                        np.zeros(len(poses)))
    lengths_m = np.array(lengths)
    return RampStarts(starts, tuple(ramps), tuple(kappas), lengths_m, lengths_m / roll.speed)


def _ramped(start: tuple[float, float, float], ramps: RampStarts, i: int, rho: float,
            roll: RollLimits, start_kappa: float) -> list[tuple[float, list[tuple]]]:
    """(cost s, moves with the ramp) of every ramped join to ramp start ``i``."""
    pre, kappa, length = ramps.starts.poses[i], ramps.kappas[i], float(ramps.lengths[i])
    candidates = [(n, m) for _, n, m in dubins_paths(start, pre, rho)]
    candidates += [j for j in (two_arc_join(start, pre, rho, side) for side in (1.0, -1.0))
                   if j is not None]
    return [((n + length) / roll.speed + roll.roll_time(moves, start_kappa, 0.0, rho),
             without_slivers(moves, rho, start_kappa) + list(ramps.ramps[i]))
            for n, moves in candidates if not against(moves, kappa, rho)]


def against(moves: list[tuple], kappa: float, rho: float) -> bool:
    """Whether the last move of ``moves`` longer than a sliver turns against ``kappa``.

    A ramp from wings level after a turn the other way is a reversal the ramp does not
    cover: the f16 from 2770 m out heading away (f16_loiter_away) took a right turn, a
    right arc and a left ramp onto its left circle, planned 41 s, flown 53.3 s (the plain
    left join: 44.6 s).
    """
    for m in reversed(moves):
        if m[0] == "line":
            return False
        if abs(m[1] * m[2]) >= NEGLIGIBLE_MOVE * rho:
            return m[2] * kappa < 0.0
    return False


def open_end(start: tuple[float, float, float], moves: list[tuple]) -> tuple[float, float, float]:
    """The pose turtle ``moves`` end at from ``start`` (x, y m, psi rad)."""
    x, y, psi = start
    for m in moves:
        if m[0] == "line":
            x, y = x + m[1] * math.cos(psi), y + m[1] * math.sin(psi)
        else:
            r, sweep = m[1], m[2]
            side = math.copysign(1.0, sweep)
            x += side * r * (math.sin(psi + sweep) - math.sin(psi))
            y -= side * r * (math.cos(psi + sweep) - math.cos(psi))
            psi += sweep
    return x, y, psi

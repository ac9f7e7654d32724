"""Lower bounds of Dubins joins to many goals at once: the loiter scans' prefilter.

The loiter entry scans (``LoiterReference.dubins_entry``, ``dubins.flyable_join``) try a
join from one pose to each of 360 pattern poses and keep the cheapest: in plain Python
a plain entry scan took about 2.5 ms CPU, a roll-limited one (``flyable_join``: every word
and two-arc join costed with ``RollLimits.roll_time``) 13-17 ms of the 20 ms control step,
and the lag-aware join (``core.join_lag``) runs five plain scans at a leg's start
(docs/GUIDANCE.md "Control step time"). Here the same words are evaluated for all the
goals at once with numpy, as *lower bounds*: a goal whose bound is above a cost the exact
code has already reached cannot win, and only the remaining goals (usually one) are
planned exactly (:func:`candidates`). The choice and its floats are the exact scan's: numpy's
rounding differs from ``math``'s by an ulp, which the bounds absorb (``MARGIN``), and
where an ulp can move a segment by a whole turn (an angle at 0 / 2 pi, a square root or
arc cosine at 0) the bound is 0 (``UNSURE``): that goal is planned exactly.

Poses are (x, y, psi) in ENU metres and radians as in :mod:`core.dubins`; the words are
its ``_words`` in the normalised frame of Shkel & Lumelsky (2001).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from liepc_guidance.core.search_steps import Steps, finish

TWO_PI = 2.0 * math.pi

MARGIN = 1e-6
"""Normalised length (radii) a bound is lowered by for numpy's rounding (about 1e-13)."""

T = TypeVar("T")

UNSURE = 1e-6
"""A normalised segment within this of a whole turn, or a square root's / arc cosine's
argument within this of its branch point: an ulp can change the exact code's segment by a
turn (or by 1e-3 radii), so the word's bound is 0."""


@dataclass(frozen=True)
class PatternSamples:
    """A closed pattern sampled ``samples`` times along its length (the scans' goals).

    ``poses``: ``path.pose(path.length * i / samples)`` for each i (the exact code's);
    ``x``, ``y``, ``psi``, ``kappa``: the same as arrays (m, rad, 1/m).
    """

    poses: tuple
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray


_SAMPLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def pattern_samples(path, samples: int) -> PatternSamples:
    """``path``'s (a ``SegmentPath``) sampled poses, computed once per path and count.

    A pattern does not change during its leg: the leg's start and every join replan scan
    the same poses.
    """
    per_path = _SAMPLES.setdefault(path, {})
    cached = per_path.get(samples)
    if cached is None:
        poses = tuple(path.pose(path.length * i / samples) for i in range(samples))
        cols = np.array([[p.x, p.y, p.psi, p.kappa] for p in poses], dtype=float)
        cols = np.ascontiguousarray(cols.reshape(-1, 4).T)
        cached = PatternSamples(poses, cols[0], cols[1], cols[2], cols[3])
        per_path[samples] = cached
    return cached


@dataclass(frozen=True)
class Words:
    """The six Dubins words for every goal: normalised segments and where each is feasible.

    ``turns``: (6, 3) the signed curvature of each segment in radii (+1 left, -1 right, 0
    straight); ``lengths``: (6, 3, n) normalised segment lengths; ``feasible``: (6, n)
    where the exact code may have the word; ``unsure``: (6, n) where an ulp may change it by
    more than ``MARGIN`` (a segment near a whole turn, a branch point): its bound is 0.
    """

    turns: np.ndarray
    lengths: np.ndarray
    feasible: np.ndarray
    unsure: np.ndarray


WORD_TURNS = np.array([(1, 0, 1), (-1, 0, -1), (1, 0, -1), (-1, 0, 1), (-1, 1, -1),
                       (1, -1, 1)], dtype=float)
"""The segments' turns of LSL, RSR, LSR, RSL, RLR, LRL (``dubins._words``' order)."""


def _mod(a: np.ndarray) -> np.ndarray:
    """``a`` modulo 2 pi (to an ulp: -1e-16 or 2 pi may come out; a third of np.mod's time)."""
    return a - TWO_PI * np.floor(a * (1.0 / TWO_PI))


def _normalised(start: tuple[float, float, float], gx: np.ndarray, gy: np.ndarray,
                gpsi: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    dx, dy = gx - start[0], gy - start[1]
    d = np.hypot(dx, dy) / rho
    theta = np.where(d > 0, _mod(np.arctan2(dy, dx)), 0.0)
    return _mod(start[2] - theta), _mod(gpsi - theta), d


def words(start: tuple[float, float, float], gx: np.ndarray, gy: np.ndarray,
          gpsi: np.ndarray, rho: float) -> Words:
    """The six Dubins words from ``start`` to each goal at radius ``rho`` (m).

    Goals: ``gx``, ``gy`` (m), ``gpsi`` (rad); the words in ``WORD_TURNS``' order.
    """
    alpha, beta, d = _normalised(start, gx, gy, gpsi, rho)
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    cab = np.cos(alpha - beta)
    sign = np.array([[1.0], [-1.0]])        # rows: the left word, then the right one
    with np.errstate(invalid="ignore"):
        # LSL, RSR
        p2_same = 2 + d * d - 2 * cab + 2 * sign * d * (sa - sb)
        tmp = np.arctan2(sign * (cb - ca), d + sign * (sa - sb))
        same = (sign * (tmp - alpha), np.sqrt(np.maximum(p2_same, 0.0)), sign * (beta - tmp))
        # LSR, RSL
        p2_cross = -2 + d * d + 2 * cab + 2 * sign * d * (sa + sb)
        p = np.sqrt(np.maximum(p2_cross, 0.0))
        tmp = np.arctan2(-sign * (ca + cb), d + sign * (sa + sb)) - np.arctan2(-sign * 2.0, p)
        cross = (sign * (tmp - alpha), p, sign * (tmp - beta))
        # RLR, LRL
        c = (6.0 - d * d + 2 * cab + 2 * sign * d * (sa - sb)) / 8.0
        p = _mod(TWO_PI - np.arccos(np.clip(c, -1.0, 1.0)))
        t = _mod(sign * alpha - np.arctan2(ca - cb, d - sign * (sa - sb)) + p / 2.0)
        q = np.where(sign > 0, alpha - beta, _mod(beta) - alpha) - t + p
        three = (t, p, q)
    first = _mod(np.concatenate([same[0], cross[0], three[0]]))
    middle = np.concatenate([same[1], cross[1], three[1]])
    last = _mod(np.concatenate([same[2], cross[2], three[2]]))
    near_turn = TWO_PI - UNSURE
    unsure = np.concatenate([np.abs(p2_same) < UNSURE, np.abs(p2_cross) < UNSURE,
                             (np.abs(np.abs(c) - 1.0) < UNSURE) | (p > near_turn)])
    unsure |= (first > near_turn) | (last > near_turn)
    feasible = np.concatenate([p2_same >= -UNSURE, p2_cross >= -UNSURE,
                               np.abs(c) <= 1 + UNSURE])
    return Words(WORD_TURNS, np.stack([first, middle, last], axis=1), feasible, unsure)


def entry_bounds(start: tuple[float, float, float], goals: PatternSamples,
                 rho: float) -> np.ndarray:
    """Per goal, a lower bound of ``dubins.dubins_length`` from ``start`` at ``rho``, m."""
    w = words(start, goals.x, goals.y, goals.psi, rho)
    low = np.where(w.unsure, 0.0, w.lengths.sum(axis=1) - MARGIN)
    return np.where(w.feasible, low, np.inf).min(axis=0) * rho


@dataclass(frozen=True)
class RollBound:
    """What a roll-limited join's cost needs of ``dubins.RollLimits`` (SI units).

    ``per_rad``: seconds per radian of bank change (``1 / bank_rate_max``, > 0);
    ``negligible``: a move shorter than this many join radii is no bank change
    (``NEGLIGIBLE_MOVE``).
    """

    speed: float
    gravity: float
    per_rad: float
    negligible: float

    def bank_of(self, kappa):
        """Bank for curvature ``kappa`` (1/m, scalar or array), rad (``RollLimits._bank``)."""
        return np.arctan(self.speed * self.speed * kappa / self.gravity)


def roll_times(b: RollBound, rho: float, lengths: np.ndarray, kappas: np.ndarray,
               start_kappa: float, end_kappa: np.ndarray,
               unsure: np.ndarray) -> np.ndarray:
    """``RollLimits.roll_time`` of many candidate joins at once without the come-back, s.

    ``lengths``, ``kappas``: (k, 3, n) each candidate's moves (m, 1/m; a move of length 0
    is none); ``end_kappa``: (n,) the pattern's curvature at each goal. ``unsure`` (k, n)
    is or-ed with where a length is within ``UNSURE`` radii of the negligible share. The
    come-back from the arrival drift (``RollLimits.come_back_time``, >= 0) is left out:
    the bound holds for any come-back model (random poses about an f16 loiter: 10 of the
    360 poses planned exactly on average, 48 at most, instead of 1 with it).
    """
    banks = b.bank_of(kappas)
    threshold = b.negligible * rho
    cost = np.zeros(unsure.shape)
    bank = np.full(unsure.shape, float(b.bank_of(start_kappa)))
    for i in range(lengths.shape[1]):
        length = lengths[:, i]
        included = length >= threshold
        roll = b.per_rad * np.abs(banks[:, i] - bank)
        cost += np.where(included, roll + np.maximum(0.0, roll - length / b.speed), 0.0)
        unsure |= np.abs(length - threshold) < UNSURE * rho
        bank = np.where(included, banks[:, i], bank)
    return cost + b.per_rad * np.abs(b.bank_of(end_kappa) - bank)


def join_cost_bounds(start: tuple[float, float, float], goals: PatternSamples, rho: float,
                     roll: RollBound, start_kappa: float) -> np.ndarray:
    """Per goal, a lower bound of the cheapest ``dubins.flyable_join`` candidate's cost, s.

    The candidates (the six words and both :func:`two_arc` arrivals) are costed as the
    exact code does, their length / V plus ``RollLimits.roll_time`` but its come-back
    (:func:`roll_times`), lowered by ``MARGIN``; 0 where unsure.
    """
    w = words(start, goals.x, goals.y, goals.psi, rho)
    n = goals.x.shape[0]
    lengths = [w.lengths * rho]
    kappas = [np.broadcast_to(w.turns[:, :, None] / rho, w.lengths.shape)]
    feasible, unsure = [w.feasible], [w.unsure]
    for side in (1.0, -1.0):
        arcs = two_arc(start, goals, rho, side)
        lengths.append(np.stack([arcs.s1 * rho, arcs.s2 * arcs.r2, np.zeros(n)])[None])
        kappas.append(np.stack([np.full(n, side / rho), side / arcs.r2, np.zeros(n)])[None])
        feasible.append((arcs.exists | arcs.unsure)[None])
        unsure.append(arcs.unsure[None])
    lengths, kappas = np.concatenate(lengths), np.concatenate(kappas)
    unsure = np.concatenate(unsure)
    cost = ((lengths.sum(axis=1) - MARGIN * rho) / roll.speed
            + roll_times(roll, rho, lengths, kappas, start_kappa, goals.kappa, unsure))
    cost = np.where(unsure, 0.0, cost)
    return np.where(np.concatenate(feasible), cost, np.inf).min(axis=0) - MARGIN


@dataclass(frozen=True)
class TwoArcs:
    """:func:`dubins.two_arc_join` to every goal: sweeps (rad, unsigned), second radius (m)."""

    s1: np.ndarray
    s2: np.ndarray
    r2: np.ndarray
    exists: np.ndarray
    unsure: np.ndarray


def two_arc(start: tuple[float, float, float], goals: PatternSamples, rho: float,
            side: float) -> TwoArcs:
    """:func:`dubins.two_arc_join`'s arithmetic for every goal (``side`` +1 left, -1 right)."""
    x0, y0, p0 = start
    c1 = (x0 - side * rho * math.sin(p0), y0 + side * rho * math.cos(p0))
    nx, ny = -side * np.sin(goals.psi), side * np.cos(goals.psi)
    wx, wy = goals.x - c1[0], goals.y - c1[1]
    den = 2.0 * (wx * nx + wy * ny + rho)
    unsure = np.abs(den) < UNSURE * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = (rho * rho - wx * wx - wy * wy) / np.where(unsure, 1.0, den)
        exists = r2 > rho * (1.0 + 1e-6)
        unsure |= np.abs(r2 - rho * (1.0 + 1e-6)) < UNSURE * rho
        r2 = np.where(exists, r2, 2.0 * rho)   # no join: any radius, its cost is dropped
        c2x, c2y = goals.x + r2 * nx, goals.y + r2 * ny
        dx, dy = c1[0] - c2x, c1[1] - c2y
        dd = np.hypot(dx, dy)
        unsure |= dd < UNSURE * rho
        tx, ty = c2x + r2 * dx / dd, c2y + r2 * dy / dd
        psi_t = np.arctan2(ty - c1[1], tx - c1[0]) + side * math.pi / 2.0
    s1, s2 = _mod(side * (psi_t - p0)), _mod(side * (goals.psi - psi_t))
    unsure |= (s1 > TWO_PI - UNSURE) | (s2 > TWO_PI - UNSURE)
    return TwoArcs(s1, s2, r2, exists, unsure)


SCAN_GOALS_PER_EVALUATION = 30
"""A bound over this many goals counts one evaluation in a stepped scan
(core.search_steps): 360 pattern poses' bounds (about 1-1.5 ms CPU) count 12, one goal
planned exactly (its 6-8 joins costed, about 0.1 ms) one."""


def bound_evaluations(goals: PatternSamples) -> int:
    """Evaluations a bound over ``goals`` counts for (``SCAN_GOALS_PER_EVALUATION``)."""
    return 1 + goals.x.shape[0] // SCAN_GOALS_PER_EVALUATION


def candidates(bounds: np.ndarray, plan: Callable[[int], T],
               cost: Callable[[T], float]) -> list[tuple[int, T]]:
    """:func:`candidate_steps` run at once."""
    return finish(candidate_steps(bounds, plan, cost))


def candidate_steps(bounds: np.ndarray, plan: Callable[[int], T],
                    cost: Callable[[T], float]) -> Steps[list[tuple[int, T]]]:
    """The goals that may hold the cheapest join, planned exactly: (index, plan), in order.

    ``bounds``: per goal a lower bound of its cheapest cost; ``plan(i)``: goal i's exact
    planning, ``cost`` its cheapest cost. Goals are planned from the lowest bound up until
    the next bound is above the cheapest cost reached (relative 1e-9): every goal whose
    exact cost can equal the least is among them, so the exact scan's rule over these (in
    index order, the first least wins) makes the exact scan's choice. In steps: one
    evaluation per goal planned.
    """
    bounds = np.where(np.isnan(bounds), -np.inf, bounds)   # no bound: planned first
    best, planned = math.inf, []
    for i in np.argsort(bounds, kind="stable"):
        if bounds[i] > best + 1e-9 * (1.0 + abs(best)):
            break
        result = plan(int(i))
        best = min(best, cost(result))
        planned.append((int(i), result))
        yield 1
    return sorted(planned, key=lambda item: item[0])

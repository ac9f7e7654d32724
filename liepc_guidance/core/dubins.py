"""Shortest Dubins path length between two planar poses (Dubins, 1957).

Used for the physical lower bound on loiter capture time and for choosing the
loiter entry phase. Poses are (x, y, psi) in ENU metres and radians, psi from +x
counter-clockwise; ``rho`` is the minimum turn radius.

The six words LSL, RSR, LSR, RSL, RLR, LRL are evaluated in the normalised frame of
Shkel & Lumelsky (2001), "Classification of the Dubins set".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liepc_guidance.core import dubins_scan
from liepc_guidance.core.search_steps import Steps, finish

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


def dubins_words(start: tuple[float, float, float], goal: tuple[float, float, float],
                 rho: float) -> list[tuple[str, float, tuple[float, float, float]]]:
    """:func:`dubins_paths` without the moves: (word, length m, normalised lengths).

    :func:`word_moves` makes a word's moves when they are needed (the same moves).
    """
    return [(w[0], sum(w[1:]) * rho, w[1:]) for w in _words(*_normalised(start, goal, rho))]


def word_moves(word: str, lengths: tuple[float, float, float], rho: float) -> list[tuple]:
    """The turtle moves of a word of :func:`dubins_words` (zero-length pieces left out)."""
    return _moves(word, lengths, rho)


def dubins_length(start: tuple[float, float, float], goal: tuple[float, float, float],
                  rho: float) -> float:
    """Length (m) of the shortest Dubins path from ``start`` to ``goal`` with radius ``rho``."""
    return min(sum(w[1:]) for w in _words(*_normalised(start, goal, rho))) * rho


NEGLIGIBLE_MOVE = 0.02
"""A join move shorter than this many join radii is not a bank change (RollLimits)."""

ARRIVAL_BAND = 20.0
"""m: the drift off the pattern while rolling onto it that costs nothing (the pattern's
tracking takes it inside the bench's 20 m capture band); beyond it the aircraft must come
back (:meth:`RollLimits.arrival_drift`)."""

ARRIVAL_DRIFT_SHARE = 6.0
"""The arrival drift is |d kappa| V^2 T^2 / this (T: the roll at the rate limit). A
curvature ramp started where the join ends drifts by / 3 at its end, one centred on the
junction by / 24; / 6 is what the f16 on JSBSim flew (a right arc onto its left circle,
131 deg of bank, T = 5.2 s: 173 m by it, 150-190 m flown; docs/GUIDANCE.md)."""


@dataclass(frozen=True)
class RollLimits:
    """How fast an airframe changes its turn: the cost of a join's curvature changes.

    The Dubins bound assumes instant curvature changes; an airframe that rolls at most
    ``bank_rate_max`` (rad/s, 0 = no limit) needs time for each one, and a short arc
    between two reversals is not flown at all (the f16 from the centre of its loiter: the
    shortest join's 3 s of right arc between two left turns cost 20 s more than its
    length). The roll lag is not costed: the law's lag lead takes it (with a lag share of
    ``tau`` per full-bank change the c172x on JSBSim left its shortest join, RLR, for LSL
    and captured 0.9 s later).
    """

    speed: float          # m/s, the airspeed the bank is computed at
    gravity: float        # m/s^2, the model's g (turn-rate factor included)
    bank_rate_max: float  # rad/s, 0 = none
    drift_share: float = 0.0  # the arrival drift's share (0 = ARRIVAL_DRIFT_SHARE)

    def roll_time(self, moves: list[tuple], start_kappa: float, end_kappa: float,
                  rho: float) -> float:
        """Seconds the curvature changes of ``moves`` cost beyond their flight time.

        The bank sequence runs from ``start_kappa`` through the moves' curvatures to
        ``end_kappa`` (1/m, positive = left). A move shorter than ``NEGLIGIBLE_MOVE``
        of the join radius (an arc of less than ~1 deg) is left out: it moves the path by
        centimetres and is not flown as a bank change. A change of bank
        ``d`` costs the roll at the rate limit, ``d / bank_rate_max``, and once more what
        of it the move after it is too short to fly. The roll onto the pattern also costs
        coming back from its drift (:meth:`arrival_drift`) where that leaves the
        ``ARRIVAL_BAND`` (:meth:`come_back_time`): costed as roll time only, the f16's
        cheapest joins from outside heading away arrived on a right arc onto its left
        circle and left it by 150-190 m while rolling over. The drift is the roll from the
        last curvature the aircraft flies: a last move shorter than the roll into it is
        cut, not flown (the f16 500 m outside against its left circle: a 2 deg left arc
        after a right one at R_min hid that right arrival).
        """
        per_rad = 1.0 / self.bank_rate_max if self.bank_rate_max > 0 else 0.0
        last, bank, cost = start_kappa, self._bank(start_kappa), 0.0
        for move in moves:
            if move[0] == "line":
                length, kappa = move[1], 0.0
            else:
                length, kappa = abs(move[1] * move[2]), math.copysign(1.0 / move[1], move[2])
            if length < NEGLIGIBLE_MOVE * rho:
                continue
            roll = per_rad * abs(self._bank(kappa) - bank)
            # A move flown in less than the roll into it is never flown at its curvature:
            # the aircraft cuts it and must be brought back (counted once more).
            cost += roll + max(0.0, roll - length / self.speed)
            if length >= roll * self.speed:
                last = kappa   # flown at its curvature
            bank = self._bank(kappa)
        cost += per_rad * abs(self._bank(end_kappa) - bank)
        return cost + self.come_back_time(self.arrival_drift(last, end_kappa), rho)

    def arrival_drift(self, kappa: float, end_kappa: float) -> float:
        """How far the aircraft drifts off the pattern while it rolls onto it, m.

        ``kappa``: the join's last curvature, ``end_kappa``: the pattern's there (1/m).
        The law leads the roll lag, so the flown curvature ramps over the roll at the
        rate limit, T = |bank change| / ``bank_rate_max``, from about where the join
        ends: ``|end_kappa - kappa| V^2 T^2 / share`` (``drift_share``, by default
        ``ARRIVAL_DRIFT_SHARE``). Arriving on a turn against the pattern's (a right arc
        onto a left circle) drifts far (the f16: 173 m); from a straight or a wide arc the
        same way a few metres by the default share (an airframe whose roll-in disturbs
        its turn sets a smaller share: ``FlyableParams.join_drift_share``).
        """
        if self.bank_rate_max <= 0:
            return 0.0
        roll = abs(self._bank(end_kappa) - self._bank(kappa)) / self.bank_rate_max
        share = self.drift_share or ARRIVAL_DRIFT_SHARE
        return abs(end_kappa - kappa) * (self.speed * roll) ** 2 / share

    def come_back_time(self, drift: float, rho: float) -> float:
        """Seconds lost bringing back a ``drift`` (m) beyond ``ARRIVAL_BAND``, 0 within.

        Twice the flight time of the smallest S-turn at ``rho`` that comes back by the
        excess y (``2 sqrt(rho y)`` for y << rho): the S-turn and the rolls into its two
        arcs (each about as long as the arc at the f16's bank and roll rate).
        """
        excess = drift - ARRIVAL_BAND
        return 4.0 * math.sqrt(rho * excess) / self.speed if excess > 0.0 else 0.0

    def _bank(self, kappa: float) -> float:
        return math.atan(self.speed * self.speed * kappa / self.gravity)


def two_arc_join(start: tuple[float, float, float], goal: tuple[float, float, float],
                 rho: float, side: float) -> tuple[float, list[tuple]] | None:
    """An arc of radius ``rho`` from ``start``, then a wider one onto ``goal``: (m, moves).

    Both arcs turn the same way (``side`` +1 left, -1 right); the second is internally
    tangent to the first (it contains it) and ends at ``goal`` with its heading: the
    spiral-like arrival of a path-following law (NPFG's on the f16 from the centre of its
    loiter: 70 deg, then about 40 deg onto a circle flown at 61 deg). None when no wider
    second arc exists.
    """
    x0, y0, p0 = start
    x1, y1, p1 = goal
    c1 = (x0 - side * rho * math.sin(p0), y0 + side * rho * math.cos(p0))
    n = (-side * math.sin(p1), side * math.cos(p1))     # from goal towards the 2nd centre
    w = (x1 - c1[0], y1 - c1[1])
    # |goal + r2 n - c1| = r2 - rho (internal tangency), solved for r2.
    den = 2.0 * (w[0] * n[0] + w[1] * n[1] + rho)
    if abs(den) < 1e-9:
        return None
    r2 = (rho * rho - w[0] ** 2 - w[1] ** 2) / den
    if not r2 > rho * (1.0 + 1e-6):
        return None
    c2 = (x1 + r2 * n[0], y1 + r2 * n[1])
    dx, dy = c1[0] - c2[0], c1[1] - c2[1]
    dd = math.hypot(dx, dy)
    if dd < 1e-9:
        return None
    tx, ty = c2[0] + r2 * dx / dd, c2[1] + r2 * dy / dd   # where the arcs touch
    psi_t = math.atan2(ty - c1[1], tx - c1[0]) + side * math.pi / 2.0
    s1 = side * _mod2pi(side * (psi_t - p0))
    s2 = side * _mod2pi(side * (p1 - psi_t))
    moves = [("arc", rho, s1)] if abs(s1) > 1e-9 else []
    if abs(s2) > 1e-9:
        moves.append(("arc", r2, s2))
    return abs(s1) * rho + abs(s2) * r2, moves


def without_slivers(moves: list[tuple], rho: float, start_kappa: float = 0.0) -> list[tuple]:
    """``moves`` with a leading sliver against the bank flown at that bank.

    A sliver: a first arc shorter than ``NEGLIGIBLE_MOVE * rho`` turning against
    ``start_kappa`` (1/m; any arc from wings level, then flown straight). Such a sliver
    (the sampled pattern pose a few metres from the exact tangent: an arc of 0.2 deg before
    a straight) is not costed as a bank change (:class:`RollLimits`), but a law that feeds
    the reference's curvature forward commands it at once at full bank: the f16 on JSBSim,
    700 m inside its loiter heading along it, rolled to -70 deg for a 3 m right arc and
    needed 5.6 s to reach its left turn (capture 43.6 s, NPFG 29.9 s). Flown at the bank
    it starts at, the join's end moves by at most the sliver's change of heading (< 2.3
    deg) times the rest's length; the join is replanned once its first turn is flown.
    Slivers further on are left (the prediction smooths them; the c172x's last one, flown
    straight, moved its turbulent loiter's steady XT 0.38 -> 0.43 m).
    """
    if not moves or moves[0][0] != "arc":
        return moves
    length = abs(moves[0][1] * moves[0][2])
    if length >= NEGLIGIBLE_MOVE * rho or start_kappa * moves[0][2] > 0.0:
        return moves
    rest = moves[1:]
    if abs(start_kappa) >= 1e-9:
        return [("arc", 1.0 / abs(start_kappa), length * start_kappa), *rest]
    if rest and rest[0][0] == "line":
        return [("line", length + rest[0][1]), *rest[1:]]
    return [("line", length), *rest]


def _sample_joins(start: tuple[float, float, float], goal, rho: float, roll: RollLimits,
                  start_kappa: float) -> list[tuple[float, list[tuple]]]:
    """(cost s, moves) of every :func:`flyable_join` candidate to one pattern pose.

    ``goal``: a ``Pose``; the scan's order: the Dubins words, then both two-arc arrivals.
    """
    target = (goal.x, goal.y, goal.psi)
    candidates = [(length, moves) for _, length, moves in dubins_paths(start, target, rho)]
    if roll.bank_rate_max > 0:
        candidates += [j for j in (two_arc_join(start, target, rho, side)
                                   for side in (1.0, -1.0)) if j is not None]
    return [(length / roll.speed + roll.roll_time(moves, start_kappa, goal.kappa, rho), moves)
            for length, moves in candidates]


def flyable_join(start: tuple[float, float, float], path, rho: float, roll: RollLimits,
                 samples: int = 360, start_kappa: float = 0.0) -> list[tuple]:
    """:func:`flyable_join_steps` run at once."""
    return finish(flyable_join_steps(start, path, rho, roll, samples, start_kappa))


def flyable_join_steps(start: tuple[float, float, float], path, rho: float,
                       roll: RollLimits, samples: int = 360,
                       start_kappa: float = 0.0) -> Steps[list[tuple]]:
    """The join onto ``path`` (a closed ``SegmentPath``) the airframe flies soonest.

    Every Dubins word and both :func:`two_arc_join` arrivals to every sampled pattern
    pose (``samples`` along its length) are costed as their flight time at ``roll.speed``
    plus :meth:`RollLimits.roll_time` from ``start_kappa`` (1/m, 0 = wings level) to the
    pattern's curvature there; the cheapest one's moves (the first of equals). Without a
    bank-rate limit this is the shortest join (the plain Dubins entry; the two-arc joins
    are left out). Only the poses whose lower bound (``core.dubins_scan``, numpy) is not
    above the cheapest pose's exact cost are planned exactly: the same choice and floats
    as planning every pose, a replan 1.3 instead of 16 ms (docs/GUIDANCE.md "Control step
    time"). In steps (core.search_steps): the bounds, then each pose planned.
    """
    goals = dubins_scan.pattern_samples(path, samples)
    if roll.bank_rate_max > 0:
        bound = dubins_scan.RollBound(roll.speed, roll.gravity, 1.0 / roll.bank_rate_max,
                                      NEGLIGIBLE_MOVE)
        low = dubins_scan.join_cost_bounds(start, goals, rho, bound, start_kappa)
    else:   # the cost is the length: the shortest join
        low = dubins_scan.entry_bounds(start, goals, rho) / roll.speed
    yield dubins_scan.bound_evaluations(goals)
    planned = yield from dubins_scan.candidate_steps(
        low, lambda i: _sample_joins(start, goals.poses[i], rho, roll, start_kappa),
        lambda joins: min(cost for cost, _ in joins))
    best: list[tuple] = []
    best_cost = math.inf
    for _, joins in planned:
        for cost, moves in joins:
            if cost < best_cost:
                best, best_cost = moves, cost
    return without_slivers(best, rho, start_kappa)

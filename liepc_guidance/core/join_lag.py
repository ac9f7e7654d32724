"""The loiter join's radius chosen per join for a lagging roll (issue 13).

A Dubins join at ``join_radius_factor`` (1.1) ground turn radii asks, on its arcs, for a
bank only a degree below the bank limit (``tan(phi) = tan(phi_max) / factor`` downwind:
79.0 deg against 80). The bank of an airframe with a roll time constant ``tau`` reaches
it from a straight only after ``tau ln(phi_max / (phi_max - phi))`` (2.2 s at 0.5 s:
the command saturates at the limit, so the law's lag lead cannot roll it in faster), and
near the limit the turn rate is steep in the bank (``tan(71) / tan(80)`` = 0.51): the
aircraft flies the first half of the arc wider than planned and the arc leaves it no
turn-rate margin to catch up. loiter_outside_wind (0.5 s, 10 m/s wind): 55 m inside the
circle at the arc's end, capture 24.68 s (NPFG 22.52; docs/GUIDANCE.md "Where we lose").

:func:`lagged_join` plans the join at several radii (``JOIN_LAG_FACTORS`` times the
configured factor) and flies the one whose flight time plus the lagged roll of each of
its bank changes (:func:`roll_time`, command saturated) is least. From the centre of a
circle the shortest join wins as before: a wider join there is seconds longer.
"""

from __future__ import annotations

import math

from liepc_guidance.core.references import SegmentPath

JOIN_LAG_FACTORS = (1.0, 1.1, 1.2, 1.3)
"""Candidate join radii as multiples of ``join_radius_factor``; the first (1.0) is the
join ``LoiterReference.start`` planned. 1.05-apart candidates gave racetrack_wind 22.36
instead of 22.58 s, the rest the same; up to 1.5: loiter_outside_wind 21.66 instead of
21.46 s, figure8_wind 19.96 instead of 20.28 (docs/GUIDANCE.md)."""

JOIN_LAG_WEIGHT = 1.0
"""Weight of the lagged roll time in a candidate's cost (its flight time's is 1). 0.5:
racetrack_wind 26.26 and racetrack_tight_lag 26.18 s (the planned join); 0.75: 23.64 /
26.18 s; 1.5: 22.84 / 24.46 s; 1.0: 22.58 / 24.20 s."""

SLIVER_SHARE = 0.02
"""A move shorter than this many of its join's radii is no bank change (as
``dubins.flyable_join``'s slivers): the lag does not roll into it."""

BANK_NEAR_LIMIT = 0.999
"""A bank change is costed to at most this share of the bank limit (a pattern flown at
the limit would cost an infinite lagged roll)."""


def roll_time(bank_from: float, bank_to: float, bank_max: float, tau: float) -> float:
    """Time the lagged bank needs from ``bank_from`` to ``bank_to``, s (rad, first order).

    The command saturated at the limit on the side of the change (the fastest the lag
    allows): ``tau ln(|s phi_max - phi_0| / |s phi_max - phi_1|)``; 0 for no change.
    """
    if tau <= 0.0 or bank_to == bank_from:
        return 0.0
    limit = math.copysign(bank_max, bank_to - bank_from)
    return tau * math.log(abs(limit - bank_from) / abs(limit - bank_to))


def arc_bank(kappa: float, tan_max: float, ground_radius: float, bank_max: float) -> float:
    """Bank the aircraft needs on ground curvature ``kappa`` (1/m, signed), rad.

    ``ground_radius``: the turn radius over the ground at the bank limit (downwind), m, so
    ``tan(phi) = tan(phi_max) ground_radius |kappa|``; capped at ``BANK_NEAR_LIMIT``.
    """
    bank = math.atan(tan_max * ground_radius * abs(kappa))
    return math.copysign(min(bank, BANK_NEAR_LIMIT * bank_max), kappa)


def path_pieces(path: SegmentPath | None) -> list[tuple[float, float]]:
    """(signed curvature 1/m, length m) of ``path``'s segments; none for no path."""
    return [(seg.kappa, seg.length) for seg in path.segments] if path is not None else []


def lag_cost(join: list[tuple[float, float]], end_kappa: float, bank_max: float,
             ground_radius: float, tau: float, start_bank: float = 0.0) -> float:
    """Sum of :func:`roll_time` over a join's bank changes, s.

    ``join``: its (curvature, length) pieces (:func:`path_pieces`). From ``start_bank`` (rad)
    onto the first, between them (slivers left out, ``SLIVER_SHARE``) and from the last
    onto the pattern's curvature ``end_kappa`` (1/m) at the join's goal.
    """
    tan_max = math.tan(bank_max)
    radius = max((1.0 / abs(k) for k, _ in join if k != 0.0), default=0.0)
    banks = [start_bank] + [arc_bank(k, tan_max, ground_radius, bank_max)
                            for k, length in join if length >= SLIVER_SHARE * radius]
    banks.append(arc_bank(end_kappa, tan_max, ground_radius, bank_max))
    return sum(roll_time(a, b, bank_max, tau)
               for a, b in zip(banks[:-1], banks[1:], strict=True))


def join_cost(join: list[tuple[float, float]], end_kappa: float, speed: float,
              bank_max: float, ground_radius: float, tau: float) -> float:
    """A candidate join's cost, s: its flight time at ``speed`` plus its weighted lag cost."""
    length = sum(piece[1] for piece in join)
    return length / speed + JOIN_LAG_WEIGHT * lag_cost(join, end_kappa, bank_max,
                                                         ground_radius, tau)


def lagged_join(candidates: list[tuple[list[tuple[float, float]], float]], speed: float,
                bank_max: float, ground_radius: float, tau: float) -> int:
    """Index of the candidate join with the least :func:`join_cost` (the first if tied).

    ``candidates``: (pieces, the pattern's curvature at that join's goal) per radius.
    """
    costs = [join_cost(j, k, speed, bank_max, ground_radius, tau) for j, k in candidates]
    return costs.index(min(costs))

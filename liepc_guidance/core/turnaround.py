"""Planned turns on waypoint legs: fly-over where fly-by cannot be flown, and turn-arounds.

Fly-by and fly-over (ICAO PANS-OPS, ARINC 424). A *fly-by* waypoint B between legs A->B
and B->C is turned inside its corner: the turn of radius R starts ``R tan(|dpsi|/2)`` before
B (the turn anticipation -- the variable-range switch's R_din, METHOD.md eq. 39) and the
aircraft never passes over B. That only works when the anticipation fits: at most
``max_switch_fraction`` of the leg in (the switcher's cap on R_din) and half of the leg out
(the turn at C needs the other half), and for a turn of at most ``max_fly_by_turn`` (120 deg,
the largest course change US RNAV criteria allow at a fly-by waypoint). Otherwise
(:func:`fly_over_flags`) the waypoint is flown *over*, as RNAV codes such turns: a 175 deg
hairpin between 5 km legs would need 9.3 km of anticipation; with the paper's cap the
switch came 2.5 km before B and the mission reported B "switched" though the aircraft never
came within 2.5 km of it. A fly-over waypoint is left only within its acceptance radius.

Turn-around. After a fly-over waypoint the carrot of the next leg would have the law turn
straight at it, which swings the aircraft ``~2R`` beyond the new leg on a reversal (the
590-811 m of issue 13). Instead :func:`plan_turn` plans a Dubins path (radius
``TURN_RADIUS_FACTOR`` ground turn radii; with a roll lag its turns ramped,
core.turnaround_ramps) from the aircraft's pose and the law follows it
(:class:`~liepc_guidance.core.planned_turn.PlannedTurn`, a path-phase reference like the
loiter join) until it ends; then the carrot of the leg
takes over. The planned path ends either

* on the next leg B->C, with the leg's course, at one of a few stations along it (a
  *join*: the aviation teardrop / procedure turn that intercepts the new leg from the
  inside), or
* at C itself with a chosen heading, when C is flown over too (legs shorter than the turn:
  every waypoint is passed over, on a path the aircraft can fly).

Among every Dubins word to every candidate end the planner takes the least cost
``OFF_LEG_WEIGHT * planned length + length flown on the leg + OVERSHOOT_WEIGHT *
overshoot``. The overshoot is how far the path goes beyond the line B->C on the side away
from A (the benchmark's definition, tools/bench/quality.py). A path ending at C adds the
cost of going on from there to the waypoint after C (the cheaper of the plain turn towards
it and a turn-around joining the leg beyond C). An exact reversal has no inside; the side
of A is then taken as the left of B->C (the same tie-break as the benchmark's).

The same planner serves the first waypoint of a leg when it is flown over (e.g. a waypoint
abeam, inside the turn circle, which no turn can reach): a Dubins path from the start pose
to the waypoint, arriving with the heading best for the next leg.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, replace

import numpy as np

from liepc_guidance.core.dubins import dubins_words, word_moves
from liepc_guidance.core.references import SegmentPath, wrap_angle
from liepc_guidance.core.search_steps import REACH_EVALUATIONS, Steps, finish, walk_evaluations
from liepc_guidance.core.turn_overshoot import beyond, overshoot, walk
from liepc_guidance.core.turn_reach import REACH_OVERSHOOT_WEIGHT, reach_overshoot
from liepc_guidance.core.turnaround_ramps import Ramps

TWO_PI = 2.0 * math.pi

TURN_RADIUS_FACTOR = 1.2
"""Radius of planned turns, in ground turn radii (a margin below the bank limit, as the
loiter join's ``join_radius_factor``)."""

OVERSHOOT_WEIGHT = 20.0
"""Metres of path the planner pays for one metre of overshoot beyond the next leg."""

OFF_LEG_WEIGHT = 1.5
"""Cost of a metre of planned path (off the legs) against a metre flown on a leg: the plan
joins the next leg early rather than cutting across to a point far along it."""

HEADING_SAMPLES = 24
"""Arrival headings tried at a fly-over waypoint (plus the legs' courses and bisector)."""

REVERSED_OFFSETS = tuple(math.radians(d) for d in (-10.0, -5.0, 0.0, 5.0, 10.0))
"""Arrival headings tried about the reverse of the leg after a fly-over waypoint, rad.

Near that reverse lies the cheapest arrival that stays inside the next leg: on
route_sharp's 149 deg turn the 15 deg grid's best, 165 deg, came in 6.75 m beyond the
next leg within the acceptance radius; 170 deg costs less and stays 1.9 m beyond it."""

JOIN_STATIONS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0)
"""Where a plan may join the next leg: distances from its start, in plan radii."""


Pose = tuple[float, float, float]
"""Planar pose (x m, y m, course rad)."""


def _course(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def fly_over_flags(origin: np.ndarray, waypoints: np.ndarray, radius: float,
                   cap_fraction: float, max_turn: float,
                   required: tuple[bool, ...] = (), climb: float = 0.0) -> tuple[bool, ...]:
    """Which waypoints must be flown over (see the module docstring).

    ``origin`` is where the leg starts (the first leg's A), ``radius`` the ground turn
    radius (m), ``cap_fraction`` the switcher's cap on R_din as a fraction of the leg in,
    ``max_turn`` the largest fly-by course change (rad), ``required`` the mission's own
    fly-over flags (kept). The last waypoint is never changed (it has no turn). With
    ``climb`` > 0 (the steepest flight-path angle, rad) a waypoint higher or lower than
    the leg in can climb to is flown over too: the switch distance is 3D, so a fly-by
    switch left it from below (a climb waypoint 359 m below, R_din ~500 m).
    """
    wps = np.asarray(waypoints, dtype=float)
    flags = list(required) if required else [False] * len(wps)
    for i in range(len(wps) - 1):
        a = np.asarray(origin, dtype=float) if i == 0 else wps[i - 1]
        b, c = wps[i], wps[i + 1]
        leg_in = math.hypot(*(b[:2] - a[:2]))
        leg_out = math.hypot(*(c[:2] - b[:2]))
        if flags[i] or leg_in == 0.0 or leg_out == 0.0:
            continue
        if climb > 0.0 and abs(b[2] - a[2]) > leg_in * math.tan(climb):
            flags[i] = True
            continue
        turn = abs(wrap_angle(_course(b, c) - _course(a, b)))
        if turn > max_turn or turn >= math.radians(179.0):
            flags[i] = True
            continue
        anticipation = radius * math.tan(turn / 2.0)
        flags[i] = anticipation > cap_fraction * leg_in or anticipation > 0.5 * leg_out
    return tuple(flags)


def _side(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Side of ``a`` relative to the line b->c: +1 left, -1 right (+1 on the line)."""
    cross = (c[0] - b[0]) * (a[1] - b[1]) - (c[1] - b[1]) * (a[0] - b[0])
    return math.copysign(1.0, float(cross))


def turn_toward(pose: Pose, target: np.ndarray, rho: float) -> list[tuple]:
    """Moves of the turn (radius ``rho``) that heads at ``target``, then the straight to it.

    A target inside the turn circle on its side is reached by turning the other way.
    """
    x, y, psi = pose
    dx, dy = float(target[0]) - x, float(target[1]) - y
    dist = math.hypot(dx, dy)
    if dist <= 1e-6:
        return []
    cross = math.cos(psi) * dy - math.sin(psi) * dx
    side = 1.0 if cross >= 0 else -1.0
    for _ in range(2):
        cx, cy = x - side * rho * math.sin(psi), y + side * rho * math.cos(psi)
        dc = math.hypot(float(target[0]) - cx, float(target[1]) - cy)
        if dc > rho * (1 + 1e-9):
            break
        side = -side
    else:
        return []  # inside both circles (cannot happen for a point): nothing to plan
    theta = math.atan2(float(target[1]) - cy, float(target[0]) - cx) \
        + side * math.asin(min(1.0, rho / dc))
    sweep = ((theta - psi) * side) % TWO_PI
    if sweep > TWO_PI - 1e-9:
        sweep = 0.0
    moves: list[tuple] = [("arc", rho, side * sweep)] if sweep * rho > 1e-6 else []
    straight = math.sqrt(max(dc * dc - rho * rho, 0.0))
    if straight > 1e-6:
        moves.append(("line", straight))
    return moves


def _length(moves: list[tuple]) -> float:
    return sum(m[1] if m[0] == "line" else m[1] * abs(m[2]) for m in moves)


@dataclass(frozen=True)
class TurnGeometry:
    """The waypoints around a planned turn (horizontal, m; see :func:`plan_turn`).

    Attributes:
        target: the active waypoint W the plan leads to.
        previous: the waypoint just left (P), or None at the start of a leg.
        side_ref: the point before P (its turn's inside), unused without ``previous``.
        after: the waypoint after W, or None.
        origin: the point W's own turn is judged from (P, or the leg start).
        target_fly_over: W is flown over (the plan may end at W); else the plan only joins
            the leg P->W, ``anticipation`` m before W at the latest.
        anticipation: W's turn anticipation when it is flown by, m.
        join: the plan may end on the leg P->W (after leaving P); False = only at W
            (the approach to W), and the path must not cross the leg after W either.
        reach: with ``join`` False, W's reach radius (m): the leg after W is then judged
            only from where the path comes within it (core.turn_reach); 0 = all of it.
        free_last: W is the last waypoint (``after`` None) and the plan may also end at
            it with any heading (the waypoint legs' plans; the route builder's
            turn-arounds keep their joins, test_route_identity).
    """

    target: np.ndarray
    previous: np.ndarray | None
    side_ref: np.ndarray | None
    after: np.ndarray | None
    origin: np.ndarray
    target_fly_over: bool
    anticipation: float = 0.0
    join: bool = True
    reach: float = 0.0
    free_last: bool = False


def turn_anticipation(previous: np.ndarray, target: np.ndarray, after: np.ndarray,
                      radius: float) -> float:
    """W's turn anticipation when it is flown by (``TurnGeometry.anticipation``), m.

    R_din of the turn at ``target`` between the legs from ``previous`` and to ``after``
    at turn ``radius`` (m; METHOD.md eq. 39), the turn capped at 179 deg as the switcher
    caps it. The waypoint legs' plans and the route's turn-arounds both end before it.
    """
    turn = abs(wrap_angle(_course(target, after) - _course(previous, target)))
    return radius * math.tan(min(turn, math.radians(179.0)) / 2.0)


def _headings(geo: TurnGeometry) -> list[float]:
    """Arrival headings tried at a flown-over target (``REVERSED_OFFSETS`` too)."""
    out = [TWO_PI * k / HEADING_SAMPLES for k in range(HEADING_SAMPLES)]
    inbound = _course(geo.origin, geo.target)
    out.append(inbound)
    if geo.after is not None:
        outbound = _course(geo.target, geo.after)
        out += [outbound, inbound + wrap_angle(outbound - inbound) / 2.0]
        out += [outbound + math.pi + offset for offset in REVERSED_OFFSETS]
    return out


def _toward(pose: Pose, target: np.ndarray, rho: float, ramps: Ramps | None) -> list[tuple]:
    """:func:`turn_toward`, with ``ramps`` its turn ramped (the plain one if it cannot be)."""
    if ramps is None:
        return turn_toward(pose, target, rho)
    plain = turn_toward(ramps.virtual_start(pose), target, ramps.plan_radius)
    sweep = sum(m[2] for m in plain if m[0] == "arc")
    line = sum(m[1] for m in plain if m[0] == "line")
    letter = "L" if sweep > 0 else "R"
    moves = ramps.moves(f"{letter}S{letter}", (abs(sweep), line / ramps.plan_radius, 0.0))
    if moves is None:
        return turn_toward(pose, target, rho)
    if len(moves) >= 2 and moves[-1][0] == moves[-2][0] == "line":
        moves.pop()  # the straight beyond the target (the word's end shift): not flown
    return moves


def _next_cost(geo: TurnGeometry, heading: float, rho: float,
               ramps: Ramps | None = None, limit: float = math.inf) -> float:
    """:func:`_next_cost_steps` run at once."""
    return finish(_next_cost_steps(geo, heading, rho, ramps, limit))


def _next_cost_steps(geo: TurnGeometry, heading: float, rho: float,
                     ramps: Ramps | None = None, limit: float = math.inf) -> Steps[float]:
    """Cost of going on from a flown-over target W with ``heading`` to the waypoint after.

    The cheaper of the plain turn (turn towards it, then straight: what the carrot does)
    and a turn-around that joins the leg beyond W at one of the join stations (what the
    next plan can do), each with its overshoot beyond that leg; with ``ramps`` both
    ramped (a small correction ramped flies farther on before it turns).

    Exact when below ``limit``; otherwise some value >= ``limit`` (the joins that cannot
    come below it are not planned: the caller drops a candidate costing that much).
    """
    if geo.after is None:
        return 0.0
    w, n = geo.target, geo.after
    pose = (float(w[0]), float(w[1]), heading)
    side = _side(geo.origin, w, n)
    moves = _toward(pose, n, rho, ramps)
    points, _ = walk(pose, moves)
    arc = sum(m[1] * abs(m[2]) for m in moves if m[0] == "arc")
    best = OFF_LEG_WEIGHT * arc + (_length(moves) - arc) \
        + OVERSHOOT_WEIGHT * beyond(points, w, n, side)
    yield walk_evaluations(moves)
    leg = math.hypot(*(n[:2] - w[:2]))
    course = _course(w, n)
    # Best first: a join station's lower bound, then its words' costs without the
    # overshoot (which only adds); the first entry costing at least the best so far (or
    # ``limit``) ends the search (the result is a minimum: the order does not change it).
    # A path onto the leg turns by the heading change at least, at radius rho at least.
    turn = abs(wrap_angle(course - heading)) * rho * (1.0 - 1e-9)
    queue: list[tuple] = []
    for order, station in enumerate(JOIN_STATIONS):
        s = station * rho
        if s > leg - rho:
            break
        queue.append((OFF_LEG_WEIGHT * max(s, turn) + leg - s, order, s, None))
    heapq.heapify(queue)
    order = len(queue)
    while queue:
        cost, _, s, path = heapq.heappop(queue)
        cap = min(best, limit)
        if cost >= cap:
            break
        if path is None:  # a station: its words
            j = w[:2] + (n[:2] - w[:2]) * (s / leg)
            for length, path in _words(pose, (float(j[0]), float(j[1]), course), rho, ramps):
                order += 1
                heapq.heappush(queue, (OFF_LEG_WEIGHT * length + leg - s, order, s, path))
            yield 1
            continue
        moves = _path_moves(path, rho, ramps)
        best = min(best, cost + OVERSHOOT_WEIGHT * overshoot(pose, moves, [(w, n, side)],
                                                            OVERSHOOT_WEIGHT, cost, cap))
        yield walk_evaluations(moves)
    return best


def _ends(geo: TurnGeometry, rho: float) -> list[tuple[Pose, float, float | None]]:
    """Candidate plan ends: (pose, straight length after it to W, heading at W).

    The cost after W is :func:`_next_cost` of that heading (None: nothing after W is
    costed, a join onto a fly-by target's leg).
    """
    ends: list[tuple[Pose, float, float | None]] = []
    w = geo.target
    if geo.previous is not None and geo.join:
        p = geo.previous
        leg = math.hypot(*(w[:2] - p[:2]))
        course = _course(p, w)
        last = leg - (0.0 if geo.target_fly_over else geo.anticipation) - rho
        tail = course if geo.target_fly_over else None
        for station in JOIN_STATIONS:
            s = station * rho
            if s > last:
                break
            j = p[:2] + (w[:2] - p[:2]) * (s / leg)
            ends.append(((float(j[0]), float(j[1]), course), leg - s, tail))
    # The last waypoint (nothing after it) may be arrived at with any heading: on a last
    # leg shorter than 1.5 rho the only join station is the leg's start, which the
    # aircraft has just flown over, and the plan was a full loop (kinematic short_legs:
    # 3088 m, 20 s, to a waypoint 600 m away).
    if (geo.target_fly_over or geo.previous is None or not geo.join
            or (geo.free_last and geo.after is None)):
        for heading in _headings(geo):
            ends.append(((float(w[0]), float(w[1]), heading), 0.0, heading))
    return ends


def _next_cost_floor(geo: TurnGeometry, heading: float, rho: float,
                     ramped: bool = False) -> float:
    """A lower bound of :func:`_next_cost` for ``heading``, m (cheap: no search).

    The plain turn costs at least its cost without the overshoot. A join at station s
    is a path of length >= max(s, rho |d|) (it must turn by the heading change d onto the
    leg), so it costs >= ``1.5 max(s, rho |d|) + leg - s >= leg + 0.5 rho |d|``. Less a
    relative 1e-9 for rounding. ``ramped``: the turn is ramped, and bounded by its
    straight distance (the leg) only.
    """
    if geo.after is None:
        return 0.0
    w, n = geo.target, geo.after
    leg = math.hypot(*(n[:2] - w[:2]))
    if ramped:
        plain = leg
    else:
        moves = turn_toward((float(w[0]), float(w[1]), heading), n, rho)
        arc = sum(m[1] * abs(m[2]) for m in moves if m[0] == "arc")
        plain = OFF_LEG_WEIGHT * arc + (_length(moves) - arc)
    turn = abs(wrap_angle(_course(w, n) - heading))
    join = leg + (OFF_LEG_WEIGHT - 1.0) * rho * turn
    return min(plain, join) * (1.0 - 1e-9)


def _forbidden_lines(geo: TurnGeometry) -> list[tuple]:
    """The lines a plan must not cross, with the side it must stay on.

    The leg it flies into (beyond the waypoint just left) and the leg after its target.
    """
    lines = []
    if geo.previous is not None and geo.side_ref is not None:
        lines.append((geo.previous, geo.target, _side(geo.side_ref, geo.previous, geo.target)))
    if geo.after is not None and not geo.join and geo.reach <= 0.0:
        lines.append((geo.target, geo.after, _side(geo.origin, geo.target, geo.after)))
    return lines


def _words(pose: Pose, end: Pose, rho: float, ramps: Ramps | None) -> list[tuple]:
    """(length m, (word, normalised lengths)) of every candidate Dubins word, pose to end.

    With ``ramps`` the words are planned between its virtual poses and lengths are those
    of the ramped paths (words that cannot be ramped left out; core.turnaround_ramps).
    The moves are made when needed (:func:`_path_moves`).
    """
    if ramps is None:
        return [(length, (word, lengths)) for word, length, lengths
                in dubins_words(pose, end, rho) if max(lengths) > 1e-9]
    out = []
    for word, _, lengths in dubins_words(ramps.virtual_start(pose), ramps.virtual_end(end),
                                         ramps.plan_radius):
        length = ramps.length(word, lengths)
        if length is not None and length > 1e-9:
            out.append((length, (word, lengths)))
    return out


def _path_moves(path: tuple, rho: float, ramps: Ramps | None) -> list[tuple]:
    """The moves of a word of :func:`_words`."""
    return word_moves(*path, rho) if ramps is None else ramps.moves(*path)


def _candidates(pose: Pose, geo: TurnGeometry, ends: list, rho: float,
                ramps: Ramps | None = None) -> Steps[list[tuple]]:
    """Every (bound, end index, word index, length, path), by bound then order (in steps).

    The bound is the candidate's cost without its overshoot, with
    :func:`_next_cost_floor` for the cost after W; ``path`` as :func:`_words` makes it.
    """
    floors: dict[float, float] = {}
    out = []
    for i, (end, straight, heading) in enumerate(ends):
        if heading is not None and heading not in floors:
            floors[heading] = _next_cost_floor(geo, heading, rho, ramps is not None)
        tail_floor = 0.0 if heading is None else floors[heading]
        for k, (length, path) in enumerate(_words(pose, end, rho, ramps)):
            out.append((OFF_LEG_WEIGHT * length + straight + tail_floor, i, k, length, path))
        yield 1
    out.sort(key=lambda c: c[:3])
    return out


def _tail_limit(best_cost: float, base: float) -> float:
    """The cost after W from which a candidate of cost ``base`` + it loses, surely, m.

    ``base + tail > best_cost`` for every tail at least this (a relative 1e-9 above the
    difference: far more than its rounding); inf while nothing is planned.
    """
    if math.isinf(best_cost):
        return math.inf
    return best_cost - base + 1e-9 * (abs(best_cost) + abs(base) + 1.0)


def _tail(tails: dict, geo: TurnGeometry, heading: float | None, rho: float,
          ramps: Ramps | None, need: float) -> Steps[float | None]:
    """The cost after W left at ``heading`` (m), or None when it is at least ``need``.

    ``tails`` holds per heading (value, limit it was searched with): the value is exact
    when below that limit (or the limit is inf), else only known to be at least it
    (:func:`_next_cost`); searched again only when a candidate needs more than that.
    In steps (:func:`_next_cost_steps`).
    """
    tail, searched = tails.get(heading, (math.inf, -math.inf))
    known = tail < searched or searched == math.inf
    if not known and need > searched:
        tail = yield from _next_cost_steps(geo, heading, rho, ramps, need)
        tail, searched = tails[heading] = (tail, need)
        known = tail < searched or searched == math.inf
    if not known or (tail >= need and not math.isinf(need)):
        return None
    return tail


def plan_turn(pose: Pose, geo: TurnGeometry, rho: float,
              ramps: Ramps | None = None) -> SegmentPath | None:
    """:func:`scored_plan`'s path."""
    return scored_plan(pose, geo, rho, ramps)[1]


def scored_plan(pose: Pose, geo: TurnGeometry, rho: float, ramps: Ramps | None = None,
                limit: float = math.inf) -> tuple[float, SegmentPath | None]:
    """:func:`plan_search` run at once."""
    return finish(plan_search(pose, geo, rho, ramps, limit))


def plan_search(pose: Pose, geo: TurnGeometry, rho: float, ramps: Ramps | None = None,
                limit: float = math.inf) -> Steps[tuple[float, SegmentPath | None]]:
    """(cost m, the least-cost Dubins path (radius ``rho``, m) from ``pose``) (module doc).

    With ``ramps`` (their ``rho`` the same) every turn ramps its curvature in and out
    (core.turnaround_ramps: a lagging bank cannot fly the steps); the costs are those of
    the ramped paths.

    (inf, None) when there is nothing to plan (no candidate end, or with ``ramps`` no word
    that can be ramped) or nothing costs at most ``limit`` (the search stops there: a
    plan that would not be flown is not searched for). Of equal costs the first candidate
    (ends in :func:`_ends` order, words in ``dubins_words`` order) wins.

    Candidates are taken cheapest first by a lower bound of their cost
    (:func:`_candidates`); the cost after W (a search of its own, once per heading) and
    the overshoot (sampling the path, stopped once it costs too much) are computed only
    for candidates that can still win. The result is that of measuring every candidate
    in full (``test_turnaround.py`` checks it against that exhaustive search).

    A generator (:data:`Steps`): it yields after every evaluation (a batch of Dubins
    words, a path walked for its overshoot) so that a caller can spread the search over
    control steps (core.staged_turn); the result is the same however it is stepped.
    """
    lines = _forbidden_lines(geo)
    ends = _ends(geo, rho)
    # The cost after W per heading at W: (value, limit searched with; see _tail).
    tails: dict[float | None, tuple[float, float]] = {None: (0.0, math.inf)}
    # The plan after W starts there wings level (this one's last ramp ends at W).
    tail_ramps = None if ramps is None else replace(ramps, start_side=0.0)
    best_cost, best_key, best_moves = limit, (math.inf, math.inf), None
    for bound, i, k, length, path in (yield from _candidates(pose, geo, ends, rho, ramps)):
        if (bound, (i, k)) >= (best_cost, best_key):
            break  # every later candidate costs at least as much
        _, straight, heading = ends[i]
        base = OFF_LEG_WEIGHT * length + straight
        tail = yield from _tail(tails, geo, heading, rho, tail_ramps,
                                _tail_limit(best_cost, base))
        if tail is None:
            continue  # base + tail > best_cost: dropped as with the exact tail
        cost = base + tail
        if (cost, (i, k)) >= (best_cost, best_key):
            continue  # the overshoot only adds: no need to measure it
        moves = _path_moves(path, rho, ramps)
        if lines:
            stop = math.nextafter(best_cost, math.inf)  # a tie may still win on order
            cost += OVERSHOOT_WEIGHT * overshoot(pose, moves, lines, OVERSHOOT_WEIGHT, cost, stop)
            yield walk_evaluations(moves)
        if geo.reach > 0.0 and geo.after is not None and not geo.join:
            if (cost, (i, k)) >= (best_cost, best_key):
                continue  # the reach's overshoot only adds too
            side = _side(geo.origin, geo.target, geo.after)
            cost += REACH_OVERSHOOT_WEIGHT * reach_overshoot(pose, moves, geo.target,
                                                             geo.after, side, geo.reach)
            yield REACH_EVALUATIONS * walk_evaluations(moves)
        if (cost, (i, k)) < (best_cost, best_key):
            best_cost, best_key, best_moves = cost, (i, k), moves
    if best_moves is None:
        return math.inf, None
    return best_cost, SegmentPath(pose[0], pose[1], pose[2], best_moves, closed=False)

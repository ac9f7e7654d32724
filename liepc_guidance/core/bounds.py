"""Physical lower bounds on what any guidance law can achieve (for the benchmarks).

The aircraft flies at constant speed ``V`` with turn radius at least ``R_min`` and climbs
at most at ``V gamma_max`` (the small-angle plant's ``z' = V gamma``) or ``V sin gamma_max``
(the exact plant). With no wind its horizontal path is a curve of bounded curvature, so:

* **Loiter capture**: the pattern can be joined no sooner than along the shortest Dubins
  path at ``R_min`` from the start pose to a point of the pattern with the pattern's
  tangent heading: ``t >= min_s L_Dubins(start, pose(s)) / V``.
* **Cross-track after capture** (circles): capture is the cross-track error dropping
  below a threshold for good, so whatever of the approach lies within the threshold is
  counted after it. A tangential arrival cannot close that band faster than along the
  tightest arc tangent to the circle at the join point (from inside: the closing rate at
  gap ``e`` is at most ``sqrt(2 a e)``, ``a = V^2 (1/R_min - 1/R)``, or the aircraft could
  not stop on the circle; from outside ``a = V^2 (1/R_min + 1/R)``), so the time spent
  above any gap, and with it ``integral e^2 dt``, is at least that arc's
  (:func:`capture_tail`).
* **Climb**: ``t >= (|dz| - r) / climb_rate``, ``r`` the radius within which the waypoint
  counts as reached (3D distance).
* **Waypoint route**: the waypoints are left when the aircraft enters their switch disk
  (radius ``max(R_din, acceptance)`` for intermediate waypoints with the variable-range
  switch, the acceptance radius otherwise): the route takes at least the shortest chain
  of Dubins paths from the start pose through points on those disks, in order, with any
  heading at each, divided by ``V``; and at least the climb bound of the altitude changes.

The minimum over disk points and headings is found on a grid (``positions`` points on each
disk's boundary x ``headings`` headings, dynamic programming along the route) with a local
refinement for the loiter join; a grid minimum can exceed the true minimum by a few metres,
so the benchmark also flags any run that beats its bound. The bounds ignore wind (a tail
wind can beat them) and the bank and gamma-rate lags (which only make them looser).

Times in s, lengths in m, angles in rad, ENU (REP-103).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from liepc_guidance.core.dubins import dubins_length
from liepc_guidance.core.mission import LoiterLeg, Mission, WaypointLeg
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.switching import SwitchParams, switch_distance

Pose2 = tuple[float, float, float]


@dataclass(frozen=True)
class Bound:
    """A lower bound with the reasoning that produced it.

    Attributes:
        time: the bound, s.
        horizontal: horizontal (Dubins) part, s.
        vertical: climb part, s.
        kind: what was bounded (``capture``, ``route``, ``climb``, ``mission``).
    """

    time: float
    horizontal: float
    vertical: float
    kind: str


def climb_rate(params: ModelParams, exact: bool = False) -> float:
    """Largest climb rate, m/s: V gamma_max (small-angle plant) or V sin gamma_max."""
    return params.speed * (math.sin(params.gamma_max) if exact else params.gamma_max)


def climb_time(gain: float, params: ModelParams, exact: bool = False) -> float:
    """Least time to change altitude by ``gain`` metres, s."""
    return abs(gain) / climb_rate(params, exact)


def capture_length(start: Pose2, path: SegmentPath, rmin: float,
                   samples: int = 720) -> tuple[float, float]:
    """(least Dubins length to join ``path`` tangentially, arc length of the join point).

    The pattern is sampled every ``length / samples`` metres and the best sample refined
    on a grid 50 times finer around it.
    """
    def length_at(s: float) -> float:
        p = path.pose(s)
        return dubins_length(start, (p.x, p.y, p.psi), rmin)

    step = path.length / samples
    best_s = min((i * step for i in range(samples)), key=length_at)
    fine = [best_s + step * (k / 25.0 - 1.0) for k in range(51)]
    best_s = min(fine, key=length_at)
    return length_at(best_s), best_s % path.length if path.closed else best_s


def capture_time(start: Pose2, path: SegmentPath, params: ModelParams) -> float:
    """Least time to join a loiter pattern from ``start`` (x, y, psi), s."""
    return capture_length(start, path, params.min_turn_radius)[0] / params.speed


@dataclass(frozen=True)
class CaptureTail:
    """The least cross-track an arrival on a circle carries into the flight after capture.

    Attributes:
        integral: least ``integral xt^2 dt`` from the capture instant on, m^2 s.
        duration: how long the tightest arrival stays within the threshold before it is
            on the circle, s.
    """

    integral: float
    duration: float

    def rms(self, after: float) -> float:
        """Least cross-track RMS over ``after`` seconds from the capture instant, m."""
        return math.sqrt(self.integral / after) if after > 0.0 else math.inf


def capture_tail(radius: float, rmin: float, speed: float, threshold: float,
                 inside: bool = True, period: float = 0.0,
                 steps: int = 4000) -> CaptureTail:
    """The tightest arrival's cross-track within ``threshold`` of a circle (module doc).

    The arc of radius ``rmin`` tangent to the circle of ``radius`` at the join point, on
    its inside (internally tangent; ``inside``) or outside, is integrated backwards from
    the join point until its distance to the circle reaches ``threshold`` (trapezoid
    rule, ``steps`` pieces). ``period``: the metric's sample interval, s; its first
    sample below the threshold may come up to one interval after the crossing, so that
    interval is left out (a bound on the sampled sum, ``sum xt^2 period``). Lengths in
    m, ``speed`` in m/s.
    """
    if not 0.0 < rmin < radius or threshold <= 0.0 or speed <= 0.0:
        raise ValueError(f"need 0 < rmin < radius, threshold > 0, speed > 0; got rmin "
                         f"{rmin}, radius {radius}, threshold {threshold}, speed {speed}")
    # Centre of the arc at distance d from the circle's, on the join point's line.
    d = radius - rmin if inside else radius + rmin

    def gap(phi: float) -> float:
        r = math.sqrt(d * d + rmin * rmin + (2.0 if inside else -2.0) * d * rmin
                      * math.cos(phi))
        return abs(radius - r)

    lo, hi = 0.0, math.pi   # the angle along the arc at which the gap reaches threshold
    if gap(hi) < threshold:
        raise ValueError(f"the arc never leaves a {threshold} m band of the circle")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) < threshold else (lo, mid)
    duration = lo * rmin / speed
    end = max(0.0, lo - period * speed / rmin)   # the arc's angle one period later
    phis = np.linspace(0.0, end, steps + 1)
    values = np.array([gap(float(p)) for p in phis]) ** 2
    dt = end * rmin / speed / steps
    integral = float(dt * (values.sum() - 0.5 * (values[0] + values[-1])))
    return CaptureTail(integral, duration)


def _disk_states(center: np.ndarray, radius: float, positions: int,
                 headings: int) -> list[Pose2]:
    """Grid of poses on the boundary of a disk, every heading at every point."""
    out = []
    for i in range(positions):
        a = 2.0 * math.pi * i / positions
        x, y = center[0] + radius * math.cos(a), center[1] + radius * math.sin(a)
        out.extend((x, y, 2.0 * math.pi * k / headings) for k in range(headings))
    return out


def route_length(start: Pose2, waypoints: np.ndarray, radii: list[float], rmin: float,
                 positions: int = 16, headings: int = 24) -> float:
    """Least horizontal length (m) of a chain of Dubins paths through the switch disks.

    A pose already inside the next disk reaches it at no cost (the switcher fires at
    once), so it is carried over unchanged.
    """
    states: list[tuple[Pose2, float]] = [(start, 0.0)]
    for wp, radius in zip(np.asarray(waypoints, dtype=float), radii, strict=True):
        center = wp[:2]
        carried = [(p, c) for p, c in states
                   if math.hypot(p[0] - center[0], p[1] - center[1]) < radius]
        outside = [(p, c) for p, c in states
                   if math.hypot(p[0] - center[0], p[1] - center[1]) >= radius]
        targets = _disk_states(center, radius, positions, headings)
        new = []
        if outside:
            for goal in targets:
                cost = min(c + dubins_length(p, goal, rmin) for p, c in outside)
                new.append((goal, cost))
        states = carried + new
    return min(c for _, c in states)


def switch_radii(waypoints: np.ndarray, origin: np.ndarray, rmin: float,
                 params: SwitchParams) -> list[float]:
    """Radius within which each waypoint is left (the switcher's own rule), m."""
    pts = np.asarray(waypoints, dtype=float)
    radii = []
    for i in range(len(pts)):
        prev = np.asarray(origin, dtype=float) if i == 0 else pts[i - 1]
        nxt = pts[i + 1] if i + 1 < len(pts) else None
        radii.append(switch_distance(prev, pts[i], nxt, rmin, params))
    return radii


def vertical_time(start_z: float, waypoints: np.ndarray, radii: list[float],
                  params: ModelParams, exact: bool = False, start_slack: float = 0.0) -> float:
    """Least time for the altitude changes of a route, s.

    The altitude must pass through ``[z_i - r_i, z_i + r_i]`` in order (a waypoint is
    left within ``r_i`` of it in 3D), starting anywhere in ``start_z +- start_slack``.
    The least total altitude change is found exactly by keeping the interval of
    altitudes reachable at the least cost so far.
    """
    lo, hi, change = start_z - start_slack, start_z + start_slack, 0.0
    for wp, radius in zip(np.asarray(waypoints, dtype=float), radii, strict=True):
        a, b = wp[2] - radius, wp[2] + radius
        if hi < a:
            change, lo, hi = change + a - hi, a, a
        elif lo > b:
            change, lo, hi = change + lo - b, b, b
        else:
            lo, hi = max(lo, a), min(hi, b)
    return change / climb_rate(params, exact)


SwitchRule = Callable[[SwitchParams], SwitchParams]
"""A law's own switching applied to a leg's parameters (``GuidanceLaw.switch_params``)."""


def leg_switch(leg: WaypointLeg, switch: SwitchParams | None = None,
               rule: SwitchRule | None = None) -> SwitchParams:
    """The switching a waypoint leg is flown with: its own fields, then the law's rule."""
    sp = SwitchParams(**{**vars(switch or SwitchParams()),
                         "acceptance_radius": leg.acceptance_radius,
                         "variable_range": leg.switching == "variable_range"})
    return rule(sp) if rule is not None else sp


def route_time(start: tuple[float, float, float, float], leg: WaypointLeg,
               params: ModelParams, switch: SwitchParams | None = None,
               exact: bool = False, positions: int = 16, headings: int = 24,
               rule: SwitchRule | None = None) -> Bound:
    """Lower bound on the time to fly a waypoint leg from ``start`` (x, y, z, psi).

    ``rule`` is a law's own switching (a baseline that leaves waypoints farther away has a
    lower bound of its own).
    """
    sp = leg_switch(leg, switch, rule)
    rmin = params.min_turn_radius
    origin = np.array(start[:3], dtype=float)
    radii = switch_radii(leg.waypoints, origin, rmin, sp)
    horizontal = route_length((start[0], start[1], start[3]), leg.waypoints, radii, rmin,
                              positions, headings) / params.speed
    vertical = vertical_time(start[2], leg.waypoints, radii, params, exact)
    return Bound(max(horizontal, vertical), horizontal, vertical, "route")


def loiter_time(leg: LoiterLeg, start: Pose2 | None, params: ModelParams) -> float:
    """Time a loiter leg lasts at least: its duration, or its laps after the join, s."""
    if leg.duration is not None:
        return leg.duration
    if leg.turns is None:
        return math.inf
    path = leg.path()
    join = capture_time(start, path, params) if start is not None else 0.0
    return join + leg.turns * path.length / params.speed


def mission_time(mission: Mission, initial: np.ndarray, params: ModelParams,
                 switch: SwitchParams | None = None, exact: bool = False,
                 positions: int = 16, headings: int = 24,
                 rule: SwitchRule | None = None) -> Bound:
    """Lower bound on the time to complete ``mission`` from ``initial`` = [x, y, z, psi, gamma].

    Legs after the first start from where the previous leg ends: after a waypoint leg,
    anywhere in the last waypoint's acceptance disk, with any heading (the horizontal
    part is then the gap between disks); after a loiter, anywhere on the pattern at the
    loiter altitude. ``positions`` and ``headings`` set the grid of the first leg's
    Dubins chain (see :func:`route_length`); ``rule`` a law's own switching.
    """
    x0 = np.asarray(initial, dtype=float)
    horizontal = vertical = total = 0.0
    prev: WaypointLeg | LoiterLeg | None = None
    for leg in mission.legs:
        if isinstance(leg, LoiterLeg):
            start = (float(x0[0]), float(x0[1]), float(x0[3])) if prev is None else None
            t = loiter_time(leg, start, params)
            total += t
            horizontal += t
        elif prev is None:
            b = route_time((x0[0], x0[1], x0[2], x0[3]), leg, params, switch, exact,
                           positions, headings, rule)
            total, horizontal, vertical = total + b.time, horizontal + b.horizontal, \
                vertical + b.vertical
        else:
            t_h, t_v = _leg_after(prev, leg, params, switch, exact, rule)
            total, horizontal, vertical = total + max(t_h, t_v), horizontal + t_h, vertical + t_v
        prev = leg
    return Bound(total, horizontal, vertical, "mission")


def _leg_after(prev: WaypointLeg | LoiterLeg, leg: WaypointLeg, params: ModelParams,
               switch: SwitchParams | None, exact: bool,
               rule: SwitchRule | None = None) -> tuple[float, float]:
    """(horizontal, vertical) bounds of a waypoint leg that follows ``prev``, s.

    Straight-line distances between the disks (no heading constraint): looser than the
    Dubins chain, but valid whatever state the previous leg ends in.
    """
    pts = np.asarray(leg.waypoints, dtype=float)
    if isinstance(prev, LoiterLeg):
        path = prev.path()
        s, _ = path.nearest(float(pts[0, 0]), float(pts[0, 1]))
        p = path.pose(s)
        origin, slack = np.array([p.x, p.y, prev.altitude]), 0.0
    else:
        origin = np.asarray(prev.waypoints[-1], dtype=float)
        slack = leg_switch(prev, switch, rule).acceptance_radius
    sp = leg_switch(leg, switch, rule)
    radii = switch_radii(pts, origin, params.min_turn_radius, sp)
    length, here, before = 0.0, origin, slack
    for wp, radius in zip(pts, radii, strict=True):
        length += max(0.0, math.hypot(*(wp[:2] - here[:2])) - before - radius)
        here, before = wp, radius
    vertical = vertical_time(float(origin[2]), pts, radii, params, exact, start_slack=slack)
    return length / params.speed, vertical

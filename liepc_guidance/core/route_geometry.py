"""Route geometry: the flyable path through a waypoint leg, built once per leg.

The fillet / loop / climb construction, the altitude profile, the segment tables and the
check that the switcher, run along the built path, switches every waypoint. The route
reference that flies it is :class:`liepc_guidance.core.route.RouteReference`; the design
is described in :mod:`liepc_guidance.core.route`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from liepc_guidance.core.altitude_profile import AltitudeProfile
from liepc_guidance.core.clothoid import fillet_moves
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import (
    SegmentPath,
    wrap_angle,
)
from liepc_guidance.core.route_check import switch_failures
from liepc_guidance.core.route_s_turn import SPair, fly_s_turn
from liepc_guidance.core.route_samples import Trial, table_of_moves
from liepc_guidance.core.route_turtle import TINY as _TINY
from liepc_guidance.core.route_turtle import TWO_PI, Turtle
from liepc_guidance.core.switching import SwitchParams, switch_distance
from liepc_guidance.core.turnaround import TurnGeometry, plan_turn, turn_anticipation


@dataclass(frozen=True)
class RouteParams:
    """How a waypoint leg is turned into a route.

    Attributes:
        radius_factor: fillet and turn radius as a multiple of R_min (>= 1).
        climb_fraction: largest route climb angle as a fraction of gamma_max (0..1];
            below 1 it leaves the controller authority to correct altitude errors.
        gamma_ramp_rate: largest rate of change of the reference gamma, rad/s.
        lead: how far the reference may run ahead of the aircraft's projection, m.
        lag: how far it may stay behind the projection, m.
        switch_margin: closest approach of a fillet must be this far inside the
            waypoint's switching distance, m (room for tracking error).
        extension_factor: length of the straight after the last waypoint, in R_min.
        check_step: spacing of the samples on which the switcher is checked, m.
        window_back, window_ahead: projection search window around the previous
            projection, in R_min.
        replan_wind: rebuild the rest of the route when the wind estimate exceeds the
            wind its turns were planned for by this much, m/s.
        transition: length of the curvature ramps (clothoid staircases,
            ``core.clothoid``) into and out of every fillet, m: a lagging bank follows a
            ramp where it swings out of a curvature step (issue 13). 0 = the fillets'
            curvature steps (the route of an aircraft that rolls at once); the guidance
            sets ``FlyableParams.ramp_lag_factor * tau * V``.
        switch_lead: the flying switcher's lag lead (``WaypointSwitcher.lead_distance``,
            added to R_din at a turn) the route check rides the route with, m; the
            guidance sets it for the slowest ground speed in the planned wind. 0 = the
            switcher of an aircraft that rolls at once.
    """

    radius_factor: float = 1.1
    climb_fraction: float = 0.8
    gamma_ramp_rate: float = math.radians(2.0)
    lead: float = 0.0
    lag: float = 0.0
    switch_margin: float = 10.0
    extension_factor: float = 20.0
    check_step: float = 10.0
    window_back: float = 0.5
    window_ahead: float = 3.0
    replan_wind: float = 3.0
    transition: float = 0.0
    switch_lead: float = 0.0

    def __post_init__(self) -> None:
        """Reject values that cannot give a flyable route."""
        if not self.radius_factor >= 1.0:
            raise ValueError(f"radius_factor must be >= 1, got {self.radius_factor}")
        if not 0.0 < self.climb_fraction <= 1.0:
            raise ValueError(f"climb_fraction must be in (0, 1], got {self.climb_fraction}")
        positive = ("gamma_ramp_rate", "extension_factor", "check_step", "window_ahead",
                    "replan_wind")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("lead", "lag", "switch_margin", "window_back", "transition",
                     "switch_lead"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass
class RouteGeometry:
    """A built route: horizontal path, altitude profile, and where the waypoints are.

    Attributes:
        path: the horizontal path (open), starting at the aircraft.
        profile: altitude over the path's arc length.
        waypoint_s: arc length of each waypoint's closest point, m.
        approach: course of the straight leading to each waypoint, rad.
        fly_over: True where the waypoint is flown over instead of filleted.
        loops: number of helical climb/descent circles before each waypoint.
        radius: fillet and turn radius, m.
        min_turn_radius: R_min of the aircraft, m.
        route_length: arc length of the last waypoint (the extension excluded), m.
        unserved: waypoints that a switcher riding the ideal route would not count as
            reached or switched even when flown over, and with the fly-by waypoint before
            them flown over too (e.g. one the orbit rule gives up on the climbing circles
            about it). Such a route is never flown: ``RouteRequest.build`` refuses it
            (``route.UnservableRouteError``, issue 13).
    """

    path: SegmentPath
    profile: AltitudeProfile
    waypoint_s: np.ndarray
    approach: np.ndarray
    fly_over: list[bool]
    loops: list[int]
    radius: float
    min_turn_radius: float
    route_length: float = 0.0
    unserved: list[int] = field(default_factory=list)
    table: tuple | None = field(default=None, repr=False, compare=False)
    """Segment arrays for vectorised sampling (filled on first use)."""


@dataclass
class _Plan:
    """Inputs of one route build (everything but the fly-over and loop choices)."""

    start: np.ndarray  # x, y, z, psi
    waypoints: np.ndarray  # k x 3
    radius: float
    floor: float  # the smallest fillet radius: R_min over the ground (downwind), m
    gamma_route: float
    speed: float
    params: RouteParams
    extension: float
    ramp_in: bool = True  # the turn from the start pose ramps in (it is flown straight)
    switch: SwitchParams = field(default_factory=SwitchParams)   # the switcher's rules
    plain: list[bool] = field(default_factory=list)
    """Waypoints turned without curvature ramps (their ramped fillet failed the check)."""
    on_altitude: list[bool] = field(default_factory=list)
    """Waypoints passed at their own altitude (all, once the route failed the check with
    early climbs: :func:`_early_climb`)."""

    def __post_init__(self) -> None:
        # Python floats: the same arithmetic, without numpy scalars.
        self.waypoints_list = self.waypoints.tolist()
        self.plain = self.plain or [False] * len(self.waypoints)
        self.on_altitude = self.on_altitude or [False] * len(self.waypoints)


@dataclass
class _Pass:
    """One horizontal build: the turtle, waypoint arc lengths and approach courses.

    ``marks[i]``: the turtle's (x, y, psi, s, number of moves) before waypoint i, where a
    later build with the same choices before i resumes (:func:`_horizontal`).
    """

    turtle: Turtle
    ws: list[float]
    approach: list[float]
    marks: list[tuple[float, float, float, float, int]]


def _horizontal(plan: _Plan, fly_over: list[bool], loops: dict[int, tuple[int, float]],
                resume: _Pass | None = None, at: int = 0) -> _Pass:
    """Build the horizontal path.

    The approach course of a waypoint is the heading of the straight that leads to it.
    Climb circles turn to the side of the turn that follows the waypoint (left if none).
    With ``resume``, a build whose fly-over flags and circles before waypoint ``at`` were
    these: its moves before ``at`` are taken as they are (the same floats), the rest built.
    """
    if resume is None or at == 0:
        x0, y0, _, psi0 = plan.start
        turtle = Turtle(float(x0), float(y0), float(psi0))
        ws, approach, marks = [], [], []
        at = 0
    else:
        x, y, psi, s, count = resume.marks[at]
        turtle = Turtle(x, y, psi)
        turtle.s, turtle.moves = s, resume.turtle.moves[:count]
        ws, approach, marks = resume.ws[:at], resume.approach[:at], resume.marks[:at]
    wps = plan.waypoints_list
    for i in range(at, len(wps)):
        marks.append((turtle.x, turtle.y, turtle.psi, turtle.s, len(turtle.moves)))
        nxt = wps[i + 1] if i + 1 < len(wps) else None
        dist, fillet = _to_waypoint(turtle, plan, i, nxt, loops.get(i), fly_over[i])
        approach.append(turtle.approach)
        if fillet is not None:
            _fly_fillet(turtle, dist, ws, *fillet)
            continue
        if not _room_taken(plan, i, nxt, fly_over):
            fly_over[i] = True  # no fillet (last waypoint, or it does not fit): fly over
        turtle.line(dist)
        ws.append(turtle.s)
        if nxt is not None:
            _turn_around(turtle, plan, i, fly_over)
    turtle.line(plan.extension)
    return _Pass(turtle, ws, approach, marks)


def _to_waypoint(turtle: Turtle, plan: _Plan, i: int, nxt: list[float] | None,
                 loop: tuple[int, float] | None,
                 fly_over: bool) -> tuple[float, tuple | None]:
    """Turn toward waypoint ``i``, fly its climb circles: (distance left, its fillet).

    The fillet is :func:`_fillet`'s (None: flown over). With curvature ramps the turn
    toward ``w`` and the fillet after it take more room than the plain arcs (about a
    ramp's length): where the ramped fillet does not fit, the two are built again with
    half, then a quarter of the ramp, then none (the plain arcs, which fitted before
    ramps existed; waypoints_three_wind's S-turn onto its first waypoint, issue 13).
    ``turtle.approach`` is the course of the straight to ``w``. A waypoint in
    ``plan.plain`` (its ramped fillet failed the switch check) is turned without ramps.
    Where the ramped fillet does not fit because the turn toward ``w`` turns the other
    way (an S-turn), the two are planned together first (``core.route_s_turn``).
    """
    w = plan.waypoints_list[i]
    ramp = 0.0 if plan.plain[i] else plan.params.transition
    mark = (turtle.x, turtle.y, turtle.psi, turtle.s, len(turtle.moves))
    for scale in (1.0, 0.5, 0.25, 0.0) if ramp > 0.0 else (0.0,):
        turtle.x, turtle.y, turtle.psi, turtle.s = mark[:4]
        del turtle.moves[mark[4]:]
        turtle.turn_toward(w[0], w[1], plan.radius, scale * ramp,
                           ramp_in=plan.ramp_in or bool(turtle.moves))
        turtle.approach = turtle.psi
        dpsi = 0.0
        if nxt is not None:
            dpsi = wrap_angle(math.atan2(nxt[1] - w[1], nxt[0] - w[0]) - turtle.psi)
        if loop is not None:
            turtle.loop(loop[1], loop[0], 1.0 if dpsi >= 0 else -1.0)
        dist = math.hypot(w[0] - turtle.x, w[1] - turtle.y)
        if nxt is None or fly_over or abs(dpsi) >= math.radians(179.0):
            return dist, None
        leg_out = math.hypot(nxt[0] - w[0], nxt[1] - w[1])
        fillet = _fillet(plan, dist, leg_out, dpsi, scale * ramp)
        if fillet is not None:
            return dist, fillet
        if scale == 1.0 and loop is None and plan.ramp_in:
            prev = plan.start[:3] if i == 0 else plan.waypoints[i - 1]
            pair = SPair(prev, plan.waypoints[i], plan.waypoints[i + 1], plan.radius,
                         plan.radius, plan.switch, plan.params.switch_margin,
                         plan.params.switch_lead)
            s_turn = fly_s_turn(turtle, mark, pair, ramp)
            if s_turn is not None:
                turtle.approach = turtle.psi
                return s_turn
    return dist, None


def _room_taken(plan: _Plan, i: int, nxt: list[float] | None, fly_over: list[bool]) -> bool:
    """Whether waypoint ``i``'s fillet may fit once the one before is plain (then it is).

    A ramped fillet ends farther along the leg than a plain one: the next fillet may
    lack the room it had without ramps. Then the one before is made plain
    (``plan.plain``) instead of flying ``i`` over; :func:`_settled` rebuilds from there
    (random routes: 18 of 120 had more fly-overs and 4 more unserved waypoints without).
    """
    if (plan.params.transition <= 0.0 or nxt is None or fly_over[i] or i == 0
            or fly_over[i - 1] or plan.plain[i - 1]):
        return False
    plan.plain[i - 1] = True
    return True


def _turn_around(turtle: Turtle, plan: _Plan, i: int, fly_over: list[bool]) -> None:
    """After flying over waypoint ``i``: the planned turn that joins the next leg.

    The turnaround planner's least-cost Dubins path (:func:`core.turnaround.plan_turn`,
    the one the waypoint legs fly after a fly-over) onto the leg to the next waypoint,
    from the side of the leg before (no swing beyond it), ending before the next
    waypoint's own turn anticipation. Without it the next iteration turns straight at the
    next waypoint, which swings ~2R beyond the new leg on a hairpin (888 m on
    hairpin_175, 1075 m in a 15 m/s tail wind; issue 13). Nothing to plan: that turn.
    """
    wps = plan.waypoints
    w, nxt = wps[i], wps[i + 1]
    side_ref = wps[i - 1] if i > 0 else plan.start[:3]
    after = wps[i + 2] if i + 2 < len(wps) else None
    anticipation = 0.0
    if after is not None and not fly_over[i + 1]:
        anticipation = turn_anticipation(w, nxt, after, plan.radius)
    geo = TurnGeometry(nxt, w, side_ref, after, w, False, anticipation)
    path = plan_turn((turtle.x, turtle.y, turtle.psi), geo, plan.radius)
    for seg in [] if path is None else path.segments:
        if seg.kappa == 0.0:
            turtle.line(seg.length)
        else:
            turtle.arc(1.0 / abs(seg.kappa), math.copysign(seg.length * abs(seg.kappa),
                                                           seg.kappa))


def _settled(plan: _Plan, fly_over: list[bool], loops: dict[int, tuple[int, float]],
             resume: _Pass | None, at: int) -> _Pass:
    """:func:`_horizontal`, again from where the flags the pass set itself change moves.

    A pass flies over a waypoint whose fillet does not fit only when it gets there, after
    it planned the turn-around before it with that waypoint's old flag: it is built again
    from there until no flag changes (flags only go to True: at most one pass per flag).
    """
    while True:
        flags, plain = list(fly_over), list(plan.plain)
        resume = _horizontal(plan, fly_over, loops, resume, at)
        at = min(_resume_at(flags, fly_over), _resume_at(plain, plan.plain))
        if at >= len(fly_over):
            return resume


def _resume_at(before: list[bool], after: list[bool]) -> int:
    """The waypoint a pass resumes at after the fly-over flags went from ``before``.

    One before the first flag that changed (also the ones a pass set itself, when no
    fillet fit): the turn-around after a flown-over waypoint i is planned with waypoint
    i + 1's flag (its turn anticipation), so a flag changed at j changes j - 1's moves.
    """
    changed = [j for j, (b, a) in enumerate(zip(before, after, strict=True)) if b != a]
    return max(0, changed[0] - 1) if changed else len(after)


def _fly_fillet(turtle: Turtle, dist: float, ws: list[float], r: float, dpsi: float,
                moves: list[tuple] | None, tangent: float) -> None:
    """The straight to a fillet of ``dpsi`` at ``r`` and the fillet; its waypoint's s.

    ``moves``/``tangent``: the ramped fillet (:func:`core.clothoid.fillet_moves`), None:
    the plain arc (the same floats as before ramps existed). The waypoint's arc length
    is the fillet's middle (symmetric: its closest point to the waypoint).
    """
    if moves is None:
        turtle.line(dist - r * math.tan(abs(dpsi) / 2.0))
        ws.append(turtle.s + r * abs(dpsi) / 2.0)
        turtle.arc(r, dpsi)
        return
    turtle.line(dist - tangent)
    length = sum(rr * abs(a) for _, rr, a in moves)
    ws.append(turtle.s + 0.5 * length)
    # Symmetric: it ends ``tangent`` past the straights' intersection on the leg out
    # (the pose in closed form: 17 arcs per fillet, 1000-waypoint routes).
    psi, end = turtle.psi, turtle.psi + sum(a for _, _, a in moves)
    turtle.x += tangent * (math.cos(psi) + math.cos(end))
    turtle.y += tangent * (math.sin(psi) + math.sin(end))
    turtle.psi, turtle.s = end, turtle.s + length
    turtle.moves.extend(m for m in moves if abs(m[2]) * m[1] > _TINY)   # no empty arc


def _fillet(plan: _Plan, straight_in: float, leg_out: float, dpsi: float,
            ramp: float) -> tuple[float, float, list[tuple] | None, float] | None:
    """(radius, dpsi, ramped moves or None, tangent length) of a fillet, None: none fits.

    Without ramps (``RouteParams.transition`` 0) :func:`_fillet_radius`'s plain arc. With
    them the ramped fillet at the route's radius if it fits the straights, else the
    radius it fits at (the tangent length is about ``L / 2 + (r + L^2 / 24 r) tan``,
    solved for r and checked exactly) down to ``plan.floor``, else the plain arc as
    without ramps (a curvature step beats a fly-over).
    """
    r = _fillet_radius(plan, straight_in, leg_out, dpsi)
    if ramp <= 0.0 or r is None:
        return None if r is None else (r, dpsi, None, 0.0)
    room = min(straight_in, leg_out * (1.0 - 1e-9))
    moves, tangent = fillet_moves(plan.radius, dpsi, ramp)
    if tangent <= room:
        return plan.radius, dpsi, moves, tangent
    tan_half = math.tan(abs(dpsi) / 2.0)
    free = room - 0.5 * ramp
    disc = free * free - tan_half * tan_half * ramp * ramp / 6.0
    if free > 0.0 and disc >= 0.0:
        fit = (free + math.sqrt(disc)) / (2.0 * tan_half)
        for _ in range(4):   # the estimate leaves out the staircase's small terms
            if fit < plan.floor:
                break
            moves, tangent = fillet_moves(fit, dpsi, ramp)
            if tangent <= room:
                return fit, dpsi, moves, tangent
            fit *= 1.0 - 2.0 * (tangent - room) / max(room, _TINY)
    return None


def _fillet_radius(plan: _Plan, straight_in: float, leg_out: float,
                   dpsi: float) -> float | None:
    """Radius of the fillet of a turn ``dpsi`` (rad), or None when none fits.

    The route's radius, else the largest that fits the ``straight_in`` m left before the
    waypoint and the ``leg_out`` m after it, down to ``plan.floor`` (R_min over the
    ground in the planned wind, what the bank limit holds downwind): a turn planned a
    little tighter than the margin asks beats flying the waypoint over (a 90 deg turn
    then swings ~R beyond the next leg: waypoints_three_wind's 543 m, issue 13).
    """
    tan_half = math.tan(abs(dpsi) / 2.0)
    if tan_half <= 0.0:
        return plan.radius
    fits = min(straight_in, leg_out * (1.0 - 1e-9)) / tan_half
    if fits >= plan.radius:
        return plan.radius
    return fits if fits >= plan.floor else None


def _early_climb(plan: _Plan, ws: list[float], fly_over: list[bool]) -> list[float]:
    """Altitude offsets (m) at which the profile passes each waypoint.

    Like an FMS whose next waypoint is higher than its leg can climb to, the route
    starts that climb on the leg before (from the start position on the first one): it
    passes the fly-by waypoint before it up to half its switching distance above (below,
    for a descent), as far as ``gamma_route`` allows. Fly-over waypoints, and those
    of a route that failed the switch check with early climbs (``_Plan.on_altitude``),
    are met exactly.
    """
    pts = plan.waypoints_list
    offsets = [0.0] * len(pts)
    z_prev, s_prev, prev = float(plan.start[2]), 0.0, plan.start[:3].tolist()
    for i in range(len(pts) - 1):
        z, dz_next = pts[i][2], pts[i + 1][2] - pts[i][2]
        if (not fly_over[i] and not plan.on_altitude[i]
                and abs(dz_next) / plan.gamma_route > ws[i + 1] - ws[i] + _TINY):
            d = math.copysign(1.0, dz_next)
            allow = 0.5 * switch_distance(np.array(prev), np.array(pts[i]),
                                          np.array(pts[i + 1]), plan.radius, plan.switch)
            # From the start: less the altitude the ramp-in from level flight costs.
            ramp = _start_ramp(plan) if i == 0 else 0.0
            room = plan.gamma_route * (ws[i] - s_prev - ramp) - d * (z - z_prev)
            if ws[i] - s_prev < 5.0 * ramp:   # room for both ramps of the section
                room = 0.0
            offsets[i] = d * min(max(room, 0.0), allow, abs(dz_next))
        z_prev, s_prev, prev = z + offsets[i], ws[i], pts[i]
    return offsets


def _start_ramp(plan: _Plan) -> float:
    """Half the ramp (m) from level flight to ``gamma_route`` at ``gamma_ramp_rate``."""
    return plan.speed * plan.gamma_route / (2.0 * plan.params.gamma_ramp_rate)


def _climb_loops(plan: _Plan, ws: list[float],
                 offsets: list[float]) -> dict[int, tuple[int, float]]:
    """Helical circles (count, radius) needed before each waypoint to respect gamma."""
    loops = {}
    z_prev, s_prev = float(plan.start[2]), 0.0
    for i, (w, s) in enumerate(zip(plan.waypoints, ws, strict=True)):
        needed = abs(float(w[2]) + offsets[i] - z_prev) / plan.gamma_route
        extra = needed - (s - s_prev)
        if extra > _TINY:
            circle = TWO_PI * plan.radius
            turns = max(1, int(extra // circle))
            loops[i] = (turns, max(plan.radius, extra / (TWO_PI * turns)))
        z_prev, s_prev = float(w[2]) + offsets[i], s
    return loops


def _profile(plan: _Plan, ws: list[float], total: float,
             loops: dict[int, tuple[int, float]], offsets: list[float]) -> AltitudeProfile:
    """Altitude profile through the waypoints' altitudes at their arc lengths.

    A section with climb circles climbs at the route's limit and is level before: its
    circles can be longer than the climb needs, and a gentle climb would keep the
    aircraft within the switcher's pass-by altitude band while a circle takes it
    past the waypoint. ``offsets``: :func:`_early_climb`'s.
    """
    s_ctrl, z_ctrl = [0.0], [float(plan.start[2])]
    for i, (w, s) in enumerate(zip(plan.waypoints, ws, strict=True)):
        z = float(w[2]) + offsets[i]
        needed = abs(z - z_ctrl[-1]) / plan.gamma_route
        if i in loops and s - needed > s_ctrl[-1] + _TINY:
            s_ctrl.append(s - needed)
            z_ctrl.append(z_ctrl[-1])
        s_ctrl.append(s)
        z_ctrl.append(z)
    grads = []
    for j in range(1, len(s_ctrl)):
        ds = s_ctrl[j] - s_ctrl[j - 1]
        g = (z_ctrl[j] - z_ctrl[j - 1]) / ds if ds > _TINY else 0.0
        grads.append(max(-plan.gamma_route, min(plan.gamma_route, g)))
    grads.append(0.0)  # level flight on the extension
    spans = [s_ctrl[j] - s_ctrl[j - 1] for j in range(1, len(s_ctrl))] + [total - ws[-1]]
    knots_s, knots_g = [0.0], [grads[0]]
    if offsets[0] != 0.0:
        # An early climb from the start ramps in from level flight over 2 w and keeps
        # z exact at the first waypoint: gamma' (span - w) = dz (room: _early_climb).
        w = _start_ramp(plan)
        grads[0] = (z_ctrl[1] - z_ctrl[0]) / (s_ctrl[1] - w)
        knots_s, knots_g = [0.0, 2.0 * w], [0.0, grads[0]]
    for i, s in enumerate(s_ctrl[1:]):
        dg = grads[i + 1] - grads[i]
        w = plan.speed * abs(dg) / (2.0 * plan.params.gamma_ramp_rate)
        w = min(w, 0.45 * spans[i], 0.45 * spans[i + 1])
        knots_s += [s - w, s + w]
        knots_g += [grads[i], grads[i + 1]]
    knots_s.append(max(total, knots_s[-1]))
    knots_g.append(0.0)
    return AltitudeProfile(z_ctrl[0], knots_s, knots_g)


def _demote(plan: _Plan, route: RouteParams, failed: list[int], fly_over: list[bool]) -> None:
    """Failed waypoints: a ramped turn first becomes a plain one, then a fly-over."""
    for i in failed:
        if route.transition > 0.0 and not plan.plain[i]:
            plan.plain[i] = True
        else:
            fly_over[i] = True


def _last_fly_by(fly_over: list[bool], index: int) -> int | None:
    """The last waypoint before ``index`` that is flown by (None: none is)."""
    return next((i for i in range(index - 1, -1, -1) if not fly_over[i]), None)


def build_route(start: np.ndarray, waypoints: np.ndarray, params: ModelParams,
                switch: SwitchParams, origin: np.ndarray | None = None,
                route: RouteParams | None = None, wind_speed: float = 0.0,
                required: tuple[bool, ...] | None = None,
                start_kappa: float = 0.0) -> RouteGeometry:
    """Build the route from ``start`` = [x, y, z, psi] through ``waypoints`` (k x 3).

    ``origin`` is the point the switcher measures the first leg from (default: the
    start position). ``wind_speed`` (m/s) widens the turns to the ground-track radius
    the aircraft can hold downwind, ``(V + w)^2 / (g tan phi_max)``. Waypoints the
    fillet geometry cannot serve are flown over (see the module docstring), and so is the
    fly-by waypoint before one missed though flown over (the switcher was still on it when
    the route passed); those that fail the switch check even then are listed in
    ``RouteGeometry.unserved``.
    ``required`` marks the mission's fly-over waypoints (flown over, switched only within
    the acceptance radius). ``start_kappa`` (1/m): the curvature flown at the start; not
    0 (a replan on a curve), the first turn is not ramped in (``RouteParams.transition``).
    """
    route = route or RouteParams()
    start = np.asarray(start, dtype=float)
    wps = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if wps.shape[1] != 3 or len(wps) == 0:
        raise ValueError(f"waypoints must be a non-empty k x 3 array, got shape {wps.shape}")
    rmin = params.min_turn_radius
    origin = start[:3] if origin is None else np.asarray(origin, dtype=float)
    # R_min over the ground downwind: the flying switcher's R_din radius in this wind.
    ground = rmin * ((params.speed + abs(wind_speed)) / params.speed) ** 2
    radius = route.radius_factor * ground
    plan = _Plan(start=start, waypoints=wps, radius=radius, floor=ground,
                 gamma_route=route.climb_fraction * params.gamma_max, speed=params.speed,
                 params=route, extension=route.extension_factor * rmin,
                 ramp_in=start_kappa == 0.0, switch=switch)
    fly_over = list(required) if required else [False] * len(wps)
    level, changed = None, 0
    for _ in range(2 * len(wps) + 2):   # + 1: the early climbs given up
        # Without circles first (they depend on its arc lengths), then with them; each
        # resumes where its inputs first differ from the build it resumes.
        flags, plain = list(fly_over), list(plan.plain)
        if changed < len(wps):   # else only the early climbs changed (0 the first time)
            level = _settled(plan, fly_over, {}, level, changed)
        offsets = _early_climb(plan, level.ws, fly_over)
        loops = _climb_loops(plan, level.ws, offsets)
        built = _settled(plan, fly_over, loops, level, min(loops)) if loops else level
        turtle, ws, approach = built.turtle, built.ws, built.approach
        table = table_of_moves(float(start[0]), float(start[1]), float(start[3]), turtle.moves)
        total = float(table[0][-1])
        trial = Trial(profile=_profile(plan, ws, total, loops, offsets), waypoint_s=np.array(ws),
                      approach=np.array(approach), table=table, radius=plan.radius)
        # Checked as the flying switcher rides it: over the waypoints flown over so far
        # (RouteReference makes the switcher adopt them), so ``unserved`` is what it misses.
        failures = switch_failures(trial, wps, origin, rmin, switch, route.check_step,
                                   route.switch_margin, tuple(fly_over), turn_radius=radius,
                                   lead=route.switch_lead)
        failed = [i for i in failures if not fly_over[i]]
        if not failed:
            # Missed though flown over: the switcher was still on an earlier waypoint
            # when the route passed it (a fillet that did not switch where it turned, and
            # the switch came when the route happened to come back): fly that one over.
            failed = sorted({late for i in failures
                             if (late := _last_fly_by(fly_over, i)) is not None})
        if not failed:
            break
        if any(offsets):
            # A route that fails with early climbs is built without them (their changed
            # circles move every waypoint after them), then as before: never worse.
            plan.on_altitude = [True] * len(wps)
            changed = len(wps)
            continue
        _demote(plan, route, failed, fly_over)
        changed = min(_resume_at(flags, fly_over), _resume_at(plain, plan.plain))
    path = SegmentPath(float(start[0]), float(start[1]), float(start[3]), turtle.moves,
                       closed=False)
    geometry = RouteGeometry(
        path=path, profile=trial.profile, waypoint_s=trial.waypoint_s,
        approach=trial.approach, fly_over=list(fly_over),
        loops=[loops.get(i, (0, 0.0))[0] for i in range(len(wps))], radius=plan.radius,
        min_turn_radius=rmin, route_length=ws[-1], unserved=failures, table=table)
    if geometry.unserved and route.transition > 0.0:
        # Ramps never make a route unservable that the plain turns serve (random routes:
        # 1 of 120 would have been refused, 3 more with more unserved waypoints).
        plain = build_route(start, wps, params, switch, origin, replace(route, transition=0.0),
                            wind_speed, required, start_kappa)
        if len(plain.unserved) < len(geometry.unserved):
            return plain
    return geometry

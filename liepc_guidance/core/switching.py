"""Variable-range waypoint switching (paper section III.4, METHOD.md section 6).

For the active waypoint B with previous point A and next waypoint C:

    chi_AB = atan2(yB - yA, xB - xA)
    dpsi   = wrap(chi_BC - chi_AB)
    R_din  = R_min * tan(|dpsi| / 2)

and the switch to C happens once the distance to B falls below
``max(R_din, acceptance)``. ``R_din`` is capped at ``max_switch_fraction`` of the
length of the leg A->B (a reading: a 180 deg reversal would otherwise ask to switch
at infinity).

Pass-by rule (never orbit a waypoint forever). A waypoint that the aircraft cannot
enter (it lies inside the turn circle, or the altitude gain needs more distance than
the leg has) is handled by two documented rules, each reported as an event:

* ``passed`` -- the horizontal distance to B reaches a local minimum that is below
  ``pass_radius`` (default 2 R_min) while the altitude error is within
  ``pass_vertical_tolerance``, and the aircraft is beyond the line through B normal to
  the leg: it has flown past B as close as its turn radius allowed.
* ``abandoned`` -- the bearing to B has wound ``max_orbits`` full turns without the
  closest 3D approach improving by more than the acceptance radius: the aircraft is
  orbiting with no progress (a spiral climb that gains altitude keeps improving and is
  never abandoned).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from liepc_guidance.core.events import EventKind
from liepc_guidance.core.references import wrap_angle


@dataclass
class SwitchParams:
    """Parameters of the waypoint switcher.

    Attributes:
        acceptance_radius: reached when the 3D distance is below this, m (paper: 50).
        variable_range: use R_din (the paper's variable range) or the acceptance only.
        max_switch_fraction: cap of R_din as a fraction of the incoming leg length.
        pass_radius: horizontal radius for the pass-by rule, m; 0 = 2 R_min.
        pass_vertical_tolerance: altitude error allowed for the pass-by rule, m.
        max_orbits: full turns around a waypoint without progress before abandoning.
        approach_course: take the course change at B from the course the aircraft
            actually approaches B on (its bearing to B, once its heading is within
            ``approach_tolerance`` of that bearing) instead of the leg course A->B (the
            paper's). They differ when the aircraft is not on the leg line, e.g. on a
            first leg that starts at an angle to the aircraft's heading, and then the
            paper's R_din starts the turn too late or too early.
        approach_tolerance: rad.
        angle_scaled: ArduPlane's rule (with ``variable_range`` off): an intermediate
            waypoint is left within ``acceptance * min(|dpsi|, 90 deg) / 90 deg`` (a
            straight-ahead waypoint is not left early); the last one within the
            acceptance radius.
        altitude_acceptance: None = a waypoint is reached within the acceptance radius in
            3D (the paper's); a number (m) = PX4's navigator: within the radius
            horizontally and within this altitude error (``NAV_FW_ALT_RAD``, 10 m).
    """

    acceptance_radius: float = 50.0
    variable_range: bool = True
    max_switch_fraction: float = 0.5
    pass_radius: float = 0.0
    pass_vertical_tolerance: float = 50.0
    max_orbits: float = 3.0
    approach_course: bool = True
    approach_tolerance: float = math.radians(30.0)
    angle_scaled: bool = False
    altitude_acceptance: float | None = None


def course(a: np.ndarray, b: np.ndarray) -> float:
    """Course of the leg a -> b, rad (METHOD.md eq. 37)."""
    return math.atan2(b[1] - a[1], b[0] - a[0])


def switch_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray | None,
                    min_turn_radius: float, params: SwitchParams,
                    approach: float | None = None, lead: float = 0.0) -> float:
    """Distance to B below which the switcher moves on to C, m (METHOD.md eq. 38-40).

    ``approach`` is the course on which B is approached (rad); None = the leg course A->B.
    ``lead`` (m) is added to R_din when there is a turn: the distance flown while a
    lagging bank builds up.
    """
    if c is None or not (params.variable_range or params.angle_scaled):
        return params.acceptance_radius
    return switch_distance_of(leg_shape(a, b, c), min_turn_radius, params, approach, lead)


def leg_shape(a, b, c) -> tuple[float, float, float, float]:
    """What :func:`switch_distance` needs of the legs a -> b -> c.

    (|bc|, |ab|, m; course a -> b, course b -> c, rad); a switcher keeps it per waypoint.
    """
    return (math.hypot(c[0] - b[0], c[1] - b[1]), math.hypot(b[0] - a[0], b[1] - a[1]),
            course(a, b), course(b, c))


def switch_distance_of(shape: tuple[float, float, float, float], min_turn_radius: float,
                       params: SwitchParams, approach: float | None = None,
                       lead: float = 0.0) -> float:
    """:func:`switch_distance` from the :func:`leg_shape` of a -> b -> c (c given), m."""
    if not (params.variable_range or params.angle_scaled):
        return params.acceptance_radius
    bc, ab, course_ab, course_bc = shape
    if bc == 0.0 or ab == 0:
        return params.acceptance_radius
    dpsi = wrap_angle(course_bc - (course_ab if approach is None else approach))
    if not params.variable_range:  # angle-scaled (ArduPlane's turn_distance)
        return params.acceptance_radius * min(abs(dpsi), math.pi / 2) / (math.pi / 2)
    r_din = min_turn_radius * math.tan(min(abs(dpsi), math.radians(179.0)) / 2.0)
    cap = params.max_switch_fraction * ab
    # The cap guards against R_din -> infinity at a reversal; the lead is finite.
    return max(min(r_din, cap) + (lead if r_din > 0.0 else 0.0), params.acceptance_radius)


class WaypointSwitcher:
    """Tracks the active waypoint of a route and decides when to move on.

    ``update(position)`` returns the :class:`~liepc_guidance.core.events.EventKind` of how
    the active waypoint was left (reached, switched, passed, abandoned), else ``None``;
    ``closest_left`` is then the closest 3D approach to that waypoint, m.
    """

    def __init__(self, waypoints: np.ndarray, origin: np.ndarray, min_turn_radius: float,
                 params: SwitchParams, fly_over: tuple[bool, ...] | None = None,
                 strict: tuple[bool, ...] | None = None) -> None:
        """Route ``waypoints`` (k x 3, m) flown from ``origin`` (3D, m).

        A *fly-over* waypoint (``fly_over[i]``) is left only once reached: no
        variable-range switch and no pass-by rule (the aircraft comes back for it); only
        the orbit rule can still give it up, reported as ``abandoned``. A *strict* one
        (``strict[i]``, default: every fly-over one; the mission's own fly-over
        waypoints) is reached within the acceptance radius. One that is not strict is a
        fly-by waypoint of the mission that the guidance flies over because its turn
        cannot be flown by; it is reached within ``max(acceptance radius,
        fly_by_tolerance)``, set by the guidance to the distance the aircraft flies in
        one roll time constant: an airframe that cannot put its track within 50 m of a
        point at once (an f16 rolling with a 2 s lag at 150 m/s) would otherwise loop
        for a waypoint the mission only asked to be flown by.
        """
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.fly_over = tuple(fly_over) if fly_over else (False,) * len(self.waypoints)
        self.strict = tuple(strict) if strict else self.fly_over
        if len(self.fly_over) != len(self.waypoints) or len(self.strict) != len(self.waypoints):
            raise ValueError("fly_over and strict need one flag per waypoint")
        self.origin = np.asarray(origin, dtype=float)
        self.min_turn_radius = min_turn_radius
        self.params = params
        # Set by the guidance every step: the turn radius over the ground (R_min widened
        # by the wind) and the lead distance for a lagging bank.
        self.turn_radius = min_turn_radius
        self.lead_distance = 0.0
        self.fly_by_tolerance = 0.0
        self.index = 0
        self.closest_left = math.nan
        self._begin_waypoint()

    @property
    def done(self) -> bool:
        """True once every waypoint has been left."""
        return self.index >= len(self.waypoints)

    @property
    def previous(self) -> np.ndarray:
        """Start of the active leg (the previous waypoint or the route origin)."""
        return self.origin if self.index == 0 else self.waypoints[self.index - 1]

    @property
    def active(self) -> np.ndarray:
        """The active waypoint."""
        return self.waypoints[self.index]

    def _begin_waypoint(self) -> None:
        self._prev_hdist = math.inf
        self._best_dist = math.inf
        self._closest = math.inf
        self._winding = 0.0
        self._last_bearing: float | None = None
        self._next: list[float] | None = None
        if self.done:
            return
        nxt = self.waypoints[self.index + 1] if self.index + 1 < len(self.waypoints) else None
        # The leg's points as plain floats, once per waypoint (the rules run every step;
        # the same numbers as the arrays' entries).
        self._a, self._b = self.previous.tolist(), self.active.tolist()
        self._next = None if nxt is None else nxt.tolist()
        self._shape = None if nxt is None else leg_shape(self._a, self._b, self._next)
        self._fly_over = self.fly_over[self.index]
        self._strict = self.strict[self.index]
        self.radius = (self.params.acceptance_radius if self._fly_over else
                       switch_distance(self.previous, self.active, nxt, self.min_turn_radius,
                                       self.params))

    def reach_radius(self) -> float:
        """Distance within which the active waypoint counts as reached, m.

        The acceptance radius; for a fly-over waypoint that is not strict, at least
        ``fly_by_tolerance``.
        """
        reach = self.params.acceptance_radius
        if self._fly_over and not self._strict:
            reach = max(reach, self.fly_by_tolerance)
        return reach

    def adopt_fly_over(self, flags: tuple[bool, ...] | list[bool]) -> None:
        """Fly over the last ``len(flags)`` waypoints where ``flags`` says so.

        A built route (``RouteGeometry.fly_over``, over the waypoints it was built
        through: the switcher's last ones) flies over the waypoints its fillets cannot
        serve fly-by; the switcher must then wait for them too, or it switches them early
        and "passes" the next while the route still climbs towards it. Such a waypoint is
        not strict (reached within ``fly_by_tolerance``); the mission's own stay strict.
        """
        start = len(self.waypoints) - len(flags)
        merged = list(self.fly_over)
        for i, flag in enumerate(flags):
            merged[start + i] = merged[start + i] or bool(flag)
        self.fly_over = tuple(merged)
        if not self.done and self.fly_over[self.index] and not self._fly_over:
            self._fly_over = True
            self.radius = self.params.acceptance_radius

    def resume_at(self, index: int) -> None:
        """Make waypoint ``index`` (clamped to the route) the active one, e.g. after a restart."""
        self.index = min(max(index, 0), len(self.waypoints) - 1)
        self._begin_waypoint()

    def update(self, position: np.ndarray, heading: float | None = None) -> EventKind | None:
        """Advance the route for the aircraft at ``position`` (x, y, z), m, heading psi (rad).

        Without ``heading`` the approach course is never used (the paper's rule).
        """
        if self.done:
            return None
        # Plain floats: numpy scalars make each operation of the rules several times dearer.
        b = self._b
        position = (position[:3] if type(position) is list
                    else [float(v) for v in position[:3]])
        hdist = math.hypot(b[0] - position[0], b[1] - position[1])
        dist3 = math.dist(b, position)
        self._closest = min(self._closest, dist3)
        if self._next is not None and not self._fly_over:
            self._update_radius(b, position, heading)
        dist = self._reach_distance(b, position, hdist, dist3)
        reach = self.reach_radius()
        if self.params.angle_scaled and not self.params.variable_range:
            reach = min(reach, self.radius)  # the scaled distance is the whole rule
        event = None
        if dist < reach:
            event = EventKind.WAYPOINT_REACHED
        elif dist < self.radius:
            event = EventKind.WAYPOINT_SWITCHED
        elif not self._fly_over and self._passed_by(position, hdist):
            event = EventKind.WAYPOINT_PASSED
        elif self._orbiting(position, dist3):
            event = EventKind.WAYPOINT_ABANDONED
        self._prev_hdist = hdist
        if event is not None:
            self.closest_left = self._closest
            self.index += 1
            self._begin_waypoint()
        return event

    def _update_radius(self, b: np.ndarray, position: np.ndarray, heading: float | None) -> None:
        """Switch distance for the course B is approached on (or the leg course)."""
        approach = None
        if self.params.approach_course and heading is not None:
            bearing = math.atan2(b[1] - position[1], b[0] - position[0])
            if abs(wrap_angle(heading - bearing)) <= self.params.approach_tolerance:
                approach = bearing
        self.radius = switch_distance_of(self._shape, self.turn_radius, self.params, approach,
                                         self.lead_distance)

    def _reach_distance(self, b: np.ndarray, position: np.ndarray, hdist: float,
                        dist3: float) -> float:
        """Distance compared with the radii: 3D, or horizontal once at B's altitude."""
        if self.params.altitude_acceptance is None:
            return dist3
        if abs(b[2] - position[2]) <= self.params.altitude_acceptance:
            return hdist
        return math.inf  # not at the waypoint's altitude yet

    def _passed_by(self, position: list[float], hdist: float) -> bool:
        (bx, by, bz), (ax, ay) = self._b, self._a[:2]
        pass_radius = self.params.pass_radius or 2.0 * self.min_turn_radius
        receding = hdist > self._prev_hdist and self._prev_hdist <= pass_radius
        level = abs(bz - position[2]) <= self.params.pass_vertical_tolerance
        lx, ly = bx - ax, by - ay
        beyond = ((position[0] - bx) * lx + (position[1] - by) * ly > 0.0
                  if lx or ly else True)
        return receding and level and beyond

    def _orbiting(self, position: list[float], dist: float) -> bool:
        b = self._b
        bearing = math.atan2(b[1] - position[1], b[0] - position[0])
        if self._last_bearing is not None:
            self._winding += wrap_angle(bearing - self._last_bearing)
        self._last_bearing = bearing
        if dist < self._best_dist - self.params.acceptance_radius:
            self._best_dist = dist
            self._winding = 0.0
        return abs(self._winding) >= 2.0 * math.pi * self.params.max_orbits


def switch_distances(a: np.ndarray, b: np.ndarray, c: np.ndarray, min_turn_radius: float,
                     params: SwitchParams, approach: np.ndarray,
                     lead: float = 0.0) -> np.ndarray:
    """:func:`switch_distance` for many waypoints and approach courses at once, m.

    ``a``, ``b``, ``c`` are points (..., >= 2) broadcast against ``approach`` (rad); ``c``
    is a real next waypoint (without one the distance is the acceptance radius). The
    same formula, vectorised for the route check (``core.route_check``); a test holds
    the two equal.
    """
    a, b, c = (np.asarray(v, dtype=float) for v in (a, b, c))
    approach = np.asarray(approach, dtype=float)
    shape = np.broadcast_shapes(approach.shape, a.shape[:-1], b.shape[:-1], c.shape[:-1])
    if not (params.variable_range or params.angle_scaled):
        return np.full(shape, params.acceptance_radius)
    return np.broadcast_to(switch_distances_of(*leg_terms(a, b, c), min_turn_radius, params,
                                               approach, lead), shape)


def leg_terms(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`switch_distances` needs of the legs a -> b -> c.

    (course b -> c in rad, |ab| in m, degenerate: a leg of zero length).
    """
    bx, by = c[..., 0] - b[..., 0], c[..., 1] - b[..., 1]
    ab = np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1])
    return np.arctan2(by, bx), ab, (np.hypot(bx, by) == 0.0) | (ab == 0.0)


def switch_distances_of(course_out: np.ndarray, ab: np.ndarray, degenerate: np.ndarray,
                        min_turn_radius: float, params: SwitchParams, approach: np.ndarray,
                        lead: float = 0.0) -> np.ndarray:
    """:func:`switch_distances` from the :func:`leg_terms`, m.

    The route check gathers the terms per waypoint instead of recomputing them per sample.
    """
    acc = params.acceptance_radius
    if not (params.variable_range or params.angle_scaled):
        return np.full(np.broadcast(course_out, approach).shape, acc)
    w = np.fmod(course_out - approach + math.pi, 2.0 * math.pi)
    dpsi = np.abs(np.where(w <= 0.0, w + 2.0 * math.pi, w) - math.pi)
    if not params.variable_range:
        r = acc * np.minimum(dpsi, math.pi / 2) / (math.pi / 2)
    else:
        r_din = min_turn_radius * np.tan(np.minimum(dpsi, math.radians(179.0)) / 2.0)
        cap = params.max_switch_fraction * ab
        r = np.maximum(np.minimum(r_din, cap) + np.where(r_din > 0.0, lead, 0.0), acc)
    return np.where(degenerate, acc, r)

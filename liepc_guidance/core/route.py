"""Continuous route reference: a waypoint leg as one smooth path flown at speed V.

The paper's waypoint reference is a constant point (q' = 0) that jumps at every switch,
which is why its adaptive prediction interval "could not be fully explored for
waypoint navigation". A leg with ``reference: route`` is instead flown along one
continuous reference with analytic q, q', q'' -- exactly like a loiter pattern -- so
the gradient rule for h runs on routes as it does on loiters.

Geometry (horizontal, a :class:`~liepc_guidance.core.references.SegmentPath`):

* From the aircraft's pose at the start of the leg, a turn of radius ``R`` (>= R_min)
  towards the first waypoint, then a straight to it (the shortest "turn, then
  straight" path to a point; a point inside the turn circle is reached by turning the
  other way).
* At every intermediate waypoint B with next waypoint C, a *fillet*: a tangent arc of
  radius ``R`` that leaves the inbound straight ``d = R tan(|dpsi|/2)`` before B and
  joins the outbound straight ``d`` after it -- the turn the variable-range switch
  anticipates (``R_din = R_min tan(|dpsi|/2)``, METHOD.md eq. 39). A fillet that does
  not fit shrinks to fit, down to R_min over the ground in the planned wind. When even
  that does not fit (a straight shorter than ``d``, a near reversal) or the fillet would
  not bring the aircraft within the switching distance of B (see below), B is flown
  *over* instead: straight into B, then the turnaround planner's Dubins path onto the
  leg B -> C (``core.turnaround.plan_turn``; a plain turn towards C if it has none).
* After the last waypoint the route goes on straight (``extension``), so the reference
  never stops in front of an aircraft that missed the acceptance radius; the
  switcher's pass-by rule then ends the leg.

Altitude: the profile ``z(s)`` (``s`` = horizontal arc length) meets each waypoint's
altitude where the route is closest to it (fillet midpoint or fly-over point). Between
those points the climb angle ``gamma = dz/ds`` is constant and bounded by
``climb_fraction * gamma_max``; where a leg is too short for its altitude change, full
circles of radius >= R (a helical climb or descent) are inserted at the start of its
straight until the horizontal length suffices; that climb starts on the leg before
(the early climb: the waypoint before it is passed up to half its switching distance
higher, see ``route_geometry._early_climb``). At each waypoint gamma changes linearly
in ``s`` over a ramp, so gamma is continuous and its rate is at most
``gamma_ramp_rate`` (the ramp is symmetric about the waypoint, which keeps z exact at
its ends and off by at most ``w |dgamma| / 4`` -- a few metres -- at the waypoint).
The small-angle model's kinematics hold exactly: ``ds/dt = V``, ``z' = V gamma``.

Reference (in full coordinates [x, y, z, psi, gamma], at arc length ``s``)::

    q   = [x(s), y(s), z(s), psi(s), gamma(s)]
    q'  = [V cos psi, V sin psi, V gamma, V kappa, V gamma_s]
    q'' = [-V^2 kappa sin psi, V^2 kappa cos psi, V^2 gamma_s, 0, 0]

with ``kappa`` the signed curvature and ``gamma_s = dgamma/ds``, both piecewise
constant.

Phase: the reference arc length advances at V, but is kept within
``[s_near - lag, s_near + lead]`` of the aircraft's projection ``s_near`` onto the
route (it waits when the aircraft is behind, and is pulled forward when the aircraft is
ahead), so the tracking error stays a path error. The defaults (``lead = lag = 0``)
make it a pure path-following reference. The projection is searched only in a window
around the previous one and uses the 3D distance, so crossing legs and the stacked
turns of a helical climb are never confused.

Waypoint switching is unchanged: the guidance calls ``switcher.update`` every step and
its events say which waypoint is active. The route guarantees that those events are
``reached`` or ``switched``: when it is built, a copy of the switcher is run along the
ideal route, and every waypoint for which the fillet would not trigger the switch
(the closest approach must be at least ``switch_margin`` inside
``max(R_din, acceptance)``) is flown over instead. With ``R = R_min`` a fillet's
closest approach to its corner is ``R (sec(|dpsi|/2) - 1) < R tan(|dpsi|/2) = R_din``
for every turn, so only the cap on R_din (a fraction of the leg length) or the margin
ever forces a fly-over. A waypoint missed though flown over (the switcher still on the
fly-by one before it) has that one flown over too; a route that still misses one is
refused (:class:`UnservableRouteError`, issue 13): never flown, the node holds and says
which waypoint and why.
"""

from __future__ import annotations

import bisect
import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import (
    PathTrack,
    RefSample,
    wind_track,
)
from liepc_guidance.core.switching import SwitchParams, WaypointSwitcher

if TYPE_CHECKING:  # only for annotations: guidance imports this module lazily
    from liepc_guidance.core.mission import WaypointLeg
    from liepc_guidance.core.types import AircraftState
from liepc_guidance.core.route_geometry import RouteGeometry, RouteParams, build_route
from liepc_guidance.core.route_samples import unserved_reason


@dataclass(frozen=True)
class RouteRequest:
    """The inputs of one route build, numbered ``token``, to build elsewhere (issue 16).

    Building the route of 1000 waypoints takes a second or more: the guidance node has it
    built in its worker process (:meth:`build`) and installs the geometry when it comes
    back (:meth:`~liepc_guidance.core.guidance.Guidance.install_route`).
    """

    token: int
    start: np.ndarray          # x, y, z, psi
    waypoints: np.ndarray      # k x 3
    params: ModelParams        # a copy: the guidance writes its wind estimate into its own
    switch: SwitchParams
    origin: np.ndarray
    route: RouteParams | None
    wind_speed: float
    required: tuple[bool, ...]
    first: int = 0
    """The mission index of ``waypoints[0]`` (the switcher's active waypoint)."""
    start_kappa: float = 0.0
    """Curvature at the start, 1/m (a replan's: the replaced route's there)."""

    def build(self) -> RouteGeometry:
        """The route geometry (:func:`~liepc_guidance.core.route_geometry.build_route`).

        Raises :class:`UnservableRouteError` when a waypoint cannot be served even flown over:
        such a route is never flown (the switcher would wait at that waypoint forever).
        """
        geometry = build_route(self.start, self.waypoints, self.params, self.switch,
                               origin=self.origin, route=self.route,
                               wind_speed=self.wind_speed, required=self.required,
                               start_kappa=self.start_kappa)
        if geometry.unserved:
            raise UnservableRouteError(self.first + geometry.unserved[0], unserved_reason(
                geometry, self.waypoints, self.switch, geometry.unserved[0]))
        return geometry


class UnservableRouteError(ValueError):
    """A waypoint the route cannot serve, even flown over (issue 13): the leg is refused.

    ``index`` is the waypoint's index in the mission's leg, ``reason`` says why.
    """

    def __init__(self, index: int, reason: str) -> None:
        super().__init__(f"waypoint {index} cannot be served by the route, even flown over: "
                         f"{reason}")
        self.index, self.reason = index, reason


def _request(start: np.ndarray, switcher: WaypointSwitcher, params: ModelParams,
             route: RouteParams | None, wind: float, token: int = 0) -> RouteRequest:
    """The build of the route from ``start`` through the switcher's remaining waypoints."""
    return RouteRequest(token, start, switcher.waypoints[switcher.index:], replace(params),
                        switcher.params, switcher.previous, route, wind,
                        switcher.fly_over[switcher.index:], switcher.index)


class RouteReference:
    """The continuous route reference of one waypoint leg (a guidance ``Target``)."""

    def __init__(self, geometry: RouteGeometry, speed: float,
                 route: RouteParams | None = None) -> None:
        """Fly ``geometry`` at ``speed`` (m/s)."""
        self.geometry = geometry
        self.speed = speed
        self.route = route or RouteParams()
        self.wind = (0.0, 0.0)  # estimated (wx, wy), m/s; set by the guidance
        self.replans = 0
        self.builder: Callable[[RouteRequest], None] | None = None
        """Set: replans are built elsewhere (:meth:`install_replan` takes the result)."""
        self._replan_from: tuple[WaypointSwitcher, ModelParams] | None = None
        self._planned_wind = 0.0
        self._index_segments()

    def _index_segments(self) -> None:
        """Segment start table and a fresh phase state for ``self.geometry``."""
        self._segments = self.geometry.path.segments
        self._starts = [0.0]
        for seg in self._segments:
            self._starts.append(self._starts[-1] + seg.length)
        rmin = self.geometry.min_turn_radius
        self._back = self.route.window_back * rmin
        self._ahead = self.route.window_ahead * rmin
        self._s_near = 0.0
        self._s_ref: float | None = None
        self._t_last: float | None = None
        self._last_position: tuple[float, float, float] | None = None
        self._last_cross = 0.0

    @classmethod
    def for_leg(cls, leg: WaypointLeg, switcher: WaypointSwitcher, state: AircraftState,
                params: ModelParams, route: RouteParams | None = None) -> RouteReference:
        """The route for a waypoint ``leg`` from the aircraft ``state`` at leg start.

        Starts at the switcher's active waypoint (a resumed leg skips the ones before)
        and checks switching with the switcher's own parameters.
        """
        request = cls.request_for_leg(switcher, state, params, route)
        return cls.from_request(request, request.build(), switcher, params)

    @staticmethod
    def request_for_leg(switcher: WaypointSwitcher, state: AircraftState, params: ModelParams,
                        route: RouteParams | None = None, token: int = 0) -> RouteRequest:
        """The build :meth:`for_leg` does, as a request (to build elsewhere)."""
        full = np.asarray(state.full, dtype=float)
        start = np.array([full[0], full[1], full[2], full[3]])
        return _request(start, switcher, params, route, math.hypot(*params.wind), token)

    @classmethod
    def from_request(cls, request: RouteRequest, geometry: RouteGeometry,
                     switcher: WaypointSwitcher, params: ModelParams) -> RouteReference:
        """The reference flying ``geometry`` built for ``request``.

        Its replans start from the live ``switcher`` and ``params``.
        """
        ref = cls(geometry, params.speed, request.route)
        ref._replan_from = (switcher, params)
        ref._planned_wind = request.wind_speed
        switcher.adopt_fly_over(geometry.fly_over)
        return ref

    def install_replan(self, geometry: RouteGeometry) -> None:
        """A replan built elsewhere: fly it from now on."""
        self.geometry = geometry
        if self._replan_from is not None:   # the switcher waits where the route flies over
            self._replan_from[0].adopt_fly_over(geometry.fly_over)
        self._index_segments()
        self.replans += 1

    def _maybe_replan(self) -> None:
        """Rebuild the rest of the route with wider turns when the wind estimate grew.

        The estimate is zero when a first leg starts and converges within seconds; turns
        planned for no wind cannot be held downwind. The new route starts at the current
        reference point with its heading (the reference stays continuous) and runs
        through the switcher's remaining waypoints.
        """
        wind = math.hypot(*self.wind)
        if self._replan_from is None or wind <= self._planned_wind + self.route.replan_wind:
            return
        switcher, params = self._replan_from
        if switcher.done:
            return
        s = self._s_near
        p = self.geometry.path.pose(s)
        start = np.array([p.x, p.y, self.geometry.profile.at(s)[0], p.psi])
        request = replace(_request(start, switcher, params, self.route, wind),
                          start_kappa=p.kappa)
        self._planned_wind = wind
        if self.builder is not None:   # built elsewhere; the current route flies meanwhile
            self.builder(request)
            return
        # A replan that cannot serve a waypoint is not taken: the route flown serves them all.
        with contextlib.suppress(UnservableRouteError):
            self.install_replan(request.build())

    # -- geometry ------------------------------------------------------------------------
    def state_at(self, s: float) -> RefSample:
        """Reference state and time derivatives at arc length ``s``.

        Without wind the route is flown at V. With a known ``wind`` (set by the
        guidance from its estimate) it is the motion of an aircraft flying the route in
        that wind, as for the loiter patterns: ground speed ``Vg`` along the tangent,
        heading = course + wind-correction angle, and the air-relative flight-path
        angle ``Vg gamma_path / V`` that keeps ``z' = V gamma`` on the profile.
        """
        p = self.geometry.path.pose(s)
        z, slope, slope_s = self.geometry.profile.at(s)
        c, sn = math.cos(p.psi), math.sin(p.psi)
        v, crab = wind_track(self.speed, c, sn, self.wind)
        gamma = v * slope / self.speed
        derivs = np.array([
            [p.x, p.y, z, p.psi + crab, gamma],
            [v * c, v * sn, v * slope, v * p.kappa, v * v * slope_s / self.speed],
            [-v * v * p.kappa * sn, v * v * p.kappa * c, v * v * slope_s, 0.0, 0.0],
        ])
        return RefSample(derivs)

    def project(self, position: np.ndarray) -> tuple[float, float]:
        """(arc length, horizontal distance) of the aircraft's projection on the route.

        The projection is the 3D-nearest route point within the search window around
        the previous projection; it becomes the new window centre.
        """
        px, py, pz = float(position[0]), float(position[1]), float(position[2])
        lo = max(0.0, self._s_near - self._back)
        hi = min(self.geometry.path.length, self._s_near + self._ahead)
        first = max(0, bisect.bisect_right(self._starts, lo) - 1)
        best = (math.inf, self._s_near, 0.0)
        for i in range(first, len(self._segments)):
            start = self._starts[i]
            if start > hi:
                break
            seg = self._segments[i]
            s_loc, d = seg.nearest(px, py)
            s = start + s_loc
            if not lo <= s <= hi:
                s = min(max(s, lo), hi)
                p = seg.pose(min(max(s - start, 0.0), seg.length))
                d = math.hypot(px - p.x, py - p.y)
            d3 = math.hypot(d, pz - self.geometry.profile.at(s)[0])
            if d3 < best[0]:
                best = (d3, s, d)
        self._s_near = best[1]
        return best[1], best[2]

    def arc_length(self, t: float, position: np.ndarray) -> float:
        """Arc length of the reference point at time ``t`` (see the phase rule)."""
        key = (float(position[0]), float(position[1]), float(position[2]))
        if key != self._last_position:
            s_near, self._last_cross = self.project(position)
            self._last_position = key
        else:
            s_near = self._s_near
        if self._s_ref is None or self._t_last is None:
            s_ref = s_near
        else:
            s_ref = self._s_ref + self.speed * max(0.0, t - self._t_last)
        s_ref = min(max(s_ref, s_near - self.route.lag), s_near + self.route.lead)
        self._s_ref, self._t_last = s_ref, t
        return s_ref

    # -- Target protocol -----------------------------------------------------------------
    def set_wind(self, wind: tuple[float, float]) -> None:
        """The guidance's wind estimate (wx, wy), m/s, used by the next samples."""
        self.wind = (float(wind[0]), float(wind[1]))

    def sample(self, t: float, position: np.ndarray) -> RefSample:
        """Reference at time ``t`` for the aircraft at ``position`` (x, y, z), m."""
        self._maybe_replan()
        return self.state_at(self.arc_length(t, position))

    def track(self) -> PathTrack:
        """The route's horizontal path (a new object after a replan)."""
        return PathTrack(self.geometry.path)

    def cross_track(self, position: np.ndarray) -> float:
        """Horizontal distance from ``position`` to the route, m."""
        key = (float(position[0]), float(position[1]), float(position[2]))
        if key != self._last_position:
            self._last_cross = self.project(position)[1]
            self._last_position = key
        return self._last_cross

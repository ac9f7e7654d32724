"""The waypoint reference: a fixed point, its carrot, and the carrot aimed in wind.

The paper's waypoint reference (a constant point, q' = 0, METHOD.md section 5) with the
flyable extras of issue 13: the bounded look-ahead carrot (:mod:`core.lookahead`), the
teardrop loop back to a waypoint inside the turn circle, and in wind the carrot aimed
in the air frame (:class:`WaypointReference`). Loiter patterns, paths and tracks are in
:mod:`liepc_guidance.core.references`.
"""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.core.altitude import ClimbArrival
from liepc_guidance.core.references import LineTrack, RefSample, wind_track, wrap_angle
from liepc_guidance.core.types import AircraftState


def carrot(position: np.ndarray, origin: np.ndarray, waypoint: np.ndarray,
           lookahead: float) -> tuple[float, float]:
    """Carrot (x, y) on the leg origin -> waypoint at most ``lookahead`` m from ``position``.

    The leg point at distance ``lookahead`` ahead of the aircraft's projection (the
    intersection of the look-ahead circle with the leg, towards the waypoint); the
    waypoint itself once it is within ``lookahead``; and, when the aircraft is farther
    than ``lookahead`` from the leg, the point ``lookahead`` towards the leg.
    """
    px, py = float(position[0]), float(position[1])
    wx, wy = float(waypoint[0]), float(waypoint[1])
    if math.hypot(wx - px, wy - py) <= lookahead:
        return wx, wy
    ox, oy = float(origin[0]), float(origin[1])
    lx, ly = wx - ox, wy - oy
    length = math.hypot(lx, ly)
    if length == 0.0:  # no leg: straight at the waypoint, clipped
        d = math.hypot(wx - px, wy - py)
        return px + lookahead * (wx - px) / d, py + lookahead * (wy - py) / d
    tx, ty = lx / length, ly / length
    along = (px - ox) * tx + (py - oy) * ty
    cross = -(px - ox) * ty + (py - oy) * tx
    if abs(cross) < lookahead:
        s = along + math.sqrt(lookahead * lookahead - cross * cross)
        if s <= length:
            return ox + s * tx, oy + s * ty
        fx, fy = wx, wy  # past the waypoint along the leg: back towards it
    else:
        s = min(max(along, 0.0), length)
        fx, fy = ox + s * tx, oy + s * ty
    d = math.hypot(fx - px, fy - py)
    return px + lookahead * (fx - px) / d, py + lookahead * (fy - py) / d


class WaypointReference:
    """A fixed waypoint: q = [x_wp, y_wp, z_wp, psi_ref, gamma_ref], constant in time.

    ``psi_ref`` is the bearing from the aircraft to the waypoint and ``gamma_ref`` the
    climb angle to it, clipped to ``+-gamma_max`` (METHOD.md section 5, a reading).
    The leg line (from ``origin`` to the waypoint) gives the cross-track error.

    With ``lookahead > 0`` (m; set by the guidance every step) the horizontal reference
    point is the carrot of :func:`carrot` (on the leg, at
    most ``lookahead`` from the aircraft) and ``psi_ref`` the bearing to it: bounded
    heading authority at any distance. ``lookahead = 0`` is the paper's reference.

    With ``turn_radius > 0`` (m, set by the guidance with the aircraft's ``heading``) a
    waypoint inside the aircraft's turn circle on its side -- which no turn can reach,
    and which a point-seeking law would orbit -- is first flown away from straight
    ahead until it lies outside, then turned to: a teardrop loop back to it. With an
    ``arrival`` (:class:`~liepc_guidance.core.altitude.ClimbArrival`, set by the guidance)
    a waypoint passed below (or above) its altitude is flown past straight on until the
    way back takes as long as the climb needs (the last loop of a climb spiral), or
    from its first such pass on flown on the arrival's helix
    (:class:`~liepc_guidance.core.climb_helix.ClimbHelix`).

    Wind: with an airspeed ``speed``, a known wind (:meth:`set_wind`, the guidance's
    estimate) and the law's ``horizon`` h (s) and ``heading`` (set by the guidance), the
    carrot is aimed in the air frame. The law drives the predicted error e(t+h) = carrot -
    (p + h v_ground) with a lateral acceleration normal to the *heading*; on the leg in a
    cross wind the heading is the course plus the wind-correction angle, so the
    along-track part of e (the carrot ``L - h Vg`` ahead) has a component normal to the
    heading, and the law settles where that is cancelled: ``(L - h Vg) tan(crab)``
    downwind of the leg (47 m at 20 m/s cross wind, 15.6 m at the end of
    waypoints_three_wind's second leg; issue 13). The carrot is therefore rotated by the
    wind-correction angle about the predicted point p + h v_ground: on the leg e is then
    along the heading (no turn), and off it the law closes the error as in calm air.
    ``psi_ref`` is the heading that holds the bearing over the ground (bearing + crab).
    No wind: the reference is unchanged.
    """

    def __init__(self, waypoint: np.ndarray, origin: np.ndarray, gamma_max: float,
                 speed: float = 0.0) -> None:
        """Waypoint and leg origin are 3D points (m); ``speed`` the airspeed, m/s."""
        self.waypoint = np.asarray(waypoint, dtype=float)
        self.origin = np.asarray(origin, dtype=float)
        # Their floats, once (sampled every step; the same numbers as the entries).
        self._wp, self._org = self.waypoint.tolist(), self.origin.tolist()
        self.gamma_max = gamma_max
        self.speed = speed
        self.wind = (0.0, 0.0)
        self.horizon = 0.0
        leg = self.waypoint[:2] - self.origin[:2]
        self.leg_length = float(np.hypot(leg[0], leg[1]))
        self.course = math.atan2(leg[1], leg[0]) if self.leg_length > 0 else 0.0
        self.lookahead = 0.0
        self.turn_radius = 0.0
        self.heading = 0.0
        self._teardrop = False  # flying straight away from a waypoint inside the turn
        self._committed = False  # turning back to it: no new teardrop until aligned
        self.arrival: ClimbArrival | None = None

    def _teardrop_phase(self, position: np.ndarray) -> bool:
        """Teardrop state machine (with hysteresis, so the reference cannot toggle).

        Straight on while the waypoint is inside the turn circle; once it is outside a
        10 % wider circle, turn back to it and do not start another teardrop until the
        heading is within 45 deg of the bearing to the waypoint.
        """
        bearing = math.atan2(self._wp[1] - position[1], self._wp[0] - position[0])
        if self._committed and abs(wrap_angle(bearing - self.heading)) < math.radians(45.0):
            self._committed = False
        if self._teardrop:
            if not self._inside_turn(position, 1.1):
                self._teardrop, self._committed = False, True
        elif not self._committed and not self._inbound() and self._inside_turn(position):
            self._teardrop = True
        return self._teardrop

    def _inbound(self) -> bool:
        """On a climb arrival's way back (no teardrop there, ``ClimbArrival.inbound``)."""
        return self.arrival is not None and self.arrival.inbound

    def _inside_turn(self, position: np.ndarray, scale: float = 1.0) -> bool:
        """True if the waypoint is inside the turn circle on its side of the aircraft."""
        c, sn = math.cos(self.heading), math.sin(self.heading)
        wx, wy = self._wp[:2]
        dx, dy = wx - position[0], wy - position[1]
        side = 1.0 if c * dy - sn * dx >= 0.0 else -1.0
        r = side * self.turn_radius
        cx, cy = position[0] - r * sn, position[1] + r * c
        return math.hypot(wx - cx, wy - cy) < scale * self.turn_radius

    def track(self) -> LineTrack:
        """The leg line from the origin to the waypoint."""
        return LineTrack(self.origin[:2].copy(), self.waypoint[:2].copy())

    def sample(self, t: float, position: np.ndarray) -> RefSample:
        """Reference at the aircraft ``position`` (the bearing depends on it)."""
        # Plain floats: numpy scalars make every operation below several times dearer.
        position = (position[:3] if type(position) is list
                    else [float(v) for v in position[:3]])
        wx, wy, wz = self._wp[:3]
        dx = wx - position[0]
        dy = wy - position[1]
        dz = wz - position[2]
        gamma = math.atan2(dz, math.hypot(dx, dy))
        gamma = min(max(gamma, -self.gamma_max), self.gamma_max)
        if (self.arrival is not None and self.turn_radius > 0.0  # the heading is set
                and self.arrival.on_helix(position, self.heading, (wx, wy, wz))):
            return self.arrival.helix.sample(position, wz, gamma, self.speed, self.wind)
        px, py = wx, wy
        if self.lookahead > 0.0:
            dh = math.hypot(dx, dy)
            if abs(dz) > dh * math.tan(self.gamma_max) and dh > self.lookahead:
                # Too high or low to fly the leg straight in: aim at the waypoint itself
                # (the paper's point target, which circles it while climbing), but at
                # the look-ahead distance -- bounded heading authority all the same.
                px = position[0] + self.lookahead * dx / dh
                py = position[1] + self.lookahead * dy / dh
            else:
                px, py = carrot(position, self._org, self._wp, self.lookahead)
        if self.turn_radius > 0.0 and self._teardrop_phase(position):
            px = position[0] + self.lookahead * math.cos(self.heading)
            py = position[1] + self.lookahead * math.sin(self.heading)
        if (self.arrival is not None and self.turn_radius > 0.0  # the heading is set
                and self.arrival.hold(t, position, self.heading, (wx, wy, wz))):
            px = position[0] + self.lookahead * math.cos(self.heading)
            py = position[1] + self.lookahead * math.sin(self.heading)
        psi = math.atan2(py - position[1], px - position[0])
        if self.horizon > 0.0 and (self.wind[0] or self.wind[1]):
            px, py, psi = self._air_aimed(position, px, py, psi)
        return RefSample(rows=[[px, py, wz, psi, gamma], [0.0] * 5, [0.0] * 5])

    def _air_aimed(self, position: list[float], px: float, py: float,
                   bearing: float) -> tuple[float, float, float]:
        """The carrot (px, py) rotated by the crab about p + h v_ground; psi_ref (class doc)."""
        crab = wind_track(self.speed, math.cos(bearing), math.sin(bearing), self.wind)[1]
        h = self.horizon
        gx = position[0] + h * (self.speed * math.cos(self.heading) + self.wind[0])
        gy = position[1] + h * (self.speed * math.sin(self.heading) + self.wind[1])
        c, sn = math.cos(crab), math.sin(crab)
        ex, ey = px - gx, py - gy
        return gx + c * ex - sn * ey, gy + sn * ex + c * ey, bearing + crab

    def set_wind(self, wind: tuple[float, float]) -> None:
        """The wind estimate (wx, wy), m/s (see the class doc)."""
        self.wind = (float(wind[0]), float(wind[1]))

    def distance(self, position: np.ndarray) -> float:
        """Line-of-sight (3D) distance to the waypoint, m."""
        return float(np.linalg.norm(self.waypoint - np.asarray(position[:3], dtype=float)))

    def cross_track(self, position: np.ndarray) -> float:
        """Horizontal distance from ``position`` to the leg line (infinite line), m."""
        if self.leg_length == 0.0:
            return float(np.hypot(*(np.asarray(position[:2]) - self.waypoint[:2])))
        rx, ry = position[0] - self._org[0], position[1] - self._org[1]
        return abs(-math.sin(self.course) * rx + math.cos(self.course) * ry)


def spirals(target: object, state: AircraftState) -> bool:
    """Is ``target`` a waypoint flown to by a climb spiral from the aircraft's ``state``?

    Its helix is planned, or the waypoint is higher or lower than a straight climb at
    gamma_max reaches. The guidance plans no approach (a Dubins path arriving with the
    best heading for the turn after, core.turnaround) to such a waypoint: it is passed
    out of reach anyway, and the plan took the spiral's place.
    """
    if not isinstance(target, WaypointReference) or target.arrival is None:
        return False
    helix = target.arrival.helix
    if helix is not None and helix.circle is not None:
        return True
    position = [float(v) for v in state.position[:3]]
    wx, wy, wz = target.waypoint.tolist()[:3]
    reach = abs(wz - position[2]) - target.arrival.reach
    return reach > math.hypot(wx - position[0], wy - position[1]) * math.tan(target.gamma_max)

"""A climb spiral flown as one helix: a constant-radius circle through the waypoint.

A waypoint too high (or low) to be reached on the way in is passed below (above) its
altitude. Without a plan the aircraft then flies teardrops over it: straight past it,
a turn back at the bank limit, straight over it again; every loop rolls from the bank
limit to wings level and back (two bank reversals > 20 deg per loop: climb_3d had 6,
NPFG 3). :class:`ClimbHelix` flies the rest of the climb on one circle instead: at the
first pass over the waypoint out of reach it plans the circle through the waypoint,
tangent to the heading there, that brings the aircraft back over the waypoint after a
whole number of loops just as the altitude comes in reach. One circle, one bank (in
calm air a constant bank; in wind the ground circle's varying one), no reversal until
the waypoint is reached.

The loop time of a ground circle of radius R flown at airspeed V in a wind W is
``R * I(W)``, ``I = integral over the course chi of dchi / Vg(chi)`` (:func:`loop_time_per_m`):
the ground speed along the circle depends on the course only. The radius is at least
``HELIX_MARGIN`` ground turn radii, ``R_min ((V + |W|) / V)^2`` (the fastest ground
speed needs the tightest bank); of the loops that fit in the climb time the most are
flown (the tightest circle), stretched to end ``TIMING_MARGIN`` after the climb (a pass
a moment early misses the waypoint by a whole loop). Every pass out of reach plans the
circle again, so the tracking lag of a loop does not add up.

Lengths in m, times in s, angles in rad, ENU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from liepc_guidance.core.references import RefSample, wind_track, wrap_angle

HELIX_MARGIN = 1.15
"""The helix radius is at least this many ground turn radii: bank left for the law to
close the cross-track (the teardrop rule's circle is 1.3 R_min; a loiter join 1.1)."""

TIMING_MARGIN = 0.3
"""The loops end this long after the altitude comes in reach, s."""

ENTRY_RADII = 4.0
"""The entry circle (:func:`entry_circle`) is flown within this many of its smallest
radii of the waypoint (farther out the leg is flown to it first)."""

LOOP_SAMPLES = 72
"""Courses sampled for :func:`loop_time_per_m` (5 deg)."""


def loop_time_per_m(speed: float, wind: tuple[float, float],
                    samples: int = LOOP_SAMPLES) -> float:
    """Time per metre of radius of a ground circle at airspeed ``speed`` in ``wind``, s/m.

    ``integral_0^2pi dchi / Vg(chi)`` by the midpoint rule; ``2 pi / V`` without wind.
    """
    if not (wind[0] or wind[1]):
        return 2.0 * math.pi / speed
    total = 0.0
    for i in range(samples):
        chi = 2.0 * math.pi * (i + 0.5) / samples
        total += 1.0 / wind_track(speed, math.cos(chi), math.sin(chi), wind)[0]
    return total * 2.0 * math.pi / samples


def helix_radius(climb_time: float, speed: float, turn_radius: float,
                 wind: tuple[float, float]) -> float | None:
    """Radius of the circle whose whole loops end ``TIMING_MARGIN`` after ``climb_time``, m.

    ``turn_radius``: R_min in still air, m. None when the climb is shorter than one loop
    of the tightest circle allowed (module doc): on such a loop the altitude would come
    in reach half way round, receding from the waypoint, where the switcher's pass-by
    rule gives the waypoint up (``passed``); the arrival's stretched teardrop
    (:class:`~liepc_guidance.core.altitude.ClimbArrival`) times that last loop instead.
    """
    per_m = loop_time_per_m(speed, wind)
    loops = math.floor((climb_time + TIMING_MARGIN)
                       / (smallest_radius(speed, turn_radius, wind) * per_m))
    if loops < 1:
        return None
    return (climb_time + TIMING_MARGIN) / (loops * per_m)


def smallest_radius(speed: float, turn_radius: float, wind: tuple[float, float]) -> float:
    """The tightest helix circle: ``HELIX_MARGIN`` ground turn radii, m (module doc)."""
    gust = (speed + math.hypot(*wind)) / speed
    return HELIX_MARGIN * turn_radius * gust * gust


def entry_circle(x: float, y: float, heading: float, waypoint: tuple[float, ...],
                 climb_time: float, speed: float, turn_radius: float,
                 wind: tuple[float, float]) -> tuple[float, float, float, float] | None:
    """The circle from the aircraft (tangent to its heading) through the waypoint, or None.

    Flown once the aircraft would come over the waypoint out of reach in altitude anyway
    (the climb takes longer than the arc and one helix loop after it), is within
    ``ENTRY_RADII`` helix radii of it and the circle is not tighter than the helix's
    (asked every update until then: the turn towards the waypoint widens it): the
    climb's first loop then starts in the turn the aircraft is in, instead of a turn to
    the waypoint, a straight to it and the roll into the helix (two reversals). ``x``,
    ``y``, ``waypoint`` in m, ``heading`` rad, ``climb_time`` s, ``speed`` m/s,
    ``turn_radius`` R_min (m), ``wind`` m/s.
    """
    dx, dy = waypoint[0] - x, waypoint[1] - y
    chord = math.hypot(dx, dy)
    alpha = wrap_angle(math.atan2(dy, dx) - heading)  # > 0: the waypoint is on the left
    smallest = smallest_radius(speed, turn_radius, wind)
    if chord == 0.0 or chord > ENTRY_RADII * smallest or abs(math.sin(alpha)) < 1e-9:
        return None
    radius = chord / (2.0 * abs(math.sin(alpha)))
    # The climb must outlast the arc (an upper bound of its time) and a loop after it.
    if radius < smallest:  # asked every update: the cheap test first
        return None
    arc_time = 2.0 * abs(alpha) * radius / max(speed - math.hypot(*wind), 0.5 * speed)
    shortest_loop = 2.0 * math.pi * smallest / (speed + math.hypot(*wind))  # a lower bound
    if (climb_time < arc_time + shortest_loop
            or climb_time < arc_time + smallest * loop_time_per_m(speed, wind)):
        return None
    sense = math.copysign(1.0, alpha)
    return (x - sense * radius * math.sin(heading), y + sense * radius * math.cos(heading),
            radius, sense)


@dataclass
class ClimbHelix:
    """The circle of the rest of a climb spiral (module doc).

    Attributes:
        pass_radius: a waypoint that goes behind within this horizontal distance is
            passed, m (as :class:`~liepc_guidance.core.altitude.ClimbArrival`'s).
        circle: (centre x, centre y, radius, sense) of the planned circle (sense +1 =
            counter-clockwise, a left turn), or None before the first pass.
        passes: how many passes out of reach planned a circle.
    """

    pass_radius: float = 100.0
    circle: tuple[float, float, float, float] | None = None
    passes: int = 0
    _behind: bool = field(default=False, repr=False)

    def update(self, position: list[float], heading: float, waypoint: tuple[float, ...],
               climb_time: float, speed: float, turn_radius: float,
               wind: tuple[float, float]) -> bool:
        """Plan at a pass out of reach; True while the helix is the reference.

        After a pass that leaves less than one loop of climb the helix is done (False
        from then on: the arrival's teardrop timing flies the rest).

        ``position`` and ``waypoint`` (x, y, z) in m, ``heading`` rad, ``climb_time`` s
        until the altitude is in reach, ``speed`` the airspeed (m/s), ``turn_radius``
        R_min (m), ``wind`` the estimate (m/s).
        """
        x, y = position[0], position[1]
        bearing = math.atan2(waypoint[1] - y, waypoint[0] - x)
        behind = abs(wrap_angle(bearing - heading)) > 0.5 * math.pi
        passed = (behind and not self._behind
                  and math.hypot(waypoint[0] - x, waypoint[1] - y) < self.pass_radius)
        self._behind = behind
        if self.circle is None and not self.passes:  # until a circle is flown
            self.circle = entry_circle(x, y, heading, waypoint, climb_time, speed,
                                       turn_radius, wind)
        if passed and climb_time > 0.0:
            self.circle = self.plan(waypoint, heading, climb_time, speed, turn_radius, wind,
                                    self._sense(heading))
            self.passes += 1
        return self.circle is not None

    def _sense(self, heading: float) -> float:
        """Keep the turn direction of the circle flown so far (left without one)."""
        return 1.0 if self.circle is None else self.circle[3]

    @staticmethod
    def plan(waypoint: tuple[float, ...], heading: float, climb_time: float, speed: float,
             turn_radius: float, wind: tuple[float, float],
             sense: float) -> tuple[float, float, float, float] | None:
        """The circle through ``waypoint`` tangent to ``heading`` there (module doc).

        None for a climb shorter than one loop (:func:`helix_radius`).
        """
        radius = helix_radius(climb_time, speed, turn_radius, wind)
        if radius is None:
            return None
        cx = waypoint[0] - sense * radius * math.sin(heading)
        cy = waypoint[1] + sense * radius * math.cos(heading)
        return cx, cy, radius, sense

    def sample(self, position: list[float], altitude: float, gamma: float, speed: float,
               wind: tuple[float, float]) -> RefSample:
        """Reference on the circle: the point nearest the aircraft, flown at ground speed.

        As a loiter's path phase (``LoiterReference``): heading = course + crab, the
        along-track speed the ground speed, the circle's curvature as feed-forward.
        """
        cx, cy, radius, sense = self.circle
        a = math.atan2(position[1] - cy, position[0] - cx)
        x, y = cx + radius * math.cos(a), cy + radius * math.sin(a)
        psi = a + sense * 0.5 * math.pi
        c, s = math.cos(psi), math.sin(psi)
        v, crab = wind_track(speed, c, s, wind)
        kappa = sense / radius
        return RefSample(rows=[   # plain rows: the control step reads them (no array)
            [x, y, altitude, psi + crab, gamma],
            [v * c, v * s, 0.0, v * kappa, 0.0],
            [-v * v * kappa * s, v * v * kappa * c, 0.0, 0.0, 0.0],
        ])

    def cross_track(self, position: list[float]) -> float:
        """Horizontal distance from ``position`` to the circle, m (inf before a plan)."""
        if self.circle is None:
            return math.inf
        cx, cy, radius, _ = self.circle
        return abs(math.hypot(position[0] - cx, position[1] - cy) - radius)

"""The altitude channel's conditioning around the predictive law (issue 13, item 4).

* :func:`level_rate`: the hold command's flight-path-angle rate back to level flight.
* :func:`clip_climb`: the altitude error the law sees, clipped to a band whose
  equilibrium is a steady climb at ``climb_fraction * gamma_max``
  (``FlyableParams.climb_fraction``): a smooth climb, not a bang-bang gamma rate.
* :class:`ClimbArrival`: the timing of a climb spiral's last loop. A waypoint too high
  (or low) to be reached on the way in is circled by teardrops
  (``WaypointReference``): fly past it, turn back, pass over it again, each pass a
  minimal loop of fixed duration. The waypoint counts once the aircraft passes within
  its acceptance radius *in 3D*, so the climb finishes at the first pass after the
  altitude is in reach, up to a whole loop late (climb_3d: the altitude was in reach
  2.6 s before the pass, the loop takes 19 s). :class:`ClimbArrival` stretches the
  last loop instead: at the end of a minimal teardrop, when turning back now would
  bring the aircraft over the waypoint before its altitude is in reach and another
  minimal loop would end later than needed, it keeps flying out until the way back
  takes as long as the rest of the climb.
* With a :class:`~liepc_guidance.core.climb_helix.ClimbHelix` (the default) only the
  first pass below the waypoint is timed this way: from it the rest of the climb is one
  circle through the waypoint whose whole loops end as the altitude comes in reach.

Lengths in m, times in s, angles in rad, ENU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from liepc_guidance.core.climb_helix import ClimbHelix
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import RefSample, wrap_angle

REACH_FRACTION = 0.8
"""The arrival is timed for an altitude error of this fraction of the acceptance radius
(a pass within 30 m horizontally then counts; 0.2 of the radius is 0.8 s of a 5 deg climb
at 150 m/s of timing error before the pass misses)."""


def level_rate(gamma: float, params: ModelParams, level_time: float) -> float:
    """Flight-path-angle rate that returns gamma to level flight, rad/s (bounded)."""
    rate = -gamma / level_time
    return min(max(rate, -params.gamma_rate_max), params.gamma_rate_max)


def climb_band(fraction: float, altitude_h: float, params: ModelParams) -> float:
    """Largest altitude error the law sees, m: ``fraction h_alt V gamma_max``.

    The predictive law closes an altitude error over its altitude interval, so the
    clipped error's equilibrium is a steady climb at ``fraction * gamma_max``.
    """
    return fraction * altitude_h * params.speed * params.gamma_max


def clip_climb(ref: RefSample, z: float, band: float) -> RefSample:
    """``ref`` with its altitude at most ``band`` m from the aircraft's ``z`` (in place)."""
    dz = ref.q_values()[2] - z
    if abs(dz) > band:
        ref.set_value(0, 2, z + math.copysign(band, dz))
    return ref


def return_length(x: float, y: float, psi: float, wx: float, wy: float,
                  radius: float) -> float:
    """Length of the turn (radius ``radius``) towards (wx, wy), then the straight to it, m.

    The turn is to the side the point lies on; a point inside that turn circle is
    reached by turning the other way.
    """
    dx, dy = wx - x, wy - y
    c, s = math.cos(psi), math.sin(psi)
    side = 1.0 if c * dy - s * dx >= 0.0 else -1.0
    for _ in range(2):
        cx, cy = x - side * radius * s, y + side * radius * c
        dc = math.hypot(wx - cx, wy - cy)
        if dc > radius:
            break
        side = -side
    else:
        return 2.0 * math.pi * radius  # on both circles: a point cannot be (a full loop)
    straight = math.sqrt(dc * dc - radius * radius)
    # Heading at the tangent point: the bearing from it to the point.
    theta = math.atan2(wy - cy, wx - cx) + side * math.asin(radius / dc)
    sweep = ((theta - psi) * side) % (2.0 * math.pi)
    return radius * sweep + straight


def return_time(x: float, y: float, psi: float, wx: float, wy: float, radius: float,
                speed: float, wind: tuple[float, float] = (0.0, 0.0)) -> float:
    """Time to turn towards (wx, wy) and fly to it at ``speed`` in ``wind``, s.

    Flown in the air frame, where the point drifts against the wind: the way is
    :func:`return_length` to where the point is when the aircraft gets there (a fixed
    point iteration, three steps; exact without wind).
    """
    t = return_length(x, y, psi, wx, wy, radius) / speed
    if wind[0] or wind[1]:
        for _ in range(3):
            t = return_length(x, y, psi, wx - wind[0] * t, wy - wind[1] * t, radius) / speed
    return t


@dataclass
class ClimbArrival:
    """Times a climb spiral's loops to the climb (module doc).

    When the aircraft passes the waypoint (it goes behind) out of reach in altitude, the
    way back is predicted (:func:`return_time` at R_min in the wind estimate, plus how
    much longer the last way back took than predicted: the law's roll-in and carrot
    fly a wider turn); turning back at once, that is a minimal loop, pass to pass. Of
    the climb time left after the way back, a whole number of minimal loops is kept for
    later; the rest stretches this loop: the aircraft flies on straight until the way
    back takes that much longer. So every loop is minimal except one, and the last pass
    comes as the altitude comes in reach instead of up to a loop later.

    Attributes:
        climb_rate: the steady climb (or descent) rate the law flies, m/s.
        reach: altitude error at which the waypoint is in reach, m.
        speed: airspeed, m/s (the way back is flown at it).
        turn_radius: radius of the turn back in the air, m (the guidance sets R_min).
        wind: the wind estimate (wx, wy), m/s (the guidance sets it).
        pass_radius: a waypoint that goes behind within this horizontal distance is
            passed, m (twice the acceptance radius).
        helix: the circle the rest of the climb is flown on from the first pass below
            the waypoint (None: every loop a teardrop, stretched as above).
    """

    climb_rate: float
    reach: float
    speed: float
    turn_radius: float = 0.0
    wind: tuple[float, float] = (0.0, 0.0)
    pass_radius: float = 100.0
    helix: ClimbHelix | None = None
    _behind: bool = field(default=False, repr=False)
    _keep: float | None = field(default=None, repr=False)  # climb time kept for later
    _turned: tuple[float, float] | None = field(default=None, repr=False)
    _correction: float = field(default=0.0, repr=False)  # s, way back flown - predicted
    _climbing: bool = field(default=False, repr=False)

    @classmethod
    def for_waypoint(cls, params: ModelParams, fraction: float, acceptance: float,
                     helix: bool = True) -> ClimbArrival | None:
        """The timing for a waypoint with ``acceptance`` m, climbs at ``fraction``.

        None without a steady climb (``fraction`` 0: the paper's law). ``helix``: fly
        the climb's loops on one circle (:class:`ClimbHelix`), else as teardrops.
        """
        if fraction <= 0.0:
            return None
        rate = fraction * params.speed * params.gamma_max
        return cls(rate, REACH_FRACTION * acceptance, params.speed,
                   pass_radius=2.0 * acceptance,
                   helix=ClimbHelix(2.0 * acceptance) if helix else None)

    def on_helix(self, position: list[float], heading: float,
                 waypoint: tuple[float, float, float]) -> bool:
        """Is the climb flown on its helix now (planned at a pass below the waypoint)?

        ``position`` and ``waypoint`` are (x, y, z), m; ``heading`` rad.
        """
        if self.helix is None:
            return False
        active = self.helix.update(position, heading, waypoint,
                                   self.climb_time(position[2], waypoint[2]), self.speed,
                                   self.turn_radius, self.wind)
        if active:  # the teardrop timing starts afresh when the helix hands over
            self._behind, self._keep, self._turned, self._correction = False, None, None, 0.0
        return active

    def climb_time(self, z: float, waypoint_z: float) -> float:
        """Time until the altitude is in reach, s (0 when it is)."""
        return max(0.0, abs(waypoint_z - z) - self.reach) / self.climb_rate

    def hold(self, t: float, position: list[float], heading: float,
             waypoint: tuple[float, float, float]) -> bool:
        """Fly on straight (True) instead of turning back to the waypoint?

        ``position`` and ``waypoint`` are (x, y, z), m; ``heading`` rad.
        """
        x, y, z = position[:3]
        bearing = math.atan2(waypoint[1] - y, waypoint[0] - x)
        behind = abs(wrap_angle(bearing - heading)) > 0.5 * math.pi
        passed, self._behind = behind and not self._behind, behind
        if not behind:
            return False
        # Only a pass over the waypoint decides (not a bearing swung behind in a turn).
        passed = passed and math.hypot(waypoint[0] - x, waypoint[1] - y) < self.pass_radius
        predicted = return_time(x, y, heading, waypoint[0], waypoint[1], self.turn_radius,
                                self.speed, self.wind)
        if passed:
            self._decide(t, predicted, self.climb_time(z, waypoint[2]))
        slack = self.climb_time(z, waypoint[2]) - (predicted + self._correction)
        if self._keep is not None and slack > self._keep:
            return True
        self._keep = None
        if self._turned is None:
            self._turned = (t, predicted)  # turning back now: time the way back
            self._climbing = slack + predicted + self._correction > 0.0
        return False

    @property
    def inbound(self) -> bool:
        """Turning back to a waypoint out of reach in altitude, on the predicted way.

        The way back is a turn the aircraft can fly, so no teardrop is started on it (the
        teardrop's wider circle, 1.3 ground turn radii, caught the waypoint during the turn
        back in climb_3d_wind and flew the aircraft away from it for another loop).
        """
        return self._turned is not None and self._climbing

    def _decide(self, t: float, predicted: float, climb: float) -> None:
        """Just passed the waypoint: calibrate the way back, keep whole loops for later."""
        if self._turned is not None:  # how long the last way back really took
            turned_at, last = self._turned
            self._correction = max(0.0, (t - turned_at) - last)
        self._turned = None
        loop = predicted + self._correction  # turning back at once
        slack = climb - loop
        self._keep = math.floor(slack / loop) * loop if slack > 0.0 and loop > 0.0 else None

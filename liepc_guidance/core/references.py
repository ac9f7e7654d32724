"""Reference trajectories with analytic derivatives: loiter patterns and waypoints.

Every reference yields a :class:`RefSample`: the full reference vector
``q = [x, y, z, psi, gamma]`` and its first and second time derivatives, so the
predictive controller can form ``d(t,h) = sum_k h^k/k! q^(k)`` (METHOD.md eq. 9).

Loiter patterns (STANAG 4586: circle, race-track, figure-8) are closed planar paths
built from straight segments and circular arcs (:class:`SegmentPath`), flown at the
aircraft speed ``V`` at constant altitude. The arc length along the pattern is
``s(t) = s0 + V (t - t0)``; ``s0`` is the entry phase:

* ``entry: paper`` -- the paper's fixed phase: the circle starts at angle 0 (the point
  ``centre + (R, 0)``), i.e. ``x = xc + R cos(w t)``.
* ``entry: dubins`` (default) -- the reference is placed so that it reaches the join
  point at the moment the aircraft does, the join point being the pattern point
  reachable by the shortest Dubins path at R_min from the aircraft's pose when the
  leg starts. The aircraft then never chases a reference that ran away from it.

With ``phase: path`` the phase is instead re-anchored every step to the point of the
path nearest to the aircraft, which turns the time-parameterised reference into a
path-following one (no along-track error). With the Dubins entry the path first
follows the shortest Dubins join path (turn radius ``join_radius_factor * R_min``, 1.1:
a 10 % margin over R_min so the aircraft is not asked to fly at its bank limit; 1.2
from the centre of a 1.24 R_min circle took 1.21x the Dubins bound, 1.1 takes 1.08x)
from the aircraft's pose to the join point, then the pattern: the aircraft is never
asked to do what it cannot.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from liepc_guidance.core import dubins_scan
from liepc_guidance.core.clothoid import transition_offsets, turn_moves
from liepc_guidance.core.dubins import RollLimits, dubins_length, dubins_path, flyable_join_steps
from liepc_guidance.core.join_ramp import ramped_join_steps
from liepc_guidance.core.search_steps import Steps, advance, finish

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.fmod(a + math.pi, TWO_PI)
    if w <= 0.0:
        w += TWO_PI
    return w - math.pi


def wind_track(speed: float, c: float, s: float, wind: tuple[float, float]) -> tuple[float, float]:
    """Ground speed (m/s) and wind-correction angle (rad) along the course (cos c, sin s).

    An aircraft at airspeed ``speed`` holding the course in ``wind`` (wx, wy), m/s, crabs
    by ``-asin(cross wind / speed)``; the ground speed is kept above 10 % of the airspeed
    (a head wind stronger than the aircraft leaves no track to follow).
    """
    if not (wind[0] or wind[1]):
        return speed, 0.0
    along = wind[0] * c + wind[1] * s
    cross = -wind[0] * s + wind[1] * c
    crab = -math.asin(max(-1.0, min(1.0, cross / speed)))
    return max(speed * math.cos(crab) + along, 0.1 * speed), crab


class RefSample:
    """Reference state and derivatives in full coordinates [x, y, z, psi, gamma].

    ``derivs[k]`` is the k-th time derivative (k = 0, 1, 2). Built from an array, or from
    plain nested lists (``rows=``, what the control step's references make): the array is
    then made only if someone asks for it, and :meth:`rows` gives the lists.
    """

    __slots__ = ("_derivs", "_rows")

    def __init__(self, derivs: np.ndarray | None = None, *,
                 rows: list[list[float]] | None = None) -> None:
        """From ``derivs`` (3 x 5 array) or ``rows`` (3 lists of 5 floats)."""
        if (derivs is None) == (rows is None):
            raise ValueError("RefSample needs derivs or rows, not both")
        self._derivs, self._rows = derivs, rows

    @property
    def derivs(self) -> np.ndarray:
        """The derivatives as a 3 x 5 array (may be written to: :meth:`rows` follows)."""
        if self._derivs is None:
            self._derivs = np.array(self._rows)
        self._rows = None   # the caller may write into the array
        return self._derivs

    def rows(self) -> list[list[float]]:
        """The derivatives as nested lists of floats (not to be written to)."""
        if self._rows is None:
            self._rows = self._derivs.tolist()
        return self._rows

    def set_value(self, k: int, i: int, value: float) -> None:
        """Entry ``i`` of the ``k``-th derivative := ``value``."""
        if self._derivs is not None:
            self._derivs[k, i] = value
        if self._rows is not None:
            self._rows[k][i] = value

    @property
    def q(self) -> np.ndarray:
        """Reference state [x, y, z, psi, gamma] (m, m, m, rad, rad)."""
        return self.derivs[0]

    def q_values(self) -> list[float]:
        """:attr:`q` as plain floats (not to be written to)."""
        return self.rows()[0]

    def __repr__(self) -> str:
        """As the dataclass it was."""
        return f"RefSample(derivs={self.derivs!r})"


class Pose(NamedTuple):
    """Planar pose on a path: position (m), heading (rad), signed curvature (1/m).

    A named tuple: the reference makes several per step (half a frozen dataclass's cost).
    """

    x: float
    y: float
    psi: float
    kappa: float


@dataclass(frozen=True)
class Segment:
    """A straight segment (kappa = 0) or circular arc (kappa != 0) of a path."""

    x0: float
    y0: float
    psi0: float
    length: float
    kappa: float

    @cached_property
    def _trig(self) -> tuple[float, float]:
        """(cos psi0, sin psi0), once: poses and projections ask every step."""
        return math.cos(self.psi0), math.sin(self.psi0)

    @cached_property
    def _circle(self) -> tuple[float, float, float, float]:
        """An arc's signed radius, centre and start angle about it (once)."""
        r = 1.0 / self.kappa
        cx, cy = self.x0 - r * math.sin(self.psi0), self.y0 + r * math.cos(self.psi0)
        return r, cx, cy, math.atan2(self.y0 - cy, self.x0 - cx)

    def pose(self, s: float) -> Pose:
        """Pose at arc length ``s`` in [0, length] from the segment start."""
        k = self.kappa
        c, sn = self._trig
        if k == 0.0:
            return Pose(self.x0 + s * c, self.y0 + s * sn, self.psi0, 0.0)
        psi = self.psi0 + k * s
        x = self.x0 + (math.sin(psi) - sn) / k
        y = self.y0 - (math.cos(psi) - c) / k
        return Pose(x, y, psi, k)

    def nearest(self, px: float, py: float) -> tuple[float, float]:
        """(arc length from the start, distance) of the segment point nearest to (px, py)."""
        if self.kappa == 0.0:
            c, sn = self._trig
            s = min(max((px - self.x0) * c + (py - self.y0) * sn, 0.0), self.length)
            return s, math.hypot(px - self.x0 - s * c, py - self.y0 - s * sn)
        # Angle swept from the start point to the projection, in the direction of travel.
        r, cx, cy, a0 = self._circle
        a = math.atan2(py - cy, px - cx)
        sweep = ((a - a0) if self.kappa > 0 else (a0 - a)) % TWO_PI
        s = sweep * abs(r)
        if s <= self.length:
            return s, abs(math.hypot(px - cx, py - cy) - abs(r))
        end = self.pose(self.length)
        d_end = math.hypot(px - end.x, py - end.y)
        d_start = math.hypot(px - self.x0, py - self.y0)
        return (self.length, d_end) if d_end <= d_start else (0.0, d_start)

    def nearest_within(self, px: float, py: float, a: float, b: float) -> tuple[float, float]:
        """(arc length, distance) of the point of the piece [a, b] nearest to (px, py).

        ``0 <= a <= b <= length``, arc lengths from the segment start, m.
        """
        if self.kappa == 0.0:
            c, sn = self._trig
            s = min(max((px - self.x0) * c + (py - self.y0) * sn, a), b)
            return s, math.hypot(px - self.x0 - s * c, py - self.y0 - s * sn)
        r, cx, cy, a0 = self._circle
        ang = math.atan2(py - cy, px - cx)
        lap = TWO_PI * abs(r)
        s = ((ang - a0) if self.kappa > 0 else (a0 - ang)) % TWO_PI * abs(r)
        s += math.ceil((a - s) / lap) * lap   # the first projection at or after a
        if s <= b:
            return s, abs(math.hypot(px - cx, py - cy) - abs(r))
        # Along a circle the distance has one minimum (the projection): off it, the
        # nearest point of an arc piece is one of its ends.
        pa, pb = self.pose(a), self.pose(b)
        da, db = math.hypot(px - pa.x, py - pa.y), math.hypot(px - pb.x, py - pb.y)
        return (a, da) if da <= db else (b, db)


class SegmentPath:
    """A planar path of straight and arc segments, optionally closed (a loop).

    Built turtle-style from a start pose and a list of ``("line", length)`` or
    ``("arc", radius, signed_sweep_rad)`` moves (positive sweep turns left, ccw).
    """

    def __init__(self, x0: float, y0: float, psi0: float,
                 moves: list[tuple], closed: bool) -> None:
        """Build the path; raise ValueError for a non-positive length or radius."""
        self.segments: list[Segment] = []
        x, y, psi = x0, y0, psi0
        for move in moves:
            if move[0] == "line":
                length, kappa = float(move[1]), 0.0
            else:
                radius, sweep = float(move[1]), float(move[2])
                if radius <= 0:
                    raise ValueError(f"arc radius must be positive, got {radius}")
                length, kappa = radius * abs(sweep), math.copysign(1.0 / radius, sweep)
            if length <= 0:
                raise ValueError(f"segment length must be positive, got {length}")
            seg = Segment(x, y, psi, length, kappa)
            self.segments.append(seg)
            end = seg.pose(length)
            x, y, psi = end.x, end.y, end.psi
        self.closed = closed
        self._starts = [0.0]
        for seg in self.segments:
            self._starts.append(self._starts[-1] + seg.length)
        self.length = self._starts[-1]
        # A closed path's heading gain per lap (rad), for pose(): a constant of the path.
        last = self.segments[-1] if self.segments else None
        self._heading_gain = (last.pose(last.length).psi - self.segments[0].psi0
                              if last is not None else 0.0)
        self._one = last if len(self.segments) == 1 else None   # a circle: no search

    @property
    def starts(self) -> list[float]:
        """Arc length at which each segment starts, m (the last entry is the length)."""
        return self._starts

    def pose(self, s: float) -> Pose:
        """Pose at arc length ``s`` (wrapped for a closed path, clamped otherwise).

        The heading is continuous in ``s`` (not wrapped), plus 2*pi*turns for loops.
        """
        turns = 0
        if self.closed:
            turns, s = divmod(s, self.length)
        else:
            s = min(max(s, 0.0), self.length)
        i = 0 if self._one is not None else min(bisect.bisect_right(self._starts, s) - 1,
                                                len(self.segments) - 1)
        p = self.segments[i].pose(s - self._starts[i])
        if turns and self.closed:
            return Pose(p.x, p.y, p.psi + turns * self._heading_gain, p.kappa)
        return p

    def nearest(self, px: float, py: float) -> tuple[float, float]:
        """(arc length, distance) of the path point nearest to (px, py)."""
        if self._one is not None:   # the loop below for one segment
            s, d = self._one.nearest(px, py)
            return (0.0 + s, d) if d < math.inf else (0.0, math.inf)
        best_s, best_d = 0.0, math.inf
        for start, seg in zip(self._starts, self.segments, strict=False):
            s, d = seg.nearest(px, py)
            if d < best_d:
                best_s, best_d = start + s, d
        return best_s, best_d


@dataclass(frozen=True)
class LineTrack:
    """A straight waypoint leg from ``origin`` A to ``waypoint`` B (horizontal, m)."""

    origin: np.ndarray
    waypoint: np.ndarray


@dataclass(frozen=True)
class CircleTrack:
    """A circle loiter: centre (m), radius (m), direction (+1 counter-clockwise, -1 clockwise)."""

    center: np.ndarray
    radius: float
    direction: float


@dataclass(frozen=True)
class PathTrack:
    """Any other planar path (race-track, figure-8, a continuous route)."""

    path: SegmentPath


Track = LineTrack | CircleTrack | PathTrack
"""What a path-following law (L1, NPFG) follows: the typed geometry of a target."""


def circle_of(path: SegmentPath) -> CircleTrack | None:
    """The circle if ``path`` is one full-circle arc, else None."""
    if len(path.segments) != 1 or path.segments[0].kappa == 0.0:
        return None
    seg = path.segments[0]
    r = 1.0 / seg.kappa
    center = np.array([seg.x0 - r * math.sin(seg.psi0), seg.y0 + r * math.cos(seg.psi0)])
    return CircleTrack(center, abs(r), math.copysign(1.0, seg.kappa))


def track_of(path: SegmentPath) -> Track:
    """The typed track of a closed pattern or an open path."""
    return circle_of(path) or PathTrack(path)


def pattern_path(pattern: str, center: tuple[float, float], radius: float, length: float,
                 heading: float, clockwise: bool, transition: float = 0.0) -> SegmentPath:
    """Build a STANAG 4586 loiter pattern as a closed :class:`SegmentPath`.

    Args:
        pattern: ``circle``, ``racetrack`` or ``figure8``.
        center: pattern centre (x, y), m.
        radius: turn radius R, m.
        length: race-track: length of each straight; figure-8: distance between the
            two circle centres (must exceed 2R). Ignored for a circle. m.
        heading: orientation of the pattern's major axis from +x, rad.
        clockwise: direction of flight seen from above (figure-8: of the first loop).
        transition: race-track and figure-8: length of the curvature ramps (m) between
            the straights and the turns (0 = none, the nominal pattern). The turn circles
            keep their centres and radius; the straights move out by the ramp's shift
            (``transition_offsets``) and the ramps take the place of their ends.
    """
    sgn = -1.0 if clockwise else 1.0
    along, across, _ = (transition_offsets(radius, transition) if transition > 0.0
                        else (0.0, radius, 0.0))
    if pattern == "circle":
        # The paper's parameterisation: start at centre + (R, 0) rotated by heading.
        local = (radius, 0.0, sgn * math.pi / 2)
        moves: list[tuple] = [("arc", radius, sgn * TWO_PI)]
    elif pattern == "racetrack":
        straight = length - 2.0 * along
        if straight <= 0.0:
            raise ValueError(f"racetrack straights {length} too short for {transition} m ramps")
        local = (-length / 2.0 + along, -sgn * across, 0.0)
        half = [("line", straight)] + turn_moves(radius, sgn * math.pi, transition)
        moves = half + half
    elif pattern == "figure8":
        if length <= 2.0 * radius:
            raise ValueError(f"figure8 length {length} must exceed 2*radius {2 * radius}")
        if length <= 2.0 * across:
            raise ValueError(f"figure8 length {length} too short for {transition} m ramps")
        beta = math.asin(2.0 * across / length)
        half = length / 2.0 * math.cos(beta) - along
        if half <= 0.0:
            raise ValueError(f"figure8 length {length} too short for {transition} m ramps")
        # Start at the crossing point heading towards the first loop; the first loop
        # turns in the given direction, the second in the other.
        local = (0.0, 0.0, -sgn * beta)
        sweep = math.pi + 2.0 * beta
        moves = ([("line", half)] + turn_moves(radius, sgn * sweep, transition)
                 + [("line", 2.0 * half)] + turn_moves(radius, -sgn * sweep, transition)
                 + [("line", half)])
    else:
        raise ValueError(f"unknown loiter pattern {pattern!r}")
    c, s = math.cos(heading), math.sin(heading)
    x0 = center[0] + c * local[0] - s * local[1]
    y0 = center[1] + s * local[0] + c * local[1]
    return SegmentPath(x0, y0, local[2] + heading, moves, closed=True)


def open_path(pose: tuple[float, float, float], moves: list[tuple]) -> SegmentPath | None:
    """The open path of turtle ``moves`` from ``pose`` (x, y m, psi rad); None if no moves."""
    return SegmentPath(pose[0], pose[1], pose[2], moves, closed=False) if moves else None


class LoiterReference:
    """A loiter pattern flown at speed ``V`` at constant altitude.

    ``q = [x, y, altitude, psi, 0]``, ``q' = [V cos psi, V sin psi, 0, V kappa, 0]``,
    ``q'' = [-V^2 kappa sin psi, V^2 kappa cos psi, 0, 0, 0]`` (piecewise-constant
    curvature, so psi'' = 0 inside each segment).
    """

    def __init__(self, path: SegmentPath, altitude: float, speed: float,
                 entry: str = "dubins", phase: str = "time", lead: float = 0.0,
                 join_radius_factor: float = 1.1, roll: RollLimits | None = None,
                 ramp_lag: float = 0.0) -> None:
        """Create the reference; call :meth:`start` when the leg begins.

        ``roll``: the airframe's roll limits; the path-phase join is then the one it flies
        soonest (``dubins.flyable_join``), not the shortest. ``ramp_lag``: the roll time
        constant, s; > 0 with ``roll`` lets the join arrive on a curvature ramp
        (``core.join_ramp``).
        """
        if entry not in ("dubins", "paper"):
            raise ValueError(f"unknown loiter entry rule {entry!r}")
        if phase not in ("time", "path"):
            raise ValueError(f"unknown loiter phase mode {phase!r}")
        self.path = path
        self._track = track_of(path)
        self.altitude = altitude
        self.speed = speed
        self.entry = entry
        self.phase = phase
        self.lead = lead
        self.join_radius_factor = join_radius_factor
        self.roll = roll
        self.ramp_lag = ramp_lag
        self.join: SegmentPath | None = None  # Dubins join path (path phase only)
        self.replanned = False  # the join was planned again once its first turn was flown
        self.since_replan = 0.0  # s flown since the join was last planned again
        # A replan being searched (core.search_steps): its start pose and its search.
        self._replan: tuple[tuple[float, float, float], Steps[list[tuple]]] | None = None
        self.t0 = 0.0
        self.s0 = 0.0
        self.wind = (0.0, 0.0)  # estimated (wx, wy), m/s; set by the guidance
        self.offset = 0.0  # m, reference point shifted left of the path (core.loiter_trim)
        self._nearest_key: tuple[float, float] | None = None
        self._nearest_value = (0.0, math.inf)

    def start(self, t0: float, pose: tuple[float, float, float], min_turn_radius: float) -> None:
        """Fix the entry phase for a leg starting at ``t0`` from ``pose`` (x, y, psi)."""
        self.t0 = t0
        self.join = None
        self._replan = None
        self.replanned = False
        self.since_replan = 0.0
        self.join_length = 0.0  # m flown before the pattern itself (Dubins entry)
        self.join_end_kappa = 0.0  # 1/m, the pattern's at the plain join's goal
        if self.entry == "paper":
            self.s0 = 0.0
            return
        self.s0, self.join_length = self.dubins_entry(pose, min_turn_radius)
        if self.phase == "path":
            rho = self.join_radius_factor * min_turn_radius
            if self.roll is not None:
                self.use_join(open_path(pose, finish(self._join_steps(pose, rho, 0.0))))
            else:
                join, self.join_end_kappa = self.plain_join(pose, rho)
                self.use_join(join)

    def plain_join(self, pose: tuple[float, float, float],
                   rho: float) -> tuple[SegmentPath | None, float]:
        """The shortest Dubins join at radius ``rho`` (m): (path or None, goal's curvature).

        The goal's curvature is the pattern's, 1/m (``core.join_lag`` costs the bank
        change onto it).
        """
        s0_join, join_length = self.dubins_entry(pose, rho)
        goal = self.path.pose(s0_join + join_length)
        return open_path(pose, dubins_path(pose, (goal.x, goal.y, goal.psi), rho)), goal.kappa

    def use_join(self, join: SegmentPath | None) -> None:
        """Fly ``join`` as the join; none if None."""
        if join is not None:
            self.join = join
            self.join_length = join.length

    def first_turn_flown(self, position: tuple[float, float]) -> bool:
        """Whether the aircraft at ``position`` (x, y) is past the join's first move."""
        if self.join is None or not self.join.segments:
            return False
        return self.join.nearest(position[0], position[1])[0] > self.join.segments[0].length

    def replan_due(self, position: tuple[float, float], dt: float, interval: float,
                   off_plan: float = 0.0) -> bool:
        """Whether to plan the rest of the join again now (``dt`` s since the last ask).

        The first time once the first turn is flown; then, with ``interval`` > 0 s, every
        ``interval`` s while at least ``interval`` s of join (at V) are left and the
        aircraft is more than ``off_plan`` m from the join: an airframe whose real
        roll-out differs from the plan's leaves every plan again, one that follows its
        plan keeps it.
        """
        if self.join is None or self.roll is None:
            return False
        if not self.replanned:
            return self.first_turn_flown(position)
        self.since_replan += dt
        if interval <= 0.0 or self.since_replan < interval:
            return False
        along, off = self.join.nearest(position[0], position[1])
        return self.join.length - along >= self.speed * interval and off >= off_plan

    def replan_join(self, pose: tuple[float, float, float], min_turn_radius: float,
                    start_kappa: float) -> None:
        """Plan the rest of the join again from ``pose`` (path phase with roll limits).

        ``start_kappa``: the curvature the aircraft turns at now, 1/m (the cost of the
        first bank change starts there). No join left when the new one is empty.
        """
        self.start_replan(pose, min_turn_radius, start_kappa)
        if self._replan is not None:
            self.run_replan(0.0, math.inf)

    @property
    def replanning(self) -> bool:
        """Whether a replan of the join is being searched (:meth:`run_replan`)."""
        return self._replan is not None

    def start_replan(self, pose: tuple[float, float, float], min_turn_radius: float,
                     start_kappa: float) -> None:
        """Start :meth:`replan_join`'s search (:meth:`run_replan`; the join flown meanwhile)."""
        if self.join is None or self.roll is None or self.phase != "path":
            return
        rho = self.join_radius_factor * min_turn_radius
        self._replan = (pose, self._join_steps(pose, rho, start_kappa))
        self.replanned = True
        self.since_replan = 0.0

    def run_replan(self, dt: float, budget: float) -> None:
        """Run the replan ``budget`` evaluations on (``dt``: s since the last ask); then fly it."""
        pose, search = self._replan
        self.since_replan += dt
        done, moves, _ = advance(search, budget)
        if done:
            self._replan = None
            self.join = open_path(pose, moves)

    def _join_steps(self, pose: tuple[float, float, float], rho: float,
                    start_kappa: float) -> Steps[list[tuple]]:
        """The join's moves the airframe flies soonest (with roll limits), ramped or not."""
        assert self.roll is not None
        if self.ramp_lag > 0.0:
            return ramped_join_steps(pose, self.path, rho, self.roll, self.ramp_lag,
                                     start_kappa=start_kappa)
        return flyable_join_steps(pose, self.path, rho, self.roll, start_kappa=start_kappa)

    def dubins_entry(self, pose: tuple[float, float, float],
                     min_turn_radius: float, samples: int = 360) -> tuple[float, float]:
        """(s0, join path length) of the Dubins entry rule (see module docstring).

        The pattern is sampled every ``length/samples`` metres; for each sample the
        shortest Dubins path from ``pose`` to (point, tangent heading) is computed and
        the shortest wins; ``s0 = s_join - L`` places the reference ``L`` metres
        behind the join point, so both arrive together.
        """
        goals = dubins_scan.pattern_samples(self.path, samples)
        # Only the samples whose lower bound is not above a length reached are planned
        # exactly: the exact scan's choice and floats (core.dubins_scan).
        planned = dubins_scan.candidates(
            dubins_scan.entry_bounds(pose, goals, min_turn_radius),
            lambda i: dubins_length(pose, goals.poses[i][:3], min_turn_radius), float)
        best_s, best_len = 0.0, math.inf
        for i, length in planned:
            if length < best_len:
                best_s, best_len = self.path.length * i / samples, length
        return best_s - best_len, best_len

    def arc_length(self, t: float, position: tuple[float, float] | None = None) -> float:
        """Arc length of the reference point at time ``t``."""
        if self.phase == "path" and position is not None:
            return self._nearest(position)[0] + self.lead
        return self.s0 + self.speed * (t - self.t0)

    def _join_pose(self, position: tuple[float, float] | None) -> Pose | None:
        """Pose on the join path while the aircraft is still on it, else None."""
        if self.join is None or position is None:
            return None
        s, _ = self.join.nearest(position[0], position[1])
        if s >= self.join.length - 1e-6:
            self.join = None  # joined: from now on the pattern itself
            self._replan = None
            return None
        return self.join.pose(s)

    def set_wind(self, wind: tuple[float, float]) -> None:
        """The guidance's wind estimate (wx, wy), m/s, used by the next samples."""
        self.wind = (float(wind[0]), float(wind[1]))

    def sample(self, t: float, position: tuple[float, float] | None = None) -> RefSample:
        """Reference state and derivatives at time ``t`` (aircraft position for path mode).

        In path mode with a known ``wind`` the reference is the one an aircraft flying
        the path in that wind follows: ground speed ``Vg`` along the tangent and heading
        = course + wind-correction angle (crab), so that a perfectly tracking aircraft
        has zero error. Without wind (or in time mode) ``Vg = V`` and no crab.
        """
        p = self._join_pose(position) or self.path.pose(self.arc_length(t, position))
        c, s = math.cos(p.psi), math.sin(p.psi)
        v, crab = (wind_track(self.speed, c, s, self.wind) if self.phase == "path"
                   else (self.speed, 0.0))
        return RefSample(rows=[
            [p.x - self.offset * s, p.y + self.offset * c, self.altitude, p.psi + crab, 0.0],
            [v * c, v * s, 0.0, v * p.kappa, 0.0],
            [-v * v * p.kappa * s, v * v * p.kappa * c, 0.0, 0.0, 0.0],
        ])

    def track(self) -> Track:
        """The pattern (a circle or a general path); the Dubins join is not part of it."""
        return self._track

    def cross_track(self, position: np.ndarray) -> float:
        """Horizontal distance from ``position`` to the pattern, m."""
        return self._nearest(position)[1]

    def _nearest(self, position) -> tuple[float, float]:
        """``path.nearest`` of the aircraft position, computed once per position.

        A guidance step asks twice (the path-phase reference point, then the
        cross-track error) for the same position.
        """
        key = (float(position[0]), float(position[1]))
        if key != self._nearest_key:
            self._nearest_key, self._nearest_value = key, self.path.nearest(*key)
        return self._nearest_value

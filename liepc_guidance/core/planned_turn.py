"""The guidance target that flies a planned turn (core.turnaround), then the leg.

Lengths in m, angles in rad, ENU.
"""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.core.path_progress import PathProgress
from liepc_guidance.core.references import (
    LineTrack,
    PathTrack,
    RefSample,
    SegmentPath,
    wind_track,
)
from liepc_guidance.core.waypoint_reference import WaypointReference


class PlannedTurn:
    """A guidance ``Target``: a planned path, then the leg's waypoint reference.

    On the plan the reference is the path point nearest to the aircraft (path phase, as
    the loiter's Dubins join): pose, ground speed along the tangent and the
    wind-correction angle, with the waypoint reference's altitude and climb angle. Once
    the aircraft's nearest point is the plan's end, ``waypoint`` (the carrot of the leg)
    is the reference for good.
    """

    def __init__(self, plan: SegmentPath, waypoint: WaypointReference, speed: float) -> None:
        """Fly ``plan`` at airspeed ``speed`` (m/s), then ``waypoint``."""
        self.plan = plan
        self.waypoint = waypoint
        self.speed = speed
        self.wind = (0.0, 0.0)
        self.finished = False
        # Two progress trackers: the law samples the plan at its led state (up to V times
        # the roll lag ahead, ~170 m on the f16) and the cross-track is the aircraft's. One
        # tracker fed both jumped: the aircraft's projection fell more than its 100 m back
        # window behind the led one's and the search took a far segment's start instead
        # (f16 route_sharp: the plan after waypoint 1 dropped at once, 2198 m beyond it).
        self._law = _Nearest(plan)
        self._aircraft = _Nearest(plan)

    def set_wind(self, wind: tuple[float, float]) -> None:
        """The guidance's wind estimate (wx, wy), m/s."""
        self.wind = (float(wind[0]), float(wind[1]))
        self.waypoint.set_wind(wind)

    def sample(self, t: float, position: np.ndarray) -> RefSample:
        """Reference for the aircraft at ``position`` (x, y, z), m."""
        ref = self.waypoint.sample(t, position)
        if self.finished:
            return ref
        s, _ = self._law.nearest(position)
        if s >= self.plan.length - 1e-3:
            self.finished = True
            return ref
        p = self.plan.pose(s)
        c, sn = math.cos(p.psi), math.sin(p.psi)
        v, crab = wind_track(self.speed, c, sn, self.wind)
        q = ref.q_values()
        return RefSample(rows=[   # plain rows: the control step reads them (no array)
            [p.x, p.y, q[2], p.psi + crab, q[4]],
            [v * c, v * sn, 0.0, v * p.kappa, 0.0],
            [-v * v * p.kappa * sn, v * v * p.kappa * c, 0.0, 0.0, 0.0],
        ])

    def track(self) -> PathTrack | LineTrack:
        """The plan while it is flown, then the leg."""
        return self.waypoint.track() if self.finished else PathTrack(self.plan)

    def cross_track(self, position: np.ndarray) -> float:
        """Distance to the plan while it is flown, then to the leg line, m."""
        if self.finished:
            return self.waypoint.cross_track(position)
        return self._aircraft.nearest(position)[1]


class _Nearest:
    """The nearest point of a plan to one stream of positions (its own progress)."""

    def __init__(self, plan: SegmentPath) -> None:
        self.plan = plan
        self._progress = PathProgress(back=100.0, ahead=2.0 * plan.length)
        self._near = (0.0, 0.0)
        self._key: tuple[float, float] | None = None

    def nearest(self, position: np.ndarray) -> tuple[float, float]:
        """(arc length, distance) of the plan point nearest to ``position`` (x, y), m."""
        key = (float(position[0]), float(position[1]))
        if key != self._key:
            self._key = key
            self._near = self._progress.nearest(self.plan, position)
        return self._near

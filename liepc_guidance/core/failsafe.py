"""The supervisor's safe modes, ROS-free: the hold loiter, the geofence return, the safe command.

:class:`~liepc_guidance.core.supervisor.MissionSupervisor` decides *when* (no mission but
a flying aircraft, a route being built, the aircraft outside the fence, odometry stale);
this module is *what* is flown then (docs/RELIABILITY.md, "Failure modes"):

* the hold: a circle about where the aircraft was, at its altitude (:func:`hold_guidance`);
* the fence return: a circle about the fence's home, altitude clamped into the band,
  until the aircraft has been back inside for ``resume_delay`` (:class:`FenceReturn`);
* the safe command while odometry is stale: wings level, gamma toward level flight
  (:func:`safe_command`).
"""

from __future__ import annotations

import enum
import math

from liepc_guidance.core.guidance import Guidance, level_rate
from liepc_guidance.core.mission import Geofence, LoiterLeg, Mission
from liepc_guidance.core.supervisor_io import Command, SupervisorSettings
from liepc_guidance.core.types import AircraftState, GuidanceConfig


def loiter_about(config: GuidanceConfig, center: tuple[float, float], radius: float,
                 altitude: float, t: float, state: AircraftState, name: str) -> Guidance:
    """A guidance flying a circle of ``radius`` (m) about ``center`` (ENU m) at ``altitude``."""
    leg = LoiterLeg(pattern="circle", center=center, radius=radius, altitude=altitude)
    guidance = Guidance(config)
    guidance.start(Mission(legs=[leg], name=name), t, state)
    return guidance


def hold_guidance(settings: SupervisorSettings, t: float,
                  state: AircraftState) -> tuple[Guidance, float]:
    """The hold about where the aircraft is, and its radius (m, never below 2 R_min)."""
    radius = max(settings.hold_radius, 2.0 * settings.config.params.min_turn_radius)
    x, y, z = (float(v) for v in state.full[:3])
    return loiter_about(settings.config, (x, y), radius, z, t, state, "hold"), radius


def airborne(state: AircraftState, speed: float, first_ns: int | None, last_ns: int) -> bool:
    """Flying: time moved on since ``first_ns`` and the twist says at least half ``speed``.

    Time must move: a lockstep plant offering its initial state again and again waits
    for a mission, and answering it with a hold would start it before the mission.
    """
    if first_ns is None or last_ns == first_ns:
        return False
    v = state.ground_velocity
    return v is not None and float(math.hypot(v[0], v[1])) >= 0.5 * speed


def safe_command(config: GuidanceConfig, state: AircraftState, last_ns: int,
                 elapsed: float) -> Command:
    """Wings level, gamma rate toward level flight from the last known gamma.

    ``elapsed``: wall time since the last valid odometry (stamped at ``last_ns``), s.
    """
    gamma = float(state.full[4]) * math.exp(-elapsed / config.level_time)
    return Command(last_ns + int(elapsed * 1e9), 0.0,
                   level_rate(gamma, config.params, config.level_time))


def fence_violation(settings: SupervisorSettings, state: AircraftState) -> str:
    """Why ``state`` is outside the settings' fence ('' inside or with no fence)."""
    fence = settings.fence
    if fence is None:
        return ""
    x, y, z = state.values()[:3]
    return (fence.horizontal_violation(x, y) if settings.config.model == "planar"
            else fence.violation(x, y, z))


class FenceChange(enum.Enum):
    """What one :meth:`FenceReturn.update` changed."""

    NONE = "none"
    EXITED = "exited"           # the return loiter has just begun
    BACK_INSIDE = "back inside"  # inside for resume_delay: the mission resumes


class FenceReturn:
    """The geofence return: outside, a loiter about home until back inside long enough."""

    def __init__(self) -> None:
        """Inside (no return loiter)."""
        self.outside = False
        self.guidance: Guidance | None = None    # the return loiter while outside
        self._inside_since: float | None = None

    def clear(self) -> None:
        """Back to inside (a new mission, a restarted leg, new settings: re-evaluated)."""
        self.outside, self.guidance, self._inside_since = False, None, None

    def update(self, settings: SupervisorSettings, t: float,
               state: AircraftState) -> tuple[FenceChange, str]:
        """The fence at time ``t`` (s): the change and, on exit, why."""
        why = fence_violation(settings, state)
        if why and not self.outside:
            self._enter(settings, settings.fence, t, state)
            return FenceChange.EXITED, why
        if self.outside and why:
            self._inside_since = None
        elif self.outside:
            self._inside_since = self._inside_since if self._inside_since is not None else t
            if t - self._inside_since >= settings.resume_delay:
                self.clear()
                return FenceChange.BACK_INSIDE, ""
        return FenceChange.NONE, ""

    def _enter(self, settings: SupervisorSettings, fence: Geofence, t: float,
               state: AircraftState) -> None:
        low, high = fence.altitude_min, fence.altitude_max
        margin = min(50.0, (high - low) / 4.0)
        altitude = min(max(float(state.full[2]), low + margin), high - margin)
        self.guidance = loiter_about(settings.config, fence.home, settings.return_radius,
                                     altitude, t, state, "fence_return")
        self.outside, self._inside_since = True, None

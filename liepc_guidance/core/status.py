"""The mission status the guidance publishes, ROS-free (docs/NODES.md, ``mission/status``).

:class:`MissionStatus` is what :class:`~liepc_guidance.core.supervisor.MissionSupervisor`
produces and what the tools read back; the ROS message conversion (``DiagnosticStatus``
with key-values) is :func:`liepc_guidance.ros.conversions.status_to_msg` /
:func:`~liepc_guidance.ros.conversions.status_from_msg`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from liepc_guidance.core.events import Event

STATES = ("idle", "accepted", "rejected", "active", "completed", "hold", "stale_odometry",
          "outside_fence")
"""Every value of :attr:`MissionStatus.state`."""


class Level(enum.IntEnum):
    """Severity of a status (the values of ``diagnostic_msgs/DiagnosticStatus`` levels)."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass
class MissionStatus:
    """One ``mission/status`` update.

    Attributes:
        mission_id: 12 hex characters of the document's SHA-256 (:func:`mission_id`).
        state: one of :data:`STATES`.
        message: one line for people (``"<name>: <state>"``).
        reason: why a mission was rejected, or why the hold / safe mode is on.
        leg, waypoint: the active leg and waypoint (-1 = none, e.g. a loiter).
        legs_completed, waypoints_completed: progress (resume hints are ordered by it).
        name: the mission's name.
        event: the text of what happened (an :class:`Event` or a note), for people.
        mission_event: the typed event, when the status reports one.
        warning: a condition the mission flies on with, for people (e.g. a loiter the
            estimated wind makes unflyable, :mod:`~liepc_guidance.core.wind_watch`); '' =
            none. The level is WARN while it is set.
        stamp_ns: odometry stamp (ns, the plant's clock) of the last control update before
            the status, i.e. of the command it goes with (0 = none yet). DiagnosticStatus
            has no header, and the status may reach a recorder before or after its
            command: with this a bag puts every event on its own update.
    """

    mission_id: str = ""
    state: str = "idle"
    message: str = ""
    reason: str = ""
    leg: int = 0
    waypoint: int = -1
    legs_completed: int = 0
    waypoints_completed: int = 0
    name: str = ""
    event: str = ""
    mission_event: Event | None = None
    warning: str = ""
    stamp_ns: int = 0

    @property
    def level(self) -> Level:
        """OK, WARN (safe modes, a warning) or ERROR (rejected)."""
        if self.state == "rejected":
            return Level.ERROR
        if self.state in ("stale_odometry", "outside_fence") or self.warning:
            return Level.WARN
        return Level.OK

    @property
    def progress(self) -> tuple[int, int]:
        """(legs completed, waypoints completed): larger = further along."""
        return self.legs_completed, self.waypoints_completed

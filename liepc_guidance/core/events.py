"""Discrete mission events: typed, never parsed back from text.

The sequencer (:class:`liepc_guidance.core.guidance.Guidance`) emits one :class:`Event`
per thing that happened in an update: a waypoint left (and how), a leg completed, the
mission completed. Everything downstream (the node's ``mission/status``, the simulator,
metrics, bench, tuner, bags) reads the fields; ``str(event)`` is the human text for logs,
the same text the status message carries in its ``event`` key.

On the wire (``mission/status`` key-values, and so in bags) an event travels as the
fields of :meth:`Event.to_fields`; :meth:`Event.from_fields` rebuilds it. The text is
for people only.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class EventKind(enum.Enum):
    """What happened. Waypoint kinds say how the active waypoint was left."""

    WAYPOINT_REACHED = "reached"
    """Within the acceptance radius."""
    WAYPOINT_SWITCHED = "switched"
    """Within the (variable-range) switch distance: a fly-by turn started."""
    WAYPOINT_PASSED = "passed"
    """Passed by without coming within either radius (the pass-by rule)."""
    WAYPOINT_ABANDONED = "abandoned"
    """Orbited without closing in (the abandon rule)."""
    LEG_COMPLETED = "leg_completed"
    MISSION_COMPLETED = "mission_completed"

    @property
    def is_waypoint(self) -> bool:
        """True for the four ways of leaving a waypoint."""
        return self in _WAYPOINT_KINDS

    @property
    def counts_as_reached(self) -> bool:
        """The definition of "waypoint reached": reached or switched, not passed/abandoned."""
        return self in (EventKind.WAYPOINT_REACHED, EventKind.WAYPOINT_SWITCHED)


_WAYPOINT_KINDS = frozenset({EventKind.WAYPOINT_REACHED, EventKind.WAYPOINT_SWITCHED,
                             EventKind.WAYPOINT_PASSED, EventKind.WAYPOINT_ABANDONED})


@dataclass(frozen=True)
class Event:
    """One mission event.

    Attributes:
        kind: what happened.
        leg: index of the leg it happened in (for ``MISSION_COMPLETED``, the last leg).
        waypoint: index of the waypoint left, in its leg (-1 for leg and mission events).
        closest_approach: for waypoint events, the smallest 3D distance to the waypoint
            while it was active, m (NaN when not measured).
    """

    kind: EventKind
    leg: int
    waypoint: int = -1
    closest_approach: float = math.nan

    def __str__(self) -> str:
        if self.kind.is_waypoint:
            return f"waypoint {self.waypoint} {self.kind.value}"
        if self.kind is EventKind.LEG_COMPLETED:
            return f"leg {self.leg} completed"
        return "mission completed"

    def to_fields(self) -> dict[str, str]:
        """The event as ``mission/status`` key-values (strings, as DiagnosticStatus needs).

        The status's own ``event`` key carries ``str(event)`` for people.
        """
        return {"event_kind": self.kind.value, "event_leg": str(self.leg),
                "event_waypoint": str(self.waypoint),
                "event_closest_approach": f"{self.closest_approach:.3f}"}

    @classmethod
    def from_fields(cls, values: dict[str, str]) -> Event | None:
        """The event a status carried, or None (no event, or fields missing or invalid)."""
        try:
            kind = EventKind(values.get("event_kind", ""))
            leg = int(values["event_leg"])
            waypoint = int(values.get("event_waypoint", "-1"))
            closest = float(values.get("event_closest_approach", "nan"))
        except (ValueError, KeyError):
            return None
        return cls(kind, leg, waypoint, closest)


def waypoints_reached(events: list[Event], leg: int | None = None) -> int:
    """Number of waypoints reached (see :attr:`EventKind.counts_as_reached`), in ``leg`` or all."""
    return sum(1 for e in events
               if e.kind.counts_as_reached and (leg is None or e.leg == leg))


def waypoints_missed(events: list[Event], leg: int | None = None) -> int:
    """Number of waypoints passed or abandoned, in ``leg`` or all."""
    return sum(1 for e in events if e.kind.is_waypoint and not e.kind.counts_as_reached
               and (leg is None or e.leg == leg))


def leg_completed(events: list[Event], leg: int) -> bool:
    """True if ``leg`` reported its completion."""
    return any(e.kind is EventKind.LEG_COMPLETED and e.leg == leg for e in events)


def mission_completed(events: list[Event]) -> bool:
    """True if the mission reported its completion."""
    return any(e.kind is EventKind.MISSION_COMPLETED for e in events)

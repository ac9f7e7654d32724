"""What the supervisor's statuses say about a mission's progress (NODES.md, ``mission/status``).

:class:`~liepc_guidance.core.supervisor.MissionSupervisor` keeps the latest
:class:`~liepc_guidance.core.status.MissionStatus`; the functions here build the next one
from the guidance's progress (leg, waypoint, done) and the supervisor's mode, and tell
when a guidance update is worth a status.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from liepc_guidance.core.events import Event
from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.mission import Mission
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.types import GuidanceOutput


@dataclass(frozen=True)
class Mode:
    """The supervisor's mode, as far as a status reports it (most urgent first).

    ``fence_reason``: why the aircraft is outside the fence; ``stale_reason``: why odometry
    is stale; ``hold_reason``: why the law's output is replaced by the hold ('' = not).
    """

    stale: bool = False
    outside: bool = False
    hold: bool = False
    pending: bool = False
    fence_reason: str = ""
    stale_reason: str = ""
    hold_reason: str = ""

    def state(self, done: bool) -> str:
        """The status's ``state`` (one of :data:`~liepc_guidance.core.status.STATES`)."""
        if self.stale:
            return "stale_odometry"
        if self.outside:
            return "outside_fence"
        if self.hold:
            return "hold"
        if self.pending:
            return "accepted"
        return "completed" if done else "active"

    def reason(self, state: str) -> str:
        """The status's ``reason`` in ``state``."""
        if state == "outside_fence":
            return self.fence_reason
        return self.stale_reason if state == "stale_odometry" else self.hold_reason


def progress_status(base: MissionStatus, guidance: Guidance, mission: Mission, mode: Mode,
                    event: Event | str = "") -> MissionStatus:
    """``base`` updated with the progress; ``event`` is a mission event or a free-text note."""
    g = guidance
    done = g.done and g.mission is not None
    state = mode.state(done)
    return replace(base, state=state, leg=len(mission.legs) - 1 if done else g.leg_index,
                   waypoint=-1 if done else g.waypoint_index,
                   legs_completed=len(mission.legs) if done else g.leg_index,
                   waypoints_completed=max(g.waypoint_index, 0) if not done else 0,
                   event=str(event),
                   mission_event=event if isinstance(event, Event) else None,
                   message=f"{mission.name or 'mission'}: {state}",
                   reason=mode.reason(state))


def stale_reason(timeout: float, last_rejection: str) -> str:
    """Why odometry is stale: always says so, and names the gate's latest refusal."""
    why = f"no valid odometry for {timeout:g} s"
    return f"{why} (last refused: {last_rejection})" if last_rejection else why


def reports_progress(out: GuidanceOutput, status: MissionStatus) -> bool:
    """Whether the update ``out`` moved on from the last ``status`` (an event, leg, waypoint)."""
    return bool(out.events or out.leg_index != status.leg or out.waypoint_index != status.waypoint
                or (out.done and status.state != "completed"))

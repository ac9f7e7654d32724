"""A planned turn's two searches, plain then ramped, in two control steps (issue 13).

With a roll lag a planned turn (core.turnaround) is flown ramped unless the ramps do not
fit: the ramped plan is flown when it costs at most ``RAMP_COST_ALLOWANCE`` ramp lengths
more than the plain one. Both are ``scored_plan`` searches of 7-16 ms CPU each (the
approach to a fly-over waypoint: 33 arrival headings, each with its cost after the
waypoint; docs/GUIDANCE.md, "Control step time"), and the step that did both ran over the
20 ms period. So the step that needs the plan searches the plain one and flies it
(:func:`plain_first`); the next step searches the ramped one from the same pose, with the
same ramps and limit, and swaps it in when it fits (:func:`ramped_check`). The plans are
the ones of both searches in one step; the ramped one is flown one step late (the path
tracker takes the aircraft one step, 0.4-5 m, along it). The ramped search goes second
because the plain cost is its limit: searched without one (first), route_sharp_wind's
turn-around took 34 ms instead of 10 (the cost after W searched in full).
"""

from __future__ import annotations

from dataclasses import dataclass

from liepc_guidance.core.planned_turn import PlannedTurn
from liepc_guidance.core.turnaround import Pose, TurnGeometry, scored_plan
from liepc_guidance.core.turnaround_ramps import Ramps
from liepc_guidance.core.waypoint_reference import WaypointReference

RAMP_COST_ALLOWANCE = 4.0
"""A ramped planned turn is flown if it costs at most this many ramp lengths more than the
plain one (core.turnaround costs; route_sharp_wind's teardrop: 2.9, its approach 1.9; where
the ramps do not fit, short_legs with a 0.5 s lag: 5-19, and 247 m loops instead of 34 m)."""


@dataclass(frozen=True)
class RampCheck:
    """The ramped search still owed to a plain plan flown since the step before.

    Attributes:
        pose: the plan's start (x m, y m, ground course rad), the plain plan's.
        geo: the turn planned.
        ramps: the ramps (and plan radius) of the step that planned the plain plan.
        limit: the most the ramped plan may cost (the plain cost plus the allowance), m.
        ref: the leg's waypoint reference (flown after the plan).
        speed: airspeed, m/s.
        flown: the plain plan; a step that replaces it drops the check.
    """

    pose: Pose
    geo: TurnGeometry
    ramps: Ramps
    limit: float
    ref: WaypointReference
    speed: float
    flown: PlannedTurn


def plain_first(pose: Pose, geo: TurnGeometry, ramps: Ramps, ref: WaypointReference,
                speed: float) -> tuple[PlannedTurn | WaypointReference, RampCheck | None]:
    """(the target to fly now, the ramped search owed) of ``geo`` from ``pose``.

    The target is the plain plan (radius ``ramps.rho``), or ``ref`` when there is nothing
    to plan (then no ramped plan either, and no check).
    """
    cost, plan = scored_plan(pose, geo, ramps.rho)
    if plan is None:
        return ref, None
    flown = PlannedTurn(plan, ref, speed)
    limit = cost + RAMP_COST_ALLOWANCE * ramps.transition
    return flown, RampCheck(pose, geo, ramps, limit, ref, speed, flown)


def ramped_check(check: RampCheck) -> PlannedTurn | None:
    """The ramped plan if it fits the check's limit (to fly instead), else None."""
    plan = scored_plan(check.pose, check.geo, check.ramps.rho, check.ramps, check.limit)[1]
    return None if plan is None else PlannedTurn(plan, check.ref, check.speed)

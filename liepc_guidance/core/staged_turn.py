"""A planned turn's two searches, plain then ramped, in two control steps (issue 13).

With a roll lag a planned turn (core.turnaround) is flown ramped unless the ramps do not
fit: the ramped plan is flown when it costs at most ``RAMP_COST_ALLOWANCE`` ramp lengths
more than the plain one. Both are ``scored_plan`` searches of 7-16 ms CPU each (the
approach to a fly-over waypoint: 33 arrival headings, each with its cost after the
waypoint; docs/GUIDANCE.md, "Control step time"), and the step that did both ran over the
20 ms period. So the step that needs the plan searches the plain one
(:func:`plain_first`) and flies the leg's reference one step more; the next step searches
the ramped one from the same pose, with the same ramps and limit, and flies it, or the
plain one when the ramps do not fit (:func:`ramped_check`). The plans are the ones of both
searches in one step, flown one step (20 ms, 0.4-5 m) late: the path tracker takes the
aircraft from its nearest point on the plan.

Not flown meanwhile: the plain plan (the ramped one replacing it a step later jerked the
bank: route_sharp_wind's bank rate RMS 47.7 -> 50.0 deg/s, one step late 48.1). Not
searched first: the ramped plan, because the plain cost is its limit (without one,
route_sharp_wind's turn-around search took 34 ms instead of 10: the cost after W searched
in full).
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
    """The ramped search still owed to a plain plan searched in the step before.

    Attributes:
        pose: the plans' start (x m, y m, ground course rad).
        geo: the turn planned.
        ramps: the ramps (and plan radius) of the step that searched the plain plan.
        limit: the most the ramped plan may cost (the plain cost plus the allowance), m.
        plain: the plain plan (flown when no ramped one fits the limit); its
            ``waypoint`` is the leg's reference, flown meanwhile (a step that replaces it
            drops the check).
    """

    pose: Pose
    geo: TurnGeometry
    ramps: Ramps
    limit: float
    plain: PlannedTurn


def plain_first(pose: Pose, geo: TurnGeometry, ramps: Ramps,
                ref: WaypointReference, speed: float) -> RampCheck | None:
    """The plain search of ``geo`` from ``pose`` (radius ``ramps.rho``) and the ramped owed.

    None when there is nothing to plan (no ramped plan either): ``ref`` is flown.
    """
    cost, plan = scored_plan(pose, geo, ramps.rho)
    if plan is None:
        return None
    limit = cost + RAMP_COST_ALLOWANCE * ramps.transition
    return RampCheck(pose, geo, ramps, limit, PlannedTurn(plan, ref, speed))


def ramped_check(check: RampCheck) -> PlannedTurn:
    """The plan to fly: the ramped one if it fits the check's limit, else the plain one."""
    plan = scored_plan(check.pose, check.geo, check.ramps.rho, check.ramps, check.limit)[1]
    plain = check.plain
    return plain if plan is None else PlannedTurn(plan, plain.waypoint, plain.speed)

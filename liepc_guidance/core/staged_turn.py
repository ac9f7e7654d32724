"""A planned turn's search spread over control steps, a bounded amount per step (issue 13).

A planned turn (core.turnaround) is a ``scored_plan`` search; with a roll lag two (plain,
then ramped, limited by the plain cost plus ``RAMP_COST_ALLOWANCE`` ramp lengths: the
ramped plan is flown when it fits, else the plain one). One search costs 5-30 ms CPU on
the loaded 2-core machine (the approach to a fly-over waypoint: 33 arrival headings, each
with its cost after the waypoint; docs/GUIDANCE.md, "Control step time"), over the 20 ms
period. So the search is a generator (``turnaround.plan_search``) that counts its
evaluations (a batch of Dubins words, a path walked for its overshoot), and a
:class:`TurnSearch` runs it ``STEP_EVALUATIONS`` at most per control step: the step that
needs the plan starts it, every step after runs it on, from the same pose with the same
radius and ramps, and the step that completes it flies the plan. Meanwhile the leg's
reference is flown. The plan is the one of the whole search in one step, flown the steps
it took later (deterministic: the budget is a count, not a time); the path tracker takes
the aircraft from its nearest point on the plan.

Not flown meanwhile: the plain plan (the ramped one replacing it a step later jerked the
bank: route_sharp_wind's bank rate RMS 47.7 -> 50.0 deg/s, one step late 48.1). Not
searched first: the ramped plan, because the plain cost is its limit (without one,
route_sharp_wind's turn-around search took 34 ms instead of 10: the cost after W searched
in full).
"""

from __future__ import annotations

from liepc_guidance.core.planned_turn import PlannedTurn
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.core.search_steps import Steps, advance
from liepc_guidance.core.turnaround import Pose, TurnGeometry, plan_search
from liepc_guidance.core.turnaround_ramps import Ramps
from liepc_guidance.core.waypoint_reference import WaypointReference

RAMP_COST_ALLOWANCE = 4.0
"""A ramped planned turn is flown if it costs at most this many ramp lengths more than the
plain one (core.turnaround costs; route_sharp_wind's teardrop: 2.9, its approach 1.9; where
the ramps do not fit, short_legs with a 0.5 s lag: 5-19, and 247 m loops instead of 34 m)."""

STEP_EVALUATIONS = 60
"""Search evaluations (``turnaround.plan_search``'s count) a control step runs at most, and
then the one it is in: a step of 5-6 ms CPU at most on this machine under load 4-9 (an
evaluation 0.03-0.15 ms; the largest single one, a ramped plan's reach overshoot, 1.4 ms).
A larger budget flies the plan sooner: route_sharp_wind's bank-rate RMS 52.5 deg/s at 60,
50.5 at 100, 47.7 with the whole search in one step (docs/GUIDANCE.md, session 14)."""


def turn_search(pose: Pose, geo: TurnGeometry, rho: float,
                ramps: Ramps | None) -> Steps[SegmentPath | None]:
    """The plan to fly for ``geo`` from ``pose`` at radius ``rho`` (m), in steps.

    With ``ramps`` (their ``rho`` the same) the ramped plan if it costs at most the plain
    one plus ``RAMP_COST_ALLOWANCE`` ramp lengths, else the plain one; None: nothing to
    plan (the leg's reference is flown).
    """
    cost, plain = yield from plan_search(pose, geo, rho)
    if ramps is None or plain is None:
        return plain
    limit = cost + RAMP_COST_ALLOWANCE * ramps.transition
    ramped = (yield from plan_search(pose, geo, rho, ramps, limit))[1]
    return plain if ramped is None else ramped


class TurnSearch:
    """A planned turn being searched for the leg reference ``waypoint`` (module doc)."""

    def __init__(self, pose: Pose, geo: TurnGeometry, rho: float, ramps: Ramps | None,
                 waypoint: WaypointReference, speed: float) -> None:
        """Search from ``pose`` (x m, y m, ground course rad); ``speed``: airspeed, m/s."""
        self.waypoint = waypoint
        self.speed = speed
        self.evaluations = 0   # run so far
        self._search = turn_search(pose, geo, rho, ramps)

    def run(self, budget: int) -> tuple[bool, PlannedTurn | WaypointReference, int]:
        """Run evaluations until ``budget`` are reached (the last may go beyond it).

        Returns (done, the target to fly: the plan once done, else ``waypoint``; the
        evaluations run now).
        """
        done, plan, used = advance(self._search, budget)
        self.evaluations += used
        if plan is None:
            return done, self.waypoint, used
        return done, PlannedTurn(plan, self.waypoint, self.speed), used

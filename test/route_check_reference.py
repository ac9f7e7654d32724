"""The reference for the route check (test_route_check.py): the real switcher, every sample.

``core.route_check.switch_failures`` must answer what a WaypointSwitcher fed every sample
of the ideal route would answer; this is that walk, slow and plain.
"""

import numpy as np

from liepc_guidance.core.route_samples import positions
from liepc_guidance.core.switching import WaypointSwitcher


def dense_walk_failures(geometry, waypoints, origin, min_turn_radius, switch, step,
                        required=None, turn_radius=None, lead=0.0) -> list[int]:
    """Waypoints not reached or switched by the switcher fed every ``step`` m of the route.

    ``turn_radius``: the switcher's R_din radius, as the guidance sets it in wind;
    ``lead``: its lag lead (``WaypointSwitcher.lead_distance``), m.
    """
    sw = WaypointSwitcher(waypoints, origin, min_turn_radius, switch, required)
    if turn_radius is not None:
        sw.turn_radius = turn_radius
    sw.lead_distance = lead
    end = geometry.waypoint_s[-1] + 2.0 * min_turn_radius
    failed = set()
    for p in positions(geometry, np.arange(0.0, end + step, step)):
        index = sw.index
        event = sw.update(p[:3], float(p[3]))
        if event is not None and not event.counts_as_reached:
            failed.add(index)
        if sw.done:
            return sorted(failed)
    failed.add(sw.index)
    return sorted(failed)


def margin_failures_by_windows(geometry, waypoints, origin, min_turn_radius, switch, step,
                               margin, required=None) -> list[int]:
    """The closest-approach margin check as it was: every half step of each window."""
    from liepc_guidance.core.switching import switch_distance

    failed = []
    for i in range(len(waypoints)):
        prev = origin if i == 0 else waypoints[i - 1]
        nxt = waypoints[i + 1] if i + 1 < len(waypoints) else None
        approach = float(geometry.approach[i]) if switch.approach_course else None
        radius = (switch.acceptance_radius if required and required[i] else
                  switch_distance(prev, waypoints[i], nxt, min_turn_radius, switch, approach))
        ws = geometry.waypoint_s[i]
        near = np.arange(max(0.0, ws - radius - 200.0), ws + 200.0, 0.5 * step)
        closest = np.linalg.norm(positions(geometry, near)[:, :3] - waypoints[i], axis=1).min()
        if closest > max(radius - margin, 0.5 * switch.acceptance_radius):
            failed.append(i)
    return failed

"""Least finish time under LiePC's own visiting rule, against the flown one (issue 13).

The benchmark's route bound (core.bounds.route_time) lets every intermediate waypoint be
left on its variable-range switch disk (radius R_din): a bound for a law that switches
there. ``liepc_best`` does not leave a *fly-over* waypoint before it is within its
acceptance radius (core.turnaround.fly_over_flags: turns above 120 deg, legs too short for
the anticipation, climbs a leg cannot make), so part of its finish-time losses against NPFG
is the price of visiting what the peer skips. This bound applies our rule: fly-over
waypoints on disks of their reach radius (the acceptance radius, or the fly-by tolerance
``bank_lag V`` when larger and the mission did not ask for the fly-over), fly-by ones on
their switch disks (aviation's fly-by turn, R_din before the waypoint, lies inside that
disk), the last one on its acceptance disk. Dubins chain at R_min on a finer grid than the
bench's, no wind; with the vertical bound as the bench computes it. The flown time over this
bound is the time our own path wastes (beyond the lag and wind that the bound ignores).

Usage: ``python -m liepc_guidance.tools.bench.visit_bound RUN.json [--scenarios ...]``
(RUN.json a ``liepc-bench --json`` report of the kinematic plant).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from liepc_guidance.core import bounds
from liepc_guidance.core.mission import WaypointLeg
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.turnaround import fly_over_flags
from liepc_guidance.tools import scenarios


def visit_radii(leg: WaypointLeg, origin: np.ndarray, rmin: float, flags: tuple[bool, ...],
                tolerance: float, sp: SwitchParams) -> list[float]:
    """Radius each waypoint is left within under our rule (module doc), m."""
    radii = bounds.switch_radii(leg.waypoints, origin, rmin, sp)
    own = tuple(leg.fly_over) if leg.fly_over else (False,) * len(radii)
    out = []
    for i, r in enumerate(radii):
        if i == len(radii) - 1:
            out.append(leg.acceptance_radius)
        elif flags[i]:
            reach = leg.acceptance_radius if own[i] else max(leg.acceptance_radius, tolerance)
            out.append(reach)
        else:
            out.append(r)
    return out


def visit_bound(scenario: scenarios.Scenario, positions: int = 16,
                headings: int = 48) -> dict:
    """The scenario's least finish time under our visiting rule (module doc), s."""
    config = scenario.configure(scenarios.best_config(scenario.model), False)
    params = config.params
    mission = scenario.mission(params)
    x0 = scenarios.initial_array(scenario)
    leg = mission.legs[0]
    if len(mission.legs) != 1 or not isinstance(leg, WaypointLeg):
        raise ValueError(f"{scenario.name}: only single waypoint-leg missions are bounded")
    sp = bounds.leg_switch(leg, config.switch)
    rmin = params.min_turn_radius
    origin = np.array(x0[:3], dtype=float)
    flags = fly_over_flags(origin, leg.waypoints, rmin, sp.max_switch_fraction,
                           config.flyable.max_fly_by_turn, leg.fly_over, params.gamma_max)
    tolerance = config.bank_lag * params.speed
    radii = visit_radii(leg, origin, rmin, flags, tolerance, sp)
    horizontal = bounds.route_length((x0[0], x0[1], x0[3]), leg.waypoints, radii, rmin,
                                     positions, headings) / params.speed
    vertical = bounds.vertical_time(float(x0[2]), leg.waypoints, radii, params)
    return {"bound_s": max(horizontal, vertical), "horizontal_s": horizontal,
            "vertical_s": vertical, "fly_over": list(flags), "radii_m": radii}


def main(argv: list[str] | None = None) -> int:
    """Print each scenario's flown finish times against the visiting-rule bound."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", help="liepc-bench --json report (kinematic plant)")
    ap.add_argument("--scenarios", nargs="*", default=None)
    ap.add_argument("--plant", default="kinematic")
    args = ap.parse_args(argv)
    with open(args.report, encoding="utf-8") as f:
        report = json.load(f)
    plants = report.get("plants") or {}
    if args.plant not in plants:
        print(f"no plant {args.plant!r} in {args.report} (has {sorted(plants)})", file=sys.stderr)
        return 2
    table = plants[args.plant]
    by_name = {s.name: s for s in scenarios.scenarios()}
    names = args.scenarios or [n for n in table if n in by_name]
    for name in names:
        if name not in by_name:
            print(f"unknown scenario {name!r}", file=sys.stderr)
            return 2
        sc = by_name[name]
        if sc.kind == "loiter" or len(sc.mission(sc.configure(
                scenarios.best_config(sc.model), False).params).legs) != 1:
            continue
        b = visit_bound(sc)
        row = table.get(name, {})
        flown = {k: (row.get(k) or {}).get("finish_s") for k in ("liepc_best", "npfg", "l1")}
        ours = flown["liepc_best"]
        ratio = ours / b["bound_s"] if ours is not None else math.nan
        print(f"{name}: bound {b['bound_s']:.1f} s (h {b['horizontal_s']:.1f}, v "
              f"{b['vertical_s']:.1f}) fly-over {b['fly_over']} radii "
              f"{[round(r) for r in b['radii_m']]}; flown {flown} ours/bound {ratio:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

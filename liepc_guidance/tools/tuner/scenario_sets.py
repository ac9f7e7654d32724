"""The tuner's scenarios and its default tuning and held-out sets per model.

The benchmark set plus route-reference variants of some of them.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable

from liepc_guidance.tools.scenarios import (
    SHARP_ROUTE,
    Scenario,
    load_doc,
    scenarios,
)


def _route_scenarios() -> list[Scenario]:
    zero = (0.0, 0.0, 0.0, 0.0, 0.0)
    route_adaptive = Scenario(
        "route_adaptive", "five-waypoint 3D route on the continuous route reference, "
        "adaptive h, helical climb", load_doc("route_adaptive"), "3d", zero, 300.0, "route")
    sharp = Scenario(
        "route_sharp_route", "five waypoints, turns of 90-149 deg, on the route reference",
        {"name": "route_sharp_route", "legs": [{"type": "waypoints", "waypoints": SHARP_ROUTE,
                                                 "reference": "route"}]},
        "3d", zero, 300.0, "route")
    climb = Scenario("climb_3d_route", "3D climb to (1000, 1000, 1000) on the route "
                     "reference (helical climb)", _as_route(load_doc("climb_3d")), "3d", zero,
                     300.0, "climb")
    mission = Scenario("paper_mission_route", "the paper's mission with route waypoint legs",
                       _as_route(load_doc("paper_mission")), "3d", zero, 500.0, "mission")
    return [route_adaptive, sharp, climb, mission, route_adaptive.disturbed(),
            sharp.disturbed()]


def _as_route(doc: dict) -> dict:
    """The document with every waypoint leg on the continuous route reference."""
    doc = copy.deepcopy(doc)
    for leg in doc["legs"]:
        if leg.get("type") == "waypoints":
            leg["reference"] = "route"
    doc["name"] = f"{doc.get('name', 'mission')}_route"
    return doc


def all_scenarios() -> dict[str, Scenario]:
    """The benchmark scenarios plus the route-reference ones, by name."""
    return {s.name: s for s in scenarios() + _route_scenarios()}


DEFAULT_TUNE = {"3d": ("loiter_paper", "waypoints_three", "climb_3d", "route_adaptive"),
                "planar": ("loiter_paper", "loiter_outside", "waypoints_three")}
DEFAULT_HOLDOUT = {"3d": ("paper_mission", "loiter_outside", "racetrack",
                          "route_sharp_route", "route_adaptive_wind", "climb_3d_wind"),
                   "planar": ("loiter_tight_centre", "racetrack", "figure8", "route_sharp",
                              "loiter_paper_wind")}


def select_scenarios(names: Iterable[str]) -> list[Scenario]:
    """Scenarios by name; ValueError naming the unknown ones."""
    known = all_scenarios()
    names = list(names)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown scenario(s) {unknown}; known: {sorted(known)}")
    return [known[n] for n in names]

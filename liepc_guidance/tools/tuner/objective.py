"""The tuner's objective: the metrics of one flight and the cost relative to the paper.

Definitions in :mod:`liepc_guidance.tools.tuner` (the package docstring). Capture is
:func:`liepc_guidance.core.metrics.capture_index` (the one definition of capture) and
waypoints reached :func:`liepc_guidance.core.events.waypoints_reached`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np

from liepc_guidance.core.events import leg_completed, waypoints_reached
from liepc_guidance.core.metrics import CAPTURE_THRESHOLD, capture_index
from liepc_guidance.core.mission import Mission, WaypointLeg
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.scenarios import (
    Scenario,
)
from liepc_guidance.tools.simulator import SimResult, simulate
from sim_node.plant_args import PlantChoice

METRICS = ("time", "cross_track", "effort", "activity")
FLOORS = {"time": 1.0, "cross_track": 1.0, "effort": 0.01, "activity": 0.01}


@dataclass(frozen=True)
class Settings:
    """How candidates are flown (same for every candidate of a run)."""

    model: str = "3d"
    adaptive: str = "mission"  # on | off | mission (legs decide)
    wind_estimation: bool = True
    control_rate: float = 50.0
    missed_waypoint_penalty: float = 60.0
    capture_threshold: float = CAPTURE_THRESHOLD
    plant: PlantChoice | None = None  # --plant/--aircraft (None = the kinematic plant)


def scenario_mission(scenario: Scenario, settings: Settings):
    """The scenario's mission with the adaptive flag forced when asked."""
    params = ModelParams()
    doc = copy.deepcopy(scenario.doc)
    if settings.adaptive != "mission":
        for leg in doc["legs"]:
            leg["adaptive"] = settings.adaptive == "on"
    forced = replace(scenario, doc=doc)
    return forced.mission(params), forced.plant(params)


def flight_metrics(result: SimResult, mission: Mission, t_max: float,
                   settings: Settings) -> dict:
    """The tuner's metrics of one simulated flight (definitions in the module docstring)."""
    total_time, missed = 0.0, 0
    tracked: list[np.ndarray] = []
    events = [e for _, e in result.events]
    for i, leg in enumerate(mission.legs):
        rows = np.flatnonzero(result.leg == i)
        rows = rows[np.isfinite(result.cross_track[rows])]
        if isinstance(leg, WaypointLeg):
            missed += len(leg.waypoints) - waypoints_reached(events, i)
            done = leg_completed(events, i)
            t0 = result.t[rows[0]] if len(rows) else t_max
            t1 = result.t[rows[-1]] if len(rows) and done else t_max
            total_time += t1 - t0
            tracked.append(result.cross_track[rows])
        elif len(rows):
            # rows are finite already, so capture_index sees what time_to_capture would
            k = capture_index(result.cross_track[rows], settings.capture_threshold)
            end = rows[-1] if k is None else rows[k]  # never captured: the whole leg counts
            total_time += result.t[end] - result.t[rows[0]]
            tracked.append(result.cross_track[rows if k is None else rows[k:]])
        else:
            total_time += t_max  # never started
    total_time += settings.missed_waypoint_penalty * missed
    xt = np.concatenate(tracked) if tracked else np.zeros(0)
    bank = result.bank
    rate = np.diff(bank) * settings.control_rate if len(bank) > 1 else np.zeros(1)
    return {"time": float(total_time),
            "cross_track": float(np.sqrt(np.mean(xt**2))) if len(xt) else 0.0,
            "effort": float(np.sqrt(np.mean(bank**2))),
            "activity": float(np.sqrt(np.mean(rate**2))),
            "completed": bool(result.completed), "missed_waypoints": int(missed),
            "h_min_seen": float(np.min(result.h)), "h_max_seen": float(np.max(result.h))}


def fly(config: GuidanceConfig, scenario: Scenario, settings: Settings) -> dict:
    """Fly one scenario; return its metrics (``METRICS``) plus bookkeeping."""
    mission, plant = scenario_mission(scenario, settings)
    result = simulate(mission, config, np.asarray(scenario.initial, float), scenario.t_max,
                      control_rate=settings.control_rate, plant=plant, choice=settings.plant)
    return flight_metrics(result, mission, scenario.t_max, settings)


def scenario_cost(metrics: dict, base: dict, weights: dict[str, float]) -> float:
    """Weighted ratio of a scenario's metrics to the paper's (1 = as good as the paper)."""
    total = sum(weights.values())
    cost = 0.0
    for k, w in weights.items():
        if w:
            cost += w * (metrics[k] + FLOORS[k]) / (base[k] + FLOORS[k])
    return cost / total


def mean_cost(per_scenario: list[dict], base: list[dict], weights: dict[str, float]) -> float:
    """Mean scenario cost; inf if any metric is not finite."""
    costs = [scenario_cost(m, b, weights) for m, b in zip(per_scenario, base, strict=True)]
    value = float(np.mean(costs))
    return value if math.isfinite(value) else math.inf

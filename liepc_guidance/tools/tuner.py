"""``liepc-tune``: search h, Q, R and the adaptive-step parameters over scenarios.

The paper leaves "a further study" of h, Q and R open (section V, Fig. 24/25 vary one
at a time on one loiter). This tool automates it: it flies every candidate parameter
set over a set of *tuning* scenarios in the offline simulator, scores it with a cost
the user weights, searches for the best, and then checks the winner on *held-out*
scenarios it was not tuned on.

Cost. For each scenario the metrics are

* ``time``: per leg, the time to capture a loiter (from the leg start until the
  cross-track distance to the pattern stays under ``capture_threshold``, 20 m; the
  whole leg if it never does) or the time to fly a waypoint leg (until ``t_max`` if it
  never ends), plus ``missed_waypoint_penalty`` (60 s) per waypoint not reached or
  switched;
* ``cross_track``: RMS of the cross-track distance over the waypoint legs and over the
  loiter legs after capture, m (the distance to the leg line for the paper's waypoint
  reference, to the route for ``reference: route``);
* ``effort``: RMS of the bank command, rad;
* ``activity``: RMS of the bank-command rate, rad/s (chattering);

and the scenario cost is ``sum_k w_k (m_k + f_k) / (p_k + f_k) / sum_k w_k`` where
``p_k`` is the metric of the paper's parameters on that scenario and ``f_k`` a small
floor (1 s, 1 m, 0.01 rad, 0.01 rad/s) that keeps near-zero metrics from dominating.
The candidate's cost is the mean over the scenarios: the paper's parameters score
exactly 1, lower is better.

Search. A Latin hypercube over the searched parameters (log-scaled ranges), then a
coordinate pattern search from the best point (each parameter moved up and down by a
step that halves when no move improves), until the evaluation budget is spent.
Candidates are flown in parallel (``concurrent.futures.ProcessPoolExecutor``).

Outputs (``--out DIR``, default ``runs/tune-<date>-<time>``): ``guidance_tuned.yaml``
(a ROS 2 parameters file for ``guidance_node`` in the layout of ``config/guidance.yaml``
with the tuned values), ``landscape.png`` (cost over h and c, the coefficient of the heading weight
``Q_psi = c h^2``: the paper's Fig. 24/25 study on all tuning scenarios at once),
``tune_report.json`` and ``tune_report.md`` (tuned and held-out costs and metrics of
the paper's parameters, the project defaults and the tuned set).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from liepc_guidance.core.controller import AdaptiveStep, Weights, paper_weights
from liepc_guidance.core.events import leg_completed, waypoints_reached
from liepc_guidance.core.mission import Mission, WaypointLeg
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.tools.scenarios import (
    SHARP_ROUTE,
    Scenario,
    best_config,
    load_doc,
    missions_dir,
    paper_config,
    scenarios,
)
from liepc_guidance.tools.simulator import SimResult, simulate

METRICS = ("time", "cross_track", "effort", "activity")
FLOORS = {"time": 1.0, "cross_track": 1.0, "effort": 0.01, "activity": 0.01}


# -- search space -------------------------------------------------------------------------
@dataclass(frozen=True)
class Dim:
    """One searched parameter: range (log-scaled if ``log``) and what it is."""

    name: str
    low: float
    high: float
    log: bool
    doc: str
    models: tuple[str, ...] = ("planar", "3d")

    def from_unit(self, u: float) -> float:
        """Value at position ``u`` in [0, 1] of the range."""
        u = min(max(u, 0.0), 1.0)
        if self.log:
            return float(math.exp(math.log(self.low) + u * math.log(self.high / self.low)))
        return float(self.low + u * (self.high - self.low))

    def to_unit(self, value: float) -> float:
        """Position of ``value`` in the range, clipped to [0, 1]."""
        value = min(max(value, self.low), self.high)
        if self.log:
            return math.log(value / self.low) / math.log(self.high / self.low)
        return (value - self.low) / (self.high - self.low)


DIMS: dict[str, Dim] = {d.name: d for d in (
    Dim("h", 0.1, 2.0, True, "prediction interval at the start of waypoint legs, s"),
    Dim("loiter_h", 0.2, 3.0, True, "prediction interval at the start of loiter legs, s "
        "(GuidanceConfig.loiter_h; written as loiter_h)"),
    Dim("c_psi", 0.001, 10.0, True, "heading weight coefficient c in Q_psi = c h^2"),
    Dim("c_gamma", 0.001, 10.0, True, "flight-path weight coefficient in Q_gamma = c h^2",
        ("3d",)),
    Dim("q_z", 0.01, 100.0, True, "altitude weight coefficient (Q_z = q_z / |e_z|)", ("3d",)),
    Dim("r_bank", 0.01, 100.0, True, "R entry of tan(bank)"),
    Dim("r_gamma", 0.01, 100.0, True, "R entry of the flight-path-angle rate", ("3d",)),
    Dim("alpha_initial", 1e-7, 1e-1, True, "adaptive-h step size, first switch_time s"),
    Dim("alpha_final", 1e-8, 1e-2, True, "adaptive-h step size afterwards"),
    Dim("h_min", 0.05, 1.0, True, "lower bound of the adaptive h, s"),
    Dim("h_max", 0.5, 3.0, True, "upper bound of the adaptive h, s"),
    Dim("adaptive_max_change", 1e-4, 0.05, True, "largest change of h per update, s"),
)}

ADAPTIVE_DIMS = ("alpha_initial", "alpha_final", "h_min", "h_max", "adaptive_max_change")


def default_dims(model: str, adaptive: str) -> list[str]:
    """Parameters searched when the user does not say (``--params``)."""
    names = ["h", "c_psi", "r_bank"] + (["c_gamma"] if model == "3d" else [])
    return names + (list(ADAPTIVE_DIMS) if adaptive != "off" else [])


def paper_candidate(model: str) -> dict:
    """The paper's parameters as a candidate (h = 0.5 s everywhere, eq. 30 / 51 weights)."""
    w = paper_weights(model)
    a = AdaptiveStep()
    cand = {"h": 0.5, "loiter_h": 0.5, "c_psi": w.q_coeff[-2 if model == "3d" else -1],
            "r_bank": w.r_diag[0], "alpha_initial": a.alpha_initial,
            "alpha_final": a.alpha_final, "h_min": a.h_min, "h_max": a.h_max,
            "adaptive_max_change": a.max_change}
    if model == "3d":
        cand.update(c_gamma=w.q_coeff[4], q_z=w.q_coeff[2], r_gamma=w.r_diag[1])
    return cand


def config_for(cand: dict, model: str, wind_estimation: bool) -> GuidanceConfig:
    """The guidance configuration of a candidate (everything else: project defaults)."""
    if model == "3d":
        weights = Weights(q_coeff=(1.0, 1.0, cand["q_z"], cand["c_psi"], cand["c_gamma"]),
                          q_h_power=(0.0, 0.0, 0.0, 2.0, 2.0),
                          q_error_power=(0.0, 0.0, 1.0, 0.0, 0.0),
                          r_diag=(cand["r_bank"], cand["r_gamma"]))
    else:
        weights = Weights(q_coeff=(1.0, 1.0, cand["c_psi"]), q_h_power=(0.0, 0.0, 2.0),
                          r_diag=(cand["r_bank"],))
    h_min, h_max = sorted((cand["h_min"], cand["h_max"]))
    adaptive = AdaptiveStep(enabled=bool(cand.get("adaptive", False)),
                            alpha_initial=cand["alpha_initial"],
                            alpha_final=cand["alpha_final"], h_min=h_min, h_max=h_max,
                            max_change=cand["adaptive_max_change"])
    return GuidanceConfig(model=model, law="liepc", weights=weights,
                          h=min(max(cand["h"], h_min), h_max),
                          loiter_h=min(max(cand["loiter_h"], h_min), h_max),
                          adaptive=adaptive, wind_estimation=wind_estimation,
                          # The tuner searches the law's own parameters (TUNING.md was
                          # measured so); issue 13's flyable features stay off here.
                          flyable=FlyableParams.off())


def normalise(cand: dict) -> dict:
    """The candidate as the node will fly it: h_min <= h_max and both h inside them."""
    out = dict(cand)
    out["h_min"], out["h_max"] = sorted((cand["h_min"], cand["h_max"]))
    for key in ("h", "loiter_h"):
        out[key] = min(max(cand[key], out["h_min"]), out["h_max"])
    return out


# -- scenarios ----------------------------------------------------------------------------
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


# -- evaluation ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Settings:
    """How candidates are flown (same for every candidate of a run)."""

    model: str = "3d"
    adaptive: str = "mission"  # on | off | mission (legs decide)
    wind_estimation: bool = True
    control_rate: float = 50.0
    missed_waypoint_penalty: float = 60.0
    capture_threshold: float = 20.0


def scenario_mission(scenario: Scenario, settings: Settings):
    """The scenario's mission with the adaptive flag forced when asked."""
    params = ModelParams()
    doc = copy.deepcopy(scenario.doc)
    if settings.adaptive != "mission":
        for leg in doc["legs"]:
            leg["adaptive"] = settings.adaptive == "on"
    forced = replace(scenario, doc=doc)
    return forced.mission(params), forced.plant(params)


def capture_index(signal: np.ndarray, threshold: float) -> int:
    """First index from which ``signal`` stays below ``threshold`` (len if never)."""
    above = np.flatnonzero(~(signal < threshold))
    return 0 if len(above) == 0 else int(above[-1]) + 1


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
            k = capture_index(result.cross_track[rows], settings.capture_threshold)
            end = rows[k] if k < len(rows) else rows[-1]
            total_time += result.t[end] - result.t[rows[0]]
            tracked.append(result.cross_track[rows[k:]] if k < len(rows)
                           else result.cross_track[rows])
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
                      control_rate=settings.control_rate, plant=plant)
    return flight_metrics(result, mission, scenario.t_max, settings)


def evaluate(job: tuple[dict | str, list[Scenario], Settings]) -> list[dict]:
    """Metrics of one candidate on every scenario.

    The candidate is a parameter dict, ``"paper"`` (:func:`scenarios.paper_config`) or
    ``"defaults"`` (the project defaults, :func:`scenarios.best_config`). A scenario
    whose flight raises scores infinite metrics (never a crash of the run).
    """
    cand, scens, settings = job
    if cand == "paper":
        config = paper_config(settings.model)
    elif cand == "defaults":
        config = best_config(settings.model)
    else:
        config = config_for(cand, settings.model, settings.wind_estimation)
    out = []
    for scenario in scens:
        try:
            out.append(fly(copy.deepcopy(config), scenario, settings))
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
            out.append({k: math.inf for k in METRICS}
                       | {"completed": False, "missed_waypoints": 0, "h_min_seen": math.nan,
                          "h_max_seen": math.nan, "error": str(exc)})
    return out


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


class Evaluator:
    """Flies candidates (in parallel when ``jobs > 1``) with a progress bar."""

    def __init__(self, scens: list[Scenario], settings: Settings, jobs: int,
                 progress: bool = True) -> None:
        self.scenarios = scens
        self.settings = settings
        self.jobs = max(1, jobs)
        self.progress = progress
        self._pool = ProcessPoolExecutor(self.jobs) if self.jobs > 1 else None
        self.bar = None
        self.count = 0

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the workers (cancelling what has not started) and the progress bar."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def start_bar(self, total: int, desc: str) -> None:
        """(Re)start the progress bar for ``total`` candidate evaluations."""
        if self.bar is not None:
            self.bar.close()
        self.bar = tqdm(total=total, desc=desc, unit="cand", disable=not self.progress,
                        file=sys.stderr, dynamic_ncols=True)

    def map(self, cands: list[dict | str],
            scens: list[Scenario] | None = None) -> list[list[dict]]:
        """Metrics of each candidate, in order."""
        scens = scens or self.scenarios
        jobs = [(c, scens, self.settings) for c in cands]
        results: list[list[dict] | None] = [None] * len(jobs)
        if self._pool is None:
            for i, job in enumerate(jobs):
                results[i] = evaluate(job)
                self._tick()
        else:
            futures = {self._pool.submit(evaluate, job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                self._tick()
        return results

    def _tick(self) -> None:
        self.count += 1
        if self.bar is not None:
            self.bar.update(1)


# -- search -------------------------------------------------------------------------------
@dataclass
class SearchResult:
    """Outcome of :func:`search`."""

    best: dict
    best_cost: float
    start_cost: float
    evaluations: int
    history: list[tuple[dict, float]] = field(default_factory=list)


def latin_hypercube(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points in [0, 1]^d, one per row and per stratum of every coordinate."""
    strata = np.tile(np.arange(n), (d, 1))
    perm = rng.permuted(strata, axis=1).T
    return (perm + rng.uniform(size=(n, d))) / n


def search(evaluator: Evaluator, start: dict, names: list[str], base: list[dict],  # noqa: C901
           weights: dict[str, float], samples: int = 24, budget: int = 80,
           seed: int = 0, min_step: float = 1.0 / 32.0) -> SearchResult:
    """Latin hypercube + coordinate pattern search over ``names`` from ``start``.

    ``base`` are the paper's metrics per scenario (the cost's reference). Returns the
    best candidate found within ``budget`` evaluations (the start included).
    """
    dims = [DIMS[n] for n in names]
    rng = np.random.default_rng(seed)
    history: list[tuple[dict, float]] = []

    def candidate(u: np.ndarray) -> dict:
        cand = dict(start)
        cand.update({d.name: d.from_unit(float(x)) for d, x in zip(dims, u, strict=True)})
        return normalise(cand)

    def run(points: list[np.ndarray]) -> list[float]:
        points = points[:max(0, budget - len(history))]
        cands = [candidate(u) for u in points]
        costs = [mean_cost(m, base, weights) for m in evaluator.map(cands)]
        history.extend(zip(cands, costs, strict=True))
        return costs

    x = np.array([d.to_unit(start[d.name]) for d in dims])
    evaluator.start_bar(budget, "tuning")
    start_cost = run([x])[0]
    best_u, best_cost = x, start_cost
    lhs = list(latin_hypercube(max(0, samples), len(dims), rng)) if dims else []
    for u, c in zip(lhs, run(lhs), strict=False):
        if c < best_cost:
            best_u, best_cost = u, c
    step = 0.25
    while dims and step >= min_step and len(history) < budget:
        moves = []
        for i in range(len(dims)):
            for sign in (1.0, -1.0):
                u = best_u.copy()
                u[i] = min(max(u[i] + sign * step, 0.0), 1.0)
                if not np.array_equal(u, best_u):
                    moves.append(u)
        costs = run(moves)
        if not costs:
            break
        j = int(np.argmin(costs))
        if costs[j] < best_cost:
            best_u, best_cost = moves[j], costs[j]
        else:
            step /= 2.0
    best = min(history, key=lambda item: item[1])
    return SearchResult(best=best[0], best_cost=best[1], start_cost=start_cost,
                        evaluations=len(history), history=history)


# -- landscape ----------------------------------------------------------------------------
def landscape(evaluator: Evaluator, best: dict, base: list[dict], weights: dict[str, float],
              h_values: np.ndarray, c_values: np.ndarray) -> np.ndarray:
    """Cost over a grid of h (rows) and c = c_psi (columns), the rest at ``best``."""
    cands = []
    for h in h_values:
        for c in c_values:
            cand = dict(best, h=float(h), loiter_h=float(h), c_psi=float(c))
            cand["h_min"] = min(cand["h_min"], float(h))
            cand["h_max"] = max(cand["h_max"], float(h))
            cands.append(cand)
    evaluator.start_bar(len(cands), "landscape")
    costs = [mean_cost(m, base, weights) for m in evaluator.map(cands)]
    return np.array(costs).reshape(len(h_values), len(c_values))


def _log_edges(values: np.ndarray) -> np.ndarray:
    """Cell edges of geometrically spaced grid values (geometric midpoints)."""
    v = np.asarray(values, dtype=float)
    mid = np.sqrt(v[:-1] * v[1:])
    return np.concatenate(([v[0] ** 2 / mid[0]], mid, [v[-1] ** 2 / mid[-1]]))


def plot_landscape(path: Path, h_values: np.ndarray, c_values: np.ndarray, grid: np.ndarray,
                   best: dict, paper: dict, title: str) -> None:
    """Write the cost landscape as a PNG (log colour scale; best and paper marked)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    finite = grid[np.isfinite(grid)]
    shown = np.where(np.isfinite(grid), grid, np.nan)
    fig, ax = plt.subplots(figsize=(7.5, 5.5), layout="constrained")
    norm = LogNorm(vmin=max(finite.min(), 1e-3), vmax=max(finite.max(), finite.min() * 1.01)) \
        if len(finite) else None
    mesh = ax.pcolormesh(_log_edges(c_values), _log_edges(h_values), shown, shading="flat",
                         cmap="viridis_r", norm=norm)
    fig.colorbar(mesh, ax=ax, label="cost (paper's parameters = 1)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("c  (heading weight Q_psi = c h^2)")
    ax.set_ylabel("h  (prediction interval, s)")
    ax.plot(paper["c_psi"], paper["h"], "s", color="red", ms=9, label="paper")
    ax.plot(best["c_psi"], best["h"], "*", color="white", mec="black", ms=15, label="tuned")
    for i, h in enumerate(h_values):
        for j, c in enumerate(c_values):
            if np.isfinite(grid[i, j]):
                ax.text(c, h, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color="black")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- output -------------------------------------------------------------------------------
def node_parameters(cand: dict, model: str, adaptive: bool, wind_estimation: bool,
                    include_loiter_h: bool) -> dict:
    """``guidance_node`` parameters (names of config/guidance.yaml) of a candidate."""
    cfg = config_for(cand, model, wind_estimation)
    w = cfg.weights
    params = {
        "model": model, "controller": "liepc", "h": round(cfg.h, 6), "adaptive": adaptive,
        "alpha_initial": float(f"{cfg.adaptive.alpha_initial:.6g}"),
        "alpha_final": float(f"{cfg.adaptive.alpha_final:.6g}"),
        "h_min": round(cfg.adaptive.h_min, 6), "h_max": round(cfg.adaptive.h_max, 6),
        "adaptive_max_change": float(f"{cfg.adaptive.max_change:.6g}"),
        "q_coeff": [float(f"{v:.6g}") for v in w.q_coeff],
        "q_h_power": [float(v) for v in w.q_h_power],
        "q_error_power": [float(v) for v in w.q_error_power],
        "r_diag": [float(f"{v:.6g}") for v in w.r_diag],
        "wind_estimation": wind_estimation,
    }
    if include_loiter_h:
        params["loiter_h"] = round(cfg.loiter_h, 6)
    return params


def write_params_file(path: Path, params: dict, header: str,
                      template: Path | None = None) -> None:
    """Write a ROS 2 parameters file: ``template``'s parameters updated with ``params``."""
    base: dict = {}
    if template is not None and template.is_file():
        doc = yaml.safe_load(template.read_text(encoding="utf-8")) or {}
        base = dict(next(iter(doc.values()), {}).get("ros__parameters", {}))
    base.update(params)
    text = yaml.safe_dump({"/**": {"ros__parameters": base}}, sort_keys=False,
                          default_flow_style=None)
    comment = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    path.write_text(comment + text, encoding="utf-8")


def _table(rows: list[tuple[str, list[dict], list[dict]]], scens: list[Scenario],
           weights: dict[str, float]) -> list[str]:
    lines = ["| scenario | " + " | ".join(name for name, _, _ in rows) + " |",
             "|---|" + "---|" * len(rows)]
    for i, s in enumerate(scens):
        cells = []
        for _, metrics, base in rows:
            m = metrics[i]
            cells.append(f"{scenario_cost(m, base[i], weights):.3f} (T {m['time']:.1f} s, "
                         f"XT {m['cross_track']:.1f} m)")
        lines.append(f"| {s.name} | " + " | ".join(cells) + " |")
    means = [mean_cost(metrics, base, weights) for _, metrics, base in rows]
    lines.append("| **mean cost** | " + " | ".join(f"**{c:.3f}**" for c in means) + " |")
    return lines


# -- evaluating a parameters file ---------------------------------------------------------
STANDARD_POWERS = {"3d": ((0.0, 0.0, 0.0, 2.0, 2.0), (0.0, 0.0, 1.0, 0.0, 0.0)),
                   "planar": ((0.0, 0.0, 2.0), (0.0, 0.0, 0.0))}


def candidate_from_params(params: dict, model: str) -> dict:
    """A candidate from ``guidance_node`` parameters (a params file's ros__parameters).

    Missing values are the paper's. Raises ValueError when the weights are not of the
    form the tuner searches (Q_xy = 1 and the paper's powers of h and |e|).
    """
    cand = paper_candidate(model)
    for key in ("h", "alpha_initial", "alpha_final", "h_min", "h_max",
                "adaptive_max_change", "loiter_h"):
        if params.get(key) is not None:
            cand[key] = float(params[key])
    if "loiter_h" not in params:
        cand["loiter_h"] = GuidanceConfig().loiter_h or cand["h"]
    cand["adaptive"] = bool(params.get("adaptive", False))
    q, r = params.get("q_coeff"), params.get("r_diag")
    if q:
        n, m = (5, 2) if model == "3d" else (3, 1)
        powers, errors = STANDARD_POWERS[model]
        given_p = tuple(float(v) for v in params.get("q_h_power") or powers)
        given_e = tuple(float(v) for v in params.get("q_error_power") or (0.0,) * n)
        if len(q) != n or len(r or [1.0] * m) != m:
            raise ValueError(f"q_coeff/r_diag sizes do not match the {model} model")
        if tuple(q[:2]) != (1.0, 1.0) or given_p != powers or given_e != errors:
            raise ValueError("weights must have Q_x = Q_y = 1 and the paper's powers of h "
                             f"and |e| ({powers}, {errors}) to be evaluated")
        cand["c_psi"] = float(q[3] if model == "3d" else q[2])
        if model == "3d":
            cand["q_z"], cand["c_gamma"] = float(q[2]), float(q[4])
        r = [float(v) for v in (r or [1.0] * m)]
        cand["r_bank"] = r[0]
        if model == "3d":
            cand["r_gamma"] = r[1]
    return cand


def read_params_file(path: str) -> dict:
    """The ``ros__parameters`` of the first node entry of a ROS 2 parameters file."""
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f"cannot read parameters file {path!r}: {exc}") from None
    try:
        return dict(next(iter(doc.values()))["ros__parameters"])
    except (AttributeError, StopIteration, KeyError, TypeError, ValueError):
        raise UsageError(f"{path!r} is not a ROS 2 parameters file "
                         "(<node>: ros__parameters: ...)") from None


def evaluate_file(args: argparse.Namespace, log: Callable[[str], None] = print) -> dict:
    """``--evaluate FILE``: metrics of a params file on the chosen scenarios."""
    params = read_params_file(args.evaluate)
    model = params.get("model", args.model)
    if model not in ("3d", "planar"):
        raise UsageError(f"{args.evaluate!r}: model must be 3d or planar, got {model!r}")
    cand = candidate_from_params(params, model)
    scens = select_scenarios(_names(args.scenarios, DEFAULT_TUNE[model]
                                    + DEFAULT_HOLDOUT[model]))
    settings = Settings(model=model, adaptive=args.adaptive,
                        wind_estimation=bool(params.get("wind_estimation", False)),
                        control_rate=args.control_rate)
    _, weights, _ = _check(args)
    with Evaluator(scens, settings, args.jobs, progress=not args.no_progress) as ev:
        ev.start_bar(2 * len(scens), "evaluating")
        per = [ev.map([c], [s])[0][0] for s in scens for c in ("paper", cand)]
    base, mine = per[0::2], per[1::2]
    rows = [{"scenario": s.name, **{k: m[k] for k in METRICS}, "missed": m["missed_waypoints"],
             "h_range": (m["h_min_seen"], m["h_max_seen"]),
             "cost": scenario_cost(m, b, weights)}
            for s, m, b in zip(scens, mine, base, strict=True)]
    log(f"{'scenario':24s} {'cost':>6s} {'time s':>8s} {'XT m':>8s} {'bank':>6s} "
        f"{'rate':>6s} missed  h range s")
    for r in rows:
        log(f"{r['scenario']:24s} {r['cost']:6.3f} {r['time']:8.1f} {r['cross_track']:8.2f} "
            f"{r['effort']:6.3f} {r['activity']:6.3f} {r['missed']:6d}  "
            f"{r['h_range'][0]:.2f}-{r['h_range'][1]:.2f}")
    log(f"{'mean cost':24s} {mean_cost(mine, base, weights):6.3f}  (paper's parameters = 1)")
    return {"parameters": params, "rows": rows}


# -- command line -------------------------------------------------------------------------
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(
        prog="liepc-tune", description="Tune h, Q, R and the adaptive-step parameters of "
        "the Lie predictive guidance over simulated scenarios.")
    p.add_argument("--model", choices=("3d", "planar"), default="3d",
                   help="model to tune (every scenario is flown with it; default 3d)")
    p.add_argument("--scenarios", help="comma-separated tuning scenarios (default: "
                   + "; ".join(f"{m}: {','.join(v)}" for m, v in DEFAULT_TUNE.items()) + ")")
    p.add_argument("--holdout", help="comma-separated held-out scenarios, or 'none' "
                   "(default: " + "; ".join(f"{m}: {','.join(v)}"
                                            for m, v in DEFAULT_HOLDOUT.items()) + ")")
    p.add_argument("--params", help="comma-separated parameters to search (default: h, "
                   "c_psi, r_bank, c_gamma (3d), plus the adaptive-step ones unless "
                   f"--adaptive off); known: {', '.join(DIMS)}")
    p.add_argument("--adaptive", choices=("mission", "on", "off"), default="mission",
                   help="adaptive h: as each leg says (default), forced on, forced off")
    p.add_argument("--no-wind-estimation", action="store_true",
                   help="fly the candidates without the wind estimate")
    p.add_argument("--w-time", type=float, default=1.0, help="weight of capture/leg time")
    p.add_argument("--w-cross-track", type=float, default=1.0,
                   help="weight of the cross-track RMS")
    p.add_argument("--w-effort", type=float, default=0.0, help="weight of the RMS bank")
    p.add_argument("--w-activity", type=float, default=0.25,
                   help="weight of the RMS bank rate")
    p.add_argument("--samples", type=int, default=24, help="Latin hypercube samples")
    p.add_argument("--budget", type=int, default=80, help="candidate evaluations in all")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="parallel worker processes (default: all cores)")
    p.add_argument("--control-rate", type=float, default=50.0, help="Hz (default 50)")
    p.add_argument("--start", default="paper",
                   help="starting point of the search: paper (default), defaults, or a "
                   "guidance params file (e.g. an earlier guidance_tuned.yaml)")
    p.add_argument("--landscape", default="7x6",
                   help="h x c grid of the cost landscape, e.g. 7x6, or 'none'")
    p.add_argument("--out", default=None,
                   help="output folder (default runs/tune-<date>-<time>, git-ignored)")
    p.add_argument("--template", default=None,
                   help="params file to update (default: config/guidance.yaml if found)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--list", action="store_true", help="list scenarios and parameters")
    p.add_argument("--evaluate", metavar="PARAMS_FILE",
                   help="no search: print the metrics of a guidance params file on "
                   "--scenarios (default: the tuning and held-out sets)")
    return p.parse_args(argv)


class UsageError(ValueError):
    """A command-line value is wrong (message for the user, exit code 2)."""


def _names(text: str | None, default: Iterable[str]) -> list[str]:
    if text is None:
        return list(default)
    return [n.strip() for n in text.split(",") if n.strip()]


def _check(args: argparse.Namespace) -> tuple[list[str], dict[str, float], tuple[int, int]]:
    names = _names(args.params, default_dims(args.model, args.adaptive))
    unknown = [n for n in names if n not in DIMS]
    if unknown:
        raise UsageError(f"unknown parameter(s) {unknown}; known: {list(DIMS)}")
    wrong_model = [n for n in names if args.model not in DIMS[n].models]
    if wrong_model:
        raise UsageError(f"parameter(s) {wrong_model} do not exist in the {args.model} model")
    weights = {"time": args.w_time, "cross_track": args.w_cross_track,
               "effort": args.w_effort, "activity": args.w_activity}
    if any(not math.isfinite(w) or w < 0 for w in weights.values()) or not any(
            weights.values()):
        raise UsageError("cost weights must be finite, >= 0, and not all zero")
    if args.samples < 0 or args.budget < 1 or args.jobs < 1:
        raise UsageError("--samples must be >= 0, --budget and --jobs >= 1")
    if not args.control_rate > 0:
        raise UsageError("--control-rate must be positive")
    grid = (0, 0)
    if args.landscape != "none":
        try:
            rows, cols = (int(v) for v in args.landscape.lower().split("x"))
        except ValueError:
            raise UsageError(f"--landscape must look like 7x6 or be 'none', "
                             f"got {args.landscape!r}") from None
        if rows < 2 or cols < 2:
            raise UsageError("--landscape needs at least 2x2")
        grid = (rows, cols)
    return names, weights, grid


def _list() -> None:
    print("scenarios:")
    for s in all_scenarios().values():
        print(f"  {s.name:24s} {s.description}")
    print("parameters:")
    for d in DIMS.values():
        models = "" if len(d.models) == 2 else f" [{', '.join(d.models)} only]"
        print(f"  {d.name:20s} {d.low:g} .. {d.high:g}{' (log)' if d.log else ''}  "
              f"{d.doc}{models}")


def run(args: argparse.Namespace, log: Callable[[str], None] = print) -> dict:
    """Run a tuning session as the CLI does; return the report dict."""
    names, weights, grid = _check(args)
    tune = select_scenarios(_names(args.scenarios, DEFAULT_TUNE[args.model]))
    holdout_names = ([] if args.holdout == "none"
                     else _names(args.holdout, DEFAULT_HOLDOUT[args.model]))
    holdout = select_scenarios(holdout_names)
    if not tune:
        raise UsageError("no tuning scenarios given")
    out = Path(args.out or time.strftime("runs/tune-%Y%m%d-%H%M%S"))
    out.mkdir(parents=True, exist_ok=True)
    settings = Settings(model=args.model, adaptive=args.adaptive,
                        wind_estimation=not args.no_wind_estimation,
                        control_rate=args.control_rate)
    paper = paper_candidate(args.model)
    defaults_cfg = best_config(args.model)
    start = dict(paper)
    if args.start == "defaults":
        start = dict(paper, h=defaults_cfg.h, loiter_h=defaults_cfg.loiter_h or defaults_cfg.h)
    elif args.start != "paper":
        params = read_params_file(args.start)
        if params.get("model", args.model) != args.model:
            raise UsageError(f"--start {args.start!r} is for model {params['model']!r}, "
                             f"tuning {args.model!r}")
        start = candidate_from_params(params, args.model)
    with Evaluator(tune, settings, args.jobs, progress=not args.no_progress) as ev:
        ev.start_bar(2, "references")
        base_tune, defaults_tune = ev.map(["paper", "defaults"])
        result = search(ev, start, names, base_tune, weights, args.samples, args.budget,
                        args.seed)
        best = result.best
        ev.start_bar(4, "tuned + held-out")
        tuned_tune = ev.map([best])[0]
        base_hold, defaults_hold, hold_best = (ev.map(["paper", "defaults", best], holdout)
                                               if holdout else ([], [], []))
        grid_costs = None
        if grid != (0, 0):
            grid_costs = landscape(ev, best, base_tune, weights, *_grid_axes(grid))
    params = node_parameters(best, args.model, args.adaptive == "on", settings.wind_estimation,
                             "loiter_h" in names)
    report = {
        "model": args.model, "weights": weights, "searched": names,
        "adaptive": args.adaptive, "wind_estimation": settings.wind_estimation,
        "evaluations": result.evaluations, "start": args.start,
        "start_cost": result.start_cost,
        "tuned": {"cost": mean_cost(tuned_tune, base_tune, weights),
                  "defaults_cost": mean_cost(defaults_tune, base_tune, weights),
                  "scenarios": [s.name for s in tune], "paper": base_tune,
                  "defaults": defaults_tune, "best": tuned_tune},
        "holdout": {"cost": mean_cost(hold_best, base_hold, weights) if holdout else None,
                    "defaults_cost": (mean_cost(defaults_hold, base_hold, weights)
                                      if holdout else None),
                    "scenarios": [s.name for s in holdout], "paper": base_hold,
                    "defaults": defaults_hold, "best": hold_best},
        "best": best, "node_parameters": params,
    }
    _write_outputs(out, report, tune, holdout, weights, args, grid_costs, grid, paper, best)
    log(f"tuned on {', '.join(s.name for s in tune)}: cost {report['tuned']['cost']:.3f} "
        f"(paper 1.000, project defaults {report['tuned']['defaults_cost']:.3f}, start "
        f"{result.start_cost:.3f}) after {result.evaluations} evaluations")
    if holdout:
        log(f"held out {', '.join(s.name for s in holdout)}: cost "
            f"{report['holdout']['cost']:.3f} (paper 1.000, project defaults "
            f"{report['holdout']['defaults_cost']:.3f})")
    log(f"wrote {out / 'guidance_tuned.yaml'}, {out / 'tune_report.md'}"
        + (f", {out / 'landscape.png'}" if grid_costs is not None else ""))
    return report


def _grid_axes(grid: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """h values (the paper's Fig. 24 range, a bit wider) and c values of the landscape."""
    return np.geomspace(0.1, 1.6, grid[0]), np.geomspace(0.01, 10.0, grid[1])


def _write_outputs(out: Path, report: dict, tune: list[Scenario], holdout: list[Scenario],
                   weights: dict[str, float], args: argparse.Namespace,
                   grid_costs: np.ndarray | None, grid: tuple[int, int], paper: dict,
                   best: dict) -> None:
    header = (f"guidance_node parameters tuned by liepc-tune ({args.model} model)\n"
              f"  guidance_node --ros-args --params-file {out / 'guidance_tuned.yaml'}\n"
              f"tuned on: {', '.join(s.name for s in tune)}; cost "
              f"{report['tuned']['cost']:.3f} (paper's parameters = 1)\n"
              + (f"held out: {', '.join(s.name for s in holdout)}; cost "
                 f"{report['holdout']['cost']:.3f}\n" if holdout else "")
              + f"cost weights: {weights}; adaptive: {args.adaptive}\n")
    template = Path(args.template) if args.template else missions_dir().parent / "guidance.yaml"
    write_params_file(out / "guidance_tuned.yaml", report["node_parameters"], header,
                      template)
    (out / "tune_report.json").write_text(json.dumps(report, indent=2, default=_json),
                                          encoding="utf-8")
    lines = [f"# liepc-tune report ({args.model} model)", "",
             f"Searched: {', '.join(report['searched'])}; {report['evaluations']} "
             f"evaluations; cost weights {weights}; adaptive: {args.adaptive}.", "",
             "Cost per scenario (paper's parameters = 1; lower is better), with the leg "
             "time T and the cross-track RMS XT.", "", "## Tuning scenarios", ""]
    t = report["tuned"]
    lines += _table([("paper", t["paper"], t["paper"]), ("defaults", t["defaults"], t["paper"]),
                     ("tuned", t["best"], t["paper"])], tune, weights)
    if holdout:
        h = report["holdout"]
        lines += ["", "## Held-out scenarios", ""]
        lines += _table([("paper", h["paper"], h["paper"]),
                         ("defaults", h["defaults"], h["paper"]),
                         ("tuned", h["best"], h["paper"])], holdout, weights)
    lines += ["", "## Tuned parameters", "", "```yaml",
              yaml.safe_dump(report["node_parameters"], sort_keys=False).rstrip(), "```", ""]
    (out / "tune_report.md").write_text("\n".join(lines), encoding="utf-8")
    if grid_costs is not None:
        h_values, c_values = _grid_axes(grid)
        plot_landscape(out / "landscape.png", h_values, c_values, grid_costs, best, paper,
                       f"cost over h and c on {len(tune)} tuning scenarios ({args.model})")


def _json(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if hasattr(obj, "__dataclass_fields__"):
        return asdict(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-tune``."""
    args = parse_args(argv)
    if args.list:
        _list()
        return 0
    try:
        if args.evaluate:
            evaluate_file(args)
        else:
            run(args)
    except UsageError as exc:
        print(f"liepc-tune: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"liepc-tune: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"liepc-tune: error: cannot write results: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("liepc-tune: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Reproduce the paper's scenarios and its h and Q studies (``liepc-reproduce``).

Runs METHOD.md section 8 with the paper's parameters in the offline simulator, writes
one PNG per paper figure, and ``results.json`` / ``results.md`` with the metrics of
every run. All runs start from the paper's state [x, y, z, psi, gamma] = 0 at 50 Hz.

Paper parameters used (METHOD.md section 7): planar Q = diag(1, 1, 0.01 h^2), R = 1,
h = 0.5 s; 3D Q1 = diag(1, 1, 1/(|e_z| + 1e-6)), Q2 = diag(h^2, h^2), R = I; loiters
with the paper's fixed entry phase and time-parameterised reference; the adaptive
controller (controller I) with alpha = 0.01 for 20 s then 1e-4.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from liepc_guidance.core.controller import AdaptiveStep, Weights
from liepc_guidance.core.metrics import CAPTURE_THRESHOLD, capture_index
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.simulator import SimResult, simulate
from sim_node.plant_args import PlantChoice, add_plant_arguments, plant_from_args

CONTROL_RATE = 50.0

PAPER_LOITER = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                "direction": "ccw", "entry": "paper", "phase": "time"}
CLIMB_WAYPOINTS = [[1000, 0, 0], [1000, 1000, 1000]]
ROUTE_WAYPOINTS = [[500, 1000, 0], [2500, 1000, 0], [3000, -1500, 0]]


@dataclass
class Run:
    """One simulated run of the reproduction."""

    key: str
    title: str
    result: SimResult
    params: dict


def paper_config(model: str, h: float, adaptive: bool = False,
                 weights: Weights | None = None) -> GuidanceConfig:
    """The paper's controller for ``model`` (``scenarios.paper_config``) at interval ``h``."""
    base = scenarios.paper_config(model)
    return replace(base, h=h, weights=weights or base.weights,
                   adaptive=AdaptiveStep(enabled=adaptive))


def _fly(legs: list[dict], config: GuidanceConfig, t_max: float,
         choice: PlantChoice | None) -> SimResult:
    mission = parse_mission({"legs": legs}, config.params.min_turn_radius)
    return simulate(mission, config, np.zeros(5), t_max, CONTROL_RATE, choice=choice)


def loiter_runs(duration: float, choice: PlantChoice | None = None) -> list[Run]:
    """Scenario 1: planar circular loiter, constant h (controller II) vs adaptive (I)."""
    leg = {**PAPER_LOITER, "altitude": 0, "duration": duration}
    return [Run(f"loiter_{name}", f"Planar loiter, {label}",
                _fly([{**leg, "adaptive": adaptive}], paper_config("planar", 0.5, adaptive),
                     duration, choice),
                {"h0": 0.5, "adaptive": adaptive})
            for name, label, adaptive in (("constant_h", "constant h = 0.5 s (controller II)",
                                           False),
                                          ("adaptive_h", "adaptive h (controller I)", True))]


def waypoint_runs(choice: PlantChoice | None = None) -> list[Run]:
    """Scenarios 2-4: single waypoint for several h, the route, the 3D climb."""
    runs = [Run(f"waypoint_h{h:g}", f"Single waypoint (500, 1000), h = {h:g} s",
                _fly([{"type": "waypoints", "waypoints": [[500, 1000, 0]]}],
                     paper_config("planar", h), 120, choice), {"h": h})
            for h in (0.1, 0.5, 1.0)]
    for switching, label in (("acceptance", "fixed 50 m range"),
                             ("variable_range", "variable range")):
        runs.append(Run(f"route_{switching}", f"Three-waypoint route, {label}",
                        _fly([{"type": "waypoints", "waypoints": ROUTE_WAYPOINTS,
                               "switching": switching}], paper_config("planar", 0.5), 300,
                             choice),
                        {"h": 0.5, "switching": switching}))
    runs.append(Run("climb_3d", "3D climb to (1000, 1000, 1000)",
                    _fly([{"type": "waypoints", "waypoints": CLIMB_WAYPOINTS}],
                         paper_config("3d", 0.5), 600, choice), {"h": 0.5}))
    return runs


def mission_run(loiter_duration: float, choice: PlantChoice | None = None) -> Run:
    """Scenario 5: climb -> circular loiter at 1000 m -> approach to the origin."""
    legs = [{"type": "waypoints", "waypoints": CLIMB_WAYPOINTS},
            {**PAPER_LOITER, "altitude": 1000, "duration": loiter_duration},
            {"type": "waypoints", "waypoints": [[0, 0, 0]]}]
    return Run("mission", "Mission: climb, loiter, approach",
               _fly(legs, paper_config("3d", 0.5), 1200, choice), {"h": 0.5})


def h_study(duration: float, values: tuple[float, ...],
            choice: PlantChoice | None = None) -> list[Run]:
    """Section V, Fig. 24: the planar loiter for several h (Q = diag(1, 1, 0.01 h^2))."""
    leg = {**PAPER_LOITER, "altitude": 0, "duration": duration}
    return [Run(f"h_study_{h:g}", f"h = {h:g} s",
                _fly([leg], paper_config("planar", h), duration, choice), {"h": h})
            for h in values]


def c_study(duration: float, values: tuple[float, ...],
            choice: PlantChoice | None = None) -> list[Run]:
    """Section V, Fig. 25: Q = diag(1, 1, c h^2) for several c at h = 0.5 s."""
    leg = {**PAPER_LOITER, "altitude": 0, "duration": duration}
    runs = []
    for c in values:
        w = Weights(q_coeff=(1.0, 1.0, c), q_h_power=(0.0, 0.0, 2.0), r_diag=(1.0,))
        runs.append(Run(f"c_study_{c:g}", f"c = {c:g}",
                        _fly([leg], paper_config("planar", 0.5, weights=w), duration, choice),
                        {"h": 0.5, "c": c}))
    return runs


def _capture_time(t: np.ndarray, err: np.ndarray) -> float:
    """Time after which ``err`` stays below the capture threshold (NaN if never).

    Capture as :func:`liepc_guidance.core.metrics.capture_index` defines it, holds (NaN)
    ignored; an absolute time (not from the first sample), as the paper's figures read.
    """
    ok = np.isfinite(err)
    t, err = t[ok], err[ok]
    k = capture_index(err, CAPTURE_THRESHOLD) if len(err) else None
    return math.nan if k is None else float(t[k])


def run_metrics(result: SimResult) -> dict:
    """Metrics the paper talks about, for one run (SI units, angles in degrees)."""
    t, ct, pe = result.t, result.cross_track, result.point_error
    tracking = np.isfinite(ct)
    t_cap = _capture_time(t, ct)
    after = tracking & (t >= t_cap) if math.isfinite(t_cap) else np.zeros_like(tracking)
    at_120 = np.flatnonzero(tracking & (t <= 120.0))
    dt = np.diff(result.t, prepend=result.t[0])
    return {
        "capture_time_s": t_cap,
        "point_capture_time_s": _capture_time(t, pe),
        "point_error_at_120s_m": float(pe[at_120[-1]]) if len(at_120) else math.nan,
        "cross_track_at_120s_m": float(ct[at_120[-1]]) if len(at_120) else math.nan,
        "cross_track_rms_after_capture_m": float(np.sqrt(np.mean(ct[after] ** 2)))
        if np.any(after) else math.nan,
        "waypoints_reached": result.waypoints_reached(),
        "completed": bool(result.completed),
        "finish_time_s": result.finish_time(),
        "max_bank_deg": float(np.degrees(np.max(np.abs(result.bank)))),
        "max_gamma_deg": float(np.degrees(np.max(np.abs(result.state[:, 4])))),
        "max_gamma_rate_deg_s": float(np.degrees(np.max(np.abs(result.gamma_rate)))),
        "final_h_s": float(result.h[-1]),
        "duration_s": float(np.sum(dt)),
    }


def _figures(runs: dict[str, Run], studies: dict[str, list[Run]], out: Path) -> list[str]:
    """Write one PNG per paper figure; return the file names."""
    from liepc_guidance.tools import reproduce_plots  # matplotlib only when plotting

    return reproduce_plots.write_all(runs, studies, out)


def _markdown(metrics: dict[str, dict], titles: dict[str, str]) -> str:
    cols = [("capture_time_s", "capture (s)"), ("point_error_at_120s_m", "point err @120 s (m)"),
            ("cross_track_at_120s_m", "XT @120 s (m)"),
            ("cross_track_rms_after_capture_m", "XT RMS after capture (m)"),
            ("waypoints_reached", "waypoints"), ("finish_time_s", "finish (s)"),
            ("max_bank_deg", "max |phi| (deg)"), ("max_gamma_deg", "max |gamma| (deg)"),
            ("max_gamma_rate_deg_s", "max |u2| (deg/s)")]
    lines = ["# Paper reproduction", "",
             "Capture: the time after which the cross-track error stays below 20 m. "
             "Point error: distance to the reference point (loiters) or to the active "
             "waypoint.", "",
             "| run | " + " | ".join(c[1] for c in cols) + " |",
             "|---|" + "---|" * len(cols)]
    for key, m in metrics.items():
        cells = [f"{m[c]:.2f}" if isinstance(m[c], float) else str(m[c]) for c, _ in cols]
        lines.append(f"| {titles[key]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-reproduce``."""
    parser = argparse.ArgumentParser(prog="liepc-reproduce", description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--loiter-duration", type=float, default=120.0,
                        help="loiter duration of scenarios 1 and 5 and the studies, s")
    parser.add_argument("--no-plots", action="store_true", help="metrics only")
    add_plant_arguments(parser)
    args = parser.parse_args(argv)
    try:
        choice = plant_from_args(args)
    except ValueError as exc:
        parser.error(str(exc))
    if not args.loiter_duration > 0:
        parser.error("--loiter-duration must be positive")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"liepc-reproduce: cannot create {args.out}: {exc.strerror}", file=sys.stderr)
        return 1
    print("==> flying the paper's scenarios", flush=True)
    scenario_runs = [*loiter_runs(args.loiter_duration, choice), *waypoint_runs(choice),
                     mission_run(args.loiter_duration, choice)]
    print("==> h study (Fig. 24) and Q study (Fig. 25)", flush=True)
    studies = {"h": h_study(args.loiter_duration, (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3), choice),
               "c": c_study(args.loiter_duration,
                            (0.01, 0.012, 0.014, 0.016, 0.018, 0.02, 0.022, 0.024), choice)}
    runs = {r.key: r for r in scenario_runs}
    every = [*scenario_runs, *studies["h"], *studies["c"]]
    metrics = {r.key: {**run_metrics(r.result), "params": r.params} for r in every}
    titles = {r.key: r.title for r in every}
    (args.out / "results.json").write_text(json.dumps(metrics, indent=2, allow_nan=True))
    (args.out / "results.md").write_text(_markdown(metrics, titles))
    if not args.no_plots:
        print("==> writing figures", flush=True)
        names = _figures(runs, studies, args.out)
        print(f"    {len(names)} PNG files")
    print(f"==> results in {args.out}/results.md and results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())

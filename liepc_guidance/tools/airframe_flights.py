"""What the guidance does on each airframe: the same missions on the kinematic and JSBSim plants.

    python -m liepc_guidance.tools.airframe_flights [--aircraft c172x f16] [--json FILE]

For each airframe it flies ``config/missions/<airframe>_loiter.yaml`` and
``<airframe>_route.yaml`` offline (the guidance at 50 Hz with the default configuration
plus the airframe's V, bounds and bank lag) on two plants: the kinematic plant with the
airframe's V and bounds (bank applied at once), and the JSBSim plant (psi and gamma from
the velocity, as the guidance node takes them). It prints one markdown table per mission
kind with the plants as columns (docs/BENCHMARKS.md, "Airframes"), and the speed of each
offline run (simulated seconds per wall second, and per CPU second of the process, which
a busy machine does not change). Exit 2 on a bad airframe or mission.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from liepc_guidance.core.airframe import Airframe, AirframeError
from liepc_guidance.core.metrics import Bounds, compute_metrics
from liepc_guidance.core.mission import MissionError, load_mission_file
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.share import airframe, config_dir
from liepc_guidance.tools.simulator import simulate
from sim_node.jsbsim_plant import JSBSimParams, PlantError
from sim_node.plant import PlantParams

T_MAX = 600.0
"""Longest flight, s."""


def _plant(frame: Airframe, kind: str):
    if kind == "jsbsim":
        return JSBSimParams(airframe=frame)
    return PlantParams(speed=frame.cruise_speed, bank_max=frame.bank_max,
                       gamma_max=frame.gamma_max, gamma_rate_max=frame.gamma_rate_max)


def fly(frame: Airframe, mission_kind: str, plant: str) -> dict:
    """Metrics of one offline flight (distances m, angles deg, times s)."""
    config = frame.configure(GuidanceConfig())
    path = config_dir() / "missions" / f"{frame.name}_{mission_kind}.yaml"
    mission = load_mission_file(str(path), config.params.min_turn_radius)
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(mission, config, np.zeros(5), T_MAX, plant=_plant(frame, plant),
                   angles_from_velocity=plant == "jsbsim")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    metrics = compute_metrics(res, mission, Bounds.from_params(config.params))
    leg = metrics.legs[0]
    half = res.t >= res.t[-1] / 2
    bank = np.abs(res.bank)
    out = {
        "completed": res.completed, "finish_s": metrics.finish_time,
        "waypoints_reached": metrics.waypoints_reached,
        "capture_s": leg.time_to_capture, "xt_rms_after_capture_m": leg.cross_track_rms,
        "xt_max_leg_m": leg.cross_track_max_leg,
        "xt_rms_2nd_half_m": float(np.sqrt(np.nanmean(res.cross_track[half] ** 2))),
        "altitude_error_max_2nd_half_m": float(np.nanmax(np.abs(res.state[half, 2]
                                                                - res.reference[half, 2]))),
        "bank_at_limit_pct": float(100 * np.mean(bank >= config.params.bank_max - 1e-6)),
        "bank_rms_deg": float(np.degrees(np.sqrt(np.mean(res.bank ** 2)))),
        "gamma_rate_at_limit_pct": float(100 * np.mean(np.abs(res.gamma_rate)
                                                       >= config.params.gamma_rate_max - 1e-9)),
        "gamma_max_deg": float(np.degrees(np.max(np.abs(res.state[:, 4])))),
        "sim_s": float(res.t[-1]), "wall_s": wall, "speed_x": float(res.t[-1] / wall),
        "speed_cpu_x": float(res.t[-1] / cpu),
    }
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in out.items()}


ROWS = {
    "loiter": ("capture_s", "xt_rms_after_capture_m", "xt_rms_2nd_half_m",
               "altitude_error_max_2nd_half_m", "bank_at_limit_pct", "bank_rms_deg",
               "gamma_rate_at_limit_pct", "gamma_max_deg", "speed_x", "speed_cpu_x"),
    "route": ("completed", "waypoints_reached", "finish_s", "xt_max_leg_m",
              "xt_rms_2nd_half_m", "bank_at_limit_pct", "bank_rms_deg",
              "gamma_rate_at_limit_pct", "gamma_max_deg", "speed_x", "speed_cpu_x"),
}


def _cell(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def markdown(results: dict) -> str:
    """Tables with the (airframe, plant) runs as columns."""
    out = []
    for kind, rows in ROWS.items():
        cols = [c for c in results if c[1] == kind]
        out.append(f"{kind} (config/missions/<airframe>_{kind}.yaml):\n")
        out.append("| metric | " + " | ".join(f"{a} {p}" for a, _, p in cols) + " |")
        out.append("|---|" + "---:|" * len(cols))
        for row in rows:
            out.append(f"| {row} | " + " | ".join(_cell(results[c][row]) for c in cols) + " |")
        out.append("")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(prog="airframe_flights", description=__doc__.split("\n")[0])
    p.add_argument("--aircraft", nargs="+", default=["c172x", "f16"])
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = p.parse_args(argv)
    results = {}
    try:
        for name in args.aircraft:
            frame = airframe(name)
            for kind in ROWS:
                for plant in ("kinematic", "jsbsim"):
                    results[(name, kind, plant)] = fly(frame, kind, plant)
    except (AirframeError, MissionError, PlantError) as exc:
        print(f"airframe_flights: error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(markdown(results))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({" ".join(k): v for k, v in results.items()}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The L1 period sweep (``liepc-bench --l1-sweep``).

The L1 baseline flown with several periods over the scenarios, aggregated per period and
ranked.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.plants import DEFAULT_PLANT, flies
from liepc_guidance.tools.bench.quality import quality_job
from liepc_guidance.tools.bench.report import fmt
from liepc_guidance.tools.scenarios import Controller, Scenario


def l1_sweep(periods: tuple[float, ...], selected: list[Scenario], progress: bool,
             jobs: int, plant: str = DEFAULT_PLANT) -> dict:
    """Fly the L1 baseline with several periods on ``plant``; aggregate per period."""
    work = [(s, Controller(f"l1_T{p:g}", f"L1 T={p:g}", _L1Config(p), {}), plant)
            for p in periods for s in selected if flies(plant, s)]
    rows: dict = {}
    bar = tqdm(total=len(work), desc="L1 sweep", disable=not progress, file=sys.stderr)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for name, key, m in pool.map(quality_job, work):
            rows.setdefault(key, {})[name] = m
            bar.update()
    bar.close()
    kinds = {s.name: s.kind for s in selected}
    out = {}
    for key, per in rows.items():
        calm = {n: m for n, m in per.items() if not n.endswith("_wind")}
        windy = {n: m for n, m in per.items() if n.endswith("_wind")}
        out[key] = {"period_s": float(key.split("_T")[1]),
                    "calm": _sweep_aggregate(calm, kinds), "wind": _sweep_aggregate(windy, kinds)}
    return out


def _sweep_aggregate(per: dict, kinds: dict) -> dict:
    lo = [m["loiter"] for m in per.values() if "loiter" in m]
    return {
        "loiter_capture_mean_s": _mean([x.get("capture_s") for x in lo]),
        "loiters_not_captured": sum(1 for x in lo if x.get("capture_s") is None),
        "loiter_xt_rms_mean_m": _mean([x.get("xt_rms_m") for x in lo]),
        "loiter_xt_rms_second_half_mean_m": _mean([x.get("xt_rms_second_half_m") for x in lo]),
        "route_overshoot_mean_m": _mean([m.get("overshoot_max_m") for n, m in per.items()
                                         if kinds[n] == "route"]),
        "waypoints_missed": sum(m["waypoints_total"] - m["waypoints_reached"]
                                for m in per.values()),
        "finish_mean_s": _mean([m["finish_s"] for n, m in per.items() if kinds[n] != "loiter"]),
    }


@dataclass(frozen=True)
class _L1Config:
    """Picklable ``model -> GuidanceConfig`` for one L1 period."""

    period: float

    def __call__(self, model: str) -> GuidanceConfig:
        return scenarios.l1_config(model, period=self.period)


def _mean(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None



SWEEP_METRICS = ("loiter_capture_mean_s", "loiters_not_captured", "loiter_xt_rms_mean_m",
                 "loiter_xt_rms_second_half_mean_m", "route_overshoot_mean_m",
                 "waypoints_missed", "finish_mean_s")
"""Aggregates ranked by the L1 sweep (lower is better for each)."""


def sweep_rank_sums(result: dict) -> dict[str, float]:
    """Sum over both sets and every aggregate of each period's rank (1 = best, ties shared)."""
    sums = dict.fromkeys(result, 0.0)
    for part in ("calm", "wind"):
        for metric in SWEEP_METRICS:
            values = {k: m[part][metric] for k, m in result.items()}
            known = sorted(v for v in values.values() if v is not None)
            for k, v in values.items():
                if v is None:
                    sums[k] += len(result)
                    continue
                first = known.index(v)
                sums[k] += first + 1 + (known.count(v) - 1) / 2.0
    return sums


def sweep_markdown(result: dict) -> str:
    """The sweep result as one markdown table (rank sums: 1 = best per aggregate)."""
    ranks = sweep_rank_sums(result)
    best = min(ranks, key=ranks.get)
    lines = ["| period s | set | loiter capture s | not captured | loiter XT RMS m | "
             "XT RMS 2nd half m | route overshoot m | waypoints missed | finish s | rank sum |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key, m in result.items():
        for part in ("calm", "wind"):
            a = m[part]
            rank = (f"{ranks[key]:g}" + (" (best)" if key == best else "")) \
                if part == "calm" else ""
            lines.append(
                f"| {m['period_s']:g} | {part} | {fmt(a['loiter_capture_mean_s'])} | "
                f"{a['loiters_not_captured']} | {fmt(a['loiter_xt_rms_mean_m'], 2)} | "
                f"{fmt(a['loiter_xt_rms_second_half_mean_m'], 2)} | "
                f"{fmt(a['route_overshoot_mean_m'])} | {a['waypoints_missed']} | "
                f"{fmt(a['finish_mean_s'])} | {rank} |")
    return "\n".join(lines) + "\n"


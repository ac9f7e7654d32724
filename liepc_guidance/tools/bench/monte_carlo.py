"""Monte Carlo campaigns (``liepc-bench --monte-carlo N``): dispersion, not one lucky run.

Every selected scenario is flown ``N`` times by every compared controller, each run with
its own dispersion (:mod:`liepc_guidance.tools.dispersion`: wind speed and direction,
initial pose, measurement-noise seed, bank lag within its uncertainty, and on the JSBSim
plant turbulence severity and seed). Run ``i`` of a scenario gets the same draw for every
controller (a paired comparison), derived from (seed, scenario, i) only, so the results do
not depend on the number of processes or the order the runs finish in
(:func:`run_campaign` with ``jobs=1`` and ``jobs=2`` give identical numbers; the tests
check it).

Per scenario, metric and controller the report gives p50 / p95 / max over the runs
(:func:`percentile`: linear interpolation between order statistics, numpy's default; a
failed run, e.g. a loiter never captured, counts as +inf, so a p95 of "inf" says more
than 5 % of the runs failed) and writes one CDF figure per scenario into the output
folder. The flight metrics are those of :func:`.quality.quality` (definitions there),
flattened by :data:`METRICS`.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from liepc_guidance.tools.bench.plants import DEFAULT_PLANT, flies
from liepc_guidance.tools.bench.quality import quality
from liepc_guidance.tools.dispersion import Dispersion, draw
from liepc_guidance.tools.scenarios import BANK_LAG, Controller, Scenario

FAILED = math.inf
"""Value of a metric whose run failed (not captured, not finished)."""


@dataclass(frozen=True)
class Metric:
    """One reported metric of a flight (lower is better for every one).

    Attributes:
        key: JSON key.
        label: table label.
        unit: unit of the value.
        get: the value from a :func:`.quality.quality` dict; None = not applicable to
            this flight, :data:`FAILED` = the run failed on this metric.
    """

    key: str
    label: str
    unit: str
    get: Callable[[dict], float | None]


def _loiter(key: str, failed_if_missing: bool) -> Callable[[dict], float | None]:
    def get(m: dict) -> float | None:
        if "loiter" not in m:
            return None
        value = m["loiter"].get(key)
        return (FAILED if failed_if_missing else None) if value is None else float(value)
    return get


def _route(get: Callable[[dict], float | None]) -> Callable[[dict], float | None]:
    return lambda m: get(m) if m["waypoints_total"] else None


def _smooth(key: str, scale: float = 1.0) -> Callable[[dict], float | None]:
    return lambda m: float(m["smoothness"][key]) * scale


METRICS: tuple[Metric, ...] = (
    Metric("capture_s", "loiter capture", "s", _loiter("capture_s", True)),
    Metric("xt_rms_m", "loiter XT RMS after capture", "m", _loiter("xt_rms_m", True)),
    Metric("xt_max_half_m", "loiter XT max, 2nd half", "m",
           _loiter("xt_max_second_half_m", False)),
    Metric("overshoot_max_m", "turn overshoot max", "m",
           _route(lambda m: m.get("overshoot_max_m"))),
    Metric("waypoints_missed", "waypoints missed", "wp",
           _route(lambda m: float(m["waypoints_total"] - m["waypoints_reached"]))),
    Metric("finish_s", "finish", "s",
           _route(lambda m: FAILED if m["finish_s"] is None else float(m["finish_s"]))),
    Metric("violations", "bound violations", "updates", lambda m: float(m["violations"])),
    Metric("bank_tv_deg_s", "bank TV per second", "deg/s", _smooth("bank_tv_deg_s")),
    Metric("bank_reversals", "bank reversals > 20 deg", "", _smooth("bank_reversals")),
    Metric("bank_at_limit_pct", "time at bank limit", "%",
           _smooth("bank_at_limit_fraction", 100.0)),
    Metric("bank_rate_rms_deg_s", "bank-rate RMS", "deg/s", _smooth("bank_rate_rms_deg_s")),
)
"""The metrics of a campaign, in report order."""


def flatten(metrics: dict) -> dict[str, float]:
    """The applicable :data:`METRICS` of one flight's quality dict, by key."""
    out = {}
    for metric in METRICS:
        value = metric.get(metrics)
        if value is not None:
            out[metric.key] = float(value)
    return out


def percentile(values: Sequence[float], q: float) -> float:
    """The ``q``-th percentile (0..100) of ``values``, +inf allowed.

    Linear interpolation between the order statistics at rank ``q / 100 * (n - 1)``
    (numpy's default method); an interpolation that touches +inf is +inf. NaN for no
    values.
    """
    if not 0 <= q <= 100:
        raise ValueError(f"percentile {q}: needs 0..100")
    v = sorted(float(x) for x in values)
    if not v:
        return math.nan
    rank = q / 100.0 * (len(v) - 1)
    lo, hi = math.floor(rank), math.ceil(rank)
    frac = rank - lo
    if frac == 0.0:
        return v[lo]
    if math.isinf(v[lo]) or math.isinf(v[hi]):
        return math.inf
    return v[lo] + frac * (v[hi] - v[lo])


def summarize(values: Sequence[float]) -> dict:
    """p50, p95, max, number of runs and of failed (+inf) runs."""
    return {"p50": percentile(values, 50), "p95": percentile(values, 95),
            "max": max(values) if values else math.nan, "runs": len(values),
            "failed": sum(1 for v in values if math.isinf(v))}


# -- running ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    """One dispersed flight: a picklable unit of work for the process pool."""

    scenario: Scenario
    controller: Controller
    seed: int
    run: int
    spec: Dispersion
    plant: str = DEFAULT_PLANT


def fly_job(job: Job) -> tuple[str, str, int, dict[str, float], float, int]:
    """(scenario, controller, run, flattened metrics, CPU s, worker pid) of one flight."""
    c0 = time.process_time()
    d = draw(job.spec, job.seed, job.scenario.name, job.run)
    metrics = flatten(quality(d.apply(job.scenario, job.spec), job.controller, job.plant,
                              (d.turbulence_severity, d.turbulence_seed)))
    return (job.scenario.name, job.controller.key, job.run, metrics,
            time.process_time() - c0, os.getpid())


def jobs_of(selected: Sequence[Scenario], controllers: Sequence[Controller], runs: int,
            seed: int, spec: Dispersion, plant: str = DEFAULT_PLANT) -> list[Job]:
    """Every (scenario, controller, run) of the campaign, run-major (mixes long and short)."""
    if runs < 1:
        raise ValueError(f"--monte-carlo {runs}: needs at least 1 run")
    return [Job(s, c, seed, i, spec, plant) for i in range(runs) for s in selected
            if flies(plant, s) for c in controllers if c.flies(s)]


def run_campaign(selected: Sequence[Scenario], controllers: Sequence[Controller], runs: int,
                 seed: int, spec: Dispersion, jobs: int, progress: bool,
                 plant: str = DEFAULT_PLANT) -> dict:
    """Fly the campaign on ``plant`` on ``jobs`` processes; the raw runs, wall/CPU time.

    Returns ``{"runs": {scenario: {controller: [metrics of run 0, 1, ...]}}, "wall_s",
    "cpu_s", "cpu_per_process_s"}``; the runs are ordered by index whatever order they
    finished in.
    """
    work = jobs_of(selected, controllers, runs, seed, spec, plant)
    table: dict = {s.name: {c.key: [None] * runs for c in controllers if c.flies(s)}
                   for s in selected if flies(plant, s)}
    per_process: dict[int, float] = {}

    def record(name: str, key: str, i: int, metrics: dict, cpu: float, pid: int) -> None:
        table[name][key][i] = metrics
        per_process[pid] = per_process.get(pid, 0.0) + cpu
        bar.update()

    bar = tqdm(total=len(work), desc=f"Monte Carlo x{runs} ({plant})", unit="flight",
               disable=not progress, file=sys.stderr)
    t0 = time.perf_counter()
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for future in as_completed([pool.submit(fly_job, j) for j in work]):
                record(*future.result())
    else:
        for job in work:
            record(*fly_job(job))
    bar.close()
    return {"runs": table, "wall_s": time.perf_counter() - t0,
            "cpu_s": sum(per_process.values()),
            "cpu_per_process_s": sorted(per_process.values(), reverse=True)}


def summary_table(runs: dict) -> dict:
    """{scenario: {metric: {controller: summarize(...)}}} of a campaign's raw runs."""
    out: dict = {}
    for name, per in runs.items():
        out[name] = {}
        for metric in METRICS:
            cells = {key: summarize([r[metric.key] for r in rs if metric.key in r])
                     for key, rs in per.items()}
            if any(c["runs"] for c in cells.values()):
                out[name][metric.key] = cells
    return out


def scaling(selected: Sequence[Scenario], controllers: Sequence[Controller], runs: int,
            seed: int, spec: Dispersion, progress: bool) -> dict:
    """The same campaign serial and on 2 processes: wall times, ratio, identical results.

    ``ratio`` is the measured wall-time ratio. On a shared machine it also measures the
    other users: with the kernel's autogroup scheduling, one terminal session gets about
    one share of the CPU however many processes it runs, so ``cpu_ratio`` is reported
    too: the CPU time of the busiest of the 2 workers over the serial CPU time, i.e. the
    wall ratio two free cores would give (0.5 = perfect balance, no overhead).
    """
    load = os.getloadavg()[0]
    serial = run_campaign(selected, controllers, runs, seed, spec, 1, progress)
    parallel = run_campaign(selected, controllers, runs, seed, spec, 2, progress)
    return {"serial_wall_s": serial["wall_s"], "serial_cpu_s": serial["cpu_s"],
            "parallel_2_wall_s": parallel["wall_s"], "parallel_2_cpu_s": parallel["cpu_s"],
            "parallel_2_cpu_per_process_s": parallel["cpu_per_process_s"],
            "ratio": parallel["wall_s"] / serial["wall_s"],
            "cpu_ratio": parallel["cpu_per_process_s"][0] / serial["cpu_s"],
            "target_ratio": 0.6,
            "identical": serial["runs"] == parallel["runs"],
            "load_average_1min_before": load, "load_average_1min_after": os.getloadavg()[0],
            "flights": len(jobs_of(selected, controllers, runs, seed, spec))}


def campaign(selected: Sequence[Scenario], controllers: Sequence[Controller], runs: int,
             seed: int, jobs: int, progress: bool, output: Path | None,
             spec: Dispersion | None = None, measure_scaling: bool = False,
             plants: Sequence[str] = (DEFAULT_PLANT,)) -> dict:
    """A whole campaign on every plant: runs, summaries, CDF plots into ``output``.

    ``measure_scaling`` also flies the kinematic campaign serial and on 2 processes.
    """
    spec = spec or Dispersion()
    out: dict = {"meta": {"runs": runs, "seed": seed, "jobs": jobs, "dispersion": asdict(spec),
                          "plants": list(plants), "wall_s": 0.0, "cpu_s": 0.0,
                          "controllers": {c.key: c.label for c in controllers},
                          "scenarios": {s.name: s.description for s in selected}},
                 "plants": {}, "plots": []}
    for plant in plants:
        result = run_campaign(selected, controllers, runs, seed, spec, jobs, progress, plant)
        out["meta"]["wall_s"] += result["wall_s"]
        out["meta"]["cpu_s"] += result["cpu_s"]
        out["plants"][plant] = {"summary": summary_table(result["runs"]),
                                "runs": result["runs"]}
        if output is not None:
            out["plots"] += [str(p) for p in plot_cdfs(result["runs"], output, plant)]
    out["meta"]["load_average_1min"] = os.getloadavg()[0]
    if measure_scaling:
        out["scaling"] = scaling(selected, controllers, runs, seed, spec, progress)
    return out


# -- output ----------------------------------------------------------------------------------
def plot_cdfs(runs: dict, folder: Path, plant: str = DEFAULT_PLANT) -> list[Path]:
    """One PNG per scenario: the empirical CDF of each metric, one line per controller.

    A failed run (+inf) never arrives, so a CDF that stops below 1 shows the failures.
    """
    import matplotlib
    matplotlib.use("Agg")  # before pyplot: files only, no display
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, per in runs.items():
        metrics = [m for m in METRICS if any(m.key in r for rs in per.values() for r in rs)]
        cols = 3
        rows = math.ceil(len(metrics) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
        for ax, metric in zip(axes.flat, metrics, strict=False):
            for key, rs in per.items():
                values = np.array([r[metric.key] for r in rs if metric.key in r])
                if values.size == 0:
                    continue
                finite = np.sort(values[np.isfinite(values)])
                y = np.arange(1, finite.size + 1) / values.size
                failed = values.size - finite.size
                ax.step(finite, y, where="post",
                        label=key + (f" ({failed} failed)" if failed else ""))
            ax.set_xlabel(f"{metric.label} [{metric.unit}]" if metric.unit else metric.label)
            ax.set_ylabel("fraction of runs")
            ax.set_ylim(0.0, 1.02)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=6)
        for ax in list(axes.flat)[len(metrics):]:
            ax.set_visible(False)
        fig.suptitle(f"{name} ({plant}): {len(next(iter(per.values())))} dispersed runs")
        fig.tight_layout()
        path = folder / f"mc_{plant.replace(':', '_')}_{name}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    return paths


def _cell(s: dict, digits: int) -> str:
    def f(v: float | None) -> str:  # None: +inf made JSON-ready (a summary has runs)
        return "fail" if v is None or math.isinf(v) else f"{v:.{digits}f}"
    if not s["runs"]:
        return "-"
    return f"{f(s['p50'])} / {f(s['p95'])} / {f(s['max'])}"


DIGITS = {"bank_reversals": 0, "waypoints_missed": 0, "violations": 0, "xt_rms_m": 2}
"""Decimals per metric in the markdown (1 otherwise)."""


def _plant_tables(plant: str, summary: dict, meta: dict, keys: list[str]) -> list[str]:
    """One table per scenario of ``plant``: metric rows, controller columns."""
    lines = [f"## Plant {plant}\n"]
    for name, per in summary.items():
        flown = [k for k in keys if any(k in cells for cells in per.values())]
        lines += [f"### {name}\n", f"{meta['scenarios'].get(name, '')}\n",
                  "| metric | " + " | ".join(flown) + " |", "|---|" + "---|" * len(flown)]
        for metric in METRICS:
            cells = per.get(metric.key)
            if cells is None:
                continue
            unit = f" {metric.unit}" if metric.unit else ""
            lines.append(f"| {metric.label}{unit} | " + " | ".join(
                _cell(cells[k], DIGITS.get(metric.key, 1)) if k in cells else "-"
                for k in flown) + " |")
        lines.append("")
    return lines


def markdown(result: dict) -> str:
    """The campaign as markdown: per plant and scenario, p50 / p95 / max per controller."""
    meta = result["meta"]
    keys = list(meta["controllers"])
    d = meta["dispersion"]
    lines = [f"# Monte Carlo campaign: {meta['runs']} runs per scenario and controller, "
             f"seed {meta['seed']}\n",
             f"`{meta.get('command', '')}` at commit {meta.get('commit', 'unknown')}, "
             f"{meta.get('date', '')}, on {meta['jobs']} process(es): "
             f"{meta['wall_s']:.0f} s wall, {meta['cpu_s']:.0f} s CPU, load average "
             f"{meta['load_average_1min']:.1f} at the end.\n",
             f"Dispersion: wind 0-{d['wind_max']:g} m/s from any direction, start offset "
             f"sigma {d['position_sigma']:g} m / {math.degrees(d['heading_sigma']):g} deg, "
             f"noise {d['noise_position']:g} m / {math.degrees(d['noise_angle']):g} deg, "
             f"bank lag nominal x U(1 -+ {d['lag_uncertainty']:g}) (controllers are told the "
             f"nominal lag; scenarios without a lag get {BANK_LAG:g} s), JSBSim turbulence "
             f"severity from {list(d['turbulence_severities'])}. Cells: p50 / p95 / max; "
             "fail = beyond the last successful run (not captured / not finished).\n"]
    for plant, part in result["plants"].items():
        lines += _plant_tables(plant, part["summary"], meta, keys)
    sc = result.get("scaling")
    if sc:
        lines += ["## Scaling\n",
                  f"The same {sc['flights']} flights serial: {sc['serial_wall_s']:.1f} s wall; "
                  f"on 2 processes: {sc['parallel_2_wall_s']:.1f} s, ratio "
                  f"{sc['ratio']:.2f} (target <= {sc['target_ratio']:g}); busiest worker's CPU "
                  f"/ serial CPU {sc['cpu_ratio']:.2f} (the ratio on 2 free cores); results "
                  f"identical: {'yes' if sc['identical'] else '**no**'}; load average "
                  f"{sc['load_average_1min_before']:.1f} before, "
                  f"{sc['load_average_1min_after']:.1f} after.\n"]
    if result.get("plots"):
        lines.append("CDF plots: " + ", ".join(f"`{p}`" for p in result["plots"]) + "\n")
    return "\n".join(lines) + "\n"

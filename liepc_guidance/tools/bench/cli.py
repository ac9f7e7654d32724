"""``liepc-bench``: the command line, and the campaigns it can run.

A campaign is one kind of run (:data:`CAMPAIGNS`): ``benchmark`` (the default: compute,
quality, bounds, ROS, recording, goals) and ``l1_sweep`` (``--l1-sweep``). A new campaign
is one :class:`Campaign` entry: how to run it from the parsed arguments and how to print
its result as markdown (``--json`` prints the result itself).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

import liepc_guidance.tools.bench.monte_carlo as monte_carlo
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.compare import compare_files
from liepc_guidance.tools.bench.goals import evaluate, load_goals
from liepc_guidance.tools.bench.l1_sweep import l1_sweep, sweep_markdown
from liepc_guidance.tools.bench.plants import (
    AIRFRAME_COLUMNS,
    DEFAULT_PLANT,
    JSBSIM_PREFIX,
    choice_of,
)
from liepc_guidance.tools.bench.quality import quality_table
from liepc_guidance.tools.bench.ratios import bound_ratios
from liepc_guidance.tools.bench.recording import recording_section
from liepc_guidance.tools.bench.report import clean, markdown
from liepc_guidance.tools.bench.ros_harness import ros_section
from liepc_guidance.tools.bench.timing import H_STUDY, mission_timing, step_timings, sweep_timings
from liepc_guidance.tools.scenarios import CONTROLLERS
from sim_node.plant_args import add_plant_arguments, plant_from_args

L1_SWEEP_PERIODS = (5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0)
"""Periods of ``--l1-sweep`` without values, s."""


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(
        prog="liepc-bench", description="Benchmarks: compute cost, guidance quality against "
        "the L1 baseline and the physical bounds, ROS latency and lockstep speed.")
    p.add_argument("--quick", action="store_true",
                   help=f"short run: scenarios {', '.join(scenarios.QUICK)}, short timings")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--repeats", type=int, default=None,
                   help="timing repeats (default 5, quick 2); the median is reported")
    p.add_argument("--scenarios", nargs="+", metavar="NAME", help="fly only these scenarios")
    p.add_argument("--no-compute", action="store_true", help="skip the compute timings")
    p.add_argument("--ros", action="store_true",
                   help="also measure the ROS nodes (latency, lockstep speed)")
    p.add_argument("--recording", action="store_true",
                   help="also measure the recorder's CPU use and the bag analysis time")
    p.add_argument("--goals", metavar="FILE", default=None,
                   help="goals file (default: the package's config/bench/goals.yaml)")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="processes for the flights (default: up to 2)")
    p.add_argument("--l1-sweep", nargs="*", type=float, metavar="T",
                   help="instead of the benchmark, sweep the L1 period (default 5..20 s)")
    p.add_argument("--output", metavar="FILE", help="also write the report to FILE")
    p.add_argument("--render", metavar="JSON",
                   help="fly nothing: print the markdown of a saved --json report "
                        "(benchmark, --l1-sweep or --monte-carlo)")
    p.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"),
                   help="fly nothing: list the flight results that differ between two saved "
                        "--json reports (exit 0 = identical, 1 = differ); wall times ignored")
    p.add_argument("--tolerance", type=float, default=0.0, metavar="REL",
                   help="with --compare: relative tolerance of numbers (default 0 = exact)")
    mc = p.add_argument_group("Monte Carlo")
    p.add_argument("--plants", nargs="+", metavar="PLANT",
                   help="fly the quality tables (or the campaign) on these plants: kinematic, "
                        "jsbsim:<airframe> (e.g. jsbsim:c172x jsbsim:f16), or all = "
                        f"{' '.join(AIRFRAME_COLUMNS)} (default: --plant, i.e. kinematic)")
    add_plant_arguments(p)
    mc.add_argument("--monte-carlo", type=int, metavar="N", default=None,
                    help="instead of the benchmark, fly N dispersed runs per scenario and "
                         f"controller (default scenarios: {', '.join(scenarios.MONTE_CARLO)})")
    mc.add_argument("--seed", type=int, default=1,
                    help="seed of the Monte Carlo dispersions (default 1)")
    mc.add_argument("--mc-output", metavar="DIR", default="bench_monte_carlo",
                    help="folder for the CDF plots (default ./bench_monte_carlo)")
    mc.add_argument("--mc-scaling", action="store_true",
                    help="also fly the campaign serial and on 2 processes and compare")
    args = p.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        p.error("--repeats must be at least 1")
    if args.jobs < 1:
        p.error("--jobs must be at least 1")
    if not 0.0 <= args.tolerance < 1.0:
        p.error("--tolerance must be in [0, 1)")
    if args.l1_sweep is not None and any(not (t > 0 and math.isfinite(t))
                                         for t in args.l1_sweep):
        p.error("--l1-sweep periods must be positive")
    if args.monte_carlo is not None and args.monte_carlo < 1:
        p.error("--monte-carlo needs at least 1 run")
    if args.seed < 0:
        p.error("--seed must be >= 0")
    return args


def plants_of(args: argparse.Namespace) -> list[str]:
    """The plant names the arguments ask for (``--plants``, else ``--plant/--aircraft``).

    ValueError naming a bad plant or airframe (checked before any flight).
    """
    if args.plants:
        names = list(AIRFRAME_COLUMNS) if args.plants == ["all"] else list(args.plants)
    else:
        names = [f"{JSBSIM_PREFIX}{args.aircraft}" if args.plant == "jsbsim" else DEFAULT_PLANT]
    if not 0 <= args.turbulence <= 7:
        raise ValueError(f"--turbulence {args.turbulence}: needs 0..7")
    for name in names:
        choice_of(name)
    return list(dict.fromkeys(names))


def _git_commit() -> str:
    """Short commit of the checkout the benchmark runs from, or "unknown"."""
    import subprocess
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=os.path.dirname(__file__))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def _meta(args: argparse.Namespace, argv: list[str], repeats: int,
          selected: list[scenarios.Scenario]) -> dict:
    return {"command": " ".join(["liepc-bench", *argv]), "quick": bool(args.quick),
            "repeats": repeats, "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "python": platform.python_version(), "numpy": np.__version__,
            "load_average_1min": os.getloadavg()[0], "commit": _git_commit(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "controllers": {c.key: c.label for c in CONTROLLERS},
            "scenarios": {s.name: s.description for s in selected}}


def _compute(quick: bool, repeats: int, progress: bool) -> dict:
    iterations = 300 if quick else 3000
    sweep = (H_STUDY[1::3], 20.0) if quick else (H_STUDY, 120.0)
    with tqdm(total=3, desc="compute", disable=not progress, file=sys.stderr) as bar:
        steps = step_timings(iterations, repeats)
        bar.update()
        mission = mission_timing(1, ("liepc_best",)) if quick else mission_timing(repeats)
        bar.update()
        sweep_t = sweep_timings(sweep[1], sweep[0], 1 if quick else min(repeats, 3),
                                parallel_runs=not quick)
        bar.update()
    return {"steps": steps, "mission": mission, "sweep": sweep_t}


def run(args: argparse.Namespace, argv: list[str]) -> dict:
    """Run the benchmark described by ``args``; return the report."""
    book = load_goals(args.goals)  # a bad goals file fails before any flight
    progress = sys.stderr.isatty()
    names = args.scenarios or (list(scenarios.QUICK) if args.quick else
                               [s.name for s in scenarios.scenarios()])
    selected = scenarios.select(names)
    repeats = args.repeats or (2 if args.quick else 5)
    report: dict = {"meta": _meta(args, argv, repeats, selected)}
    if not args.no_compute:
        report["compute"] = _compute(args.quick, repeats, progress)
    plants = plants_of(args)
    report["meta"]["plants"] = plants
    report["plants"], report["skipped"] = {}, {}
    for plant in plants:
        skipped: dict = {}
        report["plants"][plant] = quality_table(selected, args.jobs, progress, plant, skipped,
                                                (args.turbulence, args.turbulence_seed))
        report["skipped"][plant] = skipped
    # The quality and bounds sections are the kinematic plant's; each other plant's bounds
    # (its airframe's aircraft) are in plant_bounds, and the goals judge every plant.
    report["quality"] = report["plants"].get(DEFAULT_PLANT, {})
    report["bounds"] = bound_ratios([s for s in selected if s.name in report["quality"]],
                                    report["quality"])
    report["plant_bounds"] = {
        plant: bound_ratios([s for s in selected if table.get(s.name)], table,
                            plant.removeprefix(JSBSIM_PREFIX))
        for plant, table in report["plants"].items() if plant != DEFAULT_PLANT}
    report["ros"] = ros_section(args.ros, 3.0 if args.quick else 20.0,
                                20.0 if args.quick else 120.0, args.plant, args.aircraft)
    if args.recording:
        report["recording"] = recording_section(args.quick)
    report["goals"] = evaluate(book, report["quality"], report["bounds"],
                               report.get("compute"), report["plants"], report["plant_bounds"])
    return clean(report)


def run_l1_sweep(args: argparse.Namespace, argv: list[str]) -> dict:
    """The ``--l1-sweep`` campaign."""
    periods = tuple(args.l1_sweep) or L1_SWEEP_PERIODS
    names = args.scenarios or [s.name for s in scenarios.scenarios()]
    plant = plants_of(args)[0]  # the sweep is for one airframe
    return clean(l1_sweep(periods, scenarios.select(names), sys.stderr.isatty(), args.jobs,
                          plant))


def run_monte_carlo(args: argparse.Namespace, argv: list[str]) -> dict:
    """The ``--monte-carlo N`` campaign (:mod:`.monte_carlo`)."""
    names = args.scenarios or list(scenarios.MONTE_CARLO)
    result = monte_carlo.campaign(scenarios.select(names), CONTROLLERS, args.monte_carlo,
                                  args.seed, args.jobs, sys.stderr.isatty(),
                                  Path(args.mc_output), measure_scaling=args.mc_scaling,
                                  plants=plants_of(args))
    result["meta"].update(command=" ".join(["liepc-bench", *argv]), commit=_git_commit(),
                          date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    return clean(result)


@dataclass(frozen=True)
class Campaign:
    """One kind of ``liepc-bench`` run: how to run it and how to print it as markdown."""

    run: Callable[[argparse.Namespace, list[str]], dict]
    markdown: Callable[[dict], str]


CAMPAIGNS: dict[str, Campaign] = {
    "benchmark": Campaign(run, markdown),
    "l1_sweep": Campaign(run_l1_sweep, sweep_markdown),
    "monte_carlo": Campaign(run_monte_carlo, monte_carlo.markdown),
}
"""The campaigns by name; :func:`campaign_of` picks one from the arguments."""


def campaign_of(args: argparse.Namespace) -> Campaign:
    """The campaign the arguments ask for."""
    if args.monte_carlo is not None:
        return CAMPAIGNS["monte_carlo"]
    return CAMPAIGNS["l1_sweep" if args.l1_sweep is not None else "benchmark"]


def render(path: str) -> int:
    """Print the markdown of a saved JSON report; exit 2 if it is not one."""
    try:
        with open(path, encoding="utf-8") as f:
            result = json.load(f)
        kind = ("monte_carlo" if isinstance(result, dict) and "plants" in result
                and "summary" in next(iter(result["plants"].values()), {})
                else "benchmark" if isinstance(result, dict) and "quality" in result
                else "l1_sweep")
        text = CAMPAIGNS[kind].markdown(result)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, StopIteration) as exc:
        print(f"liepc-bench: error: --render {path}: not a liepc-bench JSON report ({exc!r})",
              file=sys.stderr)
        return 2
    sys.stdout.write(text)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-bench``."""
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    if args.render:
        return render(args.render)
    if args.compare:
        try:
            return compare_files(*args.compare, rel=args.tolerance)
        except ValueError as exc:
            print(f"liepc-bench: error: {exc}", file=sys.stderr)
            return 2
    campaign = campaign_of(args)
    try:
        plant_from_args(args)
        result = campaign.run(args, argv)
        text = json.dumps(result, indent=2) if args.json else campaign.markdown(result)
    except ValueError as exc:
        print(f"liepc-bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("liepc-bench: interrupted", file=sys.stderr)
        return 130
    sys.stdout.write(text)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    return 0

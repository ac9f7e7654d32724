"""``liepc-tune``: the command line (search run, ``--evaluate``, ``--list``)."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from liepc_guidance.tools.scenarios import (
    best_config,
)
from liepc_guidance.tools.tuner.evaluation import Evaluator
from liepc_guidance.tools.tuner.landscape import _grid_axes, landscape
from liepc_guidance.tools.tuner.objective import (
    METRICS,
    Settings,
    mean_cost,
    scenario_cost,
)
from liepc_guidance.tools.tuner.params_file import (
    read_params_file,
)
from liepc_guidance.tools.tuner.report import write_outputs
from liepc_guidance.tools.tuner.scenario_sets import (
    DEFAULT_HOLDOUT,
    DEFAULT_TUNE,
    all_scenarios,
    select_scenarios,
)
from liepc_guidance.tools.tuner.search import search
from liepc_guidance.tools.tuner.space import (
    DIMS,
    candidate_from_params,
    default_dims,
    node_parameters,
    paper_candidate,
)
from sim_node.plant_args import add_plant_arguments, plant_from_args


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
                        control_rate=args.control_rate, plant=plant_from_args(args))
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
    add_plant_arguments(p)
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
                        control_rate=args.control_rate, plant=plant_from_args(args))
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
    write_outputs(out, report, tune, holdout, weights, args, grid_costs, grid, paper, best)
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


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-tune``."""
    args = parse_args(argv)
    if args.list:
        _list()
        return 0
    try:
        plant_from_args(args)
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

"""The tuner's outputs: guidance_tuned.yaml, tune_report.json/.md and landscape.png."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import yaml

from liepc_guidance.tools.scenarios import (
    Scenario,
    missions_dir,
)
from liepc_guidance.tools.tuner.landscape import _grid_axes, plot_landscape
from liepc_guidance.tools.tuner.objective import (
    mean_cost,
    scenario_cost,
)
from liepc_guidance.tools.tuner.params_file import (
    write_params_file,
)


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


def write_outputs(out: Path, report: dict, tune: list[Scenario], holdout: list[Scenario],
                   weights: dict[str, float], args: argparse.Namespace,
                   grid_costs: np.ndarray | None, grid: tuple[int, int], paper: dict,
                   best: dict) -> None:
    """Write guidance_tuned.yaml, tune_report.json, tune_report.md (and landscape.png)."""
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

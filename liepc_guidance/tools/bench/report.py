"""The benchmark report as markdown: one function per section of ``liepc-bench``'s output.

Cells of the side-by-side tables list the controllers of
:data:`liepc_guidance.tools.scenarios.CONTROLLERS` in order, "-" where not flown.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from liepc_guidance.tools.bench.head_to_head import markdown_lines as head_to_head_lines
from liepc_guidance.tools.scenarios import CONTROLLERS


def fmt(v, digits: int = 1) -> str:
    """A table cell: "-" for missing or non-finite, yes/no, ints as is, floats rounded."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return v.replace("|", "/")
    return f"{v:.{digits}f}"


def _side(table: dict, name: str, get: Callable[[dict], object], digits: int = 1) -> str:
    row = table.get(name, {})
    return " / ".join(fmt(get(row[c.key]) if c.key in row else None, digits)
                      for c in CONTROLLERS)


def _header(meta: dict) -> list[str]:
    return [f"# liepc-bench ({'quick' if meta['quick'] else 'full'} run)\n",
            f"`{meta['command']}` at commit {meta.get('commit', 'unknown')} on "
            f"{meta['machine']}, Python {meta['python']}, "
            f"numpy {meta['numpy']}, {meta['date']}, load average "
            f"{meta['load_average_1min']:.1f} at the start; timings are medians over "
            f"{meta['repeats']} repeats.\n"]


def _compute_section(comp: dict) -> list[str]:
    lines = ["## 1. Compute\n",
             "One step, microseconds: CPU time of the process (the goals use it) and wall "
             "time (inflated when other processes compete for the cores).\n",
             "| step | CPU median us | CPU min us | wall median us | wall min us |",
             "|---|---:|---:|---:|---:|"]
    for k, v in comp["steps"].items():
        lines.append(f"| {k} | {v['median_us']:.1f} | {v['min_us']:.1f} | "
                     f"{v['wall_median_us']:.1f} | {v['wall_min_us']:.1f} |")
    lines += ["", "| paper mission, offline, 50 Hz | wall s | CPU s | updates | simulated s | "
              "x real time (wall) |", "|---|---:|---:|---:|---:|---:|"]
    for k, v in comp["mission"].items():
        lines.append(f"| {k} | {v['wall_s']:.2f} | {v['cpu_s']:.2f} | {v['updates']} | "
                     f"{v['simulated_s']:.1f} | {v['x_real_time']:.0f} |")
    return lines + _sweep_lines(comp["sweep"])


def _sweep_lines(sw: dict) -> list[str]:
    par = (f"all {len(sw['runs'])} runs on 2 processes: {sw['parallel_2_wall_s']:.2f} s "
           f"(speed-up {sw['speedup_2']:.2f}x)" if sw["parallel_2_wall_s"] is not None
           else "2 processes not measured (quick)")
    return ["", f"h study (planar loiter, {sw['duration_s']:g} s each, h = "
            f"{', '.join(f'{h:g}' for h in sw['h_values'])} s):\n",
            "| runs | " + " | ".join(str(n) for n in sw["runs"]) + " |",
            "|---|" + "---:|" * len(sw["runs"]),
            "| wall s | " + " | ".join(f"{w:.2f}" for w in sw["wall_s"]) + " |",
            "| CPU s | " + " | ".join(f"{w:.2f}" for w in sw["cpu_s"]) + " |",
            f"\nCPU time, least-squares line: {sw['per_run_cpu_s']:.3f} s per run "
            f"{sw['fixed_cpu_s']:+.3f} s; {par}.\n"]


def _section_cell(section: str, key: str) -> Callable[[dict], object]:
    """A row's ``section`` (``loiter``, ``line``) value ``key``, or None."""
    return lambda m: (m.get(section) or {}).get(key)


def _loiter_cell(key: str) -> Callable[[dict], object]:
    return _section_cell("loiter", key)


def _section_table(table: dict, section: str, intro: str,
                   columns: tuple[tuple[str, str, int], ...],
                   violations: bool = False) -> list[str]:
    """The rows flown with a ``section`` result; ``columns``: (title, key, digits).

    ``violations``: a last column with the flight's bound violations.
    """
    names = [n for n in table if any(section in m for m in table[n].values())]
    if not names:
        return []
    getters = [(title, _section_cell(section, key), digits) for title, key, digits in columns]
    if violations:
        getters.append(("violations", lambda m: m["violations"], 1))
    lines = [intro, "| scenario | " + " | ".join(title for title, _, _ in getters) + " |",
             "|---" * (len(getters) + 1) + "|"]
    for n in names:
        cells = (_side(table, n, get, digits) for _, get, digits in getters)
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _loiter_table(table: dict) -> list[str]:
    return _section_table(
        table, "loiter",
        "Loiters (the first loiter leg; times from its start; XT max after capture is "
        "below 20 m by definition, so the steady state is shown as the second half):\n",
        (("capture s", "capture_s", 1), ("XT RMS after capture m", "xt_rms_m", 2),
         ("XT RMS 2nd half m", "xt_rms_second_half_m", 2),
         ("XT max 2nd half m", "xt_max_second_half_m", 1),
         ("point err max after capture m", "point_error_max_m", 1)),
        violations=True)


def _line_table(table: dict) -> list[str]:
    return _section_table(
        table, "line",
        "Straight-leg captures (`quality.line_quality`: the leg after the first "
        "waypoint; capture = XT < 20 m for good, s from the flight's start):\n",
        (("leg start s", "leg_start_s", 1), ("offset at leg start m", "start_offset_m", 0),
         ("capture s", "capture_s", 1), ("XT RMS after capture m", "xt_rms_m", 2),
         ("XT max after capture m", "xt_max_m", 1),
         ("XT RMS 2nd half m", "xt_rms_second_half_m", 2)))


def _route_table(table: dict) -> list[str]:
    routes = [n for n in table if any("overshoot_max_m" in m or m["waypoints_total"]
                                      for m in table[n].values())]
    if not routes:
        return []
    lines = ["| scenario | waypoints reached | overshoot max m | finish s | violations |",
             "|---|---|---|---|---|"]
    for n in routes:
        total = next(iter(table[n].values()))["waypoints_total"]
        lines.append(f"| {n} | {_side(table, n, lambda m: m['waypoints_reached'])} of {total} | "
                     f"{_side(table, n, lambda m: m.get('overshoot_max_m'))} | "
                     f"{_side(table, n, lambda m: m['finish_s'])} | "
                     f"{_side(table, n, lambda m: m['violations'])} |")
    return [*lines, ""]


def _smooth_cell(key: str, scale: float = 1.0) -> Callable[[dict], object]:
    def get(m: dict) -> object:
        value = (m.get("smoothness") or {}).get(key)
        return value * scale if isinstance(value, float) else value
    return get


def _smoothness_table(table: dict) -> list[str]:
    names = [n for n in table if any("smoothness" in m for m in table[n].values())]
    if not names:
        return []
    lines = ["Command smoothness of the whole flight (bank command; "
             "`command_smoothness` in core/metrics.py):\n",
             "| scenario | bank TV deg/s | reversals > 20 deg | time at bank limit % | "
             "bank-rate RMS deg/s |", "|---|---|---|---|---|"]
    for n in names:
        lines.append(f"| {n} | {_side(table, n, _smooth_cell('bank_tv_deg_s'))} | "
                     f"{_side(table, n, _smooth_cell('bank_reversals'))} | "
                     f"{_side(table, n, _smooth_cell('bank_at_limit_fraction', 100.0), 0)} | "
                     f"{_side(table, n, _smooth_cell('bank_rate_rms_deg_s'), 0)} |")
    return [*lines, ""]


def _quality_section(table: dict, labels: str, plant: str = "kinematic",
                     skipped: dict | None = None) -> list[str]:
    lines = [f"## 2. Guidance quality, plant `{plant}`\n", f"Cells: {labels}.\n",
             *_loiter_table(table), *_line_table(table), *_route_table(table),
             *_smoothness_table(table)]
    if skipped:
        by_scenario: dict[str, list[str]] = {}
        reasons: dict[str, str] = {}
        for k, v in skipped.items():
            name, key = k.split("/", 1)
            by_scenario.setdefault(name, []).append(key)
            reasons[name] = v
        lines += ["Not flown (the airframe cannot fly the mission):\n",
                  *[f"- `{n}` ({', '.join(sorted(keys))}): {reasons[n]}"
                    for n, keys in by_scenario.items()], ""]
    return lines


AIRFRAME_ROWS: tuple[tuple[str, str, Callable[[dict], object], int], ...] = (
    ("loiter XT RMS 2nd half m", "loiter", _loiter_cell("xt_rms_second_half_m"), 1),
    ("loiter capture s", "loiter", _loiter_cell("capture_s"), 0),
    ("route overshoot max m", "route", lambda m: m.get("overshoot_max_m"), 0),
    ("waypoints missed", "route", lambda m: m["waypoints_total"] - m["waypoints_reached"], 0),
    ("reversals > 20 deg", "any", _smooth_cell("bank_reversals"), 0),
)
"""Rows of the airframes table: label, scenario kind it applies to, cell, decimals."""


def _airframes_section(plants: dict) -> list[str]:
    """Every scenario flown on more than one plant, the plants as columns."""
    names = [n for n in next(iter(plants.values())) if sum(
        1 for t in plants.values() if t.get(n)) > 1]
    if not names:
        return []
    cols = list(plants)
    lines = ["## 2b. Airframes side by side\n",
             f"Cells: {' / '.join(c.key for c in CONTROLLERS)} ('-' = not flown or not "
             "defined); columns: the plants.\n",
             "| scenario | metric | " + " | ".join(f"`{c}`" for c in cols) + " |",
             "|---|---|" + "---|" * len(cols)]
    for n in names:
        flights = [m for t in plants.values() for m in t.get(n, {}).values()]
        loiter = any("loiter" in m for m in flights)
        route = any(m["waypoints_total"] for m in flights)
        for label, kind, get, digits in AIRFRAME_ROWS:
            if (kind == "loiter" and not loiter) or (kind == "route" and not route):
                continue
            cells = [_side(plants[c], n, get, digits) if plants[c].get(n) else "-"
                     for c in cols]
            lines.append(f"| {n} | {label} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _bounds_section(bound: dict, labels: str) -> list[str]:
    lines = ["## 3. Bounds\n", f"| scenario | bounded | lower bound s | ratio ({labels}) | note |",
             "|---|---|---:|---|---|"]
    for n, b in bound.items():
        ratios = " / ".join(fmt(b["ratios"].get(c.key), 2) for c in CONTROLLERS)
        own = b.get("below_own_estimate") or []
        note = "; ".join(x for x in (
            b["note"], "below bound: " + ", ".join(b["below_bound"]) if b["below_bound"] else "",
            "below its own-switch estimate: " + ", ".join(own) if own else "") if x)
        lines.append(f"| {n} | {b['metric'].replace('_s', '')} | {b['bound_s']:.1f} | "
                     f"{ratios} | {note} |")
    return [*lines, ""]


def _values_section(title: str, section: dict) -> list[str]:
    """A section measured only on request (ROS, recording): its values or why not."""
    if not section.get("measured"):
        return [title, f"Not measured: {section.get('reason')}.\n"]
    return [title, "| quantity | value |", "|---|---:|",
            *(f"| {k} | {fmt(v, 2)} |" for k, v in section["values"].items()), ""]


def _goals_section(goals: list[dict]) -> list[str]:
    lines = ["## Goals\n", "| goal | controller | value | target | met | margin |",
             "|---|---|---:|---:|---|---:|"]
    for g in goals:
        met = "-" if g["met"] is None else ("met" if g["met"] else "**missed**")
        lines.append(f"| {g['goal']} | {g['controller']} | {fmt(g['value'], 2)} {g['unit']} | "
                     f"{g['sense']} {fmt(g['target'], 2)} | {met} | {fmt(g['margin'], 2)} |")
    return lines


def markdown(report: dict) -> str:
    """The report as markdown tables."""
    labels = " / ".join(c.key for c in CONTROLLERS)
    lines = _header(report["meta"])
    if report.get("compute"):
        lines += _compute_section(report["compute"])
    plants = report.get("plants") or {"kinematic": report["quality"]}
    for plant, table in plants.items():
        lines += _quality_section(table, labels, plant, (report.get("skipped") or {}).get(plant))
    if len(plants) > 1:
        lines += _airframes_section(plants)
    for plant, table in plants.items():
        lines += head_to_head_lines(table, plant)
    lines += _bounds_section(report["bounds"], labels)
    lines += _values_section("## 4. ROS\n", report["ros"])
    if "recording" in report:
        lines += _values_section("## 5. Recording\n", report["recording"])
    lines += _goals_section(report["goals"])
    return "\n".join(lines) + "\n"


def clean(obj):
    """``obj`` made JSON-ready: numpy scalars to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj

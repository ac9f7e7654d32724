"""``liepc-analyze BAG [BAG ...] --out DIR``: plots, metrics.json and summary.md of flights.

Each bag is read by :func:`liepc_guidance.bags.reader.read_bag`, its metrics computed by
:func:`liepc_guidance.core.metrics.compute_metrics` (the same function the offline simulator's
results go through), and the mission is rebuilt from the recorded ``mission/active`` (or
``mission``) document with the core's parser. Several bags are overlaid, one colour per
bag, the legend naming each bag (to compare parameter settings, as in the paper's
section V).

Outputs in DIR (matplotlib, Agg backend, no display needed):

- ``trajectory_top.png``: x-y track with the mission path and waypoints;
- ``trajectory_3d.png``: isometric 3D view;
- ``altitude.png``: altitude and reference altitude over time;
- ``tracking_error.png``: distance to the reference point and cross-track error, with the
  capture threshold;
- ``commands.png``: bank and flight-path-angle-rate commands, and the flight-path angle,
  with their bounds;
- ``prediction_interval.png``: the prediction interval h over time;
- ``timeline.png``: active leg and waypoint over time, with the mission events;
- ``metrics.json`` and ``summary.md``: per leg, time to capture, cross-track RMS and max,
  waypoints reached, bound violations (definitions in :mod:`liepc_guidance.core.metrics`).

Errors (not a bag, no odometry, corrupt or truncated storage, unwritable output) print one
line ``liepc-analyze: error: ...`` and exit with code 1; bad options exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: files only, no display

import matplotlib.pyplot as plt
import numpy as np

from liepc_guidance.bags.reader import BagError, RecordedFlight, read_bag
from liepc_guidance.core.metrics import (
    CAPTURE_THRESHOLD,
    Bounds,
    FlightMetrics,
    compute_metrics,
)
from liepc_guidance.core.mission import Mission, WaypointLeg
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.plan_geometry import mission_polylines

PLOTS = ("trajectory_top.png", "trajectory_3d.png", "altitude.png", "tracking_error.png",
         "commands.png", "prediction_interval.png", "timeline.png")
"""The PNG files every analysis writes."""

MAX_PLOT_POINTS = 20_000
"""Lines are decimated to at most this many points (metrics always use every sample)."""

DPI = 110


@dataclass
class Analysed:
    """One bag: the flight read from it, its mission and its metrics."""

    flight: RecordedFlight
    mission: Mission | None
    metrics: FlightMetrics
    colour: str


def _stride(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / MAX_PLOT_POINTS)))


def _labels(paths: Sequence[Path]) -> list[str]:
    """Legend names: the bag directory names, with parents added until they are unique."""
    paths = [p.resolve() for p in paths]
    for depth in range(1, 8):
        names = ["/".join(p.parts[-depth:]) for p in paths]
        if len(set(names)) == len(names):
            return names
    return [str(p) for p in paths]


def _new(rows: int = 1, height: float = 4.0, **kw: object) -> tuple:
    fig, axes = plt.subplots(rows, 1, figsize=(9, height * rows), squeeze=False, **kw)
    return fig, axes[:, 0]


def _save(fig: plt.Figure, out: Path, name: str) -> None:
    fig.tight_layout()
    fig.savefig(out / name, dpi=DPI)
    plt.close(fig)


def _missions(runs: list[Analysed]) -> list[tuple[Mission, np.ndarray]]:
    """Distinct missions (by document) with the start position of the first bag flying it."""
    seen, out = set(), []
    for run in runs:
        doc = run.flight.mission_document
        if run.mission is not None and doc not in seen:
            seen.add(doc)
            out.append((run.mission, run.flight.series.state[0]))
    return out


def plot_trajectory_top(runs: list[Analysed], out: Path) -> None:
    """Top view (x east, y north) of every flight with the mission path and waypoints."""
    fig, (ax,) = _new(height=8)
    for i, (mission, start) in enumerate(_missions(runs)):
        for j, line in enumerate(mission_polylines(mission, start)):
            ax.plot(line[:, 0], line[:, 1], "--", color="0.45", lw=1,
                    label="mission path" if i == j == 0 else None)
        wps = [leg.waypoints for leg in mission.legs if isinstance(leg, WaypointLeg)]
        if wps:
            pts = np.vstack(wps)
            ax.plot(pts[:, 0], pts[:, 1], "kx", ms=9, mew=2,
                    label="waypoints" if i == 0 else None)
    for run in runs:
        st = run.flight.odom_state[_stride(len(run.flight.odom_state))]
        ax.plot(st[:, 0], st[:, 1], color=run.colour, lw=1.4, label=run.flight.name)
        ax.plot(st[0, 0], st[0, 1], "o", color=run.colour, ms=6)
    ax.set(xlabel="x east (m)", ylabel="y north (m)", title="Trajectory, top view")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    _save(fig, out, "trajectory_top.png")


def plot_trajectory_3d(runs: list[Analysed], out: Path) -> None:
    """Isometric 3D view of the flights and the mission."""
    fig = plt.figure(figsize=(9, 8))
    ax = fig.add_subplot(projection="3d")
    for mission, start in _missions(runs):
        for line in mission_polylines(mission, start):
            ax.plot(line[:, 0], line[:, 1], line[:, 2], "--", color="0.45", lw=1)
        wps = [leg.waypoints for leg in mission.legs if isinstance(leg, WaypointLeg)]
        if wps:
            pts = np.vstack(wps)
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "kx", ms=8, mew=2)
    for run in runs:
        st = run.flight.odom_state[_stride(len(run.flight.odom_state))]
        ax.plot(st[:, 0], st[:, 1], st[:, 2], color=run.colour, lw=1.2, label=run.flight.name)
    ax.view_init(elev=math.degrees(math.atan(1 / math.sqrt(2))), azim=-45)  # isometric
    ax.set(xlabel="x east (m)", ylabel="y north (m)", zlabel="z up (m)",
           title="Trajectory, isometric view")
    ax.legend(loc="upper left", fontsize=8)
    _save(fig, out, "trajectory_3d.png")


def plot_altitude(runs: list[Analysed], out: Path) -> None:
    """Altitude and reference altitude over time."""
    fig, (ax,) = _new()
    for run in runs:
        f = run.flight
        sl = _stride(len(f.odom_t))
        ax.plot(f.odom_t[sl], f.odom_state[sl, 2], color=run.colour, label=f.name)
        s = f.series
        sl = _stride(len(s))
        ax.plot(s.t[sl], s.reference[sl, 2], ":", color=run.colour, lw=1,
                label=f"{f.name} reference")
    ax.set(xlabel="t (s)", ylabel="z (m)", title="Altitude")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, out, "altitude.png")


def plot_tracking_error(runs: list[Analysed], out: Path, threshold: float) -> None:
    """Distance to the reference point and cross-track error over time."""
    fig, axes = _new(2, sharex=True)
    for run in runs:
        s = run.flight.series
        sl = _stride(len(s))
        axes[0].plot(s.t[sl], s.point_error[sl], color=run.colour, label=s.name)
        axes[1].plot(s.t[sl], s.cross_track[sl], color=run.colour, label=s.name)
    for ax, what in zip(axes, ("distance to the reference point", "cross-track error"),
                        strict=True):
        ax.axhline(threshold, color="k", ls="--", lw=0.8, label=f"capture {threshold:g} m")
        ax.set(ylabel="m", title=what.capitalize())
        ax.set_yscale("symlog", linthresh=max(threshold, 1.0))  # linear below the threshold
        ax.set_ylim(bottom=0.0)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[1].set_xlabel("t (s)")
    _save(fig, out, "tracking_error.png")


def plot_commands(runs: list[Analysed], out: Path, bounds: Bounds) -> None:
    """Bank and path-rate commands and the flight-path angle, with their bounds."""
    fig, axes = _new(3, height=3.2, sharex=True)
    rows = (("bank", bounds.bank_max,
             "bank command, ROS sign as on /cmd (deg; + = right wing down)"),
            ("gamma_rate", bounds.gamma_rate_max, "flight-path-angle rate command (deg/s)"),
            ("gamma", bounds.gamma_max, "flight-path angle gamma (deg)"))
    for run in runs:
        s = run.flight.series
        sl = _stride(len(s))
        # The series keeps the paper's sign (+ = left turn); /cmd and RViz show the ROS sign.
        values = {"bank": -s.bank, "gamma_rate": s.gamma_rate, "gamma": s.state[:, 4]}
        for ax, (key, _, _) in zip(axes, rows, strict=True):
            ax.plot(s.t[sl], np.degrees(values[key][sl]), color=run.colour, lw=1, label=s.name)
    for ax, (_, bound, title) in zip(axes, rows, strict=True):
        for sign in (1, -1):
            ax.axhline(sign * math.degrees(bound), color="r", ls="--", lw=0.8,
                       label="bound" if sign == 1 else None)
        ax.set(title=title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    _save(fig, out, "commands.png")


def plot_prediction_interval(runs: list[Analysed], out: Path) -> None:
    """The prediction interval h in use over time."""
    fig, (ax,) = _new()
    for run in runs:
        s = run.flight.series
        sl = _stride(len(s))
        ax.plot(s.t[sl], s.h[sl], color=run.colour, label=s.name)
    ax.set(xlabel="t (s)", ylabel="h (s)", title="Prediction interval h")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, out, "prediction_interval.png")


def _events_at_same_time(events: list[tuple[float, str]],
                         window: float = 1e-9) -> list[tuple[float, str]]:
    """Events closer than ``window`` s merged into one label (else drawn over each other)."""
    merged: list[tuple[float, str]] = []
    for t, text in events:
        if merged and abs(merged[-1][0] - t) < window:
            merged[-1] = (t, f"{merged[-1][1]}; {text}")
        else:
            merged.append((t, text))
    return merged


def plot_timeline(runs: list[Analysed], out: Path) -> None:
    """Active leg and waypoint over time (from mission/status), with event markers."""
    fig, axes = _new(2, height=3.0, sharex=True)
    for run in runs:
        s = run.flight.series
        axes[0].step(s.t, s.leg, where="post", color=run.colour, label=s.name)
        axes[1].step(s.t, s.waypoint, where="post", color=run.colour, label=s.name)
        # A rotated 6 pt label is ~1.2 % of a 9 in wide axis: closer events share one.
        span = float(s.t[-1] - s.t[0]) if len(s.t) > 1 else 1.0
        for t, text in _events_at_same_time(s.events, window=0.012 * span)[:40]:
            axes[1].axvline(t, color=run.colour, ls=":", lw=0.7)
            axes[1].annotate(text, (t, 0), xytext=(2, 2), textcoords="offset points",
                             rotation=90, fontsize=6, color=run.colour, va="bottom")
    axes[0].set(ylabel="leg", title="Active leg")
    axes[1].set(ylabel="waypoint", xlabel="t (s)", title="Active waypoint (-1: none)")
    for ax in axes:
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    _save(fig, out, "timeline.png")


def _fmt(value: float | None, unit: str = "", digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}{unit}"


def summary_markdown(runs: list[Analysed]) -> str:
    """The per-bag, per-leg summary table (markdown)."""
    lines = ["# Flight summary", ""]
    for run in runs:
        m, f = run.metrics, run.flight
        lines += [f"## {f.name}", "",
                  f"- bag: `{f.path}`" + (f" (namespace `/{f.namespace}`)" if f.namespace else ""),
                  f"- mission: {run.mission.name or '(unnamed)'}" if run.mission
                  else "- mission: not recorded",
                  f"- {m.updates} control updates over {m.duration:.1f} s; "
                  + (f"mission completed at {m.finish_time:.2f} s" if m.completed
                     else "mission not completed"),
                  f"- waypoints reached: {m.waypoints_reached}; bound violations: "
                  f"{m.violations.total} (bank {m.violations.bank}, gamma rate "
                  f"{m.violations.gamma_rate}, gamma {m.violations.gamma})", ""]
        lines += ["| leg | kind | duration (s) | time to capture (s) | cross-track RMS (m) "
                  "| cross-track max (m) | waypoints reached | violations | completed |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for leg in m.legs:
            wps = (f"{leg.waypoints_reached}/{leg.waypoints_total}"
                   if leg.waypoints_total is not None else str(leg.waypoints_reached))
            lines.append(
                f"| {leg.leg} | {leg.kind} | {leg.duration:.1f} | "
                f"{_fmt(leg.time_to_capture, digits=2)} | {_fmt(leg.cross_track_rms, digits=2)} "
                f"| {_fmt(leg.cross_track_max, digits=2)} | {wps} | {leg.violations.total} | "
                f"{'yes' if leg.completed else 'no'} |")
        lines += ["", f"Capture: error below {m.capture_threshold:g} m until the leg ends "
                  "(cross-track on waypoint legs; on loiters the larger of the point error and "
                  "the cross-track); cross-track RMS and max after capture.", ""]
        lines += [f"- warning: {w}" for w in f.warnings]
        if f.warnings:
            lines.append("")
    return "\n".join(lines)


def analyze(bags: Sequence[str | Path], out: str | Path, namespace: str | None = None,
            bounds: Bounds | None = None, threshold: float = CAPTURE_THRESHOLD,
            progress: bool = True, params: ModelParams | None = None) -> dict:
    """Analyse ``bags`` into ``out`` (plots, metrics.json, summary.md); returns the metrics.

    Raises :class:`~liepc_guidance.bags.reader.BagError` for an unusable bag and
    ``OSError`` if ``out`` cannot be written.
    """
    params = params or ModelParams()
    bounds = bounds or Bounds.from_params(params)
    paths = [Path(b) for b in bags]
    labels = _labels(paths)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    runs = []
    for i, (path, label) in enumerate(zip(paths, labels, strict=True)):
        flight = read_bag(path, namespace, progress=progress, name=label)
        mission = flight.mission(params.min_turn_radius)
        if len(flight.series) == 0:
            raise BagError(f"{path}: no control updates")
        metrics = compute_metrics(flight.series, mission, bounds, threshold)
        runs.append(Analysed(flight, mission, metrics, colours[i % len(colours)]))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plot_trajectory_top(runs, out)
    plot_trajectory_3d(runs, out)
    plot_altitude(runs, out)
    plot_tracking_error(runs, out, threshold)
    plot_commands(runs, out, bounds)
    plot_prediction_interval(runs, out)
    plot_timeline(runs, out)
    report = {
        "capture_threshold": threshold,
        "bounds_deg": {"bank_max": math.degrees(bounds.bank_max),
                       "gamma_max": math.degrees(bounds.gamma_max),
                       "gamma_rate_max": math.degrees(bounds.gamma_rate_max)},
        "bags": [{"name": r.flight.name, "path": str(r.flight.path),
                  "namespace": r.flight.namespace, "topic_counts": r.flight.topic_counts,
                  "mission": r.mission.name if r.mission else None,
                  "warnings": r.flight.warnings, "metrics": r.metrics.to_dict()} for r in runs],
    }
    (out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    (out / "summary.md").write_text(summary_markdown(runs) + "\n", encoding="utf-8")
    return report


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Command-line options of ``liepc-analyze``."""
    p = ModelParams()
    parser = argparse.ArgumentParser(
        prog="liepc-analyze",
        description="Plots, metrics.json and summary.md of recorded flights (rosbag2 bags).",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog="""\
exit codes:
  0  report written
  1  a bag cannot be read (the reason is printed) or the output cannot be written
  2  invalid options

examples:
  liepc-analyze runs/20261212-051000/bag --out runs/20261212-051000/report
  liepc-analyze runs/*/bag --out runs/compare          # several bags overlaid
  liepc-analyze runs/x/bag --out runs/x/report --foxglove runs/x/foxglove   # open in Foxglove
""")
    parser.add_argument("bags", nargs="+", metavar="BAG",
                        help="bag directories (or .mcap/.db3 files); several are overlaid")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--namespace", default=None,
                        help="vehicle namespace (default: the bag's only .../odom topic)")
    parser.add_argument("--capture-threshold", type=float, default=CAPTURE_THRESHOLD,
                        metavar="M", help=f"capture threshold, m (default {CAPTURE_THRESHOLD:g})")
    parser.add_argument("--bank-max-deg", type=float, default=math.degrees(p.bank_max))
    parser.add_argument("--gamma-max-deg", type=float, default=math.degrees(p.gamma_max))
    parser.add_argument("--gamma-rate-max-deg", type=float,
                        default=math.degrees(p.gamma_rate_max))
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--foxglove", metavar="OUT_BAG", default=None,
                        help="also write a copy of the (single) bag with /tf, mission/plan, "
                             "mission/markers and NavSatFix added, zstd-compressed MCAP")
    parser.add_argument("--origin", nargs=3, type=float, metavar=("LAT", "LON", "ALT"),
                        help="geodetic origin of the map frame for --foxglove's NavSatFix "
                             "(default: the mission's origin)")
    args = parser.parse_args(list(argv))
    values = (args.capture_threshold, args.bank_max_deg, args.gamma_max_deg,
              args.gamma_rate_max_deg)
    if not all(math.isfinite(v) and v > 0 for v in values):
        parser.error("thresholds and bounds must be positive numbers")
    if args.foxglove and len(args.bags) != 1:
        parser.error("--foxglove copies one bag: give exactly one BAG")
    return args


def _foxglove(args: argparse.Namespace) -> None:
    """The --foxglove copy of the bag."""
    from liepc_guidance.bags.foxglove import write_foxglove_copy
    from liepc_guidance.core.geodetic import Origin

    copy = write_foxglove_copy(args.bags[0], args.foxglove,
                               Origin(*args.origin) if args.origin else None,
                               math.radians(args.bank_max_deg))
    added = ", ".join(f"{t} ({n})" for t, n in sorted(copy.added.items()))
    print(f"liepc-analyze: Foxglove copy {copy.path} ({copy.copied} messages copied; "
          f"added {added})")
    for note in copy.notes:
        print(f"liepc-analyze: note: {note}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``liepc-analyze``; returns the exit code."""
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    bounds = Bounds(math.radians(args.bank_max_deg), math.radians(args.gamma_max_deg),
                    math.radians(args.gamma_rate_max_deg))
    try:
        analyze(args.bags, args.out, args.namespace, bounds, args.capture_threshold,
                progress=not args.no_progress)
        if args.foxglove:
            _foxglove(args)
    except BagError as exc:
        print(f"liepc-analyze: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"liepc-analyze: error: cannot write {args.out}: {exc}", file=sys.stderr)
        return 1
    print(f"liepc-analyze: report in {Path(args.out).resolve()} "
          f"({len(PLOTS)} plots, metrics.json, summary.md)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Figures of the paper reproduction, one PNG per paper figure (matplotlib, Agg).

Figure numbers follow the paper (Carloni & Bousson, 2008); file names say what each
shows, e.g. ``fig24_h_study.png``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from liepc_guidance.tools.simulator import SimResult

Figure = Callable[[plt.Figure], None]


def _save(fig: plt.Figure, out: Path, name: str, names: list[str]) -> None:
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    names.append(name)


def _tracking(r: SimResult) -> np.ndarray:
    return np.isfinite(r.cross_track)


def _top(ax: plt.Axes, results: list[tuple[str, SimResult]], reference: bool = True) -> None:
    for label, r in results:
        ax.plot(r.state[:, 0], r.state[:, 1], label=label)
    if reference and results:
        r = results[0][1]
        ok = _tracking(r)
        ax.plot(r.reference[ok, 0], r.reference[ok, 1], "k:", lw=0.8, label="reference")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def _iso(fig: plt.Figure, r: SimResult, mask: np.ndarray | None = None) -> None:
    ax = fig.add_subplot(projection="3d")
    s = r.state if mask is None else r.state[mask]
    ax.plot(s[:, 0], s[:, 1], s[:, 2])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=25, azim=-60)


def _series(ax: plt.Axes, results: list[tuple[str, SimResult]], field: str, scale: float,
            ylabel: str, mask: Callable[[SimResult], np.ndarray] | None = None) -> None:
    for label, r in results:
        m = mask(r) if mask else np.ones(len(r.t), dtype=bool)
        ax.plot(r.t[m], getattr(r, field)[m] * scale, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if len(results) > 1:
        ax.legend(fontsize=8)


def _single(out: Path, names: list[str], name: str, draw: Callable[[plt.Axes], None],
            title: str) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    draw(ax)
    ax.set_title(title)
    _save(fig, out, name, names)


def _study(out: Path, names: list[str], name: str, runs: list, title: str) -> None:
    cols = 4
    rows = int(np.ceil(len(runs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(14, 3.2 * rows), sharex=True)
    for ax, run in zip(np.ravel(axes), runs, strict=False):
        r = run.result
        ok = _tracking(r)
        ax.plot(r.t[ok], r.cross_track[ok], label="cross-track")
        ax.plot(r.t[ok], r.point_error[ok], label="to reference point", alpha=0.7)
        ax.axhline(20.0, color="k", lw=0.6, ls=":")
        ax.set_ylim(0, 100)
        ax.set_title(run.title)
        ax.grid(True, alpha=0.3)
    for ax in np.ravel(axes)[len(runs):]:
        ax.set_visible(False)
    np.ravel(axes)[0].legend(fontsize=7)
    fig.suptitle(title)
    _save(fig, out, name, names)


def write_all(runs: dict, studies: dict, out: Path) -> list[str]:
    """Write every figure to ``out``; return the file names."""
    names: list[str] = []
    deg = float(np.degrees(1.0))
    loiter = [(r.title, r.result) for r in (runs["loiter_constant_h"], runs["loiter_adaptive_h"])]
    _single(out, names, "fig02_loiter_top.png", lambda ax: _top(ax, loiter),
            "Planar loiter R = 1000 m: top view")
    _single(out, names, "fig03_loiter_error.png",
            lambda ax: _series(ax, loiter, "cross_track", 1.0, "cross-track error (m)",
                               _tracking), "Planar loiter: tracking error")
    _single(out, names, "fig03b_loiter_control.png",
            lambda ax: _series(ax, loiter, "bank", deg, "bank phi (deg)"),
            "Planar loiter: control history")
    _single(out, names, "fig04_h_trend.png",
            lambda ax: _series(ax, loiter[1:], "h", 1.0, "h (s)"),
            "Adaptive time-step: h trend (controller I)")
    single = [(r.title, r.result) for k, r in runs.items() if k.startswith("waypoint_h")]
    _single(out, names, "fig05_waypoint_tracking.png", lambda ax: _top(ax, single, False),
            "Single waypoint (500, 1000) for several h")
    _single(out, names, "fig06_waypoint_control.png",
            lambda ax: _series(ax, single, "bank", deg, "bank phi (deg)"),
            "Single waypoint: control history")
    for key, fig_top, fig_u in (("route_acceptance", "fig07_route_top.png",
                                 "fig08_route_control.png"),
                                ("route_variable_range", "fig09_route_variable_range_top.png",
                                 "fig10_route_variable_range_control.png")):
        run = [(runs[key].title, runs[key].result)]
        _single(out, names, fig_top, lambda ax, run=run: _top(ax, run, False), run[0][0])
        _single(out, names, fig_u, lambda ax, run=run: _series(ax, run, "bank", deg,
                                                               "bank phi (deg)"),
                run[0][0] + ": control history")
    climb = runs["climb_3d"].result
    fig = plt.figure(figsize=(7, 6))
    _iso(fig, climb)
    fig.suptitle("3D climb: isometric view")
    _save(fig, out, "fig11_climb_iso.png", names)
    climb_l = [("climb", climb)]
    _single(out, names, "fig12_climb_top.png", lambda ax: _top(ax, climb_l, False),
            "3D climb: top view")
    _single(out, names, "fig13_climb_u1.png",
            lambda ax: _series(ax, climb_l, "bank", deg, "bank phi (deg)"), "3D climb: u1")
    _single(out, names, "fig14_climb_u2.png",
            lambda ax: _series(ax, climb_l, "gamma_rate", deg, "gamma rate u2 (deg/s)"),
            "3D climb: u2")
    _mission_figures(runs["mission"].result, out, names, deg)
    _study(out, names, "fig24_h_study.png", studies["h"],
           "Fig. 24: loiter error for several h (Q = diag(1, 1, 0.01 h^2), R = 1)")
    _study(out, names, "fig25_c_study.png", studies["c"],
           "Fig. 25: loiter error for Q = diag(1, 1, c h^2), h = 0.5 s")
    return names


def _mission_figures(r: SimResult, out: Path, names: list[str], deg: float) -> None:
    phases = (("climb", 0, ("fig15", "fig16", "fig17", "fig18", "fig19")),
              ("loiter", 1, ("fig20", None, "fig21", "fig22", "fig23")))
    for phase, leg, (iso, top, alt, u1, u2) in phases:
        mask = r.leg == leg
        sub = SimResult(**{k: getattr(r, k)[mask] for k in
                           ("t", "state", "reference", "bank", "gamma_rate", "h",
                            "point_error", "cross_track", "leg", "waypoint")})
        one = [(phase, sub)]
        fig = plt.figure(figsize=(7, 6))
        _iso(fig, sub)
        fig.suptitle(f"Mission {phase}: isometric view")
        _save(fig, out, f"{iso}_mission_{phase}_iso.png", names)
        if top:
            _single(out, names, f"{top}_mission_{phase}_top.png",
                    lambda ax, one=one: _top(ax, one, False), f"Mission {phase}: top view")
        _single(out, names, f"{alt}_mission_{phase}_altitude.png",
                lambda ax, sub=sub: (ax.plot(sub.t, sub.state[:, 2]), ax.set_xlabel("t (s)"),
                                     ax.set_ylabel("z (m)"), ax.grid(True, alpha=0.3)),
                f"Mission {phase}: altitude")
        _single(out, names, f"{u1}_mission_{phase}_u1.png",
                lambda ax, one=one: _series(ax, one, "bank", deg, "bank phi (deg)"),
                f"Mission {phase}: u1")
        _single(out, names, f"{u2}_mission_{phase}_u2.png",
                lambda ax, one=one: _series(ax, one, "gamma_rate", deg, "u2 (deg/s)"),
                f"Mission {phase}: u2")

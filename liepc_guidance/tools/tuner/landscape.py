"""The cost landscape over h and c (the paper's Fig. 24/25 study) and its plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from liepc_guidance.tools.tuner.evaluation import Evaluator
from liepc_guidance.tools.tuner.objective import (
    mean_cost,
)


def landscape(evaluator: Evaluator, best: dict, base: list[dict], weights: dict[str, float],
              h_values: np.ndarray, c_values: np.ndarray) -> np.ndarray:
    """Cost over a grid of h (rows) and c = c_psi (columns), the rest at ``best``."""
    cands = []
    for h in h_values:
        for c in c_values:
            cand = dict(best, h=float(h), loiter_h=float(h), c_psi=float(c))
            cand["h_min"] = min(cand["h_min"], float(h))
            cand["h_max"] = max(cand["h_max"], float(h))
            cands.append(cand)
    evaluator.start_bar(len(cands), "landscape")
    costs = [mean_cost(m, base, weights) for m in evaluator.map(cands)]
    return np.array(costs).reshape(len(h_values), len(c_values))


def _log_edges(values: np.ndarray) -> np.ndarray:
    """Cell edges of geometrically spaced grid values (geometric midpoints)."""
    v = np.asarray(values, dtype=float)
    mid = np.sqrt(v[:-1] * v[1:])
    return np.concatenate(([v[0] ** 2 / mid[0]], mid, [v[-1] ** 2 / mid[-1]]))


def plot_landscape(path: Path, h_values: np.ndarray, c_values: np.ndarray, grid: np.ndarray,
                   best: dict, paper: dict, title: str) -> None:
    """Write the cost landscape as a PNG (log colour scale; best and paper marked)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    finite = grid[np.isfinite(grid)]
    shown = np.where(np.isfinite(grid), grid, np.nan)
    fig, ax = plt.subplots(figsize=(7.5, 5.5), layout="constrained")
    norm = LogNorm(vmin=max(finite.min(), 1e-3), vmax=max(finite.max(), finite.min() * 1.01)) \
        if len(finite) else None
    mesh = ax.pcolormesh(_log_edges(c_values), _log_edges(h_values), shown, shading="flat",
                         cmap="viridis_r", norm=norm)
    fig.colorbar(mesh, ax=ax, label="cost (paper's parameters = 1)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("c  (heading weight Q_psi = c h^2)")
    ax.set_ylabel("h  (prediction interval, s)")
    ax.plot(paper["c_psi"], paper["h"], "s", color="red", ms=9, label="paper")
    ax.plot(best["c_psi"], best["h"], "*", color="white", mec="black", ms=15, label="tuned")
    for i, h in enumerate(h_values):
        for j, c in enumerate(c_values):
            if np.isfinite(grid[i, j]):
                ax.text(c, h, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color="black")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _grid_axes(grid: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """h values (the paper's Fig. 24 range, a bit wider) and c values of the landscape."""
    return np.geomspace(0.1, 1.6, grid[0]), np.geomspace(0.01, 10.0, grid[1])

"""The search: a Latin hypercube, then a coordinate pattern search from the best point."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from liepc_guidance.tools.tuner.evaluation import Evaluator
from liepc_guidance.tools.tuner.objective import mean_cost
from liepc_guidance.tools.tuner.space import DIMS, Dim, normalise


@dataclass
class SearchResult:
    """Outcome of :func:`search`."""

    best: dict
    best_cost: float
    start_cost: float
    evaluations: int
    history: list[tuple[dict, float]] = field(default_factory=list)


def latin_hypercube(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points in [0, 1]^d, one per row and per stratum of every coordinate."""
    strata = np.tile(np.arange(n), (d, 1))
    perm = rng.permuted(strata, axis=1).T
    return (perm + rng.uniform(size=(n, d))) / n


@dataclass
class _Budgeted:
    """Evaluates unit-cube points as candidates around ``start`` until the budget is spent."""

    evaluator: Evaluator
    start: dict
    dims: list[Dim]
    base: list[dict]
    weights: dict[str, float]
    budget: int
    history: list[tuple[dict, float]] = field(default_factory=list)

    def candidate(self, u: np.ndarray) -> dict:
        """The candidate at ``u`` (the searched parameters from u, the rest from start)."""
        cand = dict(self.start)
        cand.update({d.name: d.from_unit(float(x)) for d, x in zip(self.dims, u, strict=True)})
        return normalise(cand)

    def run(self, points: list[np.ndarray]) -> list[float]:
        """Costs of as many of ``points`` as the budget allows (possibly none)."""
        points = points[:max(0, self.budget - len(self.history))]
        cands = [self.candidate(u) for u in points]
        costs = [mean_cost(m, self.base, self.weights) for m in self.evaluator.map(cands)]
        self.history.extend(zip(cands, costs, strict=True))
        return costs

    @property
    def spent(self) -> bool:
        """True once ``budget`` candidates were evaluated."""
        return len(self.history) >= self.budget


def _moves(best_u: np.ndarray, step: float) -> list[np.ndarray]:
    """Each coordinate moved up and down by ``step`` (clipped; no-op moves left out)."""
    moves = []
    for i in range(len(best_u)):
        for sign in (1.0, -1.0):
            u = best_u.copy()
            u[i] = min(max(u[i] + sign * step, 0.0), 1.0)
            if not np.array_equal(u, best_u):
                moves.append(u)
    return moves


def _pattern_search(runner: _Budgeted, best_u: np.ndarray, best_cost: float,
                    min_step: float) -> None:
    """Coordinate pattern search from ``best_u``; the step halves when no move improves."""
    step = 0.25
    while runner.dims and step >= min_step and not runner.spent:
        moves = _moves(best_u, step)
        costs = runner.run(moves)
        if not costs:
            break
        j = int(np.argmin(costs))
        if costs[j] < best_cost:
            best_u, best_cost = moves[j], costs[j]
        else:
            step /= 2.0


def search(evaluator: Evaluator, start: dict, names: list[str], base: list[dict],
           weights: dict[str, float], samples: int = 24, budget: int = 80,
           seed: int = 0, min_step: float = 1.0 / 32.0) -> SearchResult:
    """Latin hypercube + coordinate pattern search over ``names`` from ``start``.

    ``base`` are the paper's metrics per scenario (the cost's reference). Returns the
    best candidate found within ``budget`` evaluations (the start included).
    """
    dims = [DIMS[n] for n in names]
    rng = np.random.default_rng(seed)
    runner = _Budgeted(evaluator, start, dims, base, weights, budget)
    x = np.array([d.to_unit(start[d.name]) for d in dims])
    evaluator.start_bar(budget, "tuning")
    start_cost = runner.run([x])[0]
    best_u, best_cost = x, start_cost
    lhs = list(latin_hypercube(max(0, samples), len(dims), rng)) if dims else []
    for u, c in zip(lhs, runner.run(lhs), strict=False):
        if c < best_cost:
            best_u, best_cost = u, c
    _pattern_search(runner, best_u, best_cost, min_step)
    best = min(runner.history, key=lambda item: item[1])
    return SearchResult(best=best[0], best_cost=best[1], start_cost=start_cost,
                        evaluations=len(runner.history), history=runner.history)

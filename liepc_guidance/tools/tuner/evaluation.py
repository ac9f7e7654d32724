"""Evaluation of candidates, one by one or in parallel worker processes.

:func:`evaluate` flies one candidate on a list of scenarios (a picklable job);
:class:`Evaluator` runs such jobs in a process pool with a progress bar.
"""

from __future__ import annotations

import copy
import math
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
from tqdm import tqdm

from liepc_guidance.tools.scenarios import (
    Scenario,
    best_config,
    paper_config,
)
from liepc_guidance.tools.tuner.objective import (
    METRICS,
    Settings,
    fly,
)
from liepc_guidance.tools.tuner.space import (
    config_for,
)


def evaluate(job: tuple[dict | str, list[Scenario], Settings]) -> list[dict]:
    """Metrics of one candidate on every scenario.

    The candidate is a parameter dict, ``"paper"`` (:func:`scenarios.paper_config`) or
    ``"defaults"`` (the project defaults, :func:`scenarios.best_config`). A scenario
    whose flight raises scores infinite metrics (never a crash of the run).
    """
    cand, scens, settings = job
    if cand == "paper":
        config = paper_config(settings.model)
    elif cand == "defaults":
        config = best_config(settings.model)
    else:
        config = config_for(cand, settings.model, settings.wind_estimation)
    out = []
    for scenario in scens:
        try:
            out.append(fly(copy.deepcopy(config), scenario, settings))
        except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
            out.append({k: math.inf for k in METRICS}
                       | {"completed": False, "missed_waypoints": 0, "h_min_seen": math.nan,
                          "h_max_seen": math.nan, "error": str(exc)})
    return out


class Evaluator:
    """Flies candidates (in parallel when ``jobs > 1``) with a progress bar."""

    def __init__(self, scens: list[Scenario], settings: Settings, jobs: int,
                 progress: bool = True) -> None:
        self.scenarios = scens
        self.settings = settings
        self.jobs = max(1, jobs)
        self.progress = progress
        self._pool = ProcessPoolExecutor(self.jobs) if self.jobs > 1 else None
        self.bar = None
        self.count = 0

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the workers (cancelling what has not started) and the progress bar."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def start_bar(self, total: int, desc: str) -> None:
        """(Re)start the progress bar for ``total`` candidate evaluations."""
        if self.bar is not None:
            self.bar.close()
        self.bar = tqdm(total=total, desc=desc, unit="cand", disable=not self.progress,
                        file=sys.stderr, dynamic_ncols=True)

    def map(self, cands: list[dict | str],
            scens: list[Scenario] | None = None) -> list[list[dict]]:
        """Metrics of each candidate, in order."""
        scens = scens or self.scenarios
        jobs = [(c, scens, self.settings) for c in cands]
        results: list[list[dict] | None] = [None] * len(jobs)
        if self._pool is None:
            for i, job in enumerate(jobs):
                results[i] = evaluate(job)
                self._tick()
        else:
            futures = {self._pool.submit(evaluate, job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                self._tick()
        return results

    def _tick(self) -> None:
        self.count += 1
        if self.bar is not None:
            self.bar.update(1)

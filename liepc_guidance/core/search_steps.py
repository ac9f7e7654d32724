"""A search run in control steps: a generator that counts its evaluations (issue 13).

A planned turn's search (core.turnaround ``plan_search``) costs 5-30 ms CPU on the loaded
2-core machine, over the 20 ms control period. Written as a generator it yields, after
every evaluation, how many evaluations it did (a batch of Dubins words, a path walked for
its overshoot), and returns its result: a caller runs it whole (:func:`finish`) or a few
evaluations per control step (:func:`advance`; core.staged_turn, the loiter join
replans). The count is of work, not of time, so a stepped search is deterministic: the
same result, in the same step, on any computer.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import TypeVar

T = TypeVar("T")

Steps = Generator[int, None, T]
"""A search run in steps: it yields the evaluations done since its last yield (>= 1) and
returns its result."""

MOVES_PER_EVALUATION = 16
"""A path walked for its overshoot counts one evaluation per this many moves, and one
more (a plain path: 1-3 moves, 0.04 ms CPU here; a ramped one: 30-60 moves, 0.11-0.15 ms)."""

REACH_EVALUATIONS = 8
"""Evaluations one ``turn_reach.reach_overshoot`` counts for, per :func:`walk_evaluations`
(it samples the path every 2 m: 0.3 ms CPU for a plain path, 1.4 ms for a ramped one)."""


def walk_evaluations(moves: list[tuple]) -> int:
    """Evaluations a walk of ``moves`` (a path's moves) counts for (``MOVES_PER_EVALUATION``)."""
    return 1 + len(moves) // MOVES_PER_EVALUATION


def advance(search: Steps[T], budget: float) -> tuple[bool, T | None, int]:
    """Run ``search`` until ``budget`` evaluations are reached (the last may go beyond it).

    Returns (done, its result once done else None, the evaluations run now).
    """
    used = 0
    try:
        while used < budget:
            used += next(search)
    except StopIteration as done:
        return True, done.value, used
    return False, None, used


def finish(search: Steps[T]) -> T:
    """The result of ``search`` run to its end at once."""
    return advance(search, math.inf)[1]

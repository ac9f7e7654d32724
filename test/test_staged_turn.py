"""A turn search spread over control steps (core/staged_turn.py, Guidance._plan_stage; issue 13).

A planned turn's search (plain, and with a roll lag ramped: 5-30 ms CPU each) ran whole in
one control step, over the 20 ms period. Pinned here, by counting the search's evaluations
(Dubins word batches and path walks, not time): no ``Guidance.start`` or ``Guidance.step``
runs more than ``STEP_EVALUATIONS`` of them (main 82a0643 ran up to 491 in one step), and
the stepped search chooses as the whole search at once (main's plain, then ramped).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from liepc_guidance.core import staged_turn, turnaround
from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.planned_turn import PlannedTurn
from liepc_guidance.core.turnaround import TurnGeometry, scored_plan
from liepc_guidance.core.turnaround_ramps import Ramps
from liepc_guidance.core.waypoint_reference import WaypointReference
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench import quality


def _shape(path) -> list[tuple[float, float]]:
    return [(seg.length, seg.kappa) for seg in path.segments]


class _Evaluations:
    """The turn searches' evaluations per ``Guidance.start`` / ``Guidance.step``.

    Counted at the functions themselves (one batch of Dubins words, one path walked for
    its overshoot, one turn towards the waypoint after), not at the search's own count.
    """

    def __init__(self) -> None:
        self.steps: list[int] = []
        self.current = 0

    def counting(self, function):
        def counted(*args, **kwargs):
            self.current += 1
            return function(*args, **kwargs)
        return counted

    def wrap(self, method):
        def step(guidance, *args, **kwargs):
            self.current = 0
            out = method(guidance, *args, **kwargs)
            self.steps.append(self.current)
            return out
        return step


@pytest.mark.parametrize("name", ["route_sharp_wind", "route_sharp", "hairpin_175",
                                  "short_legs"])
def test_no_control_step_runs_more_than_its_share_of_a_search(monkeypatch, name):
    counts = _Evaluations()
    for function in ("_words", "overshoot", "_toward", "reach_overshoot"):
        monkeypatch.setattr(turnaround, function,
                            counts.counting(getattr(turnaround, function)))
    monkeypatch.setattr(Guidance, "step", counts.wrap(Guidance.step))
    monkeypatch.setattr(Guidance, "start", counts.wrap(Guidance.start))
    controller = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    quality.fly(scenarios.select([name])[0], controller)
    assert max(counts.steps) <= staged_turn.STEP_EVALUATIONS
    # The searches ran (over several steps each, in the sharp turns).
    assert sum(counts.steps) > 3 * staged_turn.STEP_EVALUATIONS


def _staged(search: staged_turn.TurnSearch, budget: int):
    for _ in range(100000):
        done, target, used = search.run(budget)
        assert used >= 1 or done
        if done:
            return target
    raise AssertionError("the search did not end")


def test_the_stepped_search_chooses_as_the_whole_search_in_one_step():
    ref = WaypointReference(np.array([2000.0, 0.0, 100.0]), np.array([0.0, 0.0, 100.0]),
                            0.2, 60.0)
    rng = np.random.default_rng(3)
    rho, checked = 530.0, 0
    for _ in range(12):
        target = np.array([2000.0, 0.0, 100.0])
        after = target + rng.uniform(-1500.0, 1500.0, 3) * [1.0, 1.0, 0.0]
        geo = TurnGeometry(target, np.array([0.0, 0.0, 100.0]), None, after,
                           np.array([0.0, 0.0, 100.0]), True, join=False,
                           reach=float(rng.choice([0.0, 60.0])))
        pose = (float(rng.uniform(400.0, 1200.0)), float(rng.uniform(-300.0, 300.0)),
                float(rng.uniform(-0.6, 0.6)))
        ramps = Ramps(rho, float(rng.uniform(100.0, 400.0)), float(rng.choice([-1, 0, 1])))
        # Main 82a0643's choice: plain, then ramped limited by its cost plus the allowance.
        cost, plain = scored_plan(pose, geo, rho)
        limit = cost + staged_turn.RAMP_COST_ALLOWANCE * ramps.transition
        ramped = scored_plan(pose, geo, rho, ramps, limit)[1] if plain is not None else None
        expected = ramped or plain
        for budget in (1, 7, staged_turn.STEP_EVALUATIONS, 10**9):
            final = _staged(staged_turn.TurnSearch(pose, geo, rho, ramps, ref, 60.0), budget)
            if expected is None:
                assert final is ref
                continue
            assert isinstance(final, PlannedTurn) and final.waypoint is ref
            assert _shape(final.plan) == _shape(expected)
        plain_only = _staged(staged_turn.TurnSearch(pose, geo, rho, None, ref, 60.0), 5)
        assert (plain_only is ref if plain is None else _shape(plain_only.plan) == _shape(plain))
        checked += expected is not None
    assert checked >= 6


def test_a_search_counts_every_evaluation_once():
    geo = TurnGeometry(np.array([2000.0, 0.0, 100.0]), np.array([0.0, 0.0, 100.0]), None,
                       np.array([500.0, 300.0, 100.0]), np.array([0.0, 0.0, 100.0]), True,
                       join=False)
    pose = (900.0, 50.0, 0.1)
    whole = list(turnaround.plan_search(pose, geo, 530.0))
    assert all(isinstance(n, int) and n >= 1 for n in whole)
    search = staged_turn.TurnSearch(pose, geo, 530.0, None, None, 60.0)
    runs = []
    while True:
        done, _, used = search.run(10)
        runs.append(used)
        if done:
            break
    assert sum(runs) == sum(whole) == search.evaluations
    assert len(runs) > 1 and max(runs) < 10 + max(whole)
    assert math.isfinite(scored_plan(pose, geo, 530.0)[0])

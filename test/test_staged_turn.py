"""One turn search per control step (core/staged_turn.py, Guidance._plan_stage; issue 13).

A planned turn with a roll lag is searched plain and ramped; the two searches (7-16 ms CPU
each) ran in one step, over the 20 ms period. Pinned here: no ``Guidance.start`` or
``Guidance.step`` runs more than one ``scored_plan``, in flights that plan ramped turns
(the ramped search in the step after the plain one), and the ramped search keeps the plain
plan's pose, ramps and limit: the plans are those of both searches in one step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import liepc_guidance.core.guidance as guidance_module
from liepc_guidance.core import staged_turn
from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.planned_turn import PlannedTurn
from liepc_guidance.core.turnaround import TurnGeometry, scored_plan
from liepc_guidance.core.turnaround_ramps import Ramps
from liepc_guidance.core.waypoint_reference import WaypointReference
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench import quality


def _shape(path) -> list[tuple[float, float]]:
    return [(seg.length, seg.kappa) for seg in path.segments]


class _Searches:
    """``scored_plan`` calls per ``Guidance.start`` / ``Guidance.step``: (ramped?, ...)."""

    def __init__(self) -> None:
        self.steps: list[list[bool]] = []
        self.current: list[bool] = []

    def search(self, pose, geo, rho, ramps=None, limit=math.inf):
        self.current.append(ramps is not None)
        return scored_plan(pose, geo, rho, ramps, limit)

    def wrap(self, method):
        def counted(guidance, *args, **kwargs):
            self.current = []
            out = method(guidance, *args, **kwargs)
            self.steps.append(self.current)
            return out
        return counted


@pytest.mark.parametrize("name", ["route_sharp_wind", "hairpin_175", "short_legs"])
def test_no_control_step_searches_more_than_one_plan(monkeypatch, name):
    searches = _Searches()
    monkeypatch.setattr(guidance_module, "scored_plan", searches.search)
    monkeypatch.setattr(staged_turn, "scored_plan", searches.search)
    monkeypatch.setattr(Guidance, "step", searches.wrap(Guidance.step))
    monkeypatch.setattr(Guidance, "start", searches.wrap(Guidance.start))
    controller = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    quality.fly(scenarios.select([name])[0], controller)
    per_step = [len(s) for s in searches.steps]
    assert max(per_step) == 1
    ramped = [k for k, s in enumerate(searches.steps) if s == [True]]
    assert all(searches.steps[k - 1] == [False] for k in ramped)
    if name == "route_sharp_wind":
        # Its lag ramps the turns: main searched both in one step, three times.
        assert len(ramped) == 3


def test_the_staged_searches_choose_as_both_searches_in_one_step():
    ref = WaypointReference(np.array([2000.0, 0.0, 100.0]), np.array([0.0, 0.0, 100.0]),
                            0.2, 60.0)
    rng = np.random.default_rng(3)
    rho, checked = 530.0, 0
    for _ in range(12):
        target = np.array([2000.0, 0.0, 100.0])
        after = target + rng.uniform(-1500.0, 1500.0, 3) * [1.0, 1.0, 0.0]
        geo = TurnGeometry(target, np.array([0.0, 0.0, 100.0]), None, after,
                           np.array([0.0, 0.0, 100.0]), True, join=False)
        pose = (float(rng.uniform(400.0, 1200.0)), float(rng.uniform(-300.0, 300.0)),
                float(rng.uniform(-0.6, 0.6)))
        ramps = Ramps(rho, float(rng.uniform(100.0, 400.0)), float(rng.choice([-1, 0, 1])))
        # Main 83f93e2's one step: plain, then ramped limited by its cost plus allowance.
        cost, plain = scored_plan(pose, geo, rho)
        limit = cost + staged_turn.RAMP_COST_ALLOWANCE * ramps.transition
        ramped = scored_plan(pose, geo, rho, ramps, limit)[1] if plain is not None else None
        expected = ramped or plain
        check = staged_turn.plain_first(pose, geo, ramps, ref, 60.0)
        if plain is None:
            assert check is None
            continue
        assert check.plain.waypoint is ref   # the leg's reference, flown meanwhile
        final = staged_turn.ramped_check(check)
        assert isinstance(final, PlannedTurn) and final.waypoint is ref
        assert _shape(final.plan) == _shape(expected)
        checked += 1
    assert checked >= 6

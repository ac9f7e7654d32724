"""The lean control step flies as the step did before it was made lean (issue 17).

The commands of five flights were recorded from the tree before the control step was
optimised (main bc4391e; main a62b049 flies them the same): three benchmark scenarios offline
(``tools.bench.quality.fly``: a Dubins loiter entry and a waypoint route in wind with a
roll lag, a 3D climb in wind) and the flights of the control-step micro-benchmark
(``tools.bench.control_step``: bytes -> supervisor -> bytes with the node's defaults, 3D;
its ``turnarounds`` flight was recorded with main 234ba3e's turn planner, before the
planner was pruned; all of the micro-benchmark's flights re-recorded on branch smooth10,
whose virtual roll lag ``command_lag`` changes the default aircraft's commands on purpose).
Every 4th command must be the same to 1e-9 (rad, rad/s): the optimisations change the
arithmetic's order, never the law.

A change that is meant to change flights re-records the file and says so in its commit:
    python test/test_step_equivalence.py --record
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench import control_step, quality

REFERENCE = Path(__file__).parent / "data" / "step_reference.npz"
EVERY = 4
"""Every EVERY-th command is kept (a difference carries on into the following ones)."""
SCENARIOS = {"loiter_outside_wind": 90.0, "waypoints_three_wind": 120.0,
             "climb_3d_wind": 120.0}
"""Benchmark scenarios flown offline with LiePC (our defaults), simulated s."""


def _scenario_commands(name: str, seconds: float) -> np.ndarray:
    scenario = replace(scenarios.select([name])[0], t_max=seconds)
    controller = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    _, result, _ = quality.fly(scenario, controller)
    return np.column_stack([result.bank, result.gamma_rate])[::EVERY]


def _bench_commands(name: str) -> np.ndarray:
    document, seconds = control_step.MISSIONS[name]
    return np.asarray(control_step.fly(document, seconds).commands)[::EVERY]


def flights() -> dict[str, np.ndarray]:
    """Every flight's commands (bank in the paper's sign, rad; gamma rate, rad/s)."""
    out = {name: _scenario_commands(name, t) for name, t in SCENARIOS.items()}
    out.update({f"bench_{name}": _bench_commands(name) for name in control_step.MISSIONS})
    return out


@pytest.mark.parametrize("name", [*SCENARIOS, *(f"bench_{m}" for m in control_step.MISSIONS)])
def test_the_control_step_commands_what_it_commanded_before(name):
    reference = np.load(REFERENCE)[name]
    if name in SCENARIOS:
        now = _scenario_commands(name, SCENARIOS[name])
    else:
        now = _bench_commands(name.removeprefix("bench_"))
    assert now.shape == reference.shape
    diff = np.abs(now - reference)
    first = int(np.argmax(diff.max(axis=1) > 1e-9))
    assert diff.max() < 1e-9, (first * EVERY, now[first], reference[first])
    # The flight turns and climbs: a recording of straight, level flight checks little.
    assert np.abs(reference[:, 0]).max() > 0.3


def test_the_micro_benchmark_reports_each_mission(capsys):
    assert control_step.main(["--missions", "loiter"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["mission"] == "loiter" and report["steps"] == 60 * 50 - 50
    assert 0.0 < report["median_us"] <= report["p99_us"]


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    REFERENCE.parent.mkdir(exist_ok=True)
    np.savez_compressed(REFERENCE, **flights())
    print(f"wrote {REFERENCE}")

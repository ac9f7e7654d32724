"""The guidance's control step, CPU us per step, of two trees alternated (issue 17).

    python scripts/bench_step_ab.py REFERENCE_TREE [ROUNDS] [MISSION ...]

Each round runs ``tools.bench.control_step``'s flights (its missions, and ``paper``: the
lockstep benchmark's paper_mission.yaml, 120 s) once with REFERENCE_TREE first on
PYTHONPATH (e.g. ``git archive main | tar -x -C /tmp/ref``) and once with this checkout,
each in a fresh process, and times every step of ``ControlStep.__call__`` (decode,
state, supervisor, guidance, command encode) with the thread's CPU clock, which the other
processes of a shared machine distort less than the wall clock. Prints one JSON line per
run (median CPU us per step after the first 50 steps, per mission) and the median over
the rounds per tree.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, os, statistics, sys, time
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench import control_step as cs
missions = dict(cs.MISSIONS, paper=((scenarios.missions_dir() / "paper_mission.yaml")
                                    .read_text(), 120.0))
call, cpu = cs.ControlStep.__call__, []
def timed(self, raw):
    t0 = time.thread_time_ns()
    out = call(self, raw)
    cpu.append((time.thread_time_ns() - t0) * 1e-3)
    return out
cs.ControlStep.__call__ = timed
out = {"tree": os.path.dirname(cs.__file__), "load": round(os.getloadavg()[0], 2)}
for name in sys.argv[1:] or missions:
    cpu.clear()
    cs.fly(*missions[name])
    out[name] = round(statistics.median(cpu[50:]), 1)
print(json.dumps(out))
"""


def run(tree: Path, missions: list[str]) -> dict:
    """One run of the flights with ``tree`` first on PYTHONPATH (its JSON line)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, "-c", CHILD, *missions], env=env, cwd="/",
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str]) -> int:
    """Alternate the two trees; 0, or 2 on bad arguments."""
    if not argv or not Path(argv[0], "liepc_guidance").is_dir():
        print(__doc__, file=sys.stderr)
        return 2
    reference, rounds = Path(argv[0]).resolve(), int(argv[1]) if len(argv) > 1 else 3
    missions = argv[2:]
    results: dict[str, list[dict]] = {"reference": [], "this": []}
    for _ in range(rounds):
        for name, tree in (("reference", reference), ("this", ROOT)):
            line = run(tree, missions)
            print(json.dumps({"run": name, **line}), flush=True)
            results[name].append(line)
    for name, lines in results.items():
        keys = [k for k in lines[0] if k not in ("tree", "load")]
        print(json.dumps({"median_of_rounds": name,
                          **{k: round(statistics.median(x[k] for x in lines), 1)
                             for k in keys}}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

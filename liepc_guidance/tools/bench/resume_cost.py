"""What the resume file costs the guidance node per status, under the supervisor's lock.

The node holds its lock for each supervisor call (the control path's odometry, the stale
timer). A call that publishes a status also persists the progress (core/resume.py): this
times such calls, with a resume file and without, for a mission document of ``--size``
bytes (a valid flow-list loiter, the shape of the 256 KiB attack in test_safety.py). The
statuses come from odometry going stale and back (one status per call, the same code
path as a waypoint's status). When the supervisor defers its writes (the node's mode,
``deferred_writes``), the write after the call (off the lock) is timed too.

    python -m liepc_guidance.tools.bench.resume_cost --size 262144 --statuses 100

Runs against whatever ``liepc_guidance`` is first on the path, so the same file (run by
path with ``PYTHONPATH`` at another checkout) measures an earlier version side by side.
Prints one JSON line: ms per status under the lock (median, max) with and without the
resume file, the write off the lock, and the load average.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np

from liepc_guidance.core.odometry_gate import GateParams
from liepc_guidance.core.resume import FileResumeStore
from liepc_guidance.core.supervisor import MissionSupervisor
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.core.types import AircraftState

STEP_NS = 20_000_000
"""50 Hz odometry, ns."""


def heavy_mission(size: int) -> bytes:
    """A valid loiter mission of ``size`` bytes (a long flow-list description)."""
    head = (b"{legs: [{type: loiter, pattern: circle, center: [0, 3000], radius: 2000, "
            b"altitude: 500}], description: [")
    body = b"0, " * ((size - len(head) - 2) // 3)
    return head + body[:-2] + b"]}"


def _state() -> AircraftState:
    return AircraftState(full=np.array([0.0, 0.0, 500.0, 0.0, 0.0]),
                         ground_velocity=np.array([25.0, 0.0, 0.0]))


def measure(document: bytes, statuses: int, path: str | None) -> dict[str, list[float]]:
    """Seconds per status call (``lock``), per deferred write (``write``), of the mission's.

    ``accept``: the accepted mission's deferred write (the document, fsynced).
    """
    deferred = "deferred_writes" in inspect.signature(MissionSupervisor).parameters
    kwargs = {"deferred_writes": True} if deferred else {}
    store = FileResumeStore(path) if path else None
    sup = MissionSupervisor(SupervisorSettings(gate=GateParams(plausibility=False)),
                            store=store, **kwargs)
    sup.start()
    out = sup.on_document(document, "mission")
    t0 = time.perf_counter()
    if deferred:
        sup.write(out.saves)   # the mission (fsynced) and its first progress
    accept = [time.perf_counter() - t0] if deferred else []
    stamp, wall = STEP_NS, 0.0
    sup.on_odometry(stamp, _state(), wall)
    lock: list[float] = []
    write: list[float] = []
    while len(lock) < statuses:
        wall += 1.0                                   # odometry stale: a status...
        calls = [lambda w=wall: sup.on_wall_tick(w)]
        stamp += STEP_NS                              # ...and back: another
        calls.append(lambda s=stamp, w=wall + 0.01: sup.on_odometry(s, _state(), w))
        for call in calls:
            t0 = time.perf_counter()
            out = call()
            lock.append(time.perf_counter() - t0)
            assert len(out.statuses) == 1, out.statuses
            if deferred:
                t0 = time.perf_counter()
                sup.write(out.saves)
                write.append(time.perf_counter() - t0)
        wall += 0.01
    return {"lock": lock, "write": write, "accept": accept}


def _ms(values: list[float]) -> dict[str, float]:
    if not values:
        return {}
    return {"median_ms": round(statistics.median(values) * 1e3, 3),
            "max_ms": round(max(values) * 1e3, 3)}


def main(argv: list[str] | None = None) -> int:
    """Entry point; prints the JSON line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=256 * 1024, help="document bytes")
    parser.add_argument("--statuses", type=int, default=100, help="statuses timed")
    args = parser.parse_args(argv)
    if args.size < 200 or args.statuses < 2:
        parser.error("--size must be >= 200 bytes and --statuses >= 2")
    document = heavy_mission(args.size)
    with tempfile.TemporaryDirectory() as folder:
        with_file = measure(document, args.statuses, os.path.join(folder, "node.json"))
    without = measure(document, args.statuses, None)
    import liepc_guidance
    print(json.dumps({"package": os.path.dirname(liepc_guidance.__file__),
                      "document_bytes": len(document), "statuses": len(with_file["lock"]),
                      "lock_with_resume_file": _ms(with_file["lock"]),
                      "lock_without_resume_file": _ms(without["lock"]),
                      "write_off_the_lock": _ms(with_file["write"]),
                      "mission_write_off_the_lock": _ms(with_file["accept"]),
                      "load": round(os.getloadavg()[0], 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""CPU and wake-ups per thread of running processes, over an interval (Linux /proc).

    python scripts/proc_threads.py SECONDS PID [PID ...]

One line per thread that ran or woke: pid, thread name (Fast DDS names its threads
``dds.shm.*``, ``dds.ev.*``, ``dds.udp.*``; Python threads are ``python``), CPU ms per
wall s, voluntary wake-ups and involuntary preemptions per s (issue 17: where a lockstep
step goes inside each node).
"""

from __future__ import annotations

import os
import sys
import time


def snapshot(pids: list[int]) -> dict[tuple[int, str], tuple[str, float, int, int]]:
    """(pid, tid) -> (name, CPU s, voluntary, involuntary context switches)."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in pids:
        try:
            tasks = os.listdir(f"/proc/{pid}/task")
        except OSError:
            continue
        for tid in tasks:
            try:
                with open(f"/proc/{pid}/task/{tid}/stat") as fh:
                    stat = fh.read()
                with open(f"/proc/{pid}/task/{tid}/status") as fh:
                    status = {line.split(":")[0]: line.split()[-1] for line in fh}
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            out[(pid, tid)] = (stat[stat.index("(") + 1:stat.rindex(")")],
                               (int(fields[11]) + int(fields[12])) / tick,
                               int(status["voluntary_ctxt_switches"]),
                               int(status["nonvoluntary_ctxt_switches"]))
    return out


def main(argv: list[str]) -> int:
    """Sample, wait, sample, print; 2 on bad arguments."""
    if len(argv) < 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    seconds, pids = float(argv[0]), [int(p) for p in argv[1:]]
    before, t0 = snapshot(pids), time.monotonic()
    time.sleep(seconds)
    after, wall = snapshot(pids), time.monotonic() - t0
    for key in sorted(after, key=lambda k: (k[0], after[k][1] - before.get(k, after[k])[1])):
        if key not in before:
            continue
        name, cpu, vol, inv = after[key]
        _, cpu0, vol0, inv0 = before[key]
        if cpu > cpu0 or vol - vol0 > wall:
            print(f"{key[0]:7d} {name:18s} {(cpu - cpu0) / wall * 1e3:7.1f} ms/s CPU "
                  f"{(vol - vol0) / wall:8.1f} wake-ups/s {(inv - inv0) / wall:8.1f} "
                  "preemptions/s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Per-process CPU and wake-ups from Linux ``/proc``, for the DDS benchmarks (issue 17).

A lockstep step crosses several processes (plant, guidance, their spin threads and the
DDS threads of each); what each of them costs per step, in CPU and in wake-ups
(voluntary context switches: the thread blocked and was woken again), says where a
step's wall time goes on a machine whose wall clock other work distorts.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True)
class ProcSample:
    """One process at one moment: its name and counters summed over its threads."""

    name: str
    cpu_s: float          # on CPU, s: its live threads' schedstat (ns; else stat ticks)
    wakeups: int          # voluntary context switches (blocked, then woken)
    preempted: int        # involuntary context switches (the scheduler took the CPU)


def _name(pid: int) -> str:
    """The process's command line, shortened to what tells our nodes apart."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            argv = fh.read().split(b"\0")
    except OSError:
        return str(pid)
    words = [a.decode(errors="replace") for a in argv if a]
    if "-m" in words[:-1]:       # python -m package.module [role]
        i = words.index("-m")
        module = words[i + 1].rsplit(".", 1)[-1]
        role = words[i + 2] if len(words) > i + 2 and not words[i + 2].startswith("-") else ""
        return f"{module} {role}".strip()
    return os.path.basename(words[0]) if words else str(pid)


def _sample(pid: int) -> ProcSample | None:
    tick = os.sysconf("SC_CLK_TCK")
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    fields = stat[stat.rindex(b")") + 2:].split()
    cpu = (int(fields[11]) + int(fields[12])) / tick
    voluntary = involuntary = 0
    on_cpu_ns = 0
    live_ticks = 0
    for task in tasks:
        try:
            # the threads' time on CPU in ns: /proc/PID/stat counts 10 ms ticks, and a
            # ping-pong step of ~50 us over a 200-step run is about one tick (it read 0)
            with open(f"/proc/{pid}/task/{task}/schedstat", "rb") as fh:
                on_cpu_ns += int(fh.read().split()[0])
            with open(f"/proc/{pid}/task/{task}/stat", "rb") as fh:
                t_stat = fh.read()
            t_fields = t_stat[t_stat.rindex(b")") + 2:].split()
            live_ticks += int(t_fields[11]) + int(t_fields[12])
            with open(f"/proc/{pid}/task/{task}/status", "rb") as fh:
                for line in fh:
                    if line.startswith(b"voluntary_ctxt_switches"):
                        voluntary += int(line.split()[1])
                    elif line.startswith(b"nonvoluntary_ctxt_switches"):
                        involuntary += int(line.split()[1])
        except OSError:
            continue   # the thread ended meanwhile
    if on_cpu_ns:
        # The live threads in ns, plus the threads that ended (the process's ticks count
        # them, no live thread's schedstat does) in ticks: with the live threads alone a
        # thread ending between two samples made a process's CPU per step negative
        # (sim_node -76 us in one liepc-bench --ros run).
        cpu = on_cpu_ns * 1e-9 + max(0.0, cpu - live_ticks / tick)
    return ProcSample(_name(pid), cpu, voluntary, involuntary)


def descendants(roots) -> list[int]:
    """``roots`` and every live process below them."""
    parent: dict[int, int] = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                with open(f"/proc/{entry.name}/stat", "rb") as fh:
                    stat = fh.read()
            except OSError:
                continue
            parent[int(entry.name)] = int(stat[stat.rindex(b")") + 2:].split()[1])
    out = [p for p in roots if p in parent]
    found = set(out)
    changed = True
    while changed:
        changed = False
        for pid, ppid in parent.items():
            if ppid in found and pid not in found:
                found.add(pid)
                out.append(pid)
                changed = True
    return out


def snapshot(roots) -> dict[int, ProcSample]:
    """Every process of the trees under ``roots``, by pid."""
    out = {}
    for pid in descendants(roots):
        s = _sample(pid)
        if s is not None:
            out[pid] = s
    return out


def per_step(before: dict[int, ProcSample], after: dict[int, ProcSample],
             steps: int) -> dict[str, dict[str, float]]:
    """CPU (us) and wake-ups per step of each process alive at both moments, by name.

    Processes of the same name (two ``sim_node``s never run in one measurement, but a
    parse worker shares its node's command line) get ``#2``, ``#3`` suffixes.
    """
    out: dict[str, dict[str, float]] = {}
    for pid, b in before.items():
        a = after.get(pid)
        if a is None or steps <= 0:
            continue
        name, n = b.name, 2
        while name in out:
            name, n = f"{b.name} #{n}", n + 1
        out[name] = {"cpu_us": (a.cpu_s - b.cpu_s) * 1e6 / steps,
                     "wakeups": (a.wakeups - b.wakeups) / steps,
                     "preempted": (a.preempted - b.preempted) / steps}
    return out

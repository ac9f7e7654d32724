"""The parse worker's CPU share: ``SCHED_IDLE`` first, escalated while a job is starved (issue 16).

At niceness +15 the worker still took enough of a 2-core machine, while it parsed a
256 KiB flow-list mission, to delay the node's ``cmd`` publishes by 100-600 ms; under
``SCHED_IDLE`` (CFS weight 3, and no wake-up preemption of normal tasks) the node's worst
answer latency was 15-19 ms against 82-96 ms side by side. But an idle-class task gets
no CPU at all while the machine is busy, so a parse could starve for ever. Hence:

* the worker runs ``SCHED_IDLE`` while it waits, and while a job gets CPU (an idle core);
* a job that has waited ``LADDER[1]`` wall seconds for CPU (its age minus the worker's CPU
  seconds since it began; for the start-up its age) is lifted to ``SCHED_OTHER`` at the
  node's niceness + 15 (the old setting), after ``LADDER[2]`` to + 0 (the node's own
  share): a starved parse still finishes;
* the job timeout counts the worker's **CPU** seconds (``/proc/<pid>/stat``), not wall
  seconds, so a parse slowed by a loaded machine is not rejected as "too long"; a hard
  wall limit (``WALL_FACTOR`` times the timeout) still ends a job that gets no CPU.

The default is not ``SCHED_IDLE`` but the fixed niceness +15 (``parse_worker.IDLE_ENV``),
the ladder's second rung: it is lifted to + 0 after ``LADDER[1]`` s starved (a start-up
with a mission waiting took 57 s at +15 next to two busy processes, and was killed at
60 s and started again at +15 in another run: test_safety's early-intake test).

Leaving ``SCHED_IDLE`` (and lowering the niceness again) needs ``CAP_SYS_NICE`` or an
``RLIMIT_NICE`` that allows it; without, the worker keeps the old fixed niceness +15.
Linux only (``/proc``); elsewhere the worker runs at the node's priority.
"""

from __future__ import annotations

import contextlib
import os
import resource

WORKER_NICENESS = 15
"""Added niceness of the worker when it cannot use (or leave) ``SCHED_IDLE``, and the
first escalation step."""
LADDER: tuple[tuple[float, int | None], ...] = ((0.0, None), (10.0, WORKER_NICENESS),
                                                (30.0, 0))
"""(wall seconds a job waited for CPU, added niceness; None = ``SCHED_IDLE``), in order.

Lifted after 3 s, a 256 KiB parse (2-3 s of CPU) ran at +15 for most of its time on a
machine at load 7-9: commands come first, a mission may wait (the aircraft flies the old
one, or holds)."""
WALL_FACTOR = 4.0
"""A job is ended after this many times its CPU timeout in wall seconds, CPU or not."""
_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def can_leave_idle(base_nice: int) -> bool:
    """True if this process may lift a child from ``SCHED_IDLE`` back to ``base_nice``.

    The kernel allows it with ``CAP_SYS_NICE`` (root here) or when ``20 - nice`` is within
    ``RLIMIT_NICE``.
    """
    if not hasattr(os, "SCHED_IDLE"):
        return False
    if os.geteuid() == 0:
        return True
    soft = resource.getrlimit(resource.RLIMIT_NICE)[0]
    return soft == resource.RLIM_INFINITY or 20 - base_nice <= soft


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads); 0 if unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
    except (OSError, IndexError):
        return 0.0
    return (int(fields[11]) + int(fields[12])) / _TICKS   # utime, stime (fields 14, 15)


class WorkerPriority:
    """Sets and escalates the scheduling of the worker process ``pid`` (see module)."""

    def __init__(self, pid: int, idle: bool | None = None) -> None:
        """``idle``: use ``SCHED_IDLE`` (default: if it can be left again)."""
        self.pid = pid
        self.base = os.getpriority(os.PRIO_PROCESS, 0)
        self.idle = can_leave_idle(self.base) if idle is None else idle
        self.level: int | None = -1   # nothing applied yet
        self.apply(None if self.idle else WORKER_NICENESS)

    def for_age(self, seconds: float | None) -> int | None:
        """The level for a job that waited ``seconds`` for CPU (None: no job)."""
        if not self.idle:   # the fixed +15 is the ladder's second rung: the next after 10 s
            starved = seconds is not None and seconds >= LADDER[1][0]
            return LADDER[-1][1] if starved else WORKER_NICENESS
        level = LADDER[0][1]
        for after, niceness in LADDER:
            if seconds is not None and seconds >= after:
                level = niceness
        return level

    def update(self, seconds: float | None) -> None:
        """Apply the level of a job that waited ``seconds`` for CPU (None: no job)."""
        level = self.for_age(seconds)
        if level != self.level:
            self.apply(level)

    def apply(self, niceness: int | None) -> None:
        """Set every thread of the worker (its DDS threads too) to that level."""
        self.level = niceness
        try:
            tids = [int(t) for t in os.listdir(f"/proc/{self.pid}/task")]
        except OSError:
            tids = [self.pid]
        for tid in tids:
            with contextlib.suppress(OSError):   # a thread that just ended; or no rights
                if niceness is None:
                    os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
                    continue
                if hasattr(os, "SCHED_IDLE") and os.sched_getscheduler(tid) != os.SCHED_OTHER:
                    os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                os.setpriority(os.PRIO_PROCESS, tid, min(19, self.base + niceness))

    def cpu(self) -> float:
        """The worker's CPU seconds so far."""
        return cpu_seconds(self.pid)

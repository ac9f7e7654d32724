"""Child processes that lead their own process group: one way to start and stop them.

``liepc-bringup`` (the node processes), ``liepc-soak``, the benchmark's DDS harness and
recorder harness (:mod:`liepc_guidance.tools.bench`) and the DDS tests all start node
processes and must stop them together with whatever those spawned. Each child gets its own
process group (``process_group=0``), so a signal sent to the group reaches every process of
the node and none of ours, and :meth:`ProcessGroup.stop` escalates SIGINT -> SIGTERM ->
SIGKILL with a timeout per step and then leaves nothing of the group behind.

Why a top-level module of the package and not ``ros/``: it is plain ``subprocess`` and
``signal`` (no rclpy, no ROS message types) and its users sit in three layers (ros/bringup,
tools/, test/); ``tools`` may not be imported by ``ros``, and the core is the guidance
method only. Like :mod:`liepc_guidance.share`, it imports only the standard library.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

STOP_STEPS: tuple[tuple[signal.Signals, float], ...] = (
    (signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0))
"""Default stop sequence: (signal to the group, seconds to wait for the leader to exit)."""


class ProcessGroup(subprocess.Popen):
    """A :class:`subprocess.Popen` whose child leads a new process group.

    Everything of ``Popen`` works as usual (``poll``, ``communicate``, ``send_signal`` to the
    leader only, ``pid``, ``returncode``); :meth:`signal_group` and :meth:`stop` act on the
    whole group. ``stdin`` defaults to ``/dev/null`` (a node never reads the terminal) and
    ``env_extra`` is added to a copy of this process's environment.
    """

    def __init__(self, argv: Sequence[str], *, env_extra: dict[str, str] | None = None,
                 **kwargs) -> None:
        kwargs.setdefault("stdin", subprocess.DEVNULL)
        if env_extra:
            kwargs["env"] = {**(kwargs.get("env") or os.environ), **env_extra}
        super().__init__(list(argv), process_group=0, **kwargs)

    def alive(self) -> bool:
        """True while the leader runs."""
        return self.poll() is None

    def signal_group(self, sig: int) -> None:
        """Send ``sig`` to the child's process group (no error if it is gone)."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pid, sig)

    def stop(self, steps: Sequence[tuple[int, float]] = STOP_STEPS,
             on_timeout: Callable[[int], None] | None = None) -> int | None:
        """Signal the group step by step until the leader exits; return its exit code.

        ``steps`` are (signal, seconds to wait); ``on_timeout(sig)`` is called when the
        leader outlives a step. Whatever the leader did, the group is SIGKILLed at the end
        so no grandchild survives. The exit code is None only if even SIGKILL's wait
        timed out.
        """
        for sig, timeout in steps:
            if self.poll() is not None:
                break
            self.signal_group(sig)
            try:
                self.wait(timeout)
            except subprocess.TimeoutExpired:
                if on_timeout is not None:
                    on_timeout(sig)
        self.signal_group(signal.SIGKILL)
        return self.poll()


NODE_ENV = {"PYTHONUNBUFFERED": "1", "RCUTILS_COLORIZED_OUTPUT": "0"}
"""Environment of node processes whose output is read line by line: unbuffered, no colours."""


class EchoedProcess(ProcessGroup):
    """A process group whose output (stdout and stderr) is echoed as ``[name] line``.

    The echo runs on a daemon thread, so the caller's loop never blocks on the child's
    output; :meth:`stop` also waits for the last lines. ``env``: more environment.
    """

    def __init__(self, name: str, argv: Sequence[str],
                 env: dict[str, str] | None = None) -> None:
        super().__init__(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         env_extra={**NODE_ENV, **(env or {})})
        self.name = name
        self._reader = threading.Thread(target=self._echo, daemon=True)
        self._reader.start()

    def _echo(self) -> None:
        for raw in self.stdout:
            line = raw.decode("utf-8", "replace").rstrip()
            print(f"[{self.name}] {line}", flush=True)

    def stop(self, steps: Sequence[tuple[int, float]] = STOP_STEPS,
             on_timeout: Callable[[int], None] | None = None) -> int | None:
        """:meth:`ProcessGroup.stop`, then the rest of the output."""
        code = super().stop(steps, on_timeout)
        self._reader.join(timeout=2.0)
        return code


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far, s (Linux ``/proc``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def read_rss_kb(pid: int) -> tuple[int, int]:
    """(VmRSS, VmHWM) of process ``pid`` in kB from /proc/PID/status; (0, 0) if gone."""
    try:
        text = Path(f"/proc/{pid}/status").read_text(encoding="ascii")
    except OSError:
        return 0, 0
    values = {}
    for line in text.splitlines():
        key, _, rest = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            values[key] = int(rest.split()[0])
    return values.get("VmRSS", 0), values.get("VmHWM", 0)


# -- CPU affinity of node processes (issue 17) ----------------------------------------------
CPU_AFFINITY_ENV = "LIEPC_CPU_AFFINITY"
"""Environment variable: the CPUs (ids, comma-separated) a node process runs on; unset or
empty = wherever the scheduler puts it. :func:`liepc_guidance.ros.runtime.run_node` applies
it to every thread of the process before rclpy starts, so the DDS threads and the spin
threads, and any process the node starts later, inherit it."""


def cpu_affinity(value: str | None = None) -> set[int] | None:
    """The CPUs of :data:`CPU_AFFINITY_ENV` (or ``value``); None when unset or empty.

    Raises ValueError naming the variable for anything but CPU ids this process may use.
    """
    raw = (os.environ.get(CPU_AFFINITY_ENV, "") if value is None else value).strip()
    if not raw:
        return None
    try:
        cpus = {int(c) for c in raw.split(",") if c.strip()}
    except ValueError:
        raise ValueError(f"{CPU_AFFINITY_ENV}={raw!r}: expected CPU ids separated by "
                         "commas, e.g. 0 or 0,1") from None
    allowed = os.sched_getaffinity(0)
    if not cpus or not cpus <= allowed:
        raise ValueError(f"{CPU_AFFINITY_ENV}={raw!r}: CPU(s) {sorted(cpus - allowed)} not "
                         f"available (this process may run on {sorted(allowed)})")
    return cpus


def pin_process(cpus: set[int]) -> None:
    """Restrict every thread of this process (and what it starts later) to ``cpus``."""
    try:
        tasks = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:   # no /proc: the calling thread (new threads inherit it)
        tasks = [0]
    for tid in tasks:
        with contextlib.suppress(ProcessLookupError):   # a thread that just ended
            os.sched_setaffinity(tid, cpus)


def lockstep_cpus() -> tuple[str, str] | None:
    """Two different CPUs for the two processes of a lockstep pair, or None (< 2 CPUs).

    A lockstep step is a chain (plant, then guidance, then plant): the two processes never
    compute at the same time, and each on a CPU of its own keeps its caches warm instead of
    the scheduler waking one on the other's CPU (``liepc-bringup --lockstep --pin``; on a
    loaded machine it measured no faster, docs/BENCHMARKS.md issue 17, so it is an option).
    """
    cpus = sorted(os.sched_getaffinity(0))
    return (str(cpus[0]), str(cpus[1])) if len(cpus) >= 2 else None

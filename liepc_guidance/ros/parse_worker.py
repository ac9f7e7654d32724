"""Mission and path parsing in a persistent worker process (issue 16).

Parsing a mission can take seconds (a 256 KiB flow-list YAML, a 1000-pose ``nav_msgs/Path``
deserialised and converted). On a worker *thread* it still stalled the node's executor
through the GIL (commands late by up to 260 ms). Here it runs in a separate process
(``spawn`` start method: no fork of a process with DDS threads), so the control loop only
ever copies bytes into a pipe.

* One job at a time; a **latest-wins queue of depth 1**: a job submitted while one is being
  parsed replaces the waiting one (counted by the caller as superseded), so 20 heavy
  documents delay the operator's real mission by at most one parse, not twenty.
* The worker runs at niceness +15 (``SCHED_IDLE``, lifted while a job is starved of CPU,
  with ``LIEPC_WORKER_IDLE=1``: :mod:`liepc_guidance.ros.worker_priority`). A job that
  takes more than ``timeout`` seconds of the worker's CPU (or ``WALL_FACTOR`` times that
  in wall seconds) kills the worker; the job is answered with an error and a fresh worker
  takes the next one. A worker that dies is restarted.
* Building a route (a ``reference: route`` leg starting or restarting, a replan in wind:
  seconds for 1000 waypoints) is a :class:`~liepc_guidance.core.route.RouteRequest`;
  the geometry comes back (:class:`~liepc_guidance.ros.parse_jobs.RouteResult`) while the
  node holds, or flies the old route.
* With an :class:`~liepc_guidance.ros.mission_intake.IntakeSpec` the worker also takes
  ``mission`` and ``mission/path`` from DDS itself (:mod:`liepc_guidance.ros.mission_intake`):
  a huge sample is reassembled and copied in this process, never in the node's. Its
  parses have the same timeout (the worker is restarted, the document skipped after).
* Results come back as plain data (:class:`ParseResult`, the intake's messages) on a
  reader thread, which hands them to ``on_result`` (the node puts them in a queue and
  triggers a guard condition).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import replace

from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.route import RouteRequest
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros.mission_intake import (
    IntakeBusy,
    IntakeMatched,
    IntakeRejected,
    IntakeResult,
    IntakeSettings,
    IntakeSpec,
    IntakeUp,
    MissionIntake,
)
from liepc_guidance.ros.parse_jobs import ParseJob, ParseResult, RouteResult, run_job, run_route
from liepc_guidance.ros.worker_priority import WALL_FACTOR, WorkerPriority

IDLE_ENV = "LIEPC_WORKER_IDLE"
"""``1`` runs the worker ``SCHED_IDLE`` (escalated while starved) instead of the default
fixed niceness +15. Not the default: on a busy 2-core machine (a 1 kHz odometry burst, a
test suite next to a benchmark) an idle-class worker got no CPU for its first mission
and the node answered it after its senders' 5-15 s timeouts, while it helped the command
gaps only above load 11 (docs/RELIABILITY.md)."""
STARTUP_TIMEOUT = 60.0
"""Wall seconds a starting worker may take to import its modules."""
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""Signals a worker ignores: the node stops it (SIGKILL) when the node itself stops."""
READY = "ready"
"""The worker's first message: imports done, the timeout of a job starts at its send."""

Message = (ParseResult | RouteResult | IntakeResult | IntakeRejected | IntakeBusy | IntakeUp
           | IntakeMatched)
"""What ``on_result`` receives."""


def _ignore_stop_signals() -> None:
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)


def _serve(conn, intake: IntakeSpec | None = None) -> None:
    """The worker process: answer jobs until the pipe closes (then exit at once)."""
    _ignore_stop_signals()   # also when restarted from the node's reader thread
    send_lock = threading.Lock()

    def send(message: object) -> None:
        with send_lock:
            conn.send(message)

    jobs: queue.SimpleQueue = queue.SimpleQueue()
    taker = MissionIntake(intake, send) if intake is not None else None

    def receive() -> None:   # settings at once, even while a job runs
        try:
            while True:
                message = conn.recv()
                if isinstance(message, IntakeSettings):
                    if taker is not None:
                        taker.update(message)
                else:
                    jobs.put(message)
        except (EOFError, OSError):
            pass
        os._exit(0)   # the node is gone (even SIGKILLed): so is its intake

    try:
        threading.Thread(target=receive, name="worker-receive", daemon=True).start()
        if taker is not None:
            taker.start()
        send(READY)
        while True:
            job = jobs.get()
            send(run_route(job) if isinstance(job, RouteRequest) else run_job(job))
    except (EOFError, OSError, KeyboardInterrupt):
        pass


@contextlib.contextmanager
def _stop_signals_ignored():
    """SIGINT and SIGTERM ignored while a worker is spawned (from the main thread only).

    The child shares the node's process group: a signal to the group (Ctrl-C, a
    launcher's stop) must stop the node, which then kills the child; it must not end the
    child first (a traceback in its imports, and the reader would restart it while the
    node closes). An ignored signal stays ignored across exec; :func:`_serve` ignores them
    again for a worker restarted from the reader thread.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, signal.SIG_IGN) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class ParseWorker:
    """A persistent parse process with a latest-wins queue of depth 1.

    ``submit`` never blocks on parsing; ``on_result`` is called on the reader thread.
    ``intake`` (optional): the worker also subscribes the mission topics (see module).
    """

    def __init__(self, on_result: Callable[[Message], None], timeout: float = 30.0,
                 intake: IntakeSpec | None = None) -> None:
        """Start the worker process and the reader thread."""
        self._on_result = on_result
        self.timeout = timeout
        self._intake = intake
        self._intake_busy: IntakeBusy | None = None
        self._intake_update: IntakeSettings | None = None
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._proc_lock = threading.Lock()   # process replacement vs close
        self._busy: ParseJob | RouteRequest | None = None
        self._busy_since = 0.0
        self._busy_cpu = 0.0
        self._intake_cpu = 0.0
        self._idle = None if os.environ.get(IDLE_ENV, "") == "1" else False
        self.priority: WorkerPriority | None = None
        self._pending: ParseJob | None = None
        self._pending_start: RouteRequest | None = None
        self._closed = False
        self.restarts = 0
        self._reader: threading.Thread | None = None

    def start(self) -> None:
        """Start the worker process now (else on the first job)."""
        self._ensure_started()

    def _ensure_started(self) -> None:
        """Start the process and the reader on the first job.

        A restarted node that only resumes its own mission never needs them, and its
        start-up is not slowed by the worker's imports.
        """
        if self._reader is None:
            self._start_process()
            self._reader = threading.Thread(target=self._read_loop, name="parse-reader",
                                            daemon=True)
            self._reader.start()

    def _start_process(self) -> bool:
        """Start a worker process (and its pipe) unless :meth:`close` has begun.

        Under ``_proc_lock``, and the new process is published only once started: the
        reader restarts a dead worker while the node may be closing (a SIGTERM to the
        process group reaches both), and ``close`` must never see a process that is not
        started (``kill`` of one raises AttributeError: the likely cause of an exit 1
        after a SIGTERM, CI once, not reproduced) nor miss one started after it.
        """
        with self._proc_lock:
            if self._closed:
                return False
            conn, child = self._ctx.Pipe()
            proc = self._ctx.Process(target=_serve, args=(child, self._intake),
                                     name="liepc-parse", daemon=True)
            with _stop_signals_ignored():
                proc.start()
            self._conn, self._proc, self._intake_busy = conn, proc, None
        # At once, not only in _serve: the child's imports (a second or more of CPU) must
        # not compete with the node either; its DDS threads inherit it.
        self.priority = WorkerPriority(proc.pid, self._idle)
        self._started_at = time.monotonic()
        child.close()
        return True

    def submit(self, job: ParseJob | RouteRequest) -> ParseJob | RouteRequest | None:
        """Queue ``job``; returns the waiting job of its kind it superseded, if any.

        Parse jobs and route builds have one waiting slot each; a waiting route goes
        first (the aircraft holds for it). Never blocks: the reader thread writes
        the job into the pipe (a 256 KiB job does not fit the pipe buffer, and the worker
        may still be starting).
        """
        self._ensure_started()
        with self._lock:
            if isinstance(job, RouteRequest):
                superseded, self._pending_start = self._pending_start, job
            else:
                superseded, self._pending = self._pending, job
        return superseded

    def update_intake(self, settings: SupervisorSettings) -> int:
        """New settings for the intake's parses; returns their version number."""
        if self._intake is None:
            return 0
        with self._lock:
            old = self._intake.settings
            new = IntakeSettings(old.version + 1, settings, old.skip)
            self._intake = replace(self._intake, settings=new)
            self._intake_update = new
        return new.version

    @property
    def busy(self) -> bool:
        """True while a job is being parsed or waits."""
        return (self._busy is not None or self._pending is not None
                or self._pending_start is not None)

    def _next_job(self) -> ParseJob | RouteRequest | IntakeSettings | None:
        with self._lock:
            if self._intake_update is not None:
                update, self._intake_update = self._intake_update, None
                return update
            if self._busy is not None:
                return None
            if self._pending_start is not None:
                self._busy, self._pending_start = self._pending_start, None
            elif self._pending is not None:
                self._busy, self._pending = self._pending, None
            else:
                return None
            self._busy_since = time.monotonic()
            self._busy_cpu = self.priority.cpu()
            return self._busy

    def _await_ready(self) -> bool:
        """Wait for the worker's start-up (imports take a second or more).

        Escalated like a job (by wall time: its CPU is not counted): an idle-class
        start-up on a busy machine must still end.
        """
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not self._closed and time.monotonic() < deadline:
            try:
                if self._conn.poll(0.2):
                    message = self._conn.recv()
                    if message != READY:
                        # The intake's threads start before READY is sent: its first
                        # messages (IntakeUp, IntakeMatched) may come first. Not a failure.
                        self._dispatch(message)
                        continue
                    self.priority.update(None)
                    return True
            except (OSError, EOFError):
                return False
            self.priority.update(time.monotonic() - self._started_at)
        return False

    def _read_loop(self) -> None:
        started = self._await_ready()
        while not self._closed:
            if not started:
                self._proc.kill()
                self._proc.join(5)
                self.restarts += 1
                self._start_process()
                started = self._await_ready()
                continue
            job = self._next_job()
            while job is not None:
                with contextlib.suppress(OSError, ValueError):
                    self._conn.send(job)  # a dead worker is noticed below
                job = self._next_job()
            message = self._wait_message()
            if message is not None:
                self._dispatch(message)
            elif not self._closed and not self._in_time():
                self._fail_busy()
            self.priority.update(self._job_wait())

    def _job_age(self) -> float | None:
        """Wall seconds the oldest running job (node's or intake's) has run, None if none."""
        running = self._running()
        return time.monotonic() - min(since for since, _ in running) if running else None

    def _job_wait(self) -> float | None:
        """Wall seconds a running job went without the worker's CPU (None: no job).

        Its age minus the worker's CPU seconds since it began: a job on an otherwise idle
        core stays at 0 (and idle-class), a starved one grows with the wall clock.
        """
        running = self._running()
        if not running:
            return None
        now, cpu = time.monotonic(), self.priority.cpu()
        return max(max(0.0, now - since - (cpu - cpu_since)) for since, cpu_since in running)

    def _running(self) -> list[tuple[float, float]]:
        """(wall start, worker CPU at the start) of the node's and the intake's job."""
        running = [(self._busy_since, self._busy_cpu)] if self._busy is not None else []
        if self._intake_busy is not None:
            running.append((self._intake_busy.since, self._intake_cpu))
        return running

    def _dispatch(self, message: Message) -> None:
        if isinstance(message, IntakeBusy):
            self._intake_busy = message if message.mid else None
            self._intake_cpu = self.priority.cpu()
        elif isinstance(message, IntakeResult | IntakeRejected | IntakeUp | IntakeMatched):
            self._on_result(message)
        else:
            self._finish(message)

    def _in_time(self) -> bool:
        """False if the worker died, or a job used ``timeout`` CPU s (or the wall limit)."""
        if not self._proc.is_alive():
            return self._busy is None and self._intake_busy is None and self._intake is None
        running = self._running()
        if not running:
            return True
        now, cpu = time.monotonic(), self.priority.cpu()
        return all(now - since < WALL_FACTOR * self.timeout and cpu - cpu_since < self.timeout
                   for since, cpu_since in running)

    def _wait_message(self) -> Message | None:
        """A message if one arrives within 0.05 s, else None (a job waits that long)."""
        try:
            if self._conn.poll(0.05):
                return self._conn.recv()
        except (OSError, EOFError):
            pass
        return None

    def _fail_busy(self) -> None:
        """The worker died or took too long: answer the job with an error, restart."""
        job, intake_job = self._busy, self._intake_busy
        took = time.monotonic() - self._busy_since
        if not self._proc.is_alive():
            why = "the parse worker died"
        elif (self._job_age() or 0.0) >= WALL_FACTOR * self.timeout:
            why = f"parsing took longer than {WALL_FACTOR * self.timeout:g} s (no CPU for it)"
        else:
            why = f"parsing took longer than {self.timeout:g} s of CPU"
        self._proc.kill()
        self._proc.join(5)
        self._conn.close()
        self.restarts += 1
        if intake_job is not None and self._intake is not None:
            old = self._intake.settings
            self._intake = replace(self._intake, settings=IntakeSettings(
                old.version, old.settings, old.skip | {intake_job.mid}))
        self._start_process()
        if not self._await_ready():
            self._proc.kill()
        if intake_job is not None:
            self._on_result(IntakeRejected(intake_job.mid, f"{intake_job.source}: {why}"))
        if job is None:
            return
        if isinstance(job, RouteRequest):
            self._finish(RouteResult(job.token, None, why, took))
            return
        document = job.payload if job.kind == "mission" else b""
        self._finish(ParseResult(job.seq, job.source, job.settings, document,
                                 mission_id(job.payload), None, why, took))

    def _finish(self, result: ParseResult | RouteResult) -> None:
        with self._lock:
            self._busy = None
        self._on_result(result)

    def close(self) -> None:
        """Stop the reader and the worker process.

        The worker first (its end wakes the reader from ``recv``, or its next 0.05 s poll
        sees ``_closed``), then the reader is joined, then the pipe closed: a pipe closed
        under a reader blocked in ``recv`` raised a TypeError in its thread
        (multiprocessing sets the handle to None; test_faults, once in a clean CI run).
        """
        with self._proc_lock:   # no worker starts after this
            self._closed = True
        if self._reader is None:
            return
        self._proc.kill()
        self._proc.join(5)
        if self._reader is not threading.current_thread():
            self._reader.join(5)
        with contextlib.suppress(OSError):
            self._conn.close()

"""Mission and path parsing in a persistent worker process (issue 16).

Parsing a mission can take seconds (a 256 KiB flow-list YAML, a 1000-pose ``nav_msgs/Path``
deserialised and converted). On a worker *thread* it still stalled the node's executor
through the GIL (commands late by up to 260 ms). Here it runs in a separate process
(``spawn`` start method: no fork of a process with DDS threads), so the control loop only
ever copies bytes into a pipe.

* One job at a time; a **latest-wins queue of depth 1**: a job submitted while one is being
  parsed replaces the waiting one (counted by the caller as superseded), so 20 heavy
  documents delay the operator's real mission by at most one parse, not twenty.
* A job that takes longer than ``timeout`` seconds kills the worker; the job is answered
  with an error and a fresh worker takes the next one. A worker that dies is restarted.
* Starting a mission whose first leg is a ``reference: route`` leg (building the route
  takes seconds for 1000 waypoints) is a :class:`StartRequest`: the started
  :class:`~liepc_guidance.core.guidance.Guidance` comes back pickled (it commands
  identically) while the node holds.
* Results come back as plain data (:class:`ParseResult`) on a reader thread, which hands
  them to ``on_result`` (the node puts them in a queue and triggers a guard condition).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.mission import Mission, MissionError, mission_id
from liepc_guidance.core.supervisor_io import StartRequest, SupervisorSettings, parse_document
from liepc_guidance.ros.conversions import path_to_document

WORKER_NICENESS = 15
"""Added niceness of the worker process: on a small machine the node and the plant must
win the CPU over parsing (at equal priority a parse on the other core still delayed the
loop)."""
STARTUP_TIMEOUT = 60.0
"""Wall seconds a starting worker may take to import its modules."""
READY = "ready"
"""The worker's first message: imports done, the timeout of a job starts at its send."""
KINDS = ("mission", "path")
"""Job kinds: a mission document (bytes), a serialized nav_msgs/Path (CDR bytes)."""


@dataclass(frozen=True)
class ParseJob:
    """One document to parse; ``seq`` is the caller's number for it."""

    seq: int
    kind: str
    payload: bytes
    settings: SupervisorSettings
    source: str


@dataclass(frozen=True)
class ParseResult:
    """The outcome: ``mission`` or ``error``; ``document`` is what ``mid`` identifies."""

    seq: int
    source: str
    settings: SupervisorSettings
    document: bytes
    mid: str
    mission: Mission | None
    error: str
    seconds: float


@dataclass(frozen=True)
class StartResult:
    """The started guidance (pickled across; identical commands), or the error."""

    seq: int
    guidance: Guidance | None
    error: str
    seconds: float


def run_start(job: StartRequest) -> StartResult:
    """Build and start the guidance for ``job``; never raises."""
    begin = time.monotonic()
    try:
        guidance = Guidance(job.config)
        guidance.start(job.mission, job.t, job.state, leg_index=job.leg,
                       waypoint_index=job.waypoint)
        return StartResult(job.seq, guidance, "", time.monotonic() - begin)
    except Exception as exc:  # noqa: BLE001 - reported, the node holds
        return StartResult(job.seq, None, f"cannot start the mission: {exc!r}",
                           time.monotonic() - begin)


def _path_document(raw: bytes, settings: SupervisorSettings) -> bytes:
    from nav_msgs.msg import Path
    from rclpy.serialization import deserialize_message

    try:
        msg = deserialize_message(raw, Path)
    except Exception as exc:  # noqa: BLE001 - any failure is "not a Path"
        raise ValueError(f"not a serialized nav_msgs/Path: {exc}") from None
    if len(msg.poses) > settings.limits.max_waypoints:
        raise ValueError(f"{len(msg.poses)} poses, limit {settings.limits.max_waypoints}")
    return path_to_document(msg, settings.odom_frame)


def run_job(job: ParseJob) -> ParseResult:
    """Parse one job; never raises (errors are in the result)."""
    start = time.monotonic()
    document, error, mission = job.payload, "", None
    try:
        if job.kind == "path":
            try:
                document = _path_document(job.payload, job.settings)
            except ValueError as exc:
                raise MissionError(f"mission/path: {exc}") from None
        mission = parse_document(document, job.settings)
    except MissionError as exc:
        error = str(exc)
    except Exception as exc:  # noqa: BLE001 - the parser promises MissionError only
        error = f"internal parser error: {exc!r}"
    return ParseResult(job.seq, job.source, job.settings, document, mission_id(document),
                       mission, error, time.monotonic() - start)


def _serve(conn) -> None:
    """The worker process: answer jobs until the pipe closes."""
    try:
        conn.send(READY)
        while True:
            job = conn.recv()
            conn.send(run_start(job) if isinstance(job, StartRequest) else run_job(job))
    except (EOFError, OSError, KeyboardInterrupt):
        pass


class ParseWorker:
    """A persistent parse process with a latest-wins queue of depth 1.

    ``submit`` never blocks on parsing; ``on_result`` is called on the reader thread.
    """

    def __init__(self, on_result: Callable[[ParseResult | StartResult], None],
                 timeout: float = 30.0) -> None:
        """Start the worker process and the reader thread."""
        self._on_result = on_result
        self.timeout = timeout
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._busy: ParseJob | None = None
        self._busy_since = 0.0
        self._pending: ParseJob | None = None
        self._pending_start: StartRequest | None = None
        self._closed = False
        self._wake = threading.Event()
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

    def _start_process(self) -> None:
        self._conn, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_serve, args=(child,), name="liepc-parse",
                                       daemon=True)
        # The child shares the node's process group: a SIGINT to the group (Ctrl-C, a
        # launcher) must stop the node, which then kills the child, not interrupt the
        # child's imports with a traceback. An ignored signal stays ignored across exec.
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self._proc.start()
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
        # At once, not only in _serve: the child's imports (a second or more of CPU) must
        # not compete with the node either.
        with contextlib.suppress(OSError):
            os.setpriority(os.PRIO_PROCESS, self._proc.pid,
                           os.getpriority(os.PRIO_PROCESS, 0) + WORKER_NICENESS)
        child.close()

    def submit(self, job: ParseJob | StartRequest) -> ParseJob | StartRequest | None:
        """Queue ``job``; returns the waiting job of its kind it superseded, if any.

        Parse jobs and start jobs have one waiting slot each; a waiting start job goes
        first (it is the mission about to fly). Never blocks: the reader thread writes
        the job into the pipe (a 256 KiB job does not fit the pipe buffer, and the worker
        may still be starting).
        """
        self._ensure_started()
        with self._lock:
            if isinstance(job, StartRequest):
                superseded, self._pending_start = self._pending_start, job
            else:
                superseded, self._pending = self._pending, job
        self._wake.set()
        return superseded

    @property
    def busy(self) -> bool:
        """True while a job is being parsed or waits."""
        return (self._busy is not None or self._pending is not None
                or self._pending_start is not None)

    def _next_job(self) -> ParseJob | StartRequest | None:
        with self._lock:
            if self._busy is not None:
                return None
            if self._pending_start is not None:
                self._busy, self._pending_start = self._pending_start, None
            elif self._pending is not None:
                self._busy, self._pending = self._pending, None
            else:
                return None
            self._busy_since = time.monotonic()
            return self._busy

    def _await_ready(self) -> bool:
        """Wait for the worker's start-up (imports take a second or more)."""
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not self._closed and time.monotonic() < deadline:
            try:
                if self._conn.poll(0.2):
                    return self._conn.recv() == READY
            except (OSError, EOFError):
                return False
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
            if job is not None:
                with contextlib.suppress(OSError, ValueError):
                    self._conn.send(job)  # a dead worker is noticed by _wait_result
            if self._busy is None:
                self._wake.wait(0.5)
                self._wake.clear()
                continue
            result = self._wait_result()
            if result is not None:
                self._finish(result)
            elif not self._closed and not self._in_time():
                self._fail_busy()

    def _in_time(self) -> bool:
        return self._proc.is_alive() and time.monotonic() - self._busy_since < self.timeout

    def _wait_result(self) -> ParseResult | StartResult | None:
        """The result if it arrives within 0.2 s, else None."""
        try:
            if self._conn.poll(0.2):
                return self._conn.recv()
        except (OSError, EOFError):
            pass
        return None

    def _fail_busy(self) -> None:
        """The worker died or took too long: answer the job with an error, restart."""
        job = self._busy
        took = time.monotonic() - self._busy_since
        why = (f"parsing took longer than {self.timeout:g} s" if self._proc.is_alive()
               else "the parse worker died")
        self._proc.kill()
        self._proc.join(5)
        self._conn.close()
        self.restarts += 1
        self._start_process()
        if not self._await_ready():
            self._proc.kill()
        if isinstance(job, StartRequest):
            self._finish(StartResult(job.seq, None, why, took))
            return
        document = job.payload if job.kind == "mission" else b""
        self._finish(ParseResult(job.seq, job.source, job.settings, document,
                                 mission_id(job.payload), None, why, took))

    def _finish(self, result: ParseResult | StartResult) -> None:
        with self._lock:
            self._busy = None
        self._on_result(result)

    def close(self) -> None:
        """Stop the reader and the worker process."""
        self._closed = True
        self._wake.set()
        if self._reader is None:
            return
        with contextlib.suppress(OSError):
            self._conn.close()
        self._proc.kill()
        self._proc.join(5)


def resubmitted(job: ParseJob, settings: SupervisorSettings) -> ParseJob:
    """The same job with new settings (parameters changed while it was parsed)."""
    return replace(job, settings=settings)

"""The parse worker process: results, latest-wins depth-1 queue, timeout, no GIL stall.

No DDS here: the worker is driven directly. The stall check runs a 50 Hz loop in this
process while the worker parses a heavy document, and compares its worst period with the
same loop while nothing parses (the machine's own jitter) and with the parse on a thread
(what the node did before, through the GIL).
"""

import contextlib
import multiprocessing
import os
import queue
import signal
import threading
import time

import pytest

from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.ros import parse_worker
from liepc_guidance.ros.parse_jobs import ParseJob, run_job
from liepc_guidance.ros.parse_worker import ParseWorker

SETTINGS = SupervisorSettings()
GOOD = b"name: real\nlegs:\n  - type: waypoints\n    waypoints: [[1000, 0, 0]]\n"


def heavy_document(size: int = 32 * 1024) -> bytes:
    """A flow-list mission just under the size limit: seconds of pure-Python YAML."""
    head = b"{legs: [{type: waypoints, waypoints: [[1000, 0, 0]]}], description: ["
    body = b"0, " * ((size - len(head) - 2) // 3)
    return head + body[:-2] + b"]}"


@pytest.fixture
def worker():
    results: queue.SimpleQueue = queue.SimpleQueue()
    w = ParseWorker(results.put, timeout=30.0)
    yield w, results
    w.close()


def job(seq: int, payload: bytes, kind: str = "mission") -> ParseJob:
    return ParseJob(seq, kind, payload, SETTINGS, "test")


def test_a_valid_mission_comes_back_parsed(worker):
    w, results = worker
    w.submit(job(1, GOOD))
    r = results.get(timeout=60)
    assert (r.seq, r.error, r.mid) == (1, "", mission_id(GOOD))
    assert r.mission.name == "real" and r.mission.legs[0].waypoints.shape == (1, 3)


def test_a_bad_mission_comes_back_with_the_reason(worker):
    w, results = worker
    w.submit(job(1, b"legs: [{type: loiter, pattern: circle, center: [0, 0], radius: 1e308,"
                    b" altitude: 0}]"))
    r = results.get(timeout=60)
    assert r.mission is None and "radius" in r.error


def test_close_stops_the_reader_before_it_closes_the_pipe(monkeypatch):
    import threading

    failures = []
    monkeypatch.setattr(threading, "excepthook", failures.append)
    results: queue.SimpleQueue = queue.SimpleQueue()
    for _ in range(3):
        w = ParseWorker(results.put, timeout=30.0)
        w.submit(job(1, GOOD))         # the reader busy with an answer, or waiting for one
        time.sleep(0.05)
        w.close()
        # joined, not left in recv() on a pipe closed under it (a TypeError in its thread)
        assert not w._reader.is_alive()
    assert failures == []


def test_a_stop_signal_to_the_group_leaves_the_worker_to_the_node(worker):
    """SIGINT/SIGTERM to the process group: the node stops, then kills its worker.

    The worker used to die of a SIGTERM at once; the reader then restarted it while the
    node was closing (the race of the next test).
    """
    w, results = worker
    w.submit(job(1, GOOD))
    assert results.get(timeout=60).error == ""
    for sig in (signal.SIGINT, signal.SIGTERM):
        os.kill(w._proc.pid, sig)
    time.sleep(0.5)
    assert w._proc.is_alive() and w.restarts == 0
    w.submit(job(2, GOOD))
    assert results.get(timeout=60).error == ""


def test_close_during_a_restart_leaves_no_worker_and_raises_nothing(monkeypatch):
    """The reader restarts a dead worker while ``close`` runs (a SIGTERM to the group).

    The restart's spawn is held for 0.5 s (a loaded machine); ``close`` comes in the middle.
    Before the fix ``close`` could meet the new process unstarted (its ``kill`` raises
    AttributeError: the likely exit 1 after a SIGTERM in CI once) or miss it.
    """
    failures = []
    monkeypatch.setattr(threading, "excepthook", failures.append)
    w = ParseWorker(queue.SimpleQueue().put, timeout=30.0)
    w.start()
    started = threading.Event()
    real_guard = getattr(parse_worker, "_stop_signals_ignored", contextlib.nullcontext)

    @contextlib.contextmanager
    def slow_spawn():   # wraps the worker's Process.start()
        if threading.current_thread() is not threading.main_thread():   # the restart
            started.set()
            time.sleep(0.5)
        with real_guard():
            yield

    monkeypatch.setattr(parse_worker, "_stop_signals_ignored", slow_spawn)
    os.kill(w._proc.pid, signal.SIGKILL)
    assert started.wait(30), "the reader did not restart the dead worker"
    w.close()
    assert not w._proc.is_alive() and not w._reader.is_alive()
    assert failures == []
    children = multiprocessing.active_children()
    assert not any(c.name == "liepc-parse" for c in children), children


def test_the_heavy_document_is_a_valid_mission():
    r = run_job(job(1, heavy_document()))
    assert r.error == "" and r.mission is not None


def test_latest_wins_twenty_heavy_documents_delay_the_real_one_by_one_parse(worker):
    w, results = worker
    heavy = heavy_document()
    superseded = 0
    start = time.monotonic()
    for k in range(20):
        superseded += w.submit(job(k, heavy + b" " * k)) is not None
    superseded += w.submit(job(99, GOOD)) is not None
    seen = []
    while not seen or seen[-1].seq != 99:
        seen.append(results.get(timeout=120))
    took = time.monotonic() - start
    heavy_parse = run_job(job(0, heavy)).seconds
    print(f"real mission answered {took:.2f} s after 20 heavy ones (one heavy parse "
          f"{heavy_parse:.2f} s); parsed {len(seen) - 1} heavy, {superseded} superseded")
    assert seen[-1].error == "" and seen[-1].mission.name == "real"
    assert len(seen) - 1 <= 2 and superseded >= 18
    assert took < 3 * heavy_parse + 15.0  # worker start-up (spawn) included


def test_a_parse_that_takes_too_long_is_killed_and_the_worker_restarted():
    results: queue.SimpleQueue = queue.SimpleQueue()
    w = ParseWorker(results.put, timeout=0.3)
    try:
        w.submit(job(1, GOOD))                      # waits for the start-up of the worker
        assert results.get(timeout=60).error == ""
        w.submit(job(2, heavy_document(128 * 1024)))
        r = results.get(timeout=60)
        assert r.seq == 2 and "parsing took longer than" in r.error, r   # CPU or wall
        w.timeout = 30.0
        w.submit(job(3, GOOD))
        assert results.get(timeout=60).error == "" and w.restarts == 1
    finally:
        w.close()


def test_the_timeout_counts_the_workers_cpu_not_a_stall_of_the_machine(monkeypatch):
    """A job whose worker gets no CPU for 1.5x the timeout still finishes (SIGSTOP = starved).

    Beyond the wall limit (4x) it is ended. The stop also makes the job "starved", so the
    worker is lifted out of SCHED_IDLE and finishes on a loaded machine too.
    """
    import os
    import signal

    from liepc_guidance.ros import worker_priority

    # Lifted sooner than in the node, so that a loaded machine cannot starve the stopped
    # job's end past the wall limit.
    monkeypatch.setattr(worker_priority, "LADDER", ((0.0, None), (1.0, 15), (3.0, 0)))
    results: queue.SimpleQueue = queue.SimpleQueue()
    w = ParseWorker(results.put, timeout=2.0)
    try:
        w.submit(job(1, GOOD))
        assert results.get(timeout=60).error == ""
        os.kill(w._proc.pid, signal.SIGSTOP)      # no CPU at all, as under SCHED_IDLE on a
        w.submit(job(2, GOOD + b"# 2\n"))         # busy machine
        time.sleep(3.0)
        os.kill(w._proc.pid, signal.SIGCONT)
        r = results.get(timeout=60)
        assert (r.seq, r.error) == (2, "") and w.restarts == 0, r
        os.kill(w._proc.pid, signal.SIGSTOP)      # starved beyond the wall limit: ended
        w.submit(job(3, GOOD + b"# 3\n"))
        r = results.get(timeout=60)
        assert r.seq == 3 and "no CPU for it" in r.error and w.restarts == 1, r
    finally:
        w.close()


def test_the_worker_is_idle_class_and_escalated_while_a_job_runs_long(monkeypatch):
    import os

    from liepc_guidance.ros.parse_worker import IDLE_ENV
    from liepc_guidance.ros.worker_priority import LADDER, WORKER_NICENESS, WorkerPriority

    monkeypatch.setenv(IDLE_ENV, "1")   # opt-in (the default is the fixed +15)
    results: queue.SimpleQueue = queue.SimpleQueue()
    w = ParseWorker(results.put)
    try:
        w.submit(job(1, GOOD))
        assert results.get(timeout=60).error == ""
        pids = [int(t) for t in os.listdir(f"/proc/{w._proc.pid}/task")]
        assert len(pids) > 1                      # the DDS-free worker still has threads
        if not w.priority.idle:
            pytest.skip("no right to leave SCHED_IDLE here: the worker runs at nice +15")
        assert {os.sched_getscheduler(t) for t in pids} == {os.SCHED_IDLE}
        p = w.priority
        assert [p.for_age(a) for a in (None, 0.0, LADDER[1][0], LADDER[2][0] + 1)] == \
            [None, None, WORKER_NICENESS, 0]
        p.update(LADDER[1][0])                    # a job running long: normal class, +15
        assert {os.sched_getscheduler(t) for t in pids} == {os.SCHED_OTHER}
        assert {os.getpriority(os.PRIO_PROCESS, t) for t in pids} == {
            min(19, p.base + WORKER_NICENESS)}
        p.update(None)                            # done: idle again
        assert {os.sched_getscheduler(t) for t in pids} == {os.SCHED_IDLE}
        fixed = WorkerPriority(w._proc.pid, idle=False)   # the default
        assert fixed.for_age(None) == fixed.for_age(LADDER[1][0] - 0.1) == WORKER_NICENESS
        # Starved for 10 s (a start-up under load took 57 s at +15): the node's own share.
        assert fixed.for_age(LADDER[1][0]) == 0
        assert {os.sched_getscheduler(t) for t in pids} == {os.SCHED_OTHER}
    finally:
        w.close()


def worst_period(seconds: float) -> float:
    """Worst period of a 50 Hz sleep loop in this thread, s."""
    last, worst = time.perf_counter(), 0.0
    end = last + seconds
    while last < end:
        time.sleep(0.02)
        now = time.perf_counter()
        worst, last = max(worst, now - last), now
    return worst


def test_parsing_in_the_worker_does_not_stall_this_process(worker):
    w, results = worker
    w.submit(job(0, GOOD))
    results.get(timeout=60)                          # started
    heavy = heavy_document(128 * 1024)
    control = worst_period(1.5)
    w.submit(job(1, heavy))
    with_process = worst_period(1.5)
    results.get(timeout=60)
    thread = threading.Thread(target=run_job, args=(job(2, heavy),))
    thread.start()
    with_thread = worst_period(1.5)
    thread.join()
    print(f"worst 50 Hz period: idle {control * 1e3:.1f} ms, parse in the worker process "
          f"{with_process * 1e3:.1f} ms, parse on a thread {with_thread * 1e3:.1f} ms")
    assert with_process <= max(0.05, control + 0.02)


def test_a_route_is_built_in_the_worker_as_it_is_here(worker):
    import numpy as np

    from liepc_guidance.core.models import ModelParams
    from liepc_guidance.core.route import RouteReference
    from liepc_guidance.core.switching import SwitchParams, WaypointSwitcher
    from liepc_guidance.core.types import AircraftState

    w, results = worker
    wps = np.array([[2000.0 * i, 3000.0 * (i % 2), 500.0] for i in range(1, 30)])
    params = ModelParams()
    switcher = WaypointSwitcher(wps, np.zeros(3), params.min_turn_radius, SwitchParams())
    state = AircraftState(np.array([0.0, 0.0, 500.0, 0.0, 0.0]))
    request = RouteReference.request_for_leg(switcher, state, params, token=7)
    w.submit(request)
    r = results.get(timeout=120)
    assert r.token == 7 and r.error == ""
    local = request.build()
    np.testing.assert_array_equal(r.geometry.waypoint_s, local.waypoint_s)
    assert r.geometry.fly_over == local.fly_over and r.geometry.unserved == local.unserved
    assert r.geometry.path.segments == local.path.segments


def _cdr_string(payload: bytes) -> bytes:
    cdr = b"\x00\x01\x00\x00" + (len(payload) + 1).to_bytes(4, "little") + payload + b"\x00"
    return cdr + b"\x00" * (-len(cdr) % 4)


def test_the_intake_rejects_before_decoding_with_the_reasons_of_before():
    from liepc_guidance.ros.mission_intake import IntakeRejected, screen

    limit = SETTINGS.limits.max_bytes
    raw = _cdr_string(b"x" * (limit + 100))
    big = screen("mission", raw, SETTINGS)
    assert isinstance(big, IntakeRejected)
    assert big.reason == f"mission message is {len(raw)} bytes, limit {limit + 12} " \
                         "(not decoded)"
    assert big.mid == mission_id(b"x" * (limit + 100))      # hashed whole below 16x
    huge = screen("mission", _cdr_string(b"x" * (17 * limit)), SETTINGS)
    assert huge.mid == mission_id(_cdr_string(b"x" * (17 * limit))[:4096])   # its prefix
    assert "undecodable mission message" in screen("mission", b"\x01\x02", SETTINGS).reason
    path = screen("path", b"\x00" * (limit + 1), SETTINGS)
    assert path.reason.startswith("mission/path message is")
    assert screen("mission", _cdr_string(GOOD), SETTINGS) == GOOD


def test_the_intake_parses_the_latest_sample_and_skips_a_timed_out_one():
    from liepc_guidance.ros.mission_intake import (
        IntakeResult,
        IntakeSettings,
        IntakeSpec,
        MissionIntake,
    )

    sent: queue.SimpleQueue = queue.SimpleQueue()
    skip = frozenset({mission_id(b"name: slow\n" + GOOD)})
    intake = MissionIntake(IntakeSpec("n_intake", "/", "/mission", "/mission/path",
                                      IntakeSettings(3, SETTINGS, skip)), sent.put)
    for k in range(3):
        intake._on_sample("mission", _cdr_string(GOOD + b"# %d\n" % k),
                          {"source_timestamp": 100 + k})
    threading.Thread(target=intake._parse_loop, daemon=True).start()
    results = [m for m in (sent.get(timeout=30) for _ in range(3))
               if isinstance(m, IntakeResult)]
    (r,) = results
    assert r.version == 3 and r.superseded == 2 and r.result.document == GOOD + b"# 2\n"
    assert r.stamp == 102                       # the parsed sample's source timestamp
    assert r.result.mission.name == "real" and r.result.visuals is not None
    intake._on_sample("mission", _cdr_string(b"name: slow\n" + GOOD), {})   # skipped
    intake._on_sample("mission", _cdr_string(GOOD), {})
    assert [m for m in (sent.get(timeout=30) for _ in range(3))
            if isinstance(m, IntakeResult)][0].result.document == GOOD

"""The resume file's crash consistency, in-process (core/resume.py).

The node's restarts over DDS are test_faults.py / test_safety.py.

The mission is written once when accepted, the progress after every status; a crash can
stop the writes after any file operation, or inside one. Whatever is left must load as a
consistent pair: the last mission whose write completed, with its own latest progress or,
if the progress on disk is another mission's (or there is none), at its start.
"""

import json
import logging
import os
from pathlib import Path

import pytest
from test_supervisor import DOC, MID, STEP, TELEPORT, Flight, state

from liepc_guidance.core import resume as resume_module
from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.resume import FileResumeStore, ResumeWrite, mission_path
from liepc_guidance.core.supervisor import MissionSupervisor
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.core.types import AircraftState

OTHER = b"name: other\nlegs:\n  - type: waypoints\n    waypoints: [[0, 3000, 0], [3000, 3000, 0]]\n"
OTHER_ID = mission_id(OTHER)


class Recording:
    """A store that keeps every write in order (and what a crash would have left)."""

    def __init__(self) -> None:
        self.ops: list[tuple[str, tuple]] = []

    def load(self):
        return None

    def save_mission(self, mid, document):
        self.ops.append(("mission", (mid, document)))

    def save_progress(self, record):
        self.ops.append(("progress", (dict(record),)))


def fly_two_missions(sup_writes: list[ResumeWrite]) -> None:
    """Mission DOC to waypoint 1, then OTHER accepted and flown to its waypoint 1.

    ``sup_writes`` gets every call's :attr:`Outputs.saves` (a node's deferred writes).
    """
    sup = MissionSupervisor(SupervisorSettings(gate=TELEPORT), store=Recording(),
                            deferred_writes=True)
    stamp = 0

    def odom(s: AircraftState):
        nonlocal stamp
        stamp += STEP
        sup_writes.append(sup.on_odometry(stamp, s, stamp * 1e-9).saves)

    sup_writes.append(sup.start().saves)
    sup_writes.append(sup.on_document(DOC, "mission").saves)
    odom(state())
    odom(state(3000.0, 0.0, 0.0, 1.57))            # DOC: waypoint 0 reached
    sup_writes.append(sup.on_document(OTHER, "mission").saves)
    odom(state(3000.0, 0.0, 0.0, 1.57))
    odom(state(0.0, 3000.0, 0.0, 0.0))             # OTHER: waypoint 0 reached


def file_ops(writes: list[ResumeWrite | None]) -> list[tuple[str, tuple]]:
    """The file operations a node performs for these writes, in order."""
    ops = []
    for w in writes:
        if w is None:
            continue
        if w.mission is not None:
            ops.append(("mission", w.mission))
        if w.progress is not None:
            ops.append(("progress", (w.progress,)))
    return ops


def expected_after(ops: list[tuple[str, tuple]]) -> tuple[str, int, int] | None:
    """(mission id, leg, waypoint) a restart must resume at after ``ops`` (None: nothing)."""
    mid, point = None, (0, 0)
    for kind, args in ops:
        if kind == "mission":
            mid, point = args[0], (0, 0)
        elif args[0]["mission_id"] == mid:
            point = (args[0]["leg"], max(args[0]["waypoint"], 0))
    return None if mid is None else (mid, *point)


def test_a_crash_after_any_write_leaves_a_consistent_pair(tmp_path):
    writes: list[ResumeWrite | None] = []
    fly_two_missions(writes)
    ops = file_ops(writes)
    kinds = [k for k, _ in ops]
    assert kinds.count("mission") == 2                 # once per accepted mission
    assert kinds.index("mission") == 0 and kinds[kinds.index("mission", 1) - 1] == "progress"
    assert all(len(json.dumps(a[0])) < 200 for k, a in ops if k == "progress")
    interesting = kinds.index("mission", 1) + 1
    for k in range(len(ops) + 1):                      # the crash comes after k operations
        path = str(tmp_path / f"crash{k}" / "p.json")
        os.makedirs(os.path.dirname(path))
        store = FileResumeStore(path)
        for kind, args in ops[:k]:
            (store.save_mission if kind == "mission" else store.save_progress)(*args)
        want = expected_after(ops[:k])
        if k == interesting:   # OTHER's mission written, its first progress not yet
            assert want == (OTHER_ID, 0, 0)
            assert json.loads(Path(path).read_text())["mission_id"] == MID
        f = Flight(SupervisorSettings(resume_file=path))     # the restarted node
        if want is None:
            assert f.sup.mission is None and f.last.state == "idle"
            continue
        assert f.sup.status.mission_id == want[0], k
        f.odom(state(-5000.0, -5000.0))                 # far from every waypoint
        started = "started" if want[1:] == (0, 0) else f"resumed at leg 0 waypoint {want[2]}"
        assert f.last.event == started, (k, f.last.event)
        assert (f.sup.guidance.leg_index, f.sup.guidance.waypoint_index) == want[1:]
        assert f.sup.counters["resume_file_errors"] == 0


def test_a_stale_progress_of_another_mission_is_ignored(tmp_path):
    path = tmp_path / "p.json"
    store = FileResumeStore(str(path))
    store.save_mission(MID, DOC)
    store.save_progress({"mission_id": OTHER_ID, "leg": 1, "waypoint": 1, "completed": True})
    assert store.load() == {"mission_id": MID, "leg": 0, "waypoint": 0, "completed": False,
                            "document": DOC.decode()}
    f = Flight(SupervisorSettings(resume_file=str(path)))
    f.odom(state())
    assert (f.last.event, f.last.waypoint, f.last.state) == ("started", 0, "active")


def test_an_interrupted_progress_write_leaves_the_previous_record(tmp_path, monkeypatch):
    path = tmp_path / "p.json"
    first = Flight(SupervisorSettings(resume_file=str(path)))
    first.send(DOC)
    first.odom(state())
    first.odom(state(3000.0, 0.0, 0.0, 1.57))           # waypoint 1 active, saved
    before = path.read_bytes()

    class Killed(BaseException):
        """The process dies: nothing after this point runs."""

    def die_half_way(tmp, final):
        with open(tmp, "r+b") as fh:                    # a torn temporary file...
            fh.truncate(len(fh.read()) // 2)
        raise Killed                                    # ...and no rename
    monkeypatch.setattr(resume_module.os, "replace", die_half_way)
    with pytest.raises(Killed):
        first.odom(state(3000.0, 3000.0, 0.0, 1.57))    # completed: this write is cut
    monkeypatch.undo()
    assert path.read_bytes() == before and (tmp_path / "p.json.tmp").exists()
    second = Flight(SupervisorSettings(resume_file=str(path)))   # the restarted node
    second.odom(state(3000.0, 100.0, 0.0, 1.57))
    assert second.last.event == "resumed at leg 0 waypoint 1"
    assert second.sup.counters["resume_file_errors"] == 0
    second.odom(state(3000.0, 3000.0, 0.0, 1.57))       # the next write replaces the torn one
    assert json.loads(path.read_text())["completed"] is True


def test_deferred_writes_happen_only_when_the_caller_writes(tmp_path):
    store = Recording()
    sup = MissionSupervisor(SupervisorSettings(gate=TELEPORT), store=store,
                            deferred_writes=True)
    sup.start()
    out = sup.on_document(DOC, "mission")
    assert store.ops == [] and out.saves.mission == (MID, DOC)
    assert out.saves.progress["mission_id"] == MID
    sup.write(out.saves)
    assert [k for k, _ in store.ops] == ["mission", "progress"]
    out = sup.on_odometry(STEP, state(3000.0, 0.0, 0.0, 1.57), 0.02)
    assert len(out.statuses) >= 2 and out.saves.mission is None   # latest wins
    assert out.saves.progress["waypoint"] == out.statuses[-1].waypoint == 1
    assert len(store.ops) == 2


def test_the_earlier_single_record_file_still_resumes(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"mission_id": MID, "document": DOC.decode(), "leg": 0,
                                "waypoint": 1, "legs_completed": 0, "completed": False}))
    f = Flight(SupervisorSettings(resume_file=str(path)))
    f.odom(state(3000.0, 100.0, 0.0, 1.57))
    assert f.last.event == "resumed at leg 0 waypoint 1"
    assert "document" not in json.loads(path.read_text())        # now the two files
    assert json.loads((tmp_path / "p.mission.json").read_text())["mission_id"] == MID


def test_a_mission_file_that_does_not_match_its_id_is_refused(tmp_path):
    path = tmp_path / "p.json"
    (tmp_path / "p.mission.json").write_text(json.dumps({"mission_id": OTHER_ID,
                                                         "document": DOC.decode()}))
    f = Flight(SupervisorSettings(resume_file=str(path)))
    assert f.sup.counters["resume_file_errors"] == 1 and f.sup.mission is None
    assert any(level == logging.WARNING and "does not match" in text for level, text in f.log)
    assert mission_path("/x/node.json") == "/x/node.mission.json"
    assert mission_path("/x/node") == "/x/node.mission.json"


def test_a_mission_write_that_failed_is_retried_and_no_progress_written_meanwhile(tmp_path):
    class Flaky(FileResumeStore):
        fail = True

        def save_mission(self, mid, document):
            if self.fail:
                raise OSError("disk full")
            super().save_mission(mid, document)

    path = tmp_path / "p.json"
    store = Flaky(str(path))
    f = Flight(store=store)
    f.send(DOC)
    f.odom(state())
    f.odom(state(3000.0, 0.0, 0.0, 1.57))               # waypoint 1: progress not written
    assert not path.exists() and f.sup.counters["resume_file_errors"] == 3
    store.fail = False
    f.odom(state(3000.0, 100.0, 0.0, 1.57))             # no status: nothing written yet
    assert not path.exists()
    f.sup.on_wall_tick(f.wall + 1.0)                    # a status: the mission, its progress
    assert store.load()["mission_id"] == MID and store.load()["waypoint"] == 1
    assert f.sup.counters["resume_file_errors"] == 3

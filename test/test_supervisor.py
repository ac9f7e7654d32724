"""The mission supervisor's state machine, in-process (no DDS; the node only relays it).

Odometry is crafted (positions the aircraft jumps to) or comes from the kinematic plant
in this process; the wall clock is a number the test advances.
"""

import json
import logging
import math
import time
from dataclasses import replace

import numpy as np
import pytest
import yaml

from liepc_guidance.core.events import EventKind
from liepc_guidance.core.guidance import Guidance, level_rate
from liepc_guidance.core.mission import Geofence, mission_id, parse_mission
from liepc_guidance.core.odometry_gate import GateParams
from liepc_guidance.core.resume import FileResumeStore
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.supervisor import MissionSupervisor
from liepc_guidance.core.supervisor_io import SupervisorSettings, parse_result
from liepc_guidance.core.types import AircraftState, GuidanceConfig
from sim_node.plant import Plant, PlantParams

DOC = b"name: wp\nlegs:\n  - type: waypoints\n    waypoints: [[3000, 0, 0], [3000, 3000, 0]]\n"
MID = mission_id(DOC)
STEP = 20_000_000  # 50 Hz, ns
# The aircraft jumps to crafted positions here: the odometry gate's kinematic checks are
# off (test_odometry_gate.py tests them), its time rules stay.
TELEPORT = GateParams(plausibility=False)


def assert_heads_for(reference: np.ndarray, waypoint: tuple[float, float]) -> None:
    """The reference point is on the way from the aircraft (near the origin) to ``waypoint``.

    On a waypoint leg the law tracks a carrot on the leg at a bounded look-ahead distance
    (issue 13), so the reference is not the waypoint itself but lies towards it.
    """
    bearing = math.atan2(reference[1], reference[0])
    assert abs(bearing - math.atan2(waypoint[1], waypoint[0])) < math.radians(2.0), reference
    assert math.hypot(reference[0], reference[1]) <= math.hypot(*waypoint) + 1e-9


def state(x=0.0, y=0.0, z=0.0, psi=0.0, gamma=0.0) -> AircraftState:
    """An aircraft at (x, y, z) flying at 150 m/s along psi."""
    full = np.array([x, y, z, psi, gamma])
    v = 150.0 * np.array([math.cos(psi), math.sin(psi), gamma])
    return AircraftState(full=full, ground_velocity=v)


class Flight:
    """A supervisor, its log, and an odometry clock (stamp and wall advance together)."""

    def __init__(self, settings: SupervisorSettings | None = None, store=None) -> None:
        self.log: list[tuple[int, str]] = []
        settings = settings or SupervisorSettings()
        if settings.gate == GateParams():
            settings = replace(settings, gate=TELEPORT)
        self.sup = MissionSupervisor(settings,
                                     log=lambda level, text, *_: self.log.append((level, text)),
                                     store=store)
        self.stamp, self.wall = 0, 0.0
        self.statuses: list[MissionStatus] = list(self.sup.start().statuses)

    def odom(self, s: AircraftState, dt_ns: int = STEP):
        self.stamp += dt_ns
        self.wall += dt_ns * 1e-9
        out = self.sup.on_odometry(self.stamp, s, self.wall)
        self.statuses += out.statuses
        return out

    def send(self, document: bytes, source: str = "mission"):
        out = self.sup.on_document(document, source)
        self.statuses += out.statuses
        return out

    @property
    def last(self) -> MissionStatus:
        return self.statuses[-1]


# -- accept, duplicate, reject -----------------------------------------------------------------
def test_no_command_before_a_mission_then_accepted_started_and_answered():
    f = Flight()
    assert f.last.state == "idle" and f.last.message == "guidance node started"
    assert f.odom(state()).command is None
    out = f.send(DOC)
    assert out.active == DOC
    # The odometry that nothing answered is answered now: a lockstep plant waits for it.
    assert out.command is not None and out.command.stamp_ns == f.stamp
    assert [(s.state, s.event) for s in out.statuses] == [("accepted", "from mission"),
                                                          ("active", "started")]
    assert (f.last.mission_id, f.last.leg, f.last.waypoint) == (MID, 0, 0)
    assert f.odom(state()).command.stamp_ns == f.stamp
    assert f.sup.counters["missions_accepted"] == 1
    assert f.sup.counters["commands_published"] == 2


def test_statuses_carry_the_stamp_of_their_update():
    f = Flight()
    assert f.last.stamp_ns == 0                      # start-up: no update yet
    f.odom(state())
    f.send(DOC)
    assert [s.stamp_ns for s in f.statuses[-2:]] == [f.stamp, f.stamp]
    out = f.odom(state(3000.0, 0.0, 0.0, 1.57))      # waypoint 0 reached in this update
    assert out.statuses and all(s.stamp_ns == f.stamp == out.command.stamp_ns
                                for s in out.statuses)


def test_a_mission_accepted_without_odometry_starts_at_the_first():
    f = Flight()
    out = f.send(DOC)
    assert out.command is None and [s.state for s in out.statuses] == ["accepted"]
    out = f.odom(state())
    assert [(s.state, s.event) for s in out.statuses] == [("active", "started")]


def test_the_same_document_again_changes_nothing():
    f = Flight()
    f.send(DOC)
    f.odom(state())
    f.odom(state(3000.0, 0.0, 0.0, 1.57))           # waypoint 0 reached
    assert f.last.waypoint == 1
    out = f.send(DOC)
    assert [s.event for s in out.statuses] == ["mission already loaded"]
    assert out.active is None and f.sup.counters["missions_duplicate"] == 1
    f.odom(state(3000.0, 100.0, 0.0, 1.57))
    assert (f.sup.guidance.waypoint_index, f.last.waypoint) == (1, 1)


def test_a_rejected_document_leaves_the_running_mission():
    f = Flight()
    f.send(DOC)
    f.odom(state())
    bad = b"legs: [{type: loiter, radius: 5}]"
    out = f.send(bad)
    rejected, back = out.statuses
    assert (rejected.mission_id, rejected.state) == (mission_id(bad), "rejected")
    assert rejected.reason and rejected.message.startswith("rejected: ")
    assert (back.mission_id, back.state) == (MID, "active")
    assert back.event == f"mission {mission_id(bad)} rejected"
    assert out.active is None and f.sup.mission.name == "wp"
    assert f.sup.counters["missions_rejected"] == 1
    assert f.sup.reject("abc", "undecodable").statuses[0].state == "rejected"
    assert f.sup.counters["missions_rejected"] == 2


def test_a_circle_the_wind_makes_unflyable_is_refused_forecast_or_estimated():
    rmin = SupervisorSettings().config.params.min_turn_radius
    # 1.1 R_min: downwind in 15 m/s the ground speed is 1.1 V, so the bank limit holds no
    # ground-track radius below 1.21 R_min.
    circle = (f"legs: [{{type: loiter, pattern: circle, center: [0, 0], "
              f"radius: {1.1 * rmin:.1f}, altitude: 0}}]").encode()
    forecast = Flight(SupervisorSettings(mission_wind=15.0))
    rejected = forecast.send(circle).statuses[0]
    assert rejected.state == "rejected" and "in the 15.0 m/s wind" in rejected.reason
    assert "estimated" not in rejected.reason

    calm, windy = Flight(), Flight()
    for f, wind in ((calm, 0.0), (windy, 15.0)):
        f.send(DOC)
        for _ in range(5):
            s = state()
            f.odom(AircraftState(full=s.full, ground_velocity=s.ground_velocity
                                 + np.array([wind, 0.0, 0.0])))
    rejected, back = windy.send(circle).statuses
    assert rejected.state == "rejected" and "in the 15.0 m/s wind" in rejected.reason
    assert rejected.reason.endswith("(the wind estimated from odometry)")
    assert (back.mission_id, back.state) == (MID, "active")   # the running mission flies on
    assert windy.sup.mission.name == "wp"
    assert calm.send(circle).statuses[0].state == "accepted"  # the same circle in calm air


def test_a_wind_rising_over_a_running_loiter_is_warned_and_the_loiter_flies_on():
    rmin = SupervisorSettings().config.params.min_turn_radius
    radius = 1.1 * rmin   # flyable downwind up to V (sqrt(1.1) - 1) = 7.3 m/s
    circle = (f"legs: [{{type: loiter, pattern: circle, center: [0, 0], "
              f"radius: {radius:.1f}, altitude: 0}}]").encode()
    f = Flight()
    f.send(circle)
    plant = Plant(PlantParams(), np.array([radius, 0.0, 0.0, math.pi / 2, 0.0]))  # on it, ccw

    def fly(wind: float, seconds: float) -> None:
        plant.params = replace(plant.params, wind=(wind, 0.0))
        for _ in range(round(seconds * 50)):
            out = f.odom(AircraftState(full=plant.measure(),
                                       ground_velocity=plant.ground_velocity()))
            plant.step(0.02, out.command.bank, out.command.gamma_rate)

    fly(0.0, 3.0)
    assert f.last.state == "active" and f.last.warning == "" and int(f.last.level) == 0
    fly(15.0, 8.0)
    raised = [s for s in f.statuses if s.event == "wind warning raised"]
    assert len(raised) == 1 and f.sup.counters["wind_warnings"] == 1
    assert raised[0].warning.startswith("leg 0: field 'radius'")
    assert "cannot be flown in the 1" in raised[0].warning
    assert (f.last.state, f.last.mission_id) == ("active", mission_id(circle))
    assert f.last.warning == raised[0].warning and int(f.last.level) == 1   # WARN
    fly(0.0, 15.0)
    assert [s.event for s in f.statuses].count("wind warning cleared") == 1
    assert f.last.warning == "" and int(f.last.level) == 0
    assert any(text.startswith("wind ") and "flyable again" in text for _, text in f.log)


def test_a_new_mission_replaces_the_running_one_at_once():
    f = Flight()
    f.send(DOC)
    f.odom(state())
    other = b"legs:\n  - type: waypoints\n    waypoints: [[-2000, 500, 0]]\n"
    f.send(other)
    out = f.odom(state())
    assert_heads_for(out.command.output.reference[:2], (-2000.0, 500.0))
    assert f.last.mission_id == mission_id(other)


def test_a_burst_of_missions_ends_with_the_last():
    f = Flight()
    f.send(DOC)
    f.odom(state())
    docs = [(f"name: b{i}\nlegs:\n  - type: waypoints\n"
             f"    waypoints: [[{-1000 * (i + 1)}, 500, 0]]\n").encode() for i in range(5)]
    for doc in docs:
        f.send(doc)
    out = f.odom(state())
    assert_heads_for(out.command.output.reference[:2], (-5000.0, 500.0))
    assert (f.last.mission_id, f.last.name) == (mission_id(docs[-1]), "b4")
    assert f.sup.counters["missions_accepted"] == 6


def test_events_become_one_status_each_and_completion_holds():
    f = Flight()
    f.send(b"legs:\n  - type: waypoints\n    waypoints: [[3000, 0, 0]]\n")
    f.odom(state())
    out = f.odom(state(3000.0, 0.0, 0.0))
    kinds = [s.mission_event.kind for s in out.statuses]
    assert kinds == [EventKind.WAYPOINT_REACHED, EventKind.LEG_COMPLETED,
                     EventKind.MISSION_COMPLETED]
    assert [s.event for s in out.statuses] == ["waypoint 0 reached", "leg 0 completed",
                                               "mission completed"]
    assert f.last.state == "completed" and f.sup.status.mission_event is None
    out = f.odom(state(3100.0, 0.0, 0.0, 0.0, 0.05))
    assert out.command.output.hold and out.command.bank == 0.0
    assert out.statuses == []                      # nothing new to report


# -- odometry checks -----------------------------------------------------------------------------
def test_duplicate_out_of_order_and_clock_reset_stamps():
    f = Flight(SupervisorSettings(time_reset_threshold=1.0))
    f.send(DOC)
    f.odom(state())
    assert f.odom(state(), dt_ns=0).command is None                  # same stamp
    assert f.odom(state(), dt_ns=-30_000_000).command is None        # 30 ms back
    f.stamp += 30_000_000
    f.sup.on_odometry_error("not_finite", "NaN")
    c = f.sup.counters
    assert (c["odom_dropped_duplicate"], c["odom_dropped_out_of_order"],
            c["odom_dropped_not_finite"], c["odom_received"]) == (1, 1, 1, 4)
    # 5 s back: one sample is not a new time base (a second publisher could send it)...
    t = f.stamp - 5 * 10**9
    assert f.sup.on_odometry(t, state(), f.wall + 0.02).command is None
    assert c["odom_dropped_time_jump"] == 1 and c["clock_resets"] == 0
    # ... three agreeing ones after 0.5 s without the old stream are (a restarted plant),
    # silence the node observed running (its stale timer ticks at 10 Hz meanwhile).
    for k in range(1, 7):
        f.sup.on_wall_tick(f.wall + 0.1 * k)
    outs = [f.sup.on_odometry(t + k * STEP, state(), f.wall + 0.6 + 0.02 * k) for k in (1, 2)]
    assert [o.command is not None for o in outs] == [False, True]
    assert c["clock_resets"] == 1
    assert any("new time base" in text for _, text in f.log)


def test_timer_mode_answers_the_latest_odometry_once():
    f = Flight(SupervisorSettings(control_mode="timer"))
    f.send(DOC)
    assert f.odom(state()).command is None
    first = f.sup.on_control_tick(f.wall).command
    assert first.stamp_ns == f.stamp
    assert f.sup.on_control_tick(f.wall).command is None              # nothing new
    # Faster odometry than the control rate: the latest, at most once per period.
    for _ in range(5):
        assert f.odom(state(), dt_ns=1_000_000).command is None
    assert f.sup.on_control_tick(f.wall).command.stamp_ns == f.stamp


def test_timer_mode_answers_every_odometry_at_the_control_rate():
    """Odometry at the control rate beats with the timer: a late tick must not skip one."""
    f = Flight(SupervisorSettings(control_mode="timer"))
    f.send(DOC)
    answered = []
    for k in range(50):
        before = f.stamp
        out = f.odom(state(150.0 * 0.02 * k))             # 50 Hz, the timer's period
        if out.command is not None:
            answered.append(out.command.stamp_ns)
            assert out.command.stamp_ns == before         # the previous one, late
        if k % 5 != 4:                                    # every fifth tick comes late
            tick = f.sup.on_control_tick(f.wall).command
            if tick is not None:
                answered.append(tick.stamp_ns)
    answered.append(f.sup.on_control_tick(f.wall).command.stamp_ns)   # the last one
    assert answered == sorted(set(answered))
    assert len(answered) == 50


# -- stale odometry -------------------------------------------------------------------------------
def test_stale_odometry_gives_the_safe_command_then_recovers():
    f = Flight(SupervisorSettings(stale_timeout=0.5))
    assert f.sup.on_wall_tick(100.0).command is None        # no odometry ever: nothing
    f.send(DOC)
    f.odom(state(gamma=0.04))
    last_stamp, last_wall = f.stamp, f.wall
    assert f.sup.on_wall_tick(last_wall + 0.5).command is None
    out = f.sup.on_wall_tick(last_wall + 0.6)
    (stale,) = out.statuses
    assert (stale.state, stale.reason, stale.event) == (
        "stale_odometry", "no valid odometry for 0.5 s", "odometry stale")
    cmd = out.command
    level_time = GuidanceConfig().level_time
    assert cmd.bank == 0.0 and cmd.output is None
    assert cmd.gamma_rate == pytest.approx(
        level_rate(0.04 * math.exp(-0.6 / level_time), GuidanceConfig().params, level_time))
    assert cmd.stamp_ns == last_stamp + int(0.6 * 1e9)
    again = f.sup.on_wall_tick(last_wall + 0.7)
    assert again.statuses == [] and again.command.stamp_ns > cmd.stamp_ns
    assert f.sup.counters["stale_events"] == 1
    assert f.sup.counters["safe_commands_published"] == 2
    f.wall += 0.7
    out = f.odom(state())
    assert [(s.state, s.event) for s in out.statuses] == [("active", "odometry back")]
    assert out.command.output is not None and not f.sup.stale


def test_a_mission_accepted_while_stale_starts_at_the_next_odometry():
    f = Flight()
    f.send(DOC)
    f.odom(state())                                     # answered
    f.sup.on_wall_tick(f.wall + 1.0)
    assert f.sup.stale
    other = b"legs:\n  - type: waypoints\n    waypoints: [[-2000, 500, 0]]\n"
    out = f.send(other)
    assert out.command is None and f.last.state == "accepted"
    f.wall += 1.0
    out = f.odom(state())
    assert_heads_for(out.command.output.reference[:2], (-2000.0, 500.0))
    assert [(s.state, s.event) for s in out.statuses] == [("accepted", "odometry back"),
                                                          ("active", "started")]


def test_stale_before_any_mission_sends_nothing():
    f = Flight()
    f.odom(state())
    assert f.sup.on_wall_tick(f.wall + 1.0).command is None
    assert f.sup.stale and f.sup.counters["stale_events"] == 1
    assert f.sup.counters["safe_commands_published"] == 0


# -- law failures ---------------------------------------------------------------------------------
def test_a_failing_law_gives_the_hold_command_and_the_reason():
    f = Flight()
    f.send(DOC)
    f.odom(state())
    real = f.sup.guidance.step
    f.sup.guidance.step = lambda *a: (_ for _ in ()).throw(RuntimeError("boom"))
    out = f.odom(state(gamma=0.05))
    assert out.command.output.hold and out.command.bank == 0.0
    assert ("hold", "hold command") in [(s.state, s.event) for s in out.statuses]
    assert f.last.state == "hold"
    assert "boom" in f.last.reason and f.sup.counters["law_errors"] == 1
    f.sup.guidance.step = lambda *a: replace(real(*a), bank=math.nan)
    f.odom(state())
    assert "non-finite" in f.last.reason and f.sup.counters["nonfinite_commands"] == 1
    f.sup.guidance.step = real
    out = f.odom(state())
    assert (f.last.state, f.last.event, f.last.reason) == ("active", "guidance law back", "")
    assert not out.command.output.hold


# -- resume --------------------------------------------------------------------------------------
def progress(leg=0, waypoint=1, state_name="active", mid=MID) -> MissionStatus:
    return MissionStatus(mission_id=mid, state=state_name, leg=leg, waypoint=waypoint,
                         legs_completed=leg, waypoints_completed=waypoint)


HISTORY = SupervisorSettings(resume_from_status=True)


def test_history_is_ignored_unless_the_user_named_it():
    """A forged latched status cannot skip waypoints or complete a mission by default."""
    f = Flight()
    f.sup.on_status(progress(waypoint=1))
    f.sup.on_status(replace(progress(waypoint=1), state="completed"))
    f.send(DOC)
    f.odom(state())
    assert (f.last.event, f.last.waypoint, f.last.state) == ("started", 0, "active")


def test_history_before_the_mission_sets_where_it_starts():
    f = Flight(HISTORY)
    f.sup.on_status(progress(waypoint=1))
    f.sup.on_status(progress(waypoint=0))               # less progress: ignored
    f.sup.on_status(progress(state_name="rejected"))    # not progress at all
    f.send(DOC)
    f.odom(state(3000.0, 100.0, 0.0, 1.57))
    assert f.last.event == "resumed at leg 0 waypoint 1"
    assert (f.last.leg, f.last.waypoint) == (0, 1)


def test_history_arriving_while_the_mission_waits_or_runs_moves_it_on():
    f = Flight(HISTORY)
    f.send(DOC)
    f.sup.on_status(progress(waypoint=1))               # pending: the start point moves
    f.odom(state(3000.0, 100.0, 0.0, 1.57))
    assert f.last.event == "resumed at leg 0 waypoint 1"
    g = Flight(HISTORY)
    g.send(DOC)
    g.odom(state())
    out = g.sup.on_status(progress(waypoint=1))         # running behind: jumps ahead
    assert [s.event for s in out.statuses] == ["resumed from the status history"]
    assert g.sup.guidance.waypoint_index == 1
    done = replace(progress(waypoint=-1), state="completed", legs_completed=1)
    out = g.sup.on_status(done)                         # finished in the earlier run
    assert g.sup.guidance.done and out.statuses[-1].state == "completed"


def test_history_after_the_window_is_ignored():
    f = Flight(HISTORY)
    f.sup.end_history()
    f.sup.on_status(progress(waypoint=1))
    f.send(DOC)
    f.odom(state())
    assert f.last.event == "started"


def test_resume_file_round_trip_and_completed_mission(tmp_path):
    path = tmp_path / "progress.json"
    first = Flight(SupervisorSettings(resume_file=str(path)))
    first.send(DOC)
    first.odom(state())
    first.odom(state(3000.0, 0.0, 0.0, 1.57))           # waypoint 0 reached
    saved = json.loads(path.read_text())                # the progress: no document
    assert (saved["mission_id"], saved["leg"], saved["waypoint"], saved["completed"]) == (
        MID, 0, 1, False) and "document" not in saved
    mission = json.loads((tmp_path / "progress.mission.json").read_text())
    assert mission["document"].encode() == DOC and mission["mission_id"] == MID
    second = Flight(SupervisorSettings(resume_file=str(path)))   # a restarted node
    assert [s.state for s in second.statuses] == ["accepted", "accepted"]
    assert second.statuses[0].event == "from resume file"
    second.odom(state(3000.0, 100.0, 0.0, 1.57))
    assert second.last.event == "resumed at leg 0 waypoint 1"
    # Completed: a restart holds instead of flying the mission again.
    second.odom(state(3000.0, 3000.0, 0.0, 1.57))
    assert json.loads(path.read_text())["completed"] is True
    third = Flight(SupervisorSettings(resume_file=str(path)))
    out = third.odom(state(3000.0, 3000.0, 0.0, 1.57))
    assert third.last.event == "mission already completed" and out.command.output.hold


@pytest.mark.parametrize("content", ["{not json", "[]", json.dumps({"document": "x"}),
                                     json.dumps({"document": 5, "leg": 0, "waypoint": 0,
                                                 "completed": False})])
def test_an_unreadable_resume_file_is_counted_and_ignored(tmp_path, content):
    path = tmp_path / "progress.json"
    path.write_text(content)
    f = Flight(SupervisorSettings(resume_file=str(path)))
    assert f.sup.counters["resume_file_errors"] == 1
    assert f.sup.mission is None and f.last.state == "idle"
    assert any(level == logging.WARNING and "resume file" in text for level, text in f.log)


def test_a_resume_store_that_cannot_write_is_counted_and_commands_go_on():
    class Broken:
        def load(self):
            return None

        def save_mission(self, mid, document):
            raise OSError("disk full")

        def save_progress(self, record):
            raise OSError("disk full")

    f = Flight(store=Broken())
    f.send(DOC)
    assert f.odom(state()).command is not None
    assert f.sup.counters["resume_file_errors"] == 2       # accepted, started


def test_file_store_replaces_atomically(tmp_path):
    store = FileResumeStore(str(tmp_path / "p.json"))
    assert store.load() is None
    store.save_mission(MID, DOC)
    store.save_progress({"mission_id": MID, "leg": 0, "waypoint": 1, "completed": False})
    store.save_progress({"mission_id": MID, "leg": 0, "waypoint": 2, "completed": False})
    assert store.load() == {"mission_id": MID, "leg": 0, "waypoint": 2, "completed": False,
                            "document": DOC.decode()}
    assert not (tmp_path / "p.json.tmp").exists()
    assert not (tmp_path / "p.mission.json.tmp").exists()


# -- geofence ------------------------------------------------------------------------------------
def test_fence_exit_returns_home_then_resumes_inside():
    fence = Geofence(home=(0.0, 0.0), radius=4000.0)
    config = GuidanceConfig()
    settings = SupervisorSettings(fence=fence, resume_delay=0.1,
                                  return_radius=2 * config.params.min_turn_radius)
    f = Flight(settings)
    outside = b"legs:\n  - type: waypoints\n    waypoints: [[5000, 0, 0]]\n"
    rejected = f.send(outside).statuses[0]
    assert rejected.state == "rejected" and "geofence" in rejected.reason
    f.send(b"legs:\n  - type: waypoints\n    waypoints: [[2000, 0, 0]]\n")
    # Closed loop with the plant: start outside, flying away from home.
    plant = Plant(PlantParams(), np.array([4500.0, 0.0, 0.0, 0.0, 0.0]))
    farthest, seen = 0.0, []
    for _ in range(6000):
        s = plant.measure()
        out = f.odom(AircraftState(full=s, ground_velocity=plant.ground_velocity()))
        seen += [st.state for st in out.statuses]
        plant.step(0.02, out.command.bank, out.command.gamma_rate)
        farthest = max(farthest, math.hypot(*plant.state[:2]))
        if "outside_fence" in seen and f.last.state == "active":
            break
    assert "outside_fence" in seen and f.last.state == "active", f.last
    assert f.last.event == "back inside the fence: resuming"
    exit_status = next(s for s in f.statuses if s.state == "outside_fence")
    assert "fence radius" in exit_status.reason and exit_status.level.name == "WARN"
    assert farthest < 4500.0 + 2 * settings.return_radius  # it turned back
    assert f.sup.counters["fence_exits"] == 1


# -- parameters ----------------------------------------------------------------------------------
def test_parameter_changes_apply_re_parse_or_are_refused():
    f = Flight()
    f.send(b"legs:\n  - type: waypoints\n    waypoints: [[3000, 0, 0]]\n")
    f.odom(state())
    base = f.sup.settings
    assert f.sup.mission.legs[0].acceptance_radius == 50.0
    # The running mission is parsed again: legs without their own radius take the new one.
    wider = replace(base, config=replace(base.config, switch=replace(base.config.switch,
                                                                     acceptance_radius=120.0)))
    assert f.sup.change_settings(wider) == ""
    assert f.sup.mission.legs[0].acceptance_radius == 120.0
    assert f.sup.guidance.mission is f.sup.mission and f.sup.guidance.leg_index == 0
    planar = replace(wider, config=replace(base.config, model="planar"))
    assert "during a mission" in f.sup.change_settings(planar)
    narrow = replace(wider, fence=Geofence(home=(0.0, 0.0), radius=1000.0))
    assert "running mission would be rejected" in f.sup.change_settings(narrow)
    assert f.sup.settings is wider
    c = f.sup.counters
    assert (c["parameter_changes_applied"], c["parameter_changes_refused"]) == (1, 2)
    assert f.odom(state()).command is not None


def test_a_document_parsed_under_old_settings_is_parsed_again():
    f = Flight()
    old = f.sup.settings
    result = parse_result(DOC, old)                     # the worker thread's result
    f.sup.change_settings(replace(old, config=replace(
        old.config, switch=replace(old.config.switch, acceptance_radius=200.0))))
    f.sup.on_parsed(DOC, "mission", old, result)
    assert f.sup.mission.legs[0].acceptance_radius == 200.0


def test_the_supervised_flight_equals_the_bare_guidance():
    """Supervision adds nothing to the commands of a mission flown without incident."""
    doc = yaml.safe_dump({"legs": [{"type": "waypoints", "waypoints": [[1000, 0, 0],
                                                                       [1000, 1000, 100]]}]})
    config = GuidanceConfig()
    f = Flight(SupervisorSettings(config=config))
    f.send(doc.encode())
    bare = Guidance(config)
    plant = Plant(PlantParams(), np.zeros(5))
    for k in range(1, 400):
        s = AircraftState(full=plant.measure(), ground_velocity=plant.ground_velocity())
        cmd = f.odom(s).command
        if k == 1:
            bare.start(parse_mission(doc, config.params.min_turn_radius), f.stamp / 1e9, s)
        ref = bare.step(f.stamp / 1e9, s, 0.02)
        assert (cmd.bank, cmd.gamma_rate) == (ref.bank, ref.gamma_rate)
        plant.step(0.02, cmd.bank, cmd.gamma_rate)


# -- issue 16: hold without a mission, the gate in the loop, a route started elsewhere ---------
def test_a_flying_aircraft_without_a_mission_gets_a_hold_loiter():
    f = Flight()
    assert f.odom(state(500.0, 0.0, 800.0)).command is None    # one sample: time not moving
    out = f.odom(state(503.0, 0.0, 800.0))
    assert out.command is not None and abs(out.command.bank) > 0.1   # entering the circle
    (hold,) = out.statuses
    assert hold.state == "hold" and "no mission" in hold.reason
    assert f.sup.counters["idle_holds"] == 1
    for k in range(2, 20):
        assert f.odom(state(500.0 + 3.0 * k, 0.0, 800.0)).command is not None
    f.send(DOC)                                                # a mission ends the hold
    assert f.last.state == "active" and f.sup.counters["idle_holds"] == 1


def test_a_parked_aircraft_or_a_waiting_lockstep_plant_gets_no_hold():
    f = Flight()
    parked = AircraftState(np.zeros(5), np.zeros(3))
    for _ in range(5):
        assert f.odom(parked).command is None
    g = Flight()                                  # a lockstep plant re-offering its state
    for k in range(5):
        assert g.sup.on_odometry(STEP, state(), 0.5 * k).command is None


def test_odometry_refused_by_the_gate_is_never_answered_and_named_in_the_stale_reason():
    f = Flight(SupervisorSettings())                             # the real gate
    f.sup = MissionSupervisor(SupervisorSettings(), log=lambda *a: None)
    f.sup.start()
    f.send(DOC)
    f.odom(state())
    assert f.odom(state(20_000.0), dt_ns=1_000_000).command is None   # 20 km in 1 ms
    assert f.sup.counters["odom_dropped_position_jump"] == 1
    out = f.sup.on_wall_tick(f.wall + 0.6)
    assert "moved 20000" in out.statuses[0].reason


def test_a_route_mission_is_started_by_the_route_builder_while_the_aircraft_holds():
    requests = []
    sup = MissionSupervisor(replace(SupervisorSettings(), gate=TELEPORT),
                            route_builder=requests.append)
    sup.start()
    doc = (b"legs:\n  - type: waypoints\n    reference: route\n"
           b"    waypoints: [[3000, 0, 0], [3000, 3000, 0]]\n")
    sup.on_document(doc, "mission")
    out = sup.on_odometry(STEP, state(), 0.02)
    (req,) = requests
    assert out.command is not None and out.statuses[-1].event == "building the route"
    assert sup.status.state == "hold"
    assert sup.on_odometry(2 * STEP, state(3.0), 0.04).command is not None   # holding
    out = sup.on_route_built(req.token, req.build(), "")
    assert out.statuses[-1].event == "started (route built)" and not sup.guidance.awaiting_route
    assert sup.on_odometry(3 * STEP, state(6.0), 0.06).command.output.hold is False


def _route_doc(n: int, first: dict) -> bytes:
    rng = np.random.default_rng(5)
    wps = np.column_stack((rng.uniform(-20000, 20000, (n, 2)), rng.uniform(0, 100, n)))
    return yaml.safe_dump({"name": "two legs", "legs": [first, {
        "type": "waypoints", "reference": "route", "waypoints": wps.tolist()}]}).encode()


def test_a_1000_waypoint_route_as_the_second_leg_never_stalls_the_commands():
    """Issue 16: the leg change asks for the route and holds; no call builds it (seconds)."""
    requests = []
    sup = MissionSupervisor(replace(SupervisorSettings(), gate=TELEPORT),
                            route_builder=requests.append)
    sup.start()
    short = {"type": "loiter", "pattern": "circle", "center": [0, 3000], "radius": 3000,
             "altitude": 0, "duration": 0.5}
    sup.on_document(_route_doc(1000, short), "mission")
    worst, k, holds = 0.0, 0, 0
    while k < 100:
        k += 1
        s = state(150.0 * 0.02 * k)
        begin = time.perf_counter()
        out = sup.on_odometry(k * STEP, s, 0.02 * k)
        worst = max(worst, time.perf_counter() - begin)
        assert out.command is not None and math.isfinite(out.command.bank)
        holds += bool(requests)
    (req,) = requests
    assert len(req.waypoints) == 1000 and sup.guidance.leg_index == 1
    assert sup.status.state == "hold" and holds > 50
    print(f"worst supervisor call over the leg change {worst * 1e3:.1f} ms")
    assert worst < 0.5       # building the route here took seconds (13.8 s before issue 16)
    sup.on_route_built(req.token, req.build(), "")
    assert sup.status.event == "route built"
    out = sup.on_odometry((k + 1) * STEP, state(150.0 * 0.02 * (k + 1)), 0.02 * (k + 1))
    assert out.command.output.hold is False and out.command.output.leg_index == 1


def test_a_route_leg_restarted_by_a_clock_reset_is_rebuilt_elsewhere():
    requests = []
    sup = MissionSupervisor(replace(SupervisorSettings(), gate=TELEPORT),
                            route_builder=requests.append)
    sup.start()
    sup.on_document(DOC.replace(b"waypoints\n", b"waypoints\n    reference: route\n"),
                    "mission")
    sup.on_odometry(STEP, state(), 0.02)
    sup.on_route_built(requests[0].token, requests[0].build(), "")
    assert sup.on_odometry(2 * STEP, state(3.0), 0.04).command.output.hold is False
    sup._clock_reset(STEP)          # the gate confirmed a new time base
    out = sup.on_odometry(3 * STEP, state(6.0), 0.06)
    assert len(requests) == 2 and out.command is not None and sup.status.state == "hold"
    sup.on_route_built(requests[0].token, requests[0].build(), "")   # stale: ignored
    assert sup.guidance.awaiting_route
    sup.on_route_built(requests[1].token, requests[1].build(), "")
    assert sup.on_odometry(4 * STEP, state(9.0), 0.08).command.output.hold is False


def test_a_parameter_change_validates_the_running_mission_without_decoding_it(monkeypatch):
    import liepc_guidance.core.supervisor_io as io

    f = Flight()
    f.send(DOC)
    f.odom(state())
    monkeypatch.setattr(io, "load_document", lambda *a: pytest.fail("decoded again"))
    base = f.sup.settings
    wider = replace(base, config=replace(base.config, switch=replace(base.config.switch,
                                                                     acceptance_radius=120.0)))
    assert f.sup.change_settings(wider) == ""
    assert f.sup.mission.legs[0].acceptance_radius == 120.0
    small = replace(wider, limits=replace(wider.limits, max_bytes=20))
    assert "limit 20" in f.sup.change_settings(small)


def test_a_route_leg_that_cannot_serve_a_waypoint_holds_and_says_which_and_why():
    """Issue 13: never flown (the switcher would wait at the waypoint forever), reported."""
    from liepc_guidance.core.route import UnservableRouteError
    from liepc_guidance.core.switching import SwitchParams

    requests = []
    config = replace(GuidanceConfig(), switch=SwitchParams(max_orbits=0.5))
    sup = MissionSupervisor(replace(SupervisorSettings(), gate=TELEPORT, config=config),
                            route_builder=requests.append)
    sup.start()
    # Waypoint 0 is 229 m above and 137 m ahead: climbing circles about it, on which a
    # switcher that gives up after half a turn abandons it. Waypoint 1 is level with it
    # (a descent to it would start early since branch climb9, and serve waypoint 0).
    doc = (b"legs:\n  - type: waypoints\n    reference: route\n    acceptance_radius: 150\n"
           b"    waypoints: [[37, 132, 229], [-208, 128, 229], [-343, -85, 288]]\n")
    sup.on_document(doc, "mission")
    sup.on_odometry(STEP, state(psi=-2.15), 0.02)
    (req,) = requests
    with pytest.raises(UnservableRouteError) as err:
        req.build()
    out = sup.on_route_built(req.token, None, str(err.value))
    assert sup.status.state == "hold" and sup.guidance.awaiting_route
    assert "cannot build the route: waypoint 0 cannot be served" in sup.status.reason
    assert "orbit rule" in sup.status.reason
    assert out.statuses[-1].event == "cannot build the route: holding"
    out = sup.on_odometry(2 * STEP, state(3.0, psi=-2.15), 0.04)   # the hold flies on
    assert out.command is not None and math.isfinite(out.command.bank)
    assert sup.status.state == "hold" and sup.guidance.awaiting_route

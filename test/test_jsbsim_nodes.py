"""The JSBSim plant over real DDS: liepc-bringup --plant jsbsim, recorded to a bag.

One short c172x loiter in the default run; it is also the check that the lockstep run
equals the offline simulator for the JSBSim plant (same commands, same states). Longer
flights (f16 loiter, c172x route) are @slow.
"""

import math
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml

from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.share import airframe
from liepc_guidance.tools.simulator import simulate
from sim_node.jsbsim_plant import JSBSimParams

pytest.importorskip("rclpy")
pytest.importorskip("jsbsim")
from liepc_guidance.bags.reader import read_bag

pytestmark = pytest.mark.ros


def _recorder_pid(bag: Path) -> int | None:
    """The pid of the recorder writing ``bag`` (from /proc), or None."""
    for entry in Path("/proc").iterdir():
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"liepc_guidance.ros.recorder" in argv and str(bag).encode() in argv:
            return int(entry.name)
    return None


def _stall(proc: subprocess.Popen, bag: Path, stop_s: float, period_s: float) -> tuple:
    """SIGSTOP the recorder ``stop_s`` of every ``period_s``; (stops, stdout, stderr).

    From the mission's publish until ``proc`` (liepc-bringup) ends.
    """
    lines: list[str] = []
    published = threading.Event()

    def read() -> None:
        for line in proc.stdout:
            lines.append(line)
            if "published" in line:
                published.set()
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    stderr = threading.Thread(target=lambda: lines_err.append(proc.stderr.read()), daemon=True)
    lines_err: list[str] = []
    stderr.start()
    published.wait(120.0)
    pid = _recorder_pid(bag)
    stops = 0
    while pid is not None and proc.poll() is None:
        time.sleep(period_s - stop_s)
        try:
            os.kill(pid, signal.SIGSTOP)
            time.sleep(stop_s)
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:
            break
        stops += 1
    proc.wait()
    reader.join(10.0)
    stderr.join(10.0)
    return stops, "".join(lines), "".join(lines_err)


def _fly(tmp_path: Path, aircraft: str, doc: dict, wall_timeout: float,
         stall: tuple[float, float] | None = None, compose: bool = False):
    """Fly ``doc`` with liepc-bringup in lockstep, recorded; return (flight, offline).

    ``stall`` = (stop, period) s: the recorder is stopped (SIGSTOP) that long that often
    for the whole run, a recorder descheduled on a loaded machine made repeatable.
    ``compose``: the plant and the guidance in one process (``--compose``).
    """
    mission_file = tmp_path / "mission.yaml"
    mission_file.write_text(yaml.safe_dump(doc))
    bag = tmp_path / "bag"
    proc = subprocess.Popen(
        [sys.executable, "-m", "liepc_guidance.ros.bringup", "--plant", "jsbsim",
         "--aircraft", aircraft, "--mission", str(mission_file), "--lockstep",
         "--record", str(bag), "--namespace", f"j{uuid.uuid4().hex[:8]}",
         "--wall-timeout", str(wall_timeout), *(["--compose"] if compose else [])],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        if stall:
            stops, stdout, stderr = _stall(proc, bag, *stall)
        else:
            stops, (stdout, stderr) = 0, proc.communicate(timeout=wall_timeout + 60)
    finally:
        proc.kill()
    out = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    assert not stall or stops > 0
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "mission completed" in out.stdout and "Traceback" not in out.stdout + out.stderr
    flight = read_bag(bag, progress=False)
    frame = airframe(aircraft)
    config = frame.configure(GuidanceConfig())
    offline = simulate(parse_mission(doc, config.params.min_turn_radius), config, np.zeros(5),
                       2000.0, plant=JSBSimParams(airframe=frame), angles_from_velocity=True)
    assert offline.completed
    return flight, offline


def _on_grid(t: np.ndarray, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(grid indices present, index of their first row in ``t``).

    Rows off the grid are ignored: a guidance node that went stale while waiting for its
    mission publishes safe commands stamped with its own clock.
    """
    first: dict[int, int] = {}
    k_rows = np.round(t * 50.0).astype(int)
    for i, k in enumerate(k_rows):
        if abs(t[i] * 50.0 - k) < 1e-6:
            first.setdefault(int(k), i)
    ks = np.round(grid * 50.0).astype(int)
    present = np.array([i for i, k in enumerate(ks) if int(k) in first], dtype=int)
    return present, np.array([first[int(ks[i])] for i in present], dtype=int)


def _assert_same_flight(flight, offline, exact_until: float = math.inf) -> None:
    """Same commands and states to a tight tolerance up to ``exact_until`` s.

    After that (routes, where the law's bank command rides its limit and switches
    bang-bang) the one-ulp rounding of the velocity through the odometry's twist grows
    (0.8 m after 65 s on the c172x route): there the events must still coincide and the
    tracks stay within metres.
    """
    s = flight.series
    def waypoint_events(events):
        return [(t, str(e)) for t, e in events if str(e).startswith("waypoint")]

    assert waypoint_events(s.events) == waypoint_events(offline.events)
    n = len(offline.t)
    steps, rows = _on_grid(s.t, offline.t)
    assert len(steps) == n, (f"{n - len(steps)} commands missing from the bag; the recorder "
                             f"counted lost {flight.recorder_lost}, before its first "
                             f"{flight.recorder_before_first}")
    # The recorder may join the plant's odometry a moment late (DDS discovery on a busy
    # machine): compare what it has, which must include the end of the flight.
    seen, odom = _on_grid(flight.odom_t, offline.t)
    assert len(seen) > 0.8 * n and seen[-1] == n - 1
    track = np.abs(flight.odom_state[odom, :3] - offline.state[seen, :3])
    assert np.max(track) < 5.0
    exact = offline.t[steps] <= exact_until
    steps, rows = steps[exact], rows[exact]
    exact = offline.t[seen] <= exact_until
    seen, odom = seen[exact], odom[exact]
    # JSBSim is deterministic: the same commands give the same states. The only
    # difference is the rounding of psi/gamma through the odometry's quaternion and twist.
    assert np.max(np.abs(flight.odom_state[odom, :3] - offline.state[seen, :3])) < 1e-6
    assert np.max(np.abs(s.bank[rows] - offline.bank[steps])) < 1e-9
    # (1e-9 again: the join's later replans, each from the odometry's rounded psi, parted
    # the c172x's gamma-rate commands by 1.7e-9 rad/s; since JOIN_REPLAN_OFF_M it keeps
    # its plan, and the f16's replans stay within 1e-9 here)
    assert np.max(np.abs(s.gamma_rate[rows] - offline.gamma_rate[steps])) < 1e-9


@pytest.mark.parametrize("compose", [False, True], ids=["processes", "composed"])
def test_c172x_loiter_over_dds_recorded_and_equal_to_offline(tmp_path, compose):
    # composed: the recorder, in a process of its own, keeps up with the faster loop too
    doc = {"name": "c172x loiter", "legs": [{"type": "loiter", "pattern": "circle",
                                             "center": [0, 0], "radius": 600, "altitude": 0,
                                             "duration": 40}]}
    flight, offline = _fly(tmp_path, "c172x", doc, 120.0, compose=compose)
    assert flight.topic_counts and not flight.warnings
    # The recorder counts what it lost (publication sequence gaps) into the bag: nothing,
    # and the bag itself must agree (every command of the flight is in it).
    assert flight.recorder_lost is not None and not any(flight.recorder_lost.values()), \
        flight.recorder_lost
    _assert_same_flight(flight, offline)
    # the guidance holds the loiter on the 6-DOF plant (ENU about the airframe's origin)
    s = flight.series
    # (up to the offline end: the bringup flies on, wings level, until it sees completion)
    last = (s.t > offline.t[-1] - 15.0) & (s.t <= offline.t[-1] + 1e-9)
    radial = np.hypot(s.state[last, 0], s.state[last, 1]) - 600.0
    assert np.sqrt(np.mean(radial**2)) < 5.0
    assert np.max(np.abs(s.state[last, 2])) < 5.0


def test_a_stalled_recorder_records_every_command_or_counts_the_loss(tmp_path):
    """The recorder stopped 0.15 s of every 0.4 s (a 25x lockstep: 190 steps per stop).

    Before the fix (main d6259e2) it lost 46 commands (counted only on stdout) and the
    last ~170 odometry messages without a trace, and its sockets dropped ~3900 datagrams.
    Now the bag holds every command, or metadata.yaml counts exactly what is missing.
    """
    doc = {"name": "c172x loiter", "legs": [{"type": "loiter", "pattern": "circle",
                                             "center": [0, 0], "radius": 600, "altitude": 0,
                                             "duration": 10}]}
    flight, offline = _fly(tmp_path, "c172x", doc, 120.0, stall=(0.15, 0.4))
    lost = flight.recorder_lost
    assert lost is not None
    n = len(offline.t)
    steps, _ = _on_grid(flight.series.t, offline.t)
    cmd = next(t for t in lost if t.endswith("/cmd"))
    before = (flight.recorder_before_first or {}).get(cmd, 0)
    # every command of the flight is in the bag, or counted: lost in between, or before
    # the first one received (a late match; liepc-bringup waits for it, so none here)
    assert n - len(steps) == lost[cmd] + before, (lost, flight.recorder_before_first)
    assert before == 0
    seen, _ = _on_grid(flight.odom_t, offline.t)
    assert seen[-1] == n - 1       # the tail: the odometry up to the end of the mission
    assert not any(lost.values()), lost   # with 4 MiB socket buffers: nothing lost at all


@pytest.mark.slow
def test_f16_loiter_over_dds_equals_offline(tmp_path):
    doc = {"name": "f16 loiter", "legs": [{"type": "loiter", "pattern": "circle",
                                           "center": [0, 0], "radius": 2000, "altitude": 0,
                                           "duration": 120}]}
    flight, offline = _fly(tmp_path, "f16", doc, 300.0)
    _assert_same_flight(flight, offline)


@pytest.mark.slow
def test_c172x_route_over_dds_equals_offline(tmp_path):
    doc = {"name": "c172x route", "legs": [{"type": "waypoints", "waypoints": [
        [2000, 0, 0], [2000, 2000, 50], [0, 2000, 50], [0, 0, 0]]}]}
    flight, offline = _fly(tmp_path, "c172x", doc, 300.0)
    _assert_same_flight(flight, offline, exact_until=40.0)

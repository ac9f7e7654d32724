"""Soak: the real nodes in lockstep with missions repeated, nothing dropped, nothing growing.

The default run flies a few simulated minutes (a short loop mission, repeated); the slow
one six simulated hours of the paper mission, bounded in wall time. Both go through
:func:`liepc_guidance.tools.soak.run_soak`, the same function the benchmark uses.
"""

import math
import os

import pytest
import yaml
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import serialize_message

from liepc_guidance.ros.conversions import mission_id, set_stamp
from liepc_guidance.tools.soak import (
    Bucket,
    SoakConfig,
    SoakLimits,
    SoakResult,
    mission_documents,
    read_rss_kb,
    run_soak,
)
from liepc_guidance.tools.soak_observer import SequenceGaps, stamp_of

# A closed loop of four waypoints with a climb and a descent: about 50 s per lap,
# ending where it started, so that lap after lap flies the same geometry.
LOOP = {"name": "soak_loop", "legs": [{"type": "waypoints", "waypoints": [
    [2000.0, 0.0, 0.0], [2000.0, 2000.0, 80.0], [0.0, 2000.0, 80.0], [0.0, 0.0, 0.0]]}]}


# -- the runner's parts, without DDS -----------------------------------------------------------


def test_stamp_is_read_from_raw_cdr():
    msg = Vector3Stamped()
    set_stamp(msg.header.stamp, 1234 * 1_000_000_000 + 567)
    assert stamp_of(serialize_message(msg)) == 1234 * 1_000_000_000 + 567


def test_the_observer_counts_the_samples_it_missed():
    gaps = SequenceGaps()
    for seq in (1, 2, 5):          # before a mission: followed, not counted
        gaps.take(seq, counting=False)
    for seq in (6, 9, 10, None):   # 7 and 8 missed; a sample without a number counts nothing
        gaps.take(seq, counting=True)
    assert gaps.missed == 2
    gaps.take(1, counting=True)    # a new writer starts over
    gaps.take(3, counting=True)
    assert gaps.missed == 3


def test_rss_is_read_from_proc():
    rss, hwm = read_rss_kb(os.getpid())
    assert 0 < rss <= hwm
    assert read_rss_kb(2**22 + 12345) == (0, 0)  # no such process


def test_repeated_missions_are_new_missions(tmp_path):
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(LOOP))
    docs = mission_documents(str(path))
    first, second = next(docs), next(docs)
    assert mission_id(first.encode()) != mission_id(second.encode())
    assert yaml.safe_load(first)["legs"] == yaml.safe_load(second)["legs"] == LOOP["legs"]


def bucket(period: float, rss: int) -> Bucket:
    return Bucket(sim_time=0.0, wall_time=0.0, steps=10, period_ms_p50=period,
                  period_ms_p95=period, period_ms_max=period, latency_ms_p50=0.5,
                  latency_ms_p95=0.5, rss_kb={"guidance_node": rss})


def passing_result() -> SoakResult:
    return SoakResult(config={}, missions_sent=3, missions_completed=2,
                      # 2 odometry messages before the first mission, rightly unanswered
                      node_counters_start={"guidance_node": {"odom_received": "2",
                                                             "commands_published": "0"}},
                      buckets=[bucket(1.0, 70_000), bucket(1.2, 70_100)],
                      rss_start_kb={"guidance_node": 70_000},
                      rss_end_kb={"guidance_node": 70_100},
                      odometry_seen=10_000,
                      node_counters={"sim_node": {"lockstep_timeouts": "0",
                                                  "commands_unmatched": "3"},
                                     "guidance_node": {"odom_received": "10",
                                                       "odom_dropped_duplicate": "2",
                                                       "commands_published": "6",
                                                       # a host stall: 3 safe commands,
                                                       # unmatched at the plant, no loss
                                                       "safe_commands_published": "3"}},
                      exit_codes={"sim_node": 0, "guidance_node": 0})


@pytest.mark.parametrize("spoil, expected", [
    (lambda r: setattr(r, "unanswered_odometry", 171), "dropped commands"),
    (lambda r: setattr(r, "unmatched_commands", 21), "dropped commands"),
    # what the observer missed itself is forgiven, and only that
    (lambda r: setattr(r, "observer_lost_commands", 120), "dropped commands"),
    (lambda r: r.node_counters["sim_node"].update(lockstep_timeouts="3"), "lockstep_timeouts"),
    (lambda r: r.node_counters["sim_node"].update(commands_unmatched="4"), "commands_unmatched"),
    (lambda r: r.node_counters["guidance_node"].update(commands_published="5"), "answered 5 of 6"),
    (lambda r: r.node_counters["guidance_node"].update(law_errors="1"), "law_errors"),
    (lambda r: r.node_counters.clear(), "no counters"),
    (lambda r: r.rss_end_kb.update(guidance_node=200_000), "RSS grew"),
    (lambda r: r.buckets.append(bucket(10.0, 70_100)), "latency grew"),
    (lambda r: setattr(r, "missions_completed", 0), "no mission completed"),
    (lambda r: r.exit_codes.update(guidance_node=-9), "exited with -9"),
    (lambda r: setattr(r, "error", "sim_node exited during the run"), "exited during"),
])
def test_each_kind_of_failure_is_reported(spoil, expected):
    result = passing_result()
    # 150 unanswered at a busy observer that missed 140 commands itself: 10 left, within
    # the tolerance (0.2 % of 10000 steps)
    result.unanswered_odometry, result.observer_lost_commands = 150, 140
    assert result.problems() == []
    spoil(result)
    problems = result.problems()
    assert any(expected in p for p in problems), problems


# -- over DDS ----------------------------------------------------------------------------------


def check(result: SoakResult, cfg: SoakConfig, limits: SoakLimits) -> None:
    summary = (f"{result.sim_seconds:.0f} sim s in {result.wall_seconds:.0f} wall s, "
               f"missions {result.missions_completed}/{result.missions_sent}, RSS "
               f"{result.rss_start_kb} -> {result.rss_end_kb} kB, loop period p50 "
               f"{result.latency_start_end()} ms")
    print(summary)
    assert result.problems(limits) == [], summary
    assert result.reached_sim_seconds, summary
    assert result.commands_seen >= 0.9 * cfg.sim_seconds * cfg.rate, summary
    guidance, start = (r["guidance_node"] for r in (result.node_counters,
                                                     result.node_counters_start))
    # Once a mission ran, every odometry the node took was answered by one command.
    assert (int(guidance["commands_published"]) - int(start["commands_published"])
            == int(guidance["odom_received"]) - int(start["odom_received"])), (start, guidance)
    # A duplicate stamp is dropped by design; the only source of one is the plant offering
    # its state again (before the first answer, or after a host stall), which it counts.
    sim = result.node_counters["sim_node"]
    resent = int(sim["odom_published"]) - int(sim["steps"]) - 1
    assert int(guidance["odom_dropped_duplicate"]) <= max(resent, 0), (guidance, sim)
    assert all(guidance[k] == "0" for k in guidance
               if k.startswith("odom_dropped") and k != "odom_dropped_duplicate"), guidance
    # Unmatched at the plant: only safe commands sent while a host stall paused the loop.
    assert (int(result.node_counters["sim_node"]["commands_unmatched"])
            <= int(guidance["safe_commands_published"]))
    assert all(rss > 0 for rss in result.rss_start_kb.values())
    assert all(math.isfinite(b.period_ms_p50) for b in result.buckets)


@pytest.mark.ros
def test_short_soak_in_lockstep(tmp_path):
    mission = tmp_path / "loop.yaml"
    mission.write_text(yaml.safe_dump(LOOP))
    cfg = SoakConfig(sim_seconds=180.0, wall_limit=150.0, mission=str(mission), warmup=20.0,
                     bucket=30.0)
    result = run_soak(cfg)
    check(result, cfg, SoakLimits())
    assert result.missions_completed >= 2, "the loop mission should be flown repeatedly"
    assert len(result.buckets) >= 5


@pytest.mark.ros
@pytest.mark.slow
def test_six_hour_soak_in_lockstep():
    hours = float(os.environ.get("LIEPC_SOAK_HOURS", "6"))
    cfg = SoakConfig(sim_seconds=hours * 3600.0, wall_limit=float(
        os.environ.get("LIEPC_SOAK_WALL_LIMIT", "4500")), warmup=120.0, bucket=300.0)
    result = run_soak(cfg)
    # Over hours the interpreter's RSS settles within a few MB; 20 MB would be a leak.
    check(result, cfg, SoakLimits(rss_growth_kb=20_000.0))
    assert result.missions_completed >= 10


@pytest.mark.parametrize("argv, words", [
    (["--sim-hours", "-1"], "must be positive"),
    (["--wall-limit", "0"], "must be positive"),
    (["--mission", "/nonexistent/mission.yaml"], "cannot read"),
])
def test_cli_refuses_bad_input_before_starting_anything(argv, words, capsys):
    from liepc_guidance.tools.soak import main

    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_cli_refuses_an_invalid_mission(tmp_path, capsys):
    from liepc_guidance.tools.soak import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("legs: 3\n")
    assert main(["--mission", str(bad)]) == 2
    assert "legs" in capsys.readouterr().err

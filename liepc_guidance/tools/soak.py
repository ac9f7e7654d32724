"""Soak runner: the real nodes in lockstep for hours of simulated time, missions repeated.

``run_soak(SoakConfig(...))`` starts ``sim_node`` (lockstep, as fast as possible) and
``guidance_node`` as separate processes, publishes a mission, and each time it completes
publishes it again under a new name (so it is a new mission, not a duplicate), until the
simulated time is reached or the wall-time budget runs out. An in-process observer sees
every odometry and every command (raw CDR, only the stamps are read) and measures:

* **dropped commands**, from the nodes' own counters: the plant's lockstep timeouts (in
  lockstep the plant steps only on the command answering its odometry, so a timeout is
  a lost command) and unmatched commands, and the guidance's commands published against
  odometry accepted. The guidance's stale-odometry detector runs on the wall clock: if
  the host stalls the loop for longer than its timeout (0.5 s), the guidance sends safe
  commands, which the plant counts as unmatched; those are reported
  (``stale_events``), not failures, since no odometry went unanswered. The observer
  also matches stamps itself (the two topics reach it in either order, so a stamp is
  judged once a simulated second old); a busy observer can lose messages (the writers
  are reliable keep-last: ``cmd`` keeps 50 samples, so a reader descheduled for more
  than 50 steps, ~55 ms at 900 steps/s, loses what it had not taken). It counts its own
  loss from the writers' sequence numbers (:mod:`.soak_observer`): an unanswered
  odometry is a dropped command only beyond the commands the observer itself missed,
  and the rest fails the run above ``observer_tolerance`` of the steps;
* **latency**: the lockstep loop period, i.e. the wall time between successive odometry
  messages at the observer (plant -> guidance -> plant and the plant's step: a slower
  guidance shows here), and, where the observer saw the odometry before the command
  answering it, the odometry-to-command time; both summarised per ``bucket`` simulated
  seconds, so the start of the run can be compared with its end;
* **memory**: ``VmRSS`` and ``VmHWM`` of both node processes from ``/proc/PID/status``,
  sampled every ``bucket`` simulated seconds after the warm-up;
* the nodes' own counters from ``/diagnostics`` (lockstep timeouts, law errors, ...).

:meth:`SoakResult.problems` turns that into a list of failures against
:class:`SoakLimits`; the tests and ``python -m liepc_guidance.tools.soak`` use it. All DDS
traffic stays on loopback (``ensure_localhost_discovery``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml
from tqdm import tqdm

from liepc_guidance.processes import read_rss_kb
from liepc_guidance.ros.environment import ensure_localhost_discovery
from liepc_guidance.tools.soak_observer import Observer


@dataclass
class SoakConfig:
    """What to run.

    Attributes:
        sim_seconds: simulated time to fly, s.
        wall_limit: stop after this many wall seconds even if ``sim_seconds`` is not
            reached (the result says so), s.
        mission: mission file flown again and again.
        model, controller: guidance parameters passed to the node.
        rate: odometry/control rate, Hz (simulated time).
        warmup: simulated seconds ignored before the first memory/latency sample, s.
        bucket: simulated seconds per latency/memory sample, s.
        namespace: ROS namespace of the run (default: unique per process).
        startup_timeout: wall seconds to wait for the nodes, s.
        lockstep_timeout: the plant's wait for a command before it steps anyway, wall s;
            long, so that any step it takes on its own is a real loss, not a hiccup.
        progress: show a progress bar (simulated seconds) on stderr.
    """

    sim_seconds: float = 6 * 3600.0
    wall_limit: float = 3600.0
    mission: str = ""
    model: str = "3d"
    controller: str = "liepc"
    rate: float = 50.0
    warmup: float = 60.0
    bucket: float = 60.0
    namespace: str = ""
    startup_timeout: float = 60.0
    lockstep_timeout: float = 5.0
    progress: bool = False


@dataclass
class SoakLimits:
    """Pass/fail thresholds (generous: CI machines are noisy).

    Attributes:
        rss_growth_kb: largest allowed RSS growth of a node from the first sample after
            the warm-up to the last, kB.
        latency_growth: the median loop period of the last bucket may be at most this
            factor times the first one's, plus ``latency_slack_ms``.
        latency_slack_ms: absolute slack added to the latency comparison, ms.
        observer_tolerance: fraction of the odometry the observer may fail to match
            beyond the samples it measured itself missing (see the module docstring).
    """

    rss_growth_kb: float = 20_000.0
    latency_growth: float = 3.0
    latency_slack_ms: float = 2.0
    # The observer's own loss is subtracted (it was 117 and 345 of ~9000 steps in two
    # full-suite runs, 2026-12-16, with 0 lockstep timeouts and 0 unmatched commands at
    # the plant); what remains are stamps judged at the edges of a mission.
    observer_tolerance: float = 0.002


@dataclass
class Bucket:
    """One sample: ``bucket`` simulated seconds of latencies and the RSS at its end.

    ``period_*``: lockstep loop period (odometry to odometry), ``latency_*``: odometry to
    the command answering it, both in wall milliseconds.
    """

    sim_time: float
    wall_time: float
    steps: int
    period_ms_p50: float
    period_ms_p95: float
    period_ms_max: float
    latency_ms_p50: float
    latency_ms_p95: float
    rss_kb: dict[str, int]


@dataclass
class SoakResult:
    """What a soak run measured (see the module docstring)."""

    config: dict
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    reached_sim_seconds: bool = False
    missions_sent: int = 0
    missions_completed: int = 0
    missions_rejected: int = 0
    odometry_seen: int = 0
    commands_seen: int = 0
    unanswered_odometry: int = 0
    unmatched_commands: int = 0
    observer_lost_odometry: int = 0
    observer_lost_commands: int = 0
    buckets: list[Bucket] = field(default_factory=list)
    rss_start_kb: dict[str, int] = field(default_factory=dict)
    rss_end_kb: dict[str, int] = field(default_factory=dict)
    rss_peak_kb: dict[str, int] = field(default_factory=dict)
    node_counters: dict[str, dict[str, str]] = field(default_factory=dict)
    node_counters_start: dict[str, dict[str, str]] = field(default_factory=dict)
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    error: str = ""

    @property
    def speed(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0

    def latency_start_end(self) -> tuple[float, float]:
        """Median loop period (ms) of the first and of the last sample bucket."""
        if not self.buckets:
            return math.nan, math.nan
        return self.buckets[0].period_ms_p50, self.buckets[-1].period_ms_p50

    def problems(self, limits: SoakLimits | None = None) -> list[str]:
        """Every way the run failed its limits; empty when it passed."""
        lim = limits or SoakLimits()
        out = [self.error] if self.error else []
        if self.missions_completed < 1:
            out.append("no mission completed")
        if self.missions_rejected:
            out.append(f"{self.missions_rejected} missions rejected")
        # A command the observer missed leaves its odometry unanswered there; an odometry
        # it missed leaves its command unmatched.
        missed = (max(self.unanswered_odometry - self.observer_lost_commands, 0)
                  + max(self.unmatched_commands - self.observer_lost_odometry, 0))
        if missed > lim.observer_tolerance * max(self.odometry_seen, 1):
            out.append(f"dropped commands seen by the observer: {self.unanswered_odometry} "
                       f"odometry unanswered, {self.unmatched_commands} commands answering "
                       f"no odometry, with {self.observer_lost_commands} commands and "
                       f"{self.observer_lost_odometry} odometry the observer itself missed")
        out += self._counter_problems()
        for node, code in self.exit_codes.items():
            if code != 0:
                out.append(f"{node} exited with {code}")
        for node, start in self.rss_start_kb.items():
            growth = self.rss_end_kb.get(node, start) - start
            if growth > lim.rss_growth_kb:
                out.append(f"{node} RSS grew {growth} kB ({start} -> "
                           f"{self.rss_end_kb[node]} kB), limit {lim.rss_growth_kb:.0f} kB")
        first, last = self.latency_start_end()
        if math.isfinite(first) and last > lim.latency_growth * first + lim.latency_slack_ms:
            out.append(f"latency grew: median loop period {first:.2f} ms at the start, "
                       f"{last:.2f} ms at the end")
        return out

    def _counter_problems(self) -> list[str]:
        sim, guidance = (self.node_counters.get(n) for n in ("sim_node", "guidance_node"))
        if sim is None or guidance is None:
            return ["no counters received from the nodes' /diagnostics"]
        out = [f"{node} {name} = {counters[name]}" for node, counters, name in (
            ("sim_node", sim, "lockstep_timeouts"), ("guidance_node", guidance, "law_errors"),
            ("guidance_node", guidance, "nonfinite_commands"))
            if counters.get(name, "0") != "0"]
        unmatched = int(sim.get("commands_unmatched", "0"))
        safe = int(guidance.get("safe_commands_published", "0"))
        if unmatched > safe:
            out.append(f"sim_node commands_unmatched = {unmatched}, of which only {safe} are "
                       "safe commands sent during a stall")
        # From the first sample on (a mission is running): before the first mission the
        # guidance rightly answers nothing, however often the plant offers its state.
        start = self.node_counters_start.get("guidance_node", {})

        def since_start(key: str) -> int:
            return int(guidance.get(key, "0")) - int(start.get(key, "0"))

        dropped = sum(since_start(k) for k in guidance if k.startswith("odom_dropped"))
        accepted = since_start("odom_received") - dropped
        published = since_start("commands_published")
        if published != accepted:
            out.append(f"guidance_node answered {published} of {accepted} odometry messages")
        return out

    def to_dict(self) -> dict:
        """JSON-serialisable summary (buckets included)."""
        d = asdict(self)
        first, last = self.latency_start_end()
        d.update(speed=self.speed, period_ms_p50_start=first, period_ms_p50_end=last,
                 problems=self.problems())
        return d


def mission_documents(path: str):
    """Endless documents of the mission file, each with its own name (so a new id)."""
    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh)
    base = doc.get("name") or Path(path).stem
    k = 0
    while True:
        k += 1
        yield yaml.safe_dump({**doc, "name": f"{base}_soak_{k:05d}"}, sort_keys=False)


def summarise(values: list[float]) -> tuple[float, float, float]:
    """(median, 95th percentile, maximum) of ``values``; NaNs when empty."""
    v = sorted(values)
    if not v:
        return math.nan, math.nan, math.nan
    return statistics.median(v), v[min(len(v) - 1, int(0.95 * len(v)))], v[-1]


def _start_nodes(cfg: SoakConfig, namespace: str) -> dict:
    from liepc_guidance.ros.bringup import Child, ros_args
    from liepc_guidance.share import config_dir

    configs = config_dir()
    py = [sys.executable, "-m"]
    sim = ["sim_clock:=true", "lockstep:=true", "realtime_factor:=0.0",
           f"rate:={float(cfg.rate)}", f"lockstep_timeout:={float(cfg.lockstep_timeout)}"]
    # Lockstep: an odometry sample lost to best effort would stall the plant for a timeout.
    guidance = [f"model:={cfg.model}", f"controller:={cfg.controller}",
                f"control_rate:={float(cfg.rate)}", "odom_qos:=reliable"]
    return {
        "sim_node": Child("sim_node", py + ["sim_node.sim_node"] + ros_args(
            str(configs / "sim.yaml"), namespace, sim, sim_time=False)),
        "guidance_node": Child("guidance_node", py + ["liepc_guidance.ros.guidance_node"]
                               + ros_args(str(configs / "guidance.yaml"), namespace, guidance)),
    }


def _close_bucket(obs: Observer, children: dict, result: SoakResult, sim_time: float,
                  wall0: float) -> None:
    obs.settle()
    period, latency = summarise(obs.periods), summarise(obs.latencies)
    steps = len(obs.periods)
    obs.periods, obs.latencies = [], []
    rss = {}
    for name, child in children.items():
        rss[name], hwm = read_rss_kb(child.pid)
        result.rss_peak_kb[name] = max(result.rss_peak_kb.get(name, 0), hwm)
    if not result.rss_start_kb:
        result.rss_start_kb = dict(rss)
    if not result.node_counters_start and len(obs.counters) == 2:
        result.node_counters_start = {k: dict(v) for k, v in obs.counters.items()}
    result.rss_end_kb = dict(rss)
    result.buckets.append(Bucket(
        sim_time=sim_time, wall_time=time.monotonic() - wall0, steps=steps,
        period_ms_p50=period[0], period_ms_p95=period[1], period_ms_max=period[2],
        latency_ms_p50=latency[0], latency_ms_p95=latency[1], rss_kb=rss))


def _dead(children: dict) -> str | None:
    """Name of the first child that has exited, or None."""
    return next((n for n, c in children.items() if not c.alive()), None)


def _wait_for_nodes(cfg: SoakConfig, obs: Observer, children: dict,
                    result: SoakResult) -> bool:
    """Spin until the nodes are subscribed (True); on failure set ``result.error``."""
    deadline = time.monotonic() + cfg.startup_timeout
    while not obs.subscribed():
        obs.spin(0.1)
        dead = _dead(children)
        if dead or time.monotonic() > deadline:
            result.error = (f"{dead} exited during start-up" if dead
                            else "nodes did not come up in time")
            return False
    return True


class _Missions:
    """Sends the soak's missions one after the other and follows the current one."""

    def __init__(self, cfg: SoakConfig, obs: Observer, result: SoakResult) -> None:
        self.documents = mission_documents(cfg.mission)
        self.obs, self.result = obs, result
        self.seen = 0
        self.current = self.send()

    def send(self) -> str:
        """Publish the next mission; its id."""
        from liepc_guidance.ros.conversions import mission_id

        doc = next(self.documents)
        self.obs.publish(doc)
        self.result.missions_sent += 1
        return mission_id(doc.encode("utf-8"))

    def follow(self) -> None:
        """Count new statuses of the current mission; send the next one when it completes."""
        for st in self.obs.statuses[self.seen:]:
            if st.mission_id != self.current:
                continue
            if st.state == "completed":
                self.result.missions_completed += 1
                self.current = self.send()
            elif st.state == "rejected":
                self.result.missions_rejected += 1
                self.result.error = f"mission rejected: {st.reason}"
        self.seen = len(self.obs.statuses)


def _finish(obs: Observer, children: dict, result: SoakResult, sim_time: float,
            wall0: float, cfg: SoakConfig) -> None:
    # Let the last diagnostics (1 Hz) arrive so the counters are current.
    until = time.monotonic() + 1.5
    while time.monotonic() < until:
        obs.spin(0.1)
    # The plant keeps stepping until it is stopped: the newest stamps may still be in
    # flight, so only those a simulated second old are judged (settle's default).
    obs.settle()
    if obs.periods:
        _close_bucket(obs, children, result, sim_time, wall0)
    result.sim_seconds = sim_time
    result.wall_seconds = time.monotonic() - wall0
    result.reached_sim_seconds = sim_time >= cfg.sim_seconds


def _fly(cfg: SoakConfig, obs: Observer, children: dict, result: SoakResult) -> None:
    if not _wait_for_nodes(cfg, obs, children, result):
        return
    missions = _Missions(cfg, obs, result)
    next_bucket = cfg.warmup
    bar = tqdm(total=round(cfg.sim_seconds), unit="sim s", disable=not cfg.progress,
               file=sys.stderr)
    wall0 = time.monotonic()
    sim_time = 0.0
    while sim_time < cfg.sim_seconds:
        obs.spin(0.05)
        sim_time = obs.last_stamp * 1e-9
        bar.update(max(0, round(sim_time) - bar.n))
        missions.follow()
        if result.error:
            break
        if sim_time >= next_bucket:
            _close_bucket(obs, children, result, sim_time, wall0)
            next_bucket += cfg.bucket
        dead = _dead(children)
        if dead:
            result.error = f"{dead} exited during the run"
            break
        if time.monotonic() - wall0 > cfg.wall_limit:
            break
    bar.close()
    _finish(obs, children, result, sim_time, wall0, cfg)


def run_soak(cfg: SoakConfig) -> SoakResult:
    """Run the soak described by ``cfg`` and return what it measured.

    A failing run does not raise: the failure is in :meth:`SoakResult.problems`.
    """
    ensure_localhost_discovery()
    import rclpy

    from liepc_guidance.tools.scenarios import missions_dir

    if not cfg.mission:
        cfg.mission = str(missions_dir() / "paper_mission.yaml")
    namespace = cfg.namespace or f"liepc_soak_{os.getpid()}"
    result = SoakResult(config=asdict(cfg))
    owns_rclpy = not rclpy.ok()
    obs = Observer(namespace)
    children = _start_nodes(cfg, namespace)
    try:
        _fly(cfg, obs, children, result)
    finally:
        result.odometry_seen, result.commands_seen = obs.odometry, obs.commands
        result.unanswered_odometry, result.unmatched_commands = obs.unanswered, obs.unmatched
        result.observer_lost_odometry = obs.odometry_gaps.missed
        result.observer_lost_commands = obs.command_gaps.missed
        result.node_counters = obs.counters
        for name, child in children.items():
            result.exit_codes[name] = child.stop()
        obs.close()
        if owns_rclpy:
            rclpy.try_shutdown()
    return result


def build_parser() -> argparse.ArgumentParser:
    """Command line of ``python -m liepc_guidance.tools.soak``."""
    p = argparse.ArgumentParser(prog="python -m liepc_guidance.tools.soak",
                                description="Soak the nodes in lockstep (see module doc).")
    p.add_argument("--sim-hours", type=float, default=6.0, help="simulated hours (default 6)")
    p.add_argument("--wall-limit", type=float, default=3600.0, help="wall seconds at most")
    p.add_argument("--mission", default="", help="mission file (default paper_mission.yaml)")
    p.add_argument("--model", default="3d", choices=("planar", "3d"))
    p.add_argument("--controller", default="liepc", choices=("liepc", "l1"))
    p.add_argument("--out", default="", help="write the result as JSON here")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run a soak from the command line; exit 0 if it passed, 1 if not, 2 on bad input."""
    args = build_parser().parse_args(argv)
    if not args.sim_hours > 0 or not args.wall_limit > 0:
        print("error: --sim-hours and --wall-limit must be positive", file=sys.stderr)
        return 2
    if args.mission:
        from liepc_guidance.core.mission import MissionError, load_mission_file
        try:
            load_mission_file(args.mission)
        except MissionError as exc:
            print(f"error: --mission: {exc}", file=sys.stderr)
            return 2
    cfg = SoakConfig(sim_seconds=args.sim_hours * 3600.0, wall_limit=args.wall_limit,
                     mission=args.mission, model=args.model, controller=args.controller,
                     progress=True)
    try:
        result = run_soak(cfg)
    except KeyboardInterrupt:
        print("interrupted: nodes stopped", file=sys.stderr)
        return 130
    summary = result.to_dict()
    if args.out:
        Path(args.out).write_text(json.dumps(summary, indent=2), encoding="utf-8")
    first, last = result.latency_start_end()
    print(f"simulated {result.sim_seconds:.0f} s in {result.wall_seconds:.0f} s wall "
          f"({result.speed:.1f}x); missions {result.missions_completed}/{result.missions_sent}"
          f"; commands {result.commands_seen}, unanswered {result.unanswered_odometry} "
          f"(observer missed {result.observer_lost_commands}), "
          f"stale events {result.node_counters.get('guidance_node', {}).get('stale_events')}; "
          f"loop period p50 {first:.2f} -> {last:.2f} ms; RSS start {result.rss_start_kb} "
          f"end {result.rss_end_kb} kB")
    for problem in summary["problems"]:
        print(f"problem: {problem}")
    return 1 if summary["problems"] else 0


if __name__ == "__main__":
    sys.exit(main())

"""The benchmark's DDS harness: node latency and lockstep speed over real DDS.

Odometry-to-command latency of a guidance_node process and the speed of
``liepc-bringup --lockstep``, measured on the real nodes started as process groups
(:class:`liepc_guidance.processes.ProcessGroup`).

rclpy and the message packages are imported inside the functions, so the offline parts of
the benchmark run without ROS.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time
from collections.abc import Iterator

import numpy as np

from liepc_guidance import interfaces
from liepc_guidance.cdr import stamp_ns
from liepc_guidance.processes import ProcessGroup, lockstep_cpus
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.proc_stats import per_step, snapshot
from sim_node.plant import Plant, PlantParams

ROS_RATE = 50.0
"""Odometry rate of the latency measurement, Hz (the plant's rate)."""


def ros_section(enabled: bool, duration: float, lockstep_sim_s: float,
                plant: str = "kinematic", aircraft: str = "c172x") -> dict:
    """Latency and lockstep speed of the real nodes, or why they were not measured.

    ``plant``/``aircraft``: the lockstep runs' plant (``--plant jsbsim --aircraft c172x``);
    with the kinematic plant, the lockstep of JSBSim ``aircraft`` is measured too
    (``lockstep_jsbsim_*``, if jsbsim is installed). The latency is measured against this
    process's kinematic plant either way.
    """
    if not enabled:
        return {"measured": False, "reason": "not requested (run with --ros)"}
    import importlib.util
    missing = [m for m in ("liepc_guidance.ros.guidance_node", "sim_node.sim_node",
                           "liepc_guidance.ros.bringup", "liepc_guidance.ros.conversions")
               if importlib.util.find_spec(m) is None]
    if missing:
        return {"measured": False, "reason": f"nodes not available: {', '.join(missing)}"}
    from liepc_guidance.ros.environment import ensure_localhost_discovery
    ensure_localhost_discovery()
    # Keep off the default domain (and other runs' topics) unless the user chose one.
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    # The ROS wheels' ament index lives in the environment's prefix; the nodes look up
    # their share folder through it (scripts/setup_env.sh sets it, a bare venv does not).
    if not os.environ.get("AMENT_PREFIX_PATH"):
        os.environ["AMENT_PREFIX_PATH"] = sys.prefix
    try:
        with _state_dir():
            latency = ros_latency(duration)
            lockstep = ros_lockstep(lockstep_sim_s, plant=plant, aircraft=aircraft)
            jsbsim = ({} if plant != "kinematic" or importlib.util.find_spec("jsbsim") is None
                      else ros_lockstep(lockstep_sim_s, plant="jsbsim", aircraft=aircraft,
                                        pingpong=False))
    except RuntimeError as exc:
        return {"measured": False, "reason": str(exc)}
    values = {**{f"latency_{k}": v for k, v in latency.items()},
              **{f"lockstep_{k}": v for k, v in lockstep.items()},
              **{f"lockstep_jsbsim_{k}": v for k, v in jsbsim.items()}}
    return {"measured": True, "values": values,
            "domain_id": os.environ["ROS_DOMAIN_ID"],
            "discovery_range": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")}


@contextlib.contextmanager
def _state_dir() -> Iterator[None]:
    """The measured guidance nodes keep their resume files in a folder removed afterwards.

    A guidance node persists its mission by default (``resume_file: auto``); the
    benchmark's nodes must not leave files in ~/.ros, nor resume each other's missions.
    """
    from liepc_guidance.ros.params import STATE_DIR_ENV
    before = os.environ.get(STATE_DIR_ENV)
    with tempfile.TemporaryDirectory(prefix="liepc-bench-state-") as folder:
        os.environ[STATE_DIR_ENV] = folder
        try:
            yield
        finally:
            if before is None:
                os.environ.pop(STATE_DIR_ENV, None)
            else:
                os.environ[STATE_DIR_ENV] = before


def _start(cmd: list[str], log) -> ProcessGroup:
    """Start a node as its own process group (so it can be stopped with its children)."""
    return ProcessGroup(cmd, stdout=log, stderr=log)


def _log_tail(log, lines: int = 3) -> str:
    """The last lines a child wrote to ``log`` (a binary temporary file), one string."""
    log.seek(0)
    text = log.read().decode("utf-8", errors="replace").strip().splitlines()
    return " | ".join(text[-lines:]) if text else "no output"


def _config_file(name: str) -> str:
    return str(scenarios.missions_dir().parent / name)


LATENCY_NODES = {
    "guidance": ["-m", "liepc_guidance.ros.guidance_node"],
    "echo": ["-m", "liepc_guidance.tools.bench.echo_node"],
    "echo_raw": ["-m", "liepc_guidance.tools.bench.echo_node", "--raw"],
}
"""The nodes timed side by side: the guidance node and the two echo floors."""
STEP_RATE = 50.0
"""Steps per simulated second of the lockstep runs (config/sim.yaml's rate), Hz."""
MAX_FIRST_LAG_S = 0.02
"""A /clock taken this long after its publish does not start a lockstep measurement: the
CPU snapshot taken with it would leave out the steps run in between (a probe lagging a
whole run measured 0 us per step for both processes of the ping-pong pair), s."""
CLOCK_STALL_S = 5.0
"""A lockstep run whose /clock stood still this long (wall s) has stopped: measured so far."""
WARMUP_S = 1.0
"""Seconds after every node first answered before samples count (caches, JIT-free warm-up)."""


def tree_cpu_s(pids) -> dict[int, float]:
    """CPU seconds (user + system) used so far by each process and its live descendants.

    Linux ``/proc`` (bringup's nodes are its children, the guidance node's parse worker is
    its child). CPU per message or per simulated second is what our code costs, whatever
    else runs on the machine; wall-clock speed on a loaded machine is mostly the scheduler's.
    """
    tick = os.sysconf("SC_CLK_TCK")
    parent: dict[int, int] = {}
    used: dict[int, float] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat", "rb") as fh:
                stat = fh.read()
        except OSError:
            continue   # exited meanwhile
        fields = stat[stat.rindex(b")") + 2:].split()   # after "pid (comm) "
        pid = int(entry.name)
        parent[pid] = int(fields[1])
        used[pid] = (int(fields[11]) + int(fields[12])) / tick   # utime + stime
    out = dict.fromkeys(pids, 0.0)
    for pid, cpu in used.items():
        p = pid
        while p > 1 and p not in out:
            p = parent.get(p, 0)
        if p in out:
            out[p] += cpu
    return out


def _percentiles(samples: list[float]) -> dict:
    lat = np.asarray(samples)
    return {"p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(lat.max()), "samples": int(lat.size)}


class _LatencyProbe:
    """The plant side of :func:`ros_latency`: odometry out in turn, answers timed."""

    def __init__(self, names: list[str]) -> None:
        from liepc_guidance.cdr import OdometryEncoder
        self.names = names
        self.plant = Plant(PlantParams(), np.zeros(5))
        self.encoder = OdometryEncoder("map", "base_link")
        self.sent: dict[str, dict[int, int]] = {n: {} for n in names}
        self.samples: dict[str, list[float]] = {n: [] for n in names}
        self.answered: dict[str, bool] = dict.fromkeys(names, False)
        self.command = (0.0, 0.0)
        self.ticks, self.k, self.stamp, self.raw = 0, 0, 0, b""
        self.since: float | None = None    # perf_counter from which samples count
        self.pubs: dict = {}
        self.groups: dict[str, int] = {}   # node name -> its process id
        self.cpu: list[dict[int, float]] = []   # at the first sample, at the end

    def on_cmd(self, name: str, raw: bytes) -> None:
        from liepc_guidance.cdr import decode_vector3_stamped
        t = time.perf_counter_ns()
        stamp, _, (bank, rate, _) = decode_vector3_stamped(raw)
        t_sent = self.sent[name].pop(stamp, None)
        if t_sent is None:
            return
        self.answered[name] = True
        if self.since is None and all(self.answered.values()):
            self.since = time.perf_counter() + WARMUP_S
        if self.since is not None and time.perf_counter() >= self.since:
            if not self.cpu:
                self.cpu.append(tree_cpu_s(self.groups.values()))
            self.samples[name].append((t - t_sent) * 1e-6)
        if name == "guidance":
            self.command = (-bank, rate)  # ROS -> paper sign

    def tick(self) -> None:
        from liepc_guidance.ros.conversions import odometry_fields
        name = self.names[self.ticks % len(self.names)]
        self.ticks += 1
        if name == "guidance":   # a new plant state, then the others get the same bytes
            self.stamp = int(self.k * 1e9 / ROS_RATE)
            p = self.plant
            pose, twist = odometry_fields(p.state[:5], p.bank, p.ground_velocity())
            self.raw = self.encoder.encode(self.stamp, pose, twist)
            self.k += 1
            p.step(1.0 / ROS_RATE, *self.command)
        if self.raw:
            self.sent[name][self.stamp] = time.perf_counter_ns()
            self.pubs[name].publish(self.raw)

    def running(self, duration: float, deadline: float) -> bool:
        now = time.perf_counter()
        return now < deadline if self.since is None else now - self.since < duration

    def result(self) -> dict:
        out = {"load_average_1min": os.getloadavg()[0]}
        for n in self.names:
            out.update({f"{n}_{k}": v for k, v in _percentiles(self.samples[n]).items()})
            if len(self.cpu) == 2 and self.samples[n]:   # CPU per answered odometry
                g = self.groups[n]
                out[f"{n}_cpu_us_per_msg"] = ((self.cpu[1][g] - self.cpu[0][g]) * 1e6
                                              / len(self.samples[n]))
        for floor in ("echo", "echo_raw"):
            for q in ("p50", "p99"):
                out[f"ratio_{q}_vs_{floor}"] = out[f"guidance_{q}_ms"] / out[f"{floor}_{q}_ms"]
            if f"{floor}_cpu_us_per_msg" in out and "guidance_cpu_us_per_msg" in out:
                out[f"cpu_ratio_vs_{floor}"] = (out["guidance_cpu_us_per_msg"]
                                                / out[f"{floor}_cpu_us_per_msg"])
        return out


def ros_latency(duration: float, startup_timeout: float = 30.0) -> dict:
    """Odometry -> command latency of the guidance node and of the echo floors, ms.

    This process plays the plant: a :class:`~sim_node.plant.Plant` flies the guidance
    node's commands. One timer at 50 Hz x the number of nodes publishes the current
    odometry to each node in turn (so every node gets 50 Hz, at its own phase, and no two
    answers compete for this process's executor) and times each ``cmd`` from the publish
    of the odometry it answers (same stamp) to its arrival: two DDS hops plus the node's
    work. The nodes run side by side in the same run, under the same load; the ratios
    guidance/echo at p50 and p99 are the figure of merit (the issue-17 goal is <= 1.05).
    """
    import tempfile

    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from std_msgs.msg import String

    from liepc_guidance.ros.qos import DATA_QOS, LATCHED_QOS

    base = f"liepc_bench_{os.getpid()}"
    probe = _LatencyProbe(list(LATENCY_NODES))
    with tempfile.TemporaryFile() as log:
        procs = {n: _start([sys.executable, *cmd, "--ros-args", "--params-file",
                            _config_file("guidance.yaml"), "-r", f"__ns:=/{base}_{n}"], log)
                 for n, cmd in LATENCY_NODES.items()}
        probe.groups = {n: p.pid for n, p in procs.items()}
        rclpy.init()
        try:
            node = rclpy.create_node("liepc_bench_plant", namespace=base)
            probe.pubs = {n: node.create_publisher(Odometry, f"/{base}_{n}/odom", DATA_QOS)
                          for n in probe.names}
            mission_pub = node.create_publisher(String, f"/{base}_guidance/mission",
                                                LATCHED_QOS)
            mission_pub.publish(String(data=(scenarios.missions_dir()
                                             / "paper_mission.yaml").read_text()))
            for n in probe.names:
                node.create_subscription(Vector3Stamped, f"/{base}_{n}/cmd",
                                         lambda raw, n=n: probe.on_cmd(n, raw), DATA_QOS,
                                         raw=True)
            node.create_timer(1.0 / (ROS_RATE * len(probe.names)), probe.tick)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            deadline = time.perf_counter() + startup_timeout
            while probe.running(duration, deadline):
                for n, proc in procs.items():
                    if proc.poll() is not None:
                        raise RuntimeError(f"{n} node exited with code {proc.returncode}: "
                                           f"{_log_tail(log)}")
                executor.spin_once(timeout_sec=0.01)
            if probe.cpu:
                probe.cpu.append(tree_cpu_s(probe.groups.values()))
            executor.shutdown()
            node.destroy_node()
        except ExternalShutdownException:
            raise KeyboardInterrupt from None
        finally:
            rclpy.try_shutdown()
            for proc in procs.values():
                proc.stop()
    if probe.since is None or not all(probe.samples.values()):
        silent = [n for n in probe.names if not probe.answered[n]]
        raise RuntimeError(f"no answer from {', '.join(silent) or 'some node'} within "
                           f"{startup_timeout:g} s")
    return probe.result()


def ros_lockstep(sim_seconds: float, startup_timeout: float = 60.0,
                 plant: str = "kinematic", aircraft: str = "c172x",
                 pingpong: bool = True) -> dict:
    """Lockstep speed (simulated s per wall s) of our loop and of its floors, back to back.

    ``x_real_time``: ``liepc-bringup --lockstep --realtime-factor 0`` flying the paper
    mission for ``sim_seconds`` simulated seconds. ``floor_x_real_time``: the same
    ``sim_node`` in lockstep answered by the raw echo node (no guidance at all), so
    ``of_floor`` says how much of the speed our guidance costs under the load of the moment.
    ``pingpong_x_real_time`` (if ``pingpong``): two trivial lean processes exchanging the
    same messages (:mod:`.pingpong`: no plant, no guidance), the ceiling of any lockstep
    pair here. ``pinned_x_real_time`` (two CPUs or more): bringup again with ``--pin``,
    the plant and the guidance on a CPU each, right after the unpinned run (``of_pinned``
    = unpinned / pinned; a bringup without the option reports ``pinned_error``).
    ``composed_x_real_time``: bringup again with ``--compose`` (the plant and the guidance
    in one process, :mod:`liepc_guidance.ros.composed`), right after the separate
    processes (``of_composed`` = separate / composed; its process: ``composed``).
    ``plant``: kinematic or jsbsim (then ``aircraft``), for bringup and the floor.
    Per process and step: ``<run>_<process>_cpu_us``, ``_wakeups``, ``_preempted``.
    """
    plant_opts = [] if plant == "kinematic" else ["--plant", plant, "--aircraft", aircraft]
    plant_params = [] if plant == "kinematic" else ["-p", f"plant:={plant}", "-p",
                                                    f"aircraft:={aircraft}"]

    def bringup_for(seconds: float) -> list[str]:
        return [sys.executable, "-m", "liepc_guidance.ros.bringup", "--mission",
                str(scenarios.missions_dir() / "paper_mission.yaml"), "--lockstep",
                "--realtime-factor", "0", "--duration", f"{seconds:g}", "--namespace",
                "{ns}", "--startup-timeout", f"{startup_timeout:g}", *plant_opts]

    bringup = bringup_for(sim_seconds)
    real = _lockstep_speed([bringup], sim_seconds, startup_timeout)
    sim_args = ["--ros-args", "--params-file", _config_file("sim.yaml"), "-r", "__ns:=/{ns}",
                "-p", "lockstep:=true", "-p", "realtime_factor:=0.0", "-p",
                f"max_sim_time:={float(sim_seconds)}", "-p", "clock_period:=0.1", *plant_params]
    # The composed lockstep right after the separate processes (the same load, as near as
    # it gets); "composed_error" from a tree whose bringup has no --compose (an A/B).
    # It flies COMPOSED_SPAN times as long: at 50-100x, sim_seconds are 1-2.5 s of wall
    # time, shorter than the 3 s after which a missed discovery announcement is repeated.
    composed_s = COMPOSED_SPAN * sim_seconds
    runs = {"composed": ([[*bringup_for(composed_s), "--compose"]], composed_s)}
    if lockstep_cpus() is not None:
        runs["pinned"] = ([[*bringup, "--pin"]], sim_seconds)
    runs["floor"] = ([[sys.executable, "-m", "sim_node.sim_node", *sim_args],
                      [sys.executable, *LATENCY_NODES["echo_raw"], "--ros-args", "-r",
                       "__ns:=/{ns}"]], sim_seconds)
    if pingpong:
        ping = [sys.executable, "-m", "liepc_guidance.tools.bench.pingpong"]
        runs["pingpong"] = ([[*ping, "ping", "--ros-args", "-r", "__ns:=/{ns}", "-p",
                              f"max_sim_time:={float(sim_seconds)}"],
                             [*ping, "pong", "--ros-args", "-r", "__ns:=/{ns}"]], sim_seconds)
    out = {**_flat(real), "plant": plant if plant == "kinematic" else f"{plant} {aircraft}"}
    for name, (commands, seconds) in runs.items():
        try:
            floor = _lockstep_speed(commands, seconds, startup_timeout)
        except RuntimeError as exc:
            if name not in OPTIONAL_RUNS:
                raise
            out[f"{name}_error"] = str(exc)   # a tree whose bringup lacks the option (A/B)
            continue
        out.update({f"{name}_{k}": v for k, v in _flat(floor).items()
                    if k in PER_RUN or k.startswith("per_step_")})
        out[f"of_{name}"] = real["x_real_time"] / floor["x_real_time"]
    return out


COMPOSED_SPAN = 2.0
"""The composed lockstep flies this many times ``sim_seconds``: at 50-100x a 120 s run is
1-2.5 s of wall time, a short window for its first and last ``/clock`` (single runs spread
49-126x), and the probe (this process) may match a new process's ``/clock`` writer only at
a repeated discovery announcement (0.5 s apart in config/dds/fastdds_udp_loopback.xml; at
Fast DDS's 3 s, 3 of 8 composed runs were over unseen, "no /clock to start from"). Not 3:
the kinematic paper mission ends at 288 s, its processes exit before the run's last
snapshot, and their CPU per step read negative (-5 ms per simulated s)."""
OPTIONAL_RUNS = ("composed", "pinned")
"""Runs of bringup with an option an older tree may not have (its error is reported)."""
PER_RUN = ("x_real_time", "load_average_1min", "cpu_ms_per_sim_s")
"""What :func:`ros_lockstep` reports of each floor run besides its processes."""


def _flat(run: dict) -> dict:
    """A lockstep result with ``per_step`` flattened: ``per_step_<process>_<quantity>``.

    Processes that did nothing measurable during the run (bringup's helpers) are left out.
    """
    out = {k: v for k, v in run.items() if k != "per_step"}
    for proc, values in run.get("per_step", {}).items():
        if values["cpu_us"] < 1.0 and values["wakeups"] < 0.01:
            continue
        key = proc.replace(" #", "_").replace(" ", "_")
        out.update({f"per_step_{key}_{q}": v for q, v in values.items()})
    return out


def _lockstep_speed(commands: list[list[str]], sim_seconds: float,
                    startup_timeout: float) -> dict:
    """Simulated s per wall s of a lockstep run of ``commands`` (``{ns}``: a namespace).

    The speed is taken from the plant's ``/clock`` (every 0.1 s simulated in lockstep)
    against the wall clock between the first message after t=0 and the last this process
    receives (start-up excluded: :func:`_clock_sample`); not from ``odom``: a subscriber
    of every step would add a wake-up per step to the loop it measures. The run ends when
    the first command exits, the clock reaches ``sim_seconds`` or stands still for
    ``CLOCK_STALL_S``.
    """
    import tempfile

    import rclpy
    from rclpy.executors import ExternalShutdownException

    ns = f"liepc_bench_lockstep_{os.getpid()}_{time.monotonic_ns() % 10**6}"
    first: list[tuple[float, int]] = []
    last: list[tuple[float, int]] = []
    end_ns = round(sim_seconds * 1e9) - 1
    procs: list[ProcessGroup] = []
    snaps: list[dict] = []  # the run's processes at the first and last /clock (proc_stats)
    lags: list[float] = []  # of the /clock samples past t=0 (said if none could start)
    with tempfile.TemporaryFile() as log:
        t_start = time.perf_counter()
        rclpy.init()
        try:
            def on_clock(raw: bytes, info: dict) -> None:
                # (before the run's plant started: another's, see _await_no_clock)
                # Wall time = when the plant published it (DDS source timestamp), not when
                # this probe took it: on a loaded machine the probe lags by seconds.
                lag = max(0.0, (time.time_ns() - info["source_timestamp"]) * 1e-9)
                sample = (time.perf_counter() - lag, stamp_ns(raw))
                if procs and sample[1] > 0:
                    lags.append(lag)
                if procs and _clock_sample(sample, first, last, lag):
                    snaps.append(snapshot(p.pid for p in procs))

            node, sub, executor = _clock_probe(ns, on_clock)
            _await_no_clock(executor, sub)
            procs.append(_start([a.replace("{ns}", ns) for a in commands[0]], log))
            # /clock is best effort: the others (the echo that starts the run) only once the
            # plant's /clock writer is matched here (else a fast run can end unseen).
            deadline = t_start + startup_timeout
            while (len(commands) > 1 and sub.get_publisher_count() == 0
                   and procs[0].poll() is None and time.perf_counter() < deadline):
                executor.spin_once(timeout_sec=0.05)
            procs += [_start([a.replace("{ns}", ns) for a in cmd], log) for cmd in commands[1:]]
            deadline += 10.0 * sim_seconds
            while (procs[0].poll() is None and time.perf_counter() < deadline
                   and not (last and last[0][1] >= end_ns)
                   and not (last and time.perf_counter() - last[0][0] > CLOCK_STALL_S)):
                executor.spin_once(timeout_sec=0.05)
            if snaps:
                snaps.append(snapshot(p.pid for p in procs))
            # The run's processes go first, the probe after: then no /clock arrives while
            # the EventsExecutor shuts down and the subscription is destroyed. With the
            # plant still publishing (at hundreds of Hz in lockstep), destroy_node() once
            # spun at 100 % CPU for 7 minutes (not reproduced; a teardown that receives
            # nothing cannot race with a sample being delivered).
            _stop_all(procs)
            executor.shutdown()
            node.destroy_node()
        except ExternalShutdownException:
            raise KeyboardInterrupt from None
        finally:
            rclpy.try_shutdown()
            _stop_all(procs)   # (again: after an error above; a stopped one returns at once)
        wall_total = time.perf_counter() - t_start
        code = procs[0].returncode
        tail = _log_tail(log)
    if not first or last[0][0] <= first[0][0]:
        seen = ("one only" if first else "none past t=0" if not lags else
                f"{len(lags)} past t=0, none within {MAX_FIRST_LAG_S * 1e3:g} ms of its "
                f"publish (least {min(lags) * 1e3:.0f} ms)")
        raise RuntimeError(f"no /clock to start from seen from {commands[0][2]} ({seen}; "
                           f"exit {code}): {tail}")
    out = _speed(first[0], last[0], snaps)
    out.update({"wall_total_s": wall_total, "exit": code})
    if last[0][1] < end_ns:   # stopped early: say why (the speed is still over what ran)
        out["stopped_early"] = tail
    return out


def _stop_all(procs: list[ProcessGroup]) -> None:
    for proc in procs:
        proc.stop()


def _clock_probe(ns: str, on_clock):
    """The lockstep probe: a lean node with one raw ``/clock`` subscription, its executor.

    The probe runs on the same CPUs as the loop it measures and is woken by every
    ``/clock`` (every 0.1 s simulated: every 5th step): as a full rclpy node (parameter
    services, rosout, its wait set rebuilt by a SingleThreadedExecutor per message) it used
    60-70 us of CPU per lockstep step, as much as a fifth of the plant's and the guidance's
    together. A :class:`~liepc_guidance.ros.runtime.LeanNode` spun by rclpy's
    EventsExecutor, the ``/clock`` taken as raw CDR: the same samples at a fraction of that.
    Returns (node, subscription, executor).
    """
    from rclpy.experimental import EventsExecutor
    from rosgraph_msgs.msg import Clock

    from liepc_guidance.ros.qos import publisher_qos
    from liepc_guidance.ros.runtime import NO_SUBSCRIPTION_EVENTS, LeanExecutor, LeanNode

    node = LeanNode("liepc_bench_lockstep_probe", namespace=ns)
    node.spin_kind = LeanExecutor.EVENTS
    # Reliable, as the plant offers it (and as before): the last /clock, which ends the
    # measurement, is not lost. With the message info: its source timestamp.
    sub = node.create_info_subscription(Clock, "/clock", on_clock,
                                        publisher_qos(interfaces.CLOCK), raw=True,
                                        **NO_SUBSCRIPTION_EVENTS)
    executor = EventsExecutor()
    executor.add_node(node)
    return node, sub, executor


FOREIGN_CLOCK_WAIT_S = 10.0
"""Wall s a lockstep run waits for another /clock publisher in the domain to go away."""


def _await_no_clock(executor, sub) -> None:
    """Wait until no other process publishes /clock (a previous run shutting down).

    /clock is global: a plant of another run in the domain would be measured instead.
    Discovery first (0.5 s), then up to :data:`FOREIGN_CLOCK_WAIT_S`; RuntimeError if one
    stays.
    """
    start = time.perf_counter()
    while time.perf_counter() - start < 0.5 or (
            sub.get_publisher_count() > 0
            and time.perf_counter() - start < FOREIGN_CLOCK_WAIT_S):
        executor.spin_once(timeout_sec=0.05)
    if sub.get_publisher_count() > 0:
        raise RuntimeError(f"another process publishes /clock in ROS domain "
                           f"{os.environ.get('ROS_DOMAIN_ID', '0')}: lockstep not measured")


def _clock_sample(sample: tuple[float, int], first: list, last: list,
                  lag: float = 0.0) -> bool:
    """Keep a (wall s, sim ns) /clock sample as the first and/or last; True if the first.

    Ignored: a sample at simulated time 0 (a lockstep plant offers its initial state, with
    a /clock, again and again until the first answer: that is start-up, the node's
    imports and mission intake, not stepping), and a sample older than the last (/clock
    is global: another run's plant in the same domain, a stale process, must neither
    start nor prolong the measurement), and as the first, a sample taken ``lag`` s after
    its publish beyond :data:`MAX_FIRST_LAG_S`.
    """
    if sample[1] <= 0 or (last and sample[1] < last[0][1]):
        return False
    if not first and lag > MAX_FIRST_LAG_S:
        return False
    last[:] = [sample]
    if first:
        return False
    first.append(sample)
    return True


def _speed(first: tuple[float, int], last: tuple[float, int], snaps: list[dict]) -> dict:
    """Speed between two (wall s, sim ns) /clock samples; CPU if ``snaps`` has both ends.

    ``snaps``: :func:`proc_stats.snapshot` of the run's processes at the two samples (the
    last taken a moment after the last /clock): CPU per simulated s of all of them, and
    ``per_step`` (CPU us, wake-ups and preemptions per step of each process).
    """
    sim = (last[1] - first[1]) * 1e-9
    wall = last[0] - first[0]
    out = {"x_real_time": sim / wall, "load_average_1min": os.getloadavg()[0],
           "simulated_s": sim, "wall_s": wall}
    if len(snaps) == 2 and sim > 0:
        cpu = [sum(p.cpu_s for p in s.values()) for s in snaps]
        out["cpu_ms_per_sim_s"] = (cpu[1] - cpu[0]) * 1e3 / sim
        out["per_step"] = per_step(snaps[0], snaps[1], round(sim * STEP_RATE))
    return out

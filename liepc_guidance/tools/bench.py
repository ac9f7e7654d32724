"""Benchmarks (``liepc-bench``): compute cost, guidance quality, bounds and ROS timing.

One run prints four groups of markdown tables (``--json`` prints one JSON document):

1. **compute**: one step of the controller (planar, 3D, 3D adaptive), of the L1 law and of
   the plant, in microseconds (median over ``--repeats`` repeats of a timed loop); the
   paper's mission in the offline simulator at 50 Hz (wall seconds); the section V h study
   (planar loiter, h = 0.1 .. 1.3 s) and how its wall time grows with the number of runs.
2. **quality**: every scenario of :mod:`liepc_guidance.tools.scenarios` flown by LiePC with the
   paper's parameters, LiePC with our best defaults and the L1 baseline, side by side.
3. **bounds**: the physical lower bound of each scenario (:mod:`liepc_guidance.core.bounds`)
   and each controller's ratio to it.
4. **ROS**: odometry-to-command latency across processes and lockstep speed, measured on
   the real nodes started as subprocesses (``--ros``; reported as not measured otherwise).

Then the issue's goals, each with the measured value, met/missed and the margin.

Metric definitions (all distances horizontal, m; times s from the leg start):

* *capture*: first time after which the cross-track distance to the pattern stays below
  20 m until the loiter leg ends (:func:`liepc_guidance.core.metrics.time_to_capture`).
* *XT RMS / max*: cross-track distance after capture; *point error max*: distance to the
  reference point after capture (LiePC tracks the point; L1 only follows the path, so its
  point error is not meaningful and shown for completeness).
* *overshoot* at an intermediate waypoint B of a route A -> B -> C: the largest distance by
  which the aircraft goes beyond the line B-C on the side away from A while C is the
  active waypoint. A turn flown inside the corner (the R_min fillet tangent to both legs,
  or any tighter cut) scores 0; a late or wide turn scores how far it swings out. Turns
  into a leg too steep to climb at gamma_max (the 3D climb's spiral) are not counted.
* *violations*: control updates whose commands or flight-path angle exceed the bounds
  (:func:`liepc_guidance.core.metrics.count_violations`).

The flights are deterministic (no noise), so the quality tables come from one flight per
scenario and controller; only the timings are repeated.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from liepc_guidance.core import bounds
from liepc_guidance.core.controller import AdaptiveStep, LiePredictiveController, paper_weights
from liepc_guidance.core.guidance import make_law
from liepc_guidance.core.l1 import L1Law
from liepc_guidance.core.metrics import (
    CAPTURE_THRESHOLD,
    Bounds,
    FlightSeries,
    bank_rate_rms,
    bank_reversals,
    compute_metrics,
    time_to_capture,
)
from liepc_guidance.core.mission import LoiterLeg, Mission, WaypointLeg, parse_mission
from liepc_guidance.core.models import ModelParams, make_model
from liepc_guidance.core.references import LoiterReference, pattern_path
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import AircraftState, GuidanceConfig
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.scenarios import CONTROLLERS, Controller, Scenario
from liepc_guidance.tools.simulator import SimResult, simulate
from sim_node.plant import Plant, PlantParams

CONTROL_RATE = 50.0
"""Control rate of every simulated flight, Hz."""

H_STUDY = (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3)
"""Prediction intervals of the section V study, s."""


# == 1. compute ===========================================================================
def time_call(fn: Callable[[], object], iterations: int, repeats: int) -> dict:
    """CPU and wall time of one call of ``fn``, microseconds (median over repeats).

    The CPU time (``time.process_time``) is the cost of the call itself; the wall time
    also counts the time the process waited for a core, which other processes on a busy
    machine inflate. The goals are judged on the CPU time.
    """
    fn()  # warm-up: caches, first-call allocations
    wall, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(iterations):
            fn()
        wall.append((time.perf_counter() - t0) / iterations * 1e6)
        cpu.append((time.process_time() - c0) / iterations * 1e6)
    return {"median_us": statistics.median(cpu), "min_us": min(cpu),
            "wall_median_us": statistics.median(wall), "wall_min_us": min(wall),
            "iterations": iterations, "repeats": repeats}


def _loiter_sample(altitude: float = 0.0):
    ref = LoiterReference(pattern_path("circle", (0.0, 0.0), 1000.0, 0.0, 0.0, False),
                          altitude, ModelParams().speed, entry="paper", phase="time")
    ref.start(0.0, (0.0, 0.0, 0.0), ModelParams().min_turn_radius)
    return ref, ref.sample(3.0)


def step_timings(iterations: int, repeats: int) -> dict:
    """Time one controller, L1 and plant step (microseconds)."""
    out = {}
    ref, sample = _loiter_sample()
    x_full = np.array([950.0, 420.0, 0.0, 1.9, 0.0])
    for key, model_name, adaptive in (("liepc_planar", "planar", False),
                                      ("liepc_3d", "3d", False),
                                      ("liepc_3d_adaptive", "3d", True)):
        model = make_model(model_name)
        ctl = LiePredictiveController(model, paper_weights(model_name), h=0.5,
                                      adaptive=AdaptiveStep(enabled=adaptive))
        x = model.from_full(x_full + np.array([0.0, 0.0, 5.0, 0.0, 0.01]))
        out[key] = time_call(lambda c=ctl, x=x: c.compute(3.0, x, sample, 0.02),
                             iterations, repeats)
    law = L1Law(GuidanceConfig(model="3d", law="l1"))
    state = AircraftState(x_full, np.array([-60.0, 137.0, 0.0]))
    out["l1"] = time_call(lambda: law.control(3.0, state, ref, sample, 0.02, False),
                          iterations, repeats)
    plant = Plant(PlantParams(), np.zeros(5))
    out["plant"] = time_call(lambda: plant.step(0.02, 0.3, 0.01), iterations, repeats)
    return out


def _paper_loiter(h: float, duration: float) -> tuple[Mission, GuidanceConfig]:
    config = scenarios.paper_config("planar")
    config.h = h
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                     "altitude": 0, "duration": duration, "entry": "paper", "phase": "time"}]}
    return parse_mission(doc, config.params.min_turn_radius), config


def _h_run(args: tuple[float, float]) -> tuple[float, float]:
    """One run of the h study; returns its wall and CPU time, s."""
    h, duration = args
    mission, config = _paper_loiter(h, duration)
    c0, t0 = time.process_time(), time.perf_counter()
    simulate(mission, config, np.zeros(5), duration, CONTROL_RATE)
    return time.perf_counter() - t0, time.process_time() - c0


def sweep_timings(duration: float, values: tuple[float, ...], repeats: int,
                  parallel_runs: bool = True) -> dict:
    """Wall time of the h study as a function of the number of runs (1 and 2 processes)."""
    cumulative, cumulative_cpu = [], []
    for _ in range(repeats):
        times = [_h_run((h, duration)) for h in values]
        cumulative.append(np.cumsum([w for w, _ in times]).tolist())
        cumulative_cpu.append(np.cumsum([c for _, c in times]).tolist())
    wall = [statistics.median(c[i] for c in cumulative) for i in range(len(values))]
    cpu = [statistics.median(c[i] for c in cumulative_cpu) for i in range(len(values))]
    n = np.arange(1, len(values) + 1)
    # Fitted on the CPU time: the wall time of a busy machine is not a function of n.
    slope, intercept = np.polyfit(n, cpu, 1) if len(values) > 1 else (cpu[0], 0.0)
    out = {"h_values": list(values), "duration_s": duration, "runs": n.tolist(),
           "wall_s": wall, "cpu_s": cpu, "per_run_cpu_s": float(slope),
           "fixed_cpu_s": float(intercept), "parallel_2_wall_s": None, "speedup_2": None}
    if parallel_runs:
        parallel = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            with ProcessPoolExecutor(max_workers=2) as pool:
                list(pool.map(_h_run, [(h, duration) for h in values]))
            parallel.append(time.perf_counter() - t0)
        out["parallel_2_wall_s"] = statistics.median(parallel)
        out["speedup_2"] = wall[-1] / out["parallel_2_wall_s"]
    return out


def mission_timing(repeats: int, keys: tuple[str, ...] = ("liepc_paper", "liepc_best", "l1")
                   ) -> dict:
    """Wall time of the paper's mission in the offline simulator at 50 Hz."""
    sc = scenarios.select(["paper_mission"])[0]
    out = {}
    for ctl in CONTROLLERS:
        if ctl.key not in keys:
            continue
        config = ctl.config(sc.model)
        mission = sc.mission(config.params, ctl.loiter, ctl.waypoints)
        runs, cpu = [], []
        for _ in range(repeats):
            c0, t0 = time.process_time(), time.perf_counter()
            result = simulate(mission, ctl.config(sc.model), scenarios.initial_array(sc),
                              sc.t_max, CONTROL_RATE)
            runs.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        med = statistics.median(runs)
        out[ctl.key] = {"wall_s": med, "cpu_s": statistics.median(cpu),
                        "updates": len(result.t), "simulated_s": float(result.t[-1]),
                        "x_real_time": float(result.t[-1]) / med}
    return out


# == 2. quality ===========================================================================
def fly(scenario: Scenario, controller: Controller) -> tuple[Mission, SimResult]:
    """Fly ``scenario`` with ``controller`` in the offline simulator."""
    config = scenario.configure(controller.config(scenario.model), controller.knows_lag)
    mission = scenario.mission(config.params, controller.loiter, controller.waypoints)
    result = simulate(mission, config, scenarios.initial_array(scenario), scenario.t_max,
                      CONTROL_RATE, plant=scenario.plant(config.params))
    return mission, result


def turn_overshoots(mission: Mission, result: SimResult, gamma_max: float) -> list[float]:
    """Overshoot at every intermediate waypoint of every waypoint leg, m (see module doc).

    Turns into a leg too steep to climb at ``gamma_max`` (rad) are skipped: the aircraft
    must spiral there, which is not an overshoot.
    """
    out = []
    for index, leg in enumerate(mission.legs):
        rows = np.flatnonzero(result.leg == index)
        if not isinstance(leg, WaypointLeg) or rows.size == 0:
            continue
        pts = np.asarray(leg.waypoints, dtype=float)[:, :2]
        origin = result.state[rows[0], :2]
        z = np.asarray(leg.waypoints, dtype=float)[:, 2]
        for i in range(len(pts) - 1):
            a = origin if i == 0 else pts[i - 1]
            b, c = pts[i], pts[i + 1]
            if abs(z[i + 1] - z[i]) > np.linalg.norm(c - b) * math.tan(gamma_max):
                continue  # the climb needs a spiral: no turn to overshoot
            window = rows[result.waypoint[rows] == i + 1]
            if window.size == 0:
                continue
            bc = (c - b) / np.linalg.norm(c - b)
            side_a = math.copysign(1.0, bc[0] * (a[1] - b[1]) - bc[1] * (a[0] - b[0]))
            p = result.state[window, :2] - b
            beyond = -side_a * (bc[0] * p[:, 1] - bc[1] * p[:, 0])
            out.append(float(max(0.0, beyond.max())))
    return out


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def loiter_quality(mission: Mission, result: SimResult) -> dict:
    """Capture and tracking metrics of the first loiter leg (cross-track based)."""
    index = next(i for i, leg in enumerate(mission.legs) if isinstance(leg, LoiterLeg))
    rows = np.flatnonzero((result.leg == index) & np.isfinite(result.cross_track))
    if rows.size == 0:
        return {"capture_s": None}
    t, xt, pe = result.t[rows], result.cross_track[rows], result.point_error[rows]
    capture = time_to_capture(t, xt, CAPTURE_THRESHOLD)
    out: dict = {"capture_s": capture, "leg_start_s": float(t[0])}
    if capture is not None:
        after = t >= t[0] + capture
        out.update(xt_rms_m=float(np.sqrt(np.mean(xt[after] ** 2))),
                   xt_max_m=float(xt[after].max()),
                   point_error_max_m=float(pe[after].max()),
                   point_error_rms_m=float(np.sqrt(np.mean(pe[after] ** 2))))
    half = t >= 0.5 * (t[0] + t[-1])
    out["xt_rms_second_half_m"] = float(np.sqrt(np.mean(xt[half] ** 2)))
    out["xt_max_second_half_m"] = float(xt[half].max())
    return out


def quality(scenario: Scenario, controller: Controller) -> dict:
    """All quality metrics of one flight (JSON-ready)."""
    t0 = time.perf_counter()
    mission, result = fly(scenario, controller)
    wall = time.perf_counter() - t0
    params = scenario.configure(controller.config(scenario.model), False).params
    series = FlightSeries.from_sim_result(result, name=f"{scenario.name}/{controller.key}")
    flight = compute_metrics(series, mission, Bounds.from_params(params))
    total_wp = sum(len(leg.waypoints) for leg in mission.legs if isinstance(leg, WaypointLeg))
    out: dict = {
        "completed": bool(result.completed),
        "finish_s": _finite(result.finish_time()),
        "waypoints_reached": result.waypoints_reached(),
        "waypoints_total": total_wp,
        "events": [f"{t:.2f} {e}" for t, e in result.events],
        "violations": flight.violations.total,
        "max_bank_deg": flight.violations.max_abs_bank_deg,
        "max_gamma_deg": flight.violations.max_abs_gamma_deg,
        "bank_reversals_20deg": bank_reversals(result.bank),
        "bank_rate_rms_deg_s": bank_rate_rms(result.t, result.bank),
        "closest_approach_m": [e.closest_approach for _, e in result.events
                               if e.kind.is_waypoint],
        "wall_s": wall,
    }
    if any(isinstance(leg, LoiterLeg) for leg in mission.legs):
        out["loiter"] = loiter_quality(mission, result)
    overshoots = turn_overshoots(mission, result, params.gamma_max)
    if overshoots:
        out["overshoot_max_m"] = max(overshoots)
        out["overshoots_m"] = overshoots
    return out


def _quality_job(args: tuple[Scenario, Controller]) -> tuple[str, str, dict]:
    scenario, controller = args
    return scenario.name, controller.key, quality(scenario, controller)


def quality_table(selected: list[Scenario], jobs: int, progress: bool) -> dict:
    """Quality metrics of every scenario x controller."""
    work = [(s, c) for s in selected for c in CONTROLLERS if c.flies(s)]
    out: dict = {s.name: {} for s in selected}
    bar = tqdm(total=len(work), desc="flights", unit="flight", disable=not progress,
               file=sys.stderr)
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for name, key, metrics in pool.map(_quality_job, work):
                out[name][key] = metrics
                bar.update()
    else:
        for job in work:
            name, key, metrics = _quality_job(job)
            out[name][key] = metrics
            bar.update()
    bar.close()
    return out


# == 3. bounds ============================================================================
def scenario_bound(scenario: Scenario, rule: bounds.SwitchRule | None = None) -> dict:
    """The scenario's physical lower bound: loiter capture, or time to finish.

    ``rule`` is a law's own waypoint switching (the baselines leave waypoints farther away).
    """
    params = scenario.configure(GuidanceConfig(), False).params  # its airframe's
    mission = scenario.mission(params)
    x0 = scenarios.initial_array(scenario)
    note = "ignores the wind" if any(scenario.wind) else ""
    if scenario.kind == "loiter":
        leg = mission.legs[0]
        t = bounds.capture_time((x0[0], x0[1], x0[3]), leg.path(), params)
        return {"metric": "capture_s", "bound_s": t, "note": note}
    b = bounds.mission_time(mission, x0, params, rule=rule)
    return {"metric": "finish_s", "bound_s": b.time, "horizontal_s": b.horizontal,
            "vertical_s": b.vertical, "note": note}


def _switch_rule(controller: Controller, scenario: Scenario) -> bounds.SwitchRule | None:
    """The controller's switching if it differs from the mission's (None: the mission's)."""
    law = make_law(controller.config(scenario.model))
    probe = SwitchParams()
    if law.switch_params(probe, ModelParams().speed) == probe:
        return None
    return lambda sp: law.switch_params(sp, ModelParams().speed)


def bound_ratios(selected: list[Scenario], table: dict) -> dict:
    """Bound of each scenario and each controller's ratio to it (>= 1 expected).

    A controller with its own switch rule (L1, NPFG) is compared with the bound for that
    rule (``controller_bounds_s``).
    """
    out = {}
    by_key = {c.key: c for c in CONTROLLERS}
    for sc in selected:
        b = scenario_bound(sc)
        ratios, own = {}, {}
        for key, m in table[sc.name].items():
            bound = b["bound_s"]
            rule = _switch_rule(by_key[key], sc) if key in by_key and \
                b["metric"] == "finish_s" else None
            if rule is not None:
                bound = own[key] = scenario_bound(sc, rule)["bound_s"]
            value = (m.get("loiter") or {}).get("capture_s") if b["metric"] == "capture_s" \
                else m.get("finish_s")
            ratios[key] = value / bound if value is not None and bound > 0 else None
        if own:
            b["controller_bounds_s"] = own
        b["ratios"] = ratios
        # The 20 m capture band can be entered before the tangential join, so only the
        # finish-time bounds are strict enough to call a ratio below 1 an error.
        b["below_bound"] = [k for k, r in ratios.items()
                            if r is not None and r < 1.0 and b["metric"] == "finish_s"]
        out[sc.name] = b
    return out


# == 4. ROS ===============================================================================
ROS_RATE = 50.0
"""Odometry rate of the latency measurement, Hz (the plant's rate)."""


def ros_section(enabled: bool, duration: float, lockstep_sim_s: float) -> dict:
    """Latency and lockstep speed of the real nodes, or why they were not measured."""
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
        latency = ros_latency(duration)
        lockstep = ros_lockstep(lockstep_sim_s)
    except RuntimeError as exc:
        return {"measured": False, "reason": str(exc)}
    values = {**{f"latency_{k}": v for k, v in latency.items()},
              **{f"lockstep_{k}": v for k, v in lockstep.items()}}
    return {"measured": True, "values": values,
            "domain_id": os.environ["ROS_DOMAIN_ID"],
            "discovery_range": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")}


def _start(cmd: list[str], log) -> object:
    """Start a node as its own process group (so it can be stopped with its children)."""
    import subprocess
    return subprocess.Popen(cmd, stdout=log, stderr=log, stdin=subprocess.DEVNULL,
                            start_new_session=True)


def _stop(proc) -> None:
    """SIGINT, then SIGTERM, then SIGKILL to the process group we started."""
    import signal
    import subprocess
    for sig, wait in ((signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue


def _log_tail(log, lines: int = 3) -> str:
    """The last lines a child wrote to ``log`` (a binary temporary file), one string."""
    log.seek(0)
    text = log.read().decode("utf-8", errors="replace").strip().splitlines()
    return " | ".join(text[-lines:]) if text else "no output"


def _config_file(name: str) -> str:
    return str(scenarios.missions_dir().parent / name)


def ros_latency(duration: float, startup_timeout: float = 30.0) -> dict:
    """Odometry -> command latency of a guidance_node process, ms.

    This process plays the plant: it publishes ``odom`` at 50 Hz from a
    :class:`~sim_node.plant.Plant` flying the commands it receives, and times each
    ``cmd`` from the publication of the odometry it answers (same stamp) to its arrival:
    two DDS hops plus the guidance step.
    """
    import tempfile

    import rclpy
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from liepc_guidance.ros.conversions import fill_odometry, stamp_to_ns

    ns = f"liepc_bench_{os.getpid()}"
    data = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    plant = Plant(PlantParams(), np.zeros(5))
    sent: dict[int, int] = {}
    samples: list[float] = []
    command = [0.0, 0.0]
    state = {"k": 0, "first": None}
    with tempfile.TemporaryFile() as log:
        proc = _start([sys.executable, "-m", "liepc_guidance.ros.guidance_node", "--ros-args",
                       "--params-file", _config_file("guidance.yaml"), "-r", f"__ns:=/{ns}"],
                      log)
        rclpy.init()
        try:
            node = rclpy.create_node("liepc_bench_plant", namespace=ns)
            odom_pub = node.create_publisher(Odometry, "odom", data)
            mission_pub = node.create_publisher(String, "mission", latched)
            mission_pub.publish(String(data=(scenarios.missions_dir()
                                             / "paper_mission.yaml").read_text()))
            msg = Odometry()
            msg.header.frame_id, msg.child_frame_id = "map", "base_link"

            def on_cmd(cmd: Vector3Stamped) -> None:
                t_sent = sent.pop(stamp_to_ns(cmd.header.stamp), None)
                if t_sent is not None:
                    if state["first"] is None:
                        state["first"] = time.perf_counter()
                    samples.append((time.perf_counter_ns() - t_sent) * 1e-6)
                command[0], command[1] = -cmd.vector.x, cmd.vector.y  # ROS -> paper sign

            def tick() -> None:
                stamp = int(state["k"] * 1e9 / ROS_RATE)
                fill_odometry(msg, stamp, plant.state[:5], plant.bank, plant.ground_velocity())
                sent[stamp] = time.perf_counter_ns()
                odom_pub.publish(msg)
                state["k"] += 1
                plant.step(1.0 / ROS_RATE, command[0], command[1])

            node.create_subscription(Vector3Stamped, "cmd", on_cmd, data)
            node.create_timer(1.0 / ROS_RATE, tick)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            deadline = time.perf_counter() + startup_timeout
            while time.perf_counter() < deadline and (
                    state["first"] is None or time.perf_counter() - state["first"] < duration):
                if proc.poll() is not None:
                    raise RuntimeError(f"guidance_node exited with code {proc.returncode}: "
                                       f"{_log_tail(log)}")
                executor.spin_once(timeout_sec=0.01)
            published = state["k"]
            executor.shutdown()
            node.destroy_node()
        except ExternalShutdownException:
            raise KeyboardInterrupt from None
        finally:
            rclpy.try_shutdown()
            _stop(proc)
    if state["first"] is None:
        raise RuntimeError(f"guidance_node answered no odometry within {startup_timeout:g} s")
    lat = np.asarray(samples)
    return {"p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(lat.max()), "samples": int(lat.size),
            "odometry_published": int(published)}


def ros_lockstep(sim_seconds: float, startup_timeout: float = 60.0) -> dict:
    """Speed of ``liepc-bringup --lockstep --realtime-factor 0`` (simulated s per wall s).

    The paper's mission is flown for ``sim_seconds`` simulated seconds; the speed is taken
    from the odometry stamps against the wall clock between the first and the last
    odometry this process receives (start-up excluded).
    """
    import tempfile

    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from liepc_guidance.ros.conversions import stamp_to_ns

    ns = f"liepc_bench_lockstep_{os.getpid()}"
    first: list[tuple[float, int]] = []
    last: list[tuple[float, int]] = []
    with tempfile.TemporaryFile() as log:
        t_start = time.perf_counter()
        proc = _start([sys.executable, "-m", "liepc_guidance.ros.bringup", "--mission",
                       str(scenarios.missions_dir() / "paper_mission.yaml"), "--lockstep",
                       "--realtime-factor", "0", "--duration", f"{sim_seconds:g}",
                       "--namespace", ns, "--startup-timeout", f"{startup_timeout:g}"], log)
        rclpy.init()
        try:
            node = rclpy.create_node("liepc_bench_lockstep_probe", namespace=ns)

            def on_odom(msg: Odometry) -> None:
                sample = (time.perf_counter(), stamp_to_ns(msg.header.stamp))
                if not first:
                    first.append(sample)
                last[:] = [sample]

            node.create_subscription(Odometry, "odom", on_odom,
                                     QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            deadline = t_start + startup_timeout + 10.0 * sim_seconds
            while proc.poll() is None and time.perf_counter() < deadline:
                executor.spin_once(timeout_sec=0.05)
            executor.shutdown()
            node.destroy_node()
        except ExternalShutdownException:
            raise KeyboardInterrupt from None
        finally:
            rclpy.try_shutdown()
            _stop(proc)
        wall_total = time.perf_counter() - t_start
        code = proc.returncode
        tail = _log_tail(log)
    if not first or last[0][0] <= first[0][0]:
        raise RuntimeError(f"no odometry seen from liepc-bringup --lockstep (exit {code}): "
                           f"{tail}")
    sim = (last[0][1] - first[0][1]) * 1e-9
    wall = last[0][0] - first[0][0]
    return {"x_real_time": sim / wall, "simulated_s": sim, "wall_s": wall,
            "wall_total_s": wall_total, "bringup_exit": code}


# == goals ================================================================================
@dataclass
class Goal:
    """One target of the issue and where we stand."""

    goal: str
    controller: str
    value: float | None
    target: float
    sense: str  # "<=" or ">="
    unit: str

    def to_dict(self) -> dict:
        """JSON-ready dict with met and margin (positive = better than the target)."""
        met = None if self.value is None else (
            self.value <= self.target if self.sense == "<=" else self.value >= self.target)
        margin = None if self.value is None else (
            self.target - self.value if self.sense == "<=" else self.value - self.target)
        return {"goal": self.goal, "controller": self.controller, "value": self.value,
                "target": self.target, "sense": self.sense, "unit": self.unit, "met": met,
                "margin": margin}


ROUTES = ("waypoint_single", "waypoints_three", "route_sharp", "waypoints_three_wind",
          "route_sharp_wind")
"""Route scenarios the waypoint goals are judged on ("every route": calm and disturbed)."""
WIND_LOITERS = ("loiter_paper_wind", "loiter_outside_wind")


def goals(table: dict, bound: dict, compute: dict | None) -> list[dict]:  # noqa: C901 - TODO(issue 11): split
    """The issue's goals evaluated for the LiePC controllers (where the data exists)."""
    out: list[Goal] = []
    for key in ("liepc_best", "liepc_route", "liepc_paper"):
        lo = (table.get("loiter_paper", {}).get(key) or {}).get("loiter")
        if lo is not None:
            ratio = bound["loiter_paper"]["ratios"].get(key)
            out += [Goal("loiter_paper: XT < 20 m within 1.1x Dubins bound", key, ratio,
                         1.1, "<=", "x bound"),
                    Goal("loiter_paper: XT RMS after capture", key, lo.get("xt_rms_m"), 0.5,
                         "<=", "m"),
                    Goal("loiter_paper: point error after capture (max)", key,
                         lo.get("point_error_max_m"), 2.0, "<=", "m")]
        for name in ROUTES:
            m = table.get(name, {}).get(key)
            if m is None:
                continue
            out.append(Goal(f"{name}: waypoints reached", key,
                            float(m["waypoints_reached"]), float(m["waypoints_total"]), ">=",
                            "wp"))
            if "overshoot_max_m" in m:
                l1 = table[name].get("l1", {}).get("overshoot_max_m")
                out.append(Goal(f"{name}: turn overshoot", key, m["overshoot_max_m"], 5.0,
                                "<=", "m"))
                if l1 is not None:
                    out.append(Goal(f"{name}: overshoot below L1's ({l1:.1f} m)", key,
                                    m["overshoot_max_m"], l1, "<=", "m"))
        climb = table.get("climb_3d", {}).get(key)
        if climb is not None:
            out += [Goal("climb_3d: finish within 1.2x climb bound", key,
                         bound["climb_3d"]["ratios"].get(key), 1.2, "<=", "x bound"),
                    Goal("climb_3d: bound violations", key, float(climb["violations"]), 0.0,
                         "<=", "updates")]
        for name in WIND_LOITERS:
            lo = (table.get(name, {}).get(key) or {}).get("loiter")
            if lo is not None:
                out.append(Goal(f"{name}: XT RMS after capture", key, lo.get("xt_rms_m"), 3.0,
                                "<=", "m"))
    if compute:
        steps = compute["steps"]
        out += [Goal("3D controller step", "liepc", steps["liepc_3d"]["median_us"], 25.0,
                     "<=", "us"),
                Goal("3D adaptive controller step", "liepc",
                     steps["liepc_3d_adaptive"]["median_us"], 75.0, "<=", "us")]
    return [g.to_dict() for g in out]


# == output ===============================================================================
def _fmt(v, digits: int = 1) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}f}"


def _side(table: dict, name: str, get: Callable[[dict], object], digits: int = 1) -> str:
    return " / ".join(_fmt(get(table[name][c.key]) if c.key in table[name] else None, digits)
                      for c in CONTROLLERS)


def markdown(report: dict) -> str:  # noqa: C901 - TODO(issue 11): split
    """The report as markdown tables."""
    lines: list[str] = []
    add = lines.append
    meta = report["meta"]
    add(f"# liepc-bench ({'quick' if meta['quick'] else 'full'} run)\n")
    add(f"`{meta['command']}` at commit {meta.get('commit', 'unknown')} on "
        f"{meta['machine']}, Python {meta['python']}, "
        f"numpy {meta['numpy']}, {meta['date']}, load average "
        f"{meta['load_average_1min']:.1f} at the start; timings are medians over "
        f"{meta['repeats']} repeats.\n")
    comp = report.get("compute")
    if comp:
        add("## 1. Compute\n")
        add("One step, microseconds: CPU time of the process (the goals use it) and wall "
            "time (inflated when other processes compete for the cores).\n")
        add("| step | CPU median us | CPU min us | wall median us | wall min us |")
        add("|---|---:|---:|---:|---:|")
        for k, v in comp["steps"].items():
            add(f"| {k} | {v['median_us']:.1f} | {v['min_us']:.1f} | "
                f"{v['wall_median_us']:.1f} | {v['wall_min_us']:.1f} |")
        add("")
        add("| paper mission, offline, 50 Hz | wall s | CPU s | updates | simulated s | "
            "x real time (wall) |")
        add("|---|---:|---:|---:|---:|---:|")
        for k, v in comp["mission"].items():
            add(f"| {k} | {v['wall_s']:.2f} | {v['cpu_s']:.2f} | {v['updates']} | "
                f"{v['simulated_s']:.1f} | {v['x_real_time']:.0f} |")
        sw = comp["sweep"]
        add("")
        add(f"h study (planar loiter, {sw['duration_s']:g} s each, h = "
            f"{', '.join(f'{h:g}' for h in sw['h_values'])} s):\n")
        add("| runs | " + " | ".join(str(n) for n in sw["runs"]) + " |")
        add("|---|" + "---:|" * len(sw["runs"]))
        add("| wall s | " + " | ".join(f"{w:.2f}" for w in sw["wall_s"]) + " |")
        add("| CPU s | " + " | ".join(f"{w:.2f}" for w in sw["cpu_s"]) + " |")
        par = (f"all {len(sw['runs'])} runs on 2 processes: {sw['parallel_2_wall_s']:.2f} s "
               f"(speed-up {sw['speedup_2']:.2f}x)" if sw["parallel_2_wall_s"] is not None
               else "2 processes not measured (quick)")
        add(f"\nCPU time, least-squares line: {sw['per_run_cpu_s']:.3f} s per run "
            f"{sw['fixed_cpu_s']:+.3f} s; {par}.\n")
    table, bound = report["quality"], report["bounds"]
    labels = " / ".join(c.key for c in CONTROLLERS)
    add("## 2. Guidance quality\n")
    add(f"Cells: {labels}.\n")
    loiters = [n for n in table if any("loiter" in m for m in table[n].values())]
    if loiters:
        add("Loiters (the first loiter leg; times from its start; XT max after capture is "
            "below 20 m by definition, so the steady state is shown as the second half):\n")
        add("| scenario | capture s | XT RMS after capture m | XT RMS 2nd half m | "
            "XT max 2nd half m | point err max after capture m | violations |")
        add("|---|---|---|---|---|---|---|")
        for n in loiters:
            def lo(key: str) -> Callable[[dict], object]:
                return lambda m: (m.get("loiter") or {}).get(key)
            add(f"| {n} | {_side(table, n, lo('capture_s'))} | "
                f"{_side(table, n, lo('xt_rms_m'), 2)} | "
                f"{_side(table, n, lo('xt_rms_second_half_m'), 2)} | "
                f"{_side(table, n, lo('xt_max_second_half_m'))} | "
                f"{_side(table, n, lo('point_error_max_m'))} | "
                f"{_side(table, n, lambda m: m['violations'])} |")
        add("")
    routes = [n for n in table if any("overshoot_max_m" in m or m["waypoints_total"]
                                      for m in table[n].values())]
    if routes:
        add("| scenario | waypoints reached | overshoot max m | finish s | violations |")
        add("|---|---|---|---|---|")
        for n in routes:
            total = next(iter(table[n].values()))["waypoints_total"]
            add(f"| {n} | {_side(table, n, lambda m: m['waypoints_reached'])} of {total} | "
                f"{_side(table, n, lambda m: m.get('overshoot_max_m'))} | "
                f"{_side(table, n, lambda m: m['finish_s'])} | "
                f"{_side(table, n, lambda m: m['violations'])} |")
        add("")
    add("## 3. Bounds\n")
    add(f"| scenario | bounded | lower bound s | ratio ({labels}) | note |")
    add("|---|---|---:|---|---|")
    for n, b in bound.items():
        ratios = " / ".join(_fmt(b["ratios"].get(c.key), 2) for c in CONTROLLERS)
        note = "; ".join(x for x in (b["note"], "below bound: " + ", ".join(b["below_bound"])
                                     if b["below_bound"] else "") if x)
        add(f"| {n} | {b['metric'].replace('_s', '')} | {b['bound_s']:.1f} | {ratios} | "
            f"{note} |")
    add("")
    add("## 4. ROS\n")
    ros = report["ros"]
    if not ros.get("measured"):
        add(f"Not measured: {ros.get('reason')}.\n")
    else:
        add("| quantity | value |")
        add("|---|---:|")
        for k, v in ros["values"].items():
            add(f"| {k} | {_fmt(v, 2)} |")
        add("")
    add("## Goals\n")
    add("| goal | controller | value | target | met | margin |")
    add("|---|---|---:|---:|---|---:|")
    for g in report["goals"]:
        met = "-" if g["met"] is None else ("met" if g["met"] else "**missed**")
        add(f"| {g['goal']} | {g['controller']} | {_fmt(g['value'], 2)} {g['unit']} | "
            f"{g['sense']} {_fmt(g['target'], 2)} | {met} | {_fmt(g['margin'], 2)} |")
    return "\n".join(lines) + "\n"


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# == L1 period sweep ======================================================================
def l1_sweep(periods: tuple[float, ...], selected: list[Scenario], progress: bool,
             jobs: int) -> dict:
    """Fly the L1 baseline with several periods; aggregate the quality per period."""
    work = [(s, Controller(f"l1_T{p:g}", f"L1 T={p:g}",
                           _L1Config(p), {})) for p in periods for s in selected]
    rows: dict = {}
    bar = tqdm(total=len(work), desc="L1 sweep", disable=not progress, file=sys.stderr)
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for name, key, m in pool.map(_quality_job, work):
            rows.setdefault(key, {})[name] = m
            bar.update()
    bar.close()
    kinds = {s.name: s.kind for s in selected}
    out = {}
    for key, per in rows.items():
        calm = {n: m for n, m in per.items() if not n.endswith("_wind")}
        windy = {n: m for n, m in per.items() if n.endswith("_wind")}
        out[key] = {"period_s": float(key.split("_T")[1]),
                    "calm": _sweep_aggregate(calm, kinds), "wind": _sweep_aggregate(windy, kinds)}
    return out


def _sweep_aggregate(per: dict, kinds: dict) -> dict:
    lo = [m["loiter"] for m in per.values() if "loiter" in m]
    return {
        "loiter_capture_mean_s": _mean([x.get("capture_s") for x in lo]),
        "loiters_not_captured": sum(1 for x in lo if x.get("capture_s") is None),
        "loiter_xt_rms_mean_m": _mean([x.get("xt_rms_m") for x in lo]),
        "loiter_xt_rms_second_half_mean_m": _mean([x.get("xt_rms_second_half_m") for x in lo]),
        "route_overshoot_mean_m": _mean([m.get("overshoot_max_m") for n, m in per.items()
                                         if kinds[n] == "route"]),
        "waypoints_missed": sum(m["waypoints_total"] - m["waypoints_reached"]
                                for m in per.values()),
        "finish_mean_s": _mean([m["finish_s"] for n, m in per.items() if kinds[n] != "loiter"]),
    }


@dataclass(frozen=True)
class _L1Config:
    """Picklable ``model -> GuidanceConfig`` for one L1 period."""

    period: float

    def __call__(self, model: str) -> GuidanceConfig:
        return scenarios.l1_config(model, period=self.period)


def _mean(values: list) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


# == CLI ==================================================================================
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments."""
    p = argparse.ArgumentParser(
        prog="liepc-bench", description="Benchmarks: compute cost, guidance quality against "
        "the L1 baseline and the physical bounds, ROS latency and lockstep speed.")
    p.add_argument("--quick", action="store_true",
                   help=f"short run: scenarios {', '.join(scenarios.QUICK)}, short timings")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--repeats", type=int, default=None,
                   help="timing repeats (default 5, quick 2); the median is reported")
    p.add_argument("--scenarios", nargs="+", metavar="NAME", help="fly only these scenarios")
    p.add_argument("--no-compute", action="store_true", help="skip the compute timings")
    p.add_argument("--ros", action="store_true",
                   help="also measure the ROS nodes (latency, lockstep speed)")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="processes for the flights (default: up to 2)")
    p.add_argument("--l1-sweep", nargs="*", type=float, metavar="T",
                   help="instead of the benchmark, sweep the L1 period (default 5..20 s)")
    p.add_argument("--output", metavar="FILE", help="also write the report to FILE")
    args = p.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        p.error("--repeats must be at least 1")
    if args.jobs < 1:
        p.error("--jobs must be at least 1")
    if args.l1_sweep is not None and any(not (t > 0 and math.isfinite(t))
                                         for t in args.l1_sweep):
        p.error("--l1-sweep periods must be positive")
    return args


def _git_commit() -> str:
    """Short commit of the checkout the benchmark runs from, or "unknown"."""
    import subprocess
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=os.path.dirname(__file__))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def run(args: argparse.Namespace, argv: list[str]) -> dict:
    """Run the benchmark described by ``args``; return the report."""
    progress = sys.stderr.isatty()
    names = args.scenarios or (list(scenarios.QUICK) if args.quick else
                               [s.name for s in scenarios.scenarios()])
    selected = scenarios.select(names)
    repeats = args.repeats or (2 if args.quick else 5)
    report: dict = {"meta": {
        "command": " ".join(["liepc-bench", *argv]), "quick": bool(args.quick),
        "repeats": repeats, "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "python": platform.python_version(), "numpy": np.__version__,
        "load_average_1min": os.getloadavg()[0], "commit": _git_commit(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "controllers": {c.key: c.label for c in CONTROLLERS},
        "scenarios": {s.name: s.description for s in selected}}}
    if not args.no_compute:
        iterations = 300 if args.quick else 3000
        sweep = (H_STUDY[1::3], 20.0) if args.quick else (H_STUDY, 120.0)
        with tqdm(total=3, desc="compute", disable=not progress, file=sys.stderr) as bar:
            steps = step_timings(iterations, repeats)
            bar.update()
            mission = mission_timing(1, ("liepc_best",)) if args.quick else \
                mission_timing(repeats)
            bar.update()
            sweep_t = sweep_timings(sweep[1], sweep[0], 1 if args.quick else min(repeats, 3),
                                    parallel_runs=not args.quick)
            bar.update()
        report["compute"] = {"steps": steps, "mission": mission, "sweep": sweep_t}
    report["quality"] = quality_table(selected, args.jobs, progress)
    report["bounds"] = bound_ratios(selected, report["quality"])
    report["ros"] = ros_section(args.ros, 3.0 if args.quick else 20.0,
                                20.0 if args.quick else 120.0)
    report["goals"] = goals(report["quality"], report["bounds"], report.get("compute"))
    return _clean(report)


SWEEP_METRICS = ("loiter_capture_mean_s", "loiters_not_captured", "loiter_xt_rms_mean_m",
                 "loiter_xt_rms_second_half_mean_m", "route_overshoot_mean_m",
                 "waypoints_missed", "finish_mean_s")
"""Aggregates ranked by the L1 sweep (lower is better for each)."""


def sweep_rank_sums(result: dict) -> dict[str, float]:
    """Sum over both sets and every aggregate of each period's rank (1 = best, ties shared)."""
    sums = dict.fromkeys(result, 0.0)
    for part in ("calm", "wind"):
        for metric in SWEEP_METRICS:
            values = {k: m[part][metric] for k, m in result.items()}
            known = sorted(v for v in values.values() if v is not None)
            for k, v in values.items():
                if v is None:
                    sums[k] += len(result)
                    continue
                first = known.index(v)
                sums[k] += first + 1 + (known.count(v) - 1) / 2.0
    return sums


def _sweep_markdown(result: dict) -> str:
    ranks = sweep_rank_sums(result)
    best = min(ranks, key=ranks.get)
    lines = ["| period s | set | loiter capture s | not captured | loiter XT RMS m | "
             "XT RMS 2nd half m | route overshoot m | waypoints missed | finish s | rank sum |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key, m in result.items():
        for part in ("calm", "wind"):
            a = m[part]
            rank = (f"{ranks[key]:g}" + (" (best)" if key == best else "")) \
                if part == "calm" else ""
            lines.append(
                f"| {m['period_s']:g} | {part} | {_fmt(a['loiter_capture_mean_s'])} | "
                f"{a['loiters_not_captured']} | {_fmt(a['loiter_xt_rms_mean_m'], 2)} | "
                f"{_fmt(a['loiter_xt_rms_second_half_mean_m'], 2)} | "
                f"{_fmt(a['route_overshoot_mean_m'])} | {a['waypoints_missed']} | "
                f"{_fmt(a['finish_mean_s'])} | {rank} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-bench``."""
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    try:
        if args.l1_sweep is not None:
            periods = tuple(args.l1_sweep) or (5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0)
            names = args.scenarios or [s.name for s in scenarios.scenarios()]
            result = _clean(l1_sweep(periods, scenarios.select(names), sys.stderr.isatty(),
                                     args.jobs))
            text = json.dumps(result, indent=2) if args.json else _sweep_markdown(result)
        else:
            report = run(args, argv)
            text = json.dumps(report, indent=2) if args.json else markdown(report)
    except ValueError as exc:
        print(f"liepc-bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("liepc-bench: interrupted", file=sys.stderr)
        return 130
    sys.stdout.write(text)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

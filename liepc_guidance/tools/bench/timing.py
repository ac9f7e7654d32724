"""Compute timings of the benchmark.

One step of each controller, L1 and the plant; the paper's mission in the offline
simulator; the section V h study and how it scales.

All in CPU time of this process (``time.process_time``) next to the wall time: the goals
are judged on the CPU time, which other processes on a busy machine do not inflate.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from liepc_guidance.core.controller import AdaptiveStep, LiePredictiveController, paper_weights
from liepc_guidance.core.l1 import L1Law
from liepc_guidance.core.mission import Mission, parse_mission
from liepc_guidance.core.models import ModelParams, make_model
from liepc_guidance.core.references import LoiterReference, pattern_path
from liepc_guidance.core.types import AircraftState, GuidanceConfig
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import CONTROL_RATE
from liepc_guidance.tools.scenarios import CONTROLLERS
from liepc_guidance.tools.simulator import simulate
from sim_node.plant import Plant, PlantParams

H_STUDY = (0.1, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3)
"""Prediction intervals of the section V study, s."""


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


"""Micro-benchmark of the guidance node's control step without DDS (issue 17).

What ``ros/control_path.py`` does per odometry message, outside rclpy: decode the raw CDR
(``cdr.decode_odometry_pose``), the state (``ros.conversions.state_from_odometry``),
``MissionSupervisor.on_odometry`` (gate, supervisor, ``Guidance.step``) and the command
encode (``cdr.Vector3StampedEncoder``). The guidance node's settings are its parameter
defaults with ``config/guidance.yaml`` over them (what ``liepc-bench --ros`` starts).
A kinematic plant flies the commands at 50 Hz; only the step is timed (perf_counter_ns).

    python -m liepc_guidance.tools.bench.control_step            # tight loop (warm caches)
    python -m liepc_guidance.tools.bench.control_step --paced    # one step per 20 ms wall
    python -m liepc_guidance.tools.bench.control_step --profile  # cProfile of the steps

``--paced`` sleeps between steps as the node does at 50 Hz: caches go cold and the step
costs several times its tight-loop time on a loaded machine. Prints one JSON line per
mission: microseconds per step (median, p99, max), steps, and the load average.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import yaml

from liepc_guidance.cdr import OdometryEncoder, Vector3StampedEncoder, decode_odometry_pose
from liepc_guidance.core.supervisor import MissionSupervisor
from liepc_guidance.core.supervisor_io import Command, SupervisorSettings
from liepc_guidance.ros.conversions import odometry_fields, state_from_odometry
from liepc_guidance.ros.params import GUIDANCE_PARAMETERS, settings_from
from liepc_guidance.share import config_dir
from sim_node.plant import Plant, PlantParams

RATE = 50.0
"""Control rate, Hz (the node's default)."""

MISSIONS = {
    # A loiter entered from outside (Dubins join, then the circle) and a waypoint leg
    # with its turns (carrot, turn planning, variable-range switch).
    "loiter": ("name: loiter\nlegs:\n  - type: loiter\n    pattern: circle\n"
               "    center: [0, 3000]\n    radius: 1000\n    altitude: 100\n"
               "    duration: 150\n", 60.0),
    "waypoints": ("name: waypoints\nlegs:\n  - type: waypoints\n    waypoints: "
                  "[[2000, 0, 0], [2000, 2000, 100], [-1000, 1500, 50], [-1000, -1500, 0]]\n"
                  "    switching: variable_range\n", 60.0),
    # Hairpins between 3 km legs: fly-over waypoints, each approach and turn-around a
    # planned Dubins path (core.turnaround.plan_turn) made in the step at the switch.
    "turnarounds": ("name: turnarounds\nlegs:\n  - type: waypoints\n    waypoints: "
                    "[[3000, 0, 0], [0, 400, 0], [3000, 800, 0], [0, 1200, 0]]\n", 90.0),
}
"""Mission document and simulated seconds flown, per benchmark mission."""


def node_settings() -> SupervisorSettings:
    """The guidance node's settings: parameter defaults, then config/guidance.yaml.

    No resume file: each flight starts its mission afresh.
    """
    values = {s.name: (s.value if not hasattr(s.value, "name") else None)
              for s in GUIDANCE_PARAMETERS}
    text = (config_dir() / "guidance.yaml").read_text(encoding="utf-8")
    values.update(yaml.safe_load(text)["/**"]["ros__parameters"])
    values["resume_file"] = ""   # every flight from the start (the store writes on events only)
    return settings_from(values)


class ControlStep:
    """``ControlPath._odometry`` + the command encode, without rclpy."""

    def __init__(self, settings: SupervisorSettings) -> None:
        self.sup = MissionSupervisor(settings)
        self.sup.start()
        self.settings = settings
        self.encoder = Vector3StampedEncoder("base_link")

    def __call__(self, raw: bytes) -> tuple[bytes | None, Command | None]:
        """The command bytes and the command answering odometry bytes ``raw`` (or None)."""
        stamp, frame, values = decode_odometry_pose(raw)
        s = self.settings
        state = state_from_odometry(frame, values, s.odom_frame, s.angles_from_velocity)
        out = self.sup.on_odometry(stamp, state, time.monotonic())
        cmd = out.command
        if cmd is None:
            return None, None
        return self.encoder.encode(cmd.stamp_ns, -cmd.bank, cmd.gamma_rate, 0.0), cmd


@dataclass
class Flight:
    """Per-step timings (us) and commands (bank paper sign rad, gamma rate rad/s)."""

    step_us: list[float]
    commands: list[tuple[float, float]]


def fly(document: str, seconds: float, paced: bool = False,
        around: Callable[[Callable[[], object]], object] | None = None) -> Flight:
    """Fly ``document`` for ``seconds`` simulated: plant -> bytes -> step -> plant.

    ``paced``: one step per 1/RATE s of wall time. ``around(fn)``: calls ``fn`` (the timed
    step), e.g. under a profiler.
    """
    step = ControlStep(node_settings())
    plant = Plant(PlantParams(), np.zeros(5))
    encoder = OdometryEncoder("map", "base_link")
    step.sup.on_document(document.encode(), "benchmark")
    timings, commands = [], []
    command = (0.0, 0.0)
    next_wall = time.perf_counter()
    for k in range(int(seconds * RATE)):
        pose, twist = odometry_fields(plant.state[:5], plant.bank, plant.ground_velocity())
        raw = encoder.encode(int(k * 1e9 / RATE), pose, twist)
        if paced:
            next_wall += 1.0 / RATE
            time.sleep(max(0.0, next_wall - time.perf_counter()))
        t0 = time.perf_counter_ns()
        _, cmd = step(raw) if around is None else around(lambda raw=raw: step(raw))
        timings.append((time.perf_counter_ns() - t0) * 1e-3)
        if cmd is not None:
            command = (cmd.bank, cmd.gamma_rate)
        commands.append(command)
        plant.step(1.0 / RATE, *command)
    return Flight(timings, commands)


def summary(name: str, flight: Flight, skip: int = 50) -> dict:
    """Median / p99 / max / mean us per step (the first ``skip`` steps, warm-up, left out).

    The max is the worst step (a waypoint switch that plans a turn, or the machine).
    """
    us = np.asarray(flight.step_us[skip:])
    return {"mission": name, "median_us": round(float(np.median(us)), 1),
            "p99_us": round(float(np.percentile(us, 99)), 1),
            "max_us": round(float(us.max()), 1),
            "mean_us": round(float(us.mean()), 1), "steps": int(us.size),
            "load_average_1min": round(os.getloadavg()[0], 2)}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (module docstring); 0."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paced", action="store_true", help="one step per 20 ms of wall time")
    ap.add_argument("--profile", action="store_true", help="cProfile the steps, top 30")
    ap.add_argument("--missions", nargs="+", choices=sorted(MISSIONS), default=list(MISSIONS))
    args = ap.parse_args(argv)
    for name in args.missions:
        document, seconds = MISSIONS[name]
        if args.profile:
            prof = cProfile.Profile()
            fly(document, seconds, args.paced, around=prof.runcall)
            pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(30)
            continue
        print(json.dumps(summary(name, fly(document, seconds, args.paced))), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

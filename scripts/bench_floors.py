"""Lockstep floors side by side, with CPU and wake-ups per step of each process (issue 17).

    python scripts/bench_floors.py [SIM_SECONDS] [RUN,RUN,...]

Runs (default: all below), each
``SIM_SECONDS`` (default 60) simulated seconds, measured as ``liepc-bench --ros`` measures
its lockstep runs (``ros_harness._lockstep_speed``: from the first ``/clock`` after t=0):

* ``pingpong``: two lean processes exchanging odom and cmd (tools/bench/pingpong.py);
* ``pingpong_wait_set``: the same with a hand-made rcl wait set instead of the executor
  (an experiment outside the house rule: what rclpy's executor costs per message);
* ``pingpong_best_effort``: the same pair with odom and cmd best effort;
* ``sim_pong``: sim_node (kinematic) answered by the pong (its cost above the ping's);
* ``sim_echo``: sim_node answered by the raw echo node (``liepc-bench``'s floor);
* ``bringup``: ``liepc-bringup --lockstep`` on the paper mission;
* ``composed``: the same with ``--compose`` (plant and guidance in one process, the lean
  parts on one thread); ``composed_threads``: the same with ``LIEPC_COMPOSE_THREADS=separate``
  (a thread per rclpy node);
* ``jsbsim``, ``jsbsim_composed``: ``bringup`` and ``composed`` on JSBSim c172x.

A name may repeat (``bringup,composed,bringup,composed``: alternated rounds).

One line per run (speed, load, CPU per simulated second), then one per process.
"""

from __future__ import annotations

import os
import sys

from liepc_guidance.ros.composed import THREADS_ENV
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench import ros_harness
from liepc_guidance.tools.bench.pingpong import EXPERIMENT_QOS_ENV


def runs(sim_s: float) -> dict[str, tuple[list[list[str]], dict[str, str]]]:
    """Run name -> (commands, environment variables set for it)."""
    py = sys.executable
    ns = ["--ros-args", "-r", "__ns:=/{ns}"]
    pp = [py, "-m", "liepc_guidance.tools.bench.pingpong"]
    ping = [*pp, "ping", *ns, "-p", f"max_sim_time:={sim_s}"]
    pong = [*pp, "pong", *ns]
    sim = [py, "-m", "sim_node.sim_node", "--ros-args", "--params-file",
           ros_harness._config_file("sim.yaml"), "-r", "__ns:=/{ns}", "-p", "lockstep:=true",
           "-p", "realtime_factor:=0.0", "-p", f"max_sim_time:={sim_s}", "-p",
           "clock_period:=0.1"]
    bringup = [py, "-m", "liepc_guidance.ros.bringup", "--mission",
               str(scenarios.missions_dir() / "paper_mission.yaml"), "--lockstep",
               "--realtime-factor", "0", "--duration", f"{sim_s:g}", "--namespace",
               "{ns}", "--startup-timeout", "60"]
    jsbsim = [*bringup, "--plant", "jsbsim", "--aircraft", "c172x"]
    best_effort = {EXPERIMENT_QOS_ENV: "1"}
    return {
        "pingpong": ([ping, pong], {}),
        "pingpong_wait_set": ([[*pp, "ping", "--wait-set", *ping[4:]],
                               [*pp, "pong", "--wait-set", *pong[4:]]], {}),
        "pingpong_best_effort": ([ping, pong], best_effort),
        "sim_pong": ([sim, pong], {}),
        "sim_echo": ([sim, [py, *ros_harness.LATENCY_NODES["echo_raw"], *ns]], {}),
        "bringup": ([bringup], {}),
        "composed": ([[*bringup, "--compose"]], {}),
        "composed_threads": ([[*bringup, "--compose"]], {THREADS_ENV: "separate"}),
        "jsbsim": ([jsbsim], {}),
        "jsbsim_composed": ([[*jsbsim, "--compose"]], {}),
    }


def main(argv: list[str]) -> int:
    """Measure the runs named in ``argv``; 2 on a bad name."""
    sim_s = float(argv[0]) if argv else 60.0
    table = runs(sim_s)
    names = argv[1].split(",") if len(argv) > 1 else list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        print(f"unknown runs {unknown}; choose from {', '.join(table)}", file=sys.stderr)
        return 2
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    with ros_harness._state_dir():
        for name in names:
            commands, env = table[name]
            for key in (EXPERIMENT_QOS_ENV, THREADS_ENV):
                os.environ.pop(key, None)
            os.environ.update(env)
            r = ros_harness._lockstep_speed(commands, sim_s, 60.0)
            print(f"{name}: {r['x_real_time']:.1f}x real time, load "
                  f"{r['load_average_1min']:.2f}, {r.get('cpu_ms_per_sim_s', 0):.0f} ms CPU "
                  "per simulated s", flush=True)
            for proc, v in r.get("per_step", {}).items():
                print(f"    {proc:24s} {v['cpu_us']:7.1f} us CPU, {v['wakeups']:5.2f} wake-ups,"
                      f" {v['preempted']:5.2f} preemptions per step", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

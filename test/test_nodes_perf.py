"""Benchmarks of the nodes (slow; numbers are printed, not asserted against targets).

    python -m pytest test/test_nodes_perf.py -m slow -s
    python test/test_nodes_perf.py            # same, as a script

1. odometry -> command latency across processes at 50 Hz: this process is the plant (RK4
   of the core) and times each odometry publish to the arrival of the command stamped with
   it; the guidance node runs the paper mission in ``odom`` control mode.
2. lockstep speed: ``liepc-bringup --lockstep`` on the paper mission, simulated seconds per
   wall second (the plant's final sim time over the wall time of the flight).
"""

import math
import re
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core.mission import load_mission_file
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.processes import ProcessGroup, cpu_seconds
from liepc_guidance.ros.environment import ensure_localhost_discovery
from liepc_guidance.tools.simulator import simulate

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "config" / "missions" / "paper_mission.yaml"
SIGINT_ONLY = ((signal.SIGINT, 10.0),)
"""Stop of the measured nodes: SIGINT, 10 s, then the group is killed."""


def measure_latency(seconds: float = 30.0, rate: float = 50.0) -> np.ndarray:
    """Latencies (s) of odometry -> command for ``seconds`` at ``rate`` Hz."""
    ensure_localhost_discovery()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from liepc_guidance import interfaces as t
    from liepc_guidance.ros.conversions import fill_odometry
    from liepc_guidance.ros.qos import publisher_qos, subscription_qos
    from sim_node.plant import Plant, PlantParams

    ns = f"perf{uuid.uuid4().hex[:6]}"
    proc = ProcessGroup([sys.executable, "-m", "liepc_guidance.ros.guidance_node", "--ros-args",
                             "--params-file", str(ROOT / "config" / "guidance.yaml"),
                             "-p", "odom_qos:=reliable", "-r", f"__ns:=/{ns}"])
    rclpy.init(args=[])
    node = rclpy.create_node("latency_probe", namespace=ns)
    statuses = []
    got: dict[int, tuple[float, float, float]] = {}

    def on_cmd(m):
        got[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = (
            time.perf_counter(), -m.vector.x, m.vector.y)

    node.create_subscription(Vector3Stamped, t.CMD.name, on_cmd, subscription_qos(t.CMD))
    node.create_subscription(DiagnosticStatus, t.MISSION_STATUS.name, statuses.append,
                             subscription_qos(t.MISSION_STATUS))
    odom_pub = node.create_publisher(Odometry, t.ODOM.name, publisher_qos(t.ODOM))
    mission_pub = node.create_publisher(String, t.MISSION.name, publisher_qos(t.MISSION))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 30
        while not statuses or odom_pub.get_subscription_count() == 0:
            ex.spin_once(timeout_sec=0.05)
            assert time.monotonic() < deadline, "guidance node did not come up"
        mission_pub.publish(String(data=PAPER.read_text()))
        while len(statuses) < 2:
            ex.spin_once(timeout_sec=0.05)
        plant, msg = Plant(PlantParams(), np.zeros(5)), Odometry()
        msg.header.frame_id, msg.child_frame_id = "map", "base_link"
        dt, lat = 1.0 / rate, []
        start = time.perf_counter()
        for k in range(int(seconds * rate)):
            while time.perf_counter() < start + k * dt:
                ex.spin_once(timeout_sec=max(0.0, start + k * dt - time.perf_counter()))
            stamp = k * round(1e9 * dt)
            fill_odometry(msg, stamp, plant.measure(), plant.bank, plant.ground_velocity())
            sent = time.perf_counter()
            odom_pub.publish(msg)
            while stamp not in got and time.perf_counter() - sent < 1.0:
                ex.spin_once(timeout_sec=0.01)
            if stamp in got:
                arrived, bank, gamma_rate = got[stamp]
                lat.append(arrived - sent)
                plant.step(dt, bank, gamma_rate)  # held over the next step, as in lockstep
            else:
                plant.step(dt, plant.bank, 0.0)
        return np.array(lat)
    finally:
        proc.stop(SIGINT_ONLY)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def measure_lockstep_speed() -> tuple[float, float, str]:
    """(sim seconds, wall seconds, bringup output) of a lockstep paper mission."""
    ns = f"speed{uuid.uuid4().hex[:6]}"
    started = time.monotonic()
    out = subprocess.run([sys.executable, "-m", "liepc_guidance.ros.bringup", "--mission",
                          str(PAPER), "--lockstep", "--namespace", ns],
                         capture_output=True, text=True, timeout=600)
    total = time.monotonic() - started
    assert out.returncode == 0, out.stdout[-2000:]
    wall = float(re.search(r"mission completed after ([\d.]+) s wall", out.stdout).group(1))
    config = GuidanceConfig()
    sim = simulate(load_mission_file(str(PAPER), config.params.min_turn_radius), config,
                   np.zeros(5), 1000.0).finish_time()
    return sim, wall, f"(bringup total incl. start/stop {total:.1f} s)"


def measure_lockstep_cpu() -> dict[str, float]:
    """CPU seconds per lockstep step of each node (robust to a busy machine) and wall speed.

    The plant and guidance nodes run as ``liepc-bringup --lockstep`` starts them; their
    CPU time is read from /proc once the paper mission is completed, before they stop.
    """
    ensure_localhost_discovery()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from liepc_guidance import interfaces as t
    from liepc_guidance.ros.qos import publisher_qos, subscription_qos

    ns = f"cpu{uuid.uuid4().hex[:6]}"
    cfg = ROOT / "config"
    common = ["-r", f"__ns:=/{ns}"]
    sim = ProcessGroup([sys.executable, "-m", "sim_node.sim_node", "--ros-args",
                            "--params-file", str(cfg / "sim.yaml"), "-p", "lockstep:=true",
                            "-p", "realtime_factor:=0.0", *common])
    gui = ProcessGroup([sys.executable, "-m", "liepc_guidance.ros.guidance_node", "--ros-args",
                            "--params-file", str(cfg / "guidance.yaml"), "-p",
                            "use_sim_time:=true", "-p", "odom_qos:=reliable", *common])
    rclpy.init(args=[])
    node = rclpy.create_node("cpu_probe", namespace=ns)
    states = []
    node.create_subscription(DiagnosticStatus, t.MISSION_STATUS.name,
                             lambda m: states.append({k.key: k.value for k in m.values}),
                             subscription_qos(t.MISSION_STATUS))
    pub = node.create_publisher(String, t.MISSION.name, publisher_qos(t.MISSION))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        while not states or node.count_publishers(t.ODOM.name) == 0:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        cpu0 = {p.pid: cpu_seconds(p.pid) for p in (sim, gui)}
        pub.publish(String(data=PAPER.read_text()))
        start = time.monotonic()
        while not any(s.get("state") == "completed" for s in states):
            ex.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - start
        cpu = {p.pid: cpu_seconds(p.pid) - cpu0[p.pid] for p in (sim, gui)}
    finally:
        for p in (sim, gui):
            p.stop(SIGINT_ONLY)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    steps = 13914  # paper mission at 50 Hz (278.26 s)
    return {"wall": wall, "speed": 278.26 / wall, "sim_ms_per_step": cpu[sim.pid] / steps * 1e3,
            "guidance_ms_per_step": cpu[gui.pid] / steps * 1e3}


def report_latency(lat: np.ndarray) -> str:
    ms = lat * 1e3
    return (f"odom->cmd latency over {len(ms)} steps at 50 Hz: p50 {np.percentile(ms, 50):.3f} ms,"
            f" p90 {np.percentile(ms, 90):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, "
            f"max {ms.max():.3f} ms")


@pytest.mark.slow
@pytest.mark.ros
def test_benchmark_latency():
    lat = measure_latency(20.0)
    print("\n" + report_latency(lat))
    assert len(lat) > 900 and np.all(np.isfinite(lat))


@pytest.mark.slow
@pytest.mark.ros
def test_benchmark_lockstep_speed():
    sim, wall, note = measure_lockstep_speed()
    print(f"\nlockstep paper mission: {sim:.1f} s sim in {wall:.1f} s wall = "
          f"{sim / wall:.1f}x real time {note}")
    assert math.isfinite(wall) and wall > 0


@pytest.mark.slow
@pytest.mark.ros
def test_benchmark_lockstep_cpu_per_step():
    r = measure_lockstep_cpu()
    print(f"\nlockstep CPU per step: sim {r['sim_ms_per_step']:.3f} ms, guidance "
          f"{r['guidance_ms_per_step']:.3f} ms; {r['speed']:.1f}x real time")
    assert r["sim_ms_per_step"] > 0 and r["guidance_ms_per_step"] > 0


if __name__ == "__main__":
    r = measure_lockstep_cpu()
    print(f"lockstep CPU per step: sim {r['sim_ms_per_step']:.3f} ms, guidance "
          f"{r['guidance_ms_per_step']:.3f} ms; wall {r['wall']:.1f} s = {r['speed']:.1f}x")
    print(report_latency(measure_latency(float(sys.argv[1]) if len(sys.argv) > 1 else 30.0)))
    for _ in range(3):
        s, w, n = measure_lockstep_speed()
        print(f"lockstep paper mission: {s:.1f} s sim in {w:.1f} s wall = {s / w:.1f}x {n}")

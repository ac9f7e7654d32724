"""Speed of the JSBSim plant: lockstep over DDS and the offline closed loop (@slow).

    LIEPC_TEST_DOMAIN_ID=43 ./scripts/test test/test_jsbsim_perf.py -m slow -s

prints, side by side in one run, the kinematic and the JSBSim plant flying the same
c172x loiter (config/missions/c172x_loiter.yaml, 120 s, guidance configured for the c172x):
wall speed and CPU milliseconds per lockstep step of each node (CPU time is robust to a
busy machine: the speed the nodes would reach alone is 20 ms / (sum of the CPU per step +
the DDS round trip)), and the offline closed loop's simulated seconds per wall / CPU second.
"""

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core.mission import load_mission_file
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.ros.environment import ensure_localhost_discovery
from liepc_guidance.share import airframe
from liepc_guidance.tools.simulator import simulate
from sim_node.jsbsim_plant import JSBSimParams
from sim_node.plant import PlantParams

pytest.importorskip("jsbsim")
ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "config" / "missions" / "c172x_loiter.yaml"


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def lockstep_cpu(plant: str) -> dict:
    """Wall speed and CPU ms per step of sim_node and guidance_node on the c172x loiter."""
    ensure_localhost_discovery()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from liepc_guidance.ros.qos import LATCHED_QOS, STATUS_QOS

    ns = f"perf{uuid.uuid4().hex[:6]}"
    cfg = ROOT / "config"
    common = ["-r", f"__ns:=/{ns}"]
    frame = airframe("c172x")
    kin = [f"speed:={frame.cruise_speed}", "bank_max_deg:=45.0", "gamma_max_deg:=5.0",
           "gamma_rate_max_deg:=6.0"]
    plant_p = (["plant:=jsbsim", "aircraft:=c172x"] if plant == "jsbsim" else kin)
    sim = subprocess.Popen([sys.executable, "-m", "sim_node.sim_node", "--ros-args",
                            "--params-file", str(cfg / "sim.yaml"), "-p", "lockstep:=true",
                            "-p", "realtime_factor:=0.0",
                            *[a for p in plant_p for a in ("-p", p)], *common],
                           process_group=0)
    gui = subprocess.Popen([sys.executable, "-m", "liepc_guidance.ros.guidance_node",
                            "--ros-args", "--params-file", str(cfg / "guidance.yaml"), "-p",
                            "use_sim_time:=true", "-p", "aircraft:=c172x", "-p",
                            f"angles_from_velocity:={str(plant == 'jsbsim').lower()}", *common],
                           process_group=0)
    rclpy.init(args=[])
    node = rclpy.create_node("perf_probe", namespace=ns)
    states = []
    node.create_subscription(DiagnosticStatus, "mission/status",
                             lambda m: states.append({k.key: k.value for k in m.values}),
                             STATUS_QOS)
    pub = node.create_publisher(String, "mission", LATCHED_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        while not states or node.count_publishers("odom") == 0:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        cpu0 = {p.pid: _cpu_seconds(p.pid) for p in (sim, gui)}
        pub.publish(String(data=MISSION.read_text()))
        start = time.monotonic()
        while not any(s.get("state") == "completed" for s in states):
            ex.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - start
        cpu = {p.pid: _cpu_seconds(p.pid) - cpu0[p.pid] for p in (sim, gui)}
    finally:
        for p in (sim, gui):
            os.killpg(p.pid, 2)
            p.wait(10)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    steps = 6000  # 120 s at 50 Hz
    return {"speed": 120.0 / wall, "sim_ms_per_step": cpu[sim.pid] / steps * 1e3,
            "guidance_ms_per_step": cpu[gui.pid] / steps * 1e3}


def offline_speed(plant: str) -> dict:
    """Simulated seconds per wall and per CPU second of the offline c172x loiter."""
    frame = airframe("c172x")
    config = frame.configure(GuidanceConfig())
    mission = load_mission_file(str(MISSION), config.params.min_turn_radius)
    spec = (JSBSimParams(airframe=frame) if plant == "jsbsim" else
            PlantParams(speed=frame.cruise_speed, bank_max=frame.bank_max,
                        gamma_max=frame.gamma_max, gamma_rate_max=frame.gamma_rate_max))
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(mission, config, np.zeros(5), 600.0, plant=spec,
                   angles_from_velocity=plant == "jsbsim")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert res.completed
    return {"speed": res.t[-1] / wall, "speed_cpu": res.t[-1] / cpu}


@pytest.mark.slow
@pytest.mark.ros
def test_benchmark_jsbsim_speed():
    load = os.getloadavg()[0]
    rows = {p: {**lockstep_cpu(p), **{f"offline_{k}": v for k, v in offline_speed(p).items()}}
            for p in ("kinematic", "jsbsim")}
    print(f"\nload average {load:.1f} -> {os.getloadavg()[0]:.1f}; c172x loiter, 120 s:")
    for plant, r in rows.items():
        print(f"  {plant:9s}: lockstep {r['speed']:.1f}x wall, sim_node "
              f"{r['sim_ms_per_step']:.3f} ms CPU/step, guidance {r['guidance_ms_per_step']:.3f}"
              f" ms CPU/step; offline {r['offline_speed']:.1f}x wall, "
              f"{r['offline_speed_cpu']:.1f}x CPU")
    # JSBSim adds to the plant node's CPU, it does not dominate it (DDS does), and the
    # offline closed loop keeps above 50x per CPU second (wall speed depends on the load)
    assert rows["jsbsim"]["sim_ms_per_step"] < 2.0 * rows["kinematic"]["sim_ms_per_step"]
    assert rows["jsbsim"]["offline_speed_cpu"] > 50.0

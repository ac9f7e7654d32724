"""The benchmark's DDS harness: node latency and lockstep speed over real DDS.

Odometry-to-command latency of a guidance_node process and the speed of
``liepc-bringup --lockstep``, measured on the real nodes started as process groups
(:class:`liepc_guidance.processes.ProcessGroup`).

rclpy and the message packages are imported inside the functions, so the offline parts of
the benchmark run without ROS.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from liepc_guidance.processes import ProcessGroup
from liepc_guidance.tools import scenarios
from sim_node.plant import Plant, PlantParams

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
            proc.stop()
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
            proc.stop()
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


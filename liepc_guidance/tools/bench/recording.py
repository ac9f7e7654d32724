"""The recorder's harness and the recording benchmarks.

Synthetic traffic, start/stop of a recorder process, and the two benchmarks of
``liepc-bench --recording`` (recorder CPU, bag analysis time).

Used by the benchmark and by test/test_recorder.py. The recorder runs as its own process
group (:class:`liepc_guidance.processes.ProcessGroup`); rclpy and the message packages are
imported inside the functions, so importing this module needs no ROS (nor matplotlib).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from liepc_guidance import interfaces
from liepc_guidance.core.metrics import FlightSeries
from liepc_guidance.processes import ProcessGroup, cpu_seconds
from liepc_guidance.ros.environment import ensure_localhost_discovery


class SyntheticTraffic:
    """Publishes every default topic like a running flight, for tests and benchmarks.

    Per :meth:`step`: odom, cmd, guidance/reference, guidance/error and /clock (stamp
    ``k / rate``); at start: a latched mission and mission/active; mission/status every
    ``status_every`` steps; /diagnostics once per simulated second. The published
    messages' key fields are kept in :attr:`sent` (per topic: list of tuples) so a test
    can compare them with what was recorded.
    """

    def __init__(self, node: Any, rate: float = 50.0, status_every: int = 50) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        from geometry_msgs.msg import PoseStamped, Vector3Stamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String

        self.node, self.rate, self.status_every = node, rate, status_every
        self.types = dict(odom=Odometry, cmd=Vector3Stamped, reference=PoseStamped,
                          error=Vector3Stamped, clock=Clock, status=DiagnosticStatus,
                          diag=DiagnosticArray, kv=KeyValue, string=String)

        from liepc_guidance.ros.qos import profile

        def pub(kind: Any, spec: interfaces.TopicSpec) -> Any:
            # The bag's QoS (the readers'), so that what is sent is what gets recorded.
            return node.create_publisher(kind, spec.name, profile(spec.qos))

        t = interfaces
        self.pubs = {"odom": pub(Odometry, t.ODOM), "cmd": pub(Vector3Stamped, t.CMD),
                     "reference": pub(PoseStamped, t.REFERENCE),
                     "error": pub(Vector3Stamped, t.ERROR), "clock": pub(Clock, t.CLOCK),
                     "status": pub(DiagnosticStatus, t.MISSION_STATUS),
                     "diag": pub(DiagnosticArray, t.DIAGNOSTICS),
                     "mission": pub(String, t.MISSION), "active": pub(String, t.MISSION_ACTIVE)}
        self.sent: dict[str, list] = {k: [] for k in self.pubs}
        self.k = 0

    def publish_mission(self, document: str) -> None:
        """Publish the latched mission documents."""
        for key in ("mission", "active"):
            self.pubs[key].publish(self.types["string"](data=document))
            self.sent[key].append((document,))

    def step(self) -> None:
        """Publish one control step's messages."""
        import math

        k, ty = self.k, self.types
        ns = int(round(k * 1e9 / self.rate))
        stamp = ty["clock"]().clock
        stamp.sec, stamp.nanosec = ns // 10**9, ns % 10**9
        self.pubs["clock"].publish(ty["clock"](clock=stamp))
        self.sent["clock"].append((ns,))
        odom = ty["odom"]()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = stamp, "map", "base_link"
        angle = 0.15 * k / self.rate
        p = odom.pose.pose.position
        p.x, p.y, p.z = 1000 * math.cos(angle), 1000 * math.sin(angle), 100.0 + k * 1e-3
        q = odom.pose.pose.orientation
        q.z, q.w = math.sin((angle + math.pi / 2) / 2), math.cos((angle + math.pi / 2) / 2)
        odom.twist.twist.linear.x = 150.0
        self.pubs["odom"].publish(odom)
        self.sent["odom"].append((ns, p.x, p.y, p.z, q.z, q.w))
        cmd = ty["cmd"]()
        cmd.header.stamp, cmd.header.frame_id = stamp, "base_link"
        cmd.vector.x, cmd.vector.y = -0.1 - 1e-6 * k, 0.01
        self.pubs["cmd"].publish(cmd)
        self.sent["cmd"].append((ns, cmd.vector.x, cmd.vector.y))
        ref = ty["reference"]()
        ref.header.stamp, ref.header.frame_id = stamp, "map"
        ref.pose.position.x, ref.pose.position.y = p.x + 5.0, p.y
        ref.pose.orientation.w = 1.0
        self.pubs["reference"].publish(ref)
        self.sent["reference"].append((ns,))
        err = ty["error"]()
        err.header.stamp, err.header.frame_id = stamp, "map"
        err.vector.x, err.vector.y, err.vector.z = 5.0, 1.0, 0.5
        self.pubs["error"].publish(err)
        self.sent["error"].append((ns,))
        if k % self.status_every == 0:
            self._status(k)
        if k % max(1, int(round(self.rate))) == 0:
            self.pubs["diag"].publish(ty["diag"]())
            self.sent["diag"].append((ns,))
        self.k += 1

    def _status(self, k: int) -> None:
        ty = self.types
        values = {"mission_id": "000000000000", "state": "active", "reason": "", "leg": "0",
                  "waypoint": str(k // self.status_every), "legs_completed": "0",
                  "waypoints_completed": str(k // self.status_every), "name": "synthetic",
                  "event": f"waypoint {k // self.status_every - 1} reached" if k else ""}
        msg = ty["status"](level=ty["status"].OK, name="mission", hardware_id="000000000000",
                           message="active",
                           values=[ty["kv"](key=a, value=b) for a, b in values.items()])
        self.pubs["status"].publish(msg)
        self.sent["status"].append((values["waypoint"],))


def start_recorder(output: Path, extra: Sequence[str] = (),
                   ros_args: Sequence[str] = ()) -> ProcessGroup:
    """Start ``recorder --output OUTPUT`` as a process group (stdout/stderr piped, text)."""
    cmd = [sys.executable, "-m", "liepc_guidance.ros.recorder", "--output", str(output), *extra]
    if ros_args:
        cmd += ["--ros-args", *ros_args]
    return ProcessGroup(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_subscribers(node: Any, executor: Any, topics: Sequence[str],
                         timeout: float = 15.0) -> bool:
    """Spin until every topic in ``topics`` has a subscriber (True) or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(node.count_subscribers(t) > 0 for t in topics):
            return True
        executor.spin_once(timeout_sec=0.05)
    return False


class RecorderProbe:
    """Listens to the recorder's ``/diagnostics`` (1 Hz) to know what it has received.

    Two uses: a first status means the recorder has discovered this participant (so
    reliable topics published from here now reach it), and ``received <topic>`` counts let
    a caller wait until everything it published has arrived before stopping the recorder.
    """

    def __init__(self, node: Any, executor: Any, output: Path | str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        self.node, self.executor = node, executor
        self.output = str(output)  # the recorder's hardware_id: other recorders are ignored
        self.values: dict[str, str] | None = None
        from liepc_guidance.ros.qos import subscription_qos

        spec = interfaces.DIAGNOSTICS
        node.create_subscription(DiagnosticArray, spec.name, self._on_diagnostics,
                                 subscription_qos(spec))

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name == "recorder" and status.hardware_id == self.output:
                self.values = {kv.key: kv.value for kv in status.values}

    def received(self, topic: str) -> int:
        """Messages of ``topic`` the recorder reported received (0 before any report)."""
        return int((self.values or {}).get(f"received {topic}", 0))

    def wait(self, done: Any, timeout: float) -> bool:
        """Spin until ``done()`` is true (True) or ``timeout`` s pass (False)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return bool(done())


def stop_recorder(proc: ProcessGroup, sig: int = signal.SIGINT,
                  timeout: float = 20.0) -> tuple[int, str, str]:
    """Send ``sig`` to the recorder's group and wait; (exit code, stdout, stderr)."""
    proc.signal_group(sig)
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def benchmark_recorder_cpu(seconds: float = 10.0, rate: float = 50.0,
                           storage: str = "mcap") -> dict:
    """CPU use of a recorder subprocess recording all default topics at ``rate`` Hz.

    Publishes :class:`SyntheticTraffic` from this process (its own rclpy context), measures
    the recorder's user+system CPU time over ``seconds`` of steady recording, then stops
    it with SIGINT and checks the bag. Returns ``cpu_percent`` (of one core), published
    and recorded message counts, and the exit code.
    """
    ensure_localhost_discovery()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from liepc_guidance.bags.reader import jazzy_typestore  # noqa: F401  (warm import)

    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bench"
        namespace = f"/bench{os.getpid()}"  # our topics only, whoever shares the domain
        proc = start_recorder(bag, ["--storage", storage], ["-r", f"__ns:={namespace}"])
        context = rclpy.Context()
        rclpy.init(context=context)
        try:
            node = rclpy.create_node("recorder_benchmark", namespace=namespace,
                                     context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            traffic = SyntheticTraffic(node, rate)
            probe = RecorderProbe(node, executor, bag)
            if not (wait_for_subscribers(node, executor, ["odom", "mission/status", "/clock"])
                    and probe.wait(lambda: probe.values is not None, 15.0)):
                proc.kill()
                raise RuntimeError("recorder did not come up within 30 s")
            traffic.publish_mission("name: bench\nlegs: []\n")
            cpu0, t0 = cpu_seconds(proc.pid), time.monotonic()
            steps = int(seconds * rate)
            for i in range(steps):
                traffic.step()
                executor.spin_once(timeout_sec=0)
                time.sleep(max(0.0, t0 + (i + 1) / rate - time.monotonic()))
            cpu = cpu_seconds(proc.pid) - cpu0
            wall = time.monotonic() - t0
            probe.wait(lambda: probe.received(f"{namespace}/odom") >= steps, 10.0)
            code, out, _ = stop_recorder(proc)
        finally:
            if proc.poll() is None:
                proc.kill()
            rclpy.try_shutdown(context=context)
        from rosbags.rosbag2 import Reader

        with Reader(bag) as reader:
            recorded = {c.topic: c.msgcount for c in reader.connections}
    published = {traffic.pubs[k].topic_name: len(v) for k, v in traffic.sent.items()}
    # /diagnostics also holds the recorder's own status, so it is left out of "missing"
    missing = {t: n - recorded.get(t, 0) for t, n in published.items() if t != "/diagnostics"}
    return {"cpu_percent": 100.0 * cpu / wall, "seconds": wall, "rate": rate,
            "published": published, "recorded": recorded, "missing": missing,
            "exit_code": code, "stdout": out}


def synthetic_loiter(hours: float = 1.0, rate: float = 50.0) -> tuple[FlightSeries, str]:
    """A long circular loiter (R = 1000 m, V = 150 m/s) as a series, and its mission."""
    n = int(hours * 3600 * rate) + 1
    t = np.arange(n) / rate
    w = 150.0 / 1000.0
    angle = w * t
    wobble = 5.0 * np.sin(0.05 * t)
    state = np.column_stack([(1000 + wobble) * np.cos(angle), (1000 + wobble) * np.sin(angle),
                             np.full(n, 1000.0), angle + math.pi / 2, np.zeros(n)])
    reference = np.column_stack([1000 * np.cos(angle), 1000 * np.sin(angle), np.full(n, 1000.0),
                                 angle + math.pi / 2, np.zeros(n)])
    series = FlightSeries(
        t=t, state=state, reference=reference, bank=np.full(n, math.atan(150 * w / 9.80665)),
        gamma_rate=np.zeros(n), h=np.full(n, 0.5), point_error=np.abs(wobble),
        cross_track=np.abs(wobble), leg=np.zeros(n, int), waypoint=np.full(n, -1),
        events=[], name="synthetic")
    doc = ("name: synthetic_loiter\nlegs:\n  - type: loiter\n    pattern: circle\n"
           "    center: [0, 0]\n    radius: 1000\n    altitude: 1000\n")
    return series, doc


def benchmark_analysis(hours: float = 1.0, rate: float = 50.0) -> dict:
    """Seconds to analyse a ``hours``-long bag at ``rate`` Hz (all plots and reports).

    Reports wall time and this process's CPU time (the analysis is single-threaded, so on
    an otherwise idle machine the two agree; on a loaded one the CPU time is the fair
    number).

    The bag (odom, cmd, guidance/reference, guidance/error, /clock at ``rate``, mission and
    status) is written first with :func:`~liepc_guidance.bags.writer.write_flight_bag`, split
    every 60 s like the recorder's default; only the analysis is timed.
    """
    # matplotlib is imported by the analysis: only when this benchmark runs
    from liepc_guidance.bags.analysis import analyze
    from liepc_guidance.bags.writer import write_flight_bag

    series, doc = synthetic_loiter(hours, rate)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        counts = write_flight_bag(Path(tmp) / "long", series, doc, max_duration=60.0)
        t1, cpu1 = time.perf_counter(), time.process_time()
        analyze([Path(tmp) / "long"], Path(tmp) / "report", progress=False)
        t2, cpu2 = time.perf_counter(), time.process_time()
    return {"hours": hours, "rate": rate, "messages": sum(counts.values()),
            "odometry": counts["/odom"], "write_seconds": t1 - t0, "analysis_seconds": t2 - t1,
            "analysis_cpu_seconds": cpu2 - cpu1}


def recording_section(quick: bool) -> dict:
    """The ``--recording`` section of the benchmark: recorder CPU and bag analysis time.

    Quick: 5 s of recording and a 0.1 h bag; otherwise 20 s and a 1 h bag (the numbers of
    docs/RECORDING.md). The recorder runs on the ROS domain the caller chose, or one derived
    from this process's id (never the default domain of other sessions).
    """
    import importlib.util

    if importlib.util.find_spec("rclpy") is None:
        return {"measured": False, "reason": "rclpy not available"}
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    try:
        cpu = benchmark_recorder_cpu(5.0 if quick else 20.0)
    except RuntimeError as exc:
        return {"measured": False, "reason": str(exc)}
    analysis = benchmark_analysis(0.1 if quick else 1.0)
    values = {"recorder_cpu_percent": cpu["cpu_percent"],
              "recorder_seconds": cpu["seconds"],
              # published here but not in the bag (a negative count per topic would be
              # messages of other publishers on the global /clock, not a recorder loss)
              "recorder_missing_messages": sum(max(0, n) for n in cpu["missing"].values()),
              "recorder_exit_code": cpu["exit_code"],
              "analysis_hours": analysis["hours"], "analysis_messages": analysis["messages"],
              "analysis_wall_s": analysis["analysis_seconds"],
              "analysis_cpu_s": analysis["analysis_cpu_seconds"]}
    return {"measured": True, "values": values}

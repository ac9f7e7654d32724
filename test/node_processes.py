"""Shared helpers of the DDS tests: node processes and the test process's own rclpy node.

Imported by test_nodes.py and test_faults.py (pytest puts this folder on sys.path).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

from liepc_guidance.processes import ProcessGroup


class Proc:
    """A node process in its own process group, its output in a log file."""

    def __init__(self, argv: list[str], log: Path) -> None:
        self.log = log
        self._fh = open(log, "ab")  # noqa: SIM115 - closed in stop()
        self.p = ProcessGroup(argv, stdout=self._fh, stderr=subprocess.STDOUT,
                              env_extra={"PYTHONUNBUFFERED": "1"})

    def alive(self) -> bool:
        return self.p.alive()

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self, sig=signal.SIGINT, timeout=10.0) -> int:
        """``sig`` to the group, SIGKILL after ``timeout`` s; the exit code."""
        self.p.stop(((sig, timeout), (signal.SIGKILL, 5.0)))
        self._fh.close()
        return self.p.returncode


def node_argv(module: str, ns: str, params_file: Path, **params) -> list[str]:
    """``python -m module`` with a params file, a namespace and ``-p key:=value`` overrides."""
    argv = [sys.executable, "-m", module, "--ros-args", "--params-file", str(params_file),
            "-r", f"__ns:=/{ns}"]
    for key, value in params.items():
        value = str(value).lower() if isinstance(value, bool) else value
        value = "''" if value == "" else value   # rcl cannot parse "key:=" (empty)
        argv += ["-p", f"{key}:={value}"]
    return argv


def composed_argv(nodes: dict[str, list[str]]) -> list[str]:
    """``python -m liepc_guidance.ros.composed`` running ``nodes`` (name -> its ``node_argv``).

    Each node keeps the ``--ros-args`` of its own process (``node_argv(...)[3:]``).
    """
    argv = [sys.executable, "-m", "liepc_guidance.ros.composed"]
    for name, node in nodes.items():
        argv += ["--node", name, *node[3:]]
    return argv


class NodeClient:
    """The test process's endpoints on its shared node: spin helpers and clean-up.

    Subclasses set ``node``, ``executor`` and the lists ``_subs`` and ``_pubs`` of what
    they created, so that :meth:`close` leaves the shared node as it found it.
    """

    node: object
    executor: SingleThreadedExecutor
    _subs: list
    _pubs: list

    def spin_until(self, predicate, timeout: float, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        for sub in self._subs:
            self.node.destroy_subscription(sub)
        for pub in self._pubs:
            self.node.destroy_publisher(pub)


def node_processes(tmp_path: Path, config: Path, guidance_defaults: dict | None = None):
    """Generator for a fixture: ``start(module, ns, **params) -> Proc``.

    sim_node gets ``config/sim.yaml``, the guidance node ``config/guidance.yaml`` plus
    ``guidance_defaults`` (overridable per call); every process is stopped at the end and
    its log must hold no traceback.
    """
    started: list[Proc] = []

    def start(module: str, ns: str, **params) -> Proc:
        sim = module.startswith("sim_node")
        params_file = config / ("sim.yaml" if sim else "guidance.yaml")
        if not sim:
            params = {**(guidance_defaults or {}), **params}
        proc = Proc(node_argv(module, ns, params_file, **params),
                    tmp_path / f"{module.rsplit('.', 1)[-1]}-{len(started)}.log")
        started.append(proc)
        return proc

    yield start
    for proc in started:
        proc.stop()
        assert "Traceback" not in proc.output(), proc.output()[-3000:]


def own_node(name: str):
    """Generator for a module-scoped fixture: (node, executor) of the test process."""
    rclpy.init(args=[])
    node = rclpy.create_node(f"{name}_{os.getpid()}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()

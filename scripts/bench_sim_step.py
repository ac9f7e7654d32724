"""sim_node's Python per lockstep command, in process (no second node): CPU us per command.

    python scripts/bench_sim_step.py [--cold MB] [--ab REF_TREE [ROUNDS]]
                                     [--ros-args -p plant:=jsbsim ...]

Builds a lockstep ``SimNode`` (config/sim.yaml) and feeds its command callback the answer
to each odometry it publishes, 6000 times: decode, plant step, odometry encode, publish
(no subscriber matched). Prints the mean, median and p90 thread CPU of the last 5000, and
for the JSBSim plant the share of JSBSim's own ``FGFDMExec.run()`` in it (timed inside).

``--cold MB``: walk MB of memory between two commands (not timed), as the guidance process
does between two steps in lockstep: the plant's code and data then come from far caches,
which is the regime over DDS (warm, a tight loop flatters Python and JSBSim alike).

``--ab REF_TREE [ROUNDS]``: run this script ROUNDS times (default 3) with REF_TREE (e.g.
``git archive main | tar -x -C /tmp/ref``) first on PYTHONPATH and then with this
checkout, alternated in one run (A/B, issue 17); the other options go to every run.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import time

CONFIG = pathlib.Path(__file__).resolve().parent.parent / "config" / "sim.yaml"


class _TimedRun:
    """Wraps an FGFDMExec: ``run()`` timed in thread CPU, the rest passed through."""

    def __init__(self, fdm) -> None:
        self._fdm, self.ns = fdm, 0

    def run(self) -> bool:
        t0 = time.thread_time_ns()
        ok = self._fdm.run()
        self.ns += time.thread_time_ns() - t0
        return ok

    def __getattr__(self, name: str):
        return getattr(self._fdm, name)


def _option(argv: list[str], name: str, default: str | None = None) -> str | None:
    return argv[argv.index(name) + 1] if name in argv else default


def bench(argv: list[str]) -> int:
    """Run the loop; print one line."""
    import numpy as np
    import rclpy
    from rclpy.context import Context

    from liepc_guidance.cdr import Vector3StampedEncoder
    from sim_node.sim_node import SimNode

    extra = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    cold_mb = float(_option(argv, "--cold", "0"))
    walk = np.ones(int(cold_mb * 2**20 / 8)) if cold_mb > 0 else None
    ctx = Context()
    rclpy.init(args=["bench_sim_step", "--ros-args", "--params-file", str(CONFIG), "-p",
                     "lockstep:=true", "-p", "realtime_factor:=0.0", "-p", "clock_period:=0.1",
                     "-p", "publish_tf:=false", "-r", "__ns:=/bench_sim_step", *extra],
               context=ctx)
    node = SimNode(context=ctx)
    timed = None
    if hasattr(node.plant, "_fdm"):   # the JSBSim plant: time its engine inside the step
        timed = node.plant._fdm = _TimedRun(node.plant._fdm)
    try:
        encoder = Vector3StampedEncoder("base_link")
        node._publish()   # the first offer, as the watchdog makes it
        times, engine = [], []
        for _ in range(6000):
            raw = encoder.encode(node._awaiting, -0.3, 0.001, 0.0)   # a right turn, level
            if walk is not None:
                walk.sum()
            e0 = timed.ns if timed else 0
            t0 = time.thread_time_ns()
            node._on_cmd(raw)
            times.append(time.thread_time_ns() - t0)
            engine.append((timed.ns if timed else 0) - e0)
        warm = sorted(times[1000:])
        line = (f"{sys.modules[SimNode.__module__].__file__}: mean "
                f"{sum(warm) / len(warm) / 1e3:.1f} us, median {warm[len(warm) // 2] / 1e3:.1f}"
                f" us, p90 {warm[int(len(warm) * 0.9)] / 1e3:.1f} us per command (thread CPU)")
        if timed:
            share = sum(engine[1000:]) / sum(times[1000:])
            line += (f"; JSBSim run() {sum(engine[1000:]) / len(warm) / 1e3:.1f} us mean, "
                     f"{100 * share:.0f} %")
        print(line + (f", {cold_mb:g} MB walked between commands" if walk is not None else ""))
    finally:
        node.io.destroy_node()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return 0


def alternate(argv: list[str]) -> int:
    """A/B: the reference tree and this checkout, alternated ``ROUNDS`` times."""
    i = argv.index("--ab")
    ref = pathlib.Path(argv[i + 1]).resolve()
    rounds = int(argv[i + 2]) if len(argv) > i + 2 and argv[i + 2].isdigit() else 3
    rest = argv[:i] + argv[i + 2 + (len(argv) > i + 2 and argv[i + 2].isdigit()):]
    if not (ref / "sim_node" / "sim_node.py").is_file():
        print(f"error: --ab {ref}: no sim_node/sim_node.py there", file=sys.stderr)
        return 2
    here = str(pathlib.Path(__file__).resolve().parent.parent)
    for _ in range(rounds):
        for tree in (str(ref), here):
            env = dict(os.environ, PYTHONPATH=os.pathsep.join(
                [tree, *filter(None, [os.environ.get("PYTHONPATH")])]))
            code = subprocess.call([sys.executable, __file__, *rest], env=env,
                                   stderr=subprocess.DEVNULL)
            if code:
                return code
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(alternate(args) if "--ab" in args else bench(args))

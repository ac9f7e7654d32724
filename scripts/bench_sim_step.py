"""sim_node's Python per lockstep command, in process (no second node): CPU us per command.

    python scripts/bench_sim_step.py [--ros-args -p plant:=jsbsim ...]

Builds a lockstep ``SimNode`` (config/sim.yaml) and feeds its command callback the answer
to each odometry it publishes, 6000 times: decode, plant step, odometry encode, publish
(no subscriber matched). Prints the mean, median and p90 thread CPU of the last 5000.
With another tree first on PYTHONPATH it measures that tree's node (A/B, issue 17).
"""

from __future__ import annotations

import pathlib
import sys
import time

import rclpy
from rclpy.context import Context

from liepc_guidance.cdr import Vector3StampedEncoder
from sim_node.sim_node import SimNode

CONFIG = pathlib.Path(__file__).resolve().parent.parent / "config" / "sim.yaml"


def main(argv: list[str]) -> int:
    """Run the loop; print one line."""
    extra = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []
    ctx = Context()
    rclpy.init(args=["bench_sim_step", "--ros-args", "--params-file", str(CONFIG), "-p",
                     "lockstep:=true", "-p", "realtime_factor:=0.0", "-p", "clock_period:=0.1",
                     "-p", "publish_tf:=false", "-r", "__ns:=/bench_sim_step", *extra],
               context=ctx)
    node = SimNode(context=ctx)
    try:
        encoder = Vector3StampedEncoder("base_link")
        node._publish()   # the first offer, as the watchdog makes it
        times = []
        for _ in range(6000):
            raw = encoder.encode(node._awaiting, -0.3, 0.001, 0.0)   # a right turn, level
            t0 = time.thread_time_ns()
            node._on_cmd(raw)
            times.append(time.thread_time_ns() - t0)
        warm = sorted(times[1000:])
        print(f"{sys.modules[SimNode.__module__].__file__}: mean "
              f"{sum(warm) / len(warm) / 1e3:.1f} us, median {warm[len(warm) // 2] / 1e3:.1f}"
              f" us, p90 {warm[int(len(warm) * 0.9)] / 1e3:.1f} us per command (thread CPU)")
    finally:
        node.io.destroy_node()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

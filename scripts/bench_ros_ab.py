"""A/B of the ROS hot path in one run: another tree's nodes against this checkout's.

    git archive main | tar -x -C /tmp/ref          # the reference tree (any commit)
    cp liepc_guidance/cdr.py /tmp/ref/liepc_guidance/                  # the echo floor needs
    cp liepc_guidance/tools/bench/echo_node.py /tmp/ref/liepc_guidance/tools/bench/
    cp liepc_guidance/tools/bench/pingpong.py /tmp/ref/liepc_guidance/tools/bench/
    python scripts/bench_ros_ab.py /tmp/ref [ROUNDS] [--jsbsim] [--ref-env VAR=VALUE ...]

Each round measures the reference's nodes, then this checkout's, with this checkout's
harness (liepc_guidance.tools.bench.ros_harness: latency against the echo floor, lockstep
against its floors: sim_node + raw echo, and the two-process ping-pong), so both sides
see nearly the same load; ``--jsbsim`` adds the lockstep of JSBSim c172x (no ping-pong).
The reference's node processes get it first on PYTHONPATH; the working directory is moved
out of the checkout, because ``python -m`` puts it before PYTHONPATH. ``--ref-env VAR=VALUE``
sets VAR for the reference's rounds only (e.g. the checkout itself as the reference with
``--ref-env LIEPC_LEAN_EXECUTOR=single``: one executor against the other); this
checkout's rounds run without it. One JSON line per measurement.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile

from liepc_guidance.tools.bench import ros_harness


def main(argv: list[str]) -> int:
    """Run the A/B rounds; 2 on bad arguments."""
    if not argv or not os.path.isdir(os.path.join(argv[0], "liepc_guidance")):
        print("usage: bench_ros_ab.py REFERENCE_TREE [ROUNDS]", file=sys.stderr)
        return 2
    jsbsim = "--jsbsim" in argv
    argv = [a for a in argv if a != "--jsbsim"]
    ref_env: dict[str, str] = {}
    while "--ref-env" in argv:
        i = argv.index("--ref-env")
        var, sep, value = (argv[i + 1] if i + 1 < len(argv) else "").partition("=")
        if not sep or not var:
            print("bench_ros_ab.py: --ref-env needs VAR=VALUE", file=sys.stderr)
            return 2
        ref_env[var] = value
        del argv[i:i + 2]
    ref, rounds = os.path.abspath(argv[0]), int(argv[1]) if len(argv) > 1 else 1
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.chdir(tempfile.gettempdir())
    for _ in range(rounds):
        for label, path in (("reference", ref), ("this", None)):
            if path:
                os.environ["PYTHONPATH"] = path
                os.environ.update(ref_env)
            else:
                os.environ.pop("PYTHONPATH", None)
                for var in ref_env:
                    os.environ.pop(var, None)
            with ros_harness._state_dir():   # no guidance node resumes another's mission
                lat = ros_harness.ros_latency(15.0)
                lock = ros_harness.ros_lockstep(120.0)
                row = {"nodes": label, **lat, **{f"lockstep_{k}": v for k, v in lock.items()}}
                if jsbsim:
                    row.update({f"jsbsim_{k}": v for k, v in ros_harness.ros_lockstep(
                        120.0, plant="jsbsim", aircraft="c172x", pingpong=False).items()})
            row["env"] = ref_env if path else {}
            print(json.dumps({k: round(v, 3) if isinstance(v, float) else v
                              for k, v in row.items()}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

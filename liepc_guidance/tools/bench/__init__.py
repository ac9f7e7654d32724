"""Benchmarks (``liepc-bench``): compute cost, guidance quality, bounds, ROS timing, goals.

One run prints groups of markdown tables (``--json`` prints one JSON document):

1. **compute** (:mod:`.timing`): one step of the controller (planar, 3D, 3D adaptive), of
   the L1 law and of the plant, in microseconds (median over ``--repeats`` repeats of a
   timed loop); the paper's mission in the offline simulator at 50 Hz (wall seconds); the
   section V h study (planar loiter, h = 0.1 .. 1.3 s) and how its wall time grows with the
   number of runs.
2. **quality** (:mod:`.quality`, metric definitions there): every scenario of
   :mod:`liepc_guidance.tools.scenarios` flown by every controller of
   :data:`~liepc_guidance.tools.scenarios.CONTROLLERS`, side by side.
3. **bounds** (:mod:`.ratios`): the physical lower bound of each scenario
   (:mod:`liepc_guidance.core.bounds`) and each controller's ratio to it.
4. **ROS** (:mod:`.ros_harness`): odometry-to-command latency across processes and lockstep
   speed on the real nodes (``--ros``; reported as not measured otherwise).
5. **recording** (:mod:`.recording`, ``--recording`` only): recorder CPU and analysis time.

Then the goals (:mod:`.goals`, data in ``config/bench/goals.yaml``), each with the
measured value, met/missed and the margin; :mod:`.report` writes the markdown and
:mod:`.cli` is the command line with its campaigns (benchmark, ``--l1-sweep``
(:mod:`.l1_sweep`)).

Where to add things: a controller is one entry of ``scenarios.CONTROLLERS``; a plant one
entry of :data:`.plants.PLANTS` (``quality.fly(..., plant=NAME)``); a scenario one entry of
the scenario set; a goal one entry of the goals file; a campaign one entry of
:data:`.cli.CAMPAIGNS`.

The flights are deterministic (no noise), so the quality tables come from one flight per
scenario and controller; only the timings are repeated.
"""

from liepc_guidance.tools.bench.cli import main

__all__ = ["main"]

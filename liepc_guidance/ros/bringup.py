"""liepc-bringup: start the plant, the guidance node and the recorder, fly a mission.

The entry script that stands in for a launch file. It

1. validates the mission file locally (exit 2 on a bad file, nothing started);
2. starts ``sim_node``, ``guidance_node`` and, with ``--record``, ``recorder`` as separate
   processes (``python -m``, each in its own process group; ``--compose``: the plant and
   the guidance node in one, :mod:`liepc_guidance.ros.composed`), with their parameter files,
   ``use_sim_time`` and an optional namespace; their output is echoed line by line,
   prefixed with the node name; the guidance node's resume file is in ``--state-dir``
   (default: a temporary folder of this run: a run is a new flight, it never resumes what
   an earlier run left in ``~/.ros``);
3. publishes the mission itself on ``mission`` (latched) and keeps that publisher alive for
   the whole run, so a guidance node restarted meanwhile gets it again;
4. prints each mission state change and waits for ``completed`` on ``mission/status``,
   the ``--duration`` (simulated seconds), a child dying, or SIGINT/SIGTERM;
5. stops the children (SIGINT to the group, then SIGTERM, then SIGKILL after timeouts),
   and with ``--report`` runs ``liepc-analyze BAGDIR --out REPORT``.

Exit codes: 0 mission completed (or ``--duration`` elapsed with the mission running
normally), 1 failure (mission rejected, a node died, startup timeout, recording or report
failed), 2 invalid arguments or mission file, 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time

from liepc_guidance import interfaces
from liepc_guidance.core.mission import MissionError, parse_mission
from liepc_guidance.core.types import LAWS
from liepc_guidance.processes import CPU_AFFINITY_ENV, EchoedProcess, lockstep_cpus
from liepc_guidance.ros.environment import ensure_localhost_discovery
from liepc_guidance.ros.mission_cli import MissionClient
from liepc_guidance.share import config_dir
from sim_node.plant_args import add_plant_arguments, plant_from_args

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_INTERRUPTED = 0, 1, 2, 130
STOP_TIMEOUTS = (10.0, 5.0, 5.0)
"""Seconds to wait after SIGINT, after SIGTERM, after SIGKILL."""


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    p = argparse.ArgumentParser(
        prog="liepc-bringup", description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog="""\
exit codes:
  0    the mission completed (or --duration reached with the mission loaded, no error)
  1    failure: rejected, a node died, start-up timeout, recording or report failed
  2    invalid arguments or mission file (nothing was started)
  130  interrupted (SIGINT/SIGTERM)

examples:
  liepc-bringup --mission config/missions/paper_mission.yaml --lockstep
  liepc-bringup --mission config/missions/paper_mission.yaml --lockstep --compose
  liepc-bringup --mission config/missions/loiter_circle.yaml --realtime-factor 5 \\
      --record runs/loiter/bag --report runs/loiter/report
  liepc-bringup --mission m.yaml --controller l1 --namespace uav1 --duration 120
""")
    p.add_argument("--mission", required=True, help="mission file (YAML/JSON)")
    p.add_argument("--lockstep", action="store_true",
                   help="plant advances only when the guidance answered (deterministic)")
    p.add_argument("--pin", action="store_true",
                   help="with --lockstep: the plant and the guidance on a CPU each (when "
                        "there are two; default: the scheduler places them)")
    p.add_argument("--compose", action="store_true",
                   help="the plant and the guidance node in one process (ros/composed.py: "
                        "messages between them intraprocess; same names, parameters and "
                        "topics); default: a process each")
    p.add_argument("--realtime-factor", type=float, default=None,
                   help="sim seconds per wall second (default 1; with --lockstep: as fast "
                        "as possible)")
    p.add_argument("--duration", type=float, default=None,
                   help="stop after this many simulated seconds")
    p.add_argument("--namespace", default="", help="vehicle namespace, e.g. uav1")
    p.add_argument("--record", metavar="BAGDIR", help="record a bag with the recorder")
    p.add_argument("--report", metavar="DIR", help="after the run: liepc-analyze BAGDIR")
    p.add_argument("--controller", choices=LAWS, default=None)
    p.add_argument("--model", choices=("planar", "3d"), default=None)
    p.add_argument("--guidance-params", help="guidance parameter file "
                                             "(default: config/guidance.yaml)")
    p.add_argument("--sim-params", help="plant parameter file (default: config/sim.yaml)")
    p.add_argument("--state-dir", metavar="DIR", default=None,
                   help="folder of the guidance node's resume file (default: a new temporary "
                        "folder per run, removed after it: every run is a new flight; a "
                        "folder of your own keeps the mission and progress across runs)")
    p.add_argument("--startup-timeout", type=float, default=30.0,
                   help="wall seconds for the nodes to come up (default 30)")
    p.add_argument("--wall-timeout", type=float, default=None,
                   help="give up after this many wall seconds (default: none)")
    add_plant_arguments(p)
    return p


class Child(EchoedProcess):
    """A node process in its own process group, its output echoed with a prefix."""

    def stop(self, steps=None, on_timeout=None) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the group; return the exit code."""
        steps = steps or tuple(zip((signal.SIGINT, signal.SIGTERM, signal.SIGKILL),
                                   STOP_TIMEOUTS, strict=True))
        return super().stop(steps, on_timeout or self._say_late)

    def _say_late(self, sig: int) -> None:
        print(f"[bringup] {self.name} did not stop after {signal.Signals(sig).name}",
              flush=True)


def ros_args(params_file: str | None, namespace: str, extra: list[str],
             sim_time: bool = True) -> list[str]:
    """--ros-args with a params file, use_sim_time, overrides and a namespace."""
    out = ["--ros-args"]
    if params_file:
        out += ["--params-file", params_file]
    out += ["-p", f"use_sim_time:={str(sim_time).lower()}"]
    for item in extra:
        out += ["-p", item]
    if namespace:
        out += ["-r", f"__ns:=/{namespace.strip('/')}"]
    return out


class Monitor(MissionClient):
    """In-process node: latched mission publisher, status and plant-clock subscriber."""

    def __init__(self, namespace: str, record: str | None = None) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from liepc_guidance.ros.qos import subscription_qos

        super().__init__(namespace, "liepc_bringup", signal_handlers=False)
        self.sim_time = 0.0
        self.sim_stopped = False
        self._record = record           # the recorder's hardware_id (its --output)
        self.recorder: dict[str, str] = {}  # the recorder's last diagnostics values
        self._sim_name = f"{self.node.get_namespace().rstrip('/')}/sim_node: counters"
        # Sim time comes from the plant's 1 Hz diagnostics, not /clock: a /clock
        # subscription here would cost every lockstep step a wake-up of this process.
        spec = interfaces.DIAGNOSTICS
        self.node.create_subscription(DiagnosticArray, spec.name, self._on_diagnostics,
                                      subscription_qos(spec))

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name == self._sim_name:
                values = {kv.key: kv.value for kv in status.values}
                self.sim_time = float(values.get("sim_time", self.sim_time))
                self.sim_stopped = values.get("stopped") == "True"
            elif status.name == "recorder" and status.hardware_id == self._record:
                self.recorder = {kv.key: kv.value for kv in status.values}

    def recorder_matched(self) -> bool:
        """The recorder has matched the writers of odom and cmd (its 1 Hz diagnostics).

        Seeing its subscriptions in the graph is not enough: a writer sends only to the
        readers it has matched, and on a loaded machine the recorder matched the guidance
        node's cmd writer up to seconds later, after the first commands.
        """
        ns = self.node.get_namespace()
        return all(int(self.recorder.get(f"matched {t.resolved(ns)}", 0)) > 0
                   for t in (interfaces.ODOM, interfaces.CMD))

    def spin(self, seconds: float) -> None:
        """Process callbacks for up to ``seconds``."""
        self.executor.spin_once(timeout_sec=seconds)

    def ready(self, recording: bool) -> bool:
        """Guidance and plant are up (and the recorder subscribed, if any)."""
        n = self.node
        guidance_up = any(s.state == "idle" or s.mission_id for s in self.statuses)
        odom = interfaces.ODOM.name
        plant_up = n.count_publishers(odom) > 0
        recorder_up = not recording or (n.count_subscribers(odom) >= 2
                                        and self.recorder_matched())
        # (the recorder is the second subscriber of odom, after the guidance node)
        return guidance_up and plant_up and recorder_up


WATCH_PERIOD = 0.25
"""Wall seconds of a watch-loop spin while the mission flies. A status or diagnostics message
ends the spin at once; the period only bounds the reaction to a node's exit or a stop
request. The monitor is a full node on the machine's CPUs: at 0.05 s its idle spins cost
~10 us per lockstep step of CPU next to the loop (liepc-bench --ros, issue 17)."""
RESUME_FILE = "guidance_node.json"
"""The guidance node's resume file in ``--state-dir``."""
COMPOSED = "composed"
"""The child of ``--compose``: sim_node and guidance_node in one process."""
LOCKSTEP_CLOCK_PERIOD = 0.1
"""Simulated seconds between /clock messages of a lockstep plant (bag receive times, timers)."""


def _sim_overrides(args: argparse.Namespace) -> list[str]:
    rtf = args.realtime_factor
    if rtf is None:
        rtf = 0.0 if args.lockstep else 1.0
    out = ["sim_clock:=true", f"lockstep:={str(args.lockstep).lower()}",
           f"realtime_factor:={float(rtf)}"]
    if args.duration is not None:
        out.append(f"max_sim_time:={float(args.duration)}")
    if args.lockstep:
        # Odometry stamps carry the exact time; /clock at every step would wake every
        # sim-time node (guidance, recorder) once more per step.
        out.append(f"clock_period:={LOCKSTEP_CLOCK_PERIOD}")
    if args.plant != "kinematic":
        out += [f"plant:={args.plant}", f"aircraft:={args.aircraft}",
                f"turbulence_severity:={args.turbulence}",
                f"turbulence_seed:={args.turbulence_seed}"]
    return out


def _guidance_overrides(args: argparse.Namespace) -> list[str]:
    # Lockstep keeps odometry reliable: a lost sample would stall the plant for a timeout.
    out = ["odom_qos:=reliable"] if args.lockstep else []
    if args.controller:
        out.append(f"controller:={args.controller}")
    if args.model:
        out.append(f"model:={args.model}")
    if args.plant != "kinematic":
        out.append(f"aircraft:={args.aircraft}")  # V, bounds and bank lag of the airframe
    if args.state_dir:
        out.append(f"resume_file:={os.path.join(args.state_dir, RESUME_FILE)}")
    return out


def _option_problem(args: argparse.Namespace) -> str | None:
    """What is wrong with the combination of the run options, or None."""
    if args.realtime_factor is not None and not args.realtime_factor >= 0:
        return "--realtime-factor must be >= 0"
    if args.realtime_factor == 0 and not args.lockstep:
        return "--realtime-factor 0 (as fast as possible) needs --lockstep"
    if args.pin and args.compose:
        return "--pin needs a process per node: not with --compose"
    if args.duration is not None and not args.duration > 0:
        return "--duration must be positive"
    if args.report and not args.record:
        return "--report needs --record BAGDIR (the report is made from the bag)"
    return None


def _validate(args: argparse.Namespace) -> str | None:
    problem = _option_problem(args)
    if problem:
        return problem
    try:
        plant_from_args(args)
    except ValueError as exc:
        return str(exc)
    for name in ("guidance_params", "sim_params"):
        path = getattr(args, name)
        if path and not os.path.isfile(path):
            return f"--{name.replace('_', '-')} {path}: no such file"
    try:
        with open(args.mission, "rb") as fh:
            parse_mission(fh.read())
    except OSError as exc:
        return f"cannot read mission file {args.mission}: {exc.strerror}"
    except MissionError as exc:
        return f"invalid mission {args.mission}: {exc}"
    return None


class Bringup:
    """One run: children, monitor, progress and shutdown."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.children: list[Child] = []
        self.stop_requested = False
        # progress of the watched mission (_watch): statuses read, last logged, wall start
        self._seen = 0
        self._last: tuple | None = None
        self._wall_start = 0.0
        self.record_failed = False

    def log(self, text: str) -> None:
        """Print a line prefixed with [bringup]."""
        print(f"[bringup] {text}", flush=True)

    def start_children(self) -> bool:
        """Start the nodes (and the recorder); False if none could start."""
        a, cfg = self.args, config_dir()
        py = [sys.executable, "-m"]
        sim_params = a.sim_params or str(cfg / "sim.yaml")
        guidance_params = a.guidance_params or str(cfg / "guidance.yaml")
        sim = ros_args(sim_params, a.namespace, _sim_overrides(a), sim_time=False)
        guidance = ros_args(guidance_params, a.namespace, _guidance_overrides(a))
        plan = ([(COMPOSED, py + ["liepc_guidance.ros.composed", "--node", "sim_node", *sim,
                                  "--node", "guidance_node", *guidance])] if a.compose else
                [("sim_node", py + ["sim_node.sim_node", *sim]),
                 ("guidance_node", py + ["liepc_guidance.ros.guidance_node", *guidance])])
        if a.record:
            if importlib.util.find_spec("liepc_guidance.ros.recorder") is None:
                self.log("error: --record needs liepc_guidance.ros.recorder, which is not "
                         "installed: flying without recording (the run will exit 1)")
                self.record_failed = True
            else:
                plan.append(("recorder", py + ["liepc_guidance.ros.recorder",
                                               "--output", a.record]
                             + ros_args(None, a.namespace, [])))
        pins = self._pins()
        for name, argv in plan:
            self.log(f"starting {name}: {' '.join(argv[2:])}"
                     + (f" (CPU {pins[name]})" if name in pins else ""))
            env = {CPU_AFFINITY_ENV: pins[name]} if name in pins else None
            self.children.append(Child(name, argv, env))
        return True

    def _pins(self) -> dict[str, str]:
        """--lockstep --pin: the CPU of the plant and of the guidance node (else none)."""
        cpus = lockstep_cpus() if self.args.lockstep and self.args.pin else None
        return {} if cpus is None else dict(zip(("sim_node", "guidance_node"), cpus,
                                                strict=True))

    def dead_child(self) -> Child | None:
        """A child that has exited, or None."""
        return next((c for c in self.children if not c.alive()), None)

    def stop_children(self) -> bool:
        """Stop all children, the recorder first; True if all exited 0.

        The recorder first, while the nodes still publish: stopped, it keeps taking until
        it has a message published after the stop on every live topic (recorder.drain), so
        what it fell behind on is received from the writers' histories or counted as lost.
        Stopped last, the writers would be gone and a tail it had not received yet would
        be lost without a trace.
        """
        ok = True
        for child in sorted(self.children, key=lambda c: c.name != "recorder"):
            code = child.stop()
            self.log(f"{child.name} exited with {code}")
            ok = ok and code == 0
        return ok

    def fly(self, monitor: Monitor) -> int:
        """Wait for the nodes, send the mission, watch it; return the exit code."""
        a = self.args
        deadline = time.monotonic() + a.startup_timeout
        while not monitor.ready(bool(a.record) and not self.record_failed):
            monitor.spin(0.1)
            dead = self.dead_child()
            if dead or self.stop_requested or time.monotonic() > deadline:
                why = (f"{dead.name} exited during start-up" if dead else "interrupted"
                       if self.stop_requested else "nodes did not come up in time")
                self.log(f"error: {why}")
                return EXIT_INTERRUPTED if self.stop_requested else EXIT_FAILED
        with open(a.mission, "rb") as fh:
            document = fh.read()
        from liepc_guidance.ros.conversions import mission_id
        mid = mission_id(document)
        monitor.pub.publish(monitor._string(data=document.decode("utf-8")))
        self.log(f"mission {mid} ({a.mission}) published")
        return self._watch(monitor, mid)

    def _watch(self, monitor: Monitor, mid: str) -> int:
        """Log the mission's progress until it ends or the run must stop; the exit code."""
        self._seen, self._last = 0, None
        self._wall_start = time.monotonic()
        while True:
            monitor.spin(WATCH_PERIOD)
            code = self._follow_status(monitor, mid)
            if code is None:
                code = self._stop_reason(monitor)
            if code is not None:
                return code

    def _follow_status(self, monitor: Monitor, mid: str) -> int | None:
        """Log new statuses of mission ``mid``; the exit code once it is rejected/completed."""
        for st in monitor.statuses[self._seen:]:
            if st.mission_id != mid:
                continue
            line = (st.state, st.leg, st.waypoint, st.event, st.reason)
            if line != self._last:
                self._last = line
                self.log(f"t~{monitor.sim_time:7.1f} s  {st.state:<15} leg {st.leg} "
                         f"waypoint {st.waypoint}  {st.event} {st.reason}".rstrip())
            if st.state == "rejected":
                self.log(f"error: mission rejected: {st.reason}")
                return EXIT_FAILED
            if st.state == "completed":
                self.log(f"mission completed after {time.monotonic() - self._wall_start:.1f} "
                         "s wall")
                return EXIT_OK
        self._seen = len(monitor.statuses)
        return None

    def _stop_reason(self, monitor: Monitor) -> int | None:
        """The exit code if the run must end now (duration, dead child, signal, timeout)."""
        a, last = self.args, self._last
        if a.duration is not None and monitor.sim_stopped:
            self.log(f"duration {a.duration} s (sim) elapsed; mission state "
                     f"{last[0] if last else 'unknown'}")
            return EXIT_OK if last else EXIT_FAILED
        dead = self.dead_child()
        if dead:
            self.log(f"error: {dead.name} exited unexpectedly")
            return EXIT_FAILED
        if self.stop_requested:
            self.log("interrupted")
            return EXIT_INTERRUPTED
        if (a.wall_timeout is not None
                and time.monotonic() - self._wall_start > a.wall_timeout):
            self.log(f"error: no completion within {a.wall_timeout} s wall")
            return EXIT_FAILED
        return None

    def report(self) -> bool:
        """Run liepc-analyze on the bag; True on success."""
        a = self.args
        if importlib.util.find_spec("liepc_guidance.bags.analysis") is None:
            self.log("error: --report needs liepc_guidance.bags.analysis, which is not installed")
            return False
        self.log(f"analysing {a.record} -> {a.report}")
        code = subprocess.call([sys.executable, "-m", "liepc_guidance.bags.analysis", a.record,
                                "--out", a.report])
        if code != 0:
            self.log(f"error: liepc-analyze exited with {code}")
            return False
        self.log(f"report: {os.path.abspath(a.report)}")
        return True


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-bringup``."""
    args = build_parser().parse_args(argv)
    problem = _validate(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return EXIT_INVALID
    ensure_localhost_discovery()
    # A new flight from the plant's initial state: the guidance node must not resume the
    # mission and progress an earlier run left in its default state file (the second run
    # of the same mission was "already completed" at t = 0).
    scratch = None
    if args.state_dir is None:
        scratch = tempfile.TemporaryDirectory(prefix="liepc_bringup_state_")
        args.state_dir = scratch.name
    run = Bringup(args)

    def request_stop(*_):
        run.stop_requested = True

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    run.log(f"plan: mission {args.mission}; {'lockstep' if args.lockstep else 'free-running'}"
            f"; namespace '{args.namespace or '/'}'; record {args.record or 'no'}; "
            f"report {args.report or 'no'}; domain {os.environ.get('ROS_DOMAIN_ID', '0')}")
    monitor = None
    code = EXIT_FAILED
    try:
        monitor = Monitor(args.namespace, args.record)
        code = run.fly(monitor) if run.start_children() else EXIT_FAILED
    finally:
        children_ok = run.stop_children()
        if monitor is not None:
            monitor.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if code == EXIT_OK and not children_ok:
        code = EXIT_FAILED
    if code == EXIT_OK and run.record_failed:
        code = EXIT_FAILED
    if code == EXIT_OK and args.report and not run.report():
        code = EXIT_FAILED
    if scratch is not None:
        scratch.cleanup()
    run.log(f"exit {code}")
    return code


if __name__ == "__main__":
    sys.exit(main())

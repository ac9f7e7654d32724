"""liepc-mission: send missions to a guidance node, import ground-station plans, read status.

    liepc-mission send FILE              # YAML/JSON mission, QGC .plan, or QGC WPL 110
    liepc-mission waypoints X,Y,Z [X,Y,Z ...]
    liepc-mission loiter --center X Y --radius R [--altitude Z] [--turns N | --duration S]
    liepc-mission export [FILE] -o OUT.plan
    liepc-mission status

The document is validated locally with the core parser (schema only: the node checks the
turn radius, the geofence and its limits), published on ``mission`` (reliable,
transient_local) and the command waits for the guidance node's answer with the same
mission id on ``mission/status``. The guidance node republishes the accepted document on
``mission/active``, so the mission survives this command exiting.

QGroundControl ``.plan`` files and Mission Planner ``QGC WPL 110`` files are converted
(core/planfiles.py): waypoints and loiters are flown, DO_JUMPs unrolled, the home position
is the origin (unless ``--origin``); items a guidance node does not fly (takeoff, landing,
camera, ...) are listed as warnings, or rejected with ``--strict``; a plan the airframe
(``--params``, default config/guidance.yaml) cannot fly is rejected with the reason.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import yaml

from liepc_guidance.core.geodetic import GeodeticError, Origin
from liepc_guidance.core.mission import MissionError, parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.planfiles import PlanError, export_plan, import_plan, is_plan_file
from liepc_guidance.ros.environment import ensure_localhost_discovery
from liepc_guidance.share import config_dir

EXIT_ACCEPTED, EXIT_REJECTED, EXIT_INVALID, EXIT_NO_ANSWER = 0, 1, 2, 3
EPILOG = """exit codes:
  0  accepted (status: a status was read; export: the file was written)
  1  rejected by the guidance node (the reason is printed)
  2  invalid input (bad file, plan the airframe cannot fly, --strict and items not flown)
  3  no answer within --timeout (is guidance_node running in this namespace and domain?)

examples:
  liepc-mission send config/missions/paper_mission.yaml
  liepc-mission send survey.plan --strict            # QGroundControl plan
  liepc-mission send circuit.waypoints --origin 47.3977 8.5456 488   # Mission Planner
  liepc-mission waypoints 1000,0,100 1000,1000,200 --acceptance-radius 60
  liepc-mission loiter --center 0 0 --radius 1000 --altitude 300 --turns 2
  liepc-mission loiter --center 0 0 --radius 1000        # at the altitude odom reports
  liepc-mission export mission.yaml --origin 47.3977 8.5456 488 -o mission.plan
  liepc-mission export -o active.plan                     # the node's mission/active
  liepc-mission --namespace uav1 status
"""


def _point(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (3 numbers)")
    return values


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--namespace", default="", help="vehicle namespace, e.g. uav1")
    common.add_argument("--timeout", type=float, default=10.0,
                        help="seconds to wait for the guidance node (default 10)")
    geo = argparse.ArgumentParser(add_help=False)
    geo.add_argument("--origin", nargs=3, type=float, metavar=("LAT", "LON", "ALT"),
                     help="map origin: deg, deg, m AMSL (default: the plan's home)")
    geo.add_argument("--params", default=None,
                     help="guidance parameter file giving the airframe (speed, bank_max_deg, "
                          "gamma_max_deg); default config/guidance.yaml")
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(prog="liepc-mission", description=__doc__.split("\n")[0],
                                     epilog=EPILOG, formatter_class=formatter)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, text: str, *parents) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, epilog=EPILOG,
                              formatter_class=formatter, parents=[common, *parents])

    send = add("send", "send a mission file: YAML/JSON, QGC .plan or QGC WPL 110", geo)
    send.add_argument("file")
    send.add_argument("--strict", action="store_true",
                      help="plans: reject items that are not flown instead of skipping them")
    wp = add("waypoints", "send a waypoint mission (ENU metres)")
    wp.add_argument("points", nargs="+", type=_point, metavar="X,Y,Z")
    wp.add_argument("--acceptance-radius", type=float, default=None, help="m")
    wp.add_argument("--switching", choices=("variable_range", "acceptance"), default=None)
    wp.add_argument("--name", default="waypoints")
    lo = add("loiter", "send a loiter mission (ENU metres)")
    lo.add_argument("--pattern", choices=("circle", "racetrack", "figure8"), default="circle")
    lo.add_argument("--center", nargs=2, type=float, required=True, metavar=("X", "Y"))
    lo.add_argument("--radius", type=float, required=True, help="m")
    lo.add_argument("--length", type=float, default=0.0, help="m (racetrack/figure8)")
    lo.add_argument("--heading-deg", type=float, default=0.0)
    lo.add_argument("--altitude", type=float, default=None,
                    help="m (ENU z); omitted: the current altitude read from odom")
    lo.add_argument("--direction", choices=("cw", "ccw"), default="ccw")
    span = lo.add_mutually_exclusive_group()
    span.add_argument("--turns", type=float)
    span.add_argument("--duration", type=float, help="s")
    lo.add_argument("--name", default="loiter")
    ex = add("export", "write a mission as a QGC .plan (a file, or the node's mission/active)",
             geo)
    ex.add_argument("file", nargs="?", help="mission YAML/JSON (omitted: mission/active)")
    ex.add_argument("-o", "--output", required=True, help="the .plan file to write")
    add("status", "print the latest mission status")
    return parser


def airframe(params_file: str | None) -> ModelParams:
    """The airframe of a guidance parameter file (its ``/**`` or first node section)."""
    path = Path(params_file) if params_file else config_dir() / "guidance.yaml"
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        section = doc.get("/**") or next(iter(doc.values()))
        values = section["ros__parameters"]
        return ModelParams(speed=float(values.get("speed", 150.0)),
                           bank_max=math.radians(float(values.get("bank_max_deg", 80.0))),
                           gamma_max=math.radians(float(values.get("gamma_max_deg", 5.0))))
    except (OSError, yaml.YAMLError, AttributeError, KeyError, StopIteration, TypeError,
            ValueError) as exc:
        raise MissionError(f"--params {path}: not a guidance parameter file ({exc})") from None


def _origin(args: argparse.Namespace) -> Origin | None:
    if getattr(args, "origin", None) is None:
        return None
    try:
        return Origin(*args.origin)
    except GeodeticError as exc:
        raise MissionError(f"--origin: {exc}") from None


def plan_document(text: str, args: argparse.Namespace) -> bytes:
    """A QGC plan / WPL file converted to a mission document; warnings on stderr."""
    try:
        result = import_plan(text, airframe(args.params), origin=_origin(args),
                             strict=args.strict, name=Path(args.file).stem)
    except PlanError as exc:
        raise MissionError(str(exc)) from None
    if result.skipped:
        print(f"warning: {len(result.skipped)} item(s) not flown:", file=sys.stderr)
        for line in result.skipped:
            print(f"  {line}", file=sys.stderr)
    for line in result.notes:
        print(f"note: {line}", file=sys.stderr)
    o = result.origin
    print(f"plan: {len(result.document['legs'])} legs about the origin {o.lat:.7f}, "
          f"{o.lon:.7f}, {o.alt:.2f} m")
    return yaml.safe_dump(result.document, sort_keys=False).encode("utf-8")


def document_from_args(args: argparse.Namespace) -> bytes:
    """The exact bytes to publish for ``send``/``waypoints``/``loiter``."""
    if args.command == "send":
        try:
            with open(args.file, "rb") as fh:
                data = fh.read()
        except OSError as exc:
            raise MissionError(f"cannot read {args.file}: {exc.strerror}") from None
        text = data.decode("utf-8", errors="replace")
        if is_plan_file(text) or Path(args.file).suffix.lower() in (".plan", ".waypoints"):
            return plan_document(text, args)
        return data
    if args.command == "waypoints":
        leg = {"type": "waypoints", "waypoints": args.points}
        if args.acceptance_radius is not None:
            leg["acceptance_radius"] = args.acceptance_radius
        if args.switching:
            leg["switching"] = args.switching
    else:
        leg = {"type": "loiter", "pattern": args.pattern, "center": list(args.center),
               "radius": args.radius, "length": args.length, "heading_deg": args.heading_deg,
               "altitude": args.altitude, "direction": args.direction}
        if args.turns is not None:
            leg["turns"] = args.turns
        if args.duration is not None:
            leg["duration"] = args.duration
    doc = {"name": args.name, "legs": [leg]}
    return yaml.safe_dump(doc, sort_keys=False).encode("utf-8")


def format_status(status) -> str:
    """One line describing a MissionStatus."""
    text = (f"mission {status.mission_id or '-'} ({status.name or 'unnamed'}): {status.state}; "
            f"leg {status.leg}, waypoint {status.waypoint}, legs completed "
            f"{status.legs_completed}")
    if status.reason:
        text += f"; reason: {status.reason}"
    if status.event:
        text += f"; event: {status.event}"
    return text


class MissionClient:
    """A small rclpy node: latched mission publisher and ``mission/status`` subscriber.

    Used by this CLI and, with ``signal_handlers=False`` (it handles signals itself),
    by ``liepc-bringup``.
    """

    def __init__(self, namespace: str, node_name: str = "liepc_mission",
                 signal_handlers: bool = True) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from liepc_guidance import interfaces as t
        from liepc_guidance.ros.conversions import status_from_msg
        from liepc_guidance.ros.qos import SENSOR_QOS, publisher_qos, subscription_qos

        self._status_from_msg, self._string = status_from_msg, String
        options = SignalHandlerOptions.ALL if signal_handlers else SignalHandlerOptions.NO
        rclpy.init(args=[], signal_handler_options=options)
        self.node = rclpy.create_node(node_name, namespace=(namespace or "").strip("/"))
        self.statuses: list = []
        self.node.create_subscription(DiagnosticStatus, t.MISSION_STATUS.name, self._on_status,
                                      subscription_qos(t.MISSION_STATUS))
        self.pub = self.node.create_publisher(String, t.MISSION.name, publisher_qos(t.MISSION))
        self.active: bytes | None = None      # latest mission/active document
        self.altitude: float | None = None    # latest odom z, m
        self.node.create_subscription(String, t.MISSION_ACTIVE.name, self._on_active,
                                      subscription_qos(t.MISSION_ACTIVE))
        self._odom_sub = None
        self._odom_qos = SENSOR_QOS
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def _on_active(self, msg) -> None:
        self.active = msg.data.encode("utf-8")

    def watch_altitude(self) -> None:
        """Subscribe ``odom`` (best effort: matches any publisher) for :attr:`altitude`."""
        from nav_msgs.msg import Odometry

        def on_odom(msg) -> None:
            self.altitude = float(msg.pose.pose.position.z)

        self._odom_sub = self.node.create_subscription(Odometry, "odom", on_odom,
                                                       self._odom_qos)

    def _on_status(self, msg) -> None:
        if msg.name == "mission":
            self.statuses.append(self._status_from_msg(msg))

    def spin_until(self, predicate, timeout: float) -> bool:
        """Spin until ``predicate()`` is true or ``timeout`` s pass; return its value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def publish(self, document: bytes) -> None:
        """Publish a mission document (UTF-8) on the latched ``mission`` topic."""
        self.pub.publish(self._string(data=document.decode("utf-8")))

    def close(self) -> None:
        """Destroy the node and shut rclpy down."""
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown()


def _send(client: MissionClient, document: bytes, timeout: float) -> int:
    from liepc_guidance.ros.conversions import mission_id

    mid = mission_id(document)
    answers = ("accepted", "active", "completed", "rejected", "stale_odometry", "outside_fence")

    def answer():
        return next((s for s in reversed(client.statuses)
                     if s.mission_id == mid and s.state in answers), None)

    client.publish(document)
    print(f"mission {mid} published; waiting for the guidance node (up to {timeout:g} s)")
    if not client.spin_until(lambda: answer() is not None, timeout):
        print(f"error: no answer for mission {mid} within {timeout:g} s "
              "(is guidance_node running in this namespace and domain?)", file=sys.stderr)
        return EXIT_NO_ANSWER
    status = answer()
    if status.state == "rejected":
        print(f"rejected: {status.reason}", file=sys.stderr)
        return EXIT_REJECTED
    # Give DDS a moment to deliver the latched sample to other late subscribers.
    client.spin_until(lambda: False, 0.2)
    print(f"accepted: {format_status(status)}")
    return EXIT_ACCEPTED


def _status(client: MissionClient, timeout: float) -> int:
    if not client.spin_until(lambda: bool(client.statuses), timeout):
        print(f"error: no mission status within {timeout:g} s", file=sys.stderr)
        return EXIT_NO_ANSWER
    client.spin_until(lambda: False, 0.3)  # let the rest of the latched history arrive
    print(format_status(client.statuses[-1]))
    return EXIT_ACCEPTED


def export_document(document: bytes, args: argparse.Namespace) -> int:
    """Write ``document`` (a mission) as a QGC plan to ``args.output``."""
    try:
        mission = parse_mission(document, origin=_origin(args))
        origin = mission.origin
        if origin is None:
            raise MissionError("the mission has no origin: give --origin LAT LON ALT")
        plan = export_plan(mission, origin, airframe(args.params).speed)
    except (MissionError, PlanError) as exc:
        print(f"error: cannot export: {exc}", file=sys.stderr)
        return EXIT_INVALID
    try:
        Path(args.output).write_text(json.dumps(plan, indent=4) + "\n", encoding="utf-8")
    except OSError as exc:
        print(f"error: cannot write {args.output}: {exc.strerror}", file=sys.stderr)
        return EXIT_INVALID
    print(f"wrote {args.output}: {len(plan['mission']['items'])} items")
    return EXIT_ACCEPTED


def _read_file_document(args: argparse.Namespace) -> bytes | int:
    """The document to send or export from a file/arguments, or an exit code."""
    try:
        document = document_from_args(args)
        parse_mission(document)  # schema check; the node checks radius/fence/limits
    except MissionError as exc:
        print(f"error: invalid mission: {exc}", file=sys.stderr)
        return EXIT_INVALID
    return document


def _with_node(args: argparse.Namespace) -> int:
    """The commands that talk to the guidance node."""
    ensure_localhost_discovery()
    from rclpy.executors import ExternalShutdownException

    client = MissionClient(args.namespace)
    try:
        if args.command == "status":
            return _status(client, args.timeout)
        if args.command == "export":
            if not client.spin_until(lambda: client.active is not None, args.timeout):
                print(f"error: no mission/active within {args.timeout:g} s", file=sys.stderr)
                return EXIT_NO_ANSWER
            return export_document(client.active, args)
        if args.command == "loiter" and args.altitude is None:
            client.watch_altitude()
            if not client.spin_until(lambda: client.altitude is not None, args.timeout):
                print(f"error: --altitude not given and no odom within {args.timeout:g} s",
                      file=sys.stderr)
                return EXIT_INVALID
            args.altitude = client.altitude
            print(f"loiter altitude {args.altitude:.1f} m (from odom)")
        document = _read_file_document(args)
        if isinstance(document, int):
            return document
        return _send(client, document, args.timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        client.close()


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-mission``; exit codes in :data:`EPILOG`."""
    args = build_parser().parse_args(argv)
    if not args.timeout > 0:
        print("error: --timeout must be positive", file=sys.stderr)
        return EXIT_INVALID
    if args.command == "export" and args.file:
        try:
            with open(args.file, "rb") as fh:
                return export_document(fh.read(), args)
        except OSError as exc:
            print(f"error: cannot read {args.file}: {exc.strerror}", file=sys.stderr)
            return EXIT_INVALID
    if args.command in ("send", "waypoints") or (args.command == "loiter"
                                                 and args.altitude is not None):
        document = _read_file_document(args)  # invalid input fails before any DDS
        if isinstance(document, int):
            return document
    return _with_node(args)


if __name__ == "__main__":
    sys.exit(main())

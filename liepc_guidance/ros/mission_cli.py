"""liepc-mission: send missions to a guidance node and read its status.

    liepc-mission send FILE
    liepc-mission waypoints X,Y,Z [X,Y,Z ...]
    liepc-mission loiter --pattern circle --center X Y --radius R [--turns N | --duration S]
    liepc-mission status

The document is validated locally with the core parser (schema only: the node checks the
turn radius, the geofence and its limits), published on ``mission`` (reliable,
transient_local) and the command waits for the guidance node's answer with the same
mission id on ``mission/status``. Exit codes: 0 accepted (``status``: a status was
read), 1 rejected (the reason is printed), 2 invalid input, 3 no answer within
``--timeout``. The guidance node republishes the accepted document on ``mission/active``,
so the mission survives this command exiting.
"""

from __future__ import annotations

import argparse
import sys
import time

import yaml

from liepc_guidance.core.mission import MissionError, parse_mission
from liepc_guidance.ros.environment import ensure_localhost_discovery

EXIT_ACCEPTED, EXIT_REJECTED, EXIT_INVALID, EXIT_NO_ANSWER = 0, 1, 2, 3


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
    parser = argparse.ArgumentParser(prog="liepc-mission", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name: str, text: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, parents=[common])

    send = add("send", "send a YAML/JSON mission file")
    send.add_argument("file")
    wp = add("waypoints", "send a waypoint mission")
    wp.add_argument("points", nargs="+", type=_point, metavar="X,Y,Z")
    wp.add_argument("--acceptance-radius", type=float, default=None, help="m")
    wp.add_argument("--switching", choices=("variable_range", "acceptance"), default=None)
    wp.add_argument("--name", default="waypoints")
    lo = add("loiter", "send a loiter mission")
    lo.add_argument("--pattern", choices=("circle", "racetrack", "figure8"), default="circle")
    lo.add_argument("--center", nargs=2, type=float, required=True, metavar=("X", "Y"))
    lo.add_argument("--radius", type=float, required=True, help="m")
    lo.add_argument("--length", type=float, default=0.0, help="m (racetrack/figure8)")
    lo.add_argument("--heading-deg", type=float, default=0.0)
    lo.add_argument("--altitude", type=float, default=0.0, help="m")
    lo.add_argument("--direction", choices=("cw", "ccw"), default="ccw")
    span = lo.add_mutually_exclusive_group()
    span.add_argument("--turns", type=float)
    span.add_argument("--duration", type=float, help="s")
    lo.add_argument("--name", default="loiter")
    add("status", "print the latest mission status")
    return parser


def document_from_args(args: argparse.Namespace) -> bytes:
    """The exact bytes to publish for ``send``/``waypoints``/``loiter``."""
    if args.command == "send":
        try:
            with open(args.file, "rb") as fh:
                return fh.read()
        except OSError as exc:
            raise MissionError(f"cannot read {args.file}: {exc.strerror}") from None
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

        from liepc_guidance.ros.conversions import status_from_msg
        from liepc_guidance.ros.qos import LATCHED_QOS, STATUS_QOS

        self._status_from_msg, self._string = status_from_msg, String
        options = SignalHandlerOptions.ALL if signal_handlers else SignalHandlerOptions.NO
        rclpy.init(args=[], signal_handler_options=options)
        self.node = rclpy.create_node(node_name, namespace=(namespace or "").strip("/"))
        self.statuses: list = []
        self.node.create_subscription(DiagnosticStatus, "mission/status", self._on_status,
                                      STATUS_QOS)
        self.pub = self.node.create_publisher(String, "mission", LATCHED_QOS)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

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


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-mission``."""
    args = build_parser().parse_args(argv)
    if not args.timeout > 0:
        print("error: --timeout must be positive", file=sys.stderr)
        return EXIT_INVALID
    document = b""
    if args.command != "status":
        try:
            document = document_from_args(args)
            parse_mission(document)  # schema check; the node checks radius/fence/limits
        except MissionError as exc:
            print(f"error: invalid mission: {exc}", file=sys.stderr)
            return EXIT_INVALID
    ensure_localhost_discovery()
    from rclpy.executors import ExternalShutdownException

    client = MissionClient(args.namespace)
    try:
        if args.command == "status":
            return _status(client, args.timeout)
        return _send(client, document, args.timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        client.close()


if __name__ == "__main__":
    sys.exit(main())

"""guidance_node: the core's mission supervisor as a ROS 2 node (docs/NODES.md).

Subscribes ``odom`` (raw CDR, decoded by :mod:`liepc_guidance.cdr` straight into the
core's state: no message objects on the control path); ``mission`` and ``mission/path``
are taken by its parse worker process (:mod:`liepc_guidance.ros.mission_intake`, raw, so
non-UTF-8 documents are rejected, not crashed on, and a huge sample never enters this
process; until that intake is up the node takes them itself, raw and size-checked only:
:mod:`liepc_guidance.ros.early_intake`); publishes ``cmd`` (encoded
directly), ``guidance/reference`` and ``guidance/error`` (only while someone listens),
``mission/status``, ``mission/active`` and ``/diagnostics`` (1 Hz, only while someone
listens).

Every decision (which mission, which command, which status) is made by
:class:`liepc_guidance.core.supervisor.MissionSupervisor`; this node decodes messages,
calls it, and publishes what it returns. ``mission`` and ``mission/path`` are received,
size-checked before anything is decoded, and parsed in a separate worker process
(:mod:`liepc_guidance.ros.parse_worker`, latest wins, depth 1), as is the start of
a mission whose first leg builds a route (the aircraft holds meanwhile): the executor never
waits on input handling (issue 16). The accepted mission and its progress are kept in the
resume file (``resume_file: auto`` by default) so a restarted node resumes without the
sender.

Command policy: before any mission nothing is published on ``cmd``; while a mission runs,
one command per control step answering the odometry it was computed from; after the
mission the core's hold command (wings level, gamma rate toward level flight); with stale
odometry the safe command (the same hold, published from a wall-clock timer); outside the
geofence a return loiter about home.
"""

from __future__ import annotations

import logging
import os
import queue
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from liepc_guidance import interfaces
from liepc_guidance.core.mission import MissionError
from liepc_guidance.core.route import RouteRequest
from liepc_guidance.core.supervisor import MissionSupervisor
from liepc_guidance.core.supervisor_io import (
    HISTORY_WINDOW,
    Outputs,
    SupervisorSettings,
)
from liepc_guidance.ros import params as node_params
from liepc_guidance.ros.control_path import ControlPath
from liepc_guidance.ros.conversions import status_from_msg, status_to_msg
from liepc_guidance.ros.early_intake import EarlyIntake
from liepc_guidance.ros.mission_intake import (
    IntakeMatched,
    IntakeRejected,
    IntakeResult,
    IntakeSettings,
    IntakeSpec,
    IntakeUp,
)
from liepc_guidance.ros.parse_jobs import ParseJob, ParseResult, RouteResult
from liepc_guidance.ros.parse_worker import ParseWorker
from liepc_guidance.ros.qos import ODOM_QOS, publisher_qos, subscription_qos
from liepc_guidance.ros.qos_watch import QosWatch
from liepc_guidance.ros.runtime import NO_PUBLISHER_EVENTS, part_options, run_node
from liepc_guidance.ros.visualization import MissionVisualizer


class GuidanceNode(Node):
    """ROS adapter of :class:`~liepc_guidance.core.supervisor.MissionSupervisor`."""

    def __init__(self, **kwargs) -> None:
        # No type-description service: one entity less in the wait set of every spin.
        super().__init__("guidance_node", parameter_overrides=[
            Parameter("start_type_description_service", value=False)], **kwargs)
        self._options = kwargs   # its control path's arguments are the same (part_options)
        self._throttled: dict[str, float] = {}
        values = node_params.declare(self)
        if values["resume_file"] == "auto":
            values["resume_file"] = self._state_file()
        # The resume file is written on this node's thread, off the lock (_publish_handed).
        self.sup = MissionSupervisor(node_params.settings_from(values), log=self._log,
                                     route_builder=self._build_elsewhere, deferred_writes=True)
        self._sim_clock = bool(self.get_parameter("use_sim_time").value)
        # The supervisor is called from this node's thread and the control path's: one
        # call at a time (control_path.py says why that never waits long).
        self.lock = threading.Lock()
        self._handed: queue.SimpleQueue = queue.SimpleQueue()   # control path -> here
        self._parsed: queue.SimpleQueue = queue.SimpleQueue()
        self._jobs: dict[int, tuple[str, SupervisorSettings]] = {}
        self._seq = 0
        self._visuals: tuple[str, tuple[bytes, bytes] | None] = ("", None)
        self._make_interfaces()
        self._handed_gc = self.create_guard_condition(self._publish_handed)
        self._parsed_gc = self.create_guard_condition(self._on_parsed)
        self._intake_version = 0
        # Until the worker's intake is up, the node takes the mission topics itself.
        self._early = EarlyIntake(self, lambda: self.settings, self._submit_early,
                                  lambda m: self._guarded("rejecting a received mission",
                                                          self.sup.reject, m.mid, m.reason))
        self._early_seqs: dict[int, int] = {}   # node job -> the source stamp of its sample
        self._parser = ParseWorker(self._from_worker, intake=self._intake_spec())
        self._parser.start()   # now, at low priority: the first mission must not wait for it
        out = self.sup.start()   # no other thread runs yet
        if out.command is not None:
            self.control.publish_command(out.command)
        self._handed.put(out)
        self._publish_handed()
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def _state_file(self) -> str:
        """The automatic resume file (its folder created), or '' if it cannot be."""
        path = node_params.state_file(self.get_fully_qualified_name())
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
        except OSError as exc:
            self.get_logger().warning(f"no resume file ({path}: {exc}): progress not kept")
            return ""
        self.get_logger().info(f"resume file {path}")
        return path

    @property
    def settings(self) -> SupervisorSettings:
        """The settings in force."""
        return self.sup.settings

    @property
    def counters(self) -> dict[str, int]:
        """The diagnostics counters."""
        return self.sup.counters

    # -- set-up -------------------------------------------------------------------------------
    def _make_interfaces(self) -> None:
        # Each publisher/subscription's default QoS-event handlers are two more entries in
        # the executor's wait set, rebuilt on every spin: none here; an incompatible
        # odom/mission publisher is reported by the 1 Hz graph poll instead.
        pub = NO_PUBLISHER_EVENTS
        sub = {"event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
        t = interfaces
        self._status_pub = self._publisher(DiagnosticStatus, t.MISSION_STATUS, pub)
        self._active_pub = self._publisher(String, t.MISSION_ACTIVE, pub)
        self._diag_pub = self._publisher(DiagnosticArray, t.DIAGNOSTICS, pub)
        odom_qos = ODOM_QOS[self.settings.odom_qos]
        self._viz = MissionVisualizer(self, self.settings.odom_frame)
        # odom -> cmd in a node and thread of its own (control_path.py). On sim time its
        # thread also takes /clock for this node's clock (the gate reads it every step): no
        # /clock wake-up of this thread every 0.1 s simulated in lockstep.
        on_clock = None
        if self._sim_clock:
            source = self._time_source   # rclpy keeps it private; no public way to move it
            source.detach_node()         # its /clock subscription goes; the clock stays ROS
            on_clock = source.clock_callback
        self.control = ControlPath(
            self.get_name(), self.sup, self.lock,
            clock=self.get_clock() if self._sim_clock else None,
            on_position=self._viz.on_position, hand_off=self._hand_off, log=self._log,
            on_clock=on_clock, **part_options(self, self._options))
        # mission and mission/path: subscribed by the parse worker (_intake_spec).
        self._qos_watch = QosWatch(self, [(t.ODOM.name, odom_qos),
                                          (t.MISSION.name, subscription_qos(t.MISSION))])
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._history_sub = None
        if self.settings.resume_from_status:   # only when the user named that source
            self._history_sub = self.create_subscription(
                DiagnosticStatus, t.MISSION_STATUS.name, self._on_status_history,
                subscription_qos(t.MISSION_STATUS), **sub)
            self._history_timer = self.create_timer(HISTORY_WINDOW, self._end_history,
                                                    clock=steady)
        self.create_timer(1.0 / self.settings.safe_rate, self._on_stale_timer, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if self.settings.control_mode == "timer":
            self.create_timer(1.0 / self.settings.control_rate, self._on_control_timer)

    def _publisher(self, kind, spec: interfaces.TopicSpec, options: dict):
        return self.create_publisher(kind, spec.name, publisher_qos(spec), **options)

    def _log(self, level: int, text: str, throttle: float = 0.0, key: str = "") -> None:
        """The supervisor's log, throttled per ``key`` (rclpy throttles per call site)."""
        if throttle > 0.0:
            now = time.monotonic()
            if now < self._throttled.get(key, -1e18) + throttle:
                return
            self._throttled[key] = now
        # One call per severity: rclpy refuses two severities from one call site.
        logger = self.get_logger()
        if level >= logging.ERROR:
            logger.error(text)
        elif level >= logging.WARNING:
            logger.warning(text)
        elif level >= logging.INFO:
            logger.info(text)
        else:
            logger.debug(text)

    # -- publishing ---------------------------------------------------------------------------
    def _hand_off(self, out: Outputs) -> None:
        """On the control path's thread: statuses and the active mission, for this thread."""
        self._handed.put(out)
        self._handed_gc.trigger()

    def _publish_handed(self) -> None:
        """Persist, then publish the outputs other than commands, in the order they were made."""
        while True:
            try:
                out = self._handed.get_nowait()
            except queue.Empty:
                return
            # The resume file, off the supervisor's lock (the control path never waits for
            # it) and before the statuses: a published progress survives a crash right after.
            self.sup.write(out.saves)
            if out.active is not None:
                self._active_pub.publish(String(data=out.active.decode("utf-8")))
                mission = self.sup.mission
                if mission is not None:
                    mid, visuals = self._visuals
                    self._viz.on_mission(mission, self.settings.config.params.min_turn_radius,
                                         self.settings.config.switch,
                                         visuals if mid == self.sup.status.mission_id else None)
            for status in out.statuses:
                self._status_pub.publish(status_to_msg(status))

    def _publish_diagnostics(self) -> None:
        self._qos_watch.check()
        if self._diag_pub.get_subscription_count() == 0:
            return  # nobody listens: the counters are not lost, the next listener sees them
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        with self.lock:
            status, counters, stale = self.sup.status, dict(self.counters), self.sup.stale
        publishers = self.count_publishers(self.resolve_topic_name("odom"))
        values = [KeyValue(key=k, value=str(v)) for k, v in counters.items()]
        values.append(KeyValue(key="odom_publishers", value=str(publishers)))
        values.append(KeyValue(key="missions_taken_early", value=str(self._early.taken)))
        warn = stale or publishers > 1   # a second odom publisher: a takeover try?
        msg.status = [DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}: counters",
            message=status.state if publishers <= 1 else
            f"{status.state}; {publishers} publishers on odom",
            hardware_id=status.mission_id, values=values)]
        self._diag_pub.publish(msg)

    # -- callbacks (a callback must never take the node down: errors are logged) -------------
    def _guarded(self, what: str, call, *args) -> None:
        """``call(*args)`` on the supervisor (under the lock), then publish what it returns."""
        try:
            with self.lock:
                out = call(*args)
                if out is not None and out.command is not None:
                    self.control.publish_command(out.command)   # in order with the control path
                if out is not None:   # in call order with the control path's (the resume file)
                    self._handed.put(out)
            if out is not None:
                self._publish_handed()
        except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
            self._log(logging.ERROR, f"{what} failed: {exc!r}", 2.0, what)

    def _on_control_timer(self) -> None:
        self._guarded("control timer", lambda: self.sup.on_control_tick(time.monotonic()))

    def _on_stale_timer(self) -> None:
        self._guarded("stale timer", lambda: self.sup.on_wall_tick(time.monotonic()))

    def _on_status_history(self, msg: DiagnosticStatus) -> None:
        """Latched statuses (from an earlier run) tell where a mission had got to."""
        if self._history_sub is not None and msg.name == "mission":
            self._guarded("status history callback", self.sup.on_status, status_from_msg(msg))

    def _end_history(self) -> None:
        with self.lock:
            self.sup.end_history()
        self.destroy_timer(self._history_timer)
        if self._history_sub is not None:
            self.destroy_subscription(self._history_sub)
            self._history_sub = None

    # -- missions -----------------------------------------------------------------------------
    def _intake_spec(self) -> IntakeSpec:
        """Where the worker's intake subscribes: this node's resolved topics (remaps)."""
        t = interfaces
        return IntakeSpec(f"{self.get_name()}_intake", self.get_namespace(),
                          self.resolve_topic_name(t.MISSION.name),
                          self.resolve_topic_name(t.MISSION_PATH.name),
                          IntakeSettings(self._intake_version, self.settings))

    def _submit(self, kind: str, payload: bytes, source: str) -> None:
        """Hand to the worker process; :meth:`_on_parsed` applies the result."""
        self._seq += 1
        settings = self.settings
        self._jobs[self._seq] = (source, settings)
        superseded = self._parser.submit(ParseJob(self._seq, kind, payload, settings, source))
        if superseded is not None:
            self._jobs.pop(superseded.seq, None)
            self._early_seqs.pop(superseded.seq, None)
            self.counters["missions_superseded"] += 1
        return None

    def _submit_early(self, kind: str, payload: bytes, source: str, stamp: int) -> None:
        """A sample the node's early subscriptions took: parsed as a job of the node."""
        with self.lock:
            self._submit(kind, payload, source)
            self._early_seqs[self._seq] = stamp

    def _build_elsewhere(self, request: RouteRequest) -> None:
        """The supervisor's route builder: build the route in the worker process."""
        self._parser.submit(request)

    def _from_worker(self, result: ParseResult | RouteResult | IntakeResult | IntakeRejected
                     | IntakeUp | IntakeMatched) -> None:
        """On the worker's reader thread: queue for the executor, wake it."""
        self._parsed.put(result)
        self._parsed_gc.trigger()

    def _on_parsed(self) -> None:
        while True:
            try:
                result = self._parsed.get_nowait()
            except queue.Empty:
                return
            if isinstance(result, RouteResult):
                self._guarded("installing a built route", self.sup.on_route_built,
                              result.token, result.geometry, result.error)
            elif isinstance(result, IntakeResult | IntakeRejected):
                self._guarded("applying a received mission", self._apply_intake, result)
            elif isinstance(result, IntakeUp):
                self._early.intake_up()
            elif isinstance(result, IntakeMatched):
                self._early.intake_matched(result.kind, result.count)
            else:
                self._guarded("applying a parsed mission", self._apply_parsed, result)

    def _apply_parsed(self, result: ParseResult) -> Outputs | None:
        stamp = self._early_seqs.pop(result.seq, None)
        if stamp is not None and not self._early.first("early", result.mid, stamp):
            self._jobs.pop(result.seq, None)
            return None   # the intake delivered this sample already
        if stamp is not None and not self._early.in_order(stamp):
            self._jobs.pop(result.seq, None)
            self.counters["missions_superseded"] += 1
            return None   # a sample sent after it was applied meanwhile
        source, settings = self._jobs.pop(result.seq, (result.source, None))
        outcome = result.mission if result.mission is not None else MissionError(result.error)
        if settings is not self.settings:
            if result.mission is None and source == "mission/path":
                return self.sup.reject(result.mid, result.error)   # not even a document
            # Parameters changed meanwhile: the document again, under the new ones.
            return self._submit("mission", result.document, source)
        self._visuals = (result.mid, result.visuals)
        return self.sup.on_parsed(result.document, source, settings, outcome)

    def _apply_intake(self, message: IntakeResult | IntakeRejected) -> Outputs | None:
        """A mission or path the worker received: parsed with the settings in force?"""
        self.counters["missions_superseded"] += message.superseded
        mid = message.mid if isinstance(message, IntakeRejected) else message.result.mid
        if not self._early.first("intake", mid, message.stamp):
            return None   # the node's early subscription delivered this sample already
        if isinstance(message, IntakeRejected):
            return self.sup.reject(message.mid, message.reason)
        if not self._early.in_order(message.stamp):
            self.counters["missions_superseded"] += 1
            return None   # a sample sent after it (taken early) was applied meanwhile
        result = message.result
        if message.version != self._intake_version:
            if result.mission is None and result.source == "mission/path":
                return self.sup.reject(result.mid, result.error)   # not even a document
            return self._submit("mission", result.document, result.source)
        outcome = result.mission if result.mission is not None else MissionError(result.error)
        self._visuals = (result.mid, result.visuals)
        return self.sup.on_parsed(result.document, result.source, self.settings, outcome)

    def parts(self) -> list[Node]:
        """The rclpy nodes of this node: this one (destroyed last), then its control path."""
        return [self, self.control]

    def destroy_node(self) -> None:
        """Stop the parse worker, then destroy the node."""
        self._parser.close()
        super().destroy_node()

    # -- run-time parameters ------------------------------------------------------------------
    def _on_set_parameters(self, params: list) -> SetParametersResult:
        values = {**self.settings.values, **{p.name: p.value for p in params}}
        with self.lock:
            try:
                reason = self.sup.change_settings(node_params.settings_from(values))
            except ValueError as exc:
                reason = str(exc)
                self.sup.count_parameter_change(reason)
            except Exception as exc:  # noqa: BLE001 - refuse rather than crash
                reason = f"internal error: {exc!r}"
                self.sup.count_parameter_change(reason)
        if not reason:   # the worker's intake parses with them from now on
            self._intake_version = self._parser.update_intake(self.settings)
        return SetParametersResult(successful=not reason, reason=reason)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``guidance_node`` (accepts ``--ros-args``)."""
    return run_node(GuidanceNode, "guidance_node", args, parts=GuidanceNode.parts)


if __name__ == "__main__":
    sys.exit(main())

"""guidance_node: the core's Guidance as a ROS 2 node (docs/NODES.md).

Subscribes ``odom``, ``mission`` (raw CDR, so non-UTF-8 documents are rejected, not
crashed on), ``mission/path``; publishes ``cmd``, ``guidance/reference``,
``guidance/error``, ``mission/status``, ``mission/active`` and ``/diagnostics``.

Command policy: before any mission nothing is published on ``cmd``; while a mission runs,
one command per control step answering the odometry it was computed from; after the
mission the core's hold command (wings level, gamma rate toward level flight); with stale
odometry the safe command (the same hold, published from a wall-clock timer); outside the
geofence a return loiter about home.
"""

from __future__ import annotations

import json
import math
import os
import queue
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from liepc_guidance.core.events import Event
from liepc_guidance.core.guidance import AircraftState, Guidance, GuidanceOutput, level_rate
from liepc_guidance.core.mission import (
    LoiterLeg,
    Mission,
    MissionError,
    load_document,
    parse_mission,
)
from liepc_guidance.ros import params as node_params
from liepc_guidance.ros.conversions import (
    MissionStatus,
    OdometryError,
    mission_id,
    odometry_to_state,
    path_to_document,
    quaternion_from_euler,
    set_stamp,
    stamp_to_ns,
    string_from_cdr,
)
from liepc_guidance.ros.qos import DATA_QOS, LATCHED_QOS, STATUS_QOS
from liepc_guidance.ros.runtime import run_node

HISTORY_WINDOW = 15.0
"""Seconds after start-up during which latched statuses may move a mission's resume point."""
COUNTERS = ("odom_received", "odom_dropped_not_finite", "odom_dropped_wrong_frame",
            "odom_dropped_bad_quaternion", "odom_dropped_duplicate", "odom_dropped_out_of_order",
            "clock_resets", "commands_published", "safe_commands_published",
            "missions_accepted", "missions_rejected", "missions_duplicate", "law_errors",
            "nonfinite_commands", "stale_events", "fence_exits", "parameter_changes_applied",
            "parameter_changes_refused", "resume_file_errors")


def _progress(status: MissionStatus) -> tuple[int, int]:
    return status.legs_completed, status.waypoints_completed


class GuidanceNode(Node):
    """Adapter between ROS topics and :class:`liepc_guidance.core.guidance.Guidance`."""

    def __init__(self, **kwargs) -> None:
        # No type-description service: one entity less in the wait set of every spin.
        super().__init__("guidance_node", parameter_overrides=[
            Parameter("start_type_description_service", value=False)], **kwargs)
        self.settings = node_params.settings_from(node_params.declare(self))
        self.guidance = Guidance(self.settings.config)
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._dt = 1.0 / self.settings.control_rate
        # The loaded mission: None before the first accepted one.
        self._mission: Mission | None = None
        self._doc = b""
        self._status = MissionStatus()
        self._pending = False          # accepted, waiting for odometry to start
        self._resume: tuple[int, int, bool] = (0, 0, False)
        self._hints: dict[str, MissionStatus] = {}
        # The latest valid odometry.
        self._last_ns: int | None = None
        self._state: AircraftState | None = None
        self._last_wall: float | None = None
        self._answered = True
        self._computed_ns: int | None = None
        self._stale = False
        self._restart_leg = False
        self._hold_reason = ""         # why the law's output was replaced by the hold
        # Geofence return.
        self._outside = False
        self._return: Guidance | None = None
        self._inside_since: float | None = None
        # Documents are parsed on a worker thread (a 256 KiB YAML takes a second or more),
        # so that commands keep flowing; results are applied in order on the executor.
        self._parser = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mission-parser")
        self._parsed: queue.SimpleQueue = queue.SimpleQueue()
        self._make_interfaces()
        self._parsed_gc = self.create_guard_condition(self._on_parsed)
        self._load_resume_file()
        self._publish_status(replace(self._status, message="guidance node started"))
        self.add_on_set_parameters_callback(self._on_set_parameters)

    # -- set-up -------------------------------------------------------------------------------
    def _make_interfaces(self) -> None:
        self._cmd = Vector3Stamped()
        self._cmd.header.frame_id = "base_link"
        self._ref = PoseStamped()
        self._ref.header.frame_id = "map"
        self._err = Vector3Stamped()
        self._err.header.frame_id = "map"
        # Each publisher/subscription's default QoS-event handlers are two more entries in
        # the executor's wait set, rebuilt on every spin: kept only where a mismatch would
        # silently cut the node off (odom in, mission in).
        pub = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
        sub = {"event_callbacks": SubscriptionEventCallbacks(use_default_callbacks=False)}
        self._cmd_pub = self.create_publisher(Vector3Stamped, "cmd", DATA_QOS, **pub)
        self._ref_pub = self.create_publisher(PoseStamped, "guidance/reference", DATA_QOS,
                                              **pub)
        self._err_pub = self.create_publisher(Vector3Stamped, "guidance/error", DATA_QOS, **pub)
        self._status_pub = self.create_publisher(DiagnosticStatus, "mission/status", STATUS_QOS,
                                                 **pub)
        self._active_pub = self.create_publisher(String, "mission/active", LATCHED_QOS, **pub)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10, **pub)
        self.create_subscription(Odometry, "odom", self._on_odom, DATA_QOS)
        self.create_subscription(String, "mission", self._on_mission, LATCHED_QOS, raw=True)
        self.create_subscription(Path, "mission/path", self._on_path, LATCHED_QOS, **sub)
        self._history_sub = self.create_subscription(DiagnosticStatus, "mission/status",
                                                     self._on_status_history, STATUS_QOS, **sub)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._history_timer = self.create_timer(HISTORY_WINDOW, self._end_history, clock=steady)
        self.create_timer(1.0 / self.settings.safe_rate, self._on_stale_timer, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if self.settings.control_mode == "timer":
            self.create_timer(self._dt, self._on_control_timer)

    # -- odometry -----------------------------------------------------------------------------
    def _drop(self, reason: str, detail: str) -> None:
        self.counters[f"odom_dropped_{reason}"] += 1
        self.get_logger().warning(f"odometry dropped ({detail})", throttle_duration_sec=2.0)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            self.counters["odom_received"] += 1
            try:
                state = odometry_to_state(msg, self.settings.odom_frame,
                                          self.settings.angles_from_velocity)
            except OdometryError as exc:
                self._drop(exc.reason, str(exc))
                return
            stamp = stamp_to_ns(msg.header.stamp)
            if self._last_ns is not None and stamp <= self._last_ns:
                if stamp == self._last_ns:
                    self._drop("duplicate", "duplicate stamp")
                    return
                if self._last_ns - stamp <= self.settings.time_reset_threshold * 1e9:
                    self._drop("out_of_order", "stamp went backwards")
                    return
                self._clock_reset(stamp)
            self._last_ns, self._state = stamp, state
            self._last_wall = time.monotonic()
            self._answered = False
            if self._stale:
                self._leave_stale()
            if self.settings.control_mode == "odom":
                self._control()
        except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
            self.get_logger().error(f"odometry callback failed: {exc!r}",
                                    throttle_duration_sec=2.0)

    def _clock_reset(self, stamp: int) -> None:
        self.counters["clock_resets"] += 1
        self.get_logger().warning(
            f"odometry time jumped back {(self._last_ns - stamp) * 1e-9:.3f} s: clock reset, "
            "restarting the current leg's timing")
        self._computed_ns = None
        self._restart_leg = True

    def _on_control_timer(self) -> None:
        try:
            if self._last_ns is not None and self._last_ns != self._computed_ns:
                self._control()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"control timer failed: {exc!r}", throttle_duration_sec=2.0)

    # -- control ------------------------------------------------------------------------------
    def _control(self) -> None:
        """Compute and publish the command answering the latest odometry."""
        if self._mission is None:
            return
        # ns / 1e9 (not ns * 1e-9): the correctly rounded k/rate, as the offline simulator.
        t, state = self._last_ns / 1e9, self._state
        if self._pending:
            self._start(t, state)
        elif self._restart_leg:
            self._restart_leg = False
            self._restart_current(t, state)
            self._outside, self._return = False, None  # a return loiter restarts too
        self._check_fence(t, state)
        guidance = self._return if self._outside else self.guidance
        out = self._step(guidance, t, state)
        self._computed_ns = self._last_ns
        self._answered = True
        self._publish_outputs(self._last_ns, out)
        if not self._outside:
            self._track_progress(out)

    def _step(self, guidance: Guidance, t: float, state: AircraftState) -> GuidanceOutput:
        why = ""
        try:
            out = guidance.step(t, state, self._dt)
            if not (math.isfinite(out.bank) and math.isfinite(out.gamma_rate)):
                self.counters["nonfinite_commands"] += 1
                why = "the guidance law returned a non-finite command"
        except Exception as exc:  # noqa: BLE001 - the law failing must not stop commands
            self.counters["law_errors"] += 1
            why = f"the guidance law failed: {exc!r}"
        if why != self._hold_reason:
            self._hold_reason = why
            if why:
                self.get_logger().error(f"{why}: hold command", throttle_duration_sec=2.0)
            if self._mission is not None:
                self._publish_status(self._progress_status("hold command" if why else
                                                           "guidance law back"))
        return guidance.hold_output(state) if why else out

    def _publish_outputs(self, stamp: int, out: GuidanceOutput) -> None:
        cmd = self._cmd
        set_stamp(cmd.header.stamp, stamp)
        cmd.vector.x = -out.bank          # ROS sign: positive = right wing down
        cmd.vector.y = out.gamma_rate
        self._cmd_pub.publish(cmd)
        self.counters["commands_published"] += 1
        # Each publish costs ~0.1 ms of this loop even with nobody listening; the analysis
        # topics are only built and sent to matched subscribers (a recorder, a plotter).
        if out.hold or (self._ref_pub.get_subscription_count() == 0
                        and self._err_pub.get_subscription_count() == 0):
            return
        ref, err = self._ref, self._err
        ref.header.stamp = cmd.header.stamp
        r = out.reference
        p, q = ref.pose.position, ref.pose.orientation
        p.x, p.y, p.z = float(r[0]), float(r[1]), float(r[2])
        q.x, q.y, q.z, q.w = quaternion_from_euler(0.0, -float(r[4]), float(r[3]))
        self._ref_pub.publish(ref)
        err.header.stamp = cmd.header.stamp
        err.vector.x, err.vector.y, err.vector.z = out.point_error, out.cross_track, out.h
        self._err_pub.publish(err)

    def _safe_command(self) -> None:
        """Wings level, gamma rate toward level flight, from the last known gamma."""
        elapsed = time.monotonic() - self._last_wall
        level_time = self.settings.config.level_time
        gamma = float(self._state.full[4]) * math.exp(-elapsed / level_time)
        cmd = self._cmd
        set_stamp(cmd.header.stamp, self._last_ns + int(elapsed * 1e9))
        cmd.vector.x = 0.0
        cmd.vector.y = level_rate(gamma, self.settings.config.params, level_time)
        self._cmd_pub.publish(cmd)
        self.counters["safe_commands_published"] += 1

    # -- mission progress ---------------------------------------------------------------------
    def _start(self, t: float, state: AircraftState) -> None:
        leg, waypoint, completed = self._resume
        self._pending = False
        if completed:
            self.guidance.mission, self.guidance.done = self._mission, True
            self._publish_status(self._progress_status("mission already completed"))
            return
        self.guidance.start(self._mission, t, state, leg_index=leg, waypoint_index=waypoint)
        note = f"resumed at leg {leg} waypoint {waypoint}" if (leg or waypoint) else "started"
        self._publish_status(self._progress_status(note))

    def _restart_current(self, t: float, state: AircraftState) -> None:
        g = self.guidance
        if g.mission is None or g.done:
            return
        g.start(self._mission, t, state, leg_index=g.leg_index,
                waypoint_index=max(g.waypoint_index, 0))

    def _progress_status(self, event: Event | str = "") -> MissionStatus:
        """The progress status; ``event`` is a mission event or a free-text note."""
        g, m = self.guidance, self._mission
        done = g.done and g.mission is not None
        leg = len(m.legs) - 1 if done else g.leg_index
        state = ("stale_odometry" if self._stale else "outside_fence" if self._outside
                 else "hold" if self._hold_reason
                 else "accepted" if self._pending else "completed" if done else "active")
        return replace(self._status, state=state, leg=leg,
                       waypoint=-1 if done else g.waypoint_index,
                       legs_completed=len(m.legs) if done else g.leg_index,
                       waypoints_completed=max(g.waypoint_index, 0) if not done else 0,
                       event=str(event),
                       mission_event=event if isinstance(event, Event) else None,
                       message=f"{m.name or 'mission'}: {state}",
                       reason=(self._status.reason if state == "outside_fence"
                               else self._hold_reason))

    def _track_progress(self, out: GuidanceOutput) -> None:
        s = self._status
        if (out.events or out.leg_index != s.leg or out.waypoint_index != s.waypoint
                or (out.done and s.state != "completed")):
            # One status per event: a waypoint reached and its leg completed in the same
            # update are two events an operator (and the bag analysis) must both see.
            for event in out.events or [""]:
                self._publish_status(self._progress_status(event))

    # -- safe modes ---------------------------------------------------------------------------
    def _on_stale_timer(self) -> None:
        try:
            if self._last_wall is None:
                return
            if time.monotonic() - self._last_wall <= self.settings.stale_timeout:
                return
            if not self._stale:
                self._stale = True
                self.counters["stale_events"] += 1
                what = "safe command" if self._mission is not None else "no mission yet"
                self.get_logger().warning(
                    f"no valid odometry for {self.settings.stale_timeout} s: {what}")
                if self._mission is not None:
                    self._publish_status(replace(self._progress_status("odometry stale"),
                                                 reason="no valid odometry"))
            if self._mission is not None:
                self._safe_command()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"stale timer failed: {exc!r}", throttle_duration_sec=2.0)

    def _leave_stale(self) -> None:
        self._stale = False
        self.get_logger().info("odometry back: resuming")
        if self._mission is not None:
            self._publish_status(self._progress_status("odometry back"))

    def _check_fence(self, t: float, state: AircraftState) -> None:
        fence = self.settings.fence
        if fence is None:
            return
        x, y, z = (float(v) for v in state.full[:3])
        why = (fence.horizontal_violation(x, y) if self.settings.config.model == "planar"
               else fence.violation(x, y, z))
        if why and not self._outside:
            self._enter_return(t, state, fence, why)
        elif self._outside and why:
            self._inside_since = None
        elif self._outside:
            self._inside_since = self._inside_since if self._inside_since is not None else t
            if t - self._inside_since >= self.settings.resume_delay:
                self._outside, self._return = False, None
                self._restart_current(t, state)
                self._publish_status(self._progress_status("back inside the fence: resuming"))

    def _enter_return(self, t: float, state: AircraftState, fence, why: str) -> None:
        self.counters["fence_exits"] += 1
        self.get_logger().warning(f"outside the geofence ({why}): returning toward home")
        z = float(state.full[2])
        low, high = fence.altitude_min, fence.altitude_max
        margin = min(50.0, (high - low) / 4.0)
        altitude = min(max(z, low + margin), high - margin)
        leg = LoiterLeg(pattern="circle", center=fence.home, radius=self.settings.return_radius,
                        altitude=altitude)
        self._return = Guidance(self.settings.config)
        self._return.start(Mission(legs=[leg], name="fence_return"), t, state)
        self._outside, self._inside_since = True, None
        self._status = replace(self._status, reason=why)
        self._publish_status(self._progress_status("outside the geofence: return to home"))

    # -- missions -----------------------------------------------------------------------------
    def _parse(self, document: bytes, settings: node_params.NodeSettings) -> Mission:
        doc = load_document(document, settings.limits)
        legs = doc.get("legs")
        if isinstance(legs, list):
            for leg in legs:
                if isinstance(leg, dict) and leg.get("type") == "waypoints":
                    leg.setdefault("acceptance_radius", settings.acceptance_radius)
        return parse_mission(doc, settings.config.params.min_turn_radius, settings.limits,
                             settings.fence)

    def _on_mission(self, raw: bytes) -> None:
        try:
            try:
                document = string_from_cdr(raw)
            except ValueError as exc:
                self._reject(mission_id(raw), f"undecodable mission message: {exc}")
                return
            self._submit(document, "mission")
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"mission callback failed: {exc!r}")

    def _on_path(self, msg: Path) -> None:
        try:
            try:
                document = path_to_document(msg, self.settings.odom_frame)
            except ValueError as exc:
                self._reject(mission_id(serialize_message(msg)), f"mission/path: {exc}")
                return
            self._submit(document, "mission/path")
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"mission/path callback failed: {exc!r}")

    def _reject(self, mid: str, reason: str) -> None:
        self.counters["missions_rejected"] += 1
        self.get_logger().warning(f"mission {mid} rejected: {reason}")
        self._status_pub.publish(MissionStatus(mission_id=mid, state="rejected", reason=reason,
                                               message=f"rejected: {reason}"[:200]).to_msg())
        # The latest status again describes the mission that is still loaded.
        self._publish_status(replace(self._status, event=f"mission {mid} rejected"))

    def _is_duplicate(self, mid: str) -> bool:
        if self._mission is not None and mid == self._status.mission_id:
            self.counters["missions_duplicate"] += 1
            self._publish_status(replace(self._status, event="mission already loaded"))
            return True
        return False

    def _parse_result(self, document: bytes,
                      settings: node_params.NodeSettings) -> Mission | MissionError:
        try:
            return self._parse(document, settings)
        except MissionError as exc:
            return exc
        except Exception as exc:  # noqa: BLE001 - the parser promises MissionError only
            return MissionError(f"internal parser error: {exc!r}")

    def _submit(self, document: bytes, source: str) -> None:
        """Parse on the worker thread; :meth:`_on_parsed` applies the result."""
        if self._is_duplicate(mission_id(document)):
            return
        settings = self.settings

        def work() -> None:
            self._parsed.put((document, source, settings, self._parse_result(document,
                                                                             settings)))
            self._parsed_gc.trigger()

        self._parser.submit(work)

    def _on_parsed(self) -> None:
        try:
            while True:
                try:
                    document, source, settings, result = self._parsed.get_nowait()
                except queue.Empty:
                    return
                if settings is not self.settings:  # parameters changed meanwhile
                    result = self._parse_result(document, self.settings)
                self._accept(document, source, result=result)
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"applying a parsed mission failed: {exc!r}")

    def _accept(self, document: bytes, source: str,
                resume: tuple[int, int, bool] | None = None,
                result: Mission | MissionError | None = None) -> None:
        mid = mission_id(document)
        if self._is_duplicate(mid):
            return
        mission = self._parse_result(document, self.settings) if result is None else result
        if isinstance(mission, MissionError):
            self._reject(mid, str(mission))
            return
        self.counters["missions_accepted"] += 1
        hint = self._hints.get(mid)
        self._resume = resume or ((hint.leg if hint.state != "completed" else 0,
                                   max(hint.waypoint, 0), hint.state == "completed")
                                  if hint else (0, 0, False))
        self._mission, self._doc, self._pending = mission, document, True
        self._outside, self._return, self._restart_leg = False, None, False
        self.guidance = Guidance(self.settings.config)
        self._status = MissionStatus(mission_id=mid, name=mission.name)
        self.get_logger().info(f"mission {mid} ({mission.name or 'unnamed'}, "
                               f"{len(mission.legs)} legs) accepted from {source}")
        self._active_pub.publish(String(data=document.decode("utf-8")))
        self._publish_status(replace(self._status, state="accepted", event=f"from {source}",
                                     message=f"{mission.name or 'mission'}: accepted"))
        # Start now from the latest odometry if it is fresh or still unanswered (a
        # lockstep plant waits for exactly that answer); otherwise at the next one.
        if self._state is not None and (not self._stale or not self._answered):
            self._start(self._last_ns / 1e9, self._state)
            if not self._answered:
                self._control()

    def _on_status_history(self, msg: DiagnosticStatus) -> None:
        """Latched statuses (from an earlier run) tell where a mission had got to."""
        try:
            if self._history_sub is None:
                return
            st = MissionStatus.from_msg(msg)
            if msg.name != "mission" or st.state in ("rejected", "idle", "accepted"):
                return
            known = self._hints.get(st.mission_id)
            if known is None or _progress(st) > _progress(known):
                self._hints[st.mission_id] = st
            if (self._pending and st.mission_id == self._status.mission_id
                    and self._hints[st.mission_id] is st and not self._resume[2]
                    and (st.leg, max(st.waypoint, 0)) > self._resume[:2]):
                # The latched mission arrived before its latched progress and waits for
                # odometry: start it where the progress says (arrival order is arbitrary).
                self._resume = (st.leg if st.state != "completed" else 0,
                                max(st.waypoint, 0), st.state == "completed")
            g = self.guidance
            if (st.mission_id == self._status.mission_id and not self._pending
                    and self._state is not None and _progress(st) > _progress(self._status)):
                if st.state == "completed":
                    g.mission, g.done = self._mission, True
                else:
                    g.start(self._mission, self._last_ns / 1e9, self._state,
                            leg_index=st.leg, waypoint_index=max(st.waypoint, 0))
                self._publish_status(self._progress_status("resumed from the status history"))
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"status history callback failed: {exc!r}")

    def _end_history(self) -> None:
        """The start-up window is over: own statuses must not move the resume point."""
        self.destroy_timer(self._history_timer)
        if self._history_sub is not None:
            self.destroy_subscription(self._history_sub)
            self._history_sub = None

    # -- status and persistence ---------------------------------------------------------------
    def _publish_status(self, status: MissionStatus) -> None:
        # The event belongs to this one message: later statuses built from the stored one
        # must not repeat it.
        self._status = replace(status, mission_event=None)
        # Persist first: progress that was published must survive a crash right after.
        self._write_resume_file()
        self._status_pub.publish(status.to_msg())

    def _write_resume_file(self) -> None:
        path = self.settings.resume_file
        if not path or self._mission is None:
            return
        s = self._status
        data = {"mission_id": s.mission_id, "document": self._doc.decode("utf-8"),
                "leg": s.leg, "waypoint": s.waypoint, "legs_completed": s.legs_completed,
                "completed": s.state == "completed"}
        try:
            tmp = f"{path}.tmp"
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump(data, fh)
            os.replace(tmp, path)
        except OSError as exc:
            self.counters["resume_file_errors"] += 1
            self.get_logger().warning(f"cannot write resume file {path}: {exc}",
                                      throttle_duration_sec=10.0)

    def _load_resume_file(self) -> None:
        path = self.settings.resume_file
        if not path or not os.path.exists(path):
            return
        try:
            with open(path, encoding="utf-8") as fh:
                data = json.load(fh)
            document = data["document"].encode("utf-8")
            resume = (int(data["leg"]), max(int(data["waypoint"]), 0), bool(data["completed"]))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            self.counters["resume_file_errors"] += 1
            self.get_logger().warning(f"ignoring unreadable resume file {path}: {exc}")
            return
        self.get_logger().info(f"resume file {path}: mission {data.get('mission_id')} "
                               f"at leg {resume[0]} waypoint {resume[1]}")
        self._accept(document, "resume file", resume)

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [DiagnosticStatus(
            level=DiagnosticStatus.WARN if self._stale else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}: counters",
            message=self._status.state, hardware_id=self._status.mission_id,
            values=[KeyValue(key=k, value=str(v)) for k, v in self.counters.items()])]
        self._diag_pub.publish(msg)

    def destroy_node(self) -> None:
        """Stop the parser thread, then destroy the node."""
        self._parser.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    # -- run-time parameters ------------------------------------------------------------------
    def _on_set_parameters(self, params: list) -> SetParametersResult:
        try:
            reason = self._apply_parameters({p.name: p.value for p in params})
        except Exception as exc:  # noqa: BLE001 - refuse rather than crash
            reason = f"internal error: {exc!r}"
        key = "parameter_changes_refused" if reason else "parameter_changes_applied"
        self.counters[key] += 1
        if reason:
            self.get_logger().warning(f"parameter change refused: {reason}")
        return SetParametersResult(successful=not reason, reason=reason)

    def _apply_parameters(self, changed: dict) -> str:
        """Apply a parameter change; return '' or the reason it is refused."""
        values = {**self.settings.values, **changed}
        try:
            new = node_params.settings_from(values)
        except ValueError as exc:
            return str(exc)
        g = self.guidance
        flying = self._mission is not None and not self._pending and not g.done
        if flying and new.config.model != self.settings.config.model:
            return (f"model cannot change during a mission (leg {g.leg_index} active); "
                    "change it when idle or after completion")
        mission = None
        if self._mission is not None:
            try:
                mission = self._parse(self._doc, new)
            except MissionError as exc:
                return f"the running mission would be rejected with the new values: {exc}"
        try:
            guidance = Guidance(new.config)
        except (ValueError, ImportError) as exc:
            return f"cannot build the guidance: {exc}"
        self.settings, self._dt = new, 1.0 / new.control_rate
        if mission is not None:
            self._mission = mission
            if flying and self._state is not None:
                guidance.start(mission, self._last_ns / 1e9, self._state,
                               leg_index=g.leg_index, waypoint_index=max(g.waypoint_index, 0))
            elif g.done and g.mission is not None:
                guidance.mission, guidance.done = mission, True
        self.guidance = guidance
        if self._outside:
            self._outside, self._return = False, None  # re-evaluated at the next step
        return ""


def main(args: list[str] | None = None) -> int:
    """Entry point of ``guidance_node`` (accepts ``--ros-args``)."""
    return run_node(GuidanceNode, "guidance_node", args)


if __name__ == "__main__":
    sys.exit(main())

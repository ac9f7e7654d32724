"""Mission supervision: the guidance node's state machine, ROS-free.

:class:`MissionSupervisor` owns a :class:`~liepc_guidance.core.guidance.Guidance` and decides
what the vehicle is told to do: which mission is loaded (accept, reject, duplicate,
re-parse when parameters change), where it starts (resume hints from latched statuses, a
resume file), what answers each odometry (the law, the hold when the law fails, the
return loiter outside the geofence) and what is sent when odometry stops (the safe
command). The ROS node (:mod:`liepc_guidance.ros.guidance_node`) only decodes messages,
calls these methods and publishes the :class:`Outputs` they return.

Times: ``stamp_ns`` is the odometry stamp (integer ns, the plant's clock); ``wall`` is a
monotonic wall clock in s (the stale-odometry timeout is measured on it).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import replace

from liepc_guidance.core.events import Event
from liepc_guidance.core.failsafe import (
    FenceChange,
    FenceReturn,
    airborne,
    hold_guidance,
    safe_command,
)
from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.mission import Mission, MissionError, TurnLimit, mission_id
from liepc_guidance.core.odometry_gate import OdometryGate, Rejection, Sample
from liepc_guidance.core.progress import Mode, progress_status, reports_progress, stale_reason
from liepc_guidance.core.resume import (
    FileResumeStore,
    Resume,
    ResumeStore,
    ResumeWrite,
    ResumeWriter,
    progress_record,
    read_record,
    resume_of,
)
from liepc_guidance.core.route import RouteGeometry, RouteRequest
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.supervisor_io import (
    COUNTERS,
    Command,
    Log,
    Outputs,
    SupervisorSettings,
    _no_log,
    parse_document,
    parse_result,
)
from liepc_guidance.core.types import AircraftState, GuidanceConfig, GuidanceOutput
from liepc_guidance.core.wind_watch import WindAlert, WindWatch, arrival_refusal


class MissionSupervisor:
    """The guidance node's mission state machine (no ROS, no threads, no clock of its own).

    Call :meth:`start` once, then feed it: :meth:`on_odometry` (or :meth:`on_odometry_error`
    for a message that could not be decoded), :meth:`on_control_tick` (timer control mode),
    :meth:`on_wall_tick` (stale checks), :meth:`on_status` (latched history),
    :meth:`duplicate` / :func:`parse_result` / :meth:`on_parsed` (missions; or
    :meth:`on_document` for all three at once), :meth:`change_settings`. Each returns the
    :class:`Outputs` to publish (with ``deferred_writes``: hand its ``saves`` to
    :meth:`write` first).
    """

    def __init__(self, settings: SupervisorSettings, log: Log = _no_log,
                 store: ResumeStore | None = None,
                 route_builder: Callable[[RouteRequest], None] | None = None,
                 deferred_writes: bool = False) -> None:
        """Idle supervisor; ``store`` defaults to the settings' resume file (if any).

        ``deferred_writes``: each call returns what to persist (:attr:`Outputs.saves`) and
        the caller hands it to :meth:`write` after releasing its lock (the node); without,
        the call writes it itself before it returns.

        ``route_builder`` (optional) builds routes elsewhere (the node: in its worker
        process): a route leg's start, restart or replan; the geometry comes back via
        :meth:`on_route_built`, and the aircraft holds (or flies the old route) meanwhile.
        """
        self.settings = settings
        self.log = log
        self.store = store if store is not None else (
            FileResumeStore(settings.resume_file) if settings.resume_file else None)
        self.route_builder = route_builder
        self.deferred_writes = deferred_writes
        self._writer = (ResumeWriter(self.store, self._write_failed)
                        if self.store is not None else None)
        self.guidance = self._new_guidance(settings.config)
        self.gate = OdometryGate(settings.gate)
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.dt = 1.0 / settings.control_rate
        self.status = MissionStatus()
        self.stale = False
        # The loaded mission: None before the first accepted one.
        self._mission: Mission | None = None
        self._doc = b""
        self._pending = False          # accepted, waiting for odometry to start
        self._resume: Resume = (0, 0, False)
        self._hints: dict[str, MissionStatus] = {}
        self._history_open = True
        # The latest valid odometry.
        self._last_ns: int | None = None
        self._state: AircraftState | None = None
        self._last_wall: float | None = None
        self._answered = True
        self._computed_ns: int | None = None
        self._restart_leg = False
        self._hold_reason = ""         # why the law's output was replaced by the hold
        self._last_rejection = ""      # the gate's latest refusal (for the stale reason)
        # The wind the last guidance step estimated (wx, wy), m/s; None before any step.
        self._wind: tuple[float, float] | None = None
        self._wind_watch = WindWatch()   # the loaded mission's loiters in that wind
        self._computed_wall = -math.inf
        # Hold (loiter about where the aircraft was) with no mission, or while a route is
        # being built elsewhere (the guidance awaits it; _starting: the mission's start).
        self._hold: Guidance | None = None
        self._starting = False
        self._first_ns: int | None = None
        self.fence = FenceReturn()
        self._out = Outputs()

    @property
    def mission(self) -> Mission | None:
        """The loaded mission, or None."""
        return self._mission

    def _new_guidance(self, config: GuidanceConfig) -> Guidance:
        guidance = Guidance(config)
        guidance.route_builder = self._build_route if self.route_builder else None
        return guidance

    def _build_route(self, request: RouteRequest) -> None:
        """The guidance asks for a route (a replan of the flown one while it awaits none)."""
        self.route_builder(request)
        if self.guidance.awaiting_route:
            self._emit(self._progress_status("building the route"))

    def _take(self) -> Outputs:
        out, self._out = self._out, Outputs()   # statuses stamped with their (last) update:
        if out.statuses:
            out.statuses = [replace(s, stamp_ns=self._last_ns or 0) for s in out.statuses]
        if not self.deferred_writes and out.saves is not None:
            self.write(out.saves)
        return out

    # -- start-up -----------------------------------------------------------------------------
    def start(self) -> Outputs:
        """Load the resume file (if any), then the start-up status."""
        self._load_resume()
        self._emit(replace(self.status, message="guidance node started"))
        return self._take()

    def _load_resume(self) -> None:
        if self.store is None:
            return
        try:
            data = self.store.load()
            if data is None:
                return
            document, resume = read_record(data)
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            self.counters["resume_file_errors"] += 1
            self.log(logging.WARNING, f"ignoring unreadable resume file: {exc}")
            return
        self.log(logging.INFO, f"resume file: mission {data.get('mission_id')} "
                               f"at leg {resume[0]} waypoint {resume[1]}")
        self._accept(document, "resume file", parse_result(document, self.settings), resume)

    def end_history(self) -> None:
        """The start-up window is over: own statuses must not move the resume point."""
        self._history_open = False

    # -- odometry -----------------------------------------------------------------------------
    def on_odometry_error(self, reason: str, detail: str) -> None:
        """An odometry message that could not be decoded (``reason`` = counter suffix)."""
        self.counters["odom_received"] += 1
        self._drop(reason, detail)

    def _drop(self, reason: str, detail: str) -> None:
        self.counters[f"odom_dropped_{reason}"] += 1
        # A repeated stamp is a re-delivery (a lockstep plant re-offers its initial state
        # until it is answered): counted, not worth a warning.
        level = logging.DEBUG if reason == "duplicate" else logging.WARNING
        self.log(level, f"odometry dropped ({detail})", 2.0, f"odom_dropped_{reason}")

    def on_odometry(self, stamp_ns: int, state: AircraftState, wall: float,
                    publisher: str = "", clock_ns: int | None = None) -> Outputs:
        """A decoded odometry: through the integrity gate, then answered (``odom`` mode).

        ``publisher`` identifies the sender (GID hex, "" if unknown); ``clock_ns`` is the
        node's clock when it is the simulation clock (None otherwise).
        """
        self.counters["odom_received"] += 1
        verdict = self.gate.check(Sample(stamp_ns, state, wall, publisher), clock_ns)
        if verdict.rejection is not None:   # (not verdict.accepted)
            if (verdict.rejection is Rejection.DUPLICATE and not self._answered
                    and stamp_ns == self._last_ns):
                return self._take()  # a lockstep plant offering its waiting sample again
            self._last_rejection = verdict.detail
            self._drop(verdict.rejection.value, verdict.detail)
            return self._take()
        if verdict.new_base and self._last_ns is not None:
            self._clock_reset(stamp_ns)
        if (self.settings.control_mode == "timer" and not self._answered
                and wall - self._computed_wall >= 0.9 * self.dt):
            self._control(wall)  # the timer was late: answer the previous one first
        self._last_ns, self._state, self._last_wall = stamp_ns, state, wall
        self._first_ns = stamp_ns if self._first_ns is None else self._first_ns
        self._answered = False
        if self.stale:
            self._leave_stale()
        if self.settings.control_mode == "odom":
            self._control(wall)
        return self._take()

    def _clock_reset(self, stamp_ns: int) -> None:
        self.counters["clock_resets"] += 1
        self.log(logging.WARNING,
                 f"odometry time jumped {(stamp_ns - self._last_ns) * 1e-9:+.3f} s and the "
                 "gate confirmed a new time base: restarting the current leg's timing")
        self._computed_ns = None
        self._restart_leg = True

    def on_control_tick(self, wall: float = math.inf) -> Outputs:
        """``timer`` control mode: answer the latest odometry if not answered yet."""
        if self._last_ns is not None and self._last_ns != self._computed_ns:
            self._control(wall)
        return self._take()

    # -- control ------------------------------------------------------------------------------
    def _control(self, wall: float = math.inf) -> None:
        """The command answering the latest odometry (before the first mission: the hold)."""
        self._computed_wall = wall
        # ns / 1e9 (not ns * 1e-9): the correctly rounded k/rate, as the offline simulator.
        t, state = self._last_ns / 1e9, self._state
        if self._mission is None:
            self._hold_step(t, state)
            return
        if self._pending:
            self._start(t, state)
        elif self._restart_leg:
            self._restart_leg = False
            self._restart_current(t, state)
            self.fence.clear()   # a return loiter restarts too
        self._check_fence(t, state)
        guidance = self.fence.guidance if self.fence.outside else self.guidance
        out = None if guidance.awaiting_route else self._step(guidance, t, state)
        if guidance.awaiting_route:   # its route is being built elsewhere: hold
            if out is not None:       # this step began that leg
                self._track_progress(out)
            self._hold_step(t, state)
            return
        self._computed_ns = self._last_ns
        self._answered = True
        self._out.command = Command(self._last_ns, out.bank, out.gamma_rate, out)
        self.counters["commands_published"] += 1
        if not self.fence.outside:
            self._track_progress(out)
        self._watch_wind(t)

    def _watch_wind(self, t: float) -> None:
        """Warn (log, ``mission/status``) while the wind makes a loiter left unflyable."""
        g = self.guidance
        if self._wind is None or g.mission is None or g.done or not self._wind_watch.due(t):
            return
        change = self._wind_watch.update(t, self._mission, g.leg_index, self._turn_limit())
        if change is None:
            return
        raised = change.alert is WindAlert.RAISED
        if raised:
            self.counters["wind_warnings"] += 1
        self.log(logging.WARNING if raised else logging.INFO, change.text)
        self.status = replace(self.status, warning=self._wind_watch.warning)
        self._emit(self._progress_status(f"wind warning {change.alert.value}"))

    def _turn_limit(self) -> TurnLimit:
        """The airframe's loiter limit in the wind the guidance last estimated."""
        params = self.settings.config.params
        return TurnLimit(params.min_turn_radius, params.speed, math.hypot(*self._wind))

    def _step(self, guidance: Guidance, t: float, state: AircraftState) -> GuidanceOutput:
        why = ""
        try:
            out = guidance.step(t, state, self.dt)
            self._wind = guidance.params.wind
            if not (math.isfinite(out.bank) and math.isfinite(out.gamma_rate)):
                self.counters["nonfinite_commands"] += 1
                why = "the guidance law returned a non-finite command"
        except Exception as exc:  # noqa: BLE001 - the law failing must not stop commands
            self.counters["law_errors"] += 1
            why = f"the guidance law failed: {exc!r}"
        if why != self._hold_reason:
            self._hold_reason = why
            if why:
                self.log(logging.ERROR, f"{why}: hold command", 2.0, "law")
            if self._mission is not None:
                self._emit(self._progress_status("hold command" if why else "guidance law back"))
        return guidance.hold_output(state) if why else out

    def _hold_step(self, t: float, state: AircraftState) -> None:
        """Loiter about where the aircraft was (no mission, or a route being built)."""
        if self._hold is None:
            building = self.guidance.awaiting_route
            flying = airborne(state, self.settings.config.params.speed, self._first_ns,
                              self._last_ns)
            if not (building or (self.settings.idle_hold and flying)):
                return
            self._hold, radius = hold_guidance(self.settings, t, state)
            why = ("building the route" if building
                   else "no mission: loiter about the current position")
            if not building:
                x, y = (float(v) for v in state.full[:2])
                self.counters["idle_holds"] += 1
                self.log(logging.WARNING, f"{why} ({x:.0f}, {y:.0f}) m, radius {radius:.0f} m")
                self._out.statuses.append(MissionStatus(
                    state="hold", reason=why, message=f"hold: {why}"))
        out = self._step(self._hold, t, state)
        self._computed_ns = self._last_ns
        self._answered = True
        self._out.command = Command(self._last_ns, out.bank, out.gamma_rate, out)
        self.counters["commands_published"] += 1

    def on_route_built(self, token: int, geometry: RouteGeometry | None,
                       error: str) -> Outputs:
        """A route built elsewhere (``token`` of its request): fly it, or keep holding."""
        if geometry is None and self.guidance.awaiting_route:
            self._hold_reason = f"cannot build the route: {error}"
            self.log(logging.ERROR, f"{self._hold_reason}: holding")
            self._emit(self._progress_status("cannot build the route: holding"))
        if geometry is None:
            return self._take()
        if self.guidance.install_route(token, geometry):
            leg, waypoint, _ = self._resume
            note = ("route built" if not self._starting else "started (route built)"
                    if not (leg or waypoint) else f"resumed at leg {leg} waypoint {waypoint} "
                    "(route built)")
            self._hold, self._starting = None, False
            self._emit(self._progress_status(note))
        return self._take()

    def on_wall_tick(self, wall: float) -> Outputs:
        """Stale check (the node calls it at the safe-command rate): the safe command."""
        self.gate.observe(wall)   # the node runs: odometry silence counts (odometry_gate)
        if self._last_wall is None or wall - self._last_wall <= self.settings.stale_timeout:
            return self._take()
        if not self.stale:
            self.stale = True
            self.counters["stale_events"] += 1
            # Without a mission nothing is commanded: an odometry pause (a plant waiting for
            # its first answer) is no cause for a warning.
            flying = self._mission is not None
            what = "safe command" if flying else "no mission yet"
            self.log(logging.WARNING if flying else logging.DEBUG,
                     f"no valid odometry for {self.settings.stale_timeout} s: {what}")
            if self._mission is not None:
                self._emit(self._progress_status("odometry stale"))
        if self._mission is not None:
            self._safe_command(wall - self._last_wall)
        return self._take()

    def _safe_command(self, elapsed: float) -> None:
        self._out.command = safe_command(self.settings.config, self._state, self._last_ns,
                                         elapsed)
        self.counters["safe_commands_published"] += 1

    def _leave_stale(self) -> None:
        self.stale = False
        self.log(logging.INFO, "odometry back: resuming")
        if self._mission is not None:
            self._emit(self._progress_status("odometry back"))

    # -- mission progress ---------------------------------------------------------------------
    def _start(self, t: float, state: AircraftState) -> None:
        leg, waypoint, completed = self._resume
        self._pending = False
        if completed:
            self.guidance.mission, self.guidance.done = self._mission, True
            self._emit(self._progress_status("mission already completed"))
            return
        self.guidance.start(self._mission, t, state, leg_index=leg, waypoint_index=waypoint)
        if self.guidance.awaiting_route:   # "building the route"; started once it is built
            self._starting = True
            return
        note = f"resumed at leg {leg} waypoint {waypoint}" if (leg or waypoint) else "started"
        self._emit(self._progress_status(note))

    def _restart_current(self, t: float, state: AircraftState) -> None:
        g = self.guidance
        if g.mission is None or g.done:
            return
        g.start(self._mission, t, state, leg_index=g.leg_index,
                waypoint_index=max(g.waypoint_index, 0))

    def _progress_status(self, event: Event | str = "") -> MissionStatus:
        """The progress status; ``event`` is a mission event or a free-text note."""
        mode = Mode(stale=self.stale, outside=self.fence.outside,
                    hold=bool(self._hold_reason) or self.guidance.awaiting_route,
                    pending=self._pending, fence_reason=self.status.reason,
                    stale_reason=stale_reason(self.settings.stale_timeout, self._last_rejection),
                    hold_reason=self._hold_reason)
        return progress_status(self.status, self.guidance, self._mission, mode, event)

    def _track_progress(self, out: GuidanceOutput) -> None:
        if reports_progress(out, self.status):
            # One status per event: a waypoint reached and its leg completed in the same
            # update are two events an operator (and the bag analysis) must both see.
            for event in out.events or [""]:
                self._emit(self._progress_status(event))

    # -- geofence -----------------------------------------------------------------------------
    def _check_fence(self, t: float, state: AircraftState) -> None:
        change, why = self.fence.update(self.settings, t, state)
        if change is FenceChange.EXITED:
            self.counters["fence_exits"] += 1
            self.log(logging.WARNING, f"outside the geofence ({why}): returning toward home")
            self.status = replace(self.status, reason=why)
            self._emit(self._progress_status("outside the geofence: return to home"))
        elif change is FenceChange.BACK_INSIDE:
            self._restart_current(t, state)
            self._emit(self._progress_status("back inside the fence: resuming"))

    # -- missions -----------------------------------------------------------------------------
    def reject(self, mid: str, reason: str) -> Outputs:
        """A mission that cannot be used (undecodable message or invalid document)."""
        self._reject(mid, reason)
        return self._take()

    def _reject(self, mid: str, reason: str) -> None:
        self.counters["missions_rejected"] += 1
        self.log(logging.WARNING, f"mission {mid} rejected: {reason}")
        self._out.statuses.append(MissionStatus(mission_id=mid, state="rejected", reason=reason,
                                                message=f"rejected: {reason}"[:200]))
        # The latest status again describes the mission that is still loaded.
        self._emit(replace(self.status, event=f"mission {mid} rejected"))

    def duplicate(self, document: bytes) -> Outputs | None:
        """Its status if ``document`` is the loaded mission (then nothing else to do), else None.

        A new document is then parsed (:func:`parse_result`, on any thread) and the
        result handed to :meth:`on_parsed`.
        """
        if not self._is_duplicate(mission_id(document)):
            return None
        return self._take()

    def _is_duplicate(self, mid: str) -> bool:
        if self._mission is not None and mid == self.status.mission_id:
            self.counters["missions_duplicate"] += 1
            self._emit(replace(self.status, event="mission already loaded"))
            return True
        return False

    def on_parsed(self, document: bytes, source: str, settings: SupervisorSettings,
                  result: Mission | MissionError) -> Outputs:
        """Apply a parse result; parsed again if the settings changed meanwhile."""
        if settings is not self.settings:
            result = parse_result(document, self.settings)
        self._accept(document, source, result)
        return self._take()

    def on_document(self, document: bytes, source: str) -> Outputs:
        """Duplicate check, parse and apply in one call (on the caller's thread)."""
        dup = self.duplicate(document)
        if dup is not None:
            return dup
        return self.on_parsed(document, source, self.settings,
                              parse_result(document, self.settings))

    def _accept(self, document: bytes, source: str, mission: Mission | MissionError,
                resume: Resume | None = None) -> None:
        mid = mission_id(document)
        if self._is_duplicate(mid):
            return
        if isinstance(mission, MissionError):
            self._reject(mid, str(mission))
            return
        why = "" if self._wind is None else arrival_refusal(mission, self._turn_limit())
        if why:
            self._reject(mid, why)
            return
        self.counters["missions_accepted"] += 1
        hint = self._hints.get(mid)
        self._resume = resume or (resume_of(hint) if hint else (0, 0, False))
        self._mission, self._doc, self._pending = mission, document, True
        self.fence.clear()
        self._restart_leg = False
        self._hold, self._starting, self._hold_reason = None, False, ""
        self.guidance = self._new_guidance(self.settings.config)
        self._wind_watch.reset()
        self.status = MissionStatus(mission_id=mid, name=mission.name)
        self.log(logging.INFO, f"mission {mid} ({mission.name or 'unnamed'}, "
                               f"{len(mission.legs)} legs) accepted from {source}")
        self._out.active = document
        if self.store is not None:   # before its first progress (resume.py: the pair)
            self._out.saves = ResumeWrite(mission=(mid, document))
        self._emit(replace(self.status, state="accepted", event=f"from {source}",
                           message=f"{mission.name or 'mission'}: accepted"))
        # Start now from the latest odometry if it is fresh or still unanswered (a
        # lockstep plant waits for exactly that answer); otherwise at the next one.
        if self._state is not None and (not self.stale or not self._answered):
            self._start(self._last_ns / 1e9, self._state)
            if not self._answered:
                self._control()

    # -- status history -----------------------------------------------------------------------
    def on_status(self, st: MissionStatus) -> Outputs:
        """A latched ``mission`` status (an earlier run's) tells where a mission had got to."""
        if (not self.settings.resume_from_status or not self._history_open
                or st.state in ("rejected", "idle", "accepted")):
            return self._take()
        known = self._hints.get(st.mission_id)
        if known is None or st.progress > known.progress:
            self._hints[st.mission_id] = st
        ours = st.mission_id == self.status.mission_id
        if (self._pending and ours and self._hints[st.mission_id] is st
                and not self._resume[2] and (st.leg, max(st.waypoint, 0)) > self._resume[:2]):
            # The latched mission arrived before its latched progress and waits for
            # odometry: start it where the progress says (arrival order is arbitrary).
            self._resume = resume_of(st)
        if (ours and not self._pending and self._state is not None
                and st.progress > self.status.progress):
            g = self.guidance
            if st.state == "completed":
                g.mission, g.done = self._mission, True
            else:
                g.start(self._mission, self._last_ns / 1e9, self._state,
                        leg_index=st.leg, waypoint_index=max(st.waypoint, 0))
            self._emit(self._progress_status("resumed from the status history"))
        return self._take()

    # -- status and persistence ---------------------------------------------------------------
    def _emit(self, status: MissionStatus) -> None:
        # The event belongs to this one message: later statuses built from the stored one
        # must not repeat it.
        self.status = replace(status, mission_event=None)
        # Persisted before it is published (Outputs.saves): progress that was published
        # must survive a crash right after.
        self._save_progress()
        self._out.statuses.append(status)

    def _save_progress(self) -> None:
        if self.store is None or self._mission is None:
            return
        if self._out.saves is None:
            self._out.saves = ResumeWrite()
        self._out.saves.progress = progress_record(self.status)   # the call's latest wins

    def write(self, saves: ResumeWrite | None) -> None:
        """Persist what a call asked to (its :attr:`Outputs.saves`), in call order.

        With ``deferred_writes`` the caller's job, on one thread, outside its lock and
        before it publishes that call's statuses. Touches only the store, the log and the
        ``resume_file_errors`` counter (no other call changes those after :meth:`start`).
        """
        if saves is not None and self._writer is not None:
            self._writer.write(saves)

    def _write_failed(self, exc: OSError) -> None:
        self.counters["resume_file_errors"] += 1
        self.log(logging.WARNING, f"cannot write the resume file: {exc}", 10.0, "resume")

    # -- run-time parameters ------------------------------------------------------------------
    def change_settings(self, new: SupervisorSettings) -> str:
        """Apply new settings; return '' or the reason they are refused (counted either way)."""
        reason = self._apply(new)
        self.count_parameter_change(reason)
        return reason

    def count_parameter_change(self, reason: str) -> None:
        """Count a parameter change applied ('') or refused (also ones refused before here)."""
        key = "parameter_changes_refused" if reason else "parameter_changes_applied"
        self.counters[key] += 1
        if reason:
            self.log(logging.WARNING, f"parameter change refused: {reason}")

    def _apply(self, new: SupervisorSettings) -> str:
        g = self.guidance
        flying = self._mission is not None and not self._pending and not g.done
        if flying and new.config.model != self.settings.config.model:
            return (f"model cannot change during a mission (leg {g.leg_index} active); "
                    "change it when idle or after completion")
        mission = None
        if self._mission is not None:
            try:   # from its decoded tree: no YAML on this thread (a 256 KiB list: 3 s)
                mission = parse_document(self._doc, new, tree=self._mission.source)
            except MissionError as exc:
                return f"the running mission would be rejected with the new values: {exc}"
        try:
            guidance = self._new_guidance(new.config)
        except (ValueError, ImportError) as exc:
            return f"cannot build the guidance: {exc}"
        self.settings, self.dt = new, 1.0 / new.control_rate
        if mission is not None:
            self._mission = mission
            if flying and self._state is not None:
                guidance.start(mission, self._last_ns / 1e9, self._state,
                               leg_index=g.leg_index, waypoint_index=max(g.waypoint_index, 0))
            elif g.done and g.mission is not None:
                guidance.mission, guidance.done = mission, True
        self.guidance = guidance
        self.fence.clear()   # outside or not: re-evaluated at the next step
        return ""


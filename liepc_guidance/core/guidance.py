"""Guidance: a control law, a mission sequencer, and the commands they produce.

:class:`Guidance` is the ROS-free core that the offline simulator, the guidance node,
the benchmarks and the tuner all call: ``start(mission, t, state)`` then
``step(t, state, dt)`` once per control period, returning a :class:`GuidanceOutput`
(bank angle and flight-path-angle rate commands plus everything needed to analyse
the run).

Legs run in order; each starts from the state and control where the previous one
ended (the paper's cascaded phases): the aircraft state is continuous because it is
the same aircraft, and the controller keeps its h across legs while its adaptive
step schedule restarts.

After the last leg, and whenever there is nothing to track, the output is the
documented *hold command*: wings level (bank 0) and a flight-path-angle rate that
returns gamma to level flight (``-gamma / level_time``, bounded).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from liepc_guidance.core.altitude import ClimbArrival, climb_band, clip_climb, level_rate
from liepc_guidance.core.bank_command import BankCommand
from liepc_guidance.core.estimation import (
    BankEstimate,
    RollLagEstimator,
    StateFilter,
    lead_state,
    lead_values,
)
from liepc_guidance.core.events import Event, EventKind
from liepc_guidance.core.laws import LiePCLaw, make_law
from liepc_guidance.core.loiter_entry import LoiterTrims, follow_loiter, join_pose, start_loiter
from liepc_guidance.core.loiter_trim import LoiterTrim
from liepc_guidance.core.lookahead import CarrotHorizon
from liepc_guidance.core.mission import LoiterLeg, Mission, WaypointLeg
from liepc_guidance.core.pattern_lead import PatternLead
from liepc_guidance.core.planned_turn import PlannedTurn
from liepc_guidance.core.references import (
    LoiterReference,
    RefSample,
)
from liepc_guidance.core.route import RouteGeometry, RouteReference, RouteRequest
from liepc_guidance.core.staged_turn import STEP_EVALUATIONS, TurnSearch
from liepc_guidance.core.switching import SwitchParams, WaypointSwitcher
from liepc_guidance.core.turn_sizes import SWITCH_LEAD_TAUS, TurnSizes
from liepc_guidance.core.turnaround import (
    TurnGeometry,
    fly_over_flags,
    turn_anticipation,
)
from liepc_guidance.core.turnaround_ramps import Ramps
from liepc_guidance.core.types import (
    AircraftState,
    FlyableParams,
    GuidanceConfig,
    GuidanceOutput,
    Target,
)
from liepc_guidance.core.waypoint_reference import WaypointReference, spirals

APPROACH_RADII = 3.0
"""A fly-over waypoint is approached on a planned path from this many plan radii
(core.turnaround; :meth:`Guidance._plan_approach`)."""

REFERENCE_WIND_TIME = 1.0
"""The references (carrot aim, ground tracks) see the wind low-passed at least this
long, s; the prediction's drift takes the airframe's ``wind_filter_time`` (docs/GUIDANCE.md,
gust rejection: the c172x's 0.05 s drift with a 0.05 s carrot aim shook its straight leg)."""

TEARDROP_MARGIN = 1.3
"""Turn circle of the teardrop rule, in ground turn radii (WaypointReference.turn_radius)."""


def _inside_turn(state: AircraftState, point: np.ndarray, radius: float) -> bool:
    """True if ``point`` is inside the aircraft's turn circle (``radius``) on its side."""
    x, y, psi = float(state.full[0]), float(state.full[1]), float(state.full[3])
    c, sn = math.cos(psi), math.sin(psi)
    dx, dy = float(point[0]) - x, float(point[1]) - y
    side = 1.0 if c * dy - sn * dx >= 0.0 else -1.0
    cx, cy = x - side * radius * sn, y + side * radius * c
    return math.hypot(float(point[0]) - cx, float(point[1]) - cy) < radius


class Guidance:
    """Mission sequencer + guidance law. ROS-free; one instance per vehicle."""

    def __init__(self, config: GuidanceConfig) -> None:
        """Create an idle guidance (no mission: hold command)."""
        # Own copy of the parameters: the wind estimate is written into them, and must not
        # leak into the caller's config or into another vehicle built from the same one.
        config = replace(config, params=replace(config.params))
        # An instant-roll aircraft is given a virtual roll lag (FlyableParams.command_lag):
        # the law's bank passes a first-order filter, and the guidance flies the filter as
        # the airframe's known lag (lead, switch lead, ramps).
        self._shaping = (config.law == "liepc" and config.bank_lag == 0.0
                         and config.flyable.command_lag > 0.0)
        if self._shaping:
            config = replace(config, bank_lag=config.flyable.command_lag)
        if config.law != "liepc":
            # The flyable extras (lag lead, state filter, carrot, rate limit) are LiePC's;
            # the baselines fly their published law as is.
            config = replace(config, flyable=FlyableParams.off())
        self.config = config
        self.law = make_law(config)
        self.params = config.params
        self.mission: Mission | None = None
        self.leg_index = 0
        self.leg_start = 0.0
        self.done = True
        self._target: Target | None = None
        self._switcher: WaypointSwitcher | None = None
        self._leg_switch: SwitchParams | None = None  # the leg's own (mission) switching
        self._approach_planned = -1  # waypoint whose approach was planned (this leg)
        # A turn search runs a bounded number of evaluations per control step
        # (core.staged_turn): the search being run, whether one ran this step, and the
        # evaluations this step may still run.
        self._search: TurnSearch | None = None
        self._planned_now = False
        self._budget = STEP_EVALUATIONS
        self._leg_duration: float | None = None
        self._wind = (0.0, 0.0)   # the wind estimate (wx, wy), m/s
        self._ref_wind: tuple[float, float] | None = None  # the references' (None: _wind)
        self._last_t: float | None = None
        # The flyable features are the predictive law's (a baseline stays the baseline).
        fly = config.flyable if isinstance(self.law, LiePCLaw) else FlyableParams.off()
        self._fly = fly
        self._sizes = TurnSizes(self.params, fly, config.bank_lag, self._shaping)
        self._carrot = CarrotHorizon()  # the carrot legs' h factor, its turn points kept
        self._bank = BankEstimate(config.bank_lag, tan_space=self._shaping)
        self._gamma_rate = 0.0  # last flight-path-angle rate command, rad/s
        self._command = BankCommand(self._bank, fly, self._shaping, self.params.bank_max)
        self._filter = (StateFilter(fly.filter_time, gamma_factor=fly.gamma_filter_factor)
                        if fly.filter_time > 0 else None)
        self._lead = config.bank_lag if fly.lag_lead else 0.0
        self._pattern_lead = PatternLead(fly.loiter_lead_factor)
        self._trims = LoiterTrims(LoiterTrim(fly.loiter_trim_time, gain=fly.loiter_trim_gain,
                                             limit=fly.loiter_trim_limit)
                                  if fly.loiter_trim_time else None, self._command)
        # Routes built elsewhere (issue 16): set by the guidance node's supervisor.
        self.route_builder: Callable[[RouteRequest], None] | None = None
        self._route_token = 0
        self._awaiting: RouteRequest | None = None   # the active leg's route, being built
        self._replanning = 0                         # token of the replan being built
        self._lag_estimator = RollLagEstimator(config.bank_lag) if fly.online_lag else None
        # The measured bank corrects the estimate of a real roll lag (not the virtual
        # lag's filter, which is what is sent, nor an instant roll, whose bank is the command).
        self._bank_time = (fly.bank_measurement_time
                           if not self._shaping and config.bank_lag > 0.0 else None)

    # -- mission sequencing -------------------------------------------------------------
    def start(self, mission: Mission, t: float, state: AircraftState, leg_index: int = 0,
              waypoint_index: int = 0) -> None:
        """Start ``mission`` at time ``t`` (optionally resuming at a leg and waypoint)."""
        if not 0 <= leg_index < len(mission.legs):
            raise ValueError(f"leg index {leg_index} out of range")
        self.mission = mission
        self.done = False
        self._planned_now = False
        self._budget = STEP_EVALUATIONS   # the caller's control step
        if self._last_t is None:
            # The first sample sets the wind estimate (as the first step would), so the
            # first leg's turns are planned for the wind; and the bank estimate, when
            # measured (a loiter's join is planned from it now).
            self._update_wind(t, state)
            self._correct_bank(state, 0.0)
        self._begin_leg(leg_index, t, state, waypoint_index)

    @property
    def waypoint_index(self) -> int:
        """Index of the active waypoint in the active waypoint leg (-1 on a loiter)."""
        return self._switcher.index if self._switcher is not None else -1

    @property
    def leg(self) -> WaypointLeg | LoiterLeg | None:
        """The active leg, or None."""
        if self.mission is None or self.done:
            return None
        return self.mission.legs[self.leg_index]

    def _begin_leg(self, index: int, t: float, state: AircraftState,
                   waypoint_index: int = 0) -> None:
        self.leg_index = index
        self.leg_start = t
        self._awaiting = None
        self._search = None
        leg = self.mission.legs[index]
        self.law.reset(t, self.leg_h(leg))
        self._command.new_leg()
        self._pattern_lead.reset()
        pos = state.position.copy()
        rmin = self.params.min_turn_radius
        if isinstance(leg, WaypointLeg):
            self._leg_switch = SwitchParams(**{**vars(self.config.switch),
                                               "acceptance_radius": leg.acceptance_radius,
                                               "variable_range":
                                                   leg.switching == "variable_range"})
            # A baseline imposes its flight stack's rule (see GuidanceLaw.switch_params).
            sp = self.law.switch_params(self._leg_switch, self._ground_speed(state))
            fly_over = leg.fly_over
            if self._plans_turns(leg):
                fly_over = fly_over_flags(pos, leg.waypoints,
                                          self._sizes.ground_turn_radius(),
                                          sp.max_switch_fraction, self._fly.max_fly_by_turn,
                                          leg.fly_over, self.params.gamma_max)
            # The mission's own fly-over waypoints are strict (reached within acceptance).
            self._switcher = WaypointSwitcher(leg.waypoints, pos, rmin, sp, fly_over,
                                              strict=tuple(leg.fly_over) or None)
            self._switcher.resume_at(waypoint_index)
            self._approach_planned = -1
            self._leg_duration = None
            self._target = self._waypoint_target(leg, state, start=True)
        else:
            self._switcher = None
            pose = join_pose(state, self._fly, self.params, self._bank.bank, self._lead)
            ref = start_loiter(leg, t, pose, self._fly, self.params, self.config.bank_lag,
                               self._sizes.ground_turn_radius(), virtual_lag=self._shaping)
            self._target = ref
            if self._trims.cross_track is not None:
                self._trims.cross_track.reset()
            lap = ref.path.length / self.params.speed
            join = ref.join_length / self.params.speed  # 'turns' count laps on the pattern
            self._leg_duration = (leg.duration if leg.duration is not None
                                  else leg.turns * lap + join if leg.turns is not None
                                  else None)

    def leg_h(self, leg: WaypointLeg | LoiterLeg) -> float:
        """Prediction interval a leg starts with: its own, else the configured default."""
        if leg.h is not None:
            return leg.h
        h = self.config.h
        if isinstance(leg, LoiterLeg) and self.config.loiter_h is not None:
            h = self.config.loiter_h
        # A slower airframe gets a slower loop (issue 13): h from its roll time constant
        # and from its largest turn rate.
        fly, p = self._fly, self.params
        turn_rate_max = p.gravity * math.tan(p.bank_max) / p.speed
        return max(h, fly.lag_h_factor * self.config.bank_lag,
                   fly.turn_h_factor / turn_rate_max)

    def _plans_turns(self, leg: WaypointLeg) -> bool:
        """Fly-over and turn-around planning on this leg (FlyableParams.turn_planning)."""
        return self._fly.turn_planning and leg.reference == "waypoint"

    def _waypoint_target(self, leg: WaypointLeg, state: AircraftState,
                         start: bool = False) -> Target | None:
        sw = self._switcher
        self._search = None   # a new target: a search for the one before is dropped
        if leg.reference == "route" and self.route_builder is not None:
            # Seconds for 1000 waypoints: built elsewhere, None (the hold) until then.
            self._route_token += 1
            self._awaiting = RouteReference.request_for_leg(sw, state, self.params,
                                                            self._sizes.route(),
                                                            self._route_token)
            self.route_builder(self._awaiting)
            return None
        if leg.reference == "route":
            return RouteReference.for_leg(leg, sw, state, self.params, self._sizes.route())
        ref = WaypointReference(sw.active, sw.previous, self.params.gamma_max, self.params.speed)
        if self.config.model == "3d":
            ref.arrival = ClimbArrival.for_waypoint(self.params, self._fly.climb_fraction,
                                                    leg.acceptance_radius)
        if not self._plans_turns(leg):
            return ref
        geo = self._turn_geometry(state, start)
        return ref if geo is None else self._planned(ref, state, geo)

    def _turn_geometry(self, state: AircraftState, start: bool) -> TurnGeometry | None:
        """The waypoints around the turn to plan now, or None when none is needed.

        After a fly-over waypoint: always. At the start of a leg: when the first waypoint
        lies inside the turn circle (no turn reaches it); a near fly-over one is planned
        for on the approach (:meth:`_plan_approach`).
        """
        sw = self._switcher
        i = sw.index
        wps = sw.waypoints
        after = wps[i + 1] if i + 1 < len(wps) else None
        radius = self._sizes.ground_turn_radius()
        if start:
            if not _inside_turn(state, sw.active, radius):
                return None
            return TurnGeometry(sw.active, None, None, after, state.position.copy(),
                                sw.fly_over[i], join=False)
        if i == 0 or not sw.fly_over[i - 1]:
            return None
        previous = wps[i - 1]
        side_ref = sw.origin if i == 1 else wps[i - 2]
        anticipation = 0.0
        if after is not None and not sw.fly_over[i]:
            anticipation = turn_anticipation(previous, sw.active, after, radius)
        return TurnGeometry(sw.active, previous, side_ref, after, previous, sw.fly_over[i],
                            anticipation, free_last=True)

    def _plan_approach(self, leg: WaypointLeg, state: AircraftState) -> None:
        """Plan the arrival at a near fly-over waypoint (once per waypoint).

        Within ``APPROACH_RADII`` plan radii of a fly-over waypoint with a turn after it,
        and not on a plan, the aircraft flies a Dubins path to the waypoint arriving with
        the heading that is best for the turn after it (core.turnaround), instead of
        arriving on the leg's course and swinging wide.
        """
        sw = self._switcher
        i = sw.index
        if (not self._plans_turns(leg) or sw.done or self._approach_planned == i
                or not sw.fly_over[i] or i + 1 >= len(sw.waypoints)):
            return
        target = self._target
        if isinstance(target, PlannedTurn) and not target.finished or spirals(target, state):
            return
        rho = self._sizes.turn_radius()
        if math.hypot(*(sw.active[:2] - state.position[:2])) > APPROACH_RADII * rho:
            return
        self._approach_planned = i
        side_ref = None if i == 0 else sw.origin if i == 1 else sw.waypoints[i - 2]
        geo = TurnGeometry(sw.active, sw.previous.copy(), side_ref, sw.waypoints[i + 1],
                           sw.previous.copy(), True, join=False, reach=sw.reach_radius())
        leg_ref = target.waypoint if isinstance(target, PlannedTurn) else target
        self._target = self._planned(leg_ref, state, geo)

    def _planned(self, ref: WaypointReference, state: AircraftState,
                 geo: TurnGeometry) -> Target:
        """``ref`` after the plan for ``geo`` from the aircraft's (led) pose, if any.

        The search starts now and runs on in the next steps, ``ref`` flown until it is
        complete (core.staged_turn).
        """
        full = state.full
        if self._lead > 0.0:
            # From where the aircraft will be once a new bank takes effect (the law flies
            # the led state too): a lagging roll then starts on the plan, not behind it.
            full = lead_state(full, self.params, self._bank.bank, self._lead)
        p = self.params
        course = math.atan2(p.speed * math.sin(full[3]) + p.wind[1],
                            p.speed * math.cos(full[3]) + p.wind[0])  # a ground track
        pose = (float(full[0]), float(full[1]), course)
        rho = self._sizes.turn_radius()
        # Ramped unless the ramps do not fit (short legs: loops, thousands of metres).
        self._search = TurnSearch(pose, geo, rho, self._plan_ramps(rho), ref, p.speed)
        return self._run_search()

    def _run_search(self) -> Target:
        """This step's share of the turn search: its plan once complete, else the leg's."""
        self._planned_now = True
        done, target, used = self._search.run(self._budget)
        self._budget -= used
        if done:
            self._search = None
        return target

    def _plan_stage(self, leg: WaypointLeg, state: AircraftState) -> None:
        """This step's turn search, if none ran yet: the search being run, else the approach.

        A control step runs one search, at most ``STEP_EVALUATIONS`` of it (core.staged_turn;
        a switch's turn-around starts in :meth:`_advance`): an approach due meanwhile waits.
        """
        if self._planned_now:
            return
        if self._search is not None:
            self._target = self._run_search()
            return
        self._plan_approach(leg, state)

    def _plan_ramps(self, rho: float) -> Ramps | None:
        """Curvature ramps of planned turns with a roll lag (as the route fillets'), or None.

        The plan starts in a turn (its entry ramp counted as flown) when the bank estimate
        asks for at least half the plan's curvature, else wings level.
        """
        p, ramp = self.params, self._sizes.ramp_length()
        if ramp <= 0.0:
            return None
        share = p.gravity * math.tan(self._bank.bank) * rho / (p.speed * p.speed)
        side = math.copysign(1.0, share) if abs(share) >= 0.5 else 0.0
        return Ramps(rho, ramp, side)

    @property
    def awaiting_route(self) -> bool:
        """True while the active leg's route is being built elsewhere (the hold flies)."""
        return self._awaiting is not None

    def install_route(self, token: int, geometry: RouteGeometry) -> bool:
        """A route built elsewhere: the awaited leg's (True), or a replan of the one flown.

        A stale token (a leg or replan superseded since) is ignored.
        """
        if self._awaiting is not None and token == self._awaiting.token:
            self._target = RouteReference.from_request(self._awaiting, geometry,
                                                       self._switcher, self.params)
            self._target.builder = self._replan_elsewhere
            self._awaiting = None
            return True
        if token == self._replanning and isinstance(self._target, RouteReference):
            self._target.install_replan(geometry)
        return False

    def _replan_elsewhere(self, request: RouteRequest) -> None:
        self._route_token += 1
        self._replanning = self._route_token
        self.route_builder(replace(request, token=self._route_token))

    def _advance(self, t: float, state: AircraftState, events: list[Event]) -> None:
        leg = self.mission.legs[self.leg_index]
        if isinstance(leg, WaypointLeg):
            kind = self._switcher.update(state.values()[:3], state.values()[3])
            if kind is not None:
                events.append(Event(kind, self.leg_index, self._switcher.index - 1,
                                    self._switcher.closest_left))
                if not self._switcher.done and leg.reference == "waypoint":
                    self._target = self._waypoint_target(leg, state)
            leg_done = self._switcher.done
        else:
            leg_done = self._leg_duration is not None and t - self.leg_start >= self._leg_duration
        if not leg_done:
            return
        events.append(Event(EventKind.LEG_COMPLETED, self.leg_index))
        if self.leg_index + 1 < len(self.mission.legs):
            self._begin_leg(self.leg_index + 1, t, state)
        else:
            self.done = True
            self._target = None
            self._switcher = None
            events.append(Event(EventKind.MISSION_COMPLETED, self.leg_index))

    # -- guidance step ------------------------------------------------------------------
    def _update_wind(self, t: float, state: AircraftState) -> None:
        if not self.config.wind_estimation or state.velocity_values() is None:
            return
        psi = state.values()[3]
        # The model's own air velocity (small-angle: no cos gamma), so the estimate also
        # absorbs the model's horizontal-speed error when the real kinematics are exact.
        # Plain floats (the same arithmetic as on 2-element arrays, a fifth of the time).
        speed = self.params.speed
        vx, vy = state.velocity_values()[:2]
        mx, my = vx - speed * math.cos(psi), vy - speed * math.sin(psi)
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        k = 1.0 if self._last_t is None else 1.0 - math.exp(-dt / self.config.wind_filter_time)
        wx, wy = self._wind
        self._wind = (wx + k * (mx - wx), wy + k * (my - wy))
        self.params.wind = self._wind
        slow = max(self.config.wind_filter_time, REFERENCE_WIND_TIME)
        if slow > self.config.wind_filter_time:  # else the same filter: no second copy
            k = 1.0 if self._last_t is None else 1.0 - math.exp(-dt / slow)
            sx, sy = self._ref_wind or (mx, my)
            self._ref_wind = (sx + k * (mx - sx), sy + k * (my - sy))

    def _ground_speed(self, state: AircraftState) -> float:
        """Horizontal ground speed, m/s (the airspeed when no ground velocity is given)."""
        if state.velocity_values() is None:
            return self.params.speed
        return math.hypot(*state.velocity_values()[:2])

    def _update_switcher(self, state: AircraftState) -> None:
        """Turn radius over the ground (wind), lag lead distance and the law's switch rule."""
        v = self._ground_speed(state)
        # R_din's radius: R_min over the ground; on a route its fillets' radius, so the
        # switch comes where the route starts turning (route_sharp: 7.5 m of the next
        # fillet counted as overshoot while the switcher waited at R_min tan).
        leg = self.mission.legs[self.leg_index]
        route = isinstance(leg, WaypointLeg) and leg.reference == "route"
        self._switcher.turn_radius = self._sizes.ground_turn_radius() * (
            self._sizes.route().radius_factor if route else 1.0)
        if self.config.bank_lag > 0.0:
            self._switcher.lead_distance = SWITCH_LEAD_TAUS * self.config.bank_lag * v
            # A fly-by waypoint flown over counts within one roll time constant of flight.
            self._switcher.fly_by_tolerance = self.config.bank_lag * v
        self._switcher.params = self.law.switch_params(self._leg_switch, v)

    def hold_output(self, state: AircraftState,
                    events: list[Event] | None = None) -> GuidanceOutput:
        """The hold command (wings level, return to level flight)."""
        return GuidanceOutput(
            bank=0.0, gamma_rate=level_rate(float(state.full[4]), self.params,
                                            self.config.level_time),
            h=self.law.h, reference=np.full(5, np.nan), point_error=math.nan,
            cross_track=math.nan, leg_index=self.leg_index, waypoint_index=-1,
            events=events or [], done=self.done, hold=True)

    @property
    def roll_lag(self) -> float:
        """The roll time constant in use, s (the online estimate when enabled)."""
        return self._bank.tau

    def _estimate_lag(self, t: float, state: AircraftState) -> None:
        """Online roll time constant (FlyableParams.online_lag): bank estimate and lead."""
        tau = self._lag_estimator.update(t, float(state.full[3]), self.params)
        if tau != self._bank.tau:
            self._bank.tau = tau
            self._lead = tau if self._fly.lag_lead else 0.0

    def _estimate(self, t: float, state: AircraftState) -> AircraftState:
        """Advance the bank estimate to ``t`` and filter the measured state (if enabled)."""
        if self._lag_estimator is not None:
            self._estimate_lag(t, state)
        elapsed = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        mean_bank = self._bank.advance(elapsed)
        self._correct_bank(state, elapsed)
        if self._filter is None:
            return state
        return state.with_values(self._filter.update_values(
            t, state.values(), state.velocity_values(), self.params, mean_bank, self._gamma_rate))

    def _correct_bank(self, state: AircraftState, dt: float) -> None:
        """The bank estimate towards the measured bank (FlyableParams.bank_measurement_time).

        The first sample (``dt`` 0 before any step) is taken as it is: the bank is unknown.
        """
        measured = state.bank
        if self._bank_time is None or measured is None or not math.isfinite(measured):
            return
        first = self._last_t is None
        self._bank.correct(measured, dt, 0.0 if first else self._bank_time)

    def _send(self, out: GuidanceOutput, dt: float) -> GuidanceOutput:
        """Send the bank as the airframe can roll it (core.bank_command); remember it."""
        out.bank = self._command.send(out.bank, dt)
        if self._lag_estimator is not None:
            self._lag_estimator.set_command(out.bank)
        self._gamma_rate = out.gamma_rate
        return out

    def _law_view(self, t: float, state: AircraftState) -> tuple[float, AircraftState]:
        """Time and state the law is evaluated at: led by the roll lag when enabled."""
        if self._lead <= 0.0:
            return t, state
        target = self._target
        lead = self._pattern_lead.lead(self._lead, t, isinstance(target, LoiterReference)
                                       and target.join is None)
        led = lead_values(state.values(), self.params, self._bank.bank, lead)
        return t + lead, state.with_values(led)

    def _condition(self, ref: RefSample, state: AircraftState) -> RefSample:
        """Clip the altitude error the law sees (FlyableParams.climb_fraction)."""
        fraction = self._fly.climb_fraction
        if fraction <= 0.0 or self.config.model != "3d":
            return ref
        band = climb_band(fraction, self.law.altitude_h, self.params)
        return clip_climb(ref, state.values()[2], band)

    def _teardrop(self, target: WaypointReference, law_state: AircraftState) -> None:
        """The teardrop rule's circle and heading, and the climb arrival's turn radius."""
        # Teardrop rule, with a margin: the law flies its turns a little wider. With
        # turn planning the plans handle the turns, and the rule is left at the
        # ground turn radius itself (so a reachable waypoint is never looped, as
        # waypoints_three_wind's first one was) except for a leg's last waypoint
        # (the top or bottom of a climb spiral, which the margin brings within the
        # acceptance radius).
        last = self._switcher.index == len(self._switcher.waypoints) - 1
        margin = TEARDROP_MARGIN if not self._fly.turn_planning or last else 1.0
        target.turn_radius = margin * self._switcher.turn_radius
        target.heading = law_state.values()[3]
        if target.arrival is not None:
            target.arrival.turn_radius = self.params.min_turn_radius
            target.arrival.wind = self.params.wind

    def step(self, t: float, state: AircraftState, dt: float) -> GuidanceOutput:
        """One guidance update at time ``t`` for a command held ``dt`` seconds."""
        state = self._estimate(t, state)
        self._update_wind(t, state)
        self._last_t = t
        self._planned_now = False
        self._budget = STEP_EVALUATIONS
        events: list[Event] = []
        if self.mission is None or self.done:
            return self._send(self.hold_output(state), dt)
        if self._switcher is not None:
            self._update_switcher(state)
        if self._awaiting is None:
            self._advance(t, state, events)
        if self.done or self._awaiting is not None:
            return self._send(self.hold_output(state, events), dt)
        leg = self.mission.legs[self.leg_index]
        if isinstance(leg, WaypointLeg):
            self._plan_stage(leg, state)
        target = self._target
        pos = state.values()[:3]   # the targets take any (x, y, z) sequence: plain floats
        target.set_wind(self._ref_wind or self.params.wind)
        if isinstance(target, LoiterReference):
            follow_loiter(target, self._trims, state, dt, self._fly, self.params,
                          self._bank.bank, self._lead, self._sizes.ground_turn_radius())
        gain = self._fly.carrot_gain
        leg_ref = target.waypoint if isinstance(target, PlannedTurn) else target
        t_law, law_state = self._law_view(t, state)
        if isinstance(leg_ref, WaypointReference) and isinstance(self.law, LiePCLaw) and gain:
            on_plan = target is not leg_ref
            scale = self.law.predict_over(self._carrot.scale(self._fly, leg, self._switcher,
                                                             pos, on_plan))
            damping = self._carrot.damping(self._fly, leg, self._switcher,
                                           law_state.values()[3], on_plan)
            leg_ref.lookahead = self.law.lookahead(dt, gain, damping, scale)
            leg_ref.heading, leg_ref.horizon = law_state.values()[3], self.law.h  # wind
        if isinstance(target, WaypointReference) and target.lookahead > 0.0:
            self._teardrop(target, law_state)
        ref = self._condition(target.sample(t_law, law_state.values()[:3]), law_state)
        adaptive = self.config.adaptive.enabled if leg.adaptive is None else leg.adaptive
        u = self.law.control(t_law, law_state, target, ref, dt, adaptive)
        # A waypoint's distance is the aircraft's; a reference point was sampled for the
        # law's (led) state, so its error is that state's (else a lagging airframe's loiter
        # shows a standing V*tau "error", 50 m on the c172x, and is never "captured").
        if isinstance(leg, WaypointLeg):
            point_error = math.dist(self._switcher.active[:3].tolist(), pos)
        else:
            point_error = math.dist(ref.q_values()[:3], law_state.values()[:3])
        return self._send(GuidanceOutput(  # positional (a third of the keywords' cost): bank,
            math.atan(float(u[0])), float(u[1]), self.law.h, np.array(ref.q_values()),
            point_error, target.cross_track(pos), self.leg_index,  # ... cross-track, leg,
            self.waypoint_index, events, False, False), dt)  # waypoint, events, done, hold

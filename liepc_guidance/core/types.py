"""Types shared by the guidance core.

The measured state, the configuration, one update's output, and the protocols of targets
and laws.

They live apart from the sequencer (:mod:`liepc_guidance.core.guidance`) so that laws and
references can use them without importing the sequencer that imports them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from liepc_guidance.core.controller import AdaptiveStep, Weights
from liepc_guidance.core.events import Event
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import RefSample, Track
from liepc_guidance.core.switching import SwitchParams


class AircraftState:
    """Measured aircraft state (ENU, SI).

    ``full = [x, y, z, psi, gamma]``; ``ground_velocity`` (vx, vy, vz) in the map frame
    is optional and used for wind estimation; ``bank`` is the measured bank (paper sign:
    positive = left wing down, rad; the odometry's roll negated), None when the source
    does not measure it (``FlyableParams.bank_measurement_time``). The control step
    reads them as plain floats (:meth:`values`, :meth:`velocity_values`); a state made of floats
    (:meth:`of_floats`, :meth:`with_values`) builds its arrays only when asked. The
    arrays are never written to in place (assign new ones).
    """

    __slots__ = ("_full", "_velocity", "_values", "_velocity_values", "bank")

    def __init__(self, full: np.ndarray, ground_velocity: np.ndarray | None = None,
                 bank: float | None = None) -> None:
        """A state of ``full``, the optional ``ground_velocity`` (arrays) and ``bank`` (rad)."""
        self._full, self._velocity = full, ground_velocity
        self._values: list[float] | None = None
        self._velocity_values: list[float] | None = None
        self.bank = bank

    @classmethod
    def of_floats(cls, values: list[float], velocity: list[float] | None = None,
                  bank: float | None = None) -> AircraftState:
        """The state of ``values`` = [x, y, z, psi, gamma], ``velocity`` (floats), ``bank``."""
        state = cls.__new__(cls)
        state._full = state._velocity = None
        state._values, state._velocity_values = values, velocity
        state.bank = bank
        return state

    def with_values(self, values: list[float]) -> AircraftState:
        """This state's velocity and bank with the pose ``values`` (plain floats, now its own)."""
        state = AircraftState.__new__(AircraftState)
        state._full, state._values = None, values
        state._velocity, state._velocity_values = self._velocity, self._velocity_values
        state.bank = self.bank
        return state

    @property
    def full(self) -> np.ndarray:
        """[x, y, z, psi, gamma] (m, m, m, rad, rad)."""
        if self._full is None:
            self._full = np.array(self._values)
        return self._full

    @full.setter
    def full(self, value: np.ndarray) -> None:
        self._full, self._values = value, None

    @property
    def ground_velocity(self) -> np.ndarray | None:
        """(vx, vy, vz) in the map frame, m/s, or None."""
        if self._velocity is None and self._velocity_values is not None:
            self._velocity = np.array(self._velocity_values)
        return self._velocity

    @ground_velocity.setter
    def ground_velocity(self, value: np.ndarray | None) -> None:
        self._velocity, self._velocity_values = value, None

    def values(self) -> list[float]:
        """``full`` as plain floats (not to be written to)."""
        if self._values is None:
            self._values = as_floats(self._full, len(self._full))
        return self._values

    def velocity_values(self) -> list[float] | None:
        """``ground_velocity`` as plain floats (not to be written to), or None."""
        if self._velocity_values is None and self._velocity is not None:
            self._velocity_values = as_floats(self._velocity, 3)
        return self._velocity_values

    def __repr__(self) -> str:
        """As the dataclass it was (the bank when measured)."""
        bank = "" if self.bank is None else f", bank={self.bank!r}"
        return (f"AircraftState(full={self.full!r}, ground_velocity={self.ground_velocity!r}"
                f"{bank})")

    @property
    def position(self) -> np.ndarray:
        """Position (x, y, z), m."""
        return self.full[:3]

    def with_velocity_angles(self, min_speed: float = 1.0) -> AircraftState:
        """This state with psi = course and gamma = flight-path angle of the velocity.

        What the kinematic model's psi and gamma are on a real airframe (body yaw and
        pitch differ from them by the sideslip and the angle of attack). Unchanged when
        there is no velocity or its horizontal speed is below ``min_speed`` m/s.
        """
        if self.ground_velocity is None:
            return self
        angles = velocity_angles(*self.ground_velocity.tolist()[:3], min_speed)
        if angles is None:
            return self
        x, y, z = self.full.tolist()[:3]
        return AircraftState(full=np.array([x, y, z, *angles]),
                             ground_velocity=self.ground_velocity, bank=self.bank)


def as_floats(v, n: int) -> list[float]:
    """The first ``n`` entries of a state vector (array or sequence) as Python floats.

    The state's own float64 arrays convert in one call (``tolist``: the same floats as
    ``float(v[i])`` each, at a tenth of the cost; the control step does this every period).
    """
    if type(v) is np.ndarray and v.dtype == np.float64:
        return v.tolist()[:n]
    return [float(x) for x in v[:n]]


def velocity_angles(vx: float, vy: float, vz: float,
                    min_speed: float = 1.0) -> tuple[float, float] | None:
    """(course, flight-path angle) of a velocity (m/s), rad; None below ``min_speed`` m/s.

    The horizontal speed decides: below ``min_speed`` the course is noise.
    """
    horizontal = math.hypot(vx, vy)
    if horizontal < min_speed:
        return None
    return math.atan2(vy, vx), math.atan2(vz, horizontal)


LAWS = ("liepc", "l1", "npfg")
"""Guidance law names (``GuidanceConfig.law``, the node's ``controller``)."""

L1_SWITCHING = ("px4", "arduplane", "mission")
"""L1 waypoint switch rules (``GuidanceConfig.l1_switching``)."""


_FLYABLE_RANGES = {"carrot_h_factor": (1.0, 10.0, True), "lag_radius_factor": (1.0, 10.0, True),
                   "loiter_lead_factor": (0.5, 3.0, False),
                   "join_radius_factor": (1.0, 10.0, False)}
"""FlyableParams fields with a range: (low, high, whether 0 = off is allowed too)."""


def _check_range(name: str, value: float, low: float, high: float, zero_ok: bool) -> None:
    """ValueError naming ``name`` unless ``low <= value <= high`` (or 0 when ``zero_ok``)."""
    if zero_ok and value == 0.0:
        return
    if not low <= value <= high:
        either = "0 or " if zero_ok else ""
        raise ValueError(f"{name} must be {either}in [{low:g}, {high:g}], got {value}")


@dataclass
class FlyableParams:
    """What makes the law's commands flyable by a real airframe (issue 13; beyond the paper).

    Every feature is off in :meth:`off` (the paper's law, ``liepc_paper``).

    Attributes:
        carrot_gain: waypoint legs track a carrot on the leg at the look-ahead distance
            whose per-update heading-loop contraction is this (``core.lookahead``; <= 1
            is chatter-free, < 2 stable); 0 = the paper's waypoint point.
        carrot_damping: and no longer than the distance giving the linearised
            cross-track loop this damping ratio (0 = the step-gain bound only).
        carrot_h_factor: on waypoint legs flown to the carrot, away from their turns
            (``core.lookahead.CarrotHorizon``: from 3 R_min beyond a switch or a fly-by
            roll-out), the law's lateral loop predicts over this many times the leg's h,
            the carrot as long as at the leg's h (``core.lookahead`` "A slower heading
            pole"): its heading pole is this factor squared slower, its damping this
            factor lower (2: 4.2 -> 1.05 rad/s and 2 -> 1 at the paper aircraft's 1.35 s;
            far_waypoint_5km's first bank 66 -> 30 deg for its 2 deg heading error);
            0 or 1 = the leg's h everywhere.
        carrot_line_damping: once the aircraft heads along its waypoint leg (within
            ``carrot_line_heading`` of the leg's course, blended out to twice that), the
            carrot's damping bound is this instead of ``carrot_damping``
            (``core.lookahead.CarrotHorizon.damping``): the turns roll out onto a far
            carrot, a capture of the line from beside it closes on a nearer one (JSBSim
            f16 from 199 m beside its leg: XT < 20 m at 36.2 s with 2, 18.8 s with 1;
            docs/GUIDANCE.md "Capturing a straight leg"); 0 = ``carrot_damping`` always
            (the default: on the paper aircraft and the c172x, 1 cost route_sharp_wind's
            5 m overshoot goal and bank reversals; the f16's airframe file sets 1).
        carrot_line_heading: that heading band, rad.
        lag_lead: with a known roll time constant (``GuidanceConfig.bank_lag``) evaluate
            the law at the led state ``x + tau x'`` (``core.estimation``).
        lag_h_factor: with a known roll time constant tau, legs start with
            ``h >= lag_h_factor * tau`` (a slower loop for a slower airframe).
        turn_h_factor: legs start with ``h >= turn_h_factor / omega_max``, omega_max =
            g tan(phi_max) / V the airframe's largest turn rate: the loop's bandwidth
            (about sqrt(2)/h) then stays a fixed fraction of what the airframe can turn,
            so a small heading error asks for a small bank at any speed.
        bank_rate_max: bank command rate limit, rad/s (0 = none: the paper's aircraft rolls
            at once; an airframe sets what it can roll).
        filter_time: complementary state filter time constant, s (0 = raw odometry).
        gamma_filter_factor: the filter's time constant for the flight-path angle, as a
            fraction of ``filter_time`` (1 = the same, 0 = the measured flight-path angle).
            The filter predicts gamma with the commanded gamma rate, which a real pitch
            loop follows late: on JSBSim the c172x's filtered gamma then led the real one
            and the altitude loop swung at 4.2 s, taking the loiter's cross-track with it
            (0.30 m; 0.18 m with 0, its airframe file's value).
        feedforward: the control cost penalises ``u - u_ff`` (the reference's own bank
            and gamma rate) instead of ``u``: no standing error on a curved reference.
        climb_fraction: the altitude error the law sees is clipped to
            ``climb_fraction * h V gamma_max``, whose equilibrium is a steady climb at
            ``climb_fraction * gamma_max``: a smooth climb instead of a bang-bang gamma
            rate (0 = unclipped).
        turn_planning: on waypoint legs (``reference: waypoint``) fly over the waypoints
            whose turn cannot be flown by (``core.turnaround.fly_over_flags``) and, after
            every fly-over waypoint, fly a planned Dubins turn-around instead of turning
            straight at the next leg's carrot (``core.turnaround.plan_turn``).
        max_fly_by_turn: largest course change flown by, rad (US RNAV criteria: 120 deg);
            larger turns are flown over (with ``turn_planning``).
        ramp_lag_factor: with a known roll time constant tau, race-track and figure-8
            junctions and the fillets of ``reference: route`` legs
            (``RouteParams.transition``) become curvature ramps flown in
            ``ramp_lag_factor * tau`` seconds (``core.clothoid``); 0 = curvature steps.
        join_radius_factor: loiter entries (path phase) follow a Dubins join planned at
            this many ground turn radii (R_min in the estimated wind, with turn planning;
            a bank margin for the law's corrections; 1.1: from the centre of a 1.24 R_min
            circle 1.2 took 1.21x the Dubins bound, 1.1 takes 1.08x).
        join_lead_factor: with a lag lead, the loiter join is planned from the pose
            ``join_lead_factor * tau`` ahead on the estimated bank (the law's led state at
            the leg start) instead of the aircraft's (0; ``core.loiter_entry``).
        join_drift_share: how far the join's costing expects the aircraft to drift off the
            pattern while it rolls onto it, as the share ``s`` of ``|d kappa| V^2 T^2 / s``
            (``dubins.RollLimits.arrival_drift``; 0 = the planner's
            ``dubins.ARRIVAL_DRIFT_SHARE``). An airframe property: the stock JSBSim f16
            drifts 2.4-4.9x the default's estimate when it rolls up onto its left circle
            from a wide arc or a straight (its flaperons' roll-in kick unloads the wing;
            docs/GUIDANCE.md, "f16left12").
        altitude_h: the altitude channel (z, gamma) is predicted over this fixed interval,
            s, the lateral one over h (``LiePredictiveController.altitude_h``; 0 = h for
            both, the paper's law). An airframe property: how fast its pitch loop follows
            a flight-path-angle rate (c172x: 0.5 s; at its loiter h of 2 s the altitude
            loop swung with the pitch loop, 0.18 m of loiter cross-track, 0.06 m at 0.5 s).
        loiter_trim_time: integral time of the loiter's cross-track trim, s
            (``core.loiter_trim``; 0 = none, the paper's law has no integral).
        loiter_trim_gain: and the trim's proportional share, m of reference shift per m
            of (0.2 s low-passed) error (``core.loiter_trim``; needs a trim time > 0).
        loiter_trim_limit: and the largest shift it makes, m, unless its integral alone is
            larger (``LoiterTrim.limit``; the f16 needs 15 m, the c172x's arrival from
            outside swung one more bank reversal with 15 m than with 10).
        loiter_lead_factor: on a loiter's pattern after the join, the law's lag lead is
            this many times its own, ramped in over 15 s (``core.pattern_lead``; 1 = the
            same: the c172x's trim share swings at 4-5 s without more).
        bank_trim_time: on loiters after the join, the bank sent is the law's scaled by
            the airframe's bank deficit estimated from the course rate, integrated with
            this time constant, s (``core.bank_trim``; 0 = none: the paper's law sends
            its bank as is; the f16 flies its right circles 1.3 deg short).
        online_lag: estimate the roll time constant online from the odometry
            (``core.estimation.RollLagEstimator``, prior = ``GuidanceConfig.bank_lag``) and
            use it in the bank estimate and the lag lead (off by default: see
            docs/GUIDANCE.md for what it gains).
        lag_radius_factor: with a known roll time constant, the fillet and turn radius of
            ``reference: route`` legs in ground turn radii (``RouteParams.radius_factor``,
            1.1 without a lag): the turn-rate margin a lagging bank needs to catch up
            (near an 80 deg bank limit 1.1 leaves 1 deg of bank; route_sharp_wind's first
            turn swung 5.2 m beyond the next leg, 4.8 m at 1.2); 0 = the route's own.
        bank_measurement_time: the bank estimate (the roll lag of the commands sent,
            ``core.estimation.BankEstimate``: the lag lead, the loiter join pose, the turn
            plans' starting bank, the state filter's heading) is pulled towards the
            measured bank of the odometry's attitude (``AircraftState.bank``) with this
            time constant, s (0 = the measurement replaces it; None = not read: the
            commands' model alone, as on a source without attitude). With a real roll lag
            only (``GuidanceConfig.bank_lag`` > 0; the virtual lag of ``command_lag`` is the
            guidance's own filter). docs/GUIDANCE.md "Measured bank".
        command_lag: an instant-roll aircraft (``GuidanceConfig.bank_lag`` 0, the paper's)
            gets a virtual roll lag of this time constant, s: the law's tan(bank) passes a
            first-order lag before it is sent, and the guidance flies that lag as the
            airframe's known one (the lead, the switch lead, the ramps of patterns and
            fillets), so the planned paths' curvature steps are no longer bank steps in
            one update (docs/GUIDANCE.md "Smooth commands on an instant-roll aircraft");
            0 = the law's bank as is. In tan(bank), the turn rate's own variable, the lead
            cancels the lag exactly (in the bank angle: race-track steady XT 0.37 m, not 0.06).
        command_rate_max: and what is sent changes by at most this rate, rad/s (0 = no
            limit; the virtual airframe's roll rate: 4 rad/s made captures 2-8 s late).
        lag_rate_factor: with a real roll lag tau (``GuidanceConfig.bank_lag``) and no
            ``bank_rate_max``, the bank command changes by at most
            ``lag_rate_factor * bank_max / tau`` (1 would be the rate at which the lagging
            airframe starts to roll from level for a full-bank command; 3: 480 deg/s at
            80 deg and 0.5 s, a full reversal in 2/3 tau): the single-update bank steps at
            reference switches (join replans, join-to-pattern, waypoint switches, the
            mission end) become rolls. Lower factors roll into turns flown at the bank
            limit late (route_sharp_wind's first turn beyond the next leg: 0 m unlimited,
            2.6 m at 3, 7.0 at 2; waypoints_three_wind's first 42.9 m at 1; docs/GUIDANCE.md
            "Bank-command rate with a real roll lag"); 0 = no limit.
    """

    carrot_gain: float = 0.5
    carrot_damping: float = 2.0
    carrot_h_factor: float = 2.0
    carrot_line_damping: float = 0.0
    carrot_line_heading: float = math.radians(10.0)
    lag_lead: bool = True
    lag_h_factor: float = 2.0
    turn_h_factor: float = 0.5
    bank_rate_max: float = 0.0
    filter_time: float = 1.0
    gamma_filter_factor: float = 1.0
    feedforward: bool = True
    climb_fraction: float = 0.9
    turn_planning: bool = True
    max_fly_by_turn: float = math.radians(120.0)
    ramp_lag_factor: float = 4.0
    join_radius_factor: float = 1.1
    join_lead_factor: float = 0.0
    join_drift_share: float = 0.0
    online_lag: bool = False
    altitude_h: float = 0.0
    loiter_trim_time: float = 0.0
    loiter_trim_gain: float = 0.0
    loiter_trim_limit: float = 15.0
    bank_trim_time: float = 0.0
    loiter_lead_factor: float = 1.0
    lag_radius_factor: float = 1.2
    bank_measurement_time: float | None = None
    command_lag: float = 0.15
    command_rate_max: float = 8.0
    lag_rate_factor: float = 3.0

    def __post_init__(self) -> None:
        """Reject values without meaning."""
        for name in ("carrot_gain", "carrot_damping", "carrot_line_damping",
                     "carrot_line_heading", "lag_h_factor", "turn_h_factor",
                     "bank_rate_max", "filter_time", "ramp_lag_factor",
                     "gamma_filter_factor", "altitude_h", "loiter_trim_time",
                     "loiter_trim_gain", "loiter_trim_limit", "bank_trim_time", "join_lead_factor",
                     "join_drift_share", "command_lag",
                     "command_rate_max", "lag_rate_factor"):
            value = getattr(self, name)
            if not (value >= 0.0 and math.isfinite(value)):
                raise ValueError(f"flyable parameter {name}={value!r} must be >= 0")
        for name, (low, high, zero_ok) in _FLYABLE_RANGES.items():
            _check_range(name, getattr(self, name), low, high, zero_ok)
        if self.carrot_gain >= 2.0:
            raise ValueError(f"carrot_gain {self.carrot_gain} >= 2 makes the heading loop "
                             "unstable at the control rate")
        if not 0.0 <= self.climb_fraction <= 1.0:
            raise ValueError(f"climb_fraction must be in [0, 1], got {self.climb_fraction}")
        if not 0.0 < self.max_fly_by_turn <= math.pi:
            raise ValueError(f"max_fly_by_turn must be in (0, pi] rad, got {self.max_fly_by_turn}")
        time = self.bank_measurement_time
        if time is not None and not (time >= 0.0 and math.isfinite(time)):
            raise ValueError(f"bank_measurement_time must be None or >= 0 s, got {time!r}")

    @classmethod
    def off(cls) -> FlyableParams:
        """All features off: the paper's law."""
        return cls(carrot_gain=0.0, carrot_damping=0.0, carrot_h_factor=0.0,
                   carrot_line_damping=0.0, lag_lead=False,
                   lag_h_factor=0.0, turn_h_factor=0.0, bank_rate_max=0.0, filter_time=0.0,
                   feedforward=False, climb_fraction=0.0, turn_planning=False,
                   ramp_lag_factor=0.0, lag_radius_factor=0.0, command_lag=0.0,
                   command_rate_max=0.0, lag_rate_factor=0.0)


@dataclass
class GuidanceConfig:
    """Everything that configures the guidance (the node's parameters map onto it).

    Attributes:
        model: ``planar`` or ``3d``.
        law: ``liepc`` (Lu's predictive control), ``l1`` or ``npfg`` (the baselines).
        params: aircraft speed, gravity and bounds.
        weights: Q and R; None = the paper's for the model.
        h: prediction interval at the start of waypoint legs, s.
        loiter_h: prediction interval at the start of loiter legs, s (None = ``h``);
            a leg's own ``h`` overrides both.
        adaptive: adaptive-h parameters; ``enabled`` is the default for legs that do not
            say ``adaptive: true/false``.
        switch: waypoint switching parameters (acceptance radius from the leg wins).
        wind_estimation: estimate a constant wind from the ground velocity and use it
            in the prediction (the model's drift term).
        wind_filter_time: time constant of the wind estimate low-pass filter, s.
        level_time: time constant of the hold command's return to level flight, s.
        bank_lag: the airframe's bank time constant tau, s (0 = the paper's instant
            bank). Waypoint switches come ``3 tau`` of ground speed earlier (the bank
            reaches 95 % of a step in 3 tau), so a lagging roll-in still turns inside
            the corner.
        flyable: the beyond-the-paper features that make the commands flyable
            (:class:`FlyableParams`; ``FlyableParams.off()`` = the paper's law).
        l1_period, l1_damping: L1 baseline parameters (PX4 defaults are 20 s, 0.75, for
            slow aircraft; 6 s won the period sweep at V = 150 m/s, see BENCHMARKS.md).
        l1_path_law: ``tangent`` or ``lookahead``, see :class:`~liepc_guidance.core.l1.L1Params`.
        l1_switching: the L1 waypoint switch rule: ``px4`` (the navigator's acceptance
            radius ``max(acceptance, min(500 m, L1))``), ``arduplane`` (``turn_distance``:
            ``min(WP_RADIUS, L1)`` scaled by ``min(|turn|, 90 deg) / 90 deg``) or
            ``mission`` (the mission's own rule, e.g. the variable range).
        l1_wp_radius: ArduPlane's WP_RADIUS for ``arduplane`` switching, m; 0 = raised to
            the L1 distance (what users of fast aircraft do), so ``L1`` bounds it.
        l1_period_lb: raise the L1 period to NPFG's stability lower bound for the known
            ``bank_lag`` (PX4's and ArduPlane's L1 have no such bound; see l1.py).
        npfg_period, npfg_damping, npfg_lb_period, npfg_ub_period, npfg_roll_tc,
            npfg_sw_dst_mlt, npfg_period_sf: the NPFG baseline's parameters, PX4's
            ``NPFG_PERIOD`` (s), ``NPFG_DAMPING``, ``NPFG_LB_PERIOD``, ``NPFG_UB_PERIOD``,
            ``NPFG_ROLL_TC`` (s), ``NPFG_SW_DST_MLT``, ``NPFG_PERIOD_SF`` with PX4's
            defaults (see :mod:`liepc_guidance.core.npfg` and docs/GUIDANCE.md).
    """

    model: str = "3d"
    law: str = "liepc"
    params: ModelParams = field(default_factory=ModelParams)
    weights: Weights | None = None
    h: float = 0.5
    loiter_h: float | None = 1.75
    adaptive: AdaptiveStep = field(default_factory=AdaptiveStep)
    switch: SwitchParams = field(default_factory=SwitchParams)
    wind_estimation: bool = True
    wind_filter_time: float = 2.0
    level_time: float = 2.0
    bank_lag: float = 0.0
    flyable: FlyableParams = field(default_factory=FlyableParams)
    l1_period: float = 6.0
    l1_damping: float = 0.75
    l1_path_law: str = "tangent"
    l1_switching: str = "px4"
    l1_wp_radius: float = 0.0
    l1_period_lb: bool = True
    npfg_period: float = 10.0
    npfg_damping: float = 0.7
    npfg_lb_period: bool = True
    npfg_ub_period: bool = True
    npfg_roll_tc: float = 0.5
    npfg_sw_dst_mlt: float = 0.32
    npfg_period_sf: float = 1.5

    def __post_init__(self) -> None:
        """Reject unknown law and switch names (numbers are checked by the laws)."""
        if self.law not in LAWS:
            raise ValueError(f"unknown guidance law {self.law!r}; expected one of {LAWS}")
        if self.l1_switching not in L1_SWITCHING:
            raise ValueError(f"unknown L1 switching {self.l1_switching!r}; "
                             f"expected one of {L1_SWITCHING}")
        if self.l1_wp_radius < 0:
            raise ValueError(f"l1_wp_radius must be >= 0, got {self.l1_wp_radius}")


@dataclass
class GuidanceOutput:
    """One guidance update.

    ``bank`` uses the paper's sign (positive = left turn, psi increasing); ROS
    adapters negate it. ``reference`` is the full reference [x, y, z, psi, gamma].
    """

    bank: float
    gamma_rate: float
    h: float
    reference: np.ndarray
    point_error: float
    cross_track: float
    leg_index: int
    waypoint_index: int
    events: list[Event]
    done: bool
    hold: bool


class Target(Protocol):
    """A reference the laws can track (loiter pattern, waypoint, route).

    :meth:`track` is the typed geometry the path-following laws (L1, NPFG) follow.
    """

    def track(self) -> Track:
        """The line, circle or path to follow."""

    def sample(self, t: float, position: np.ndarray) -> RefSample:
        """Reference state and derivatives."""

    def cross_track(self, position: np.ndarray) -> float:
        """Horizontal distance to the path, m."""

    def set_wind(self, wind: tuple[float, float]) -> None:
        """The current wind estimate (wx, wy), m/s, before each sample (may be ignored)."""


class GuidanceLaw(Protocol):
    """A control law: maps state and target to (tan phi, gamma rate)."""

    h: float

    def reset(self, t: float, h: float) -> None:
        """A new leg starts at ``t`` with prediction interval ``h`` (laws without one ignore it)."""

    def switch_params(self, params: SwitchParams, ground_speed: float) -> SwitchParams:
        """The waypoint switching this law flies with (called every step on waypoint legs).

        ``params`` are the leg's (mission) parameters; ``ground_speed`` in m/s. The
        predictive law keeps them; the baselines impose their flight stack's rule.
        """

    def control(self, t: float, state: AircraftState, target: Target, ref: RefSample,
                dt: float, adaptive: bool) -> np.ndarray | list[float]:
        """Return u = [tan phi, gamma rate] (paper sign)."""

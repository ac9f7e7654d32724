"""NPFG: nonlinear path-following guidance, PX4's fixed-wing lateral guidance since v1.13.

T. Stastny and R. Siegwart, "On Flying Backwards: Preventing Run-away of Small,
Low-speed, Fixed-wing UAVs in Strong Winds", IROS 2019, and T. Stastny, "Low-Altitude
Control and Local Re-Planning Strategies for Small Fixed-Wing UAVs", ETH thesis 2020
(Paper III), as documented by PX4's ``lib/npfg``. Written from the published equations;
PX4's logic is reproduced in behaviour only. ENU plane, paper sign (positive lateral
acceleration and bank turn left); a path's signed track error ``e`` is positive when the
aircraft is left of the path.

Law, for the nearest path point with unit tangent ``t`` and curvature ``kappa``:

* gains from the period ``T`` and damping ``zeta``: ``k_p = 4 pi zeta / T`` (rad/s),
  time constant ``T_c = zeta T``; the **track error bound** ``e_b = V_g T_c`` (ground speed;
  ``T_c (V_g^2 + 1) / 2`` below 1 m/s);
* **look-ahead** angle from the normalised error ``n = min(|e| / e_b, 1)``:
  ``theta = pi/2 (n - 1)^2`` -- along the track on it, straight at it at the bound -- and
  the **bearing** ``b = cos(theta) n_e + sin(theta) t`` (``n_e`` the unit normal towards
  the path); the track proximity is ``sin^2 theta``;
* **wind-aware bearing**: the air-velocity reference flies ``b`` over the ground at the
  airspeed ``V_a``: ``v_ref = sqrt(V_a^2 - w_perp^2) b - w_perp b_perp`` (``w_perp`` the
  wind across the bearing) when that is feasible (``|w_perp| < V_a`` and either
  ``w . b > 0`` or ``|w| < V_a``); otherwise the **run-away prevention** law
  ``v_ref = V_a unit(sqrt(|w|^2 - V_a^2) b - w)`` -- in wind stronger than the airspeed
  the aircraft points into the wind so that it drifts back along the bearing as slowly
  as it can instead of being blown downwind. The continuous **bearing feasibility**
  ``f = sin^2(pi/2 clip((V_a - w_c) / 1.5 m/s, 0, 1))`` (``w_c = |w_perp|``, or ``|w|``
  for a head-wind component) fades the curvature feed-forward out where the bearing
  cannot be held;
* lateral acceleration ``a = k_p V_a sin(angle from v_air to v_ref)`` (``+-k_p V_a``
  beyond 90 deg) plus ``f f_t sin^2(theta) a_ff``, with the curvature feed-forward
  ``a_ff = V_a (1 + w . t / sqrt(V_a^2 - (w x t)^2)) kappa_e max(v_g . t, 0)`` at the
  curvature ``kappa_e = kappa / (1 - kappa e)`` of the concentric path through the
  aircraft (``f_t`` the feasibility of flying along the tangent);
* **period bounds** (``NPFG_LB_PERIOD``, ``NPFG_UB_PERIOD``): the period is raised to at
  least ``NPFG_PERIOD_SF`` times the roll-lag stability bound ``pi tau / zeta``
  (``4 pi tau zeta`` on curved paths in wind, blended by ``f_t``; ``tau = NPFG_ROLL_TC``),
  and, on curved paths in wind, lowered towards ``4 pi zeta / (|kappa| V_a w_f f_t)``
  (``w_f = 2 (1 - sqrt(1 - |w| / V_a))``) for track keeping, ramped in with the track
  proximity;
* bank ``phi = atan(a / g)`` within the bank limit.

Paths through the typed ``Target.track()``: waypoint legs (the segment A->B; before A the
bearing to A is flown while it is shallower than the one to the line; beyond B -- a
waypoint missed, e.g. one that needs a climbing orbit -- the bearing back to B, as L1's
rule does, where PX4 leaves a missed waypoint to its navigator), circles (PX4's
``navigateLoiter``) and every other pattern or route through its nearest point, tangent
and curvature (``navigatePathTangent``, how PX4 flies its figure-8). Altitude: the baselines' law of
:func:`liepc_guidance.core.l1.altitude_rate`.

Switching (PX4's navigator): a waypoint is accepted within
``max(acceptance, min(500 m, NPFG_SW_DST_MLT e_b))`` (3D, as for L1's ``px4`` rule), no
variable range.

Differences from PX4, all because the aircraft model flies at one airspeed: the airspeed
reference is always ``V`` (no wind-excess regulation, minimum ground speed or track
keeping by airspeed increments -- PX4's ``NPFG_WIND_REG``, ``NPFG_EN_MIN_GSP``,
``NPFG_TRACK_KEEP``, ``NPFG_GSP_MAX_TK`` -- whose only other effect would be the airspeed
setpoint). The air velocity is the heading at airspeed ``V`` and the wind is the
guidance's estimate (zero when the estimate is off). The law is evaluated in one pass with
the period adapted for the current step (PX4 uses the previous step's time constant for
the bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from liepc_guidance.core.l1 import (
    PX4_SWITCH_CAP,
    altitude_rate,
    bank_tangent,
    ground_velocity,
)
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.path_progress import PathProgress
from liepc_guidance.core.references import (
    CircleTrack,
    LineTrack,
    PathTrack,
    RefSample,
    Track,
)
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import AircraftState, GuidanceConfig, Target

EPSILON = 1e-6
"""Small number (speeds, rates) below which a quantity counts as zero."""

MIN_RADIUS = 0.5
"""Smallest loiter radius and curvature radius of the path frame, m."""


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    """z of a x b: positive when b points left of a."""
    return float(a[0] * b[1] - a[1] * b[0])


def _left(v: np.ndarray) -> np.ndarray:
    """``v`` turned 90 deg to the left."""
    return np.array([-v[1], v[0]])


def _unit(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    n = float(np.hypot(v[0], v[1]))
    if n > EPSILON:
        return v / n
    return np.array([1.0, 0.0]) if fallback is None else fallback


@dataclass(frozen=True)
class NPFGParams:
    """NPFG parameters, PX4's names and defaults (see the module docstring).

    Attributes:
        period: ``NPFG_PERIOD``, s (10).
        damping: ``NPFG_DAMPING`` (0.7).
        lb_period: ``NPFG_LB_PERIOD``: raise the period to the roll-lag stability bound.
        ub_period: ``NPFG_UB_PERIOD``: lower it for track keeping on curved paths in
            wind (only together with ``lb_period``, as in PX4).
        roll_time_constant: ``NPFG_ROLL_TC``, the roll response time constant, s (0.5).
        switch_distance_multiplier: ``NPFG_SW_DST_MLT`` (0.32).
        period_safety_factor: ``NPFG_PERIOD_SF`` (1.5).
        airspeed_buffer: width of the feasibility transition, m/s (PX4's 1.5).
        altitude_time_constant, gamma_time_constant: the altitude law's, s.
    """

    period: float = 10.0
    damping: float = 0.7
    lb_period: bool = True
    ub_period: bool = True
    roll_time_constant: float = 0.5
    switch_distance_multiplier: float = 0.32
    period_safety_factor: float = 1.5
    airspeed_buffer: float = 1.5
    altitude_time_constant: float = 5.0
    gamma_time_constant: float = 0.5

    def __post_init__(self) -> None:
        """Reject values the law cannot use (PX4's parameter ranges)."""
        checks = (
            ("NPFG period", self.period, 0.0 < self.period < math.inf),
            ("NPFG damping", self.damping, 0.0 < self.damping <= 1.0),
            ("NPFG roll time constant", self.roll_time_constant,
             0.0 <= self.roll_time_constant < math.inf),
            ("NPFG switch distance multiplier", self.switch_distance_multiplier,
             0.0 < self.switch_distance_multiplier <= 1.0),
            ("NPFG period safety factor", self.period_safety_factor,
             1.0 <= self.period_safety_factor < math.inf),
            ("NPFG airspeed buffer", self.airspeed_buffer, self.airspeed_buffer > 0.0),
            ("NPFG altitude time constants", self.altitude_time_constant,
             self.altitude_time_constant > 0 and self.gamma_time_constant > 0),
        )
        for name, value, ok in checks:
            if not ok:
                raise ValueError(f"{name} out of range: {value}")

    @classmethod
    def from_config(cls, config: GuidanceConfig) -> NPFGParams:
        """The ``npfg_*`` fields of a guidance configuration."""
        return cls(period=config.npfg_period, damping=config.npfg_damping,
                   lb_period=config.npfg_lb_period, ub_period=config.npfg_ub_period,
                   roll_time_constant=config.npfg_roll_tc,
                   switch_distance_multiplier=config.npfg_sw_dst_mlt,
                   period_safety_factor=config.npfg_period_sf)


@dataclass(frozen=True)
class NPFGOutput:
    """One evaluation of the law (diagnostics as in PX4's ``npfg_status``).

    Attributes:
        lateral_accel: total demand, m/s^2 (positive = left).
        lateral_accel_ff: curvature feed-forward before its feasibility/proximity ramp.
        bearing: unit bearing vector the ground velocity is steered to.
        air_velocity_ref: air-velocity reference, m/s.
        feasibility: bearing feasibility (0 infeasible .. 1 feasible).
        feasibility_on_track: feasibility of flying along the path tangent.
        track_error: signed track error, m (positive = left of the path).
        track_error_bound: e_b, m.
        track_proximity: sin^2 of the look-ahead angle (1 = on track).
        period: adapted period, s.
    """

    lateral_accel: float
    lateral_accel_ff: float
    bearing: np.ndarray
    air_velocity_ref: np.ndarray
    feasibility: float
    feasibility_on_track: float
    track_error: float
    track_error_bound: float
    track_proximity: float
    period: float


class NPFG:
    """The NPFG lateral law for one path point (stateless; see the module docstring)."""

    def __init__(self, params: NPFGParams) -> None:
        """Law with ``params``."""
        self.params = params

    # -- building blocks -----------------------------------------------------------------
    def p_gain(self, period: float) -> float:
        """k_p = 4 pi zeta / T, rad/s."""
        return 4.0 * math.pi * self.params.damping / period

    def time_constant(self, period: float) -> float:
        """T_c = zeta T, s."""
        return self.params.damping * period

    @staticmethod
    def track_error_bound(ground_speed: float, time_constant: float) -> float:
        """e_b = V_g T_c, m (smoothly bounded below 1 m/s)."""
        if ground_speed > 1.0:
            return ground_speed * time_constant
        return 0.5 * time_constant * (ground_speed * ground_speed + 1.0)

    @staticmethod
    def look_ahead_angle(normalized_error: float) -> float:
        """theta = pi/2 (n - 1)^2, rad."""
        return 0.5 * math.pi * (normalized_error - 1.0) ** 2

    def feasibility(self, wind_cross: float, wind_dot: float, airspeed: float,
                    wind_speed: float) -> float:
        """Continuous bearing feasibility in [0, 1] for the wind across/along a bearing."""
        cross = wind_speed if wind_dot < 0.0 else abs(wind_cross)
        x = min(max((airspeed - cross) / self.params.airspeed_buffer, 0.0), 1.0)
        return math.sin(0.5 * math.pi * x) ** 2

    @staticmethod
    def bearing_feasible(wind_cross: float, wind_dot: float, airspeed: float,
                         wind_speed: float) -> bool:
        """Whether the bearing can be flown over the ground at ``airspeed``."""
        return abs(wind_cross) < airspeed and (wind_dot > 0.0 or wind_speed < airspeed)

    def air_velocity_ref(self, wind: np.ndarray, bearing: np.ndarray,
                         airspeed: float) -> np.ndarray:
        """Air velocity that flies ``bearing`` over the ground, or the run-away law."""
        wind_speed = float(np.hypot(wind[0], wind[1]))
        w_perp = _cross(bearing, wind)
        w_par = float(wind @ bearing)
        if self.bearing_feasible(w_perp, w_par, airspeed, wind_speed):
            along = math.sqrt(max(airspeed * airspeed - w_perp * w_perp, 0.0))
            return along * bearing - w_perp * _left(bearing)
        excess = math.sqrt(max(wind_speed * wind_speed - airspeed * airspeed, 0.0))
        return airspeed * _unit(excess * bearing - wind, bearing)

    def adapted_period(self, airspeed: float, wind_speed: float, ground_speed: float,
                       track_error: float, curvature: float, feas_on_track: float) -> float:
        """The period after the lower (stability) and upper (track keeping) bounds, s."""
        p = self.params
        period = p.period
        if not p.lb_period:
            return period
        turn_rate = abs(curvature * airspeed)
        if wind_speed > airspeed or airspeed < EPSILON:
            wind_factor = 2.0
        else:
            wind_factor = 2.0 * (1.0 - math.sqrt(1.0 - min(1.0, wind_speed / airspeed)))
        lower = math.pi * p.roll_time_constant / p.damping
        if turn_rate * wind_factor >= EPSILON and p.damping >= 0.5:
            curved = 4.0 * math.pi * p.roll_time_constant * p.damping
            lower = curved * feas_on_track + (1.0 - feas_on_track) * lower
        period = max(lower * p.period_safety_factor, period)
        if not p.ub_period or turn_rate * wind_factor * feas_on_track <= EPSILON:
            return period
        upper = 4.0 * math.pi * p.damping / (turn_rate * wind_factor * feas_on_track)
        if period <= upper:
            return period
        adapted = max(lower * p.period_safety_factor, upper)
        bound = self.track_error_bound(ground_speed, self.time_constant(period))
        proximity = math.sin(self.look_ahead_angle(min(track_error / bound, 1.0))) ** 2
        return adapted * proximity + (1.0 - proximity) * period

    # -- the law -------------------------------------------------------------------------
    def evaluate(self, ground_vel: np.ndarray, air_vel: np.ndarray, wind: np.ndarray,
                 tangent: np.ndarray, track_error: float, curvature: float,
                 bearing_to_point: np.ndarray | None = None) -> NPFGOutput:
        """Lateral acceleration for the path point with unit ``tangent``.

        ``track_error`` is signed (m, positive left of the path), ``curvature`` signed
        (1/m, positive turning left); velocities in m/s. ``bearing_to_point`` (unit) is
        the direction to a segment's start when the aircraft is before it: flown instead
        of the line while it is the shallower of the two (PX4's waypoint logic).
        """
        airspeed = max(float(np.hypot(air_vel[0], air_vel[1])), EPSILON)
        ground_speed = float(np.hypot(ground_vel[0], ground_vel[1]))
        wind_speed = float(np.hypot(wind[0], wind[1]))
        error = abs(track_error)
        feas_track = self.feasibility(_cross(tangent, wind), float(wind @ tangent), airspeed,
                                      wind_speed)
        period = self.adapted_period(airspeed, wind_speed, ground_speed, error, curvature,
                                     feas_track)
        bound = self.track_error_bound(ground_speed, self.time_constant(period))
        theta = self.look_ahead_angle(min(error / bound, 1.0))
        towards = -math.copysign(1.0, track_error) * _left(tangent)
        bearing = math.cos(theta) * towards + math.sin(theta) * tangent
        if bearing_to_point is not None and float(tangent @ bearing) < float(
                tangent @ bearing_to_point):
            # Before the segment start, and the point is the shallower bearing: fly to it
            # as if on a track towards it.
            tangent, track_error, theta = bearing_to_point, 0.0, 0.0
            bearing = bearing_to_point
            feas_track = self.feasibility(_cross(tangent, wind), float(wind @ tangent),
                                          airspeed, wind_speed)
        proximity = math.sin(theta) ** 2
        feas = self.feasibility(_cross(bearing, wind), float(wind @ bearing), airspeed,
                                wind_speed)
        air_ref = self.air_velocity_ref(wind, bearing, airspeed)
        gain = self.p_gain(period)
        cross = _cross(air_vel, air_ref)
        if float(air_vel @ air_ref) < 0.0:  # beyond 90 deg: the largest demand
            feedback = gain * math.copysign(airspeed, cross)
        else:
            feedback = gain * cross / max(float(np.hypot(*air_ref)), EPSILON)
        ff = self.curvature_feed_forward(ground_vel, wind, tangent, airspeed, track_error,
                                         curvature)
        total = feedback + feas * feas_track * proximity * ff
        return NPFGOutput(total, ff, bearing, air_ref, feas, feas_track, track_error, bound,
                          proximity, period)

    @staticmethod
    def curvature_feed_forward(ground_vel: np.ndarray, wind: np.ndarray, tangent: np.ndarray,
                               airspeed: float, track_error: float, curvature: float) -> float:
        """Lateral acceleration that holds the concentric path through the aircraft, m/s^2."""
        denominator = max(1.0 - curvature * track_error, abs(curvature) * MIN_RADIUS)
        frame_curvature = curvature / max(denominator, EPSILON)
        along = max(float(ground_vel @ tangent), 0.0)
        air_along = math.sqrt(max(airspeed * airspeed - _cross(tangent, wind) ** 2, 0.0))
        ratio = 1.0 + float(wind @ tangent) / max(air_along, EPSILON)
        return airspeed * ratio * frame_curvature * along


class NPFGLaw:
    """NPFG as a :class:`~liepc_guidance.core.types.GuidanceLaw` (paper sign)."""

    h = math.nan
    """NPFG has no prediction interval; the guidance reports NaN."""

    def __init__(self, config: GuidanceConfig, params: NPFGParams | None = None) -> None:
        """Read the aircraft and NPFG parameters from the guidance ``config``."""
        self.model_name = config.model
        self.aircraft: ModelParams = config.params
        self.level_time = config.level_time
        self.params = params or NPFGParams.from_config(config)
        self.law = NPFG(self.params)
        self._progress = PathProgress()
        self.last: NPFGOutput | None = None

    def reset(self, t: float, h: float | None = None) -> None:
        """A new leg: forget the progress along the previous path (``h`` is unused)."""
        self._progress.reset()

    def switch_distance(self, ground_speed: float) -> float:
        """PX4's ``switchDistance(500)``: ``min(500 m, NPFG_SW_DST_MLT e_b)``, m.

        ``e_b`` is the last evaluation's bound, or the nominal one before the first.
        """
        if self.last is not None:
            bound = self.last.track_error_bound
        else:
            tc = self.law.time_constant(self.params.period)
            bound = self.law.track_error_bound(ground_speed, tc)
        return min(PX4_SWITCH_CAP, self.params.switch_distance_multiplier * bound)

    def switch_params(self, params: SwitchParams, ground_speed: float) -> SwitchParams:
        """The navigator's acceptance: ``max(acceptance, switch distance)``, no variable range."""
        return replace(params, variable_range=False, angle_scaled=False,
                       acceptance_radius=max(params.acceptance_radius,
                                             self.switch_distance(ground_speed)))

    def control(self, t: float, state: AircraftState, target: Target, ref: RefSample,
                dt: float, adaptive: bool) -> np.ndarray:
        """u = [tan phi, gamma rate] for the target (paper sign, rad/s)."""
        self.last = self.evaluate(target.track(), state)
        return np.array([bank_tangent(self.last.lateral_accel, self.aircraft),
                         altitude_rate(state, ref, dt, self.aircraft, self.model_name,
                                       self.level_time, self.params.altitude_time_constant,
                                       self.params.gamma_time_constant)])

    def evaluate(self, track: Track, state: AircraftState) -> NPFGOutput:
        """The law for ``track`` at the aircraft ``state``."""
        pos = np.asarray(state.full[:2], dtype=float)
        ground = ground_velocity(state, self.aircraft)
        psi = float(state.full[3])
        air = self.aircraft.speed * np.array([math.cos(psi), math.sin(psi)])
        wind = np.asarray(self.aircraft.wind, dtype=float)
        if isinstance(track, LineTrack):
            return self._segment(np.asarray(track.origin, float), np.asarray(track.waypoint, float),
                                 pos, ground, air, wind)
        if isinstance(track, CircleTrack):
            return self._circle(track, pos, ground, air, wind)
        if isinstance(track, PathTrack):
            s, _ = self._progress.nearest(track.path, pos)
            pose = track.path.pose(s)
            tangent = np.array([math.cos(pose.psi), math.sin(pose.psi)])
            error = _cross(tangent, pos - np.array([pose.x, pose.y]))
            return self.law.evaluate(ground, air, wind, tangent, error, pose.kappa)
        raise TypeError(f"NPFG cannot follow a {type(track).__name__}")

    def _segment(self, a: np.ndarray, b: np.ndarray, pos: np.ndarray, ground: np.ndarray,
                 air: np.ndarray, wind: np.ndarray) -> NPFGOutput:
        """PX4's ``navigateWaypoints`` for the segment A->B."""
        ab, a_air = b - a, pos - a
        if float(np.hypot(ab[0], ab[1])) < EPSILON:  # one point: fly straight to it
            return self.law.evaluate(ground, air, wind, _unit(-a_air), 0.0, 0.0)
        tangent = _unit(ab)
        b_air = pos - b
        if float(ab @ b_air) > 0.0:  # beyond B (missed): fly back to it, as L1 does
            return self.law.evaluate(ground, air, wind, _unit(-b_air, tangent), 0.0, 0.0)
        error = _cross(tangent, a_air)
        before = float(ab @ a_air) < 0.0
        to_a = _unit(-a_air, tangent) if before else None
        return self.law.evaluate(ground, air, wind, tangent, error, 0.0, to_a)

    def _circle(self, track: CircleTrack, pos: np.ndarray, ground: np.ndarray,
                air: np.ndarray, wind: np.ndarray) -> NPFGOutput:
        """PX4's ``navigateLoiter``."""
        radius = max(track.radius, MIN_RADIUS)
        offset = pos - np.asarray(track.center, dtype=float)
        dist = float(np.hypot(offset[0], offset[1]))
        # At the centre the closest point is undefined: take the direction of motion.
        radial = _unit(offset) if dist >= 0.1 else _unit(ground)
        tangent = track.direction * _left(radial)
        error = -track.direction * (dist - radius)
        return self.law.evaluate(ground, air, wind, tangent, error, track.direction / radius)

"""L1 guidance: the baseline the predictive controller is compared with.

Park, Deyst & How (2004), "A New Nonlinear Guidance Logic for Trajectory Tracking",
as flown by PX4 (``ecl_l1_pos_controller``) and ArduPlane (``AP_L1_Control``). Written
from the published equations; the flight-stack logic is reproduced in behaviour only.

Lateral law: the aircraft steers towards a reference point at distance ``L1`` ahead on
the path with the lateral acceleration

    a = K V_g^2 / L1 sin(eta),   L1 = zeta T V_g / pi,   K = 4 zeta^2

(``V_g`` ground speed, ``eta`` the angle from the ground velocity to the L1 line, ``T``
the period, ``zeta`` the damping; ``zeta = 1/sqrt 2`` gives Park's ``2 V^2/L1``), and
banks ``phi = atan(a / g)``, limited to the roll limit. Signs follow the paper: a
positive acceleration (and bank) turns left, psi increasing. Everything is computed in
the ENU plane; the mirror image of the flight stacks' NED formulas, with left-positive
acceleration and a counter-clockwise positive loiter direction, is the same law.

Targets:

* waypoint leg (:class:`~liepc_guidance.core.waypoint_reference.WaypointReference`): the straight
  segment from the previous waypoint A to the active one B, with the flight stacks'
  capture rules: far behind A (more than L1 from A, outside the +-135 deg cone ahead of
  it) fly to A; beyond B (B more than 100 deg off the track direction seen from the
  aircraft) fly to B; otherwise ``eta = eta1 + eta2`` with the cross-track term
  ``sin eta1 = xtrack / L1`` clamped to +-45 deg (the capture angle).
* circle loiter: the flight stacks' circle law (L1 capture towards the centre while
  outside and while it asks less turn, otherwise PD on the radial error and velocity with
  ``omega = 2 pi / T``, plus the centripetal term ``V_t^2 / max(R/2, R + e)``). Flying the
  wrong way round (tangential velocity against the loiter direction) the PD never turns
  towards the centre -- both stacks' rule -- and, beyond them, the capture law is not used
  either: at ``R = 1.05 R_min`` the capture towards the centre holds the aircraft on the
  circle going the wrong way (5.7x the Dubins capture bound); turning away from the centre
  reverses on the shortest (Dubins) loop. The reversal starts within L1 of the circle with
  the tangential velocity below -V/2 and lasts until it has the loiter's sign.
* race-track, figure-8, a continuous route and any other
  :class:`~liepc_guidance.core.references.SegmentPath` (no native L1 law): generalised L1.
  ``path_law="tangent"`` applies the straight-line law to the tangent of the nearest path
  point plus the curvature feed-forward ``V_g^2 kappa`` (how the circle law combines PD
  and centripetal terms); ``path_law="lookahead"`` steers towards the path point at
  distance L1 ahead (Park's original form, whose curvature term is implicit: on an arc it
  yields ``V^2/R``). Progress along the path is tracked so a figure-8's crossing cannot
  make the nearest point jump to the other branch.

Targets say what they are through ``Target.track()`` (a ``LineTrack``, ``CircleTrack`` or
``PathTrack``), not through their attributes.

Bank lag (beyond PX4's and ArduPlane's L1). With a first-order bank lag ``tau`` the L1
loop is locally stable for ``L1 / V > tau`` (the linearised loop,
tau s^3 + s^2 + K V/L1 s + K V^2/L1^2, by Routh), but the law asks for
several times the available turn rate at large errors (``K V / L1`` = 1.6 rad/s at
T = 6 s, V = 150 m/s, against 0.37 rad/s at 80 deg bank), so the saturated loop becomes a
bank-to-bank limit cycle after a capture: at T = 6 s and tau = 1 s the circle is flown with
hundreds of metres of error. Knowing ``tau`` (``GuidanceConfig.bank_lag``), the law raises
its period to NPFG's lower stability bound (Stastny, thesis 2020): ``pi tau / zeta`` on
lines, ``4 pi tau zeta`` on curved tracks (``l1_period_lb``; off, or ``tau = 0``, is the
stacks' L1).

Altitude (no TECS): ``gamma_cmd = clip(dz / (V T_z), +-gamma_max)`` and a gamma rate
``(gamma_cmd - gamma) / T_gamma`` bounded by the rate limit and by the gamma bound over
the next control period. The planar model holds level flight like the predictive law.

Waypoint switching (:meth:`L1Law.switch_params`, ``l1_switching``):

* ``px4``: PX4's L1 publishes ``switch_distance(500) = min(500 m, L1)`` as the position
  controller's acceptance radius and the navigator accepts a waypoint within
  ``max(NAV_ACC_RAD, that)``: at speed the L1 distance wins. PX4 checks it horizontally
  and the altitude separately (``NAV_FW_ALT_RAD``, 10 m); we keep the 3D distance
  (``SwitchParams.altitude_acceptance`` has PX4's check, but with it a climb waypoint
  orbited at R_min > L1 is never reached), so a waypoint counts as reached up to the
  switch distance below its altitude.
* ``arduplane``: ``turn_distance(WP_RADIUS, turn_angle) = min(WP_RADIUS, L1) *
  min(|turn|, 90 deg) / 90 deg`` with the turn angle between the legs; ``l1_wp_radius``
  is WP_RADIUS (0 = raised to the L1 distance, as users of fast aircraft do). ArduPlane
  checks the horizontal distance only and does not wait for the altitude; we keep the 3D
  distance, so a climb waypoint is still flown to its altitude.
* ``mission``: the mission's own rule (the paper's variable range), which separates the
  effect of the law from that of the switch.

The L1 distance in the switch rules is taken at the current ground speed, every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.path_progress import PathProgress
from liepc_guidance.core.references import (
    CircleTrack,
    LineTrack,
    PathTrack,
    RefSample,
    SegmentPath,
    Track,
)
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import AircraftState, GuidanceConfig, Target

CAPTURE_SINE = math.sqrt(0.5)
"""Largest |sin eta1| of the cross-track term: a 45 deg track capture angle."""

BEHIND_A_COS = -math.sqrt(0.5)
"""Along-track cosine below which the aircraft counts as behind A (+-135 deg cone)."""

BEYOND_B_ANGLE = math.radians(100.0)
"""Track-to-aircraft bearing seen from B below which B is behind the aircraft."""

REVERSAL_SINE = 0.5
"""A reversal starts when the tangential velocity is below -0.5 V (within 60 deg of the
wrong tangent): aiming at the centre during a capture from outside does not count."""

PX4_SWITCH_CAP = 500.0
"""PX4 asks the controller for ``switch_distance(500 m)``: the L1 distance, at most 500 m."""


@dataclass
class L1Params:
    """Parameters of the L1 baseline.

    Attributes:
        period: L1 period T, s (PX4 default 20 s, tuned for slow small aircraft).
        damping: L1 damping ratio zeta (PX4/ArduPlane default 0.75).
        path_law: ``tangent`` (tangent-line L1 + curvature feed-forward) or
            ``lookahead`` (L1 point on the path) for non-circular patterns.
        altitude_time_constant: T_z of the altitude law, s.
        gamma_time_constant: T_gamma of the flight-path-angle loop, s.
        bank_lag: known bank time constant tau, s, for the period lower bound (0 = none).
    """

    period: float = 20.0
    damping: float = 0.75
    path_law: str = "tangent"
    altitude_time_constant: float = 5.0
    gamma_time_constant: float = 0.5
    bank_lag: float = 0.0

    def __post_init__(self) -> None:
        """Reject values the law cannot use."""
        if not (self.period > 0 and math.isfinite(self.period)):
            raise ValueError(f"L1 period must be positive, got {self.period}")
        if not 0 < self.damping <= 2:
            raise ValueError(f"L1 damping must be in (0, 2], got {self.damping}")
        if self.path_law not in ("tangent", "lookahead"):
            raise ValueError(f"unknown L1 path law {self.path_law!r}")
        if not (self.altitude_time_constant > 0 and self.gamma_time_constant > 0):
            raise ValueError("altitude and gamma time constants must be positive")
        if not (self.bank_lag >= 0 and math.isfinite(self.bank_lag)):
            raise ValueError(f"L1 bank lag must be >= 0, got {self.bank_lag}")

    def effective_period(self, curved: bool) -> float:
        """T raised to NPFG's stability lower bound for the bank lag, s."""
        tau, zeta = self.bank_lag, self.damping
        bound = 4.0 * math.pi * tau * zeta if curved else math.pi * tau / zeta
        return max(self.period, bound)

    def distance(self, ground_speed: float, curved: bool = False) -> float:
        """L1 = zeta T V_g / pi, m (T the effective period)."""
        return self.damping * self.effective_period(curved) * ground_speed / math.pi

    @property
    def gain(self) -> float:
        """K = 4 zeta^2."""
        return 4.0 * self.damping**2


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    """z of a x b: positive when b points counter-clockwise (left) of a."""
    return float(a[0] * b[1] - a[1] * b[0])


def _angle_between(v: np.ndarray, d: np.ndarray) -> float:
    """Signed angle from v to d, rad (positive = d is to the left)."""
    return math.atan2(_cross(v, d), float(v @ d))


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.hypot(v[0], v[1]))
    return v / n if n > 1e-9 else np.array([1.0, 0.0])


@dataclass
class L1Config(GuidanceConfig):
    """A :class:`~liepc_guidance.core.types.GuidanceConfig` that selects the L1 law."""

    law: str = "l1"


class L1Law:
    """L1 guidance as a :class:`~liepc_guidance.core.types.GuidanceLaw` (paper sign).

    Built from a :class:`~liepc_guidance.core.types.GuidanceConfig` (``l1_*`` fields and
    ``bank_lag``), or from explicit ``params``.
    """

    h = math.nan
    """The L1 law has no prediction interval; the guidance reports NaN."""

    def __init__(self, config: GuidanceConfig, params: L1Params | None = None) -> None:
        """Read the aircraft and L1 parameters from the guidance ``config``."""
        self.model_name: str = config.model
        self.aircraft: ModelParams = config.params
        self.level_time: float = config.level_time
        lag = config.bank_lag if config.l1_period_lb else 0.0
        self.params = params or L1Params(period=config.l1_period, damping=config.l1_damping,
                                         path_law=config.l1_path_law, bank_lag=lag)
        self.switching: str = config.l1_switching
        self.wp_radius: float = config.l1_wp_radius or math.inf
        self._progress = PathProgress()
        self._reversing = False

    # -- GuidanceLaw ---------------------------------------------------------------------
    def reset(self, t: float, h: float | None = None) -> None:
        """A new leg: forget the progress along the previous path (``h`` is unused)."""
        self._progress.reset()
        self._reversing = False

    def switch_params(self, params: SwitchParams, ground_speed: float) -> SwitchParams:
        """The configured flight stack's switch rule (module docstring)."""
        if self.switching == "mission":
            return params
        l1 = self.params.distance(max(ground_speed, 0.1))
        if self.switching == "px4":
            return replace(params, variable_range=False, angle_scaled=False,
                           acceptance_radius=max(params.acceptance_radius,
                                                 min(PX4_SWITCH_CAP, l1)))
        # ArduPlane: the turn angle between the legs (not the approach course).
        return replace(params, variable_range=False, angle_scaled=True, approach_course=False,
                       acceptance_radius=min(self.wp_radius, l1))

    def control(self, t: float, state: AircraftState, target: Target, ref: RefSample,
                dt: float, adaptive: bool) -> np.ndarray:
        """u = [tan phi, gamma rate] for the target (paper sign, rad/s)."""
        pos = np.asarray(state.full[:2], dtype=float)
        vel = ground_velocity(state, self.aircraft)
        accel = self.lateral_acceleration(target.track(), pos, vel)
        return np.array([bank_tangent(accel, self.aircraft),
                         altitude_rate(state, ref, dt, self.aircraft, self.model_name,
                                       self.level_time, self.params.altitude_time_constant,
                                       self.params.gamma_time_constant)])

    # -- lateral laws --------------------------------------------------------------------
    def lateral_acceleration(self, track: Track, pos: np.ndarray, vel: np.ndarray) -> float:
        """Lateral acceleration demand for ``track``, m/s^2 (positive = left)."""
        if isinstance(track, LineTrack):
            return self.segment(np.asarray(track.origin, dtype=float),
                                np.asarray(track.waypoint, dtype=float), pos, vel)
        if isinstance(track, CircleTrack):
            return self.circle(np.asarray(track.center, dtype=float), track.radius,
                               track.direction, pos, vel)
        if isinstance(track, PathTrack):
            return self.along_path(track.path, pos, vel)
        raise TypeError(f"L1 cannot follow a {type(track).__name__}")

    def _l1(self, vel: np.ndarray, curved: bool = False) -> tuple[float, float]:
        speed = max(float(np.hypot(vel[0], vel[1])), 0.1)
        return speed, self.params.distance(speed, curved)

    def _accel(self, speed: float, l1: float, eta: float) -> float:
        eta = min(max(eta, -math.pi / 2), math.pi / 2)
        return self.params.gain * speed * speed / l1 * math.sin(eta)

    def segment(self, a: np.ndarray, b: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> float:
        """Straight-segment following from A to B with the capture rules."""
        speed, l1 = self._l1(vel)
        ab = b - a
        if float(np.hypot(ab[0], ab[1])) < 1e-6:
            ab = b - pos
        ab = _unit(ab)
        a_air = pos - a
        dist_a = float(np.hypot(a_air[0], a_air[1]))
        along = float(a_air @ ab)
        b_air = pos - b
        bearing_b = _angle_between(ab, _unit(b_air)) if np.any(b_air) else math.pi
        if dist_a > l1 and along / max(dist_a, 1.0) < BEHIND_A_COS:
            eta = _angle_between(vel, -_unit(a_air))          # far behind A: fly to A
        elif abs(bearing_b) < BEYOND_B_ANGLE:
            eta = _angle_between(vel, -_unit(b_air))          # B behind us: fly back to B
        else:
            eta = self._track_eta(ab, a_air, vel, l1)
        return self._accel(speed, l1, eta)

    @staticmethod
    def _track_eta(direction: np.ndarray, offset: np.ndarray, vel: np.ndarray,
                   l1: float) -> float:
        """eta1 + eta2 for the line through a point along ``direction``.

        ``offset`` is the aircraft position relative to a point of the line.
        """
        eta2 = _angle_between(vel, direction)
        xtrack = _cross(offset, direction)     # > 0: the aircraft is right of the line
        sine = min(max(xtrack / max(l1, 0.1), -CAPTURE_SINE), CAPTURE_SINE)
        return math.asin(sine) + eta2

    def circle(self, center: np.ndarray, radius: float, direction: float,
               pos: np.ndarray, vel: np.ndarray) -> float:
        """Circle loiter law; ``direction`` +1 counter-clockwise, -1 clockwise."""
        speed, l1 = self._l1(vel, curved=True)
        omega = 2.0 * math.pi / self.params.effective_period(curved=True)
        kx, kv = omega * omega, 2.0 * self.params.damping * omega
        c_air = pos - center
        unit = _unit(c_air)
        xtrack_vel = _cross(unit, vel)         # tangential velocity, ccw positive
        ltrack_vel = -float(vel @ unit)        # radial velocity towards the centre
        capture = self._accel(speed, l1, math.atan2(xtrack_vel, ltrack_vel))
        error = float(np.hypot(c_air[0], c_air[1])) - radius
        pd = error * kx - ltrack_vel * kv
        tangent = xtrack_vel * direction
        if tangent < 0.0:
            pd = max(pd, 0.0)                  # flying the wrong way: never turn inwards
        # Reversal: on the circle (within L1) and clearly against the loiter direction,
        # turn away from the centre until the tangential velocity has the loiter's sign;
        # the capture towards the centre would hold the aircraft on the circle the wrong
        # way round (module docstring).
        if tangent < -REVERSAL_SINE * speed and abs(error) < l1:
            self._reversing = True
        elif tangent >= 0.0:
            self._reversing = False
        centripetal = tangent * tangent / max(0.5 * radius, radius + error)
        on_circle = direction * (pd + centripetal)
        if error > 0.0 and not self._reversing and direction * capture < direction * on_circle:
            return capture
        return on_circle

    def along_path(self, path: SegmentPath, pos: np.ndarray, vel: np.ndarray) -> float:
        """Generalised L1 on a segment path (race-track, figure-8, route)."""
        s, dist = self._progress.nearest(path, pos)
        pose = path.pose(s)
        speed, l1 = self._l1(vel, curved=pose.kappa != 0.0)
        tangent = np.array([math.cos(pose.psi), math.sin(pose.psi)])
        if self.params.path_law == "tangent":
            eta = self._track_eta(tangent, pos - np.array([pose.x, pose.y]), vel, l1)
            return self._accel(speed, l1, eta) + speed * speed * pose.kappa
        point = self._lookahead(path, s, dist, pos, l1)
        return self._accel(speed, l1, _angle_between(vel, point - pos))

    @staticmethod
    def _lookahead(path: SegmentPath, s: float, dist: float, pos: np.ndarray,
                   l1: float) -> np.ndarray:
        """Path point ahead of ``s`` at distance L1 from the aircraft (nearest if farther)."""
        if dist >= l1:
            p = path.pose(s)
            return np.array([p.x, p.y])
        lo, hi = s, s + math.sqrt(l1 * l1 - dist * dist)
        # Arc length >= chord, so the point at distance L1 is at most L1 + dist ahead.
        for _ in range(8):
            p = path.pose(hi)
            if math.hypot(p.x - pos[0], p.y - pos[1]) >= l1:
                break
            lo, hi = hi, hi + 0.25 * l1
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            p = path.pose(mid)
            if math.hypot(p.x - pos[0], p.y - pos[1]) < l1:
                lo = mid
            else:
                hi = mid
        p = path.pose(hi)
        return np.array([p.x, p.y])


# -- shared by the baselines (L1, NPFG) -------------------------------------------------------
def bank_tangent(accel: float, params: ModelParams) -> float:
    """tan(phi) for a lateral acceleration (m/s^2): ``phi = atan(a / g)`` within the bank limit."""
    tan_max = math.tan(params.bank_max)
    return min(max(accel / params.gravity, -tan_max), tan_max)


def ground_velocity(state: AircraftState, params: ModelParams) -> np.ndarray:
    """Horizontal ground velocity, m/s: measured, else the air velocity from the heading."""
    if state.ground_velocity is not None:
        return np.asarray(state.ground_velocity[:2], dtype=float)
    psi, gamma = float(state.full[3]), float(state.full[4])
    v = params.speed * math.cos(gamma)
    return np.array([v * math.cos(psi), v * math.sin(psi)])


def altitude_rate(state: AircraftState, ref: RefSample, dt: float, p: ModelParams,
                  model_name: str, level_time: float, altitude_time_constant: float,
                  gamma_time_constant: float) -> float:
    """The baselines' altitude law (no TECS): gamma rate, rad/s (module docstring)."""
    gamma = float(state.full[4])
    if model_name == "planar" or not math.isfinite(float(ref.q[2])):
        rate = -gamma / level_time
    else:
        dz = float(ref.q[2]) - float(state.full[2])
        gamma_cmd = dz / (p.speed * altitude_time_constant)
        gamma_cmd = min(max(gamma_cmd, -p.gamma_max), p.gamma_max)
        rate = (gamma_cmd - gamma) / gamma_time_constant
    if dt > 0:  # keep gamma inside its bound over the next control period
        rate = min(max(rate, (-p.gamma_max - gamma) / dt), (p.gamma_max - gamma) / dt)
    # The rate bound last, so that it holds even when gamma starts outside its bound
    # (then gamma returns as fast as allowed, not in one period).
    return min(max(rate, -p.gamma_rate_max), p.gamma_rate_max)

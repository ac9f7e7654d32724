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

* waypoint leg (:class:`~liepc_guidance.core.references.WaypointReference`): the straight
  segment from the previous waypoint A to the active one B, with the flight stacks'
  capture rules: far behind A (more than L1 from A, outside the +-135 deg cone ahead of
  it) fly to A; beyond B (B more than 100 deg off the track direction seen from the
  aircraft) fly to B; otherwise ``eta = eta1 + eta2`` with the cross-track term
  ``sin eta1 = xtrack / L1`` clamped to +-45 deg (the capture angle).
* circle loiter: the circle law (L1 capture towards the centre while outside and while it
  asks less turn, otherwise PD on the radial error and velocity with
  ``omega = 2 pi / T``, plus the centripetal term ``V_t^2 / max(R/2, R + e)``).
* race-track, figure-8 and any other :class:`~liepc_guidance.core.references.SegmentPath`
  (no native L1 law): generalised L1. ``path_law="tangent"`` applies the straight-line
  law to the tangent of the nearest path point plus the curvature feed-forward
  ``V_g^2 kappa`` (how the circle law combines PD and centripetal terms);
  ``path_law="lookahead"`` steers towards the path point at distance L1 ahead (Park's
  original form, whose curvature term is implicit: on an arc it yields ``V^2/R``).
  Progress along the path is tracked so a figure-8's crossing cannot make the nearest
  point jump to the other branch.

Altitude (no TECS): ``gamma_cmd = clip(dz / (V T_z), +-gamma_max)`` and a gamma rate
``(gamma_cmd - gamma) / T_gamma`` bounded by the rate limit and by the gamma bound over
the next control period. The planar model holds level flight like the predictive law.

Waypoint switching (:meth:`L1Law.switch_params`): the acceptance radius becomes
``min(acceptance, L1)``, ArduPlane's ``turn_distance``; no variable-range anticipation.
With ``L1Config(l1_switching="mission")`` the law keeps the mission's own switching (the
paper's variable range), which separates the effect of the law from that of the switch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import RefSample, SegmentPath
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import GuidanceConfig

CAPTURE_SINE = math.sqrt(0.5)
"""Largest |sin eta1| of the cross-track term: a 45 deg track capture angle."""

BEHIND_A_COS = -math.sqrt(0.5)
"""Along-track cosine below which the aircraft counts as behind A (+-135 deg cone)."""

BEYOND_B_ANGLE = math.radians(100.0)
"""Track-to-aircraft bearing seen from B below which B is behind the aircraft."""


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
    """

    period: float = 20.0
    damping: float = 0.75
    path_law: str = "tangent"
    altitude_time_constant: float = 5.0
    gamma_time_constant: float = 0.5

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

    def distance(self, ground_speed: float) -> float:
        """L1 = zeta T V_g / pi, m."""
        return self.damping * self.period * ground_speed / math.pi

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
    """A :class:`~liepc_guidance.core.guidance.GuidanceConfig` with the L1-only options.

    Attributes:
        l1_path_law: see :class:`L1Params`.
        l1_switching: ``l1`` (switch at min(acceptance, L1)) or ``mission`` (the
            mission's own switching rule, e.g. the variable range).
    """

    law: str = "l1"
    l1_path_law: str = "tangent"
    l1_switching: str = "l1"

    def __post_init__(self) -> None:
        """Check the L1-only options."""
        if self.l1_switching not in ("l1", "mission"):
            raise ValueError(f"unknown L1 switching {self.l1_switching!r}")


class L1Law:
    """L1 guidance as a :class:`~liepc_guidance.core.guidance.GuidanceLaw` (paper sign).

    Built from a :class:`~liepc_guidance.core.guidance.GuidanceConfig` (``l1_period``,
    ``l1_damping`` and optional ``l1_path_law``), or from explicit ``params``.
    """

    h = math.nan
    """The L1 law has no prediction interval; the guidance reports NaN."""

    def __init__(self, config: GuidanceConfig, params: L1Params | None = None) -> None:
        """Read the aircraft and L1 parameters from the guidance ``config``."""
        self.model_name: str = config.model
        self.aircraft: ModelParams = config.params
        self.level_time: float = config.level_time
        self.params = params or L1Params(period=config.l1_period, damping=config.l1_damping,
                                         path_law=getattr(config, "l1_path_law", "tangent"))
        self.switching: str = getattr(config, "l1_switching", "l1")
        self._progress: float | None = None
        self._path: SegmentPath | None = None

    # -- GuidanceLaw ---------------------------------------------------------------------
    def reset(self, t: float, h: float | None = None) -> None:
        """A new leg: forget the progress along the previous path (``h`` is unused)."""
        self._progress = None
        self._path = None

    def switch_params(self, params: SwitchParams) -> SwitchParams:
        """ArduPlane's switching: at min(acceptance, L1), no variable range."""
        if self.switching == "mission":
            return params
        l1 = self.params.distance(self.aircraft.speed)
        return replace(params, variable_range=False,
                       acceptance_radius=min(params.acceptance_radius, l1))

    def control(self, t: float, state, target, ref: RefSample, dt: float,
                adaptive: bool) -> np.ndarray:
        """u = [tan phi, gamma rate] for the target (paper sign, rad/s)."""
        pos = np.asarray(state.full[:2], dtype=float)
        vel = self._ground_velocity(state)
        accel = self.lateral_acceleration(target, ref, pos, vel)
        tan_max = math.tan(self.aircraft.bank_max)
        tan_phi = min(max(accel / self.aircraft.gravity, -tan_max), tan_max)
        return np.array([tan_phi, self._gamma_rate(state, ref, dt)])

    # -- lateral laws --------------------------------------------------------------------
    def lateral_acceleration(self, target, ref: RefSample, pos: np.ndarray,
                             vel: np.ndarray) -> float:
        """Lateral acceleration demand for ``target``, m/s^2 (positive = left)."""
        if hasattr(target, "waypoint") and hasattr(target, "origin"):
            return self.segment(np.asarray(target.origin[:2], dtype=float),
                                np.asarray(target.waypoint[:2], dtype=float), pos, vel)
        path = getattr(target, "path", None)
        if isinstance(path, SegmentPath):
            circle = _as_circle(path)
            if circle is not None:
                return self.circle(*circle, pos, vel)
            return self.along_path(path, pos, vel)
        # Unknown target (e.g. a continuous route): fly to its reference point.
        point = np.asarray(ref.q[:2], dtype=float)
        return self.segment(pos, point, pos, vel)

    def _l1(self, vel: np.ndarray) -> tuple[float, float]:
        speed = max(float(np.hypot(vel[0], vel[1])), 0.1)
        return speed, self.params.distance(speed)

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
        speed, l1 = self._l1(vel)
        omega = 2.0 * math.pi / self.params.period
        kx, kv = omega * omega, 2.0 * self.params.damping * omega
        c_air = pos - center
        unit = _unit(c_air)
        xtrack_vel = _cross(unit, vel)         # tangential velocity, ccw positive
        ltrack_vel = -float(vel @ unit)        # radial velocity towards the centre
        capture = self._accel(speed, l1, math.atan2(xtrack_vel, ltrack_vel))
        error = float(np.hypot(c_air[0], c_air[1])) - radius
        pd = error * kx - ltrack_vel * kv
        tangent = xtrack_vel * direction
        if ltrack_vel < 0.0 and tangent < 0.0:
            pd = max(pd, 0.0)                  # flying the wrong way: never turn outwards
        centripetal = tangent * tangent / max(0.5 * radius, radius + error)
        on_circle = direction * (pd + centripetal)
        if error > 0.0 and direction * capture < direction * on_circle:
            return capture
        return on_circle

    def along_path(self, path: SegmentPath, pos: np.ndarray, vel: np.ndarray) -> float:
        """Generalised L1 on a segment path (race-track, figure-8)."""
        speed, l1 = self._l1(vel)
        s, dist = self._nearest(path, pos)
        pose = path.pose(s)
        tangent = np.array([math.cos(pose.psi), math.sin(pose.psi)])
        if self.params.path_law == "tangent":
            eta = self._track_eta(tangent, pos - np.array([pose.x, pose.y]), vel, l1)
            return self._accel(speed, l1, eta) + speed * speed * pose.kappa
        point = self._lookahead(path, s, dist, pos, l1)
        return self._accel(speed, l1, _angle_between(vel, point - pos))

    def _nearest(self, path: SegmentPath, pos: np.ndarray) -> tuple[float, float]:
        """Nearest path point, searched near the last one once the path is known."""
        if self._path is not path or self._progress is None:
            self._path = path
            s, d = path.nearest(float(pos[0]), float(pos[1]))
        else:
            s, d = _local_nearest(path, pos, self._progress)
        self._progress = s
        return s, d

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

    # -- altitude ------------------------------------------------------------------------
    def _gamma_rate(self, state, ref: RefSample, dt: float) -> float:
        p = self.aircraft
        gamma = float(state.full[4])
        if self.model_name == "planar" or not math.isfinite(float(ref.q[2])):
            rate = -gamma / self.level_time
        else:
            dz = float(ref.q[2]) - float(state.full[2])
            gamma_cmd = dz / (p.speed * self.params.altitude_time_constant)
            gamma_cmd = min(max(gamma_cmd, -p.gamma_max), p.gamma_max)
            rate = (gamma_cmd - gamma) / self.params.gamma_time_constant
        if dt > 0:  # keep gamma inside its bound over the next control period
            rate = min(max(rate, (-p.gamma_max - gamma) / dt), (p.gamma_max - gamma) / dt)
        # The rate bound last, so that it holds even when gamma starts outside its bound
        # (then gamma returns as fast as allowed, not in one period).
        return min(max(rate, -p.gamma_rate_max), p.gamma_rate_max)

    def _ground_velocity(self, state) -> np.ndarray:
        if state.ground_velocity is not None:
            return np.asarray(state.ground_velocity[:2], dtype=float)
        psi, gamma = float(state.full[3]), float(state.full[4])
        v = self.aircraft.speed * math.cos(gamma)
        return np.array([v * math.cos(psi), v * math.sin(psi)])


def _as_circle(path: SegmentPath) -> tuple[np.ndarray, float, float] | None:
    """(centre, radius, direction) if ``path`` is a single full-circle arc."""
    if len(path.segments) != 1 or path.segments[0].kappa == 0.0:
        return None
    seg = path.segments[0]
    r = 1.0 / seg.kappa
    center = np.array([seg.x0 - r * math.sin(seg.psi0), seg.y0 + r * math.cos(seg.psi0)])
    return center, abs(r), math.copysign(1.0, seg.kappa)


def _local_nearest(path: SegmentPath, pos: np.ndarray, last: float,
                   back: float = 100.0, ahead: float = 2000.0) -> tuple[float, float]:
    """Nearest point among the segments within [last - back, last + ahead] of the path."""
    best_s, best_d = last, math.inf
    length = path.length
    for start, seg in zip(path._starts, path.segments, strict=False):
        s, d = seg.nearest(float(pos[0]), float(pos[1]))
        cand = start + s
        delta = (cand - last) % length if path.closed else cand - last
        if path.closed and delta > length - back:
            delta -= length
        if -back <= delta <= ahead and d < best_d:
            best_s, best_d = last + delta, d
    if math.isinf(best_d):
        return path.nearest(float(pos[0]), float(pos[1]))
    if path.closed:
        best_s %= length
    return best_s, best_d

"""Bounded heading authority on waypoint legs: a carrot at a bounded look-ahead distance.

Why. With the paper's waypoint reference (a fixed point, q' = 0) the position error is the
whole distance to the waypoint, and the law's heading gain grows with it. Linearised
about the line of sight (bearing ``beta`` of the target relative to the heading, target
at distance ``L``), the law (METHOD.md eq. 13) with diagonal Q gives

    u = k beta,   k = (q_p a L + q_psi b) / (q_p a^2 + q_psi b^2 + r),
    a = g h^2 / 2  (L_G L_f of the lateral position times h^2/2),   b = h g / V,

with ``q_p`` the position weight, ``q_psi`` the heading weight and ``r`` the control
weight. Held for one control period ``dt`` the command turns the aircraft by
``dt g/V u``, and for a target far ahead beta shrinks by as much:

    beta[k+1] = (1 - K) beta[k],   K = dt g k / V.

The discrete loop is stable for K < 2 and free of sign alternation (no chatter) for
K <= 1; saturation only lowers the effective K. K grows linearly with L, which is the
chatter of issue 13 (K = 2 at L = D* = 2 V (a^2 + 1) / (g dt a) for the 3D weights).

What. The law tracks a *carrot* instead of the waypoint: the point of the leg (previous
waypoint -> waypoint) at distance ``L`` from the aircraft, ``L`` chosen so that
``K <= gain`` (:func:`lookahead_distance`; the point itself:
:func:`liepc_guidance.core.waypoint_reference.carrot`); within ``L`` of the waypoint the carrot is
the waypoint itself, i.e. the paper's law. Off the leg by more than ``L`` the carrot is
the point ``L`` towards the leg's nearest point. The distance to the carrot never
exceeds ``L``, so K never exceeds ``gain`` at any distance or speed.

Along the leg the carrot also closes the cross-track error: for a small offset y and
heading error psi from the leg, beta = -y/L - psi, and the linearised closed loop
``y'' + (g k / V) y' + (g k / L) y = 0``. Its damping ratio
``zeta = (g k / V) / (2 sqrt(g k / L))`` grows with L; a long carrot gives a fast
heading pole near ``-K/dt`` (far faster than any airframe rolls) and a slow
cross-track pole near ``-V/L``. The carrot is therefore also capped at the distance that
gives the damping ``zeta`` asked for (:func:`lookahead_distance`, ``damping``): with
``k = alpha L + beta``, ``g alpha L^2 + g beta L - 4 zeta^2 V^2 = 0``. At zeta = 1 both
poles sit at ``sqrt(g a / (a^2 + 1))`` for the position-dominated weights, a bandwidth
set by h alone (2.2 rad/s at h = 0.5 s, 0.8 rad/s at 1.75 s), and K = 2 zeta dt times
that -- far inside the discrete bound.

A slower heading pole. The turns want a long carrot (damping 2: a fly-by turn rolls out
onto a point far along the new leg; at damping 1 route_sharp's turns overshot 126 m
instead of 3 m), but at a given L the law's gain is ``k ~ L / a``, so the heading pole
``g k / V`` is fast: 4.2 rad/s for the paper aircraft at h = 1.35 s (L = 576 m; poles
-0.28 and -3.89 rad/s), a 66 deg bank for a 2 deg heading error, gone within a second.
For position-dominated weights ``L = sqrt(2) zeta V h`` and
``g k / V = 2 sqrt(2) zeta / h``: the same carrot with the law predicting over ``f h``
instead (:func:`carrot_lookahead`: the carrot chosen at h, the law at f h) has damping
``zeta / f`` and a heading pole ``f^2`` slower (f = 2: damping 1.01, poles -0.47 and
-0.58 rad/s, a 29 deg bank for the 2 deg). The step-gain bound holds at the law's own
interval. The fly-by turns still roll out with the leg's h: the factor is blended in
away from them (:class:`CarrotHorizon`).

Capturing the line. Near the turns (the factor 1) the damping 2 places the cross-track
pole at ``omega (zeta - sqrt(zeta^2 - 1))`` = 0.27 omega, ``omega = sqrt(2) / h``: for the
f16 (h = 4.5 s) 0.084 rad/s, a 12 s time constant, with no overshoot; a turn rolls out
onto its leg slowly and never crosses it. An aircraft that is *beside* its leg and heads
along it (a fly-by switch that came early, a start off the line) closes the offset at
that pace too: the JSBSim f16 took 36 s from 199 m beside its leg to within 20 m, NPFG
13 s. With ``carrot_line_damping`` (off by default; the f16's airframe file sets 1), once
the heading is within ``carrot_line_heading`` of the leg's course the damping bound is
that instead (blended back to ``carrot_damping`` at twice the
heading; :meth:`CarrotHorizon.damping`): at 1 a critically damped pair at omega near the
turns (and 0.5 at the factor 2 away from them), a carrot half as long, the capture 18.8 s.
The heading gate keeps the turns themselves (large heading errors) on the long carrot.
"""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.core.controller import Weights
from liepc_guidance.core.mission import LoiterLeg, WaypointLeg
from liepc_guidance.core.switching import WaypointSwitcher
from liepc_guidance.core.turnaround import turn_anticipation
from liepc_guidance.core.types import FlyableParams


def heading_gain(weights: Weights, psi_index: int, h: float, speed: float, gravity: float,
                 distance: float) -> float:
    """Linearised gain k = du/dbeta of the law for a target at ``distance`` (m), 1/rad.

    ``psi_index`` is the heading's index in the model state (its Q entry).
    """
    q = weights.q_diag(h, np.zeros(len(weights.q_coeff)))
    q_p, q_psi, r = float(q[0]), float(q[psi_index]), float(weights.r_diag[0])
    a = gravity * h * h / 2.0
    b = h * gravity / speed
    return (q_p * a * distance + q_psi * b) / (q_p * a * a + q_psi * b * b + r)


def step_gain(weights: Weights, psi_index: int, h: float, speed: float, gravity: float,
              distance: float, dt: float) -> float:
    """Per-update contraction K = dt g k / V of the heading loop (chatter-free iff <= 1)."""
    return dt * gravity / speed * heading_gain(weights, psi_index, h, speed, gravity, distance)


def lookahead_distance(weights: Weights, psi_index: int, h: float, speed: float,
                       gravity: float, dt: float, gain: float, damping: float = 0.0,
                       minimum: float = 1.0) -> float:
    """Carrot distance L (m): step gain K <= ``gain`` and damping <= ``damping``.

    Solves ``step_gain(L) = gain`` (linear in L) and, with ``damping > 0``, the damping
    equation of the module docstring; the smaller wins, at least ``minimum``.
    """
    if not gain > 0 or not dt > 0:
        raise ValueError(f"need gain > 0 and dt > 0, got {gain}, {dt}")
    q = weights.q_diag(h, np.zeros(len(weights.q_coeff)))
    q_p, q_psi, r = float(q[0]), float(q[psi_index]), float(weights.r_diag[0])
    a = gravity * h * h / 2.0
    b = h * gravity / speed
    if q_p == 0.0:
        return math.inf
    den = q_p * a * a + q_psi * b * b + r
    k_max = gain * speed / (dt * gravity)
    distance = (k_max * den - q_psi * b) / (q_p * a)
    if damping > 0.0:
        alpha, beta = q_p * a / den, q_psi * b / den
        root = math.sqrt((gravity * beta) ** 2 + 16.0 * gravity * alpha * (damping * speed) ** 2)
        distance = min(distance, (root - gravity * beta) / (2.0 * gravity * alpha))
    return max(distance, minimum)


CARROT_BLEND = 3.0
"""The law's h is the leg's own at a turn (the switch before the active waypoint, the
waypoint just left) and ``carrot_h_factor`` times it from this many R_min away, linear in
between (:meth:`CarrotHorizon.scale`; 1.2 km for the paper aircraft, about two carrots)."""


class CarrotHorizon:
    """How many times its h the law predicts over on a carrot leg (module docstring).

    One per guidance: it remembers the last switcher's turn points (every step asks
    again; they change only with the switcher's waypoint, radius, lead and flags).
    """

    def __init__(self) -> None:
        self._memo: tuple | None = None   # (switcher, key, turn points)

    def scale(self, flyable: FlyableParams, leg: WaypointLeg | LoiterLeg,
              switcher: WaypointSwitcher | None, position: list[float],
              on_plan: bool) -> float:
        """The factor on the leg's h at ``position`` (x, y, ...), m.

        ``carrot_h_factor`` on a waypoint leg flown to the carrot (``reference:
        waypoint``, a carrot gain) away from its turns: the fly-by turns roll out with the
        leg's h (at the factor 2 everywhere route_sharp_wind overshot 24.7 m instead of
        3.8 m, f16_route 80 m instead of 0); 1 on a planned turn (``on_plan``) and
        elsewhere. The blend distance is :data:`CARROT_BLEND` R_min.
        """
        factor = flyable.carrot_h_factor
        if (factor <= 1.0 or on_plan or switcher is None or switcher.done
                or not isinstance(leg, WaypointLeg) or leg.reference != "waypoint"
                or not flyable.carrot_gain > 0.0):
            return 1.0
        wx, wy, last, out = self._turn_points(switcher)
        x, y = position[0], position[1]
        near = math.hypot(wx - x, wy - y) - switcher.radius
        if last is not None:
            near = min(near, math.hypot(last[0] - x, last[1] - y) - out)
        blend = CARROT_BLEND * switcher.min_turn_radius
        return 1.0 + (factor - 1.0) * min(max(near / blend, 0.0), 1.0)

    def damping(self, flyable: FlyableParams, leg: WaypointLeg | LoiterLeg,
                switcher: WaypointSwitcher | None, heading: float, on_plan: bool) -> float:
        """The carrot's damping bound at ``heading`` (rad, ENU yaw) on ``leg``.

        ``carrot_damping`` in a turn; ``carrot_line_damping`` (when > 0) on a waypoint leg
        flown to the carrot whose course the heading is within ``carrot_line_heading`` of,
        linear back to ``carrot_damping`` at twice that (module docstring, "Capturing the
        line"). A planned turn (``on_plan``) keeps ``carrot_damping``.
        """
        turn, line = flyable.carrot_damping, flyable.carrot_line_damping
        if (not line > 0.0 or on_plan or switcher is None or switcher.done
                or not isinstance(leg, WaypointLeg) or leg.reference != "waypoint"):
            return turn
        band = flyable.carrot_line_heading
        start, end = switcher.previous, switcher.active
        course = math.atan2(float(end[1] - start[1]), float(end[0] - start[0]))
        error = abs(math.remainder(heading - course, math.tau))
        share = min(max(2.0 - error / band, 0.0), 1.0) if band > 0.0 else 0.0
        return turn + (line - turn) * share

    def _turn_points(self, switcher: WaypointSwitcher) -> tuple[float, float, tuple | None,
                                                                 float]:
        """(active x, y; the waypoint just left (x, y) or None; its fly-by roll-out, m).

        A fly-by turn rolls out as far after its waypoint as it began before it (its
        anticipation and the switch lead); a fly-over one was flown on a plan (0). Plain
        floats, remembered while the switcher's waypoint, radius and lead stay the same.
        """
        key = (switcher.index, switcher.turn_radius, switcher.lead_distance,
               switcher.fly_over)
        memo = self._memo
        if memo is not None and memo[0] is switcher and memo[1] == key:
            return memo[2]
        i, wp = switcher.index, switcher.active
        last, out = None, 0.0
        if i > 0:
            prev = switcher.previous
            last = (float(prev[0]), float(prev[1]))
            if not switcher.fly_over[i - 1]:
                out = switcher.lead_distance + turn_anticipation(
                    switcher.origin if i == 1 else switcher.waypoints[i - 2], prev, wp,
                    switcher.turn_radius)
        value = (float(wp[0]), float(wp[1]), last, out)
        self._memo = (switcher, key, value)
        return value


def carrot_lookahead(weights: Weights, psi_index: int, h: float, h_factor: float,
                     speed: float, gravity: float, dt: float, gain: float,
                     damping: float) -> float:
    """Carrot distance (m) for a law predicting over ``h`` (s), ``h_factor`` times the leg's.

    The damping bound at the leg's interval ``h / h_factor``, the step-gain bound at ``h``
    (module docstring, "A slower heading pole"); ``h_factor`` <= 1: :func:`lookahead_distance`.
    """
    if h_factor <= 1.0:
        return lookahead_distance(weights, psi_index, h, speed, gravity, dt, gain, damping)
    stable = lookahead_distance(weights, psi_index, h, speed, gravity, dt, gain)
    if not damping > 0.0:
        return stable
    return min(stable, lookahead_distance(weights, psi_index, h / h_factor, speed, gravity,
                                          dt, gain, damping))


STEP_BOUND_MARGIN = 1e-9
"""Relative error allowed for each term of :func:`step_bound_floor` and for the damping
bound it is compared with: far above the few ulps by which the floats of either bound can
differ from their exact values, so a floor above the damping bound means ``min`` of the
floats picks the damping bound's."""


def step_bound_floor(weights: Weights, psi_index: int, h: float, speed: float,
                     gravity: float, dt: float, gain: float) -> float:
    """A lower bound (m) of the step-gain bound ``lookahead_distance(h, damping=0)``.

    That bound's distance ``(k_max den - q_psi b) / (q_p a)`` is
    ``k_max a + k_max (q_psi b^2 + r) / (q_p a) - q_psi b / (q_p a)``; the middle term is
    >= 0 and left out, the others are closed forms in h (``k_max a = gain V h^2 / (2 dt)``;
    Q at zero error, as :func:`lookahead_distance` takes it), each moved against the bound
    by :data:`STEP_BOUND_MARGIN`. -inf without a position weight.
    """
    c_p, c_psi = _zero_error_weight(weights, 0), _zero_error_weight(weights, psi_index)
    if not c_p > 0.0:
        return -math.inf
    power = float(weights.q_h_power[psi_index]) - float(weights.q_h_power[0]) - 1.0
    reach = gain * speed * h * h / (2.0 * dt)            # k_max a
    heading = 2.0 * c_psi / (c_p * speed) * h ** power   # q_psi b / (q_p a)
    return reach * (1.0 - STEP_BOUND_MARGIN) - heading * (1.0 + STEP_BOUND_MARGIN)


def _zero_error_weight(weights: Weights, i: int) -> float:
    """Q_ii's coefficient at zero error (its h power aside): ``q_coeff_i / eps^s_i``."""
    return float(weights.q_coeff[i]) / weights.eps ** float(weights.q_error_power[i])


class CarrotDistance:
    """:func:`carrot_lookahead` remembered, computed again only when an input that matters changes.

    The same floats; one per law.
    Away from the turns and at them h and ``h_factor`` stay the same from step to step.
    In the blend between (:data:`CARROT_BLEND`) they change every step (h is the leg's
    times the factor), but the carrot is the damping bound at the leg's interval
    ``h / h_factor`` unless the step-gain bound at h is smaller; when
    :func:`step_bound_floor` shows it is not (it is several times larger for the paper
    aircraft), only the damping bound is needed, and it is kept by its own inputs.
    """

    def __init__(self, weights: Weights, psi_index: int) -> None:
        """The law's weights and the heading's index in its state."""
        self._weights, self._psi = weights, psi_index
        self._key: tuple | None = None
        self._value = 0.0
        self._damped: dict[tuple, float] = {}   # the damping bound by (leg h, ...)

    def distance(self, h: float, h_factor: float, speed: float, gravity: float, dt: float,
                 gain: float, damping: float) -> float:
        """``carrot_lookahead(weights, psi_index, h, h_factor, ...)``, m."""
        key = (h, h_factor, speed, gravity, dt, gain, damping)
        if key != self._key:
            self._key = key
            self._value = self._compute(*key)
        return self._value

    def _compute(self, h: float, h_factor: float, speed: float, gravity: float, dt: float,
                 gain: float, damping: float) -> float:
        w, psi = self._weights, self._psi
        if h_factor <= 1.0 or not damping > 0.0:
            return carrot_lookahead(w, psi, h, h_factor, speed, gravity, dt, gain, damping)
        leg_h = h / h_factor
        key = (leg_h, speed, gravity, dt, gain, damping)
        damped = self._damped.get(key)
        if damped is None:
            if len(self._damped) >= 8:   # a few leg h's (and their ulps) at a time
                self._damped.clear()
            damped = lookahead_distance(w, psi, leg_h, speed, gravity, dt, gain, damping)
            self._damped[key] = damped
        floor = step_bound_floor(w, psi, h, speed, gravity, dt, gain)
        if floor > damped * (1.0 + STEP_BOUND_MARGIN):
            return damped   # min(stable, damped) of carrot_lookahead: damped
        return min(lookahead_distance(w, psi, h, speed, gravity, dt, gain), damped)


def cross_track_loop(weights: Weights, psi_index: int, h: float, speed: float,
                     gravity: float, distance: float) -> tuple[float, float]:
    """(natural frequency rad/s, damping ratio) of the linearised carrot loop at L."""
    k = heading_gain(weights, psi_index, h, speed, gravity, distance)
    omega = math.sqrt(gravity * k / distance)
    return omega, gravity * k / speed / (2.0 * omega)

"""How a loiter leg is entered: the pattern flown, the join's radius, roll limits and start.

:func:`start_loiter` builds a leg's :class:`~liepc_guidance.core.references.LoiterReference`
and plans its entry (``LoiterReference.start``): the pattern with its curvature ramps for a
lagging bank, the Dubins join at ``join_radius_factor`` ground turn radii (R_min widened by
the estimated wind, with turn planning), costed with the airframe's roll rate
(``dubins.flyable_join``; with a real roll lag too it may end on a curvature ramp onto
the pattern, ``core.join_ramp``), and planned from where the aircraft is or, with
``join_lead_factor`` > 0, from its led pose: the pose after ``join_lead_factor * tau`` of
flight on the estimated bank (``estimation.lead_state``), where the law's led state is when
the leg starts. The law flies that led state, so a join planned from the aircraft's own
pose has its first curvature step ``V tau`` behind the led state, which then starts off the
join (the c172x on JSBSim: 25.3 s to capture its loiter from the centre at R_min, 24.2 s
from the led pose; docs/GUIDANCE.md). With a real roll lag and no roll-rate limit the
join's radius is chosen per join by what the lag costs it (``core.join_lag``).

:func:`follow_loiter` runs every step of the leg: once the join's first turn is flown it
plans the rest of the join again from the led pose (the airframe leaves the plan there:
its roll-in and its turn at the bank limit are not what the plan assumed; the f16 was
80 m outside its join after the first arc), then every roll time constant while enough
of the join is left (``JOIN_REPLAN_LAGS``: its roll-out is not what the plan assumed
either), and after the join it trims the cross-track (``core.loiter_trim``) and, where the airframe
file asks, the bank sent (``core.bank_trim``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liepc_guidance.core.bank_command import BankCommand
from liepc_guidance.core.dubins import RollLimits
from liepc_guidance.core.estimation import lead_state
from liepc_guidance.core.join_lag import JOIN_LAG_FACTORS, lagged_join, path_pieces
from liepc_guidance.core.loiter_trim import LoiterTrim, pattern_error
from liepc_guidance.core.mission import LoiterLeg
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import LoiterReference, SegmentPath
from liepc_guidance.core.types import AircraftState, FlyableParams

JOIN_REPLAN_LAGS = 1.0
"""After its first replan the rest of the join is planned again every this many roll time
constants (the law's lag lead; none without one) while that much of it is left. The f16 on
JSBSim rolls out of its 70 deg first turn below its command (31 deg flown at 44 deg
commanded) and drifted 29 m outside the wide arc it was replanned onto: capture from the
centre 38.52 -> 37.78 s, from 1000 m outside heading along the circle 33.34 -> 22.90 s
(docs/GUIDANCE.md)."""

JOIN_REPLAN_OFF_M = 10.0
"""The later replans only when the aircraft is more than this far from the join, m (half
the bench's 20 m capture band): an airframe that follows its plan keeps it. Replanned
whatever the distance, the c172x (every 0.99 s) gained nothing, and its turbulence loiter's
steady XT went 0.380 -> 0.446 m (L1: 0.420); at 10 m it keeps 0.380 m and the f16 its
37.78 s (JSBSim goals at 0 / 2 / 5 / 8 / 10 / 15 m: docs/GUIDANCE.md)."""


JOIN_STEP_EVALUATIONS = 12
"""Evaluations of a join replan's scans a control step runs at most, and then the one it is
in (core.search_steps; ``dubins_scan.bound_evaluations``: a 360-pose bound counts 13, a
pose planned exactly 1): a replan (two scans, 2.7-5 ms CPU in one step) takes 2-3 steps,
about 2 ms each; the join is flown meanwhile."""


def loiter_pattern(leg: LoiterLeg, fly: FlyableParams, bank_lag: float,
                   speed: float) -> SegmentPath:
    """The loiter pattern flown: with curvature ramps for a lagging bank (if on)."""
    ramp = fly.ramp_lag_factor * bank_lag * speed
    if ramp > 0.0 and leg.pattern != "circle":
        try:
            return leg.path(ramp)
        except ValueError:
            pass  # straights too short for the ramps: the nominal pattern
    return leg.path()


def join_roll_limits(fly: FlyableParams, params: ModelParams) -> RollLimits | None:
    """The airframe's roll limits for the loiter join (turn planning and a rate limit)."""
    if not fly.turn_planning or fly.bank_rate_max <= 0:
        return None
    return RollLimits(params.speed, params.gravity, fly.bank_rate_max, fly.join_drift_share)


def join_pose(state: AircraftState, fly: FlyableParams, params: ModelParams, bank: float,
              lead: float) -> tuple[float, float, float]:
    """(x, y, psi) the join is planned from: the aircraft's, or its led pose.

    ``bank``: the estimated bank, rad; ``lead``: the law's lag lead, s (0 = none: the
    aircraft's own pose whatever ``join_lead_factor``).
    """
    full = state.full
    if fly.join_lead_factor > 0.0 and lead > 0.0:
        full = lead_state(full, params, bank, fly.join_lead_factor * lead)
    return float(full[0]), float(full[1]), float(full[3])


def start_loiter(leg: LoiterLeg, t: float, pose: tuple[float, float, float],
                 fly: FlyableParams, params: ModelParams, bank_lag: float,
                 ground_turn_radius: float, virtual_lag: bool = False) -> LoiterReference:
    """The leg's reference, its entry planned at ``t`` from ``pose`` (:func:`join_pose`).

    ``ground_turn_radius``: R_min in the estimated wind, m (the join's radius with turn
    planning; at 1.1 R_min a 10 m/s wind, 1.14 R_min, made the plain R_min join
    unflyable). A real ``bank_lag`` without a roll-rate limit chooses the join's radius
    per join (``core.join_lag``); not ``virtual_lag`` (``FlyableParams.command_lag``: its
    lead is exact; costed, calm loiter_outside and figure8 captured 0.2 s later).
    """
    ref = LoiterReference(loiter_pattern(leg, fly, bank_lag, params.speed), leg.altitude,
                          params.speed, entry=leg.entry, phase=leg.phase,
                          join_radius_factor=fly.join_radius_factor,
                          roll=join_roll_limits(fly, params),
                          ramp_lag=0.0 if virtual_lag else bank_lag)
    join = ground_turn_radius if fly.turn_planning else params.min_turn_radius
    ref.start(t, pose, join)
    if ref.join is not None and ref.roll is None and bank_lag > 0.0 and not virtual_lag:
        rho = fly.join_radius_factor * join
        joins = [(ref.join, ref.join_end_kappa)] + [ref.plain_join(pose, f * rho)
                                                    for f in JOIN_LAG_FACTORS[1:]]
        best = lagged_join([(path_pieces(path), k) for path, k in joins], params.speed,
                           params.bank_max, join, bank_lag)
        ref.use_join(joins[best][0])
    return ref


@dataclass(frozen=True)
class LoiterTrims:
    """The trims :func:`follow_loiter` runs after the join (one per guidance).

    ``cross_track``: the integral trim of the standing cross-track error (None: off);
    ``command``: the bank command, whose bank trim (``core.bank_trim``, if any) scales the
    bank sent from the step it is first updated, once the cross-track trim has armed.
    """

    cross_track: LoiterTrim | None
    command: BankCommand


def follow_loiter(ref: LoiterReference, trims: LoiterTrims, state: AircraftState, dt: float,
                  fly: FlyableParams, params: ModelParams, bank: float, lead: float,
                  ground_turn_radius: float) -> None:
    """One step of a loiter leg: the join replanned, then the trims (module doc).

    ``bank``: the estimated bank, rad; ``lead``: the law's lag lead, s;
    ``ground_turn_radius``: R_min in the estimated wind, m (as :func:`start_loiter`).
    """
    x, y = state.values()[:2]
    if ref.join is not None:
        if ref.replanning:
            ref.run_replan(dt, JOIN_STEP_EVALUATIONS)
        elif ref.replan_due((x, y), dt, JOIN_REPLAN_LAGS * lead, JOIN_REPLAN_OFF_M):
            kappa = params.gravity * math.tan(bank) / (params.speed * params.speed)
            radius = ground_turn_radius if fly.turn_planning else params.min_turn_radius
            ref.start_replan(join_pose(state, fly, params, bank, lead), radius, kappa)
            if ref.replanning:
                ref.run_replan(0.0, JOIN_STEP_EVALUATIONS)
        return
    trim = trims.cross_track
    if trim is not None:
        error, feed_forward = pattern_error(ref.path, x, y, params.speed, params.gravity)
        ref.offset = trim.update(dt, error, trims.command.saturated(),
                                 trim.steady_turn(bank, feed_forward))
    if trim is None or trim.armed:
        trims.command.update_trim(dt, state.values()[3], params)

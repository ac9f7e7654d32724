"""Curvature ramps between straights and turns (core/clothoid.py, pattern_path transition)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liepc_guidance.core.clothoid import (
    TRANSITION_STEPS,
    fillet_moves,
    transition_moves,
    transition_offsets,
)
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import SegmentPath, pattern_path
from liepc_guidance.core.route_geometry import RouteParams, build_route
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly, loiter_quality, quality

R = 500.0


def _points(path: SegmentPath, step: float = 2.0) -> np.ndarray:
    return np.array([(p.x, p.y) for p in (path.pose(s) for s in
                                         np.arange(0.0, path.length, step))])


@pytest.mark.parametrize("length", [150.0, 300.0, 600.0])
def test_ramp_offsets_match_the_integrated_staircase(length):
    ramp = SegmentPath(0.0, 0.0, 0.0, transition_moves(R, length, 1.0), closed=False)
    end = ramp.pose(ramp.length)
    along, across, turn = transition_offsets(R, length)
    assert ramp.length == pytest.approx(length)
    # A clothoid turns L / 2R; the staircase of mid-value curvatures exactly as much.
    assert turn == pytest.approx(length / (2 * R)) and end.psi == pytest.approx(turn)
    assert (end.x - R * math.sin(turn), end.y + R * math.cos(turn)) == pytest.approx(
        (along, across), abs=1e-9)
    # The circle moves off the straight by about the clothoid's shift L^2 / 24 R.
    assert across - R == pytest.approx(length ** 2 / (24 * R), rel=0.05)


@pytest.mark.parametrize("pattern", ["racetrack", "figure8"])
@pytest.mark.parametrize("clockwise", [False, True])
def test_ramped_patterns_close_and_step_curvature_by_an_eighth(pattern, clockwise):
    ramp = 300.0
    path = pattern_path(pattern, (100.0, -40.0), R, 3000.0, 0.4, clockwise, ramp)
    first, last = path.segments[0], path.segments[-1]
    end = last.pose(last.length)
    assert math.hypot(end.x - first.x0, end.y - first.y0) < 1e-6
    assert abs(math.remainder(end.psi - first.psi0, 2 * math.pi)) < 1e-9
    kappas = [seg.kappa for seg in path.segments]
    steps = np.abs(np.diff(kappas + kappas[:1]))
    assert steps.max() <= 1.0 / (TRANSITION_STEPS * R) + 1e-12
    assert max(abs(k) for k in kappas) == pytest.approx(1.0 / R)  # never tighter than R
    # Within the ramp's shift of the nominal pattern (brute force over both paths).
    nominal = _points(pattern_path(pattern, (100.0, -40.0), R, 3000.0, 0.4, clockwise))
    ramped = _points(path)
    shift = transition_offsets(R, ramp)[1] - R
    d = np.min(np.hypot(*(ramped[:, None, :] - nominal[None, ::4, :]).transpose(2, 0, 1)),
               axis=1)
    assert d.max() <= shift + 4.0


def test_without_ramps_the_patterns_are_the_nominal_ones():
    for pattern in ("racetrack", "figure8"):
        a = pattern_path(pattern, (0.0, 0.0), R, 3000.0, 0.0, False)
        assert all(seg.kappa in (0.0, 1.0 / R) or abs(seg.kappa) == 1.0 / R
                   for seg in a.segments)
        assert len(a.segments) == 5 if pattern == "figure8" else 4


def test_a_tight_race_track_with_bank_lag_holds_its_path():
    # R = 1.24 R_min, 0.5 s lag: the curvature steps cost 32 m; the ramps hold <= 20 m.
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    scenario = scenarios.select(["racetrack_tight_lag"])[0]
    mission, result, _ = fly(scenario, best)
    q = loiter_quality(mission, result)
    assert q["xt_max_second_half_m"] <= 20.0


@pytest.mark.parametrize("sweep", [0.1, -0.5, 1.6, -2.6])
@pytest.mark.parametrize("ramp", [0.0, 150.0, 300.0])
def test_a_fillet_ends_on_the_leg_out_at_its_tangent_length(sweep, ramp):
    # Route fillets (core/route_geometry.py): from (0, 0) heading +x, the straights meet at
    # (T, 0); a symmetric fillet ends T along the leg out, on its course.
    moves, tangent = fillet_moves(R, sweep, ramp)
    path = SegmentPath(0.0, 0.0, 0.0, [m for m in moves if abs(m[2]) > 0.0], closed=False)
    end = path.pose(path.length)
    assert end.psi == pytest.approx(sweep, abs=1e-12)
    assert (end.x, end.y) == pytest.approx(
        (tangent * (1.0 + math.cos(sweep)), tangent * math.sin(sweep)), abs=1e-6)
    kappas = np.array([0.0] + [seg.kappa for seg in path.segments] + [0.0])
    assert np.all(np.abs(kappas) <= 1.0 / R + 1e-15)   # never tighter than the radius
    if ramp == 0.0:
        assert tangent == pytest.approx(R * math.tan(abs(sweep) / 2))
    else:   # the curvature steps by at most an eighth of the turn's, also at both ends
        assert np.max(np.abs(np.diff(kappas))) <= 1.0 / (TRANSITION_STEPS * R) + 1e-12
        # a turn too short for two ramps and an arc keeps the ramps' curvature rate
        rate = (1.0 / R) / ramp
        assert np.max(np.abs(np.diff(kappas)) / (ramp / TRANSITION_STEPS)) <= rate * (1 + 1e-9)


@pytest.mark.parametrize("ramp", [0.0, 300.0])
def test_a_fillet_without_a_turn_is_nothing(ramp):
    # Collinear waypoints: no turn, so no ramp either (the ramped branch divided by the
    # turn's ramp length, 0: liepc-bench's kinematic run raised ZeroDivisionError).
    moves, tangent = fillet_moves(R, 0.0, ramp)
    assert tangent == 0.0 and all(m[2] == 0.0 for m in moves)


def test_a_route_through_collinear_waypoints_with_bank_lag_is_built():
    wps = np.array([[1000.0, 0.0, 0.0], [2000.0, 0.0, 0.0], [2000.0, 1500.0, 0.0]])
    geometry = build_route(np.zeros(4), wps, ModelParams(), SwitchParams(),
                           route=RouteParams(transition=300.0))
    assert geometry.unserved == [] and geometry.path.length > 3500.0


def test_a_route_with_bank_lag_holds_the_leg_after_each_turn():
    # route_sharp_wind (8 + 6 m/s wind, 0.5 s lag) on reference: route: the fillets'
    # curvature steps swung 49.2 m beyond the next leg; ramped fillets 5.2 m (GUIDANCE.md).
    route = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_route")
    q = quality(scenarios.select(["route_sharp_wind"])[0], route)
    assert q["waypoints_reached"] == q["waypoints_total"]
    assert q["overshoot_max_m"] <= 10.0

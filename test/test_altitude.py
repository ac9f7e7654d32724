"""The altitude channel's conditioning (core/altitude.py): the way back, the climb arrival.

Checks the turn-then-straight length against a brute-force turtle, the wind iteration's
fixed point, the arrival's decisions on a synthetic climb, and closed loops: climb_3d
finishes within 1.2x its climb bound (88.84 s = 1.22x without the arrival timing) and a
route leg climbs at the law's climb fraction.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.altitude import (
    ClimbArrival,
    climb_band,
    clip_climb,
    return_length,
    return_time,
)
from liepc_guidance.core.guidance import REFERENCE_WIND_TIME, Guidance
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import RefSample
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly, quality
from liepc_guidance.tools.bench.ratios import scenario_bound


def _turtle_return(x: float, y: float, psi: float, wx: float, wy: float, radius: float,
                   side: float, step: float = 0.05) -> float:
    """Brute force: turn at ``radius`` to ``side`` until heading at the point, then fly."""
    travelled = 0.0
    for _ in range(int(4 * math.pi * radius / step)):
        bearing = math.atan2(wy - y, wx - x)
        error = math.remainder(bearing - psi, 2 * math.pi)
        if abs(error) < step / radius:
            return travelled + math.hypot(wx - x, wy - y)
        psi += side * step / radius
        x += step * math.cos(psi)
        y += step * math.sin(psi)
        travelled += step
    raise AssertionError("never headed at the point")


@pytest.mark.parametrize("point", [(-600.0, 30.0), (-600.0, -30.0), (200.0, 900.0),
                                   (1500.0, -2000.0), (100.0, 5.0)])
def test_the_way_back_is_the_turn_then_the_straight(point):
    wx, wy = point
    radius = 400.0
    cross = wy  # heading east from the origin: the point's side is the sign of y
    expected = _turtle_return(0.0, 0.0, 0.0, wx, wy, radius, 1.0 if cross >= 0 else -1.0)
    assert return_length(0.0, 0.0, 0.0, wx, wy, radius) == pytest.approx(expected, abs=1.0)


def test_a_point_inside_the_turn_circle_is_reached_turning_the_other_way():
    # 100 m to the left and 50 m ahead is inside the left circle (radius 400 m).
    expected = _turtle_return(0.0, 0.0, 0.0, 50.0, 100.0, 400.0, -1.0)
    assert return_length(0.0, 0.0, 0.0, 50.0, 100.0, 400.0) == pytest.approx(expected, abs=1.0)


def test_the_way_back_in_wind_is_flown_to_where_the_point_has_drifted():
    wind = (6.0, 8.0)
    t = return_time(500.0, 0.0, 0.0, 0.0, 0.0, 400.0, 150.0, wind)
    drifted = return_length(500.0, 0.0, 0.0, -wind[0] * t, -wind[1] * t, 400.0) / 150.0
    assert t == pytest.approx(drifted, rel=1e-3)
    assert t != pytest.approx(return_time(500.0, 0.0, 0.0, 0.0, 0.0, 400.0, 150.0), rel=1e-3)


def test_the_climb_clip_bounds_the_altitude_error_the_law_sees():
    params = ModelParams()
    band = climb_band(0.9, 2.0, params)
    assert band == pytest.approx(0.9 * 2.0 * params.speed * params.gamma_max)
    ref = RefSample(np.array([[0.0, 0.0, 1000.0, 0.0, 0.0], [0.0] * 5, [0.0] * 5]))
    assert clip_climb(ref, 100.0, band).derivs[0, 2] == pytest.approx(100.0 + band)
    ref = RefSample(np.array([[0.0, 0.0, 110.0, 0.0, 0.0], [0.0] * 5, [0.0] * 5]))
    assert clip_climb(ref, 100.0, band).derivs[0, 2] == 110.0


def _arrival() -> ClimbArrival:
    arrival = ClimbArrival.for_waypoint(ModelParams(), 0.9, 50.0)
    arrival.turn_radius = 400.0
    return arrival


def test_a_level_waypoint_is_never_flown_past():
    arrival = _arrival()
    waypoint = (0.0, 0.0, 100.0)
    for x in (-100.0, -10.0, 10.0, 100.0, 300.0):  # passing it eastbound at its altitude
        assert not arrival.hold(x / 150.0, [x, 0.0, 100.0], 0.0, waypoint)
    assert not arrival.inbound


def test_the_last_loop_is_stretched_until_the_way_back_takes_the_rest_of_the_climb():
    arrival = _arrival()
    waypoint = (0.0, 0.0, 1000.0)
    speed = 150.0
    # Eastbound over the waypoint 400 m low: the way back from just past it is about
    # 17 s, the climb about 31 s: one stretched loop instead of two minimal ones (33 s).
    z0 = 600.0
    climb = arrival.climb_time(z0, waypoint[2])
    assert not arrival.hold(0.0, [-20.0, 0.0, z0], 0.0, waypoint)
    held, t = [], 0.0
    while t < 60.0:
        t += 0.1
        x, z = 10.0 + speed * t, z0 + arrival.climb_rate * t
        held.append(arrival.hold(t, [x, 0.0, z], 0.0, waypoint))
        if not held[-1]:
            break
    assert held[0] and not held[-1]
    back = return_time(x, 0.0, 0.0, 0.0, 0.0, 400.0, speed)
    minimal = return_time(10.0, 0.0, 0.0, 0.0, 0.0, 400.0, speed)
    assert minimal < climb < 2 * minimal  # the old flight flew two minimal loops
    assert t + back == pytest.approx(climb, abs=0.2)  # over it as the altitude comes in reach
    assert arrival.inbound  # turning back: no teardrop on the way


def test_whole_minimal_loops_are_kept_for_later_and_only_the_rest_stretches_this_one():
    arrival = _arrival()
    waypoint = (0.0, 0.0, 1000.0)
    speed, z0 = 150.0, 0.0  # 960 m to climb: 81.5 s, 3.9 minimal loops of 16.7 s
    climb = arrival.climb_time(z0, waypoint[2])
    assert not arrival.hold(0.0, [-20.0, 0.0, z0], 0.0, waypoint)
    minimal = return_time(10.0, 0.0, 0.0, 0.0, 0.0, 400.0, speed)
    t, x = 0.0, 10.0
    while arrival.hold(t, [x, 0.0, z0], 0.0, waypoint):  # the altitude held, for the test
        t, x = t + 0.05, x + 0.05 * speed
        assert t < 60.0
    back = return_time(x, 0.0, 0.0, 0.0, 0.0, 400.0, speed)
    kept = math.floor((climb - minimal) / minimal)
    assert kept == 3
    assert climb - back == pytest.approx(kept * minimal, abs=0.1)


def _fly_climb(name: str, key: str):
    scenario = next(s for s in scenarios.scenarios() if s.name == name)
    controller = next(c for c in scenarios.CONTROLLERS if c.key == key)
    return scenario, controller


def test_climb_3d_finishes_within_its_climb_bound_goal():
    scenario, controller = _fly_climb("climb_3d", "liepc_best")
    metrics = quality(scenario, controller)
    bound = scenario_bound(scenario)["bound_s"]  # the bench's bound (72.6 s)
    assert metrics["waypoints_reached"] == 2
    assert metrics["violations"] == 0
    assert metrics["finish_s"] <= 1.2 * bound  # 88.84 s = 1.22x before


def test_a_route_leg_climbs_at_the_laws_climb_fraction():
    scenario, controller = _fly_climb("climb_3d", "liepc_route")
    mission, result, config = fly(scenario, controller)
    gamma = result.state[:, 4]
    fraction = config.flyable.climb_fraction
    assert np.max(gamma) == pytest.approx(fraction * config.params.gamma_max, rel=0.02)
    assert result.completed


def test_the_papers_law_has_no_climb_arrival():
    scenario, _ = _fly_climb("climb_3d", "liepc_best")
    config = replace(scenarios.best_config("3d"), flyable=replace(
        scenarios.best_config("3d").flyable, climb_fraction=0.0))
    assert ClimbArrival.for_waypoint(config.params, config.flyable.climb_fraction, 50.0) is None


def _drift_flight(wind_filter_time: float) -> tuple[Guidance, list[float]]:
    """0.2 s of flight east with a 5 m/s along-track drift appearing at t = 0."""
    from liepc_guidance.core.mission import parse_mission
    from liepc_guidance.core.types import AircraftState, GuidanceConfig

    config = GuidanceConfig(wind_filter_time=wind_filter_time)
    guidance = Guidance(config)
    speed = config.params.speed
    mission = parse_mission({"legs": [{"type": "waypoints",
                                       "waypoints": [[20000.0, 0.0, 0.0]]}]},
                            config.params.min_turn_radius)
    def state(t: float, drift: float) -> AircraftState:
        v = speed + drift
        return AircraftState(np.array([v * t, 0.0, 0.0, 0.0, 0.0]), np.array([v, 0.0, 0.0]))
    guidance.start(mission, 0.0, state(0.0, 0.0))
    guidance.step(0.0, state(0.0, 0.0), 0.02)
    for i in range(1, 11):
        guidance.step(0.02 * i, state(0.02 * i, 5.0), 0.02)
    return guidance, [guidance.params.wind[0], guidance._target.wind[0]]


def test_the_prediction_takes_the_fast_drift_and_the_references_a_slow_wind():
    _, (drift, seen) = _drift_flight(0.05)  # the c172x's wind filter
    assert drift == pytest.approx(5.0 * (1.0 - math.exp(-0.2 / 0.05)), rel=1e-6)
    assert seen == pytest.approx(5.0 * (1.0 - math.exp(-0.2 / REFERENCE_WIND_TIME)), rel=1e-6)
    _, (drift, seen) = _drift_flight(2.0)  # the default: one estimate for both
    assert seen == drift == pytest.approx(5.0 * (1.0 - math.exp(-0.2 / 2.0)), rel=1e-6)

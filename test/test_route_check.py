"""The fast route check answers as the switcher fed every sample of the route (issue 16)."""

import math
import time

import numpy as np
import pytest
from route_check_reference import dense_walk_failures, margin_failures_by_windows

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.route_check import switch_failures
from liepc_guidance.core.route_geometry import RouteParams, build_route
from liepc_guidance.core.route_samples import margin_failures
from liepc_guidance.core.switching import SwitchParams, switch_distance, switch_distances

PARAMS = ModelParams()
RMIN = PARAMS.min_turn_radius
NO_MARGIN = -1e9   # the closest-approach margin off: only the switcher's walk is compared


def random_case(rng):
    """A route built with one switching rule and checked with another (so some fail)."""
    n = int(rng.integers(1, 25))
    box = float(rng.choice([800.0, 2000.0, 5000.0, 15000.0]))
    climb = float(rng.choice([0.0, 300.0, 1500.0]))
    wps = np.column_stack((rng.uniform(-box / 2, box / 2, (n, 2)), rng.uniform(0, 1 + climb, n)))
    start = np.array([0.0, 0.0, 0.0, rng.uniform(-math.pi, math.pi)])
    required = tuple(bool(f) for f in rng.random(n) < rng.choice([0.0, 0.3])) or None
    required = required if required and any(required) else None
    geometry = build_route(start, wps, PARAMS, SwitchParams(), required=required)
    check = SwitchParams(acceptance_radius=float(rng.choice([30.0, 50.0, 150.0])),
                         approach_course=bool(rng.random() < 0.7),
                         altitude_acceptance=None if rng.random() < 0.7 else 10.0,
                         variable_range=bool(rng.random() < 0.85),
                         angle_scaled=bool(rng.random() < 0.3),
                         max_orbits=float(rng.choice([0.5, 3.0])))
    return geometry, wps, start[:3], check, required


@pytest.mark.parametrize("seed", range(4))
def test_the_check_answers_as_the_switcher_fed_every_sample(seed):
    rng = np.random.default_rng(seed)
    failing = 0
    for _ in range(12):
        geometry, wps, origin, check, required = random_case(rng)
        step = float(rng.choice([5.0, 10.0]))
        fast = switch_failures(geometry, wps, origin, RMIN, check, step, NO_MARGIN, required)
        assert fast == dense_walk_failures(geometry, wps, origin, RMIN, check, step, required)
        failing += bool(fast)
    assert failing > 0   # the cases do exercise passed / abandoned / never-left waypoints


@pytest.mark.parametrize("seed", range(2))
def test_the_check_in_wind_answers_as_the_switcher_with_the_ground_turn_radius(seed):
    # In wind the guidance sets the switcher's R_din radius to R_min over the ground; the
    # route check (build_route: turn_radius) must answer as that switcher (issue 13).
    rng = np.random.default_rng(200 + seed)
    for _ in range(10):
        geometry, wps, origin, check, required = random_case(rng)
        ground = RMIN * float(rng.choice([1.07, 1.21, 1.28]))
        fast = switch_failures(geometry, wps, origin, RMIN, check, 5.0, NO_MARGIN, required,
                               turn_radius=ground)
        assert fast == dense_walk_failures(geometry, wps, origin, RMIN, check, 5.0, required,
                                           turn_radius=ground)
        margin = float(rng.uniform(0.0, 60.0))
        windy = margin_failures(geometry, wps, origin, ground, check, 5.0, margin, required)
        assert windy == margin_failures_by_windows(geometry, wps, origin, ground, check, 5.0,
                                                   margin, required)
    # The radius does change answers: the sharp route's 149 deg fillet, planned for a
    # 15 m/s wind, passes 1475 m from its corner, outside the still-air R_din (1447 m).
    sharp = np.array([[3000.0, 0, 0], [3000, 3000, 0], [0, 1500, 0], [4000, 1200, 0],
                      [1000, -1500, 0]])
    ground = RMIN * (165.0 / 150.0) ** 2
    geometry = build_route(np.zeros(4), sharp, PARAMS, SwitchParams(), wind_speed=15.0)
    assert margin_failures(geometry, sharp, np.zeros(3), RMIN, SwitchParams(), 5.0, 10.0,
                           None) == [2]
    assert margin_failures(geometry, sharp, np.zeros(3), ground, SwitchParams(), 5.0, 10.0,
                           None) == []


@pytest.mark.parametrize("seed", range(2))
def test_the_margin_check_answers_as_every_half_step_of_its_windows(seed):
    rng = np.random.default_rng(100 + seed)
    failing = 0
    for _ in range(25):   # 15 left seed 0 without a failing route once fillets shrink to fit
        geometry, wps, origin, check, required = random_case(rng)
        step, margin = float(rng.choice([5.0, 10.0])), float(rng.uniform(-20.0, 60.0))
        fast = margin_failures(geometry, wps, origin, RMIN, check, step, margin, required)
        assert fast == margin_failures_by_windows(geometry, wps, origin, RMIN, check, step,
                                                  margin, required)
        failing += bool(fast)
    assert failing > 0


def test_vectorised_switch_distances_equal_the_switcher_s():
    rng = np.random.default_rng(7)
    for _ in range(200):
        a, b, c = (rng.uniform(-2000, 2000, 3) for _ in range(3))
        params = SwitchParams(acceptance_radius=float(rng.uniform(1, 200)),
                              variable_range=bool(rng.random() < 0.7),
                              angle_scaled=bool(rng.random() < 0.5))
        approach = rng.uniform(-10, 10, 20)
        lead = float(rng.choice([0.0, 30.0]))
        expected = [switch_distance(a, b, c, RMIN, params, float(x), lead) for x in approach]
        np.testing.assert_allclose(switch_distances(a, b, c, RMIN, params, approach, lead),
                                   expected, rtol=1e-12, atol=1e-9)


def test_a_thousand_waypoint_route_is_built_in_under_3_s_of_cpu():
    """Issue 16: 13.8 s before (load 7), 0.81-0.87 s, 0.51 s, now 0.19-0.31 s (RELIABILITY.md).

    The bound leaves room for a loaded machine (process time still counts cache misses).
    """
    rng = np.random.default_rng(5)
    wps = np.column_stack((rng.uniform(-20000, 20000, (1000, 2)), rng.uniform(400, 600, 1000)))
    begin = time.process_time()
    geometry = build_route(np.array([0.0, 0.0, 500.0, 0.0]), wps, PARAMS, SwitchParams())
    took = time.process_time() - begin
    print(f"1000 waypoints: route built in {took:.2f} s of CPU, {sum(geometry.fly_over)} "
          f"flown over, unserved {geometry.unserved}")
    assert geometry.unserved == [] and took < 3.0
    # With curvature ramps at every fillet (0.5 s lag at 150 m/s: 300 m; 5x the segments)
    # 0.80-0.82 s against 0.22 s without, in one process (load 3.7-4.8; docs/GUIDANCE.md).
    begin = time.process_time()
    ramped = build_route(np.array([0.0, 0.0, 500.0, 0.0]), wps, PARAMS, SwitchParams(),
                         route=RouteParams(transition=300.0))
    took = time.process_time() - begin
    print(f"1000 waypoints, ramped fillets: {took:.2f} s of CPU, {sum(ramped.fly_over)} "
          f"flown over, unserved {ramped.unserved}")
    # 125 fly-overs against 124 (159 before a ramped fillet failing the check became plain)
    assert ramped.unserved == [] and sum(ramped.fly_over) <= 1.02 * sum(geometry.fly_over)
    assert took < 5.0

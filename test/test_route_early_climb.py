"""The route's early climb (issue 13): a climb its leg is too short for starts at once.

Paper scenario 4 (climb_3d): from the origin heading east, through (1000, 0, 0) to
(1000, 1000, 1000) with |gamma| <= 5 deg. Before, the route flew level to the first
waypoint and climbed the whole 1000 m after it (on helical circles); now it climbs from
the start (ramped in from level), passes the first waypoint higher, within its switch,
and needs one climb's length less of circles.
"""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.route_geometry import RouteParams, build_route
from liepc_guidance.core.switching import SwitchParams

PARAMS = ModelParams()
ROUTE = RouteParams(climb_fraction=0.9)
START = np.array([0.0, 0.0, 0.0, 0.0])
CLIMB = np.array([[1000.0, 0.0, 0.0], [1000.0, 1000.0, 1000.0]])


def _build(required=None, waypoints=CLIMB):
    return build_route(START, waypoints, PARAMS, SwitchParams(acceptance_radius=50.0),
                       route=ROUTE, required=required)


GAMMA_ROUTE = ROUTE.climb_fraction * PARAMS.gamma_max
# A gamma ramp symmetric about a waypoint misses its altitude there by w |dgamma| / 4.
RAMP_MISS = PARAMS.speed * GAMMA_ROUTE ** 2 / (8.0 * ROUTE.gamma_ramp_rate) + 1e-9


def _gamma(geometry, s):
    return np.array([geometry.profile.at(float(v))[1] for v in s])


def test_a_climb_longer_than_its_leg_starts_at_the_start():
    g = _build()
    assert g.unserved == []
    assert not g.fly_over[0]   # still flown by: its switch takes the higher pass
    z0, _, _ = g.profile.at(float(g.waypoint_s[0]))
    assert z0 > 40.0           # climbing already at the first waypoint (was level: 0 m)
    assert abs(g.profile.at(float(g.waypoint_s[1]))[0] - 1000.0) <= RAMP_MISS
    gamma_route = GAMMA_ROUTE
    # Path to the top: at most the climb at gamma_route plus the ramps (was 13637 m).
    ramps = PARAMS.speed * gamma_route / ROUTE.gamma_ramp_rate
    assert g.waypoint_s[1] <= 1000.0 / gamma_route + 2.0 * ramps
    s = np.linspace(0.0, float(g.waypoint_s[1]), 4001)
    gamma = _gamma(g, s)
    assert gamma[0] == 0.0                           # ramped in from level flight
    assert np.max(np.abs(gamma)) <= gamma_route + 1e-12
    rate = np.abs(np.diff(gamma)) / np.diff(s) * PARAMS.speed
    assert np.max(rate) <= ROUTE.gamma_ramp_rate * (1.0 + 1e-9)


def test_a_fly_over_waypoint_is_still_met_at_its_altitude():
    g = _build(required=(True, False))
    assert g.fly_over[0]
    assert abs(g.profile.at(float(g.waypoint_s[0]))[0]) <= RAMP_MISS
    assert _gamma(g, [0.5 * g.waypoint_s[0]])[0] == 0.0


def test_a_climb_that_fits_its_leg_is_not_started_early():
    # 200 m over a 3 km leg after the first waypoint: no circles, the first leg level.
    g = _build(waypoints=np.array([[1000.0, 0.0, 0.0], [1000.0, 3000.0, 200.0]]))
    assert _gamma(g, [0.5 * g.waypoint_s[0]])[0] == 0.0
    assert math.isclose(g.profile.at(float(g.waypoint_s[1]))[0], 200.0, abs_tol=RAMP_MISS)

"""tools/bench/visit_bound.py: the least finish time under LiePC's own visiting rule."""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.visit_bound import visit_bound


def _scenario(name: str) -> scenarios.Scenario:
    return scenarios.select([name])[0]


def test_a_waypoint_straight_ahead_is_its_distance_less_the_acceptance():
    sc = _scenario("far_waypoint_5km")
    b = visit_bound(sc, positions=16, headings=24)
    wp = np.asarray(sc.doc["legs"][0]["waypoints"][0], dtype=float)
    # 2 deg off the nose: the Dubins path to the disk is within a metre of the line.
    straight = (math.hypot(wp[0], wp[1]) - 50.0) / 150.0
    assert straight <= b["bound_s"] <= straight + 1.0 / 150.0
    assert b["radii_m"] == [50.0]


def test_hairpin_waypoints_are_flown_over_and_the_bound_exceeds_the_gaps():
    sc = _scenario("hairpin_175")
    b = visit_bound(sc, positions=8, headings=16)
    assert b["fly_over"] == [True, True, False]
    assert b["radii_m"] == [50.0, 50.0, 50.0]
    wps = np.asarray(sc.doc["legs"][0]["waypoints"], dtype=float)[:, :2]
    here, gaps = np.zeros(2), 0.0
    for i, wp in enumerate(wps):    # straight lines between the disks: a looser bound
        gaps += math.hypot(*(wp - here)) - (50.0 if i == 0 else 100.0)
        here = wp
    assert b["bound_s"] >= gaps / 150.0
    # A reversal through a 50 m disk at R_min 404.6 m costs at least the semicircle
    # beyond its chord: far more than the straight gaps.
    assert b["bound_s"] > gaps / 150.0 + 2.0


def test_route_sharp_flies_its_two_tight_turns_over_and_the_others_by():
    b = visit_bound(_scenario("route_sharp"), positions=4, headings=8)
    assert b["fly_over"] == [False, False, True, True, False]
    rmin = b["radii_m"][0]          # R_din of the 90 deg turn is R_min tan 45 deg
    assert math.isclose(rmin, 404.5578322812035, rel_tol=1e-9)
    assert b["radii_m"][2:] == [50.0, 50.0, 50.0]

"""Physical lower bounds: Dubins loiter capture, climb time, waypoint routes."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liepc_guidance.core import bounds
from liepc_guidance.core.mission import WaypointLeg, parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import LoiterReference, pattern_path
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.simulator import simulate

P = ModelParams()
CIRCLE = pattern_path("circle", (0.0, 0.0), 1000.0, 0.0, 0.0, False)


def test_climb_time_uses_the_plants_climb_rate():
    assert bounds.climb_time(1000.0, P) == pytest.approx(1000.0 / (P.speed * P.gamma_max))
    assert bounds.climb_time(-1000.0, P, exact=True) == pytest.approx(
        1000.0 / (P.speed * math.sin(P.gamma_max)))


def test_capture_from_a_pose_on_the_circle_is_immediate():
    assert bounds.capture_time((1000.0, 0.0, math.pi / 2), CIRCLE, P) == pytest.approx(
        0.0, abs=0.05)


def test_capture_is_no_worse_than_the_cores_sampled_entry():
    start = (0.0, 0.0, 0.0)
    ref = LoiterReference(CIRCLE, 0.0, P.speed)
    _, sampled = ref.dubins_entry(start, P.min_turn_radius)
    length, _ = bounds.capture_length(start, CIRCLE, P.min_turn_radius)
    assert length <= sampled + 1e-9
    assert length > sampled - 5.0


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-4000, 4000), y=st.floats(-4000, 4000), psi=st.floats(-math.pi, math.pi))
def test_capture_is_at_least_the_distance_to_the_circle(x, y, psi):
    length, _ = bounds.capture_length((x, y, psi), CIRCLE, P.min_turn_radius, samples=180)
    assert length >= abs(math.hypot(x, y) - 1000.0) - 1e-6


def test_vertical_time_passes_the_altitude_bands_in_order():
    rate = bounds.climb_rate(P)
    pts = np.array([[0, 0, 500.0], [0, 0, 0.0]])
    # 0 -> [450, 550] -> [-50, 50]: up 450, down 400.
    assert bounds.vertical_time(0.0, pts, [50.0, 50.0], P) == pytest.approx(850.0 / rate)
    # Inside the first band already: only the second costs anything.
    assert bounds.vertical_time(480.0, pts, [50.0, 50.0], P) == pytest.approx(430.0 / rate)
    assert bounds.vertical_time(0.0, pts[:1], [50.0], P, start_slack=450.0) == 0.0


def test_route_along_the_heading_is_the_straight_distance():
    leg = WaypointLeg(waypoints=np.array([[1000.0, 0, 0], [3000.0, 0, 0]]),
                      switching="acceptance")
    b = bounds.route_time((0.0, 0.0, 0.0, 0.0), leg, P, positions=8, headings=8)
    assert b.horizontal == pytest.approx((3000.0 - 50.0) / P.speed, rel=1e-6)
    assert b.vertical == 0.0


def test_route_behind_the_aircraft_needs_a_turn():
    leg = WaypointLeg(waypoints=np.array([[-2000.0, 0, 0]]))
    b = bounds.route_time((0.0, 0.0, 0.0, 0.0), leg, P, positions=8, headings=12)
    assert b.horizontal * P.speed > 1950.0 + math.pi * P.min_turn_radius * 0.9


def test_climb_mission_bound_is_the_climb():
    doc = {"legs": [{"type": "waypoints", "waypoints": [[1000, 0, 0], [1000, 1000, 1000]]}]}
    mission = parse_mission(doc, P.min_turn_radius)
    b = bounds.mission_time(mission, np.zeros(5), P, positions=8, headings=12)
    assert b.time == pytest.approx(bounds.climb_time(1000.0 - 50.0, P))


def test_loiter_legs_count_their_duration():
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                     "altitude": 0, "duration": 60},
                    {"type": "waypoints", "waypoints": [[0, 0, 0]]}]}
    b = bounds.mission_time(parse_mission(doc, P.min_turn_radius), np.zeros(5), P)
    assert b.time == pytest.approx(60.0 + (1000.0 - 50.0) / P.speed)


@pytest.mark.parametrize("law", ["liepc", "l1"])
def test_no_simulated_flight_beats_the_route_bound(law):
    doc = {"legs": [{"type": "waypoints",
                     "waypoints": [[500, 1000, 0], [2500, 1000, 0], [3000, -1500, 0]]}]}
    mission = parse_mission(doc, P.min_turn_radius)
    result = simulate(mission, GuidanceConfig(model="planar", law=law), np.zeros(5), 200)
    assert result.completed
    # A coarser grid can only raise the grid minimum, so a pass here is conservative.
    bound = bounds.mission_time(mission, np.zeros(5), P, positions=8, headings=12).time
    assert result.finish_time() >= bound

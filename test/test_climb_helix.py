"""The climb spiral flown as one helix (core/climb_helix.py), alone and in closed loop."""

import math

import numpy as np
import pytest

from liepc_guidance.core.altitude import ClimbArrival
from liepc_guidance.core.climb_helix import (
    ENTRY_RADII,
    HELIX_MARGIN,
    TIMING_MARGIN,
    ClimbHelix,
    entry_circle,
    helix_radius,
    loop_time_per_m,
    smallest_radius,
)
from liepc_guidance.core.metrics import REVERSAL_THRESHOLD
from liepc_guidance.core.models import ModelParams
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly

SPEED, R_MIN = 150.0, 400.0


def _ground_speed(speed: float, course: float, wind: tuple[float, float]) -> float:
    """Wind triangle solved directly: along-track wind + sqrt(V^2 - cross wind^2)."""
    along = wind[0] * math.cos(course) + wind[1] * math.sin(course)
    cross = -wind[0] * math.sin(course) + wind[1] * math.cos(course)
    return along + math.sqrt(speed * speed - cross * cross)


def test_the_loop_time_is_the_ground_circle_flown_at_its_ground_speed():
    assert loop_time_per_m(SPEED, (0.0, 0.0)) == pytest.approx(2 * math.pi / SPEED, rel=1e-12)
    wind = (6.0, 8.0)
    courses = np.linspace(0.0, 2 * math.pi, 20001)
    inv = np.array([1.0 / _ground_speed(SPEED, c, wind) for c in courses])
    brute = float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(courses)))
    assert loop_time_per_m(SPEED, wind) == pytest.approx(brute, rel=1e-6)
    assert loop_time_per_m(SPEED, wind) > 2 * math.pi / SPEED  # a wind slows a loop


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, 8.0)])
@pytest.mark.parametrize("climb", [5.0, 40.0, 73.8, 200.0])
def test_whole_loops_of_the_tightest_allowed_circle_end_just_after_the_climb(wind, climb):
    radius = helix_radius(climb, SPEED, R_MIN, wind)
    gust = (SPEED + math.hypot(*wind)) / SPEED
    smallest = HELIX_MARGIN * R_MIN * gust * gust
    if smallest * loop_time_per_m(SPEED, wind) > climb + TIMING_MARGIN:
        # shorter than one loop of the smallest circle: no helix (the teardrop timing)
        assert radius is None
        return
    assert radius >= smallest - 1e-9
    loop = radius * loop_time_per_m(SPEED, wind)
    loops = (climb + TIMING_MARGIN) / loop
    assert loops == pytest.approx(round(loops), abs=1e-9)  # whole loops, ending on time
    # one more loop would need a circle tighter than allowed
    assert (climb + TIMING_MARGIN) / ((round(loops) + 1) * loop_time_per_m(SPEED, wind)) \
        < smallest


def test_the_entry_circle_leaves_along_the_heading_and_passes_over_the_waypoint():
    waypoint = (1000.0, 1000.0, 1000.0)
    x, y, heading = 528.0, 0.0, 0.0  # climb_3d at the switch of its first waypoint
    cx, cy, radius, sense = entry_circle(x, y, heading, waypoint, 80.0, SPEED, R_MIN, (0, 0))
    assert sense == 1.0  # the waypoint is on the left
    assert math.hypot(x - cx, y - cy) == pytest.approx(radius)
    assert math.hypot(waypoint[0] - cx, waypoint[1] - cy) == pytest.approx(radius)
    # tangent to the heading at the aircraft: the radius is normal to it
    assert (x - cx) * math.cos(heading) + (y - cy) * math.sin(heading) == pytest.approx(0.0)
    assert radius >= smallest_radius(SPEED, R_MIN, (0.0, 0.0))
    # none when the climb is done before the arc, the circle too tight, or too far
    assert entry_circle(x, y, heading, waypoint, 5.0, SPEED, R_MIN, (0, 0)) is None
    assert entry_circle(1000.0, 700.0, 0.0, waypoint, 80.0, SPEED, R_MIN, (0, 0)) is None
    far = ENTRY_RADII * smallest_radius(SPEED, R_MIN, (0.0, 0.0)) + 10.0
    assert entry_circle(1000.0 - far, 1000.0, 0.3, waypoint, 500.0, SPEED, R_MIN,
                        (0, 0)) is None


def test_a_pass_below_the_waypoint_plans_the_circle_through_it_and_a_level_one_does_not():
    waypoint = (0.0, 0.0, 1000.0)
    level = ClimbHelix(100.0)
    for x in (-30.0, -10.0, 10.0, 30.0):  # eastbound over it, at its altitude
        assert not level.update([x, 5.0, 1000.0], 0.0, waypoint, 0.0, SPEED, R_MIN, (0, 0))
    helix = ClimbHelix(100.0)
    assert not helix.update([-10.0, 5.0, 600.0], 0.0, waypoint, 30.0, SPEED, R_MIN, (0, 0))
    assert helix.update([10.0, 5.0, 600.0], 0.0, waypoint, 30.0, SPEED, R_MIN, (0, 0))
    cx, cy, radius, sense = helix.circle
    assert math.hypot(cx - waypoint[0], cy - waypoint[1]) == pytest.approx(radius)
    assert (cx, sense) == (pytest.approx(0.0), 1.0)  # tangent to the heading, a left turn
    assert radius == pytest.approx(helix_radius(30.0, SPEED, R_MIN, (0.0, 0.0)))
    # going on along the circle keeps it (no second plan until the next pass)
    assert helix.update([300.0, 200.0, 650.0], 1.0, waypoint, 25.0, SPEED, R_MIN, (0, 0))
    assert helix.passes == 1


def test_a_pass_with_less_than_a_loop_of_climb_left_hands_over_to_the_teardrops():
    arrival = ClimbArrival.for_waypoint(ModelParams(), 0.9, 50.0)
    arrival.turn_radius = R_MIN
    waypoint = (0.0, 0.0, 1000.0)
    helix = arrival.helix
    helix.circle = (0.0, 500.0, 500.0, 1.0)  # on the helix, 60 m low: 1.7 s of climb left
    assert arrival.on_helix([-10.0, 0.0, 940.0], 0.0, waypoint)
    assert not arrival.on_helix([10.0, 0.0, 940.0], 0.0, waypoint)  # the pass
    assert helix.circle is None and helix.passes == 1
    assert not arrival.on_helix([300.0, 0.0, 950.0], 0.0, waypoint)  # and stays done
    # the teardrop timing sees the pass afresh: it decides at it, not on stale state
    assert not arrival.hold(0.0, [20.0, 0.0, 940.0], 0.0, waypoint)
    assert arrival._turned is not None  # turning back now: the way back is timed


def test_a_pass_far_off_the_waypoint_is_not_a_pass():
    helix = ClimbHelix(100.0)
    waypoint = (0.0, 0.0, 1000.0)
    for x in (-10.0, 10.0):  # abeam 300 m off: the bearing swings behind, no pass
        assert not helix.update([x, 300.0, 600.0], 0.0, waypoint, 30.0, SPEED, R_MIN, (0, 0))


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, 8.0)])
def test_the_reference_moves_along_the_circle_at_ground_speed(wind):
    helix = ClimbHelix(100.0)
    helix.circle = (0.0, 500.0, 500.0, 1.0)
    gamma = 0.05

    def ref(a: float):
        position = [600.0 * math.cos(a), 500.0 + 600.0 * math.sin(a), 0.0]
        return helix.sample(position, 1000.0, gamma, SPEED, wind).derivs

    a, da = -0.3, 1e-5
    q = ref(a)
    assert math.hypot(q[0, 0], q[0, 1] - 500.0) == pytest.approx(500.0)  # on the circle
    assert q[0, 2] == 1000.0 and q[0, 4] == gamma
    v = math.hypot(q[1, 0], q[1, 1])
    course = math.atan2(q[1, 1], q[1, 0])
    assert v == pytest.approx(_ground_speed(SPEED, course, wind), rel=1e-9)
    # velocity and acceleration against finite differences along the circle at v
    dt = 500.0 * da / v
    ahead = ref(a + da)
    assert (ahead[0, :2] - q[0, :2]) / dt == pytest.approx(q[1, :2], rel=1e-4)
    accel = (ahead[1, :2] - q[1, :2]) / dt
    normal = np.array([-math.sin(course), math.cos(course)])
    # The centripetal part (a loiter's feed-forward); the along-track change of the
    # ground speed in wind is left out, as LoiterReference does.
    assert accel @ normal == pytest.approx(q[2, :2] @ normal, rel=1e-3)
    assert q[2, :2] @ normal == pytest.approx(v * v / 500.0)
    if not any(wind):
        assert accel == pytest.approx(q[2, :2], rel=1e-3)
    assert q[1, 3] == pytest.approx(v / 500.0)  # turn rate on the circle
    # the heading is the course plus the crab that holds it in the wind
    heading = q[0, 3]
    air = (SPEED * math.cos(heading) + wind[0], SPEED * math.sin(heading) + wind[1])
    assert math.atan2(air[1], air[0]) == pytest.approx(course, abs=1e-9)


def test_the_arrival_builds_its_helix_unless_told_not_to():
    params = ModelParams()
    assert isinstance(ClimbArrival.for_waypoint(params, 0.9, 50.0).helix, ClimbHelix)
    assert ClimbArrival.for_waypoint(params, 0.9, 50.0, helix=False).helix is None


def _bank_swings(bank: np.ndarray) -> int:
    """Reversals > 20 deg (the metrics' peak-valley rule), counted again here."""
    ext, direction, count = bank[0], 0, 0
    for b in bank:
        if direction == 0 and abs(b - ext) > REVERSAL_THRESHOLD:
            direction, ext = (1 if b > ext else -1), b
        elif direction and (b - ext) * direction > 0:
            ext = b
        elif direction and abs(b - ext) > REVERSAL_THRESHOLD:
            direction, ext, count = -direction, b, count + 1
    return count


@pytest.mark.parametrize("name", ["climb_3d", "climb_3d_wind"])
def test_climb_3d_spirals_on_one_circle_to_the_waypoint_at_its_altitude(name):
    scenario = next(s for s in scenarios.scenarios() if s.name == name)
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    mission, result, flown = fly(scenario, best)
    assert result.completed and result.waypoints_reached() == 2
    top = np.asarray(mission.legs[0].waypoints[1], dtype=float)
    end = result.state[-1]
    assert math.dist(end[:3].tolist(), top.tolist()) < 50.0  # reached in 3D
    assert np.max(np.abs(result.state[:, 4])) <= flown.params.gamma_max + 1e-9
    # From the first pass over the waypoint (below it) to the reach: one circle, no
    # reversal, the bank within a few degrees of one value (calm air: constant).
    over = np.flatnonzero(np.hypot(result.state[:, 0] - top[0],
                                   result.state[:, 1] - top[1]) < 60.0)
    first = over[0] + 150  # 3 s to roll in
    bank = result.bank[first:-10]
    assert _bank_swings(result.bank) <= 3  # the teardrops flew 6 (calm) and 10 (wind)
    assert _bank_swings(bank) == 0
    if name == "climb_3d":
        assert np.ptp(bank) < math.radians(1.0)
    assert result.finish_time() < 87.0  # the teardrops: 85.3 / 83.6 s


def test_the_reach_altitude_error_shows_who_left_the_climb_waypoint_below():
    from liepc_guidance.tools.bench.quality import quality
    scenario = next(s for s in scenarios.scenarios() if s.name == "climb_3d")
    rows = {c.key: quality(scenario, c) for c in scenarios.CONTROLLERS
            if c.key in ("liepc_best", "npfg")}
    for row in rows.values():
        assert len(row["reach_altitude_error_m"]) == 2
        assert row["reach_altitude_error_m"][0] < 1.0  # the level first waypoint
    assert rows["liepc_best"]["reach_altitude_error_max_m"] < 50.0  # in 3D acceptance
    assert rows["npfg"]["reach_altitude_error_max_m"] > 200.0  # its wide switch distance
    # the climb to within 50 m at gamma_max takes longer than NPFG's "finish"
    climb = (1000.0 - 50.0) / (150.0 * math.sin(math.radians(5.0)))
    assert rows["npfg"]["finish_s"] < climb < rows["liepc_best"]["finish_s"]


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, 8.0)])
def test_a_descent_to_a_waypoint_below_is_one_circle_and_reached_in_3d(wind):
    # 700 m down to a waypoint 670 m away: a spiral, entered at once (the entry circle).
    # The teardrops reached it calm with 4 reversals and passed it 59 m off in this wind.
    import dataclasses
    base = next(s for s in scenarios.scenarios() if s.name == "climb_3d")
    doc = {"name": "descend_near", "legs": [{"type": "waypoints", "acceptance_radius": 50,
                                             "waypoints": [[600, 300, -700]]}]}
    scenario = dataclasses.replace(base, name="descend_near", doc=doc, t_max=200.0, wind=wind)
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    _, result, flown = fly(scenario, best)
    assert result.completed and result.waypoints_reached() == 1
    assert math.dist(result.state[-1, :3].tolist(), [600.0, 300.0, -700.0]) < 50.0
    assert _bank_swings(result.bank) == 0
    assert np.max(np.abs(result.state[:, 4])) <= flown.params.gamma_max + 1e-9


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, 8.0)])
def test_a_climb_waypoint_between_legs_is_reached_at_its_altitude(wind):
    # Its fly-by switch (3D, R_din ~500 m) left it 359 m below, 566 m away; flown over
    # now, by the helix (no approach plan replaces the spiral: waypoint_reference.spirals).
    import dataclasses
    base = next(s for s in scenarios.scenarios() if s.name == "climb_3d")
    wps = [[1000, 0, 0], [1000, 1000, 1000], [3000, 1000, 1000]]
    doc = {"name": "mid_climb", "legs": [{"type": "waypoints", "acceptance_radius": 50,
                                          "waypoints": wps}]}
    scenario = dataclasses.replace(base, name="mid_climb", doc=doc, t_max=300.0, wind=wind)
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    mission, result, flown = fly(scenario, best)
    assert result.completed and result.waypoints_reached() == 3
    top = [e for _, e in result.events if e.kind.is_waypoint][1]
    assert top.kind.value == "reached" and top.closest_approach < 50.0
    assert _bank_swings(result.bank) <= 3
    assert np.max(np.abs(result.state[:, 4])) <= flown.params.gamma_max + 1e-9

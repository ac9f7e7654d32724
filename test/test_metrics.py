"""Flight metrics: capture time, cross-track after capture, waypoints, bound violations."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liepc_guidance.core.events import Event, EventKind
from liepc_guidance.core.metrics import (
    REVERSAL_THRESHOLD,
    Bounds,
    FlightSeries,
    bank_reversals,
    capture_index,
    command_smoothness,
    compute_metrics,
    count_violations,
    events_by_leg,
    time_to_capture,
)
from liepc_guidance.core.mission import load_mission_file, parse_mission
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.simulator import simulate

DT = 0.02


def _waypoint_event(kind):
    return lambda leg, waypoint: Event(kind, leg, waypoint)


SWITCHED = _waypoint_event(EventKind.WAYPOINT_SWITCHED)
REACHED = _waypoint_event(EventKind.WAYPOINT_REACHED)
PASSED = _waypoint_event(EventKind.WAYPOINT_PASSED)


def leg_done(leg):
    return Event(EventKind.LEG_COMPLETED, leg)


def mission_done(leg):
    return Event(EventKind.MISSION_COMPLETED, leg)


def _series(n, *, point=None, cross=None, leg=None, waypoint=None, bank=None, rate=None,
            gamma=None, events=()):
    t = np.arange(n) * DT
    state = np.zeros((n, 5))
    if gamma is not None:
        state[:, 4] = gamma
    def arr(v, fill):
        return np.full(n, fill, float) if v is None else np.asarray(v, float)
    return FlightSeries(
        t=t, state=state, reference=np.zeros((n, 5)), bank=arr(bank, 0.0),
        gamma_rate=arr(rate, 0.0), h=np.full(n, 0.5), point_error=arr(point, 0.0),
        cross_track=arr(cross, 0.0),
        leg=np.zeros(n, int) if leg is None else np.asarray(leg, int),
        waypoint=np.full(n, -1) if waypoint is None else np.asarray(waypoint, int),
        events=list(events), name="test")


def test_time_to_capture_is_the_last_drop_below_the_threshold():
    t = np.arange(10) * 1.0
    signal = np.array([50, 30, 10, 25, 15, 12, 11, 9, 8, 7], float)
    assert time_to_capture(t, signal, 20.0) == 4.0  # 25 m at t=3 was the last excursion
    assert time_to_capture(t, np.full(10, 5.0), 20.0) == 0.0
    assert time_to_capture(t, signal[::-1], 20.0) is None  # ends above the threshold
    with_nan = signal.copy()
    with_nan[[3, 9]] = np.nan  # holding updates are ignored, not "below"
    assert time_to_capture(t, with_nan, 20.0) == 2.0
    assert time_to_capture(t, np.full(10, np.nan), 20.0) is None


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 100), min_size=1, max_size=60), st.floats(1, 99))
def test_time_to_capture_definition(values, threshold):
    t = np.arange(len(values)) * DT
    signal = np.array(values)
    result = time_to_capture(t, signal, threshold)
    if result is None:
        assert signal[-1] >= threshold
        return
    after = t >= t[0] + result - 1e-12
    assert (signal[after] < threshold).all()
    if result > 0:
        assert signal[np.flatnonzero(after)[0] - 1] >= threshold


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 100), min_size=1, max_size=60), st.floats(1, 99))
def test_capture_index_is_the_first_index_that_stays_below(values, threshold):
    signal = np.array(values)
    # brute force: the smallest k with every sample from k on below the threshold
    brute = next((k for k in range(len(signal)) if (signal[k:] < threshold).all()), None)
    assert capture_index(signal, threshold) == brute
    t = np.arange(len(values)) * DT
    expected = None if brute is None else t[brute] - t[0]
    assert time_to_capture(t, signal, threshold) == expected


def test_events_are_grouped_by_their_leg():
    events = [(1.0, SWITCHED(0, 0)), (2.0, REACHED(0, 1)), (2.0, leg_done(0)), (5.0, leg_done(1)),
              (7.0, PASSED(2, 0)), (7.0, leg_done(2)), (7.0, mission_done(2))]
    by_leg = events_by_leg(events)
    assert [str(e) for e in by_leg[0]] == ["waypoint 0 switched", "waypoint 1 reached",
                                           "leg 0 completed"]
    assert [str(e) for e in by_leg[1]] == ["leg 1 completed"]
    assert [str(e) for e in by_leg[2]] == ["waypoint 0 passed", "leg 2 completed",
                                           "mission completed"]


def test_violations_count_only_beyond_the_bound_and_tolerance():
    b = Bounds(bank_max=1.0, gamma_max=0.1, gamma_rate_max=0.5)
    s = _series(5, bank=[0.5, 1.0, -1.0 - 1e-9, 1.001, -1.2], rate=[0.5, -0.6, 0, 0, 0],
                gamma=[0.1, 0.1 + 1e-12, -0.2, 0, 0])
    v = count_violations(s, b, slice(None))
    assert (v.bank, v.gamma_rate, v.gamma) == (2, 1, 1)
    assert v.total == 4
    assert v.max_abs_bank_deg == pytest.approx(math.degrees(1.2))
    assert v.max_abs_gamma_deg == pytest.approx(math.degrees(0.2))


MISSION = parse_mission({"name": "two legs", "legs": [
    {"type": "waypoints", "waypoints": [[1000, 0, 0], [2000, 0, 0]]},
    {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000, "altitude": 0,
     "duration": 60}]})


def test_per_leg_metrics_on_a_constructed_flight():
    n = 200
    leg = np.r_[np.zeros(100, int), np.ones(100, int)]
    waypoint = np.r_[np.zeros(40, int), np.ones(60, int), np.full(100, -1)]
    cross = np.r_[np.linspace(100, 0, 50), np.full(50, 3.0), np.linspace(300, 0, 60),
                  np.full(40, 2.0)]
    point = np.r_[np.full(100, 500.0), np.linspace(60, 0, 30), np.full(70, 4.0)]
    events = [(0.8, SWITCHED(0, 0)), (2.0, REACHED(0, 1)), (2.0, leg_done(0)),
              (3.98, mission_done(1))]
    s = _series(n, point=point, cross=cross, leg=leg, waypoint=waypoint, events=events,
                bank=np.r_[np.zeros(199), 2.0])
    m = compute_metrics(s, MISSION)
    wp, lo = m.legs
    assert (wp.kind, wp.capture_signal, lo.kind, lo.capture_signal) == (
        "waypoints", "cross_track", "loiter", "max(point_error, cross_track)")
    below = np.flatnonzero(cross[:100] < 20)[0]  # cross-track drops below 20 m here for good
    assert wp.time_to_capture == pytest.approx(below * DT)
    assert wp.cross_track_max == pytest.approx(cross[below:100].max())
    assert wp.cross_track_rms == pytest.approx(np.sqrt(np.mean(cross[below:100] ** 2)))
    assert wp.cross_track_max_leg == pytest.approx(100.0)
    assert (wp.waypoints_reached, wp.waypoints_total, wp.completed) == (2, 2, True)
    # a loiter is captured when both the point error and the cross-track are below 20 m
    first = 100 + np.flatnonzero(np.maximum(point, cross)[100:] < 20)[0]
    assert first > 100 + np.flatnonzero(point[100:] < 20)[0]  # the cross-track decides here
    assert lo.time_to_capture == pytest.approx((first - 100) * DT)
    assert lo.cross_track_rms == pytest.approx(np.sqrt(np.mean(cross[first:] ** 2)))
    assert lo.cross_track_max_leg == pytest.approx(300.0)
    assert lo.completed  # "mission completed" on the last leg
    assert lo.violations.bank == 1 and wp.violations.bank == 0
    assert m.completed and m.finish_time == pytest.approx(3.98)
    assert m.waypoints_reached == 2
    assert m.violations.total == 1


def test_passed_waypoints_are_not_reached():
    waypoint = np.r_[np.zeros(10, int), np.ones(10, int)]
    s = _series(20, waypoint=waypoint, events=[(0.18, PASSED(0, 0))])
    m = compute_metrics(s, MISSION)
    assert m.legs[0].waypoints_reached == 0 and not m.legs[0].completed


def test_metrics_of_a_simulation_match_its_events(repo_root):
    mission = load_mission_file(str(repo_root / "config/missions/waypoints_three.yaml"))
    result = simulate(mission, GuidanceConfig(model="planar"), np.zeros(5), t_max=200)
    m = compute_metrics(FlightSeries.from_sim_result(result), mission)
    assert result.completed and m.completed
    assert m.finish_time == pytest.approx(result.finish_time())
    assert m.waypoints_reached == result.waypoints_reached() == 3
    assert m.updates == len(result.t)
    assert m.violations.bank == 0 and m.violations.total == 0  # the controller saturates
    d = json.loads(json.dumps(m.to_dict(), allow_nan=False))  # NaN-free JSON
    assert d["legs"][0]["waypoints_total"] == 3
    assert d["legs"][0]["duration"] == pytest.approx(result.t[-1])


def test_empty_series_is_an_error():
    with pytest.raises(ValueError, match="no control updates"):
        compute_metrics(_series(0))


# -- command smoothness --------------------------------------------------------------------
def test_reversals_of_a_flip_every_update_and_of_a_sine():
    flips = np.radians(np.tile([80.0, -80.0], 50))
    assert bank_reversals(flips) == 98  # the first swing is a move, each later one turns back
    t = np.linspace(0.0, 3.0, 3001)  # three periods of 1 s
    assert bank_reversals(np.radians(30.0 * np.sin(2 * np.pi * t))) == 6  # every extreme
    assert bank_reversals(np.radians(9.9 * np.sin(2 * np.pi * t))) == 0  # swings < 20 deg
    assert bank_reversals(np.array([0.0, np.nan, 1.0, np.nan, 0.0])) == 1  # NaN skipped
    assert bank_reversals(np.array([0.3])) == 0


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.5, 1.5), min_size=0, max_size=80), st.floats(-1, 1))
def test_reversals_are_symmetric_and_bounded_by_the_extremes(values, offset):
    v = np.array(values)
    n = bank_reversals(v)
    assert n == bank_reversals(-v) == bank_reversals(v + offset)
    strict = v[np.r_[True, np.diff(v) != 0]] if v.size else v
    turning = int(np.count_nonzero(np.diff(np.sign(np.diff(strict))) != 0)) if strict.size > 2 \
        else 0
    assert n <= turning  # a reversal needs a turning point
    if v.size and np.ptp(v) <= REVERSAL_THRESHOLD:
        assert n == 0  # no swing can exceed the threshold


def test_smoothness_of_a_ramp_a_steady_turn_and_a_saturated_command():
    t = np.arange(0.0, 10.0 + DT / 2, DT)
    ramp = np.radians(3.0) * t  # 3 deg/s for 10 s
    s = command_smoothness(t, ramp, math.radians(80.0))
    assert s.bank_tv_deg_s == pytest.approx(3.0)
    assert s.bank_rate_rms_deg_s == pytest.approx(3.0)
    assert s.bank_reversals == 0 and s.bank_at_limit_fraction == 0.0
    steady = command_smoothness(t, np.full(t.size, 0.4), math.radians(80.0))
    assert steady.bank_tv_deg_s == 0.0 and steady.bank_rate_rms_deg_s == 0.0
    limit = np.where(t < 5.0, math.radians(45.0), -math.radians(45.0))
    s = command_smoothness(t, limit, math.radians(45.0))
    assert s.bank_at_limit_fraction == 1.0
    assert s.bank_tv_deg_s == pytest.approx(90.0 / 10.0)
    half = np.where(t < 5.0, math.radians(45.0), 0.0)
    assert command_smoothness(t, half, math.radians(45.0)).bank_at_limit_fraction == \
        pytest.approx(np.mean(t < 5.0))
    rng = np.random.default_rng(1)
    noisy = rng.normal(0.0, 0.3, t.size)
    s = command_smoothness(t, noisy, math.radians(80.0))
    assert s.bank_rate_rms_deg_s == pytest.approx(
        math.degrees(math.sqrt(np.mean((np.diff(noisy) / DT) ** 2))))
    assert s.bank_tv_deg_s == pytest.approx(math.degrees(np.abs(np.diff(noisy)).sum() / 10.0))


def test_flight_metrics_carry_the_smoothness_of_the_bank_command(repo_root):
    m = load_mission_file(str(repo_root / "config/missions/loiter_circle.yaml"))
    result = simulate(m, GuidanceConfig(model="planar"), np.zeros(5), 30.0)
    flight = compute_metrics(FlightSeries.from_sim_result(result), m)
    direct = command_smoothness(result.t, result.bank, Bounds().bank_max)
    assert flight.smoothness == direct
    assert flight.to_dict()["smoothness"]["bank_reversals"] == direct.bank_reversals

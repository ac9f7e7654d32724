"""References: loiter patterns (circle, race-track, figure-8) and the waypoint reference.

Every pattern, in both directions and rotated, must be a continuous closed path of the
right shape and length; the time-parameterised reference must have q' and q'' equal
to finite differences of q, speed V and a heading along the velocity; the Dubins entry
must put the reference at the join point when the aircraft gets there; cross_track must
be the distance to the path.
"""

import itertools
import math

import numpy as np
import pytest

from liepc_guidance.core.dubins import dubins_length
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.path_progress import PathProgress
from liepc_guidance.core.references import (
    LoiterReference,
    SegmentPath,
    pattern_path,
    wrap_angle,
)
from liepc_guidance.core.waypoint_reference import WaypointReference

V = 150.0
RMIN = ModelParams().min_turn_radius
RADIUS = 1000.0
CENTRE = (300.0, -700.0)
LENGTHS = {"circle": 0.0, "racetrack": 2500.0, "figure8": 3000.0}
CASES = list(itertools.product(["circle", "racetrack", "figure8"], [False, True],
                               [0.0, math.radians(37.0)]))
IDS = [f"{p}-{'cw' if cw else 'ccw'}-{round(math.degrees(h))}deg" for p, cw, h in CASES]


def build(pattern: str, clockwise: bool, heading: float) -> SegmentPath:
    return pattern_path(pattern, CENTRE, RADIUS, LENGTHS[pattern], heading, clockwise)


def expected_length(pattern: str) -> float:
    if pattern == "circle":
        return 2 * math.pi * RADIUS
    if pattern == "racetrack":
        return 2 * LENGTHS[pattern] + 2 * math.pi * RADIUS
    # Two loops of (pi + 2 beta) joined by the crossing straights, sin beta = 2R/L.
    length = LENGTHS[pattern]
    beta = math.asin(2 * RADIUS / length)
    return 2 * length * math.cos(beta) + 2 * RADIUS * (math.pi + 2 * beta)


def axis(heading: float) -> np.ndarray:
    return np.array([math.cos(heading), math.sin(heading)])


def shape_distance(pattern: str, heading: float, points: np.ndarray) -> np.ndarray:
    """How far each point is from the pattern's defining locus (0 on the pattern)."""
    c = np.array(CENTRE)
    if pattern == "circle":
        return np.abs(np.hypot(*(points - c).T) - RADIUS)
    if pattern == "racetrack":
        # A stadium: the points at distance R from the central segment of length L.
        rel = points - c
        along = np.clip(rel @ axis(heading), -LENGTHS[pattern] / 2, LENGTHS[pattern] / 2)
        nearest = c + along[:, None] * axis(heading)
        return np.abs(np.hypot(*(points - nearest).T) - RADIUS)
    # Figure-8: on a loop about one of the two centres, or on a crossing line through c
    # tangent to both loops.
    length = LENGTHS[pattern]
    beta = math.asin(2 * RADIUS / length)
    out = np.full(len(points), np.inf)
    for sign in (-1.0, 1.0):
        loop = c + sign * length / 2 * axis(heading)
        out = np.minimum(out, np.abs(np.hypot(*(points - loop).T) - RADIUS))
        normal = axis(heading + sign * beta + math.pi / 2)
        out = np.minimum(out, np.abs((points - c) @ normal))
    return out


def samples(path: SegmentPath, ds: float, laps: float = 2.0):
    s = np.arange(0.0, laps * path.length, ds)
    poses = [path.pose(v) for v in s]
    xy = np.array([(p.x, p.y) for p in poses])
    psi = np.array([p.psi for p in poses])
    kappa = np.array([p.kappa for p in poses])
    return s, xy, psi, kappa


@pytest.mark.parametrize("pattern, clockwise, heading", CASES, ids=IDS)
def test_patterns_are_continuous_closed_paths_of_the_right_shape(pattern, clockwise, heading):
    path = build(pattern, clockwise, heading)
    assert path.closed
    assert path.length == pytest.approx(expected_length(pattern), rel=1e-12)
    ds = 2.0
    s, xy, psi, kappa = samples(path, ds)
    steps = np.hypot(*np.diff(xy, axis=0).T)
    # Unit speed in arc length: chords of ds (an arc chord is shorter by ds^3 k^2 / 24).
    np.testing.assert_allclose(steps, ds, rtol=1e-6)
    # The heading is continuous (also across laps) and turns at the curvature: between
    # the curvatures at both ends of a step that straddles a junction.
    turn = np.diff(psi)
    lo = np.minimum(kappa[:-1], kappa[1:]) * ds - 1e-9
    hi = np.maximum(kappa[:-1], kappa[1:]) * ds + 1e-9
    assert np.all((lo <= turn) & (turn <= hi)), "heading jump"
    assert np.mean(np.isclose(turn, kappa[:-1] * ds, rtol=0, atol=1e-9)) > 0.99
    # Each point lies on the pattern's locus, the curvature is 0 or +-1/R.
    assert np.max(shape_distance(pattern, heading, xy)) < 1e-6
    assert set(np.round(np.abs(kappa) * RADIUS, 9)) <= {0.0, 1.0}
    # Closed: a lap later the position repeats.
    np.testing.assert_allclose([path.pose(path.length).x, path.pose(path.length).y],
                               [path.pose(0.0).x, path.pose(0.0).y], atol=1e-6)
    # Direction: the first turn has the requested sense, and a lap turns the heading by
    # -+2 pi (circle, race-track) or 0 (figure-8: one loop each way).
    first_turn = kappa[np.flatnonzero(kappa)[0]]
    assert (first_turn < 0) == clockwise
    lap_gain = path.pose(path.length - 1e-9).psi - path.pose(0.0).psi
    expected_gain = 0.0 if pattern == "figure8" else (-1 if clockwise else 1) * 2 * math.pi
    assert lap_gain == pytest.approx(expected_gain, abs=1e-6)


def test_racetrack_straights_follow_the_heading():
    heading = math.radians(37.0)
    path = build("racetrack", False, heading)
    straight = [seg for seg in path.segments if seg.kappa == 0.0]
    assert len(straight) == 2
    for seg in straight:
        assert math.remainder(seg.psi0 - heading, math.pi) == pytest.approx(0.0, abs=1e-12)
        assert seg.length == LENGTHS["racetrack"]


def test_figure8_crosses_itself_at_the_centre():
    path = build("figure8", False, 0.4)
    assert (path.pose(0.0).x, path.pose(0.0).y) == pytest.approx(CENTRE)
    crossing = path.segments[0].length + path.segments[1].length + path.segments[2].length / 2
    assert (path.pose(crossing).x, path.pose(crossing).y) == pytest.approx(CENTRE, abs=1e-6)


def reference(pattern: str, clockwise: bool, heading: float) -> LoiterReference:
    ref = LoiterReference(build(pattern, clockwise, heading), altitude=500.0, speed=V,
                          entry="paper", phase="time")
    ref.start(3.0, (0.0, 0.0, 0.0), RMIN)
    return ref


@pytest.mark.parametrize("pattern, clockwise, heading", CASES, ids=IDS)
def test_time_derivatives_equal_finite_differences(pattern, clockwise, heading):
    ref = reference(pattern, clockwise, heading)
    dt = 1e-3
    lap = ref.path.length / V
    checked_second = 0
    for t in np.linspace(3.0, 3.0 + 1.5 * lap, 157):
        now, before, after = (ref.sample(t + k * dt).derivs for k in (0, -1, 1))
        q, q1, q2 = now
        # Speed V along the pattern, heading along the velocity, constant altitude.
        assert math.hypot(q1[0], q1[1]) == pytest.approx(V, rel=1e-12)
        assert q1[0] / V == pytest.approx(math.cos(q[3])) and q1[1] / V == pytest.approx(
            math.sin(q[3]))
        assert q[2] == 500.0 and q[4] == 0.0 and not np.any(q1[[2, 4]]) and not np.any(q2[2:])
        # q' is the derivative of q: position to O(dt^2) everywhere (the path is C^1);
        # the heading rate V kappa only where the curvature is the same at t +- dt.
        fd = (after[0] - before[0]) / (2 * dt)
        smooth = before[1][3] == after[1][3]
        # Across a junction the acceleration jumps by V^2/R: O(dt V^2/R) = 0.02 m/s.
        np.testing.assert_allclose(fd[:3], q1[:3], atol=2e-3 if smooth else 2e-2)
        if smooth:
            assert fd[3] == pytest.approx(q1[3], abs=1e-9)
            # q'' is the derivative of q' and the second derivative of q.
            np.testing.assert_allclose((after[1] - before[1]) / (2 * dt), q2, atol=1e-6)
            np.testing.assert_allclose((after[0] - 2 * q + before[0]) / dt**2, q2, atol=2e-2)
            assert math.hypot(q2[0], q2[1]) == pytest.approx(V * abs(q1[3]), rel=1e-12)
            checked_second += 1
    assert checked_second > 140


@pytest.mark.parametrize("clockwise", [False, True])
def test_paper_entry_is_the_papers_circle(clockwise):
    # x = xc + R cos(w t), y = yc + R sin(w t), psi = w t + pi/2, w = V/R (ccw; cw mirrors)
    ref = LoiterReference(pattern_path("circle", CENTRE, RADIUS, 0.0, 0.0, clockwise),
                          altitude=1000.0, speed=V, entry="paper", phase="time")
    ref.start(0.0, (0.0, 0.0, 0.0), RMIN)
    w = (-1 if clockwise else 1) * V / RADIUS  # 0.15 rad/s
    for t in (0.0, 5.0, 20.0, 41.9, 100.0):
        q = ref.sample(t).q
        assert q[0] == pytest.approx(CENTRE[0] + RADIUS * math.cos(w * t), abs=1e-6)
        assert q[1] == pytest.approx(CENTRE[1] + RADIUS * math.sin(w * t), abs=1e-6)
        assert wrap_angle(q[3] - (w * t + math.copysign(math.pi / 2, w))) == pytest.approx(
            0.0, abs=1e-9)
        assert q[2] == 1000.0


def random_poses(rng, count):
    for _ in range(count):
        r = rng.uniform(0.0, 4000.0)
        a = rng.uniform(-math.pi, math.pi)
        yield (CENTRE[0] + r * math.cos(a), CENTRE[1] + r * math.sin(a),
               rng.uniform(-math.pi, math.pi))


@pytest.mark.parametrize("pattern, clockwise, heading", CASES[::2], ids=IDS[::2])
def test_dubins_entry_brings_the_reference_to_the_join_point_with_the_aircraft(
        pattern, clockwise, heading):
    path = build(pattern, clockwise, heading)
    rng = np.random.default_rng(31)
    for pose in random_poses(rng, 4):
        ref = LoiterReference(path, altitude=0.0, speed=V, entry="dubins", phase="time")
        ref.start(10.0, pose, RMIN)
        s0, join = ref.dubins_entry(pose, RMIN)
        assert ref.s0 == s0
        # The reference arrives at the join point when an aircraft flying the shortest
        # Dubins path at V does: at t0 + L / V its pose is at Dubins distance L.
        q = ref.sample(10.0 + join / V).q
        assert dubins_length(pose, (q[0], q[1], q[3]), RMIN) == pytest.approx(join, rel=1e-9,
                                                                                abs=1e-6)
        # And no point of the pattern is much nearer: L(s + ds) <= L(s) + ds, so a finer
        # search can beat the 360-sample one by at most one sample spacing.
        finer = min(dubins_length(pose, (p.x, p.y, p.psi), RMIN)
                    for p in (path.pose(path.length * k / 1440) for k in range(1440)))
        assert finer >= join - path.length / 360 - 1e-6
        assert join >= math.dist(pose[:2], (q[0], q[1])) - 1e-6


def test_join_length_is_the_distance_flown_before_the_pattern():
    path = build("racetrack", False, 0.2)
    pose = (-4000.0, 2500.0, -0.4)
    timed = LoiterReference(path, altitude=0.0, speed=V, entry="dubins", phase="time")
    timed.start(0.0, pose, RMIN)
    assert timed.join_length == pytest.approx(timed.dubins_entry(pose, RMIN)[1])
    assert timed.join_length > 2000.0
    followed = LoiterReference(path, altitude=0.0, speed=V, entry="dubins", phase="path")
    followed.start(0.0, pose, RMIN)
    assert followed.join is not None
    assert followed.join_length == pytest.approx(followed.join.length)
    paper = LoiterReference(path, altitude=0.0, speed=V, entry="paper", phase="time")
    paper.start(0.0, pose, RMIN)
    assert paper.join_length == 0.0


def test_dubins_entry_on_the_pattern_needs_no_join():
    path = build("circle", False, 0.0)
    p = path.pose(1234.0)
    ref = LoiterReference(path, altitude=0.0, speed=V, entry="dubins", phase="time")
    ref.start(0.0, (p.x, p.y, p.psi), RMIN)
    q = ref.sample(0.0).q
    assert math.dist((q[0], q[1]), (p.x, p.y)) < path.length / 360 + 1e-6
    assert abs(wrap_angle(q[3] - p.psi)) < 2 * math.pi / 360 + 1e-9


def test_path_phase_reference_starts_at_the_aircraft_on_a_dubins_entry():
    path = build("racetrack", True, 0.3)
    pose = (-2500.0, 1800.0, 2.0)
    ref = LoiterReference(path, altitude=0.0, speed=V, entry="dubins", phase="path")
    ref.start(0.0, pose, RMIN)
    q = ref.sample(0.0, pose[:2]).q
    # The join path starts at the aircraft's pose: zero error at the start of the leg.
    assert math.dist((q[0], q[1]), pose[:2]) < 1e-6
    assert wrap_angle(q[3] - pose[2]) == pytest.approx(0.0, abs=1e-9)


def test_path_phase_anchors_to_the_nearest_point_plus_lead():
    path = build("circle", False, 0.0)
    ref = LoiterReference(path, altitude=0.0, speed=V, entry="paper", phase="path", lead=50.0)
    ref.start(0.0, (0.0, 0.0, 0.0), RMIN)
    p = path.pose(700.0)
    outside = (p.x + 30 * math.cos(p.psi - math.pi / 2), p.y + 30 * math.sin(p.psi - math.pi / 2))
    assert ref.arc_length(99.0, outside) == pytest.approx(750.0, abs=1e-6)
    q = ref.sample(99.0, outside).q
    expected = path.pose(750.0)
    assert (q[0], q[1]) == pytest.approx((expected.x, expected.y), abs=1e-6)


def sampling_error(brute: float, ds: float = 0.5) -> float:
    """How much farther the nearest of samples ds apart can be than the path itself."""
    return brute - math.sqrt(max(brute**2 - (ds / 2) ** 2, 0.0)) + ds**2 / (8 * RADIUS) + 1e-9


@pytest.mark.parametrize("pattern, clockwise, heading", CASES, ids=IDS)
def test_cross_track_is_the_distance_to_the_path(pattern, clockwise, heading):
    path = build(pattern, clockwise, heading)
    ref = LoiterReference(path, altitude=0.0, speed=V, entry="paper", phase="time")
    dense = np.array([(p.x, p.y) for p in (path.pose(s) for s in
                                           np.arange(0.0, path.length, 0.5))])
    for s in np.linspace(0.0, path.length, 40, endpoint=False):
        p = path.pose(s)
        assert ref.cross_track(np.array([p.x, p.y, 123.0])) < 1e-6
        normal = np.array([-math.sin(p.psi), math.cos(p.psi)])
        for offset in (-60.0, 25.0):
            point = np.array([p.x, p.y]) + offset * normal
            brute = np.min(np.hypot(*(dense - point).T))
            ct = ref.cross_track(point)
            # Never more than the offset (the foot point is on the path), equal to the
            # brute-force distance to 0.5 m samples within their resolution, and equal
            # to the offset unless another branch of the path is nearer (figure-8 centre).
            assert ct <= abs(offset) + 1e-9
            assert brute - sampling_error(brute) <= ct <= brute + 1e-9
            if brute > abs(offset) - 0.01:
                assert ct == pytest.approx(abs(offset), abs=1e-6)


def test_cross_track_random_points_against_brute_force():
    rng = np.random.default_rng(32)
    for pattern, clockwise, heading in CASES[::3]:
        path = build(pattern, clockwise, heading)
        dense = np.array([(p.x, p.y) for p in (path.pose(s) for s in
                                               np.arange(0.0, path.length, 0.5))])
        ref = LoiterReference(path, altitude=0.0, speed=V)
        for point in rng.uniform(-4000, 4000, (40, 2)) + np.array(CENTRE):
            brute = np.min(np.hypot(*(dense - point).T))
            ct = ref.cross_track(point)
            assert brute - sampling_error(brute) <= ct <= brute + 1e-9


def test_segment_path_validation_and_open_paths():
    with pytest.raises(ValueError, match="radius"):
        SegmentPath(0, 0, 0, [("arc", 0.0, 1.0)], closed=True)
    with pytest.raises(ValueError, match="length"):
        SegmentPath(0, 0, 0, [("line", -5.0)], closed=False)
    with pytest.raises(ValueError, match="unknown loiter pattern"):
        pattern_path("square", (0, 0), 1000, 0, 0, False)
    with pytest.raises(ValueError, match="figure8"):
        pattern_path("figure8", (0, 0), 1000, 1500, 0, False)
    line = SegmentPath(0, 0, 0, [("line", 100.0), ("arc", 50.0, math.pi / 2)], closed=False)
    assert line.length == pytest.approx(100 + 25 * math.pi)
    end = line.pose(1e6)  # clamped to the end
    assert (end.x, end.y, end.psi) == pytest.approx((150.0, 50.0, math.pi / 2))
    start = line.pose(-10.0)
    assert (start.x, start.y) == (0.0, 0.0)
    with pytest.raises(ValueError):
        LoiterReference(line, 0.0, V, entry="somewhere")
    with pytest.raises(ValueError):
        LoiterReference(line, 0.0, V, phase="never")


# -- waypoint reference ---------------------------------------------------------------
def test_waypoint_reference_points_at_the_waypoint_with_a_clipped_climb():
    gmax = math.radians(5.0)
    ref = WaypointReference(np.array([1000.0, 1000.0, 1000.0]), np.array([1000.0, 0, 0]), gmax)
    sample = ref.sample(12.0, np.array([0.0, 0.0, 0.0]))
    assert sample.derivs.shape == (3, 5)
    assert not np.any(sample.derivs[1:])  # constant in time
    q = sample.q
    np.testing.assert_array_equal(q[:3], [1000.0, 1000.0, 1000.0])
    assert q[3] == pytest.approx(math.pi / 4)
    assert q[4] == pytest.approx(gmax)  # atan(1000 / 1414) = 35 deg, clipped to 5 deg
    q = ref.sample(0.0, np.array([1000.0, -20000.0, 0.0])).q
    assert q[3] == pytest.approx(math.pi / 2)
    assert q[4] == pytest.approx(math.atan2(1000.0, 21000.0))  # 2.73 deg, not clipped
    q = ref.sample(0.0, np.array([3000.0, 1000.0, 1100.0])).q
    assert q[3] == pytest.approx(math.pi) and q[4] == pytest.approx(-math.atan2(100, 2000))
    assert ref.distance(np.array([0.0, 0.0, 0.0])) == pytest.approx(math.sqrt(3) * 1000)


def test_waypoint_cross_track_is_the_distance_to_the_leg_line():
    ref = WaypointReference(np.array([1000.0, 1000.0, 0.0]), np.array([0.0, 0.0, 0.0]), 0.1)
    assert ref.cross_track(np.array([500.0, 500.0, 0.0])) == pytest.approx(0.0, abs=1e-9)
    assert ref.cross_track(np.array([0.0, 100.0, 50.0])) == pytest.approx(100 / math.sqrt(2))
    assert ref.cross_track(np.array([2000.0, 1900.0, 0.0])) == pytest.approx(100 / math.sqrt(2))
    here = WaypointReference(np.array([10.0, 0.0, 0.0]), np.array([10.0, 0.0, 0.0]), 0.1)
    assert here.cross_track(np.array([13.0, 4.0, 0.0])) == pytest.approx(5.0)


def test_wrap_angle():
    rng = np.random.default_rng(33)
    for a in rng.uniform(-50, 50, 200):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.remainder(w - a, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def _window_minimum(path, pos, last, back, ahead, step=0.5):
    """Brute force: (arc length, distance) of the nearest sampled point in the window."""
    lo, hi = last - back, last + ahead
    if path.closed:
        hi = min(hi, lo + path.length)
    else:
        lo, hi = max(lo, 0.0), min(hi, path.length)
    best = (math.inf, math.inf)
    for s in np.arange(lo, hi + step, step):
        p = path.pose(min(s, hi))
        d = math.hypot(pos[0] - p.x, pos[1] - p.y)
        if d < best[1]:
            best = (min(s, hi) % path.length if path.closed else min(s, hi), d)
    return best


def test_path_progress_clamps_a_segment_to_the_window():
    """A segment whose own nearest point lies outside the window offers its window part.

    Hairpin: 1000 m east, a 180 deg left turn of 100 m radius, 1000 m west. The tracker
    is at s = 500 m when the position's projection on the first leg is 200 m behind it
    (more than the 100 m back window). The old tracker threw the first leg out and
    jumped to the turn's end (s = 1314 m, 702 m away); the window's nearest point is the
    first leg at its back end, s = 400 m.
    """
    path = SegmentPath(0.0, 0.0, 0.0, [("line", 1000.0), ("arc", 100.0, math.pi),
                                       ("line", 1000.0)], closed=False)
    tracker = PathProgress(back=100.0, ahead=1000.0)
    assert tracker.nearest(path, np.array([500.0, 0.0]))[0] == pytest.approx(500.0)
    s, d = tracker.nearest(path, np.array([300.0, 150.0]))
    assert s == pytest.approx(400.0)
    assert d == pytest.approx(math.hypot(100.0, 150.0))


@pytest.mark.parametrize("pattern", ["racetrack", "figure8"])
def test_path_progress_is_the_window_minimum(pattern):
    """Random jumps around a closed pattern: the tracker returns the window's nearest point."""
    path = pattern_path(pattern, CENTRE, RADIUS, LENGTHS[pattern], 0.4, False)
    rng = np.random.default_rng(7)
    back, ahead = 100.0, 1500.0
    tracker = PathProgress(back=back, ahead=ahead)
    last = tracker.nearest(path, np.array(CENTRE) + 3000.0)[0]
    for _ in range(60):
        p = path.pose(last + rng.uniform(-600.0, 2500.0))
        pos = np.array([p.x, p.y]) + rng.normal(0.0, 400.0, 2)
        want = _window_minimum(path, pos, last, back, ahead)
        s, d = tracker.nearest(path, pos)
        # Sampled every 0.5 m: the exact minimum is at most a sampling error below.
        assert want[1] - 0.3 <= d <= want[1] + 1e-9
        p = path.pose(s)
        assert math.hypot(pos[0] - p.x, pos[1] - p.y) == pytest.approx(d, abs=1e-6)
        last = s

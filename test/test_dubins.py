"""Dubins path length against closed forms and an independent sampled search.

The search builds every CSC and CCC candidate geometrically -- first turn swept over a
fine grid, the rest of the word completed by tangency, the roots of the tangency
condition refined by bisection -- and then flies each candidate by integrating the
unicycle x' = cos psi, y' = sin psi, psi' = kappa, checking that it really ends at the
goal pose. The shortest verified candidate must equal ``dubins_length``.
"""

import math

import numpy as np
import pytest

from liepc_guidance.core.dubins import dubins_length, dubins_path

TWO_PI = 2 * math.pi
RHO = 404.558


def arc(pose, turn: int, angle: float, rho: float):
    """End pose of an arc of ``angle`` >= 0 rad turning left (+1) or right (-1)."""
    x, y, psi = pose
    end = psi + turn * angle
    return (x + turn * rho * (math.sin(end) - math.sin(psi)),
            y - turn * rho * (math.cos(end) - math.cos(psi)), end)


def centre(pose, turn: int, rho: float):
    x, y, psi = pose
    return np.array([x - turn * rho * math.sin(psi), y + turn * rho * math.cos(psi)])


def integrate(start, segments, rho: float, steps: int = 200):
    """Fly ``segments`` [(kind, turn, amount)] with RK4; kind 'C' amount = angle, 'S' = m."""
    state = np.array(start, dtype=float)
    for kind, turn, amount in segments:
        length = amount * rho if kind == "C" else amount
        kappa = turn / rho if kind == "C" else 0.0
        if length == 0:
            continue
        ds = length / steps

        def rhs(s, kappa=kappa):
            return np.array([math.cos(s[2]), math.sin(s[2]), kappa])

        for _ in range(steps):
            k1 = rhs(state)
            k2 = rhs(state + 0.5 * ds * k1)
            k3 = rhs(state + 0.5 * ds * k2)
            k4 = rhs(state + ds * k3)
            state = state + ds / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def bisect(func, a: float, b: float, iterations: int = 60) -> float:
    fa = func(a)
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        fm = func(mid)
        if (fm > 0) == (fa > 0):
            a, fa = mid, fm
        else:
            b = mid
    return 0.5 * (a + b)


def csc(start, goal, t: float, turns, rho: float):
    """Complete a CSC word after a first arc of t rad: (perpendicular miss, segments)."""
    t1, t3 = turns
    p1 = arc(start, t1, t, rho)
    q = (t3 * (goal[2] - p1[2])) % TWO_PI
    # Pose before the final arc: fly the final arc backwards from the goal.
    back = arc((goal[0], goal[1], goal[2] + math.pi), -t3, q, rho)
    d = np.array([back[0] - p1[0], back[1] - p1[1]])
    heading = np.array([math.cos(p1[2]), math.sin(p1[2])])
    along = float(d @ heading)
    perp = float(-d[0] * heading[1] + d[1] * heading[0])
    return perp, [("C", t1, t), ("S", 0, along), ("C", t3, q)], along


def ccc(start, goal, t: float, turn: int, rho: float):
    """Complete a CCC word after a first arc of t rad: (centre distance - 2 rho, segments)."""
    p1 = arc(start, turn, t, rho)
    c2, c3 = centre(p1, -turn, rho), centre(goal, turn, rho)
    m = 0.5 * (c2 + c3)
    psi_m = math.atan2(m[1] - c2[1], m[0] - c2[0]) - turn * math.pi / 2
    p = (-turn * (psi_m - p1[2])) % TWO_PI
    q = (turn * (goal[2] - psi_m)) % TWO_PI
    miss = float(np.linalg.norm(c2 - c3)) - 2 * rho
    return miss, [("C", turn, t), ("C", -turn, p), ("C", turn, q)], 0.0


WORDS = {"LSL": (csc, (1, 1)), "RSR": (csc, (-1, -1)), "LSR": (csc, (1, -1)),
         "RSL": (csc, (-1, 1)), "LRL": (ccc, 1), "RLR": (ccc, -1)}


def _word_candidates(build, word, start, goal, rho: float, grid: np.ndarray):
    """Lengths of the verified paths of one word (one per root of its tangency condition)."""
    def miss_at(t: float) -> float:
        return build(start, goal, t, word, rho)[0]

    values = [miss_at(t) for t in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if fa != 0 and (fa > 0) == (fb > 0):
            continue
        miss, segments, along = build(start, goal, bisect(miss_at, a, b), word, rho)
        if abs(miss) > 1e-6 * rho or along < 0:
            continue  # a jump of the completion, not a root; or a backwards line
        end = integrate(start, segments, rho)
        if (np.hypot(end[0] - goal[0], end[1] - goal[1]) > 1e-6 * rho
                or abs(math.remainder(end[2] - goal[2], TWO_PI)) > 1e-6):
            continue
        yield sum(x * rho if kind == "C" else x for kind, _, x in segments)


def sampled_shortest(start, goal, rho: float, samples: int = 360) -> tuple[float, str]:
    """(length, word) of the shortest CSC/CCC path found by sampling and flying candidates."""
    grid = np.linspace(0.0, TWO_PI, samples + 1)
    best, best_word = math.inf, ""
    for name, (build, word) in WORDS.items():
        for length in _word_candidates(build, word, start, goal, rho, grid):
            if length < best:
                best, best_word = length, name
    return best, best_word


def random_poses(rng, count: int, spread: float):
    for _ in range(count):
        yield (tuple(rng.uniform(-spread, spread, 2)) + (rng.uniform(-math.pi, math.pi),),
               tuple(rng.uniform(-spread, spread, 2)) + (rng.uniform(-math.pi, math.pi),))


@pytest.mark.parametrize("spread", [300.0, 1500.0, 6000.0])
def test_equals_the_shortest_sampled_and_integrated_path(spread):
    rng = np.random.default_rng(int(spread))
    words = set()
    for start, goal in random_poses(rng, 6, spread):
        expected, word = sampled_shortest(start, goal, RHO)
        assert math.isfinite(expected)
        assert dubins_length(start, goal, RHO) == pytest.approx(expected, rel=1e-7, abs=1e-6)
        words.add(word)
    assert len(words) >= 2  # several words are optimal somewhere


def test_ccc_words_are_optimal_for_close_poses_and_match():
    # Close, nearly opposite poses (d < 4 rho): a three-arc word is the shortest.
    rng = np.random.default_rng(23)
    found = set()
    for _ in range(12):
        start = (0.0, 0.0, 0.0)
        goal = (rng.uniform(-150, 150), rng.uniform(-150, 150), math.pi + rng.uniform(-0.5, 0.5))
        expected, word = sampled_shortest(start, goal, RHO, samples=360)
        assert dubins_length(start, goal, RHO) == pytest.approx(expected, rel=1e-7)
        found.add(word)
    assert found & {"LRL", "RLR"}


def test_is_at_least_the_straight_line_distance():
    rng = np.random.default_rng(21)
    for start, goal in random_poses(rng, 300, 3000.0):
        d = math.hypot(goal[0] - start[0], goal[1] - start[1])
        length = dubins_length(start, goal, RHO)
        assert length >= d - 1e-9
        # An upper bound: a turn of at most a full circle to face the goal, a line, and
        # at most a full circle to take its heading (a CSC word, so never longer).
        assert length <= d + 4 * math.pi * RHO + 1e-9


@pytest.mark.parametrize("distance", [10.0, 500.0, 5000.0])
def test_straight_ahead(distance):
    assert dubins_length((0, 0, 0), (distance, 0, 0), RHO) == pytest.approx(distance)
    psi = 2.1  # any direction
    goal = (distance * math.cos(psi), distance * math.sin(psi), psi)
    assert dubins_length((0, 0, psi), goal, RHO) == pytest.approx(distance, rel=1e-12)


def test_same_pose_is_zero():
    assert dubins_length((12.0, -5.0, 1.0), (12.0, -5.0, 1.0), RHO) == pytest.approx(0.0,
                                                                                     abs=1e-9)


def test_u_turns():
    # Half a circle to the parallel track 2 rho to the left (or right): pi rho.
    assert dubins_length((0, 0, 0), (0, 2 * RHO, math.pi), RHO) == pytest.approx(math.pi * RHO)
    assert dubins_length((0, 0, 0), (0, -2 * RHO, math.pi), RHO) == pytest.approx(math.pi * RHO)
    # A wider U-turn: two quarter circles joined by the straight d - 2 rho.
    d = 3000.0
    assert dubins_length((0, 0, 0), (0, d, math.pi), RHO) == pytest.approx(
        math.pi * RHO + d - 2 * RHO)


def test_quarter_turn_and_a_line():
    # A quarter circle left ends at (rho, rho) heading north; then 700 m straight on.
    assert dubins_length((0, 0, 0), (RHO, RHO + 700.0, math.pi / 2), RHO) == pytest.approx(
        math.pi / 2 * RHO + 700.0)


def test_full_circle_to_a_point_just_behind():
    # A pose 1 m directly behind on the same heading: a near-full loop is needed. The
    # best is a CCC word (R L R) of about 2 pi rho; it is never shorter than pi rho.
    length = dubins_length((0, 0, 0), (-1.0, 0, 0), RHO)
    assert math.pi * RHO < length < 2 * math.pi * RHO + 2.0
    assert length == pytest.approx(sampled_shortest((0, 0, 0), (-1.0, 0, 0), RHO)[0], rel=1e-7)


def mirror(p):
    return (p[0], -p[1], -p[2])


def reverse(p):
    return (p[0], p[1], p[2] + math.pi)


def move(p, angle: float = 0.7, dx: float = 123.0, dy: float = -456.0):
    c, s = math.cos(angle), math.sin(angle)
    return (c * p[0] - s * p[1] + dx, s * p[0] + c * p[1] + dy, p[2] + angle)


def test_symmetries():
    rng = np.random.default_rng(22)
    for start, goal in random_poses(rng, 50, 2000.0):
        length = dubins_length(start, goal, RHO)
        # Mirror image (left <-> right) and time reversal give the same length.
        assert dubins_length(mirror(start), mirror(goal), RHO) == pytest.approx(length, rel=1e-9)
        assert dubins_length(reverse(goal), reverse(start), RHO) == pytest.approx(length,
                                                                                  rel=1e-9)
        # Rigid motion invariance and scaling.
        assert dubins_length(move(start), move(goal), RHO) == pytest.approx(length, rel=1e-9)
        scaled = dubins_length((2 * start[0], 2 * start[1], start[2]),
                               (2 * goal[0], 2 * goal[1], goal[2]), 2 * RHO)
        assert scaled == pytest.approx(2 * length, rel=1e-9)


def test_dubins_path_moves_fly_to_the_goal_with_the_shortest_length():
    rng = np.random.default_rng(24)
    for start, goal in random_poses(rng, 25, 2500.0):
        moves = dubins_path(start, goal, RHO)
        assert 1 <= len(moves) <= 3
        segments = [("S", 0, m[1]) if m[0] == "line" else ("C", int(math.copysign(1, m[2])),
                                                           abs(m[2]))
                    for m in moves]
        assert all(m[1] == RHO for m in moves if m[0] == "arc")
        end = integrate(start, segments, RHO)
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 1e-6 * RHO
        assert math.remainder(end[2] - goal[2], TWO_PI) == pytest.approx(0.0, abs=1e-6)
        length = sum(m[1] if m[0] == "line" else RHO * abs(m[2]) for m in moves)
        assert length == pytest.approx(dubins_length(start, goal, RHO), rel=1e-9)


def test_bad_radius_is_rejected():
    with pytest.raises(ValueError, match="radius"):
        dubins_length((0, 0, 0), (1, 1, 0), 0.0)

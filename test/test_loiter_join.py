"""The loiter join planned for the airframe that flies it (dubins.flyable_join, RollLimits).

Geometry against the plain Dubins entry and hand-computed roll times; a short closed loop on
the f16's kinematic stand-in; the JSBSim f16 flight (slow).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from liepc_guidance.core import loiter_entry
from liepc_guidance.core.dubins import (
    ARRIVAL_BAND,
    ARRIVAL_DRIFT_SHARE,
    NEGLIGIBLE_MOVE,
    RollLimits,
    dubins_path,
    dubins_paths,
    flyable_join,
    two_arc_join,
    without_slivers,
)
from liepc_guidance.core.metrics import CAPTURE_THRESHOLD, time_to_capture
from liepc_guidance.core.references import LoiterReference, SegmentPath, pattern_path

G = 9.81 * 0.845                 # the f16's model g (turn-rate factor)
F16 = RollLimits(150.0, G, math.radians(25.0))
F16_RHO = 1.1 * 988.0            # join radius: 1.1 R_min


def banks_of(moves: list[tuple], rho: float) -> list[float]:
    """Signed curvature of every move that is not negligible (1/m)."""
    out = []
    for m in moves:
        length = m[1] if m[0] == "line" else abs(m[1] * m[2])
        if length >= NEGLIGIBLE_MOVE * rho:
            out.append(0.0 if m[0] == "line" else math.copysign(1.0 / m[1], m[2]))
    return out


def end_pose(start, moves):
    path = SegmentPath(*start, moves, closed=False)
    return path.pose(path.length), path.length


@pytest.mark.parametrize("pattern", ["circle", "racetrack"])
def test_without_a_rate_limit_it_is_the_plain_shortest_join(pattern):
    rng = np.random.default_rng(3)
    path = pattern_path(pattern, (0.0, 0.0), 600.0, 2000.0, 0.3, False)
    free = RollLimits(150.0, 9.81, 0.0)
    for _ in range(6):
        pose = (float(rng.uniform(-3000, 3000)), float(rng.uniform(-3000, 3000)),
                float(rng.uniform(-math.pi, math.pi)))
        ref = LoiterReference(path, 0.0, 150.0)
        s0, length = ref.dubins_entry(pose, 550.0)
        goal = path.pose(s0 + length)
        plain = dubins_path(pose, (goal.x, goal.y, goal.psi), 550.0)
        assert flyable_join(pose, path, 550.0, free) == plain


def test_roll_time_by_hand():
    # Left arc at 1.1 R_min, a straight, onto the circle of 1500 m: roll in, out, in.
    rho, kappa_end = F16_RHO, 1.0 / 1500.0
    bank = math.atan(150.0**2 / (G * rho))
    bank_end = math.atan(150.0**2 * kappa_end / G)
    rate = math.radians(25.0)
    long_line = [("arc", rho, 2.0), ("line", 1000.0)]
    assert F16.roll_time(long_line, 0.0, kappa_end, rho) == pytest.approx(
        (2 * bank + bank_end) / rate)
    # A straight flown in less than the roll out of the arc counts the shortfall again.
    short_line = [("arc", rho, 2.0), ("line", 150.0)]
    assert F16.roll_time(short_line, 0.0, kappa_end, rho) == pytest.approx(
        (2 * bank + bank_end) / rate + (bank / rate - 1.0))
    # A negligible arc is no bank change.
    tiny = [("arc", rho, 2.0), ("arc", rho, -0.5 * NEGLIGIBLE_MOVE), ("line", 1000.0)]
    assert F16.roll_time(tiny, 0.0, kappa_end, rho) == pytest.approx(
        F16.roll_time(long_line, 0.0, kappa_end, rho))


def test_arrival_drift_and_its_cost_by_hand():
    # A right arc at R_min onto the left circle of 1500 m: 70 + 61 deg to roll at 25 deg/s.
    rho, kappa_end = 988.0, 1.0 / 1500.0
    b1, b2 = math.atan(150.0**2 / (G * rho)), math.atan(150.0**2 * kappa_end / G)
    roll = (b1 + b2) / math.radians(25.0)
    drift = (1.0 / rho + kappa_end) * (150.0 * roll) ** 2 / ARRIVAL_DRIFT_SHARE
    assert F16.arrival_drift(-1.0 / rho, kappa_end) == pytest.approx(drift)
    assert 150.0 < drift < 190.0                  # what the f16 flew on JSBSim
    # a left arc the same way (70 -> 61 deg) or a straight (0 -> 61) stays in the band
    assert F16.arrival_drift(1.0 / rho, kappa_end) < 1.0
    assert F16.arrival_drift(0.0, kappa_end) < ARRIVAL_BAND
    assert F16.come_back_time(ARRIVAL_BAND, rho) == 0.0
    assert F16.come_back_time(drift, rho) == pytest.approx(
        4.0 * math.sqrt(rho * (drift - ARRIVAL_BAND)) / 150.0)
    # roll_time adds it to the rolls of a join that arrives on that right arc
    moves = [("line", 1000.0), ("arc", rho, -1.0)]
    assert F16.roll_time(moves, 0.0, kappa_end, rho) == pytest.approx(
        (2 * b1 + b2) / math.radians(25.0) + F16.come_back_time(drift, rho))
    # no rate limit: no drift
    assert RollLimits(150.0, G, 0.0).arrival_drift(-1.0 / rho, kappa_end) == 0.0


def _last_kappa(moves: list[tuple], rho: float) -> float:
    return banks_of(moves, rho)[-1]


@pytest.mark.parametrize("pose", [(2500.0, 0.0, 0.0), (2795.0, 0.0, 0.0),
                                  (1500.0, -295.0, -math.pi / 2)])
def test_f16_heading_away_does_not_arrive_on_a_turn_against_the_circle(pose, monkeypatch):
    # 1000 m outside heading away (and its led pose), on the circle the wrong way: the
    # cheapest join by roll time alone arrives on a right arc onto the left circle.
    path = pattern_path("circle", (0.0, 0.0), 1500.0, 0.0, 0.0, False)
    join = flyable_join(pose, path, 988.0, F16)
    kappa_end = 1.0 / 1500.0
    assert F16.arrival_drift(_last_kappa(join, 988.0), kappa_end) <= ARRIVAL_BAND
    end, length = end_pose(pose, join)
    assert math.hypot(end.x, end.y) == pytest.approx(1500.0, abs=0.02 * length)

    def cost(moves, kappa_end):
        flown = sum(m[1] if m[0] == "line" else abs(m[1] * m[2]) for m in moves)
        return flown / 150.0 + F16.roll_time(moves, 0.0, kappa_end, 988.0)

    # the cheapest of every word and two-arc join to 720 sampled poses (brute force; the
    # planner samples 360, so a pose between two of its samples may be a little cheaper)
    best = cost(join, 1.0 / 1500.0)
    for i in range(720):
        p = path.pose(path.length * i / 720)
        goal = (p.x, p.y, p.psi)
        others = [m for _, _, m in dubins_paths(pose, goal, 988.0)]
        others += [j[1] for j in (two_arc_join(pose, goal, 988.0, side)
                                  for side in (1.0, -1.0)) if j is not None]
        assert min(cost(m, p.kappa) for m in others) > best - 0.2
    # without the come-back cost the choice is a right arc at R_min or 1.2-1.4 R_min onto
    # the left circle, which drifts 150-190 m
    monkeypatch.setattr(RollLimits, "come_back_time", lambda self, drift, rho: 0.0)
    old = _last_kappa(flyable_join(pose, path, 988.0, F16), 988.0)
    assert old < -1.0 / (1.5 * 988.0)
    assert F16.arrival_drift(old, kappa_end) > 5 * ARRIVAL_BAND


def test_two_arc_join_ends_on_the_goal_on_a_wider_internally_tangent_arc():
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(200):
        start = (float(rng.uniform(-2000, 2000)), float(rng.uniform(-2000, 2000)),
                 float(rng.uniform(-math.pi, math.pi)))
        goal = (float(rng.uniform(-2000, 2000)), float(rng.uniform(-2000, 2000)),
                float(rng.uniform(-math.pi, math.pi)))
        for side in (1.0, -1.0):
            join = two_arc_join(start, goal, 500.0, side)
            if join is None:
                continue
            found += 1
            length, moves = join
            end, flown = end_pose(start, moves)
            assert (end.x, end.y) == pytest.approx(goal[:2], abs=1e-6)
            assert math.cos(end.psi - goal[2]) == pytest.approx(1.0, abs=1e-9)
            assert flown == pytest.approx(length)
            assert all(m[0] == "arc" and math.copysign(1.0, m[2]) == side for m in moves)
            wide = moves[-1][1]
            assert wide > 500.0
            # internally tangent: the centres are r2 - rho apart
            c1 = (start[0] - side * 500.0 * math.sin(start[2]),
                  start[1] + side * 500.0 * math.cos(start[2]))
            c2 = (goal[0] - side * wide * math.sin(goal[2]),
                  goal[1] + side * wide * math.cos(goal[2]))
            assert math.dist(c1, c2) == pytest.approx(wide - 500.0, abs=1e-6)
            # never shorter than the shortest Dubins path
            assert length >= min(w[1] for w in dubins_paths(start, goal, 500.0)) - 1e-6
    assert found > 50


def _reversing_slivers(moves: list[tuple], rho: float, kappa: float) -> list[tuple]:
    """Arcs shorter than NEGLIGIBLE_MOVE * rho that turn against the move before them."""
    out = []
    for m in moves:
        if m[0] == "arc" and abs(m[1] * m[2]) < NEGLIGIBLE_MOVE * rho and kappa * m[2] <= 0:
            out.append(m)
        kappa = 0.0 if m[0] == "line" else math.copysign(1.0 / m[1], m[2])
    return out


def test_a_leading_sliver_against_the_bank_is_flown_at_that_bank():
    rho = 988.0
    sliver = ("arc", rho, -0.0035)                    # 3.5 m right: under 0.02 rho
    # from wings level: straight, merged with the straight after it
    assert without_slivers([sliver, ("line", 400.0), ("arc", rho, 2.0)], rho) == [
        ("line", 400.0 + rho * 0.0035), ("arc", rho, 2.0)]
    # at a left bank: flown at that bank (same length); a sliver the same way is kept
    out = without_slivers([sliver, ("arc", 3000.0, 0.3)], rho, 1.0 / 1500.0)
    assert out[0] == ("arc", 1500.0, pytest.approx(rho * 0.0035 / 1500.0))
    same = [("arc", rho, 0.01), ("arc", 3000.0, 0.3)]
    assert without_slivers(same, rho, 1.0 / 1500.0) == same
    later = [("arc", rho, 2.0), ("line", 200.0), sliver]      # not the first move: kept
    assert without_slivers(later, rho) == later
    # the end moves by about the sliver's heading change times the rest's length
    before = end_pose((0.0, 0.0, 0.0), [sliver, ("line", 400.0)])[0]
    after = end_pose((0.0, 0.0, 0.0), without_slivers([sliver, ("line", 400.0)], rho))[0]
    assert math.hypot(after.x - before.x, after.y - before.y) < 0.0035 * 410.0


def test_f16_inside_its_circle_along_it_starts_straight_not_at_a_sliver_of_bank():
    # JSBSim f16 from (0, -700) heading east, planned from its led pose (295, -700): the
    # sampled pattern pose made the join's first move a 0.2 deg right arc at R_min,
    # flown at -70 deg of bank (capture 43.6 s; straight 34.1 s, NPFG 29.9 s).
    path = pattern_path("circle", (0.0, 0.0), 1500.0, 0.0, 0.0, False)
    for pose in [(0.0, -700.0, 0.0), (295.0, -700.0, 0.0), (500.0, 0.0, math.pi / 2)]:
        join = flyable_join(pose, path, 988.0, F16)
        assert join[0][0] == "line"
        assert _reversing_slivers(join, 988.0, 0.0) == []
        # its end is off the circle by at most the sliver's heading change (< 0.02 rad)
        # times the join's length (replanned once the straight is flown)
        end, length = end_pose(pose, join)
        assert math.hypot(end.x, end.y) == pytest.approx(1500.0, abs=0.02 * length)


def _cost(moves: list[tuple], kappa_end: float) -> float:
    length = sum(m[1] if m[0] == "line" else abs(m[1] * m[2]) for m in moves)
    return length / 150.0 + F16.roll_time(moves, 0.0, kappa_end, F16_RHO)


def test_f16_from_the_centre_spirals_in_on_the_cheapest_join():
    path = pattern_path("circle", (0.0, 0.0), 1500.0, 0.0, 0.0, False)
    ref = LoiterReference(path, 0.0, 150.0)
    s0, _ = ref.dubins_entry((0.0, 0.0, 0.0), F16_RHO)
    goal = path.pose(s0 + ref.dubins_entry((0.0, 0.0, 0.0), F16_RHO)[1])
    shortest = dubins_path((0.0, 0.0, 0.0), (goal.x, goal.y, goal.psi), F16_RHO)
    join = flyable_join((0.0, 0.0, 0.0), path, F16_RHO, F16)
    signs = [math.copysign(1, k) for k in banks_of(shortest, F16_RHO) if k]
    assert signs.count(-1) >= 1 and signs.count(1) >= 1   # shortest: RLR, two reversals
    # chosen: the arc at the join radius, then a wider left arc onto the circle (NPFG's
    # spiral): 70 -> about 40 -> 61 deg of bank, no roll-out to wings level.
    assert [m[0] for m in join] == ["arc", "arc"]
    assert all(m[2] > 0 for m in join) and join[0][1] == F16_RHO and join[1][1] > 1500.0
    end, length = end_pose((0.0, 0.0, 0.0), join)
    assert math.hypot(end.x, end.y) == pytest.approx(1500.0, abs=1e-6)
    assert math.cos(end.psi - (math.atan2(end.y, end.x) + math.pi / 2)) == pytest.approx(1.0)
    short_len = end_pose((0.0, 0.0, 0.0), shortest)[1]
    assert short_len < length < 1.2 * short_len
    # and it is the cheapest of every word and two-arc join to every sampled pattern pose
    # (brute force, 720 samples against the planner's 360).
    cost = _cost(join, 1.0 / 1500.0)
    for i in range(0, 720):
        p = path.pose(path.length * i / 720)
        goal = (p.x, p.y, p.psi)
        others = [m for _, _, m in dubins_paths((0.0, 0.0, 0.0), goal, F16_RHO)]
        others += [j[1] for j in (two_arc_join((0.0, 0.0, 0.0), goal, F16_RHO, side)
                                  for side in (1.0, -1.0)) if j is not None]
        for moves in others:
            assert _cost(moves, p.kappa) > cost - 0.05


def _f16_join_from_the_centre() -> LoiterReference:
    """The f16's join onto a 1500 m circle from its centre (path phase, roll limits)."""
    path = pattern_path("circle", (0.0, 0.0), 1500.0, 0.0, 0.0, False)
    ref = LoiterReference(path, 0.0, 150.0, phase="path", join_radius_factor=1.0, roll=F16)
    ref.start(0.0, (0.0, 0.0, 0.0), F16_RHO)
    return ref


def test_the_join_is_replanned_once_its_first_turn_is_flown():
    ref = _f16_join_from_the_centre()
    first = ref.join.segments[0]
    inside = first.pose(0.5 * first.length)
    assert not ref.first_turn_flown((inside.x, inside.y))
    # 100 m outside the plan after its first turn (the f16 on JSBSim was 80 m out).
    past = ref.join.pose(first.length + 50.0)
    off = (past.x + 100.0 * math.sin(past.psi), past.y - 100.0 * math.cos(past.psi))
    assert ref.first_turn_flown(off)
    old = ref.join
    ref.replan_join((off[0], off[1], past.psi), F16_RHO, first.kappa)
    assert ref.replanned and ref.join is not old
    assert (ref.join.segments[0].x0, ref.join.segments[0].y0) == pytest.approx(off)
    end = ref.join.pose(ref.join.length)
    assert math.hypot(end.x, end.y) == pytest.approx(1500.0, abs=1e-6)
    assert math.cos(end.psi - (math.atan2(end.y, end.x) + math.pi / 2)) == pytest.approx(1.0)
    # its first bank change starts at the arc's bank: the cheapest from there (brute force
    # over the planner's own candidates at 720 samples)
    moves = [("arc", 1 / abs(g.kappa), g.kappa * g.length) if g.kappa else ("line", g.length)
             for g in ref.join.segments]
    cost = ref.join.length / 150.0 + F16.roll_time(moves, first.kappa, 1.0 / 1500.0, F16_RHO)
    pose = (off[0], off[1], past.psi)
    for i in range(0, 720):
        p = ref.path.pose(ref.path.length * i / 720)
        goal = (p.x, p.y, p.psi)
        others = [(w[1], w[2]) for w in dubins_paths(pose, goal, F16_RHO)]
        others += [j for j in (two_arc_join(pose, goal, F16_RHO, side) for side in (1, -1))
                   if j is not None]
        for length, moves in others:
            other = length / 150.0 + F16.roll_time(moves, first.kappa, p.kappa, F16_RHO)
            assert other > cost - 0.05


def test_follow_loiter_replans_on_the_f16_stand_in():
    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import fly

    replans = []
    plain = LoiterReference.start_replan   # the replans' searches (run over steps)

    def counted(self, *args):
        replans.append((self.replanned, self.since_replan))
        plain(self, *args)

    LoiterReference.start_replan = counted
    try:
        scenario = scenarios.select(["f16_loiter"])[0]
        mission, result, flown = fly(scenario, {c.key: c for c in scenarios.CONTROLLERS}[
            "liepc_best"], "kinematic")
    finally:
        LoiterReference.start_replan = plain
    # once after the first turn, then every roll time constant (1.8 s) while as much
    # of the join is left and the aircraft is off it
    assert len(replans) >= 2 and not replans[0][0]
    tau = flown.bank_lag * loiter_entry.JOIN_REPLAN_LAGS
    assert all(done and since >= tau - 1e-9 for done, since in replans[1:])
    from liepc_guidance.core import bounds
    xt = np.abs(np.hypot(result.state[:, 0], result.state[:, 1]) - mission.legs[0].radius)
    capture = time_to_capture(result.t, xt, CAPTURE_THRESHOLD)
    bound = bounds.capture_time((0.0, 0.0, 0.0), mission.legs[0].path(), flown.params)
    # 46.62 s against the bound's 31.3 s (1.49x: the f16 bound 1.5x). Replanned
    # every tau whatever the distance to the join: 35.76 s (1.14x), but the c172x in
    # turbulence lost its goal against L1 (loiter_entry.JOIN_REPLAN_OFF_M); replanned once:
    # 51.3 s, 1.64x; before the two-arc joins and the replan 56.34 s, 1.80x
    assert capture < 1.5 * bound


def test_the_join_is_replanned_every_interval_while_that_much_is_left():
    ref = _f16_join_from_the_centre()
    first = ref.join.segments[0]
    on_first = first.pose(0.5 * first.length)
    assert not ref.replan_due((on_first.x, on_first.y), 10.0, 2.0)   # first turn not flown
    past = ref.join.pose(first.length + 50.0)
    assert ref.replan_due((past.x, past.y), 0.02, 2.0)     # the first replan: at once
    ref.replan_join((past.x, past.y, past.psi), F16_RHO, first.kappa)
    start = ref.join.pose(0.0)
    assert not ref.replan_due((start.x, start.y), 1.98, 2.0)   # 1.98 s < 2 s
    assert ref.replan_due((start.x, start.y), 0.02, 2.0)       # 2 s since the replan
    assert not ref.replan_due((start.x, start.y), 5.0, 0.0)    # interval 0: once only
    # less than 2 s (300 m at 150 m/s) of join left: no more replans
    near_end = ref.join.pose(ref.join.length - 290.0)
    ref.since_replan = 0.0
    assert not ref.replan_due((near_end.x, near_end.y), 3.0, 2.0)
    well_before = ref.join.pose(ref.join.length - 310.0)
    assert ref.replan_due((well_before.x, well_before.y), 0.0, 2.0)
    # on the join: kept; beyond off_plan m from it: planned again
    ref.since_replan = 0.0
    assert not ref.replan_due((well_before.x, well_before.y), 3.0, 2.0, off_plan=10.0)
    side = (well_before.x - 10.5 * math.sin(well_before.psi),
            well_before.y + 10.5 * math.cos(well_before.psi))
    assert ref.replan_due(side, 0.0, 2.0, off_plan=10.0)


def _f16_loiter_capture(plant: str, plain: bool, monkeypatch) -> float:
    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import fly
    if plain:
        monkeypatch.setattr(loiter_entry, "join_roll_limits", lambda fly, params: None)
    scenario = scenarios.select(["f16_loiter"])[0]
    controller = {c.key: c for c in scenarios.CONTROLLERS}["liepc_best"]
    mission, result, _ = fly(scenario, controller, plant)
    xt = np.abs(np.hypot(result.state[:, 0], result.state[:, 1]) - mission.legs[0].radius)
    return time_to_capture(result.t, xt, CAPTURE_THRESHOLD)


def test_f16_stand_in_captures_sooner_on_the_flyable_join(monkeypatch):
    # Kinematic stand-in (first-order 1.97 s lag, 25 deg/s), the file's join at R_min from
    # the led pose: 51.3 s against 68.66 s (before capture8 56.34 s; from the aircraft's
    # pose, before capture6: 58.14 s against 60.7 s; at 1.1 R_min, before f16cap5: 58.98 s
    # against 64.7 s).
    flyable = _f16_loiter_capture("kinematic", False, monkeypatch)
    plain = _f16_loiter_capture("kinematic", True, monkeypatch)
    assert flyable < plain - 2.0


@pytest.mark.slow
def test_jsbsim_f16_captures_sooner_on_the_flyable_join(monkeypatch):
    pytest.importorskip("jsbsim")
    # JSBSim f16 (load-factor feed-forward, join at R_min from the led pose, two-arc
    # joins, replanned after the first turn, then every roll time constant): 37.78 s;
    # replanned once 38.52 s against 56.22 s (before capture8
    # 41.68 s; from the aircraft's pose 44.4 s against 51.5 s; before f16cap5: 54.7 s
    # against 56.4 s).
    flyable = _f16_loiter_capture("jsbsim:f16", False, monkeypatch)
    plain = _f16_loiter_capture("jsbsim:f16", True, monkeypatch)
    assert flyable < plain - 1.0


def test_join_pose_is_the_led_pose_with_a_lead_factor():
    # From the centre, wings level, heading east: the led pose is V tau straight ahead;
    # turning at the estimated bank it lies on that turn's arc (estimation.lead_state).
    from liepc_guidance.core.models import ModelParams
    from liepc_guidance.core.types import AircraftState, FlyableParams
    params = ModelParams(speed=50.0)
    state = AircraftState(np.array([10.0, 20.0, 0.0, 0.3, 0.0]))
    own = loiter_entry.join_pose(state, FlyableParams(), params, 0.0, 0.99)
    assert own == (10.0, 20.0, 0.3)
    led = loiter_entry.join_pose(state, FlyableParams(join_lead_factor=1.0), params, 0.0, 0.99)
    assert led == pytest.approx((10.0 + 49.5 * math.cos(0.3), 20.0 + 49.5 * math.sin(0.3), 0.3))
    bank = math.radians(30.0)
    turn = params.gravity * math.tan(bank) / 50.0 * 0.99
    led = loiter_entry.join_pose(state, FlyableParams(join_lead_factor=1.0), params, bank, 0.99)
    assert led[2] == pytest.approx(0.3 + turn)
    radius = 50.0**2 / (params.gravity * math.tan(bank))
    centre = (10.0 - radius * math.sin(0.3), 20.0 + radius * math.cos(0.3))
    assert math.dist(led[:2], centre) == pytest.approx(radius)   # on the turn circle
    # no lag lead: the aircraft's own pose whatever the factor
    assert loiter_entry.join_pose(state, FlyableParams(join_lead_factor=1.0), params,
                                  bank, 0.0) == own


def _c172x_loiter_capture(controller: str, lead_factor: float | None, monkeypatch,
                          plant: str = "kinematic") -> float:
    from dataclasses import replace

    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import fly
    if lead_factor is not None:
        from liepc_guidance.core import guidance
        plain = loiter_entry.join_pose
        monkeypatch.setattr(guidance, "join_pose", lambda state, fly, *args: plain(
            state, replace(fly, join_lead_factor=lead_factor), *args))
    scenario = scenarios.select(["c172x_loiter"])[0]
    mission, result, _ = fly(scenario, {c.key: c for c in scenarios.CONTROLLERS}[controller],
                             plant)
    xt = np.abs(np.hypot(result.state[:, 0], result.state[:, 1]) - mission.legs[0].radius)
    return time_to_capture(result.t, xt, CAPTURE_THRESHOLD)


def test_c172x_stand_in_captures_no_later_than_npfg_from_the_led_pose(monkeypatch):
    # Kinematic stand-in of the c172x (first-order 0.99 s lag, 60 deg/s), its file's join at
    # R_min from the led pose: 24.06 s; from the aircraft's pose 25.84 s, NPFG 25.70 s
    # (JSBSim: 24.24 / 25.30 s, NPFG 24.78 s).
    led = _c172x_loiter_capture("liepc_best", None, monkeypatch)
    npfg = _c172x_loiter_capture("npfg", None, monkeypatch)
    own = _c172x_loiter_capture("liepc_best", 0.0, monkeypatch)
    assert led <= npfg
    assert led < own - 1.0


@pytest.mark.slow
def test_jsbsim_c172x_captures_no_later_than_npfg_from_the_led_pose(monkeypatch):
    pytest.importorskip("jsbsim")
    # JSBSim c172x, its file's join at R_min: from the led pose 24.24 s, from the
    # aircraft's pose 25.30 s, NPFG 24.78 s.
    led = _c172x_loiter_capture("liepc_best", None, monkeypatch, "jsbsim:c172x")
    npfg = _c172x_loiter_capture("npfg", None, monkeypatch, "jsbsim:c172x")
    own = _c172x_loiter_capture("liepc_best", 0.0, monkeypatch, "jsbsim:c172x")
    assert led <= npfg < own


def _f16_away_swing(plant: str, costed: bool, monkeypatch, start=None) -> float:
    """How far outside its circle the f16 swings after it first comes within 20 m, m.

    ``f16_loiter_away`` (1000 m outside heading away) or ``start`` (x, y, heading rad);
    ``costed`` False: the arrival drift not costed (``come_back_time`` 0).
    """
    from dataclasses import replace

    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import fly
    if not costed:
        monkeypatch.setattr(RollLimits, "come_back_time", lambda self, drift, rho: 0.0)
    scenario = scenarios.select(["f16_loiter_away"])[0]
    if start is not None:
        scenario = replace(scenario, initial=(start[0], start[1], 0.0, start[2], 0.0))
    best = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
    mission, result, _ = fly(scenario, best, plant)
    out = np.hypot(result.state[:, 0], result.state[:, 1]) - mission.legs[0].radius
    first = int(np.argmax(np.abs(out) < CAPTURE_THRESHOLD))
    assert first > 0
    return float(out[first:].max())


def test_f16_stand_in_heading_away_stays_near_the_circle_once_there(monkeypatch):
    # Kinematic f16 stand-in 1000 m outside heading away: arriving on a right arc onto its
    # left circle it swung 457 m outside after first coming within 20 m; arriving the
    # circle's way 69 m.
    assert _f16_away_swing("kinematic", True, monkeypatch) < 150.0
    assert _f16_away_swing("kinematic", False, monkeypatch) > 300.0


# 500 m out against the circle: by the f16's join_drift_share (1.75, f16left12) the join
# was L46 R282 L49 and the f16 crossed the circle still on its right turn, 87.7 m outside
# after first within 20 m (xfail until joinramp14); with the arrival ramp (core.join_ramp)
# 20.6 m, last out of the band at 68.4 s (70.34 before, NPFG 70.82; docs/GUIDANCE.md).
AGAINST_500 = (2000.0, 0.0, -math.pi / 2)


@pytest.mark.slow
@pytest.mark.parametrize("start", [None, AGAINST_500])
def test_jsbsim_f16_from_outside_stays_in_the_band_once_there(start, monkeypatch):
    pytest.importorskip("jsbsim")
    # JSBSim f16, 1000 m out heading away / 500 m out against the circle: 19.9 / 19.6 m
    # outside at most after first coming within 20 m (capture 61.06 / 51.00 s); with the
    # drift not costed 144 / 261 m (65.82 / 79.08 s; NPFG 49.40 / 70.82 s). Heading away
    # by the f16's share (f16left12): the left-first join, capture 45.76 s.
    assert _f16_away_swing("jsbsim:f16", True, monkeypatch, start) < 25.0
    assert _f16_away_swing("jsbsim:f16", False, monkeypatch, start) > 100.0


def test_drift_share_scales_the_arrival_drift_and_its_cost():
    # RollLimits.drift_share (an airframe's FlyableParams.join_drift_share): the drift is
    # the default's times ARRIVAL_DRIFT_SHARE / share; 0 is the default share.
    rho, kappa_end = 988.0, 1.0 / 1500.0
    for kappa in (0.0, 1.0 / 7600.0, -1.0 / rho):
        default = F16.arrival_drift(kappa, kappa_end)
        assert RollLimits(150.0, G, math.radians(25.0), 0.0).arrival_drift(
            kappa, kappa_end) == default
        for share in (1.75, 3.0, 12.0):
            limits = RollLimits(150.0, G, math.radians(25.0), share)
            drift = limits.arrival_drift(kappa, kappa_end)
            assert drift == pytest.approx(default * ARRIVAL_DRIFT_SHARE / share)
            moves = [("line", 1000.0)] if kappa == 0.0 else [
                ("arc", 1.0 / abs(kappa), math.copysign(0.5, kappa))]
            rolls = F16.roll_time(moves, 0.0, kappa_end, rho) - F16.come_back_time(
                default, rho)
            assert limits.roll_time(moves, 0.0, kappa_end, rho) == pytest.approx(
                rolls + limits.come_back_time(drift, rho))
    # a straight onto the circle: in the band by the default share, beyond it by 1.75
    # (the f16's: its roll-ups drifted 21-22 m where /6 said 4-10 m)
    f16 = RollLimits(150.0, G, math.radians(25.0), 1.75)
    assert F16.arrival_drift(0.0, kappa_end) < ARRIVAL_BAND < f16.arrival_drift(0.0, kappa_end)


def test_f16_share_heading_away_turns_towards_the_circle_and_arrives_on_a_wide_arc():
    # 1000 m outside a left circle heading away (and the led pose the guidance plans from):
    # by the default share the cheapest join turns right through 255-269 deg and arrives
    # on a right arc or a straight; the f16 flew that in 60.3 s (first within 20 m at
    # 48.3 s). With the f16's share the join turns left first and arrives on a wide left
    # arc, whose roll onto the circle stays in the band (JSBSim: 45.8 s).
    path = pattern_path("circle", (0.0, 0.0), 1500.0, 0.0, 0.0, False)
    kappa_end = 1.0 / 1500.0
    f16 = RollLimits(150.0, G, math.radians(25.0), 1.75)
    for pose in ((2500.0, 0.0, 0.0), (2795.0, 0.0, 0.0)):
        default = banks_of(flyable_join(pose, path, 988.0, F16), 988.0)
        assert default[0] < 0.0 and default[-1] <= 0.0
        join = flyable_join(pose, path, 988.0, f16)
        kappas = banks_of(join, 988.0)
        assert kappas[0] == pytest.approx(1.0 / 988.0)          # left at R_min first
        assert 0.0 < kappas[-1] < kappa_end                      # a wider left arc last
        assert f16.arrival_drift(kappas[-1], kappa_end) <= ARRIVAL_BAND
        end, length = end_pose(pose, join)
        assert math.hypot(end.x, end.y) == pytest.approx(1500.0, abs=1e-6 * length)
        # the cheapest by the f16's own costing among every sampled join
        cost = f16.roll_time(join, 0.0, kappa_end, 988.0) + length / 150.0
        for i in range(0, 360, 10):
            p = path.pose(path.length * i / 360)
            for _, other_length, moves in dubins_paths(pose, (p.x, p.y, p.psi), 988.0):
                other = other_length / 150.0 + f16.roll_time(moves, 0.0, p.kappa, 988.0)
                assert cost <= other + 1e-6


def test_arrival_drift_is_from_the_last_curvature_flown():
    # A right arc at R_min, then a left arc shorter than the roll over into it (140 deg at
    # 25 deg/s: 5.6 s, 840 m at 150 m/s): the aircraft cuts that arc and arrives from the
    # right turn, so the drift is the right arc's (the f16 500 m outside against its
    # left circle: a 2-3 deg left arc after 277 deg of right hid that arrival).
    rho, kappa_end = 988.0, 1.0 / 1500.0
    b = math.atan(150.0**2 / (G * rho))
    over = 2.0 * b / math.radians(25.0)                       # s, right -> left at R_min
    assert 150.0 * over > 0.05 * rho > NEGLIGIBLE_MOVE * rho
    short = [("arc", rho, -1.0), ("arc", rho, 0.05)]
    rolls = (b + 2.0 * b + abs(b - math.atan(150.0**2 * kappa_end / G))) / math.radians(25.0)
    cut = over - 0.05 * rho / 150.0                           # the short arc's shortfall
    expected = rolls + cut + F16.come_back_time(F16.arrival_drift(-1.0 / rho, kappa_end), rho)
    assert F16.roll_time(short, 0.0, kappa_end, rho) == pytest.approx(expected)
    assert F16.come_back_time(F16.arrival_drift(-1.0 / rho, kappa_end), rho) > 10.0
    # long enough to be flown at its curvature: the drift is that arc's (70 -> 61 deg)
    long = [("arc", rho, -1.0), ("arc", rho, 1.0)]
    assert 1.0 * rho > 150.0 * over
    assert F16.roll_time(long, 0.0, kappa_end, rho) == pytest.approx(rolls)


@pytest.mark.parametrize("lag", [0.0, 1.8])
def test_a_replan_run_over_steps_is_the_replan_at_once(lag):
    """The join replan's scans run over control steps (``follow_loiter``): the same join."""
    rng = np.random.default_rng(5)
    path = pattern_path("circle", (0.0, 0.0), 1500.0, 0.0, 0.0, False)
    for _ in range(6):
        ref = LoiterReference(path, 0.0, 150.0, phase="path", join_radius_factor=1.0,
                              roll=F16, ramp_lag=lag)
        ref.start(0.0, (0.0, 0.0, 0.0), F16_RHO)
        pose = (float(rng.uniform(-3000, 3000)), float(rng.uniform(-3000, 3000)),
                float(rng.uniform(-math.pi, math.pi)))
        kappa = float(rng.choice([0.0, 1.0 / F16_RHO, -1.0 / F16_RHO]))
        whole = LoiterReference(path, 0.0, 150.0, phase="path", join_radius_factor=1.0,
                                roll=F16, ramp_lag=lag)
        whole.start(0.0, (0.0, 0.0, 0.0), F16_RHO)
        whole.replan_join(pose, F16_RHO, kappa)
        ref.start_replan(pose, F16_RHO, kappa)
        old, runs = ref.join, 0
        while ref.replanning:
            assert ref.join is old   # the join flown until the replan is complete
            ref.run_replan(0.02, loiter_entry.JOIN_STEP_EVALUATIONS)
            runs += 1
        assert runs >= 2
        assert [(s.length, s.kappa) for s in ref.join.segments] == \
            [(s.length, s.kappa) for s in whole.join.segments]


def test_no_loiter_step_runs_more_than_one_scan_bound():
    """A replan's scans (a 360-pose numpy bound each, 1-2.5 ms CPU): one bound per step.

    Main 82a0643 ran the plain and the ramped scan's bounds in one step.
    """
    from liepc_guidance.core import dubins_scan
    from liepc_guidance.core.guidance import Guidance
    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import fly

    steps, current = [], [0]
    bounds, step = dubins_scan.join_cost_bounds, Guidance.step

    def bound(*args, **kwargs):
        current[0] += 1
        return bounds(*args, **kwargs)

    def counted(self, *args, **kwargs):
        current[0] = 0
        out = step(self, *args, **kwargs)
        steps.append(current[0])
        return out

    dubins_scan.join_cost_bounds, Guidance.step = bound, counted
    try:
        fly(scenarios.select(["f16_loiter"])[0],
            {c.key: c for c in scenarios.CONTROLLERS}["liepc_best"], "kinematic")
    finally:
        dubins_scan.join_cost_bounds, Guidance.step = bounds, step
    assert max(steps) == 1 and sum(steps) >= 4   # replans ran, one bound per step

"""The loiter join's radius chosen per join for a lagging roll (core.join_lag).

The lagged roll time against a brute-force integration of the first-order lag; the
bank a 1.1 R_min join needs against the limit (the diagnosis of loiter_outside_wind's
55 m, docs/GUIDANCE.md); the choice from the centre and from outside; the closed loop
of loiter_outside_wind against NPFG.
"""

from __future__ import annotations

import math

import pytest

from liepc_guidance.core import join_lag
from liepc_guidance.core.join_lag import arc_bank, lag_cost, lagged_join, path_pieces, roll_time
from liepc_guidance.core.references import LoiterReference, open_path, pattern_path

BANK_MAX = math.radians(80.0)
V, G = 150.0, 9.81
R_MIN = V * V / (G * math.tan(BANK_MAX))


def lagged_roll_by_steps(bank_from: float, bank_to: float, tau: float,
                         dt: float = 1e-5) -> float:
    """Time the first-order lag with the command at the limit takes, by Euler steps."""
    command = math.copysign(BANK_MAX, bank_to - bank_from)
    bank, t = bank_from, 0.0
    while (bank_to - bank) * (bank_to - bank_from) > 0.0:
        bank += dt * (command - bank) / tau
        t += dt
    return t


@pytest.mark.parametrize("banks", [(0.0, 79.0), (0.0, 45.0), (79.0, 25.0), (79.0, -79.0),
                                   (-30.0, 60.0)])
def test_roll_time_is_the_saturated_first_order_lag(banks):
    a, b = (math.radians(x) for x in banks)
    assert roll_time(a, b, BANK_MAX, 0.5) == pytest.approx(lagged_roll_by_steps(a, b, 0.5),
                                                           abs=1e-3)
    assert roll_time(a, a, BANK_MAX, 0.5) == 0.0
    assert roll_time(a, b, BANK_MAX, 0.0) == 0.0


def test_a_join_at_1_1_r_min_asks_for_a_bank_a_degree_below_the_limit():
    """Why loiter_outside_wind's join arc ends 55 m inside (docs/GUIDANCE.md)."""
    bank = arc_bank(-1.0 / (1.1 * R_MIN), math.tan(BANK_MAX), R_MIN, BANK_MAX)
    assert math.degrees(bank) == pytest.approx(-79.0, abs=0.05)
    # From wings level the lag reaches it after 2.19 s (4.4 tau) ...
    assert roll_time(0.0, bank, BANK_MAX, 0.5) == pytest.approx(0.5 * math.log(80.0 / 1.0),
                                                                rel=0.02)
    # ... and two tau in, at 69 deg, the aircraft turns at half the limit's rate.
    two_tau = BANK_MAX * (1.0 - math.exp(-2.0))
    assert math.tan(two_tau) / math.tan(BANK_MAX) < 0.5
    # At 1.3 R_min the arc's bank is 77 deg, reached 0.5 s sooner.
    wide = arc_bank(1.0 / (1.3 * R_MIN), math.tan(BANK_MAX), R_MIN, BANK_MAX)
    assert roll_time(0.0, bank, BANK_MAX, 0.5) - roll_time(0.0, wide, BANK_MAX, 0.5) > 0.5


def pieces(moves: list[tuple]) -> list[tuple[float, float]]:
    """The (curvature, length) pieces of turtle ``moves`` from the origin."""
    return path_pieces(open_path((0.0, 0.0, 0.0), moves))


def test_lag_cost_leaves_slivers_out_and_counts_the_roll_onto_the_pattern():
    rho = 1.1 * R_MIN
    arc = ("arc", rho, -1.2)
    sliver = ("arc", rho, 0.001)
    end = 1.0 / 1000.0
    plain = lag_cost(pieces([("line", 2000.0), arc]), end, BANK_MAX, R_MIN, 0.5)
    assert lag_cost(pieces([sliver, ("line", 2000.0), arc]), end, BANK_MAX, R_MIN,
                    0.5) == plain
    bank = arc_bank(-1.0 / rho, math.tan(BANK_MAX), R_MIN, BANK_MAX)
    onto = arc_bank(end, math.tan(BANK_MAX), R_MIN, BANK_MAX)
    assert plain == pytest.approx(roll_time(0.0, bank, BANK_MAX, 0.5)
                                  + roll_time(bank, onto, BANK_MAX, 0.5))
    assert pieces([arc]) == [(pytest.approx(-1.0 / rho), pytest.approx(1.2 * rho))]


def candidates(pose, radius):
    path = pattern_path("circle", (0.0, 0.0), radius, 0.0, 0.0, False)
    ref = LoiterReference(path, 0.0, V)
    rho = 1.1 * R_MIN
    return [(path_pieces(path), k) for path, k in (ref.plain_join(pose, f * rho)
                                                   for f in join_lag.JOIN_LAG_FACTORS)]


def test_from_the_centre_the_shortest_join_wins_from_outside_a_wider_one():
    assert join_lag.JOIN_LAG_FACTORS[0] == 1.0   # the planned join comes first
    centre = candidates((0.0, 0.0, 0.0), 1000.0)
    assert lagged_join(centre, V, BANK_MAX, R_MIN, 0.5) == 0
    outside = candidates((-4000.0, -1500.0, 0.0), 1000.0)
    assert lagged_join(outside, V, BANK_MAX, R_MIN, 0.5) > 0
    # Without a lag it is the configured radius's join.
    assert lagged_join(outside, V, BANK_MAX, R_MIN, 0.0) == 0


def test_loiter_outside_wind_captures_no_later_than_npfg():
    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import quality

    scenario = scenarios.select(["loiter_outside_wind"])[0]
    by_key = {c.key: c for c in scenarios.CONTROLLERS}
    ours = quality(scenario, by_key["liepc_best"], "kinematic")["loiter"]["capture_s"]
    npfg = quality(scenario, by_key["npfg"], "kinematic")["loiter"]["capture_s"]
    assert ours <= npfg


def test_start_loiter_costs_a_real_lag_not_the_virtual_one():
    from liepc_guidance.core import loiter_entry
    from liepc_guidance.core.mission import LoiterLeg
    from liepc_guidance.core.models import ModelParams
    from liepc_guidance.core.types import FlyableParams

    leg = LoiterLeg("circle", (0.0, 0.0), 1000.0, 0.0)
    params, fly = ModelParams(), FlyableParams()
    pose = (-4000.0, -1500.0, 0.0)

    def arc_radii(**kw):
        ref = loiter_entry.start_loiter(leg, 0.0, pose, fly, params, 0.5, R_MIN, **kw)
        return {round(1.0 / abs(s.kappa)) for s in ref.join.segments if s.kappa != 0.0}

    configured = round(fly.join_radius_factor * R_MIN)
    assert arc_radii(virtual_lag=True) == {configured}
    assert min(arc_radii()) > configured

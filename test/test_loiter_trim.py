"""The loiter's cross-track trim (core/loiter_trim.py): geometry, integrator, closed loop."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.loiter_trim import LoiterTrim, pattern_error, signed_cross_track
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import GRAVITY
from liepc_guidance.core.pattern_lead import PatternLead
from liepc_guidance.core.references import SegmentPath
from liepc_guidance.share import airframe
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.simulator import simulate
from sim_node.plant import PlantParams


def test_signed_cross_track_is_positive_left_of_the_path():
    # A ccw circle of R = 300 m about the origin, started at (300, 0) heading north: its
    # left is the centre. Brute force: the signed distance is R - |p| for any point.
    circle = SegmentPath(300.0, 0.0, math.pi / 2, [("arc", 300.0, 2 * math.pi)], closed=True)
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, r = rng.uniform(-math.pi, math.pi), rng.uniform(250.0, 350.0)
        e = signed_cross_track(circle, r * math.cos(a), r * math.sin(a))
        assert e == pytest.approx(300.0 - r, abs=1e-6)
    line = SegmentPath(0.0, 0.0, 0.0, [("line", 100.0)], closed=False)
    assert signed_cross_track(line, 50.0, 2.0) == pytest.approx(2.0)
    assert signed_cross_track(line, 50.0, -3.0) == pytest.approx(-3.0)


def test_trim_integrates_within_its_band_and_stays_bounded():
    trim = LoiterTrim(time=20.0, band=5.0, limit=4.0, integral_limit=4.0)
    for _ in range(100):                      # 1 s at 1 m left of the path
        trim.update(0.01, 1.0)
    assert trim.offset == pytest.approx(-1.0 / 20.0, rel=1e-9)
    trim.update(0.01, 6.0)                    # outside the band: not integrated
    assert trim.offset == pytest.approx(-1.0 / 20.0, rel=1e-9)
    for _ in range(20000):
        trim.update(0.01, -2.0)
    assert trim.offset == pytest.approx(4.0)  # the limit
    trim.reset()
    assert trim.offset == 0.0


def test_integral_may_exceed_the_shift_limit_up_to_its_own():
    # A standing error beyond what `limit` of shift removes (the f16's right circle needs
    # ~25 m): the integral goes on to `integral_limit`, and the proportional share cannot
    # push the shift beyond the integral's size; below `limit` the bound is `limit`.
    trim = LoiterTrim(time=10.0, band=20.0, limit=10.0, integral_limit=25.0, gain=3.0)
    for _ in range(5000):                     # 100 s at 4 m right: integral +40 m -> 25
        trim.update(0.02, -4.0)
    assert trim.integral == pytest.approx(25.0) and trim.offset == pytest.approx(25.0)
    trim.update(0.02, 5.0)                    # the share pulls back from the bound
    assert trim.offset < 25.0
    small = LoiterTrim(time=10.0, band=20.0, limit=10.0, gain=3.0)
    for _ in range(100):                      # 2 s at 4 m right: integral 0.8 m, share 12 m
        small.update(0.02, -4.0)
    assert small.integral == pytest.approx(0.8) and small.offset == pytest.approx(10.0)
    with pytest.raises(ValueError, match="integral_limit"):
        LoiterTrim(time=1.0, integral_limit=-1.0)


def test_trim_starts_once_the_error_came_within_its_arm():
    # An arrival from 15 m outside is not pushed on (the f16's undershoot); once within
    # 5 m the trim runs, also when the error grows again.
    trim = LoiterTrim(time=20.0, gain=3.0, arm=5.0)
    for _ in range(50):
        assert trim.update(0.02, -15.0) == 0.0
    assert not trim.armed
    trim.update(0.02, -4.0)
    assert trim.armed and trim.offset > 0.0
    trim.update(0.02, -15.0)
    assert trim.offset > 0.0
    trim.reset()
    assert not trim.armed and trim.update(0.02, -15.0) == 0.0
    with pytest.raises(ValueError, match="arm"):
        LoiterTrim(time=1.0, arm=-1.0)


def test_proportional_share_follows_the_low_passed_error():
    trim = LoiterTrim(time=1e6, gain=3.0, lowpass=0.2)
    trim.update(0.2, 1.0)                     # one low-pass time constant
    assert trim.offset == pytest.approx(-3.0 * (1.0 - math.exp(-1.0)) - 0.2e-6, rel=1e-9)
    with pytest.raises(ValueError, match="lowpass"):
        LoiterTrim(time=1.0, lowpass=0.0)
    with pytest.raises(ValueError, match="gain"):
        LoiterTrim(time=1.0, gain=-1.0)


def test_no_wind_up_on_the_side_the_bank_is_at_its_limit():
    # 1 m right of a left circle (e = -1): the trim shifts the reference left, asking for
    # more left bank. With the bank sent at its left limit (+1) neither the integral
    # grows nor the proportional share pushes; the other side (-1) or none (0) as before.
    free, left, right = (LoiterTrim(time=20.0, gain=3.0, arm=5.0) for _ in range(3))
    for _ in range(100):
        free.update(0.01, -1.0)
        left.update(0.01, -1.0, saturated=1.0)
        right.update(0.01, -1.0, saturated=-1.0)
    assert free.offset > 2.0 and right.offset == pytest.approx(free.offset, rel=1e-12)
    assert left.integral == 0.0 and left.offset == 0.0
    # Back inside (e = +1) the limit does not hold the shift back towards the right.
    for _ in range(100):
        left.update(0.01, 1.0, saturated=1.0)
    assert left.integral == pytest.approx(-1.0 / 20.0, rel=1e-9) and left.offset < -2.0


def test_bank_command_says_which_side_is_at_the_limit():
    from liepc_guidance.core.bank_command import BankCommand
    from liepc_guidance.core.estimation import BankEstimate
    from liepc_guidance.core.types import FlyableParams
    limit = math.radians(70.0)
    command = BankCommand(BankEstimate(1.8), FlyableParams(lag_rate_factor=0.0), False, limit)
    assert command.saturated() == 0.0
    command.send(limit, 0.02)
    assert command.saturated() == 1.0
    command.send(-limit, 0.02)
    assert command.saturated() == -1.0
    command.send(limit - math.radians(1.0), 0.02)
    assert command.saturated() == 0.0


def _loiter(flyable, seconds=150.0):
    # The aircraft turns 4 % faster than the model's g tan(bank) / V (the c172x in
    # turbulence turned 3.9 % faster): the law alone needs a standing error for it.
    leg = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 500,
           "altitude": 0, "duration": seconds}
    config = scenarios.best_config("3d")
    config = replace(config, flyable=flyable(config.flyable))
    result = simulate(parse_mission({"legs": [leg]}, config.params.min_turn_radius), config,
                      np.array([0, 0, 0, math.pi / 2, 0]), seconds,
                      plant=PlantParams(gravity=1.04 * GRAVITY))
    late = result.t > 100.0
    return np.hypot(result.state[late, 0], result.state[late, 1]) - 500.0


def test_trim_removes_the_standing_error_of_a_model_mismatch():
    plain = _loiter(lambda f: f)
    trimmed = _loiter(lambda f: replace(f, loiter_trim_time=20.0, loiter_trim_gain=3.0))
    assert abs(np.mean(plain)) > 0.05          # the law alone: a standing error
    assert abs(np.mean(trimmed)) < 0.2 * abs(np.mean(plain))


def test_the_airframe_files_turn_the_trim_on():
    # the c172x's since branch turb5, the f16's since capture6 (its led-pose loiter join)
    for name in ("c172x", "f16"):
        frame = airframe(name)
        assert frame.loiter_trim_time == 20.0 and frame.loiter_trim_gain == 3.0
        config = frame.configure(scenarios.best_config("3d"))
        assert config.flyable.loiter_trim_time == 20.0
        assert config.flyable.loiter_trim_gain == 3.0
    assert scenarios.best_config("3d").flyable.loiter_trim_time == 0.0   # off by default


def test_shift_limit_per_airframe():
    # The trim's own default is the guidance default; the c172x file narrows it to 10 m
    # (one fewer bank reversal from outside), the f16 keeps 15 m (its right circles).
    from liepc_guidance.core.types import FlyableParams
    assert FlyableParams().loiter_trim_limit == LoiterTrim(time=1.0).limit == 15.0
    assert airframe("c172x").flyable(FlyableParams()).loiter_trim_limit == 10.0
    assert airframe("f16").flyable(FlyableParams()).loiter_trim_limit == 15.0
    with pytest.raises(ValueError, match="loiter_trim_limit"):
        FlyableParams(loiter_trim_limit=-1.0)
    config = scenarios.best_config("3d")
    from liepc_guidance.core.guidance import Guidance
    narrow = Guidance(replace(config, flyable=replace(config.flyable, loiter_trim_time=20.0,
                                                      loiter_trim_limit=10.0)))
    assert narrow._trims.cross_track.limit == 10.0


def test_the_integral_holds_outside_the_steady_turn():
    """A join's arrival is not a standing error (c172trim16): only the share acts then."""
    trim = LoiterTrim(time=20.0, gain=3.0)
    trim.update(0.02, 1.0)           # arms (within 5 m)
    before = trim.integral
    offset = trim.update(0.02, 4.0, steady=False)
    assert trim.integral == before
    assert offset < before           # the proportional share still pushes
    trim.update(0.02, 4.0, steady=True)
    assert trim.integral < before
    assert trim.steady_turn(math.radians(16.0), math.radians(14.0))
    assert not trim.steady_turn(math.radians(37.0), math.radians(15.0))


def test_pattern_error_gives_the_circles_feed_forward_bank():
    circle = SegmentPath(0.0, -1000.0, 0.0, [("arc", 1000.0, 2.0 * math.pi)], closed=True)
    error, bank = pattern_error(circle, 0.0, -998.0, 50.0, 9.81)
    assert error == pytest.approx(2.0)
    assert bank == pytest.approx(math.atan(2500.0 / 9810.0))


def test_the_pattern_lead_ramps_in_after_the_join_only():
    lead = PatternLead(factor=1.5, ramp=10.0)
    assert lead.lead(1.0, 5.0, on_pattern=False) == 1.0
    assert lead.lead(1.0, 20.0, on_pattern=True) == pytest.approx(1.0)
    assert lead.lead(1.0, 25.0, on_pattern=True) == pytest.approx(1.25)
    assert lead.lead(1.0, 40.0, on_pattern=True) == pytest.approx(1.5)
    lead.reset()
    assert lead.lead(1.0, 50.0, on_pattern=True) == pytest.approx(1.0)
    assert PatternLead().lead(0.99, 100.0, on_pattern=True) == 0.99
    with pytest.raises(ValueError):
        PatternLead(factor=0.0)

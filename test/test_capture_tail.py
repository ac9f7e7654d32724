"""The cross-track an arrival on a circle carries past the capture instant (bounds.capture_tail).

Capture is the cross-track error dropping below 20 m for good, so the approach within the
band counts after capture. The tightest arc tangent to the circle is the least of it: checked
against the small-angle closed form, against random arrivals of bounded curvature (brute
force), and against the loiter_paper flight, whose XT RMS after capture is all approach.
"""

import math
import random

import pytest

from liepc_guidance.core import bounds

THRESHOLD = 20.0


def _arrival(radius: float, kmax: float, speed: float, inside: bool, rng: random.Random,
             dt: float = 0.002) -> float | None:
    """integral gap^2 dt of a random arrival traced back from the join point, or None.

    Piecewise-constant curvature in [-kmax, kmax], integrated exactly (arcs); the trace
    runs from the join point (radius, 0) backwards in time until the gap reaches the
    threshold (trapezoid rule, the last step cut at the crossing); an arrival that
    crosses the circle on the way or never leaves the band is dropped.
    """
    x, y, psi = radius, 0.0, -math.pi / 2.0   # heading back along the ccw circle
    integral, t, kappa, hold, last = 0.0, 0.0, 0.0, 0.0, 0.0
    # Backwards, the tight arrival from inside turns right (clockwise), from outside left.
    tight = -kmax if inside else kmax
    while t < 60.0:
        if hold <= 0.0:
            kappa = tight if rng.random() < 0.5 else rng.uniform(-kmax, kmax)
            hold = rng.uniform(0.05, 1.0)
        turn = speed * kappa * dt
        if abs(turn) < 1e-12:
            x, y = x + speed * dt * math.cos(psi), y + speed * dt * math.sin(psi)
        else:
            x += (math.sin(psi + turn) - math.sin(psi)) / kappa
            y -= (math.cos(psi + turn) - math.cos(psi)) / kappa
        psi += turn
        t, hold = t + dt, hold - dt
        gap = (radius - math.hypot(x, y)) * (1.0 if inside else -1.0)
        if gap < -1e-9 * radius:
            return None
        if gap >= THRESHOLD:   # the part of this step below the threshold, linear in gap
            cut = (THRESHOLD - last) / (gap - last)
            return integral + 0.5 * (last * last + THRESHOLD * THRESHOLD) * dt * cut
        integral += 0.5 * (last * last + gap * gap) * dt
        last = gap
    return None


def test_small_angle_closed_form():
    # a = V^2 (1/rmin - 1/R); the gap ~ a t^2 / 2 to go: integral = a^2 T^5 / 20.
    radius, rmin, speed = 20000.0, 2000.0, 50.0
    tail = bounds.capture_tail(radius, rmin, speed, THRESHOLD)
    a = speed**2 * (1.0 / rmin - 1.0 / radius)
    duration = math.sqrt(2.0 * THRESHOLD / a)
    assert tail.duration == pytest.approx(duration, rel=2e-3)
    assert tail.integral == pytest.approx(a * a * duration**5 / 20.0, rel=5e-3)
    outside = bounds.capture_tail(radius, rmin, speed, THRESHOLD, inside=False)
    b = speed**2 * (1.0 / rmin + 1.0 / radius)
    assert outside.integral == pytest.approx(
        b * b * math.sqrt(2.0 * THRESHOLD / b) ** 5 / 20.0, rel=5e-3)


@pytest.mark.parametrize("inside", [True, False])
def test_no_random_arrival_of_bounded_curvature_beats_the_tight_arc(inside):
    radius, rmin, speed = 1000.0, 404.56, 150.0   # loiter_paper's circle and aircraft
    tail = bounds.capture_tail(radius, rmin, speed, THRESHOLD, inside)
    rng = random.Random(7)
    found = [v for v in (_arrival(radius, 1.0 / rmin, speed, inside, rng) for _ in range(300))
             if v is not None]
    assert len(found) > 50
    assert min(found) >= tail.integral * 0.999
    # The tight arc itself, traced the same way, is the floor.
    tight = _arrival(radius, 1.0 / rmin, speed, inside, _AlwaysTight())
    assert tight == pytest.approx(tail.integral, rel=1e-3)


class _AlwaysTight(random.Random):
    """A generator that always picks the tight curvature in :func:`_arrival`."""

    def random(self) -> float:
        return 0.0


def test_the_sampled_metric_loses_at_most_one_period():
    tail = bounds.capture_tail(1000.0, 404.56, 150.0, THRESHOLD)
    sampled = bounds.capture_tail(1000.0, 404.56, 150.0, THRESHOLD, period=0.02)
    assert sampled.integral < tail.integral
    assert tail.integral - sampled.integral <= THRESHOLD**2 * 0.02
    assert sampled.rms(100.0) == pytest.approx(math.sqrt(sampled.integral / 100.0))


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="rmin"):
        bounds.capture_tail(400.0, 500.0, 50.0, THRESHOLD)
    with pytest.raises(ValueError, match="threshold"):
        bounds.capture_tail(1000.0, 500.0, 50.0, 0.0)


def test_loiter_paper_xt_after_capture_is_its_approach():
    """liepc_best's XT RMS after capture on loiter_paper is its arrival, near the floor.

    No standing error; the 0.5 m goal is below the floor of any arrival (0.85 m).
    """
    from liepc_guidance.tools import scenarios
    from liepc_guidance.tools.bench.quality import quality
    from liepc_guidance.tools.scenarios import CONTROLLERS

    scenario = scenarios.select(["loiter_paper"])[0]
    ours = next(c for c in CONTROLLERS if c.key == "liepc_best")
    loiter = quality(scenario, ours)["loiter"]
    floor = loiter["xt_rms_floor_m"]
    assert 0.8 < floor < loiter["xt_rms_m"] <= 1.15 * floor
    assert loiter["xt_rms_second_half_m"] <= 0.02

"""The in-flight wind check of a loaded mission's loiters (core/wind_watch.py)."""

import math

import pytest

from liepc_guidance.core.mission import TurnLimit, parse_mission
from liepc_guidance.core.wind_watch import WindAlert, WindWatch, WindWatchSettings

RMIN, V = 1000.0, 150.0
# Leg 1 is a circle of 1.1 R_min: flyable downwind up to V (sqrt(1.1) - 1) = 7.32 m/s.
LIMIT = V * (math.sqrt(1.1) - 1.0)
MISSION = parse_mission(
    f"legs:\n"
    f"  - {{type: loiter, pattern: circle, center: [0, 0], radius: {2 * RMIN}, altitude: 0}}\n"
    f"  - {{type: loiter, pattern: circle, center: [0, 0], radius: {1.1 * RMIN}, altitude: 0}}\n")


def run(watch: WindWatch, winds: list[float], leg: int = 0, start: float = 0.0):
    """The changes of one check per second from ``start`` (s) in each of ``winds`` (m/s)."""
    changes = []
    for k, wind in enumerate(winds):
        t = start + k
        assert watch.due(t)
        change = watch.update(t, MISSION, leg, TurnLimit(RMIN, V, wind))
        if change is not None:
            changes.append((t, change))
    return changes


def test_a_loiter_left_that_the_wind_makes_unflyable_is_warned_after_the_confirm_time():
    watch = WindWatch(WindWatchSettings(confirm_time=3.0))
    changes = run(watch, [0.0, 0.0] + [LIMIT + 1.0] * 6)
    assert [(t, c.alert) for t, c in changes] == [(5.0, WindAlert.RAISED)]
    text = changes[0][1].text
    assert text.startswith("leg 1: field 'radius' 1100 m cannot be flown in the 8.3 m/s wind")
    assert "(the wind estimated from odometry)" in text and watch.warning == text


def test_a_gust_shorter_than_the_confirm_time_is_no_warning():
    watch = WindWatch(WindWatchSettings(confirm_time=3.0))
    assert run(watch, [LIMIT + 5.0] * 3 + [0.0] + [LIMIT + 5.0] * 3) == []
    assert watch.warning == ""


def test_the_warning_clears_only_with_the_hysteresis_margin():
    watch = WindWatch(WindWatchSettings(confirm_time=0.0, clear_share=0.9))
    assert run(watch, [LIMIT + 1.0])[0][1].alert is WindAlert.RAISED
    # Just below the limit: flyable, but not with the 10 % margin; the warning stays.
    assert run(watch, [LIMIT - 0.1] * 5, start=1.0) == []
    assert watch.warning
    (_, cleared), = run(watch, [0.9 * LIMIT - 0.1], start=6.0)
    assert cleared.alert is WindAlert.CLEARED and watch.warning == ""


def test_only_the_legs_left_count():
    watch = WindWatch(WindWatchSettings(confirm_time=0.0))
    assert run(watch, [LIMIT + 1.0] * 3, leg=1)[0][1].alert is WindAlert.RAISED
    watch.reset()
    # Past leg 1 (a mission of two legs: index 2 = none left) the tight circle is flown.
    assert run(watch, [LIMIT + 1.0] * 3, leg=2) == []


def test_checks_run_once_per_period():
    watch = WindWatch(WindWatchSettings(check_period=1.0))
    assert watch.due(0.0) and not watch.due(0.5) and watch.due(1.0) and not watch.due(1.99)
    watch.reset()
    assert watch.due(1.99)


@pytest.mark.parametrize("field, value", [("check_period", 0.0), ("confirm_time", -1.0),
                                          ("clear_share", 0.0), ("clear_share", 1.5)])
def test_settings_out_of_range_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        WindWatchSettings(**{field: value})

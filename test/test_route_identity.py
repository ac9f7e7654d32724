"""The route builder builds what it built before it was made faster (issue 16).

Routes of random waypoints (fixed seeds; 1 to 60 waypoints in boxes of 0.8-15 km, climbs,
mission fly-over flags, random switching rules, check steps, margins and wind; plus routes
of 300 and 1000 waypoints in a 40 km box) were built with main 75a0d6f's ``build_route``
and stored: every segment (x0, y0, psi0, length, kappa), the altitude profile's knots,
``waypoint_s``, ``approach``, ``fly_over``, ``loops``, ``unserved``, radius and length.
The builder must give every one of them again, bit for bit. Re-recorded once on purpose
(issue 13, branch route6): the four routes that had unserved waypoints (small8, small37,
small43, small92) now fly the fly-by waypoint before a missed one over; the other 118 are
main 75a0d6f's, bit for bit. Re-recorded again on purpose (issue 13, branch turns8): the
check takes R_din at the route's own radius, as the flying switcher does on routes now
(it switches where a fillet starts), so 48 of the 122 routes fly fewer waypoints over
(2359 -> 2065 fly-overs in all, large1000 124 -> 61; unserved waypoints 32 -> 32).
Re-recorded again on purpose (issue 13, branch climb9): a climb too long for its leg
starts on the leg before (the early climb), so 7 of the 122 routes climb sooner and fly
fewer helix circles (48234 -> 47714 in all); fly-overs 2065 -> 2065, unserved 32 -> 32.

A change that is meant to change routes re-records the file and says so in its commit:
    python test/test_route_identity.py --record
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core import route_geometry
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.route_geometry import RouteParams, build_route
from liepc_guidance.core.switching import SwitchParams

REFERENCE = Path(__file__).parent / "data" / "route_reference.json"
SMALL = 120
"""Random small routes (seeded 0 .. SMALL-1)."""
LARGE = {"large300": (300, 11), "large1000": (1000, 5)}
"""Large routes: (waypoints, seed) in a 40 km box, default parameters."""


def small_case(seed: int) -> dict:
    """The build inputs of small route ``seed``."""
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.integers(1, 61))
    box = float(rng.choice([800.0, 2000.0, 5000.0, 15000.0]))
    climb = float(rng.choice([0.0, 300.0, 1500.0]))
    wps = np.column_stack((rng.uniform(-box / 2, box / 2, (n, 2)),
                           rng.uniform(0, 1 + climb, n)))
    start = np.array([rng.uniform(-200, 200), rng.uniform(-200, 200),
                      rng.uniform(0, 1 + climb), rng.uniform(-math.pi, math.pi)])
    required = tuple(bool(f) for f in rng.random(n) < rng.choice([0.0, 0.2, 0.5]))
    switch = SwitchParams(acceptance_radius=float(rng.choice([30.0, 50.0, 150.0])),
                          approach_course=bool(rng.random() < 0.7),
                          altitude_acceptance=None if rng.random() < 0.7 else 10.0,
                          variable_range=bool(rng.random() < 0.85),
                          angle_scaled=bool(rng.random() < 0.3),
                          max_orbits=float(rng.choice([0.5, 3.0])))
    route = RouteParams(check_step=float(rng.choice([5.0, 10.0])),
                        switch_margin=float(rng.choice([0.0, 10.0, 40.0])))
    params = ModelParams(speed=float(rng.choice([25.0, 60.0, 150.0])))
    wind = float(rng.choice([0.0, 0.0, 8.0]))
    return {"start": start, "waypoints": wps, "params": params, "switch": switch,
            "route": route, "wind_speed": wind,
            "required": required if any(required) else None}


def large_case(n: int, seed: int) -> dict:
    """The build inputs of a large route (the CPU test's kind)."""
    rng = np.random.default_rng(seed)
    wps = np.column_stack((rng.uniform(-20000, 20000, (n, 2)), rng.uniform(400, 600, n)))
    return {"start": np.array([0.0, 0.0, 500.0, 0.0]), "waypoints": wps,
            "params": ModelParams(), "switch": SwitchParams(), "route": None,
            "wind_speed": 0.0, "required": None}


def cases() -> dict[str, dict]:
    """Every stored case by name."""
    out = {f"small{seed}": small_case(seed) for seed in range(SMALL)}
    out.update({name: large_case(*spec) for name, spec in LARGE.items()})
    return out


def digest(value: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and bytes (equal digests: equal arrays, exactly)."""
    value = np.ascontiguousarray(value)
    head = f"{value.dtype.str}{value.shape}".encode()
    return hashlib.sha256(head + value.tobytes()).hexdigest()


def record(case: dict) -> dict:
    """What is stored of a case: every array's digest, and the flags in plain sight."""
    arrays = built(case)
    return {"digests": {key: digest(value) for key, value in arrays.items()},
            "fly_over": [int(i) for i in np.flatnonzero(arrays["fly_over"])],
            "unserved": arrays["unserved"].tolist(),
            "loops": int(arrays["loops"].sum())}


def built(case: dict) -> dict[str, np.ndarray]:
    """Everything a built route is made of, as arrays."""
    g = build_route(case["start"], case["waypoints"], case["params"], case["switch"],
                    route=case["route"], wind_speed=case["wind_speed"],
                    required=case["required"])
    segments = np.array([[s.x0, s.y0, s.psi0, s.length, s.kappa] for s in g.path.segments])
    return {"segments": segments, "profile": np.vstack((g.profile.s, g.profile.gamma,
                                                        g.profile.z)),
            "waypoint_s": np.asarray(g.waypoint_s), "approach": np.asarray(g.approach),
            "fly_over": np.array(g.fly_over, dtype=bool), "loops": np.array(g.loops),
            "unserved": np.array(g.unserved, dtype=int),
            "scalars": np.array([g.radius, g.min_turn_radius, g.route_length,
                                 g.path.length])}


def built_without_resuming(case: dict, monkeypatch: pytest.MonkeyPatch) -> dict:
    """``built``, every horizontal pass made from the start (no pass resumed)."""
    whole = route_geometry._horizontal
    monkeypatch.setattr(route_geometry, "_horizontal",
                        lambda plan, fly_over, loops, resume=None, at=0:
                        whole(plan, fly_over, loops))
    try:
        return built(case)
    finally:
        monkeypatch.undo()


@pytest.mark.parametrize("name", [f"small{seed}" for seed in range(SMALL)] + ["large300"])
def test_a_resumed_pass_builds_what_a_whole_pass_builds(name, monkeypatch):
    """Resuming a pass where its inputs first differ (the speed-up) changes no float.

    Independent of the stored file, so it still checks the resume after a re-recording
    (a fly-over flag also changes the turn-around after the waypoint before it).
    """
    case = cases()[name]
    whole, resumed = built_without_resuming(case, monkeypatch), built(case)
    for key, value in resumed.items():
        assert np.array_equal(value, whole[key]), f"{name}: {key} differs"


@pytest.mark.parametrize("name", [f"small{seed}" for seed in range(0, SMALL, 3)])
def test_a_resumed_ramped_pass_builds_what_a_whole_pass_builds(name, monkeypatch):
    """The same with curvature ramps (0.5 s at the case's speed): the plain-turn flags.

    A ramped fillet that fails the check is rebuilt plain before it is flown over; the
    resume must see those flags change as it sees the fly-over ones.
    """
    case = dict(cases()[name])
    case["route"] = replace(case["route"], transition=2.0 * case["params"].speed)
    whole, resumed = built_without_resuming(case, monkeypatch), built(case)
    for key, value in resumed.items():
        assert np.array_equal(value, whole[key]), f"{name}: {key} differs"


def _fly_over_counts(seeds) -> tuple[int, int]:
    """(routes with more, with fewer fly-overs) ramped (0.5 s) than plain; none refused."""
    more = fewer = 0
    for name in (f"small{seed}" for seed in seeds):
        case = cases()[name]
        kwargs = {"wind_speed": case["wind_speed"], "required": case["required"]}
        plain = build_route(case["start"], case["waypoints"], case["params"], case["switch"],
                            route=case["route"], **kwargs)
        ramped = build_route(case["start"], case["waypoints"], case["params"], case["switch"],
                             route=replace(case["route"], transition=2.0 * case["params"].speed),
                             **kwargs)
        assert len(ramped.unserved) <= len(plain.unserved), name
        more += sum(ramped.fly_over) > sum(plain.fly_over)
        fewer += sum(ramped.fly_over) < sum(plain.fly_over)
    return more, fewer


def test_ramped_routes_serve_every_waypoint_the_plain_ones_serve():
    """Curvature ramps never refuse a route the plain turns serve (every 8th case)."""
    more, fewer = _fly_over_counts(range(0, SMALL, 8))
    assert more <= fewer


@pytest.mark.slow
def test_ramped_routes_fly_over_no_more_than_the_plain_ones_overall():
    """All small cases: 5 routes with more fly-overs, 10 with fewer (docs/GUIDANCE.md)."""
    more, fewer = _fly_over_counts(range(SMALL))
    assert more <= fewer


@pytest.fixture(scope="module")
def reference():
    return json.loads(REFERENCE.read_text())


@pytest.mark.parametrize("name", list(cases()))
def test_the_route_is_built_as_before_bit_for_bit(name, reference):
    stored, now = reference[name], record(cases()[name])
    assert now["fly_over"] == stored["fly_over"]
    assert now["unserved"] == stored["unserved"]
    for key, value in now["digests"].items():
        assert value == stored["digests"][key], f"{name}: {key} differs"


def test_the_reference_routes_exercise_the_checks(reference):
    """The stored cases hold fly-overs forced by the check, loops and unserved waypoints."""
    small = [reference[f"small{seed}"] for seed in range(SMALL)]
    assert sum(bool(case["unserved"]) for case in small) >= 3   # refused routes (issue 13)
    assert sum(case["loops"] > 0 for case in small) >= 20
    assert sum(len(case["fly_over"]) > 1 for case in small) >= 20
    # 124 before the check took R_din at the route's radius, as the flying switcher does
    # on routes since (issue 13, branch turns8).
    assert len(reference["large1000"]["fly_over"]) == 61


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python test/test_route_identity.py --record")
    REFERENCE.write_text(json.dumps({name: record(case) for name, case in cases().items()},
                                    indent=0, sort_keys=True) + "\n")
    print(f"recorded {len(cases())} routes in {REFERENCE}")

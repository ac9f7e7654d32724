"""Closed-loop scenarios in the offline simulator (no ROS): the paper's runs.

Tolerances and why:

* Loiter capture is judged on the cross-track error (distance to the circle), with the
  paper's 20 m threshold. With the paper's time-parameterised reference the *point*
  error does not go to zero: Lu's law penalises the whole control (R u^2), so holding
  the circle's bank u0 = V^2/(g R) needs a standing error, which settles as an
  along-track lag. Solving the law for the equilibrium on the circle
  (:func:`predicted_lag`) gives 21.8 m at h = 0.5 s and 8.7 m at h = 0.7 s; the closed
  loop must converge to exactly that.
* Our default loiter (Dubins entry, path phase) cannot capture faster than the shortest
  Dubins path to the pattern allows (9.2 s from the paper's start at R_min); it plans
  its join at 1.1 R_min, and we allow 15 % over the Dubins time at that radius, then
  1 m of cross-track error after capture (measured 0.1-0.2 m).
* Waypoints: reached means the switcher reported reached/switched (3D distance below
  the acceptance radius or R_din); the 3D climb must also pass within 50 m of
  (1000, 1000, 1000) and respect |phi| <= 80 deg, |gamma| <= 5 deg, |u2| <= 30 deg/s.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.controller import paper_weights
from liepc_guidance.core.dubins import dubins_length
from liepc_guidance.core.mission import load_mission_file, parse_mission
from liepc_guidance.core.models import GRAVITY, ModelParams
from liepc_guidance.core.references import LoiterReference
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.tools.simulator import SimResult, simulate
from sim_node.plant import PlantParams

V = 150.0
RMIN = ModelParams().min_turn_radius
PHI_MAX, GAMMA_MAX, RATE_MAX = math.radians(80), math.radians(5), math.radians(30)
TOL = 1e-9


def mission_file(repo_root, name: str):
    return load_mission_file(str(repo_root / "config" / "missions" / f"{name}.yaml"), RMIN)


def paper_config(model: str) -> GuidanceConfig:
    """The paper's law: its weights, h = 0.5 s everywhere, no wind estimate."""
    return GuidanceConfig(model=model, weights=paper_weights(model), h=0.5, loiter_h=None,
                          wind_estimation=False, flyable=FlyableParams.off())


def tracking(result: SimResult) -> slice:
    """Rows where a reference was tracked (the last row may be the hold command)."""
    return slice(0, len(result.t) - 1 if result.completed else len(result.t))


def assert_bounds(result: SimResult) -> None:
    assert np.all(np.abs(result.bank) <= PHI_MAX + TOL)
    assert np.all(np.abs(result.gamma_rate) <= RATE_MAX + TOL)
    assert np.all(np.abs(result.state[:, 4]) <= GAMMA_MAX + TOL)
    assert np.all(np.isfinite(result.state))


def predicted_lag(h: float, radius: float = 1000.0, c: float = 0.01) -> float:
    """Standing along-track lag (chord, m) of the paper's planar law on a circle.

    Aircraft on the circle at angle 0 with tangent heading, reference ahead by theta:
    the law's u (eq. 13 with Q = diag(1, 1, c h^2), R = 1) must equal the circle's
    u0 = V^2 / (g R) for the aircraft to stay on it; bisection on theta.
    """
    u0 = V * V / (GRAVITY * radius)
    # At (R, 0) heading north (psi = pi/2): Lambda W = [-h^2/2 g, 0, h g/V], z = [0, h V, 0].
    b = np.array([-h * h / 2 * GRAVITY, 0.0, h * GRAVITY / V])
    z = np.array([0.0, h * V, 0.0])
    q = np.array([1.0, 1.0, c * h * h])

    def excess(theta: float) -> float:
        psi_r = theta + math.pi / 2
        e = np.array([radius - radius * math.cos(theta), -radius * math.sin(theta), -theta])
        d = (h * np.array([V * math.cos(psi_r), V * math.sin(psi_r), V / radius])
             + h * h / 2 * np.array([-V * V / radius * math.sin(psi_r),
                                     V * V / radius * math.cos(psi_r), 0.0]))
        u = -float((b * q) @ (e + z - d)) / (float((b * q) @ b) + 1.0)
        return u - u0

    lo, hi = 0.0, 0.5
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if (excess(mid) > 0) == (excess(lo) > 0) else (lo, mid)
    return 2 * radius * math.sin(0.5 * (lo + hi) / 2)


def test_predicted_lag_values():
    assert predicted_lag(0.5) == pytest.approx(21.80, abs=0.01)
    assert predicted_lag(0.7) == pytest.approx(8.73, abs=0.01)


# -- loiter ---------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["planar", "3d"])
def test_paper_loiter_captures_within_20_m_and_stays(repo_root, model):
    mission = mission_file(repo_root, "loiter_circle")  # entry paper, phase time, h 0.5
    result = simulate(mission, paper_config(model), np.zeros(5), t_max=130.0)
    assert result.completed and result.finish_time() == pytest.approx(120.0)
    rows = tracking(result)
    t, ct, pe = result.t[rows], result.cross_track[rows], result.point_error[rows]
    capture = t[np.argmax(ct < 20.0)]
    assert capture <= 15.0  # measured 13.5 s
    assert np.all(ct[t >= capture] < 20.0)  # captured once, never lost
    assert np.max(ct[t > 60.0]) < 6.0  # measured 5.4 m, still shrinking
    # The point error is the slowly settling along-track lag: always decreasing after
    # the transient, towards (never below) the predicted standing value.
    late = pe[t >= 40.0][::50]
    assert np.all(np.diff(late) < 0)
    assert predicted_lag(0.5) < late[-1] < 45.0  # 38 m at 120 s
    assert_bounds(result)
    assert np.all(result.state[:, 2] == 0.0)


def test_paper_loiter_holds_the_predicted_standing_lag():
    # Start on the circle, tangent, at the predicted lag behind the paper's reference
    # (which starts at (R, 0)): the law must keep the aircraft there.
    lag = predicted_lag(0.5)
    theta = -2 * math.asin(lag / 2000.0)
    start = np.array([1000 * math.cos(theta), 1000 * math.sin(theta), 0.0,
                      theta + math.pi / 2, 0.0])
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                     "altitude": 0, "duration": 60, "entry": "paper", "phase": "time"}]}
    result = simulate(parse_mission(doc, RMIN), paper_config("planar"), start, t_max=60.0)
    rows = tracking(result)
    np.testing.assert_allclose(result.point_error[rows], lag, rtol=0.01)
    assert np.max(result.cross_track[rows]) < 0.2
    np.testing.assert_allclose(np.tan(result.bank[rows]), V * V / (GRAVITY * 1000), rtol=0.005)


@pytest.mark.slow
@pytest.mark.parametrize("h", [0.5, 0.7])
def test_paper_loiter_converges_to_the_predicted_lag(h):
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                     "altitude": 0, "entry": "paper", "phase": "time", "h": h}]}
    result = simulate(parse_mission(doc, RMIN), paper_config("planar"), np.zeros(5),
                      t_max=800.0)
    assert result.point_error[-1] == pytest.approx(predicted_lag(h), rel=0.01)
    assert result.cross_track[-1] < 0.05


def dubins_bound(path, pose, rho: float = RMIN) -> float:
    """Shortest time to join the pattern tangentially at speed V with turn radius rho (s)."""
    return min(dubins_length(pose, (p.x, p.y, p.psi), rho)
               for p in (path.pose(path.length * k / 720) for k in range(720))) / V


def check_default_loiter(leg: dict, start: np.ndarray, model: str,
                         t_max: float) -> SimResult:
    mission = parse_mission({"legs": [leg]}, RMIN)
    result = simulate(mission, GuidanceConfig(model=model), start, t_max=t_max)
    rows = tracking(result)
    t, ct = result.t[rows], result.cross_track[rows]
    path, pose = mission.legs[0].path(), (start[0], start[1], start[3])
    outside = np.flatnonzero(ct >= 5.0)
    capture = t[outside[-1] + 1] if len(outside) else 0.0
    # Physics: no capture before the R_min Dubins path allows (less the time to close the
    # last 5 m). The join path is planned at join_radius_factor * R_min (a margin below
    # the bank limit), so that is the bound the guidance can be held to.
    rho = LoiterReference(path, 0.0, V).join_radius_factor * RMIN
    assert capture >= dubins_bound(path, pose) - 1.0
    assert capture <= 1.15 * dubins_bound(path, pose, rho) + 0.5, (capture, rho)
    assert np.max(ct[t > capture + 20.0]) < 1.0
    assert_bounds(result)
    return result


def test_default_loiter_captures_near_the_dubins_bound():
    leg = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
           "altitude": 0}
    check_default_loiter(leg, np.zeros(5), "planar", t_max=45.0)  # bound 9.2 s, 9.6 s


@pytest.mark.slow
@pytest.mark.parametrize("pattern, length", [("circle", 0), ("racetrack", 2000),
                                             ("figure8", 3000)])
@pytest.mark.parametrize("direction", ["ccw", "cw"])
@pytest.mark.parametrize("start", [(0, 0, 0, 0, 0), (-3000, 500, 0, 1.0, 0),
                                   (2500, 2500, 0, -2.5, 0)])
def test_default_loiter_patterns_capture_and_hold(pattern, length, direction, start):
    leg = {"type": "loiter", "pattern": pattern, "center": [0, 0], "radius": 1000,
           "length": length, "heading_deg": 20, "direction": direction, "altitude": 0}
    result = check_default_loiter(leg, np.array(start, dtype=float), "3d", t_max=150.0)
    if pattern == "figure8":
        # Both loops are flown in turn: a path-following reference must not jump to the
        # other branch at the crossing (that would repeat one loop, still on the path).
        late = result.t > 40.0
        side = result.state[late, :2] @ [math.cos(math.radians(20)), math.sin(math.radians(20))]
        assert 0.35 < np.mean(side > 0) < 0.65
        psi = np.unwrap(result.state[late, 3])
        assert abs(psi[-1] - psi[0]) < 1.5 * 2 * math.pi  # loops cancel; one-way would not


@pytest.mark.parametrize("start, turns", [((0, -6000, 0, math.pi / 2, 0), 1.0),
                                          ((-5000, 0, 0, 0, 0), 2.0)])
def test_loiter_turns_count_laps_on_the_pattern_after_joining(start, turns):
    # 'turns' must be laps flown on the pattern, not laps of time since the leg began
    # (the join from 6 km away takes ~34 s, most of a 41.9 s lap).
    leg = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
           "altitude": 0, "turns": turns}
    result = simulate(parse_mission({"legs": [leg]}, RMIN), GuidanceConfig(model="3d"),
                      np.array(start, dtype=float), t_max=400.0)
    assert result.completed
    rows = tracking(result)
    ct, t = result.cross_track[rows], result.t[rows]
    joined = t[np.flatnonzero(ct >= 5.0)[-1] + 1]
    lap = 2 * math.pi * 1000.0 / V
    assert (result.finish_time() - joined) / lap == pytest.approx(turns, abs=0.03)


# -- waypoints ------------------------------------------------------------------------
@pytest.mark.parametrize("name, model", [("waypoint_single", "planar"),
                                         ("waypoints_three", "planar"),
                                         ("waypoints_three", "3d")])
def test_every_waypoint_of_the_paper_routes_is_reached(repo_root, name, model):
    mission = mission_file(repo_root, name)
    waypoints = mission.legs[0].waypoints
    result = simulate(mission, paper_config(model), np.zeros(5), t_max=200.0)
    assert result.completed
    assert result.waypoints_reached() == len(waypoints)
    assert not [e for _, e in result.events if e.kind.is_waypoint and not e.kind.counts_as_reached]
    for i, wp in enumerate(waypoints):
        distance = np.min(np.linalg.norm(result.state[:, :3] - wp, axis=1))
        limit = 50.0 if i == len(waypoints) - 1 else 350.0  # acceptance; R_din <= 332 m
        assert distance < limit, (i, distance)
    assert_bounds(result)


def test_single_waypoint_is_reached_about_as_fast_as_possible(repo_root):
    # From (0, 0) heading east to (500, 1000): the straight-line time is 7.45 s; a Dubins
    # turn first makes 7.9 s the physical minimum (to 50 m).
    result = simulate(mission_file(repo_root, "waypoint_single"), paper_config("planar"),
                      np.zeros(5), t_max=60.0)
    assert math.hypot(500, 1000) / V < result.finish_time() < 9.0


def test_3d_climb_reaches_the_top_waypoint_within_bounds(repo_root):
    result = simulate(mission_file(repo_root, "climb_3d"), paper_config("3d"), np.zeros(5),
                      t_max=300.0)
    assert result.completed
    assert result.waypoints_reached() == 2
    top = np.min(np.linalg.norm(result.state[:, :3] - [1000, 1000, 1000], axis=1))
    assert top < 50.0
    assert_bounds(result)
    assert np.max(np.abs(result.state[:, 4])) == pytest.approx(GAMMA_MAX)  # it had to climb
    # z' = V gamma <= 13.09 m/s: 1000 m need 76.4 s at least, hence a spiral (more than
    # one full turn) where the direct distance is only ~1.4 km.
    finish = result.finish_time()
    assert 1000.0 / (V * GAMMA_MAX) < finish < 1.2 * 1000.0 / (V * GAMMA_MAX)
    assert np.ptp(np.unwrap(result.state[:, 3])) > 2 * math.pi


def test_paper_mission_completes(repo_root):
    mission = mission_file(repo_root, "paper_mission")
    result = simulate(mission, GuidanceConfig(model="3d"), np.zeros(5), t_max=600.0)
    assert result.completed
    events = [str(e) for _, e in result.events]
    assert events[-3:] == ["waypoint 0 reached", "leg 2 completed", "mission completed"]
    times = {str(e): t for t, e in result.events}
    order = ["leg 0 completed", "leg 1 completed", "leg 2 completed", "mission completed"]
    assert [times[e] for e in order] == sorted(times[e] for e in order)
    assert times["leg 1 completed"] - times["leg 0 completed"] == pytest.approx(120.0, abs=0.03)
    # Legs run in order, each from where the previous ended: one aircraft, no jumps.
    np.testing.assert_array_equal(np.unique(result.leg), [0, 1, 2])
    assert np.all(np.diff(result.leg) >= 0)
    steps = np.linalg.norm(np.diff(result.state[:, :3], axis=0), axis=1)
    assert np.max(steps) < V / 50 * 1.01
    # The climb ends within 50 m of (1000, 1000, 1000); the loiter holds 1000 m; the
    # approach ends within 50 m of the origin.
    climb = result.t <= times["leg 0 completed"]  # the reaching row already starts leg 1
    assert np.min(np.linalg.norm(result.state[climb, :3] - 1000.0, axis=1)) < 50.0
    loiter = (result.leg == 1) & (result.t > times["leg 0 completed"] + 30.0)
    assert np.max(np.abs(result.state[loiter, 2] - 1000.0)) < 20.0
    assert np.linalg.norm(result.state[-1, :3]) < 50.0
    assert_bounds(result)


def test_a_run_does_not_leak_its_wind_estimate_into_the_config():
    # The wind estimate is written into the model parameters; a second run from the same
    # config (here without estimation) must not fly with the first run's stale 12 m/s.
    mission = parse_mission({"legs": [{"type": "waypoints", "waypoints": [[3000, 2000, 0]]}]},
                            RMIN)
    config = GuidanceConfig(model="3d", wind_estimation=True)
    simulate(mission, config, np.zeros(5), t_max=10.0, plant=PlantParams(wind=(12.0, 0.0)))
    assert config.params.wind == (0.0, 0.0)
    calm = replace(config, wind_estimation=False)
    again = simulate(mission, calm, np.zeros(5), t_max=20.0)
    fresh = simulate(mission, GuidanceConfig(model="3d", wind_estimation=False), np.zeros(5),
                     t_max=20.0)
    np.testing.assert_array_equal(again.bank, fresh.bank)

"""Flight quality: every scenario flown by every compared controller, and its metrics.

Metric definitions (all distances horizontal, m; times s from the leg start):

* *capture*: first time after which the cross-track distance to the pattern stays below
  20 m until the loiter leg ends (:func:`liepc_guidance.core.metrics.time_to_capture`).
* *XT RMS / max*: cross-track distance after capture; *point error max*: distance to the
  reference point after capture (LiePC tracks the point; L1 only follows the path, so its
  point error is not meaningful and shown for completeness). *XT RMS floor* (circles):
  the least XT RMS after capture any arrival from that side could have over the same
  time, the approach within 20 m counting after capture
  (:func:`liepc_guidance.core.bounds.capture_tail`).
* *waypoints reached*: :func:`liepc_guidance.core.events.waypoints_reached` of the flight's
  events (the simulator's :meth:`SimResult.waypoints_reached`).
* *overshoot* at an intermediate waypoint B of a route A -> B -> C: the largest distance by
  which the aircraft goes beyond the line B-C on the side away from A while C is the
  active waypoint. A turn flown inside the corner (the R_min fillet tangent to both legs,
  or any tighter cut) scores 0; a late or wide turn scores how far it swings out. Turns
  into a leg too steep to climb at gamma_max (the 3D climb's spiral) are not counted.
* *violations*: control updates whose commands or flight-path angle exceed the bounds
  (:func:`liepc_guidance.core.metrics.count_violations`); *command violations* only the
  commands (bank, gamma rate): on JSBSim the real flight-path angle is judged by its peak
  (``max_gamma_deg``) against the bound + 0.5 deg instead.
* *true bank beyond the bound*: seconds in which the plant's true bank (the airframe's
  roll; the kinematic plant's lagged bank) exceeds the bank bound by more than
  :data:`TRUE_BANK_TOLERANCE_DEG`, and its peak (``true_bank_max_deg``). A command
  saturated at the bound is no violation, but an inner loop that overshoots it flies
  beyond it (JSBSim c172x_loiter_cw: NPFG's roll 46.9 deg against its 45 deg command).
* *altitude error* (loiters): the largest ``|z - leg altitude|`` after capture.
* *altitude error at reach*: ``|z - z_wp|`` when each waypoint is left (reached,
  switched, passed or abandoned), and its largest value. A controller whose switch
  distance is large (NPFG's ``max(acceptance, min(500 m, 0.32 e_b))``, L1's PX4 rule)
  leaves a climb waypoint while still far below it and so "finishes" a climb sooner than
  the climb itself takes (climb_3d: NPFG 253 m below at 62 s; the climb at gamma_max to
  within 50 m takes 72.6 s): a finish time is only comparable with this error beside it.
* *straight-leg bank RMS*: RMS of the bank command on waypoint legs where the aircraft is
  farther than :data:`STRAIGHT_MARGIN` R_min from both ends of its leg (the start position
  for the first), after the first :data:`STRAIGHT_SETTLE` s of the flight.
* *line capture* (scenarios with a ``line_waypoint``: a straight leg joined from beside
  it, :func:`line_quality`): the time from the flight's start (the same instant for every
  law) until the cross-track distance to that leg's line drops below 20 m for good, the
  leg being active (a law whose fly-by switch comes later starts the leg nearer the line,
  so a clock started at its own switch would favour it); the XT RMS and max after that
  capture (the tail of the approach and any standing drift), the XT RMS over the second
  half of the leg, and the switch time and offset the leg began with.
* *airspeed*: the plant's true airspeed, lowest value and largest drop below V (JSBSim:
  what a climb costs; the kinematic plant's is V).
* *smoothness*: bank-command total variation per second, reversals > 20 deg, fraction of
  the time at the bank limit and bank-rate RMS of the whole flight
  (:func:`liepc_guidance.core.metrics.command_smoothness`).

Where a flight is made: :func:`fly` is the one place a (scenario, controller) pair becomes
a simulated flight. The controllers are the registry
:data:`liepc_guidance.tools.scenarios.CONTROLLERS` (a new controller is one entry there);
the plants are named (:mod:`liepc_guidance.tools.bench.plants`: ``kinematic``, the
scenario's kinematic plant, by default, or ``jsbsim:<airframe>``).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from liepc_guidance.core.bounds import capture_tail
from liepc_guidance.core.metrics import (
    CAPTURE_THRESHOLD,
    Bounds,
    FlightSeries,
    compute_metrics,
    time_to_capture,
)
from liepc_guidance.core.mission import LoiterLeg, Mission, MissionError, WaypointLeg
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import circle_of
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.plants import DEFAULT_PLANT, flies, plant_for
from liepc_guidance.tools.scenarios import CONTROLLERS, Controller, Scenario
from liepc_guidance.tools.simulator import SimResult, simulate

CONTROL_RATE = 50.0
"""Control rate of every simulated flight, Hz."""

STRAIGHT_MARGIN = 3.0
"""Straight-leg rows are farther than this many R_min from both ends of the leg."""

STRAIGHT_SETTLE = 20.0
"""Straight-leg rows start this long after the flight start, s (the initial turn-in)."""

TRUE_BANK_TOLERANCE_DEG = 0.5
"""How far the true bank may pass the bank bound before it counts as beyond it, deg (the
issue's rule for the real flight-path angle: its bound + 0.5 deg)."""


def fly(scenario: Scenario, controller: Controller, plant: str = DEFAULT_PLANT,
        turbulence: tuple[int, int] = (0, 0)) -> tuple[Mission, SimResult, GuidanceConfig]:
    """Fly ``scenario`` with ``controller`` on ``plant`` (:mod:`.plants`) offline.

    Returns the mission, the flight and the configuration flown (the plant's aircraft).
    ``turbulence`` = (severity, seed) of a JSBSim plant.
    """
    config = scenario.configure(controller.config(scenario.model), controller.knows_lag)
    flight = plant_for(plant, scenario, config, controller.knows_lag, turbulence)
    mission = scenario.mission(flight.config.params, controller.loiter, controller.waypoints)
    result = simulate(mission, flight.config, scenarios.initial_array(scenario),
                      scenario.t_max, CONTROL_RATE, plant=flight.spec,
                      angles_from_velocity=flight.angles_from_velocity)
    return mission, result, flight.config


def turn_overshoots(mission: Mission, result: SimResult, gamma_max: float) -> list[float]:
    """Overshoot at every intermediate waypoint of every waypoint leg, m (see module doc).

    Turns into a leg too steep to climb at ``gamma_max`` (rad) are skipped: the aircraft
    must spiral there, which is not an overshoot.
    """
    out = []
    for index, leg in enumerate(mission.legs):
        rows = np.flatnonzero(result.leg == index)
        if not isinstance(leg, WaypointLeg) or rows.size == 0:
            continue
        pts = np.asarray(leg.waypoints, dtype=float)[:, :2]
        origin = result.state[rows[0], :2]
        z = np.asarray(leg.waypoints, dtype=float)[:, 2]
        for i in range(len(pts) - 1):
            a = origin if i == 0 else pts[i - 1]
            b, c = pts[i], pts[i + 1]
            if abs(z[i + 1] - z[i]) > np.linalg.norm(c - b) * math.tan(gamma_max):
                continue  # the climb needs a spiral: no turn to overshoot
            window = rows[result.waypoint[rows] == i + 1]
            if window.size == 0:
                continue
            bc = (c - b) / np.linalg.norm(c - b)
            side_a = math.copysign(1.0, bc[0] * (a[1] - b[1]) - bc[1] * (a[0] - b[0]))
            p = result.state[window, :2] - b
            beyond = -side_a * (bc[0] * p[:, 1] - bc[1] * p[:, 0])
            out.append(float(max(0.0, beyond.max())))
    return out


def reach_altitude_errors(mission: Mission, result: SimResult) -> list[float]:
    """``|z - z_wp|`` at every waypoint event of the flight, m (module doc)."""
    out = []
    for t, event in result.events:
        leg = mission.legs[event.leg] if event.kind.is_waypoint else None
        if not isinstance(leg, WaypointLeg) or not 0 <= event.waypoint < len(leg.waypoints):
            continue
        k = min(int(np.searchsorted(result.t, t)), len(result.t) - 1)
        out.append(abs(float(result.state[k, 2]) - float(leg.waypoints[event.waypoint][2])))
    return out


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def straight_bank_rms(mission: Mission, result: SimResult, min_turn_radius: float) -> float | None:
    """Bank-command RMS on the straight parts of waypoint legs, deg (see module doc)."""
    keep = np.zeros(len(result.t), bool)
    margin = STRAIGHT_MARGIN * min_turn_radius
    for index, leg in enumerate(mission.legs):
        rows = np.flatnonzero((result.leg == index) & (result.waypoint >= 0))
        if not isinstance(leg, WaypointLeg) or rows.size == 0:
            continue
        pts = np.asarray(leg.waypoints, dtype=float)[:, :2]
        start = result.state[rows[0], :2]
        ends = np.vstack([start, pts])
        wp = np.clip(result.waypoint[rows], 0, len(pts) - 1)
        pos = result.state[rows, :2]
        far = ((np.linalg.norm(pos - ends[wp + 1], axis=1) > margin)
               & (np.linalg.norm(pos - ends[wp], axis=1) > margin))
        keep[rows[far]] = True
    keep &= result.t >= result.t[0] + STRAIGHT_SETTLE
    if not keep.any():
        return None
    return float(np.degrees(np.sqrt(np.mean(result.bank[keep] ** 2))))


def _xt_floor(leg: LoiterLeg, at_capture: np.ndarray, params: ModelParams | None,
              after: float, period: float) -> float | None:
    """Least XT RMS after capture on a circle leg (None: not a circle, or no params).

    ``after``: from the capture sample to the last, s; ``period``: the sample interval.
    """
    circle = circle_of(leg.path())
    if params is None or circle is None or circle.radius <= params.min_turn_radius:
        return None
    inside = math.dist(at_capture[:2].tolist(), circle.center.tolist()) < circle.radius
    tail = capture_tail(circle.radius, params.min_turn_radius, params.speed,
                        CAPTURE_THRESHOLD, inside, period)
    return tail.rms(after + period)   # the mean over the samples: one period each


def loiter_quality(mission: Mission, result: SimResult,
                   params: ModelParams | None = None) -> dict:
    """Capture and tracking metrics of the first loiter leg (cross-track based).

    With ``params`` (the aircraft's speed and R_min) a circle's ``xt_rms_floor_m`` too:
    the least XT RMS after capture of an arrival from the side the aircraft came from
    (``bounds.capture_tail``) over the same time after capture.
    """
    index = next(i for i, leg in enumerate(mission.legs) if isinstance(leg, LoiterLeg))
    rows = np.flatnonzero((result.leg == index) & np.isfinite(result.cross_track))
    if rows.size == 0:
        return {"capture_s": None}
    t, xt, pe = result.t[rows], result.cross_track[rows], result.point_error[rows]
    dz = np.abs(result.state[rows, 2] - mission.legs[index].altitude)
    capture = time_to_capture(t, xt, CAPTURE_THRESHOLD)
    out: dict = {"capture_s": capture, "leg_start_s": float(t[0])}
    if capture is not None:
        after = t >= t[0] + capture
        out.update(xt_rms_m=float(np.sqrt(np.mean(xt[after] ** 2))),
                   xt_max_m=float(xt[after].max()),
                   point_error_max_m=float(pe[after].max()),
                   point_error_rms_m=float(np.sqrt(np.mean(pe[after] ** 2))),
                   altitude_error_max_m=float(dz[after].max()))
        floor = _xt_floor(mission.legs[index], result.state[rows[after][0]], params,
                          float(t[-1] - t[after][0]), float(np.median(np.diff(t))))
        if floor is not None:
            out["xt_rms_floor_m"] = floor
    half = t >= 0.5 * (t[0] + t[-1])
    out["xt_rms_second_half_m"] = float(np.sqrt(np.mean(xt[half] ** 2)))
    out["xt_max_second_half_m"] = float(xt[half].max())
    return out


def line_quality(mission: Mission, result: SimResult, waypoint: int) -> dict:
    """Capture of the straight leg ending at ``waypoint`` of the first waypoint leg (module doc).

    The leg runs from waypoint ``waypoint - 1`` to ``waypoint`` (>= 1); distances are to
    its infinite line, horizontal, m; times s from the flight's start.
    """
    index = next(i for i, leg in enumerate(mission.legs) if isinstance(leg, WaypointLeg))
    rows = np.flatnonzero((result.leg == index) & (result.waypoint == waypoint))
    if rows.size == 0:
        return {"capture_s": None}
    pts = np.asarray(mission.legs[index].waypoints, dtype=float)[:, :2]
    a, b = pts[waypoint - 1], pts[waypoint]
    u = (b - a) / np.linalg.norm(b - a)
    p = result.state[rows, :2] - a
    xt = np.abs(u[0] * p[:, 1] - u[1] * p[:, 0])
    t = result.t[rows]
    start = float(t[0] - result.t[0])
    out: dict = {"leg_start_s": start, "start_offset_m": float(xt[0])}
    capture = time_to_capture(t, xt, CAPTURE_THRESHOLD)
    out["capture_s"] = None if capture is None else start + capture
    if capture is not None:
        after = xt[t >= t[0] + capture]
        out.update(xt_rms_m=float(np.sqrt(np.mean(after ** 2))), xt_max_m=float(after.max()))
    half = xt[t >= 0.5 * (t[0] + t[-1])]
    out["xt_rms_second_half_m"] = float(np.sqrt(np.mean(half ** 2)))
    return out


def quality(scenario: Scenario, controller: Controller, plant: str = DEFAULT_PLANT,
            turbulence: tuple[int, int] = (0, 0)) -> dict:
    """All quality metrics of one flight on ``plant`` (JSON-ready)."""
    t0 = time.perf_counter()
    mission, result, flown = fly(scenario, controller, plant, turbulence)
    wall = time.perf_counter() - t0
    params = flown.params
    series = FlightSeries.from_sim_result(result, name=f"{scenario.name}/{controller.key}")
    flight = compute_metrics(series, mission, Bounds.from_params(params))
    total_wp = sum(len(leg.waypoints) for leg in mission.legs if isinstance(leg, WaypointLeg))
    out: dict = {
        "completed": bool(result.completed),
        "finish_s": _finite(result.finish_time()),
        "waypoints_reached": result.waypoints_reached(),
        "waypoints_total": total_wp,
        "events": [f"{t:.2f} {e}" for t, e in result.events],
        "violations": flight.violations.total,
        "command_violations": flight.violations.bank + flight.violations.gamma_rate,
        "gamma_max_deg": math.degrees(params.gamma_max),
        "max_bank_deg": flight.violations.max_abs_bank_deg,
        "max_gamma_deg": flight.violations.max_abs_gamma_deg,
        "smoothness": dataclasses.asdict(flight.smoothness),
        "closest_approach_m": [e.closest_approach for _, e in result.events
                               if e.kind.is_waypoint],
        "reach_altitude_error_m": reach_altitude_errors(mission, result),
        "wall_s": wall,
        "straight_bank_rms_deg": straight_bank_rms(mission, result, params.min_turn_radius),
    }
    out.update(true_bank_beyond(result, params.bank_max))
    if result.airspeed.size:
        out["airspeed_min_mps"] = float(result.airspeed.min())
        out["airspeed_drop_mps"] = float(max(0.0, params.speed - result.airspeed.min()))
    out["gamma_excess_deg"] = out["max_gamma_deg"] - out["gamma_max_deg"]
    out["reach_altitude_error_max_m"] = max(out["reach_altitude_error_m"], default=None)
    if any(isinstance(leg, LoiterLeg) for leg in mission.legs):
        out["loiter"] = loiter_quality(mission, result, params)
    if scenario.line_waypoint is not None:
        out["line"] = line_quality(mission, result, scenario.line_waypoint)
    overshoots = turn_overshoots(mission, result, params.gamma_max)
    if overshoots:
        out["overshoot_max_m"] = max(overshoots)
        out["overshoots_m"] = overshoots
    return out


def true_bank_beyond(result: SimResult, bank_max: float) -> dict:
    """``true_bank_max_deg`` and ``true_bank_over_s`` of a flight (see the module docstring).

    Empty for a series without the plant's true bank. ``bank_max`` in rad.
    """
    if result.bank_true.size < 2:
        return {}
    true = np.degrees(np.abs(result.bank_true))
    over = true > math.degrees(bank_max) + TRUE_BANK_TOLERANCE_DEG
    dt = float(np.median(np.diff(result.t)))
    return {"true_bank_max_deg": float(true.max()),
            "true_bank_over_s": float(np.count_nonzero(over)) * dt}


def quality_job(args: tuple) -> tuple[str, str, dict]:
    """(scenario name, controller key, metrics) of one flight: a picklable pool job.

    ``args`` = (scenario, controller[, plant name[, turbulence]]). A mission
    the plant's aircraft cannot fly (e.g. a loiter radius below its R_min) gives
    ``{"skipped": reason}``.
    """
    scenario, controller, *plant = args
    try:
        metrics = quality(scenario, controller, *plant)
    except MissionError as exc:
        metrics = {"skipped": str(exc)}
    return scenario.name, controller.key, metrics


def quality_table(selected: list[Scenario], jobs: int, progress: bool,
                  plant: str = DEFAULT_PLANT, skipped: dict | None = None,
                  turbulence: tuple[int, int] = (0, 0)) -> dict:
    """Quality metrics of every scenario x controller on ``plant``.

    A flight the plant's aircraft cannot fly is left out of the table; its reason goes
    into ``skipped`` (``{"scenario/controller": reason}``) when given. ``turbulence`` =
    (severity, seed) of a JSBSim plant.
    """
    work = [(s, c, plant, turbulence) for s in selected if flies(plant, s) for c in CONTROLLERS
            if c.flies(s)]
    out: dict = {s.name: {} for s in selected if flies(plant, s)}
    bar = tqdm(total=len(work), desc=f"flights ({plant})", unit="flight", disable=not progress,
               file=sys.stderr)

    def record(name: str, key: str, metrics: dict) -> None:
        if "skipped" in metrics:
            if skipped is not None:
                skipped[f"{name}/{key}"] = metrics["skipped"]
        else:
            out[name][key] = metrics
        bar.update()

    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for result in pool.map(quality_job, work):
                record(*result)
    else:
        for job in work:
            record(*quality_job(job))
    bar.close()
    return out

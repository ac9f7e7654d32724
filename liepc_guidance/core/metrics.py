"""Flight metrics from time series, whatever the series came from (ROS-free).

:class:`FlightSeries` is one row per control update, exactly like the offline simulator's
:class:`~liepc_guidance.tools.simulator.SimResult`; :meth:`FlightSeries.from_sim_result` wraps a
simulation and :func:`liepc_guidance.bags.reader.read_bag` builds one from a recorded bag.
:func:`compute_metrics` then computes the same numbers for both, which is what makes
"the analysis of a bag agrees with the offline simulator" a meaningful check.

Definitions (per leg; a leg spans the control updates whose active leg index is that leg):

- *capture signal*: on loiter legs the larger of the distance to the reference point
  (``point_error``, the paper's measure, Fig. 24) and the cross-track distance to the
  pattern: with the paper's entry the reference point is on the pattern, so this is the
  point error, while with a Dubins entry the reference first runs along the join path
  and only the cross-track says when the aircraft is on the loiter. On waypoint legs the
  cross-track distance to the leg line (the point error there is the distance to the
  waypoint and only ends at the acceptance radius).
- *time to capture*: time from the leg's first update until the capture signal drops below
  ``threshold`` (20 m by default) and stays below it until the leg ends; ``None`` when the
  signal is above the threshold at the end of the leg. Updates while the guidance holds
  (NaN errors) are ignored.
- *cross-track RMS / max*: over the updates after capture (``None`` if not captured), and
  over the whole leg (``cross_track_rms_leg``, ``cross_track_max_leg``).
- *completed*: a leg-completed event for N, or a later leg becoming active, or the
  mission-completed event when N is the mission's last leg.
- *waypoints reached*: :func:`liepc_guidance.core.events.waypoints_reached`, the waypoint
  events of the leg that count as reached (reached or switched; not passed or abandoned).
  A simulation and a bag give the same number because the node (and the offline bag
  writer) publish one status per event with its typed fields.
- *bound violations*: updates whose bank command exceeds the bank bound, whose
  flight-path-angle rate command exceeds the rate bound, or whose flight-path angle exceeds
  the gamma bound, by more than ``Bounds.tolerance`` (rad, rad/s). The tolerance absorbs
  the rounding of a round trip through quaternions and CDR (about 1e-15 rad); a command
  that is saturated *at* its bound is not a violation.

Command smoothness (whole flight, :func:`command_smoothness`; the bank command is the
series' ``bank``, finite updates only, in degrees):

- *bank total variation per second*: sum of |bank[k+1] - bank[k]| over the flight, divided
  by its duration, deg/s. A steady turn scores 0; a +-80 deg flip every other update at
  50 Hz scores 4000 deg/s.
- *bank reversals*: how often the command turns back by more than ``REVERSAL_THRESHOLD``
  (20 deg) from its last extreme (peak-valley hysteresis: the first swing away from the
  start is a move, not a reversal; wiggles smaller than the threshold never count).
- *time at the bank limit*: fraction of the updates whose |bank| is within
  ``LIMIT_TOLERANCE`` (0.1 deg) of the bank bound.
- *bank-rate RMS*: RMS of the command's finite-difference rate (bank[k+1] - bank[k]) /
  (t[k+1] - t[k]), deg/s.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from liepc_guidance.core.events import Event, EventKind, leg_completed, waypoints_reached
from liepc_guidance.core.mission import LoiterLeg, Mission, WaypointLeg
from liepc_guidance.core.models import ModelParams

CAPTURE_THRESHOLD = 20.0
"""Default capture threshold, m (the paper: "error under 20 m")."""

REVERSAL_THRESHOLD = math.radians(20.0)
"""Swing of the bank command back from its last extreme that counts as a reversal, rad."""

LIMIT_TOLERANCE = math.radians(0.1)
"""A bank command within this of the bank bound is "at the limit", rad."""



@dataclass
class FlightSeries:
    """Time series of a flight, one row per control update (ENU, SI, radians).

    Attributes:
        t: time, s (0 = the first update).
        state: k x 5 aircraft state [x, y, z, psi, gamma] the guidance saw.
        reference: k x 5 reference [x, y, z, psi, gamma]; NaN while holding.
        bank: bank command, rad, *paper sign* (positive = left turn).
        gamma_rate: flight-path-angle rate command, rad/s.
        h: prediction interval in use, s (NaN if unknown).
        point_error: distance to the reference point, m (NaN while holding).
        cross_track: distance to the path, m (NaN while holding).
        leg: active leg index (-1 = unknown / no mission).
        waypoint: active waypoint index in a waypoint leg, -1 otherwise.
        events: (t, event) mission events in time order (typed, see
            :mod:`liepc_guidance.core.events`).
        name: label used in plots and reports.
    """

    t: np.ndarray
    state: np.ndarray
    reference: np.ndarray
    bank: np.ndarray
    gamma_rate: np.ndarray
    h: np.ndarray
    point_error: np.ndarray
    cross_track: np.ndarray
    leg: np.ndarray
    waypoint: np.ndarray
    events: list[tuple[float, Event]] = field(default_factory=list)
    name: str = ""

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @classmethod
    def from_sim_result(cls, result: FlightSeries, name: str = "simulation") -> FlightSeries:
        """The series of an offline run (a ``SimResult`` is a FlightSeries), named ``name``."""
        return cls(**{f.name: getattr(result, f.name) for f in fields(cls) if f.name != "name"},
                   name=name)


@dataclass(frozen=True)
class Bounds:
    """Command and state bounds the violations are counted against (rad, rad/s)."""

    bank_max: float = ModelParams().bank_max
    gamma_max: float = ModelParams().gamma_max
    gamma_rate_max: float = ModelParams().gamma_rate_max
    tolerance: float = 1e-6

    @classmethod
    def from_params(cls, params: ModelParams) -> Bounds:
        """The bounds of a model's parameters."""
        return cls(params.bank_max, params.gamma_max, params.gamma_rate_max)


@dataclass
class Violations:
    """Number of updates beyond each bound, and the largest magnitudes seen (deg, deg/s)."""

    bank: int = 0
    gamma_rate: int = 0
    gamma: int = 0
    max_abs_bank_deg: float = 0.0
    max_abs_gamma_rate_deg_s: float = 0.0
    max_abs_gamma_deg: float = 0.0

    @property
    def total(self) -> int:
        """All violating updates (a row can count once per bound)."""
        return self.bank + self.gamma_rate + self.gamma


@dataclass
class Smoothness:
    """How smooth the bank command is (definitions in the module docstring).

    Attributes:
        bank_tv_deg_s: total variation of the bank command per second, deg/s.
        bank_reversals: reversals of the bank command by more than 20 deg.
        bank_at_limit_fraction: fraction of the updates at the bank bound, 0..1.
        bank_rate_rms_deg_s: RMS of the bank command's rate, deg/s.
    """

    bank_tv_deg_s: float = 0.0
    bank_reversals: int = 0
    bank_at_limit_fraction: float = 0.0
    bank_rate_rms_deg_s: float = 0.0


def bank_reversals(values: np.ndarray, threshold: float = REVERSAL_THRESHOLD) -> int:
    """Times ``values`` (a bank command, rad) turn back by more than ``threshold``.

    Peak-valley hysteresis: the first swing of more than ``threshold`` away from the first
    value sets the direction (not a reversal); afterwards the running extreme follows the
    values in that direction, and a retreat of more than ``threshold`` from it is one
    reversal and flips the direction. A turn entry and exit (0 -> 40 -> 0 deg) is one
    reversal; chatter between +-80 deg one per update. NaN values are skipped.
    """
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size < 2:
        return 0
    count, direction, extreme = 0, 0, float(values[0])
    for v in values[1:].tolist():
        if direction == 0:
            if abs(v - extreme) > threshold:
                direction, extreme = (1 if v > extreme else -1), v
        elif (v - extreme) * direction > 0:
            extreme = v
        elif (extreme - v) * direction > threshold:
            count, direction, extreme = count + 1, -direction, v
    return count


def command_smoothness(t: np.ndarray, bank: np.ndarray, bank_max: float) -> Smoothness:
    """Smoothness of the bank command ``bank`` (rad) sampled at times ``t`` (s).

    ``bank_max`` is the bank bound, rad. Non-finite commands (holding) are dropped first.
    """
    ok = np.isfinite(bank) & np.isfinite(t)
    t, bank = t[ok], bank[ok]
    if bank.size < 2 or not t[-1] > t[0]:
        return Smoothness(bank_at_limit_fraction=float(
            np.mean(np.abs(bank) >= bank_max - LIMIT_TOLERANCE)) if bank.size else 0.0)
    step = np.diff(bank)
    return Smoothness(
        bank_tv_deg_s=math.degrees(float(np.abs(step).sum()) / float(t[-1] - t[0])),
        bank_reversals=bank_reversals(bank),
        bank_at_limit_fraction=float(np.mean(np.abs(bank) >= bank_max - LIMIT_TOLERANCE)),
        bank_rate_rms_deg_s=bank_rate_rms(t, bank))


def bank_rate_rms(t: np.ndarray, bank: np.ndarray) -> float:
    """RMS of the rate of the bank command ``bank`` (rad) at times ``t`` (s), deg/s.

    The rate is the finite difference between successive finite commands; 0 for fewer
    than two.
    """
    t, bank = np.asarray(t, dtype=float), np.asarray(bank, dtype=float)
    ok = np.isfinite(bank) & np.isfinite(t)
    dt, step = np.diff(t[ok]), np.diff(bank[ok])
    rate = step[dt > 0] / dt[dt > 0]
    return math.degrees(float(np.sqrt(np.mean(rate**2)))) if rate.size else 0.0


@dataclass
class LegMetrics:
    """Metrics of one leg (times in s from the leg's first update, distances in m)."""

    leg: int
    kind: str
    t_start: float
    t_end: float
    capture_signal: str
    time_to_capture: float | None
    cross_track_rms: float | None
    cross_track_max: float | None
    cross_track_rms_leg: float | None
    cross_track_max_leg: float | None
    final_point_error: float | None
    waypoints_total: int | None
    waypoints_reached: int
    completed: bool
    violations: Violations

    @property
    def duration(self) -> float:
        """Time spent on the leg, s."""
        return self.t_end - self.t_start


@dataclass
class FlightMetrics:
    """Metrics of a whole flight."""

    name: str
    updates: int
    duration: float
    completed: bool
    finish_time: float | None
    waypoints_reached: int
    capture_threshold: float
    legs: list[LegMetrics]
    violations: Violations
    smoothness: Smoothness = field(default_factory=Smoothness)

    def to_dict(self) -> dict:
        """JSON-ready dict (None for undefined values, never NaN)."""
        out = asdict(self)
        out["violations"]["total"] = self.violations.total
        for leg, src in zip(out["legs"], self.legs, strict=True):
            leg["duration"] = src.duration
            leg["violations"]["total"] = src.violations.total
        return _clean(out)


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _clean(obj.item())
    return obj


def count_violations(series: FlightSeries, bounds: Bounds, rows: np.ndarray | slice) -> Violations:
    """Bound violations among ``rows`` of ``series`` (see the module docstring)."""
    bank = np.abs(series.bank[rows])
    rate = np.abs(series.gamma_rate[rows])
    gamma = np.abs(series.state[rows, 4])

    def over(values: np.ndarray, bound: float) -> int:
        return int(np.count_nonzero(values > bound + bounds.tolerance))

    def peak(values: np.ndarray) -> float:
        finite = values[np.isfinite(values)]
        return math.degrees(float(finite.max())) if finite.size else 0.0

    return Violations(bank=over(bank, bounds.bank_max),
                      gamma_rate=over(rate, bounds.gamma_rate_max),
                      gamma=over(gamma, bounds.gamma_max), max_abs_bank_deg=peak(bank),
                      max_abs_gamma_rate_deg_s=peak(rate), max_abs_gamma_deg=peak(gamma))


def capture_index(signal: np.ndarray, threshold: float) -> int | None:
    """First index from which ``signal`` stays below ``threshold`` to its end, or None.

    The one definition of capture (used by the simulator's metrics, the benchmark and the
    tuner): "stays below", not "first drops below", so a pass through the band that leaves
    it again does not count. A NaN sample counts as not below; callers that must ignore
    holds drop them first (:func:`time_to_capture` does).
    """
    above = np.flatnonzero(~(np.asarray(signal) < threshold))
    if above.size == 0:
        return 0
    k = int(above[-1]) + 1
    return k if k < len(signal) else None


def time_to_capture(t: np.ndarray, signal: np.ndarray, threshold: float) -> float | None:
    """Time from ``t[0]`` until ``signal`` drops below ``threshold`` for good, or None.

    NaN samples (guidance holding) are ignored; an all-NaN signal is never captured.
    Capture as :func:`capture_index` defines it.
    """
    ok = np.isfinite(signal)
    if not ok.any():
        return None
    t, signal = t[ok], signal[ok]
    k = capture_index(signal, threshold)
    return None if k is None else float(t[k] - t[0])


def _rms_max(values: np.ndarray) -> tuple[float | None, float | None]:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None, None
    return float(np.sqrt(np.mean(values**2))), float(values.max())


def events_by_leg(events: list[tuple[float, Event]]) -> dict[int, list[Event]]:
    """The events of each leg, in time order."""
    out: dict[int, list[Event]] = {}
    for _, event in events:
        out.setdefault(event.leg, []).append(event)
    return out


def _leg_kind(index: int, mission: Mission | None, waypoint: np.ndarray) -> tuple[str, int | None]:
    if mission is not None and 0 <= index < len(mission.legs):
        leg = mission.legs[index]
        if isinstance(leg, WaypointLeg):
            return "waypoints", len(leg.waypoints)
        if isinstance(leg, LoiterLeg):
            return "loiter", None
    return ("waypoints" if (waypoint >= 0).any() else "loiter"), None


def leg_metrics(series: FlightSeries, index: int, rows: np.ndarray, leg_events: list[Event],
                mission: Mission | None, bounds: Bounds, threshold: float,
                completed: bool) -> LegMetrics:
    """Metrics of leg ``index`` whose updates are ``rows`` (indices into ``series``)."""
    kind, total = _leg_kind(index, mission, series.waypoint[rows])
    t = series.t[rows]
    if kind == "waypoints":
        signal_name, signal = "cross_track", series.cross_track[rows]
    else:
        signal_name = "max(point_error, cross_track)"
        signal = np.maximum(series.point_error[rows], series.cross_track[rows])
    capture = time_to_capture(t, signal, threshold)
    cross = series.cross_track[rows]
    after = cross[t >= t[0] + capture] if capture is not None else np.array([])
    rms, peak = _rms_max(after) if capture is not None else (None, None)
    rms_leg, peak_leg = _rms_max(cross)
    point = series.point_error[rows]
    finite_point = point[np.isfinite(point)]
    return LegMetrics(
        leg=index, kind=kind, t_start=float(t[0]), t_end=float(t[-1]),
        capture_signal=signal_name, time_to_capture=capture, cross_track_rms=rms,
        cross_track_max=peak, cross_track_rms_leg=rms_leg, cross_track_max_leg=peak_leg,
        final_point_error=float(finite_point[-1]) if finite_point.size else None,
        waypoints_total=total,
        waypoints_reached=waypoints_reached(leg_events) if kind == "waypoints" else 0,
        completed=completed,
        violations=count_violations(series, bounds, rows))


def compute_metrics(series: FlightSeries, mission: Mission | None = None,
                    bounds: Bounds | None = None,
                    threshold: float = CAPTURE_THRESHOLD) -> FlightMetrics:
    """Per-leg and whole-flight metrics of ``series`` (definitions in the module docstring).

    ``mission`` (optional) tells waypoint legs from loiters and gives waypoint totals;
    without it, a leg with an active waypoint index is a waypoint leg.
    """
    bounds = bounds or Bounds()
    if len(series) == 0:
        raise ValueError("the flight has no control updates")
    legs_seen = [int(v) for v in dict.fromkeys(series.leg.tolist()) if v >= 0]
    by_leg = events_by_leg(series.events)
    finish = next((t for t, e in series.events if e.kind is EventKind.MISSION_COMPLETED), None)
    last_leg = len(mission.legs) - 1 if mission is not None else max(legs_seen, default=0)

    def completed(i: int) -> bool:
        return (leg_completed(by_leg.get(i, []), i) or any(j > i for j in legs_seen)
                or (finish is not None and i == last_leg))

    legs = [leg_metrics(series, i, np.flatnonzero(series.leg == i), by_leg.get(i, []),
                        mission, bounds, threshold, completed(i)) for i in sorted(legs_seen)]
    return FlightMetrics(
        name=series.name, updates=len(series), duration=float(series.t[-1] - series.t[0]),
        completed=finish is not None, finish_time=finish,
        waypoints_reached=sum(leg.waypoints_reached for leg in legs),
        capture_threshold=threshold, legs=legs,
        violations=count_violations(series, bounds, slice(None)),
        smoothness=command_smoothness(series.t, series.bank, bounds.bank_max))

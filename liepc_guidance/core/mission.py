"""Mission documents: schema, parsing and validation.

A mission is an ordered list of legs, in YAML or JSON::

    name: paper_mission            # optional
    legs:
      - type: waypoints
        waypoints: [[1000, 0, 0], [1000, 1000, 1000]]   # x, y, z in m (ENU)
        acceptance_radius: 50      # m, optional (default: the guidance's SwitchParams)
        switching: variable_range  # or: acceptance
        reference: waypoint        # or: route (continuous fillet reference)
        fly_over: [1]              # fly-over waypoints: true (all), false (none, default:
                                   # fly-by) or a list of waypoint indices
        adaptive: false            # adaptive prediction interval on this leg
        h: 0.5                     # prediction interval for this leg, s (optional)
      - type: loiter
        pattern: circle            # circle | racetrack | figure8
        center: [0, 0]             # m
        radius: 1000               # m, >= R_min
        length: 0                  # racetrack straight / figure8 centre distance, m
        heading_deg: 0             # orientation of the major axis
        direction: ccw             # ccw | cw
        altitude: 1000             # m
        duration: 120              # s; or turns: 2; neither = until replaced
        entry: dubins              # dubins | paper
        phase: path                # path (default) | time (the paper's)
        adaptive: true             # omitted = the guidance's default

Every problem raises :class:`MissionError` whose message names the leg and field.
Documents are limited in size, nesting depth and waypoint count (:class:`Limits`),
because the mission topic accepts whatever any participant on the domain publishes;
their decoding is :mod:`liepc_guidance.core.mission_document`'s.
A horizontal geofence and an altitude band (:class:`Geofence`) reject missions with
any point or pattern outside.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from liepc_guidance.core.geodetic import GeodeticError, Origin, resolve
from liepc_guidance.core.mission_document import Limits, MissionError, check_shape, load_document
from liepc_guidance.core.references import SegmentPath, pattern_path
from liepc_guidance.core.switching import SwitchParams


def mission_id(document: bytes) -> str:
    """First 12 hex characters of the SHA-256 of the exact document bytes."""
    return hashlib.sha256(document).hexdigest()[:12]


@dataclass(frozen=True)
class Geofence:
    """Horizontal fence (a circle about ``home`` or a polygon) and an altitude band.

    ``radius <= 0`` and an empty ``polygon`` disable the horizontal fence.
    """

    home: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    polygon: tuple[tuple[float, float], ...] = ()
    altitude_min: float = -math.inf
    altitude_max: float = math.inf

    def horizontal_violation(self, x: float, y: float) -> str | None:
        """Why (x, y) is outside the horizontal fence, or None if inside."""
        if self.radius > 0:
            d = math.hypot(x - self.home[0], y - self.home[1])
            if d > self.radius:
                return f"({x:.1f}, {y:.1f}) is {d:.1f} m from home, fence radius {self.radius} m"
        if self.polygon and not point_in_polygon(x, y, self.polygon):
            return f"({x:.1f}, {y:.1f}) is outside the fence polygon"
        return None

    def altitude_violation(self, z: float) -> str | None:
        """Why altitude ``z`` is outside the band, or None."""
        if not self.altitude_min <= z <= self.altitude_max:
            return f"altitude {z:.1f} m outside [{self.altitude_min}, {self.altitude_max}] m"
        return None

    def violation(self, x: float, y: float, z: float) -> str | None:
        """Why the point is outside the fence or band, or None."""
        return self.horizontal_violation(x, y) or self.altitude_violation(z)


def point_in_polygon(x: float, y: float, polygon: tuple[tuple[float, float], ...]) -> bool:
    """Even-odd rule point-in-polygon test."""
    inside = False
    n = len(polygon)
    for i in range(n):
        x1, y1 = polygon[i]
        x2, y2 = polygon[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


@dataclass
class WaypointLeg:
    """Fly through ``waypoints`` (k x 3, m) in order."""

    waypoints: np.ndarray
    acceptance_radius: float = SwitchParams.acceptance_radius
    switching: str = "variable_range"
    reference: str = "waypoint"
    adaptive: bool | None = None
    h: float | None = None
    fly_over: tuple[bool, ...] = ()
    type: str = "waypoints"

    def __post_init__(self) -> None:
        """Default: every waypoint fly-by (the paper's variable-range switch)."""
        if not self.fly_over:
            self.fly_over = (False,) * len(self.waypoints)


@dataclass
class LoiterLeg:
    """Fly a loiter pattern for ``duration`` s, ``turns`` laps, or until replaced."""

    pattern: str
    center: tuple[float, float]
    radius: float
    altitude: float
    length: float = 0.0
    heading_deg: float = 0.0
    direction: str = "ccw"
    duration: float | None = None
    turns: float | None = None
    entry: str = "dubins"
    phase: str = "path"
    adaptive: bool | None = None
    h: float | None = None
    type: str = "loiter"

    def path(self, transition: float = 0.0) -> SegmentPath:
        """The pattern as a closed planar path (``transition``: curvature ramps, m)."""
        return pattern_path(self.pattern, self.center, self.radius, self.length,
                            math.radians(self.heading_deg), self.direction == "cw",
                            transition)


Leg = WaypointLeg | LoiterLeg


@dataclass
class Mission:
    """An ordered list of legs."""

    legs: list[Leg]
    name: str = ""
    source: dict = field(default_factory=dict)
    # The map frame's geodetic origin (core/geodetic.py), None for a local-only mission.
    origin: Origin | None = None

    def to_dict(self) -> dict:
        """The validated document (JSON-serialisable) this mission was parsed from."""
        return self.source


_WAYPOINT_KEYS = {"type", "waypoints", "acceptance_radius", "switching", "reference", "adaptive",
                  "h", "fly_over"}
_LOITER_KEYS = {"type", "pattern", "center", "radius", "length", "heading_deg", "direction",
                "altitude", "duration", "turns", "entry", "phase", "adaptive", "h"}
_CHOICES = {
    "switching": ("variable_range", "acceptance"),
    "reference": ("waypoint", "route"),
    "pattern": ("circle", "racetrack", "figure8"),
    "direction": ("ccw", "cw"),
    "entry": ("dubins", "paper"),
    "phase": ("time", "path"),
}


MAX_ACCEPTANCE_RADIUS = 10_000.0
"""Largest ``acceptance_radius``, m: beyond it every waypoint counts as reached at once."""
MAX_HEADING_DEG = 360.0
"""Largest ``|heading_deg|`` of a loiter pattern, deg."""
MAX_TURNS = 10_000.0
"""Most ``turns`` of a loiter."""
MAX_DURATION = 1e6
"""Longest loiter ``duration``, s (11.6 days)."""


def _number(leg: dict, key: str, where: str, *, minimum: float | None = None,
            positive: bool = False, default: float | None = None,
            maximum: float | None = None) -> float | None:
    if key not in leg or leg[key] is None:
        return default
    value = leg[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionError(f"{where}: field '{key}' must be a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the double range is "not finite" too
        value = math.inf
    if not math.isfinite(value):
        raise MissionError(f"{where}: field '{key}' must be finite, got {value}")
    if positive and value <= 0:
        raise MissionError(f"{where}: field '{key}' must be positive, got {value}")
    if minimum is not None and value < minimum:
        raise MissionError(f"{where}: field '{key}' must be >= {minimum:g}, got {value:g}")
    if maximum is not None and abs(value) > maximum:
        raise MissionError(f"{where}: field '{key}' must be at most {maximum:g} in magnitude, "
                           f"got {value:g}")
    return value


def _choice(leg: dict, key: str, where: str, default: str) -> str:
    value = leg.get(key, default)
    if value not in _CHOICES[key]:
        raise MissionError(f"{where}: field '{key}' must be one of {list(_CHOICES[key])}, "
                           f"got {value!r}")
    return value


def _flag(leg: dict, key: str, where: str) -> bool | None:
    value = leg.get(key)
    if value is not None and not isinstance(value, bool):
        raise MissionError(f"{where}: field '{key}' must be true or false, got {value!r}")
    return value


def _point(value: Any, size: int, where: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != size:
        raise MissionError(f"{where} must be a list of {size} numbers, got {value!r}")
    out = []
    for v in value:
        if (isinstance(v, bool) or not isinstance(v, (int, float)) or abs(v) >= 2**1024
                or not math.isfinite(v)):
            raise MissionError(f"{where} must hold finite numbers, got {value!r}")
        out.append(float(v))
    return tuple(out)


def _parse_waypoints(leg: dict, where: str, limits: Limits,
                     acceptance_radius: float) -> WaypointLeg:
    raw = leg.get("waypoints")
    if not isinstance(raw, list) or not raw:
        raise MissionError(f"{where}: field 'waypoints' must be a non-empty list of [x, y, z]")
    if len(raw) > limits.max_waypoints:
        raise MissionError(f"{where}: {len(raw)} waypoints, limit {limits.max_waypoints}")
    pts = np.array([_point(p, 3, f"{where}: waypoint {i}") for i, p in enumerate(raw)])
    for i in range(1, len(pts)):
        if np.allclose(pts[i], pts[i - 1]):
            raise MissionError(f"{where}: waypoints {i - 1} and {i} coincide (zero-length leg)")
    return WaypointLeg(
        waypoints=pts,
        acceptance_radius=_number(leg, "acceptance_radius", where, positive=True,
                                  default=acceptance_radius, maximum=MAX_ACCEPTANCE_RADIUS),
        switching=_choice(leg, "switching", where, "variable_range"),
        reference=_choice(leg, "reference", where, "waypoint"),
        adaptive=_flag(leg, "adaptive", where),
        h=_leg_h(leg, where),
        fly_over=_fly_over(leg, where, len(pts)),
    )


def _fly_over(leg: dict, where: str, count: int) -> tuple[bool, ...]:
    """Per-waypoint fly-over flags from ``fly_over``: a bool or a list of indices."""
    raw = leg.get("fly_over", False)
    if isinstance(raw, bool):
        return (raw,) * count
    if not isinstance(raw, list) or not all(isinstance(i, int) and not isinstance(i, bool)
                                            for i in raw):
        raise MissionError(f"{where}: field 'fly_over' must be true, false or a list of "
                           f"waypoint indices, got {raw!r}")
    bad = [i for i in raw if not 0 <= i < count]
    if bad:
        raise MissionError(f"{where}: field 'fly_over' names waypoint(s) {bad}, the leg has "
                           f"waypoints 0..{count - 1}")
    if len(set(raw)) != len(raw):
        raise MissionError(f"{where}: field 'fly_over' lists a waypoint twice: {raw}")
    return tuple(i in raw for i in range(count))


def _leg_h(leg: dict, where: str) -> float | None:
    h = _number(leg, "h", where, positive=True)
    if h is not None and h > 10.0:
        raise MissionError(f"{where}: field 'h' must be at most 10 s, got {h:g}")
    return h


@dataclass(frozen=True)
class TurnLimit:
    """The tightest ground-track radius the aircraft can fly, for the loiter check.

    ``min_turn_radius`` R_min (m) at ``airspeed`` V (m/s) in a wind of ``wind_speed``
    (m/s): downwind the ground speed is V + w, and a circle over the ground of radius R
    needs ``tan(phi) = (V + w)^2 / (g R)``, so only ``R >= R_min ((V + w) / V)^2`` is
    flyable all the way round.
    """

    min_turn_radius: float = 0.0
    airspeed: float = 0.0
    wind_speed: float = 0.0

    @property
    def ground_radius(self) -> float:
        """Smallest flyable ground-track radius, m."""
        if self.wind_speed <= 0.0 or self.airspeed <= 0.0:
            return self.min_turn_radius
        return self.min_turn_radius * ((self.airspeed + self.wind_speed) / self.airspeed) ** 2

    def check(self, radius: float, where: str) -> None:
        """MissionError naming the leg and field if ``radius`` (m) cannot be flown."""
        if radius < self.min_turn_radius:
            raise MissionError(f"{where}: field 'radius' {radius:g} m is below the minimum "
                               f"turn radius R_min = {self.min_turn_radius:.1f} m")
        if radius < self.ground_radius:
            raise MissionError(
                f"{where}: field 'radius' {radius:g} m cannot be flown in the "
                f"{self.wind_speed:.1f} m/s wind: downwind (ground speed "
                f"{self.airspeed + self.wind_speed:.1f} m/s) the bank limit holds no "
                f"ground-track radius below {self.ground_radius:.1f} m")


def check_wind(mission: Mission, turn: TurnLimit, first: int = 0) -> None:
    """MissionError naming the first loiter leg (from leg ``first`` on) ``turn`` cannot hold.

    The parse checks each radius against the wind known then (:func:`parse_mission`'s
    ``wind_speed``); this is the same check of an already parsed mission against a wind
    learned later (the node's estimate when the mission arrives, and in flight:
    :mod:`~liepc_guidance.core.wind_watch`).
    """
    for i, leg in enumerate(mission.legs[first:], start=first):
        if isinstance(leg, LoiterLeg):
            turn.check(leg.radius, f"leg {i}")


def _parse_loiter(leg: dict, where: str, turn: TurnLimit) -> LoiterLeg:
    pattern = _choice(leg, "pattern", where, "circle") if "pattern" in leg else None
    if pattern is None:
        raise MissionError(f"{where}: field 'pattern' is required")
    for key in ("center", "radius", "altitude"):
        if leg.get(key) is None:  # 'radius: null' is as missing as no radius
            raise MissionError(f"{where}: field '{key}' is required")
    radius = _number(leg, "radius", where, positive=True)
    turn.check(radius, where)
    length = _number(leg, "length", where, minimum=0.0, default=0.0)
    if pattern == "racetrack" and length <= 0:
        raise MissionError(f"{where}: field 'length' must be positive for a racetrack")
    if pattern == "figure8" and length <= 2 * radius:
        raise MissionError(f"{where}: field 'length' must exceed 2*radius for a figure8")
    duration = _number(leg, "duration", where, minimum=0.0, maximum=MAX_DURATION)
    turns = _number(leg, "turns", where, minimum=0.0, maximum=MAX_TURNS)
    if duration is not None and turns is not None:
        raise MissionError(f"{where}: give 'duration' or 'turns', not both")
    if duration == 0.0 or turns == 0.0:
        raise MissionError(f"{where}: a loiter of zero duration or turns is a zero-length leg")
    return LoiterLeg(
        pattern=pattern,
        center=_point(leg["center"], 2, f"{where}: field 'center'"),
        radius=radius,
        altitude=_number(leg, "altitude", where),
        length=length,
        heading_deg=_number(leg, "heading_deg", where, default=0.0, maximum=MAX_HEADING_DEG),
        direction=_choice(leg, "direction", where, "ccw"),
        duration=duration,
        turns=turns,
        entry=_choice(leg, "entry", where, "dubins"),
        phase=_choice(leg, "phase", where, "path"),
        adaptive=_flag(leg, "adaptive", where),
        h=_leg_h(leg, where),
    )


def _check_extent(leg: Leg, where: str, limits: Limits) -> None:
    if isinstance(leg, WaypointLeg):
        values = {"waypoints": float(np.max(np.abs(leg.waypoints)))}
    else:
        values = {"center": max(abs(leg.center[0]), abs(leg.center[1])),
                  "altitude": abs(leg.altitude), "radius": leg.radius, "length": leg.length}
    for key, value in values.items():
        if value > limits.max_extent:
            raise MissionError(f"{where}: field '{key}' {value:g} m is beyond the "
                               f"{limits.max_extent:g} m limit")


def _check_fence(leg: Leg, where: str, fence: Geofence) -> None:
    if isinstance(leg, WaypointLeg):
        for i, p in enumerate(leg.waypoints):
            why = fence.violation(*p)
            if why:
                raise MissionError(f"{where}: waypoint {i} outside the geofence: {why}")
        return
    why = fence.altitude_violation(leg.altitude)
    if why:
        raise MissionError(f"{where}: loiter outside the altitude band: {why}")
    path = leg.path()
    for k in range(360):
        p = path.pose(path.length * k / 360)
        why = fence.horizontal_violation(p.x, p.y)
        if why:
            raise MissionError(f"{where}: loiter pattern leaves the geofence: {why}")


def _document(doc: str | bytes | dict, limits: Limits) -> dict:
    """The decoded, shape-checked top-level mapping of a mission document."""
    if isinstance(doc, str | bytes):
        return load_document(doc, limits)
    if isinstance(doc, dict):
        check_shape(doc, limits)
        return doc
    raise MissionError(f"document must be a mapping with 'legs', got {type(doc).__name__}")


def _raw_legs(doc: dict, limits: Limits) -> list:
    """The document's leg list, with the mission-level fields and counts checked."""
    unknown = set(doc) - {"name", "legs", "description"}
    if unknown:
        raise MissionError(f"mission: unknown field(s) {sorted(map(str, unknown))}")
    if not isinstance(doc.get("name", ""), str):
        raise MissionError(f"mission: field 'name' must be a string, got {doc['name']!r}")
    legs_raw = doc.get("legs")
    if not isinstance(legs_raw, list) or not legs_raw:
        raise MissionError("mission: field 'legs' must be a non-empty list")
    if len(legs_raw) > limits.max_legs:
        raise MissionError(f"mission: {len(legs_raw)} legs, limit {limits.max_legs}")
    total_wp = sum(len(leg.get("waypoints") or []) for leg in legs_raw
                   if isinstance(leg, dict) and isinstance(leg.get("waypoints"), list))
    if total_wp > limits.max_waypoints:
        raise MissionError(f"mission: {total_wp} waypoints in all, limit {limits.max_waypoints}")
    return legs_raw


_LEG_KINDS = {"waypoints": _WAYPOINT_KEYS, "loiter": _LOITER_KEYS}


def _parse_leg(raw: object, where: str, turn: TurnLimit, limits: Limits,
               fence: Geofence | None, acceptance_radius: float) -> Leg:
    """One leg, validated (fields, extent, geofence)."""
    if not isinstance(raw, dict):
        raise MissionError(f"{where}: must be a mapping, got {type(raw).__name__}")
    kind = raw.get("type")
    if not isinstance(kind, str) or kind not in _LEG_KINDS:  # a list is not hashable
        raise MissionError(f"{where}: field 'type' must be 'waypoints' or 'loiter', "
                           f"got {kind!r}")
    unknown = set(raw) - _LEG_KINDS[kind]
    if unknown:
        raise MissionError(f"{where}: unknown field(s) {sorted(map(str, unknown))}")
    leg = (_parse_waypoints(raw, where, limits, acceptance_radius) if kind == "waypoints"
           else _parse_loiter(raw, where, turn))
    _check_extent(leg, where, limits)
    if fence is not None:
        _check_fence(leg, where, fence)
    return leg


def parse_mission(doc: str | bytes | dict, min_turn_radius: float = 0.0,
                  limits: Limits = Limits(), fence: Geofence | None = None,
                  origin: Origin | None = None,
                  acceptance_radius: float = SwitchParams.acceptance_radius,
                  airspeed: float = 0.0, wind_speed: float = 0.0) -> Mission:
    """Parse and validate a mission document (text or already-decoded dict).

    ``min_turn_radius`` is R_min of the aircraft (loiter radii below it are rejected);
    with the ``airspeed`` (m/s) and a known ``wind_speed`` (m/s) also the radii below the
    ground-track radius the bank limit can hold downwind (:class:`TurnLimit`).
    ``origin`` is the map frame's geodetic origin, if it has one (see
    :func:`liepc_guidance.core.geodetic.resolve`: lat/lon points and a document origin).
    ``acceptance_radius`` (m) is given to waypoint legs that do not set their own: the
    guidance's ``SwitchParams.acceptance_radius`` (the node's ``acceptance_radius``).
    Raises :class:`MissionError` on any problem; never another exception type.
    """
    original = _document(doc, limits)
    try:
        doc, frame_origin = resolve(original, origin)
    except GeodeticError as exc:
        raise MissionError(str(exc)) from None
    turn = TurnLimit(min_turn_radius, airspeed, wind_speed)
    legs = [_parse_leg(raw, f"leg {i}", turn, limits, fence, acceptance_radius)
            for i, raw in enumerate(_raw_legs(doc, limits))]
    try:
        source = json.loads(json.dumps(original))
    except (TypeError, ValueError) as exc:
        raise MissionError(f"mission: document is not JSON-representable: {exc}") from None
    return Mission(legs=legs, name=doc.get("name", ""), source=source, origin=frame_origin)


def load_mission_file(path: str, min_turn_radius: float = 0.0, **kwargs: Any) -> Mission:
    """Read and parse a mission file (YAML or JSON)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise MissionError(f"cannot read mission file {path!r}: {exc.strerror}") from None
    return parse_mission(data, min_turn_radius, **kwargs)

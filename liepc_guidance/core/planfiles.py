"""Ground-station mission files: QGroundControl ``.plan`` and ``QGC WPL 110`` (Mission Planner).

:func:`import_plan` reads either format into a mission document of this package (origin +
lat/lon legs, :mod:`liepc_guidance.core.geodetic`) and says what it could not fly;
:func:`export_plan` writes a parsed mission as a QGC ``.plan``.

Mapping of MAVLink mission items (MAV_CMD, common.xml):

====================  =========================================================================
NAV_WAYPOINT (16)     waypoint; param2 acceptance radius (0 = the node's default), param3 pass
                      radius (> 0: pass by = variable-range switching; 0: fly through = the
                      acceptance switching), param1 hold time ignored (a wing cannot hold)
NAV_LOITER_UNLIM (17) circle until replaced; param3 radius, > 0 clockwise, < 0 counter-cw
NAV_LOITER_TURNS (18) circle for param1 turns; param3 signed radius
NAV_LOITER_TIME (19)  circle for param1 s; param3 signed radius
NAV_LOITER_TO_ALT(31) circle at the item's altitude for as many turns as the climb at
                      gamma_max needs (at least one); param2 signed radius
DO_CHANGE_SPEED (178) accepted when it asks for the airframe's speed (the guidance flies one
                      airspeed V); any other speed is listed as not flown
DO_JUMP (177)         unrolled: jump to the item param1 (its sequence number / doJumpId)
                      param2 more times; a repeat of -1 (forever) is rejected
anything else         (takeoff, land, RTL, VTOL, camera, servo, ROI, delay, ...) not flown:
                      listed in ``skipped`` (``strict`` makes it an error)
====================  =========================================================================

Altitude frames: MAV_FRAME_GLOBAL (0, AMSL) and GLOBAL_RELATIVE_ALT (3, above home) and
their _INT twins (5, 6); terrain frames (10, 11) cannot be flown without a terrain model and
are not flown. The origin is the home position (``plannedHomePosition``, or WPL item 0)
unless one is given. Altitudes become heights above the origin's datum (AMSL).

A plan the airframe cannot fly is rejected with the reason (:class:`PlanError`): a turn whose
fillet at the minimum turn radius does not fit its legs (a multicopter survey's 25 m lane
spacing for a wing with R_min = 400 m), a loiter tighter than R_min, a jump forever.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from liepc_guidance.core.geodetic import GeodeticError, Origin
from liepc_guidance.core.mission import LoiterLeg, Mission, WaypointLeg
from liepc_guidance.core.models import ModelParams

NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME = 16, 17, 18, 19
NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TO_ALT = 20, 21, 22, 31
DO_JUMP, DO_CHANGE_SPEED = 177, 178
COMMAND_NAMES = {
    16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS", 19: "NAV_LOITER_TIME",
    20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND", 22: "NAV_TAKEOFF", 31: "NAV_LOITER_TO_ALT",
    82: "NAV_SPLINE_WAYPOINT", 84: "NAV_VTOL_TAKEOFF", 85: "NAV_VTOL_LAND", 93: "NAV_DELAY",
    112: "CONDITION_DELAY", 177: "DO_JUMP", 178: "DO_CHANGE_SPEED", 183: "DO_SET_SERVO",
    189: "DO_LAND_START", 195: "DO_SET_ROI_LOCATION", 197: "DO_SET_ROI_NONE",
    201: "DO_SET_ROI", 203: "DO_DIGICAM_CONTROL", 205: "DO_MOUNT_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST", 530: "SET_CAMERA_MODE", 2000: "IMAGE_START_CAPTURE",
    2001: "IMAGE_STOP_CAPTURE", 2500: "VIDEO_START_CAPTURE", 2501: "VIDEO_STOP_CAPTURE",
    3000: "DO_VTOL_TRANSITION",
}
FRAME_GLOBAL, FRAME_MISSION, FRAME_RELATIVE = 0, 2, 3
_AMSL_FRAMES = {0, 5}
_RELATIVE_FRAMES = {3, 6}
_TERRAIN_FRAMES = {10, 11}
MAX_UNROLLED_ITEMS = 5000
"""DO_JUMP unrolling stops here: a longer mission is rejected (nested jumps multiply)."""


class PlanError(ValueError):
    """The file cannot be read, or the plan cannot be flown; the message says why."""


@dataclass(frozen=True)
class PlanItem:
    """One MAVLink mission item as stored in a file (MISSION_ITEM_INT fields)."""

    seq: int
    frame: int
    command: int
    params: tuple[float, float, float, float]
    lat: float
    lon: float
    alt: float

    @property
    def name(self) -> str:
        """MAV_CMD name, or the number."""
        return COMMAND_NAMES.get(self.command, f"MAV_CMD {self.command}")

    def describe(self) -> str:
        """'item 3 (NAV_TAKEOFF)'."""
        return f"item {self.seq} ({self.name})"


@dataclass
class PlanFile:
    """The items of a file and its home position (lat, lon, alt AMSL) if it has one."""

    items: list[PlanItem]
    home: tuple[float, float, float] | None
    source_format: str


@dataclass
class ImportResult:
    """What :func:`import_plan` made of a file."""

    document: dict
    origin: Origin
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


# -- reading -------------------------------------------------------------------------------------
def _float(value: Any, where: str) -> float:
    if value is None:
        return math.nan  # QGC writes null for "unset" params (e.g. yaw)
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise PlanError(f"{where}: {value!r} is not a number")
    try:
        return float(value)
    except ValueError:
        raise PlanError(f"{where}: {value!r} is not a number") from None


def _qgc_simple(raw: dict, seq: int, where: str) -> PlanItem:
    params = raw.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise PlanError(f"{where}: 'params' must be a list of 7 values")
    p = [_float(v, f"{where}: params[{i}]") for i, v in enumerate(params)]
    command, frame = raw.get("command"), raw.get("frame")
    if not isinstance(command, int) or not isinstance(frame, int):
        raise PlanError(f"{where}: 'command' and 'frame' must be integers")
    return PlanItem(seq=seq, frame=frame, command=command, params=(p[0], p[1], p[2], p[3]),
                    lat=p[4], lon=p[5], alt=p[6])


def _qgc_items(raw: Any, where: str, items: list[PlanItem]) -> None:
    """Append the simple items of one plan item (a complex item's generated ones)."""
    if not isinstance(raw, dict):
        raise PlanError(f"{where}: not an object")
    if raw.get("type") == "SimpleItem":
        seq = raw.get("doJumpId")
        items.append(_qgc_simple(raw, seq if isinstance(seq, int) else len(items) + 1, where))
    elif raw.get("type") == "ComplexItem":
        inner = (raw.get("TransectStyleComplexItem") or {}).get("Items")
        if not isinstance(inner, list):
            raise PlanError(f"{where}: complex item '{raw.get('complexItemType')}' without "
                            "generated items (open and save it in QGC first)")
        for k, sub in enumerate(inner):
            _qgc_items(sub, f"{where} ({raw.get('complexItemType')}) item {k}", items)
    else:
        raise PlanError(f"{where}: unknown item type {raw.get('type')!r}")


def read_qgc_plan(text: str) -> PlanFile:
    """Items and home of a QGroundControl ``.plan`` (JSON, mission version 2).

    Complex items (survey, corridor scan, structure scan) contribute the simple items QGC
    generated for them (``TransectStyleComplexItem.Items``), which is what QGC uploads.
    """
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise PlanError(f"not a QGC plan (invalid JSON: {exc})") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise PlanError("not a QGC plan: 'fileType' is not 'Plan'")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise PlanError("QGC plan: 'mission.items' missing")
    home = mission.get("plannedHomePosition")
    home_t = None
    if isinstance(home, list) and len(home) == 3:
        home_t = tuple(_float(v, "plannedHomePosition") for v in home)
    items: list[PlanItem] = []
    for i, raw in enumerate(mission["items"]):
        _qgc_items(raw, f"mission item {i}", items)
    return PlanFile(items=items, home=home_t, source_format="QGC plan")


def read_wpl(text: str) -> PlanFile:
    """Items and home of a ``QGC WPL 110`` file (Mission Planner, QGC export, MAVProxy).

    Line 1 is the header; each further line: seq, current, frame, command, param1..4,
    lat, lon, alt, autocontinue (tab separated). Item 0 is home (ArduPilot convention).
    """
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].strip().startswith("QGC WPL 110"):
        raise PlanError("not a waypoint file: the first line is not 'QGC WPL 110'")
    items: list[PlanItem] = []
    home = None
    for n, line in enumerate(lines[1:], start=2):
        fields = line.split("\t") if "\t" in line else line.split()
        if len(fields) != 12:
            raise PlanError(f"line {n}: {len(fields)} fields, a WPL 110 line has 12")
        where = f"line {n}"
        try:
            seq, frame, command = int(fields[0]), int(fields[2]), int(fields[3])
        except ValueError:
            raise PlanError(f"{where}: seq, frame and command must be integers") from None
        p = [_float(v, f"{where}: field {i + 5}") for i, v in enumerate(fields[4:11])]
        item = PlanItem(seq=seq, frame=frame, command=command, params=(p[0], p[1], p[2], p[3]),
                        lat=p[4], lon=p[5], alt=p[6])
        if seq == 0:
            home = (item.lat, item.lon, item.alt)
        else:
            items.append(item)
    return PlanFile(items=items, home=home, source_format="QGC WPL 110")


def read_plan_file(text: str) -> PlanFile:
    """Either format, told apart by its first characters."""
    stripped = text.lstrip()
    if stripped.startswith("QGC WPL"):
        return read_wpl(text)
    if stripped.startswith("{"):
        return read_qgc_plan(text)
    raise PlanError("neither a QGC plan (JSON) nor a 'QGC WPL 110' waypoint file")


def is_plan_file(text: str) -> bool:
    """True for text that :func:`read_plan_file` should read (not a mission document)."""
    stripped = text.lstrip()
    if stripped.startswith("QGC WPL"):
        return True
    if not stripped.startswith("{"):
        return False
    try:
        doc = json.loads(text)
    except ValueError:
        return False
    return isinstance(doc, dict) and doc.get("fileType") == "Plan"


# -- unrolling and mapping ----------------------------------------------------------------------
def unroll(items: list[PlanItem]) -> list[PlanItem]:
    """The items in the order they are flown, DO_JUMPs expanded with their repeat counts."""
    index = {item.seq: i for i, item in enumerate(items)}
    remaining: dict[int, int] = {}
    out: list[PlanItem] = []
    i = 0
    while i < len(items):
        item = items[i]
        if item.command != DO_JUMP:
            out.append(item)
            i += 1
        else:
            target, repeat = int(item.params[0]), int(item.params[1])
            if repeat < 0:
                raise PlanError(f"{item.describe()}: repeat {repeat} (forever) cannot be "
                                "flown to completion; give a finite repeat count")
            if target not in index:
                raise PlanError(f"{item.describe()}: jump target {target} is not an item "
                                "of the plan")
            left = remaining.setdefault(i, repeat)
            if left > 0:
                remaining[i] = left - 1
                i = index[target]
            else:
                remaining.pop(i)  # an outer jump may run this one again, afresh
                i += 1
        if len(out) > MAX_UNROLLED_ITEMS:
            raise PlanError(f"DO_JUMP unrolling gives more than {MAX_UNROLLED_ITEMS} items")
    return out


@dataclass
class _Builder:
    origin: Origin
    home_alt: float
    params: ModelParams
    legs: list[dict] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    last_alt: float | None = None

    def altitude(self, item: PlanItem) -> float | None:
        """AMSL altitude of a NAV item, or None (frame not flyable)."""
        if item.frame in _AMSL_FRAMES:
            return item.alt
        if item.frame in _RELATIVE_FRAMES:
            return self.home_alt + item.alt
        return None

    def position(self, item: PlanItem) -> list[float] | None:
        alt = self.altitude(item)
        if alt is None:
            why = ("terrain-relative altitude needs a terrain model"
                   if item.frame in _TERRAIN_FRAMES else f"frame {item.frame} not supported")
            self.skipped.append(f"{item.describe()}: {why}")
            return None
        if not (math.isfinite(item.lat) and math.isfinite(item.lon)):
            raise PlanError(f"{item.describe()}: latitude/longitude missing")
        return [item.lat, item.lon, alt]

    def waypoint(self, item: PlanItem) -> None:
        point = self.position(item)
        if point is None:
            return
        acceptance = item.params[1] if math.isfinite(item.params[1]) else 0.0
        pass_by = math.isfinite(item.params[2]) and item.params[2] > 0
        leg = {"type": "waypoints", "waypoints_lla": [point],
               "switching": "variable_range" if pass_by else "acceptance"}
        if acceptance > 0:
            leg["acceptance_radius"] = acceptance
        if item.params[0] > 0:
            self.notes.append(f"{item.describe()}: hold time {item.params[0]:g} s ignored "
                              "(a fixed wing passes the waypoint)")
        prev = self.legs[-1] if self.legs else None
        if (prev is not None and prev["type"] == "waypoints"
                and prev.get("switching") == leg["switching"]
                and prev.get("acceptance_radius") == leg.get("acceptance_radius")):
            prev["waypoints_lla"].append(point)
        else:
            self.legs.append(leg)
        self.last_alt = point[2]

    def loiter(self, item: PlanItem) -> None:
        point = self.position(item)
        if point is None:
            return
        radius_param = item.params[1] if item.command == NAV_LOITER_TO_ALT else item.params[2]
        radius = abs(radius_param) if math.isfinite(radius_param) else 0.0
        if radius == 0.0:
            radius = 2.0 * self.params.min_turn_radius
            self.notes.append(f"{item.describe()}: no radius given: {radius:.0f} m (2 R_min)")
        leg = {"type": "loiter", "pattern": "circle", "center_lla": point, "radius": radius,
               "direction": "cw" if radius_param > 0 else "ccw"}
        if item.command == NAV_LOITER_TURNS:
            if not item.params[0] > 0:
                raise PlanError(f"{item.describe()}: param1 turns must be positive")
            leg["turns"] = item.params[0]
        elif item.command == NAV_LOITER_TIME:
            if not item.params[0] > 0:
                raise PlanError(f"{item.describe()}: param1 time must be positive")
            leg["duration"] = item.params[0]
        elif item.command == NAV_LOITER_TO_ALT:
            climb = abs(point[2] - (self.last_alt if self.last_alt is not None
                                    else self.home_alt))
            per_turn = 2 * math.pi * radius * math.tan(self.params.gamma_max)
            leg["turns"] = float(max(1, math.ceil(climb / per_turn)))
        self.legs.append(leg)
        self.last_alt = point[2]

    def speed(self, item: PlanItem) -> None:
        wanted = item.params[1]
        if not math.isfinite(wanted) or wanted <= 0 or math.isclose(
                wanted, self.params.speed, rel_tol=0.02):
            return  # -1/0 = no change; the airframe's own speed = nothing to do
        self.skipped.append(f"{item.describe()}: {wanted:g} m/s, but the guidance flies one "
                            f"airspeed V = {self.params.speed:g} m/s (parameter speed)")


def _check_flyable(legs: list[dict], origin: Origin, params: ModelParams) -> None:
    """Reject turns whose fillet at R_min does not fit the legs on either side."""
    points: list[tuple[tuple[float, float], str]] = []
    for i, leg in enumerate(legs):
        if leg["type"] != "waypoints":
            points.clear()
            continue
        for k, p in enumerate(leg["waypoints_lla"]):
            e, n, _ = origin.to_enu(*p)
            points.append(((e, n), f"leg {i} waypoint {k}"))
    r_min = params.min_turn_radius
    for (a, _), (b, name), (c, _) in zip(points, points[1:], points[2:], strict=False):
        ab, bc = math.dist(a, b), math.dist(b, c)
        if ab < 1e-6 or bc < 1e-6:
            continue
        h1 = math.atan2(b[1] - a[1], b[0] - a[0])
        h2 = math.atan2(c[1] - b[1], c[0] - b[0])
        turn = abs(math.remainder(h2 - h1, 2 * math.pi))
        # a reversal needs a full turn's width; a turn of angle t a fillet of R tan(t/2)
        need = 2 * r_min if turn >= math.radians(179.0) else r_min * math.tan(turn / 2)
        if need > min(ab, bc):
            raise PlanError(
                f"the airframe cannot fly this plan: the {math.degrees(turn):.0f} deg turn at "
                f"{name} needs {need:.0f} m of leg on each side at R_min = {r_min:.0f} m "
                f"(V = {params.speed:g} m/s, bank <= {math.degrees(params.bank_max):.0f} deg), "
                f"the legs are {ab:.0f} m and {bc:.0f} m (a survey for a multicopter?)")


def _check_legs(b: _Builder, params: ModelParams, source_format: str, strict: bool) -> None:
    """Reject what cannot be flown to the end: strict skips, nothing flyable, tight loiters."""
    if strict and b.skipped:
        raise PlanError("--strict: items not flown: " + "; ".join(b.skipped))
    if not b.legs:
        raise PlanError(f"{source_format}: no item a guidance node flies (waypoints, "
                        "loiters); not flown: " + ("; ".join(b.skipped) or "nothing"))
    unlimited = [i for i, leg in enumerate(b.legs[:-1])
                 if leg["type"] == "loiter" and "turns" not in leg and "duration" not in leg]
    if unlimited:
        raise PlanError(f"leg {unlimited[0]}: NAV_LOITER_UNLIM before the end of the plan: the "
                        "items after it are never reached")
    for i, leg in enumerate(b.legs):
        if leg["type"] == "loiter" and leg["radius"] < params.min_turn_radius:
            raise PlanError(f"the airframe cannot fly this plan: leg {i} loiters at radius "
                            f"{leg['radius']:g} m, below R_min = {params.min_turn_radius:.0f} m")


_LOITERS = (NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LOITER_TO_ALT)


def import_plan(text: str, params: ModelParams, origin: Origin | None = None,
                strict: bool = False, name: str = "") -> ImportResult:
    """Mission document (origin + lat/lon legs) from a ``.plan`` or WPL file's text.

    Raises :class:`PlanError` for an unreadable file, a plan the airframe cannot fly, or
    (``strict``) any item that is not flown.
    """
    plan = read_plan_file(text)
    if plan.home is None and origin is None:
        raise PlanError(f"{plan.source_format}: no home position: give --origin LAT LON ALT")
    home_alt = plan.home[2] if plan.home is not None else origin.alt
    try:
        frame = origin or Origin(*plan.home)
    except GeodeticError as exc:
        raise PlanError(f"home position: {exc}") from None
    b = _Builder(origin=frame, home_alt=home_alt, params=params)
    for item in unroll(plan.items):
        if item.command == NAV_WAYPOINT:
            b.waypoint(item)
        elif item.command in _LOITERS:
            b.loiter(item)
        elif item.command == DO_CHANGE_SPEED:
            b.speed(item)
        else:
            b.skipped.append(f"{item.describe()}: not flown by a guidance node")
    _check_legs(b, params, plan.source_format, strict)
    _check_flyable(b.legs, frame, params)
    doc = {"name": name or plan.source_format, "origin": frame.as_dict(), "legs": b.legs}
    return ImportResult(document=doc, origin=frame, skipped=b.skipped, notes=b.notes)


# -- export ---------------------------------------------------------------------------------------
def _simple(command: int, frame: int, params: list, jump_id: int) -> dict:
    return {"type": "SimpleItem", "autoContinue": True, "command": command, "doJumpId": jump_id,
            "frame": frame, "params": params}


def export_plan(mission: Mission, origin: Origin, speed: float) -> dict:
    """A QGC ``.plan`` (as a dict) of ``mission``, its ENU legs about ``origin``.

    Waypoints and circle loiters become NAV_WAYPOINT and NAV_LOITER_TURNS / TIME / UNLIM
    items at altitudes relative to home (= the origin). Racetrack and figure-8 loiters have
    no MAVLink item: :class:`PlanError`. ``speed`` (m/s) is written as the cruise speed.
    """
    items: list[dict] = []
    for i, leg in enumerate(mission.legs):
        if isinstance(leg, WaypointLeg):
            pass_radius = leg.acceptance_radius if leg.switching == "variable_range" else 0.0
            for p in leg.waypoints:
                lat, lon, alt = origin.to_geodetic(*(float(v) for v in p))
                items.append(_simple(NAV_WAYPOINT, FRAME_RELATIVE,
                                     [0.0, leg.acceptance_radius, pass_radius, None, lat, lon,
                                      alt - origin.alt], len(items) + 1))
        elif isinstance(leg, LoiterLeg):
            if leg.pattern != "circle":
                raise PlanError(f"leg {i}: a {leg.pattern} loiter has no MAVLink mission item")
            lat, lon, alt = origin.to_geodetic(leg.center[0], leg.center[1], leg.altitude)
            radius = leg.radius if leg.direction == "cw" else -leg.radius
            if leg.turns is not None:
                command, p1 = NAV_LOITER_TURNS, leg.turns
            elif leg.duration is not None:
                command, p1 = NAV_LOITER_TIME, leg.duration
            else:
                command, p1 = NAV_LOITER_UNLIM, 0.0
            items.append(_simple(command, FRAME_RELATIVE, [p1, 0.0, radius, None, lat, lon,
                                                           alt - origin.alt], len(items) + 1))
    return {
        "fileType": "Plan", "groundStation": "liepc_guidance", "version": 1,
        "mission": {"version": 2, "firmwareType": 0, "vehicleType": 1,
                    "cruiseSpeed": speed, "hoverSpeed": 5.0, "items": items,
                    "plannedHomePosition": [origin.lat, origin.lon, origin.alt]},
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }

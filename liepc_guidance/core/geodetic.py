"""Geodetic missions: an origin on the WGS-84 ellipsoid and lat/lon/alt points.

The guidance works in ENU metres (REP-103 ``map``) about a mission origin. A mission
document may give that origin and any waypoint or loiter centre in geodetic coordinates::

    origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}   # deg, deg, m (WGS-84 ellipsoid)
    legs:
      - type: waypoints
        waypoints_lla: [[47.4020, 8.5456, 588.0]]         # lat deg, lon deg, alt m
      - type: loiter
        pattern: circle
        center_lla: [47.3977, 8.5500, 588.0]              # the altitude is the loiter's
        radius: 300

Altitudes are heights above the same datum as the origin's (the ellipsoid for a
GLOBAL_POSITION_INT-style ``alt``; AMSL works too when origin and points are both AMSL,
to within the geoid's slope over the mission, millimetres over kilometres). The conversion
is pymap3d's exact geodetic <-> ENU (ECEF based), so a round trip is exact to far below a
millimetre.

:func:`resolve` turns such a document into the plain ENU one the parser reads, and, when
the node's map frame has an origin of its own, re-expresses ENU legs given about another
origin in that frame (positions only: a racetrack's heading keeps its value, the meridian
convergence between two origins 10 km apart is 0.005 deg).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import pymap3d


class GeodeticError(ValueError):
    """A geodetic field is missing or malformed; the message names it."""


@dataclass(frozen=True)
class Origin:
    """The map frame's origin: latitude and longitude in degrees, altitude in m."""

    lat: float
    lon: float
    alt: float

    def __post_init__(self) -> None:
        for name in ("lat", "lon", "alt"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise GeodeticError(f"origin: field '{name}' must be a finite number, "
                                    f"got {value!r}")
        if not -90.0 <= self.lat <= 90.0:
            raise GeodeticError(f"origin: latitude {self.lat} outside [-90, 90] deg")
        if not -180.0 <= self.lon <= 360.0:
            raise GeodeticError(f"origin: longitude {self.lon} outside [-180, 360] deg")

    def as_dict(self) -> dict[str, float]:
        """The document form ``{lat, lon, alt}``."""
        return {"lat": float(self.lat), "lon": float(self.lon), "alt": float(self.alt)}

    def to_enu(self, lat: float, lon: float, alt: float) -> tuple[float, float, float]:
        """ENU metres (east, north, up) of a geodetic point about this origin."""
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, self.lat, self.lon, self.alt)
        return float(e), float(n), float(u)

    def to_geodetic(self, e: float, n: float, u: float) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m) of an ENU point about this origin."""
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, self.lat, self.lon, self.alt)
        return float(lat), float(lon), float(alt)

    def close_to(self, other: Origin) -> bool:
        """Same origin to within 1 mm (a re-expression would change nothing)."""
        e, n, u = self.to_enu(other.lat, other.lon, other.alt)
        return math.sqrt(e * e + n * n + u * u) < 1e-3


def parse_origin(raw: Any, where: str = "origin") -> Origin:
    """An Origin from ``{lat, lon, alt}`` or ``[lat, lon, alt]``."""
    if isinstance(raw, dict):
        unknown = set(raw) - {"lat", "lon", "alt"}
        if unknown:
            raise GeodeticError(f"{where}: unknown field(s) {sorted(map(str, unknown))}")
        missing = [k for k in ("lat", "lon", "alt") if raw.get(k) is None]
        if missing:
            raise GeodeticError(f"{where}: field(s) {missing} required (lat, lon deg; alt m)")
        values = (raw["lat"], raw["lon"], raw["alt"])
    elif isinstance(raw, (list, tuple)) and len(raw) == 3:
        values = tuple(raw)
    else:
        raise GeodeticError(f"{where} must be {{lat, lon, alt}} or [lat, lon, alt], got {raw!r}")
    try:
        return Origin(*values)
    except GeodeticError as exc:
        raise GeodeticError(str(exc).replace("origin", where, 1)) from None


def _lla(value: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value):
        raise GeodeticError(f"{where} must be [lat deg, lon deg, alt m] (finite), got {value!r}")
    lat, lon, alt = (float(v) for v in value)
    if not -90.0 <= lat <= 90.0 or not -180.0 <= lon <= 360.0:
        raise GeodeticError(f"{where}: latitude/longitude {lat}, {lon} out of range")
    return lat, lon, alt


def _uses_geodetic(legs: list) -> bool:
    return any(isinstance(leg, dict) and ("waypoints_lla" in leg or "center_lla" in leg)
               for leg in legs)


def _numbers(value: Any, size: int) -> bool:
    return (isinstance(value, (list, tuple)) and len(value) == size
            and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                    and math.isfinite(v) for v in value))


def _reexpress(leg: dict, source: Origin, target: Origin) -> None:
    """ENU fields of ``leg`` about ``source`` -> about ``target`` (in place).

    Malformed fields are left as they are: the parser names them.
    """
    points = leg.get("waypoints")
    if isinstance(points, list) and all(_numbers(p, 3) for p in points):
        leg["waypoints"] = [list(target.to_enu(*source.to_geodetic(*p))) for p in points]
    center, altitude = leg.get("center"), leg.get("altitude")
    if _numbers(center, 2) and _numbers([altitude], 1):
        e, n, u = target.to_enu(*source.to_geodetic(center[0], center[1], altitude))
        leg["center"], leg["altitude"] = [e, n], u


def _geodetic_fields(leg: dict, where: str, frame: Origin) -> None:
    """Replace ``waypoints_lla`` / ``center_lla`` of ``leg`` by ENU fields about ``frame``."""
    if "waypoints_lla" in leg:
        if "waypoints" in leg:
            raise GeodeticError(f"{where}: give 'waypoints' or 'waypoints_lla', not both")
        raw = leg.pop("waypoints_lla")
        if not isinstance(raw, list) or not raw:
            raise GeodeticError(f"{where}: field 'waypoints_lla' must be a non-empty list "
                                "of [lat, lon, alt]")
        leg["waypoints"] = [list(frame.to_enu(*_lla(p, f"{where}: waypoint {k}")))
                            for k, p in enumerate(raw)]
    if "center_lla" in leg:
        if "center" in leg or "altitude" in leg:
            raise GeodeticError(f"{where}: 'center_lla' gives the centre and the altitude: "
                                "drop 'center' and 'altitude'")
        e, n, u = frame.to_enu(*_lla(leg.pop("center_lla"), f"{where}: field 'center_lla'"))
        leg["center"], leg["altitude"] = [e, n], u


def resolve(doc: dict, frame_origin: Origin | None = None) -> tuple[dict, Origin | None]:
    """The ENU-only document for the parser, and the origin of its map frame.

    ``frame_origin`` is the node's map origin (its ``origin`` parameter), if any: a document
    origin that differs is honoured by re-expressing the legs about ``frame_origin``.
    Without one, the document's own origin defines the frame. A document with lat/lon
    points but no origin anywhere is an error. ``doc`` is not modified.
    """
    legs = doc.get("legs")
    has_origin = doc.get("origin") is not None
    if not has_origin and (not isinstance(legs, list) or not _uses_geodetic(legs)):
        return doc, frame_origin
    out = copy.deepcopy(doc)
    source = parse_origin(out.pop("origin")) if has_origin else frame_origin
    if source is None:
        raise GeodeticError("mission gives lat/lon points (waypoints_lla / center_lla) but no "
                            "origin: add 'origin: {lat, lon, alt}' or set the node's origin "
                            "parameter")
    target = frame_origin or source
    moved = not target.close_to(source)
    for i, leg in enumerate(out["legs"] if isinstance(legs, list) else []):
        if isinstance(leg, dict):
            if moved:
                _reexpress(leg, source, target)
            _geodetic_fields(leg, f"leg {i}", target)
    return out, target

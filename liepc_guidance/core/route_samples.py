"""Samples of a built route: positions at arc lengths, and the closest-approach margin.

Used by the route check (:mod:`liepc_guidance.core.route_check`) on the geometry that
:func:`liepc_guidance.core.route_geometry.build_route` builds (which imports both, so
the geometry is described here by the attributes they read).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from liepc_guidance.core.switching import SwitchParams, switch_distances


class Geometry(Protocol):
    """What the check reads of a ``route_geometry.RouteGeometry`` (or a :class:`Trial`).

    Its ``path`` (a ``SegmentPath``) is read only while ``table`` is None.
    """

    profile: object   # AltitudeProfile: altitude(s) -> z
    waypoint_s: np.ndarray
    approach: np.ndarray
    table: tuple | None


def _columns(starts: list[float], cols: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    return (np.array(starts), *cols, np.cos(cols[2]), np.sin(cols[2]))


def segment_table(geometry: Geometry) -> tuple[np.ndarray, ...]:
    """(starts, x0, y0, psi0, length, kappa, cos psi0, sin psi0) of the route's segments.

    Arrays, built once: building them from the segment objects on every sampling call
    made the route check quadratic in the number of waypoints (12.8 s for 1000).
    """
    if geometry.table is None:
        segs = geometry.path.segments
        starts = [0.0]
        for seg in segs:
            starts.append(starts[-1] + seg.length)
        geometry.table = _columns(starts, tuple(np.array([getattr(seg, k) for seg in segs])
                                                for k in ("x0", "y0", "psi0", "length",
                                                          "kappa")))
    return geometry.table


def table_of_moves(x: float, y: float, psi: float, moves: list[tuple]) -> tuple[np.ndarray, ...]:
    """:func:`segment_table` of ``SegmentPath(x, y, psi, moves)``, without building it.

    The same float operations as ``SegmentPath`` and ``Segment.pose`` (bit for bit; a test
    holds them equal), without a ``Segment`` and a ``Pose`` per move: the route builder
    checks two or three trial routes per build and keeps only the last (issue 16).
    """
    rows, starts = [], [0.0]
    sin, cos, copysign = math.sin, math.cos, math.copysign
    for move in moves:
        if move[0] == "line":
            length = float(move[1])
            rows.append((x, y, psi, length, 0.0))
            x, y = x + length * cos(psi), y + length * sin(psi)
        else:
            radius, sweep = float(move[1]), float(move[2])
            length, kappa = radius * abs(sweep), copysign(1.0 / radius, sweep)
            rows.append((x, y, psi, length, kappa))
            end = psi + kappa * length
            x, y = x + (sin(end) - sin(psi)) / kappa, y - (cos(end) - cos(psi)) / kappa
            psi = end
        starts.append(starts[-1] + length)
    return _columns(starts, tuple(np.array(c) for c in zip(*rows, strict=True)))


@dataclass
class Trial:
    """A route built for the check only (its ``path`` is never made)."""

    profile: object
    waypoint_s: np.ndarray
    approach: np.ndarray
    table: tuple
    radius: float | None = None
    """Fillet radius, m (the check evaluates its samples in stages about the fillets)."""


def sample_points(geometry: Geometry, s: np.ndarray) -> tuple[np.ndarray, ...]:
    """(segment index, x, y, z, psi) of the route at the arc lengths ``s`` (m, rad).

    The hot loop of the route check (~1e6 samples per 1000-waypoint build): the trig of
    each segment's start heading comes from the table, and the sine and cosine of the
    heading are taken on arc samples only (on a straight psi is psi0 exactly).
    """
    starts, x0, y0, psi0, length, kappa, cos0, sin0 = segment_table(geometry)
    i = np.searchsorted(starts, s, side="right") - 1
    np.clip(i, 0, len(x0) - 1, out=i)
    kappa_i, c0, s0 = kappa[i], cos0[i], sin0[i]
    u = np.clip(s - starts[i], 0.0, length[i])
    psi = psi0[i] + kappa_i * u
    arc = np.flatnonzero(kappa_i != 0.0)
    x = x0[i] + u * c0
    y = y0[i] + u * s0
    if arc.size:
        pa, ka = psi[arc], kappa_i[arc]
        x[arc] = x0[i[arc]] + (np.sin(pa) - s0[arc]) / ka
        y[arc] = y0[i[arc]] - (np.cos(pa) - c0[arc]) / ka
    return i, x, y, geometry.profile.altitude(s), psi


def positions(geometry: Geometry, s: np.ndarray) -> np.ndarray:
    """Route points (x, y, z, psi) at the arc lengths ``s`` (vectorised; m, rad)."""
    return np.column_stack(sample_points(geometry, s)[1:])


def margin_failures(geometry: Geometry, waypoints: np.ndarray, origin: np.ndarray,
                    turn_radius: float, switch: SwitchParams, step: float,
                    margin: float, required: tuple[bool, ...] | None,
                    lead: float = 0.0) -> list[int]:
    """Waypoints whose closest approach is not ``margin`` inside the switching distance.

    ``turn_radius`` is the radius of the switcher's R_din (R_min, or R_min over the
    ground in the wind the route is planned for), m; ``lead`` the switcher's lag lead, m.

    From samples (half a step apart) in a window about each waypoint's arc length, all
    windows in one vectorised evaluation: a waypoint is within once any of them is, so the
    samples that can be are evaluated only for the waypoints not within at the five about
    their own arc length.
    """
    n = len(waypoints)
    prev = np.vstack((np.asarray(origin, dtype=float)[None, :3], waypoints[:-1]))
    nxt = np.vstack((waypoints[1:], waypoints[-1:]))
    # In flight the switcher takes the course change from the approach course
    # (SwitchParams.approach_course): on the route that is the straight's heading.
    approach = (geometry.approach if switch.approach_course else
                np.arctan2(waypoints[:, 1] - prev[:, 1], waypoints[:, 0] - prev[:, 0]))
    radius = switch_distances(prev, waypoints, nxt, turn_radius, switch, approach, lead)
    last = np.arange(n) == n - 1
    if required:
        last |= np.array(required, dtype=bool)
    radius = np.where(last, switch.acceptance_radius, radius)
    ws = geometry.waypoint_s
    lo = np.maximum(0.0, ws - radius - 200.0)
    half_step = 0.5 * step
    sizes = np.ceil((ws + 200.0 - lo) / half_step).astype(int)
    threshold = np.maximum(radius - margin, 0.5 * switch.acceptance_radius)
    # First the five samples about each waypoint's arc length (the route's closest point
    # to it, by construction): most waypoints are within the threshold there.
    centre = np.rint((ws - lo) / half_step).astype(int)
    m = np.clip(centre[:, None] + np.arange(-2, 3), 0, sizes[:, None] - 1).ravel()
    who = np.repeat(np.arange(n), 5)
    within = np.zeros(n, dtype=bool)
    within[who[_distances(geometry, waypoints, who, lo[who] + half_step * m)
               <= threshold[who]]] = True
    # Then, for the others, only samples that can be within the threshold: those of the
    # window's segments whose horizontal distance can be (a straight: the circle's chord).
    rest = np.flatnonzero(~within)
    table = segment_table(geometry)
    starts = table[0]
    last_seg = len(starts) - 2
    k_lo = np.clip(np.searchsorted(starts, lo[rest], side="right") - 1, 0, last_seg)
    k_hi = np.clip(np.searchsorted(starts, lo[rest] + sizes[rest] * half_step,
                                   side="right") - 1, 0, last_seg)
    counts = k_hi - k_lo + 1
    owner = np.repeat(rest, counts)
    k = np.repeat(k_lo, counts) + np.arange(int(counts.sum())) - np.repeat(
        np.cumsum(counts) - counts, counts)
    s0, x0, y0, psi0, length, kappa = (c[k] for c in table[:6])
    bx, by, r = waypoints[owner, 0], waypoints[owner, 1], threshold[owner]
    c, sn = np.cos(psi0), np.sin(psi0)
    u = (bx - x0) * c + (by - y0) * sn
    perp = np.abs(-(bx - x0) * sn + (by - y0) * c)
    half = np.sqrt(np.maximum(r * r - perp * perp, 0.0))
    straight = kappa == 0.0
    seg_lo = s0 + np.where(straight, np.clip(u - half, 0.0, length), 0.0)
    seg_hi = s0 + np.where(straight, np.clip(u + half, 0.0, length), length)
    keep = np.where(straight, perp <= r, True)
    m_lo = np.maximum(np.ceil((seg_lo - lo[owner]) / half_step).astype(int) - 1, 0)
    m_hi = np.minimum(np.floor((seg_hi - lo[owner]) / half_step).astype(int) + 1,
                      sizes[owner] - 1)
    keep &= m_lo <= m_hi
    owner, m_lo, m_hi = owner[keep], m_lo[keep], m_hi[keep]
    if owner.size:
        span = m_hi - m_lo + 1
        first = np.repeat(np.cumsum(span) - span, span)
        who = np.repeat(owner, span)
        m = np.repeat(m_lo, span) + np.arange(int(span.sum())) - first
        within[who[_distances(geometry, waypoints, who, lo[who] + half_step * m)
                   <= threshold[who]]] = True
    return [int(i) for i in np.flatnonzero(~within)]


def _distances(geometry: Geometry, waypoints: np.ndarray, who: np.ndarray,
               s: np.ndarray) -> np.ndarray:
    """3D distances of the route points at arc lengths ``s`` to the waypoints ``who``, m."""
    _, x, y, z, _ = sample_points(geometry, s)
    dx, dy, dz = x - waypoints[who, 0], y - waypoints[who, 1], z - waypoints[who, 2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


def unserved_reason(geometry: Geometry, waypoints: np.ndarray, switch: SwitchParams,
                    index: int) -> str:
    """Why the switcher riding the route does not count waypoint ``index`` as reached.

    From the route's closest approach to it (1 m samples within 2 km of its arc length).
    """
    ws = float(geometry.waypoint_s[index])
    s = np.arange(max(0.0, ws - 2000.0), ws + 2000.0, 1.0)
    _, x, y, z, _ = sample_points(geometry, s)
    b = waypoints[index]
    flat, dz = np.hypot(x - b[0], y - b[1]), np.abs(z - b[2])
    acc, alt = switch.acceptance_radius, switch.altitude_acceptance
    if alt is None:
        close = np.hypot(flat, dz) < acc
        closest = f"{float(np.hypot(flat, dz).min()):.0f} m"
        limit = f"the acceptance radius {acc:g} m"
    else:
        close = (flat < acc) & (dz <= alt)
        k = int(np.argmin(flat))
        closest = f"{float(flat[k]):.0f} m horizontally, {float(dz[k]):.1f} m in altitude"
        limit = f"{acc:g} m horizontally and {alt:g} m in altitude"
    if not close.any():
        return f"the route never comes within {limit} of it (closest: {closest})"
    return (f"the route comes within {limit} of it, but a switcher riding it does not count "
            f"it reached: it gives it up before (orbit rule: {switch.max_orbits:g} turns of "
            f"the bearing without getting {acc:g} m closer, e.g. on climbing circles about "
            f"it), or is not on it yet when the route passes it")

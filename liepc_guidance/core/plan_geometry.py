"""What a mission looks like: polylines and marker shapes, for plots, RViz and Foxglove.

ROS-free: :mod:`liepc_guidance.ros.visualization` turns :class:`Shape` into
``visualization_msgs/Marker`` for the live topics, :mod:`liepc_guidance.bags.foxglove` into
the same messages in a bag, and :mod:`liepc_guidance.bags.analysis` draws the polylines.

Markers per waypoint: the point, its acceptance circle (reached inside it) and, where the
variable-range switcher would move on earlier, the switch circle of radius R_din (METHOD.md
eq. 38-40, from the leg geometry: the paper's leg course); per loiter: the pattern at its
altitude and its centre; a label per waypoint and loiter.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from liepc_guidance.core.mission import LoiterLeg, Mission, WaypointLeg
from liepc_guidance.core.switching import SwitchParams, switch_distance

CIRCLE_POINTS = 64


class ShapeKind(enum.Enum):
    """The marker types used (visualization_msgs/Marker numbering)."""

    LINE_STRIP = 4
    SPHERE = 2
    TEXT = 9


@dataclass(frozen=True)
class Shape:
    """One marker: kind, namespace + id, points (m, map frame), RGBA, size (m), text."""

    kind: ShapeKind
    ns: str
    ident: int
    points: tuple[tuple[float, float, float], ...]
    color: tuple[float, float, float, float]
    size: float
    text: str = ""


PLAN = (0.1, 0.45, 0.95, 1.0)
WAYPOINT = (1.0, 0.55, 0.0, 1.0)
ACCEPTANCE = (0.2, 0.8, 0.2, 0.9)
SWITCH = (0.95, 0.2, 0.6, 0.8)
LOITER = (0.55, 0.3, 0.9, 1.0)
LABEL = (1.0, 1.0, 1.0, 1.0)


def mission_polylines(mission: Mission, start: np.ndarray) -> list[np.ndarray]:
    """Polylines (n x 3, m) drawing the mission from ``start``: legs and loiter patterns."""
    lines, here = [], np.asarray(start[:3], float)
    for leg in mission.legs:
        if isinstance(leg, WaypointLeg):
            lines.append(np.vstack([here, leg.waypoints]))
            here = leg.waypoints[-1]
        elif isinstance(leg, LoiterLeg):
            path = leg.path()
            s = np.linspace(0.0, path.length, 361)
            xy = np.array([[path.pose(v).x, path.pose(v).y] for v in s])
            lines.append(np.column_stack([xy, np.full(len(s), leg.altitude)]))
            here = np.array([xy[-1, 0], xy[-1, 1], leg.altitude])
    return lines


def plan_points(mission: Mission, start: np.ndarray | None = None) -> np.ndarray:
    """The whole plan as one polyline (k x 3): what ``mission/plan`` (nav_msgs/Path) carries."""
    first = mission.legs[0]
    if start is None:
        start = first.waypoints[0] if isinstance(first, WaypointLeg) else \
            np.array([*first.center, first.altitude])
    return np.vstack(mission_polylines(mission, np.asarray(start, float)))


def circle(center: tuple[float, float, float], radius: float,
           n: int = CIRCLE_POINTS) -> tuple[tuple[float, float, float], ...]:
    """A closed horizontal circle at the centre's altitude."""
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return tuple((center[0] + radius * math.cos(v), center[1] + radius * math.sin(v),
                  center[2]) for v in a)


def _point(p) -> tuple[float, float, float]:
    return float(p[0]), float(p[1]), float(p[2])


def _waypoint_shapes(leg: WaypointLeg, i: int, prev: np.ndarray | None, nxt: np.ndarray | None,
                     r_min: float, switch: SwitchParams, ident: int) -> list[Shape]:
    out = []
    params = SwitchParams(acceptance_radius=leg.acceptance_radius,
                          variable_range=leg.switching == "variable_range",
                          max_switch_fraction=switch.max_switch_fraction)
    points = list(leg.waypoints)
    for k, p in enumerate(points):
        a = points[k - 1] if k > 0 else prev
        c = points[k + 1] if k + 1 < len(points) else nxt
        where = _point(p)
        out.append(Shape(ShapeKind.SPHERE, "waypoints", ident, (where,), WAYPOINT,
                         max(5.0, leg.acceptance_radius / 5)))
        out.append(Shape(ShapeKind.LINE_STRIP, "acceptance", ident,
                         circle(where, leg.acceptance_radius), ACCEPTANCE, 1.0))
        if a is not None and params.variable_range:
            r = switch_distance(np.asarray(a), np.asarray(p), None if c is None else np.asarray(c),
                                r_min, params)
            if r > leg.acceptance_radius:
                out.append(Shape(ShapeKind.LINE_STRIP, "switch", ident, circle(where, r),
                                 SWITCH, 1.0))
        out.append(Shape(ShapeKind.TEXT, "labels", ident,
                         ((where[0], where[1], where[2] + 2 * leg.acceptance_radius),),
                         LABEL, max(10.0, leg.acceptance_radius / 2), f"L{i} W{k}"))
        ident += 1
    return out


def plan_shapes(mission: Mission, min_turn_radius: float,
                switch: SwitchParams | None = None) -> list[Shape]:
    """Every marker of ``mission`` (ids unique within each namespace)."""
    switch = switch or SwitchParams()
    shapes: list[Shape] = []
    line = tuple(_point(p) for p in plan_points(mission))
    shapes.append(Shape(ShapeKind.LINE_STRIP, "plan", 0, line, PLAN, 2.0))
    ident, prev = 0, None
    for i, leg in enumerate(mission.legs):
        nxt_leg = mission.legs[i + 1] if i + 1 < len(mission.legs) else None
        nxt = nxt_leg.waypoints[0] if isinstance(nxt_leg, WaypointLeg) else None
        if isinstance(leg, WaypointLeg):
            shapes += _waypoint_shapes(leg, i, prev, nxt, min_turn_radius, switch, ident)
            ident += len(leg.waypoints)
            prev = leg.waypoints[-1]
        else:
            path = leg.path()
            s = np.linspace(0.0, path.length, 181)
            pts = tuple((path.pose(v).x, path.pose(v).y, leg.altitude) for v in s)
            centre = (leg.center[0], leg.center[1], leg.altitude)
            shapes.append(Shape(ShapeKind.LINE_STRIP, "loiters", i, pts, LOITER, 2.0))
            shapes.append(Shape(ShapeKind.SPHERE, "loiter_centres", i, (centre,), LOITER, 10.0))
            span = (f"{leg.turns:g} turns" if leg.turns is not None else
                    f"{leg.duration:g} s" if leg.duration is not None else "until replaced")
            shapes.append(Shape(ShapeKind.TEXT, "loiter_labels", i,
                                ((centre[0], centre[1], centre[2] + 20.0),), LABEL,
                                max(10.0, leg.radius / 10),
                                f"L{i} {leg.pattern} {leg.direction} r={leg.radius:g} m, {span}"))
            prev = np.array(pts[-1])
    return shapes

"""The nearest point of a path, tracked along it (ROS-free).

NPFG and L1 follow race-tracks, figure-8s and continuous paths through this tracker,
and each stream of a planned turn has one (core/planned_turn.py). The search is limited
to a window around the last nearest point, so a figure-8's crossing or a route's stacked
climb circles cannot make the progress jump to the other branch; every segment is
searched on its part inside the window (docs/GUIDANCE.md, "Path progress").
"""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.core.references import SegmentPath


class PathProgress:
    """Nearest point of a path, searched near the last one once the path is known.

    Progress along the path is kept so that a figure-8's crossing (or a route's stacked
    climb circles) cannot make the nearest point jump to the other branch.
    """

    def __init__(self, back: float = 100.0, ahead: float = 2000.0) -> None:
        """Search window around the last nearest point: ``back`` and ``ahead`` m."""
        self.back, self.ahead = back, ahead
        self._path: SegmentPath | None = None
        self._s: float | None = None

    def reset(self) -> None:
        """Forget the progress (a new leg)."""
        self._path, self._s = None, None

    def nearest(self, path: SegmentPath, pos: np.ndarray) -> tuple[float, float]:
        """(arc length, distance) of the nearest path point to ``pos`` (x, y)."""
        if self._path is not path or self._s is None:
            self._path = path
            s, d = path.nearest(float(pos[0]), float(pos[1]))
        else:
            s, d = self._local(path, pos, self._s)
        self._s = s
        return s, d

    def _local(self, path: SegmentPath, pos: np.ndarray, last: float) -> tuple[float, float]:
        """The nearest point of the window [last - back, last + ahead] (unwrapped, m).

        Each segment's part inside the window is searched, clamped to the window, as
        ``RouteReference.project`` does: a segment whose own nearest point lies outside
        the window still offers its nearest point inside it. Discarding such a segment
        instead let the tracker fall to a farther segment or to the global nearest
        point, a jump of thousands of metres (docs/GUIDANCE.md, "Path progress").
        """
        px, py = float(pos[0]), float(pos[1])
        length = path.length
        lo = last - self.back
        hi = last + self.ahead
        if path.closed:
            hi = min(hi, lo + length)  # one lap at most: each path point once
        best_s, best_d = last, math.inf
        for start, seg in zip(path.starts, path.segments, strict=False):
            for shift in _lap_shifts(path, start, seg.length, lo, hi):
                a = max(lo - shift - start, 0.0)
                b = min(hi - shift - start, seg.length)
                if a > b:
                    continue
                s, d = seg.nearest_within(px, py, a, b)
                if d < best_d:
                    best_s, best_d = shift + start + s, d
        if math.isinf(best_d):  # an empty window (no segments)
            return path.nearest(px, py)
        if path.closed:
            best_s %= length
        return best_s, best_d


def _lap_shifts(path: SegmentPath, start: float, seg_length: float, lo: float,
                hi: float) -> list[float]:
    """Lap offsets (m) at which a segment [start, start + length] meets [lo, hi].

    A closed path's segment recurs every lap; an open path's only at offset 0.
    """
    if not path.closed:
        return [0.0]
    lap = path.length
    first = math.floor((lo - start - seg_length) / lap)
    last = math.ceil((hi - start) / lap)
    return [k * lap for k in range(first, last + 1)]

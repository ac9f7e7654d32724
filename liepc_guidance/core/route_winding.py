"""The route check's bound on the switcher's orbit rule (see :mod:`.route_check`).

Split from :mod:`liepc_guidance.core.route_check` (module length); :class:`Winding` reads
the walk's segment table, samples and switching parameters through :class:`Walk`.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from liepc_guidance.core.references import wrap_angle
from liepc_guidance.core.route_samples import Geometry, positions
from liepc_guidance.core.switching import SwitchParams


class Walk(Protocol):
    """What :class:`Winding` reads of ``route_check._Walk``."""

    geometry: Geometry
    waypoints: np.ndarray
    switch: SwitchParams
    table: tuple
    step: float
    count: int
    limit: float


TV_GUARD = 0.05
"""rad added to each segment's winding bound (sampling, boundaries)."""


def wrap_array(a: np.ndarray) -> np.ndarray:
    """``references.wrap_angle`` on arrays: to (-pi, pi]."""
    w = np.fmod(a + math.pi, 2.0 * math.pi)
    return np.where(w <= 0.0, w + 2.0 * math.pi, w) - math.pi


class Winding:
    """A bound on the orbit rule's winding while one waypoint is active.

    The rule winds the bearing to B, sample to sample, from the last time the 3D distance
    improved on its best by more than the acceptance radius: the change of the unwrapped
    bearing U since then, at most the range of U since the last such restart that is
    certain. U is followed through the evaluated samples as the rule does (wrapped
    differences), and between them along the route from segment end to segment end
    (there every sample is farther than ``near``: a piece turns U by less than pi, a
    straight monotonically, a far arc within its bound). A restart is certain at the
    last sample of a far straight that is closer, by more than the acceptance radius,
    than any earlier sample can have been.
    """

    def __init__(self, walk: Walk, i: int, first: int) -> None:
        self.walk, self.i, self.first = walk, i, first
        self.u: float | None = None    # U at the last point followed
        self.at = 0.0                  # bearing at that point
        self.sample = -2               # its sample index (-2: a segment end)
        self.high = self.low = 0.0
        self.lowest = math.inf         # no sample since ``first`` was closer than this

    def _to(self, bearing: float, sample: int = -2, margin: float = 0.0) -> None:
        """Follow U to a point with ``bearing`` (within ``margin`` on the way)."""
        if self.u is None:
            self.u = self.high = self.low = bearing
        else:
            u0 = self.u
            self.u = u0 + wrap_angle(bearing - self.at)
            self.high = max(self.high, self.u + margin, u0 + margin)
            self.low = min(self.low, self.u - margin, u0 - margin)
        self.at, self.sample = bearing, sample

    def _through(self, bearing: np.ndarray, sample: int) -> None:
        """:meth:`_to` every one of ``bearing`` in order, the last at ``sample``, at once.

        The same floats: the wrapped differences summed one after another (``cumsum``).
        """
        if self.u is None:
            self._to(float(bearing[0]), sample)
            bearing = bearing[1:]
            if bearing.size == 0:
                return
        u = np.cumsum(np.concatenate(([self.u], wrap_array(np.diff(bearing, prepend=self.at)))))
        self.high, self.low = max(self.high, float(u.max())), min(self.low, float(u.min()))
        self.u, self.at, self.sample = float(u[-1]), float(bearing[-1]), sample

    def add(self, ks: np.ndarray, j: np.ndarray, bearing: np.ndarray, tv: np.ndarray,
            d: np.ndarray) -> bool:
        """Segments ``ks`` in order, with the evaluated samples ``j`` (bearings) on them.

        ``tv`` and ``d``: the segments' winding bounds and distances (``near_windows``).
        False once the rule could fire.
        """
        w, b = self.walk, self.walk.waypoints[self.i]
        starts, x0, y0, psi0, length, kappa = (c[ks] for c in w.table[:6])
        kk = np.where(kappa == 0.0, 1.0, kappa)
        c, sn = np.cos(psi0), np.sin(psi0)
        ex = np.where(kappa == 0.0, x0 + length * c, x0 + (np.sin(psi0 + kappa * length) - sn) / kk)
        ey = np.where(kappa == 0.0, y0 + length * sn, y0 - (np.cos(psi0 + kappa * length) - c) / kk)
        t_start = np.arctan2(y0 - b[1], x0 - b[0])
        t_end = np.arctan2(ey - b[1], ex - b[0])
        last = np.minimum(np.floor((starts + length) / w.step).astype(int), w.count - 1)
        p = positions(w.geometry, w.step * last)
        at_last = np.linalg.norm(p[:, :3] - b, axis=1)
        t_last = np.arctan2(p[:, 1] - b[1], p[:, 0] - b[0])
        upto = (last - 1) * w.step - starts
        u = np.clip((b[0] - x0) * c + (b[1] - y0) * sn, 0.0, np.maximum(upto, 0.0))
        earlier = np.where(upto >= 0.0, np.hypot(b[0] - x0 - u * c, b[1] - y0 - u * sn),
                           math.inf)
        # Samples are in order: those of segment n are cut[n]:cut[n + 1] (Python lists from
        # here on: this loop runs per segment, numpy scalars cost more than the arithmetic).
        on = np.searchsorted(starts, w.step * j, side="right") - 1
        cut = np.searchsorted(on, np.arange(len(ks) + 1)).tolist()
        j_l, bearing_l, tv_l, d_l = j.tolist(), bearing.tolist(), tv.tolist(), d.tolist()
        t_start_l, t_end_l, kappa_l = t_start.tolist(), t_end.tolist(), kappa.tolist()
        turn_l = (t_last - t_start).tolist()
        at_last_l, earlier_l, last_ok = at_last.tolist(), earlier.tolist(), (
            (last >= self.first) & (last * w.step >= starts)).tolist()
        acc = w.switch.acceptance_radius
        for n in range(len(ks)):
            a, z = cut[n], cut[n + 1]
            if self.sample >= 0 and (a == z or j_l[a] != self.sample + 1):
                self._to(t_start_l[n])   # on from the last sample: a far piece
            elif self.u is None and a == z:
                self._to(t_start_l[n])
            if z - a > 8:
                self._through(bearing[a:z], j_l[z - 1])
            else:
                for m in range(a, z):
                    self._to(bearing_l[m], j_l[m])
            if a < z:
                pass
            elif kappa_l[n] != 0.0:
                self._to(t_end_l[n], margin=tv_l[n])
            else:
                u0 = self.u
                self._to(t_end_l[n])
                if last_ok[n] and at_last_l[n] < min(self.lowest, earlier_l[n]) - acc:
                    self.high = self.low = u0 + wrap_angle(turn_l[n])
                    self.high, self.low = max(self.high, self.u), min(self.low, self.u)
            self.lowest = min(self.lowest, d_l[n])
            if self.high - self.low >= w.limit - TV_GUARD:
                return False
        return True

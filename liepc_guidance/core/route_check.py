"""The route check: does the switcher, riding a built route, switch every waypoint?

:func:`switch_failures` answers for :func:`liepc_guidance.core.route_geometry.build_route`
what a :class:`~liepc_guidance.core.switching.WaypointSwitcher` fed every sample of the
ideal route (``step`` apart in arc length, position and heading) would do, without
feeding it most samples (issue 16: 1000 waypoints took 13.8 s with ~40 ``update`` calls
per waypoint):

* A waypoint can only be left where the route comes within ``near`` of it horizontally
  (``near`` = the largest switching distance any approach course gives, or the pass-by
  radius): reached and switched need the distance below the switching distance, passed
  needs the previous sample within the pass-by radius. Per segment that is analytic (a
  straight: the chord of the circle of radius ``near``; an arc: its nearest point), so
  far stretches are skipped whole.
* On the near samples the switcher's rules are evaluated at once (numpy), in its order
  (reached, switched, passed), with its per-sample switching distance
  (:func:`~liepc_guidance.core.switching.switch_distances`); the first sample where one
  fires is where the waypoint is left, and the next waypoint is active from the sample
  after it, as in the switcher.
* The orbit rule (abandoned after ``max_orbits`` turns of the bearing without progress)
  needs the bearing's winding: it is bounded per segment (a straight winds at most pi, an
  arc at most its length over its distance), and only a waypoint whose bound reaches the
  rule is walked with the real switcher, sample by sample.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from liepc_guidance.core.events import EventKind
from liepc_guidance.core.route_samples import Geometry as RouteGeometry
from liepc_guidance.core.route_samples import (
    margin_failures,
    sample_points,
    segment_table,
)
from liepc_guidance.core.route_winding import TV_GUARD, Winding, wrap_array
from liepc_guidance.core.switching import (
    SwitchParams,
    WaypointSwitcher,
    leg_terms,
    switch_distances,
    switch_distances_of,
)


class _Walk:
    """The switcher's walk along one route (see the module docstring)."""

    def __init__(self, geometry: RouteGeometry, waypoints: np.ndarray, origin: np.ndarray,
                 min_turn_radius: float, switch: SwitchParams, step: float,
                 required: tuple[bool, ...] | None, turn_radius: float | None = None,
                 lead: float = 0.0) -> None:
        self.geometry, self.waypoints, self.origin = geometry, waypoints, origin
        self.lead = lead   # the flying switcher's lag lead (WaypointSwitcher.lead_distance)
        self.rmin, self.switch, self.step, self.required = min_turn_radius, switch, step, required
        # R_din's radius: the flying switcher's ``turn_radius`` (R_min over the ground in
        # the wind the route was planned for); the pass-by radius stays 2 R_min, as there.
        self.turn = min_turn_radius if turn_radius is None else turn_radius
        end = geometry.waypoint_s[-1] + 2.0 * min_turn_radius
        self.count = max(0, math.ceil((end + step) / step))   # np.arange(0, end + step, step).size
        self.table = segment_table(geometry)
        self.n_segments = len(self.table[1])
        self.starts_list = self.table[0].tolist()
        self.starts = self.table[0]
        self.pass_radius = switch.pass_radius or 2.0 * min_turn_radius
        self.limit = 2.0 * math.pi * switch.max_orbits
        n = len(waypoints)
        self.prev = np.vstack((origin[None, :3], waypoints[:-1]))
        self.next = np.vstack((waypoints[1:], waypoints[-1:]))
        self.has_next = np.arange(n) < n - 1
        self.fly_over = np.array(required, dtype=bool) if required else np.zeros(n, bool)
        self.leg_course = np.arctan2(waypoints[:, 1] - self.prev[:, 1],
                                     waypoints[:, 0] - self.prev[:, 0])
        # The largest switching distance any approach course gives (a 179+ deg change).
        worst = np.arctan2(self.next[:, 1] - waypoints[:, 1],
                           self.next[:, 0] - waypoints[:, 0]) - math.pi
        upper = switch_distances(self.prev, waypoints, self.next, self.turn, switch, worst,
                                 self.lead)
        upper = np.where(self.has_next & ~self.fly_over, upper, switch.acceptance_radius)
        self.near = np.maximum(np.maximum(upper, switch.acceptance_radius), self.pass_radius)
        # Per waypoint, for rules(): gathered per sample, not recomputed.
        self.legs = leg_terms(self.prev, waypoints, self.next)
        self.variable = self.has_next & ~self.fly_over
        self.columns = tuple(np.ascontiguousarray(waypoints[:, k]) for k in range(3))
        self.leg_x = waypoints[:, 0] - self.prev[:, 0]
        self.leg_y = waypoints[:, 1] - self.prev[:, 1]
        self._switcher: WaypointSwitcher | None = None

    # -- geometry: where the route comes near a waypoint ------------------------------------
    def near_windows(self, owner: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, ...]:
        """For pairs (waypoint ``owner``, segment ``k``): near?, first, last sample, bound, d.

        Samples of segment k outside [first, last] are farther than ``near`` from the
        waypoint horizontally; ``bound`` bounds the turn of the bearing to it along the
        segment (a far straight: the angle it subtends; a far arc: length over distance;
        a near arc: 0, its samples count instead); ``d`` is the segment's horizontal
        distance to the waypoint.
        """
        starts, x0, y0, psi0, length, kappa = (c[k] for c in self.table[:6])
        bx, by = self.waypoints[owner, 0], self.waypoints[owner, 1]
        step = self.step
        c, sn = np.cos(psi0), np.sin(psi0)
        u = (bx - x0) * c + (by - y0) * sn                       # along a straight
        perp = np.abs(-(bx - x0) * sn + (by - y0) * c)
        d_line = np.hypot(bx - x0 - np.clip(u, 0.0, length) * c,
                          by - y0 - np.clip(u, 0.0, length) * sn)
        straight = kappa == 0.0
        kk = np.where(straight, 1.0, kappa)
        r = 1.0 / kk
        cx, cy = x0 - r * sn, y0 + r * c
        a0 = np.arctan2(y0 - cy, x0 - cx)
        ab = np.arctan2(by - cy, bx - cx)
        sweep = np.mod(np.where(kk > 0, ab - a0, a0 - ab), 2.0 * math.pi)
        ex = np.where(straight, x0 + length * c, x0 + (np.sin(psi0 + kappa * length) - sn) / kk)
        ey = np.where(straight, y0 + length * sn, y0 - (np.cos(psi0 + kappa * length) - c) / kk)
        d_ends = np.minimum(np.hypot(bx - x0, by - y0), np.hypot(bx - ex, by - ey))
        d_arc = np.where(sweep * np.abs(r) <= length,
                         np.abs(np.hypot(bx - cx, by - cy) - np.abs(r)), d_ends)
        d = np.where(straight, d_line, d_arc)
        # A straight: switched or reached within its largest switching distance of B;
        # passed only where the distance grows again (beyond B's projection, from one
        # sample before it) while the previous sample was within the pass-by radius.
        reach = self._near_straight(owner, x0, y0, psi0, ex, ey, perp, u, length)
        half = np.sqrt(np.maximum(reach * reach - perp * perp, 0.0))
        half_pass = np.sqrt(np.maximum(self.pass_radius ** 2 - perp * perp, 0.0))
        by_reach = d <= reach
        by_pass = ((perp <= self.pass_radius) & (u + half_pass + step >= 0.0)
                   & (u - step <= length))
        lo_line = np.minimum(np.where(by_reach, u - half, np.inf),
                             np.where(by_pass, u - step, np.inf))
        hi_line = np.maximum(np.where(by_reach, u + half, -np.inf),
                             np.where(by_pass, u + half_pass + step, -np.inf))
        is_near = np.where(straight, by_reach | by_pass,
                           d <= self._near_arc(owner, psi0, kappa * length))
        lo = np.where(straight & is_near, np.maximum(lo_line, 0.0), 0.0)
        hi = np.where(straight & is_near, np.minimum(hi_line, length), length)
        first = np.ceil((starts + lo) / step).astype(int) - 1
        last = np.floor((starts + hi) / step).astype(int) + 1
        subtended = np.abs(wrap_array(np.arctan2(ey - by, ex - bx) - np.arctan2(y0 - by, x0 - bx)))
        bound = np.where(straight, np.where(d <= 1e-9, math.pi, subtended),
                         np.where(is_near, 0.0, (length + step) / np.maximum(d - step, 1e-9)))
        return is_near, first, last, bound + TV_GUARD, d

    def _near_straight(self, owner: np.ndarray, x0: np.ndarray, y0: np.ndarray,
                       psi0: np.ndarray, ex: np.ndarray, ey: np.ndarray,
                       perp: np.ndarray, u: np.ndarray, length: np.ndarray) -> np.ndarray:
        """On a straight from (x0, y0) to (ex, ey): its largest switching distance.

        ``perp`` and ``u`` are B's distance from the straight's line and along it.

        Along a straight the bearing to B sweeps the arc between its ends' bearings (all
        of them if B is on it), and the switcher takes the bearing as the approach course
        only within ``approach_tolerance`` of the heading ``psi0`` (else the leg course).
        The switching distance grows with the course change, so its largest value is at
        an end of the intersection of those two arcs, or at the reversal if it holds it.
        """
        b, nxt, prev, sw = self.waypoints[owner], self.next[owner], self.prev[owner], self.switch
        radius = switch_distances(prev, b, nxt, self.turn, sw, self.leg_course[owner],
                                  self.lead)
        if sw.approach_course:
            t0 = np.arctan2(b[:, 1] - y0, b[:, 0] - x0)
            sweep = wrap_array(np.arctan2(b[:, 1] - ey, b[:, 0] - ex) - t0)
            worst = np.arctan2(nxt[:, 1] - b[:, 1], nxt[:, 0] - b[:, 0]) - math.pi
            tol = sw.approach_tolerance
            through = (perp <= 1e-6) & (u >= -1e-6) & (u <= length + 1e-6)   # B on it
            for theta in (t0, t0 + sweep, psi0 - tol, psi0 + tol, worst):
                off = wrap_array(theta - t0)
                on_sweep = through | ((off * sweep >= 0.0)
                                             & (np.abs(off) <= np.abs(sweep) + 1e-12))
                on_heading = np.abs(wrap_array(theta - psi0)) <= tol + 1e-12
                radius = np.maximum(radius, np.where(
                    on_sweep & on_heading,
                    switch_distances(prev, b, nxt, self.turn, sw, theta, self.lead), 0.0))
        variable = self.has_next[owner] & ~self.fly_over[owner]
        radius = np.where(variable, radius, sw.acceptance_radius)
        return np.maximum(np.maximum(radius, sw.acceptance_radius), 2.0 * self.step)

    def _near_arc(self, owner: np.ndarray, psi0: np.ndarray, sweep: np.ndarray) -> np.ndarray:
        """``near`` on an arc whose heading turns from ``psi0`` by ``sweep`` (<= pi/2).

        The switcher takes the bearing as the approach course only within
        ``approach_tolerance`` of the heading: on the arc, within the heading range
        widened by the tolerance (else the leg course); the largest switching distance
        is at an end of that range, or at the reversal if it holds it.
        """
        b, nxt, prev, sw = self.waypoints[owner], self.next[owner], self.prev[owner], self.switch
        radius = switch_distances(prev, b, nxt, self.turn, sw, self.leg_course[owner],
                                  self.lead)
        if sw.approach_course:
            tol = sw.approach_tolerance
            low = psi0 + np.minimum(sweep, 0.0) - tol
            width = np.abs(sweep) + 2.0 * tol
            worst = np.arctan2(nxt[:, 1] - b[:, 1], nxt[:, 0] - b[:, 0]) - math.pi
            holds = np.mod(worst - low, 2.0 * math.pi) <= width
            for theta, on in ((low, True), (low + width, True), (worst, holds)):
                radius = np.maximum(radius, np.where(
                    on, switch_distances(prev, b, nxt, self.turn, sw, theta, self.lead), 0.0))
        variable = self.has_next[owner] & ~self.fly_over[owner]
        radius = np.where(variable, radius, sw.acceptance_radius)
        return np.maximum(np.maximum(radius, sw.acceptance_radius), self.pass_radius)

    # -- the switcher's rules on many samples at once ----------------------------------------
    def rules(self, owner: np.ndarray, j: np.ndarray, start: np.ndarray,
              before0: float = math.inf) -> tuple[np.ndarray, ...]:
        """Event code per sample (0 none, 1 reached, 2 switched, 3 passed), bearing turn.

        Samples ``j`` of waypoint ``owner`` in runs; ``start`` marks the first sample of
        a run (its previous sample is far: the pass-by rule cannot fire there);
        ``before0`` is the horizontal distance at the sample before the first one. The
        turn is that of the bearing from the previous sample (0 at a run's start, and
        where both samples are on a straight: the straight's bound counts those). Also
        returns the 3D distances and the bearings (for the orbit rule).
        """
        seg, px, py, ppsi, dz, hd, d3, bearing = self._points(owner, j)
        before = np.concatenate(([before0], hd[:-1]))
        before[start] = math.inf
        code = self._codes(owner, px, py, ppsi, dz, hd, d3, bearing, before)
        on_arc = self.table[5][seg] != 0.0
        turn = np.abs(wrap_array(np.diff(bearing, prepend=bearing[:1])))
        turn[start | ~(on_arc | np.concatenate(([False], on_arc[:-1])))] = 0.0
        return code, turn, d3, bearing

    def _points(self, owner: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, ...]:
        """(segment, x, y, psi, altitude error, horizontal and 3D distance, bearing) to B."""
        seg, px, py, pz, ppsi = sample_points(self.geometry, self.step * j)
        bx, by, bz = (col[owner] for col in self.columns)
        dx, dy, dz = bx - px, by - py, bz - pz
        hd = np.hypot(dx, dy)
        d3 = np.sqrt(dx * dx + dy * dy + dz * dz)
        return seg, px, py, ppsi, dz, hd, d3, np.arctan2(dy, dx)

    def _codes(self, owner: np.ndarray, px: np.ndarray, py: np.ndarray, ppsi: np.ndarray,
               dz: np.ndarray, hd: np.ndarray, d3: np.ndarray, bearing: np.ndarray,
               before: np.ndarray) -> np.ndarray:
        """The rules' event codes from :meth:`_points` (``before``: the previous ``hd``)."""
        sw = self.switch
        bx, by = self.columns[0][owner], self.columns[1][owner]
        approach = self.leg_course[owner]
        if sw.approach_course:
            on = np.abs(wrap_array(ppsi - bearing)) <= sw.approach_tolerance
            approach = np.where(on, bearing, approach)
        variable = self.variable[owner]
        radius = np.where(variable, switch_distances_of(
            *(t[owner] for t in self.legs), self.turn, sw, approach, self.lead),
            sw.acceptance_radius)
        dist = d3 if sw.altitude_acceptance is None else np.where(
            np.abs(dz) <= sw.altitude_acceptance, hd, np.inf)
        reach = (np.minimum(sw.acceptance_radius, radius)
                 if sw.angle_scaled and not sw.variable_range else sw.acceptance_radius)
        lx, ly = self.leg_x[owner], self.leg_y[owner]
        beyond = ((px - bx) * lx + (py - by) * ly > 0.0) | ((lx == 0.0) & (ly == 0.0))
        passed = (~self.fly_over[owner] & (hd > before) & (before <= self.pass_radius)
                  & (np.abs(dz) <= sw.pass_vertical_tolerance) & beyond)
        return np.where(dist < reach, 1, np.where(dist < radius, 2, np.where(passed, 3, 0)))


    # -- runs of near samples ---------------------------------------------------------------
    @staticmethod
    def merge(owner: np.ndarray, first: np.ndarray, last: np.ndarray
              ) -> list[tuple[int, int, int]]:
        """(owner, first, last) runs: windows of one waypoint that touch are one run."""
        return list(zip(*(c.tolist() for c in _Walk.merged(owner, first, last)),
                        strict=True))

    @staticmethod
    def merged(owner: np.ndarray, first: np.ndarray, last: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`merge` as arrays (owner, first, last): windows in order, by owner."""
        keep = first <= last
        owner, first, last = owner[keep], first[keep], last[keep]
        if owner.size == 0:
            return owner, first, last
        # A window opens a run unless it touches the run before (same owner, and at most
        # one sample after the largest last so far): a per-owner running maximum.
        key = owner.astype(np.int64) * (int(last.max()) + 2) + last
        reach = np.maximum.accumulate(key) - owner.astype(np.int64) * (int(last.max()) + 2)
        opens = np.ones(owner.size, dtype=bool)
        opens[1:] = (owner[1:] != owner[:-1]) | (first[1:] > reach[:-1] + 1)
        heads = np.flatnonzero(opens)
        ends = np.append(heads[1:], owner.size) - 1
        return owner[heads], first[heads], reach[ends]

    def samples(self, runs: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        """(owner, sample, run start?) of every sample of the ``runs`` arrays."""
        owner, lo, hi = runs
        sizes = hi - lo + 1
        offsets = np.concatenate(([0], np.cumsum(sizes)[:-1]))
        j = np.repeat(lo - offsets, sizes) + np.arange(int(sizes.sum()))
        start = np.zeros(len(j), dtype=bool)
        start[offsets] = True
        return np.repeat(owner, sizes), j, start

    def evaluate(self, runs: list[tuple[int, int, int]]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The samples of ``runs`` (owner, sample, event code, bearing turn, bearing)."""
        owner, j, start = self.samples(tuple(np.array(c, dtype=int)
                                             for c in zip(*runs, strict=True)))
        code, turn, _, bearing = self.rules(owner, j, start)
        return owner, j, code, turn, bearing

    def segment_of(self, sample: int) -> int:
        """Index of the segment holding sample ``sample``."""
        return max(0, min(bisect.bisect_right(self.starts_list, sample * self.step) - 1,
                          self.n_segments - 1))

    # -- one waypoint, from any sample --------------------------------------------------------
    def leave(self, i: int, first: int, chunk: int = 64) -> tuple[int, EventKind] | None:
        """(sample, event) where waypoint ``i``, active from sample ``first``, is left.

        Scans the segments from ``first`` on, ``chunk`` at a time (doubled every time); a
        run of near samples that goes on into the next chunk is left, with its segments, to
        that chunk (so a run's samples are evaluated together). The orbit rule is bounded by
        :class:`~liepc_guidance.core.route_winding.Winding`.
        """
        winding = Winding(self, i, first)
        k = self.segment_of(first)
        while k < self.n_segments:
            ks = np.arange(k, min(k + chunk, self.n_segments))
            is_near, lo, hi, bound, dist = self.near_windows(np.full(len(ks), i), ks)
            lo, hi = np.maximum(lo, first), np.minimum(hi, self.count - 1)
            runs = self.merge(np.full(int(is_near.sum()), i), lo[is_near], hi[is_near])
            after = int(ks[-1]) + 1
            if after < self.n_segments and runs and runs[-1][2] >= self.segment_end(after):
                begins = max(self.segment_of(runs[-1][1]), k)
                if begins == k:
                    chunk *= 2   # one run over the whole chunk: take more segments
                    continue
                runs.pop()
                ks, after = ks[:begins - k], begins
            k = after
            chunk *= 2   # a waypoint left far on: a chunk costs its calls, not its segments
            found, j, bearing = None, np.zeros(0, int), np.zeros(0)
            if runs:
                _, j, code, _, bearing = self.evaluate(runs)
                fired = np.flatnonzero(code)
                if fired.size:
                    n = int(fired[0])
                    found = int(j[n]), _KINDS[int(code[n])]
                    ks = ks[:self.segment_of(int(j[n])) - int(ks[0]) + 1]
                    j, bearing = j[:n + 1], bearing[:n + 1]
            # Per segment: the prefix of the chunk that was kept is that of its windows.
            if not winding.add(ks, j, bearing, bound[:len(ks)], dist[:len(ks)]):
                return self._walk_densely(i, first)
            if found is not None:
                return found
            if self.segment_end(k) > self.count:
                break
        return None

    def segment_end(self, k: int) -> int:
        """The first sample at or after the start of segment ``k`` (minus one)."""
        return math.ceil(float(self.starts[min(k, len(self.starts) - 1)]) / self.step) - 1

    def _walk_densely(self, i: int, first: int, chunk: int = 4096
                      ) -> tuple[int, EventKind] | None:
        """Every sample from ``first`` on, with the orbit rule (its winding bound was hit).

        The switcher's rules on chunks of samples, and its orbit rule: the bearing's
        winding since the last time the 3D distance improved on its best by more than the
        acceptance radius (then the winding restarts) reaching ``max_orbits`` turns.
        """
        acc = self.switch.acceptance_radius
        best, winding, last_bearing, before = math.inf, 0.0, None, math.inf
        for lo in range(first, self.count, chunk):
            j = np.arange(lo, min(lo + chunk, self.count))
            start = np.zeros(len(j), dtype=bool)
            start[0] = lo == first
            owner = np.full(len(j), i)
            _, px, py, ppsi, dz, hd, d3, bearing = self._points(owner, j)
            prev = np.concatenate(([before], hd[:-1]))
            prev[start] = math.inf
            # Only where the route is within ``near`` (switched, reached) or was within the
            # pass-by radius at the sample before (passed) can a rule fire.
            near = np.flatnonzero((hd < self.near[i]) | (prev <= self.pass_radius))
            code = np.zeros(len(j), dtype=int)
            code[near] = self._codes(owner[near], px[near], py[near], ppsi[near], dz[near],
                                     hd[near], d3[near], bearing[near], prev[near])
            step = wrap_array(np.diff(bearing, prepend=bearing[:1] if last_bearing is None
                                 else [last_bearing]))
            cum = np.cumsum(step)
            abandon, pos, base = len(j), 0, 0.0   # winding(n) = winding + cum[n] - base
            while pos < len(j):
                ahead = np.flatnonzero(d3[pos:] < best - acc)
                reset = pos + int(ahead[0]) if ahead.size else len(j)
                over = np.flatnonzero(np.abs(winding + cum[pos:reset] - base) >= self.limit)
                if over.size:
                    abandon = pos + int(over[0])
                    break
                if reset < len(j):
                    best, winding, base = float(d3[reset]), 0.0, float(cum[reset])
                pos = reset + 1
            winding += float(cum[-1]) - base
            fired = np.flatnonzero(code[:abandon + 1])
            if fired.size:
                n = int(fired[0])
                return int(j[n]), _KINDS[int(code[n])]
            if abandon < len(j):
                return int(j[abandon]), EventKind.WAYPOINT_ABANDONED
            last_bearing = float(bearing[-1])
            before = float(hd[-1])
        return None


_KINDS = {1: EventKind.WAYPOINT_REACHED, 2: EventKind.WAYPOINT_SWITCHED,
          3: EventKind.WAYPOINT_PASSED}


class _Batch:
    """Every waypoint's near samples about where the route serves it, evaluated at once.

    For waypoint i: the segments from ``near`` before the previous waypoint's closest
    point to ``near`` after its own. The walk takes an event from here when the waypoint
    became active inside that range, else it asks :meth:`_Walk.leave`.
    """

    def __init__(self, walk: _Walk) -> None:
        self.walk = walk
        ws, step, n = walk.geometry.waypoint_s, walk.step, len(walk.waypoints)
        # Where the walk usually is: from where the previous waypoint can be passed to where
        # this one can (a switch farther out is found by _Walk.leave).
        reach = 2.0 * walk.pass_radius + 2.0 * step
        begin = np.concatenate(([0.0], ws[:-1] - reach))
        seg = walk.n_segments - 1
        self.klo = np.clip(np.searchsorted(walk.starts, begin, side="right") - 1, 0, seg)
        khi = np.clip(np.searchsorted(walk.starts, ws + reach, side="right") - 1,
                      0, seg)
        counts = khi - self.klo + 1
        self.pair0 = np.concatenate(([0], np.cumsum(counts)[:-1]))
        owner = np.repeat(np.arange(n), counts)
        k = self.klo[owner] + np.arange(int(counts.sum())) - self.pair0[owner]
        is_near, lo, hi, bound, _ = walk.near_windows(owner, k)
        self.bounds = np.concatenate(([0.0], np.cumsum(bound)))
        lo, hi = np.maximum(lo, 0), np.minimum(hi, walk.count - 1)
        owner, j, start = walk.samples(walk.merged(owner[is_near], lo[is_near], hi[is_near]))
        self.owner, self.j, self.code, turn = self._evaluate(owner, j, start)
        self.turns = np.concatenate(([0.0], np.cumsum(turn)))
        self.block = np.searchsorted(self.owner, np.arange(n + 1))
        self.fired = np.flatnonzero(self.code)
        self._lists: tuple[list, ...] | None = None

    def _evaluate(self, owner: np.ndarray, j: np.ndarray, start: np.ndarray
                  ) -> tuple[np.ndarray, ...]:
        """The rules on the samples (by owner, in order) that an event can need.

        Four in five samples come after their waypoint's event, so they are evaluated in
        stages (:meth:`_stages`), each only for the waypoints with no event in the stages
        before. A waypoint evaluated in part keeps the part: :meth:`event` answers from its
        samples only when the walk comes to it before its event there (else
        :meth:`_Walk.leave` does). Each sample's rules need only the sample before it
        (``before``, the turn), which is evaluated again with the next stage, so every code
        and turn is that of evaluating all of them at once.
        """
        walk = self.walk
        code, turn = np.zeros(j.size, dtype=int), np.zeros(j.size)
        taken = np.zeros(j.size, dtype=bool)
        fired = np.zeros(len(walk.waypoints), dtype=bool)
        s = walk.step * j
        for limit in self._stages():
            now = np.flatnonzero((s <= limit[owner]) & ~taken & ~fired[owner])
            if now.size == 0:
                continue
            # With the sample before each piece (its own code is not kept).
            lead = now[(now > 0) & ~start[now]] - 1
            lead = lead[taken[lead]]   # of an earlier stage (else it is in this one)
            taken[now] = True
            both = np.concatenate((now, lead))
            first = np.concatenate((start[now], np.ones(lead.size, dtype=bool)))
            order = np.argsort(both, kind="stable")
            both, first = both[order], first[order]
            mine = order < now.size
            c, t, _, _ = walk.rules(owner[both], j[both], first)
            code[both[mine]], turn[both[mine]] = c[mine], t[mine]
            fired[owner[both[mine]][c[mine] != 0]] = True
        return owner[taken], j[taken], code[taken], turn[taken]

    def _stages(self) -> list[np.ndarray]:
        """Per waypoint, the arc lengths up to which each stage evaluates (m).

        A fly-by waypoint is switched on its fillet, a little after the arc starts (0.1-0.3
        of the half arc on 1000 random waypoints): first up to 0.4 of the way to its
        middle; then, as a fly-over one is reached, up to two steps past its closest
        point; then the rest.
        """
        walk = self.walk
        ws = walk.geometry.waypoint_s
        radius = getattr(walk.geometry, "radius", None)
        past = ws + 2.0 * walk.step
        if radius is None:
            return [past, np.full(len(ws), np.inf)]
        half = radius * np.abs(wrap_array(walk.legs[0] - walk.geometry.approach)) / 2.0
        turn = np.where(walk.variable, ws - 0.6 * half + 2.0 * walk.step, past)
        return [np.minimum(turn, past), past, np.full(len(ws), np.inf)]

    def event(self, i: int, first: int) -> tuple[int, EventKind] | None:
        """The event of waypoint ``i`` active from ``first``, if it is in the batch."""
        walk = self.walk
        if self._lists is None:   # bisect on lists: a numpy call per waypoint costs more
            self._lists = (self.j.tolist(), self.fired.tolist(), self.code.tolist(),
                           self.block.tolist(), self.klo.tolist(), self.pair0.tolist())
        j, fired, code, block, klo, pair0 = self._lists
        k_first = walk.segment_of(first)
        if k_first < klo[i]:
            return None
        lo, end = block[i], block[i + 1]
        p = bisect.bisect_left(j, first, lo, end)
        q = bisect.bisect_left(fired, p)
        if q < len(fired) and fired[q] == p and j[p] == first and code[p] == 3:
            q += 1   # passed at the first sample: the switcher had no previous one there
        if q >= len(fired) or fired[q] >= end:
            return None
        n = fired[q]
        k_event = walk.segment_of(j[n])
        pairs = pair0[i] - klo[i]
        winding = (self.bounds[pairs + k_event + 1] - self.bounds[pairs + k_first]
                   + self.turns[n + 1] - self.turns[min(p + 1, n + 1)])
        if winding >= walk.limit:
            return None
        return j[n], _KINDS[code[n]]


def switch_failures(geometry: RouteGeometry, waypoints: np.ndarray, origin: np.ndarray,
                    min_turn_radius: float, switch: SwitchParams, step: float,
                    margin: float, required: tuple[bool, ...] | None = None,
                    turn_radius: float | None = None, lead: float = 0.0) -> list[int]:
    """Waypoints that a switcher riding the ideal route would not reach or switch.

    The switcher is fed every ``step`` metres of the route (see the module for how most
    samples are skipped with the same answer). Also fails a waypoint whose closest
    approach is not ``margin`` inside its switching distance, so a small tracking error
    cannot turn a switch into a miss. If the switcher never leaves a waypoint, that one
    fails (the ones after it are not judged). ``turn_radius`` (m, default R_min) is the
    radius of the switcher's R_din, as the guidance sets it in flight (R_min over the
    ground in the wind estimate, ``WaypointSwitcher.turn_radius``); ``lead`` (m) its lag
    lead (``WaypointSwitcher.lead_distance``: added to R_din where there is a turn).
    """
    waypoints = np.asarray(waypoints, dtype=float)
    walk = _Walk(geometry, waypoints, np.asarray(origin, dtype=float), min_turn_radius,
                 switch, step, required, turn_radius, lead)
    batch = _Batch(walk)
    failed: set[int] = set()
    first = 0
    for i in range(len(waypoints)):
        left = None
        if first < walk.count:
            left = batch.event(i, first) or walk.leave(i, first)
        if left is None:
            failed.add(i)
            break
        if not left[1].counts_as_reached:
            failed.add(i)
        first = left[0] + 1
    failed.update(margin_failures(geometry, waypoints, origin,
                                  walk.turn, switch, step, margin, required, lead))
    return sorted(failed)

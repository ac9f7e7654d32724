"""The route builder's turtle: SegmentPath moves with its pose and arc length.

:func:`~liepc_guidance.core.route_geometry.build_route` records a route with it: lines,
arcs, full circles and the turn from a pose toward a point, plain or with curvature
ramps (``core.clothoid``, issue 13).
"""

from __future__ import annotations

import math

from liepc_guidance.core.clothoid import transition_moves, transition_offsets, turn_moves

TWO_PI = 2.0 * math.pi
TINY = 1e-6  # m or rad: below this a move is dropped


class Turtle:
    """Turtle that records SegmentPath moves and tracks its pose and arc length."""

    def __init__(self, x: float, y: float, psi: float) -> None:
        self.x, self.y, self.psi = x, y, psi
        self.s = 0.0
        self.moves: list[tuple] = []
        self.approach = psi   # course of the straight to the waypoint being built, rad

    def _go(self, length: float, kappa: float) -> None:
        # Segment(x, y, psi, length, kappa).pose(length), inlined (6000 moves per build).
        x, y, psi = self.x, self.y, self.psi
        if kappa == 0.0:
            self.x, self.y = x + length * math.cos(psi), y + length * math.sin(psi)
        else:
            end = psi + kappa * length
            self.x = x + (math.sin(end) - math.sin(psi)) / kappa
            self.y = y - (math.cos(end) - math.cos(psi)) / kappa
            self.psi = end
        self.s += length

    def line(self, length: float) -> None:
        """A straight of ``length`` m (dropped when below ``TINY``)."""
        if length > TINY:
            self.moves.append(("line", length))
            self._go(length, 0.0)

    def arc(self, radius: float, sweep: float) -> None:
        """Arc of signed ``sweep`` (left positive), split into pieces of at most pi/2.

        Pieces keep every segment's sweep below 2 pi, which ``Segment.nearest`` needs.
        """
        if abs(sweep) * radius <= TINY:
            return
        pieces = max(1, math.ceil(abs(sweep) / (math.pi / 2) - 1e-9))
        for _ in range(pieces):
            self.moves.append(("arc", radius, sweep / pieces))
            self._go(radius * abs(sweep) / pieces, math.copysign(1.0 / radius, sweep))

    def arcs(self, moves: list[tuple]) -> None:
        """``("arc", radius, sweep)`` moves (a ramped turn): :meth:`arc` of each."""
        for _, radius, sweep in moves:
            if abs(sweep) <= math.pi / 2:   # one piece: arc()'s split, without its ceil
                if abs(sweep) * radius > TINY:
                    self.moves.append(("arc", radius, sweep))
                    self._go(radius * abs(sweep), math.copysign(1.0 / radius, sweep))
            else:
                self.arc(radius, sweep)

    def turn_toward(self, tx: float, ty: float, radius: float, ramp: float = 0.0,
                    ramp_in: bool = True) -> None:
        """Turn at ``radius`` until heading straight at (tx, ty) (no-op if already).

        ``ramp`` > 0: ramped in (unless not ``ramp_in``) and out over ``ramp`` m
        (:meth:`_ramped_toward`) where the turn is long enough, else the plain arc.
        """
        dx, dy = tx - self.x, ty - self.y
        if math.hypot(dx, dy) <= TINY:
            return
        cross = math.cos(self.psi) * dy - math.sin(self.psi) * dx
        if abs(cross) <= 1e-9 * math.hypot(dx, dy) and \
                math.cos(self.psi) * dx + math.sin(self.psi) * dy > 0:
            return  # already heading at the target
        side = 1.0 if cross > 0 else -1.0
        cx = self.x - side * radius * math.sin(self.psi)
        cy = self.y + side * radius * math.cos(self.psi)
        if math.hypot(tx - cx, ty - cy) <= radius * (1 + 1e-9):
            side = -side  # inside this turn circle: the other circle contains it not
            cx = self.x - side * radius * math.sin(self.psi)
            cy = self.y + side * radius * math.cos(self.psi)
        if ramp > 0.0 and self._ramped_toward(tx, ty, radius, side, ramp, ramp_in):
            return
        dc = math.hypot(tx - cx, ty - cy)
        theta = math.atan2(ty - cy, tx - cx) + side * math.asin(min(1.0, radius / dc))
        sweep = ((theta - self.psi) * side) % TWO_PI
        if sweep > TWO_PI - 1e-9:
            sweep = 0.0
        self.arc(radius, side * sweep)

    def _ramped_toward(self, tx: float, ty: float, radius: float, side: float,
                       ramp: float, ramp_in: bool) -> bool:
        """:meth:`turn_toward` as ramp in, arc, ramp out (``core.clothoid.turn_moves``).

        The ramp in puts the circle's centre at (along, side across) from the pose
        (``transition_offsets``); the ramp out, its mirror, ends on a line ``across``
        from the centre, ``along`` past its foot: the line to the target is the tangent
        to the circle of radius ``across``. Without ``ramp_in`` (a replan starts on a
        curve of the route it replaces: a ramp from straight flight there would turn
        late, 554 m beyond f16_route's first leg on JSBSim) the arc starts at once,
        ramped out only. False (nothing flown) when the turn is shorter than its ramps
        or the target is too close for the ramp out.
        """
        along, across, turn = transition_offsets(radius, ramp)
        c, s = math.cos(self.psi), math.sin(self.psi)
        ahead, off = (along, across) if ramp_in else (0.0, radius)
        cx = self.x + ahead * c - side * off * s
        cy = self.y + ahead * s + side * off * c
        dc = math.hypot(tx - cx, ty - cy)
        if dc <= across * (1 + 1e-9) or math.sqrt(dc * dc - across * across) <= along:
            return False
        theta = math.atan2(ty - cy, tx - cx) + side * math.asin(across / dc)
        sweep = ((theta - self.psi) * side) % TWO_PI
        ramps = 2.0 if ramp_in else 1.0
        if sweep < ramps * turn or sweep > TWO_PI - 1e-9:
            return False
        if ramp_in:
            self.arcs(turn_moves(radius, side * sweep, ramp))
        else:
            out = transition_moves(radius, ramp, side)[::-1]
            self.arcs([("arc", radius, side * (sweep - turn))] + out)
        return True

    def loop(self, radius: float, turns: int, side: float) -> None:
        """``turns`` full circles of ``radius`` on ``side`` (+1 left), back to the pose."""
        for _ in range(turns):
            self.arc(radius, side * TWO_PI)

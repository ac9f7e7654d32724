"""Curvature ramps on planned turns: Dubins CSC paths whose turns ramp in and out.

A planned turn (core.turnaround) is a Dubins path: straights and arcs at the plan radius
rho, with a curvature step at every junction. With a roll lag the step is not flown: the
bank reaches the arc's within about 3 tau, and since the turn rate goes with tan(bank),
near the bank limit it gets there far later than the bank does (route_sharp at rho =
1.31 R_min, 0.5 s lag: the bank reaches 63 % of 77 deg in one tau but the turn rate only
26 %; the aircraft swung 20 m outside the approach arc, all of it beyond the next leg).
A clothoid ramp of ``transition`` m asks for the curvature progressively, as the route
fillets' and the race-tracks' do (core.clothoid).

Geometry (the continuous-curvature turns of Fraichard & Scheuer, 2004): a turn that
ramps in over L from a straight, follows the circle of radius rho and ramps out to a
straight has both straights at ``across`` from the circle's centre and starts ``along``
before the centre's foot on its straight (``transition_offsets``). So its straights are
the tangents of a plain arc of radius ``across`` about the same centre, and the ramped
turn begins ``along`` before and ends ``along`` after that arc. A CSC Dubins path planned
at radius ``across`` from the start advanced by ``along`` to the end moved back by
``along`` becomes, turn by turn, the ramped path between the same poses. A turn too small
for two ramps and an arc (``|sweep| <= L / rho``) is the route fillets' pair of shorter
ramps (``fillet_moves``) between the same two straights, which eats its own length of
them. CCC words (no straight between the turns) are not ramped.

An aircraft already in a turn (its bank near the plan's) starts on the ramped path as if
its entry ramp had been flown: the plan is made from the virtual start of that ramp, and
the first turn must be in the bank's direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liepc_guidance.core.clothoid import TRANSITION_STEPS, fillet_moves, transition_offsets

Pose = tuple[float, float, float]
"""Planar pose (x m, y m, course rad)."""

_EPS = 1e-9
"""m (and normalised lengths): a move shorter than this is no move."""


@dataclass(frozen=True)
class Ramps:
    """Curvature ramps of the plans: the arcs' radius, the ramp length and the start.

    Attributes:
        rho: radius of the arcs flown (the plan radius), m.
        transition: length of a ramp, m (> 0).
        start_side: +1 / -1 when the plan starts in a left / right turn at the plan's
            curvature (its entry ramp counts as flown), 0 when it starts wings level.
    """

    rho: float
    transition: float
    start_side: float = 0.0

    @property
    def offsets(self) -> tuple[float, float, float]:
        """(along, across, turn) of a ramp into the plan circle (``transition_offsets``)."""
        return transition_offsets(self.rho, self.transition)

    @property
    def plan_radius(self) -> float:
        """The radius the Dubins words are planned at (``across``), m."""
        return self.offsets[1]

    def virtual_start(self, pose: Pose) -> Pose:
        """The pose the Dubins words start from, for a plan flown from ``pose``.

        Wings level: ``pose`` advanced by ``along``. In a turn: the pose the entry ramp
        would have started from (behind ``pose``), advanced by ``along``: the point of the
        circle of radius ``across`` about the turn's centre with that pose's course.
        """
        along, across, turn = self.offsets
        x, y, psi = pose
        if self.start_side == 0.0:
            return (x + along * math.cos(psi), y + along * math.sin(psi), psi)
        s = self.start_side
        cx, cy = x - s * self.rho * math.sin(psi), y + s * self.rho * math.cos(psi)
        psi_v = psi - s * turn
        return (cx + s * across * math.sin(psi_v), cy - s * across * math.cos(psi_v), psi_v)

    def virtual_end(self, pose: Pose) -> Pose:
        """The pose the Dubins words end at, for a plan ending (wings level) at ``pose``."""
        along = self.offsets[0]
        x, y, psi = pose
        return (x - along * math.cos(psi), y - along * math.sin(psi), psi)

    def length(self, word: str, lengths: tuple[float, float, float]) -> float | None:
        """Length of :meth:`moves` (m), or None when the word cannot be ramped (cheap)."""
        shape = self._shape(word, lengths)
        if shape is None:
            return None
        lines, turns = shape
        return sum(lines) + sum(length for _, length, _ in turns)

    def moves(self, word: str, lengths: tuple[float, float, float]) -> list[tuple] | None:
        """The ramped moves of a Dubins word planned at :attr:`plan_radius`, or None.

        None when the word cannot be ramped: a CCC word, a straight too short for the
        ramps of its turns, or (starting in a turn) a first turn not in the bank's
        direction or too small to have flown a full entry ramp.
        """
        shape = self._shape(word, lengths)
        if shape is None:
            return None
        lines, turns = shape
        out: list[tuple] = []
        for k, line in enumerate(lines):
            if line > _EPS:
                out.append(("line", line))
            if k < 2 and turns[k][0] != 0.0:
                moves = fillet_moves(self.rho, turns[k][0], self.transition)[0]
                if k == 0 and self.start_side != 0.0:
                    moves = moves[TRANSITION_STEPS:]  # its entry ramp is the one flown
                out.extend(moves)
        return out

    def _shape(self, word: str, lengths: tuple[float, float, float]) -> tuple | None:
        """(straights, turns) of the ramped word, or None (see :meth:`moves`).

        ``straights``: the three straights' lengths (before, between and after the
        turns), m; ``turns``: (signed sweep rad, length m, full ramps) of each turn.
        """
        if word[1] != "S":
            return None
        along, across, _ = self.offsets
        turns, eaten = [], []
        for letter, length in ((word[0], lengths[0]), (word[2], lengths[2])):
            sweep = 0.0 if length <= _EPS else (length if letter == "L" else -length)
            turn, side = self._turn(sweep, along, across)
            turns.append(turn)
            eaten.append(side)
        if self.start_side != 0.0:
            sweep, length, full = turns[0]
            if not full or math.copysign(1.0, sweep) != self.start_side:
                return None
            turns[0] = (sweep, length - self.transition, full)  # its entry ramp is flown
        lines = (along - eaten[0], lengths[1] * across - eaten[0] - eaten[1],
                 along - eaten[1])
        if min(lines) < -_EPS:
            return None
        return tuple(max(line, 0.0) for line in lines), turns

    def _turn(self, sweep: float, along: float,
              across: float) -> tuple[tuple[float, float, bool], float]:
        """((sweep, length m, full ramps), straight eaten on each side m) of one turn.

        The straight eaten is measured from the tangent points of the plain arc of radius
        ``across``: ``along`` for a turn with full ramps (ramp, arc, ramp: ``L + rho
        |sweep|`` long), the route fillet's tangent length less the plain arc's for a
        smaller one (two ramps of ``sqrt(|sweep| rho L)``, ``fillet_moves``).
        """
        if sweep == 0.0:
            return (0.0, 0.0, False), 0.0
        if self.transition < self.rho * abs(sweep):
            return (sweep, self.transition + self.rho * abs(sweep), True), along
        ramp = math.sqrt(abs(sweep) * self.rho * self.transition)
        radius = self.rho * self.transition / ramp
        a, c, _ = transition_offsets(radius, ramp)
        half = abs(sweep) / 2.0
        return (sweep, 2.0 * ramp, False), a + c * math.tan(half) - across * math.tan(half)


"""Integral trim of a loiter's cross-track error (beyond the paper).

Lu's law has no integral: a turn the airframe flies differently from its model (in
turbulence the c172x turns ~4 % faster than ``g tan(bank) / V`` at its true bank, its
airspeed sagging in the gusts) needs a standing cross-track error to ask for the bank it
really needs. :class:`LoiterTrim` integrates the aircraft's signed lateral error from the
pattern once it is captured and moves the law's reference point sideways against it by
``-(1/T) integral e dt``: the law's own error then carries the standing part, and the
aircraft's mean error goes to zero. A proportional share ``-gain * e`` (0.2 s low-passed)
stiffens the cross-track loop at the 20-50 s periods where turbulence left most of the
c172x's error (docs/GUIDANCE.md). The reference's curvature and feed-forward bank are
unchanged (the shift is a few metres on a circle of hundreds).

The integral may reach ``integral_limit`` (beyond the shift's ``limit``): the stock JSBSim
f16 flies its right turns 1.3 deg of bank short of the command (its flaperons), which
needs a standing shift of about 22 m; with the integral capped at 10 m it held a 12 m
error (docs/GUIDANCE.md, "Right-hand circles"). The shift's limit is 15 m: with 10 m the
proportional share saturated on that circle and the error went back past the 20 m
capture band after the f16 first came within 5 m of it from outside.

The integral steps only in the steady turn: while the estimated bank is within
``steady_bank`` of the pattern's feed-forward bank ``atan(V^2 kappa / g)`` at the nearest
point (:func:`pattern_error`). A join's arrival is not a standing error: the c172x's
loiter_outside join ends crossing its circle at -45 deg of bank (an S entry onto a 15 deg
circle), overshoots 15 m, and the integral wound to -2.2 m in it, where the law's own
standing error was -0.06 m; with the proportional share the integral closes at
``1 / (T (1 + gain))``, so that unwound over ~80 s (docs/GUIDANCE.md, branch c172trim16).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liepc_guidance.core.references import SegmentPath


def signed_cross_track(path: SegmentPath, x: float, y: float) -> float:
    """Lateral distance of (x, y) from ``path``, m, positive to the left of its direction."""
    return pattern_error(path, x, y, 1.0, 1.0)[0]


def pattern_error(path: SegmentPath, x: float, y: float, speed: float,
                  gravity: float) -> tuple[float, float]:
    """(signed lateral error, m, left positive; feed-forward bank, rad) at the nearest point.

    The bank is the no-wind one, ``atan(speed^2 kappa / gravity)`` (speed m/s, gravity
    m/s^2): the ground speed in it (tried, the raw or the references' 1 s wind) follows the
    gusts and held the c172x's turbulence integral off half the time (docs/GUIDANCE.md).
    """
    s, _ = path.nearest(x, y)
    p = path.pose(s)
    error = (y - p.y) * math.cos(p.psi) - (x - p.x) * math.sin(p.psi)
    return error, math.atan(speed * speed * p.kappa / gravity)


@dataclass
class LoiterTrim:
    """Integral of the loiter's lateral error as a sideways shift of the reference, m.

    Attributes:
        time: integral time T, s (offset = -(1/T) integral e dt); 0 = off.
        gain: proportional share, m of shift per m of low-passed error (a stiffer
            cross-track loop than the law's own, without a stiffer heading loop).
        lowpass: time constant of the error in the proportional share, s.
        band: the error is integrated only while it is within this band, m (after
            capture; a join's or a gust's large error must not wind the trim up).
        arm: the trim starts once the error has first come within this, m: an arrival
            from 20 m out is not pushed on by the proportional share (the f16 from
            outside: 10 m of shift towards the centre, 21 m of undershoot).
        limit: largest shift, m, unless the integral alone is larger (then the shift is
            bounded by the integral's size: the proportional share cannot push beyond it).
        integral_limit: largest integral, m (the standing part of the shift).
        steady_bank: the integral steps only while the estimated bank is within this of
            the pattern's feed-forward bank, rad (``update``'s ``steady``; module doc).
        offset: the current shift of the reference to the left of the path, m.
    """

    time: float
    band: float = 20.0
    limit: float = 15.0
    integral_limit: float = 40.0
    gain: float = 0.0
    lowpass: float = 0.2
    arm: float = 5.0
    steady_bank: float = math.radians(3.0)
    offset: float = 0.0
    integral: float = 0.0
    filtered: float = 0.0
    armed: bool = False

    def __post_init__(self) -> None:
        """Reject values without meaning."""
        for name in ("time", "band", "limit", "integral_limit", "gain", "arm", "steady_bank"):
            value = getattr(self, name)
            if not (value >= 0.0 and math.isfinite(value)):
                raise ValueError(f"loiter trim {name}={value!r} must be >= 0")
        if not (self.lowpass > 0.0 and math.isfinite(self.lowpass)):
            raise ValueError(f"loiter trim lowpass={self.lowpass!r} must be > 0")

    def reset(self) -> None:
        """A new leg: no trim."""
        self.offset = self.integral = self.filtered = 0.0
        self.armed = False

    def update(self, dt: float, error: float, saturated: float = 0.0,
               steady: bool = True) -> float:
        """The new shift after ``dt`` s at lateral ``error`` (m, left positive).

        ``-(1/T) integral e dt`` (bounded by ``integral_limit``) ``- gain *
        e_lowpassed``, the sum bounded by the larger of ``limit`` and the integral's size;
        0 until the error has come within ``arm``. ``saturated``: +1 / -1 while the bank
        sent is at the limit to the left / right (``BankCommand.saturated``), 0 else; a
        shift to the left asks for more left bank, so on a saturated side neither the
        integral grows nor the proportional share pushes beyond it (anti-windup: on a
        circle flown at the limit, the f16's R = 1000 m against R_min 988 m, the wound-up
        shift held the bank at the limit through the aircraft's overshoots). ``steady``:
        the aircraft is in the pattern's steady turn (``steady_turn``); else the integral
        holds (the proportional share still acts).
        """
        self.armed = self.armed or abs(error) < self.arm
        if not self.armed:
            return self.offset
        if self.time > 0.0 and dt > 0.0 and abs(error) <= self.band:
            step = -error * dt / self.time
            if step * saturated > 0.0 or not steady:
                step = 0.0   # no bank left that way, or a transient: no wind-up
            self.integral = min(max(self.integral + step,
                                    -self.integral_limit), self.integral_limit)
            k = 1.0 - math.exp(-dt / self.lowpass)
            self.filtered += k * (error - self.filtered)
            offset = self.integral - self.gain * self.filtered
            if (offset - self.integral) * saturated > 0.0:
                offset = self.integral   # nor a proportional push the bank cannot follow
            bound = max(self.limit, abs(self.integral))
            self.offset = min(max(offset, -bound), bound)
        return self.offset

    def steady_turn(self, bank: float, feed_forward: float) -> bool:
        """Whether the estimated ``bank`` is within ``steady_bank`` of ``feed_forward`` (rad)."""
        return abs(bank - feed_forward) <= self.steady_bank

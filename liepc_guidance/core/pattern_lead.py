"""The law's lag lead on a loiter's pattern, after the join (beyond the paper).

The law is evaluated at the led state ``x + tau x'`` (``core.estimation``), tau the
airframe's roll time constant. On a loiter's pattern the cross-track trim's proportional
share (``core.loiter_trim``) stiffens the cross-track loop without damping it, and the
airframe's roll and turn lag left after the lead closes that loop into a 4-5 s swing
(docs/GUIDANCE.md, "Why the share swings"). :class:`PatternLead` leads the law by
``factor`` times tau on the pattern, ramped in linearly over ``ramp`` s from the join's end
(a step of the led state there threw the c172x's loiter_outside arrival 15 m off its
circle and back), and not during the join, whose planning assumes the plain lead (the
f16's captures 21.3 -> 32.1 s with 1.3 tau through its joins; branch c172trim16).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class PatternLead:
    """Lead on a loiter's pattern, in units of the law's lag lead.

    Attributes:
        factor: the lead on the pattern / the law's lead (1 = the same, none added).
        ramp: seconds from the join's end to the full factor (0 = at once).
    """

    factor: float = 1.0
    ramp: float = 15.0
    _since: float | None = None

    def __post_init__(self) -> None:
        """Reject values without meaning."""
        if not (self.factor > 0.0 and math.isfinite(self.factor)):
            raise ValueError(f"pattern lead factor={self.factor!r} must be > 0")
        if not (self.ramp >= 0.0 and math.isfinite(self.ramp)):
            raise ValueError(f"pattern lead ramp={self.ramp!r} must be >= 0")

    def reset(self) -> None:
        """A new leg: not on a pattern yet."""
        self._since = None

    def lead(self, base: float, t: float, on_pattern: bool) -> float:
        """The lead at time ``t`` (s) for the law's ``base`` lead (s).

        ``on_pattern``: the leg is a loiter whose join is flown; the ramp starts at the
        first such ``t`` of the leg.
        """
        if self.factor == 1.0 or not on_pattern:
            return base
        if self._since is None:
            self._since = t
        share = 1.0 if self.ramp <= 0.0 else min(1.0, max(0.0, (t - self._since) / self.ramp))
        return base * (1.0 + (self.factor - 1.0) * share)

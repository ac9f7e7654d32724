"""Bank trim of a loiter: the bank an airframe flies short of its command (beyond the paper).

The stock JSBSim f16 flies its right turns about 1.3 deg of bank short of the command: its
inner loop's bank integral saturates (0.05 of aileron) where the right circle needs 0.08
against the flaperons' lift loss, and the rest is a standing bank error (docs/GUIDANCE.md,
"Right-hand circles"). The law asks for that bank only through a standing cross-track
error, 12 m, which the cross-track trim (:mod:`liepc_guidance.core.loiter_trim`) removes
by a 25 m shift of the reference, built over a minute at its 20 s integral time.

:class:`BankTrim` sees the deficit directly in the odometry: on a steady turn the course
rate ``psi'`` says which bank the airframe flies, ``atan(V psi' / g)`` (the model's g,
``turn_rate_factor`` included), while the bank estimate (the roll lag of the law's
commands, :class:`~liepc_guidance.core.estimation.BankEstimate`) says which bank the law
believes it flies. The bank sent is the law's scaled by ``1 + ratio``, and the ratio is
integrated with time constant ``time`` from the relative difference,
``ratio' = (phi_estimate - phi_flown) / (phi_estimate * time)``, so that the airframe flies
what the law believes. Both banks are low-passed alike (``rate_time``) and the ratio is
updated only while the estimate is steady (not rolling, for ``settle`` s), beyond
``min_bank``, not at the bank limit (a clipped command would wind it up), and from when the
cross-track trim has armed (the arrival's last roll onto the pattern is not a steady turn).
A ratio, not an offset: on a pattern's straights the trim sends nothing, and a race-track's
arcs (one turn direction) share it; a figure-8's two directions get their mean.
It runs on loiter legs after the join (``core.loiter_entry.follow_loiter``) and is reset
with every loiter leg; off (``time`` 0) unless the airframe file sets ``bank_trim_time``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import wrap_angle


@dataclass
class BankTrim:
    """Scale ``1 + ratio`` of the bank sent on a loiter, estimated from the course rate.

    Attributes:
        time: time constant of the ratio's integral, s (> 0).
        limit: largest |ratio| (a 5 deg deficit at 50 deg of bank is 0.1).
        rate_time: low-pass time constant of the flown and the estimated bank, s (the
            course rate of the odometry is differenced over one update).
        steady: the ratio is updated only while the estimated bank is within this of the
            command and of its own low-passed value, rad (a roll's lag is not a deficit).
        min_bank: and while the low-passed estimate is beyond this, rad.
        settle: and once all that has held for this long, s (the airframe's roll is
            not the model's first-order lag: the f16 rolled 10 deg onto its left circle
            faster, and the turn rate 4 s after showed 1.6 deg more bank than the lag).
        ratio: the current ratio; ``active``: it applies to the commands sent, from its
            first update on the leg until the next leg starts (also to a hold after the
            mission's last loiter: the hold's command stays continuous; scaling only the
            command right after an update, tried, stepped it by 1.5 deg at the
            f16_loiter_cw mission end, bank-rate RMS 3.12 -> 3.24 deg/s).
    """

    time: float
    limit: float = 0.1
    rate_time: float = 1.0
    steady: float = math.radians(1.0)
    min_bank: float = math.radians(10.0)
    settle: float = 4.0
    ratio: float = 0.0
    active: bool = False
    _psi: float | None = None
    _flown: float = 0.0
    _estimated: float = 0.0
    _steady_for: float = 0.0

    def __post_init__(self) -> None:
        """Reject values without meaning."""
        for name in ("time", "limit", "rate_time", "steady", "min_bank", "settle"):
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"bank trim {name}={value!r} must be > 0")

    def reset(self) -> None:
        """A new leg: no trim, no history."""
        self.ratio = 0.0
        self.active = False
        self._psi = None
        self._steady_for = 0.0

    def update(self, dt: float, psi: float, bank: float, command: float,
               params: ModelParams, bank_max: float) -> float:
        """Take the heading ``psi`` (rad) after ``dt`` s, the estimated ``bank`` (rad).

        ``command``: the law's last bank command (rad; the estimate rolls towards it);
        ``params``: the model (V and its g); ``bank_max``: the command bound, rad.
        Returns the ratio, which applies to the commands from now on (:meth:`apply`).
        """
        self.active = True
        last, self._psi = self._psi, psi
        if last is None or not dt > 0.0:
            self._flown = self._estimated = bank
            return self.ratio
        rate = wrap_angle(psi - last) / dt
        flown = math.atan(params.speed * rate / params.gravity)
        k = 1.0 - math.exp(-dt / self.rate_time)
        self._flown += k * (flown - self._flown)
        self._estimated += k * (bank - self._estimated)
        est = self._estimated
        sent = abs(bank * (1.0 + self.ratio))
        steady = (abs(command - bank) < self.steady and abs(bank - est) < self.steady
                  and abs(est) > self.min_bank and sent < bank_max)
        self._steady_for = self._steady_for + dt if steady else 0.0
        if self._steady_for >= self.settle:
            step = (est - self._flown) / est * dt / self.time
            self.ratio = min(max(self.ratio + step, -self.limit), self.limit)
        return self.ratio

    def apply(self, bank: float, bank_max: float) -> float:
        """The bank to send for the law's ``bank`` (rad): scaled while active, bounded."""
        if not self.active:
            return bank
        return min(max(bank * (1.0 + self.ratio), -bank_max), bank_max)

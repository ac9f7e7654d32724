"""The bank that is sent for the law's bank command (beyond the paper, issue 13).

Either the airframe's roll-rate limit (``FlyableParams.bank_rate_max``: no more than the
airframe can roll), or, without one, the roll rate of the airframe's known roll lag
(``FlyableParams.lag_rate_factor``: ``bank_max / tau``, the rate at which a lagging
airframe starts rolling from level for a full-bank command), or, on an aircraft that
rolls at once, the virtual roll lag (``FlyableParams.command_lag``): the law's bank
passes a first-order lag of tan(bank), the mean of the lag over the update is sent, and
``command_rate_max`` clips what is sent. The guidance flies that lag as the airframe's
known roll lag (its lead cancels it exactly in the heading), so the bank steps at the
curvature steps of planned paths are sent as a smooth roll. The bank estimate is always
fed what was sent (the prediction's lead starts from the bank the airframe was asked
for). On loiters the bank trim (``FlyableParams.bank_trim_time``, core/bank_trim.py)
scales what is sent by the airframe's estimated bank deficit; the estimate still gets the
law's bank (what the airframe is meant to fly). Angles in rad, times in s.
"""

from __future__ import annotations

import math

from liepc_guidance.core.bank_trim import BankTrim
from liepc_guidance.core.estimation import BankEstimate
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.types import FlyableParams

SATURATION_BAND = math.radians(0.1)
"""A bank sent within this of the bank limit counts as at the limit, rad (the law's clip
sends the limit itself; the rate limit may leave it a hair below)."""


class BankCommand:
    """The bank sent, rad, and the bank estimate it keeps in step with what was sent."""

    def __init__(self, estimate: BankEstimate, fly: FlyableParams, shaping: bool,
                 bank_max: float) -> None:
        """Send through ``estimate``, the guidance's bank estimate, as ``fly`` says.

        ``estimate`` is the virtual lag's filter when ``shaping``. ``fly.bank_rate_max``:
        the airframe's roll-rate limit, rad/s (0: none); ``fly.command_rate_max``: the
        virtual lag's; without an airframe limit and with a real roll lag
        (``estimate.tau`` > 0, not the virtual one) the limit is
        ``fly.lag_rate_factor * bank_max / estimate.tau`` (``bank_max`` in rad).
        """
        self.estimate = estimate
        self.rate_max = fly.bank_rate_max
        self.shaping = shaping
        self.shaped_rate_max = fly.command_rate_max
        self.lag_rate = 0.0 if shaping else fly.lag_rate_factor * bank_max  # rad
        self.sent = False  # no command yet: the first one is not rate-limited (bank unknown)
        self.bank_max = bank_max
        self.trim = BankTrim(fly.bank_trim_time) if fly.bank_trim_time > 0.0 else None
        self._last = 0.0   # the virtual lag's last bank sent

    @property
    def rate(self) -> float:
        """The bank command rate limit in use, rad/s (0: none; the virtual lag's apart).

        The airframe's own limit, else the roll lag's (the current ``estimate.tau``: an
        online estimate of the lag moves it).
        """
        if self.rate_max > 0.0:
            return self.rate_max
        tau = self.estimate.tau
        return self.lag_rate / tau if self.lag_rate > 0.0 and tau > 0.0 else 0.0

    def send(self, bank: float, dt: float) -> float:
        """The bank to send for the law's ``bank``, ``dt`` s after the last command."""
        if self.shaping and math.isfinite(bank):
            bank = self._shape(bank, dt)
        else:
            rate = self.rate
            if rate > 0.0 and dt > 0.0 and math.isfinite(bank) and self.sent:
                last = self.estimate.command
                bank = last + min(max(bank - last, -rate * dt), rate * dt)
            self.estimate.set_command(bank)
        self.sent = True
        return bank if self.trim is None else self.trim.apply(bank, self.bank_max)

    def saturated(self) -> float:
        """+1 / -1 when the last bank sent is at the limit to the left / right, else 0.

        Paper sign; the bank trim's scaling included: no bank is left on that side.
        """
        sent = self.estimate.command
        if not math.isfinite(sent):
            return 0.0
        if self.trim is not None:
            sent = self.trim.apply(sent, self.bank_max)
        if abs(sent) < self.bank_max - SATURATION_BAND:
            return 0.0
        return math.copysign(1.0, sent)

    def update_trim(self, dt: float, psi: float, params: ModelParams) -> None:
        """The bank trim's step on a loiter (``core.bank_trim``): heading ``psi``, rad."""
        if self.trim is not None:
            est = self.estimate
            self.trim.update(dt, psi, est.modelled, est.command, params, self.bank_max)

    def new_leg(self) -> None:
        """A leg starts: the bank trim (a loiter's own) starts again from none."""
        if self.trim is not None:
            self.trim.reset()

    def _shape(self, bank: float, dt: float) -> float:
        """The virtual lag's mean over ``dt`` s for the law's ``bank``.

        The bank estimate is the filter (the plant rolls at once); the first command
        starts it. A rate limit on top clips what is sent, and the filter restarts there.
        """
        est = self.estimate
        est.set_command(bank)
        if not self.sent:
            est.bank = bank
            self._last = bank
        sent = est.mean(dt)
        rate = self.shaped_rate_max
        # Clipped only beyond the limit: ``_last + (sent - _last)`` is not ``sent`` in
        # every rounding, and a restart there (the filter set to its mean) was a bank
        # step from the last bit: 2.3e-3 rad for 1e-10 rad of heading (branch reversals12).
        if rate > 0.0 and dt > 0.0 and abs(sent - self._last) > rate * dt:
            sent = self._last + math.copysign(rate * dt, sent - self._last)
            est.bank = sent
        self._last = sent
        return sent

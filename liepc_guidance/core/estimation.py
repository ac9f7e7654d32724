"""What the guidance knows between odometry samples: bank estimate, state filter, lead.

Beyond the paper (issue 13), all optional (:class:`~liepc_guidance.core.types.FlyableParams`):

* :class:`BankEstimate` -- the airframe's bank; with a known
  first-order roll time constant ``tau`` it follows from the commands sent:
  ``phi' = (phi_c - phi) / tau``, integrated exactly over each held command. When the
  odometry measures the bank (its attitude), :meth:`BankEstimate.correct` pulls the
  estimate towards it with a time constant (``FlyableParams.bank_measurement_time``), a
  complementary filter: the commands' model between samples, the measurement's level.
* :func:`lead_state` -- the *equivalent lead* for that lag. For a linear plant
  ``x' = A x + B phi`` with ``phi' = (u - phi) / tau``, the led state
  ``z = x + tau x'`` obeys ``z' = A z + B u`` exactly: the lag disappears from the
  dynamics seen by the law, whatever the law. The kinematic model is linear enough
  about a trajectory for this to hold to first order, so the law is evaluated at
  ``z = x + tau f(x, phi_hat)`` (the model's own velocity and turn rate with the
  estimated bank) and its reference at ``t + tau``.
* :class:`RollLagEstimator` -- the roll time constant itself, online, from the odometry:
  a bank of first-order roll models (one per candidate tau) is driven by the commands
  sent; each predicts the heading through ``psi' = g tan(phi) / V`` and is pulled towards
  the measured heading with time constant ``correction_time``; the candidate whose
  prediction errors are smallest (exponentially forgotten over ``memory`` s) is the
  estimate, once the commands have excited the roll response enough.
* :class:`StateFilter` -- a complementary filter on the measured pose: predicted with the
  measured ground velocity (position), the estimated bank (heading) and the commanded
  flight-path-angle rate, corrected towards the measurement with time constant ``T``.
  With an exact model the estimate follows the true state with no lag; measurement noise
  is low-passed (white noise of standard deviation sigma leaves about
  ``sigma sqrt(dt / (2 T))``).
"""

from __future__ import annotations

import math

import numpy as np

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.references import wrap_angle
from liepc_guidance.core.types import as_floats


class BankEstimate:
    """Bank angle of a first-order roll response to the commands sent (paper sign, rad).

    ``tan_space``: the lag acts on tan(bank), the turn rate's own variable (the virtual
    lag of :attr:`FlyableParams.command_lag`: then the heading the model predicts with
    :func:`lead_state` follows the led law exactly, whatever the bank).

    ``bank`` is the estimate (corrected by a measured bank, :meth:`correct`), ``modelled``
    the commands' first-order model alone (the same until a measurement corrects it): the
    bank trim (core.bank_trim) compares the bank the law believes it asked for with the
    one flown, which a measurement must not fold in.
    """

    def __init__(self, tau: float, tan_space: bool = False) -> None:
        """``tau`` is the roll time constant, s (0 = the bank follows the command at once)."""
        if tau < 0:
            raise ValueError(f"roll time constant must be >= 0, got {tau}")
        self.tau = tau
        self.bank = 0.0
        self.command = 0.0
        self._to, self._from = (math.tan, math.atan) if tan_space else (_same, _same)
        self._decay_key, self._decay_value = (math.nan, math.nan), math.nan
        self._modelled: float | None = None  # the commands' model, once corrected
        self._gain_key, self._gain_value = (math.nan, math.nan), math.nan

    @property
    def modelled(self) -> float:
        """The bank of the commands' first-order model alone, rad (no measurement)."""
        return self.bank if self._modelled is None else self._modelled

    def correct(self, measured: float, dt: float, time: float) -> None:
        """Pull the estimate towards the ``measured`` bank (rad) over ``dt`` s.

        First order with time constant ``time`` s (0 = take the measurement); the
        gain ``1 - exp(-dt / time)`` is kept for the last dt (the control period).
        """
        if self._modelled is None:
            self._modelled = self.bank
        if time == 0.0:
            self.bank = measured
            return
        if dt != self._gain_key[0] or time != self._gain_key[1]:
            self._gain_key, self._gain_value = (dt, time), 1.0 - math.exp(-dt / time)
        self.bank += self._gain_value * (measured - self.bank)

    def _decay(self, dt: float) -> float:
        """exp(-dt / tau), kept for the last dt and tau (the same every step)."""
        if dt != self._decay_key[0] or self.tau != self._decay_key[1]:
            self._decay_key, self._decay_value = (dt, self.tau), math.exp(-dt / self.tau)
        return self._decay_value

    def advance(self, dt: float) -> float:
        """Bank after holding the last command for ``dt`` s; returns the mean bank over it."""
        if dt <= 0.0:
            return self.bank
        if self.tau == 0.0:
            self.bank = self.command
            if self._modelled is not None:
                self._modelled = self.command
            return self.bank
        start, command = self._to(self.bank), self._to(self.command)
        decay = self._decay(dt)
        self.bank = self._from(command + (start - command) * decay)
        if self._modelled is not None:
            self._modelled = self._from(command + (self._to(self._modelled) - command) * decay)
        # Mean of the exponential approach over the interval (for the heading prediction).
        return self._from(command + (start - command) * self.tau * (1.0 - decay) / dt)

    def mean(self, dt: float) -> float:
        """Mean bank over the next ``dt`` s under the command set (the state unchanged)."""
        if dt <= 0.0 or self.tau == 0.0:
            return self.command
        start, command = self._to(self.bank), self._to(self.command)
        decay = self._decay(dt)
        return self._from(command + (start - command) * self.tau * (1.0 - decay) / dt)

    def set_command(self, bank: float) -> None:
        """The command sent now (held until the next :meth:`advance`)."""
        self.command = bank


def _same(value: float) -> float:
    return value


def lead_state(full: np.ndarray, params: ModelParams, bank: float, tau: float) -> np.ndarray:
    """Led state of [x, y, z, psi, gamma]: ``x + tau f(x, bank)`` along the turn.

    To first order in tau this is ``z = x + tau x'`` (see module docstring); the
    horizontal position follows the arc flown at the estimated bank instead of its
    tangent, so that on a steady turn the led state stays on the turn circle (the
    tangent would put it ``(V tau)^2 / 2R`` outside: 3 m for a c172x on R = 400 m,
    30 m for an f16 on R = 1500 m, a standing error).
    """
    return np.array(lead_values(as_floats(full, 5), params, bank, tau))


def lead_values(full: list[float], params: ModelParams, bank: float,
                tau: float) -> list[float]:
    """:func:`lead_state` of plain floats, as plain floats."""
    x, y, z, psi, gamma = full[:5]
    v = params.speed
    turn = tau * params.gravity / v * math.tan(bank)  # heading change over tau, rad
    # Mean direction of the arc and its chord factor sin(d/2)/(d/2) (1 for a straight).
    chord = 1.0 if abs(turn) < 1e-9 else math.sin(turn / 2.0) / (turn / 2.0)
    mean = psi + turn / 2.0
    return [x + tau * (v * chord * math.cos(mean) + params.wind[0]),
            y + tau * (v * chord * math.sin(mean) + params.wind[1]),
            z + tau * v * gamma,
            psi + turn,
            gamma]


ROLL_LAG_CANDIDATES = tuple(round(0.25 * 1.15 ** k, 3) for k in range(20))
"""Candidate roll time constants of :class:`RollLagEstimator`, s (0.25 .. 3.5, +15 %)."""


class RollLagEstimator:
    """Roll time constant (bank command -> turn rate) estimated online (module docstring).

    ``estimate`` is the prior (the airframe file's value) until the bank commands have
    changed by ``min_excitation`` rad in total and the best candidate's error is below
    ``margin`` times the prior's; then the best candidate.
    """

    def __init__(self, prior: float, candidates: tuple[float, ...] = ROLL_LAG_CANDIDATES,
                 correction_time: float = 3.0, memory: float = 60.0,
                 min_excitation: float = 1.0, margin: float = 0.8) -> None:
        """``prior`` s (>= 0) is included among the candidates."""
        if prior < 0 or correction_time <= 0 or memory <= 0:
            raise ValueError("roll lag estimator: prior >= 0, times > 0")
        self.taus = tuple(sorted({float(prior), *candidates}))
        self.prior = float(prior)
        self._prior_index = self.taus.index(self.prior)
        self.correction_time = correction_time
        self.memory = memory
        self.min_excitation = min_excitation
        self.margin = margin
        self.estimate = self.prior
        self.excitation = 0.0
        self._banks = [0.0] * len(self.taus)
        self._psi: list[float] | None = None
        self._err = [0.0] * len(self.taus)
        self._command = 0.0
        self._t: float | None = None

    def set_command(self, bank: float) -> None:
        """The bank command sent now (rad, paper sign), held until the next update."""
        if math.isfinite(bank):
            self.excitation += abs(bank - self._command)
            self._command = bank

    def update(self, t: float, psi: float, params: ModelParams) -> float:
        """Take the measured heading ``psi`` (rad) at ``t`` (s); return the estimate, s."""
        dt = None if self._t is None else t - self._t
        self._t = t
        if self._psi is None or dt is None or not 0.0 < dt <= 1.0:
            self._psi = [psi] * len(self.taus)  # (re)start: a gap breaks the prediction
            return self.estimate
        gain = params.gravity / params.speed
        k = 1.0 - math.exp(-dt / self.correction_time)
        forget = math.exp(-dt / self.memory)
        u = self._command
        for i, tau in enumerate(self.taus):
            start = self._banks[i]
            if tau == 0.0:
                mean = self._banks[i] = u
            else:
                decay = math.exp(-dt / tau)
                self._banks[i] = u + (start - u) * decay
                mean = u + (start - u) * tau * (1.0 - decay) / dt
            predicted = self._psi[i] + dt * gain * math.tan(mean)
            error = wrap_angle(psi - predicted)
            self._psi[i] = predicted + k * error
            self._err[i] = forget * self._err[i] + (1.0 - forget) * error * error
        best = min(range(len(self.taus)), key=self._err.__getitem__)
        if (self.excitation >= self.min_excitation
                and self._err[best] < self.margin * self._err[self._prior_index]):
            self.estimate = self.taus[best]
        return self.estimate


class StateFilter:
    """Complementary filter of [x, y, z, psi, gamma] (see module docstring).

    Resets to the measurement on the first sample, after a gap longer than
    ``reset_gap`` s, and when the measurement jumps more than ``reset_distance`` m (a
    teleported simulator, a new odometry source): filtering across those would fly the
    old state.
    """

    def __init__(self, time_constant: float, reset_gap: float = 1.0,
                 reset_distance: float = 200.0, gamma_factor: float = 1.0) -> None:
        """``time_constant`` T of the correction, s (> 0).

        The flight-path angle's is ``gamma_factor * T`` (0 = the measured one).
        """
        if not time_constant > 0:
            raise ValueError(f"filter time constant must be positive, got {time_constant}")
        if not gamma_factor >= 0:
            raise ValueError(f"gamma filter factor must be >= 0, got {gamma_factor}")
        self.time_constant = time_constant
        self.gamma_factor = gamma_factor
        self.reset_gap = reset_gap
        self.reset_distance = reset_distance
        self._x: list[float] | None = None
        self._v: list[float] | None = None
        self._t: float | None = None
        self._gains_dt, self._gains_value = math.nan, (math.nan, math.nan)

    def _gains(self, dt: float) -> tuple[float, float]:
        """Correction gains of the position and heading, and of gamma, for a step ``dt``.

        Kept for the last dt (the control period: the same every step).
        """
        if dt != self._gains_dt:
            k = 1.0 - math.exp(-dt / self.time_constant)
            k_gamma = (1.0 if self.gamma_factor == 0.0
                       else 1.0 - math.exp(-dt / (self.gamma_factor * self.time_constant)))
            self._gains_dt, self._gains_value = dt, (k, k_gamma)
        return self._gains_value

    def update(self, t: float, full: np.ndarray, ground_velocity: np.ndarray | None,
               params: ModelParams, mean_bank: float, gamma_rate: float) -> np.ndarray:
        """Filtered state at ``t`` from the measurement ``full`` and what was commanded.

        ``mean_bank`` is the estimated mean bank and ``gamma_rate`` the commanded
        flight-path-angle rate since the previous update.
        """
        vel = None if ground_velocity is None else as_floats(ground_velocity, 3)
        return np.array(self.update_values(t, as_floats(full, 5), vel, params, mean_bank,
                                           gamma_rate))

    def update_values(self, t: float, meas: list[float], vel: list[float] | None,
                      params: ModelParams, mean_bank: float,
                      gamma_rate: float) -> list[float]:
        """:meth:`update` of plain floats (5 and 3 or None), as a new list of floats."""
        # Plain floats: a handful of scalars costs less than tiny numpy arrays.
        dt = None if self._t is None else t - self._t
        x = self._x
        if (x is None or dt is None or not 0.0 <= dt <= self.reset_gap
                or math.dist(meas[:3], x[:3]) > self.reset_distance):
            self._x, self._v, self._t = list(meas[:5]), vel, t
            return list(meas[:5])
        if vel is not None and self._v is not None:
            v = self._v  # trapezoid: exact for constant acceleration
            x[0] += dt * 0.5 * (vel[0] + v[0])
            x[1] += dt * 0.5 * (vel[1] + v[1])
            x[2] += dt * 0.5 * (vel[2] + v[2])
        else:
            x[0] += dt * (params.speed * math.cos(x[3]) + params.wind[0])
            x[1] += dt * (params.speed * math.sin(x[3]) + params.wind[1])
            x[2] += dt * params.speed * x[4]
        x[3] += dt * params.gravity / params.speed * math.tan(mean_bank)
        x[4] += dt * gamma_rate
        k, k_gamma = self._gains(dt)
        # psi stays continuous (unwrapped), like the measurement
        x[0] += k * (meas[0] - x[0])
        x[1] += k * (meas[1] - x[1])
        x[2] += k * (meas[2] - x[2])
        x[3] += k * wrap_angle(meas[3] - x[3])
        x[4] += k_gamma * (meas[4] - x[4])
        self._v, self._t = vel, t
        return list(x)

"""Kinematic fixed-wing plant, integrated with RK4 (ROS-free).

State ``[x, y, z, psi, gamma, phi]`` in ENU (m, rad); inputs: bank command ``phi_c``
(paper sign: positive = left turn, psi increasing) and flight-path-angle rate
``gamma_rate`` (rad/s). By default the plant is the paper's small-angle model
(METHOD.md eq. 41-45) with the bank applied instantly, so the paper's runs are
reproducible. Options (all off by default):

* ``exact``: ``x' = V cos(gamma) cos(psi)``, ``y' = V cos(gamma) sin(psi)``,
  ``z' = V sin(gamma)`` instead of the small-angle forms;
* ``bank_tau > 0``: first-order bank response ``phi' = (phi_c - phi) / tau``;
* ``wind``: constant wind (wx, wy) added to the ground velocity, m/s;
* ``noise_position``, ``noise_angle``, ``noise_seed``: Gaussian measurement noise on
  the *measured* state (the true state is never perturbed); the measured attitude's roll
  gets ``noise_angle`` too, from its own stream (the pose's noise stays what it was).

The bank and gamma bounds are enforced physically: ``|phi| <= bank_max`` and
``|gamma| <= gamma_max`` (the airframe cannot exceed them whatever is commanded).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from liepc_guidance.core.models import GRAVITY, ModelParams
from sim_node.backend import Measurement


@dataclass
class PlantParams:
    """Plant parameters (SI, radians)."""

    # The aircraft the guidance assumes, by default (one home: core.models.ModelParams).
    speed: float = ModelParams.speed
    gravity: float = GRAVITY
    bank_max: float = ModelParams.bank_max
    gamma_max: float = ModelParams.gamma_max
    gamma_rate_max: float = ModelParams.gamma_rate_max
    exact: bool = False
    bank_tau: float = 0.0
    wind: tuple[float, float] = (0.0, 0.0)
    noise_position: float = 0.0
    noise_angle: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        """Reject values the integrator cannot use."""
        if not self.speed > 0 or not self.gravity > 0:
            raise ValueError("plant speed and gravity must be positive")
        if self.bank_tau < 0 or self.noise_position < 0 or self.noise_angle < 0:
            raise ValueError("bank_tau and noise levels must be >= 0")
        self.wind = (float(self.wind[0]), float(self.wind[1]))

    def build(self, initial: np.ndarray) -> Plant:
        """The kinematic plant at ``initial`` = [x, y, z, psi, gamma] (sim_node.backend)."""
        return Plant(self, initial)


class Plant:
    """RK4 integration of the kinematic model; one instance per simulated aircraft.

    The state is kept as plain floats and integrated with ``math``: the same operations
    in the same order as the numpy form (elementwise, so bit for bit the same numbers), at
    a fraction of its cost per step (small arrays cost more to build than to compute with;
    the lockstep loop steps this plant once per message, issue 17).
    """

    def __init__(self, params: PlantParams, initial: np.ndarray) -> None:
        """``initial`` is [x, y, z, psi, gamma] (m, rad); the bank starts at 0."""
        self.params = params
        self._s = [float(v) for v in np.asarray(initial, dtype=float)[:5]] + [0.0]
        self.t = 0.0
        self._rng = np.random.default_rng(params.noise_seed)
        # The roll's noise from a stream of its own: the pose's draws (and so the flights
        # of a guidance that does not read the attitude) are the same as without it.
        self._roll_rng = np.random.default_rng([params.noise_seed, 1])

    @property
    def state(self) -> np.ndarray:
        """The true state [x, y, z, psi, gamma, phi] (m, rad), a new array."""
        return np.array(self._s)

    def _rates(self, psi: float, gamma: float, phi: float, phi_c: float,
               gamma_rate: float) -> tuple[float, float, float, float, float, float]:
        """d/dt of [x, y, z, psi, gamma, phi] at (psi, gamma, phi)."""
        p = self.params
        bank = phi_c if p.bank_tau == 0.0 else phi
        cg = math.cos(gamma) if p.exact else 1.0
        climb = math.sin(gamma) if p.exact else gamma
        return (p.speed * cg * math.cos(psi) + p.wind[0],
                p.speed * cg * math.sin(psi) + p.wind[1],
                p.speed * climb,
                p.gravity / p.speed * math.tan(bank),
                gamma_rate,
                0.0 if p.bank_tau == 0.0 else (phi_c - phi) / p.bank_tau)

    def step(self, dt: float, bank_cmd: float, gamma_rate_cmd: float) -> np.ndarray:
        """Advance ``dt`` seconds with the commands held; return the true 5-state."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"plant step needs a finite dt > 0, got {dt}")
        p = self.params
        phi_c = min(max(bank_cmd, -p.bank_max), p.bank_max) if math.isfinite(bank_cmd) else 0.0
        rate = gamma_rate_cmd if math.isfinite(gamma_rate_cmd) else 0.0
        rate = min(max(rate, -p.gamma_rate_max), p.gamma_rate_max)
        s = self._s
        # gamma is integrated exactly (rate constant over dt), so clamp the rate to
        # keep it inside its bound: the airframe's flight-path limit.
        rate = min(max(rate, (-p.gamma_max - s[4]) / dt), (p.gamma_max - s[4]) / dt)
        # The rates depend on psi, gamma, phi only: the stages need just those three.
        half = 0.5 * dt
        k1 = self._rates(s[3], s[4], s[5], phi_c, rate)
        k2 = self._rates(s[3] + half * k1[3], s[4] + half * k1[4], s[5] + half * k1[5],
                         phi_c, rate)
        k3 = self._rates(s[3] + half * k2[3], s[4] + half * k2[4], s[5] + half * k2[5],
                         phi_c, rate)
        k4 = self._rates(s[3] + dt * k3[3], s[4] + dt * k3[4], s[5] + dt * k3[5], phi_c, rate)
        w = dt / 6.0
        self._s = [s[i] + w * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(6)]
        if p.bank_tau == 0.0:
            self._s[5] = phi_c
        self.t += dt
        return np.array(self._s[:5])

    @property
    def bank(self) -> float:
        """Current bank angle, rad (paper sign)."""
        return self._s[5]

    @property
    def airspeed(self) -> float:
        """True airspeed, m/s (the kinematic model's constant V)."""
        return self.params.speed

    def ground_velocity(self) -> np.ndarray:
        """True ground velocity (vx, vy, vz) in the map frame, m/s."""
        return np.array(self.ground_velocity_floats())

    def ground_velocity_floats(self) -> tuple[float, float, float]:
        """:meth:`ground_velocity` as plain floats."""
        s = self._s
        return self._rates(s[3], s[4], s[5], s[5], 0.0)[:3]

    def measure(self) -> np.ndarray:
        """Measured [x, y, z, psi, gamma]: the true state plus the configured noise."""
        p = self.params
        out = np.array(self._s[:5])
        if p.noise_position > 0:
            out[:3] += self._rng.normal(0.0, p.noise_position, 3)
        if p.noise_angle > 0:
            out[3:5] += self._rng.normal(0.0, p.noise_angle, 2)
        return out

    def measurement(self) -> Measurement:
        """Measured state; the attitude (-bank, -gamma, psi) of it, and the true velocity.

        The bank is measured with the angle noise (``noise_angle``) as psi and gamma are.
        """
        state = self.measure()
        roll = -self.bank
        if self.params.noise_angle > 0:
            roll += float(self._roll_rng.normal(0.0, self.params.noise_angle))
        return Measurement(state=state, attitude=(roll, -float(state[4]),
                                                  float(state[3])),
                           velocity=self.ground_velocity())

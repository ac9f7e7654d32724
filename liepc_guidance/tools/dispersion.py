"""Monte Carlo dispersions of a benchmark scenario, reproducible from a seed.

A :class:`Dispersion` says how widely each uncertain quantity is spread; :func:`draw` turns
(seed, scenario name, run index) into one :class:`Draw` with its own random generator, so a
run's dispersion never depends on which process flies it or in which order; and
:meth:`Draw.apply` makes the dispersed :class:`~liepc_guidance.tools.scenarios.Scenario`.
Every controller of a campaign flies the same draws (paired comparison).

Dispersed quantities (kinematic plant; the JSBSim plant also has turbulence):

- wind: speed uniform in [0, ``wind_max``] m/s, direction uniform over the circle; it
  replaces the scenario's wind;
- initial pose: x and y offsets ~ N(0, ``position_sigma``) m, heading offset
  ~ N(0, ``heading_sigma``) rad;
- measurement noise: ``noise_position`` m and ``noise_angle`` rad (standard deviations),
  with a seed of its own per run;
- bank lag: the plant's time constant is the nominal one (the scenario's, or
  :data:`~liepc_guidance.tools.scenarios.BANK_LAG` when the scenario has none) times a
  factor uniform in [1 - ``lag_uncertainty``, 1 + ``lag_uncertainty``]; a controller that
  knows the lag is told the nominal value;
- turbulence (JSBSim plant only): severity uniform over ``turbulence_severities`` and a
  seed per run.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from dataclasses import dataclass

import numpy as np

from liepc_guidance.tools.scenarios import BANK_LAG, Scenario


@dataclass(frozen=True)
class Dispersion:
    """Spread of the dispersed quantities (SI, radians; see the module docstring)."""

    wind_max: float = 10.0
    position_sigma: float = 100.0
    heading_sigma: float = math.radians(20.0)
    noise_position: float = 1.0
    noise_angle: float = math.radians(0.2)
    lag_uncertainty: float = 0.4
    turbulence_severities: tuple[int, ...] = (0, 1, 2, 3)

    def __post_init__(self) -> None:
        """Reject spreads that cannot be drawn from."""
        if min(self.wind_max, self.position_sigma, self.heading_sigma, self.noise_position,
               self.noise_angle) < 0:
            raise ValueError("dispersion spreads must be >= 0")
        if not 0 <= self.lag_uncertainty < 1:
            raise ValueError(f"lag_uncertainty {self.lag_uncertainty}: needs 0 <= u < 1")
        if not self.turbulence_severities or any(
                not 0 <= s <= 7 for s in self.turbulence_severities):
            raise ValueError("turbulence_severities: needs one or more of 0..7")


@dataclass(frozen=True)
class Draw:
    """One run's dispersion (SI, radians).

    Attributes:
        run: run index within the campaign.
        wind: wind (wx, wy), m/s.
        offset: initial pose offset (dx, dy, dpsi), m and rad.
        noise_seed: seed of the measurement noise.
        lag_factor: plant bank time constant / nominal.
        turbulence_severity: MIL-F-8785C severity (JSBSim plant; 0 = off).
        turbulence_seed: seed of the turbulence (JSBSim plant).
    """

    run: int
    wind: tuple[float, float]
    offset: tuple[float, float, float]
    noise_seed: int
    lag_factor: float
    turbulence_severity: int
    turbulence_seed: int

    def apply(self, scenario: Scenario, spec: Dispersion) -> Scenario:
        """``scenario`` with this draw's wind, start, noise and bank lag."""
        x, y, z, psi, gamma = scenario.initial
        dx, dy, dpsi = self.offset
        heading = math.remainder(psi + dpsi, 2 * math.pi)
        lagged = scenario if scenario.nominal_lag > 0 else dataclasses.replace(
            scenario, bank_tau=BANK_LAG)
        return dataclasses.replace(
            lagged, initial=(x + dx, y + dy, z, heading, gamma), wind=self.wind,
            lag_factor=self.lag_factor, noise=(spec.noise_position, spec.noise_angle),
            noise_seed=self.noise_seed)


def stream(seed: int, scenario: str, run: int) -> np.random.Generator:
    """The random generator of run ``run`` of ``scenario`` in the campaign of ``seed``.

    Seeded from (seed, CRC-32 of the scenario name, run), so it depends on nothing else
    (not the process, the order of the runs, or Python's string hash randomisation).
    """
    if seed < 0 or run < 0:
        raise ValueError(f"seed ({seed}) and run index ({run}) must be >= 0")
    return np.random.default_rng(np.random.SeedSequence(
        [seed, zlib.crc32(scenario.encode("utf-8")), run]))


def draw(spec: Dispersion, seed: int, scenario: str, run: int) -> Draw:
    """Run ``run``'s dispersion of ``scenario`` (see :func:`stream`)."""
    rng = stream(seed, scenario, run)
    speed = rng.uniform(0.0, spec.wind_max)
    direction = rng.uniform(-math.pi, math.pi)
    dx, dy = rng.normal(0.0, spec.position_sigma, 2)
    dpsi = rng.normal(0.0, spec.heading_sigma)
    lag = rng.uniform(1.0 - spec.lag_uncertainty, 1.0 + spec.lag_uncertainty)
    seeds = rng.integers(0, 2**31 - 1, 2)
    severity = spec.turbulence_severities[int(rng.integers(len(spec.turbulence_severities)))]
    return Draw(run=run, wind=(speed * math.cos(direction), speed * math.sin(direction)),
                offset=(float(dx), float(dy), float(dpsi)), noise_seed=int(seeds[0]),
                lag_factor=float(lag), turbulence_severity=int(severity),
                turbulence_seed=int(seeds[1]))

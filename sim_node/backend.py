"""The plant interface shared by the simulator and the plant node, and its factory.

Two backends fly the same commands (bank, paper sign: positive = left turn; flight-path
angle rate, rad/s): the kinematic plant (:mod:`sim_node.plant`, the paper's model) and the
6-DOF JSBSim plant (:mod:`sim_node.jsbsim_plant`). Callers hold a :class:`PlantSpec`
(``PlantParams`` or ``JSBSimParams``), build the plant with :func:`make_plant`, and use only
the :class:`PlantBackend` methods, so no caller asks which backend it has.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

PLANT_KINDS = ("kinematic", "jsbsim")
"""Names of the backends (the ``plant`` parameter / ``--plant`` option)."""


@dataclass
class Measurement:
    """What the plant's sensors report at one instant (ENU, SI, radians).

    Attributes:
        state: [x, y, z, psi, gamma] as the guidance uses it (kinematic: the model's psi
            and gamma; JSBSim: course and flight-path angle of the velocity), noisy.
        attitude: (roll, pitch, yaw) of base_link (FLU) in map (ENU), REP-103 signs.
        velocity: earth-relative velocity (east, north, up), m/s.
    """

    state: np.ndarray
    attitude: tuple[float, float, float]
    velocity: np.ndarray


class PlantBackend(Protocol):
    """What the simulator and sim_node need of a plant.

    ``state`` is the true [x, y, z, psi, gamma, bank] (bank in the paper's sign), ``t`` the
    simulated time, s.
    """

    state: np.ndarray
    t: float

    def step(self, dt: float, bank_cmd: float, gamma_rate_cmd: float) -> np.ndarray:
        """Advance ``dt`` s with the commands held; return the true [x, y, z, psi, gamma]."""

    @property
    def bank(self) -> float:
        """True bank angle, rad (paper sign)."""

    @property
    def airspeed(self) -> float:
        """True airspeed, m/s."""

    def ground_velocity(self) -> np.ndarray:
        """True earth-relative velocity (east, north, up), m/s."""

    def measure(self) -> np.ndarray:
        """Measured [x, y, z, psi, gamma] (draws measurement noise)."""

    def measurement(self) -> Measurement:
        """Measured state, attitude and velocity at once (draws measurement noise)."""


class PlantSpec(Protocol):
    """Parameters that know how to build their plant (PlantParams, JSBSimParams)."""

    def build(self, initial: np.ndarray) -> PlantBackend:
        """The plant at ``initial`` = [x, y, z, psi, gamma] (m, rad)."""


def make_plant(spec: PlantSpec, initial: np.ndarray) -> PlantBackend:
    """Build the plant ``spec`` describes at ``initial`` = [x, y, z, psi, gamma]."""
    return spec.build(np.asarray(initial, dtype=float))

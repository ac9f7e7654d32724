"""The plants the benchmark can fly its scenarios on, by name.

``kinematic`` is the paper's kinematic plant with the scenario's wind, bank lag and noise
(the default). ``jsbsim:<airframe>`` (e.g. ``jsbsim:c172x``, ``jsbsim:f16``; an airframe of
``config/airframes`` or a file) is the 6-DOF JSBSim plant: the scenario's wind and noise,
JSBSim's turbulence when asked for, and the guidance flies the airframe's V, bounds and
limits (:meth:`~liepc_guidance.core.airframe.Airframe.configure`) with psi and gamma from
the velocity, as the guidance node takes them. A controller that is not told the lag
(``Controller.knows_lag``) keeps its own ``bank_lag`` there too.

:func:`plant_for` is the one place a (plant name, scenario, configuration) becomes what
:func:`~liepc_guidance.tools.simulator.simulate` flies. Names are plain strings, so the
flights stay picklable for the worker processes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.scenarios import Scenario, tell_lag
from sim_node.backend import PlantSpec
from sim_node.plant_args import PlantChoice

DEFAULT_PLANT = "kinematic"
"""The plant of the benchmark's quality tables."""

JSBSIM_PREFIX = "jsbsim:"
"""Prefix of a JSBSim plant name (``jsbsim:<airframe>``)."""

AIRFRAME_COLUMNS = ("kinematic", "jsbsim:c172x", "jsbsim:f16")
"""The plants of ``liepc-bench --plants all``: the kinematic plant and both airframes."""


@dataclass(frozen=True)
class PlantFlight:
    """What one flight flies: the guidance configuration, the plant, the angle source."""

    config: GuidanceConfig
    spec: PlantSpec
    angles_from_velocity: bool


@lru_cache(maxsize=16)
def choice_of(name: str) -> PlantChoice:
    """The :class:`PlantChoice` of a plant name; ValueError naming a bad one."""
    if name == "kinematic":
        return PlantChoice()
    if name.startswith(JSBSIM_PREFIX) and len(name) > len(JSBSIM_PREFIX):
        aircraft = name[len(JSBSIM_PREFIX):]
        from liepc_guidance.share import airframe
        from sim_node.jsbsim_plant import JSBSimParams
        try:
            JSBSimParams(airframe=airframe(aircraft))
        except ValueError as exc:
            raise ValueError(f"plant {name!r}: {exc}") from None
        return PlantChoice("jsbsim", aircraft)
    raise ValueError(f"unknown plant {name!r}; known: kinematic, jsbsim:<airframe> "
                     "(e.g. jsbsim:c172x, jsbsim:f16)")


def flies(name: str, scenario: Scenario) -> bool:
    """Whether ``scenario`` is part of plant ``name``'s comparison.

    A scenario of an airframe (``Scenario.airframe``) is flown on the kinematic plant (as
    the airframe's kinematic stand-in) and on that airframe's JSBSim plant, not on another
    airframe's; a scenario of the paper's aircraft on every plant. Turbulence and mirrors
    (:attr:`Scenario.mirror_of`) are JSBSim's only: the kinematic plant has no turbulence,
    and it is symmetric, so a mirror would repeat its twin's flight reflected.
    """
    if name == "kinematic":
        return scenario.turbulence == 0 and scenario.mirror_of is None
    return scenario.airframe is None or name == f"{JSBSIM_PREFIX}{scenario.airframe}"


def plant_for(name: str, scenario: Scenario, config: GuidanceConfig, knows_lag: bool,
              turbulence: tuple[int, int] = (0, 0)) -> PlantFlight:
    """The flight of ``scenario`` on plant ``name`` with ``config`` (scenario-configured).

    ``turbulence`` = (MIL-F-8785C severity, seed) of a JSBSim plant (ignored by the
    kinematic plant, which has none); severity 0 = the scenario's own (``turbulence``,
    seeded with its ``noise_seed``).
    """
    choice = choice_of(name)
    plant = scenario.plant(config.params)
    if choice.kind == "kinematic":
        return PlantFlight(config, plant, False)
    if turbulence[0] == 0 and scenario.turbulence:
        turbulence = (scenario.turbulence, scenario.noise_seed)
    choice = dataclasses.replace(choice, turbulence_severity=turbulence[0],
                                 turbulence_seed=turbulence[1])
    flown, spec, angles = choice.apply(config, plant)
    flown = tell_lag(flown, flown.bank_lag) if knows_lag else dataclasses.replace(
        flown, bank_lag=config.bank_lag)
    return PlantFlight(flown, spec, angles)

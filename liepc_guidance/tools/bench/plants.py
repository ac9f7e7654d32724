"""The plants the benchmark can fly its scenarios on, by name.

A plant factory turns a scenario and the guidance's aircraft parameters into the plant
specification :func:`~liepc_guidance.tools.simulator.simulate` flies (the scenario's wind,
bank lag and bounds). The benchmark flies ``DEFAULT_PLANT``; a campaign that compares
plants (e.g. 6-DOF airframes) adds a factory here and passes its name to
:func:`liepc_guidance.tools.bench.quality.fly`. Factories are module-level functions, so
the flights stay picklable for the worker processes.
"""

from __future__ import annotations

from collections.abc import Callable

from liepc_guidance.core.models import ModelParams
from liepc_guidance.tools.scenarios import Scenario
from sim_node.plant import PlantParams

PlantFactory = Callable[[Scenario, ModelParams], PlantParams]
"""(scenario, guidance aircraft parameters) -> plant specification."""


def kinematic(scenario: Scenario, params: ModelParams) -> PlantParams:
    """The paper's kinematic plant with the scenario's wind and bank lag."""
    return scenario.plant(params)


PLANTS: dict[str, PlantFactory] = {"kinematic": kinematic}
"""The registry of plants, by name."""

DEFAULT_PLANT = "kinematic"
"""The plant of the benchmark's quality tables."""


def plant_for(name: str, scenario: Scenario, params: ModelParams) -> PlantParams:
    """The plant ``name`` for ``scenario``; ValueError naming the known plants."""
    try:
        factory = PLANTS[name]
    except KeyError:
        raise ValueError(f"unknown plant {name!r}; known: {sorted(PLANTS)}") from None
    return factory(scenario, params)

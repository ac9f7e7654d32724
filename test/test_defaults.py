"""One home per default: the dataclasses. Node parameters and config/*.yaml are pinned to them.

The core's dataclasses (GuidanceConfig with ModelParams, AdaptiveStep, SwitchParams;
Limits; SupervisorSettings; PlantParams) hold the defaults. The node parameter tables
(ParamSpec) restate them in the units an operator types (degrees), and the shipped YAML
files restate those: these tests fail when one of them drifts.
"""

import pytest
import yaml
from rclpy.parameter import Parameter

from liepc_guidance.core.mission import Limits, parse_mission
from liepc_guidance.core.models import GRAVITY, ModelParams
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.ros import params as node_params
from sim_node import plant, sim_node


def _spec_defaults(specs) -> dict:
    """{name: default} of a ParamSpec table (None for parameters declared without one)."""
    return {s.name: (None if isinstance(s.value, Parameter.Type) else s.value) for s in specs}


def test_guidance_parameter_defaults_are_the_dataclass_defaults():
    settings = node_params.settings_from(_spec_defaults(node_params.GUIDANCE_PARAMETERS))
    assert settings.config == GuidanceConfig()
    assert settings.limits == Limits()
    assert settings.fence is None
    bare = SupervisorSettings()
    for field in ("control_mode", "control_rate", "stale_timeout", "safe_rate",
                  "time_reset_threshold", "odom_frame", "resume_delay"):
        assert getattr(settings, field) == getattr(bare, field), field
    # The node persists its mission by default ("auto": a state file per node name, chosen
    # by the node); the bare supervisor, a library, keeps nothing unless asked.
    assert settings.resume_file == "auto" and bare.resume_file == ""
    assert settings.return_radius == 2 * ModelParams().min_turn_radius


def test_plant_parameter_defaults_are_the_dataclass_defaults():
    values = _spec_defaults(sim_node.SIM_PARAMETERS)
    assert sim_node.plant_params(values) == plant.PlantParams()


def test_the_plant_and_the_guidance_assume_the_same_aircraft():
    p, m = plant.PlantParams(), ModelParams()
    assert (p.speed, p.gravity, p.bank_max, p.gamma_max, p.gamma_rate_max) == (
        m.speed, m.gravity, m.bank_max, m.gamma_max, m.gamma_rate_max)
    assert m.gravity == GRAVITY


@pytest.mark.parametrize("name, specs", [
    ("guidance.yaml", node_params.GUIDANCE_PARAMETERS),
    ("sim.yaml", sim_node.SIM_PARAMETERS),
])
def test_shipped_yaml_restates_the_defaults(repo_root, name, specs):
    values = yaml.safe_load((repo_root / "config" / name).read_text())["/**"]["ros__parameters"]
    defaults = _spec_defaults(specs)
    assert set(values) <= set(defaults), set(values) - set(defaults)
    for key, value in values.items():
        assert value == pytest.approx(defaults[key]) if isinstance(value, float) else (
            value == defaults[key]), (name, key, value, defaults[key])


def test_acceptance_radius_flows_from_the_config_to_legs_without_one():
    doc = ("legs:\n  - type: waypoints\n    waypoints: [[1000, 0, 0]]\n"
           "  - type: waypoints\n    waypoints: [[0, 0, 0]]\n    acceptance_radius: 30\n")
    assert [leg.acceptance_radius for leg in parse_mission(doc).legs] == [
        SwitchParams().acceptance_radius, 30.0]
    mission = parse_mission(doc, acceptance_radius=120.0)
    assert [leg.acceptance_radius for leg in mission.legs] == [120.0, 30.0]
    values = {**_spec_defaults(node_params.GUIDANCE_PARAMETERS), "acceptance_radius": 80.0}
    assert node_params.settings_from(values).config.switch.acceptance_radius == 80.0


def test_flyable_parameters_are_the_flyable_defaults_and_reach_the_config():
    import math
    from dataclasses import fields

    from liepc_guidance.core.types import FlyableParams
    defaults = _spec_defaults(node_params.GUIDANCE_PARAMETERS)
    # every FlyableParams field is a node parameter (angles in degrees)
    degrees = {"bank_rate_max": "bank_rate_max_deg", "max_fly_by_turn": "max_fly_by_turn_deg",
               "command_rate_max": "command_rate_max_deg",
               "carrot_line_heading": "carrot_line_heading_deg"}
    names = {degrees.get(f.name, f.name) for f in fields(FlyableParams)}
    assert names <= set(defaults), names - set(defaults)
    assert node_params.settings_from(defaults).config.flyable == FlyableParams()
    off = node_params.settings_from({**defaults, "flyable": False}).config.flyable
    assert off == FlyableParams.off()
    tuned = node_params.settings_from({**defaults, "carrot_gain": 0.8, "lag_lead": False,
                                       "bank_rate_max_deg": 45.0, "max_fly_by_turn_deg": 90.0,
                                       "turn_planning": False}).config.flyable
    assert (tuned.carrot_gain, tuned.lag_lead, tuned.turn_planning) == (0.8, False, False)
    assert tuned.bank_rate_max == pytest.approx(math.radians(45.0))
    assert tuned.max_fly_by_turn == pytest.approx(math.radians(90.0))
    with pytest.raises(ValueError, match="carrot_gain"):
        node_params.settings_from({**defaults, "carrot_gain": 2.5})
    # an airframe file sets its own bank-rate limit (and keeps the other extras)
    from liepc_guidance.share import airframe
    f16 = node_params.settings_from({**defaults, "aircraft": "f16", "carrot_gain": 0.8})
    assert f16.config.flyable.bank_rate_max == airframe("f16").bank_rate_max > 0.0
    assert f16.config.flyable.lag_h_factor == airframe("f16").lag_h_factor
    assert f16.config.flyable.carrot_gain == 0.8

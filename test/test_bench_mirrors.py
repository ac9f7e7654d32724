"""Mirror scenarios (``Scenario.mirror_of``) are flown on JSBSim only.

The kinematic plant is symmetric and would fly each mirror as its twin's flight reflected.
The benchmark leaves them out of the kinematic comparison (``plants.flies``) on that
claim; these tests fly both on the kinematic plant and check the claim, so a plant or a
guidance change that breaks the symmetry puts the mirrors back on the table.
"""

import math

import pytest

from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.plants import flies
from liepc_guidance.tools.bench.quality import quality

MIRRORS = [s for s in scenarios.scenarios() if s.mirror_of is not None]
BEST = next(c for c in scenarios.CONTROLLERS if c.key == "liepc_best")
NPFG = next(c for c in scenarios.CONTROLLERS if c.key == "npfg")

# Metrics that do not depend on the turn direction (a mirror must match them).
SAME = ("completed", "violations", "command_violations", "max_bank_deg", "max_gamma_deg",
        "gamma_excess_deg", "airspeed_drop_mps")


def _twin(mirror: scenarios.Scenario) -> scenarios.Scenario:
    return scenarios.select([mirror.mirror_of])[0]


def test_every_mirror_names_a_twin_it_reflects():
    """Same airframe, kind, times; start reflected about the x axis; the other direction."""
    assert {m.name for m in MIRRORS} == {"c172x_loiter_cw", "f16_loiter_cw",
                                         "f16_loiter_outside_cw"}
    for mirror in MIRRORS:
        twin = _twin(mirror)
        assert (mirror.airframe, mirror.kind, mirror.model, mirror.t_max) == (
            twin.airframe, twin.kind, twin.model, twin.t_max)
        x, y, z, psi, gamma = twin.initial
        got = mirror.initial
        assert got[0] == x and got[2] == z and got[4] == gamma
        assert got[1] == -y
        assert math.isclose(math.remainder(got[3] + psi, math.tau), 0.0, abs_tol=1e-12)
        leg, twin_leg = mirror.doc["legs"][0], twin.doc["legs"][0]
        assert {leg.get("direction", "ccw"), twin_leg.get("direction", "ccw")} == {"cw", "ccw"}
        assert {k: v for k, v in leg.items() if k != "direction"} == {
            k: v for k, v in twin_leg.items() if k != "direction"}


def test_mirrors_are_flown_on_their_jsbsim_plant_only():
    for mirror in MIRRORS:
        assert not flies("kinematic", mirror)
        assert flies(f"jsbsim:{mirror.airframe}", mirror)
        assert flies("kinematic", _twin(mirror))


def _same_flight(mirror: scenarios.Scenario, controller) -> None:
    got = quality(mirror, controller, "kinematic")
    want = quality(_twin(mirror), controller, "kinematic")
    for key in SAME:
        assert got[key] == pytest.approx(want[key], rel=1e-9, abs=1e-9), key
    assert got["loiter"]["capture_s"] is not None
    assert got["loiter"] == pytest.approx(want["loiter"], rel=1e-6, abs=1e-6)
    assert got["smoothness"] == pytest.approx(want["smoothness"], rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("controller", [BEST, NPFG], ids=["liepc_best", "npfg"])
def test_the_kinematic_plant_flies_the_c172x_mirror_as_its_twin(controller):
    _same_flight(scenarios.select(["c172x_loiter_cw"])[0], controller)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["f16_loiter_cw", "f16_loiter_outside_cw"])
def test_the_kinematic_plant_flies_the_f16_mirrors_as_their_twins(name):
    _same_flight(scenarios.select([name])[0], BEST)

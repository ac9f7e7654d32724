"""QGC .plan and QGC WPL 110 import/export (core/planfiles.py), flown offline to completion."""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from liepc_guidance.core.geodetic import Origin
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.planfiles import PlanError, export_plan, import_plan, is_plan_file
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.simulator import simulate

PLANS = Path(__file__).parent / "data" / "plans"
# A small wing: 22 m/s, 35 deg bank -> R_min = 70 m.
WING = ModelParams(speed=22.0, bank_max=math.radians(35.0))
HOME = Origin(47.397742, 8.545594, 488.0)


def load(name: str, **kwargs):
    return import_plan((PLANS / name).read_text(), WING, **kwargs)


def fly(document: dict, t_max: float = 1500.0):
    mission = parse_mission(document, WING.min_turn_radius)
    result = simulate(mission, GuidanceConfig(params=WING), np.zeros(5), t_max=t_max)
    return mission, result


def test_qgc_fixed_wing_circuit_with_takeoff_and_landing():
    r = load("circuit_fixed_wing.plan")
    assert r.origin == HOME
    assert r.skipped == ["item 1 (NAV_TAKEOFF): not flown by a guidance node",
                         "item 7 (DO_LAND_START): not flown by a guidance node",
                         "item 9 (NAV_LAND): not flown by a guidance node"]
    legs = r.document["legs"]
    # acceptance radius 30 m on the circuit, 0 (node default) on the approach waypoint
    assert [leg.get("acceptance_radius") for leg in legs] == [30.0, None]
    assert all(leg["switching"] == "acceptance" for leg in legs)  # pass radius 0 = fly through
    mission, result = fly(r.document)
    # relative altitudes: 100 m above home at 600 m north (the earth curves by 3 cm there)
    np.testing.assert_allclose(mission.legs[0].waypoints[0], [0, 600, 100], atol=0.5)
    assert result.completed, result.events[-5:]
    end = result.state[-1]
    assert math.dist(end[:2], mission.legs[1].waypoints[0][:2]) < 100.0
    assert 60.0 <= end[2] < 80.0  # descending from 100 m toward 60 m at gamma_max


def test_do_jump_is_unrolled_with_its_repeat_count_and_flown():
    r = load("racecourse_do_jump.plan")
    wps = r.document["legs"][0]["waypoints_lla"]
    assert len(wps) == 9  # 3 waypoints, then jumped back to twice
    assert wps[0:3] == wps[3:6] == wps[6:9]
    assert r.document["legs"][0]["switching"] == "variable_range"  # pass radius 40 m
    loiter = r.document["legs"][1]
    assert (loiter["duration"], loiter["radius"], loiter["direction"]) == (40.0, 150.0, "cw")
    mission, result = fly(r.document)
    assert result.completed
    assert sum(e.kind.is_waypoint for _, e in result.events) == 9  # every one left, in order
    assert result.finish_time() > 40.0


def test_mission_planner_loiters_frames_and_directions():
    r = load("loiters_mission_planner.waypoints")
    kinds = [(leg["type"], leg.get("direction")) for leg in r.document["legs"]]
    assert kinds == [("waypoints", None), ("loiter", "ccw"), ("waypoints", None),
                     ("loiter", "cw"), ("loiter", "cw")]
    turns, to_alt, timed = (r.document["legs"][i] for i in (1, 3, 4))
    assert (turns["turns"], turns["radius"]) == (2.0, 120.0)
    # loiter-to-alt 100 -> 130 m at radius 150 m and gamma_max 5 deg climbs 82 m per turn
    assert to_alt["turns"] == 1.0 and to_alt["radius"] == 150.0
    assert timed["duration"] == 30.0
    assert [s.split(":")[0] for s in r.skipped] == [
        "item 1 (NAV_TAKEOFF)", "item 7 (DO_SET_CAM_TRIGG_DIST)", "item 8 (NAV_RETURN_TO_LAUNCH)"]
    mission, result = fly(r.document)
    # the AMSL-frame waypoint (588 m AMSL, home 488 m) is 100 m above the origin
    assert mission.legs[2].waypoints[0][2] == pytest.approx(100.0, abs=0.1)
    assert mission.legs[1].altitude == pytest.approx(80.0, abs=0.1)
    assert result.completed
    assert result.state[:, 2].max() == pytest.approx(130.0, abs=8.0)


def test_strict_rejects_items_that_are_not_flown():
    with pytest.raises(PlanError, match="--strict.*NAV_TAKEOFF.*NAV_LAND"):
        load("circuit_fixed_wing.plan", strict=True)


def test_a_multicopter_survey_is_rejected_with_the_reason():
    with pytest.raises(PlanError, match=r"cannot fly.*R_min = 70 m.*25 m"):
        load("survey_multicopter.plan")


def test_change_speed_is_honoured_only_for_the_airframe_speed():
    text = (PLANS / "circuit_fixed_wing.plan").read_text()
    assert not any("DO_CHANGE_SPEED" in s for s in load("circuit_fixed_wing.plan").skipped)
    slow = ModelParams(speed=18.0, bank_max=math.radians(35.0))
    r = import_plan(text, slow)
    assert any(s.startswith("item 2 (DO_CHANGE_SPEED): 22 m/s") for s in r.skipped)


def test_jump_forever_and_bad_files_are_rejected():
    doc = json.loads((PLANS / "racecourse_do_jump.plan").read_text())
    doc["mission"]["items"][4]["params"][1] = -1
    with pytest.raises(PlanError, match="forever"):
        import_plan(json.dumps(doc), WING)
    with pytest.raises(PlanError, match="neither"):
        import_plan("name: x\nlegs: []\n", WING)
    with pytest.raises(PlanError, match="12"):
        import_plan("QGC WPL 110\n0\t1\t0\t16\n", WING)
    assert is_plan_file((PLANS / "circuit_fixed_wing.plan").read_text())
    assert is_plan_file("QGC WPL 110\n")
    assert not is_plan_file('{"legs": []}')


def test_origin_override_moves_the_frame_not_the_aircraft_path():
    shifted = Origin(*HOME.to_geodetic(500.0, 500.0, 0.0))
    a = parse_mission(load("circuit_fixed_wing.plan").document)
    b = parse_mission(load("circuit_fixed_wing.plan", origin=shifted).document)
    np.testing.assert_allclose(b.legs[0].waypoints - a.legs[0].waypoints,
                               np.tile([-500.0, -500.0, 0.0], (4, 1)), atol=0.2)


def test_export_then_import_round_trips_to_millimetres():
    mission = parse_mission(load("loiters_mission_planner.waypoints").document)
    plan = export_plan(mission, mission.origin, WING.speed)
    again = parse_mission(import_plan(json.dumps(plan), WING).document)
    assert len(again.legs) == len(mission.legs)
    for x, y in zip(mission.legs, again.legs, strict=True):
        assert x.type == y.type
        if x.type == "waypoints":
            np.testing.assert_allclose(x.waypoints, y.waypoints, atol=1e-3)
        else:
            assert (x.direction, x.radius, x.turns, x.duration) == \
                (y.direction, y.radius, y.turns, y.duration)
            np.testing.assert_allclose([*x.center, x.altitude], [*y.center, y.altitude],
                                       atol=1e-3)
    bad = copy.deepcopy(mission)
    bad.legs[1].pattern = "racetrack"
    with pytest.raises(PlanError, match="racetrack"):
        export_plan(bad, mission.origin, WING.speed)

"""Mission documents: every class of bad input gives a MissionError naming leg and field.

Also: resource limits, the geofence and altitude band, and the YAML/JSON round trip of
the shipped missions in ``config/missions/``.
"""

import copy
import json
import math

import numpy as np
import pytest
import yaml

from liepc_guidance.core.mission import (
    Geofence,
    Limits,
    LoiterLeg,
    MissionError,
    WaypointLeg,
    load_mission_file,
    parse_mission,
    point_in_polygon,
)
from liepc_guidance.core.models import ModelParams

RMIN = ModelParams().min_turn_radius  # 404.56 m at V = 150 m/s, 80 deg bank

WAYPOINTS = {"type": "waypoints", "waypoints": [[1000, 0, 0], [1000, 1000, 1000]]}
LOITER = {"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
          "altitude": 1000, "duration": 120}


def mission(*legs: dict) -> dict:
    """A document whose leg 0 is a valid waypoint leg and whose leg 1.. are ``legs``."""
    return {"name": "t", "legs": [copy.deepcopy(WAYPOINTS), *copy.deepcopy(list(legs))]}


def loiter(**changes) -> dict:
    leg = {**LOITER, **changes}
    return {k: v for k, v in leg.items() if v is not _DROP}


_DROP = object()


def rejected(doc, *fragments: str, **kwargs) -> str:
    """Parse ``doc``, expect MissionError, and check the message names every fragment."""
    with pytest.raises(MissionError) as info:
        parse_mission(doc, RMIN, **kwargs)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    assert "\n" not in message.strip() or "YAML" in message
    return message


def test_valid_documents_parse_to_the_legs_they_describe():
    m = parse_mission(mission(loiter(pattern="racetrack", length=2000, direction="cw",
                                     heading_deg=30, entry="paper", phase="time", h=0.7)),
                      RMIN)
    assert m.name == "t"
    assert isinstance(m.legs[0], WaypointLeg) and isinstance(m.legs[1], LoiterLeg)
    np.testing.assert_array_equal(m.legs[0].waypoints, [[1000, 0, 0], [1000, 1000, 1000]])
    assert m.legs[0].acceptance_radius == 50.0 and m.legs[0].switching == "variable_range"
    lo = m.legs[1]
    assert (lo.pattern, lo.length, lo.direction, lo.heading_deg) == ("racetrack", 2000, "cw", 30)
    assert (lo.entry, lo.phase, lo.h, lo.duration, lo.turns) == ("paper", "time", 0.7, 120, None)


# -- each class of bad input: (document, fragments the message must contain) ----------
NAN, INF = math.nan, math.inf
BAD_DOCUMENTS = {
    # non-finite numbers
    "nan radius": (mission(loiter(radius=NAN)), "leg 1", "'radius'", "finite"),
    "inf altitude": (mission(loiter(altitude=INF)), "leg 1", "'altitude'", "finite"),
    "-inf duration": (mission(loiter(duration=-INF)), "leg 1", "'duration'", "finite"),
    "nan heading": (mission(loiter(heading_deg=NAN)), "leg 1", "'heading_deg'", "finite"),
    "nan waypoint": ({"legs": [{"type": "waypoints", "waypoints": [[0, 1, 2], [NAN, 0, 0]]}]},
                     "leg 0", "waypoint 1", "finite"),
    "inf center": (mission(loiter(center=[INF, 0])), "leg 1", "'center'", "finite"),
    "int too large for a double": (mission(loiter(radius=10**400)), "leg 1", "'radius'",
                                   "finite"),
    "waypoint int too large": ({"legs": [{"type": "waypoints", "waypoints": [[10**400, 0, 0]]}]},
                               "leg 0", "waypoint 0", "finite"),
    # empty legs
    "no legs": ({"name": "x"}, "'legs'", "non-empty"),
    "empty legs": ({"legs": []}, "'legs'", "non-empty"),
    "legs not a list": ({"legs": {"type": "loiter"}}, "'legs'"),
    "empty waypoint list": (mission({"type": "waypoints", "waypoints": []}),
                            "leg 1", "'waypoints'"),
    # unknown pattern, type or keys
    "unknown pattern": (mission(loiter(pattern="hexagon")), "leg 1", "'pattern'", "hexagon"),
    "unknown leg type": (mission({"type": "orbit"}), "leg 1", "'type'", "orbit"),
    "missing leg type": (mission({"waypoints": [[0, 0, 0]]}), "leg 1", "'type'"),
    "unknown leg key": (mission(loiter(speed=20)), "leg 1", "unknown", "'speed'"),
    "waypoint key on a loiter": (mission(loiter(acceptance_radius=50)), "leg 1", "unknown",
                                 "acceptance_radius"),
    "unknown top-level key": ({**mission(), "vehicle": "uav1"}, "mission", "unknown",
                              "vehicle"),
    "unknown direction": (mission(loiter(direction="left")), "leg 1", "'direction'"),
    "unknown entry": (mission(loiter(entry="random")), "leg 1", "'entry'"),
    "unknown switching": (mission({**WAYPOINTS, "switching": "fast"}), "leg 1", "'switching'"),
    # required fields
    "missing radius": (mission(loiter(radius=_DROP)), "leg 1", "'radius'", "required"),
    "null radius": (mission(loiter(radius=None)), "leg 1", "'radius'", "required"),
    "null altitude": (mission(loiter(altitude=None)), "leg 1", "'altitude'", "required"),
    "missing center": (mission(loiter(center=_DROP)), "leg 1", "'center'", "required"),
    "missing pattern": (mission(loiter(pattern=_DROP)), "leg 1", "'pattern'", "required"),
    # radius below R_min
    "radius below R_min": (mission(loiter(radius=300)), "leg 1", "'radius'", "R_min", "404.6"),
    "negative radius": (mission(loiter(radius=-1000)), "leg 1", "'radius'", "positive"),
    # zero-length legs
    "coincident waypoints": ({"legs": [{"type": "waypoints",
                                        "waypoints": [[0, 0, 0], [5, 5, 5], [5, 5, 5]]}]},
                             "leg 0", "waypoints 1 and 2", "coincide"),
    "zero duration": (mission(loiter(duration=0)), "leg 1", "zero"),
    "zero turns": (mission(loiter(duration=_DROP, turns=0)), "leg 1", "zero"),
    "racetrack without length": (mission(loiter(pattern="racetrack")), "leg 1", "'length'"),
    "figure8 too short": (mission(loiter(pattern="figure8", length=2000)), "leg 1", "'length'",
                          "2*radius"),
    # negative values
    "negative duration": (mission(loiter(duration=-5)), "leg 1", "'duration'", ">= 0"),
    "negative turns": (mission(loiter(duration=_DROP, turns=-1)), "leg 1", "'turns'", ">= 0"),
    "negative length": (mission(loiter(length=-1)), "leg 1", "'length'"),
    "zero acceptance radius": (mission({**WAYPOINTS, "acceptance_radius": 0}), "leg 1",
                               "'acceptance_radius'", "positive"),
    "zero h": (mission(loiter(h=0)), "leg 1", "'h'", "positive"),
    "huge h": (mission(loiter(h=60)), "leg 1", "'h'"),
    # wrong types
    "radius as text": (mission(loiter(radius="big")), "leg 1", "'radius'", "number"),
    "center as text": (mission(loiter(center="origin")), "leg 1", "'center'"),
    "center of 3": (mission(loiter(center=[0, 0, 0])), "leg 1", "'center'", "2 numbers"),
    "waypoint of 2": (mission({"type": "waypoints", "waypoints": [[0, 0]]}), "leg 1",
                      "waypoint 0", "3 numbers"),
    "waypoints as text": (mission({"type": "waypoints", "waypoints": "home"}), "leg 1",
                          "'waypoints'"),
    "waypoint coordinate as text": (mission({"type": "waypoints", "waypoints": [["1", 0, 0]]}),
                                    "leg 1", "waypoint 0"),
    "adaptive as text": (mission(loiter(adaptive="yes")), "leg 1", "'adaptive'"),
    "leg not a mapping": (mission([1, 2, 3]), "leg 1", "mapping"),
    "name not a string": ({**mission(), "name": 7}, "mission", "'name'"),
    # booleans are not numbers (YAML 'yes' is true)
    "bool radius": (mission(loiter(radius=True)), "leg 1", "'radius'", "number"),
    "bool duration": (mission(loiter(duration=False)), "leg 1", "'duration'", "number"),
    "bool acceptance": (mission({**WAYPOINTS, "acceptance_radius": True}), "leg 1",
                        "'acceptance_radius'", "number"),
    "bool coordinate": (mission({"type": "waypoints", "waypoints": [[True, 0, 0]]}), "leg 1",
                        "waypoint 0"),
    # both duration and turns
    "duration and turns": (mission(loiter(turns=2)), "leg 1", "'duration'", "'turns'",
                           "not both"),
}


@pytest.mark.parametrize("case", sorted(BAD_DOCUMENTS))
def test_bad_input_gives_a_clear_error_naming_leg_and_field(case):
    doc, *fragments = BAD_DOCUMENTS[case]
    rejected(doc, *fragments)


@pytest.mark.parametrize("case", ["nan radius", "negative duration", "bool radius",
                                  "unknown leg key", "coincident waypoints"])
def test_bad_input_is_rejected_the_same_way_as_json_text(case):
    doc, *fragments = BAD_DOCUMENTS[case]
    rejected(json.dumps(doc), *fragments)  # json.dumps writes NaN, which json.loads reads


@pytest.mark.parametrize("text, fragments", [
    ("legs:\n  - {type: loiter, pattern: circle, center: [0, 0], radius: .nan, altitude: 0}\n",
     ("leg 0", "'radius'", "finite")),
    ("legs:\n  - {type: loiter, pattern: circle, center: [0, 0], radius: yes, altitude: 0}\n",
     ("leg 0", "'radius'", "number")),
    ('{"legs": [{"type": "waypoints", "waypoints": [[1e999, 0, 0]]}]}',
     ("leg 0", "waypoint 0", "finite")),
    ("legs: [", ("neither valid YAML nor JSON",)),
    ('{"legs": [}', ("neither valid YAML nor JSON",)),
    ("- type: loiter\n", ("mapping",)),
    ("   \n", ("empty",)),
    (b"\xff\xfe legs", ("UTF-8",)),
    ("x: !!python/object/apply:os.system ['true']\n", ("neither valid YAML nor JSON",)),
])
def test_bad_text_gives_a_clear_error(text, fragments):
    rejected(text, *fragments)


def test_only_the_first_problem_leg_is_named():
    doc = mission(loiter(), loiter(radius=-5))
    rejected(doc, "leg 2", "'radius'")


# -- resource limits ------------------------------------------------------------------
def test_document_size_limit():
    text = json.dumps(mission()) + " " * 2000
    rejected(text, "bytes", limits=Limits(max_bytes=1000))
    rejected(text.encode(), "bytes", limits=Limits(max_bytes=1000))
    assert parse_mission(text, RMIN, limits=Limits(max_bytes=len(text.encode()))).legs


def test_nesting_depth_limit():
    deep: object = 0
    for _ in range(20):
        deep = [deep]
    rejected({"legs": [{"type": "waypoints", "waypoints": deep}]}, "nested", "8")
    rejected(yaml.safe_dump({"legs": [{"type": "waypoints", "waypoints": deep}]}), "nested")
    rejected("a: &a [*a]\n", "nested")  # a self-referencing YAML alias
    # A waypoint document nests five containers: mapping, legs, leg, waypoints, point.
    rejected(mission(), "nested", limits=Limits(max_depth=4))
    assert parse_mission(mission(), RMIN, limits=Limits(max_depth=5)).legs


def test_leg_count_limit():
    doc = mission(loiter(), loiter())
    rejected(doc, "3 legs", "limit 2", limits=Limits(max_legs=2))
    assert len(parse_mission(doc, RMIN, limits=Limits(max_legs=3)).legs) == 3


def test_waypoint_count_limit_per_leg_and_in_all():
    legs = [{"type": "waypoints", "waypoints": [[1000.0 * k, 0, 0] for k in range(1, 4)]},
            {"type": "waypoints", "waypoints": [[0, 1000.0 * k, 0] for k in range(1, 4)]}]
    rejected({"legs": legs}, "6 waypoints", "limit 5", limits=Limits(max_waypoints=5))
    rejected({"legs": legs[:1]}, "3 waypoints", "limit 2", limits=Limits(max_waypoints=2))
    assert parse_mission({"legs": legs}, RMIN, limits=Limits(max_waypoints=6)).legs


# -- geofence and altitude band -----------------------------------------------------------
CIRCLE_FENCE = Geofence(home=(0.0, 0.0), radius=5000.0, altitude_min=0.0, altitude_max=2000.0)
SQUARE_FENCE = Geofence(polygon=((-3000.0, -3000.0), (3000.0, -3000.0), (3000.0, 3000.0),
                                 (-3000.0, 3000.0)))


def test_missions_inside_the_fence_are_accepted():
    m = parse_mission(mission(loiter()), RMIN, fence=CIRCLE_FENCE)
    assert len(m.legs) == 2
    assert parse_mission(mission(loiter()), RMIN, fence=SQUARE_FENCE).legs


def test_waypoint_outside_the_fence_radius():
    doc = {"legs": [{"type": "waypoints", "waypoints": [[0, 0, 100], [6000, 0, 100]]}]}
    rejected(doc, "leg 0", "waypoint 1", "geofence", "fence radius 5000", fence=CIRCLE_FENCE)


def test_waypoint_outside_the_fence_polygon():
    doc = mission({"type": "waypoints", "waypoints": [[3100, 0, 0]]})
    rejected(doc, "leg 1", "waypoint 0", "polygon", fence=SQUARE_FENCE)


def test_loiter_pattern_leaving_the_fence():
    # Centre inside the fence, but the circle reaches 5500 m from home.
    rejected(mission(loiter(center=[4500, 0])), "leg 1", "loiter pattern leaves the geofence",
             fence=CIRCLE_FENCE)
    # A race-track whose far turn crosses the polygon while its centre is well inside.
    rejected(mission(loiter(pattern="racetrack", length=4200)), "leg 1", "leaves the geofence",
             fence=SQUARE_FENCE)
    assert parse_mission(mission(loiter(pattern="racetrack", length=3000)), RMIN,
                         fence=SQUARE_FENCE).legs


def test_altitude_band():
    rejected(mission(loiter(altitude=2500)), "leg 1", "altitude band", "2500",
             fence=CIRCLE_FENCE)
    rejected(mission(loiter(altitude=-10)), "leg 1", "altitude", fence=CIRCLE_FENCE)
    doc = {"legs": [{"type": "waypoints", "waypoints": [[100, 0, 2100]]}]}
    rejected(doc, "leg 0", "waypoint 0", "altitude 2100", fence=CIRCLE_FENCE)


def test_point_in_polygon_for_a_concave_polygon():
    # An L shape: the notch (top right quadrant) is outside.
    ell = ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0))
    assert point_in_polygon(0.5, 0.5, ell)
    assert point_in_polygon(1.5, 0.5, ell)
    assert point_in_polygon(0.5, 1.5, ell)
    assert not point_in_polygon(1.5, 1.5, ell)
    assert not point_in_polygon(-0.1, 0.5, ell)
    assert not point_in_polygon(2.5, 0.5, ell)


# -- files ----------------------------------------------------------------------------
def test_unreadable_file_gives_a_mission_error(tmp_path):
    with pytest.raises(MissionError, match="cannot read mission file"):
        load_mission_file(str(tmp_path / "missing.yaml"), RMIN)


def _legs_equal(a, b) -> None:
    assert len(a) == len(b)
    for la, lb in zip(a, b, strict=True):
        assert type(la) is type(lb)
        for key, value in vars(la).items():
            other = getattr(lb, key)
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(value, other)
            else:
                assert value == other, key


def test_shipped_missions_parse_and_survive_a_yaml_and_json_round_trip(repo_root):
    files = sorted((repo_root / "config" / "missions").glob("*.yaml"))
    assert {"paper_mission.yaml", "loiter_circle.yaml", "waypoint_single.yaml",
            "waypoints_three.yaml", "climb_3d.yaml"} <= {f.name for f in files}
    for path in files:
        m = load_mission_file(str(path), RMIN)
        assert m.legs, path.name
        as_json = parse_mission(json.dumps(m.to_dict()), RMIN)
        as_yaml = parse_mission(yaml.safe_dump(m.to_dict()), RMIN)
        as_dict = parse_mission(m.to_dict(), RMIN)
        for other in (as_json, as_yaml, as_dict):
            assert other.name == m.name
            _legs_equal(m.legs, other.legs)


def test_paper_mission_is_the_papers_scenario(repo_root):
    m = load_mission_file(str(repo_root / "config/missions/paper_mission.yaml"), RMIN)
    climb, hold, approach = m.legs
    np.testing.assert_array_equal(climb.waypoints, [[1000, 0, 0], [1000, 1000, 1000]])
    assert (hold.pattern, hold.center, hold.radius, hold.altitude) == ("circle", (0, 0), 1000,
                                                                       1000)
    np.testing.assert_array_equal(approach.waypoints, [[0, 0, 0]])


def test_loiters_the_wind_makes_unflyable_are_refused_naming_leg_and_field():
    from liepc_guidance.core.mission import TurnLimit
    from liepc_guidance.core.models import ModelParams

    p = ModelParams()
    rmin = p.min_turn_radius
    doc = {"legs": [{"type": "waypoints", "waypoints": [[1000, 0, 0]]},
                    {"type": "loiter", "pattern": "racetrack", "center": [0, 0],
                     "radius": 1.1 * rmin, "length": 2000, "altitude": 0, "duration": 60}]}
    # Calm (or no wind given): flyable.
    parse_mission(doc, rmin, airspeed=p.speed)
    # 15 m/s: downwind the ground-track radius must be R_min (165/150)^2 = 1.21 R_min.
    limit = TurnLimit(rmin, p.speed, 15.0)
    assert limit.ground_radius == pytest.approx(rmin * (165.0 / 150.0) ** 2)
    with pytest.raises(MissionError, match=r"leg 1: field 'radius'.*15.0 m/s wind.*"
                                           rf"{limit.ground_radius:.1f} m"):
        parse_mission(doc, rmin, airspeed=p.speed, wind_speed=15.0)
    # Wide enough for the wind: accepted.
    doc["legs"][1]["radius"] = 1.25 * rmin
    parse_mission(doc, rmin, airspeed=p.speed, wind_speed=15.0)


def test_the_supervisor_checks_loiters_against_the_configured_wind():
    from dataclasses import replace

    from liepc_guidance.core.supervisor_io import SupervisorSettings, parse_document

    calm = SupervisorSettings()
    rmin = calm.config.params.min_turn_radius
    doc = yaml.safe_dump({"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0],
                                    "radius": round(1.1 * rmin), "altitude": 0,
                                    "duration": 60}]}).encode()
    assert parse_document(doc, calm).legs[0].radius == round(1.1 * rmin)
    windy = replace(calm, config=replace(calm.config,
                                         params=replace(calm.config.params, wind=(15.0, 0.0))))
    with pytest.raises(MissionError, match="leg 0: field 'radius'.*15.0 m/s wind"):
        parse_document(doc, windy)

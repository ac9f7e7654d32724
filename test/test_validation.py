"""Validation ranges of mission fields and the YAML 1.2 reading of mission documents (issue 16).

Every length, radius, count and angle of a mission has a finite documented range
(docs/RELIABILITY.md, "Mission field ranges"); values outside are rejected with a message
naming the leg and field. YAML 1.1 surprises (sexagesimal numbers, ``1_000``, ``yes``)
stay strings, so a number field holding one is rejected instead of read as a number.
"""

import math

import pytest

from liepc_guidance.core.mission import (
    MAX_ACCEPTANCE_RADIUS,
    MAX_DURATION,
    MAX_HEADING_DEG,
    MAX_TURNS,
    MissionError,
    parse_mission,
)
from liepc_guidance.core.mission_document import load_yaml12
from liepc_guidance.core.models import ModelParams

RMIN = ModelParams().min_turn_radius


def _waypoints(**fields) -> dict:
    return {"legs": [{"type": "waypoints", "waypoints": [[1000, 0, 0], [1000, 1000, 100]],
                      **fields}]}


def _loiter(**fields) -> dict:
    return {"legs": [{"type": "loiter", "pattern": "racetrack", "center": [0, 0],
                      "radius": 1000, "length": 2000, "altitude": 500, **fields}]}


@pytest.mark.parametrize(("doc", "field"), [
    (_waypoints(acceptance_radius=1e308), "acceptance_radius"),
    (_waypoints(acceptance_radius=MAX_ACCEPTANCE_RADIUS * 1.0001), "acceptance_radius"),
    (_loiter(turns=1e308), "turns"),
    (_loiter(turns=MAX_TURNS + 1), "turns"),
    (_loiter(duration=MAX_DURATION * 2), "duration"),
    (_loiter(heading_deg=1e308), "heading_deg"),
    (_loiter(heading_deg=-MAX_HEADING_DEG - 0.5), "heading_deg"),
    (_loiter(radius=1e308), "radius"),
    (_loiter(length=1e300), "length"),
    (_loiter(altitude=-1e12), "altitude"),
])
def test_values_beyond_the_documented_range_are_rejected_by_name(doc, field):
    with pytest.raises(MissionError, match=f"leg 0: field '{field}'"):
        parse_mission(doc, RMIN)


@pytest.mark.parametrize("doc", [
    _waypoints(acceptance_radius=MAX_ACCEPTANCE_RADIUS),
    _loiter(turns=MAX_TURNS),
    _loiter(duration=MAX_DURATION),
    _loiter(heading_deg=MAX_HEADING_DEG),
    _loiter(heading_deg=-MAX_HEADING_DEG),
])
def test_values_at_the_range_boundary_are_accepted(doc):
    parse_mission(doc, RMIN)


@pytest.mark.parametrize(("text", "expected"), [
    ("12:30:45", "12:30:45"),      # YAML 1.1: sexagesimal 45045
    ("1_000", "1_000"),            # YAML 1.1: 1000
    ("yes", "yes"), ("no", "no"), ("on", "on"), ("off", "off"),
    ("2001-01-01", "2001-01-01"),  # YAML 1.1: a date
    ("true", True), ("False", False), ("~", None), ("null", None),
    ("017", 17), ("0x1f", 31), ("0o17", 15), ("-3", -3),
    ("1.5e3", 1500.0), ("1e3", 1000.0), (".5", 0.5), ("-.inf", -math.inf),
])
def test_yaml_is_read_with_the_1_2_core_schema(text, expected):
    assert load_yaml12(f"v: {text}")["v"] == expected


def test_yaml_nan_is_a_float():
    assert math.isnan(load_yaml12("v: .nan")["v"])


@pytest.mark.parametrize("value", ["12:30:45", "1_000", "yes"])
def test_yaml_1_1_numbers_in_a_number_field_are_rejected(value):
    text = ("legs:\n  - type: loiter\n    pattern: circle\n    center: [0, 0]\n"
            f"    radius: {value}\n    altitude: 500\n")
    with pytest.raises(MissionError, match="field 'radius' must be a number"):
        parse_mission(text, RMIN)


def test_yaml_merge_keys_are_not_expanded():
    text = ("base: &b {type: loiter}\nlegs:\n  - <<: *b\n    pattern: circle\n"
            "    center: [0, 0]\n    radius: 1000\n    altitude: 500\n")
    with pytest.raises(MissionError, match="unknown field"):
        parse_mission(text, RMIN)

"""Geodetic missions: WGS-84 round trips to millimetres, origins, lat/lon legs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liepc_guidance.core.geodetic import GeodeticError, Origin, parse_origin, resolve
from liepc_guidance.core.mission import MissionError, parse_mission

ZURICH = Origin(47.397742, 8.545594, 488.0)


@settings(max_examples=200, deadline=None)
@given(lat=st.floats(-80, 80), lon=st.floats(-180, 180), alt=st.floats(-400, 5000),
       e=st.floats(-20_000, 20_000), n=st.floats(-20_000, 20_000), u=st.floats(-500, 3000))
def test_enu_geodetic_round_trip_to_a_millimetre(lat, lon, alt, e, n, u):
    origin = Origin(lat, lon, alt)
    back = origin.to_enu(*origin.to_geodetic(e, n, u))
    assert math.dist(back, (e, n, u)) < 1e-3


def test_known_offsets_match_the_ellipsoid():
    """1 arc-minute of latitude at 47.4 deg is 1853.4 m of northing (WGS-84 meridian arc)."""
    e, n, u = ZURICH.to_enu(ZURICH.lat + 1 / 60, ZURICH.lon, ZURICH.alt)
    # meridian radius M = a(1-e^2)/(1-e^2 sin^2 phi)^1.5 at the mid latitude, plus the height
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = math.radians(ZURICH.lat + 1 / 120)
    m = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5
    assert n == pytest.approx((m + ZURICH.alt) * math.radians(1 / 60), abs=0.01)
    assert abs(e) < 1e-6
    assert u == pytest.approx(-n * n / (2 * 6.37e6), abs=0.01)  # the earth curves away


def test_parse_origin_forms_and_errors():
    assert parse_origin({"lat": 1, "lon": 2, "alt": 3}) == Origin(1, 2, 3)
    assert parse_origin([1, 2, 3]) == Origin(1, 2, 3)
    with pytest.raises(GeodeticError, match="lat"):
        parse_origin({"lon": 2, "alt": 3})
    with pytest.raises(GeodeticError, match="latitude 95"):
        parse_origin([95, 0, 0])
    with pytest.raises(GeodeticError, match="unknown"):
        parse_origin({"lat": 1, "lon": 2, "alt": 3, "height": 4})


def test_lla_waypoints_and_centres_parse_to_enu():
    wp = ZURICH.to_geodetic(1000.0, 500.0, 120.0)
    c = ZURICH.to_geodetic(-800.0, 300.0, 150.0)
    doc = {"origin": ZURICH.as_dict(), "legs": [
        {"type": "waypoints", "waypoints_lla": [list(wp)]},
        {"type": "waypoints", "waypoints": [[0, 0, 100]]},
        {"type": "loiter", "pattern": "circle", "center_lla": list(c), "radius": 500, "turns": 1}]}
    m = parse_mission(doc)
    assert m.origin == ZURICH
    np.testing.assert_allclose(m.legs[0].waypoints[0], [1000, 500, 120], atol=1e-3)
    np.testing.assert_allclose(m.legs[1].waypoints[0], [0, 0, 100], atol=1e-9)
    np.testing.assert_allclose([*m.legs[2].center, m.legs[2].altitude], [-800, 300, 150],
                               atol=1e-3)
    # the accepted document keeps the geodetic form (mission/active carries the origin)
    assert m.to_dict()["legs"][0]["waypoints_lla"] == [list(wp)]


def test_a_document_origin_is_re_expressed_about_the_node_origin():
    other = Origin(*ZURICH.to_geodetic(3000.0, -2000.0, 10.0))
    doc = {"origin": other.as_dict(), "legs": [
        {"type": "waypoints", "waypoints": [[100.0, 200.0, 50.0]]},
        {"type": "loiter", "pattern": "circle", "center": [0.0, 0.0], "altitude": 80.0,
         "radius": 500, "turns": 1}]}
    m = parse_mission(doc, origin=ZURICH)
    assert m.origin == ZURICH
    expected = ZURICH.to_enu(*other.to_geodetic(100.0, 200.0, 50.0))
    np.testing.assert_allclose(m.legs[0].waypoints[0], expected, atol=1e-3)
    assert math.dist(m.legs[0].waypoints[0][:2], (3100.0, -1800.0)) < 1.0
    np.testing.assert_allclose(m.legs[1].center, ZURICH.to_enu(*other.to_geodetic(0, 0, 80))[:2],
                               atol=1e-3)
    # and back: the same mission about `other` gives the document's own numbers
    back = parse_mission(parse_mission(doc, origin=ZURICH).to_dict(), origin=other)
    np.testing.assert_allclose(back.legs[0].waypoints[0], [100, 200, 50], atol=1e-3)


def test_errors_name_the_field():
    with pytest.raises(MissionError, match="no origin"):
        parse_mission({"legs": [{"type": "waypoints", "waypoints_lla": [[47, 8, 500]]}]})
    with pytest.raises(MissionError, match="not both"):
        parse_mission({"origin": [47, 8, 0], "legs": [
            {"type": "waypoints", "waypoints_lla": [[47, 8, 500]], "waypoints": [[0, 0, 0]]}]})
    with pytest.raises(MissionError, match="leg 0: waypoint 0"):
        parse_mission({"origin": [47, 8, 0], "legs": [
            {"type": "waypoints", "waypoints_lla": [[47, 8]]}]})
    with pytest.raises(MissionError, match="center_lla"):
        parse_mission({"origin": [47, 8, 0], "legs": [
            {"type": "loiter", "pattern": "circle", "center_lla": [47, 8, 100],
             "altitude": 100, "radius": 500}]})
    # without an origin anywhere, an ENU mission is unchanged
    assert parse_mission({"legs": [{"type": "waypoints", "waypoints": [[1, 2, 3]]}]}).origin is None
    assert resolve({"legs": []})[1] is None

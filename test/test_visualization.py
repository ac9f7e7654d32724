"""Mission plan, markers and /tf transform builders (core/plan_geometry, ros/visualization)."""

import math

import numpy as np
import pytest

from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.plan_geometry import ShapeKind, plan_points, plan_shapes
from liepc_guidance.core.switching import SwitchParams, switch_distance

pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from visualization_msgs.msg import Marker

from liepc_guidance.ros.conversions import fill_odometry
from liepc_guidance.ros.visualization import (
    plan_markers,
    plan_path,
    transform_from_odometry,
)

DOC = {"legs": [
    {"type": "waypoints", "waypoints": [[0, 0, 100], [2000, 0, 100], [2000, 2000, 150]],
     "acceptance_radius": 40},
    {"type": "loiter", "pattern": "racetrack", "center": [0, 2000], "radius": 500,
     "length": 1000, "altitude": 150, "direction": "cw", "turns": 2}]}
R_MIN = 405.0


def _radius(points, centre):
    return [math.dist(p[:2], centre[:2]) for p in points]


def test_plan_path_follows_the_legs_and_one_lap_of_the_loiter():
    mission = parse_mission(DOC, R_MIN)
    pts = plan_points(mission)
    np.testing.assert_allclose(pts[:4], [[0, 0, 100], [0, 0, 100], [2000, 0, 100],
                                         [2000, 2000, 150]])
    loiter = pts[4:]
    assert len(loiter) == 361 and np.all(loiter[:, 2] == 150.0)
    np.testing.assert_allclose(loiter[0], loiter[-1], atol=1e-6)  # a closed lap
    msg = plan_path(mission, "map", Time(sec=3))
    assert msg.header.frame_id == "map" and len(msg.poses) == len(pts)
    assert msg.poses[2].pose.position.x == 2000.0 and msg.poses[0].pose.orientation.w == 1.0


def test_markers_show_acceptance_and_switch_circles_and_loiter_patterns():
    mission = parse_mission(DOC, R_MIN)
    shapes = plan_shapes(mission, R_MIN)
    by_ns = {}
    for s in shapes:
        by_ns.setdefault(s.ns, []).append(s)
    for ns, group in by_ns.items():
        assert len({s.ident for s in group}) == len(group), f"duplicate ids in {ns}"
    assert len(by_ns["waypoints"]) == 3 and len(by_ns["acceptance"]) == 3
    for s, wp in zip(by_ns["acceptance"], mission.legs[0].waypoints, strict=True):
        assert _radius(s.points, wp) == pytest.approx([40.0] * len(s.points))
    # one switch circle: at the 90 deg turn of waypoint 1 (R_din = R_min tan 45 deg)
    (sw,) = by_ns["switch"]
    wps = mission.legs[0].waypoints
    expected = switch_distance(wps[0], wps[1], wps[2], R_MIN, SwitchParams(acceptance_radius=40))
    assert expected == pytest.approx(R_MIN)
    assert _radius(sw.points, wps[1]) == pytest.approx([expected] * len(sw.points))
    (loiter,) = by_ns["loiters"]
    assert loiter.kind is ShapeKind.LINE_STRIP and {p[2] for p in loiter.points} == {150.0}
    assert "racetrack cw" in by_ns["loiter_labels"][0].text
    array = plan_markers(mission, R_MIN, SwitchParams(), "map", Time())
    assert array.markers[0].action == Marker.DELETEALL
    lines = [m for m in array.markers if m.type == Marker.LINE_STRIP]
    assert all(m.scale.x > 0 and m.points for m in lines)
    texts = [m for m in array.markers if m.type == Marker.TEXT_VIEW_FACING]
    assert {m.text for m in texts} >= {"L0 W0", "L0 W1", "L0 W2"}


def test_tf_transform_is_the_odometry_pose():
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = "map", "base_link"
    fill_odometry(odom, 1_500_000_000, np.array([10.0, 20.0, 30.0, 0.5, 0.02]), 0.3,
                  np.array([100.0, 50.0, 3.0]))
    t = transform_from_odometry(odom)
    assert (t.header.frame_id, t.child_frame_id) == ("map", "base_link")
    assert (t.header.stamp.sec, t.header.stamp.nanosec) == (1, 500_000_000)
    assert (t.transform.translation.x, t.transform.translation.y,
            t.transform.translation.z) == (10.0, 20.0, 30.0)
    assert t.transform.rotation == odom.pose.pose.orientation

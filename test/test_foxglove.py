"""Bags for Foxglove: zstd-compressed recordings and the --foxglove copy.

Each is checked with both readers: rosbags, and mcap + mcap-ros2-support.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from liepc_guidance.bags import analysis
from liepc_guidance.bags.writer import SplitBagWriter, jazzy_typestore, write_flight_bag
from liepc_guidance.core.geodetic import Origin
from liepc_guidance.core.metrics import FlightSeries
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.types import GuidanceConfig
from liepc_guidance.tools.simulator import simulate

ORIGIN = Origin(47.397742, 8.545594, 488.0)
DOC = ("name: geo\norigin: {lat: 47.397742, lon: 8.545594, alt: 488.0}\nlegs:\n"
       "  - type: waypoints\n    waypoints_lla: [[47.4060, 8.5456, 588.0]]\n"
       "  - type: loiter\n    pattern: circle\n    center: [0, 0]\n    radius: 1000\n"
       "    altitude: 100\n    turns: 0.5\n")


@pytest.fixture(scope="module")
def geo_bag(tmp_path_factory) -> Path:
    mission = parse_mission(DOC, GuidanceConfig().params.min_turn_radius)
    result = simulate(mission, GuidanceConfig(), np.zeros(5), t_max=120.0)
    bag = tmp_path_factory.mktemp("geo") / "flight"
    write_flight_bag(bag, FlightSeries.from_sim_result(result), DOC)
    return bag


def _mcap_files(bag: Path) -> list[Path]:
    return sorted(bag.rglob("*.mcap"))


def test_split_writer_zstd_chunks_read_back_with_both_readers(geo_bag, tmp_path):
    """The recorder's storage with --compression zstd: smaller, intact for both readers."""
    sizes = {}
    typestore = jazzy_typestore()
    with AnyReader([geo_bag], default_typestore=typestore) as reader:
        rows = [(c.topic, c.msgtype, ns, bytes(raw)) for c, ns, raw in reader.messages()]
    for compression in ("none", "zstd"):
        out = tmp_path / compression
        with SplitBagWriter(out, "mcap", compression=compression) as bag:
            handles = {}
            for topic, msgtype, ns, raw in rows:
                if topic not in handles:
                    handles[topic] = bag.add_topic(topic, msgtype)
                bag.write(handles[topic], ns, raw)
        sizes[compression] = sum(p.stat().st_size for p in _mcap_files(out))
        with AnyReader([out], default_typestore=typestore) as reader:
            assert [bytes(raw) for _, _, raw in reader.messages()] == [r[3] for r in rows]
        with open(_mcap_files(out)[0], "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            chunks = reader.get_summary().chunk_indexes
            assert {c.compression for c in chunks} == ({"zstd"} if compression == "zstd"
                                                       else {""})
            assert sum(1 for _ in reader.iter_decoded_messages()) == len(rows)
    ratio = sizes["none"] / sizes["zstd"]
    print(f"zstd: {sizes['none']} -> {sizes['zstd']} bytes, {ratio:.1f}x smaller")
    assert ratio > 2.0


def test_foxglove_copy_has_tf_plan_markers_and_navsat(geo_bag, tmp_path, capsys):
    out = tmp_path / "foxglove"
    code = analysis.main([str(geo_bag), "--out", str(tmp_path / "report"), "--foxglove",
                          str(out), "--no-progress"])
    assert code == 0
    assert "Foxglove copy" in capsys.readouterr().out
    typestore = jazzy_typestore()
    with AnyReader([out], default_typestore=typestore) as reader:
        topics = {c.topic: c for c in reader.connections}
        assert {"/tf", "/mission/plan", "/mission/markers", "/navsat", "/odom"} <= set(topics)
        odoms, tfs, fixes = [], [], []
        for c, _, raw in reader.messages():
            if c.topic in ("/odom", "/tf", "/navsat"):
                msg = reader.deserialize(raw, c.msgtype)
                {"/odom": odoms, "/tf": tfs, "/navsat": fixes}[c.topic].append(msg)
        qos = topics["/mission/markers"].ext.offered_qos_profiles[0]
        assert qos.durability.name == "TRANSIENT_LOCAL"
    assert len(tfs) == len(odoms)
    t = tfs[100].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ("map", "base_link")
    assert t.transform.translation.x == odoms[100].pose.pose.position.x
    assert 0 < len(fixes) <= len(odoms) / 4           # <= 10 Hz of 50 Hz odometry
    fix = fixes[-1]
    e, n, u = ORIGIN.to_enu(fix.latitude, fix.longitude, fix.altitude)
    stamps = [o.header.stamp.sec * 10**9 + o.header.stamp.nanosec for o in odoms]
    k = stamps.index(fix.header.stamp.sec * 10**9 + fix.header.stamp.nanosec)
    p = odoms[k].pose.pose.position
    assert math.dist((e, n, u), (p.x, p.y, p.z)) < 1e-3
    # the second reader: mcap + mcap-ros2-support decodes the added types
    with open(_mcap_files(out)[0], "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert {c.compression for c in reader.get_summary().chunk_indexes} == {"zstd"}
        found = {}
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/mission/markers", "/mission/plan"]):
            found[channel.topic] = msg
    markers = found["/mission/markers"].markers
    assert markers[0].action == 3 and {m.ns for m in markers} >= {
        "plan", "waypoints", "acceptance", "loiters", "labels"}
    plan = found["/mission/plan"]
    first = plan.poses[1].pose.position                # the lat/lon waypoint, about the origin
    np.testing.assert_allclose([first.x, first.y, first.z],
                               ORIGIN.to_enu(47.4060, 8.5456, 588.0), atol=1e-3)

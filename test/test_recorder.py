"""Recorder: split bag storage, and the recorder node over loopback DDS.

The node tests publish known messages from this process (``SyntheticTraffic``, its own
rclpy context, so pytest keeps its signal handlers) to a ``recorder`` subprocess and read
the bag back with rosbags and, for MCAP, with the independent ``mcap`` + ``mcap_ros2``
readers.
"""

import signal
import time
import uuid

import pytest
import yaml
from rosbags.rosbag2 import Reader

from liepc_guidance.bags.reader import recorder_losses
from liepc_guidance.bags.writer import (
    BagWriteError,
    SplitBagWriter,
    _FlightMessages,
    jazzy_typestore,
)
from liepc_guidance.ros.recorder import parse_args
from liepc_guidance.tools.bench.recording import (
    RecorderProbe,
    SyntheticTraffic,
    start_recorder,
    stop_recorder,
    wait_for_subscribers,
)

RATE = 50.0


def _metadata(bag):
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def _vector(build, ns):
    return build.serialize(build.vector3_stamped(ns, "base_link", ns * 1e-9, 0.0, 0.0))


# -- split storage (no DDS) ------------------------------------------------------------------


@pytest.mark.parametrize("storage, ext", [("mcap", ".mcap"), ("sqlite3", ".db3")])
def test_splits_by_duration_keep_one_bag_with_all_messages(tmp_path, storage, ext):
    build = _FlightMessages(jazzy_typestore())
    bag = tmp_path / "run"
    with SplitBagWriter(bag, storage, max_duration=1.0) as writer:
        a = writer.add_topic("/cmd", "geometry_msgs/msg/Vector3Stamped")
        for k in range(250):  # 5 s at 50 Hz
            writer.write(a, k * 20_000_000, _vector(build, k * 20_000_000))
    meta = _metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    assert meta["relative_file_paths"] == [f"run_{i}{ext}" for i in range(5)]
    assert [f["message_count"] for f in meta["files"]] == [50] * 5
    assert meta["message_count"] == 250
    assert meta["topics_with_message_count"][0]["message_count"] == 250
    assert meta["duration"]["nanoseconds"] == 249 * 20_000_000
    assert sorted(p.name for p in bag.iterdir()) == sorted(["metadata.yaml",
                                                            *meta["relative_file_paths"]])
    with Reader(bag) as reader:
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == [k * 20_000_000 for k in range(250)]


def test_split_by_size(tmp_path):
    build = _FlightMessages(jazzy_typestore())
    size = len(_vector(build, 0)) + 31
    with SplitBagWriter(tmp_path / "b", max_bytes=10 * size) as writer:
        a = writer.add_topic("/cmd", "geometry_msgs/msg/Vector3Stamped")
        for k in range(35):
            writer.write(a, k, _vector(build, k))
    assert [f["message_count"] for f in _metadata(tmp_path / "b")["files"]] == [10, 10, 10, 5]


def test_an_unclosed_bag_opens_with_its_closed_splits(tmp_path):
    """What a SIGKILL leaves: closed splits listed and readable, the open one staged."""
    build = _FlightMessages(jazzy_typestore())
    bag = tmp_path / "k"
    writer = SplitBagWriter(bag, max_duration=1.0)
    writer.open()
    with Reader(bag) as reader:  # before the first split closes: an empty bag that opens
        assert reader.message_count == 0
    a = writer.add_topic("/cmd", "geometry_msgs/msg/Vector3Stamped")
    b = writer.add_topic("/mission", "std_msgs/msg/String")
    writer.write(b, 0, build.serialize(build.string("name: m")))
    for k in range(120):
        writer.write(a, k * 20_000_000, _vector(build, k * 20_000_000))
    # no close(): the process "dies" here
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert reader.message_count == sum(1 for _ in reader.messages()) == 101
    assert counts == {"/cmd": 100, "/mission": 1}
    assert (bag / "k_2" / "k_2.mcap").exists()  # the split being written, not listed


def test_writer_refuses_existing_data_and_unknown_types(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("data")
    with pytest.raises(BagWriteError, match="not an empty directory"):
        SplitBagWriter(tmp_path / "full").open()
    with SplitBagWriter(tmp_path / "ok") as writer:
        with pytest.raises(BagWriteError, match="unknown to the ROS 2 Jazzy typestore"):
            writer.add_topic("/x", "my_msgs/msg/Nothing")
        with pytest.raises(BagWriteError, match="unknown storage"):
            SplitBagWriter(tmp_path / "other", storage="rosbag1")


def test_cli_arguments():
    args = parse_args(["--output", "b", "--topics", "odom", "/tf", "--max-bag-size", "1000"])
    assert args.topics == ["odom", "/tf"] and args.max_bag_size == 1000
    assert args.storage == "mcap" and args.max_bag_duration == 60.0
    with pytest.raises(SystemExit):
        parse_args(["--output", "b", "--max-bag-duration", "-1"])
    with pytest.raises(SystemExit):
        parse_args(["--output", "b", "--storage", "rosbag1"])


# -- the node over DDS ----------------------------------------------------------------------
# Each test uses its own namespace, so that other sessions that happen to share the DDS
# domain cannot add messages to the relative topics; /clock and /diagnostics are absolute,
# so for those the test checks that every message it published was recorded.


@pytest.fixture
def ros():
    """A fresh context and namespaced node per test (latched publishers must not leak)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from liepc_guidance.ros.environment import ensure_localhost_discovery

    ensure_localhost_discovery()
    context = rclpy.Context()
    rclpy.init(context=context)
    namespace = f"/rec{uuid.uuid4().hex[:10]}"
    node = rclpy.create_node("recorder_test_publisher", namespace=namespace, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor, namespace
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def _start(ros, bag, extra=(), ros_args=()):
    return start_recorder(bag, extra, ["-r", f"__ns:={ros[2]}", *ros_args])


ALL = ("odom", "cmd", "mission/status", "/clock", "guidance/error", "mission")


def _fly(ros, proc, bag, steps, listening=ALL, mission="name: test\nlegs: []\n"):
    """Publish ``steps`` updates at 50 Hz once the recorder listens; returns the traffic.

    Starts after the recorder's first /diagnostics arrived (it has discovered us) and
    returns once it reported every odometry message received (or after 10 s).
    """
    node, executor, namespace = ros
    traffic = SyntheticTraffic(node, RATE, status_every=25)
    probe = RecorderProbe(node, executor, bag)
    if not (wait_for_subscribers(node, executor, listening)
            and probe.wait(lambda: probe.values is not None, 15.0)):
        proc.kill()
        pytest.fail(f"recorder did not come up: {proc.communicate()[1]}")
    traffic.publish_mission(mission)
    t0 = time.monotonic()
    for k in range(steps):
        traffic.step()
        executor.spin_once(timeout_sec=0)
        time.sleep(max(0.0, t0 + (k + 1) / RATE - time.monotonic()))
    probe.wait(lambda: probe.received(f"{namespace}/odom") >= steps, 10.0)
    return traffic


EXPECTED_TYPES = {
    "odom": "nav_msgs/msg/Odometry", "cmd": "geometry_msgs/msg/Vector3Stamped",
    "guidance/reference": "geometry_msgs/msg/PoseStamped",
    "guidance/error": "geometry_msgs/msg/Vector3Stamped", "/clock": "rosgraph_msgs/msg/Clock",
    "mission": "std_msgs/msg/String", "mission/active": "std_msgs/msg/String",
    "mission/status": "diagnostic_msgs/msg/DiagnosticStatus",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
PUBLISHED_AS = {"odom": "odom", "cmd": "cmd", "guidance/reference": "reference",
                "guidance/error": "error", "mission": "mission", "mission/active": "active",
                "mission/status": "status"}


def _name(ns, topic):
    return topic if topic.startswith("/") else f"{ns}/{topic}"


def _stamp(msg_time):
    return msg_time.sec * 10**9 + msg_time.nanosec


@pytest.mark.ros
def test_round_trip_mcap_with_sim_time_and_sigint(ros, tmp_path):
    ns = ros[2]
    bag = tmp_path / "flight"
    proc = _start(ros, bag, ["--max-bag-duration", "0"], ["-p", "use_sim_time:=true"])
    traffic = _fly(ros, proc, bag, 100)
    code, out, err = stop_recorder(proc, signal.SIGINT)
    assert code == 0, err
    assert "Traceback" not in err
    assert f"{ns}/odom: 100" in out and "wrote" in out
    sent = traffic.sent
    ts = jazzy_typestore()
    with Reader(bag) as reader:  # rosbags
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        by_topic = {c.topic: c for c in reader.connections}
        odom = [(t, ts.deserialize_cdr(d, "nav_msgs/msg/Odometry"))
                for _, t, d in reader.messages(connections=[by_topic[f"{ns}/odom"]])]
        clock = {_stamp(ts.deserialize_cdr(d, "rosgraph_msgs/msg/Clock").clock)
                 for _, _, d in reader.messages(connections=[by_topic["/clock"]])}
    assert types == {_name(ns, t): v for t, v in EXPECTED_TYPES.items()}
    for topic, key in PUBLISHED_AS.items():
        assert counts[_name(ns, topic)] == len(sent[key]), topic  # nothing dropped
    assert {stamp for (stamp,) in sent["clock"]} <= clock  # every /clock we sent is there
    assert counts["/diagnostics"] >= len(sent["diag"])  # + the recorder's own
    assert qos[f"{ns}/mission"][0].durability.name == "TRANSIENT_LOCAL"
    # the graph reports reliability and durability (DDS does not announce history/depth)
    assert qos[f"{ns}/odom"][0].reliability.name == "RELIABLE"
    assert qos[f"{ns}/odom"][0].durability.name == "VOLATILE"
    for (_, msg), expect in zip((odom[0], odom[-1]), (sent["odom"][0], sent["odom"][-1]),
                                strict=True):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        assert (_stamp(msg.header.stamp), p.x, p.y, p.z, q.z, q.w) == expect
        assert (msg.header.frame_id, msg.child_frame_id) == ("map", "base_link")
    # message time = receive time in simulated time (the latest /clock): close to the
    # odometry stamp (a stalled recorder can lag a little); wall time would be ~1.8e9 s away
    assert max(abs(_stamp(msg.header.stamp) - t) for t, msg in odom) <= 2e9

    from mcap_ros2.reader import read_ros2_messages  # the independent reader

    files = sorted(bag.glob("*.mcap"))
    assert [f.name for f in files] == ["flight_0.mcap"]
    mcap_counts: dict[str, int] = {}
    first = last = None
    for m in read_ros2_messages(str(files[0])):
        mcap_counts[m.channel.topic] = mcap_counts.get(m.channel.topic, 0) + 1
        if m.channel.topic == f"{ns}/odom":
            first = first or m.ros_msg
            last = m.ros_msg
    assert mcap_counts == counts
    assert first.pose.pose.position.x == sent["odom"][0][1]
    assert last.pose.pose.position.z == sent["odom"][-1][3]
    assert _metadata(bag)["version"] == 9


@pytest.mark.ros
def test_sqlite3_storage_and_sigterm(ros, tmp_path):
    ns = ros[2]
    bag = tmp_path / "sq"
    proc = _start(ros, bag, ["--storage", "sqlite3", "--topics", "odom", "cmd", "mission"])
    traffic = _fly(ros, proc, bag, 50, listening=("odom", "cmd", "mission"))
    code, out, err = stop_recorder(proc, signal.SIGTERM)
    assert code == 0, err
    meta = _metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == "sqlite3"
    assert meta["relative_file_paths"] == ["sq_0.db3"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {f"{ns}/odom": 50, f"{ns}/cmd": 50, f"{ns}/mission": 1}
    assert meta["message_count"] == 101
    with Reader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == 101
        assert {c.topic: c.msgcount for c in reader.connections} == counts
    assert len(traffic.sent["odom"]) == 50


@pytest.mark.ros
def test_sigkill_loses_at_most_the_last_split(ros, tmp_path):
    from mcap.reader import make_reader

    bag = tmp_path / "killed"
    # split by size, not duration: receive times bunch up when a loaded machine stalls the
    # recorder, but ~1 kB per update gives a fixed number of splits (about 7 of 20 kB)
    proc = _start(ros, bag, ["--max-bag-duration", "0", "--max-bag-size", "20000"])
    node, executor, _ = ros
    _fly(ros, proc, bag, 125)
    probe = RecorderProbe(node, executor, bag)  # and wait until its queue is written
    probe.wait(lambda: (probe.values or {}).get("queued") == "0", 5.0)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=10)
    meta = _metadata(bag)
    files = meta["relative_file_paths"]
    assert len(files) >= 3, meta
    with Reader(bag) as reader:
        total = sum(1 for _ in reader.messages())
        odom = {c.topic: c.msgcount for c in reader.connections}[f"{ros[2]}/odom"]
    assert total == meta["message_count"] == sum(f["message_count"] for f in meta["files"])
    assert 0 < odom <= 125, odom  # the closed splits' odometry survived the kill
    for name in files:  # each closed split is complete on its own (summary, footer)
        with open(bag / name, "rb") as fh:
            summary = make_reader(fh).get_summary()
        assert summary is not None and summary.statistics.message_count > 0, name
    # besides the listed files only the split being written (its staging folder) remains
    # (nothing at all if the kill came between closing one split and opening the next)
    extra = {p.name for p in bag.iterdir()} - {"metadata.yaml", *files}
    assert extra <= {f"killed_{len(files)}", f"killed_{len(files)}.mcap"}, extra


@pytest.mark.ros
def test_existing_output_is_refused(tmp_path):
    (tmp_path / "x").write_text("keep me")
    proc = start_recorder(tmp_path)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert "exists and is not an empty directory" in err and "Traceback" not in err
    assert (tmp_path / "x").read_text() == "keep me"


@pytest.mark.ros
def test_lost_messages_are_counted(ros, tmp_path):
    """A stalled recorder reports exactly the messages it lost.

    Stopped (SIGSTOP) while 50 Hz traffic goes on, it loses what the publishers' history
    (depth 50) no longer holds; it must say so, and count exactly those.
    """
    node, executor, ns = ros
    bag = tmp_path / "stalled"
    proc = _start(ros, bag, ["--topics", "odom"])
    traffic = SyntheticTraffic(node, RATE)
    probe = RecorderProbe(node, executor, bag)
    assert wait_for_subscribers(node, executor, ["odom"])
    assert probe.wait(lambda: probe.values is not None, 15.0)
    t0 = time.monotonic()
    for k in range(200):  # 4 s; the recorder is stopped for 2.4 s (120 messages) of it
        if k == 40:
            proc.send_signal(signal.SIGSTOP)
        if k == 160:
            proc.send_signal(signal.SIGCONT)
        traffic.step()
        time.sleep(max(0.0, t0 + (k + 1) / RATE - time.monotonic()))
    probe.wait(lambda: probe.received(f"{ns}/odom") + int(
        (probe.values or {}).get(f"lost {ns}/odom", 0)) >= 200, 10.0)
    code, out, err = stop_recorder(proc, signal.SIGINT)
    assert code == 0, err
    with Reader(bag) as reader:
        recorded = {c.topic: c.msgcount for c in reader.connections}[f"{ns}/odom"]
    # whether DDS could buffer the whole stall depends on the transport (shared memory
    # queues hold a few hundred messages); either way the accounting must be exact
    line = next(x for x in out.splitlines() if x.strip().startswith(f"{ns}/odom:"))
    lost = int(line.split("(lost ")[1].split(":")[0]) if "(lost " in line else 0
    assert recorded + lost == 200, out
    assert ("were published but never received" in err) == (lost > 0)
    # the bag itself says so too (metadata.yaml custom_data), whatever reads it later
    assert recorder_losses(bag) == {f"{ns}/odom": lost}


@pytest.mark.ros
def test_bad_topic_name_is_refused_before_anything_is_created(tmp_path):
    proc = start_recorder(tmp_path / "new", ["--topics", "odom", "bad topic!"])
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert "'bad topic!': Invalid topic name" in err and "Traceback" not in err
    assert not (tmp_path / "new").exists()

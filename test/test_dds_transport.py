"""The nodes' DDS transport (docs/RELIABILITY.md "DDS transport"): UDP on 127.0.0.1 only.

``ensure_localhost_discovery`` (every entry point) gives rmw_fastrtps the loopback UDP
profile instead of its LOCALHOST transports (shared memory + UDP). A participant created
that way must have no shared-memory transport, bind only 127.0.0.1 and no multicast
group, and still talk to a peer in rmw's own LOCALHOST mode (the test process here, as a
``ros2`` CLI would be).
"""

import json
import os
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros

PROBE = r"""
import json, os, socket, time
from liepc_guidance.ros.environment import ensure_localhost_discovery
ensure_localhost_discovery()
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("transport_probe")
pub = node.create_publisher(String, "/transport_probe", 10)
time.sleep(1.0)
threads = sorted(open(f"/proc/self/task/{t}/comm").read().strip()
                 for t in os.listdir("/proc/self/task"))
inodes = set()
for fd in os.listdir("/proc/self/fd"):
    try:
        link = os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        continue
    if link.startswith("socket:["):
        inodes.add(link[8:-1])
bound = []
for line in open("/proc/self/net/udp").read().splitlines()[1:]:
    f = line.split()
    if f[9] in inodes:
        ip, port = f[1].split(":")
        bound.append(socket.inet_ntoa(bytes.fromhex(ip)[::-1]) + ":" + str(int(port, 16)))
print(json.dumps({"threads": threads, "bound": bound,
                  "range": os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"],
                  "profile": os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")}), flush=True)
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
for _ in range(100):
    pub.publish(String(data="hello"))
    time.sleep(0.05)
"""


def test_nodes_talk_udp_on_loopback_without_shared_memory():
    rclpy = pytest.importorskip("rclpy")
    from std_msgs.msg import String

    env = {k: v for k, v in os.environ.items()
           if k not in ("LIEPC_DDS_TRANSPORT", "FASTRTPS_DEFAULT_PROFILES_FILE",
                        "FASTDDS_DEFAULT_PROFILES_FILE")}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    probe = subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdout=subprocess.PIPE,
                             text=True)
    try:
        info = json.loads(probe.stdout.readline())
        assert info["range"] == "SYSTEM_DEFAULT"
        assert info["profile"].endswith("fastdds_udp_loopback.xml")
        assert not [t for t in info["threads"] if t.startswith("dds.shm")], info["threads"]
        assert info["bound"] and all(b.startswith("127.0.0.1:") for b in info["bound"]), info
        # The test process is a LOCALHOST peer with shared memory: it hears the probe.
        context = rclpy.Context()
        rclpy.init(context=context)
        try:
            node = rclpy.create_node("transport_listener", context=context)
            got = []
            node.create_subscription(String, "/transport_probe", got.append, 10)
            executor = rclpy.executors.SingleThreadedExecutor(context=context)
            executor.add_node(node)
            deadline = time.monotonic() + 30.0
            while not got and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            assert got and got[0].data == "hello"
            executor.shutdown()
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
    finally:
        probe.kill()
        probe.wait(10)

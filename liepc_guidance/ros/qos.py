"""QoS profiles of the package's topics (rclpy form)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DATA_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Sensor-data QoS (as rclpy's qos_profile_sensor_data, MAVROS's odometry): best effort,
# volatile. A best-effort reader matches best-effort and reliable writers alike.
SENSOR_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.BEST_EFFORT)
ODOM_QOS = {"sensor_data": SENSOR_QOS, "reliable": DATA_QOS}
"""The guidance node's ``odom_qos`` choices."""

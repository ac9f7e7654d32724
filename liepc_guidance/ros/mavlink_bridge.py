"""mavlink_bridge: the guidance's ``cmd`` to an autopilot, the autopilot's telemetry to ``odom``.

A pymavlink link (parameter ``connection``: ``udpin:127.0.0.1:14550``, ``tcp:127.0.0.1:5760``,
``/dev/ttyACM0,57600``, ...) to ArduPlane (GUIDED mode) or PX4 (OFFBOARD mode). The arithmetic,
frames and the link watchdog are in :mod:`liepc_guidance.core.autopilot`; docs/MAVLINK.md says
how to connect it to ArduPlane and PX4 SITL and what the pilot sees.

Out (MAVLink): HEARTBEAT at ``heartbeat_rate`` (an onboard controller), SET_ATTITUDE_TARGET at
``setpoint_rate`` while the link is up and ``cmd`` is fresh, SET_MESSAGE_INTERVAL requests
for the telemetry it needs, MAV_CMD_REQUEST_MESSAGE(HOME_POSITION) while it has no origin.
In (MAVLink): HEARTBEAT (link, mode, armed), ATTITUDE, GLOBAL_POSITION_INT or
LOCAL_POSITION_NED (+ GPS_GLOBAL_ORIGIN), VFR_HUD (airspeed), HOME_POSITION.
ROS: subscribes ``cmd`` and ``mission/active`` (its origin); publishes ``odom``
(nav_msgs/Odometry, map/base_link, the guidance's contract), ``mavlink/navsat``
(sensor_msgs/NavSatFix), ``mavlink/status`` (latched DiagnosticStatus on every change) and
``/diagnostics`` (1 Hz).
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import NavSatFix, NavSatStatus
from std_msgs.msg import String

from liepc_guidance.core.autopilot import (
    MAV_AUTOPILOT_PX4,
    LinkEvent,
    LinkState,
    LinkSupervisor,
    SetpointParams,
    SetpointShaper,
    Telemetry,
    VehicleMode,
    decode_mode,
    odometry_state,
)
from liepc_guidance.core.geodetic import GeodeticError, Origin, parse_origin
from liepc_guidance.ros.conversions import fill_odometry
from liepc_guidance.ros.params import ParamSpec, declare
from liepc_guidance.ros.qos import CMD_LATEST_QOS, DATA_QOS, LATCHED_QOS, STATUS_QOS
from liepc_guidance.ros.runtime import run_node

# A control stream wants the newest command, not a backlog: best effort, shallow.
CMD_QOS = CMD_LATEST_QOS

BRIDGE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("connection", "udpin:127.0.0.1:14550",
              "pymavlink connection string (udpin:HOST:PORT, udpout:, tcp:HOST:PORT, "
              "/dev/ttyACM0,57600)", read_only=True),
    ParamSpec("system_id", 1, "our MAVLink system id", (1, 255), read_only=True),
    ParamSpec("component_id", 191, "our component id (191 = onboard computer)", (1, 255),
              read_only=True),
    ParamSpec("target_system", 1, "the autopilot's system id", (1, 255), read_only=True),
    ParamSpec("target_component", 1, "the autopilot's component id", (1, 255), read_only=True),
    ParamSpec("setpoint_rate", 20.0, "SET_ATTITUDE_TARGET rate, Hz (>= 10)", (10.0, 200.0),
              read_only=True),
    ParamSpec("heartbeat_rate", 1.0, "our HEARTBEAT rate, Hz", (0.2, 10.0), read_only=True),
    ParamSpec("telemetry_rate", 25.0,
              "rate asked of the autopilot for ATTITUDE, position and VFR_HUD, Hz (0 = ask "
              "nothing: the autopilot's stream rates, e.g. ArduPilot SRn_*)", (0.0, 200.0),
              read_only=True),
    ParamSpec("link_timeout", 3.0,
              "no autopilot HEARTBEAT for this long = link lost: setpoints stop, s",
              (0.5, 60.0), read_only=True),
    ParamSpec("cmd_timeout", 0.5,
              "no cmd for this long = the guidance is silent: setpoints stop, s", (0.05, 10.0),
              read_only=True),
    ParamSpec("origin", Parameter.Type.DOUBLE_ARRAY,
              "map origin [lat deg, lon deg, alt m AMSL] (unset = the origin of mission/active, "
              "else the autopilot's HOME_POSITION)", read_only=True),
    ParamSpec("position_source", "global",
              "global: GLOBAL_POSITION_INT; local: LOCAL_POSITION_NED about the EKF origin",
              choices=("global", "local"), read_only=True),
    ParamSpec("trim_pitch_deg", 2.0, "pitch at level cruise (trim angle of attack), deg",
              (-15.0, 15.0), read_only=True),
    ParamSpec("gamma_max_deg", 15.0, "bound of the integrated flight-path angle, deg",
              (0.5, 45.0), read_only=True),
    ParamSpec("pitch_max_deg", 25.0, "bound of the pitch sent, deg", (1.0, 60.0),
              read_only=True),
    ParamSpec("thrust_mode", "autopilot",
              "autopilot: throttle left to the autopilot (ArduPlane TECS); airspeed: trim + "
              "gains (required for PX4 offboard)", choices=("autopilot", "airspeed"),
              read_only=True),
    ParamSpec("airspeed", 20.0, "airspeed held by thrust_mode airspeed, m/s", (1.0, 1000.0),
              read_only=True),
    ParamSpec("trim_thrust", 0.5, "thrust at level cruise, 0..1", (0.0, 1.0), read_only=True),
    ParamSpec("thrust_per_airspeed", 0.05, "thrust per m/s of airspeed error", (0.0, 1.0),
              read_only=True),
    ParamSpec("thrust_per_gamma", 1.0, "thrust per unit sin(gamma) of the climb command",
              (0.0, 5.0), read_only=True),
    ParamSpec("frame_id", "map", "odom header.frame_id", read_only=True),
    ParamSpec("child_frame_id", "base_link", "odom child_frame_id", read_only=True),
)
COUNTERS = ("mavlink_received", "heartbeats_received", "setpoints_sent", "cmd_received",
            "cmd_nonfinite", "odom_published", "link_losses", "setpoints_withheld")


def setpoint_params(v: dict) -> SetpointParams:
    """SetpointParams from the parameter values (degrees converted)."""
    return SetpointParams(
        trim_pitch=math.radians(v["trim_pitch_deg"]), gamma_max=math.radians(v["gamma_max_deg"]),
        pitch_max=math.radians(v["pitch_max_deg"]), thrust_mode=v["thrust_mode"],
        airspeed=float(v["airspeed"]), trim_thrust=float(v["trim_thrust"]),
        thrust_per_airspeed=float(v["thrust_per_airspeed"]),
        thrust_per_gamma=float(v["thrust_per_gamma"]))


def origin_param(raw) -> Origin | None:
    """The ``origin`` parameter, or None when unset/empty."""
    if raw is None or len(raw) == 0:
        return None
    try:
        return parse_origin(list(raw), "parameter origin")
    except GeodeticError as exc:
        raise ValueError(str(exc)) from None


class MavlinkBridge(Node):
    """ROS <-> MAVLink adapter around the core's SetpointShaper and LinkSupervisor."""

    def __init__(self, **kwargs) -> None:
        super().__init__("mavlink_bridge", parameter_overrides=[
            Parameter("start_type_description_service", value=False)], **kwargs)
        v = declare(self, BRIDGE_PARAMETERS)
        self.values = v
        self.shaper = SetpointShaper(setpoint_params(v))
        self.link = LinkSupervisor(link_timeout=v["link_timeout"], cmd_timeout=v["cmd_timeout"])
        self.telemetry = Telemetry()
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.origin = origin_param(v["origin"])
        self.origin_source = "parameter" if self.origin is not None else ""
        self.ekf_origin: Origin | None = None
        self.mode: VehicleMode | None = None
        self._bank = 0.0
        self._t0 = time.monotonic()
        self._in_control = False
        self._px4_thrust_warned = False
        self._status_key: tuple = ()
        os.environ.setdefault("MAVLINK20", "1")  # before pymavlink picks its dialect
        from pymavlink import mavutil

        self._mavutil = mavutil
        try:
            self.conn = mavutil.mavlink_connection(
                v["connection"], source_system=v["system_id"], source_component=v["component_id"],
                autoreconnect=True)
        except Exception as exc:  # noqa: BLE001 - pymavlink raises OSError, SerialException...
            raise ValueError(f"parameter connection {v['connection']!r}: {exc}") from None
        self.mav = self.conn.mav
        self._odom = Odometry()
        self._odom.header.frame_id = v["frame_id"]
        self._odom.child_frame_id = v["child_frame_id"]
        self._odom_pub = self.create_publisher(Odometry, "odom", DATA_QOS)
        self._fix_pub = self.create_publisher(NavSatFix, "mavlink/navsat", DATA_QOS)
        self._status_pub = self.create_publisher(DiagnosticStatus, "mavlink/status", STATUS_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(Vector3Stamped, "cmd", self._on_cmd, CMD_QOS)
        self.create_subscription(String, "mission/active", self._on_mission, LATCHED_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.005, self._poll, clock=steady)
        self.create_timer(1.0 / v["setpoint_rate"], self._send_setpoint, clock=steady)
        self.create_timer(1.0 / v["heartbeat_rate"], self._send_heartbeat, clock=steady)
        self.create_timer(0.1, self._watchdog, clock=steady)
        self.create_timer(2.0, self._request_streams, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self._streams_requested = False
        self.get_logger().info(f"MAVLink on {v['connection']} as {v['system_id']}/"
                               f"{v['component_id']}, autopilot {v['target_system']}/"
                               f"{v['target_component']}; thrust {v['thrust_mode']}")
        self._publish_status("waiting for the autopilot's HEARTBEAT")

    # -- MAVLink in ---------------------------------------------------------------------------
    def _poll(self) -> None:
        try:
            for _ in range(200):  # bounded: a flood must not starve the other timers
                msg = self.conn.recv_match(blocking=False)
                if msg is None:
                    return
                self._handle(msg)
        except Exception as exc:  # noqa: BLE001 - a bad packet must not take the node down
            self.get_logger().error(f"MAVLink receive failed: {exc!r}", throttle_duration_sec=2.0)

    def _from_target(self, msg) -> bool:
        return msg.get_srcSystem() == self.values["target_system"] and \
            msg.get_srcComponent() == self.values["target_component"]

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA" or not self._from_target(msg):
            return
        self.counters["mavlink_received"] += 1
        handler = {
            "HEARTBEAT": self._on_heartbeat, "ATTITUDE": self._on_attitude,
            "GLOBAL_POSITION_INT": self._on_global_position,
            "LOCAL_POSITION_NED": self._on_local_position, "VFR_HUD": self._on_vfr_hud,
            "HOME_POSITION": self._on_home, "GPS_GLOBAL_ORIGIN": self._on_ekf_origin,
        }.get(kind)
        if handler is not None:
            handler(msg)

    def _on_heartbeat(self, msg) -> None:
        self.counters["heartbeats_received"] += 1
        self.link.on_heartbeat(time.monotonic())
        mode = decode_mode(msg.autopilot, msg.base_mode, msg.custom_mode)
        if mode != self.mode:
            self.get_logger().info(f"autopilot: {mode.describe()}"
                                   + ("" if mode.accepts_setpoints else
                                      ": setpoints are not flown in this mode"))
            self.mode = mode
        if (msg.autopilot == MAV_AUTOPILOT_PX4 and self.values["thrust_mode"] == "autopilot"
                and not self._px4_thrust_warned):
            self._px4_thrust_warned = True
            self.get_logger().error("PX4 flies the thrust of an offboard attitude setpoint: "
                                    "thrust_mode autopilot would send 0; no setpoints until "
                                    "the bridge runs with thrust_mode:=airspeed")
        self._events()

    def _on_attitude(self, msg) -> None:
        self.telemetry.attitude = (msg.roll, msg.pitch, msg.yaw)

    def _on_vfr_hud(self, msg) -> None:
        self.telemetry.airspeed = float(msg.airspeed)

    def _on_home(self, msg) -> None:
        if self.origin is None:
            self._set_origin(Origin(msg.latitude * 1e-7, msg.longitude * 1e-7,
                                    msg.altitude * 1e-3), "autopilot HOME_POSITION")

    def _on_ekf_origin(self, msg) -> None:
        self.ekf_origin = Origin(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)

    def _on_global_position(self, msg) -> None:
        lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3
        self.telemetry.global_position = (lat, lon, alt)
        self.telemetry.velocity_ned = (msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01)
        self._publish_fix(lat, lon, alt)
        if self.values["position_source"] == "global" and self.origin is not None:
            self._publish_odom(self.origin.to_enu(lat, lon, alt))

    def _on_local_position(self, msg) -> None:
        self.telemetry.local_ned = (msg.x, msg.y, msg.z)
        if self.values["position_source"] != "local" or self.origin is None:
            return
        self.telemetry.velocity_ned = (msg.vx, msg.vy, msg.vz)
        offset = (0.0, 0.0, 0.0)
        if self.ekf_origin is not None:
            offset = self.origin.to_enu(self.ekf_origin.lat, self.ekf_origin.lon,
                                        self.ekf_origin.alt)
        else:
            self.get_logger().warning("no GPS_GLOBAL_ORIGIN yet: taking the EKF origin as the "
                                      "map origin", throttle_duration_sec=10.0)
        e, n, u = msg.y + offset[0], msg.x + offset[1], -msg.z + offset[2]
        self._publish_odom((e, n, u))

    def _publish_odom(self, position_enu: tuple[float, float, float]) -> None:
        if self.telemetry.attitude is None:
            return
        s = odometry_state(self.telemetry, position_enu)
        state = np.array([*s.position, s.yaw, s.gamma])
        fill_odometry(self._odom, self.get_clock().now().nanoseconds, state, -s.bank,
                      np.array(s.velocity))
        self._odom_pub.publish(self._odom)
        self.counters["odom_published"] += 1

    def _publish_fix(self, lat: float, lon: float, alt: float) -> None:
        fix = NavSatFix()
        fix.header.stamp = self.get_clock().now().to_msg()
        fix.header.frame_id = self.values["child_frame_id"]
        fix.status.status = NavSatStatus.STATUS_FIX
        fix.status.service = NavSatStatus.SERVICE_GPS
        fix.latitude, fix.longitude, fix.altitude = lat, lon, alt
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        self._fix_pub.publish(fix)

    # -- ROS in -------------------------------------------------------------------------------
    def _on_cmd(self, msg: Vector3Stamped) -> None:
        try:
            self.counters["cmd_received"] += 1
            bank, rate = msg.vector.x, msg.vector.y
            if not (math.isfinite(bank) and math.isfinite(rate)):
                self.counters["cmd_nonfinite"] += 1
                return
            now = time.monotonic()
            self._bank = bank
            self.shaper.on_command(now, rate, self.telemetry.flight_path_angle())
            self.link.on_command(now)
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"cmd callback failed: {exc!r}", throttle_duration_sec=2.0)

    def _on_mission(self, msg: String) -> None:
        try:
            if self.origin_source == "parameter":
                return
            doc = yaml.safe_load(msg.data)
            raw = doc.get("origin") if isinstance(doc, dict) else None
            if raw is not None:
                self._set_origin(parse_origin(raw), "mission/active")
        except Exception as exc:  # noqa: BLE001 - the guidance node validated it already
            self.get_logger().warning(f"mission/active: no usable origin: {exc}")

    def _set_origin(self, origin: Origin, source: str) -> None:
        if self.origin is not None and self.origin.close_to(origin):
            return
        self.origin, self.origin_source = origin, source
        self.get_logger().info(f"map origin {origin.lat:.7f}, {origin.lon:.7f}, "
                               f"{origin.alt:.2f} m from {source}")
        self._publish_status(f"origin from {source}")

    # -- MAVLink out --------------------------------------------------------------------------
    def _boot_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF

    def _send_heartbeat(self) -> None:
        m = self._mavutil.mavlink
        try:
            self.mav.heartbeat_send(m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID, 0, 0,
                                    m.MAV_STATE_ACTIVE)
        except OSError as exc:
            self.get_logger().warning(f"cannot send HEARTBEAT: {exc}", throttle_duration_sec=5.0)

    def _send_setpoint(self) -> None:
        try:
            now = time.monotonic()
            allowed = self.link.may_send(now) and not (
                self._px4_thrust_warned and self.values["thrust_mode"] == "autopilot")
            if not allowed or self.telemetry.attitude is None:
                if self.link.state is LinkState.UP and self.link.last_cmd is not None:
                    self.counters["setpoints_withheld"] += 1
                self.shaper.reset()  # a new stream starts from the measured gamma
                self._events()
                return
            target = self.shaper.target(self._bank, self.telemetry.attitude[2],
                                        self.telemetry.airspeed)
            self.mav.set_attitude_target_send(
                self._boot_ms(), self.values["target_system"], self.values["target_component"],
                target.type_mask, list(target.q), 0.0, 0.0, 0.0, target.thrust)
            self.counters["setpoints_sent"] += 1
            self._events()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"setpoint failed: {exc!r}", throttle_duration_sec=2.0)

    def _request_streams(self) -> None:
        """Ask for telemetry once the link is up; keep asking for home while no origin."""
        if self.link.state is not LinkState.UP:
            return
        m = self._mavutil.mavlink
        ts, tc = self.values["target_system"], self.values["target_component"]
        try:
            rate = self.values["telemetry_rate"]
            if rate > 0 and not self._streams_requested:
                position = (m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
                            if self.values["position_source"] == "global"
                            else m.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
                for msg_id in (m.MAVLINK_MSG_ID_ATTITUDE, position, m.MAVLINK_MSG_ID_VFR_HUD):
                    self.mav.command_long_send(ts, tc, m.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                                               1e6 / rate, 0, 0, 0, 0, 0)
                self._streams_requested = True
            if self.origin is None:
                self.mav.command_long_send(ts, tc, m.MAV_CMD_REQUEST_MESSAGE, 0,
                                           m.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
            if self.values["position_source"] == "local" and self.ekf_origin is None:
                self.mav.command_long_send(ts, tc, m.MAV_CMD_REQUEST_MESSAGE, 0,
                                           m.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, 0, 0, 0, 0, 0, 0)
        except OSError as exc:
            self.get_logger().warning(f"cannot send a request: {exc}", throttle_duration_sec=5.0)

    # -- supervision --------------------------------------------------------------------------
    def _watchdog(self) -> None:
        self.link.update(time.monotonic())
        self._events()

    def _events(self) -> None:
        log = self.get_logger()
        for event in self.link.pop_events():
            if event is LinkEvent.CONNECTED:
                log.info(f"link up: HEARTBEAT from {self.values['target_system']}/"
                         f"{self.values['target_component']}")
                self._request_streams()  # at once, not at the next 2 s tick
            elif event is LinkEvent.LOST:
                self.counters["link_losses"] += 1
                self._streams_requested = False
                log.error(f"link lost: no HEARTBEAT for {self.link.link_timeout:g} s: setpoints "
                          "stopped, the autopilot's failsafe takes over (ArduPlane "
                          "GUIDED_TIMEOUT, PX4 COM_OF_LOSS_T)")
            elif event is LinkEvent.RESTORED:
                log.warning("link restored: setpoints resume while cmd is fresh")
                self._request_streams()
        now = time.monotonic()
        streaming = self.link.stream_since is not None
        control = bool(streaming and self.mode and self.mode.accepts_setpoints
                       and self.mode.armed)
        if control != self._in_control:
            self._in_control = control
            log.info("the guidance is flying the aircraft" if control else
                     "the guidance is not flying the aircraft (mode, arming, link or cmd)")
        key = (self.link.state, self.mode, control, streaming and self.link.offboard_ready(now),
               self.origin_source)
        if key != self._status_key:
            self._publish_status("")

    def _status_values(self) -> list[KeyValue]:
        now = time.monotonic()
        mode = self.mode
        values = {
            "link": self.link.state.value,
            "autopilot": mode.autopilot if mode else "",
            "mode": mode.mode if mode else "",
            "armed": str(bool(mode and mode.armed)).lower(),
            "in_control": str(self._in_control).lower(),
            "setpoints": "streaming" if self.link.stream_since is not None else "stopped",
            "offboard_ready": str(self.link.offboard_ready(now)).lower(),
            "origin": (f"{self.origin.lat:.7f},{self.origin.lon:.7f},{self.origin.alt:.2f}"
                       if self.origin else ""),
            "origin_source": self.origin_source,
        }
        return [KeyValue(key=k, value=v) for k, v in values.items()]

    def _publish_status(self, event: str) -> None:
        now = time.monotonic()
        self._status_key = (self.link.state, self.mode, self._in_control,
                            self.link.stream_since is not None and self.link.offboard_ready(now),
                            self.origin_source)
        level = (DiagnosticStatus.ERROR if self.link.state is LinkState.LOST
                 else DiagnosticStatus.OK if self._in_control else DiagnosticStatus.WARN)
        text = (f"link {self.link.state.value}; "
                + (self.mode.describe() if self.mode else "no heartbeat yet")
                + ("; guidance in control" if self._in_control else "")
                + (f"; {event}" if event else ""))
        self._status_pub.publish(DiagnosticStatus(level=level, name="mavlink", message=text,
                                                  hardware_id=self.values["connection"],
                                                  values=self._status_values()))

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        values = [KeyValue(key=k, value=str(n)) for k, n in self.counters.items()]
        msg.status = [DiagnosticStatus(level=DiagnosticStatus.OK,
                                       name=f"{self.get_fully_qualified_name()}: counters",
                                       message=self.link.state.value,
                                       values=values + self._status_values())]
        self._diag_pub.publish(msg)

    def destroy_node(self) -> None:
        """Close the MAVLink connection, then destroy the node."""
        try:
            self.conn.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``mavlink_bridge`` (accepts ``--ros-args``)."""
    return run_node(MavlinkBridge, "mavlink_bridge", args)


if __name__ == "__main__":
    sys.exit(main())

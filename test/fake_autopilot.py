"""A pymavlink endpoint on 127.0.0.1 playing ArduPlane (sysid 1, compid 1) for the bridge tests.

With ``fly=True`` it is also a small plant: the roll and pitch of the latest
SET_ATTITUDE_TARGET are followed with first-order lags, the yaw turns at g tan(roll) / V,
the flight-path angle is the pitch minus the trim, the airspeed is constant. Its telemetry
(ATTITUDE, GLOBAL_POSITION_INT, VFR_HUD) is what a real autopilot would send about it.
"""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from liepc_guidance.core.autopilot import euler_from_wxyz
from liepc_guidance.core.geodetic import Origin

GRAVITY = 9.80665
GUIDED, FBWA = 15, 5


class FakeAutopilot:
    """ArduPlane over MAVLink; call :meth:`pump` often (every few ms)."""

    def __init__(self, port: int, origin: Origin, enu=(50.0, 100.0, 120.0),
                 attitude=(0.1, 0.05, 0.5), velocity_ned=(10.0, 5.0, -1.0),
                 airspeed: float = 18.0, fly: bool = False, trim_pitch: float = 0.0,
                 mode: int = GUIDED, ekf_origin: Origin | None = None) -> None:
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                               source_component=1)
        self.origin, self.fly, self.trim = origin, fly, trim_pitch
        self.ekf_origin = ekf_origin      # set: LOCAL_POSITION_NED about it is sent too
        self.enu = list(enu)
        self.roll, self.pitch, self.yaw = attitude
        self.velocity_ned = velocity_ned
        self.airspeed = airspeed
        self.mode = mode
        self.heartbeats = True
        self.targets: list[tuple[float, object]] = []
        self.bridge_heartbeats: list[object] = []
        self.commands: list[object] = []
        self.trace: list[tuple[float, float, float, float]] = []   # t, x, y, z while flying
        self._next_hb = self._next_tel = 0.0
        self._t0 = self._last = time.monotonic()

    # -- the plant ---------------------------------------------------------------------------
    def _step(self, now: float) -> None:
        dt = now - self._last
        self._last = now
        if not self.fly or dt <= 0 or not self.targets or self.mode != GUIDED:
            return
        roll_t, pitch_t, _ = euler_from_wxyz(*self.targets[-1][1].q)
        a_roll, a_pitch = 1 - math.exp(-dt / 0.3), 1 - math.exp(-dt / 0.5)
        self.roll += a_roll * (roll_t - self.roll)
        self.pitch += a_pitch * (pitch_t - self.pitch)
        v = self.airspeed
        gamma = self.pitch - self.trim
        self.yaw = math.remainder(self.yaw + GRAVITY * math.tan(self.roll) / v * dt,
                                  2 * math.pi)
        n, e, d = (v * math.cos(gamma) * math.cos(self.yaw),
                   v * math.cos(gamma) * math.sin(self.yaw), -v * math.sin(gamma))
        self.velocity_ned = (n, e, d)
        self.enu[0] += e * dt
        self.enu[1] += n * dt
        self.enu[2] += -d * dt
        self.trace.append((now, *self.enu))

    # -- the link ----------------------------------------------------------------------------
    def pump(self) -> None:
        now = time.monotonic()
        self._step(now)
        mav = self.conn.mav
        if self.heartbeats and now >= self._next_hb:
            self._next_hb = now + 0.25
            mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_FIXED_WING,
                               mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 128 | 1, self.mode,
                               4)
        if self.heartbeats and now >= self._next_tel:
            self._next_tel = now + 0.04
            ms = int((now - self._t0) * 1000)
            mav.attitude_send(ms, self.roll, self.pitch, self.yaw, 0.0, 0.0, 0.0)
            lat, lon, alt = self.origin.to_geodetic(*self.enu)
            mav.global_position_int_send(ms, round(lat * 1e7), round(lon * 1e7),
                                         round(alt * 1000), round(self.enu[2] * 1000),
                                         *(round(v * 100) for v in self.velocity_ned),
                                         round(math.degrees(self.yaw) % 360 * 100))
            mav.vfr_hud_send(self.airspeed, 11.2, int(math.degrees(self.yaw) % 360), 50, alt,
                             -self.velocity_ned[2])
            if self.ekf_origin is not None:
                e, n, u = self.ekf_origin.to_enu(lat, lon, alt)
                mav.local_position_ned_send(ms, n, e, -u, *self.velocity_ned)
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            kind = msg.get_type()
            if kind == "SET_ATTITUDE_TARGET":
                self.targets.append((now, msg))
            elif kind == "HEARTBEAT":
                self.bridge_heartbeats.append(msg)
            elif kind == "COMMAND_LONG":
                self.commands.append(msg)
                self._answer(msg)

    def _answer(self, cmd) -> None:
        """MAV_CMD_REQUEST_MESSAGE: HOME_POSITION (the origin), GPS_GLOBAL_ORIGIN."""
        m, mav = mavutil.mavlink, self.conn.mav
        if cmd.command != m.MAV_CMD_REQUEST_MESSAGE:
            return
        if int(cmd.param1) == m.MAVLINK_MSG_ID_HOME_POSITION:
            o = self.origin
            mav.home_position_send(round(o.lat * 1e7), round(o.lon * 1e7), round(o.alt * 1000),
                                   0, 0, 0, [1, 0, 0, 0], 0, 0, 0)
        elif int(cmd.param1) == m.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN and self.ekf_origin:
            o = self.ekf_origin
            mav.gps_global_origin_send(round(o.lat * 1e7), round(o.lon * 1e7),
                                       round(o.alt * 1000))

    def close(self) -> None:
        self.conn.close()

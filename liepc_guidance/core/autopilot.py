"""The ROS-free half of the MAVLink bridge: frames, setpoints, telemetry and link supervision.

No pymavlink and no rclpy here: :mod:`liepc_guidance.ros.mavlink_bridge` encodes and decodes
the messages and calls these functions with plain numbers, so all of the arithmetic and
the state machines are unit-testable.

Frames and signs (REP-103 / REP-147 on the ROS side, MAVLink on the other):

* ``map`` is ENU (x east, y north, z up) about the mission origin; MAVLink's local frame is
  NED (x north, y east, z down): ``ned = (y, x, -z)``.
* ``base_link`` is FLU, MAVLink's body frame is FRD. Roll has the same sign in both
  (positive = right wing down, the ROS sign of ``cmd.x``); pitch flips (FLU positive = nose
  down, FRD positive = nose up); yaw: ENU from east counter-clockwise, NED from north
  clockwise, ``yaw_ned = pi/2 - yaw_enu``.
* The guidance's ``cmd`` is (bank in the ROS sign, gamma rate in rad/s). An autopilot wants
  an attitude: roll = bank; pitch = the commanded flight-path angle (the integral of the
  gamma rate, bounded) plus the airframe's trim angle of attack; yaw = the current yaw
  (ArduPlane and PX4's fixed-wing attitude controllers fly coordinated turns from roll and
  ignore a yaw they cannot hold).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

# MAVLink enum values used here (common.xml / minimal.xml).
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE = 1 | 2 | 4
ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE = 64
ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE = 128

ARDUPLANE_MODES = {
    0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA",
    6: "FBWB", 7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER",
    13: "TAKEOFF", 14: "AVOID_ADSB", 15: "GUIDED", 17: "QSTABILIZE", 18: "QHOVER",
    19: "QLOITER", 20: "QLAND", 21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL",
    25: "LOITER_ALT_QLAND",
}
ARDUPLANE_GUIDED = 15
PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
                  7: "STABILIZED", 8: "RATTITUDE"}
PX4_AUTO_SUB_MODES = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND",
                      8: "FOLLOW_TARGET", 9: "PRECLAND", 10: "VTOL_TAKEOFF"}
PX4_MAIN_OFFBOARD = 6


# -- frames ----------------------------------------------------------------------------------------
def ned_to_enu(n: float, e: float, d: float) -> tuple[float, float, float]:
    """NED vector -> ENU vector (the same point or velocity)."""
    return e, n, -d


def enu_to_ned(x: float, y: float, z: float) -> tuple[float, float, float]:
    """ENU vector -> NED vector."""
    return y, x, -z


def wrap_pi(angle: float) -> float:
    """Angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def yaw_enu_from_ned(yaw_ned: float) -> float:
    """ENU yaw (from east, counter-clockwise) of a NED yaw (from north, clockwise)."""
    return wrap_pi(math.pi / 2 - yaw_ned)


def yaw_ned_from_enu(yaw_enu: float) -> float:
    """NED yaw of an ENU yaw (the same map, its own inverse)."""
    return wrap_pi(math.pi / 2 - yaw_enu)


def quaternion_wxyz(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the Z-Y-X Euler angles (rad), MAVLink's order and convention."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def euler_from_wxyz(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Z-Y-X (roll, pitch, yaw) of a unit quaternion in MAVLink order."""
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


# -- setpoints -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SetpointParams:
    """How ``cmd`` becomes an attitude target.

    ``trim_pitch`` (rad) is the airframe's pitch at level cruise (its trim angle of attack);
    ``gamma_max`` bounds the integrated flight-path angle, ``pitch_max`` the pitch sent.
    ``thrust_mode`` "autopilot" leaves the throttle to the autopilot (ArduPlane's TECS; the
    THROTTLE_IGNORE bit is set), "airspeed" sends trim + gains on the airspeed error and on
    the commanded climb (needed for PX4, whose offboard attitude mode has no TECS).
    """

    trim_pitch: float = math.radians(2.0)
    gamma_max: float = math.radians(15.0)
    pitch_max: float = math.radians(25.0)
    thrust_mode: str = "autopilot"
    airspeed: float = 20.0
    trim_thrust: float = 0.5
    thrust_per_airspeed: float = 0.05
    thrust_per_gamma: float = 1.0
    max_step: float = 0.2

    def __post_init__(self) -> None:
        if self.thrust_mode not in ("autopilot", "airspeed"):
            raise ValueError(f"thrust_mode must be 'autopilot' or 'airspeed', got "
                             f"{self.thrust_mode!r}")
        if not 0.0 <= self.trim_thrust <= 1.0:
            raise ValueError(f"trim_thrust must be in [0, 1], got {self.trim_thrust}")
        for name in ("gamma_max", "pitch_max", "airspeed", "max_step"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")


@dataclass(frozen=True)
class AttitudeTarget:
    """One SET_ATTITUDE_TARGET: FRD/NED Euler angles (rad), quaternion, thrust, type mask."""

    roll: float
    pitch: float
    yaw: float
    thrust: float
    type_mask: int

    @property
    def q(self) -> tuple[float, float, float, float]:
        """(w, x, y, z)."""
        return quaternion_wxyz(self.roll, self.pitch, self.yaw)


class SetpointShaper:
    """Integrates the commanded gamma rate and builds attitude targets.

    The flight-path angle command starts from the measured one whenever the stream
    (re)starts, so that taking over a flying aircraft does not jump its pitch.
    """

    def __init__(self, params: SetpointParams) -> None:
        self.params = params
        self.gamma_cmd: float | None = None
        self._last_t: float | None = None

    def reset(self) -> None:
        """Forget the integrator (the stream stopped)."""
        self.gamma_cmd, self._last_t = None, None

    def on_command(self, t: float, gamma_rate: float, gamma_measured: float) -> float:
        """Integrate ``gamma_rate`` (rad/s) at command time ``t`` (s); return gamma_cmd."""
        p = self.params
        if self.gamma_cmd is None or self._last_t is None:
            self.gamma_cmd = max(-p.gamma_max, min(p.gamma_max, gamma_measured))
        else:
            dt = min(max(t - self._last_t, 0.0), p.max_step)
            self.gamma_cmd = max(-p.gamma_max, min(p.gamma_max,
                                                   self.gamma_cmd + gamma_rate * dt))
        self._last_t = t
        return self.gamma_cmd

    def target(self, bank_ros: float, yaw_ned: float, airspeed: float | None) -> AttitudeTarget:
        """The attitude target for the latest command (``on_command`` called at least once)."""
        p = self.params
        gamma = self.gamma_cmd if self.gamma_cmd is not None else 0.0
        pitch = max(-p.pitch_max, min(p.pitch_max, gamma + p.trim_pitch))
        mask = ATTITUDE_TARGET_TYPEMASK_BODY_RATES_IGNORE
        if p.thrust_mode == "autopilot":
            mask |= ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
            thrust = 0.0
        else:
            error = 0.0 if airspeed is None else p.airspeed - airspeed
            thrust = (p.trim_thrust + p.thrust_per_airspeed * error
                      + p.thrust_per_gamma * math.sin(gamma))
            thrust = max(0.0, min(1.0, thrust))
        return AttitudeTarget(roll=bank_ros, pitch=pitch, yaw=yaw_ned, thrust=thrust,
                              type_mask=mask)


# -- telemetry -------------------------------------------------------------------------------------
@dataclass
class Telemetry:
    """The latest autopilot telemetry, in MAVLink units converted to SI.

    ``attitude`` = (roll, pitch, yaw) FRD/NED rad; ``global_position`` = (lat deg, lon deg,
    alt m AMSL); ``velocity_ned`` m/s; ``local_ned`` = (n, e, d) m about the EKF origin;
    ``airspeed`` m/s (VFR_HUD).
    """

    attitude: tuple[float, float, float] | None = None
    global_position: tuple[float, float, float] | None = None
    velocity_ned: tuple[float, float, float] | None = None
    local_ned: tuple[float, float, float] | None = None
    airspeed: float | None = None

    def flight_path_angle(self) -> float:
        """gamma from the NED velocity (rad; 0 before any velocity or at rest)."""
        if self.velocity_ned is None:
            return 0.0
        n, e, d = self.velocity_ned
        horizontal = math.hypot(n, e)
        if horizontal < 1e-3 and abs(d) < 1e-3:
            return 0.0
        return math.atan2(-d, horizontal)


@dataclass(frozen=True)
class OdometryState:
    """What the bridge publishes on ``odom`` (the guidance node's contract, docs/NODES.md).

    ``position`` ENU m about the origin; ``velocity`` ENU m/s (over the ground);
    ``bank`` ROS sign; ``gamma`` the flight-path angle (not the body pitch: the
    guidance's state is the path's angle); ``yaw`` ENU.
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    bank: float
    gamma: float
    yaw: float


def odometry_state(tel: Telemetry, position_enu: tuple[float, float, float]) -> OdometryState:
    """The odometry of ``tel`` at ``position_enu`` (already about the mission origin)."""
    roll, _, yaw = tel.attitude
    vel = ned_to_enu(*tel.velocity_ned) if tel.velocity_ned is not None else (0.0, 0.0, 0.0)
    return OdometryState(position=position_enu, velocity=vel, bank=roll,
                         gamma=tel.flight_path_angle(), yaw=yaw_enu_from_ned(yaw))


# -- modes -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VehicleMode:
    """Decoded HEARTBEAT of the autopilot."""

    autopilot: str
    mode: str
    armed: bool
    accepts_setpoints: bool

    def describe(self) -> str:
        """'ArduPilot GUIDED, armed'."""
        return f"{self.autopilot} {self.mode}, {'armed' if self.armed else 'disarmed'}"


def decode_mode(autopilot: int, base_mode: int, custom_mode: int) -> VehicleMode:
    """Mode name and whether attitude setpoints are flown in it (GUIDED / OFFBOARD)."""
    armed = bool(base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
    custom = bool(base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        name = ARDUPLANE_MODES.get(custom_mode, f"mode {custom_mode}") if custom else "unknown"
        return VehicleMode("ArduPilot", name, armed, custom and custom_mode == ARDUPLANE_GUIDED)
    if autopilot == MAV_AUTOPILOT_PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        name = PX4_MAIN_MODES.get(main, f"main mode {main}")
        if main == 4:
            name += "." + PX4_AUTO_SUB_MODES.get(sub, str(sub))
        return VehicleMode("PX4", name, armed, custom and main == PX4_MAIN_OFFBOARD)
    return VehicleMode(f"autopilot {autopilot}", f"custom mode {custom_mode}", armed, False)


# -- link supervision ------------------------------------------------------------------------------
class LinkState(enum.Enum):
    """Where the link to the autopilot is."""

    WAITING = "waiting"   # no heartbeat yet
    UP = "up"
    LOST = "lost"         # heartbeats stopped for longer than the timeout


class LinkEvent(enum.Enum):
    """Transitions reported by :class:`LinkSupervisor`."""

    CONNECTED = "connected"
    LOST = "lost"
    RESTORED = "restored"


@dataclass
class LinkSupervisor:
    """Heartbeat watchdog and setpoint gate.

    Setpoints flow only while the link is up and the guidance's command is fresh; a lost
    link or a silent guidance stops them, so the autopilot's own timeout (ArduPlane
    GUIDED_TIMEOUT, PX4 COM_OF_LOSS_T) hands control back to it. ``stream_since`` is when
    the current unbroken setpoint stream began: PX4 accepts OFFBOARD only after >= 1 s of
    proof of life at > 2 Hz.
    """

    link_timeout: float = 3.0
    cmd_timeout: float = 0.5
    state: LinkState = LinkState.WAITING
    last_heartbeat: float | None = None
    last_cmd: float | None = None
    stream_since: float | None = None
    events: list[LinkEvent] = field(default_factory=list)

    def on_heartbeat(self, now: float) -> None:
        """A HEARTBEAT of the target autopilot arrived at ``now`` (monotonic s)."""
        self.last_heartbeat = now
        if self.state is LinkState.WAITING:
            self.state = LinkState.UP
            self.events.append(LinkEvent.CONNECTED)
        elif self.state is LinkState.LOST:
            self.state = LinkState.UP
            self.events.append(LinkEvent.RESTORED)

    def on_command(self, now: float) -> None:
        """A guidance command arrived."""
        self.last_cmd = now

    def update(self, now: float) -> None:
        """Check the heartbeat timeout."""
        if (self.state is LinkState.UP and self.last_heartbeat is not None
                and now - self.last_heartbeat > self.link_timeout):
            self.state = LinkState.LOST
            self.events.append(LinkEvent.LOST)

    def cmd_fresh(self, now: float) -> bool:
        """A command arrived within ``cmd_timeout``."""
        return self.last_cmd is not None and now - self.last_cmd <= self.cmd_timeout

    def may_send(self, now: float) -> bool:
        """Setpoints may be sent now; tracks the start of the unbroken stream."""
        self.update(now)
        ok = self.state is LinkState.UP and self.cmd_fresh(now)
        if ok and self.stream_since is None:
            self.stream_since = now
        elif not ok:
            self.stream_since = None
        return ok

    def offboard_ready(self, now: float, proof_of_life: float = 1.0) -> bool:
        """The stream has run for ``proof_of_life`` s (PX4 may now switch to OFFBOARD)."""
        return self.stream_since is not None and now - self.stream_since >= proof_of_life

    def pop_events(self) -> list[LinkEvent]:
        """Events since the last call."""
        out, self.events = self.events, []
        return out

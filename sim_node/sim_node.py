"""sim_node: a plant as a ROS 2 node: the core's kinematic plant or a JSBSim airframe.

``plant: kinematic`` (default) flies :mod:`sim_node.plant`, the paper's model;
``plant: jsbsim`` flies the airframe file named by ``aircraft`` through
:mod:`sim_node.jsbsim_plant` (6-DOF, inner-loop autopilot; speed and bounds then come from
the airframe file, and ``wind``, ``turbulence_*`` and the noise options act on JSBSim).
Either way the odometry carries the attitude in the pose and the earth-relative velocity
in the twist (rotated into ``child_frame_id``, REP-103).

Subscribes ``cmd`` (geometry_msgs/Vector3Stamped: x = bank, ROS sign; y = gamma rate),
publishes ``odom`` (nav_msgs/Odometry, docs/NODES.md), ``/clock`` when ``sim_clock`` is on
(every step, or every ``clock_period`` simulated seconds), and ``/diagnostics`` (1 Hz).
``cmd``, ``odom`` and ``/clock`` go as raw CDR through :mod:`liepc_guidance.cdr`: no
message objects on the loop.

Free-running: every ``1/rate`` simulated seconds (``1/(rate * realtime_factor)`` wall
seconds) the plant advances one step with the latest command held, then publishes.
Lockstep: the plant advances only when the command stamped with the last odometry stamp
has arrived (or after ``lockstep_timeout`` wall seconds, counted, with the last command).
It waits at the initial state, re-publishing it every 0.5 s (or ``lockstep_timeout`` if
shorter), until the first answer arrives, so the guidance sees state k and its command is held over
[t_k, t_k+1]: the same order as :func:`liepc_guidance.tools.simulator.simulate`.
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from liepc_guidance import interfaces
from liepc_guidance.cdr import CdrError, OdometryEncoder, decode_vector3_stamped, encode_clock
from liepc_guidance.ros.conversions import NS_PER_S, odometry_pose_fields
from liepc_guidance.ros.params import ParamSpec, declare
from liepc_guidance.ros.qos import publisher_qos, subscription_qos
from liepc_guidance.ros.runtime import (
    NO_PUBLISHER_EVENTS,
    NO_SUBSCRIPTION_EVENTS,
    LeanNode,
    part_options,
    run_node,
)
from liepc_guidance.ros.visualization import transform_from_pose
from liepc_guidance.share import airframe
from sim_node.backend import PLANT_KINDS, PlantSpec, make_plant
from sim_node.plant import PlantParams

try:  # tf2_msgs has no PyPI wheel for Jazzy: present in a colcon/apt install, absent in .venv
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None

SIM_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("plant", "kinematic", "plant backend: kinematic (the paper's model) or jsbsim",
              read_only=True),
    ParamSpec("aircraft", "c172x", "plant jsbsim: airframe name (config/airframes) or file",
              read_only=True),
    ParamSpec("turbulence_severity", 0, "plant jsbsim: MIL-F-8785C turbulence severity "
              "0..7 (0 = off)", (0, 7), read_only=True),
    ParamSpec("turbulence_wind20", 7.5, "plant jsbsim: wind at 20 ft scaling the turbulence, "
              "m/s", (0.0, 100.0), read_only=True),
    ParamSpec("turbulence_seed", 0, "plant jsbsim: seed of the turbulence", (0, 2**31 - 1),
              read_only=True),
    ParamSpec("initial_state", [0.0, 0.0, 0.0, 0.0, 0.0],
              "initial [x m, y m, z m, psi deg, gamma deg] (ENU)", read_only=True),
    ParamSpec("speed", 150.0, "airspeed V, m/s", (1.0, 1000.0), read_only=True),
    ParamSpec("bank_max_deg", 80.0, "physical bank limit, deg", (1.0, 89.0), read_only=True),
    ParamSpec("gamma_max_deg", 5.0, "physical flight-path-angle limit, deg", (0.1, 45.0),
              read_only=True),
    ParamSpec("gamma_rate_max_deg", 30.0, "flight-path-angle rate limit, deg/s", (0.1, 360.0),
              read_only=True),
    ParamSpec("exact", False, "exact kinematics (cos/sin gamma) instead of small-angle",
              read_only=True),
    ParamSpec("bank_tau", 0.0, "first-order bank lag time constant, s (0 = instant)",
              (0.0, 10.0), read_only=True),
    ParamSpec("wind", [0.0, 0.0], "constant wind (wx, wy), m/s", read_only=True),
    ParamSpec("noise_position", 0.0, "measurement noise on position (1 sigma), m", (0.0, 1e3),
              read_only=True),
    ParamSpec("noise_angle_deg", 0.0, "measurement noise on psi and gamma (1 sigma), deg",
              (0.0, 90.0), read_only=True),
    ParamSpec("noise_seed", 0, "seed of the measurement noise", (0, 2**31 - 1), read_only=True),
    ParamSpec("rate", 50.0, "odometry rate = plant step rate, Hz (sim time)", (0.1, 1000.0),
              read_only=True),
    ParamSpec("sim_clock", True, "publish /clock and stamp odometry with simulated time",
              read_only=True),
    ParamSpec("realtime_factor", 1.0,
              "sim seconds per wall second; 0 = as fast as possible (lockstep only)",
              (0.0, 1000.0), read_only=True),
    ParamSpec("lockstep", False, "advance only when the command answering the last odometry "
              "arrived", read_only=True),
    ParamSpec("lockstep_timeout", 1.0,
              "lockstep: wall seconds to wait for the answer before stepping anyway (counted)",
              (0.001, 600.0), read_only=True),
    ParamSpec("command_timeout", 1.0,
              "failsafe: no command for this long (wall or sim s, whichever first) = wings "
              "level, gamma held, like an autopilot's offboard-loss timeout (0 = off)",
              (0.0, 60.0), read_only=True),
    ParamSpec("max_sim_time", 0.0, "stop advancing at this simulated time, s (0 = never)",
              (0.0, 1e9), read_only=True),
    ParamSpec("clock_period", 0.0,
              "simulated s between /clock messages (0 = every step); odometry stamps carry "
              "the exact time, /clock only drives timers and receive times", (0.0, 60.0),
              read_only=True),
    ParamSpec("frame_id", "map", "odometry header.frame_id", read_only=True),
    ParamSpec("child_frame_id", "base_link", "odometry child_frame_id", read_only=True),
    ParamSpec("publish_tf", True, "publish map -> base_link on /tf (needs tf2_msgs)",
              read_only=True),
)

OFFER_PERIOD = 0.5
"""Wall seconds between offers of the initial state while a lockstep plant waits to start."""
WATCHDOG_PERIODS = (0.05, 0.25)
"""Wall seconds between two lockstep watchdog checks (at most; a quarter of
``lockstep_timeout`` if shorter) before the first answer (the first offer goes out as soon
as a reader appears) and after it (only the timeout is watched then: a SingleThreadedExecutor
wake-up of the node costs ~0.1-0.3 ms, 5 us per step at 20 Hz and 25x, issue 17)."""
COUNTERS = ("steps", "odom_published", "commands_received", "commands_nonfinite",
            "commands_unmatched", "commands_undecodable", "lockstep_timeouts",
            "command_timeouts")


def plant_params(values: dict) -> PlantParams:
    """PlantParams from the node's parameter values (degrees converted to radians)."""
    wind = list(values["wind"])
    if len(wind) != 2:
        raise ValueError("parameter wind: needs 2 values (wx, wy)")
    return PlantParams(
        speed=values["speed"], bank_max=math.radians(values["bank_max_deg"]),
        gamma_max=math.radians(values["gamma_max_deg"]),
        gamma_rate_max=math.radians(values["gamma_rate_max_deg"]), exact=values["exact"],
        bank_tau=values["bank_tau"], wind=(wind[0], wind[1]),
        noise_position=values["noise_position"],
        noise_angle=math.radians(values["noise_angle_deg"]), noise_seed=values["noise_seed"])


def jsbsim_params(values: dict):
    """JSBSimParams from the node's parameter values (airframe file, atmosphere, noise)."""
    from sim_node.jsbsim_plant import JSBSimParams
    wind = list(values["wind"])
    if len(wind) != 2:
        raise ValueError("parameter wind: needs 2 values (wx, wy)")
    return JSBSimParams(
        airframe=airframe(values["aircraft"]), wind=(wind[0], wind[1]),
        turbulence_severity=values["turbulence_severity"],
        turbulence_wind20=values["turbulence_wind20"],
        turbulence_seed=values["turbulence_seed"], noise_position=values["noise_position"],
        noise_angle=math.radians(values["noise_angle_deg"]), noise_seed=values["noise_seed"])


PLANT_SPECS = {"kinematic": plant_params, "jsbsim": jsbsim_params}
"""Parameter values -> plant spec, per ``plant`` backend."""


def plant_spec(values: dict) -> PlantSpec:
    """The plant spec the ``plant`` parameter selects."""
    kind = values["plant"]
    if kind not in PLANT_SPECS:
        raise ValueError(f"parameter plant: {kind!r} is not one of {', '.join(PLANT_KINDS)}")
    return PLANT_SPECS[kind](values)


def initial_state(values: dict) -> np.ndarray:
    """[x, y, z, psi, gamma] in m and rad from ``initial_state`` (angles in degrees)."""
    raw = [float(v) for v in values["initial_state"]]
    if len(raw) != 5 or not all(math.isfinite(v) for v in raw):
        raise ValueError("parameter initial_state: needs 5 finite values "
                         "[x, y, z, psi_deg, gamma_deg]")
    return np.array(raw[:3] + [math.radians(raw[3]), math.radians(raw[4])])


class SimNode(Node):
    """A plant (kinematic or JSBSim) closing the loop over ``cmd`` -> ``odom``."""

    def __init__(self, **kwargs) -> None:
        # All parameters are read-only, so no parameter services: every entity in the
        # executor's wait set costs time on each spin, and lockstep speed is the point.
        super().__init__("sim_node", start_parameter_services=False, parameter_overrides=[
            Parameter("start_type_description_service", value=False)], **kwargs)
        v = declare(self, SIM_PARAMETERS)
        self.plant = make_plant(plant_spec(v), initial_state(v))
        if v["realtime_factor"] == 0.0 and not v["lockstep"]:
            raise ValueError("realtime_factor 0 (as fast as possible) needs lockstep: true")
        self.dt = 1.0 / v["rate"]
        self._dt_ns = round(NS_PER_S / v["rate"])
        self.lockstep, self.timeout = v["lockstep"], v["lockstep_timeout"]
        self.sim_clock, self.rtf = v["sim_clock"], v["realtime_factor"]
        self._max_k = round(v["max_sim_time"] * NS_PER_S / self._dt_ns) or None
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._k = 0
        self._bank, self._gamma_rate = 0.0, 0.0      # last command, paper sign
        self._awaiting: int | None = None             # stamp of the unanswered odometry
        self._answered = False
        self._started = False
        self._stopped = False                         # max_sim_time reached
        self._published_wall = 0.0
        # Command-loss failsafe: when the last command arrived (wall s, plant step).
        self.command_timeout = v["command_timeout"]
        self._cmd_wall: float | None = None
        self._cmd_k = 0
        self.failsafe = False
        self._frames = (v["frame_id"], v["child_frame_id"])
        self._odom = OdometryEncoder(*self._frames)
        self._clock_every = max(1, round(v["clock_period"] * NS_PER_S / self._dt_ns))
        # The loop (cmd in, odom and /clock out, the stepping timer) in a lean node of its
        # own, spun in its own thread by rclpy's EventsExecutor (runtime.LeanNode: no guard
        # condition, no services); this node keeps parameters, diagnostics and
        # the watchdog. Plant state is shared: every callback holds the lock.
        self.lock = threading.RLock()
        self.io = LeanNode(self.get_name() + "_io", **part_options(self, kwargs))
        io, pub = self.io, NO_PUBLISHER_EVENTS
        t = interfaces
        self._odom_pub = io.create_publisher(Odometry, t.ODOM.name, publisher_qos(t.ODOM), **pub)
        self._clock_pub = (io.create_publisher(ClockMsg, t.CLOCK.name,
                                               publisher_qos(t.CLOCK), **pub)
                           if self.sim_clock else None)
        self._diag_pub = self.create_publisher(DiagnosticArray, t.DIAGNOSTICS.name,
                                               publisher_qos(t.DIAGNOSTICS), **pub)
        self._tf_pub = None
        if v["publish_tf"] and TFMessage is not None:
            self._tf_pub = self.create_publisher(TFMessage, "/tf", 100, **pub)
        elif v["publish_tf"]:
            self.get_logger().info("tf2_msgs is not installed: no /tf (liepc-analyze "
                                   "--foxglove adds it to a recorded bag)")
        io.create_subscription(Vector3Stamped, t.CMD.name, self._on_cmd,
                               subscription_qos(t.CMD), raw=True, **NO_SUBSCRIPTION_EVENTS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if not self.lockstep or self.rtf > 0:
            io.create_timer(self.dt / (self.rtf or 1.0), self._on_tick, clock=steady)
        self._watchdog_timer = (self.create_timer(min(WATCHDOG_PERIODS[0], self.timeout / 4),
                                                  self._on_watchdog, clock=steady)
                                if self.lockstep else None)
        self.get_logger().info(
            f"{v['plant']} plant"
            f"{' ' + v['aircraft'] if v['plant'] == 'jsbsim' else ''} at {v['rate']} Hz, "
            f"{'lockstep' if self.lockstep else 'free-running'}, "
            f"realtime factor {self.rtf or 'max'}, initial state {v['initial_state']}")

    def parts(self) -> list[Node]:
        """The rclpy nodes of this plant: this one (destroyed last), then its loop ``io``."""
        return [self, self.io]

    @property
    def sim_time(self) -> float:
        """Simulated time of the current state, s."""
        return self._k * self._dt_ns / NS_PER_S

    def _publish(self) -> None:
        stamp = self._k * self._dt_ns
        if self._clock_pub is not None:
            if self._k % self._clock_every == 0 or self._stopping():
                self._clock_pub.publish(encode_clock(stamp))   # raw CDR, like odom
        else:
            stamp = self.get_clock().now().nanoseconds
        m = self.plant.measurement()
        pose, twist = odometry_pose_fields(m.state, m.attitude, m.velocity)
        self._awaiting, self._answered = stamp, False
        self._published_wall = time.monotonic()
        self._odom_pub.publish(self._odom.encode(stamp, pose, twist))
        self.counters["odom_published"] += 1
        if self._tf_pub is not None and self._tf_pub.get_subscription_count() > 0:
            self._tf_pub.publish(TFMessage(transforms=[transform_from_pose(
                stamp, self._frames[0], self._frames[1], pose)]))

    def _stopping(self) -> bool:
        """Whether the state just reached is the last one (max_sim_time)."""
        return self._max_k is not None and self._k >= self._max_k

    def _advance(self) -> None:
        """One plant step with the last command held, then publish the new state."""
        if self._max_k is not None and self._k >= self._max_k:
            if not self._stopped:
                self._stopped = True
                self.get_logger().info(f"max_sim_time reached at t={self.sim_time:.3f} s: "
                                       "plant stopped")
                self._publish_diagnostics()
            return
        bank, rate = self._command()
        self.plant.step(self.dt, bank, rate)
        self._k += 1
        self.counters["steps"] += 1
        self._publish()

    def _command(self) -> tuple[float, float]:
        """The command to hold over the next step: the last one, or the failsafe's.

        Failsafe (like PX4's offboard-loss COM_OF_LOSS_T): no command for
        ``command_timeout`` wall or simulated seconds -> wings level, gamma held (rate 0),
        until the next command arrives.
        """
        if self.command_timeout > 0.0 and self._cmd_wall is not None:
            since = max(time.monotonic() - self._cmd_wall, (self._k - self._cmd_k) * self.dt)
            if since >= self.command_timeout:
                if not self.failsafe:
                    self.failsafe = True
                    self.counters["command_timeouts"] += 1
                    self.get_logger().warning(
                        f"no command for {since:.2f} s: failsafe, wings level, gamma held")
                return 0.0, 0.0
        return self._bank, self._gamma_rate

    def _on_cmd(self, raw: bytes) -> None:
        with self.lock:
            self._command_message(raw)

    def _command_message(self, raw: bytes) -> None:
        try:
            self.counters["commands_received"] += 1
            try:
                stamp, _, (bank, rate, _) = decode_vector3_stamped(raw)
            except CdrError as exc:
                self.counters["commands_undecodable"] += 1
                self.get_logger().warning(f"undecodable command ignored: {exc}",
                                          throttle_duration_sec=2.0)
                return
            if not (math.isfinite(bank) and math.isfinite(rate)):
                self.counters["commands_nonfinite"] += 1
                self.get_logger().warning("non-finite command ignored", throttle_duration_sec=2.0)
                return
            self._bank, self._gamma_rate = -bank, rate     # ROS sign -> paper sign
            self._cmd_wall, self._cmd_k = time.monotonic(), self._k
            if self.failsafe:
                self.failsafe = False
                self.get_logger().info("commands back: failsafe off")
            if stamp != self._awaiting or self._answered:
                self.counters["commands_unmatched"] += 1
                return
            self._answered = self._started = True
            if self.lockstep and self.rtf == 0.0:
                self._advance()
        except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
            self.get_logger().error(f"command callback failed: {exc!r}", throttle_duration_sec=2)

    def _on_tick(self) -> None:
        """Paced stepping (free-running, or lockstep at a finite realtime factor)."""
        with self.lock:
            self._tick()

    def _tick(self) -> None:
        if self._stopped:
            return
        if self._awaiting is None:
            self._publish()
        elif not self.lockstep or self._answered:
            self._advance()

    def _on_watchdog(self) -> None:
        """Lockstep: re-offer the initial state until answered; step on a timeout."""
        with self.lock:
            self._watchdog()
            started = self._started
        slow = round(min(WATCHDOG_PERIODS[1], self.timeout / 4) * NS_PER_S)
        if started and self._watchdog_timer.timer_period_ns != slow:
            self._watchdog_timer.timer_period_ns = slow   # answered: only the timeout left

    def _watchdog(self) -> None:
        if self._stopped:
            return
        if self._awaiting is None:
            if self.rtf == 0.0 and self._odom_pub.get_subscription_count() > 0:
                self._publish()
            return
        waited = time.monotonic() - self._published_wall
        if not self._started:
            if waited >= min(self.timeout, OFFER_PERIOD):
                self._publish()  # nobody has answered yet: offer the same state again
            return
        if self._answered or waited < self.timeout:
            return
        self.counters["lockstep_timeouts"] += 1
        self.get_logger().warning(f"lockstep: no command for {self.timeout} s, stepping with "
                                  "the last one", throttle_duration_sec=5.0)
        self._advance()

    def _publish_diagnostics(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        with self.lock:
            counters = dict(self.counters)
        values = [KeyValue(key=k, value=str(n)) for k, n in counters.items()]
        values.append(KeyValue(key="sim_time", value=f"{self.sim_time:.3f}"))
        values.append(KeyValue(key="stopped", value=str(self._stopped)))
        values.append(KeyValue(key="failsafe", value=str(self.failsafe)))
        msg.status = [DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.failsafe else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}: counters",
            message="failsafe: no command, wings level" if self.failsafe else "running",
            values=values)]
        self._diag_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``sim_node`` (accepts ``--ros-args``)."""
    return run_node(SimNode, "sim_node", args, parts=SimNode.parts)


if __name__ == "__main__":
    sys.exit(main())

"""ROS parameters of the guidance node and their mapping onto the core's configuration.

:data:`GUIDANCE_PARAMETERS` lists every parameter with its default, unit, range and
description; :func:`declare` turns them into ``ParameterDescriptor``s. :func:`settings_from`
builds a :class:`~liepc_guidance.core.supervisor_io.SupervisorSettings` (``GuidanceConfig`` +
``Limits`` + ``Geofence`` + node options) from a ``{name: value}`` dict and raises
``ValueError`` naming the bad parameter.
Angles are given in degrees in the parameters and converted to radians here.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter

from liepc_guidance.core.controller import AdaptiveStep, Weights
from liepc_guidance.core.geodetic import GeodeticError, Origin
from liepc_guidance.core.mission import MAX_ACCEPTANCE_RADIUS, Geofence
from liepc_guidance.core.mission_document import Limits
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.odometry_gate import GateParams
from liepc_guidance.core.supervisor_io import SupervisorSettings
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import L1_SWITCHING, LAWS, FlyableParams, GuidanceConfig
from liepc_guidance.share import airframe


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    ``value`` is the default; a :class:`rclpy.parameter.Parameter.Type` instead declares a
    parameter with no default (the arrays whose absence means "the paper's weights").
    ``bounds`` = (low, high) for numbers, ``choices`` for strings; ``read_only`` ones can
    only be set at start-up (``--ros-args --params-file`` or ``-p``).
    """

    name: str
    value: Any
    description: str
    bounds: tuple[float, float] | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False


GUIDANCE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("model", "3d", "guidance model: planar ([x, y, psi]) or 3d ([x, y, z, psi, gamma])",
              choices=("planar", "3d")),
    ParamSpec("controller", "liepc",
              "guidance law: liepc (Lu's predictive control), l1 or npfg (the baselines)",
              choices=LAWS),
    ParamSpec("speed", 150.0, "airspeed V, m/s", (1.0, 1000.0)),
    ParamSpec("bank_max_deg", 80.0, "bank bound |phi|, deg", (1.0, 89.0)),
    ParamSpec("gamma_max_deg", 5.0, "flight-path-angle bound |gamma|, deg", (0.1, 45.0)),
    ParamSpec("gamma_rate_max_deg", 30.0, "flight-path-angle rate bound, deg/s", (0.1, 360.0)),
    ParamSpec("h", 0.5, "initial prediction interval h of waypoint legs, s", (0.01, 10.0)),
    ParamSpec("loiter_h", 1.75, "initial prediction interval h of loiter legs, s (0 = h)",
              (0.0, 10.0)),
    ParamSpec("adaptive", False, "adaptive h (Carloni & Bousson) on legs that do not say"),
    ParamSpec("alpha_initial", 0.01, "adaptive-h step size in the first switch_time s of a leg",
              (0.0, 10.0)),
    ParamSpec("alpha_final", 1e-4, "adaptive-h step size afterwards", (0.0, 10.0)),
    ParamSpec("adaptive_switch_time", 20.0, "time into a leg when alpha switches, s",
              (0.0, 1e6)),
    ParamSpec("h_min", 0.05, "lower bound of h, s", (0.001, 10.0)),
    ParamSpec("h_max", 2.0, "upper bound of h, s", (0.001, 10.0)),
    ParamSpec("adaptive_max_change", 0.0, "largest change of h per update, s (0 = unlimited)",
              (0.0, 10.0)),
    ParamSpec("q_coeff", Parameter.Type.DOUBLE_ARRAY,
              "Q_ii coefficients (n values; unset or empty = the paper's weights)"),
    ParamSpec("q_h_power", Parameter.Type.DOUBLE_ARRAY, "Q_ii power of h (n values)"),
    ParamSpec("q_error_power", Parameter.Type.DOUBLE_ARRAY,
              "Q_ii power of 1/(|e_i|+eps) (n values; unset = zeros)"),
    ParamSpec("r_diag", Parameter.Type.DOUBLE_ARRAY, "R diagonal (m values)"),
    ParamSpec("acceptance_radius", 50.0,
              "waypoint acceptance radius for legs that do not give one, m",
              (0.1, MAX_ACCEPTANCE_RADIUS)),
    ParamSpec("approach_course", True,
              "switch distance from the course actually flown (false = the paper's leg course)"),
    ParamSpec("wind_estimation", True, "estimate a constant wind from the odometry twist"),
    ParamSpec("angles_from_velocity", True, "psi, gamma = course and flight-path angle of the "
              "odometry twist (false: yaw and -pitch of the pose)", read_only=True),
    ParamSpec("aircraft", "", "airframe name (config/airframes) or file: its V, bounds, bank "
              "lag and flyable defaults replace speed, *_max_deg, bank_lag, "
              "bank_rate_max_deg (and the h factors, climb_fraction, join_radius_factor the "
              "file sets) (\"\" = those parameters)",
              read_only=True),
    ParamSpec("l1_period", 6.0, "L1 baseline: period T, s", (0.5, 100.0)),
    ParamSpec("l1_damping", 0.75, "L1 baseline: damping zeta", (0.1, 2.0)),
    ParamSpec("l1_switching", "px4",
              "L1 waypoint switch: px4 (max(acceptance, min(500 m, L1))), arduplane "
              "(min(WP_RADIUS, L1) x turn/90 deg) or mission (the leg's own rule)",
              choices=L1_SWITCHING),
    ParamSpec("l1_wp_radius", 0.0,
              "L1 arduplane switching: ArduPlane's WP_RADIUS, m (0 = raised to the L1 distance)",
              (0.0, 1e5)),
    ParamSpec("l1_period_lb", True,
              "L1: raise the period to NPFG's stability bound for the known bank_lag"),
    ParamSpec("npfg_period", 10.0, "NPFG baseline: NPFG_PERIOD, s", (1.0, 100.0)),
    ParamSpec("npfg_damping", 0.7, "NPFG baseline: NPFG_DAMPING", (0.1, 1.0)),
    ParamSpec("npfg_lb_period", True,
              "NPFG baseline: NPFG_LB_PERIOD, raise the period to the roll-lag stability bound"),
    ParamSpec("npfg_ub_period", True,
              "NPFG baseline: NPFG_UB_PERIOD, lower it for track keeping (needs npfg_lb_period)"),
    ParamSpec("npfg_roll_tc", 0.5, "NPFG baseline: NPFG_ROLL_TC, roll time constant, s",
              (0.0, 2.0)),
    ParamSpec("npfg_sw_dst_mlt", 0.32,
              "NPFG baseline: NPFG_SW_DST_MLT, switch distance / track error bound", (0.1, 1.0)),
    ParamSpec("npfg_period_sf", 1.5, "NPFG baseline: NPFG_PERIOD_SF, period safety factor",
              (1.0, 10.0)),
    ParamSpec("bank_lag", 0.0,
              "the airframe's bank time constant, s (0 = instant); switches come 3x earlier",
              (0.0, 10.0)),
    ParamSpec("flyable", True, "the flyable extras of the predictive law (issue 13; false = the "
              "paper's law, FlyableParams.off(); the parameters below are then ignored)"),
    ParamSpec("carrot_gain", 0.5, "waypoint legs: per-update heading-loop contraction of the "
              "look-ahead carrot (<= 1 chatter-free, < 2 stable; 0 = the waypoint itself)",
              (0.0, 1.99)),
    ParamSpec("carrot_damping", 2.0, "waypoint legs: carrot no farther than gives the "
              "cross-track loop this damping ratio (0 = step-gain bound only)", (0.0, 10.0)),
    ParamSpec("carrot_h_factor", 2.0, "waypoint legs away from their turns: the law predicts "
              "over this many times the leg's h, the carrot as at the leg's h (0 or 1 = off)",
              (0.0, 10.0)),
    ParamSpec("carrot_line_damping", 0.0, "waypoint legs, heading along the leg: the "
              "carrot's damping bound instead of carrot_damping (0 = carrot_damping always)",
              (0.0, 10.0)),
    ParamSpec("carrot_line_heading_deg", 10.0, "waypoint legs: within this heading of the "
              "leg's course (blended out to twice it) carrot_line_damping applies, deg",
              (0.0, 90.0)),
    ParamSpec("lag_lead", True, "evaluate the law at the state led by bank_lag (roll lag in "
              "the prediction)"),
    ParamSpec("lag_h_factor", 2.0, "legs start with h >= lag_h_factor * bank_lag", (0.0, 10.0)),
    ParamSpec("turn_h_factor", 0.5, "legs start with h >= turn_h_factor / largest turn rate "
              "(g tan(bank_max) / V)", (0.0, 10.0)),
    ParamSpec("bank_rate_max_deg", 0.0, "bank command rate limit, deg/s (0 = none)",
              (0.0, 720.0)),
    ParamSpec("command_lag", 0.15, "instant-roll aircraft (bank_lag 0): virtual roll lag of "
              "the bank command, s (first-order in tan(bank), flown as the known lag; 0 = none)",
              (0.0, 2.0)),
    ParamSpec("command_rate_max_deg", math.degrees(8.0), "with command_lag: rate limit of the "
              "bank sent, deg/s (0 = none)", (0.0, 2000.0)),
    ParamSpec("lag_rate_factor", 3.0, "bank_lag > 0 and no bank_rate_max_deg: the bank command "
              "rate limit is lag_rate_factor * bank_max / bank_lag (0 = none)", (0.0, 10.0)),
    ParamSpec("filter_time", 1.0, "complementary odometry filter time constant, s (0 = raw)",
              (0.0, 60.0)),
    ParamSpec("gamma_filter_factor", 1.0, "the filter's flight-path-angle time constant as a "
              "fraction of filter_time (0 = the measured flight-path angle)", (0.0, 10.0)),
    ParamSpec("altitude_h", 0.0, "the altitude channel's (z, gamma) own prediction interval, s "
              "(0 = the law's h)", (0.0, 10.0)),
    ParamSpec("loiter_trim_time", 0.0, "integral time of the loiter's cross-track trim, s "
              "(0 = none)", (0.0, 600.0)),
    ParamSpec("loiter_trim_gain", 0.0, "the loiter trim's proportional share, m of reference "
              "shift per m of cross-track", (0.0, 10.0)),
    ParamSpec("loiter_trim_limit", 15.0, "the loiter trim's largest shift, m (unless its "
              "integral alone is larger)", (0.0, 100.0)),
    ParamSpec("bank_trim_time", 0.0, "time constant of the loiter's bank trim (the bank "
              "deficit seen in the course rate), s (0 = none)", (0.0, 600.0)),
    ParamSpec("loiter_lead_factor", 1.0, "the law's lag lead on a loiter's pattern after the "
              "join, in its own (ramped in over 15 s; 1 = the same)", (0.5, 3.0)),
    ParamSpec("feedforward", True, "control cost on u - u_ff (the reference's own bank and "
              "gamma rate) instead of u"),
    ParamSpec("climb_fraction", 0.9, "altitude error clipped to climb_fraction h V gamma_max: a "
              "steady climb at that fraction of gamma_max (0 = unclipped)", (0.0, 1.0)),
    ParamSpec("join_radius_factor", 1.1, "loiter entry: Dubins join planned at this many R_min",
              (1.0, 10.0)),
    ParamSpec("join_lead_factor", 0.0, "loiter entry: the join planned from the pose this many "
              "bank_lag ahead on the estimated bank (0 = the aircraft's pose)", (0.0, 5.0)),
    ParamSpec("join_drift_share", 0.0, "loiter entry: the join's costing expects the drift "
              "off the pattern while rolling onto it to be |d kappa| V^2 T^2 / this (0 = the "
              "planner's default)", (0.0, 50.0)),
    ParamSpec("turn_planning", True, "waypoint legs: fly over waypoints whose turn cannot be "
              "flown by and fly planned Dubins turn-arounds after fly-over waypoints"),
    ParamSpec("max_fly_by_turn_deg", 120.0, "largest course change flown by, deg (larger: "
              "fly-over, with turn_planning)", (1.0, 180.0)),
    ParamSpec("ramp_lag_factor", 4.0, "race-track / figure-8 junctions and route fillets as "
              "curvature ramps flown in this many bank_lag (0 = curvature steps)", (0.0, 100.0)),
    ParamSpec("lag_radius_factor", 1.2, "route legs with a bank_lag: fillet and turn radius in "
              "ground turn radii (0 = the route's own 1.1)", (0.0, 10.0)),
    ParamSpec("bank_measurement_time", -1.0, "the bank estimate pulled towards the odometry's "
              "roll (the measured bank) with this time constant, s (0 = the measurement; "
              "-1 = not read: the commands' roll model alone)", (-1.0, 60.0)),
    ParamSpec("online_lag", False, "estimate the roll time constant online from the odometry "
              "(prior: bank_lag) for the bank estimate and the lag lead"),
    ParamSpec("level_time", 2.0, "hold/safe command: time constant of the return to gamma=0, s",
              (0.05, 100.0)),
    ParamSpec("control_mode", "odom",
              "odom: one command per odometry message; timer: at control_rate on the latest",
              choices=("odom", "timer"), read_only=True),
    ParamSpec("control_rate", 50.0, "control rate, Hz (also the dt given to the controller)",
              (0.1, 1000.0), read_only=True),
    ParamSpec("stale_odometry_timeout", 0.5,
              "no valid odometry for this long (wall clock) = stale: safe command, s",
              (0.01, 60.0)),
    ParamSpec("safe_command_rate", 10.0, "rate of the safe command while odometry is stale, Hz",
              (0.1, 1000.0), read_only=True),
    ParamSpec("time_reset_threshold", 1.0,
              "a backwards stamp jump larger than this is a new time base (taken when /clock "
              "agrees or the odometry gate confirms it; smaller: dropped as out of order), s",
              (0.001, 1e6)),
    ParamSpec("odom_frame", "map", "required header.frame_id of odometry", read_only=True),
    ParamSpec("odom_max_age", 0.0, "drop odometry whose DDS source timestamp is older than "
              "this, s (a start-up backlog; needs the plant's clock synchronised to this "
              "host's; never in lockstep, where the plant waits for that answer; 0 = off)",
              (0.0, 60.0)),
    ParamSpec("odom_plausibility", True, "odometry gate: check position, turn, climb and "
              "velocity against the last accepted sample (docs/RELIABILITY.md)"),
    ParamSpec("odom_max_wind", 50.0, "odometry gate: wind added to 1.5 V, m/s", (0.0, 200.0)),
    ParamSpec("odom_position_margin", 10.0, "odometry gate: position noise allowance, m",
              (0.0, 1e4)),
    ParamSpec("odom_angle_margin_deg", 10.0, "odometry gate: psi/gamma noise allowance, deg",
              (0.0, 180.0)),
    ParamSpec("odom_velocity_tolerance", 20.0, "odometry gate: velocity noise allowance, m/s",
              (0.0, 1000.0)),
    ParamSpec("odom_max_step", 0.5, "odometry gate: a stamp further ahead is a new time base, s",
              (0.001, 60.0)),
    ParamSpec("odom_reset_confirmations", 3,
              "odometry gate: agreeing samples that make a new time base", (1, 1000)),
    ParamSpec("odom_reset_quiet", 0.5, "odometry gate: silence of the followed stream before a "
              "new time base is taken without /clock agreeing, s (wall)", (0.0, 60.0)),
    ParamSpec("resume_file", "auto",
              "file where the accepted mission and progress are kept so a restarted node "
              "resumes ('auto' = $LIEPC_STATE_DIR or ~/.ros/liepc_guidance/<node>.json, "
              "'' = off)", read_only=True),
    ParamSpec("resume_from_status_history", False,
              "take resume hints from latched mission/status of other participants (a "
              "ground station relaying it); off: a forged status cannot skip waypoints",
              read_only=True),
    ParamSpec("idle_hold", True, "no mission but a flying aircraft: loiter about it (hold)"),
    ParamSpec("hold_radius", 0.0, "radius of that loiter, m (0 = 2 R_min; never below)",
              (0.0, 1e5)),
    ParamSpec("mission_wind", 0.0, "wind loiter radii are checked against at least (the "
              "forecast), m/s; the wind estimated in flight is checked too", (0.0, 50.0)),
    ParamSpec("fence_home", [0.0, 0.0], "home point (x, y) of the fence and of the return, m"),
    ParamSpec("fence_radius", 0.0, "horizontal fence radius about home, m (0 = off)",
              (0.0, 1e7)),
    ParamSpec("fence_polygon", Parameter.Type.DOUBLE_ARRAY,
              "fence polygon x1, y1, x2, y2, ... (m; unset or empty = off)"),
    ParamSpec("fence_altitude_min", -1e6, "altitude band lower bound, m", (-1e6, 1e6)),
    ParamSpec("fence_altitude_max", 1e6, "altitude band upper bound, m", (-1e6, 1e6)),
    ParamSpec("fence_return_radius", 0.0,
              "radius of the return loiter about home, m (0 = 2 R_min; never below 2 R_min)",
              (0.0, 1e6)),
    ParamSpec("fence_resume_delay", 2.0,
              "time back inside the fence before the mission resumes, s", (0.0, 600.0)),
    ParamSpec("max_mission_bytes", 256 * 1024, "largest mission document accepted, bytes",
              (64, 16 * 1024 * 1024)),
    ParamSpec("max_mission_depth", 8, "deepest nesting of a mission document", (2, 64)),
    ParamSpec("max_mission_legs", 100, "most legs in a mission", (1, 100000)),
    ParamSpec("max_mission_waypoints", 1000, "most waypoints in a mission", (1, 1000000)),
    ParamSpec("odom_qos", "sensor_data",
              "odom subscription: sensor_data (best effort: MAVROS, any publisher) or reliable "
              "(lockstep)", choices=("sensor_data", "reliable"), read_only=True),
    ParamSpec("origin", Parameter.Type.DOUBLE_ARRAY,
              "geodetic origin of map [lat deg, lon deg, alt m AMSL] (unset = each mission's)",
              read_only=True),
)

SPECS = {spec.name: spec for spec in GUIDANCE_PARAMETERS}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ParameterDescriptor with description, range and read-only flag."""
    text = spec.description
    if spec.choices:
        text += f" (one of: {', '.join(spec.choices)})"
    desc = ParameterDescriptor(description=text, read_only=spec.read_only)
    if spec.bounds is not None and isinstance(spec.value, bool) is False:
        low, high = spec.bounds
        if isinstance(spec.value, int):
            desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
    return desc


def _is_double(spec: ParamSpec) -> bool:
    if spec.value is Parameter.Type.DOUBLE_ARRAY:
        return True
    values = spec.value if isinstance(spec.value, list) else [spec.value]
    return bool(values) and all(isinstance(v, float) for v in values)


def _accept_integers(node, specs: tuple[ParamSpec, ...]) -> None:
    """Integer overrides of double parameters become doubles (``-p speed:=150``).

    rclpy types ``150`` and ``[0, 0]`` as INTEGER(_ARRAY) and refuses them for a DOUBLE
    parameter, so the node's overrides (command line, parameter files) are converted before
    declaring. (A run-time ``ros2 param set speed 150`` still needs ``150.0``.)
    """
    overrides = getattr(node, "_parameter_overrides", None)
    if not isinstance(overrides, dict):
        return
    for spec in specs:
        given = overrides.get(spec.name)
        if given is None or not _is_double(spec):
            continue
        if given.type_ == Parameter.Type.INTEGER:
            overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE, float(given.value))
        elif given.type_ == Parameter.Type.INTEGER_ARRAY:
            overrides[spec.name] = Parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                             [float(v) for v in given.value])


def declare(node, specs: tuple[ParamSpec, ...] = GUIDANCE_PARAMETERS) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; return the values (None where unset)."""
    _accept_integers(node, specs)
    values = {}
    for spec in specs:
        param = node.declare_parameter(spec.name, spec.value, descriptor(spec))
        values[spec.name] = param.value
    return values


def _array(values: dict[str, Any], name: str) -> tuple[float, ...] | None:
    raw = values.get(name)
    if raw is None or len(raw) == 0:
        return None
    out = tuple(float(v) for v in raw)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"parameter {name}: values must be finite")
    return out


def _weights(values: dict[str, Any], model: str) -> Weights | None:
    q = _array(values, "q_coeff")
    if q is None:
        if any(_array(values, k) for k in ("q_h_power", "q_error_power", "r_diag")):
            raise ValueError("q_h_power/q_error_power/r_diag given without q_coeff")
        return None
    n, m = (3, 1) if model == "planar" else (5, 2)
    p = _array(values, "q_h_power") or (0.0,) * len(q)
    s = _array(values, "q_error_power")
    r = _array(values, "r_diag") or (1.0,) * m
    if len(q) != n or len(r) != m:
        raise ValueError(f"model {model!r} needs {n} Q values and {m} R values, "
                         f"got q_coeff={len(q)} and r_diag={len(r)}")
    try:
        return Weights(q_coeff=q, q_h_power=p, r_diag=r, q_error_power=s)
    except ValueError as exc:
        raise ValueError(f"weights: {exc}") from None


def _fence(values: dict[str, Any]) -> Geofence | None:
    home = _array(values, "fence_home") or (0.0, 0.0)
    if len(home) != 2:
        raise ValueError("parameter fence_home: needs 2 values (x, y)")
    flat = _array(values, "fence_polygon") or ()
    if len(flat) % 2 or 0 < len(flat) < 6:
        raise ValueError("parameter fence_polygon: needs x, y pairs of at least 3 vertices")
    polygon = tuple((flat[i], flat[i + 1]) for i in range(0, len(flat), 2))
    low, high = float(values["fence_altitude_min"]), float(values["fence_altitude_max"])
    if not low < high:
        raise ValueError("fence_altitude_min must be below fence_altitude_max")
    radius = float(values["fence_radius"])
    if radius <= 0 and not polygon and low <= -1e6 and high >= 1e6:
        return None
    return Geofence(home=home, radius=radius, polygon=polygon, altitude_min=low,
                    altitude_max=high)


def _choice(values: dict[str, Any], name: str) -> str:
    value = values[name]
    if value not in SPECS[name].choices:
        raise ValueError(f"parameter {name}: {value!r} is not one of {SPECS[name].choices}")
    return value


def _origin(values: dict[str, Any]) -> Origin | None:
    raw = _array(values, "origin")
    if raw is None:
        return None
    if len(raw) != 3:
        raise ValueError("parameter origin: needs 3 values [lat deg, lon deg, alt m]")
    try:
        return Origin(*raw)
    except GeodeticError as exc:
        raise ValueError(f"parameter {exc}") from None


def settings_from(values: dict[str, Any]) -> SupervisorSettings:
    """Build the node settings; ``ValueError`` names the parameter that is wrong."""
    model = _choice(values, "model")
    law = _choice(values, "controller")
    l1_switching = _choice(values, "l1_switching")
    _choice(values, "control_mode")
    try:
        params = ModelParams(speed=float(values["speed"]),
                             bank_max=math.radians(values["bank_max_deg"]),
                             gamma_max=math.radians(values["gamma_max_deg"]),
                             gamma_rate_max=math.radians(values["gamma_rate_max_deg"]))
        adaptive = AdaptiveStep(enabled=bool(values["adaptive"]),
                                alpha_initial=float(values["alpha_initial"]),
                                alpha_final=float(values["alpha_final"]),
                                switch_time=float(values["adaptive_switch_time"]),
                                h_min=float(values["h_min"]), h_max=float(values["h_max"]),
                                max_change=float(values["adaptive_max_change"]))
    except ValueError as exc:
        raise ValueError(f"parameters: {exc}") from None
    for name in ("h", "loiter_h"):
        if values[name] and not adaptive.h_min <= values[name] <= adaptive.h_max:
            raise ValueError(f"parameter {name}={values[name]} outside [h_min, h_max]")
    config = GuidanceConfig(
        model=model, law=law, params=params, weights=_weights(values, model),
        h=float(values["h"]), loiter_h=float(values["loiter_h"]) or None, adaptive=adaptive,
        switch=SwitchParams(acceptance_radius=float(values["acceptance_radius"]),
                            approach_course=bool(values["approach_course"])),
        wind_estimation=bool(values["wind_estimation"]), level_time=float(values["level_time"]),
        bank_lag=float(values["bank_lag"]),
        l1_period=float(values["l1_period"]), l1_damping=float(values["l1_damping"]),
        l1_switching=l1_switching, l1_wp_radius=float(values["l1_wp_radius"]),
        l1_period_lb=bool(values["l1_period_lb"]),
        npfg_period=float(values["npfg_period"]), npfg_damping=float(values["npfg_damping"]),
        npfg_lb_period=bool(values["npfg_lb_period"]),
        npfg_ub_period=bool(values["npfg_ub_period"]),
        npfg_roll_tc=float(values["npfg_roll_tc"]),
        npfg_sw_dst_mlt=float(values["npfg_sw_dst_mlt"]),
        npfg_period_sf=float(values["npfg_period_sf"]), flyable=_flyable(values))
    if values["aircraft"]:
        config = airframe(values["aircraft"]).configure(config)  # AirframeError: ValueError
    limits = Limits(max_bytes=int(values["max_mission_bytes"]),
                    max_depth=int(values["max_mission_depth"]),
                    max_legs=int(values["max_mission_legs"]),
                    max_waypoints=int(values["max_mission_waypoints"]))
    return SupervisorSettings(
        config=config, limits=limits, fence=_fence(values),
        control_mode=values["control_mode"], control_rate=float(values["control_rate"]),
        stale_timeout=float(values["stale_odometry_timeout"]),
        safe_rate=float(values["safe_command_rate"]),
        time_reset_threshold=float(values["time_reset_threshold"]),
        odom_frame=str(values["odom_frame"]), resume_file=str(values["resume_file"]),
        return_radius=max(2.0 * config.params.min_turn_radius,
                          float(values["fence_return_radius"])),
        resume_delay=float(values["fence_resume_delay"]), gate=_gate(values, config.params),
        odom_qos=_choice(values, "odom_qos"), origin=_origin(values),
        angles_from_velocity=bool(values["angles_from_velocity"]),
        resume_from_status=bool(values["resume_from_status_history"]),
        idle_hold=bool(values["idle_hold"]), hold_radius=float(values["hold_radius"]),
        mission_wind=float(values["mission_wind"]), values=dict(values))


def _flyable(values: dict[str, Any]) -> FlyableParams:
    """The flyable extras (``flyable: false`` = the paper's law); ValueError names the bad one."""
    if not values["flyable"]:
        return FlyableParams.off()
    try:
        return FlyableParams(
            carrot_gain=float(values["carrot_gain"]),
            carrot_damping=float(values["carrot_damping"]), lag_lead=bool(values["lag_lead"]),
            carrot_h_factor=float(values["carrot_h_factor"]),
            carrot_line_damping=float(values["carrot_line_damping"]),
            carrot_line_heading=math.radians(values["carrot_line_heading_deg"]),
            lag_h_factor=float(values["lag_h_factor"]),
            turn_h_factor=float(values["turn_h_factor"]),
            bank_rate_max=math.radians(values["bank_rate_max_deg"]),
            command_lag=float(values["command_lag"]),
            command_rate_max=math.radians(values["command_rate_max_deg"]),
            lag_rate_factor=float(values["lag_rate_factor"]),
            filter_time=float(values["filter_time"]), feedforward=bool(values["feedforward"]),
            gamma_filter_factor=float(values["gamma_filter_factor"]),
            altitude_h=float(values["altitude_h"]),
            loiter_trim_time=float(values["loiter_trim_time"]),
            loiter_trim_gain=float(values["loiter_trim_gain"]),
            loiter_trim_limit=float(values["loiter_trim_limit"]),
            bank_trim_time=float(values["bank_trim_time"]),
            loiter_lead_factor=float(values["loiter_lead_factor"]),
            climb_fraction=float(values["climb_fraction"]),
            join_radius_factor=float(values["join_radius_factor"]),
            join_lead_factor=float(values["join_lead_factor"]),
            join_drift_share=float(values["join_drift_share"]),
            turn_planning=bool(values["turn_planning"]),
            max_fly_by_turn=math.radians(values["max_fly_by_turn_deg"]),
            ramp_lag_factor=float(values["ramp_lag_factor"]),
            lag_radius_factor=float(values["lag_radius_factor"]),
            bank_measurement_time=_measurement_time(values["bank_measurement_time"]),
            online_lag=bool(values["online_lag"]))
    except ValueError as exc:
        raise ValueError(f"parameters: {exc}") from None


def _measurement_time(value: float) -> float | None:
    """``bank_measurement_time``: a negative value (the default -1) is None, not read."""
    return None if value < 0.0 else float(value)


def _gate(values: dict[str, Any], params: ModelParams) -> GateParams:
    try:
        return GateParams(
            speed=params.speed, bank_max=params.bank_max, gamma_rate_max=params.gamma_rate_max,
            max_wind=float(values["odom_max_wind"]),
            position_margin=float(values["odom_position_margin"]),
            angle_margin=math.radians(values["odom_angle_margin_deg"]),
            velocity_tolerance=float(values["odom_velocity_tolerance"]),
            reset_threshold=float(values["time_reset_threshold"]),
            max_step=float(values["odom_max_step"]),
            confirmations=int(values["odom_reset_confirmations"]),
            quiet=float(values["odom_reset_quiet"]),
            plausibility=bool(values["odom_plausibility"]))
    except ValueError as exc:
        raise ValueError(f"parameters: {exc}") from None


STATE_DIR_ENV = "LIEPC_STATE_DIR"
"""Environment variable naming the folder of the automatic resume files."""


def state_file(node_name: str) -> str:
    """The automatic resume file of the node ``node_name`` (fully qualified).

    ``$LIEPC_STATE_DIR/<ns.node>.json``, else ``$ROS_HOME/liepc_guidance/...``, else
    ``~/.ros/liepc_guidance/...``; one file per node name, so vehicles in their own
    namespaces never share one.
    """
    folder = os.environ.get(STATE_DIR_ENV) or os.path.join(
        os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros"),
        "liepc_guidance")
    return os.path.join(folder, node_name.strip("/").replace("/", ".") + ".json")

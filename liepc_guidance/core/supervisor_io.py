"""What goes in and out of the mission supervisor: settings, commands, outputs, parsing.

:class:`~liepc_guidance.core.supervisor.MissionSupervisor` is the state machine; this
module holds the data it exchanges with its node (and with the parse worker process, which
needs the settings and the parser but not the state machine).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

from liepc_guidance.core.geodetic import Origin
from liepc_guidance.core.mission import Geofence, Mission, parse_mission
from liepc_guidance.core.mission_document import Limits, MissionError, load_document
from liepc_guidance.core.odometry_gate import GateParams
from liepc_guidance.core.resume import ResumeWrite
from liepc_guidance.core.status import MissionStatus
from liepc_guidance.core.types import GuidanceConfig, GuidanceOutput

HISTORY_WINDOW = 15.0
"""Seconds after start-up during which latched statuses may move a mission's resume point."""
COUNTERS = ("odom_received", "odom_dropped_not_finite", "odom_dropped_wrong_frame",
            "odom_dropped_undecodable",
            "odom_dropped_bad_quaternion", "odom_dropped_duplicate", "odom_dropped_out_of_order",
            "odom_dropped_future_stamp", "odom_dropped_time_jump", "odom_dropped_position_jump",
            "odom_dropped_turn_rate", "odom_dropped_climb_rate", "odom_dropped_velocity_mismatch",
            "odom_dropped_publisher", "odom_dropped_late", "missions_superseded", "idle_holds",
            "clock_resets", "commands_published", "safe_commands_published",
            "missions_accepted", "missions_rejected", "missions_duplicate", "law_errors",
            "nonfinite_commands", "stale_events", "fence_exits", "parameter_changes_applied",
            "parameter_changes_refused", "resume_file_errors", "wind_warnings")
"""The diagnostics counters, in the order they are published."""


@dataclass
class SupervisorSettings:
    """Everything the supervisor (and its node) derives from the node parameters.

    Attributes:
        config: the guidance configuration.
        limits: mission document limits.
        fence: the geofence, or None.
        control_mode: ``odom`` (one command per odometry) or ``timer`` (at control_rate).
        control_rate: Hz; ``1 / control_rate`` is the dt given to the guidance.
        stale_timeout: wall-clock time without valid odometry that is stale, s.
        safe_rate: rate of the safe command while stale, Hz (the node's timer).
        time_reset_threshold: a backwards stamp jump larger than this is a clock reset, s.
        odom_frame: required frame of odometry and paths (the node's decoding).
        resume_file: file where progress is kept ("" = off).
        return_radius: radius of the fence-return loiter about home, m.
        resume_delay: time back inside the fence before the mission resumes, s.
        odom_qos: the node's odometry subscription, ``sensor_data`` or ``reliable``.
        origin: geodetic origin of the map frame (lat/lon mission points are converted
            about it, documents with another origin re-expressed), None = each mission's.
        angles_from_velocity: psi and gamma from the odometry's velocity (course and
            flight-path angle), not its attitude (the node's decoding).
        gate: the odometry integrity gate's limits
            (:mod:`liepc_guidance.core.odometry_gate`).
        resume_from_status: take resume hints from latched ``mission/status`` messages
            of other participants (a ground station the user named). Off by default: a
            forged latched status must not skip waypoints or complete a mission; the
            node's own progress comes from its resume store.
        idle_hold: with no mission but odometry of a flying aircraft, loiter about the
            position where it was first seen (state ``hold``).
        hold_radius: radius of that loiter, m (never below 2 R_min; 0 = 2 R_min).
        mission_wind: the wind loiter radii are checked against at least (the forecast),
            m/s; the node's estimate is checked too once it has one (the supervisor).
        values: the parameter values these were built from.
    """

    config: GuidanceConfig = field(default_factory=GuidanceConfig)
    limits: Limits = field(default_factory=Limits)
    fence: Geofence | None = None
    control_mode: str = "odom"
    control_rate: float = 50.0
    stale_timeout: float = 0.5
    safe_rate: float = 10.0
    time_reset_threshold: float = 1.0
    odom_frame: str = "map"
    resume_file: str = ""
    return_radius: float = 0.0
    resume_delay: float = 2.0
    odom_qos: str = "sensor_data"
    origin: Origin | None = None
    angles_from_velocity: bool = True
    gate: GateParams = field(default_factory=GateParams)
    resume_from_status: bool = False
    idle_hold: bool = True
    hold_radius: float = 0.0
    mission_wind: float = 0.0
    values: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Command:
    """One command for ``cmd``.

    ``bank`` in the paper's sign (positive = left turn; ROS adapters negate it), rad;
    ``gamma_rate`` rad/s; ``stamp_ns`` the odometry it answers (the safe command: the last
    odometry's stamp plus the wall time since). ``output`` is the guidance update it came
    from, None for the safe command.
    """

    stamp_ns: int
    bank: float
    gamma_rate: float
    output: GuidanceOutput | None = None


@dataclass
class Outputs:
    """What one supervisor call asks the node to publish, in this order."""

    active: bytes | None = None
    """A newly accepted document, for ``mission/active``."""
    statuses: list[MissionStatus] = field(default_factory=list)
    command: Command | None = None
    saves: ResumeWrite | None = None
    """What to persist (the resume file), before the statuses are published."""


class Log(Protocol):
    """Where the supervisor reports; ``throttle`` (s) limits messages of one ``key``."""

    def __call__(self, level: int, text: str, throttle: float = 0.0, key: str = "") -> None:
        """``level`` is a :mod:`logging` level."""


def _no_log(level: int, text: str, throttle: float = 0.0, key: str = "") -> None:
    """Discard (tests that do not look at the log)."""


def parse_document(document: bytes, settings: SupervisorSettings,
                   tree: dict | None = None) -> Mission:
    """The mission of ``document`` under ``settings``; raises :class:`MissionError`.

    ``tree``: the document already decoded (an accepted mission's ``source``), so only
    its size is checked against the limits again, not its text decoded (seconds of YAML).
    """
    if tree is not None and len(document) > settings.limits.max_bytes:
        raise MissionError(f"document is {len(document)} bytes, limit "
                           f"{settings.limits.max_bytes}")
    # Legs without their own acceptance radius get the guidance's (the node parameter);
    # loiter radii are checked against the forecast (mission_wind) or the model's wind.
    params = settings.config.params
    wind = max(settings.mission_wind, math.hypot(*params.wind))
    return parse_mission(load_document(document, settings.limits) if tree is None else tree,
                         params.min_turn_radius, settings.limits,
                         settings.fence, origin=settings.origin,
                         acceptance_radius=settings.config.switch.acceptance_radius,
                         airspeed=params.speed, wind_speed=wind)


def parse_result(document: bytes, settings: SupervisorSettings) -> Mission | MissionError:
    """:func:`parse_document` that returns the error instead of raising (thread-safe)."""
    try:
        return parse_document(document, settings)
    except MissionError as exc:
        return exc
    except Exception as exc:  # noqa: BLE001 - the parser promises MissionError only
        return MissionError(f"internal parser error: {exc!r}")

"""The jobs of the parse worker process (issue 16): what they carry and how they run.

Pure functions on picklable data, run in the worker process
(:mod:`liepc_guidance.ros.parse_worker`) for jobs the node sends, and by the mission
intake there (:mod:`liepc_guidance.ros.mission_intake`) for documents it receives.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

from liepc_guidance.core.mission import Mission, MissionError, mission_id
from liepc_guidance.core.route import RouteGeometry, RouteRequest, UnservableRouteError
from liepc_guidance.core.supervisor_io import SupervisorSettings, parse_document
from liepc_guidance.ros.conversions import path_to_document
from liepc_guidance.ros.visualization import serialized_visuals

KINDS = ("mission", "path")
"""Job kinds: a mission document (bytes), a serialized nav_msgs/Path (CDR bytes)."""


@dataclass(frozen=True)
class ParseJob:
    """One document to parse; ``seq`` is the caller's number for it."""

    seq: int
    kind: str
    payload: bytes
    settings: SupervisorSettings
    source: str


@dataclass(frozen=True)
class ParseResult:
    """The outcome: ``mission`` or ``error``; ``document`` is what ``mid`` identifies."""

    seq: int
    source: str
    settings: SupervisorSettings
    document: bytes
    mid: str
    mission: Mission | None
    error: str
    seconds: float
    visuals: tuple[bytes, bytes] | None = None
    """The mission's plan and markers messages, serialized (see ``visualization``)."""


@dataclass(frozen=True)
class RouteResult:
    """The route built for the request ``token``, or the error."""

    token: int
    geometry: RouteGeometry | None
    error: str
    seconds: float


def run_route(job: RouteRequest) -> RouteResult:
    """Build the route of ``job``; never raises."""
    begin = time.monotonic()
    try:
        return RouteResult(job.token, job.build(), "", time.monotonic() - begin)
    except Exception as exc:  # noqa: BLE001 - reported, the node holds
        error = str(exc) if isinstance(exc, UnservableRouteError) else repr(exc)
        return RouteResult(job.token, None, error, time.monotonic() - begin)


def _path_document(raw: bytes, settings: SupervisorSettings) -> bytes:
    from nav_msgs.msg import Path
    from rclpy.serialization import deserialize_message

    try:
        msg = deserialize_message(raw, Path)
    except Exception as exc:  # noqa: BLE001 - any failure is "not a Path"
        raise ValueError(f"not a serialized nav_msgs/Path: {exc}") from None
    if len(msg.poses) > settings.limits.max_waypoints:
        raise ValueError(f"{len(msg.poses)} poses, limit {settings.limits.max_waypoints}")
    return path_to_document(msg, settings.odom_frame)


def run_job(job: ParseJob) -> ParseResult:
    """Parse one job; never raises (errors are in the result)."""
    start = time.monotonic()
    document, error, mission = job.payload, "", None
    try:
        if job.kind == "path":
            try:
                document = _path_document(job.payload, job.settings)
            except ValueError as exc:
                raise MissionError(f"mission/path: {exc}") from None
        mission = parse_document(document, job.settings)
    except MissionError as exc:
        error = str(exc)
    except Exception as exc:  # noqa: BLE001 - the parser promises MissionError only
        error = f"internal parser error: {exc!r}"
    visuals = None
    if mission is not None:
        with contextlib.suppress(Exception):   # then the node builds them itself
            config = job.settings.config
            visuals = serialized_visuals(mission, config.params.min_turn_radius,
                                         config.switch, job.settings.odom_frame)
    return ParseResult(job.seq, job.source, job.settings, document, mission_id(document),
                       mission, error, time.monotonic() - start, visuals)

"""Persistence of mission progress, so that a restarted guidance resumes where it was.

:class:`MissionSupervisor <liepc_guidance.core.supervisor.MissionSupervisor>` saves a
record after every status it publishes (mission id, document, leg, waypoint, completed) and
reads it once at start-up. :class:`ResumeStore` is what it needs; :class:`FileResumeStore`
is the node's (the ``resume_file`` parameter).
"""

from __future__ import annotations

import json
import os
from typing import Protocol

from liepc_guidance.core.status import MissionStatus

Resume = tuple[int, int, bool]
"""(leg, waypoint, completed) where an accepted mission starts."""


def resume_of(hint: MissionStatus) -> Resume:
    """Where a mission starts after a status (a latched one) that reports its progress."""
    completed = hint.state == "completed"
    return (0 if completed else hint.leg, max(hint.waypoint, 0), completed)


def progress_record(status: MissionStatus, document: bytes) -> dict:
    """The record saved after ``status`` of the mission ``document`` (JSON-able)."""
    return {"mission_id": status.mission_id, "document": document.decode("utf-8"),
            "leg": status.leg, "waypoint": status.waypoint,
            "legs_completed": status.legs_completed, "completed": status.state == "completed"}


def read_record(data: dict) -> tuple[bytes, Resume]:
    """The document and resume point of a loaded record.

    Raises KeyError, ValueError, TypeError or AttributeError when it is not a record.
    """
    document = data["document"].encode("utf-8")
    return document, (int(data["leg"]), max(int(data["waypoint"]), 0), bool(data["completed"]))


class ResumeStore(Protocol):
    """Persistence of the progress (a file in the node)."""

    def load(self) -> dict | None:
        """The saved record, None if there is none; OSError/ValueError if unreadable."""

    def save(self, record: dict) -> None:
        """Replace the saved record (atomically); OSError on failure."""


class FileResumeStore:
    """A JSON file, replaced atomically (write a temporary file, then rename)."""

    def __init__(self, path: str) -> None:
        """Keep the record in ``path``."""
        self.path = path

    def load(self) -> dict | None:
        """The record, or None if the file does not exist."""
        if not os.path.exists(self.path):
            return None
        with open(self.path, encoding="utf-8") as fh:
            data = json.load(fh)
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
        return data

    def save(self, record: dict) -> None:
        """Write ``record``; the old file stays whole until the new one is complete."""
        tmp = f"{self.path}.tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(record, fh)
        os.replace(tmp, self.path)

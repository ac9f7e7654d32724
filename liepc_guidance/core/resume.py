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

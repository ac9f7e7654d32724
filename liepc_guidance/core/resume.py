"""Persistence of the accepted mission and its progress, so a restarted guidance resumes.

Two records (docs/RELIABILITY.md, "Resume and status trust"):

* the **mission** (its id and document), written once, when it is accepted;
* the **progress** (mission id, leg, waypoint, completed: ~100 bytes), written after every
  status the supervisor publishes.

:class:`MissionSupervisor <liepc_guidance.core.supervisor.MissionSupervisor>` says what to
write after each call (:class:`ResumeWrite`, in :attr:`Outputs.saves
<liepc_guidance.core.supervisor_io.Outputs.saves>`); the node writes it after it released
the supervisor's lock, before it publishes that call's statuses (a published progress
survives a crash right after it). Each record is replaced atomically (temporary file, then
``os.replace``), so a crash at any moment leaves a whole old or a whole new record of each;
the pair is consistent because the progress names its mission: a progress of another
mission (a crash between a new mission and its first progress) is ignored and the mission
starts at its beginning. :class:`ResumeStore` is what the supervisor needs;
:class:`FileResumeStore` is the node's (the ``resume_file`` parameter).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from liepc_guidance.core.mission import mission_id
from liepc_guidance.core.status import MissionStatus

Resume = tuple[int, int, bool]
"""(leg, waypoint, completed) where an accepted mission starts."""


def resume_of(hint: MissionStatus) -> Resume:
    """Where a mission starts after a status (a latched one) that reports its progress."""
    completed = hint.state == "completed"
    return (0 if completed else hint.leg, max(hint.waypoint, 0), completed)


def progress_record(status: MissionStatus) -> dict:
    """The progress record after ``status`` (JSON-able; no document)."""
    return {"mission_id": status.mission_id, "leg": status.leg, "waypoint": status.waypoint,
            "legs_completed": status.legs_completed, "completed": status.state == "completed"}


def read_record(data: dict) -> tuple[bytes, Resume]:
    """The document and resume point of a loaded record (:meth:`ResumeStore.load`).

    Raises KeyError, ValueError, TypeError or AttributeError when it is not a record.
    """
    document = data["document"].encode("utf-8")
    return document, (int(data["leg"]), max(int(data["waypoint"]), 0), bool(data["completed"]))


@dataclass
class ResumeWrite:
    """What one supervisor call asks to persist, in this order (each None = unchanged)."""

    mission: tuple[str, bytes] | None = None
    """A newly accepted mission: (mission id, document)."""
    progress: dict | None = None
    """The latest progress record of the call (:func:`progress_record`; latest wins)."""


class ResumeStore(Protocol):
    """Persistence of the mission and its progress (files in the node)."""

    def load(self) -> dict | None:
        """The saved mission with its progress, None if there is none.

        Keys ``mission_id``, ``document``, ``leg``, ``waypoint``, ``completed``;
        OSError/ValueError if unreadable.
        """

    def save_mission(self, mid: str, document: bytes) -> None:
        """Replace the saved mission (atomically); OSError on failure."""

    def save_progress(self, record: dict) -> None:
        """Replace the saved progress (atomically); OSError on failure."""


class ResumeWriter:
    """Writes :class:`ResumeWrite` values to a store in order, on one thread.

    A mission that could not be written is tried again before every later write, and no
    progress is written meanwhile: the records on disk stay the last consistent pair (the
    earlier mission and its progress) rather than a progress the mission file does not
    have. ``on_error`` gets every OSError (the write of that call is then over).
    """

    def __init__(self, store: ResumeStore, on_error: Callable[[OSError], None]) -> None:
        """Write to ``store``; report failures to ``on_error``."""
        self.store, self.on_error = store, on_error
        self._unsaved: tuple[str, bytes] | None = None   # a mission still to write

    def write(self, saves: ResumeWrite) -> None:
        """The call's mission (if any, or one still unsaved), then its progress."""
        if saves.mission is not None:
            self._unsaved = saves.mission
        try:
            if self._unsaved is not None:
                self.store.save_mission(*self._unsaved)
                self._unsaved = None
            if saves.progress is not None:
                self.store.save_progress(saves.progress)
        except OSError as exc:
            self.on_error(exc)


def mission_path(path: str) -> str:
    """Where :class:`FileResumeStore` keeps the mission of the progress file ``path``."""
    root, ext = os.path.splitext(path)
    return f"{root}.mission{ext or '.json'}"


def _read(path: str) -> dict | None:
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a JSON object")
    return data


def _replace(path: str, text: str, durable: bool) -> None:
    """Write ``text`` to ``path`` atomically; ``durable``: fsync the file and its folder."""
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        if durable:
            fh.flush()
            os.fsync(fh.fileno())
    os.replace(tmp, path)
    if durable:
        folder = os.open(os.path.dirname(os.path.abspath(path)), os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)


class FileResumeStore:
    """Two JSON files, each replaced atomically: the progress at ``path``, the mission next to it.

    fsync policy: the mission (once per accepted mission) is fsynced, file and folder, so
    it survives a power loss; the progress (every status) is not: ``os.replace`` makes it
    atomic against a crash of the process (what the kernel was given is kept), and a power
    loss may lose the latest progress records (an earlier waypoint is resumed) or, on a
    file system without ext4's replace-on-rename flush, leave an empty progress file, which
    reads as unreadable (counted; the node then holds).
    """

    def __init__(self, path: str) -> None:
        """Keep the progress in ``path``, the mission in :func:`mission_path` of it."""
        self.path = path
        self.mission_path = mission_path(path)

    def load(self) -> dict | None:
        """The mission with its progress, or None if no mission was saved.

        A progress of another mission, or none, resumes the mission at its start. A file
        of the earlier single-record format (the document in the progress) is read as is.
        """
        progress = _read(self.path)
        if progress is not None and "document" in progress:
            return progress
        mission = _read(self.mission_path)
        if mission is None:
            return None
        document, mid = mission["document"], mission["mission_id"]
        if not isinstance(document, str) or mission_id(document.encode("utf-8")) != mid:
            raise ValueError(f"{self.mission_path}: the document does not match its id")
        if progress is None or progress.get("mission_id") != mid:
            progress = {"mission_id": mid, "leg": 0, "waypoint": 0, "completed": False}
        return {**progress, "document": document}

    def save_mission(self, mid: str, document: bytes) -> None:
        """Write the accepted mission; the old file stays whole until the new one is."""
        _replace(self.mission_path,
                 json.dumps({"mission_id": mid, "document": document.decode("utf-8")}), True)

    def save_progress(self, record: dict) -> None:
        """Write the progress record; the old file stays whole until the new one is."""
        _replace(self.path, json.dumps(record), False)

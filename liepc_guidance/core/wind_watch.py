"""In-flight wind check of the loaded mission's loiters (issue 13, item 6), ROS-free.

A mission is checked against the wind when it arrives: against the forecast
``mission_wind`` at the parse, against the wind estimated from odometry so far by
:func:`arrival_refusal` (a refused mission leaves the running one flying). The wind can
rise after that: a circle accepted in calm air may no longer be flyable downwind
(:class:`~liepc_guidance.core.mission.TurnLimit`). Refusing a mission that is already flying
would leave the vehicle with nothing to fly, so :class:`WindWatch` only *warns*: the
supervisor logs it, and ``mission/status`` carries the warning (level WARN) until the wind
has dropped back with a margin. The guidance flies the pattern as close as its bank limit
allows meanwhile (PX4's NPFG does the same in its "wind excess" regime, and says so).

The estimate (``Guidance.params.wind``, low-passed over ``wind_filter_time``) still moves with
gusts, so a change of the warning must hold for :attr:`WindWatchSettings.confirm_time` of
plant time, and the warning clears only once the leg is flyable in a wind
``1 / clear_share`` times the estimate (hysteresis).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace

from liepc_guidance.core.mission import Mission, MissionError, TurnLimit, check_wind


@dataclass(frozen=True)
class WindWatchSettings:
    """How the in-flight wind check runs.

    Attributes:
        check_period: plant time between two checks, s (each check loops over the legs
            left: nothing per control step but a time comparison).
        confirm_time: a warning is raised (or cleared) once the check has said so for this
            long, s (gusts in the estimate do not toggle it).
        clear_share: the warning clears once the legs left are flyable in a wind of the
            estimate divided by this (0 < share <= 1; 1 = no hysteresis).
    """

    check_period: float = 1.0
    confirm_time: float = 3.0
    clear_share: float = 0.9

    def __post_init__(self) -> None:
        if not self.check_period > 0.0:
            raise ValueError(f"check_period must be > 0 s, got {self.check_period}")
        if not self.confirm_time >= 0.0:
            raise ValueError(f"confirm_time must be >= 0 s, got {self.confirm_time}")
        if not 0.0 < self.clear_share <= 1.0:
            raise ValueError(f"clear_share must be in (0, 1], got {self.clear_share}")


class WindAlert(enum.Enum):
    """A change of the wind warning."""

    RAISED = "raised"
    """A loiter left in the mission cannot be held in the estimated wind."""
    CLEARED = "cleared"
    """Every loiter left is flyable again (with the hysteresis margin)."""


@dataclass(frozen=True)
class WindChange:
    """What :meth:`WindWatch.update` reports: the change and the text for people."""

    alert: WindAlert
    text: str


class WindWatch:
    """Warns while the estimated wind makes a loiter left in the mission unflyable."""

    def __init__(self, settings: WindWatchSettings | None = None) -> None:
        """A watch with no warning raised."""
        self.settings = settings or WindWatchSettings()
        self.warning = ""           # the raised warning's text ('' = none)
        self._next_check = -math.inf
        self._since: float | None = None   # when the check first disagreed with the state

    def reset(self) -> None:
        """A new mission: no warning, check at the next update."""
        self.warning, self._next_check, self._since = "", -math.inf, None

    def due(self, t: float) -> bool:
        """True once per check period of plant time ``t`` (s): then call :meth:`update`."""
        if t < self._next_check:
            return False
        self._next_check = t + self.settings.check_period
        return True

    def update(self, t: float, mission: Mission, leg: int,
               turn: TurnLimit) -> WindChange | None:
        """The warning's change after a check at plant time ``t`` (s), or None.

        ``leg``: the active leg's index (the legs before it are flown); ``turn``: the
        airframe's R_min and airspeed with the estimated wind speed (m/s). Call it when
        :meth:`due`.
        """
        if self.warning:
            margin = replace(turn, wind_speed=turn.wind_speed / self.settings.clear_share)
            problem = _problem(mission, leg, margin)
            disagrees = not problem
        else:
            problem = _problem(mission, leg, turn)
            disagrees = bool(problem)
        if not disagrees:
            self._since = None
            return None
        if self._since is None:
            self._since = t
        if t - self._since < self.settings.confirm_time:
            return None
        self._since = None
        if self.warning:
            self.warning = ""
            return WindChange(WindAlert.CLEARED,
                              f"wind {turn.wind_speed:.1f} m/s: the loiters left are flyable again")
        self.warning = (f"{problem} (the wind estimated from odometry): flown as close as "
                        "the bank limit allows")
        return WindChange(WindAlert.RAISED, self.warning)


def _problem(mission: Mission, leg: int, turn: TurnLimit) -> str:
    """Why a loiter from leg ``leg`` on cannot be held (``turn``), or ''."""
    try:
        check_wind(mission, turn, first=leg)
    except MissionError as exc:
        return str(exc)
    return ""


def arrival_refusal(mission: Mission, turn: TurnLimit) -> str:
    """Why the wind estimated in flight makes a loiter of an arriving ``mission`` unflyable.

    '' = none. The parse checked the radii against the forecast (``mission_wind``); a
    stronger wind measured since (``turn.wind_speed``) would leave a circle the bank limit
    cannot hold downwind, so the arriving mission is refused (the running one flies on).
    """
    problem = _problem(mission, 0, turn)
    return f"{problem} (the wind estimated from odometry)" if problem else ""

"""The benchmark's goals: data in ``config/bench/goals.yaml``, loaded and judged here.

:func:`load_goals` reads the file into typed :class:`GoalBook` (clear :class:`GoalFileError`
naming the file and the entry on any mistake); :func:`evaluate` judges a report's quality,
bounds and compute sections against it. The file's header comment documents the format.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from liepc_guidance.share import config_dir

SENSES = ("<=", ">=")
"""Allowed ``sense`` of a goal: the value must stay at or below / at or above the target."""

BOUND_RATIO = "bound_ratio"
"""Name of the flight's ratio to its scenario's physical bound in value paths."""


def default_goals_file() -> Path:
    """The package's ``config/bench/goals.yaml``."""
    return config_dir() / "bench" / "goals.yaml"


class GoalFileError(ValueError):
    """The goals file is missing, not YAML or not of the documented form."""


@dataclass(frozen=True)
class OtherFlight:
    """A target taken from the same scenario flown by another controller."""

    controller: str
    value: str


@dataclass(frozen=True)
class Check:
    """One goal: which quantity, against what target, in which sense, in which unit."""

    goal: str
    value: str
    target: float | str | OtherFlight
    sense: str
    unit: str
    optional: bool = False
    controller: str | None = None  # compute checks only: the name shown in the report


@dataclass(frozen=True)
class Group:
    """Checks judged on each of ``scenarios`` (where the flight exists).

    ``plant``: the plant whose quality table is judged (``kinematic``, ``jsbsim:c172x``,
    ...); ``controllers``: the controllers judged here (None = the book's).
    """

    scenarios: tuple[str, ...]
    checks: tuple[Check, ...]
    requires_loiter: bool = False
    plant: str = "kinematic"
    controllers: tuple[str, ...] | None = None


@dataclass(frozen=True)
class GoalBook:
    """The whole goals file."""

    controllers: tuple[str, ...]
    groups: tuple[Group, ...]
    compute: tuple[Check, ...]


@dataclass
class Goal:
    """One target of the issue and where we stand."""

    goal: str
    controller: str
    value: float | None
    target: float
    sense: str  # "<=" or ">="
    unit: str

    def to_dict(self) -> dict:
        """JSON-ready dict with met and margin (positive = better than the target)."""
        met = None if self.value is None else (
            self.value <= self.target if self.sense == "<=" else self.value >= self.target)
        margin = None if self.value is None else (
            self.target - self.value if self.sense == "<=" else self.value - self.target)
        return {"goal": self.goal, "controller": self.controller, "value": self.value,
                "target": self.target, "sense": self.sense, "unit": self.unit, "met": met,
                "margin": margin}


# -- loading ------------------------------------------------------------------------------
def _require(entry: dict, key: str, kind: type | tuple[type, ...], where: str) -> object:
    if key not in entry:
        raise GoalFileError(f"{where}: missing {key!r}")
    value = entry[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise GoalFileError(f"{where}: {key!r} must be {getattr(kind, '__name__', kind)}, "
                            f"got {value!r}")
    return value


def _target(raw: object, where: str) -> float | str | OtherFlight:
    if isinstance(raw, bool):
        raise GoalFileError(f"{where}: 'target' must be a number, a path or "
                            f"{{controller, value}}, got {raw!r}")
    if isinstance(raw, (int, float)):
        if not math.isfinite(raw):
            raise GoalFileError(f"{where}: 'target' must be finite, got {raw!r}")
        return float(raw)
    if isinstance(raw, str):
        return raw
    if isinstance(raw, dict) and set(raw) == {"controller", "value"}:
        return OtherFlight(str(raw["controller"]), str(raw["value"]))
    raise GoalFileError(f"{where}: 'target' must be a number, a path or "
                        f"{{controller, value}}, got {raw!r}")


def _check(raw: object, where: str, compute: bool) -> Check:
    if not isinstance(raw, dict):
        raise GoalFileError(f"{where}: a check must be a mapping, got {raw!r}")
    known = {"goal", "value", "target", "sense", "unit", "optional"} | (
        {"controller"} if compute else set())
    unknown = sorted(set(raw) - known)
    if unknown:
        raise GoalFileError(f"{where}: unknown key(s) {unknown}; known: {sorted(known)}")
    sense = _require(raw, "sense", str, where)
    if sense not in SENSES:
        raise GoalFileError(f"{where}: 'sense' must be one of {SENSES}, got {sense!r}")
    target = _target(raw.get("target"), where)
    if compute and not isinstance(target, float):
        raise GoalFileError(f"{where}: 'target' must be a number for a compute check, "
                            f"got {target!r}")
    return Check(goal=str(_require(raw, "goal", str, where)),
                 value=str(_require(raw, "value", str, where)),
                 target=target, sense=sense,
                 unit=str(_require(raw, "unit", str, where)),
                 optional=bool(raw.get("optional", False)),
                 controller=(str(_require(raw, "controller", str, where)) if compute
                             else None))


def _group(raw: object, where: str) -> Group:
    if not isinstance(raw, dict):
        raise GoalFileError(f"{where}: a group must be a mapping, got {raw!r}")
    unknown = sorted(set(raw) - {"scenarios", "checks", "requires", "plant", "controllers"})
    if unknown:
        raise GoalFileError(f"{where}: unknown key(s) {unknown}")
    plant = raw.get("plant", "kinematic")
    if not isinstance(plant, str) or not plant:
        raise GoalFileError(f"{where}: 'plant' must be a plant name, got {plant!r}")
    keys = raw.get("controllers")
    if keys is not None and not (isinstance(keys, list) and all(isinstance(k, str)
                                                                for k in keys)):
        raise GoalFileError(f"{where}: 'controllers' must be a list of names, got {keys!r}")
    requires = raw.get("requires")
    if requires not in (None, "loiter"):
        raise GoalFileError(f"{where}: 'requires' can only be 'loiter', got {requires!r}")
    names = _require(raw, "scenarios", list, where)
    checks = _require(raw, "checks", list, where)
    return Group(tuple(str(n) for n in names),
                 tuple(_check(c, f"{where} check {i + 1}", False) for i, c in enumerate(checks)),
                 requires_loiter=requires == "loiter", plant=plant,
                 controllers=None if keys is None else tuple(keys))


def parse_goals(doc: object, source: str = "<goals>") -> GoalBook:
    """A goals document (parsed YAML) as a :class:`GoalBook`; GoalFileError if malformed."""
    if not isinstance(doc, dict) or set(doc) - {"flights", "compute"}:
        raise GoalFileError(f"{source}: expected a mapping with 'flights' and 'compute'")
    flights = doc.get("flights", {"controllers": [], "groups": []})
    if not isinstance(flights, dict):
        raise GoalFileError(f"{source}: 'flights' must be a mapping")
    controllers = _require(flights, "controllers", list, f"{source}: flights")
    groups = _require(flights, "groups", list, f"{source}: flights")
    compute = doc.get("compute") or []
    if not isinstance(compute, list):
        raise GoalFileError(f"{source}: 'compute' must be a list")
    return GoalBook(
        controllers=tuple(str(c) for c in controllers),
        groups=tuple(_group(g, f"{source}: flights group {i + 1}") for i, g in enumerate(groups)),
        compute=tuple(_check(c, f"{source}: compute check {i + 1}", True)
                      for i, c in enumerate(compute)))


def load_goals(path: Path | str | None = None) -> GoalBook:
    """Read and check a goals file (default: :func:`default_goals_file`)."""
    path = Path(path) if path is not None else default_goals_file()
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise GoalFileError(f"cannot read goals file {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise GoalFileError(f"goals file {path} is not YAML: {exc}") from None
    return parse_goals(doc, str(path))


# -- judging ------------------------------------------------------------------------------
def _path(data: object, path: str) -> object:
    """``data[a][b]...`` for the dotted ``path`` "a.b...", None where anything is missing."""
    for key in path.split("."):
        if not isinstance(data, dict) or key not in data:
            return None
        data = data[key]
    return data


def _number(value: object) -> float | None:
    return None if value is None or isinstance(value, bool) else float(value)


def _view(table: dict, bound: dict, scenario: str, key: str) -> dict:
    """The flight's quality entry plus its bound ratio (the names value paths use)."""
    ratio = bound.get(scenario, {}).get("ratios", {}).get(key)
    return {**table[scenario][key], BOUND_RATIO: ratio}


def _flight_goal(check: Check, table: dict, bound: dict, scenario: str,
                 key: str, plant: str = "kinematic") -> Goal | None:
    view = _view(table, bound, scenario, key)
    value = _number(_path(view, check.value))
    if isinstance(check.target, OtherFlight):
        other = table[scenario].get(check.target.controller)
        target = None if other is None else _number(_path(other, check.target.value))
    elif isinstance(check.target, str):
        target = _number(_path(view, check.target))
    else:
        target = check.target
    if check.optional and (value is None or target is None):
        return None
    if target is None:
        raise ValueError(f"goal {scenario}: {check.goal}: target {check.target!r} "
                         "is not in the report")
    where = scenario if plant == "kinematic" else f"{plant} {scenario}"
    return Goal(f"{where}: {check.goal.format(target=target)}", key, value, target,
                check.sense, check.unit)


def _group_goals(group: Group, keys: tuple[str, ...], table: dict, bound: dict) -> list[Goal]:
    out: list[Goal] = []
    for key in keys:
        for scenario in group.scenarios:
            flight = table.get(scenario, {}).get(key)
            if flight is None or (group.requires_loiter and flight.get("loiter") is None):
                continue
            goals = (_flight_goal(c, table, bound, scenario, key, group.plant)
                     for c in group.checks)
            out += [g for g in goals if g is not None]
    return out


def _flight_goals(book: GoalBook, tables: dict, bounds: dict) -> list[Goal]:
    """Goals of every group, controller by controller (the book's order), on its plant."""
    out: list[Goal] = []
    for key in book.controllers:
        for group in book.groups:
            keys = group.controllers if group.controllers is not None else book.controllers
            if key in keys:
                out += _group_goals(group, (key,), tables.get(group.plant, {}),
                                    bounds.get(group.plant, {}))
    # controllers judged only by groups of their own (not in the book's list)
    for group in book.groups:
        extra = tuple(k for k in group.controllers or () if k not in book.controllers)
        out += _group_goals(group, extra, tables.get(group.plant, {}),
                            bounds.get(group.plant, {}))
    return out


def _compute_goals(book: GoalBook, compute: dict) -> list[Goal]:
    out = []
    for check in book.compute:
        value = _number(_path(compute, check.value))
        if check.optional and value is None:
            continue
        out.append(Goal(check.goal, check.controller or "", value, float(check.target),
                        check.sense, check.unit))
    return out


def evaluate(book: GoalBook, table: dict, bound: dict, compute: dict | None,
             plant_tables: dict | None = None, plant_bounds: dict | None = None) -> list[dict]:
    """The goals judged on a report's quality table, bounds and compute section (if any).

    ``table`` / ``bound`` are the kinematic plant's; ``plant_tables`` / ``plant_bounds``
    (``{plant: table}``) the other plants' for groups with a ``plant`` (a group whose plant
    was not flown gives no goals).
    """
    tables = {**(plant_tables or {}), "kinematic": table}
    bounds = {**(plant_bounds or {}), "kinematic": bound}
    goals = _flight_goals(book, tables, bounds)
    if compute:
        goals += _compute_goals(book, compute)
    return [g.to_dict() for g in goals]

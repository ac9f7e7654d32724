"""``liepc-bench --compare A B``: what changed in the flights between two saved reports.

A change that should not move any flight (a refactor, a faster step, a new module) is
checked by flying the same scenarios before and after and comparing the two ``--json``
reports. Only the flight results count: the ``quality`` and ``bounds`` sections (the
kinematic plant) and ``plants`` / ``plant_bounds`` (every plant flown). Wall-clock times
(``wall_s``), the meta data, compute timings and the ROS section are ignored, since they
differ between any two runs. Numbers are equal within a relative and absolute tolerance
(default 0: bit-identical), so a change that only reorders floating-point operations
can be told apart from one that changes a flight.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

SECTIONS = ("quality", "bounds", "plants", "plant_bounds")
"""The report sections that hold flight results."""

IGNORED_KEYS = frozenset({"wall_s"})
"""Keys whose values are timings of the run, not results of the flight."""


@dataclass(frozen=True)
class Difference:
    """One value that differs: its path in the report and the two values."""

    path: str
    before: Any
    after: Any

    def __str__(self) -> str:
        return f"{self.path}: {self.before!r} -> {self.after!r}"


def _numbers_equal(a: float, b: float, rel: float, abs_tol: float) -> bool:
    if math.isnan(a) and math.isnan(b):
        return True
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_tol)


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _walk(a: Any, b: Any, path: str, rel: float, abs_tol: float,
          out: list[Difference]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            if key not in IGNORED_KEYS:
                _walk(a.get(key), b.get(key), f"{path}/{key}", rel, abs_tol, out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _walk(x, y, f"{path}[{i}]", rel, abs_tol, out)
    elif _is_number(a) and _is_number(b):
        if not _numbers_equal(float(a), float(b), rel, abs_tol):
            out.append(Difference(path, a, b))
    elif a != b:
        out.append(Difference(path, a, b))


def compare_reports(before: dict, after: dict, rel: float = 0.0,
                    abs_tol: float = 0.0) -> list[Difference]:
    """Every flight result that differs between two benchmark reports (empty: the same)."""
    out: list[Difference] = []
    for section in SECTIONS:
        _walk(before.get(section), after.get(section), section, rel, abs_tol, out)
    return out


def compare_files(before: str, after: str, rel: float = 0.0, abs_tol: float = 0.0) -> int:
    """Print the differences of two saved reports; exit status 0 = same, 1 = differ.

    ValueError naming the file when one is not a benchmark report.
    """
    reports = []
    for path in (before, after):
        try:
            with open(path, encoding="utf-8") as f:
                report = json.load(f)
        except (OSError, ValueError) as exc:
            raise ValueError(f"--compare {path}: {exc}") from None
        if not isinstance(report, dict) or "quality" not in report:
            raise ValueError(f"--compare {path}: not a liepc-bench --json benchmark report")
        reports.append(report)
    diffs = compare_reports(*reports, rel=rel, abs_tol=abs_tol)
    for d in diffs:
        print(d)
    print(f"{len(diffs)} flight results differ" if diffs else "flight results identical")
    return 1 if diffs else 0

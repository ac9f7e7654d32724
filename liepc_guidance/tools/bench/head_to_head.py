"""Head to head: where LiePC (our defaults) beats a peer and where it loses, counted.

For every scenario of a quality table and every metric below, ``liepc_best`` is compared
with each peer (NPFG, L1) flown on the same plant. A difference within the metric's tie
band counts as neither (a 0.01 m cross-track difference is not a win). A flight that
failed (never captured, waypoints missed) loses to one that did not; finish times are
compared only between flights that reached every waypoint ("reached" includes a fly-by
switch, so a controller that switches far out finishes sooner: short_legs_300's NPFG
"reaches" its waypoints 300-336 m away in 8 s where LiePC flies each within 50 m in
159 s; the closest approaches are in the JSON report), and one that leaves a climb
waypoint far below its altitude finishes sooner than the climb takes: the altitude error
at reach is compared too, and every finish loss to a peer that left a waypoint farther
off its altitude is named under the table (:func:`finish_notes`). The counts and the
largest losses are printed in the report, so the "where we win and where we lose" text of
docs/BENCHMARKS.md is a number anyone can regenerate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

OURS = "liepc_best"
PEERS = ("npfg", "l1")


@dataclass(frozen=True)
class Metric:
    """One compared quantity: smaller is better; differences within ``tie`` are a tie."""

    name: str
    unit: str
    tie: float
    get: Callable[[dict], float | None]
    missing_is_failure: bool = False
    """No value on a flown row with a ``section`` means never reached (a capture that never
    came)."""
    section: str = "loiter"
    """The quality entry's section the metric belongs to (``loiter``, ``line``)."""


def _loiter(key: str) -> Callable[[dict], float | None]:
    return lambda row: (row.get("loiter") or {}).get(key)


def _line(key: str) -> Callable[[dict], float | None]:
    return lambda row: (row.get("line") or {}).get(key)


def _smooth(key: str) -> Callable[[dict], float | None]:
    return lambda row: (row.get("smoothness") or {}).get(key)


def _missed(row: dict) -> float | None:
    total = row.get("waypoints_total")
    return None if not total else float(total - row.get("waypoints_reached", 0))


def _finish(row: dict) -> float | None:
    """Finish time, only of a flight that reached every waypoint (skipping one is faster)."""
    return row.get("finish_s") if row.get("waypoints_total") and not _missed(row) else None


METRICS = (
    Metric("loiter capture", "s", 1.0, _loiter("capture_s"), missing_is_failure=True),
    Metric("loiter XT RMS 2nd half", "m", 0.05, _loiter("xt_rms_second_half_m")),
    Metric("line capture", "s", 1.0, _line("capture_s"), missing_is_failure=True,
           section="line"),
    Metric("line XT RMS after capture", "m", 0.1, _line("xt_rms_m"), section="line"),
    Metric("route overshoot max", "m", 2.0, lambda row: row.get("overshoot_max_m")),
    Metric("waypoints missed", "", 0.5, _missed),
    Metric("finish", "s", 1.0, _finish),
    Metric("altitude error at reach", "m", 5.0,
           lambda row: row.get("reach_altitude_error_max_m")),
    Metric("reversals > 20 deg", "", 0.5, _smooth("bank_reversals")),
    Metric("bank-rate RMS", "deg/s", 5.0, _smooth("bank_rate_rms_deg_s")),
    Metric("violations", "", 0.5, lambda row: row.get("violations")),
    Metric("true bank beyond bound", "s", 0.5, lambda row: row.get("true_bank_over_s")),
)
"""The compared metrics and their tie bands."""

FAILED = float("inf")
"""The value of a metric a flight never reached (a loiter never captured)."""


@dataclass(frozen=True)
class Outcome:
    """One (scenario, metric) comparison of ours against a peer."""

    scenario: str
    metric: Metric
    ours: float
    peer: float

    @property
    def margin(self) -> float:
        """How much worse ours is than the peer (negative: better), in the metric's unit."""
        if self.ours == self.peer:
            return 0.0
        if FAILED in (self.ours, self.peer):
            return FAILED if self.ours == FAILED else -FAILED
        return self.ours - self.peer


def _value(metric: Metric, row: dict) -> float | None:
    """The metric of a flown row; a loiter or a line never captured counts as failed."""
    value = metric.get(row)
    if value is None:
        return (FAILED if metric.missing_is_failure and row.get(metric.section) is not None
                else None)
    return float(value)


def outcomes(table: dict, peer: str, ours: str = OURS) -> list[Outcome]:
    """Every (scenario, metric) where both ours and ``peer`` have a value."""
    out = []
    for scenario, rows in table.items():
        a, b = rows.get(ours), rows.get(peer)
        if not a or not b:
            continue
        for metric in METRICS:
            va, vb = _value(metric, a), _value(metric, b)
            if va is not None and vb is not None:
                out.append(Outcome(scenario, metric, va, vb))
    return out


def tally(table: dict, peer: str, ours: str = OURS) -> tuple[list[Outcome], list[Outcome]]:
    """(wins, losses) of ours against ``peer``, ties left out; losses worst first."""
    results = outcomes(table, peer, ours)
    wins = [o for o in results if o.margin < -o.metric.tie]
    losses = [o for o in results if o.margin > o.metric.tie]
    losses.sort(key=lambda o: (o.metric.name, -o.margin))
    return wins, losses


def finish_notes(table: dict, losses: list[Outcome], peer: str,
                 ours: str = OURS) -> list[str]:
    """Finish losses where ``peer`` left a waypoint farther off its altitude than ours."""
    tie = next(m.tie for m in METRICS if m.name == "altitude error at reach")
    notes = []
    for o in losses:
        if o.metric.name != "finish":
            continue
        mine = table[o.scenario][ours].get("reach_altitude_error_max_m")
        theirs = table[o.scenario][peer].get("reach_altitude_error_max_m")
        if mine is not None and theirs is not None and theirs > mine + tie:
            notes.append(f"{o.scenario}: {peer} left a waypoint {theirs:.0f} m off its "
                         f"altitude ({OURS}: {mine:.0f} m)")
    return notes


def _fmt(value: float) -> str:
    return "fail" if value == FAILED else f"{value:.4g}"


def markdown_lines(table: dict, plant: str, peers: tuple[str, ...] = PEERS) -> list[str]:
    """The head-to-head section of one plant's quality table."""
    lines = [f"## Head to head, plant `{plant}`: `{OURS}` against each peer\n",
             "Pairs (scenario, metric) where ours is better / worse beyond the tie band "
             "(" + ", ".join(f"{m.name} {m.tie:g} {m.unit}".rstrip() for m in METRICS)
             + "); every loss is listed.\n"]
    for peer in peers:
        wins, losses = tally(table, peer)
        if not wins and not losses:
            continue
        lines.append(f"**{OURS} against {peer}: better on {len(wins)}, worse on "
                     f"{len(losses)}.**\n")
        if losses:
            lines += ["| scenario | metric | ours | peer |", "|---|---|---:|---:|"]
            lines += [f"| {o.scenario} | {o.metric.name} {o.metric.unit} | {_fmt(o.ours)} | "
                      f"{_fmt(o.peer)} |".replace("  |", " |") for o in losses]
            lines.append("")
            notes = finish_notes(table, losses, peer)
            if notes:
                lines += ["Finish losses to a flight that did not reach the altitude: "
                          + "; ".join(notes) + ".", ""]
    return lines

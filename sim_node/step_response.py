"""Step responses of the JSBSim plant's inner loop (bank, flight-path angle, turn rate).

    python -m sim_node.step_response --output DIR [--aircraft c172x f16]
    liepc-step-response --output DIR [--gain ki_phi=0.8 ...] [--hold-bank 62.5]

flies, for each airframe, from trimmed level flight at its cruise speed (50 Hz commands,
as the guidance gives them):

* a bank step of ``bank_step_deg`` (default 2/3 of the airframe's bank limit) at t = 1 s:
  t63 / t90 (from the step), overshoot and largest error after 6 s of the bank, and the
  t63 of the turn rate
  (course rate), which is the bank-command-to-turn-rate lag the guidance sees;
* a flight-path-angle step of ``gamma_step_deg`` (default 4.75 deg) at t = 1 s, commanded
  as the fastest gamma-rate ramp the airframe allows: t90 and overshoot of gamma;
* with ``--hold-bank DEG``: that bank held left and right, rolled in at the airframe's
  bank-rate limit (as the guidance commands it), and the mean bank error over the second
  before 10 / 20 / 40 s (the roll integrator's trim, docs/PLANT.md).

``--gain NAME=VALUE`` replaces an inner-loop gain of the airframe files (a retune's trial).
Writes ``DIR/step_<airframe>.png`` and ``DIR/step_responses.json`` and prints a markdown
table (the one in docs/PLANT.md). Exit 2 on a bad airframe, 1 if a plant cannot be built.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from liepc_guidance.core.airframe import Airframe, AirframeError
from liepc_guidance.share import airframe as load_airframe
from liepc_guidance.share import airframes_dir
from sim_node.jsbsim_plant import JSBSimParams, PlantError

RATE = 50.0
"""Command rate, Hz (the guidance's)."""
T_STEP = 1.0
"""Time of the step, s."""
SETTLED_AFTER = 6.0
"""The bank step's settled error is its largest after this time from the step, s."""


@dataclass
class StepResult:
    """One step response; times from the step, s; angles in deg."""

    step: float
    t63: float
    t90: float
    overshoot: float
    t: list[float]
    command: list[float]
    response: list[float]


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time y reaches ``level`` (same sign as the step), NaN if never."""
    hit = np.nonzero(y >= level)[0]
    return float(t[hit[0]]) if hit.size else math.nan


def _result(t: np.ndarray, cmd: np.ndarray, y: np.ndarray, step: float) -> StepResult:
    after = t >= 0
    ta, ya = t[after], y[after]
    return StepResult(step=step, t63=_crossing(ta, ya, 0.632 * step),
                      t90=_crossing(ta, ya, 0.9 * step), overshoot=float(max(ya.max() - step, 0)),
                      t=t.tolist(), command=cmd.tolist(), response=y.tolist())


def bank_step(frame: Airframe, step_deg: float, duration: float = 8.0
              ) -> tuple[StepResult, StepResult]:
    """(bank response, turn-rate response normalized to the step in deg) of a bank step."""
    plant = JSBSimParams(airframe=frame).build(np.zeros(5))
    n = int(round((T_STEP + duration) * RATE))
    t, cmd, bank, course = [], [], [], []
    for k in range(n):
        c = math.radians(step_deg) if k / RATE >= T_STEP else 0.0
        plant.step(1.0 / RATE, c, 0.0)
        t.append(plant.t - T_STEP)
        cmd.append(step_deg if k / RATE >= T_STEP else 0.0)
        bank.append(math.degrees(plant.bank))
        course.append(plant.state[3])
    t_arr = np.array(t)
    rate = np.gradient(np.unwrap(np.array(course)), t_arr)
    steady = rate[t_arr >= duration - 2.0].mean()
    turn = rate / steady * step_deg  # normalized: reaches step_deg when the turn is steady
    return (_result(t_arr, np.array(cmd), np.array(bank), step_deg),
            _result(t_arr, np.array(cmd), turn, step_deg))


def gamma_step(frame: Airframe, step_deg: float, duration: float = 8.0) -> StepResult:
    """Flight-path angle response to a gamma step commanded at the gamma-rate bound."""
    plant = JSBSimParams(airframe=frame).build(np.zeros(5))
    n = int(round((T_STEP + duration) * RATE))
    ramp = math.radians(step_deg) / frame.gamma_rate_max  # s at the rate bound
    t, cmd, gamma = [], [], []
    for k in range(n):
        tk = k / RATE - T_STEP
        # the rate that moves the commanded gamma by its share of the ramp in this period
        share = min(max((tk + 1.0 / RATE) / ramp, 0.0), 1.0) - min(max(tk / ramp, 0.0), 1.0)
        plant.step(1.0 / RATE, 0.0, share * math.radians(step_deg) * RATE)
        t.append(plant.t - T_STEP)
        cmd.append(step_deg * min(max((tk + 1.0 / RATE) / ramp, 0.0), 1.0))
        gamma.append(math.degrees(plant.state[4]))
    return _result(np.array(t), np.array(cmd), np.array(gamma), step_deg)


def responses(frame: Airframe, bank_step_deg: float | None = None,
              gamma_step_deg: float = 4.75) -> dict[str, StepResult]:
    """Bank, turn-rate and gamma step responses of one airframe."""
    bank_deg = bank_step_deg or round(math.degrees(frame.bank_max) * 2 / 3)
    bank, turn = bank_step(frame, bank_deg)
    return {"bank": bank, "turn_rate": turn, "gamma": gamma_step(frame, gamma_step_deg)}


HOLD_TIMES = (10.0, 20.0, 40.0)
"""Times at which :func:`bank_hold` reports the bank error, s."""


def bank_hold(frame: Airframe, bank_deg: float, at: tuple[float, ...] = HOLD_TIMES,
              plant_params: JSBSimParams | None = None) -> list[float]:
    """Mean |flown - commanded| bank over the second before each time in ``at``, deg.

    The bank (paper sign: positive = left; clamped to the airframe's ``bank_max`` as the
    plant clamps it) is rolled in from trimmed level flight at the airframe's
    ``bank_rate_max`` (at once if it has none) and then held.
    """
    plant = (plant_params or JSBSimParams(airframe=frame)).build(np.zeros(5))
    target = math.copysign(min(math.radians(abs(bank_deg)), frame.bank_max), bank_deg)
    step = frame.bank_rate_max / RATE if frame.bank_rate_max > 0 else abs(target)
    command, errors = 0.0, []
    for _ in range(int(round(max(at) * RATE))):
        command = math.copysign(min(abs(command) + step, abs(target)), target)
        plant.step(1.0 / RATE, command, 0.0)
        errors.append(abs(plant.bank - target))
    n = int(RATE)
    return [math.degrees(float(np.mean(errors[int(round(t * RATE)) - n:int(round(t * RATE))])))
            for t in at]


def hold_table(frames: dict[str, Airframe], bank_deg: float) -> str:
    """Markdown table of :func:`bank_hold` right and left for each airframe."""
    times = " / ".join(f"{t:g}" for t in HOLD_TIMES)
    lines = [f"| airframe | bank held | error right, at {times} s | error left |",
             "|---|---|---|---|"]
    for name, frame in frames.items():
        right, left = (bank_hold(frame, sign * bank_deg) for sign in (-1.0, 1.0))
        held = min(bank_deg, math.degrees(frame.bank_max))
        lines.append(f"| {name} | {held:g} deg | "
                     f"{' / '.join(f'{e:.3f}' for e in right)} deg | "
                     f"{' / '.join(f'{e:.3f}' for e in left)} deg |")
    return "\n".join(lines) + "\n"


def plot(name: str, res: dict[str, StepResult], path: Path) -> None:
    """Two panels: bank (and normalized turn rate) step, gamma step."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    b, tr, g = res["bank"], res["turn_rate"], res["gamma"]
    ax1.plot(b.t, b.command, "k--", label="bank command")
    ax1.plot(b.t, b.response, label=f"bank (t63 {b.t63:.2f} s, t90 {b.t90:.2f} s)")
    ax1.plot(tr.t, tr.response, label=f"turn rate, normalized (t63 {tr.t63:.2f} s)")
    ax1.set(xlabel="time from step, s", ylabel="deg", title=f"{name}: bank step")
    ax2.plot(g.t, g.command, "k--", label="gamma command")
    ax2.plot(g.t, g.response, label=f"gamma (t90 {g.t90:.2f} s, overshoot {g.overshoot:.2f})")
    ax2.set(xlabel="time from step, s", ylabel="deg", title=f"{name}: flight-path-angle step")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def settled_error(res: StepResult) -> float:
    """Largest |response - step| after :data:`SETTLED_AFTER` s, deg."""
    t, y = np.array(res.t), np.array(res.response)
    return float(np.max(np.abs(y[t > SETTLED_AFTER] - res.step)))


def with_gains(frame: Airframe, gains: dict[str, float]) -> Airframe:
    """``frame`` with these inner-loop gains replaced (checked when a plant is built)."""
    if not gains:
        return frame
    raw = dict(frame.jsbsim)
    raw["gains"] = {**raw.get("gains", {}), **gains}
    return replace(frame, jsbsim=raw)


def _gain(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` of ``--gain`` as (name, value); the plant checks name and value."""
    name, sep, value = text.partition("=")
    try:
        if sep and name.strip():
            return name.strip(), float(value)
    except ValueError:
        pass
    raise argparse.ArgumentTypeError(f"{text!r}: needs NAME=NUMBER")


def table(all_res: dict[str, dict[str, StepResult]]) -> str:
    """Markdown table of the figures."""
    lines = ["| airframe | bank step | bank t63 / t90 | bank overshoot | bank error after "
             f"{SETTLED_AFTER:g} s | turn-rate t63 (flown lag) | gamma step | gamma t63 / t90 "
             "| gamma overshoot |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, r in all_res.items():
        b, tr, g = r["bank"], r["turn_rate"], r["gamma"]
        lines.append(f"| {name} | {b.step:g} deg | {b.t63:.2f} / {b.t90:.2f} s | "
                     f"{b.overshoot:.2f} deg | {settled_error(b):.2f} deg | {tr.t63:.2f} s | "
                     f"{g.step:g} deg | "
                     f"{g.t63:.2f} / {g.t90:.2f} s | {g.overshoot:.2f} deg |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``liepc-step-response``."""
    p = argparse.ArgumentParser(prog="liepc-step-response", description=__doc__.split("\n")[0])
    p.add_argument("--aircraft", nargs="+", default=None,
                   help="airframe names or files (default: every shipped airframe)")
    p.add_argument("--output", required=True, type=Path, help="folder for the PNGs and JSON")
    p.add_argument("--gain", type=_gain, action="append", default=[], metavar="NAME=VALUE",
                   help="replace an inner-loop gain of the airframe files (repeatable)")
    p.add_argument("--hold-bank", type=float, default=None, metavar="DEG",
                   help="also hold this bank left and right and print its error table")
    args = p.parse_args(argv)
    names = args.aircraft or sorted(f.stem for f in airframes_dir().glob("*.yaml"))
    try:
        frames = {n: with_gains(load_airframe(n), dict(args.gain)) for n in names}
    except AirframeError as exc:
        print(f"liepc-step-response: error: {exc}", file=sys.stderr)
        return 2
    args.output.mkdir(parents=True, exist_ok=True)
    all_res = {}
    try:
        for frame in frames.values():
            all_res[frame.name] = res = responses(frame)
            plot(frame.name, res, args.output / f"step_{frame.name}.png")
        holds = "" if args.hold_bank is None else "\n" + hold_table(frames, args.hold_bank)
    except (PlantError, AirframeError) as exc:
        print(f"liepc-step-response: error: {exc}", file=sys.stderr)
        return 1
    summary = {n: {k: {f: v for f, v in asdict(s).items() if f not in ("t", "command",
                                                                        "response")}
                   for k, s in r.items()} for n, r in all_res.items()}
    (args.output / "step_responses.json").write_text(json.dumps(summary, indent=2))
    sys.stdout.write(table(all_res) + holds)
    return 0


if __name__ == "__main__":
    sys.exit(main())

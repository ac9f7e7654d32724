"""Physical bounds of the scenarios and each controller's ratio to them.

The bounds are :mod:`liepc_guidance.core.bounds`; a ratio >= 1 is expected, and a finish
time below its bound is an error.
"""

from __future__ import annotations

from liepc_guidance.core import bounds
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.scenarios import Scenario


def scenario_bound(scenario: Scenario) -> dict:
    """The scenario's physical lower bound: loiter capture, or time to finish.

    The aircraft is the scenario's (its airframe's speed and bank limit, if it has one).
    """
    params = scenario.configure(scenarios.best_config(scenario.model), False).params
    mission = scenario.mission(params)
    x0 = scenarios.initial_array(scenario)
    note = "ignores the wind" if any(scenario.wind) else ""
    if scenario.kind == "loiter":
        leg = mission.legs[0]
        t = bounds.capture_time((x0[0], x0[1], x0[3]), leg.path(), params)
        return {"metric": "capture_s", "bound_s": t, "note": note}
    b = bounds.mission_time(mission, x0, params)
    return {"metric": "finish_s", "bound_s": b.time, "horizontal_s": b.horizontal,
            "vertical_s": b.vertical, "note": note}


def bound_ratios(selected: list[Scenario], table: dict) -> dict:
    """Bound of each scenario and each controller's ratio to it (>= 1 expected)."""
    out = {}
    for sc in selected:
        b = scenario_bound(sc)
        ratios = {}
        for key, m in table[sc.name].items():
            value = (m.get("loiter") or {}).get("capture_s") if b["metric"] == "capture_s" \
                else m.get("finish_s")
            ratios[key] = value / b["bound_s"] if value is not None and b["bound_s"] > 0 \
                else None
        b["ratios"] = ratios
        # The 20 m capture band can be entered before the tangential join, so only the
        # finish-time bounds are strict enough to call a ratio below 1 an error.
        b["below_bound"] = [k for k, r in ratios.items()
                            if r is not None and r < 1.0 and b["metric"] == "finish_s"]
        out[sc.name] = b
    return out


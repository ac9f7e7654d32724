"""Physical bounds of the scenarios and each controller's ratio to them.

The bounds are :mod:`liepc_guidance.core.bounds`; a ratio >= 1 is expected, and a finish
time below its bound is an error.
"""

from __future__ import annotations

import dataclasses

from liepc_guidance.core import bounds
from liepc_guidance.core.laws import make_law
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.scenarios import CONTROLLERS, Controller, Scenario


def scenario_bound(scenario: Scenario, rule: bounds.SwitchRule | None = None) -> dict:
    """The scenario's physical lower bound: loiter capture, or time to finish.

    The aircraft is the scenario's (its airframe's speed and bank limit, if it has one).
    ``rule`` is a law's own waypoint switching (the baselines leave waypoints farther away).
    """
    params = scenario.configure(scenarios.best_config(scenario.model), False).params
    mission = scenario.mission(params)
    x0 = scenarios.initial_array(scenario)
    note = "ignores the wind" if any(scenario.wind) else ""
    if scenario.kind == "loiter":
        leg = mission.legs[0]
        t = bounds.capture_time((x0[0], x0[1], x0[3]), leg.path(), params)
        return {"metric": "capture_s", "bound_s": t, "note": note}
    b = bounds.mission_time(mission, x0, params, rule=rule)
    return {"metric": "finish_s", "bound_s": b.time, "horizontal_s": b.horizontal,
            "vertical_s": b.vertical, "note": note}


def _switch_rule(controller: Controller, scenario: Scenario) -> bounds.SwitchRule | None:
    """The controller's switching if it differs from the mission's (None: the mission's)."""
    config = scenario.configure(controller.config(scenario.model), False)
    law = make_law(config)
    probe = SwitchParams()
    speed = config.params.speed
    if law.switch_params(probe, speed) == probe:
        return None
    return lambda sp: law.switch_params(sp, speed)


def bound_ratios(selected: list[Scenario], table: dict, aircraft: str | None = None) -> dict:
    """Bound of each scenario and each controller's ratio to it (>= 1 expected).

    A controller with its own switch rule (L1, NPFG) is compared with the bound for that
    rule (``controller_bounds_s``). ``aircraft``: the airframe file the flights were flown
    with (a JSBSim plant's), for the scenarios of the paper's aircraft.
    """
    out = {}
    by_key = {c.key: c for c in CONTROLLERS}
    for sc in selected:
        if aircraft is not None and sc.airframe is None:
            sc = dataclasses.replace(sc, airframe=aircraft)
        b = scenario_bound(sc)
        ratios, own = {}, {}
        for key, m in table[sc.name].items():
            bound = b["bound_s"]
            rule = _switch_rule(by_key[key], sc) if key in by_key and \
                b["metric"] == "finish_s" else None
            if rule is not None:
                bound = own[key] = scenario_bound(sc, rule)["bound_s"]
            value = (m.get("loiter") or {}).get("capture_s") if b["metric"] == "capture_s" \
                else m.get("finish_s")
            ratios[key] = value / bound if value is not None and bound > 0 else None
        if own:
            b["controller_bounds_s"] = own
        b["ratios"] = ratios
        # The 20 m capture band can be entered before the tangential join, so only the
        # finish-time bounds are strict enough to call a ratio below 1 an error. A law's
        # own switch distance is taken at its nominal value (NPFG's grows with its track
        # error bound in flight), so those bounds are estimates: reported, not errors.
        below = [k for k, r in ratios.items()
                 if r is not None and r < 1.0 and b["metric"] == "finish_s"]
        b["below_bound"] = [k for k in below if k not in own]
        b["below_own_estimate"] = [k for k in below if k in own]
        out[sc.name] = b
    return out

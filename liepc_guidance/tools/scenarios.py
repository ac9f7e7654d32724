"""The benchmark scenario set and the controllers it compares, as data.

A :class:`Scenario` is a mission document, the model it is flown with, the initial state
[x, y, z, psi, gamma] (m, rad, ENU), the plant options and a time limit. The set
(:func:`scenarios`) reuses the paper's missions of ``config/missions/`` and adds harder
ones: a loiter entered from outside, a tight loiter entered from its centre, a
race-track, a figure-8, a waypoint route with sharp turns; and repeats the loiters,
patterns, routes, climb and mission with a 10 m/s wind and a 0.5 s bank lag.

A :class:`Controller` is a named way to build a
:class:`~liepc_guidance.core.guidance.GuidanceConfig` for a model plus the loiter fields it
flies with. Compared are the paper's LiePC parameters, our best LiePC defaults
(:func:`best_config`, the one place to edit them), the L1 baseline (:func:`l1_config`,
switching at min(acceptance, L1) like ArduPlane) and, to tell the law from the switch,
the L1 law with the paper's variable-range switch. On waypoint scenarios the best defaults
are also flown with the continuous route reference (``reference: route``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path

import numpy as np
import yaml

from liepc_guidance.core.airframe import Airframe
from liepc_guidance.core.controller import AdaptiveStep, paper_weights
from liepc_guidance.core.l1 import L1Config
from liepc_guidance.core.mission import Mission, parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.share import airframe, config_dir
from sim_node.plant import PlantParams

WIND = (6.0, 8.0)
"""Wind of the wind scenarios, m/s (10 m/s towards the north-north-east)."""

BANK_LAG = 0.5
"""Bank time constant of the wind scenarios, s."""

L1_PERIOD = 6.0
"""L1 period used in the benchmark, s (chosen by ``liepc-bench --l1-sweep``)."""

L1_DAMPING = 0.75
"""L1 damping used in the benchmark (PX4/ArduPlane default)."""

AIRFRAMES = ("c172x", "f16", "slow25")
"""Airframe files (``config/airframes``) the scenarios fly: on the kinematic plant as a
stand-in (the file's V, bounds, turn-rate factor and roll time constant as a first-order
lag), on ``jsbsim:<name>`` the 6-DOF airframe itself (slow25 is kinematic only)."""


@cache
def airframe_of(name: str) -> Airframe:
    """The airframe file ``name`` (read once per process)."""
    return airframe(name)


NOISE = (3.0, math.radians(0.5))
"""Odometry noise of the noise scenarios (position m, angle rad)."""

PAPER_LOITER_KEYS = ("entry", "phase", "h")
"""Loiter fields a controller variant sets itself (stripped from the documents)."""


# -- controllers ---------------------------------------------------------------------------
def paper_config(model: str) -> GuidanceConfig:
    """LiePC with the paper's parameters.

    h = 0.5 s, the paper's Q and R, fixed h, no wind estimate, and the paper's switching
    rule (course change from the leg course A->B).
    """
    return GuidanceConfig(model=model, law="liepc", h=0.5, loiter_h=None,
                          weights=paper_weights(model), adaptive=AdaptiveStep(enabled=False),
                          wind_estimation=False, switch=SwitchParams(approach_course=False),
                          flyable=FlyableParams.off())


def best_config(model: str) -> GuidanceConfig:
    """LiePC with our best defaults (the lead's ``GuidanceConfig()``; edit here to change).

    Wind estimation (on by default) feeds the measured ground velocity into the
    prediction (the model's drift term); with no wind it stays at zero.
    """
    return GuidanceConfig(model=model, law="liepc")


def l1_config(model: str, period: float = L1_PERIOD, damping: float = L1_DAMPING,
              switching: str = "px4", path_law: str = "tangent") -> GuidanceConfig:
    """The L1 baseline with the benchmark's period and damping (PX4's switch by default)."""
    return L1Config(model=model, l1_period=period, l1_damping=damping, l1_switching=switching,
                    l1_path_law=path_law, flyable=FlyableParams.off())


def l1_variable_range_config(model: str) -> GuidanceConfig:
    """The L1 law with the mission's own (variable-range) waypoint switching."""
    return l1_config(model, switching="mission")


def npfg_config(model: str) -> GuidanceConfig:
    """The NPFG baseline with PX4's defaults (its own switch distance, no flyable extras)."""
    return GuidanceConfig(model=model, law="npfg", flyable=FlyableParams.off())


def tell_lag(config: GuidanceConfig, lag: float) -> GuidanceConfig:
    """``config`` told the airframe's roll time constant ``lag`` (s).

    One aircraft fact, two names: LiePC and L1 read it as ``bank_lag``, NPFG as PX4's
    ``NPFG_ROLL_TC`` (``npfg_roll_tc``).
    """
    return replace(config, bank_lag=lag, npfg_roll_tc=lag)


@dataclass(frozen=True)
class Controller:
    """A compared controller: how to configure it and how it flies loiter legs.

    Attributes:
        key: short name used in tables and JSON.
        label: human-readable name.
        config: model name -> guidance configuration.
        loiter: loiter-leg fields set on every loiter of the mission (entry rule, phase).
        waypoints: waypoint-leg fields set on every waypoint leg (e.g. the reference).
        kinds: scenario kinds this controller is flown on (None = all).
        knows_lag: the controller is told the airframe's bank time constant
            (``GuidanceConfig.bank_lag``), a known aircraft parameter like V or the
            bank limit.
    """

    key: str
    label: str
    config: Callable[[str], GuidanceConfig]
    loiter: dict = field(default_factory=dict)
    waypoints: dict = field(default_factory=dict)
    kinds: tuple[str, ...] | None = None
    knows_lag: bool = False

    def flies(self, scenario: Scenario) -> bool:
        """Whether this controller is part of ``scenario``'s comparison."""
        return self.kinds is None or scenario.kind in self.kinds


CONTROLLERS = (
    Controller("liepc_paper", "LiePC (paper settings)", paper_config,
               {"entry": "paper", "phase": "time"}),
    Controller("liepc_best", "LiePC (our defaults)", best_config, {"entry": "dubins"},
               knows_lag=True),
    Controller("liepc_route", "LiePC (our defaults), waypoint legs with reference: route",
               best_config, {"entry": "dubins"}, {"reference": "route"},
               kinds=("route", "climb", "mission"), knows_lag=True),
    Controller("npfg", "NPFG (PX4 defaults: period 10 s, damping 0.7, its own switch "
               "distance), told the roll time constant (NPFG_ROLL_TC)", npfg_config, {},
               knows_lag=True),
    Controller("l1", f"L1 (T = {L1_PERIOD:g} s, zeta = {L1_DAMPING:g}), PX4 switch at "
               "max(acceptance, min(500 m, L1)), told the bank lag (period lower bound)",
               l1_config, {}, knows_lag=True),
    Controller("l1_vr", "L1 law with the paper's variable-range switch",
               l1_variable_range_config, {}, knows_lag=True),
)


# -- scenarios -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Scenario:
    """One benchmark scenario.

    Attributes:
        name: identifier (tables, JSON, ``--scenarios``).
        description: one line for humans.
        doc: mission document (core schema) without controller-specific loiter fields.
        model: ``planar`` or ``3d``.
        initial: initial state [x, y, z, psi, gamma], m and rad.
        t_max: simulated time limit, s.
        kind: ``loiter``, ``route``, ``climb`` or ``mission`` (which metrics apply).
        wind: constant wind (wx, wy), m/s.
        bank_tau: bank time constant of the plant, s (0 = instant).
        noise: odometry noise (position m, angle rad) of the plant.
        noise_seed: seed of the odometry noise.
        airframe: an airframe file of :data:`AIRFRAMES` (V, limits, roll lag, guidance
            defaults: :meth:`~liepc_guidance.core.airframe.Airframe.configure`) or None
            for the paper's aircraft; its roll time constant replaces ``bank_tau``.
        lag_factor: the plant's bank time constant over the nominal one (a Monte Carlo
            draw disperses the lag within its uncertainty; a controller that knows the
            lag is told the nominal value, :attr:`nominal_lag`).
        turbulence: MIL-F-8785C turbulence severity of a JSBSim plant (0 = calm; seeded
            with ``noise_seed``). A scenario with turbulence is flown on JSBSim plants
            only (the kinematic plant has none).
        mirror_of: the scenario this one mirrors (clockwise for counter-clockwise), or
            None. A mirror is flown on JSBSim plants only: the kinematic plant is
            symmetric, so there it would fly its twin's flight reflected and count every
            comparison twice (``test_bench_mirrors``).
        line_waypoint: the index of the waypoint whose leg (from the waypoint before it)
            is measured as a straight-line capture (``quality.line_quality``), or None.
    """

    name: str
    description: str
    doc: dict
    model: str
    initial: tuple[float, float, float, float, float]
    t_max: float
    kind: str
    wind: tuple[float, float] = (0.0, 0.0)
    bank_tau: float = 0.0
    noise: tuple[float, float] = (0.0, 0.0)
    noise_seed: int = 1
    airframe: str | None = None
    lag_factor: float = 1.0
    turbulence: int = 0
    mirror_of: str | None = None
    line_waypoint: int | None = None

    @property
    def nominal_lag(self) -> float:
        """Nominal roll time constant (the airframe's, else ``bank_tau``), s."""
        return (airframe_of(self.airframe).roll_time_constant if self.airframe
                else self.bank_tau)

    @property
    def lag(self) -> float:
        """Roll time constant of the plant, s (the nominal one times ``lag_factor``)."""
        return self.nominal_lag * self.lag_factor

    def configure(self, config: GuidanceConfig, knows_lag: bool) -> GuidanceConfig:
        """``config`` for this scenario's airframe (and its nominal lag if the law knows it).

        The airframe file configures V, bounds and the flyable defaults (bank-rate limit,
        h factors; ``FlyableParams.off()`` stays off: the paper's law); a law that is not
        told the lag keeps its own ``bank_lag``.
        """
        if self.airframe is not None:
            config = replace(airframe_of(self.airframe).configure(config),
                             bank_lag=config.bank_lag)
        if knows_lag:
            config = tell_lag(config, self.nominal_lag)
        return config

    def mission(self, params: ModelParams, loiter: dict | None = None,
                waypoints: dict | None = None) -> Mission:
        """The parsed mission, with ``loiter`` / ``waypoints`` fields set on those legs.

        Validated against this scenario's airframe (its R_min), whatever ``params`` say,
        and against its wind, as a user who configures the forecast wind would have it
        checked (``parse_mission``'s ``wind_speed``): a circle the bank limit cannot hold
        downwind is refused (the f16's 1000 m circles in 10 m/s, ground-track radius
        1124 m), not flown 120 m outside by every law.
        """
        if self.airframe is not None:
            params = airframe_of(self.airframe).model_params()
        doc = copy.deepcopy(self.doc)
        for leg in doc["legs"]:
            if leg.get("type") == "loiter":
                leg.update(loiter or {})
            elif leg.get("type") == "waypoints":
                leg.update(waypoints or {})
        return parse_mission(doc, params.min_turn_radius, airspeed=params.speed,
                             wind_speed=math.hypot(*self.wind))

    def plant(self, params: ModelParams) -> PlantParams:
        """Plant parameters: the aircraft's bounds plus this scenario's wind and lag."""
        return PlantParams(speed=params.speed, gravity=params.gravity,
                           bank_max=params.bank_max, gamma_max=params.gamma_max,
                           gamma_rate_max=params.gamma_rate_max, wind=self.wind,
                           bank_tau=self.lag, noise_position=self.noise[0],
                           noise_angle=self.noise[1], noise_seed=self.noise_seed)

    def disturbed(self) -> Scenario:
        """The same scenario with the wind and the bank lag."""
        return replace(self, name=f"{self.name}_wind",
                       description=f"{self.description}; wind 10 m/s, bank lag {BANK_LAG:g} s",
                       wind=WIND, bank_tau=BANK_LAG)


def missions_dir() -> Path:
    """The package's ``config/missions`` folder."""
    return config_dir() / "missions"


def load_doc(name: str) -> dict:
    """A mission document of ``config/missions`` without controller-specific loiter fields."""
    path = missions_dir() / f"{name}.yaml"
    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    for leg in doc["legs"]:
        if leg.get("type") == "loiter":
            for key in PAPER_LOITER_KEYS:
                leg.pop(key, None)
    return doc


def _loiter(pattern: str, radius: float, duration: float, length: float = 0.0,
            altitude: float = 0.0, heading_deg: float = 0.0, direction: str = "ccw") -> dict:
    return {"name": f"{pattern}_{radius:g}", "legs": [{
        "type": "loiter", "pattern": pattern, "center": [0, 0], "radius": radius,
        "length": length, "heading_deg": heading_deg, "altitude": altitude,
        "direction": direction, "duration": duration}]}


SHARP_ROUTE = [[3000, 0, 0], [3000, 3000, 0], [0, 1500, 0], [4000, 1200, 0],
               [1000, -1500, 0]]
"""Route with turns of 90, 117, 149 (left) and 134 deg (right)."""


def _calm() -> list[Scenario]:
    zero = (0.0, 0.0, 0.0, 0.0, 0.0)
    return [
        Scenario("loiter_paper", "circle R = 1000 m from its centre (paper scenario 1)",
                 load_doc("loiter_circle"), "planar", zero, 120.0, "loiter"),
        Scenario("loiter_outside", "circle R = 1000 m entered from 4.3 km outside",
                 _loiter("circle", 1000, 150), "planar", (-4000, -1500, 0, 0, 0), 150.0,
                 "loiter"),
        Scenario("loiter_tight_centre", "circle R = 500 m (1.24 R_min) from its centre",
                 _loiter("circle", 500, 120), "planar", (0, 0, 0, math.pi / 2, 0), 120.0,
                 "loiter"),
        Scenario("racetrack", "race-track R = 600 m, straights 3000 m, from outside",
                 _loiter("racetrack", 600, 200, length=3000), "planar",
                 (0, -4000, 0, math.pi / 2, 0), 200.0, "loiter"),
        Scenario("figure8", "figure-8 R = 600 m, centres 3000 m apart, from outside",
                 _loiter("figure8", 600, 240, length=3000), "planar",
                 (-3000, -2000, 0, 0, 0), 240.0, "loiter"),
        Scenario("waypoint_single", "single waypoint (500, 1000) (paper scenario 2)",
                 load_doc("waypoint_single"), "planar", zero, 120.0, "route"),
        Scenario("waypoints_three", "three-waypoint route (paper scenario 3)",
                 load_doc("waypoints_three"), "planar", zero, 200.0, "route"),
        Scenario("route_sharp", "five waypoints, turns of 90-149 deg",
                 {"name": "route_sharp", "legs": [{"type": "waypoints",
                                                   "waypoints": SHARP_ROUTE}]},
                 "planar", zero, 300.0, "route"),
        Scenario("climb_3d", "3D climb to (1000, 1000, 1000) (paper scenario 4)",
                 load_doc("climb_3d"), "3d", zero, 300.0, "climb"),
        Scenario("paper_mission", "climb, loiter 120 s at 1000 m, approach (paper 5)",
                 load_doc("paper_mission"), "3d", zero, 500.0, "mission"),
    ]


def _route(name: str, waypoints: list, **leg) -> dict:
    return {"name": name, "legs": [{"type": "waypoints", "waypoints": waypoints, **leg}]}


def _far(distance: float) -> list:
    off = math.radians(2.0)  # a straight approach, 2 deg off the line of sight
    return [[distance * math.cos(off), distance * math.sin(off), 0.0]]


def _hairpin() -> list:
    turn = math.radians(175.0)
    return [[5000, 0, 0], [5000 + 5000 * math.cos(turn), 5000 * math.sin(turn), 0],
            [5000 + 5000 * math.cos(turn) + 3000, 5000 * math.sin(turn), 0]]


SHORT_LEGS = [[600, 0, 0], [600, 600, 0], [1200, 600, 0], [1200, 1200, 0], [1800, 1200, 0],
              [1800, 1800, 0], [2400, 1800, 0]]
"""Seven waypoints 600 m apart (legs shorter than 2 R_min = 808 m), 90 deg turns."""


def _flyable() -> list[Scenario]:
    """Issue 13's scenarios: far waypoints, hairpins, short legs, noise, airframe proxies."""
    zero = (0.0, 0.0, 0.0, 0.0, 0.0)
    tail = (15.0, 0.0)  # a 15 m/s wind from the west: a tail wind on eastbound legs
    loiter = _loiter("circle", 1000, 300)
    return [
        Scenario("far_waypoint_20km", "single waypoint 20 km ahead, 2 deg off the nose",
                 _route("far", _far(20000.0)), "3d", zero, 150.0, "route"),
        Scenario("far_waypoint_slow25", "25 m/s airframe, waypoint 10 km ahead",
                 _route("far_slow", _far(10000.0)), "3d", zero, 150.0, "route",
                 airframe="slow25"),
        Scenario("hairpin_175", "175 deg turn between 5 km legs",
                 _route("hairpin", _hairpin()), "planar", zero, 140.0, "route"),
        Scenario("reversal_180", "180 deg reversal between 5 km legs",
                 _route("reversal", [[5000, 0, 0], [0, 0, 0], [0, 3000, 0]]), "planar",
                 zero, 150.0, "route"),
        Scenario("short_legs", "seven waypoints 600 m apart (< 2 R_min)",
                 _route("short", SHORT_LEGS), "planar", zero, 200.0, "route"),
        Scenario("abeam_waypoint", "waypoint 250 m abeam (inside the turn circle), then on",
                 _route("abeam", [[0, 250, 0], [3000, 250, 0]]), "planar", zero, 120.0,
                 "route"),
        Scenario("loiter_noise", "circle R = 1000 m, 3 m / 0.5 deg odometry noise, 300 s",
                 loiter, "planar", zero, 300.0, "loiter", noise=NOISE),
        Scenario("route_tailwind", "five waypoints, 90-149 deg turns, 15 m/s wind",
                 _route("route_sharp", SHARP_ROUTE), "planar", zero, 300.0, "route",
                 wind=tail),
        Scenario("racetrack_tight_lag", "race-track R = 500 m (1.24 R_min), 0.5 s bank lag",
                 _loiter("racetrack", 500, 200, length=3000), "planar",
                 (0, -4000, 0, math.pi / 2, 0), 200.0, "loiter", bank_tau=BANK_LAG),
        Scenario("c172x_loiter", "c172x (50 m/s, 45 deg, 0.99 s roll lag), circle R = 400 m",
                 _loiter("circle", 400, 200), "3d", zero, 200.0, "loiter", airframe="c172x"),
        Scenario("c172x_route", "c172x, 90 and 150 deg turns between 2 km legs",
                 _route("c172x_route", [[2000, 0, 0], [2000, 2000, 0],
                                        [2000 - 2000 * math.cos(math.radians(30)),
                                         2000 - 2000 * math.sin(math.radians(30)), 0]]),
                 "3d", zero, 200.0, "route", airframe="c172x"),
        Scenario("f16_route", "f16 (150 m/s, 70 deg, 1.8 s roll lag), 90 / 150 deg turns",
                 _route("f16_route", [[5000, 0, 0], [5000, 5000, 0],
                                      [5000 - 5000 * math.cos(math.radians(30)),
                                       5000 - 5000 * math.sin(math.radians(30)), 0],
                                      [0, 0, 0]]), "3d", zero, 300.0, "route",
                 airframe="f16"),
        Scenario("f16_loiter", "f16, circle R = 1500 m from its centre",
                 _loiter("circle", 1500, 240), "3d", zero, 240.0, "loiter", airframe="f16"),
        Scenario("f16_loiter_outside", "f16, circle R = 1500 m from 1000 m outside, heading "
                 "along it", _loiter("circle", 1500, 240), "3d", (2500, 0, 0, math.pi / 2, 0),
                 240.0, "loiter", airframe="f16"),
        Scenario("f16_loiter_away", "f16, circle R = 1500 m from 1000 m outside, heading "
                 "away from it", _loiter("circle", 1500, 240), "3d", (2500, 0, 0, 0, 0),
                 240.0, "loiter", airframe="f16"),
        *_airframe_goals(),
    ]


MODERATE_TURBULENCE = 3
"""MIL-F-8785C severity of the turbulence scenarios (JSBSim's table: 3 = moderate)."""


def _airframe_goals() -> list[Scenario]:
    """Issue 13's per-airframe goal scenarios (JSBSim c172x and f16; kinematic stand-ins).

    A straight leg (bank RMS), climbs and descents to the gamma bound (real gamma,
    airspeed), and the c172x loiter in moderate turbulence (JSBSim only).
    """
    zero = (0.0, 0.0, 0.0, 0.0, 0.0)
    return [
        Scenario("c172x_straight", "c172x, waypoint 5 km ahead, 2 deg off the nose",
                 _route("c172x_straight", _far(5000.0)), "3d", zero, 120.0, "route",
                 airframe="c172x"),
        Scenario("c172x_climb", "c172x, climb 200 m over 3 km, then down again over 3 km",
                 _route("c172x_climb", [[3000, 0, 200], [6000, 0, 0]]), "3d", zero, 150.0,
                 "climb", airframe="c172x"),
        Scenario("c172x_loiter_turb", "c172x, circle R = 400 m, moderate turbulence",
                 _loiter("circle", 400, 200), "3d", zero, 200.0, "loiter", airframe="c172x",
                 turbulence=MODERATE_TURBULENCE),
        Scenario("f16_climb", "f16, climb 400 m over 8 km, then down again over 8 km",
                 _route("f16_climb", [[8000, 0, 400], [16000, 0, 0]]), "3d", zero, 130.0,
                 "climb", airframe="f16"),
        # Clockwise mirrors (about the x axis) of the ccw loiters: the stock JSBSim f16's
        # flaperons add lift when the aileron rolls it left and lose it rolling right,
        # so its right turns fly differently (docs/GUIDANCE.md, "Right-hand circles").
        Scenario("c172x_loiter_cw", "c172x, clockwise circle R = 400 m from its centre",
                 _loiter("circle", 400, 200, direction="cw"), "3d", zero, 200.0, "loiter",
                 airframe="c172x", mirror_of="c172x_loiter"),
        Scenario("f16_loiter_cw", "f16, clockwise circle R = 1500 m from its centre",
                 _loiter("circle", 1500, 240, direction="cw"), "3d", zero, 240.0, "loiter",
                 airframe="f16", mirror_of="f16_loiter"),
        Scenario("f16_loiter_outside_cw", "f16, clockwise circle R = 1500 m from 1000 m "
                 "outside, heading along it", _loiter("circle", 1500, 240, direction="cw"),
                 "3d", (2500, 0, 0, -math.pi / 2, 0), 240.0, "loiter", airframe="f16",
                 mirror_of="f16_loiter_outside"),
    ]


def _hidden() -> list[Scenario]:
    """Issue 14's hidden-case classes not already in :func:`_flyable`.

    Far waypoints at both ends of 5-50 km, starts inside a pattern and on a pattern heading
    the wrong way (the circle at 1.05 R_min of issue 14's L1 finding), tail winds of 5 and
    20 m/s (15 m/s is ``route_tailwind``) and odometry noise on a route.
    """
    r_wrong = 1.05 * ModelParams().min_turn_radius
    sharp = _route("route_sharp", SHARP_ROUTE)
    zero = (0.0, 0.0, 0.0, 0.0, 0.0)
    return [
        Scenario("far_waypoint_5km", "single waypoint 5 km ahead, 2 deg off the nose",
                 _route("far5", _far(5000.0)), "3d", zero, 60.0, "route"),
        Scenario("far_waypoint_50km", "single waypoint 50 km ahead, 2 deg off the nose",
                 _route("far50", _far(50000.0)), "3d", zero, 360.0, "route"),
        Scenario("loiter_inside", "circle R = 1000 m, start 600 m south of its centre",
                 _loiter("circle", 1000, 150), "planar", (0, -600, 0, 0, 0), 150.0,
                 "loiter"),
        Scenario("loiter_wrong_way", f"circle R = {r_wrong:.0f} m (1.05 R_min), start on it "
                 "heading the wrong way", _loiter("circle", round(r_wrong), 150), "planar",
                 (round(r_wrong), 0, 0, -math.pi / 2, 0), 150.0, "loiter"),
        Scenario("racetrack_wrong_way", "race-track R = 600 m, straights 3000 m, start on "
                 "its first straight heading the wrong way",
                 _loiter("racetrack", 600, 200, length=3000), "planar",
                 (0, -600, 0, math.pi, 0), 200.0, "loiter"),
        Scenario("route_tailwind_5", "five waypoints, 90-149 deg turns, 5 m/s wind from the "
                 "west", sharp, "planar", zero, 300.0, "route", wind=(5.0, 0.0)),
        Scenario("route_tailwind_20", "five waypoints, 90-149 deg turns, 20 m/s wind from the "
                 "west", sharp, "planar", zero, 300.0, "route", wind=(20.0, 0.0)),
        Scenario("route_noise", "five waypoints, 90-149 deg turns, 3 m / 0.5 deg odometry "
                 "noise", sharp, "planar", zero, 300.0, "route", noise=NOISE),
    ]


def _turns() -> list[Scenario]:
    """Turn-geometry scenarios at a small aircraft's scale, and a hairpin in a tail wind.

    The paper-scale turns (5 km legs at 150 m/s) are too long for a c172x's 50 m/s: these
    keep its legs at the same multiples of its R_min (255 m on JSBSim c172x) and are flown
    on every plant (no kinematic proxy: on the kinematic plant the paper's aircraft flies
    them, with legs of 2.5-5 R_min and, for ``short_legs_300``, 0.74 R_min).
    """
    turn = math.radians(175.0)
    hairpin = [[2000, 0, 0], [2000 + 2000 * math.cos(turn), 2000 * math.sin(turn), 0],
               [2000 + 2000 * math.cos(turn) + 1500, 2000 * math.sin(turn), 0]]
    short = [[w[0] / 2, w[1] / 2, 0.0] for w in SHORT_LEGS]  # 300 m legs
    zero = (0.0, 0.0, 0.0, 0.0, 0.0)
    return [
        Scenario("hairpin_tailwind", "175 deg turn between 5 km legs, 15 m/s tail wind on "
                 "the first leg", _route("hairpin", _hairpin()), "planar", zero, 160.0,
                 "route", wind=(15.0, 0.0)),
        Scenario("hairpin_2km", "175 deg turn between 2 km legs",
                 _route("hairpin_2km", hairpin), "3d", zero, 400.0, "route"),
        Scenario("reversal_2km", "180 deg reversal between 2 km legs, then 90 deg",
                 _route("reversal_2km", [[2000, 0, 0], [0, 0, 0], [0, 1500, 0]]),
                 "3d", zero, 400.0, "route"),
        Scenario("short_legs_300", "seven waypoints 300 m apart, 90 deg turns",
                 _route("short_300", short), "3d", zero, 400.0, "route"),
    ]


def _line(name: str, airframe_name: str | None, offset: float, first: float,
          t_max: float) -> Scenario:
    """A capture of a straight leg from ``offset`` m beside it (the aircraft's V scales it).

    The aircraft starts at (0, -offset) heading +x; the route is (``first``, 0) and then a
    leg down +x long enough to last the flight. The first waypoint is too close to close
    the offset before it (its fly-by switch comes early), so the long leg begins with the
    aircraft beside it, heading nearly along it: the straight-leg capture and then the
    steady tracking (the drift of a standing trim) are measured on that leg.
    """
    speed = airframe_of(airframe_name).model_params().speed if airframe_name else 150.0
    end = first + speed * t_max + 2000.0
    who = f"{airframe_name}, " if airframe_name else ""
    return Scenario(name, f"{who}straight leg captured from {offset:g} m beside it",
                    _route(name, [[first, 0.0, 0.0], [end, 0.0, 0.0]]), "3d",
                    (0.0, -offset, 0.0, 0.0, 0.0), t_max, "route", airframe=airframe_name,
                    line_waypoint=1)


def _lines() -> list[Scenario]:
    """Straight-leg captures from an offset: the paper aircraft, the f16 and the c172x.

    300 m beside the leg at 150 m/s and 100 m at 50 m/s (two seconds of flight); the first
    waypoint close enough that every law's fly-by switch leaves most of the offset to the
    long leg (kinematic plant, ours / NPFG / L1 at the switch: paper aircraft 600 m ahead,
    100 / 192 / 108 m; f16 2000 m ahead, 192 / 38 / 37 m; c172x 300 m ahead,
    90 / 53 / 29 m; farther ahead the paper aircraft closes the offset on the first leg).
    """
    return [_line("line_capture", None, 300.0, 600.0, 150.0),
            _line("f16_line_capture", "f16", 300.0, 2000.0, 150.0),
            _line("c172x_line_capture", "c172x", 100.0, 300.0, 150.0)]


LINES = tuple(s.name for s in _lines())
"""Names of the straight-leg capture scenarios (``quality.line_quality``)."""

TURNS = tuple(s.name for s in _turns())
"""Names of the turn-geometry scenarios (issue 13, turn planning)."""

HIDDEN = tuple(s.name for s in _hidden())
"""Names of issue 14's added hidden-case scenarios."""

FLYABLE = tuple(s.name for s in _flyable())
"""Names of issue 13's scenarios."""

AIRFRAME_GOALS = ("c172x_loiter", "c172x_loiter_turb", "c172x_route", "c172x_straight",
                  "c172x_climb", "f16_loiter", "f16_loiter_outside", "f16_loiter_away",
                  "f16_route", "f16_climb", "c172x_loiter_cw", "f16_loiter_cw",
                  "f16_loiter_outside_cw", "c172x_line_capture", "f16_line_capture")
"""Issue 13's JSBSim goal scenarios (``liepc-bench --plants jsbsim:c172x jsbsim:f16
--scenarios ...``; config/bench/goals.yaml judges them per plant)."""

DISTURBED = ("loiter_paper", "loiter_outside", "racetrack", "figure8", "waypoints_three",
             "route_sharp", "climb_3d", "paper_mission")
"""Scenarios repeated with wind and bank lag."""

MONTE_CARLO = ("loiter_outside", "loiter_tight_centre", "racetrack", "figure8",
               "waypoints_three", "route_sharp", "climb_3d")
"""Default scenarios of ``liepc-bench --monte-carlo`` (calm versions: the campaign's
dispersion adds the wind and the bank lag)."""

QUICK = ("loiter_paper", "waypoints_three", "climb_3d_wind")
"""Scenarios of ``liepc-bench --quick``."""


def scenarios() -> list[Scenario]:
    """The full benchmark set: the calm scenarios, then the disturbed repeats."""
    calm = _calm()
    return (calm + [s.disturbed() for s in calm if s.name in DISTURBED] + _flyable()
            + _hidden() + _turns() + _lines())


def select(names: list[str] | tuple[str, ...]) -> list[Scenario]:
    """Scenarios by name, in the given order; ValueError naming any unknown one."""
    by_name = {s.name: s for s in scenarios()}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ValueError(f"unknown scenario(s) {unknown}; known: {sorted(by_name)}")
    return [by_name[n] for n in names]


def initial_array(scenario: Scenario) -> np.ndarray:
    """Initial state as an array."""
    return np.asarray(scenario.initial, dtype=float)

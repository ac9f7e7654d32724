"""Airframe files (``config/airframes/<name>.yaml``): the guidance-facing part (ROS-free).

An airframe file has two sections. ``guidance`` is read here: the numbers the guidance
core must agree on with the plant (cruise airspeed, the bank it can really hold, the
flight-path bounds, the bank-command-to-turn-rate lag as flown, how fast it can be asked
to roll, how much of ``g tan(bank) / V`` it really turns, and where ENU's origin is), plus
optional per-airframe guidance defaults (``lag_h_factor``, ``turn_h_factor``: the
:class:`~liepc_guidance.core.types.FlyableParams` that choose h from the airframe;
``climb_fraction``: the steady climb it sustains). One
airframe file is what a user picks instead of the gains (issue 13): :meth:`Airframe.configure`
turns it into the guidance configuration. ``jsbsim`` (model name, inner-loop gains, trim)
is kept as a raw mapping for the 6-DOF plant (:mod:`sim_node.jsbsim_plant`), which
validates it itself; an airframe without it is a kinematic-only airframe (flown by the
kinematic plant with its V, bounds and roll lag). docs/PLANT.md describes both and how to
add an airframe from JSBSim's aircraft folder.

Units: metres, seconds, and degrees in the file (``*_deg``), radians in :class:`Airframe`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from liepc_guidance.core.models import GRAVITY, ModelParams
from liepc_guidance.core.types import FlyableParams, GuidanceConfig


class AirframeError(ValueError):
    """An airframe file cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class Airframe:
    """The guidance-facing description of one airframe.

    Attributes:
        name: airframe name (the file's stem unless the file says otherwise).
        cruise_speed: true airspeed the plant holds, m/s (the guidance's V).
        bank_max: bank the airframe holds in a level turn at ``cruise_speed``, rad.
        gamma_max: flight-path-angle bound, rad.
        gamma_rate_max: flight-path-angle rate bound, rad/s.
        roll_time_constant: first-order lag from the bank command to the turn rate as
            flown, s (GuidanceConfig.bank_lag).
        trim_altitude: altitude above mean sea level of ENU z = 0, where the plant trims, m.
        origin_lat_deg, origin_lon_deg: geodetic latitude / longitude of ENU's origin, deg.
        jsbsim: the raw ``jsbsim`` section (read by the plant; empty = kinematic only).
        path: the file it was read from.
        bank_rate_max: bank command rate the airframe can follow, rad/s
            (``FlyableParams.bank_rate_max``; 0 = no limit). Not the full-aileron roll rate:
            the rate at which the inner loop still holds the flight path while rolling.
        turn_rate_factor: measured steady turn rate over ``g tan(bank) / V`` (1 = the
            kinematic model; the f16 turns 0.845 of it at every bank, docs/PLANT.md). The
            guidance's model uses ``g * turn_rate_factor`` as its g, which is the only place
            g enters the model (psi' = g tan(phi) / V), so R_min is the one flown.
        lag_h_factor, turn_h_factor: the airframe's ``FlyableParams`` of those names (None =
            the guidance default).
        climb_fraction: the steady climb as a fraction of ``gamma_max``
            (``FlyableParams.climb_fraction``; None = the guidance default): an airframe
            that cannot sustain its gamma bound at cruise speed with full throttle sets
            what it can, so the airspeed does not decay in a long climb.
        join_radius_factor: the loiter entry's Dubins join radius in R_min
            (``FlyableParams.join_radius_factor``; None = the guidance default).
        join_lead_factor: the loiter join is planned from the pose this many roll time
            constants ahead (``FlyableParams.join_lead_factor``; None = the guidance
            default, the aircraft's own pose).
        join_drift_share: the loiter join's arrival-drift share
            (``FlyableParams.join_drift_share``; None = the guidance default, the planner's).
        gamma_filter_factor: the state filter's flight-path-angle time constant as a
            fraction of its own (``FlyableParams.gamma_filter_factor``; None = the guidance
            default): an airframe whose pitch loop follows the gamma-rate command late.
        wind_filter_time: time constant of the guidance's wind estimate, s
            (``GuidanceConfig.wind_filter_time``, for every law: the baselines use the same
            estimate; None = the guidance default). The estimate is also what rejects
            gusts: the model assumes a constant airspeed, so a gust's airspeed change
            shows up as wind.
        altitude_h: prediction interval of the altitude channel, s
            (``FlyableParams.altitude_h``; None = the guidance default, the law's h).
        loiter_trim_time: integral time of the loiter's cross-track trim, s
            (``FlyableParams.loiter_trim_time``; None = the guidance default, none).
        loiter_trim_gain: the trim's proportional share (``FlyableParams.loiter_trim_gain``).
        loiter_trim_limit: the trim's largest shift, m (``FlyableParams.loiter_trim_limit``).
        loiter_lead_factor: the law's lag lead on a loiter's pattern, in its own
            (``FlyableParams.loiter_lead_factor``, core/pattern_lead.py; None = 1).
        bank_trim_time: time constant of the loiter's bank trim, s
            (``FlyableParams.bank_trim_time``, core/bank_trim.py; None = none).
        bank_measurement_time: the bank estimate's correction towards the measured bank,
            s (``FlyableParams.bank_measurement_time``; None = the guidance default).
        carrot_line_damping: the carrot's damping bound while the aircraft heads along
            its waypoint leg (``FlyableParams.carrot_line_damping``; None = the guidance
            default, none): an airframe whose long h makes the turns' carrot close an
            offset slowly (the f16, docs/GUIDANCE.md "Capturing a straight leg").
    """

    name: str
    cruise_speed: float
    bank_max: float
    gamma_max: float
    gamma_rate_max: float
    roll_time_constant: float
    trim_altitude: float
    origin_lat_deg: float
    origin_lon_deg: float
    jsbsim: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    bank_rate_max: float = 0.0
    turn_rate_factor: float = 1.0
    lag_h_factor: float | None = None
    turn_h_factor: float | None = None
    climb_fraction: float | None = None
    join_radius_factor: float | None = None
    join_lead_factor: float | None = None
    join_drift_share: float | None = None
    gamma_filter_factor: float | None = None
    wind_filter_time: float | None = None
    altitude_h: float | None = None
    loiter_trim_time: float | None = None
    loiter_trim_gain: float | None = None
    loiter_trim_limit: float | None = None
    bank_trim_time: float | None = None
    bank_measurement_time: float | None = None
    carrot_line_damping: float | None = None
    loiter_lead_factor: float | None = None

    @property
    def min_turn_radius(self) -> float:
        """R_min = V^2 / (g tan bank_max), m."""
        return self.model_params().min_turn_radius

    def model_params(self, gravity: float = GRAVITY) -> ModelParams:
        """The core's ModelParams: V and bounds of this airframe (no wind).

        The model's g is ``gravity * turn_rate_factor`` (see the class docstring).
        """
        return ModelParams(speed=self.cruise_speed, gravity=gravity * self.turn_rate_factor,
                           bank_max=self.bank_max, gamma_max=self.gamma_max,
                           gamma_rate_max=self.gamma_rate_max)

    def flyable(self, flyable: FlyableParams) -> FlyableParams:
        """``flyable`` with this airframe's defaults; ``FlyableParams.off()`` stays off."""
        if flyable == FlyableParams.off():
            return flyable  # the paper's law (and the baselines) fly without them
        given = {"lag_h_factor": self.lag_h_factor, "turn_h_factor": self.turn_h_factor,
                 "climb_fraction": self.climb_fraction,
                 "join_radius_factor": self.join_radius_factor,
                 "join_lead_factor": self.join_lead_factor,
                 "join_drift_share": self.join_drift_share,
                 "gamma_filter_factor": self.gamma_filter_factor,
                 "altitude_h": self.altitude_h, "loiter_trim_time": self.loiter_trim_time,
                 "loiter_trim_gain": self.loiter_trim_gain,
                 "loiter_trim_limit": self.loiter_trim_limit,
                 "bank_trim_time": self.bank_trim_time,
                 "bank_measurement_time": self.bank_measurement_time,
                 "carrot_line_damping": self.carrot_line_damping,
                 "loiter_lead_factor": self.loiter_lead_factor}
        return replace(flyable, bank_rate_max=self.bank_rate_max,
                       **{k: v for k, v in given.items() if v is not None})

    def configure(self, config: GuidanceConfig) -> GuidanceConfig:
        """``config`` for this airframe: its ModelParams, bank lag and flyable defaults.

        The rest (law, weights, h, switching) is unchanged. ``config.params.gravity`` is
        the physical g (the airframe scales it by ``turn_rate_factor``).
        """
        wind_time = (config.wind_filter_time if self.wind_filter_time is None
                     else self.wind_filter_time)
        return replace(config, params=self.model_params(GRAVITY),
                       bank_lag=self.roll_time_constant, flyable=self.flyable(config.flyable),
                       wind_filter_time=wind_time)

    @property
    def kinematic_only(self) -> bool:
        """No ``jsbsim`` section: only the kinematic plant can fly it."""
        return not self.jsbsim


# name in the file -> (converter to SI, check, description for the error message)
_GUIDANCE_FIELDS: dict[str, tuple[Any, Any, str]] = {
    "cruise_speed": (float, lambda v: 1.0 <= v <= 1000.0, "m/s in [1, 1000]"),
    "bank_max_deg": (math.radians, lambda v: 0.0 < v < math.radians(89.0), "deg in (0, 89)"),
    "gamma_max_deg": (math.radians, lambda v: 0.0 < v < math.radians(45.0), "deg in (0, 45)"),
    "gamma_rate_max_deg": (math.radians, lambda v: 0.0 < v <= math.radians(360.0),
                           "deg/s in (0, 360]"),
    "roll_time_constant": (float, lambda v: 0.0 <= v <= 10.0, "s in [0, 10]"),
    "trim_altitude": (float, lambda v: -400.0 <= v <= 20000.0, "m in [-400, 20000]"),
}
# optional fields: name in the file -> (converter, check, description, default)
_OPTIONAL_FIELDS: dict[str, tuple[Any, Any, str, float | None]] = {
    "bank_rate_max_deg": (math.radians, lambda v: 0.0 <= v <= math.radians(720.0),
                          "deg/s in [0, 720], 0 = no limit", 0.0),
    "turn_rate_factor": (float, lambda v: 0.3 <= v <= 1.5, "in [0.3, 1.5]", 1.0),
    "lag_h_factor": (float, lambda v: 0.0 <= v <= 10.0, "in [0, 10]", None),
    "turn_h_factor": (float, lambda v: 0.0 <= v <= 10.0, "in [0, 10]", None),
    "climb_fraction": (float, lambda v: 0.0 < v <= 1.0, "in (0, 1]", None),
    "join_radius_factor": (float, lambda v: 1.0 <= v <= 10.0, "in [1, 10]", None),
    "join_lead_factor": (float, lambda v: 0.0 <= v <= 5.0, "in [0, 5]", None),
    "join_drift_share": (float, lambda v: 0.5 <= v <= 50.0, "in [0.5, 50]", None),
    "gamma_filter_factor": (float, lambda v: 0.0 <= v <= 10.0, "in [0, 10]", None),
    "wind_filter_time": (float, lambda v: 0.05 <= v <= 60.0, "s in [0.05, 60]", None),
    "altitude_h": (float, lambda v: 0.0 <= v <= 10.0, "s in [0, 10], 0 = the law's h", None),
    "loiter_trim_time": (float, lambda v: 0.0 <= v <= 600.0, "s in [0, 600], 0 = none", None),
    "loiter_trim_gain": (float, lambda v: 0.0 <= v <= 10.0, "in [0, 10]", None),
    "loiter_trim_limit": (float, lambda v: 0.0 <= v <= 100.0, "m in [0, 100]", None),
    "bank_trim_time": (float, lambda v: 0.0 <= v <= 600.0, "s in [0, 600], 0 = none", None),
    "bank_measurement_time": (float, lambda v: 0.0 <= v <= 60.0,
                              "s in [0, 60], 0 = the measurement", None),
    "carrot_line_damping": (float, lambda v: 0.0 <= v <= 10.0, "in [0, 10], 0 = none", None),
    "loiter_lead_factor": (float, lambda v: 0.5 <= v <= 3.0, "in [0.5, 3]", None),
}
_ORIGIN_FIELDS = {"lat_deg": (-90.0, 90.0), "lon_deg": (-180.0, 180.0)}


def _number(where: str, raw: Any) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        raise AirframeError(f"{where}: needs a finite number, got {raw!r}")
    return float(raw)


def _section(doc: dict, name: str, where: str) -> dict:
    section = doc.get(name)
    if not isinstance(section, dict):
        raise AirframeError(f"{where}: missing section {name!r} (a mapping)")
    return section


def _field(guidance: dict, key: str, convert: Any, ok: Any, what: str, source: str) -> float:
    """One numeric guidance field in SI units, checked."""
    value = convert(_number(f"{source}: guidance.{key}", guidance[key]))
    if not ok(value):
        raise AirframeError(f"{source}: guidance.{key}={guidance[key]!r} is out of range "
                            f"({what})")
    return value


def _guidance_values(guidance: dict, source: str) -> dict[str, float | None]:
    """The numeric guidance fields in SI units (``*_deg`` names lose the suffix)."""
    values: dict[str, float | None] = {}
    for key, (convert, ok, what) in _GUIDANCE_FIELDS.items():
        if key not in guidance:
            raise AirframeError(f"{source}: guidance.{key} is missing ({what})")
        values[key.removesuffix("_deg")] = _field(guidance, key, convert, ok, what, source)
    for key, (convert, ok, what, default) in _OPTIONAL_FIELDS.items():
        values[key.removesuffix("_deg")] = (
            _field(guidance, key, convert, ok, what, source) if key in guidance else default)
    extra = set(guidance) - set(_GUIDANCE_FIELDS) - set(_OPTIONAL_FIELDS) - {"origin"}
    if extra:
        raise AirframeError(f"{source}: unknown field(s) guidance.{sorted(extra)}")
    return values


def _origin(origin: Any, source: str) -> dict[str, float]:
    """lat_deg / lon_deg of ``guidance.origin``, checked."""
    if not isinstance(origin, dict):
        raise AirframeError(f"{source}: guidance.origin is missing (lat_deg, lon_deg)")
    coords = {}
    for key, (lo, hi) in _ORIGIN_FIELDS.items():
        if key not in origin:
            raise AirframeError(f"{source}: guidance.origin.{key} is missing")
        coords[key] = _number(f"{source}: guidance.origin.{key}", origin[key])
        if not lo <= coords[key] <= hi:
            raise AirframeError(f"{source}: guidance.origin.{key}={origin[key]!r} is out of "
                                f"range [{lo}, {hi}]")
    return coords


def parse_airframe(doc: Any, source: str = "<airframe>") -> Airframe:
    """An :class:`Airframe` from a parsed YAML document; raises :class:`AirframeError`."""
    if not isinstance(doc, dict):
        raise AirframeError(f"{source}: an airframe file is a mapping with sections "
                            "'guidance' and 'jsbsim'")
    unknown = set(doc) - {"name", "description", "guidance", "jsbsim"}
    if unknown:
        raise AirframeError(f"{source}: unknown top-level field(s) {sorted(unknown)}")
    guidance = _section(doc, "guidance", source)
    values = _guidance_values(guidance, source)
    coords = _origin(guidance.get("origin"), source)
    jsb = _section(doc, "jsbsim", source) if "jsbsim" in doc else {}
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise AirframeError(f"{source}: name must be a non-empty string")
    return Airframe(name=name, cruise_speed=values["cruise_speed"],
                    bank_max=values["bank_max"], gamma_max=values["gamma_max"],
                    gamma_rate_max=values["gamma_rate_max"],
                    roll_time_constant=values["roll_time_constant"],
                    trim_altitude=values["trim_altitude"], origin_lat_deg=coords["lat_deg"],
                    origin_lon_deg=coords["lon_deg"], jsbsim=dict(jsb),
                    bank_rate_max=values["bank_rate_max"],
                    turn_rate_factor=values["turn_rate_factor"],
                    lag_h_factor=values["lag_h_factor"], turn_h_factor=values["turn_h_factor"],
                    climb_fraction=values["climb_fraction"],
                    join_radius_factor=values["join_radius_factor"],
                    join_lead_factor=values["join_lead_factor"],
                    join_drift_share=values["join_drift_share"],
                    gamma_filter_factor=values["gamma_filter_factor"],
                    wind_filter_time=values["wind_filter_time"],
                    altitude_h=values["altitude_h"],
                    loiter_trim_time=values["loiter_trim_time"],
                    loiter_trim_gain=values["loiter_trim_gain"],
                    loiter_trim_limit=values["loiter_trim_limit"],
                    bank_trim_time=values["bank_trim_time"],
                    bank_measurement_time=values["bank_measurement_time"],
                    carrot_line_damping=values["carrot_line_damping"],
                    loiter_lead_factor=values["loiter_lead_factor"])


def load_airframe(path: str | Path) -> Airframe:
    """Read and validate an airframe file; raises :class:`AirframeError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise AirframeError(f"cannot read airframe file {path}: {exc.strerror}") from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise AirframeError(f"{path}: not valid YAML ({exc})") from exc
    return replace(parse_airframe(doc, str(path)), path=path)


def find_airframe(name_or_file: str, folder: Path) -> Path:
    """The file of an airframe given by name (``folder/<name>.yaml``) or by path."""
    candidate = Path(name_or_file)
    if candidate.suffix in (".yaml", ".yml") or candidate.is_file():
        if not candidate.is_file():
            raise AirframeError(f"airframe file {candidate}: no such file")
        return candidate
    path = folder / f"{name_or_file}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in folder.glob("*.yaml"))
        raise AirframeError(f"unknown airframe {name_or_file!r}: no {path} (shipped: "
                            f"{', '.join(known) or 'none'})")
    return path

"""6-DOF plant: a JSBSim airframe flown by an inner-loop autopilot (ROS-free).

The guidance command is a setpoint, not a deflection: ``step(dt, bank_cmd,
gamma_rate_cmd)`` holds the commanded bank (paper sign: positive = left turn) and
flight-path-angle rate for ``dt`` seconds while the inner loop below runs at the JSBSim
rate (the airframe's ``rate_hz``, rounded up to a whole number of JSBSim frames per
step: 150 Hz for the 50 Hz guidance with ``rate_hz: 120``). Per JSBSim frame (docs/PLANT.md):

* bank hold: ``ail = trim + k_phi e_phi + ki_phi integral(e_phi - tau_i phi_dot) - k_p p``,
  the integral bounded to ``roll_integral_max`` of aileron (PX4's ``FW_RR_IMAX``) and
  driven by the error the airframe's designed first-order roll (``tau_i`` =
  ``roll_integral_lead``, Euler roll rate ``phi_dot``) does not explain, so a bank step's
  rise does not wind it up (docs/PLANT.md "Roll integrator");
* yaw damper / turn coordination: ``rud = trim + k_beta beta - k_r (r - g sin(phi) / V)``;
* flight path: ``gamma_c = integral(gamma_rate_c)`` clamped to the gamma bound and held
  (with its rate feed-forward) while the last elevator command is on the stop the change
  would push it further onto (ArduPilot TECS's height-demand hold; docs/PLANT.md);
  ``gamma_rate_des = gamma_rate_c + k_gamma (gamma_c - gamma)``; the pitch rate that
  gives it at the current bank
  ``q_des = g/V (cos(gamma)/cos(phi) - cos(theta) cos(phi)) + gamma_rate_des / cos(phi)
  + k_n d/dt(cos(gamma)/cos(phi))`` (the last term builds a roll-in's load factor with
  the roll; ``k_n`` optional, 0 = off) (clamped to ``q_max``);
  ``elev = trim - [k_q e_q + ki_q integral(e_q) + k_ff q_des]``;
* autothrottle: ``thr = trim + k_v e_V + ki_v integral(e_V) + k_climb sin(gamma_c)
  + k_turn (1/cos(phi) - 1)``.

Integrators stop while their surface is saturated (no wind-up; the roll integrator and the
flight-path setpoint only in the direction that would saturate the surface further, as
PX4's rate loops). JSBSim's
own steady wind (``atmosphere/wind-*``, switched on at t = 0 on the still-air trim) and
MIL-F-8785C Dryden turbulence (``atmosphere/turb-type`` 3,
``turbulence/milspec/severity``, seeded through ``atmosphere/randomseed``) are options.

Frames: JSBSim flies on the WGS-84 ellipsoid; positions are converted to local ENU about
the airframe's origin (``origin`` lat/lon at ``trim_altitude``) with ``pymap3d``
(geodetic2enu / enu2geodetic). Velocities come from JSBSim's NED ``velocities/v-*-fps``
(earth-relative), so ENU = (east, north, -down). The state the guidance sees,
``[x, y, z, psi, gamma]``, has psi = course (atan2 of the ground velocity) and gamma =
flight-path angle of the ground velocity, because the core's kinematic model is about the
velocity, not the body axes (sideslip and angle of attack are not in the model).

``jsbsim`` is imported when a plant is built, so the kinematic paths never need it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from liepc_guidance.core.airframe import Airframe, AirframeError
from sim_node.backend import Measurement
from sim_node.plant import GRAVITY

FT = 0.3048
"""Metres per foot."""
KT = 1852.0 / 3600.0
"""Metres per second per knot."""


class PlantError(RuntimeError):
    """The JSBSim plant cannot be built (missing model, failed trim)."""


@dataclass(frozen=True)
class InnerLoopGains:
    """Gains of the inner loop (see the module docstring; SI, radians, normalized surfaces)."""

    k_phi: float
    ki_phi: float
    k_p: float
    k_beta: float
    k_r: float
    k_gamma: float
    k_q: float
    ki_q: float
    k_ff: float
    q_max: float
    k_v: float
    ki_v: float
    k_climb: float
    k_turn: float
    k_n: float = 0.0
    """Load-factor feed-forward, rad of pitch per g (about the angle of attack one more g
    needs): ``q_des += k_n d(cos(gamma)/cos(phi))/dt``, so a roll-in builds its load factor
    with the roll instead of after the flight path has sagged. Optional (0 = off)."""
    roll_integral_max: float = 0.2
    """Largest aileron (normalized) the roll integral adds, PX4's ``FW_RR_IMAX`` default.
    Optional (0.2)."""
    roll_integral_lead: float = 0.0
    """tau_i, s: the roll integral integrates ``e_phi - tau_i phi_dot``, the bank error a
    first-order roll of time constant tau_i would not have. Optional (0 = the plain
    error)."""
    gamma_lead_max: float = 0.026
    """rad: the lead of the flight-path setpoint ``gamma_c`` over the flown gamma that
    may build while the elevator is on the stop the lead pushes it onto; beyond it
    ``gamma_c`` holds (anti-wind-up). The margin lets a gamma step's own pitch-rate
    kick through (f16: 0.08 s at the stop, 0.94 deg of lead). Optional (0.026 rad, 1.5 deg)."""

    @property
    def roll_integral_limit(self) -> float:
        """Bound of the roll integrator's state (rad s): ``roll_integral_max / ki_phi``."""
        return self.roll_integral_max / self.ki_phi if self.ki_phi > 0.0 else 0.0


@dataclass(frozen=True)
class JSBSimModel:
    """The ``jsbsim`` section of an airframe file, validated.

    Attributes:
        model: JSBSim aircraft name (``aircraft/<model>/<model>.xml`` under ``root``).
        root: JSBSim data root; None = the wheel's ``jsbsim.get_default_root_dir()``.
        rate_hz: lowest inner-loop / JSBSim rate, Hz.
        piston: piston engine (needs mixture and magnetos set at start-up).
        gains: the inner-loop gains.
        integral_limit: bound of the pitch and speed integrators' states (rad; m, x 100),
            anti-wind-up; the roll integrator's is ``InnerLoopGains.roll_integral_limit``.
    """

    model: str
    root: Path | None
    rate_hz: float
    piston: bool
    gains: InnerLoopGains
    integral_limit: float = 0.5

    @classmethod
    def from_airframe(cls, airframe: Airframe) -> JSBSimModel:
        """Read and check the airframe's raw ``jsbsim`` section (names the bad field)."""
        where = f"{airframe.path or airframe.name}: jsbsim"
        if airframe.kinematic_only:
            raise AirframeError(f"{airframe.path or airframe.name}: airframe {airframe.name!r} "
                                "has no jsbsim section (kinematic plant only)")
        raw = airframe.jsbsim
        extra = sorted(set(raw) - {"model", "root", "rate_hz", "piston", "gains"})
        if extra:
            raise AirframeError(f"{where}: unknown field(s) {extra}")
        model = raw.get("model")
        if not isinstance(model, str) or not model:
            raise AirframeError(f"{where}.model is missing (the JSBSim aircraft name)")
        rate = raw.get("rate_hz", 120.0)
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 10 <= rate <= 2000:
            raise AirframeError(f"{where}.rate_hz={rate!r}: needs a number in [10, 2000]")
        root = raw.get("root")
        if root is not None:
            root = Path(root)
            if not root.is_absolute() and airframe.path is not None:
                root = airframe.path.parent / root
        return cls(model=model, root=root, rate_hz=float(rate),
                   piston=bool(raw.get("piston", False)),
                   gains=_gains(raw.get("gains"), f"{where}.gains"))


_OPTIONAL_GAINS = {"k_n": 0.0, "roll_integral_max": 0.2, "roll_integral_lead": 0.0,
                   "gamma_lead_max": 0.026}
"""Gains an airframe file may leave out, with their defaults."""


def _gains(raw: Any, where: str) -> InnerLoopGains:
    """The ``gains`` mapping as :class:`InnerLoopGains`; AirframeError names the bad one."""
    if not isinstance(raw, dict):
        raise AirframeError(f"{where} is missing (a mapping)")
    names = list(InnerLoopGains.__dataclass_fields__)
    missing = [n for n in names if n not in raw and n not in _OPTIONAL_GAINS]
    if missing:
        raise AirframeError(f"{where}: missing {missing}")
    extra = sorted(set(raw) - set(names))
    if extra:
        raise AirframeError(f"{where}: unknown {extra}")
    values = {}
    for n in names:
        v = raw.get(n, _OPTIONAL_GAINS.get(n))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise AirframeError(f"{where}.{n}: needs a finite number, got {v!r}")
        values[n] = float(v)
    if values["q_max"] <= 0:
        raise AirframeError(f"{where}.q_max: must be > 0")
    if not 0.0 <= values["roll_integral_max"] <= 1.0:
        raise AirframeError(f"{where}.roll_integral_max: needs an aileron share in [0, 1], "
                            f"got {values['roll_integral_max']!r}")
    if not 0.0 <= values["roll_integral_lead"] <= 5.0:
        raise AirframeError(f"{where}.roll_integral_lead: needs a time in [0, 5] s, got "
                            f"{values['roll_integral_lead']!r}")
    if values["gamma_lead_max"] < 0.0:
        raise AirframeError(f"{where}.gamma_lead_max: needs an angle >= 0 rad, got "
                            f"{values['gamma_lead_max']!r}")
    return InnerLoopGains(**values)


@dataclass
class JSBSimParams:
    """Everything that configures a :class:`JSBSimPlant` (SI, radians).

    Attributes:
        airframe: the airframe (guidance part and raw JSBSim part).
        wind: steady wind (wx, wy) toward east / north, m/s (JSBSim's wind-east/-north).
        turbulence_severity: MIL-F-8785C probability-of-exceedance index 0..7 (0 = off;
            3 = moderate, 5 = severe, JSBSim's table).
        turbulence_wind20: wind speed at 20 ft above ground that scales the low-altitude
            turbulence, m/s.
        turbulence_seed: seed of JSBSim's turbulence noise.
        noise_position, noise_angle, noise_seed: measurement noise as in the kinematic
            plant (position in m; course, flight-path angle and attitude in rad).
    """

    airframe: Airframe
    wind: tuple[float, float] = (0.0, 0.0)
    turbulence_severity: int = 0
    turbulence_wind20: float = 7.5
    turbulence_seed: int = 0
    noise_position: float = 0.0
    noise_angle: float = 0.0
    noise_seed: int = 0
    model: JSBSimModel = field(init=False)

    def __post_init__(self) -> None:
        """Validate; the JSBSim section is parsed here so a bad file fails early."""
        if not 0 <= int(self.turbulence_severity) <= 7:
            raise ValueError(f"turbulence severity {self.turbulence_severity}: needs 0..7")
        if self.turbulence_wind20 < 0 or self.noise_position < 0 or self.noise_angle < 0:
            raise ValueError("turbulence wind and noise levels must be >= 0")
        self.wind = (float(self.wind[0]), float(self.wind[1]))
        self.model = JSBSimModel.from_airframe(self.airframe)

    def build(self, initial: np.ndarray) -> JSBSimPlant:
        """A trimmed plant at ``initial`` = [x, y, z, psi, gamma] (sim_node.backend)."""
        return JSBSimPlant(self, initial)


class EnuFrame:
    """Geodetic -> local ENU about a fixed origin: ``pymap3d.geodetic2enu``, origin kept.

    ``geodetic2enu`` converts the origin to ECEF, builds the WGS-84 ellipsoid twice and
    takes the origin's sines and cosines again on every call, all as numpy scalars (~1 us
    per operation). Here the origin's part is computed once with pymap3d and the point's
    part is pymap3d's ``geodetic2ecef`` + ``uvw2enu`` written out in plain floats, term by
    term in the same order: ``math.radians``/``cos``/``sin`` are the same C functions as
    numpy's float64 ones (libm; ``x * (pi / 180)``), only ``hypot`` is taken from numpy
    (libm's; ``math.hypot`` rounds differently in ~0.2 % of the cases), so the result is
    the same floats (``test_the_enu_frame_is_geodetic2enu_bit_for_bit``).
    """

    def __init__(self, pymap3d: Any, lat0: float, lon0: float, h0: float) -> None:
        ell = pymap3d.Ellipsoid.from_name("wgs84")
        x0, y0, z0 = pymap3d.ecef.geodetic2ecef(lat0, lon0, h0, ell)
        self._x0, self._y0, self._z0 = float(x0), float(y0), float(z0)
        lat, lon = np.radians(lat0), np.radians(lon0)
        self._clat, self._slat = float(np.cos(lat)), float(np.sin(lat))
        self._clon, self._slon = float(np.cos(lon)), float(np.sin(lon))
        # geodetic2ecef's ellipsoid terms, the same expressions on the same floats
        self._a, self._b = ell.semimajor_axis, ell.semiminor_axis
        self._a2 = ell.semimajor_axis**2
        self._b2_a2 = (ell.semiminor_axis / ell.semimajor_axis) ** 2
        self._hypot = np.hypot

    def from_geodetic(self, lat: float, lon: float, h: float) -> tuple[float, float, float]:
        """(east, north, up) of ``lat``/``lon`` (deg) and ``h`` (m above the ellipsoid), m."""
        lat, lon = math.radians(lat), math.radians(lon)
        clat, slat = math.cos(lat), math.sin(lat)
        # pymap3d.ecef.geodetic2ecef: prime-vertical radius of curvature, then ECEF
        n_ = self._a2 / float(self._hypot(self._a * clat, self._b * slat))
        x = (n_ + h) * clat * math.cos(lon)
        y = (n_ + h) * clat * math.sin(lon)
        z = (n_ * self._b2_a2 + h) * slat
        u, v, w = x - self._x0, y - self._y0, z - self._z0
        # pymap3d.ecef.uvw2enu, term by term
        t = self._clon * u + self._slon * v
        east = -self._slon * u + self._clon * v
        up = self._clat * t + self._slat * w
        north = -self._slat * t + self._clat * w
        return east, north, up


class _Props:
    """Cached JSBSim property nodes (a string look-up per access costs more than the FDM)."""

    READ = {
        "phi": "attitude/phi-rad", "theta": "attitude/theta-rad", "psi": "attitude/psi-rad",
        "p": "velocities/p-rad_sec", "q": "velocities/q-rad_sec", "r": "velocities/r-rad_sec",
        "beta": "aero/beta-rad", "vt": "velocities/vtrue-fps",
        "vn": "velocities/v-north-fps", "ve": "velocities/v-east-fps",
        "vd": "velocities/v-down-fps", "lat": "position/lat-geod-deg",
        "lon": "position/long-gc-deg", "alt": "position/geod-alt-ft",
    }
    WRITE = {"ail": "fcs/aileron-cmd-norm", "elev": "fcs/elevator-cmd-norm",
             "rud": "fcs/rudder-cmd-norm", "thr": "fcs/throttle-cmd-norm"}

    def __init__(self, fdm: Any) -> None:
        pm = fdm.get_property_manager()
        self.get = {k: pm.get_node(v, True).get_double_value for k, v in self.READ.items()}
        self.set = {k: pm.get_node(v, True).set_double_value for k, v in self.WRITE.items()}


def _load_factor_rate(phi: float, gamma: float, cphi: float, phi_dot: float) -> float:
    """d/dt of the level-turn load factor cos(gamma)/cos(phi) from the Euler roll rate, 1/s.

    The angle of attack a load factor needs is built by pitching faster than the flight
    path turns; this is that extra pitch rate per rad-per-g (gain ``k_n``). ``phi_dot``:
    the Euler roll rate ``p + tan(theta) (q sin(phi) + r cos(phi))``, rad/s.
    """
    return math.cos(gamma) * math.sin(phi) / (cphi * cphi) * phi_dot


class JSBSimPlant:
    """A trimmed JSBSim airframe behind the kinematic plant's interface (sim_node.backend).

    ``state`` = [x, y, z, course, flight-path angle, bank (paper sign)] (true, ENU);
    ``t`` simulated seconds.
    """

    def __init__(self, params: JSBSimParams, initial: np.ndarray) -> None:
        """Load the model, place it at ``initial`` = [x, y, z, psi, gamma], trim it."""
        try:  # lazily: only the 6-DOF plant needs these wheels
            import jsbsim
            import pymap3d
        except ImportError as exc:
            raise PlantError(f"plant jsbsim needs the {exc.name} package (pip install "
                             "jsbsim==1.3.3 pymap3d; versions in requirements.txt)") from exc

        self.params = params
        self.airframe = a = params.airframe
        self.model = m = params.model
        self._enu = EnuFrame(pymap3d, a.origin_lat_deg, a.origin_lon_deg, a.trim_altitude)
        self._map3d = pymap3d
        initial = np.asarray(initial, dtype=float)
        root = m.root or Path(jsbsim.get_default_root_dir())
        xml = root / "aircraft" / m.model / f"{m.model}.xml"
        if not xml.is_file():
            raise PlantError(f"airframe {a.name}: JSBSim model {m.model!r} not found ({xml} "
                             f"does not exist; models are the folders of {root / 'aircraft'})")
        os.environ.setdefault("JSBSIM_DEBUG", "0")  # no start-up banner on stdout
        fdm = jsbsim.FGFDMExec(str(root), None)
        fdm.set_debug_level(0)
        if not fdm.load_model(m.model):
            raise PlantError(f"airframe {a.name}: JSBSim could not load model {m.model!r} "
                             f"from {xml}")
        # The model's own <output> elements (c172x has one) would write a CSV: point them at
        # the null device and disable them (disabling before load_model makes JSBSim
        # complain on stdout instead).
        for n in range(8):
            if not fdm.set_output_filename(n, os.devnull):
                break
        fdm.disable_output()
        self._fdm = fdm
        self._props = _Props(fdm)
        self._rng = np.random.default_rng(params.noise_seed)
        self._frame_dt = 1.0 / m.rate_hz
        fdm.set_dt(self._frame_dt)
        self._place(initial)
        self._trim(initial)
        self.t = 0.0
        self._reset_loop(initial[4])
        self.state = np.zeros(6)
        self._update_state()

    # -- start-up -----------------------------------------------------------------------------
    def _place(self, initial: np.ndarray) -> None:
        a, p, fdm = self.airframe, self.params, self._fdm
        lat, lon, alt = self._map3d.enu2geodetic(
            float(initial[0]), float(initial[1]), float(initial[2]),
            a.origin_lat_deg, a.origin_lon_deg, a.trim_altitude)
        fdm["ic/lat-geod-deg"] = float(lat)
        fdm["ic/long-gc-deg"] = float(lon)
        fdm["ic/vt-kts"] = a.cruise_speed / KT
        fdm["ic/psi-true-deg"] = 90.0 - math.degrees(float(initial[3]))
        fdm["ic/gamma-deg"] = math.degrees(float(initial[4]))
        if p.turbulence_severity > 0:
            fdm["atmosphere/randomseed"] = int(p.turbulence_seed)
            fdm["atmosphere/turb-type"] = 3  # MIL-F-8785C Dryden ("Milspec")
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = (
                p.turbulence_wind20 / FT)
            fdm["atmosphere/turbulence/milspec/severity"] = int(p.turbulence_severity)
        # ic/h-sl-ft lands ~5 mm off the WGS-84 geodetic altitude ENU is about (JSBSim's
        # geocentric/geodetic conversion); a second run_ic to correct it would make the
        # model's output elements complain on stdout, and 5 mm does not matter here.
        fdm["ic/h-sl-ft"] = float(alt) / FT
        if not fdm.run_ic():
            raise PlantError(f"airframe {a.name}: JSBSim rejected the initial conditions")
        fdm["propulsion/set-running"] = -1
        if self.model.piston:
            fdm["fcs/mixture-cmd-norm"] = 1.0
            fdm["propulsion/magneto_cmd"] = 3

    def _trim(self, initial: np.ndarray) -> None:
        a, fdm = self.airframe, self._fdm
        try:
            fdm["simulation/do_simple_trim"] = 1
        except Exception as exc:
            raise PlantError(
                f"airframe {a.name}: JSBSim trim failed at V={a.cruise_speed:g} m/s, altitude "
                f"{a.trim_altitude + float(initial[2]):g} m, gamma "
                f"{math.degrees(float(initial[4])):.2f} deg ({exc}): choose a cruise_speed and "
                "trim_altitude the model flies level (docs/PLANT.md)") from exc
        self.trim = {k: fdm[v] for k, v in _Props.WRITE.items()}
        """Trimmed normalized commands (aileron, elevator, rudder, throttle): loop offsets."""
        # The steady wind starts now, on the still-air trim: JSBSim's full trim fails in a
        # crosswind, and run_ic resets atmosphere/wind-*. The air mass then carries the
        # aircraft along (a transient of a few seconds while it weathervanes).
        fdm["atmosphere/wind-east-fps"] = self.params.wind[0] / FT
        fdm["atmosphere/wind-north-fps"] = self.params.wind[1] / FT

    def _reset_loop(self, gamma0: float) -> None:
        self._i_phi = self._i_q = self._i_v = 0.0
        self._gamma_c = float(gamma0)
        self._elev = 0.0  # the last elevator command (unclamped): off its stops at trim

    # -- the inner loop -----------------------------------------------------------------------
    def _frames(self, n: int, phi_c: float, gamma_rate_c: float) -> None:
        """``n`` JSBSim frames of the inner loop with setpoints phi_c (JSBSim sign), gamma rate.

        The hot loop of the plant (three frames per 50 Hz step; issue 17): gains, trims,
        limits and property nodes are bound to locals once per step, the integrators live
        in locals across the frames, and ``min(max(x, lo), hi)`` is written as the
        comparisons the builtins make (``max(x, lo)`` is ``lo if x < lo else x``,
        ``min(y, hi)`` is ``hi if y > hi else y``: the same result for every float, NaN and
        signed zeros included). The arithmetic is the documented loop's, term for term in
        the same order: the same floats as one call per frame (the values read between
        two ``run()`` do not depend on the order they are read in).
        """
        g, k, a, h = GRAVITY, self.model.gains, self.airframe, self._frame_dt
        get, put, trim = self._props.get, self._props.set, self.trim
        phi_of, theta_of, vt_of = get["phi"], get["theta"], get["vt"]
        vn_of, ve_of, vd_of = get["vn"], get["ve"], get["vd"]
        p_of, q_of, r_of, beta_of = get["p"], get["q"], get["r"], get["beta"]
        ail_to, rud_to, elev_to, thr_to = put["ail"], put["rud"], put["elev"], put["thr"]
        ail_0, rud_0, elev_0, thr_0 = trim["ail"], trim["rud"], trim["elev"], trim["thr"]
        k_phi, ki_phi, k_p, k_beta, k_r = k.k_phi, k.ki_phi, k.k_p, k.k_beta, k.k_r
        k_gamma, k_q, ki_q, k_ff, k_n = k.k_gamma, k.k_q, k.ki_q, k.k_ff, k.k_n
        k_v, ki_v, k_climb, k_turn = k.k_v, k.ki_v, k.k_climb, k.k_turn
        q_max, neg_q_max = k.q_max, -k.q_max
        lim = self.model.integral_limit
        neg_lim, v_lim, neg_v_lim = -lim, 100.0 * lim, -100.0 * lim
        r_lim, tau_i = k.roll_integral_limit, k.roll_integral_lead
        neg_r_lim, tan = -r_lim, math.tan
        gamma_max, lead_max = a.gamma_max, k.gamma_lead_max
        neg_gamma_max, cruise = -gamma_max, a.cruise_speed
        cos, sin, atan2, hypot = math.cos, math.sin, math.atan2, math.hypot
        run = self._fdm.run
        gamma_step = gamma_rate_c * h
        i_phi, i_q, i_v, gamma_c = self._i_phi, self._i_q, self._i_v, self._gamma_c
        elev = self._elev
        try:
            for _ in range(n):
                phi, theta = phi_of(), theta_of()
                v = vt_of() * FT
                v = 1.0 if v < 1.0 else v
                vn, ve, vd = vn_of(), ve_of(), vd_of()
                gamma = atan2(-vd, hypot(vn, ve))
                cphi = cos(phi)
                cphi = 0.2 if cphi < 0.2 else cphi  # the loops are for |phi| < ~78 deg
                p, q, r = p_of(), q_of(), r_of()
                # roll: bank hold
                e_phi = phi_c - phi
                ail = ail_0 + k_phi * e_phi + ki_phi * i_phi - k_p * p
                # Euler roll rate, for the roll integral's lead and the load-factor rate
                phi_dot = (p + tan(theta) * (q * sin(phi) + r * cos(phi))
                           if tau_i or k_n else 0.0)
                # the error a first-order roll of tau_i would not have (none in its rise)
                drive = e_phi - tau_i * phi_dot if tau_i else e_phi
                # integrate unless it drives a saturated aileron further (PX4's rate loops)
                if (ail < 1.0 or drive < 0.0) and (ail > -1.0 or drive > 0.0):
                    x = i_phi + drive * h
                    x = neg_r_lim if x < neg_r_lim else x
                    i_phi = r_lim if x > r_lim else x
                # yaw: damper about the coordinated-turn yaw rate, and sideslip
                rud = rud_0 + k_beta * beta_of() - k_r * (r - g * sin(phi) / v)
                # pitch: flight-path-angle rate at the current bank, gamma bound on the command;
                # the setpoint holds once it leads the flown gamma by lead_max while the
                # elevator (last frame) is on the stop its change pushes it onto (no wind-up)
                lead = gamma_c - gamma
                if ((elev > -1.0 or gamma_step <= 0.0 or lead < lead_max)
                        and (elev < 1.0 or gamma_step >= 0.0 or -lead < lead_max)):
                    x = gamma_c + gamma_step
                    x = neg_gamma_max if x < neg_gamma_max else x
                    gamma_c = gamma_max if x > gamma_max else x
                    rate_ff = gamma_rate_c if -gamma_max < gamma_c < gamma_max else 0.0
                else:
                    rate_ff = 0.0
                rate_des = rate_ff + k_gamma * (gamma_c - gamma)
                q_des = (g / v * (cos(gamma) / cphi - cos(theta) * cphi) + rate_des / cphi
                         + (k_n * _load_factor_rate(phi, gamma, cphi, phi_dot)
                            if k_n else 0.0))
                q_des = neg_q_max if q_des < neg_q_max else q_des
                q_des = q_max if q_des > q_max else q_des
                e_q = q_des - q
                elev = elev_0 - (k_q * e_q + ki_q * i_q + k_ff * q_des)
                if -1.0 < elev < 1.0:
                    x = i_q + e_q * h
                    x = neg_lim if x < neg_lim else x
                    i_q = lim if x > lim else x
                # autothrottle with climb and turn feed-forward
                e_v = cruise - v
                thr = (thr_0 + k_v * e_v + ki_v * i_v + k_climb * sin(gamma_c)
                       + k_turn * (1.0 / cphi - 1.0))
                if 0.0 < thr < 1.0:
                    x = i_v + e_v * h
                    x = neg_v_lim if x < neg_v_lim else x
                    i_v = v_lim if x > v_lim else x
                x = -1.0 if ail < -1.0 else ail
                ail_to(1.0 if x > 1.0 else x)
                x = -1.0 if rud < -1.0 else rud
                rud_to(1.0 if x > 1.0 else x)
                x = -1.0 if elev < -1.0 else elev
                elev_to(1.0 if x > 1.0 else x)
                x = 0.0 if thr < 0.0 else thr
                thr_to(1.0 if x > 1.0 else x)
                if not run():
                    raise PlantError(f"airframe {a.name}: JSBSim stopped at t={self.t:.3f} s")
        finally:
            self._i_phi, self._i_q, self._i_v, self._gamma_c = i_phi, i_q, i_v, gamma_c
            self._elev = elev

    def step(self, dt: float, bank_cmd: float, gamma_rate_cmd: float) -> np.ndarray:
        """Hold the setpoints for ``dt`` s (whole JSBSim frames); return the true 5-state."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"plant step needs a finite dt > 0, got {dt}")
        a = self.airframe
        n = max(1, math.ceil(dt * self.model.rate_hz - 1e-9))
        if abs(dt / n - self._frame_dt) > 1e-12:
            self._frame_dt = dt / n
            self._fdm.set_dt(self._frame_dt)
        bank = min(max(bank_cmd, -a.bank_max), a.bank_max) if math.isfinite(bank_cmd) else 0.0
        rate = gamma_rate_cmd if math.isfinite(gamma_rate_cmd) else 0.0
        rate = min(max(rate, -a.gamma_rate_max), a.gamma_rate_max)
        self._frames(n, -bank, rate)  # paper sign (left turn +) -> JSBSim phi (right wing down +)
        self.t += dt
        self._update_state()
        return self.state[:5].copy()

    # -- outputs ------------------------------------------------------------------------------
    def _update_state(self) -> None:
        get = self._props.get
        e, n, u = self._enu.from_geodetic(get["lat"](), get["lon"](), get["alt"]() * FT)
        # the ground velocity as floats (ENU = east, north, -down), read once per step
        self._velocity = ve, vn, vu = get["ve"]() * FT, get["vn"]() * FT, -get["vd"]() * FT
        self.state[:] = (e, n, u, math.atan2(vn, ve), math.atan2(vu, math.hypot(ve, vn)),
                         -get["phi"]())

    @property
    def bank(self) -> float:
        """True bank angle, rad (paper sign: positive = left wing down)."""
        return float(self.state[5])

    @property
    def airspeed(self) -> float:
        """True airspeed, m/s."""
        return self._props.get["vt"]() * FT

    def ground_velocity(self) -> np.ndarray:
        """True earth-relative velocity (east, north, up), m/s (of the last frame run)."""
        return np.array(self._velocity)

    def attitude(self) -> tuple[float, float, float]:
        """True (roll, pitch, yaw) of base_link (FLU) in map (ENU), REP-103, rad."""
        get = self._props.get
        return get["phi"](), -get["theta"](), math.pi / 2 - get["psi"]()

    def measure(self) -> np.ndarray:
        """Measured [x, y, z, course, gamma]: the true state plus the configured noise."""
        return self.measurement().state

    def measurement(self) -> Measurement:
        """Measured position, velocity (course and flight-path angle noisy) and attitude."""
        p = self.params
        if not (p.noise_position > 0 or p.noise_angle > 0):
            # the truth: state[3:5] are the course and flight-path angle of the velocity
            return Measurement(state=self.state[:5].copy(), attitude=self.attitude(),
                               velocity=np.array(self._velocity))
        pos = self.state[:3].copy()
        vel = self.ground_velocity()
        roll, pitch, yaw = self.attitude()
        if p.noise_position > 0:
            pos += self._rng.normal(0.0, p.noise_position, 3)
        if p.noise_angle > 0:
            d_course, d_gamma, d_roll, d_pitch, d_yaw = self._rng.normal(0.0, p.noise_angle, 5)
            speed = float(np.linalg.norm(vel))
            course = math.atan2(vel[1], vel[0]) + d_course
            gamma = math.atan2(vel[2], math.hypot(vel[0], vel[1])) + d_gamma
            vel = speed * np.array([math.cos(gamma) * math.cos(course),
                                    math.cos(gamma) * math.sin(course), math.sin(gamma)])
            roll, pitch, yaw = roll + d_roll, pitch + d_pitch, yaw + d_yaw
        state = np.array([*pos, math.atan2(vel[1], vel[0]),
                          math.atan2(vel[2], math.hypot(vel[0], vel[1]))])
        return Measurement(state=state, attitude=(roll, pitch, yaw), velocity=vel)

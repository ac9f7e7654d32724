"""The tuner's search space: the searched parameters, candidates and their configs.

A candidate is a dict of parameter values (:data:`DIMS`); :func:`config_for` turns it into
the guidance configuration it is flown with, :func:`node_parameters` into guidance_node
parameters and :func:`candidate_from_params` back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liepc_guidance.core.controller import AdaptiveStep, Weights, paper_weights
from liepc_guidance.core.types import FlyableParams, GuidanceConfig


@dataclass(frozen=True)
class Dim:
    """One searched parameter: range (log-scaled if ``log``) and what it is."""

    name: str
    low: float
    high: float
    log: bool
    doc: str
    models: tuple[str, ...] = ("planar", "3d")

    def from_unit(self, u: float) -> float:
        """Value at position ``u`` in [0, 1] of the range."""
        u = min(max(u, 0.0), 1.0)
        if self.log:
            return float(math.exp(math.log(self.low) + u * math.log(self.high / self.low)))
        return float(self.low + u * (self.high - self.low))

    def to_unit(self, value: float) -> float:
        """Position of ``value`` in the range, clipped to [0, 1]."""
        value = min(max(value, self.low), self.high)
        if self.log:
            return math.log(value / self.low) / math.log(self.high / self.low)
        return (value - self.low) / (self.high - self.low)


DIMS: dict[str, Dim] = {d.name: d for d in (
    Dim("h", 0.1, 2.0, True, "prediction interval at the start of waypoint legs, s"),
    Dim("loiter_h", 0.2, 3.0, True, "prediction interval at the start of loiter legs, s "
        "(GuidanceConfig.loiter_h; written as loiter_h)"),
    Dim("c_psi", 0.001, 10.0, True, "heading weight coefficient c in Q_psi = c h^2"),
    Dim("c_gamma", 0.001, 10.0, True, "flight-path weight coefficient in Q_gamma = c h^2",
        ("3d",)),
    Dim("q_z", 0.01, 100.0, True, "altitude weight coefficient (Q_z = q_z / |e_z|)", ("3d",)),
    Dim("r_bank", 0.01, 100.0, True, "R entry of tan(bank)"),
    Dim("r_gamma", 0.01, 100.0, True, "R entry of the flight-path-angle rate", ("3d",)),
    Dim("alpha_initial", 1e-7, 1e-1, True, "adaptive-h step size, first switch_time s"),
    Dim("alpha_final", 1e-8, 1e-2, True, "adaptive-h step size afterwards"),
    Dim("h_min", 0.05, 1.0, True, "lower bound of the adaptive h, s"),
    Dim("h_max", 0.5, 3.0, True, "upper bound of the adaptive h, s"),
    Dim("adaptive_max_change", 1e-4, 0.05, True, "largest change of h per update, s"),
)}

ADAPTIVE_DIMS = ("alpha_initial", "alpha_final", "h_min", "h_max", "adaptive_max_change")


def default_dims(model: str, adaptive: str) -> list[str]:
    """Parameters searched when the user does not say (``--params``)."""
    names = ["h", "c_psi", "r_bank"] + (["c_gamma"] if model == "3d" else [])
    return names + (list(ADAPTIVE_DIMS) if adaptive != "off" else [])


def paper_candidate(model: str) -> dict:
    """The paper's parameters as a candidate (h = 0.5 s everywhere, eq. 30 / 51 weights)."""
    w = paper_weights(model)
    a = AdaptiveStep()
    cand = {"h": 0.5, "loiter_h": 0.5, "c_psi": w.q_coeff[-2 if model == "3d" else -1],
            "r_bank": w.r_diag[0], "alpha_initial": a.alpha_initial,
            "alpha_final": a.alpha_final, "h_min": a.h_min, "h_max": a.h_max,
            "adaptive_max_change": a.max_change}
    if model == "3d":
        cand.update(c_gamma=w.q_coeff[4], q_z=w.q_coeff[2], r_gamma=w.r_diag[1])
    return cand


def config_for(cand: dict, model: str, wind_estimation: bool) -> GuidanceConfig:
    """The guidance configuration of a candidate (everything else: project defaults)."""
    if model == "3d":
        weights = Weights(q_coeff=(1.0, 1.0, cand["q_z"], cand["c_psi"], cand["c_gamma"]),
                          q_h_power=(0.0, 0.0, 0.0, 2.0, 2.0),
                          q_error_power=(0.0, 0.0, 1.0, 0.0, 0.0),
                          r_diag=(cand["r_bank"], cand["r_gamma"]))
    else:
        weights = Weights(q_coeff=(1.0, 1.0, cand["c_psi"]), q_h_power=(0.0, 0.0, 2.0),
                          r_diag=(cand["r_bank"],))
    h_min, h_max = sorted((cand["h_min"], cand["h_max"]))
    adaptive = AdaptiveStep(enabled=bool(cand.get("adaptive", False)),
                            alpha_initial=cand["alpha_initial"],
                            alpha_final=cand["alpha_final"], h_min=h_min, h_max=h_max,
                            max_change=cand["adaptive_max_change"])
    return GuidanceConfig(model=model, law="liepc", weights=weights,
                          h=min(max(cand["h"], h_min), h_max),
                          loiter_h=min(max(cand["loiter_h"], h_min), h_max),
                          adaptive=adaptive, wind_estimation=wind_estimation,
                          # The tuner searches the law's own parameters (TUNING.md was
                          # measured so); issue 13's flyable features stay off here.
                          flyable=FlyableParams.off())


def normalise(cand: dict) -> dict:
    """The candidate as the node will fly it: h_min <= h_max and both h inside them."""
    out = dict(cand)
    out["h_min"], out["h_max"] = sorted((cand["h_min"], cand["h_max"]))
    for key in ("h", "loiter_h"):
        out[key] = min(max(cand[key], out["h_min"]), out["h_max"])
    return out


STANDARD_POWERS = {"3d": ((0.0, 0.0, 0.0, 2.0, 2.0), (0.0, 0.0, 1.0, 0.0, 0.0)),
                   "planar": ((0.0, 0.0, 2.0), (0.0, 0.0, 0.0))}


def candidate_from_params(params: dict, model: str) -> dict:
    """A candidate from ``guidance_node`` parameters (a params file's ros__parameters).

    Missing values are the paper's. Raises ValueError when the weights are not of the
    form the tuner searches (Q_xy = 1 and the paper's powers of h and |e|).
    """
    cand = paper_candidate(model)
    for key in ("h", "alpha_initial", "alpha_final", "h_min", "h_max",
                "adaptive_max_change", "loiter_h"):
        if params.get(key) is not None:
            cand[key] = float(params[key])
    if "loiter_h" not in params:
        cand["loiter_h"] = GuidanceConfig().loiter_h or cand["h"]
    cand["adaptive"] = bool(params.get("adaptive", False))
    q, r = params.get("q_coeff"), params.get("r_diag")
    if q:
        n, m = (5, 2) if model == "3d" else (3, 1)
        powers, errors = STANDARD_POWERS[model]
        given_p = tuple(float(v) for v in params.get("q_h_power") or powers)
        given_e = tuple(float(v) for v in params.get("q_error_power") or (0.0,) * n)
        if len(q) != n or len(r or [1.0] * m) != m:
            raise ValueError(f"q_coeff/r_diag sizes do not match the {model} model")
        if tuple(q[:2]) != (1.0, 1.0) or given_p != powers or given_e != errors:
            raise ValueError("weights must have Q_x = Q_y = 1 and the paper's powers of h "
                             f"and |e| ({powers}, {errors}) to be evaluated")
        cand["c_psi"] = float(q[3] if model == "3d" else q[2])
        if model == "3d":
            cand["q_z"], cand["c_gamma"] = float(q[2]), float(q[4])
        r = [float(v) for v in (r or [1.0] * m)]
        cand["r_bank"] = r[0]
        if model == "3d":
            cand["r_gamma"] = r[1]
    return cand


def node_parameters(cand: dict, model: str, adaptive: bool, wind_estimation: bool,
                    include_loiter_h: bool) -> dict:
    """``guidance_node`` parameters (names of config/guidance.yaml) of a candidate."""
    cfg = config_for(cand, model, wind_estimation)
    w = cfg.weights
    params = {
        "model": model, "controller": "liepc", "h": round(cfg.h, 6), "adaptive": adaptive,
        "alpha_initial": float(f"{cfg.adaptive.alpha_initial:.6g}"),
        "alpha_final": float(f"{cfg.adaptive.alpha_final:.6g}"),
        "h_min": round(cfg.adaptive.h_min, 6), "h_max": round(cfg.adaptive.h_max, 6),
        "adaptive_max_change": float(f"{cfg.adaptive.max_change:.6g}"),
        "q_coeff": [float(f"{v:.6g}") for v in w.q_coeff],
        "q_h_power": [float(v) for v in w.q_h_power],
        "q_error_power": [float(v) for v in w.q_error_power],
        "r_diag": [float(f"{v:.6g}") for v in w.r_diag],
        "wind_estimation": wind_estimation,
    }
    if include_loiter_h:
        params["loiter_h"] = round(cfg.loiter_h, 6)
    return params

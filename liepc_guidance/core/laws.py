"""The guidance laws behind one interface (:class:`~liepc_guidance.core.types.GuidanceLaw`).

:class:`LiePCLaw` is Lu's Lie-derivative predictive controller as a guidance law for the
planar or the 3-D model; the baselines are :class:`~liepc_guidance.core.l1.L1Law` and
:class:`~liepc_guidance.core.npfg.NPFGLaw`. :func:`make_law` builds the configured one
(``GuidanceConfig.law``). The mission sequencer that drives them is
:class:`~liepc_guidance.core.guidance.Guidance`.
"""

from __future__ import annotations

from liepc_guidance.core.altitude import level_rate
from liepc_guidance.core.controller import (
    AdaptiveStep,
    LiePredictiveController,
    paper_weights,
)
from liepc_guidance.core.l1 import L1Law
from liepc_guidance.core.lookahead import CarrotDistance
from liepc_guidance.core.models import make_model
from liepc_guidance.core.npfg import NPFGLaw
from liepc_guidance.core.references import RefSample
from liepc_guidance.core.switching import SwitchParams
from liepc_guidance.core.types import LAWS, AircraftState, GuidanceConfig, GuidanceLaw, Target


class LiePCLaw:
    """Lu's predictive controller as a guidance law for either model."""

    def __init__(self, config: GuidanceConfig) -> None:
        """Build model and controller from ``config``."""
        self.model = make_model(config.model, config.params)
        weights = config.weights or paper_weights(config.model)
        self.controller = LiePredictiveController(
            self.model, weights, h=config.h, adaptive=AdaptiveStep(**vars(config.adaptive)),
            feedforward=config.flyable.feedforward, altitude_h=config.flyable.altitude_h)
        self._psi_index = list(self.model.state_names).index("psi")
        index = [int(i) for i in self.model.reference_index]
        self._index = None if index == list(range(5)) else index  # None: all of full
        self._carrot = CarrotDistance(self.controller.weights, self._psi_index)
        self._leg_h = config.h
        self._adaptive_enabled = config.adaptive.enabled
        self._two_controls = self.model.m == 2
        self.level_time = config.level_time

    @property
    def h(self) -> float:
        """Prediction interval in use, s."""
        return self.controller.h

    @property
    def altitude_h(self) -> float:
        """Prediction interval of the altitude channel, s (``FlyableParams.altitude_h``)."""
        return self.controller.altitude_interval

    def reset(self, t: float, h: float) -> None:
        """Restart the adaptive-step schedule with prediction interval ``h``."""
        self.controller.reset(t, h)
        self.controller.hold_altitude(None)
        self._leg_h = h

    def predict_over(self, scale: float) -> float:
        """Predict the lateral loop over ``scale`` times the leg's h; the scale in effect.

        The altitude loop keeps the leg's h (held while ``scale`` is not 1). With an
        adaptive h, which is the rule's own, nothing changes and the scale is 1 (the carrot
        legs' h factor, ``core.lookahead.CarrotHorizon``).
        """
        if self.controller.adaptive.enabled:
            return 1.0
        self.controller.h = self._leg_h * scale
        self.controller.hold_altitude(None if scale == 1.0 else self._leg_h)
        return scale

    def lookahead(self, dt: float, gain: float, damping: float, scale: float = 1.0) -> float:
        """Carrot distance (m) for a step gain ``gain`` and a damping (``core.lookahead``).

        ``scale``: the law predicts over that many times the leg's h (as set by
        :meth:`predict_over`, whose answer it is), the carrot chosen at the leg's
        (``carrot_lookahead``). A query: the controller is left as it is.
        """
        p = self.model.params
        return self._carrot.distance(self.h, scale, p.speed, p.gravity, dt, gain, damping)

    def switch_params(self, params: SwitchParams, ground_speed: float) -> SwitchParams:
        """The mission's switching, unchanged."""
        return params

    def control(self, t: float, state: AircraftState, target: Target, ref: RefSample,
                dt: float, adaptive: bool) -> list[float]:
        """u = [tan phi, gamma rate] from the predictive law."""
        self.controller.adaptive.enabled = adaptive
        full = state.values()
        x = full if self._index is None else [full[i] for i in self._index]
        u = self.controller.command(t, x, ref, dt)
        if self._two_controls:
            return u
        return [u[0], level_rate(full[4], self.model.params, self.level_time)]


def make_law(config: GuidanceConfig) -> GuidanceLaw:
    """Build the configured guidance law."""
    if config.law == "liepc":
        return LiePCLaw(config)
    if config.law == "l1":
        return L1Law(config)
    if config.law == "npfg":
        return NPFGLaw(config)
    raise ValueError(f"unknown guidance law {config.law!r}; expected one of {LAWS}")

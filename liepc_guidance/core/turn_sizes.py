"""How wide the guidance's turns are: the estimated wind and the airframe's roll lag.

:class:`TurnSizes` answers, for one guidance, the ground turn radius (R_min downwind in the
estimated wind), the radius of its planned turns, the curvature ramps of planned turns and
route fillets, and the route legs' parameters (:class:`RouteParams`): with a roll lag the
turns are wider and ramped (issue 13), with the virtual roll lag of an instant-roll
aircraft (``FlyableParams.command_lag``, core/bank_command.py) they are not. The
mission sequencer that asks is :class:`~liepc_guidance.core.guidance.Guidance`.
"""

from __future__ import annotations

import math

from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.route_geometry import RouteParams
from liepc_guidance.core.turnaround import TURN_RADIUS_FACTOR
from liepc_guidance.core.types import FlyableParams

SWITCH_LEAD_TAUS = 3.0
"""The switcher's lag lead, in roll time constants of ground speed (the bank reaches 95 %
of a step in 3 tau; measured: 1 or 2 tau overshoot more); the route check's too."""


class TurnSizes:
    """The turn sizes of one guidance (its ``params`` carry the wind estimate)."""

    def __init__(self, params: ModelParams, fly: FlyableParams, bank_lag: float,
                 shaping: bool) -> None:
        """Sizes from the guidance's own ``params`` (the wind estimate is written into them).

        ``fly``: its flyable extras; ``bank_lag``: the roll time constant flown, s;
        ``shaping``: True if that lag is the virtual one (``command_lag``).
        """
        self.params, self._fly, self._lag, self._shaping = params, fly, bank_lag, shaping

    def ground_turn_radius(self) -> float:
        """R_min over the ground in the estimated wind (downwind, the widest), m."""
        p = self.params
        return p.min_turn_radius * ((p.speed + math.hypot(*p.wind)) / p.speed) ** 2

    def turn_radius(self) -> float:
        """Radius of planned turns (turn-arounds, approach arcs), m.

        With a roll lag ``TURN_RADIUS_FACTOR`` ground turn radii widened by the route
        fillets' lag margin (``lag_radius_factor`` against the route's own 1.1): the
        lagging bank needs that turn-rate margin to follow the arc (issue 13).
        """
        factor = TURN_RADIUS_FACTOR
        if self._lag_widens_turns():
            factor *= self._fly.lag_radius_factor / RouteParams.radius_factor
        return factor * self.ground_turn_radius()

    def _lag_widens_turns(self) -> bool:
        """True if a roll lag widens route fillets and planned turns (lag_radius_factor).

        Not the virtual lag (``command_lag``): its lead is exact, and the bank it sends
        reaches the bank limit (wider turns only finished 1-20 s later).
        """
        return self._lag > 0.0 and not self._shaping and self._fly.lag_radius_factor > 0.0

    def _switch_lead_taus(self) -> float:
        """Roll time constants of the route's switch lead: none for the virtual lag.

        (``command_lag``: its lead cancels it exactly.) With it RETURN_CLIMB's route
        (test_route) was switched 623 m from waypoint 2, as it is with a real lag of
        0.15 or 0.5 s: a route-geometry matter, left to it.
        """
        return 0.0 if self._shaping else SWITCH_LEAD_TAUS

    def ramp_length(self) -> float:
        """Curvature ramp of route fillets and planned turns with a roll lag, m (0: none).

        Not for the virtual lag: its fillets' ramps made a 1000-waypoint route build 2.7x
        slower (21 s; test_safety's mid-flight build), and its commands are shaped anyway.
        """
        if self._shaping:
            return 0.0
        return self._fly.ramp_lag_factor * self._lag * self.params.speed

    def route(self) -> RouteParams:
        """Route legs' parameters: with a roll lag, wider ramped fillets (issue 13)."""
        p, lag = self.params, self._lag
        ramp = self.ramp_length()
        slowest = max(p.speed - math.hypot(*p.wind), 0.0)   # the lead at the lowest ground speed
        # The route climbs as steeply as the law does (the airframe's climb fraction).
        fraction = self._fly.climb_fraction or RouteParams.climb_fraction
        wide = self._lag_widens_turns()
        return RouteParams(radius_factor=self._fly.lag_radius_factor if wide else
                           RouteParams.radius_factor, transition=ramp,
                           switch_lead=self._switch_lead_taus() * lag * slowest,
                           climb_fraction=fraction)

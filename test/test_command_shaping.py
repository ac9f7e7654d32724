"""The virtual roll lag of an instant-roll aircraft (FlyableParams.command_lag, issue 13).

The law's bank passes a first-order lag in tan(bank) (and a roll-rate limit); the guidance
flies that lag as the airframe's known one. Checked: the filter's arithmetic against its
closed form, that the lead then cancels it exactly in the heading, that the commands sent
keep the rate limit, and closed loops where the steps of the planned paths used to be.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.estimation import BankEstimate, lead_state
from liepc_guidance.core.guidance import Guidance
from liepc_guidance.core.metrics import bank_rate_rms
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import ModelParams
from liepc_guidance.core.types import FlyableParams, GuidanceConfig
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.simulator import simulate

DT = 0.02


def test_tan_space_estimate_is_the_exponential_of_tan_bank():
    tau = 0.15
    est = BankEstimate(tau, tan_space=True)
    rng = np.random.default_rng(3)
    u = 0.0   # tan(bank), integrated in small steps
    for _ in range(200):
        cmd = float(rng.uniform(-1.3, 1.3))
        est.set_command(cmd)
        mean_next = est.mean(DT)
        start, euler = u, u
        for _ in range(1000):   # d tan(bank)/dt = (tan(cmd) - tan(bank)) / tau
            euler += (math.tan(cmd) - euler) * (DT / 1000) / tau
        u = math.tan(cmd) + (start - math.tan(cmd)) * math.exp(-DT / tau)
        assert euler == pytest.approx(u, abs=1e-4)
        mean = est.advance(DT)
        assert est.bank == pytest.approx(math.atan(u), abs=1e-12)
        assert mean == pytest.approx(mean_next, abs=1e-15)   # mean() predicts advance()
        # The mean is the mean of tan(bank) over the interval: the heading change.
        exact = math.tan(cmd) + (start - math.tan(cmd)) * tau * (1 - math.exp(-DT / tau)) / DT
        assert math.tan(mean) == pytest.approx(exact, rel=1e-12)


def test_bank_space_estimate_is_unchanged():
    est = BankEstimate(0.5)
    est.set_command(0.8)
    assert est.advance(0.1) == pytest.approx(0.8 - 0.8 * 0.5 * (1 - math.exp(-0.2)) / 0.1)
    assert est.bank == pytest.approx(0.8 * (1 - math.exp(-0.2)))


def test_lead_makes_the_tan_lag_vanish_from_the_heading():
    # psi_led = psi + tau g/V tan(bank_hat); with d tan(bank)/dt = (u - tan bank)/tau:
    # psi_led' = g/V u exactly, the law's own (lag-free) heading model.
    tau, v, u = 0.15, 150.0, 2.5
    params = ModelParams(speed=v)
    est = BankEstimate(tau, tan_space=True)
    est.bank = math.atan(-4.0)
    psi = 0.0
    led0 = lead_state(np.array([0, 0, 0, psi, 0.0]), params, est.bank, tau)[3]
    est.set_command(math.atan(u))
    for _ in range(10):   # the heading flown on the mean bank of each held interval
        psi += params.gravity / v * math.tan(est.advance(DT)) * DT
    led1 = lead_state(np.array([0, 0, 0, psi, 0.0]), params, est.bank, tau)[3]
    assert (led1 - led0) / (10 * DT) == pytest.approx(params.gravity / v * u, rel=1e-9)
    # In bank space (a real airframe's lag) the same lead is exact to first order only.
    est = BankEstimate(tau)
    est.bank, psi = math.atan(-4.0), 0.0
    led0 = lead_state(np.array([0, 0, 0, psi, 0.0]), params, est.bank, tau)[3]
    est.set_command(math.atan(u))
    for _ in range(10):
        psi += params.gravity / v * math.tan(est.advance(DT)) * DT
    led1 = lead_state(np.array([0, 0, 0, psi, 0.0]), params, est.bank, tau)[3]
    assert abs((led1 - led0) / (10 * DT) / (params.gravity / v * u) - 1.0) > 0.1


def _flight(flyable: FlyableParams, doc: dict, initial, seconds: float):
    config = GuidanceConfig(model="planar", flyable=flyable)
    mission = parse_mission(doc, config.params.min_turn_radius)
    return simulate(mission, config, np.array(initial, dtype=float), seconds)


TIGHT = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 500,
                   "altitude": 0, "duration": 60, "entry": "dubins"}]}


def test_tight_loiter_from_the_centre_rolls_smoothly_and_captures_as_fast():
    shaped = _flight(FlyableParams(), TIGHT, [0, 0, 0, 0, 0], 60.0)
    instant = _flight(FlyableParams(command_lag=0.0, command_rate_max=0.0), TIGHT,
                      [0, 0, 0, 0, 0], 60.0)
    # The Dubins join's curvature steps were +-78 deg bank steps in one update.
    assert np.max(np.abs(np.diff(instant.bank))) > math.radians(100.0)
    assert bank_rate_rms(shaped.t, shaped.bank) < 0.25 * bank_rate_rms(instant.t, instant.bank)
    rate = np.abs(np.diff(shaped.bank)) / DT
    assert np.max(rate) <= FlyableParams().command_rate_max * (1 + 1e-9)
    def capture(result):
        return result.t[np.argmax(np.abs(np.hypot(*result.state[:, :2].T) - 500.0) < 20.0)]
    assert capture(shaped) <= capture(instant) + 1.0
    # ... and the circle is held as well once joined (the lead cancels the virtual lag).
    late = shaped.t > 40.0
    assert np.max(np.abs(np.hypot(*shaped.state[late, :2].T) - 500.0)) < 0.05


def test_only_an_instant_roll_predictive_law_is_shaped():
    for config in (scenarios.paper_config("planar"), scenarios.npfg_config("planar"),
                   replace(scenarios.best_config("planar"), bank_lag=0.5)):
        guidance = Guidance(config)
        assert not guidance._shaping
    guidance = Guidance(scenarios.best_config("planar"))
    assert guidance._shaping and guidance.config.bank_lag == FlyableParams().command_lag
    assert guidance._bank.tau == FlyableParams().command_lag


def test_command_lag_parameters_are_checked():
    with pytest.raises(ValueError, match="command_lag"):
        FlyableParams(command_lag=-0.1)
    with pytest.raises(ValueError, match="command_rate_max"):
        FlyableParams(command_rate_max=math.nan)


def test_below_its_limit_the_rate_limit_changes_nothing_to_the_last_bit():
    # The shaped command with command_rate_max 8 rad/s against the same filter without a
    # limit, for a law's bank that never asks for more than 2 rad/s: the same floats
    # (the limit once restarted the filter where ``last + (sent - last) != sent`` in
    # rounding, a bank step from the last bit).
    from liepc_guidance.core.bank_command import BankCommand
    rng = np.random.default_rng(5)
    limited = BankCommand(BankEstimate(0.15, tan_space=True), FlyableParams(), True, 1.4)
    free = BankCommand(BankEstimate(0.15, tan_space=True),
                       replace(FlyableParams(), command_rate_max=0.0), True, 1.4)
    bank, sent = 0.0, []
    for _ in range(20000):
        bank = min(max(bank + rng.uniform(-0.04, 0.04), -1.3), 1.3)
        a, b = limited.send(bank, 0.02), free.send(bank, 0.02)
        sent.append(a)
        assert a == b
    assert np.max(np.abs(np.diff(sent))) / 0.02 < 8.0    # never at the limit

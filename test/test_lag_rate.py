"""The bank-command rate limit of an airframe with a real roll lag (issue 13 item 2).

With a known roll lag tau and no airframe rate limit, the bank command changes by at most
``lag_rate_factor * bank_max / tau`` (FlyableParams.lag_rate_factor, core/bank_command.py).
Checked: the arithmetic of the limit (steps, what the bank estimate is told, the online
lag, which limit wins), and the closed loops in wind where the bank-rate RMS came from a
few single-update steps at reference switches (a loiter join's reference flipping its
turn, the bank +-76 deg for 0.3 s; the join-to-circle switch, waypoint switches, the
mission end).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from liepc_guidance.core.bank_command import BankCommand
from liepc_guidance.core.estimation import BankEstimate
from liepc_guidance.core.metrics import bank_rate_rms, time_to_capture
from liepc_guidance.core.types import FlyableParams
from liepc_guidance.tools import scenarios
from liepc_guidance.tools.bench.quality import fly, turn_overshoots

DT = 0.02
BANK_MAX = math.radians(80.0)
TAU = 0.5


def _command(tau: float = TAU, **fly_changes) -> BankCommand:
    return BankCommand(BankEstimate(tau), replace(FlyableParams(), **fly_changes), False,
                       BANK_MAX)


def test_a_bank_reversal_is_sent_at_the_lags_rate_and_the_estimate_is_told():
    command = _command()
    rate = FlyableParams().lag_rate_factor * BANK_MAX / TAU
    assert command.rate == pytest.approx(rate)
    assert command.send(BANK_MAX, DT) == BANK_MAX     # the first command is sent as is
    sent = [command.send(-BANK_MAX, DT) for _ in range(200)]
    steps = np.diff([BANK_MAX, *sent])
    assert np.all(steps >= -rate * DT * (1 + 1e-12)) and np.all(steps <= 0.0)
    # a full reversal takes 2 bank_max / rate, then the command is the law's
    n = math.ceil(2.0 * BANK_MAX / (rate * DT) - 1e-9)
    assert sent[n - 2] > -BANK_MAX and sent[n - 1] == -BANK_MAX and sent[-1] == -BANK_MAX
    assert command.estimate.command == -BANK_MAX
    command.send(0.1, DT)
    assert command.estimate.command == pytest.approx(-BANK_MAX + rate * DT)


def test_the_airframes_own_limit_wins_and_zero_turns_the_lag_limit_off():
    assert _command(bank_rate_max=1.0).rate == 1.0
    assert _command(lag_rate_factor=0.0).rate == 0.0
    assert _command(tau=0.0).rate == 0.0                    # instant roll: nothing to derive
    unlimited = _command(lag_rate_factor=0.0)
    unlimited.send(BANK_MAX, DT)
    assert unlimited.send(-BANK_MAX, DT) == -BANK_MAX
    # the virtual lag (shaping) keeps its own rate limit (command_rate_max) alone
    shaped = BankCommand(BankEstimate(0.15, tan_space=True), FlyableParams(), True, BANK_MAX)
    assert shaped.lag_rate == 0.0


def test_the_limit_follows_an_online_lag_estimate():
    command = _command()
    before = command.rate
    command.estimate.tau = 2.0 * TAU
    assert command.rate == pytest.approx(before / 2.0)


def test_a_non_finite_command_is_sent_unlimited():
    command = _command()
    command.send(0.5, DT)
    assert math.isnan(command.send(math.nan, DT))


def test_the_factor_is_checked():
    with pytest.raises(ValueError, match="lag_rate_factor"):
        FlyableParams(lag_rate_factor=-1.0)
    assert FlyableParams.off().lag_rate_factor == 0.0


def _controller(key: str, **fly_changes) -> scenarios.Controller:
    base = next(c for c in scenarios.CONTROLLERS if c.key == key)
    if not fly_changes:
        return base

    def config(model: str):
        cfg = base.config(model)
        return replace(cfg, flyable=replace(cfg.flyable, **fly_changes))
    return replace(base, config=config)


def _flight(name: str, key: str = "liepc_best", **fly_changes):
    scenario = scenarios.select([name])[0]
    return fly(scenario, _controller(key, **fly_changes))


def test_loiter_join_in_wind_rolls_instead_of_flipping_and_captures_as_fast():
    # Before: two single-update steps of -153 / +144 deg (the join reference's turn
    # flipping for 0.32 s) and the mission-end step carried all of the 142 deg/s (0.8
    # deg/s without them).
    _, limited, config = _flight("loiter_paper_wind")
    _, unlimited, _ = _flight("loiter_paper_wind", lag_rate_factor=0.0)
    _, npfg, _ = _flight("loiter_paper_wind", "npfg")
    rate = np.abs(np.diff(limited.bank)) / DT
    assert np.max(rate) <= FlyableParams().lag_rate_factor * config.params.bank_max / TAU * (
        1 + 1e-9)
    assert np.max(np.abs(np.diff(unlimited.bank))) > math.radians(140.0)
    assert bank_rate_rms(limited.t, limited.bank) < 0.3 * bank_rate_rms(unlimited.t,
                                                                         unlimited.bank)
    assert bank_rate_rms(limited.t, limited.bank) < bank_rate_rms(npfg.t, npfg.bank)

    def capture(result):
        return time_to_capture(result.t, result.cross_track, 20.0)
    assert capture(limited) <= capture(unlimited) + 0.5
    late = limited.t > 60.0
    assert np.sqrt(np.nanmean(limited.cross_track[late] ** 2)) < 0.15


def test_waypoints_in_wind_keep_their_turns_with_the_limit():
    mission, limited, config = _flight("waypoints_three_wind")
    _, unlimited, _ = _flight("waypoints_three_wind", lag_rate_factor=0.0)
    assert limited.completed
    assert max(turn_overshoots(mission, limited, config.params.gamma_max)) <= 5.0
    assert limited.finish_time() <= unlimited.finish_time() + 1.0
    for key in ("npfg", "l1"):
        _, peer, _ = _flight("waypoints_three_wind", key)
        assert bank_rate_rms(limited.t, limited.bank) < bank_rate_rms(peer.t, peer.bank)

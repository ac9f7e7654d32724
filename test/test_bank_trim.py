"""The loiter's bank trim (core/bank_trim.py): the deficit seen in the course rate, gates."""

from __future__ import annotations

import math

import pytest

from liepc_guidance.core.bank_command import BankCommand
from liepc_guidance.core.bank_trim import BankTrim
from liepc_guidance.core.estimation import BankEstimate
from liepc_guidance.core.models import GRAVITY, ModelParams
from liepc_guidance.core.types import FlyableParams
from liepc_guidance.share import airframe

PARAMS = ModelParams(speed=150.0, gravity=GRAVITY * 0.845, bank_max=math.radians(70.0))
TAU = 1.97
DT = 0.02


def _turn(deficit: float, bank: float, seconds: float, trim_time: float = 5.0,
          model_tau: float = TAU) -> tuple[BankCommand, list[float]]:
    """A steady turn at the law's ``bank`` on an airframe flying ``deficit`` rad short.

    The airframe's bank lags what is sent (time constant ``model_tau``) minus the deficit;
    its course turns at the model's rate for that bank (exact Euler integration of the
    heading at the step's start bank). Returns the bank command and the bank flown.
    """
    estimate = BankEstimate(TAU)
    command = BankCommand(estimate, FlyableParams(bank_trim_time=trim_time), False,
                          PARAMS.bank_max)
    flown, psi, history = 0.0, 0.0, []
    for _ in range(int(round(seconds / DT))):
        command.update_trim(DT, psi, PARAMS)
        sent = command.send(bank, DT)
        psi += DT * PARAMS.gravity / PARAMS.speed * math.tan(flown)
        flown += (sent - deficit - flown) * (1.0 - math.exp(-DT / model_tau))
        estimate.advance(DT)
        history.append(flown)
    return command, history


@pytest.mark.parametrize("deficit_deg", [1.3, -0.8, 3.0])
def test_the_trim_makes_the_airframe_fly_the_laws_bank(deficit_deg):
    # The f16's right circle: 62.5 deg sent for 61.2 flown. Once steady for `settle` s the
    # ratio integrates the relative difference between the estimate (the law's lagged
    # command) and the bank the course rate shows: it converges to deficit / bank, and
    # the airframe flies what the law asked for.
    bank, deficit = math.radians(61.2), math.radians(deficit_deg)
    command, flown = _turn(deficit, bank, 80.0)
    assert command.trim.ratio == pytest.approx(deficit / bank, rel=2e-3)
    assert flown[-1] == pytest.approx(bank, abs=math.radians(0.01))
    # without the trim the deficit stays
    _, plain = _turn(deficit, bank, 80.0, trim_time=0.0)
    assert plain[-1] == pytest.approx(bank - deficit, abs=1e-6)


def test_the_trim_converges_at_its_time_constant():
    # After the settle time the gap closes at time constant `time` (plus the roll lag and
    # the rate filter, which make it overshoot a little): at settle + 3 T + 2 tau it is
    # within 10 % of the deficit at T = 5 s, at 20 s more than that is still left.
    bank, deficit = math.radians(61.2), math.radians(1.3)
    short, a = _turn(deficit, bank, 4.0 + 5.0 * 3.0 + 2 * TAU + 1.0, trim_time=5.0)
    slow, b = _turn(deficit, bank, 4.0 + 5.0 * 3.0 + 2 * TAU + 1.0, trim_time=20.0)
    left_short, left_slow = bank - a[-1], bank - b[-1]
    assert abs(left_short) < 0.1 * deficit < left_slow < deficit


def test_no_estimate_while_rolling_below_the_minimum_bank_or_at_the_limit():
    trim = BankTrim(time=5.0)
    psi = 0.0
    rate = PARAMS.gravity / PARAMS.speed * math.tan(math.radians(50.0))
    for _ in range(1000):          # rolling: the command 5 deg from the estimate
        psi += rate * DT
        trim.update(DT, psi, math.radians(60.0), math.radians(65.0), PARAMS, PARAMS.bank_max)
    assert trim.ratio == 0.0
    low = BankTrim(time=5.0)
    for _ in range(1000):          # 5 deg of bank: below min_bank (straights, wings level)
        low.update(DT, 0.0, math.radians(5.0), math.radians(5.0), PARAMS, PARAMS.bank_max)
    assert low.ratio == 0.0
    limit = BankTrim(time=5.0)
    for _ in range(1000):          # at the bank limit: a clipped command is no deficit
        psi += rate * DT
        limit.update(DT, psi, PARAMS.bank_max, PARAMS.bank_max, PARAMS, PARAMS.bank_max)
    assert limit.ratio == 0.0


def test_settle_time_before_the_first_update_and_the_limit():
    trim = BankTrim(time=1.0, limit=0.05, settle=4.0)
    psi, bank = 0.0, math.radians(60.0)
    rate = PARAMS.gravity / PARAMS.speed * math.tan(math.radians(50.0))  # 10 deg short
    for _ in range(int(3.9 / DT)):
        psi += rate * DT
        trim.update(DT, psi, bank, bank, PARAMS, PARAMS.bank_max)
    assert trim.ratio == 0.0
    for _ in range(int(30.0 / DT)):
        psi += rate * DT
        trim.update(DT, psi, bank, bank, PARAMS, PARAMS.bank_max)
    assert trim.ratio == pytest.approx(0.05)   # 10/60 wanted, bounded by the limit


def test_apply_only_while_active_and_within_the_bank_limit():
    trim = BankTrim(time=5.0)
    trim.ratio = 0.1
    assert trim.apply(0.5, 1.2) == 0.5          # not updated on this leg yet: as is
    trim.update(DT, 0.0, 0.5, 0.5, PARAMS, PARAMS.bank_max)
    assert trim.apply(0.5, 1.2) == pytest.approx(0.55)
    assert trim.apply(-0.5, 1.2) == pytest.approx(-0.55)
    assert trim.apply(1.15, 1.2) == pytest.approx(1.2)
    trim.reset()
    assert trim.ratio == 0.0 and not trim.active and trim.apply(0.5, 1.2) == 0.5


def test_bank_command_sends_the_trimmed_bank_and_the_estimate_gets_the_laws():
    estimate = BankEstimate(TAU)
    command = BankCommand(estimate, FlyableParams(bank_trim_time=5.0), False, 1.2)
    command.update_trim(DT, 0.0, PARAMS)
    command.trim.ratio = 0.02
    assert command.send(0.9, DT) == pytest.approx(0.9 * 1.02)
    assert estimate.command == pytest.approx(0.9)   # what the airframe is meant to fly
    command.new_leg()
    assert command.send(0.9, DT) == pytest.approx(0.9)
    plain = BankCommand(BankEstimate(TAU), FlyableParams(), False, 1.2)
    assert plain.trim is None and plain.send(0.9, DT) == 0.9


def test_bad_values_are_refused_and_the_f16_file_sets_it():
    for name in ("time", "limit", "rate_time", "steady", "min_bank", "settle"):
        with pytest.raises(ValueError, match=name):
            BankTrim(**{"time": 5.0, name: 0.0})
    with pytest.raises(ValueError, match="bank_trim_time"):
        FlyableParams(bank_trim_time=-1.0)
    f16 = airframe("f16")
    assert f16.bank_trim_time == 5.0
    assert f16.flyable(FlyableParams()).bank_trim_time == 5.0
    assert airframe("c172x").flyable(FlyableParams()).bank_trim_time == 0.0
    assert FlyableParams.off().bank_trim_time == 0.0

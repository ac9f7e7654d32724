"""Online roll time constant (core/estimation.RollLagEstimator) against lagging plants."""

import math

import numpy as np
import pytest

from liepc_guidance.core.estimation import RollLagEstimator
from liepc_guidance.core.models import ModelParams
from sim_node.plant import Plant, PlantParams


def _estimate(tau: float, prior: float, noise_deg: float = 0.0, seconds: float = 60.0,
              seed: int = 1) -> tuple[float, RollLagEstimator]:
    params = ModelParams(speed=50.0, bank_max=math.radians(45.0))
    plant = Plant(PlantParams(speed=50.0, bank_max=params.bank_max, bank_tau=tau,
                              noise_angle=math.radians(noise_deg), noise_seed=seed),
                  np.zeros(5))
    est = RollLagEstimator(prior)
    dt = 0.02
    for k in range(int(seconds / dt)):
        bank = math.radians(30.0) * (1 if (k * dt) % 10.0 < 5.0 else -1)  # S-turns
        est.update(k * dt, float(plant.measure()[3]), params)
        est.set_command(bank)
        plant.step(dt, bank, 0.0)
    return est.estimate, est


@pytest.mark.parametrize("tau, prior", [(1.5, 0.5), (0.5, 2.0), (1.0, 1.0)])
def test_a_wrong_prior_is_corrected_from_the_turn_rate_response(tau, prior):
    estimate, _ = _estimate(tau, prior)
    assert estimate == pytest.approx(tau, rel=0.12)  # candidates are 15 % apart


def test_heading_noise_does_not_move_the_estimate_far():
    estimate, _ = _estimate(1.5, 0.5, noise_deg=0.5)
    assert estimate == pytest.approx(1.5, rel=0.25)


def test_no_excitation_keeps_the_prior():
    params = ModelParams(speed=50.0)
    est = RollLagEstimator(0.7)
    for k in range(500):  # wings level, no command change
        est.update(k * 0.02, 0.0, params)
        est.set_command(0.0)
    assert est.estimate == 0.7
    with pytest.raises(ValueError):
        RollLagEstimator(-1.0)

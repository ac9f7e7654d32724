"""The RK4 kinematic plant against closed-form solutions, and its options."""

import math

import numpy as np
import pytest

from liepc_guidance.core.models import GRAVITY
from sim_node.plant import Plant, PlantParams

V = 150.0


def fly(plant: Plant, seconds: float, bank: float, gamma_rate: float = 0.0,
        dt: float = 0.02) -> np.ndarray:
    """Hold the commands for ``seconds``; return the true states after every step."""
    steps = int(round(seconds / dt))
    return np.array([plant.step(dt, bank, gamma_rate) for _ in range(steps)])


@pytest.mark.parametrize("bank_deg", [60.0, -60.0, 30.0])
def test_constant_bank_flies_the_analytic_circle(bank_deg):
    bank = math.radians(bank_deg)
    radius = V**2 / (GRAVITY * math.tan(abs(bank)))  # 1299 m at 60 deg, 3897 m at 30 deg
    psi0 = 0.7
    start = np.array([100.0, -50.0, 0.0, psi0, 0.0])
    plant = Plant(PlantParams(), start)
    period = 2 * math.pi * radius / V
    dt = period / round(period / 0.02)
    states = fly(plant, period, bank, dt=dt)
    # Paper sign: positive bank turns left (psi increasing), centre on the left.
    side = math.copysign(1.0, bank)
    centre = start[:2] + side * radius * np.array([-math.sin(psi0), math.cos(psi0)])
    dist = np.hypot(*(states[:, :2] - centre).T)
    np.testing.assert_allclose(dist, radius, rtol=1e-9)
    np.testing.assert_allclose(states[-1, :2], start[:2], atol=1e-6 * radius)
    assert states[-1, 3] - psi0 == pytest.approx(side * 2 * math.pi, abs=1e-9)
    # The heading rate is (g/V) tan(phi) exactly.
    assert (states[0, 3] - psi0) / dt == pytest.approx(GRAVITY / V * math.tan(bank), rel=1e-12)


def test_bank_beyond_the_limit_is_clamped_to_the_limit():
    limited = Plant(PlantParams(), np.zeros(5))
    at_limit = Plant(PlantParams(), np.zeros(5))
    a = fly(limited, 5.0, math.radians(89.0))
    b = fly(at_limit, 5.0, math.radians(80.0))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert limited.bank == pytest.approx(math.radians(80.0))
    # ... and the circle has the minimum turn radius V^2/(g tan 80 deg) = 404.56 m.
    dist = np.hypot(a[:, 0], a[:, 1] - 404.558)
    np.testing.assert_allclose(dist, 404.558, atol=0.01)


def test_small_angle_and_exact_kinematics_differ_as_the_formulas_say():
    gamma = math.radians(5.0)
    start = np.array([0.0, 0.0, 0.0, 0.0, gamma])
    small = fly(Plant(PlantParams(), start), 10.0, 0.0)[-1]
    exact = fly(Plant(PlantParams(exact=True), start), 10.0, 0.0)[-1]
    assert small[0] == pytest.approx(10 * V, rel=1e-12)
    assert small[2] == pytest.approx(10 * V * gamma, rel=1e-12)  # 130.90 m
    assert exact[0] == pytest.approx(10 * V * math.cos(gamma), rel=1e-12)  # 1494.29 m
    assert exact[2] == pytest.approx(10 * V * math.sin(gamma), rel=1e-12)  # 130.73 m
    assert small[2] - exact[2] == pytest.approx(0.1661, abs=1e-3)


def test_first_order_bank_response_has_the_time_constant():
    tau = 0.8
    plant = Plant(PlantParams(bank_tau=tau), np.zeros(5))
    command = math.radians(40.0)
    dt = 0.01
    fly(plant, tau, command, dt=dt)
    assert plant.bank == pytest.approx(command * (1 - math.exp(-1.0)), rel=1e-8)  # 63.2 %
    fly(plant, 4 * tau, command, dt=dt)
    assert plant.bank == pytest.approx(command * (1 - math.exp(-5.0)), rel=1e-8)
    # The lagging bank turns less than the instantaneous one.
    instant = Plant(PlantParams(), np.zeros(5))
    fly(instant, 5 * tau, command, dt=dt)
    assert 0 < plant.state[3] < instant.state[3]


def test_constant_wind_drifts_the_ground_track():
    wind = (7.0, -4.0)
    plant = Plant(PlantParams(wind=wind), np.zeros(5))
    straight = fly(plant, 10.0, 0.0)[-1]
    np.testing.assert_allclose(straight[:2], [10 * (V + wind[0]), 10 * wind[1]], rtol=1e-12)
    np.testing.assert_allclose(plant.ground_velocity(), [V + wind[0], wind[1], 0.0])
    # A full circle in the air mass ends displaced by wind * period.
    bank = math.radians(60.0)
    period = 2 * math.pi * V / (GRAVITY * math.tan(bank))
    dt = period / round(period / 0.02)
    circling = Plant(PlantParams(wind=wind), np.zeros(5))
    end = fly(circling, period, bank, dt=dt)[-1]
    np.testing.assert_allclose(end[:2], np.array(wind) * period, atol=1e-6)


def test_ground_velocity_is_the_time_derivative_of_position():
    plant = Plant(PlantParams(wind=(3.0, 2.0), exact=True), np.array([0, 0, 0, 1.0, 0.05]))
    v = plant.ground_velocity()
    before = plant.state[:3].copy()
    dt = 1e-4
    plant.step(dt, 0.0, 0.0)
    np.testing.assert_allclose((plant.state[:3] - before) / dt, v, rtol=1e-9)


def test_noise_is_seeded_reproducible_and_leaves_the_true_state_alone():
    params = dict(noise_position=3.0, noise_angle=0.01)
    a = Plant(PlantParams(noise_seed=7, **params), np.zeros(5))
    b = Plant(PlantParams(noise_seed=7, **params), np.zeros(5))
    c = Plant(PlantParams(noise_seed=8, **params), np.zeros(5))
    clean = Plant(PlantParams(), np.zeros(5))
    ma, mb, mc, errors = [], [], [], []
    for _ in range(2000):
        for p in (a, b, c, clean):
            p.step(0.02, 0.3, 0.01)
        ma.append(a.measure())
        mb.append(b.measure())
        mc.append(c.measure())
        errors.append(ma[-1] - a.state[:5])
    np.testing.assert_array_equal(ma, mb)
    assert not np.allclose(ma, mc)
    np.testing.assert_array_equal(a.state, clean.state)  # the true state is never perturbed
    errors = np.array(errors)
    np.testing.assert_allclose(errors.std(axis=0), [3.0, 3.0, 3.0, 0.01, 0.01], rtol=0.06)
    np.testing.assert_allclose(errors.mean(axis=0), 0.0, atol=0.2)


def test_measure_without_noise_is_a_copy_of_the_state():
    plant = Plant(PlantParams(), np.array([1.0, 2.0, 3.0, 0.4, 0.01]))
    m = plant.measure()
    np.testing.assert_array_equal(m, plant.state[:5])
    m[0] = 99.0
    assert plant.state[0] == 1.0


def test_gamma_bound_and_gamma_rate_bound_are_enforced_physically():
    p = PlantParams()
    plant = Plant(p, np.zeros(5))
    states = fly(plant, 2.0, 0.0, gamma_rate=10.0)  # asks for 573 deg/s
    gamma = np.concatenate([[0.0], states[:, 4]])
    assert np.all(np.abs(gamma) <= p.gamma_max + 1e-15)
    assert gamma.max() == pytest.approx(p.gamma_max)
    assert np.all(np.abs(np.diff(gamma)) <= p.gamma_rate_max * 0.02 + 1e-15)
    down = fly(plant, 2.0, 0.0, gamma_rate=-10.0)[:, 4]
    assert down.min() == pytest.approx(-p.gamma_max)
    assert np.all(down >= -p.gamma_max - 1e-15)


def test_a_state_beyond_the_gamma_bound_is_brought_inside():
    p = PlantParams()
    plant = Plant(p, np.array([0, 0, 0, 0, math.radians(8.0)]))
    plant.step(0.02, 0.0, 0.0)
    assert abs(plant.state[4]) <= p.gamma_max + 1e-15


@pytest.mark.parametrize("dt", [0.0, -0.02, math.nan, math.inf])
def test_bad_dt_is_rejected_and_the_state_kept(dt):
    plant = Plant(PlantParams(), np.array([1.0, 2.0, 3.0, 0.4, 0.01]))
    before = plant.state.copy()
    with pytest.raises(ValueError, match="dt"):
        plant.step(dt, 0.1, 0.0)
    np.testing.assert_array_equal(plant.state, before)
    assert plant.t == 0.0


def test_non_finite_commands_fly_wings_level_and_level():
    plant = Plant(PlantParams(), np.array([0, 0, 0, 0.5, 0.02]))
    plant.step(0.02, math.nan, math.inf)
    assert np.all(np.isfinite(plant.state))
    assert plant.state[3] == 0.5 and plant.state[4] == 0.02


@pytest.mark.parametrize("bad", [dict(speed=0.0), dict(speed=-150.0), dict(gravity=0.0),
                                 dict(bank_tau=-0.1), dict(noise_position=-1.0),
                                 dict(noise_angle=-0.1)])
def test_bad_plant_parameters_are_rejected(bad):
    with pytest.raises(ValueError):
        PlantParams(**bad)


def test_time_advances_by_the_steps_taken():
    plant = Plant(PlantParams(), np.zeros(5))
    fly(plant, 1.0, 0.0, dt=0.01)
    assert plant.t == pytest.approx(1.0)


def _rk4_arrays(p: PlantParams, s: np.ndarray, dt: float, bank: float, rate: float
                ) -> np.ndarray:
    """One step of the plant's model written with numpy arrays (the plant's former form)."""
    phi_c = min(max(bank, -p.bank_max), p.bank_max)
    rate = min(max(rate, -p.gamma_rate_max), p.gamma_rate_max)
    rate = min(max(rate, (-p.gamma_max - s[4]) / dt), (p.gamma_max - s[4]) / dt)

    def f(x):
        b = phi_c if p.bank_tau == 0.0 else x[5]
        cg = math.cos(x[4]) if p.exact else 1.0
        climb = math.sin(x[4]) if p.exact else x[4]
        return np.array([p.speed * cg * math.cos(x[3]) + p.wind[0],
                         p.speed * cg * math.sin(x[3]) + p.wind[1], p.speed * climb,
                         p.gravity / p.speed * math.tan(b), rate,
                         0.0 if p.bank_tau == 0.0 else (phi_c - x[5]) / p.bank_tau])

    k1 = f(s)
    k2 = f(s + 0.5 * dt * k1)
    k3 = f(s + 0.5 * dt * k2)
    k4 = f(s + dt * k3)
    out = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    if p.bank_tau == 0.0:
        out[5] = phi_c
    return out


@pytest.mark.parametrize("options", [{}, {"exact": True, "bank_tau": 0.4, "wind": (4.0, -3.0)}])
def test_the_float_integration_is_the_array_form_bit_for_bit(options):
    # The plant integrates in plain floats for speed (issue 17); every flight must stay the
    # same number for number, so it must equal the elementwise array form exactly.
    p = PlantParams(**options)
    plant = Plant(p, np.array([10.0, -20.0, 100.0, 0.3, 0.02]))
    s = plant.state
    rng = np.random.default_rng(4)
    for _ in range(500):
        bank, rate = rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0)
        plant.step(0.02, bank, rate)
        s = _rk4_arrays(p, s, 0.02, bank, rate)
        assert np.array_equal(plant.state, s)
    assert np.array_equal(plant.ground_velocity(), _ground_velocity(p, s))


def _ground_velocity(p: PlantParams, s: np.ndarray) -> np.ndarray:
    cg = math.cos(s[4]) if p.exact else 1.0
    return np.array([p.speed * cg * math.cos(s[3]) + p.wind[0],
                     p.speed * cg * math.sin(s[3]) + p.wind[1],
                     p.speed * (math.sin(s[4]) if p.exact else s[4])])

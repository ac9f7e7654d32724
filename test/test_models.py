"""Models: Lie derivatives, W, z and Lambda against finite differences of f and G.

Nothing here reads the models' hand-written Lie derivatives to build the expected
values: L_f^k x_i is built by repeated central-difference directional derivatives of
the coordinate function x_i along f, and L_G by directional derivatives along the
columns of G. The one-step prediction x + z + Lambda W u is then checked against a fine
RK4 integration of x' = f + G u: its error must shrink like h^(r_i + 1).
"""

import math
from collections.abc import Callable

import numpy as np
import pytest

from liepc_guidance.core.models import GRAVITY, Model3D, ModelParams, PlanarModel, make_model

Scalar = Callable[[np.ndarray], float]
# Central-difference step: the perturbation has this norm whatever the field's size. The
# differences are nested (L_G L_f x_i), so the step balances the truncation error of the
# trigonometric terms (~EPS^2) against the round-off of km-scale positions (~1e-13/EPS).
EPS = 1e-3


def random_states(model, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """States with positions of km scale, any heading, |gamma| < 5 deg."""
    out = []
    for _ in range(count):
        x = rng.uniform(-3000.0, 3000.0, model.n)
        for i, name in enumerate(model.state_names):
            if name == "psi":
                x[i] = rng.uniform(-math.pi, math.pi)
            elif name == "gamma":
                x[i] = rng.uniform(-0.08, 0.08)
        out.append(x)
    return out


def directional(func: Scalar, field: Callable[[np.ndarray], np.ndarray]) -> Scalar:
    """x -> D func(x) . field(x), by a central difference along the field."""
    def derivative(x: np.ndarray) -> float:
        v = field(x)
        norm = float(np.linalg.norm(v))
        if norm == 0.0:
            return 0.0
        scale = EPS / norm
        return (func(x + scale * v) - func(x - scale * v)) / (2 * scale)
    return derivative


def coordinate(i: int) -> Scalar:
    return lambda x: float(x[i])


def lie_f(model, i: int, k: int) -> Scalar:
    """L_f^k x_i by k repeated directional derivatives along f."""
    func = coordinate(i)
    for _ in range(k):
        func = directional(func, model.f)
    return func


def lie_g_lie_f(model, i: int, k: int, j: int) -> Scalar:
    """L_{G_j} L_f^k x_i (G_j = column j of G)."""
    return directional(lie_f(model, i, k), lambda x: model.G(x)[:, j])


MODELS = {
    "planar": lambda: PlanarModel(),
    "3d": lambda: Model3D(),
    "planar+wind": lambda: PlanarModel(ModelParams(wind=(8.0, -5.0))),
    "3d+wind": lambda: Model3D(ModelParams(speed=60.0, wind=(-6.0, 9.0))),
}


@pytest.fixture(params=sorted(MODELS))
def model(request):
    return MODELS[request.param]()


def test_structure_matches_the_paper():
    planar, m3 = PlanarModel(), Model3D()
    assert planar.state_names == ("x", "y", "psi") and planar.m == 1
    np.testing.assert_array_equal(planar.relative_degree, [2, 2, 1])
    np.testing.assert_array_equal(planar.reference_index, [0, 1, 3])
    assert m3.state_names == ("x", "y", "z", "psi", "gamma") and m3.m == 2
    np.testing.assert_array_equal(m3.relative_degree, [2, 2, 2, 1, 1])
    np.testing.assert_array_equal(m3.angle_mask, [False, False, False, True, True])


def test_w_rows_are_lg_lf_of_the_coordinates(model):
    rng = np.random.default_rng(1)
    for x in random_states(model, rng, 10):
        w = model.W(x)
        assert w.shape == (model.n, model.m)
        for i, r in enumerate(model.relative_degree):
            expected = [lie_g_lie_f(model, i, r - 1, j)(x) for j in range(model.m)]
            # atol: nested round-off (~3e-5); the smallest nonzero entry is g/V = 0.065.
            np.testing.assert_allclose(w[i], expected, rtol=1e-5, atol=1e-4)


def test_relative_degrees_are_the_first_order_the_control_appears(model):
    rng = np.random.default_rng(2)
    for x in random_states(model, rng, 10):
        for i, r in enumerate(model.relative_degree):
            for k in range(1, r):  # L_G L_f^(k-1) x_i vanishes below the relative degree
                below = [lie_g_lie_f(model, i, k - 1, j)(x) for j in range(model.m)]
                np.testing.assert_allclose(below, 0.0, atol=1e-4)
            at = [lie_g_lie_f(model, i, r - 1, j)(x) for j in range(model.m)]
            assert max(abs(v) for v in at) > 1e-3, (model.state_names[i], x)


def test_z_is_the_taylor_sum_of_lie_derivatives(model):
    rng = np.random.default_rng(3)
    for x in random_states(model, rng, 6):
        for h in (0.1, 0.5, 1.3):
            expected = [sum(h**k / math.factorial(k) * lie_f(model, i, k)(x)
                            for k in range(1, r + 1))
                        for i, r in enumerate(model.relative_degree)]
            np.testing.assert_allclose(model.z(x, h), expected, rtol=1e-6, atol=1e-5)


def test_lie_drift_rows_are_the_lie_derivatives(model):
    rng = np.random.default_rng(4)
    for x in random_states(model, rng, 6):
        rows = model.lie_drift(x)
        for k, row in enumerate(rows, start=1):
            for i, r in enumerate(model.relative_degree):
                expected = lie_f(model, i, k)(x) if k <= r else 0.0
                assert row[i] == pytest.approx(expected, rel=1e-6, abs=1e-5)


def test_lambda_is_h_power_r_over_r_factorial(model):
    for h in (0.05, 0.5, 2.0):
        expected = [h**r / math.factorial(r) for r in model.relative_degree]
        np.testing.assert_allclose(model.Lambda(h), expected, rtol=1e-15)


def rk4(model, x: np.ndarray, u: np.ndarray, h: float, steps: int = 400) -> np.ndarray:
    def rhs(s):
        return model.f(s) + model.G(s) @ u
    dt = h / steps
    for _ in range(steps):
        k1 = rhs(x)
        k2 = rhs(x + 0.5 * dt * k1)
        k3 = rhs(x + 0.5 * dt * k2)
        k4 = rhs(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_one_step_prediction_error_shrinks_like_h_to_the_r_plus_one(model):
    rng = np.random.default_rng(5)
    hs = 0.02 * 2.0 ** np.arange(5)  # 0.02 .. 0.32 s
    psi_index = model.state_names.index("psi")
    states = [x for x in random_states(model, rng, 40)
              # The leading error terms of x and y are V psi'^2 cos(psi) h^3/6 and
              # V psi'^2 sin(psi) h^3/6: near a zero of either, the h^4 term competes over
              # this range of h and a log-log fit says nothing about the order.
              if min(abs(math.cos(x[psi_index])), abs(math.sin(x[psi_index]))) > 0.3][:6]
    for x in states:
        u = np.array([rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 2.0),
                      rng.uniform(-0.3, 0.3)])[:model.m]
        errors = np.array([np.abs(rk4(model, x, u, h)
                                  - (x + model.z(x, h) + model.Lambda(h) * (model.W(x) @ u)))
                           for h in hs])
        measured = 0
        for i, r in enumerate(model.relative_degree):
            e = errors[:, i]
            if e.max() < 1e-9:
                # The Taylor series of this state terminates at order r_i (psi, gamma and
                # the small-angle altitude): the prediction is exact.
                continue
            slope = np.polyfit(np.log(hs), np.log(e), 1)[0]
            assert slope == pytest.approx(r + 1, abs=0.05), (model.state_names[i], slope)
            measured += 1
        # x and y are genuinely nonlinear (cos psi, sin psi): their error must be measured.
        assert measured >= 2


def test_position_prediction_error_has_the_third_order_coefficient():
    # x''' = d/dt(-V sin(psi) psi') = -V cos(psi) psi'^2 with psi' = g u / V (u constant),
    # so the error of the second-order prediction is h^3/6 * V cos(psi) (g u / V)^2.
    model = PlanarModel()
    x, u, h = np.array([0.0, 0.0, 0.3]), np.array([1.5]), 0.05
    predicted = x + model.z(x, h) + model.Lambda(h) * (model.W(x) @ u)
    err = rk4(model, x, u, h) - predicted
    rate = GRAVITY * u[0] / 150.0
    assert err[0] == pytest.approx(-h**3 / 6 * 150.0 * math.cos(0.3) * rate**2, rel=0.02)
    assert err[1] == pytest.approx(-h**3 / 6 * 150.0 * math.sin(0.3) * rate**2, rel=0.02)


def test_f_and_g_are_the_papers_equations():
    p = ModelParams()
    m3 = Model3D(p)
    x = np.array([10.0, 20.0, 30.0, 0.4, 0.05])
    np.testing.assert_allclose(m3.f(x), [150 * math.cos(0.4), 150 * math.sin(0.4), 150 * 0.05,
                                         0, 0])
    np.testing.assert_allclose(m3.G(x), [[0, 0], [0, 0], [0, 0], [GRAVITY / 150, 0], [0, 1]])
    planar = PlanarModel(p)
    np.testing.assert_allclose(planar.f(x[[0, 1, 3]]), [150 * math.cos(0.4),
                                                        150 * math.sin(0.4), 0])
    np.testing.assert_allclose(planar.G(x[[0, 1, 3]]), [[0], [0], [GRAVITY / 150]])


def test_bounds_and_min_turn_radius():
    p = ModelParams()
    # R_min = V^2 / (g tan 80 deg) = 22500 / (9.80665 * 5.671282) = 404.558 m
    assert p.min_turn_radius == pytest.approx(404.558, abs=1e-3)
    lo, hi = Model3D(p).control_bounds()
    np.testing.assert_allclose(hi, [math.tan(math.radians(80)), math.radians(30)])
    np.testing.assert_allclose(lo, -hi)
    assert Model3D(p).state_bounds() == {4: pytest.approx(math.radians(5))}
    lo, hi = PlanarModel(p).control_bounds()
    np.testing.assert_allclose(hi, [5.671282], rtol=1e-6)
    assert PlanarModel(p).state_bounds() == {}


def test_bounds_follow_the_parameters():
    p = ModelParams(speed=25.0, bank_max=math.radians(45), gamma_max=math.radians(10),
                    gamma_rate_max=0.2)
    assert p.min_turn_radius == pytest.approx(625.0 / GRAVITY, rel=1e-12)  # tan 45 deg = 1
    lo, hi = Model3D(p).control_bounds()
    np.testing.assert_allclose(hi, [1.0, 0.2])
    assert Model3D(p).state_bounds()[4] == pytest.approx(math.radians(10))


def test_full_vector_round_trip():
    planar = PlanarModel()
    full = np.array([1.0, 2.0, 3.0, 0.5, 0.1])
    np.testing.assert_array_equal(planar.from_full(full), [1.0, 2.0, 0.5])
    np.testing.assert_array_equal(planar.to_full(planar.from_full(full)), [1, 2, 0, 0.5, 0])
    m3 = Model3D()
    np.testing.assert_array_equal(m3.to_full(m3.from_full(full)), full)


def test_bank_from_control_is_atan():
    assert PlanarModel().bank_from_control(np.array([1.0])) == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("bad", [dict(speed=0.0), dict(speed=math.nan), dict(gravity=-1.0),
                                 dict(bank_max=math.radians(90)), dict(bank_max=0.0),
                                 dict(gamma_max=0.0), dict(gamma_rate_max=-0.1),
                                 dict(speed=math.inf)])
def test_bad_model_parameters_are_rejected(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        ModelParams(**bad)


def test_make_model():
    assert isinstance(make_model("planar"), PlanarModel)
    assert isinstance(make_model("3d"), Model3D)
    with pytest.raises(ValueError, match="unknown model 'helicopter'"):
        make_model("helicopter")


def test_lie_terms_are_lie_drift_and_w_rows_exactly():
    # The control step's one call (one cos and sin of psi) gives the same floats.
    rng = np.random.default_rng(8)
    for model in (PlanarModel(ModelParams(wind=(2.0, -1.0))),
                  Model3D(ModelParams(wind=(4.0, 3.0)))):
        for _ in range(500):
            x = rng.uniform(-10.0, 10.0, model.n).tolist()
            assert model.lie_terms(x) == (model.lie_drift(x), model.w_rows(x))

"""Lu's predictive control law, the adaptive prediction interval, and the bounds.

The law is checked against a brute-force minimiser of the cost J written out here
(METHOD.md eq. 11) -- a dense grid with repeated local refinement, no closed form --
and the adaptive step against a finite difference of the minimal cost J*(h).
"""

import math

import numpy as np
import pytest

from liepc_guidance.core.controller import (
    AdaptiveStep,
    LiePredictiveController,
    Weights,
    paper_weights,
)
from liepc_guidance.core.guidance import AircraftState, Guidance, GuidanceConfig
from liepc_guidance.core.mission import parse_mission
from liepc_guidance.core.models import Model3D, ModelParams, PlanarModel
from liepc_guidance.core.references import RefSample
from liepc_guidance.core.types import FlyableParams
from liepc_guidance.tools.simulator import simulate
from sim_node.plant import Plant, PlantParams

RMIN = ModelParams().min_turn_radius
TAN80 = math.tan(math.radians(80.0))
RATE30 = math.radians(30.0)
GAMMA5 = math.radians(5.0)


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def paper_q(model, h: float, e: np.ndarray) -> np.ndarray:
    """The paper's Q, written out.

    Planar diag(1, 1, 0.01 h^2) (eq. 30); 3D diag(1, 1, 1/(|e_z| + 1e-6), h^2, h^2)
    (eq. 51, 59).
    """
    if model.n == 3:
        return np.array([1.0, 1.0, 0.01 * h * h])
    return np.array([1.0, 1.0, 1.0 / (abs(e[2]) + 1e-6), h * h, h * h])


class Cost:
    """J(u) = 1/2 e(t+h)^T Q e(t+h) + 1/2 u^T R u with the Taylor predictions (eq. 3-11)."""

    def __init__(self, model, x, ref: RefSample, h: float, q_of, r_diag):
        qd = ref.derivs[:, model.reference_index]
        e = x - qd[0]
        e[model.angle_mask] = wrap(e[model.angle_mask])
        r = model.relative_degree
        d = h * qd[1] + np.where(r >= 2, h * h / 2.0, 0.0) * qd[2]
        self.free = e + model.z(x, h) - d
        self.lw = model.Lambda(h)[:, None] * model.W(x)
        self.q = q_of(model, h, e)
        self.r = np.asarray(r_diag, dtype=float)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """J for a batch of controls u (..., m)."""
        en = self.free + u @ self.lw.T
        return 0.5 * np.sum(self.q * en * en, axis=-1) + 0.5 * np.sum(self.r * u * u, axis=-1)

    def lstsq_minimum(self) -> float:
        """min_u J by least squares on the stacked residual [sqrt(Q) e(t+h); sqrt(R) u]."""
        a = np.vstack([np.sqrt(self.q)[:, None] * self.lw, np.diag(np.sqrt(self.r))])
        b = -np.concatenate([np.sqrt(self.q) * self.free, np.zeros(len(self.r))])
        u = np.linalg.lstsq(a, b, rcond=None)[0]
        return float(self(u))


def brute_force_minimum(cost: Cost, m: int, span: float = 200.0) -> np.ndarray:
    """argmin J by a dense grid around 0, then grids shrinking around the best point."""
    centre, half = np.zeros(m), span
    points = 401 if m == 1 else 81
    for _ in range(60):
        axes = [np.linspace(c - half, c + half, points) for c in centre]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, m)
        centre = grid[np.argmin(cost(grid))]
        half *= 6.0 / (points - 1)  # keep +-3 grid spacings around the best point
        if half < 1e-12:
            break
    return centre


def assert_is_the_minimiser(u_law: np.ndarray, cost: "Cost", m: int) -> None:
    """u_law equals the brute-force argmin, to the precision J can be evaluated at.

    Evaluating J in doubles resolves u only to ~sqrt(eps J / curvature), about 1e-6 for
    J ~ 1e3, hence the tolerance; and the law must do at least as well as the search.
    """
    best = brute_force_minimum(cost, m)
    j_best = float(cost(best))
    np.testing.assert_allclose(u_law, best, rtol=1e-6, atol=1e-6 * max(1.0, math.sqrt(j_best)))
    assert float(cost(np.asarray(u_law))) <= j_best * (1 + 1e-13) + 1e-300
    assert np.abs(best).max() > 1e-3  # not a trivial case


def random_case(model, rng: np.random.Generator):
    """A state and a reference a few tens of metres / degrees away (unsaturated)."""
    q = np.zeros((3, 5))
    q[0] = [rng.uniform(-2e3, 2e3), rng.uniform(-2e3, 2e3), rng.uniform(0, 1e3),
            rng.uniform(-math.pi, math.pi), rng.uniform(-0.05, 0.05)]
    q[1] = [rng.uniform(-150, 150), rng.uniform(-150, 150), rng.uniform(-5, 5),
            rng.uniform(-0.1, 0.1), 0.0]
    q[2] = [rng.uniform(-20, 20), rng.uniform(-20, 20), 0.0, 0.0, 0.0]
    full = q[0] + np.array([*rng.uniform(-40, 40, 3), rng.uniform(-0.3, 0.3),
                            rng.uniform(-0.03, 0.03)])
    full[3] = wrap(full[3] + 2 * math.pi * rng.integers(-2, 3))  # angles come in any turn
    return model.from_full(full), RefSample(q)


CUSTOM = Weights(q_coeff=(2.0, 0.5, 0.3), q_h_power=(0.0, 1.0, 2.0), r_diag=(0.7,))


def custom_q(model, h, e):
    return np.array([2.0, 0.5 * h, 0.3 * h * h])


@pytest.mark.parametrize("model_name", ["planar", "3d", "planar-custom"])
def test_law_equals_a_brute_force_minimiser_of_j(model_name):
    model = Model3D() if model_name == "3d" else PlanarModel()
    weights, q_of, r_diag = ((CUSTOM, custom_q, (0.7,)) if model_name.endswith("custom")
                             else (paper_weights(model.name), paper_q, (1.0,) * model.m))
    rng = np.random.default_rng(11)
    for h in (0.3, 0.5, 1.1):
        ctrl = LiePredictiveController(model, weights, h=h)
        for _ in range(4):
            x, ref = random_case(model, rng)
            result = ctrl.compute(0.0, x, ref, dt=0.0)
            cost = Cost(model, x, ref, h, q_of, r_diag)
            assert_is_the_minimiser(result.u_unsaturated, cost, model.m)
            assert result.cost == pytest.approx(float(cost(result.u_unsaturated)), rel=1e-9)


def altitude_row_cost(model, x, ref: RefSample, h: float, h_alt: float) -> Cost:
    """J with the altitude rows (z, gamma) predicted over ``h_alt``, the others over h.

    Each row of eq. 11 written out for its own interval: the rows of the two costs built
    with h and with ``h_alt``, Q's h-dependent entries included.
    """
    cost, alt = (Cost(model, x, ref, hh, paper_q, (1.0, 1.0)) for hh in (h, h_alt))
    rows = [2, 4]
    cost.free[rows], cost.lw[rows], cost.q[rows] = alt.free[rows], alt.lw[rows], alt.q[rows]
    return cost


def test_altitude_rows_with_their_own_interval_are_a_minimiser_of_their_j():
    model = Model3D()
    rng = np.random.default_rng(5)
    for h, h_alt in ((2.0, 0.4), (0.5, 1.5)):
        ctrl = LiePredictiveController(model, paper_weights("3d"), h=h, altitude_h=h_alt)
        plain = LiePredictiveController(model, paper_weights("3d"), h=h)
        for _ in range(4):
            x, ref = random_case(model, rng)
            u = ctrl.compute(0.0, x, ref, dt=0.0).u_unsaturated
            assert_is_the_minimiser(u, altitude_row_cost(model, x, ref, h, h_alt), model.m)
            assert not np.allclose(u, plain.compute(0.0, x, ref, dt=0.0).u_unsaturated)
    # altitude_h = h is the paper's law, bit for bit
    same = LiePredictiveController(model, paper_weights("3d"), h=0.7, altitude_h=0.7)
    x, ref = random_case(model, rng)
    np.testing.assert_array_equal(
        same.compute(0.0, x, ref, dt=0.0).u_unsaturated,
        LiePredictiveController(model, paper_weights("3d"), h=0.7).compute(
            0.0, x, ref, dt=0.0).u_unsaturated)
    with pytest.raises(ValueError, match="altitude_h"):
        LiePredictiveController(model, paper_weights("3d"), altitude_h=-1.0)


def test_error_dependent_q_changes_the_command():
    # With Q_z = 1/(|e_z| + eps) the altitude weight grows as the error shrinks. Level at
    # psi = 0 below the reference by dz, only the z and gamma rows involve u2:
    # Lambda W = h^2/2 V = 18.75 (z) and h = 0.5 (gamma, Q = h^2), so by hand
    # u2 = -18.75 Q_z dz / (18.75^2 Q_z + 0.5^2 * 0.25 + 1).
    model = Model3D()
    ctrl = LiePredictiveController(model, paper_weights("3d"), h=0.5)
    ref = RefSample(np.zeros((3, 5)))
    commands = []
    for dz in (-100.0, -1.0):
        x = np.array([0.0, 0.0, dz, 0.0, 0.0])
        u = ctrl.compute(0.0, x, ref, dt=0.0).u_unsaturated
        assert_is_the_minimiser(u, Cost(model, x, ref, 0.5, paper_q, (1.0, 1.0)), 2)
        qz = 1.0 / (abs(dz) + 1e-6)
        assert u[1] == pytest.approx(-18.75 * qz * dz / (18.75**2 * qz + 0.0625 + 1.0), rel=1e-12)
        commands.append(u[1])
    # 4.0956 and 0.0532 rad/s: a ratio of 0.0130, where a constant Q gives 0.01 exactly.
    assert commands[1] / commands[0] == pytest.approx(0.01298, abs=1e-4)


def test_angles_are_wrapped_in_the_error():
    ctrl = LiePredictiveController(PlanarModel(), paper_weights("planar"))
    e = ctrl.error(np.array([0.0, 0.0, math.pi - 0.1]), np.array([0.0, 0.0, -math.pi + 0.1]))
    assert e[2] == pytest.approx(-0.2)
    e = ctrl.error(np.array([1.0, 2.0, 7 * math.pi]), np.array([0.0, 0.0, 0.0]))
    np.testing.assert_allclose(e[:2], [1.0, 2.0])
    assert abs(e[2]) == pytest.approx(math.pi)


# -- adaptive prediction interval -----------------------------------------------------
def j_star(model, x, ref, h, weights_q=paper_q):
    return Cost(model, x, ref, h, weights_q, (1.0,) * model.m).lstsq_minimum()


@pytest.mark.parametrize("model_name", ["planar", "3d"])
def test_adaptive_step_moves_h_against_the_gradient_of_j(model_name):
    model = Model3D() if model_name == "3d" else PlanarModel()
    rng = np.random.default_rng(12)
    for _ in range(5):
        x, ref = random_case(model, rng)
        h0 = 0.6
        delta = 1e-5
        grad = (j_star(model, x, ref, h0 + delta) - j_star(model, x, ref, h0 - delta)) / (2 * delta)
        alpha = 2e-3 / abs(grad)  # a step of 2 ms
        ctrl = LiePredictiveController(model, paper_weights(model.name), h=h0,
                                       adaptive=AdaptiveStep(enabled=True, alpha_initial=alpha,
                                                             alpha_final=alpha / 100))
        ctrl.reset(0.0)
        result = ctrl.compute(1.0, x, ref, dt=0.0)
        assert result.h == ctrl.h
        assert ctrl.h - h0 == pytest.approx(-alpha * grad, rel=1e-3)
        assert j_star(model, x, ref, ctrl.h) < j_star(model, x, ref, h0)
        # The control is the law's at the updated h.
        fixed = LiePredictiveController(model, paper_weights(model.name), h=ctrl.h)
        np.testing.assert_allclose(result.u_unsaturated,
                                   fixed.compute(1.0, x, ref, 0.0).u_unsaturated, rtol=1e-12)


def test_step_size_switches_twenty_seconds_after_the_leg_start():
    assert (AdaptiveStep().alpha_initial, AdaptiveStep().alpha_final,
            AdaptiveStep().switch_time) == (0.01, 1e-4, 20.0)  # the paper's (31)-(32)
    model = PlanarModel()
    x, ref = random_case(model, np.random.default_rng(13))
    grad_scale = abs(j_star(model, x, ref, 0.6 + 1e-5) - j_star(model, x, ref, 0.6 - 1e-5)) / 2e-5
    adaptive = AdaptiveStep(enabled=True, alpha_initial=1e-3 / grad_scale,
                            alpha_final=1e-5 / grad_scale)

    def step_at(t: float, leg_start: float) -> float:
        ctrl = LiePredictiveController(model, paper_weights("planar"), h=0.6, adaptive=adaptive)
        ctrl.reset(leg_start)
        ctrl.compute(t, x, ref, dt=0.0)
        return ctrl.h - 0.6

    early, late = step_at(119.99, 100.0), step_at(120.01, 100.0)
    assert abs(early) == pytest.approx(1e-3, rel=1e-3)
    assert early / late == pytest.approx(100.0, rel=1e-6)
    # A new leg restarts the schedule.
    assert step_at(125.0, 110.0) == pytest.approx(early, rel=1e-9)
    assert step_at(125.0, 100.0) == pytest.approx(late, rel=1e-9)


def test_each_leg_restarts_the_step_size_schedule():
    # Guidance level: the alpha schedule runs from the start of the active leg.
    doc = {"legs": [{"type": "waypoints", "waypoints": [[1500, 0, 0]]},
                    {"type": "loiter", "pattern": "circle", "center": [3000, 0], "radius": 1000,
                     "altitude": 0, "adaptive": False, "h": 0.8}]}
    guidance = Guidance(GuidanceConfig(model="3d"))
    plant = Plant(PlantParams(), np.zeros(5))
    guidance.start(parse_mission(doc, RMIN), 0.0, AircraftState(plant.measure()))
    leg_change = None
    for k in range(1500):
        t = 0.02 * k
        out = guidance.step(t, AircraftState(plant.measure(), plant.ground_velocity()), 0.02)
        if "leg 0 completed" in map(str, out.events):
            leg_change = t
            assert out.h == 0.8  # and the leg's own h
        plant.step(0.02, out.bank, out.gamma_rate)
    assert leg_change is not None and leg_change > 5.0
    assert guidance.law.controller.leg_start == leg_change


def test_h_stays_within_its_bounds():
    rng = np.random.default_rng(14)
    bounds = AdaptiveStep(enabled=True, h_min=0.2, h_max=1.2)  # the paper's alphas
    seen = []
    for model in (PlanarModel(), Model3D()):
        for _ in range(20):
            x, ref = random_case(model, rng)
            x[0] += rng.choice([-1.0, 1.0]) * rng.uniform(0, 3000)  # large errors too
            ctrl = LiePredictiveController(model, paper_weights(model.name),
                                           h=rng.uniform(0.2, 1.2), adaptive=bounds)
            for k in range(20):
                ctrl.compute(0.02 * k, x, ref, dt=0.02)
                assert 0.2 <= ctrl.h <= 1.2
                seen.append(ctrl.h)
    assert min(seen) == 0.2 and max(seen) == 1.2  # both bounds were pressed


def test_the_control_step_command_is_compute_s_control():
    # command() (the guidance step's) skips J and the result object, nothing else: the
    # same u, bit for bit, fixed or adaptive h, feed-forward or not, saturated or not,
    # with an altitude interval of its own or not (the one-pass two-control path too).
    rng = np.random.default_rng(21)
    for model in (PlanarModel(), Model3D(), Model3D(ModelParams(wind=(4.0, -3.0)))):
        for adaptive, ff, alt in ((False, False, 0.0), (True, True, 0.0), (False, True, 0.0),
                                  (False, True, 0.4)):
            kw = {"h": 0.6, "adaptive": AdaptiveStep(enabled=adaptive), "feedforward": ff,
                  "altitude_h": alt}
            a = LiePredictiveController(model, paper_weights(model.name), **kw)
            b = LiePredictiveController(model, paper_weights(model.name), **kw)
            for k in range(30):
                x, ref = random_case(model, rng)
                x[0] += rng.uniform(-3000, 3000) if k % 3 == 0 else 0.0
                u = a.compute(0.02 * k, x, ref, dt=0.02).u
                assert b.command(0.02 * k, x.tolist(), ref, dt=0.02) == u.tolist()
                assert a.h == b.h


def test_the_two_control_path_is_the_general_one_bit_for_bit():
    # _evaluate_two (the 3D law's, unrolled) against the any-m loop and its 2 x 2 solve on
    # the same terms: u, the free responses and Q exactly equal, with a fixed altitude
    # interval or not, feed-forward or not, at several h (the cached powers too); W has
    # zero entries (skipped by both) and non-zero ones.
    rng = np.random.default_rng(33)
    model = Model3D(ModelParams(wind=(3.0, -2.0)))
    for altitude_h, ff in ((0.0, False), (0.0, True), (1.3, True)):
        ctrl = LiePredictiveController(model, paper_weights("3d"), h=0.5,
                                       feedforward=ff, altitude_h=altitude_h)
        for k in range(40):
            x, ref = random_case(model, rng)
            x_list = x.tolist()
            qd = ref.derivs.tolist()
            e = ctrl._error(x_list, qd[0])
            prep = ctrl._prepare(x_list, e, qd)
            d, w, qbase, u_ff, _ = prep
            for h in (0.5, 0.5 + 1e-3 * (k % 3), 2.0):
                rows_h, lam = ctrl._powers(h)
                two = ctrl._evaluate_two(e, d, w, qbase, u_ff, rows_h, lam)
                assert two == ctrl._evaluate_any(e, d, w, qbase, u_ff, rows_h, lam)
                assert ctrl._powers(h) == LiePredictiveController(
                    model, paper_weights("3d"), altitude_h=altitude_h)._powers(h)
            flat = [v for row in w for v in row]
            assert 0.0 in flat and any(flat)


def test_fixed_h_does_not_move():
    model = Model3D()
    ctrl = LiePredictiveController(model, paper_weights("3d"), h=0.7)
    for x, ref in (random_case(model, np.random.default_rng(s)) for s in range(5)):
        assert ctrl.compute(0.0, x, ref, dt=0.02).h == 0.7


def test_h_history_is_observable_in_the_simulation():
    doc = {"legs": [{"type": "loiter", "pattern": "circle", "center": [0, 0], "radius": 1000,
                     "altitude": 0, "duration": 40, "entry": "paper", "phase": "time",
                     "adaptive": True, "h": 0.5}]}
    # max_change limits each update (the raw gradient of J is in m^2/s: with the paper's
    # alpha = 0.01 an unlimited step jumps straight to a bound).
    config = GuidanceConfig(model="planar", weights=paper_weights("planar"),
                            adaptive=AdaptiveStep(h_min=0.1, h_max=1.5, max_change=0.002))
    result = simulate(parse_mission(doc, RMIN), config, np.zeros(5), t_max=40)
    h = result.h[result.t < 40]
    assert h.shape == result.t[result.t < 40].shape
    assert np.all((h >= 0.1) & (h <= 1.5))
    assert np.ptp(h) > 0.05  # it adapted
    assert abs(h[0] - 0.5) <= 0.002 + 1e-12  # one step away from the leg's initial h
    assert np.abs(np.diff(h)).max() <= 0.002 + 1e-12
    # Fixed h on the same leg: the history is flat at the leg's h.
    doc["legs"][0]["adaptive"] = False
    fixed = simulate(parse_mission(doc, RMIN), config, np.zeros(5), t_max=5)
    np.testing.assert_array_equal(fixed.h, 0.5)


# -- saturation and the gamma state bound ---------------------------------------------
def test_controls_are_saturated_to_their_bounds():
    rng = np.random.default_rng(15)
    model = Model3D()
    ctrl = LiePredictiveController(model, paper_weights("3d"), h=0.5)
    saturated = 0
    for _ in range(200):
        x, ref = random_case(model, rng)
        x[:3] += rng.uniform(-5000, 5000, 3)
        x[4] = rng.uniform(-0.04, 0.04)  # inside the gamma bound with margin
        r = ctrl.compute(0.0, x, ref, dt=0.02)
        assert abs(r.u[0]) <= TAN80 * (1 + 1e-12) and abs(r.u[1]) <= RATE30 * (1 + 1e-12)
        saturated += bool(np.any(np.abs(r.u - r.u_unsaturated) > 0))
        if abs(r.u_unsaturated[0]) <= TAN80:
            assert r.u[0] == r.u_unsaturated[0]
    assert saturated > 50  # the bounds were exercised


def test_planar_bank_is_saturated_at_80_degrees():
    model = PlanarModel()
    ctrl = LiePredictiveController(model, paper_weights("planar"), h=0.5)
    r = ctrl.compute(0.0, np.array([0.0, 0.0, 0.0]), RefSample(
        np.array([[0, 3000, 0, math.pi / 2, 0], [0] * 5, [0] * 5], dtype=float)), dt=0.02)
    assert r.u_unsaturated[0] > TAN80 and r.u[0] == pytest.approx(TAN80)


def climb_reference(z: float) -> RefSample:
    return RefSample(np.array([[2000.0, 0.0, z, 0.0, 0.2], [0.0] * 5, [0.0] * 5]))


@pytest.mark.parametrize("dt", [0.02, 0.1])
def test_gamma_cannot_leave_its_bound_over_the_control_period(dt):
    model = Model3D()
    ctrl = LiePredictiveController(model, paper_weights("3d"), h=0.5)
    for gamma in (0.0, GAMMA5 - 0.002, GAMMA5):
        x = np.array([0.0, 0.0, 0.0, 0.0, gamma])
        r = ctrl.compute(0.0, x, climb_reference(1000.0), dt=dt)
        assert r.u_unsaturated[1] > (GAMMA5 - gamma) / dt  # it wants to climb harder
        assert gamma + dt * r.u[1] <= GAMMA5 + 1e-12
        assert gamma + dt * r.u[1] == pytest.approx(min(GAMMA5, gamma + dt * RATE30))
        r = ctrl.compute(0.0, -x, climb_reference(-1000.0), dt=dt)
        assert -gamma + dt * r.u[1] >= -GAMMA5 - 1e-12


@pytest.mark.parametrize("gamma_deg", [8.0, -8.0, 20.0])
def test_from_beyond_the_gamma_bound_the_control_drives_it_back(gamma_deg):
    model = Model3D()
    ctrl = LiePredictiveController(model, paper_weights("3d"), h=0.5)
    gamma = math.radians(gamma_deg)
    # The reference asks for even more of the same climb or dive.
    r = ctrl.compute(0.0, np.array([0.0, 0.0, 0.0, 0.0, gamma]),
                     climb_reference(math.copysign(5000.0, gamma)), dt=0.02)
    assert r.u[1] == pytest.approx(-math.copysign(RATE30, gamma))


def test_closed_loop_gamma_bound_is_the_controllers_not_only_the_plants():
    # The plant allows 20 deg: any respect of the 5 deg bound comes from the controller.
    doc = {"legs": [{"type": "waypoints", "waypoints": [[1000, 0, 0], [1000, 1000, 1000]]}]}
    config = GuidanceConfig(model="3d", weights=paper_weights("3d"), h=0.5,
                            flyable=FlyableParams.off())
    loose = PlantParams(gamma_max=math.radians(20.0))
    result = simulate(parse_mission(doc, RMIN), config, np.array([0, 0, 0, 0, 0.12]),
                      t_max=40, plant=loose)
    gamma = result.state[:, 4]
    back = np.argmax(np.abs(gamma) <= GAMMA5 + 1e-12)
    # From 6.9 deg the controller descends at 30 deg/s: inside within 2 steps (0.04 s).
    assert back <= 4
    assert np.all(np.diff(gamma[:back + 1]) < 0)
    assert np.all(np.abs(gamma[back:]) <= GAMMA5 + 1e-12)
    assert gamma[back:].max() == pytest.approx(GAMMA5)  # the climb does press the bound


# -- construction errors --------------------------------------------------------------
def test_bad_construction_is_rejected():
    with pytest.raises(ValueError, match="weights do not match"):
        LiePredictiveController(Model3D(), paper_weights("planar"))
    with pytest.raises(ValueError, match="positive"):
        LiePredictiveController(PlanarModel(), paper_weights("planar"), h=0.0)
    with pytest.raises(ValueError, match="h_min"):
        AdaptiveStep(h_min=1.0, h_max=0.5)
    with pytest.raises(ValueError):
        AdaptiveStep(alpha_initial=-1.0)
    with pytest.raises(ValueError):
        Weights(q_coeff=(1.0, -1.0), q_h_power=(0, 0), r_diag=(1.0,))
    with pytest.raises(ValueError):
        Weights(q_coeff=(1.0,), q_h_power=(0,), r_diag=(0.0,))
    with pytest.raises(ValueError, match="equal lengths"):
        Weights(q_coeff=(1.0, 1.0), q_h_power=(0,), r_diag=(1.0,))


def test_weights_q_diag_formula():
    w = Weights(q_coeff=(1.0, 2.0, 3.0), q_h_power=(0.0, 1.0, 2.0), r_diag=(1.0,),
                q_error_power=(0.0, 0.0, 1.0), eps=1e-3)
    np.testing.assert_allclose(w.q_diag(0.5, np.array([9.0, 9.0, -2.0])),
                               [1.0, 1.0, 3.0 * 0.25 / 2.001])


def _saturate_with_min_max(ctrl, x, u, dt, w, drift):
    """The saturation as min()/max() calls (its form before the comparisons)."""
    lo, hi = list(ctrl._lo), list(ctrl._hi)
    if ctrl._bounded and dt > 0:
        for i, j, bound in ctrl._bounded:
            gain = w[i][j] * dt
            a = (-bound - x[i] - dt * drift[i]) / gain
            b = (bound - x[i] - dt * drift[i]) / gain
            a, b = min(a, b), max(a, b)
            lo[j] = min(max(lo[j], a), hi[j])
            hi[j] = max(min(hi[j], b), lo[j])
    return [min(max(uj, lj), hj) if math.isfinite(uj) else 0.0
            for uj, lj, hj in zip(u, lo, hi, strict=True)]


def test_the_saturation_is_min_and_max_exactly():
    # Comparisons instead of min()/max() calls (and unrolled for two controls): the same
    # float, signed zeros, infinities and NaN included (repr tells -0.0 from 0.0), or the
    # same exception.
    rng = np.random.default_rng(5)
    ctrl = LiePredictiveController(Model3D(), paper_weights("3d"))
    gmax = Model3D().params.gamma_max
    special = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e300, -1e300, gmax, -gmax, 5.67]

    def pick(lo, hi):
        return float(rng.choice(special)) if rng.random() < 0.3 else float(rng.uniform(lo, hi))

    def outcome(fn, *args):
        try:
            return repr(fn(*args))
        except ArithmeticError as exc:
            return type(exc).__name__

    for _ in range(20000):
        x = [0.0, 0.0, 0.0, 0.0, pick(-0.2, 0.2)]
        u = [pick(-10.0, 10.0), pick(-1.0, 1.0)]
        w = [[0.0, 0.0], [0.0, 0.0], [0.0, 150.0], [0.06, 0.0],
             [0.0, float(rng.choice([1.0, -1.0, 0.0, 1e-300]))]]
        drift = [0.0, 0.0, 0.0, 0.0, pick(-1.0, 1.0)]
        dt = float(rng.choice([0.02, 0.0, -0.02, 1e-9]))
        expected = outcome(_saturate_with_min_max, ctrl, x, u, dt, w, drift)
        assert outcome(ctrl._saturate, x, u, dt, (None, w, None, None, drift)) == expected
        assert outcome(ctrl._saturate_two, x, *u, dt, w, drift) == expected

"""Lu's nonlinear predictive controller with the adaptive prediction interval.

The control law (METHOD.md eq. 13), for any control-affine :class:`Model`:

    u = -[(Lambda W)^T Q (Lambda W) + R]^-1 (Lambda W)^T Q [e + z(x,h) - d(t,h)]

``e = x - q`` with angle components wrapped to (-pi, pi]. The result is saturated to
the model's control bounds, and the model's state bounds on relative-degree-one
states (the flight-path angle) are enforced through the control that drives them,
so that the state cannot leave its bound over the next control period.

The adaptive time-step (METHOD.md section 2, the paper's eq. 16 and 31-32) takes one
gradient step ``h <- h - alpha dJ/dh`` per control update, with ``alpha`` switching
from ``alpha_initial`` to ``alpha_final`` ``switch_time`` seconds into a leg, and
``dJ/dh`` a central difference of the whole cost (Q may depend on h).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from liepc_guidance.core.models import Model
from liepc_guidance.core.references import RefSample


@dataclass
class Weights:
    """Diagonal weights, possibly depending on h and on the error.

    ``Q_ii = q_coeff_i * h^q_h_power_i / (|e_i| + eps)^q_error_power_i`` and
    ``R = diag(r_diag)``. The paper's planar loiter weights (eq. 30) are
    ``q_coeff=(1, 1, 0.01), q_h_power=(0, 0, 2)``; the 3D weights (eq. 51, 59) are
    ``q_coeff=(1,)*5, q_h_power=(0, 0, 0, 2, 2), q_error_power=(0, 0, 1, 0, 0)``.
    """

    q_coeff: tuple[float, ...]
    q_h_power: tuple[float, ...]
    r_diag: tuple[float, ...]
    q_error_power: tuple[float, ...] | None = None
    eps: float = 1e-6

    def __post_init__(self) -> None:
        """Store arrays and check sizes and signs."""
        n = len(self.q_coeff)
        if self.q_error_power is None:
            self.q_error_power = (0.0,) * n
        if len(self.q_h_power) != n or len(self.q_error_power) != n:
            raise ValueError("q_coeff, q_h_power and q_error_power must have equal lengths")
        if any(c < 0 for c in self.q_coeff) or any(r <= 0 for r in self.r_diag):
            raise ValueError("Q coefficients must be >= 0 and R entries > 0")
        if self.eps <= 0:
            raise ValueError("eps must be positive")
        self._c = np.asarray(self.q_coeff, dtype=float)
        self._p = np.asarray(self.q_h_power, dtype=float)
        self._s = np.asarray(self.q_error_power, dtype=float)
        self._has_error_terms = bool(np.any(self._s))
        self.R = np.diag(np.asarray(self.r_diag, dtype=float))

    def q_diag(self, h: float, e: np.ndarray) -> np.ndarray:
        """Diagonal of Q at prediction interval ``h`` and error ``e``."""
        q = self._c * h**self._p
        if self._has_error_terms:
            q = q / (np.abs(e) + self.eps) ** self._s
        return q


def paper_weights(model_name: str) -> Weights:
    """The paper's weights for the planar loiter (eq. 30) or the 3D model (eq. 51)."""
    if model_name == "planar":
        return Weights(q_coeff=(1.0, 1.0, 0.01), q_h_power=(0.0, 0.0, 2.0), r_diag=(1.0,))
    return Weights(q_coeff=(1.0,) * 5, q_h_power=(0.0, 0.0, 0.0, 2.0, 2.0),
                   q_error_power=(0.0, 0.0, 1.0, 0.0, 0.0), r_diag=(1.0, 1.0))


@dataclass
class AdaptiveStep:
    """Parameters of the adaptive prediction interval (METHOD.md section 2).

    Attributes:
        enabled: run the gradient rule; otherwise h stays fixed.
        alpha_initial: step size for the first ``switch_time`` seconds of a leg.
        alpha_final: step size afterwards.
        switch_time: s.
        h_min, h_max: bounds of h, s.
        delta: half-width of the central difference, s.
        max_change: largest change of h in one update, s (0 = unlimited); a reading,
            since the raw gradient of J is in m^2/s and can be huge.
    """

    enabled: bool = False
    alpha_initial: float = 0.01
    alpha_final: float = 1e-4
    switch_time: float = 20.0
    h_min: float = 0.05
    h_max: float = 2.0
    delta: float = 1e-3
    max_change: float = 0.0

    def __post_init__(self) -> None:
        """Check that the interval and step sizes make sense."""
        if not 0 < self.h_min <= self.h_max:
            raise ValueError(f"need 0 < h_min <= h_max, got {self.h_min}, {self.h_max}")
        if self.alpha_initial < 0 or self.alpha_final < 0 or self.delta <= 0:
            raise ValueError("alpha must be >= 0 and delta > 0")


@dataclass
class ControlResult:
    """What one controller update produced (model units: u = [tan phi, gamma rate])."""

    u: np.ndarray
    u_unsaturated: np.ndarray
    h: float
    error: np.ndarray
    cost: float


ALTITUDE_STATES = ("z", "gamma")
"""States of the altitude channel (``LiePredictiveController.altitude_h``)."""


@dataclass
class LiePredictiveController:
    """Lu's predictive control law for any :class:`Model`, with optional adaptive h.

    ``altitude_h`` > 0 (s, beyond the paper): the altitude channel's states (z, gamma) are
    predicted over this fixed interval instead of h, each row of eq. 13 with its own
    ``Lambda_i`` and ``d_i``. One h couples the loops' speeds: a loiter's h of 2 s asks an
    altitude loop with a 1 s flight-path-angle time constant, which on JSBSim's c172x
    swings at 3 s with its pitch loop and tilts the lift, 0.24 m of cross-track with it
    (docs/GUIDANCE.md).
    """

    model: Model
    weights: Weights
    h: float = 0.5
    adaptive: AdaptiveStep = field(default_factory=AdaptiveStep)
    feedforward: bool = False
    altitude_h: float = 0.0

    def __post_init__(self) -> None:
        """Check dimensions and cache the model's structure."""
        if len(self.weights.q_coeff) != self.model.n or len(self.weights.r_diag) != self.model.m:
            raise ValueError(f"weights do not match model {self.model.name!r} "
                             f"(n={self.model.n}, m={self.model.m})")
        if not self.h > 0:
            raise ValueError(f"prediction interval h must be positive, got {self.h}")
        self.h0 = self.h
        self.leg_start = 0.0
        model = self.model
        self._n, self._m = model.n, model.m
        self._r = [int(k) for k in model.relative_degree]
        self._inv_fact = [1.0 / math.factorial(k) for k in range(max(self._r) + 1)]
        self._angle = [bool(a) for a in model.angle_mask]
        index = [int(i) for i in model.reference_index]
        # None: the model's states are the full [x, y, z, psi, gamma] (no selection).
        self._ref_index = None if index == list(range(5)) else index
        self._qc = [float(c) for c in self.weights.q_coeff]
        self._qp = [float(p) for p in self.weights.q_h_power]
        self._qs = [float(v) for v in self.weights.q_error_power]
        self._rd = [float(v) for v in self.weights.r_diag]
        # Per row: index, relative degree, angle, Q coefficient and powers (_command_two).
        self._rows = [(i, *row) for i, row in enumerate(
            zip(self._r, self._angle, self._qc, self._qs, self._qp, strict=True))]
        lo, hi = model.control_bounds()
        self._lo, self._hi = lo.tolist(), hi.tolist()
        self._bounded = self._bound_channels()
        self._ff = self._feedforward_channels()
        if not (self.altitude_h >= 0.0 and math.isfinite(self.altitude_h)):
            raise ValueError(f"altitude_h must be >= 0, got {self.altitude_h}")
        # Rows predicted over their own fixed interval (None: the law's h, adaptive or not).
        self._row_h: list[float | None] = [
            self.altitude_h if self.altitude_h > 0.0 and name in ALTITUDE_STATES else None
            for name in model.state_names]
        self._own_h = any(v is not None for v in self._row_h)
        self._powers_h, self._powers_value = math.nan, ([], [])   # _powers' last h (none)

    def _feedforward_channels(self) -> list[tuple[int, int, float]]:
        """(control, state, W entry) of relative-degree-one states driven by one control.

        The reference's own control (feed-forward) follows from them: on the reference
        ``q_i' = L_f x_i + W_ij u_j``.
        """
        channels = []
        w = self.model.W(np.zeros(self.model.n))
        for i, r in enumerate(self._r):
            nz = np.flatnonzero(w[i])
            if r == 1 and len(nz) == 1 and all(c[0] != int(nz[0]) for c in channels):
                channels.append((int(nz[0]), i, float(w[i, nz[0]])))
        return channels

    def feedforward_control(self, x: np.ndarray, qd: list[list[float]]) -> list[float]:
        """The reference's own control u_ff (model units), zero where no state says it.

        Beyond the paper: with ``feedforward`` the cost is ``(u - u_ff)^T R (u - u_ff)``,
        so holding a curved reference needs no standing error (the paper's R u^2 asks
        for one: it penalises the very bank a circle needs).
        """
        return self._feedforward(self.model.lie_drift(x)[0], qd)

    def _feedforward(self, drift: list[float], qd: list[list[float]]) -> list[float]:
        """:meth:`feedforward_control` from the first-order drift ``L_f x``."""
        u = [0.0] * self._m
        if not self.feedforward:
            return u
        for j, i, wij in self._ff:
            u[j] = (qd[1][i] - drift[i]) / wij
        return u

    def _bound_channels(self) -> list[tuple[int, int, float]]:
        """(state, control, bound) for state bounds enforceable through one control."""
        channels = []
        w = self.model.W(np.zeros(self.model.n))
        for i, bound in self.model.state_bounds().items():
            nz = np.flatnonzero(w[i])
            if self._r[i] != 1 or len(nz) != 1:
                raise ValueError(f"state bound on {self.model.state_names[i]!r} needs a "
                                 "relative-degree-one state driven by a single control")
            channels.append((i, int(nz[0]), float(bound)))
        return channels

    def hold_altitude(self, h: float | None) -> None:
        """Predict the altitude channel over ``h`` (s) whatever the law's h (None: release).

        For a law whose h is scaled for its lateral loop (core.lookahead's carrot factor):
        the altitude loop keeps the leg's. ``altitude_h`` > 0 wins.
        """
        hold = self.altitude_h if self.altitude_h > 0.0 else h
        rows = [hold if hold is not None and name in ALTITUDE_STATES else None
                for name in self.model.state_names]
        if rows != self._row_h:
            self._row_h, self._own_h = rows, hold is not None
            self._powers_h = math.nan   # the cached powers were the other rows'

    @property
    def altitude_interval(self) -> float:
        """Interval the altitude channel is predicted over now, s."""
        held = next((v for v in self._row_h if v is not None), None)
        return self.h if held is None else held

    def reset(self, t: float, h: float | None = None) -> None:
        """Start a new leg at time ``t`` (restarts the alpha schedule; optionally set h)."""
        self.leg_start = t
        if h is not None:
            self.h = h

    def error(self, x: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Tracking error e = x - q with angles wrapped to (-pi, pi]."""
        return np.array(self._error(list(map(float, x)), list(map(float, q))))

    def _error(self, x: list[float], q: list[float]) -> list[float]:
        e = [xi - qi for xi, qi in zip(x, q, strict=True)]
        for i, is_angle in enumerate(self._angle):
            if is_angle:
                e[i] = (e[i] + math.pi) % (2.0 * math.pi) - math.pi
        return e

    # The per-step work is split so that several h can be evaluated cheaply (the
    # adaptive step needs three): everything that does not depend on h is prepared once.
    def _prepare(self, x: np.ndarray | list[float], e: list[float],
                 qd: list[list[float]]) -> tuple:
        """h-independent terms: D_k,i = L_f^k x_i - q_i^(k) (k <= r_i), W, Q base, u_ff, L_f x."""
        drift = self.model.lie_drift(x)
        d = [[(drift[k - 1][i] - qd[k][i]) if k <= r else 0.0 for i, r in enumerate(self._r)]
             for k in range(1, len(self._inv_fact))]
        eps = self.weights.eps
        qbase = [c / (abs(ei) + eps) ** s if s else c
                 for c, s, ei in zip(self._qc, self._qs, e, strict=True)]
        return d, self.model.w_rows(x), qbase, self._feedforward(drift[0], qd), drift[0]

    def _evaluate(self, e: list[float], prep: tuple, h: float,
                  with_cost: bool = True) -> tuple[list[float], float]:
        """Unsaturated optimal u at interval h and the cost J(h) (METHOD.md eq. 11, 13).

        ``with_cost=False``: the cost is not computed (NaN); u alone is the command.
        """
        d, w, qbase, u_ff, _ = prep
        rows_h, lam = self._powers(h)
        solve = self._evaluate_two if self._m == 2 else self._evaluate_any
        u, free, qv = solve(e, d, w, qbase, u_ff, rows_h, lam)
        return u, self._cost(free, lam, qv, w, u, u_ff) if with_cost else math.nan

    def _evaluate_any(self, e: list[float], d: list[list[float]], w: list[list[float]],
                      qbase: list[float], u_ff: list[float], rows_h: list[list[float]],
                      lam: list[float]) -> tuple[list[float], list[float], list[float]]:
        """:meth:`_evaluate`'s normal equations for any number of controls (u, free, Q)."""
        m = self._m
        free, qv = self._free_response(e, d, qbase, rows_h)
        a = [[0.0] * m for _ in range(m)]
        b = [0.0] * m
        for fi, qi, li, wi in zip(free, qv, lam, w, strict=True):
            lq = li * qi
            for j, wij in enumerate(wi):
                if wij:
                    b[j] += lq * fi * wij
                    llq = li * lq * wij
                    aj = a[j]
                    for k, wik in enumerate(wi):
                        aj[k] += llq * wik
        rd = self._rd
        for j in range(m):
            a[j][j] += rd[j]
            b[j] -= rd[j] * u_ff[j]
        return _solve_small(a, b), free, qv

    def _free_response(self, e: list[float], d: list[list[float]], qbase: list[float],
                       rows_h: list[list[float]]) -> tuple[list[float], list[float]]:
        """Per row, the error predicted at h without control, and its weight Q_i.

        free_i = e_i + sum_k h_i^k / k! d_k,i; Q_i is scaled by h_i^qp_i where the weights
        ask for it. Both solvers take these (the same floats in the same order).
        """
        qp = self._qp
        free, qv = [], []
        for i, fi in enumerate(e):
            hi = rows_h[i]
            for k, row in enumerate(d, start=1):
                fi += hi[k] * row[i]
            free.append(fi)
            qv.append(qbase[i] * hi[1] ** qp[i] if qp[i] else qbase[i])
        return free, qv

    def _powers(self, h: float) -> tuple[list[list[float]], list[float]]:
        """Per row, h_i^k / k! (k = 0..max r), and Lambda_i = h_i^r_i / r_i! at interval h.

        Kept for the last h (the same every step unless h adapts; the adaptive step asks
        for three): the same numbers as computing them again.
        """
        if h != self._powers_h:
            inv_fact = self._inv_fact
            hk = [h**k * inv_fact[k] for k in range(len(inv_fact))]
            if self._own_h:
                rows_h = [hk if hi is None else [hi**k * inv_fact[k]
                                                 for k in range(len(inv_fact))]
                          for hi in self._row_h]
                lam = [rows_h[i][r] for i, r in enumerate(self._r)]
            else:
                rows_h = [hk] * self._n
                lam = [hk[r] for r in self._r]
            self._powers_h, self._powers_value = h, (rows_h, lam)
        return self._powers_value

    def _evaluate_two(self, e: list[float], d: list[list[float]], w: list[list[float]],
                      qbase: list[float], u_ff: list[float], rows_h: list[list[float]],
                      lam: list[float]) -> tuple[list[float], list[float], list[float]]:
        """:meth:`_evaluate`'s normal equations for two controls, unrolled (u, free, Q).

        The same products and sums in the same order as :meth:`_evaluate_any` and its
        2 x 2 solve (bit for bit,
        ``test_the_two_control_path_is_the_general_one_bit_for_bit``), without its inner
        Python loops: the 3D law's step evaluates this every control period.
        """
        free, qv = self._free_response(e, d, qbase, rows_h)
        return list(self._normal_two(free, qv, lam, w, u_ff)), free, qv

    def _normal_two(self, free: list[float], qv: list[float], lam: list[float],
                    w: list[list[float]], u_ff: list[float]) -> tuple[float, float]:
        """The two controls of the normal equations of rows (free response, Q, lambda, W).

        The one home of the unrolled 2 x 2 sums and solve (``_evaluate_two`` and
        ``_command_two``): the products and sums in :meth:`_evaluate_any`'s order.
        """
        a00 = a01 = a10 = a11 = b0 = b1 = 0.0
        for fi, qi, li, wi in zip(free, qv, lam, w, strict=True):
            lq = li * qi
            w0, w1 = wi
            if w0:
                b0 += lq * fi * w0
                llq = li * lq * w0
                a00 += llq * w0
                a01 += llq * w1
            if w1:
                b1 += lq * fi * w1
                llq = li * lq * w1
                a10 += llq * w0
                a11 += llq * w1
        rd = self._rd
        a00 += rd[0]
        b0 -= rd[0] * u_ff[0]
        a11 += rd[1]
        b1 -= rd[1] * u_ff[1]
        det = a00 * a11 - a01 * a10
        return -(a11 * b0 - a01 * b1) / det, -(a00 * b1 - a10 * b0) / det

    def _cost(self, free: list[float], lam: list[float], qv: list[float],
              w: list[list[float]], u: list[float], u_ff: list[float]) -> float:
        """J = 1/2 sum_i Q_i (free_i + lam_i W_i u)^2 + 1/2 sum_j R_j (u_j - u_ff,j)^2."""
        cost = 0.0
        for fi, li, qi, wi in zip(free, lam, qv, w, strict=True):
            wu = 0
            for wij, uj in zip(wi, u, strict=True):
                wu += wij * uj
            en = fi + li * wu
            cost += qi * en * en
        ru = 0
        for rj, uj, fj in zip(self._rd, u, u_ff, strict=True):
            ru += rj * (uj - fj) ** 2
        return 0.5 * (cost + ru)

    def cost(self, x: np.ndarray, e: np.ndarray, qd: np.ndarray, h: float) -> float:
        """J(h) = 1/2 e(t+h)^T Q e(t+h) + 1/2 u*^T R u* with u* = u*(h) unsaturated.

        ``qd`` holds the reference and its derivatives in model coordinates (3 x n).
        """
        e_list = [float(v) for v in e]
        return self._evaluate(e_list, self._prepare(x, e_list, np.asarray(qd).tolist()), h)[1]

    def _adapt(self, t: float, e: list[float], prep: tuple) -> None:
        ad = self.adaptive
        dh = ad.delta
        grad = (self._evaluate(e, prep, self.h + dh)[1]
                - self._evaluate(e, prep, self.h - dh)[1]) / (2 * dh)
        alpha = ad.alpha_initial if t - self.leg_start < ad.switch_time else ad.alpha_final
        step = alpha * grad
        if ad.max_change > 0:
            step = min(max(step, -ad.max_change), ad.max_change)
        if math.isfinite(step):
            self.h = min(max(self.h - step, ad.h_min), ad.h_max)

    def compute(self, t: float, x: np.ndarray, ref: RefSample, dt: float) -> ControlResult:
        """Control for state ``x`` (model coordinates) and reference ``ref`` at time ``t``.

        ``dt`` is the time the command will be held (the control period), used to keep
        bounded states inside their bounds.
        """
        u, u_raw, e, cost = self._solve(t, [float(v) for v in x], ref, dt, True)
        return ControlResult(u=np.array(u), u_unsaturated=np.array(u_raw), h=self.h,
                             error=np.array(e), cost=cost)

    def command(self, t: float, x: list[float], ref: RefSample, dt: float) -> list[float]:
        """The saturated control of :meth:`compute` alone (model units), for the control step.

        ``x`` as plain floats; no :class:`ControlResult`, no cost J (a third of the work).
        Two controls and a fixed h (the 3D law's every step): :meth:`_command_two`.
        """
        if self._m == 2 and not self.adaptive.enabled:
            return self._command_two(x, ref.rows(), dt)
        return self._solve(t, x, ref, dt, False)[0]

    def _command_two(self, x: list[float], derivs: list[list[float]],
                     dt: float) -> list[float]:
        """:meth:`command` for two controls at a fixed h, in one pass over the rows.

        The same floating-point operations in the same order as :meth:`_solve`
        (``_error``, ``_prepare``, ``_free_response``, ``_evaluate_two``, ``_saturate``;
        ``test_the_control_step_command_is_compute_s_control``), without most of the
        lists built between them: per row the error, the free response and its weight,
        then the normal equations (:meth:`_normal_two`, shared with ``_evaluate_two``).
        """
        index = self._ref_index
        qd = derivs if index is None else [[row[i] for i in index] for row in derivs]
        drift, w = self.model.lie_terms(x)
        rows_h, lam = (self._powers_value if self.h == self._powers_h
                       else self._powers(self.h))
        eps = self.weights.eps
        free: list[float] = []
        qv: list[float] = []
        second = len(self._inv_fact) == 3   # relative degrees up to 2 (both models)
        if second:
            (q0, q1, q2), (f1, f2) = qd, drift
        for i, r, angle, c, s, qp in self._rows:
            ei = x[i] - q0[i] if second else x[i] - qd[0][i]
            if angle:
                ei = (ei + math.pi) % (2.0 * math.pi) - math.pi
            hi = rows_h[i]
            if second:   # fi = e + h d1 + h^2/2 d2, summed in _free_response's order
                fi = (ei + hi[1] * ((f1[i] - q1[i]) if r >= 1 else 0.0)
                      + hi[2] * ((f2[i] - q2[i]) if r >= 2 else 0.0))
            else:
                fi = ei
                for k in range(1, len(self._inv_fact)):
                    fi += hi[k] * ((drift[k - 1][i] - qd[k][i]) if k <= r else 0.0)
            qi = c / (abs(ei) + eps) ** s if s else c
            if qp:
                qi = qi * hi[1] ** qp
            free.append(fi)
            qv.append(qi)
        u0, u1 = self._normal_two(free, qv, lam, w, self._feedforward(drift[0], qd))
        return self._saturate_two(x, u0, u1, dt, w, drift[0])

    def _saturate_two(self, x: list[float], u0: float, u1: float, dt: float,
                      w: list[list[float]], drift: list[float]) -> list[float]:
        """:meth:`_saturate` of two controls, unrolled (the same comparisons)."""
        (lo0, lo1), (hi0, hi1) = self._bounds(x, dt, w, drift)
        if math.isfinite(u0):
            u0 = lo0 if lo0 > u0 else u0
            u0 = hi0 if hi0 < u0 else u0
        else:
            u0 = 0.0
        if math.isfinite(u1):
            u1 = lo1 if lo1 > u1 else u1
            u1 = hi1 if hi1 < u1 else u1
        else:
            u1 = 0.0
        return [u0, u1]

    def _solve(self, t: float, x: list[float], ref: RefSample, dt: float,
               with_cost: bool) -> tuple[list[float], list[float], list[float], float]:
        """(u, u unsaturated, e, J) for the model state ``x`` (see :meth:`compute`)."""
        derivs = ref.derivs.tolist()
        index = self._ref_index
        qd = derivs if index is None else [[row[i] for i in index] for row in derivs]
        e = self._error(x, qd[0])
        prep = self._prepare(x, e, qd)
        if self.adaptive.enabled:
            self._adapt(t, e, prep)
        u_raw, cost = self._evaluate(e, prep, self.h, with_cost)
        return self._saturate(x, u_raw, dt, prep), u_raw, e, cost

    def _saturate(self, x: list[float], u: list[float], dt: float,
                  prep: tuple) -> list[float]:
        """u clipped to the control bounds and to the state bounds' (``prep``: W, L_f x).

        Written with comparisons, not min()/max() calls: ``b if b < a else a`` is
        ``min(a, b)`` and ``b if b > a else a`` is ``max(a, b)`` exactly (NaN and signed
        zeros included: both keep the first argument unless the second compares).
        """
        lo, hi = self._bounds(x, dt, prep[1], prep[4])
        out = []
        for uj, lj, hj in zip(u, lo, hi, strict=True):
            if math.isfinite(uj):
                uj = lj if lj > uj else uj
                out.append(hj if hj < uj else uj)
            else:
                out.append(0.0)
        return out

    def _bounds(self, x: list[float], dt: float, w: list[list[float]],
                drift: list[float]) -> tuple[list[float], list[float]]:
        """(lower, upper) control bounds with the state bounds' over ``dt``.

        Not to be written to: the controller's own lists when no state bound applies.
        """
        if not (self._bounded and dt > 0):
            return self._lo, self._hi
        lo, hi = self._lo[:], self._hi[:]
        for i, j, bound in self._bounded:
            gain = w[i][j] * dt
            xi = x[i]
            a = (-bound - xi - dt * drift[i]) / gain
            b = (bound - xi - dt * drift[i]) / gain
            a, b = (b if b < a else a), (b if b > a else a)
            # Already outside the bound: drive back as hard as allowed.
            lj, hj = lo[j], hi[j]
            lj = a if a > lj else lj
            lo[j] = lj = hj if hj < lj else lj
            hj = b if b < hj else hj
            hi[j] = lj if lj > hj else hj
        return lo, hi


def _solve_small(a: list[list[float]], b: list[float]) -> list[float]:
    """Solve a u = -b for the (symmetric positive definite) m x m matrix ``a``."""
    m = len(b)
    if m == 1:
        return [-b[0] / a[0][0]]
    if m == 2:
        det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
        return [-(a[1][1] * b[0] - a[0][1] * b[1]) / det,
                -(a[0][0] * b[1] - a[1][0] * b[0]) / det]
    return (-np.linalg.solve(np.array(a), np.array(b))).tolist()

"""Kinematic guidance models, affine in the control, with their Lie derivatives.

Both models describe a fixed-wing aircraft flying at constant airspeed ``V`` in an
ENU frame (REP-103): x east, y north, z up, heading ``psi`` measured from +x
counter-clockwise, so that ``x' = V cos psi``.

A model exposes what Lu's predictive controller needs (METHOD.md section 1):

* ``f(x)``, ``G(x)`` of ``x' = f(x) + G(x) u``;
* the relative degree ``r_i`` of every state;
* ``z(x, h) = sum_{k=1..r_i} h^k/k! L_f^k x_i`` (the free response over ``h``);
* ``Lambda(h) = diag(h^r_i / r_i!)`` and ``W(x)``, row ``i`` = ``L_G L_f^(r_i-1) x_i``;
* control bounds and state bounds.

States are indexed into the *full* reference vector ``[x, y, z, psi, gamma]`` through
``reference_index`` so references are written once for both models.

The wind drift extension (``wind``) adds a constant ``(wx, wy)`` to ``x'`` and ``y'``:
it only enters ``L_f x`` and ``L_f y`` (the drift is constant, so ``L_f^2`` is
unchanged), which keeps the structure of the paper's law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

GRAVITY = 9.80665  # m/s^2


@dataclass
class ModelParams:
    """Physical parameters and bounds shared by both models.

    Attributes:
        speed: airspeed V in m/s.
        gravity: g in m/s^2.
        bank_max: bank bound |phi| <= bank_max, rad.
        gamma_max: flight-path-angle state bound |gamma| <= gamma_max, rad (3D only).
        gamma_rate_max: |gamma'| = |u2| bound, rad/s (3D only).
        wind: constant wind (wx, wy) in m/s used by the prediction (zero = the paper's).
    """

    speed: float = 150.0
    gravity: float = GRAVITY
    bank_max: float = math.radians(80.0)
    gamma_max: float = math.radians(5.0)
    gamma_rate_max: float = math.radians(30.0)
    wind: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        """Validate the values (a guidance law with V <= 0 is meaningless)."""
        checks = {
            "speed": self.speed > 0.0,
            "gravity": self.gravity > 0.0,
            "bank_max": 0.0 < self.bank_max < math.pi / 2,
            "gamma_max": 0.0 < self.gamma_max < math.pi / 2,
            "gamma_rate_max": self.gamma_rate_max > 0.0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not ok or not math.isfinite(value):
                raise ValueError(f"model parameter {name}={value!r} is out of range")
        self.wind = (float(self.wind[0]), float(self.wind[1]))

    @property
    def min_turn_radius(self) -> float:
        """R_min = V^2 / (g tan phi_max), m (METHOD.md eq. 36)."""
        return self.speed**2 / (self.gravity * math.tan(self.bank_max))


@dataclass
class Model:
    """Base class: a control-affine kinematic model ``x' = f(x) + G(x) u``.

    Subclasses fill the structural attributes and implement the four model
    functions. Everything the controller does is written against this interface.
    """

    params: ModelParams = field(default_factory=ModelParams)

    name: str = ""
    state_names: tuple[str, ...] = ()
    control_names: tuple[str, ...] = ()
    relative_degree: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    angle_mask: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    reference_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def m(self) -> int:
        """Number of controls."""
        return len(self.control_names)

    def f(self, x: np.ndarray) -> np.ndarray:
        """Drift vector field f(x)."""
        raise NotImplementedError

    def G(self, x: np.ndarray) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """Control matrix G(x), shape (n, m)."""
        raise NotImplementedError

    def lie_drift(self, x: np.ndarray) -> list[list[float]]:
        """Lie derivatives L_f^k x_i for k = 1..max(r) (row k-1), 0 where k > r_i.

        Plain nested lists: the controller evaluates them at several h per step and
        tiny numpy arrays cost more than they save.
        """
        raise NotImplementedError

    def z(self, x: np.ndarray, h: float) -> np.ndarray:
        """Free response z(x,h) = sum_{k=1..r_i} h^k/k! L_f^k x_i."""
        rows = self.lie_drift(x)
        out = np.zeros(self.n)
        for k, row in enumerate(rows, start=1):
            out += h**k / math.factorial(k) * np.asarray(row)
        return out

    def W(self, x: np.ndarray) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """Matrix W(x): row i is L_G L_f^(r_i - 1) x_i, shape (n, m)."""
        return np.array(self.w_rows(x))

    def w_rows(self, x: np.ndarray | list[float]) -> list[list[float]]:
        """W(x) as plain nested lists, row i = L_G L_f^(r_i - 1) x_i (the controller's)."""
        raise NotImplementedError

    def lie_terms(self, x: list[float]) -> tuple[list[list[float]], list[list[float]]]:
        """(:meth:`lie_drift`, :meth:`w_rows`) of ``x`` in one call (the control step's)."""
        return self.lie_drift(x), self.w_rows(x)

    def Lambda(self, h: float) -> np.ndarray:  # noqa: N802 - the paper's symbol
        """Diagonal of Lambda(h) = diag(h^r_i / r_i!), as a vector."""
        r = self.relative_degree
        return h**r / self._factorials

    def __post_init__(self) -> None:
        """Precompute the factorials of the relative degrees."""
        self._factorials = np.array([math.factorial(int(k)) for k in self.relative_degree])

    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper control bounds, each shape (m,)."""
        raise NotImplementedError

    def state_bounds(self) -> dict[int, float]:
        """Symmetric state bounds {state index: bound}, enforced through the controls."""
        return {}

    def bank_from_control(self, u: np.ndarray) -> float:
        """Bank angle phi (paper sign: positive turns left, psi increasing), rad."""
        return math.atan(float(u[0]))

    def to_full(self, x: np.ndarray) -> np.ndarray:
        """Expand a model state to the full [x, y, z, psi, gamma] vector (zeros elsewhere)."""
        full = np.zeros(5)
        full[self.reference_index] = x
        return full

    def from_full(self, full: np.ndarray) -> np.ndarray:
        """Select this model's states from a full [x, y, z, psi, gamma] vector."""
        return np.asarray(full, dtype=float)[self.reference_index]


class PlanarModel(Model):
    """Planar model (paper section III): x = [x, y, psi], u = [tan phi].

    ``x' = V cos psi + wx, y' = V sin psi + wy, psi' = (g/V) u``; r = (2, 2, 1).
    """

    def __init__(self, params: ModelParams | None = None) -> None:
        """Build the planar model with ``params`` (defaults: the paper's)."""
        super().__init__(
            params=params or ModelParams(),
            name="planar",
            state_names=("x", "y", "psi"),
            control_names=("tan_phi",),
            relative_degree=np.array([2, 2, 1]),
            angle_mask=np.array([False, False, True]),
            reference_index=np.array([0, 1, 3]),
        )

    def f(self, x: np.ndarray) -> np.ndarray:
        """Drift f(x)."""
        p = self.params
        return np.array([p.speed * math.cos(x[2]) + p.wind[0],
                         p.speed * math.sin(x[2]) + p.wind[1], 0.0])

    def G(self, x: np.ndarray) -> np.ndarray:  # noqa: N802
        """Control matrix G(x)."""
        return np.array([[0.0], [0.0], [self.params.gravity / self.params.speed]])

    def lie_drift(self, x: np.ndarray) -> list[list[float]]:
        """L_f x = V cos psi + wx, L_f y = V sin psi + wy, L_f^2 = 0 (psi' = 0 under f)."""
        p = self.params
        psi = float(x[2])
        return [[p.speed * math.cos(psi) + p.wind[0], p.speed * math.sin(psi) + p.wind[1], 0.0],
                [0.0, 0.0, 0.0]]

    def w_rows(self, x: np.ndarray | list[float]) -> list[list[float]]:
        """W rows: [-g sin psi], [g cos psi], [g/V]."""
        g = self.params.gravity
        return [[-g * math.sin(x[2])], [g * math.cos(x[2])], [g / self.params.speed]]

    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """|tan phi| <= tan phi_max."""
        u = math.tan(self.params.bank_max)
        return np.array([-u]), np.array([u])


class Model3D(Model):
    """Small-angle 3D model (paper section IV): x = [x, y, z, psi, gamma].

    ``x' = V cos psi + wx, y' = V sin psi + wy, z' = V gamma, psi' = (g/V) u1,
    gamma' = u2`` with ``u1 = tan phi`` and ``u2`` the flight-path-angle rate;
    r = (2, 2, 2, 1, 1). ``gamma`` is kept inside ``|gamma| <= gamma_max`` through u2.
    """

    def __init__(self, params: ModelParams | None = None) -> None:
        """Build the 3D model with ``params`` (defaults: the paper's)."""
        super().__init__(
            params=params or ModelParams(),
            name="3d",
            state_names=("x", "y", "z", "psi", "gamma"),
            control_names=("tan_phi", "gamma_rate"),
            relative_degree=np.array([2, 2, 2, 1, 1]),
            angle_mask=np.array([False, False, False, True, True]),
            reference_index=np.array([0, 1, 2, 3, 4]),
        )

    def f(self, x: np.ndarray) -> np.ndarray:
        """Drift f(x)."""
        p = self.params
        return np.array([p.speed * math.cos(x[3]) + p.wind[0],
                         p.speed * math.sin(x[3]) + p.wind[1],
                         p.speed * x[4], 0.0, 0.0])

    def G(self, x: np.ndarray) -> np.ndarray:  # noqa: N802
        """Control matrix G(x)."""
        p = self.params
        g = np.zeros((5, 2))
        g[3, 0] = p.gravity / p.speed
        g[4, 1] = 1.0
        return g

    def lie_drift(self, x: np.ndarray) -> list[list[float]]:
        """First-order terms only: every L_f^2 vanishes (psi' = gamma' = 0 under f)."""
        p = self.params
        psi = float(x[3])
        return [[p.speed * math.cos(psi) + p.wind[0], p.speed * math.sin(psi) + p.wind[1],
                 p.speed * float(x[4]), 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 0.0]]

    def w_rows(self, x: np.ndarray | list[float]) -> list[list[float]]:
        """W rows: [-g sin psi, 0], [g cos psi, 0], [0, V], [g/V, 0], [0, 1]."""
        p = self.params
        psi = x[3]
        return [[-p.gravity * math.sin(psi), 0.0], [p.gravity * math.cos(psi), 0.0],
                [0.0, p.speed], [p.gravity / p.speed, 0.0], [0.0, 1.0]]

    def lie_terms(self, x: list[float]) -> tuple[list[list[float]], list[list[float]]]:
        """:meth:`lie_drift` and :meth:`w_rows` from one cos and sin of psi (the same floats)."""
        p = self.params
        c, s = math.cos(x[3]), math.sin(x[3])
        return ([[p.speed * c + p.wind[0], p.speed * s + p.wind[1], p.speed * x[4], 0.0, 0.0],
                 [0.0, 0.0, 0.0, 0.0, 0.0]],
                [[-p.gravity * s, 0.0], [p.gravity * c, 0.0], [0.0, p.speed],
                 [p.gravity / p.speed, 0.0], [0.0, 1.0]])

    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """|tan phi| <= tan phi_max, |u2| <= gamma_rate_max."""
        p = self.params
        u = np.array([math.tan(p.bank_max), p.gamma_rate_max])
        return -u, u

    def state_bounds(self) -> dict[int, float]:
        """|gamma| <= gamma_max."""
        return {4: self.params.gamma_max}


MODELS: dict[str, type[Model]] = {"planar": PlanarModel, "3d": Model3D}


def make_model(name: str, params: ModelParams | None = None) -> Model:
    """Build a model by name (``planar`` or ``3d``)."""
    try:
        cls = MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; expected one of {sorted(MODELS)}") from None
    return cls(params)

"""A route's altitude profile z(s) over its horizontal arc length (core.route_geometry).

Lengths in m, angles in rad.
"""

from __future__ import annotations

import bisect

import numpy as np


class AltitudeProfile:
    """Altitude z(s) whose slope gamma(s) = dz/ds is piecewise linear in s.

    Knots ``(s_j, gamma_j)`` with gamma linear in between; z is integrated exactly.
    Outside ``[s_0, s_last]`` the profile is clamped.
    """

    def __init__(self, z0: float, knots_s: list[float], knots_gamma: list[float]) -> None:
        """``knots_s`` non-decreasing arc lengths (m), ``knots_gamma`` slopes (rad)."""
        self.s = np.asarray(knots_s, dtype=float)
        self.gamma = np.asarray(knots_gamma, dtype=float)
        ds = np.diff(self.s)
        if np.any(ds < 0):
            raise ValueError("altitude profile knots must be non-decreasing")
        with np.errstate(divide="ignore", invalid="ignore"):
            self.slope = np.where(ds > 0, np.diff(self.gamma) / np.where(ds > 0, ds, 1), 0.0)
        self.z = z0 + np.concatenate(([0.0], np.cumsum(ds * (self.gamma[:-1]
                                                              + self.gamma[1:]) / 2)))
        self._s_list = self.s.tolist()

    def altitude(self, s: np.ndarray) -> np.ndarray:
        """z at the arc lengths ``s`` (vectorised), m."""
        s = np.clip(np.asarray(s, dtype=float), self.s[0], self.s[-1])
        j = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        u = s - self.s[j]
        return self.z[j] + self.gamma[j] * u + 0.5 * self.slope[j] * u * u

    def at(self, s: float) -> tuple[float, float, float]:
        """(z in m, gamma in rad, dgamma/ds in rad/m) at arc length ``s``."""
        s = min(max(s, self._s_list[0]), self._s_list[-1])
        j = min(bisect.bisect_right(self._s_list, s) - 1, len(self._s_list) - 2)
        u = s - self._s_list[j]
        k = float(self.slope[j])
        g = float(self.gamma[j]) + k * u
        return float(self.z[j]) + float(self.gamma[j]) * u + 0.5 * k * u * u, g, k

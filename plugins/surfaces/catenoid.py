"""Catenoid: the minimal surface of revolution (negative curvature everywhere)."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import ParametricSurface


class Catenoid(ParametricSurface):
    """``X(u, v) = (c cosh(v/c) cos u, c cosh(v/c) sin u, v)``, ``u`` periodic, ``|v| <= h/2``.

    Parameter lines are curvature lines; ``k1 = -k2 = 1 / (c cosh^2(v/c))``.
    """

    name = "catenoid"
    description = "catenoid with waist radius c and height h (metres), open at both ends"
    defaults = {"c": 3.0, "h": 8.0}
    periodic = (True, False)
    curvature_chart = True

    def _setup(self):
        if self.params["c"] <= 0 or self.params["h"] <= 0:
            raise ConfigError("catenoid needs c > 0 and h > 0")

    @property
    def domain(self):
        h = self.params["h"]
        return (0.0, 2 * np.pi), (-h / 2, h / 2)

    def _map(self, u, v):
        c = self.params["c"]
        w = c * np.cosh(v / c)
        return w * np.cos(u), w * np.sin(u), v + 0 * u

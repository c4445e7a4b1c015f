"""Round sphere with two poles (a closed surface whose chart degenerates)."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import ParametricSurface


class Sphere(ParametricSurface):
    """``X(u, v) = r (cos v cos u, cos v sin u, sin v)``, ``u`` periodic, poles at ``v = +-pi/2``."""

    name = "sphere"
    description = "round sphere of radius r (metres); latitude-longitude chart with two poles"
    defaults = {"r": 5.0}
    periodic = (True, False)
    poles = (True, True)
    curvature_chart = True

    def _setup(self):
        if self.params["r"] <= 0:
            raise ConfigError(f"sphere radius must be positive, got {self.params['r']}")

    @property
    def domain(self):
        return (0.0, 2 * np.pi), (-np.pi / 2, np.pi / 2)

    def _map(self, u, v):
        r = self.params["r"]
        return r * np.cos(v) * np.cos(u), r * np.cos(v) * np.sin(u), r * np.sin(v)

"""Ring Dupin cyclide, charted by its curvature lines (circles)."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import ParametricSurface


class DupinCyclide(ParametricSurface):
    """Ring Dupin cyclide with parameters ``0 <= c < d < a``, ``b^2 = a^2 - c^2``.

    ``X = (d (c - a cos u cos v) + b^2 cos u,  b sin u (a - d cos v),
    b sin v (c cos u - d)) / (a - c cos u cos v)``; both parameter families
    are circles and principal curvature lines. ``c = 0`` is a torus with
    ``R = a``, ``r = d``; larger ``c`` makes the tube thicker on one side and
    the chart far from isometric.
    """

    name = "cyclide"
    description = "ring Dupin cyclide (a: size, d: tube, c: eccentricity; 0 <= c < d < a, metres)"
    defaults = {"a": 10.0, "c": 1.5, "d": 4.0}
    periodic = (True, True)
    curvature_chart = True

    def _setup(self):
        a, c, d = self.params["a"], self.params["c"], self.params["d"]
        if not (0 <= c < d < a):
            raise ConfigError(f"a ring cyclide needs 0 <= c < d < a, got a={a}, c={c}, d={d}")
        self._b2 = a * a - c * c

    @property
    def domain(self):
        return (0.0, 2 * np.pi), (0.0, 2 * np.pi)

    def _map(self, u, v):
        a, c, d = self.params["a"], self.params["c"], self.params["d"]
        b2 = self._b2
        b = np.sqrt(b2)
        cu, su, cv, sv = np.cos(u), np.sin(u), np.cos(v), np.sin(v)
        den = a - c * cu * cv
        x = (d * (c - a * cu * cv) + b2 * cu) / den
        y = b * su * (a - d * cv) / den
        z = b * sv * (c * cu - d) / den
        return x, y, z

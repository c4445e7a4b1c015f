"""Freeform roof: two Gaussian domes over a rectangle.

The dome tops are synclastic (K > 0), the saddle between them and the flanks
anticlastic (K < 0), separated by parabolic transition curves (K = 0).
"""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import HeightField


class FreeformRoof(HeightField):
    """``z = h1 G(x - x1, y) + h2 G(x - x2, y - y2)`` with Gaussian bumps of spreads s1, s2."""

    name = "roof"
    description = (
        "freeform roof over a length x width plan: two domes (K > 0), a saddle "
        "between them (K < 0) and parabolic transitions"
    )
    defaults = {
        "length": 24.0,
        "width": 16.0,
        "h1": 5.0,
        "h2": 3.5,
        "s1": 5.0,
        "s2": 4.0,
        "x1": -5.0,
        "x2": 6.0,
        "y2": 1.5,
    }

    def _setup(self):
        p = self.params
        if p["length"] <= 0 or p["width"] <= 0 or p["s1"] <= 0 or p["s2"] <= 0:
            raise ConfigError("roof length, width and spreads must be positive")
        self._bumps = ((p["h1"], p["x1"], 0.0, p["s1"]), (p["h2"], p["x2"], p["y2"], p["s2"]))

    @property
    def domain(self):
        p = self.params
        return (-p["length"] / 2, p["length"] / 2), (-p["width"] / 2, p["width"] / 2)

    def height(self, x, y):
        return sum(
            A * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))
            for A, cx, cy, s in self._bumps
        )

    def height_derivatives(self, x, y):
        out = [0.0] * 5
        for A, cx, cy, s in self._bumps:
            dx, dy, s2 = x - cx, y - cy, s * s
            g = A * np.exp(-(dx * dx + dy * dy) / (2 * s2))
            terms = (
                -dx / s2 * g,
                -dy / s2 * g,
                (dx * dx / s2 - 1) / s2 * g,
                dx * dy / (s2 * s2) * g,
                (dy * dy / s2 - 1) / s2 * g,
            )
            out = [o + t for o, t in zip(out, terms)]
        return tuple(out)

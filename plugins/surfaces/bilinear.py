"""Hyperbolic paraboloid as a bilinear surface through four corner points."""

from __future__ import annotations

import numpy as np

from polypat.surfaces import ParametricSurface


class BilinearSurface(ParametricSurface):
    """``X(u, v) = (1-u)(1-v) P00 + u(1-v) P10 + (1-u) v P01 + u v P11`` on ``[0, 1]^2``.

    The corners span a ``length x width`` rectangle in plan at heights
    ``z00, z10, z01, z11``; the parameter lines are the rulings (asymptotic
    lines), not curvature lines.
    """

    name = "hyperbolic-paraboloid"
    description = "hyperbolic paraboloid: bilinear surface over a length x width plan, corner heights z00..z11"
    defaults = {"length": 10.0, "width": 10.0, "z00": 0.0, "z10": 3.0, "z01": 3.0, "z11": 0.0}

    def _setup(self):
        p = self.params
        hx, hy = p["length"] / 2, p["width"] / 2
        self._P = np.array(
            [[-hx, -hy, p["z00"]], [hx, -hy, p["z10"]], [-hx, hy, p["z01"]], [hx, hy, p["z11"]]]
        )

    @property
    def domain(self):
        return (0.0, 1.0), (0.0, 1.0)

    def _map(self, u, v):
        P00, P10, P01, P11 = self._P
        w = [(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v]
        return tuple(
            w[0] * P00[k] + w[1] * P10[k] + w[2] * P01[k] + w[3] * P11[k] for k in range(3)
        )

    def second_derivatives(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        P00, P10, P01, P11 = self._P
        zero = np.zeros(u.shape + (3,))
        return zero, zero + (P00 - P10 - P01 + P11), zero

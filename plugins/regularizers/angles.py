"""Angle preservation: ``angles``. Every face corner keeps the cosine of its initial angle.

For corner v with face neighbours p (previous) and n (next), ``u = p - v``,
``w = n - v``: ``r = u.w / (|u||w|) - cos(theta_0)`` (dimensionless; one row per corner).
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import ResidualGroup

from ._base import Regularizer


def corner_cosines(V, v, p, n):
    u, w = V[p] - V[v], V[n] - V[v]
    lu = np.maximum(np.linalg.norm(u, axis=1), 1e-12)
    lw = np.maximum(np.linalg.norm(w, axis=1), 1e-12)
    c = np.einsum("ij,ij->i", u, w) / (lu * lw)
    return c, u, w, lu, lw


class AnglePreservation(Regularizer):
    """Face corners keep their initial angles."""

    name = "angles"
    units = "1"

    def __init__(self, problem):
        super().__init__(problem)
        m = self.mesh
        self.v = m.face_indices
        self.p = m.face_indices[m.prev_corner]
        self.n = m.face_indices[m.next_corner]
        self.c0 = corner_cosines(self.V0, self.v, self.p, self.n)[0]

    def groups(self, problem):
        vc = problem.vertex_cols
        return [
            ResidualGroup(np.concatenate([vc(self.v), vc(self.p), vc(self.n)], 1), name="corners")
        ]

    def residuals(self, x):
        V = self._V(x)
        c, u, w, lu, lw = corner_cosines(V, self.v, self.p, self.n)
        du = w / (lu * lw)[:, None] - c[:, None] * u / (lu**2)[:, None]
        dw = u / (lu * lw)[:, None] - c[:, None] * w / (lw**2)[:, None]
        return [(c - self.c0, np.concatenate([-(du + dw), du, dw], 1))]

"""Face-area preservation: ``area``. Every face keeps the length of its initial vector area.

``A_f = 1/2 sum_i v_i x v_{i+1}``; ``r_f = (|A_f| - |A_f^0|) / sqrt(|A_f^0|)`` (units of length).
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import ResidualGroup

from ._base import Regularizer


class AreaPreservation(Regularizer):
    """Faces keep their initial (vector) areas."""

    name = "area"

    def __init__(self, problem):
        super().__init__(problem)
        m = self.mesh
        self.by_degree = [
            (np.flatnonzero(m.face_counts == d), m.faces_of_degree(d))
            for d in np.unique(m.face_counts)
        ]
        self.A0 = [
            np.maximum(np.linalg.norm(self._vector_area(self.V0, F), axis=1), 1e-12)
            for _, F in self.by_degree
        ]

    @staticmethod
    def _vector_area(V, F):
        P = V[F]
        return 0.5 * np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1)

    def groups(self, problem):
        return [
            ResidualGroup(problem.vertex_cols(F).reshape(len(F), -1), name=f"degree-{F.shape[1]}")
            for _, F in self.by_degree
        ]

    def residuals(self, x):
        V = self._V(x)
        out = []
        for (_, F), A0 in zip(self.by_degree, self.A0):
            A = self._vector_area(V, F)
            a = np.maximum(np.linalg.norm(A, axis=1), 1e-300)
            Ah = A / a[:, None]
            P = V[F]
            d = np.roll(P, 1, axis=1) - np.roll(P, -1, axis=1)  # v_{i-1} - v_{i+1}
            g = 0.5 * np.cross(Ah[:, None, :], d)  # d|A| / d v_i
            s = 1.0 / np.sqrt(A0)
            out.append(((a - A0) * s, (g * s[:, None, None]).reshape(len(F), -1)))
        return out

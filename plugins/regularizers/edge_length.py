"""Edge-length preservation: ``edge-length``. Every edge keeps its initial length.

``r_e = (|e|^2 - L0_e^2) / (2 L0_e)`` (quadratic, ~ ``|e| - L0`` near the solution).
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import ResidualGroup

from ._base import Regularizer


class EdgeLengthPreservation(Regularizer):
    """Edges keep their initial lengths."""

    name = "edge-length"

    def __init__(self, problem):
        super().__init__(problem)
        self.E = self.mesh.edges
        self.L0 = np.maximum(
            np.linalg.norm(self.V0[self.E[:, 1]] - self.V0[self.E[:, 0]], axis=1), 1e-12
        )

    def groups(self, problem):
        return [
            ResidualGroup(
                np.concatenate(
                    [problem.vertex_cols(self.E[:, 0]), problem.vertex_cols(self.E[:, 1])], 1
                ),
                name="edges",
            )
        ]

    def residuals(self, x):
        V = self._V(x)
        e = V[self.E[:, 1]] - V[self.E[:, 0]]
        r = (np.einsum("ij,ij->i", e, e) - self.L0**2) / (2 * self.L0)
        g = e / self.L0[:, None]
        return [(r, np.concatenate([-g, g], 1))]

"""Laplacian smoothness: ``laplacian``. Each interior vertex towards the mean of its neighbours.

``r_v = v - (1/d) sum_{u ~ v} u`` (3 rows per interior vertex). Linear.
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import ResidualGroup

from ._base import Regularizer


class LaplacianSmoothness(Regularizer):
    """Uniform umbrella Laplacian of interior vertices."""

    name = "laplacian"

    def __init__(self, problem):
        super().__init__(problem)
        A = self.mesh.adjacency_matrix
        inner = np.flatnonzero(~self.mesh.boundary_vertex_mask & (np.diff(A.indptr) > 0))
        deg = np.diff(A.indptr)[inner]
        self.by_degree = []
        for d in np.unique(deg):
            vs = inner[deg == d]
            nb = (
                np.stack([A.indices[A.indptr[v] : A.indptr[v + 1]] for v in vs])
                if len(vs)
                else np.zeros((0, d), int)
            )
            self.by_degree.append((vs, nb.astype(np.int64)))

    def groups(self, problem):
        gs = []
        for vs, nb in self.by_degree:
            cols = np.concatenate(
                [problem.vertex_cols(vs)[:, None, :], problem.vertex_cols(nb)], 1
            )  # (m, d+1, 3)
            gs.append(
                ResidualGroup(
                    np.transpose(cols, (0, 2, 1)).reshape(-1, nb.shape[1] + 1),
                    name=f"valence-{nb.shape[1]}",
                )
            )
        return gs

    def residuals(self, x):
        V = self._V(x)
        out = []
        for vs, nb in self.by_degree:
            d = nb.shape[1]
            r = V[vs] - V[nb].mean(axis=1)
            J = np.broadcast_to(np.r_[1.0, np.full(d, -1.0 / d)], (r.size, d + 1))
            out.append((r.ravel(), J))
        return out

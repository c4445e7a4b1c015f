"""Polyline fairness (Tang et al. 2014), the classic PQ-mesh regularizer: ``fairness``.

At every interior vertex of even valence the mesh polylines pass straight
through opposite edges; each polyline triple (a, v, b) gets the second
difference ``r = v_a - 2 v + v_b`` (3 rows). Linear. On a quad mesh whose
polylines are not conjugate directions it fights planarity (paper Fig. 4, left).
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import ResidualGroup
from polypat.symmetry import vertex_rings

from ._base import Regularizer


def polyline_triples(mesh) -> np.ndarray:
    """(T, 3) vertex triples (a, v, b): a and b are opposite neighbours of interior vertex v (even valence)."""
    out = []
    tgt = mesh.halfedge_target
    for d, (vs, corners) in vertex_rings(mesh, np.arange(mesh.n_vertices)).items():
        if d % 2:
            continue
        h = d // 2
        a = tgt[corners[:, :h]]  # outgoing edge targets, one half of the ring
        b = tgt[corners[:, h:]]  # the opposite outgoing edges
        out.append(np.stack([a.ravel(), np.repeat(vs, h), b.ravel()], 1))
    return np.concatenate(out) if out else np.zeros((0, 3), np.int64)


class PolylineFairness(Regularizer):
    """Second differences along mesh polylines through even-valence vertices."""

    name = "fairness"

    def __init__(self, problem):
        super().__init__(problem)
        self.T = polyline_triples(self.mesh)

    def groups(self, problem):
        a, v, b = (problem.vertex_cols(self.T[:, k]) for k in range(3))
        cols = np.stack([a, v, b], 2).reshape(-1, 3)  # rows: (triple, xyz)
        return [ResidualGroup(cols, name="polylines")]

    def residuals(self, x):
        V = self._V(x)
        r = V[self.T[:, 0]] - 2 * V[self.T[:, 1]] + V[self.T[:, 2]]
        J = np.broadcast_to(np.array([1.0, -2.0, 1.0]), (r.size, 3))
        return [(r.ravel(), J)]

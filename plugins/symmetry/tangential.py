"""Symmetry in a tangential projection (paper Eqs. 7-8), the energy term ``symmetry-tangential``.

For each pair (i, j) about center k and the two tangent directions ``t_k1``,
``t_k2`` orthogonal to the reference normal ``n_k*`` at the point closest to
``c_k`` (both re-estimated every iteration)::

    r_l = ((v_i + v_j) / 2 - c_k) . t_kl        l = 1, 2

Linear in the vertices. On its own it is satisfied by collapsing a face onto
its center: always combine it with the degeneracy terms (self-intersection,
edge-ratio, min-edge).
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import ResidualGroup
from polypat.vectors import perpendicular_frame

from ._term import SymmetryTermBase


class TangentialSymmetry(SymmetryTermBase):
    """Point symmetry of vertex pairs about each center, in the projection along the reference normal (Eq. 8)."""

    name = "symmetry-tangential"

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        n = (
            self.reference_normals(problem, problem.mesh.vertices)
            if self.config.n_centers
            else np.zeros((0, 3))
        )
        self.t1, self.t2 = perpendicular_frame(n)

    def groups(self, problem):
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        m = self.cidx.shape[1]
        vc = problem.vertex_cols(self.cidx[self.pc]).reshape(len(i), 3 * m)
        cols = np.concatenate([problem.vertex_cols(i), problem.vertex_cols(j), vc], 1)
        self._m = m
        self._sv = problem.blocks["vertices"].slice
        return [ResidualGroup(np.repeat(cols, 2, axis=0), name="tangential")]

    def update(self, problem, x):
        if self.config.n_centers:
            self.t1, self.t2 = perpendicular_frame(
                self.reference_normals(problem, problem.vertices_of(x))
            )

    def residuals(self, x):
        V = x[self._sv].reshape(-1, 3)
        i, j, pc = self.pairs[:, 0], self.pairs[:, 1], self.pc
        P, m = len(i), self._m
        C = self.centers_at(V)
        d = 0.5 * (V[i] + V[j]) - C[pc]
        T = np.stack([self.t1[pc], self.t2[pc]], 1)  # (P, 2, 3)
        r = np.einsum("pd,pld->pl", d, T).ravel()
        w = self.cw[pc]  # (P, m)
        Jc = -w[:, None, :, None] * T[:, :, None, :]  # (P, 2, m, 3)
        J = np.concatenate([0.5 * T, 0.5 * T, Jc.reshape(P, 2, 3 * m)], 2).reshape(2 * P, 6 + 3 * m)
        return [(r, J)]

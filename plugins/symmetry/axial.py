"""Axial affine symmetry (paper Eq. 5), the energy term ``symmetry-axial``.

For each symmetric pair (i, j) about center k (a vertex, an edge midpoint or a
face barycenter, ``c_k = sum w_m v_m``)::

    r_mid = (v_i + v_j) / 2 - (c_k + lambda_kl a_k)        (3 rows)
    r_dir = (v_i - v_j) . n_k*                              (1 row)
    r_unit = a_k . a_k - 1                                  (1 row per center, fixes the scale of a_k)

``a_k`` (axis direction) and ``lambda_kl`` (position of the pair's midpoint on
the axis) are optimization variables. ``n_k*`` (normal of the reference plane
T_k) is re-estimated every iteration as the reference surface's normal at the
point closest to ``c_k``. With ``euclidean=True`` the reference plane is
orthogonal to the axis, ``n_k* = a_k``, and ``r_dir`` becomes bilinear.
"""

from __future__ import annotations

import numpy as np

from polypat.optimize import ResidualGroup

from ._term import SymmetryTermBase, _unit


class AxialSymmetry(SymmetryTermBase):
    """Affine (or Euclidean) reflection of vertex pairs in an axis through each center (Eq. 5)."""

    name = "symmetry-axial"

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        V = problem.mesh.vertices
        K, P = self.config.n_centers, len(self.pairs)
        a0 = self.reference_normals(problem, V) if K else np.zeros((0, 3))
        self.nstar = a0.copy()
        C = self.centers_at(V)
        mid = 0.5 * (V[self.pairs[:, 0]] + V[self.pairs[:, 1]]) if P else np.zeros((0, 3))
        lam0 = np.einsum("ij,ij->i", mid - C[self.pc], a0[self.pc]) if P else np.zeros(0)
        self.block_a = problem.add_variables(f"{self.name}:axes", a0.ravel(), block_size=3)
        self.block_l = problem.add_variables(f"{self.name}:lambda", lam0, block_size=1)

    def groups(self, problem):
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        P = len(i)
        m = self.cidx.shape[1]
        vi, vj = problem.vertex_cols(i), problem.vertex_cols(j)          # (P, 3)
        vc = problem.vertex_cols(self.cidx[self.pc])                      # (P, m, 3)
        ac = problem.cols(self.block_a.name)[self.pc]                     # (P, 3)
        lc = problem.cols(self.block_l.name)[:, 0]                        # (P,)
        cols = np.concatenate([vi[:, :, None], vj[:, :, None], np.transpose(vc, (0, 2, 1)),
                               ac[:, :, None], np.repeat(lc[:, None], 3, 1)[:, :, None]], axis=2)
        self._m = m
        g_mid = ResidualGroup(cols.reshape(3 * P, m + 4), name="midpoint")
        if self.euclidean:
            g_dir = ResidualGroup(np.concatenate([vi, vj, ac], 1), name="direction")
        else:
            g_dir = ResidualGroup(np.concatenate([vi, vj], 1), name="direction")
        g_unit = ResidualGroup(problem.cols(self.block_a.name), name="unit")
        self._slices = (problem.blocks["vertices"].slice, self.block_a.slice, self.block_l.slice)
        return [g_mid, g_dir, g_unit]

    def update(self, problem, x):
        V = problem.vertices_of(x)
        if self.config.n_centers and not self.euclidean:
            self.nstar = self.reference_normals(problem, V)

    def residuals(self, x):
        sv, sa, sl = self._slices
        V = x[sv].reshape(-1, 3)
        A = x[sa].reshape(-1, 3)
        L = x[sl]
        i, j, pc = self.pairs[:, 0], self.pairs[:, 1], self.pc
        P, m = len(i), self._m
        C = self.centers_at(V)
        a = A[pc]
        r_mid = 0.5 * (V[i] + V[j]) - C[pc] - L[:, None] * a                  # (P, 3)
        J_mid = np.empty((P, 3, m + 4))
        J_mid[:, :, 0] = 0.5
        J_mid[:, :, 1] = 0.5
        J_mid[:, :, 2:2 + m] = -self.cw[pc][:, None, :]
        J_mid[:, :, 2 + m] = -L[:, None]
        J_mid[:, :, 3 + m] = -a
        d = V[i] - V[j]
        if self.euclidean:
            r_dir = np.einsum("ij,ij->i", d, a)
            J_dir = np.concatenate([a, -a, d], 1)
        else:
            n = self.nstar[pc]
            r_dir = np.einsum("ij,ij->i", d, n)
            J_dir = np.concatenate([n, -n], 1)
        r_unit = np.einsum("ij,ij->i", A, A) - 1.0
        return [(r_mid.ravel(), J_mid.reshape(3 * P, m + 4)), (r_dir, J_dir), (r_unit, 2.0 * A)]

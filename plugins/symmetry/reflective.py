"""Plane-reflective affine symmetry (paper Eq. 6), the energy term ``symmetry-reflective``.

For each pair (i, j) mirrored in the plane P_k through edge k (point ``b_k`` =
edge midpoint, normal ``n_bar_k``) in the direction ``r_k``::

    r_plane = ((v_i + v_j) / 2 - b_k) . n_bar_k             (1 row)
    r_dir   = (v_i - v_j) - lambda_kl r_k                   (3 rows; the symbol lost from the paper's Eq. 6)
    r_unit  = r_k . r_k - 1                                 (1 row per center, affine variant only)

``r_k`` and ``lambda_kl`` are variables; ``n_bar_k`` is re-estimated every
iteration as the normal of the plane that contains the edge and the surface
normal there: the reference surface's normal at the point closest to the edge
midpoint (without a reference: the mean normal of the edge's two faces), i.e.
the bisecting plane of the faces that is orthogonal to the surface. Taking the
normal from the reference keeps the other bisecting plane (the one a folded
pair of faces is symmetric about) out of reach. ``euclidean=True`` fixes
``r_k = n_bar_k`` (a Euclidean reflection).

Face centers (the ``strip-mirror`` kind: the plane orthogonal to a strip face
through its barycenter, along the strip axis): ``b_k`` is the barycenter and
``n_bar_k`` the mean pair difference ``v_i - v_j`` of the center with its
component along the surface normal removed (re-estimated every iteration).
"""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.optimization import ResidualGroup

from ._term import SymmetryTermBase, _unit


class ReflectiveSymmetry(SymmetryTermBase):
    """Affine (or Euclidean) reflection of vertex pairs in the bisecting plane through each edge (Eq. 6)."""

    name = "symmetry-reflective"

    def __init__(self, problem, **options):
        super().__init__(problem, **options)
        if np.any(self.config.center_element == 0):
            raise ConfigError("symmetry-reflective needs edge or face centers")
        V = problem.mesh.vertices
        self.is_edge = self.config.center_element == 1
        self.edges = problem.mesh.edges[np.where(self.is_edge, self.config.center_index, 0)]
        self._problem = problem
        self.nbar = self.bisector_normals(V)
        P = len(self.pairs)
        lam0 = (
            np.einsum("ij,ij->i", V[self.pairs[:, 0]] - V[self.pairs[:, 1]], self.nbar[self.pc])
            if P
            else np.zeros(0)
        )
        if not self.euclidean:
            self.block_r = problem.add_variables(
                f"{self.name}:directions", self.nbar.ravel(), block_size=3
            )
        self.block_l = problem.add_variables(
            f"{self.name}:lambda", lam0, block_size=1, eliminate=True
        )

    def bisector_normals(self, V):
        """Unit normal of the plane through each center edge and the surface normal at its midpoint."""
        nsum = self.reference_normals(self._problem, V) if len(self.edges) else np.zeros((0, 3))
        e = V[self.edges[:, 1]] - V[self.edges[:, 0]]
        out = _unit(np.cross(e, nsum))
        if not self.is_edge.all():  # face centers: the mean pair direction, tangent to the surface
            d = np.zeros_like(out)
            np.add.at(d, self.pc, V[self.pairs[:, 0]] - V[self.pairs[:, 1]])
            n = _unit(nsum)
            d -= np.einsum("ij,ij->i", d, n)[:, None] * n
            out[~self.is_edge] = _unit(d[~self.is_edge])
        return out

    def groups(self, problem):
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        P = len(i)
        vi, vj = problem.vertex_cols(i), problem.vertex_cols(j)
        m = self.cidx.shape[1]
        cc = [problem.vertex_cols(self.cidx[self.pc, t]) for t in range(m)]  # the center's vertices
        g_plane = ResidualGroup(np.concatenate([vi, vj, *cc], 1), name="plane")
        lc = problem.cols(self.block_l.name)[:, 0]
        parts = [vi[:, :, None], vj[:, :, None]]
        if not self.euclidean:
            parts.append(problem.cols(self.block_r.name)[self.pc][:, :, None])
        parts.append(np.repeat(lc[:, None], 3, 1)[:, :, None])
        cols = np.concatenate(parts, 2)
        self._k = cols.shape[2]
        groups = [g_plane, ResidualGroup(cols.reshape(3 * P, self._k), name="direction")]
        if not self.euclidean:
            groups.append(ResidualGroup(problem.cols(self.block_r.name), name="unit"))
        self._sv = problem.blocks["vertices"].slice
        return groups

    def update(self, problem, x):
        self.nbar = self.bisector_normals(problem.vertices_of(x))

    def residuals(self, x):
        V = x[self._sv].reshape(-1, 3)
        L = x[self.block_l.slice]
        i, j, pc = self.pairs[:, 0], self.pairs[:, 1], self.pc
        P = len(i)
        nb = self.nbar[pc]
        w = self.cw[pc]
        b = np.einsum("pm,pmd->pd", w, V[self.cidx[pc]])
        r_plane = np.einsum("ij,ij->i", 0.5 * (V[i] + V[j]) - b, nb)
        J_plane = np.concatenate(
            [0.5 * nb, 0.5 * nb, (-w[:, :, None] * nb[:, None, :]).reshape(P, 3 * w.shape[1])], 1
        )
        R = nb if self.euclidean else x[self.block_r.slice].reshape(-1, 3)[pc]
        r_dir = (V[i] - V[j]) - L[:, None] * R
        J = np.empty((P, 3, self._k))
        J[:, :, 0] = 1.0
        J[:, :, 1] = -1.0
        if self.euclidean:
            J[:, :, 2] = -R
        else:
            J[:, :, 2] = -L[:, None]
            J[:, :, 3] = -R
        out = [(r_plane, J_plane), (r_dir.ravel(), J.reshape(3 * P, self._k))]
        if not self.euclidean:
            Rk = x[self.block_r.slice].reshape(-1, 3)
            out.append((np.einsum("ij,ij->i", Rk, Rk) - 1.0, 2.0 * Rk))
        return out

"""Face planarity with unit face normals (paper Eq. 2).

Residuals, per non-triangular face ``k`` with normal variable ``n_k``:
``(v_j - v_i) . n_k`` for every edge ``(i, j)`` of the face, and ``n_k . n_k - 1``.
Both vanish iff all face edges are orthogonal to a unit normal, i.e. the face is planar.
"""

from __future__ import annotations

import numpy as np

from polypat.optimization import EnergyTerm, ResidualGroup

from ._bounds import flag


class Planarity(EnergyTerm):
    """Eq. 2: edges orthogonal to a unit face normal (faces of degree >= 4).

    Parameters
    ----------
    refit_normals : bool
        At the start of every iteration set each face normal to its least-squares
        plane normal (the exact minimizer of the edge residuals over unit normals; a
        block-coordinate step that cannot raise the energy). Default True.
    """

    name = "planarity"
    default_weight = 1.0
    units = "length"
    role = "core"

    def __init__(self, problem, *, refit_normals: bool = True):
        self.problem = problem
        self.refit_normals = flag(refit_normals, "planarity: refit_normals")
        problem.face_normals()
        m = problem.mesh
        self.faces = np.flatnonzero(m.face_counts >= 4)
        corner_sel = m.face_counts[m.corner_face] >= 4
        self.h = np.flatnonzero(corner_sel)
        self.vi = m.halfedge_origin[self.h]
        self.vj = m.halfedge_target[self.h]
        self.f = m.corner_face[self.h]

    def groups(self, problem):
        cn = problem.cols("normals")
        edge_cols = np.concatenate(
            [problem.vertex_cols(self.vi), problem.vertex_cols(self.vj), cn[self.f]], axis=1
        )
        return [ResidualGroup(edge_cols, name="edges"), ResidualGroup(cn[self.faces], name="unit")]

    def update(self, problem, x):
        if not self.refit_normals or not len(self.faces):
            return
        N = problem.block_of(x, "normals")
        # least-squares plane normals of self.faces (the faces of degree >= 4, as face_planes'),
        # shared with the solver's planarity check of this iterate
        n_new = problem.face_planes(x)[0]
        old = N[self.faces]
        ref = np.where(
            np.linalg.norm(old, axis=1, keepdims=True) > 0,
            old,
            problem.mesh.face_normals[self.faces],
        )
        sign = np.where(np.einsum("ij,ij->i", n_new, ref) < 0, -1.0, 1.0)
        b = problem.blocks["normals"]
        xs = x[b.slice].reshape(-1, 3)
        xs[self.faces] = n_new * sign[:, None]
        x[b.slice] = xs.ravel()

    def _parts(self, x):
        """Edge vectors, their faces' normals, the unit-group normals and both groups' residuals."""
        p = self.problem
        V = p.vertices_of(x)
        N = p.block_of(x, "normals")
        e = V[self.vj] - V[self.vi]
        n = N[self.f]
        nf = N[self.faces]
        return e, n, nf, np.einsum("ij,ij->i", e, n), np.einsum("ij,ij->i", nf, nf) - 1.0

    def values(self, x):
        return list(self._parts(x)[3:])

    def residuals(self, x):
        e, n, nf, r_e, r_u = self._parts(x)
        return [(r_e, np.concatenate([-n, n, e], axis=1)), (r_u, 2.0 * nf)]

    def info(self):
        return {
            **super().info(),
            "refit_normals": self.refit_normals,
            "faces": int(len(self.faces)),
        }

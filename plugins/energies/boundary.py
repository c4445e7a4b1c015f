"""Guided boundary: boundary vertices of the pattern slide along the reference's boundary curve.

For each boundary vertex ``v`` of the pattern, ``b*`` is the closest point on the
boundary polyline of the reference surface and ``t`` the polyline's unit tangent
there (re-estimated each iteration). The residuals are the two components of
``v - b*`` orthogonal to ``t``, so the vertex may move along the curve only.
Without it, open patterns drift off the reference's boundary (measured).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from polypat.errors import OptimizationError
from polypat.optimize import EnergyTerm, ResidualGroup


def boundary_segments(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(S, 2) vertex pairs of the boundary edges of a triangle mesh."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    return u[cnt == 1]


class GuidedBoundary(EnergyTerm):
    """Boundary vertices stay on the reference surface's boundary curve (two residuals each)."""

    name = "boundary"
    default_weight = 1.0
    units = "length"
    role = "constraint"

    def __init__(self, problem, *, candidates: int = 8):
        if problem.reference is None:
            raise OptimizationError("energy term 'boundary' needs a reference surface")
        self.problem = problem
        ref = problem.reference
        seg = boundary_segments(ref.V, ref.F)
        if not len(seg):
            raise OptimizationError("boundary='guided' needs a reference surface with a boundary")
        self.A = ref.V[seg[:, 0]]
        self.B = ref.V[seg[:, 1]]
        self.tree = cKDTree(0.5 * (self.A + self.B))
        self.k = int(min(candidates, len(seg)))
        self.verts = np.flatnonzero(problem.mesh.boundary_vertex_mask)
        self.foot = np.zeros((len(self.verts), 3))
        self.U = np.zeros((len(self.verts), 2, 3))

    def groups(self, problem):
        vc = problem.vertex_cols(self.verts)
        return [ResidualGroup(np.concatenate([vc, vc]), name="boundary")]

    def update(self, problem, x):
        if not len(self.verts):
            return
        P = problem.vertices_of(x)[self.verts]
        _, cand = self.tree.query(P, k=self.k)
        cand = cand.reshape(len(P), -1)
        A, B = self.A[cand], self.B[cand]  # (n, k, 3)
        d = B - A
        t = np.einsum("nkj,nkj->nk", P[:, None, :] - A, d) / np.maximum(np.einsum("nkj,nkj->nk", d, d), 1e-300)
        Q = A + np.clip(t, 0, 1)[..., None] * d
        dist = np.linalg.norm(Q - P[:, None, :], axis=2)
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(P))
        self.foot = Q[rows, best]
        tan = d[rows, best]
        tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-300)
        # two unit vectors orthogonal to the tangent
        helper = np.where(np.abs(tan[:, [0]]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
        u1 = np.cross(tan, helper)
        u1 /= np.linalg.norm(u1, axis=1, keepdims=True)
        u2 = np.cross(tan, u1)
        self.U = np.stack([u1, u2], axis=1)

    def residuals(self, x):
        P = self.problem.vertices_of(x)[self.verts]
        d = P - self.foot
        r = np.concatenate([np.einsum("ij,ij->i", d, self.U[:, 0]), np.einsum("ij,ij->i", d, self.U[:, 1])])
        J = np.concatenate([self.U[:, 0], self.U[:, 1]])
        return [(r, J)]

"""Closeness to the reference surface (paper Eq. 3) and its face-barycenter variant.

Vertex closeness: ``(v_i - v_i*) . n_i*`` where ``v_i*`` is the closest point of the
reference to ``v_i`` and ``n_i*`` the (interpolated) surface normal there, both
re-estimated at the start of each iteration and constant during it: a vertex may
slide in the tangent plane of its foot point. The barycenter variant applies the
same residual to face barycenters (looser, for coarse or inconsistent tilings).
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.optimize import EnergyTerm, ResidualGroup


class Closeness(EnergyTerm):
    """Eq. 3: vertices stay on the tangent plane at their closest reference point.

    Parameters
    ----------
    exact : bool
        Use the exact AABB query every iteration instead of the warm-started fast path.
    """

    name = "closeness"
    default_weight = 0.1
    units = "length"
    role = "core"

    def __init__(self, problem, *, exact: bool = False):
        if problem.reference is None:
            raise OptimizationError(f"energy term {self.name!r} needs a reference surface")
        self.problem = problem
        self.exact = bool(exact)
        self._hit = None
        self.stats: dict = {}
        problem.reference.aabb  # build the search structures now, not inside the first iterations
        if not self.exact:
            problem.reference.embree

    def points(self, V):
        return V

    def groups(self, problem):
        return [ResidualGroup(problem.vertex_cols(np.arange(problem.mesh.n_vertices)), name="vertices")]

    def update(self, problem, x):
        P = self.points(problem.vertices_of(x))
        self._hit = problem.reference.closest(P, hint=self._hit, exact=self.exact)
        for k, v in self._hit.stats.items():
            self.stats[k] = self.stats.get(k, 0) + v

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        h = self._hit
        r = np.einsum("ij,ij->i", V - h.points, h.normals)
        return [(r, h.normals)]

    def info(self):
        return {**super().info(), "exact": self.exact, "queries": dict(self.stats)}


class BarycenterCloseness(Closeness):
    """Eq. 3 applied to face barycenters instead of vertices."""

    name = "closeness-barycenter"

    def __init__(self, problem, *, exact: bool = False):
        super().__init__(problem, exact=exact)
        m = problem.mesh
        self.degrees = [int(k) for k in np.unique(m.face_counts)]
        self.faces_by_degree = {k: m.faces_of_degree(k) for k in self.degrees}

    def points(self, V):
        return np.concatenate([V[self.faces_by_degree[k]].mean(axis=1) for k in self.degrees])

    def groups(self, problem):
        return [ResidualGroup(problem.vertex_cols(self.faces_by_degree[k]).reshape(-1, 3 * k), name=f"deg{k}")
                for k in self.degrees]

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        h = self._hit
        out, start = [], 0
        for k in self.degrees:
            F = self.faces_by_degree[k]
            sl = slice(start, start + len(F))
            start += len(F)
            c = V[F].mean(axis=1)
            n = h.normals[sl]
            r = np.einsum("ij,ij->i", c - h.points[sl], n)
            out.append((r, np.tile(n / k, (1, k))))
        return out

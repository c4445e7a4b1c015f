"""Deviation band: every vertex (optionally every panel centre) within ``D`` of the reference.

An inequality in guided projection, as the paper's Eqs. 9-11 are: with ``v*`` the closest point of
the reference to ``v`` and ``n*`` the surface normal there, both re-estimated every iteration and constant during it, the signed distance ``d = (v - v*) . n*``
must satisfy ``|d| <= D``, written as two rows with a slack each::

    D - d - s1^2 = 0,    D + d - s2^2 = 0

At the linearization point ``|d|`` is the foot-point distance. A point beyond the reference's edge
(offset leaving the foot triangle's normal) has no rows: the closeness and boundary terms bring it
back; the solver's health check still measures its distance against the band. The framework eliminates the slacks
exactly (``s^2 = max(a, 0)``), so a row costs nothing while the vertex is inside the band and pulls
it back, with the term's (high) weight, once it leaves. The rows aim at ``margin * D`` (default
0.9) so that what the penalty lets through stays within ``D``. With ``D = 0`` the two rows are a
closeness term of the band's weight: the vertices are pinned to the reference.

Face centres (``centres=True``): the same rows for the face barycenters, each with its own closest
point (one more warm-started query per iteration and rows over all a face's vertices).
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.optimization import EnergyTerm, ResidualGroup

from ._bounds import flag, fraction, length
from .closeness import plane_normals

#: the smallest band (mean edges) :meth:`DeviationBand.excess` measures against: a band of 0 holds
#: the points to within this
FLOOR = 1e-6


class DeviationBand(EnergyTerm):
    """``|(v - v*) . n*| <= D`` for every vertex (and face centre), with slacks.

    Parameters
    ----------
    bound : float
        ``D`` in the normalized frame (mean edges of the input pattern), >= 0.
    margin : float
        The rows aim at ``margin * D`` (in (0, 1], default 0.9).
    centres : bool
        Also bound the face barycenters (default False).
    """

    name = "deviation-band"
    default_weight = 10.0
    units = "length"
    role = "core"

    def __init__(self, problem, *, bound: float = 0.05, margin: float = 0.9, centres: bool = False):
        if problem.reference is None:
            raise OptimizationError(f"energy term {self.name!r} needs a reference surface")
        self.bound = length(bound, f"{self.name}: bound")
        self.margin = fraction(margin, f"{self.name}: margin")
        self.problem = problem
        self.centres = flag(centres, f"{self.name}: centres")
        m = problem.mesh
        self.degrees = [int(k) for k in np.unique(m.face_counts)] if self.centres else []
        self.faces_by_degree = {k: m.faces_of_degree(k) for k in self.degrees}
        self._vhit = self._chit = None
        problem.reference.aabb  # build the search structures now, not inside the first iterations

    def groups(self, problem):
        vc = problem.vertex_cols(np.arange(problem.mesh.n_vertices))
        out = [ResidualGroup(np.concatenate([vc, vc]), inequality=True, name="vertices")]
        for k in self.degrees:
            c = problem.vertex_cols(self.faces_by_degree[k]).reshape(-1, 3 * k)
            out.append(ResidualGroup(np.concatenate([c, c]), inequality=True, name=f"centres{k}"))
        return out

    def _centroids(self, V):
        return np.concatenate([V[self.faces_by_degree[k]].mean(axis=1) for k in self.degrees])

    def update(self, problem, x):
        V = problem.vertices_of(x)
        self._vhit = problem.vertex_closest(x)
        self.vfoot, self.vnormals = self._vhit.points, self._inert_off_edge(V, self._vhit)
        if self.degrees:
            C = self._centroids(V)
            self._chit = problem.reference.closest(C, hint=self._chit)
            self.cfoot, self.cnormals = self._chit.points, self._inert_off_edge(C, self._chit)

    @staticmethod
    def _inert_off_edge(P, h):
        """The surface normals at the foot points, 0 (rows that never bind) where a point lies
        beyond the reference's edge (its offset leaves the foot triangle's normal: the plane
        across the offset of :func:`.closeness.plane_normals`). There the closeness and boundary
        terms bring it back; band rows on that plane fought the boundary term's slide along the
        edge (measured on a Cairo pattern reaching 0.33 mean edges past a wavy reference's edge:
        corner vertices held 0.09 mean edges out, 0.034 without those rows)."""
        normals, n_off = plane_normals(P, h)
        if n_off:
            normals = normals.copy()
            normals[np.any(normals != h.normals, axis=1)] = 0.0
        return normals

    def signed(self, x):
        """Signed distances (normalized frame) of the vertices and, with ``centres``, the face
        centres (in :attr:`degrees` order) to their frozen tangent planes: ``(dv, dc)``."""
        V = self.problem.vertices_of(x)
        dv = np.einsum("ij,ij->i", V - self.vfoot, self.vnormals)
        dc = (
            np.einsum("ij,ij->i", self._centroids(V) - self.cfoot, self.cnormals)
            if self.degrees
            else np.zeros(0)
        )
        return dv, dc

    def _rows(self, d):
        b = self.margin * self.bound
        return np.concatenate([b - d, b + d])

    def values(self, x):
        dv, dc = self.signed(x)
        out = [self._rows(dv)]
        start = 0
        for k in self.degrees:
            n = len(self.faces_by_degree[k])
            out.append(self._rows(dc[start : start + n]))
            start += n
        return out

    def residuals(self, x):
        r = self.values(x)
        out = [(r[0], np.concatenate([-self.vnormals, self.vnormals]))]
        start = 0
        for i, k in enumerate(self.degrees):
            n = len(self.faces_by_degree[k])
            nk = np.tile(self.cnormals[start : start + n] / k, (1, k))
            out.append((r[1 + i], np.concatenate([-nk, nk])))
            start += n
        return out

    def excess(self, x) -> float:
        """Largest ``|d| / D`` over the bounded points at ``x`` (``D`` at least :data:`FLOOR`, so a
        band of 0 holds to within 1e-6 mean edges): the vertices' foot-point distances (the
        problem's closest-point query at ``x``, which the next iteration's update reuses; the frozen
        tangent planes do not see a vertex sliding past the surface's edge), the face centres'
        signed distances to their frozen planes."""
        dist = self.problem.vertex_closest(x).distances
        dc = self.signed(x)[1]
        worst = float(max(dist.max(initial=0.0), np.abs(dc).max(initial=0.0)))
        return worst / max(self.bound, FLOOR)

    def info(self):
        return {
            **super().info(),
            "bound": self.bound,
            "margin": self.margin,
            "centres": self.centres,
        }

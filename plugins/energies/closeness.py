"""Closeness to the reference surface (paper Eq. 3) and its face-barycenter variant.

Vertex closeness: ``(v_i - v_i*) . n_i*`` where ``v_i*`` is the closest point of the
reference to ``v_i`` and ``n_i*`` the (interpolated) surface normal there, both
re-estimated at the start of each iteration and constant during it: a vertex may
slide in the tangent plane of its foot point. The barycenter variant applies the
same residual to face barycenters (looser, for coarse or inconsistent tilings).

Off the surface's edge the tangent plane does not hold a vertex: a vertex beyond the
reference's boundary has its foot point on the boundary curve, where the offset ``v_i - v_i*``
is (partly) tangential, and sliding in that tangent plane takes it farther away. Where the
offset leaves the foot triangle's normal by more than ``OFF_SURFACE_ANGLE`` (beyond a boundary,
or off a sharp crease), the plane's normal is the offset's direction instead: the residual is
then the distance itself. Measured on a Cairo pattern reaching 0.33 mean edges beyond a wavy
reference's edge: closeness max after the run 0.70 (default boundary mode) and 0.24 (free)
mean edges with the tangent plane alone.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.optimization import EnergyTerm, ResidualGroup

from ._bounds import flag

OFF_SURFACE_ANGLE = 25.0  # degrees between the offset and the foot triangle's normal


def plane_normals(P: np.ndarray, h) -> tuple[np.ndarray, int]:
    """Normals of the planes that hold the points ``P`` near their foot points ``h``
    (:class:`~polypat.reference.ClosestPoints`): the surface normal there, or, where the offset
    ``P - foot`` leaves the foot triangle's normal by more than :data:`OFF_SURFACE_ANGLE` (beyond
    the surface's edge, off a crease), the offset's direction. Returns the normals and how many
    took the offset's direction."""
    d = P - h.points
    dist = np.maximum(h.distances, 1e-300)
    cos = np.abs(np.einsum("ij,ij->i", d, h.face_normals)) / dist
    off = (h.distances > 1e-9) & (cos < np.cos(np.radians(OFF_SURFACE_ANGLE)))
    normals = h.normals
    if (
        off.any()
    ):  # beyond the surface's edge: the plane across the offset (see the module docstring)
        normals = h.normals.copy()
        normals[off] = d[off] / dist[off, None]
    return normals, int(off.sum())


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
        self.exact = flag(exact, f"{self.name}: exact")
        self._hit = None
        self.stats: dict = {}
        problem.reference.aabb  # build the search structures now, not inside the first iterations
        if not self.exact:
            problem.reference.embree

    @property
    def shared(self) -> bool:
        """Whether :meth:`update` takes the problem's per-round vertex query
        (:meth:`~polypat.optimization.Problem.vertex_closest`): vertices, warm-started."""
        return not self.exact and type(self).points is Closeness.points

    def points(self, V):
        return V

    def groups(self, problem):
        return [
            ResidualGroup(problem.vertex_cols(np.arange(problem.mesh.n_vertices)), name="vertices")
        ]

    def update(self, problem, x):
        P = self.points(problem.vertices_of(x))
        if self.shared:  # the round's vertex query, shared with the other terms
            h = self._hit = problem.vertex_closest(x)
        else:
            h = self._hit = problem.reference.closest(P, hint=self._hit, exact=self.exact)
        for k, v in h.stats.items():
            self.stats[k] = self.stats.get(k, 0) + v
        self.normals, self.n_off_surface = plane_normals(P, h)

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        h = self._hit
        r = np.einsum("ij,ij->i", V - h.points, self.normals)
        return [(r, self.normals)]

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
        return [
            ResidualGroup(
                problem.vertex_cols(self.faces_by_degree[k]).reshape(-1, 3 * k), name=f"deg{k}"
            )
            for k in self.degrees
        ]

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        h = self._hit
        out, start = [], 0
        for k in self.degrees:
            F = self.faces_by_degree[k]
            sl = slice(start, start + len(F))
            start += len(F)
            c = V[F].mean(axis=1)
            n = self.normals[sl]
            r = np.einsum("ij,ij->i", c - h.points[sl], n)
            out.append((r, np.tile(n / k, (1, k))))
        return out

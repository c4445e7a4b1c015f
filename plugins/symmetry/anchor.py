"""Tangential anchor: the pattern keeps its layout on the surface while its faces get planar.

Closeness (Eq. 3) holds each vertex on the tangent plane of its foot point, so sliding
*along* the surface costs nothing. Alone that is harmless, but a regularizer with a
tangential gradient moves the whole pattern: the affine symmetries (Eqs. 5-8) compare a
pair's midpoint with a center and an axis from the reference normals ``n_k*``, and a
pair on a curved patch cannot be exactly symmetric in space, so the pattern lowers the
symmetry energy by sliding into the flattest region and squashing there (numbers below).

This term ties each vertex's *tangential* position to where the user put it::

    r_i = T_i^T (v_i - v_i^0)        (2 rows per vertex)

``v_i^0`` is the input position (fixed for the whole run) and ``T_i`` (3 x 2) an
orthonormal basis of the reference's tangent plane at the point closest to ``v_i``,
re-estimated each iteration and constant during it (like ``n_i*`` in Eq. 3); without a
reference, the tangent plane of the current pattern's vertex normal. The normal
component of the displacement is free, so the term does not compete with closeness.
Variants: ``rest="faces"`` anchors the face barycenters instead (tile shapes are free,
sliding tiles are not); ``rest="barycenter"`` only the mean tangential displacement of the
whole pattern (a rigid slide is resisted, a squash is not); ``boundary_only=True`` only
the boundary vertices.

``radius=R`` (mean edges) turns the equality into the soft inequality::

    R^2 - |T_i^T (v_i - v_i^0)|^2 >= 0      (1 row per vertex, or per face with rest="faces")

so a vertex (face barycenter) moves freely within R of its input position along the surface and
is held only at that distance.

Measured (tests/test_symmetry.py, symmetry weight 0.1, 200 iterations). Equality anchor, weight
0.01, on z = 0.03 x^2 + 0.005 x y^2: hexagons, (3,4,6,4), (3,6,3,6), (4,6,12), (4,8,8) and the
rhombille keep extent 0.99-1.00 of the input and no flips (without the term: extent 0.14-0.77,
faces down to 0.001 of their area, up to 25 flips), but planarity stalls at 2.6e-3 - 2e-2, and
it does so *without any symmetry term* too (hexagons: 1.5e-2 at weight 0.01, 9e-3 at 0.001; on an
elliptic paraboloid 3.1e-3): planar tiles need tangential deformations of 0.2-0.9 mean edges
(non-convex hexagons on saddles, Dupin-indicatrix shapes elsewhere) which a per-vertex anchor
prices. ``rest="faces", radius=0.5`` is the paper's construction (section 3.2: the dual centers
stay, the vertices deform), relaxed by half an edge: on a principal-aligned mixed surface
(z = 0.03 y^2 + 0.005 x^2 + 0.0015 x^3) with the symmetry terms kept out of the weight
continuation, hexagons, (3,4,6,4), (3,6,3,6), (4,8,8) and the rhombille get planar (< 1e-3) with
closeness max 0.02-0.09, extent 0.81-0.95, no flips. The term stays opt-in
(``terms=[..., ("tangential-anchor", {"rest": "faces", "radius": 0.5})]``).
"""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.optimization import EnergyTerm, ResidualGroup
from polypat.vectors import perpendicular_frame

from ._term import flag


def tangent_frames(normals: np.ndarray) -> np.ndarray:
    """(n, 2, 3) orthonormal bases of the planes orthogonal to the unit ``normals``."""
    return np.stack(perpendicular_frame(normals), axis=1)


class TangentialAnchor(EnergyTerm):
    """Resist tangential drift of the pattern on the reference (see the module docstring).

    Parameters
    ----------
    rest : {'vertices', 'faces', 'barycenter'}
        Anchor every vertex to its input position (default), every face barycenter, or
        only the pattern's vertex barycenter.
    boundary_only : bool
        Anchor only the pattern's boundary vertices (open patterns); default False.
    radius : float, optional
        Free within this tangential distance (mean edges) of the input position, held
        beyond it (a soft inequality; 'vertices' and 'faces' only). Default: none (equality).
    """

    name = "tangential-anchor"
    default_weight = 0.01
    units = "length"
    role = "regularizer"

    def __init__(
        self,
        problem,
        *,
        rest: str = "vertices",
        boundary_only: bool = False,
        radius: float | None = None,
    ):
        if rest not in ("vertices", "faces", "barycenter"):
            raise ConfigError(
                f"tangential-anchor: rest must be 'vertices', 'faces' or 'barycenter', got {rest!r}"
            )
        if radius is not None and (
            rest == "barycenter"
            or isinstance(radius, (bool, np.bool_))
            or not isinstance(radius, (int, float, np.integer, np.floating))
            or not 0 < float(radius) < np.inf
        ):
            raise ConfigError(
                f"tangential-anchor: radius must be a positive number (rest 'vertices' or 'faces'), "
                f"got {radius!r}"
            )
        self.radius = None if radius is None else float(radius)
        self.problem = problem
        self.rest = rest
        self.boundary_only = flag(boundary_only, "tangential-anchor: boundary_only")
        mesh = problem.mesh
        verts = (
            np.flatnonzero(mesh.boundary_vertex_mask)
            if self.boundary_only
            else np.arange(mesh.n_vertices)
        )
        self.verts = verts.astype(np.int64)
        self.v0 = mesh.vertices[self.verts].copy()
        self._hit = None
        self.T = (
            tangent_frames(mesh.vertex_normals[self.verts])
            if len(self.verts)
            else np.zeros((0, 2, 3))
        )
        if rest == "faces":
            self.degrees = [int(k) for k in np.unique(mesh.face_counts)]
            self.faces_by_degree = {k: mesh.faces_of_degree(k) for k in self.degrees}
            self.c0 = self._centroids(mesh.vertices)
            self.face_ids = np.concatenate(
                [np.flatnonzero(mesh.face_counts == k) for k in self.degrees]
            )
            self.T = tangent_frames(mesh.face_normals[self.face_ids])
        if problem.reference is not None:
            problem.reference.aabb  # build the search structure now, not inside the first iteration

    def _centroids(self, V):
        return np.concatenate([V[self.faces_by_degree[k]].mean(axis=1) for k in self.degrees])

    def groups(self, problem):
        if self.rest == "faces":
            out = []
            for k in self.degrees:
                c = problem.vertex_cols(self.faces_by_degree[k]).reshape(-1, 3 * k)
                out.append(
                    ResidualGroup(
                        c if self.radius else np.concatenate([c, c]),
                        inequality=bool(self.radius),
                        name=f"deg{k}",
                    )
                )
            return out
        vc = problem.vertex_cols(self.verts)  # (n, 3)
        if self.rest == "barycenter":
            return [ResidualGroup(np.tile(vc.reshape(1, -1), (2, 1)), name="barycenter")]
        if self.radius:
            return [ResidualGroup(vc, inequality=True, name="vertices")]
        return [ResidualGroup(np.concatenate([vc, vc]), name="vertices")]

    def update(self, problem, x):
        if not len(self.verts):
            return
        V = problem.vertices_of(x)[self.verts]
        if self.rest == "faces":
            C = self._centroids(problem.vertices_of(x))
            if problem.reference is not None:
                self._hit = problem.reference.closest(C, hint=self._hit)
                self.T = tangent_frames(np.asarray(self._hit.normals, dtype=float))
            else:
                m = problem.mesh.with_vertices(problem.vertices_of(x))
                self.T = tangent_frames(m.face_normals[self.face_ids])
            return
        if problem.reference is not None:
            self._hit = problem.reference.closest(V, hint=self._hit)
            normals = np.asarray(self._hit.normals, dtype=float)
        else:
            normals = problem.mesh.with_vertices(problem.vertices_of(x)).vertex_normals[self.verts]
        if self.rest == "barycenter":
            n = normals.sum(axis=0)
            n = n / max(np.linalg.norm(n), 1e-300)
            self.T = np.repeat(tangent_frames(n[None])[:1], len(self.verts), axis=0)
        else:
            self.T = tangent_frames(normals)

    def residuals(self, x):
        T = self.T
        if self.rest == "faces":
            V = self.problem.vertices_of(x)
            out, start = [], 0
            for k in self.degrees:
                F = self.faces_by_degree[k]
                sl = slice(start, start + len(F))
                start += len(F)
                d = V[F].mean(axis=1) - self.c0[sl]
                t1, t2 = T[sl, 0], T[sl, 1]
                a1, a2 = np.einsum("ij,ij->i", d, t1), np.einsum("ij,ij->i", d, t2)
                if self.radius:
                    g = -2.0 * (a1[:, None] * t1 + a2[:, None] * t2) / k
                    out.append((self.radius**2 - a1 * a1 - a2 * a2, np.tile(g, (1, k))))
                    continue
                out.append(
                    (
                        np.concatenate([a1, a2]),
                        np.concatenate([np.tile(t1 / k, (1, k)), np.tile(t2 / k, (1, k))]),
                    )
                )
            return out
        d = self.problem.vertices_of(x)[self.verts] - self.v0  # (n, 3)
        if self.rest == "barycenter":
            k = max(len(self.verts), 1)
            t = T[0] if len(T) else np.zeros((2, 3))
            r = t @ d.mean(axis=0) if len(d) else np.zeros(2)
            J = np.repeat(t[:, None, :] / k, len(self.verts), axis=1).reshape(2, -1)
            return [(r, J)]
        a1, a2 = np.einsum("ij,ij->i", d, T[:, 0]), np.einsum("ij,ij->i", d, T[:, 1])
        if self.radius:  # free within the radius: R^2 - |T^T d|^2 >= 0
            return [
                (
                    self.radius**2 - a1 * a1 - a2 * a2,
                    -2.0 * (a1[:, None] * T[:, 0] + a2[:, None] * T[:, 1]),
                )
            ]
        return [(np.concatenate([a1, a2]), np.concatenate([T[:, 0], T[:, 1]]))]

    def info(self):
        return {
            **super().info(),
            "rest": self.rest,
            "boundary_only": self.boundary_only,
            "radius": self.radius,
            "vertices": int(len(self.verts)),
        }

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

Measured (tests/test_symmetry.py, open surface z = 0.03 x^2 + 0.005 x y^2, symmetry weight
0.1, 200 iterations, weight 0.01 here): hexagons, (3,4,6,4), (3,6,3,6), (4,6,12), (4,8,8) and
the rhombille keep extent 0.99-1.00 of the input, faces >= 0.64 of their area and no flips
(without the term: extent 0.14-0.77, faces down to 0.001 of their area, up to 25 flips), but
planarity stalls at 2.6e-3 - 2e-2: held in place, the tiles cannot take the shapes planarity
needs there without leaving the surface. The same holds for the variants above and for weight
0.001; the term is therefore opt-in (``terms=[..., "tangential-anchor"]``).
"""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.optimize import EnergyTerm, ResidualGroup


def tangent_frames(normals: np.ndarray) -> np.ndarray:
    """(n, 2, 3) orthonormal bases of the planes orthogonal to the unit ``normals``."""
    n = np.asarray(normals, dtype=float)
    helper = np.where(np.abs(n[:, [0]]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t1 = np.cross(n, helper)
    t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-300)
    t2 = np.cross(n, t1)
    return np.stack([t1, t2], axis=1)


class TangentialAnchor(EnergyTerm):
    """Resist tangential drift of the pattern on the reference (see the module docstring).

    Parameters
    ----------
    rest : {'vertices', 'barycenter'}
        Anchor every vertex to its input position (default), or only the pattern's
        vertex barycenter.
    boundary_only : bool
        Anchor only the pattern's boundary vertices (open patterns); default False.
    """

    name = "tangential-anchor"
    default_weight = 0.01
    units = "length"
    role = "regularizer"

    def __init__(self, problem, *, rest: str = "vertices", boundary_only: bool = False):
        if rest not in ("vertices", "faces", "barycenter"):
            raise ConfigError(f"tangential-anchor: rest must be 'vertices', 'faces' or 'barycenter', got {rest!r}")
        self.problem = problem
        self.rest = rest
        self.boundary_only = bool(boundary_only)
        mesh = problem.mesh
        verts = np.flatnonzero(mesh.boundary_vertex_mask) if self.boundary_only else np.arange(mesh.n_vertices)
        self.verts = verts.astype(np.int64)
        self.v0 = mesh.vertices[self.verts].copy()
        self._hit = None
        self.T = tangent_frames(mesh.vertex_normals[self.verts]) if len(self.verts) else np.zeros((0, 2, 3))
        if rest == "faces":
            self.degrees = [int(k) for k in np.unique(mesh.face_counts)]
            self.faces_by_degree = {k: mesh.faces_of_degree(k) for k in self.degrees}
            self.c0 = self._centroids(mesh.vertices)
            self.face_ids = np.concatenate([np.flatnonzero(mesh.face_counts == k) for k in self.degrees])
            self.T = tangent_frames(mesh.face_normals[self.face_ids])

    def _centroids(self, V):
        return np.concatenate([V[self.faces_by_degree[k]].mean(axis=1) for k in self.degrees])
        if problem.reference is not None:
            problem.reference.aabb  # build the search structure now, not inside the first iteration

    def groups(self, problem):
        if self.rest == "faces":
            out = []
            for k in self.degrees:
                c = problem.vertex_cols(self.faces_by_degree[k]).reshape(-1, 3 * k)
                out.append(ResidualGroup(np.concatenate([c, c]), name=f"deg{k}"))
            return out
        vc = problem.vertex_cols(self.verts)                              # (n, 3)
        if self.rest == "barycenter":
            return [ResidualGroup(np.tile(vc.reshape(1, -1), (2, 1)), name="barycenter")]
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
                r = np.concatenate([np.einsum("ij,ij->i", d, t1), np.einsum("ij,ij->i", d, t2)])
                out.append((r, np.concatenate([np.tile(t1 / k, (1, k)), np.tile(t2 / k, (1, k))])))
            return out
        d = self.problem.vertices_of(x)[self.verts] - self.v0              # (n, 3)
        if self.rest == "barycenter":
            k = max(len(self.verts), 1)
            t = T[0] if len(T) else np.zeros((2, 3))
            r = t @ d.mean(axis=0) if len(d) else np.zeros(2)
            J = np.repeat(t[:, None, :] / k, len(self.verts), axis=1).reshape(2, -1)
            return [(r, J)]
        r = np.concatenate([np.einsum("ij,ij->i", d, T[:, 0]), np.einsum("ij,ij->i", d, T[:, 1])])
        return [(r, np.concatenate([T[:, 0], T[:, 1]]))]

    def info(self):
        return {**super().info(), "rest": self.rest, "boundary_only": self.boundary_only,
                "vertices": int(len(self.verts))}

"""Self-intersection avoidance (paper Eq. 9).

For every corner ``i`` of face ``k``: ``(v_i - c_k) x (v_{i+1} - c_k) . n_k >= margin``,
with the barycenter ``c_k`` and unit normal ``n_k`` evaluated at the start of each
iteration and constant during it (``n_k``: the face normal as in the paper, or with
``normal="reference"`` the reference normal at ``c_k``'s closest point). As in the paper the inequality is a slack residual
``a - nu^2``; the framework eliminates the slack exactly.
"""

from __future__ import annotations

import numpy as np

from polypat.optimize import EnergyTerm, ResidualGroup


class SelfIntersection(EnergyTerm):
    """Eq. 9: every barycenter-corner triangle keeps a non-negative area along the face normal.

    Parameters
    ----------
    margin : float
        Lower bound for twice the corner-triangle area (normalized frame, mean edge 1) in
        triangles and quads (a unit square's value is 0.5). The paper uses 0; the soft
        inequality then leaves corners slightly negative (folded) on small curved test
        patches, with 0.1 none did. Default 0.1.
    nonconvex_margin : float
        The same bound in faces of degree >= 5 (a regular hexagon's value is 0.87). Planar
        hexagons in negatively curved regions must go non-convex (paper, section 3): with
        0.1 the worst faces of the 6,960-vertex hex benchmark sat at corners ~0.06 and the
        max planarity stalled at 1.2e-3 after 100 iterations; with 0.05 it reached < 1e-3
        after 41. (0.05 for quads too made the 7,056-vertex quad run oscillate: not
        converged after 100 iterations, 5 flipped faces.) Folds that the softer bound
        lets through are caught by :meth:`defects`: the solver does not report convergence
        while a corner is folded. Default ``min(margin, 0.05)``.
    normal : {'face', 'reference'}
        The direction the corner areas are measured along: the face's own normal at the
        start of the iteration (default, the paper), or the reference surface's normal at
        the barycenter's closest point ('face' without a reference), which also sees a face
        that turns over as a whole without folding (the face normal cannot; 2 such flips
        were seen in the 7,000-vertex quad benchmark). On the 9 quality cases of the tests
        both gave the same results; with face symmetry on a mixed surface (the symmetry
        tests) 'reference' stalled at planarity 1.4e-3 where 'face' reached 9.9e-4.
    """

    name = "self-intersection"
    default_weight = 1.0
    units = "length^2"
    role = "degeneracy"

    def __init__(self, problem, *, margin: float = 0.1, nonconvex_margin: float | None = None, normal: str = "face"):
        self.problem = problem
        self.margin = float(margin)
        self.nonconvex_margin = min(self.margin, 0.05) if nonconvex_margin is None else float(nonconvex_margin)
        if normal not in ("face", "reference"):
            from polypat.errors import OptimizationError

            raise OptimizationError(f"self-intersection: normal must be 'face' or 'reference', got {normal!r}")
        if normal == "reference" and problem.reference is None:
            normal = "face"
        self.normal = normal
        self._hit = None
        m = problem.mesh
        self.vi = m.halfedge_origin.copy()
        self.vj = m.halfedge_target.copy()
        self.f = m.corner_face.copy()
        self.c = None
        self.n = None
        deg = m.face_counts[self.f]
        self._margin = np.where(deg >= 5, self.nonconvex_margin, self.margin)

    def groups(self, problem):
        cols = np.concatenate([problem.vertex_cols(self.vi), problem.vertex_cols(self.vj)], axis=1)
        return [ResidualGroup(cols, inequality=True, name="corners")]

    def update(self, problem, x):
        m = problem.mesh
        V = problem.vertices_of(x)
        P = V[m.face_indices]
        c = np.zeros((m.n_faces, 3))
        np.add.at(c, m.corner_face, P)
        c /= np.maximum(m.face_counts, 1)[:, None]
        va = np.zeros((m.n_faces, 3))
        np.add.at(va, m.corner_face, np.cross(P - c[m.corner_face], P[m.next_corner] - c[m.corner_face]))
        ln = np.linalg.norm(va, axis=1)
        fallback = problem.mesh.face_normals
        self.n = np.where(ln[:, None] > 1e-12, va / np.maximum(ln, 1e-300)[:, None], fallback)
        if self.normal == "reference":
            # the reference normal at the barycenter's closest point, oriented like the face
            # started: a face can then neither fold nor turn over relative to the surface
            self._hit = problem.reference.closest(c, hint=self._hit)
            nr = self._hit.normals
            if not hasattr(self, "_sign"):
                self._sign = np.where(np.einsum("ij,ij->i", nr, fallback) < 0, -1.0, 1.0)
            self.n = nr * self._sign[:, None]
        self.c = c

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        c = self.c[self.f]
        n = self.n[self.f]
        a = V[self.vi] - c
        b = V[self.vj] - c
        r = np.einsum("ij,ij->i", np.cross(a, b), n) - self._margin
        J = np.concatenate([np.cross(b, n), np.cross(n, a)], axis=1)
        return [(r, J)]

    def defects(self, x):
        """Folded corners at ``x``: barycenter-corner triangles with non-positive area along the
        face's Newell normal (the definition of :func:`polypat.metrics.corner_areas`)."""
        from polypat.metrics import corner_areas

        return int(np.count_nonzero(corner_areas(self.problem.mesh, self.problem.vertices_of(x)) <= 1e-9))

    def info(self):
        return {**super().info(), "margin": self.margin, "nonconvex_margin": self.nonconvex_margin, "normal": self.normal}

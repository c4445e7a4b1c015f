"""Self-intersection avoidance (paper Eq. 9).

For every corner ``i`` of face ``k``: ``(v_i - c_k) x (v_{i+1} - c_k) . n_k >= margin``,
with the unit normal ``n_k`` evaluated at the start of each iteration and constant during
it (by default the reference surface's normal at the face; ``normal="face"``:
the face normal as in the paper). The center ``c_k`` is, by default, a variable per face
(eliminated exactly, like the face normals); with ``center="barycenter"`` it is the paper's
barycenter, frozen during the iteration. As in the paper the inequality is a slack
residual ``a - nu^2``; the framework eliminates the slack exactly.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.metrics import corner_areas
from polypat.optimization import EnergyTerm, ResidualGroup
from polypat.vectors import cross3

from ._bounds import fraction, length, relative_floor

#: the vertices' reference normals of a face whose mean is shorter than this (the normals spread
#: over more than ~25 degrees) are not averaged: that face queries its own barycenter
SPREAD = 0.9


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
    keep : float
        A corner whose input value is already below its margin is bounded by ``keep`` times
        that value instead (0 where the input corner is folded, the paper's bound), so the term
        does not inflate a pattern's own thin triangles. Measured on a 3.12.12* pattern over a
        wavy open sheet (field-aligned base with thin boundary cells): faces grew up to 1.25x
        (90th percentile) with the absolute margin. Default 0.95, as Eqs. 10 and 11.
    center : {'variable', 'barycenter'}
        The point the corner triangles fan from. 'barycenter' is the paper's: the face's
        vertex average, frozen during each iteration. 'variable' (default) makes it a
        variable per face (3 unknowns, eliminated exactly like the face normals, so the
        factorized system keeps its pattern): the inequalities then say the face is
        star-shaped about *some* point, which is what a simple panel needs, and no frozen
        barycenter goes stale within a step. Measured on the optimizer benchmark (mixed
        height field): hex 6,960 vertices planar after 22 iterations instead of 41, final
        closeness max 0.029 instead of 0.044 mean edges, Eq. 9 energy 1e-3 instead of ~2
        (planar hexagons in negatively curved regions are simple but not star-shaped about
        their barycenter); quad 7,056 planar after 25 iterations and settled, where the
        frozen barycenters let the settling phase oscillate (corners met against the old
        barycenter, violated against the new one) until 2 faces flipped.
    normal : {'reference', 'face'}
        The direction the corner areas are measured along: the reference surface's normal at
        the face (default; 'face' without a reference; the mean of the normals at its vertices'
        closest points, see :meth:`_reference_normals`), which also sees
        a face that turns over as a whole without folding, or the face's own normal at the
        start of the iteration (the paper), which cannot. Measured with the current solver:
        the full-size fig23 six_4612_face sample ended with one boundary quad turned over
        with 'face', none with 'reference' (closeness max 0.13 instead of 0.16); the
        optimizer benchmark needed the same iterations (hex 6,960: 20, quad 7,056: 26) and the
        quality, symmetry and sample tests pass with both (coarse samples' max planarity: 11
        of 18 configs within 2%, 3 lower, 4 higher, the most cyclide 3636star_edge 3.1e-3
        instead of 1.3e-3 and fig23 4612_face 8.9e-4 instead of 4.7e-4).
    """

    name = "self-intersection"
    default_weight = 1.0
    units = "length^2"
    role = "degeneracy"

    def __init__(
        self,
        problem,
        *,
        margin: float = 0.1,
        nonconvex_margin: float | None = None,
        normal: str = "reference",
        center: str = "variable",
        keep: float = 0.95,
    ):
        self.problem = problem
        if center not in ("barycenter", "variable"):
            raise OptimizationError(
                f"self-intersection: center must be 'barycenter' or 'variable', got {center!r}"
            )
        self.center = center
        self.margin = length(margin, "self-intersection: margin")
        self.nonconvex_margin = (
            min(self.margin, 0.05)
            if nonconvex_margin is None
            else length(nonconvex_margin, "self-intersection: nonconvex_margin")
        )
        if normal not in ("face", "reference"):
            raise OptimizationError(
                f"self-intersection: normal must be 'face' or 'reference', got {normal!r}"
            )
        if normal == "reference" and problem.reference is None:
            normal = "face"
        self.normal = normal
        m = problem.mesh
        self.vi = m.halfedge_origin.copy()
        self.vj = m.halfedge_target.copy()
        self.f = m.corner_face.copy()
        self.c = None
        self.n = None
        self._corner_n = None
        self._kept = None  # (vertices, centers, corners) of the latest update, see _corners_at
        deg = m.face_counts[self.f]
        margin_ = np.where(deg >= 5, self.nonconvex_margin, self.margin)
        # a corner the input itself has below the margin (the thin triangles of a kis pattern on
        # an irregular base) is bounded by keep times its input value, as Eqs. 10 and 11 are
        self.keep = fraction(keep, "self-intersection: keep")
        a0 = 2.0 * corner_areas(
            m
        )  # the residual's measure: twice the corner area, about the barycenter
        self._margin, self.n_relative = relative_floor(a0, margin_, self.keep)
        if center == "variable":
            problem.add_variables(
                "corner-centers", m.face_centroids.ravel(), block_size=3, eliminate=True
            )

    def groups(self, problem):
        cols = [problem.vertex_cols(self.vi), problem.vertex_cols(self.vj)]
        if self.center == "variable":
            cols.append(problem.cols("corner-centers")[self.f])
        return [ResidualGroup(np.concatenate(cols, axis=1), inequality=True, name="corners")]

    def update(self, problem, x):
        m = problem.mesh
        V = problem.vertices_of(x)
        P = V[m.face_indices]
        c = m.face_sum(P) / np.maximum(m.face_counts, 1)[:, None]
        fallback = problem.mesh.face_normals
        if self.normal == "face":
            va = m.face_sum(cross3(P - c[m.corner_face], P[m.next_corner] - c[m.corner_face]))
            ln = np.linalg.norm(va, axis=1)
            self.n = np.where(ln[:, None] > 1e-12, va / np.maximum(ln, 1e-300)[:, None], fallback)
        else:
            # the reference normal at the face, oriented like the face started: a face can then
            # neither fold nor turn over relative to the surface
            nr = self._reference_normals(problem, x, c)
            if not hasattr(self, "_sign"):
                self._sign = np.where(np.einsum("ij,ij->i", nr, fallback) < 0, -1.0, 1.0)
            self.n = nr * self._sign[:, None]
        self.c = c
        self._corner_n = self.n[self.f]  # per corner, frozen with n for the iteration
        self._kept = None
        if self.center == "variable":
            # per face, fan from the barycenter again where it violates the corners less than
            # the current center (a block-coordinate step that cannot raise the energy)
            C = problem.block_of(x, "corner-centers")

            def violation(corners):
                return np.bincount(
                    self.f, weights=np.minimum(corners[0], 0.0) ** 2, minlength=m.n_faces
                )

            at = self._corners(V, C)
            vC = violation(at)
            if (
                vC.any()
            ):  # no corner violated at the current centers: the barycenters cannot do better
                at_c = self._corners(V, c)
                reset = violation(at_c) < vC
                if reset.any():
                    b = problem.blocks["corner-centers"]
                    xs = x[b.slice].reshape(-1, 3)
                    xs[reset] = c[reset]
                    x[b.slice] = xs.ravel()
                    on = reset[self.f]  # the corners now fanned from the barycenter: as computed
                    at = (np.where(on, at_c[0], at[0]),) + tuple(
                        np.where(on[:, None], u, v) for u, v in zip(at_c[1:], at[1:])
                    )
            # the corners at the updated centers, for the linearization at this very x
            self._kept = (V.copy(), problem.block_of(x, "corner-centers").copy(), at)

    def _reference_normals(self, problem, x, c):
        """Unit reference normals per face: the mean of the surface normals at its vertices' foot
        points (the round's shared vertex query, :meth:`~polypat.optimization.Problem.vertex_closest`),
        or, where those disagree by more than ``SPREAD`` (a face across a crease or a thin part of
        the reference), the normal at its barycenter's own closest point. Measured on the
        optimizer benchmark: the same iterations and quality as querying every barycenter, one
        reference query per iteration less."""
        m = problem.mesh
        nv = problem.vertex_closest(x).normals
        s = m.face_sum(nv[m.face_indices])
        ln = np.linalg.norm(s, axis=1)
        nr = s / np.maximum(ln, 1e-300)[:, None]
        odd = np.flatnonzero(ln < SPREAD * m.face_counts)
        if odd.size:
            nr[odd] = problem.reference.closest(c[odd]).normals
        return nr

    def _corners(self, V, C):
        """Per corner: the residual (twice the corner area along n minus the margin) about the
        per-face centers ``C``, and the corner's two spokes ``(v_i - c, v_{i+1} - c)``."""
        c = C[self.f]
        a, b = V[self.vi] - c, V[self.vj] - c
        return np.einsum("ij,ij->i", cross3(a, b), self._corner_n) - self._margin, a, b

    def _corners_at(self, x):
        """:meth:`_corners` at ``x`` about this iteration's centers (variables or barycenters);
        :meth:`update`'s own where ``x`` has its vertices and centers."""
        V = self.problem.vertices_of(x)
        C = self.problem.block_of(x, "corner-centers") if self.center == "variable" else self.c
        kept = self._kept
        if kept is not None and np.array_equal(kept[0], V) and np.array_equal(kept[1], C):
            return kept[2]
        return self._corners(V, C)

    def values(self, x):
        return [self._corners_at(x)[0]]

    def residuals(self, x):
        r, a, b = self._corners_at(x)
        n = self._corner_n
        Ja, Jb = cross3(b, n), cross3(n, a)
        J = [Ja, Jb] + ([-(Ja + Jb)] if self.center == "variable" else [])
        return [(r, np.concatenate(J, axis=1))]

    def defects(self, x):
        """Folded corners at ``x``: corner triangles with non-positive area along the face's Newell
        normal, about the barycenter (the definition of :func:`polypat.metrics.corner_areas`) or,
        with ``center="variable"``, about the face's center variable (all positive certifies the
        planar polygon star-shaped about that point, hence simple). A face with a folded corner may
        still be simple (star-shaped about no point this term finds: a non-convex heptagon at a
        singularity on negative curvature); the solver tells those apart with the exact crossing
        test (:func:`polypat.metrics.self_intersections`)."""
        C = self.problem.block_of(x, "corner-centers") if self.center == "variable" else None
        return int(
            np.count_nonzero(
                corner_areas(self.problem.mesh, self.problem.vertices_of(x), centers=C) <= 1e-9
            )
        )

    def info(self):
        return {
            **super().info(),
            "margin": self.margin,
            "nonconvex_margin": self.nonconvex_margin,
            "normal": self.normal,
            "center": self.center,
            "keep": self.keep,
            "n_relative": self.n_relative,
        }

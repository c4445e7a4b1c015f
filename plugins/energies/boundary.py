"""Guided boundary: boundary vertices neither drift inward nor get dragged across the surface.

Each boundary vertex ``v`` of the pattern (initial position ``v0``) is one of two kinds,
decided once from the initial pattern:

* **on the reference boundary** (``v0`` within ``on_boundary`` mean edges of the reference
  surface's boundary polyline, or beyond the reference's edge: its closest point on the surface
  is on that polyline): ``b*`` is the closest point on that polyline and ``t`` its
  unit tangent, both re-estimated each iteration; the residuals are the two components
  of ``v - b*`` orthogonal to ``t``, so the vertex slides along the curve only;
* **inside the reference** (e.g. a pattern of complete tiles whose boundary lies within
  the surface's): one residual ``(v - v0) . o``, with ``o`` the pattern's outward
  in-surface boundary direction at ``v0`` (orthogonal to the pattern's boundary tangent
  and its vertex normal), so the vertex may slide along the pattern's own boundary (and
  off the surface, which the closeness term governs) but not inward or outward.

Every boundary vertex not held on the curve (the inner ones, and in the ``edge`` mode the free
ones) also gets an inequality: it may not cross the reference's boundary curve outward,
``(b* - v) . u >= 0`` with ``b*`` its closest point on the curve and ``u`` the curve's outward
in-surface normal there (at a segment's end the curve vertex's), re-estimated each iteration, at
``INSIDE_WEIGHT`` times the term's weight. Measured on the coarse floret sample of the
architectural six (guided): a spike vertex that started 0.37 mean edges inside the edge slid
along its own boundary line to 0.73 mean edges beyond it; with the inequality 0.35.

Measured on the (4,6,12) roof sample, whose complete-tile boundary lies well inside the
reference boundary: pulling every boundary vertex onto the reference curve started with
energy ~746 and stretched the boundary tiles (min edge / mean 0.028); without any
boundary term an open hyperbolic-paraboloid pattern shrank from 10 m to 5.8 m across.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.optimization import EnergyTerm, ResidualGroup
from polypat.vectors import perpendicular_frame

#: weight of the inside inequality relative to the term's (the closeness weight over the boundary
#: weight by default): at the full weight it folded a boundary pentagon of the full-size six floret
#: sample (one self-intersecting face, none at 0.1 or 0.25; coarse closeness max 0.41 at 1, 0.35 at 0.1)
INSIDE_WEIGHT = 0.1


def boundary_segments(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S, 2) vertex pairs of the boundary edges (used by one triangle) of a triangle mesh, and
    (S,) the vertex of that triangle opposite each edge."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1).astype(np.int64)
    opposite = np.concatenate([F[:, 2], F[:, 0], F[:, 1]])
    n = max(int(len(V)), int(e.max(initial=-1)) + 1, 1)
    u, first, cnt = np.unique(
        e[:, 0] * n + e[:, 1], return_index=True, return_counts=True
    )  # 1D keys: ~10x faster
    b = cnt == 1
    return np.stack([u[b] // n, u[b] % n], axis=1), opposite[first[b]]


def segment_outward(V: np.ndarray, seg: np.ndarray, opposite: np.ndarray) -> np.ndarray:
    """(S, 3) unit outward directions of boundary segments ``seg`` of a triangle mesh (their
    triangles' ``opposite`` vertices from :func:`boundary_segments`): in the plane of the
    segment's triangle, orthogonal to the segment, away from the triangle."""
    A, B, C = V[seg[:, 0]], V[seg[:, 1]], V[opposite]
    t = B - A
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    w = 0.5 * (A + B) - C
    w -= np.einsum("ij,ij->i", w, t)[:, None] * t
    return w / np.maximum(np.linalg.norm(w, axis=1, keepdims=True), 1e-300)


def outward_directions(mesh, verts: np.ndarray) -> np.ndarray:
    """(len(verts), 3) unit outward in-surface directions of the mesh's boundary at ``verts``."""
    V = mesh.vertices
    bh = np.flatnonzero(mesh.edge_face_count[mesh.halfedge_edge] == 1)
    o, t = mesh.halfedge_origin[bh], mesh.halfedge_target[bh]
    d = V[t] - V[o]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    tan = np.zeros_like(V)
    np.add.at(tan, o, d)
    np.add.at(tan, t, d)
    # away from the incident faces' centroids: decides the sign, and the direction where the
    # boundary tangent vanishes (a spike)
    vf = mesh.vertex_face_matrix
    cnt = np.asarray(vf.sum(axis=1)).ravel()
    away = V - (vf @ mesh.face_centroids) / np.maximum(cnt, 1)[:, None]
    n = mesh.vertex_normals[verts]
    tv = tan[verts]
    out = np.cross(tv, n)
    weak = np.linalg.norm(out, axis=1) < 1e-6
    a = away[verts]
    out[weak] = a[weak] - np.einsum("ij,ij->i", a[weak], n[weak])[:, None] * n[weak]
    out *= np.where(np.einsum("ij,ij->i", out, a) < 0, -1.0, 1.0)[:, None]
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-300)


class GuidedBoundary(EnergyTerm):
    """Boundary vertices slide along the reference boundary where they start on it, else along
    the pattern's own boundary (see the module docstring).

    Parameters
    ----------
    on_boundary : float
        A boundary vertex starting within this distance (normalized frame, mean edges) of
        the reference surface's boundary curve is held on that curve. Default 0.25.
    candidates : int
        Reference boundary segments examined per vertex (nearest midpoints).
    inner : {'slide', 'free'}
        The other boundary vertices: held on their own boundary line (``slide``, the
        ``boundary='guided'`` mode) or left free (``free``, the ``boundary='edge'`` mode: only
        a pattern that reaches the reference's edge is held there).
    follows : float
        With ``inner='free'``: a pattern whose boundary vertices lie within this distance
        (in tiles: the square root of the boundary faces' 90th-percentile area; median over the
        boundary vertices) of the reference's boundary curve *follows* the edge, and its
        other boundary vertices are held on their own line as with ``slide``. Bases made from a
        mesh end about half an edge inside its edge (the hex base's boundary vertices are
        triangle centroids): left free, such a boundary drifts inward and the pattern shrinks;
        held, it keeps its area at the same planarity. Default 1.5 (0 turns it off).
    """

    name = "boundary"
    default_weight = 1.0
    units = "length"
    role = "constraint"

    def __init__(
        self,
        problem,
        *,
        on_boundary: float = 0.25,
        candidates: int = 8,
        inner: str = "slide",
        follows: float = 1.5,
    ):
        if problem.reference is None:
            raise OptimizationError("energy term 'boundary' needs a reference surface")
        if inner not in ("slide", "free"):
            raise OptimizationError(f"boundary: inner must be 'slide' or 'free', got {inner!r}")
        self.problem = problem
        self.on_boundary = float(on_boundary)
        self.inner_mode = inner
        ref = problem.reference
        mesh = problem.mesh
        allb = np.flatnonzero(mesh.boundary_vertex_mask)
        P = mesh.vertices[allb]
        seg, opposite = boundary_segments(ref.V, ref.F)
        if not len(allb):  # a closed pattern: no boundary, so no curve to search
            seg, opposite = seg[:0], opposite[:0]
        to_surface = ref.closest(P, exact=True).distances if len(seg) else None
        follow_gap = follows * _boundary_tile_size(mesh)
        if len(seg) and len(allb) and inner == "free":
            # only vertices near the reference's boundary matter: skip the curve search (and the
            # KD-tree's import) when none is within reach of a boundary vertex of the reference
            reach = max(self.on_boundary, follow_gap) + float(
                np.linalg.norm(ref.V[seg[:, 1]] - ref.V[seg[:, 0]], axis=1).max()
            )
            if (
                _min_distances(P, ref.V[np.unique(seg)]).min() > reach
                and to_surface.max() <= self.on_boundary
            ):
                seg, opposite = (
                    seg[:0],
                    opposite[:0],
                )  # (a vertex off the surface may be beyond the edge)
        self.A = ref.V[seg[:, 0]] if len(seg) else np.zeros((0, 3))
        self.B = ref.V[seg[:, 1]] if len(seg) else np.zeros((0, 3))
        self.seg_out = segment_outward(ref.V, seg, opposite) if len(seg) else np.zeros((0, 3))
        # at a segment's end the outward direction is the curve vertex's (the sum of its segments'):
        # near a reflex corner one segment's alone would call a point inside the surface outside
        vout = np.zeros_like(ref.V)
        for k in range(2):
            np.add.at(vout, seg[:, k], self.seg_out)
        vout /= np.maximum(np.linalg.norm(vout, axis=1, keepdims=True), 1e-300)
        self.end_out = (
            np.stack([vout[seg[:, 0]], vout[seg[:, 1]]], axis=1)
            if len(seg)
            else np.zeros((0, 2, 3))
        )
        self.k = int(min(candidates, len(seg)))
        if len(seg) and len(allb):  # (a closed pattern has no boundary vertices: no rows)
            from scipy.spatial import cKDTree  # imported here: scipy.spatial costs ~0.2 s to import

            self.tree = cKDTree(0.5 * (self.A + self.B))
            foot, _, _ = self._closest_on_curve(P)
            to_curve = np.linalg.norm(P - foot, axis=1)
            # on the curve, or beyond the reference's edge (its closest surface point is on the
            # boundary curve) however far out: held on its own line it would stay out
            on = (to_curve <= self.on_boundary) | (to_surface >= to_curve * (1 - 1e-9))
            # the gap in tiles, not edges: (3,4,6,4) and (4,6,12) have short edges, and their
            # complete-tile boundary lies 1.7-3.0 of them (0.4-0.8 tiles) from the base's reference's edge
            self.follows_edge = bool(np.median(to_curve) <= follow_gap)
        else:
            on = np.zeros(len(allb), dtype=bool)
            self.follows_edge = False
        if inner == "free" and self.follows_edge:
            inner = "slide"  # the pattern's boundary runs along the reference's edge: keep it there
        self.verts = allb[on]  # held on the reference boundary curve
        self.inner = allb[~on] if inner == "slide" else allb[:0]  # held on their own boundary line
        self.inside = allb[~on] if len(seg) else allb[:0]  # may not cross the curve outward
        self.v0 = mesh.vertices[self.inner].copy()
        self.out = outward_directions(mesh, self.inner) if len(self.inner) else np.zeros((0, 3))
        self.foot = np.zeros((len(self.verts), 3))
        self.U = np.zeros((len(self.verts), 2, 3))
        self.in_foot = np.zeros((len(self.inside), 3))
        self.in_out = np.zeros((len(self.inside), 3))

    def groups(self, problem):
        vc = problem.vertex_cols(self.verts)
        return [
            ResidualGroup(
                np.concatenate([vc, vc, problem.vertex_cols(self.inner)]), name="boundary"
            ),
            ResidualGroup(problem.vertex_cols(self.inside), inequality=True, name="inside"),
        ]

    def _closest_on_curve(self, P):
        _, cand = self.tree.query(P, k=self.k)
        cand = cand.reshape(len(P), -1)
        A, B = self.A[cand], self.B[cand]  # (n, k, 3)
        d = B - A
        t = np.einsum("nkj,nkj->nk", P[:, None, :] - A, d) / np.maximum(
            np.einsum("nkj,nkj->nk", d, d), 1e-300
        )
        Q = A + np.clip(t, 0, 1)[..., None] * d
        best = np.argmin(np.linalg.norm(Q - P[:, None, :], axis=2), axis=1)
        rows = np.arange(len(P))
        self._t = t[rows, best]  # where on its segment (<= 0, >= 1: at an end)
        return Q[rows, best], d[rows, best], cand[rows, best]

    def update(self, problem, x):
        V = problem.vertices_of(x)
        if len(self.verts):
            self.foot, tan, _ = self._closest_on_curve(V[self.verts])
            tan = tan / np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-300)
            self.U = np.stack(
                perpendicular_frame(tan), axis=1
            )  # two unit vectors orthogonal to the tangent
        if len(self.inside):
            self.in_foot, _, s = self._closest_on_curve(V[self.inside])
            t = self._t
            self.in_out = np.where(
                (t <= 0)[:, None],
                self.end_out[s, 0],
                np.where((t >= 1)[:, None], self.end_out[s, 1], self.seg_out[s]),
            )

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        d = V[self.verts] - self.foot
        di = V[self.inner] - self.v0
        r = np.concatenate(
            [
                np.einsum("ij,ij->i", d, self.U[:, 0]),
                np.einsum("ij,ij->i", d, self.U[:, 1]),
                np.einsum("ij,ij->i", di, self.out),
            ]
        )
        J = np.concatenate([self.U[:, 0], self.U[:, 1], self.out])
        k = np.sqrt(INSIDE_WEIGHT)
        r_in = k * np.einsum(
            "ij,ij->i", self.in_foot - V[self.inside], self.in_out
        )  # >= 0: inside the edge
        return [(r, J), (r_in, -k * self.in_out)]

    def info(self):
        return {
            **super().info(),
            "on_boundary": self.on_boundary,
            "inner": self.inner_mode,
            "on_reference_boundary": int(len(self.verts)),
            "on_own_boundary": int(len(self.inner)),
            "kept_inside": int(len(self.inside)),
            "follows_edge": bool(self.follows_edge),
        }


def _boundary_tile_size(mesh) -> float:
    """The size of the large tiles at the boundary: the square root of the 90th percentile of the
    boundary faces' areas (the dodecagons of a (4,6,12), the hexagons of a (3,4,6,4): the base's
    cells, which set how far inside its reference's edge a pattern's complete tiles end)."""
    at = np.zeros(mesh.n_faces, dtype=bool)
    np.logical_or.at(at, mesh.corner_face, mesh.boundary_vertex_mask[mesh.face_indices])
    a = mesh.face_areas[at]
    return float(np.sqrt(np.percentile(a, 90))) if len(a) else float(mesh.mean_edge_length)


def _min_distances(P: np.ndarray, Q: np.ndarray, chunk: int = 512) -> np.ndarray:
    """(len(P),) distance of each point of P to its nearest point of Q (brute force, in chunks)."""
    out = np.empty(len(P))
    for i in range(0, len(P), chunk):
        d2 = ((P[i : i + chunk, None, :] - Q[None, :, :]) ** 2).sum(axis=2)
        out[i : i + chunk] = np.sqrt(d2.min(axis=1))
    return out

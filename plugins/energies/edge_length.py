"""Edge-length regularizers: ratio of neighbouring edges (paper Eq. 10) and a minimum length (Eq. 11).

Both are inequalities with slack variables (eliminated exactly by the framework).

Which edge pairs Eq. 10 uses: the paper takes them from the strip decomposition.
Without one, applying it to every pair of consecutive edges over-constrains the
problem (planarity stalls). The default here is the pairs a face's own
central symmetry suggests: in even faces each edge with its *opposite* edge
(``e_i``, ``e_{i+n/2}``; these stay equal under the affine deformations of
section 3, so the term only bites when a face degenerates), in odd faces each pair
of *consecutive* edges. ``pairs="consecutive"`` uses consecutive pairs everywhere,
or pass an explicit (P, 2) array of halfedge (corner) indices.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.optimization import EnergyTerm, ResidualGroup

from ._bounds import fraction, length, relative_floor


def edge_pairs(mesh, mode: str = "opposite") -> np.ndarray:
    """(P, 2) halfedge index pairs for Eq. 10 (see the module docstring)."""
    h = np.arange(mesh.n_corners)
    deg = mesh.face_counts[mesh.corner_face]
    pos = mesh.corner_position
    if mode == "consecutive":
        return np.stack([h, mesh.next_corner], axis=1)
    if mode != "opposite":
        raise OptimizationError(f"unknown edge-pair mode {mode!r}; use 'opposite' or 'consecutive'")
    even = (deg % 2 == 0) & (pos < deg // 2)
    opp = mesh.face_offsets[mesh.corner_face] + (pos + deg // 2) % np.maximum(deg, 1)
    odd = deg % 2 == 1
    return np.concatenate(
        [np.stack([h[even], opp[even]], axis=1), np.stack([h[odd], mesh.next_corner[odd]], axis=1)]
    )


def triangle_side_pairs(mesh) -> np.ndarray:
    """(P, 2) consecutive halfedges of a face, one bordering a triangle, the other a larger tile.

    Their ratio is the proportion of a triangle to its neighbour tile: in a (3,4,6,4) square its
    triangle side against its hexagon side, in a (3^4,6) triangle its hexagon side against a
    triangle side. Pairs with a boundary edge give none, and so do patterns without triangles.
    """
    h, nxt, tw = np.arange(mesh.n_corners), mesh.next_corner, mesh.twin
    across = np.where(
        tw >= 0, mesh.face_counts[mesh.corner_face[np.maximum(tw, 0)]], -1
    )  # -1: boundary
    a, b = across, across[nxt]
    ok = (a != b) & (np.minimum(a, b) == 3)
    return np.stack([h[ok], nxt[ok]], axis=1)


class _LengthPairs(EnergyTerm):
    """Shared by Eq. 10 and the proportion term: ``ca |e_a|^2 - cb |e_b|^2 >= 0`` over halfedge
    pairs, both ways; ``ca``, ``cb`` are numbers or one per pair."""

    def __init__(self, problem, ratio: float):
        self.problem = problem
        self.ratio = fraction(ratio, f"{self.name}: ratio")

    @staticmethod
    def _input_lengths2(mesh, P) -> tuple[np.ndarray, np.ndarray]:
        """Squared input lengths of both halfedges of each pair (normalized frame)."""
        V0 = mesh.vertices  # the input pattern, in the normalized frame
        E = (
            V0[mesh.halfedge_target[P]] - V0[mesh.halfedge_origin[P]]
        )  # (pairs, 2, 3) input edge vectors
        la, lb = np.einsum("pkj,pkj->kp", E, E)
        return la, lb

    def _set_pairs(self, mesh, P) -> None:
        P = np.concatenate([P, P[:, ::-1]])  # both inequalities of each pair
        o, t = mesh.halfedge_origin, mesh.halfedge_target
        self.a0, self.a1 = o[P[:, 0]], t[P[:, 0]]
        self.b0, self.b1 = o[P[:, 1]], t[P[:, 1]]

    def groups(self, problem):
        vc = problem.vertex_cols
        cols = np.concatenate([vc(self.a0), vc(self.a1), vc(self.b0), vc(self.b1)], axis=1)
        return [ResidualGroup(cols, inequality=True, name="pairs")]

    def _pairs_at(self, x):
        """Both edges' vectors of every pair and the residuals."""
        V = self.problem.vertices_of(x)
        ea = V[self.a1] - V[self.a0]
        eb = V[self.b1] - V[self.b0]
        return (
            ea,
            eb,
            self.ca * np.einsum("ij,ij->i", ea, ea) - self.cb * np.einsum("ij,ij->i", eb, eb),
        )

    def values(self, x):
        return [self._pairs_at(x)[2]]

    def residuals(self, x):
        ea, eb, r = self._pairs_at(x)
        ca, cb = (
            np.reshape(self.ca, (-1, 1)),
            np.reshape(self.cb, (-1, 1)),
        )  # numbers or one per pair
        J = np.concatenate([-2 * ca * ea, 2 * ca * ea, 2 * cb * eb, -2 * cb * eb], axis=1)
        return [(r, J)]


class EdgeRatio(_LengthPairs):
    """Eq. 10: ``|e_i|^2 - r^2 |e_j|^2 >= 0`` and ``|e_j|^2 - r^2 |e_i|^2 >= 0`` for chosen pairs.

    The paper's bound assumes the paired edges start about equal, as in a semi-regular tiling.
    A pair whose input ratio ``rho`` (shorter / longer) is already below ``r`` -- consecutive
    sides of a kis pattern's isosceles triangles (3.12.12*, 4.8.8*), of the kisrhombille's
    30-60-90 triangles, of Cairo and floret pentagons, or of an irregular base -- is bounded by
    ``keep * rho`` instead: the term still stops such a pair from degenerating, and no longer
    pulls the pattern away from its own proportions. Measured with the default terms, on a
    bumpy closed blob and a wavy open sheet in millimetres (field-aligned bases, 300 faces):
    the already planar 3.12.12* / 4.6.12* / 4.8.8* patterns came back 0.19-0.59 / 0.24-0.59 /
    0.01-0.18 mean edges off the surface, faces grown or shrunk up to 1.7x (10-90 %), and stay
    put now; kites (3.4.6.4*) on the blob: closeness max 0.128 -> 0.016, faces 0.30-1.89x ->
    0.75-1.30x. ``keep``: the Cairo pattern of tests/test_optimize.py ended 0.108 / 0.058 /
    0.014 / 0.018 mean edges off its surface at keep 0.8 / 0.9 / 0.95 / 1 (0.055 with the
    absolute bound), and at keep 1 the pair starts on its bound, which moved the trivially
    planar patterns (closeness max up to 0.073).

    Parameters
    ----------
    ratio : float
        ``r`` (the paper: 0.8): the shorter edge of a pair stays >= r times the longer.
    keep : float
        For pairs whose input ratio ``rho`` is below ``r``: the bound is ``keep * rho``
        (default 0.95).
    pairs : {'opposite', 'consecutive'} or (P, 2) array of halfedge indices
    """

    name = "edge-ratio"
    default_weight = 0.01
    units = "length^2"
    role = "degeneracy"

    def __init__(self, problem, *, ratio: float = 0.8, keep: float = 0.95, pairs="opposite"):
        super().__init__(problem, ratio)
        self.keep = fraction(keep, "edge-ratio: keep")
        m = problem.mesh
        self.pair_mode = pairs if isinstance(pairs, str) else "explicit"
        P = (
            edge_pairs(m, pairs)
            if isinstance(pairs, str)
            else np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        )
        self._set_pairs(m, P)
        self.n_pairs = len(P)
        la, lb = self._input_lengths2(m, P)
        rho = np.sqrt(np.minimum(la, lb) / np.maximum(np.maximum(la, lb), 1e-300))
        bound, self.n_relative = relative_floor(rho, self.ratio, self.keep)
        self.ca, self.cb = 1.0, np.concatenate([bound, bound]) ** 2

    def info(self):
        return {
            **super().info(),
            "ratio": self.ratio,
            "keep": self.keep,
            "pairs": self.pair_mode,
            "n_pairs": int(self.n_pairs),
            "n_relative": self.n_relative,
        }


class EdgeProportion(_LengthPairs):
    """Triangles keep their proportion to their neighbours: consecutive edges of a face, one
    bordering a triangle and one a larger tile (:func:`triangle_side_pairs`), keep
    ``|e_i| / |e_j|`` within ``[r rho_ij, rho_ij / r]``, ``rho_ij`` the ratio in the input
    pattern (not in the paper).

    ``a_ij |e_i|^2 - b_ij |e_j|^2 >= 0`` both ways, with ``a_ij = |e_j^0|^2`` and
    ``b_ij = r^2 |e_i^0|^2`` (input lengths in the normalized frame): an inequality that is
    slack while the tiles keep roughly their proportions. A triangle is planar whatever its
    shape, so planarity alone moves area into the triangles: a (3,4,6,4) pattern with face
    symmetries gets planar with shrunken hexagons and squares and grown triangles, which Eq. 10
    over opposite edges and the symmetries leave free. Measured, median area against the input,
    hexagons / triangles: Fig. 17 cyclide sample (1,800 faces) 0.31x / 2.6x without this term,
    0.78x / 1.47x with it (planar, closeness max 0.007); a wave-shaped height field 0.21x / 3.05x
    against 0.92x / 0.82x. Applied to every pair of tiles of different degrees it made the
    (4,8,8) cyclide sample's squares thinner (min edge 0.41 -> 0.27 at full size, 0.40 -> 0.05
    coarse), so it is limited to triangle sides.

    Parameters
    ----------
    ratio : float
        ``r`` in (0, 1] (default 0.6): how far the ratio of two consecutive edges may move
        from its input value.
    """

    name = "edge-proportion"
    default_weight = 0.01
    units = "length^2"
    role = "degeneracy"

    def __init__(self, problem, *, ratio: float = 0.6):
        super().__init__(problem, ratio)
        m = problem.mesh
        P = triangle_side_pairs(m)
        la, lb = self._input_lengths2(m, P)
        keep = (la > 1e-12) & (lb > 1e-12)  # a collapsed input edge has no proportion to keep
        P, la, lb = P[keep], la[keep], lb[keep]
        self._set_pairs(m, P)
        self.n_pairs = len(P)
        # (a, b) rows get |b0|^2 |a|^2 - r^2 |a0|^2 |b|^2, the swapped rows the same with a, b exchanged
        self.ca = np.concatenate([lb, la])
        self.cb = self.ratio**2 * np.concatenate([la, lb])

    def info(self):
        return {**super().info(), "ratio": self.ratio, "n_pairs": self.n_pairs}


class MinEdge(EnergyTerm):
    """Eq. 11: ``|e|^2 - l_min^2 >= 0`` for every edge.

    An edge already shorter than ``l_min`` in the input (short sides of a kis pattern's boundary
    triangles, a base's small cells) is bounded by ``keep`` times its input length instead: the
    term keeps edges from collapsing and no longer stretches a pattern's own short edges.
    Measured on a 3.12.12* pattern over a wavy open sheet (58 of 1,321 edges below 0.5 mean
    edges): faces grew up to 1.40x (90th percentile) with the absolute bound, 1.25x with this,
    1.00x once Eq. 9's corner margin is relative too.

    Parameters
    ----------
    l_min : float
        Minimum edge length in the normalized frame, i.e. as a fraction of the
        input pattern's mean edge length (default 0.5).
    keep : float
        For edges shorter than ``l_min`` in the input: the fraction of their input length they
        keep (default 0.95, as Eq. 10's).
    """

    name = "min-edge"
    default_weight = 0.01
    units = "length^2"
    role = "degeneracy"

    def __init__(self, problem, *, l_min: float = 0.5, keep: float = 0.95):
        self.problem = problem
        self.l_min = length(l_min, "min-edge: l_min")
        self.keep = fraction(keep, "min-edge: keep")
        self.e = problem.mesh.edges.copy()
        V0 = problem.mesh.vertices  # the input pattern, in the normalized frame
        l0 = np.linalg.norm(V0[self.e[:, 1]] - V0[self.e[:, 0]], axis=1)
        bound, self.n_relative = relative_floor(l0, self.l_min, self.keep)
        self.bound2 = bound**2

    def groups(self, problem):
        vc = problem.vertex_cols
        return [
            ResidualGroup(
                np.concatenate([vc(self.e[:, 0]), vc(self.e[:, 1])], axis=1),
                inequality=True,
                name="edges",
            )
        ]

    def _edges_at(self, x):
        """Edge vectors and the residuals."""
        V = self.problem.vertices_of(x)
        d = V[self.e[:, 1]] - V[self.e[:, 0]]
        return d, np.einsum("ij,ij->i", d, d) - self.bound2

    def values(self, x):
        return [self._edges_at(x)[1]]

    def residuals(self, x):
        d, r = self._edges_at(x)
        return [(r, np.concatenate([-2 * d, 2 * d], axis=1))]

    def info(self):
        return {
            **super().info(),
            "l_min": self.l_min,
            "keep": self.keep,
            "n_relative": self.n_relative,
        }

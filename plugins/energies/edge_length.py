"""Edge-length regularizers: ratio of neighbouring edges (paper Eq. 10) and a minimum length (Eq. 11).

Both are inequalities with slack variables (eliminated exactly by the framework).

Which edge pairs Eq. 10 uses: the paper takes them from the strip decomposition.
Without one, applying it to every pair of consecutive edges over-constrains the
problem (planarity stalls; measured). The default here is the pairs a face's own
central symmetry suggests: in even faces each edge with its *opposite* edge
(``e_i``, ``e_{i+n/2}``; these stay equal under the affine deformations of
section 3, so the term only bites when a face degenerates), in odd faces each pair
of *consecutive* edges. ``pairs="consecutive"`` uses consecutive pairs everywhere,
or pass an explicit (P, 2) array of halfedge (corner) indices.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError
from polypat.optimize import EnergyTerm, ResidualGroup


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
    return np.concatenate([np.stack([h[even], opp[even]], axis=1),
                           np.stack([h[odd], mesh.next_corner[odd]], axis=1)])


class EdgeRatio(EnergyTerm):
    """Eq. 10: ``|e_i|^2 - r^2 |e_j|^2 >= 0`` and ``|e_j|^2 - r^2 |e_i|^2 >= 0`` for chosen pairs.

    Parameters
    ----------
    ratio : float
        ``r`` (the paper: 0.8): the shorter edge of a pair stays >= r times the longer.
    pairs : {'opposite', 'consecutive'} or (P, 2) array of halfedge indices
    """

    name = "edge-ratio"
    default_weight = 0.01
    units = "length^2"
    role = "degeneracy"

    def __init__(self, problem, *, ratio: float = 0.8, pairs="opposite"):
        self.problem = problem
        self.ratio = float(ratio)
        if not 0 < self.ratio <= 1:
            raise OptimizationError(f"edge-ratio: ratio must be in (0, 1], got {ratio}")
        m = problem.mesh
        self.pair_mode = pairs if isinstance(pairs, str) else "explicit"
        P = edge_pairs(m, pairs) if isinstance(pairs, str) else np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        P = np.concatenate([P, P[:, ::-1]])  # both inequalities of each pair
        o, t = m.halfedge_origin, m.halfedge_target
        self.a0, self.a1 = o[P[:, 0]], t[P[:, 0]]
        self.b0, self.b1 = o[P[:, 1]], t[P[:, 1]]
        self.n_pairs = len(P) // 2

    def groups(self, problem):
        vc = problem.vertex_cols
        cols = np.concatenate([vc(self.a0), vc(self.a1), vc(self.b0), vc(self.b1)], axis=1)
        return [ResidualGroup(cols, inequality=True, name="pairs")]

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        ea = V[self.a1] - V[self.a0]
        eb = V[self.b1] - V[self.b0]
        r2 = self.ratio ** 2
        r = np.einsum("ij,ij->i", ea, ea) - r2 * np.einsum("ij,ij->i", eb, eb)
        J = np.concatenate([-2 * ea, 2 * ea, 2 * r2 * eb, -2 * r2 * eb], axis=1)
        return [(r, J)]

    def info(self):
        return {**super().info(), "ratio": self.ratio, "pairs": self.pair_mode, "n_pairs": int(self.n_pairs)}


class MinEdge(EnergyTerm):
    """Eq. 11: ``|e|^2 - l_min^2 >= 0`` for every edge.

    Parameters
    ----------
    l_min : float
        Minimum edge length in the normalized frame, i.e. as a fraction of the
        input pattern's mean edge length (default 0.5).
    """

    name = "min-edge"
    default_weight = 0.01
    units = "length^2"
    role = "degeneracy"

    def __init__(self, problem, *, l_min: float = 0.5):
        self.problem = problem
        self.l_min = float(l_min)
        if self.l_min < 0:
            raise OptimizationError("min-edge: l_min must be >= 0")
        self.e = problem.mesh.edges.copy()

    def groups(self, problem):
        vc = problem.vertex_cols
        return [ResidualGroup(np.concatenate([vc(self.e[:, 0]), vc(self.e[:, 1])], axis=1),
                              inequality=True, name="edges")]

    def residuals(self, x):
        V = self.problem.vertices_of(x)
        d = V[self.e[:, 1]] - V[self.e[:, 0]]
        r = np.einsum("ij,ij->i", d, d) - self.l_min ** 2
        return [(r, np.concatenate([-2 * d, 2 * d], axis=1))]

    def info(self):
        return {**super().info(), "l_min": self.l_min}

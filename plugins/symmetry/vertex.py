"""Vertex symmetry: half-turn about the axis through a vertex (paper Fig. 16, first).

At an interior vertex of even valence d, the faces at rotational positions j
and j + d/2 correspond (if their degrees agree); walking both from the vertex
pairs their corners, which covers the one-ring neighbours and the ring of faces.
"""

from __future__ import annotations

import numpy as np

from polypat.symmetry import OPEN_ANCHOR, propagate, vertex_rings

from ._walk import unique_pairs, walk_pairs


class VertexSymmetry:
    """Pairs of the half-turn about each even-valence interior vertex.

    :func:`polypat.symmetry.configure` makes it Euclidean by default (``default_euclidean``: unit
    axis, direction rows ``(v_i - v_j) . a_k``) and anchors open patterns
    (``default_anchor = OPEN_ANCHOR``). The affine axis is held only by ``a_k . n_k* = 1``: its
    tangential part is free, so a tilted axis takes up tangential midpoint offsets in proportion to
    their height. Measured on (3,6,3,6) from triangle-mesh hex bases (1.1-1.2k vertices, defaults;
    vertex defect, mean edges): on a roof affine 0.036 (input 0.021, no symmetry 0.254), Euclidean
    0.015 at 74 % of the area, Euclidean + anchor 0.020 at 101 %, closeness 0.035; hyperbolic
    paraboloid 0.002 / 0.001 (82 %) / 0.001 (102 %); monkey saddle 0.066 / 0.048 / 0.047.
    """

    element = "vertex"
    energy = "symmetry-axial"
    default_euclidean = True
    default_anchor = OPEN_ANCHOR

    def centers(self, mesh, *, strips=None, element=None, tile_type=None):
        v = propagate(mesh, "vertex", element=element, tile_type=tile_type, strips=strips)
        ok = (mesh.vertex_face_count[v] % 2 == 0) & ~mesh.boundary_vertex_mask[v]
        return v[ok]

    def pairs(self, mesh, centers, *, ring: bool = True):
        centers = np.asarray(centers, dtype=np.int64)
        pos = {int(v): i for i, v in enumerate(centers)}
        P, C = [], []
        for d, (vs, corners) in vertex_rings(mesh, centers).items():
            if d % 2:
                continue
            loc = np.array([pos[int(v)] for v in vs], dtype=np.int64)
            h = d // 2
            ca = corners[:, :h].ravel()
            cb = corners[:, h:].ravel()
            cc = np.repeat(loc, h)
            # k = 1: the neighbour along the outgoing edge; k = 2.. the rest of the face (ring)
            steps = (lambda m: range(1, m)) if ring else (lambda m: [1])
            rp, rc = walk_pairs(mesh, ca, cb, cc, steps)
            P.append(rp)
            C.append(rc)
        return unique_pairs(P, C)


class TangentialVertexSymmetry(VertexSymmetry):
    """Vertex symmetry in a tangential projection (Eqs. 7-8)."""

    energy = "symmetry-tangential"
    default_euclidean = False
    default_anchor = None

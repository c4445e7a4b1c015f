"""Edge symmetry: affine reflection in the plane through an edge (paper Fig. 16, fourth; Eq. 6).

The plane contains the edge and bisects its two faces; the faces swap with
their orientation reversed: the vertex after the edge in one face pairs with
the vertex before it in the other. The edge's end points lie on the plane and
are not paired.
"""

from __future__ import annotations

import numpy as np

from ._walk import unique_pairs, walk_pairs
from .edge_midpoint import EdgeMidpointSymmetry


class EdgeReflection(EdgeMidpointSymmetry):
    """Pairs of the reflection in the bisecting plane through each interior edge."""

    energy = "symmetry-reflective"

    def pairs(self, mesh, centers, *, ring: bool = True):
        centers = np.asarray(centers, dtype=np.int64)
        eh = mesh.edge_halfedges[centers]
        loc = np.arange(len(centers))
        # halfedge h0: a -> b in f; h1: b -> a in g. f's corner h0 + k (k >= 2) <-> g's corner h1 + (1 - k)
        ca = eh[:, 0]
        cb = eh[:, 1]
        # reflect: advance(cb, -(k - 1)) == advance(cb, 1 - k); shift cb by one corner so walk_pairs' -k works
        from ._walk import advance

        cb1 = np.where(cb >= 0, advance(mesh, np.maximum(cb, 0), 1), -1)
        rp, rc = walk_pairs(mesh, ca, cb1, loc, lambda m: range(2, m), reverse_b=True)
        return unique_pairs(rp, rc)

"""Edge-midpoint symmetry: half-turn about the axis through an edge midpoint (paper Fig. 16, second).

The two faces of an interior edge swap: walking both from the edge's two
halfedges pairs their corners (the edge's own end points swap too). Edges whose
two faces differ in degree get no pairs.
"""

from __future__ import annotations

import numpy as np

from polypat.symmetry import propagate

from ._walk import unique_pairs, walk_pairs


class EdgeMidpointSymmetry:
    """Pairs of the half-turn about each interior edge's midpoint axis."""

    element = "edge"
    energy = "symmetry-axial"

    def centers(self, mesh, *, strips=None, element=None, tile_type=None):
        e = propagate(mesh, "edge", element=element, tile_type=tile_type, strips=strips)
        eh = mesh.edge_halfedges[e]
        ok = (eh[:, 1] >= 0) & (mesh.edge_face_count[e] == 2)
        ok &= (
            mesh.face_counts[mesh.corner_face[np.maximum(eh[:, 0], 0)]]
            == mesh.face_counts[mesh.corner_face[np.maximum(eh[:, 1], 0)]]
        )
        return e[ok]

    def pairs(self, mesh, centers, *, ring: bool = True):
        centers = np.asarray(centers, dtype=np.int64)
        eh = mesh.edge_halfedges[centers]
        loc = np.arange(len(centers))
        rp, rc = walk_pairs(mesh, eh[:, 0], eh[:, 1], loc, lambda m: [0, *range(2, m)])
        return unique_pairs(rp, rc)


class TangentialEdgeMidpointSymmetry(EdgeMidpointSymmetry):
    """Edge-midpoint symmetry in a tangential projection (Eqs. 7-8)."""

    energy = "symmetry-tangential"

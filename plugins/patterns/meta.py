"""meta (Conway ``m`` = kj = db): two triangles per base corner, one per flag.

Hex or tri base -> kisrhombille 4.6.12*: the triangles (v, edge midpoint, face
centroid) of every flag, tagged with the flag ``2 c + side`` (``flag-triangle``).
Every tile is complete: V = V0 + E0 + F0, E = 2 E0 + 2 H, F = 2 H
(closed mesh: E = 6 E0, F = 4 E0).
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, element_vertices


class Meta(Operator):
    name = "meta"
    letter = "m"
    description = "two triangles per corner (vertex, edge midpoint, face centroid)"
    produces = {"hex": "4.6.12*", "tri": "4.6.12*"}

    def build(self, topo, b, **_):
        Vv, M, Fc = element_vertices(topo, b, "vertex", "edge", "face")
        v, f = Vv[topo.orig], Fc[topo.cf]
        side0 = np.stack([v, M[topo.ce], f], axis=1)
        side1 = np.stack([v, f, M[topo.ce[topo.prv]]], axis=1)
        b.faces("flag", np.arange(2 * topo.H), np.stack([side0, side1], axis=1).reshape(-1, 3))
        return {}

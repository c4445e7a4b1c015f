"""ortho (Conway ``o`` = de = jj): a kite per base corner.

Hex or tri base -> deltoidal trihexagonal 3.4.6.4*: the kite (v, midpoint of the
outgoing edge, face centroid, midpoint of the incoming edge) of every corner
(``corner-quad``). Every tile is complete: V = V0 + E0 + F0, E = 2 E0 + H, F = H
(closed mesh: E = 4 E0, F = 2 E0).
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, element_vertices


class Ortho(Operator):
    name = "ortho"
    letter = "o"
    aliases = ("deltoidal",)
    description = "a kite per corner (vertex, edge midpoints, face centroid)"
    produces = {"hex": "3.4.6.4*", "tri": "3.4.6.4*"}

    def build(self, topo, b, **_):
        Vv, M, Fc = element_vertices(topo, b, "vertex", "edge", "face")
        b.faces(
            "corner",
            np.arange(topo.H),
            np.stack([Vv[topo.orig], M[topo.ce], Fc[topo.cf], M[topo.ce[topo.prv]]], axis=1),
        )
        return {}

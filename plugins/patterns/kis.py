"""kis (Conway ``k``): a triangle per base corner (halfedge) to the face centroid.

Tri base -> triakis triangular 3.12.12*, quad base -> tetrakis square 4.8.8*. The
triangle (v, w, c_f) of halfedge v -> w is tagged with that corner (``corner-triangle``).
Every tile is complete, open or closed base: V = V0 + F0, E = E0 + H, F = H
(closed mesh: E = 3 E0, F = 2 E0).
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, element_vertices


class Kis(Operator):
    name = "kis"
    letter = "k"
    description = "a triangle per corner to the face centroid"
    produces = {"tri": "3.12.12*", "quad": "4.8.8*"}

    def build(self, topo, b, **_):
        Vv, Fc = element_vertices(topo, b, "vertex", "face")
        b.faces(
            "corner",
            np.arange(topo.H),
            np.stack([Vv[topo.orig], Vv[topo.tgt], Fc[topo.cf]], axis=1),
        )
        return {}

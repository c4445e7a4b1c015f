"""expand (Conway ``e`` = aa, cantellation): a vertex per base corner.

Hex or tri base -> rhombitrihexagonal 3.4.6.4: the shrunk base face, a quad per
base edge and a ``vertex-...`` tile per base vertex. Corner point
``(1 - l) v + l c_f`` with ``l = 1 / (1 + cot(pi/n))`` by default (option ``ratio``),
which makes faces, squares and vertex tiles regular on a regular base.

Counts (H = sum of face degrees, Ei / Eb interior / boundary edges, Vi / Vb
interior / boundary vertices, Vb1 boundary vertices in a single face; closed mesh:
V = 2 E0, E = 4 E0, F = V0 + E0 + F0):

- ``boundary='complete'``: V = H, E = H + 2 Ei, F = F0 + Ei + Vi.
- ``boundary='close'``: a boundary edge gets the quad (its two base vertices, the two
  corner points), a boundary vertex in two or more faces the tile (its corner points,
  ``v``): V = H + Vb, E = H + 2 Ei + Eb + 2 Vb - Vb1, F = F0 + E0 + V0 - Vb1.
"""

from __future__ import annotations

import numpy as np

from .builder import (
    Operator,
    boundary_edge_tiles,
    face_cycles,
    interior_edge_quads,
    per_face,
    vertex_tiles,
)
from .ratios import expand_ratio


class Expand(Operator):
    name = "expand"
    letter = "e"
    aliases = ("cantellate",)
    description = "a vertex per corner: face tiles + edge quads + vertex tiles"
    produces = {"hex": "3.4.6.4", "tri": "3.4.6.4"}
    option_names = ("ratio",)

    def build(self, topo, b, *, boundary, ratio=None, **_):
        l_face, used = per_face(topo, ratio, expand_ratio, "ratio", 1, within=(0.0, 1.0))
        lc = l_face[topo.cf]
        P = (1 - lc) * topo.V[topo.orig] + lc * topo.centroids[topo.cf]
        S = b.vertices("corner", np.arange(topo.H), P)
        b.faces("face", np.arange(topo.nF), face_cycles(topo, S))
        Sw = S[topo.nxt]
        interior_edge_quads(topo, b, Sw, S)
        vertex_tiles(topo, b, [S], boundary, min_faces=2)
        boundary_edge_tiles(topo, b, boundary, Sw, S)
        return {"ratio": used}

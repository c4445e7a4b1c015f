"""bevel (Conway ``b`` = ta, omnitruncation): a vertex per base flag.

Hex or tri base -> truncated trihexagonal 4.6.12: a ``2n``-gon per base face, a
square per base edge and a ``2k``-gon per base vertex. Flag point
``w_c c_f + w_v v + w_n w`` (``w`` the neighbour of ``v`` along the flag's edge),
default weights from :func:`polypat_plugins.patterns.ratios.bevel_weights`
(option ``weights``), exact on a regular base.

Counts (H = sum of face degrees, Ei / Eb interior / boundary edges, Vi / Vb
interior / boundary vertices; closed mesh: V = 4 E0, E = 6 E0, F = V0 + E0 + F0):

- ``boundary='complete'``: V = 2 H, E = 2 H + 2 Ei, F = F0 + Ei + Vi.
- ``boundary='close'``: a boundary edge gets (v, w, two flag points), a boundary vertex
  (its flag points, ``v``): V = 2 H + Vb, E = 2 H + 2 Ei + Eb + 2 Vb, F = F0 + E0 + V0.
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
from .ratios import bevel_weights


class Bevel(Operator):
    name = "bevel"
    letter = "b"
    aliases = ("omnitruncate",)
    description = "a vertex per flag: 2n-gon face tiles + edge squares + 2k-gon vertex tiles"
    produces = {"hex": "4.6.12", "tri": "4.6.12"}
    option_names = ("weights",)

    def build(self, topo, b, *, boundary, weights=None, **_):
        w_face, used = per_face(topo, weights, bevel_weights, "weights", 3)
        w = w_face[topo.cf]
        base = w[:, :1] * topo.centroids[topo.cf] + w[:, 1:2] * topo.V[topo.orig]
        P0 = base + w[:, 2:] * topo.V[topo.tgt]
        P1 = base + w[:, 2:] * topo.V[topo.orig[topo.prv]]
        G = b.vertices("flag", np.arange(2 * topo.H), np.stack([P0, P1], axis=1).reshape(-1, 3))
        G0, G1 = G[0::2], G[1::2]
        nxt = topo.nxt
        b.faces("face", np.arange(topo.nF), face_cycles(topo, G1, G0))
        interior_edge_quads(topo, b, G1[nxt], G0)
        vertex_tiles(topo, b, [G0, G1], boundary)
        boundary_edge_tiles(topo, b, boundary, G1[nxt], G0)
        return {"weights": used}

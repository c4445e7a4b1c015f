"""truncate (Conway ``t``): two vertices per base edge, near its ends.

Hex base -> 3.12.12, quad base -> 4.8.8: a ``2n``-gon per base face and a
``vertex-...`` tile per base vertex. Cut points at ``x`` of the edge from each end,
``x = 1 / (2 + 2 cos(pi/n))`` by default (option ``ratio``; per edge the mean over its
faces), which makes the ``2n``-gons regular. Vertices are tagged as flags (see
:mod:`polypat_plugins.patterns.topology`, edge ends).

Counts (H = sum of face degrees, Vi / Vb interior / boundary vertices; closed
mesh: V = 2 E0, E = 3 E0, F = F0 + V0):

- ``boundary='complete'``: V = 2 E0, E = E0 + H, F = F0 + Vi.
- ``boundary='close'``: a boundary vertex ``v`` gets its cut points, plus ``v`` where the
  boundary turns convexly at it (Vc of the boundary vertices, see ambo; elsewhere a chord):
  V = 2 E0 + Vc, E = E0 + H + Vb + Vc, F = F0 + V0.
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, face_cycles, per_face, vertex_tiles
from .ratios import truncate_ratio


class Truncate(Operator):
    name = "truncate"
    letter = "t"
    description = "cut every vertex off: 2n-gon face tiles + vertex tiles"
    produces = {"hex": "3.12.12", "quad": "4.8.8"}
    option_names = ("ratio",)

    def build(self, topo, b, *, boundary, ratio=None, **_):
        x_face, used = per_face(topo, ratio, truncate_ratio, "ratio", 1, within=(0.0, 0.5))
        x = topo.edge_mean(x_face[:, 0])
        ends = topo.edges.ravel()  # end 2e + j is at vertex edges[e, j]
        other = topo.edges[:, ::-1].ravel()
        xe = np.repeat(x, 2)
        P = topo.V[ends] + xe[:, None] * (topo.V[other] - topo.V[ends])
        T = b.vertices("flag", topo.end_flag, P)
        To, Tt = T[topo.end_o], T[topo.end_t]
        b.faces("face", np.arange(topo.nF), face_cycles(topo, To, Tt))
        vertex_tiles(
            topo,
            b,
            [To],
            boundary,
            chord=True,
            closing=lambda first, incoming: ([Tt[incoming]], []),
        )
        return {"ratio": used}

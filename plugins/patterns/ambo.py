"""ambo (Conway ``a``, rectification): a vertex per base edge (its midpoint).

Hex or tri base -> trihexagonal 3.6.3.6: the base face shrunk to its edge
midpoints (``face-...`` tile) plus a ``vertex-...`` tile per base vertex. Midpoints
make it exact on a regular base.

Counts (H = sum of face degrees, Vi / Vb interior / boundary vertices; closed
mesh: V = E0, E = 2 E0, F = F0 + V0):

- ``boundary='complete'``: V = E0, E = H, F = F0 + Vi. Face tiles touch only at the
  midpoint of an interior edge whose two ends lie on the boundary; where that would
  cut a tile off (the ears of a tri patch) this raises, use ``'close'``.
- ``boundary='close'``: a boundary vertex ``v`` gets the midpoints of its edges, plus ``v``
  itself where the boundary turns convexly at it (Vc of the boundary vertices: corner angles
  summing to less than pi; elsewhere a chord closes the tile, which on a hex patch is then
  the complete regular triangle): V = E0 + Vc, E = H + Vb + Vc, F = F0 + V0.
"""

from __future__ import annotations

from .builder import Operator, element_vertices, face_cycles, vertex_tiles


class Ambo(Operator):
    name = "ambo"
    letter = "a"
    aliases = ("rectify",)
    description = "a vertex per edge midpoint: face tiles + vertex tiles"
    produces = {"hex": "3.6.3.6", "tri": "3.6.3.6"}

    def build(self, topo, b, *, boundary, **_):
        (M,) = element_vertices(topo, b, "edge")
        Mh = M[topo.ce]
        b.faces("face", range(topo.nF), face_cycles(topo, Mh))
        vertex_tiles(
            topo,
            b,
            [Mh],
            boundary,
            chord=True,
            closing=lambda first, incoming: ([Mh[incoming]], []),
        )
        return {}

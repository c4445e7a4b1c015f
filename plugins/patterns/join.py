"""join (Conway ``j`` = da): a rhombus per base edge.

Hex or tri base -> rhombille 3.6.3.6*: the quad (v, c_g, w, c_f) through the edge's
two vertices and the centroids of its two faces (exact on a regular base).

Counts (H = sum of face degrees, Ei / Eb interior / boundary edges, Vb1 boundary
vertices in a single face; closed mesh: V = V0 + F0, E = 2 E0, F = E0):

- ``boundary='complete'``: a rhombus per interior edge; V = V0 + F0 - Vb1,
  E = H - Vb1, F = Ei (base with at least two faces).
- ``boundary='close'``: a boundary edge gets the triangle (v, w, c_f);
  V = V0 + F0, E = H + Eb, F = E0.
"""

from __future__ import annotations

from .builder import Operator, boundary_edge_tiles, element_vertices, interior_edge_quads


class Join(Operator):
    name = "join"
    letter = "j"
    description = "a rhombus per edge through its vertices and face centroids"
    produces = {"hex": "3.6.3.6*", "tri": "3.6.3.6*"}

    def build(self, topo, b, *, boundary, **_):
        Vv, Fc = element_vertices(topo, b, "vertex", "face")
        # the rhombus (v, c_g, w, c_f) of edge (c: v -> w in f, t in g) as an edge quad
        interior_edge_quads(topo, b, Fc[topo.cf], Vv[topo.orig])
        boundary_edge_tiles(topo, b, boundary, Fc[topo.cf])
        return {}

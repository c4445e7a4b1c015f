"""dual (Conway ``d``): a vertex per base face, a tile per base vertex.

Hex base -> triangles (3.3.3.3.3.3), tri base -> hexagons (6.6.6); on quads it
gives squares again (ask for it by name). Vertices sit at the face centroids.

Counts (V0, E0, F0 base counts; Vi / Vb interior / boundary vertices, Eb boundary
edges; closed mesh: V = F0, E = E0, F = V0):

- ``boundary='complete'``: a tile per interior vertex: F = Vi, V = faces with an
  interior vertex, E = interior edges with an interior end.
- ``boundary='close'``: boundary vertex ``v`` gets (centroids of its fan, midpoint of
  the incoming boundary edge, ``v``, midpoint of the outgoing one), without ``v`` where the
  boundary does not turn convexly at it (Vc of the boundary vertices do, see ambo):
  V = F0 + Eb + Vc, E = E0 + Vb + Vc, F = V0.
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, element_vertices, vertex_tiles


class Dual(Operator):
    name = "dual"
    letter = "d"
    description = "a vertex per face, a face per vertex (hex <-> tri)"
    produces = {"hex": "3.3.3.3.3.3", "tri": "6.6.6"}

    def build(self, topo, b, *, boundary, **_):
        (F,) = element_vertices(topo, b, "face")
        M = np.full(topo.nE, -1, dtype=np.int64)
        if boundary == "close":
            be = np.flatnonzero(~topo.e_interior)
            M[be] = b.vertices("edge", be, topo.midpoints[be])

        def closing(first, incoming):
            return [M[topo.ce[incoming]]], [M[topo.ce[first]]]

        vertex_tiles(topo, b, [F[topo.cf]], boundary, closing=closing, chord=True)
        return {}

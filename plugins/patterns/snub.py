"""snub (Conway ``s``, chiral): a vertex per base corner, edge quads split into triangles.

Hex or tri base -> snub hexagonal 3.3.3.3.6; quad base -> snub square 3.3.4.3.4. Tiles:
the rotated base face, a ``vertex-...`` tile per base vertex and two triangles per
base edge (``edge-triangle``, tagged with the halfedge whose origin they are near).
Corner point ``a_c c_f + a_v v + a_n w`` with ``w`` the next vertex of the face for
``hand='right'`` (face tiles turn counter-clockwise seen from the front), the previous
vertex for ``hand='left'``; exact default weights for n = 3, 4, 6
(:data:`polypat_plugins.patterns.ratios.SNUB_WEIGHTS`, option ``weights``).

Counts (H = sum of face degrees, Ei / Eb interior / boundary edges, Vi / Vb
interior / boundary vertices, Vb1 boundary vertices in a single face; closed mesh:
V = 2 E0, E = 5 E0, F = V0 + F0 + 2 E0):

- ``boundary='complete'``: V = H, E = H + 3 Ei, F = F0 + 2 Ei + Vi.
- ``boundary='close'``: boundary edges get the quad (v, w, two corner points), boundary
  vertices in >= 2 faces (fan, v): V = H + Vb, E = H + 3 Ei + Eb + 2 Vb - Vb1,
  F = F0 + 2 Ei + Eb + Vi + Vb - Vb1.
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, boundary_edge_tiles, face_cycles, per_face, vertex_tiles
from .ratios import dominant_degree, snub_weights


class Snub(Operator):
    name = "snub"
    letter = "s"
    description = (
        "a vertex per corner, rotated face tiles + vertex tiles + two triangles per edge (chiral)"
    )
    produces = {"hex": "3.3.3.3.6", "tri": "3.3.3.3.6", "quad": "3.3.4.3.4"}
    chiral = True
    option_names = ("weights",)

    def build(self, topo, b, *, boundary, hand, weights=None, **_):
        dom = dominant_degree(topo.fdeg)
        a_face, used = per_face(topo, weights, lambda n: snub_weights(n, dom), "weights", 3)
        a = a_face[topo.cf]
        nb = topo.tgt if hand == "right" else topo.orig[topo.prv]
        P = (
            a[:, :1] * topo.centroids[topo.cf]
            + a[:, 1:2] * topo.V[topo.orig]
            + a[:, 2:] * topo.V[nb]
        )
        S = b.vertices("corner", np.arange(topo.H), P)
        b.faces("face", np.arange(topo.nF), face_cycles(topo, S))
        nxt = topo.nxt
        eh = topo.mesh.edge_halfedges[topo.e_interior]
        h, t = np.concatenate([eh[:, 0], eh[:, 1]]), np.concatenate([eh[:, 1], eh[:, 0]])
        # the triangle near origin(h): right (S(next t), S(t), S(h)), left (S(next t), S(next h), S(h))
        mid = S[t] if hand == "right" else S[nxt[h]]
        if len(h):
            b.faces("corner", h, np.stack([S[nxt[t]], mid, S[h]], axis=1), tile="edge")
        vertex_tiles(topo, b, [S], boundary, min_faces=2)
        boundary_edge_tiles(topo, b, boundary, S[nxt], S)
        return {"weights": used}

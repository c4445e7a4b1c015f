"""gyro (Conway ``g`` = ds, chiral): a pentagon per base corner.

Hex or tri base -> floret pentagonal 3.3.3.3.6*; quad base -> Cairo 3.3.4.3.4*.
Two points per base edge, near its ends (tagged as flags like truncate's): at
``along`` of the edge from the end and ``sideways`` off it, to the right of the edge
leaving that end for ``hand='right'`` (to the left for ``'left'``), i.e. the
centroids of the snub triangles of the same hand, which makes it the exact dual of
the snub (option ``offset=(along, sideways)``; points exactly on the edge would give
a 180-degree pentagon corner). The pentagon of corner c at v (right hand):
(v, both points of the outgoing edge, face centroid, v's point on the incoming edge).

Every tile is complete: V = V0 + F0 + 2 E0, E = 3 E0 + H, F = H (closed mesh:
E = 5 E0, F = 2 E0).
"""

from __future__ import annotations

import numpy as np

from .builder import Operator, element_vertices, per_face
from .ratios import dominant_degree, gyro_offset


class Gyro(Operator):
    name = "gyro"
    letter = "g"
    description = "a pentagon per corner (chiral dual of snub)"
    produces = {"hex": "3.3.3.3.6*", "tri": "3.3.3.3.6*", "quad": "3.3.4.3.4*"}
    chiral = True
    option_names = ("offset",)

    def build(self, topo, b, *, hand, offset=None, **_):
        dom = dominant_degree(topo.fdeg)
        o_face, used = per_face(topo, offset, lambda n: gyro_offset(n, dom), "offset", 2)
        o = topo.edge_mean(o_face)
        sign = -1.0 if hand == "right" else 1.0
        ends = topo.edges.ravel()
        other = topo.edges[:, ::-1].ravel()
        d = topo.V[other] - topo.V[ends]
        n = np.repeat(topo.edge_normals, 2, axis=0)
        oe = np.repeat(o, 2, axis=0)
        P = topo.V[ends] + oe[:, :1] * d + sign * oe[:, 1:] * np.cross(n, d)
        Vv, Fc = element_vertices(topo, b, "vertex", "face")
        T = b.vertices("flag", topo.end_flag, P)
        v, f = Vv[topo.orig], Fc[topo.cf]
        prv = topo.prv
        if hand == "right":
            pent = [v, T[topo.end_o], T[topo.end_t], f, T[topo.end_t[prv]]]
        else:
            pent = [v, T[topo.end_o], f, T[topo.end_o[prv]], T[topo.end_t[prv]]]
        b.faces("corner", np.arange(topo.H), np.stack(pent, axis=1))
        return {"offset": used}

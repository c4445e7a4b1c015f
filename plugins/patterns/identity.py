"""identity: the base mesh itself, tagged (6.6.6 / 4.4.4.4 / 3.3.3.3.3.3).

Counts: V = V0 (unused base vertices dropped), E = E0, F = F0 on any mesh.
"""

from __future__ import annotations

import numpy as np

from .builder import Operator


class Identity(Operator):
    """Copy the base mesh; every face becomes a ``face-...`` tile."""

    name = "identity"
    aliases = ("seed",)
    description = "the base mesh itself (regular hexagons, squares or triangles)"
    produces = {"hex": "6.6.6", "quad": "4.4.4.4", "tri": "3.3.3.3.3.3"}

    def build(self, topo, b, **_):
        vid = b.vertices("vertex", np.arange(topo.nV), topo.V)
        b.faces("face", np.arange(topo.nF), (topo.fdeg, vid[topo.orig]))
        return {}

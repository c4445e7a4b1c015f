"""Generator ``straight``: the straight strip families through the edges of one face.

Family k starts at the seed face (default: a central face of the main tile
type) through its k-th edge and the edge opposite, and is completed by
parallel strips (:mod:`.walk`). A face of degree n has n/2 families (n even)
or n (n odd).
"""

from __future__ import annotations

from polypat.errors import ConfigError

from .walk import StripGrower, central_face


class StraightStrips:
    """Straight strip families through a face's edge pairs."""

    def families(self, mesh, *, face=None):
        f = central_face(mesh) if face is None else int(face)
        g = StripGrower(mesh)
        n = int(mesh.face_counts[f])
        ks = range(n // 2) if n % 2 == 0 else range(n)
        out = []
        for k in ks:
            c = mesh.face_offsets[f] + k
            d = g.D[c]
            out.append(
                g.family(f, d, method="straight", info={"family": int(k), "seed_edge": int(k)})
            )
        return out

    def decompose(self, mesh, *, family: int = 0, seed_face=None, **_ignored):
        fams = self.families(mesh, face=seed_face)
        if not (0 <= int(family) < len(fams)):
            raise ConfigError(
                f"strip family {family} does not exist; the seed face has {len(fams)} families"
            )
        return fams[int(family)]

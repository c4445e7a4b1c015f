"""Generator ``seed``: straight strips grown from a user-chosen face and direction.

The seed strip runs through ``seed_face`` along ``direction`` (a 3-vector,
projected onto the face by choosing the best-aligned edge) or through the
seed face's edge number ``edge``; the rest of the pattern is filled with the
parallel family.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError

from .walk import StripGrower, central_face


class SeedStrips:
    """Strips from a seed face and direction."""

    def decompose(self, mesh, *, seed_face=None, direction=None, edge=None, **_ignored):
        f = central_face(mesh) if seed_face is None else int(seed_face)
        if not (0 <= f < mesh.n_faces):
            raise ConfigError(f"seed face {f} is out of range (the mesh has {mesh.n_faces} faces)")
        g = StripGrower(mesh)
        if edge is not None:
            n = int(mesh.face_counts[f])
            if not (0 <= int(edge) < n):
                raise ConfigError(f"seed face {f} has {n} edges, no edge {edge}")
            c = mesh.face_offsets[f] + int(edge)
            d = g.D[c]
        elif direction is not None:
            d = np.asarray(direction, dtype=float).ravel()
            if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
                raise ConfigError(f"strip direction must be a non-zero 3-vector, got {direction!r}")
        else:
            raise ConfigError(
                "the seed strip generator needs a direction or an edge of the seed face"
            )
        return g.family(
            f, d, method="seed", info={"seed_edge": None if edge is None else int(edge)}
        )

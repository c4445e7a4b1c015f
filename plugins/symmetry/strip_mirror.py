"""Strip mirror: reflection in the plane orthogonal to a strip face along the strip axis (paper 3.3, 4).

Choosing a strip through a face means a plane of symmetry orthogonal to the
tile through its center along the strip axis (the dual axis crossing the
face's entry and exit edges, Figs. 13c, 30). For a face of even degree n
entered through the edge of corner p (the edge v(p) -> v(p+1)) and left
through the opposite edge, corner p - j pairs with corner p + 1 + j
(j = 0 .. n/2 - 1). With ``ring=True`` the strip neighbours across the entry
and exit edges, which the axis also crosses, pair the same way about it (the
ring neighbours along the strip). Faces that a strip bends in, odd faces and
faces in no strip (or one-face strips) get no pairs; without a decomposition
the kind has no centers. The pairs feed ``symmetry-reflective`` (Eq. 6) with
the face barycenter as the plane's point.
"""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.symmetry import propagate

from ._walk import advance, unique_pairs


def _axis_corners(mesh, strips, faces):
    """Entry corner p of each face (-1 where the face has no straight strip axis)."""
    faces = np.asarray(faces, dtype=np.int64)
    rung = strips.rung_edge_mask(mesh)[mesh.halfedge_edge]
    cf = mesh.corner_face
    cnt = np.bincount(cf[rung], minlength=mesh.n_faces)
    big = np.iinfo(np.int64).max
    lo = np.full(mesh.n_faces, big)
    hi = np.full(mesh.n_faces, -1)
    c = np.flatnonzero(rung)
    np.minimum.at(lo, cf[c], c)
    np.maximum.at(hi, cf[c], c)
    n = mesh.face_counts[faces]
    k = cnt[faces]
    straight = (k == 1) | ((k == 2) & (hi[faces] - lo[faces] == n // 2))
    ok = (n % 2 == 0) & straight & (k > 0)
    return np.where(ok, np.where(k > 0, lo[faces], 0), -1), np.where(ok & (k == 2), hi[faces], -1)


class StripMirror:
    """Mirror pairs of each strip face across its strip axis (plane through the barycenter)."""

    element = "face"
    energy = "symmetry-reflective"
    uses_strips = True

    def centers(self, mesh, *, strips=None, element=None, tile_type=None):
        if strips is None:
            if element is not None or tile_type is not None:
                raise ConfigError(
                    "strip-mirror symmetry needs a strip decomposition (--strips / strips=)"
                )
            return np.zeros(0, np.int64)
        f = propagate(mesh, "face", element=element, tile_type=tile_type, strips=strips)
        p, _ = _axis_corners(mesh, strips, f)
        return f[p >= 0]

    def pairs(self, mesh, centers, *, ring: bool = True, strips=None):
        centers = np.asarray(centers, dtype=np.int64)
        if strips is None or not len(centers):
            return np.zeros((0, 2), np.int64), np.zeros(0, np.int64)
        p, q = _axis_corners(mesh, strips, centers)
        loc = np.arange(len(centers))
        ok = p >= 0
        P, C = [], []
        n = mesh.face_counts[centers]
        for deg in np.unique(n[ok]):
            s = ok & (n == deg)
            for j in range(int(deg) // 2):
                P.append(
                    np.stack(
                        [
                            mesh.face_indices[advance(mesh, p[s], -j)],
                            mesh.face_indices[advance(mesh, p[s], 1 + j)],
                        ],
                        1,
                    )
                )
                C.append(loc[s])
        if ring:
            for r in (p, q):  # the strip neighbours across the entry and exit edges
                t = np.where(r >= 0, mesh.twin[np.maximum(r, 0)], -1)
                s = t >= 0
                g = np.where(s, mesh.corner_face[np.maximum(t, 0)], 0)
                m = mesh.face_counts[g]
                s &= m % 2 == 0
                for deg in np.unique(m[s]):
                    ss = s & (m == deg)
                    for j in range(int(deg) // 2):
                        # t runs v(r+1) -> v(r): its "+1" side is the center's "-j" side
                        P.append(
                            np.stack(
                                [
                                    mesh.face_indices[advance(mesh, t[ss], 1 + j)],
                                    mesh.face_indices[advance(mesh, t[ss], -j)],
                                ],
                                1,
                            )
                        )
                        C.append(loc[ss])
        return unique_pairs(P, C)

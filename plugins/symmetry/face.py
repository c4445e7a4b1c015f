"""Face symmetry: half-turn about the axis through a face barycenter (paper Fig. 16, third).

A face of even degree n is centrally symmetric: corner i pairs with corner
i + n/2. With ``ring=True`` the faces across opposite edges pair too (their
vertices in the same rotational order), which is the neighbourhood of Fig. 13c.
Faces of odd degree have no such symmetry and get no pairs. With a strip
decomposition, :func:`polypat.symmetry.configure` adds the ``strip-mirror``
pairs (the plane along each face's strip axis), so the decomposition decides
the configuration.
"""

from __future__ import annotations

import numpy as np

from polypat.symmetry import propagate

from ._walk import unique_pairs, walk_pairs


class FaceSymmetry:
    """Pairs of the half-turn about each face's barycenter axis (Eq. 5 centers c_k = barycenter)."""

    element = "face"
    energy = "symmetry-axial"
    #: with a strip decomposition, :func:`polypat.symmetry.configure` adds this kind's pairs (section 3.3)
    strip_companion = "strip-mirror"

    def centers(self, mesh, *, strips=None, element=None, tile_type=None):
        f = propagate(mesh, "face", element=element, tile_type=tile_type, strips=strips)
        return f[mesh.face_counts[f] % 2 == 0]

    def pairs(self, mesh, centers, *, ring: bool = True):
        centers = np.asarray(centers, dtype=np.int64)
        n = mesh.face_counts[centers]
        P, C = [], []
        for deg in np.unique(n):
            if deg % 2:
                continue
            loc = np.flatnonzero(n == deg)
            f = centers[loc]
            h = deg // 2
            base = mesh.face_offsets[f]
            ci = base[:, None] + np.arange(h)[None, :]           # corners 0 .. n/2-1
            cj = base[:, None] + np.arange(h, deg)[None, :]      # opposite corners
            P.append(np.stack([mesh.face_indices[ci].ravel(), mesh.face_indices[cj].ravel()], 1))
            C.append(np.repeat(loc, h))
            if ring:
                # face across edge i (halfedge ci) <-> face across edge i + n/2; walk both from the twin
                ta, tb = mesh.twin[ci.ravel()], mesh.twin[cj.ravel()]
                rp, rc = walk_pairs(mesh, ta, tb, np.repeat(loc, h), lambda m: range(2, m))
                P.append(rp)
                C.append(rc)
        return unique_pairs(P, C)


class TangentialFaceSymmetry(FaceSymmetry):
    """Face symmetry in a tangential projection (Eqs. 7-8): midpoints only, along the surface normal."""

    energy = "symmetry-tangential"
    strip_companion = None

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


#: an even degree counts as one of the pattern's tile kinds when it has at least this share of the
#: faces of the most common even degree (so a singular octagon in a hexagon mesh does not)
MAIN_SHARE = 0.1


def main_degree(mesh) -> int | None:
    """The largest even face degree that is one of the pattern's tile kinds (see :data:`MAIN_SHARE`):
    6 for (3,4,6,4), 6.6.6 and (3,6,3,6), 8 for (4,8,8), 12 for (4,6,12), 4 for quad meshes."""
    deg, cnt = np.unique(mesh.face_counts[mesh.face_counts % 2 == 0], return_counts=True)
    if not len(deg):
        return None
    return int(deg[cnt >= MAIN_SHARE * cnt.max()].max())


class FaceSymmetry:
    """Pairs of the half-turn about each face's barycenter axis (Eq. 5 centers c_k = barycenter).

    Without ``element`` or ``tile_type`` the centers are the faces of the pattern's largest even
    degree (:func:`main_degree`: the hexagons of (3,4,6,4), the octagons of (4,8,8)), and the
    pairs are each face's own corners (``default_ring = False``). Measured on open triangle-mesh
    surfaces with the optimizer's defaults (docs/guide/symmetry.md): every even face and the ring
    took (3,4,6,4)'s hexagon defect on a roof from 0.154 (no symmetry) to 0.016 only by shrinking the
    pattern to 55 % of its area; hexagons alone with the ring 0.047 (83 %); hexagons alone without it
    0.011 (95 %, closeness 0.023). A planar centrally symmetric face costs more conditions than its
    vertices have along the surface once its neighbours are symmetric too (a planar
    parallelogram of four corners: three; a planar symmetric hexagon: seven), so symmetric squares
    next to symmetric hexagons over-constrain the pattern, and so does the ring.
    """

    element = "face"
    energy = "symmetry-axial"
    #: with a strip decomposition, :func:`polypat.symmetry.configure` adds this kind's pairs (section 3.3)
    strip_companion = "strip-mirror"
    #: :func:`polypat.symmetry.configure` without ``ring=``: each face's own corners only
    default_ring = False

    def centers(self, mesh, *, strips=None, element=None, tile_type=None):
        f = propagate(mesh, "face", element=element, tile_type=tile_type, strips=strips)
        f = f[mesh.face_counts[f] % 2 == 0]
        if element is None and tile_type is None:
            f = f[mesh.face_counts[f] == main_degree(mesh)]
        return f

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
            ci = base[:, None] + np.arange(h)[None, :]  # corners 0 .. n/2-1
            cj = base[:, None] + np.arange(h, deg)[None, :]  # opposite corners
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

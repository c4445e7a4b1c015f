"""How much of a surface a mesh covers: the share of its area a base or pattern leaves bare.

A base mesh whose lattice ends inside an open surface's boundary, or a pattern that keeps only
complete tiles, leaves a band of the surface uncovered. :func:`uncovered_fraction` measures it;
:func:`polypat.basemesh.make_base` and :func:`polypat.patterns.generate` report it and warn above
:data:`UNCOVERED_WARN`.
"""

from __future__ import annotations

import numpy as np

from .mesh import PolyMesh
from .reference import ReferenceSurface

__all__ = ["UNCOVERED_WARN", "uncovered_fraction"]

#: a base or pattern leaving more than this share of its surface's area uncovered is warned about
UNCOVERED_WARN = 0.10


def uncovered_fraction(base: PolyMesh, surface: PolyMesh, tolerance: float = 0.5) -> float:
    """The share of ``surface``'s area farther than ``tolerance`` mean edges of ``base`` from it.

    Measured at the surface's triangle centroids, weighted by their area.

    Parameters
    ----------
    base : PolyMesh
        The covering mesh (a base mesh or a pattern).
    surface : PolyMesh
        The surface to cover (the reference).
    tolerance : float
        Distance, in mean edge lengths of ``base``, beyond which a centroid counts as uncovered.

    Returns
    -------
    float
        In [0, 1]: 1 when ``base`` has no faces, 0 when ``surface`` has none or no area.
    """
    if not base.n_faces or not surface.n_faces:
        return 1.0 if surface.n_faces else 0.0
    tris, _ = surface.triangulate()
    T = surface.vertices[tris]
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    if not area.sum() > 0:
        return 0.0
    d = ReferenceSurface(base).closest(T.mean(axis=1), exact=True).distances
    return float(area[d > tolerance * base.mean_edge_length].sum() / area.sum())

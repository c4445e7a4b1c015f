"""Generator ``canonical``: strips along the reference surface's ruling directions.

The paper's canonical decomposition aligns the dual strip axis with the
rulings: the principal direction of smaller absolute curvature (the zero
curvature direction on a cylinder). Principal directions are estimated on the
reference triangle mesh with libigl (``igl.principal_curvature``), carried to
each pattern face from the reference vertex nearest its centroid, and the
strips follow this (sign-free) direction field face by face. Without a
reference the pattern itself (triangulated) is the reference.
"""

from __future__ import annotations

import numpy as np

from polypat.reference import _as_vf

from .tiles import _score, candidates
from .walk import StripGrower, central_face


def ruling_field(mesh, reference=None, *, radius: int = 5):
    """Per-face unit ruling direction (min |curvature| principal direction) and the curvature ratio."""
    import igl  # lazy: libigl: start-up cost
    from scipy.spatial import cKDTree  # lazy: scipy: start-up cost

    V, F = _as_vf(mesh if reference is None else reference)
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    pd1, pd2, k1, k2, _ = igl.principal_curvature(V, F, radius, True)
    # pd1: direction of k1 (the smaller value of libigl's pair); the ruling is the one of smaller |k|
    ruling = np.where((np.abs(k1) <= np.abs(k2))[:, None], pd1, pd2)
    _, nearest = cKDTree(V).query(mesh.face_centroids)
    d = ruling[nearest]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    ratio = np.minimum(np.abs(k1), np.abs(k2)) / np.maximum(
        np.maximum(np.abs(k1), np.abs(k2)), 1e-300
    )
    return d, ratio[nearest]


class CanonicalStrips:
    """Strips aligned with the reference surface's ruling (minimum |curvature|) directions."""

    def decompose(self, mesh, *, reference=None, seed_face=None, **_ignored):
        field, ratio = ruling_field(mesh, reference)
        f = central_face(mesh) if seed_face is None else int(seed_face)
        g = StripGrower(mesh)
        info = {
            "curvature_ratio_median": float(np.median(ratio)),
            "direction_source": "igl.principal_curvature (min |k| direction)",
        }
        dec = g.family(f, field[f], field=field, method="canonical", info=info)
        iso = int(dec.info.get("isolated", 0))
        if iso or dec.info.get("interior_ends"):
            # greedy straight growth left gaps: use the provenance construction whose rows follow the
            # field best among those that leave no interior one-face strip or fewer than the greedy
            # (on bases with singularities, where no construction is gap-free, rows or axes that bend
            # around the singular tiles still leave far fewer isolated faces than the greedy)
            alt = [d for d in candidates(mesh) if int(d.info.get("isolated", 0)) < max(iso, 1)]
            if alt:

                def along(d):
                    s = max(d.strips, key=len)
                    if len(s) < 2:
                        return 0.0
                    t = mesh.face_centroids[s[min(2, len(s) - 1)]] - mesh.face_centroids[s[0]]
                    return -abs(float(np.dot(t, field[s[0]]))) / max(
                        float(np.linalg.norm(t)), 1e-300
                    )

                best = min(alt, key=lambda d: (_score(d), along(d)))
                best.method = "canonical"
                best.info.update(info, fallback="tiles")
                return best
        return dec

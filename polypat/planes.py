"""Least-squares planes of a mesh's faces and their planarity: the geometry the metrics, the
renderer, the panel formats and the fabrication outlines share (:mod:`polypat.metrics`
re-exports :func:`pca_planes` and :func:`planarity`).
"""

from __future__ import annotations

import numpy as np

from .mesh import PolyMesh
from .vectors import smallest_eigenvectors

__all__ = ["pca_planes", "planarity", "mean_edge"]


def pca_planes(
    mesh: PolyMesh, vertices: np.ndarray | None = None, faces=None
) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares planes of faces: unit normals (smallest PCA axis) and max vertex distances.

    ``faces`` (indices; default all) selects the faces; returns ``(normals (m, 3), distances (m,))``
    in their order, in the units of ``vertices``. Batched per face degree: corners relative to
    each face's mean, their 3x3 covariance by batched matmul, its smallest eigenvector in closed
    form (:func:`polypat.vectors.smallest_eigenvectors`). Triangles get their exact plane (distance 0).
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    faces = np.arange(mesh.n_faces) if faces is None else np.asarray(faces, dtype=np.int64)
    normals = np.zeros((len(faces), 3))
    dist = np.zeros(len(faces))
    counts = mesh.face_counts[faces]
    for k in np.unique(counts):
        sel = np.flatnonzero(counts == k)
        idx = mesh.face_offsets[faces[sel]][:, None] + np.arange(k)[None, :]
        P = V[mesh.face_indices[idx]]  # (m, k, 3)
        # the corners summed one at a time: the sums of P.sum(axis=1), which adds them in this
        # order, in 40 % of its time (measured on the 7,056-vertex quad benchmark: 1.2 -> 0.44 ms)
        s = P[:, 0].copy()
        for i in range(1, k):
            s += P[:, i]
        D = P - (s * (1.0 / k))[:, None, :]
        n = smallest_eigenvectors(np.matmul(D.transpose(0, 2, 1), D))
        normals[sel] = n
        dist[sel] = np.abs(np.matmul(D, n[:, :, None])[:, :, 0]).max(axis=1)
    return normals, dist


def planarity(
    mesh: PolyMesh,
    vertices: np.ndarray | None = None,
    *,
    normalize: bool = True,
    distances: np.ndarray | None = None,
) -> np.ndarray:
    """Per-face max vertex distance to the PCA plane (divided by the mean edge by default).

    Faces of degree >= 4 (triangles are 0) through :func:`pca_planes`. ``vertices`` overrides
    the mesh's positions (same topology); ``distances`` gives the faces of degree >= 4 their
    :func:`pca_planes` distances at those positions, if already computed.
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    out = np.zeros(mesh.n_faces)
    sel = np.flatnonzero(mesh.face_counts > 3)
    if len(sel):
        out[sel] = pca_planes(mesh, V, sel)[1] if distances is None else distances
    if normalize:
        mel = mean_edge(mesh, V)
        out = out / mel if mel > 0 else out
    return out


def mean_edge(mesh: PolyMesh, V: np.ndarray) -> float:
    """The mean length of ``mesh``'s edges at positions ``V`` (0 without edges)."""
    e = mesh.edges
    if len(e) == 0:
        return 0.0
    return float(np.linalg.norm(V[e[:, 1]] - V[e[:, 0]], axis=1).mean())

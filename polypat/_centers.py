"""Where symmetry centres sit: the element types a centre can be on and the vertex weights that
place it (:mod:`polypat.symmetry` builds on these; the USD writer computes stored centres with
them from the points it writes)."""

from __future__ import annotations

import numpy as np

from .mesh import PolyMesh

__all__ = ["ELEMENTS", "element_count", "center_vertices", "center_points"]

#: center element types
ELEMENTS = ("vertex", "edge", "face")


def element_count(mesh: PolyMesh, element: str) -> int:
    """How many elements of type ``element`` (one of :data:`ELEMENTS`) ``mesh`` has."""
    return {"vertex": mesh.n_vertices, "edge": mesh.n_edges, "face": mesh.n_faces}[element]


def center_vertices(
    mesh: PolyMesh, element: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and weights whose combination is each center point.

    Parameters
    ----------
    element : (K,) int
        Element type per center (index into :data:`ELEMENTS`).
    index : (K,) int
        Element index per center.

    Returns
    -------
    idx, w : (K, m) int64 and float64
        ``c_k = sum_m w[k, m] * V[idx[k, m]]``; rows padded with weight 0.
    """
    element = np.asarray(element, dtype=np.int64)
    index = np.asarray(index, dtype=np.int64)
    K = len(index)
    deg = np.ones(K, dtype=np.int64)
    deg[element == 1] = 2
    fsel = element == 2
    deg[fsel] = mesh.face_counts[index[fsel]]
    m = int(deg.max()) if K else 1
    idx = np.zeros((K, m), dtype=np.int64)
    w = np.zeros((K, m))
    vs = element == 0
    idx[vs, 0] = index[vs]
    w[vs, 0] = 1.0
    es = element == 1
    if es.any():
        idx[es, :2] = mesh.edges[index[es]]
        w[es, :2] = 0.5
    if fsel.any():
        fi = index[fsel]
        n = mesh.face_counts[fi]
        cols = np.arange(m)[None, :]
        valid = cols < n[:, None]
        corner = mesh.face_offsets[fi][:, None] + np.minimum(cols, n[:, None] - 1)
        idx[fsel] = mesh.face_indices[corner]
        w[fsel] = np.where(valid, 1.0 / n[:, None], 0.0)
    return idx, w


def center_points(mesh: PolyMesh, center_elements) -> np.ndarray | None:
    """(K, 3) centre positions at ``mesh``'s vertices from ``center_elements`` (``[element, index]``
    pairs, ``element`` one of :data:`ELEMENTS`); None where they are no such pairs or point past
    ``mesh``'s elements."""
    if not isinstance(center_elements, (list, tuple)):
        return None
    try:
        el = np.array([ELEMENTS.index(str(e)) for e, _ in center_elements], dtype=np.int64)
        ix = np.array([int(i) for _, i in center_elements], dtype=np.int64)
    except (ValueError, TypeError):
        return None
    if not len(ix):
        return np.zeros((0, 3))
    sizes = np.array([element_count(mesh, name) for name in ELEMENTS])
    if (ix < 0).any() or (ix >= sizes[el]).any():
        return None
    idx, w = center_vertices(mesh, el, ix)
    return np.einsum("km,kmd->kd", w, mesh.vertices[idx])

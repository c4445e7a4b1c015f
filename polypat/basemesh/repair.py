"""Repairs of remeshed bases: doublets, folded faces, cleaning, the centroid dual."""

from __future__ import annotations


import numpy as np

from ..errors import MeshError, PolypatError
from ..mesh import PolyMesh


def dissolve_doublets(mesh: PolyMesh) -> PolyMesh:
    """Remove interior vertices of valence 2 (a *doublet*: two faces sharing two consecutive edges),
    merging their two faces into one (two quads make a quad).

    Field-aligned quad remeshing can leave a few; the pattern operators need every interior vertex to have >= 3 faces. Repeated
    until none is left (a merge can make another doublet).
    """
    while True:
        bad = np.flatnonzero((mesh.vertex_degree == 2) & ~mesh.boundary_vertex_mask)
        if not len(bad):
            return mesh
        v = int(bad[0])
        f1, f2 = (int(f) for f in mesh.vertex_faces(v))
        faces = [list(map(int, f)) for f in mesh.faces]
        A, B = faces[f1], faces[f2]
        i, j = A.index(v), B.index(v)
        path1 = A[i + 1 :] + A[:i]  # around f1 from the vertex after v to the one before it
        path2 = B[j + 1 :] + B[:j]
        merged = path1 + path2[1:-1]
        keep = [f for k, f in enumerate(faces) if k not in (f1, f2)]
        if len(set(merged)) != len(merged) or len(merged) < 3:
            return mesh  # not a plain doublet (the two faces share more): left as it is
        mesh = PolyMesh(mesh.vertices, keep + [merged], name=mesh.name).repaired(weld=False)


def _queries(surface):
    """``surface`` as a :class:`~polypat.reference.ReferenceSurface` (a mesh's is built; one given is
    used as it is, so the candidates of one base share its search structures)."""
    from ..reference import ReferenceSurface

    return surface if isinstance(surface, ReferenceSurface) else ReferenceSurface(surface)


def _flipped(mesh: PolyMesh, ref) -> np.ndarray:
    """Faces of ``mesh`` whose normal points against ``ref``'s normal at their centroid's closest point."""
    if not mesh.n_faces:
        return np.zeros(0, dtype=bool)
    return (
        np.einsum(
            "ij,ij->i", mesh.face_normals, ref.closest(mesh.face_centroids, exact=True).normals
        )
        < 0
    )


def unfold(mesh: PolyMesh, surface, *, rounds: int = 5) -> tuple[PolyMesh, dict]:
    """Repair faces of a remeshed base that fold over (flipped against ``surface``, a mesh or its
    :class:`~polypat.reference.ReferenceSurface`).

    Projecting a remesher's vertices onto the surface can fold a face (typically a boundary
    sliver), and every pattern made from the base would inherit it. A flipped face with all its corners on the boundary is dropped when the mesh
    stays valid without it; the free (interior) corners of the others move to the mean of their
    neighbours, projected back onto the surface, for up to ``rounds`` rounds.

    Returns
    -------
    (PolyMesh, dict)
        The repaired mesh and ``{"flipped_faces": left over, "unfolded_faces": repaired,
        "dropped_faces": removed}``.
    """
    ref = _queries(surface)
    bad = _flipped(mesh, ref)
    info = {"flipped_faces": 0, "unfolded_faces": 0, "dropped_faces": 0}
    n0 = int(bad.sum())
    if not n0:
        return mesh, info
    rim = mesh.boundary_vertex_mask[mesh.face_indices].astype(np.int8)
    on_rim = (np.minimum.reduceat(rim, mesh.face_offsets[:-1]) > 0) & bad if mesh.n_faces else bad
    if on_rim.any():
        trial = mesh.submesh(np.flatnonzero(~on_rim))
        if trial.validate().ok and trial.n_components == mesh.n_components:
            for key, data in (
                ("polypat:source_vertex", trial.vertex_data),
                ("polypat:source_face", trial.face_data),
            ):
                data.pop(key, None)  # (submesh's bookkeeping; a base carries no such attribute)
            trial.metadata = dict(mesh.metadata)
            mesh, info["dropped_faces"] = trial, int(on_rim.sum())
            bad = _flipped(mesh, ref)
    A = mesh.adjacency_matrix
    deg = np.asarray(A.sum(axis=1)).ravel()
    for _ in range(rounds):
        if not bad.any():
            break
        free = np.zeros(mesh.n_vertices, dtype=bool)
        free[mesh.face_indices[bad[mesh.corner_face]]] = True
        free &= ~mesh.boundary_vertex_mask & (deg > 0)
        if not free.any():
            break
        V = mesh.vertices.copy()
        V[free] = (A @ mesh.vertices)[free] / deg[free, None]
        V[free] = ref.closest(V[free], exact=True).points
        mesh = mesh.with_vertices(V)
        bad = _flipped(mesh, ref)
    info["flipped_faces"] = int(bad.sum())
    info["unfolded_faces"] = max(n0 - info["dropped_faces"] - info["flipped_faces"], 0)
    return mesh, info


def _clean(mesh: PolyMesh) -> PolyMesh:
    """Drop degenerate faces and unused vertices; make orientation consistent."""
    c = mesh.face_counts
    ok = c >= 3
    if not ok.all():
        mesh = mesh.submesh(np.flatnonzero(ok))
    try:
        return mesh.repaired(weld=False)
    except PolypatError:
        return mesh


def _consistent(out: PolyMesh, ref: PolyMesh) -> PolyMesh:
    """Orient ``out`` like ``ref`` (compare normals at the nearest reference vertices)."""
    from scipy.spatial import cKDTree

    if out.n_faces == 0:
        raise MeshError("remeshing produced an empty mesh")
    _, idx = cKDTree(ref.vertices).query(out.face_centroids)
    agree = (out.face_normals * ref.vertex_normals[idx]).sum(1)
    return out.flipped() if agree.sum() < 0 else out


def centroid_dual(mesh: PolyMesh, *, reference=None) -> PolyMesh:
    """The dual: one vertex per face (its centroid), one face per interior vertex.

    Boundary vertices have no complete ring and give no dual face. With
    ``reference`` (a mesh or its ReferenceSurface) the dual vertices are
    projected onto that surface (closest points). A triangle mesh's dual is hex-dominant: valence-``k`` vertices
    become ``k``-gons. Orientation follows the input's.
    """
    prv, twin = mesh.prev_corner, mesh.twin
    # rotate around the corner's vertex: the halfedge entering v in this face, seen from the other side
    rot = twin[prv]
    interior = ~mesh.boundary_vertex_mask & (mesh.vertex_face_count > 0)
    first = np.full(mesh.n_vertices, -1, dtype=np.int64)
    first[mesh.face_indices[::-1]] = np.arange(mesh.n_corners)[::-1]
    verts = np.flatnonzero(interior)
    val = mesh.vertex_face_count[verts]
    ring = np.full((len(verts), int(val.max()) if len(verts) else 0), -1, dtype=np.int64)
    cur = first[verts]
    for k in range(ring.shape[1]):
        live = k < val
        ring[live, k] = cur[live]
        cur = np.where(live, rot[np.maximum(cur, 0)], cur)
    if np.any(ring[np.arange(ring.shape[1])[None, :] < val[:, None]] < 0):
        raise MeshError("cannot take the dual: the mesh is not manifold around some vertex")
    faces_of = mesh.corner_face[np.maximum(ring, 0)]
    sel = np.arange(ring.shape[1])[None, :] < val[:, None]
    # rot = twin(prev) walks counter-clockwise around v for counter-clockwise faces
    flat = faces_of[sel]
    P = mesh.face_centroids
    if reference is not None:
        P = _queries(reference).closest(P).points
    dual = PolyMesh(P, face_counts=val, face_indices=flat, name="hex_base")
    return _clean(dual)

"""Quality metrics of a polyhedral pattern, independent of any optimizer.

All lengths are divided by the mesh's mean edge length, so the numbers mean the
same on any model size and unit (the paper's convention, section 7):

planarity (per face)
    max distance of the face's vertices to its PCA (least-squares) plane / mean edge.
    Triangles are 0.
closeness (per vertex, needs a reference)
    distance to the closest point of the reference surface / mean edge.
edge ratio (per edge)
    edge length / mean edge; ``min_edge_ratio`` is the collapse indicator.
flipped (per face)
    the face normal points against the reference normal at the closest point
    of the face barycenter (orientation taken from the majority of faces, so a
    consistently reversed pattern is not "flipped"), or against the face's own
    normal in an ``initial`` mesh of the same topology.
self-intersecting (per face)
    the face's boundary is not a simple polygon: projected onto its least-squares
    plane, two non-adjacent edges cross (a bow-tie, a fold); or, with
    ``face_intersections=True``, the face's triangulation crosses a non-adjacent
    face (a global test; those faces are also counted alone, ``n_crossing_other_faces``). Faces star-shaped about their barycenter (every corner
    triangle (barycenter, v_i, v_{i+1}) positive along the normal: the paper's
    Eq. 9 condition) are simple by construction; ``n_not_star_shaped`` counts the
    others, which can be simple but strongly non-convex (planar hexagons in
    negatively curved regions).
symmetry defect (per even face)
    max over i of |v_i + v_{i+n/2} - 2 c| / mean edge (central symmetry about
    the barycenter c); NaN for odd faces.
symmetry defects of the regularizers' kinds (:func:`central_defect`, :func:`vertex_defect`,
:func:`edge_midpoint_defect`)
    half the distance between the image of ``v_i`` under the symmetry and its partner
    ``v_j``, max over the pairs of a center, / mean edge: about the face barycenter (the
    half-turn of a planar face, ``|(v_i + v_j)/2 - c|``), the half-turn about the surface
    normal through a vertex (its one-ring) or through an edge midpoint (the edge's two faces).

Examples
--------
>>> from polypat import lattice
>>> m = compute(lattice.planar("hex", 3, 3))
>>> m.summary["planarity_max"] < 1e-12, m.summary["n_flipped"]
(True, 0)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import MeshError
from .io import as_reference
from .mesh import PolyMesh, vertex_rings
from .reference import SIZE_WARN, ReferenceSurface
from .planes import mean_edge as _mean_edge
from .planes import pca_planes, planarity
from .vectors import cross3

#: median closeness (mean edges) beyond which the reference is reported as far away: the
#: limit at which ``ReferenceSurface.check_near`` makes the optimizer refuse the reference
FAR_REFERENCE = 5.0

__all__ = [
    "Metrics",
    "compute",
    "planarity",
    "pca_planes",
    "symmetry_defect",
    "corner_areas",
    "polygon_crossings",
    "self_intersections",
    "shape_change",
    "curvature_ratio",
    "central_defect",
    "vertex_defect",
    "edge_midpoint_defect",
    "half_turn_residual",
]


@dataclass
class Metrics:
    """Per-element quality arrays and a JSON-friendly summary (see the module docstring)."""

    planarity: np.ndarray
    edge_ratio: np.ndarray
    flipped: np.ndarray
    self_intersecting: np.ndarray
    symmetry: np.ndarray
    mean_edge_length: float
    closeness: np.ndarray | None = None
    summary: dict = field(default_factory=dict)
    #: faces that are simple but not star-shaped about their barycenter (strongly non-convex)
    not_star_shaped: np.ndarray | None = None
    #: one-line findings about the inputs, e.g. a reference surface far from the mesh
    warnings: list[str] = field(default_factory=list)

    def to_dict(self, arrays: bool = False) -> dict:
        """The summary (and ``warnings`` if there are any); with ``arrays=True`` also the
        per-element lists."""
        out = dict(self.summary)
        if self.warnings:
            out["warnings"] = list(self.warnings)
        if arrays:
            out["per_face"] = {
                "planarity": self.planarity.tolist(),
                "flipped": self.flipped.tolist(),
                "self_intersecting": self.self_intersecting.tolist(),
                **(
                    {"not_star_shaped": self.not_star_shaped.tolist()}
                    if self.not_star_shaped is not None
                    else {}
                ),
                "symmetry": [None if not np.isfinite(s) else float(s) for s in self.symmetry],
            }
            out["per_edge"] = {"edge_ratio": self.edge_ratio.tolist()}
            if self.closeness is not None:
                out["per_vertex"] = {"closeness": self.closeness.tolist()}
        return out


def corner_areas(
    mesh: PolyMesh, vertices: np.ndarray | None = None, *, centers: np.ndarray | None = None
) -> np.ndarray:
    """(H,) signed area of each corner triangle (center, v_i, v_{i+1}) along the face normal.

    The center is the face's barycenter (vertex average) unless ``centers`` (F, 3) gives one
    per face. The face normal is the Newell normal of the face (its area-weighted average
    orientation, independent of the center), so a fold shows up as a negative corner.
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    return 0.5 * _corner_fan(mesh, V, centers)[2]


def _corner_fan(mesh: PolyMesh, V: np.ndarray, centers: np.ndarray | None = None):
    """Per corner, the fan triangle (center, v_i, v_{i+1}): ``a = v_i - c``, ``b = v_{i+1} - c``
    and ``2 x`` its signed area along the face's Newell normal."""
    cf = mesh.corner_face
    P = V[mesh.face_indices]
    c = (
        _centroids(mesh, V)
        if centers is None
        else np.asarray(centers, dtype=float).reshape(mesh.n_faces, 3)
    )
    a, b = P - c[cf], P[mesh.next_corner] - c[cf]
    cr = cross3(a, b)
    va = mesh.face_sum(cr)
    ln = np.linalg.norm(va, axis=1)
    n = np.divide(va, ln[:, None], out=np.zeros_like(va), where=ln[:, None] > 0)
    return a, b, np.einsum("hi,hi->h", cr, n[cf])


def _windings(mesh: PolyMesh, fan) -> np.ndarray:
    """(F,) how many times each face's boundary goes round its fan center (``fan`` from
    :func:`_corner_fan`), about its Newell normal."""
    a, b, area2 = fan
    ang = np.arctan2(area2, np.einsum("hi,hi->h", a, b))
    return mesh.face_sum(ang[:, None])[:, 0] / (2 * np.pi)


def polygon_crossings(
    mesh: PolyMesh, vertices: np.ndarray | None = None, *, faces=None
) -> np.ndarray:
    """(F,) True where a face's boundary is not a simple polygon: two non-adjacent edges cross.

    Each face is projected onto its least-squares plane and every pair of non-adjacent
    edges is tested for a proper crossing (batched per face degree). A simple but strongly
    non-convex face (e.g. a planar hexagon in a negatively curved region, star-shaped about
    some point other than its barycenter) is not flagged; a bow-tie is. ``faces`` (indices or
    a boolean mask) restricts the test to those faces; the others are reported False.
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    out = np.zeros(mesh.n_faces, dtype=bool)
    todo = np.zeros(mesh.n_faces, dtype=bool)
    todo[np.arange(mesh.n_faces) if faces is None else np.asarray(faces)] = True
    counts = mesh.face_counts
    for k in np.unique(counts[todo]):
        if k < 4:
            continue
        sel = np.flatnonzero(todo & (counts == k))
        idx = mesh.face_offsets[sel][:, None] + np.arange(k)[None, :]
        P = V[mesh.face_indices[idx]]
        P = P - P.mean(axis=1, keepdims=True)
        # the least-squares plane (a bow-tie's Newell normal can vanish); its two largest axes
        _, vecs = np.linalg.eigh(np.einsum("mki,mkj->mij", P, P))
        u, w = vecs[:, :, 2], vecs[:, :, 1]
        X = np.stack([np.einsum("mkj,mj->mk", P, u), np.einsum("mkj,mj->mk", P, w)], axis=2)
        i, j = np.triu_indices(k, 2)
        keep = ~((i == 0) & (j == k - 1))
        i, j = i[keep], j[keep]
        a, b = X[:, i], X[:, (i + 1) % k]
        c, d = X[:, j], X[:, (j + 1) % k]

        def orient(p, q, r):
            return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
                r[..., 0] - p[..., 0]
            )

        eps = 1e-12 * np.maximum((X * X).sum(axis=2).max(axis=1), 1e-300)[:, None]
        cross = (orient(a, b, c) * orient(a, b, d) < -eps) & (
            orient(c, d, a) * orient(c, d, b) < -eps
        )
        out[sel] = cross.any(axis=1)
    return out


def self_intersections(
    mesh: PolyMesh,
    vertices: np.ndarray | None = None,
    *,
    centers: np.ndarray | None = None,
    tol: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray]:
    """(F,) masks ``(not_star_shaped, self_intersecting)`` of the faces.

    A face is star-shaped about its center (the barycenter, or ``centers`` (F, 3)) when every
    corner triangle (center, v_i, v_{i+1}) has an area above ``tol`` along the face's Newell normal
    and the boundary goes round the center once (a pentagram's corners are all positive and go
    round twice): Eq. 9's certificate that the face is simple. The faces it cannot certify are
    tested exactly for crossing edges (:func:`polygon_crossings`); a simple face that is not
    star-shaped about that center (a non-convex planar hexagon on negative curvature) is not
    self-intersecting.
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    fan = _corner_fan(mesh, V, centers)
    not_star = np.zeros(mesh.n_faces, dtype=bool)
    np.logical_or.at(not_star, mesh.corner_face, 0.5 * fan[2] <= tol)
    not_star |= np.abs(_windings(mesh, fan) - 1.0) > 0.5
    return not_star, polygon_crossings(mesh, V, faces=not_star)


def symmetry_defect(
    mesh: PolyMesh, vertices: np.ndarray | None = None, *, normalize: bool = True
) -> np.ndarray:
    """Per-face central-symmetry defect max_i |v_i + v_{i+n/2} - 2c| (NaN for odd faces)."""
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    out = np.full(mesh.n_faces, np.nan)
    counts = mesh.face_counts
    for k in np.unique(counts):
        if k % 2 or k == 0:
            continue
        sel = np.flatnonzero(counts == k)
        idx = mesh.face_offsets[sel][:, None] + np.arange(k)[None, :]
        P = V[mesh.face_indices[idx]]
        c = P.mean(axis=1, keepdims=True)
        h = k // 2
        d = P[:, :h] + P[:, h:] - 2 * c
        out[sel] = np.linalg.norm(d, axis=2).max(axis=1)
    if normalize:
        mel = _mean_edge(mesh, V)
        out = out / mel if mel > 0 else out
    return out


def _polygons_by_degree(mesh: PolyMesh):
    """``(face ids, (m, k) corner indices)`` of the faces of each degree ``k >= 3``."""
    for k in np.unique(mesh.face_counts):
        if k >= 3:
            yield np.flatnonzero(mesh.face_counts == k), mesh.faces_of_degree(int(k))


def _face_frames(P: np.ndarray, n: np.ndarray):
    """2D coordinates (m, k, 2) of the faces' corners ``P`` (m, k, 3) in their least-squares planes
    (unit normals ``n``, from :func:`pca_planes`), about their mean, and the planes' unit axes (m, 3)
    ``u`` (toward the first corner), ``v``."""
    D = P - P.mean(axis=1, keepdims=True)
    u = D[:, 0] - np.einsum("ij,ij->i", D[:, 0], n)[:, None] * n
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    v = cross3(n, u)
    return np.stack([np.einsum("mkj,mj->mk", D, u), np.einsum("mkj,mj->mk", D, v)], axis=2), u, v


def shape_change(before: PolyMesh, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How each face's shape changed from ``before`` to ``vertices`` (same topology).

    The best 2D affine map from the face in ``before`` onto the face with ``vertices``, each in its
    least-squares plane. The paper's regular tiles change by affine maps only (section 3: images by
    the surface's Dupin indicatrix), so the map says what planarity and closeness do not show.

    Returns
    -------
    stretch : (F,) array
        Ratio of the map's singular values (1: the same shape up to scale; 3: three times longer
        one way than the other, relative to the input face). inf for a collapsed face.
    residual : (F,) array
        The part of the change no affine map explains, relative to the face's size (0 for
        triangles; a regular hexagon turned into a three-pointed star is about 0.3).
    """
    V0, V1 = before.vertices, np.asarray(vertices, dtype=float)
    stretch = np.ones(before.n_faces)
    residual = np.zeros(before.n_faces)
    for sel, F in _polygons_by_degree(before):
        P0 = _face_frames(V0[F], pca_planes(before, V0, sel)[0])[0]
        P1 = _face_frames(V1[F], pca_planes(before, V1, sel)[0])[0]
        G = np.matmul(P0.transpose(0, 2, 1), P0)  # (m, 2, 2)
        det = G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] ** 2
        ok = det > 1e-24 * np.maximum(G[:, 0, 0] + G[:, 1, 1], 1e-300) ** 2
        Ginv = np.stack(
            [np.stack([G[:, 1, 1], -G[:, 0, 1]], 1), np.stack([-G[:, 1, 0], G[:, 0, 0]], 1)], 1
        )
        Ginv /= np.where(ok, det, 1.0)[:, None, None]
        A = np.matmul(Ginv, np.matmul(P0.transpose(0, 2, 1), P1))  # P0 A ~ P1
        fro2 = np.einsum("mij,mij->m", A, A)
        dA = np.abs(A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0])
        disc = np.sqrt(np.maximum(fro2 * fro2 - 4 * dA * dA, 0.0))
        s1, s2 = np.sqrt((fro2 + disc) / 2), np.sqrt(np.maximum((fro2 - disc) / 2, 0.0))
        st = np.where(s2 > 1e-12 * np.maximum(s1, 1e-300), s1 / np.maximum(s2, 1e-300), np.inf)
        size = np.sqrt(np.einsum("mkj,mkj->m", P1, P1))
        res = np.linalg.norm((np.matmul(P0, A) - P1).reshape(len(sel), -1), axis=1) / np.maximum(
            size, 1e-300
        )
        stretch[sel] = np.where(ok, st, np.inf)
        residual[sel] = np.where(ok, res, 0.0)
    return stretch, residual


def curvature_ratio(
    mesh: PolyMesh, normals: np.ndarray, vertices: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Principal curvatures of a surface at the faces' scale, from its unit ``normals`` at the
    face corners (e.g. the reference's at the vertices' closest points).

    Per face the symmetric 2x2 shape operator that best maps the corners' offsets (in the face's
    least-squares plane) to their normals' offsets, by least squares.

    Returns
    -------
    ratio : (F,) array
        ``|k_small| / |k_large|`` (0 where the surface is developable: cylinders, cones; 1 where
        umbilic); NaN for faces with fewer than 3 corners or on a flat surface.
    k_large : (F,) array
        ``|k_large|`` in 1 / the units of ``vertices``.
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    N = np.asarray(normals, dtype=float)
    ratio = np.full(mesh.n_faces, np.nan)
    big = np.zeros(mesh.n_faces)
    for sel, F in _polygons_by_degree(mesh):
        P, u, w = _face_frames(V[F], pca_planes(mesh, V, sel)[0])
        Nn = N[F] - N[F].mean(axis=1, keepdims=True)
        du, dv = np.einsum("mkj,mj->mk", Nn, u), np.einsum("mkj,mj->mk", Nn, w)
        x, y = P[:, :, 0], P[:, :, 1]
        sxx, sxy, syy = (x * x).sum(1), (x * y).sum(1), (y * y).sum(1)
        M = np.zeros((len(sel), 3, 3))
        M[:, 0, 0], M[:, 0, 1], M[:, 1, 0] = sxx, sxy, sxy
        M[:, 1, 1], M[:, 1, 2], M[:, 2, 1], M[:, 2, 2] = sxx + syy, sxy, sxy, syy
        rhs = -np.stack(
            [(du * x).sum(1), (du * y).sum(1) + (dv * x).sum(1), (dv * y).sum(1)], axis=1
        )
        good = np.abs(np.linalg.det(M)) > 1e-30
        abc = np.zeros((len(sel), 3))
        if good.any():
            abc[good] = np.linalg.solve(M[good], rhs[good][:, :, None])[:, :, 0]
        a, b, c = abc.T
        h, r = (a + c) / 2, np.sqrt(((a - c) / 2) ** 2 + b * b)
        k1, k2 = np.abs(h + r), np.abs(h - r)
        lo, hi = np.minimum(k1, k2), np.maximum(k1, k2)
        big[sel] = hi
        ratio[sel] = np.where(good & (hi > 0), lo / np.maximum(hi, 1e-300), np.nan)
    return ratio, big


def _face_normals(mesh: PolyMesh, V: np.ndarray) -> np.ndarray:
    P = V[mesh.face_indices]
    cr = cross3(P, P[mesh.next_corner])
    va = mesh.face_sum(cr)
    ln = np.linalg.norm(va, axis=1)
    return np.divide(va, ln[:, None], out=np.zeros_like(va), where=ln[:, None] > 0)


def _face_face_intersections(mesh: PolyMesh, V: np.ndarray) -> np.ndarray:
    """Faces crossed by an edge of a face they share no vertex with (embree segment test).

    Every edge of the fan triangulation is cast as a segment both ways; a hit on a
    triangle of a vertex-disjoint face flags both faces. Two triangles intersect
    (generically) iff an edge of one crosses the other, so this finds crossings;
    a hit on a face sharing a vertex with the segment is ignored (it can hide a
    crossing right behind it, so the test is a cheap lower bound).
    """
    from embreex import rtcore_scene  # lazy: embreex: start-up cost
    from embreex.mesh_construction import TriangleMesh  # lazy: embreex: start-up cost

    flagged = np.zeros(mesh.n_faces, dtype=bool)
    tris, tface = mesh.triangulate()
    if len(tris) < 2:
        return flagged
    origin = V.min(axis=0)
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(
        scene=scene, vertices=(V - origin).astype(np.float32), indices=tris.astype(np.int32)
    )
    seg = np.unique(
        np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1), axis=0
    )
    M = mesh.vertex_face_matrix.tocsr()
    for a, b in ((0, 1), (1, 0)):
        A, B = V[seg[:, a]], V[seg[:, b]]
        d = B - A
        L = np.linalg.norm(d, axis=1)
        ok = L > 0
        u = np.divide(d, L[:, None], out=np.zeros_like(d), where=L[:, None] > 0)
        eps = 1e-4 * L
        org = (A + eps[:, None] * u - origin).astype(np.float32)
        res = scene.run(
            org, u.astype(np.float32), dists=np.maximum(L - 2 * eps, 0).astype(np.float32), output=1
        )
        hit = np.asarray(res["geomID"]) != -1
        prim = np.asarray(res["primID"], dtype=np.int64)
        idx = np.flatnonzero(hit & ok)
        if not idx.size:
            continue
        hf = tface[prim[idx]]
        # ignore hits on faces touching the segment's endpoints
        Mf = M.T.tocsr()  # faces x vertices
        sa = np.asarray(Mf[hf, seg[idx, 0]]).ravel() > 0
        sb = np.asarray(Mf[hf, seg[idx, 1]]).ravel() > 0
        touch = sa | sb
        owner_rows = M[seg[idx, 0]].multiply(M[seg[idx, 1]]).tocsr()  # faces owning the segment
        for j in np.flatnonzero(~touch):
            own = owner_rows.indices[owner_rows.indptr[j] : owner_rows.indptr[j + 1]]
            fh = hf[j]
            verts_h = set(mesh.face(int(fh)).tolist())
            for f in own:
                if not verts_h.intersection(mesh.face(int(f)).tolist()):
                    flagged[f] = True
                    flagged[fh] = True
    return flagged


def compute(
    mesh: PolyMesh,
    reference=None,
    *,
    initial: PolyMesh | None = None,
    face_intersections: bool = False,
    face_closeness: bool = False,
) -> Metrics:
    """All metrics of ``mesh``.

    Parameters
    ----------
    mesh : PolyMesh
    reference : path, ReferenceSurface, PolyMesh, trimesh.Trimesh or (V, F), optional
        The reference surface (a path is read with :func:`polypat.load_reference`); enables
        closeness and reference-based flip detection.
    initial : PolyMesh, optional
        A mesh with the same topology (e.g. the optimizer's input); flips are then
        measured against its face normals (takes precedence over the reference).
    face_intersections : bool
        Also test for intersections between vertex-disjoint faces (global, slower).
    face_closeness : bool
        Also measure the faces' barycenters' distance to the reference (``closeness_face_max`` /
        ``_mean``, mean edges): a panel spanning a crease has its corners on the surface and its
        middle off it, which vertex closeness cannot see (measured on a gable: 0.008 at the
        vertices, 0.32 at a panel's center). One more exact query per face.

    Returns
    -------
    Metrics
        With a warning when the mesh lies more than :data:`FAR_REFERENCE` mean edges (median)
        from the reference (other place or units: the optimizer refuses such a reference; the
        metrics are still computed).
    """
    if not isinstance(mesh, PolyMesh):
        raise MeshError(
            f"mesh must be a PolyMesh (polypat.load(path) reads one; polypat.PolyMesh(V, F) makes "
            f"one from arrays), got {type(mesh).__name__}"
        )
    V = mesh.vertices
    mel = _mean_edge(mesh, V)
    scale = mel if mel > 0 else 1.0
    plan = planarity(mesh, V, normalize=False) / scale
    er = mesh.edge_lengths / scale if mesh.n_edges else np.zeros(0)
    normals = _face_normals(mesh, V)
    degenerate = np.linalg.norm(normals, axis=1) == 0
    flipped = np.zeros(mesh.n_faces, dtype=bool)
    closeness = None
    ref = None
    if reference is not None:
        reference = as_reference(reference, mesh)

        ref = reference if isinstance(reference, ReferenceSurface) else ReferenceSurface(reference)
        closeness = ref.closeness(mesh, V)
    if initial is not None:
        if initial.n_faces != mesh.n_faces:
            raise MeshError("initial mesh has a different number of faces")
        n0 = _face_normals(initial, initial.vertices)
        flipped = np.einsum("ij,ij->i", normals, n0) < 0
    elif ref is not None and mesh.n_faces:
        fh = ref.closest(_centroids(mesh, V), exact=True)
        dots = np.einsum("ij,ij->i", normals, fh.normals)
        sign = 1.0 if dots[~degenerate].sum() >= 0 else -1.0
        flipped = sign * dots < 0
    flipped |= degenerate
    not_star, selfx = self_intersections(mesh, V, tol=1e-9 * scale * scale)
    crossed = _face_face_intersections(mesh, V) if face_intersections else None
    if crossed is not None:
        selfx |= crossed
    sym = symmetry_defect(mesh, V, normalize=False) / scale
    kinds = _kind_defects(mesh, V, scale, None if ref is None else ref.closest)
    summary = {
        "n_vertices": mesh.n_vertices,
        "n_faces": mesh.n_faces,
        "mean_edge_length": mel,
        "planarity_max": float(plan.max(initial=0.0)),
        "planarity_mean": float(plan.mean()) if len(plan) else 0.0,
        "min_edge_ratio": float(er.min(initial=np.inf)) if len(er) else 0.0,
        "max_edge_ratio": float(er.max(initial=0.0)),
        "n_flipped": int(flipped.sum()),
        "n_self_intersecting": int(selfx.sum()),
        "n_not_star_shaped": int(not_star.sum()),
        **({"n_crossing_other_faces": int(crossed.sum())} if crossed is not None else {}),
        "symmetry_max": float(np.nanmax(sym)) if np.any(np.isfinite(sym)) else None,
        "symmetry_mean": float(np.nanmean(sym)) if np.any(np.isfinite(sym)) else None,
        **kinds,
    }
    warnings = []
    if closeness is not None:
        summary["closeness_max"] = float(closeness.max(initial=0.0))
        summary["closeness_mean"] = float(closeness.mean()) if len(closeness) else 0.0
        if face_closeness and mesh.n_faces:
            fc = ref.closest(mesh.face_centroids, exact=True).distances / scale
            summary["closeness_face_max"] = float(fc.max())
            summary["closeness_face_mean"] = float(fc.mean())
        far = float(np.median(closeness)) if len(closeness) else 0.0
        if far > FAR_REFERENCE:
            warnings.append(
                f"the mesh lies {far:.3g} mean edge lengths (median) from the reference surface; "
                "are both in the same place and the same units? (optimize refuses this reference)"
                + ref.up_axis_hint(V, scale, FAR_REFERENCE)
            )
        elif (
            far > 0.5
        ):  # near enough to pass, far enough to be a frame mix-up (a Y-up result, a Z-up OBJ)
            hint = ref.up_axis_hint(V, scale, 0.5)
            if hint:
                warnings.append(
                    f"the mesh lies {far:.3g} mean edge lengths (median) from the reference surface."
                    + hint
                )

        size = ref.size_ratio(V)
        if size >= SIZE_WARN:
            warnings.append(
                f"the reference surface is {size:.3g} times the size of the mesh; "
                "are both in the same units?"
            )
    _add_model_units(summary, mesh)
    return Metrics(
        planarity=plan,
        edge_ratio=er,
        flipped=flipped,
        self_intersecting=selfx,
        not_star_shaped=not_star,
        symmetry=sym,
        mean_edge_length=mel,
        closeness=closeness,
        summary=summary,
        warnings=warnings,
    )


#: summary figures in mean edges that are also given in model units (``<key>_model``)
MODEL_UNIT_KEYS = (
    "planarity_max",
    "planarity_mean",
    "closeness_max",
    "closeness_mean",
    "closeness_face_max",
    "closeness_face_mean",
)


def _add_model_units(summary: dict, mesh: PolyMesh) -> None:
    """``planarity_max_model`` etc. (model units: the mean-edge figures times the mean edge) and
    ``meters_per_unit`` (the mesh's, 1.0 where it records none: read as metres)."""
    mel = summary.get("mean_edge_length") or 0.0
    for key in MODEL_UNIT_KEYS:
        if summary.get(key) is not None:
            summary[f"{key}_model"] = float(summary[key]) * mel
    summary["meters_per_unit"] = float(mesh.metadata.get("meters_per_unit", 1.0))


def _centroids(mesh: PolyMesh, V: np.ndarray) -> np.ndarray:
    return mesh.face_sum(V[mesh.face_indices]) / np.maximum(mesh.face_counts, 1)[:, None]


# ------------------------------------------------------------------ symmetry defects by kind
def half_turn_residual(
    V: np.ndarray, pairs: np.ndarray, centers: np.ndarray, normals: np.ndarray | None = None
) -> np.ndarray:
    """Per pair ``(i, j)`` about center point ``c``: half the distance from the image of ``v_i``
    under the half-turn about the axis through ``c`` along the unit ``normal`` to ``v_j``.

    ``|H(v_i) - v_j| / 2`` with ``H(v) = c + 2 n n.(v - c) - (v - c)``, which is
    ``sqrt(|P (m - c)|^2 + (n.(v_i - v_j) / 2)^2)`` for the midpoint ``m = (v_i + v_j) / 2`` and
    ``P`` the projection onto the plane orthogonal to ``n``: 0 for a symmetric pair, the
    displacement for a partner moved off its symmetric place (half of it: the defect is the
    midpoint's, as the central defect of a face). Without ``normals`` the point reflection in
    ``c``: ``|m - c|``.

    Parameters
    ----------
    V : (n, 3) vertex positions
    pairs : (P, 2) int vertex pairs
    centers : (P, 3) center point of each pair
    normals : (P, 3) unit axis direction of each pair, optional
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    vi, vj = V[pairs[:, 0]], V[pairs[:, 1]]
    d = 0.5 * (vi + vj) - centers
    if normals is None:
        return np.linalg.norm(d, axis=1)
    h = 0.5 * np.einsum("ij,ij->i", vi - vj, normals)
    t = d - np.einsum("ij,ij->i", d, normals)[:, None] * normals
    return np.sqrt(np.einsum("ij,ij->i", t, t) + h * h)


def _center_max(values: np.ndarray, center: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, -np.inf)
    np.maximum.at(out, center, values)
    out[~np.isfinite(out)] = np.nan
    return out


def central_defect(
    mesh: PolyMesh,
    vertices: np.ndarray | None = None,
    *,
    degree: int | None = None,
    normalize: bool = True,
) -> np.ndarray:
    """Per-face central-symmetry defect ``max_i |(v_i + v_{i+n/2}) / 2 - c|`` (``c`` the mean of the
    face's corners) / mean edge: how far the face is from its half-turn about its barycenter, the
    symmetry the ``face`` kind asks for. NaN for odd faces and, with ``degree``, for faces of
    other degrees (``degree=6``: the hexagons). Half of :func:`symmetry_defect`.

    A regular hexagon gives 0; one corner moved by ``h`` in its plane gives ``h / 3`` (before the
    division by the mean edge): its pair's midpoint moves by ``h / 2``, the barycenter by ``h / 6``.
    """
    out = 0.5 * symmetry_defect(mesh, vertices, normalize=normalize)
    if degree is not None:
        out[mesh.face_counts != int(degree)] = np.nan
    return out


def _axis_normals(normals, points: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit axis directions at ``points``: ``normals`` (an (n, 3) array or a ``closest`` query
    returning ``.normals``), else ``fallback``, oriented like ``fallback``."""
    if normals is None:
        n = fallback
    elif callable(normals):
        n = np.asarray(normals(points).normals, dtype=float)
    else:
        n = np.asarray(normals, dtype=float)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    s = np.sign(np.einsum("ij,ij->i", n, fallback))
    return n * np.where(s == 0, 1.0, s)[:, None]


def vertex_defect(
    mesh: PolyMesh, vertices: np.ndarray | None = None, normals=None, *, normalize: bool = True
) -> np.ndarray:
    """Per-vertex symmetry defect of the ``vertex`` kind: max over the opposite one-ring
    neighbours ``(v_i, v_j)`` of an interior vertex of even valence of :func:`half_turn_residual`
    about the axis through the vertex along the surface normal, / mean edge. Only vertices whose
    faces the half-turn maps onto faces of the same degree (every vertex of (3,6,3,6), none of
    (3,4,6,4)); NaN elsewhere.

    ``normals``: (n_vertices, 3) axis directions, or a reference's ``closest`` method (the
    reference normal at the point closest to each vertex); default the mesh's vertex normals.
    A star of neighbours symmetric about the vertex gives 0; one neighbour moved by ``h`` gives
    ``h / 2`` (its pair's midpoint moves by ``h / 2``, along the normal ``n.(v_i - v_j) / 2``).
    """

    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    m = mesh.with_vertices(V)
    out = np.full(mesh.n_vertices, np.nan)
    even = np.flatnonzero((m.vertex_face_count % 2 == 0) & (m.vertex_face_count > 0))
    rings = vertex_rings(m, even)
    if not rings:
        return out
    centers = np.concatenate([vs for vs, _ in rings.values()])
    given = normals if normals is None or callable(normals) else np.asarray(normals)[centers]
    N = _axis_normals(given, V[centers], m.vertex_normals[centers])
    pos = np.full(mesh.n_vertices, -1)
    pos[centers] = np.arange(len(centers))
    P, C = [], []
    for d, (vs, corners) in rings.items():
        h = d // 2
        deg = m.face_counts[m.corner_face[corners]]
        same = (deg[:, :h] == deg[:, h:]).all(1)  # the half-turn maps the star onto itself
        vs, corners = vs[same], corners[same]
        nb = m.face_indices[m.next_corner[corners]]  # (k, d) neighbours along the outgoing edges
        P.append(np.stack([nb[:, :h].ravel(), nb[:, h:].ravel()], 1))
        C.append(np.repeat(vs, h))
    P, C = np.concatenate(P), np.concatenate(C)
    r = half_turn_residual(V, P, V[C], N[pos[C]])
    out = _center_max(r, C, mesh.n_vertices)
    if normalize:
        mel = _mean_edge(mesh, V)
        out = out / mel if mel > 0 else out
    return out


def edge_midpoint_defect(
    mesh: PolyMesh, vertices: np.ndarray | None = None, normals=None, *, normalize: bool = True
) -> np.ndarray:
    """Per-edge symmetry defect of the ``edge-midpoint`` kind: max over the corner pairs that the
    half-turn about the axis through an interior edge's midpoint swaps (the end points, and the
    corners of its two faces, which must have the same degree) of :func:`half_turn_residual`, /
    mean edge. NaN for boundary edges and edges between faces of different degrees.

    ``normals``: (n_edges, 3) axis directions or a reference's ``closest`` method; default the
    mean of the two face normals.
    """
    V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
    m = mesh.with_vertices(V)
    out = np.full(mesh.n_edges, np.nan)
    eh = m.edge_halfedges
    ok = eh[:, 1] >= 0
    fa, fb = m.corner_face[np.maximum(eh[:, 0], 0)], m.corner_face[np.maximum(eh[:, 1], 0)]
    n = m.face_counts[fa]
    ok &= n == m.face_counts[fb]
    edges = np.flatnonzero(ok)
    if not len(edges):
        return out
    fn = m.face_normals
    mid = 0.5 * (V[m.edges[edges, 0]] + V[m.edges[edges, 1]])
    fallback = fn[fa[edges]] + fn[fb[edges]]
    if normals is not None and not callable(normals):
        normals = np.asarray(normals)[edges]
    N = _axis_normals(normals, mid, fallback)
    P, C = [], []
    ne = n[edges]
    for deg in np.unique(ne):
        s = np.flatnonzero(ne == deg)
        ca, cb = eh[edges[s], 0], eh[edges[s], 1]
        fa_, fb_ = m.corner_face[ca], m.corner_face[cb]
        for k in [0, *range(2, int(deg))]:
            a = m.face_offsets[fa_] + (m.corner_position[ca] + k) % deg
            b = m.face_offsets[fb_] + (m.corner_position[cb] + k) % deg
            P.append(np.stack([m.face_indices[a], m.face_indices[b]], 1))
            C.append(s)
    P, C = np.concatenate(P), np.concatenate(C)
    r = half_turn_residual(V, P, mid[C], N[C])
    out[edges] = _center_max(r, C, len(edges))
    if normalize:
        mel = _mean_edge(mesh, V)
        out = out / mel if mel > 0 else out
    return out


def _kind_defects(mesh: PolyMesh, V: np.ndarray, scale: float, closest=None) -> dict:
    """Summary entries of the per-kind symmetry defects (means, mean edges; only where the pattern
    has such centers): ``symmetry_hexagon_mean`` (:func:`central_defect` of the hexagons),
    ``symmetry_vertex_mean`` (:func:`vertex_defect` of the interior valence-4 vertices) and
    ``symmetry_edge_midpoint_mean`` (:func:`edge_midpoint_defect` of the quad-quad edges)."""
    out = {}
    hexes = mesh.face_counts == 6
    if hexes.any():
        out["symmetry_hexagon_mean"] = (
            float(np.nanmean(central_defect(mesh, V, degree=6, normalize=False))) / scale
        )
    val4 = (mesh.vertex_face_count == 4) & ~mesh.boundary_vertex_mask
    if val4.any():
        d = vertex_defect(mesh, V, closest, normalize=False)[val4]
        if np.isfinite(d).any():
            out["symmetry_vertex_mean"] = float(np.nanmean(d)) / scale
    if (mesh.face_counts == 4).sum() >= 2:
        d = edge_midpoint_defect(mesh, V, closest, normalize=False)
        ef = mesh.edge_faces
        quad = (
            (ef[:, 1] >= 0)
            & (mesh.face_counts[np.maximum(ef[:, 0], 0)] == 4)
            & (mesh.face_counts[np.maximum(ef[:, 1], 0)] == 4)
        )
        if np.isfinite(d[quad]).any():
            out["symmetry_edge_midpoint_mean"] = float(np.nanmean(d[quad])) / scale
    return out

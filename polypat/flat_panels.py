"""Flat panels: each face of a mesh in its least-squares plane, and the panels' IDs.

The part of :mod:`polypat.fabrication` (which re-exports it) that the panel formats (Rhino .3dm,
glTF) need too, so that every panel file names a panel as ``polypat panels`` does:

flat outlines
    every face's corners in its least-squares plane (2D coordinates, counter-clockwise seen along
    the face normal) and the rigid 4x4 frame that puts the outline back in place
    (``frame @ (x, y, 0, 1)``); the flattening error is the largest distance of a 3D corner to
    that plane (model units).
panel IDs
    ``<letter><row>-<index>``: the letter of the tile type (``A``, ``B``, ... in the order of the
    tile type names), the row of a sweep across the pattern's second principal axis (rows one
    panel size apart, numbered from 1) and the panel's number among those of its letter in that
    row along the first principal axis. The same mesh gives the same IDs.

Lengths in the arrays of :class:`PanelSet` are in model units (the mesh's own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import MeshError
from .mesh import PolyMesh
from .planes import pca_planes
from .provenance import PANEL_ID, PANEL_TYPE, POLYGON_NAMES, TILE_TYPE

__all__ = ["PanelSet", "flatten", "tile_types", "panel_ids", "mesh_panel_ids"]


@dataclass
class PanelSet:
    """Flat outlines and per-panel figures of a mesh's faces (model units, angles in degrees).

    Per-corner arrays (``outline``, ``edge_length``, ``corner_angle``, ``neighbor``, ``fold``) are
    in the mesh's corner order: corner ``c`` of face ``f`` at ``offsets[f] + i``; edge ``c`` goes
    from corner ``c`` to the next one of its face.
    """

    counts: np.ndarray
    offsets: np.ndarray
    outline: np.ndarray  # (H, 2)
    frames: np.ndarray  # (m, 4, 4)
    flatness: np.ndarray  # (m,)
    area: np.ndarray
    perimeter: np.ndarray
    diameter: np.ndarray
    rect: np.ndarray  # (m, 2) width >= height of the minimum-area bounding rectangle
    rect_angle: np.ndarray  # (m,) direction of the rectangle's width in the outline (radians)
    edge_length: np.ndarray  # (H,)
    corner_angle: np.ndarray  # (H,) interior angle at the corner
    neighbor: np.ndarray  # (H,) face across the edge, -1 on the boundary
    fold: np.ndarray  # (H,) NaN on the boundary
    centroids: np.ndarray  # (m, 3)
    ids: np.ndarray | None = None
    tile_type: np.ndarray | None = None
    ref_vertex: np.ndarray | None = None
    ref_center: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(len(self.counts))

    def polygon(self, f: int) -> np.ndarray:
        """(k, 2) outline of panel ``f``."""
        return self.outline[self.offsets[f] : self.offsets[f + 1]]

    def per_face_min(self, values: np.ndarray) -> np.ndarray:
        return np.minimum.reduceat(values, self.offsets[:-1]) if len(values) else np.zeros(0)

    def per_face_max(self, values: np.ndarray) -> np.ndarray:
        return np.maximum.reduceat(values, self.offsets[:-1]) if len(values) else np.zeros(0)

    @property
    def shortest_edge(self) -> np.ndarray:
        return self.per_face_min(self.edge_length)

    @property
    def min_angle(self) -> np.ndarray:
        return self.per_face_min(self.corner_angle)

    @property
    def max_angle(self) -> np.ndarray:
        return self.per_face_max(self.corner_angle)

    def placed(self, f: int) -> np.ndarray:
        """(k, 3) outline of panel ``f`` put back by its frame."""
        P = self.polygon(f)
        M = self.frames[f]
        return P @ M[:3, :2].T + M[:3, 3]


def flatten(mesh: PolyMesh) -> PanelSet:
    """Flat outlines, frames, flattening errors and shape figures of every face (vectorized per degree).

    Raises
    ------
    MeshError
        If a face has fewer than 3 corners.
    """
    if mesh.n_faces == 0:
        raise MeshError("the mesh has no faces: no panels")
    if mesh.face_counts.min() < 3:
        raise MeshError(
            f"{int((mesh.face_counts < 3).sum())} face(s) have fewer than 3 corners: no panels"
        )
    V = mesh.vertices
    m, H = mesh.n_faces, mesh.n_corners
    off = mesh.face_offsets
    outline = np.zeros((H, 2))
    frames = np.zeros((m, 4, 4))
    frames[:, 3, 3] = 1.0
    flat_err = np.zeros(m)
    normals = np.zeros((m, 3))
    centroids = np.zeros((m, 3))
    diameter = np.zeros(m)
    rect = np.zeros((m, 2))
    rect_angle = np.zeros(m)
    for k in np.unique(mesh.face_counts):
        k = int(k)
        sel = np.flatnonzero(mesh.face_counts == k)
        idx = off[sel][:, None] + np.arange(k)[None, :]
        P = V[mesh.face_indices[idx]]  # (s, k, 3)
        n, _ = pca_planes(mesh, V, sel)
        newell = np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1)
        n = n * np.where(np.einsum("ij,ij->i", n, newell) < 0, -1.0, 1.0)[:, None]
        c = P.mean(axis=1)
        D = P - c[:, None, :]
        u = D[:, 0] - np.einsum("ij,ij->i", D[:, 0], n)[:, None] * n
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
        v = np.cross(n, u)
        Q = np.stack([np.einsum("skj,sj->sk", D, u), np.einsum("skj,sj->sk", D, v)], axis=2)
        outline[idx] = Q
        frames[sel, :3, 0], frames[sel, :3, 1], frames[sel, :3, 2], frames[sel, :3, 3] = u, v, n, c
        flat_err[sel] = np.abs(np.einsum("skj,sj->sk", D, n)).max(axis=1)
        normals[sel], centroids[sel] = n, c
        diff = Q[:, :, None, :] - Q[:, None, :, :]
        diameter[sel] = np.sqrt((diff**2).sum(-1)).reshape(len(sel), -1).max(axis=1)
        rect[sel], rect_angle[sel] = _min_area_rect(Q)
    nxt = mesh.next_corner
    prv = mesh.prev_corner
    e = outline[nxt] - outline
    edge_length = np.linalg.norm(e, axis=1)
    d_in = outline - outline[prv]
    turn = np.arctan2(d_in[:, 0] * e[:, 1] - d_in[:, 1] * e[:, 0], np.einsum("ij,ij->i", d_in, e))
    corner_angle = np.degrees(np.pi - turn)
    x, y = outline[:, 0], outline[:, 1]
    area = 0.5 * mesh.face_sum(x * y[nxt] - x[nxt] * y)
    perimeter = mesh.face_sum(edge_length)
    f_of = mesh.corner_face
    tw = mesh.twin
    neighbor = np.where(tw >= 0, f_of[np.maximum(tw, 0)], -1)
    fold = np.full(H, np.nan)
    inner = np.flatnonzero(tw >= 0)
    if len(inner):
        na, nb = normals[f_of[inner]], normals[neighbor[inner]]
        ed = V[mesh.face_indices[nxt[inner]]] - V[mesh.face_indices[inner]]
        ed /= np.maximum(np.linalg.norm(ed, axis=1, keepdims=True), 1e-300)
        fold[inner] = np.degrees(
            np.arctan2(np.einsum("ij,ij->i", np.cross(na, nb), ed), np.einsum("ij,ij->i", na, nb))
        )
    return PanelSet(
        counts=mesh.face_counts.copy(),
        offsets=off.copy(),
        outline=outline,
        frames=frames,
        flatness=flat_err,
        area=area,
        perimeter=perimeter,
        diameter=diameter,
        rect=rect,
        rect_angle=rect_angle,
        edge_length=edge_length,
        corner_angle=corner_angle,
        neighbor=neighbor,
        fold=fold,
        centroids=centroids,
    )


def _min_area_rect(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-area bounding rectangles of polygons ``Q`` (s, k, 2): ``(s, 2)`` sides (width >= height)
    and ``(s,)`` the width's direction. One side of the minimum rectangle lies on an edge of the convex
    hull (the rotating-calipers theorem); every direction between two corners is tried, which
    includes every hull edge."""
    s, k, _ = Q.shape
    i, j = np.triu_indices(k, 1)
    d = Q[:, j] - Q[:, i]  # (s, p, 2)
    theta = np.arctan2(d[..., 1], d[..., 0])
    ct, st = np.cos(theta), np.sin(theta)
    a = Q[:, None, :, 0] * ct[..., None] + Q[:, None, :, 1] * st[..., None]  # (s, p, k)
    b = -Q[:, None, :, 0] * st[..., None] + Q[:, None, :, 1] * ct[..., None]
    wa, wb = np.ptp(a, axis=2), np.ptp(b, axis=2)
    best = np.argmin(wa * wb, axis=1)
    r = np.arange(s)
    w, h, t = wa[r, best], wb[r, best], theta[r, best]
    swap = h > w
    t = np.where(swap, t + np.pi / 2, t)
    return np.stack([np.maximum(w, h), np.minimum(w, h)], axis=1), t


def _letters(i: int) -> str:
    out = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        out = chr(65 + r) + out
    return out


def tile_types(mesh: PolyMesh) -> np.ndarray:
    """Each face's tile type (str array): ``face_data["polypat:tile_type"]``, else (and where it is
    empty) the polygon name of the face's degree (``"hexagon"``)."""
    kmax = int(mesh.face_counts.max(initial=3))
    names = np.array([POLYGON_NAMES.get(k, f"{k}-gon") for k in range(kmax + 1)], dtype=object)
    fallback = names[mesh.face_counts].astype(str)
    raw = mesh.face_data.get(TILE_TYPE)
    if raw is None:
        return fallback
    text = np.asarray(raw).astype(str)
    return np.where(text != "", text, fallback)


def panel_ids(centroids: np.ndarray, tile_type: np.ndarray, area: np.ndarray) -> np.ndarray:
    """Readable, stable panel IDs ``<letter><row>-<index>`` (see the module docstring).

    ``centroids`` (m, 3), ``tile_type`` (m,) and ``area`` (m,) of the panels: their
    :func:`flatten` figures and :func:`tile_types`.
    """
    C = np.asarray(centroids, dtype=float)
    m = len(C)
    names, letter_of = np.unique(tile_type, return_inverse=True)
    D = C - C.mean(axis=0)
    _, _, Vt = np.linalg.svd(D, full_matrices=False) if m > 1 else (None, None, np.eye(3))
    axes = Vt[:2] if len(Vt) >= 2 else np.eye(3)[:2]
    axes = axes * np.where(axes[np.arange(2), np.abs(axes).argmax(axis=1)] < 0, -1.0, 1.0)[:, None]
    s1, s2 = D @ axes[0], D @ axes[1]
    h = math.sqrt(max(float(np.median(np.abs(area))), 1e-300))
    row = np.floor((s2 - s2.min()) / h + 1e-9).astype(np.int64)
    _, row = np.unique(row, return_inverse=True)
    order = np.lexsort((s1, letter_of, row))
    index = np.zeros(m, dtype=np.int64)
    key = row[order] * (len(names) + 1) + letter_of[order]
    starts = np.r_[0, np.flatnonzero(np.diff(key)) + 1]
    group_start = np.repeat(starts, np.diff(np.r_[starts, m]))
    index[order] = np.arange(m) - group_start + 1
    rw, iw = len(str(int(row.max()) + 1)), max(2, len(str(int(index.max()))))
    letters = np.array([_letters(i) for i in range(len(names))])
    return np.array(
        [f"{letters[t]}{r + 1:0{rw}d}-{i:0{iw}d}" for t, r, i in zip(letter_of, row, index)]
    )


def mesh_panel_ids(
    mesh: PolyMesh, ps: PanelSet | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """The panel IDs and distinct-shape type indices of ``mesh``'s faces, as ``polypat panels`` gives them.

    ``face_data[PANEL_ID]`` and ``face_data[PANEL_TYPE]`` where :func:`polypat.fabrication.panels`
    stored them (they survive USD) and the IDs are unique; else the IDs are computed by
    :func:`panel_ids` from the faces' centroids, tile types and areas (``ps``: the mesh's
    :func:`flatten`, computed when not given), exactly as :func:`polypat.fabrication.panels`
    computes them, and the types are None (they depend on a tolerance). Every panel file
    (schedule, sheets, USD, Rhino .3dm, glTF) takes its IDs from here or from
    :func:`polypat.fabrication.panels`.
    """
    raw = mesh.face_data.get(PANEL_ID)
    types = mesh.face_data.get(PANEL_TYPE)
    types = None if types is None else np.asarray(types).astype(np.int64)
    if raw is not None:
        ids = np.asarray(raw).astype(str)
        if len(ids) == mesh.n_faces and np.all(ids != "") and len(np.unique(ids)) == len(ids):
            return ids, types
        types = None  # IDs that are not one per panel (an operator copied them): computed anew
    ps = flatten(mesh) if ps is None else ps
    return panel_ids(ps.centroids, tile_types(mesh), ps.area), types

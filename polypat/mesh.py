"""The polygon mesh model.

A :class:`PolyMesh` stores vertices as an ``(n, 3) float64`` array and faces of
any degree compactly as ``face_counts`` (degree of each face) plus
``face_indices`` (all corners, face after face). Every derived topological
quantity (edges, halfedge twins, boundary loops, vertex rings, ...) is computed
once, vectorized, and cached. Meshes are treated as immutable: geometry changes
go through :meth:`PolyMesh.with_vertices`, which shares the cached topology.

Terminology
-----------
corner / halfedge
    Position ``c`` in ``face_indices``. Corner ``c`` of face ``f`` is also the
    halfedge from vertex ``face_indices[c]`` to ``face_indices[next_corner[c]]``.
edge
    An undirected vertex pair, ``edges[e] = (a, b)`` with ``a < b``.
"""

from __future__ import annotations

from functools import cached_property
from typing import Mapping

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from . import validation
from ._args import brief
from .errors import MeshError

__all__ = ["PolyMesh", "vertex_rings"]


def _as_attr_dict(data: Mapping | None, length: int, what: str) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for key, value in (data or {}).items():
        arr = np.asarray(value)
        if arr.ndim == 0 or arr.shape[0] != length:
            raise MeshError(
                f"{what} attribute {key!r} has {arr.shape[0] if arr.ndim else 0} entries, "
                f"expected {length}"
            )
        out[str(key)] = arr
    return out


class _topology(cached_property):
    """A cached property that depends on the faces only, not on the vertex positions:
    :meth:`PolyMesh.with_vertices` hands it on to the new mesh."""


class PolyMesh:
    """A polygon mesh with faces of arbitrary degree.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        Vertex positions; stored as float64.
    faces : sequence of sequences of int, or array_like of shape (m, k), optional
        Faces as vertex-index lists. Give either ``faces`` or
        ``face_counts`` + ``face_indices``.
    face_counts, face_indices : array_like of int, optional
        Compact face storage: the degree of each face and the flat corner list.
    vertex_data, face_data, corner_data : mapping of str to array_like, optional
        Per-vertex, per-face and per-corner attributes; the first axis of each
        array must match the element count. Carried through I/O where the
        format can hold them.
    name : str, optional
        A name (USD prim name on write).
    metadata : mapping, optional
        Free-form, JSON-serializable metadata (pattern name, provenance, ...).

    Notes
    -----
    The constructor checks only shapes: ``vertices`` of shape (n, 3), one way of giving the faces,
    ``face_counts`` that sum to the number of ``face_indices``, no negative count, attribute arrays
    of one value per element. It does not check index ranges or values (a face may name a vertex
    that does not exist, a coordinate may be NaN), so that readers and plugins can build what they
    got and :meth:`validate` can say what is wrong with it, with the face; call :meth:`validate`
    for index ranges, finite coordinates, manifoldness, orientation and degeneracy checks.

    Examples
    --------
    >>> m = PolyMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    >>> m.n_faces, m.n_edges, m.euler_characteristic
    (1, 4, 1)
    """

    def __init__(
        self,
        vertices,
        faces=None,
        *,
        face_counts=None,
        face_indices=None,
        vertex_data: Mapping | None = None,
        face_data: Mapping | None = None,
        corner_data: Mapping | None = None,
        name: str | None = None,
        metadata: Mapping | None = None,
    ):
        # copies: the mesh freezes its arrays, and must not see the caller's later edits
        try:
            V = np.array(vertices, dtype=np.float64)
        except (TypeError, ValueError):  # 'a', ragged rows, objects: no coordinates
            raise MeshError(
                f"vertices must be numbers of shape (n, 3), got {type(vertices).__name__} "
                f"{brief(vertices)}"
            ) from None
        if V.size == 0:
            V = V.reshape(0, 3)
        if V.ndim != 2 or V.shape[1] != 3:
            raise MeshError(f"vertices must have shape (n, 3), got {V.shape}")
        if faces is not None:
            if face_counts is not None or face_indices is not None:
                raise MeshError("give either faces or face_counts + face_indices, not both")
            try:
                counts, flat = self._flatten_faces(faces)
            except (TypeError, ValueError):
                raise MeshError(
                    "faces must be sequences of vertex indices (integers), got "
                    f"{type(faces).__name__} {brief(faces)}"
                ) from None
        else:
            if face_counts is None or face_indices is None:
                raise MeshError("no faces given")
            try:
                counts = np.array(face_counts, dtype=np.int64).ravel()
                flat = np.array(face_indices, dtype=np.int64).ravel()
            except (TypeError, ValueError):
                raise MeshError("face_counts and face_indices must be integers") from None
            if counts.sum() != flat.size:
                raise MeshError(
                    f"face_counts sum to {int(counts.sum())} but there are {flat.size} face indices"
                )
        if np.any(counts < 0):
            raise MeshError("negative face count")
        self._V = V
        self._V.setflags(write=False)
        self._counts = counts
        self._flat = flat
        self._counts.setflags(write=False)
        self._flat.setflags(write=False)
        self.vertex_data = _as_attr_dict(vertex_data, len(V), "vertex")
        self.face_data = _as_attr_dict(face_data, len(counts), "face")
        self.corner_data = _as_attr_dict(corner_data, len(flat), "corner")
        self.name = name
        self.metadata = dict(metadata or {})

    @staticmethod
    def _flatten_faces(faces) -> tuple[np.ndarray, np.ndarray]:
        if isinstance(faces, np.ndarray) and faces.ndim == 2:
            arr = faces.astype(np.int64, copy=False)
            return np.full(len(arr), arr.shape[1], dtype=np.int64), arr.ravel().copy()
        faces = list(faces)
        counts = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
        flat = (
            np.concatenate([np.asarray(f, dtype=np.int64).ravel() for f in faces])
            if faces
            else np.zeros(0, dtype=np.int64)
        )
        return counts, flat

    # ------------------------------------------------------------------ basics
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) float64 vertex positions (read-only view)."""
        return self._V

    @property
    def face_counts(self) -> np.ndarray:
        """(m,) int64 degree of each face."""
        return self._counts

    @property
    def face_indices(self) -> np.ndarray:
        """(H,) int64 vertex index of every corner, face after face."""
        return self._flat

    @property
    def n_vertices(self) -> int:
        return int(self._V.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self._counts.shape[0])

    @property
    def n_corners(self) -> int:
        return int(self._flat.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.edges.shape[0])

    @_topology
    def face_offsets(self) -> np.ndarray:
        """(m + 1,) start of each face in :attr:`face_indices`."""
        off = np.zeros(self.n_faces + 1, dtype=np.int64)
        np.cumsum(self._counts, out=off[1:])
        return off

    def face(self, f: int) -> np.ndarray:
        """Vertex indices of face ``f``."""
        o = self.face_offsets
        return self._flat[o[f] : o[f + 1]]

    @property
    def faces(self) -> list[np.ndarray]:
        """Faces as a list of index arrays (convenience; not for inner loops)."""
        return np.split(self._flat, self.face_offsets[1:-1]) if self.n_faces else []

    def faces_of_degree(self, k: int) -> np.ndarray:
        """``(m_k, k)`` vertex indices of all faces of degree ``k`` (in face order)."""
        sel = np.flatnonzero(self._counts == k)
        idx = self.face_offsets[sel][:, None] + np.arange(k)[None, :]
        return self._flat[idx]

    @_topology
    def is_uniform(self) -> bool:
        """True if all faces have the same degree."""
        return bool(self.n_faces == 0 or np.all(self._counts == self._counts[0]))

    def __repr__(self) -> str:
        degrees = np.unique(self._counts)
        return (
            f"<PolyMesh{' ' + repr(self.name) if self.name else ''}: {self.n_vertices} vertices, "
            f"{self.n_faces} faces (degrees {', '.join(map(str, degrees))})>"
        )

    # --------------------------------------------------------------- corners
    @_topology
    def corner_face(self) -> np.ndarray:
        """(H,) face of each corner."""
        return np.repeat(np.arange(self.n_faces, dtype=np.int64), self._counts)

    def face_sum(self, values) -> np.ndarray:
        """Per-face sums of per-corner ``values`` (H, ...) -> (m, ...).

        Corners are stored face by face, so this is one ``np.add.reduceat`` (about 5x faster
        than ``np.add.at`` over :attr:`corner_face`).
        """
        values = np.asarray(values, dtype=float)
        if values.shape[0] != self.n_corners:
            raise ValueError(
                f"face_sum: expected {self.n_corners} corner values, got {values.shape[0]}"
            )
        if self.n_faces == 0 or not self._counts.all():  # reduceat cannot express an empty face
            out = np.zeros((self.n_faces,) + values.shape[1:])
            np.add.at(out, self.corner_face, values)
            return out
        return np.add.reduceat(values, self.face_offsets[:-1], axis=0)

    @_topology
    def corner_position(self) -> np.ndarray:
        """(H,) position of each corner within its face (0 .. degree-1)."""
        return np.arange(self.n_corners, dtype=np.int64) - self.face_offsets[self.corner_face]

    @_topology
    def next_corner(self) -> np.ndarray:
        """(H,) next corner in the same face (cyclic)."""
        nxt = np.arange(1, self.n_corners + 1, dtype=np.int64)
        off = self.face_offsets
        nonempty = self._counts > 0
        nxt[off[1:][nonempty] - 1] = off[:-1][nonempty]
        return nxt

    @_topology
    def prev_corner(self) -> np.ndarray:
        """(H,) previous corner in the same face (cyclic)."""
        prv = np.empty(self.n_corners, dtype=np.int64)
        prv[self.next_corner] = np.arange(self.n_corners, dtype=np.int64)
        return prv

    @property
    def halfedge_origin(self) -> np.ndarray:
        """(H,) tail vertex of each halfedge (= corner vertex)."""
        return self._flat

    @_topology
    def halfedge_target(self) -> np.ndarray:
        """(H,) head vertex of each halfedge."""
        return self._flat[self.next_corner]

    # ----------------------------------------------------------------- edges
    @_topology
    def _edge_build(self) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.halfedge_origin, self.halfedge_target
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        key = lo * max(self.n_vertices, 1) + hi
        uniq, inverse = np.unique(key, return_inverse=True)
        n = max(self.n_vertices, 1)
        edges = np.stack([uniq // n, uniq % n], axis=1).astype(np.int64)
        return edges, inverse.astype(np.int64).ravel()

    @property
    def edges(self) -> np.ndarray:
        """(E, 2) unique undirected edges, ``edges[:, 0] < edges[:, 1]``, sorted."""
        return self._edge_build[0]

    @property
    def halfedge_edge(self) -> np.ndarray:
        """(H,) edge index of each halfedge."""
        return self._edge_build[1]

    @_topology
    def edge_face_count(self) -> np.ndarray:
        """(E,) number of faces incident to each edge (1 boundary, 2 interior, >2 non-manifold)."""
        return np.bincount(self.halfedge_edge, minlength=self.n_edges)

    @_topology
    def edge_halfedges(self) -> np.ndarray:
        """(E, 2) the (up to) two halfedges of each edge, -1 where missing.

        For non-manifold edges only the first two halfedges are listed.
        """
        order = np.argsort(self.halfedge_edge, kind="stable")
        e_sorted = self.halfedge_edge[order]
        first = np.searchsorted(e_sorted, np.arange(self.n_edges))
        out = np.full((self.n_edges, 2), -1, dtype=np.int64)
        out[:, 0] = order[first]
        has2 = self.edge_face_count >= 2
        out[has2, 1] = order[first[has2] + 1]
        return out

    @property
    def edge_faces(self) -> np.ndarray:
        """(E, 2) faces on either side of each edge, -1 on the boundary side."""
        eh = self.edge_halfedges
        out = np.where(eh >= 0, self.corner_face[np.maximum(eh, 0)], -1)
        return out

    @_topology
    def twin(self) -> np.ndarray:
        """(H,) opposite halfedge, -1 on the boundary or at non-manifold edges."""
        eh = self.edge_halfedges
        tw = np.full(self.n_corners, -1, dtype=np.int64)
        ok = self.edge_face_count == 2
        h0, h1 = eh[ok, 0], eh[ok, 1]
        tw[h0] = h1
        tw[h1] = h0
        return tw

    @_topology
    def boundary_edge_mask(self) -> np.ndarray:
        """(E,) True for edges with exactly one incident face."""
        return self.edge_face_count == 1

    @_topology
    def boundary_vertex_mask(self) -> np.ndarray:
        """(n,) True for vertices on a boundary edge."""
        mask = np.zeros(self.n_vertices, dtype=bool)
        mask[self.edges[self.boundary_edge_mask].ravel()] = True
        return mask

    @_topology
    def boundary_loops(self) -> list[np.ndarray]:
        """Boundary loops as vertex-index arrays, each following the boundary halfedges.

        Assumes a manifold, consistently oriented boundary; vertices where the
        boundary is ambiguous end a loop early (``validate`` reports them).
        """
        bh = np.flatnonzero(self.edge_face_count[self.halfedge_edge] == 1)
        if bh.size == 0:
            return []
        start_of = {}
        for h in bh:  # boundary length is O(sqrt(n)); a dict walk is fine
            start_of.setdefault(int(self.halfedge_origin[h]), int(h))
        seen: set[int] = set()
        loops = []
        for h0 in bh:
            h0 = int(h0)
            if h0 in seen:
                continue
            loop = []
            h = h0
            while h not in seen:
                seen.add(h)
                loop.append(int(self.halfedge_origin[h]))
                nxt = start_of.get(int(self.halfedge_target[h]))
                if nxt is None:
                    break
                h = nxt
            loops.append(np.asarray(loop, dtype=np.int64))
        return loops

    @_topology
    def face_adjacency(self) -> np.ndarray:
        """(K, 2) pairs of faces sharing a manifold interior edge."""
        ok = self.edge_face_count == 2
        return self.edge_faces[ok]

    @_topology
    def face_adjacency_edges(self) -> np.ndarray:
        """(K,) the shared edge of each :attr:`face_adjacency` pair."""
        return np.flatnonzero(self.edge_face_count == 2)

    # ------------------------------------------------------ vertex incidence
    @_topology
    def vertex_face_matrix(self) -> sp.csr_matrix:
        """(n, m) sparse incidence: entry (v, f) = 1 if v is a corner of f."""
        return sp.csr_matrix(
            (np.ones(self.n_corners), (self._flat, self.corner_face)),
            shape=(self.n_vertices, self.n_faces),
        )

    @_topology
    def adjacency_matrix(self) -> sp.csr_matrix:
        """(n, n) symmetric vertex adjacency along edges."""
        e = self.edges
        data = np.ones(2 * len(e))
        A = sp.csr_matrix(
            (data, (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
            shape=(self.n_vertices, self.n_vertices),
        )
        A.data[:] = 1.0
        return A

    def vertex_neighbors(self, v: int) -> np.ndarray:
        """Indices of the vertices sharing an edge with ``v`` (unordered)."""
        A = self.adjacency_matrix
        return A.indices[A.indptr[v] : A.indptr[v + 1]]

    def vertex_faces(self, v: int) -> np.ndarray:
        """Indices of the faces incident to ``v`` (unordered)."""
        M = self.vertex_face_matrix
        return M.indices[M.indptr[v] : M.indptr[v + 1]]

    @_topology
    def vertex_degree(self) -> np.ndarray:
        """(n,) number of edges at each vertex."""
        return np.diff(self.adjacency_matrix.indptr)

    @_topology
    def vertex_face_count(self) -> np.ndarray:
        """(n,) number of faces at each vertex."""
        return np.bincount(self._flat, minlength=self.n_vertices)

    # ------------------------------------------------------------- counts
    @property
    def euler_characteristic(self) -> int:
        """V - E + F."""
        return self.n_vertices - self.n_edges + self.n_faces

    @_topology
    def n_components(self) -> int:
        """Number of edge-connected components (isolated vertices count as one each)."""
        if self.n_vertices == 0:
            return 0
        return int(connected_components(self.adjacency_matrix, directed=False)[0])

    def degree_histogram(self) -> dict[int, int]:
        """Face degree -> number of faces."""
        deg, cnt = np.unique(self._counts, return_counts=True)
        return {int(d): int(c) for d, c in zip(deg, cnt)}

    # ------------------------------------------------------------- geometry
    @property
    def corner_points(self) -> np.ndarray:
        """(H, 3) position of each corner."""
        return self._V[self._flat]

    @cached_property
    def face_centroids(self) -> np.ndarray:
        """(m, 3) vertex average (barycenter) of each face."""
        return self.face_sum(self.corner_points) / np.maximum(self._counts, 1)[:, None]

    @cached_property
    def face_vector_areas(self) -> np.ndarray:
        """(m, 3) Newell vector area of each face (normal times area)."""
        P = self.corner_points
        Q = P[self.next_corner]
        return self.face_sum(np.cross(P, Q) * 0.5)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(m,) area of each face (norm of the Newell vector area)."""
        return np.linalg.norm(self.face_vector_areas, axis=1)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(m, 3) unit Newell normals; zero for degenerate faces."""
        va = self.face_vector_areas
        nrm = np.linalg.norm(va, axis=1)
        out = np.zeros_like(va)
        ok = nrm > 0
        out[ok] = va[ok] / nrm[ok, None]
        return out

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) area-weighted unit vertex normals."""
        acc = np.zeros((self.n_vertices, 3))
        np.add.at(acc, self._flat, self.face_vector_areas[self.corner_face])
        nrm = np.linalg.norm(acc, axis=1)
        ok = nrm > 0
        acc[ok] /= nrm[ok, None]
        return acc

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(E,) length of each edge."""
        e = self.edges
        return np.linalg.norm(self._V[e[:, 1]] - self._V[e[:, 0]], axis=1)

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean edge length (0 for a mesh without edges)."""
        return float(self.edge_lengths.mean()) if self.n_edges else 0.0

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounding box (min, max)."""
        if self.n_vertices == 0:
            return np.zeros((2, 3))
        return np.stack([self._V.min(axis=0), self._V.max(axis=0)])

    # ---------------------------------------------------------- derivation
    def with_vertices(self, vertices) -> "PolyMesh":
        """A new mesh with the same topology and attributes but new vertex positions.

        Cached topology (edges, twins, boundary, ...) is shared, geometry caches are not.
        """
        V = np.asarray(vertices, dtype=np.float64)
        if V.shape != self._V.shape:
            raise MeshError(f"expected vertices of shape {self._V.shape}, got {V.shape}")
        new = PolyMesh.__new__(PolyMesh)
        new._V = V.copy()
        new._V.setflags(write=False)
        new._counts = self._counts
        new._flat = self._flat
        new.vertex_data = dict(self.vertex_data)
        new.face_data = dict(self.face_data)
        new.corner_data = dict(self.corner_data)
        new.name = self.name
        new.metadata = dict(self.metadata)
        for key in _TOPOLOGY_CACHES:
            if key in self.__dict__:
                new.__dict__[key] = self.__dict__[key]
        return new

    def copy(self, **changes) -> "PolyMesh":
        """A copy, optionally replacing constructor arguments (``name=...``, ``face_data=...``)."""
        args = dict(
            vertices=self._V,
            face_counts=self._counts,
            face_indices=self._flat,
            vertex_data=self.vertex_data,
            face_data=self.face_data,
            corner_data=self.corner_data,
            name=self.name,
            metadata=self.metadata,
        )
        args.update(changes)
        return PolyMesh(**args)

    def submesh(self, face_mask) -> "PolyMesh":
        """The faces selected by ``face_mask`` (bool or index array), unused vertices removed.

        Attributes are carried over; the original vertex / face indices are stored in
        ``vertex_data['polypat:source_vertex']`` and ``face_data['polypat:source_face']``.
        """
        sel = np.zeros(self.n_faces, dtype=bool)
        sel[np.asarray(face_mask)] = True
        corner_sel = sel[self.corner_face]
        used = np.zeros(self.n_vertices, dtype=bool)
        used[self._flat[corner_sel]] = True
        remap = np.full(self.n_vertices, -1, dtype=np.int64)
        remap[used] = np.arange(int(used.sum()))
        vd = {k: v[used] for k, v in self.vertex_data.items()}
        vd["polypat:source_vertex"] = np.flatnonzero(used)
        fd = {k: v[sel] for k, v in self.face_data.items()}
        fd["polypat:source_face"] = np.flatnonzero(sel)
        cd = {k: v[corner_sel] for k, v in self.corner_data.items()}
        return PolyMesh(
            self._V[used],
            face_counts=self._counts[sel],
            face_indices=remap[self._flat[corner_sel]],
            vertex_data=vd,
            face_data=fd,
            corner_data=cd,
            name=self.name,
            metadata=self.metadata,
        )

    def flipped(self, face_mask=None) -> "PolyMesh":
        """Reverse the orientation of the selected faces (all by default)."""
        sel = (
            np.ones(self.n_faces, dtype=bool) if face_mask is None else np.zeros(self.n_faces, bool)
        )
        if face_mask is not None:
            sel[np.asarray(face_mask)] = True
        # reversed order within a face: corner k -> corner (deg - k) % deg, keeping corner 0 first
        pos = self.corner_position
        deg = self._counts[self.corner_face]
        newpos = np.where(sel[self.corner_face], (deg - pos) % np.maximum(deg, 1), pos)
        src = self.face_offsets[self.corner_face] + newpos
        cd = {k: v[src] for k, v in self.corner_data.items()}
        return self.copy(face_indices=self._flat[src], corner_data=cd)

    def triangulate(self, method: str = "fan") -> tuple[np.ndarray, np.ndarray]:
        """Triangulate every face into ``degree - 2`` triangles.

        Parameters
        ----------
        method : {"fan", "ear"}
            ``"fan"`` (default): triangles ``(v0, vk, vk+1)``; exact for convex faces,
            but a fan of a non-convex face covers area outside it.
            ``"ear"``: faces that are not convex in their best-fit plane (the plane
            through the centroid perpendicular to the Newell normal) are ear-clipped
            in that plane, so every triangle lies inside the polygon; triangles and
            convex faces keep their fan triangles.

        Returns
        -------
        triangles : (T, 3) int64
            Vertex indices, in each face's winding order; the triangles of a face
            are consecutive and faces come in order.
        triangle_face : (T,) int64
            The face each triangle came from.
        """
        if method not in ("fan", "ear"):
            raise MeshError(f"unknown triangulation method {method!r}; choose fan or ear")
        c = self._counts
        ntri = np.maximum(c - 2, 0)
        tface = np.repeat(np.arange(self.n_faces), ntri)
        first_tri = np.zeros(self.n_faces + 1, dtype=np.int64)
        np.cumsum(ntri, out=first_tri[1:])
        if len(tface):
            k = np.arange(len(tface)) - first_tri[tface]
            off = self.face_offsets[tface]
            tris = np.stack(
                [self._flat[off], self._flat[off + k + 1], self._flat[off + k + 2]], axis=1
            )
        else:
            tris = np.zeros((0, 3), dtype=np.int64)
        if method == "ear":
            bad = np.flatnonzero(self._nonconvex_faces())
            if len(bad):
                off = self.face_offsets
                for f, xy in zip(bad, self._plane_coordinates(bad)):
                    local = np.asarray(_ear_clip(xy), dtype=np.int64)
                    tris[first_tri[f] : first_tri[f + 1]] = self._flat[off[f] + local]
        return tris, tface

    def _nonconvex_faces(self) -> np.ndarray:
        """(m,) bool: faces with a reflex corner in their Newell-normal plane (vectorized)."""
        P = self.corner_points
        a, b = P[self.prev_corner], P[self.next_corner]
        e0, e1 = P - a, b - P
        turn = np.einsum("ij,ij->i", np.cross(e0, e1), self.face_normals[self.corner_face])
        tol = 1e-12 * np.linalg.norm(e0, axis=1) * np.linalg.norm(e1, axis=1)
        bad = np.zeros(self.n_faces, dtype=bool)
        np.logical_or.at(bad, self.corner_face, turn < -tol)
        return bad & (self._counts > 3)

    def _plane_coordinates(self, faces: np.ndarray) -> list[np.ndarray]:
        """2-D corner coordinates of ``faces`` in their best-fit planes, counter-clockwise
        (x, y axes with x cross y along the Newell normal)."""
        n = self.face_normals[faces]
        # a unit vector perpendicular to n: cross with the coordinate axis least aligned to it
        axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
        x = np.cross(n, axis)
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        y = np.cross(n, x)
        cnt = self._counts[faces]
        owner = np.repeat(np.arange(len(faces)), cnt)
        start = self.face_offsets[faces]
        corner = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(start, cnt)
        Q = self._V[self._flat[corner]] - self.face_centroids[faces][owner]
        xy = np.stack(
            [np.einsum("ij,ij->i", Q, x[owner]), np.einsum("ij,ij->i", Q, y[owner])], axis=1
        )
        return np.split(xy, np.cumsum(cnt)[:-1])

    def to_trimesh(self):
        """A :class:`trimesh.Trimesh` of the fan triangulation (``process=False``)."""
        import trimesh  # lazy: trimesh: start-up cost

        tris, _ = self.triangulate()
        return trimesh.Trimesh(self._V.copy(), tris, process=False)

    @classmethod
    def from_trimesh(cls, tm, name: str | None = None) -> "PolyMesh":
        """Wrap a :class:`trimesh.Trimesh` as a triangle PolyMesh."""
        return cls(np.asarray(tm.vertices), np.asarray(tm.faces), name=name)

    # ------------------------------------------------------------- summary
    def summary(self, *, report=None) -> dict:
        """JSON-friendly description: counts, face degrees, boundary, topology, validation, bounds.

        Parameters
        ----------
        report : ValidationReport, optional
            Reuse a report already computed (default: validate now).

        Returns
        -------
        dict
            ``name``, ``vertices``, ``faces``, ``corners``, ``face_degrees``
            (degree -> count), ``valid`` and ``findings`` (see
            :meth:`ValidationReport.to_dict`), ``bounds``, ``attributes``
            (per kind: name -> dtype and shape) and ``metadata``; when the indices
            are in range also ``edges``, ``boundary_loops`` (count and lengths),
            ``euler_characteristic``, ``components`` (connected pieces of faces),
            ``unused_vertices`` and ``mean_edge_length``.
        """
        report = self.validate() if report is None else report
        out: dict = {
            "name": self.name,
            "vertices": self.n_vertices,
            "faces": self.n_faces,
            "corners": self.n_corners,
            "face_degrees": {str(k): v for k, v in self.degree_histogram().items()},
        }
        if "index-out-of-range" not in report:
            loops = self.boundary_loops
            unused = self.n_vertices - int(
                np.count_nonzero(np.bincount(self._flat, minlength=self.n_vertices))
            )
            out.update(
                edges=self.n_edges,
                boundary_loops={"count": len(loops), "lengths": [int(len(lp)) for lp in loops]},
                euler_characteristic=self.euler_characteristic,
                # pieces of faces; unused vertices (each its own edge component) are counted apart
                components=self.n_components - unused,
                unused_vertices=unused,
                mean_edge_length=self.mean_edge_length
                if np.isfinite(self.mean_edge_length)
                else None,
            )
        finite = np.all(np.isfinite(self._V), axis=1)
        V = self._V[finite]
        out["bounds"] = (
            {"min": V.min(axis=0).tolist(), "max": V.max(axis=0).tolist()} if len(V) else None
        )
        out["valid"] = report.ok
        out["findings"] = report.to_dict()["findings"]
        out["attributes"] = {
            kind: {k: {"dtype": str(v.dtype), "shape": list(v.shape)} for k, v in data.items()}
            for kind, data in (
                ("vertex", self.vertex_data),
                ("face", self.face_data),
                ("corner", self.corner_data),
            )
        }
        out["metadata"] = self.metadata
        return out

    # ---------------------------------------------------------- validation
    def validate(self):
        """Check the mesh and report every problem with element indices.

        Returns
        -------
        polypat.validation.ValidationReport
        """
        return validation.validate(self)

    def repaired(
        self,
        *,
        remove_unused: bool = True,
        orient: bool = True,
        degenerate: bool = True,
        weld: bool = True,
    ) -> "PolyMesh":
        """Fix what is safe to fix: weld vertices at the same position, drop repeated corners,
        collapsed and duplicate faces and unused vertices, make orientation consistent.

        See :func:`polypat.validation.repair`.
        """
        return validation.repair(
            self,
            remove_unused=remove_unused,
            orient=orient,
            degenerate=degenerate,
            weld_vertices=weld,
        )


#: the cached properties that depend on the faces only (marked ``@_topology``)
_TOPOLOGY_CACHES = tuple(
    name for name, value in vars(PolyMesh).items() if isinstance(value, _topology)
)


def _ear_clip(xy: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear clipping of one counter-clockwise simple polygon given by 2-D points.

    Returns ``len(xy) - 2`` triangles of local corner indices, each counter-clockwise.
    A corner is an ear when it turns left and no other remaining corner lies in (or on)
    its triangle. If no ear is found (self-intersecting or degenerate input) the
    corner with the largest left turn is cut, so the count is always n - 2.
    Plain Python on small lists: faster than numpy for polygons of a few corners.
    """
    pts = [(float(p[0]), float(p[1])) for p in xy]
    span = max(
        max(p[0] for p in pts) - min(p[0] for p in pts),
        max(p[1] for p in pts) - min(p[1] for p in pts),
        1e-300,
    )
    eps = 1e-12 * span * span

    def orient(i: int, j: int, k: int) -> float:
        (ax, ay), (bx, by), (cx, cy) = pts[i], pts[j], pts[k]
        return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)

    idx = list(range(len(pts)))
    tris: list[tuple[int, int, int]] = []
    while len(idx) > 3:
        m = len(idx)
        cut = -1
        for k in range(m):
            i, j, l = idx[k - 1], idx[k], idx[(k + 1) % m]
            if orient(i, j, l) <= eps:
                continue
            tri = {pts[i], pts[j], pts[l]}
            if not any(
                pts[q] not in tri
                and orient(i, j, q) >= -eps
                and orient(j, l, q) >= -eps
                and orient(l, i, q) >= -eps
                for q in idx
            ):
                cut = k
                break
        if cut < 0:  # no ear: not a simple polygon; cut the most convex corner
            turns = [orient(idx[k - 1], idx[k], idx[(k + 1) % m]) for k in range(m)]
            cut = int(np.argmax(turns))
        tris.append((idx[cut - 1], idx[cut], idx[(cut + 1) % m]))
        del idx[cut]
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def vertex_rings(mesh: PolyMesh, vertices) -> dict:
    """Counter-clockwise corner rings of interior vertices.

    Returns a dict degree -> (vertex ids (m,), corners (m, degree)) where
    ``corners[:, j]`` is the j-th corner at the vertex in rotational order.
    Boundary vertices and non-manifold rings are left out.
    """
    vertices = np.asarray(vertices, dtype=np.int64)
    interior = ~mesh.boundary_vertex_mask[vertices]
    vertices = vertices[interior]
    # one corner per vertex
    first = np.full(mesh.n_vertices, -1, dtype=np.int64)
    first[mesh.face_indices[::-1]] = np.arange(mesh.n_corners - 1, -1, -1)
    rot = mesh.twin[mesh.prev_corner]  # next corner around the same vertex
    out = {}
    val = mesh.vertex_face_count[vertices]
    for d in np.unique(val):
        vs = vertices[val == d]
        ring = np.empty((len(vs), int(d)), dtype=np.int64)
        ring[:, 0] = first[vs]
        good = ring[:, 0] >= 0
        for j in range(1, int(d)):
            prev = np.where(good, ring[:, j - 1], 0)
            nxt = rot[prev]
            good &= nxt >= 0
            ring[:, j] = np.where(good, nxt, 0)
        closes = good & (rot[np.where(good, ring[:, -1], 0)] == ring[:, 0])
        if closes.any():
            out[int(d)] = (vs[closes], ring[closes])
    return out

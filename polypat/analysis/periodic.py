"""Doubly periodic tilings: one period of a pattern as a torus with lattice offsets.

A periodic tiling of the plane is stored as the tiles of one period: ``n`` vertex
classes with plan positions ``X`` (n, 2), two lattice vectors (the columns of
``A``), and for every corner of every representative face the vertex class and
the integer lattice offset ``o`` of that corner, so the corner sits at
``X[v] + A @ o``. Every other tile is a translate of a representative.

:func:`periodic_pattern` builds this from any pattern the operators make, by
generating it on a regular planar lattice patch and identifying vertices and
faces modulo the base lattice's translations; :func:`unroll` turns a period
back into an ordinary planar :class:`~polypat.mesh.PolyMesh` patch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..mesh import PolyMesh
from .lifting import AnalysisError

__all__ = ["PeriodicTiling", "periodic_pattern", "unroll", "BASE_LATTICES"]

_SQ3 = np.sqrt(3.0)
#: translation lattices (columns) of polypat's regular planar lattices (unit edge)
BASE_LATTICES = {
    "hex": np.array([[_SQ3, _SQ3 / 2], [0.0, 1.5]]),
    "quad": np.array([[1.0, 0.0], [0.0, 1.0]]),
    "tri": np.array([[1.0, 0.5], [0.0, _SQ3 / 2]]),
}


@dataclass
class PeriodicTiling:
    """One period of a doubly periodic planar tiling.

    Attributes
    ----------
    X : (n, 2) plan positions of the vertex classes
    A : (2, 2) lattice vectors as columns
    corner_vertex : (H,) vertex class of each corner of the representative faces
    corner_offset : (H, 2) int lattice offset of each corner
    face_counts : (F,) degree of each representative face (corners are stored face by face)
    face_class : (F,) str tile class (e.g. ``face-dodecagon``)
    name : str
    info : dict
    """

    X: np.ndarray
    A: np.ndarray
    corner_vertex: np.ndarray
    corner_offset: np.ndarray
    face_counts: np.ndarray
    face_class: np.ndarray
    name: str = ""
    info: dict = field(default_factory=dict)

    # ------------------------------------------------------------ topology
    @property
    def n_vertices(self) -> int:
        return len(self.X)

    @property
    def n_faces(self) -> int:
        return len(self.face_counts)

    @property
    def corner_face(self) -> np.ndarray:
        return np.repeat(np.arange(self.n_faces), self.face_counts)

    @property
    def next_corner(self) -> np.ndarray:
        off = np.concatenate([[0], np.cumsum(self.face_counts)])
        f = self.corner_face
        k = np.arange(len(f)) - off[f]
        return off[f] + (k + 1) % self.face_counts[f]

    @property
    def prev_corner(self) -> np.ndarray:
        off = np.concatenate([[0], np.cumsum(self.face_counts)])
        f = self.corner_face
        k = np.arange(len(f)) - off[f]
        return off[f] + (k - 1) % self.face_counts[f]

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Undirected edges of one period: (E, 2) vertex classes and (E, 2) offset of the
        second endpoint relative to the first."""
        i, j = self.corner_vertex, self.corner_vertex[self.next_corner]
        d = self.corner_offset[self.next_corner] - self.corner_offset
        flip = (i > j) | ((i == j) & ((d[:, 0] < 0) | ((d[:, 0] == 0) & (d[:, 1] < 0))))
        a, b = np.where(flip, j, i), np.where(flip, i, j)
        d = np.where(flip[:, None], -d, d)
        key = np.unique(np.column_stack([a, b, d]), axis=0)
        return key[:, :2], key[:, 2:]

    def vertex_valence(self) -> np.ndarray:
        """(n,) number of corners (= faces = edges) at each vertex class."""
        return np.bincount(self.corner_vertex, minlength=self.n_vertices)

    def corner_points(self, X=None, A=None) -> np.ndarray:
        """(H, 2) plan position of every corner: ``X[v] + A o``."""
        X = self.X if X is None else X
        A = self.A if A is None else A
        return X[self.corner_vertex] + self.corner_offset @ A.T

    def check(self) -> None:
        """Raise :class:`AnalysisError` unless every halfedge has exactly one twin (a closed torus)."""
        i, j = self.corner_vertex, self.corner_vertex[self.next_corner]
        d = self.corner_offset[self.next_corner] - self.corner_offset
        fwd = {tuple(r) for r in np.column_stack([i, j, d]).tolist()}
        bwd = [tuple(r) for r in np.column_stack([j, i, -d]).tolist()]
        missing = sum(1 for r in bwd if r not in fwd)
        if missing or len(fwd) != len(i):
            raise AnalysisError(
                f"the period of {self.name or 'the tiling'} is not closed "
                f"({missing} halfedge(s) without a twin)"
            )
        E = len(self.edges()[0])
        if self.n_vertices - E + self.n_faces != 0:
            raise AnalysisError(
                f"the period of {self.name or 'the tiling'} is not a torus "
                f"(V - E + F = {self.n_vertices - E + self.n_faces})"
            )

    def supercell(self, m1: int, m2: int) -> "PeriodicTiling":
        """The same tiling with the period ``m1 a1, m2 a2`` (m1 m2 copies of every class)."""
        m1, m2 = int(m1), int(m2)
        if m1 < 1 or m2 < 1:
            raise AnalysisError(f"a supercell needs positive multiples, got {m1} x {m2}")
        if (m1, m2) == (1, 1):
            return self
        n = self.n_vertices
        shifts = np.array([(s, t) for t in range(m2) for s in range(m1)])  # copy index -> shift
        X = (self.X[None, :, :] + (shifts @ self.A.T)[:, None, :]).reshape(-1, 2)
        cv, co, fc, cls = [], [], [], []
        for c, (s, t) in enumerate(shifts):
            o = self.corner_offset + np.array([s, t])
            q1, r1 = np.divmod(o[:, 0], m1)
            q2, r2 = np.divmod(o[:, 1], m2)
            cv.append((r2 * m1 + r1) * n + self.corner_vertex)
            co.append(np.column_stack([q1, q2]))
            fc.append(self.face_counts)
            cls.append(self.face_class)
        A = self.A * np.array([m1, m2])[None, :]
        return PeriodicTiling(
            X,
            A,
            np.concatenate(cv),
            np.concatenate(co).astype(np.int64),
            np.concatenate(fc),
            np.concatenate(cls),
            self.name,
            {**self.info, "supercell": [m1, m2]},
        )


def _tile_classes(mesh: PolyMesh) -> np.ndarray:
    from .deformation import tile_classes

    return tile_classes(mesh)


def periodic_pattern(
    pattern: str, *, base: str | None = None, size: int = 6, tol: float = 1e-6
) -> PeriodicTiling:
    """One period of ``pattern`` (a name of ``polypat pattern --list``) as a :class:`PeriodicTiling`.

    The pattern is generated on a regular planar ``base`` lattice patch of ``size`` x ``size``
    cells; vertices and faces are identified modulo the base lattice's translations and one
    representative of every face class near the patch center is kept.

    Parameters
    ----------
    pattern : str
    base : {'hex', 'quad', 'tri'}, optional
        Base lattice; by default the first of hex, quad, tri that makes the pattern.
    size : int
        Cells per side of the generating patch (big enough for every class to have a
        complete interior tile).
    tol : float
        Position tolerance (in edge lengths) of the identification.
    """
    from .. import generate, lattice
    from ..errors import PolypatError

    errors = []
    for k in [base] if base else ["hex", "quad", "tri"]:
        for boundary in ("complete", "close"):
            try:
                mesh = generate(
                    lattice.planar(k, size, size, center=False), pattern, boundary=boundary
                )
                out = _quotient(mesh, k, pattern, tol)
                out.check()
                return out
            except PolypatError as exc:
                errors.append(f"{k} ({boundary}): {exc}")
    raise AnalysisError(f"cannot build one period of {pattern!r} ({'; '.join(errors)})")


def _quotient(mesh: PolyMesh, kind: str, pattern: str, tol: float) -> PeriodicTiling:
    A = BASE_LATTICES[kind]
    P = mesh.vertices[:, :2]
    origin = P.min(axis=0)
    Ainv = np.linalg.inv(A)
    r = (P - origin) @ Ainv.T
    scale = 1.0 / tol
    fr = r - np.floor(r)
    key = np.round(fr * scale).astype(np.int64) % int(round(scale))
    ukey, vcls = np.unique(key, axis=0, return_inverse=True)
    vcls = vcls.ravel()
    # representative position of each class: the fundamental-domain copy
    X = origin + (ukey / scale) @ A.T
    # faces: class by centroid modulo the lattice, representative nearest the patch center
    C = mesh.face_centroids[:, :2]
    rc = (C - origin) @ Ainv.T
    fkey = np.round((rc - np.floor(rc)) * scale).astype(np.int64) % int(round(scale))
    _, fcls = np.unique(fkey, axis=0, return_inverse=True)
    fcls = fcls.ravel()
    centre = P.mean(axis=0)
    dist = np.linalg.norm(C - centre, axis=1)
    order = np.lexsort((dist, fcls))
    first = order[np.concatenate([[True], np.diff(fcls[order]) != 0])]
    tc = _tile_classes(mesh)
    cv, co, fc = [], [], []
    for f in first:
        vs = mesh.face(f)
        o = np.round(r[vs] - (ukey[vcls[vs]] / scale)).astype(np.int64)
        cv.append(vcls[vs])
        co.append(o)
        fc.append(len(vs))
    cv = np.concatenate(cv)
    co = np.concatenate(co)
    # exact closed-form positions: take X from the representative corners (the same point of
    # the generated patch, not a rounded key)
    Xe = X.copy()
    pos = P[np.concatenate([mesh.face(f) for f in first])] - co @ A.T
    Xe[cv] = pos
    Xe -= Xe.mean(axis=0)  # the period centred on the origin (the paraboloid's apex)
    out = PeriodicTiling(
        Xe, A.copy(), cv, co, np.array(fc), tc[first], pattern, {"base": kind, "pattern": pattern}
    )
    return out


def unroll(
    per: PeriodicTiling, m1: int, m2: int, X=None, A=None, *, center: bool = True
) -> PolyMesh:
    """An ``m1`` x ``m2`` patch of translates of the period as a planar PolyMesh (z = 0).

    ``X``, ``A`` override the period's positions and lattice. Face data
    ``polypat:tile_type`` carries the tile classes.
    """
    from ..provenance import TILE_TYPE

    X = per.X if X is None else np.asarray(X, float)
    A = per.A if A is None else np.asarray(A, float)
    shifts = np.array([(s, t) for t in range(m2) for s in range(m1)], dtype=np.int64)
    H = len(per.corner_vertex)
    # global vertex key: (class, absolute offset)
    ov = (per.corner_offset[None, :, :] + shifts[:, None, :]).reshape(-1, 2)
    vv = np.tile(per.corner_vertex, len(shifts))
    keys = np.column_stack([vv, ov])
    ukeys, inv = np.unique(keys, axis=0, return_inverse=True)
    pts = X[ukeys[:, 0]] + ukeys[:, 1:] @ A.T
    if center:
        pts = pts - pts.mean(axis=0)
    faces_flat = inv.ravel().reshape(len(shifts), H)
    counts = np.tile(per.face_counts, len(shifts))
    off = np.concatenate([[0], np.cumsum(counts)])
    flat = faces_flat.ravel()
    faces = [flat[off[k] : off[k + 1]] for k in range(len(counts))]
    return PolyMesh(
        np.column_stack([pts, np.zeros(len(pts))]),
        faces,
        name=per.name or "periodic",
        face_data={TILE_TYPE: np.tile(per.face_class, len(shifts))},
        metadata={"pattern": per.name, "periodic": {"m": [int(m1), int(m2)]}},
    )

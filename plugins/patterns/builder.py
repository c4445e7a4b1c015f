"""What every pattern operator shares: option handling, tile assembly, provenance, checks.

An operator subclasses :class:`Operator` and implements :meth:`Operator.build`,
which adds vertex groups and face (tile) groups to a :class:`PatternBuilder`
with vectorized index arithmetic on the base's halfedge arrays
(:class:`~polypat_plugins.patterns.topology.Topology`). :meth:`PatternBuilder.finish`
concatenates them, drops vertices no tile uses, tags provenance
(:mod:`polypat.provenance`) and refuses to return an invalid or disconnected
mesh from a connected base.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from polypat.descriptors import PatternDescriptor
from polypat.errors import PatternError
from polypat.lattice import kind_of
from polypat.mesh import PolyMesh
from polypat.provenance import (
    BOUNDARY_TILE_PREFIX,
    KIND_CODE,
    SOURCE_INDEX,
    SOURCE_KIND,
    TILE_TYPE,
    tile_type_name,
)

from .topology import Topology

BOUNDARIES = ("complete", "close")
HANDS = ("right", "left")


# ------------------------------------------------------------------ ragged cycles
def face_cycles(topo: Topology, *per_corner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One tile per base face: for each corner in face order, the given vertex ids.

    Returns ``(counts, flat)`` with ``counts = len(per_corner) * face degree``.
    """
    flat = np.stack(per_corner, axis=1).ravel()
    return len(per_corner) * topo.fdeg, flat


def fan_cycles(
    topo: Topology,
    per_halfedge: list[np.ndarray],
    vertex_mask: np.ndarray,
    extra: list[tuple[np.ndarray, np.ndarray]] = (),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One tile per selected base vertex: its fan (counter-clockwise) of given vertex ids.

    Parameters
    ----------
    per_halfedge : list of (H,) int arrays
        Output vertex ids listed for every outgoing halfedge, in this order.
    vertex_mask : (n,) bool
        Which base vertices get a tile.
    extra : list of (vertices, ids)
        Ids appended after the fan of each listed vertex, in list order.

    Returns
    -------
    vertices, counts, flat
        The base vertex of each tile, its degree, and all corners.
    """
    m = len(per_halfedge)
    fan = topo.fan
    owner = [np.repeat(topo.orig[fan], m)]
    key = [np.arange(fan.size * m, dtype=np.int64)]
    vals = [np.stack([p[fan] for p in per_halfedge], axis=1).ravel()]
    big = fan.size * m
    for j, (verts, ids) in enumerate(extra):
        owner.append(np.asarray(verts, dtype=np.int64))
        key.append(np.full(len(verts), big + j, dtype=np.int64))
        vals.append(np.asarray(ids, dtype=np.int64))
    owner, key, vals = np.concatenate(owner), np.concatenate(key), np.concatenate(vals)
    sel = vertex_mask[owner]
    owner, key, vals = owner[sel], key[sel], vals[sel]
    order = np.lexsort((key, owner))
    owner, vals = owner[order], vals[order]
    verts, counts = np.unique(owner, return_counts=True)
    return verts, counts, vals


# ------------------------------------------------------------------ options
def per_face(
    topo: Topology,
    value: Any,
    default: Callable[[int], Any],
    name: str,
    size: int,
    within: tuple[float, float] | None = None,
) -> tuple[np.ndarray, dict]:
    """Resolve a geometric option to one row of ``size`` numbers per base face.

    ``value`` is None (``default(degree)`` per face degree), a number / tuple for every face,
    or a mapping ``{degree: number-or-tuple}`` (other degrees use the default). ``within``:
    the open interval every value must lie in (at its ends the pattern's edges collapse).

    Returns
    -------
    values : (F, size) float
    used : dict
        ``{str(degree): value}`` for the degrees present (for metadata).
    """
    degrees = np.unique(topo.fdeg)
    table: dict[int, np.ndarray] = {}
    for d in degrees.tolist():
        v = value.get(d, value.get(str(d))) if isinstance(value, Mapping) else value
        if v is None:
            v = default(int(d))
        want = "a number" if size == 1 else f"{size} numbers"
        try:
            arr = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
        except (TypeError, ValueError):  # 'a', an object: not numbers
            arr = np.full(0, np.nan)
        if arr.size != size or not np.all(np.isfinite(arr)):
            raise PatternError(
                f"option {name} must be {want} (or a dict face degree -> value), got {v!r}"
            )
        if within is not None and not np.all((arr > within[0]) & (arr < within[1])):
            raise PatternError(
                f"option {name} must lie strictly between {within[0]:g} and {within[1]:g} "
                f"(at the ends edges collapse), got {v!r}"
            )
        table[d] = arr
    out = np.zeros((topo.nF, size))
    for d, arr in table.items():
        out[topo.fdeg == d] = arr
    used = {str(d): (float(a[0]) if size == 1 else [float(x) for x in a]) for d, a in table.items()}
    return out, used


#: how a user closes the boundary tiles, for every entry point (API keyword, CLI flag, config key)
CLOSE_HINT = (
    "closing the partial boundary tiles avoids this (boundary='close'; polypat pattern --boundary close; "
    '[pattern] boundary = "close" in a config)'
)


# ------------------------------------------------------------------ builder
class PatternBuilder:
    """Collects vertex and tile groups and assembles the tagged pattern mesh."""

    def __init__(self, topo: Topology, operator: str):
        self.topo = topo
        self.operator = operator
        self._v: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._f: list[tuple[np.ndarray, np.ndarray, int, np.ndarray, str]] = []
        self._nv = 0
        self.omitted: dict[str, int] = {}
        self._vbase = np.full(topo.nV, -1, dtype=np.int64)

    def base_boundary_vertices(self) -> np.ndarray:
        """(n,) output ids of the base vertices, the boundary ones added if not yet there."""
        topo = self.topo
        missing = np.flatnonzero(topo.v_boundary & (self._vbase < 0))
        if len(missing):
            self.vertices("vertex", missing, topo.V[missing])
        return self._vbase

    def vertices(self, kind: str | np.ndarray, index, points) -> np.ndarray:
        """Add vertices from base elements; returns their (pre-compaction) ids."""
        index = np.asarray(index, dtype=np.int64).ravel()
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(points) != len(index):
            raise ValueError("one point per source index expected")
        codes = (
            np.full(len(index), KIND_CODE[kind], dtype=np.int8)
            if isinstance(kind, str)
            else np.asarray(kind, dtype=np.int8)
        )
        ids = self._nv + np.arange(len(index), dtype=np.int64)
        self._nv += len(index)
        self._v.append((points, codes, index))
        if isinstance(kind, str) and kind == "vertex":
            new = self._vbase[index] < 0
            self._vbase[index[new]] = ids[new]
        return ids

    def faces(
        self, kind: str, index, faces, *, tile: str | None = None, closed: bool = False
    ) -> None:
        """Add tiles made from base elements of ``kind`` (one per entry of ``index``).

        ``faces`` is an ``(m, k)`` id array or a ``(counts, flat)`` pair; ``tile`` names the
        tile family (default ``kind``), ``closed`` marks partial boundary tiles that were
        closed through the boundary (tile type prefixed ``boundary-``).
        """
        index = np.asarray(index, dtype=np.int64).ravel()
        if isinstance(faces, tuple):
            counts, flat = (np.asarray(a, dtype=np.int64).ravel() for a in faces)
        else:
            arr = np.asarray(faces, dtype=np.int64)
            if arr.ndim != 2:
                raise ValueError("faces must be (m, k) or (counts, flat)")
            counts, flat = np.full(len(arr), arr.shape[1], dtype=np.int64), arr.ravel()
        if len(counts) != len(index):
            raise ValueError("one tile per source index expected")
        if np.any(counts < 3):
            raise ValueError(f"{self.operator}: internal error, a {kind} tile with < 3 corners")
        prefix = BOUNDARY_TILE_PREFIX if closed else ""
        self._f.append((counts, flat, KIND_CODE[kind], index, prefix + (tile or kind)))

    def omit(self, what: str, count: int) -> None:
        """Record partial tiles left out under the 'complete' policy (goes to metadata)."""
        if count:
            self.omitted[what] = self.omitted.get(what, 0) + int(count)

    def points(self) -> np.ndarray:
        """All vertex positions added so far, in id order."""
        return np.concatenate([g[0] for g in self._v])

    def finish(
        self, *, name: str | None, metadata: dict, attributes: Mapping | None = None
    ) -> PolyMesh:
        """The pattern mesh; raises PatternError if it is empty, invalid or falls apart.

        ``attributes`` are extra per-vertex arrays (in id order) stored as vertex attributes.
        """
        topo = self.topo
        if not self._f:
            raise PatternError(
                f"{self.operator} makes no complete tile from this base mesh "
                f"(too few interior elements); {CLOSE_HINT}"
            )
        P = np.concatenate([g[0] for g in self._v])
        vk = np.concatenate([g[1] for g in self._v])
        vi = np.concatenate([g[2] for g in self._v])
        counts = np.concatenate([g[0] for g in self._f])
        flat = np.concatenate([g[1] for g in self._f])
        fk = np.concatenate([np.full(len(g[0]), g[2], dtype=np.int8) for g in self._f])
        fi = np.concatenate([g[3] for g in self._f])
        tiles = []
        for c, _, _, _, family in self._f:
            degs, inv = np.unique(c, return_inverse=True)
            names = np.array([tile_type_name(family, d) for d in degs.tolist()])
            tiles.append(names[np.asarray(inv).ravel()])
        tiles = np.concatenate(tiles)  # numpy str array, width of the longest name
        used = np.zeros(self._nv, dtype=bool)
        used[flat] = True
        remap = np.full(self._nv, -1, dtype=np.int64)
        remap[used] = np.arange(int(used.sum()))
        meta = dict(metadata)
        if self.omitted:
            meta["omitted_partial_tiles"] = dict(self.omitted)
        mesh = PolyMesh(
            P[used],
            face_counts=counts,
            face_indices=remap[flat],
            vertex_data={
                SOURCE_KIND: vk[used],
                SOURCE_INDEX: vi[used],
                **{k: np.asarray(v)[used] for k, v in (attributes or {}).items()},
            },
            face_data={SOURCE_KIND: fk, SOURCE_INDEX: fi, TILE_TYPE: tiles},
            name=name,
            metadata=meta,
        )
        report = mesh.validate()
        if "non-manifold-vertex" in report:
            mesh, n_split = split_pinched_vertices(mesh)
            mesh.metadata["pinched_vertices_split"] = n_split
            report = mesh.validate()
        if not report.ok:
            hint = f"; {CLOSE_HINT}" if self.omitted else ""
            raise PatternError(
                f"{self.operator} would give an invalid mesh ({report.summary()}){hint}"
            )
        if topo.n_components == 1 and mesh.n_components > 1:
            raise PatternError(
                f"{self.operator} with complete tiles only would split this base into "
                f"{mesh.n_components} pieces (tiles that touch the rest only at a corner); "
                f"{CLOSE_HINT}"
            )
        return mesh


def split_pinched_vertices(mesh: PolyMesh) -> tuple[PolyMesh, int]:
    """Give every fan of a pinched (non-manifold) vertex its own copy of the vertex.

    Complete-tiles-only patterns can touch at a single point: e.g. ambo on an open tri
    patch, where an interior base edge joins two boundary vertices, leaves two face
    tiles meeting only at that edge's midpoint. The copies share position and
    provenance tags. Returns the new mesh and the number of vertices split.
    """
    H = mesh.n_corners
    tp = mesh.twin[mesh.prev_corner]
    ok = tp >= 0
    G = sp.coo_matrix((np.ones(int(ok.sum())), (np.flatnonzero(ok), tp[ok])), shape=(H, H))
    _, lab = connected_components(G, directed=False)
    key = mesh.face_indices * H + lab
    uniq, inv = np.unique(key, return_inverse=True)
    src = uniq // H
    n_split = int(len(src) - len(np.unique(src)))
    return mesh.copy(
        vertices=mesh.vertices[src],
        face_indices=np.asarray(inv).ravel(),
        vertex_data={k: v[src] for k, v in mesh.vertex_data.items()},
    ), n_split


def _attribute(base: PolyMesh, name: str) -> np.ndarray:
    """A float vertex attribute of ``base`` as an (n, d <= 3) array, or a PatternError."""
    if name not in base.vertex_data:
        have = ", ".join(sorted(base.vertex_data)) or "none"
        raise PatternError(f"the base mesh has no vertex attribute {name!r} (it has: {have})")
    A = np.asarray(base.vertex_data[name])
    if A.dtype.kind != "f" or A.ndim > 2 or (A.ndim == 2 and not 1 <= A.shape[1] <= 3):
        raise PatternError(
            f"vertex attribute {name!r} must be float with at most 3 components "
            f"to be carried over, got {A.dtype} {A.shape}"
        )
    return A.reshape(len(A), -1).astype(float)


# ------------------------------------------------------------------ operator base
class Operator:
    """Base class of the built-in pattern operators.

    Subclasses set the class attributes and implement :meth:`build`.
    ``Operator(**defaults)`` fixes option defaults; :meth:`apply` takes the
    same options per call.
    """

    name: str = ""
    letter: str = ""
    aliases: tuple[str, ...] = ()
    description: str = ""
    produces: dict[str, str] = {}
    chiral: bool = False
    #: geometric options this operator accepts
    option_names: tuple[str, ...] = ()

    def __init__(self, **defaults: Any):
        self._check(defaults)
        self.defaults = defaults

    def _check(self, options: Mapping) -> None:
        unknown = sorted(set(options) - set(self.option_names))
        if unknown:
            accepted = ", ".join(self.option_names) or "none"
            raise PatternError(
                f"{self.name} has no option {', '.join(unknown)} (options: {accepted})"
            )

    def apply(
        self,
        base: PolyMesh,
        *,
        boundary: str = "complete",
        hand: str = "right",
        base_kind: str | None = None,
        attributes: Sequence[str] = (),
        **options: Any,
    ) -> PolyMesh:
        """Apply the operator to ``base`` (see :func:`polypat.patterns.generate`).

        ``attributes`` names float vertex attributes of ``base`` (up to 3 components, e.g.
        ``polypat:uv``) to carry over: each is placed by the same rules in its own space, as
        if the operator ran on a copy of the base whose vertices are the attribute values.
        """
        if boundary not in BOUNDARIES:
            raise PatternError(f"boundary must be 'complete' or 'close', got {boundary!r}")
        if hand not in HANDS:
            raise PatternError(f"hand must be 'right' or 'left', got {hand!r}")
        self._check(options)
        opts = {**self.defaults, **options}
        topo = Topology(base)
        kind = base_kind or kind_of(base)
        args = dict(boundary=boundary, hand=hand, kind=kind, **opts)
        builder = PatternBuilder(topo, self.name)
        used = self.build(topo, builder, **args) or {}
        carried = {}
        for name in attributes:
            A = _attribute(base, name)
            P = np.zeros((topo.nV, 3))
            P[:, : A.shape[1]] = A
            twin = PatternBuilder(topo.with_points(P), self.name)
            self.build(twin.topo, twin, **args)
            carried[name] = twin.points()[:, : A.shape[1]].reshape(
                (-1,) + base.vertex_data[name].shape[1:]
            )
        meta = {"operator": self.name, "base_kind": kind, "options": used, "boundary": boundary}
        if self.chiral:
            meta["hand"] = hand
        p = self.produces.get(kind) if kind else None
        if p:
            meta["pattern"] = p
        return builder.finish(
            name=f"{base.name or 'base'}_{self.name}", metadata=meta, attributes=carried
        )

    def build(
        self,
        topo: Topology,
        b: PatternBuilder,
        *,
        boundary: str,
        hand: str,
        kind: str | None,
        **options,
    ) -> dict | None:  # pragma: no cover - abstract
        raise NotImplementedError

    @classmethod
    def descriptor(cls) -> PatternDescriptor:
        names = tuple(a for a in (cls.letter, *cls.aliases) if a)
        return PatternDescriptor(
            name=cls.name,
            description=cls.description,
            factory=cls,
            aliases=names,
            produces=dict(cls.produces),
            chiral=cls.chiral,
        )


# ------------------------------------------------------------------ shared pieces
def element_vertices(topo: Topology, b: PatternBuilder, *kinds: str) -> list[np.ndarray]:
    """Output vertices at every base vertex / edge midpoint / face centroid, as id lookups."""
    points = {
        "vertex": lambda: topo.V,
        "edge": lambda: topo.midpoints,
        "face": lambda: topo.centroids,
    }
    sizes = {"vertex": topo.nV, "edge": topo.nE, "face": topo.nF}
    return [b.vertices(k, np.arange(sizes[k]), points[k]()) for k in kinds]


def vertex_tiles(
    topo: Topology,
    b: PatternBuilder,
    per_halfedge: list[np.ndarray],
    boundary: str,
    *,
    closing: Callable | None = None,
    min_faces: int = 1,
    chord: bool = False,
) -> None:
    """A fan tile per interior vertex; with ``boundary='close'`` also per boundary vertex.

    The closed tile of boundary vertex ``v`` is its fan, then the ids ``before`` (e.g. the
    point on the incoming boundary edge), ``v`` itself, then ``after``, where
    ``closing(first, incoming) -> (before, after)`` gets the fan's outgoing and incoming
    boundary halfedges. Boundary vertices in fewer than ``min_faces`` faces get no tile.
    With ``chord``, ``v`` is a corner only where the base boundary turns convexly there
    (corner angles summing to less than pi); elsewhere the tile closes with a straight
    chord, so it stays convex (and is the complete regular tile where ``v`` has all its
    edges, as for ambo / truncate on a hex patch).
    """
    verts, counts, flat = fan_cycles(topo, per_halfedge, topo.v_interior)
    if len(verts):
        b.faces("vertex", verts, (counts, flat))
    bv = np.flatnonzero(topo.v_boundary)
    if boundary == "complete":
        b.omit("vertex", len(bv))
        return
    sel = topo.v_boundary & (topo.v_nfaces >= min_faces)
    sv = np.flatnonzero(sel)
    if not len(sv):
        return
    first, incoming = topo.fan[topo.fan_off[sv]], topo.v_incoming[sv]
    before, after = closing(first, incoming) if closing else ([], [])
    Vb = b.base_boundary_vertices()
    corner = sv[topo.v_angle_sum[sv] < np.pi - 1e-9] if chord else sv
    extra = [(sv, ids) for ids in before] + [(corner, Vb[corner])] + [(sv, ids) for ids in after]
    verts, counts, flat = fan_cycles(topo, per_halfedge, sel, extra)
    b.faces("vertex", verts, (counts, flat), closed=True)


def interior_edge_quads(
    topo: Topology, b: PatternBuilder, at_w: np.ndarray, at_v: np.ndarray
) -> None:
    """A quad per interior edge between the two face tiles beside it.

    ``at_v[h]`` / ``at_w[h]`` are the ids of the points of ``h``'s face tile near the
    origin / target of halfedge ``h``; the edge (c, t) gets
    (at_w[t], at_v[t], at_w[c], at_v[c]).
    """
    eh = topo.mesh.edge_halfedges
    ie = np.flatnonzero(topo.e_interior)
    c, t = eh[ie, 0], eh[ie, 1]
    if len(ie):
        b.faces("edge", ie, np.stack([at_w[t], at_v[t], at_w[c], at_v[c]], axis=1))


def boundary_edge_tiles(
    topo: Topology,
    b: PatternBuilder,
    boundary: str,
    near_w: np.ndarray,
    near_v: np.ndarray | None = None,
) -> None:
    """With ``boundary='close'``, close each boundary edge's partial tile through the edge.

    For the boundary halfedge ``c`` (v -> w) the tile is (v, w, near_w[c], near_v[c]), a
    triangle without ``near_v``. With ``'complete'`` the partial tiles are only counted.
    """
    be = np.flatnonzero(~topo.e_interior)
    if boundary == "complete":
        b.omit("edge", len(be))
        return
    if not len(be):
        return
    cb = topo.mesh.edge_halfedges[be, 0]
    Vb = b.base_boundary_vertices()
    cols = [Vb[topo.orig[cb]], Vb[topo.tgt[cb]], near_w[cb]]
    if near_v is not None:
        cols.append(near_v[cb])
    b.faces("edge", be, np.stack(cols, axis=1), closed=True)

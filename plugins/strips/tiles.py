"""Generator ``tiles``: strip decompositions built from the provenance tags.

Pattern operators tag every face with the base element it came from
(:mod:`polypat.provenance`). Two constructions follow the base structure
instead of growing straight strips greedily:

*rings*
    Patterns made only of corner or flag tiles (the duals ``(3,4,6,4)*``
    = ortho and ``(4,6,12)*`` = meta): the tiles of one base face all share
    the face-centre vertex and form a closed ring around it; each ring is one
    (closed) strip.
*rows*
    Patterns with one face tile per base face of even degree (``(4,6,12)`` =
    bevel, ``(3^4,6)`` = snub, ...): a straight strip of base faces becomes a
    strip of the face tiles and the edge/corner tiles between consecutive ones
    (the tiles of the crossed base edge). The base strips run in parallel (a
    direction is transported combinatorially from face to face, so this works
    on a torus too). What is left between two rows (vertex and edge tiles along
    the zigzag of base edges) falls apart into dual paths, which are strips as
    they are; a left-over component that is not a path is peeled into induced
    paths greedily.

*axes*
    Patterns with only even faces (no provenance needed): every face gets a
    pair of opposite edges, forced from the seed face's over the mesh; strips
    run through them (the diagonal families of (4,8,8) on a bent or twisted
    base).

The result is returned only when it is a valid decomposition; the caller
compares it with the straight families (``info['isolated']`` counts interior
one-face strips).
"""

from __future__ import annotations

import heapq
from collections import deque

import numpy as np

from polypat import provenance
from polypat.errors import ConfigError
from polypat.strips import NoDecomposition, StripDecomposition, check

from .walk import central_face

_FACE, _EDGE, _CORNER, _FLAG, _VERTEX = (
    provenance.KIND_CODE[k] for k in ("face", "edge", "corner", "flag", "vertex")
)


class _Topo:
    def __init__(self, mesh):
        self.mesh = mesh
        tw = mesh.twin
        self.nb = np.where(tw >= 0, mesh.corner_face[np.maximum(tw, 0)], -1)
        self.off = mesh.face_offsets
        self.deg = mesh.face_counts
        self.adj = [set() for _ in range(mesh.n_faces)]
        for a, b in mesh.face_adjacency:
            if a != b:
                self.adj[int(a)].add(int(b))
                self.adj[int(b)].add(int(a))
        bv = mesh.boundary_vertex_mask
        self.touches_boundary = (
            np.bincount(
                mesh.corner_face,
                weights=bv[mesh.face_indices].astype(float),
                minlength=mesh.n_faces,
            )
            > 0
        )

    def corner_nb(self, f, k):
        f = int(f)
        return int(self.nb[self.off[f] + int(k) % int(self.deg[f])])


def order_path(adj, faces):
    """Order ``faces`` along the path or cycle their induced dual graph forms; None if it is neither."""
    S = set(int(f) for f in faces)
    if len(S) == 1:
        return [next(iter(S))], False
    d = {f: len(adj[f] & S) for f in S}
    if max(d.values()) > 2 or min(d.values()) == 0:
        return None
    ends = [f for f in S if d[f] == 1]
    if len(ends) not in (0, 2):
        return None
    start = min(ends) if ends else min(S)
    out, prev, cur = [start], -1, start
    while True:
        nxt = [g for g in adj[cur] & S if g != prev and g != start]
        if not nxt:
            break
        prev, cur = cur, nxt[0]
        out.append(cur)
    if len(out) != len(S):
        return None
    return out, not ends


def _peel(adj, faces, touches_boundary):
    """Cover a connected face set with induced dual paths, greedily from low-degree faces.

    Each path starts at the face left with the fewest neighbours left (interior faces after boundary
    ones, then the lowest index) and grows to the candidate with the fewest; the counts are kept
    up to date as faces are taken, and the starts come from a heap (stale entries skipped).
    """
    S = set(int(f) for f in faces)
    left = {f: len(adj[f] & S) for f in S}  # neighbours still in S
    heap = [(n, not touches_boundary[f], f) for f, n in left.items()]
    heapq.heapify(heap)

    def take(g):
        S.discard(g)
        for h in adj[g]:
            if h in S:
                left[h] -= 1
                heapq.heappush(heap, (left[h], not touches_boundary[h], h))

    strips = []
    while S:
        n, _, start = heapq.heappop(heap)
        if start not in S or n != left[start]:
            continue
        path, mark = [start], {start}
        take(start)
        while True:
            cur = path[-1]
            # a candidate may touch the strip only at the current end (induced path)
            cand = [g for g in adj[cur] & S if not any(h in mark and h != cur for h in adj[g])]
            if not cand:
                break
            g = min(cand, key=lambda g: (left[g], g))
            path.append(g)
            mark.add(g)
            take(g)
        strips.append(path)
    return strips


def _finish(mesh, topo, strips, closed, method, info):
    S = set().union(*[set(map(int, s)) for s in strips]) if strips else set()
    rest = [f for f in range(mesh.n_faces) if f not in S]
    restset = set(rest)
    seen = set()
    for f in rest:
        if f in seen:
            continue
        comp, q = [], deque([f])
        seen.add(f)
        while q:
            g = q.popleft()
            comp.append(g)
            for h in topo.adj[g]:
                if h in restset and h not in seen:
                    seen.add(h)
                    q.append(h)
        o = order_path(topo.adj, comp)
        if o is not None:
            strips.append(o[0])
            closed.append(o[1])
        else:
            for p in _peel(topo.adj, comp, topo.touches_boundary):
                strips.append(p)
                closed.append(False)
    iso = [int(s[0]) for s in strips if len(s) == 1 and not topo.touches_boundary[s[0]]]
    meta = dict(info)
    meta.update(
        {"isolated": len(iso), "isolated_example": iso[0] if iso else None, "interior_ends": 0}
    )
    if iso:
        meta["reason"] = (
            f"{len(iso)} interior faces can only form one-face strips (e.g. face {iso[0]})"
        )
    dec = StripDecomposition(
        strips, np.asarray(closed, bool), mesh.n_faces, method=method, info=meta
    )
    return dec if check(mesh, dec).valid else None


def rings(mesh, topo=None):
    """Rings of corner/flag tiles around each base face centre, or None when the pattern has other tiles."""
    src, vsrc = provenance.source(mesh.face_data), provenance.source(mesh.vertex_data)
    if src is None or vsrc is None or not np.isin(src[0], (_CORNER, _FLAG)).all():
        return None
    topo = topo or _Topo(mesh)
    centre = vsrc[0][mesh.face_indices] == _FACE
    cnt = np.bincount(mesh.corner_face, weights=centre.astype(float), minlength=mesh.n_faces)
    if not (cnt == 1).all():
        return None
    key = np.zeros(mesh.n_faces, np.int64)
    key[mesh.corner_face[centre]] = mesh.face_indices[centre]
    strips, closed = [], []
    order = np.argsort(key, kind="stable")
    bounds = np.flatnonzero(np.diff(key[order])) + 1
    for group in np.split(order, bounds):
        o = order_path(topo.adj, group)
        if o is None:
            return None
        strips.append(o[0])
        closed.append(o[1])
    return _finish(mesh, topo, strips, closed, "tiles", {"construction": "rings"})


def _step(topo, kind, F, k):
    """From face tile F through its corner k: (connector faces, next face tile G, G's entry corner) or None."""
    X = topo.corner_nb(F, k)
    if X < 0 or kind[X] not in (_EDGE, _CORNER):
        return None
    path = [X]
    G = [g for g in topo.adj[X] if g != F and kind[g] == _FACE]
    if not G:
        Y = [g for g in topo.adj[X] if g != F and kind[g] == kind[X]]
        if len(Y) != 1:
            return None
        path.append(Y[0])
        G = [g for g in topo.adj[Y[0]] if g != X and kind[g] == _FACE and g != F]
    if len(G) != 1:
        return None
    G = G[0]
    o, n = int(topo.off[G]), int(topo.deg[G])
    entry = [j for j in range(n) if int(topo.nb[o + j]) == path[-1]]
    if len(entry) != 1:
        return None
    return path, G, entry[0]


def _trace(mesh, order, direction, step, adj):
    """Strips through the faces in ``order``: each unowned face with a ``direction(f)`` (an exit corner)
    walks both ways; ``step(f, k)`` gives (connector faces, next face, its entry corner) or None.

    A walk stops before a face that would touch its strip other than at the current end (the strip
    stays an induced dual path); only the start face may be touched, by the last face of a loop.
    """
    deg = mesh.face_counts
    owner = np.full(mesh.n_faces, -1, np.int64)  # -2: the strip being traced
    strips, closed = [], []

    def touches(faces, prev, start):
        """Do ``faces`` (following ``prev``) touch the strip anywhere but at their predecessor / ``start``?"""
        for f in faces:
            if any(owner[h] == -2 and h != prev and h != start for h in adj[f]):
                return True
            prev = f
        return False

    def walk(F, k, start, may_close):
        out, prev, cl = [], F, False
        tol = start if may_close else -1  # with may_close=False the start face is an obstacle too
        while True:
            st = step(F, k)
            if st is None:
                break
            path, G, j = st
            if (
                may_close
                and G == start
                and len(out) >= 2
                and all(owner[p] == -1 for p in path)
                and not touches(path, prev, start)
            ):
                owner[path] = -2
                out, cl = out + path, True
                break
            new = path + [G]
            if (
                owner[G] != -1
                or any(owner[p] != -1 for p in path)
                or len(set(new)) < len(new)
                or touches(new, prev, tol)
            ):
                break
            owner[new] = -2
            out += new
            prev = G
            F, k = G, j + int(deg[G]) // 2
        # past its first face, only a loop's last face may touch the start face (induced dual path)
        cut = next(
            (
                i
                for i, f in enumerate(out)
                if i > 0 and start in adj[f] and not (cl and i == len(out) - 1)
            ),
            None,
        )
        if cut is not None:
            owner[out[cut:]] = -1
            out, cl = out[:cut], False
        return out, cl

    for F in order:
        k = direction(F)
        if owner[F] != -1 or k is None:
            continue
        owner[F] = -2
        fwd, cl = walk(F, k, F, True)
        bwd = []
        if not cl:  # a loop through F from behind only if F has no forward neighbour yet
            bwd, cl = walk(F, k + int(deg[F]) // 2, F, not fwd)
        s = bwd[::-1] + [F] + fwd
        owner[s] = len(strips)
        strips.append(s)
        closed.append(cl)
    return strips, closed


def rows(mesh, seed_face=None, family=0, topo=None):
    """Rows of face tiles along straight base strips (family ``family`` of the seed tile), or None."""
    src = provenance.source(mesh.face_data)
    if src is None:
        return None
    kind = src[0]
    ft = np.flatnonzero(kind == _FACE)
    if len(ft) == 0 or (mesh.face_counts[ft] % 2).any() or len(np.unique(src[1][ft])) != len(ft):
        return None
    topo = topo or _Topo(mesh)
    if seed_face is None or kind[int(seed_face)] != _FACE:
        C = mesh.face_centroids
        d = np.linalg.norm(C[ft] - C[ft].mean(0), axis=1) + np.where(
            topo.touches_boundary[ft], 1e9, 0.0
        )
        seed_face = int(ft[np.argmin(d)])
    seed_face = int(seed_face)
    n0 = int(topo.deg[seed_face])
    if not (0 <= int(family) < n0 // 2):
        raise ConfigError(
            f"strip family {family} does not exist; the seed tile has {n0 // 2} families"
        )
    # transport the row direction (a corner of each face tile) over the face tiles
    direc = {seed_face: int(family)}
    q = deque([seed_face])
    while q:
        F = q.popleft()
        n = int(topo.deg[F])
        for a in range(n):
            st = _step(topo, kind, F, direc[F] + a)
            if st is None or st[1] in direc:
                continue
            G, j = st[1], st[2]
            m = int(topo.deg[G])
            direc[G] = (j + m // 2 - a) % m
            q.append(G)
    order = [seed_face] + [int(f) for f in ft if int(f) != seed_face]
    strips, closed = _trace(mesh, order, direc.get, lambda F, k: _step(topo, kind, F, k), topo.adj)
    return _finish(
        mesh,
        topo,
        strips,
        closed,
        "tiles",
        {"construction": "rows", "seed_face": seed_face, "family": int(family)},
    )


def axes(mesh, seed_face=None, family=0, topo=None):
    """Straight strips of a pattern with only even faces, found combinatorially (no geometry), or None.

    Every face gets an *axis* (a pair of opposite edges, the strip passes through
    them). Axes are forced from the seed's: an edge on a face's axis is on its
    neighbour's axis too, and an edge off the axis of a face is off the axis of
    a neighbouring quad (which then has its other pair). This reaches every face
    of e.g. (4,8,8) from one square (the diagonal families) however the base is
    bent or twisted, where the geometric greedy of :mod:`.walk` loses its way.
    """
    deg = mesh.face_counts
    if (deg % 2).any():
        return None
    topo = topo or _Topo(mesh)
    if seed_face is None:
        seed_face = central_face(mesh)
    seed_face = int(seed_face)
    if not (0 <= int(family) < int(deg[seed_face]) // 2):
        raise ConfigError(
            f"strip family {family} does not exist; the seed face has {int(deg[seed_face]) // 2}"
        )
    tw, pos, cf = mesh.twin, mesh.corner_position, mesh.corner_face
    axis = np.full(mesh.n_faces, -1, np.int64)
    axis[seed_face] = int(family)
    q = deque([seed_face])
    while q:
        f = q.popleft()
        n, o = int(deg[f]), int(topo.off[f])
        for k in range(n):
            t = int(tw[o + k])
            if t < 0:
                continue
            g, j, m = int(cf[t]), int(pos[t]), int(deg[int(cf[t])])
            on = k % (n // 2) == axis[f]
            if on:
                want = j % (m // 2)
            elif m == 4:
                want = (j + 1) % 2
            else:
                continue
            if axis[g] < 0:
                axis[g] = want
                q.append(g)

    def step(f, k):
        t = int(tw[int(topo.off[f]) + k % int(deg[f])])
        if t < 0:
            return None
        g, j = int(cf[t]), int(pos[t])
        return ([], g, j) if axis[g] == j % (int(deg[g]) // 2) else None

    strips, closed = _trace(
        mesh,
        [seed_face, *range(mesh.n_faces)],
        lambda f: int(axis[f]) if axis[f] >= 0 else None,
        step,
        topo.adj,
    )
    return _finish(
        mesh,
        topo,
        strips,
        closed,
        "tiles",
        {
            "construction": "axes",
            "seed_face": seed_face,
            "family": int(family),
            "unforced": int((axis < 0).sum()),
        },
    )


def _score(dec):
    return (int(dec.info.get("isolated", 0)), int((dec.strip_lengths() == 1).sum()), dec.n_strips)


def candidates(mesh, seed_face=None):
    """Every construction that applies to ``mesh`` (rings, the axis and the row families)."""
    topo = _Topo(mesh)
    out = []
    r = rings(mesh, topo)
    if r is not None:
        out.append(r)
    if not (mesh.face_counts % 2).any():
        f = (
            central_face(mesh) if seed_face is None else int(seed_face)
        )  # each family on its own: one may fail
        out += [
            d
            for d in (axes(mesh, f, k, topo) for k in range(int(mesh.face_counts[f]) // 2))
            if d is not None
        ]
    src = provenance.source(mesh.face_data)
    if src is not None and (src[0] == _FACE).any():
        first = rows(mesh, seed_face, 0, topo)
        if first is not None:
            out.append(first)
            n = int(mesh.face_counts[first.info["seed_face"]])
            for k in range(1, n // 2):
                d = rows(mesh, first.info["seed_face"], k, topo)
                if d is not None:
                    out.append(d)
    return out


def best(mesh, seed_face=None):
    """The provenance decomposition with the fewest interior one-face strips, or None."""
    c = candidates(mesh, seed_face)
    return min(c, key=_score) if c else None


class TileStrips:
    """Strips from the provenance tags (rings of corner tiles, rows of face tiles) or forced axes."""

    def candidates(self, mesh, seed_face=None):
        return candidates(mesh, seed_face)

    def decompose(self, mesh, *, seed_face=None, family=None, **_ignored):
        if family is not None:
            d = rows(mesh, seed_face, int(family))
        else:
            d = best(mesh, seed_face)
        if d is None:
            raise NoDecomposition(
                "the tiles generator needs provenance tags of a ring (corner/flag tiles) "
                "or row (one even face tile per base face) pattern"
            )
        return d

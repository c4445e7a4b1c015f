"""Growing straight strips face by face, and filling in the parallel family.

A strip enters a face of even degree n through edge i and leaves through the
opposite edge i + n/2; a face of odd degree (a triangle, a pentagon at a
singularity) has no opposite edge and is left through whichever of the two
near-opposite edges continues the strip's axis best. If the straight exit is
blocked (the boundary, another strip, or a face that would make the strip
touch itself), an even face may bend to a near-opposite edge that keeps the
axis within 60 degrees; otherwise the strip ends there. Singularities therefore
bend or end strips, they never make the generator fail.

A strip grows forward from its seed face, then backward. It is a loop when a
walk comes back into the seed: the forward walk from any side, the backward
walk only while the seed has no forward neighbour (the seed then ends the
loop). Otherwise the seed is an obstacle like every other face of the strip,
so a strip coming round a tube stops before it touches itself.

The family: after a strip is made, every uncovered face next to it is queued
with the strip's local direction there, so the next strips run parallel; a
``field`` (per-face unit vectors, sign-free) overrides the queued direction
(the canonical generator passes the reference surface's ruling directions).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from polypat import provenance
from polypat.errors import ConfigError
from polypat.strips import StripDecomposition


def _unit(x):
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.where(n > 1e-300, n, 1.0)


class StripGrower:
    """Straight-strip growth on one mesh (topology and geometry precomputed once)."""

    def __init__(self, mesh):
        self.mesh = mesh
        self.C = mesh.face_centroids
        P = mesh.vertices
        self.M = 0.5 * (
            P[mesh.halfedge_origin] + P[mesh.halfedge_target]
        )  # edge midpoint per corner
        tw = mesh.twin
        self.nb = np.where(
            tw >= 0, mesh.corner_face[np.maximum(tw, 0)], -1
        )  # face across each corner's edge
        # dual step direction of each corner: towards the neighbour's centroid (the edge midpoint on the boundary)
        own = self.C[mesh.corner_face]
        tgt = np.where((self.nb >= 0)[:, None], self.C[np.maximum(self.nb, 0)], self.M)
        self.D = _unit(tgt - own)
        self.off = mesh.face_offsets
        self.deg = mesh.face_counts
        self.pos = mesh.corner_position
        self.twin = tw
        bv = mesh.boundary_vertex_mask
        self.touches_boundary = (
            np.bincount(
                mesh.corner_face,
                weights=bv[mesh.face_indices].astype(float),
                minlength=mesh.n_faces,
            )
            > 0
        )

    # ------------------------------------------------------------- one strip
    def _corners(self, f):
        return np.arange(self.off[f], self.off[f + 1])

    def _blocked(self, g, owner, mark, cur, start=-1):
        """Can face ``g`` join the strip being grown (``mark``) after face ``cur``?

        Touching the strip's start face is tolerated here (a loop closing up);
        :meth:`grow` cuts the strip where that touch does not close the loop.
        """
        if g < 0 or owner[g] >= 0 or mark[g]:
            return True
        nbs = self.nb[self._corners(g)]
        nbs = nbs[nbs >= 0]
        return bool(np.any(mark[nbs] & (nbs != cur) & (nbs != start)))

    def _choose_exit(self, g, entry, axis, owner, mark, start=-1):
        n, p, o = int(self.deg[g]), int(self.pos[entry]), int(self.off[g])
        if n % 2 == 0:
            tiers = [[n // 2], [n // 2 - 1, n // 2 + 1]]
        else:
            tiers = [[(n - 1) // 2, (n + 1) // 2]]
        for t, tier in enumerate(tiers):
            best, best_dot = -1, -np.inf
            for k in tier:
                c = o + (p + k) % n
                h = self.nb[c]
                if h < 0 or (self._blocked(h, owner, mark, g, start) and h != start):
                    continue
                dot = float(np.dot(self.D[c], axis))
                if (t > 0 and dot < 0.5) or dot < 0.3:
                    continue
                if dot > best_dot:
                    best, best_dot = c, dot
            if best >= 0:
                return best
            if t == 0 and n % 2 == 0:
                # the straight exit exists but is taken: bending is allowed only at an odd neighbour-free side
                c = o + (p + n // 2) % n
                if self.nb[c] < 0:
                    return -1
        return -1

    def _walk(self, f0, exit_corner, owner, mark, start_face, d_walk, may_close=True):
        """Walk from ``f0`` out through ``exit_corner``; returns (faces after ``f0``, closed).

        ``closed``: the walk came back into ``start_face`` (its last face is adjacent
        to it). With ``may_close=False`` (the start face already has its other strip
        neighbour) the start face is an obstacle like any other strip face: the walk
        neither re-enters it nor enters a face touching it.
        """
        faces, closed = [], False
        start = start_face if may_close else -1
        hist, cur, c = [f0], f0, exit_corner
        while c >= 0:
            g = int(self.nb[c])
            if may_close and g == start_face and len(faces) >= 2:
                closed = True
                break
            if self._blocked(g, owner, mark, cur, start):
                break
            mark[g] = True
            faces.append(g)
            back = hist[-4] if len(hist) >= 4 else hist[0]
            # the strip axis: recent centroids, blended with the seed direction near the seed
            w = 1.0 / (1.0 + len(hist) / 4.0)
            axis = _unit((1 - w) * _unit(self.C[g] - self.C[back]) + w * d_walk)
            entry = int(self.twin[c])
            hist.append(g)
            cur = g
            c = self._choose_exit(g, entry, axis, owner, mark, start)
        # a face touching the start face must be the loop's last one (induced dual path)
        touch = [
            k for k, f in enumerate(faces) if k > 0 and start_face in self.nb[self._corners(f)]
        ]
        cut = next((k for k in touch if not (closed and k == len(faces) - 1)), None)
        if cut is not None:
            for f in faces[cut:]:
                mark[f] = False
            faces, closed = faces[:cut], False
        return faces, closed

    def grow(self, f0, direction, owner):
        """One strip through face ``f0`` along ``direction``; returns (faces in order, closed)."""
        d = _unit(np.asarray(direction, dtype=float))
        cs = self._corners(f0)
        dots = np.einsum("ij,j->i", self.D[cs], d)
        order = np.argsort(-dots)
        mark = np.zeros(self.mesh.n_faces, dtype=bool)
        mark[f0] = True
        n = int(self.deg[f0])
        free = [
            int(cs[i]) for i in order if not self._blocked(int(self.nb[cs[i]]), owner, mark, f0)
        ]
        cand = [c for c in free if float(np.dot(self.D[c], d)) > 0.3] or [int(cs[order[0]])]
        # an even face keeps its straight axis even where that is blocked (e.g. cut by the boundary)
        fwd_c = int(cs[order[0]]) if n % 2 == 0 else cand[0]
        if n % 2 == 0:
            bwd_c = int(self.off[f0] + (self.pos[fwd_c] + n // 2) % n)
        else:
            rest = [c for c in free if c != fwd_c and float(np.dot(self.D[c], d)) < 0]
            bwd_c = max(rest, key=lambda c: float(np.dot(self.D[c], -d))) if rest else -1
        fwd, closed = self._walk(f0, fwd_c, owner, mark, f0, d)
        bwd = []
        if not closed and bwd_c >= 0:
            # the backward walk may close a loop through f0 only if f0 has no forward neighbour yet
            # (the loop is then bwd[-1] ... bwd[0], f0); otherwise it must stop short of touching f0
            bwd, closed = self._walk(f0, bwd_c, owner, mark, f0, -d, may_close=not fwd)
        return np.asarray(bwd[::-1] + [f0] + fwd, dtype=np.int64), closed

    # ------------------------------------------------------------- a family
    def family(self, seed_face, direction, *, field=None, method="straight", info=None):
        """The parallel family of straight strips started at ``seed_face``."""
        mesh = self.mesh
        F = mesh.n_faces
        if not (0 <= int(seed_face) < F):
            raise ConfigError(f"seed face {seed_face} is out of range (the mesh has {F} faces)")
        owner = np.full(F, -1, dtype=np.int64)
        strips, closed = [], []
        d0 = _unit(np.asarray(direction, float))
        primary = int(self.deg[int(seed_face)])
        # phase 1 builds the strips of the seed's tile degree (searching through the other faces),
        # phase 2 the strips of the remaining faces, which then run between the phase-1 strips
        deferred: deque = deque()
        for phase in (1, 2):
            queue = deque([(int(seed_face), d0)] if phase == 1 else deferred)
            deferred, expanded = deque(), np.zeros(F, dtype=bool)
            remaining = iter(np.arange(F))
            while True:
                while queue:
                    f, d = queue.popleft()
                    if owner[f] >= 0:
                        continue
                    if phase == 1 and self.deg[f] != primary:
                        deferred.append((f, d))
                        if not expanded[f]:
                            expanded[f] = True
                            queue.extend(
                                (int(h), d)
                                for h in self.nb[self._corners(f)]
                                if h >= 0 and owner[h] < 0
                            )
                        continue
                    if field is not None:
                        fd = field[f]
                        d = fd if np.dot(fd, d) >= 0 else -fd
                    faces, cl = self.grow(f, d, owner)
                    owner[faces] = len(strips)
                    strips.append(faces)
                    closed.append(cl)
                    tang = (
                        _unit(np.gradient(self.C[faces], axis=0)) if len(faces) > 1 else d[None, :]
                    )
                    for s_, t in zip(faces, tang):
                        for h in self.nb[self._corners(s_)]:
                            if h >= 0 and owner[h] < 0:
                                queue.append((int(h), t))
                nxt = next(
                    (
                        int(f)
                        for f in remaining
                        if owner[f] < 0
                        and (phase == 2 or self.deg[f] == primary)
                        and not expanded[f]
                    ),
                    None,
                )
                if nxt is None:
                    break
                queue.append((nxt, d0))
        lens = np.array([len(s) for s in strips])
        iso = [
            int(s[0]) for s, L in zip(strips, lens) if L == 1 and not self.touches_boundary[s[0]]
        ]
        # strips should end only at the boundary or at a singularity (a face of a rare degree, or next to one)
        vals, cnt = np.unique(self.deg, return_counts=True)
        rare = np.isin(self.deg, vals[cnt < 0.05 * cnt.max()])
        near = rare.copy()
        adj = mesh.face_adjacency
        near[adj[rare[adj[:, 0]], 1]] = True
        near[adj[rare[adj[:, 1]], 0]] = True
        ends = [
            int(f)
            for s, cl in zip(strips, closed)
            if not cl and len(s) > 1
            for f in (s[0], s[-1])
            if not self.touches_boundary[f] and not near[f]
        ]
        meta = dict(info or {})
        meta.update(
            {
                "seed_face": int(seed_face),
                "direction": _unit(np.asarray(direction, float)).tolist(),
                "isolated": len(iso),
                "isolated_example": iso[0] if iso else None,
                "interior_ends": len(ends),
                "interior_end_example": ends[0] if ends else None,
            }
        )
        if iso:
            meta["reason"] = (
                f"{len(iso)} interior faces can only form one-face strips (e.g. face {iso[0]}, "
                f"degree {int(self.deg[iso[0]])})"
            )
        elif ends:
            meta["reason"] = (
                f"{len(ends)} strips end inside the pattern at regular faces (e.g. face {ends[0]}, "
                f"degree {int(self.deg[ends[0]])})"
            )
        return StripDecomposition(strips, np.asarray(closed, bool), F, method=method, info=meta)


def central_face(mesh) -> int:
    """An interior face near the middle of the mesh (ties to the lowest index)."""
    C = mesh.face_centroids
    d = np.linalg.norm(C - C.mean(0), axis=1)
    g = StripGrower.__new__(StripGrower)
    bv = mesh.boundary_vertex_mask
    touch = (
        np.bincount(
            mesh.corner_face, weights=bv[mesh.face_indices].astype(float), minlength=mesh.n_faces
        )
        > 0
    )
    d = d + np.where(touch, 1e9, 0.0)
    # prefer the pattern's main tile: the face tiles (provenance), else the largest common even degree
    deg = mesh.face_counts

    src = provenance.source(mesh.face_data)
    pool = deg
    if src is not None and np.any(src[0] == provenance.KIND_CODE["face"]):
        pool = deg[src[0] == provenance.KIND_CODE["face"]]
    vals, cnt = np.unique(pool, return_counts=True)
    ok = (vals % 2 == 0) & (cnt >= 0.1 * cnt.max())
    if ok.any():
        main = vals[ok].max()
        d = d + np.where(deg == main, 0.0, 1e6)
    del g
    return int(np.argmin(d))

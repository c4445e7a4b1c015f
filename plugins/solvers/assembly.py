"""Normal equations with the eliminated blocks Schur-complemented, in a fixed sparsity pattern.

Built once from the problem's residual groups; every iteration only refills values:

* kept-kept part ``A = J_K^T J_K``: per row the outer product of its kept Jacobian
  entries, scattered into the fixed CSR pattern of ``S`` by one ``np.bincount``;
* eliminated items (a face normal = one 3-vector item, a symmetry scale ``lambda`` = one
  1-vector item, ...): per item the dense ``D_i`` (bs x bs) and ``B_i`` (bs x q_i, q_i =
  kept columns the item's rows touch: its *clique*), inverted in one batched
  ``np.linalg.inv`` per eliminated block; the Schur term ``B_i^T D_i^-1 B_i`` (q_i x q_i)
  is scattered into the same pattern.

Only the upper triangle of the symmetric ``S`` is assembled (half the products and scatters),
in CSC order, which is what the Cholesky backends read; :meth:`SchurAssembly.matrix` builds
the full matrix for the backends that need it.

Requirements checked at construction (else :class:`Unsupported` and the solver falls
back to sparse matrix products): in every group the eliminated columns sit in the same
positions in all rows and cover exactly one item of one eliminated block per row.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polypat.vectors import cross3


class Unsupported(Exception):
    """The problem's structure does not fit the fast assembly."""


class _Eliminated:
    """Per eliminated block: item layout, cliques and scatter maps."""

    def __init__(self, block, nk):
        self.name = block.name
        self.bs = block.block_size
        self.base = block.offset - nk  # offset within the eliminated part
        self.size = block.size
        self.n_items = block.size // block.block_size
        self.pairs = []  # (item, kept col) for the cliques
        self.q = 0
        self.clique = None


def _inverse(M):
    """Batched inverse of (n, b, b) matrices; closed form (adjugate) for the common b = 3."""
    if M.shape[1:] != (3, 3):
        return np.linalg.inv(M)
    r0, r1, r2 = M[:, 0], M[:, 1], M[:, 2]
    c0, c1, c2 = cross3(r1, r2), cross3(r2, r0), cross3(r0, r1)
    det = np.einsum("ij,ij->i", r0, c0)
    if not np.all(np.abs(det) > 1e-300):
        return np.linalg.inv(M)  # raises LinAlgError for a singular block, as before
    return np.stack([c0, c1, c2], axis=2) / det[:, None, None]


def _upper_key(a, b, nk):
    """Key ``col * nk + row`` of the upper-triangle entry (row <= col) of the pair ``(a, b)``."""
    return np.maximum(a, b) * nk + np.minimum(a, b)


def _triple_ids(C):
    """Triple ids ``t`` (R, k/3) if every row of the column array ``C`` (-1: absent) is made of
    whole aligned triples ``3t, 3t+1, 3t+2`` in order (a vertex's coordinates), else None."""
    if C.ndim != 2 or C.shape[1] % 3 or not C.size:
        return None
    T = C[:, 0::3]
    on = T >= 0
    if not (
        np.all(C[:, 1::3] == np.where(on, T + 1, -1))
        and np.all(C[:, 2::3] == np.where(on, T + 2, -1))
        and np.all(T[on] % 3 == 0)
    ):
        return None
    return np.where(on, T // 3, -1)


class _ProductKeys:
    """Pattern entries of per-row products ``C[:, P] x C[:, Q]`` (``C`` (R, k) kept columns, -1
    where a row has fewer; ``P <= Q``): :attr:`keys` go into the pattern, :meth:`slots` maps the
    pattern's slot of each key back to a (products, R) slot array (-1 where a column is absent):
    the transposed layout the assembly scatters in.

    Where the rows are whole aligned triples (vertex coordinates), the keys are made per triple
    pair, deduplicated, and only then expanded to their 3x3 blocks (6 entries on the diagonal):
    9x fewer keys to sort (sorting the keys is most of the assembly's setup).
    """

    def __init__(self, C, P, Q, nk):
        self.n_products = len(P)
        t = _triple_ids(C)
        self.triples = t is not None
        if t is None:
            a, b = C.T[P], C.T[Q]
            self.valid = (a >= 0) & (b >= 0)
            self.keys = _upper_key(a, b, nk)[self.valid]
            return
        nt = nk // 3 + 1
        m = t.shape[1]
        pair, self.pair_of = np.unique((P // 3) * m + Q // 3, return_inverse=True)
        self.pair_of = self.pair_of.ravel()
        ta, tb = t.T[pair // m], t.T[pair % m]  # (pairs, R)
        self.tvalid = (ta >= 0) & (tb >= 0)
        u3, self.tinv = np.unique(_upper_key(ta, tb, nt)[self.tvalid], return_inverse=True)
        # how each (pair, row) maps a product (a, b) into its block: 0 as is, 1 transposed, 2 one vertex
        self.orient = np.where(ta < tb, 0, np.where(ta > tb, 1, 2)).astype(np.int8)
        a, b = P % 3, Q % 3
        self.local = np.stack(
            [a * 3 + b, b * 3 + a, np.minimum(a, b) * 3 + np.maximum(a, b)]
        )  # (3, products)
        tr, tc = u3 % nt, u3 // nt  # tr <= tc
        la, lb = np.divmod(np.arange(9), 3)  # local (row, col) in the 3x3 block
        self.evalid = (tr[:, None] < tc[:, None]) | (la <= lb)[None, :]
        self.keys = ((3 * tc[:, None] + lb) * nk + 3 * tr[:, None] + la)[self.evalid]

    def slots(self, inv):
        """(products, R) pattern slots from ``inv``, the pattern slot of each of :attr:`keys`."""
        if not self.triples:
            out = np.full(self.valid.shape, -1, dtype=np.int64)
            out[self.valid] = inv
            return out
        exp = np.full(self.evalid.size, -1, dtype=np.int64)
        exp[self.evalid.ravel()] = inv
        base = np.full(self.tvalid.shape, -1, dtype=np.int64)
        base[self.tvalid] = self.tinv.ravel() * 9
        base = base[self.pair_of]  # (products, R)
        local = self.local[self.orient[self.pair_of], np.arange(self.n_products)[:, None]]
        return np.where(base >= 0, exp[np.maximum(base, 0) + local], -1)


class SchurAssembly:
    """See the module docstring. ``max_kept``: refuse (:class:`Unsupported`) groups whose rows
    touch more kept columns than this (per-row outer products grow with its square; the
    sparse-product path was faster on symmetry terms with ~28 columns per row)."""

    def __init__(self, problem, max_kept: int | None = None):
        self.nk = nk = int(problem.n_kept)
        self.n_elim = int(problem.n_variables - nk)
        self.elim = [_Eliminated(b, nk) for b in problem.blocks.values() if b.eliminate]
        self.elim.sort(key=lambda e: e.base)
        starts = np.array([e.base for e in self.elim] + [self.n_elim], dtype=np.int64)
        self.plan = []
        keys = [np.arange(nk, dtype=np.int64) * (nk + 1)]  # diagonal
        for g in problem.groups:
            C = g.cols
            R, k = C.shape
            if R == 0:
                self.plan.append(None)
                continue
            em = C >= nk
            if not np.all(em == em[0]):
                raise Unsupported("eliminated columns in varying positions")
            Kpos = np.flatnonzero(~em[0])
            Epos = np.flatnonzero(em[0])
            if max_kept is not None and len(Kpos) > max_kept:
                raise Unsupported(f"rows with {len(Kpos)} kept columns (more than {max_kept})")
            entry = {"K": Kpos, "E": Epos}
            if len(Kpos):
                CK = C[:, Kpos]
                P, Q = np.triu_indices(len(Kpos))
                entry["kk_keys"] = _ProductKeys(CK, P, Q, nk)
                entry["kk_pq"] = (P, Q)
                # a column repeated within a row: its off-diagonal product lands on the diagonal
                # twice (transposed layout: (products, rows))
                dup = (CK.T[P] == CK.T[Q]) & (P != Q)[:, None]
                entry["kk_mult"] = np.where(dup, 2.0, 1.0) if dup.any() else None
                entry["CK"] = CK
            if len(Epos):
                e = C[:, Epos] - nk
                bi = np.searchsorted(starts, e, side="right") - 1
                if not np.all(bi == bi[0, 0]):
                    raise Unsupported("a group touches two eliminated blocks")
                el = self.elim[int(bi[0, 0])]
                if len(Epos) != el.bs:
                    raise Unsupported("a row touches a partial eliminated item")
                e = e - el.base
                item = e // el.bs
                if not np.all(item == item[:, :1]):
                    raise Unsupported("a row touches two eliminated items")
                coord = e % el.bs
                order = np.argsort(coord, axis=1)
                if not np.all(np.take_along_axis(coord, order, 1) == np.arange(el.bs)):
                    raise Unsupported("a row repeats an eliminated coordinate")
                if not np.all(order == order[0]):
                    raise Unsupported("eliminated coordinates in varying order")
                entry["E"] = Epos[order[0]]
                entry["item"] = item[:, 0]
                entry["elim"] = el
                if len(Kpos):
                    el.pairs.append((item[:, 0], entry["CK"]))
            self.plan.append(entry)
        for el in self.elim:
            if not el.pairs:
                continue
            trip = [_triple_ids(CK) for _, CK in el.pairs]
            if all(t is not None for t in trip):
                # whole vertex triples: deduplicate (item, vertex), then expand to the coordinates
                nt = nk // 3 + 1
                u = np.unique(
                    np.concatenate(
                        [it[:, None] * nt + t for (it, _), t in zip(el.pairs, trip)], axis=None
                    )
                )
                key = ((u // nt * nk + 3 * (u % nt))[:, None] + np.arange(3)).ravel()
            else:
                key = np.unique(
                    np.concatenate([it[:, None] * nk + CK for it, CK in el.pairs], axis=None)
                )
            it_u, kc_u = key // nk, key % nk
            counts = np.bincount(it_u, minlength=el.n_items)
            el.q = q = int(counts.max(initial=0))
            start = np.zeros(el.n_items + 1, dtype=np.int64)
            np.cumsum(counts, out=start[1:])
            clique = np.full((el.n_items, max(q, 1)), -1, dtype=np.int64)
            clique[it_u, np.arange(len(key)) - start[it_u]] = kc_u
            el.clique, el.clique_valid = clique, clique >= 0
            for entry in self.plan:
                if entry is None or entry.get("elim") is not el or not len(entry["K"]):
                    continue
                kk = entry["item"][:, None] * nk + entry["CK"]
                entry["local"] = (
                    np.searchsorted(key, kk.ravel()).reshape(kk.shape)
                    - start[entry["item"]][:, None]
                )
            P, Q = np.triu_indices(q)
            el.schur_flat = P * q + Q
            el.schur_keys = (clique, P, Q)  # made into pattern keys for the clique owners below
            el.pairs = None
        # blocks with the same items over the same cliques (face normals and Eq. 9 centers: one
        # per face, over the face's vertices) have their Schur terms summed and scattered once
        owners = []
        for el in self.elim:
            el.clique_owner = el
            if el.clique is None:
                continue
            for o in owners:
                if o.clique.shape == el.clique.shape and np.array_equal(o.clique, el.clique):
                    el.clique_owner = o
                    break
            else:
                owners.append(el)
        producers = []  # (_ProductKeys, where its slots go)
        for el in self.elim:
            if el.clique is not None and el.clique_owner is el:  # the others are summed into it
                producers.append((_ProductKeys(*el.schur_keys, nk), el))
            el.schur_keys = None
        for entry in self.plan:
            if entry is not None and "kk_keys" in entry:
                producers.append((entry.pop("kk_keys"), entry))
        keys += [pk.keys for pk, _ in producers]
        uniq, inv = np.unique(np.concatenate(keys), return_inverse=True)
        inv = inv.ravel()
        self.nnz = len(uniq)
        cols, rows = uniq // nk, uniq % nk  # keys are col * nk + row with row <= col: CSC order
        indptr = np.zeros(nk + 1, dtype=np.int64)
        np.add.at(indptr, cols + 1, 1)
        np.cumsum(indptr, out=indptr)
        # kept in the index dtype scipy stores (int32 below 2^31 entries): the csc_matrix of each
        # solve (upper_csc) then takes them as they are instead of checking and copying them
        # (measured: its construction at 7,056 quads 0.26 -> 0.03 ms, at 400 0.09 -> 0.04 ms)
        pattern = sp.csc_matrix((np.zeros(len(rows)), rows, indptr), shape=(nk, nk))
        self.indptr, self.indices = pattern.indptr, pattern.indices
        off = nk
        self.diag_slots = inv[:nk]
        # Every scatter map is stored in the transposed layout, (products, rows) flattened: the
        # values are built from the Jacobian's columns (contiguous rows of J^T), which is 2-4x
        # faster than gathering products row by row (measured on the 7,056-vertex quad
        # benchmark: the edge-ratio rows' 78 products per row 16.2 -> 7.1 ms).
        for pk, owner in producers:
            slots = pk.slots(inv[off : off + len(pk.keys)])
            off += len(pk.keys)
            if isinstance(owner, _Eliminated):  # the Schur terms are scattered item by item
                slots = slots.T.ravel()
                owner.schur_valid = slots >= 0
                owner.schur_slots = slots[owner.schur_valid]
            else:
                owner["kk_slots"] = slots.ravel()
        for entry in self.plan:
            if entry is None:
                continue
            if "kk_slots" in entry:
                entry["gK_slots"] = entry["CK"].T.ravel()
            if "elim" in entry:  # the eliminated items' D, B and gE
                el = entry["elim"]
                bs, q, item, ar = el.bs, el.q, entry["item"], np.arange(el.bs)
                entry["D_slots"] = (
                    (ar[:, None, None] * bs + ar[None, :, None]) + item[None, None, :] * bs * bs
                ).ravel()
                entry["gE_slots"] = (ar[:, None] + item[None, :] * bs).ravel()
                if len(entry["K"]):
                    rowq = (item[None, :] * bs + ar[:, None]) * q  # (bs, R)
                    entry["B_slots"] = (rowq[:, None, :] + entry["local"].T[None, :, :]).ravel()

    # ------------------------------------------------------------------ values
    def assemble(self, rs, Js, damping: float):
        """Reduced system ``S dK = rhs`` and what :meth:`back_substitute` needs."""
        nk = self.nk
        S = np.zeros(self.nnz)
        gK = np.zeros(nk)
        acc = {
            id(el): (
                np.zeros(el.n_items * el.bs * el.bs),
                np.zeros(el.n_items * el.bs * max(el.q, 1)),
                np.zeros(el.n_items * el.bs),
            )
            for el in self.elim
        }
        for entry, r, J in zip(self.plan, rs, Js):
            if entry is None:
                continue
            K, E = entry["K"], entry["E"]
            JT = np.ascontiguousarray(J.T)  # (columns, rows)
            if len(K):
                JK = JT[K]
                k = len(K)
                w = np.empty((k * (k + 1) // 2, JT.shape[1]))
                o = 0
                for i in range(
                    k
                ):  # upper-triangle products (i, i..k-1), as np.triu_indices orders them
                    np.multiply(JK[i], JK[i:], out=w[o : o + k - i])
                    o += k - i
                if entry["kk_mult"] is not None:
                    w *= entry["kk_mult"]
                S += np.bincount(entry["kk_slots"], weights=w.ravel(), minlength=self.nnz)
                gK += np.bincount(entry["gK_slots"], weights=(JK * r).ravel(), minlength=nk)
            if len(E):
                el = entry["elim"]
                D, B, gE = acc[id(el)]
                JE = JT[E]
                D += np.bincount(
                    entry["D_slots"],
                    weights=(JE[:, None, :] * JE[None, :, :]).ravel(),
                    minlength=len(D),
                )
                gE += np.bincount(entry["gE_slots"], weights=(JE * r).ravel(), minlength=len(gE))
                if len(K):
                    B += np.bincount(
                        entry["B_slots"],
                        weights=(JE[:, None, :] * JK[None, :, :]).ravel(),
                        minlength=len(B),
                    )
        S[self.diag_slots] += damping
        rhs = -gK
        ctx = []
        sums = {}  # clique owner -> (B^T D^-1 B, B^T D^-1 gE) summed over the blocks sharing its cliques
        for el in self.elim:
            D, B, gE = acc[id(el)]
            bs, q = el.bs, el.q
            Dinv = _inverse(D.reshape(el.n_items, bs, bs) + damping * np.eye(bs))
            gE = gE.reshape(el.n_items, bs)
            Bm = None
            if el.clique is not None and q:
                Bm = B.reshape(el.n_items, bs, q)
                T = np.matmul(Dinv, Bm)  # D^-1 B (batched matmul: half the time of the einsum)
                schur = np.matmul(
                    Bm.transpose(0, 2, 1), T
                )  # batched: faster than only the upper products
                u = np.einsum("naq,na->nq", T, gE)  # B^T D^-1 gE
                o = el.clique_owner
                if id(o) in sums:
                    sums[id(o)][1][...] += schur
                    sums[id(o)][2][...] += u
                else:
                    sums[id(o)] = (o, schur, u)
            ctx.append((el, Dinv, gE, Bm))
        for o, schur, u in sums.values():
            upper = schur.reshape(o.n_items, o.q * o.q)[:, o.schur_flat]
            S -= np.bincount(
                o.schur_slots, weights=upper.ravel()[o.schur_valid], minlength=self.nnz
            )
            rhs = rhs + np.bincount(
                o.clique[o.clique_valid], weights=u[o.clique_valid], minlength=nk
            )
        return S, rhs, ctx

    def upper_csc(self, S) -> sp.csc_matrix:
        """Upper triangle of the reduced matrix in CSC, from its data array (no copy)."""
        return sp.csc_matrix((S, self.indices, self.indptr), shape=(self.nk, self.nk))

    def matrix(self, S) -> sp.csr_matrix:
        """Full symmetric CSR of the reduced matrix (``U + U^T - diag``; for backends that need it)."""
        U = self.upper_csc(S)
        return (U + U.T - sp.diags(U.diagonal())).tocsr()

    def back_substitute(self, dK, ctx):
        """Full step (kept then eliminated variables, in layout order) from the kept step."""
        dE = np.zeros(self.n_elim)
        for el, Dinv, gE, Bm in ctx:
            rhs = -gE
            if Bm is not None:
                dKc = np.where(el.clique_valid, dK[np.maximum(el.clique, 0)], 0.0)
                rhs = rhs - np.einsum("naq,nq->na", Bm, dKc)
            dE[el.base : el.base + el.size] = np.einsum("nab,nb->na", Dinv, rhs).ravel()
        return np.concatenate([dK, dE])

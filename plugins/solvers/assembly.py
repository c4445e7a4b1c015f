"""Normal equations with the eliminated blocks Schur-complemented, in a fixed sparsity pattern.

Built once from the problem's residual groups; every iteration only refills values:

* kept-kept part ``A = J_K^T J_K``: per row the outer product of its kept Jacobian
  entries, scattered into the fixed CSR pattern of ``S`` by one ``np.bincount``;
* eliminated items (e.g. one face normal = one 3-vector item): per item the dense
  ``D_i`` (bs x bs), ``B_i`` (bs x q_i, q_i = kept columns the item's rows touch: its
  *clique*), inverted in one batched ``np.linalg.inv``; the Schur term
  ``B_i^T D_i^-1 B_i`` (q_i x q_i) is scattered into the same pattern.

Requirements checked at construction (else :class:`Unsupported` and the solver falls
back to sparse matrix products): every group touches eliminated variables in the same
positions in all rows, those positions cover exactly one item per row, and all
eliminated blocks have the same block size.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class Unsupported(Exception):
    """The problem's structure does not fit the fast assembly."""


class SchurAssembly:
    def __init__(self, problem):
        self.nk = nk = int(problem.n_kept)
        elim_blocks = [b for b in problem.blocks.values() if b.eliminate]
        bss = {b.block_size for b in elim_blocks}
        if len(bss) > 1:
            raise Unsupported("eliminated blocks of different sizes")
        self.bs = bs = bss.pop() if bss else 1
        self.n_elim = n_elim = int(problem.n_variables - nk)
        self.n_items = n_items = n_elim // bs if bs else 0
        self.plan = []  # per group: (kept positions, elim positions ordered by coordinate, slots...)
        keys = [np.arange(nk, dtype=np.int64) * (nk + 1)]  # diagonal
        clique_pairs = []
        for g in problem.groups:
            C = g.cols
            R, k = C.shape
            em = C >= nk
            if R == 0:
                self.plan.append(None)
                continue
            if not np.all(em == em[0]):
                raise Unsupported("eliminated columns in varying positions")
            Kpos = np.flatnonzero(~em[0])
            Epos = np.flatnonzero(em[0])
            entry = {"K": Kpos, "E": Epos}
            if len(Kpos):
                CK = C[:, Kpos]
                a = np.repeat(CK, len(Kpos), axis=1)  # (R, nK*nK): row index of each pair
                b = np.tile(CK, (1, len(Kpos)))
                entry["kk_keys"] = (a * nk + b).ravel()
                entry["CK"] = CK
            if len(Epos):
                if len(Epos) != bs:
                    raise Unsupported("a row touches a partial eliminated item")
                e = C[:, Epos] - nk
                item = e // bs
                if not np.all(item == item[:, :1]):
                    raise Unsupported("a row touches two eliminated items")
                coord = e % bs
                order = np.argsort(coord, axis=1)
                if not np.all(np.take_along_axis(coord, order, 1) == np.arange(bs)):
                    raise Unsupported("a row repeats an eliminated coordinate")
                if not np.all(order == order[0]):
                    raise Unsupported("eliminated coordinates in varying order")
                entry["E"] = Epos[order[0]]
                entry["item"] = item[:, 0]
                if len(Kpos):
                    clique_pairs.append((item[:, 0].repeat(len(Kpos)), entry["CK"].ravel()))
            self.plan.append(entry)
        # cliques: kept columns each item couples to
        if clique_pairs:
            it = np.concatenate([p[0] for p in clique_pairs])
            kc = np.concatenate([p[1] for p in clique_pairs])
            key = np.unique(it * nk + kc)
            it_u, kc_u = key // nk, key % nk
            counts = np.bincount(it_u, minlength=n_items)
            self.q = q = int(counts.max(initial=0))
            start = np.zeros(n_items + 1, dtype=np.int64)
            np.cumsum(counts, out=start[1:])
            local = np.arange(len(key)) - start[it_u]
            clique = np.full((n_items, max(q, 1)), -1, dtype=np.int64)
            clique[it_u, local] = kc_u
            self.clique = clique
            valid = clique >= 0
            self.clique_valid = valid
            # local index of (item, kept col) for each group's rows
            for entry in self.plan:
                if entry is None or "item" not in entry or not len(entry["K"]):
                    continue
                kk = entry["item"][:, None] * nk + entry["CK"]
                pos = np.searchsorted(key, kk.ravel()).reshape(kk.shape)
                entry["local"] = pos - start[entry["item"]][:, None]
            ii = np.repeat(clique[:, :, None], q, axis=2)
            jj = np.repeat(clique[:, None, :], q, axis=1)
            vv = (ii >= 0) & (jj >= 0)
            self.schur_valid = vv.ravel()
            keys.append((ii * nk + jj)[vv])
        else:
            self.q = 0
            self.clique = None
        for entry in self.plan:
            if entry is not None and "kk_keys" in entry:
                keys.append(entry["kk_keys"])
        allkeys = np.concatenate(keys)
        uniq, inv = np.unique(allkeys, return_inverse=True)
        inv = inv.ravel()
        self.nnz = len(uniq)
        rows, cols = uniq // nk, uniq % nk
        indptr = np.zeros(nk + 1, dtype=np.int64)
        np.add.at(indptr, rows + 1, 1)
        np.cumsum(indptr, out=indptr)
        self.indptr, self.indices = indptr, cols
        # split the inverse map back per contribution
        off = 0
        self.diag_slots = inv[off:off + nk]
        off += nk
        if self.clique is not None:
            n_s = int(self.schur_valid.sum())
            self.schur_slots = inv[off:off + n_s]
            off += n_s
        for entry in self.plan:
            if entry is not None and "kk_keys" in entry:
                n_e = len(entry["kk_keys"])
                entry["kk_slots"] = inv[off:off + n_e]
                off += n_e
                del entry["kk_keys"]
        lower = cols <= rows
        self.lower_sel = np.flatnonzero(lower)
        lr = rows[lower]
        lptr = np.zeros(nk + 1, dtype=np.int64)
        np.add.at(lptr, lr + 1, 1)
        np.cumsum(lptr, out=lptr)
        self.lower_indptr, self.lower_indices = lptr, cols[lower]

    # ------------------------------------------------------------------ values
    def assemble(self, rs, Js, damping: float):
        """Reduced system ``S dK = rhs`` and what :meth:`back_substitute` needs."""
        nk, bs, n_items = self.nk, self.bs, self.n_items
        S = np.zeros(self.nnz)
        gK = np.zeros(nk)
        q = self.q
        if n_items:
            D = np.zeros(n_items * bs * bs)
            B = np.zeros(n_items * bs * max(q, 1))
            gE = np.zeros(n_items * bs)
        for entry, r, J in zip(self.plan, rs, Js):
            if entry is None:
                continue
            K, E = entry["K"], entry["E"]
            if len(K):
                JK = J[:, K]
                S += np.bincount(entry["kk_slots"], weights=(JK[:, :, None] * JK[:, None, :]).ravel(),
                                 minlength=self.nnz)
                gK += np.bincount(entry["CK"].ravel(), weights=(JK * r[:, None]).ravel(), minlength=nk)
            if len(E):
                JE = J[:, E]
                item = entry["item"]
                ab = (item[:, None, None] * bs + np.arange(bs)[None, :, None]) * bs + np.arange(bs)[None, None, :]
                D += np.bincount(ab.ravel(), weights=(JE[:, :, None] * JE[:, None, :]).ravel(),
                                 minlength=len(D))
                gE += np.bincount((item[:, None] * bs + np.arange(bs)).ravel(), weights=(JE * r[:, None]).ravel(),
                                  minlength=len(gE))
                if len(K):
                    sl = ((item[:, None, None] * bs + np.arange(bs)[None, :, None]) * q
                          + entry["local"][:, None, :])
                    B += np.bincount(sl.ravel(), weights=(JE[:, :, None] * JK[:, None, :]).ravel(),
                                     minlength=len(B))
        S[self.diag_slots] += damping
        rhs = -gK
        ctx = None
        if n_items:
            D = D.reshape(n_items, bs, bs) + damping * np.eye(bs)
            Dinv = np.linalg.inv(D)
            gE = gE.reshape(n_items, bs)
            if q:
                B = B.reshape(n_items, bs, q)
                T = np.einsum("nab,nbq->naq", Dinv, B)  # D^-1 B
                schur = np.einsum("naq,nar->nqr", B, T)
                S -= np.bincount(self.schur_slots, weights=schur.ravel()[self.schur_valid], minlength=self.nnz)
                # rhs = -gK + B^T D^-1 gE
                u = np.einsum("naq,na->nq", T, gE)  # (D^-1 B)^T gE = B^T D^-1 gE
                valid = self.clique_valid
                rhs = rhs + np.bincount(self.clique[valid], weights=u[valid], minlength=nk)
            ctx = (Dinv, gE, B if q else None)
        return S, rhs, ctx

    def matrix(self, S) -> sp.csr_matrix:
        """Full symmetric CSR of the reduced matrix from its data array."""
        return sp.csr_matrix((S, self.indices, self.indptr), shape=(self.nk, self.nk))

    def upper_csc(self, S) -> sp.csc_matrix:
        """Upper triangle in CSC (the lower triangle's CSR arrays read as CSC)."""
        return sp.csc_matrix((S[self.lower_sel], self.lower_indices, self.lower_indptr), shape=(self.nk, self.nk))

    def back_substitute(self, dK, ctx):
        """Full step (kept then eliminated variables) from the kept step."""
        if ctx is None:
            return dK
        Dinv, gE, B = ctx
        rhs = -gE
        if B is not None:
            dKc = np.where(self.clique_valid, dK[np.maximum(self.clique, 0)], 0.0)
            rhs = rhs - np.einsum("naq,nq->na", B, dKc)
        dE = np.einsum("nab,nb->na", Dinv, rhs)
        return np.concatenate([dK, dE.ravel()])

"""Exact periodic planar lifts of any pattern onto a paraboloid (paper section 3, solved directly).

The paper's construction (:func:`polypat.analysis.deform`) moves vertices along one
direction with fixed dual centers; for several patterns it has no exact solution. This
module solves the lifting problem itself, on one period of the tiling
(:class:`~polypat.analysis.periodic.PeriodicTiling`):

unknowns
    the plan positions ``X`` of the period's vertex classes, the two lattice vectors
    ``A`` (their area ``det A`` fixed), and one plane ``z = g_f . p + h_f`` per face;
equations
    every corner ``p = X[v] + A o`` of every face, lifted to ``z = p^T Q p``, lies on its
    face's plane (the translates of a face then lie on the translated planes, so the whole
    periodic tiling lifts exactly); the mean of ``X`` is fixed (translations are a gauge);
penalties (hinges, zero when satisfied)
    edge lengths above ``min_edge``, corner angles in ``[min_angle, 360 - min_angle]``
    (``<= 180 - convex_margin`` with ``convex``), positive face areas;
options
    ``symmetric``: every even face centrally symmetric (``p_i + p_{i+n/2}`` constant);
    ``objective='affine'``: closest to an affine image of the regular tiling,
    ``'nearest'``: closest to the previous continuation step.

The solution is followed continuously from the rotational paraboloid (where the regular
tiling is exact) to the target (:meth:`Paraboloid.blend`: elliptic -> cylinder ->
hyperbolic), solving at each step with ``scipy.optimize.least_squares`` and a sparse
analytic Jacobian, then polished with the objective weight driven to zero. Afterwards a
patch of periods is checked for crossing edges, folded vertices and flipped tiles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .identity import convexity_verdict, inscribed_angle_verdict, signed_area_identity
from .lifting import AnalysisError, Paraboloid
from .periodic import PeriodicTiling, periodic_pattern, unroll

__all__ = ["ExactLift", "solve_lift", "exact_lift", "follow", "embedding_problems", "EXACT_TOL"]

#: planarity (max |lifted z - plane z| / (max|k| L^2)) below which a lift counts as exact
EXACT_TOL = 1e-12
#: up to this many unknowns the (sparse-built) Jacobian is handed over dense (exact trust-region steps)
_DENSE_MAX = 600


@dataclass
class ExactLift:
    """Result of :func:`exact_lift` / :func:`solve_lift`.

    Attributes
    ----------
    period : PeriodicTiling (the input period)
    paraboloid : Paraboloid
    X, A : solved vertex positions (n, 2) and lattice vectors (2, 2 columns)
    G, h : face planes ``z = G[f] . p + h[f]``
    residual : max planarity defect, in units of max|k| L^2 (L = mean edge of the start)
    exact : residual <= EXACT_TOL and no penalty active
    convex, embedded, symmetric : bool
    verdicts : list of str, the honest account (what is impossible and why, what had to go)
    problems : list of str, why this lift is not a valid exact embedded one
    stats : dict (angles, edge ratio, reflex corners, affine distance, identity check)
    """

    period: PeriodicTiling
    paraboloid: Paraboloid
    X: np.ndarray
    A: np.ndarray
    G: np.ndarray
    h: np.ndarray
    residual: float
    exact: bool
    convex: bool
    embedded: bool
    symmetric: bool
    options: dict = field(default_factory=dict)
    verdicts: list = field(default_factory=list)
    problems: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Exact and embedded."""
        return self.exact and self.embedded

    def planar_patch(self, m: int = 4):
        """An m x m patch of periods as a planar PolyMesh."""
        return unroll(self.period, m, m, self.X, self.A)

    def lifted_patch(self, m: int = 4):
        """The patch lifted onto the paraboloid (centred so its middle sits at the apex)."""
        from .lifting import lift

        return lift(self.planar_patch(m), self.paraboloid)

    def summary(self) -> dict:
        return {
            "pattern": self.period.name,
            "paraboloid": self.paraboloid.to_dict(),
            "exact": bool(self.exact),
            "residual": float(self.residual),
            "convex": bool(self.convex),
            "embedded": bool(self.embedded),
            "centrally_symmetric": bool(self.symmetric),
            "options": dict(self.options),
            "verdicts": list(self.verdicts),
            "problems": list(self.problems),
            "lattice": self.A.T.tolist(),
            **{k: v for k, v in self.stats.items() if k != "identity_areas"},
        }


# ----------------------------------------------------------------- geometry helpers
def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def corner_angles(per: PeriodicTiling, X, A) -> np.ndarray:
    """(H,) interior angle of every corner in (0, 2 pi) (counter-clockwise faces)."""
    p = per.corner_points(X, A)
    a = p[per.next_corner] - p
    b = p[per.prev_corner] - p
    return np.mod(np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(a[:, 1], a[:, 0]), 2 * np.pi)


def _face_areas(per, X, A):
    p = per.corner_points(X, A)
    return np.bincount(
        per.corner_face, weights=0.5 * _cross(p, p[per.next_corner]), minlength=per.n_faces
    )


def _edge_vectors(per, X, A):
    p = per.corner_points(X, A)
    return p[per.next_corner] - p


def _segments_cross(P, E):
    """Number of pairs of non-adjacent edges of the planar graph (P, E) that intersect."""
    a, b = P[E[:, 0]], P[E[:, 1]]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    n = len(E)
    i, j = np.triu_indices(n, 1)
    share = (
        (E[i, 0] == E[j, 0]) | (E[i, 0] == E[j, 1]) | (E[i, 1] == E[j, 0]) | (E[i, 1] == E[j, 1])
    )
    box = np.all(lo[i] <= hi[j], axis=1) & np.all(lo[j] <= hi[i], axis=1)
    k = ~share & box
    i, j = i[k], j[k]
    d1 = b[i] - a[i]
    d2 = b[j] - a[j]
    s1 = _cross(d1, a[j] - a[i])
    s2 = _cross(d1, b[j] - a[i])
    s3 = _cross(d2, a[i] - a[j])
    s4 = _cross(d2, b[i] - a[j])
    scale = np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
    eps = 1e-12 * scale
    # proper crossings, touching and (boxes overlapping) collinear overlaps all count
    hit = (s1 * s2 <= eps**2) & (s3 * s4 <= eps**2)
    return int(hit.sum())


def embedding_problems(per: PeriodicTiling, X, A) -> list:
    """Why the periodic tiling (X, A) is not embedded: flipped tiles, folded vertices,
    crossing edges in a 3 x 3 patch of periods. Empty if it is embedded."""
    out = []
    area = _face_areas(per, X, A)
    if (area <= 0).any():
        out.append(f"{int((area <= 0).sum())} tile(s) flipped or collapsed")
    if abs(area.sum() - np.linalg.det(A)) > 1e-9 * abs(np.linalg.det(A)):
        out.append(f"the tiles cover {area.sum() / np.linalg.det(A):.6g} periods, not 1 (overlap)")
    th = corner_angles(per, X, A)
    tot = np.bincount(per.corner_vertex, weights=th, minlength=per.n_vertices)
    if (np.abs(tot - 2 * np.pi) > 1e-8).any():
        out.append(
            f"the tiles overlap around {int((np.abs(tot - 2 * np.pi) > 1e-8).sum())} vertex class(es)"
        )
    mesh = unroll(per, 3, 3, X, A, center=False)
    n = _segments_cross(mesh.vertices[:, :2], mesh.edges)
    if n:
        out.append(f"{n} pair(s) of crossing edges in a 3 x 3 patch of periods")
    return out


# ----------------------------------------------------------------- the solver
class _System:
    """Residuals and sparse Jacobian of the lifting problem on one period."""

    def __init__(
        self,
        per: PeriodicTiling,
        X0,
        A0,
        *,
        symmetric,
        convex,
        objective,
        min_edge=0.15,
        min_angle_deg=8.0,
        convex_margin_deg=0.5,
        min_area=0.05,
    ):
        self.per = per
        n, F = per.n_vertices, per.n_faces
        self.n, self.F = n, F
        self.nx = 2 * n + 4 + 3 * F
        ev = _edge_vectors(per, X0, A0)
        self.L = float(np.linalg.norm(ev, axis=1).mean())
        self.detA0 = float(np.linalg.det(A0))
        self.Xmean0 = X0.mean(axis=0)
        self.cv = per.corner_vertex
        self.co = per.corner_offset.astype(float)
        self.cf = per.corner_face
        self.nxt, self.prv = per.next_corner, per.prev_corner
        self.Hc = len(self.cv)
        self.symmetric = symmetric
        self.min_edge = min_edge * self.L
        self.min_angle = np.radians(min_angle_deg)
        self.max_angle = (
            (np.pi - np.radians(convex_margin_deg)) if convex else 2 * np.pi - self.min_angle
        )
        self.min_area = min_area * np.abs(_face_areas(per, X0, A0))
        self.objective = objective
        # affine objective: X_v ~ Xmean0 + A z_v, z = A_reg^-1 (X_reg - mean)
        self.X_reg, self.A_reg = per.X, per.A
        self.z = (per.X - per.X.mean(axis=0)) @ np.linalg.inv(per.A).T
        # central symmetry pairs
        pairs = []
        off = np.concatenate([[0], np.cumsum(per.face_counts)])
        for f, k in enumerate(per.face_counts):
            if k % 2 == 0 and k >= 4:
                m = k // 2
                for i in range(1, m):
                    pairs.append((off[f] + i, off[f] + i + m, off[f], off[f] + m))
        self.pairs = np.array(pairs, dtype=np.int64).reshape(-1, 4)
        self.Q = None
        self.w_obj = 1e-2
        self.ref = None  # (X, A) for the 'nearest' objective
        self.w_pen = 1.0
        self._cols = {}  # _pt_cols columns of the fixed corner selections
        self._pattern = None  # the Jacobian's rows and columns: fixed, built on the first call

    # unknown layout
    def unpack(self, x):
        n, F = self.n, self.F
        X = x[: 2 * n].reshape(n, 2)
        A = x[2 * n : 2 * n + 4].reshape(2, 2)
        G = x[2 * n + 4 : 2 * n + 4 + 2 * F].reshape(F, 2)
        h = x[2 * n + 4 + 2 * F :]
        return X, A, G, h

    def pack(self, X, A, G, h):
        return np.concatenate([np.ravel(X), np.ravel(A), np.ravel(G), np.ravel(h)])

    def _pt_cols(self, corner, key=None):
        """(m, 6) columns and a function of grad (m, 2) -> (m, 6) values for points p = X[v] + A o.

        ``key`` names a fixed ``corner`` selection whose columns are kept (built once)."""
        n = self.n
        v = self.cv[corner]
        o = self.co[corner]
        cols = self._cols.get(key) if key is not None else None
        if cols is None:
            cols = np.column_stack(
                [
                    2 * v,
                    2 * v + 1,
                    np.full_like(v, 2 * n),
                    np.full_like(v, 2 * n + 1),
                    np.full_like(v, 2 * n + 2),
                    np.full_like(v, 2 * n + 3),
                ]
            )
            if key is not None:
                self._cols[key] = cols

        def vals(g):
            return np.column_stack(
                [
                    g[:, 0],
                    g[:, 1],
                    g[:, 0] * o[:, 0],
                    g[:, 0] * o[:, 1],
                    g[:, 1] * o[:, 0],
                    g[:, 1] * o[:, 1],
                ]
            )

        return cols, vals

    def blocks(self, x, want_jac=True):
        X, A, G, h = self.unpack(x)
        per, L, Q = self.per, self.L, self.Q
        s = float(np.abs(np.linalg.eigvalsh(Q)).max())
        p = X[self.cv] + self.co @ A.T
        res, R, C, V = [], [], [], []
        row = [0]
        structure = want_jac and self._pattern is None  # rows and columns wanted this call

        def add(r, rows=None, cols=None, vals=None):
            """One block: residuals ``r``; ``rows`` and ``cols`` (called for the first Jacobian
            only: the pattern is fixed) and ``vals``, called when the Jacobian is wanted."""
            r = np.ravel(r)
            if want_jac and vals is not None:
                if structure:
                    R.append(np.ravel(rows()) + row[0])
                    C.append(np.ravel(cols()))
                V.append(np.ravel(vals()))
            res.append(r)
            row[0] += len(r)

        idx = np.arange(self.Hc)
        all_cols, all_vals = self._pt_cols(idx, "all")
        # 1. planarity
        ne = 1.0 / (s * L * L)
        r1 = (np.einsum("hi,ij,hj->h", p, Q, p) - (G[self.cf] * p).sum(1) - h[self.cf]) * ne
        gp = (2 * p @ Q - G[self.cf]) * ne
        gcols = 2 * self.n + 4 + 2 * self.cf
        hcols = 2 * self.n + 4 + 2 * self.F + self.cf
        add(
            r1,
            lambda: np.repeat(idx, 9)[:, None].reshape(-1, 9),
            lambda: np.column_stack([all_cols, gcols, gcols + 1, hcols]),
            lambda: np.column_stack(
                [all_vals(gp), -p[:, 0] * ne, -p[:, 1] * ne, np.full(self.Hc, -ne)]
            ),
        )
        self.n_eq = row[0]
        # 2. area and 3. gauge
        n2 = 2 * self.n
        add(
            [(np.linalg.det(A) - self.detA0) / L**2],
            lambda: np.zeros(4, int),
            lambda: [n2, n2 + 1, n2 + 2, n2 + 3],
            lambda: np.array([A[1, 1], -A[1, 0], -A[0, 1], A[0, 0]]) / L**2,
        )
        m = (X.mean(axis=0) - self.Xmean0) / L
        add(
            m,
            lambda: np.repeat([0, 1], self.n),
            lambda: np.concatenate([2 * np.arange(self.n), 2 * np.arange(self.n) + 1]),
            lambda: np.full(2 * self.n, 1.0 / (self.n * L)),
        )
        # 4. central symmetry
        if self.symmetric and len(self.pairs):
            k = len(self.pairs)
            sgn = np.array([1.0, 1.0, -1.0, -1.0])
            rs = (p[self.pairs] * sgn[None, :, None]).sum(1) / L  # (k, 2)
            rows, cols, vals = [], [], []
            if want_jac:
                for comp in range(2):
                    g = np.zeros((k, 2))
                    g[:, comp] = 1.0 / L
                    for t in range(4):
                        c, fv = self._pt_cols(self.pairs[:, t], ("pair", t))
                        rows.append(np.repeat(2 * np.arange(k) + comp, 6))
                        cols.append(c.ravel())
                        vals.append((fv(g) * sgn[t]).ravel())
            add(
                rs.ravel(),
                lambda: np.concatenate(rows),
                lambda: np.concatenate(cols),
                lambda: np.concatenate(vals),
            )
        self.n_hard = row[0]
        wp = self.w_pen
        # 5a. edge lengths
        d = p[self.nxt] - p
        ln = np.linalg.norm(d, axis=1)
        act = ln < self.min_edge
        re = wp * np.where(act, self.min_edge - ln, 0.0) / L
        u = np.where(act[:, None], -d / np.maximum(ln, 1e-300)[:, None], 0.0) * wp / L
        cj, vj = self._pt_cols(self.nxt, "next")
        add(
            re,
            lambda: np.repeat(idx, 12),
            lambda: np.column_stack([cj, all_cols]),
            lambda: np.column_stack([vj(u), all_vals(-u)]),
        )
        # 5b. corner angles
        a = d
        b = p[self.prv] - p
        th = np.mod(np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(a[:, 1], a[:, 0]), 2 * np.pi)
        lo = th < self.min_angle
        hi = th > self.max_angle
        ra = wp * (np.where(lo, self.min_angle - th, 0.0) + np.where(hi, th - self.max_angle, 0.0))
        sg = wp * (np.where(lo, -1.0, 0.0) + np.where(hi, 1.0, 0.0))
        ck, vk = self._pt_cols(self.prv, "prev")

        def angle_vals():
            ga = np.column_stack([a[:, 1], -a[:, 0]]) / (a * a).sum(1)[:, None] * sg[:, None]
            gb = np.column_stack([-b[:, 1], b[:, 0]]) / (b * b).sum(1)[:, None] * sg[:, None]
            return np.column_stack([vj(ga), vk(gb), all_vals(-ga - gb)])

        add(
            ra,
            lambda: np.repeat(idx, 18),
            lambda: np.column_stack([cj, ck, all_cols]),
            angle_vals,
        )
        # 5c. face areas
        ar = _face_areas(per, X, A)
        fa = ar < self.min_area
        rf = wp * np.where(fa, self.min_area - ar, 0.0) / L**2

        def area_vals():
            pn, pp = p[self.nxt], p[self.prv]
            gar = 0.5 * np.column_stack([pn[:, 1] - pp[:, 1], pp[:, 0] - pn[:, 0]])
            return all_vals(-gar * (wp / L**2) * fa[self.cf][:, None])

        add(rf, lambda: np.repeat(self.cf, 6), lambda: all_cols, area_vals)
        # 6. objective
        w = self.w_obj
        if self.objective == "affine":
            ro = (X - self.Xmean0 - self.z @ A.T) * w / L  # (n, 2)
            rows, cols, vals = [], [], []
            for comp in range(2):
                r_ = 2 * np.arange(self.n) + comp
                rows += [r_, r_, r_]
                cols += [
                    2 * np.arange(self.n) + comp,
                    np.full(self.n, n2 + 2 * comp),
                    np.full(self.n, n2 + 2 * comp + 1),
                ]
                vals += [np.full(self.n, w / L), -self.z[:, 0] * w / L, -self.z[:, 1] * w / L]
            add(
                ro.ravel(),
                lambda: np.concatenate(rows),
                lambda: np.concatenate(cols),
                lambda: np.concatenate(vals),
            )
        else:
            wn = w if self.objective == "nearest" else 0.1 * w
            Xr, Ar = self.ref
            ro = np.concatenate([(X - Xr).ravel(), (A - Ar).ravel()]) * wn / L
            k = 2 * self.n + 4
            add(ro, lambda: np.arange(k), lambda: np.arange(k), lambda: np.full(k, wn / L))
        if self.objective == "fair":  # every edge towards the regular tiling's mean edge
            rl = (ln - L) * w / L
            uf = d / np.maximum(ln, 1e-300)[:, None] * (w / L)
            add(
                rl,
                lambda: np.repeat(idx, 12),
                lambda: np.column_stack([cj, all_cols]),
                lambda: np.column_stack([vj(uf), all_vals(-uf)]),
            )
        r = np.concatenate(res)
        if not want_jac:
            return r
        if structure:
            self._pattern = (np.concatenate(R), np.concatenate(C), (self.objective, len(r)))
        rows, cols, key = self._pattern
        vals = np.concatenate(V)
        if key != (self.objective, len(r)) or len(vals) != len(rows):  # changed: build it anew
            self._pattern = None
            return self.blocks(x, want_jac)
        J = sp.csr_matrix((vals, (rows, cols)), shape=(len(r), self.nx))
        return r, J

    def fun(self, x):
        return self.blocks(x, want_jac=False)

    def jac(self, x):
        J = self.blocks(x)[1]
        return J.toarray() if self.nx <= _DENSE_MAX else J


def _planes(per, X, A, Q):
    """Least-squares plane of every face through its lifted corners: (G, h)."""
    p = per.corner_points(X, A)
    z = np.einsum("hi,ij,hj->h", p, Q, p)
    G = np.zeros((per.n_faces, 2))
    h = np.zeros(per.n_faces)
    for f in range(per.n_faces):
        k = per.corner_face == f
        M = np.column_stack([p[k], np.ones(k.sum())])
        sol = np.linalg.lstsq(M, z[k], rcond=None)[0]
        G[f], h[f] = sol[:2], sol[2]
    return G, h


def _least_squares(sysm, x, nfev):
    from scipy.optimize import least_squares

    if sysm.nx <= _DENSE_MAX:  # small periods: Levenberg-Marquardt on the dense Jacobian
        sol = least_squares(
            sysm.fun,
            x,
            jac=sysm.jac,
            method="lm",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
            max_nfev=nfev,
        )
    else:
        sol = least_squares(
            sysm.fun,
            x,
            jac=sysm.jac,
            method="trf",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
            max_nfev=nfev,
            tr_solver="lsmr",
        )
    return sol.x


def solve_lift(
    per: PeriodicTiling,
    paraboloid: Paraboloid,
    *,
    symmetric: bool = False,
    convex: bool = False,
    objective: str = "nearest",
    steps: int = 8,
    start=None,
) -> ExactLift:
    """Follow an exact planar lift of the period from the rotational paraboloid to ``paraboloid``.

    Parameters
    ----------
    per : PeriodicTiling
    paraboloid : Paraboloid
    symmetric : bool
        Require every even face to stay centrally symmetric (hard constraint).
    convex : bool
        Keep every corner below ``180 - 0.5`` degrees (penalty).
    objective : {'nearest', 'affine', 'fair'}
        Where the solution family leaves freedom: stay closest to the previous continuation
        step, to an affine image of the regular tiling, or make the edges as even as possible
        (towards the regular tiling's edge length).
    steps : int
        Continuation steps along :meth:`Paraboloid.blend`.
    start : (X, A), optional
        Start from this period geometry at the target directly (no continuation).
    """
    if objective not in ("nearest", "affine", "fair"):
        raise AnalysisError(f"unknown objective {objective!r}; choose nearest, affine or fair")
    X0, A0 = (
        (per.X, per.A)
        if start is None
        else (np.asarray(start[0], float), np.asarray(start[1], float))
    )
    sysm = _System(per, X0, A0, symmetric=symmetric, convex=convex, objective=objective)
    sysm.Q = paraboloid.blend(0.0).Q if start is None else paraboloid.Q
    G, h = _planes(per, X0, A0, sysm.Q)
    x = sysm.pack(X0, A0, G, h)
    path = [1.0] if start is not None else list(np.linspace(0.0, 1.0, max(int(steps), 1) + 1)[1:])
    for s in path:
        sysm.Q = paraboloid.blend(s).Q
        X, A, _, _ = sysm.unpack(x)
        sysm.ref = (X.copy(), A.copy())
        G, h = _planes(per, X, A, sysm.Q)
        x = sysm.pack(X, A, G, h)
        sysm.w_obj = 1e-2
        x = _least_squares(sysm, x, 400)
    for w in (1e-4, 1e-6, 0.0):
        X, A, _, _ = sysm.unpack(x)
        sysm.ref = (X.copy(), A.copy())
        sysm.w_obj = w
        x = _least_squares(sysm, x, 200)
    return _result(
        per,
        paraboloid,
        sysm,
        x,
        {"symmetric": symmetric, "convex": convex, "objective": objective, "steps": int(steps)},
    )


def _result(per, paraboloid, sysm, x, options) -> ExactLift:
    X, A, G, h = sysm.unpack(x)
    r = sysm.fun(x)
    residual = float(np.abs(r[: sysm.n_eq]).max())
    hard = float(np.abs(r[sysm.n_eq : sysm.n_hard]).max(initial=0.0))
    pen = float(np.abs(r[sysm.n_hard : sysm.n_hard + 2 * sysm.Hc + sysm.F]).max(initial=0.0))
    problems = []
    if residual > EXACT_TOL:
        problems.append(
            f"no exact solution reached: planarity residual {residual:.2e} > {EXACT_TOL:.0e}"
        )
    if hard > 1e-10:
        problems.append(
            f"constraints violated ({'central symmetry, ' if sysm.symmetric else ''}area, gauge): {hard:.2e}"
        )
    if pen > 0 and options.get("convex"):
        problems.append("a corner reached the convexity bound")
    emb = embedding_problems(per, X, A)
    problems += emb
    th = np.degrees(corner_angles(per, X, A))
    ln = np.linalg.norm(_edge_vectors(per, X, A), axis=1)
    H = 2 * paraboloid.Q
    ident = signed_area_identity(per, X, A, G, H)
    # affine distance: RMS over vertices of |X - best affine image of the regular period| / L
    Z = np.column_stack([per.X - per.X.mean(0), np.ones(per.n_vertices)])
    M = np.linalg.lstsq(Z, X, rcond=None)[0]
    aff = float(np.sqrt(((X - Z @ M) ** 2).sum(1).mean()) / sysm.L)
    sym_def = 0.0
    by_class = {}
    if len(sysm.pairs):
        p = per.corner_points(X, A)
        d = (
            np.abs(
                p[sysm.pairs[:, 0]]
                + p[sysm.pairs[:, 1]]
                - p[sysm.pairs[:, 2]]
                - p[sysm.pairs[:, 3]]
            ).max(axis=1)
            / sysm.L
        )
        sym_def = float(d.max())
        cls = per.face_class[per.corner_face[sysm.pairs[:, 2]]]
        by_class = {str(c): float(d[cls == c].max()) for c in sorted(set(cls.tolist()))}
    stats = {
        "min_corner_deg": float(th.min()),
        "max_corner_deg": float(th.max()),
        "reflex_corners": int((th > 180 + 1e-9).sum()),
        "corners": int(len(th)),
        "edge_ratio": float(ln.max() / ln.min()),
        "affine_distance": aff,
        "central_symmetry_defect": sym_def,
        "symmetry_defect_by_class": by_class,
        "identity_sum": ident["sum"],
        "identity_expected": ident["expected"],
        "identity_relative_error": ident["relative_error"],
        "identity_areas": ident["areas"].tolist(),
        "period_vertices": per.n_vertices,
        "period_faces": per.n_faces,
    }
    stats["at_bounds"] = bool(pen > 0)  # an edge, corner or tile area rests on its penalty bound
    exact = residual <= EXACT_TOL and hard <= 1e-10
    return ExactLift(
        per,
        paraboloid,
        X,
        A,
        G,
        h,
        residual,
        exact,
        bool(th.max() < 180 - 1e-9),
        not emb,
        bool(sym_def < 1e-9 and len(sysm.pairs) > 0),
        options,
        [],
        problems,
        stats,
    )


#: rotations (degrees) of the regular tiling tried as direct starts at the target
START_ANGLES = (90, 0, 30, 60, 120, 150, 45, 135, 15, 75, 105, 165)
#: how many of them are tried before the best attempt is returned
MAX_STARTS = len(START_ANGLES)


def _quality(res: ExactLift, objective: str) -> tuple:
    """Sort key: valid first, then off the penalty bounds, then the objective's measure."""
    measure = (
        res.stats["affine_distance"] if objective == "affine" else res.stats["edge_ratio"]
    )  # nearest, fair
    return (not res.ok, res.stats.get("at_bounds", False), measure)


def _search(
    per, paraboloid, *, symmetric, convex, objective, steps, max_starts=None, ramp=True
) -> ExactLift:
    """Continuation from the rotational paraboloid, then direct solves at the target from the
    regular tiling rotated by :data:`START_ANGLES`; the first valid lift off the penalty bounds
    wins, else the best valid one; if none is valid (and ``ramp``), a milder paraboloid of the
    same kind is solved and its solution followed to the target; else the best attempt."""
    cands = [
        solve_lift(
            per, paraboloid, symmetric=symmetric, convex=convex, objective=objective, steps=steps
        )
    ]
    if cands[0].ok and not cands[0].stats["at_bounds"]:
        return cands[0]
    for ang in START_ANGLES[: max_starts or MAX_STARTS]:
        a = np.radians(ang)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        r = solve_lift(
            per,
            paraboloid,
            symmetric=symmetric,
            convex=convex,
            objective=objective,
            start=(per.X @ R.T, R @ per.A),
        )
        r.options["start_rotation_deg"] = ang
        cands.append(r)
        if r.ok and not r.stats["at_bounds"]:
            return r
    best = min(cands, key=lambda c: _quality(c, objective))
    if best.ok or not ramp:
        return best
    # none valid: solve a milder paraboloid of the same kind (the smaller |k| times 0.85, 0.5, 0.25), then
    # follow that solution to the target in small steps
    k = np.array([paraboloid.k1, paraboloid.k2], float)
    small = int(np.argmin(np.abs(k)))
    for factor in (0.85, 0.5, 0.25):
        km = k.copy()
        km[small] *= factor
        mild = Paraboloid(km[0], km[1], paraboloid.axes_angle)
        m = _search(
            per,
            mild,
            symmetric=symmetric,
            convex=convex,
            objective=objective,
            steps=steps,
            max_starts=max_starts,
            ramp=False,
        )
        if not m.ok:
            continue
        ks = np.linspace(km[small], k[small], 9)[1:]
        path = []
        for v in ks:
            kk = k.copy()
            kk[small] = v
            path.append(Paraboloid(kk[0], kk[1], paraboloid.axes_angle))
        trail = follow(m, path, symmetric=symmetric, convex=convex)
        if len(trail) == len(path) and trail[-1].ok:
            trail[-1].options.update({"objective": objective, "followed_from": mild.to_dict()})
            return trail[-1]
    return best


def _classes_even(per):
    return sorted(
        {
            c
            for c, k in zip(per.face_class.tolist(), per.face_counts.tolist())
            if k % 2 == 0 and k >= 4
        }
    )


def exact_lift(
    pattern,
    paraboloid: Paraboloid,
    *,
    convex: str = "prefer",
    symmetric: bool = False,
    objective: str = "nearest",
    period=(1, 1),
    steps: int = 8,
    max_starts: int | None = None,
    ramp: bool = True,
) -> ExactLift:
    """An exact embedded periodic lift of ``pattern`` with honest verdicts.

    Parameters
    ----------
    pattern : str or PeriodicTiling
    paraboloid : Paraboloid
    convex : {'prefer', 'require', 'ignore'}
        'prefer': a convex lift if one is found, else a non-convex one with the reason
        (the signed-area identity for 3-valent patterns with k1 k2 <= 0); 'require': the
        convex attempt only.
    symmetric : bool
        Ask for centrally symmetric even tiles; if no exact lift keeps them, the verdict
        says that the central symmetry had to go and the unconstrained lift is returned.
    objective, steps : see :func:`solve_lift`
    period : (m1, m2)
        Solve on an m1 x m2 supercell (more freedom: translates may differ).
    max_starts : int, optional
        How many rotated direct starts to try (default :data:`MAX_STARTS`).
    ramp : bool
        If no start gives a valid lift, solve a milder paraboloid and follow it to the target.
    """
    if convex not in ("prefer", "require", "ignore"):
        raise AnalysisError(f"convex must be prefer, require or ignore, got {convex!r}")
    per = periodic_pattern(pattern) if isinstance(pattern, str) else pattern
    per = per.supercell(*period)
    H = 2 * paraboloid.Q
    verdicts = []
    if paraboloid.kind == "elliptic":
        impossible = inscribed_angle_verdict(per)
        if impossible:  # proven: report the best attempt of one continuation, with the reason
            res = solve_lift(
                per, paraboloid, symmetric=symmetric, convex=False, objective=objective, steps=steps
            )
            res.verdicts = [impossible]
            if res.ok:  # cannot happen if the argument holds; say so rather than hide it
                res.verdicts.append("(yet the solver found one: the angle argument needs review)")
            return res
    forbidden = convexity_verdict(per, H) if convex != "ignore" else None
    tries = []
    if convex != "ignore" and forbidden is None:
        tries.append(("convex", True))
    if convex != "require" or forbidden is not None:
        tries.append(("any", False))
    if forbidden:
        verdicts.append("no convex exact solution: " + forbidden)
    best = None
    search_objective = "nearest" if objective == "fair" else objective  # fair: refine a found lift
    for label, cvx in tries:
        # the convex attempt is a preference: fewer starts, no ramp
        res = _search(
            per,
            paraboloid,
            symmetric=symmetric,
            convex=cvx,
            objective=search_objective,
            steps=steps,
            max_starts=min(max_starts or MAX_STARTS, 4) if cvx else max_starts,
            ramp=ramp and not cvx,
        )
        if symmetric and not res.ok:
            free = _search(
                per,
                paraboloid,
                symmetric=False,
                convex=cvx,
                objective=search_objective,
                steps=steps,
                max_starts=max_starts,
                ramp=ramp,
            )
            if free.ok:
                lost = [c for c, d in free.stats["symmetry_defect_by_class"].items() if d > 1e-9]
                kept = [c for c, d in free.stats["symmetry_defect_by_class"].items() if d <= 1e-9]
                verdicts.append(
                    "central symmetry had to go: no exact lift with every even tile centrally "
                    "symmetric was found"
                    + (" with convex tiles" if cvx else "")
                    + f"; in the lift returned the {', '.join(lost)} tiles are not"
                    + (f" (the {', '.join(kept)} tiles still are)" if kept else "")
                )
                res = free
        if res.ok and (not cvx or res.convex):
            best = res
            break
        if label == "convex":
            best_res = (
                f"the best convex attempt has planarity residual {res.residual:.1e}"
                if res.residual > EXACT_TOL
                else "the exact attempts are not embedded or not convex"
            )
            verdicts.append(
                "no convex exact solution found by continuation and rotated starts ("
                + best_res
                + "); not proven impossible: the signed-area identity decides "
                "only 3-valent patterns"
            )
        best = res if best is None else best
    if objective == "fair" and best.ok:  # move along the solution family towards even edges
        sym = best.options.get("symmetric", False)
        cvx = best.options.get("convex", False)
        ref = solve_lift(
            per, paraboloid, symmetric=sym, convex=cvx, objective="fair", start=(best.X, best.A)
        )
        if (
            ref.ok
            and ref.stats["edge_ratio"] < best.stats["edge_ratio"]
            and (ref.convex or not best.convex)
        ):
            ref.verdicts = best.verdicts
            best = ref
    if convex == "require" and forbidden:
        best.problems.append("convex tiles required: " + forbidden)
    if not best.ok:
        verdicts.append(
            f"no exact embedded lift found (continuation, {len(START_ANGLES[: max_starts or MAX_STARTS])} "
            "rotated starts"
            + (", a milder-curvature ramp" if ramp else "")
            + f"; best planarity residual {best.residual:.1e}); not proven impossible"
        )
    best.verdicts = verdicts + best.verdicts
    if (
        symmetric
        and best.ok
        and not best.symmetric
        and not any("symmetry" in v for v in best.verdicts)
    ):
        best.verdicts.append("central symmetry had to go")
    return best


def follow(start: ExactLift, paraboloids, *, symmetric: bool = False, convex: bool = False) -> list:
    """Follow an exact lift continuously through a sequence of paraboloids.

    Each target is solved from the previous solution (``objective='nearest'``), so small
    steps trace one branch of the solution family, e.g. from a hyperbolic lift through the
    cylinder to an elliptic one.

    Parameters
    ----------
    start : ExactLift
    paraboloids : iterable of Paraboloid
        The path, in order (steps small enough that consecutive solutions are close).

    Returns
    -------
    list of ExactLift
        One per target; the path stops at the first target without an exact embedded lift
        (that one is included, with its problems).
    """
    out = []
    cur = start
    for par in paraboloids:
        cur = solve_lift(
            start.period,
            par,
            symmetric=symmetric,
            convex=convex,
            objective="nearest",
            start=(cur.X, cur.A),
        )
        out.append(cur)
        if not cur.ok:
            break
    return out

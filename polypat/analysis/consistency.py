"""Consistency of a planar tiling with a paraboloid (paper section 3.1 and Appendix).

A tiling is *consistent* with ``z = p^T Q p`` if for every primal edge
``p_ij`` and the dual edge ``c_ij`` between the conic centers of its two tiles

1. conjugacy:  ``<p_ij, c_ij> = 0`` in the induced metric ``<a, b> = a^T Q b``;
2. bisection:  the line through ``c_i, c_j`` passes through the midpoint of ``p_ij``.

By the Appendix's theorem this holds iff every tile lifts to a planar polygon.

The *conic center* of a tile is the projection of the center of the conic in
which the tile's supporting plane cuts the paraboloid. It is computed by a
least-squares fit of ``|p - c|^2 = gamma`` (``|a|^2 = <a, a>``) to the tile's
vertices, which is linear: lifting ``p`` and fitting the plane
``z = 2 <c, p> + delta`` (Lemma 3: the plane's slope is ``2 Q c``). The fit
residual is therefore exactly the vertical distance of the lifted vertices to
the fitted plane. On a cylinder (singular Q) the center is undetermined along
the ruling; that component is taken from ``hint`` (default: the tile's
Euclidean circumcenter).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..mesh import PolyMesh
from .lifting import AnalysisError, Paraboloid, planar_coordinates

__all__ = [
    "ConicFit",
    "conic_fit",
    "circumcenters",
    "ConsistencyReport",
    "consistency",
    "halfedge_defects",
    "DEFAULT_TOL",
]

#: defects below this count as zero (dimensionless, see :class:`ConsistencyReport`)
DEFAULT_TOL = 1e-9


@dataclass
class ConicFit:
    """Per-tile conic ``|p - c|^2 = gamma`` fitted to the tile's vertices.

    Attributes
    ----------
    centers : (F, 2) conic centers ``c``
    gamma : (F,) ``gamma`` (its sign tells the branch of a hyperbola)
    residual : (F,) max vertical distance of the lifted vertices to the plane
        through the lifted conic, divided by ``scale * L^2`` (L: mean edge).
        0 for triangles; < 1e-12 means the tile lifts to a planar polygon.
    slope : (F, 2) half the gradient of that plane, ``Q c`` (defined even on cylinders)
    """

    centers: np.ndarray
    gamma: np.ndarray
    residual: np.ndarray
    slope: np.ndarray


def _face_groups(mesh: PolyMesh):
    counts = mesh.face_counts
    for k in np.unique(counts):
        sel = np.flatnonzero(counts == k)
        idx = mesh.face_offsets[sel][:, None] + np.arange(k)[None, :]
        yield sel, mesh.face_indices[idx]


def _fit(mesh: PolyMesh, P: np.ndarray, Q: np.ndarray, hint: np.ndarray | None):
    F = mesh.n_faces
    centers, gamma, res, slope = np.zeros((F, 2)), np.zeros(F), np.zeros(F), np.zeros((F, 2))
    evals, evecs = np.linalg.eigh(Q)
    scale = np.abs(evals).max()
    keep = np.abs(evals) > 1e-12 * scale
    Qpinv = (evecs[:, keep] / evals[keep]) @ evecs[:, keep].T
    K = evecs[:, ~keep]  # kernel (ruling) basis, (2, 0) or (2, 1)
    L = _mean_edge(mesh, P)
    for sel, vid in _face_groups(mesh):
        X = P[vid]  # (m, k, 2)
        c0 = X.mean(axis=1)
        D = X - c0[:, None, :]
        h = np.einsum("mki,ij,mkj->mk", D, Q, D)
        A = np.concatenate([2 * D, np.ones(D.shape[:2] + (1,))], axis=2)  # (m, k, 3)
        AtA = np.einsum("mki,mkj->mij", A, A)
        Atb = np.einsum("mki,mk->mi", A, h)
        # tiny ridge keeps degenerate (e.g. collinear) tiles from producing NaN
        AtA += (
            1e-14
            * np.eye(3)[None]
            * np.maximum(np.trace(AtA, axis1=1, axis2=2), 1e-300)[:, None, None]
        )
        sol = np.linalg.solve(AtA, Atb[..., None])[..., 0]
        w = sol[:, :2]  # sol[:, 2]: the conic's constant term
        fit = np.einsum("mki,mi->mk", A, sol)
        res[sel] = np.abs(fit - h).max(axis=1) / (scale * L * L) if L > 0 else 0.0
        c = c0 + w @ Qpinv.T
        if K.shape[1]:
            ref = c0 if hint is None else hint[sel]
            c = c + ((ref - c) @ K) @ K.T
        centers[sel] = c
        slope[sel] = w + c0 @ Q.T
        g = np.einsum("mki,ij,mkj->mk", X - c[:, None, :], Q, X - c[:, None, :])
        gamma[sel] = g.mean(axis=1)
    return ConicFit(centers, gamma, res, slope)


def _mean_edge(mesh: PolyMesh, P: np.ndarray) -> float:
    e = mesh.edges
    if len(e) == 0:
        return 0.0
    return float(np.linalg.norm(P[e[:, 1]] - P[e[:, 0]], axis=1).mean())


def circumcenters(mesh: PolyMesh, xy=None) -> np.ndarray:
    """(F, 2) Euclidean (least-squares) circumcenters: the conic centers for ``Q = I``."""
    P = planar_coordinates(mesh) if xy is None else np.asarray(xy, float)
    return _fit(mesh, P, np.eye(2), None).centers


def conic_fit(mesh: PolyMesh, paraboloid: Paraboloid, xy=None, *, hint=None) -> ConicFit:
    """Fit every tile's conic ``|p - c|^2 = gamma`` in the paraboloid's metric.

    Parameters
    ----------
    mesh : PolyMesh
        Planar tiling (z = 0), or pass ``xy``.
    paraboloid : Paraboloid
    xy : (n, 2) array, optional
        Planar vertex positions overriding the mesh's.
    hint : (F, 2) array, optional
        Centers to use along the ruling of a cylinder (default: circumcenters).
    """
    P = planar_coordinates(mesh) if xy is None else np.asarray(xy, float)
    if hint is None and paraboloid.kind == "cylindrical":
        hint = circumcenters(mesh, P)
    return _fit(mesh, P, paraboloid.Q, None if hint is None else np.asarray(hint, float))


def halfedge_defects(mesh: PolyMesh, Q: np.ndarray, P: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Per halfedge (corner) of face f: ``<p_j - p_i, (p_i + p_j)/2 - c_f>`` (Lemma 2's form).

    Zero iff ``|p_i - c_f| = |p_j - c_f|`` in the metric; zero on every halfedge of
    every tile iff the tiling is consistent with centers ``C``.
    """
    f = mesh.corner_face
    i = mesh.face_indices
    j = mesh.face_indices[mesh.next_corner]
    pij = P[j] - P[i]
    mij = 0.5 * (P[i] + P[j]) - C[f]
    return np.einsum("hi,ij,hj->h", pij, Q, mij)


@dataclass
class ConsistencyReport:
    """Per-edge conjugacy and bisection defects of a tiling against a paraboloid.

    All defects are dimensionless:

    ``conjugacy``  ``<p_ij, c_ij> / (scale |p_ij| |c_ij|)`` (a cosine in the metric's units),
    ``bisection``  distance of the midpoint of ``p_ij`` to the line ``c_i c_j``, over ``|p_ij|``
                   (on a cylinder, where the Appendix's argument needs k1 k2 != 0, Lemma 2's
                   metric form ``max_c |<p_ij, m_ij - c>| / (scale |p_ij| |m_ij - c|)`` instead),
    ``face_residual`` see :class:`ConicFit`.

    Only interior edges (two tiles) have a dual edge; boundary tiles are covered
    by ``face_residual``.
    """

    paraboloid: Paraboloid
    edges: np.ndarray  # (m,) edge indices (interior edges)
    edge_vertices: np.ndarray  # (m, 2)
    edge_faces: np.ndarray  # (m, 2)
    conjugacy: np.ndarray
    bisection: np.ndarray
    centers: np.ndarray  # (F, 2)
    face_residual: np.ndarray  # (F,)
    tol: float = DEFAULT_TOL
    info: dict = field(default_factory=dict)

    @property
    def consistent(self) -> bool:
        """Every defect below ``tol``."""
        return bool(self.max_defect() < self.tol)

    def max_defect(self) -> float:
        vals = [np.abs(self.conjugacy), np.abs(self.bisection), self.face_residual]
        vals = [v[np.isfinite(v)] for v in vals]
        m = max((float(v.max()) for v in vals if v.size), default=0.0)
        bad = any(
            (~np.isfinite(v)).any() for v in (self.conjugacy, self.bisection, self.face_residual)
        )
        return float("inf") if bad else m

    def summary(self) -> dict:
        def mx(a):
            a = np.abs(a)
            return float(a.max()) if a.size else 0.0

        return {
            "paraboloid": self.paraboloid.to_dict(),
            "consistent": self.consistent,
            "tol": self.tol,
            "interior_edges": int(len(self.edges)),
            "max_conjugacy_defect": mx(self.conjugacy),
            "max_bisection_defect": mx(self.bisection),
            "max_face_residual": mx(self.face_residual),
            **self.info,
        }

    def rows(self) -> list[dict]:
        """The per-edge table: one dict per interior edge."""
        return [
            {
                "edge": int(e),
                "vertices": [int(a), int(b)],
                "faces": [int(f), int(g)],
                "conjugacy": float(cj),
                "bisection": float(bs),
            }
            for e, (a, b), (f, g), cj, bs in zip(
                self.edges, self.edge_vertices, self.edge_faces, self.conjugacy, self.bisection
            )
        ]

    def to_dict(self, rows: bool = True) -> dict:
        out = self.summary()
        if rows:
            out["edges"] = self.rows()
            out["faces"] = [
                {"face": int(f), "center": [float(x), float(y)], "residual": float(r)}
                for f, ((x, y), r) in enumerate(zip(self.centers, self.face_residual))
            ]
        return out


def consistency(
    mesh: PolyMesh, paraboloid: Paraboloid, *, xy=None, centers=None, tol: float = DEFAULT_TOL
) -> ConsistencyReport:
    """Check conjugacy and bisection of every primal/dual edge pair.

    Parameters
    ----------
    mesh : PolyMesh
        Planar tiling in z = 0 (or pass ``xy``).
    paraboloid : Paraboloid
    xy : (n, 2) array, optional
        Planar vertex positions overriding the mesh's.
    centers : (F, 2) array, optional
        Dual vertices to test against (e.g. the fixed centers of a deformation);
        default: the fitted conic centers (:func:`conic_fit`).
    tol : float
        Threshold of :attr:`ConsistencyReport.consistent`.
    """
    P = planar_coordinates(mesh) if xy is None else np.asarray(xy, float)
    fit = conic_fit(mesh, paraboloid, P, hint=centers)
    C = fit.centers if centers is None else np.asarray(centers, float)
    if C.shape != (mesh.n_faces, 2):
        raise AnalysisError(f"centers must have shape ({mesh.n_faces}, 2), got {C.shape}")
    ef = mesh.edge_faces
    inner = np.flatnonzero((ef[:, 0] >= 0) & (ef[:, 1] >= 0))
    E = mesh.edges[inner]
    F2 = ef[inner]
    pij = P[E[:, 1]] - P[E[:, 0]]
    cij = C[F2[:, 1]] - C[F2[:, 0]]
    mid = 0.5 * (P[E[:, 0]] + P[E[:, 1]])
    lp = np.linalg.norm(pij, axis=1)
    lc = np.linalg.norm(cij, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        conj = paraboloid.metric(pij, cij) / (paraboloid.scale * lp * lc)
        rel = mid - C[F2[:, 0]]
        bis = (cij[:, 0] * rel[:, 1] - cij[:, 1] * rel[:, 0]) / (lc * lp)
    if paraboloid.kind == "cylindrical":
        # the Appendix assumes k1 k2 != 0; on a cylinder the dual line need not pass through
        # the Euclidean midpoint: what planarity needs is Lemma 2's metric form
        # <p_ij, m_ij - c> = 0 for both centers (e.g. rail edges along the ruling satisfy it anywhere)
        ref = np.maximum(
            np.maximum(
                np.linalg.norm(mid - C[F2[:, 0]], axis=1), np.linalg.norm(mid - C[F2[:, 1]], axis=1)
            ),
            lp,
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            bis = np.maximum(
                np.abs(paraboloid.metric(pij, mid - C[F2[:, 0]])),
                np.abs(paraboloid.metric(pij, mid - C[F2[:, 1]])),
            ) / (paraboloid.scale * lp * ref)
    # coincident centers (two tiles on one conic, e.g. the two halves of a rectangle):
    # conjugacy holds trivially; "bisection" then asks the common center to lie on the
    # edge's bisector in the metric (Lemma 2's form)
    same = lc <= 1e-9 * np.maximum(lp, 1e-300)
    if same.any():
        rel0 = mid[same] - C[F2[same, 0]]
        lm = np.maximum(np.linalg.norm(rel0, axis=1), lp[same])
        conj[same] = 0.0
        bis[same] = paraboloid.metric(pij[same], rel0) / (paraboloid.scale * lp[same] * lm)
    return ConsistencyReport(paraboloid, inner, E, F2, conj, bis, C, fit.residual, tol)

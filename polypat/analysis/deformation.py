"""Curvature-driven deformation of a planar tiling (paper sections 3.2 and 3.3).

Given a planar tiling, a paraboloid and a strip direction ``d``, move the
primal vertices so that the tiling becomes *consistent* (every tile lifts to a
planar polygon) while the dual centers stay fixed:

* every vertex moves along one direction ``n`` "orthogonal to the strip axis".
  polypat takes ``n`` *conjugate* to ``d`` (``<n, d> = 0``): for strips along
  a principal direction (the paper's setting) this is the Euclidean
  perpendicular, for other strip directions it is the only choice that keeps
  the tile symmetric under the affine reflection in its strip axis. On a
  cylinder with strips along the ruling every direction is conjugate and the
  Euclidean perpendicular is used (the paper's ``y . u = 0``).
* the dual (conic) centers are the tiles' circumcenters and stay fixed, except
  for the tile classes listed in ``free`` which may slide along ``n`` -- the
  paper's fix for (4,6,12), whose hexagon centers must line up with the
  oblique quads (Fig. 9).
* the equations are the Appendix's Lemma 2 on every halfedge:
  ``<p_j - p_i, (p_i + p_j)/2 - c_f> = 0``, i.e. both endpoints of every edge
  of tile f are equidistant from ``c_f`` in the metric. On interior edges this
  is exactly conjugacy + bisection, and with ``d`` not parallel to the dual
  edge bisection forces ``u_i = -u_j`` (the paper's symmetry constraint).
  Boundary tiles get the same equations, so they are consistent too.

The equations are quadratic in the displacements; they are solved by sparse
Gauss-Newton (``scipy.optimize.least_squares``) along the path from the
rotational paraboloid (where the undeformed tiling is already consistent) to
the target, so the solution is the continuous deformation the paper draws
(Fig. 12: rotational -> cylinder -> hyperbolic) and not a degenerate one.

Invalid configurations -- a strip direction that is asymptotic
(self-conjugate) on a hyperbolic paraboloid -- raise :class:`InvalidStripError`.
A configuration that is valid but for which the construction has no exact
solution is reported (``Deformation.consistent`` False, with the residual),
never returned as if it worked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..mesh import PolyMesh
from ..metrics import planarity
from ..provenance import TILE_TYPE
from .consistency import (
    DEFAULT_TOL,
    ConsistencyReport,
    circumcenters,
    consistency,
    halfedge_defects,
)
from .lifting import AnalysisError, InvalidStripError, Paraboloid, lift, planar_coordinates

__all__ = ["Deformation", "deform", "strip_vector", "tile_classes", "candidate_strip_directions"]


def strip_vector(strips, paraboloid: Paraboloid) -> np.ndarray:
    """Unit strip direction from ``'canonical'`` (the flatter principal direction,
    i.e. the ruling of a cylinder), an angle in degrees against the tiling's x
    axis, or a 2-vector."""
    if strips is None or (isinstance(strips, str) and strips.strip().lower() == "canonical"):
        return paraboloid.principal_direction("flat")
    if isinstance(strips, str):
        try:
            strips = float(strips)
        except ValueError:
            raise AnalysisError(
                f"strip direction must be 'canonical' or an angle in degrees, got {strips!r}"
            ) from None
    arr = np.asarray(strips, dtype=float)
    if arr.ndim == 0:
        a = np.radians(float(arr))
        return np.array([np.cos(a), np.sin(a)])
    if arr.shape != (2,) or not np.isfinite(arr).all() or np.linalg.norm(arr) == 0:
        raise AnalysisError(f"strip direction must be a nonzero 2-vector, got {strips!r}")
    return arr / np.linalg.norm(arr)


def tile_classes(mesh: PolyMesh) -> np.ndarray:
    """(F,) str class of each tile: ``face_data['polypat:tile_type']`` or the degree."""
    if TILE_TYPE in mesh.face_data:
        return np.asarray(mesh.face_data[TILE_TYPE]).astype(str)
    return np.array([f"{k}-gon" for k in mesh.face_counts])


def candidate_strip_directions(mesh: PolyMesh, xy=None) -> np.ndarray:
    """Distinct directions (degrees in [0, 180)) of the dual edges between tile centers.

    Straight strips run along one of these; they are the natural angles to try
    for ``axes_angle`` / ``strips``. Sorted by how many dual edges share them.
    """
    P = planar_coordinates(mesh) if xy is None else np.asarray(xy, float)
    C = circumcenters(mesh, P)
    ef = mesh.edge_faces
    ok = (ef[:, 0] >= 0) & (ef[:, 1] >= 0)
    c = C[ef[ok, 1]] - C[ef[ok, 0]]
    ang = np.round(np.degrees(np.arctan2(c[:, 1], c[:, 0])) % 180.0, 6) % 180.0
    vals, counts = np.unique(ang, return_counts=True)
    return vals[np.argsort(-counts, kind="stable")]


@dataclass
class Deformation:
    """Result of :func:`deform`.

    Attributes
    ----------
    mesh : PolyMesh
        The deformed planar tiling (z = 0).
    lifted : PolyMesh
        ``mesh`` lifted onto the paraboloid.
    original : PolyMesh
    paraboloid : Paraboloid
    strip_direction, move_direction : (2,) unit vectors ``d`` and ``n``
    centers : (F, 2) dual centers after the deformation (fixed ones unchanged)
    free_faces : (F,) bool, tiles whose centers were allowed to move
    free_classes : list of str, their tile classes
    displacement : (n,) signed displacement of each vertex along ``n``
    report : ConsistencyReport of the result against ``centers``
    residual : max |Lemma-2 defect| / (scale L^2) over all halfedges
    problems : list of str, why the result is not a valid consistent tiling (empty if it is)
    info : dict
    """

    mesh: PolyMesh
    lifted: PolyMesh
    original: PolyMesh
    paraboloid: Paraboloid
    strip_direction: np.ndarray
    move_direction: np.ndarray
    centers: np.ndarray
    free_faces: np.ndarray
    free_classes: list
    displacement: np.ndarray
    report: ConsistencyReport
    residual: float
    problems: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def consistent(self) -> bool:
        """Exactly consistent and non-degenerate."""
        return not self.problems

    def summary(self) -> dict:
        return {
            "paraboloid": self.paraboloid.to_dict(),
            "strip_direction_deg": float(
                np.degrees(np.arctan2(*self.strip_direction[::-1])) % 180.0
            ),
            "move_direction_deg": float(np.degrees(np.arctan2(*self.move_direction[::-1])) % 180.0),
            "consistent": self.consistent,
            "problems": list(self.problems),
            "residual": float(self.residual),
            "free_classes": list(self.free_classes),
            "max_displacement": float(np.abs(self.displacement).max(initial=0.0)),
            "max_lifted_planarity": float(self.info.get("max_lifted_planarity", np.nan)),
            **{k: v for k, v in self.info.items() if k != "max_lifted_planarity"},
        }


def _solve(mesh, P0, C0, free, paraboloid, d, steps, x0=None):
    """Continuation + Gauss-Newton; returns (P, C, t, n, residual)."""
    from scipy.optimize import least_squares  # lazy: scipy: start-up cost
    from scipy.sparse.linalg import lsmr  # lazy: scipy: start-up cost

    V = mesh.n_vertices
    fidx = np.flatnonzero(free)
    col = np.full(mesh.n_faces, -1, dtype=np.int64)
    col[fidx] = V + np.arange(len(fidx))
    f = mesh.corner_face
    i = mesh.face_indices
    j = mesh.face_indices[mesh.next_corner]
    nh = len(f)
    rows = np.arange(nh)
    hf = col[f] >= 0
    J_rows = np.concatenate([rows, rows, rows[hf]])
    J_cols = np.concatenate([i, j, col[f][hf]])
    L = float(np.linalg.norm(P0[mesh.edges[:, 1]] - P0[mesh.edges[:, 0]], axis=1).mean())
    norm = 1.0 / (paraboloid.scale * L * L)
    x = np.zeros(V + len(fidx)) if x0 is None else np.array(x0, dtype=float)
    n = paraboloid.conjugate(d)
    ss = np.linspace(0.0, 1.0, max(int(steps), 1) + 1)[1:]
    for s in ss:
        par = paraboloid.blend(s)
        if s < 1.0 and par.is_asymptotic(d, 1e-3) and np.linalg.norm(par.Q @ d) > 1e-9 * par.scale:
            continue  # an intermediate asymptotic configuration: step over it
        Q = par.Q
        n = par.conjugate(d)

        def unpack(x, n=n):
            P = P0 + x[:V, None] * n
            C = C0.copy()
            C[fidx] += x[V:, None] * n
            return P, C

        def fun(x, Q=Q, unpack=unpack):
            P, C = unpack(x)
            return halfedge_defects(mesh, Q, P, C) * norm

        def jac(x, Q=Q, n=n, unpack=unpack):
            P, C = unpack(x)
            pij = P[j] - P[i]
            mij = 0.5 * (P[i] + P[j]) - C[f]
            a = mij @ Q @ n
            b = 0.5 * (pij @ Q @ n)
            vals = np.concatenate([-a + b, a + b, -(2 * b)[hf]]) * norm
            return sp.csr_matrix((vals, (J_rows, J_cols)), shape=(nh, len(x)))

        # Gauss-Newton converges in a handful of evaluations when an exact solution exists;
        # the cap only bounds the time spent on configurations without one
        sol = least_squares(
            fun, x, jac=jac, method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=40
        )
        x = sol.x
    # Where the equations leave freedom (on a cylinder: where the primal rulings sit), take
    # the solution closest to the original tiling, as the paper does: project the
    # displacements onto the row space of the Jacobian (min-norm), then polish.
    Jx = jac(x)
    y = lsmr(Jx, Jx @ x, atol=1e-14, btol=1e-14, maxiter=20 * Jx.shape[1])[0]
    if np.linalg.norm(y - x) > 1e-12 * max(np.linalg.norm(x), 1.0):
        sol = least_squares(
            fun, y, jac=jac, method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=30
        )
        if np.abs(sol.fun).max(initial=0.0) <= max(np.abs(fun(x)).max(initial=0.0), 1e-13):
            x = sol.x
    P, C = unpack(x)
    r = float(np.abs(fun(x)).max(initial=0.0))
    return P, C, x, n, r


def _signed_areas(mesh: PolyMesh, P: np.ndarray) -> np.ndarray:
    a = mesh.face_indices
    b = mesh.face_indices[mesh.next_corner]
    A = np.zeros(mesh.n_faces)
    np.add.at(A, mesh.corner_face, 0.5 * (P[a, 0] * P[b, 1] - P[b, 0] * P[a, 1]))
    return A


def _problems(mesh, P0, P, residual, tol) -> list:
    out = []
    if not np.isfinite(residual) or residual > tol:
        out.append(
            f"no exact solution: residual {residual:.2e} > {tol:.0e} (the construction does not "
            "make this tiling consistent for this strip direction)"
        )
    A0, A = _signed_areas(mesh, P0), _signed_areas(mesh, P)
    ratio = A / np.where(A0 != 0, A0, 1.0)
    if (ratio <= 1e-6).any():
        out.append(
            f"degenerate: {int((ratio <= 1e-6).sum())} tile(s) collapsed or flipped "
            f"(min area ratio {ratio.min():.2e})"
        )
    # tiles must not overlap: around every interior vertex the tile angles sum to 360 degrees
    v = mesh.face_indices
    a = P[mesh.face_indices[mesh.next_corner]] - P[v]
    b = P[mesh.face_indices[mesh.prev_corner]] - P[v]
    ang = np.mod(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1)), 2 * np.pi)
    total = np.bincount(v, weights=ang, minlength=mesh.n_vertices)
    inner = ~mesh.boundary_vertex_mask
    folded = inner & (np.abs(total - 2 * np.pi) > 1e-6)
    if folded.any():
        out.append(
            f"folded: the tiles overlap around {int(folded.sum())} interior vertex(es) "
            "(angles do not sum to 360 degrees)"
        )
    e = mesh.edges
    l0 = np.linalg.norm(P0[e[:, 1]] - P0[e[:, 0]], axis=1)
    l1 = np.linalg.norm(P[e[:, 1]] - P[e[:, 0]], axis=1)
    if (l1 <= 1e-6 * l0).any():
        out.append(f"degenerate: {int((l1 <= 1e-6 * l0).sum())} edge(s) collapsed")
    return out


def deform(
    mesh: PolyMesh,
    paraboloid: Paraboloid,
    strips="canonical",
    *,
    free="auto",
    steps: int = 6,
    tol: float = DEFAULT_TOL,
    strict: bool = False,
) -> Deformation:
    """Deform a planar semi-regular tiling so that it lifts to planar tiles on ``paraboloid``.

    Parameters
    ----------
    mesh : PolyMesh
        Planar tiling in z = 0 whose tiles are cyclic (a semi-regular pattern).
    paraboloid : Paraboloid
    strips : 'canonical', float or (2,) array
        Strip direction ``d``: 'canonical' = the flatter principal direction (the
        ruling of a cylinder, as in the paper's Fig. 8), or an angle in degrees
        in the tiling's frame.
    free : 'auto', None, or iterable of str
        Tile classes (:func:`tile_classes`) whose centers may slide along ``n``.
        None: all centers fixed (the paper's construction as written). 'auto':
        all fixed first; if that has no exact, non-degenerate solution, free one
        class at a time (vertex tiles first, as the paper does for (4,6,12)) and
        keep the first that works.
    steps : int
        Continuation steps from the rotational paraboloid.
    tol : float
        Residual below which the result counts as exact.
    strict : bool
        Raise :class:`AnalysisError` instead of returning an inconsistent result.

    Raises
    ------
    InvalidStripError
        ``d`` is an asymptotic direction of a hyperbolic paraboloid.
    """
    P0 = planar_coordinates(mesh)
    d = strip_vector(strips, paraboloid)
    n = paraboloid.conjugate(d)
    if (
        paraboloid.is_asymptotic(d, 1e-6)
        and np.linalg.norm(paraboloid.Q @ d) > 1e-9 * paraboloid.scale
        or abs(d[0] * n[1] - d[1] * n[0]) < 1e-6
    ):
        ang = [
            f"{np.degrees(np.arctan2(a[1], a[0])) % 180:.4g}"
            for a in paraboloid.asymptotic_directions()
        ]
        raise InvalidStripError(
            f"strip direction {np.degrees(np.arctan2(d[1], d[0])) % 180:.4g} deg is an asymptotic "
            f"(self-conjugate) direction of the {paraboloid.kind} paraboloid: the vertices would have to "
            f"move along the strip axis itself (asymptotic directions: {', '.join(ang)} deg)"
        )
    C0 = circumcenters(mesh, P0)
    classes = tile_classes(mesh)
    if free == "auto":
        uniq = sorted(set(classes.tolist()), key=lambda c: (not c.startswith("vertex-"), len(c), c))
        attempts = [()] + [(c,) for c in uniq]
    elif free is None:
        attempts = [()]
    else:
        wanted = tuple(str(c) for c in ([free] if isinstance(free, str) else free))
        unknown = sorted(set(wanted) - set(classes.tolist()))
        if unknown:
            raise AnalysisError(
                f"unknown tile class(es) {', '.join(unknown)}; this tiling has "
                f"{', '.join(sorted(set(classes.tolist())))}"
            )
        attempts = [wanted]
    best = None
    tried = []
    for cls in attempts:
        mask = np.isin(classes, list(cls)) if cls else np.zeros(mesh.n_faces, bool)
        P, C, x, n_end, r = _solve(mesh, P0, C0, mask, paraboloid, d, steps)
        probs = _problems(mesh, P0, P, r, tol)
        tried.append({"free": list(cls), "residual": r, "problems": probs})
        cand = (P, C, x, n_end, r, mask, list(cls), probs)
        if best is None or (not probs) or (best[7] and r < best[4]):
            if best is None or best[7]:
                best = cand
        if not probs:
            break
    P, C, x, n_end, r, mask, cls, probs = best
    out = mesh.with_vertices(np.column_stack([P, np.zeros(len(P))]))
    out.metadata["analysis"] = {
        "paraboloid": paraboloid.to_dict(),
        "strip_direction": d.tolist(),
        "free_classes": cls,
    }
    lifted = lift(out, paraboloid)
    report = consistency(out, paraboloid, centers=C, tol=tol)

    info = {
        "attempts": tried,
        "max_lifted_planarity": float(planarity(lifted).max(initial=0.0)),
        "max_lifted_planarity_before": float(planarity(lift(mesh, paraboloid)).max(initial=0.0)),
    }
    res = Deformation(
        out,
        lifted,
        mesh,
        paraboloid,
        d,
        n_end,
        C,
        mask,
        cls,
        x[: mesh.n_vertices],
        report,
        r,
        probs,
        info,
    )
    if strict and probs:
        raise AnalysisError("deformation failed: " + "; ".join(probs))
    return res

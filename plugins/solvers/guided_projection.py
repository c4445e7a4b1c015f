"""Guided projection: regularized Gauss-Newton with Levenberg-Marquardt step control.

Each iteration:

1. ``problem.update(x)`` -- terms re-estimate their per-iteration constants (closest
   points and normals on the reference, barycenters and normals of Eq. 9) and refit
   auxiliary variables (face normals).
2. Linearize: weighted residuals ``r`` and Jacobian ``J`` in a fixed CSR pattern
   (only the values change), inequality slacks eliminated exactly by row weights.
3. Solve ``min |r + J dx|^2 + (beta + mu) |dx|^2`` (beta = 1e-6 is the paper's Eq. 4
   damping, ``mu`` the adaptive LM term). The eliminated variable blocks (face
   normals; 3x3-block-diagonal in ``J^T J``) are removed by a Schur complement, so the
   factorized matrix is over the vertex coordinates (and kept auxiliary blocks) only::

       [A  B] [dK]   [gK]        S = A - B D^-1 B^T
       [B' D] [dL] = [gL]   ->   S dK = gK - B D^-1 gL,   dL = D^-1 (gL - B' dK)

4. Step control: evaluate the energy at ``x + dx`` with the same constants; accept if
   it did not rise, then update ``mu`` from the gain ratio (actual / predicted decrease,
   Nielsen's rule); else (with ``backtrack``) try ``x + dx/2``, ``x + dx/4``, accepted
   with ``mu *= 2``; else ``mu *= 2, 4, 8, ...`` and solve again. A step moving
   a vertex farther than ``max_step`` mean edges is rejected the same way. Without
   this control faces fold into bow-ties and flip (measured).
5. Continuation: if the max planarity stalls above the tolerance, the weights of planarity
   and the degeneracy terms are raised x3 (up to 100x; closeness, boundary and regularizers
   keep theirs); see ``GuidedProjection(continuation=...)``. If it still stalls with those
   weights at their limit, the regularizers are weakened /3 each time (``fade_regularizers``).
6. Stop when max planarity < tolerance, no folded corner (term ``defects``) and (with
   ``settle=True``, the default) the largest vertex step < step tolerance or the energy
   stalls (relative change < ``energy_tolerance``), or ``settle_iterations`` iterations
   after the first such iterate; after ``iterations`` accepted steps; or when no step is
   accepted with ``mu`` at its maximum. Non-finite values never reach the returned iterate.
7. Return the *best planar healthy iterate*: an iterate is healthy when its shortest edge is at
   least ``min(0.3, 0.75 x the input's shortest)`` mean edges, every point bounded by a band term
   (``excess(x) <= 1``: the deviation band, with a fresh closest-point query) is inside the band and
   no corner is folded. Among the planar healthy iterates (the input counts: a planar healthy input
   without regularizers is returned unchanged at once), the one with the lowest energy at the
   user's weights (the weights before continuation); if there was none, the best planar iterate
   whose folded corners are all in simple faces (exact crossing test: a non-convex panel
   star-shaped about no point Eq. 9 finds, e.g. at a singularity on negative curvature), and the
   run stops ``2 x settle_iterations`` after the first of those; else (not converged) the best
   iterate by the fallback rule of :class:`_Health`: healthy first (then edges kept and no folds,
   outside the band; then folds; a collapsed edge last), within that the lowest max planarity --
   never simply the last iterate, which can be several times less planar than an earlier one (a
   non-converged run's last iterate measured 3-18x less planar than its best). ``info`` says which
   iterate was returned and why (``returned_iteration``, ``returned_because``, ``health``).
   Settling can wander: frozen per-iteration constants (barycenters and normals of Eq. 9, foot
   points) go stale within large steps, and a later iterate can be worse than an earlier one
   (measured on the 7,056-vertex quad benchmark: planar at iteration 27, 3.9e-3 and 2 flipped
   faces at 100).
8. Band terms (``excess``) outside their band for ``band_patience`` nearly planar accepted iterates
   in a row get their weight raised x ``boost_factor`` (up to ``max_boost``), on top of the
   continuation's boost.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import scipy.sparse as sp

from polypat.errors import OptimizationError
from polypat.metrics import self_intersections
from polypat.optimization import SolverOutcome
from polypat.optimization.band import MIN_EDGE, MIN_EDGE_KEEP

from .assembly import SchurAssembly, Unsupported
from .backends import _full, make_backend, pcg

log = logging.getLogger("polypat.optimize")


def _nonfinite(what: str, problem, raw) -> str:
    """The result message for a run stopped by a non-finite value, naming the energy terms whose
    residuals or Jacobian in ``raw`` are not finite (looked up only now, once: no per-iteration cost)."""
    terms = problem.nonfinite_terms(raw)
    blame = f"; NaN or infinite values from energy term {', '.join(terms)}" if terms else ""
    return f"{what}{blame}; returning the last good iterate"


#: the band's weight is raised only at iterates whose max planarity is below this times the tolerance
NEAR_PLANAR = 2.0
#: an edge shorter than this (mean edges) counts as collapsed (the "collapsed edges" warning's bar)
COLLAPSED = 0.1


class _Health:
    """The health of every iterate and the best one by the fallback rule.

    An iterate is *healthy* when its shortest edge is at least ``min(MIN_EDGE, MIN_EDGE_KEEP x the
    input's)`` mean edges (the min-edge bound, Eq. 11), every bounded point is within the deviation
    band (terms with an ``excess(x)`` method, e.g. ``deviation-band``: ``excess <= 1``) and no corner
    is folded (term defects). The fallback rule, for a run with no planar healthy iterate: the
    iterate (the input counts) with the fewest and least grave failures -- a face whose edges cross
    (tested exactly where corners are folded) 16, a collapsed edge (below ``COLLAPSED`` mean edges)
    8, folded corners 4, outside the band 2, an edge below the min-edge bound 1, summed -- and among
    those the lowest max planarity. A collapsed edge or a self-intersecting panel is never the price
    of a planarity figure, nor is leaving the band the price of a slightly short edge.
    """

    def __init__(self, problem, x, tolerance):
        self.problem = problem
        self.tolerance = tolerance
        self.e = problem.mesh.edges
        self.band_terms = [t for t in problem.terms if callable(getattr(t, "excess", None))]
        self.fold_terms = [t for t in problem.terms if t not in self.band_terms]
        l0 = self._lengths(problem.vertices_of(x))
        mel = float(l0.mean()) if len(l0) else 1.0
        self.floor = min(MIN_EDGE, MIN_EDGE_KEEP * float(l0.min(initial=mel)) / max(mel, 1e-300))
        self.best = None
        self.first_healthy = None
        self.last = None

    def _lengths(self, V):
        return np.linalg.norm(V[self.e[:, 1]] - V[self.e[:, 0]], axis=1)

    def measure(self, x, pmax: float, iteration: int, folds=None) -> dict:
        V = self.problem.vertices_of(x)
        L = self._lengths(V)
        mel = float(L.mean()) if len(L) else 1.0
        min_edge = float(L.min(initial=mel)) / max(mel, 1e-300)
        band = max((float(t.excess(x)) for t in self.band_terms), default=0.0)
        if folds is None:
            folds = sum(t.defects(x) for t in self.fold_terms)
        # a face with folded corners may still be simple; the exact crossing test tells
        crossed = bool(folds) and bool(self_intersections(self.problem.mesh, V)[1].any())
        edges_ok = min_edge >= self.floor * (1 - 1e-9)
        band_ok = band <= 1.0 + 1e-9
        failed = [
            n
            for n, ok in (
                ("min-edge", edges_ok),
                ("band", band_ok),
                ("folds", not folds),
                ("self-intersection", not crossed),
            )
            if not ok
        ]
        h = {
            "iteration": iteration,
            "pmax": float(pmax),
            "min_edge": min_edge,
            "band": band,
            "folds": int(folds),
            "bounds_ok": edges_ok and band_ok,
            "healthy": not failed,
            "failed": failed,
        }
        h["tier"] = (
            16 * crossed
            + 8 * (min_edge < COLLAPSED)
            + 4 * bool(folds)
            + 2 * (not band_ok)
            + (not edges_ok)
        )
        if h["healthy"] and iteration == 0:
            self.first_healthy = True
        if self.best is None or (h["tier"], h["pmax"]) < (self.best["tier"], self.best["pmax"]):
            self.best = {**h, "x": x.copy()}
        self.last = h
        return h

    def why(self, h) -> str:
        if h["healthy"]:
            return "the least non-planar iterate that keeps the tiles healthy (min edge, band, no folds)"
        t = h["tier"]
        what = ", ".join(
            w
            for bit, w in (
                (16, "a self-intersecting face"),
                (8, "a collapsed edge"),
                (4, "folded corners"),
                (2, "outside the deviation band"),
                (1, f"an edge below {self.floor:.2g} mean edges"),
            )
            if t & bit
        )
        return f"the least non-planar iterate of the healthiest kind seen (with {what}: no iterate was healthier)"

    def summary(self, returned: int) -> dict:
        out = {"min_edge_floor": self.floor}
        for key, h in (
            ("returned", self.best if self.best and self.best["iteration"] == returned else None),
            ("last", self.last),
        ):
            if h is not None:
                out[key] = {k: v for k, v in h.items() if k != "x"}
        return out


def _option(name: str, value, *, low=None, high=None, open_low=False, integer=False, none=False):
    """``value`` checked as the solver option ``name``: a (whole) number within the bounds (``low``
    exclusive with ``open_low``), or None where ``none``; else a one-line :class:`OptimizationError`."""
    if value is None and none:
        return None
    kind = "a whole number" if integer else "a number"
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise OptimizationError(f"solver option {name} must be {kind}, got {value!r}")
    if integer and (not np.isfinite(value) or float(value) != int(value)):
        raise OptimizationError(f"solver option {name} must be {kind}, got {value!r}")
    v = int(value) if integer else float(value)
    bad_low = low is not None and (v <= low if open_low else v < low)
    if not np.isfinite(v) or bad_low or (high is not None and v > high):
        lo = "" if low is None else (f"> {low:g}" if open_low else f">= {low:g}")
        hi = "" if high is None else f"<= {high:g}"
        raise OptimizationError(
            f"solver option {name} must be {' and '.join(b for b in (lo, hi) if b) or 'finite'}, "
            f"got {value!r}"
        )
    return v


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise OptimizationError(f"solver option {name} must be true or false, got {value!r}")
    return bool(value)


class GuidedProjection:
    """The guided-projection solver.

    Parameters
    ----------
    backend : {'auto', 'cholmod', 'qdldl', 'superlu', 'cholespy'}
        Sparse SPD solver for the reduced system (see :mod:`.backends`; auto = cholmod).
    mu0 : float
        Initial LM damping (normalized frame).
    mu_min, mu_max : float
        Bounds of the LM damping; reaching ``mu_max`` without an accepted step stops the run.
    max_step : float
        Largest accepted vertex move per iteration, in mean edges.
    max_rejections : int
        Consecutive rejected trials per iteration before giving up.
    lm : bool
        Step control on (default). ``lm=False`` takes every full Gauss-Newton step
        with only the beta damping, as a plain implementation of the paper would.
    continuation : bool
        Weight continuation (default on): when the max planarity stalls above the
        tolerance (not below ``stall_ratio`` times its value ``patience`` iterations
        earlier), multiply the weights of ``boost_terms`` (default: every term except
        ``keep_terms`` and the terms whose role is in ``keep_roles``, i.e. planarity and the
        degeneracy terms, not closeness, boundary, symmetries and other regularizers) by
        ``boost_factor``, up to
        ``max_boost`` times the user's weights: closeness to the reference is relaxed
        relative to planarity *and* the degeneracy terms, never the degeneracy terms
        relative to planarity. (Measured on hex patterns of 2,000 vertices: boosting only
        planarity collapsed edges to 0.28 / 0.09 mean edge; boosting closeness too collapsed
        them further; this choice kept 0.40 at the cost of closeness, as the paper notes for
        coarse meshes.) Once the planarity is below ``relax_below`` x tolerance the boost is
        divided by ``boost_factor`` again (never below the user's weights). Regularizers
        (symmetry terms, anchors, smoothness) guide the pattern and are not boosted, so their
        relative weight fades while planarity is forced (measured on the symmetry acceptance
        runs: boosted with the rest, hexagons with face symmetries ended 0.17 and (4,6,12)
        0.16 mean edges off the surface; kept, all within 0.08).
    patience, stall_ratio, max_boost, boost_factor, boost_terms, keep_terms, keep_roles, relax_below :
        see ``continuation``.
    fade_regularizers : bool
        On (default): when the max planarity stalls above the tolerance with the boosted weights
        at ``max_boost`` and the regularizers (terms with role "regularizer": symmetries, anchors,
        fairness, smoothness, ...) hold more energy than planarity (else something else holds the
        faces, e.g. a fixed boundary), divide their weights by ``boost_factor``, every ``patience``
        iterations while it stalls, down to ``min_fade`` times the user's weights (never
        raised again); ``info["regularizer_fade"]`` says how far. Their constraints then conflict
        with planar faces (a planar pattern that keeps them all does not exist on this base), and
        planar panels are the product. Measured on a (4,8,8) pattern from a field-aligned quad
        base (32 singularities) of the roof surface with face symmetries and canonical strips
        (3,420 vertices): off, not converged after 100 iterations at planarity 5.1e-3; on, the
        regularizers weakened to 1/81 and planar (1e-3) at iteration 32, central-symmetry defect
        mean 0.23 mean edges (unregularized 0.27, unconverged 0.19). Off: planarity gives way.
    min_fade : float
        See ``fade_regularizers``. Default 1e-2.
    band_patience : int or None
        A band term (one with ``excess(x)``, e.g. ``deviation-band``) outside its band for this many
        accepted iterates in a row gets its weight raised x ``boost_factor`` (up to ``max_boost``);
        None: never. Counted only at nearly planar iterates (max planarity below ``NEAR_PLANAR`` x
        the tolerance). Default 3.
    backtrack : int
        When the full step raises the energy (or moves a vertex more than ``max_step``), first
        try this many shortened steps along it (x0.5 each; energy evaluations only, and no more
        folded corners than the current iterate) before raising ``mu`` and solving again; after
        a shortened step ``mu`` is doubled. Default 2. Measured with the variable Eq. 9 centers
        (linear solves until planarity < 1e-3, 0 -> 2): hex 6,960 39 -> 20, quad 7,056 53 -> 26,
        hex 390 18 -> 12, quad 400 29 -> 15, with no flips and closeness max 0.016 / 0.065 /
        0.015 / 0.020. (With the paper's frozen barycenters it had left a folded face on the
        coarse (4,6,12) roof sample, or, with the fold check, stalled the 6,960-vertex hex run.)
    settle : bool
        On (default): after the max planarity is below the tolerance (and no corner is
        folded), also wait for the step to fall below ``step_tolerance`` or the energy to
        stall (``energy_tolerance``). Off: stop at the first such iterate. Measured on the
        7,056-vertex quad benchmark: planarity < 1e-3 at iteration 27, settled only at 87
        (off: 15 s total instead of 54 s; closeness max 0.158 instead of 0.073 mean edges,
        no flipped faces instead of 2). Not the default because a settled run is what the
        symmetry tests' claims are measured on (e.g. polyline fairness 0.1 on the Fig. 4
        paraboloid: planar and 0.03 mean edges off the surface at iteration 19, 1.5 mean
        edges off once settled).
    settle_iterations : int or None
        With ``settle``: stop at most this many iterations after the first planar iterate
        without folded corners (default 15; None: no limit). The best planar iterate is
        returned either way (step 7 above).
    energy_tolerance : float
        Also converged when the planarity is below tolerance and the energy did not get
        lower than the best of the previous 5 iterations by this fraction (the iterates
        then only slide in the tangent planes, which the paper's terms leave free).
    damping_update : {'nielsen', 'classic'}
        How ``mu`` follows the gain ratio: Nielsen's rule (default; measured 28 instead of
        45 iterations on a 1,920-vertex hex pattern) or ``/3`` on success, ``x10`` on failure.
    reuse_factorization : int
        If > 0, solve with conjugate gradients preconditioned by the last factorization while
        it is at most this many accepted iterations old; a solve that does not reach
        ``pcg_rtol`` in ``pcg_maxiter`` iterations, or needs more than half of them,
        factorizes anew. Off by default: measured in one profiled process on the 6,960-vertex
        hex benchmark (12 iterations, same iterates): with 10, 14.5 s in PCG (9 successful
        solves, 79 iterations, plus the failed attempts) to save 9 factorizations, total
        26.8 s; off, 23 factorizations in 7.8 s, total 14.4 s. The reduced matrix changes too
        much between iterations (inequality rows switch on and off, the LM damping moves the
        small eigenvalues). Only for systems of at least ``reuse_min_unknowns`` unknowns.
    pcg_rtol, pcg_maxiter, reuse_min_unknowns : see ``reuse_factorization``.
    fast_assembly : True, False or 'auto'
        Assemble the Schur-reduced normal equations directly into a fixed pattern
        (:mod:`.assembly`); False uses scipy sparse products (the reference path);
        'auto' (default) takes the fixed pattern unless some residual row touches more
        than 16 kept variables (measured: the symmetry terms' ~28-column rows made the
        fixed-pattern path 1.6x slower than sparse products on a 160-vertex run, while
        it saves ~40 % of the assembly on the planarity/degeneracy terms).
    """

    def __init__(
        self,
        *,
        backend: str = "auto",
        mu0: float = 1e-3,
        mu_min: float = 1e-8,
        mu_max: float = 1e6,
        max_step: float = 0.5,
        max_rejections: int = 12,
        lm: bool = True,
        fast_assembly="auto",
        damping_update: str = "nielsen",
        continuation: bool = True,
        patience: int = 3,
        stall_ratio: float = 0.7,
        max_boost: float = 100.0,
        boost_factor: float = 3.0,
        boost_terms=None,
        keep_terms=("closeness", "closeness-barycenter", "boundary"),
        keep_roles=("regularizer",),
        relax_below: float = 0.25,
        energy_tolerance: float = 1e-3,
        reuse_factorization: int = 0,
        pcg_rtol: float = 1e-8,
        pcg_maxiter: int = 20,
        reuse_min_unknowns: int = 5000,
        settle: bool = True,
        settle_iterations: int | None = 15,
        backtrack: int = 2,
        fade_regularizers: bool = True,
        min_fade: float = 1e-2,
        band_patience: int | None = 3,
    ):
        # every option checked here, before any work: a config's typo is a one-line error naming it
        self.fade_regularizers = _flag("fade_regularizers", fade_regularizers)
        self.band_patience = _option("band_patience", band_patience, low=1, integer=True, none=True)
        self.min_fade = _option("min_fade", min_fade, low=0, high=1, open_low=True)
        self.backend_name = backend
        self.settle_iterations = _option(
            "settle_iterations", settle_iterations, low=0, integer=True, none=True
        )
        self.backtrack = _option("backtrack", backtrack, low=0, integer=True)
        self.settle = _flag("settle", settle)
        self.reuse_min_unknowns = _option(
            "reuse_min_unknowns", reuse_min_unknowns, low=0, integer=True
        )
        self.reuse_factorization = _option(
            "reuse_factorization", reuse_factorization, low=0, integer=True
        )
        self.pcg_rtol = _option("pcg_rtol", pcg_rtol, low=0, open_low=True)
        self.pcg_maxiter = _option("pcg_maxiter", pcg_maxiter, low=1, integer=True)
        self.mu0 = _option("mu0", mu0, low=0)
        self.mu_min = _option("mu_min", mu_min, low=0)
        self.mu_max = _option("mu_max", mu_max, low=0, open_low=True)
        if self.mu_min > self.mu_max:
            raise OptimizationError(
                f"solver options: mu_min ({mu_min!r}) must not exceed mu_max ({mu_max!r})"
            )
        self.max_step = _option("max_step", max_step, low=0, open_low=True)
        self.max_rejections = _option("max_rejections", max_rejections, low=0, integer=True)
        self.lm = _flag("lm", lm)
        if fast_assembly not in (True, False, "auto"):
            raise OptimizationError(
                f"solver option fast_assembly must be True, False or 'auto', got {fast_assembly!r}"
            )
        self.fast_assembly = fast_assembly
        if damping_update not in ("classic", "nielsen"):
            raise OptimizationError(
                f"solver option damping_update must be 'classic' or 'nielsen', got {damping_update!r}"
            )
        self.damping_update = damping_update
        self.continuation = _flag("continuation", continuation)
        self.patience = _option("patience", patience, low=1, integer=True)
        self.stall_ratio = _option("stall_ratio", stall_ratio, low=0, high=1, open_low=True)
        self.max_boost = _option("max_boost", max_boost, low=1)
        self.boost_factor = _option("boost_factor", boost_factor, low=1, open_low=True)
        for name, names in (
            ("boost_terms", boost_terms),
            ("keep_terms", keep_terms),
            ("keep_roles", keep_roles),
        ):
            if names is not None and (
                not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names)
            ):
                raise OptimizationError(
                    f"solver option {name} must be a list of names, got {names!r}"
                )
        self.boost_terms = None if boost_terms is None else tuple(boost_terms)
        self.keep_terms = tuple(keep_terms or ())
        self.keep_roles = tuple(keep_roles or ())
        self.relax_below = _option("relax_below", relax_below, low=0, high=1)
        self.energy_tolerance = _option("energy_tolerance", energy_tolerance, low=0)
        self.backend = make_backend(backend)

    # ------------------------------------------------------------ one solve
    def _eliminated_ranges(self, problem):
        return [(b.offset, b.size, b.block_size) for b in problem.blocks.values() if b.eliminate]

    def _solve_fast(self, problem, asm, raw, x, damping, timing):
        t0 = time.perf_counter()
        rs, Js, _ = problem.linearize_groups(x, damping, raw)
        S, rhs, ctx = asm.assemble(rs, Js, damping)
        t1 = time.perf_counter()
        dK = self._linear_solve(lambda: asm.matrix(S), rhs, lambda: asm.upper_csc(S), id(asm))
        t2 = time.perf_counter()
        dx = asm.back_substitute(dK, ctx)
        # energy of the linear model at the step (for the LM gain ratio)
        model = sum(
            float(np.sum((r + np.einsum("ij,ij->i", J, dx[g.cols])) ** 2))
            for g, r, J in zip(problem.groups, rs, Js)
        )
        timing["assembly"] += t1 - t0 + (time.perf_counter() - t2)
        timing["factorization"] += t2 - t1
        return dx, model

    def _solve_step(self, problem, lin, damping, timing):
        t0 = time.perf_counter()
        J, r = lin.J, lin.r
        nk = problem.n_kept
        n = problem.n_variables
        Jc = J.tocsc()
        JK = Jc[:, :nk]
        g = -(Jc.T @ r)  # right-hand side of the normal equations (J^T J + c I) dx = -J^T r
        gK = g[:nk]
        A = (JK.T @ JK).tocsr()
        A = A + damping * sp.identity(nk, format="csr")
        if nk < n:
            JL = Jc[:, nk:]
            B = (JK.T @ JL).tocsr()
            gL = g[nk:]
            Dinv = self._block_inverse(JL, problem, nk, damping)
            BD = (B @ Dinv).tocsr()
            S = (A - BD @ B.T).tocsr()
            rhs = gK - BD @ gL
        else:
            S, rhs = A, gK
        t1 = time.perf_counter()
        dK = self._linear_solve(S, rhs, lambda: None, None)
        t2 = time.perf_counter()
        if nk < n:
            dL = Dinv @ (gL - B.T @ dK)
            dx = np.concatenate([dK, dL])
        else:
            dx = dK
        timing["assembly"] += t1 - t0 + (time.perf_counter() - t2)
        timing["factorization"] += t2 - t1
        return dx, float(np.sum((lin.r + lin.J @ dx) ** 2))

    def _linear_solve(self, A, rhs, upper, pattern):
        """Solve ``A x = rhs``: PCG preconditioned by a recent factorization, else factorize anew.

        ``A`` is the full matrix or a callable building it (only PCG and some backends need it)."""
        f = self._factor
        if (
            f is not None
            and self.reuse_factorization > 0
            and self._factor_age <= self.reuse_factorization
            and len(rhs) >= self.reuse_min_unknowns
        ):
            x, k = pcg(_full(A), rhs, f.solve, rtol=self.pcg_rtol, maxiter=self.pcg_maxiter)
            if k >= 0:
                self._counts["pcg_solves"] += 1
                self._counts["pcg_iterations"] += k
                if k > self.pcg_maxiter // 2:
                    self._factor_age = (
                        self.reuse_factorization + 1
                    )  # getting stale: refactorize next time
                return x
        self._factor = self.backend.factorize(A, upper=upper(), pattern=pattern)
        self._factor_age = 0
        self._counts["factorizations"] += 1
        return self._factor.solve(rhs)

    def _block_inverse(self, JL, problem, nk, damping):
        D = (JL.T @ JL).tocsr()
        mats = []
        for off, size, bs in self._eliminated_ranges(problem):
            a, b = off - nk, off - nk + size
            Db = D[a:b, a:b] + damping * sp.identity(size, format="csr")
            nb = size // bs
            blocks = Db.tobsr(blocksize=(bs, bs))
            blocks.sort_indices()
            if blocks.nnz != size * bs or not np.array_equal(blocks.indices, np.arange(nb)):
                # not block diagonal: the contract was broken; invert generally (slow, but correct)
                dense = np.zeros((nb, bs, bs))
                rows = np.repeat(np.arange(nb), np.diff(blocks.indptr))
                diag = blocks.indices == rows
                dense[rows[diag]] = blocks.data[diag]
                if not np.all(diag):
                    raise RuntimeError("eliminated variable block is coupled across items")
                data = dense
            else:
                data = blocks.data
            inv = np.linalg.inv(data)
            mats.append(sp.bsr_matrix((inv, np.arange(nb), np.arange(nb + 1)), shape=(size, size)))
        return sp.block_diag(mats, format="csr")

    def _continuation(self, problem, history, entry, tolerance, defects=0):
        """Raise the core-term weights (x boost_factor) when max planarity stalled above tolerance.

        A penalty continuation: the run starts with the paper's weights; if the max planarity
        has not dropped below ``stall_ratio`` times its value ``patience`` iterations earlier
        while still above tolerance, the weights of the boosted terms (see the class
        docstring) are multiplied by ``boost_factor``, at most ``max_boost`` times their
        initial values. While some term reports defects (folded corners) the weights are not
        relaxed. Returns the new planarity weight or None.
        """
        if not self.continuation or not self._core:
            return None
        pmax = entry["planarity_max"]
        if len(history) < self.patience:
            return None
        if self._last_boost is not None and entry["iteration"] - self._last_boost < self.patience:
            return None
        if pmax < self.relax_below * tolerance and self._boost > 1.0 and not defects:
            new = max(self._boost / self.boost_factor, 1.0)  # planar with room to spare: relax
        elif pmax < tolerance:
            return None
        elif pmax <= self.stall_ratio * history[-self.patience]["planarity_max"]:
            return None
        elif self._boost >= self.max_boost * (1 - 1e-12):
            # stalled with the core weights at their limit: the regularizers hold the faces from
            # planarity (their constraints conflict with planar faces here); weaken them
            if not self._regs or self._fade <= self.min_fade * (1 + 1e-12):
                return None
            en = entry["energies"]
            names = {problem.terms[i].name for i in self._regs}
            if sum(v for k, v in en.items() if k in names) <= en.get("planarity", 0.0):
                return None  # the regularizers are not what holds the faces (e.g. a fixed boundary)
            self._fade = max(self._fade / self.boost_factor, self.min_fade)
            for i, w0 in self._regs.items():
                problem.weights[i] = w0 * self._fade
            self._last_boost = entry["iteration"]
            entry["regularizer_fade"] = self._fade
            log.info(
                "planarity stalled at %.2e with the core weights at their limit: regularizers x%g",
                pmax,
                self._fade,
            )
            return None
        else:  # planarity stalled above the tolerance
            new = min(self._boost * self.boost_factor, self.max_boost)
        for i, w0 in self._core.items():
            problem.weights[i] = w0 * new
        self._boost = new
        self._set_band_weights(problem)
        self._last_boost = entry["iteration"]
        log.info("planarity stalled at %.2e: core weights x%g", pmax, new)
        return problem.weights[self._planarity] if self._planarity is not None else new

    def _set_band_weights(self, problem):
        """Band terms (those with ``excess``): their weight times the core boost and their own."""
        for i, w0 in self._band.items():
            problem.weights[i] = w0 * (self._boost if i in self._core else 1.0) * self._band_boost

    def _hold_band(self, problem, excess: float, pmax: float, tolerance: float, entry) -> None:
        """A point has been outside the band for ``band_patience`` nearly planar accepted iterates in
        a row (max planarity below ``NEAR_PLANAR`` x tolerance): raise the band terms' weights x
        ``boost_factor`` (up to ``max_boost`` x), so that the penalty acts as the hard limit it stands
        for where it keeps a planar iterate from being returned (a regularizer or the boosted
        planarity can outweigh it: measured, polyline fairness at weight 1 pushed vertices 1.3x past
        a band of weight 10). Not while the faces are far from planar: early iterates swing off the
        surface and back, and a stiff band slows planarization down (measured on the 7,056-vertex
        quad benchmark: raised after any 3 iterates outside, 79 iterations; only near planarity, 49;
        on the 400-vertex quad, raised at every exit, closeness max 0.047 instead of 0.022)."""
        self._band_out = (
            self._band_out + 1 if excess > 1.0 and pmax < NEAR_PLANAR * tolerance else 0
        )
        if (
            not self._band
            or self.band_patience is None
            or self._band_out < self.band_patience
            or self._band_boost >= self.max_boost * (1 - 1e-12)
        ):
            return
        self._band_boost = min(self._band_boost * self.boost_factor, self.max_boost)
        self._set_band_weights(problem)
        entry["band_weight"] = self._band_boost

    # ----------------------------------------------------------------- loop
    def solve(
        self,
        problem,
        *,
        iterations=100,
        tolerance=1e-3,
        step_tolerance=1e-3,
        callback=None,
        verbose=False,
    ) -> SolverOutcome:
        """Run up to ``iterations`` accepted steps on ``problem`` (see :class:`_Run` for the phases)."""
        return _Run(
            self,
            problem,
            iterations=iterations,
            tolerance=tolerance,
            step_tolerance=step_tolerance,
            callback=callback,
            verbose=verbose,
        ).run()


class _Run:
    """The state of one :meth:`GuidedProjection.solve` call and its phases.

    Each iteration takes an LM step (:meth:`lm_step`: solve, backtrack, damping update), records
    the accepted iterate and applies the continuation (:meth:`continuation`: health, the best
    planar iterates, band and core weights), then tests whether to stop (:meth:`settle`). At the
    end :meth:`finish` picks the iterate to return. The solver keeps its weight state (boosts,
    fades) on itself, as :meth:`GuidedProjection._continuation` reads it.
    """

    def __init__(
        self, solver, problem, *, iterations, tolerance, step_tolerance, callback, verbose
    ):
        s = self.solver = solver
        self.problem, self.iterations, self.tolerance = problem, iterations, tolerance
        self.step_tolerance, self.callback, self.verbose = step_tolerance, callback, verbose
        self.t_start = time.perf_counter()
        x = self.x = problem.initial_x()
        self.mesh = problem.mesh
        vsl = self.vsl = problem.blocks["vertices"].slice
        self.V0 = x[vsl].reshape(-1, 3).copy()
        self.timing = {"closest_point": 0.0, "assembly": 0.0, "factorization": 0.0, "energy": 0.0}
        self.history: list[dict] = []
        self.mu = s.mu0 if s.lm else 0.0
        self.plan0 = problem.planarity(x)
        self.pmax = float(self.plan0.max(initial=0.0))
        self.converged = False
        self.message = f"reached the iteration limit ({iterations})"
        self.accepted = 0
        if iterations == 0:
            self.message = "no iterations requested"
        s._core = {
            i: w
            for i, (t, w) in enumerate(zip(problem.terms, problem.weights))
            if (
                t.name in s.boost_terms
                if s.boost_terms is not None
                else t.name not in s.keep_terms and getattr(t, "role", "") not in s.keep_roles
            )
            and w > 0
        }
        s._planarity = next((i for i, t in enumerate(problem.terms) if t.name == "planarity"), None)
        if s._planarity is None:
            s._core = {}
        s._band = {
            i: w
            for i, (t, w) in enumerate(zip(problem.terms, problem.weights))
            if callable(getattr(t, "excess", None)) and w > 0
        }
        s._band_boost = 1.0
        s._band_out = 0
        s._boost = 1.0
        s._last_boost = None
        s._fade = 1.0
        s._regs = (
            {
                i: w
                for i, (t, w) in enumerate(zip(problem.terms, problem.weights))
                if getattr(t, "role", "") == "regularizer" and w > 0
            }
            if s.fade_regularizers
            else {}
        )
        s._factor, s._factor_age = None, 0
        s._counts = {"factorizations": 0, "pcg_solves": 0, "pcg_iterations": 0}
        try:
            self.asm = (
                SchurAssembly(problem, max_kept=None if s.fast_assembly is True else 16)
                if s.fast_assembly
                else None
            )
        except Unsupported as exc:
            log.info("fast assembly not applicable (%s); using sparse products", exc)
            self.asm = None
        # (score, x, iteration) of the best planar healthy iterate without folded corners ("clean") and
        # of the best planar healthy one whose folded corners are all in simple faces ("simple"); their
        # first iterations; the health of every iterate and the best by the fallback rule
        self.best: dict = {"clean": None, "simple": None}
        self.first: dict = {"clean": None, "simple": None}
        self.first_planar = None
        self.user_w = {t.name: float(w) for t, w in zip(problem.terms, problem.weights)}
        self.health = _Health(problem, x, tolerance)
        self.rows = problem.rows_per_term()

    def run(self) -> SolverOutcome:
        """The iterations, then :meth:`finish`."""
        problem = self.problem
        it = 0
        while self.accepted < self.iterations:
            it += 1
            t_it = time.perf_counter()
            split = {"closest_point": 0.0, "assembly": 0.0, "factorization": 0.0, "energy": 0.0}
            t0 = time.perf_counter()
            problem.update(self.x)
            split["closest_point"] += time.perf_counter() - t0
            t0 = time.perf_counter()
            raw = problem.raw_residuals(self.x)
            E0, _ = problem.energy_raw(raw)
            split["energy"] += time.perf_counter() - t0
            if not np.isfinite(E0):
                self.message = _nonfinite("non-finite energy at the current iterate", problem, raw)
                break
            if it == 1 and self.input_is_planar(E0):
                break
            trial = self.lm_step(raw, E0, split)
            if trial is None:
                break
            self.x = trial["x"]
            self.accepted += 1
            self.solver._factor_age += 1
            self.pmax = float(problem.planarity(self.x).max(initial=0.0))
            for k in split:
                self.timing[k] += split[k]
            entry, defects, hx = self.continuation(trial, split, t_it)
            if self.settle(entry, trial, defects, hx):
                break
        return self.finish()

    def input_is_planar(self, E0) -> bool:
        """The input as a candidate (with its own foot points: measured after the first update); True
        when it is the answer (planar, healthy and no regularizer asks for more)."""
        problem, x, pmax, tolerance = self.problem, self.x, self.pmax, self.tolerance
        best, first = self.best, self.first
        h0 = self.health.measure(x, pmax, 0)
        # planar with folded corners but simple faces (the simple-face fallback below) counts too
        key = (
            "clean"
            if h0["healthy"]
            else "simple"
            if h0["bounds_ok"] and h0["folds"] and "self-intersection" not in h0["failed"]
            else None
        )
        if pmax < tolerance and key:
            best[key] = (float(E0), x.copy(), 0)
            first[key] = 0
            if not any(
                self.rows.get(t.name)
                for t in problem.terms
                if getattr(t, "role", "") == "regularizer"
            ):
                self.converged = (
                    True  # nothing to do: no regularizer asks for more than planar and healthy
                )
                self.message = (
                    f"converged: the input is planar (max planarity {pmax:.2e} < {tolerance:.0e}) "
                    "and healthy (edges, band, "
                    + ("no folds" if key == "clean" else "simple faces")
                    + "): returned unchanged"
                )
                best["clean"], first["clean"] = best[key], 0
                # the input is the answer: reported as planar since iteration 0
                self.first_planar = first["clean"]
                return True
        return False

    def lm_step(self, raw, E0, split) -> dict | None:
        """One accepted step: solve, shorten along the step (backtracking) or raise the damping until
        the energy does not grow, then update the damping. None (the message set) when no step does."""
        s, problem, x, vsl = self.solver, self.problem, self.x, self.vsl
        mu = self.mu
        asm = self.asm
        defects0 = None  # folded corners at x: counted only when a shortened step is tried
        defects1 = None  # and at the shortened step
        ok = False
        partial = False
        rejections = 0
        nu = 2.0
        while True:
            damping = problem.beta + mu
            try:
                if asm is not None:
                    dx, model = s._solve_fast(problem, asm, raw, x, damping, split)
                else:
                    t0 = time.perf_counter()
                    lin = problem.linearize(x, damping=damping)
                    split["assembly"] += time.perf_counter() - t0
                    dx, model = s._solve_step(problem, lin, damping, split)
            except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
                dx = None
                log.info("linear solve failed: %s", exc)
            if dx is not None and np.all(np.isfinite(dx)):
                x1 = x + dx
                step = float(np.linalg.norm(dx[vsl].reshape(-1, 3), axis=1).max(initial=0.0))
                t0 = time.perf_counter()
                E1, energies1 = problem.energy(x1)
                split["energy"] += time.perf_counter() - t0
                if not s.lm:
                    ok = bool(np.isfinite(E1))
                else:
                    ok = bool(
                        np.isfinite(E1) and E1 <= E0 * (1 + 1e-12) + 1e-300 and step <= s.max_step
                    )
                    # backtracking along the same step: energy evaluations instead of new solves;
                    # a shortened step must not fold more corners than the current iterate has
                    alpha = min(0.5, s.max_step / step) if step > 0 else 0.5
                    for _ in range(s.backtrack if not ok else 0):
                        xa = x + alpha * dx
                        t0 = time.perf_counter()
                        Ea, ena = problem.energy(xa)
                        split["energy"] += time.perf_counter() - t0
                        lower = bool(np.isfinite(Ea) and Ea <= E0 * (1 + 1e-12) + 1e-300)
                        if lower and defects0 is None:
                            defects0 = sum(t.defects(x) for t in problem.terms)
                        defects1 = sum(t.defects(xa) for t in problem.terms) if lower else None
                        if lower and defects1 <= defects0:
                            ok, partial, x1, E1, energies1, step = (
                                True,
                                True,
                                xa,
                                Ea,
                                ena,
                                alpha * step,
                            )
                            break
                        alpha *= 0.5
            else:
                ok = False
            if ok:
                break
            rejections += 1
            if not s.lm or rejections > s.max_rejections or mu >= s.mu_max:
                break
            if s.damping_update == "nielsen":
                mu = min(max(mu * nu, 1e-6), s.mu_max)
                nu *= 2.0
            else:
                mu = min(max(mu * 10.0, 1e-6), s.mu_max)
        if not ok:
            self.mu = mu
            self.message = (
                "no step reduced the energy (LM damping at its limit); "
                "returning the last good iterate"
            )
            if dx is None or not np.all(np.isfinite(dx)):
                self.message = _nonfinite("non-finite step", problem, raw)
            elif not np.isfinite(E1):  # name the terms that failed at the last trial point
                self.message = _nonfinite(
                    "no step reduced the energy (LM damping at its limit; the last "
                    "full step gave a non-finite energy)",
                    problem,
                    problem.raw_residuals(x1),
                )
            return None
        if s.lm and partial:
            mu = min(max(mu * 2.0, 1e-6), s.mu_max)  # only a shortened step reduced the energy
        elif s.lm and s.damping_update == "nielsen":
            # Nielsen's update from the gain ratio (actual / predicted decrease)
            pred = E0 - model
            rho = (E0 - E1) / pred if pred > 0 else 0.0
            mu = max(mu * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), s.mu_min)
        elif s.lm:
            mu = max(mu / 3.0, s.mu_min)
        self.mu = mu
        return {
            "x": x1,
            "E1": E1,
            "energies1": energies1,
            "step": step,
            "damping": damping,
            "partial": partial,
            "defects1": defects1,
            "rejections": rejections,
        }

    def continuation(self, trial: dict, split: dict, t_it: float) -> tuple[dict, int, dict]:
        """Record the accepted iterate (its history entry and health), keep the best planar ones, and
        raise the band and core weights where the run stalls (:meth:`GuidedProjection._hold_band`,
        :meth:`GuidedProjection._continuation`). Returns the entry, the folded corners counted at a
        planar iterate (else 0) and the iterate's health."""
        s, problem, x, pmax, tolerance = (
            self.solver,
            self.problem,
            self.x,
            self.pmax,
            self.tolerance,
        )
        accepted, best, first = self.accepted, self.best, self.first
        E1, energies1, step, partial, defects1 = (
            trial[k] for k in ("E1", "energies1", "step", "partial", "defects1")
        )
        entry = {
            "iteration": accepted,
            "energy": float(E1),
            "energies": {k: float(v) for k, v in energies1.items()},
            "planarity_max": pmax,
            "step": step,
            "damping": float(trial["damping"]),
            "rejected_trials": trial["rejections"],
            "time": time.perf_counter() - t_it,
            "timing": dict(split),
        }
        # folded corners (a shortened step's were counted when it was tried); reported and acted on
        # only at planar iterates, as before, but every iterate's go into its health
        folds = (
            defects1
            if partial and defects1 is not None
            else sum(t.defects(x) for t in problem.terms)
        )
        defects = folds if pmax < tolerance else 0
        if defects:
            entry["defects"] = defects
        hx = self.health.measure(x, pmax, accepted, folds=folds)
        if not hx["healthy"]:
            entry["unhealthy"] = hx["failed"]
        if self.health.band_terms:
            entry["band_excess"] = hx["band"]  # largest distance / band at this iterate
        s._hold_band(problem, hx["band"], pmax, tolerance, entry)
        # planar with folded corners, but every face simple (the health's exact crossing test, run
        # where corners are folded; a face whose edges cross is star-shaped about no point, so the
        # barycenter screening finds it): a fallback
        simple = bool(defects) and "self-intersection" not in hx["failed"]
        if pmax < tolerance and hx["bounds_ok"] and (not defects or simple):
            # energy at the user's weights (undo the continuation's boost)
            cur_w = {t.name: float(w) for t, w in zip(problem.terms, problem.weights)}
            score = sum(
                v * self.user_w.get(k, 0.0) / cur_w[k]
                for k, v in energies1.items()
                if cur_w.get(k, 0.0) > 0
            )
            key = "simple" if defects else "clean"
            if best[key] is None or score < best[key][0]:
                best[key] = (score, x.copy(), accepted)
            if first[key] is None:
                first[key] = accepted
        self.first_planar = first["clean"]
        boost = s._continuation(problem, self.history, entry, tolerance, defects)
        if boost:
            entry["planarity_weight"] = boost
        self.history.append(entry)
        if self.verbose:
            log.info(
                "iteration %d: energy %.4e, max planarity %.3e, step %.2e, mu %.1e",
                accepted,
                E1,
                pmax,
                step,
                self.mu,
            )
        return entry, defects, hx

    def settle(self, entry: dict, trial: dict, defects: int, hx: dict) -> bool:
        """Whether to stop after this iterate (the message set): the callback, divergence, planar with
        a small step (or energy change), planar and settled for ``settle_iterations``, or planar with
        simple faces only for twice as long."""
        s, problem, x, pmax, tolerance = (
            self.solver,
            self.problem,
            self.x,
            self.pmax,
            self.tolerance,
        )
        accepted, first, first_planar, history = (
            self.accepted,
            self.first,
            self.first_planar,
            self.history,
        )
        E1, step = trial["E1"], trial["step"]
        step_tolerance = self.step_tolerance
        V = x[self.vsl].reshape(-1, 3)
        # the callback also gets this iterate's vertices (user frame), which the history does not keep
        if self.callback is not None and self.callback(
            {**entry, "vertices": problem.user_vertices(x)}
        ):
            self.message = "stopped by the callback"
            return True
        drift = float(np.abs(V - self.V0).max(initial=0.0))
        if drift > 1e3:
            self.message = (
                "diverged (vertices moved more than 1000 mean edges); returning the last iterate"
            )
            return True
        if (
            pmax < tolerance
            and not defects
            and hx["bounds_ok"]
            and (step < step_tolerance or not s.settle)
        ):
            self.converged = True
            self.message = (
                f"converged: max planarity {pmax:.2e} < {tolerance:.0e}, "
                f"step {step:.1e}" + (f" < {step_tolerance:.0e}" if s.settle else "")
            )
            return True
        if (
            s.settle
            and s.settle_iterations is not None
            and first_planar is not None
            and accepted - first_planar >= s.settle_iterations
        ):
            self.converged = True
            self.message = (
                f"converged: max planarity < {tolerance:.0e} since iteration {first_planar}, "
                f"settled for {s.settle_iterations} iterations"
            )
            return True
        if (
            first_planar is None
            and first["simple"] is not None
            and s.settle_iterations is not None
            and accepted - first["simple"] >= 2 * s.settle_iterations
        ):
            # planar with simple faces, but corners that Eq. 9 cannot certify stay folded
            return True
        window = [h["energy"] for h in history[-6:-1]]
        boosted = any(h.get("planarity_weight") for h in history[-6:])
        rel = (min(window) - E1) / min(window) if len(window) == 5 and min(window) > 0 else np.inf
        if (
            pmax < tolerance
            and rel < s.energy_tolerance
            and not boosted
            and not defects
            and hx["bounds_ok"]
        ):
            self.converged = True
            self.message = (
                f"converged: max planarity {pmax:.2e} < {tolerance:.0e}, energy improved "
                f"by {max(rel, 0):.1e} < {s.energy_tolerance:.0e} over 5 iterations"
            )
            return True
        return False

    def finish(self) -> SolverOutcome:
        """The iterate to return (the best planar healthy fold-free one, else planar with simple faces,
        else the best by the health fallback rule), its message and the run's info."""
        s, problem, x, tolerance = self.solver, self.problem, self.x, self.tolerance
        accepted, converged, message, pmax = self.accepted, self.converged, self.message, self.pmax
        health, history, first, first_planar = (
            self.health,
            self.history,
            self.first,
            self.first_planar,
        )
        best = self.best
        if (
            self.iterations
            and accepted == 0
            and not converged
            and pmax < tolerance
            and health.first_healthy
        ):
            converged = True
            message = f"converged: max planarity {pmax:.2e} < {tolerance:.0e} with no step to take"
        returned = accepted
        returned_why = "the last iterate"
        if best["clean"] is None and best["simple"] is not None and not converged:
            # never fold-free, but planar with every face simple: panels that are star-shaped about no
            # point Eq. 9 finds (non-convex heptagons at singularities on negative curvature)
            best["clean"], first_planar = best["simple"], first["simple"]
            message = (
                f"converged: max planarity < {tolerance:.0e} since iteration {first_planar} with every "
                "face simple, some strongly non-convex (no center Eq. 9 tried sees all their corners)"
            )
            converged = True
        chosen = best["clean"]
        if chosen is not None:
            if not converged:  # planar and fold-free before the run ended (e.g. while settling)
                converged = True
                message += f"; max planarity < {tolerance:.0e} since iteration {first_planar}"
            returned_why = (
                "the planar, healthy, fold-free iterate of lowest energy at the given weights"
                if chosen[2] != accepted
                else "the last iterate: planar, healthy and fold-free"
            )
            if chosen[2] != accepted:
                x, returned = chosen[1], chosen[2]
                pm = (
                    history[returned - 1]["planarity_max"]
                    if returned
                    else float(self.plan0.max(initial=0.0))
                )
                message += (
                    f"; returning iteration {returned}, the planar healthy fold-free iterate of lowest "
                    f"energy at the given weights (its max planarity {pm:.2e})"
                )
        elif health.best is not None:
            # never planar and healthy: the best iterate by the fallback rule (healthy first, then planarity)
            fb = health.best
            returned_why = health.why(fb)
            if fb["iteration"] != accepted or not fb["healthy"]:
                x, returned = fb["x"], fb["iteration"]
                message += f"; returning iteration {returned}, {returned_why} (its max planarity {fb['pmax']:.2e})"
            converged = False
        info = {
            "backend": getattr(s.backend, "name", s.backend_name),
            "lm": s.lm,
            "assembly": "fixed-pattern" if self.asm is not None else "sparse-products",
            "continuation": s.continuation,
            "final_weights": {t.name: float(w) for t, w in zip(problem.terms, problem.weights)},
            "max_step": s.max_step,
            "final_damping": float(problem.beta + self.mu),
            "regularizer_fade": s._fade,
            "band_boost": s._band_boost,
            "reuse_factorization": s.reuse_factorization,
            **s._counts,
            "returned_iteration": returned,
            "returned_because": returned_why,
            "first_planar_iteration": first_planar,
            "health": health.summary(returned),
            "wall_time": time.perf_counter() - self.t_start,
        }
        return SolverOutcome(
            x=x,
            converged=converged,
            message=message,
            iterations=accepted,
            history=history,
            timing=self.timing,
            info=info,
        )

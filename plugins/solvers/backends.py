"""Sparse symmetric positive definite solvers for the reduced guided-projection system.

Each backend has ``solve(S, b, upper=None, pattern=None) -> x`` for a symmetric positive
definite ``S`` (full, CSR/CSC, or a callable returning it: built only by the backends that
read the full matrix); ``upper`` may give its upper triangle in CSC and
``pattern`` a key that is equal between calls with the same sparsity pattern. Each
keeps what it can between calls with the same pattern:

superlu   scipy ``splu`` in symmetric mode (``MMD_AT_PLUS_A`` ordering, no pivoting);
          refactorizes from scratch each call (SuperLU has no refactorization entry point).
qdldl     LDL^T with AMD ordering; the symbolic analysis is reused and only the numeric
          factorization is redone (``Solver.update``) while the pattern is unchanged.
cholmod   SuiteSparse CHOLMOD's supernodal Cholesky through ``cvxopt`` (a dependency: its
          wheels carry SuiteSparse and OpenBLAS on Linux, macOS and Windows); the symbolic
          analysis (AMD ordering, supernodes) is reused while the pattern is unchanged and only
          the numeric factorization is redone.
cholespy  sparse Cholesky (``pip install cholespy``; optional, not a dependency); rebuilt each call.

Measured on the 6,960-vertex hex benchmark system (20,880 unknowns, 793k non-zeros; idle
2-core machine): cholmod 0.094 s refactorized (0.10 s first), superlu 0.42-0.45 s, qdldl
1.1 s; on the 390-vertex system (1,170 unknowns) cholmod 2.6 ms and qdldl 2.9 ms per
refactorization + solve. ``auto`` therefore takes cholmod, and falls back to qdldl /
SuperLU (see :class:`AutoBackend`) only where cvxopt cannot be imported.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from polypat.errors import OptimizationError

__all__ = ["BACKENDS", "make_backend", "pcg"]


def _full(S):
    """The full matrix of a backend argument (a matrix, or a callable that builds it)."""
    return S() if callable(S) else S


def _upper_and_pattern(S, upper, pattern):
    """The upper triangle in CSC (``upper`` or built from ``S``) and a key of its sparsity pattern."""
    U = upper if upper is not None else sp.triu(_full(S), format="csc")
    U.sort_indices()
    return U, (
        pattern if pattern is not None else (U.shape, U.indptr.tobytes(), U.indices.tobytes())
    )


class SuperLUBackend:
    name = "superlu"

    def factorize(self, S, upper=None, pattern=None):
        """A factorization of ``S`` with a ``solve(b)`` method (kept by the solver for reuse)."""
        return spla.splu(
            sp.csc_matrix(_full(S)),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )

    def solve(self, S, b, upper=None, pattern=None):
        return self.factorize(S, upper, pattern).solve(b)


class QDLDLBackend:
    name = "qdldl"

    def __init__(self):
        self._solver = None
        self._pattern = None
        self.refactorizations = 0
        self.factorizations = 0

    def factorize(self, S, upper=None, pattern=None):
        """The (re)factorized solver; a numeric refactorization updates the previous one in place."""
        import qdldl  # lazy: qdldl: start-up cost

        U, pat = _upper_and_pattern(S, upper, pattern)
        if self._solver is not None and pat == self._pattern:
            self._solver.update(U, upper=True)
            self.refactorizations += 1
        else:
            self._solver = qdldl.Solver(U, upper=True)
            self._pattern = pat
            self.factorizations += 1
        return self._solver

    def solve(self, S, b, upper=None, pattern=None):
        return self.factorize(S, upper, pattern).solve(b)


class CholmodBackend:
    name = "cholmod"

    def __init__(self):
        self._symbolic = None
        self._pattern = None
        self.refactorizations = 0
        self.factorizations = 0

    def factorize(self, S, upper=None, pattern=None):
        """CHOLMOD factor of ``S`` (supernodal); the symbolic analysis is kept for the same pattern."""
        try:
            from cvxopt import cholmod, matrix, spmatrix  # lazy: start-up cost
        except ImportError:
            raise OptimizationError(
                "backend 'cholmod' needs the cvxopt package (pip install cvxopt)"
            ) from None

        U, pat = _upper_and_pattern(S, upper, pattern)
        cholmod.options["supernodal"] = 2
        cholmod.options["print"] = 0
        try:
            if self._symbolic is None or pat != self._pattern:
                # cvxopt's CHOLMOD reads the lower triangle (the transpose of the upper one) and
                # keeps its values in column-major order: the upper triangle's row-major order
                cols = np.repeat(np.arange(U.shape[1]), np.diff(U.indptr))
                rows = U.indices
                self._order = np.lexsort((cols, rows))
                self._M = spmatrix(
                    U.data[self._order].astype(np.float64),
                    cols[self._order].astype(np.int64),
                    rows[self._order].astype(np.int64),
                    U.shape,
                )
                self._symbolic = cholmod.symbolic(self._M)
                self._pattern = pat
                self.factorizations += 1
            else:
                self._M.V = matrix(
                    U.data[self._order].astype(np.float64, copy=False)
                )  # (indexing copies)
                self.refactorizations += 1
            cholmod.numeric(self._M, self._symbolic)
        except (ArithmeticError, ValueError) as exc:
            self._symbolic = None  # a failed numeric factorization leaves the factor unusable
            raise np.linalg.LinAlgError(f"CHOLMOD: {exc}") from None
        return _CholmodFactor(self._symbolic)

    def solve(self, S, b, upper=None, pattern=None):
        return self.factorize(S, upper, pattern).solve(b)


class _CholmodFactor:
    def __init__(self, factor):
        self._factor = factor

    def solve(self, b):
        from cvxopt import cholmod, matrix  # lazy: cvxopt: start-up cost

        x = matrix(np.ascontiguousarray(b, dtype=np.float64))
        cholmod.solve(self._factor, x)
        return np.array(x, dtype=np.float64).ravel()


class CholespyBackend:
    name = "cholespy"

    def factorize(self, S, upper=None, pattern=None):
        try:
            from cholespy import CholeskySolverD, MatrixType  # lazy: optional backend
        except ImportError:
            raise OptimizationError(
                "backend 'cholespy' needs the cholespy package (pip install cholespy)"
            ) from None

        C = sp.csc_matrix(_full(S))
        C.sort_indices()
        solver = CholeskySolverD(
            C.shape[0],
            C.indptr.astype(np.int32),
            C.indices.astype(np.int32),
            C.data.astype(np.float64),
            MatrixType.CSC,
        )
        return _CholespyFactor(solver)

    def solve(self, S, b, upper=None, pattern=None):
        return self.factorize(S, upper, pattern).solve(b)


class _CholespyFactor:
    def __init__(self, solver):
        self._solver = solver

    def solve(self, b):
        x = np.zeros(len(b), dtype=np.float64)
        self._solver.solve(np.ascontiguousarray(b, dtype=np.float64), x)
        return x


def pcg(A, b, precondition, *, rtol: float, maxiter: int):
    """Preconditioned conjugate gradients from ``x0 = precondition(b)``.

    Returns ``(x, iterations)``, or ``(x, -1)`` if ``|b - A x| <= rtol |b|`` was not reached
    in ``maxiter`` iterations. ``precondition`` is an older factorization's ``solve``:
    between guided-projection iterations the reduced matrix changes little (new values,
    same pattern; a different LM damping on a rejected trial), so a few iterations
    with it replace a new factorization (which costs many solves).
    """
    x = precondition(b)
    r = b - A @ x
    nb = float(np.linalg.norm(b))
    if nb == 0.0:
        return np.zeros_like(b), 0
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for k in range(maxiter + 1):
        if float(np.linalg.norm(r)) <= rtol * nb:
            return x, k
        if k == maxiter or not np.isfinite(rz):
            break
        Ap = A @ p
        pAp = float(p @ Ap)
        if not pAp > 0:
            break
        a = rz / pAp
        x += a * p
        r -= a * Ap
        z = precondition(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x, -1


class AutoBackend:
    """CHOLMOD (cvxopt) at every size; without cvxopt, qdldl below ``threshold`` unknowns, SuperLU above.

    Measured for the fallback (loaded 2-core machine, alternating runs): on the 390-vertex hex benchmark
    (1,170 unknowns, 33 factorizations) qdldl took 0.18-0.22 s where SuperLU took
    0.31-0.35 s; on the 6,960-vertex system (20,880 unknowns) SuperLU 0.30 s, qdldl 0.39 s.
    """

    name = "auto"

    def __init__(self, threshold: int = 5000):
        self.threshold = int(threshold)
        try:
            import cvxopt.cholmod  # noqa: F401
        except ImportError:
            self._cholmod = None
        else:
            self._cholmod = CholmodBackend()
        self._small, self._large = QDLDLBackend(), SuperLUBackend()
        self.name = "cholmod" if self._cholmod is not None else "auto"

    def _pick(self, S):
        if self._cholmod is not None:
            return self._cholmod
        return self._small if _full(S).shape[0] < self.threshold else self._large

    def factorize(self, S, upper=None, pattern=None):
        return self._pick(S).factorize(S, upper, pattern)

    def solve(self, S, b, upper=None, pattern=None):
        return self._pick(S).solve(S, b, upper, pattern)


BACKENDS = {
    "cholmod": CholmodBackend,
    "superlu": SuperLUBackend,
    "qdldl": QDLDLBackend,
    "cholespy": CholespyBackend,
}


def make_backend(name: str):
    """A fresh backend instance (``"auto"``: CHOLMOD, or without cvxopt qdldl / SuperLU by size)."""
    if name == "auto":
        return AutoBackend()
    if name not in BACKENDS:
        raise OptimizationError(
            f"unknown linear solver backend {name!r}; choose auto, {', '.join(BACKENDS)}"
        )
    return BACKENDS[name]()

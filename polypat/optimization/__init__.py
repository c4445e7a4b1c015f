"""Guided-projection optimization of polyhedral patterns (paper sections 5 and 6).

:func:`optimize` (also ``polypat.optimize``) makes the faces of a pattern planar while keeping it close to
the reference surface and regular::

    import polypat
    res = polypat.optimize(pattern, reference)   # reference: PolyMesh / trimesh / (V, F) / path
    res.mesh, res.converged, res.metrics.summary, res.to_dict()

How it works
------------
* **Normalized frame.** The pattern is translated and scaled so its mean edge
  length is 1 (:class:`Frame`); the reference surface goes along. All weights,
  tolerances and term options (``l_min``, margins) are in this frame, so the
  defaults mean the same on a model in millimetres or metres. Results and metrics
  are reported in the user's frame (metrics as fractions of the mean edge).
* **Variables** (:class:`Problem`): vertex coordinates, unit face normals
  (Eq. 2), any block a term allocates (e.g. a symmetry axis ``a_k`` and scales
  ``lambda``), and one slack per inequality row (Eqs. 9-11).
* **Energy terms** are plugins (registry kind ``"energy"``) implementing
  :class:`EnergyTerm`; the solver is a plugin too (kind ``"solver"``). The core
  never imports them; it looks them up by name.
* **Guided projection.** Each iteration linearizes all residuals (at most
  quadratic in the variables) and solves one sparse linear least-squares system
  with the damping ``beta |x - x_prev|^2`` (beta = 1e-6) plus a Levenberg-Marquardt
  term the solver adapts (a step that raises the energy is shortened, then rejected).
  If the max planarity stalls above the tolerance, the solver raises the weights of
  planarity and the degeneracy terms x3 (up to 100x; closeness, boundary and the
  regularizers keep theirs; ``solver_options={"continuation": False}`` turns it
  off); the final weights are in ``OptimizeResult.solver["final_weights"]``.
* **Stopping.** Max planarity below ``tolerance``, no term reporting defects (folded
  corners, :meth:`EnergyTerm.defects`) and either the largest vertex step below
  ``step_tolerance`` or no energy progress over 5 iterations, or 15 iterations after
  the first planar iterate (``solver_options={"settle": False}`` stops at the first
  planar iterate without folds instead); or the iteration limit; or no acceptable
  step. The best planar *healthy* iterate without folds is returned (energy at the user's
  weights; healthy: no edge below ``min(0.3, 0.75 x the input's shortest)`` mean edges, every
  vertex inside the deviation band), else the least non-planar healthy one, never simply the
  last; the message and ``OptimizeResult.health`` say which and why. A shrunk (< 80 % of its
  area), collapsed or out-of-band result is never "converged".
* **Deviation band.** ``max_deviation`` (default ``"0.05e"``: 0.05 mean edges) keeps every vertex
  (``band="centres"``: every face centre too) within that distance of the reference, a hard limit
  (the ``deviation-band`` term: two slack rows per point, see docs/guide/deviation-band.md).
  Collapsed edges, flipped and folded faces are listed in ``OptimizeResult.warnings``.

The energy-term contract (for plugin authors)
---------------------------------------------
A term is a subclass of :class:`EnergyTerm` registered with an
:class:`~polypat.descriptors.EnergyTermDescriptor` whose ``factory(problem, **options)``
returns the term. The term

1. allocates variables in ``__init__`` with ``problem.add_variables(name, init,
   block_size=..., eliminate=...)`` or shares the face normals with
   ``problem.face_normals()``. A block may be marked ``eliminate=True`` only if every
   residual row touches at most one of its ``block_size`` items (normals: one face
   per row); the solver then removes it exactly by a Schur complement, so the
   factorized system holds the vertex coordinates (and kept blocks like symmetry
   axes) only;
2. declares its fixed sparsity pattern once in ``groups(problem)``: a list of
   :class:`ResidualGroup` -- ``cols`` (rows, k) of global variable indices (from
   ``problem.vertex_cols(v)``, ``problem.cols(block)``) and ``inequality`` (the value
   ``a(x)`` must be ``>= 0``; the framework adds the slack ``nu`` with residual
   ``a - nu^2`` and eliminates it exactly: ``nu^2 = max(a, 0)`` at every
   linearization and the linearized slack step is folded into the row weight);
3. re-estimates per-iteration constants in ``update(problem, x)`` -- closest points
   and normals on ``problem.reference`` (``problem.reference.closest(P, hint=...)``),
   barycenters, the axis normals ``n_k*`` of the symmetry terms;
4. returns ``[(r, J), ...]`` per group from ``residuals(x)``, with ``r`` (rows,) and
   ``J`` (rows, k) in the order of ``cols``. The framework scatters ``J`` into the
   fixed CSR pattern (``np.bincount`` over a precomputed map), so a term never
   builds sparse matrices.
5. optionally counts in ``defects(x)`` the places where the hard requirement it guards
   is broken (default 0); the solver does not report convergence while any are left.

:func:`check_jacobian` compares a term's ``J`` with central finite differences of its
residuals on a small mesh (``check_jacobian("my-term", lattice.planar("hex", 3, 3)).ok()``).

Weights multiply energies: ``E = sum_t w_t sum_i r_ti^2``. Defaults (paper,
section 7): planarity 1.0, closeness 0.1, regularizers 0.01, edge length =
regularizer weight, self-intersection = planarity weight.
"""

from __future__ import annotations

from .api import DEFAULT_TERMS, optimize, progress_line
from .check import JacobianCheck, check_jacobian
from .problem import Block, Frame, Linearization, Problem
from .result import OptimizeResult, SolverOutcome
from .terms import EnergyTerm, ResidualGroup

__all__ = [
    "optimize",
    "progress_line",
    "DEFAULT_TERMS",
    "OptimizeResult",
    "SolverOutcome",
    "EnergyTerm",
    "ResidualGroup",
    "check_jacobian",
    "JacobianCheck",
    "Problem",
    "Frame",
    "Block",
    "Linearization",
]

"""Check an energy term's Jacobian against central finite differences of its residuals.

For plugin authors (and polypat's own tests)::

    from polypat import lattice
    from polypat.optimization import check_jacobian

    res = check_jacobian("my-term", lattice.planar("hex", 3, 3), options={"l_max": 1.5})
    assert res.max_relative < 1e-6, res
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import OptimizationError
from ..mesh import PolyMesh
from ..registry import get_registry
from .api import _make_term, _normalized_reference
from .problem import Frame, Problem

__all__ = ["JacobianCheck", "check_jacobian"]


@dataclass
class JacobianCheck:
    """How far a term's Jacobian is from central finite differences at one point.

    Attributes
    ----------
    max_error : float
        Largest ``|J - J_fd|`` over every residual row and variable (residual units per
        normalized length: the mean edge is 1).
    max_relative : float
        ``max_error / max(1, max |J_fd|)``.
    groups : list of dict
        Per residual group: ``name``, ``rows``, ``max_error``.
    n_columns : int
        Variables perturbed (every column some group touches).
    """

    max_error: float
    max_relative: float
    groups: list = field(default_factory=list)
    n_columns: int = 0

    def ok(self, tolerance: float = 1e-6) -> bool:
        """True if :attr:`max_relative` is below ``tolerance``."""
        return self.max_relative < tolerance


def check_jacobian(
    term,
    mesh,
    reference=None,
    *,
    options=None,
    x=None,
    perturbation: float = 0.05,
    step: float = 1e-6,
    seed: int = 0,
) -> JacobianCheck:
    """Compare an energy term's Jacobian with central differences of its residuals.

    The term is checked as the optimizer uses it: :meth:`~polypat.optimization.EnergyTerm.update` once
    at the point, then :meth:`~polypat.optimization.EnergyTerm.residuals` at the point and at
    ``x +- step`` along each variable (frozen per-iteration constants), and its output must meet
    the contract (one ``(r, J)`` per group, matching sizes, real numbers). Costs two residual
    evaluations per variable: meant for small meshes (a 3 x 3 lattice has some 100-300).

    Parameters
    ----------
    term : str, callable or EnergyTerm
        A registry name or a factory ``factory(problem, **options)``, built on a new
        :class:`Problem` of ``mesh``; or a term already added to the set-up
        :class:`Problem` given as ``mesh``.
    mesh : PolyMesh or Problem
        The pattern (user frame), or the problem holding ``term``.
    reference : path, PolyMesh, (V, F) or trimesh.Trimesh, optional
        The reference surface (user frame), for terms that query it.
    options : mapping, optional
        Options of the term factory.
    x : ndarray, optional
        The point (normalized frame, all variables); default: the problem's initial point
        moved by ``perturbation`` times standard normal noise (so no residual sits at a kink
        or at zero by symmetry).
    perturbation : float
        Noise scale in mean edge lengths.
    step : float
        Finite-difference step in mean edge lengths.
    seed : int
        Seed of the noise.

    Returns
    -------
    JacobianCheck

    Raises
    ------
    PluginError
        The term breaks the contract (see :meth:`Problem.raw_residuals`) or, from a third-party
        plugin, raises.
    OptimizationError
        ``mesh`` is neither a PolyMesh nor a set-up Problem holding ``term``.
    """
    if isinstance(mesh, Problem):
        problem = mesh
        if term not in problem.terms or not hasattr(problem, "_groups"):
            raise OptimizationError(
                "check_jacobian: term must be a term of the given Problem, after setup()"
            )
    elif isinstance(mesh, PolyMesh):
        problem, term = _problem_with(term, mesh, reference, dict(options or {}))
    else:
        raise OptimizationError(
            f"check_jacobian: expected a PolyMesh or a Problem, got {type(mesh).__name__}"
        )
    if x is None:
        x = problem.initial_x() + perturbation * np.random.default_rng(seed).standard_normal(
            problem.n_variables
        )
    x = np.array(x, dtype=float)
    problem.update(x)
    ti = problem.terms.index(term)
    groups = [g for t, g in problem._groups if t == ti]
    raw = problem.raw_residuals(x)
    own = [rj for (t, _), rj in zip(problem._groups, raw) if t == ti]
    rows = np.cumsum([0] + [g.n_rows for g in groups])
    cols = (
        np.unique(np.concatenate([g.cols.ravel() for g in groups]))
        if groups
        else np.zeros(0, np.int64)
    )
    J = np.zeros((rows[-1], len(cols)))
    for g, r0, (_, Jg) in zip(groups, rows, own):
        rr = np.repeat(np.arange(r0, r0 + g.n_rows), g.cols.shape[1])
        np.add.at(
            J, (rr, np.searchsorted(cols, g.cols.ravel())), np.asarray(Jg, dtype=float).ravel()
        )
    fd = np.empty_like(J)
    for j, c in enumerate(cols):
        xp, xm = x.copy(), x.copy()
        xp[c] += step
        xm[c] -= step
        fd[:, j] = (_stacked(term, xp) - _stacked(term, xm)) / (2 * step)
    err = np.abs(J - fd)
    per_group = [
        {"name": g.name, "rows": g.n_rows, "max_error": float(err[a:b].max(initial=0.0))}
        for g, a, b in zip(groups, rows[:-1], rows[1:])
    ]
    worst = float(err.max(initial=0.0))
    return JacobianCheck(
        max_error=worst,
        max_relative=worst / max(1.0, float(np.abs(fd).max(initial=0.0))),
        groups=per_group,
        n_columns=len(cols),
    )


def _problem_with(term, mesh: PolyMesh, reference, options: dict):
    """A set-up :class:`Problem` of ``mesh`` holding the term (by registry name or factory)."""
    frame = Frame.for_mesh(mesh)
    problem = Problem(mesh, _normalized_reference(reference, mesh, frame), frame)
    reg = get_registry()
    if isinstance(term, str):
        built = _make_term(reg, reg.get("energy", term), problem, options)
    else:
        built = term(problem, **options)
    problem.add_term(built, 1.0)
    problem.setup()
    return problem, built


def _stacked(term, x: np.ndarray) -> np.ndarray:
    """All residuals of ``term`` at ``x``, groups one after the other."""
    return np.concatenate([np.asarray(r, dtype=float).ravel() for r, _ in term.residuals(x)])

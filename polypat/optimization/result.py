"""The optimizer's result object."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..jsonutil import to_jsonable
from ..mesh import PolyMesh

__all__ = ["OptimizeResult", "SolverOutcome"]


@dataclass
class SolverOutcome:
    """What a solver plugin returns from ``solve(problem, ...)``.

    Attributes
    ----------
    x : ndarray
        The final (last good) variable vector, normalized frame.
    converged : bool
    message : str
    iterations : int
        Accepted iterations.
    history : list of dict
        One entry per iteration: ``iteration``, ``energy``, ``energies`` (per term),
        ``planarity_max``, ``step``, ``damping``, ``accepted``, ``time`` and a ``timing``
        split (``closest_point`` (term updates), ``assembly``, ``factorization``).
    timing : dict
        Totals of the per-iteration split, seconds.
    info : dict
        Solver details (backend, options).
    """

    x: np.ndarray
    converged: bool
    message: str
    iterations: int
    history: list = field(default_factory=list)
    timing: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)


@dataclass
class OptimizeResult:
    """Result of :func:`polypat.optimization.optimize` (modelled on ``scipy.optimize.OptimizeResult``).

    Attributes
    ----------
    mesh : PolyMesh
        The optimized pattern in the user's frame, with ``face_data['polypat:planarity']``.
    converged : bool
        Planarity and step tolerances met, no corner folded, no face self-intersecting, and the
        pattern kept at least a tenth of its area (a collapsed result is never converged).
    message : str
        What happened; for a run that did not converge, the iterate returned: the built-in solver
        returns the least non-planar one (lowest max planarity; within 1.1x of it, fewest folded
        corners), not the last.
    iterations : int
    time : float
        Wall time in seconds (setup included).
    history : list of dict
        Per-iteration energies (per term, in the normalized frame), max planarity, step.
    metrics : polypat.metrics.Metrics
        Final quality metrics (user frame, lengths / mean edge).
    initial_metrics : polypat.metrics.Metrics
    warnings : list of str
        Collapsed edges, flipped or self-intersecting faces, far-off vertices, non-convergence;
        a pattern that shrank (or grew), tiles that lost their regularity in a run without a
        regularizer, a regularizer with nothing to act on, a reference in other units.
    weights : dict
        Weight of every term used.
    problem : dict
        Layout summary (variables, slacks, frame, terms).
    solver : dict
        Solver name, backend and timings.
    health : dict
        The bounds the result is held to (``bounds``: planarity, min_edge, area, stretch and, with a
        reference, band; each ``ok``, ``value``, ``limit`` and where it fails), ``failed`` (their
        names), ``max_deviation``, which iterate was returned and why (``returned_iteration``,
        ``returned_because``) and, where faces did not get planar, ``infeasible`` (regions of
        faces with their centroids, and whether the band binds there).
    """

    mesh: PolyMesh
    converged: bool
    message: str
    iterations: int
    time: float
    history: list
    metrics: object
    initial_metrics: object
    warnings: list
    weights: dict
    problem: dict
    solver: dict
    health: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Converged and no warnings about the geometry."""
        return self.converged and not self.warnings

    def to_dict(self) -> dict:
        """JSON-friendly report (what ``--report`` writes)."""
        return {
            "converged": bool(self.converged),
            "message": self.message,
            "iterations": int(self.iterations),
            "time": float(self.time),
            "warnings": list(self.warnings),
            "weights": dict(self.weights),
            "metrics": self.metrics.to_dict(),
            "initial_metrics": self.initial_metrics.to_dict(),
            "history": [to_jsonable(h) for h in self.history],
            "problem": to_jsonable(self.problem),
            "solver": to_jsonable(self.solver),
            "health": to_jsonable(self.health),
        }

    def __repr__(self) -> str:
        s = self.metrics.summary
        return (
            f"<OptimizeResult converged={self.converged} iterations={self.iterations} "
            f"planarity_max={s['planarity_max']:.2e} min_edge={s['min_edge_ratio']:.3f} "
            f"warnings={len(self.warnings)} time={self.time:.2f}s: {self.message}>"
        )

"""The energy-term contract (what an energy plugin implements).

See the :mod:`polypat.optimization` docstring for the full description.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EnergyTerm", "ResidualGroup"]


@dataclass
class ResidualGroup:
    """A block of residual rows of one term that all touch the same number of variables.

    Attributes
    ----------
    cols : (rows, k) int64
        Global variable indices each row touches (fixed for the whole run; may repeat
        within a row, e.g. two edges sharing a vertex -- repeated entries are summed).
    inequality : bool
        The term's value ``a(x)`` is a soft *inequality* ``a(x) >= 0`` (Eqs. 9-11 of the
        paper): the framework adds one slack variable per row, residual ``a - nu^2``, and
        eliminates the slacks exactly (see :mod:`polypat.optimization`).
    name : str
        Label for reports (``"edges"``, ``"unit"``...).
    """

    cols: np.ndarray
    inequality: bool = False
    name: str = ""

    def __post_init__(self):
        self.cols = np.ascontiguousarray(np.asarray(self.cols, dtype=np.int64))
        if self.cols.ndim != 2:
            raise ValueError(
                f"ResidualGroup.cols must be 2-D (rows, k), got shape {self.cols.shape}"
            )

    @property
    def n_rows(self) -> int:
        return int(self.cols.shape[0])


class EnergyTerm:
    """Base class of the optimizer's energy terms.

    A term contributes ``weight * sum(r_i(x)^2)`` to the energy, with residuals
    ``r_i`` at most quadratic in the variables (the paper's guided projection).

    Lifecycle (called by :class:`~polypat.optimization.Problem` and the solver):

    1. ``__init__(problem, **options)`` -- read options; allocate own variables with
       :meth:`Problem.add_variables` (or share the face normals with
       :meth:`Problem.face_normals`). Column indices are not final yet.
    2. ``groups(problem) -> list[ResidualGroup]`` -- called once after the layout is
       frozen; the sparsity pattern. Use :meth:`Problem.vertex_cols`,
       :meth:`Problem.cols` to get global indices.
    3. ``update(problem, x)`` -- once per iteration, before linearizing: re-estimate
       quantities treated as constants during the iteration (closest points and
       normals on the reference, barycenters, axis normals ``n_k*``...). May also
       reset the term's *own* auxiliary variables in ``x`` in place (a block-coordinate
       step that must not raise the energy, e.g. refitting face normals).
    4. ``residuals(x) -> list[(r, J)]`` -- per group, ``r`` of shape (rows,) and ``J``
       of shape (rows, k) matching ``group.cols``, real numbers (``J[i, j]`` is the
       derivative of ``r[i]`` by ``x[group.cols[i, j]]``). Called at the linearization point
       and at trial points (step control) with the same frozen constants. Anything else
       (another number of pairs, wrong sizes, non-numeric dtypes) is a one-line
       :class:`~polypat.errors.PluginError` naming the term and its plugin, as is an
       exception a third-party term raises in any of these methods.
       :func:`polypat.optimization.check_jacobian` compares ``J`` with finite differences.
       Optionally ``values(x) -> list[r]``, the same residuals without the Jacobian, for the
       step control's energy evaluations at trial points (default: from ``residuals``).

    The factory's result must have this class's methods (subclass it); :func:`~polypat.optimization.optimize`
    sets its ``name`` to the registry name it was asked for.

    Class attributes
    ----------------
    name : str
        Registry name.
    default_weight : float
        The weight when the user gives none (in the normalized frame, mean edge 1).
    units : str
        Units of the residual in the user's frame (``"length"``, ``"length^2"``):
        documents how a weight scales if one works outside the normalized frame.
    role : str
        What the term is for, which decides how the default solver treats it:
        ``"regularizer"`` (smoothness, symmetry, design intent: keeps its weight, listed by
        ``polypat optimize --regularizer``, counts for the regularity warning), ``"core"`` or
        ``"degeneracy"`` (their weights are raised with planarity's when planarity stalls,
        x3 up to 100x; closeness and boundary are kept by name). Give the descriptor the
        same role (:class:`~polypat.descriptors.EnergyTermDescriptor`; the CLI reads that one).
    """

    name: str = "term"
    default_weight: float = 1.0
    units: str = "length"
    role: str = "regularizer"

    def __init__(self, problem, **options):
        if options:
            raise TypeError(f"energy term {self.name!r} got unknown options: {', '.join(options)}")

    def groups(self, problem) -> list[ResidualGroup]:  # pragma: no cover - abstract
        raise NotImplementedError

    def update(self, problem, x: np.ndarray) -> None:
        """Per-iteration re-estimation (default: nothing)."""

    def residuals(self, x: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:  # pragma: no cover
        raise NotImplementedError

    def values(self, x: np.ndarray) -> list[np.ndarray]:
        """Per group the residuals ``r`` of :meth:`residuals` alone, the same numbers (the energy
        at a trial point needs no Jacobian). Default: :meth:`residuals` without its ``J``;
        override where leaving the Jacobian out saves work."""
        return [r for r, _ in self.residuals(x)]

    def defects(self, x: np.ndarray) -> int:
        """Number of places where the hard requirement this term guards is broken at ``x``.

        A soft term can be satisfied only approximately; e.g. Eq. 9 asks corners for a
        margin, and a corner below zero is a fold. The solver does not report convergence
        while any term has defects (default: none).
        """
        return 0

    def info(self) -> dict:
        """JSON-friendly description for reports (override to add options)."""
        return {"name": self.name, "units": self.units, "role": self.role}

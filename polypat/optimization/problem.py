"""The optimization problem: normalized frame, variable layout, terms and their assembly."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import OptimizationError, PluginError
from ..mesh import PolyMesh
from ..metrics import pca_planes
from ..metrics import planarity as face_planarity
from ..registry import blaming, get_registry
from .terms import EnergyTerm, ResidualGroup

__all__ = ["Frame", "Block", "Problem", "Linearization"]


@dataclass(frozen=True)
class Frame:
    """Similarity between the user's frame and the optimizer's: ``x_norm = (x - center) / scale``.

    ``scale`` is the pattern's mean edge length, so in the normalized frame the mean
    edge is 1 and the default weights mean the same on any model size and unit.
    """

    center: np.ndarray
    scale: float

    @classmethod
    def for_mesh(cls, mesh: PolyMesh) -> "Frame":
        s = mesh.mean_edge_length
        if not np.isfinite(s) or s <= 0:
            raise OptimizationError("the pattern has no edges of positive length")
        return cls(center=mesh.vertices.mean(axis=0), scale=float(s))

    def to_normalized(self, P: np.ndarray) -> np.ndarray:
        return (np.asarray(P, dtype=float) - self.center) / self.scale

    def to_user(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(P, dtype=float) * self.scale + self.center


@dataclass
class Block:
    """A named block of optimization variables.

    ``eliminate=True`` marks variables whose rows of J^T J form independent
    ``block_size`` x ``block_size`` blocks (each residual row touches at most one such
    block): the solver removes them by a Schur complement before factorizing.
    """

    name: str
    init: np.ndarray
    block_size: int = 1
    eliminate: bool = False
    offset: int = -1

    @property
    def size(self) -> int:
        return int(self.init.size)

    @property
    def slice(self) -> slice:
        if self.offset < 0:
            raise OptimizationError("variable layout not frozen yet")
        return slice(self.offset, self.offset + self.size)


@dataclass
class Linearization:
    """Weighted residuals and Jacobian at one point (rows already scaled by sqrt(weight)).

    ``J`` is CSR with a fixed sparsity pattern (only ``J.data`` changes between iterations).
    """

    r: np.ndarray
    J: sp.csr_matrix
    energy: float
    energies: dict = field(default_factory=dict)


class Problem:
    """A pattern, its reference surface and the energy terms, in the normalized frame.

    Parameters
    ----------
    mesh : PolyMesh
        The pattern (user frame).
    reference : ReferenceSurface or None
        Built in the *normalized* frame (see :meth:`from_user`), or None.
    frame : Frame
    fixed_vertices : array of int, optional
        Vertices that must not move.
    beta : float
        The damping weight of Eq. 4, ``beta |x - x_prev|^2``.
    """

    def __init__(
        self, mesh: PolyMesh, reference, frame: Frame, *, fixed_vertices=None, beta: float = 1e-6
    ):
        self.user_mesh = mesh
        self.frame = frame
        self.mesh = mesh.with_vertices(frame.to_normalized(mesh.vertices))
        self.reference = reference
        self.beta = float(beta)
        self.blocks: dict[str, Block] = {}
        self.terms: list[EnergyTerm] = []
        self.weights: list[float] = []
        self._frozen = False
        self._round = 0  # update() rounds, and the vertices' closest points of the latest one
        self._vertex_hits = None
        self._planes = None  # (vertices, normals, distances) of the latest face_planes() call
        self.add_variables("vertices", self.mesh.vertices.ravel(), block_size=3)
        fixed = np.zeros(mesh.n_vertices, dtype=bool)
        if fixed_vertices is not None:
            idx = np.asarray(fixed_vertices)
            if idx.dtype == bool:
                if idx.shape != (mesh.n_vertices,):
                    raise OptimizationError("fixed_vertices mask has the wrong length")
                fixed = idx.copy()
            else:
                idx = idx.astype(np.int64).ravel()
                if idx.size and (idx.min() < 0 or idx.max() >= mesh.n_vertices):
                    raise OptimizationError("fixed_vertices index out of range")
                fixed[idx] = True
        self.fixed_vertices = fixed

    # ------------------------------------------------------------- variables
    def add_variables(
        self, name: str, init, *, block_size: int = 1, eliminate: bool = False
    ) -> Block:
        """Allocate a block of variables (before :meth:`freeze`); returns the :class:`Block`."""
        if self._frozen:
            raise OptimizationError("cannot add variables after the layout is frozen")
        if name in self.blocks:
            raise OptimizationError(f"variable block {name!r} already exists")
        init = np.asarray(init, dtype=float).ravel().copy()
        if init.size % block_size:
            raise OptimizationError(
                f"block {name!r}: size {init.size} not a multiple of {block_size}"
            )
        b = Block(name, init, int(block_size), bool(eliminate))
        self.blocks[name] = b
        return b

    def face_normals(self) -> Block:
        """The shared unit face-normal variables (one 3-vector per face), created on first call."""
        if "normals" not in self.blocks:
            self.add_variables(
                "normals", self.mesh.face_normals.ravel(), block_size=3, eliminate=True
            )
        return self.blocks["normals"]

    def freeze(self) -> None:
        """Fix the layout: kept blocks first (vertices first of all), eliminated blocks last."""
        if self._frozen:
            return
        off = 0
        order = [b for b in self.blocks.values() if not b.eliminate] + [
            b for b in self.blocks.values() if b.eliminate
        ]
        for b in order:
            b.offset = off
            off += b.size
        self.n_variables = off
        self.n_kept = sum(b.size for b in self.blocks.values() if not b.eliminate)
        self._frozen = True

    def cols(self, name: str, index=None) -> np.ndarray:
        """Global indices of block ``name`` as (n_items, block_size), optionally of selected items."""
        b = self.blocks[name]
        idx = np.arange(b.offset, b.offset + b.size).reshape(-1, b.block_size)
        return idx if index is None else idx[np.asarray(index)]

    def vertex_cols(self, vertices) -> np.ndarray:
        """(..., 3) global indices of the x, y, z of the given vertices."""
        v = np.asarray(vertices, dtype=np.int64)
        return self.blocks["vertices"].offset + 3 * v[..., None] + np.arange(3)

    def initial_x(self) -> np.ndarray:
        """The start vector (every block's ``init``). Freezes the layout: for solvers, after every
        term is added (an energy term's factory reads ``problem.mesh`` or its block's ``init``)."""
        self.freeze()
        x = np.empty(self.n_variables)
        for b in self.blocks.values():
            x[b.slice] = b.init
        return x

    def vertices_of(self, x: np.ndarray) -> np.ndarray:
        """(n, 3) vertex positions (normalized frame) in ``x``."""
        return x[self.blocks["vertices"].slice].reshape(-1, 3)

    def block_of(self, x: np.ndarray, name: str) -> np.ndarray:
        b = self.blocks[name]
        return x[b.slice].reshape(-1, b.block_size)

    # ----------------------------------------------------------------- terms
    def add_term(self, term: EnergyTerm, weight: float) -> None:
        if self._frozen:
            raise OptimizationError("cannot add terms after the layout is frozen")
        w = float(weight)
        if not np.isfinite(w) or w < 0:
            raise OptimizationError(
                f"weight of {term.name!r} must be a non-negative number, got {weight!r}"
            )
        self.terms.append(term)
        self.weights.append(w)

    def setup(self) -> None:
        """Freeze the layout and collect the residual groups (the Jacobian's CSR pattern is built
        on first use by :meth:`linearize`)."""
        self.freeze()
        self._groups: list[tuple[int, ResidualGroup]] = []
        self._term_groups: list[list[ResidualGroup]] = []
        for ti, t in enumerate(self.terms):
            with blaming("energy", t.name, "energy term"):
                groups = t.groups(self)
            if not isinstance(groups, (list, tuple)) or not all(
                isinstance(g, ResidualGroup) for g in groups
            ):
                raise _contract_error(
                    t, f"groups() returned {type(groups).__name__}, not a list of ResidualGroup"
                )
            for g in groups:
                if g.cols.size and (g.cols.min() < 0 or g.cols.max() >= self.n_variables):
                    raise _contract_error(t, f"group {g.name!r}: column index out of range")
                self._groups.append((ti, g))
            self._term_groups.append(list(groups))
        row0 = 0
        self._group_rows = []
        for _, g in self._groups:
            self._group_rows.append(slice(row0, row0 + g.n_rows))
            row0 += g.n_rows
        self.n_residuals = row0
        self._csr = None  # the Jacobian's CSR pattern, built by the first linearize()
        # fixed vertices: their Jacobian columns are zeroed, so the step leaves them alone
        fixed_cols = np.zeros(self.n_variables, dtype=bool)
        if self.fixed_vertices.any():
            fixed_cols[self.vertex_cols(np.flatnonzero(self.fixed_vertices)).ravel()] = True
        self.fixed_cols = fixed_cols
        self._group_fixed = [
            fixed_cols[g.cols] if fixed_cols.any() else None for _, g in self._groups
        ]

    def rows_per_term(self) -> dict[str, int]:
        """Residual rows per term name (after :meth:`setup`)."""
        out: dict[str, int] = {}
        for ti, g in self._groups:
            name = self.terms[ti].name
            out[name] = out.get(name, 0) + int(g.n_rows)
        return out

    def update(self, x: np.ndarray) -> None:
        """Per-iteration re-estimation in every term (may reset auxiliary variables in ``x``)."""
        self._round += 1
        for t in self.terms:
            with blaming("energy", t.name, "energy term"):
                t.update(self, x)

    def vertex_closest(self, x: np.ndarray):
        """The reference's closest points to the vertices of ``x`` in this :meth:`update` round.

        One warm-started query per round (hinted by the previous round's answer), shared by the
        terms that need the vertices' foot points or the surface normal there (closeness, the
        reference normals of Eq. 9, ...): a term calling this from its ``update`` gets the same
        :class:`~polypat.reference.ClosestPoints` as the others. Vertex positions must not change
        within a round (``update`` may reset auxiliary variables only). A query made for the same
        vertex positions before the round (the solver's health check of an accepted iterate) is
        reused.

        Raises
        ------
        OptimizationError
            Without a reference surface.
        """
        if self.reference is None:
            raise OptimizationError("no reference surface to query")
        V = self.vertices_of(x)
        # keyed on the positions, not only the round: the solver's health check of an accepted
        # iterate comes before the next round and must see that iterate, not the round's start
        if self._vertex_hits is None or not np.array_equal(self._vertex_hits[2], V):
            prev = self._vertex_hits[1] if self._vertex_hits is not None else None
            self._vertex_hits = (self._round, self.reference.closest(V, hint=prev), V.copy())
        return self._vertex_hits[1]

    def face_planes(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """PCA planes of the faces of degree >= 4 (in face order) at the vertices of ``x``:
        :func:`polypat.metrics.pca_planes`' ``(normals, distances)``.

        The latest answer is kept while the vertices are the same (compared by value): the solver's
        planarity check of an accepted iterate and the planarity term's normal refit in the next
        :meth:`update` ask for the same planes.
        """
        V = self.vertices_of(x)
        if self._planes is None or not np.array_equal(self._planes[0], V):
            faces = np.flatnonzero(self.mesh.face_counts > 3)
            self._planes = (V.copy(), *pca_planes(self.mesh, V, faces))
        return self._planes[1], self._planes[2]

    def planarity(self, x: np.ndarray) -> np.ndarray:
        """Per-face planarity at the vertices of ``x``: :func:`polypat.metrics.planarity` of the
        normalized mesh, from :meth:`face_planes`."""
        return face_planarity(self.mesh, self.vertices_of(x), distances=self.face_planes(x)[1])

    def raw_residuals(self, x: np.ndarray) -> list:
        """Unweighted ``[(r, J), ...]`` of every group (terms' :meth:`EnergyTerm.residuals`).

        Raises
        ------
        PluginError
            A term returned other than one ``(r, J)`` per group of its ``groups()``, with ``r``
            of ``rows`` and ``J`` of ``rows * k`` real numbers (``k`` columns per row), or a
            third-party term raised.
        """
        out = []
        for t, groups in zip(self.terms, self._term_groups):
            with blaming("energy", t.name, "energy term"):
                res = t.residuals(x)
            out.extend(_checked_residuals(t, groups, res))
        return out

    def raw_values(self, x: np.ndarray) -> list:
        """Unweighted residuals ``r`` of every group, without Jacobians: a term's
        :meth:`EnergyTerm.values` where it overrides it, else its checked :meth:`raw_residuals`
        output's ``r``.

        Raises
        ------
        PluginError
            As :meth:`raw_residuals`; or an overriding ``values`` returned other than one ``r``
            of ``rows`` real numbers per group.
        """
        out = []
        for t, groups in zip(self.terms, self._term_groups):
            own = isinstance(t, EnergyTerm) and type(t).values is not EnergyTerm.values
            with blaming("energy", t.name, "energy term"):
                res = t.values(x) if own else t.residuals(x)
            out.extend(
                _checked_values(t, groups, res)
                if own
                else [r for r, _ in _checked_residuals(t, groups, res)]
            )
        return out

    def nonfinite_terms(self, raw) -> list[str]:
        """Which terms returned NaN or infinite values in ``raw`` (:meth:`raw_residuals` output).

        Meant for after a non-finite energy or step was detected (it scans every group), to
        say which term is to blame.

        Returns
        -------
        list of str
            ``"'name' (residuals)"``, ``"'name' (Jacobian)"`` or ``"'name' (residuals,
            Jacobian)"`` per offending term, in term order; empty if every value is finite.
        """
        bad: dict[int, list[str]] = {}
        for (ti, _), (r, J) in zip(self._groups, raw):
            for what, a in (("residuals", r), ("Jacobian", J)):
                if not np.all(np.isfinite(np.asarray(a, dtype=float))) and what not in bad.get(
                    ti, []
                ):
                    bad.setdefault(ti, []).append(what)
        return [f"{self.terms[ti].name!r} ({', '.join(w)})" for ti, w in sorted(bad.items())]

    @staticmethod
    def _slack_free(g: ResidualGroup, r):
        """A group's residual as the energy counts it, and the slack ``nu^2`` (None for equalities):
        the slack ``nu^2 = max(a, 0)`` minimizes an inequality row's ``(a - nu^2)^2``."""
        r = np.asarray(r, dtype=float).ravel()
        if not g.inequality:
            return r, None
        nu2 = np.maximum(r, 0.0)
        return r - nu2, nu2

    def _evaluate(self, x: np.ndarray, damping: float, raw=None):
        rs, Js = [], []
        energies: dict[str, float] = {t.name: 0.0 for t in self.terms}
        raw = self.raw_residuals(x) if raw is None else raw
        for gi, ((ti, g), (r, J)) in enumerate(zip(self._groups, raw)):
            t = self.terms[ti]
            w = self.weights[ti]
            r, nu2 = self._slack_free(g, r)
            # eliminating an inequality's linearized slack step exactly (Schur on a 1x1 block)
            # scales the row weight by d / (d + 4 nu^2 w)
            wr = w if nu2 is None else w * damping / (damping + 4.0 * nu2 * w)
            energies[t.name] += float(
                w * np.einsum("i,i->", r, r)
            )  # not BLAS: its threads stall on a busy machine
            sw = np.sqrt(wr)
            rs.append(r * sw)
            J = np.asarray(J, dtype=float).reshape(g.cols.shape)
            J = J * (sw[:, None] if np.ndim(sw) else sw)
            fx = self._group_fixed[gi]
            if fx is not None:
                J = np.where(fx, 0.0, J)
            Js.append(J)
        return rs, Js, energies

    def _energies(self, values) -> tuple[float, dict]:
        """Total and per-term energy from every group's unweighted residuals ``values``."""
        energies: dict[str, float] = {t.name: 0.0 for t in self.terms}
        for (ti, g), r in zip(self._groups, values):
            r = self._slack_free(g, r)[0]
            energies[self.terms[ti].name] += float(self.weights[ti] * np.einsum("i,i->", r, r))
        return float(sum(energies.values())), energies

    def linearize_groups(self, x: np.ndarray, damping: float, raw=None):
        """Per-group weighted residuals and Jacobian blocks ``(rs, Js, energies)`` (Js[g] matches
        ``group.cols``; fixed-vertex entries zeroed). ``raw`` reuses :meth:`raw_residuals` output."""
        return self._evaluate(x, float(damping), raw)

    @property
    def groups(self) -> list[ResidualGroup]:
        """All residual groups in assembly order (after :meth:`setup`)."""
        return [g for _, g in self._groups]

    def energy(self, x: np.ndarray) -> tuple[float, dict]:
        """Total and per-term energy at ``x`` with the current frozen per-iteration data."""
        return self._energies(self.raw_values(x))

    def energy_raw(self, raw) -> tuple[float, dict]:
        """Like :meth:`energy` from :meth:`raw_residuals` output."""
        return self._energies([r for r, _ in raw])

    def linearize(self, x: np.ndarray, damping: float | None = None) -> Linearization:
        """Weighted residuals and Jacobian at ``x`` (call :meth:`update` first).

        ``damping`` is the total diagonal damping the solver will add (beta + LM term); it
        enters the exact elimination of the slack variables.
        """
        d = self.beta if damping is None else float(damping)
        rs, Js, energies = self._evaluate(x, d)
        r = np.concatenate(rs) if rs else np.zeros(0)
        v = np.concatenate([J.ravel() for J in Js]) if Js else np.zeros(0)
        ell_to_csr, indices, indptr = self._csr_pattern()
        data = np.bincount(ell_to_csr, weights=v, minlength=len(indices))
        J = sp.csr_matrix((data, indices, indptr), shape=(self.n_residuals, self.n_variables))
        return Linearization(r=r, J=J, energy=float(sum(energies.values())), energies=energies)

    def _csr_pattern(self):
        """CSR pattern of the stacked Jacobian with duplicates merged, and each ELL entry's slot in
        it (``(ell_to_csr, indices, indptr)``); built on first use: the solver's fixed-pattern
        assembly never needs it (its ``np.unique`` took 0.4 s of setup at 50,000 vertices)."""
        if self._csr is None:
            k = [g.cols.shape[1] for _, g in self._groups]
            rows = np.repeat(
                np.arange(self.n_residuals), np.repeat(k, [g.n_rows for _, g in self._groups])
            )
            cols = (
                np.concatenate([g.cols.ravel() for _, g in self._groups])
                if self._groups
                else np.zeros(0, np.int64)
            )
            uniq, pos = np.unique(rows * self.n_variables + cols, return_inverse=True)
            ur, uc = uniq // self.n_variables, uniq % self.n_variables
            indptr = np.zeros(self.n_residuals + 1, dtype=np.int64)
            np.add.at(indptr, ur + 1, 1)
            np.cumsum(indptr, out=indptr)
            self._csr = (pos.ravel(), uc.astype(np.int64), indptr)
        return self._csr

    def user_vertices(self, x: np.ndarray) -> np.ndarray:
        return self.frame.to_user(self.vertices_of(x))

    def describe(self) -> dict:
        """Layout summary for reports."""
        self.freeze()
        return {
            "n_variables": int(self.n_variables),
            "n_kept": int(self.n_kept),
            "n_residuals": int(getattr(self, "n_residuals", 0)),
            "n_slacks": int(sum(g.n_rows for _, g in getattr(self, "_groups", []) if g.inequality)),
            "blocks": {
                b.name: {"size": b.size, "block_size": b.block_size, "eliminate": b.eliminate}
                for b in self.blocks.values()
            },
            "frame": {"center": self.frame.center.tolist(), "scale": self.frame.scale},
            "terms": [{**t.info(), "weight": w} for t, w in zip(self.terms, self.weights)],
        }


def _contract_error(term: EnergyTerm, problem: str) -> PluginError:
    """The one-line error about an energy term that broke the contract, naming its plugin."""
    owner = get_registry().describe_owner("energy", term.name)
    return PluginError(f"energy term {term.name!r}{owner}: {problem}")


def _checked_values(term: EnergyTerm, groups: list[ResidualGroup], res) -> list:
    """``res``, a term's :meth:`EnergyTerm.values` output, if it has one ``r`` of ``rows`` real
    numbers per group; else the :func:`_contract_error`."""
    if not isinstance(res, (list, tuple)) or len(res) != len(groups):
        n = len(res) if isinstance(res, (list, tuple)) else type(res).__name__
        raise _contract_error(
            term,
            f"values() returned {n} residual arrays, expected {len(groups)} "
            "(one per group of groups())",
        )
    for g, r in zip(groups, res):
        a = np.asarray(r)
        if a.size != g.n_rows or a.dtype.kind not in "biuf":
            raise _contract_error(
                term,
                f"group {g.name!r}: values() gave shape {a.shape} and dtype {a.dtype}, "
                f"expected ({g.n_rows},) real numbers",
            )
    return list(res)


def _checked_residuals(term: EnergyTerm, groups: list[ResidualGroup], res) -> list:
    """``res``, a term's :meth:`EnergyTerm.residuals` output, if it has one ``(r, J)`` per group,
    ``r`` with ``rows`` and ``J`` with ``rows * k`` real numbers; else the :func:`_contract_error`."""
    if not isinstance(res, (list, tuple)) or len(res) != len(groups):
        n = len(res) if isinstance(res, (list, tuple)) else type(res).__name__
        raise _contract_error(
            term,
            f"residuals() returned {n} (r, J) pairs, expected {len(groups)} "
            "(one per group of groups())",
        )
    for g, item in zip(groups, res):
        if not isinstance(item, (list, tuple)) or len(item) != 2:
            raise _contract_error(
                term,
                f"group {g.name!r}: residuals() must give an (r, J) pair, "
                f"got {type(item).__name__}",
            )
        for what, a, size, shape in (
            ("r", item[0], g.n_rows, f"({g.n_rows},)"),
            ("J", item[1], g.cols.size, f"{g.cols.shape}"),
        ):
            a = np.asarray(a)
            if a.size != size or a.dtype.kind not in "biuf":
                raise _contract_error(
                    term,
                    f"group {g.name!r}: {what} has shape {a.shape} and dtype {a.dtype}, "
                    f"expected {shape} real numbers",
                )
    return list(res)

"""``optimize()``: build the problem from registry plugins, run a solver plugin, report."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .. import _args
from .._spelling import Option, message
from .._spelling import message as spelled  # optimize() has a local 'message'
from ..errors import OptimizationError, PluginError
from ..mesh import PolyMesh
from ..registry import blaming
from .band import (
    DEFAULT_MAX_DEVIATION,
    MIN_EDGE,
    MIN_EDGE_KEEP,
    band_mode,
    describe_regions,
    format_length,
    parse_max_deviation,
)
from .problem import Frame, Problem
from .result import OptimizeResult, SolverOutcome
from .terms import EnergyTerm

log = logging.getLogger(__name__)

__all__ = ["optimize", "DEFAULT_TERMS", "BOUNDARY_MODES", "progress_line"]

#: energy terms used when ``terms`` is not given (registry names)
DEFAULT_TERMS = (
    "planarity",
    "closeness",
    "self-intersection",
    "edge-ratio",
    "min-edge",
    "edge-proportion",
)
BOUNDARY_MODES = ("edge", "free", "fixed", "guided")


def progress_line(entry: Mapping) -> str:
    """One line of per-iteration progress from a history entry (what the CLIs print on stderr)."""
    line = (
        f"iteration {entry['iteration']:4d}  energy {entry['energy']:.4e}  "
        f"max planarity {entry['planarity_max']:.3e}  step {entry['step']:.2e}"
    )
    if "regularizer_fade" in entry:
        line += f"  regularizers weakened to {entry['regularizer_fade']:.3g}x"
    return line


def _reference_surface(reference, frame: Frame):
    from ..reference import ReferenceSurface, _as_vf

    V, F = _as_vf(reference)
    return ReferenceSurface((frame.to_normalized(V), F))


def _normalized_reference(reference, mesh: PolyMesh, frame: Frame):
    """The reference surface (path, mesh, ...) in the pattern's units and the normalized frame, or None."""
    from ..io import as_reference

    if reference is None:
        return None
    return _reference_surface(as_reference(reference, mesh), frame)


def _term_specs(terms, boundary: str, has_reference: bool = True) -> list[tuple[str, dict]]:
    extra = {"guided": ("boundary", {}), "edge": ("boundary", {"inner": "free"})}.get(boundary)
    if boundary == "edge" and not has_reference:
        extra = None
    if terms is None:
        specs = [(n, {}) for n in DEFAULT_TERMS]
        if extra:
            specs.append(extra)
        return specs
    if isinstance(terms, Mapping):
        out = [(str(k), dict(v or {})) for k, v in terms.items()]
    else:
        out = []
        for t in terms:
            if isinstance(t, str):
                out.append((t, {}))
            else:
                name, opts = t
                out.append((str(name), dict(opts or {})))
    if extra and "boundary" not in {n for n, _ in out}:
        out.append(extra)  # boundary='guided' / 'edge' means the term, whatever the list
    return out


def _drop_normals(mesh: PolyMesh) -> PolyMesh:
    """``mesh`` without the vertex / corner normals it was read with (a USD ``normals`` primvar, an OBJ's
    ``vn``): the vertices moved, so they no longer fit (seen: up to 8.6 degrees off after optimizing).
    A viewer computes fresh ones from the faces."""
    records = dict(mesh.metadata.get("usd_primvars") or {})
    stale = [
        (where, key)
        for where, data in (("vertex", mesh.vertex_data), ("corner", mesh.corner_data))
        for key in data
        if key in ("normals", "normal", "N")
        or str(records.get(f"{where}:{key}", {}).get("type", "")).startswith("normal3")
    ]
    if not stale:
        return mesh
    out = mesh.copy(
        vertex_data={k: v for k, v in mesh.vertex_data.items() if ("vertex", k) not in stale},
        corner_data={k: v for k, v in mesh.corner_data.items() if ("corner", k) not in stale},
    )
    for where, key in stale:
        records.pop(f"{where}:{key}", None)
    out.metadata = (
        {**mesh.metadata, "usd_primvars": records}
        if records
        else {k: v for k, v in mesh.metadata.items() if k != "usd_primvars"}
    )
    log.info(
        "dropped the input's %s: they do not fit the moved vertices",
        ", ".join(f"{w} {k}" for w, k in stale),
    )
    return out


def _check_faces(mesh: PolyMesh) -> None:
    """Refuse faces the optimizer cannot take (cheap checks, no topology: the benchmark's setup): a
    vertex index that does not exist, fewer than three corners, a corner repeated in a row."""
    flat, counts = mesh.face_indices, mesh.face_counts
    if not counts.size:
        raise OptimizationError("the pattern has no faces")
    bad = np.flatnonzero((flat < 0) | (flat >= mesh.n_vertices))
    if bad.size:
        f = int(np.searchsorted(mesh.face_offsets, bad[0], side="right") - 1)
        raise OptimizationError(
            f"the pattern is invalid: face {f} refers to vertex {int(flat[bad[0]])}, which does "
            f"not exist ({mesh.n_vertices} vertices; mesh.validate() lists every problem)"
        )
    if counts.min() < 3:
        raise OptimizationError(
            f"the pattern is invalid: face {int(np.argmin(counts))} has {int(counts.min())} "
            "corners (mesh.repaired() drops such faces)"
        )
    nxt = np.arange(flat.size) + 1
    nxt[mesh.face_offsets[1:] - 1] = mesh.face_offsets[
        :-1
    ]  # a face's last corner is followed by its first
    rep = np.flatnonzero(flat == flat[nxt])
    if rep.size:
        f = int(np.searchsorted(mesh.face_offsets, rep[0], side="right") - 1)
        raise OptimizationError(
            f"the pattern is invalid: face {f} repeats vertex {int(flat[rep[0]])} "
            "(a collapsed edge; mesh.repaired() removes repeated corners)"
        )


BAND_TERM = "deviation-band"
#: the smallest band the result is measured against (mean edges): a band of 0 holds to within this
BAND_FLOOR = 1e-6


def _with_band(specs, reg, deviation: float, band: str) -> list[tuple[str, dict]]:
    """``specs`` with the deviation-band term bounding at ``deviation`` mean edges (its own
    ``bound`` / ``centres`` options, given in ``terms`` / ``term_options``, win)."""
    if reg.find("energy", BAND_TERM) is None:
        return specs
    out = [(n, dict(o)) for n, o in specs]
    for name, opts in out:
        if reg.get("energy", name).name == BAND_TERM:
            opts.setdefault("bound", deviation)
            opts.setdefault("centres", band == "centres")
            return out
    return out + [(BAND_TERM, {"bound": deviation, "centres": band == "centres"})]


def _merge_term_options(specs, term_options, reg) -> list[tuple[str, dict]]:
    """``specs`` with ``term_options`` merged into the options of the same terms (aliases count as
    their term); a term not among them is appended with its options."""
    if not term_options:
        return specs
    out = [(n, dict(o)) for n, o in specs]
    canon = [reg.get("energy", n).name for n, _ in out]
    for name, extra in term_options.items():
        d = reg.get("energy", str(name))
        if d.name in canon:
            out[canon.index(d.name)][1].update(extra or {})
        else:
            out.append((str(name), dict(extra or {})))
            canon.append(d.name)
    return out


def optimize(
    mesh: PolyMesh,
    reference=None,
    *,
    weights: Mapping[str, float] | None = None,
    iterations: int = 100,
    tolerance: float = 1e-3,
    step_tolerance: float = 1e-3,
    terms: Sequence | Mapping | None = None,
    term_options: Mapping[str, Mapping] | None = None,
    fixed_vertices=None,
    boundary: str = "edge",
    solver: str = "guided-projection",
    solver_options: Mapping | None = None,
    beta: float = 1e-6,
    callback: Callable[[dict], bool | None] | None = None,
    verbose: bool = False,
    max_deviation: float | str | None = DEFAULT_MAX_DEVIATION,
    band: str = "vertices",
) -> OptimizeResult:
    """Make the faces of ``mesh`` planar, close to ``reference`` and regular.

    Parameters
    ----------
    mesh : PolyMesh
        The pattern (any face degrees; triangles need no planarity).
    reference : path, PolyMesh, trimesh.Trimesh, (V, F) or ReferenceSurface, optional
        The reference surface (triangulated; a path is read with :func:`polypat.load_reference`).
        Required by the closeness and boundary terms. A mesh whose ``metadata`` records other
        units than the pattern's (USD ``metersPerUnit``) is scaled into the pattern's units.
        A pattern lying more than 5 mean edge lengths (median) from it is refused.
    weights : mapping of str to float, optional
        Term name -> weight (finite, >= 0; 0 drops the term), overriding the defaults
        (planarity 1, closeness 0.1, self-intersection 1, edge-ratio, min-edge and
        edge-proportion 0.01). A
        weight for a term not in ``terms`` adds it.
    iterations : int, default 100
        Maximum number of (accepted) iterations (>= 0).
    tolerance : float, default 1e-3
        Converged when the max face planarity (max vertex distance to the PCA plane /
        mean edge) is below this ...
    step_tolerance : float, default 1e-3
        ... and the largest vertex step of the last iteration is below this (mean edges), or
        the energy stalls, or 15 iterations have passed since the first planar iterate
        (unless ``solver_options={"settle": False}``; ``"settle_iterations"`` sets the 15).
    terms : sequence or mapping, optional
        Registry names of the energy terms, or ``{name: options}``: the whole list, replacing
        :data:`DEFAULT_TERMS` (the default, + ``"boundary"`` with ``boundary="guided"``); a list
        without ``planarity`` is reported in the result's warnings.
    term_options : mapping, optional
        ``{name: options}`` merged into the options of those terms (of ``terms``, by default of
        :data:`DEFAULT_TERMS`), e.g. ``{"self-intersection": {"center": "barycenter"}}``; a name
        not among the terms adds it, as a weight does.
    fixed_vertices : array of int or bool mask, optional
        Vertices that must not move: indices in ``range(mesh.n_vertices)``, or a bool mask with
        one entry per vertex.
    boundary : {'edge', 'free', 'fixed', 'guided'}, default 'edge'
        ``edge`` (default): boundary vertices that start on the reference surface's boundary
        curve slide along it, the others move freely -- a pattern reaching the edge of an
        open surface cannot slide over it (measured, closeness max: (4,8,8) on a cylinder patch
        1.28 mean edges with ``free``, 0.028 with ``edge``; Cairo on a wavy height field 1.24,
        0.53, and 0.069 with ``guided``); a pattern whose boundary runs along the reference's
        edge (within 1.5 boundary tiles, median: e.g. one from a base made on that reference) is held
        as with ``guided``, so it does not shrink away from it; a pattern well inside the
        reference behaves as with ``free``. Wherever the boundary term applies, no boundary
        vertex crosses the reference's edge outward. A weight for the ``boundary`` term switches on ``guided`` behaviour. ``free``: all move freely; ``fixed``: boundary vertices stay put;
        ``guided``: as ``edge``, and the other boundary vertices slide along the pattern's
        own boundary line (the ``boundary`` term).
    solver : str, default 'guided-projection'
        Registry name of the solver.
    solver_options : mapping, optional
        Passed to the solver factory (``backend=``, ``max_step=``, ...).
    beta : float, default 1e-6
        Damping weight of Eq. 4 (>= 0).
    callback : callable, optional
        ``callback(info) -> bool | None`` after each iteration with the history entry and
        ``info["vertices"]``, the iterate's (n, 3) vertex positions; returning True stops the run.
    verbose : bool
        Log per-iteration progress (logging, INFO).
    max_deviation : float, str or None, default '0.05e'
        The deviation band: every vertex (with ``band='centres'`` every panel centre too) stays
        within this distance of the reference (the ``deviation-band`` term, an inequality with
        slacks; weight 10, raised with planarity's when planarity stalls). A number in model units,
        a length with a unit (``'20mm'``; the pattern must record its units) or mean edges of the
        input pattern (``'0.05e'``, the default); None or ``'none'``: no band. Without a reference
        there is no band. An iterate outside the band is not returned while one inside it exists;
        where planarity cannot be reached inside it the result says so and where
        (``result.health["infeasible"]``: regions of non-planar faces with their centroids).
    band : {'vertices', 'centres'}, default 'vertices'
        What the band bounds: the vertices, or the vertices and the face barycenters.

    Returns
    -------
    OptimizeResult
        ``mesh`` (the optimized pattern), ``converged`` and ``message`` (what happened),
        ``iterations``, ``metrics``, ``warnings``, ``history``; ``to_dict()`` for JSON.

    Raises
    ------
    OptimizationError
        Bad inputs, naming the argument (``iterations`` not an integer >= 0, a tolerance or
        weight that is no finite number, ``fixed_vertices`` out of range, an option the solver
        does not take, no edges, unknown boundary mode, a term needs a reference ...).
    PluginError
        Unknown term or solver name.
    """
    from ..registry import get_registry

    t0 = time.perf_counter()
    checked = _check_arguments(
        mesh,
        boundary=boundary,
        iterations=iterations,
        tolerance=tolerance,
        step_tolerance=step_tolerance,
        beta=beta,
        weights=weights,
        callback=callback,
        terms=terms,
        term_options=term_options,
        solver_options=solver_options,
        band=band,
        max_deviation=max_deviation,
    )
    reg = get_registry()
    # the solver first: a bad solver option is reported before the reference structures are built
    sd, slv = _make_solver(reg, solver, solver_options)
    built = _build_problem(
        mesh,
        reference,
        reg,
        checked,
        terms=terms,
        term_options=term_options,
        fixed_vertices=fixed_vertices,
        boundary=boundary,
        max_deviation=max_deviation,
    )
    outcome = _solve(
        reg,
        sd,
        slv,
        built.problem,
        iterations=checked.iterations,
        tolerance=checked.tolerance,
        step_tolerance=checked.step_tolerance,
        callback=callback,
        verbose=verbose,
    )
    return _report(mesh, built, checked, sd, outcome, t0)


@dataclass
class _Checked:
    """The checked arguments of :func:`optimize` (numbers validated, the band mode spelled out)."""

    iterations: int
    tolerance: float
    step_tolerance: float
    beta: float
    user_w: dict
    band: str
    band_given: bool


@dataclass
class _Built:
    """What :func:`_build_problem` sets up: the problem with its terms and what the report needs."""

    problem: Problem
    ref: Any
    frame: Frame
    fixed: np.ndarray
    specs: list
    used_w: dict
    boundary: str
    deviation: float | None
    deviation_label: str | None
    size_warning: str | None
    m0: Any


def _check_arguments(
    mesh,
    *,
    boundary,
    iterations,
    tolerance,
    step_tolerance,
    beta,
    weights,
    callback,
    terms,
    term_options,
    solver_options,
    band,
    max_deviation,
) -> _Checked:
    """:func:`optimize`'s argument checks, in the order it reports them (raises OptimizationError)."""
    if not isinstance(mesh, PolyMesh):
        raise OptimizationError(
            f"mesh must be a PolyMesh pattern (polypat.load(path) reads one), "
            f"got {type(mesh).__name__}"
        )
    if boundary not in BOUNDARY_MODES:
        raise OptimizationError(
            f"unknown boundary mode {boundary!r}; choose one of {', '.join(BOUNDARY_MODES)}"
        )
    iterations = _args.integer(iterations, "iterations", OptimizationError, minimum=0)
    tolerance = _args.number(tolerance, "tolerance", OptimizationError, positive=True)
    step_tolerance = _args.number(
        step_tolerance, "step_tolerance", OptimizationError, positive=True
    )
    beta = _args.number(beta, "beta", OptimizationError, minimum=0.0)
    user_w = _args.weights(weights, "weights", OptimizationError)
    if callback is not None and not callable(callback):
        raise OptimizationError(f"callback must be callable or None, got {type(callback).__name__}")
    if isinstance(terms, (str, bytes)):
        raise OptimizationError(
            f"terms must be a list of energy term names or {{name: options}}, not the "
            f"string {terms!r} (terms=[{terms!r}]); to set options of the default "
            "terms use term_options="
        )
    if term_options is not None and (
        not isinstance(term_options, Mapping)
        or not all(isinstance(v, Mapping) or v is None for v in term_options.values())
    ):
        raise OptimizationError(
            "term_options must be a mapping of term name -> mapping of options, e.g. "
            "{'self-intersection': {'center': 'barycenter'}}"
        )
    if solver_options is not None and not isinstance(solver_options, Mapping):
        raise OptimizationError(
            f"solver_options must be a mapping, got {type(solver_options).__name__}"
        )
    if not np.all(np.isfinite(mesh.vertices)):
        raise OptimizationError("the pattern has non-finite vertex coordinates")
    _check_faces(mesh)
    band = band_mode(band)
    band_given = max_deviation is not DEFAULT_MAX_DEVIATION
    return _Checked(iterations, tolerance, step_tolerance, beta, user_w, band, band_given)


def _make_solver(reg, solver: str, solver_options):
    """The solver's descriptor and instance (an option it does not take is an OptimizationError)."""
    sd = reg.get("solver", solver)
    try:
        with blaming("solver", sd.name, "solver"):
            slv = sd.factory(**dict(solver_options or {}))
    except (
        TypeError
    ) as exc:  # an option the solver does not take (a third-party bug is a PluginError)
        raise OptimizationError(f"solver {sd.name!r}: {exc}") from exc
    return sd, slv


def _build_problem(
    mesh,
    reference,
    reg,
    checked: _Checked,
    *,
    terms,
    term_options,
    fixed_vertices,
    boundary: str,
    max_deviation,
) -> _Built:
    """The normalized frame and reference, the fixed vertices, the weighted energy terms and the
    problem set up on them, with the metrics of the start."""
    from .. import metrics as metrics_mod

    user_w = checked.user_w
    frame = Frame.for_mesh(mesh)
    deviation, deviation_label = parse_max_deviation(max_deviation, mesh, frame.scale)
    ref = _normalized_reference(reference, mesh, frame)
    if ref is None and deviation is not None and checked.band_given:
        raise OptimizationError(
            f"max_deviation {max_deviation!r} needs a reference surface to stay close to"
        )
    size_warning = None
    if ref is not None:
        ref.check_near(
            frame.to_normalized(mesh.vertices), 1.0, origin=frame.to_normalized(np.zeros(3))
        )
        size_warning = ref.check_size(frame.to_normalized(mesh.vertices))
    fixed = np.zeros(mesh.n_vertices, dtype=bool)
    if fixed_vertices is not None:
        fixed |= _args.vertex_selection(
            fixed_vertices, mesh.n_vertices, "fixed_vertices", OptimizationError
        )
    if boundary == "fixed":
        fixed |= mesh.boundary_vertex_mask
    problem = Problem(mesh, ref, frame, fixed_vertices=fixed, beta=checked.beta)
    used_w: dict[str, float] = {}
    if boundary == "edge" and "boundary" in user_w:
        boundary = (
            "free"  # a weight for the boundary term asks for the term itself (guided), as before
        )
    specs = _merge_term_options(_term_specs(terms, boundary, ref is not None), term_options, reg)
    if ref is not None and deviation is not None:
        specs = _with_band(specs, reg, deviation, checked.band)
    known = {n for n, _ in specs}
    for k in user_w:
        if reg.find("energy", k) is None:
            raise PluginError(
                f"unknown energy term {k!r} in weights; known: {', '.join(reg.names('energy'))}"
            )
    for name, opts in specs:
        d = reg.get("energy", name)
        w = user_w.get(name, user_w.get(d.name, d.default_weight))
        if w == 0:
            continue
        term = _make_term(reg, d, problem, opts)
        if (
            boundary == "edge"
            and d.name == "boundary"
            and opts.get("inner") == "free"
            and not term.info().get("on_reference_boundary")
            and not term.info().get("on_own_boundary")
        ):
            continue  # the default edge mode, and no vertex starts on the reference's boundary
        problem.add_term(term, w)
        used_w[d.name] = w
    for k, w in user_w.items():  # a weight for a term not in the list switches it on
        d = reg.get("energy", k)
        if d.name not in used_w and k not in known and d.name not in known and w > 0:
            problem.add_term(_make_term(reg, d, problem, {}), w)
            used_w[d.name] = w
    if not problem.terms:
        raise OptimizationError("no energy terms with a positive weight")
    problem.setup()
    m0 = _metrics(
        metrics_mod, problem.mesh, ref, frame
    )  # before the solve: reuses the terms' first queries
    return _Built(
        problem,
        ref,
        frame,
        fixed,
        specs,
        used_w,
        boundary,
        deviation,
        deviation_label,
        size_warning,
        m0,
    )


def _solve(
    reg, sd, slv, problem: Problem, *, iterations, tolerance, step_tolerance, callback, verbose
) -> SolverOutcome:
    """Run the solver on the problem (a plugin returning anything but a SolverOutcome is a PluginError)."""
    with blaming("solver", sd.name, "solver"):
        outcome = slv.solve(
            problem,
            iterations=iterations,
            tolerance=tolerance,
            step_tolerance=step_tolerance,
            callback=callback,
            verbose=verbose,
        )
    if not isinstance(outcome, SolverOutcome):
        raise PluginError(
            f"solver {sd.name!r}{reg.describe_owner('solver', sd.name)} returned "
            f"{type(outcome).__name__}, not a SolverOutcome"
        )
    return outcome


def _report(
    mesh, built: _Built, checked: _Checked, sd, outcome: SolverOutcome, t0: float
) -> OptimizeResult:
    """The result: the pattern in the user's frame, its metrics, the health bounds, the verdict
    (a self-intersecting, shrunk or out-of-band iterate is not converged) and the warnings."""
    from .. import metrics as metrics_mod

    problem, ref, frame, fixed = built.problem, built.ref, built.frame, built.fixed
    specs, used_w, boundary, deviation = built.specs, built.used_w, built.boundary, built.deviation
    deviation_label, size_warning, m0 = built.deviation_label, built.size_warning, built.m0
    tolerance, band = checked.tolerance, checked.band
    converged, message = bool(outcome.converged), outcome.message
    V = problem.user_vertices(outcome.x)
    V[fixed] = mesh.vertices[fixed]  # bit-exact (the frame round trip is not)
    out_mesh = _drop_normals(mesh.with_vertices(V))
    # metrics are scale-free (lengths / mean edge): measure in the normalized frame with the
    # reference already built there, then restore the user-frame mean edge length
    m = _metrics(
        metrics_mod,
        problem.mesh.with_vertices(problem.vertices_of(outcome.x)),
        ref,
        frame,
        face_closeness=True,
    )
    flips_vs_input = int(
        np.count_nonzero(np.einsum("ij,ij->i", out_mesh.face_normals, mesh.face_normals) < 0)
    )
    m.summary["n_flipped_vs_input"] = flips_vs_input
    m.summary.update(_area_change(mesh, out_mesh))
    shape = _shape_change(problem.mesh, problem.vertices_of(outcome.x), ref)
    m.summary.update(shape.summary)
    out_mesh.face_data = dict(out_mesh.face_data)
    out_mesh.face_data["polypat:planarity"] = m.planarity.copy()
    out_mesh.metadata = dict(out_mesh.metadata)
    n_selfx = m.summary["n_self_intersecting"]
    if converged and n_selfx:
        # a solver plugin may check less than the metrics do: a panel whose edges cross in its
        # own plane is no converged result
        converged = False
        message = f"not converged: {n_selfx} faces self-intersect (the solver: {message})"
    elif n_selfx:
        message = f"{message}; {n_selfx} faces self-intersect"
    shrunk = _collapse(mesh, out_mesh)
    if converged and shrunk:
        # planar and close, but to a fraction of the pattern (a symmetry term pulling the tiles into
        # one point reached planarity 0): not the pattern that was asked for
        converged = False
        message = f"not converged: {shrunk} (the solver: {message})"
    n_flip = int(m.summary["n_flipped"])
    if (
        n_flip
    ):  # planar and simple, yet a panel faces the wrong way: the one-line message says so too
        message = f"{message}; {n_flip} face{'s' if n_flip > 1 else ''} flipped against the reference normal"
    health = _health_report(
        mesh,
        out_mesh,
        m,
        m0,
        problem,
        frame,
        outcome,
        tolerance,
        deviation,
        deviation_label if deviation is not None and ref is not None else None,
        band,
    )
    if converged and health["failed_hard"]:
        converged = (
            False  # a shrunk or collapsed result, or one outside the band, is no converged result
        )
        message = f"not converged: {health['failed_hard'][0]} (the solver: {message})"
    out_mesh.metadata["polypat:optimize"] = {
        "converged": converged,
        "iterations": int(outcome.iterations),
        "planarity_max": m.summary["planarity_max"],
        "weights": dict(used_w),
        "boundary": boundary,
        "tolerance": tolerance,
        "solver": sd.name,
    }
    configs = _symmetry_configs(specs)
    if (
        configs
    ):  # the output carries the configuration it was optimized with: re-runnable from itself
        from .. import symmetry

        out_mesh = symmetry.combine(configs).attach(out_mesh)
    warnings = (
        _warnings(
            m,
            outcome,
            tolerance,
            flips_vs_input,
            inherited_short="inherited" in health["bounds"]["min_edge"],
        )
        + health["warnings"]
    )
    rows = problem.rows_per_term()
    names = {t.name for t in problem.terms}
    regularizers = [t.name for t in problem.terms if getattr(t, "role", "") == "regularizer"]
    warnings += [
        f"the {n} term has nothing to act on in this pattern (no residual rows): it changes nothing"
        + (
            " (polypat symmetry suggest lists the feasible symmetries)"
            if n.startswith("symmetry")
            else ""
        )
        for n in regularizers
        if not rows.get(n)
    ]
    warnings += _layout_warnings(
        m0,
        m,
        mesh,
        out_mesh,
        names,
        any(rows.get(n) for n in regularizers),
        "boundary" in names,
        used_w.get("edge-proportion"),
    )
    if shape.warning:
        warnings.append(shape.warning)
    fade = float(outcome.info.get("regularizer_fade", 1.0))
    if fade < 1.0:
        warnings.append(
            f"the regularizers ({', '.join(n for n in regularizers if rows.get(n))}) held the faces "
            f"from planarity: they were weakened to {fade:.3g}x their weights (their constraints "
            "cannot all hold with planar faces on this pattern, e.g. on a base whose edges do not "
            "follow the surface's principal or conjugate directions; "
            + spelled(
                "{} keeps them)", Option("solver_options={'fade_regularizers': False}", "--no-fade")
            )
        )
    if ref is not None and size_warning:
        warnings.append(size_warning)
    if "planarity" not in names and np.any(mesh.face_counts > 3):
        warnings.append(
            "the planarity term is not among the terms, so nothing made the faces planar ("
            "terms= replaces the default list; term_options= sets options of its terms)"
        )
    return OptimizeResult(
        mesh=out_mesh,
        converged=converged,
        message=message,
        iterations=int(outcome.iterations),
        time=time.perf_counter() - t0,
        history=outcome.history,
        metrics=m,
        initial_metrics=m0,
        warnings=warnings,
        weights=used_w,
        problem=problem.describe(),
        solver={"name": sd.name, **outcome.info, "timing": outcome.timing},
        health={k: v for k, v in health.items() if k not in ("warnings", "failed_hard")},
    )


def _health_report(
    mesh, out_mesh, m, m0, problem, frame, outcome, tolerance, deviation, label, band
) -> dict:
    """The bounds the returned iterate is held to, whether it meets them, and where it does not.

    ``bounds``: planarity (max <= tolerance), min edge (>= min(0.3, 0.75 x the input's shortest)
    mean edges), band (every vertex, with ``band='centres'`` every face centre, within the band),
    stretch (at most 5 % of the faces stretched beyond 3:1 against the input, as the warning),
    area (the pattern keeps 80 % of its area). ``failed_hard``: the failures that make a result
    not converged (collapsed edge, shrunk, outside the band). ``infeasible``: where the faces did
    not get planar (regions of faces with their centroids, user frame), and whether the band binds
    there. ``warnings``: one line per failed bound that the other warnings do not already give."""
    s, s0 = m.summary, m0.summary
    mpu = mesh.metadata.get("meters_per_unit")
    mel_n = m.mean_edge_length / frame.scale  # the result's mean edge in input mean edges
    floor = min(MIN_EDGE, MIN_EDGE_KEEP * float(s0.get("min_edge_ratio", 1.0)))
    bounds: dict[str, dict] = {}
    failed_hard, warnings = [], []
    plan = m.planarity
    bad_faces = np.flatnonzero(plan > tolerance)
    bounds["planarity"] = {
        "ok": not len(bad_faces),
        "value": float(s["planarity_max"]),
        "limit": tolerance,
        "n_faces": int(len(bad_faces)),
    }
    er = out_mesh.edge_lengths / max(m.mean_edge_length, 1e-300)
    short = np.flatnonzero(er < floor)
    bounds["min_edge"] = {
        "ok": not len(short),
        "value": float(s["min_edge_ratio"]),
        "limit": floor,
        "edges": [int(e) for e in short[np.argsort(er[short])][:20]],
    }
    if len(short):
        e = out_mesh.edges[short[np.argmin(er[short])]]
        at = out_mesh.vertices[e].mean(axis=0)
        bounds["min_edge"]["where"] = [float(v) for v in at]
        failed_hard.append(
            f"{len(short)} edge{'s' if len(short) > 1 else ''} shorter than {floor:.2g} mean edges "
            f"(shortest {s['min_edge_ratio']:.3f}, at ({', '.join(f'{v:.4g}' for v in at)}))"
        )
    # above the floor but below MIN_EDGE, and about as long as in the input: short because the
    # pattern's mean edge grew while Eq. 11 held them (it keeps an edge that starts below its bound
    # at 0.95 x its input length); say where and why
    L0 = mesh.edge_lengths
    kept_short = np.flatnonzero(
        (er < MIN_EDGE) & (er >= floor) & (out_mesh.edge_lengths >= 0.9 * L0)
    )
    if len(kept_short):
        k = kept_short[np.argmin(er[kept_short])]
        at = out_mesh.vertices[out_mesh.edges[k]].mean(axis=0)
        on_boundary = int(np.count_nonzero(out_mesh.boundary_edge_mask[kept_short]))
        growth = float(m.mean_edge_length / max(float(L0.mean()), 1e-300))
        input_shortest = float(s0.get("min_edge_ratio", 1.0))
        bounds["min_edge"]["inherited"] = {
            "n_edges": int(len(kept_short)),
            "edges": [int(e) for e in kept_short[np.argsort(er[kept_short])][:20]],
            "on_boundary": on_boundary,
            "shortest": float(er[k]),
            "where": [float(v) for v in at],
            "input_shortest": input_shortest,
            "mean_edge_growth": growth,
        }
        n = len(kept_short)
        where = (
            f"{'all' if on_boundary == n else on_boundary} on the boundary"
            if on_boundary
            else "none on the boundary"
        )
        warnings.append(
            f"short edges kept at their input length: {n} edge{'s' if n > 1 else ''} below "
            f"{MIN_EDGE:g} mean edges (shortest {er[k]:.3f}, at "
            f"({', '.join(f'{v:.4g}' for v in at)}); {where}) while the pattern's mean edge grew "
            f"x{growth:.2f} (the input's shortest: {input_shortest:.3f}); "
            + message(
                "a base without short edges is the remedy (on an open mesh, e.g. a field along "
                "the boundary: {}); a heavier min-edge term ({}) lengthens them a little at most",
                Option(
                    "make_base(..., boundary_aligned=True)", "polypat base --boundary-align yes"
                ),
                Option("weights={'min-edge': 1}", "--weight min-edge=1"),
            )
        )
    a0 = float(mesh.face_areas.sum())
    area = float(out_mesh.face_areas.sum()) / a0 if a0 > 0 else 1.0
    spread = _spread_ratio(mesh.vertices, out_mesh.vertices)
    # shrunk: the tiles' area and the pattern's extent both lost (planar hexagons on negative
    # curvature turn non-convex and lose face area where the pattern keeps its extent)
    shrunk = area < AREA_SHRINK and spread < AREA_SHRINK
    bounds["area"] = {"ok": not shrunk, "value": area, "limit": AREA_SHRINK, "spread": spread}
    if shrunk:
        failed_hard.append(
            f"the pattern shrank to {area:.0%} of its area ({spread:.0%} of its extent)"
        )
    n = mesh.n_faces
    nst = int(s.get("n_stretched", 0))
    st_ok = nst < 3 or nst <= SHAPE_WARN * n
    bounds["stretch"] = {
        "ok": st_ok,
        "value": nst / max(n, 1),
        "limit": SHAPE_WARN,
        "n_faces": nst,
        "stretch_max": s.get("stretch_max"),
    }
    out = {
        "bounds": bounds,
        "max_deviation": label,
        "band": band if label else None,
        "returned_iteration": outcome.info.get("returned_iteration"),
        "returned_because": outcome.info.get("returned_because"),
    }
    if label is not None and m.closeness is not None:
        dev = m.closeness * mel_n  # vertex distances in input mean edges
        limit = max(deviation, BAND_FLOOR) * (1 + 1e-6)  # a band of 0 holds to 1e-6 mean edges
        outside = np.flatnonzero(dev > limit)
        worst = float(dev.max(initial=0.0))
        if band == "centres" and "closeness_face_max" in s:
            worst_c = float(s["closeness_face_max"]) * mel_n
        else:
            worst_c = 0.0
        b = {
            "ok": not len(outside) and worst_c <= limit,
            "value": worst,
            "limit": deviation,
            "label": label,
            "value_length": format_length(worst * frame.scale, mpu),
            "n_vertices_outside": int(len(outside)),
        }
        if band == "centres":
            b["centres_value"] = worst_c
        if len(outside):
            at = out_mesh.vertices[outside[np.argmax(dev[outside])]]
            b["where"] = [float(v) for v in at]
            b["vertices"] = [int(v) for v in outside[np.argsort(-dev[outside])][:20]]
        bounds["band"] = b
        if not b["ok"]:
            where = (
                f", farthest at ({', '.join(f'{v:.4g}' for v in b['where'])})"
                if "where" in b
                else ""
            )
            failed_hard.append(
                f"outside the deviation band of {label}: {len(outside)} vertices up to "
                f"{worst:.3g} mean edges{where}"
                + (f", face centres up to {worst_c:.3g}" if worst_c > limit else "")
            )
        if len(bad_faces):
            F = out_mesh.face_indices
            binds = dev >= 0.8 * deviation
            at_band = np.zeros(mesh.n_faces, dtype=bool)
            np.logical_or.at(at_band, out_mesh.corner_face, binds[F])
            regs, line = describe_regions(out_mesh, bad_faces)
            inside = bool(at_band[bad_faces].any())
            out["infeasible"] = {
                "n_faces": int(len(bad_faces)),
                "regions": regs,
                "band_binds": inside,
                "faces_at_band": int(np.count_nonzero(at_band[bad_faces])),
            }
            if inside:
                warnings.append(
                    f"planarity cannot be reached inside the deviation band of {label}: max planarity "
                    f"{s['planarity_max']:.2e} on {len(bad_faces)} faces in {len(regs)} region"
                    f"{'s' if len(regs) > 1 else ''} where the band binds: {line}; a wider band "
                    "(--max-deviation, max_deviation=) lets them get planar"
                )
            else:
                warnings.append(
                    f"planarity not reached on {len(bad_faces)} faces in {len(regs)} region"
                    f"{'s' if len(regs) > 1 else ''} (the band does not bind there): {line}"
                )
    out["failed"] = [k for k, v in bounds.items() if not v["ok"]]
    out["failed_hard"] = failed_hard
    why = out["returned_because"]
    if why and outcome.info.get("returned_iteration") != outcome.iterations:
        out["returned"] = f"iteration {out['returned_iteration']} of {outcome.iterations}: {why}"
    out["warnings"] = warnings
    return out


def _symmetry_configs(specs) -> list:
    """The symmetry configurations among the terms' options (``{"config": SymmetryConfig}``), once each."""
    from ..symmetry import SymmetryConfig

    seen: dict[int, SymmetryConfig] = {}
    for _name, opts in specs:
        cfg = (opts or {}).get("config")
        if isinstance(cfg, SymmetryConfig):
            seen.setdefault(id(cfg), cfg)
    return list(seen.values())


#: what the framework calls on an energy term (:class:`EnergyTerm` provides every one)
_TERM_METHODS = ("groups", "update", "residuals", "defects", "info")


def _make_term(reg, d, problem: Problem, opts: dict) -> EnergyTerm:
    """The energy term of descriptor ``d`` built with ``opts``, under its registry name.

    Raises
    ------
    OptimizationError
        Options the term does not take.
    PluginError
        A third-party factory raised, or it returned an object without the methods of
        :class:`EnergyTerm`.
    """
    was_frozen = problem._frozen
    try:
        with blaming("energy", d.name, "energy term"):
            term = d.factory(problem, **opts)
    except TypeError as exc:
        raise OptimizationError(f"energy term {d.name!r}: {exc}") from exc
    if (
        problem._frozen and not was_frozen
    ):  # the next term's add_variables / add_term would fail, naming no one
        raise PluginError(
            f"energy term {d.name!r}{reg.describe_owner('energy', d.name)}: its factory froze the "
            "variable layout (Problem.initial_x() / freeze() are the solver's, after every term is "
            "added); a term reads start values from problem.mesh or its block's .init"
        )
    missing = [m for m in _TERM_METHODS if not callable(getattr(term, m, None))]
    if missing:
        raise PluginError(
            f"energy term {d.name!r}{reg.describe_owner('energy', d.name)}: the factory returned "
            f"{type(term).__name__}, which has no {', '.join(f'{m}()' for m in missing)} "
            "(subclass polypat.optimization.EnergyTerm)"
        )
    term.name = d.name  # energies, weights and reports are keyed by the registry name
    return term


def _metrics(metrics_mod, normalized_mesh, ref, frame, **options):
    m = metrics_mod.compute(normalized_mesh, ref, **options)
    m.mean_edge_length *= frame.scale
    m.summary["mean_edge_length"] = m.mean_edge_length
    metrics_mod._add_model_units(m.summary, normalized_mesh)  # the user frame's mean edge
    return m


#: the result's total face area below / above these fractions of the input's: "shrank" / "grew"
#: (not converged when its extent, :func:`_spread_ratio`, is below ``AREA_SHRINK`` too)
AREA_SHRINK, AREA_GROWTH = 0.8, 1.25
#: a result whose total face area is below this fraction of the input's has collapsed: never "converged"
#: (between it and ``AREA_SHRINK`` the result is warned about as shrunk)
AREA_COLLAPSE = 0.1


def _collapse(mesh, out_mesh) -> str | None:
    """Why the result counts as collapsed (its total face area below ``AREA_COLLAPSE`` of the
    input's, or not finite), else None."""
    a0 = float(mesh.face_areas.sum())
    a1 = float(out_mesh.face_areas.sum())
    if not a0 > 0:
        return None
    ratio = a1 / a0
    if not np.isfinite(ratio) or ratio < AREA_COLLAPSE:
        return (
            f"the pattern collapsed to {ratio:.1%} of its area (below {AREA_COLLAPSE:.0%}, a "
            "planar result of no use)"
        )
    return None


def _spread_ratio(V0, V1) -> float:
    """The extent of vertex set ``V1`` against ``V0``'s, as an area ratio: the area of their
    covariance ellipses in the plane of ``V0``'s two principal axes (1 for a rigid motion in that
    plane, 0 for a pattern collapsed to a point or a line)."""
    V0, V1 = np.asarray(V0, dtype=float), np.asarray(V1, dtype=float)
    if len(V0) < 3 or len(V1) < 3:
        return 1.0
    A0, A1 = V0 - V0.mean(axis=0), V1 - V1.mean(axis=0)
    axes = np.linalg.svd(A0, full_matrices=False)[2][:2].T  # (3, 2): the input's principal plane
    d0 = float(np.linalg.det(np.cov((A0 @ axes).T)))
    d1 = float(np.linalg.det(np.cov((A1 @ axes).T)))
    return float(np.sqrt(max(d1, 0.0) / d0)) if d0 > 0 else 1.0


#: mean central-symmetry defect (mean edges) this many times the input's, and at least
#: ``REGULARITY_FLOOR``: "the tiles lost their regularity"
REGULARITY_LOSS, REGULARITY_FLOOR = 3.0, 0.05


def _layout_warnings(
    m0,
    m,
    mesh,
    out_mesh,
    term_names,
    regularized: bool,
    held: bool,
    proportion_weight: float | None = None,
) -> list[str]:
    """What planarity and closeness do not show: the pattern shrank (an open pattern slides into
    the flattest region of its surface and squashes there) or its tiles lost their shape."""
    out = []
    a0 = float(mesh.face_areas.sum())
    ratio = float(out_mesh.face_areas.sum()) / a0 if a0 > 0 else 1.0
    symmetric = any(n.startswith("symmetry") for n in term_names)
    spread = _spread_ratio(mesh.vertices, out_mesh.vertices)
    if ratio < AREA_SHRINK and spread >= AREA_SHRINK:
        out.append(
            f"the tiles lost area: {ratio:.0%} of the input's, the pattern's extent {spread:.0%} "
            "(planar tiles turned non-convex, as hexagons must on negative curvature; metrics "
            "--per-element shows which)"
        )
    elif ratio < AREA_SHRINK:
        hint = (
            "the boundary was held: is the reference smaller than the pattern?"
            if held
            else message(
                "{} holds an open pattern's boundary",
                Option("boundary='guided'", "--boundary guided"),
            )
        )
        if symmetric and "tangential-anchor" not in term_names:
            hint += message(
                "; {} holds its face centers",
                Option("symmetry.configure(..., anchor=symmetry.OPEN_ANCHOR)", "--anchor"),
            )
        if not mesh.boundary_edge_mask.any():
            hint = "a closed pattern: check its closeness"  # no boundary to hold
        out.append(
            f"the pattern shrank to {ratio:.0%} of its area (mean edge {m.mean_edge_length / max(m0.mean_edge_length, 1e-300):.2f}x"
            f" the input's): " + hint
        )
    elif ratio > AREA_GROWTH:
        out.append(f"the pattern grew to {ratio:.0%} of its area")
    prop = _proportion_warning(mesh, out_mesh, proportion_weight)
    if prop:
        out.append(prop)
    s0, s1 = m0.summary.get("symmetry_mean"), m.summary.get("symmetry_mean")
    # only without a regularizer: with one the user chose the tiles' regularity (an edge-midpoint or
    # axial symmetry lets planar quads and octagons leave central symmetry: measured on the samples)
    if (
        not regularized
        and s0 is not None
        and s1 is not None
        and s1 > max(REGULARITY_LOSS * s0, REGULARITY_FLOOR)
    ):
        out.append(
            f"the tiles lost their regularity: mean central-symmetry defect {s0:.3f} -> {s1:.3f} "
            "mean edges; a symmetry regularizer keeps tiles regular (polypat symmetry suggest)"
        )
    return out


def _area_ratios(mesh, out_mesh) -> tuple[np.ndarray, np.ndarray]:
    """Faces with an input area (mask) and their area / input area."""
    a0 = mesh.face_areas
    ok = a0 > 1e-12 * max(float(a0.max(initial=0.0)), 1e-300)
    return ok, out_mesh.face_areas[ok] / a0[ok]


def _area_change(mesh, out_mesh) -> dict:
    """How evenly the faces kept their size: 10th / 90th percentile of face area / input area and
    the coefficient of variation of that ratio. Planarity and the symmetry defect do not show a
    tiling whose tiles took on a chaos of sizes (measured on the Fig. 29 roof hexagons: CV 0.46
    without the symmetry's ring pairs, 0.22 with them, 0.64 with no regularizer)."""
    ok, r = _area_ratios(mesh, out_mesh)
    if not ok.any():
        return {}
    mean = float(r.mean())
    return {
        "area_change_p10": float(np.percentile(r, 10)),
        "area_change_p90": float(np.percentile(r, 90)),
        "area_change_cv": float(r.std() / mean) if mean > 0 else 0.0,
    }


#: a face stretched more than this against its input shape (ratio of the singular values of the best
#: affine map from the input face onto it) counts as stretched (:func:`polypat.metrics.shape_change`);
#: the summary also counts the faces changed by more than ``DISTORTED`` of their size beyond any affine
#: map (not a warning: under the paper's affine *symmetries* a tile may leave the affine images of its
#: input, and the samples' good (4,8,8) and face-symmetric runs have 18-40 % of such faces)
STRETCHED, DISTORTED = 3.0, 0.25
#: the share of the faces stretched above which the result warns
SHAPE_WARN = 0.05
#: where the reference's smaller principal curvature (at the faces' scale) is below this fraction of
#: the larger one it counts as nearly developable (a cylinder, a cone)
DEVELOPABLE = 0.2
#: ... unless it is this flat: the larger curvature times the mean edge (0.02 took a cone's fine
#: (4,6,12), 36 % of the faces stretched up to 13:1, for flat: 0.078 / m x 0.19 m)
FLAT = 0.002
#: the remedy the shape warnings give
ALIGNED_BASE = message(
    "a base along the principal curvature directions keeps them better, unless the base "
    "already follows them ({}: on a mesh file a quad base, as far as its remeshing fields follow "
    "them; on a parametric surface any kind, and for (4,8,8) {})",
    Option("polypat.make_base(reference, align='curvature')", "polypat base REF --align curvature"),
    Option("align='diagonal'", "--align diagonal"),
)


@dataclass
class _ShapeChange:
    summary: dict
    warning: str | None


def _shape_change(mesh: PolyMesh, V: np.ndarray, ref) -> _ShapeChange:
    """Tiles stretched against their input shape, which planarity, closeness and the area ratios
    do not show, and where. Measured on new references, converged and planar runs with the
    defaults: a cylinder vault's (4,6,12) 68 % of the faces stretched > 3:1, up to 22:1 (hexagons at
    0.17x their area, dodecagons turned rectangles), a cone's hexagons 25 %, all on the developable
    surface; a dome's patterns at most 1 %; the coarse (4,6,12) sample on the 'six' surface 24 %
    (dodecagons turned rectangles where the ring is nearly flat across). ``mesh`` and ``V`` in
    the normalized frame (mean edge 1)."""
    from ..metrics import curvature_ratio, shape_change

    if not mesh.n_faces:
        return _ShapeChange({}, None)
    st, res = shape_change(mesh, V)
    fin = st[np.isfinite(st)]
    stretched = st > STRETCHED
    summary = {
        "stretch_p90": float(np.percentile(fin, 90)) if len(fin) else None,
        "stretch_max": float(st.max()) if len(fin) == len(st) else None,
        "shape_residual_p90": float(np.percentile(res, 90)),
        "shape_residual_max": float(res.max()),
        "n_stretched": int(np.count_nonzero(stretched)),
        "n_distorted": int(np.count_nonzero(res > DISTORTED)),
    }
    n = mesh.n_faces
    if summary["n_stretched"] < 3 or summary["n_stretched"] <= SHAPE_WARN * n:
        return _ShapeChange(summary, None)
    top = "collapsed" if summary["stretch_max"] is None else f"{summary['stretch_max']:.3g}:1"
    msg = (
        f"the tiles changed shape: {summary['n_stretched'] / n:.0%} of the faces are stretched more than "
        f"{STRETCHED:g}:1 against their input shape (up to {top})"
    )
    if ref is not None:
        ratio, k = curvature_ratio(mesh, ref.closest(V, exact=True).normals, V)
        share = float(np.mean(((ratio < DEVELOPABLE) & (k > FLAT))[stretched]))
        if share >= 0.5:
            return _ShapeChange(
                summary,
                msg
                + (
                    f", {share:.0%} of them where the reference is nearly developable (one principal curvature below "
                    f"{DEVELOPABLE:g}x the other, as on a cylinder or cone): a plane meets such a surface in a long, "
                    "thin ellipse near it, so planar tiles there must stretch along the rulings; only quads with "
                    "edges along and across the rulings stay regular there ("
                    + message(
                        "{} lays a base so)",
                        Option(
                            "polypat.make_base(reference, 'quad', align='curvature')",
                            "polypat base REF --kind quad --align curvature",
                        ),
                    )
                ),
            )
    return _ShapeChange(
        summary,
        msg
        + (
            "; where a base's edges cross the surface's conjugate directions planar tiles cannot keep their shape: "
            + ALIGNED_BASE
        ),
    )


#: a tile kind whose median area changed this many times more than another kind's: the warning
PROPORTION_CHANGE = 3.0
_POLYGONS = {
    3: "triangles",
    4: "quads",
    5: "pentagons",
    6: "hexagons",
    7: "heptagons",
    8: "octagons",
    10: "decagons",
    12: "dodecagons",
}


def _proportion_warning(mesh, out_mesh, weight: float | None = None) -> str | None:
    """Tiles of one degree that grew at the expense of another's (planarity is cheap for small
    hexagons and thin squares and free for triangles, so a (3,4,6,4) pattern can trade the one for
    the other: measured, hexagons to 0.26x their area and triangles 3.7x without the edge-proportion
    term; 0.79x and 1.5x with it)."""
    ok, r = _area_ratios(mesh, out_mesh)
    deg = mesh.face_counts[ok]
    kinds = [k for k in np.unique(deg) if np.count_nonzero(deg == k) >= 3]
    if len(kinds) < 2:
        return None
    total = float(out_mesh.face_areas.sum()) / max(float(mesh.face_areas.sum()), 1e-300)
    med = {int(k): float(np.median(r[deg == k])) / total for k in kinds}
    lo, hi = min(med, key=med.get), max(med, key=med.get)
    if med[hi] <= PROPORTION_CHANGE * max(med[lo], 1e-300):
        return None
    name = lambda k: _POLYGONS.get(k, f"{k}-gons")  # noqa: E731
    if 3 in med:  # the edge-proportion term has rows (triangle sides) only here
        # ten times the weight it ran with (it suggested 0.1 to a run already at 0.1)
        higher = 10 * (weight if weight else 0.01)
        opt = Option(
            f"weights={{'edge-proportion': {higher:g}}}", f"--weight edge-proportion={higher:g}"
        )
        remedy = (
            message(f"a higher edge-proportion weight keeps them (it was {weight:g}; {{}})", opt)
            if weight
            else message("the edge-proportion term keeps them ({})", opt)
        )
    else:  # e.g. (4,8,8) squares on the saddle side of a base along the curvature lines (sample notes)
        remedy = (
            "where a base's edges cross the surface's conjugate directions, planar tiles cannot keep "
            "their shape: " + ALIGNED_BASE
        )
    return (
        f"the tiles' proportions changed: {name(lo)} to {med[lo]:.2f}x and {name(hi)} to {med[hi]:.2f}x "
        f"their input area (median, relative to the whole pattern's); " + remedy
    )


#: a result's shortest edge (/ mean edge) and farthest vertex (mean edges) beyond which it is warned
#: about: the quality bar of the optimizer's acceptance (min edge >= 0.3, closeness max <= 0.05); below
#: 0.1 / above 0.25 the warnings say "collapsed" / "far"
SHORT_EDGE, OFF_SURFACE = 0.3, 0.05
#: a panel center this many mean edges from the reference (and 4x its farthest vertex) is warned about
FAR_CENTER = 0.25


def _warnings(
    m, outcome, tolerance: float, flips_vs_input: int, inherited_short: bool = False
) -> list[str]:
    """The result's warnings (``inherited_short``: the health report explains the short edges)."""
    s = m.summary
    out = []
    if not outcome.converged:
        out.append(f"not converged: {outcome.message}")
    if s["planarity_max"] > tolerance:
        out.append(f"planarity max {s['planarity_max']:.2e} above tolerance {tolerance:.0e}")
    if s["min_edge_ratio"] < 0.1:
        out.append(f"collapsed edges: min edge / mean edge = {s['min_edge_ratio']:.3f}")
    elif s["min_edge_ratio"] < SHORT_EDGE and not inherited_short:
        out.append(
            f"short edges: min edge / mean edge = {s['min_edge_ratio']:.3f} (below {SHORT_EDGE}; a larger "
            + message(
                "min-edge weight, e.g. {}, holds them)",
                Option("weights={'min-edge': 0.1}", "--weight min-edge=0.1"),
            )
        )
    if s["n_flipped"]:
        out.append(f"{s['n_flipped']} faces flipped against the reference normal")
    if flips_vs_input:
        out.append(f"{flips_vs_input} faces flipped against the input pattern")
    if s["n_self_intersecting"]:
        out.append(f"{s['n_self_intersecting']} self-intersecting (folded) faces")
    elif s.get(
        "n_not_star_shaped"
    ):  # simple, but not star-shaped about the barycenter: reflex corners
        n = s["n_not_star_shaped"]
        out.append(
            f"{n} {'faces are' if n > 1 else 'face is'} not star-shaped about {'their' if n > 1 else 'its'} "
            "barycenter (simple but strongly non-convex panels, e.g. with reflex corners: check them before "
            + message(
                "fabrication; {} lists them)",
                Option(
                    "polypat.metrics.compute(mesh).not_star_shaped",
                    "polypat metrics --json --per-element",
                ),
            )
        )
    if s.get("closeness_max", 0.0) > 0.25:
        out.append(
            f"vertices far from the reference: closeness max {s['closeness_max']:.3f} mean edges"
        )
    elif s.get("closeness_max", 0.0) > OFF_SURFACE:
        out.append(
            f"vertices off the reference: closeness max {s['closeness_max']:.3f} mean edges (more than "
            f"{OFF_SURFACE})"
        )
    face_off = s.get("closeness_face_max", 0.0)
    # corners on it, middles far off: a crease (a flat panel on a smooth surface of radius R is off by its
    # sagitta, about d^2 / 8R for a panel d across: 0.25 mean edges takes a radius of about two edges)
    if face_off > max(FAR_CENTER, 4 * s.get("closeness_max", 0.0)):
        out.append(
            f"panel centers off the reference: max {face_off:.3f} mean edges from it (vertices: "
            f"{s.get('closeness_max', 0.0):.3f}); panels spanning a crease or a sharp fold of the surface"
        )
    return out

"""Pattern generation: ask for a target pattern, get a pattern mesh.

Users name the **pattern** they want (``"3.4.6.4"``, ``"4.8.8*"``,
``"rhombitrihexagonal"``, ``"cairo"``, a Conway letter such as ``"e"`` ...);
:func:`generate` finds the base mesh's kind (:func:`polypat.lattice.kind_of`)
and picks the pattern operator registered for that (kind, pattern) pair
(:attr:`polypat.descriptors.PatternDescriptor.produces`). The operators are
plugins (the built-in ones live in ``polypat_plugins.patterns``); this module
imports none of them, it only asks the registry.

Examples
--------
>>> from polypat import lattice
>>> from polypat.patterns import generate
>>> p = generate(lattice.planar("hex", 4, 4), "3.4.6.4")          # doctest: +SKIP
>>> p.metadata["operator"], p.metadata["base_kind"]                # doctest: +SKIP
('expand', 'hex')

Pattern names
-------------
Vertex configurations (the cyclic sequence of face degrees around a vertex)
are matched up to rotation and reflection, commas/dots/spaces/parentheses
are interchangeable and powers are expanded: ``"(3,4,6,4)"``, ``"4.6.4.3"``,
``"3^4.6"``, ``"3^2 4 3 4"`` all work. A trailing ``*`` or a leading ``V``
(Laves notation) asks for the dual pattern.
"""

from __future__ import annotations

import logging
import re
from typing import Any, Iterable

import numpy as np

from .coverage import UNCOVERED_WARN, uncovered_fraction
from .errors import MeshError, PatternError, PluginError
from .io import as_reference
from .io.frame import frame_metadata
from .lattice import kind_of
from .mesh import PolyMesh
from .provenance import KIND_CODE, source
from .reference import ReferenceSurface
from .registry import blame_plugin, get_registry

__all__ = [
    "PATTERNS",
    "canonical_pattern",
    "resolve",
    "patterns_for",
    "generate",
    "project_new_vertices",
    "list_patterns",
    "vertex_fans",
    "vertex_configurations",
    "configuration_counts",
]

#: canonical pattern name -> (readable name, description)
PATTERNS: dict[str, tuple[str, str]] = {
    "6.6.6": ("hexagonal", "regular hexagons"),
    "4.4.4.4": ("square", "regular squares"),
    "3.3.3.3.3.3": ("triangular", "regular triangles"),
    "3.6.3.6": ("trihexagonal", "hexagons and triangles, alternating (kagome)"),
    "3.12.12": ("truncated hexagonal", "dodecagons and triangles"),
    "3.4.6.4": ("rhombitrihexagonal", "hexagons, squares and triangles"),
    "4.6.12": ("truncated trihexagonal", "dodecagons, hexagons and squares"),
    "3.3.3.3.6": ("snub hexagonal", "hexagons, each in a ring of triangles (chiral)"),
    "4.8.8": ("truncated square", "octagons and squares"),
    "3.3.4.3.4": ("snub square", "squares and triangles (chiral)"),
    "3.6.3.6*": ("rhombille", "60-degree rhombi"),
    "3.12.12*": ("triakis triangular", "isosceles triangles, three per triangle"),
    "3.4.6.4*": ("deltoidal trihexagonal", "kites"),
    "4.6.12*": ("kisrhombille", "30-60-90 triangles"),
    "3.3.3.3.6*": ("floret pentagonal", "pentagons in six-petal florets (chiral)"),
    "4.8.8*": ("tetrakis square", "right isosceles triangles, four per square"),
    "3.3.4.3.4*": ("cairo pentagonal", "Cairo pentagons (chiral)"),
}

_EXTRA_ALIASES = {
    "honeycomb": "6.6.6",
    "hexagons": "6.6.6",
    "hex": "6.6.6",
    "squares": "4.4.4.4",
    "quad": "4.4.4.4",
    "quadrille": "4.4.4.4",
    "triangles": "3.3.3.3.3.3",
    "tri": "3.3.3.3.3.3",
    "deltille": "3.3.3.3.3.3",
    "kagome": "3.6.3.6",
    "hexadeltille": "3.6.3.6",
    "truncated-hexagonal": "3.12.12",
    "rhombihexadeltille": "3.4.6.4",
    "truncated-trihexagonal": "4.6.12",
    "great-rhombitrihexagonal": "4.6.12",
    "snub-trihexagonal": "3.3.3.3.6",
    "snub-hexagonal": "3.3.3.3.6",
    "truncated-square": "4.8.8",
    "truncated-quadrille": "4.8.8",
    "snub-square": "3.3.4.3.4",
    "snub-quadrille": "3.3.4.3.4",
    "rhombic": "3.6.3.6*",
    "kisdeltille": "3.12.12*",
    "triakis-triangular": "3.12.12*",
    "deltoidal-trihexagonal": "3.4.6.4*",
    "tetrille": "3.4.6.4*",
    "kisrhombille": "4.6.12*",
    "floret": "3.3.3.3.6*",
    "floret-pentagonal": "3.3.3.3.6*",
    "kisquadrille": "4.8.8*",
    "tetrakis-square": "4.8.8*",
    "cairo": "3.3.4.3.4*",
    "cairo-pentagonal": "3.3.4.3.4*",
}


def _slug(name: str) -> str:
    s = re.sub(r"[\s_]+", "-", name.strip().lower())
    s = re.sub(r"-(tiling|pattern)$", "", s)
    return s


_ALIASES: dict[str, str] = {_slug(readable): key for key, (readable, _) in PATTERNS.items()}
_ALIASES.update(_EXTRA_ALIASES)


def _config_key(degrees: Iterable[int]) -> tuple[int, ...]:
    """The lexicographically smallest rotation / reflection of a cyclic degree sequence."""
    seq = [int(d) for d in degrees]
    k = len(seq)
    cands = [tuple(s[i:] + s[:i]) for s in (seq, seq[::-1]) for i in range(k)]
    return min(cands)


_BY_KEY: dict[tuple[tuple[int, ...], bool], str] = {}
for _name in PATTERNS:
    _dual = _name.endswith("*")
    _BY_KEY[(_config_key(_name.rstrip("*").split(".")), _dual)] = _name


def canonical_pattern(name: str) -> str | None:
    """The canonical pattern name for ``name`` (a configuration or an alias), or None.

    Examples
    --------
    >>> canonical_pattern("(3,4,6,4)"), canonical_pattern("3^4.6"), canonical_pattern("V4.8.8")
    ('3.4.6.4', '3.3.3.3.6', '4.8.8*')
    >>> canonical_pattern("Cairo tiling")
    '3.3.4.3.4*'
    """
    if not isinstance(name, str) or not name.strip():
        return None
    slug = _slug(name)
    if slug in _ALIASES:
        return _ALIASES[slug]
    s = name.strip().replace(" ", ".")
    dual = False
    if s.endswith("*"):
        dual, s = True, s[:-1]
    elif s[:1] in "vV" and s[1:2] in "(0123456789[":
        dual, s = True, s[1:]
    s = re.sub(r"[()\[\]]", "", s)
    s = re.sub(r"[,;x.]+", ".", s).strip(".")
    # (a vertex of a tiling has at most 6 faces, of at most a few hundred sides: longer numbers
    # are no configuration, and "3^99999999" is not expanded)
    if not re.fullmatch(r"\d{1,4}(\^\d{1,2})?(\.\d{1,4}(\^\d{1,2})?){0,11}", s):
        return None
    degrees: list[int] = []
    for part in s.split("."):
        base, _, power = part.partition("^")
        degrees += [int(base)] * (int(power) if power else 1)
        if len(degrees) > 12:
            return None
    return _BY_KEY.get((_config_key(degrees), dual))


def _registry():
    return get_registry()


def _check_not_degenerate(base: PolyMesh) -> None:
    """A :class:`PatternError` for a base whose vertices all coincide (a zero-scale transform, a
    collapsed export): every tile would be a point."""
    V = base.vertices
    if not len(V):
        return
    finite = V[np.all(np.isfinite(V), axis=1)]
    size = float(np.ptp(finite, axis=0).max()) if len(finite) else 0.0
    if (
        size <= 1e-12 * max(float(np.abs(finite).max(initial=0.0)), 1e-300)
        or base.mean_edge_length <= 0
    ):
        raise PatternError(
            f"degenerate base mesh: its {len(V)} vertices all lie at one point (extent "
            f"{size:g}); a zero scale in its transform, or a collapsed export?"
        )


def _base_kind(base: PolyMesh) -> str | None:
    return kind_of(base)


def _label(pattern: str) -> str:
    readable = PATTERNS.get(pattern, (None,))[0]
    return f"{pattern} ({readable})" if readable else pattern


def _ranked(reg) -> list:
    """Pattern descriptors, polypat's own operators first (a plugin cannot take over a
    built-in pattern; it is still reachable by its operator name), then by name."""
    dist = {p.name: p.distribution for p in reg.plugins}

    def key(d):
        return (dist.get(reg.owner("pattern", d.name)) != "polypat", d.name)

    return sorted(reg.all("pattern"), key=key)


def _produced(d, kind: str) -> str | None:
    """The pattern operator ``d`` makes from a ``kind`` base, as :func:`resolve` accepts it:
    the canonical name of a known pattern (a plugin may spell it ``"(4,8,8)*"``), otherwise
    the plugin's own pattern name, lower case with hyphens."""
    p = d.produces.get(kind)
    return None if p is None else canonical_pattern(p) or _plugin_key(p)


def _plugin_key(name: str) -> str:
    return re.sub(r"[\s_]+", "-", name.strip().lower())


def _plugin_patterns(reg) -> list[str]:
    """Pattern names the installed operators make beyond :data:`PATTERNS`, sorted."""
    return sorted(
        {
            p
            for d in reg.all("pattern")
            for k in d.produces
            if (p := _produced(d, k)) not in PATTERNS
        }
    )


def patterns_for(kind: str, registry=None) -> dict[str, str]:
    """Pattern name -> operator name for every pattern a ``kind`` base can give."""
    reg = registry or _registry()
    out: dict[str, str] = {}
    for d in _ranked(reg):
        p = _produced(d, kind)
        if p is not None and p not in out:
            out[p] = d.name
    order = list(PATTERNS)
    return dict(
        sorted(
            out.items(), key=lambda t: (order.index(t[0]) if t[0] in order else len(order), t[0])
        )
    )


def resolve(pattern: str, kind: str | None, registry=None):
    """The operator descriptor and pattern name for ``pattern`` on a ``kind`` base.

    ``pattern`` may also name an operator directly (``"ambo"``, Conway letter ``"a"``).

    Returns
    -------
    (PatternDescriptor, str)
        The descriptor and the canonical pattern name (the operator's name if the
        operator was named directly and makes no named pattern from this kind).

    Raises
    ------
    PatternError
        Unknown name, unknown base kind, or a pattern this base cannot give
        (the message lists the patterns it can give).
    """
    reg = registry or _registry()
    if not isinstance(pattern, str):
        raise PatternError(
            f"pattern must be a name such as '3.4.6.4' (a str), got {type(pattern).__name__} "
            f"{pattern!r}"
        )
    if not pattern.strip():
        raise PatternError("no pattern given")
    direct = reg.find("pattern", pattern)
    if direct is not None:
        return direct, (_produced(direct, kind) if kind else None) or direct.name
    canon = canonical_pattern(pattern)
    if canon is None and _plugin_key(pattern) in _plugin_patterns(reg):
        canon = _plugin_key(pattern)
    if canon is None:
        known = ", ".join([*PATTERNS, *_plugin_patterns(reg)])
        ops = ", ".join(reg.names("pattern")) or "none installed"
        raise PatternError(
            f"unknown pattern {pattern!r}; known patterns: {known}; operators: {ops}"
        )
    if kind is None:
        raise PatternError(
            f"cannot tell whether the base mesh is a tri, quad or hex mesh (no face degree covers half "
            f"the faces), so pattern {canon} cannot be chosen; name an operator instead "
            f"(one of {', '.join(reg.names('pattern'))}) or pass base_kind="
        )
    matches = [d for d in _ranked(reg) if _produced(d, kind) == canon]
    if not matches:
        can = patterns_for(kind, reg)
        gives = ", ".join(f"{_label(p)} [{op}]" for p, op in can.items()) or "none"
        other = sorted(
            {k for d in reg.all("pattern") for k in d.produces if _produced(d, k) == canon}
        )
        hint = f"; {canon} needs a {' or '.join(other)} base" if other else ""
        raise PatternError(
            f"a {kind} base mesh cannot give pattern {_label(canon)}{hint}; "
            f"a {kind} base gives: {gives}"
        )
    return matches[0], canon


def _reference_surface(reference, mesh: PolyMesh | None = None):
    """A ReferenceSurface from a path, mesh or surface (a mesh in the units of ``mesh``)."""
    if isinstance(reference, ReferenceSurface):
        return reference
    return ReferenceSurface(as_reference(reference, mesh))


def generate(
    base: PolyMesh,
    pattern: str,
    *,
    reference=None,
    boundary: str = "complete",
    hand: str = "right",
    base_kind: str | None = None,
    attributes: Iterable[str] = (),
    **options: Any,
) -> PolyMesh:
    """Turn a base mesh into the pattern mesh ``pattern``.

    Parameters
    ----------
    base : PolyMesh
        A consistently oriented, manifold tri, quad or hex(-dominant) mesh, open or closed.
    pattern : str
        Target pattern (``"3.4.6.4"``, ``"4.8.8*"``, ``"trihexagonal"``, ``"cairo"``, ...) or an
        operator name / Conway letter (``"expand"``, ``"e"``). See :func:`list_patterns`.
    reference : PolyMesh, ReferenceSurface or path, optional
        Move every new vertex (every vertex not taken over from the base) to its closest
        point on this surface.
    boundary : {'complete', 'close'}
        On open bases: keep only complete tiles (every face tile; edge tiles of interior
        edges; vertex tiles of interior vertices), or also close the partial tiles along the
        boundary through the base boundary (tile types ``boundary-...``; the exact rules and
        the resulting counts are in each operator module's docstring).
    hand : {'right', 'left'}
        Chirality of snub / gyro patterns (ignored by the others). ``'right'`` turns the face
        tiles counter-clockwise seen from the front side of the base.
    base_kind : {'tri', 'quad', 'hex'}, optional
        Override the detected base kind.
    attributes : iterable of str
        Float vertex attributes of the base (at most 3 components) to carry over, each
        placed by the operator's rules in its own space. For a base laid out in a
        parameter domain (``vertex_data['polypat:uv']``) this gives the pattern's exact
        (u, v), ready to lift with the surface's X(u, v). The attribute must be continuous
        over the mesh (no periodic seam).
    **options
        Operator options (geometric ratios), e.g. ``ratio=0.3`` for truncate / expand,
        ``weights=(a_c, a_v, a_n)`` for bevel / snub, ``offset=(along, sideways)`` for gyro;
        a dict ``{face_degree: value}`` sets them per face degree.

    Returns
    -------
    PolyMesh
        Tagged with provenance (:mod:`polypat.provenance`) and ``metadata['pattern']``,
        ``['operator']``, ``['base_kind']``, ``['options']``; the base's
        ``metadata['meters_per_unit']`` is kept.

    Raises
    ------
    PatternError
        Unknown pattern, a pattern this base cannot give, bad options, an invalid base mesh,
        or a result that would fall apart (then ``boundary='close'`` helps).
    """
    if not isinstance(base, PolyMesh):
        raise PatternError(f"base must be a PolyMesh, got {type(base).__name__}")
    if boundary not in ("complete", "close"):
        raise PatternError(f"boundary must be 'complete' or 'close', got {boundary!r}")
    if hand not in ("right", "left"):
        raise PatternError(f"hand must be 'right' or 'left', got {hand!r}")
    if base_kind is not None and base_kind not in ("tri", "quad", "hex"):
        raise PatternError(f"base_kind must be 'tri', 'quad' or 'hex', got {base_kind!r}")
    detected = _base_kind(base)
    if base_kind is not None and detected is not None and base_kind != detected:
        raise PatternError(
            f"base_kind {base_kind!r} contradicts the base mesh, which is a {detected} mesh (most of "
            f"its faces); base_kind is for bases whose kind is not detected"
        )
    _check_not_degenerate(base)
    kind = base_kind or detected
    desc, name = resolve(pattern, kind)
    try:
        op = desc.factory()
        attributes = list(attributes)
        if attributes:
            options["attributes"] = attributes
        out = op.apply(base, boundary=boundary, hand=hand, base_kind=kind, **options)
    except MeshError as exc:
        raise PatternError(f"{desc.name}: {exc.reason}") from exc
    except Exception as exc:
        blame_plugin("pattern", desc.name, "pattern operator", exc)
        raise
    _check_output(desc.name, out)
    meta = out.metadata

    meta.update(frame_metadata(base))  # the pattern is written in the base's units and up axis
    meta["pattern"] = name
    meta.setdefault("operator", desc.name)
    meta.setdefault("base_kind", kind)
    meta.setdefault("options", {})
    meta["boundary"] = boundary
    if desc.chiral:
        meta["hand"] = hand
    if reference is not None:
        ref = _reference_surface(reference, out)  # one set of search structures for all three
        out = project_new_vertices(out, ref)
        _report_coverage(out, base, ref, boundary)
    out.metadata["provenance"] = _provenance_record(out, base, kind)
    return out


def _provenance_record(pattern: PolyMesh, base: PolyMesh, kind: str) -> dict:
    """How ``pattern`` was made (USD: ``polypat:pattern:provenance``): polypat's version, the operator,
    its options and boundary mode, the base (kind, size, name) and how many vertices and faces came
    from each kind of base element (:data:`polypat.provenance.SOURCE_KINDS`)."""
    from . import __version__
    from .provenance import SOURCE_KINDS, source

    meta = pattern.metadata
    origin = {}
    for what, data in (("vertices", pattern.vertex_data), ("faces", pattern.face_data)):
        tags = source(data)
        if tags is not None:
            counts = np.bincount(tags[0].astype(np.int64), minlength=len(SOURCE_KINDS))
            origin[what] = {k: int(n) for k, n in zip(SOURCE_KINDS, counts) if n}
    record = {
        "polypat_version": __version__,
        "pattern": meta.get("pattern"),
        "operator": meta.get("operator"),
        "options": meta.get("options", {}),
        "boundary": meta.get("boundary"),
        "base": {
            "kind": kind,
            "vertices": base.n_vertices,
            "faces": base.n_faces,
            "name": base.name or "",
        },
        "origin": origin,
        "projected": meta.get("projected"),
    }
    if "hand" in meta:
        record["hand"] = meta["hand"]
    return record


def _report_coverage(pattern: PolyMesh, base: PolyMesh, reference, boundary: str) -> None:
    """``pattern.metadata['uncovered_fraction']``: the share of the reference's area farther than half
    a base edge from the pattern (see :func:`polypat.coverage.uncovered_fraction`), logged above
    :data:`~polypat.coverage.UNCOVERED_WARN`; patterns with complete tiles only leave the partial
    boundary band out."""
    ref = _reference_surface(reference, pattern)
    if not pattern.n_faces or not pattern.mean_edge_length > 0:
        return
    tol = 0.5 * base.mean_edge_length / pattern.mean_edge_length
    u = uncovered_fraction(pattern, PolyMesh(ref.V, ref.F), tolerance=tol)
    pattern.metadata["uncovered_fraction"] = u
    if u > UNCOVERED_WARN:
        from ._spelling import Option, message

        hint = (
            message(
                "; {} keeps the partial boundary tiles",
                Option("boundary='close'", "--boundary close"),
            )
            if boundary == "complete"
            else ""
        )
        logging.getLogger("polypat.patterns").warning(
            "the pattern leaves %.0f %% of the reference's area uncovered (farther than half a base edge "
            "from it)%s; polypat base reports its own share",
            100 * u,
            hint,
        )


def _check_output(operator: str, out) -> None:
    """Refuse what a pattern operator returned unless it is a valid :class:`PolyMesh` (before anything
    is written): a one-line :class:`~polypat.errors.PluginError` naming the operator and its plugin."""
    if isinstance(out, PolyMesh):
        report = out.validate()
        if report.ok:
            return
        problem = f"an invalid mesh: {report.summary()}"
    else:
        problem = f"{type(out).__name__}, not a PolyMesh"
    raise PluginError(
        f"pattern operator {operator!r}{_registry().describe_owner('pattern', operator)} "
        f"returned {problem}"
    )


def project_new_vertices(mesh: PolyMesh, reference) -> PolyMesh:
    """Move the vertices not taken over from the base onto ``reference`` (closest points).

    Vertices tagged with source kind ``vertex`` (see :mod:`polypat.provenance`) stay;
    untagged meshes have every vertex projected.
    """
    ref = _reference_surface(reference, mesh)
    ref.check_near(mesh.vertices, mesh.mean_edge_length)
    ref.check_size(mesh.vertices)
    tags = source(mesh.vertex_data)
    new = np.ones(mesh.n_vertices, dtype=bool) if tags is None else tags[0] != KIND_CODE["vertex"]
    V = mesh.vertices.copy()
    if new.any():
        V[new] = ref.closest(V[new]).points
    out = mesh.with_vertices(V)
    out.metadata["projected"] = int(new.sum())
    _warn_flipped(out, ref)
    return out


def _warn_flipped(mesh: PolyMesh, ref) -> None:
    """Log the faces of a generated pattern that face against the reference surface (e.g. at a
    sharp boundary corner of a field-aligned base; the optimizer keeps such a panel): one line, so
    that they are seen before any optimization."""
    if not mesh.n_faces:
        return
    n = mesh.face_normals
    ok = np.linalg.norm(n, axis=1) > 0
    hit = ref.closest(mesh.face_centroids[ok], exact=True)
    bad = np.flatnonzero(ok)[np.einsum("ij,ij->i", n[ok], hit.normals) < 0]
    if bad.size:
        rim = np.logical_or.reduceat(
            mesh.boundary_vertex_mask[mesh.face_indices], mesh.face_offsets[:-1]
        )
        on_rim = int(np.count_nonzero(rim[bad]))
        from ._spelling import Option, message

        logging.getLogger("polypat.patterns").warning(
            "%d face(s) of the pattern face against the reference surface (%d at the boundary; faces %s): "
            "the optimizer keeps such a panel; %s avoids it",
            bad.size,
            on_rim,
            ", ".join(map(str, bad[:8].tolist())) + (", ..." if bad.size > 8 else ""),
            message(
                "a base with other boundary cells ({}, another {})",
                Option("make_base(..., boundary_aligned=...)", "polypat base --boundary-align"),
                Option("faces=", "--faces"),
            ),
        )


def list_patterns(registry=None) -> list[dict]:
    """Every pattern the installed operators make.

    Returns
    -------
    list of dict
        One row per (pattern, operator): ``pattern`` (the name :func:`generate` accepts),
        ``name`` (readable), ``bases`` (base kinds), ``operator``, ``chiral``,
        ``description`` and ``select``, the ``pattern`` argument that picks this operator
        for every base of the row: the pattern itself, or the operator's name when another
        operator makes that pattern by default (polypat's own operators come first).
        Named patterns first in :data:`PATTERNS` order, the default operator first.
    """
    reg = registry or _registry()
    rows: dict[tuple[str, str], dict] = {}
    for d in reg.all("pattern"):
        for kind in d.produces:
            p = _produced(d, kind)
            row = rows.setdefault(
                (p, d.name),
                {
                    "pattern": p,
                    "name": PATTERNS.get(p, ("", ""))[0],
                    "bases": [],
                    "operator": d.name,
                    "chiral": bool(d.chiral),
                    "description": PATTERNS.get(p, ("", d.description))[1] or d.description,
                },
            )
            row["bases"].append(kind)
    order = list(PATTERNS)
    kinds = ["hex", "quad", "tri"]
    default = {k: patterns_for(k, reg) for k in {k for r in rows.values() for k in r["bases"]}}
    for row in rows.values():
        row["bases"].sort(key=lambda k: kinds.index(k) if k in kinds else 9)
        chosen = all(default[k].get(row["pattern"]) == row["operator"] for k in row["bases"])
        row["select"] = row["pattern"] if chosen else row["operator"]
    return sorted(
        rows.values(),
        key=lambda r: (
            order.index(r["pattern"]) if r["pattern"] in order else len(order),
            r["pattern"],
            kinds.index(r["bases"][0]) if r["bases"][0] in kinds else 9,
            r["select"] != r["pattern"],
        ),
    )


# ---------------------------------------------------------------- vertex fans
def vertex_fans(mesh: PolyMesh) -> dict[str, np.ndarray]:
    """Counter-clockwise fans of outgoing halfedges around every vertex.

    For a consistently oriented manifold mesh, the outgoing halfedges (corners)
    of vertex ``v`` in counter-clockwise order (seen from the front) are
    ``fan[offsets[v]:offsets[v + 1]]``; the next one after halfedge ``h`` is
    ``twin[prev_corner[h]]``. On a boundary vertex the fan starts with the
    outgoing boundary halfedge and ends with the halfedge whose previous corner
    is the incoming boundary halfedge.

    Returns
    -------
    dict
        ``fan`` (H,), ``offsets`` (n + 1,), ``step`` (H,: position of each halfedge in its
        fan), ``boundary`` (n,: bool), ``incoming`` (n,: incoming boundary halfedge, -1 for
        interior or unused vertices).

    Raises
    ------
    MeshError
        If the fans cannot be walked (non-manifold or inconsistently oriented mesh).
    """
    H, n = mesh.n_corners, mesh.n_vertices
    orig = mesh.halfedge_origin
    twin = mesh.twin
    prv = mesh.prev_corner
    tp = twin[prv]
    rot = np.where(tp >= 0, tp, -1)
    start = np.full(n, H, dtype=np.int64)
    np.minimum.at(start, orig, np.arange(H, dtype=np.int64))
    bnd_out = np.flatnonzero(twin < 0)
    counts_b = np.bincount(orig[bnd_out], minlength=n)
    if np.any(counts_b > 1):
        raise MeshError(
            f"vertex {int(np.flatnonzero(counts_b > 1)[0])} has several boundary fans "
            "(non-manifold vertex)"
        )
    start[orig[bnd_out]] = bnd_out
    used = start < H
    step = np.full(H, -1, dtype=np.int64)
    verts = np.flatnonzero(used)
    cur = start[verts]
    k = 0
    while cur.size:
        if k > H or np.any(step[cur] >= 0):
            raise MeshError(
                "vertex fans do not close (non-manifold or inconsistently oriented mesh)"
            )
        step[cur] = k
        nx = rot[cur]
        keep = (nx >= 0) & (nx != start[verts])
        cur, verts = nx[keep], verts[keep]
        k += 1
    if np.any(step < 0):
        bad = int(orig[np.flatnonzero(step < 0)[0]])
        raise MeshError(f"vertex {bad} has several fans (non-manifold vertex)")
    fan = np.lexsort((step, orig))
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(orig, minlength=n), out=offsets[1:])
    boundary = np.zeros(n, dtype=bool)
    boundary[orig[bnd_out]] = True
    incoming = np.full(n, -1, dtype=np.int64)
    bv = np.flatnonzero(boundary)
    incoming[bv] = prv[fan[offsets[bv + 1] - 1]]
    return {
        "fan": fan,
        "offsets": offsets,
        "step": step,
        "boundary": boundary,
        "incoming": incoming,
    }


def vertex_configurations(mesh: PolyMesh, *, interior_only: bool = True) -> np.ndarray:
    """Vertex configuration of every vertex, e.g. ``"3.4.6.4"`` (smallest rotation / reflection).

    Returns
    -------
    (n,) str array
        ``""`` for unused vertices and, with ``interior_only``, boundary vertices.
    """
    fans = vertex_fans(mesh)
    deg = mesh.face_counts[mesh.corner_face[fans["fan"]]]
    off = fans["offsets"]
    lengths = np.diff(off)
    keep = lengths > 0
    if interior_only:
        keep &= ~fans["boundary"]
    out = np.full(mesh.n_vertices, "", dtype=object)
    for k in np.unique(lengths[keep]):  # one pass per fan length (a handful)
        vs = np.flatnonzero(keep & (lengths == k))
        rows = deg[off[vs][:, None] + np.arange(k)[None, :]]
        cands = [np.roll(r, -i, axis=1) for r in (rows, rows[:, ::-1]) for i in range(k)]
        best = cands[0].copy()
        idx = np.arange(len(vs))
        for c in cands[1:]:  # lexicographic minimum over the 2k rotations / reflections
            diff = c != best
            first = np.argmax(diff, axis=1)
            less = diff.any(axis=1) & (c[idx, first] < best[idx, first])
            best[less] = c[less]
        uniq, inv = np.unique(best, axis=0, return_inverse=True)
        names = np.array([".".join(str(int(x)) for x in u) for u in uniq], dtype=object)
        out[vs] = names[np.asarray(inv).ravel()]
    return out.astype(str)


def configuration_counts(mesh: PolyMesh, *, interior_only: bool = True) -> dict[str, int]:
    """Vertex configuration -> number of (interior) vertices with it."""
    conf = vertex_configurations(mesh, interior_only=interior_only)
    names, counts = np.unique(conf[conf != ""], return_counts=True)
    return {str(a): int(b) for a, b in zip(names, counts)}

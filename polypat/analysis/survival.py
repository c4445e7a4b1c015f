"""Which local symmetries survive the section-3 deformations (paper sections 3.3, 3.4, 6).

The deformed, lifted tiling of :func:`polypat.analysis.deform` is an exact
polyhedral pattern on the paraboloid. This module tests, on that 3D pattern,
the affine symmetries of section 6.1 about every candidate center:

``vertex``, ``edge-midpoint``, ``face``  (axial, Eq. 5)
    an axis through the center contains the midpoints of all symmetric pairs and
    all pair differences are parallel to one reference plane;
``edge``  (reflective, Eq. 6)
    a plane through the edge contains all pair midpoints and all pair
    differences are parallel to one direction.

The symmetric pairs come from the registered symmetry generators (the same
pairs the optimizer regularizes), without the ring: only the faces at the
center. A symmetry *survives* at a center if its defect (max distance, over
the mean edge length) is below ``tol``. Symmetries that survive in the
elliptic, cylindrical *and* hyperbolic cases are the invariants the paper
regularizes with (section 3.4); :func:`suggest` ranks them for
``polypat symmetry suggest``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .. import generate, lattice
from .._disk_cache import cached
from ..errors import PolypatError
from ..mesh import PolyMesh
from ..registry import get_registry
from ..symmetry_generators import element_count, generator
from .consistency import circumcenters, conic_fit
from .decomposability import strip_decomposability
from .deformation import Deformation, candidate_strip_directions, deform, tile_classes
from .lifting import AnalysisError, Paraboloid

__all__ = [
    "KINDS",
    "CASES",
    "SymmetryTable",
    "symmetry_defects",
    "survival",
    "analyze_pattern",
    "pattern_table",
    "pattern_invariants",
    "suggest",
    "center_classes",
]

#: symmetry kinds tested (the tangential variants are relaxations of these)
KINDS = ("vertex", "edge-midpoint", "face", "edge")
#: the curvature cases of Fig. 8 (k1 along the strip direction, k2 across it)
CASES = {
    "rotational": (1.0, 1.0),
    "elliptic": (0.5, 1.0),
    "cylindrical": (0.0, 1.0),
    "hyperbolic": (-0.5, 1.0),
}


def _generator(kind: str):
    return generator(kind)


def center_classes(mesh: PolyMesh, element: str, centers: np.ndarray) -> np.ndarray:
    """(k,) str class of each center: tile class (faces), the two tile classes (edges),
    the sorted incident tile classes (vertices)."""
    tc = tile_classes(mesh)
    centers = np.asarray(centers, dtype=np.int64)
    if element == "face":
        return tc[centers]
    if element == "edge":
        ef = mesh.edge_faces[centers]
        a = np.where(ef[:, 0] >= 0, tc[np.maximum(ef[:, 0], 0)], "boundary")
        b = np.where(ef[:, 1] >= 0, tc[np.maximum(ef[:, 1], 0)], "boundary")
        return np.array(["|".join(sorted(p)) for p in zip(a, b)])
    vf = mesh.vertex_face_matrix.tocsr()
    return np.array(
        ["+".join(sorted(tc[vf.indices[vf.indptr[v] : vf.indptr[v + 1]]])) for v in centers]
    )


def _center_points(mesh: PolyMesh, V: np.ndarray, element: str, centers: np.ndarray) -> np.ndarray:
    if element == "vertex":
        return V[centers]
    if element == "edge":
        e = mesh.edges[centers]
        return 0.5 * (V[e[:, 0]] + V[e[:, 1]])
    sums = np.zeros((mesh.n_faces, 3))
    np.add.at(sums, mesh.corner_face, V[mesh.face_indices])
    return sums[centers] / mesh.face_counts[centers, None]


def _line_defect(X: np.ndarray) -> np.ndarray:
    """(g, m, 3) -> (g,) max distance of the points to the best line through the origin."""
    _, _, vt = np.linalg.svd(X, full_matrices=False)
    a = vt[:, 0, :]
    proj = np.einsum("gmi,gi->gm", X, a)[..., None] * a[:, None, :]
    return np.linalg.norm(X - proj, axis=2).max(axis=1)


def _plane_defect(X: np.ndarray) -> np.ndarray:
    """(g, m, 3) -> (g,) max distance of the vectors to the best plane through the origin."""
    if X.shape[1] < 3:
        return np.zeros(len(X))
    _, _, vt = np.linalg.svd(X, full_matrices=True)
    return np.abs(np.einsum("gmi,gi->gm", X, vt[:, 2, :])).max(axis=1)


def symmetry_defects(mesh: PolyMesh, kind: str, vertices=None) -> tuple[np.ndarray, np.ndarray]:
    """Affine symmetry defect at every candidate center of ``kind``.

    Returns
    -------
    centers : (k,) element indices (vertices, edges or faces)
    defect : (k,) dimensionless defect (distance / mean edge length); 0 = exact
    """
    if kind not in KINDS:
        raise AnalysisError(f"unknown symmetry kind {kind!r}; choose one of {', '.join(KINDS)}")
    V = mesh.vertices if vertices is None else np.asarray(vertices, float)
    gen = _generator(kind)
    centers = np.asarray(gen.centers(mesh), dtype=np.int64)
    pairs, local = gen.pairs(mesh, centers, ring=False)
    pairs, local = np.asarray(pairs, np.int64).reshape(-1, 2), np.asarray(local, np.int64)
    defect = np.full(len(centers), np.nan)
    if len(centers) == 0:
        return centers, defect
    e = mesh.edges
    L = float(np.linalg.norm(V[e[:, 1]] - V[e[:, 0]], axis=1).mean()) or 1.0
    C = _center_points(mesh, V, gen.element, centers)
    M = 0.5 * (V[pairs[:, 0]] + V[pairs[:, 1]]) - C[local]
    D = V[pairs[:, 0]] - V[pairs[:, 1]]
    order = np.argsort(local, kind="stable")
    counts = np.bincount(local, minlength=len(centers))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    for m in np.unique(counts[counts > 0]):
        cs = np.flatnonzero(counts == m)
        rows = order[starts[cs][:, None] + np.arange(m)[None, :]]
        Mg, Dg = M[rows], D[rows]
        if kind == "edge":
            ends = V[e[centers[cs]]] - C[cs][:, None, :]  # the edge lies in the plane
            planar = _plane_defect(np.concatenate([Mg, ends], axis=1))
            Dn = (
                Dg
                / np.maximum(np.linalg.norm(Dg, axis=2, keepdims=True), 1e-300)
                * np.linalg.norm(Dg, axis=2, keepdims=True)
            )
            defect[cs] = np.maximum(planar, _line_defect(Dn)) / L
        else:
            defect[cs] = np.maximum(_line_defect(Mg), _plane_defect(Dg)) / L
    return centers, defect


@dataclass
class SymmetryTable:
    """Survival of each symmetry kind, per center class, in each curvature case.

    ``rows``: list of dicts with ``case``, ``kind``, ``element``, ``class``,
    ``centers``, ``surviving``, ``fraction``, ``max_defect``.
    """

    rows: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    def survives(self, kind: str, case: str, cls: str | None = None) -> bool:
        """All centers of ``kind`` (of class ``cls``) keep the symmetry in ``case``."""
        sel = [
            r
            for r in self.rows
            if r["kind"] == kind and r["case"] == case and (cls is None or r["class"] == cls)
        ]
        return bool(sel) and all(r["surviving"] == r["centers"] for r in sel)

    def invariant(self, cases=("elliptic", "cylindrical", "hyperbolic")) -> list[tuple[str, str]]:
        """(kind, class) pairs surviving at every center in every one of ``cases``."""
        have = {r["case"] for r in self.rows}
        if not set(cases) <= have:
            return []
        keys = sorted({(r["kind"], r["class"]) for r in self.rows})
        return [(k, c) for k, c in keys if all(self.survives(k, case, c) for case in cases)]

    def to_dict(self) -> dict:
        return {
            "rows": list(self.rows),
            "invariant": [list(t) for t in self.invariant()],
            **self.info,
        }


def survival(
    result: Deformation | PolyMesh, *, case: str | None = None, tol: float = 1e-8, kinds=KINDS
) -> SymmetryTable:
    """Symmetry survival table of one (deformed, lifted) pattern.

    Parameters
    ----------
    result : Deformation or PolyMesh
        A :class:`Deformation` (its lifted mesh is tested) or any 3D mesh.
    case : str, optional
        Label of the rows (default: the paraboloid's kind).
    tol : float
        Defect below which a symmetry counts as kept.
    """
    mesh = result.lifted if isinstance(result, Deformation) else result
    roles = _edge_roles(result) if isinstance(result, Deformation) else None
    if case is None:
        case = result.paraboloid.kind if isinstance(result, Deformation) else "mesh"
        if isinstance(result, Deformation) and result.paraboloid.rotational:
            case = "rotational"
    rows = []
    for kind in kinds:
        gen = _generator(kind)
        centers, dfc = symmetry_defects(mesh, kind)
        cls = center_classes(mesh, gen.element, centers)
        if gen.element == "edge" and roles is not None:
            cls = np.char.add(np.char.add(cls.astype(str), "@"), roles[centers])
        for c in sorted(set(cls.tolist())):
            sel = cls == c
            d = dfc[sel]
            rows.append(
                {
                    "case": case,
                    "kind": kind,
                    "element": gen.element,
                    "class": str(c),
                    "centers": int(sel.sum()),
                    "surviving": int((d < tol).sum()),
                    "fraction": float((d < tol).mean()),
                    "max_defect": float(np.nanmax(d)),
                }
            )
    return SymmetryTable(rows)


def _edge_roles(result: Deformation) -> np.ndarray:
    """(E,) 'rung' (dual edge along the strip direction: inside a strip) or 'rail'."""
    C = circumcenters(result.original)
    ef = result.original.edge_faces
    c = C[np.maximum(ef[:, 1], 0)] - C[np.maximum(ef[:, 0], 0)]
    d = result.strip_direction
    cr = np.abs(c[:, 0] * d[1] - c[:, 1] * d[0])
    rung = (ef[:, 0] >= 0) & (ef[:, 1] >= 0) & (cr <= 1e-6 * np.linalg.norm(c, axis=1))
    return np.where(rung, "rung", "rail")


def _planar_patch(pattern: str, size: int) -> PolyMesh:
    errors = []
    for base in ("hex", "quad", "tri"):
        try:
            return generate(lattice.planar(base, size, size), pattern)
        except PolypatError as exc:
            errors.append(f"{base}: {exc}")
    raise AnalysisError(f"cannot build a planar {pattern!r} tiling ({'; '.join(errors)})")


def _deform_cases(mesh: PolyMesh, angle: float, cases: dict, *, stop_at_inconsistent: bool = False):
    """Deform ``mesh`` for each curvature case with the principal axes at ``angle`` (degrees):
    (summaries, consistent-or-not Deformations by case); with ``stop_at_inconsistent`` the
    cases after the first inconsistent one are not tried."""
    out, defs = {}, {}
    for name, (k1, k2) in cases.items():
        try:
            D = deform(mesh, Paraboloid(k1, k2, np.radians(angle)), "canonical")
        except AnalysisError as exc:
            out[name] = {"consistent": False, "problems": [str(exc)]}
        else:
            defs[name] = D
            out[name] = D.summary()
        if stop_at_inconsistent and not out[name]["consistent"]:
            break
    return out, defs


def _strip_angles(mesh: PolyMesh, strips, max_directions: int) -> list:
    return (
        [float(strips)]
        if strips is not None
        else list(candidate_strip_directions(mesh))[: max(int(max_directions), 1)] or [0.0]
    )


def analyze_pattern(
    pattern: str | PolyMesh,
    *,
    size: int = 3,
    cases=None,
    strips=None,
    tol: float = 1e-8,
    max_directions: int = 4,
) -> dict:
    """Deform a planar patch of ``pattern`` for each curvature case and tabulate symmetries.

    The principal axes are aligned with the strip direction: among the first
    ``max_directions`` candidate strip directions (:func:`candidate_strip_directions`)
    the one for which most curved cases deform consistently, unless ``strips``
    (degrees) is given.

    Returns
    -------
    dict with ``pattern``, ``strip_direction_deg``, ``cases`` (per case: the
    :class:`Deformation` summary), ``deformations`` (case -> Deformation) and
    ``table`` (:class:`SymmetryTable` over the consistent cases).
    """
    mesh = _planar_patch(pattern, size) if isinstance(pattern, str) else pattern
    cases = dict(CASES if cases is None else cases)
    curved = [c for c in cases if c != "rotational"]
    best = None
    for a in _strip_angles(mesh, strips, max_directions):
        out, defs = _deform_cases(mesh, a, cases)
        score = sum(bool(out[c]["consistent"]) for c in curved)
        if best is None or score > best[0]:
            best = (score, a, out, defs)
        if score == len(curved):
            break
    _, chosen, out_cases, defs = best
    table = SymmetryTable(info={"strip_direction_deg": chosen})
    for name, D in defs.items():
        if D.consistent:
            table.rows += survival(D, case=name, tol=tol).rows
    return {
        "pattern": pattern if isinstance(pattern, str) else mesh.metadata.get("pattern"),
        "strip_direction_deg": chosen,
        "cases": out_cases,
        "deformations": defs,
        "table": table,
    }


def _cyclic_patch(pattern: str, size: int) -> PolyMesh | None:
    """The planar patch of a named pattern, None if its tiles are not cyclic (section 3 starts
    from orthogonal circle patterns)."""
    mesh = _planar_patch(pattern, size)
    return None if conic_fit(mesh, Paraboloid(1.0, 1.0)).residual.max() > 1e-9 else mesh


@lru_cache(maxsize=64)
def pattern_table(pattern: str, size: int = 3) -> SymmetryTable:
    """Cached :func:`analyze_pattern` table of a named pattern (empty if its tiles are not
    cyclic: section 3 starts from orthogonal circle patterns)."""
    mesh = _cyclic_patch(pattern, size)
    if mesh is None:
        return SymmetryTable(info={"skipped": "tiles are not cyclic"})
    return analyze_pattern(mesh, size=size)["table"]


#: the curvature cases a symmetry must survive in to be suggested (:meth:`SymmetryTable.invariant`)
INVARIANT_CASES = ("elliptic", "cylindrical", "hyperbolic")


@lru_cache(maxsize=64)
def pattern_invariants(pattern: str, size: int = 3) -> tuple:
    """``pattern_table(pattern, size).invariant()``, without the deformations that cannot change it.

    The invariant is read at the table's strip direction, the first candidate at which every
    curved case deforms consistently, and is empty when there is none. So per direction the
    cases are tried only up to the first inconsistent one, the rotational case not at all, and
    the symmetries are tabulated only at the direction where all are consistent. (On (4,6,12)
    and (3^4,6) no direction is: the table deforms 16 / 12 times, this 4 / 3 times.)

    It depends on the code alone, so it is kept in polypat's on-disk cache
    (:mod:`polypat._disk_cache`, fingerprinted by the sources of polypat and of the loaded plugins):
    computed once (seconds for the larger tilings), then read back.
    """
    value = cached(
        "symmetry-invariants",
        f"{pattern}|{size}",
        _code_sources(),
        lambda: _pattern_invariants(pattern, size),
    )
    return tuple(tuple(x) for x in value)


def _code_sources() -> list[str]:
    """The Python sources the invariants are computed by: polypat's and every loaded plugin's
    package (pattern operators and symmetry generators come from plugins)."""
    roots = {Path(__file__).resolve().parents[1]}
    for obj in get_registry().pm.get_plugins():
        f = getattr(obj, "__file__", None)
        if f:
            f = Path(f).resolve()
            roots.add(f.parent if f.name == "__init__.py" else f)
    return sorted({str(f) for r in roots for f in ([r] if r.is_file() else r.rglob("*.py"))})


def _pattern_invariants(pattern: str, size: int) -> tuple:
    mesh = _cyclic_patch(pattern, size)
    if mesh is None:
        return ()
    cases = {c: CASES[c] for c in INVARIANT_CASES}
    for a in _strip_angles(mesh, None, 4):
        out, defs = _deform_cases(mesh, a, cases, stop_at_inconsistent=True)
        if len(out) == len(cases) and all(o["consistent"] for o in out.values()):
            table = SymmetryTable()
            for name, D in defs.items():
                table.rows += survival(D, case=name).rows
            return tuple(table.invariant(INVARIANT_CASES))
    return ()


def suggest(mesh: PolyMesh, strips=None) -> list[dict]:
    """Symmetry kinds for ``mesh``'s pattern that section 3 proves invariant, best first.

    A (kind, class) is suggested if it survives at every center in the elliptic,
    cylindrical and hyperbolic deformations of the planar pattern; its centers
    on ``mesh`` are the generator's centers of that class. Returns ``[]`` when the
    pattern is unknown or cannot be made consistent (not strip-decomposable), so
    callers fall back to combinatorial rules.
    """
    pattern = mesh.metadata.get("pattern")
    if not pattern or not strip_decomposability(str(pattern))[0]:
        return []
    try:
        inv = pattern_invariants(str(pattern))
    except AnalysisError:
        return []
    out = []
    for kind in KINDS:
        classes = [c for k, c in inv if k == kind]
        if not classes:
            continue
        gen = _generator(kind)
        centers = np.asarray(gen.centers(mesh, strips=strips), dtype=np.int64)
        if len(centers) == 0:
            continue
        cls = center_classes(mesh, gen.element, centers)
        if gen.element == "edge":
            if strips is not None:  # the strip decomposition tells rungs from rails
                rung = np.asarray(strips.rung_edge_mask(mesh))[centers]
                cls = np.char.add(np.char.add(cls.astype(str), "@"), np.where(rung, "rung", "rail"))
            else:  # without strips: only edge classes invariant in both roles
                both = {
                    c.split("@")[0]
                    for c in classes
                    if c.replace("@rung", "@rail") in classes
                    and c.replace("@rail", "@rung") in classes
                }
                both |= {c for c in classes if "@" not in c}
                classes = sorted(both)
        keep = centers[np.isin(cls, classes)]
        if len(keep) == 0:
            continue
        pairs, _ = gen.pairs(mesh, keep, ring=False)
        n_el = element_count(mesh, gen.element)
        out.append(
            {
                "kind": kind,
                "element": gen.element,
                "energy": gen.energy,
                "centers": int(len(keep)),
                "coverage": len(keep) / max(n_el, 1),
                "pairs": int(len(pairs)),
                "classes": classes,
                "source": "section 3 analysis (polypat.analysis.survival)",
                "note": f"kept by the strip deformation on elliptic, cylindrical and hyperbolic "
                f"paraboloids for {', '.join(classes)}",
            }
        )
    out.sort(key=lambda s: -s["coverage"])
    return out

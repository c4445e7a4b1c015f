"""Remeshing triangle meshes: isotropic (gpytoolbox) and field-aligned (Instant Meshes)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

from ..coverage import uncovered_fraction
from ..errors import MeshError, PolypatError
from ..mesh import PolyMesh
from .kinds import _SQ3, REMESH_HINT, _check_curvature_kind, _check_kind
from .report import singularities
from .repair import dissolve_doublets, _queries, _clean, _consistent, centroid_dual


def _need(module: str, what: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise PolypatError(
            f"{what} needs the package {module!r}, which is not installed; {REMESH_HINT}"
        ) from None


@contextlib.contextmanager
def _quiet_fds():
    """Silence C/C++ libraries that print to the process's stdout/stderr."""
    import sys

    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError):
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def remesh_isotropic(mesh: PolyMesh, edge_length: float, *, iterations: int = 10) -> PolyMesh:
    """Isotropic triangle remeshing (Botsch-Kobbelt, ``gpytoolbox.remesh_botsch``).

    The input is triangulated first; boundaries are kept. Result vertices
    are projected back onto the input surface.
    """
    gpy = _need("gpytoolbox", "isotropic remeshing")
    tris, _ = mesh.triangulate()
    V = np.array(
        mesh.vertices, dtype=np.float64, order="C", copy=True
    )  # the binding needs writeable arrays
    F = np.array(tris, dtype=np.int32, order="C", copy=True)
    with _quiet_fds():
        V2, F2 = gpy.remesh_botsch(V, F, i=int(iterations), h=float(edge_length), project=True)
    out = PolyMesh(np.asarray(V2, float), np.asarray(F2, np.int64), name="tri_base")
    return _consistent(out, mesh)


def remesh_field_aligned(
    mesh: PolyMesh,
    kind: str,
    edge_length: float,
    *,
    pure: bool = False,
    seed_deterministic: bool = True,
    align_to_boundaries: bool | None = None,
    curvature: bool = False,
    reference=None,
) -> PolyMesh:
    """Field-aligned remeshing with Instant Meshes (``pyinstantmeshes.remesh_file``).

    ``quad``: 4-RoSy / 4-PoSy, quad-dominant (``pure=True``: quads only);
    ``tri``: 6-RoSy / 3-PoSy triangles; ``hex``: the centroid dual of the
    6-RoSy triangle mesh at ``sqrt(3)`` times the edge length (a hexagon's
    edge is the dual triangle edge over sqrt(3)). Polygons are kept (the
    in-memory API would fan-triangulate them).

    ``align_to_boundaries``: Instant Meshes' option to align the field with the
    boundary. ``None`` (default) on an open mesh runs both and keeps the mesh of least cost:
    its singularities (irregular faces and vertices) plus the cells missing where its lattice
    stops short of the boundary (:func:`uncovered_fraction` of the surface, in faces; ties keep the
    aligned one); but a version with an edge shorter than :data:`SHORT_EDGE` mean edges loses to
    one without (the unaligned field's boundary zigzags, and a short edge sits at a corner of it;
    patterns inherit it). Aligned to a boundary whose corners and curvature the field's 4- or 6-fold
    symmetry cannot follow, singularities pile up along it; not aligned, the lattice ends in a
    ragged boundary of complete cells that leaves a band uncovered, so both count (the measured
    trade-off is in the base-mesh guide of the documentation).
    ``metadata['boundary_aligned']`` says which was kept and, when both ran,
    ``metadata['boundary_alignment_singularities']`` the singularity count of each (``aligned``,
    ``not_aligned``) and ``metadata['boundary_alignment_shortest_edge']`` the shortest edge of each
    in mean edges; :func:`mesh_base` moves them into its report.

    ``curvature`` (quad only): also run Instant Meshes' *extrinsic* field smoothing, which follows
    the surface's principal curvature directions where they are distinct, and keep the version
    whose edges lie closest to them (:func:`principal_alignment`; ties: fewer singularities).
    ``metadata['principal_alignment']`` gives the kept and the tried versions' median angles. The
    closest version is kept even with more singularities, unless another is within
    :data:`ALIGNMENT_SLACK` degrees of it.

    ``reference``: ``mesh``'s :class:`~polypat.reference.ReferenceSurface`, if one is at hand
    (default: built once for all the versions tried).
    """
    _check_kind(kind)
    pim = _need("pyinstantmeshes", "field-aligned remeshing")
    from ..io import save

    rosy, posy, L = (
        (4, 4, edge_length)
        if kind == "quad"
        else (6, 3, edge_length * (_SQ3 if kind == "hex" else 1.0))
    )
    tris, _ = mesh.triangulate()
    open_mesh = bool(mesh.boundary_edge_mask.any())
    if align_to_boundaries is None:
        choices = (True, False) if open_mesh else (False,)
    else:
        choices = (bool(align_to_boundaries) and open_mesh,)
    _check_curvature_kind(curvature, kind)
    directions = principal_directions(mesh) if curvature else None
    ref = _queries(mesh if reference is None else reference)
    candidates, tried, angles, uncovered, shortest = [], {}, {}, {}, {}
    with tempfile.TemporaryDirectory(prefix="polypat-im-") as tmp:
        src = Path(tmp) / "in.obj"
        save(src, PolyMesh(mesh.vertices, tris))
        for extrinsic in (False, True) if curvature else (False,):
            for align in choices:
                out = _instant_meshes(
                    pim,
                    src,
                    Path(tmp),
                    kind,
                    edge_length,
                    L,
                    rosy,
                    posy,
                    pure=bool(pure and kind == "quad"),
                    align=align,
                    deterministic=bool(seed_deterministic),
                    extrinsic=extrinsic,
                )
                out = _field_aligned_base(out, kind, mesh, ref)
                count = singularities(out, kind)["total"]
                gap = uncovered_fraction(out, mesh) if open_mesh else 0.0
                L_out = out.edge_lengths
                short = float(L_out.min() / L_out.mean()) if len(L_out) else 1.0
                if not extrinsic:
                    tried["aligned" if align else "not_aligned"] = count
                    shortest["aligned" if align else "not_aligned"] = short
                    if open_mesh:
                        uncovered[align] = gap
                angle = None
                if directions is not None:
                    angle = principal_alignment(out, directions)
                    angles[
                        f"{'extrinsic' if extrinsic else 'intrinsic'}, boundary {'aligned' if align else 'free'}"
                    ] = {"angle": angle, "singularities": count}
                # cost: singularities + the cells missing where the lattice stops short of the boundary
                missing = gap / max(1.0 - gap, 1e-3) * out.n_faces
                candidates.append(
                    (
                        np.inf if angle is None else angle,
                        (short < SHORT_EDGE, count + missing),
                        out,
                        align,
                        extrinsic,
                        angle,
                    )
                )
    # the best aligned version; within ALIGNMENT_SLACK degrees of it, the one of least cost (without
    # curvature alignment every angle is inf: least cost, ties the first tried)
    closest = min(c[0] for c in candidates)
    _, _, out, align, extrinsic, angle = min(
        (c for c in candidates if c[0] <= closest + ALIGNMENT_SLACK), key=lambda c: c[1]
    )
    out.metadata["boundary_aligned"] = align
    if len(tried) > 1:
        out.metadata["boundary_alignment_singularities"] = tried
        out.metadata["boundary_alignment_shortest_edge"] = shortest
    if uncovered:
        out.metadata["boundary_alignment_uncovered"] = {
            ("aligned" if a else "not_aligned"): u for a, u in uncovered.items()
        }
    if directions is not None:
        out.metadata["principal_alignment"] = {
            "kept": angle,
            "field": "extrinsic" if extrinsic else "intrinsic",
            "tried": angles,
        }
    return out


#: field-aligned bases on open meshes: a version with an edge shorter than this (mean edges: the
#: optimizer's min-edge bound) loses to one without. Patterns inherit the base's edge ratios and
#: planarization lowers the shortest one further (measured on four open surfaces, (4,8,8), shortest
#: base edge -> result: 0.413 -> 0.301, 0.372 -> 0.279, 0.343 -> 0.291, 0.198 -> 0.179 mean edges).
#: Not higher: at 0.4 the monkey saddle's quads (1,284 faces) swapped 22 singularities and an edge of
#: 0.35 for 136 singularities, and the field-aligned quads did not get planar any more
SHORT_EDGE = 0.3

#: curvature-aligned mesh bases: versions this many degrees (median) farther from the principal
#: directions than the closest one still win on fewer singularities
ALIGNMENT_SLACK = 2.0


def principal_directions(mesh: PolyMesh):
    """Per-vertex principal directions of a triangle mesh (libigl's quadric fit) and where they are
    distinct: ``(KD-tree of the vertices, d1, d2, distinct)``, ``distinct`` where ``|k1 - k2|`` exceeds a fifth
    of the larger ``|k|`` and the surface is not flat at its own scale."""
    import igl
    from scipy.spatial import cKDTree

    tris, _ = mesh.triangulate()
    V = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    d1, d2, k1, k2, _ = igl.principal_curvature(V, np.ascontiguousarray(tris, dtype=np.int64))
    big = np.maximum(np.abs(k1), np.abs(k2))
    scale = float(np.linalg.norm(np.ptp(V, axis=0))) or 1.0
    distinct = (np.abs(k1 - k2) > 0.2 * big) & (big * scale > 1e-3)
    return cKDTree(V), np.asarray(d1), np.asarray(d2), distinct


def principal_alignment(base: PolyMesh, directions) -> float | None:
    """Median angle (degrees, 0-45) of ``base``'s edges to the nearest principal direction of the
    surface (``directions`` from :func:`principal_directions`), over the edges where those are
    distinct; None if they are nowhere distinct (a sphere, a plane). 22.5 is no alignment at all."""
    tree, d1, d2, distinct = directions
    if not base.n_edges or not distinct.any():
        return None
    E, P = base.edges, base.vertices
    _, idx = tree.query(0.5 * (P[E[:, 0]] + P[E[:, 1]]))
    keep = distinct[idx]
    if not keep.any():
        return None
    e = (P[E[:, 1]] - P[E[:, 0]])[keep]
    a = (
        np.degrees(
            np.arctan2(
                np.einsum("ij,ij->i", e, d2[idx[keep]]), np.einsum("ij,ij->i", e, d1[idx[keep]])
            )
        )
        % 90.0
    )
    return float(np.median(np.minimum(a, 90.0 - a)))


def _instant_meshes(
    pim,
    src: Path,
    tmp: Path,
    kind: str,
    edge_length: float,
    L: float,
    rosy: int,
    posy: int,
    *,
    pure: bool,
    align: bool,
    deterministic: bool,
    extrinsic: bool = False,
) -> PolyMesh:
    """One Instant Meshes run on ``src`` (retried at nearby lengths while its mesh is not manifold)."""
    from ..io import load

    for f in _RETRY_LENGTHS:  # Instant Meshes now and then leaves a non-manifold spot: retry nearby
        dst = tmp / f"out{f:g}-{int(align)}{int(extrinsic)}.obj"
        with _quiet_fds():
            pim.remesh_file(
                str(src),
                str(dst),
                target_edge_length=float(L * f),
                rosy=rosy,
                posy=posy,
                pure_quad=pure,
                align_to_boundaries=align,
                deterministic=deterministic,
                extrinsic=extrinsic,
            )
        if not dst.exists() or dst.stat().st_size == 0:
            raise MeshError(
                f"Instant Meshes produced no mesh at edge length {edge_length:g} "
                "(too large for this surface, or the surface has no area)"
            )
        out = load(dst, validate=False)
        if out.n_faces == 0:
            raise MeshError(f"Instant Meshes produced no faces at edge length {edge_length:g}")
        report = out.validate()
        bad = [x for x in report.errors if x.code in ("non-manifold-edge", "non-manifold-vertex")]
        if not bad:
            return out.copy(name=f"{kind}_base")
    raise MeshError(
        f"Instant Meshes gave a non-manifold mesh ({bad[0].message}) at edge lengths "
        f"{', '.join(f'{edge_length * f:.4g}' for f in _RETRY_LENGTHS)}; ask for another "
        "edge length or face count"
    )


def _field_aligned_base(out: PolyMesh, kind: str, mesh: PolyMesh, ref) -> PolyMesh:
    """Instant Meshes' output made a ``kind`` base on ``mesh``: cleaned, oriented like it, doublets
    dissolved (quad), dualized (hex) or projected onto it."""
    out = _consistent(_clean(out), mesh)
    if kind == "quad":
        out = dissolve_doublets(out)
    if kind == "hex":
        return centroid_dual(out, reference=ref)
    # Instant Meshes places its vertices near, not on, the surface (measured: up to 0.125 mean
    # edges off on a dome): onto the surface
    return out.with_vertices(ref.closest(out.vertices).points)


#: target edge lengths (x the asked one) Instant Meshes is run with until its mesh is manifold
#: (measured: a torus of 12,838 triangles at 250 hex faces gave an edge of 4 faces at x1, none at x1.03)
_RETRY_LENGTHS = (1.0, 1.03, 0.97, 1.06, 0.94)

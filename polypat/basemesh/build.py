"""Base meshes of triangle meshes (:func:`mesh_base`) and the front door :func:`make_base`."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .._spelling import Option, message
from ..coverage import UNCOVERED_WARN, uncovered_fraction
from ..errors import ConfigError
from ..mesh import PolyMesh
from .kinds import _SQ3, _check_curvature_kind, _check_kind, _target_length
from .report import base_report, _uncovered_warning
from .parametric import parametric_base
from .remesh import remesh_isotropic, remesh_field_aligned
from .repair import _queries, unfold, centroid_dual


def mesh_base(
    mesh: PolyMesh,
    kind: str = "hex",
    *,
    edge_length: float | None = None,
    faces: int | None = None,
    method: str = "auto",
    pure: bool = False,
    boundary_aligned: bool | None = None,
    align: str | None = None,
) -> PolyMesh:
    """A tri / quad / hex base mesh on an arbitrary triangle mesh (a scan, a CAD export).

    Parameters
    ----------
    mesh : PolyMesh
        The reference surface (any polygons; triangulated first).
    kind : {'hex', 'quad', 'tri'}
    edge_length, faces : optional
        Target edge length or face count (default about 500 faces).
    method : {'auto', 'isotropic', 'field-aligned'}
        ``isotropic``: Botsch-Kobbelt triangles (``tri``) or their centroid
        dual (``hex``); ``field-aligned``: Instant Meshes (``quad``, ``hex``,
        ``tri``). ``auto``: field-aligned for quad and hex, isotropic for tri
        on closed meshes; gpytoolbox's remeshing keeps every boundary vertex,
        so on open meshes its boundary edges stay as short as the input's and
        ``auto`` goes field-aligned there too.
    boundary_aligned : bool, optional
        Field-aligned on an open mesh: align the field with the boundary (``True``), not
        (``False``), or run both and keep the one with fewer singularities (``None``, default;
        see :func:`remesh_field_aligned`).
    align : {None, 'none', 'curvature', 'diagonal'}
        ``'curvature'`` (quad, field-aligned): lay the quads along the principal curvature
        directions as far as Instant Meshes' fields can (:func:`remesh_field_aligned`); the report's
        ``principal_alignment`` gives the median angle of the edges to them. ``'diagonal'`` (quad):
        that base turned by 45 degrees (its ``ambo``), for (4,8,8); the report's ``diagonal_of``
        describes the curvature-aligned base it came from.

    Returns
    -------
    PolyMesh
        ``metadata['base']`` holds the :func:`base_report` (singularity count
        included) and the method used; the reference's ``metadata['meters_per_unit']``
        is kept.
    """
    method, curvature = _mesh_method(mesh, kind, method, boundary_aligned, align)
    if align == "diagonal":
        return _diagonal_mesh_base(
            mesh, edge_length, faces, pure=pure, boundary_aligned=boundary_aligned
        )
    L = _target_length(mesh, kind, edge_length, faces)
    # remeshers work in single precision (Instant Meshes) or lose digits through text files: far
    # from the origin (measured: 1e5 m away, edge-length CV 0.09 -> 0.44; 1e7 m, memory exhausted)
    # they see a noisy surface, so they work on a copy moved to its bounding-box center
    offset = 0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
    mesh = mesh.with_vertices(mesh.vertices - offset)
    if method == "isotropic" and kind == "quad":
        raise ConfigError(
            "isotropic remeshing makes triangles; use method='field-aligned' for quads"
        )
    ref = _queries(mesh)  # one set of search structures for every projection and the fold check
    if method == "isotropic":
        if kind == "tri":
            out = remesh_isotropic(mesh, L)
        else:
            out = centroid_dual(remesh_isotropic(mesh, L * _SQ3), reference=ref)
    else:
        out = remesh_field_aligned(
            mesh,
            kind,
            L,
            pure=pure,
            align_to_boundaries=boundary_aligned,
            curvature=curvature,
            reference=ref,
        )
    found = {
        k: out.metadata.pop(k, None)
        for k in (
            "boundary_aligned",
            "principal_alignment",
            "boundary_alignment_singularities",
            "boundary_alignment_uncovered",
            "boundary_alignment_shortest_edge",
        )
    }
    out, unfolded = unfold(out, ref)
    uncovered = uncovered_fraction(out, mesh) if mesh.boundary_edge_mask.any() else 0.0
    out = out.with_vertices(out.vertices + offset).copy(name=f"{kind}_base")
    report = _mesh_report(out, mesh, kind, method, L, faces, uncovered, unfolded, found)
    from ..io.usd import frame_metadata

    # written in the reference's units and up axis
    out.metadata.update({**frame_metadata(mesh), "base": report, "base_kind": kind})
    return out


def _mesh_method(
    mesh: PolyMesh, kind: str, method: str, boundary_aligned, align
) -> tuple[str, bool]:
    """:func:`mesh_base`'s checks of kind, method and alignment: the remeshing method (``'auto'``
    resolved) and whether to align to the principal curvature directions."""
    _check_kind(kind)
    if method not in ("auto", "isotropic", "field-aligned"):
        raise ConfigError(
            f"unknown remeshing method {method!r}; use auto, isotropic or field-aligned"
        )
    if boundary_aligned not in (None, True, False):
        raise ConfigError(
            f"boundary_aligned must be True, False or None (both tried), got {boundary_aligned!r}"
        )
    if method == "auto":
        # remesh_botsch keeps every boundary vertex: on open meshes the boundary would stay at
        # the input's resolution (roof, 300 faces asked: CV 0.62), so open meshes go field-aligned
        closed = not mesh.boundary_edge_mask.any()
        method = "isotropic" if kind == "tri" and closed else "field-aligned"
    if method == "isotropic" and boundary_aligned is not None:
        raise ConfigError(
            "boundary_aligned applies to method 'field-aligned' (isotropic remeshing keeps the boundary)"
        )
    if align not in (None, "none", "curvature", "diagonal"):
        raise ConfigError(
            f"align on a mesh must be 'curvature', 'diagonal' or 'none', got {align!r}"
        )
    if align == "diagonal":
        if kind != "quad":
            raise ConfigError(
                f"align 'diagonal' turns a quad base by 45 degrees; got kind {kind!r}"
            )
        if method == "isotropic":
            raise ConfigError(
                "align 'diagonal' needs method 'field-aligned' (isotropic remeshing follows no field)"
            )
        return method, False
    curvature = align == "curvature"
    _check_curvature_kind(curvature, kind)
    if curvature and method == "isotropic":
        raise ConfigError(
            "align 'curvature' needs method 'field-aligned' (isotropic remeshing follows no field)"
        )
    return method, curvature


def _mesh_report(
    out: PolyMesh,
    mesh: PolyMesh,
    kind: str,
    method: str,
    L: float,
    faces,
    uncovered: float,
    unfolded: dict,
    found: dict,
) -> dict[str, Any]:
    """The :func:`base_report` of a remeshed base with the route's details and its warnings
    (``found``: what the remesher left in the metadata about boundary and principal alignment)."""
    aligned = found["boundary_aligned"]
    principal = found["principal_alignment"]
    tried = found["boundary_alignment_singularities"]
    tried_uncovered = found["boundary_alignment_uncovered"] or {}
    report = base_report(out, kind)
    report.update(
        {
            "route": "mesh",
            "method": method,
            "target_edge_length": L,
            "uncovered_fraction": uncovered,
        }
    )
    if faces is not None:
        report["requested_faces"] = int(faces)
    if aligned is not None and mesh.boundary_edge_mask.any():
        report["boundary_aligned"] = aligned
        if tried:
            report["boundary_alignment_singularities"] = tried
            report["boundary_alignment_shortest_edge"] = found["boundary_alignment_shortest_edge"]
    report.update(unfolded)
    if principal is not None:
        report["principal_alignment"] = principal
    warnings = []
    big = int(np.count_nonzero(out.face_counts > 8))
    if method == "isotropic" and big and mesh.boundary_edge_mask.any():
        warnings.append(
            f"{big} faces of degree > 8 along the open boundary (isotropic remeshing keeps "
            "every boundary vertex of the input); "
            + message("{} avoids them", Option("method='field-aligned'", "--method field-aligned"))
        )
    if uncovered > UNCOVERED_WARN:
        other = tried_uncovered.get("not_aligned" if aligned else "aligned")
        better = ""
        if other is not None and other < uncovered - 0.02:
            n_other = (tried or {}).get("not_aligned" if aligned else "aligned")
            better = (
                f"; the {'not ' if aligned else ''}boundary-aligned field leaves {100 * other:.0f} %"
                + (f" (with {n_other} singularities)" if n_other is not None else "")
                + message(
                    ": {}",
                    Option(
                        f"boundary_aligned={not aligned}",
                        f"--boundary-align {'no' if aligned else 'yes'}",
                    ),
                )
            )
        if method != "isotropic":
            better += message(
                "; {} follows the boundary itself",
                Option("method='isotropic'", "--method isotropic"),
            )
        warnings.append(_uncovered_warning(uncovered, better))
    if unfolded["flipped_faces"]:
        warnings.append(
            f"{unfolded['flipped_faces']} faces are folded over (flipped against the surface) and "
            "could not be repaired; every pattern made from this base inherits them: ask for "
            "another edge length or face count"
        )
    if warnings:
        report["warnings"] = warnings
    return report


def _diagonal_mesh_base(
    mesh: PolyMesh, edge_length, faces, *, pure: bool, boundary_aligned
) -> PolyMesh:
    """``mesh_base(..., 'quad', align='diagonal')``: the curvature-aligned quad base turned by 45 degrees,
    its ``ambo`` (a vertex at each edge midpoint, projected onto the surface; partial boundary tiles
    closed), so the squares' diagonals follow the principal directions as far as the field does: the
    base a (4,8,8) pattern needs (its square-octagon edges then run along conjugate directions)."""
    from ..patterns import generate

    L = _target_length(
        mesh, "quad", edge_length, faces
    )  # of the turned base; the one below is sqrt(2) x
    base = mesh_base(
        mesh,
        "quad",
        edge_length=L * np.sqrt(2.0),
        method="field-aligned",
        pure=pure,
        boundary_aligned=boundary_aligned,
        align="curvature",
    )
    inner = base.metadata["base"]
    turned = generate(
        base, "ambo", boundary="close" if base.boundary_edge_mask.any() else "complete"
    )
    ref = _queries(mesh)
    V = ref.closest(turned.vertices, exact=True).points
    out = PolyMesh(V, list(turned.faces), name="quad_base")  # (no pattern bookkeeping: a base)
    out, unfolded = unfold(out, ref)
    uncovered = uncovered_fraction(out, mesh) if mesh.boundary_edge_mask.any() else 0.0
    report = base_report(out, "quad")
    report.update(
        {
            "route": "mesh",
            "method": "field-aligned",
            "align": "diagonal",
            "target_edge_length": L,
            "uncovered_fraction": uncovered,
            **unfolded,
            "diagonal_of": {
                k: inner[k]
                for k in (
                    "faces",
                    "singularities",
                    "principal_alignment",
                    "boundary_aligned",
                    "uncovered_fraction",
                )
                if k in inner
            },
        }
    )
    if faces is not None:
        report["requested_faces"] = int(faces)
    warnings = [w for w in inner.get("warnings", []) if "uncovered" not in w]
    if uncovered > UNCOVERED_WARN:
        warnings.append(_uncovered_warning(uncovered))
    if warnings:
        report["warnings"] = warnings
    from ..io.usd import frame_metadata

    out.metadata.update({**frame_metadata(mesh), "base": report, "base_kind": "quad"})
    return out


_PARAMETRIC_OPTIONS = ("edge_length", "faces", "align", "reparametrize", "angle")


_MESH_OPTIONS = ("edge_length", "faces", "method", "pure", "boundary_aligned", "align")


def make_base(reference, kind: str = "hex", **options) -> PolyMesh:
    """A base mesh on a parametric surface (:func:`parametric_base`) or a triangle mesh (:func:`mesh_base`).

    Parameters
    ----------
    reference : ParametricSurface, str, os.PathLike, PolyMesh or trimesh.Trimesh
        A surface (``polypat.surface(name, ...)``, or a registered surface name with default
        parameters) gets a regular lattice; a mesh (a PolyMesh, a :class:`trimesh.Trimesh`, or a
        mesh file's path, read with :func:`polypat.load_reference`) is remeshed.
    kind : {'hex', 'quad', 'tri'}, default 'hex'
    **options
        Surfaces: ``edge_length``, ``faces``, ``align``, ``reparametrize``, ``angle``
        (:func:`parametric_base`); meshes: ``edge_length``, ``faces``, ``method``, ``pure``,
        ``boundary_aligned``, ``align`` (``'curvature'`` for quads; :func:`mesh_base`).

    Returns
    -------
    PolyMesh
        The base; ``metadata['base']`` holds its :func:`base_report`.

    Raises
    ------
    ConfigError
        A reference of another type, an option the route does not take (listing those it
        takes), or a bad value (named).
    """
    from ..surfaces import ParametricSurface

    from ..io import load_reference, surface_named

    options = dict(options)
    if isinstance(reference, str) and surface_named(reference) is not None:
        pass  # a surface name (a file of that name would be read instead)
    elif isinstance(reference, (str, os.PathLike)):
        reference = load_reference(reference)  # a mesh file, as generate and optimize read one
    elif (
        not isinstance(reference, (PolyMesh, ParametricSurface))
        and hasattr(reference, "vertices")
        and hasattr(reference, "faces")
    ):
        reference = PolyMesh.from_trimesh(reference)  # a trimesh.Trimesh
    if isinstance(reference, PolyMesh):
        build, allowed, what = mesh_base, _MESH_OPTIONS, "a mesh"
    elif isinstance(reference, (str, ParametricSurface)):
        build, allowed, what = parametric_base, _PARAMETRIC_OPTIONS, "a parametric surface"
    else:
        raise ConfigError(
            "reference must be a ParametricSurface, a surface name, a mesh file's path, a "
            f"PolyMesh or a trimesh.Trimesh, got {type(reference).__name__}"
        )
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ConfigError(
            f"make_base on {what} takes no option {', '.join(map(repr, unknown))}; "
            f"options: {', '.join(allowed)}"
        )
    return build(reference, kind, **options)

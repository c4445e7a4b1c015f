"""Per-panel fields and colours shared by the panel formats (Rhino .3dm, glTF / GLB).

A panel is one face of the mesh. Its identity and fields come from the face attributes that
``polypat panels`` and the pattern operators fill, with fallbacks for a plain mesh:

``face_data["polypat:panel_id"]`` (str)
    The panel's ID on site; without it the ID ``polypat panels`` would give
    (:func:`polypat.flat_panels.mesh_panel_ids`, the same function).
``face_data["polypat:tile_type"]`` (str)
    The tile type; fallback the polygon name of the face degree (``"hexagon"``).
``face_data["polypat:panel_type"]`` (int)
    The distinct-shape type index; left out when absent.

The colours, panel IDs and planes come from the leaf modules below :mod:`polypat.io`
(:mod:`polypat.colormaps`, :mod:`polypat.flat_panels`, :mod:`polypat.planes`,
:mod:`polypat.reference`), so the panel formats never import the renderer, the metrics or the
fabrication module, which read their inputs through :mod:`polypat.io`.
"""

from __future__ import annotations

import os

import numpy as np

from .. import colormaps
from ..errors import FormatError
from ..flat_panels import mesh_panel_ids
from ..flat_panels import tile_types as _tile_types
from ..mesh import PolyMesh
from ..planes import pca_planes
from ..provenance import PANEL_ID, PANEL_TYPE, TILE_TYPE
from ..reference import ReferenceSurface
from ._common import log
from .frame import match_units

__all__ = [
    "PANEL_ID",
    "PANEL_TYPE",
    "COLOR_BY",
    "panel_ids",
    "tile_types",
    "panel_fields",
    "with_extra_fields",
    "panel_colors",
    "units_of",
    "panels_mesh",
]

#: the ``color_by=`` choices of the panel writers (the renderer's colourings plus the panel type)
COLOR_BY = ("planarity", "closeness", "tile-type", "panel-type", "strips", "symmetry", "none")


def panel_ids(mesh: PolyMesh) -> list[str]:
    """Each face's panel ID, the one ``polypat panels`` gives (:func:`polypat.flat_panels.mesh_panel_ids`)."""
    return [str(s) for s in mesh_panel_ids(mesh)[0]]


def tile_types(mesh: PolyMesh) -> np.ndarray:
    """Each face's tile type (str array): ``face_data["polypat:tile_type"]``, else its polygon name."""
    return _tile_types(mesh)


def panel_fields(mesh: PolyMesh) -> dict[str, np.ndarray]:
    """The fields written with every panel, in model units, one array per field.

    ``panel_id``, ``tile_type``, ``panel_type`` (when the mesh has it), ``sides``, ``area``,
    ``planarity`` (largest distance of a corner to the face's least-squares plane, model units),
    ``planarity_ratio`` (the same over the mean edge length, the paper's measure), then every
    other one-value-per-face numeric or bool ``face_data`` entry under its own name.
    """
    dist = pca_planes(mesh)[1]
    mel = mesh.mean_edge_length
    out: dict[str, np.ndarray] = {
        "panel_id": np.asarray(panel_ids(mesh), dtype=object),
        "tile_type": tile_types(mesh),
    }
    if PANEL_TYPE in mesh.face_data:
        out["panel_type"] = np.asarray(mesh.face_data[PANEL_TYPE]).astype(np.int64)
    out["sides"] = mesh.face_counts.astype(np.int64)
    out["area"] = mesh.face_areas
    out["planarity"] = dist
    out["planarity_ratio"] = dist / mel if mel > 0 else dist
    for key, value in mesh.face_data.items():
        a = np.asarray(value)
        if key in (PANEL_ID, PANEL_TYPE, TILE_TYPE) or a.ndim != 1 or a.dtype.kind not in "biuf":
            continue
        out[key] = a
    return out


def with_extra_fields(fields: dict, extra: dict | None, n_faces: int, path) -> dict:
    """``fields`` (:func:`panel_fields`) followed by ``extra`` (field name -> one value per panel, e.g.
    the schedule's columns that ``polypat panels`` passes); an extra field of a name already there
    replaces it."""
    if not extra:
        return fields
    out = dict(fields)
    for key, values in extra.items():
        a = np.asarray(values)
        if a.ndim != 1 or len(a) != n_faces:
            raise FormatError(
                f"panel field {key!r} has {len(a)} values for {n_faces} panels", path=path
            )
        out[str(key)] = (
            a if a.dtype.kind in "biuf" else np.asarray([str(v) for v in values], dtype=object)
        )
    return out


def panel_colors(
    mesh: PolyMesh, color_by: str = "planarity", *, reference=None, path=None
) -> np.ndarray:
    """(n_faces, 3) uint8 sRGB colours: the renderer's heat maps and palettes (:mod:`polypat.colormaps`).

    ``color_by`` is one of :data:`COLOR_BY`; ``"closeness"`` needs ``reference`` (a mesh, scaled
    into ``mesh``'s units, or a :class:`~polypat.reference.ReferenceSurface`; :func:`polypat.save`
    also reads a path), ``"panel-type"`` colours by ``face_data["polypat:panel_type"]`` (grey, with
    a warning, without it).
    """
    if color_by not in COLOR_BY:
        raise FormatError(
            f"unknown color_by {color_by!r}; choose one of {', '.join(COLOR_BY)}", path=path
        )
    if color_by == "closeness" and reference is None:
        raise FormatError(
            "color_by='closeness' needs a reference surface (reference=...)", path=path
        )
    if color_by == "panel-type":
        raw = mesh.face_data.get(PANEL_TYPE)
        if raw is None:
            log.warning(
                "%s: the mesh has no panel types (run polypat panels first); panels are grey", path
            )
            return colormaps.category_colors(np.full(mesh.n_faces, -1))
        return colormaps.category_colors(np.asarray(raw).astype(np.int64))
    closeness = None
    if color_by == "closeness":
        if isinstance(reference, (str, os.PathLike)):
            raise FormatError(
                "the panel writers take the reference surface as a mesh (polypat.save and "
                "polypat.load_reference read a file)",
                path=path,
            )
        ref = (
            reference
            if isinstance(reference, ReferenceSurface)
            else ReferenceSurface(match_units(reference, mesh))
        )
        closeness = ref.closeness(mesh)
    return colormaps.face_colors(mesh, color_by, closeness=closeness)[0]


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """8-bit sRGB colours -> linear float values in 0..1 (glTF's vertex colours are linear)."""
    c = np.asarray(rgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(lin: np.ndarray) -> np.ndarray:
    """Linear 0..1 values -> 8-bit sRGB, the inverse of :func:`srgb_to_linear`."""
    c = np.clip(np.asarray(lin, dtype=np.float64), 0.0, 1.0)
    s = np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.rint(s * 255.0).astype(np.uint8)


def units_of(meshes, meters_per_unit, path) -> tuple[float | None, list[float]]:
    """The metres per unit to write ``meshes`` in, and the factor that scales each mesh into them.

    ``meters_per_unit`` if given (meshes with their own units are converted into it), else the
    meshes' own (``metadata["meters_per_unit"]``): one unit if they agree, metres if they differ;
    None (unknown units, factors 1) when no mesh records any.
    """
    if meters_per_unit is not None and (
        isinstance(meters_per_unit, bool)
        or not isinstance(meters_per_unit, (int, float))
        or not meters_per_unit > 0
    ):
        raise FormatError(
            f"meters_per_unit must be a positive number, got {meters_per_unit!r}", path=path
        )
    own = [m.metadata.get("meters_per_unit") for m in meshes]
    have = {float(u) for u in own if u}
    target = (
        float(meters_per_unit)
        if meters_per_unit is not None
        else (have.pop() if len(have) == 1 else (1.0 if have else None))
    )
    return target, [float(u) / target if u and target else 1.0 for u in own]


def panels_mesh(corners: np.ndarray, counts: np.ndarray, fields: dict, **kwargs) -> PolyMesh:
    """Panels read back from a panel file as one mesh.

    ``corners`` are the panels' corners one after the other (``counts`` per panel); corners at
    exactly one point become one vertex, numbered in the order the panels first use them.
    ``fields`` (field name -> one value per panel) gives back the panel ID, tile type and panel
    type face attributes where present; ``kwargs`` go to :class:`PolyMesh` (name, metadata).
    """
    V, first, inverse = np.unique(
        np.asarray(corners, dtype=np.float64).reshape(-1, 3),
        axis=0,
        return_index=True,
        return_inverse=True,
    )
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    mesh = PolyMesh(V[order], face_counts=counts, face_indices=rank[inverse.reshape(-1)], **kwargs)
    for key, attr, dtype in (
        ("panel_id", PANEL_ID, object),
        ("tile_type", TILE_TYPE, object),
        ("panel_type", PANEL_TYPE, np.int64),
    ):
        values = fields.get(key)
        if (
            values is not None
            and len(values) == mesh.n_faces
            and all(v is not None and v != "" for v in values)
        ):
            try:
                mesh.face_data[attr] = np.array(values, dtype=dtype)
            except (TypeError, ValueError):
                log.warning(
                    "%s: panel field %r is not of the expected type; not read",
                    kwargs.get("name"),
                    key,
                )
    return mesh

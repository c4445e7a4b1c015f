"""A mesh's frame: the units and up axis of the file it came from.

Readers record them in ``mesh.metadata`` (:data:`FRAME_KEYS`); meshes made from a mesh keep them
(:func:`frame_metadata`), so that a result is written in the units and with the up axis of its
input. :data:`UNITS` names the units ``units=`` and ``meters_per_unit=`` accept;
:func:`match_units` scales a reference surface into a pattern's units.
"""

from __future__ import annotations

from ..mesh import PolyMesh
from ._common import log

__all__ = ["FRAME_KEYS", "UNITS", "frame_metadata", "match_units"]

#: the metadata keys that describe the frame (set by the readers, never written back as metadata)
FRAME_KEYS = ("meters_per_unit", "source_up_axis")

#: named units for ``units=`` / ``meters_per_unit=``: metres per unit
UNITS = {"m": 1.0, "meters": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "in": 0.0254, "ft": 0.3048}


def frame_metadata(mesh: PolyMesh) -> dict:
    """The :data:`FRAME_KEYS` of ``mesh.metadata`` (units and up axis of the file it came from)."""
    return {k: mesh.metadata[k] for k in FRAME_KEYS if k in mesh.metadata}


def match_units(reference, mesh: PolyMesh):
    """``reference`` scaled into the units of ``mesh`` when both record theirs and they differ.

    Only USD files record units (``metersPerUnit``, kept as ``metadata["meters_per_unit"]``); a
    reference in centimetres and a pattern in metres would otherwise be fitted to a surface a
    hundredth of the size. Anything that is not a :class:`PolyMesh` with units is returned as is.
    """
    if not isinstance(reference, PolyMesh) or not isinstance(mesh, PolyMesh):
        return reference
    a, b = reference.metadata.get("meters_per_unit"), mesh.metadata.get("meters_per_unit")
    if a is None or b is None or float(a) == float(b):
        return reference
    out = reference.with_vertices(reference.vertices * (float(a) / float(b)))
    out.metadata["meters_per_unit"] = float(b)
    for what, m in (("reference surface", reference), ("pattern", mesh)):
        if m.metadata.get(
            "usd_units_fallback"
        ):  # a common export gap: say what was assumed, and the fix
            log.warning(
                "the %s%s comes from a USD stage that authors no metersPerUnit, so it is read in USD's "
                "default centimetres and the reference scaled by %g to match; if that file is in "
                "other units, relabel it: polypat convert IN.usd OUT.usd --meters-per-unit M",
                what,
                f" {m.name!r}" if m.name else "",
                float(a) / float(b),
            )
    return out

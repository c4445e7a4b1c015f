"""A mesh's frame: the units and up axis of the file it came from.

Readers record them in ``mesh.metadata`` (:data:`FRAME_KEYS`); meshes made from a mesh keep them
(:func:`frame_metadata`), so that a result is written in the units and with the up axis of its
input. :data:`UNITS` names the units ``units=`` and ``meters_per_unit=`` accept.
"""

from __future__ import annotations

from ..mesh import PolyMesh

__all__ = ["FRAME_KEYS", "UNITS", "frame_metadata"]

#: the metadata keys that describe the frame (set by the readers, never written back as metadata)
FRAME_KEYS = ("meters_per_unit", "source_up_axis")

#: named units for ``units=`` / ``meters_per_unit=``: metres per unit
UNITS = {"m": 1.0, "meters": 1.0, "cm": 0.01, "mm": 0.001, "km": 1000.0, "in": 0.0254, "ft": 0.3048}


def frame_metadata(mesh: PolyMesh) -> dict:
    """The :data:`FRAME_KEYS` of ``mesh.metadata`` (units and up axis of the file it came from)."""
    return {k: mesh.metadata[k] for k in FRAME_KEYS if k in mesh.metadata}

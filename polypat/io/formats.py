"""The core's built-in file formats, as format descriptors."""

from __future__ import annotations

from ..descriptors import FormatDescriptor
from . import obj, off, ply, rhino, trimesh_formats, usd


def builtin_formats() -> list[FormatDescriptor]:
    """USD (native), polygon OBJ / OFF / PLY, trimesh's triangle formats (STL; glTF / GLB, written as
    panels), and Rhino .3dm."""
    out: list[FormatDescriptor] = []

    for module in (usd, obj, off, ply, trimesh_formats, rhino):
        out.extend(module.formats())
    return out

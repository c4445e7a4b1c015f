"""The core's built-in file formats, as format descriptors."""

from __future__ import annotations

from ..descriptors import FormatDescriptor
from . import obj, off, ply, trimesh_formats, usd


def builtin_formats() -> list[FormatDescriptor]:
    """USD (native), polygon OBJ / OFF / PLY, and trimesh's triangle formats (read only)."""
    out: list[FormatDescriptor] = []

    for module in (usd, obj, off, ply, trimesh_formats):
        out.extend(module.formats())
    return out

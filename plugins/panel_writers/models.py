"""The panels as 3D models: Rhino ``panels.3dm`` and glTF ``panels.glb``.

The same writers as ``polypat convert`` (:mod:`polypat.io.rhino`, :mod:`polypat.io.gltf`) on the
result's mesh, which carries the panel IDs and shape types of the schedule; the schedule's columns
(:func:`.schedule.columns`, in the display units) go with every panel as Rhino user strings and in
the glTF mesh's ``extras``. Colours: ``result.options["color_by"]`` (default the shape type).
"""

from __future__ import annotations

from pathlib import Path

from .schedule import columns


def _options(result) -> dict:
    return {
        "color_by": result.options.get("color_by") or "panel-type",
        "reference": result.reference,
        "fields": columns(result),
    }


def write_3dm(result, folder) -> list[Path]:
    from polypat.io.rhino import write_3dm as write

    path = Path(folder) / "panels.3dm"
    write(path, [result.mesh], **_options(result))
    return [path]


def write_glb(result, folder) -> list[Path]:
    from polypat.io.gltf import write_gltf

    path = Path(folder) / "panels.glb"
    write_gltf(path, [result.mesh], **_options(result))
    return [path]

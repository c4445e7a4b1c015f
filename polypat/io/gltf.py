"""glTF 2.0 / GLB panels through pygltflib: per-panel colours, IDs and fields, visible edges.

Each mesh becomes two nodes of the scene:

``NAME``
    One triangle primitive for all panels. Every panel has its own corners (so its colour does
    not bleed into its neighbours: ``COLOR_0`` is the same on all corners of a panel, the
    renderer's heat map or palette for ``color_by``, in glTF's linear colour space) and its
    triangles are consecutive (ear clipping in the panel's plane, so non-convex panels stay inside
    their outline). No normals are written: glTF viewers then shade each triangle flat, as a
    planar panel should look. The mesh's ``extras["polypat"]`` holds the panel table:
    ``panel_count``, ``color_by``, ``units`` (``"m"``), ``triangle_start`` and ``corner_start``
    (``panel_count + 1`` offsets: panel ``i`` is triangles ``triangle_start[i] ..
    triangle_start[i+1] - 1`` and vertices ``corner_start[i] .. corner_start[i+1] - 1``, its
    corners in order) and ``fields``: one list per field (``panel_id``, ``tile_type``,
    ``panel_type``, ``sides``, ``area``, ``planarity`` in metres, ...). One primitive keeps a
    10,000-panel facade one draw call in every viewer (a node per panel would be 10,000); a
    picked triangle's panel is the last ``i`` with ``triangle_start[i] <= triangle``.
``NAME_edges``
    The mesh's edges, once each, as a ``LINES`` primitive in a dark colour.

glTF is in metres and Y-up: points are scaled by the mesh's ``metersPerUnit`` (none recorded:
taken as metres) and turned from polypat's Z-up, ``(x, y, z) -> (x, z, -y)``; a mesh far from
the origin is stored relative to its node's translation (glTF accessors are float32). Reading a
file written so gives the panels back as polygons (see :mod:`polypat.io.trimesh_formats`).
"""

from __future__ import annotations

import base64
import json
import math

import numpy as np

from ..errors import FormatError
from ..mesh import PolyMesh
from ._common import local_origin, to_y_up
from ._panels import (
    COLOR_BY,
    panel_colors,
    panel_fields,
    srgb_to_linear,
    units_of,
    with_extra_fields,
)
from .atomic import atomic_path

__all__ = ["write_gltf", "EXTRAS_KEY"]

#: the key of polypat's panel table in a mesh's ``extras``
EXTRAS_KEY = "polypat"
#: edge colour (sRGB), the renderer's
_EDGE_RGB = (35, 35, 40)
_FLOAT, _UINT = 5126, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_TRIANGLES, _LINES = 4, 1


class _Buffer:
    """One binary buffer; every array becomes a 4-byte aligned buffer view and an accessor."""

    def __init__(self, gltf):
        self.gltf, self.data = gltf, bytearray()

    def add(self, array: np.ndarray, kind: str, target: int, bounds: bool = False) -> int:
        import pygltflib

        a = np.ascontiguousarray(array, dtype=np.float32 if target == _ARRAY_BUFFER else np.uint32)
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.gltf.bufferViews.append(
            pygltflib.BufferView(
                buffer=0, byteOffset=len(self.data), byteLength=a.nbytes, target=target
            )
        )
        self.data.extend(a.tobytes())
        acc = pygltflib.Accessor(
            bufferView=len(self.gltf.bufferViews) - 1,
            componentType=_FLOAT if a.dtype == np.float32 else _UINT,
            count=len(a),
            type=kind,
        )
        if bounds:
            acc.min = np.asarray(a.reshape(len(a), -1).min(axis=0), dtype=np.float64).tolist()
            acc.max = np.asarray(a.reshape(len(a), -1).max(axis=0), dtype=np.float64).tolist()
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1


def write_gltf(
    path,
    meshes,
    *,
    color_by: str = "planarity",
    reference=None,
    meters_per_unit: float | None = None,
    edges: bool = True,
    fields: dict | None = None,
) -> None:
    """Write ``meshes`` as glTF panels (``.glb`` binary, ``.gltf`` JSON with an embedded buffer), atomically.

    Parameters
    ----------
    path : path-like
    meshes : list of PolyMesh
    color_by : str
        One of :data:`polypat.io._panels.COLOR_BY` (``"closeness"`` needs ``reference``).
    reference : PolyMesh or path, optional
        The reference surface for ``color_by="closeness"``.
    meters_per_unit : float, optional
        The meshes' unit (default: their own ``metersPerUnit``, else metres).
    edges : bool
        Also write the edges as lines.
    fields : dict, optional
        More fields of one mesh's panels in its ``extras``: name -> one value per panel
        (``polypat panels`` passes its schedule's columns).
    """
    import pygltflib  # lazy: 0.2 s of imports that only this writer needs

    if color_by not in COLOR_BY:
        raise FormatError(
            f"unknown color_by {color_by!r}; choose one of {', '.join(COLOR_BY)}", path=path
        )
    target, factors = units_of(meshes, meters_per_unit, path)
    to_m = 1.0 if target is None else target
    gltf = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="polypat"))
    gltf.materials = [
        pygltflib.Material(
            name="panels",
            doubleSided=True,
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=0.8
            ),
        ),
        pygltflib.Material(
            name="panel edges",
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorFactor=[*srgb_to_linear(_EDGE_RGB).tolist(), 1.0],
                metallicFactor=0.0,
                roughnessFactor=1.0,
            ),
        ),
    ]
    if fields and len(meshes) != 1:
        raise FormatError("fields= are the panels of one mesh; got several", path=path)
    buf = _Buffer(gltf)
    roots = []
    for i, (mesh, factor) in enumerate(zip(meshes, factors)):
        if not mesh.n_faces:
            raise FormatError(f"mesh {mesh.name or i!r} has no faces", path=path)
        metres = mesh.with_vertices(mesh.vertices * (factor * to_m))
        name = mesh.name or f"mesh_{i}"
        V = to_y_up(metres.vertices)
        origin = local_origin(V)
        if (
            origin is not None
        ):  # float32 accessors: the node's (double) translation carries the position
            V = V - origin
        translation = None if origin is None else [float(x) for x in origin]
        colors = srgb_to_linear(panel_colors(mesh, color_by, reference=reference, path=path))
        corner_mesh = PolyMesh(
            metres.corner_points,
            face_counts=mesh.face_counts,
            face_indices=np.arange(mesh.n_corners),
        )
        tris, _ = corner_mesh.triangulate("ear")
        ntri = np.maximum(mesh.face_counts - 2, 0)
        table = {
            "panel_count": int(mesh.n_faces),
            "color_by": color_by,
            "units": "m",
            "triangle_start": np.concatenate([[0], np.cumsum(ntri)]).tolist(),
            "corner_start": mesh.face_offsets.tolist(),
            "fields": {
                k: _json_column(v)
                for k, v in with_extra_fields(
                    panel_fields(metres), fields, mesh.n_faces, path
                ).items()
            },
        }
        prim = pygltflib.Primitive(
            attributes=pygltflib.Attributes(
                POSITION=buf.add(V[mesh.face_indices], "VEC3", _ARRAY_BUFFER, bounds=True),
                COLOR_0=buf.add(colors[mesh.corner_face], "VEC3", _ARRAY_BUFFER),
            ),
            indices=buf.add(tris.ravel(), "SCALAR", _ELEMENT_ARRAY_BUFFER),
            material=0,
            mode=_TRIANGLES,
        )
        gltf.meshes.append(pygltflib.Mesh(name=name, primitives=[prim], extras={EXTRAS_KEY: table}))
        gltf.nodes.append(
            pygltflib.Node(name=name, mesh=len(gltf.meshes) - 1, translation=translation)
        )
        roots.append(len(gltf.nodes) - 1)
        if edges and mesh.n_edges:
            lines = pygltflib.Primitive(
                attributes=pygltflib.Attributes(
                    POSITION=buf.add(V, "VEC3", _ARRAY_BUFFER, bounds=True)
                ),
                indices=buf.add(mesh.edges.ravel(), "SCALAR", _ELEMENT_ARRAY_BUFFER),
                material=1,
                mode=_LINES,
            )
            gltf.meshes.append(pygltflib.Mesh(name=f"{name}_edges", primitives=[lines]))
            gltf.nodes.append(
                pygltflib.Node(
                    name=f"{name}_edges", mesh=len(gltf.meshes) - 1, translation=translation
                )
            )
            roots.append(len(gltf.nodes) - 1)
    gltf.scenes = [pygltflib.Scene(nodes=roots)]
    gltf.scene = 0
    data = bytes(buf.data) + b"\0" * (-len(buf.data) % 4)
    gltf.buffers = [pygltflib.Buffer(byteLength=len(data))]
    binary = str(path).lower().endswith(".glb")
    if binary:
        gltf.set_binary_blob(data)
    else:
        gltf.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(
            data
        ).decode("ascii")
    with atomic_path(path) as tmp:
        if binary:
            gltf.save_binary(str(tmp))
        else:
            tmp.write_text(
                json.dumps(json.loads(gltf.to_json()), separators=(",", ":")), encoding="utf-8"
            )


def _json_column(values: np.ndarray) -> list:
    """A field as a JSON list (non-finite floats as null: JSON has no NaN)."""
    a = np.asarray(values)
    if a.dtype.kind == "f":
        return [x if math.isfinite(x) else None for x in a.astype(np.float64).tolist()]
    if a.dtype.kind in "biu":
        return a.tolist()
    return [str(x) for x in a.tolist()]

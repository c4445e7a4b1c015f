"""Triangle formats through trimesh (STL, glTF / GLB): reference surfaces.

Reading uses ``trimesh.load(..., process=False)`` so vertex order and count are
kept (STL, which stores every triangle's corners separately, gets its exactly
coincident vertices merged); a scene (GLB/glTF) gives one mesh per geometry
node with its transform applied. Writing triangulates (fan) every face, so it is meant for handing
reference or result surfaces to tools that only take triangles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from ._common import log
from .atomic import atomic_path

__all__ = ["formats", "read_trimesh", "write_trimesh"]

#: ending -> trimesh file type
_TYPES = {".stl": "stl", ".glb": "glb", ".gltf": "gltf"}


def formats() -> list[FormatDescriptor]:
    return [
        FormatDescriptor(
            name="stl",
            description="STL triangles via trimesh (coincident vertices merged on read); writing triangulates",
            factory=read_trimesh,
            extensions=(".stl",),
            reader=read_trimesh,
            writer=write_trimesh,
            polygons=False,
            multiple=False,
        ),
        FormatDescriptor(
            name="gltf",
            description="glTF / GLB triangle meshes via trimesh, several named meshes; writing triangulates",
            factory=read_trimesh,
            extensions=(".glb", ".gltf"),
            reader=read_trimesh,
            writer=write_trimesh,
            polygons=False,
            multiple=True,
        ),
    ]


def read_trimesh(path) -> list[PolyMesh]:
    """Read every triangle mesh in ``path`` with trimesh (no processing, no merging)."""
    import trimesh

    p = Path(path)
    try:
        loaded = trimesh.load(str(p), process=False, file_type=_TYPES.get(p.suffix.lower()))
    except ImportError:
        # trimesh reaches for optional modules (e.g. charset_normalizer) only when it cannot parse
        # the bytes as the format: the file is not what its ending says
        kind = _TYPES.get(p.suffix.lower(), p.suffix.lstrip(".")).upper()
        raise FormatError(f"not a readable {kind} file", path=path) from None
    except Exception as exc:  # trimesh raises many kinds of errors for bad files
        raise FormatError(f"cannot read with trimesh: {type(exc).__name__}: {_short(exc)}", path=path) from None
    if isinstance(loaded, trimesh.Scene):
        out = []
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            geom = loaded.geometry[geom_name]
            if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
                continue
            V = trimesh.transformations.transform_points(np.asarray(geom.vertices, np.float64), transform)
            F = np.asarray(geom.faces, np.int64)
            if np.linalg.det(np.asarray(transform)[:3, :3]) < 0:
                F = F[:, ::-1]
            out.append(PolyMesh(V, F, name=str(node)))
        return out
    if not isinstance(loaded, trimesh.Trimesh):
        raise FormatError(f"holds no triangle mesh (trimesh gave {type(loaded).__name__})", path=path)
    if len(loaded.faces) == 0:
        return []
    V = np.asarray(loaded.vertices, np.float64)
    F = np.asarray(loaded.faces, np.int64)
    if _TYPES.get(p.suffix.lower()) == "stl":  # STL stores each triangle's corners separately
        V, inverse = np.unique(V, axis=0, return_inverse=True)
        F = inverse.reshape(-1)[F]
    return [PolyMesh(V, F, name=p.stem)]


def write_trimesh(path, meshes, **options) -> None:
    """Write ``meshes`` (fan-triangulated) with trimesh; several meshes become a scene (GLB/glTF)."""
    import trimesh

    p = Path(path)
    ftype = _TYPES[p.suffix.lower()]
    if options:
        raise FormatError(f"unknown option(s): {', '.join(options)}", path=path)
    if len(meshes) > 1 and ftype == "stl":
        raise FormatError("STL holds one mesh per file", path=path)
    if any(not m.is_uniform or (m.n_faces and m.face_counts[0] != 3) for m in meshes):
        log.warning("%s: %s holds triangles only; polygons were triangulated", path, ftype.upper())
    tms = [m.to_trimesh() for m in meshes]
    if ftype == "stl":
        data = tms[0].export(file_type="stl")
    else:
        scene = trimesh.Scene()
        for i, (m, t) in enumerate(zip(meshes, tms)):
            name = m.name or f"mesh_{i}"
            scene.add_geometry(t, node_name=name, geom_name=name)
        if ftype == "gltf":
            files = trimesh.exchange.gltf.export_gltf(scene, embed_buffers=True)
            data = files["model.gltf"]
        else:
            data = scene.export(file_type="glb")
    with atomic_path(path) as tmp:
        tmp.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))


def _short(exc) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else "")[:160]

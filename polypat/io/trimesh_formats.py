"""Triangle formats through trimesh (STL, glTF / GLB): reference surfaces.

Reading uses ``trimesh.load(..., process=False)`` so vertex order and count are
kept (STL, which stores every triangle's corners separately, gets its exactly
coincident vertices merged); a scene (GLB/glTF) gives one mesh per geometry
node with its transform applied. Writing triangulates (fan) every face, so it is meant for handing
reference or result surfaces to tools that only take triangles.

glTF is Y-up by its specification (as every glTF exporter writes it: Blender, Rhino, three.js):
reading rotates it to polypat's Z-up, ``(x, y, z) -> (x, -z, y)``, and writing rotates back. glTF
and binary STL store float32 coordinates; a glTF mesh far from the origin is written relative to
its own node translation (JSON doubles), so a georeferenced mesh keeps its digits. STL has no
such place: writing one warns when float32 moves a vertex by more than 1e-4 mean edge lengths,
and reading one (or a glTF mesh) warns when float32 steps at its coordinates exceed 1e-3 of them.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from ._common import check_text_file, from_y_up, local_origin, log, to_y_up, warn_float32_read
from .atomic import atomic_path
from ._panels import panels_mesh
from .gltf import EXTRAS_KEY, write_gltf

__all__ = ["formats", "read_trimesh", "write_trimesh"]

#: ending -> trimesh file type
_TYPES = {".stl": "stl", ".glb": "glb", ".gltf": "gltf"}
#: float32 rounding (in mean edge lengths) above which writing STL warns
_STL_ROUNDING = 1e-4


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
            description="glTF / GLB: reads triangle meshes via trimesh; writes panels (pygltflib) with per-panel "
            "colours, IDs and fields in extras, and edges as lines",
            factory=read_trimesh,
            extensions=(".glb", ".gltf"),
            reader=read_trimesh,
            writer=write_gltf,
            polygons=False,
            multiple=True,
            records_up_axis=True,
        ),
    ]


def read_trimesh(path) -> list[PolyMesh]:
    """Read every triangle mesh in ``path`` with trimesh (no processing, no merging)."""
    import trimesh  # lazy: trimesh: start-up cost

    p = Path(path)
    _check_size(p)
    try:
        loaded = trimesh.load(str(p), process=False, file_type=_TYPES.get(p.suffix.lower()))
    except ImportError:
        # trimesh reaches for optional modules (e.g. charset_normalizer) only when it cannot parse
        # the bytes as the format: the file is not what its ending says
        kind = _TYPES.get(p.suffix.lower(), p.suffix.lstrip(".")).upper()
        raise FormatError(f"not a readable {kind} file", path=path) from None
    except Exception as exc:  # trimesh raises many kinds of errors for bad files
        raise FormatError(
            f"cannot read with trimesh: {type(exc).__name__}: {_short(exc)}", path=path
        ) from None
    ftype = _TYPES.get(p.suffix.lower())
    if isinstance(loaded, trimesh.Scene):
        out = []
        for node in loaded.graph.nodes_geometry:
            transform, geom_name = loaded.graph[node]
            geom = loaded.geometry[geom_name]
            if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
                continue
            F = np.asarray(geom.faces, np.int64)
            warn_float32_read(path, "glTF", np.asarray(geom.vertices, np.float64), F[:, :2])
            V = trimesh.transformations.transform_points(
                np.asarray(geom.vertices, np.float64), transform
            )
            if np.linalg.det(np.asarray(transform)[:3, :3]) < 0:
                F = F[:, ::-1]
            mesh = _from_file(V, F, str(node), ftype)
            panels = geom.metadata.get(EXTRAS_KEY)
            out.append(_polypat_panels(mesh, panels) if isinstance(panels, dict) else mesh)
        return out
    if not isinstance(loaded, trimesh.Trimesh):
        raise FormatError(
            f"holds no triangle mesh (trimesh gave {type(loaded).__name__})", path=path
        )
    if len(loaded.faces) == 0:
        return []
    V = np.asarray(loaded.vertices, np.float64)
    F = np.asarray(loaded.faces, np.int64)
    if ftype == "stl":  # STL stores each triangle's corners separately, in float32
        warn_float32_read(path, "STL", V, F[:, :2])
        V, inverse = np.unique(V, axis=0, return_inverse=True)
        F = inverse.reshape(-1)[F]
    return [_from_file(V, F, p.stem, ftype)]


def _check_size(p: Path) -> None:
    """Before trimesh reads the file whole: a binary STL or GLB must be as long as its header says,
    and an ascii STL or a glTF (text) must hold no NUL byte."""
    size = p.stat().st_size
    with open(p, "rb") as fh:
        head = fh.read(84)
    kind = _TYPES.get(p.suffix.lower())
    if kind == "glb" and head[:4] == b"glTF" and len(head) >= 12:
        length = struct.unpack("<I", head[8:12])[0]
        if length != size:
            raise FormatError(f"GLB header says {length} bytes, the file has {size}", path=p)
    elif (
        kind == "stl" and len(head) == 84 and size == 84 + 50 * struct.unpack("<I", head[80:84])[0]
    ):
        return  # binary STL of the announced triangle count
    elif kind == "stl" and not head.lstrip().startswith(b"solid"):
        n = struct.unpack("<I", head[80:84])[0] if len(head) == 84 else 0
        raise FormatError(
            f"binary STL announces {n} triangles ({84 + 50 * n} bytes), the file has {size}", path=p
        )
    elif kind in ("stl", "gltf"):
        check_text_file(p, "ascii STL" if kind == "stl" else "glTF")


def _from_file(V: np.ndarray, F: np.ndarray, name: str, ftype) -> PolyMesh:
    """A mesh read from a file: glTF's Y-up turned to Z-up (``metadata['source_up_axis'] = 'Y'``)."""
    if ftype in ("glb", "gltf"):
        mesh = PolyMesh(from_y_up(V), F, name=name)
        mesh.metadata["source_up_axis"] = "Y"
        return mesh
    return PolyMesh(V, F, name=name)


def _polypat_panels(soup: PolyMesh, table: dict) -> PolyMesh:
    """The panels of a glTF mesh written by polypat (:mod:`polypat.io.gltf`) back as polygons: each
    panel's corners are consecutive vertices (``corner_start``); the file is in metres."""
    start = np.asarray(table.get("corner_start", ()), dtype=np.int64)
    if (
        start.ndim != 1
        or len(start) < 2
        or start[0] != 0
        or start[-1] != soup.n_vertices
        or np.any(np.diff(start) < 3)
    ):
        return soup  # not a table that fits these vertices: keep the triangles
    fields = table.get("fields") if isinstance(table.get("fields"), dict) else {}
    return panels_mesh(
        soup.vertices,
        np.diff(start),
        fields,
        name=soup.name,
        metadata={**soup.metadata, "meters_per_unit": 1.0},
    )


def write_trimesh(path, meshes, **options) -> None:
    """Write ``meshes`` (fan-triangulated) with trimesh; several meshes become a scene (GLB/glTF)."""
    import trimesh  # lazy: trimesh: start-up cost

    p = Path(path)
    ftype = _TYPES[p.suffix.lower()]
    if options:
        raise FormatError(f"unknown option(s): {', '.join(options)}", path=path)
    if len(meshes) > 1 and ftype == "stl":
        raise FormatError("STL holds one mesh per file", path=path)
    if any(not m.is_uniform or (m.n_faces and m.face_counts[0] != 3) for m in meshes):
        log.warning("%s: %s holds triangles only; polygons were triangulated", path, ftype.upper())
    if ftype == "stl":
        _warn_float32(path, meshes[0])
        data = meshes[0].to_trimesh().export(file_type="stl")
    else:
        scene = trimesh.Scene()
        for i, m in enumerate(meshes):
            name = m.name or f"mesh_{i}"
            V = to_y_up(m.vertices)
            origin = local_origin(V)
            transform = np.eye(4)
            if (
                origin is not None
            ):  # float32 accessors: the node's (double) translation carries the position
                V = V - origin
                transform[:3, 3] = origin
            t = m.with_vertices(V).to_trimesh()
            scene.add_geometry(t, node_name=name, geom_name=name, transform=transform)
        if ftype == "gltf":
            files = trimesh.exchange.gltf.export_gltf(scene, embed_buffers=True)
            data = files["model.gltf"]
        else:
            data = scene.export(file_type="glb")
    with atomic_path(path) as tmp:
        tmp.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))


def _warn_float32(path, mesh: PolyMesh) -> None:
    """Warn when storing ``mesh`` in float32 moves a vertex by more than ``_STL_ROUNDING`` mean edges."""
    V, edge = mesh.vertices, mesh.mean_edge_length
    if edge <= 0:
        return
    moved = float(np.abs(V.astype(np.float32).astype(np.float64) - V).max())
    if moved > _STL_ROUNDING * edge:
        log.warning(
            "%s: STL stores float32: at these coordinates vertices move by up to %.3g (%.2g mean "
            "edges); write OBJ, PLY, glTF or USD, or move the mesh near the origin",
            path,
            moved,
            moved / edge,
        )


def _short(exc) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else "")[:160]

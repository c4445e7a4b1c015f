"""USD (``.usda``, ``.usdc``, ``.usd``): polypat's native format.

Writing
-------
One stage, ``upAxis`` (Z, or Y for meshes read from a Y-up stage: their points
are rotated back), ``metersPerUnit`` and ``defaultPrim`` authored, a
root ``Xform`` (default ``/World``) and one ``UsdGeom.Mesh`` per
:class:`~polypat.mesh.PolyMesh` named after ``mesh.name``:

* ``points`` (float32, as USD requires) plus ``polypat:points`` (``double3[]``,
  the exact float64 coordinates; preferred on read), ``faceVertexCounts``,
  ``faceVertexIndices``, ``subdivisionScheme = "none"``,
  ``orientation = "rightHanded"``, ``extent``;
* ``vertex_data`` -> ``vertex`` primvars, ``face_data`` -> ``uniform``
  primvars, ``corner_data`` -> ``faceVarying`` primvars (numeric arrays of any
  shape, bool and string arrays; a key such as ``polypat:planarity`` becomes
  ``primvars:polypat:planarity``);
* ``face_data["polypat:tile_type"]`` (strings) -> also one ``UsdGeom.Subset``
  per tile type in the family ``polypat:tileType`` (a partition of the faces;
  read back when a file has the subsets but not the primvar);
* ``metadata`` (JSON-serializable) -> the string attribute ``polypat:metadata``
  (JSON). If it has ``"pattern"``, ``PolypatPatternAPI`` is applied
  (``pattern`` a name or a dict with ``name``/``base_kind``/``operator``/
  ``provenance``; top-level ``base_kind``, ``operator``, ``provenance`` keys
  are used too; the provenance goes to ``polypat:pattern:provenance`` only). If
  it has ``"symmetry"`` (a dict with any of ``kinds``, ``centers``,
  ``center_kinds``, ``pairs``, ``pair_centers``, ``strip_ids``),
  ``PolypatSymmetryAPI`` is applied and those arrays are written as its typed
  attributes. Every attribute an applied API declares is authored (``uniform``
  but the centers; an empty ``stripIds``: no strip decomposition). The centers
  are computed from ``metadata["symmetry"]["center_elements"]`` and the points
  being written where those elements fit the mesh (else the given ``centers``
  are written), in the prim's space like ``points``; they are read back in
  world space.

Reading
-------
Every ``UsdGeom.Mesh`` of the stage (meshes under the default prim first),
world transforms baked in, Y-up stages rotated to Z-up, left-handed meshes
re-oriented. ``mesh.name`` is the prim name, ``metadata["prim_path"]`` its path,
``metadata["meters_per_unit"]`` the stage's unit (``units=`` converts),
``metadata["source_up_axis"]`` its ``upAxis`` (``"Z"`` or ``"Y"``; a Y-up mesh
is written back Y-up, in USD and in the formats that carry no up axis).
Faces listed in ``holeIndices`` are no panels: they are dropped with their
``uniform`` / ``faceVarying`` values and kept in ``metadata["usd_holes"]``
(vertex count, their counts and indices); a mesh with the same vertex count
(e.g. optimized) gets them back on write, after its own faces, as
``holeIndices`` (their primvar values zero, the tile subsets then
``nonOverlapping``).
Primvars with a role type name (``texCoord2f[] st``, ``point3f[]``,
``color3f[]``) or indices are read as plain (expanded) arrays;
``metadata["usd_primvars"]`` records the type name and indexing, and the writer
uses them again (the indices recomputed from the values).
Files open in plain USD without polypat's schema; they also read back here
without it (the authored ``polypat:*`` values are used directly).
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .._centers import center_points
from .._version import __version__
from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from . import usd_schema
from ._common import check_text_file, from_y_up, local_origin, to_y_up
from .atomic import atomic_path
from .frame import FRAME_KEYS, UNITS, frame_metadata

__all__ = [
    "formats",
    "read_usd",
    "write_usd",
    "open_stage",
    "confined",
    "usd_diagnostics",
    "UNITS",
    "FRAME_KEYS",
    "frame_metadata",
    "TILE_TYPE_KEY",
    "TILE_FAMILY",
]

log = logging.getLogger(__name__)

#: face attribute written as UsdGeom.Subset family (one subset per tile type)
TILE_TYPE_KEY = "polypat:tile_type"
TILE_FAMILY = "polypat:tileType"
#: metadata keys set by the reader (never written back as metadata)
_READER_KEYS = (
    "prim_path",
    "meters_per_unit",
    "source_up_axis",
    "usd_holes",
    "usd_primvars",
    "usd_units_fallback",
    "usd_subdivision",
)

_SYMMETRY_ATTRS = {  # metadata['symmetry'] key -> (attribute, value type name, columns, dtype)
    "kinds": ("polypat:symmetry:kinds", "TokenArray", 1, str),
    "centers": ("polypat:symmetry:centers", "Double3Array", 3, np.float64),
    "center_kinds": ("polypat:symmetry:centerKinds", "IntArray", 1, np.int64),
    "pairs": ("polypat:symmetry:pairs", "Int2Array", 2, np.int64),
    "pair_centers": ("polypat:symmetry:pairCenters", "IntArray", 1, np.int64),
    "strip_ids": ("polypat:symmetry:stripIds", "IntArray", 1, np.int64),
}
_PATTERN_ATTRS = {  # metadata key -> attribute
    "pattern": "polypat:pattern:name",
    "base_kind": "polypat:pattern:baseKind",
    "operator": "polypat:pattern:operator",
    "provenance": "polypat:pattern:provenance",
}
_BASE_KINDS = ("tri", "quad", "hex", "mixed", "unknown")


def formats() -> list[FormatDescriptor]:
    """The USD format descriptor."""
    return [
        FormatDescriptor(
            name="usd",
            description="Universal Scene Description (native): n-gons, primvars, several meshes, schema",
            factory=read_usd,
            extensions=(".usda", ".usdc", ".usd"),
            reader=read_usd,
            writer=write_usd,
            polygons=True,
            multiple=True,
            records_up_axis=True,
            attributes=True,
            metadata=True,
            rewrite_losses=_rewrite_losses,
        ),
        FormatDescriptor(  # a delivery package: read as any stage (USD opens the zip itself)
            name="usdz",
            description="USD package (read only): the stage inside, as .usd",
            factory=read_usd,
            extensions=(".usdz",),
            reader=read_usd,
            writer=None,
            polygons=True,
            multiple=True,
            records_up_axis=True,
            attributes=True,
            metadata=True,
        ),
    ]


# --------------------------------------------------------------------- helpers
def _pxr():
    from pxr import Gf, Sdf, Tf, Usd, UsdGeom, Vt  # lazy: pxr is slow to import

    return Gf, Sdf, Tf, Usd, UsdGeom, Vt


def _unit_scale(units) -> float:
    """meters per unit for a name or number."""
    if isinstance(units, str):
        try:
            return UNITS[units.strip().lower()]
        except KeyError:
            raise FormatError(f"unknown unit {units!r}; known: {', '.join(UNITS)}") from None
    value = float(units)
    if not math.isfinite(value) or value <= 0:
        raise FormatError(f"units must be a positive number of meters, got {units!r}")
    return value


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, (set, tuple)):
        return list(o)
    raise TypeError(f"{type(o).__name__} is not JSON-serializable")


def _valid_name(Tf, name: str, used: set[str], default: str) -> str:
    base = Tf.MakeValidIdentifier(name) if name else default
    out, k = base, 1
    while out in used:
        out = f"{base}_{k}"
        k += 1
    used.add(out)
    return out


def _value_type(Sdf, key: str, arr: np.ndarray):
    """(Sdf value type name, Vt-ready array, element size) for a numpy attribute array."""
    n = arr.shape[0]
    if arr.dtype.kind in "USO":
        if arr.ndim != 1:
            raise FormatError(f"string attribute {key!r} must be one-dimensional")
        return Sdf.ValueTypeNames.StringArray, [str(s) for s in arr], 1
    cols = int(np.prod(arr.shape[1:])) if arr.ndim > 1 else 1
    flat2 = arr.reshape(n, cols)
    T = Sdf.ValueTypeNames
    if key == "displayColor" and cols == 3:
        return T.Color3fArray, flat2.astype(np.float32), 1
    if key == "displayOpacity" and cols == 1:
        return T.FloatArray, flat2[:, 0].astype(np.float32), 1
    if arr.dtype.kind == "b":
        return T.BoolArray, arr.ravel().astype(bool), cols
    if arr.dtype.kind in "iu":
        # USD's unsigned arrays have no tuple types: element size instead
        unsigned = {
            np.dtype(np.uint8): T.UCharArray,
            np.dtype(np.uint32): T.UIntArray,
            np.dtype(np.uint64): T.UInt64Array,
        }.get(arr.dtype)
        if unsigned is not None:
            return unsigned, arr.ravel(), cols
        big = arr.size and (
            arr.max() > np.iinfo(np.int32).max or arr.min() < np.iinfo(np.int32).min
        )
        if big:
            return T.Int64Array, arr.ravel().astype(np.int64), cols
        table = {1: T.IntArray, 2: T.Int2Array, 3: T.Int3Array, 4: T.Int4Array}
        if cols in table:
            return table[cols], (flat2[:, 0] if cols == 1 else flat2).astype(np.int32), 1
        return T.IntArray, arr.ravel().astype(np.int32), cols
    if arr.dtype.kind == "f":
        single = arr.dtype.itemsize <= 4
        table = (
            {1: T.FloatArray, 2: T.Float2Array, 3: T.Float3Array, 4: T.Float4Array}
            if single
            else {1: T.DoubleArray, 2: T.Double2Array, 3: T.Double3Array, 4: T.Double4Array}
        )
        dtype = np.float32 if single else np.float64
        if cols in table:
            return table[cols], (flat2[:, 0] if cols == 1 else flat2).astype(dtype), 1
        return table[1], arr.ravel().astype(dtype), cols
    raise FormatError(f"attribute {key!r} of dtype {arr.dtype} cannot be stored in USD")


def _dtype_to_record(arr: np.ndarray) -> str | None:
    """The numpy dtype to keep in the primvar's customData (``polypat:dtype``) when the reader
    would not restore it from the USD type alone (it reads every integer array as int64):
    int8 / int16 / uint16 tags (no USD type), uint8 / int32 / uint32 / uint64, float16."""
    if (arr.dtype.kind in "iu" and arr.dtype != np.int64) or arr.dtype == np.float16:
        return arr.dtype.name
    return None


def _restore_dtype(arr: np.ndarray, recorded) -> np.ndarray:
    """``arr`` cast back to the recorded numeric dtype (an unknown record is ignored)."""
    try:
        dtype = np.dtype(str(recorded))
    except TypeError:
        return arr
    return arr.astype(dtype) if dtype.kind in "iuf" and arr.dtype.kind in "iuf" else arr


def _to_vt(Vt, Sdf, type_name, values):
    """Convert a numpy array / list to the Vt array type of ``type_name``."""
    vt_type = type_name.type.pythonClass
    if isinstance(values, list):
        return vt_type(values)
    return vt_type.FromNumpy(np.ascontiguousarray(values))


def _vt_to_numpy(value) -> np.ndarray:
    """A Vt array as numpy (strings/tokens as a str array, ints as int64)."""
    if value is None:
        return np.zeros(0)
    if type(value).__name__ in ("StringArray", "TokenArray"):
        return np.asarray([str(s) for s in value], dtype=str)
    arr = np.asarray(value)
    if arr.dtype.kind in "iu":
        arr = arr.astype(np.int64)
    elif arr.dtype == np.float16:
        arr = arr.astype(np.float32)
    return arr


# ----------------------------------------------------------------------- write
def write_usd(
    path,
    meshes,
    *,
    meters_per_unit=None,
    up_axis: str | None = None,
    root: str = "World",
    double_points: bool = True,
    history=None,
) -> None:
    """Write ``meshes`` to a USD stage at ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        ``.usda`` (text), ``.usdc`` or ``.usd`` (binary crate).
    meshes : list of PolyMesh
    meters_per_unit : float or str, optional
        The stage unit; default: the meshes' ``metadata["meters_per_unit"]``
        if they agree, else 1.0 (meters). Names such as ``"cm"`` work too.
    up_axis : {"Z", "Y"}, optional
        The stage's ``upAxis``: Z (polypat's convention) or Y (points are rotated
        on write); default: the up axis of the stage the meshes were read from
        (``metadata["source_up_axis"]``, set for Y-up stages) if they agree, else Z.
    root : str
        Name of the root Xform, the stage's default prim.
    double_points : bool
        Also store the float64 coordinates as ``polypat:points``.
    history : sequence of (n, 3) arrays, or mapping of mesh name to such sequences, optional
        Earlier vertex positions (an optimization run), written as time samples
        0, 1, ... of ``points`` (and ``extent``, ``polypat:points``) so a USD
        viewer plays the run back; the default value stays the mesh itself. A
        plain sequence applies to the first mesh.
    """
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    if meters_per_unit is None:
        units = {m.metadata.get("meters_per_unit") for m in meshes} - {None}
        meters_per_unit = units.pop() if len(units) == 1 else 1.0
        if (
            len(units) > 0
        ):  # meshes from stages in other units: each converted to metres (were written as is)
            meshes = [
                m.with_vertices(m.vertices * float(m.metadata["meters_per_unit"]))
                if m.metadata.get("meters_per_unit") not in (None, 1.0)
                else m
                for m in meshes
            ]
    mpu = _unit_scale(meters_per_unit)
    if up_axis is None:
        axes = {str(m.metadata.get("source_up_axis", "Z")).upper() for m in meshes}
        up_axis = axes.pop() if len(axes) == 1 else "Z"
    up = str(up_axis).upper()
    if up not in ("Z", "Y"):
        raise FormatError(f"up_axis must be 'Z' or 'Y', got {up_axis!r}")
    schema_ok = usd_schema.verify()

    stage = Usd.Stage.CreateInMemory(f"polypat{Path(path).suffix or '.usda'}")
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up == "Z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    root_name = Tf.MakeValidIdentifier(root or "World")
    root_prim = UsdGeom.Xform.Define(stage, f"/{root_name}").GetPrim()
    stage.SetDefaultPrim(root_prim)
    stage.GetRootLayer().documentation = f"written by polypat {__version__}"

    if history is not None and not isinstance(history, dict):
        history = {id(meshes[0]): history}
    used: set[str] = set()
    n_samples = 0
    for mesh in meshes:
        name = _valid_name(Tf, mesh.name or "", used, "mesh")
        um = _write_mesh(stage, f"/{root_name}/{name}", mesh, up == "Y", double_points, schema_ok)
        frames = None if history is None else history.get(id(mesh), history.get(mesh.name))
        if frames is not None:
            n_samples = max(n_samples, _write_history(um, mesh, frames, up == "Y", double_points))
    if n_samples:
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(n_samples - 1)

    with atomic_path(path) as tmp:
        if not stage.GetRootLayer().Export(str(tmp)):
            raise FormatError("USD export failed", path=path)


def _set_points(um, V: np.ndarray, double_points: bool, time=None) -> None:
    """Author points, extent and the float64 copy (at a time code, or the default value)."""
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    t = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    P32 = np.ascontiguousarray(V, dtype=np.float32)
    um.CreatePointsAttr().Set(Vt.Vec3fArray.FromNumpy(P32), t)
    if len(P32):
        lo, hi = P32.min(axis=0), P32.max(axis=0)
        um.CreateExtentAttr().Set(
            Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]), t
        )
    if double_points:
        attr = um.GetPrim().CreateAttribute(
            "polypat:points", Sdf.ValueTypeNames.Double3Array, custom=True
        )
        attr.Set(Vt.Vec3dArray.FromNumpy(np.ascontiguousarray(V, dtype=np.float64)), t)


def _write_history(um, mesh: PolyMesh, frames, y_up: bool, double_points: bool) -> int:
    frames = [np.asarray(f, dtype=np.float64) for f in frames]
    for k, V in enumerate(frames):
        if V.shape != mesh.vertices.shape or not np.all(np.isfinite(V)):
            raise FormatError(
                f"history frame {k} of mesh {mesh.name!r} must be finite with shape "
                f"{mesh.vertices.shape}, got {V.shape}"
            )
        V = to_y_up(V) if y_up else V
        ops = um.GetOrderedXformOps()  # the mesh's local origin, if _write_mesh gave it one
        _set_points(um, V - np.array(ops[0].Get()) if ops else V, double_points, time=k)
    return len(frames)


def _write_mesh(
    stage, prim_path: str, mesh: PolyMesh, y_up: bool, double_points: bool, schema_ok: bool
):
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    V = to_y_up(mesh.vertices) if y_up else mesh.vertices
    if not np.all(np.isfinite(V)):
        raise FormatError(f"mesh {mesh.name or prim_path!r} has non-finite coordinates")
    um = UsdGeom.Mesh.Define(stage, prim_path)
    prim = um.GetPrim()
    if mesh.name and mesh.name != prim.GetName():  # the prim name had to be made a valid identifier
        prim.SetCustomDataByKey("polypat:name", str(mesh.name))
    offset = local_origin(V)
    if offset is not None:
        # points are float32: far from the origin they lose digits (1e5 m away, planarity read back
        # 5e-3 instead of 4e-4; 1e7 m, a vertex off by 1 m). The mesh's own translate (double)
        # carries the position, points are relative to it.
        um.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, offset)))
        V = V - offset
    _set_points(um, V, double_points)
    counts, indices = mesh.face_counts, mesh.face_indices
    face_data, corner_data = mesh.face_data, mesh.corner_data
    hole_counts, hole_indices = _holes_to_write(mesh)
    if len(hole_counts):  # the hole faces read from USD go back, after the panels, as holeIndices
        counts, indices = (
            np.concatenate([counts, hole_counts]),
            np.concatenate([indices, hole_indices]),
        )
        face_data, corner_data = (
            _padded(face_data, len(hole_counts)),
            _padded(corner_data, len(hole_indices)),
        )
        um.CreateHoleIndicesAttr().Set(
            Vt.IntArray.FromNumpy(np.arange(mesh.n_faces, len(counts), dtype=np.int32))
        )
    um.CreateFaceVertexCountsAttr().Set(Vt.IntArray.FromNumpy(counts.astype(np.int32)))
    um.CreateFaceVertexIndicesAttr().Set(Vt.IntArray.FromNumpy(indices.astype(np.int32)))
    um.CreateSubdivisionSchemeAttr().Set(UsdGeom.Tokens.none)
    um.CreateOrientationAttr().Set(UsdGeom.Tokens.rightHanded)

    pv_api = UsdGeom.PrimvarsAPI(prim)
    used: set[str] = set()
    tile = mesh.face_data.get(TILE_TYPE_KEY)
    if tile is not None and tile.dtype.kind in "USO" and tile.ndim == 1:
        # the uniform primvar (below) for viewers and scripts, subsets for material binding / selection;
        # hole faces are in none of them
        _write_tile_subsets(
            stage,
            um,
            np.asarray(tile, dtype=str),
            UsdGeom.Tokens.nonOverlapping if len(hole_counts) else UsdGeom.Tokens.partition,
        )
    records = mesh.metadata.get("usd_primvars")
    records = records if isinstance(records, dict) else {}
    for data, interp, kind in (
        (mesh.vertex_data, UsdGeom.Tokens.vertex, "vertex"),
        (face_data, UsdGeom.Tokens.uniform, "face"),
        (corner_data, UsdGeom.Tokens.faceVarying, "corner"),
    ):
        for key, arr in data.items():
            arr = np.asarray(arr)
            type_name, values, elem = _value_type(Sdf, key, arr)
            record = records.get(f"{kind}:{key}") or {}
            read_type = Sdf.ValueTypeNames.Find(str(record.get("type", "")))
            if (
                read_type and read_type.type == type_name.type
            ):  # the same values: keep the role name
                type_name = read_type
            pv_name = _primvar_name(Sdf, Tf, key, used, str(interp))
            pv = pv_api.CreatePrimvar(pv_name, type_name, interp, elem if elem > 1 else -1)
            if record.get("indexed") and not isinstance(values, list) and len(values) and elem == 1:
                values, indices = _indexed(values)
                pv.SetIndices(Vt.IntArray.FromNumpy(indices.reshape(-1).astype(np.int32)))
            pv.Set(_to_vt(Vt, Sdf, type_name, values))
            attr = pv.GetAttr()
            if pv_name != key:
                attr.SetCustomDataByKey("polypat:name", key)
            if arr.ndim > 2:
                attr.SetCustomDataByKey(
                    "polypat:shape", Vt.IntArray([int(s) for s in arr.shape[1:]])
                )
            dtype = _dtype_to_record(arr)
            if dtype is not None:
                attr.SetCustomDataByKey("polypat:dtype", dtype)

    md = {k: v for k, v in mesh.metadata.items() if k not in _READER_KEYS}
    sym = md.pop("symmetry", None)
    if isinstance(sym, dict):
        local = lambda P: (to_y_up(P) if y_up else P) - (0.0 if offset is None else offset)  # noqa: E731
        rest = _write_symmetry(prim, sym, schema_ok, mesh, local)
        if rest:
            md["symmetry"] = rest
    elif sym is not None:
        md["symmetry"] = sym
    if "pattern" in md:
        _write_pattern(prim, md, schema_ok)
        md.pop("provenance", None)  # in polypat:pattern:provenance
    if md:
        try:
            text = json.dumps(md, default=_json_default, sort_keys=True)  # NaN kept as NaN
        except (TypeError, ValueError) as exc:
            raise FormatError(
                f"metadata of mesh {mesh.name or prim_path!r} is not JSON-serializable: {exc}"
            )
        prim.CreateAttribute("polypat:metadata", Sdf.ValueTypeNames.String, custom=True).Set(text)
    return um


def _indexed(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``values`` in order of first appearance, and each row's index into them."""
    unique, first, inverse = np.unique(values, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return unique[order], rank[inverse.reshape(-1)]


def _holes_to_write(mesh: PolyMesh) -> tuple[np.ndarray, np.ndarray]:
    """(face counts, face indices) of the hole faces recorded on read (``metadata["usd_holes"]``),
    empty when there are none or the mesh no longer has the vertices they were recorded on."""
    holes = mesh.metadata.get("usd_holes")
    empty = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if not isinstance(holes, dict):
        return empty
    counts = np.asarray(holes.get("face_counts", []), dtype=np.int64)
    indices = np.asarray(holes.get("face_indices", []), dtype=np.int64)
    if holes.get("n_vertices") != mesh.n_vertices or counts.sum() != len(indices):
        log.warning(
            "mesh %s: its %d USD hole faces were recorded on other vertices; not written",
            mesh.name,
            len(counts),
        )
        return empty
    return counts, indices


def _padded(data: dict, k: int) -> dict:
    """Per-face or per-corner arrays with ``k`` more rows of zeros (empty strings, False)."""
    return {
        key: np.concatenate(
            [np.asarray(a), np.zeros((k, *np.shape(a)[1:]), dtype=np.asarray(a).dtype)]
        )
        for key, a in data.items()
    }


#: face attributes written under a primvar name of their own (camelCase, as polypat's schema spells them)
PRIMVAR_NAMES = {"polypat:panel_id": "polypat:panelId", "polypat:panel_type": "polypat:panelType"}
_PRIMVAR_KEYS = {v: k for k, v in PRIMVAR_NAMES.items()}


def _primvar_name(Sdf, Tf, key: str, used: set[str], interp: str) -> str:
    name = PRIMVAR_NAMES.get(key, key)
    if not Sdf.Path.IsValidNamespacedIdentifier(name) or name.startswith("primvars:"):
        parts = [Tf.MakeValidIdentifier(p) for p in key.split(":") if p] or ["attr"]
        name = ":".join(parts)
    if name in used:
        name = f"{name}_{interp}"
    k = 1
    base = name
    while name in used:
        name = f"{base}{k}"
        k += 1
    used.add(name)
    return name


def _write_tile_subsets(stage, um, tile: np.ndarray, family_type) -> None:
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    values, inverse = np.unique(tile, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(len(values) + 1))
    used: set[str] = set()
    for i, value in enumerate(values):
        faces = np.sort(order[bounds[i] : bounds[i + 1]]).astype(np.int32)
        name = _valid_name(Tf, f"tile_{value}", used, "tile")
        subset = UsdGeom.Subset.CreateGeomSubset(
            um,
            name,
            UsdGeom.Tokens.face,
            Vt.IntArray.FromNumpy(faces),
            TILE_FAMILY,
            family_type,
        )
        subset.GetPrim().CreateAttribute(
            "polypat:tileType", Sdf.ValueTypeNames.String, custom=True
        ).Set(str(value))


def _apply(prim, schema: str, schema_ok: bool) -> None:
    if schema_ok:
        prim.ApplyAPI(schema)
    else:
        prim.AddAppliedSchema(schema)


def _write_pattern(prim, md: dict, schema_ok: bool) -> None:
    from pxr import Sdf  # lazy: pxr is slow to import

    pattern = md.get("pattern")
    fields = dict(pattern) if isinstance(pattern, dict) else {"name": pattern}
    for key in ("base_kind", "operator", "provenance"):
        if key not in fields and key in md:
            fields[key] = md[key]
    _apply(prim, "PolypatPatternAPI", schema_ok)
    T = Sdf.ValueTypeNames
    kind = str(fields.get("base_kind") or "unknown")
    prov = fields.get("provenance")
    if prov is None:  # a pattern made elsewhere: what is known of how it was made
        prov = {
            k: fields[k] for k in ("name", "operator", "base_kind") if fields.get(k) is not None
        }
    values = {  # every attribute the schema declares, authored (uniform: one value per prim)
        "polypat:pattern:name": (T.String, str(fields.get("name") or "")),
        "polypat:pattern:baseKind": (T.Token, kind if kind in _BASE_KINDS else "unknown"),
        "polypat:pattern:operator": (T.String, str(fields.get("operator") or "")),
        "polypat:pattern:provenance": (
            T.String,
            prov
            if isinstance(prov, str)
            else json.dumps(prov, default=_json_default, sort_keys=True),
        ),
    }
    for name, (type_name, value) in values.items():
        prim.CreateAttribute(name, type_name, custom=False, variability=Sdf.VariabilityUniform).Set(
            value
        )


def _write_symmetry(prim, sym: dict, schema_ok: bool, mesh: PolyMesh, local) -> dict:
    """Write the known symmetry arrays as PolypatSymmetryAPI attributes (all the schema declares;
    the centers from the center elements and ``mesh``'s vertices, in the prim's space: ``local``
    maps the mesh's coordinates there); return the other keys."""
    from pxr import Sdf, Vt  # lazy: pxr is slow to import

    rest = {k: v for k, v in sym.items() if k not in _SYMMETRY_ATTRS}
    known = {k: v for k, v in sym.items() if k in _SYMMETRY_ATTRS}
    if not known:
        return rest
    _apply(prim, "PolypatSymmetryAPI", schema_ok)
    centers = center_points(
        mesh, sym.get("center_elements")
    )  # None: they do not fit, the given ones are kept
    if centers is not None:
        known["centers"] = centers
    if known.get("centers") is not None:
        known["centers"] = local(np.asarray(known["centers"], dtype=np.float64).reshape(-1, 3))
    for key in _SYMMETRY_ATTRS:
        known.setdefault(key, [])  # e.g. stripIds empty: propagated along no decomposition
    for key, value in known.items():
        attr_name, type_name, cols, dtype = _SYMMETRY_ATTRS[key]
        T = getattr(Sdf.ValueTypeNames, type_name)
        if dtype is str:
            vt = Vt.TokenArray([str(s) for s in value])
        else:
            arr = np.asarray(value, dtype=dtype)
            if arr.size == 0:
                arr = arr.reshape((0, cols) if cols > 1 else (0,))
            if (cols > 1 and (arr.ndim != 2 or arr.shape[1] != cols)) or (
                cols == 1 and arr.ndim != 1
            ):
                raise FormatError(
                    f"metadata['symmetry'][{key!r}] of mesh {mesh.name!r} must have shape "
                    f"{'(k, %d)' % cols if cols > 1 else '(k,)'}, got {arr.shape}"
                )
            if dtype is np.int64:
                arr = arr.astype(np.int32)
            vt = T.type.pythonClass.FromNumpy(np.ascontiguousarray(arr))
        # per-prim constants are uniform; the centers move with the points
        variability = Sdf.VariabilityVarying if key == "centers" else Sdf.VariabilityUniform
        prim.CreateAttribute(attr_name, T, custom=False, variability=variability).Set(vt)
    return rest


# ------------------------------------------------------------------------ read
def read_usd(path, *, units=None, time=None, confine: bool | None = None) -> list[PolyMesh]:
    """Read every ``UsdGeom.Mesh`` of the stage at ``path``.

    Parameters
    ----------
    path : str or os.PathLike
    units : float or str, optional
        Convert coordinates to this unit (meters per unit, or a name in
        :data:`UNITS`); default: keep the file's unit.
    time : float, optional
        Time code to read animated points at; default: the default value, or
        the last time sample if points are only animated (an optimization
        history ends with its result).
    confine : bool, optional
        Open only files inside the folder of ``path`` (references, payloads, sublayers; default:
        :func:`confined`, the ``POLYPAT_USD_CONFINE`` environment variable). See :func:`open_stage`.

    Returns
    -------
    list of PolyMesh
    """
    with usd_diagnostics(path):
        return _read_usd(path, units=units, time=time, confine=confine)


def _read_usd(path, *, units, time, confine) -> list[PolyMesh]:
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    p = Path(path)
    if p.stat().st_size == 0:
        raise FormatError("empty file", path=path)
    usd_schema.verify()
    with open(p, "rb") as fh:
        if fh.read(5) == b"#usda":  # text: USD's parser reads it whole, so a zero-filled file first
            check_text_file(p, "usda")
    confine = confined() if confine is None else bool(confine)
    stage = open_stage(p, confine=confine)
    up = UsdGeom.GetStageUpAxis(stage)
    if up not in (UsdGeom.Tokens.y, UsdGeom.Tokens.z):
        raise FormatError(f"the stage's upAxis is {str(up)!r}: USD allows 'Y' or 'Z'", path=path)
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not (math.isfinite(mpu) and mpu > 0):
        raise FormatError(
            f"the stage's metersPerUnit is {mpu:g}: it must be a positive number of metres per unit "
            "(0.01 for centimetres, 1 for metres); correct it in the file's layer metadata",
            path=path,
        )
    fallback = not stage.HasAuthoredMetadata(
        UsdGeom.Tokens.metersPerUnit
    )  # USD then says centimetres
    scale = 1.0
    out_mpu = mpu
    if units is not None:
        out_mpu = _unit_scale(units)
        scale = mpu / out_mpu
    default = stage.GetDefaultPrim()
    default_path = default.GetPath() if default else None
    # instance proxies too: repeated panels are often exported as instances of one prototype
    prims = [
        prim for prim in stage.Traverse(Usd.TraverseInstanceProxies()) if prim.IsA(UsdGeom.Mesh)
    ]
    if default_path is not None:
        prims.sort(key=lambda q: not q.GetPath().HasPrefix(default_path))  # stable
    cache = UsdGeom.XformCache(Usd.TimeCode.Default() if time is None else Usd.TimeCode(time))
    meshes = []
    for prim in prims:
        mesh = _read_mesh(prim, cache, time, path)
        if mesh is None:
            continue
        V = mesh.vertices
        if up == UsdGeom.Tokens.y:
            V = from_y_up(V)
        if scale != 1.0:
            V = V * scale
        if V is not mesh.vertices:
            mesh = mesh.with_vertices(V)
            _move_centers(
                mesh.metadata, lambda C: (from_y_up(C) if up == UsdGeom.Tokens.y else C) * scale
            )
        mesh.metadata["meters_per_unit"] = out_mpu
        mesh.metadata["source_up_axis"] = str(up)  # "Z" too: the stage says it
        if fallback and units is None:
            mesh.metadata["usd_units_fallback"] = True
        meshes.append(mesh)
    return meshes


#: environment variable: ``1`` confines USD composition to the input file's folder
CONFINE_ENV = "POLYPAT_USD_CONFINE"
_USD_ENDINGS = (".usd", ".usda", ".usdc", ".usdz")


def confined() -> bool:
    """Whether USD inputs are read confined to their folder (``POLYPAT_USD_CONFINE=1``, set by
    ``polypat --usd-confine``)."""
    return os.environ.get(CONFINE_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def open_stage(path, *, confine: bool = False):
    """Open the USD stage at ``path`` for reading, after checking the files it composes.

    Every layer the stage composes (sublayers, references, payloads, recursively, as far as they
    resolve to files) is looked at before USD opens it: one that is no regular file (a FIFO, a
    device, a folder: USD would block reading it, or fail obscurely) is refused, and with
    ``confine`` so is one outside the folder of ``path`` (symbolic links resolved), as is any
    layer the opened stage uses from elsewhere. A composition error of the opened stage (a
    missing reference, sublayer or payload, a cycle) is a :class:`FormatError` too: part of the
    scene would be silently missing.

    Raises
    ------
    FormatError
        Unreadable file, one of the refusals above (naming the asset path and the file).
    """
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    p = Path(path)
    folder = p.resolve().parent
    try:
        with _native_stderr(path):
            layers = _check_composed_files(p, folder, confine)  # (kept open: the stage reuses them)
            stage = Usd.Stage.Open(layers[0], Usd.Stage.LoadAll) if layers else None
    except Tf.ErrorException as exc:
        raise FormatError(f"not a readable USD file: {_first_line(exc, p)}", path=path) from None
    if stage is None:
        raise FormatError("not a readable USD file", path=path)
    if confine:
        for layer in stage.GetUsedLayers():
            real = layer.realPath
            if real and not _inside(Path(real.split("[", 1)[0]), folder):
                raise FormatError(
                    f"the stage uses the layer {real}, outside the input's folder {folder} (confined "
                    "USD composition opens files in that folder only)",
                    path=path,
                )
    errors = stage.GetCompositionErrors()
    if errors:
        first = _strip_usd_noise(str(errors[0]), p)
        more = f" (and {len(errors) - 1} more composition error(s))" if len(errors) > 1 else ""
        raise FormatError(
            f"part of the scene is missing or broken: {first}{more}; fix or remove that "
            "reference / sublayer / payload",
            path=path,
        )
    return stage


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder)
        return True
    except ValueError:
        return False


def _check_composed_files(path: Path, folder: Path, confine: bool) -> list:
    """The layers of ``path`` and of the USD files it composes (recursively), opened as Sdf layers
    after each file was checked (see :func:`open_stage`): the root layer first."""
    _, Sdf, Tf, _, _, _ = _pxr()
    layers, seen, todo = [], {path.resolve()}, [path]
    while todo:
        q = todo.pop()
        try:
            with _crate_memory_budget(q):
                layer = Sdf.Layer.FindOrOpen(str(q))
        except Tf.ErrorException as exc:
            if "bad_alloc" not in str(exc):
                raise
            raise FormatError(
                f"{'' if q == path else f'composes {q}, which is '}a corrupt USD crate: reading it "
                f"asks for more memory than a file of {q.stat().st_size} bytes can need",
                path=path,
            ) from None
        if layer is None:
            continue  # USD reports it (a composition error) when the stage is opened
        layers.append(layer)
        for asset in layer.GetCompositionAssetDependencies():
            resolved = Sdf.ComputeAssetPathRelativeToLayer(layer, asset) if asset else ""
            outer = resolved.split("[", 1)[
                0
            ]  # a file inside a .usdz package: the package is the file
            if not outer or not os.path.isabs(outer):
                continue  # not a file path (a search path the resolver looks up): checked after opening
            q = Path(outer)
            if confine and not _inside(q, folder):
                raise FormatError(
                    f"composes @{asset}@ ({q}), outside the input's folder {folder}: confined USD "
                    "composition opens files in that folder only",
                    path=path,
                )
            if q.exists() and not q.is_file():
                raise FormatError(
                    f"composes @{asset}@ ({q}), which is not a regular file (a FIFO, device or "
                    "folder): not opened",
                    path=path,
                )
            if q.is_file() and q.suffix.lower() in _USD_ENDINGS and q.resolve() not in seen:
                seen.add(q.resolve())
                todo.append(q)
    return layers


#: a binary USD crate is parsed with at most this much more address space, plus CRATE_FACTOR times
#: its size: a corrupt 1 KB crate's size fields made USD allocate 6.4 GB (and take 20 s) before
#: its own bounds check; under the limit the allocation fails at once and USD reports it
CRATE_BUDGET = 1 << 30
CRATE_FACTOR = 32


@contextmanager
def _crate_memory_budget(path: Path):
    """Within the block, if ``path`` is a USD crate (or a .usdz package), the process's address
    space may grow by :data:`CRATE_BUDGET` + :data:`CRATE_FACTOR` x its size at most (Linux
    ``RLIMIT_AS``, restored after; elsewhere, or where a stricter limit is set, no change)."""
    try:
        import resource

        with open(path, "rb") as fh:
            magic = fh.read(8)
        with open("/proc/self/statm") as fh:
            in_use = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        yield
        return
    limit = in_use + CRATE_BUDGET + CRATE_FACTOR * path.stat().st_size
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    if (
        magic not in (b"PXR-USDC",)
        and not magic.startswith(b"PK")
        or (soft != resource.RLIM_INFINITY and soft <= limit)
    ):
        yield
        return
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _strip_usd_noise(text: str, path=None) -> str:
    """A USD diagnostic in one line: without the stage addresses and source locations, the input's
    full path shortened to its name."""
    text = re.sub(r"\s*\(instantiating stage on stage @[^@]*@ <0x[0-9a-f]+>\)", "", text)
    text = re.sub(r"@anon:0x[0-9a-f]+:[^@]*@", "@(session layer)@", text)
    if path is not None:
        full = str(Path(path).resolve())
        text = text.replace(full, Path(path).name)
    return " ".join(text.split())[:300]


@contextmanager
def _native_stderr(path):
    """Within the block, what native code writes straight to file descriptor 2 (USD's crate reader
    prints some failures there, e.g. ``failed call to posix_madvise``) is caught and logged as
    polypat warnings, one line each."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable fd 2
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read(64 * 1024).decode("utf-8", "replace")
            for line in dict.fromkeys(ln for ln in text.splitlines() if ln.strip()):
                log.warning("%s: USD: %s", path, _strip_usd_noise(line, path))


@contextmanager
def usd_diagnostics(path=None):
    """Within the block, USD's warnings and status messages (TfDiagnostic, printed on stderr with
    C++ source locations) are collected and logged as polypat warnings, one line each, naming
    ``path``. (USD's errors become Python exceptions and are handled where they are raised.)"""
    from pxr import UsdUtils  # lazy: pxr is slow to import

    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    try:
        yield
    finally:
        seen = set()
        for d in delegate.TakeUncoalescedDiagnostics():
            line = _strip_usd_noise(d.commentary, path)
            if line not in seen:
                seen.add(line)
                log.warning("%sUSD: %s", f"{path}: " if path is not None else "", line)
        del delegate


def rewrite_losses(path, kept_prims) -> list[str]:
    """What writing a new stage over the USD file ``path`` loses when it keeps only the mesh prims
    ``kept_prims`` (paths): the other meshes, prims that are no meshes, xforms, scopes or subsets
    (materials, cameras, lights, ...), composition arcs (references, payloads, sublayers) and the
    layer's custom data. Empty when the file is as polypat writes it."""
    _, _, _, Usd, UsdGeom, _ = _pxr()
    with usd_diagnostics(path):
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
    if stage is None:
        return []
    kept = {str(k) for k in kept_prims}
    meshes, other, arcs = [], [], []
    for prim in stage.Traverse(Usd.TraverseInstanceProxies()):
        ptype = prim.GetTypeName()
        if prim.IsA(UsdGeom.Mesh):
            if str(prim.GetPath()) not in kept:
                meshes.append(str(prim.GetPath()))
        elif ptype not in ("", "Xform", "Scope", "GeomSubset"):
            other.append(f"{prim.GetPath()} ({ptype})")
        if prim.HasAuthoredReferences() or prim.HasAuthoredPayloads() or prim.IsInstance():
            arcs.append(str(prim.GetPath()))
    layer = stage.GetRootLayer()
    out = []
    for what, items in (("other mesh", meshes), ("other prim", other), ("composition arc", arcs)):
        if items:
            out.append(
                f"{len(items)} {what}{'s' if len(items) > 1 else ''} ({', '.join(items[:3])}"
                f"{', ...' if len(items) > 3 else ''})"
            )
    if layer.subLayerPaths:
        out.append(f"{len(layer.subLayerPaths)} sublayer(s)")
    if layer.customLayerData:
        out.append("the layer's customLayerData")
    return out


def _rewrite_losses(path, kept) -> list[str]:
    """The format descriptor's hook: :func:`rewrite_losses` for the meshes ``kept``."""
    return rewrite_losses(path, [m.metadata.get("prim_path", "") for m in kept])


def _first_line(exc, path=None) -> str:
    """The first USD error message of a Tf.ErrorException, without USD's source locations."""
    text = str(exc)
    found = re.findall(r" : '(.*?)'\s*(?:\n|$)", text, flags=re.S)
    line = (
        found[0] if found else text.strip().splitlines()[0] if text.strip() else type(exc).__name__
    )
    if path is not None:
        full = str(Path(path).resolve())
        line = (
            line.replace(f"<{full}>", "the file")
            .replace(f"{full}:", "line ")
            .replace(full, "the file")
        )
    return " ".join(line.split())[:200]


def _get(attr, time):
    from pxr import Usd  # lazy: pxr is slow to import

    if not attr or not attr.HasValue():
        return None
    if time is not None:
        return attr.Get(Usd.TimeCode(time))
    value = attr.Get()
    if value is None and attr.GetNumTimeSamples():
        value = attr.Get(attr.GetTimeSamples()[-1])
    return value


def _animated_time(prim, UsdGeom):
    """For a read without ``time``: the last time sample of the mesh's points or of a transform op on
    it or its ancestors that has samples but no default value (else None: the default time). Points
    were read at their last sample while such transforms were left out (identity): geometry that
    exists at no time."""
    attrs = [UsdGeom.Mesh(prim).GetPointsAttr()]
    p = prim
    while p and not p.IsPseudoRoot():
        xf = UsdGeom.Xformable(p)
        if xf:
            attrs += [op.GetAttr() for op in xf.GetOrderedXformOps()]
        p = p.GetParent()
    last = [
        a.GetTimeSamples()[-1] for a in attrs if a and a.GetNumTimeSamples() and not _has_default(a)
    ]
    return max(last) if last else None


def _has_default(attr) -> bool:
    from pxr import Usd  # lazy: pxr is slow to import

    return attr.Get(Usd.TimeCode.Default()) is not None


def _read_mesh(prim, cache, time, path) -> PolyMesh | None:
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr()
    um = UsdGeom.Mesh(prim)
    where = str(prim.GetPath())
    if time is None:
        t = _animated_time(prim, UsdGeom)
        if t is not None:  # one time for the points and every transform above them
            log.warning(
                "%s: %s is animated and has no default value: read at its last time sample, %g "
                "(polypat.load(path, time=T) reads another)",
                path,
                where,
                t,
            )
            time, cache = t, UsdGeom.XformCache(Usd.TimeCode(t))
    pts = _get(um.GetPointsAttr(), time)
    counts = _get(um.GetFaceVertexCountsAttr(), time)
    idx = _get(um.GetFaceVertexIndicesAttr(), time)
    if pts is None or counts is None or idx is None:
        missing = [
            n
            for n, v in (("points", pts), ("faceVertexCounts", counts), ("faceVertexIndices", idx))
            if v is None
        ]
        raise FormatError(f"mesh {where} has no {', '.join(missing)}", path=path)
    V = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
    dpts = _get(prim.GetAttribute("polypat:points"), time)
    if dpts is not None:
        D = np.asarray(dpts, dtype=np.float64).reshape(-1, 3)
        # use the exact copy only if nobody edited points without updating it
        if D.shape == V.shape and np.allclose(D.astype(np.float32), V, rtol=1e-6, atol=1e-30):
            V = D
        else:
            log.warning("%s: %s: polypat:points disagrees with points; using points", path, where)
    counts = np.asarray(counts, dtype=np.int64)
    idx = np.asarray(idx, dtype=np.int64)
    if counts.sum() != idx.size:
        raise FormatError(
            f"mesh {where}: faceVertexCounts sum to {int(counts.sum())} but there are "
            f"{idx.size} faceVertexIndices",
            path=path,
        )
    xf = cache.GetLocalToWorldTransform(prim)
    flip = False
    M = None
    if xf != Gf.Matrix4d(1.0):
        M = np.array(xf, dtype=np.float64).reshape(4, 4)
        V = V @ M[:3, :3] + M[3, :3]
        flip = np.linalg.det(M[:3, :3]) < 0
    if um.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded:
        flip = not flip

    n, m, H = len(V), len(counts), len(idx)
    data = {"vertex": {}, "face": {}, "corner": {}}
    lengths = {"vertex": n, "face": m, "corner": H}
    primvars = {}  # role type names and indexing of the primvars read
    for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvarsWithValues():
        interp = pv.GetInterpolation()
        target = {
            "vertex": "vertex",
            "varying": "vertex",
            "uniform": "face",
            "faceVarying": "corner",
        }.get(str(interp))
        if target is None:
            continue  # constant primvars: not per-element data
        attr = pv.GetAttr()
        key = attr.GetCustomDataByKey("polypat:name") or _PRIMVAR_KEYS.get(
            str(pv.GetPrimvarName()), str(pv.GetPrimvarName())
        )
        value = pv.ComputeFlattened(
            Usd.TimeCode(time) if time is not None else Usd.TimeCode.Default()
        )
        if value is None:
            continue
        arr = _vt_to_numpy(value)
        dtype = attr.GetCustomDataByKey("polypat:dtype")
        if dtype is not None:
            arr = _restore_dtype(arr, dtype)
        elem = pv.GetElementSize()
        shape = attr.GetCustomDataByKey("polypat:shape")
        if shape is not None:
            arr = arr.reshape((-1, *[int(s) for s in shape]))
        elif elem > 1:
            arr = arr.reshape((-1, elem) + arr.shape[1:])
        if arr.shape[0] != lengths[target]:
            log.warning(
                "%s: %s: primvar %s has %d %s values, expected %d; skipped",
                path,
                where,
                key,
                arr.shape[0],
                interp,
                lengths[target],
            )
            continue
        data[target][str(key)] = arr
        if (
            attr.GetTypeName().role or pv.IsIndexed()
        ):  # written back with these (e.g. texCoord2f[] st)
            primvars[f"{target}:{key}"] = {
                "type": str(attr.GetTypeName()),
                "indexed": bool(pv.IsIndexed()),
            }
    if TILE_TYPE_KEY not in data["face"]:  # written by another tool: subsets only
        tile = _read_tile_subsets(um, m, path, where)
        if tile is not None:
            data["face"][TILE_TYPE_KEY] = tile

    metadata = {}
    md_attr = prim.GetAttribute("polypat:metadata")
    if md_attr and md_attr.HasAuthoredValue():
        try:
            metadata = json.loads(md_attr.Get())
        except (TypeError, ValueError, RecursionError):
            log.warning("%s: %s: polypat:metadata is not valid JSON; ignored", path, where)
        if not isinstance(metadata, dict):
            metadata = {}
    _read_pattern(prim, metadata)
    _read_symmetry(prim, metadata, M)
    metadata["prim_path"] = where
    if primvars:
        metadata["usd_primvars"] = primvars
    scheme = um.GetSubdivisionSchemeAttr()
    if scheme and scheme.HasAuthoredValue() and scheme.Get() not in (None, UsdGeom.Tokens.none):
        metadata["usd_subdivision"] = str(
            scheme.Get()
        )  # (the fallback, catmullClark, is no statement)
    holes = _get(um.GetHoleIndicesAttr(), time)
    if holes is not None and len(holes):
        counts, idx, hole_counts, hole_idx = _drop_holes(
            counts, idx, np.asarray(holes, dtype=np.int64), data, path, where
        )
        if flip:
            hole_idx = (
                PolyMesh(V, face_counts=hole_counts, face_indices=hole_idx).flipped().face_indices
            )
        metadata["usd_holes"] = {
            "n_vertices": n,
            "face_counts": hole_counts.tolist(),
            "face_indices": hole_idx.tolist(),
        }
    mesh = PolyMesh(
        V,
        face_counts=counts,
        face_indices=idx,
        vertex_data=data["vertex"],
        face_data=data["face"],
        corner_data=data["corner"],
        name=prim.GetCustomDataByKey("polypat:name") or prim.GetName(),
        metadata=metadata,
    )
    if flip:
        mesh = mesh.flipped()
    return mesh


def _drop_holes(counts, idx, holes, data, path, where):
    """Remove the faces ``holes`` (``holeIndices``) and their per-face and per-corner values (``data``,
    in place); return the other faces' counts and indices, then the hole faces'."""
    m = len(counts)
    if holes.min() < 0 or holes.max() >= m:
        raise FormatError(
            f"mesh {where}: holeIndices out of range (the mesh has {m} faces)", path=path
        )
    hole = np.zeros(m, dtype=bool)
    hole[holes] = True
    corner_hole = np.repeat(hole, counts)
    for key, arr in data["face"].items():
        data["face"][key] = arr[~hole]
    for key, arr in data["corner"].items():
        data["corner"][key] = arr[~corner_hole]
    return counts[~hole], idx[~corner_hole], counts[hole], idx[corner_hole]


def _read_tile_subsets(um, n_faces: int, path, where) -> np.ndarray | None:
    from pxr import UsdGeom  # lazy: pxr is slow to import

    subsets = UsdGeom.Subset.GetGeomSubsets(um, UsdGeom.Tokens.face, TILE_FAMILY)
    if not subsets:
        return None
    values = []
    for s in subsets:
        attr = s.GetPrim().GetAttribute("polypat:tileType")
        values.append(str(attr.Get()) if attr and attr.HasValue() else s.GetPrim().GetName())
    width = max(len(v) for v in values) if values else 1
    tile = np.full(n_faces, "", dtype=f"<U{max(width, 1)}")
    for s, value in zip(subsets, values):
        ind = np.asarray(s.GetIndicesAttr().Get() or [], dtype=np.int64)
        if ind.size and (ind.min() < 0 or ind.max() >= n_faces):
            raise FormatError(
                f"mesh {where}: subset {s.GetPrim().GetName()} has face indices out of range",
                path=path,
            )
        tile[ind] = value
    return tile


def _read_pattern(prim, metadata: dict) -> None:
    """Fill the pattern keys the JSON metadata lacks (files from other tools; the provenance, which
    polypat keeps in ``polypat:pattern:provenance`` only) from authored PolypatPatternAPI attributes."""
    for key, attr_name in _PATTERN_ATTRS.items():
        attr = prim.GetAttribute(attr_name)
        if key in metadata or not attr or not attr.HasAuthoredValue():
            continue
        value = str(attr.Get())
        if key == "provenance":
            try:
                value = json.loads(value)
            except ValueError:
                pass
        metadata[key] = value


def _move_centers(metadata: dict, move) -> None:
    """Apply ``move`` to ``metadata["symmetry"]["centers"]`` (the same map as the points), if any."""
    sym = metadata.get("symmetry")
    if isinstance(sym, dict) and sym.get("centers") is not None:
        sym["centers"] = move(np.asarray(sym["centers"], dtype=np.float64).reshape(-1, 3))


def _read_symmetry(prim, metadata: dict, M=None) -> None:
    """PolypatSymmetryAPI attributes into ``metadata["symmetry"]``: the centers in world space (``M``:
    the prim's local-to-world matrix, row-vector convention), an empty stripIds left out."""
    sym = {}
    for key, (attr_name, _type, cols, dtype) in _SYMMETRY_ATTRS.items():
        attr = prim.GetAttribute(attr_name)
        if not attr or not attr.HasAuthoredValue():
            continue
        value = attr.Get()
        sym[key] = (
            [str(s) for s in value]
            if dtype is str
            else _vt_to_numpy(value).reshape((-1, cols) if cols > 1 else (-1,)).astype(dtype)
        )
    if "strip_ids" in sym and not len(sym["strip_ids"]):
        del sym["strip_ids"]  # propagated along no decomposition
    if M is not None and "centers" in sym:
        sym["centers"] = sym["centers"] @ M[:3, :3] + M[3, :3]
    if sym:
        extra = metadata.get("symmetry")
        metadata["symmetry"] = {**(extra if isinstance(extra, dict) else {}), **sym}

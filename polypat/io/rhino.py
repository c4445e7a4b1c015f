"""Rhino ``.3dm`` through rhino3dm (OpenNURBS): panels out, meshes in.

Write: every face becomes a panel, a closed planar polyline (``PolylineCurve``) on the layer of
its tile type (``face_data["polypat:tile_type"]``, else the polygon name of its degree), named by
its panel ID, coloured by ``color_by`` (the renderer's maps), with the panel's fields as user
strings (:func:`polypat.io._panels.panel_fields`: ID, tile type, panel type, sides, area and
planarity in model units, every numeric face attribute). With ``surfaces=True`` (default) each
panel also gets a trimmed planar surface (``Brep.CreateTrimmedPlane`` on the face's least-squares
plane, its corners projected onto it) on the sublayer ``TYPE::surfaces``, with the same name,
colour and user strings. ``display_mesh=True`` adds the triangulated panels, coloured, as one
mesh on the layer ``display mesh``. Several meshes go under a parent layer each (their names).
The model units follow the meshes' ``metersPerUnit`` (or ``meters_per_unit=``): a unit Rhino
knows by name (mm, cm, m, in, ft, ...) is written as is, any other scale is converted to metres;
unknown units are written as Rhino's "no unit system". Rhino is Z-up, as polypat is.

Read: every ``Mesh`` object, and every ``Brep`` / ``Extrusion`` whose render mesh is cached in the
file, as one mesh each (in the file's units, ``metadata["meters_per_unit"]``); closed polylines
written by polypat (user string ``panel_id``) read back as one mesh of those panels. A file with
only NURBS surfaces and no mesh is a :class:`~polypat.errors.FormatError` that says how to save
one from Rhino (rhino3dm cannot mesh NURBS).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..colormaps import category_colors
from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from ..planes import pca_planes
from ._common import log
from ._panels import COLOR_BY, panel_colors, panel_fields, panels_mesh, units_of, with_extra_fields
from .atomic import atomic_path

__all__ = ["formats", "read_3dm", "write_3dm", "rewrite_losses", "UNIT_SYSTEMS"]

#: Rhino unit system name -> metres per unit
UNIT_SYSTEMS = {
    "Microns": 1e-6,
    "Millimeters": 1e-3,
    "Centimeters": 1e-2,
    "Decimeters": 0.1,
    "Meters": 1.0,
    "Kilometers": 1e3,
    "Inches": 0.0254,
    "Feet": 0.3048,
    "Yards": 0.9144,
    "Miles": 1609.344,
}
#: the user string that marks a polypat panel outline
_ID_KEY = "panel_id"
_SURFACE_LAYER = "surfaces"
_DISPLAY_LAYER = "display mesh"


def formats() -> list[FormatDescriptor]:
    return [
        FormatDescriptor(
            name="3dm",
            description="Rhino .3dm via rhino3dm: panels as named closed polylines and planar surfaces on "
            "tile-type layers with user strings; reads meshes (and cached render meshes)",
            factory=read_3dm,
            extensions=(".3dm",),
            reader=read_3dm,
            writer=write_3dm,
            polygons=True,
            multiple=True,
            records_up_axis=True,  # Rhino is Z-up by definition, as polypat is: nothing to turn
            rewrite_losses=_rewrite_losses,
        )
    ]


def _rewrite_losses(path, kept) -> list[str]:
    """The format descriptor's hook: the other meshes ``kept`` leaves out, and :func:`rewrite_losses`."""
    meshes = read_3dm(path)  # its own reader: the guard has read the file through load_all already
    others = [m.name or "?" for m in meshes if not any(m.name == k.name for k in kept)]
    lost = [f"{len(others)} other mesh(es) ({', '.join(others[:3])})"] if others else []
    return lost + rewrite_losses(path)


# ------------------------------------------------------------------- write
def write_3dm(
    path,
    meshes,
    *,
    color_by: str = "planarity",
    reference=None,
    meters_per_unit: float | None = None,
    surfaces: bool = True,
    display_mesh: bool = False,
    fields: dict | None = None,
) -> None:
    """Write ``meshes`` as Rhino panels (see the module docstring), atomically.

    Parameters
    ----------
    path : path-like
    meshes : list of PolyMesh
    color_by : str
        One of :data:`polypat.io._panels.COLOR_BY` (``"closeness"`` needs ``reference``).
    reference : PolyMesh or path, optional
        The reference surface for ``color_by="closeness"``.
    meters_per_unit : float, optional
        The model unit (default: the meshes' own).
    surfaces : bool
        Also write each panel as a trimmed planar surface.
    display_mesh : bool
        Also write the triangulated, coloured panels as one mesh.
    fields : dict, optional
        More user strings of one mesh's panels: name -> one value per panel (``polypat panels``
        passes its schedule's columns).
    """
    import rhino3dm  # lazy: a 10 MB extension module that only this format needs

    if color_by not in COLOR_BY:
        raise FormatError(
            f"unknown color_by {color_by!r}; choose one of {', '.join(COLOR_BY)}", path=path
        )
    target, factors = units_of(meshes, meters_per_unit, path)
    unit, extra = _unit_system(target)
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = getattr(rhino3dm.UnitSystem, unit)
    model.ApplicationName = "polypat"
    layers = _Layers(model)
    if fields and len(meshes) != 1:
        raise FormatError("fields= are the panels of one mesh; got several", path=path)
    for mesh, factor in zip(meshes, factors):
        scaled = (
            mesh.with_vertices(mesh.vertices * (factor * extra)) if factor * extra != 1.0 else mesh
        )
        parent = layers.get(mesh.name or "mesh", None) if len(meshes) > 1 else None
        _write_panels(
            model,
            layers,
            scaled,
            parent,
            panel_colors(mesh, color_by, reference=reference, path=path),
            surfaces,
            display_mesh,
            path,
            fields,
        )
    with atomic_path(path) as tmp:
        if not model.Write(str(tmp), 8):
            raise FormatError("rhino3dm could not write the file", path=path)


def _unit_system(mpu: float | None) -> tuple[str, float]:
    """(Rhino unit system name, factor to apply to coordinates) for ``mpu`` metres per unit."""
    if mpu is None:
        return "None", 1.0
    for name, value in UNIT_SYSTEMS.items():
        if abs(value - mpu) <= 1e-9 * value:
            return name, 1.0
    return "Meters", mpu  # a scale Rhino has no name for: write metres


class _Layers:
    """Layers by (name, parent id), created on first use."""

    def __init__(self, model):
        self.model, self.index = model, {}

    def get(self, name: str, parent, color=(0, 0, 0)):
        key = (name, None if parent is None else str(parent.Id))
        if key not in self.index:
            import rhino3dm

            layer = rhino3dm.Layer()
            layer.Name = name
            layer.Color = (*(int(c) for c in color), 255)
            if parent is not None:
                layer.ParentLayerId = parent.Id
            self.index[key] = self.model.Layers[self.model.Layers.Add(layer)]
        return self.index[key]


def _write_panels(
    model,
    layers: _Layers,
    mesh: PolyMesh,
    parent,
    colors: np.ndarray,
    surfaces: bool,
    display_mesh: bool,
    path,
    extra: dict | None = None,
) -> None:
    import rhino3dm

    fields = with_extra_fields(panel_fields(mesh), extra, mesh.n_faces, path)
    texts = {k: _user_strings(v) for k, v in fields.items()}
    rgb = np.asarray(colors, dtype=np.int64).tolist()
    types = fields["tile_type"]
    names = list(dict.fromkeys(types.tolist()))  # in order of first appearance
    type_layer = {t: layers.get(t, parent, category_colors([i])[0]) for i, t in enumerate(names)}
    surface_layer = (
        {
            t: layers.get(_SURFACE_LAYER, type_layer[t], category_colors([i])[0])
            for i, t in enumerate(names)
        }
        if surfaces
        else {}
    )
    P, offsets = mesh.corner_points.tolist(), mesh.face_offsets.tolist()
    frames = _plane_frames(mesh, pca_planes(mesh)[0]) if surfaces else None
    color_source = rhino3dm.ObjectColorSource.ColorFromObject
    failed = 0
    for f in range(mesh.n_faces):
        a, b = offsets[f], offsets[f + 1]
        attrs = rhino3dm.ObjectAttributes()
        attrs.Name = texts["panel_id"][f]
        attrs.LayerIndex = type_layer[types[f]].Index
        attrs.ObjectColor = (*rgb[f], 255)
        attrs.ColorSource = color_source
        for key, values in texts.items():
            attrs.SetUserString(key, values[f])
        model.Objects.AddCurve(_closed_polyline(P[a:b]), attrs)
        if surfaces:
            brep = _planar_surface(frames, f, a, b)
            if brep is None:
                failed += 1
                continue
            attrs.LayerIndex = surface_layer[types[f]].Index
            model.Objects.AddBrep(brep, attrs)
    if failed:
        log.warning(
            "%s: %d panel(s) got no planar surface (degenerate outline); their polylines are written",
            path,
            failed,
        )
    if display_mesh:
        attrs = rhino3dm.ObjectAttributes()
        attrs.Name = f"{mesh.name or 'panels'} (display)"
        attrs.LayerIndex = layers.get(_DISPLAY_LAYER, parent).Index
        model.Objects.AddMesh(_display_mesh(mesh, colors), attrs)


def _user_strings(values: np.ndarray) -> list[str]:
    """Field values as user-string text (floats with 12 significant digits, ints and text as is)."""
    a = np.asarray(values)
    if a.dtype.kind == "f":
        return [f"{x:.12g}" for x in a.tolist()]
    if a.dtype.kind == "b":
        return ["true" if x else "false" for x in a.tolist()]
    return [str(x) for x in a.tolist()]


def _closed_polyline(corners):
    import rhino3dm

    pts = [rhino3dm.Point3d(*p) for p in corners]
    return rhino3dm.PolylineCurve(pts + [pts[0]])


def _plane_frames(mesh: PolyMesh, normals: np.ndarray):
    """Per face: the centroid and in-plane axes of its least-squares plane (x along its first
    edge; zero where that edge is degenerate), and every corner projected onto its face's plane."""
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    c = mesh.face_centroids
    P = mesh.corner_points
    nc = n[mesh.corner_face]
    Q = P - np.einsum("ij,ij->i", P - c[mesh.corner_face], nc)[:, None] * nc
    e = Q[mesh.face_offsets[:-1] + 1] - Q[mesh.face_offsets[:-1]]
    x = e - np.einsum("ij,ij->i", e, n)[:, None] * n
    length = np.linalg.norm(x, axis=1, keepdims=True)
    x = np.where(length > 0, x / np.where(length > 0, length, 1.0), 0.0)
    return c.tolist(), x.tolist(), np.cross(n, x).tolist(), Q.tolist()


def _planar_surface(frames, f: int, a: int, b: int):
    """The trimmed plane of face ``f`` (corners ``a:b``) from :func:`_plane_frames`, or None."""
    import rhino3dm

    centers, xs, ys, Q = frames
    if not any(xs[f]):
        return None
    plane = rhino3dm.Plane(
        rhino3dm.Point3d(*centers[f]), rhino3dm.Vector3d(*xs[f]), rhino3dm.Vector3d(*ys[f])
    )
    brep = rhino3dm.Brep.CreateTrimmedPlane(plane, _closed_polyline(Q[a:b]))
    return brep if brep is not None and brep.IsValid else None


def _display_mesh(mesh: PolyMesh, colors: np.ndarray):
    """The panels triangulated (ear clipping), each panel's corners its own vertices in its colour."""
    import rhino3dm

    corners = PolyMesh(
        mesh.corner_points, face_counts=mesh.face_counts, face_indices=np.arange(mesh.n_corners)
    )
    tris, _ = corners.triangulate("ear")
    out = rhino3dm.Mesh()
    add, color = out.Vertices.AddPoint3d, out.VertexColors.Add
    for p, c in zip(mesh.corner_points.tolist(), colors[mesh.corner_face].tolist()):
        add(*p)
        color(*c)
    face = out.Faces.AddFace
    for a, b, c in tris.tolist():
        face(a, b, c)
    out.Normals.ComputeNormals()
    return out


# -------------------------------------------------------------------- read
def read_3dm(path) -> list[PolyMesh]:
    """Every mesh of a Rhino file (see the module docstring)."""
    import rhino3dm  # lazy, as in write_3dm

    model = rhino3dm.File3dm.Read(str(path))
    if model is None:
        raise FormatError("not a readable Rhino .3dm file", path=path)
    unit = model.Settings.ModelUnitSystem.name
    mpu = UNIT_SYSTEMS.get(unit)
    if mpu is None and unit not in ("None", "Unset"):
        log.warning(
            "%s: Rhino unit system %s has no known scale; the mesh is read without units",
            path,
            unit,
        )
    meshes: list[PolyMesh] = []
    panels: dict[
        str, list[tuple[np.ndarray, dict]]
    ] = {}  # by the mesh (parent layer) they were written from
    group = _panel_groups(model, Path(path).stem)
    nurbs = 0
    for i, obj in enumerate(model.Objects):
        geom, attrs = obj.Geometry, obj.Attributes
        name = attrs.Name or f"{type(geom).__name__.lower()}_{i}"
        parts = None
        if isinstance(geom, rhino3dm.Mesh):
            parts = [geom]
        elif isinstance(geom, rhino3dm.Brep):
            parts = [
                m
                for m in (face.GetMesh(rhino3dm.MeshType.Any) for face in geom.Faces)
                if m is not None
            ]
            nurbs += not parts
        elif isinstance(geom, rhino3dm.Extrusion):
            m = geom.GetMesh(rhino3dm.MeshType.Any)
            parts = [m] if m is not None else []
            nurbs += m is None
        elif isinstance(geom, (rhino3dm.Surface, rhino3dm.SubD)):
            nurbs += 1
        elif (
            isinstance(geom, rhino3dm.PolylineCurve)
            and attrs.GetUserString(_ID_KEY)
            and geom.IsClosed
        ):
            pts = np.array(
                [[p.X, p.Y, p.Z] for p in (geom.Point(k) for k in range(geom.PointCount))]
            )
            panels.setdefault(group(attrs.LayerIndex), []).append(
                (pts[:-1], dict(attrs.GetUserStrings()))
            )
        if parts:
            mesh = _from_rhino(parts, name)
            if mesh.n_faces:
                meshes.append(mesh)
    meshes.extend(_from_panels(members, name) for name, members in panels.items())
    if not meshes:
        if nurbs:
            raise FormatError(
                f"holds {nurbs} NURBS surface/polysurface object(s) but no mesh, and polypat needs a mesh (rhino3dm "
                "cannot mesh NURBS): in Rhino run Mesh (or ExtractRenderMesh) on them and save, or shade them and "
                "save with 'Save small' off so their render meshes are kept",
                path=path,
            )
        raise FormatError(
            "holds no mesh object (polypat reads Mesh objects and cached render meshes)", path=path
        )
    for m in meshes:
        m.metadata["source_up_axis"] = "Z"
        if mpu is not None:
            m.metadata["meters_per_unit"] = mpu
    return meshes


def rewrite_losses(path) -> list[str]:
    """What writing a .3dm file anew from the meshes read from it loses: every object that is neither a
    Mesh nor a polypat panel (surfaces, Breps with render meshes, curves, annotations, ...)."""
    import rhino3dm

    model = rhino3dm.File3dm.Read(str(path))
    if model is None:
        return []
    other = sum(
        not isinstance(o.Geometry, rhino3dm.Mesh) and not o.Attributes.GetUserString(_ID_KEY)
        for o in model.Objects
    )
    return [f"{other} Rhino object(s) that are not meshes (surfaces, curves, ...)"] if other else []


def _panel_groups(model, default: str):
    """layer index -> the name of the mesh its panels came from: the parent of their tile-type layer
    (several meshes in one file), else ``default``."""
    layers = list(model.Layers)
    by_id = {str(layer.Id): layer for layer in layers}

    def group(index: int) -> str:
        if not 0 <= index < len(layers):
            return default
        parent = by_id.get(str(layers[index].ParentLayerId))
        return parent.Name if parent is not None else default

    return group


def _from_rhino(parts, name: str) -> PolyMesh:
    """One mesh from Rhino meshes (a Brep's faces give one each; they are not welded here).

    Rhino stores a triangle as a quad whose last two corners are one vertex."""
    Vs, Fs, base = [], [], 0
    for part in parts:
        Vs.append(
            np.array(
                [[p.X, p.Y, p.Z] for p in part.Vertices.ToPoint3dArray()], dtype=np.float64
            ).reshape(-1, 3)
        )
        Fs.append(
            np.array(
                [tuple(part.Faces[k]) for k in range(part.Faces.Count)], dtype=np.int64
            ).reshape(-1, 4)
            + base
        )
        base += len(Vs[-1])
    F = np.concatenate(Fs) if Fs else np.zeros((0, 4), np.int64)
    tri = F[:, 2] == F[:, 3]
    keep = np.ones(F.shape, dtype=bool)
    keep[tri, 3] = False
    return PolyMesh(
        np.concatenate(Vs) if Vs else np.zeros((0, 3)),
        face_counts=np.where(tri, 3, 4),
        face_indices=F[keep],
        name=name,
    )


def _from_panels(panels, name: str) -> PolyMesh:
    """polypat panel outlines back as one mesh (:func:`polypat.io._panels.panels_mesh`)."""
    keys = ("panel_id", "tile_type", "panel_type")
    fields = {k: [s.get(k) for _, s in panels] for k in keys}
    return panels_mesh(
        np.concatenate([p for p, _ in panels]), [len(p) for p, _ in panels], fields, name=name
    )

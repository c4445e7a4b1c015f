"""Rhino .3dm: panels out (read back with rhino3dm), meshes in (as reference and base input)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from _panels import panel_pattern
import rhino3dm

import polypat
from polypat import lattice
from polypat.cli import main
from polypat.errors import FormatError, MeshError
from polypat.io._panels import panel_colors
from polypat.render import category_colors


def objects(path):
    model = rhino3dm.File3dm.Read(str(path))
    layers = {layer.Index: layer.FullPath for layer in model.Layers}
    return model, [
        (o.Geometry, o.Attributes, layers[o.Attributes.LayerIndex]) for o in model.Objects
    ]


def test_panels_read_back_with_rhino3dm(tmp_path):
    p = panel_pattern()
    path = polypat.save(tmp_path / "panels.3dm", p)
    model, objs = objects(path)
    assert model.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Millimeters
    tiles = p.face_data["polypat:tile_type"]
    ids = list(p.face_data["polypat:panel_id"])
    curves = [o for o in objs if isinstance(o[0], rhino3dm.PolylineCurve)]
    breps = [o for o in objs if isinstance(o[0], rhino3dm.Brep)]
    assert (
        len(curves) == len(breps) == p.n_faces == len(objs) // 2
    )  # one outline and one surface per panel
    assert sorted(a.Name for _, a, _ in curves) == sorted(ids)
    colors = panel_colors(p, "planarity")
    assert len(np.unique(colors, axis=0)) > 3  # the heat map varies over the bent pattern
    for geom, attrs, layer in curves:
        f = ids.index(attrs.Name)
        assert layer == tiles[f]  # on its tile-type layer
        strings = dict(attrs.GetUserStrings())
        assert strings["panel_id"] == ids[f] and strings["tile_type"] == tiles[f]
        assert int(strings["panel_type"]) == p.face_data["polypat:panel_type"][f]
        assert int(strings["sides"]) == p.face_counts[f]
        assert float(strings["area"]) == pytest.approx(p.face_areas[f], rel=1e-10)  # mm^2
        assert float(strings["planarity"]) == pytest.approx(
            polypat.metrics.pca_planes(p)[1][f], rel=1e-10, abs=1e-12
        )
        pts = np.array(
            [[geom.Point(k).X, geom.Point(k).Y, geom.Point(k).Z] for k in range(geom.PointCount)]
        )
        assert geom.IsClosed and np.array_equal(
            pts[:-1], p.vertices[p.face(f)]
        )  # exact corners, in order
        assert tuple(attrs.ObjectColor[:3]) == tuple(colors[f])
        assert attrs.ColorSource == rhino3dm.ObjectColorSource.ColorFromObject
    for geom, attrs, layer in breps:
        f = ids.index(attrs.Name)
        assert layer == f"{tiles[f]}::surfaces" and geom.IsValid and len(geom.Faces) == 1
        assert geom.Faces[0].IsPlanar() and len(geom.Edges) == p.face_counts[f]
        # the surface's corners: the panel's corners moved onto its best-fit plane (by its planarity at most)
        corners = np.array([[v.Location.X, v.Location.Y, v.Location.Z] for v in geom.Vertices])
        gap = np.linalg.norm(corners[:, None] - p.vertices[p.face(f)][None], axis=2).min(axis=1)
        assert (
            len(corners) == p.face_counts[f]
            and gap.max() <= polypat.metrics.pca_planes(p)[1][f] + 1e-9
        )
    assert {layer.FullPath for layer in model.Layers} == set(tiles) | {
        f"{t}::surfaces" for t in set(tiles)
    }


def test_fallbacks_colour_options_and_display_mesh(tmp_path):
    """A plain mesh: the IDs polypat panels gives it, layers by face degree; tile-type colours are the
    renderer's palette."""
    m = lattice.planar("quad", 3, 2)
    path = polypat.save(
        tmp_path / "plain.3dm", m, color_by="tile-type", surfaces=False, display_mesh=True
    )
    model, objs = objects(path)
    assert (
        model.Settings.ModelUnitSystem.name == "None"
    )  # no units recorded: Rhino's "no unit system"
    curves = [o for o in objs if isinstance(o[0], rhino3dm.PolylineCurve)]
    assert [a.Name for _, a, _ in curves] == list(polypat.panels(m, sheet=(9000, 9000)).ids)
    assert [a.Name for _, a, _ in curves] == ["A1-01", "A1-02", "A1-03", "A2-01", "A2-02", "A2-03"]
    assert {layer for _, _, layer in curves} == {"quad"}
    assert all(tuple(a.ObjectColor[:3]) == tuple(category_colors([0])[0]) for _, a, _ in curves)
    meshes = [o for o in objs if isinstance(o[0], rhino3dm.Mesh)]
    assert len(meshes) == 1 and meshes[0][2] == "display mesh"
    assert meshes[0][0].Faces.TriangleCount == 12 and meshes[0][0].VertexColors.Count == 24
    # panel types absent: grey, with a warning; a unit Rhino has no name for: written as metres
    odd = m.copy()
    odd.metadata["meters_per_unit"] = 0.3
    polypat.save(tmp_path / "odd.3dm", odd, color_by="panel-type")
    model, objs = objects(tmp_path / "odd.3dm")
    assert model.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Meters
    g = objs[0][0]
    assert np.allclose([g.Point(0).X, g.Point(0).Y], m.vertices[m.face(0)[0], :2] * 0.3)
    assert tuple(objs[0][1].ObjectColor[:3]) == tuple(category_colors([-1])[0])
    # a mesh read from a Y-up file is Z-up in polypat and in Rhino: written as it is
    up = m.copy()
    up.metadata["source_up_axis"] = "Y"
    _, objs = objects(polypat.save(tmp_path / "up.3dm", up))
    g = objs[0][0]
    assert [g.Point(0).X, g.Point(0).Y, g.Point(0).Z] == m.vertices[m.face(0)[0]].tolist()


def test_panels_round_trip_through_polypat(tmp_path):
    p = panel_pattern()
    back = polypat.load(polypat.save(tmp_path / "p.3dm", p))
    assert back.n_faces == p.n_faces and back.metadata["meters_per_unit"] == 0.001
    # same polygons (vertices renumbered in the order the panels use them), IDs and types kept
    assert np.array_equal(back.vertices[back.face_indices], p.vertices[p.face_indices])
    assert list(back.face_data["polypat:panel_id"]) == list(p.face_data["polypat:panel_id"])
    assert list(back.face_data["polypat:tile_type"]) == list(p.face_data["polypat:tile_type"])
    assert np.array_equal(back.face_data["polypat:panel_type"], p.face_data["polypat:panel_type"])
    assert back.n_vertices == p.n_vertices and back.validate().ok
    # several meshes: a parent layer each, read back apart
    other = p.copy(name="other", vertices=p.vertices + [0.0, 0.0, 5000.0])
    model, objs = objects(polypat.save(tmp_path / "two.3dm", [p, other]))
    assert {layer for _, _, layer in objs} == {
        f"{m.name}::{t}{s}"
        for m in (p, other)
        for t in set(p.face_data["polypat:tile_type"])
        for s in ("", "::surfaces")
    }
    both = {m.name: m for m in polypat.load_all(tmp_path / "two.3dm")}
    assert set(both) == {p.name, "other"} and np.array_equal(
        both["other"].vertices[both["other"].face_indices], other.vertices[other.face_indices]
    )


def rhino_mesh_file(path, V, faces, unit=rhino3dm.UnitSystem.Centimeters):
    """A mesh-only .3dm written with rhino3dm (double-precision vertices, triangles and quads)."""
    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = unit
    mesh = rhino3dm.Mesh()
    for x, y, z in V.tolist():
        mesh.Vertices.AddPoint3d(x, y, z)
    for f in faces:
        mesh.Faces.AddFace(*f)
    attrs = rhino3dm.ObjectAttributes()
    attrs.Name = "scan"
    model.Objects.AddMesh(mesh, attrs)
    assert model.Write(str(path), 8)
    return path


def test_mesh_3dm_is_read_as_reference(tmp_path, capsys):
    ref = lattice.planar("quad", 6, 6, edge_length=25.0)
    V = ref.vertices.copy()
    V[:, 2] = 0.004 * (V[:, 0] ** 2 + 0.5 * V[:, 1] ** 2) + 123456.789012345  # a dome, far up
    quads = ref.face_indices.reshape(-1, 4)
    faces = [tuple(q) for q in quads[:-6]] + [
        t for q in quads[-6:] for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))
    ]
    path = rhino_mesh_file(tmp_path / "scan.3dm", V, faces)
    got = polypat.load_reference(path)
    assert got.name == "scan" and got.metadata["meters_per_unit"] == 0.01
    assert np.array_equal(got.vertices, V)  # double precision kept
    assert [list(f) for f in got.faces] == [list(f) for f in faces]
    # as --reference and as input of the CLI
    assert main(["info", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["meshes"][0]["vertices"] == 49
    patt = ref.with_vertices(V + [0.0, 0.0, 1.0])  # 1 cm above the dome
    patt.metadata["meters_per_unit"] = 0.01
    polypat.save(tmp_path / "patt.usda", patt)
    assert main(["metrics", str(tmp_path / "patt.usda"), "--reference", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    # the pattern lies 1 cm above the reference's vertices: at most 1 cm from the surface, in mean edges
    assert report["closeness_max"] == pytest.approx(1.0 / report["mean_edge_length"], rel=1e-3)
    # as the surface of a base mesh
    assert (
        main(
            [
                "base",
                str(path),
                "-o",
                str(tmp_path / "base.usda"),
                "--kind",
                "quad",
                "--faces",
                "16",
            ]
        )
        == 0
    )
    base = polypat.load(tmp_path / "base.usda")
    assert base.n_faces >= 9 and base.metadata["meters_per_unit"] == 0.01
    assert (
        polypat.metrics.compute(base, reference=got).closeness.max() < 1e-6
    )  # its vertices on the surface
    with pytest.raises(MeshError, match="Z-up"):
        polypat.load(path, up_axis="y")


def test_brep_render_meshes_are_read_and_nurbs_only_is_an_error(tmp_path, capsys):
    sphere = rhino3dm.Brep.CreateFromSphere(rhino3dm.Sphere(rhino3dm.Point3d(0, 0, 0), 2.0))
    model = rhino3dm.File3dm()
    model.Objects.AddBrep(sphere)
    model.Objects.AddSurface(
        rhino3dm.NurbsSurface.CreateFromSphere(rhino3dm.Sphere(rhino3dm.Point3d(5, 0, 0), 1.0))
    )
    model.Write(str(tmp_path / "nurbs.3dm"), 8)
    with pytest.raises(FormatError) as info:
        polypat.load_all(tmp_path / "nurbs.3dm")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(tmp_path / "nurbs.3dm"))
    assert "2 NURBS" in msg and "needs a mesh" in msg and "Mesh" in msg and "Save small" in msg
    assert main(["info", str(tmp_path / "nurbs.3dm")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs a mesh" in err and "Traceback" not in err
    # a Brep whose render mesh is cached (as Rhino saves a shaded model) reads as that mesh. rhino3dm's
    # BrepFace.SetMesh leaves the mesh owned twice (the process crashes on teardown), so the file is
    # written by a child process that exits without tearing down
    script = f"""
import os, rhino3dm
brep = rhino3dm.Brep.CreateFromBoundingBox(rhino3dm.BoundingBox(0, 0, 0, 1, 2, 3))
keep = []
for face in brep.Faces:
    box = face.GetBoundingBox()
    lo, hi = [box.Min.X, box.Min.Y, box.Min.Z], [box.Max.X, box.Max.Y, box.Max.Z]
    flat = [i for i in range(3) if abs(lo[i] - hi[i]) < 1e-12][0]
    a, b = [i for i in range(3) if i != flat]
    m = rhino3dm.Mesh()
    for u, v in ((lo, lo), (hi, lo), (hi, hi), (lo, hi)):
        p = list(lo)
        p[a], p[b] = u[a], v[b]
        m.Vertices.AddPoint3d(*p)
    m.Faces.AddFace(0, 1, 2, 3)
    assert face.SetMesh(m, rhino3dm.MeshType.Render)
    keep.append(m)
model = rhino3dm.File3dm()
model.Settings.ModelUnitSystem = rhino3dm.UnitSystem.Meters
model.Objects.AddBrep(brep)
assert model.Write({str(tmp_path / "box.3dm")!r}, 8)
os._exit(0)
"""
    subprocess.run([sys.executable, "-c", script], check=True)
    box = polypat.load_reference(tmp_path / "box.3dm")
    assert box.n_faces == 6 and box.n_vertices == 8  # the faces' meshes welded into a closed box
    assert np.allclose(box.bounds, [[0, 0, 0], [1, 2, 3]]) and box.euler_characteristic == 2


def test_bad_inputs_one_line_errors_and_no_partial_files(tmp_path, capsys):
    bad = tmp_path / "bad.3dm"
    bad.write_bytes(b"this is no Rhino file" * 10)
    with pytest.raises(FormatError, match="not a readable Rhino .3dm file"):
        polypat.load(bad)
    p = panel_pattern()
    out = tmp_path / "out.3dm"
    out.write_bytes(b"previous")
    with pytest.raises(FormatError, match="unknown color_by 'heat'"):
        polypat.save(out, p, color_by="heat")
    with pytest.raises(FormatError, match="needs a reference surface"):
        polypat.save(out, p, color_by="closeness")
    with pytest.raises(FormatError, match="meters_per_unit must be a positive number"):
        polypat.save(out, p, meters_per_unit=-1)
    assert out.read_bytes() == b"previous" and sorted(x.name for x in tmp_path.iterdir()) == [
        "bad.3dm",
        "out.3dm",
    ]
    src = tmp_path / "p.usda"
    polypat.save(src, p)
    assert main(["convert", str(src), str(tmp_path / "c.3dm"), "--color-by", "closeness"]) == 2
    err = capsys.readouterr().err
    assert "needs --reference" in err and err.count("\n") == 1 and not (tmp_path / "c.3dm").exists()
    assert main(["convert", str(src), str(tmp_path / "c.3dm"), "--no-edges"]) == 2
    assert "glTF output only" in capsys.readouterr().err
    # converting a Rhino file onto itself would drop its NURBS objects: refused
    model = rhino3dm.File3dm()
    model.Objects.AddBrep(
        rhino3dm.Brep.CreateFromSphere(rhino3dm.Sphere(rhino3dm.Point3d(9, 0, 0), 1.0))
    )
    for x, y in ((0, 0), (1, 0), (1, 1)):
        model.Objects.AddPoint(rhino3dm.Point3d(x, y, 0))
    mesh = rhino3dm.Mesh()
    for x, y in ((0, 0), (1, 0), (1, 1), (0, 1)):
        mesh.Vertices.AddPoint3d(x, y, 0)
    mesh.Faces.AddFace(0, 1, 2, 3)
    model.Objects.AddMesh(mesh)
    model.Write(str(tmp_path / "scene.3dm"), 8)
    before = (tmp_path / "scene.3dm").read_bytes()
    assert main(["convert", str(tmp_path / "scene.3dm"), str(tmp_path / "scene.3dm")]) == 2
    err = capsys.readouterr().err
    assert "4 Rhino object(s) that are not meshes" in err and err.count("\n") == 1
    assert (tmp_path / "scene.3dm").read_bytes() == before


def test_convert_result_to_3dm_with_options(tmp_path, capsys):
    p = panel_pattern()
    src = polypat.save(tmp_path / "result.usda", p)
    ref = polypat.save(tmp_path / "ref.obj", p.with_vertices(p.vertices + [0, 0, 2.0]))
    code = main(
        [
            "convert",
            str(src),
            str(tmp_path / "out.3dm"),
            "--color-by",
            "closeness",
            "--reference",
            str(ref),
            "--no-surfaces",
            "--display-mesh",
        ]
    )
    assert code == 0 and "wrote" in capsys.readouterr().out
    model, objs = objects(tmp_path / "out.3dm")
    kinds = sorted(type(g).__name__ for g, _, _ in objs)
    assert kinds == ["Mesh"] + ["PolylineCurve"] * p.n_faces
    # closeness colours: the reference lies 2 mm above every vertex, so every panel has the same value
    colors = {tuple(a.ObjectColor[:3]) for g, a, _ in objs if isinstance(g, rhino3dm.PolylineCurve)}
    assert len(colors) == 1

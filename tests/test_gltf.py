"""glTF / GLB panels: valid under the Khronos validator, one colour per panel, IDs in extras.

The pattern lies at georeferenced millimetres (2.5 km, 5.6 km from the origin).
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from _panels import panel_pattern

import polypat
from polypat import lattice
from polypat.patterns import generate
from polypat.cli import main
from polypat.errors import FormatError
from polypat.io._common import to_y_up
from polypat.io._panels import linear_to_srgb, panel_colors

ROOT = Path(__file__).resolve().parents[1]
#: where CI installs the validator (npm package gltf-validator, a gitignored folder)
VALIDATOR_PREFIX = ROOT / ".ci" / "npm"
VALIDATOR_VERSION = "2.0.0-dev.3.10"
#: georeferenced millimetres: float32 metres there step by 0.5 mm
FAR = (2.5e6, 5.6e6, 300.0)


@pytest.fixture(scope="module")
def validator():
    """A function running the Khronos glTF validator on a file and returning its report."""
    node = shutil.which("node")
    if node is None:
        pytest.skip(
            "node is not installed: the Khronos glTF validator (npm package gltf-validator) runs on node"
        )
    module = VALIDATOR_PREFIX / "node_modules" / "gltf-validator"
    if not module.is_dir():  # CI installs it beforehand; a first run without it installs it here
        npm = shutil.which("npm")
        assert npm, "node is installed but npm is not: install gltf-validator into .ci/npm by hand"
        subprocess.run(
            [
                npm,
                "install",
                "--silent",
                "--no-audit",
                "--no-fund",
                "--prefix",
                str(VALIDATOR_PREFIX),
                f"gltf-validator@{VALIDATOR_VERSION}",
            ],
            check=True,
            capture_output=True,
            timeout=300,
        )

    def run(path) -> dict:
        out = subprocess.run(
            [node, str(ROOT / "tests" / "gltf_validate.js"), str(module), str(path)],
            check=True,
            capture_output=True,
            text=True,
            timeout=120,
        )
        return json.loads(out.stdout)

    return run


def accessor(gltf: pygltflib.GLTF2, blob: bytes, index: int) -> np.ndarray:
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[acc.componentType]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    start = view.byteOffset + acc.byteOffset
    a = np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=start)
    return a.reshape(acc.count, width) if width > 1 else a


def test_glb_valid_one_colour_per_panel_ids_in_extras(tmp_path, validator):
    p = panel_pattern(offset=FAR)
    path = polypat.save(tmp_path / "panels.glb", p)
    report = validator(path)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, report[
        "issues"
    ]
    assert report["info"]["totalTriangleCount"] == int((p.face_counts - 2).sum())
    gltf = pygltflib.GLTF2.load_binary(str(path))
    blob = gltf.binary_blob()
    panels, edges = gltf.meshes
    table = panels.extras["polypat"]
    ids = list(p.face_data["polypat:panel_id"])
    assert table["fields"]["panel_id"] == ids and table["panel_count"] == p.n_faces
    assert table["fields"]["tile_type"] == list(p.face_data["polypat:tile_type"])
    assert table["fields"]["panel_type"] == p.face_data["polypat:panel_type"].tolist()
    assert np.allclose(table["fields"]["area"], p.face_areas * 1e-6, rtol=1e-12)  # m^2
    prim = panels.primitives[0]
    color = accessor(gltf, blob, prim.attributes.COLOR_0)
    tri = accessor(gltf, blob, prim.indices).reshape(-1, 3)
    corner, start = np.asarray(table["corner_start"]), np.asarray(table["triangle_start"])
    expect = panel_colors(p, "planarity")
    assert len(np.unique(expect, axis=0)) > 3  # the heat map varies over the pattern
    for f in range(p.n_faces):
        c = color[corner[f] : corner[f + 1]]
        assert np.all(c == c[0])  # one colour per panel ...
        assert np.array_equal(
            linear_to_srgb(c[0]), expect[f]
        )  # ... the renderer's, in linear space
        t = tri[start[f] : start[f + 1]]
        assert len(t) == p.face_counts[f] - 2 and t.min() >= corner[f] and t.max() < corner[f + 1]
    # metres, Y-up, relative to the node's translation (without it float32 would round by up to 0.25 mm)
    node = gltf.nodes[0]
    pos = accessor(gltf, blob, prim.attributes.POSITION).astype(np.float64) + node.translation
    assert np.abs(pos - to_y_up(p.corner_points * 1e-3)).max() < 1e-4
    # the edges, once each, as lines
    lines = edges.primitives[0]
    assert lines.mode == 1 and gltf.nodes[1].name == f"{p.name}_edges"
    assert np.array_equal(accessor(gltf, blob, lines.indices).reshape(-1, 2), p.edges)


@pytest.mark.parametrize("color_by", ["tile-type", "panel-type", "closeness"])
def test_gltf_colourings_and_json_form(tmp_path, validator, color_by):
    p = panel_pattern(mpu=None, offset=FAR)
    lift = np.random.default_rng(5).uniform(0.0, 50.0, (p.n_vertices, 1)) * [0.0, 0.0, 1.0]
    ref = p.with_vertices(p.vertices + lift) if color_by == "closeness" else None
    path = polypat.save(tmp_path / "panels.gltf", p, color_by=color_by, reference=ref)
    report = validator(path)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, report[
        "issues"
    ]
    gltf = pygltflib.GLTF2().load(str(path))
    blob = gltf.get_data_from_buffer_uri(gltf.buffers[0].uri)
    table = gltf.meshes[0].extras["polypat"]
    color = linear_to_srgb(accessor(gltf, blob, gltf.meshes[0].primitives[0].attributes.COLOR_0))
    first = color[np.asarray(table["corner_start"][:-1])]
    assert table["color_by"] == color_by
    assert np.array_equal(first, panel_colors(p, color_by, reference=ref))
    # a palette: as many colours as types; closeness to a surface 0 to 50 mm away: a heat map that varies
    assert (
        len(np.unique(first, axis=0)) == 3
        if color_by != "closeness"
        else len(np.unique(first, axis=0)) > 5
    )


def test_gltf_reads_back_as_panels(tmp_path):
    p = panel_pattern(offset=FAR)
    back = polypat.load(polypat.save(tmp_path / "p.glb", p))
    assert back.n_faces == p.n_faces and back.n_vertices == p.n_vertices
    assert back.metadata["meters_per_unit"] == 1.0 and back.metadata["source_up_axis"] == "Y"
    assert np.abs(back.vertices[back.face_indices] - p.vertices[p.face_indices] * 1e-3).max() < 1e-4
    assert list(back.face_data["polypat:panel_id"]) == list(p.face_data["polypat:panel_id"])
    assert np.array_equal(back.face_data["polypat:panel_type"], p.face_data["polypat:panel_type"])
    # a plain mesh: the IDs polypat panels gives it, tile types by degree
    q = lattice.planar("quad", 2, 2)
    plain = polypat.load(polypat.save(tmp_path / "q.glb", q, edges=False))
    assert list(plain.face_data["polypat:panel_id"]) == list(
        polypat.panels(q, sheet=(9000, 9000)).ids
    )
    assert set(plain.face_data["polypat:tile_type"]) == {"quad"}


def test_convert_result_to_glb_and_3dm(tmp_path, capsys, validator):
    src = polypat.save(tmp_path / "result.usda", panel_pattern(offset=FAR))
    assert main(["convert", str(src), str(tmp_path / "out.glb"), "--color-by", "planarity"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert validator(tmp_path / "out.glb")["issues"]["numErrors"] == 0
    assert main(["convert", str(src), str(tmp_path / "out.3dm"), "--color-by", "tile-type"]) == 0
    assert polypat.load(tmp_path / "out.3dm").n_faces == panel_pattern(offset=FAR).n_faces


def test_bad_inputs_one_line_errors_and_no_partial_files(tmp_path, capsys):
    p = panel_pattern(offset=FAR)
    out = tmp_path / "out.glb"
    out.write_bytes(b"previous")
    with pytest.raises(
        FormatError, match="unknown color_by 'heat'; choose one of planarity, closeness"
    ):
        polypat.save(out, p, color_by="heat")
    with pytest.raises(FormatError, match="needs a reference surface"):
        polypat.save(out, p, color_by="closeness")
    with pytest.raises(FormatError, match="has no faces"):
        polypat.save(out, polypat.PolyMesh(np.zeros((3, 3)), face_counts=[], face_indices=[]))
    with pytest.raises(FormatError, match="unexpected keyword"):
        polypat.save(out, p, display_mesh=True)
    assert out.read_bytes() == b"previous" and [x.name for x in tmp_path.iterdir()] == ["out.glb"]
    src = polypat.save(tmp_path / "p.usda", p)
    assert main(["convert", str(src), str(tmp_path / "c.glb"), "--display-mesh"]) == 2
    err = capsys.readouterr().err
    assert "--display-mesh applies to 3DM output only" in err and err.count("\n") == 1
    assert not (tmp_path / "c.glb").exists()


def test_panels_command_writes_3dm_and_glb_with_the_schedule_ids(tmp_path, capsys, validator):
    """polypat panels writes panels.3dm and panels.glb: the very IDs and types of its schedule and
    sheets (one ID source), the schedule's columns as user strings and extras."""
    import csv

    import ezdxf
    import rhino3dm

    p = generate(lattice.planar("hex", 4, 3), "3.4.6.4")
    p.metadata["meters_per_unit"] = 1.0
    src = polypat.save(tmp_path / "flat.usda", p)
    out = tmp_path / "panels"
    assert (
        main(["panels", str(src), "-o", str(out), "--sheet", "4x3m", "--color-by", "tile-type"])
        == 0
    )
    capsys.readouterr()
    with open(out / "schedule.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    ids = [r["id"] for r in rows]
    assert len(set(ids)) == p.n_faces
    texts = set()
    for f in out.glob("sheet_*.dxf"):
        texts |= {t.dxf.text for t in ezdxf.readfile(f).modelspace().query("TEXT[layer=='ID']")}
    assert texts == set(ids)
    # Rhino: one closed polyline per panel, named by its ID, on its tile-type layer, schedule fields
    model = rhino3dm.File3dm.Read(str(out / "panels.3dm"))
    layers = {layer.Index: layer.FullPath for layer in model.Layers}
    curves = [o for o in model.Objects if isinstance(o.Geometry, rhino3dm.PolylineCurve)]
    assert sorted(o.Attributes.Name for o in curves) == sorted(ids)
    by_id = {r["id"]: r for r in rows}
    for o in curves:
        s, r = o.Attributes, by_id[o.Attributes.Name]
        assert s.GetUserString("panel_id") == s.Name and layers[s.LayerIndex] == r["tile_type"]
        assert (
            s.GetUserString("type") == r["type"] and s.GetUserString("neighbors") == r["neighbors"]
        )
        assert float(s.GetUserString("perimeter_mm")) == pytest.approx(
            float(r["perimeter_mm"]), rel=1e-5
        )
        assert s.GetUserString("folds_deg") == r["folds_deg"]
    # glTF: valid, the same IDs in extras, with the schedule's columns
    report = validator(out / "panels.glb")
    assert report["issues"]["numErrors"] == 0, report["issues"]
    table = pygltflib.GLTF2.load_binary(str(out / "panels.glb")).meshes[0].extras["polypat"]
    assert table["fields"]["panel_id"] == [
        str(i) for i in polypat.load(out / "panels.usda").face_data["polypat:panel_id"]
    ]
    assert sorted(table["fields"]["panel_id"]) == sorted(ids)
    assert table["fields"]["type"] == [by_id[i]["type"] for i in table["fields"]["panel_id"]]
    assert table["color_by"] == "tile-type"


def test_closeness_colours_match_the_renderer_and_a_reference_path(tmp_path):
    """The panel formats colour closeness below polypat.io (polypat.colormaps with
    ReferenceSurface.closeness); the renderer measures it with polypat.metrics.compute: the same
    colours. polypat.save reads a reference path; the writers themselves take surfaces only."""
    from polypat.io.gltf import write_gltf
    from polypat.render import face_colors

    p = panel_pattern(mpu=None)
    lift = np.random.default_rng(7).uniform(0.0, 50.0, (p.n_vertices, 1)) * [0.0, 0.0, 1.0]
    ref = p.with_vertices(p.vertices + lift)
    colors = panel_colors(p, "closeness", reference=ref)
    assert np.array_equal(colors, face_colors(p, "closeness", reference=ref)[0])
    assert len(np.unique(colors, axis=0)) > 5
    ref_path = polypat.save(tmp_path / "ref.obj", ref)
    by_mesh = polypat.save(tmp_path / "mesh.gltf", p, color_by="closeness", reference=ref)
    by_path = polypat.save(tmp_path / "path.gltf", p, color_by="closeness", reference=ref_path)
    assert by_mesh.read_bytes() == by_path.read_bytes()
    with pytest.raises(FormatError, match="take the reference surface as a mesh"):
        write_gltf(tmp_path / "direct.gltf", [p], color_by="closeness", reference=str(ref_path))
    assert not (tmp_path / "direct.gltf").exists()

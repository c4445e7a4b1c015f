"""USD: round trips, stage metadata, units and up axis, subsets, the schema with and without registration."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import polypat
from polypat import FormatError, PolyMesh
from polypat.io import usd_schema

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdValidation, Vt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def sample_mesh(name="pattern") -> PolyMesh:
    """A triangle, a quad and a pentagon with attributes of every supported kind."""
    rng = np.random.default_rng(1)
    V = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [1, 1, 0],
            [0, 1, 0],
            [2, 0, 0.5],
            [2.2, 1, 0.3],
            [1.5, 2, 0.1],
            [0.5, 2.2, 0.2],
        ]
    ) + np.array([1e5, 2e5, 0.1])  # large site coordinates
    faces = [[0, 1, 2], [1, 4, 5, 2], [2, 5, 6, 7, 3]]
    return PolyMesh(
        V,
        faces,
        name=name,
        vertex_data={
            "polypat:weight": rng.random(8),
            "uv": rng.random((8, 2)),
            "tensor": rng.random((8, 2, 3)),
            "polypat:source_kind": np.arange(8, dtype=np.int8),
            "flag": np.arange(8) % 2 == 0,
        },
        face_data={
            "polypat:tile_type": np.array(["face-triangle", "edge-quad", "vertex-pentagon"]),
            "polypat:planarity": np.array([0.0, 1e-3, 2e-3]),
            "id": np.array([7, 8, 9]),
            "label": np.array(["a", "b", "c"]),
            "displayColor": rng.random((3, 3)).astype(np.float32),
        },
        corner_data={"st": rng.random((12, 2)).astype(np.float32), "k": np.arange(12)},
        metadata={
            "pattern": "3.4.6.4",
            "operator": "expand",
            "base_kind": "hex",
            "provenance": {"base": "hex_patch", "options": {"t": 0.5}},
            "note": [1, 2.5, "x"],
            "symmetry": {
                "kinds": ["vertex", "face"],
                "centers": rng.random((2, 3)),
                "center_kinds": [0, 1],
                "pairs": [[0, 2], [1, 3]],
                "pair_centers": [0, 1],
                "strip_ids": [0, 0, 1],
                "weights": {"vertex": 1.0},
            },
        },
    )


def validation_errors(path) -> list[str]:
    stage = Usd.Stage.Open(str(path))
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    )
    return [
        f"{e.GetName()}: {e.GetMessage()}"
        for e in ctx.Validate(stage)
        if e.GetType() == UsdValidation.ValidationErrorType.Error
    ]


def assert_same(a: PolyMesh, b: PolyMesh, exact_points=True):
    assert b.name == a.name
    assert b.face_counts.tolist() == a.face_counts.tolist()
    assert b.face_indices.tolist() == a.face_indices.tolist()
    if exact_points:
        assert np.array_equal(b.vertices, a.vertices)
    else:
        assert np.allclose(b.vertices, a.vertices, rtol=1e-6)
    for kind in ("vertex", "face", "corner"):
        da, db = getattr(a, f"{kind}_data"), getattr(b, f"{kind}_data")
        assert set(db) == set(da), kind
        for k in da:
            assert db[k].shape == np.asarray(da[k]).shape, (kind, k)
            if db[k].dtype.kind in "US":
                assert db[k].tolist() == np.asarray(da[k]).tolist()
            else:
                assert np.array_equal(db[k], da[k]), (kind, k)


@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usd"])
def test_round_trip_every_attribute(tmp_path, ext):
    m = sample_mesh()
    path = tmp_path / f"p{ext}"
    polypat.save(path, [m, m.copy(name="second")], meters_per_unit=0.001)
    meshes = polypat.load_all(path)
    assert [x.name for x in meshes] == ["pattern", "second"]
    back = meshes[0]
    assert_same(m, back)
    md = back.metadata
    assert md["prim_path"] == "/World/pattern" and md["meters_per_unit"] == 0.001
    assert md["pattern"] == "3.4.6.4" and md["operator"] == "expand" and md["note"] == [1, 2.5, "x"]
    assert md["provenance"] == {"base": "hex_patch", "options": {"t": 0.5}}
    sym = md["symmetry"]
    assert sym["kinds"] == ["vertex", "face"] and sym["pairs"].tolist() == [[0, 2], [1, 3]]
    # in the prim's space (its translate carries the position far from the origin), read in world space
    assert np.allclose(sym["centers"], m.metadata["symmetry"]["centers"], rtol=0, atol=1e-9)
    assert sym["strip_ids"].tolist() == [0, 0, 1] and sym["weights"] == {"vertex": 1.0}
    assert not validation_errors(path)
    # in-memory metadata of the source mesh is untouched by writing
    assert "prim_path" not in m.metadata


@pytest.mark.parametrize("ext", [".usda", ".usdc"])
def test_integer_and_half_attribute_dtypes_survive(tmp_path, ext):
    # before: every integer attribute came back int64 (int8 provenance tags, uint8 flags ...)
    from polypat import lattice

    m = lattice.planar("quad", 3, 3)
    nv, nf = m.n_vertices, m.n_faces
    data = {
        "vertex": {
            "i8": np.arange(nv, dtype=np.int8) - 8,
            "i16": np.arange(nv, dtype=np.int16) * -300,
            "u32": np.arange(nv, dtype=np.uint32) + 2**31,
            "u64": np.arange(nv, dtype=np.uint64) + 2**63,
            "h": np.linspace(0, 1, nv).astype(np.float16),
            "i64": np.arange(nv) * 2**40,
        },
        "face": {
            "polypat:source_kind": np.arange(nf, dtype=np.int8),
            "u8": np.arange(nf, dtype=np.uint8) * 20,
            "u8x2": np.arange(2 * nf, dtype=np.uint8).reshape(nf, 2),
            "u16": np.arange(nf, dtype=np.uint16) * 7000,
            "i32x3": np.arange(3 * nf, dtype=np.int32).reshape(nf, 3) - 5,
            "i64": np.arange(nf),
        },
    }
    m = m.copy(vertex_data=data["vertex"], face_data=data["face"])
    polypat.save(tmp_path / f"m{ext}", m)
    back = polypat.load(tmp_path / f"m{ext}")
    for kind, attrs in data.items():
        got = getattr(back, f"{kind}_data")
        for key, arr in attrs.items():
            assert got[key].dtype == arr.dtype and got[key].shape == arr.shape, (
                kind,
                key,
                got[key].dtype,
            )
            assert np.array_equal(got[key], arr), (kind, key)
    stage = Usd.Stage.Open(str(tmp_path / f"m{ext}"))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar
    assert primvar("u8").GetTypeName() == Sdf.ValueTypeNames.UCharArray  # the narrowest native type
    assert primvar("u32").GetTypeName() == Sdf.ValueTypeNames.UIntArray
    assert not validation_errors(tmp_path / f"m{ext}")


def test_stage_layout_and_mesh_attributes(tmp_path):
    path = tmp_path / "p.usda"
    polypat.save(path, sample_mesh())
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert stage.GetDefaultPrim().IsA(UsdGeom.Xform)
    um = UsdGeom.Mesh(stage.GetPrimAtPath("/World/pattern"))
    assert um.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
    assert um.GetOrientationAttr().Get() == UsdGeom.Tokens.rightHanded
    assert list(um.GetFaceVertexCountsAttr().Get()) == [3, 4, 5]
    ext = np.asarray(um.GetExtentAttr().Get())
    P = np.asarray(um.GetPointsAttr().Get())
    assert np.all(P >= ext[0]) and np.all(P <= ext[1])
    pv = UsdGeom.PrimvarsAPI(um)
    assert pv.GetPrimvar("polypat:planarity").GetInterpolation() == UsdGeom.Tokens.uniform
    assert pv.GetPrimvar("polypat:weight").GetInterpolation() == UsdGeom.Tokens.vertex
    assert pv.GetPrimvar("st").GetInterpolation() == UsdGeom.Tokens.faceVarying
    assert pv.GetPrimvar("displayColor").GetTypeName() == Sdf.ValueTypeNames.Color3fArray
    assert pv.GetPrimvar("label").GetTypeName() == Sdf.ValueTypeNames.StringArray
    # large site coordinates: the mesh's own translate (double) carries them, the float32 points
    # and their exact float64 copy are relative to it, so every USD tool sees the mesh to ~1e-7
    ops = UsdGeom.Xformable(um).GetOrderedXformOps()
    assert [op.GetOpType() for op in ops] == [UsdGeom.XformOp.TypeTranslate]
    assert ops[0].GetPrecision() == UsdGeom.XformOp.PrecisionDouble
    t = np.asarray(ops[0].Get())
    assert t.tolist() == [
        100001.0,
        200001.0,
        0.0,
    ]  # bounding-box center rounded to the mesh's size scale
    dp = np.asarray(stage.GetPrimAtPath("/World/pattern").GetAttribute("polypat:points").Get())
    assert np.array_equal(dp + t, sample_mesh().vertices)
    W = np.asarray(UsdGeom.XformCache().GetLocalToWorldTransform(um.GetPrim())).reshape(4, 4)
    assert np.abs(P.astype(np.float64) @ W[:3, :3] + W[3, :3] - sample_mesh().vertices).max() < 1e-6
    assert np.array_equal(polypat.load(path, validate=False).vertices, sample_mesh().vertices)


def test_tile_types_as_subsets(tmp_path):
    path = tmp_path / "p.usda"
    m = sample_mesh()
    tiles = np.array(["hex", "quad", "hex"])
    m.face_data["polypat:tile_type"] = tiles
    polypat.save(path, m)
    stage = Usd.Stage.Open(str(path))
    um = UsdGeom.Mesh(stage.GetPrimAtPath("/World/pattern"))
    subsets = UsdGeom.Subset.GetGeomSubsets(um, UsdGeom.Tokens.face, "polypat:tileType")
    got = {s.GetPrim().GetName(): list(s.GetIndicesAttr().Get()) for s in subsets}
    assert got == {"tile_hex": [0, 2], "tile_quad": [1]}
    assert UsdGeom.Subset.GetFamilyType(um, "polypat:tileType") == UsdGeom.Tokens.partition
    pv = UsdGeom.PrimvarsAPI(um).GetPrimvar("polypat:tile_type")
    assert pv.GetInterpolation() == UsdGeom.Tokens.uniform and list(pv.Get()) == tiles.tolist()
    assert polypat.load(path).face_data["polypat:tile_type"].tolist() == tiles.tolist()
    assert not validation_errors(path)
    # a file with the subsets only (another tool dropped the primvar): read from the subsets
    pv.GetAttr().Clear()
    stage.GetRootLayer().Save()
    del stage, um, pv, subsets
    assert polypat.load(path).face_data["polypat:tile_type"].tolist() == tiles.tolist()


def test_schema_applied_and_typed(tmp_path):
    assert usd_schema.status() == "registered"
    path = tmp_path / "p.usda"
    polypat.save(path, sample_mesh())
    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath("/World/pattern")
    assert prim.HasAPI("PolypatPatternAPI") and prim.HasAPI("PolypatSymmetryAPI")
    assert prim.GetAttribute("polypat:pattern:name").Get() == "3.4.6.4"
    assert prim.GetAttribute("polypat:pattern:baseKind").Get() == "hex"
    assert prim.GetAttribute("polypat:symmetry:pairs").GetTypeName() == Sdf.ValueTypeNames.Int2Array
    defn = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("PolypatPatternAPI")
    assert "polypat:pattern:provenance" in defn.GetPropertyNames()
    # schema fallbacks exist for unauthored values
    plain = Usd.Stage.CreateInMemory()
    p = UsdGeom.Mesh.Define(plain, "/m").GetPrim()
    p.ApplyAPI("PolypatPatternAPI")
    assert p.GetAttribute("polypat:pattern:baseKind").Get() == "unknown"


def test_names_and_attribute_keys_that_are_not_identifiers(tmp_path):
    path = tmp_path / "names.usda"
    m = PolyMesh(
        np.eye(3),
        [[0, 1, 2]],
        name="base mesh (v2)",
        vertex_data={"id": [1, 2, 3], "a b": [1.0, 2, 3]},
        face_data={"id": [7]},
        corner_data={"id": [4, 5, 6]},
    )
    polypat.save(path, [m, m, m.copy(name=None)])
    meshes = polypat.load_all(path)
    assert [x.metadata["prim_path"] for x in meshes] == [
        "/World/base_mesh__v2_",
        "/World/base_mesh__v2__1",
        "/World/mesh",
    ]
    assert [x.name for x in meshes] == ["base mesh (v2)", "base mesh (v2)", "mesh"]
    r = meshes[0]
    assert r.vertex_data["id"].tolist() == [1, 2, 3] and r.vertex_data["a b"].tolist() == [1, 2, 3]
    assert r.face_data["id"].tolist() == [7] and r.corner_data["id"].tolist() == [4, 5, 6]
    assert not validation_errors(path)


def test_meshes_without_pattern_get_no_schema(tmp_path):
    path = tmp_path / "plain.usda"
    polypat.save(path, PolyMesh(np.eye(3), [[0, 1, 2]], name="t"))
    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath("/World/t")
    assert prim.GetAppliedSchemas() == []


def test_pattern_metadata_from_other_tools_is_read(tmp_path):
    """A stage authored without polypat's JSON metadata: the schema attributes fill metadata."""
    path = tmp_path / "foreign.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    um = UsdGeom.Mesh.Define(stage, "/m")
    um.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (0, 1, 0)]))
    um.CreateFaceVertexCountsAttr(Vt.IntArray([3]))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2]))
    um.GetPrim().ApplyAPI("PolypatPatternAPI")
    um.GetPrim().GetAttribute("polypat:pattern:name").Set("4.8.8")
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    assert m.metadata["pattern"] == "4.8.8" and "operator" not in m.metadata


def _run(code: str, env_extra: dict, cwd) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    env.update(env_extra)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


CHILD = """
import json, sys
{pre}
import polypat
from pxr import Usd
stage = Usd.Stage.Open(sys.argv[1] if len(sys.argv) > 1 else {src!r})
prim = stage.GetPrimAtPath('/World/pattern')
m = polypat.load({src!r})
polypat.save({dst!r}, m)
print(json.dumps({{'status': polypat.io.usd_schema.status(), 'has_api': prim.HasAPI('PolypatPatternAPI'),
    'name': prim.GetAttribute('polypat:pattern:name').Get(), 'pattern': m.metadata['pattern'],
    'pairs': m.metadata['symmetry']['pairs'].tolist(), 'tiles': m.face_data['polypat:tile_type'].tolist()}}))
"""


def test_file_opens_without_the_schema(tmp_path):
    """Same file, schema unregistered (POLYPAT_NO_USD_SCHEMA=1): values read, HasAPI False, same output."""
    src = tmp_path / "with.usda"
    polypat.save(src, sample_mesh())
    res = _run(
        CHILD.format(pre="", src=str(src), dst=str(tmp_path / "a.usda")),
        {"POLYPAT_NO_USD_SCHEMA": "1"},
        tmp_path,
    )
    assert res["status"] == "disabled" and res["has_api"] is False
    assert res["name"] == "3.4.6.4" and res["pattern"] == "3.4.6.4"
    assert res["pairs"] == [[0, 2], [1, 3]] and res["tiles"][1] == "edge-quad"
    # written without the schema: the same scene description as with it, still validator-clean
    polypat.save(tmp_path / "b.usda", polypat.load(src))
    assert (tmp_path / "a.usda").read_text() == (tmp_path / "b.usda").read_text()
    assert not validation_errors(tmp_path / "a.usda")


def test_registration_too_late_falls_back(tmp_path):
    """pxr builds its schema registry before polypat is imported: writing still applies the schemas."""
    src = tmp_path / "with.usda"
    polypat.save(src, sample_mesh())
    pre = "from pxr import Usd\nUsd.SchemaRegistry()"
    res = _run(CHILD.format(pre=pre, src=str(src), dst=str(tmp_path / "late.usda")), {}, tmp_path)
    assert res["status"] == "unregistered" and res["pattern"] == "3.4.6.4"
    polypat.save(tmp_path / "b.usda", polypat.load(src))
    assert (tmp_path / "late.usda").read_text() == (tmp_path / "b.usda").read_text()


def test_registration_after_pxr_import_uses_plug(tmp_path):
    code = (
        "import json\nfrom pxr import Usd\nimport polypat\n"
        "print(json.dumps({'m': polypat.io.usd_schema.register(), 's': polypat.io.usd_schema.status()}))"
    )
    res = _run(code, {}, tmp_path)
    assert res == {"m": "plug", "s": "registered"}


def test_import_polypat_does_not_load_pxr(tmp_path):
    code = "import json, sys, polypat\nprint(json.dumps(sorted(m for m in sys.modules if m.startswith('pxr'))))"
    assert _run(code, {}, tmp_path) == []


def test_generated_schema_files_are_current(tmp_path):
    pytest.importorskip("jinja2")  # usdGenSchema needs it
    for name in ("schema.usda", "generatedSchema.usda", "plugInfo.json"):
        shutil.copy(ROOT / "schemas" / name, tmp_path / name)
    out = subprocess.run(
        [sys.executable, "-m", "pxr.Usd.usdGenSchema", "-v", "-q", "schema.usda", "."],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def _foreign_stage(path, up="Y", mpu=0.01, orientation="rightHanded", xform=None):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    root = UsdGeom.Xform.Define(stage, "/Root")
    if xform is not None:
        root.AddTranslateOp().Set(Gf.Vec3d(*xform))
    stage.SetDefaultPrim(root.GetPrim())
    um = UsdGeom.Mesh.Define(stage, "/Root/quad")
    um.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (100, 0, 0), (100, 0, -100), (0, 0, -100)]))
    um.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
    um.CreateOrientationAttr(orientation)
    stage.GetRootLayer().Save()


def test_y_up_centimeters_are_converted(tmp_path):
    path = tmp_path / "rhino.usda"
    _foreign_stage(path)
    m = polypat.load(path)
    # Y-up (x, y, z) -> Z-up (x, -z, y): the quad lies in the Y-up ground plane, so in z = 0 now
    assert np.allclose(m.vertices, [[0, 0, 0], [100, 0, 0], [100, 100, 0], [0, 100, 0]])
    assert np.allclose(m.face_normals, [0, 0, 1])  # the Y-up normal (0, 1, 0) becomes +z
    assert m.metadata["meters_per_unit"] == 0.01 and m.metadata["source_up_axis"] == "Y"
    meters = polypat.load(path, units="m")
    assert (
        np.allclose(meters.vertices, m.vertices * 0.01)
        and meters.metadata["meters_per_unit"] == 1.0
    )
    mm = polypat.load(path, units=0.001)
    assert np.allclose(mm.vertices, m.vertices * 10)
    with pytest.raises(FormatError, match="unknown unit"):
        polypat.load(path, units="furlong")
    # writing keeps the unit the mesh came in
    out = tmp_path / "out.usda"
    polypat.save(out, m)
    assert UsdGeom.GetStageMetersPerUnit(Usd.Stage.Open(str(out))) == 0.01


def test_a_stage_without_meters_per_unit_says_what_was_assumed(tmp_path, caplog):
    """USD reads a stage that authors no metersPerUnit as centimetres; a reference exported that way
    next to a pattern in metres is scaled by 0.01, and the warning says so and how to relabel it."""
    from polypat.io import match_units

    path = tmp_path / "export.usda"
    _foreign_stage(path, up="Z")
    layer = Sdf.Layer.FindOrOpen(str(path))
    layer.pseudoRoot.ClearInfo("metersPerUnit")
    layer.Save()
    assert not Usd.Stage.Open(str(path)).HasAuthoredMetadata("metersPerUnit")
    ref = polypat.load(path)
    assert ref.metadata["meters_per_unit"] == 0.01 and ref.metadata["usd_units_fallback"] is True
    assert (
        "usd_units_fallback" not in polypat.load(path, units="m").metadata
    )  # converted on request
    authored = tmp_path / "authored.usda"
    _foreign_stage(authored, up="Z")
    assert "usd_units_fallback" not in polypat.load(authored).metadata
    pattern = ref.copy()
    pattern.metadata = {"meters_per_unit": 1.0}
    with caplog.at_level("WARNING", logger="polypat"):
        scaled = match_units(ref, pattern)
    assert np.allclose(scaled.vertices, ref.vertices * 0.01)
    msg = " ".join(r.getMessage() for r in caplog.records)
    assert "authors no metersPerUnit" in msg and "--meters-per-unit" in msg
    # relabelled by convert: no scaling, no warning
    fixed = tmp_path / "fixed.usda"
    polypat.save(fixed, ref, meters_per_unit=1.0)
    caplog.clear()
    again = polypat.load(fixed)
    assert (
        "usd_units_fallback" not in again.metadata
        and UsdGeom.GetStageMetersPerUnit(Usd.Stage.Open(str(fixed))) == 1.0
    )
    with caplog.at_level("WARNING", logger="polypat"):
        assert np.allclose(match_units(again, pattern).vertices, ref.vertices)
    assert not caplog.records


def _y_up(V):
    """Z-up -> Y-up: (x, y, z) -> (x, z, -y)."""
    return np.stack([V[:, 0], V[:, 2], -V[:, 1]], axis=1)


def test_y_up_input_is_written_back_y_up(tmp_path):
    # before: written Z-up, so a result referenced back into the Y-up scene lay on its side
    base = polypat.load(
        Path(__file__).parents[1] / "samples" / "meshes" / "hex_patch.usda", "hex_patch"
    )
    path = tmp_path / "scene.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    um = UsdGeom.Mesh.Define(stage, "/Scene/base")
    um.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(_y_up(base.vertices).astype(np.float32)))
    um.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(base.face_counts.astype(np.int32)))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(base.face_indices.astype(np.int32)))
    stage.GetRootLayer().Save()
    pattern = polypat.generate(
        polypat.load(path), "3.6.3.6"
    )  # read Z-up; the pattern keeps the frame
    out = tmp_path / "pattern.usda"
    polypat.save(out, pattern)
    written = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(written) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(written) == 0.01
    points = np.asarray(
        UsdGeom.Mesh(written.GetPrimAtPath("/World/" + pattern.name)).GetPointsAttr().Get()
    )
    assert np.allclose(points, _y_up(pattern.vertices), atol=1e-4)  # in the scene's own frame
    assert not validation_errors(out)
    assert np.array_equal(polypat.load(out).vertices, pattern.vertices)
    polypat.save(tmp_path / "z.usda", pattern, up_axis="Z")  # still a choice
    assert UsdGeom.GetStageUpAxis(Usd.Stage.Open(str(tmp_path / "z.usda"))) == UsdGeom.Tokens.z


def test_y_up_obj_reference_for_a_y_up_stage_names_the_up_axis(tmp_path):
    # before: "... are both in the same place and the same units?" and no more
    x, y = np.meshgrid(np.linspace(0, 10, 11), np.linspace(0, 6, 7))
    V = np.stack([x.ravel(), y.ravel(), 0.05 * (x.ravel() - 5) ** 2 + 8], axis=1)
    quads = [
        [r * 11 + c, r * 11 + c + 1, (r + 1) * 11 + c + 1, (r + 1) * 11 + c]
        for r in range(6)
        for c in range(10)
    ]
    tris = [t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]
    polypat.save(
        tmp_path / "ref.obj", PolyMesh(_y_up(V), tris)
    )  # the Y-up scene's coordinates, no up axis
    polypat.save(tmp_path / "pattern.usda", PolyMesh(V, quads, name="p"), up_axis="Y")
    pattern, ref = (
        polypat.load(tmp_path / "pattern.usda"),
        polypat.load_reference(tmp_path / "ref.obj"),
    )
    with pytest.raises(
        polypat.PolypatError, match="fit turned 90 degrees about x: the reference looks Y-up"
    ):
        polypat.optimize(pattern, ref, iterations=1)
    warnings = polypat.metrics.compute(pattern, ref).warnings
    assert len(warnings) == 1 and "the reference looks Y-up and the pattern Z-up" in warnings[0]
    polypat.optimize(
        polypat.load(tmp_path / "pattern.usda").with_vertices(_y_up(V)), ref, iterations=1
    )


def test_up_axis_y_reads_an_axisless_file_and_writes_every_format_back_y_up(tmp_path):
    # before: an OBJ from a Y-up scene (Maya, Houdini) gave USD outputs that said upAxis Z, so the
    # result referenced back into the scene lay on its side; only a Y-up USD stage was turned
    x, y = np.meshgrid(np.linspace(0, 4, 5), np.linspace(0, 3, 4))
    V = np.stack([x.ravel(), y.ravel(), 0.1 * x.ravel() ** 2 + 2], axis=1)  # Z-up: z is the height
    quads = [
        [r * 5 + c, r * 5 + c + 1, (r + 1) * 5 + c + 1, (r + 1) * 5 + c]
        for r in range(3)
        for c in range(4)
    ]
    scene = _y_up(V)  # the Y-up scene's coordinates: y is the height
    normals = np.tile([[0.0, 1.0, 0.0]], (len(quads) * 4, 1))
    polypat.save(tmp_path / "in.obj", PolyMesh(scene, quads, corner_data={"normal": normals}))
    m = polypat.load(tmp_path / "in.obj", up_axis="y")
    assert np.allclose(m.vertices, V) and m.metadata["source_up_axis"] == "Y"
    assert np.allclose(m.corner_data["normal"], [0, 0, 1])  # normals turned with the points
    assert np.array_equal(polypat.load(tmp_path / "in.obj", up_axis="z").vertices, scene)
    for suffix in (".obj", ".ply", ".off"):
        polypat.save(tmp_path / f"out{suffix}", m)
        assert np.allclose(
            polypat.load(tmp_path / f"out{suffix}").vertices, scene
        )  # the scene's frame
    assert np.allclose(polypat.load(tmp_path / "out.obj").corner_data["normal"], [0, 1, 0])
    polypat.save(tmp_path / "out.usda", m)
    stage = Usd.Stage.Open(str(tmp_path / "out.usda"))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    points = np.asarray(UsdGeom.Mesh(stage.GetPrimAtPath("/World/" + m.name)).GetPointsAttr().Get())
    assert np.allclose(points, scene, atol=1e-5) and not validation_errors(tmp_path / "out.usda")
    back = polypat.load(
        tmp_path / "out.usda", up_axis="y"
    )  # the stage says Y: kept, not turned twice
    assert np.allclose(back.vertices, V)
    assert (
        polypat.load_reference(tmp_path / "in.obj", up_axis="y").metadata["source_up_axis"] == "Y"
    )


def test_up_axis_that_contradicts_the_file_is_a_one_line_error(tmp_path):
    polypat.save(tmp_path / "z.usda", PolyMesh(np.eye(3), [[0, 1, 2]], name="t"))
    with pytest.raises(
        polypat.MeshError, match=r"z\.usda: the file is Z-up \(it records its up axis\), not Y-up"
    ):
        polypat.load(tmp_path / "z.usda", up_axis="y")
    assert polypat.load(tmp_path / "z.usda", up_axis="Z").metadata["source_up_axis"] == "Z"
    polypat.save(tmp_path / "t.obj", PolyMesh(np.eye(3), [[0, 1, 2]]))
    with pytest.raises(polypat.MeshError, match="unknown up axis 'x'"):
        polypat.load(tmp_path / "t.obj", up_axis="x")


def test_cli_up_axis_y_keeps_a_y_up_scene_y_up(tmp_path):
    x, y = np.meshgrid(np.linspace(0, 6, 13), np.linspace(0, 6, 13))
    V = np.stack(
        [x.ravel(), y.ravel(), 0.04 * (x.ravel() - 3) ** 2 + 0.03 * (y.ravel() - 3) ** 2], axis=1
    )
    quads = [
        [r * 13 + c, r * 13 + c + 1, (r + 1) * 13 + c + 1, (r + 1) * 13 + c]
        for r in range(12)
        for c in range(12)
    ]
    tris = [t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]
    polypat.save(tmp_path / "ref.obj", PolyMesh(_y_up(V), tris))
    sub = [q for q in quads if max(q) < 13 * 12 and q[0] % 2 == 0 and (q[0] // 13) % 2 == 0]
    keep = np.unique(np.concatenate(sub))
    remap = -np.ones(len(V), int)
    remap[keep] = np.arange(len(keep))
    polypat.save(
        tmp_path / "pattern.obj", PolyMesh(_y_up(V[keep] + [0, 0, 0.01]), remap[np.array(sub)])
    )
    cmd = [
        sys.executable,
        "-m",
        "polypat",
        "optimize",
        str(tmp_path / "pattern.obj"),
        "--reference",
        str(tmp_path / "ref.obj"),
        "--iterations",
        "3",
        "--quiet",
    ]
    r = subprocess.run(
        cmd + ["--up-axis", "y", "-o", str(tmp_path / "out.usda")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    stage = Usd.Stage.Open(str(tmp_path / "out.usda"))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    mesh = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    points = np.asarray(UsdGeom.Mesh(mesh).GetPointsAttr().Get())
    assert np.abs(points - _y_up(V[keep])).max() < 0.05  # on the scene's surface, in its frame
    r = subprocess.run(
        cmd + ["--up-axis", "y", "-o", str(tmp_path / "out.obj")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert np.abs(polypat.load(tmp_path / "out.obj").vertices - _y_up(V[keep])).max() < 0.05
    r = subprocess.run(
        cmd
        + [
            "--up-axis",
            "y",
            "-o",
            str(tmp_path / "again.usda"),
            "--reference",
            str(tmp_path / "out.usda"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr  # the Y-up stage says Y itself: --up-axis y agrees
    polypat.save(tmp_path / "ref_z.usda", PolyMesh(V, tris, name="ref"))
    r = subprocess.run(
        cmd
        + [
            "--up-axis",
            "y",
            "-o",
            str(tmp_path / "bad.usda"),
            "--reference",
            str(tmp_path / "ref_z.usda"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0 and not (tmp_path / "bad.usda").exists()
    assert r.stderr.count("\n") == 1 and "ref_z.usda: the file is Z-up" in r.stderr, r.stderr


def test_hole_faces_are_no_panels_and_are_written_back(tmp_path):
    # before: hole faces were read (and optimized) as panels, and written back without holeIndices
    x, y = np.meshgrid(np.arange(5.0), np.arange(5.0))
    V = np.stack([x.ravel(), y.ravel(), 0.02 * x.ravel() ** 2], axis=1)
    quads = [
        [r * 5 + c, r * 5 + c + 1, (r + 1) * 5 + c + 1, (r + 1) * 5 + c]
        for r in range(4)
        for c in range(4)
    ]
    path = tmp_path / "roof.usda"
    stage = Usd.Stage.CreateNew(str(path))
    um = UsdGeom.Mesh.Define(stage, "/roof")
    um.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(V.astype(np.float32)))
    um.CreateFaceVertexCountsAttr(Vt.IntArray([4] * 16))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([int(i) for q in quads for i in q]))
    um.CreateHoleIndicesAttr(Vt.IntArray([5, 15]))  # an opening inside, and a corner panel left out
    api = UsdGeom.PrimvarsAPI(um)
    api.CreatePrimvar("panel", Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.uniform).Set(
        Vt.IntArray(list(range(16)))
    )
    api.CreatePrimvar("corner", Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.faceVarying).Set(
        Vt.FloatArray([float(i) for i in range(64)])
    )
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    keep = [f for f in range(16) if f not in (5, 15)]
    assert m.n_faces == 14 and m.face_indices.tolist() == [i for f in keep for i in quads[f]]
    assert m.face_data["panel"].tolist() == keep
    assert m.corner_data["corner"].tolist() == [4.0 * f + k for f in keep for k in range(4)]
    out = tmp_path / "out.usda"
    moved = m.with_vertices(m.vertices + [0, 0, 0.5])  # what optimize returns: same vertices, moved
    moved.face_data["polypat:tile_type"] = np.array(["quad"] * 14)
    polypat.save(out, moved)
    written_stage = Usd.Stage.Open(str(out))
    written = UsdGeom.Mesh(written_stage.GetPrimAtPath("/World/roof"))
    assert list(written.GetHoleIndicesAttr().Get()) == [14, 15]
    assert list(written.GetFaceVertexIndicesAttr().Get())[-8:] == quads[5] + quads[15]
    assert not validation_errors(out)
    back = polypat.load(out)
    assert back.face_indices.tolist() == m.face_indices.tolist()
    assert back.metadata["usd_holes"] == m.metadata["usd_holes"]
    assert back.face_data["panel"].tolist() == keep


def test_primvar_role_types_and_indices_survive(tmp_path):
    # before: texCoord2f[] st came back float2[], indexed primvars expanded
    quads = [[0, 1, 4, 3], [1, 2, 5, 4]]
    path = tmp_path / "uv.usda"
    stage = Usd.Stage.CreateNew(str(path))
    um = UsdGeom.Mesh.Define(stage, "/m")
    um.CreatePointsAttr(
        Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (1, 1, 0), (2, 1, 0)])
    )
    um.CreateFaceVertexCountsAttr(Vt.IntArray([4, 4]))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([i for q in quads for i in q]))
    api = UsdGeom.PrimvarsAPI(um)
    st = api.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
    st.Set(Vt.Vec2fArray([(0, 0), (1, 0), (1, 1), (0, 1)]))
    st.SetIndices(Vt.IntArray([0, 1, 2, 3, 0, 1, 2, 3]))
    api.CreatePrimvar("rest", Sdf.ValueTypeNames.Point3fArray, UsdGeom.Tokens.vertex).Set(
        um.GetPointsAttr().Get()
    )
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    out = tmp_path / "out.usda"
    polypat.save(
        out, m.with_vertices(m.vertices + [0, 0, 1])
    )  # optimize's case: the same vertex count
    written_stage = Usd.Stage.Open(str(out))
    written = UsdGeom.PrimvarsAPI(written_stage.GetPrimAtPath("/World/m"))
    st2, rest2 = written.GetPrimvar("st"), written.GetPrimvar("rest")
    assert str(st2.GetTypeName()) == "texCoord2f[]" and str(rest2.GetTypeName()) == "point3f[]"
    assert list(st2.GetIndices()) == [0, 1, 2, 3, 0, 1, 2, 3]
    assert np.array_equal(np.asarray(st2.Get()), np.asarray(st.Get()))
    assert not validation_errors(out)
    assert np.array_equal(polypat.load(out).corner_data["st"], m.corner_data["st"])


def test_left_handed_and_transforms_are_baked(tmp_path):
    path = tmp_path / "lh.usda"
    _foreign_stage(path, up="Z", mpu=1.0, orientation="leftHanded", xform=(10, 0, 0))
    m = polypat.load(path)
    assert m.vertices[:, 0].min() == 10  # the parent's translation is applied
    # left-handed -> re-ordered so that the right-hand rule gives the same side
    assert m.face_indices.tolist() == [0, 3, 2, 1]


def test_instanced_meshes_are_read_with_their_transforms(tmp_path):
    path = tmp_path / "inst.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    proto = UsdGeom.Xform.Define(stage, "/Proto")
    um = UsdGeom.Mesh.Define(stage, "/Proto/panel")
    um.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (0, 1, 0)]))
    um.CreateFaceVertexCountsAttr(Vt.IntArray([3]))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2]))
    proto.GetPrim().SetSpecifier(Sdf.SpecifierClass)
    for k in range(2):
        inst = UsdGeom.Xform.Define(stage, f"/World/p{k}")
        inst.AddTranslateOp().Set(Gf.Vec3d(5.0 * (k + 1), 0, 0))
        inst.GetPrim().GetReferences().AddInternalReference("/Proto")
        inst.GetPrim().SetInstanceable(True)
    stage.GetRootLayer().Save()
    meshes = polypat.load_all(path)
    assert [m.metadata["prim_path"] for m in meshes] == ["/World/p0/panel", "/World/p1/panel"]
    assert [m.vertices[0, 0] for m in meshes] == [5.0, 10.0]


def test_y_up_write(tmp_path):
    path = tmp_path / "y.usda"
    m = PolyMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], name="t")
    polypat.save(path, m, up_axis="Y")
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert np.allclose(polypat.load(path).vertices, m.vertices)


def test_history_as_time_samples(tmp_path):
    path = tmp_path / "hist.usda"
    m = PolyMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], name="t")
    frames = [m.vertices + [0, 0, k + 0.1] for k in range(3)]
    polypat.save(path, [m, m.copy(name="other")], history={"t": frames})
    stage = Usd.Stage.Open(str(path))
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 2)
    points = stage.GetPrimAtPath("/World/t").GetAttribute("points")
    assert points.GetTimeSamples() == [0, 1, 2]
    assert stage.GetPrimAtPath("/World/other").GetAttribute("points").GetTimeSamples() == []
    assert np.array_equal(
        polypat.load(path, "t").vertices, m.vertices
    )  # the default value: the result
    assert np.array_equal(
        polypat.load(path, "t", time=1).vertices, frames[1]
    )  # exact via polypat:points
    assert not validation_errors(path)
    with pytest.raises(FormatError, match="history frame 0"):
        polypat.save(path, m, history=[np.zeros((2, 3))])


def test_animated_points_read_last_sample(tmp_path):
    path = tmp_path / "anim.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    um = UsdGeom.Mesh.Define(stage, "/m")
    attr = um.CreatePointsAttr()
    for t in range(3):
        attr.Set(Vt.Vec3fArray([(0, 0, t), (1, 0, t), (0, 1, t)]), Usd.TimeCode(t))
    um.CreateFaceVertexCountsAttr(Vt.IntArray([3]))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2]))
    stage.GetRootLayer().Save()
    assert np.allclose(polypat.load(path).vertices[:, 2], 2)
    assert np.allclose(polypat.load(path, time=1).vertices[:, 2], 1)


def test_several_meshes_need_a_name(tmp_path):
    path = tmp_path / "two.usda"
    stage = Usd.Stage.CreateNew(str(path))
    for root in ("/A", "/B"):
        UsdGeom.Xform.Define(stage, root)
        um = UsdGeom.Mesh.Define(stage, root + "/m")
        um.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (0, 1, 0)]))
        um.CreateFaceVertexCountsAttr(Vt.IntArray([3]))
        um.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2]))
    stage.SetDefaultPrim(stage.GetPrimAtPath("/B"))
    stage.GetRootLayer().Save()
    # the default prim's meshes come first, but no mesh is picked for the user
    assert [m.metadata["prim_path"] for m in polypat.load_all(path)] == ["/B/m", "/A/m"]
    with pytest.raises(FormatError) as info:
        polypat.load(path)
    assert (
        str(info.value)
        == f"{path}: holds 2 meshes (/B/m, /A/m); choose one with name= (prim path or name)"
    )
    assert polypat.load(path, "/A/m").metadata["prim_path"] == "/A/m"
    with pytest.raises(FormatError, match=r"holds 2 meshes named 'm' \(/B/m, /A/m\)"):
        polypat.load_reference(path, "m")  # a prim name two prims share
    with pytest.raises(FormatError, match="no mesh named 'nope'"):
        polypat.load(path, "nope")


@pytest.mark.parametrize(
    "content, message",
    [
        ("", "empty file"),
        ("this is not usd at all\x00\x01", "not a readable USD file"),
        ('#usda 1.0\ndef Xform "W" {\n', "not a readable USD file"),
        ('#usda 1.0\ndef Xform "W" {}\n', "holds no mesh"),
        (
            '#usda 1.0\ndef Mesh "m" {\n int[] faceVertexCounts = [3]\n}\n',
            "has no points, faceVertexIndices",
        ),
        (
            '#usda 1.0\ndef Mesh "m" {\n point3f[] points = [(0,0,0),(1,0,0),(0,1,0)]\n int[] faceVertexCounts = [4]\n'
            " int[] faceVertexIndices = [0, 1, 2]\n}\n",
            "sum to 4",
        ),
        (
            '#usda 1.0\ndef Mesh "m" {\n point3f[] points = [(0,0,0),(1,0,nan),(0,1,0)]\n int[] faceVertexCounts = [3]\n'
            " int[] faceVertexIndices = [0, 1, 2]\n}\n",
            "NaN or infinite",
        ),
    ],
)
def test_bad_usd_files(tmp_path, content, message):
    path = tmp_path / "bad.usda"
    path.write_text(content)
    with pytest.raises(polypat.PolypatError, match=message) as info:
        polypat.load(path)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text


def test_failed_write_leaves_nothing(tmp_path):
    path = tmp_path / "out.usda"
    m = PolyMesh(np.eye(3), [[0, 1, 2]], metadata={"bad": object()})
    with pytest.raises(FormatError, match="not JSON-serializable"):
        polypat.save(path, m)
    assert list(tmp_path.iterdir()) == []
    path.write_text("keep")
    with pytest.raises(FormatError):
        polypat.save(path, m)
    assert path.read_text() == "keep" and len(list(tmp_path.iterdir())) == 1


def test_meshes_from_stages_in_different_units_are_saved_in_metres(tmp_path):
    """A mesh from a centimetre stage saved with one from a metre stage was written as is into a
    metre stage: 100x too large, silently."""
    cm = tmp_path / "cm.usda"
    _foreign_stage(cm, up="Z", mpu=0.01)  # a 100 x 100 cm quad
    a = polypat.load(cm)
    b = PolyMesh(np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]]), [[0, 1, 2]], name="tri")
    b.metadata["meters_per_unit"] = 1.0
    out = tmp_path / "both.usda"
    polypat.save(out, [a, b])
    assert UsdGeom.GetStageMetersPerUnit(Usd.Stage.Open(str(out))) == 1.0
    back = {m.name: m for m in polypat.load_all(out)}
    assert np.ptp(back["quad"].vertices, axis=0).max() == pytest.approx(1.0)  # 1 m, not 100 m
    assert np.allclose(back["tri"].vertices, b.vertices)
    same = tmp_path / "same.usda"
    polypat.save(same, [a])  # one unit: kept as it is
    assert UsdGeom.GetStageMetersPerUnit(Usd.Stage.Open(str(same))) == 0.01
    assert np.allclose(polypat.load(same).vertices, a.vertices)


def test_animated_points_and_transforms_are_read_at_one_time(tmp_path, caplog):
    """Points with samples only were read at their last sample while a sampled translate above them
    was left out: geometry that exists at no time."""
    path = tmp_path / "anim.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    op = UsdGeom.Xform.Define(stage, "/World/moving").AddTranslateOp()
    op.Set(Gf.Vec3d(10, 0, 0), 1)
    op.Set(Gf.Vec3d(30, 0, 0), 3)
    um = UsdGeom.Mesh.Define(stage, "/World/moving/m")
    pts = um.CreatePointsAttr()
    pts.Set(Vt.Vec3fArray([(0, 0, 0), (1, 0, 0), (1, 1, 0)]), 1)
    pts.Set(Vt.Vec3fArray([(0, 0, 1), (1, 0, 1), (1, 1, 1)]), 3)
    um.CreateFaceVertexCountsAttr([3])
    um.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.Save()
    with caplog.at_level("WARNING", logger="polypat"):
        last = polypat.load(path)
    assert np.allclose(
        last.vertices, [[30, 0, 1], [31, 0, 1], [31, 1, 1]]
    )  # what USD composes at t = 3
    assert any("read at its last time sample, 3" in r.getMessage() for r in caplog.records)
    assert np.allclose(polypat.load(path, time=1).vertices, [[10, 0, 0], [11, 0, 0], [11, 1, 0]])


def test_a_reference_authored_as_a_subdivision_surface_is_named_as_its_cage(tmp_path, caplog):
    path = tmp_path / "subd.usda"
    _foreign_stage(path, up="Z", mpu=1.0)
    stage = Usd.Stage.Open(str(path))
    UsdGeom.Mesh(stage.GetPrimAtPath("/Root/quad")).CreateSubdivisionSchemeAttr().Set(
        UsdGeom.Tokens.catmullClark
    )
    stage.Save()
    with caplog.at_level("WARNING", logger="polypat"):
        polypat.load_reference(path)
    assert any(
        "authored as a catmullClark subdivision surface: its control cage is used" in r.getMessage()
        for r in caplog.records
    )
    caplog.clear()
    plain = tmp_path / "plain.usda"
    _foreign_stage(
        plain, up="Z", mpu=1.0
    )  # no scheme authored (USD's fallback): no statement, no warning
    with caplog.at_level("WARNING", logger="polypat"):
        polypat.load_reference(plain)
    assert not [r for r in caplog.records if "subdivision" in r.getMessage()]


def test_a_usdz_package_is_read_and_refused_as_an_output(tmp_path):
    from pxr import UsdUtils

    from polypat import lattice

    src = tmp_path / "panel.usdc"
    polypat.save(src, lattice.planar("hex", 3, 3))
    pkg = tmp_path / "delivery.usdz"
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(src)), str(pkg))
    m = polypat.load(pkg)
    assert np.allclose(m.vertices, polypat.load(src).vertices) and m.n_faces == 9
    with pytest.raises(FormatError, match="cannot write this file type"):
        polypat.save(tmp_path / "out.usdz", m)

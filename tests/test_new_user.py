"""A new user's own mesh, end to end, on the default install (issue 23): dependencies, formats
that cannot hold what is asked of them, outputs that say how they were made, the schema against
the files, inputs accepted alike, the batch page, the cache folder."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib import metadata

import numpy as np
import pytest

from polypat.cli import main


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ 1. the default install
def test_the_triangle_mesh_base_needs_no_extra():
    """gpytoolbox and pyinstantmeshes (polypat base MESH) and platformdirs are core dependencies."""
    core = {
        r.split(";")[0].split(">")[0].split("=")[0].strip().lower()
        for r in metadata.requires("polypat") or []
        if "extra ==" not in r
    }
    assert {"gpytoolbox", "pyinstantmeshes", "platformdirs"} <= core, core


# ------------------------------------------------------------------ 7. the cache folder
def test_cache_command_shows_and_clears_only_its_own_files(tmp_path, capsys, monkeypatch):
    from polypat import _disk_cache

    folder = tmp_path / "cache"
    monkeypatch.setenv("POLYPAT_CACHE_DIR", str(folder))
    assert _disk_cache.cached("demo", "k", [], lambda: {"x": [1, 2, 3]}) == {"x": [1, 2, 3]}
    (folder / "notes.txt").write_text("not polypat's")
    code, out, _ = run(["cache", "--json"], capsys)
    info = json.loads(out)
    assert code == 0 and info["folder"] == str(folder) and info["source"] == "POLYPAT_CACHE_DIR"
    own = [p for p in folder.iterdir() if p.name.startswith("demo-")]
    assert info["files"] == 1 and info["bytes"] == own[0].stat().st_size > 0
    code, out, _ = run(["cache"], capsys)
    assert code == 0 and str(folder) in out and "1 file" in out
    code, out, _ = run(["cache", "--clear"], capsys)
    assert code == 0 and "removed 1" in out
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]  # another file in the folder stays
    monkeypatch.setenv("POLYPAT_CACHE_DIR", "")
    code, out, _ = run(["cache", "--json"], capsys)
    assert json.loads(out)["enabled"] is False and json.loads(out)["folder"] is None


def test_cache_folder_is_the_platforms(tmp_path, monkeypatch):
    import platformdirs

    from polypat import _disk_cache

    monkeypatch.delenv("POLYPAT_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert _disk_cache.cache_dir() == platformdirs.user_cache_path("polypat", appauthor=False)
    assert _disk_cache.usage()["source"] == "platform"


# ------------------------------------------------------------------ shared inputs
def wave(x, y):
    return 0.6 * np.sin(0.35 * x) * np.cos(0.3 * y)


@pytest.fixture(scope="module")
def own_mesh(tmp_path_factory):
    """A user's own triangle mesh (an OBJ with no units: a wavy 12 m x 10 m panel)."""
    from polypat import lattice, save

    d = tmp_path_factory.mktemp("own")
    save(d / "wave.obj", lattice.lift(lattice.planar("tri", 40, 34, edge_length=0.3), wave))
    return d / "wave.obj"


@pytest.fixture(scope="module")
def chain(own_mesh):
    """base -> pattern -> symmetry configure -> optimize --symmetry face, through the CLI."""
    d = own_mesh.parent
    steps = {
        "base": ["base", own_mesh, "--kind", "hex", "--faces", "40", "-o", d / "base.usda"],
        "pattern": [
            "pattern",
            d / "base.usda",
            "-p",
            "3.4.6.4",
            "--reference",
            own_mesh,
            "-o",
            d / "pattern.usda",
        ],
        "configured": [
            "symmetry",
            "configure",
            d / "pattern.usda",
            "--kind",
            "face",
            "-o",
            d / "configured.usda",
        ],
        "optimized": [
            "optimize",
            d / "pattern.usda",
            "--reference",
            own_mesh,
            "--symmetry",
            "face",
            "--iterations",
            "3",
            "-q",
            "-o",
            d / "optimized.usda",
        ],
    }
    for name, argv in steps.items():
        assert main([str(a) for a in argv]) == 0, name
    return {
        "base": d / "base.usda",
        "pattern": d / "pattern.usda",
        "configured": d / "configured.usda",
        "optimized": d / "optimized.usda",
        "reference": own_mesh,
    }


# ------------------------------------------------------------------ 1 + 3. end to end, re-runnable
def test_own_mesh_base_pattern_optimize_symmetry_and_rerun_from_the_output(chain, capsys, tmp_path):
    import polypat
    from polypat import symmetry

    out = polypat.load(chain["optimized"])
    cfg = symmetry.from_mesh(out)
    assert cfg is not None and cfg.kinds == ["face"] and cfg.n_pairs > 0
    # the configuration is the one 'symmetry configure' stores for the same pattern
    stored = symmetry.from_mesh(polypat.load(chain["configured"]))
    assert np.array_equal(cfg.pairs, stored.pairs) and np.array_equal(
        cfg.center_index, stored.center_index
    )
    code, stdout, err = run(
        [
            "optimize",
            chain["optimized"],
            "--reference",
            chain["reference"],
            "--symmetry",
            "file",
            "--iterations",
            "1",
            "-q",
            "-o",
            tmp_path / "again.usda",
        ],
        capsys,
    )
    assert code == 0, err
    code, stdout, err = run(
        ["render", chain["optimized"], "--color", "symmetry", "-o", tmp_path / "s.png"], capsys
    )
    assert code == 0 and "no symmetry class" not in stdout + err and "1 symmetry class" in stdout, (
        stdout + err
    )
    how = out.metadata["polypat:optimize"]
    assert (
        how["iterations"] == 3 and how["boundary"] == "edge" and how["weights"]["planarity"] == 1.0
    )


def test_output_says_which_strips_the_symmetry_followed(chain, capsys, tmp_path):
    """optimize --symmetry vertex --strips canonical: the output holds the kind, the pairs, the per-face
    strip ids and the generator that made them, and re-runs from itself with --symmetry file."""
    import polypat
    from polypat import symmetry

    out = tmp_path / "strips.usda"
    code, _, err = run(
        [
            "optimize",
            chain["pattern"],
            "--reference",
            chain["reference"],
            "--symmetry",
            "vertex",
            "--strips",
            "canonical",
            "--iterations",
            "1",
            "-q",
            "-o",
            out,
        ],
        capsys,
    )
    assert code == 0, err
    mesh = polypat.load(out)
    cfg = symmetry.from_mesh(mesh)
    assert cfg.kinds == ["vertex"] and cfg.n_pairs > 0 and cfg.strips == "canonical"
    assert (
        cfg.strip_ids is not None
        and len(cfg.strip_ids) == mesh.n_faces
        and (cfg.strip_ids >= 0).any()
    )
    assert "along canonical strips" in repr(cfg)
    code, _, err = run(
        [
            "optimize",
            out,
            "--reference",
            chain["reference"],
            "--symmetry",
            "file",
            "--iterations",
            "1",
            "-q",
            "-o",
            tmp_path / "again.usda",
        ],
        capsys,
    )
    assert code == 0, err
    again = symmetry.from_mesh(polypat.load(tmp_path / "again.usda"))
    assert again.strips == "canonical" and np.array_equal(again.strip_ids, cfg.strip_ids)
    assert np.array_equal(again.pairs, cfg.pairs)


def test_a_run_config_output_carries_its_symmetry(chain, tmp_path, capsys):
    """polypat run with [symmetry]: the USD it writes holds the configuration (schema attributes,
    centres at the faces) and optimizes again from itself with --symmetry file."""
    import polypat
    from polypat import symmetry

    cfg = tmp_path / "run.toml"
    cfg.write_text(
        f'[input]\nbase = "{chain["base"].as_posix()}"\nreference = "{chain["reference"].as_posix()}"\n'
        '[pattern]\nname = "3.4.6.4"\n[symmetry]\nkind = "face"\n[optimize]\niterations = 1\n'
        '[output]\nname = "r"\nusd = true\npng = false\n'
    )
    code, _, err = run(["run", cfg, "-o", tmp_path / "out", "-q"], capsys)
    assert code == 0, err
    out = tmp_path / "out" / "r.usda"
    stage, meshes = _check_against_schema(out)
    assert "PolypatSymmetryAPI" in meshes[0].GetAppliedSchemas()
    _world_centres_match_faces(stage, meshes[0])
    assert symmetry.from_mesh(polypat.load(out)).kinds == ["face"]
    code, _, err = run(
        [
            "optimize",
            out,
            "--reference",
            chain["reference"],
            "--symmetry",
            "file",
            "--iterations",
            "1",
            "-q",
            "-o",
            tmp_path / "again.usda",
        ],
        capsys,
    )
    assert code == 0, err


@pytest.mark.parametrize("kind", ["quad", "tri"])
def test_own_mesh_base_of_every_kind(own_mesh, tmp_path, capsys, kind):
    code, out, err = run(
        ["base", own_mesh, "--kind", kind, "--faces", "60", "-o", tmp_path / "b.usda", "--json"],
        capsys,
    )
    assert code == 0, err
    assert json.loads(out)["kind"] == kind and json.loads(out)["faces"] > 20


def test_optimize_api_result_carries_the_configuration_with_current_centres(chain):
    import polypat
    from polypat import symmetry
    from polypat.optimization import DEFAULT_TERMS

    pattern = polypat.load(chain["pattern"])
    cfg = symmetry.configure(pattern, "face")
    res = polypat.optimize(
        pattern,
        chain["reference"],
        iterations=2,
        terms=[(t, {}) for t in DEFAULT_TERMS] + cfg.energy_terms(),
    )
    got = symmetry.from_mesh(res.mesh)
    assert np.array_equal(got.pairs, cfg.pairs) and got.kinds == cfg.kinds
    moved = np.abs(res.mesh.vertices - pattern.vertices).max()
    assert moved > 1e-3  # the vertices moved: centres taken before would be stale
    centres = res.mesh.metadata["symmetry"]["centers"]
    assert (
        np.abs(centres - res.mesh.face_centroids[cfg.center_index]).max()
        < 1e-9 * res.mesh.mean_edge_length
    )


# ------------------------------------------------------------------ 2. formats that cannot hold it
@pytest.mark.parametrize("ext", [".obj", ".ply", ".off"])
def test_symmetry_configure_refuses_formats_without_room_for_it(chain, tmp_path, capsys, ext):
    out = tmp_path / f"c{ext}"
    code, stdout, err = run(
        ["symmetry", "configure", chain["pattern"], "--kind", "face", "-o", out], capsys
    )
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and not out.exists(), err
    assert f"c{ext}: {ext[1:].upper()} cannot hold a symmetry configuration" in lines[0]
    assert "USD (.usda, .usdc, .usd)" in lines[0] and "--symmetry file" in lines[0]


def test_strips_refuse_formats_without_per_face_attributes(chain, tmp_path, capsys):
    code, _, err = run(
        ["strips", chain["pattern"], "--method", "canonical", "-o", tmp_path / "s.obj"], capsys
    )
    assert code == 2 and "OBJ cannot hold the strip ids" in err and "PLY (.ply)" in err
    assert not (tmp_path / "s.obj").exists()
    code, _, err = run(
        ["strips", chain["pattern"], "--method", "canonical", "-o", tmp_path / "s.ply"], capsys
    )
    assert code == 0, err
    import polypat

    assert (polypat.load(tmp_path / "s.ply").face_data["polypat:strip"] >= 0).all()


def test_saving_a_configuration_where_it_cannot_be_kept_says_so_in_the_apis_words(
    chain, tmp_path, caplog
):
    import polypat

    with caplog.at_level("WARNING"):
        polypat.save(tmp_path / "o.obj", polypat.load(chain["optimized"]))
    text = " ".join(r.getMessage() for r in caplog.records)
    assert (
        "OBJ cannot hold the symmetry configuration" in text
        and "polypat.symmetry.from_mesh" in text
    )
    assert "--symmetry" not in text


# ------------------------------------------------------------------ 4. the schema against the files
def _declared():
    """{API name: {attribute: (type name, variability)}} from the generated schema."""
    from pathlib import Path

    from pxr import Sdf

    import polypat.io.usd_schema as us

    layer = Sdf.Layer.FindOrOpen(str(Path(us.schema_dir()) / "generatedSchema.usda"))
    out = {}
    for name in us.API_SCHEMAS:
        spec = layer.GetPrimAtPath(f"/{name}")
        out[name] = {a.name: (str(a.typeName), a.variability) for a in spec.attributes}
    return out


def _check_against_schema(path):
    """Every declared attribute of each applied polypat API authored with its declared type and
    variability; no schema attribute without its API; USD's validators clean. Returns the mesh prims."""
    from pxr import Usd, UsdGeom, UsdValidation

    declared = _declared()
    stage = Usd.Stage.Open(str(path))
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    for prim in meshes:
        applied = [a for a in prim.GetAppliedSchemas() if a in declared]
        for api in applied:
            assert prim.HasAPI(api)
            for name, (type_name, variability) in declared[api].items():
                attr = prim.GetAttribute(name)
                assert attr and attr.HasAuthoredValue(), (path.name, api, name)
                assert str(attr.GetTypeName()) == type_name, (path.name, name, attr.GetTypeName())
                assert attr.GetVariability() == variability, (path.name, name)
        mine = {n for api in applied for n in declared[api]}
        stray = [
            a.GetName()
            for a in prim.GetAuthoredAttributes()
            if a.GetName().startswith(("polypat:pattern:", "polypat:symmetry:"))
            and a.GetName() not in mine
        ]
        assert not stray, (path.name, stray)
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    )
    errors = [
        e.GetMessage()
        for e in ctx.Validate(stage)
        if e.GetType() == UsdValidation.ValidationErrorType.Error
    ]
    assert not errors, (path.name, errors)
    return stage, meshes


def _world_centres_match_faces(stage, prim):
    """Stored centres (prim space) taken to world space match the barycentres of their faces (world
    points), within 1e-9 mean edges; centers of face elements only (as the 'face' kind stores)."""
    import json as _json

    from pxr import Usd, UsdGeom

    M = np.array(UsdGeom.XformCache(Usd.TimeCode.Default()).GetLocalToWorldTransform(prim)).reshape(
        4, 4
    )
    world = lambda P: np.asarray(P, dtype=float) @ M[:3, :3] + M[3, :3]  # noqa: E731
    V = world(prim.GetAttribute("polypat:points").Get())
    counts = np.asarray(UsdGeom.Mesh(prim).GetFaceVertexCountsAttr().Get())
    idx = np.asarray(UsdGeom.Mesh(prim).GetFaceVertexIndicesAttr().Get())
    offsets = np.concatenate([[0], np.cumsum(counts)])
    C = world(prim.GetAttribute("polypat:symmetry:centers").Get())
    elems = _json.loads(prim.GetAttribute("polypat:metadata").Get())["symmetry"]["center_elements"]
    faces = [i for e, i in elems if e == "face"]
    assert len(faces) == len(elems) == len(C) > 0
    bary = np.array([V[idx[offsets[f] : offsets[f + 1]]].mean(axis=0) for f in faces])
    edges = np.concatenate(
        [
            [
                V[idx[offsets[f] + k]] - V[idx[offsets[f] + (k + 1) % counts[f]]]
                for k in range(counts[f])
            ]
            for f in range(len(counts))
        ]
    )
    mean_edge = np.linalg.norm(edges, axis=1).mean()
    assert np.abs(C - bary).max() < 1e-9 * mean_edge, np.abs(C - bary).max() / mean_edge


def test_usd_outputs_hold_what_the_schema_declares(chain):
    applied = {}
    for step in ("base", "pattern", "configured", "optimized"):
        stage, meshes = _check_against_schema(chain[step])
        applied[step] = sorted(a for a in meshes[0].GetAppliedSchemas() if a.startswith("Polypat"))
        if "PolypatSymmetryAPI" in applied[step]:
            _world_centres_match_faces(stage, meshes[0])
    assert applied == {
        "base": [],
        "pattern": ["PolypatPatternAPI"],
        "configured": ["PolypatPatternAPI", "PolypatSymmetryAPI"],
        "optimized": ["PolypatPatternAPI", "PolypatSymmetryAPI"],
    }
    stage, meshes = _check_against_schema(chain["optimized"])
    prov = json.loads(meshes[0].GetAttribute("polypat:pattern:provenance").Get())
    assert (
        prov["operator"] == "expand"
        and prov["base"]["kind"] == "hex"
        and prov["origin"]["faces"]["face"] > 0
    )
    assert not stage.GetPrimAtPath("/World").CanApplyAPI("PolypatPatternAPI")  # meshes only
    assert meshes[0].CanApplyAPI("PolypatPatternAPI")


def test_centres_in_world_space_under_a_transformed_prim(chain, tmp_path, capsys):
    """A user's stage moves the configured mesh (rotation, scale, 100 m translation): read back, the
    centres are where the faces are; configured again from it, the file's centres are too."""
    import polypat
    from pxr import Gf, Usd, UsdGeom

    moved = tmp_path / "moved.usda"
    stage = Usd.Stage.Open(str(chain["configured"]))
    xf = UsdGeom.Xformable(stage.GetPrimAtPath("/World"))
    xf.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble, "site").Set(Gf.Vec3d(100.0, -40.0, 3.0))
    xf.AddRotateZOp(opSuffix="site").Set(30.0)
    xf.AddScaleOp(opSuffix="site").Set(Gf.Vec3f(2.0, 2.0, 2.0))
    stage.GetRootLayer().Export(str(moved))
    moved_stage = Usd.Stage.Open(str(moved))
    _world_centres_match_faces(
        moved_stage, next(p for p in moved_stage.Traverse() if p.IsA(UsdGeom.Mesh))
    )
    mesh = polypat.load(moved)
    C = mesh.metadata["symmetry"]["centers"]
    cfg = polypat.symmetry.from_mesh(mesh)
    assert np.abs(C - mesh.face_centroids[cfg.center_index]).max() < 1e-9 * mesh.mean_edge_length
    out = tmp_path / "again.usda"
    code, _, err = run(["symmetry", "configure", moved, "--kind", "face", "-o", out], capsys)
    assert code == 0, err
    stage, meshes = _check_against_schema(out)
    _world_centres_match_faces(stage, meshes[0])


def test_a_y_up_centimetre_stage_end_to_end(own_mesh, tmp_path, capsys):
    """The user's mesh as a Y-up centimetre USD stage under a moved root: base, pattern, symmetry
    configure and optimize --symmetry face keep the stage's unit and up axis, hold what the schema
    declares, and their centres are where the faces are in world space."""
    import trimesh
    from pxr import Gf, Usd, UsdGeom, Vt

    tm = trimesh.load(own_mesh, process=False)
    V = tm.vertices * 100.0
    V = np.c_[V[:, 0], V[:, 2], -V[:, 1]]  # Z-up metres -> Y-up centimetres
    ref = tmp_path / "panel_cm.usda"
    stage = Usd.Stage.CreateNew(str(ref))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    root = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(root.GetPrim())
    root.AddTranslateOp().Set(Gf.Vec3d(500.0, 0.0, 300.0))
    mesh = UsdGeom.Mesh.Define(stage, "/World/panel")
    mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(V.astype(np.float32)))
    mesh.GetFaceVertexCountsAttr().Set([3] * len(tm.faces))
    mesh.GetFaceVertexIndicesAttr().Set(tm.faces.ravel().tolist())
    stage.Save()
    paths = {k: tmp_path / f"{k}.usda" for k in ("base", "pattern", "configured", "optimized")}
    for argv in (
        ["base", ref, "--kind", "hex", "--faces", "40", "-o", paths["base"]],
        ["pattern", paths["base"], "-p", "3.4.6.4", "--reference", ref, "-o", paths["pattern"]],
        ["symmetry", "configure", paths["pattern"], "--kind", "face", "-o", paths["configured"]],
        [
            "optimize",
            paths["pattern"],
            "--reference",
            ref,
            "--symmetry",
            "face",
            "--iterations",
            "2",
            "-q",
            "-o",
            paths["optimized"],
        ],
    ):
        code, _, err = run(argv, capsys)
        assert code == 0, (argv[0], err)
    for step, path in paths.items():
        stage, meshes = _check_against_schema(path)
        assert (
            UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 0.01
        ), step
        if step in ("configured", "optimized"):
            _world_centres_match_faces(stage, meshes[0])


# ------------------------------------------------------------------ 5. inputs accepted alike
def test_a_surface_name_is_a_reference_everywhere(tmp_path, capsys):
    import polypat

    base = tmp_path / "base.usda"
    assert main(["base", "roof", "--kind", "hex", "--faces", "30", "-o", str(base)]) == 0
    code, _, err = run(
        ["pattern", base, "-p", "3.6.3.6", "--reference", "roof", "-o", tmp_path / "p.usda"], capsys
    )
    assert code == 0, err
    pattern = polypat.load(tmp_path / "p.usda")
    assert pattern.metadata["projected"] > 0
    code, _, err = run(
        [
            "optimize",
            tmp_path / "p.usda",
            "--reference",
            "roof",
            "--iterations",
            "1",
            "-q",
            "-o",
            tmp_path / "o.usda",
        ],
        capsys,
    )
    assert code == 0, err
    (tmp_path / "run.toml").write_text(
        '[input]\nbase = "base.usda"\nreference = "roof"\n[pattern]\n'
        'name = "3.6.3.6"\n[optimize]\niterations = 1\n[output]\nusd = true\n'
        "png = false\n"
    )
    code, _, err = run(["run", tmp_path / "run.toml", "-o", tmp_path / "out", "-q"], capsys)
    assert code == 0, err
    code, _, err = run(
        ["pattern", base, "-p", "3.6.3.6", "--reference", "rooof", "-o", tmp_path / "q.usda"],
        capsys,
    )
    assert code == 2 and "rooof: no such file, nor a built-in surface name" in err and "roof" in err
    # the surface as 'polypat surface roof' meshes it
    ref = polypat.load_reference("roof")
    assert ref.metadata["surface"]["name"] == "roof"
    assert ref.n_faces == polypat.surfaces.get("roof").mesh().n_faces


def test_make_base_takes_what_generate_and_optimize_take(own_mesh):
    import trimesh

    import polypat

    from_path = polypat.make_base(str(own_mesh), "tri", faces=80)
    from_mesh = polypat.make_base(polypat.load_reference(own_mesh), "tri", faces=80)
    tm = trimesh.load(own_mesh, process=False)
    assert isinstance(tm, trimesh.Trimesh)
    from_trimesh = polypat.make_base(tm, "tri", faces=80)
    assert from_path.n_faces == from_mesh.n_faces == from_trimesh.n_faces > 20
    assert np.allclose(from_path.vertices, from_mesh.vertices)
    assert polypat.make_base("roof", "quad", faces=30).metadata["base"]["kind"] == "quad"
    with pytest.raises(polypat.errors.FormatError, match="no such file"):
        polypat.make_base(str(own_mesh.parent / "missing.obj"))


def test_warnings_name_the_apis_options_and_the_cli_prints_its_flags(chain, capsys, caplog):
    """The same warning: boundary='close' for a Python caller, --boundary close on the command line."""
    import polypat

    base = polypat.load(chain["base"])
    with caplog.at_level("WARNING", logger="polypat"):
        polypat.generate(base, "3.4.6.4", reference=chain["reference"])
    text = " ".join(r.getMessage() for r in caplog.records if "uncovered" in r.getMessage())
    assert "boundary='close' keeps the partial boundary tiles" in text and "--boundary" not in text
    report = polypat.make_base(chain["reference"], "hex", faces=40).metadata["base"]
    api = " ".join(report.get("warnings", []))
    assert "uncovered" in api and "method='isotropic'" in api and "--" not in api

    # the command line (its own process: its log handler prints the logged warnings)
    def cli(*argv):
        return subprocess.run(
            [sys.executable, "-m", "polypat", *map(str, argv)],
            capture_output=True,
            text=True,
            timeout=300,
        )

    res = cli(
        "pattern",
        chain["base"],
        "-p",
        "3.4.6.4",
        "--reference",
        chain["reference"],
        "-o",
        chain["base"].parent / "p2.usda",
    )
    err = res.stderr
    assert res.returncode == 0 and "--boundary close keeps the partial boundary tiles" in err, err
    assert "boundary='close'" not in err
    res = cli(
        "base",
        chain["reference"],
        "--kind",
        "hex",
        "--faces",
        "40",
        "-o",
        chain["base"].parent / "b2.usda",
    )
    assert (
        res.returncode == 0
        and "--method isotropic" in res.stderr
        and "method='isotropic'" not in res.stderr
    )


def test_errors_name_the_apis_options_and_the_cli_prints_its_flags(tmp_path, capsys):
    """An invalid mesh a safe repair fixes: polypat.load says repair=True, the command line its
    'polypat convert ... --repair', in the one error line and in the --json error."""
    import polypat

    bad = tmp_path / "dup.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 1 3 4\n")
    with pytest.raises(polypat.errors.MeshError) as info:
        polypat.load(bad)
    assert f"a safe repair fixes it: polypat.load({str(bad)!r}, repair=True)" in str(info.value)
    assert "--repair" not in str(info.value)
    assert polypat.load(bad, repair=True).n_faces == 2  # the hint works
    code, _, err = run(["pattern", bad, "-p", "3.6.3.6", "-o", tmp_path / "p.usda"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"polypat convert {bad} FIXED --repair" in err and "repair=True" not in err
    code, out, _ = run(
        ["pattern", bad, "-p", "3.6.3.6", "-o", tmp_path / "p.usda", "--json"], capsys
    )
    assert code == 2 and "--repair" in json.loads(out)["error"]


def test_the_up_axis_hint_in_both_spellings(tmp_path, capsys):
    """A Y-up result against a Y-up OBJ read as Z-up: metrics.compute's warning says up_axis='y', the
    command line's --up-axis y."""
    import polypat
    from polypat import lattice

    h = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    pat = lattice.lift(lattice.planar("hex", 4, 4), h)
    ref = lattice.lift(lattice.planar("tri", 40, 46, edge_length=0.5), h)
    polypat.save(tmp_path / "ref.obj", ref.with_vertices(ref.vertices[:, [0, 2, 1]] * [1, 1, -1]))
    polypat.save(tmp_path / "r.usda", pat, up_axis="Y")
    m = polypat.metrics.compute(polypat.load(tmp_path / "r.usda"), reference=tmp_path / "ref.obj")
    hint = next(w for w in m.warnings if "turned 90 degrees" in w)
    assert "up_axis='y' (polypat.load)" in hint and "--up-axis" not in hint
    code, _, err = run(
        ["metrics", tmp_path / "r.usda", "--reference", tmp_path / "ref.obj"], capsys
    )
    assert code == 0 and "--up-axis y (input.up_axis)" in err and "up_axis='y'" not in err, err


def test_spelling_messages_keep_both_forms():
    import pickle

    from polypat._spelling import Message, Option, cli_text, message

    m = "a " + message("{} keeps them", Option("boundary='close'", "--boundary close")) + "."
    assert (
        isinstance(m, Message)
        and str(m) == "a boundary='close' keeps them."
        and m.cli == "a --boundary close keeps them."
    )
    assert cli_text(pickle.loads(pickle.dumps(m))) == m.cli and cli_text("plain") == "plain"

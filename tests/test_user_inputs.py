"""Inputs a new user brings: broken reference files, far-away or misplaced meshes, bad output paths.

Each must end in a one-line error that names the file, exit code 2 and no output file, or (for
meshes far from the origin) in the same result as at the origin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import polypat
from polypat.cli import main
from polypat.errors import ConfigError, MeshError

ROOT = Path(__file__).resolve().parents[1]
PATTERN = ROOT / "samples" / "meshes" / "quad_patch.obj"
REFERENCE = ROOT / "samples" / "meshes" / "reference.obj"

BAD_REFERENCES = {
    "onlyverts.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "mesh has no faces"),
    "badidx.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "vertex index that does not exist"),
    "nan.obj": ("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "NaN or infinite"),
    # three triangles on one edge
    "nonmanifold.obj": (
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
        "edge shared by more than two faces",
    ),
}


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _one_line_error(code, out, err, *needles):
    assert code == 2, err
    lines = [ln for ln in err.strip().splitlines() if not ln.endswith(" ...")]  # progress lines
    assert len(lines) == 1 and lines[0].startswith("polypat: error: "), err
    assert "Traceback" not in err and out == ""
    for n in needles:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize("name", sorted(BAD_REFERENCES))
@pytest.mark.parametrize("command", ["optimize", "strips", "metrics", "pattern"])
def test_broken_reference_files_are_one_line_errors(tmp_path, capsys, monkeypatch, command, name):
    # before: a segfault in the curvature query (no faces), IndexError, ValueError, or silence
    monkeypatch.chdir(tmp_path)
    text, message = BAD_REFERENCES[name]
    (tmp_path / name).write_text(text)
    argv = {
        "optimize": ["optimize", PATTERN, "--reference", name, "-o", "out.usda", "-q"],
        "strips": [
            "strips",
            PATTERN,
            "--reference",
            name,
            "--method",
            "canonical",
            "-o",
            "out.usda",
        ],
        "metrics": ["metrics", PATTERN, "--reference", name],
        "pattern": [
            "pattern",
            PATTERN,
            "--pattern",
            "4.8.8",
            "--reference",
            name,
            "-o",
            "out.usda",
        ],
    }[command]
    code, out, err = run(argv, capsys)
    _one_line_error(code, out, err, f"{name}: invalid reference surface", message)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_reference_orientation_is_repaired_and_pinched_vertices_accepted(tmp_path, caplog):
    ref = polypat.load(REFERENCE)
    F = ref.face_indices.reshape(-1, 3).copy()
    F[::2] = F[::2, ::-1]  # every other triangle flipped
    polypat.save(tmp_path / "flipped.obj", polypat.PolyMesh(ref.vertices, F))
    with caplog.at_level("WARNING", logger="polypat"):
        loaded = polypat.load_reference(tmp_path / "flipped.obj")
    assert loaded.validate().ok
    # said, not silent (before: repaired without a word)
    flipped = min(len(F[::2]), len(F[1::2]))
    assert (
        f"flipped.obj: re-oriented {flipped} face(s) to agree with their neighbours" in caplog.text
    )
    n = loaded.face_normals
    assert np.all(n[:, 2] * np.sign(n[0, 2]) > 0)  # a height field: all normals to one side again
    # two triangles touching at one vertex (a scan's pinch): fine for surface queries
    bow = polypat.PolyMesh(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0.0]]),
        [[0, 1, 2], [0, 3, 4]],
    )
    polypat.save(tmp_path / "bow.obj", bow)
    assert polypat.load_reference(tmp_path / "bow.obj").n_faces == 2


@pytest.mark.parametrize(
    "report, message", [("missing/r.json", "the folder does not exist"), (".", "is a folder")]
)
def test_bad_report_path_fails_before_any_work(tmp_path, capsys, monkeypatch, report, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(
        ["optimize", PATTERN, "--reference", REFERENCE, "-o", "out.usda", "--report", report, "-q"],
        capsys,
    )
    _one_line_error(code, out, err, message)
    assert not (tmp_path / "out.usda").exists()


def test_a_pattern_far_from_its_reference_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    m = polypat.load(PATTERN)
    polypat.save(
        tmp_path / "moved.obj", m.with_vertices(m.vertices + [0.0, 0.0, 100 * m.mean_edge_length])
    )
    code, out, err = run(
        ["optimize", "moved.obj", "--reference", REFERENCE, "-o", "out.usda", "-q"], capsys
    )
    _one_line_error(
        code, out, err, "the pattern lies", "mean edge lengths (median) from the reference surface"
    )
    assert not (tmp_path / "out.usda").exists()
    with pytest.raises(
        MeshError, match=r"the pattern lies \d+ mean edge lengths"
    ):  # the base of a pattern too
        polypat.generate(polypat.load("moved.obj"), "4.8.8", reference=REFERENCE)
    # on the surface (the sample lies within a fraction of an edge): accepted
    assert polypat.optimize(m, polypat.load(REFERENCE), iterations=1).iterations == 1


def test_metrics_warn_about_a_far_reference_but_still_measure(tmp_path, capsys, monkeypatch):
    # before: metrics printed closeness ~100 without a word, while optimize refused the same reference
    import json

    monkeypatch.chdir(tmp_path)
    m = polypat.load(PATTERN)
    polypat.save(
        tmp_path / "moved.obj", m.with_vertices(m.vertices + [0.0, 0.0, 100 * m.mean_edge_length])
    )
    code, out, err = run(["metrics", "moved.obj", "--reference", REFERENCE], capsys)
    assert code == 0 and "closeness      max 9." in out
    assert err.strip().splitlines() == [
        f"polypat: warning: {REFERENCE}: the mesh lies 97.3 mean edge lengths (median) from the reference surface; "
        "are both in the same place and the same units? (optimize refuses this reference)"
    ]
    code, out, err = run(["metrics", "moved.obj", "--reference", REFERENCE, "--json"], capsys)
    report = json.loads(out)
    assert code == 0 and report["closeness_mean"] > 90
    assert len(report["warnings"]) == 1 and "97.3 mean edge lengths" in report["warnings"][0]
    code, out, err = run(
        ["metrics", PATTERN, "--reference", REFERENCE, "--json"], capsys
    )  # on the surface
    assert code == 0 and err == "" and "warnings" not in json.loads(out)


def test_mesh_base_far_from_the_origin_matches_the_base_at_the_origin():
    pytest.importorskip("pyinstantmeshes")
    from polypat.basemesh import mesh_base

    ref = polypat.load(REFERENCE)
    at0 = mesh_base(ref, "quad", edge_length=0.6)
    offset = np.array([1e6, 2e6, 0.0])  # Instant Meshes works in float32: 0.06 m steps out here
    far = mesh_base(ref.with_vertices(ref.vertices + offset), "quad", edge_length=0.6)
    assert abs(far.n_faces - at0.n_faces) <= 0.02 * at0.n_faces
    cv0, cv = at0.metadata["base"]["edge_length_cv"], far.metadata["base"]["edge_length_cv"]
    assert cv < cv0 + 0.02, (cv0, cv)
    assert np.allclose(far.vertices.mean(axis=0) - offset, at0.vertices.mean(axis=0), atol=0.05)


def test_mesh_base_sizes_out_of_reach_are_config_errors():
    from polypat.basemesh import mesh_base

    ref = polypat.load(REFERENCE)
    with pytest.raises(ConfigError, match="exceeds the surface's extent"):
        mesh_base(ref, "hex", edge_length=1e3)
    with pytest.raises(ConfigError, match="at most 2,000,000 are made"):
        mesh_base(ref, "quad", edge_length=1e-4)


def test_a_reference_in_other_units_is_scaled_to_the_patterns(tmp_path, capsys):
    m = polypat.load(PATTERN)
    m.metadata["meters_per_unit"] = 1.0
    ref = polypat.load(REFERENCE)
    polypat.save(
        tmp_path / "ref_cm.usda", ref.with_vertices(ref.vertices * 100), meters_per_unit=0.01
    )
    polypat.save(tmp_path / "ref_m.usda", ref, meters_per_unit=1.0)
    polypat.save(tmp_path / "p.usda", m)
    cm, metres = (
        polypat.load_reference(tmp_path / "ref_cm.usda"),
        polypat.load_reference(tmp_path / "ref_m.usda"),
    )
    assert cm.metadata["meters_per_unit"] == 0.01
    a = polypat.optimize(m, cm, iterations=3)
    b = polypat.optimize(m, metres, iterations=3)
    assert np.allclose(a.mesh.vertices, b.mesh.vertices, atol=1e-9)
    from polypat.metrics import compute

    assert np.allclose(compute(m, cm).closeness, compute(m, metres).closeness, atol=1e-12)
    # and on the command line
    import json

    got = []
    for ref_file in ("ref_cm.usda", "ref_m.usda"):
        code, out, _ = run(
            ["metrics", tmp_path / "p.usda", "--reference", tmp_path / ref_file, "--json"], capsys
        )
        assert code == 0
        got.append(json.loads(out)["closeness_mean"])
    assert got[0] == pytest.approx(got[1], rel=1e-9) and got[0] > 0


def test_a_reference_in_centimetres_gives_a_base_and_pattern_in_centimetres(tmp_path, capsys):
    """Maya and Houdini write USD in cm: base and pattern must say so, or optimizing the pattern
    against that same reference scales it to a hundredth and refuses it as far away."""
    pytest.importorskip("pyinstantmeshes")
    from pxr import Usd, UsdGeom

    ref = polypat.load(REFERENCE)
    polypat.save(
        tmp_path / "ref_cm.usda", ref.with_vertices(ref.vertices * 100), meters_per_unit=0.01
    )
    assert (
        run(
            [
                "base",
                tmp_path / "ref_cm.usda",
                "--kind",
                "quad",
                "--edge-length",
                60,
                "-o",
                tmp_path / "base.usda",
            ],
            capsys,
        )[0]
        == 0
    )
    assert (
        run(
            ["pattern", tmp_path / "base.usda", "--pattern", "4.8.8", "-o", tmp_path / "p.usda"],
            capsys,
        )[0]
        == 0
    )
    for name in ("base.usda", "p.usda"):
        stage = Usd.Stage.Open(str(tmp_path / name))
        assert UsdGeom.GetStageMetersPerUnit(stage) == 0.01, name
    code, _, err = run(
        [
            "optimize",
            tmp_path / "p.usda",
            "--reference",
            tmp_path / "ref_cm.usda",
            "-o",
            tmp_path / "o.usda",
            "--iterations",
            1,
            "-q",
        ],
        capsys,
    )
    assert code == 0, err


def test_units_of_an_obj_input_reach_the_usd_outputs(tmp_path, capsys):
    """OBJ, PLY, OFF and STL carry no units: a millimetre model's USD results said metres (1000x too
    large referenced into a metre scene). --units says what the file is in."""
    from pxr import Usd, UsdGeom

    polypat.save(tmp_path / "p.obj", polypat.load(PATTERN))
    for cmd, units, mpu in (
        (["optimize", tmp_path / "p.obj", "--reference", REFERENCE], "mm", 0.001),
        (["optimize", tmp_path / "p.obj", "--reference", REFERENCE], None, 1.0),
    ):
        out = tmp_path / f"o_{units}.usda"
        code, _, err = run(
            cmd + ["-o", out, "--iterations", 1, "-q"] + (["--units", units] if units else []),
            capsys,
        )
        assert code == 0, err
        assert UsdGeom.GetStageMetersPerUnit(Usd.Stage.Open(str(out))) == mpu
    # a file that says its units: --units does not silently override them
    polypat.save(tmp_path / "p_cm.usda", polypat.load(PATTERN), meters_per_unit=0.01)
    code, out, err = run(
        [
            "optimize",
            tmp_path / "p_cm.usda",
            "--reference",
            REFERENCE,
            "-o",
            tmp_path / "x.usda",
            "--units",
            "mm",
            "-q",
        ],
        capsys,
    )
    _one_line_error(
        code, out, err, "p_cm.usda: the file is in units of 0.01 m (metersPerUnit), not mm"
    )
    assert not (tmp_path / "x.usda").exists()
    code, out, err = run(["base", "cyclide", "--units", "mm", "-o", tmp_path / "b.usda"], capsys)
    _one_line_error(
        code, out, err, "--units applies to mesh files; the built-in surface 'cyclide' is in metres"
    )


def test_render_refuses_other_image_types(tmp_path, capsys):
    code, out, err = run(["render", PATTERN, "-o", tmp_path / "x.jpg"], capsys)
    _one_line_error(code, out, err, "x.jpg: renders are written as PNG")
    assert not (tmp_path / "x.jpg").exists()


def test_a_picture_renamed_to_stl_is_a_format_error(tmp_path, capsys):
    from PIL import Image

    Image.new("RGB", (8, 8)).save(tmp_path / "pic.png")
    (tmp_path / "pic.stl").write_bytes((tmp_path / "pic.png").read_bytes())
    code, out, err = run(["info", tmp_path / "pic.stl"], capsys)
    _one_line_error(code, out, err, "pic.stl: ")
    assert "ModuleNotFoundError" not in err and "charset" not in err  # not a missing dependency


@pytest.mark.parametrize("value", ["-1", "0", "nan"])
def test_tolerance_must_be_positive(tmp_path, capsys, value):
    code, out, err = run(
        [
            "optimize",
            PATTERN,
            "--reference",
            REFERENCE,
            "-o",
            tmp_path / "o.usda",
            "--tolerance",
            value,
            "-q",
        ],
        capsys,
    )
    _one_line_error(code, out, err, "tolerance must be a positive number")
    assert not (tmp_path / "o.usda").exists()


def test_strict_exit_status_when_not_converged(tmp_path, capsys):
    from polypat import lattice

    f = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    polypat.save(tmp_path / "p.usda", lattice.lift(lattice.planar("hex", 5, 5), f))
    polypat.save(
        tmp_path / "ref.usda", lattice.lift(lattice.planar("tri", 40, 46, edge_length=0.4), f)
    )
    argv = [
        "optimize",
        tmp_path / "p.usda",
        "--reference",
        tmp_path / "ref.usda",
        "-o",
        tmp_path / "o.usda",
        "-q",
        "--iterations",
        "1",
    ]
    assert run(argv, capsys)[0] == 0  # one iteration: not converged, still status 0
    assert run(argv + ["--strict"], capsys)[0] == 4  # ... unless asked
    assert (tmp_path / "o.usda").exists()  # the outputs are written either way
    argv[-1] = "100"
    assert run(argv + ["--strict"], capsys)[0] == 0


def test_isotropic_hex_base_on_an_open_mesh_warns_about_its_boundary_faces():
    pytest.importorskip("gpytoolbox")
    from polypat.basemesh import mesh_base

    ref = polypat.load(REFERENCE)
    assert ref.boundary_edge_mask.any()
    iso = mesh_base(ref, "hex", method="isotropic", edge_length=0.5)
    assert (iso.face_counts > 8).any()
    assert "faces of degree > 8" in iso.metadata["base"]["warnings"][0]
    assert (
        "warnings" not in mesh_base(ref, "hex", edge_length=0.5).metadata["base"]
    )  # auto: field-aligned


class _KisOp:
    """A third-party operator that makes what the built-in kis makes."""

    def apply(self, base, **options):
        from polypat.patterns import generate

        return generate(
            base, "kis", **{k: v for k, v in options.items() if k in ("boundary", "hand")}
        )


@pytest.fixture
def private_registry():
    """A registry with the built-ins plus the plugins a test registers, installed process-wide
    for the test (nothing leaks into other tests)."""
    from polypat.registry import Registry, get_registry, reset_registry

    old = get_registry()
    reg = Registry(autoload=False)
    reset_registry(reg)
    yield reg
    reset_registry(old)


def test_every_pattern_listed_is_accepted_by_pattern(tmp_path, capsys, private_registry):
    # before: a plugin's own pattern name ("my-pattern") was listed but --pattern called it unknown,
    # and a known pattern spelt "(4,8,8)*" was listed verbatim and then picked another operator
    import json
    import types

    from polypat import PatternDescriptor, hookimpl, lattice

    @hookimpl
    def polypat_register_patterns():
        return [
            PatternDescriptor(
                name="third-kis",
                description="kis, elsewhere",
                factory=_KisOp,
                produces={"tri": "My_Pattern", "quad": "(4,8,8)*"},
            )
        ]

    private_registry.register(
        types.SimpleNamespace(polypat_register_patterns=polypat_register_patterns),
        "third",
        distribution="third-party-dist",
        version="1.0",
    )
    code, out, _ = run(["pattern", "--list", "--json"], capsys)
    rows = json.loads(out)
    assert code == 0 and {"my-pattern", "4.8.8*"} <= {r["pattern"] for r in rows}
    assert "(4,8,8)*" not in {r["pattern"] for r in rows}
    for kind in ("tri", "quad", "hex"):
        polypat.save(tmp_path / f"{kind}.usda", lattice.torus(kind, 6, 4))
    for r in rows:
        for kind in r["bases"]:
            for name in {r["pattern"], r["select"]}:
                code, out, err = run(
                    [
                        "pattern",
                        tmp_path / f"{kind}.usda",
                        "--pattern",
                        name,
                        "-o",
                        tmp_path / "o.usda",
                        "--json",
                    ],
                    capsys,
                )
                assert code == 0, (name, kind, err)
                assert json.loads(out)["pattern"] == r["pattern"]
            if r["select"] != r["pattern"]:  # the listing says how to pick this operator
                assert json.loads(out)["operator"] in ("third-kis", "kis")
    third = [r for r in rows if r["operator"] == "third-kis"]
    assert {r["select"] for r in third} == {
        "my-pattern",
        "third-kis",
    }  # 4.8.8* picks the built-in kis
    text = run(["pattern", "--list"], capsys)[1]
    assert "(--pattern third-kis)" in text and "my-pattern" in text


def test_optimize_help_lists_the_installed_regularizers(capsys, private_registry):
    # before: the --regularizer help was a fixed list of the five built-ins
    import types

    from polypat import EnergyTermDescriptor, hookimpl

    @hookimpl
    def polypat_register_energy_terms():
        return [
            EnergyTermDescriptor(
                name="third-smooth",
                description="a third-party regularizer",
                factory=object,
                default_weight=0.01,
            )
        ]

    private_registry.register(
        types.SimpleNamespace(polypat_register_energy_terms=polypat_register_energy_terms),
        "third",
        distribution="third-party-dist",
        version="1.0",
    )
    with pytest.raises(SystemExit) as exit_:
        main(["optimize", "--help"])
    assert exit_.value.code == 0
    text = "".join(capsys.readouterr().out.split())  # unwrapped (argparse also breaks at hyphens)
    assert (
        "--regularizerNAMEaddaregularizerenergyterm,oneofthoseinstalled:angles,area,edge-length,"
        "fairness,laplacian,third-smooth(repeatable;"
    ) in text
    assert "symmetry-axial" not in text  # symmetry terms come with --symmetry


def test_a_reference_in_other_units_is_refused_or_warned_about(tmp_path, capsys, monkeypatch):
    """A metre pattern against a millimetre reference lies near the reference's nearly flat middle,
    so the distance check passes and the pattern would be flattened onto it (measured: vertices
    moved up to 5 m); a centimetre reference is warned about."""
    import trimesh

    from polypat.optimization import optimize

    monkeypatch.chdir(tmp_path)
    ref = polypat.load(REFERENCE)
    pat = polypat.load(PATTERN)
    c = pat.vertices.mean(axis=0)
    for unit, factor in (("mm", 1000.0), ("cm", 100.0)):  # scaled about the pattern: it stays on it
        trimesh.Trimesh(
            (ref.vertices - c) * factor + c, np.asarray(ref.faces), process=False
        ).export(f"ref_{unit}.obj")
    code, out, err = run(
        ["optimize", PATTERN, "--reference", "ref_mm.obj", "-o", "out.usda", "-q"], capsys
    )
    _one_line_error(code, out, err, "ref_mm.obj", "times the size of the pattern", "same units")
    assert not Path("out.usda").exists()
    res = optimize(pat, "ref_cm.obj", iterations=2)
    assert any("times the size of the pattern" in w for w in res.warnings)
    code, out, err = run(["metrics", PATTERN, "--reference", "ref_mm.obj"], capsys)
    assert code == 0 and "times the size of the mesh" in err  # measured, with a warning
    Path("mm.toml").write_text(
        f'name = "mm"\n[input]\nreference = "ref_mm.obj"\npattern = "{PATTERN.as_posix()}"\n'
        '[optimize]\niterations = 5\n[output]\ndir = "out"\n'
    )
    code, out, err = run(["run", "mm.toml"], capsys)  # a pipeline names the reference too
    assert code == 2 and "ref_mm.obj: the reference surface is" in err
    assert not Path("out").exists() or not any(Path("out").iterdir())  # nothing written
    code, out, err = run(
        ["optimize", PATTERN, "--reference", REFERENCE, "-o", "missing/o.usda", "-q"], capsys
    )
    _one_line_error(
        code, out, err, "missing/o.usda", "the folder does not exist"
    )  # before any work
    assert not any("times the size" in w for w in optimize(pat, REFERENCE, iterations=2).warnings)


def test_json_errors_reach_stdout_and_symmetry_flags_need_a_symmetry(tmp_path, capsys, monkeypatch):
    import json

    monkeypatch.chdir(tmp_path)
    code, out, err = run(["metrics", "missing.obj", "--json"], capsys)
    assert code == 2 and "missing.obj" in err
    d = json.loads(out)  # a script reading stdout gets the error too
    assert d["exit_code"] == 2 and "missing.obj" in d["error"]
    with pytest.raises(SystemExit) as exc:  # a usage error: argparse exits 2 after its usage text
        main(["optimize", str(PATTERN), "-o", "o.usda", "--json"])
    out = capsys.readouterr().out
    assert exc.value.code == 2 and "--reference" in json.loads(out)["error"]
    for flags in (["--strips", "canonical"], ["--euclidean"], ["--anchor"]):
        code, out, err = run(
            ["optimize", PATTERN, "--reference", REFERENCE, "-o", "o.usda", "-q", *flags], capsys
        )
        _one_line_error(code, out, err, flags[0], "give --symmetry too")
        assert not Path("o.usda").exists()


def test_a_symmetry_without_pairs_is_refused(tmp_path, capsys, monkeypatch):
    """Hexagons have only odd-valence vertices: --symmetry vertex keeps nothing, which is a mistake
    to say before the run (as 'polypat symmetry configure' does), not a run without symmetry."""
    from polypat import lattice

    monkeypatch.chdir(tmp_path)
    h = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    polypat.save("hex.usda", lattice.lift(lattice.planar("hex", 4, 4), h))
    polypat.save("ref.obj", lattice.lift(lattice.planar("tri", 40, 46, edge_length=0.5), h))
    for extra in ([], ["--anchor"]):
        code, out, err = run(
            [
                "optimize",
                "hex.usda",
                "--reference",
                "ref.obj",
                "-o",
                "o.usda",
                "-q",
                "--symmetry",
                "vertex",
                "--iterations",
                "3",
                *extra,
            ],
            capsys,
        )
        _one_line_error(
            code,
            out,
            err,
            "hex.usda",
            "--symmetry vertex: symmetry kind 'vertex' finds no symmetric pairs",
        )
        assert "symmetry suggest" in err and not Path("o.usda").exists()
    # the same kind on a pattern with even-valence vertices runs
    polypat.save("quad.usda", lattice.lift(lattice.planar("quad", 5, 5), h))
    code, out, err = run(
        [
            "optimize",
            "quad.usda",
            "--reference",
            "ref.obj",
            "-o",
            "o.usda",
            "-q",
            "--symmetry",
            "vertex",
            "--iterations",
            "2",
        ],
        capsys,
    )
    assert code == 0 and Path("o.usda").exists(), err


@pytest.mark.parametrize(
    "argv,needle",
    [
        (
            [
                "optimize",
                "pat.obj",
                "--reference",
                "ref.obj",
                "-o",
                "out.usda",
                "--report",
                "ref.obj",
                "-q",
            ],
            "ref.obj: --report would overwrite the input --reference",
        ),
        (
            ["optimize", "pat.obj", "--reference", "ref.obj", "-o", "ref.obj", "-q"],
            "ref.obj: -o would overwrite the input --reference",
        ),
        (
            ["optimize", "pat.obj", "--reference", "link.obj", "-o", "ref.obj", "-q"],
            "-o would overwrite the input --reference",
        ),
        (
            [
                "optimize",
                "pat.obj",
                "--reference",
                "ref.obj",
                "-o",
                "out.usda",
                "--report",
                "./out.usda",
                "-q",
            ],
            "-o and --report are the same file",
        ),
        (
            [
                "optimize",
                "pat.obj",
                "--reference",
                "ref.obj",
                "-o",
                "out.usda",
                "--report",
                "pat.obj",
                "-q",
            ],
            "pat.obj: --report would overwrite the input PATTERN",
        ),
        (
            ["pattern", "pat.obj", "--pattern", "4.8.8", "-o", "pat.obj"],
            "-o would overwrite the input BASE",
        ),
        (
            ["base", "ref.obj", "--kind", "quad", "--faces", "20", "-o", "ref.obj"],
            "-o would overwrite the input REF",
        ),
        (
            ["strips", "pat.obj", "-o", "s.usda", "--png", "s.usda"],
            "-o and --png are the same file",
        ),
        (
            [
                "symmetry",
                "configure",
                "pat.obj",
                "--kind",
                "face",
                "--reference",
                "ref.obj",
                "-o",
                "ref.obj",
            ],
            "-o would overwrite the input --reference",
        ),
    ],
)
def test_an_output_over_an_input_or_another_output_is_refused_before_any_work(
    tmp_path, capsys, monkeypatch, argv, needle
):
    # before: each ran with exit 0 and the reference, the pattern or the USD output held JSON or the
    # wrong mesh afterwards (found by running the commands as a new user would)
    monkeypatch.chdir(tmp_path)
    for src, dst in ((PATTERN, "pat.obj"), (REFERENCE, "ref.obj")):
        (tmp_path / dst).write_bytes(src.read_bytes())
    (tmp_path / "link.obj").symlink_to(tmp_path / "ref.obj")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    _one_line_error(*run(argv, capsys), needle)
    assert {
        p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()
    } == before  # nothing written


def test_optimizing_a_pattern_in_place_still_works(tmp_path, capsys):
    pat = tmp_path / "pat.obj"
    pat.write_bytes(PATTERN.read_bytes())
    # to convergence: after 2 iterations the planar input (1.2 mean edges off) is the least non-planar
    # healthy iterate and is what a non-converged run returns
    code, out, err = run(["optimize", pat, "--reference", REFERENCE, "-o", pat, "-q"], capsys)
    assert code == 0, err
    assert (
        pat.read_bytes() != PATTERN.read_bytes()
        and polypat.load(pat).n_faces == polypat.load(PATTERN).n_faces
    )


def test_in_place_over_a_scene_that_holds_more_is_refused(tmp_path, capsys):
    """'convert scene.usda scene.usda --name base' and 'optimize layout.usda --name P -o layout.usda' kept
    only that mesh: the stage's other meshes, cameras and layer data were gone, exit 0."""
    pytest.importorskip("pxr")
    from pxr import Usd, UsdGeom

    from polypat import lattice

    scene = tmp_path / "scene.usda"
    polypat.save(
        scene,
        [lattice.planar("hex", 3, 3).copy(name="a"), lattice.planar("quad", 3, 3).copy(name="b")],
    )
    stage = Usd.Stage.Open(str(scene))
    UsdGeom.Camera.Define(stage, "/World/cam")
    stage.GetRootLayer().customLayerData = {"project": "roof"}
    stage.Save()
    before = scene.read_bytes()
    for argv in (
        ["convert", scene, scene, "--name", "a"],
        ["strips", scene, "--name", "a", "-o", scene],
        ["optimize", scene, "--name", "a", "--reference", REFERENCE, "-o", scene, "-q"],
    ):
        code, out, err = run(argv, capsys)
        _one_line_error(
            code,
            out,
            err,
            "rewrites the whole file",
            "1 other mesh (/World/b)",
            "1 other prim (/World/cam (Camera))",
            "the layer's customLayerData",
            "write to another file",
        )
        assert scene.read_bytes() == before
    # a file as polypat writes it (one mesh and its subsets) is still rewritten in place
    one = tmp_path / "one.usda"
    polypat.save(one, lattice.planar("hex", 3, 3))
    code, out, err = run(["strips", one, "-o", one], capsys)
    assert code == 0, err
    assert polypat.load(one).face_data  # the strips are stored


def test_a_unitless_model_kilometres_across_is_questioned(tmp_path, capsys, caplog, monkeypatch):
    """A millimetre OBJ read as metres gave USD results saying metres: a 12 km roof, without a word."""
    from polypat import lattice

    monkeypatch.chdir(tmp_path)
    base = lattice.planar("quad", 3, 3)
    polypat.save("mm.obj", base.with_vertices(base.vertices * 4000.0))
    polypat.save("m.obj", base)
    for argv, warned in (
        (["mm.obj"], True),
        (["mm.obj", "--units", "mm"], False),
        (["m.obj"], False),
    ):
        caplog.clear()
        with caplog.at_level("WARNING", logger="polypat"):
            code, out, err = run(
                ["pattern", argv[0], "--pattern", "ambo", "-o", "p.usda", *argv[1:]], capsys
            )
        assert code == 0
        said = [r.getMessage() for r in caplog.records if "units across" in r.getMessage()]
        assert said == (
            [
                "mm.obj: 12000 units across and no units recorded: read as metres (12 km); give --units "
                "mm (or cm, in, ft) if they are not"
            ]
            if warned
            else []
        ), said

"""Pipeline configs: validation before any work, runs, provenance in USD and the report."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

import polypat
from polypat import lattice
from polypat.errors import ConfigError
from polypat.io import load, save
from polypat.pipeline import load_config, run


@pytest.fixture()
def inputs(tmp_path):
    """A small non-planar hex pattern and a flat reference triangle mesh, as files."""
    pattern = lattice.lift(lattice.planar("hex", 3, 2), lambda x, y: 0.08 * x * y)
    save(tmp_path / "pattern.usda", pattern)
    save(tmp_path / "base.usda", lattice.planar("hex", 3, 2))
    save(tmp_path / "reference.obj", lattice.planar("tri", 8, 6))
    return tmp_path


def write(tmp_path, text, name="job.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


GOOD = """
[input]
pattern = "pattern.usda"
reference = "reference.obj"

[optimize]
enabled = false

[output]
obj = true
render = { color = "planarity", view = "top", size = [120, 90] }
"""


def error_of(path_or_cfg) -> str:
    with pytest.raises(ConfigError) as exc:
        run(path_or_cfg)
    return str(exc.value)


# ------------------------------------------------------------------ malformed configs
def test_wrong_type_names_key_and_expected_type(inputs):
    msg = error_of(
        write(inputs, GOOD.replace("enabled = false", 'enabled = false\niterations = "ten"'))
    )
    assert "optimize.iterations: expected an integer, got string" in msg
    assert "job.toml" in msg


def test_unknown_key_names_key_and_allowed_keys(inputs):
    msg = error_of(write(inputs, GOOD.replace("enabled = false", "enabled = false\niteratons = 3")))
    assert "unknown key optimize.iteratons" in msg
    assert (
        "allowed keys in [optimize]: band, enabled, iterations, max_deviation, options, solver, weights"
        in msg
    )
    msg = error_of(write(inputs, GOOD + "\n[outptu]\npng = true\n"))
    assert "unknown key outptu" in msg and "input, name, optimize, output, pattern, sweep" in msg


def test_enum_lists_allowed_values(inputs):
    msg = error_of(write(inputs, GOOD.replace('color = "planarity"', 'color = "rainbow"')))
    assert "output.render.color: 'rainbow' is not allowed" in msg
    assert "planarity, closeness, tile-type, strips, symmetry, none" in msg


def test_missing_file(inputs):
    msg = error_of(write(inputs, GOOD.replace("reference.obj", "nowhere/ref.obj")))
    assert "input.reference: file not found: nowhere/ref.obj" in msg


def test_unknown_pattern_lists_known_patterns(inputs):
    cfg = write(
        inputs,
        """
        [input]
        base = "base.usda"
        [pattern]
        name = "no-such-pattern"
    """,
    )
    msg = error_of(cfg)
    assert "pattern.name: unknown pattern 'no-such-pattern'; known patterns: 6.6.6, " in msg
    for d in polypat.get_registry().all("pattern"):
        assert d.name in msg
    # a known pattern this base cannot give: the message lists what it can give
    save(inputs / "quads.obj", lattice.planar("quad", 2, 2))
    cfg.write_text('[input]\nbase = "quads.obj"\n[pattern]\nname = "3.4.6.4"\n')
    msg = error_of(cfg)
    assert "pattern.name: a quad base mesh cannot give pattern 3.4.6.4" in msg
    assert (
        "a quad base gives: 4.4.4.4 (square) [identity], 4.8.8 (truncated square) [truncate]" in msg
    )


def test_unknown_weight_and_symmetry_names(inputs):
    msg = error_of(write(inputs, GOOD.replace("enabled = false", "weights = { planarty = 1.0 }")))
    assert "optimize.weights.planarty: unknown energy term 'planarty'; allowed values:" in msg
    for name in polypat.get_registry().names("energy"):
        assert name in msg
    msg = error_of(write(inputs, GOOD + '\n[symmetry]\nkind = "sideways"\n'))
    assert "symmetry.kind: unknown symmetry 'sideways'; allowed values: none" in msg


def test_negative_weight_and_bad_size(inputs):
    msg = error_of(write(inputs, GOOD.replace("enabled = false", "weights = { closeness = -1 }")))
    assert "optimize.weights.closeness: -1 must be >= 0" in msg
    msg = error_of(write(inputs, GOOD.replace("size = [120, 90]", "size = [120]")))
    assert "output.render.size: needs at least 2 entries" in msg


def test_toml_syntax_error_and_structure_errors(inputs):
    msg = error_of(write(inputs, "[input\npattern = 'x'\n"))
    assert "job.toml: not valid TOML" in msg and "line 1" in msg
    msg = error_of(write(inputs, '[input]\nreference = "reference.obj"\n'))
    assert "exactly one of input.base" in msg
    msg = error_of(write(inputs, GOOD + '\n[sweep]\npattern = ["a"]\n'))
    assert "polypat batch" in msg


def test_fails_before_any_work(inputs, monkeypatch):
    """A bad config never loads a mesh nor creates the output folder."""
    import polypat.io

    def no_work(*a, **k):
        raise AssertionError("work started")

    monkeypatch.setattr(polypat.io, "load", no_work)
    bad = write(inputs, GOOD.replace('view = "top"', 'view = "below"'))
    msg = error_of(bad)
    assert (
        "output.render.view: 'below' is not allowed; allowed values: iso, top, front, side" in msg
    )
    assert not (inputs / "job-out").exists()


def test_config_is_data_only(inputs):
    """Strings that look like code are only names; nothing is evaluated."""
    msg = error_of(
        write(inputs, GOOD + "\n[symmetry]\nkind = \"__import__('os').system('false')\"\n")
    )
    assert "unknown symmetry" in msg


# ------------------------------------------------------------------ successful runs
def test_run_writes_outputs_with_provenance(inputs, tmp_path, monkeypatch):
    cfg = write(inputs, GOOD)
    monkeypatch.chdir(tmp_path.parent)  # relative paths resolve against the config, not the cwd
    messages = []
    res = run(cfg, progress=messages.append)
    out = inputs / "job-out"
    assert set(res.outputs) == {"usd", "obj", "png", "view", "report"}
    for p in res.outputs.values():
        assert p.parent == out and p.exists()
    assert messages[0] == "load inputs" and "render" in messages
    # metrics are the metrics module's numbers for the written mesh
    from polypat.metrics import compute

    written = load(res.outputs["usd"])
    expect = compute(written, reference=load(inputs / "reference.obj")).summary
    assert res.metrics["planarity_max"] == pytest.approx(expect["planarity_max"], rel=1e-9)
    assert res.metrics["closeness_max"] == pytest.approx(expect["closeness_max"], rel=1e-9)
    assert res.metrics["planarity_max"] > 1e-3  # the lifted hexagons are not planar
    # provenance in the USD metadata and in the report
    runmeta = written.metadata["run"]
    report = json.loads(res.outputs["report"].read_text())
    for prov in (runmeta["provenance"], report["provenance"]):
        assert prov["polypat"] == polypat.__version__
        assert prov["dependencies"]["numpy"] == np.__version__
        assert {"usd-core", "embreex", "pillow"} <= set(prov["dependencies"])
        assert any(p["name"] == "polypat.core" for p in prov["plugins"])
    assert runmeta["config"]["input"]["pattern"] == "pattern.usda"
    assert report["config"]["output"]["render"]["size"] == [120, 90]
    assert report["metrics"] == res.metrics
    assert len(report["inputs"]["pattern"]["sha256"]) == 64
    assert report["optimization"] is None  # disabled
    np.testing.assert_allclose(written.vertices, load(inputs / "pattern.usda").vertices)


def test_run_from_dict_and_out_dir(inputs, tmp_path):
    import tomllib

    data = tomllib.loads(GOOD)
    data["output"] = {"usd": False, "report": "r.json", "png": False, "view": False, "name": "x"}
    res = run(load_config(data, base_dir=inputs), tmp_path / "elsewhere")
    assert set(res.outputs) == {"report"}
    assert res.outputs["report"] == tmp_path / "elsewhere" / "r.json"
    assert res.outputs["report"].exists()


def test_input_hash_tracks_config_and_files(inputs):
    a = load_config(write(inputs, GOOD))
    b = load_config(write(inputs, GOOD.replace("[120, 90]", "[121, 90]"), "b.toml"))
    assert a.input_hash() == load_config(write(inputs, GOOD, "c.toml")).input_hash()
    assert a.input_hash() != b.input_hash()
    h = a.input_hash()
    save(inputs / "reference.obj", lattice.planar("tri", 8, 7))
    assert a.input_hash() != h


def test_cli_run_reports_errors(inputs, capsys):
    from polypat.cli import main

    bad = write(inputs, GOOD.replace("enabled = false", "enabled = 1"))
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("polypat: error: ") and "optimize.enabled: expected true or false" in err
    assert "Traceback" not in err
    good = write(inputs, GOOD, "good.toml")
    assert main(["run", str(good), "-o", str(inputs / "cli-out"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["metrics"]["planarity_max"] > 0
    assert (inputs / "cli-out" / "good.usda").exists()
    # the optimizer's warnings reach stderr, as with 'polypat optimize' (before: only the report had them)
    warned = write(
        inputs,
        GOOD.replace("enabled = false", 'iterations = 1\noptions = { terms = ["closeness"] }'),
        "warned.toml",
    )
    assert main(["run", str(warned), "-o", str(inputs / "cli-out"), "-q"]) == 0
    assert "polypat: warning: the planarity term is not among the terms" in capsys.readouterr().err


def test_full_pipeline_base_to_optimized_pattern(inputs):
    """base -> 3.4.6.4 pattern -> face symmetry -> a few optimizer iterations -> outputs."""
    cfg = write(
        inputs,
        """
        name = "expand-run"
        [input]
        base = "base.usda"
        reference = "reference.obj"
        [pattern]
        name = "rhombitrihexagonal"
        [symmetry]
        kind = "face"
        [optimize]
        iterations = 4
        weights = { closeness = 0.5 }
        [output]
        render = { color = "tile-type", size = [160, 120] }
    """,
    )
    res = run(cfg)
    assert res.mesh.degree_histogram() == {3: 4, 4: 9, 6: 6}
    assert res.mesh.metadata["pattern"] == "3.4.6.4"
    # the main tiles are the centers (the face kind's default): the 6 hexagons, not the 9 squares
    assert res.report["symmetry"]["kinds"]["face"]["centers"] == 6
    opt = res.report["optimization"]
    assert opt["weights"]["closeness"] == 0.5 and opt["weights"]["symmetry-axial"] > 0
    assert 1 <= opt["iterations"] <= 4
    written = load(res.outputs["usd"])
    assert written.metadata["run"]["optimization"]["iterations"] == opt["iterations"]
    assert set(written.face_data["polypat:tile_type"]) == {
        "face-hexagon",
        "edge-quad",
        "vertex-triangle",
    }
    assert res.outputs["png"].exists() and res.outputs["report"].name == "expand-run.report.json"


def test_term_options_survive_symmetry_terms(inputs):
    """optimize.options.terms given as {name: options} keeps its options when symmetry adds terms."""
    cfg = write(
        inputs,
        """
        [input]
        base = "base.usda"
        reference = "reference.obj"
        [pattern]
        name = "3.4.6.4"
        [symmetry]
        kind = "face"
        [optimize]
        iterations = 2
        options = { terms = { planarity = {}, closeness = {}, self-intersection = { center = "barycenter", margin = 0.2 } } }
        [output]
        usd = false
        png = false
    """,
    )
    res = run(cfg)
    terms = {t["name"]: t for t in res.report["optimization"]["problem"]["terms"]}
    assert (
        terms["self-intersection"]["center"] == "barycenter"
        and terms["self-intersection"]["margin"] == 0.2
    )
    assert "symmetry-axial" in terms and "edge-ratio" not in terms


def test_example_config_matches_schema():
    import tomllib

    import jsonschema

    from polypat.pipeline import EXAMPLE_CONFIG, config_schema

    jsonschema.validate(tomllib.loads(EXAMPLE_CONFIG), config_schema())


def test_unreadable_input_type_and_bad_output_names(inputs):
    (inputs / "notes.txt").write_text("not a mesh")
    msg = error_of(write(inputs, GOOD.replace("reference.obj", "notes.txt")))
    assert "input.reference: cannot read this file type; supported:" in msg and ".obj" in msg
    msg = error_of(write(inputs, GOOD.replace("obj = true", 'obj = "result.ply"')))
    assert "output.obj: 'result.ply' must end with .obj" in msg
    msg = error_of(write(inputs, GOOD.replace("obj = true", 'usd = "../up.usda"')))
    assert "output.usd: '../up.usda' must be a file name, not a path" in msg
    msg = error_of(
        write(inputs, 'name = "../../escape"\n' + GOOD)
    )  # the run name is the files' stem
    assert "name: '../../escape' must be a plain name" in msg


def test_optimize_without_reference_and_bad_out_dir(inputs):
    msg = error_of(write(inputs, '[input]\npattern = "pattern.usda"\n[optimize]\niterations = 3\n'))
    assert "[optimize] needs input.reference" in msg and "optimize.enabled = false" in msg
    (inputs / "afile").write_text("x")
    with pytest.raises(polypat.PolypatError, match="cannot create the output folder"):
        run(write(inputs, GOOD), inputs / "afile" / "out")


@pytest.mark.parametrize(
    "terms,problem",
    [
        (
            '["planarity", "planarty"]',
            "optimize.options.terms[1]: unknown energy term 'planarty'; allowed values: angles, ",
        ),
        (
            "{ planarity = { refit = false } }",
            "optimize.options.terms.planarity.refit: unknown option of energy term 'planarity'; allowed keys: refit_normals",
        ),
        (
            '[["closeness", { exact = true, fast = 1 }]]',
            "optimize.options.terms[0].fast: unknown option of energy term 'closeness'; allowed keys: exact",
        ),
        ('[["closeness"]]', "optimize.options.terms[0]: expected a term name or [name, {options}]"),
    ],
)
def test_term_names_and_options_are_checked_with_the_config(inputs, terms, problem):
    # before: only when optimizing started, as a PluginError / OptimizationError naming neither file nor key
    path = write(inputs, GOOD.replace("enabled = false", f"options = {{ terms = {terms} }}"))
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    assert str(exc.value).startswith(f"{path}: {problem}")
    load_config(
        write(
            inputs,
            GOOD.replace(
                "enabled = false",
                "options = { terms = { planarity = "
                '{ refit_normals = false }, "symmetry-axial" = {} } }',
            ),
        )
    )


def test_term_options_in_a_config_are_checked_and_reach_the_default_terms(inputs):
    path = write(
        inputs,
        GOOD.replace(
            "enabled = false", "options = { term_options = { min-edge = { bogus = 1 } } }"
        ),
    )
    with pytest.raises(
        ConfigError, match="optimize.options.term_options.min-edge.bogus: unknown option"
    ):
        load_config(path)
    path = write(
        inputs, GOOD.replace("enabled = false", 'options = { term_options = ["min-edge"] }')
    )
    with pytest.raises(ConfigError, match="term_options: expected a table"):
        load_config(path)
    path = write(
        inputs,
        GOOD.replace(
            "enabled = false",
            "iterations = 2\noptions = { term_options = { min-edge = { l_min = 0.7 } } }",
        ),
    )
    terms = {t["name"]: t for t in run(path).optimization.problem["terms"]}
    assert terms["min-edge"]["l_min"] == 0.7 and "planarity" in terms and "edge-proportion" in terms


@pytest.mark.parametrize(
    "options,problem",
    [
        (
            "{ terms = { edge-ratio = { keep = 2 } } }",
            "optimize: edge-ratio: keep must be in (0, 1], got 2",
        ),
        (
            '{ term_options = { min-edge = { keep = "0.9" } } }',
            "optimize: min-edge: keep must be a number in (0, 1], got '0.9'",
        ),
        (
            "{ term_options = { edge-ratio = { ratio = true } } }",
            "optimize: edge-ratio: ratio must be a number in (0, 1], got True",
        ),
        (
            '{ solver_options = { mu0 = "x" } }',
            "optimize: solver option mu0 must be a number, got 'x'",
        ),
        ("{ tolerance = -1 }", "optimize: tolerance must be a positive number, got -1"),
    ],
)
def test_optimizer_errors_of_a_run_name_the_config_and_its_section(inputs, options, problem):
    # before: "edge-ratio: keep must be in (0, 1], got 2" naming no file; the string mu0 was an
    # internal error (ValueError)
    path = write(inputs, GOOD.replace("enabled = false", f"iterations = 2\noptions = {options}"))
    with pytest.raises(polypat.PolypatError) as exc:
        run(path)
    assert str(exc.value) == f"{path}: {problem}"
    assert not (inputs / "job-out" / "job.obj").exists()


def test_a_symmetry_option_of_the_wrong_type_names_the_config(inputs):
    # before: ring = 3 was taken as true
    path = write(
        inputs,
        GOOD.replace(
            "[optimize]", '[symmetry]\nkind = "face"\noptions = { ring = 3 }\n\n[optimize]'
        ),
    )
    with pytest.raises(polypat.PolypatError) as exc:
        run(path)
    assert str(exc.value) == f"{path}: symmetry: ring must be true or false, got 3"


def test_a_symmetry_kind_without_pairs_is_refused_naming_the_config(inputs):
    # before: a hex pattern (odd valences only) with kind = "vertex" ran as if without symmetry
    path = write(inputs, GOOD.replace("[optimize]", '[symmetry]\nkind = "vertex"\n\n[optimize]'))
    with pytest.raises(ConfigError) as exc:
        run(path)
    msg = str(exc.value)
    assert (
        msg.startswith(f"{path}: ")
        and "'vertex' finds no symmetric pairs" in msg
        and "\n" not in msg
    )
    assert not (inputs / "job-out" / "job.obj").exists()


def test_input_units_of_an_obj_pattern_reach_the_usd_output(inputs):
    from pxr import Usd, UsdGeom

    save(inputs / "pattern.obj", load(inputs / "pattern.usda"))
    cfg = GOOD.replace('pattern = "pattern.usda"', 'pattern = "pattern.obj"\nunits = "mm"').replace(
        "obj = true", "usd = true"
    )
    res = run(write(inputs, cfg))
    assert UsdGeom.GetStageMetersPerUnit(Usd.Stage.Open(str(res.outputs["usd"]))) == 0.001
    msg = error_of(write(inputs, cfg.replace('units = "mm"', 'units = "furlong"')))
    assert (
        "input.units: 'furlong' is not allowed; allowed values: m, meters, cm, mm, km, in, ft"
        in msg
    )


def test_input_up_axis_turns_the_axisless_pattern_and_reference_and_writes_y_up(inputs):
    from pxr import Usd, UsdGeom

    from polypat.io._common import to_y_up

    for name, out in (("pattern.usda", "pattern.obj"), ("reference.obj", "reference_y.obj")):
        m = load(inputs / name)
        save(inputs / out, m.with_vertices(to_y_up(m.vertices)))  # as a Y-up scene exports them
    cfg = (
        GOOD.replace('pattern = "pattern.usda"', 'pattern = "pattern.obj"\nup_axis = "y"')
        .replace('reference = "reference.obj"', 'reference = "reference_y.obj"')
        .replace("obj = true", "usd = true")
    )
    res = run(write(inputs, cfg))
    stage = Usd.Stage.Open(str(res.outputs["usd"]))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    mesh = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    V = load(inputs / "pattern.usda").vertices
    assert np.allclose(np.asarray(UsdGeom.Mesh(mesh).GetPointsAttr().Get()), to_y_up(V), atol=1e-5)
    assert res.metrics["closeness_max"] < 1.0  # pattern and reference turned alike
    msg = error_of(write(inputs, cfg.replace('up_axis = "y"', 'up_axis = "x"')))
    assert "input.up_axis: 'x' is not allowed" in msg


def test_a_run_whose_output_would_overwrite_an_input_is_refused_before_any_work(inputs):
    before = (inputs / "reference.obj").read_bytes()
    cfg = GOOD.replace("[output]", '[output]\ndir = "."').replace(
        "obj = true", 'obj = "reference.obj"'
    )
    with pytest.raises(
        ConfigError, match=r"reference\.obj: output\.obj would overwrite the input input\.reference"
    ):
        run(write(inputs, cfg))
    assert (inputs / "reference.obj").read_bytes() == before
    with pytest.raises(
        ConfigError, match=r"pattern\.usda: output\.usd would overwrite the input input\.pattern"
    ):
        run(write(inputs, GOOD.replace("[output]", '[output]\ndir = "."\nusd = "pattern.usda"')))

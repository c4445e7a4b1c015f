"""The foundation CLI: polypat info / convert / plugins, one-line errors, no partial output."""

from __future__ import annotations

import importlib.metadata as md
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import polypat
from polypat.cli import build_parser, main
from polypat.registry import Registry, reset_registry
from test_validation import BAD_FILES

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples" / "meshes"


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_help_runs_in_a_fresh_process():
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "--help"], capture_output=True, text=True, timeout=120
    )
    assert (
        out.returncode == 0
        and "info" in out.stdout
        and "convert" in out.stdout
        and "plugins" in out.stdout
    )


def test_logged_warnings_read_like_the_commands_own(tmp_path):
    """'polypat: warning: ...' whether a command prints the warning or a module logs it."""
    src = tmp_path / "far.obj"
    src.write_text("v 500000 5000000 0\nv 500000.3 5000000 0\nv 500000 5000000.3 0\nf 1 2 3\n")
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "convert", str(src), str(tmp_path / "far.stl")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr.startswith(f"polypat: warning: {tmp_path / 'far.stl'}: STL stores float32"), (
        out.stderr
    )


def test_missing_command_module_is_skipped(monkeypatch):
    import polypat.cli as cli

    monkeypatch.setattr(cli, "COMMANDS", [*cli.COMMANDS, "not_written_yet"])
    parser = build_parser()
    assert "info" in parser.format_help()

    real = cli.importlib.import_module

    def failing(name, package=None):
        if name == ".info":
            raise ModuleNotFoundError("No module named 'somedependency'", name="somedependency")
        return real(name, package)

    monkeypatch.setattr(cli.importlib, "import_module", failing)
    with pytest.raises(ModuleNotFoundError, match="somedependency"):
        build_parser()  # a missing dependency of a command is a real error, not skipped


def test_info_sample_text(capsys):
    code, out, err = run(["info", SAMPLES / "hex_patch.usda"], capsys)
    assert code == 0, err
    assert "2 meshes" in out
    assert "96 vertices, 132 edges, 37 faces, 222 corners" in out
    assert "face degrees: 6: 37" in out and "boundary loops: 1 (lengths 42)" in out
    assert "Euler characteristic: 1, components: 1" in out and "validation: ok" in out


def test_info_json(capsys):
    code, out, _ = run(["info", "--json", SAMPLES / "quad_patch.obj"], capsys)
    assert code == 0
    (s,) = json.loads(out)["meshes"]
    assert (s["vertices"], s["edges"], s["faces"]) == (81, 144, 64)
    assert s["face_degrees"] == {"4": 64} and s["euler_characteristic"] == 1
    assert s["boundary_loops"] == {"count": 1, "lengths": [32]} and s["valid"] is True
    assert s["mean_edge_length"] == pytest.approx(
        polypat.load(SAMPLES / "quad_patch.obj").mean_edge_length
    )
    code, out, _ = run(
        ["info", "--json", "--mesh", "reference", SAMPLES / "hex_patch.usda"], capsys
    )
    (s,) = json.loads(out)["meshes"]
    assert s["name"] == "reference" and s["face_degrees"] == {"3": 1152}


def test_info_reports_findings_and_repairs(tmp_path, capsys):
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 7 7 7\nf 1 2 3\nf 1 4 3\n")
    code, out, _ = run(["info", path], capsys)
    assert code == 1
    assert "INVALID" in out and "error: inconsistent-orientation" in out and "(edge 1)" in out
    assert "warning: unused-vertex" in out and "(vertex 4)" in out
    code, out, _ = run(["info", "--json", "--repair", path], capsys)
    (s,) = json.loads(out)["meshes"]
    assert code == 0 and s["findings"] == [] and s["vertices"] == 4


@pytest.mark.parametrize(
    "argv, message",
    [
        (["info", "missing.obj"], "missing.obj: no such file"),
        (["info", "bad.ply"], "bad.ply: not a PLY file"),
        (["info", "--mesh", "nope", "good.obj"], "no mesh named 'nope'"),
        (["convert", "bad.ply", "out.usda"], "bad.ply: not a PLY file"),
        (["convert", "nan.obj", "out.usda"], "nan.obj: invalid mesh: vertex coordinate is NaN"),
        (["convert", "good.obj", "out.docx"], "out.docx: cannot write this file type"),
        (["convert", "good.obj", "out.obj", "--ascii"], "--ascii applies to PLY output only"),
        (["convert", "two.usda", "out.off"], "holds 2 meshes (a, b) but off holds one"),
        # a command reading one mesh picks none of several (it used to take the first)
        *[
            (
                argv,
                f"two.usda: holds 2 meshes (/World/a, /World/b); choose one with {option} (prim path or name)",
            )
            for argv, option in [
                (["optimize", "two.usda", "--reference", "good.obj", "-o", "o.usda"], "--name"),
                (
                    ["optimize", "good.obj", "--reference", "two.usda", "-o", "o.usda"],
                    "--reference-name",
                ),
                (["pattern", "two.usda", "-p", "3.4.6.4", "-o", "p.usda"], "--name"),
                (
                    [
                        "pattern",
                        "good.obj",
                        "-p",
                        "3.6.3.6",
                        "--reference",
                        "two.usda",
                        "-o",
                        "p.usda",
                    ],
                    "--reference-name",
                ),
                (["metrics", "two.usda"], "--name"),
                (["metrics", "good.obj", "--reference", "two.usda"], "--reference-name"),
                (["strips", "two.usda", "-o", "s.usda"], "--name"),
                (
                    ["strips", "good.obj", "--reference", "two.usda", "-o", "s.usda"],
                    "--reference-name",
                ),
                (["symmetry", "suggest", "two.usda"], "--name"),
                (
                    [
                        "symmetry",
                        "configure",
                        "good.obj",
                        "--kind",
                        "face",
                        "--strips",
                        "canonical",
                        "--reference",
                        "two.usda",
                        "-o",
                        "c.usda",
                    ],
                    "--reference-name",
                ),
                (["render", "two.usda", "-o", "r.png"], "--name"),
                (
                    ["render", "good.obj", "--reference", "two.usda", "-o", "r.png"],
                    "--reference-name",
                ),
                (["base", "two.usda", "-o", "b.usda"], "--name"),
                (["analyze", "two.usda", "--curvature", "1,1", "-o", "a.usda"], "--name"),
            ]
        ],
    ],
)
def test_user_errors_are_one_line(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.ply").write_text("not a ply file\n")
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "good.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    tri = polypat.PolyMesh(np.eye(3), [[0, 1, 2]])
    polypat.save(tmp_path / "two.usda", [tri.copy(name="a"), tri.copy(name="b")])
    before = set(p.name for p in tmp_path.iterdir())
    code, out, err = run(argv, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("polypat: error: ") and message in lines[0]
    assert "Traceback" not in err and out == ""
    assert set(p.name for p in tmp_path.iterdir()) == before  # no output, no temporary files


@pytest.mark.parametrize("code", sorted(BAD_FILES))
def test_info_on_every_crafted_bad_file(tmp_path, capsys, code):
    name, text, _ = BAD_FILES[code]
    (tmp_path / name).write_text(text)
    status, out, err = run(["info", "--json", tmp_path / name], capsys)
    severity = polypat.validation.FINDING_CODES[code][0]
    assert status == (1 if severity == "error" else 0), err
    assert code in {f["code"] for f in json.loads(out)["meshes"][0]["findings"]}
    status, out, err = run(["info", tmp_path / name], capsys)  # the text form too
    assert "internal error" not in err and code in out


def test_bugs_are_one_line_with_exit_3(monkeypatch, capsys, tmp_path):
    import polypat.cli.info as info

    def broken(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(info, "run", broken)
    code, _, err = run(["info", tmp_path / "x.obj"], capsys)
    assert code == 3 and err.strip() == (
        "polypat: internal error: ZeroDivisionError: division by zero "
        "(run 'polypat --verbose info ...' for details)"
    )


def test_an_unknown_option_is_named_by_its_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "x.toml", "--no-fade"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.splitlines()[0].startswith(
        "usage: polypat run "
    )  # the command's usage, not the list
    assert err.splitlines()[-1] == "polypat run: error: unrecognized arguments: --no-fade"
    with pytest.raises(SystemExit):
        main(["--bogus"])
    assert (
        capsys.readouterr().err.splitlines()[-1]
        == "polypat: error: unrecognized arguments: --bogus"
    )
    with pytest.raises(SystemExit):
        main(["metrics", "a.obj", "b.obj", "--json"])
    assert json.loads(capsys.readouterr().out) == {
        "error": "polypat metrics: unrecognized arguments: b.obj",
        "exit_code": 2,
    }


def test_verbose_shows_traceback(tmp_path, capsys):
    code, _, err = run(["--verbose", "info", tmp_path / "missing.obj"], capsys)
    assert code == 2 and "Traceback" in err and "no such file" in err


@pytest.mark.parametrize(
    "dst", ["out.usda", "out.usdc", "out.obj", "out.off", "out.ply", "out.glb"]
)
def test_convert_samples(tmp_path, capsys, dst):
    src = SAMPLES / "quad_patch.obj"
    code, out, err = run(["convert", src, tmp_path / dst], capsys)
    assert code == 0 and out.startswith("wrote") and err == ""  # the result on stdout
    a, b = polypat.load(src), polypat.load(tmp_path / dst)
    if dst.endswith(".glb"):  # float32, metres; the panels' corners in first-use order
        assert b.n_faces == a.n_faces and np.allclose(
            np.sort(a.vertices, axis=0), np.sort(b.vertices, axis=0), atol=1e-5
        )
    else:
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(
            a.face_indices, b.face_indices
        )


def test_convert_multi_mesh_and_options(tmp_path, capsys):
    src = SAMPLES / "hex_patch.usda"
    code, _, _ = run(["convert", src, tmp_path / "both.obj"], capsys)
    assert code == 0 and [m.name for m in polypat.load_all(tmp_path / "both.obj")] == [
        "hex_patch",
        "reference",
    ]
    code, _, _ = run(
        ["convert", "--mesh", "hex_patch", "--ascii", src, tmp_path / "hex.ply"], capsys
    )
    assert code == 0 and (tmp_path / "hex.ply").read_bytes().startswith(b"ply\nformat ascii")
    assert polypat.load(tmp_path / "hex.ply").degree_histogram() == {6: 37}
    code, _, _ = run(
        ["convert", "--meters-per-unit", "0.001", SAMPLES / "tri_patch.ply", tmp_path / "t.usda"],
        capsys,
    )
    assert code == 0 and polypat.load(tmp_path / "t.usda").metadata["meters_per_unit"] == 0.001
    # --repair
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n9 9 9\n3 0 1 2\n3 0 3 2\n")
    assert run(["convert", bad, tmp_path / "r.obj"], capsys)[0] == 2
    assert run(["convert", "--repair", bad, tmp_path / "r.obj"], capsys)[0] == 0
    assert polypat.load(tmp_path / "r.obj").validate().findings == []
    assert run(["convert", "--no-validate", bad, tmp_path / "raw.obj"], capsys)[0] == 0


def test_plugins_listing(capsys, fresh_registry):
    code, out, err = run(["plugins"], capsys)
    assert code == 0 and err == ""
    assert "polypat.core" in out and "format: usd, usdz, obj, off, ply, stl, gltf" in out
    assert "USD schema (PolypatPatternAPI, PolypatSymmetryAPI): registered" in out
    code, out, _ = run(["plugins", "--json"], capsys)
    report = json.loads(out)
    core = next(p for p in report["plugins"] if p["name"] == "polypat.core")
    assert core["distribution"] == "polypat" and core["version"] == polypat.__version__
    assert {d["name"] for d in report["components"]["format"]} >= {
        "usd",
        "obj",
        "off",
        "ply",
        "stl",
        "gltf",
    }
    assert report["broken"] == [] and report["usd_schema"] == "registered"
    code, out, _ = run(["plugins", "--long"], capsys)
    assert "Universal Scene Description" in out


def test_broken_plugins_warn_on_every_command(capsys, fresh_registry):
    reset_registry(
        Registry(
            autoload=True, entry_points=[md.EntryPoint("oops", "polypat_missing_xyz", "polypat")]
        )
    )
    code, out, err = run(["info", SAMPLES / "quad_patch.obj"], capsys)
    assert code == 0
    assert err.strip() == "polypat: warning: 1 plugin(s) not loaded (oops); see 'polypat plugins'"
    code, out, err = run(["plugins"], capsys)
    assert "not loaded:" in out and "oops (<unknown>): import failed: ModuleNotFoundError" in out
    code, out, _ = run(["plugins", "--json"], capsys)
    assert json.loads(out)["broken"][0]["name"] == "oops"


def _cli_cases(tmp_path):
    """argv of every command that makes something, each with a result to report."""
    pat, ref = SAMPLES / "quad_patch.obj", SAMPLES / "reference.obj"
    (tmp_path / "job.toml").write_text(
        f'[input]\nreference = "{ref.as_posix()}"\npattern = "{pat.as_posix()}"\n'
        "[optimize]\niterations = 1\n[output]\nusd = true\npng = false\n"
    )
    o = tmp_path
    return {
        "pattern": ["pattern", pat, "--pattern", "4.8.8", "-o", o / "p.usda"],
        "strips": ["strips", pat, "--reference", ref, "--method", "canonical", "-o", o / "s.usda"],
        "symmetry": ["symmetry", "configure", pat, "--kind", "face", "-o", o / "c.usda"],
        "base": ["base", "torus", "--kind", "quad", "--faces", "50", "-o", o / "b.usda"],
        "convert": ["convert", pat, o / "c.ply"],
        "surface": ["surface", "sphere", "--resolution", "8", "-o", o / "sphere.usda"],
        "render": ["render", pat, "-o", o / "r.png", "--size", "64x48"],
        "metrics": ["metrics", pat, "--reference", ref],
        "optimize": ["optimize", pat, "--reference", ref, "-o", o / "o.usda", "--iterations", "2"],
        "info": ["info", pat],
        "run": ["run", o / "job.toml", "-o", o / "run"],
        "batch": ["batch", o / "job.toml", "-o", o / "batch"],
        "sample": ["sample", "fig17_cyclide_patterns", "-o", o / "sample", "--configs-only"],
    }


@pytest.mark.parametrize(
    "command",
    [
        "pattern",
        "strips",
        "symmetry",
        "base",
        "convert",
        "surface",
        "render",
        "metrics",
        "optimize",
        "info",
        "run",
        "batch",
        "sample",
    ],
)
def test_results_on_stdout_progress_on_stderr_json_alone(tmp_path, capsys, command):
    # before: strips, symmetry configure, base, convert, surface, render, optimize, run, batch and sample
    # printed their summary on stderr (pattern, metrics, info on stdout); base, surface, batch and sample
    # also printed it to stderr after the --json output
    argv = _cli_cases(tmp_path)[command]
    code, out, err = run(argv, capsys)
    assert code == 0, err
    assert out.strip(), f"{command}: no result on stdout (stderr: {err!r})"
    assert not any(line and line in err for line in out.splitlines()), (
        err
    )  # stderr: progress, warnings only
    if command == "convert":  # no --json
        return
    code, out, err = run(argv + ["--json"], capsys)
    assert code == 0 and isinstance(json.loads(out), (dict, list)), (
        err
    )  # stdout holds the JSON and nothing else


def test_name_and_reference_name_choose_the_meshes(tmp_path, capsys):
    pat, ref = polypat.load(SAMPLES / "quad_patch.obj"), polypat.load(SAMPLES / "reference.obj")
    ground = polypat.PolyMesh(
        [[-9, -9, -1], [9, -9, -1], [9, 9, -1], [-9, 9, -1]], [[0, 1, 2, 3]], name="ground"
    )
    multi = tmp_path / "multi.usda"
    polypat.save(multi, [ground, pat.copy(name="pattern"), ref.copy(name="refcopy")])
    code, out, err = run(
        [
            "optimize",
            multi,
            "--name",
            "/World/pattern",
            "--reference",
            multi,
            "--reference-name",
            "refcopy",
            "-o",
            tmp_path / "o.usda",
            "--iterations",
            "1",
        ],
        capsys,
    )
    assert code == 0, err
    assert polypat.load(tmp_path / "o.usda").n_vertices == pat.n_vertices
    (tmp_path / "job.toml").write_text(
        '[input]\nreference = "multi.usda"\nreference_mesh = "refcopy"\npattern = "multi.usda"\n'
        'mesh = "/World/pattern"\n[optimize]\niterations = 1\n[output]\nusd = true\npng = false\n'
    )
    result = polypat.run(tmp_path / "job.toml")
    assert result.mesh.n_vertices == pat.n_vertices
    from polypat.metrics import compute

    # measured against refcopy, not the ground quad
    assert result.metrics["closeness_max"] == compute(result.mesh, ref).summary["closeness_max"]


def _subparsers(parser, prefix=()):
    """(command words, parser) of every subcommand, nested ones (symmetry suggest) included."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name), sub
                yield from _subparsers(sub, (*prefix, name))


def test_every_command_help_has_examples_that_parse():
    import shlex

    from polypat.cli import build_parser

    parser = build_parser()
    missing, bad = [], []
    for words, sub in _subparsers(parser):
        text = sub.format_help()
        examples = [
            cmd.strip()
            for line in text.splitlines()
            if line.startswith("  polypat ")
            for cmd in line.split("#")[0].split("&&")
        ]
        if not any(shlex.split(e)[1 : 1 + len(words)] == list(words) for e in examples) and not any(
            w[: len(words)] == words and len(w) > len(words) for w, _ in _subparsers(parser)
        ):
            missing.append(" ".join(words))
        for e in examples:
            try:
                build_parser().parse_args(shlex.split(e)[1:])
            except SystemExit:
                bad.append(e)
    assert not missing, f"no example in the --help of: {missing}"
    assert not bad, f"examples that do not parse: {bad}"

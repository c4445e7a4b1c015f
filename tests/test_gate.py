"""The quality gate in real units: polypat check, optimize --strict, [gate] in configs and batches."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

import polypat
from polypat import PolyMesh, lattice, save
from polypat.cli import main
from polypat.quality_gate import DEFAULT_GATE, Gate, check


def _row(xs, mpu=None) -> PolyMesh:
    """Quads in a row, 1 unit high, between the vertical lines at ``xs``."""
    xs = np.asarray(xs, dtype=float)
    V = np.concatenate(
        [
            np.stack([xs, np.zeros_like(xs), np.zeros_like(xs)], 1),
            np.stack([xs, np.ones_like(xs), np.zeros_like(xs)], 1),
        ]
    )
    n = len(xs)
    F = [[i, i + 1, n + i + 1, n + i] for i in range(n - 1)]
    m = PolyMesh(V, F)
    if mpu is not None:
        m.metadata["meters_per_unit"] = mpu
    return m


def test_regular_panels_pass_the_default_gate():
    m = polypat.generate(lattice.planar("hex", 3, 3), "3.4.6.4")  # 1 m edges, flat, regular
    rep = check(m)
    assert rep.passed and rep.figures["stretch_max"] == pytest.approx(1.0, abs=1e-9)
    assert rep.skipped == ["max_deviation (no reference)"]
    assert polypat.gate(m).passed  # the module is the function


def test_too_short_and_stretched_panel_fails_by_id():
    m = _row([0.0, 0.05, 2.0, 3.0])  # panel 0: 50 mm x 1 m (short, stretched 20), panel 1: 1.95 x 1
    ids = polypat.panels(m, sheet=(9000, 9000)).ids
    rep = check(m)
    assert not rep.passed and rep.failing_panels == [ids[0]]
    by = {f.criterion: f for f in rep.failures}
    assert set(by) == {"min_edge", "stretch"}
    assert by["min_edge"].value == pytest.approx(50.0) and by["min_edge"].limit == 100.0
    assert by["stretch"].value == pytest.approx(20.0)
    msg = rep.message()
    assert ids[0] in msg and "shortest edge 50 mm" in msg and "off by 50 mm" in msg
    # stretched only: 300 mm x 1 m is within the edge limit, over the stretch limit 3 (1 / 0.3 = 3.33)
    rep = check(_row([0.0, 0.3, 2.0, 3.0]))
    assert [(f.panel, f.criterion) for f in rep.failures] == [(ids[0], "stretch")]
    assert rep.failures[0].value == pytest.approx(1 / 0.3)
    # the limits can be moved and turned off
    assert check(m, gate=Gate(min_edge=0.04, max_stretch=None)).passed
    assert not check(m, gate=Gate(min_edge=0.06, max_stretch=None)).passed


def test_flatness_and_deviation_in_real_units():
    """A quad with one corner lifted by h is h / 4 off its best-fit plane; model units in mm."""
    m = _row([0.0, 1000.0, 2000.0], mpu=0.001)
    m = m.with_vertices(m.vertices * [1, 1000, 1])
    V = m.vertices.copy()
    V[0, 2] += 8.0  # 8 mm at the first panel's lone corner: 2 mm off its plane
    bent = m.with_vertices(V)
    rep = check(bent)
    fl = [f for f in rep.failures if f.criterion == "flatness"]
    assert [f.panel for f in fl] == [polypat.panels(bent, sheet=(9e3, 9e3), max_flatness=10).ids[0]]
    assert fl[0].value == pytest.approx(2.0, rel=1e-4)  # h / 4 to first order in h / edge
    assert rep.figures["flatness_max_mm"] == pytest.approx(fl[0].value, rel=1e-12)
    assert rep.figures["flatness_max_ratio"] == pytest.approx(2.0 / 1000.0, rel=1e-3)
    ref = m.with_vertices(m.vertices + [0, 0, 25.0])  # 25 mm above: over the 20 mm limit everywhere
    rep = check(m, ref)
    dev = [f for f in rep.failures if f.criterion == "deviation"]
    assert len(dev) == m.n_faces and dev[0].value == pytest.approx(25.0, rel=1e-6)
    assert check(m, ref, Gate(max_deviation=0.03)).passed


def test_centre_sagitta_over_the_limit_is_named_as_such():
    """A flat 1 m square under a pyramid whose base edges are its own: its corners lie on the
    reference, its centre is a h / sqrt(a^2 + h^2) below the faces (a = 500 mm, h = 100 mm:
    98.06 mm), and the message says that only the centres break the limit, and why."""
    a, h = 500.0, 100.0
    sq = PolyMesh([[-a, -a, 0], [a, -a, 0], [a, a, 0], [-a, a, 0]], [[0, 1, 2, 3]])
    sq.metadata["meters_per_unit"] = 0.001
    pyr = PolyMesh(
        [[-a, -a, 0], [a, -a, 0], [a, a, 0], [-a, a, 0], [0, 0, h]],
        [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
    )
    rep = check(sq, pyr)
    (dev,) = [f for f in rep.failures if f.criterion == "deviation"]
    assert dev.value == pytest.approx(a * h / np.hypot(a, h), rel=1e-9)
    assert rep.figures["deviation_corners_max_mm"] == pytest.approx(0.0, abs=1e-9)
    assert "the corners are at most 0 mm off" in rep.message() and "sagitta" in rep.message()
    lifted = sq.with_vertices(sq.vertices + [0, 0, -30.0])  # corners 30 mm off too: no such hint
    assert "sagitta" not in check(lifted, pyr).message()
    assert check(sq, pyr, Gate(max_deviation=0.1)).passed


def test_convex_limit():
    V = np.array(
        [[0, 0, 0], [2, 0, 0], [2, 2, 0], [1, 0.5, 0], [0, 2, 0]], float
    )  # a dart: reflex corner
    m = PolyMesh(V, [[0, 1, 2, 3, 4]])
    assert check(m, gate=Gate(max_stretch=None)).passed
    rep = check(m, gate=Gate(max_stretch=None, convex=True))
    assert rep.failures[0].criterion == "convex" and rep.failures[0].value > 180


def test_check_cli_exit_codes_listing_and_json(tmp_path, capsys):
    bad = save(tmp_path / "bad.usda", _row([0.0, 0.05, 2.0, 3.0]))
    good = save(tmp_path / "good.usda", _row([0.0, 1.0, 2.0]))
    assert main(["check", str(good)]) == 0
    assert "PASS" in capsys.readouterr().out
    assert main(["check", str(bad)]) == 1
    out = capsys.readouterr().out
    pid = polypat.panels(polypat.load(bad), sheet=(9e3, 9e3)).ids[0]
    assert "FAIL: 1 panel(s)" in out and f"{pid}: shortest edge 50 mm" in out
    assert main(["check", str(bad), "--min-edge", "4cm", "--max-stretch", "off", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    assert main(["check", str(bad), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_failing_panels"] == 1 and {f["panel"] for f in doc["failures"]} == {pid}
    # user errors: one line, status 2
    for argv in (
        ["check", str(bad), "--max-deviation", "20mm"],
        ["check", str(bad), "--min-edge", "ten"],
        ["check", str(tmp_path / "missing.usda")],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("polypat: error: "), argv


def test_optimize_strict_applies_the_gate(tmp_path, capsys):
    """A flat pattern on its own plane converges at once; the gate, not convergence, decides --strict.
    With 50 mm edges the default gate (edges >= 100 mm) rejects the converged run, and says so."""
    m = polypat.generate(lattice.planar("hex", 3, 3), "3.4.6.4")
    pat, ref, out, rep = (
        tmp_path / "p.usda",
        tmp_path / "ref.usda",
        tmp_path / "o.usda",
        tmp_path / "r.json",
    )
    save(pat, m)
    save(ref, m)
    base = [
        "optimize",
        str(pat),
        "--reference",
        str(ref),
        "-o",
        str(out),
        "--iterations",
        "3",
        "-q",
        "--report",
        str(rep),
    ]
    assert main(base + ["--strict"]) == 0
    assert "): passed" in capsys.readouterr().out
    assert json.loads(rep.read_text())["gate"]["passed"] is True
    assert main(base + ["--strict", "--min-edge", "2m"]) == 4
    cap = capsys.readouterr()
    assert "gate failed" in cap.err and "shortest edge" in cap.err
    small = m.with_vertices(m.vertices * 0.05)
    save(pat, small)
    save(ref, small)
    assert main(base) == 0  # without --strict the run succeeds, with a warning
    err = capsys.readouterr().err
    assert "converged in mean edges, but the default quality gate rejects the result" in err
    d = json.loads(rep.read_text())
    assert d["gate"]["passed"] is False and d["gate"]["counts"]["min_edge"] == m.n_faces


CONFIG = """\
name = "gated"
[input]
pattern = "pattern.usda"
[output]
png = false
[gate]
min_edge_mm = {min_edge}
max_stretch = false
"""


def test_config_gate_and_batch_marks_the_failing_job(tmp_path, capsys):
    from polypat.batching import batch
    from polypat.pipeline import run

    m = polypat.generate(lattice.planar("hex", 3, 3), "3.4.6.4")
    save(tmp_path / "pattern.usda", m)
    (tmp_path / "pass.toml").write_text(CONFIG.format(min_edge=500))
    (tmp_path / "fail.toml").write_text(CONFIG.format(min_edge=5000))
    r = run(tmp_path / "fail.toml", tmp_path / "out")
    assert r.gate["passed"] is False and r.gate["n_failing_panels"] == m.n_faces
    assert (
        json.loads((tmp_path / "out" / "gated.report.json").read_text())["gate"]["passed"] is False
    )
    assert (
        main(["run", str(tmp_path / "fail.toml"), "-o", str(tmp_path / "o2"), "-q", "--strict"])
        == 4
    )
    assert "gate FAILED" in capsys.readouterr().out
    assert run(tmp_path / "pass.toml", tmp_path / "out").gate["passed"] is True
    res = batch([tmp_path / "pass.toml", tmp_path / "fail.toml"], tmp_path / "b", progress=False)
    assert res.n_failed == 0 and res.n_failed_gate == 1 and "1 failed gate" in res.counts_line()
    # the job's metrics carry the gate's figures (the summary's column is made from them)
    gates = sorted(
        (r.metrics["gate_passed"], r.metrics["gate_failing_panels"]) for r in res.results
    )
    assert gates == [(False, m.n_faces), (True, 0)]
    csv_text = (tmp_path / "b" / "summary.csv").read_text()
    assert f"failed gate ({m.n_faces} panels)" in csv_text and ",pass," in csv_text
    assert "failed-gate" in (tmp_path / "b" / "index.html").read_text()
    # a bad [gate] is a config error before any work
    (tmp_path / "typo.toml").write_text(CONFIG.format(min_edge=500) + "max_flat = 1\n")
    assert main(["run", str(tmp_path / "typo.toml"), "-o", str(tmp_path / "o3")]) == 2
    assert "gate" in capsys.readouterr().err and not (tmp_path / "o3").exists()


def test_default_gate_is_the_documented_one():
    assert DEFAULT_GATE == Gate(
        max_flatness=1e-3, max_deviation=20e-3, min_edge=0.1, max_stretch=3.0
    )
    assert (
        "flatness <= 1 mm" in DEFAULT_GATE.describe()
        and "edges >= 100 mm" in DEFAULT_GATE.describe()
    )


def test_reports_give_model_units_beside_mean_edges(tmp_path, capsys):
    """metrics (and so optimize's summary and run's line) give planarity and closeness in mm too."""
    from polypat.metrics import compute

    m = _row([0.0, 1000.0, 2000.0], mpu=0.001)
    m = m.with_vertices(m.vertices * [1, 1000, 1])
    V = m.vertices.copy()
    V[0, 2] += 8.0
    bent = m.with_vertices(V)
    ref = m.with_vertices(m.vertices + [0, 0, 5.0])
    s = compute(bent, reference=ref).summary
    assert s["meters_per_unit"] == 0.001
    assert s["planarity_max_model"] == pytest.approx(
        s["planarity_max"] * s["mean_edge_length"], rel=1e-12
    )
    assert s["planarity_max_model"] == pytest.approx(2.0, rel=1e-3)  # mm: the lifted corner's panel
    assert s["closeness_max_model"] == pytest.approx(
        s["closeness_max"] * s["mean_edge_length"], rel=1e-12
    )
    src, rsrc = save(tmp_path / "b.usda", bent), save(tmp_path / "r.usda", ref)
    assert main(["metrics", str(src), "--reference", str(rsrc)]) == 0
    out = capsys.readouterr().out
    plan = next(line for line in out.splitlines() if line.startswith("planarity"))
    assert "mean edges" in plan and f"= {s['planarity_max_model']:.4g} mm" in plan
    assert "mm" in next(line for line in out.splitlines() if line.startswith("closeness"))


def test_run_that_converged_but_fails_the_default_gate_says_so(tmp_path, capsys):
    m = polypat.generate(lattice.planar("hex", 3, 3), "3.4.6.4")
    small = m.with_vertices(m.vertices * 0.05)  # 50 mm edges: under the default 100 mm
    save(tmp_path / "pattern.usda", small)
    save(tmp_path / "ref.usda", small)
    (tmp_path / "c.toml").write_text(
        textwrap.dedent("""\
        [input]
        pattern = "pattern.usda"
        reference = "ref.usda"
        [optimize]
        iterations = 3
        [output]
        png = false
        """)
    )
    assert main(["run", str(tmp_path / "c.toml"), "-o", str(tmp_path / "o"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "converged in mean edges, but the default quality gate rejects the result" in err
    report = json.loads((tmp_path / "o" / "c.report.json").read_text())
    assert "shortest edge" in report["gate_warning"] and report["optimization"]["converged"] is True

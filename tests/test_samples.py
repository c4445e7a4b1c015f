"""Every sample of the catalogue, coarse, exactly as its README says, checked by ``polypat metrics``.

For each sample: ``polypat sample NAME -o DIR --coarse`` (once per sample), then for each config
it writes ``polypat run DIR/<config>.toml`` and ``polypat metrics OUT --reference REF --json``,
all through the installed command line (subprocesses). Checked: the paper's planarity tolerance
(max vertex distance to the PCA plane < 1e-2 mean edges; above it for a run the figure shows
over-constrained, ``Variant.planar``), no faces flipped against the reference
normal, no self-intersecting faces, the shortest edge at least half and the largest distance to
the reference at most twice the figures recorded for the config (the ``coarse`` rows of
``polypat/cli/sample_measurements.json``, in mean edges), and the PNG and JSON report written.

Cases that do not reach this are kept with the same assertion and marked ``xfail(strict=True)``
with the numbers measured on a coarse run (the optimizer and symmetry code are not this file's to
fix); a case that starts passing makes the suite fail so the mark gets removed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from polypat.cli.sample import SAMPLES, _measurements

PLANARITY_TOL = 1e-2  # the paper's tolerance (section 7)
#: slack on each config's recorded figures: min edge >= recorded / SLACK, closeness max <= recorded * SLACK
SLACK = 2.0
MEASURED = _measurements()["coarse"]  # sample -> config -> row

#: (sample, config) -> measured reason; strict: an unexpected pass fails the suite
XFAIL: dict = {}

#: measured > 7 s each on a coarse run (still part of CI); the whole file took 91-103 s (149 s next to other runs)
SLOW = {("fig01_knot_3464", "vertex")}


def _cases():
    for name, sample in SAMPLES.items():
        for stem in sample.variants:
            marks = []
            if (name, stem) in SLOW:
                marks.append(pytest.mark.slow)
            if (name, stem) in XFAIL:
                marks.append(pytest.mark.xfail(strict=True, reason=XFAIL[name, stem]))
            yield pytest.param(name, stem, marks=marks, id=f"{name}/{stem}")


def _polypat(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    exe = shutil.which("polypat", path=os.path.dirname(sys.executable)) or shutil.which("polypat")
    cmd = [exe] if exe else [sys.executable, "-m", "polypat"]
    proc = subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"polypat {' '.join(args)} failed:\n{proc.stderr[-2000:]}"
    return proc


@pytest.fixture(scope="module")
def sample_dirs(tmp_path_factory):
    """``polypat sample NAME -o DIR --coarse``, once per sample (lazily)."""
    root = tmp_path_factory.mktemp("samples")
    made: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in made:
            d = root / name
            _polypat("sample", name, "-o", str(d), "--coarse")
            made[name] = d
        return made[name]

    return get


def test_every_sample_and_config_is_covered():
    ids = {(p.values[0], p.values[1]) for p in _cases()}
    assert len(ids) == sum(len(s.variants) for s in SAMPLES.values())
    assert ids == {
        (name, stem) for name, rows in MEASURED.items() for stem in rows
    }  # a recorded row each
    assert set(XFAIL) <= ids and SLOW <= ids  # no stale marks


@pytest.mark.parametrize("name,stem", list(_cases()))
def test_coarse_sample_is_planar_and_regular(sample_dirs, name, stem):
    d = sample_dirs(name)
    config = d / f"{stem}.toml"
    assert config.is_file(), f"{name} does not write {stem}.toml"
    t0 = time.perf_counter()
    _polypat("run", str(config), "-q")
    elapsed = time.perf_counter() - t0
    cfg = tomllib.loads(config.read_text())
    out = d / cfg["output"].get("dir", "out") / f"{cfg['output'].get('name', stem)}.usda"
    ref = d / cfg["input"]["reference"]
    assert out.is_file() and ref.is_file()
    m = json.loads(_polypat("metrics", str(out), "--reference", str(ref), "--json").stdout)
    line = (
        f"{name}/{stem}: planarity {m['planarity_max']:.2e}, min edge {m['min_edge_ratio']:.3f}, "
        f"closeness max {m['closeness_max']:.3f} mean {m['closeness_mean']:.3f}, "
        f"flipped {m['n_flipped']}, self-intersecting {m['n_self_intersecting']}, {elapsed:.1f} s"
    )
    print(line)
    assert m["n_faces"] > 0 and m["mean_edge_length"] > 0
    if SAMPLES[name].variants[stem].planar:
        assert m["planarity_max"] < PLANARITY_TOL, line
    else:  # the figure shows this run over-constrained (Fig. 4 left)
        assert m["planarity_max"] > PLANARITY_TOL, line
    assert m["n_flipped"] == 0, line
    assert m["n_self_intersecting"] == 0, line
    _, min_edge, closeness_max, *_ = MEASURED[name][stem]
    assert m["min_edge_ratio"] >= min_edge / SLACK, f"{line}; recorded min edge {min_edge}"
    assert m["closeness_max"] <= closeness_max * SLACK, (
        f"{line}; recorded closeness max {closeness_max}"
    )
    assert out.with_suffix(".png").is_file() and out.with_name(f"{out.stem}.report.json").is_file()


def test_fig04_free_variants_show_the_figure(sample_dirs):
    """Fig. 4 middle and right as the sample's free-boundary variants: both planar, the
    unregularized quads far from half-turn symmetric about their edge midpoints, the regularized
    ones close (measured coarse: pair defect max 0.89 against 0.055 mean edges)."""
    import polypat
    from polypat import symmetry

    d = sample_dirs("fig04_bilinear_quads")
    ref = polypat.load_reference(d / "reference_hp_wide.obj")
    defect = {}
    for stem in ("no_regularizer_free", "edge_midpoint_free"):
        _polypat("run", str(d / f"{stem}.toml"), "-q", "-o", str(d / "figure"))
        mesh = polypat.load(d / "figure" / f"{stem}.usda")
        defect[stem] = symmetry.pair_defects(
            mesh, symmetry.configure(mesh, "edge-midpoint"), ref
        ).max()
    assert defect["edge_midpoint_free"] < 0.1 < 0.5 < defect["no_regularizer_free"], defect


def test_quickstart_sample_is_quick(sample_dirs):
    """The main README's set-up command: fig17 coarse, 3464_face, well under 30 s."""
    d = sample_dirs("fig17_cyclide_patterns")
    t0 = time.perf_counter()
    _polypat("run", str(d / "3464_face.toml"), "-q", "-o", str(d / "quick"))
    assert time.perf_counter() - t0 < 30
    assert (d / "quick" / "3464_face.usda").is_file()


def test_fig17_ends_with_check_and_panels(sample_dirs):
    """The fig17 README's last commands, as written there (run from the folder above the sample):
    polypat check fails the default gate as the README says, polypat panels writes the sheets and
    the schedule whose figures the README shows."""
    import csv
    import shlex

    from polypat.cli.sample import SAMPLES, fabrication_commands

    name = "fig17_cyclide_patterns"
    d = sample_dirs(name)
    fab = SAMPLES[name].fabrication
    if not (d / "out" / f"{fab.variant}.usda").is_file():
        _polypat("run", str(d / f"{fab.variant}.toml"), "-q")
    check, panels = (shlex.split(c)[1:] for c in fabrication_commands(name))
    exe = shutil.which("polypat", path=os.path.dirname(sys.executable)) or shutil.which("polypat")
    cmd = [exe] if exe else [sys.executable, "-m", "polypat"]
    proc = subprocess.run(
        cmd + check + ["--json"], capture_output=True, text=True, timeout=300, cwd=d.parent
    )
    assert proc.returncode == 1, proc.stderr[-2000:]
    gate = json.loads(proc.stdout)
    assert gate["counts"]["deviation"] > 0 and gate["figures"]["flatness_max_mm"] < 1.0
    proc = subprocess.run(
        cmd + panels + ["--json"], capture_output=True, text=True, timeout=600, cwd=d.parent
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads(proc.stdout)
    out = d / f"{fab.variant}-panels"
    assert (out / "sheet_001.svg").is_file() and len(list(out.glob("sheet_*.dxf"))) == s["n_sheets"]
    with open(out / "schedule.csv", newline="") as fh:
        assert sum(1 for _ in csv.DictReader(fh)) == s["n_panels"]
    # the README's figures (measured on this coarse run; the optimizer's result may move a little)
    assert f"{s['n_panels']} panels (3 tile types)" in fab.measured
    assert s["flatness_max"] < 1.0 and 0.4 < s["material_use"] < 0.8

"""The deviation band (max_deviation=, --max-deviation, [optimize] max_deviation), the health of the
returned iterate and which iterate is returned (issues #19 and #22)."""

import json

import numpy as np
import pytest

from _surfaces import lifted
from polypat import OptimizationError, lattice
from polypat.metrics import compute
from polypat.optimization import optimize
from polypat.optimization.band import parse_max_deviation, regions


# ------------------------------------------------------------------ known answers
def test_a_planar_pattern_within_the_band_stays_put():
    # an exact lift onto a rotational paraboloid is planar (section 3); the reference is a tessellation
    # of it, so the vertices are within the band but not on it: returned unchanged
    for kind in ("hex", "quad"):
        m, ref = lifted(lattice.planar(kind, 5, 5), "rotational", grid=120)
        res = optimize(m, ref)
        assert res.converged and "returned unchanged" in res.message
        assert np.abs(res.mesh.vertices - m.vertices).max() < 1e-9
        assert res.health["bounds"]["band"]["ok"] and res.iterations == 0


def test_an_optimized_pattern_optimized_again_stays_put():
    m, ref = lifted(lattice.planar("hex", 5, 5), "mixed")
    first = optimize(m, ref, boundary="guided")
    assert first.converged and first.metrics.summary["planarity_max"] < 1e-3
    again = optimize(first.mesh, ref, boundary="guided")
    assert again.converged and np.abs(again.mesh.vertices - first.mesh.vertices).max() < 1e-9


def test_a_band_of_zero_pins_the_vertices_to_a_planar_reference():
    m = lattice.planar("hex", 4, 4)
    rng = np.random.default_rng(1)
    V = m.vertices.copy()
    V[:, 2] += 0.05 * m.mean_edge_length * rng.standard_normal(m.n_vertices)  # lifted off the plane
    m = m.with_vertices(V)
    ref = lattice.planar("tri", 12, 12, edge_length=1.5)
    # without closeness, planarity alone leaves the faces planar but tilted off the plane ...
    loose = optimize(m, ref, weights={"closeness": 0}, max_deviation=None)
    assert np.abs(loose.mesh.vertices[:, 2]).max() > 0.01 * m.mean_edge_length
    # ... a band of 0 puts every vertex back on it
    pinned = optimize(m, ref, weights={"closeness": 0}, max_deviation=0)
    assert np.abs(pinned.mesh.vertices[:, 2]).max() < 1e-6 * m.mean_edge_length
    assert pinned.metrics.summary["planarity_max"] < 1e-6 and pinned.converged


# ------------------------------------------------------------------ the band holds
def test_the_band_holds_where_planar_tiles_would_leave_the_surface():
    # hexagons on a parabolic cylinder: planar without a band 0.09 mean edges off the surface; with
    # the default band they stay within 0.05, and the faces that cannot get planar there are named
    from _surfaces import height_grid

    m = lattice.planar("hex", 5, 5)
    R = float(np.abs(m.vertices[:, :2]).max())
    f = lambda x, y: 0.25 * x * x / R  # noqa: E731
    m, ref = lattice.lift(m, f), height_grid(f, 1.3 * R, 60)
    free = optimize(m, ref, iterations=60, max_deviation=None)
    assert free.converged and free.metrics.summary["closeness_max"] > 0.08
    banded = optimize(m, ref, iterations=60)
    s = banded.metrics.summary
    assert s["closeness_max"] <= 0.05 * 1.001 and s["min_edge_ratio"] >= 0.3
    assert not banded.converged and s["planarity_max"] > 1e-3
    inf = banded.health["infeasible"]
    assert (
        inf["band_binds"]
        and inf["regions"]
        and inf["n_faces"] == int(np.count_nonzero(banded.metrics.planarity > 1e-3))
    )
    faces = set().union(*(r["faces"] for r in inf["regions"]))
    assert faces == set(np.flatnonzero(banded.metrics.planarity > 1e-3).tolist())
    line = next(
        w
        for w in banded.warnings
        if w.startswith("planarity cannot be reached inside the deviation band")
    )
    assert "around (" in line and "[faces " in line
    # a wider band lets them get planar
    wide = optimize(m, ref, iterations=60, max_deviation="0.1e")
    assert wide.converged and wide.metrics.summary["closeness_max"] <= 0.1


def test_the_band_in_model_units_and_in_millimetres():
    m, ref = lifted(lattice.planar("hex", 5, 5), "mixed")
    mel = m.mean_edge_length
    mm = m.copy()
    mm.metadata = {**m.metadata, "meters_per_unit": 1.0}  # the pattern in metres
    d, label = parse_max_deviation("20mm", mm, mel)
    assert d == pytest.approx(0.02 / mel) and label.startswith("20 mm")
    assert parse_max_deviation(0.02, m, mel)[0] == pytest.approx(0.02 / mel)
    assert parse_max_deviation("0.05e", m, mel)[0] == 0.05
    assert (
        parse_max_deviation("none", m, mel)[0] is None
        and parse_max_deviation(None, m, mel)[0] is None
    )
    for bad in ("-1", "2 furlongs", "abc", True, [1]):
        with pytest.raises(OptimizationError):
            parse_max_deviation(bad, mm, mel)
    with pytest.raises(OptimizationError, match="records no units"):
        parse_max_deviation("20mm", m, mel)
    res = optimize(mm, ref, max_deviation=f"{0.03 * mel * 1000:g}mm")
    s = res.metrics.summary  # closeness in the result's mean edges; the band in the input's
    assert s["closeness_max"] * s["mean_edge_length"] <= 0.03 * mel * 1.001
    assert res.health["bounds"]["band"]["limit"] == pytest.approx(0.03)


def test_panel_centres_in_the_band():
    m, ref = lifted(lattice.planar("hex", 5, 5), "positive")
    res = optimize(m, ref, band="centres", max_deviation="0.02e")
    assert res.health["band"] == "centres" and "centres_value" in res.health["bounds"]["band"]
    c = compute(res.mesh, ref, face_closeness=True).summary
    assert c["closeness_face_max"] <= 0.02 * 1.01 and c["closeness_max"] <= 0.02 * 1.01
    with pytest.raises(OptimizationError, match="band must be"):
        optimize(m, ref, band="faces")


def test_regions_are_connected_components_across_shared_edges():
    m = lattice.planar("quad", 6, 1)  # a row of six quads
    comps = regions(m, [0, 1, 3, 4, 5])
    assert [sorted(c.tolist()) for c in comps] == [[3, 4, 5], [0, 1]]
    assert regions(m, []) == []


# ------------------------------------------------------------------ the returned iterate
def test_a_run_that_does_not_converge_returns_its_most_planar_healthy_iterate():
    # the iteration limit cuts the run short while planarity still swings; the returned iterate is the
    # least non-planar healthy one seen, not the last
    m, ref = lifted(lattice.planar("hex", 5, 5), "mixed")
    res = optimize(m, ref, iterations=8, tolerance=1e-9)
    healthy = [h for h in res.history if "unhealthy" not in h]
    best = min(healthy, key=lambda h: h["planarity_max"])
    assert not res.converged and res.health["returned_iteration"] == best["iteration"]
    assert res.metrics.summary["planarity_max"] == pytest.approx(best["planarity_max"], rel=1e-6)
    assert "least non-planar iterate that keeps the tiles healthy" in res.health["returned_because"]
    if best["iteration"] != res.iterations:
        assert f"returning iteration {best['iteration']}" in res.message


def test_a_shrunk_result_is_never_converged():
    # #22: the vertex symmetry at 100x its weight, without fading, pulls a (3,6,3,6) pattern to nothing
    from polypat import symmetry
    from polypat.patterns import generate

    h = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    m = lattice.lift(generate(lattice.planar("hex", 4, 4), "3.6.3.6"), h)
    ref = lattice.lift(lattice.planar("tri", 40, 46, edge_length=0.5), h)
    cfg = symmetry.configure(m, "vertex")
    terms = [
        ("planarity", {}),
        ("closeness", {}),
        ("self-intersection", {}),
        ("edge-ratio", {}),
        ("min-edge", {}),
        ("edge-proportion", {}),
    ] + cfg.energy_terms()
    res = optimize(
        m,
        ref,
        terms=terms,
        weights={"symmetry-axial": 100},
        max_deviation=None,
        solver_options={"fade_regularizers": False},
    )
    area = res.mesh.face_areas.sum() / m.face_areas.sum()
    assert area < 0.8 and not res.converged
    assert res.message.startswith("not converged") and (
        "shrank" in res.message or "edge" in res.message
    )
    assert "area" in res.health["failed"] or "min_edge" in res.health["failed"]


# ------------------------------------------------------------------ quads far from planar
def _far_quads(f, target=0.1, seed=0):
    m = lattice.lift(lattice.planar("quad", 12, 12), f)
    noise = (
        np.random.default_rng(seed).standard_normal(m.n_vertices)[:, None]
        * m.vertex_normals
        * m.mean_edge_length
    )
    lo, hi = 0.0, 0.5
    for _ in range(30):  # bisect the noise amplitude to planarity ~ target
        a = 0.5 * (lo + hi)
        lo, hi = (
            (a, hi)
            if compute(m.with_vertices(m.vertices + a * noise)).summary["planarity_max"] < target
            else (lo, a)
        )
    return m.with_vertices(m.vertices + lo * noise)


@pytest.mark.parametrize(
    "surface,angle", [("monkey-bowl", 0), ("monkey-bowl", 35), ("gauss", 0), ("gauss", 35)]
)
def test_quads_far_from_planar_get_planar_within_the_band(surface, angle):
    f0 = {
        "monkey-bowl": lambda x, y: 0.004 * (x**3 - 3 * x * y * y) + 0.03 * (x * x + y * y),
        "gauss": lambda x, y: 3.0 * np.exp(-(x * x + 0.6 * y * y) / 30),
    }[surface]
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    f = lambda x, y: f0(c * x + s * y, -s * x + c * y)  # noqa: E731  (principal directions turned by angle)
    m = _far_quads(f)
    ref = lattice.lift(lattice.planar("tri", 64, 74, edge_length=12.6 / 64), f)
    res = optimize(m, ref)
    s0, s1 = res.initial_metrics.summary, res.metrics.summary
    assert s0["planarity_max"] == pytest.approx(0.1, rel=1e-3)
    assert res.converged and s1["planarity_max"] < 1e-3
    assert s1["min_edge_ratio"] >= 0.4 and s1["closeness_max"] <= 0.05 * 1.001
    assert s1["n_flipped"] == 0 and s1["n_self_intersecting"] == 0
    # the solver's health check saw the returned iterate itself (its band figure was once the step
    # before's: 0.99 of the band where the result was 1.04 outside it), never less than the exact one
    got = (
        res.history[res.health["returned_iteration"] - 1]["band_excess"]
        * res.health["bounds"]["band"]["limit"]
    )
    assert got >= res.health["bounds"]["band"]["value"] * (1 - 1e-9)


# ------------------------------------------------------------------ CLI and configs
def test_cli_max_deviation_and_the_report(tmp_path, capsys):
    from polypat.cli import main
    from polypat.io import save

    m, (V, F) = lifted(lattice.planar("hex", 4, 4), "mixed", grid=40)
    save(tmp_path / "p.obj", m)
    from _unseen import write_obj

    write_obj(tmp_path / "ref.obj", V, F)
    out = tmp_path / "out.obj"
    # a unit needs the pattern's units
    assert (
        main(
            [
                "optimize",
                str(tmp_path / "p.obj"),
                "--reference",
                str(tmp_path / "ref.obj"),
                "-o",
                str(out),
                "--max-deviation",
                "20mm",
                "-q",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "records no units" in err and "Traceback" not in err and not out.exists()
    code = main(
        [
            "optimize",
            str(tmp_path / "p.obj"),
            "--reference",
            str(tmp_path / "ref.obj"),
            "-o",
            str(out),
            "--units",
            "m",
            "--max-deviation",
            "50mm",
            "--json",
            "-q",
        ]
    )
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["health"]["max_deviation"].startswith("50 mm")
    assert rep["health"]["bounds"]["band"]["limit"] == pytest.approx(0.05 / m.mean_edge_length)
    assert rep["metrics"]["closeness_max"] * rep["metrics"]["mean_edge_length"] <= 0.05 * 1.001


def test_config_max_deviation(tmp_path):
    from polypat.errors import ConfigError
    from polypat.io import save
    from polypat.pipeline import load_config, run

    m, (V, F) = lifted(lattice.planar("hex", 3, 3), "mixed", grid=30)
    save(tmp_path / "pattern.usda", m)
    from _unseen import write_obj

    write_obj(tmp_path / "ref.obj", V, F)
    cfg_text = (
        '[input]\nreference = "ref.obj"\npattern = "pattern.usda"\n[optimize]\nmax_deviation = "0.03e"\n'
        'band = "centres"\n[output]\nusd = false\npng = false\n'
    )
    (tmp_path / "c.toml").write_text(cfg_text)
    res = run(load_config(tmp_path / "c.toml"))
    h = res.optimization.health
    assert h["bounds"]["band"]["limit"] == pytest.approx(0.03) and h["band"] == "centres"
    (tmp_path / "bad.toml").write_text(cfg_text.replace('band = "centres"', 'band = "faces"'))
    with pytest.raises(ConfigError):
        load_config(tmp_path / "bad.toml")


# ------------------------------------------------------------------ unseen-style surfaces, CLI defaults
#: a CI subset of benchmarks/bench_unseen.py (all six surfaces x four patterns there): four units, a
#: crease, a fold, and a coarse wavy shell where planarity is not reached inside the band
UNSEEN_CI = [
    ("hypar-m", "3.4.6.4"),
    ("bubble-canopy-mm", "4.8.8"),
    ("creased-station-roof-cm", "6.6.6"),
    ("twisted-strip-mm", "4.6.12"),
    ("wavy-hall-ft", "6.6.6"),
    # its base's shortest edges are on the boundary (0.372 mean edges); the (4,8,8) keeps them at
    # their length while its mean edge grows: 0.279, above the floor, and said (measured)
    ("creased-station-roof-cm", "4.8.8"),
]


@pytest.fixture(scope="module")
def unseen_rows(tmp_path_factory):
    pytest.importorskip("gpytoolbox")
    pytest.importorskip("pyinstantmeshes")
    from _unseen import pipeline, row, table
    from polypat.cli import main

    folder = tmp_path_factory.mktemp("unseen")
    out = []
    for surface, pattern in UNSEEN_CI:
        rep = pipeline(main, folder, surface, pattern, faces=120)
        out.append((row(surface, pattern, rep), rep))
    print("\n" + table([r for r, _ in out]))  # the figures (pytest -s)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("i", range(len(UNSEEN_CI)))
def test_unseen_surfaces_through_the_cli_with_defaults(unseen_rows, i):
    r, rep = unseen_rows[i]
    assert not any(rep["exit"].values()), rep["exit"]
    h = rep["health"]
    b = h["bounds"]
    assert b["band"]["ok"] and r["closeness_max"] * rep["metrics"]["mean_edge_length"] <= (
        b["band"]["limit"] * rep["problem"]["frame"]["scale"] * 1.001
    )  # within the band (0.05 input mean edges)
    assert b["min_edge"]["ok"] and r["min_edge"] >= min(0.3, b["min_edge"]["limit"])
    if r["min_edge"] < 0.3:  # the input's short edges kept at their length: said, and where
        inh = b["min_edge"]["inherited"]
        assert inh["shortest"] == pytest.approx(r["min_edge"]) and len(inh["where"]) == 3
        assert inh["mean_edge_growth"] > 1.0 and inh["on_boundary"] >= 1
        (w,) = [w for w in rep["warnings"] if w.startswith("short edges kept at")]
        assert "kept at their input length" in w and "polypat base --boundary-align yes" in w
    else:
        assert "inherited" not in b["min_edge"]
    assert r["flipped"] == 0 and r["self_intersecting"] == 0
    if r["planarity"] < 1e-3:
        assert rep["converged"] or "area" in h["failed"], rep["message"]
    else:  # not planar inside the band: the report names the regions
        inf = h["infeasible"]
        assert (
            not rep["converged"]
            and inf["regions"]
            and all(len(g["centroid"]) == 3 and g["faces"] for g in inf["regions"])
        )
        assert any(
            w.startswith("planarity cannot be reached inside the deviation band") and "[faces " in w
            for w in rep["warnings"]
        )


@pytest.mark.slow
def test_the_ci_subset_has_a_run_with_kept_short_edges(unseen_rows):
    # the roof's (4,8,8) exercises the report above; if it reaches 0.3 some day, pick another case
    assert any("inherited" in rep["health"]["bounds"]["min_edge"] for _, rep in unseen_rows)


def test_hexagons_that_turn_non_convex_did_not_shrink():
    """Planar hexagons on a monkey-saddle bowl turn non-convex where the curvature is negative and
    lose face area (the optimizer benchmark's 390-vertex case: 67 % of it) while the pattern keeps
    most of its extent (81 %): converged, with a warning that says so, not "shrank"."""
    from polypat import PolyMesh

    m = lattice.planar("hex", 13, 13)
    R = float(np.abs(m.vertices[:, :2]).max())

    def h(x, y):
        return 0.15 * (x**3 / R - 3 * x * y * y / R + x * x + y * y) / R

    m = lattice.lift(m, h)
    t = np.linspace(-1.3 * R, 1.3 * R, 60)
    X, Y = np.meshgrid(t, t)
    i = np.arange(59)
    I, J = np.meshgrid(i, i)
    a = (J * 60 + I).ravel()
    ref = PolyMesh(
        np.c_[X.ravel(), Y.ravel(), h(X.ravel(), Y.ravel())],
        np.r_[np.c_[a, a + 1, a + 61], np.c_[a, a + 61, a + 60]],
    )
    res = optimize(m, ref)
    area = res.health["bounds"]["area"]
    assert area["value"] < 0.8 and area["spread"] >= 0.8 and area["ok"]
    assert res.converged, res.message
    assert any(w.startswith("the tiles lost area") for w in res.warnings)
    assert not any("shrank" in w for w in res.warnings)

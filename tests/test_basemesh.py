"""Base meshes: parametric lattices and remeshed triangle meshes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from polypat import PolyMesh, basemesh, coverage, lattice, load, surfaces
from polypat.cli import main
from polypat.errors import ConfigError
from polypat.basemesh.remesh import SHORT_EDGE
from polypat.optimization import optimize

GENUS1 = ["torus", "cyclide", "torus-knot"]
OPEN = ["hyperbolic-paraboloid", "monkey-saddle", "catenoid", "roof", "six"]


def _check_base(mesh, surf, kind):
    report = mesh.validate()
    assert report.ok, report.summary()
    assert "inconsistent-orientation" not in report
    assert mesh.n_components == 1
    # oriented along the surface normal
    uv = mesh.vertex_data["polypat:uv"]
    n = surf.normal(uv[:, 0], uv[:, 1])
    vn = np.zeros((mesh.n_faces, 3))
    np.add.at(vn, mesh.corner_face, n[mesh.face_indices])
    assert np.all((mesh.face_normals * vn).sum(1) > 0)
    # vertices lie on the surface
    assert np.allclose(mesh.vertices, surf.evaluate(uv[:, 0], uv[:, 1]))
    r = mesh.metadata["base"]
    el = mesh.edge_lengths
    assert r["edge_length_cv"] == pytest.approx(el.std() / el.mean())
    assert r["kind"] == kind and r["faces"] == mesh.n_faces
    return r


@pytest.mark.parametrize("kind", ["hex", "quad", "tri"])
@pytest.mark.parametrize("name", GENUS1)
def test_closed_genus1_bases_have_no_singularities(name, kind):
    surf = surfaces.get(name)
    mesh = basemesh.parametric_base(surf, kind, faces=250)
    r = _check_base(mesh, surf, kind)
    assert r["closed"] and mesh.euler_characteristic == 0
    assert r["singularities"]["total"] == 0
    assert set(mesh.degree_histogram()) == {basemesh.REGULAR[kind][0]}
    assert np.all(mesh.vertex_degree == basemesh.REGULAR[kind][1])
    assert 150 < mesh.n_faces < 400


@pytest.mark.parametrize("kind", ["hex", "quad", "tri"])
@pytest.mark.parametrize("name", OPEN)
def test_open_surface_bases(name, kind):
    surf = surfaces.get(name)
    mesh = basemesh.parametric_base(surf, kind, faces=150)
    r = _check_base(mesh, surf, kind)
    assert not r["closed"]
    assert r["singularities"]["faces"] == 0 and r["singularities"]["vertices"] == 0
    assert r["edge_length_cv"] < 0.25


def test_density_by_edge_length_and_by_faces():
    surf = surfaces.get("roof")
    a = basemesh.parametric_base(surf, "quad", edge_length=2.0)
    assert a.metadata["base"]["edge_length_mean"] == pytest.approx(2.0, rel=0.08)
    b = basemesh.parametric_base(surf, "hex", faces=300)
    assert b.n_faces == pytest.approx(300, rel=0.15)
    with pytest.raises(ConfigError, match="either edge_length or faces"):
        basemesh.parametric_base(surf, "hex", faces=10, edge_length=1.0)
    with pytest.raises(ConfigError, match="exceeds"):
        basemesh.parametric_base(surf, "hex", edge_length=100.0)
    with pytest.raises(ConfigError, match="unknown base kind"):
        basemesh.parametric_base(surf, "pent")
    with pytest.raises(ConfigError, match="poles"):
        basemesh.parametric_base(surfaces.get("sphere"), "quad")


def test_cyclide_reparametrization_and_cv():
    # an eccentric cyclide: arc length helps a little (0.34 -> 0.32); its CV stays high because the
    # tube's circles range over 2 pi (d - c) .. 2 pi (d + c), which a singularity-free lattice with
    # a fixed count around each circle cannot equalize
    cyc = surfaces.get("cyclide", a=10.0, c=2.5, d=4.5)
    nat = basemesh.parametric_base(cyc, "hex", faces=400, reparametrize=False)
    arc = basemesh.parametric_base(cyc, "hex", faces=400, reparametrize=True)
    assert (
        nat.metadata["base"]["chart"] == "natural" and arc.metadata["base"]["chart"] == "arc-length"
    )
    assert arc.metadata["base"]["edge_length_cv"] < nat.metadata["base"]["edge_length_cv"] - 0.01
    # a slender cyclide: after reparametrization below 0.15 for every kind
    slender = surfaces.get("cyclide", a=10.0, c=0.4, d=2.0)
    for kind in ("hex", "quad", "tri"):
        m = basemesh.parametric_base(slender, kind, faces=400, reparametrize=True)
        assert m.metadata["base"]["edge_length_cv"] < 0.15, kind


@pytest.mark.xfail(
    strict=True,
    reason=(
        "acceptance 'CV below 0.15 on the cyclide' not met on the default cyclide (a=10, c=1.5, d=4), "
        "300 faces, arc length: hex 0.25, quad 0.29, tri 0.25, diagonal quad 0.21. Its curvature "
        "circles have radii 6-14 m (around the ring) and 2.5-5.5 m (around the tube); a lattice "
        "without singularities has a fixed count around each. Measured alternatives: 1D "
        "reparametrizations minimizing the CV itself (4 Fourier modes per axis) hex 0.21, tri 0.21, "
        "quad 0.28, diagonal quad 0.04 but with rhombi (mean diagonal ratio 2.0, max 4.9); the "
        "conformal chart (square cells) 0.44; a torus of revolution with the same a, d: 0.18-0.20"
    ),
)
def test_default_cyclide_cv_below_0_15():
    cyc = surfaces.get("cyclide")
    for kind, align in (("hex", None), ("quad", None), ("tri", None), ("quad", "diagonal")):
        m = basemesh.parametric_base(cyc, kind, faces=300, align=align)
        assert m.metadata["base"]["chart"] == "arc-length"
        assert m.metadata["base"]["edge_length_cv"] < 0.15, (kind, align)


def test_arc_length_chart_equalizes_mean_speed():
    six = surfaces.get(
        "six"
    )  # plan radius shrinks from 18 to 8 m: natural chart 2.2 x denser at the end
    chart = basemesh.ArcLengthChart(six)
    s = np.linspace(0.02, 0.98, 25)
    u, _ = chart.to_uv(s, np.full_like(s, 0.5))
    du = np.gradient(u, s)
    vv = np.linspace(-1, 1, 33)
    speed = np.array([np.sqrt(six.first_fundamental_form(ui, vv)[0]).mean() for ui in u])
    ds_dist = (speed * du)[1:-1]  # metres per unit s, should be constant = Ls (ends: one-sided)
    assert np.ptp(ds_dist) / ds_dist.mean() < 0.02
    assert chart.speed_cv[0] > 0.2
    s2, t2 = chart.from_uv(*chart.to_uv(s, s))
    assert np.allclose(s2, s, atol=1e-6) and np.allclose(t2, s, atol=1e-6)


def test_curvature_alignment_on_the_bilinear_surface():
    hp = surfaces.get(
        "hyperbolic-paraboloid"
    )  # rulings = parameter lines, principal directions at 45 deg
    plain = basemesh.parametric_base(hp, "quad", faces=200)
    aligned = basemesh.parametric_base(hp, "quad", faces=200, align="curvature")
    assert plain.metadata["base"]["alignment_error_deg"] > 40
    assert aligned.metadata["base"]["alignment_error_deg"] < 2
    assert abs(abs(aligned.metadata["base"]["rotation_deg"]) - 45) < 2
    _check_base(aligned, hp, "quad")
    # curvature-line charts are aligned as they are
    cyc = basemesh.parametric_base("cyclide", "quad", faces=200, align="curvature")
    assert (
        cyc.metadata["base"]["rotation_deg"] == 0
        and cyc.metadata["base"]["alignment_error_deg"] < 1e-3
    )


@pytest.mark.parametrize("name", ["cyclide", "torus-knot", "catenoid", "six"])
def test_diagonal_quad_lattice(name):
    """align='diagonal': squares whose diagonals run along the parameter (curvature) lines."""
    surf = surfaces.get(name)
    mesh = basemesh.parametric_base(surf, "quad", faces=300, align="diagonal")
    r = _check_base(mesh, surf, "quad")
    assert r["layout"] == "diagonal" and r["singularities"]["faces"] == 0
    assert set(mesh.degree_histogram()) == {4}
    assert 200 < mesh.n_faces < 420
    if all(surf.periodic):
        assert r["closed"] and r["singularities"]["total"] == 0
        assert np.all(mesh.vertex_degree == 4)
    # each square's diagonals: one along u, one along v (in the parameter domain, seams unwrapped)
    uv = mesh.vertex_data["polypat:uv"][mesh.face_indices.reshape(-1, 4)]
    for ax, per in enumerate(surf.periodic):
        if per:
            lo, hi = surf.domain[ax]
            d = uv[..., ax] - uv[:, :1, ax]
            uv[..., ax] -= np.round(d / (hi - lo)) * (hi - lo)
    d02, d13 = uv[:, 2] - uv[:, 0], uv[:, 3] - uv[:, 1]
    span = np.ptp(mesh.vertex_data["polypat:uv"], axis=0)
    assert np.all(np.abs(d02[:, 1]) < 1e-9 * span[1]) and np.all(np.abs(d13[:, 0]) < 1e-9 * span[0])
    if surf.curvature_chart:
        assert r["alignment_error_deg"] < 3  # the knot's frame closes with a small uniform twist
    with pytest.raises(ConfigError, match="diagonal"):
        basemesh.parametric_base(surf, "hex", faces=300, align="diagonal")


def test_centroid_dual_of_a_periodic_triangle_lattice_is_the_hex_lattice():
    tri = basemesh.parametric_base("torus", "tri", faces=300)
    dual = basemesh.centroid_dual(tri)
    assert dual.validate().ok
    assert set(dual.degree_histogram()) == {6}
    assert dual.n_faces == tri.n_vertices and dual.n_vertices == tri.n_faces
    # same orientation as the primal: outward on the torus
    assert dual.to_trimesh().volume > 0


def test_singularity_report():
    tri = basemesh.parametric_base("roof", "tri", faces=100)
    s = basemesh.singularities(tri, "tri")
    assert s["total"] == 0
    hexish = basemesh.centroid_dual(tri)  # boundary rings dropped; interior all valence 6
    assert basemesh.singularities(hexish, "hex")["faces"] == 0


# ------------------------------------------------------------ triangle-mesh route
@pytest.fixture(scope="module")
def torus_ref():
    return surfaces.get("torus").mesh(64)


def test_isotropic_tri_and_dual_hex(torus_ref):
    pytest.importorskip("gpytoolbox")
    tri = basemesh.mesh_base(torus_ref, "tri", faces=300, method="isotropic")
    assert tri.validate().ok and set(tri.degree_histogram()) == {3}
    assert tri.metadata["base"]["closed"] and tri.euler_characteristic == 0
    assert tri.n_faces == pytest.approx(300, rel=0.3)
    assert tri.metadata["base"]["edge_length_cv"] < 0.2
    assert tri.to_trimesh().volume > 0  # oriented like the reference
    hexd = basemesh.mesh_base(torus_ref, "hex", faces=200, method="isotropic")
    r = hexd.metadata["base"]
    assert hexd.validate().ok and r["closed"] and hexd.euler_characteristic == 0
    # the dual of an isotropic (not field-aligned) triangulation has 5- and 7-gons
    assert r["singularities"]["faces"] > 0
    assert set(r["singularities"]["face_degrees"]) <= {4, 5, 7, 8}
    assert hexd.to_trimesh().volume > 0


@pytest.mark.parametrize("kind", ["quad", "hex"])
def test_field_aligned(torus_ref, kind):
    pytest.importorskip("pyinstantmeshes")
    m = basemesh.mesh_base(torus_ref, kind, faces=200, method="field-aligned")
    r = m.metadata["base"]
    assert m.validate().ok and r["closed"] and m.euler_characteristic == 0
    assert r["method"] == "field-aligned"
    regular = basemesh.REGULAR[kind][0]
    assert m.degree_histogram().get(regular, 0) > 0.8 * m.n_faces
    assert m.to_trimesh().volume > 0


def test_field_aligned_retries_where_instant_meshes_leaves_a_non_manifold_edge(
    tmp_path, monkeypatch
):
    """On this torus (read back from OBJ, as ``polypat base torus.obj`` does) at 250 hex faces Instant
    Meshes' triangles have an edge of 4 faces (measured), which the dual cannot take: the base is
    made at a nearby edge length instead."""
    pytest.importorskip("pyinstantmeshes")
    from polypat.errors import MeshError
    from polypat.io import load, save

    save(tmp_path / "torus.obj", surfaces.get("torus").mesh(80))
    ref = load(tmp_path / "torus.obj", repair=True)
    monkeypatch.setattr(basemesh.remesh, "_RETRY_LENGTHS", (1.0,))
    try:
        basemesh.mesh_base(ref, "hex", faces=250, method="field-aligned")
        pytest.skip("this Instant Meshes build gives a manifold mesh here: nothing to retry")
    except MeshError as exc:
        assert "non-manifold" in str(exc) and "another edge length or face count" in str(exc)
    monkeypatch.undo()
    m = basemesh.mesh_base(ref, "hex", faces=250, method="field-aligned")
    assert m.validate().ok and m.metadata["base"]["closed"] and m.euler_characteristic == 0


def test_field_aligned_hex_has_fewer_singularities_than_the_isotropic_dual(torus_ref):
    pytest.importorskip("pyinstantmeshes")
    pytest.importorskip("gpytoolbox")
    iso = basemesh.mesh_base(torus_ref, "hex", faces=300, method="isotropic")
    fa = basemesh.mesh_base(torus_ref, "hex", faces=300, method="field-aligned")
    assert (
        fa.metadata["base"]["singularities"]["total"]
        < iso.metadata["base"]["singularities"]["total"]
    )


def test_missing_remesher_names_it(monkeypatch, torus_ref):
    import sys

    from polypat.errors import PolypatError

    monkeypatch.setitem(sys.modules, "gpytoolbox", None)  # import now raises ImportError
    monkeypatch.setitem(sys.modules, "pyinstantmeshes", None)
    # both are core dependencies: a broken install is told to reinstall polypat
    with pytest.raises(
        PolypatError, match=r"'gpytoolbox', which is not installed.*reinstall polypat"
    ):
        basemesh.mesh_base(torus_ref, "tri", method="isotropic")
    with pytest.raises(
        PolypatError, match=r"'pyinstantmeshes', which is not installed.*reinstall polypat"
    ):
        basemesh.mesh_base(torus_ref, "quad")


# ------------------------------------------------------------------- CLI
def test_cli_base_from_surface_and_from_file(tmp_path, capsys):
    out = tmp_path / "base.usda"
    assert (
        main(["base", "cyclide", "--kind", "hex", "--faces", "200", "-o", str(out), "--json"]) == 0
    )
    rep = json.loads(capsys.readouterr().out)
    assert rep["singularities"]["total"] == 0 and "edge_length_cv" in rep
    mesh = load(out)
    assert mesh.metadata["base"]["faces"] == mesh.n_faces
    assert main(["base", "hexagons", "-o", str(out)]) == 2
    assert "neither a mesh file nor a surface" in capsys.readouterr().err
    missing = tmp_path / "roof_scan.obj"  # a path: the message says the file is not there
    assert main(["base", str(missing), "-o", str(out)]) == 2
    assert f"{missing}: no such file" in capsys.readouterr().err
    assert main(["base", "roof", "--boundary-align", "no", "-o", str(out)]) == 2
    assert "applies to the field-aligned remeshing of a mesh file" in capsys.readouterr().err
    # the diagonal quad layout the (4,8,8) samples' READMEs use
    assert (
        main(
            [
                "base",
                "torus",
                "--kind",
                "quad",
                "--faces",
                "200",
                "--align",
                "diagonal",
                "-o",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    rep = json.loads(capsys.readouterr().out)
    assert rep["singularities"]["total"] == 0 and rep.get("layout") == "diagonal"
    pytest.importorskip("gpytoolbox")
    ref = tmp_path / "ref.obj"
    assert main(["surface", "torus", "-o", str(ref), "--resolution", "48"]) == 0
    assert main(["base", str(ref), "--kind", "tri", "--faces", "200", "-o", str(out)]) == 0
    assert "singularities" in capsys.readouterr().out  # the result on stdout
    assert set(load(out).degree_histogram()) == {3}


def test_samples_write_valid_configs(tmp_path):
    from polypat.cli.sample import SAMPLES, write_sample
    from polypat.pipeline import load_config

    for name in SAMPLES:
        info = write_sample(
            name, tmp_path / name, coarse=True, meshes=(name == "fig04_bilinear_quads")
        )
        assert "README.md" in info["files"]
        for stem in SAMPLES[name].variants:
            cfg = tmp_path / name / f"{stem}.toml"
            if name == "fig04_bilinear_quads":
                load_config(cfg)  # schema + names + files: raises on any problem
            else:
                import tomllib

                data = tomllib.loads(cfg.read_text())
                assert data["input"]["base"].startswith("base_")


def test_committed_samples_match_the_catalogue():
    from pathlib import Path

    from polypat.cli.sample import SAMPLES, readme, sample_configs, to_toml

    root = Path(__file__).resolve().parents[1] / "samples"
    for name in SAMPLES:
        d = root / name
        assert (d / "README.md").read_text() == readme(name), name
        for stem, cfg in sample_configs(name).items():
            import tomllib

            assert tomllib.loads((d / f"{stem}.toml").read_text()) == tomllib.loads(to_toml(cfg)), (
                name,
                stem,
            )


@pytest.mark.slow
def test_a_coarse_sample_runs_end_to_end(tmp_path):
    from polypat.cli.sample import write_sample
    from polypat.metrics import compute
    from polypat.pipeline import run

    write_sample("fig04_bilinear_quads", tmp_path, coarse=True)
    result = run(tmp_path / "edge_midpoint.toml")
    assert result.outputs["usd"].is_file() and result.outputs["png"].is_file()
    mesh = load(result.outputs["usd"])
    ref = load(tmp_path / "reference_hp.obj", validate=False)
    m = compute(mesh, ref).summary
    assert m["planarity_max"] < 1e-2  # the paper's tolerance
    # the boundary term keeps the open pattern spanning the surface (it shrank without it)
    assert np.ptp(mesh.vertices[:, 0]) > 9.5


def test_auto_method_on_an_open_mesh_goes_field_aligned():
    pytest.importorskip("pyinstantmeshes")
    roof = surfaces.get("roof").mesh(40)
    tri = basemesh.mesh_base(roof, "tri", faces=150)
    r = tri.metadata["base"]
    # gpytoolbox keeps every boundary vertex, so 'auto' avoids it on open meshes
    assert r["method"] == "field-aligned" and not r["closed"]
    assert tri.validate().ok and r["edge_length_cv"] < 0.3


def _doublet():
    """Two quads sharing two consecutive edges around the interior vertex 0 (valence 2)."""
    V = [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]
    return PolyMesh(V, [[1, 0, 2, 3], [2, 0, 1, 4]])


def test_doublets_are_dissolved_and_refused_by_pattern_generation():
    from polypat.errors import PatternError
    from polypat.patterns import generate

    m = _doublet()
    assert m.vertex_degree[0] == 2 and not m.boundary_vertex_mask[0]
    with pytest.raises(PatternError, match="1 interior vertices with fewer than 3 faces"):
        generate(m, "4.8.8")
    out = basemesh.dissolve_doublets(m)
    assert out.n_faces == 1 and out.n_vertices == 4 and list(out.face_counts) == [4]
    assert np.allclose(
        sorted(map(tuple, out.vertices)), sorted(map(tuple, np.asarray(m.vertices)[1:]))
    )
    assert np.dot(out.face_normals[0], m.face_normals[0]) > 0  # the orientation is kept
    grid = basemesh.dissolve_doublets(lattice.planar("quad", 3, 3))  # nothing to do
    assert grid.n_faces == 9


def test_a_base_with_a_doublet_is_a_one_line_pattern_error_naming_the_file(tmp_path, capsys):
    load_path = tmp_path / "doublet.obj"
    from polypat.io import save

    save(load_path, _doublet())
    code = main(["pattern", str(load_path), "-p", "4.8.8", "-o", str(tmp_path / "out.usda")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert code == 2 and err.startswith(
        f"polypat: error: {load_path}: the base mesh has 1 interior vertices"
    )
    assert not (tmp_path / "out.usda").exists()


def test_a_field_whose_boundary_leaves_a_short_edge_loses_to_one_without():
    """The saddle-bowl of the unseen set at 120 quads: the unaligned field has 2 singularities but
    zigzags along the boundary, with an edge of 0.198 mean edges at a corner (a (4,8,8) pattern
    inherits it and ended at 0.179 optimized); the aligned one has 23 singularities and no edge
    below 0.56 (its (4,8,8) ended at 0.341). The short edge decides."""
    pytest.importorskip("pyinstantmeshes")
    from _unseen import saddle_bowl_m

    from polypat.cli.base import summary_line

    V, F = saddle_bowl_m()
    base = basemesh.mesh_base(PolyMesh(V, F), "quad", faces=120)
    rep = base.metadata["base"]
    short = rep["boundary_alignment_shortest_edge"]
    assert short["not_aligned"] < 0.25 and short["aligned"] > SHORT_EDGE
    tried = rep["boundary_alignment_singularities"]
    assert tried["not_aligned"] < tried["aligned"]  # fewer singularities did not decide
    assert rep["boundary_aligned"] is True
    L = base.edge_lengths
    assert L.min() / L.mean() > SHORT_EDGE
    assert summary_line(rep).endswith(
        f"; field aligned with the boundary (the other version: {tried['not_aligned']} "
        f"singularities, an edge of {short['not_aligned']:.2f} mean edges)"
    )


@pytest.mark.parametrize("kind", ["hex", "quad"])
def test_field_aligned_on_an_open_mesh_keeps_the_field_of_least_cost(kind):
    """A field aligned with the roof's rectangular boundary cannot keep 6-fold (or, along its curved
    sides, 4-fold) symmetry and piles singularities along it (measured at 200 faces: hex 39 aligned
    against 0, quad 11 against 0); the unaligned one ends in a ragged band of complete cells that
    leaves the surface uncovered. By default both are made and the one with fewer singularities +
    missing cells is kept: before, singularities alone kept the ragged base, 20-25 % uncovered."""
    pytest.importorskip("pyinstantmeshes")
    roof = surfaces.get("roof").mesh(60)
    made = {
        b: basemesh.mesh_base(roof, kind, faces=200, boundary_aligned=b)
        for b in (True, False, None)
    }
    rep = {b: m.metadata["base"] for b, m in made.items()}
    count = {b: r["singularities"]["total"] for b, r in rep.items()}

    def cost(r):
        u = r["uncovered_fraction"]
        return r["singularities"]["total"] + u / (1 - u) * r["faces"]

    assert rep[True]["boundary_aligned"] is True and rep[False]["boundary_aligned"] is False
    assert count[False] < count[True]  # fewer singularities unaligned ...
    assert (
        rep[False]["uncovered_fraction"] > rep[True]["uncovered_fraction"] + 0.05
    )  # ... but a band left bare
    kept = rep[None]["boundary_aligned"]
    short = rep[None]["boundary_alignment_shortest_edge"]
    sliver = {b: short["aligned" if b else "not_aligned"] < SHORT_EDGE for b in (True, False)}
    assert (sliver[kept], cost(rep[kept])) <= (sliver[not kept], cost(rep[not kept]) + 1e-9)
    assert count[None] == count[kept]
    assert all(m.validate().ok for m in made.values())
    # the report and the command's line say what the other version had
    from polypat.cli.base import summary_line

    assert rep[None]["boundary_alignment_singularities"] == {
        "aligned": count[True],
        "not_aligned": count[False],
    }
    assert "boundary_alignment_singularities" not in rep[True]
    other = count[not kept]
    edge = short["aligned" if not kept else "not_aligned"]
    also = f", an edge of {edge:.2f} mean edges" if edge < SHORT_EDGE else ""
    assert summary_line(rep[None]).endswith(
        f"; field {'' if kept else 'not '}aligned with the boundary (the other version: {other} "
        f"singularities{also})"
    )
    assert summary_line(rep[True]).endswith("; field aligned with the boundary")


def test_boundary_alignment_is_refused_where_it_means_nothing():
    roof = surfaces.get("roof").mesh(30)
    with pytest.raises(ConfigError, match="boundary_aligned must be"):
        basemesh.mesh_base(roof, "hex", boundary_aligned="yes")
    with pytest.raises(ConfigError, match="field-aligned"):
        basemesh.mesh_base(roof, "tri", method="isotropic", boundary_aligned=True)


def test_unfold_drops_a_folded_boundary_sliver_and_smooths_an_interior_fold():
    from polypat.basemesh import _flipped, unfold
    from polypat.reference import ReferenceSurface

    surface = lattice.lift(lattice.planar("tri", 12, 12), lambda x, y: 0.02 * (x * x + y * y))
    base = lattice.lift(lattice.planar("tri", 5, 5), lambda x, y: 0.02 * (x * x + y * y))
    ref = ReferenceSurface(surface)
    assert not _flipped(base, ref).any()
    # an interior vertex pushed across its neighbours: its fan folds
    inner = int(np.flatnonzero(~base.boundary_vertex_mask)[0])
    nb = base.vertex_neighbors(inner)
    V = base.vertices.copy()
    V[inner] += 1.6 * (base.vertices[nb[0]] - base.vertices[inner])
    folded = base.with_vertices(V)
    assert _flipped(folded, ref).any()
    fixed, info = unfold(folded, surface)
    assert (
        not _flipped(fixed, ref).any() and info["flipped_faces"] == 0 and info["unfolded_faces"] > 0
    )
    assert fixed.n_faces == base.n_faces and np.array_equal(fixed.face_indices, base.face_indices)
    # a boundary ear (all corners on the boundary) reversed: dropped, the rest kept as it was
    ear = next(f for f in range(base.n_faces) if base.boundary_vertex_mask[base.faces[f]].all())
    faces = [list(map(int, f)) for f in base.faces]
    faces[ear] = faces[ear][::-1]
    from polypat import PolyMesh

    reversed_ear = PolyMesh(base.vertices, faces)
    fixed, info = unfold(reversed_ear, surface)
    assert info == {"flipped_faces": 0, "unfolded_faces": 0, "dropped_faces": 1}
    assert fixed.n_faces == base.n_faces - 1 and fixed.validate().ok and not fixed.vertex_data


def _cylinder_vault(n_around=40, n_along=60, R=6.0, length=18.0):
    """A 120-degree section of a cylinder along z (developable: principal directions along the
    rulings and around), as a triangle mesh."""
    th = np.radians(np.linspace(-60, 60, n_around))
    z = np.linspace(0, length, n_along)
    T, Z = np.meshgrid(th, z, indexing="ij")
    V = np.c_[(R * np.sin(T)).ravel(), (R * np.cos(T)).ravel(), Z.ravel()]
    i, j = np.meshgrid(np.arange(n_around - 1), np.arange(n_along - 1), indexing="ij")
    a = (i * n_along + j).ravel()
    F = np.r_[np.c_[a, a + n_along, a + n_along + 1], np.c_[a, a + n_along + 1, a + 1]]
    return PolyMesh(V, F)


def test_curvature_aligned_quad_base_on_a_mesh_follows_the_rulings():
    pytest.importorskip("pyinstantmeshes")
    vault = _cylinder_vault()
    directions = basemesh.principal_directions(vault)
    plain = basemesh.mesh_base(vault, "quad", faces=200)
    aligned = basemesh.mesh_base(vault, "quad", faces=200, align="curvature")
    p = aligned.metadata["base"]["principal_alignment"]
    assert p["kept"] == pytest.approx(basemesh.principal_alignment(aligned, directions))
    assert set(p["tried"]) >= {"intrinsic, boundary free", "extrinsic, boundary free"}
    angles = [t["angle"] for t in p["tried"].values() if t["angle"] is not None]
    assert p["kept"] < 5.0 and p["kept"] <= min(angles) + basemesh.ALIGNMENT_SLACK
    assert all(isinstance(t["singularities"], int) for t in p["tried"].values())
    assert "principal_alignment" not in plain.metadata["base"]
    # the edges of the aligned base run along the rulings (z) and around: a quad pattern is planar
    e = aligned.vertices[aligned.edges[:, 1]] - aligned.vertices[aligned.edges[:, 0]]
    along = np.abs(e[:, 2]) / np.linalg.norm(e, axis=1)
    assert np.mean((along > 0.95) | (along < 0.05)) > 0.8
    res = optimize(aligned, vault, iterations=30)
    assert res.converged and res.metrics.summary["closeness_max"] < 0.05
    assert res.metrics.summary["n_stretched"] <= 0.05 * aligned.n_faces


def test_curvature_alignment_on_a_mesh_is_for_quads():
    vault = _cylinder_vault(10, 12)
    with pytest.raises(ConfigError, match="makes quad bases"):
        basemesh.mesh_base(vault, "hex", faces=50, method="field-aligned", align="curvature")
    with pytest.raises(ConfigError, match="turns a quad base by 45 degrees; got kind 'hex'"):
        basemesh.mesh_base(vault, "hex", faces=50, align="diagonal")
    for align in ("curvature", "diagonal"):
        with pytest.raises(ConfigError, match="needs method 'field-aligned'"):
            basemesh.mesh_base(vault, "quad", faces=50, method="isotropic", align=align)


def test_diagonal_mesh_base_turns_the_curvature_aligned_base_by_45_degrees():
    """(4,8,8) wants the squares' diagonals along the curvature lines; on mesh files --align diagonal
    was refused with a three-step recipe (curvature base, its ambo, then the pattern)."""
    pytest.importorskip("pyinstantmeshes")
    vault = _cylinder_vault()
    directions = basemesh.principal_directions(vault)
    turned = basemesh.mesh_base(vault, "quad", faces=200, align="diagonal")
    r = turned.metadata["base"]
    assert turned.validate().ok and r["align"] == "diagonal" and r["kind"] == "quad"
    assert r["diagonal_of"]["principal_alignment"]["kept"] < 5  # its source follows the rulings ...
    assert (
        basemesh.principal_alignment(turned, directions) > 40
    )  # ... and it is turned 45 degrees off them
    assert 0.75 * 200 < r["faces"] < 1.5 * 200
    assert (
        np.abs(basemesh._queries(vault).closest(turned.vertices, exact=True).distances).max() < 1e-9
    )
    assert not set(turned.face_data) and not set(
        turned.vertex_data
    )  # a base, no pattern bookkeeping


def test_base_summary_names_repairs_darts_and_the_alignment_trade_off():
    from polypat.cli.base import summary_line

    report = {
        "kind": "quad",
        "faces": 292,
        "vertices": 331,
        "edge_length_mean": 0.74,
        "edge_length_cv": 0.229,
        "singularities": {"total": 54, "faces": 27, "vertices": 27},
        "dropped_faces": 1,
        "unfolded_faces": 0,
        "not_star_shaped_faces": 2,
        "principal_alignment": {
            "kept": 2.93,
            "field": "intrinsic",
            "tried": {
                "intrinsic, boundary aligned": {"angle": 2.93, "singularities": 54},
                "intrinsic, boundary free": {"angle": 20.18, "singularities": 0},
            },
        },
    }
    line = summary_line(report)
    assert (
        "; 1 folded boundary face dropped, 2 faces not star-shaped about their barycenter (non-convex)"
        in line
    )
    assert line.endswith(
        "edges 2.9 degrees (median) off the principal directions (intrinsic field) -- the "
        "trade-off: the version with fewest singularities had 0, 20.2 degrees off"
    )
    report.update(dropped_faces=0, not_star_shaped_faces=0, principal_alignment={"kept": None})
    assert summary_line(report).endswith(
        "no distinct principal directions to follow (umbilic or flat surface)"
    )


def test_uncovered_fraction_of_a_square_on_a_larger_square():
    # the unit square meshed with edge 0.25 on [0, 2]^2: covered are the points within 0.125 of it,
    # 1 + 4 * 0.125 / 2 * 2 + pi 0.125^2 / 4 = 1.2623 of the 4 square units
    base = lattice.planar("quad", 4, 4)
    base = base.with_vertices(
        (base.vertices - base.vertices.min(axis=0)) / np.ptp(base.vertices, axis=0).max()
    )
    assert base.mean_edge_length == pytest.approx(0.25)
    x, y = np.meshgrid(np.linspace(0, 2, 161), np.linspace(0, 2, 161))
    i = (np.arange(160)[:, None] * 161 + np.arange(160)[None, :]).ravel()
    surface = PolyMesh(
        np.c_[x.ravel(), y.ravel(), np.zeros(x.size)],
        np.r_[np.c_[i, i + 1, i + 162], np.c_[i, i + 162, i + 161]],
    )
    expected = 1 - (1 + 0.25 + np.pi * 0.125**2 / 4) / 4
    assert coverage.uncovered_fraction(base, surface) == pytest.approx(expected, abs=0.01)
    assert coverage.uncovered_fraction(surface, surface) == 0.0


def test_a_mesh_base_that_leaves_the_surface_uncovered_says_so():
    """Measured on open roofs and canopies: hex bases of 100 faces left 20-33 % of the surface uncovered,
    reported only as 'field not aligned with the boundary'."""
    pytest.importorskip("pyinstantmeshes")
    hp = surfaces.get("hyperbolic-paraboloid").mesh(40)
    base = basemesh.mesh_base(
        hp, "hex", faces=100, boundary_aligned=False
    )  # (by default nearly a tie)
    r = base.metadata["base"]
    assert r["uncovered_fraction"] == pytest.approx(coverage.uncovered_fraction(base, hp))
    assert r["requested_faces"] == 100
    assert (
        r["uncovered_fraction"] > coverage.UNCOVERED_WARN
    )  # measured 0.25 (the aligned field: 0.07)
    (w,) = [w for w in r["warnings"] if "uncovered" in w]
    assert f"leaves {100 * r['uncovered_fraction']:.0f} % of the surface's area uncovered" in w
    assert (
        "method='isotropic' follows the boundary itself" in w
    )  # the API's spelling (the CLI: --method)
    assert w.cli.endswith("--method isotropic follows the boundary itself")
    closed = basemesh.mesh_base(surfaces.get("torus").mesh(40), "hex", faces=100).metadata["base"]
    assert closed["uncovered_fraction"] == 0.0

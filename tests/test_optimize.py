"""Guided-projection optimizer: known answers, quality on curved surfaces, degeneration without Eqs. 9-11."""

import contextlib
import json

import numpy as np
import pytest

from _surfaces import expand, height_grid, lifted
from polypat import OptimizationError, PluginError, PolyMesh, lattice
from polypat.optimization import DEFAULT_TERMS, optimize

# The paper's default weights (the solver's continuation raises them where planarity stalls).
W: dict = {}


def _pattern(name):
    if name == "hex":
        return lattice.planar("hex", 5, 5)
    if name == "quad":
        m = lattice.planar("quad", 8, 8)
        c, s = (
            np.cos(0.5),
            np.sin(0.5),
        )  # rotated: axis-aligned quads on z = f(x) + g(y) are planar already
        return m.with_vertices(m.vertices @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]]))
    return expand(lattice.planar("hex", 4, 4))  # (3, 4, 6, 4)


def test_planar_pattern_on_its_plane_stays_put():
    m = lattice.planar("hex", 4, 4)
    ref = lattice.planar("tri", 12, 12, edge_length=1.5)
    res = optimize(m, ref, iterations=20)
    assert res.converged
    assert np.abs(res.mesh.vertices - m.vertices).max() < 1e-9
    assert not res.warnings
    s = res.metrics.summary
    assert (
        s["area_change_p10"] == pytest.approx(1.0) == s["area_change_p90"]
        and s["area_change_cv"] < 1e-9
    )


def test_lifted_onto_rotational_paraboloid_stays_planar():
    for kind in ("hex", "quad"):
        m, ref = lifted(lattice.planar(kind, 5, 5), "rotational", grid=120)
        assert optimize(m, ref, iterations=0).metrics.summary["planarity_max"] < 1e-12  # exact lift
        res = optimize(m, ref, iterations=30)
        s = res.metrics.summary
        assert res.converged and s["planarity_max"] < 1e-3
        assert np.abs(res.mesh.vertices - m.vertices).max() < 0.05 * m.mean_edge_length


@pytest.mark.parametrize("surface", ["positive", "negative", "mixed"])
@pytest.mark.parametrize("pattern", ["hex", "quad", "3.4.6.4"])
def test_quality_on_curved_surfaces(pattern, surface):
    m, ref = lifted(_pattern(pattern), surface)
    res = optimize(m, ref, iterations=100, weights=W)
    s = res.metrics.summary
    assert res.initial_metrics.summary["planarity_max"] > 4e-3  # a real problem to solve
    assert s["planarity_max"] < 1e-3
    assert s["min_edge_ratio"] >= 0.3
    assert s["n_flipped"] == 0 and s["n_flipped_vs_input"] == 0
    assert s["n_self_intersecting"] == 0
    assert s["closeness_max"] <= 0.05
    assert not [
        w for w in res.warnings if "flipped" in w or "collapsed" in w or "self-intersecting" in w
    ]


@pytest.mark.parametrize(
    "pattern,surface", [("quad", "negative"), ("hex", "mixed"), ("3.4.6.4", "mixed")]
)
def test_without_degeneracy_terms_the_run_degenerates(pattern, surface):
    m, ref = lifted(_pattern(pattern), surface)
    # run to a settled state (the default; stopped at the first planar iterate, the 3.4.6.4 run's
    # shortest edge is still 0.18 mean edges on its way down)
    bare = optimize(
        m, ref, iterations=100, weights=W, terms=["planarity", "closeness"], max_deviation=None
    )
    # planar and on the surface -- by collapsing edges and folding faces (the paper's Fig. 4, middle): the
    # iterates show it ...
    collapsed = [
        h
        for h in bare.history
        if h["planarity_max"] < 1e-3 and "min-edge" in h.get("unhealthy", [])
    ]
    assert collapsed
    # ... and none of them is returned: a collapsed edge is never the price of a planarity figure
    s = bare.metrics.summary
    assert not bare.converged and s["min_edge_ratio"] >= bare.health["bounds"]["min_edge"]["limit"]
    assert s["planarity_max"] > 1e-3 and "planarity" in bare.health["failed"]
    assert (
        "returning iteration" in bare.message
        and bare.health["returned_iteration"] < collapsed[0]["iteration"]
    )
    full = optimize(m, ref, iterations=100, weights=W)
    assert (
        full.metrics.summary["min_edge_ratio"] >= 0.3
        and full.metrics.summary["n_self_intersecting"] == 0
    )


def test_scale_and_translation_invariance():
    m, (V, F) = lifted(lattice.planar("hex", 4, 4), "negative", grid=60)
    a = optimize(m, (V, F), iterations=15)
    k, t = 1000.0, np.array([5.0, -3.0, 2.0])
    big = m.with_vertices(m.vertices * k + t)
    b = optimize(big, (V * k + t, F), iterations=15)
    assert a.iterations == b.iterations
    assert np.allclose((b.mesh.vertices - t) / k, a.mesh.vertices, atol=1e-7)
    assert b.metrics.summary["planarity_max"] == pytest.approx(
        a.metrics.summary["planarity_max"], rel=1e-4, abs=1e-9
    )


def test_result_report_history_and_json():
    m, ref = lifted(lattice.planar("quad", 4, 4), "mixed", grid=40)
    seen = []
    res = optimize(
        m, ref, iterations=5, tolerance=1e-12, callback=lambda e: seen.append(e["iteration"])
    )
    assert seen == list(range(1, res.iterations + 1)) and res.iterations == 5
    assert not res.converged and any("not converged" in w for w in res.warnings)
    d = json.loads(json.dumps(res.to_dict()))
    # the pattern's boundary runs along the reference's edge: the default 'edge' mode holds it there
    assert set(d["history"][0]["energies"]) == {
        "planarity",
        "closeness",
        "self-intersection",
        "edge-ratio",
        "min-edge",
        "edge-proportion",
        "boundary",
        "deviation-band",
    }
    assert d["history"][0]["timing"]["factorization"] >= 0
    assert d["weights"]["closeness"] == 0.1 and d["weights"]["planarity"] == 1.0
    assert d["problem"]["blocks"]["normals"]["eliminate"] is True
    assert d["problem"]["n_slacks"] > 0
    assert res.mesh.face_data["polypat:planarity"].shape == (m.n_faces,)
    energies = [h["energy"] for h in res.history]
    assert energies[-1] < energies[0]


def test_continuation_is_what_reaches_the_tolerance_with_paper_weights():
    m, ref = lifted(_pattern("3.4.6.4"), "mixed")
    # the paper's weights alone reach 3e-4 here (variable Eq. 9 centers), so ask for 1e-4: without
    # continuation the run stalls at 1.9e-4 (measured), with it it gets there (4.6e-5)
    off = optimize(m, ref, iterations=40, tolerance=1e-4, solver_options={"continuation": False})
    on = optimize(m, ref, iterations=40, tolerance=1e-4)
    assert off.metrics.summary["planarity_max"] > 1e-4 and not off.converged
    # the solver converges; the pattern slid off into the flat middle (free boundary), and a shrunk
    # result is never reported converged
    assert on.metrics.summary["planarity_max"] < 1e-4 and "(the solver: converged" in on.message
    assert not on.converged and "shrank" in on.message
    w = on.solver["final_weights"]
    boost = w["planarity"]
    assert boost > 1.0 and w["closeness"] == 0.1  # closeness is relaxed relative to the rest
    assert (
        w["edge-ratio"] == pytest.approx(0.01 * boost)
        and w["self-intersection"] == pytest.approx(boost)
        and any("planarity_weight" in h for h in on.history)
    )


def test_callback_can_stop():
    m, ref = lifted(lattice.planar("quad", 4, 4), "mixed", grid=40)
    res = optimize(m, ref, iterations=50, callback=lambda e: e["iteration"] >= 2)
    assert res.iterations == 2 and "callback" in res.message


def test_fixed_and_guided_boundary():
    m, ref = lifted(lattice.planar("quad", 5, 5), "negative", grid=40)
    rng = np.random.default_rng(0)
    V = m.vertices + rng.normal(0, 0.05, m.vertices.shape)
    m = m.with_vertices(V)
    fixed = optimize(m, ref, iterations=10, boundary="fixed")
    b = m.boundary_vertex_mask
    assert np.array_equal(fixed.mesh.vertices[b], m.vertices[b])
    assert np.abs(fixed.mesh.vertices[~b] - m.vertices[~b]).max() > 1e-4
    # guided: boundary vertices of a pattern covering the reference slide along its boundary curve
    m2 = lattice.planar("quad", 6, 6)
    f = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    m2 = lattice.lift(m2, f)
    ref2 = height_grid(f, 3.0, 61)
    g = optimize(
        m2.with_vertices(m2.vertices + rng.normal(0, 0.05, m2.vertices.shape)),
        ref2,
        iterations=30,
        boundary="guided",
    )
    Vb = g.mesh.vertices[m2.boundary_vertex_mask]
    assert np.abs(np.abs(Vb[:, :2]).max(axis=1) - 3.0).max() < 0.02
    # the default ('edge') holds them on the curve too; 'free' lets them go
    m3 = m2.with_vertices(m2.vertices + rng.normal(0, 0.05, m2.vertices.shape))
    e = optimize(m3, ref2, iterations=30)
    assert [t["inner"] for t in e.problem["terms"] if t["name"] == "boundary"] == ["free"]
    Vb = e.mesh.vertices[m2.boundary_vertex_mask]
    assert np.abs(np.abs(Vb[:, :2]).max(axis=1) - 3.0).max() < 0.02
    Vf = optimize(m3, ref2, iterations=30, boundary="free").mesh.vertices[m2.boundary_vertex_mask]
    assert np.abs(np.abs(Vf[:, :2]).max(axis=1) - 3.0).max() > 0.05


def test_solver_backends_agree():
    import importlib.util

    names = ["cholmod", "qdldl", "superlu"]
    if importlib.util.find_spec("cholespy") is not None:  # optional backend, not a dependency
        names.append("cholespy")
    m, ref = lifted(lattice.planar("hex", 3, 3), "mixed", grid=40)
    runs = [optimize(m, ref, iterations=5, solver_options={"backend": b}) for b in names]
    assert [r.solver["backend"] for r in runs] == names
    for r in runs[1:]:
        assert np.allclose(runs[0].mesh.vertices, r.mesh.vertices, atol=1e-8)
    auto = optimize(m, ref, iterations=5)
    assert auto.solver["backend"] == "cholmod"  # cvxopt is a dependency
    assert np.allclose(auto.mesh.vertices, runs[0].mesh.vertices, atol=1e-12)


def test_cholmod_backend_reuses_symbolic_and_rejects_indefinite():
    import scipy.sparse as sp

    from polypat_plugins.solvers.backends import make_backend

    rng = np.random.default_rng(3)
    B = sp.random(60, 60, density=0.05, random_state=4) + sp.identity(60)
    S = (B @ B.T).tocsc()
    be = make_backend("cholmod")
    for k in range(3):
        Sk = (S + k * sp.identity(60)).tocsc()
        b = rng.normal(size=60)
        x = be.solve(Sk, b, pattern="p")
        assert np.allclose(Sk @ x, b, atol=1e-10)
    assert (be.factorizations, be.refactorizations) == (1, 2)
    with pytest.raises(np.linalg.LinAlgError):
        be.solve((S - 1e3 * sp.identity(60)).tocsc(), np.ones(60), pattern="p")
    x = be.solve(S, np.ones(60), pattern="p")  # usable again after the failure
    assert np.allclose(S @ x, 1.0, atol=1e-10)


def test_user_errors():
    m, ref = lifted(lattice.planar("quad", 3, 3), "mixed", grid=20)
    with pytest.raises(PluginError):
        optimize(m, ref, terms=["planarity", "no-such-term"])
    with pytest.raises(PluginError):
        optimize(m, ref, weights={"no-such-term": 1.0})
    with pytest.raises(OptimizationError):
        optimize(m, None)  # closeness needs a reference
    with pytest.raises(OptimizationError):
        optimize(m, ref, boundary="sticky")
    V = m.vertices.copy()
    V[0, 0] = np.nan
    with pytest.raises(OptimizationError):
        optimize(m.with_vertices(V), ref)


def test_polypat_optimize_is_callable_after_subpackage_import():
    import polypat
    import polypat.optimization  # noqa: F401  (the package does not shadow the function)

    m, ref = lifted(lattice.planar("quad", 3, 3), "positive", grid=20)
    assert polypat.optimize(m, ref, iterations=2).iterations <= 2


def test_optimize_cli_usd_report_and_errors(tmp_path, capsys):
    from polypat import PolyMesh, load, save
    from polypat.cli import main

    m, (V, F) = lifted(lattice.planar("hex", 3, 3), "negative", grid=40)
    pat, ref, out, rep = (
        tmp_path / "p.usda",
        tmp_path / "ref.obj",
        tmp_path / "out.usda",
        tmp_path / "r.json",
    )
    save(pat, m)
    save(ref, PolyMesh(V, F))
    rc = main(
        [
            "optimize",
            str(pat),
            "--reference",
            str(ref),
            "-o",
            str(out),
            "--report",
            str(rep),
            "--iterations",
            "30",
            "--weight",
            "planarity=10",
            "--symmetry",
            "none",
        ]
    )
    assert rc == 0
    err = capsys.readouterr().err
    assert "iteration    1" in err and "max planarity" in err
    got = load(out)
    d = json.loads(rep.read_text())
    assert d["weights"]["planarity"] == 10.0 and len(d["history"]) == d["iterations"]
    assert got.face_data["polypat:planarity"].max() == pytest.approx(
        d["metrics"]["planarity_max"], rel=1e-6
    )
    assert got.face_data["displayColor"].shape == (m.n_faces, 3)
    assert (
        main(["optimize", str(pat), "--reference", str(ref), "-o", str(out), "--weight", "nope=1"])
        == 2
    )
    assert "unknown energy term" in capsys.readouterr().err
    assert (
        main(["optimize", str(tmp_path / "missing.obj"), "--reference", str(ref), "-o", str(out)])
        == 2
    )
    # --anchor: the open-pattern anchor joins the symmetry terms; without a symmetry it is a user error
    capsys.readouterr()
    assert (
        main(
            [
                "optimize",
                str(pat),
                "--reference",
                str(ref),
                "-o",
                str(out),
                "--report",
                str(rep),
                "-q",
                "--iterations",
                "3",
                "--symmetry",
                "face",
                "--anchor",
            ]
        )
        == 0
    )
    terms = {t["name"]: t for t in json.loads(rep.read_text())["problem"]["terms"]}
    assert "symmetry-axial" in terms and terms["tangential-anchor"]["rest"] == "faces"
    assert main(["optimize", str(pat), "--reference", str(ref), "-o", str(out), "--anchor"]) == 2
    assert "give --symmetry" in capsys.readouterr().err


def test_fast_assembly_matches_sparse_products():
    from _surfaces import expand

    m, ref = lifted(expand(lattice.planar("hex", 3, 3)), "mixed", grid=40)
    V = m.vertices + np.random.default_rng(2).normal(0, 0.03, m.vertices.shape)
    m = m.with_vertices(V)
    fixed = [0, 5]
    a = optimize(m, ref, iterations=6, fixed_vertices=fixed, solver_options={"fast_assembly": True})
    b = optimize(
        m, ref, iterations=6, fixed_vertices=fixed, solver_options={"fast_assembly": False}
    )
    assert a.solver["assembly"] == "fixed-pattern" and b.solver["assembly"] == "sparse-products"
    assert a.iterations == b.iterations
    assert np.allclose(a.mesh.vertices, b.mesh.vertices, atol=1e-8)


def test_sparse_products_without_eliminated_blocks_match_the_fixed_pattern():
    """No term with eliminated variables (no planarity normals): the sparse-products step solves
    the normal equations without a Schur complement; both paths give the same iterates."""
    from _surfaces import expand

    m, ref = lifted(expand(lattice.planar("hex", 3, 3)), "mixed", grid=40)
    m = m.with_vertices(m.vertices + np.random.default_rng(2).normal(0, 0.03, m.vertices.shape))
    terms = ["closeness", "fairness"]
    a = optimize(m, ref, iterations=4, terms=terms, solver_options={"fast_assembly": False})
    b = optimize(m, ref, iterations=4, terms=terms, solver_options={"fast_assembly": True})
    assert a.problem["n_kept"] == a.problem["n_variables"] == 3 * m.n_vertices
    assert a.solver["assembly"] == "sparse-products" and b.solver["assembly"] == "fixed-pattern"
    assert a.iterations == b.iterations == 4
    assert np.abs(a.mesh.vertices - m.vertices).max() > 1e-3  # the steps did move the vertices
    assert np.allclose(a.mesh.vertices, b.mesh.vertices, atol=1e-10)


def test_fast_assembly_with_eliminated_blocks_of_two_sizes():
    """A plugin term with its own eliminated 1-vector block (like the symmetry scales lambda)."""
    from polypat import EnergyTermDescriptor, get_registry
    from polypat.optimization import EnergyTerm, ResidualGroup

    class Scaled(EnergyTerm):
        # residual: v_j - v_i - s_e * (initial edge vector), one scale s_e per edge (eliminated)
        name = "test-scaled-edges"

        def __init__(self, problem):
            self.p = problem
            self.e = problem.mesh.edges
            V = problem.mesh.vertices
            self.d0 = V[self.e[:, 1]] - V[self.e[:, 0]]
            problem.add_variables("test:scale", np.ones(len(self.e)), block_size=1, eliminate=True)

        def groups(self, problem):
            vc, sc = problem.vertex_cols, problem.cols("test:scale")
            return [
                ResidualGroup(
                    np.concatenate([vc(self.e[:, 0])[:, [k]], vc(self.e[:, 1])[:, [k]], sc], axis=1)
                )
                for k in range(3)
            ]

        def residuals(self, x):
            V = self.p.vertices_of(x)
            s = self.p.block_of(x, "test:scale")[:, 0]
            out = []
            for k in range(3):
                r = V[self.e[:, 1], k] - V[self.e[:, 0], k] - s * self.d0[:, k]
                J = np.stack([-np.ones(len(s)), np.ones(len(s)), -self.d0[:, k]], axis=1)
                out.append((r, J))
            return out

    import types

    from polypat import hookimpl
    from polypat.registry import Registry, reset_registry

    @hookimpl
    def polypat_register_energy_terms():
        return [
            EnergyTermDescriptor(
                name=Scaled.name, description="test", factory=Scaled, default_weight=0.01
            )
        ]

    old = get_registry()
    reg = Registry(autoload=False)  # a private registry: nothing leaks into other tests
    reg.register(
        types.SimpleNamespace(polypat_register_energy_terms=polypat_register_energy_terms),
        "test-scaled",
    )
    reset_registry(reg)
    try:
        _compare_assembly_paths(Scaled.name)
    finally:
        reset_registry(old)


def _compare_assembly_paths(extra_term):
    m, ref = lifted(lattice.planar("hex", 3, 3), "mixed", grid=40)
    terms = list(DEFAULT_TERMS) + [extra_term]
    a = optimize(m, ref, iterations=5, terms=terms, solver_options={"fast_assembly": True})
    b = optimize(m, ref, iterations=5, terms=terms, solver_options={"fast_assembly": False})
    assert a.solver["assembly"] == "fixed-pattern"
    assert a.problem["blocks"]["test:scale"]["eliminate"] is True
    assert np.allclose(a.mesh.vertices, b.mesh.vertices, atol=1e-8)


def test_triple_level_pattern_keys_give_the_column_level_slots():
    """The fast assembly makes its pattern keys per vertex pair when rows are whole coordinate
    triples; the slots must be those of the plain column-level keys, including rows that repeat
    a vertex (consecutive edges) and rows padded with -1 (faces of a lower degree)."""
    from polypat_plugins.solvers.assembly import _ProductKeys, _triple_ids

    rng = np.random.default_rng(7)
    nv = 9
    verts = rng.integers(0, nv, size=(40, 4))
    verts[:5, 3] = verts[:5, 0]  # a vertex twice in a row
    C = (3 * verts[:, :, None] + np.arange(3)).reshape(40, 12)
    C[5:9, 9:] = -1  # a vertex fewer
    nk = 3 * nv + 2  # two kept columns that belong to no vertex
    P, Q = np.triu_indices(12)
    fast = _ProductKeys(C, P, Q, nk)
    plain = _ProductKeys(np.c_[C, np.full((40, 1), -1)], P, Q, nk)  # 13 columns: not triples
    assert fast.triples and not plain.triples and _triple_ids(C[:, 1:]) is None
    a, b = C.T[P], C.T[Q]  # (products, rows)
    for pk in (fast, plain):
        uniq, inv = np.unique(pk.keys, return_inverse=True)
        pk.result = np.where(
            pk.slots(inv.ravel()) >= 0, uniq[np.maximum(pk.slots(inv.ravel()), 0)], -1
        )
    assert len(fast.keys) < len(plain.keys) / 4
    # the same key (col * nk + row) behind every product, and -1 exactly where a column is absent
    assert np.array_equal(fast.result, plain.result)
    assert np.array_equal(fast.result < 0, (a < 0) | (b < 0))


def test_guided_boundary_keeps_an_inner_pattern_from_shrinking_without_stretching():
    # complete tiles well inside a larger reference: no vertex starts on the reference boundary,
    # so 'guided' holds each boundary vertex on its own boundary line instead of dragging it outward
    f = lambda x, y: 0.08 * (x * x - y * y)  # noqa: E731
    m = lattice.lift(lattice.planar("hex", 7, 7), f)
    R = np.abs(m.vertices[:, :2]).max()
    ref = height_grid(f, 1.6 * R, 81)
    ext0 = np.ptp(m.vertices[:, :2], axis=0)
    free = optimize(m, ref, iterations=60)
    guided = optimize(m, ref, iterations=60, boundary="guided")
    shrink_free = (np.ptp(free.mesh.vertices[:, :2], axis=0) / ext0).min()
    shrink_guided = (np.ptp(guided.mesh.vertices[:, :2], axis=0) / ext0).min()
    assert shrink_free < 0.96 and shrink_guided > 0.975  # measured 0.946 and 0.982
    s = guided.metrics.summary
    assert (
        s["planarity_max"] < 1e-3 and s["min_edge_ratio"] >= 0.3 and s["n_self_intersecting"] == 0
    )
    b = [t for t in guided.problem["terms"] if t["name"] == "boundary"][0]
    assert b["on_reference_boundary"] == 0 and b["on_own_boundary"] == int(
        m.boundary_vertex_mask.sum()
    )


def test_convergence_needs_simple_faces_not_star_shaped_ones():
    # hex on the mixed patch with the paper's Eq. 9 (margin 0, frozen barycenters): planar hexagons
    # on negative curvature go non-convex, some not star-shaped about their barycenter (measured: 7).
    # Eq. 9's corners stay folded there, but the panels are simple, so the run converges (30 iterations
    # after the first such planar iterate); a face whose edges cross would keep it from converging
    # (the pentagram below).
    m, ref = lifted(_pattern("hex"), "mixed")
    paper = {"margin": 0.0, "center": "barycenter"}
    terms = [(t, paper if t == "self-intersection" else {}) for t in DEFAULT_TERMS]
    res = optimize(m, ref, iterations=100, terms=terms)
    s = res.metrics.summary
    assert s["n_not_star_shaped"] > 0 and s["n_self_intersecting"] == 0
    assert s["planarity_max"] < 1e-3 and "(the solver: converged" in res.message
    assert (
        not res.converged and "shrank" in res.message
    )  # it slid into the flat middle (free boundary)
    assert "every face simple" in res.message  # never fold-free: the simple-face fallback
    assert any(h.get("defects") for h in res.history)


def test_pipeline_run_reports_each_optimizer_iteration(tmp_path):
    from polypat import PolyMesh
    from polypat.io import save
    from polypat.pipeline import load_config, run

    m, (V, F) = lifted(lattice.planar("hex", 3, 3), "mixed", grid=30)
    save(tmp_path / "pattern.usda", m)
    save(tmp_path / "reference.obj", PolyMesh(V, F))
    cfg = {
        "input": {"pattern": "pattern.usda", "reference": "reference.obj"},
        "optimize": {"iterations": 4, "options": {"tolerance": 1e-12}},
        "output": {"usd": False, "png": False, "report": False},
    }
    said = []
    res = run(load_config(cfg, base_dir=tmp_path), tmp_path / "out", progress=said.append)
    lines = [s for s in said if s.startswith("optimize iteration")]
    assert len(lines) == res.optimization.iterations == 4
    assert "max planarity" in lines[0] and "step" in lines[0]
    run(
        load_config(cfg, base_dir=tmp_path), tmp_path / "out2"
    )  # no progress callable: quiet, no error


class _NanTerm:
    """A (third-party style) energy term that goes non-finite: its residuals from the start, its
    Jacobian, or its residuals once the vertices moved."""

    name = "test-nan"
    mode = "residuals"

    def __init__(self, problem):
        self.p = problem
        self.V0 = problem.mesh.vertices.copy()

    def info(self):
        return {"name": self.name}

    def update(self, problem, x):
        pass

    def defects(self, x):
        return 0

    def groups(self, problem):
        from polypat.optimization import ResidualGroup

        return [ResidualGroup(problem.vertex_cols(np.arange(problem.mesh.n_vertices)))]

    def residuals(self, x):
        d = self.p.vertices_of(x) - self.V0
        r, J = d.sum(axis=1), np.ones(d.shape)
        if self.mode == "residuals" or (self.mode == "moved" and np.abs(d).max() > 1e-9):
            r = r + np.nan
        if self.mode == "jacobian":
            J[0, 0] = np.inf
        return [(r, J)]


@contextlib.contextmanager
def _with_term(cls, plugin: str):
    """A registry that also holds the energy term ``cls`` (under ``cls.name``, from ``plugin``)."""
    import types

    from polypat import EnergyTermDescriptor, get_registry, hookimpl
    from polypat.registry import Registry, reset_registry

    @hookimpl
    def polypat_register_energy_terms():
        return [
            EnergyTermDescriptor(
                name=cls.name, description="test", factory=cls, default_weight=0.01
            )
        ]

    old = get_registry()
    reg = Registry(autoload=False)
    reg.register(
        types.SimpleNamespace(polypat_register_energy_terms=polypat_register_energy_terms), plugin
    )
    reset_registry(reg)
    try:
        yield reg
    finally:
        reset_registry(old)


@pytest.mark.parametrize(
    "mode, stop",
    [
        ("residuals", "non-finite energy at the current iterate"),
        ("jacobian", "non-finite step"),
        ("moved", "the last full step gave a non-finite energy"),
    ],
)
@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.filterwarnings(
    "ignore:invalid value encountered:RuntimeWarning"
)  # inf * 0 in the assembly
def test_non_finite_term_is_named_in_the_message(mode, stop, fast, monkeypatch):
    # before: "non-finite energy at the current iterate; returning the last good iterate", no term named
    monkeypatch.setattr(_NanTerm, "mode", mode)
    with _with_term(_NanTerm, "test-nan"):
        m, ref = lifted(lattice.planar("hex", 4, 4), "mixed", grid=40)
        res = optimize(
            m,
            ref,
            iterations=5,
            terms=[*DEFAULT_TERMS, _NanTerm.name],
            solver_options={"fast_assembly": fast},
        )
    what = {"jacobian": "(Jacobian)"}.get(mode, "(residuals)")
    assert stop in res.message and not res.converged, res.message
    assert f"from energy term 'test-nan' {what}; returning the last good iterate" in res.message
    assert np.allclose(res.mesh.vertices, m.vertices)  # the last good iterate: the input


@pytest.mark.parametrize("boundary", ["edge", "guided"])
def test_a_pattern_past_the_reference_edge_comes_back_onto_it(boundary):
    """A Cairo pattern whose jagged boundary reaches up to 0.33 mean edges past the edge of a wavy
    reference: its boundary vertices end on the surface (measured before the closeness and boundary
    terms knew about the reference's edge: closeness max 0.70 (edge) and 0.59 (guided) mean edges)."""
    from polypat.patterns import generate

    h = lambda x, y: 0.6 * np.sin(0.35 * x) * np.cos(0.3 * y)  # noqa: E731
    m = generate(lattice.planar("quad", 10, 10), "3.3.4.3.4*")
    m = m.with_vertices(np.c_[m.vertices[:, :2], h(m.vertices[:, 0], m.vertices[:, 1])])
    ref = lattice.lift(lattice.planar("tri", 60, 69, edge_length=10 / 60), h)  # about 10 x 10
    res = optimize(m, ref, iterations=100, boundary=boundary)
    s0, s = res.initial_metrics.summary, res.metrics.summary
    assert s0["closeness_max"] > 0.3
    assert s["closeness_max"] < 0.1, s["closeness_max"]
    assert s["planarity_max"] < 1e-3 and s["n_flipped"] == 0 and s["min_edge_ratio"] >= 0.3


def test_the_proportion_warning_names_a_remedy_that_applies():
    """Squares of a (4,8,8) shrunk about their centres: the warning fires, and does not suggest the
    edge-proportion term, which has no rows without triangles; a (3,4,6,4) with grown triangles
    gets that suggestion."""
    from polypat.optimization.api import _proportion_warning
    from polypat.patterns import generate

    def shrink(mesh, degree, factor):
        V = mesh.vertices.copy()
        for f in np.flatnonzero(mesh.face_counts == degree):
            idx = mesh.face(f)
            c = V[idx].mean(axis=0)
            V[idx] = c + factor * (V[idx] - c)
        return mesh.with_vertices(V)

    m488 = generate(lattice.planar("quad", 6, 6), "4.8.8")
    w = _proportion_warning(m488, shrink(m488, 4, 0.5))
    assert w.startswith("the tiles' proportions changed: quads to ") and "edge-proportion" not in w
    assert (
        "align='curvature'" in w and "--align curvature" in w.cli
    )  # the API's words, and the CLI's
    assert _proportion_warning(m488, m488) is None
    m3464 = generate(lattice.planar("hex", 4, 4), "3.4.6.4")
    w = _proportion_warning(
        m3464, shrink(m3464, 3, 1.6)
    )  # every vertex is in one triangle: grow them
    assert "weights={'edge-proportion': 0.1}" in w and "--weight edge-proportion=0.1" in w.cli
    # a run already at 0.1 is told a higher one (it was told 0.1 again)
    w = _proportion_warning(m3464, shrink(m3464, 3, 1.6), 0.1)
    assert "it was 0.1; --weight edge-proportion=1)" in w.cli


def test_a_shrunk_or_irregular_result_is_warned_about():
    """Planarity and closeness do not show it: an open pattern on a reference that extends beyond
    it slides into the flattest region and squashes (Fig. 4's quads: 37 % of their area, mean
    central-symmetry defect 0.04 -> 0.19 mean edges, measured)."""
    f = lambda x, y: 0.08 * x * y  # noqa: E731
    m = lattice.lift(lattice.planar("quad", 10, 10), f)
    ref = lattice.lift(lattice.planar("quad", 70, 70, edge_length=0.2), f)
    free = optimize(m, ref, iterations=100)
    # planar, and a shrunk result is never reported converged
    assert free.metrics.summary["planarity_max"] < 1e-3 and not free.converged
    assert free.message.startswith("not converged: the pattern shrank to")
    assert any(
        w.startswith("the pattern shrank to")
        and "boundary='guided'" in w
        and "--boundary guided" in w.cli
        for w in free.warnings
    )  # the API's words, and the CLI's
    assert any(w.startswith("the tiles lost their regularity") for w in free.warnings)
    guided = optimize(m, ref, iterations=100, boundary="guided")
    assert guided.mesh.face_areas.sum() > 0.9 * m.face_areas.sum()
    assert not any("shrank" in w for w in guided.warnings)


def test_a_face_that_winds_twice_is_self_intersecting_and_not_converged():
    """A pentagram's corner triangles about its center are all positive (it goes round twice), so
    the star-shaped certificate alone would call it simple; the run is not reported converged."""
    t = 2 * np.pi * np.arange(5) / 5
    star = PolyMesh(np.c_[np.cos(t), np.sin(t), np.zeros(5)] * 2, [[0, 2, 4, 1, 3]])
    ref = lattice.planar("tri", 12, 14, edge_length=0.5)
    from polypat.metrics import compute

    assert compute(star).summary["n_self_intersecting"] == 1
    res = optimize(star, ref, iterations=20)
    assert res.metrics.summary["planarity_max"] < 1e-9
    assert not res.converged and "1 faces self-intersect" in res.message


def test_a_symmetry_without_pairs_is_warned_about():
    from polypat import symmetry

    h = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    m = lattice.lift(lattice.planar("hex", 4, 4), h)
    ref = lattice.lift(lattice.planar("tri", 40, 46, edge_length=0.5), h)
    cfg = symmetry.configure(m, "vertex")  # hexagons have no symmetric vertex neighbourhoods here
    res = optimize(m, ref, iterations=5, terms=list(DEFAULT_TERMS) + cfg.energy_terms())
    assert any(w.startswith("the symmetry-axial term has nothing to act on") for w in res.warnings)


def test_regularizers_that_hold_the_faces_from_planarity_are_weakened(caplog):
    """Polyline fairness at weight 1 keeps a quad grid along the rulings of z = 0.08 xy from planarity
    (planar quads need bent polylines, Fig. 4): with the core weights at their limit the solver weakens
    the regularizer until the faces are planar, and says so. Not when the regularizer is not what holds
    them: with the boundary fixed the grid cannot get planar anyway (fairness holds little energy)."""
    h = lambda x, y: 0.08 * x * y  # noqa: E731
    mesh = lattice.lift(lattice.planar("quad", 8, 8), h)
    ref = lattice.lift(lattice.planar("quad", 50, 50, edge_length=0.2), h)
    terms = ["planarity", "closeness", "self-intersection", "edge-ratio", "min-edge", "fairness"]

    def run(boundary, fade, band=None):
        # planar quads with bent polylines lie 0.65 mean edges off this surface: no band (below)
        return optimize(
            mesh,
            ref,
            terms=terms,
            weights={"fairness": 1.0},
            boundary=boundary,
            iterations=60,
            solver_options={"fade_regularizers": fade},
            max_deviation=band,
        )

    kept = run("edge", False)
    assert kept.metrics.summary["planarity_max"] > 1e-3 and kept.solver["regularizer_fade"] == 1.0
    with caplog.at_level("INFO", logger="polypat.optimize"):
        faded = run("edge", True)
    fades = [e for e in faded.history if "regularizer_fade" in e]
    assert fades and all(
        f"planarity stalled at {e['planarity_max']:.2e} with the core weights at their limit: "
        f"regularizers x{e['regularizer_fade']:g}" in caplog.messages
        for e in fades
    )
    assert faded.converged and faded.metrics.summary["planarity_max"] < 1e-3
    assert faded.solver["regularizer_fade"] < 1.0 and faded.metrics.summary["n_flipped"] == 0
    assert any("(fairness) held the faces from planarity" in w for w in faded.warnings)
    assert any("regularizer_fade" in e for e in faded.history)
    fixed = run("fixed", True)
    assert fixed.solver["regularizer_fade"] == 1.0 and not fixed.converged
    assert not any("held the faces" in w for w in fixed.warnings)
    # with the default band of 0.05 mean edges planarity cannot be reached, and the run says where
    banded = run("edge", True, "0.05e")
    assert not banded.converged and banded.metrics.summary["closeness_max"] <= 0.05 * 1.01
    assert banded.health["infeasible"]["band_binds"] and banded.health["infeasible"]["regions"]
    assert any(
        w.startswith("planarity cannot be reached inside the deviation band")
        for w in banded.warnings
    )


def test_optimize_cli_solver_flag_passes_only_the_options_a_third_party_solver_was_given():
    from polypat.cli import build_parser
    from polypat.cli.optimize import solver_options

    parse = build_parser().parse_args
    base = ["optimize", "p.usda", "--reference", "r.obj", "-o", "o.usda"]
    ours = parse(base)
    assert ours.solver == "guided-projection"
    assert solver_options(ours) == {"backend": "auto", "settle": True, "fade_regularizers": True}
    other = parse(base + ["--solver", "my-solver"])
    assert solver_options(other) == {}  # the built-in solver's defaults are not pushed on another
    assert solver_options(parse(base + ["--solver", "my-solver", "--no-settle"])) == {
        "settle": False
    }


def test_area_change_known_answers():
    from polypat.optimization.api import _area_change

    m = lattice.planar("quad", 4, 4)
    s = _area_change(m, m.with_vertices(2.0 * m.vertices))
    assert (
        s["area_change_p10"] == pytest.approx(4.0) == s["area_change_p90"]
        and s["area_change_cv"] < 1e-12
    )
    V = m.vertices.copy()
    V[:, 0] *= np.where(V[:, 0] > V[:, 0].mean(), 3.0, 1.0)  # the right half's faces stretched
    s = _area_change(m, m.with_vertices(V))
    assert (
        s["area_change_p90"] > 2.0
        and s["area_change_p10"] == pytest.approx(1.0)
        and s["area_change_cv"] > 0.3
    )


@pytest.mark.parametrize(
    "options,problem",
    [
        ({"mu0": "x"}, "solver option mu0 must be a number, got 'x'"),
        ({"max_step": -1}, "solver option max_step must be > 0, got -1"),
        ({"max_step": float("nan")}, "solver option max_step must be > 0, got nan"),
        ({"patience": 2.5}, "solver option patience must be a whole number, got 2.5"),
        ({"backtrack": True}, "solver option backtrack must be a whole number, got True"),
        ({"settle": "no"}, "solver option settle must be true or false, got 'no'"),
        ({"stall_ratio": 1.5}, "solver option stall_ratio must be > 0 and <= 1, got 1.5"),
        (
            {"mu_min": 1.0, "mu_max": 0.1},
            "solver options: mu_min (1.0) must not exceed mu_max (0.1)",
        ),
        (
            {"keep_terms": "closeness"},
            "solver option keep_terms must be a list of names, got 'closeness'",
        ),
        ({"keep_terms": 3}, "solver option keep_terms must be a list of names, got 3"),
    ],
)
def test_solver_options_are_checked_before_any_work(options, problem):
    m, _ = lifted(lattice.planar("quad", 3, 3), "mixed", grid=20)
    far = (np.array([[1e3, 0, 0], [1e3 + 1, 0, 0], [1e3, 1, 0]]), np.array([[0, 1, 2]]))
    with pytest.raises(OptimizationError) as exc:  # reported before the reference's distance check
        optimize(m, far, iterations=2, solver_options=options)
    assert str(exc.value) == problem
    optimize(
        m,
        lifted(lattice.planar("quad", 3, 3), "mixed", grid=20)[1],
        iterations=1,
        solver_options={"settle_iterations": None, "patience": 2, "max_step": 1},
    )


def test_stretched_tiles_on_a_developable_surface_are_named():
    # a hexagon pattern planar on a parabolic cylinder: the faces stretch along the rulings, which
    # planarity and closeness do not show (before: converged, only the central-symmetry warning)
    from _surfaces import height_grid

    m = lattice.planar("hex", 5, 5)
    R = float(np.abs(m.vertices[:, :2]).max())
    for f, developable in (
        (lambda x, y: 0.25 * x * x / R, True),
        (lambda x, y: 0.25 * (x * x + y * y) / R, False),
    ):
        # no band: planar hexagons on the cylinder lie up to 0.09 mean edges off it (measured)
        res = optimize(
            lattice.lift(m, f), height_grid(f, 1.3 * R, 60), iterations=60, max_deviation=None
        )
        s = res.metrics.summary
        shape = [w for w in res.warnings if w.startswith("the tiles changed shape")]
        if developable:
            assert res.converged and s["n_stretched"] >= 0.05 * m.n_faces
            assert (
                len(shape) == 1
                and "stretched more than 3:1" in shape[0]
                and "nearly developable" in shape[0]
            )
        else:  # the rotational paraboloid: the lifted lattice is planar and stays put (section 3)
            assert (
                s["n_stretched"] == 0
                and s["n_distorted"] == 0
                and not shape
                and s["stretch_p90"] < 1.01
            )


def test_term_options_set_options_of_the_default_terms():
    """Before, terms={"self-intersection": {...}} (as the README said) replaced the whole default list:
    the run optimized nothing but Eq. 9 and said nothing of the missing planarity."""
    m, ref = lifted(lattice.planar("hex", 4, 4), "mixed")
    res = optimize(
        m,
        ref,
        iterations=2,
        term_options={
            "self-intersection": {"center": "barycenter"},
            "min-edge": {"l_min": 0.7},
            "laplacian": {},
        },
    )
    info = {t["name"]: t for t in res.problem["terms"]}
    assert (
        set(DEFAULT_TERMS) <= set(info) and "laplacian" in info
    )  # a term not in the list is added
    assert info["self-intersection"]["center"] == "barycenter" and info["min-edge"]["l_min"] == 0.7
    assert info["edge-ratio"]["ratio"] == 0.8  # the others keep their defaults
    assert not [w for w in res.warnings if "planarity term" in w]
    only = optimize(m, ref, iterations=2, terms={"self-intersection": {"center": "barycenter"}})
    assert [t["name"] for t in only.problem["terms"]] == [
        "self-intersection",
        "boundary",
        "deviation-band",
    ]
    assert any("the planarity term is not among the terms" in w for w in only.warnings)
    with pytest.raises(OptimizationError, match="not the string 'planarity'"):
        optimize(m, ref, terms="planarity")
    with pytest.raises(OptimizationError, match="term_options must be a mapping"):
        optimize(m, ref, term_options={"min-edge": 0.7})
    with pytest.raises(PluginError, match="unknown energy"):
        optimize(m, ref, term_options={"planarty": {}})


def test_a_term_factory_that_freezes_the_layout_is_named():
    """Before: 'cannot add terms after the layout is frozen', naming neither the term nor the cause."""
    from polypat.optimization import EnergyTerm

    class Freezing(EnergyTerm):
        name = "test-freezing"

        def __init__(self, problem):
            self.x0 = problem.initial_x()

    with _with_term(Freezing, "test-freeze"):
        m, ref = lifted(lattice.planar("hex", 3, 3), "mixed", grid=30)
        with pytest.raises(
            PluginError, match="energy term 'test-freezing'.*froze the variable layout"
        ):
            optimize(m, ref, iterations=1, terms=["test-freezing", *DEFAULT_TERMS])


def test_a_flipped_face_is_named_in_the_message():
    """A planar, simple panel facing the wrong way (a pattern step folded it over at a boundary) was
    reported 'converged' with the flip only among the warnings."""
    m = lattice.planar("quad", 3, 1)
    V = m.vertices.copy()
    last = m.face(2)
    shared = set(m.face(1).tolist())
    outer = [v for v in last if v not in shared]
    x_edge = V[[v for v in last if v in shared], 0].mean()
    V[outer, 0] = (
        2 * x_edge - V[outer, 0] - 0.5 * (V[outer, 0] - x_edge)
    )  # folded back over the middle quad
    folded = m.with_vertices(V)
    ref = lattice.planar("tri", 12, 6, edge_length=0.8)
    res = optimize(folded, ref, iterations=0)
    assert res.metrics.summary["n_flipped"] == 1
    assert res.message.endswith("; 1 face flipped against the reference normal"), res.message
    assert not optimize(m, ref, iterations=0).message.endswith("reference normal")


def test_the_inputs_normals_are_not_passed_on_after_the_vertices_moved(tmp_path):
    """A USD pattern with normals came back with the same normals, up to 8.6 degrees off the moved surface."""
    import polypat

    m, ref = lifted(lattice.planar("hex", 4, 4), "mixed", grid=40)
    m = m.copy(
        vertex_data={
            "normals": np.tile([0.0, 0.0, 1.0], (m.n_vertices, 1)),
            "weight": np.arange(m.n_vertices) * 1.0,
        }
    )
    path = tmp_path / "with_normals.usda"
    polypat.save(path, m)
    read = polypat.load(path)
    assert "normals" in read.vertex_data
    out = optimize(read, ref, iterations=3).mesh
    assert "normals" not in out.vertex_data and "weight" in out.vertex_data  # other data kept
    polypat.save(tmp_path / "out.usda", out)
    assert "normals" not in polypat.load(tmp_path / "out.usda").vertex_data


def test_a_run_that_does_not_converge_returns_its_least_nonplanar_iterate(tmp_path):
    # before: the last iterate, which was 3-18x less planar than the best in the fault sweep (here a
    # strong axial symmetry pulls the (3,4,6,4) faces out of their planes: 7.3e-3 at iteration 1,
    # 1.4e-2 at iteration 4)
    from pathlib import Path

    from polypat.cli import main

    samples = Path(__file__).resolve().parents[1] / "samples" / "meshes"
    ref, pattern, out, report = (
        samples / "reference.obj",
        tmp_path / "p.usda",
        tmp_path / "o.usda",
        tmp_path / "r.json",
    )
    assert (
        main(
            [
                "pattern",
                str(samples / "hex_patch.usda"),
                "--name",
                "hex_patch",
                "-p",
                "3.4.6.4",
                "--reference",
                str(ref),
                "-o",
                str(pattern),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "optimize",
                str(pattern),
                "--reference",
                str(ref),
                "--symmetry",
                "vertex",
                "--no-fade",
                "--weight",
                "symmetry-axial=100",
                "--iterations",
                "4",
                "-o",
                str(out),
                "--report",
                str(report),
                "-q",
            ]
        )
        == 0
    )
    d = json.loads(report.read_text())
    planarity = [h["planarity_max"] for h in d["history"]]
    assert not d["converged"] and len(planarity) == 4 and planarity[-1] > 1.5 * min(planarity)
    # the least non-planar healthy iterate, the input (iteration 0) included: never the last one here
    returned = d["solver"]["returned_iteration"]
    got = d["metrics"]["planarity_max"]
    assert returned != 4 and got <= min(planarity) * (1 + 1e-9)
    if returned:
        assert got == pytest.approx(planarity[returned - 1], rel=1e-9)
    assert f"returning iteration {returned}, the least non-planar iterate" in d["message"]
    assert f"(its max planarity {got:.2e})" in d["message"]

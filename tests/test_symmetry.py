"""Symmetry pairs, energy-term Jacobians, USD round trip and the paper's optimization acceptance runs."""

from __future__ import annotations

import numpy as np
import pytest

from polypat import lattice, symmetry
from polypat.optimization import Frame, Problem, check_jacobian
from polypat.registry import get_registry


def _bumpy(kind, nx, ny, seed=0):
    m = lattice.lift(
        lattice.planar(kind, nx, ny), lambda x, y: 0.05 * x * x - 0.03 * y * y + 0.02 * x * y
    )
    rng = np.random.default_rng(seed)
    return m.with_vertices(m.vertices + 0.05 * rng.standard_normal(m.vertices.shape))


def _residual_vector(term, x):
    return np.concatenate([np.asarray(r).ravel() for r, _ in term.residuals(x)])


def _assert_jacobian_matches_fd(problem, term, x):
    """The term's Jacobian at ``x`` equals central differences of its residuals (relative 1e-6)."""
    assert check_jacobian(term, problem, x=x).ok()


@pytest.mark.parametrize(
    "kind,euclidean",
    [
        ("face", False),
        ("face", True),
        ("vertex", False),
        ("vertex", True),
        ("edge-midpoint", True),
        ("edge", False),
        ("edge", True),
        ("tangential-face", False),
        ("tangential-vertex", False),
    ],
)
def test_symmetry_jacobian_matches_finite_differences(kind, euclidean):
    mesh = _bumpy("quad", 3, 3)
    cfg = symmetry.configure(mesh, kind, euclidean=euclidean)
    assert cfg.n_pairs > 0
    ((term_name, opts),) = cfg.energy_terms(anchor=False)
    problem = Problem(mesh, None, Frame.for_mesh(mesh))
    term = get_registry().get("energy", term_name).factory(problem, **opts)
    problem.add_term(term, 1.0)
    problem.setup()
    rng = np.random.default_rng(1)
    x = problem.initial_x() + 0.05 * rng.standard_normal(problem.n_variables)
    term.update(problem, x)
    _assert_jacobian_matches_fd(problem, term, x)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"rest": "faces"},
        {"rest": "barycenter"},
        {"boundary_only": True},
        {"radius": 0.5},
        {"rest": "faces", "radius": 0.5},
    ],
)
def test_tangential_anchor_jacobian_matches_finite_differences(options):
    mesh = _bumpy("hex", 3, 3)
    problem = Problem(mesh, None, Frame.for_mesh(mesh))
    term = get_registry().get("energy", "tangential-anchor").factory(problem, **options)
    problem.add_term(term, 1.0)
    problem.setup()
    x0 = problem.initial_x()
    if "radius" in options:  # inequality R^2 - |drift|^2 >= 0: satisfied with room R^2 at the input
        np.testing.assert_allclose(_residual_vector(term, x0), options["radius"] ** 2, atol=1e-12)
    else:
        assert np.abs(_residual_vector(term, x0)).max() < 1e-12  # no drift at the input
    x = x0 + 0.05 * np.random.default_rng(3).standard_normal(problem.n_variables)
    term.update(problem, x)
    _assert_jacobian_matches_fd(problem, term, x)
    # normal motion is free: moving every vertex along its frame's normal leaves the residuals
    if options.get("rest", "vertices") == "vertices":
        nrm = np.cross(term.T[:, 0], term.T[:, 1])
        x2 = x.copy()
        x2[problem.vertex_cols(term.verts).ravel()] += (0.3 * nrm).ravel()
        np.testing.assert_allclose(
            _residual_vector(term, x2), _residual_vector(term, x), atol=1e-12
        )


@pytest.mark.parametrize(
    "term,options,message",
    [
        # the string "false" is true to bool(); an infinite radius is no bound; "x" was a traceback
        (
            "tangential-anchor",
            {"boundary_only": "false"},
            "tangential-anchor: boundary_only must be true or false, got 'false'",
        ),
        *(
            (
                "tangential-anchor",
                {"radius": r},
                "tangential-anchor: radius must be a positive number (rest 'vertices' or 'faces'), "
                f"got {r!r}",
            )
            for r in (float("inf"), "x", "0.5", True, 0.0)
        ),
        (
            "symmetry-axial",
            {"euclidean": "no"},
            "symmetry-axial: euclidean must be true or false, got 'no'",
        ),
    ],
)
def test_symmetry_term_options_are_checked(term, options, message):
    from polypat.errors import ConfigError

    mesh = _bumpy("hex", 3, 3)
    if term == "symmetry-axial":
        options = {"config": symmetry.configure(mesh, "face"), **options}
    problem = Problem(mesh, None, Frame.for_mesh(mesh))
    with pytest.raises(ConfigError) as exc:
        get_registry().get("energy", term).factory(problem, **options)
    assert str(exc.value) == message


def test_face_ring_pairs_keep_an_axis_along_the_normal():
    """A face's ring pairs lie on the curved surface: their midpoints sit on the normal through the center.

    Hexagons lifted onto a paraboloid with its apex at one face center are point symmetric about the
    vertical axis there; the midpoint rows of that face's own pairs vanish either way, those of its
    ring pairs only with the axis (``face_ring="normal"``, the default), not with the axis-free 3D
    midpoint (``"center"``), which would pull the ring off the surface.
    """
    from polypat.symmetry import SymmetryConfig

    flat = lattice.planar("hex", 5, 5)
    f0 = int(np.argmin(np.linalg.norm(flat.face_centroids[:, :2], axis=1)))
    cx, cy = flat.face_centroids[f0, :2]
    mesh = lattice.lift(flat, lambda x, y: 0.05 * ((x - cx) ** 2 + (y - cy) ** 2))
    cfg = symmetry.configure(mesh, "face", ring=True)
    k = int(np.flatnonzero(cfg.center_index == f0)[0])
    sel = cfg.pair_center == k
    one = SymmetryConfig(
        kinds=cfg.kinds,
        center_kind=cfg.center_kind[[k]],
        center_element=cfg.center_element[[k]],
        center_index=cfg.center_index[[k]],
        pairs=cfg.pairs[sel],
        pair_center=np.zeros(sel.sum(), np.int64),
    )
    own = np.isin(
        one.pairs,
        mesh.face_indices[mesh.face_offsets[f0] : mesh.face_offsets[f0] + mesh.face_counts[f0]],
    ).all(1)
    assert own.sum() == 3 and (~own).sum() > 0
    for mode in ("normal", "center"):
        problem = Problem(mesh, None, Frame.for_mesh(mesh))
        term = (
            get_registry()
            .get("energy", "symmetry-axial")
            .factory(problem, config=one, face_ring=mode)
        )
        problem.add_term(term, 1.0)
        problem.setup()
        x = problem.initial_x()
        term.update(problem, x)
        r_mid = np.asarray(term.residuals(x)[0][0]).reshape(-1, 3)
        assert np.abs(r_mid[own]).max() < 1e-9
        ring = np.abs(r_mid[~own]).max()
        assert (ring < 1e-9) if mode == "normal" else (ring > 1e-2), (mode, ring)


def test_face_pairs_are_the_central_symmetry_of_a_regular_hexagon():
    hexes = lattice.planar("hex", 4, 4)
    cfg = symmetry.configure(hexes, "face", ring=True)
    V = hexes.vertices
    C = cfg.center_points(hexes)
    mid = 0.5 * (V[cfg.pairs[:, 0]] + V[cfg.pairs[:, 1]])
    # a regular lattice is exactly point-symmetric about every face center: ring pairs included
    assert np.abs(mid - C[cfg.pair_center]).max() < 1e-12
    interior = ~hexes.boundary_vertex_mask[hexes.face_indices].reshape(-1, 6).any(1)
    counts = np.bincount(cfg.pair_center, minlength=cfg.n_centers)
    inner = np.isin(cfg.center_index, np.flatnonzero(interior))
    # 3 own pairs + 3 opposite neighbour pairs x 4 further vertices, shared vertices deduplicated
    assert counts[inner].min() == counts[inner].max() >= 3 + 3 * 2


@pytest.mark.parametrize("kind", ["vertex", "edge-midpoint", "edge"])
def test_pairs_are_exact_symmetries_on_regular_lattices(kind):
    mesh = lattice.planar("quad", 4, 4)
    cfg = symmetry.configure(mesh, kind)
    V = mesh.vertices
    C = cfg.center_points(mesh)
    i, j = cfg.pairs[:, 0], cfg.pairs[:, 1]
    if (
        kind == "edge"
    ):  # mirror: midpoints on the plane through the edge, differences orthogonal to the edge
        e = mesh.edges[cfg.center_index[cfg.pair_center]]
        t = V[e[:, 1]] - V[e[:, 0]]
        assert np.abs(np.einsum("ij,ij->i", V[i] - V[j], t)).max() < 1e-12
        nrm = np.cross(t, [0, 0, 1.0])
        assert (
            np.abs(np.einsum("ij,ij->i", 0.5 * (V[i] + V[j]) - C[cfg.pair_center], nrm)).max()
            < 1e-12
        )
    else:
        assert np.abs(0.5 * (V[i] + V[j]) - C[cfg.pair_center]).max() < 1e-12
    assert cfg.n_pairs > cfg.n_centers


def test_symmetry_config_round_trips_through_usd(tmp_path):
    import polypat

    mesh = lattice.planar("hex", 3, 3)
    cfg = symmetry.configure(mesh, "face", anchor=symmetry.OPEN_ANCHOR)
    out = cfg.attach(mesh)
    path = tmp_path / "configured.usda"
    polypat.save(path, out)
    back = symmetry.from_mesh(polypat.load(path))
    assert back is not None
    assert back.kinds == ["face"]
    np.testing.assert_array_equal(back.pairs, cfg.pairs)
    np.testing.assert_array_equal(back.pair_center, cfg.pair_center)
    np.testing.assert_array_equal(back.center_index, cfg.center_index)
    assert back.anchor == symmetry.OPEN_ANCHOR  # the anchor goes along
    assert symmetry.from_mesh(polypat.load(path)).energy_terms()[-1] == (
        "tangential-anchor",
        symmetry.OPEN_ANCHOR,
    )
    text = path.read_text()
    assert "PolypatSymmetryAPI" in text and "polypat:symmetry:pairs" in text


def test_propagation_from_one_element_follows_tile_types():
    mesh = lattice.planar("quad", 4, 3)
    tt = np.where(np.arange(mesh.n_faces) % 2 == 0, "face-quad", "edge-quad")
    mesh.face_data["polypat:tile_type"] = tt
    got = symmetry.propagate(mesh, "face", element=2)
    np.testing.assert_array_equal(got, np.flatnonzero(tt == "face-quad"))
    got = symmetry.propagate(mesh, "face", tile_type="edge-quad")
    np.testing.assert_array_equal(got, np.flatnonzero(tt == "edge-quad"))
    with pytest.raises(polypat_errors().ConfigError):
        symmetry.propagate(mesh, "face", tile_type="nope")


def polypat_errors():
    import polypat.errors as e

    return e


@pytest.mark.parametrize("name", ["fairness", "laplacian", "edge-length", "angles", "area"])
def test_comparison_regularizer_jacobians_match_finite_differences(name):
    mesh = _bumpy("quad", 3, 3)
    problem = Problem(mesh, None, Frame.for_mesh(mesh))
    term = get_registry().get("energy", name).factory(problem)
    problem.add_term(term, 1.0)
    problem.setup()
    x0 = problem.initial_x()
    r0 = _residual_vector(term, x0)
    assert np.abs(r0).max() < 1e-9 or name in (
        "fairness",
        "laplacian",
    )  # preservation terms vanish at the start
    x = x0 + 0.05 * np.random.default_rng(2).standard_normal(problem.n_variables)
    _assert_jacobian_matches_fd(problem, term, x)


# --------------------------------------------------------------------------- optimization runs
# Shared setup of the paper's acceptance runs: planarity 1, closeness 0.1, the degeneracy terms
# (Eq. 9 with the paper's margin 0, Eq. 10, Eq. 11 with l_min = 0.8 mean edges) and a regularizer at
# weight 0.1 in the normalized frame (mean edge 1). Planarity-weight continuation is off so the
# regularizer keeps its weight for the whole run. l_min = 0.8: with the default 0.5 an open pattern
# slides into the flattest region of the surface and shrinks (measured on Fig. 4: mean edge halved,
# extent 10 -> 7.3), which makes planarity cheap and hides the comparison.
_SOLVER = {"continuation": False}


def _degeneracy_terms(margin=0.0):
    return [
        "planarity",
        "closeness",
        ("min-edge", {"l_min": 0.8}),
        "edge-ratio",
        ("self-intersection", {"margin": margin}),
    ]


def _run(mesh, ref, extra, weights, iterations=150, margin=0.0):
    from polypat.optimization import optimize

    res = optimize(
        mesh,
        ref,
        terms=_degeneracy_terms(margin) + list(extra),
        weights=weights,
        iterations=iterations,
        solver_options=_SOLVER,
    )
    flips = int(
        np.count_nonzero(np.einsum("ij,ij->i", res.mesh.face_normals, mesh.face_normals) < 0)
    )
    return res, _measure(res, mesh), flips


def _measure(res, mesh):
    """The optimizer's summary plus size checks: an open pattern can slide and squash on its surface."""
    s = dict(res.metrics.summary)
    V, V0 = res.mesh.vertices, mesh.vertices
    s["mean_edge_vs_input"] = res.mesh.mean_edge_length / mesh.mean_edge_length
    s["extent_vs_input"] = float(
        min(np.ptp(V[:, 0]) / np.ptp(V0[:, 0]), np.ptp(V[:, 1]) / np.ptp(V0[:, 1]))
    )
    s["min_face_area_vs_input"] = float((res.mesh.face_areas / mesh.face_areas).min())
    return s


def _healthy(s, flips):
    """No degeneracy: no flips, no collapsed edges or faces, no squashing, still on the surface."""
    # faces >= 0.2 of their area: Eq. 9's floor, which squares of (4,6,12) reach (the penalty lets them
    # 0.2 % below it: 0.1997 on the mixed surface)
    return (
        flips == 0
        and s["n_flipped"] == 0
        and s["min_edge_ratio"] >= 0.3
        and s["min_face_area_vs_input"] >= 0.199
        and s["mean_edge_vs_input"] > 0.75
        and s["extent_vs_input"] > 0.75
        and s["closeness_max"] < 0.1
    )


def _hyperbolic_paraboloid():
    """Fig. 4: a quad grid along the rulings (parameter lines) of z = 0.08 x y -- not conjugate directions.

    The reference extends beyond the pattern, so a sliding boundary stays on the surface.
    """
    h = lambda x, y: 0.08 * x * y  # noqa: E731
    return (
        lattice.lift(lattice.planar("quad", 10, 10), h),
        lattice.lift(lattice.planar("quad", 70, 70, edge_length=0.2), h),
    )


@pytest.mark.slow
def test_fig4_edge_midpoint_symmetry_planarizes_bilinear_quads_regularly():
    # With the boundary free and the reference reaching beyond the pattern, the whole grid turns by
    # 45 degrees onto the principal directions (a conjugate net, where planar parallelograms exist):
    # measured on the fig04 sample's base with a 14 x 14 m reference, 2026-12-22: planarity 9e-4, pair
    # defect max 0.016, central-symmetry max 0.002, the patch's x / y extents 1.14x (a turned square).
    # Polyline fairness at 0.01 - 0.1 does the same there (pair defect max 0.004 - 0.006), so this run
    # shows the acceptance's numbers, not the paper's point; with the boundary held on the patch's
    # edges, as in the figure, see the xfail below.
    mesh, ref = _hyperbolic_paraboloid()
    cfg = symmetry.configure(mesh, "edge-midpoint")
    res, s, flips = _run(mesh, ref, cfg.energy_terms(), {"symmetry-axial": 0.1})
    assert s["planarity_max"] < 1e-3
    assert (
        symmetry.pair_defects(res.mesh, cfg, ref).max() < 0.05
    )  # affine symmetric about edge midpoints
    assert _healthy(s, flips), s
    # no regularizer: the faces used to get planar (< 1e-2) with the pattern irregular or folded; now
    # the returned iterate must be healthy and inside the deviation band, so the run ends not
    # converged on its healthiest iterate, unfolded and less planar than the regularized one (1.9e-2)
    free, s0, flips0 = _run(mesh, ref, [], None)
    assert not free.converged and flips0 == 0 and s0["n_flipped"] == 0
    assert s0["planarity_max"] > 10 * s["planarity_max"]


@pytest.mark.slow
def test_fig4_polyline_fairness_is_over_constrained():
    # Straight rulings are perfectly fair, planar quads need bent polylines. Weighted like planarity,
    # fairness keeps the faces from planarity (the paper's Fig. 4 left: above 1e-2), and the pattern
    # drifts from the surface meanwhile (measured 2026-12-17, continuation off as in all these runs:
    # weight 1 / 3 / 10: planarity 1.30e-2 / 1.27e-2 / 1.25e-2, closeness max 0.25 / 0.29 / 0.44,
    # extent 0.75). At the regularizer weights the run is planar and healthy instead (0.03 / 0.1 / 0.3:
    # 5.8e-5 / 2.3e-4 / 9.7e-4, closeness max 0.014 / 0.033 / 0.073, no flips): the free boundary lets the
    # grid turn onto the principal directions, a conjugate net on z = 0.08 xy. (With the Eq. 9 normal
    # queried at each barycenter, before the shared vertex query, weight 0.1 folded onto a strip with
    # 43 flips.) With the boundary fixed, fairness stays at 1.9e-2, but so do the unregularized and the
    # edge-midpoint runs (5.5e-3, 3.2e-2): no boundary condition reproduces all three panels.
    mesh, ref = _hyperbolic_paraboloid()
    _, sf, flips_f = _run(mesh, ref, ["fairness"], {"fairness": 1.0})
    assert sf["planarity_max"] > 1e-2, sf
    _, sf, flips_f = _run(mesh, ref, ["fairness"], {"fairness": 0.1})
    assert sf["planarity_max"] < 1e-3 and _healthy(sf, flips_f), sf


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason=(
        "Fig. 4 right with the grid's boundary on the patch's edges (the figure's setting, and the fig04 "
        "sample's): planar (9.5e-4) but not symmetric -- the edge-midpoint pairs' defect max 1.12 / mean "
        "0.17 mean edges (input 0.009; unregularized at 196 quads 1.53 / 0.26), because the fade weakens the "
        "symmetry term to 0.012x; with fade_regularizers=False 1.09 / 0.17, planarity 9.3e-4 (measured "
        "2026-12-22, 144 quads; 196 quads at symmetry weight 0.01 / 0.1 / 1: max 1.06 / 0.99 / 0.93, "
        "weight 1 not planar, 3e-3; tangential noise of 0.05 - 0.15 mean edges on the input: 0.87 - 3.0). "
        "Probably no method can: lifted onto z = c x y, four points are coplanar iff det[1, x, y, xy] = 0, "
        "which translations and half-turns in plan keep, so a tiling by half-turns about edge midpoints "
        "(plan quads Q and -Q, translated) is planar iff Q is; a square of side h along the rulings has "
        "det = -h^4 and reaches 0 only after an O(h) change of shape, while the 45-degree square has det 0. "
        "Planar, symmetric and on the surface therefore means turned off the rulings, which a boundary on "
        "them forbids; the passing test above, with a free boundary, turns"
    ),
)
def test_fig4_right_with_the_boundary_on_the_patch_edges():
    from polypat import basemesh, surfaces
    from polypat.optimization import optimize

    hp = surfaces.get("hyperbolic-paraboloid")  # 10 x 10 m, corner heights 0 / 3 / 3 / 0
    mesh = basemesh.parametric_base(
        hp, "quad", faces=144
    )  # along the rulings, boundary on the edges
    ref = hp.mesh(64)
    cfg = symmetry.configure(mesh, "edge-midpoint")
    assert symmetry.pair_defects(mesh, cfg, ref).max() < 0.02  # the lattice starts symmetric
    res = optimize(
        mesh,
        ref,
        terms=["planarity", "closeness", "min-edge", "edge-ratio", "self-intersection"]
        + cfg.energy_terms(),
        weights={"symmetry-axial": 0.1},
        iterations=150,
    )
    s = res.metrics.summary
    assert s["planarity_max"] < 1e-3 and s["n_flipped"] == 0 and s["min_edge_ratio"] >= 0.3
    assert symmetry.pair_defects(res.mesh, cfg, ref).max() < 0.05


def _mixed_height(x, y):
    return 0.03 * y * y + 0.005 * x * x + 0.0015 * x**3


def _dome_height(x, y):
    """A freeform dome: z = 0.03 y^2 + 0.02 x^2 + 0.0015 x^3, curvature f''(x) = 0.04 + 0.009 x
    from 0.0004 to 0.08 over the patterns (positive everywhere), principal directions along x, y."""
    return 0.03 * y * y + 0.02 * x * x + 0.0015 * x**3


def _mixed(kind, name, n, rotate=0.0, h=None):
    """A pattern on z = 0.03 y^2 + 0.005 x^2 + 0.0015 x^3 (Gaussian curvature changes sign at x = -1.1).

    The surface is a translational one, z = f(x) + g(y): its principal directions are the x and y axes
    everywhere, the parabolic line x = -1.1 has its ruling along x, and the saddle part's asymptotic
    directions never coincide with x or y. The lattice bases are therefore aligned with the principal
    directions, as the paper initializes its patterns (section 3: strips along the ruling of parabolic
    regions and not along asymptotic directions; Fig. 21: a badly aligned initialization fails). The
    earlier surface z = 0.03 x^2 + 0.005 x y^2 contains the straight line x = 0 (an asymptotic y
    direction), its principal directions turn by up to 22 degrees over the pattern and its parabolic
    ruling runs along y, which none of the hex lattice's strip directions follows: there even the
    unregularized run had to rearrange the pattern (face centers moved up to 2.2 mean edges) to get
    planar. Measured there with the setup of the runs below: (3,6,3,6) and (4,8,8) pass as here;
    (3,4,6,4), (4,6,12) and the rhombille get planar (4.7e-4 - 7.5e-4) but 0.11-0.13 mean edges off
    the surface (limit 0.1), hexagons stall at 2.0e-3 and 0.40 off.
    ``rotate`` turns the base lattice about the z axis (degrees) before the pattern is generated;
    ``h`` replaces the height function (same construction otherwise).
    """
    from polypat.patterns import generate

    if h is None:
        h = _mixed_height
    base = lattice.planar(kind, n, n)
    if rotate:
        c, s = np.cos(np.radians(rotate)), np.sin(np.radians(rotate))
        base = base.with_vertices(
            np.c_[base.vertices[:, :2] @ np.array([[c, s], [-s, c]]), base.vertices[:, 2]]
        )
    m = generate(base, name) if name else base
    m = m.with_vertices(np.c_[m.vertices[:, :2], h(m.vertices[:, 0], m.vertices[:, 1])])
    ext = np.abs(m.vertices[:, :2]).max() * 1.1
    # triangle rows are sqrt(3)/2 edges apart: 81 rows cover the same height as 70 columns' width
    ref = lattice.lift(lattice.planar("tri", 70, 81, edge_length=2 * ext / 70), h)
    assert (np.ptp(ref.vertices[:, :2], axis=0) > np.ptp(m.vertices[:, :2], axis=0)).all()
    x = m.vertices[:, 0]
    if h is _mixed_height:
        K = (0.01 + 0.009 * x) * 0.06  # f''(x) g''(y), up to the positive metric factor
        assert (K > 0).any() and (K < 0).any()
    return m, ref


# Setup of the open-surface acceptance runs below (the paper's section 7 weights): planarity w (1, or
# 5-10 for the harder patterns), self-intersection equal to planarity, the edge-length terms (Eqs.
# 10-11, l_min = 0.8) equal to the symmetry weight 0.1, closeness 0.1, Eq. 9 with the optimizer's
# default margins (0.1, 0.05 in faces of degree >= 5: with the paper's 0 a face may collapse to zero
# area, which the acceptance forbids). Two more pieces, both measured:
# * the tangential anchor on the face centers with a radius (plugins/symmetry/anchor.py): each face
#   barycenter stays within half a mean edge of its input position along the surface, free inside.
#   This is the paper's own construction (section 3.2: the dual centers stay fixed, the vertices
#   deform). Without it the symmetric patterns slide off the reference or squash (extent 0.06-0.33
#   of the input); anchoring every vertex instead blocks the tile deformations planarity needs
#   (planarity 2e-3 - 2e-2, even without any symmetry term).
# * the solver's default weight continuation, which leaves the regularizers (symmetry terms, the
#   anchor) out of the boost: when planarity stalls, planarity and the degeneracy terms are raised
#   (x3, up to 100x), so the symmetry acts as guidance with a decaying relative weight (the paper's
#   guided projection). With the symmetry terms boosted too (the solver's earlier default)
#   hexagons and (4,6,12) ended 0.17 mean edges off the surface; without continuation
#   the ring pairs of the face symmetries (Fig. 16) hold planarity at 2e-3 - 7e-3, since on a surface
#   that is not a paraboloid neighbouring tiles must differ in shape.
_OPEN = {"anchor": symmetry.OPEN_ANCHOR}  # {"rest": "faces", "radius": 0.5}


def _run_open(mesh, ref, cfg, w_plan, w_sym=0.1, iterations=200):
    """Optimize with the open-surface setup above; ``cfg=None``: the unregularized run (no anchor)."""
    from polypat.optimization import optimize

    terms = [
        "planarity",
        "closeness",
        ("min-edge", {"l_min": 0.8}),
        "edge-ratio",
        "self-intersection",
    ]
    weights = {
        "planarity": w_plan,
        "self-intersection": w_plan,
        "edge-ratio": w_sym,
        "min-edge": w_sym,
    }
    if cfg is not None:
        assert cfg.anchor == symmetry.OPEN_ANCHOR  # configured with anchor=OPEN_ANCHOR ...
        terms += cfg.energy_terms()  # ... energy_terms() adds the term
        assert terms[-1] == ("tangential-anchor", symmetry.OPEN_ANCHOR)
        weights.update({t: w_sym for t, _ in cfg.energy_terms(anchor=False)})
    # the boundary floats, as these runs were measured: the reference reaches only 10 % beyond the
    # pattern, which the default 'edge' mode would take for a pattern along the reference's edge
    res = optimize(mesh, ref, terms=terms, weights=weights, iterations=iterations, boundary="free")
    flips = int(
        np.count_nonzero(np.einsum("ij,ij->i", res.mesh.face_normals, mesh.face_normals) < 0)
    )
    return res, _measure(res, mesh), flips


@pytest.mark.slow
def test_tangential_anchor_keeps_a_symmetric_pattern_from_sliding():
    mesh, ref = _mixed("hex", "3.4.6.4", 5)
    cfg = symmetry.configure(mesh, "face")
    _, s, flips = _run(
        mesh,
        ref,
        cfg.energy_terms(anchor=False) + [("tangential-anchor", {})],
        {"symmetry-axial": 0.1},
        iterations=100,
    )
    assert flips == 0 and s["n_flipped"] == 0, s
    assert s["extent_vs_input"] > 0.95 and s["mean_edge_vs_input"] > 0.95, s
    assert s["min_face_area_vs_input"] > 0.5 and s["min_edge_ratio"] > 0.5, s
    assert s["closeness_max"] < 0.15, s


@pytest.mark.slow
def test_hexagons_with_face_symmetry_on_a_mixed_surface():
    mesh, ref = _mixed("hex", None, 8)
    _, s0, _ = _run_open(mesh, ref, None, 1.0)
    cfg = symmetry.configure(mesh, "face", **_OPEN)
    _, s, flips = _run_open(mesh, ref, cfg, 1.0)
    assert s["planarity_max"] < 1e-3
    assert s["symmetry_max"] <= 0.2 * s0["symmetry_max"]
    assert _healthy(s, flips), s


# (base, pattern, symmetry kind, tile types carrying it (None: all), planarity weight, base size, base
# rotation). The paper raises the planarity weight to 5-10 for (4,6,12) (section 7). The (4,8,8) quad
# base is turned 45 degrees, its diagonals along the principal directions, as the (4,8,8) samples do:
# truncating the curvature-line lattice squashes the square tiles on the saddle part (measured here:
# squares down to 0.20-0.24 of their area, the Eq. 9 margin, against 0.83 on the diagonal lattice).
SEMI_REGULAR = [
    ("hex", "3.4.6.4", "face", None, 1.0, 5, 0.0),
    ("hex", "3.6.3.6", "vertex", None, 1.0, 5, 0.0),
    ("hex", "4.6.12", "face", ["face-dodecagon", "vertex-hexagon"], 10.0, 5, 0.0),
    ("quad", "4.8.8", "face", ["face-octagon"], 5.0, 6, 45.0),
]
_SEMI_REGULAR_XFAIL = {
    "4.6.12": "planar (9.1e-4, closeness max 0.061, extent 0.98, min edge 0.77, no flips) but the vertex "
    "hexagons on the saddle side shrink to 0.12 of their area (needs >= 0.2; bases of 4 / 6 faces: 0.18 / "
    "0.08; unregularized: 0.10). The pairs that do it are the hexagons' own half-turn (96 of the 384): "
    "a (4,6,12) hexagon's opposite neighbours are a square and a dodecagon, so it is a symmetry of the "
    "tile, not of the tiling (no ring pairs). Without them (dodecagons' half-turn and ring only) the run "
    "passes on bases of 4 / 5 / 6 faces and turned 30 / 90 degrees (faces >= 0.20 - 0.30, squares at "
    "the Eq. 9 floor 0.20 on 4, 6 and 30 degrees, hexagons >= 0.42, closeness max <= 0.072; "
    "test_4612_without_the_hexagon_half_turn_on_the_mixed_surface), not adopted: the hexagons then "
    "lose their central symmetry (defect mean / max 0.15 / 0.25 mean edges, with it 0.017 / 0.066) "
    "also where it is an invariant: the affine image of the regular (4,6,12) is consistent on any "
    "elliptic paraboloid, analysis.deform keeps it at every hexagon on the cylinder, on the dome it "
    "holds to 0.005 (0.057 without); and the combinatorial rule (every face whose half-turn maps its "
    "neighbours onto like tiles: dodecagons and squares) fails too (closeness max 0.112, faces 0.197; "
    "of bases 4 / 6, turned 30 / 90 and the 6-face dome only 4 passes). With the hexagons' half-turn "
    "nothing tried holds them: the Euclidean variant is identical (face centers have no direction "
    "rows, the ring axis is n*), direction rows on all pairs 0.10 (Euclidean: unconverged, 1.7e-3), "
    "canonical or tiles strips (+ strip-mirror on the 25 dodecagons) 0.11, the regularizer fade never "
    "triggers (planar at iteration 23; --no-fade identical), min-edge / edge-ratio weight 1 / 10: "
    "0.12 / 0.11 (without them 0.08), planarity weight 1 / 5: 0.09 / 0.11, symmetry weight 0.01: "
    "0.07, hexagons symmetric only where K > 0: 0.19 / 0.23 / 0.20 (bases 4 / 5 / 6), every even "
    "face symmetric: 0.23 but closeness max 0.13, Eq. 9 margin 0.2 in every face: 0.24 but "
    "closeness max 0.12. A plane cuts a saddle in a hyperbola, so a planar hexagon or dodecagon "
    "there must turn non-convex or leave the surface: on the saddle side 6 of 10 dodecagons have "
    "reflex corners (up to 4), 12 of 20 squares and 4 of 12 hexagons one (elsewhere: 2 dodecagons, "
    "no square or hexagon). On a freeform dome the same run passes "
    "(test_semi_regular_patterns_with_symmetries_on_a_freeform_dome)",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "kind,name,sym,tiles,w_plan,n,rotate",
    [
        pytest.param(
            *row,
            marks=[pytest.mark.xfail(reason=_SEMI_REGULAR_XFAIL[row[1]], strict=True)]
            if row[1] in _SEMI_REGULAR_XFAIL
            else [],
        )
        for row in SEMI_REGULAR
    ],
)
def test_semi_regular_patterns_with_symmetries_optimize_to_planarity(
    kind, name, sym, tiles, w_plan, n, rotate
):
    mesh, ref = _mixed(kind, name, n, rotate)
    cfgs = (
        [symmetry.configure(mesh, sym, tile_type=t, **_OPEN) for t in tiles]
        if tiles
        else [symmetry.configure(mesh, sym, **_OPEN)]
    )
    cfg = symmetry.combine(cfgs)
    assert cfg.n_pairs > 0
    _, s, flips = _run_open(mesh, ref, cfg, w_plan)
    assert s["planarity_max"] < 1e-3
    assert _healthy(s, flips), s


@pytest.mark.slow
@pytest.mark.parametrize("n,rotate", [(4, 0.0), (5, 0.0), (6, 0.0), (5, 30.0)])
def test_4612_without_the_hexagon_half_turn_on_the_mixed_surface(n, rotate):
    """The diagnosis of the (4,6,12) xfail above: the over-constraining pairs are the hexagons' own
    half-turn (a symmetry of the tile, not of the tiling, whose ring has no pairs). With the
    dodecagons' face symmetry alone (half-turn and ring) the run is planar and healthy on the mixed
    surface, at several base sizes and turned 30 degrees (measured 2026-12-17: planarity 4.4e-4 -
    7.1e-4, faces >= 0.20 - 0.30 of their area, the squares at the Eq. 9 floor 0.20, hexagons >= 0.42,
    closeness max <= 0.072). Not the test's configuration: see the xfail reason for what it costs."""
    mesh, ref = _mixed("hex", "4.6.12", n, rotate)
    hexagons = symmetry.configure(mesh, "face", tile_type="vertex-hexagon", **_OPEN)
    assert hexagons.n_pairs == 3 * hexagons.n_centers  # own corners only: no ring pair matches
    cfg = symmetry.configure(mesh, "face", tile_type="face-dodecagon", ring=True, **_OPEN)
    _, s, flips = _run_open(mesh, ref, cfg, 10.0)
    assert s["planarity_max"] < 1e-3
    assert _healthy(s, flips), s


@pytest.mark.slow
@pytest.mark.parametrize("kind,name,sym,tiles,w_plan,n,rotate", SEMI_REGULAR)
def test_semi_regular_patterns_with_symmetries_on_a_freeform_dome(
    kind, name, sym, tiles, w_plan, n, rotate
):
    """The same four runs on one positively curved freeform surface (the acceptance's "one freeform
    surface"), (4,6,12) included: there its planar dodecagons can stay convex. On the saddle side of
    the mixed surface above they cannot (a plane cuts a saddle in a hyperbola, not a closed curve), and
    the hexagons and squares between them give way. Measured here: planarity 6.9e-4 - 9.6e-4, no
    flips, faces >= 0.54 of their input area, closeness max <= 0.052. (The unregularized runs are
    healthy on this surface too: these patterns lift to nearly planar ones on a dome.)"""
    mesh, ref = _mixed(kind, name, n, rotate, h=_dome_height)
    cfgs = (
        [symmetry.configure(mesh, sym, tile_type=t, **_OPEN) for t in tiles]
        if tiles
        else [symmetry.configure(mesh, sym, **_OPEN)]
    )
    _, s, flips = _run_open(mesh, ref, symmetry.combine(cfgs), w_plan)
    assert s["planarity_max"] < 1e-3
    assert _healthy(s, flips), s


@pytest.mark.slow
def test_rhombille_with_edge_reflections_stays_mirror_symmetric():
    # Fig. 17 middle: (3,6,3,6)* with symmetries about edges (Eq. 6, affine). A flattened rhombus is
    # mirror symmetric too, so Eq. 9 keeps its positive margin; planarity weight 5 as the paper uses
    # for harder patterns.
    mesh, ref = _mixed("hex", "3.6.3.6*", 5)
    cfg = symmetry.configure(mesh, "edge", **_OPEN)
    res, s, flips = _run_open(mesh, ref, cfg, 5.0)
    assert s["planarity_max"] < 1e-3 and _healthy(s, flips), s
    assert symmetry.pair_defects(res.mesh, cfg, ref).max() < 0.05
    free, _, _ = _run_open(mesh, ref, None, 5.0)
    assert symmetry.pair_defects(free.mesh, cfg, ref).max() > 0.2


def _pair_set(cfg):
    return {
        (int(c), int(a), int(b))
        for c, (a, b) in zip(cfg.center_index[cfg.pair_center], np.sort(cfg.pairs, 1))
    }


def test_strip_decomposition_decides_the_face_symmetry_pairs():
    """Fig. 30: different decompositions of one (4,8,8) pattern give different pairs; the same one the same."""
    from polypat import strips
    from polypat.patterns import generate

    mesh = generate(lattice.planar("quad", 6, 6), "4.8.8")
    plain = symmetry.configure(mesh, "face", ring=False)
    assert plain.kinds == ["face"]  # no strips: the strip-free half-turn pairs only
    a, b = (strips.decompose(mesh, "straight", family=k) for k in (0, 1))
    ca, cb = (symmetry.configure(mesh, "face", strips=d, ring=False) for d in (a, b))
    assert ca.kinds == cb.kinds == ["face", "strip-mirror"]
    assert _pair_set(ca) != _pair_set(cb)
    assert _pair_set(ca) == _pair_set(symmetry.configure(mesh, "face", strips=a, ring=False))
    # the half-turn pairs do not depend on the strips
    assert _pair_set(ca.select("face")) == _pair_set(cb.select("face")) == _pair_set(plain)
    # each mirror pair is mirrored across its face's strip axis: on the flat lattice the defect is 0
    V, C = mesh.vertices, mesh.face_centroids
    for cfg, dec in ((ca, a), (cb, b)):
        m = cfg.select("strip-mirror")
        assert m.n_pairs > 0
        np.testing.assert_allclose(symmetry.pair_defects(mesh, m), 0.0, atol=1e-12)
        f = m.center_index[m.pair_center]
        pos, sid = dec.face_order, dec.face_strip
        for k in np.unique(f)[:20]:
            s = dec.strips[sid[k]]
            nbr = [s[p] for p in (pos[k] - 1, pos[k] + 1) if 0 <= p < len(s)]
            axis = C[nbr[0]] - C[k]
            d = V[m.pairs[f == k, 0]] - V[m.pairs[f == k, 1]]
            assert np.abs(d @ axis).max() < 1e-9  # pair differences orthogonal to the strip axis
    # the optimizer takes the combined configuration (axial + reflective with face centers)
    assert [t for t, _ in ca.energy_terms()] == ["symmetry-axial", "symmetry-reflective"]


def test_edited_usd_symmetry_is_checked_with_the_attribute_named(tmp_path):
    # another tool edits the PolypatSymmetryAPI arrays; out-of-range or mismatched values used to
    # end in IndexError / ValueError (exit 3) inside the energy terms
    from pxr import Sdf, Usd, Vt

    from polypat import optimize
    from polypat.errors import ConfigError
    from polypat.io import load, save
    from polypat.optimization import DEFAULT_TERMS

    mesh = lattice.planar("hex", 3, 3)
    save(tmp_path / "c.usda", symmetry.configure(mesh, "edge").attach(mesh))

    def edited(**values):
        stage = Usd.Stage.Open(str(tmp_path / "c.usda"))
        prim = next(p for p in stage.Traverse() if p.HasAPI("PolypatSymmetryAPI"))
        for attr, (type_name, value) in values.items():
            prim.CreateAttribute(
                "polypat:symmetry:" + attr, getattr(Sdf.ValueTypeNames, type_name)
            ).Set(value)
        stage.GetRootLayer().Export(str(tmp_path / "e.usda"))
        return load(tmp_path / "e.usda")

    cfg = symmetry.from_mesh(load(tmp_path / "c.usda"))
    pc = cfg.pair_center.astype(np.int32)
    pc[3] = 999
    with pytest.raises(
        ConfigError, match=r"polypat:symmetry:pairCenters\[3\] = 999 is not one of the "
    ):
        symmetry.from_mesh(edited(pairCenters=("IntArray", Vt.IntArray.FromNumpy(pc))))
    with pytest.raises(
        ConfigError,
        match=r"polypat:symmetry:kinds\[0\] = 'face' has face centers, but its "
        r"centers are edges",
    ):
        symmetry.from_mesh(edited(kinds=("TokenArray", Vt.TokenArray(["face"]))))
    with pytest.raises(
        ConfigError, match=r"polypat:symmetry:stripIds has 2 values, the mesh 9 faces"
    ):
        symmetry.from_mesh(edited(stripIds=("IntArray", Vt.IntArray([0, 1]))))
    # every pair deleted: a configuration that acts on nothing, not a crash of the reflective term
    empty = edited(pairs=("Int2Array", Vt.Vec2iArray()), pairCenters=("IntArray", Vt.IntArray()))
    none = symmetry.from_mesh(empty)
    assert none.n_pairs == 0 and none.n_centers == cfg.n_centers
    res = optimize(empty, mesh, iterations=1, terms=[*DEFAULT_TERMS, *none.energy_terms()])
    assert res.iterations == 1 and np.isfinite(res.metrics.planarity).all()


def test_suggest_lists_third_party_generators_next_to_the_analysis_table(fresh_registry):
    # before: while the section-3 table had entries for the pattern, installed generators were never listed
    import polypat
    from polypat import SymmetryDescriptor, hookimpl
    from polypat.registry import Registry, reset_registry

    class Diagonal:
        """Axial symmetry about each face, pairing two opposite corners."""

        element, energy = "face", "symmetry-axial"

        def centers(self, mesh, **options):
            return np.flatnonzero(mesh.face_counts == 6)

        def pairs(self, mesh, centers, *, ring=True):
            c = mesh.face_offsets[centers]
            return np.stack([mesh.face_indices[c], mesh.face_indices[c + 3]], 1), np.arange(
                len(centers)
            )

    class Plugin:
        @hookimpl
        def polypat_register_symmetries(self):
            return [
                SymmetryDescriptor(
                    name="diagonal", description="opposite corners", factory=Diagonal
                )
            ]

    mesh = polypat.generate(lattice.planar("hex", 3, 3), "6.6.6")
    builtin = symmetry.suggest(mesh)
    assert builtin and all(s["source"].startswith("section 3") for s in builtin)
    reg = Registry(autoload=False)
    reg.register(Plugin(), name="local", distribution="local-dist", version="1.0")
    reset_registry(reg)
    out = symmetry.suggest(mesh)
    assert out[: len(builtin)] == builtin
    assert out[len(builtin) :] == [
        {
            "kind": "diagonal",
            "element": "face",
            "energy": "symmetry-axial",
            "centers": mesh.n_faces,
            "coverage": 1.0,
            "pairs": mesh.n_faces,
            "source": "combinatorial; not analysed by section 3 (a third-party generator)",
            "note": "opposite corners",
        }
    ]


def test_cli_configure_names_a_kind_without_pairs_and_refuses_an_empty_configuration(
    tmp_path, capsys
):
    # (4,8,8) has only valence-3 vertices: 'vertex' found nothing, and configure wrote the empty
    # configuration with '0 centers, 0 pairs' for 'polypat optimize --symmetry file' to ignore
    import json

    import polypat
    from polypat.cli import main
    from polypat.patterns import generate

    src, out = tmp_path / "p.obj", tmp_path / "c.usda"
    polypat.save(src, generate(lattice.planar("quad", 4, 4), "4.8.8"))
    assert main(["symmetry", "configure", str(src), "--kind", "vertex", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert (
        "'vertex' finds no symmetric pairs" in err
        and "even-valence" in err
        and "not written" in err
    )
    assert not out.exists()
    assert (
        main(
            [
                "symmetry",
                "configure",
                str(src),
                "--kind",
                "face",
                "--kind",
                "vertex",
                "-o",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    res = capsys.readouterr()
    summary = json.loads(res.out)
    assert summary["kinds"]["face"]["pairs"] > 0 and summary["kinds"]["vertex"]["pairs"] == 0
    assert (
        len(summary["warnings"]) == 1
        and "'vertex' finds no symmetric pairs" in summary["warnings"][0]
    )
    assert "warning: symmetry kind 'vertex'" in res.err and out.exists()


def test_edge_proportion_keeps_3464_triangles_from_growing_at_the_hexagons_expense():
    """A (3,4,6,4) pattern with face symmetries on a saddle: a triangle is planar whatever its size,
    so without the edge-proportion term planarity shrinks the hexagons and grows the triangles
    (measured: median area 0.23x and 1.72x the input's); with it 0.38x and 1.07x. Both planar."""
    from _surfaces import expand, lifted
    from polypat.optimization import DEFAULT_TERMS, optimize

    assert "edge-proportion" in DEFAULT_TERMS
    m, ref = lifted(expand(lattice.planar("hex", 7, 7)), "negative", grid=60)
    # every even face with its ring (the face kind's default before it took the main tiles' own corners)
    every = symmetry.combine(
        [symmetry.configure(m, "face", tile_type=t, ring=True) for t in ("deg-6", "deg-4")]
    )
    terms = [(t, {}) for t in DEFAULT_TERMS] + every.energy_terms()
    ratio, warned = {}, {}
    for w in (0.0, None):
        res = optimize(m, ref, terms=terms, weights=None if w is None else {"edge-proportion": w})
        assert res.metrics.summary["planarity_max"] < 1e-3 and res.metrics.summary["n_flipped"] == 0
        a = res.mesh.face_areas / m.face_areas
        ratio[w] = np.median(a[m.face_counts == 6]) / np.median(a[m.face_counts == 3])
        warned[w] = any("proportions changed" in x for x in res.warnings)
    assert ratio[0.0] < 0.2 and warned[0.0]
    assert ratio[None] > 0.3

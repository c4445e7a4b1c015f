"""Known answers of the symmetry defects (polypat.metrics) and of the symmetry energy residuals, and
the defaults of face and vertex symmetry, end to end on triangle-mesh surfaces."""

from __future__ import annotations

import numpy as np
import pytest

import polypat
from polypat import PolyMesh, lattice, metrics, symmetry
from polypat.optimization import DEFAULT_TERMS, Frame, Problem
from polypat.registry import get_registry

H = 0.1


def _hexagon(r=1.0):
    t = np.arange(6) * np.pi / 3
    return PolyMesh(np.c_[r * np.cos(t), r * np.sin(t), np.zeros(6)], [list(range(6))])


def _quad_star():
    """Four unit squares around vertex 4 (a 3 x 3 grid of vertices in z = 0)."""
    return lattice.planar("quad", 2, 2)


def test_central_defect_of_a_regular_hexagon_and_of_one_corner_moved():
    hexagon = _hexagon()
    assert metrics.central_defect(hexagon, normalize=False)[0] < 1e-15
    V = hexagon.vertices.copy()
    V[0] += [
        H,
        0,
        0,
    ]  # radially, in its plane: pair (0, 3)'s midpoint moves H/2, the barycenter H/6
    d = metrics.central_defect(hexagon, V, normalize=False)[0]
    assert d == pytest.approx(H / 3, rel=1e-12)
    mean_edge = hexagon.with_vertices(V).edge_lengths.mean()
    assert metrics.central_defect(hexagon, V)[0] == pytest.approx(H / 3 / mean_edge, rel=1e-12)
    # the summary entry of polypat metrics is the mean over the hexagons
    s = metrics.compute(hexagon.with_vertices(V)).summary
    assert s["symmetry_hexagon_mean"] == pytest.approx(H / 3 / mean_edge, rel=1e-12)
    # odd faces and, with degree=, faces of other degrees have none
    tri = PolyMesh(np.eye(3), [[0, 1, 2]])
    assert np.isnan(metrics.central_defect(tri)[0])
    assert np.isnan(metrics.central_defect(hexagon, degree=4)[0])


@pytest.mark.parametrize(
    "move,expected",
    [
        ((0.0, 0.0, 0.0), 0.0),
        ((H, 0.0, 0.0), H / 2),
        ((0.0, H, 0.0), H / 2),
        ((0.0, 0.0, H), H / 2),
    ],
)
def test_vertex_defect_is_half_the_move_of_one_neighbour(move, expected):
    star = _quad_star()
    center = int(np.flatnonzero(~star.boundary_vertex_mask)[0])
    nb = int(star.edges[np.any(star.edges == center, axis=1)][0].sum() - center)
    V = star.vertices.copy()
    V[nb] += (
        move  # along the surface (x, y) or along its normal (z): the half-turn misses v_j by |move|
    )
    up = np.tile([0.0, 0.0, 1.0], (star.n_vertices, 1))  # the surface normal (z = 0)
    d = metrics.vertex_defect(star, V, up, normalize=False)
    assert d[center] == pytest.approx(expected, abs=1e-15)
    assert np.isnan(d[star.boundary_vertex_mask]).all()
    if move[2] == 0:  # the mesh's own vertex normal (the default axis) is the same here
        assert metrics.vertex_defect(star, V, normalize=False)[center] == pytest.approx(
            expected, abs=1e-15
        )


def test_edge_midpoint_defect_of_two_squares():
    two = lattice.planar("quad", 2, 1)
    inner = np.flatnonzero(two.edge_face_count == 2)
    assert len(inner) == 1
    far = int(np.flatnonzero(two.vertices[:, 0] == two.vertices[:, 0].max())[0])
    assert metrics.edge_midpoint_defect(two, normalize=False)[inner[0]] < 1e-15
    V = two.vertices.copy()
    V[far] += [0, H, 0]
    d = metrics.edge_midpoint_defect(two, V, normalize=False)
    assert d[inner[0]] == pytest.approx(H / 2, rel=1e-12)
    assert np.isnan(np.delete(d, inner)).all()


def test_half_turn_residual_known_answers():
    V = np.array([[1.0, 0, 0], [-1.0, 0, 0], [-1.0, H, 0], [-1.0, 0, H]])
    c, n = np.zeros((3, 3)), np.tile([0, 0, 1.0], (3, 1))
    r = metrics.half_turn_residual(V, [[0, 1], [0, 2], [0, 3]], c, n)
    np.testing.assert_allclose(r, [0.0, H / 2, H / 2], atol=1e-15)
    # without normals: the point reflection in c (the midpoint's distance from it)
    np.testing.assert_allclose(metrics.half_turn_residual(V, [[0, 3]], c[:1]), [H / 2], atol=1e-15)


def _term(mesh, cfg, plane=False):
    """The configuration's energy term on ``mesh`` (with ``plane``: the reference z = 0, whose
    normal is the axis), its problem and the start vector."""
    ((name, opts),) = cfg.energy_terms(anchor=False)
    frame = Frame.for_mesh(mesh)
    ref = None
    if plane:
        from polypat.reference import ReferenceSurface

        P = np.array([[-9.0, -9, 0], [9, -9, 0], [9, 9, 0], [-9, 9, 0]])
        ref = ReferenceSurface((frame.to_normalized(P), np.array([[0, 1, 2], [0, 2, 3]])))
    problem = Problem(mesh, ref, frame)
    term = get_registry().get("energy", name).factory(problem, **opts)
    problem.add_term(term, 1.0)
    problem.setup()
    x = problem.initial_x()
    term.update(problem, x)
    return term, problem, x


@pytest.mark.parametrize("euclidean", [True, False])
def test_axial_residuals_vanish_for_symmetric_pairs_and_give_the_displacement(euclidean):
    """Vertex symmetry (Eq. 5, Euclidean or affine) about the middle vertex of four squares: 0 for
    the symmetric star; a neighbour moved by h along the surface shows as the midpoint's h/2, along
    the normal as the direction residual h (normalized frame: / the mean edge)."""
    star = _quad_star()
    cfg = symmetry.configure(star, "vertex", ring=False, euclidean=euclidean)
    assert cfg.n_pairs == 2
    term, problem, x = _term(star, cfg, plane=True)
    (r_mid, _), (r_dir, _), (r_gauge, _) = term.residuals(x)
    assert max(np.abs(r_mid).max(), np.abs(r_dir).max(), np.abs(r_gauge).max()) < 1e-12
    i = int(cfg.pairs[0, 1])
    for move, want_mid, want_dir in (((H, 0, 0), (H / 2, 0, 0), 0.0), ((0, 0, H), (0, 0, 0), H)):
        V = star.vertices.copy()
        V[i] += move
        term, problem, x = _term(star.with_vertices(V), cfg, plane=True)
        s = problem.frame.scale
        (r_mid, _), (r_dir, _), _ = term.residuals(x)
        np.testing.assert_allclose(r_mid.reshape(-1, 3)[0], np.asarray(want_mid) / s, atol=1e-12)
        np.testing.assert_allclose(np.abs(r_dir[0]), want_dir / s, atol=1e-12)
        assert (
            np.abs(r_mid.reshape(-1, 3)[1]).max() < 1e-12 and abs(r_dir[1]) < 1e-12
        )  # the other pair


def test_face_residuals_are_the_central_defect():
    """A face's own pairs (Eq. 5 without an axis): the midpoint residual is (v_i + v_j)/2 - c, whose
    largest norm is the central defect (0 for the regular hexagon, h/3 with one corner moved by h)."""
    hexagon = _hexagon()
    cfg = symmetry.configure(hexagon, "face")
    assert cfg.n_pairs == 3
    term, problem, x = _term(hexagon, cfg)
    assert np.abs(term.residuals(x)[0][0]).max() < 1e-12
    V = hexagon.vertices.copy()
    V[0] += [H, 0, 0]
    moved = hexagon.with_vertices(V)
    term, problem, x = _term(moved, cfg)
    r = term.residuals(x)[0][0].reshape(-1, 3) * problem.frame.scale
    assert np.linalg.norm(r, axis=1).max() == pytest.approx(
        metrics.central_defect(moved, normalize=False)[0]
    )
    assert np.linalg.norm(r, axis=1).max() == pytest.approx(H / 3)


def test_face_symmetry_defaults_to_the_main_tiles_own_corners():
    """(3,4,6,4): the hexagons, not the squares, and only their own corners (``ring`` off)."""
    base = lattice.planar("hex", 4, 4)
    pattern = polypat.generate(base, "3.4.6.4")
    cfg = symmetry.configure(pattern, "face")
    assert set(pattern.face_counts[cfg.center_index]) == {6}
    assert cfg.n_pairs == 3 * cfg.n_centers
    assert symmetry.configure(pattern, "face", ring=True).n_pairs > cfg.n_pairs
    quads = pattern.face_counts == 4
    assert symmetry.configure(pattern, "face", tile_type="edge-quad").n_centers == int(quads.sum())


def test_face_symmetry_with_the_defaults_halves_the_hexagons_defect():
    """End to end on a triangle mesh: base -> (3,4,6,4) -> optimize with and without face symmetry.

    The hexagons' central defect with face symmetry is at most half that without and no more than
    the input's, and the run is planar, healthy and close to the surface.
    """
    pytest.importorskip("pyinstantmeshes")
    roof = polypat.surface("roof").mesh(
        resolution=50
    )  # open, mixed curvature: two domes and a saddle
    ref = PolyMesh(roof.vertices, roof.faces)
    base = polypat.make_base(ref, "hex", faces=60)
    pattern = polypat.generate(base, "3.4.6.4", reference=ref)
    key = "symmetry_hexagon_mean"
    d0 = metrics.compute(pattern, ref).summary[key]
    plain = polypat.optimize(pattern, ref)
    terms = list(DEFAULT_TERMS) + symmetry.configure(pattern, "face").energy_terms()
    sym = polypat.optimize(pattern, ref, terms=terms)
    s = sym.metrics.summary
    d_none, d_sym = plain.metrics.summary[key], s[key]
    assert d_sym <= 0.5 * d_none and d_sym <= d0, (d0, d_none, d_sym)
    assert s["planarity_max"] < 1e-3 and s["min_edge_ratio"] >= 0.3 and s["n_flipped"] == 0
    assert s["closeness_max"] <= 0.05
    # symmetric hexagons are cheaper when small: this coarse pattern (270 vertices) keeps 0.78 of its
    # area (0.91 without symmetry; 0.93-0.96 with and without at 1-1.5k vertices, bench_symmetry.py)
    assert sym.mesh.face_areas.sum() >= 0.7 * pattern.face_areas.sum()


def test_vertex_symmetry_defaults_are_euclidean_and_anchored_on_open_patterns():
    """``configure(mesh, "vertex")``: Euclidean; anchored (OPEN_ANCHOR) on a pattern with a boundary,
    not on a closed one; the tangential kind keeps the affine form; explicit arguments win."""
    open_ = polypat.generate(lattice.planar("hex", 4, 4), "3.6.3.6")
    cfg = symmetry.configure(open_, "vertex")
    assert cfg.euclidean and cfg.anchor == symmetry.OPEN_ANCHOR
    assert cfg.energy_terms()[-1] == ("tangential-anchor", symmetry.OPEN_ANCHOR)
    plain = symmetry.configure(open_, "vertex", euclidean=False, anchor=False)
    assert not plain.euclidean and plain.anchor is None
    assert [n for n, _ in plain.energy_terms()] == ["symmetry-axial"]
    tangential = symmetry.configure(open_, "tangential-vertex")
    assert not tangential.euclidean and tangential.anchor is None
    torus = polypat.surface("torus").mesh(resolution=24)  # closed: valence-6 vertices everywhere
    assert not torus.boundary_edge_mask.any()
    closed = symmetry.configure(PolyMesh(torus.vertices, torus.faces), "vertex")
    assert closed.n_pairs and closed.euclidean and closed.anchor is None


def test_vertex_symmetry_with_the_defaults_on_a_triangle_mesh_surface():
    """End to end: base -> (3,6,3,6) -> optimize with and without vertex symmetry (defaults). The
    vertex defect with symmetry is at most half that without, the run planar, healthy, close and
    keeping its area (the affine form without the anchor let the pattern shrink)."""
    pytest.importorskip("pyinstantmeshes")
    roof = polypat.surface("roof").mesh(resolution=50)
    ref = PolyMesh(roof.vertices, roof.faces)
    base = polypat.make_base(ref, "hex", faces=60)
    pattern = polypat.generate(base, "3.6.3.6", reference=ref)
    key = "symmetry_vertex_mean"
    plain = polypat.optimize(pattern, ref)
    terms = list(DEFAULT_TERMS) + symmetry.configure(pattern, "vertex").energy_terms()
    sym = polypat.optimize(pattern, ref, terms=terms)
    s = sym.metrics.summary
    d_none, d_sym = plain.metrics.summary[key], s[key]
    assert d_sym <= 0.5 * d_none, (d_none, d_sym)
    assert s["planarity_max"] < 1e-3 and s["min_edge_ratio"] >= 0.3 and s["n_flipped"] == 0
    assert s["closeness_max"] <= 0.05
    assert sym.mesh.face_areas.sum() >= 0.9 * pattern.face_areas.sum()

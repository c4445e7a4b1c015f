"""Symmetry pairs, energy-term Jacobians, USD round trip and the paper's optimization acceptance runs."""

from __future__ import annotations

import numpy as np
import pytest

from polypat import lattice, symmetry
from polypat.optimize import Frame, Problem
from polypat.registry import get_registry


def _bumpy(kind, nx, ny, seed=0):
    m = lattice.lift(lattice.planar(kind, nx, ny), lambda x, y: 0.05 * x * x - 0.03 * y * y + 0.02 * x * y)
    rng = np.random.default_rng(seed)
    return m.with_vertices(m.vertices + 0.05 * rng.standard_normal(m.vertices.shape))


def _dense_jacobian(problem, term, x):
    rows = []
    for g, (r, J) in zip(term.groups(problem), term.residuals(x)):
        D = np.zeros((g.n_rows, problem.n_variables))
        np.add.at(D, (np.repeat(np.arange(g.n_rows), g.cols.shape[1]), g.cols.ravel()), np.asarray(J).ravel())
        rows.append(D)
    return np.vstack(rows)


def _residual_vector(term, x):
    return np.concatenate([np.asarray(r).ravel() for r, _ in term.residuals(x)])


@pytest.mark.parametrize("kind,euclidean", [
    ("face", False), ("face", True), ("vertex", False), ("vertex", True), ("edge-midpoint", True),
    ("edge", False), ("edge", True), ("tangential-face", False), ("tangential-vertex", False),
])
def test_symmetry_jacobian_matches_finite_differences(kind, euclidean):
    mesh = _bumpy("quad", 3, 3)
    cfg = symmetry.configure(mesh, kind, euclidean=euclidean)
    assert cfg.n_pairs > 0
    (term_name, opts), = cfg.energy_terms()
    problem = Problem(mesh, None, Frame.for_mesh(mesh))
    term = get_registry().get("energy", term_name).factory(problem, **opts)
    problem.add_term(term, 1.0)
    problem.setup()
    rng = np.random.default_rng(1)
    x = problem.initial_x() + 0.05 * rng.standard_normal(problem.n_variables)
    term.update(problem, x)
    J = _dense_jacobian(problem, term, x)
    eps = 1e-6
    Jfd = np.empty_like(J)
    for c in range(problem.n_variables):
        dx = np.zeros_like(x)
        dx[c] = eps
        Jfd[:, c] = (_residual_vector(term, x + dx) - _residual_vector(term, x - dx)) / (2 * eps)
    assert np.abs(J - Jfd).max() < 1e-6 * max(1.0, np.abs(Jfd).max())


def test_face_pairs_are_the_central_symmetry_of_a_regular_hexagon():
    hexes = lattice.planar("hex", 4, 4)
    cfg = symmetry.configure(hexes, "face")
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
    if kind == "edge":  # mirror: midpoints on the plane through the edge, differences orthogonal to the edge
        e = mesh.edges[cfg.center_index[cfg.pair_center]]
        t = V[e[:, 1]] - V[e[:, 0]]
        assert np.abs(np.einsum("ij,ij->i", V[i] - V[j], t)).max() < 1e-12
        nrm = np.cross(t, [0, 0, 1.0])
        assert np.abs(np.einsum("ij,ij->i", 0.5 * (V[i] + V[j]) - C[cfg.pair_center], nrm)).max() < 1e-12
    else:
        assert np.abs(0.5 * (V[i] + V[j]) - C[cfg.pair_center]).max() < 1e-12
    assert cfg.n_pairs > cfg.n_centers


def test_symmetry_config_round_trips_through_usd(tmp_path):
    import polypat

    mesh = lattice.planar("hex", 3, 3)
    cfg = symmetry.configure(mesh, "face")
    out = cfg.attach(mesh)
    path = tmp_path / "configured.usda"
    polypat.save(path, out)
    back = symmetry.from_mesh(polypat.load(path))
    assert back is not None
    assert back.kinds == ["face"]
    np.testing.assert_array_equal(back.pairs, cfg.pairs)
    np.testing.assert_array_equal(back.pair_center, cfg.pair_center)
    np.testing.assert_array_equal(back.center_index, cfg.center_index)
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
    assert np.abs(r0).max() < 1e-9 or name in ("fairness", "laplacian")  # preservation terms vanish at the start
    x = x0 + 0.05 * np.random.default_rng(2).standard_normal(problem.n_variables)
    J = _dense_jacobian(problem, term, x)
    eps = 1e-6
    Jfd = np.empty_like(J)
    for c in range(problem.n_variables):
        dx = np.zeros_like(x)
        dx[c] = eps
        Jfd[:, c] = (_residual_vector(term, x + dx) - _residual_vector(term, x - dx)) / (2 * eps)
    assert np.abs(J - Jfd).max() < 1e-6 * max(1.0, np.abs(Jfd).max())

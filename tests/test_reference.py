"""ReferenceSurface: exact closest points, the warm-started fast path, normals, inputs."""

import numpy as np
import pytest

from _surfaces import height_grid
from polypat import MeshError, PolyMesh, lattice
from polypat.reference import ReferenceSurface


def _brute_force(V, F, P):
    """Closest points by sampling-free exact point-triangle distance over all triangles (small meshes)."""
    import igl

    d, i, c = igl.point_mesh_squared_distance(P, V, F)
    return np.sqrt(d), c


def test_exact_matches_brute_force_and_foot_is_on_the_face():
    V, F = height_grid(lambda x, y: 0.3 * (x * x - y * y), 1.0, 15)
    ref = ReferenceSurface((V, F))
    P = np.random.default_rng(0).uniform(-1.2, 1.2, (300, 3))
    hit = ref.closest(P)
    d, C = _brute_force(V, F, P)
    assert np.allclose(hit.distances, d, atol=1e-12)
    assert np.allclose(hit.points, C, atol=1e-12)
    # barycentric coordinates reproduce the foot point on the reported triangle
    T = V[F[hit.faces]]
    assert np.allclose(np.einsum("nk,nkj->nj", hit.barycentric, T), hit.points, atol=1e-10)
    assert np.allclose(np.linalg.norm(hit.normals, axis=1), 1.0)
    assert hit.exact.all() and hit.stats["aabb"] == 300


def test_repeated_exact_queries_are_answered_again_as_independent_copies():
    V, F = height_grid(lambda x, y: 0.3 * (x * x - y * y), 1.0, 15)
    ref = ReferenceSurface((V, F))
    P = np.random.default_rng(1).uniform(-1.2, 1.2, (50, 3))
    first = ref.closest(P, exact=True)
    keep = first.points.copy()
    first.points[:] = 0.0  # a caller scribbling on its result must not change later answers
    again = ref.closest(P.copy())  # no hint: every point exact, the same points
    assert np.array_equal(again.points, keep) and again is not first
    d, C = _brute_force(V, F, P)
    assert np.allclose(again.distances, d, atol=1e-12)
    moved = ref.closest(P + 1e-3, exact=True)  # other points: a new answer
    assert not np.array_equal(moved.points, keep)
    assert np.allclose(moved.distances, _brute_force(V, F, P + 1e-3)[0], atol=1e-12)


def test_plane_closest_point_is_orthogonal_projection():
    ref = ReferenceSurface(lattice.planar("tri", 8, 8))
    P = np.array([[0.3, -0.2, 0.7], [1.1, 0.4, -2.0]])
    hit = ref.closest(P)
    assert np.allclose(hit.points, P * [1, 1, 0])
    assert np.allclose(hit.distances, [0.7, 2.0])
    assert np.allclose(np.abs(hit.normals[:, 2]), 1.0)


def test_fast_path_agrees_with_exact_on_small_moves():
    V, F = height_grid(lambda x, y: 0.2 * (x * x + 0.5 * y * y), 2.0, 60)
    ref = ReferenceSurface((V, F))
    rng = np.random.default_rng(1)
    P = rng.uniform(-1.5, 1.5, (2000, 3))
    P[:, 2] = 0.2 * (P[:, 0] ** 2 + 0.5 * P[:, 1] ** 2) + rng.normal(0, 0.02, 2000)
    hint = ref.closest(P)
    moved = P + rng.normal(0, 0.003, P.shape)
    report = ref.validate_fast_path(moved, hint)
    assert (
        report["previous_face"] + report["ray"] > 0.8 * report["n"]
    )  # the fast path does the work
    # On the concave side a point projects into two neighbouring triangles; the fast path keeps the
    # previous one, a local minimum a hair farther than the global one (measured ~4e-6 here).
    h = 4.0 / 59  # grid spacing
    assert report["max_distance_excess"] < 1e-3 * h
    assert report["max_point_error"] < 0.1 * h
    fast = ref.closest(moved, hint=hint)
    assert not fast.exact.all()


def test_fast_path_falls_back_when_points_jump():
    V, F = height_grid(lambda x, y: 0.0 * x, 1.0, 11)
    ref = ReferenceSurface((V, F))
    P = np.array([[0.0, 0.0, 0.1], [0.5, 0.5, 0.1]])
    hint = ref.closest(P)
    far = P[::-1].copy()  # each point jumps to the other's place
    hit = ref.closest(far, hint=hint)
    ex = ref.closest(far, exact=True)
    assert np.allclose(hit.points, ex.points)
    assert hit.stats["aabb"] == 2


def test_inputs_and_errors():
    m = lattice.planar("quad", 3, 3)  # quads are triangulated
    r1 = ReferenceSurface(m)
    assert r1.n_triangles == 18
    r2 = ReferenceSurface(m.to_trimesh())
    assert r2.n_triangles == 18
    with pytest.raises(MeshError):
        ReferenceSurface((np.zeros((3, 3)), np.array([[0, 1, 2]])))  # degenerate only
    with pytest.raises(MeshError):
        ReferenceSurface((np.array([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]]), np.array([[0, 1, 2]])))
    with pytest.raises(MeshError):
        ReferenceSurface("not a mesh")
    assert isinstance(PolyMesh, type)

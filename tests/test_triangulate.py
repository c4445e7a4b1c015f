"""PolyMesh.triangulate(method="ear"): non-convex faces are cut into triangles inside them."""

from __future__ import annotations

import numpy as np
import pytest

from polypat import PolyMesh, lattice
from polypat.errors import MeshError

# L-shaped hexagon (area 3), listed from (2, 1) so that the fan from the first corner
# leaves the polygon (its diagonal (2, 1) -> (1, 2) passes through (1.5, 1.5), outside).
L_HEX = np.array([[2, 1], [1, 1], [1, 2], [0, 2], [0, 0], [2, 0]], dtype=float)


def star(n_tips=5, r_out=1.0, r_in=0.4) -> np.ndarray:
    ang = np.pi / 2 + np.arange(2 * n_tips) * np.pi / n_tips
    r = np.where(np.arange(2 * n_tips) % 2 == 0, r_out, r_in)
    return np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)


def shoelace(p: np.ndarray) -> float:
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]))


def inside(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test (points strictly inside or outside, not on edges)."""
    x, y = pts[:, 0:1], pts[:, 1:2]
    a, b = poly, np.roll(poly, -1, axis=0)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (np.sum(crosses & (x < xi), axis=1) % 2) == 1


def frame(seed=0):
    """A random rotation and offset: the polygon lies in a tilted plane in space."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q, rng.normal(size=3)


def check_inside(poly2d: np.ndarray, tri: np.ndarray):
    """n - 2 triangles, all with the polygon's orientation, areas summing to the polygon's
    area, and sample points of every triangle inside the polygon."""
    assert len(tri) == len(poly2d) - 2
    A = poly2d[tri]  # (T, 3, 2)
    signed = 0.5 * (
        (A[:, 1, 0] - A[:, 0, 0]) * (A[:, 2, 1] - A[:, 0, 1])
        - (A[:, 1, 1] - A[:, 0, 1]) * (A[:, 2, 0] - A[:, 0, 0])
    )
    area = shoelace(poly2d)
    assert np.all(signed * np.sign(area) > 0)
    assert signed.sum() == pytest.approx(area, rel=1e-12)
    bary = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4]], dtype=float)
    bary /= bary.sum(axis=1, keepdims=True)
    samples = np.einsum("sk,tkd->tsd", bary, A).reshape(-1, 2)
    assert inside(poly2d, samples).all()


@pytest.mark.parametrize("name,poly", [("L-hexagon", L_HEX), ("star decagon", star())])
@pytest.mark.parametrize("reverse", [False, True])
def test_ear_triangles_cover_exactly_the_polygon(name, poly, reverse):
    Q, t = frame(len(poly))
    for shift in range(len(poly)):  # every corner as the face's first corner
        p2 = np.roll(poly, -shift, axis=0)[:: -1 if reverse else 1]
        V = np.c_[p2, np.zeros(len(p2))] @ Q.T + t
        mesh = PolyMesh(V, [list(range(len(p2)))])
        tri, tface = mesh.triangulate(method="ear")
        assert tri.dtype == np.int64 and np.all(tface == 0)
        check_inside(p2, tri)
        # same winding as the face: triangle normals agree with the face normal
        n = np.cross(V[tri[:, 1]] - V[tri[:, 0]], V[tri[:, 2]] - V[tri[:, 0]])
        assert np.all(n @ mesh.face_normals[0] > 0)


def test_fan_of_these_polygons_leaves_them():
    """The test polygons really need ear clipping: the fan covers area outside them."""
    for poly in (L_HEX, star()):
        tri, _ = PolyMesh(np.c_[poly, np.zeros(len(poly))], [list(range(len(poly)))]).triangulate()
        A = poly[tri]
        centroids = A.mean(axis=1)
        assert not inside(poly, centroids).all()


def test_slightly_non_planar_face_and_mixed_mesh():
    # a star lifted a little out of its plane still clips in its best-fit plane
    p = star(6, 1.0, 0.5)
    z = 0.02 * np.cos(3 * np.arange(len(p)))
    # plus a convex quad and a triangle that keep their fan triangles
    V = np.r_[
        np.c_[p, z], [[3, 0, 0], [4, 0, 0], [4, 1, 0], [3, 1, 0], [5, 0, 0], [6, 0, 0], [5, 1, 0]]
    ]
    n = len(p)
    faces = [[n, n + 1, n + 2, n + 3], list(range(n)), [n + 4, n + 5, n + 6]]
    mesh = PolyMesh(V, faces)
    fan, fan_face = mesh.triangulate()
    ear, ear_face = mesh.triangulate(method="ear")
    assert np.array_equal(fan_face, ear_face)
    assert np.array_equal(ear_face, [0, 0] + [1] * (n - 2) + [2])
    keep = ear_face != 1
    assert np.array_equal(ear[keep], fan[keep])
    local = {v: i for i, v in enumerate(faces[1])}
    check_inside(p, np.vectorize(local.get)(ear[~keep]))


def test_convex_meshes_unchanged_and_bad_method():
    for kind in ("tri", "quad", "hex"):
        mesh = lattice.lift(lattice.planar(kind, 4, 3), lambda x, y: 0.1 * x * y)
        a, fa = mesh.triangulate()
        b, fb = mesh.triangulate(method="ear")
        assert np.array_equal(a, b) and np.array_equal(fa, fb)
    with pytest.raises(MeshError, match="choose fan or ear"):
        lattice.planar("quad", 2, 2).triangulate(method="delaunay")

"""Metrics: exact values on small meshes, and the metrics CLI."""

import json

import numpy as np
import pytest

from polypat import PolyMesh, lattice
from polypat.metrics import compute, corner_areas, planarity, polygon_crossings, symmetry_defect


def test_regular_lattices_are_perfect():
    for kind in ("tri", "quad", "hex"):
        s = compute(lattice.planar(kind, 3, 3), face_intersections=True).summary
        assert s["planarity_max"] < 1e-14
        assert abs(s["min_edge_ratio"] - 1) < 1e-12 and abs(s["max_edge_ratio"] - 1) < 1e-12
        assert s["n_flipped"] == 0 and s["n_self_intersecting"] == 0


def test_planarity_of_a_lifted_quad_is_known():
    # saddle quad: corners at heights +h, -h, +h, -h; by symmetry the PCA plane is z = 0
    h = 0.2
    m = PolyMesh([[0, 0, h], [1, 0, -h], [1, 1, h], [0, 1, -h]], [[0, 1, 2, 3]])
    assert np.isclose(planarity(m, normalize=False)[0], h, rtol=1e-12)
    assert np.isclose(planarity(m)[0], h / m.mean_edge_length, rtol=1e-12)
    # one lifted corner: compare with an independent SVD plane fit
    m = PolyMesh([[0, 0, 0], [1, 0, 0], [1, 1, h], [0, 1, 0]], [[0, 1, 2, 3]])
    D = m.vertices - m.vertices.mean(axis=0)
    n = np.linalg.svd(D)[2][-1]
    assert np.isclose(planarity(m, normalize=False)[0], np.abs(D @ n).max(), rtol=1e-12)


def test_closeness_and_scale_invariance():
    m = lattice.planar("quad", 3, 3)
    ref = lattice.planar("tri", 6, 6)
    up = m.with_vertices(m.vertices + [0, 0, 0.25])
    s = compute(up, ref).summary
    assert np.isclose(s["closeness_max"], 0.25) and np.isclose(s["closeness_mean"], 0.25)
    k = 7.0
    s2 = compute(up.with_vertices(up.vertices * k), ref.with_vertices(ref.vertices * k)).summary
    for key in ("closeness_max", "planarity_max", "min_edge_ratio"):
        assert np.isclose(s[key], s2[key])


def test_flips_against_reference_and_initial():
    m = lattice.planar("quad", 3, 3)
    ref = lattice.planar("tri", 6, 6)
    f = m.flipped([4])  # reverse one face
    met = compute(f, ref)
    assert met.flipped.tolist() == [i == 4 for i in range(9)]
    whole = compute(m.flipped(), ref)  # consistently reversed: not flipped
    assert whole.summary["n_flipped"] == 0
    assert compute(m.flipped(), initial=m).summary["n_flipped"] == 9


def test_folded_face_is_self_intersecting_and_corner_areas():
    # a bow-tie quad: its corner triangles change sign
    bow = PolyMesh([[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    assert compute(bow).self_intersecting[0]
    sq = lattice.planar("quad", 1, 1)
    assert np.allclose(corner_areas(sq), 0.25)
    # crossing faces that share no vertex
    q = PolyMesh(
        [
            [0, 0, 0],
            [1, 0, 0],
            [1, 1, 0],
            [0, 1, 0],
            [0.5, 0.5, -0.5],
            [0.5, 0.5, 0.5],
            [0.5, 1.5, 0.5],
            [0.5, 1.5, -0.5],
        ],
        [[0, 1, 2, 3], [4, 5, 6, 7]],
    )
    assert (
        compute(q).summary["n_self_intersecting"] == 0
        and "n_crossing_other_faces" not in compute(q).summary
    )
    both = compute(q, face_intersections=True)
    assert (
        both.self_intersecting.tolist() == [True, True]
        and both.summary["n_crossing_other_faces"] == 2
    )


def test_simple_but_not_star_shaped_faces_are_not_self_intersecting():
    # an L-shaped hexagon is simple, but its barycenter lies outside the reflex corner's
    # kernel, so Eq. 9's barycenter test cannot certify it; a bow-tie hexagon crosses itself
    L = [[0, 0, 0], [4, 0, 0], [4, 1, 0], [1, 1, 0], [1, 4, 0], [0, 4, 0]]
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    hexagon = np.c_[np.cos(t), np.sin(t), np.zeros(6)] + [10, 0, 0]
    bow6 = hexagon[[0, 2, 1, 3, 4, 5]].tolist()  # two corners swapped: edges 0-1 and 2-3 cross
    m = PolyMesh(np.array(L + bow6, float), [list(range(6)), list(range(6, 12))])
    ca = corner_areas(m)
    assert (ca[:6] <= 0).any()  # not star-shaped about the barycenter
    M = compute(m)
    assert M.self_intersecting.tolist() == [False, True]
    assert M.summary["n_not_star_shaped"] == 2 and M.summary["n_self_intersecting"] == 1
    # which faces, per face (a fabricator looks them up; only the count was reported)
    assert M.to_dict(arrays=True)["per_face"]["not_star_shaped"] == [True, True]
    assert polygon_crossings(m).tolist() == [False, True]
    assert polygon_crossings(m, faces=[0]).tolist() == [False, False]  # only the faces asked for
    assert polygon_crossings(m, faces=np.array([False, True])).tolist() == [False, True]
    # the same faces tilted out of the xy-plane: the test works in each face's own plane
    R = np.array([[1, 0, 0], [0, np.cos(1.0), -np.sin(1.0)], [0, np.sin(1.0), np.cos(1.0)]])
    assert polygon_crossings(m.with_vertices(m.vertices @ R.T)).tolist() == [False, True]
    # variable centers: the L-hexagon is star-shaped about a point near its reflex corner
    C = np.array([[0.5, 0.5, 0.0], [1.0, 1.0, 0.0]])
    assert (corner_areas(m, centers=C)[:6] > 0).all()


def test_symmetry_defect():
    hexes = lattice.planar("hex", 2, 2)
    assert np.nanmax(symmetry_defect(hexes)) < 1e-12
    V = hexes.vertices.copy()
    f0 = hexes.face(0)
    V[f0[0]] += [0.1, 0, 0]
    d = symmetry_defect(hexes.with_vertices(V), normalize=False)
    assert np.isclose(d[0], 0.1 * (1 - 2 / 6))  # |dv0 - 2 dc| with dc = dv0 / 6
    tri = symmetry_defect(lattice.planar("tri", 1, 1))
    assert np.all(np.isnan(tri))


def test_metrics_cli(tmp_path, capsys):
    from polypat import save
    from polypat.cli import main

    p = tmp_path / "hex.obj"
    r = tmp_path / "ref.obj"
    save(p, lattice.planar("hex", 2, 2))
    save(r, lattice.planar("tri", 8, 8))
    assert main(["metrics", str(p), "--reference", str(r), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["planarity_max"] < 1e-12 and d["n_faces"] == 4 and d["closeness_max"] < 1e-12
    assert main(["metrics", str(p)]) == 0
    assert "planarity" in capsys.readouterr().out
    assert main(["metrics", str(tmp_path / "missing.obj")]) == 2
    assert "polypat: error:" in capsys.readouterr().err


def test_smallest_eigenvectors_match_eigh_including_degenerate_covariances():
    from polypat.vectors import smallest_eigenvectors

    rng = np.random.default_rng(8)
    P = rng.normal(size=(300, 6, 3)) * [1.0, 0.7, 1e-4]  # nearly planar faces
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    ang = np.arange(6) * np.pi / 3  # exactly planar regular
    hexagon = np.c_[np.cos(ang), np.sin(ang), np.zeros(6)] @ R.T  # hexagon: lambda_1 = lambda_2
    line = np.outer(np.arange(6.0), [1.0, 2.0, 3.0])  # collinear: ill-defined
    P = np.concatenate(
        [
            P * 1e-3,
            P * 1e3,
            hexagon[None] + rng.normal(size=(20, 1, 3)),
            line[None],
            np.zeros((1, 6, 3)),
        ]
    )
    D = P - P.mean(axis=1, keepdims=True)
    C = np.einsum("mki,mkj->mij", D, D)
    v = smallest_eigenvectors(C)
    w, U = np.linalg.eigh(C)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0)
    good = w[:, 1] - w[:, 0] > 1e-6 * w[:, 2]
    assert good.sum() == len(P) - 2
    assert (1.0 - np.abs(np.einsum("ij,ij->i", v, U[:, :, 0])))[good].max() < 1e-12
    # the residual C v = lambda v holds for every matrix, the ill-defined ones included
    lam = np.einsum("ni,nij,nj->n", v, C, v)
    assert np.abs(np.einsum("nij,nj->ni", C, v) - lam[:, None] * v).max() < 1e-9 * max(
        1.0, np.abs(C).max()
    )
    assert np.abs(lam - w[:, 0]).max() <= 1e-9 * np.abs(w).max()
    assert (
        np.abs(np.einsum("mki,mi->mk", D[-22:-2], v[-22:-2])).max() < 1e-12
    )  # planar hexagons: distance 0


def test_cross3_matches_numpy_and_perpendicular_frames_are_orthonormal():
    from polypat.vectors import cross3, perpendicular_frame

    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(2, 7, 4, 3))
    assert np.array_equal(cross3(a, b), np.cross(a, b))
    assert cross3([1.0, 0, 0], [0, 1.0, 0]).tolist() == [0.0, 0.0, 1.0]
    d = rng.normal(size=(50, 3))
    d = np.r_[d / np.linalg.norm(d, axis=1, keepdims=True), np.eye(3)]  # incl. the axes themselves
    t1, t2 = perpendicular_frame(d)
    for u, v in ((t1, d), (t2, d), (t1, t2)):
        assert np.abs(np.einsum("ij,ij->i", u, v)).max() < 1e-12
    assert np.allclose(np.linalg.norm(t1, axis=1), 1.0) and np.allclose(
        np.linalg.norm(t2, axis=1), 1.0
    )


def test_shape_change_known_answers():
    from polypat.metrics import shape_change

    m = lattice.planar("hex", 4, 4)
    X = m.vertices
    st, res = shape_change(
        m, X @ np.diag([3.0, 1.0, 1.0])
    )  # an affine stretch: 3:1, nothing beyond it
    np.testing.assert_allclose(st, 3.0, rtol=1e-9)
    assert res.max() < 1e-12
    Q = np.linalg.qr(np.random.default_rng(2).normal(size=(3, 3)))[
        0
    ]  # a similarity in space, mirrored or not
    st, res = shape_change(m, 2.5 * X @ Q.T + [1.0, -2.0, 0.5])
    np.testing.assert_allclose(st, 1.0, rtol=1e-6)
    assert res.max() < 1e-12
    V = X.copy()
    first = m.faces_of_degree(6)[:, 0]
    V[first] += [0.3, 0.1, 0.0]  # one corner of each hexagon moved: no affine map explains it
    st, res = shape_change(m, V)
    moved = np.isin(
        np.arange(m.n_faces), np.flatnonzero(np.isin(m.faces_of_degree(6), first).any(axis=1))
    )
    assert np.all(res[moved] > 0.05) and np.all(np.isfinite(st))
    tri = lattice.planar("tri", 3, 3)  # any triangle is an affine image of any other
    assert (
        shape_change(
            tri, tri.vertices + np.random.default_rng(3).normal(0, 0.1, tri.vertices.shape)
        )[1].max()
        < 1e-9
    )


def test_curvature_ratio_on_a_cylinder_and_a_sphere():
    from polypat.metrics import curvature_ratio

    m = lattice.planar("quad", 5, 5)
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    R = 10.0
    z = R - np.sqrt(R * R - x * x)  # a circular cylinder along y
    N = np.c_[-x, np.zeros_like(x), R - z] / R
    ratio, k = curvature_ratio(m, N, np.c_[x, y, z])
    assert ratio.max() < 1e-9
    np.testing.assert_allclose(k, 1 / R, rtol=0.02)
    r2 = x * x + y * y
    z = R - np.sqrt(R * R - r2)  # a sphere
    N = np.c_[-x, -y, R - z] / R
    ratio, k = curvature_ratio(m, N, np.c_[x, y, z])
    assert ratio.min() > 0.95
    np.testing.assert_allclose(k, 1 / R, rtol=0.05)


def test_metrics_and_render_read_a_y_up_reference_with_up_axis(tmp_path, capsys):
    """Before: 'polypat metrics Y-UP-RESULT.usda --reference YUP.obj' had no --up-axis and reported the
    correct result 3 mean edges off the surface, without a word (and render the same)."""
    import json

    import polypat
    from polypat import lattice
    from polypat.cli import main

    h = lambda x, y: 0.05 * (x * x - y * y)  # noqa: E731
    Y = lambda V: np.stack([V[:, 0], V[:, 2], -V[:, 1]], axis=1)  # noqa: E731  Z-up -> Y-up
    pat = lattice.lift(lattice.planar("hex", 4, 4), h)
    ref = lattice.lift(lattice.planar("tri", 40, 46, edge_length=0.5), h)
    polypat.save(tmp_path / "ref.obj", ref.with_vertices(Y(ref.vertices)))
    polypat.save(
        tmp_path / "result.usda", pat, up_axis="Y"
    )  # a Y-up stage (as optimize --up-axis y writes)
    args = [str(tmp_path / "result.usda"), "--reference", str(tmp_path / "ref.obj")]
    assert main(["metrics", *args, "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["closeness_max"] > 1
    assert "They fit turned 90 degrees about x: the reference looks Y-up" in captured.err
    assert main(["metrics", *args, "--up-axis", "y", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["closeness_max"] < 0.01 and "warning" not in captured.err
    out = str(tmp_path / "c.png")
    assert main(["render", *args, "--color", "closeness", "-o", out, "--up", "y", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["vmax"] < 0.01


def test_panel_centers_off_a_crease_are_measured_and_warned():
    """Flat panels across a ridge have their corners on the surface and their middle under it:
    vertex closeness read 0.008 mean edges where a panel's center was 0.32 off."""
    from polypat.optimization import optimize

    # a gable: z = 1 - |x|, a quad grid of the same plan whose middle column spans the ridge
    x, y = np.meshgrid(np.linspace(-1.5, 1.5, 4), np.linspace(0, 3, 4))
    V = np.c_[x.ravel(), y.ravel(), 1 - np.abs(x.ravel())]
    i = (np.arange(3)[:, None] * 4 + np.arange(3)[None, :]).ravel()
    gable = PolyMesh(V, np.c_[i, i + 1, i + 5, i + 4])
    rx, ry = np.meshgrid(np.linspace(-2, 2, 81), np.linspace(-1, 4, 101))
    j = (np.arange(100)[:, None] * 81 + np.arange(80)[None, :]).ravel()
    ref = PolyMesh(
        np.c_[rx.ravel(), ry.ravel(), 1 - np.abs(rx.ravel())],
        np.r_[np.c_[j, j + 1, j + 82], np.c_[j, j + 82, j + 81]],
    )
    s = compute(gable, ref, face_closeness=True).summary
    assert s["closeness_max"] < 1e-9  # every corner on the surface
    # the ridge quads' centers (0, y, 0.5) lie 0.5 / sqrt(2) from the roof planes x + z = 1, -x + z = 1;
    # mean edge (8 sqrt(2) + 16) / 24 (the slopes' x edges are sqrt(2) long, the others 1)
    assert s["closeness_face_max"] == pytest.approx(
        0.5 / np.sqrt(2) / ((8 * np.sqrt(2) + 16) / 24), rel=1e-6
    )
    assert "closeness_face_max" not in compute(gable, ref).summary
    res = optimize(gable, ref, iterations=0)
    assert any(w.startswith("panel centers off the reference: max 0.311") for w in res.warnings), (
        res.warnings
    )

"""Known residual values of every energy and regularizer term on hand-made configurations.

The Jacobian checks in test_energies.py compare each term with its own finite differences, which a
wrong residual passes; here each residual is compared with a value worked out by hand (closed
form), for each face degree the term handles and for mixed-degree meshes.

Lattices from :func:`polypat.lattice.planar` have unit edges and their vertex centroid at the
origin, so the optimizer's normalized frame is the identity for them (checked below).
"""

import numpy as np
import pytest

from _surfaces import expand
from polypat import PolyMesh, get_registry, lattice
from polypat.optimization import Frame, Problem
from polypat.reference import ReferenceSurface

SQ3 = np.sqrt(3.0)


def _problem(name, mesh, reference=None, *, smooth_normals=True, **opts):
    frame = Frame.for_mesh(mesh)
    ref = None
    if reference is not None:
        V, F = reference
        ref = ReferenceSurface((frame.to_normalized(V), F), smooth_normals=smooth_normals)
    p = Problem(mesh, ref, frame)
    term = get_registry().get("energy", name).factory(p, **opts)
    p.add_term(term, 1.0)
    p.setup()
    x = p.initial_x()
    return p, term, x, frame


def _set_vertices(p, x, V):
    x[p.blocks["vertices"].slice] = np.asarray(V, float).ravel()


def _plane(extent=10.0, z=0.0):
    """A square z = const, two counter-clockwise triangles (normal +z)."""
    e = extent
    V = np.array([[-e, -e, z], [e, -e, z], [e, e, z], [-e, e, z]], float)
    return V, np.array([[0, 1, 2], [0, 2, 3]])


def _values(term, x):
    return [np.asarray(v) for v in term.values(x)]


def test_lattices_are_in_the_normalized_frame():
    for kind in ("tri", "quad", "hex"):
        m = lattice.planar(kind, 3, 3)
        f = Frame.for_mesh(m)
        assert f.scale == pytest.approx(1.0) and np.allclose(f.center, 0.0, atol=1e-12)


# ---------------------------------------------------------------- planarity (Eq. 2)


@pytest.mark.parametrize("kind", ["quad", "hex"])
def test_planarity_planar_faces_give_zero_and_a_lifted_vertex_gives_h(kind):
    mesh = lattice.planar(kind, 3, 3)
    p, term, x, _ = _problem("planarity", mesh)
    edges, unit = _values(term, x)
    assert len(edges) == mesh.n_corners  # one row per halfedge of every face of degree >= 4
    assert len(unit) == mesh.n_faces
    assert np.abs(edges).max() == 0 and np.abs(unit).max() < 1e-15
    # lift one interior vertex by h; the normals stay (0, 0, 1): (v_j - v_i) . n = z_j - z_i
    h = 0.125
    k = int(np.flatnonzero(~mesh.boundary_vertex_mask)[0])
    V = mesh.vertices.copy()
    V[k, 2] += h
    _set_vertices(p, x, V)
    edges, unit = _values(term, x)
    o, t = mesh.halfedge_origin, mesh.halfedge_target
    expect = np.where(t == k, h, 0.0) - np.where(o == k, h, 0.0)
    assert np.allclose(edges, expect, atol=1e-15)
    assert np.count_nonzero(edges) == np.count_nonzero((o == k) | (t == k)) >= 4
    assert np.abs(unit).max() < 1e-15
    # a normal of length 2: n . n - 1 = 3 in its face's row, 0 elsewhere
    N = p.block_of(x, "normals")
    N[0] *= 2.0
    x[p.blocks["normals"].slice] = N.ravel()
    unit = _values(term, x)[1]
    assert unit[0] == pytest.approx(3.0) and np.abs(unit[1:]).max() < 1e-15


def test_planarity_rows_on_a_mixed_degree_pattern_skip_only_triangles():
    mesh = expand(lattice.planar("hex", 3, 3))  # hexagons, squares, triangles
    deg = mesh.face_counts
    assert {3, 4, 6} <= set(deg.tolist())
    p, term, x, _ = _problem("planarity", mesh)
    edges, unit = _values(term, x)
    assert len(edges) == int(deg[deg >= 4].sum())
    assert len(unit) == int(np.count_nonzero(deg >= 4))
    assert np.abs(edges).max() < 1e-12
    # move a vertex of a square (not of a hexagon) up by h: only its faces' rows change
    sq = int(np.flatnonzero(deg == 4)[0])
    k = int(mesh.faces[sq][0])
    V = mesh.vertices.copy()
    V[k, 2] += 0.2
    _set_vertices(p, x, V)
    edges = _values(term, x)[0]
    sel = deg[mesh.corner_face] >= 4
    o, t = mesh.halfedge_origin[sel], mesh.halfedge_target[sel]
    expect = np.where(t == k, 0.2, 0.0) - np.where(o == k, 0.2, 0.0)
    assert np.allclose(edges, expect, atol=1e-12) and np.count_nonzero(expect) >= 4


# ---------------------------------------------------------------- closeness (Eq. 3)


def test_closeness_is_the_height_above_a_plane():
    mesh = lattice.planar("quad", 3, 3)
    rng = np.random.default_rng(1)
    d = rng.uniform(-0.2, 0.2, mesh.n_vertices)
    lifted = mesh.with_vertices(mesh.vertices + np.c_[0 * d, 0 * d, d])
    p, term, x, frame = _problem("closeness", lifted, _plane())
    term.update(p, x)
    (r,) = _values(term, x)
    assert np.allclose(r, d / frame.scale, atol=1e-12)


def test_closeness_beyond_the_reference_edge_is_the_distance_itself():
    mesh = lattice.planar("quad", 2, 2)
    # the plane covers x <= -0.5 only: vertices at x = 0.5 are 1 off its edge, 0.25 above it
    V = np.array([[-5, -5, 0], [-0.5, -5, 0], [-0.5, 5, 0], [-5, 5, 0]], float)
    ref = (V + [0, 0, 0], np.array([[0, 1, 2], [0, 2, 3]]))
    lifted = mesh.with_vertices(mesh.vertices + [0, 0, 0.25])
    p, term, x, frame = _problem("closeness", lifted, ref)
    term.update(p, x)
    (r,) = _values(term, x)
    X = lifted.vertices
    dx = np.maximum(X[:, 0] - (-0.5), 0.0)
    # beyond the edge by more than tan(25 deg) * height: the distance; above the plane: the height
    far = dx > np.tan(np.radians(25.0)) * 0.25
    expect = np.where(far, np.hypot(dx, 0.25), 0.25) / frame.scale
    assert far.any() and (~far).any()
    assert np.allclose(r, expect, atol=1e-12)


def _roof(a=0.4, extent=20.0):
    """A convex gable z = -a |x| (ridge along y), two big rectangles of two triangles each."""
    e = extent
    V = np.array(
        [[-e, -e, -a * e], [0, -e, 0], [0, e, 0], [-e, e, -a * e], [e, -e, -a * e], [e, e, -a * e]],
        float,
    )
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    return V, F


def test_barycenter_closeness_on_a_mixed_degree_pattern_over_a_roof():
    """Every vertex put at offset d along its roof side's normal: the barycenter of a face on one
    side lies d above its own foot point (the roof is convex), whatever the face's degree."""
    a, d = 0.4, 0.15
    base = expand(lattice.planar("hex", 4, 3))
    X = base.vertices.copy()
    X[:, 0] += 0.37  # the ridge not on a symmetry line of the pattern
    side = np.sign(X[:, 0])
    n = np.c_[side * a, 0 * side, np.ones_like(side)] / np.sqrt(1 + a * a)  # outward normals
    X[:, 2] = -a * np.abs(X[:, 0])
    X = X + d * n
    mesh = base.with_vertices(X)
    p, term, x, frame = _problem("closeness-barycenter", mesh, _roof(a), smooth_normals=False)
    term.update(p, x)
    got = np.concatenate(_values(term, x))
    # the term's rows: faces by degree, ascending, each degree's faces in mesh order
    order = np.concatenate(
        [np.flatnonzero(mesh.face_counts == k) for k in np.unique(mesh.face_counts)]
    )
    one_side = np.array([np.all(side[f] == side[f[0]]) for f in mesh.faces])[order]
    assert one_side.sum() > 20 and len(np.unique(mesh.face_counts)) == 3
    assert np.allclose(got[one_side], d / frame.scale, atol=1e-12)


# ---------------------------------------------------------------- Eqs. 9-11


def test_min_edge_residuals_are_squared_lengths_minus_the_bound():
    mesh = lattice.planar("quad", 3, 3)
    V = mesh.vertices.copy()
    p, term, x, _ = _problem("min-edge", mesh, l_min=0.5)
    (r,) = _values(term, x)
    assert np.allclose(r, 1.0 - 0.25)
    e = term.e
    k = int(e[0, 1])
    V2 = V.copy()
    V2[k] = V[int(e[0, 0])] + 0.3 * (V[k] - V[int(e[0, 0])])  # that edge 0.3 long
    _set_vertices(p, x, V2)
    (r,) = _values(term, x)
    L = np.linalg.norm(V2[e[:, 1]] - V2[e[:, 0]], axis=1)
    assert L[0] == pytest.approx(0.3)
    assert np.allclose(r, L**2 - 0.25)
    # an input edge already below l_min keeps keep * its length: bound (0.95 * 0.3)^2
    short = mesh.with_vertices(V2)
    p, term, x, frame = _problem("min-edge", short, l_min=0.5, keep=0.95)
    (r,) = _values(term, x)
    L = np.linalg.norm(V2[term.e[:, 1]] - V2[term.e[:, 0]], axis=1) / frame.scale
    bound = np.where(L < 0.5, 0.95 * L, 0.5)
    assert term.n_relative == int(np.count_nonzero(L < 0.5)) >= 1
    assert np.allclose(r, L**2 - bound**2)


def test_edge_ratio_opposite_pairs_of_a_quad():
    mesh = PolyMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    p, term, x, frame = _problem("edge-ratio", mesh, ratio=0.8)
    assert frame.scale == pytest.approx(1.0)
    (r,) = _values(term, x)
    assert len(r) == 4  # two opposite pairs, both inequalities
    assert np.allclose(r, 1 - 0.64)
    # stretch the edge 1-2 (x = 1) to length 1.5: its pair with edge 3-0 gives 1.5^2 - 0.64 and
    # 1 - 0.64 * 1.5^2 (the other pair unchanged)
    V = frame.to_normalized(mesh.vertices)
    V[2] = V[1] + 1.5 * (V[2] - V[1])
    _set_vertices(p, x, V)
    (r,) = _values(term, x)
    assert sorted(np.round(r, 12)) == sorted(
        np.round(
            [
                1.5**2 - 0.64,
                1 - 0.64 * 1.5**2,
                _len2(V, 2, 3) - 0.64 * 1.0,
                1.0 - 0.64 * _len2(V, 2, 3),
            ],
            12,
        )
    )


def _len2(V, i, j):
    return float(np.sum((V[j] - V[i]) ** 2))


def test_edge_proportion_at_the_input_and_after_a_triangle_shrinks():
    mesh = expand(lattice.planar("hex", 3, 3))
    p, term, x, frame = _problem("edge-proportion", mesh, ratio=0.6)
    (r,) = _values(term, x)
    assert term.n_pairs > 0 and len(r) == 2 * term.n_pairs
    # every edge of this (3,4,6,4) has one length l (normalized: 1/scale... all equal): each row is
    # |b0|^2 |a|^2 - r^2 |a0|^2 |b|^2 = l^4 (1 - 0.36)
    L = np.linalg.norm(np.diff(p.mesh.vertices[mesh.edges], axis=1)[:, 0], axis=1)
    assert np.ptp(L) < 1e-12
    assert np.allclose(r, L[0] ** 4 * (1 - 0.36))
    # scale every vertex of the pattern by s about the origin: both sides scale by s^2
    s = 1.3
    _set_vertices(p, x, s * p.mesh.vertices)
    (r,) = _values(term, x)
    assert np.allclose(r, s * s * L[0] ** 4 * (1 - 0.36))


@pytest.mark.parametrize(
    "kind,value,margin", [("quad", 0.5, 0.1), ("hex", SQ3 / 2, 0.05), ("tri", SQ3 / 6, 0.1)]
)
def test_self_intersection_corner_areas_of_regular_faces(kind, value, margin):
    """Twice the corner-triangle area about the face center: unit square 1/2, unit hexagon
    sqrt(3)/2, unit triangle sqrt(3)/6; minus the default margin (0.1; 0.05 from degree 5)."""
    mesh = lattice.planar(kind, 2, 2)
    p, term, x, _ = _problem("self-intersection", mesh)
    term.update(p, x)
    (r,) = _values(term, x)
    assert len(r) == mesh.n_corners
    assert np.allclose(r, value - margin)
    # push one face's first corner across its center: that corner's value goes negative
    V = mesh.vertices.copy()
    f = mesh.faces[0]
    c = V[f].mean(axis=0)
    V[f[0]] = c + 0.5 * (c - V[f[0]])  # through the center, half as far on the other side
    _set_vertices(p, x, V)
    term.update(p, x)
    (r,) = _values(term, x)
    assert r.min() < -margin


# ---------------------------------------------------------------- comparison regularizers


def test_fairness_second_differences():
    mesh = lattice.planar("quad", 3, 3)  # 4 interior vertices of valence 4, 2 polylines each
    p, term, x, _ = _problem("fairness", mesh)
    (r,) = _values(term, x)
    assert len(r) == 3 * 2 * 4 and np.abs(r).max() < 1e-15
    k = int(np.flatnonzero(~mesh.boundary_vertex_mask)[0])
    V = mesh.vertices.copy()
    V[k, 2] += 0.3
    _set_vertices(p, x, V)
    r = _values(term, x)[0].reshape(-1, 3)
    T = term.T
    expect = 0.3 * ((T[:, 0] == k) + (T[:, 2] == k) - 2.0 * (T[:, 1] == k))
    assert np.allclose(r[:, 2], expect) and np.abs(r[:, :2]).max() < 1e-15
    assert np.count_nonzero(T[:, 1] == k) == 2


def test_laplacian_of_a_displaced_interior_vertex():
    mesh = lattice.planar("quad", 3, 3)
    p, term, x, _ = _problem("laplacian", mesh)
    assert np.abs(np.concatenate(_values(term, x))).max() < 1e-15
    inner = np.flatnonzero(~mesh.boundary_vertex_mask)
    k = int(inner[0])
    V = mesh.vertices.copy()
    V[k, 2] += 0.4
    _set_vertices(p, x, V)
    ((vs, nb),) = term.by_degree
    r = _values(term, x)[0].reshape(-1, 3)
    expect = np.where(vs == k, 0.4, 0.0) - 0.4 / 4 * (nb == k).any(axis=1)
    assert np.allclose(r[:, 2], expect) and np.abs(r[:, :2]).max() < 1e-15
    assert np.count_nonzero(expect) == 3  # itself and its two interior neighbours


def test_edge_length_angles_and_area_residuals():
    mesh = PolyMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    s = 1.25
    for name in ("edge-length", "angles", "area"):
        p, term, x, frame = _problem(name, mesh)
        assert np.abs(np.concatenate(_values(term, x))).max() < 1e-15, name
        _set_vertices(p, x, s * p.mesh.vertices)  # a uniform scale about the centroid
        r = np.concatenate(_values(term, x))
        if name == "edge-length":  # (|e|^2 - 1) / 2 with |e| = s
            assert np.allclose(r, (s * s - 1) / 2)
        elif name == "angles":  # a scale keeps every angle
            assert np.abs(r).max() < 1e-15
        else:  # (|A| - A0) / sqrt(A0), A0 = 1
            assert np.allclose(r, s * s - 1)
    # shear the square into a rhombus of 60 degrees: cos(60) - cos(90) at two corners, -0.5 at two
    p, term, x, _ = _problem("angles", mesh)
    V = np.array([[0, 0, 0], [1, 0, 0], [1.5, SQ3 / 2, 0], [0.5, SQ3 / 2, 0]]) - [0.75, SQ3 / 4, 0]
    _set_vertices(p, x, V)
    (r,) = _values(term, x)
    assert sorted(np.round(r, 12)) == [-0.5, -0.5, 0.5, 0.5]


# ---------------------------------------------------------------- guided boundary


def _flat(half, n=15):
    from _surfaces import height_grid

    return height_grid(lambda x, y: 0.0 * x, half, n)  # the flat square [-half, half]^2, z = 0


def test_boundary_segments_and_outward_directions_of_a_square():
    from polypat_plugins.energies.boundary import (
        boundary_segments,
        outward_directions,
        segment_outward,
    )

    V, F = _plane(extent=1.0)  # corners 0..3 counter-clockwise, diagonal 0-2 inside
    seg, opposite = boundary_segments(V, F)
    got = {tuple(s): int(o) for s, o in zip(seg.tolist(), opposite)}
    assert got == {(0, 1): 2, (1, 2): 0, (2, 3): 0, (0, 3): 2}
    out = segment_outward(V, seg, opposite)
    mid = 0.5 * (V[seg[:, 0]] + V[seg[:, 1]])
    assert np.allclose(
        out, mid, atol=1e-12
    )  # the unit square's side midpoints are the outward normals
    # a 2 x 2 quad grid: at a side's middle the side's normal, at a corner the diagonal
    m = lattice.planar("quad", 2, 2)
    b = np.flatnonzero(m.boundary_vertex_mask)
    o = outward_directions(m, b)
    P = m.vertices[b, :2]
    expect = np.c_[np.sign(np.round(P, 9)), np.zeros(len(b))]
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    assert len(b) == 8 and np.allclose(o, expect, atol=1e-12)


def test_boundary_tile_size_and_min_distances():
    from polypat_plugins.energies.boundary import _boundary_tile_size, _min_distances

    assert _boundary_tile_size(lattice.planar("quad", 4, 3)) == pytest.approx(1.0)
    assert _boundary_tile_size(lattice.planar("hex", 4, 3)) == pytest.approx(np.sqrt(1.5 * SQ3))
    P = np.array([[0.0, 0, 0], [3, 0, 0], [0, 4, 0], [10, 0, 0], [0, 0, -2]])
    Q = np.array([[0.0, 0, 0], [3, 4, 0]])
    assert np.allclose(_min_distances(P, Q, chunk=2), [0, 3, 3, np.hypot(7, 4), 2])


def test_boundary_on_the_reference_edge_leaves_only_the_tangential_slide():
    """A pattern whose boundary lies on the reference's boundary curve: every boundary vertex is
    held on the curve; moving one along the curve costs nothing, off it its distance to it."""
    mesh = lattice.planar("quad", 6, 6)  # [-3, 3]^2, unit edges
    p, term, x, frame = _problem("boundary", mesh, _flat(3.0, 13))
    assert term.info() == {
        "name": "boundary",
        "units": "length",
        "role": "constraint",
        "on_boundary": 0.25,
        "inner": "slide",
        "on_reference_boundary": 24,
        "on_own_boundary": 0,
        "kept_inside": 0,
        "follows_edge": True,
    }
    p.update(x)
    assert p.energy(x)[0] == pytest.approx(0.0, abs=1e-20)
    side = np.flatnonzero(
        np.isclose(mesh.vertices[:, 0], 3.0) & np.isclose(mesh.vertices[:, 1], 0.0)
    )
    for move, cost in (
        ([0.0, 0.3, 0.0], 0.0),
        ([0.2, 0.3, 0.1], 0.2**2 + 0.1**2),
        ([-0.4, 0.0, 0.0], 0.4**2),
    ):
        xm = x.copy()
        xm[p.vertex_cols(side)[0]] += move
        p.update(xm)
        r, _ = term.residuals(xm)[0]
        assert np.sum(r**2) == pytest.approx(cost, abs=1e-12), move
        assert np.count_nonzero(np.abs(r) > 1e-12) <= 2


def test_boundary_vertices_beyond_the_edge_are_held_on_it_and_the_others_on_their_line():
    """The grid shifted 1 to the right on the square [-3.5, 3.5]^2: its right column is 0.5 beyond
    the reference's edge (more than ``on_boundary``; held on the curve: its closest surface point
    is on the curve), the other 17 boundary vertices are inside, held on their own line; moving
    one of those outward costs the move, along its line nothing."""
    mesh = lattice.planar("quad", 6, 6)
    mesh = mesh.with_vertices(mesh.vertices + [1.0, 0.0, 0.0])
    ref = _flat(3.5)
    for inner, follows, own in (("slide", 1.5, 17), ("free", 1.5, 17), ("free", 0.0, 0)):
        p, term, x, frame = _problem("boundary", mesh, ref, inner=inner, follows=follows)
        info = term.info()
        assert (info["on_reference_boundary"], info["on_own_boundary"], info["kept_inside"]) == (
            7,
            own,
            17,
        )
        assert info["inner"] == inner and info["follows_edge"] is (follows > 0)
    p, term, x, frame = _problem("boundary", mesh, ref)
    p.update(x)
    r, _ = term.residuals(x)[0]  # two rows per vertex on the curve, then one per inner vertex
    assert np.allclose(np.hypot(r[:7], r[7:14]), 0.5) and np.allclose(r[14:], 0.0, atol=1e-12)
    V = frame.to_normalized(mesh.vertices)
    left = np.flatnonzero(np.isclose(V[:, 0], V[:, 0].min()) & np.isclose(V[:, 1], 0.0))
    for move, cost in (([-0.3, 0.0, 0.0], 0.3**2), ([0.0, 0.4, 0.0], 0.0)):
        xm = x.copy()
        xm[p.vertex_cols(left)[0]] += move
        p.update(xm)
        r, _ = term.residuals(xm)[0]
        assert np.sum(r[14:] ** 2) == pytest.approx(cost, abs=1e-12), move


def test_boundary_inside_inequality_at_a_reference_corner_uses_the_corner_normal():
    """A pattern corner pushed diagonally past the reference's corner: its foot is the curve's
    corner vertex, the outward direction there the corner's diagonal, so the inequality's
    residual is -sqrt(INSIDE_WEIGHT) times the distance beyond the corner."""
    from polypat_plugins.energies.boundary import INSIDE_WEIGHT

    mesh = lattice.planar("quad", 6, 6)  # [-3, 3]^2 inside [-3.5, 3.5]^2
    p, term, x, frame = _problem("boundary", mesh, _flat(3.5), inner="free", follows=0.0)
    corner = np.flatnonzero(
        np.isclose(mesh.vertices[:, 0], 3.0) & np.isclose(mesh.vertices[:, 1], 3.0)
    )
    xm = x.copy()
    xm[p.vertex_cols(corner)[0, :2]] += 1.0  # to (4, 4): 0.5 sqrt(2) beyond the corner (3.5, 3.5)
    p.update(xm)
    r_in, J = term.residuals(xm)[1]
    row = int(np.flatnonzero(term.inside == corner[0])[0])
    k = np.sqrt(INSIDE_WEIGHT)
    assert r_in[row] == pytest.approx(-k * 0.5 * np.sqrt(2.0), abs=1e-12)
    assert np.allclose(J[row], -k * np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0), atol=1e-12)
    others = np.delete(r_in, row)
    assert np.allclose(others, 0.5 * k)  # the rest 0.5 inside their side


# ---------------------------------------------------------------- what every term reports


@pytest.mark.parametrize(
    "name,expect",
    [
        ("planarity", {"units": "length", "role": "core", "refit_normals": True, "faces": 36}),
        ("closeness", {"units": "length", "role": "core", "exact": False}),
        ("closeness-barycenter", {"units": "length", "role": "core", "exact": False}),
        (
            "self-intersection",
            {
                "units": "length^2",
                "role": "degeneracy",
                "margin": 0.1,
                "nonconvex_margin": 0.05,
                "normal": "reference",
                "center": "variable",
                "keep": 0.95,
                "n_relative": 0,
            },
        ),
        (
            "edge-ratio",
            {
                "units": "length^2",
                "role": "degeneracy",
                "ratio": 0.8,
                "keep": 0.95,
                "pairs": "opposite",
                "n_pairs": 72,
                "n_relative": 0,
            },
        ),
        (
            "min-edge",
            {
                "units": "length^2",
                "role": "degeneracy",
                "l_min": 0.5,
                "keep": 0.95,
                "n_relative": 0,
            },
        ),
        (
            "edge-proportion",
            {"units": "length^2", "role": "degeneracy", "ratio": 0.6, "n_pairs": 0},
        ),
    ],
)
def test_every_term_reports_its_options_and_sizes(name, expect):
    """On a 6 x 6 unit quad grid (36 faces, 72 pairs of opposite edges, no triangle) over a flat
    reference: the defaults and the counts each term's info() gives the run report."""
    mesh = lattice.planar("quad", 6, 6)
    p, term, x, frame = _problem(name, mesh, _flat(3.5))
    p.update(x)
    info = term.info()
    queries = info.pop("queries", None)
    assert info == {"name": name, **expect}
    if queries is not None:  # one reference query per point of the first round, none warm yet
        assert sum(queries.values()) == (49 if name == "closeness" else 36)


def test_closeness_query_counts_add_up_over_rounds():
    mesh = lattice.planar("quad", 6, 6)
    for name, n in (("closeness", 49), ("closeness-barycenter", 36)):
        for exact in (False, True):
            p, term, x, frame = _problem(name, mesh, _flat(3.5), exact=exact)
            for _ in range(3):
                p.update(x)
            q = term.info()["queries"]
            assert term.info()["exact"] is exact and sum(q.values()) == 3 * n, (name, exact, q)
            if exact:
                assert q.get("aabb", 0) == 3 * n  # no warm start


@pytest.mark.parametrize(
    "name,groups",
    [
        (
            "planarity",
            [("edges", 144, False), ("unit", 36, False)],
        ),  # 4 edges and a normal per quad
        ("closeness", [("vertices", 49, False)]),
        ("closeness-barycenter", [("deg4", 36, False)]),
        ("self-intersection", [("corners", 144, True)]),
        (
            "edge-ratio",
            [("pairs", 144, True)],
        ),  # 72 opposite pairs, a row for each way of the ratio
        ("min-edge", [("edges", 84, True)]),
        ("edge-proportion", [("pairs", 0, True)]),
        ("boundary", [("boundary", 24, False), ("inside", 24, True)]),
    ],
)
def test_every_term_has_its_residual_groups(name, groups):
    """Group names, row counts and kinds on the 6 x 6 quad grid (49 vertices, 84 edges, 36 faces,
    24 boundary vertices 0.5 inside the reference's edge): the names appear in Jacobian reports."""
    mesh = lattice.planar("quad", 6, 6)
    p, term, x, frame = _problem(name, mesh, _flat(3.5))
    got = [(g.name, len(g.cols), bool(g.inequality)) for g in term.groups(p)]
    assert got == groups


@pytest.mark.parametrize(
    "name,opts,message",
    [
        (
            "boundary",
            {"inner": "inside"},
            "boundary: inner must be 'slide' or 'free', got 'inside'",
        ),
        (
            "self-intersection",
            {"center": "middle"},
            "self-intersection: center must be 'barycenter' or 'variable', got 'middle'",
        ),
        (
            "self-intersection",
            {"normal": "up"},
            "self-intersection: normal must be 'face' or 'reference', got 'up'",
        ),
        ("self-intersection", {"keep": 1.5}, "self-intersection: keep must be in (0, 1], got 1.5"),
        (
            "self-intersection",
            {"keep": "0.9"},
            "self-intersection: keep must be a number in (0, 1], got '0.9'",
        ),
        (
            "edge-ratio",
            {"pairs": "diagonal"},
            "unknown edge-pair mode 'diagonal'; use 'opposite' or 'consecutive'",
        ),
        ("min-edge", {"l_min": -1.0}, "min-edge: l_min must be a number >= 0, got -1.0"),
        # a NaN passed the "< 0" checks and left bounds no edge meets; "0.5" was read as a number
        ("min-edge", {"l_min": float("nan")}, "min-edge: l_min must be a number >= 0, got nan"),
        ("min-edge", {"l_min": "0.5"}, "min-edge: l_min must be a number >= 0, got '0.5'"),
        (
            "self-intersection",
            {"margin": float("inf")},
            "self-intersection: margin must be a number >= 0, got inf",
        ),
        (
            "self-intersection",
            {"nonconvex_margin": -0.1},
            "self-intersection: nonconvex_margin must be a number >= 0, got -0.1",
        ),
        # the string "false" is true to bool()
        (
            "planarity",
            {"refit_normals": "false"},
            "planarity: refit_normals must be true or false, got 'false'",
        ),
        ("closeness", {"exact": 1}, "closeness: exact must be true or false, got 1"),
        (
            "deviation-band",
            {"bound": [0.1]},
            "deviation-band: bound must be a number >= 0, got [0.1]",
        ),
        ("deviation-band", {"margin": 0}, "deviation-band: margin must be in (0, 1], got 0"),
        (
            "deviation-band",
            {"centres": "yes"},
            "deviation-band: centres must be true or false, got 'yes'",
        ),
    ],
)
def test_term_option_errors_name_the_option(name, opts, message):
    from polypat.errors import OptimizationError

    with pytest.raises(OptimizationError) as exc:
        _problem(name, lattice.planar("quad", 2, 2), _flat(3.0), **opts)
    assert str(exc.value) == message


@pytest.mark.parametrize("name", ["closeness", "closeness-barycenter", "boundary"])
def test_terms_that_need_a_reference_say_so(name):
    from polypat.errors import OptimizationError

    with pytest.raises(OptimizationError, match=f"'{name}' needs a reference surface"):
        _problem(name, lattice.planar("quad", 2, 2))


def test_self_intersection_defects_count_the_folded_corners_of_a_dart():
    """The 2 x 2 grid's centre vertex moved to (0.8, 0.8): the upper-right quad becomes the dart
    (0.8, 0.8), (1, 0), (1, 1), (0, 1) with barycenter (0.7, 0.7); its corner triangles at the
    dart's tip, (c, (0.8, 0.8), (1, 0)) and (c, (0, 1), (0.8, 0.8)), have area -0.05 each, the
    other faces stay convex: 2 defects. Fanned from (0.9, 0.9) (a corner-centre variable) the dart
    is star-shaped: 0."""
    mesh = lattice.planar("quad", 2, 2)
    V = mesh.vertices.copy()
    centre = int(np.argmin(np.linalg.norm(V, axis=1)))
    V[centre] = [0.8, 0.8, 0.0]
    dart = mesh.with_vertices(V)
    for center in ("barycenter", "variable"):
        p, term, x, frame = _problem(
            "self-intersection", dart, _plane(), center=center, normal="face"
        )
        assert term.defects(x) == 2, center
    face = int(np.argmin(np.linalg.norm(dart.face_centroids[:, :2] - 0.7, axis=1)))
    b = p.blocks["corner-centers"]
    xs = x[b.slice].reshape(-1, 3)
    xs[face] = frame.to_normalized(np.array([[0.9, 0.9, 0.0]]))[0]
    x[b.slice] = xs.ravel()
    assert term.defects(x) == 0


def test_registry_describes_every_term_with_the_documented_weight_and_role():
    """The table of plugins/energies/__init__.py: name -> (default weight, role); the factory is
    the term's class and the description names it."""
    table = {
        "planarity": (1.0, "core"),
        "closeness": (0.1, "core"),
        "closeness-barycenter": (0.1, "core"),
        "self-intersection": (1.0, "degeneracy"),
        "edge-ratio": (0.01, "degeneracy"),
        "min-edge": (0.01, "degeneracy"),
        "edge-proportion": (0.01, "degeneracy"),
        "boundary": (1.0, "constraint"),
    }
    reg = get_registry()
    for name, (weight, role) in table.items():
        d = reg.get("energy", name)
        assert (d.name, d.default_weight, d.role) == (name, weight, role)
        assert d.factory.name == name and isinstance(d.description, str) and len(d.description) > 20


@pytest.mark.parametrize(
    "start,refit,expect",
    [
        ([0.3, 0.0, 0.8], True, [0, 0, 1]),  # refit to the face's plane, the side kept
        ([0.2, 0.1, -0.5], True, [0, 0, -1]),
        ([0.0, 0.0, 0.0], True, [0, 0, 1]),  # no side yet: the input face's normal decides
        ([0.3, 0.0, 0.8], False, [0.3, 0.0, 0.8]),  # not refit: the variable stays
    ],
)
def test_planarity_update_refits_the_normals_to_the_faces_plane(start, refit, expect):
    """On a planar grid in z = 0 the least-squares plane of every quad is z = 0: the update sets
    each face normal to +-z (the side of the current normal), a unit vector, or leaves it alone."""
    mesh = lattice.planar("quad", 3, 2)
    p, term, x, frame = _problem("planarity", mesh, refit_normals=refit)
    b = p.blocks["normals"]
    x[b.slice] = np.tile(np.asarray(start, float), mesh.n_faces)
    term.update(p, x)
    N = p.block_of(x, "normals")
    assert np.allclose(N, np.asarray(expect, float), atol=1e-12)
    r_e, r_u = _values(term, x)
    if refit:
        assert np.allclose(r_e, 0.0, atol=1e-12) and np.allclose(r_u, 0.0, atol=1e-12)
    else:  # unit edges along x give +-0.3, along y 0; |n|^2 - 1 = 0.73 - 1
        assert np.allclose(np.sort(np.unique(np.round(np.abs(r_e), 12))), [0.0, 0.3])
        assert np.allclose(r_u, 0.73 - 1.0, atol=1e-12)


@pytest.mark.parametrize("normal", ["face", "reference"])
@pytest.mark.parametrize("center", ["barycenter", "variable"])
@pytest.mark.parametrize("kind,value,margin", [("quad", 0.5, 0.1), ("hex", SQ3 / 2, 0.05)])
def test_self_intersection_corner_areas_on_a_tilted_far_plane(kind, value, margin, normal, center):
    """The regular faces' corner values (as above) on a plane tilted 40 degrees and moved 7 edges
    off the origin, with the face's own normal or the (equally tilted) reference's, fanned from the
    barycenter or from the centre variables (which start there): the same values, no defect."""
    a = np.radians(40.0)
    R = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    shift = np.array([7.0, -3.0, 2.0])
    mesh = lattice.planar(kind, 2, 2)
    tilted = mesh.with_vertices(mesh.vertices @ R.T + shift)
    V, F = _plane(extent=20.0)
    ref = (V @ R.T + shift, F)
    p, term, x, _ = _problem("self-intersection", tilted, ref, normal=normal, center=center)
    term.update(p, x)
    (r,) = _values(term, x)
    assert np.allclose(r, value - margin, atol=1e-9)
    assert term.defects(x) == 0

"""Every energy term's Jacobian matches central finite differences of its residuals."""

import numpy as np
import pytest

from _surfaces import lifted
from polypat import get_registry, lattice
from polypat.optimization import EnergyTerm, Frame, Problem, ResidualGroup, check_jacobian
from polypat.reference import ReferenceSurface

BUILTIN = [
    "planarity",
    "closeness",
    "closeness-barycenter",
    "self-intersection",
    "edge-ratio",
    "min-edge",
    "edge-proportion",
    "boundary",
    "deviation-band",
]


def _problem(name, mesh, ref, **opts):
    frame = Frame.for_mesh(mesh)
    V, F = ref
    p = Problem(mesh, ReferenceSurface((frame.to_normalized(V), F)), frame)
    term = get_registry().get("energy", name).factory(p, **opts)
    p.add_term(term, 1.0)
    p.setup()
    return p, term


def _check_jacobian(p, term, seed=0):
    return check_jacobian(term, p, seed=seed).max_error


@pytest.mark.parametrize("name", BUILTIN)
@pytest.mark.parametrize("pattern", ["hex", "quad"])
def test_jacobian_matches_finite_differences(name, pattern):
    mesh, ref = lifted(lattice.planar(pattern, 3, 3), "negative", grid=30)
    p, term = _problem(name, mesh, ref)
    assert _check_jacobian(p, term) < 1e-6


class _Square(EnergyTerm):
    """r = z^2 per vertex; ``slope`` scales the Jacobian (1: right, else wrong)."""

    name = "square"

    def __init__(self, problem, slope=1.0):
        self.problem, self.slope = problem, slope

    def groups(self, problem):
        return [
            ResidualGroup(problem.vertex_cols(np.arange(problem.mesh.n_vertices))[:, 2:], name="z")
        ]

    def residuals(self, x):
        z = self.problem.vertices_of(x)[:, 2]
        return [(z**2, self.slope * 2 * z[:, None])]


def test_check_jacobian_tells_a_right_jacobian_from_a_wrong_one():
    mesh = lattice.planar("quad", 3, 3)
    right = check_jacobian(_Square, mesh)
    assert right.ok() and right.n_columns == 16 and right.groups[0]["name"] == "z"
    # x = input + 0.05 N(0, 1): J = 2 z, off by 10 % of that
    wrong = check_jacobian(_Square, mesh, options={"slope": 1.1})
    assert (
        not wrong.ok()
        and 1e-3 < wrong.max_error < 0.1
        and wrong.max_error == wrong.groups[0]["max_error"]
    )
    assert check_jacobian("planarity", mesh).ok()  # by registry name


def test_every_registered_builtin_term_is_checked():
    reg = get_registry()
    ours = [d.name for d in reg.all("energy") if reg.owner("energy", d.name) == "energies"]
    assert sorted(ours) == sorted(BUILTIN)


def test_edge_ratio_consecutive_pairs_and_mixed_degrees():
    from _surfaces import expand

    mesh, ref = lifted(expand(lattice.planar("hex", 3, 3)), "mixed", grid=30)
    for opts in ({"pairs": "consecutive"}, {"pairs": "opposite", "ratio": 0.7}):
        p, term = _problem("edge-ratio", mesh, ref, **opts)
        assert _check_jacobian(p, term, seed=3) < 1e-6
    p, term = _problem("edge-proportion", mesh, ref, ratio=0.7)
    assert _check_jacobian(p, term, seed=6) < 1e-6
    p, term = _problem("closeness-barycenter", mesh, ref)
    assert _check_jacobian(p, term, seed=4) < 1e-6
    for normal in ("face", "reference"):
        p, term = _problem("self-intersection", mesh, ref, normal=normal)
        assert term.normal == normal and _check_jacobian(p, term, seed=5) < 1e-6


def test_inequality_terms_vanish_when_satisfied():
    mesh, ref = lifted(lattice.planar("hex", 3, 3), "positive", grid=30)
    for name in ("self-intersection", "edge-ratio", "min-edge", "edge-proportion"):
        p, term = _problem(name, mesh, ref)
        x = p.initial_x()
        p.update(x)
        E, per = p.energy(x)
        assert E == 0.0, name  # a regular lattice satisfies every inequality
    # and a collapsed edge violates min-edge
    p, term = _problem("min-edge", mesh, ref)
    x = p.initial_x()
    V = p.vertices_of(x).copy()
    a, b = mesh.edges[0]
    x[p.vertex_cols(a)] = V[b]
    assert p.energy(x)[0] > 0.0


def test_length_bounds_start_slack_on_a_pattern_with_unequal_edges():
    """The kis pattern's isosceles triangles have legs 0.577 of their base: Eq. 10's r = 0.8 and
    Eq. 11's l_min = 0.5 would be violated by the input itself. Such pairs and edges are bounded
    relative to the input (``keep`` 0.95), so the input satisfies both, and shrinking below the
    kept share is still penalized."""
    from polypat.patterns import generate

    mesh = generate(lattice.planar("tri", 5, 5), "3.12.12*")
    ref = (mesh.vertices, mesh.triangulate()[0])  # all triangles: the pattern is its own reference
    for name in ("edge-ratio", "min-edge"):
        p, term = _problem(name, mesh, ref, **({"l_min": 0.9} if name == "min-edge" else {}))
        assert term.n_relative > 0, name
        x = p.initial_x()
        p.update(x)
        assert p.energy(x)[0] == 0.0, name
        # pull a corner-to-center edge's ends together by 10 %: below keep * its input length
        a, b = mesh.edges[
            np.argmin(
                np.linalg.norm(
                    mesh.vertices[mesh.edges[:, 1]] - mesh.vertices[mesh.edges[:, 0]], axis=1
                )
            )
        ]
        V = p.vertices_of(x)
        y = x.copy()
        y[p.vertex_cols(a)] = V[a] + 0.1 * (V[b] - V[a])
        assert p.energy(y)[0] > 0.0, name
        assert _check_jacobian(p, term, seed=7) < 1e-6


def test_an_already_planar_pattern_with_unequal_edges_stays_put():
    """All-triangle kis pattern on a flat reference: every default term is satisfied at the input.
    With Eq. 10's absolute bound its vertices moved (legs pulled towards 0.8 of the base)."""
    from polypat.optimization import optimize
    from polypat.patterns import generate

    mesh = generate(lattice.planar("tri", 6, 6), "3.12.12*")
    ref = lattice.planar(
        "tri", 24, 24, edge_length=0.6
    )  # well beyond the pattern: no boundary term
    res = optimize(mesh, ref, iterations=20)
    assert np.abs(res.mesh.vertices - mesh.vertices).max() < 1e-6 * mesh.mean_edge_length


def test_eq9_margin_is_relative_where_the_input_corners_are_thinner():
    """A kis pattern of a squashed triangle lattice (thin triangles, as an irregular base's boundary
    cells make) on its own flat plane: Eq. 9's corner margin 0.1 is above many input corners, which
    are bounded by 0.95 of their input value instead, so the already planar pattern stays put."""
    from polypat.optimization import optimize
    from polypat.patterns import generate

    base = lattice.planar("tri", 6, 6)
    base = base.with_vertices(
        base.vertices * [1.0, 0.2, 1.0]
    )  # twice its corner areas 0.081 (mean edges^2)
    mesh = generate(base, "3.12.12*")
    ref = lattice.planar("tri", 30, 30, edge_length=0.5)  # well beyond the pattern
    p, term = _problem("self-intersection", mesh, (ref.vertices, ref.faces))
    assert term.n_relative > 0
    res = optimize(mesh, ref, iterations=20)
    assert np.abs(res.mesh.vertices - mesh.vertices).max() < 1e-6 * mesh.mean_edge_length


def test_closeness_holds_vertices_beyond_the_reference_edge():
    """A vertex beyond the reference's boundary has its foot point on the boundary curve: the
    residual is its distance there (the tangent plane alone would let it slide away)."""
    from polypat.optimization import optimize

    from _surfaces import height_grid

    half = 3.5
    ref = height_grid(lambda x, y: 0.0 * x, half, 15)  # the flat square [-3.5, 3.5]^2
    mesh = lattice.planar("quad", 6, 6)  # 6 x 6 edges of length 1
    # the grid reaches 1 edge beyond the reference's right edge, bent down there (1 edge off)
    V = mesh.vertices.copy()
    V[:, 0] += half - V[:, 0].max() + 1.0
    V[:, 2] = -np.maximum(V[:, 0] - half, 0.0)
    mesh = mesh.with_vertices(V)
    p, term = _problem("closeness", mesh, ref)
    x = p.initial_x()
    p.update(x)
    r = term.residuals(x)[0][0]
    hit = p.reference.closest(p.vertices_of(x))
    beyond = p.vertices_of(x)[:, 0] > p.reference.V[:, 0].max() + 1e-9
    assert beyond.sum() == 7 and term.n_off_surface == 7
    assert np.allclose(
        np.abs(r[beyond]), hit.distances[beyond]
    )  # the distance, not its normal part
    assert np.allclose(r[~beyond], 0.0)
    assert _check_jacobian(p, term, seed=6) < 1e-6
    res = optimize(mesh, ref, iterations=40, boundary="free")
    assert res.initial_metrics.summary["closeness_max"] > 0.9
    assert res.metrics.summary["closeness_max"] < 0.1 and res.metrics.summary["n_flipped"] == 0


def test_boundary_vertices_may_not_cross_the_reference_edge():
    """Boundary vertices not held on the reference's boundary curve get an inequality: inside the
    edge it is inactive, a vertex pushed past the edge pays its distance beyond it."""
    from _surfaces import height_grid
    from polypat_plugins.energies.boundary import INSIDE_WEIGHT

    ref = height_grid(lambda x, y: 0.0 * x, 3.5, 15)  # the flat square [-3.5, 3.5]^2
    mesh = lattice.planar("quad", 6, 6)  # [-3, 3]^2: every boundary vertex 0.5 inside the edge
    for inner in ("slide", "free"):
        p, term = _problem("boundary", mesh, ref, inner=inner, follows=0.0)  # 'free' stays free
        assert term.info()["kept_inside"] == 24 and term.info()["on_reference_boundary"] == 0
        x = p.initial_x()
        p.update(x)
        assert p.energy(x)[0] == 0.0
        assert np.isclose(
            p.frame.scale, 1.0
        )  # unit edges: the normalized frame is the user's, shifted
        k = np.sqrt(INSIDE_WEIGHT)  # the inequality's rows weigh INSIDE_WEIGHT of the term's weight
        assert np.allclose(term.residuals(x)[1][0], 0.5 * k)
        side = np.flatnonzero(
            np.isclose(mesh.vertices[:, 0], 3.0) & np.isclose(mesh.vertices[:, 1], 0.0)
        )
        xb = x.copy()
        xb[p.vertex_cols(side)[0, 0]] += (
            0.8  # the middle of the right side, 0.3 beyond the edge at x = 3.5
        )
        p.update(xb)
        beyond = -term.residuals(xb)[1][0] / k
        assert np.isclose(beyond.max(), 0.3) and np.count_nonzero(beyond > 0) == 1
        own_line = 0.8**2 if inner == "slide" else 0.0  # 'slide' also holds it on its own line
        assert np.isclose(p.energy(xb)[0], INSIDE_WEIGHT * 0.3**2 + own_line)
        assert _check_jacobian(p, term, seed=8) < 1e-6


def test_edge_mode_holds_a_pattern_that_follows_the_reference_edge():
    """The 'edge' mode (inner='free') holds a pattern whose boundary runs along the reference's edge
    (median gap <= ``follows`` mean edges: bases from meshes end about half an edge inside) on its
    own boundary line, as 'guided' does; a pattern well inside the reference stays free."""
    from _surfaces import height_grid

    mesh = lattice.planar("quad", 6, 6)  # [-3, 3]^2
    for half, follows in ((3.5, True), (6.5, False)):  # gaps 0.5 and 3.5 mean edges
        p, term = _problem(
            "boundary", mesh, height_grid(lambda x, y: 0.0 * x, half, 15), inner="free"
        )
        assert term.follows_edge is follows
        assert term.info()["on_own_boundary"] == (24 if follows else 0)


def test_vertex_closest_is_one_query_per_update_round():
    """Closeness and the Eq. 9 reference normals share the round's vertex query: one warm-started
    reference query per round (before, the barycenters were a second one)."""
    mesh, ref = lifted(lattice.planar("quad", 4, 4), "positive", grid=30)
    frame = Frame.for_mesh(mesh)
    p = Problem(mesh, ReferenceSurface((frame.to_normalized(ref[0]), ref[1])), frame)
    reg = get_registry()
    for name in ("closeness", "self-intersection"):
        p.add_term(reg.get("energy", name).factory(p), 1.0)
    p.setup()
    calls = []
    query = p.reference.closest
    p.reference.closest = lambda P, **kw: calls.append(len(P)) or query(P, **kw)
    x = p.initial_x()
    for _ in range(2):
        x[p.blocks["vertices"].slice] += 1e-3  # the vertices move between rounds
        p.update(x)
    assert calls == [mesh.n_vertices, mesh.n_vertices]
    assert p.vertex_closest(x) is p.terms[0]._hit  # the same answer within the round
    p.update(x)  # a round at the same vertices (the solver's health check queried them) reuses it
    assert len(calls) == 2 and p.vertex_closest(x) is p.terms[0]._hit
    si = p.terms[1]
    nv = p.vertex_closest(x).normals
    for f in range(mesh.n_faces):  # the mean of the face's vertex normals, as oriented at the start
        n = nv[mesh.face(f)].sum(axis=0)
        assert np.allclose(si.n[f] * si._sign[f], n / np.linalg.norm(n))


def test_self_intersection_normal_of_a_face_across_a_crease_is_its_own():
    """A quad folded over a right-angle crease of the reference: its vertices' normals differ by
    90 degrees, so their mean is no surface normal; the face takes its barycenter's own."""
    from polypat import PolyMesh

    # the reference: the planes z = 0 (x < 0) and x = 0 (z < 0) ... an L-shaped profile in y
    V = np.array([[-2, -2, 0], [0, -2, 0], [0, 2, 0], [-2, 2, 0], [0, -2, -2], [0, 2, -2]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    quad = PolyMesh(
        np.array([[-1, -1, 0.05], [0.05, -1, -1], [0.05, 1, -1], [-1, 1, 0.05]]), [[0, 1, 2, 3]]
    )
    frame = Frame.for_mesh(quad)
    p = Problem(quad, ReferenceSurface((frame.to_normalized(V), F), smooth_normals=False), frame)
    si = get_registry().get("energy", "self-intersection").factory(p)
    p.add_term(si, 1.0)
    p.setup()
    x = p.initial_x()
    p.update(x)
    c = p.vertices_of(x).mean(axis=0)
    own = p.reference.closest(c[None]).normals[0]
    assert np.allclose(si.n[0] * si._sign[0], own)
    nv = p.vertex_closest(x).normals
    assert nv[0] @ nv[1] < 0.1  # the two sides' normals really are at right angles


def test_edge_proportion_bites_when_a_ratio_leaves_its_band():
    """Consecutive edges keep their input ratio within [r, 1/r] of it: shrinking the hexagons of a
    (3,4,6,4) pattern about their centers by a factor f shortens a square's hexagon side by f and
    lengthens its triangle side: on the flat pattern their ratio drops to 0.77 of its input value at
    f = 0.9 and to 0.27 at f = 0.5."""
    from _surfaces import expand

    mesh, ref = lifted(expand(lattice.planar("hex", 4, 4)), "positive", grid=30)
    hexes = np.flatnonzero(mesh.face_counts == 6)

    def energy(f, r):
        p, term = _problem("edge-proportion", mesh, ref, ratio=r)
        x = p.initial_x()
        V = p.vertices_of(x).copy()
        for h in hexes:
            vs = mesh.face(h)
            c = V[vs].mean(axis=0)
            V[vs] = c + f * (V[vs] - c)
        x[p.blocks["vertices"].slice] = V.ravel()
        return sum(float(np.sum(np.minimum(r_, 0.0) ** 2)) for r_, _ in term.residuals(x))

    assert energy(1.0, 0.6) == 0.0
    assert energy(0.9, 0.6) == 0.0
    assert energy(0.5, 0.6) > 0.0
    assert energy(0.9, 0.9) > 0.0

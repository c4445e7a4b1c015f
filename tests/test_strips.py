"""Strip decompositions: validity, coverage, the undecomposable patterns, seed and canonical strips."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import polypat
from polypat import lattice, strips
from polypat.errors import ConfigError


def _pattern(base, name, n=8):
    from polypat.patterns import generate

    return generate(lattice.planar(base, n, n), name)


DECOMPOSABLE = [
    ("hex", None),
    ("quad", None),
    ("tri", None),
    ("hex", "3.4.6.4"),
    ("hex", "4.6.12"),
    ("quad", "4.8.8"),
    ("quad", "4.8.8*"),
]


@pytest.mark.parametrize("base,name", DECOMPOSABLE)
def test_every_family_is_a_valid_decomposition_and_one_covers_the_pattern(base, name):
    mesh = lattice.planar(base, 8, 8) if name is None else _pattern(base, name)
    fams = strips.enumerate_decompositions(mesh)
    assert fams
    for dec in fams:
        res = strips.check(mesh, dec)
        assert res.valid, res.problems
        # disjoint and claiming exactly the faces listed
        allf = np.concatenate(dec.strips)
        assert len(allf) == len(np.unique(allf)) == res.covered
    ok, reason = strips.feasible(mesh.copy(metadata={}))  # decided combinatorially, not by the name
    assert ok, reason


@pytest.mark.parametrize("name", ["3.6.3.6", "3.12.12"])
def test_trihexagonal_and_truncated_hexagonal_report_no_decomposition(name):
    mesh = _pattern("hex", name)
    with pytest.raises(strips.NoDecomposition, match="no strip decomposition"):
        strips.decompose(mesh, "canonical")
    ok, reason = strips.feasible(mesh)
    assert not ok and name.split(".")[0] in reason or "(" in reason
    # without the pattern name the combinatorial test reaches the same verdict
    ok, reason = strips.feasible(mesh.copy(metadata={}))
    assert not ok, reason


def test_checker_rejects_bad_decompositions():
    mesh = lattice.planar("quad", 3, 3)  # faces row by row: 0 1 2 / 3 4 5 / 6 7 8
    good = strips.StripDecomposition([[0, 1, 2], [3, 4, 5]], [False, False], 9)
    assert strips.check(mesh, good).valid and not good.complete
    gap = strips.StripDecomposition([[0, 2]], [False], 9)
    assert "share no edge" in strips.check(mesh, gap).problems[0]
    overlap = strips.StripDecomposition([[0, 1], [1, 2]], [False, False], 9)
    assert "more than one strip" in strips.check(mesh, overlap).problems[0]
    u_turn = strips.StripDecomposition([[0, 1, 4, 3]], [False], 9)  # 0 and 3 share an edge
    assert "not a dual path" in strips.check(mesh, u_turn).problems[0]


def test_seed_strips_follow_the_seed_direction():
    mesh = lattice.planar("quad", 6, 4)  # 6 faces per row
    rows = strips.decompose(mesh, "seed", seed_face=7, direction=[1, 0, 0])
    assert rows.complete and rows.n_strips == 4
    assert all(len(np.unique(s // 6)) == 1 for s in rows.strips)
    cols = strips.decompose(mesh, "seed:7:y")
    assert cols.n_strips == 6 and all(len(np.unique(s % 6)) == 1 for s in cols.strips)
    with pytest.raises(ConfigError):
        strips.decompose(mesh, "seed:99:x")
    with pytest.raises(ConfigError):
        strips.parse_method("seed:1:sideways")


def _axes(mesh, dec):
    C = mesh.face_centroids
    ax = np.array([C[s[-1]] - C[s[0]] for s in dec.strips if len(s) >= 4])
    return ax / np.linalg.norm(ax, axis=1, keepdims=True)


def _cylinder(kind, n, along):
    """A lattice and a fine reference on a parabolic cylinder whose rulings run along x or y."""
    h = (lambda x, y: 0.15 * y * y) if along == "x" else (lambda x, y: 0.15 * x * x)
    return (
        lattice.lift(lattice.planar(kind, n, n), h),
        lattice.lift(lattice.planar("tri", 40, 40, edge_length=0.5), h),
    )


@pytest.mark.parametrize("kind,along", [("hex", "x"), ("quad", "x"), ("quad", "y")])
def test_canonical_strips_follow_the_rulings_of_a_cylinder(kind, along):
    mesh, ref = _cylinder(kind, 9, along)
    dec = strips.decompose(mesh, "canonical", reference=ref)
    assert strips.check(mesh, dec).valid and dec.complete
    ax = _axes(mesh, dec)
    assert len(ax) >= 3
    assert np.abs(ax[:, 0 if along == "x" else 1]).mean() > 0.95


def test_singularities_bend_or_end_strips_without_failing():
    # a quad grid with one quad split into two triangles and one into a pentagon + triangle
    base = lattice.planar("quad", 6, 6)
    faces = [list(f) for f in base.faces]
    a, b, c, d = faces[14]
    faces[14:15] = [[a, b, c], [a, c, d]]
    mesh = polypat.PolyMesh(base.vertices, faces)
    for method in ("canonical", "straight", "seed:0:x"):
        dec = strips.decompose(mesh, method)
        assert strips.check(mesh, dec).valid
        assert dec.complete


def test_decomposition_round_trips_through_face_data_and_usd(tmp_path):
    mesh = _pattern("hex", "3.4.6.4", n=5)
    dec = strips.decompose(mesh, "straight")
    tagged = dec.attach(mesh)
    np.testing.assert_array_equal(tagged.face_data["polypat:strip"], dec.face_strip)
    path = tmp_path / "strips.usda"
    polypat.save(path, tagged)
    back = strips.from_mesh(polypat.load(path))
    assert back.n_strips == dec.n_strips
    for s0, s1 in zip(dec.strips, back.strips):
        np.testing.assert_array_equal(s0, s1)


def test_cli_strips_and_symmetry(tmp_path, capsys):
    from polypat.cli import main

    mesh = _pattern("hex", "3.4.6.4", n=5)
    src = tmp_path / "p.usda"
    polypat.save(src, mesh)
    out, png = tmp_path / "s.usda", tmp_path / "s.png"
    assert (
        main(["strips", str(src), "--method", "seed:3:x", "-o", str(out), "--png", str(png)]) == 0
    )
    back = polypat.load(out)
    dec = strips.from_mesh(back)
    assert strips.check(back, dec).valid and dec.complete
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["strips", str(src), "--method", "feasible"]) == 0
    kag = tmp_path / "k.usda"
    polypat.save(kag, _pattern("hex", "3.6.3.6", n=4))
    capsys.readouterr()
    assert main(["strips", str(kag), "-o", str(tmp_path / "k2.usda")]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith("polypat: error:")
        and "no strip decomposition" in err
        and "Traceback" not in err
    )
    assert main(["strips", str(src), "--method", "seed:1:sideways", "-o", str(out)]) == 2
    assert main(["symmetry", "suggest", str(src), "--json"]) == 0
    import json

    sugg = json.loads(capsys.readouterr().out)["suggestions"]
    assert {s["kind"] for s in sugg} >= {"face"}
    conf = tmp_path / "c.usda"
    assert (
        main(
            ["symmetry", "configure", str(src), "--kind", "face", "--strips", "0", "-o", str(conf)]
        )
        == 0
    )
    from polypat import symmetry

    cfg = symmetry.from_mesh(polypat.load(conf))
    # with strips, the face symmetry brings the mirror pairs across each strip axis (section 3.3)
    assert cfg.kinds == ["face", "strip-mirror"] and cfg.n_pairs > 0 and cfg.strip_ids is not None
    assert cfg.anchor is None
    assert (
        main(["symmetry", "configure", str(src), "--kind", "face", "--anchor", "-o", str(conf)])
        == 0
    )
    cfg = symmetry.from_mesh(polypat.load(conf))  # the anchor travels with the configuration in USD
    assert cfg.anchor == symmetry.OPEN_ANCHOR and cfg.energy_terms()[-1][0] == "tangential-anchor"


def test_strip_edge_pairs_are_the_entry_and_exit_edges_of_strip_faces():
    mesh = lattice.planar("quad", 5, 3)
    dec = strips.decompose(mesh, "seed", seed_face=0, direction=[1, 0, 0])
    pairs = dec.edge_pairs(mesh)
    # inner faces of each 5-face row: 3 per row, their two vertical (rung) edges
    assert len(pairs) == 3 * 3
    e = mesh.halfedge_edge[pairs]
    V = mesh.vertices
    for a, b in e:
        for k in (a, b):
            d = V[mesh.edges[k, 1]] - V[mesh.edges[k, 0]]
            assert abs(d[0]) < 1e-12  # rungs of horizontal strips are vertical edges
    assert (mesh.corner_face[pairs[:, 0]] == mesh.corner_face[pairs[:, 1]]).all()


def test_cli_optimize_symmetry_strips_and_regularizer_options(tmp_path, capsys):
    import json

    from polypat.cli import main

    mesh = lattice.lift(_pattern("hex", "3.4.6.4", n=4), lambda x, y: 0.03 * x * x)
    ref = lattice.lift(lattice.planar("tri", 30, 30, edge_length=0.5), lambda x, y: 0.03 * x * x)
    src, rp = tmp_path / "p.usda", tmp_path / "ref.obj"
    polypat.save(src, mesh)
    polypat.save(rp, ref)
    capsys.readouterr()
    assert (
        main(
            [
                "optimize",
                str(src),
                "--reference",
                str(rp),
                "-o",
                str(tmp_path / "o.usda"),
                "--iterations",
                "3",
                "--symmetry",
                "face",
                "--strips",
                "canonical",
                "--euclidean",
                "--regularizer",
                "fairness",
                "--weight",
                "fairness=0.05",
                "-q",
                "--json",
            ]
        )
        == 0
    )
    rep = json.loads(capsys.readouterr().out)
    assert rep["weights"]["fairness"] == 0.05 and "symmetry-axial" in rep["weights"]
    terms = {t["name"]: t for t in rep["problem"]["terms"]}
    assert terms["symmetry-axial"]["euclidean"] is True
    assert (
        main(
            [
                "optimize",
                str(src),
                "--reference",
                str(rp),
                "-o",
                str(tmp_path / "o2.usda"),
                "--regularizer",
                "nope",
                "-q",
            ]
        )
        == 2
    )


# the patterns the greedy straight growth cannot decompose (section 3.3 says they admit many decompositions)
# ((4,8,8) and (4,8,8)* the greedy finds too; here they check the axis and ring constructions)
PROVENANCE = [
    ("hex", "3.4.6.4*"),
    ("hex", "4.6.12*"),
    ("hex", "4.6.12"),
    ("hex", "3.3.3.3.6"),
    ("quad", "4.8.8"),
    ("quad", "4.8.8*"),
]


@pytest.mark.parametrize("kind,name", PROVENANCE)
@pytest.mark.parametrize("where", ["planar", "torus"])
def test_provenance_strips_decompose_duals_bevel_and_snub_completely(kind, name, where):
    from polypat.patterns import generate

    base = lattice.planar(kind, 12, 12) if where == "planar" else lattice.torus(kind, 12, 12)
    mesh = generate(base, name)
    for method in ("tiles", "canonical"):
        dec = strips.decompose(mesh, method, require_complete=True)
        res = strips.check(mesh, dec)
        assert res.valid and res.complete, res.problems
        allf = np.concatenate(dec.strips)
        assert len(allf) == len(np.unique(allf)) == mesh.n_faces
        # no interior face is left as a one-face strip (those would not be strips in the paper's sense)
        assert dec.info["isolated"] == 0
        if where == "torus":  # (on a patch, a diagonal through a corner face is one face long)
            assert (dec.strip_lengths() >= 2).all()
    if name.endswith(
        "*"
    ):  # duals: each strip is the closed ring of the 6 or 12 corner tiles of one base face
        assert dec.closed.all() and dec.n_strips == base.n_faces
    ok, reason = strips.feasible(mesh)
    assert ok, reason


def test_forced_axes_give_the_diagonal_strips_of_488_on_a_torus():
    """(4,8,8) on a quad torus: of the four axis families of an octagon, two are the diagonals
    square-octagon-square covering every face with no one-face strip."""
    from polypat.patterns import generate
    from polypat_plugins.strips.tiles import axes

    mesh = generate(lattice.torus("quad", 8, 6), "4.8.8")
    octagon = int(np.flatnonzero(mesh.face_counts == 8)[0])
    fams = [axes(mesh, octagon, k) for k in range(4)]
    assert all(strips.check(mesh, d).valid and d.complete for d in fams)
    diagonal = [d for d in fams if d.info["isolated"] == 0]
    assert len(diagonal) == 2
    for d in diagonal:
        for s in d.strips:  # squares and octagons alternate along every diagonal strip
            deg = mesh.face_counts[s]
            assert (deg[:-1] != deg[1:]).all()
    # the other two start along octagon rows, which the squares cannot continue: interior one-face strips
    assert sorted(d.info["isolated"] > 0 for d in fams) == [False, False, True, True]


# --- strips that come round a tube and meet themselves (the twisted torus-knot tube, diagonal quad bases)


@functools.lru_cache(maxsize=None)
def _knot(faces, pattern):
    """A pattern on the torus-knot tube (diagonal quad base / hex base of about ``faces`` faces)."""
    from polypat import basemesh, surfaces
    from polypat.patterns import generate

    surf = surfaces.get("torus-knot")
    kind = "hex" if pattern in ("6.6.6", "3.4.6.4", "4.6.12", "3.4.6.4*", "4.6.12*") else "quad"
    base = basemesh.parametric_base(
        surf, kind, faces=faces, align="diagonal" if kind == "quad" else None
    )
    if pattern in ("4.4.4.4", "6.6.6"):
        return base, None
    ref = _knot_reference()
    return generate(base, pattern, reference=ref), ref


@functools.lru_cache(maxsize=None)
def _knot_reference():
    from polypat import surfaces

    return surfaces.get("torus-knot").mesh(64)


def _assert_strip_model(mesh, dec):
    """The strip model of polypat.strips, checked from its definition (independently of strips.check):
    disjoint strips; consecutive faces (and a loop's last and first) share an edge; in the dual graph
    induced by one strip's faces, an open strip has two ends of degree 1 and inner faces of degree 2,
    a loop has all degrees 2."""
    assert strips.check(mesh, dec).valid, strips.check(mesh, dec).problems
    allf = np.concatenate(dec.strips) if dec.strips else np.zeros(0, np.int64)
    assert len(allf) == len(np.unique(allf)) == int(dec.covered.sum())
    adj = mesh.face_adjacency
    adj = np.unique(np.sort(adj[adj[:, 0] != adj[:, 1]], axis=1), axis=0)
    pairs = set(map(tuple, adj.tolist()))
    sid = dec.face_strip
    inside = adj[
        (sid[adj[:, 0]] >= 0) & (sid[adj[:, 0]] == sid[adj[:, 1]])
    ]  # dual edges within one strip
    deg = np.bincount(inside.ravel(), minlength=mesh.n_faces)
    for s, (faces, cl) in enumerate(zip(dec.strips, dec.closed)):
        L = len(faces)
        steps = list(zip(faces[:-1].tolist(), faces[1:].tolist())) + (
            [(int(faces[-1]), int(faces[0]))] if cl else []
        )
        assert all((min(a, b), max(a, b)) in pairs for a, b in steps), f"strip {s} has a gap"
        assert not cl or L >= 3, f"strip {s}: a loop of {L} faces"
        want = [2] * L if cl else ([0] if L == 1 else [1] + [2] * (L - 2) + [1])
        assert deg[faces].tolist() == want, (
            f"strip {s} (closed={bool(cl)}, {L} faces) touches itself"
        )


@pytest.mark.parametrize(
    "faces,pattern,family", [(180, "4.8.8", 2), (180, "4.8.8*", 1), (360, "4.8.8", 0)]
)
def test_straight_strip_coming_round_the_knot_tube_closes_or_stops(faces, pattern, family):
    """Regression: the backward half of a strip came round the tube into its seed face, which already
    had its forward neighbour; the strip kept a last face next to the seed without being a loop
    ('not a dual path'). 180 requested faces (a 198-quad diagonal base) is the smallest base that
    showed it for (4,8,8) (none of 40, 44, ..., 176); 360 is the size first reported."""
    mesh, _ = _knot(faces, pattern)
    dec = strips.decompose(
        mesh, "straight", family=family
    )  # raised RuntimeError (invalid decomposition)
    _assert_strip_model(mesh, dec)
    assert dec.complete


def test_a_backward_walk_into_a_seed_without_forward_neighbour_closes_a_loop(monkeypatch):
    """Where a strip's forward step is taken, its backward walk round the tube may come back into the
    seed: that is a loop (closed=True, the seed last), not an open strip whose ends touch."""
    from polypat_plugins.strips.walk import StripGrower

    grown, grow = [], StripGrower.grow

    def record(self, f0, direction, owner):
        faces, closed = grow(self, f0, direction, owner)
        grown.append((int(f0), faces, closed))
        return faces, closed

    monkeypatch.setattr(StripGrower, "grow", record)
    mesh, _ = _knot(180, "4.8.8*")
    dec = strips.decompose(mesh, "straight", family=1)
    back = [
        (f0, faces) for f0, faces, closed in grown if closed and faces[-1] == f0 and faces[0] != f0
    ]
    assert back, "the input no longer exercises a loop closed by the backward walk"
    sid = dec.face_strip
    for f0, faces in back:
        s = int(sid[f0])
        np.testing.assert_array_equal(dec.strips[s], faces)
        assert dec.closed[s] and len(faces) > 2
    _assert_strip_model(mesh, dec)


# before the fix each of these but (180, 4.4.4.4) had an invalid or a dropped decomposition
KNOT_CASES = [
    (120, "4.8.8"),
    (180, "4.8.8"),
    (360, "4.8.8"),
    (180, "4.8.8*"),
    (180, "4.4.4.4"),
    (180, "6.6.6"),
    (180, "3.4.6.4"),
]


@pytest.mark.slow
@pytest.mark.parametrize("faces,pattern", KNOT_CASES)
def test_every_generator_returns_strips_on_the_knot_tube(faces, pattern):
    """Property: on the twisted knot tube every generator (each straight family, the tiles
    constructions, seeds through every edge of the central face and through faces all over the
    mesh, canonical, tiles) returns a decomposition of the strip model; for all-even patterns the
    forced-axis construction gives every family (a strip touching itself made it drop families)."""
    from polypat_plugins.strips.tiles import axes
    from polypat_plugins.strips.walk import central_face

    mesh, ref = _knot(faces, pattern)
    decs = list(strips.enumerate_decompositions(mesh))
    f0 = central_face(mesh)
    decs += [
        strips.decompose(mesh, "seed", seed_face=f0, edge=e)
        for e in range(int(mesh.face_counts[f0]))
    ]
    decs += [
        strips.decompose(mesh, "seed", seed_face=f, edge=0)
        for f in range(0, mesh.n_faces, mesh.n_faces // 10)
    ]
    decs += [strips.decompose(mesh, m, reference=ref) for m in ("canonical", "tiles")]
    for dec in decs:
        _assert_strip_model(mesh, dec)
    if not (mesh.face_counts % 2).any():
        fams = [axes(mesh, f0, k) for k in range(int(mesh.face_counts[f0]) // 2)]
        assert all(d is not None for d in fams)
        assert any(d.complete and d.info["isolated"] == 0 for d in fams)


def test_canonical_on_a_base_with_singularities_takes_the_construction_with_fewest_gaps():
    # (4,6,12) on the hex dual of an icosphere (12 pentagons): no construction is gap-free, and the
    # greedy along the (umbilic, ill-defined) curvature field isolated 48 interior faces where the
    # best tiles construction isolates 8; canonical kept the greedy because it only took gap-free ones
    import trimesh

    from polypat import basemesh
    from polypat.patterns import generate
    from polypat_plugins.strips.tiles import candidates

    ico = trimesh.creation.icosphere(subdivisions=1, radius=3.0)
    ref = polypat.PolyMesh(np.asarray(ico.vertices), np.asarray(ico.faces))
    mesh = generate(basemesh.centroid_dual(ref), "4.6.12")
    dec = strips.decompose(mesh, "canonical", reference=ref)
    assert strips.check(mesh, dec).valid and dec.complete
    fewest = min(int(d.info["isolated"]) for d in candidates(mesh))
    assert dec.info["isolated"] == fewest and dec.info["fallback"] == "tiles"


def _peel_by_definition(adj, faces, touches_boundary):
    """tiles._peel's rule spelt out: start at the face with the fewest neighbours left (interior after
    boundary, then the lowest index), grow to the candidate with the fewest, keep the path induced."""
    S, out = set(faces), []
    while S:
        start = min(S, key=lambda f: (len(adj[f] & S), not touches_boundary[f], f))
        path = [start]
        S.discard(start)
        while True:
            cand = [g for g in adj[path[-1]] & S if not (adj[g] & (set(path) - {path[-1]}))]
            if not cand:
                break
            path.append(min(cand, key=lambda g: (len(adj[g] & S), g)))
            S.discard(path[-1])
        out.append(path)
    return out


@pytest.mark.parametrize("seed", range(6))
def test_peel_follows_its_rule(seed):
    """The heap-based peel (linear in the faces; the min over all faces per path was quadratic) gives
    the paths of the rule, ties included."""
    from polypat_plugins.strips.tiles import _peel

    rng = np.random.default_rng(seed)
    n = 60
    adj = [set() for _ in range(n)]
    for a, b in rng.integers(0, n, (int(rng.integers(40, 140)), 2)):
        if a != b:
            adj[a].add(int(b))
            adj[b].add(int(a))
    tb = rng.random(n) < 0.3
    faces = [int(f) for f in rng.permutation(n)[: int(rng.integers(20, n))]]
    assert _peel(adj, faces, tb) == _peel_by_definition(adj, faces, tb)


def test_check_names_the_first_broken_pair_of_every_strip():
    mesh = _pattern("hex", "4.6.12", 6)
    dec = strips.decompose(mesh, "tiles")
    bad = [s.copy() for s in dec.strips]
    long = [i for i, s in enumerate(bad) if len(s) > 3][:3]
    for i in long:
        bad[i][[1, 2]] = bad[i][[2, 1]]
    res = strips.check(mesh, strips.StripDecomposition(bad, dec.closed.copy(), mesh.n_faces))
    assert not res.valid
    named = [int(p.split(":")[0].split()[1]) for p in res.problems if "share no edge" in p]
    assert named == sorted(long)


def test_reprs_say_what_they_are_without_the_arrays():
    from polypat import symmetry

    q = lattice.planar("quad", 4, 4)
    assert (
        repr(strips.decompose(q, "canonical"))
        == "<StripDecomposition canonical: 4 strips (0 closed), 16 of 16 faces>"
    )
    assert repr(symmetry.configure(q, "face")) == "<SymmetryConfig face: 16 centers, 32 pairs>"

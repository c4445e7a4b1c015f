"""Pattern generation: closed-form counts, vertex configurations, exact regularity,
boundary policy on open patches, singular bases, provenance, name resolution."""

from __future__ import annotations

import numpy as np
import pytest

from polypat import PolyMesh, lattice
from polypat.errors import PatternError
from polypat.patterns import (
    PATTERNS,
    canonical_pattern,
    configuration_counts,
    generate,
    list_patterns,
    vertex_fans,
)
from polypat.provenance import KIND_CODE, SOURCE_INDEX, SOURCE_KIND, TILE_TYPE
from polypat.registry import get_registry

OPERATORS = [
    "identity",
    "dual",
    "ambo",
    "truncate",
    "expand",
    "bevel",
    "snub",
    "join",
    "kis",
    "ortho",
    "meta",
    "gyro",
]
CHIRAL = {"snub", "gyro"}

# closed mesh: (V, E, F) from (V0, E0, F0), as in the notes
CLOSED = {
    "identity": lambda V, E, F: (V, E, F),
    "dual": lambda V, E, F: (F, E, V),
    "ambo": lambda V, E, F: (E, 2 * E, F + V),
    "truncate": lambda V, E, F: (2 * E, 3 * E, F + V),
    "expand": lambda V, E, F: (2 * E, 4 * E, V + E + F),
    "bevel": lambda V, E, F: (4 * E, 6 * E, V + E + F),
    "snub": lambda V, E, F: (2 * E, 5 * E, V + F + 2 * E),
    "join": lambda V, E, F: (V + F, 2 * E, E),
    "kis": lambda V, E, F: (V + F, 3 * E, 2 * E),
    "ortho": lambda V, E, F: (V + E + F, 4 * E, 2 * E),
    "meta": lambda V, E, F: (V + E + F, 6 * E, 4 * E),
    "gyro": lambda V, E, F: (V + F + 2 * E, 5 * E, 2 * E),
}


def corner_angle_sums(base: PolyMesh) -> np.ndarray:
    P = base.vertices
    a = P[base.face_indices[base.prev_corner]] - P[base.face_indices]
    b = P[base.halfedge_target] - P[base.face_indices]
    cos = (a * b).sum(1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return np.bincount(
        base.face_indices, weights=np.arccos(np.clip(cos, -1, 1)), minlength=base.n_vertices
    )


def base_counts(base: PolyMesh) -> dict:
    fans = vertex_fans(base)
    nfaces = np.diff(fans["offsets"])
    bnd = fans["boundary"]
    interior_v = (nfaces > 0) & ~bnd
    interior_e = base.edge_face_count == 2
    e = base.edges
    return dict(
        V0=base.n_vertices,
        E0=base.n_edges,
        F0=base.n_faces,
        H=base.n_corners,
        Vi=int(interior_v.sum()),
        Vb=int(bnd.sum()),
        Ei=int(interior_e.sum()),
        Eb=int((~interior_e).sum()),
        Vb1=int((bnd & (nfaces == 1)).sum()),
        Vc=int((bnd & (corner_angle_sums(base) < np.pi - 1e-9)).sum()),
        # for the dual with complete tiles only
        F_iv=int(np.unique(base.corner_face[interior_v[base.face_indices]]).size),
        E_iv=int((interior_e & (interior_v[e[:, 0]] | interior_v[e[:, 1]])).sum()),
    )


def open_counts(op: str, boundary: str, c: dict) -> tuple[int, int, int]:
    """(V, E, F) of ``op`` on an open base, as documented in the operator modules."""
    V0, E0, F0, H = c["V0"], c["E0"], c["F0"], c["H"]
    Vi, Vb, Ei, Eb, Vb1 = c["Vi"], c["Vb"], c["Ei"], c["Eb"], c["Vb1"]
    complete = {
        "identity": (V0, E0, F0),
        "dual": (c["F_iv"], c["E_iv"], Vi),
        "ambo": (E0, H, F0 + Vi),
        "truncate": (2 * E0, E0 + H, F0 + Vi),
        "expand": (H, H + 2 * Ei, F0 + Ei + Vi),
        "bevel": (2 * H, 2 * H + 2 * Ei, F0 + Ei + Vi),
        "snub": (H, H + 3 * Ei, F0 + 2 * Ei + Vi),
        "join": (V0 + F0 - Vb1, H - Vb1, Ei),
        "kis": (V0 + F0, E0 + H, H),
        "ortho": (V0 + E0 + F0, 2 * E0 + H, H),
        "meta": (V0 + E0 + F0, 2 * E0 + 2 * H, 2 * H),
        "gyro": (V0 + F0 + 2 * E0, 3 * E0 + H, H),
    }
    close = dict(complete)
    close.update(
        {
            "dual": (F0 + Eb + c["Vc"], E0 + Vb + c["Vc"], V0),
            "ambo": (E0 + c["Vc"], H + Vb + c["Vc"], F0 + V0),
            "truncate": (2 * E0 + c["Vc"], E0 + H + Vb + c["Vc"], F0 + V0),
            "expand": (H + Vb, H + 2 * Ei + Eb + 2 * Vb - Vb1, F0 + E0 + V0 - Vb1),
            "bevel": (2 * H + Vb, 2 * H + 2 * Ei + Eb + 2 * Vb, F0 + E0 + V0),
            "snub": (H + Vb, H + 3 * Ei + Eb + 2 * Vb - Vb1, F0 + 2 * Ei + Eb + Vi + Vb - Vb1),
            "join": (V0 + F0, H + Eb, E0),
        }
    )
    return (complete if boundary == "complete" else close)[op]


def vef(m: PolyMesh) -> tuple[int, int, int]:
    return m.n_vertices, m.n_edges, m.n_faces


def signed_areas_z(m: PolyMesh) -> np.ndarray:
    return m.face_vector_areas[:, 2]


def tile_shapes(m: PolyMesh, sel: np.ndarray):
    """Edge lengths and interior angles (in face order) of the faces ``sel`` (one degree)."""
    k = int(m.face_counts[sel[0]])
    assert np.all(m.face_counts[sel] == k)
    Q = m.vertices[m.face_indices[m.face_offsets[sel][:, None] + np.arange(k)]]
    e = np.roll(Q, -1, axis=1) - Q
    L = np.linalg.norm(e, axis=2)
    a = np.roll(e, 1, axis=1)
    cos = -(a * e).sum(2) / (np.linalg.norm(a, axis=2) * L)
    return L, np.arccos(np.clip(cos, -1, 1))


def has_ears(base: PolyMesh) -> bool:
    """A face with every vertex on the boundary: its ambo face tile would hang by corners only."""
    bnd = base.boundary_vertex_mask[base.face_indices]
    return bool(np.any(np.bincount(base.corner_face, weights=~bnd, minlength=base.n_faces) == 0))


def flip_edge(tris: np.ndarray, a: int, b: int) -> np.ndarray:
    """Flip the interior edge a-b of a consistently oriented triangle list."""
    tris = tris.copy()
    has_ab = [
        i for i, t in enumerate(tris) if any(t[j] == a and t[(j + 1) % 3] == b for j in range(3))
    ]
    has_ba = [
        i for i, t in enumerate(tris) if any(t[j] == b and t[(j + 1) % 3] == a for j in range(3))
    ]
    (i,), (k,) = has_ab, has_ba
    c = [x for x in tris[i] if x not in (a, b)][0]
    d = [x for x in tris[k] if x not in (a, b)][0]
    tris[i], tris[k] = (a, d, c), (d, b, c)
    return tris


@pytest.fixture(scope="module")
def singular_hex():
    """An open hex-dominant patch with two pentagons and two heptagons (dual of a flipped tri patch)."""
    tri = lattice.planar("tri", 7, 8)
    fans = vertex_fans(tri)
    interior = (np.diff(fans["offsets"]) > 0) & ~fans["boundary"]
    V = tri.vertices
    center = np.argmin(np.linalg.norm(V[:, :2], axis=1) + 1e9 * ~interior)
    nb = [v for v in tri.vertex_neighbors(center) if interior[v]]
    F = flip_edge(tri.faces_of_degree(3), int(center), int(nb[0]))
    flipped = PolyMesh(V, F)
    assert sorted(np.unique(flipped.vertex_degree[interior], return_counts=True)[0].tolist()) == [
        5,
        6,
        7,
    ]
    hexes = generate(flipped, "dual")
    hexes = PolyMesh(
        hexes.vertices,
        face_counts=hexes.face_counts,
        face_indices=hexes.face_indices,
        name="singular",
    )
    assert hexes.degree_histogram()[5] == 2 and hexes.degree_histogram()[7] == 2
    return hexes


@pytest.fixture(scope="module")
def goldberg():
    """A closed hex-dominant sphere with 12 pentagons (dual of a subdivided icosahedron)."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=2)
    g = generate(PolyMesh(ico.vertices, ico.faces), "dual")
    return PolyMesh(
        g.vertices, face_counts=g.face_counts, face_indices=g.face_indices, name="goldberg"
    )


# ------------------------------------------------------------------ registry and names
def test_operators_registered_through_entry_point():
    reg = get_registry()
    assert set(OPERATORS) <= set(reg.names("pattern"))
    for name in OPERATORS:
        assert reg.owner("pattern", name) == "patterns"
    assert reg.find("pattern", "e").name == "expand" and reg.find("pattern", "g").chiral


@pytest.mark.parametrize(
    "text, canon",
    [
        ("3.4.6.4", "3.4.6.4"),
        ("(3,4,6,4)", "3.4.6.4"),
        ("4.6.4.3", "3.4.6.4"),
        (" 3, 4, 6, 4 ", "3.4.6.4"),
        ("3^4.6", "3.3.3.3.6"),
        ("(3^4,6)", "3.3.3.3.6"),
        ("6.3.3.3.3", "3.3.3.3.6"),
        ("6^3", "6.6.6"),
        ("3^2.4.3.4", "3.3.4.3.4"),
        ("3.4.3.4.3", "3.3.4.3.4"),
        ("12.12.3", "3.12.12"),
        ("V4.8.8", "4.8.8*"),
        ("4.8.8*", "4.8.8*"),
        ("(3,4,6,4)*", "3.4.6.4*"),
        ("trihexagonal", "3.6.3.6"),
        ("Rhombitrihexagonal", "3.4.6.4"),
        ("truncated hexagonal", "3.12.12"),
        ("snub_hexagonal", "3.3.3.3.6"),
        ("Cairo tiling", "3.3.4.3.4*"),
        ("rhombille", "3.6.3.6*"),
        ("floret", "3.3.3.3.6*"),
        ("kisrhombille", "4.6.12*"),
        ("snub-square", "3.3.4.3.4"),
        ("truncated-square", "4.8.8"),
    ],
)
def test_canonical_pattern_names(text, canon):
    assert canonical_pattern(text) == canon


def test_canonical_pattern_rejects_non_patterns():
    assert canonical_pattern("3.4.5") is None
    assert canonical_pattern("pentagonal-mess") is None
    assert canonical_pattern("") is None


@pytest.mark.parametrize(
    "kind, pattern, operator",
    [
        ("hex", "6.6.6", "identity"),
        ("hex", "3.3.3.3.3.3", "dual"),
        ("hex", "3.6.3.6", "ambo"),
        ("hex", "3.12.12", "truncate"),
        ("hex", "3.4.6.4", "expand"),
        ("hex", "4.6.12", "bevel"),
        ("hex", "3.3.3.3.6", "snub"),
        ("hex", "3.6.3.6*", "join"),
        ("hex", "3.4.6.4*", "ortho"),
        ("hex", "4.6.12*", "meta"),
        ("hex", "3.3.3.3.6*", "gyro"),
        ("quad", "4.8.8", "truncate"),
        ("quad", "3.3.4.3.4", "snub"),
        ("quad", "4.8.8*", "kis"),
        ("quad", "cairo", "gyro"),
        ("tri", "3.12.12*", "kis"),
        ("tri", "6.6.6", "dual"),
        ("tri", "3.4.6.4", "expand"),
        ("hex", "a", "ambo"),
        ("quad", "dual", "dual"),
    ],
)
def test_target_pattern_picks_operator(kind, pattern, operator):
    out = generate(lattice.torus(kind, 4, 4), pattern)
    assert out.metadata["operator"] == operator
    assert out.metadata["base_kind"] == kind
    canon = canonical_pattern(pattern)
    if canon:
        assert out.metadata["pattern"] == canon


def test_pattern_the_base_cannot_give_lists_what_it_can():
    with pytest.raises(PatternError) as err:
        generate(lattice.planar("quad", 3, 3), "3.4.6.4")
    msg = str(err.value)
    assert "quad" in msg and "4.8.8" in msg and "3.3.4.3.4*" in msg and "hex or tri" in msg


def test_bad_requests_are_pattern_errors():
    base = lattice.planar("hex", 3, 3)
    with pytest.raises(PatternError, match="unknown pattern"):
        generate(base, "3.5.7")
    with pytest.raises(PatternError, match="hand"):
        generate(base, "snub", hand="up")
    with pytest.raises(PatternError, match="boundary"):
        generate(base, "snub", boundary="drop")
    with pytest.raises(PatternError, match="no option"):
        generate(base, "truncate", bogus=1)
    with pytest.raises(PatternError, match="ratio"):
        generate(base, "truncate", ratio=(0.1, 0.2))
    for op, bad in (("truncate", (0, 0.5, -1, 5)), ("expand", (0, 1, 1.5))):  # edges would collapse
        for r in bad:
            with pytest.raises(PatternError, match="must lie strictly between"):
                generate(base, op, ratio=r)
        with pytest.raises(PatternError, match="must lie strictly between"):
            generate(base, op, ratio={6: 0.0, 3: 0.2})
    mixed = PolyMesh(
        np.array(
            [
                [0, 0, 0],
                [1, 0, 0],
                [1, 1, 0],
                [0, 1, 0],
                [2, 0.5, 0.0],
                [1.2, 2, 0],
                [0.5, 2.5, 0],
                [-0.2, 2, 0],
            ]
        ),
        [[0, 1, 2, 3], [1, 4, 2], [2, 5, 6, 7, 3]],
    )
    with pytest.raises(PatternError, match="cannot tell"):
        generate(mixed, "3.4.6.4")
    assert generate(mixed, "expand").n_faces == 3 + 2  # operators by name still work
    bad = PolyMesh(np.eye(3), [[0, 1, 2], [0, 1, 2]])
    with pytest.raises(PatternError, match="not usable"):
        generate(bad, "ambo")


def test_list_patterns_rows():
    rows = list_patterns()
    pats = {r["pattern"] for r in rows}
    assert set(PATTERNS) == pats
    row = next(r for r in rows if r["pattern"] == "3.4.6.4")
    assert (
        row["operator"] == "expand"
        and row["bases"] == ["hex", "tri"]
        and row["name"] == "rhombitrihexagonal"
    )
    assert next(r for r in rows if r["pattern"] == "3.3.4.3.4*")["chiral"]


# ------------------------------------------------------------------ closed tori
@pytest.mark.parametrize("kind", ["hex", "quad", "tri"])
@pytest.mark.parametrize("op", OPERATORS)
def test_torus_counts_and_vertex_configuration(kind, op):
    base = lattice.torus(kind, 6, 4)
    hands = ("right", "left") if op in CHIRAL else ("right",)
    for hand in hands:
        out = generate(base, op, hand=hand)
        assert vef(out) == CLOSED[op](base.n_vertices, base.n_edges, base.n_faces)
        assert out.validate().ok and out.euler_characteristic == 0 and out.n_components == 1
        pattern = get_registry().find("pattern", op).produces.get(kind)
        if pattern is None:
            continue
        config = pattern.rstrip("*").split(".")
        if not pattern.endswith("*"):
            assert configuration_counts(out) == {pattern: out.n_vertices}
        else:  # Laves tiling: one face shape, vertex valences = the primal's face degrees
            assert set(out.face_counts.tolist()) == {len(config)}
            assert set(out.vertex_face_count.tolist()) == {int(c) for c in config}


@pytest.mark.parametrize("op", OPERATORS)
def test_closed_singular_sphere_counts(goldberg, op):
    # hex sphere with 12 pentagons, and a quad sphere (its ortho) with valence-3, -5 and -6 vertices
    quads = generate(goldberg, "ortho")
    quads = PolyMesh(quads.vertices, face_counts=quads.face_counts, face_indices=quads.face_indices)
    assert lattice.kind_of(quads) == "quad" and set(quads.vertex_face_count.tolist()) == {
        3,
        4,
        5,
        6,
    }
    for base in (goldberg, quads):
        out = generate(base, op)
        assert vef(out) == CLOSED[op](base.n_vertices, base.n_edges, base.n_faces)
        assert out.validate().ok and out.euler_characteristic == 2


# ------------------------------------------------------------------ regular planar lattices
REGULAR = [
    (k, op)
    for k in ("hex", "quad", "tri")
    for op in OPERATORS
    if get_registry().find("pattern", op).produces.get(k)
]


@pytest.mark.parametrize("kind, op", REGULAR)
def test_default_ratios_give_regular_or_congruent_tiles(kind, op):
    base = lattice.planar(kind, 4, 4)
    pattern = get_registry().find("pattern", op).produces[kind]
    boundary = "close" if (kind, op) == ("tri", "ambo") else "complete"  # tri patch ears, see ambo
    for hand in ("right", "left") if op in CHIRAL else ("right",):
        out = generate(base, op, hand=hand, boundary=boundary)
        assert np.all(signed_areas_z(out) > 1e-9)  # every tile counter-clockwise, none folded
        L_all = out.edge_lengths
        if (
            not pattern.endswith("*") and boundary == "complete"
        ):  # one edge length, regular polygons
            assert L_all.std() / L_all.mean() < 1e-12
        tiles = out.face_data[TILE_TYPE]
        for t in np.unique(tiles[~np.char.startswith(tiles, "boundary-")]):
            L, A = tile_shapes(out, np.flatnonzero(tiles == t))
            if not pattern.endswith("*"):
                assert L.std() / L.mean() < 1e-12, t
                assert np.abs(A - A.mean()).max() < 1e-12, t
            else:  # dual: congruent tiles (the same sorted side lengths and angles)
                Ls, As = np.sort(L, axis=1), np.sort(A, axis=1)
                assert (Ls.std(axis=0) / Ls.mean()).max() < 1e-12, t
                assert As.std(axis=0).max() < 1e-12, t
                assert A.max() < np.pi - 1e-3  # strictly convex corners


def test_naive_ratios_are_not_regular():
    base = lattice.planar("hex", 4, 4)
    L = generate(base, "truncate", ratio=1 / 3).edge_lengths
    assert L.std() / L.mean() > 0.05
    out = generate(base, "expand", ratio={6: 0.5})
    assert out.metadata["options"]["ratio"] == {"6": 0.5}
    assert out.edge_lengths.std() / out.edge_lengths.mean() > 0.05


def test_chirality_left_is_mirror_of_right():
    base = lattice.planar("hex", 3, 3)
    mirror = np.diag([-1.0, 1.0, 1.0])
    mirrored = base.with_vertices(base.vertices @ mirror).flipped()
    for op in ("snub", "gyro"):
        left = generate(base, op, hand="left")
        right_of_mirror = generate(mirrored, op, hand="right")
        a = np.round(left.vertices, 9)
        b = np.round(right_of_mirror.vertices @ mirror, 9)
        assert np.array_equal(np.unique(a, axis=0), np.unique(b, axis=0))
        right = generate(base, op, hand="right")
        assert not np.array_equal(
            np.unique(np.round(right.vertices, 9), axis=0), np.unique(a, axis=0)
        )


# ------------------------------------------------------------------ open patches
OPEN_BASES = {
    "hex": lambda: lattice.planar("hex", 5, 4),
    "quad": lambda: lattice.planar("quad", 4, 3),
    "tri": lambda: lattice.planar("tri", 4, 3),
    "dome": lambda: lattice.lift(lattice.planar("hex", 4, 4), lambda x, y: 0.08 * (x**2 + y**2)),
}


@pytest.mark.parametrize("name", list(OPEN_BASES))
@pytest.mark.parametrize("boundary", ["complete", "close"])
@pytest.mark.parametrize("op", OPERATORS)
def test_open_patch_counts_follow_boundary_policy(name, boundary, op):
    base = OPEN_BASES[name]()
    c = base_counts(base)
    if op == "ambo" and boundary == "complete" and has_ears(base):
        assert name == "tri"
        # the ears of a tri patch touch the rest only at a midpoint: refuse to cut them off
        with pytest.raises(PatternError, match="close"):
            generate(base, op, boundary=boundary)
        return
    out = generate(base, op, boundary=boundary)
    assert vef(out) == open_counts(op, boundary, c)
    assert out.validate().ok, out.validate().summary()
    assert out.n_components == 1
    assert out.euler_characteristic == 1  # still a disk
    tiles = out.face_data[TILE_TYPE]
    closed = np.char.startswith(tiles.astype(str), "boundary-")
    assert closed.any() == (
        boundary == "close"
        and op in {"dual", "ambo", "truncate", "expand", "bevel", "snub", "join"}
    )
    if name != "dome":
        assert np.all(signed_areas_z(out) > 0)


@pytest.mark.parametrize("op", ["ambo", "truncate", "expand", "bevel", "snub", "join"])
def test_every_interior_element_keeps_its_tile(op):
    base = OPEN_BASES["hex"]()
    c = base_counts(base)
    out = generate(base, op)
    kind, idx = out.face_data[SOURCE_KIND], out.face_data[SOURCE_INDEX]
    tiles = out.face_data[TILE_TYPE]
    per_face = np.bincount(idx[kind == KIND_CODE["face"]], minlength=base.n_faces)
    if op != "join":
        assert np.all(per_face == 1)
    edge_tiles = np.char.startswith(tiles.astype(str), "edge-")
    src_edge = np.where(
        kind == KIND_CODE["corner"], base.halfedge_edge[np.minimum(idx, base.n_corners - 1)], idx
    )
    got = np.unique(src_edge[edge_tiles])
    if op != "ambo" and op != "truncate":
        interior = np.flatnonzero(base.edge_face_count == 2)
        assert np.array_equal(got, interior)
        n_per_edge = 2 if op == "snub" else 1
        assert edge_tiles.sum() == n_per_edge * c["Ei"]
    if op != "join":
        assert (kind == KIND_CODE["vertex"]).sum() == c["Vi"]
    assert out.metadata["omitted_partial_tiles"]["vertex" if op != "join" else "edge"] > 0


def test_single_face_without_interior_needs_close():
    one = lattice.planar("hex", 1, 1)
    with pytest.raises(PatternError, match="close"):
        generate(one, "dual")
    out = generate(one, "dual", boundary="close")
    assert out.n_faces == 6 and out.validate().ok


# ------------------------------------------------------------------ singular bases
FACE_TILE_FACTOR = {"identity": 1, "ambo": 1, "truncate": 2, "expand": 1, "bevel": 2, "snub": 1}
CENTER_VALENCE_FACTOR = {"join": 1, "kis": 1, "ortho": 1, "meta": 2, "gyro": 1}


@pytest.mark.parametrize("boundary", ["complete", "close"])
@pytest.mark.parametrize("op", OPERATORS)
def test_singular_hex_base(singular_hex, op, boundary):
    base = singular_hex
    assert lattice.kind_of(base) == "hex"
    out = generate(base, op, boundary=boundary, hand="left" if op in CHIRAL else "right")
    assert out.validate().ok and out.n_components == 1
    assert vef(out) == open_counts(op, boundary, base_counts(base))
    kind, idx = out.face_data[SOURCE_KIND], out.face_data[SOURCE_INDEX]
    singular = np.flatnonzero(base.face_counts != 6)
    if op in FACE_TILE_FACTOR:
        sel = kind == KIND_CODE["face"]
        assert np.array_equal(
            out.face_counts[sel], FACE_TILE_FACTOR[op] * base.face_counts[idx[sel]]
        )
        tiles = set(out.face_data[TILE_TYPE][sel][np.isin(idx[sel], singular)].tolist())
        expect = {
            "identity": {"face-pentagon", "face-heptagon"},
            "truncate": {"face-decagon", "face-tetradecagon"},
        }
        assert tiles == expect.get(
            op, expect["identity"] if FACE_TILE_FACTOR[op] == 1 else expect["truncate"]
        )
    elif op in CENTER_VALENCE_FACTOR:
        vk, vi = out.vertex_data[SOURCE_KIND], out.vertex_data[SOURCE_INDEX]
        centers = np.flatnonzero(vk == KIND_CODE["face"])
        if op == "join" and boundary == "complete":  # no rhombi on boundary edges
            touches = np.zeros(base.n_faces, bool)
            touches[base.edge_faces[base.edge_face_count == 1, 0]] = True
            centers = centers[~touches[vi[centers]]]
            assert np.isin(singular, vi[centers]).all()
        assert np.array_equal(
            out.vertex_face_count[centers],
            CENTER_VALENCE_FACTOR[op] * base.face_counts[vi[centers]],
        )
    else:  # dual: singular faces become vertices of valence 5 and 7
        vk, vi = out.vertex_data[SOURCE_KIND], out.vertex_data[SOURCE_INDEX]
        sing_v = np.flatnonzero((vk == KIND_CODE["face"]) & np.isin(vi, singular))
        assert sorted(out.vertex_face_count[sing_v].tolist()) == [5, 5, 7, 7]


# ------------------------------------------------------------------ provenance
@pytest.mark.parametrize("op", OPERATORS)
def test_provenance_tags(op):
    base = OPEN_BASES["hex"]()
    out = generate(base, op, boundary="close")
    limits = {
        "vertex": base.n_vertices,
        "edge": base.n_edges,
        "face": base.n_faces,
        "corner": base.n_corners,
        "flag": 2 * base.n_corners,
    }
    for data, n in ((out.vertex_data, out.n_vertices), (out.face_data, out.n_faces)):
        kind, idx = data[SOURCE_KIND], data[SOURCE_INDEX]
        assert kind.dtype == np.int8 and len(kind) == n and len(idx) == n
        for name, code in KIND_CODE.items():
            sel = kind == code
            assert np.all((idx[sel] >= 0) & (idx[sel] < limits[name]))
    assert out.face_data[TILE_TYPE].dtype.kind == "U" and np.all(out.face_data[TILE_TYPE] != "")
    # vertices taken over from the base sit on their base vertex
    vk, vi = out.vertex_data[SOURCE_KIND], out.vertex_data[SOURCE_INDEX]
    sel = vk == KIND_CODE["vertex"]
    assert np.allclose(out.vertices[sel], base.vertices[vi[sel]])
    sel = vk == KIND_CODE["face"]
    assert np.allclose(out.vertices[sel], base.face_centroids[vi[sel]])
    sel = vk == KIND_CODE["edge"]
    e = base.edges[vi[sel]]
    assert np.allclose(out.vertices[sel], 0.5 * (base.vertices[e[:, 0]] + base.vertices[e[:, 1]]))
    # corner / flag vertices lie closest to their corner's base vertex, inside its face's reach
    for code, div in ((KIND_CODE["corner"], 1), (KIND_CODE["flag"], 2)):
        sel = np.flatnonzero(vk == code)
        if not len(sel):
            continue
        corner = vi[sel] // div
        P = out.vertices[sel]
        d_own = np.linalg.norm(P - base.vertices[base.face_indices[corner]], axis=1)
        d_next = np.linalg.norm(P - base.vertices[base.halfedge_target[corner]], axis=1)
        assert np.all(d_own < d_next + 1e-12) or code == KIND_CODE["flag"]
        assert np.all(d_own < base.mean_edge_length)
    assert out.metadata["operator"] == op and out.metadata["base_kind"] == "hex"
    assert "options" in out.metadata and out.metadata["boundary"] == "close"


def test_flag_tags_of_edge_points_name_the_nearer_end():
    base = OPEN_BASES["hex"]()
    for op in ("truncate", "gyro"):
        out = generate(base, op, boundary="close")
        vk, vi = out.vertex_data[SOURCE_KIND], out.vertex_data[SOURCE_INDEX]
        sel = np.flatnonzero(vk == KIND_CODE["flag"])
        corner, side = vi[sel] // 2, vi[sel] % 2
        v = base.face_indices[corner]
        edge_h = np.where(side == 0, corner, base.prev_corner[corner])
        e = base.edges[base.halfedge_edge[edge_h]]
        w = np.where(e[:, 0] == v, e[:, 1], e[:, 0])
        P = out.vertices[sel]
        assert np.all(
            np.linalg.norm(P - base.vertices[v], axis=1)
            < np.linalg.norm(P - base.vertices[w], axis=1)
        )
        assert len(np.unique(vi[sel])) == len(sel) == 2 * base.n_edges


# ------------------------------------------------------------------ reference projection
def test_reference_projection_moves_new_vertices_onto_the_surface():
    import trimesh

    from polypat.reference import ReferenceSurface

    sphere = trimesh.creation.icosphere(subdivisions=4, radius=5.0)
    ref = PolyMesh(sphere.vertices, sphere.faces)
    flat = lattice.planar("hex", 3, 3)
    P = flat.vertices.copy()
    P[:, 2] = np.sqrt(25.0 - P[:, 0] ** 2 - P[:, 1] ** 2)
    base = flat.with_vertices(ReferenceSurface(ref).closest(P).points)
    out = generate(base, "3.4.6.4", reference=ref)
    d = ReferenceSurface(ref).closest(out.vertices).distances
    assert d.max() < 1e-9
    plain = generate(base, "3.4.6.4")
    assert ReferenceSurface(ref).closest(plain.vertices).distances.max() > 1e-3
    assert out.metadata["projected"] == out.n_vertices
    out = generate(base, "3.6.3.6*", reference=ref)  # base vertices stay where they are
    vk, vi = out.vertex_data[SOURCE_KIND], out.vertex_data[SOURCE_INDEX]
    sel = vk == KIND_CODE["vertex"]
    assert np.array_equal(out.vertices[sel], base.vertices[vi[sel]])


# ------------------------------------------------------------------ a real remeshed base
@pytest.fixture(scope="module")
def remeshed_cap():
    """An isotropically remeshed open spherical cap (tri) and its centroid dual (hex-dominant)."""
    gpy = pytest.importorskip("gpytoolbox")
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=3, radius=3.0)
    keep = ico.vertices[ico.faces].mean(axis=1)[:, 2] > 0.5
    cap = PolyMesh(ico.vertices, ico.faces[keep]).repaired()
    V, F = gpy.remesh_botsch(
        np.array(cap.vertices, order="C"),
        np.array(cap.face_indices.reshape(-1, 3), dtype=np.int32, order="C"),
        i=5,
        h=0.6,
        project=True,
    )
    tri = PolyMesh(np.asarray(V, float), np.asarray(F, np.int64)).repaired()
    hexes = generate(tri, "dual")
    hexes = PolyMesh(hexes.vertices, face_counts=hexes.face_counts, face_indices=hexes.face_indices)
    return tri, hexes


@pytest.mark.parametrize("op", OPERATORS)
def test_remeshed_hex_dominant_cap(remeshed_cap, op):
    tri, hexes = remeshed_cap
    hist = hexes.degree_histogram()
    assert lattice.kind_of(hexes) == "hex" and hist.get(5, 0) > 0 and hist.get(7, 0) > 0
    for base in (hexes, tri):
        for boundary in ("complete", "close"):
            if op == "ambo" and boundary == "complete" and has_ears(base):
                with pytest.raises(PatternError, match="pieces") as exc:
                    generate(base, op, boundary=boundary)
                # the remedy for every entry point (it named only the Python keyword)
                assert "polypat pattern --boundary close" in str(exc.value)
                continue
            out = generate(base, op, boundary=boundary)
            assert out.validate().ok and out.n_components == 1
            assert vef(out) == open_counts(op, boundary, base_counts(base))


def test_right_hand_turns_face_tiles_counter_clockwise():
    import polypat

    assert polypat.generate is generate and polypat.list_patterns is list_patterns
    base = lattice.planar("hex", 3, 3)
    for hand, sign in (("right", 1), ("left", -1)):
        out = generate(base, "snub", hand=hand)
        kind = out.face_data[SOURCE_KIND]
        vk, vi = out.vertex_data[SOURCE_KIND], out.vertex_data[SOURCE_INDEX]
        assert np.all(vk == KIND_CODE["corner"])
        c = base.face_centroids[base.corner_face[vi]]
        a, b = base.vertices[base.face_indices[vi]] - c, out.vertices - c
        turn = np.arctan2(np.cross(a, b)[:, 2], (a * b).sum(1))
        assert np.all(sign * turn > 0.05), hand
        assert np.count_nonzero(kind == KIND_CODE["face"]) == base.n_faces


def test_tiles_touching_at_a_point_get_separate_vertices():
    """Two holes next to one edge: with complete tiles only, the two face tiles at that edge meet
    only at its midpoint; the vertex is split per fan so the mesh stays manifold (and connected)."""
    base = lattice.planar("hex", 7, 7)
    C, M = base.face_centroids, base.vertex_face_matrix.tocsr()
    e = next(
        int(e)
        for e in np.flatnonzero(base.edge_face_count == 2)
        if np.linalg.norm(C[base.edge_faces[e]], axis=1).max() < 3
    )
    f, g = base.edge_faces[e]
    holes = [
        int(x)
        for v in base.edges[e]
        for x in M.indices[M.indptr[v] : M.indptr[v + 1]]
        if x not in (f, g)
    ]
    keep = np.ones(base.n_faces, bool)
    keep[holes] = False
    holed = base.submesh(keep)
    assert holed.euler_characteristic == -1
    c = base_counts(holed)
    bv = holed.boundary_vertex_mask
    pinches = int(
        ((holed.edge_face_count == 2) & bv[holed.edges[:, 0]] & bv[holed.edges[:, 1]]).sum()
    )
    assert pinches >= 1
    out = generate(holed, "ambo")
    assert out.metadata["pinched_vertices_split"] == pinches
    assert vef(out) == (c["E0"] + pinches, c["H"], c["F0"] + c["Vi"])
    assert out.validate().ok and out.n_components == 1
    closed = generate(holed, "ambo", boundary="close")
    assert "pinched_vertices_split" not in closed.metadata and closed.validate().ok


@pytest.mark.parametrize("kind", ["hex", "quad", "tri"])
@pytest.mark.parametrize("op", ["dual", "ambo", "truncate"])
def test_closed_vertex_tiles_stay_convex(kind, op):
    """Closing tiles take the boundary vertex only where the boundary turns convexly."""
    base = lattice.planar(kind, 4, 4)
    out = generate(base, op, boundary="close")
    P = out.corner_points
    turn = np.cross(P - P[out.prev_corner], P[out.next_corner] - P)[:, 2]
    assert turn.min() > 1e-9
    if (
        kind == "hex" and op != "dual"
    ):  # boundary vertices with all three edges: the regular triangle
        tiles = out.face_data[TILE_TYPE]
        L, A = tile_shapes(out, np.flatnonzero(tiles == "boundary-vertex-triangle"))
        full = np.abs(L - L.mean(axis=1, keepdims=True)).max(axis=1) < 1e-12
        fans = vertex_fans(base)
        assert full.sum() == np.sum(fans["boundary"] & (np.diff(fans["offsets"]) == 2)) > 0
        ref = tile_shapes(out, np.flatnonzero(tiles == "vertex-triangle"))[0]
        assert np.allclose(L[full], ref[0, 0])


def test_a_plugin_cannot_take_over_a_builtin_pattern():
    import types

    from polypat import PatternDescriptor, hookimpl
    from polypat.patterns import resolve
    from polypat.registry import Registry

    class Other:
        def apply(self, base, **options):
            return base

    plugin = types.SimpleNamespace()
    plugin.polypat_register_patterns = hookimpl(
        lambda: [
            PatternDescriptor(
                name="aaa-other",
                description="x",
                factory=Other,
                produces={"hex": "3.4.6.4", "quad": "3.4.6.4"},
            )
        ]
    )
    reg = Registry(autoload=False)
    reg.register(plugin, "aaa-plugin")
    assert resolve("3.4.6.4", "hex", registry=reg)[0].name == "expand"
    assert resolve("3.4.6.4", "quad", registry=reg)[0].name == "aaa-other"
    assert resolve("aaa-other", "hex", registry=reg)[0].name == "aaa-other"


@pytest.mark.parametrize("op", OPERATORS)
def test_carried_uv_is_the_pattern_of_the_parameter_domain(op):
    """A base laid out in (u, v) and lifted by a nonlinear X(u, v): the carried uv of the
    pattern equals the pattern generated in the flat (u, v) domain (exact 2D ratios)."""
    flat = lattice.planar("hex", 4, 3)
    uv = flat.vertices[:, :2]
    X = np.stack(
        [uv[:, 0] + 0.1 * uv[:, 1] ** 2, np.sin(uv[:, 1]), 0.2 * uv[:, 0] * uv[:, 1]], axis=1
    )
    lifted = PolyMesh(
        X,
        face_counts=flat.face_counts,
        face_indices=flat.face_indices,
        vertex_data={"polypat:uv": uv},
    )
    for boundary in ("complete", "close"):
        ref = generate(flat, op, boundary=boundary, base_kind="hex")
        out = generate(lifted, op, boundary=boundary, attributes=["polypat:uv"])

        # match vertices by provenance (closed boundary tiles may take different corners: the
        # convexity of the boundary is judged on the real geometry)
        def key(m):
            return m.vertex_data[SOURCE_KIND].astype(np.int64) * 10**6 + m.vertex_data[SOURCE_INDEX]

        common, i, j = np.intersect1d(key(out), key(ref), return_indices=True)
        assert len(common) >= 0.9 * ref.n_vertices
        assert np.allclose(out.vertex_data["polypat:uv"][i], ref.vertices[j, :2], atol=1e-12)
        if boundary == "complete":
            assert np.array_equal(out.face_indices, ref.face_indices)
        assert not np.allclose(out.vertices[i], ref.vertices[j])
    with pytest.raises(PatternError, match="no vertex attribute"):
        generate(lifted, op, attributes=["nope"])

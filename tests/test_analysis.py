"""Section 3 of the paper (polypat.analysis): lifting, consistency, deformation, symmetries."""

from __future__ import annotations

import numpy as np
import pytest

import polypat
from polypat import lattice
from polypat.analysis import (
    AnalysisError,
    InvalidStripError,
    Paraboloid,
    conic_fit,
    consistency,
    deform,
    lift,
    strip_decomposability,
)
from polypat.analysis import survival as asym
from polypat.metrics import planarity
from polypat.patterns import PATTERNS

#: patterns the strip deformation makes exactly consistent, with the base, the strip
#: angle (degrees, tiling frame) and the tile classes whose centers must move
DEFORMABLE = {
    "6.6.6": ("hex", 0.0, None),
    "4.4.4.4": ("quad", 0.0, None),
    "4.8.8": ("quad", 45.0, None),
    "3.4.6.4": ("hex", 0.0, ["vertex-triangle"]),
}


def _patch(pattern: str, n: int = 3) -> polypat.PolyMesh:
    for base in ("hex", "quad", "tri"):
        try:
            return polypat.generate(lattice.planar(base, n, n), pattern)
        except polypat.PolypatError:
            continue
    pytest.skip(f"no planar base generates {pattern}")


def _deform(pattern, k1, k2, n=3, **kw):
    base, angle, free = DEFORMABLE[pattern]
    mesh = polypat.generate(lattice.planar(base, n, n), pattern)
    # the flatter principal direction along the strips
    axes = angle if abs(k1) <= abs(k2) else angle - 90.0
    return mesh, deform(mesh, Paraboloid(k1, k2, np.radians(axes)), "canonical", free=free, **kw)


def _corner_turns(mesh, P):
    """(C,) z of the cross product at every corner (> 0 convex, < 0 reflex for ccw faces)."""
    a = P[mesh.face_indices[mesh.prev_corner]]
    b = P[mesh.face_indices]
    c = P[mesh.face_indices[mesh.next_corner]]
    u, v = b - a, c - b
    return (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]) / (
        np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1)
    )


def _random_curvature(rng, sign):
    k2 = rng.uniform(0.3, 2.0) * rng.choice([-1, 1])
    k1 = sign * np.sign(k2) * rng.uniform(0.1, 0.9) * abs(k2)
    return k1, k2


# ------------------------------------------------------------------ paraboloid basics
def test_paraboloid_kinds_directions_and_form():
    P = Paraboloid(0.5, 2.0, np.radians(30))
    assert P.kind == "elliptic" and not P.rotational
    xy = np.array([[0.3, -1.2]])
    local = xy @ P.axes.T  # principal coordinates
    assert np.allclose(P.height(xy), 0.5 * local[:, 0] ** 2 + 2.0 * local[:, 1] ** 2)
    assert Paraboloid(0.0, 1.0).kind == "cylindrical"
    H = Paraboloid(-1.0, 4.0, 0.3)
    assert H.kind == "hyperbolic"
    for a in H.asymptotic_directions():
        assert abs(H.metric(a, a)) < 1e-12 and H.is_asymptotic(a)
    d = np.array([np.cos(0.7), np.sin(0.7)])
    assert abs(H.metric(H.conjugate(d), d)) < 1e-12
    with pytest.raises(AnalysisError):
        Paraboloid(0.0, 0.0)


# ----------------------------------------------------- Appendix theorem: consistent <=> planar
CYCLIC = [p for p in PATTERNS]


@pytest.mark.parametrize("pattern", CYCLIC)
def test_affine_image_of_every_pattern_is_consistent_and_lifts_planar(pattern):
    """Elliptic case, every pattern: Q^(-1/2) maps circles to the metric's conics, so an
    orthogonal circle pattern becomes consistent; its lift must be exactly planar. Patterns
    whose tiles are not cyclic (rhombille, floret, Cairo) must be caught as inconsistent."""
    mesh = _patch(pattern)
    rng = np.random.default_rng(abs(hash(pattern)) % 2**32)
    cyclic = conic_fit(mesh, Paraboloid(1.0, 1.0)).residual.max() < 1e-12
    for _ in range(2):
        k1, k2 = _random_curvature(rng, +1)
        par = Paraboloid(k1, k2, rng.uniform(0, np.pi))
        w, U = np.linalg.eigh(par.Q)
        A = U @ np.diag(1 / np.sqrt(np.abs(w))) @ U.T  # A^T Q A = +-I
        xy = mesh.vertices[:, :2] @ A.T
        flat = mesh.with_vertices(np.column_stack([xy, np.zeros(len(xy))]))
        rep = consistency(flat, par)
        pl = planarity(lift(flat, par)).max()
        if cyclic:
            assert rep.consistent, rep.summary()
            assert pl < 1e-12
        else:
            assert not rep.consistent
            assert pl > 1e-3


@pytest.mark.parametrize("sign", [+1, 0, -1], ids=["elliptic", "cylindrical", "hyperbolic"])
@pytest.mark.parametrize("pattern", sorted(DEFORMABLE))
def test_deformed_tiling_is_consistent_and_lifts_exactly_planar(pattern, sign):
    rng = np.random.default_rng(7 + sign + len(pattern))
    k1, k2 = _random_curvature(rng, sign)
    if sign == 0:
        k1 = 0.0
    mesh, D = _deform(pattern, k1, k2)
    assert D.consistent, D.problems
    assert D.report.consistent, D.report.summary()
    assert planarity(D.lifted).max() < 1e-12
    # before: the same tiling lifted without deformation is clearly not planar
    # (squares are rectangles: already consistent for axis-aligned paraboloids)
    if pattern != "4.4.4.4":
        assert planarity(lift(mesh, D.paraboloid)).max() > 1e-3
    # Corollary 2: the conic centers fitted to the lifted faces reproduce the fixed dual centers
    if D.paraboloid.kind != "cylindrical":
        fit = conic_fit(D.mesh, D.paraboloid)
        assert np.abs(fit.centers - D.centers).max() < 1e-9


def test_nonplanarity_vanishes_as_the_deformation_is_applied():
    mesh, D = _deform("6.6.6", -0.4, 1.0)
    P0, P1 = mesh.vertices[:, :2], D.mesh.vertices[:, :2]
    vals = []
    for a in (0.0, 0.5, 0.9, 0.99, 1.0):
        vals.append(planarity(lift(mesh, D.paraboloid, P0 + a * (P1 - P0))).max())
    assert vals[0] > 1e-2
    assert all(x > y for x, y in zip(vals, vals[1:]))
    assert vals[-1] < 1e-12
    # and the per-edge table of the undeformed tiling shows the defects
    rep = consistency(mesh, D.paraboloid, centers=D.centers)
    assert not rep.consistent and np.abs(rep.conjugacy).max() > 1e-2


@pytest.mark.parametrize("kind", ["hex", "quad", "tri"])
def test_regular_tilings_on_rotational_paraboloid_need_no_deformation(kind):
    mesh = lattice.planar(kind, 3, 3)
    par = Paraboloid(0.7, 0.7, 0.4)
    rep = consistency(mesh, par)
    assert rep.consistent
    # the rotational metric is a multiple of the Euclidean one: primal and dual orthogonal
    assert np.abs(consistency(mesh, Paraboloid(1.0, 1.0)).conjugacy).max() < 1e-12
    assert planarity(lift(mesh, par)).max() < 1e-12
    D = deform(mesh, par, 17.0)
    assert D.consistent and np.abs(D.displacement).max() < 1e-12
    # a bowl opening downwards too (its path from the rotational paraboloid must not pass the plane)
    D = deform(mesh, Paraboloid(-0.7, -0.7, 0.4), 17.0)
    assert D.consistent and np.abs(D.displacement).max() < 1e-12
    assert deform(lattice.planar("hex", 3, 3), Paraboloid(-1.0, -0.5), 0.0).consistent


@pytest.mark.parametrize("pattern", ["6.6.6", "3.4.6.4", "4.8.8"])
def test_cylinder_strips_run_along_the_ruling(pattern):
    mesh, D = _deform(pattern, 0.0, 1.3)
    r = D.paraboloid.ruling()
    P, C = D.mesh.vertices[:, :2], D.centers
    ef = D.mesh.edge_faces
    inner = (ef[:, 0] >= 0) & (ef[:, 1] >= 0)
    e = D.mesh.edges[inner]
    p = P[e[:, 1]] - P[e[:, 0]]
    c = C[ef[inner, 1]] - C[ef[inner, 0]]

    def along(v):
        return np.abs(v[:, 0] * r[1] - v[:, 1] * r[0]) <= 1e-9 * np.linalg.norm(v, axis=1)

    assert np.all(along(p) | along(c))  # either the primal or the dual edge is a ruling
    # the dual edges along the ruling chain the tiles into strips (at most 2 strip neighbours)
    nb = np.bincount(ef[inner][along(c)].ravel(), minlength=D.mesh.n_faces)
    assert nb.max() <= 2 and (nb > 0).mean() > 0.5
    # primal vertices lie on few lines parallel to the ruling (primal rulings)
    n = np.array([-r[1], r[0]])
    levels = np.unique(np.round(P @ n, 9))
    assert len(levels) < 0.25 * D.mesh.n_vertices


@pytest.mark.parametrize("pattern", ["6.6.6", "3.4.6.4", "4.8.8"])
def test_hyperbolic_tiles_with_more_than_four_vertices_become_nonconvex(pattern):
    for k1, reflex_expected in ((0.4, False), (-0.4, True)):
        mesh, D = _deform(pattern, k1, 1.0)
        assert D.consistent
        turns = _corner_turns(D.mesh, D.mesh.vertices[:, :2])
        has_reflex = np.zeros(D.mesh.n_faces, bool)
        np.logical_or.at(has_reflex, D.mesh.corner_face, turns < -1e-9)
        big = D.mesh.face_counts > 4
        assert has_reflex[~big].sum() == 0
        if reflex_expected:
            assert has_reflex[big].all()
        else:
            assert not has_reflex.any()


def test_asymptotic_strip_direction_is_rejected():
    mesh = lattice.planar("hex", 2, 2)
    par = Paraboloid(-1.0, 1.0)
    with pytest.raises(InvalidStripError, match="asymptotic"):
        deform(mesh, par, 45.0)
    with pytest.raises(InvalidStripError):
        deform(mesh, Paraboloid(-1.0, 4.0, 0.2), np.degrees(0.2 + np.arctan(0.5)))


def test_not_strip_decomposable_patterns():
    for name in ("3.6.3.6", "3.12.12"):
        ok, why = strip_decomposability(name)
        assert not ok and "strip" in why and name.split(".")[1] in why
        ok, _ = strip_decomposability(_patch(name, 2))
        assert not ok
    for name in DEFORMABLE:
        assert strip_decomposability(name)[0]
    # the construction as written (all dual centers fixed) has no exact solution for them
    mesh = _patch("3.6.3.6", 2)
    D = deform(mesh, Paraboloid(0.5, 1.0, np.radians(30)), free=None)
    assert not D.consistent and D.residual > 1e-3
    # letting the (3,12,12) triangle centers move gives exact planarity on a hyperbolic
    # paraboloid, but only with overlapping tiles: reported, not returned as valid
    D = deform(_patch("3.12.12", 3), Paraboloid(-0.5, 1.0), free=["vertex-triangle"])
    assert D.residual < 1e-12 and not D.consistent
    assert any(p.startswith("folded") for p in D.problems)


def test_4_6_12_needs_moving_hexagon_centers_on_the_cylinder():
    """Fig. 9: with all centers fixed the (4,6,12) tiling has no consistent deformation;
    letting the hexagon centers slide along the move direction fixes it (cylinder)."""
    mesh = _patch("4.6.12", 2)
    par = Paraboloid(0.0, 1.0)
    assert not deform(mesh, par, free=None).consistent
    D = deform(mesh, par, free=["vertex-hexagon"])
    assert D.consistent and planarity(D.lifted).max() < 1e-12
    moved = np.abs(D.centers - conic_fit(mesh, Paraboloid(1, 1)).centers).max(axis=1) > 1e-9
    assert set(np.asarray(D.mesh.face_data["polypat:tile_type"])[moved]) == {"vertex-hexagon"}


# ------------------------------------------------------------------------------ symmetries
def test_symmetry_survival_hexagons():
    res = asym.analyze_pattern("6.6.6", size=3)
    tab = res["table"]
    assert all(res["cases"][c]["consistent"] for c in ("elliptic", "cylindrical", "hyperbolic"))
    for case in ("elliptic", "cylindrical", "hyperbolic"):
        assert tab.survives("face", case)
        assert tab.survives("edge-midpoint", case)
        # the plane through a rail edge (between two strips) is no symmetry plane any more
        assert not tab.survives("edge", case, "face-hexagon|face-hexagon@rail")
    assert ("face", "face-hexagon") in tab.invariant()
    # the undeformed tiling on the rotational paraboloid keeps every edge reflection
    assert tab.survives("edge", "rotational")


def test_suggest_feeds_symmetry_suggestions():
    mesh = polypat.generate(lattice.planar("hex", 3, 3), "6.6.6")
    sug = asym.suggest(mesh)
    assert sug and sug[0]["kind"] == "face" and sug[0]["centers"] == mesh.n_faces
    assert all(s["kind"] != "edge" for s in sug)  # rail edges lose it; without strips no edge kind
    assert asym.suggest(_patch("3.6.3.6", 2)) == []


@pytest.mark.parametrize("pattern", ["6.6.6", "4.8.8", "3.6.3.6"])
def test_pattern_invariants_are_the_tables_invariant(pattern):
    """suggest's shortcut (cases tried up to the first inconsistent one) reads the same invariant."""
    assert asym.pattern_invariants(pattern) == tuple(asym.pattern_table(pattern).invariant())


def test_disk_cache_computes_once_and_survives_bad_files(tmp_path, monkeypatch):
    from polypat import _disk_cache as dc

    src = tmp_path / "code.py"
    src.write_text("x = 1\n")
    calls = []

    def compute():
        calls.append(1)
        return [("face", "hexagon")]

    monkeypatch.setenv("POLYPAT_CACHE_DIR", str(tmp_path / "cache"))
    assert dc.cached("ns", "k", [src], compute) == [["face", "hexagon"]]  # as JSON returns it
    assert dc.cached("ns", "k", [src], compute) == [["face", "hexagon"]] and len(calls) == 1
    files = list((tmp_path / "cache").glob("ns-*.json"))
    assert len(files) == 1
    files[0].write_text("{not json")  # a corrupt file is computed over and rewritten
    assert dc.cached("ns", "k", [src], compute) == [["face", "hexagon"]] and len(calls) == 2
    assert dc.cached("ns", "k", [src], compute) and len(calls) == 2
    src.write_text("x = 2\n")  # changed code: another fingerprint, computed anew
    assert dc.cached("ns", "k", [src], compute) and len(calls) == 3
    assert len(list((tmp_path / "cache").glob("ns-*.json"))) == 2
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("POLYPAT_CACHE_DIR", str(blocker / "sub"))  # cannot be created: no caching
    assert dc.cached("ns", "k", [src], compute) and len(calls) == 4
    monkeypatch.setenv("POLYPAT_CACHE_DIR", "")  # switched off
    assert dc.cache_dir() is None and dc.cached("ns", "k", [src], compute) and len(calls) == 5


def test_pattern_invariants_are_read_back_from_the_disk_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("POLYPAT_CACHE_DIR", str(tmp_path))
    asym.pattern_invariants.cache_clear()
    first = asym.pattern_invariants("6.6.6")
    (path,) = tmp_path.glob("symmetry-invariants-*.json")
    assert "6.6.6|3" in path.read_text()
    asym.pattern_invariants.cache_clear()
    assert asym.pattern_invariants("6.6.6") == first and first  # the hexagons' face symmetry
    path.write_text('{"6.6.6|3": [["face", "read-from-disk"]]}')  # what a later process finds there
    asym.pattern_invariants.cache_clear()
    assert asym.pattern_invariants("6.6.6") == (("face", "read-from-disk"),)
    asym.pattern_invariants.cache_clear()

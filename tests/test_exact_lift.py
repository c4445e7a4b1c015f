"""Exact periodic lifts (polypat.analysis.exact), one-period quotients and the signed-area identity."""

from __future__ import annotations

import json

import numpy as np
import pytest

from polypat.analysis.exact import EXACT_TOL, embedding_problems, exact_lift, solve_lift
from polypat.analysis.identity import convexity_verdict, signed_area_identity
from polypat.analysis.lifting import Paraboloid
from polypat.analysis.periodic import periodic_pattern, unroll
from polypat.metrics import planarity
from polypat.patterns import list_patterns


def _rot(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@pytest.fixture(scope="module")
def p4612():
    return periodic_pattern("4.6.12")


@pytest.fixture(scope="module")
def hyperbolic(p4612):
    # a direct start at the target from the regular tiling turned by 90 degrees
    R = _rot(90)
    return solve_lift(p4612, Paraboloid(1.0, -0.6), start=(p4612.X @ R.T, R @ p4612.A))


def test_one_period_of_every_pattern_is_a_closed_torus():
    counts = {
        "6.6.6": (2, 3, 1),
        "4.6.12": (12, 18, 6),
        "4.8.8": (4, 6, 2),
        "3.3.3.3.6": (6, 15, 9),
        "3.3.4.3.4": (4, 10, 6),
        "3.3.3.3.6*": (9, 15, 6),
    }
    for name in dict.fromkeys(r["select"] for r in list_patterns()):
        per = periodic_pattern(name)  # check() ran: every halfedge has its twin, V - E + F = 0
        assert per.n_vertices - len(per.edges()[0]) + per.n_faces == 0
        if name in counts:
            assert (per.n_vertices, len(per.edges()[0]), per.n_faces) == counts[name], name
    # the period unrolls to the regular planar tiling: equal edges
    mesh = unroll(periodic_pattern("4.6.12"), 3, 3)
    assert np.allclose(mesh.edge_lengths, mesh.edge_lengths[0]) and mesh.n_faces == 9 * 6


def test_supercell_multiplies_the_period(p4612):
    big = p4612.supercell(2, 1)
    big.check()
    assert (big.n_vertices, big.n_faces) == (24, 12)
    assert np.isclose(np.linalg.det(big.A), 2 * np.linalg.det(p4612.A))


def test_identity_known_answer_on_the_rotational_paraboloid():
    """Regular hexagons on z = x^2 + y^2 (H = 2 I): every face plane is exact, each vertex's
    gradient triangle is positive, the sum is det(H) det(A) = 4 * 3 sqrt(3) / 2."""
    per = periodic_pattern("6.6.6")
    par = Paraboloid(1.0, 1.0)
    r = solve_lift(per, par, steps=1)
    assert r.exact
    ident = signed_area_identity(per, r.X, r.A, r.G, 2 * par.Q)
    assert abs(ident["expected"] - 4 * 1.5 * np.sqrt(3)) < 1e-12
    assert abs(ident["sum"] - ident["expected"]) < 1e-12
    assert (ident["areas"] > 0).all() and np.allclose(ident["areas"], ident["areas"][0])


def test_identity_on_the_hyperbolic_lift_to_1e12(hyperbolic, p4612):
    r = hyperbolic
    assert r.exact and r.embedded and r.residual < EXACT_TOL
    H = 2 * r.paraboloid.Q
    ident = signed_area_identity(p4612, r.X, r.A, r.G, H)
    expected = np.linalg.det(H) * np.linalg.det(r.A)
    assert expected < 0
    assert abs(ident["sum"] - expected) <= 1e-12 * abs(expected)
    # the sign of each vertex's triangle: positive at vertices whose three corners are convex
    from polypat.analysis.exact import corner_angles

    th = np.degrees(corner_angles(p4612, r.X, r.A))
    reflex_at = np.bincount(p4612.corner_vertex, weights=th > 180, minlength=p4612.n_vertices) > 0
    assert (ident["areas"][~reflex_at] > 0).all()
    assert (ident["areas"] < 0).any() and reflex_at[ident["areas"] < 0].all()
    # an exact lift: neighbouring planes agree along the edge, so g_f - g_f' is perpendicular to it
    p = p4612.corner_points(r.X, r.A)
    z = np.einsum("hi,ij,hj->h", p, r.paraboloid.Q, p)
    assert np.abs(z - (r.G[p4612.corner_face] * p).sum(1) - r.h[p4612.corner_face]).max() < 1e-11


def test_hyperbolic_4_6_12_is_exact_embedded_and_never_convex(hyperbolic):
    r = hyperbolic
    assert not r.convex and r.stats["reflex_corners"] >= 12 // 1
    lifted = r.lifted_patch(3)
    assert planarity(lifted).max() < 1e-12
    assert embedding_problems(r.period, r.X, r.A) == []
    why = convexity_verdict(r.period, 2 * r.paraboloid.Q)
    assert why is not None and "k1 k2 < 0" in why and "signed-area identity" in why


def test_convexity_verdict_only_decides_3_valent_patterns():
    ell, cyl, hyp = (2 * Paraboloid(1, k).Q for k in (0.4, 0.0, -0.6))
    per = periodic_pattern("4.8.8")
    assert convexity_verdict(per, ell) is None
    assert "k1 k2 = 0" in convexity_verdict(per, cyl)
    assert "k1 k2 < 0" in convexity_verdict(per, hyp)
    assert convexity_verdict(periodic_pattern("3.4.6.4"), hyp) is None  # 4-valent: undecided


def test_elliptic_4_6_12_affine_objective_finds_the_affine_lift(p4612):
    r = solve_lift(p4612, Paraboloid(1.0, 0.4), objective="affine")
    assert r.ok and r.convex and r.residual < 1e-12
    assert r.stats["affine_distance"] < 1e-9
    # the closed form: the regular tiling stretched by diag(1, sqrt(k1 / k2)), up to rotation and scale
    M = r.A @ np.linalg.inv(p4612.A)
    ev = np.linalg.eigvalsh(M.T @ np.diag([1.0, 0.4]) @ M)
    assert abs(ev[0] - ev[1]) < 1e-9 * ev[1]


def test_embedding_check_sees_crossing_edges(p4612):
    X = p4612.X.copy()
    X[[0, 5]] = X[[5, 0]]
    assert embedding_problems(p4612, X, p4612.A)


def test_symmetric_request_reports_which_symmetry_had_to_go(p4612):
    r = exact_lift(p4612, Paraboloid(1.0, 0.4), symmetric=True, objective="affine")
    # the affine lift keeps every tile centrally symmetric: nothing had to go
    assert r.ok and r.symmetric and not any("had to go" in v for v in r.verdicts)


@pytest.mark.slow
def test_cli_analyze_exact_lifts(tmp_path, monkeypatch, capsys):
    from polypat.cli import main

    monkeypatch.chdir(tmp_path)
    assert (
        main(
            [
                "analyze",
                "4.6.12",
                "--curvature",
                "1,-0.6",
                "--exact",
                "always",
                "--no-png",
                "-o",
                "hyp.usda",
                "--json",
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)["summary"]
    assert s["exact"] and s["embedded"] and not s["convex"] and s["max_lifted_planarity"] < 1e-12
    assert any(
        v.startswith("no convex exact solution: the signed-area identity forbids it for k1 k2 < 0")
        for v in s["verdicts"]
    )
    assert (
        main(
            [
                "analyze",
                "4.6.12",
                "--curvature",
                "1,0.4",
                "--objective",
                "affine",
                "--no-png",
                "-o",
                "ell.usda",
                "--json",
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)["summary"]
    assert (
        s["exact"]
        and s["convex"]
        and s["affine_distance"] < 1e-9
        and s["construction"]["consistent"] is False
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", list(dict.fromkeys(r["select"] for r in list_patterns())))
@pytest.mark.parametrize("k2", [0.45, -0.45])
def test_every_pattern_gets_a_lift_or_a_proven_verdict(name, k2):
    from polypat.analysis.identity import inscribed_angle_verdict

    par = Paraboloid(1.0, k2)
    r = exact_lift(name, par)
    impossible = inscribed_angle_verdict(r.period) if par.kind == "elliptic" else None
    if impossible:
        assert not r.ok and r.verdicts == [impossible]
        return
    assert r.ok, (name, k2, r.problems)
    # the solve itself is exact to EXACT_TOL; the lifted 2-period patch is then measured by a
    # PCA plane fit whose round-off grows with the patch extent (z ~ |x|^2, up to ~10^2 for the
    # large (4,6,12) period): 1.08e-11 was seen there, so the bound is 1e-10, still 10^8 below
    # any planarity tolerance a panel is built to
    assert r.residual < EXACT_TOL and planarity(r.lifted_patch(2)).max() < 1e-10
    assert abs(r.stats["identity_sum"] - r.stats["identity_expected"]) <= 1e-12 * abs(
        r.stats["identity_expected"]
    )
    if not r.convex:
        assert r.verdicts  # a non-convex answer says why
    if np.all(r.period.vertex_valence() == 3) and k2 < 0:
        assert not r.convex and any("signed-area identity forbids" in v for v in r.verdicts)


def test_inscribed_angle_verdict_rules_out_elliptic_lifts_of_the_rhombille():
    from polypat.analysis.identity import inscribed_angle_verdict

    # inscribed quads have opposite corners summing to 180 degrees: 3 quads per period give
    # 540 degrees at the 6-valent vertex's corners, which need 360
    why = inscribed_angle_verdict(periodic_pattern("3.6.3.6*"))
    assert why is not None and "inscribed in a circle" in why
    for name in ("6.6.6", "4.6.12", "3.4.6.4*", "4.8.8*"):
        assert inscribed_angle_verdict(periodic_pattern(name)) is None, name
    r = exact_lift("3.6.3.6*", Paraboloid(1.0, 0.5), steps=2)
    assert not r.ok and r.verdicts == [why]


@pytest.mark.slow
def test_symmetric_request_on_a_saddle_says_which_symmetry_had_to_go():
    r = exact_lift(
        "4.6.12", Paraboloid(1.0, -0.6), symmetric=True, max_starts=1, ramp=False, steps=2
    )
    assert r.ok and not r.symmetric
    msg = [v for v in r.verdicts if v.startswith("central symmetry had to go")]
    assert msg and "face-dodecagon" in msg[0]
    assert r.stats["symmetry_defect_by_class"]["face-dodecagon"] > 1e-3


def test_cli_exact_always_needs_a_pattern_name(tmp_path, monkeypatch, capsys):
    import polypat
    from polypat.cli import main

    monkeypatch.chdir(tmp_path)
    polypat.save(tmp_path / "flat.obj", unroll(periodic_pattern("6.6.6"), 2, 2))
    code = main(
        ["analyze", "flat.obj", "--curvature", "1,-0.5", "--exact", "always", "-o", "a.obj"]
    )
    err = capsys.readouterr().err
    assert code != 0 and "flat.obj" in err and "pattern name" in err and "Traceback" not in err
    assert not (tmp_path / "a.obj").exists()


def test_fair_objective_evens_the_edges_of_the_hyperbolic_lift(hyperbolic, p4612):
    r = solve_lift(
        p4612, hyperbolic.paraboloid, objective="fair", start=(hyperbolic.X, hyperbolic.A)
    )
    assert r.ok and r.residual < EXACT_TOL
    assert r.stats["edge_ratio"] < 0.7 * hyperbolic.stats["edge_ratio"]


def test_supercell_lift_of_hexagons_on_a_saddle():
    r = exact_lift("6.6.6", Paraboloid(1.0, -0.5), period=(2, 1), max_starts=2, ramp=False)
    assert r.ok and r.stats["period_vertices"] == 4 and not r.convex
    assert r.stats["identity_relative_error"] < 1e-12 and r.stats["identity_sum"] < 0


@pytest.mark.slow
def test_cli_follow_from_a_saddle_to_a_bowl(tmp_path, monkeypatch, capsys):
    from polypat.cli import main

    monkeypatch.chdir(tmp_path)
    assert (
        main(
            [
                "analyze",
                "4.6.12",
                "--curvature",
                "1,0.4",
                "--follow-from",
                "1,-0.6",
                "--follow-steps",
                "10",
                "--no-png",
                "-o",
                "f.usda",
                "--json",
            ]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)["summary"]
    assert (
        s["exact"]
        and s["embedded"]
        and s["convex"]
        and s["options"]["followed_from"] == [1.0, -0.6]
    )
    assert s["verdicts"] == []  # the saddle's verdict does not carry over to the bowl

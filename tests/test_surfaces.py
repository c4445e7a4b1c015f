"""Parametric reference surfaces: exact maps, normals, curvature, reference meshes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from polypat import surfaces
from polypat.cli import main
from polypat.errors import ConfigError, PluginError
from polypat.surfaces import ParametricSurface

NAMES = [
    "cyclide",
    "hyperbolic-paraboloid",
    "monkey-saddle",
    "torus",
    "torus-knot",
    "catenoid",
    "roof",
    "six",
    "sphere",
]
CLOSED = {"cyclide", "torus", "torus-knot", "sphere"}


def _interior_samples(surf, n=40, seed=0):
    rng = np.random.default_rng(seed)
    (u0, u1), (v0, v1) = surf.domain
    m = 0.05
    u = rng.uniform(u0 + m * (u1 - u0), u1 - m * (u1 - u0), n)
    v = rng.uniform(v0 + m * (v1 - v0), v1 - m * (v1 - v0), n)
    return u, v


def _fd_forms(surf, u, v):
    """First and second fundamental forms by central differences of the map alone."""
    X = surf.evaluate
    h, H = 1e-5, 1e-4
    Xu = (X(u + h, v) - X(u - h, v)) / (2 * h)
    Xv = (X(u, v + h) - X(u, v - h)) / (2 * h)
    n = np.cross(Xu, Xv)
    n = surf.orientation * n / np.linalg.norm(n, axis=1, keepdims=True)
    Xuu = (X(u + H, v) - 2 * X(u, v) + X(u - H, v)) / H**2
    Xvv = (X(u, v + H) - 2 * X(u, v) + X(u, v - H)) / H**2
    Xuv = (X(u + H, v + H) - X(u + H, v - H) - X(u - H, v + H) + X(u - H, v - H)) / (4 * H * H)
    I = ((Xu * Xu).sum(1), (Xu * Xv).sum(1), (Xv * Xv).sum(1))
    II = ((Xuu * n).sum(1), (Xuv * n).sum(1), (Xvv * n).sum(1))
    return n, I, II


def _form(F, a, b):
    return (
        F[0] * a[:, 0] * b[:, 0]
        + F[1] * (a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0])
        + F[2] * a[:, 1] * b[:, 1]
    )


def test_registry_lists_every_surface():
    names = {s["name"] for s in surfaces.list_surfaces()}
    assert set(NAMES) <= names
    assert surfaces.get("bilinear").name == "hyperbolic-paraboloid"  # alias
    assert surfaces.get("knot").name == "torus-knot"


@pytest.mark.parametrize("name", NAMES)
def test_reference_mesh_watertight_and_oriented(name):
    surf = surfaces.get(name)
    mesh = surf.mesh(24)
    report = mesh.validate()
    assert report.ok, report.summary()
    assert "inconsistent-orientation" not in report
    tm = mesh.to_trimesh()
    assert surf.closed == (name in CLOSED)
    assert tm.is_watertight == surf.closed
    if surf.closed:
        assert tm.volume > 0  # normals point outwards
        assert mesh.euler_characteristic == (2 if name == "sphere" else 0)
    # every triangle agrees with the analytic normal at its vertices' parameters
    uv = mesh.vertex_data["polypat:uv"]
    tris, _ = mesh.triangulate()
    ok = ~np.isin(
        tris, np.flatnonzero(np.linalg.norm(surf.derivatives(uv[:, 0], uv[:, 1])[0], axis=1) < 1e-9)
    ).any(1)
    n_vert = surf.normal(uv[:, 0], uv[:, 1])[tris[ok]].mean(axis=1)
    assert np.all((mesh.face_normals[ok] * n_vert).sum(1) > 0.5)


@pytest.mark.parametrize("name", NAMES)
def test_normals_and_principal_directions_match_finite_differences(name):
    surf = surfaces.get(name)
    u, v = _interior_samples(surf)
    n_fd, I, II = _fd_forms(surf, u, v)
    assert np.abs(surf.normal(u, v) - n_fd).max() < 1e-7
    pc = surf.principal_curvatures(u, v)
    scale = np.max(np.abs([pc.k1, pc.k2])) + 1e-12
    for w, k in ((pc.uv1, pc.k1), (pc.uv2, pc.k2)):
        kn = _form(II, w, w) / _form(I, w, w)  # normal curvature of the map along w
        assert np.abs(kn - k).max() < 1e-5 * scale
    # principal directions are conjugate and orthogonal, tangent, unit
    assert (
        np.abs(
            _form(II, pc.uv1, pc.uv2) / np.sqrt(_form(I, pc.uv1, pc.uv1) * _form(I, pc.uv2, pc.uv2))
        ).max()
        < 1e-5 * scale
    )
    assert np.abs((pc.d1 * pc.d2).sum(1)).max() < 1e-9
    assert np.abs((pc.d1 * n_fd).sum(1)).max() < 1e-6
    assert np.allclose(np.linalg.norm(pc.d1, axis=1), 1)
    K_fd = (II[0] * II[2] - II[1] ** 2) / (I[0] * I[2] - I[1] ** 2)
    assert np.abs(K_fd - surf.gaussian_curvature(u, v)).max() < 1e-5 * scale**2


def test_closed_form_curvatures():
    torus = surfaces.get("torus", R=8.0, r=3.0)
    u, v = _interior_samples(torus)
    pc = torus.principal_curvatures(u, v)
    generic = ParametricSurface.principal_curvatures(torus, u, v)
    assert np.allclose(pc.k1, generic.k1, atol=1e-8) and np.allclose(pc.k2, generic.k2, atol=1e-8)
    assert np.allclose(np.abs((pc.d1 * generic.d1).sum(1)), 1, atol=1e-6)
    assert np.allclose(pc.gaussian, np.cos(v) / (3 * (8 + 3 * np.cos(v))))
    sphere = surfaces.get("sphere", r=5.0)
    u, v = _interior_samples(sphere)
    assert np.allclose(sphere.gaussian_curvature(u, v), 1 / 25, rtol=1e-7)
    assert np.allclose(sphere.mean_curvature(u, v), -1 / 5, rtol=1e-7)  # outward normal
    cat = surfaces.get("catenoid")
    u, v = _interior_samples(cat)
    assert np.abs(cat.mean_curvature(u, v)).max() < 1e-7  # minimal surface


def test_curvature_regions():
    def K_range(name, **kw):
        s = surfaces.get(name, **kw)
        (u0, u1), (v0, v1) = s.domain
        U, V = np.meshgrid(np.linspace(u0, u1, 41), np.linspace(v0, v1, 41))
        K = s.gaussian_curvature(U, V)
        return K.min(), K.max()

    lo, hi = K_range("hyperbolic-paraboloid")
    assert hi < 0
    lo, hi = K_range("monkey-saddle")
    assert hi <= 1e-12 and lo < 0
    for name in ("roof", "six", "cyclide", "torus"):
        lo, hi = K_range(name)
        assert lo < -1e-3 and hi > 1e-3, name  # positive, negative and transition regions


def test_cyclide_with_c_zero_is_a_torus():
    cyc = surfaces.get("cyclide", a=10.0, c=0.0, d=3.0)
    tor = surfaces.get("torus", R=10.0, r=3.0)
    u, v = _interior_samples(cyc)
    assert np.allclose(cyc.evaluate(u, v), tor.evaluate(u, v + np.pi), atol=1e-12)


def test_knot_tube_geometry_and_frames():
    from polypat_plugins.surfaces.knot import _curve

    knot = surfaces.get("torus-knot")
    P = knot.params
    u, v = _interior_samples(knot, 200)
    c0 = np.stack(_curve(u, P["p"], P["q"], P["R"], P["r"])[0], 1)
    assert np.allclose(np.linalg.norm(knot.evaluate(u, v) - c0, axis=1), P["tube"])
    vv = np.linspace(0, 2 * np.pi, 50)
    assert np.abs(knot.evaluate(0.0, vv) - knot.evaluate(2 * np.pi, vv)).max() < 1e-9  # closes
    # rotation-minimizing frame: the parameter lines are nearly orthogonal (only the closing twist
    # remains); the Frenet frame twists with the torsion
    E, F, G = knot.first_fundamental_form(u, v)
    frenet = surfaces.get("torus-knot", frame="frenet")
    E2, F2, G2 = frenet.first_fundamental_form(u, v)
    assert np.abs(F / np.sqrt(E * G)).max() < 0.1
    assert np.abs(F2 / np.sqrt(E2 * G2)).max() > 0.5
    with pytest.raises(ConfigError, match="intersect"):
        surfaces.get("torus-knot", tube=3.0)


def test_parameter_errors():
    with pytest.raises(PluginError, match="unknown surface"):
        surfaces.get("teapot")
    with pytest.raises(ConfigError, match="no parameter 'radius'"):
        surfaces.get("torus", radius=2)
    with pytest.raises(ConfigError, match="must be float"):
        surfaces.get("torus", R="big")
    with pytest.raises(ConfigError, match="0 < r < R"):
        surfaces.get("torus", R=1.0, r=2.0)
    with pytest.raises(ConfigError, match="0 <= c < d < a"):
        surfaces.get("cyclide", c=5.0, d=4.0)
    assert surfaces.get("torus", R="9").params["R"] == 9.0  # CLI strings convert


def test_cli_surface(tmp_path, capsys):
    out = tmp_path / "cyc.obj"
    assert (
        main(["surface", "cyclide", "-o", str(out), "--resolution", "16", "--param", "c=1.0"]) == 0
    )
    from polypat import load

    mesh = load(out)
    assert mesh.to_trimesh().is_watertight
    assert capsys.readouterr().out.startswith(f"wrote {out} (cyclide, ")
    assert main(["surface", "--list", "--json"]) == 0
    items = json.loads(capsys.readouterr().out)
    assert {"cyclide", "torus-knot"} <= {i["name"] for i in items}
    assert main(["surface", "torus", "-o", str(out), "--param", "R"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err

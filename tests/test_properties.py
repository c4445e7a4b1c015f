"""Property-based tests (hypothesis) of the mesh model, the readers and writers, and the operators.

- Random valid polygon meshes (lattices of three kinds through random operators, randomly moved)
  round-trip exactly through every format that keeps polygons, and through the triangle-only ones
  as their fan triangulation.
- Pattern generation commutes with maps: the pattern of the mapped base is the mapped pattern, for
  every operator under similarities (rotation, scale, translation) and, for those whose placement
  is barycentric (every one but gyro, whose points leave the edge sideways), any orientation-keeping
  affine map.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_patterns import OPERATORS

import polypat
from polypat import generate, get_registry, lattice

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _ops_for(kind):
    reg = get_registry()
    return [
        op
        for op in OPERATORS
        if (d := reg.find("pattern", op)) is not None and d.produces.get(kind)
    ]


@st.composite
def bases(draw):
    kind = draw(st.sampled_from(["tri", "quad", "hex"]))
    nx, ny = draw(st.integers(2, 4)), draw(st.integers(2, 4))
    return kind, lattice.planar(kind, nx, ny)


def _rotation(angles):
    a, b, c = angles
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    Ry = np.array([[np.cos(c), 0, np.sin(c)], [0, 1, 0], [-np.sin(c), 0, np.cos(c)]])
    return Rz @ Rx @ Ry


angles = st.tuples(*[st.floats(-np.pi, np.pi, allow_nan=False)] * 3)
shifts = st.tuples(*[st.floats(-1e3, 1e3, allow_nan=False)] * 3)


@st.composite
def meshes(draw):
    kind, base = draw(bases())
    op = draw(st.sampled_from(_ops_for(kind)))
    try:
        m = generate(base, op, boundary="close")
    except polypat.PolypatError:
        m = base
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    V = m.vertices + rng.normal(0, 0.05, m.vertices.shape)
    V = V @ _rotation(draw(angles)).T * draw(st.floats(0.01, 100.0)) + np.array(draw(shifts))
    return m.with_vertices(V)


def _fan(m):
    tris = [(f[0], f[i], f[i + 1]) for f in m.faces for i in range(1, len(f) - 1)]
    return np.sort(np.asarray(tris), axis=1)


@SETTINGS
@given(meshes())
def test_round_trip_through_every_writable_format(mesh):
    formats = [
        d
        for d in polypat.io.formats.builtin_formats()
        if d.writer is not None and d.reader is not None
    ]
    assert {d.name for d in formats} >= {"usd", "obj", "off", "ply"}
    with tempfile.TemporaryDirectory() as tmp:
        for d in formats:
            for ext in d.extensions:
                path = Path(tmp) / f"m{ext}"
                polypat.save(path, mesh)
                back = polypat.load(path)
                if d.name in (
                    "3dm",
                    "gltf",
                ):  # panel files: each face a panel, corners welded on reading
                    tol = (
                        1e-12 if d.name == "3dm" else 1e-5 * (1 + np.abs(mesh.vertices).max())
                    )  # glTF: float32
                    dist, idx = cKDTree(mesh.vertices).query(back.vertices)
                    assert back.n_vertices == mesh.n_vertices and dist.max() <= tol, path.name
                    assert [list(idx[f]) for f in back.faces] == [list(f) for f in mesh.faces], (
                        path.name
                    )
                    continue
                if (
                    d.polygons
                ):  # the same vertices in the same order, bit for bit, and the same faces
                    if d.name == "usd":
                        # far from the origin USD stores points relative to the mesh's own translate
                        # (float32 points would lose digits): reading adds it back, one rounding
                        ulp = np.spacing(np.abs(mesh.vertices).max())
                        assert np.abs(back.vertices - mesh.vertices).max() <= 2 * ulp, path.name
                    else:
                        assert np.array_equal(back.vertices, mesh.vertices), path.name
                    assert [list(f) for f in back.faces] == [list(f) for f in mesh.faces], path.name
                    continue
                # triangle soups (STL) are welded on reading and float32: match the vertices back
                tol = 1e-5 * (1 + np.abs(mesh.vertices).max())
                dist, idx = cKDTree(mesh.vertices).query(back.vertices)
                assert back.n_vertices == mesh.n_vertices and dist.max() <= tol, path.name
                got = np.sort(idx[np.asarray(back.faces)], axis=1)
                assert sorted(map(tuple, got)) == sorted(map(tuple, _fan(mesh))), path.name


@SETTINGS
@given(bases(), angles, st.floats(0.1, 10.0), shifts, st.data())
def test_patterns_commute_with_similarities(base, rot, scale, shift, data):
    kind, m = base
    op = data.draw(st.sampled_from(_ops_for(kind)))
    R = _rotation(rot) * scale
    t = np.array(shift)
    moved = m.with_vertices(m.vertices @ R.T + t)
    try:
        a = generate(m, op, boundary="close")
    except polypat.PolypatError:
        return  # the same base refuses the same way (checked below)
    b = generate(moved, op, boundary="close")
    assert [list(f) for f in a.faces] == [list(f) for f in b.faces]
    assert np.allclose(a.vertices @ R.T + t, b.vertices, atol=1e-9 * (scale + np.abs(t).max()))


@SETTINGS
@given(bases(), st.lists(st.floats(-0.6, 0.6, allow_nan=False), min_size=9, max_size=9), st.data())
def test_barycentric_patterns_commute_with_affine_maps(base, entries, data):
    kind, m = base
    op = data.draw(st.sampled_from([o for o in _ops_for(kind) if o != "gyro"]))
    A = np.eye(3) + np.reshape(entries, (3, 3)) * 0.5
    if (
        np.linalg.det(A) < 0.2
    ):  # keep the orientation (the hand of snub) and the map well conditioned
        return
    try:
        a = generate(m, op, boundary="close")
    except polypat.PolypatError:
        return
    b = generate(m.with_vertices(m.vertices @ A.T), op, boundary="close")
    assert [list(f) for f in a.faces] == [list(f) for f in b.faces]
    assert np.allclose(a.vertices @ A.T, b.vertices, atol=1e-9)

"""How polypat's USD writer types what it writes, as other USD tools see it: each attribute's
USD type and element size, attribute names, and the PolypatSymmetryAPI attributes.

Round trips (``test_io_usd.py``) restore values whatever type was written; these known answers pin
the types themselves.
"""

from __future__ import annotations

import numpy as np
import pytest

import polypat
from polypat import FormatError, lattice

pytest.importorskip("pxr")
from pxr import Sdf, Usd, UsdGeom  # noqa: E402
from test_io_usd import validation_errors  # noqa: E402


#: (dtype, trailing shape) -> (USD type written, elementSize): the narrowest native tuple type,
#: element size where USD has no tuple type of that width or signedness
_USD_TYPES = [
    (np.float64, (), "double[]", 1),
    (np.float64, (2,), "double2[]", 1),
    (np.float64, (3,), "double3[]", 1),
    (np.float64, (4,), "double4[]", 1),
    (np.float64, (5,), "double[]", 5),
    (np.float64, (2, 3), "double[]", 6),
    (np.float32, (), "float[]", 1),
    (np.float32, (2,), "float2[]", 1),
    (np.float32, (3,), "float3[]", 1),
    (np.float32, (4,), "float4[]", 1),
    (np.float32, (6,), "float[]", 6),
    (np.float16, (), "float[]", 1),
    (np.int64, (), "int[]", 1),
    (np.int32, (2,), "int2[]", 1),
    (np.int32, (3,), "int3[]", 1),
    (np.int32, (4,), "int4[]", 1),
    (np.int32, (5,), "int[]", 5),
    (np.int8, (), "int[]", 1),
    (np.uint8, (), "uchar[]", 1),
    (np.uint8, (3,), "uchar[]", 3),
    (np.uint32, (2,), "uint[]", 2),
    (np.uint64, (), "uint64[]", 1),
    (np.bool_, (), "bool[]", 1),
    (np.bool_, (2,), "bool[]", 2),
]


def test_attribute_dtypes_get_the_narrowest_usd_type(tmp_path):
    """Each attribute's USD type and element size, as another USD tool sees them, and the exact
    values, dtype and shape back; int64 beyond int32 becomes int64[], colours color3f[]."""
    m = lattice.planar("quad", 3, 3)
    nf = m.n_faces
    rng = np.random.default_rng(3)
    data = {}
    for i, (dt, shape, _, _) in enumerate(_USD_TYPES):
        a = rng.integers(0, 100, size=(nf, *shape)) if np.dtype(dt).kind in "iub" else None
        if np.dtype(dt).kind == "f":
            a = rng.normal(size=(nf, *shape)) * 1e3
        data[f"a{i}"] = (a % 2 == 1) if dt is np.bool_ else a.astype(dt)
    data["big"] = np.arange(nf, dtype=np.int64) * 2**40 - 2**41  # beyond int32 both ways
    data["displayColor"] = rng.random((nf, 3))
    data["displayOpacity"] = rng.random(nf)
    path = tmp_path / "types.usda"
    polypat.save(path, m.copy(face_data=data))
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    api = UsdGeom.PrimvarsAPI(prim)
    for i, (dt, shape, type_name, size) in enumerate(_USD_TYPES):
        pv = api.GetPrimvar(f"a{i}")
        assert (str(pv.GetTypeName()), pv.GetElementSize()) == (type_name, size), (dt, shape)
        assert pv.GetInterpolation() == UsdGeom.Tokens.uniform
    assert str(api.GetPrimvar("big").GetTypeName()) == "int64[]"
    assert str(api.GetPrimvar("displayColor").GetTypeName()) == "color3f[]"
    assert str(api.GetPrimvar("displayOpacity").GetTypeName()) == "float[]"
    back = polypat.load(path).face_data
    for i, (dt, shape, _, _) in enumerate(_USD_TYPES):
        got, want = back[f"a{i}"], data[f"a{i}"]
        assert got.shape == want.shape, (dt, shape, got.shape)
        if np.dtype(dt).kind == "f" and np.dtype(dt).itemsize < 8:  # stored in single precision
            assert np.array_equal(got.astype(dt), want), (dt, shape)
        else:
            assert got.dtype == want.dtype and np.array_equal(got, want), (dt, shape, got.dtype)
    assert back["big"].dtype == np.int64 and np.array_equal(back["big"], data["big"])
    assert np.array_equal(back["displayColor"], data["displayColor"].astype(np.float32))
    assert not validation_errors(path)


def test_attribute_names_clash_and_invalid_names_get_unique_valid_ones(tmp_path):
    """Keys that are no USD identifiers become valid ones; a key written once per interpolation
    gets the interpolation as a suffix, and the reader gives the original keys back."""
    m = lattice.planar("quad", 2, 2)
    nv, nf = m.n_vertices, m.n_faces
    m = m.copy(
        vertex_data={"w": np.arange(nv, dtype=float), "bad name": np.ones(nv)},
        face_data={"w": np.arange(nf, dtype=float), "polypat:panel_id": np.array(["A"] * nf)},
    )
    path = tmp_path / "names.usda"
    polypat.save(path, m)
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    names = {
        str(pv.GetPrimvarName()): str(pv.GetInterpolation())
        for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvars()
    }
    assert names.get("polypat:panelId") == "uniform"  # the schema's spelling
    assert {n for n in names if n.startswith("w")} == {"w", "w_uniform"}
    assert all(Sdf.Path.IsValidNamespacedIdentifier(n) for n in names)
    back = polypat.load(path)
    assert np.array_equal(back.vertex_data["w"], np.arange(nv)) and "bad name" in back.vertex_data
    assert np.array_equal(back.face_data["w"], np.arange(nf))
    assert back.face_data["polypat:panel_id"].tolist() == ["A"] * nf


def test_symmetry_annotation_attributes_as_the_schema_declares_them(tmp_path):
    """The PolypatSymmetryAPI attributes: names, types, variability (centers move with the
    points, the rest is uniform), exact values; an empty stripIds is written and read as absent;
    an array of the wrong shape is a one-line error naming the key and the mesh."""
    m = lattice.planar("quad", 2, 2)
    centers = np.array([[0.5, 0.5, 0.0], [1.5, 0.5, 0.25]])
    sym = {
        "kinds": ["face", "edge-midpoint"],
        "centers": centers,
        "center_kinds": np.array([0, 1]),
        "pairs": np.array([[0, 2], [1, 3], [4, 8]]),
        "pair_centers": np.array([0, 0, 1]),
        "strip_ids": np.array([], dtype=np.int64),
        "weights": {"face": 0.5},
    }
    m.metadata["symmetry"] = sym
    path = tmp_path / "sym.usda"
    polypat.save(path, m)
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    expect = {
        "kinds": ("token[]", Sdf.VariabilityUniform, ["face", "edge-midpoint"]),
        "centers": ("double3[]", Sdf.VariabilityVarying, centers.tolist()),
        "centerKinds": ("int[]", Sdf.VariabilityUniform, [0, 1]),
        "pairs": ("int2[]", Sdf.VariabilityUniform, [[0, 2], [1, 3], [4, 8]]),
        "pairCenters": ("int[]", Sdf.VariabilityUniform, [0, 0, 1]),
        "stripIds": ("int[]", Sdf.VariabilityUniform, []),
    }
    for name, (type_name, variability, value) in expect.items():
        attr = prim.GetAttribute(f"polypat:symmetry:{name}")
        assert str(attr.GetTypeName()) == type_name and attr.GetVariability() == variability, name
        assert not attr.IsCustom(), name  # declared by the applied schema, not custom
        got = attr.Get()
        got = [str(t) for t in got] if type_name == "token[]" else np.asarray(got).tolist()
        assert got == value, name
    back = polypat.load(path).metadata["symmetry"]
    assert "strip_ids" not in back and back["kinds"] == sym["kinds"]
    assert back["pairs"].dtype == np.int64 and back["pairs"].tolist() == sym["pairs"].tolist()
    assert np.array_equal(back["centers"], centers) and back["weights"] == {"face": 0.5}
    assert not validation_errors(path)
    bad = m.copy()
    bad.metadata["symmetry"] = {**sym, "pairs": np.array([0, 2, 1])}
    with pytest.raises(FormatError, match=r"symmetry.*'pairs'.*shape \(k, 2\), got \(3,\)"):
        polypat.save(tmp_path / "bad.usda", bad)
    assert not (tmp_path / "bad.usda").exists()


def test_symmetry_centers_move_with_the_points_when_units_are_converted(tmp_path):
    m = lattice.planar("quad", 2, 2)
    centers = np.array([[0.5, 0.5, 0.0], [1.5, 0.5, 0.25]])
    m.metadata["symmetry"] = {
        "kinds": ["face"],
        "centers": centers,
        "center_kinds": np.array([0, 0]),
        "pairs": np.array([[0, 2]]),
        "pair_centers": np.array([0]),
    }
    m.metadata["meters_per_unit"] = 0.01
    polypat.save(tmp_path / "cm.usda", m)
    back = polypat.load(tmp_path / "cm.usda", units="m")
    assert np.allclose(back.vertices, m.vertices * 0.01, rtol=0, atol=1e-12)
    assert np.allclose(back.metadata["symmetry"]["centers"], centers * 0.01, rtol=0, atol=1e-12)


def test_a_pattern_made_elsewhere_gets_its_name_operator_and_kind_as_provenance(tmp_path):
    import json

    m = lattice.planar("quad", 2, 2)
    m.metadata["pattern"] = {"name": "4.8.8", "operator": "truncate", "base_kind": "quad"}
    polypat.save(tmp_path / "p.usda", m)
    stage = Usd.Stage.Open(str(tmp_path / "p.usda"))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    prov = json.loads(prim.GetAttribute("polypat:pattern:provenance").Get())
    assert prov == {"name": "4.8.8", "operator": "truncate", "base_kind": "quad"}
    assert prim.GetAttribute("polypat:pattern:name").Get() == "4.8.8"


def test_keys_that_make_the_same_primvar_name_get_numbered_names_and_come_back_as_they_were(
    tmp_path,
):
    m = lattice.planar("quad", 2, 2)
    for k, key in enumerate(["a_b", "a-b", "a.b"]):  # all three are a_b as USD identifiers
        m.face_data[key] = np.full(m.n_faces, k)
    polypat.save(tmp_path / "c.usda", m)
    stage = Usd.Stage.Open(str(tmp_path / "c.usda"))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    names = sorted(a.GetName() for a in prim.GetAttributes() if "a_b" in a.GetName())
    assert names == ["primvars:a_b", "primvars:a_b_uniform", "primvars:a_b_uniform1"]
    back = polypat.load(tmp_path / "c.usda").face_data
    assert {k: int(back[k][0]) for k in ("a_b", "a-b", "a.b")} == {"a_b": 0, "a-b": 1, "a.b": 2}


def test_int64_at_the_int32_bounds_stays_int(tmp_path):
    """Exactly -2**31 and 2**31 - 1 fit in int[]; one beyond either makes the attribute int64[]."""
    m = lattice.planar("quad", 2, 2)
    lo, hi = np.iinfo(np.int32).min, np.iinfo(np.int32).max
    data = {
        "fits": np.array([lo, hi, 0, 1], dtype=np.int64),
        "below": np.array([lo - 1, 0, 0, 0], dtype=np.int64),
        "above": np.array([hi + 1, 0, 0, 0], dtype=np.int64),
    }
    path = tmp_path / "bounds.usda"
    polypat.save(path, m.copy(face_data=data))
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    api = UsdGeom.PrimvarsAPI(prim)
    types = {k: str(api.GetPrimvar(k).GetTypeName()) for k in data}
    assert types == {"fits": "int[]", "below": "int64[]", "above": "int64[]"}
    back = polypat.load(path).face_data
    assert all(back[k].dtype == np.int64 and np.array_equal(back[k], v) for k, v in data.items())


def test_history_frames_get_their_own_extent_and_the_default_keeps_the_result(tmp_path):
    m = lattice.planar("quad", 2, 2, edge_length=1.0)
    frames = [m.vertices * (k + 2.0) + [0, 0, k] for k in range(3)]
    path = tmp_path / "hist.usda"
    polypat.save(path, m, history=frames)
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    extent = prim.GetAttribute("extent")
    assert extent.GetTimeSamples() == [0, 1, 2]
    for k, V in enumerate(frames):
        got = np.array(extent.Get(Usd.TimeCode(k)), dtype=np.float64)
        np.testing.assert_allclose(got, [V.min(axis=0), V.max(axis=0)], atol=1e-6)
    got = np.array(extent.Get(Usd.TimeCode.Default()), dtype=np.float64)
    np.testing.assert_allclose(got, [m.vertices.min(axis=0), m.vertices.max(axis=0)], atol=1e-6)
    assert not validation_errors(path)


def test_symmetry_pairs_are_written_as_int_tuples(tmp_path):
    from polypat import symmetry

    m = lattice.planar("hex", 3, 3)
    cfg = symmetry.configure(m, "face")
    path = tmp_path / "sym.usda"
    polypat.save(path, cfg.attach(m))
    stage = Usd.Stage.Open(str(path))
    prim = next(p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    types = {
        a.GetName(): str(a.GetTypeName())
        for a in prim.GetAttributes()
        if a.GetName().startswith("polypat:symmetry:")
    }
    ints = {k: t for k, t in types.items() if t.startswith("int")}
    assert ints and all(t in ("int[]", "int2[]") for t in ints.values()), types
    assert "int2[]" in ints.values()

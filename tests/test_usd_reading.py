"""Reading USD meshes that another tool wrote: known answers for what is kept, what is skipped
and what the warning says (file, prim, what and why).

Round trips of polypat's own files are in ``test_io_usd.py``; these stages are authored with
``pxr`` directly, the way a DCC or a script writes them.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

import polypat

pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom, Vt  # noqa: E402

#: two unit quads side by side, right-handed, normals +z
QUADS = [[0, 1, 4, 3], [1, 2, 5, 4]]
POINTS = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (1, 1, 0), (2, 1, 0)]


def _stage(path, *, scale=None, orientation=None):
    """A z-up metre stage with /World/m (the two quads); ``scale`` on the parent /World."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    if scale is not None:
        world.AddScaleOp().Set(Gf.Vec3f(*scale))
    um = UsdGeom.Mesh.Define(stage, "/World/m")
    um.CreatePointsAttr(Vt.Vec3fArray(POINTS))
    um.CreateFaceVertexCountsAttr(Vt.IntArray([4, 4]))
    um.CreateFaceVertexIndicesAttr(Vt.IntArray([i for q in QUADS for i in q]))
    if orientation:
        um.CreateOrientationAttr(orientation)
    return stage, um


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


def test_a_primvar_of_the_wrong_length_is_skipped_with_a_warning_that_says_so(tmp_path, caplog):
    path = tmp_path / "short.usda"
    stage, um = _stage(path)
    api = UsdGeom.PrimvarsAPI(um)
    api.CreatePrimvar("panel", Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.uniform).Set(
        Vt.IntArray([7, 8, 9])  # 3 values for 2 faces
    )
    api.CreatePrimvar("w", Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.vertex).Set(
        Vt.FloatArray([0.5] * 6)
    )
    api.CreatePrimvar("k", Sdf.ValueTypeNames.Float3Array, UsdGeom.Tokens.constant).Set(
        Vt.Vec3fArray([(1, 2, 3)])  # constant: no per-element data, not read
    )
    stage.GetRootLayer().Save()
    with caplog.at_level(logging.WARNING):
        m = polypat.load(path)
    assert "panel" not in m.face_data and "k" not in m.vertex_data and "k" not in m.face_data
    assert m.vertex_data["w"].tolist() == [0.5] * 6
    assert _warnings(caplog) == [
        f"{path}: /World/m: primvar panel has 3 uniform values, expected 2; skipped"
    ]


def test_element_size_from_another_tool_gives_the_columns(tmp_path):
    path = tmp_path / "elem.usda"
    stage, um = _stage(path)
    pv = UsdGeom.PrimvarsAPI(um).CreatePrimvar(
        "frame", Sdf.ValueTypeNames.DoubleArray, UsdGeom.Tokens.uniform, 6
    )
    pv.Set(Vt.DoubleArray([float(i) for i in range(12)]))
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    assert m.face_data["frame"].shape == (2, 6)
    assert m.face_data["frame"].tolist() == [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 10, 11]]


def test_polypat_points_are_used_only_where_they_agree_with_points(tmp_path, caplog):
    """polypat:points keeps the exact doubles behind float points; an edited ``points`` wins."""
    exact = np.array(POINTS, dtype=np.float64) + [1e-9, 2e-9, 1 / 3]  # beyond float precision
    path = tmp_path / "exact.usda"
    stage, um = _stage(path)
    um.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(exact.astype(np.float32)))  # as polypat writes
    attr = um.GetPrim().CreateAttribute("polypat:points", Sdf.ValueTypeNames.Double3Array)
    attr.Set(Vt.Vec3dArray.FromNumpy(exact))
    stage.GetRootLayer().Save()
    with caplog.at_level(logging.WARNING):
        V = polypat.load(path).vertices
    assert np.array_equal(V, exact) and not np.array_equal(V, exact.astype(np.float32))
    assert _warnings(caplog) == []
    edited = exact.copy()
    edited[5, 2] = 0.25  # another tool moved a point and kept the old copy
    um.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(edited.astype(np.float32)))
    attr.Set(Vt.Vec3dArray.FromNumpy(exact))
    stage.GetRootLayer().Save()
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        V = polypat.load(path).vertices
    assert V[5, 2] == 0.25 and np.array_equal(V, edited.astype(np.float32).astype(np.float64))
    assert _warnings(caplog) == [
        f"{path}: /World/m: polypat:points disagrees with points; using points"
    ]


@pytest.mark.parametrize("content", ["{not json", "[1, 2]"])
def test_polypat_metadata_that_is_no_json_object_is_ignored(tmp_path, caplog, content):
    path = tmp_path / "md.usda"
    stage, um = _stage(path)
    um.GetPrim().CreateAttribute("polypat:metadata", Sdf.ValueTypeNames.String).Set(content)
    stage.GetRootLayer().Save()
    with caplog.at_level(logging.WARNING):
        m = polypat.load(path)
    assert m.n_faces == 2 and m.metadata["prim_path"] == "/World/m"
    assert "0" not in m.metadata and 1 not in m.metadata  # the list is not taken as a mapping
    expected = [f"{path}: /World/m: polypat:metadata is not valid JSON; ignored"]
    assert _warnings(caplog) == (expected if content.startswith("{") else [])


@pytest.mark.parametrize(
    "scale, orientation, flipped",
    [
        ((-1, 1, 1), None, True),  # a mirroring parent turns the faces over
        ((-1, 1, 1), UsdGeom.Tokens.leftHanded, False),  # ... and back for a left-handed mesh
        ((2, 3, 1), None, False),  # a plain scale does not
        ((-1, -1, 1), None, False),  # two mirrors are a rotation
    ],
)
def test_mirroring_transforms_reorder_the_faces_so_normals_keep_their_side(
    tmp_path, scale, orientation, flipped
):
    path = tmp_path / "mirror.usda"
    stage, _ = _stage(path, scale=scale, orientation=orientation)
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    assert np.allclose(m.vertices, np.array(POINTS) * scale)
    order = [[q[0], *q[:0:-1]] for q in QUADS] if flipped else QUADS
    assert m.face_indices.tolist() == [i for q in order for i in q]
    # the right-hand normal of the result is the side USD shows as the front: +z, or -z for a
    # left-handed mesh (a mirror about x or y keeps the z of the transformed normal M^-T n)
    P = m.vertices[m.face_indices[:4]]
    assert np.sign(np.cross(P[1] - P[0], P[2] - P[0])[2]) == (-1 if orientation else 1)

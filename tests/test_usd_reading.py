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


# ---- errors name the file; edge cases of other tools' stages (from the mutation survivors)


def _usda(path, text: str):
    path.write_text("#usda 1.0\n" + text)
    return path


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("empty.usda", None, "empty file"),
        ("x_up.usda", '(\n    upAxis = "X"\n)\n', "the stage's upAxis is 'X'"),
        ("garbage.usda", "def Mesh (((\n", "not a readable USD file"),
        (
            "two_missing.usda",
            'def Xform "A" (references = @./nowhere_a.usda@) {}\n'
            'def Xform "B" (references = @./nowhere_b.usda@) {}\n',
            "(and 1 more composition error(s))",
        ),
        (
            "counts.usda",
            'def Mesh "m" {\n    point3f[] points = [(0,0,0), (1,0,0), (0,1,0)]\n'
            "    int[] faceVertexCounts = [3, 3]\n    int[] faceVertexIndices = [0, 1, 2]\n}\n",
            "faceVertexCounts sum to 6 but there are 3 faceVertexIndices",
        ),
    ],
)
def test_usd_errors_name_the_file(tmp_path, name, text, message):
    path = tmp_path / name
    if text is None:
        path.write_bytes(b"")
    else:
        _usda(path, text)
    with pytest.raises(polypat.FormatError) as exc:
        polypat.load(path)
    assert exc.value.path == str(path), exc.value.path
    assert str(exc.value).startswith(f"{path}: ") and message in str(exc.value), str(exc.value)


def test_points_with_time_samples_only_are_read_at_the_last_one_and_the_warning_names_the_file(
    tmp_path, caplog
):
    path = tmp_path / "animated.usda"
    stage, um = _stage(path)
    attr = um.GetPointsAttr()
    attr.Clear()
    for t in (1.0, 2.0, 3.0):
        attr.Set(Vt.Vec3fArray([(x, y, t * 0.5) for x, y, _ in POINTS]), Usd.TimeCode(t))
    stage.GetRootLayer().Save()
    with caplog.at_level(logging.WARNING):
        m = polypat.load(path)
    assert np.allclose(m.vertices[:, 2], 1.5)  # the sample at t = 3
    warned = [w for w in _warnings(caplog) if "animated" in w]
    assert warned and warned[0].startswith(f"{path}: ") and "last time sample, 3" in warned[0]


def test_string_and_token_primvars_are_read_as_strings(tmp_path):
    path = tmp_path / "strings.usda"
    stage, um = _stage(path)
    api = UsdGeom.PrimvarsAPI(um)
    api.CreatePrimvar("label", Sdf.ValueTypeNames.StringArray, UsdGeom.Tokens.uniform).Set(
        Vt.StringArray(["north", "south"])
    )
    api.CreatePrimvar("kind", Sdf.ValueTypeNames.TokenArray, UsdGeom.Tokens.uniform).Set(
        Vt.TokenArray(["glass", "wood"])
    )
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    label, kind = m.face_data["label"], m.face_data["kind"]
    assert label.dtype.kind == "U" and list(label) == ["north", "south"]
    assert kind.dtype.kind == "U" and list(kind) == ["glass", "wood"]


def test_overwriting_a_scene_lists_three_of_its_other_prims_then_dots(tmp_path):
    from polypat.io.usd import rewrite_losses

    path = tmp_path / "scene.usda"
    stage, _ = _stage(path)
    for k in range(4):
        UsdGeom.Camera.Define(stage, f"/World/cam{k}")
    stage.GetRootLayer().Save()
    (line,) = rewrite_losses(path, ["/World/m"])
    assert line == (
        "4 other prims (/World/cam0 (Camera), /World/cam1 (Camera), /World/cam2 (Camera), ...)"
    )
    for k in range(3, 4):
        stage.RemovePrim(f"/World/cam{k}")
    stage.GetRootLayer().Save()
    (line,) = rewrite_losses(path, ["/World/m"])
    assert line.endswith("/World/cam2 (Camera))")  # three: all named, no dots


def test_an_attribute_with_time_samples_only_is_read_at_its_last_sample(tmp_path):
    """Static points, faceVertexIndices only animated: the last sample's face order."""
    path = tmp_path / "topology.usda"
    stage, um = _stage(path)
    attr = um.GetFaceVertexIndicesAttr()
    attr.Clear()
    attr.Set(Vt.IntArray(QUADS[1] + QUADS[0]), Usd.TimeCode(1.0))
    attr.Set(Vt.IntArray(QUADS[0] + QUADS[1]), Usd.TimeCode(2.0))
    stage.GetRootLayer().Save()
    m = polypat.load(path)
    assert [f.tolist() for f in m.faces] == QUADS


def test_usd_diagnostics_lose_addresses_and_paths_and_fit_one_line(tmp_path):
    from polypat.io.usd import _strip_usd_noise

    path = tmp_path / "scene.usda"
    text = (
        f"Could not open asset @{path.resolve().parent / 'x.usda'}@ for reference introduced by\n"
        f"   @{path.resolve()}@<World> (instantiating stage on stage @{path}@ <0x7f3a2c>)\n"
        "on @anon:0x55d1c0ffee:polypat.usda@"
    )
    assert _strip_usd_noise(text, path) == (
        f"Could not open asset @{path.resolve().parent / 'x.usda'}@ for reference introduced by "
        "@scene.usda@<World> on @(session layer)@"
    )
    assert len(_strip_usd_noise("word " * 100)) == 300

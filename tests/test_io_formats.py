"""OBJ, OFF, PLY and trimesh formats: exact n-gon round trips, attributes, parsing details, clear errors."""

from __future__ import annotations

import logging

import numpy as np
import pytest

import polypat
from polypat import FormatError, MeshError, PolyMesh
from polypat.io import format_for

POLY_EXTS = [".usda", ".obj", ".off", ".ply"]


def ngon_mesh() -> PolyMesh:
    """A triangle, a quad, a hexagon and an octagon sharing edges, with awkward coordinates."""
    rng = np.random.default_rng(7)
    V = rng.random((15, 3)) * [1e3, 1e-3, 1.0] - 0.5
    faces = [[0, 1, 2], [2, 1, 3, 4], [4, 3, 5, 6, 7, 8], [8, 7, 9, 10, 11, 12, 13, 14]]
    return PolyMesh(V, faces, name="ngons")


@pytest.mark.parametrize("src", POLY_EXTS)
@pytest.mark.parametrize("dst", POLY_EXTS)
def test_conversion_matrix_is_exact(tmp_path, src, dst):
    m = ngon_mesh()
    a, b = tmp_path / f"a{src}", tmp_path / f"b{dst}"
    polypat.save(a, m)
    polypat.save(b, polypat.load(a))
    r = polypat.load(b)
    assert r.face_counts.tolist() == [3, 4, 6, 8]
    assert r.face_indices.tolist() == m.face_indices.tolist()
    assert np.array_equal(r.vertices, m.vertices)  # every path keeps float64 exactly


# -------------------------------------------------------------------- OBJ
def test_obj_corner_forms_and_negative_indices(tmp_path):
    text = """# comment line
mtllib x.mtl
v 0 0 0
v 1 0 0
v 1 1 0   # trailing comment
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl red
s off
f 1/1/1 2/2/1 3/3/1 \\
  4/4/1
f -4//-1 -2//-1 -1//-1
"""
    path = tmp_path / "forms.obj"
    path.write_text(text)
    (m,) = polypat.load_all(path)
    assert m.face_counts.tolist() == [4, 3] and m.face_indices.tolist() == [0, 1, 2, 3, 0, 2, 3]
    assert "uv" not in m.corner_data  # the second face has no vt
    assert np.allclose(m.corner_data["normal"], [0, 0, 1])
    path.write_text(
        text.replace("v 0 1 0", "v\t0\t1\t0").replace("f -4//-1 -2//-1 -1//-1", "f -4/1 -2/3 -1/4")
    )
    (m,) = polypat.load_all(path)
    assert m.corner_data["uv"].tolist()[4:] == [[0, 0], [1, 1], [0, 1]]


def test_obj_objects_and_groups(tmp_path):
    text = (
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\n"
        "o first\ng left\nf 1 2 3\ng right\nf 1 3 2\no second\nf 4 5 6\n"
    )
    path = tmp_path / "multi.obj"
    path.write_text(text)
    a, b = polypat.load_all(path)
    assert (a.name, a.n_vertices, a.n_faces) == ("first", 3, 2)
    assert (b.name, b.face_indices.tolist()) == ("second", [0, 1, 2])
    assert np.allclose(b.vertices[0], [5, 0, 0])
    groups = polypat.load_all(path, split="group")
    assert [g.name for g in groups] == ["left", "right", "second"]
    (one,) = polypat.load_all(path, split="none")
    assert one.n_faces == 3 and one.face_data["polypat:group"].tolist() == [
        "left",
        "right",
        "right",
    ]
    # groups survive a round trip
    polypat.save(tmp_path / "g.obj", one)
    (again,) = polypat.load_all(tmp_path / "g.obj", split="none")
    assert again.face_data["polypat:group"].tolist() == ["left", "right", "right"]
    # several meshes -> several objects
    polypat.save(tmp_path / "ab.obj", [a, b])
    assert [m.name for m in polypat.load_all(tmp_path / "ab.obj")] == ["first", "second"]


def test_obj_attributes_round_trip(tmp_path, caplog):
    m = ngon_mesh()
    rng = np.random.default_rng(0)
    m = m.copy(
        vertex_data={"color": rng.random((15, 3)), "w": rng.random(15)},
        corner_data={"uv": rng.random((21, 2)), "normal": rng.random((21, 3))},
    )
    path = tmp_path / "attrs.obj"
    with caplog.at_level(logging.WARNING, logger="polypat.io"):
        polypat.save(path, m)
    assert "OBJ cannot hold vertex 'w'" in caplog.text
    r = polypat.load(path)
    assert np.array_equal(r.vertex_data["color"], m.vertex_data["color"])
    assert np.array_equal(r.corner_data["uv"], m.corner_data["uv"])
    assert np.array_equal(r.corner_data["normal"], m.corner_data["normal"])
    assert set(r.vertex_data) == {"color"}


@pytest.mark.parametrize(
    "text, message",
    [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "line 4: bad vertex index 'x'"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "index 0"),
        ("v 0 0\nf 1 1 1\n", "fewer than 3 coordinates"),
        ("v 0 0 zero\n", "bad vertex value 'zero'"),
        ("hello world\nthis is text\n", "no OBJ vertex or face statements"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/5 2/1 3/1\n", "line 5: vt index out of range"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "refers to a vertex index that does not exist"),
    ],
)
def test_obj_errors(tmp_path, text, message):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(polypat.PolypatError, match=message) as info:
        polypat.load(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


# -------------------------------------------------------------------- OFF
def test_off_variants(tmp_path):
    path = tmp_path / "c.off"
    path.write_text(
        "COFF 4 2 0\n# a comment\n0 0 0 1 0 0\n1 0 0 0 1 0\n1 1 0 0 0 1\n0 1 0 1 1 1\n"
        "3 0 1 2 0.5 0.5 0.5\n3 0 2 3 1 1 1\n"
    )
    m = polypat.load(path)
    assert m.face_indices.tolist() == [0, 1, 2, 0, 2, 3]
    assert m.vertex_data["color"].tolist()[1] == [0, 1, 0]
    assert m.face_data["color"].tolist() == [[0.5] * 3, [1.0] * 3]
    polypat.save(tmp_path / "d.off", m)
    assert (tmp_path / "d.off").read_text().startswith("COFF")
    r = polypat.load(tmp_path / "d.off")
    assert np.array_equal(r.vertex_data["color"], m.vertex_data["color"])
    assert np.array_equal(r.face_data["color"], m.face_data["color"])


@pytest.mark.parametrize(
    "text, message",
    [
        ("PLY\n", "not an OFF file"),
        ("OFF\n", "lacks the vertex/face counts"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n", "truncated"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", "fewer indices than its count"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\nthree 0 1 2\n", "does not start with its vertex count"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n", "NaN or infinite"),
    ],
)
def test_off_errors(tmp_path, text, message):
    path = tmp_path / "bad.off"
    path.write_text(text)
    with pytest.raises(polypat.PolypatError, match=message):
        polypat.load(path)


# -------------------------------------------------------------------- PLY
def attributed_mesh() -> PolyMesh:
    m = ngon_mesh()
    rng = np.random.default_rng(3)
    return m.copy(
        vertex_data={
            "normal": rng.random((15, 3)),
            "color": rng.integers(0, 255, (15, 3)).astype(np.uint8),
            "quality": rng.random(15).astype(np.float32),
            "id": np.arange(15),
            "uv": rng.random((15, 2)),
        },
        face_data={
            "polypat:planarity": rng.random(4),
            "polypat:source_kind": np.array([0, 1, 2, 3], np.int8),
            "keep": np.array([True, False, True, True]),
        },
        corner_data={
            "texcoord": rng.random((21, 2)).astype(np.float32),
            "polypat:corner": np.arange(21),
        },
    )


@pytest.mark.parametrize("binary", [True, False])
def test_ply_round_trip_with_properties(tmp_path, binary):
    m = attributed_mesh()
    path = tmp_path / "a.ply"
    polypat.save(path, m, binary=binary)
    head = path.read_bytes()[:200].decode("ascii", "replace")
    assert ("binary_little_endian" in head) == binary
    r = polypat.load(path)
    for kind in ("vertex", "face", "corner"):
        src, got = getattr(m, f"{kind}_data"), getattr(r, f"{kind}_data")
        assert set(got) == set(src), kind
        for k in src:
            assert got[k].shape == src[k].shape and np.array_equal(got[k], src[k]), (kind, k)
    assert r.vertex_data["color"].dtype == np.uint8 and r.vertex_data["quality"].dtype == np.float32
    assert r.face_data["keep"].dtype == np.uint8  # PLY has no bool type: stored as uchar


def test_ply_big_endian_and_foreign_names(tmp_path):
    """A binary big-endian file as other tools write it: float coordinates, 'vertex_index', extra element."""
    header = (
        b"ply\nformat binary_big_endian 1.0\ncomment made by hand\nelement vertex 4\n"
        b"property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
        b"property uchar blue\nelement face 2\nproperty list uchar int vertex_index\nproperty int tag\n"
        b"element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    )
    vdt = np.dtype(
        [("x", ">f4"), ("y", ">f4"), ("z", ">f4"), ("r", "u1"), ("g", "u1"), ("b", "u1")]
    )
    verts = np.array(
        [(0, 0, 0, 255, 0, 0), (1, 0, 0, 0, 255, 0), (1, 1, 0, 0, 0, 255), (0, 1, 0, 9, 9, 9)], vdt
    )
    faces = b"".join(
        np.array([3], "u1").tobytes()
        + np.array(f, ">i4").tobytes()
        + np.array([t], ">i4").tobytes()
        for f, t in (([0, 1, 2], 5), ([0, 2, 3], 6))
    )
    edges = np.array([0, 1], ">i4").tobytes()
    path = tmp_path / "be.ply"
    path.write_bytes(header + verts.tobytes() + faces + edges)
    m = polypat.load(path)
    assert m.face_indices.tolist() == [0, 1, 2, 0, 2, 3] and m.face_data["tag"].tolist() == [5, 6]
    assert m.vertex_data["color"].tolist()[2] == [0, 0, 255]
    assert np.allclose(m.vertices[2], [1, 1, 0])


def test_ply_mixed_degrees_binary_fast_and_slow_paths(tmp_path):
    quads = PolyMesh(np.random.default_rng(0).random((8, 3)), [[0, 1, 2, 3], [4, 5, 6, 7]])
    polypat.save(tmp_path / "q.ply", quads)  # one list property, equal lengths: the vectorized path
    assert polypat.load(tmp_path / "q.ply").face_indices.tolist() == list(range(8))
    m = ngon_mesh()
    polypat.save(tmp_path / "n.ply", m)
    assert polypat.load(tmp_path / "n.ply").face_indices.tolist() == m.face_indices.tolist()


@pytest.mark.parametrize(
    "data, message",
    [
        (b"solid x\nfacet\n", "not a PLY file"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "no end_header"),
        (
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
            "lacks property z",
        ),
        (
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
            b"end_header\n1 2 3\n",
            "no face element",
        ),
        (
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n",
            "truncated",
        ),
        (
            b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n" + b"\x00" * 20,
            "truncated",
        ),
        (
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion x\nend_header\n",
            "header line 4",
        ),
        (
            b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 a 0\n0 1 0\n3 0 1 2\n",
            "non-numeric",
        ),
    ],
)
def test_ply_errors(tmp_path, data, message):
    path = tmp_path / "bad.ply"
    path.write_bytes(data)
    with pytest.raises(FormatError, match=message) as info:
        polypat.load(path)
    assert str(info.value).startswith(str(path))


def test_ply_drops_strings_with_a_warning(tmp_path, caplog):
    m = ngon_mesh().copy(face_data={"polypat:tile_type": np.array(["a", "b", "c", "d"])})
    with caplog.at_level(logging.WARNING, logger="polypat.io"):
        polypat.save(tmp_path / "s.ply", m)
    assert "polypat:tile_type" in caplog.text
    assert polypat.load(tmp_path / "s.ply").face_data == {}


# ---------------------------------------------------------------- trimesh
def test_reference_surfaces_via_trimesh(tmp_path):
    import trimesh

    box = trimesh.creation.box()
    box.export(tmp_path / "box.stl")
    m = polypat.load(tmp_path / "box.stl")
    assert m.n_faces == 12 and set(m.face_counts.tolist()) == {3}
    assert np.allclose(m.bounds, [[-0.5] * 3, [0.5] * 3])
    # STL's separate triangle corners are merged back into a closed surface
    assert m.n_vertices == 8 and m.euler_characteristic == 2 and m.validate().findings == []
    # GLB with two named meshes: triangulated panels in the file, polygons again when polypat reads it
    a = ngon_mesh()
    b = a.copy(name="other", vertices=a.vertices + 10)
    polypat.save(tmp_path / "s.glb", [a, b])
    assert (
        len(trimesh.load(tmp_path / "s.glb", process=False).geometry["ngons"].faces)
        == 1 + 2 + 4 + 6
    )
    meshes = {x.name: x for x in polypat.load_all(tmp_path / "s.glb")}
    assert set(meshes) == {"ngons", "other"}
    assert meshes["ngons"].face_indices.tolist() == a.face_indices.tolist()
    assert np.allclose(meshes["other"].vertices, b.vertices, atol=1e-3)  # glTF stores float32
    with pytest.raises(FormatError, match="stl holds one mesh per file, got 2"):
        polypat.save(tmp_path / "two.stl", [a, b])


def test_gltf_is_y_up_and_keeps_far_positions(tmp_path, caplog):
    """glTF is Y-up by its specification: a file from any glTF exporter reads Z-up, and what
    polypat writes opens upright elsewhere. Its float32 accessors are written relative to the
    node's translation, so a georeferenced mesh keeps its digits; STL warns when it cannot."""
    import trimesh

    up = trimesh.Trimesh(
        [[0, 0, 0], [1, 0, 0], [0, 2, 0]], [[0, 1, 2]], process=False
    )  # 2 m tall in Y
    up.export(tmp_path / "up.glb")
    m = polypat.load(tmp_path / "up.glb")
    assert np.allclose(m.vertices, [[0, 0, 0], [1, 0, 0], [0, 0, 2]])
    assert m.metadata["source_up_axis"] == "Y"
    # written back: Y-up again in the file, identical after reading
    polypat.save(tmp_path / "back.glb", m)
    raw = trimesh.load(tmp_path / "back.glb", process=False).to_geometry()
    assert np.allclose(np.sort(raw.vertices, axis=0), np.sort(up.vertices, axis=0))
    far = m.with_vertices(m.vertices * 0.3 + [500000.0, 5000000.0, 120.0])
    polypat.save(tmp_path / "far.gltf", far)
    assert np.abs(polypat.load(tmp_path / "far.gltf").vertices - far.vertices).max() < 1e-6
    with caplog.at_level(logging.WARNING, logger="polypat.io"):
        polypat.save(tmp_path / "far.stl", far)
    assert "STL stores float32" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="polypat.io"):
        polypat.save(tmp_path / "near.stl", m)
    assert "float32" not in caplog.text


def test_float32_files_far_from_the_origin_warn(tmp_path, caplog):
    """A georeferenced scan in binary STL or float PLY is rounded to 0.5 m steps at y ~ 5e6: say so."""
    import trimesh

    x, y = np.meshgrid(np.arange(6) * 0.25, np.arange(5) * 0.25)
    V = np.c_[x.ravel(), y.ravel(), np.zeros(30)]
    i = (np.arange(4)[:, None] * 6 + np.arange(5)[None, :]).ravel()
    F = np.r_[np.c_[i, i + 1, i + 7], np.c_[i, i + 7, i + 6]]
    for shift, warns in (([0.0, 0.0, 0.0], False), ([500000.0, 5000000.0, 120.0], True)):
        caplog.clear()
        for ext in ("stl", "ply"):
            trimesh.Trimesh(V + shift, F, process=False).export(
                tmp_path / f"scan.{ext}"
            )  # float32 both
            with caplog.at_level(logging.WARNING, logger="polypat.io"):
                polypat.load_all(tmp_path / f"scan.{ext}")
        assert caplog.text.count(
            "coordinates in float32: up to 5e+06 they are rounded to steps of 0.5"
        ) == (2 if warns else 0), caplog.text
    # a double-precision PLY of the same far mesh does not
    caplog.clear()
    polypat.save(tmp_path / "double.ply", PolyMesh(V + shift, F))
    with caplog.at_level(logging.WARNING, logger="polypat.io"):
        polypat.load_all(tmp_path / "double.ply")
    assert "float32" not in caplog.text


def test_trimesh_garbage_is_a_format_error(tmp_path):
    path = tmp_path / "bad.glb"
    path.write_bytes(b"glTF-but-not-really")
    with pytest.raises(
        FormatError, match="GLB header says 1953459757 bytes, the file has 19"
    ) as info:
        polypat.load(path)
    assert "\n" not in str(info.value)


# ----------------------------------------------------------------- common
@pytest.mark.parametrize("ext", [".usda", ".usdc", ".obj", ".off", ".ply", ".stl", ".glb"])
def test_empty_and_missing_files(tmp_path, ext):
    path = tmp_path / f"empty{ext}"
    path.write_bytes(b"")
    with pytest.raises(FormatError, match="empty file"):
        polypat.load(path)
    with pytest.raises(FormatError, match="no such file"):
        polypat.load(tmp_path / f"missing{ext}")


def test_unknown_endings_and_options(tmp_path):
    (tmp_path / "m.xyz3").write_text("1 2 3")
    with pytest.raises(
        FormatError, match="cannot read this file type; supported: .3dm, .glb, .gltf, .obj"
    ):
        polypat.load(tmp_path / "m.xyz3")
    with pytest.raises(FormatError, match="cannot write this file type"):
        polypat.save(tmp_path / "m.docx", ngon_mesh())
    with pytest.raises(FormatError, match="unknown OBJ option"):
        polypat.save(tmp_path / "m.obj", ngon_mesh(), binary=True)
    with pytest.raises(FormatError, match="ply writer: .*unexpected keyword"):
        polypat.save(tmp_path / "m.ply", ngon_mesh(), colour=True)
    with pytest.raises(FormatError, match="holds one mesh per file"):
        polypat.save(tmp_path / "m.off", [ngon_mesh(), ngon_mesh()])
    with pytest.raises(FormatError, match="folder does not exist"):
        polypat.save(tmp_path / "nope" / "m.obj", ngon_mesh())
    assert format_for("X.USDA").name == "usd" and format_for("a.b.ply").name == "ply"


def test_explicit_format_and_third_party_endings(tmp_path, fresh_registry):
    m = ngon_mesh()
    polypat.save(tmp_path / "m.dat", m, format="ply")
    assert (tmp_path / "m.dat").read_bytes().startswith(b"ply\n")
    assert (
        polypat.load(tmp_path / "m.dat", format="PLY").face_indices.tolist()
        == m.face_indices.tolist()
    )
    with pytest.raises(FormatError, match="no format 'nope' that can read; known: "):
        polypat.load(tmp_path / "m.dat", format="nope")
    # a third-party format claiming .obj as well does not replace the built-in reader
    from polypat import FormatDescriptor, hookimpl
    from polypat.registry import get_registry

    class Plugin:
        @hookimpl
        def polypat_register_formats(self):
            return [
                FormatDescriptor(
                    name="aaa-obj",
                    description="",
                    factory=None,
                    extensions=(".obj", ".xobj"),
                    reader=lambda path: [ngon_mesh()],
                )
            ]

    get_registry().register(Plugin(), name="third")
    assert format_for("x.obj").name == "obj" and format_for("x.xobj").name == "aaa-obj"
    assert format_for("x.obj", format="aaa-obj").name == "aaa-obj"


@pytest.mark.parametrize("ext", [".obj", ".off", ".ply", ".usda", ".glb", ".3dm"])
def test_writes_are_atomic(tmp_path, ext, monkeypatch):
    """A writer failing half-way leaves neither a partial file nor a temporary file."""
    import polypat.io.atomic as atomic

    path = tmp_path / f"out{ext}"
    path.write_bytes(b"previous")
    real_replace = atomic.os.replace

    def boom(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "replace", boom)
    with pytest.raises(FormatError, match="cannot write: No space left"):
        polypat.save(path, ngon_mesh())
    monkeypatch.setattr(atomic.os, "replace", real_replace)
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]
    mode = path.stat().st_mode
    polypat.save(path, ngon_mesh())
    assert path.stat().st_mode == mode  # replacing a file keeps its permissions


def test_new_files_are_not_private(tmp_path):
    import polypat.io.atomic as atomic

    path = tmp_path / "new.obj"
    polypat.save(path, ngon_mesh())
    assert path.stat().st_mode & 0o777 == 0o666 & ~atomic._UMASK


def test_nan_vertices_named(tmp_path):
    path = tmp_path / "nan.ply"
    m = ngon_mesh()
    V = m.vertices.copy()
    V[3, 1] = np.nan
    with pytest.raises(
        FormatError, match="vertex 3 .*coordinate nan: not a number; nothing was written"
    ):
        polypat.save(
            path, m.with_vertices(V)
        )  # save refuses it: the PLY writer itself makes the file
    from polypat.io.ply import write_ply

    write_ply(path, [m.with_vertices(V)])
    with pytest.raises(
        MeshError,
        match="nan.ply: invalid mesh: vertex coordinate is NaN or infinite \\(vertex 3\\)",
    ):
        polypat.load(path)

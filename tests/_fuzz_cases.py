"""Malformed inputs for every reader and for run configs (tests/test_fuzz_inputs.py).

Each case is ``(id, file name, content)``: ``content`` is the file's bytes, or a callable
``(folder) -> path`` for inputs that are no plain file (a folder, a dangling link, a config with
its supporting files). :func:`handmade` lists the crafted ones (each a known way a file goes
wrong: an exporter's bug, a truncated download, a hostile file); :func:`mutated` derives more
from valid files by seeded byte flips, truncations, splices and token swaps.
"""

from __future__ import annotations

import random
import struct

# ------------------------------------------------------------------ valid seeds
GRID_V = [(x, y, 0.1 * x * y) for y in range(3) for x in range(3)]
GRID_F = [(0, 1, 4, 3), (1, 2, 5, 4), (3, 4, 7, 6), (4, 5, 8, 7)]


def obj_text(V=GRID_V, F=GRID_F, extra: str = "") -> str:
    return (
        "".join(f"v {x} {y} {z}\n" for x, y, z in V)
        + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in F)
        + extra
    )


def off_text(V=GRID_V, F=GRID_F, magic: str = "OFF") -> str:
    return (
        f"{magic}\n{len(V)} {len(F)} 0\n"
        + "".join(f"{x} {y} {z}\n" for x, y, z in V)
        + "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in F)
    )


def ply_ascii(V=GRID_V, F=GRID_F, index_type: str = "int", faces=None, body_faces=None) -> str:
    faces = len(F) if faces is None else faces
    rows = (
        body_faces if body_faces is not None else [f"{len(f)} " + " ".join(map(str, f)) for f in F]
    )
    return (
        "ply\nformat ascii 1.0\n"
        f"element vertex {len(V)}\nproperty double x\nproperty double y\nproperty double z\n"
        f"element face {faces}\nproperty list uchar {index_type} vertex_indices\nend_header\n"
        + "".join(f"{x} {y} {z}\n" for x, y, z in V)
        + "\n".join(rows)
        + "\n"
    )


def ply_binary(
    V=GRID_V,
    F=GRID_F,
    n_vertices=None,
    n_faces=None,
    order: str = "<",
    count: str = "uchar",
    index: str = "int",
    body: bytes | None = None,
) -> bytes:
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    nv = len(V) if n_vertices is None else n_vertices
    nf = len(F) if n_faces is None else n_faces
    head = (
        f"ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
        f"property float z\nelement face {nf}\nproperty list {count} {index} vertex_indices\n"
        "end_header\n"
    ).encode()
    if body is None:
        cfmt = {"uchar": "B", "int": "i", "uint": "I", "ushort": "H"}[count]
        ifmt = {"int": "i", "uint": "I", "uchar": "B", "short": "h"}[index]
        body = b"".join(struct.pack(order + "3f", *v) for v in V)
        body += b"".join(struct.pack(order + cfmt + ifmt * len(f), len(f), *f) for f in F)
    return head + body


def usda_text(
    points=None,
    counts=None,
    indices=None,
    layer_meta: str = 'metersPerUnit = 1\n    upAxis = "Z"',
    prim_extra: str = "",
    xform_extra: str = "",
    header: str = "#usda 1.0",
) -> str:
    points = points if points is not None else ", ".join(f"({x}, {y}, {z})" for x, y, z in GRID_V)
    counts = counts if counts is not None else ", ".join(str(len(f)) for f in GRID_F)
    indices = indices if indices is not None else ", ".join(str(i) for f in GRID_F for i in f)
    return f"""{header}
(
    defaultPrim = "World"
    {layer_meta}
)

def Xform "World"
{{
    {xform_extra}
    def Mesh "grid"
    {{
        int[] faceVertexCounts = [{counts}]
        int[] faceVertexIndices = [{indices}]
        point3f[] points = [{points}]
        uniform token subdivisionScheme = "none"
        {prim_extra}
    }}
}}
"""


def usdc_bytes(tmp_factory) -> bytes:
    """A valid binary crate of the grid (written by USD itself)."""
    from pxr import Usd

    path = tmp_factory() / "seed.usdc"
    stage = Usd.Stage.CreateInMemory("seed.usda")
    stage.GetRootLayer().ImportFromString(usda_text())
    stage.GetRootLayer().Export(str(path))
    return path.read_bytes()


# ------------------------------------------------------------------ hand-made cases
def _deep_json(n: int) -> str:
    return '{"a": ' * n + "1" + "}" * n


def handmade() -> list[tuple[str, str, object]]:
    V, F = GRID_V, GRID_F
    big = "9" * 40
    cases: list[tuple[str, str, object]] = []
    add = lambda cid, name, content: cases.append((cid, name, content))  # noqa: E731

    # --- OBJ
    add("obj-valid", "m.obj", obj_text())
    add("obj-huge-index", "m.obj", obj_text(extra=f"f 1 2 {big}\n"))
    add("obj-huge-negative-index", "m.obj", obj_text(extra=f"f 1 2 -{big}\n"))
    add("obj-int64-index", "m.obj", obj_text(extra="f 1 2 9223372036854775807\n"))
    add("obj-index-0", "m.obj", obj_text(extra="f 0 1 2\n"))
    add("obj-index-out-of-range", "m.obj", obj_text(extra="f 1 2 99\n"))
    add("obj-negative-beyond", "m.obj", obj_text(extra="f -1 -2 -99\n"))
    add("obj-float-index", "m.obj", obj_text(extra="f 1.5 2 3\n"))
    add("obj-word-index", "m.obj", obj_text(extra="f a b c\n"))
    add("obj-huge-vt-index", "m.obj", obj_text(F=[]) + "vt 0 0\nf 1/1 2/1 4/" + big + "\n")
    add("obj-huge-vn-index", "m.obj", obj_text(F=[]) + "vn 0 0 1\nf 1//1 2//1 4//" + big + "\n")
    add("obj-bad-corner", "m.obj", obj_text(F=[]) + "f 1/2/3/4 2 3\n")
    add("obj-nan", "m.obj", obj_text(V=[(float("nan"), 0, 0)] + V[1:]))
    add("obj-inf", "m.obj", obj_text(V=[(float("inf"), 0, 0)] + V[1:]))
    add(
        "obj-1e308",
        "m.obj",
        obj_text(V=[(1e308 * (i % 3 - 1), 1e308, -1e308 * (i % 2)) for i, _ in enumerate(V)]),
    )
    add("obj-1e200", "m.obj", obj_text(V=[(x * 1e200, y * 1e200, z * 1e200) for x, y, z in V]))
    add("obj-1e-300", "m.obj", obj_text(V=[(x * 1e-300, y * 1e-300, z * 1e-300) for x, y, z in V]))
    add("obj-overflow-literal", "m.obj", obj_text(V=V[:-1]) + "v 1e999 0 0\n")
    add("obj-two-coords", "m.obj", "v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n")
    add("obj-word-coord", "m.obj", "v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    add("obj-no-faces", "m.obj", "v 0 0 0\nv 1 0 0\n")
    add("obj-only-comments", "m.obj", "# nothing\n# here\n")
    add("obj-empty-face", "m.obj", obj_text(extra="f\n"))
    add("obj-one-vertex-face", "m.obj", obj_text(extra="f 1\n"))
    add("obj-two-vertex-face", "m.obj", obj_text(extra="f 1 2\n"))
    add("obj-coincident", "m.obj", obj_text(V=[(1, 1, 1)] * 9))
    add("obj-binary", "m.obj", b"\x00\x01\x02\x03" * 64)
    add("obj-nul-late", "m.obj", obj_text().encode() + b"\x00" * 10000 + b"v 0 0 0\n")
    add("obj-latin1", "m.obj", ("o caf\xe9\n" + obj_text()).encode("latin-1"))
    add("obj-utf16", "m.obj", obj_text().encode("utf-16"))
    add("obj-crlf", "m.obj", obj_text().replace("\n", "\r\n"))
    add("obj-continuation-eof", "m.obj", obj_text() + "f 1 2 \\")
    add("obj-long-line", "m.obj", "v " + " ".join(["1"] * 200000) + "\n" + obj_text())
    add("obj-many-objects", "m.obj", "".join(f"o part{i}\n" for i in range(500)) + obj_text())
    add("obj-groups-only", "m.obj", "g a\ng b\n" + obj_text())
    add("obj-color-mixed", "m.obj", "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0 0 1 0\nf 1 2 3\n")
    add("obj-vn-short", "m.obj", obj_text() + "vn 0 0\n")
    add("obj-mtllib-missing", "m.obj", "mtllib nowhere.mtl\nusemtl x\n" + obj_text())
    add(
        "obj-nonmanifold",
        "m.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    # --- OFF
    add("off-valid", "m.off", off_text())
    add("off-huge-counts", "m.off", off_text().replace(f"{len(V)} {len(F)} 0", f"{big} {big} 0"))
    add("off-huge-face-count", "m.off", off_text().replace("\n4 0 1 4 3\n", f"\n{big} 0 1 4 3\n"))
    add("off-huge-index", "m.off", off_text().replace("\n4 0 1 4 3\n", f"\n4 0 1 4 {big}\n"))
    add("off-negative-index", "m.off", off_text().replace("\n4 0 1 4 3\n", "\n4 0 1 4 -3\n"))
    add("off-float-index", "m.off", off_text().replace("\n4 0 1 4 3\n", "\n4 0 1 4 2.5\n"))
    add("off-negative-counts", "m.off", off_text().replace(f"{len(V)} {len(F)} 0", "-1 4 0"))
    add("off-truncated", "m.off", off_text()[:-20])
    add("off-no-counts", "m.off", "OFF\n")
    add("off-bad-magic", "m.off", off_text().replace("OFF", "FOO", 1))
    add("off-4d", "m.off", off_text(magic="4OFF"))
    add("off-stoff", "m.off", off_text(magic="STOFF"))
    add("noff-without-normals", "m.off", off_text(magic="NOFF"))
    add(
        "noff-with-normals",
        "m.off",
        "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n",
    )
    add("coff-rgba", "m.off", "COFF\n3 1 0\n0 0 0 1 0 0 1\n1 0 0 0 1 0 1\n0 1 0 0 0 1 1\n3 0 1 2\n")
    add("off-ragged-vertices", "m.off", "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n")
    add("off-face-short", "m.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n")
    add("off-face-words", "m.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\nthree 0 1 2\n")
    add(
        "off-1e308",
        "m.off",
        off_text(V=[(1e308, -1e308 * (i % 2), 1e308) for i, _ in enumerate(V)]),
    )
    add("off-nan", "m.off", off_text(V=[(float("nan"),) * 3] + V[1:]))
    add("off-coincident", "m.off", off_text(V=[(2, 2, 2)] * 9))
    add("off-binary", "m.off", b"OFF BINARY\n" + b"\xff" * 100)
    # --- PLY ascii
    add("ply-ascii-valid", "m.ply", ply_ascii())
    add(
        "ply-ascii-index-wraps",
        "m.ply",
        ply_ascii(body_faces=["3 0 1 4294967297"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-index-1e20",
        "m.ply",
        ply_ascii(body_faces=["3 0 1 1e20"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-index-float",
        "m.ply",
        ply_ascii(body_faces=["4 0.9 1.9 4 3"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-index-2.99",
        "m.ply",
        ply_ascii(body_faces=["4 0 1 4 2.99"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-index-negative",
        "m.ply",
        ply_ascii(body_faces=["4 0 1 4 -3"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-index-huge",
        "m.ply",
        ply_ascii(body_faces=[f"4 0 1 4 {big}"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-index-nan",
        "m.ply",
        ply_ascii(body_faces=["4 0 1 4 nan"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-count-float",
        "m.ply",
        ply_ascii(body_faces=["4.5 0 1 4 3"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add(
        "ply-ascii-count-negative",
        "m.ply",
        ply_ascii(body_faces=["-4 0 1 4 3"] + [f"4 {' '.join(map(str, f))}" for f in F[1:]]),
    )
    add("ply-ascii-count-huge", "m.ply", ply_ascii(faces=1, body_faces=[f"{big} 0 1 4 3"]))
    add(
        "ply-ascii-uchar-index-300",
        "m.ply",
        ply_ascii(index_type="uchar", faces=1, body_faces=["4 0 1 4 300"]),
    )
    add(
        "ply-ascii-short-index-overflow",
        "m.ply",
        ply_ascii(index_type="short", faces=1, body_faces=["4 0 1 4 70000"]),
    )
    add("ply-ascii-truncated", "m.ply", ply_ascii()[:-15])
    add("ply-ascii-face-count-1e12", "m.ply", ply_ascii(faces=10**12))
    add(
        "ply-ascii-vertex-count-huge",
        "m.ply",
        ply_ascii().replace(f"element vertex {len(V)}", f"element vertex {big}"),
    )
    add(
        "ply-ascii-negative-count",
        "m.ply",
        ply_ascii().replace(f"element vertex {len(V)}", "element vertex -3"),
    )
    add(
        "ply-ascii-1e308",
        "m.ply",
        ply_ascii(V=[(1e308, 1e308 * (i % 2), -1e308) for i, _ in enumerate(V)]),
    )
    add("ply-ascii-words", "m.ply", ply_ascii().replace("end_header\n0 ", "end_header\nzero ", 1))
    add("ply-no-end-header", "m.ply", "ply\nformat ascii 1.0\nelement vertex 3\n")
    add("ply-no-format", "m.ply", "ply\nelement vertex 0\nend_header\n")
    add("ply-unknown-format", "m.ply", ply_ascii().replace("format ascii", "format ebcdic"))
    add("ply-unknown-type", "m.ply", ply_ascii().replace("property double x", "property quad x"))
    add(
        "ply-no-face",
        "m.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n",
    )
    add("ply-no-xyz", "m.ply", ply_ascii().replace("property double z\n", "property double w\n"))
    add("ply-property-first", "m.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n")
    add("ply-non-ascii-header", "m.ply", b"ply\nformat ascii 1.0\ncomment \xff\xfe\nend_header\n")
    add("ply-not-ply", "m.ply", "hello world\n")
    add("ply-ascii-nul-body", "m.ply", ply_ascii().encode() + b"\x00" * 5000)
    add("ply-ascii-coincident", "m.ply", ply_ascii(V=[(3, 3, 3)] * 9))
    add(
        "ply-ascii-list-vertex",
        "m.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty list uchar float x\n"
        "property float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
        "1 0 0 0\n1 1 0 0\n1 0 1 0\n",
    )
    # --- PLY binary
    add("ply-bin-valid", "m.ply", ply_binary())
    add("ply-bin-big-endian", "m.ply", ply_binary(order=">"))
    add("ply-bin-faces-1e12", "m.ply", ply_binary(n_faces=10**12))
    add("ply-bin-faces-1e9", "m.ply", ply_binary(n_faces=10**9))
    add("ply-bin-vertices-1e12", "m.ply", ply_binary(n_vertices=10**12))
    add("ply-bin-vertices-1e18", "m.ply", ply_binary(n_vertices=10**18))
    add("ply-bin-vertices-2e19", "m.ply", ply_binary(n_vertices=2 * 10**19))
    add("ply-bin-truncated-vertices", "m.ply", ply_binary()[:200])
    add("ply-bin-truncated-faces", "m.ply", ply_binary()[:-3])
    add(
        "ply-bin-uint-count-huge",
        "m.ply",
        ply_binary(
            count="uint",
            body=b"".join(struct.pack("<3f", *v) for v in V) + struct.pack("<Ii", 4000000000, 0),
        ),
    )
    add(
        "ply-bin-int-count-negative",
        "m.ply",
        ply_binary(
            count="int",
            body=b"".join(struct.pack("<3f", *v) for v in V) + struct.pack("<ii", -5, 0) * 4,
        ),
    )
    add(
        "ply-bin-index-uint-wrap",
        "m.ply",
        ply_binary(index="uint", F=[(0, 1, 4, 4294967295)] + F[1:]),
    )
    add("ply-bin-index-negative", "m.ply", ply_binary(F=[(0, 1, 4, -2)] + F[1:]))
    add("ply-bin-index-out-of-range", "m.ply", ply_binary(F=[(0, 1, 4, 99)] + F[1:]))
    add("ply-bin-nan", "m.ply", ply_binary(V=[(float("nan"), 0, 0)] + V[1:]))
    add("ply-bin-inf", "m.ply", ply_binary(V=[(float("inf"), 0, 0)] + V[1:]))
    add(
        "ply-bin-f32-max",
        "m.ply",
        ply_binary(V=[(3.4e38, -3.4e38 * (i % 2), 3.4e38) for i, _ in enumerate(V)]),
    )
    add("ply-bin-coincident", "m.ply", ply_binary(V=[(1, 2, 3)] * 9))
    add("ply-bin-empty-body", "m.ply", ply_binary(body=b""))
    add("ply-bin-zero-faces", "m.ply", ply_binary(F=[], n_faces=0))
    add(
        "ply-bin-ragged-faces",
        "m.ply",
        ply_binary(F=[(0, 1, 4), (1, 2, 5, 4), (3, 4, 7, 6, 3), (4, 5, 8, 7)]),
    )
    add("ply-bin-trailing-garbage", "m.ply", ply_binary() + b"\x00" * 4096)
    # --- USDA
    add("usda-valid", "m.usda", usda_text())
    add("usda-mpu-0", "m.usda", usda_text(layer_meta='metersPerUnit = 0\n    upAxis = "Z"'))
    add("usda-mpu-negative", "m.usda", usda_text(layer_meta='metersPerUnit = -1\n    upAxis = "Z"'))
    add("usda-mpu-nan", "m.usda", usda_text(layer_meta='metersPerUnit = nan\n    upAxis = "Z"'))
    add("usda-mpu-inf", "m.usda", usda_text(layer_meta='metersPerUnit = inf\n    upAxis = "Z"'))
    add("usda-upaxis-x", "m.usda", usda_text(layer_meta='metersPerUnit = 1\n    upAxis = "X"'))
    add("usda-no-meta", "m.usda", usda_text(layer_meta=""))
    add(
        "usda-scale-0",
        "m.usda",
        usda_text(
            xform_extra="double3 xformOp:scale = (0, 0, 0)\n    uniform token[] "
            'xformOpOrder = ["xformOp:scale"]'
        ),
    )
    add(
        "usda-scale-1e300",
        "m.usda",
        usda_text(
            xform_extra="double3 xformOp:scale = (1e300, 1e300, 1e300)\n    "
            'uniform token[] xformOpOrder = ["xformOp:scale"]'
        ),
    )
    add(
        "usda-nan-xform",
        "m.usda",
        usda_text(
            xform_extra="double3 xformOp:translate = (nan, 0, 0)\n    "
            'uniform token[] xformOpOrder = ["xformOp:translate"]'
        ),
    )
    add(
        "usda-deep-metadata",
        "m.usda",
        usda_text(prim_extra=f"custom string polypat:metadata = '{_deep_json(5000)}'"),
    )
    add(
        "usda-bad-metadata",
        "m.usda",
        usda_text(prim_extra="custom string polypat:metadata = '{not json'"),
    )
    add(
        "usda-list-metadata",
        "m.usda",
        usda_text(prim_extra="custom string polypat:metadata = '[1, 2]'"),
    )
    add(
        "usda-index-out-of-range",
        "m.usda",
        usda_text(indices="0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 99"),
    )
    add(
        "usda-index-negative",
        "m.usda",
        usda_text(indices="0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, -1"),
    )
    add("usda-counts-mismatch", "m.usda", usda_text(counts="4, 4, 4, 5"))
    add("usda-count-negative", "m.usda", usda_text(counts="4, 4, 4, -4"))
    add("usda-count-zero", "m.usda", usda_text(counts="4, 4, 4, 0, 4"))
    add("usda-no-points", "m.usda", usda_text().replace("point3f[] points", "point3f[] unused"))
    add("usda-no-mesh", "m.usda", '#usda 1.0\ndef Xform "World"\n{\n}\n')
    add("usda-syntax-error", "m.usda", usda_text().replace("{", "(", 2))
    add(
        "usda-points-1e38",
        "m.usda",
        usda_text(points=", ".join(f"({x * 1e38}, {y * 1e38}, 0)" for x, y, _ in V)),
    )
    add(
        "usda-points-inf",
        "m.usda",
        usda_text(
            points=", ".join(f"({'inf' if i == 0 else x}, {y}, 0)" for i, (x, y, _) in enumerate(V))
        ),
    )
    add("usda-coincident", "m.usda", usda_text(points=", ".join(["(1, 1, 1)"] * 9)))
    add(
        "usda-double-points-disagree",
        "m.usda",
        usda_text(prim_extra="custom double3[] polypat:points = [(5, 5, 5)]"),
    )
    add("usda-holes-out-of-range", "m.usda", usda_text(prim_extra="int[] holeIndices = [7]"))
    add(
        "usda-primvar-wrong-length",
        "m.usda",
        usda_text(prim_extra='float[] primvars:w = [1, 2] (\n interpolation = "vertex"\n)'),
    )
    add(
        "usda-primvar-bad-indices",
        "m.usda",
        usda_text(
            prim_extra='float[] primvars:w = [1, 2] (\n interpolation = "vertex"\n)\nint[] primvars:w:indices = [0, 5, 9, 0, 0, 0, 0, 0, 0]'
        ),
    )
    add(
        "usda-subset-out-of-range",
        "m.usda",
        usda_text(
            prim_extra='def GeomSubset "s" (\n) {\n uniform token elementType = "face"\n uniform token familyName = '
            '"polypat:tileType"\n int[] indices = [0, 40]\n}'
        ),
    )
    add(
        "usda-missing-reference",
        "m.usda",
        usda_text(prim_extra="").replace(
            'def Xform "World"', 'def Xform "World" (\n    references = @./nowhere.usda@\n)'
        ),
    )
    add(
        "usda-missing-sublayer",
        "m.usda",
        usda_text(layer_meta="metersPerUnit = 1\n    subLayers = [@./nowhere.usda@]"),
    )
    add(
        "usda-missing-payload",
        "m.usda",
        usda_text().replace(
            'def Xform "World"', 'def Xform "World" (\n    payload = @./nowhere.usda@\n)'
        ),
    )
    add(
        "usda-self-reference",
        "m.usda",
        usda_text().replace(
            'def Xform "World"', 'def Xform "World" (\n    references = @./m.usda@\n)'
        ),
    )
    add(
        "usda-self-sublayer",
        "m.usda",
        usda_text(layer_meta="metersPerUnit = 1\n    subLayers = [@./m.usda@]"),
    )
    add(
        "usda-reference-outside",
        "m.usda",
        usda_text().replace(
            'def Xform "World"',
            'def Xform "World" (\n    references = @/nonexistent/dir/x.usda@\n)',
        ),
    )
    add("usda-wrong-version", "m.usda", usda_text(header="#usda 99.0"))
    add("usda-not-usd", "m.usda", "this is not a usd file\n")
    add("usda-nul", "m.usda", usda_text().encode()[:200] + b"\x00" * 300)
    add(
        "usda-animated-only",
        "m.usda",
        usda_text()
        .replace("point3f[] points = [", "point3f[] points.timeSamples = { 0: [")
        .replace("(2, 2, 0.4)]", "(2, 2, 0.4)] }"),
    )
    add("usda-huge-array-decl", "m.usda", usda_text(counts="4, 4, 4, 4" + ", 4" * 20000))
    add("usda-deep-nesting", "m.usda", "#usda 1.0\n" + 'def Xform "a" {\n' * 300 + "}\n" * 300)
    # --- odd files (ending and content disagree, odd kinds of files)
    add("empty-obj", "m.obj", b"")
    add("empty-usda", "m.usda", b"")
    add("empty-ply", "m.ply", b"")
    add("whitespace-off", "m.off", b"   \n\n  \n")
    add("png-as-obj", "m.obj", b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)
    add("obj-as-ply", "m.ply", obj_text())
    add("ply-as-obj", "m.obj", ply_binary())
    add("usda-as-obj", "m.obj", usda_text())
    add("obj-as-usda", "m.usda", obj_text())
    add("obj-as-usdc", "m.usdc", obj_text())
    add("random-as-usdc", "m.usdc", bytes(random.Random(5).randrange(256) for _ in range(3000)))
    add("usdc-magic-only", "m.usdc", b"PXR-USDC" + b"\x00" * 100)
    add("zip-as-usdz", "m.usdz", b"PK\x03\x04" + b"\x00" * 60)
    add("text-as-usdz", "m.usdz", "hello")
    add("text-as-stl", "m.stl", "solid x\nfacet normal 0 0 1\nendsolid\n")
    add("garbage-as-glb", "m.glb", b"glTF" + b"\xff" * 40)
    add("unknown-ending", "m.xyz", obj_text())
    add("no-ending", "mesh", obj_text())
    add("folder", "m.obj", _folder)
    add("dangling-link", "m.obj", _dangling_link)
    add("link-to-folder", "m.obj", _link_to_folder)
    return cases


def _folder(folder):
    p = folder / "m.obj"
    p.mkdir()
    return p


def _dangling_link(folder):
    p = folder / "m.obj"
    p.symlink_to(folder / "nowhere.obj")
    return p


def _link_to_folder(folder):
    (folder / "sub").mkdir()
    p = folder / "m.obj"
    p.symlink_to(folder / "sub")
    return p


# ------------------------------------------------------------------ mutations
def _flip_bytes(data: bytes, rng: random.Random, n: int) -> bytes:
    b = bytearray(data)
    for _ in range(n):
        i = rng.randrange(len(b))
        b[i] = rng.randrange(256)
    return bytes(b)


_TOKENS = [
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "4294967297",
    "9" * 30,
    "1.5",
    "x",
    "",
    "/",
    "//",
    "\\",
    "#",
    "f",
    "v",
    "-0",
    "1e-320",
    "2147483648",
    "-2147483649",
]


def _swap_tokens(text: str, rng: random.Random, n: int) -> str:
    words = text.split(" ")
    for _ in range(n):
        words[rng.randrange(len(words))] = rng.choice(_TOKENS)
    return " ".join(words)


def mutated(
    seeds: dict[str, tuple[str, bytes]], count: int, seed: int = 0
) -> list[tuple[str, str, bytes]]:
    """``count`` mutations per seed file (``id -> (file name, bytes)``): byte flips, truncations,
    duplicated spans and (for text) token swaps, from a seeded generator."""
    out = []
    for sid, (name, data) in sorted(seeds.items()):
        rng = random.Random(f"{seed}:{sid}")
        text = data.decode("latin-1")
        is_text = not any(c in data[:4096] for c in b"\x00\x01\x02\xff") and not data.startswith(
            b"PXR"
        )
        for k in range(count):
            how = rng.choice(
                ["flip", "truncate", "splice", "tokens"]
                if is_text
                else ["flip", "truncate", "splice"]
            )
            if how == "flip":
                new = _flip_bytes(data, rng, rng.randint(1, 8))
            elif how == "truncate":
                new = data[: rng.randrange(1, len(data))]
            elif how == "splice":
                a, b = sorted(rng.randrange(len(data)) for _ in range(2))
                at = rng.randrange(len(data))
                new = data[:at] + data[a:b] * rng.randint(1, 4) + data[at:]
            else:
                new = _swap_tokens(text, rng, rng.randint(1, 6)).encode("latin-1")
            out.append((f"{sid}-{how}-{k}", name, new))
    return out


# ------------------------------------------------------------------ configs
REFERENCE_OBJ = obj_text(
    V=[(x - 0.5, y - 0.5, 0.1 * (x - 0.5) * (y - 0.5)) for y in range(4) for x in range(4)],
    F=[
        f
        for y in range(3)
        for x in range(3)
        for f in (
            (4 * y + x, 4 * y + x + 1, 4 * y + x + 5),
            (4 * y + x, 4 * y + x + 5, 4 * y + x + 4),
        )
    ],
)

GOOD_CONFIG = """name = "fz"
[input]
reference = "ref.obj"
base = "base.obj"
[pattern]
name = "4.8.8"
[optimize]
iterations = 2
[output]
usd = true
png = false
report = true
"""


def _deep_array(n: int) -> str:
    return "[" * n + "]" * n


def _deep_table(n: int) -> str:
    return "{a = " * n + "1" + "}" * n


def configs() -> list[tuple[str, str]]:
    """(id, TOML text) of run configs, run next to ``ref.obj`` / ``base.obj`` (a quad grid) /
    ``hex.obj`` (a hexagon) / ``pattern.obj`` (a finished 4.8.8)."""
    g = GOOD_CONFIG
    c = [
        ("valid", g),
        ("valid-no-optimize", g.replace("iterations = 2", "enabled = false")),
        ("deep-array", g + f"x = {_deep_array(5000)}\n"),
        ("deep-array-100", g.replace("[input]", f"deep = {_deep_array(100)}\n[input]")),
        ("deep-inline-table", g.replace("[input]", f"deep = {_deep_table(5000)}\n[input]")),
        ("deep-inline-table-100", g.replace("[input]", f"deep = {_deep_table(100)}\n[input]")),
        ("nul-in-path", g.replace('"base.obj"', '"base\\u0000.obj"')),
        ("nul-in-name", g.replace('name = "fz"', 'name = "f\\u0000z"')),
        ("nul-in-pattern", g.replace('"4.8.8"', '"4.8\\u0000.8"')),
        ("nul-in-dir", g.replace("[output]", '[output]\ndir = "o\\u0000ut"')),
        ("nul-raw-byte", g.replace('name = "fz"', 'name = "f\x00z"')),
        (
            "base-kind-contradiction",
            g.replace('base = "base.obj"', 'base = "hex.obj"').replace(
                'name = "4.8.8"', 'name = "4.8.8"\noptions = { base_kind = "quad" }'
            ),
        ),
        (
            "base-kind-quad-on-quad",
            g.replace('name = "4.8.8"', 'name = "4.8.8"\noptions = { base_kind = "quad" }'),
        ),
        (
            "base-kind-bogus",
            g.replace('name = "4.8.8"', 'name = "4.8.8"\noptions = { base_kind = "oct" }'),
        ),
        ("not-toml", "this is = = not toml"),
        ("binary", "\x00\x01\x02"),
        ("empty", ""),
        ("unknown-key", g + "bogus = 1\n"),
        ("unknown-section", g + "[bogus]\nx = 1\n"),
        ("missing-input", g.replace("[input]", "[inputs]")),
        ("missing-base-file", g.replace('"base.obj"', '"nowhere.obj"')),
        ("base-is-folder", g.replace('"base.obj"', '"."')),
        ("base-bad-ending", g.replace('"base.obj"', '"ref.xyz"')),
        ("base-corrupt", g.replace('"base.obj"', '"corrupt.obj"')),
        ("base-coincident", g.replace('"base.obj"', '"coincident.obj"')),
        ("reference-corrupt", g.replace('"ref.obj"', '"corrupt.obj"')),
        ("reference-is-base", g.replace('"ref.obj"', '"base.obj"')),
        ("pattern-unknown", g.replace('"4.8.8"', '"9.9.9"')),
        ("pattern-for-hex", g.replace('"4.8.8"', '"3.4.6.4"')),
        ("pattern-int", g.replace('"4.8.8"', "488")),
        ("iterations-negative", g.replace("iterations = 2", "iterations = -5")),
        ("iterations-huge", g.replace("iterations = 2", f"iterations = {10**30}")),
        ("iterations-float", g.replace("iterations = 2", "iterations = 2.5")),
        ("iterations-string", g.replace("iterations = 2", 'iterations = "2"')),
        (
            "weights-nan",
            g.replace("iterations = 2", "iterations = 2\nweights = { planarity = nan }"),
        ),
        (
            "weights-inf",
            g.replace("iterations = 2", "iterations = 2\nweights = { planarity = inf }"),
        ),
        (
            "weights-negative",
            g.replace("iterations = 2", "iterations = 2\nweights = { planarity = -1.0 }"),
        ),
        (
            "weights-unknown",
            g.replace("iterations = 2", "iterations = 2\nweights = { bogus = 1.0 }"),
        ),
        (
            "weights-1e308",
            g.replace("iterations = 2", "iterations = 2\nweights = { planarity = 1e308 }"),
        ),
        ("solver-unknown", g.replace("iterations = 2", 'iterations = 2\nsolver = "bogus"')),
        ("options-unknown", g.replace("iterations = 2", "iterations = 2\noptions = { bogus = 1 }")),
        (
            "tolerance-nan",
            g.replace("iterations = 2", "iterations = 2\noptions = { tolerance = nan }"),
        ),
        (
            "terms-garbage",
            g.replace("iterations = 2", "iterations = 2\noptions = { terms = [[1, 2, 3]] }"),
        ),
        (
            "terms-bad-option",
            g.replace(
                "iterations = 2",
                'iterations = 2\noptions = { terms = [["planarity", { bogus = 1 }]] }',
            ),
        ),
        (
            "term-options-list",
            g.replace("iterations = 2", "iterations = 2\noptions = { term_options = [1] }"),
        ),
        ("symmetry-unknown", g + '[symmetry]\nkind = "bogus"\n'),
        ("strips-unknown", g + '[symmetry]\nstrips = "bogus"\n'),
        ("strips-seed-bad", g + '[symmetry]\nstrips = "seed:x:y"\n'),
        ("strips-family-huge", g + '[symmetry]\nstrips = "99999999999999999999"\n'),
        ("symmetry-options-unknown", g + '[symmetry]\nkind = "vertex"\noptions = { bogus = 1 }\n'),
        ("output-usd-path", g.replace("usd = true", 'usd = "../x.usda"')),
        ("output-usd-ending", g.replace("usd = true", 'usd = "x.obj"')),
        ("output-report-absolute", g.replace("report = true", 'report = "/outside/x.json"')),
        ("output-name-path", g.replace("[output]", '[output]\nname = "../x"')),
        ("name-dotdot", g.replace('name = "fz"', 'name = ".."')),
        ("name-empty", g.replace('name = "fz"', 'name = ""')),
        ("name-slash", g.replace('name = "fz"', 'name = "a/b"')),
        ("name-very-long", g.replace('name = "fz"', f'name = "{"n" * 5000}"')),
        ("render-size-zero", g.replace("png = false", "png = true\nrender = { size = [0, 0] }")),
        (
            "render-size-huge",
            g.replace("png = false", "png = true\nrender = { size = [100000000, 100000000] }"),
        ),
        (
            "render-color-unknown",
            g.replace("png = false", 'png = true\nrender = { color = "bogus" }'),
        ),
        ("sweep-in-run", g + '[sweep]\npattern = ["4.8.8"]\n'),
        (
            "base-and-pattern",
            g.replace('base = "base.obj"', 'base = "base.obj"\npattern = "pattern.obj"'),
        ),
        ("pattern-input-and-section", g.replace('base = "base.obj"', 'pattern = "pattern.obj"')),
        (
            "finished-pattern",
            g.replace('base = "base.obj"', 'pattern = "pattern.obj"').replace(
                '[pattern]\nname = "4.8.8"\n', ""
            ),
        ),
        ("optimize-without-reference", g.replace('reference = "ref.obj"\n', "")),
        ("duplicate-key", g.replace('name = "fz"', 'name = "fz"\nname = "fy"')),
        ("input-not-table", g.replace("[input]\n", "input = 3\n[x]\n")),
        ("unicode-name", g.replace('name = "fz"', 'name = "caf\u00e9-\u4e2d"')),
        ("very-long-string", g.replace('"4.8.8"', '"' + "4" * 100000 + '"')),
        ("huge-int", g.replace("iterations = 2", "iterations = " + "9" * 5000)),
        ("hand-bogus", g.replace('name = "4.8.8"', 'name = "4.8.8"\nhand = "middle"')),
        ("boundary-bogus", g.replace('name = "4.8.8"', 'name = "4.8.8"\nboundary = "open"')),
        (
            "pattern-option-nan",
            g.replace('name = "4.8.8"', 'name = "4.8.8"\noptions = { ratio = nan }'),
        ),
        (
            "pattern-option-huge",
            g.replace('name = "4.8.8"', 'name = "4.8.8"\noptions = { ratio = 1e308 }'),
        ),
        (
            "pattern-option-string",
            g.replace('name = "4.8.8"', 'name = "4.8.8"\noptions = { ratio = "x" }'),
        ),
        (
            "pattern-option-unknown",
            g.replace('name = "4.8.8"', 'name = "4.8.8"\noptions = { bogus = 1 }'),
        ),
        ("closed-pattern-open-reference", g.replace('base = "base.obj"', 'base = "cube.obj"')),
    ]
    return c

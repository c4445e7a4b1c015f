"""Every validation finding, triggered by a crafted bad file; safe repair."""

from __future__ import annotations

import numpy as np
import pytest

import polypat
from polypat import MeshError, PolyMesh
from polypat.validation import FINDING_CODES, repair, validate

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"

# code -> (file name, content, offending element indices)
BAD_FILES = {
    "empty": ("empty.obj", SQUARE, []),
    "index-out-of-range": (
        "oob.off",
        "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 9\n",
        [1],
    ),
    "degenerate-face": ("deg.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n2 2 3\n", [1]),
    "repeated-vertex": ("rep.obj", SQUARE + "f 1 2 3\nf 1 3 3 4\n", [1]),
    "duplicate-face": ("dup.obj", SQUARE + "f 1 2 3\nf 1 3 4\nf 2 1 3\n", [2]),  # face 0 reversed
    "non-finite": ("nan.obj", "v 0 0 0\nv 1 0 nan\nv 1 1 0\nf 1 2 3\n", [1]),
    "non-manifold-edge": (
        "fin.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
        [0],  # edge (0, 1)
    ),
    "non-manifold-vertex": (
        "bowtie.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv -1 0 0\nv -1 -1 0\nf 1 2 3\nf 1 4 5\n",
        [0],
    ),
    # both faces run the shared edge 2 -> 0; edges sorted: (0,1) (0,2) (0,3) (1,2) (2,3)
    "inconsistent-orientation": ("flip.obj", SQUARE + "f 1 2 3\nf 1 4 3\n", [1]),
    "zero-area-face": (
        "flat.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 1 1 0\nf 1 2 4\nf 2 3 4\nf 1 3 2\n",
        [2],
    ),
    "unused-vertex": ("unused.obj", SQUARE + "v 5 5 5\nf 1 2 3 4\n", [4]),
    # a triangle soup: the second triangle lists its own copies of corners 0 and 2
    "coincident-vertex": (
        "soup.obj",
        SQUARE[:24] + "v 0 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 4 5 6\n",
        [3, 4],
    ),
}


def test_every_code_has_a_crafted_file():
    assert set(BAD_FILES) == set(FINDING_CODES)


@pytest.mark.parametrize("code", sorted(BAD_FILES))
def test_finding_from_crafted_file(tmp_path, code):
    name, text, indices = BAD_FILES[code]
    path = tmp_path / name
    path.write_text(text)
    (mesh,) = polypat.load_all(path)
    report = validate(mesh)
    assert code in report, report.summary()
    finding = report[code]
    if indices is not None:
        assert finding.indices.tolist() == indices
    assert finding.severity == FINDING_CODES[code][0]
    if finding.severity == "error":
        with pytest.raises(MeshError) as info:
            polypat.load(path)
        message = str(info.value)
        assert message.startswith(str(path)) and "\n" not in message
        assert FINDING_CODES[code][1] in message
    else:
        polypat.load(path)  # warnings do not stop loading


def test_report_api():
    m = PolyMesh(np.r_[np.eye(3), [[5.0, 5, 5]]], [[0, 1, 2]])
    rep = validate(m)
    assert rep.ok and rep.codes() == {"unused-vertex"} and rep.warnings and not rep.errors
    d = rep.to_dict()
    assert (
        d["ok"] and d["findings"][0]["indices"] == [3] and d["findings"][0]["element"] == "vertex"
    )
    assert "vertex 3" in rep.summary()
    rep.raise_if_invalid()  # warnings only: no error


def test_repair_orientation_and_unused(tmp_path):
    # a 3x3 quad grid with three faces flipped and two unused vertices
    x, y = np.meshgrid(np.arange(4.0), np.arange(4.0))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(16)]
    i = (np.arange(3)[:, None] * 4 + np.arange(3)[None, :]).ravel()
    F = np.stack([i, i + 1, i + 5, i + 4], axis=1)
    F[[0, 4, 7]] = F[[0, 4, 7], ::-1]
    m = PolyMesh(
        np.r_[V, [[9.0, 9, 9], [8.0, 8, 8]]],
        F,
        vertex_data={"id": np.arange(18)},
        corner_data={"c": np.arange(36)},
    )
    assert {"inconsistent-orientation", "unused-vertex"} <= validate(m).codes()
    r = repair(m)
    assert validate(r).findings == []
    assert r.n_vertices == 16 and r.vertex_data["id"].tolist() == list(range(16))
    # the majority (6 of 9 faces point up) wins
    assert np.allclose(r.face_normals[:, 2], 1.0)
    # corner data follows its vertex through the flips
    for f in range(9):
        src = dict(
            zip(
                m.face(f).tolist(),
                m.corner_data["c"][m.face_offsets[f] : m.face_offsets[f + 1]].tolist(),
            )
        )
        got = dict(
            zip(
                r.face(f).tolist(),
                r.corner_data["c"][r.face_offsets[f] : r.face_offsets[f + 1]].tolist(),
            )
        )
        assert got == src
    # through load(repair=True) as well
    path = tmp_path / "m.ply"
    polypat.save(path, m)
    with pytest.raises(MeshError):
        polypat.load(path)
    assert polypat.load(path, repair=True).validate().findings == []


def test_repair_drops_repeated_corners_and_duplicate_faces(tmp_path, caplog):
    """Scan and CAD exports repeat corners ([a, b, b, c]) and faces; neither carries surface."""
    x, y = np.meshgrid(np.arange(3.0), np.arange(3.0))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(9)]
    quads = [[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]]
    # quad 1 with a repeated corner, quad 0 again (reversed), two collapsed faces
    faces = [quads[0], [1, 2, 2, 5, 4], *quads[2:], [4, 1, 0, 3], [6, 7, 6], [8, 8, 8]]
    m = PolyMesh(V, faces, face_data={"id": np.arange(7)})
    r = repair(m)
    assert validate(r).findings == []
    assert [f.tolist() for f in r.faces] == quads
    assert r.face_data["id"].tolist() == [0, 1, 2, 3]
    # a vertex repeated with others between (a figure eight) is no safe repair
    with pytest.raises(MeshError, match="same vertex twice"):
        repair(PolyMesh(V, quads + [[0, 1, 4, 0, 3]]))
    # a reference surface with them loads, saying what was dropped
    path = tmp_path / "scan.obj"
    polypat.save(path, m.copy(face_data={}))
    with caplog.at_level("WARNING", logger="polypat.io"):
        ref = polypat.load_reference(path)
    assert ref.n_faces == 4
    assert (
        "dropped 1 duplicate face(s), 2 face(s) of fewer than 3 vertices, 1 repeated corner(s)"
        in caplog.text
    )


def test_repair_refuses_mobius_strip():
    n = 8
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    inner = np.c_[np.cos(t) * 0.8, np.sin(t) * 0.8, np.zeros(n)]
    outer = np.c_[np.cos(t) * 1.2, np.sin(t) * 1.2, np.zeros(n)]
    V = np.r_[inner, outer]
    F = [[k, (k + 1) % n, n + (k + 1) % n, n + k] for k in range(n - 1)]
    F.append([n - 1, n, 0, 2 * n - 1])  # the half twist: the last quad joins inner to outer
    m = PolyMesh(V, F)
    assert "inconsistent-orientation" in validate(m)
    with pytest.raises(MeshError, match="non-orientable"):
        repair(m)


def test_repair_refuses_non_manifold(tmp_path):
    name, text, _ = BAD_FILES["non-manifold-edge"]
    (tmp_path / name).write_text(text)
    with pytest.raises(MeshError, match=str(tmp_path / name)):
        polypat.load(tmp_path / name, repair=True)


def _soup(mesh):
    """``mesh`` as a triangle soup: every face with its own copies of its corners."""
    flat = mesh.face_indices
    return PolyMesh(mesh.vertices[flat], np.arange(len(flat)).reshape(-1, 3))


def test_weld_undoes_a_triangle_soup(tmp_path, caplog):
    """STL and many CAD exports give every triangle its own corners; welding restores the surface."""
    from polypat.validation import weld

    x, y = np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 1, 4))
    V = np.c_[x.ravel(), y.ravel(), (x * y).ravel()]
    i = (np.arange(3)[:, None] * 5 + np.arange(4)[None, :]).ravel()
    grid = PolyMesh(V, np.r_[np.c_[i, i + 1, i + 6], np.c_[i, i + 6, i + 5]])
    soup = _soup(grid)
    assert soup.n_components == grid.n_faces and "coincident-vertex" in validate(soup)
    welded, merged = weld(soup)
    assert merged == soup.n_vertices - grid.n_vertices
    assert welded.n_components == 1 and validate(welded).findings == []
    assert np.array_equal(welded.vertices[welded.face_indices], soup.vertices[soup.face_indices])
    assert weld(grid)[0] is grid and weld(grid)[1] == 0
    # a reference surface and load(repair=True) weld it, saying so
    path = tmp_path / "soup.obj"
    polypat.save(path, soup)
    with caplog.at_level("WARNING", logger="polypat"):
        ref = polypat.load_reference(path)
    assert (
        ref.n_vertices == grid.n_vertices
        and ref.n_components == 1
        and ref.boundary_loops
        and len(ref.boundary_loops) == 1
    )
    assert any(
        "welded %d vertex(es)" % merged in r.getMessage() and str(path) in r.getMessage()
        for r in caplog.records
    )
    assert polypat.load(path, repair=True).n_vertices == grid.n_vertices


def test_reference_drops_stray_vertices(tmp_path, caplog):
    """A stray point far away would count in the reference's size (mean edge, extent)."""
    path = tmp_path / "stray.obj"
    path.write_text(SQUARE + "v 500 500 500\nf 1 2 3 4\n")
    with caplog.at_level("WARNING", logger="polypat"):
        ref = polypat.load_reference(path)
    assert ref.n_vertices == 4 and np.ptp(ref.vertices, axis=0).max() == 1.0
    assert any("dropped 1 vertex(es) that no face uses" in r.getMessage() for r in caplog.records)


def test_reference_keeps_coincident_vertices_when_welding_breaks_it(tmp_path, caplog):
    """Two sheets touching along a line, each with its own vertices there: welding would make the
    line a non-manifold edge, so the file's own vertices are kept (with a warning)."""
    V = [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],  # sheet 1
        [0, 0, 0],
        [1, 0, 0],
        [1, -1, 1],  # sheet 2 and 3 hinge on the edge (0,0,0)-(1,0,0)
        [0, 0, 0],
        [1, 0, 0],
        [1, -1, -1],
    ]
    path = tmp_path / "hinge.obj"
    polypat.save(path, PolyMesh(np.array(V, float), [[0, 1, 2, 3], [4, 6, 5], [7, 8, 9]]))
    with caplog.at_level("WARNING", logger="polypat"):
        ref = polypat.load_reference(path)
    assert ref.n_vertices == 10
    assert any("left its coincident vertices unwelded" in r.getMessage() for r in caplog.records)

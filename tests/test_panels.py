"""polypat panels: flat outlines, IDs, schedule, distinct shapes, cutting sheets (issue 18)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from polypat import PolyMesh, generate, lattice, load, save
from polypat.cli import main
from polypat.fabrication import PANEL_ID, PANEL_TYPE, distinct_types, flatten, panels

SQ3 = math.sqrt(3.0)


@pytest.fixture(scope="module")
def flat3464():
    return generate(lattice.planar("hex", 5, 4), "3.4.6.4")


def _cylinder(
    kind: str, nx: int, ny: int, a: float, b: float, R: float = 6.0
) -> tuple[PolyMesh, np.ndarray]:
    """A planar lattice wrapped onto the cylinder (a cos t, b sin t, y), x -> t about the centres' middle:
    the lattice's y (along the hexagons' vertical edges) runs along the rulings."""
    m = lattice.planar(kind, nx, ny)
    x0 = 0.5 * (m.face_centroids[:, 0].min() + m.face_centroids[:, 0].max())
    t = np.pi / 2 + (m.vertices[:, 0] - x0) / R
    V = np.stack([a * np.cos(t), b * np.sin(t), m.vertices[:, 1]], axis=1)
    return PolyMesh(V, face_counts=m.face_counts, face_indices=m.face_indices), m.face_centroids[
        :, 0
    ] - x0


# ------------------------------------------------------------------ distinct shapes (known answers)


def test_flat_3464_has_three_types(flat3464):
    r = panels(flat3464, sheet=(5000, 5000))
    assert r.summary["n_types"] == 3
    assert sorted(t.sides for t in r.types) == [3, 4, 6]
    assert sum(t.quantity for t in r.types) == flat3464.n_faces
    # every member of a type has its tile type: regular tiles
    for t in r.types:
        assert len(set(r.panels.tile_type[t.members])) == 1


def test_moved_vertex_gives_one_more_type(flat3464):
    lone = np.flatnonzero(flat3464.vertex_face_count == 1)  # a corner that only one panel has
    v = int(lone[0])
    for move, extra in ((3e-3, 1), (0.3e-3, 0)):  # 3x and 0.3x the 1 mm tolerance, in the plane
        V = flat3464.vertices.copy()
        V[v, 0] += move
        r = panels(flat3464.with_vertices(V), sheet=(5000, 5000), tolerance=1.0)
        assert r.summary["n_types"] == 3 + extra, move


@pytest.mark.parametrize("mirror", [True, False])
def test_hexagons_along_cylinder_rulings(mirror):
    """A hexagon's type is fixed by its angular position: on a circular cylinder all are congruent (a
    rotation about the axis and a translation along it); on an elliptic cylinder the nx columns of
    even rows and the nx of odd rows (shifted half a cell) give 2 nx positions that the ellipse's
    mirror symmetry pairs, so nx types, with mirror images counted apart as well (each hexagon is
    symmetric across the plane through its centre normal to the axis, so the mirror of a column is
    also a rotated copy)."""
    nx, ny = 5, 4
    circ, _ = _cylinder("hex", nx, ny, 6.0, 6.0)
    r = panels(circ, sheet=(9000, 9000), max_flatness=1e6, mirror=mirror)
    assert r.summary["n_types"] == 1
    assert r.summary["flatness_max"] > 10  # not planar: the best-fit planes' outlines are compared
    ell, xc = _cylinder("hex", nx, ny, 8.0, 5.0)
    r = panels(ell, sheet=(9000, 9000), max_flatness=1e6, mirror=mirror)
    positions = len(np.unique(np.round(np.abs(xc), 6)))
    assert positions == nx
    assert r.summary["n_types"] == nx
    # one type per mirror pair of angular positions
    for t in r.types:
        assert len(np.unique(np.round(np.abs(xc[t.members]), 6))) == 1


def test_mirror_images_counted_apart_with_no_mirror():
    """A non-symmetric quad and its mirror image: one type with mirror, two without."""
    q = np.array([[0, 0, 0], [1.0, 0, 0], [1.3, 0.8, 0], [0.2, 1.1, 0]])
    qm = q * np.array([-1, 1, 1]) + np.array([5.0, 0, 0])
    mesh = PolyMesh(np.concatenate([q, qm]), [[0, 1, 2, 3], [7, 6, 5, 4]])
    ps = flatten(mesh)
    assert len(distinct_types(ps, 1e-3, mirror=True)[1]) == 1
    assert len(distinct_types(ps, 1e-3, mirror=False)[1]) == 2


# ------------------------------------------------------------------ outlines


def _corner_angles_3d(mesh):
    V = mesh.vertices
    P, Pn, Pp = (
        V[mesh.face_indices],
        V[mesh.face_indices[mesh.next_corner]],
        V[mesh.face_indices[mesh.prev_corner]],
    )
    a, b = Pp - P, Pn - P
    return np.degrees(
        np.arccos(
            np.clip(
                np.einsum("ij,ij->i", a, b) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1),
                -1,
                1,
            )
        )
    )


def test_planar_outlines_match_the_faces():
    """Planar quads on an elliptic cylinder (rectangles between rulings) and a rotated (3,4,6,4): the
    outlines keep every edge and corner angle, and their frames put them back on the faces."""
    rng = np.random.default_rng(1)
    cyl, _ = _cylinder("quad", 8, 3, 8.0, 5.0, R=3.0)
    p = generate(lattice.planar("hex", 3, 3), "3.4.6.4")
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    p = p.with_vertices(p.vertices @ Q.T + 10.0)
    for mesh in (cyl, p):
        ps = flatten(mesh)
        assert ps.flatness.max() < 1e-12
        e3 = np.linalg.norm(
            mesh.vertices[mesh.face_indices[mesh.next_corner]] - mesh.vertices[mesh.face_indices],
            axis=1,
        )
        assert np.abs(ps.edge_length / e3 - 1).max() < 1e-9
        a3 = _corner_angles_3d(mesh)  # all convex here: the 3D angle is the interior angle
        assert np.abs(ps.corner_angle / a3 - 1).max() < 1e-9
        mean_edge = e3.mean()
        back = np.concatenate([ps.placed(f) for f in range(ps.n)])
        assert (
            np.linalg.norm(back - mesh.vertices[mesh.face_indices], axis=1).max() / mean_edge < 1e-9
        )
        # the frames are rigid
        R = ps.frames[:, :3, :3]
        assert np.abs(np.matmul(R.transpose(0, 2, 1), R) - np.eye(3)).max() < 1e-12
        assert np.all(ps.area > 0)  # counter-clockwise seen along the normal


def test_schedule_figures_and_folds():
    """Circular cylinder of N quad strips: fold N-gon angles 360/N across the rulings, 0 along them;
    rectangles' areas, bounding rectangles and 90 degree corners."""
    N, R = 12, 2.0
    m = lattice.planar("quad", N, 2)
    t = m.vertices[:, 0] * 2 * np.pi / N
    V = np.stack([R * np.cos(t), R * np.sin(t), m.vertices[:, 1]], axis=1)
    mesh = PolyMesh(V, face_counts=m.face_counts, face_indices=m.face_indices)
    r = panels(mesh, sheet=(3000, 3000), units="mm")
    rows = r.schedule()
    chord = 2 * R * math.sin(math.pi / N) * 1000
    for row in rows:
        assert row["area"] == pytest.approx(chord * 1000, rel=1e-9)
        assert sorted([row["rect_width"], row["rect_height"]]) == pytest.approx(
            sorted([chord, 1000.0]), rel=1e-9
        )
        assert row["min_angle"] == pytest.approx(90) and row["max_angle"] == pytest.approx(90)
        assert row["shortest_edge"] == pytest.approx(min(chord, 1000.0), rel=1e-9)
        folds = [e["fold"] for e in row["edges"] if e["fold"] is not None]
        for e in row["edges"]:
            if e["neighbor"] is None:
                continue
            assert e["neighbor"] in set(r.ids)
            assert abs(e["fold"]) < 1e-9 or e["fold"] == pytest.approx(360 / N, rel=1e-9)
        assert folds
    assert r.summary["n_types"] == 1


def test_reference_distances_in_units(flat3464):
    ref = flat3464.with_vertices(flat3464.vertices + np.array([0, 0, 0.025]))
    r = panels(flat3464, ref, sheet=(5000, 5000), units="cm")
    row = r.schedule()[0]
    assert row["reference_vertex_max"] == pytest.approx(2.5, rel=1e-6)
    assert row["reference_center"] == pytest.approx(2.5, rel=1e-6)


def test_ids_are_readable_stable_and_everywhere(flat3464, tmp_path):
    r1 = panels(flat3464, sheet=(5000, 5000))
    r2 = panels(flat3464, sheet=(5000, 5000))
    assert list(r1.ids) == list(r2.ids) and len(set(r1.ids)) == flat3464.n_faces
    assert all(len(i) <= 8 and i[0] in "ABC" for i in r1.ids)
    out = tmp_path / "out"
    r1.write(out)
    back = load(out / "panels.usda")
    assert list(back.face_data[PANEL_ID]) == list(r1.ids)
    assert list(back.face_data[PANEL_TYPE]) == list(r1.type_of)
    assert "primvars:polypat:panelId" in (out / "panels.usda").read_text()
    doc = json.loads((out / "panels.json").read_text())
    assert [row["id"] for row in doc["schedule"]] == list(r1.ids)
    import ezdxf

    texts = set()
    for f in sorted(out.glob("sheet_*.dxf")):
        texts |= {t.dxf.text for t in ezdxf.readfile(f).modelspace().query("TEXT[layer=='ID']")}
    assert texts == set(r1.ids)
    assert set(np.unique(r1.mesh.face_data[PANEL_ID])) == set(r1.ids)


# ------------------------------------------------------------------ sheets


@pytest.mark.parametrize("method", ["rect", "shape"])
def test_dxf_sheets_read_back_and_do_not_overlap(flat3464, tmp_path, method):
    import ezdxf
    from shapely.geometry import Polygon, box
    from shapely.strtree import STRtree

    gap, kerf = 8.0, 2.0
    r = panels(flat3464, sheet=(2600, 1800), gap=gap, kerf=kerf, nesting=method)
    assert r.summary["nesting"]["method"] == method
    out = tmp_path / "out"
    r.write(out, ["dxf", "svg"])
    n_cut = n_text = 0
    for f in sorted(out.glob("sheet_*.dxf")):
        doc = ezdxf.readfile(f)
        auditor = doc.audit()
        assert not auditor.has_errors, auditor.errors
        msp = doc.modelspace()
        cuts = msp.query("LWPOLYLINE[layer=='CUT']")
        assert all(c.closed for c in cuts)
        texts = msp.query("TEXT[layer=='ID']")
        assert len(texts) == len(cuts)
        polys = [Polygon([p[:2] for p in c.get_points()]) for c in cuts]
        assert all(p.is_valid for p in polys)
        sheet = box(0, 0, 2600, 1800)
        inner = sheet.buffer(-gap + 1e-6)
        for p in polys:
            assert inner.contains(p)
        tree = STRtree(polys)
        for i, p in enumerate(polys):
            for j in tree.query(p.buffer(gap - 1e-6)):
                if j != i:
                    assert p.distance(polys[j]) >= gap - 1e-6
        # each text inside its own panel: its box (0.6 of the height per character) as well as its centre
        for t in texts:
            pt, h, n = t.dxf.align_point, t.dxf.height, len(t.dxf.text)
            tbox = Polygon.from_bounds(
                pt[0] - 0.3 * h * n, pt[1] - h / 2, pt[0] + 0.3 * h * n, pt[1] + h / 2
            )
            assert sum(p.contains(tbox) for p in polys) == 1, t.dxf.text
            assert h > 0.02 * math.sqrt(
                min(p.area for p in polys)
            )  # readable, not shrunk to nothing
        # the cut paths are the outlines offset by half the kerf
        n_cut += len(cuts)
        n_text += len(texts)
    assert n_cut == n_text == flat3464.n_faces
    assert len(list(out.glob("sheet_*.svg"))) == r.summary["n_sheets"]
    # the kerf: a square's cut path is its outline offset by kerf / 2 (area (s + kerf)^2)
    side = r.schedule()[[row["sides"] for row in r.schedule()].index(4)]["shortest_edge"]
    sq = [pl for s in r.sheets for pl in s.items if r.panels.counts[pl.panel] == 4][0]
    assert Polygon(sq.cut).area == pytest.approx((side + kerf) ** 2, rel=1e-9)
    # the placement's rigid map puts the outline on the sheet
    pl = r.sheets[0].items[0]
    P = r.panels.polygon(pl.panel) * r.scale
    c, s = math.cos(pl.angle), math.sin(pl.angle)
    assert np.abs(P @ np.array([[c, s], [-s, c]]) + pl.offset - pl.outline).max() < 1e-6


def test_writer_plugins_come_through_entry_points():
    from polypat import get_registry

    reg = get_registry()
    assert {"dxf", "svg", "csv", "json", "usd", "3dm", "glb"} <= set(reg.names("panel_writer"))
    assert reg.plugin_of("panel_writer", "dxf").name == "panel_writers"


def test_a_third_party_panel_writer_runs_like_the_built_in_ones(flat3464, tmp_path, capsys):
    """A plugin's writer (the hook polypat_register_panel_writers) gets the result and a folder; a
    writer that fails leaves no output folder."""
    from pathlib import Path

    from polypat import get_registry, hookimpl
    from polypat.descriptors import PanelWriterDescriptor
    from polypat.registry import reset_registry

    def write_ids(result, folder):
        path = Path(folder) / "ids.txt"
        path.write_text("\n".join(f"{i} {t}" for i, t in zip(result.ids, result.type_of)) + "\n")
        return [path]

    def broken(result, folder):
        (Path(folder) / "half.txt").write_text("x")
        raise RuntimeError("disk on fire")

    class Plugin:
        @hookimpl
        def polypat_register_panel_writers(self):
            return [
                PanelWriterDescriptor(
                    name="ids",
                    description="IDs and types",
                    factory=lambda: write_ids,
                    extensions=(".txt",),
                ),
                PanelWriterDescriptor(name="broken", description="fails", factory=lambda: broken),
            ]

    src = tmp_path / "p.usda"
    save(src, flat3464)
    reset_registry()
    try:
        get_registry().register(Plugin(), name="third")
        out = tmp_path / "out"
        assert main(["panels", str(src), "-o", str(out), "--format", "ids,csv"]) == 0
        lines = (out / "ids.txt").read_text().split()
        ids = [r.split(",")[0] for r in (out / "schedule.csv").read_text().splitlines()[1:]]
        assert lines[0::2] == ids
        assert main(["panels", str(src), "-o", str(tmp_path / "b"), "--format", "csv,broken"]) != 0
        err = capsys.readouterr().err
        assert "broken" in err and not (tmp_path / "b").exists()
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    finally:
        reset_registry()


# ------------------------------------------------------------------ CLI and bad input


def test_cli_writes_folder_and_json(flat3464, tmp_path, capsys):
    src = tmp_path / "p.usda"
    save(src, flat3464)
    out = tmp_path / "panels"
    assert main(["panels", str(src), "-o", str(out), "--sheet", "3x2m", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_types"] == 3 and doc["n_panels"] == flat3464.n_faces and doc["n_sheets"] >= 1
    assert (out / "schedule.csv").read_text().count("\n") == flat3464.n_faces + 1
    # a second run replaces its own earlier output
    assert main(["panels", str(src), "-o", str(out), "--format", "csv"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["schedule.csv", "types.csv"]


def _one_error(capsys, tmp_path, out):
    err = capsys.readouterr().err.strip().splitlines()
    assert err and err[-1].startswith("polypat: error: ")
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary leftovers
    return err[-1]


def test_bad_input_one_line_and_no_output(flat3464, tmp_path, capsys):
    out = tmp_path / "panels"
    bumpy = flat3464.with_vertices(
        flat3464.vertices + np.array([0, 0, 1.0]) * np.sin(3 * flat3464.vertices[:, :1]) * 0.2
    )
    src = tmp_path / "bumpy.usda"
    save(src, bumpy)
    assert main(["panels", str(src), "-o", str(out)]) == 2
    msg = _one_error(capsys, tmp_path, out)
    assert str(src) in msg and "not flat" in msg and "mm" in msg
    good = tmp_path / "p.usda"
    save(good, flat3464)
    assert main(["panels", str(good), "-o", str(out), "--sheet", "300x300"]) == 2
    msg = _one_error(capsys, tmp_path, out)
    assert "does not fit" in msg and "--sheet" in msg
    assert (
        main(["panels", str(good), "-o", str(out), "--reference", str(tmp_path / "missing.obj")])
        == 2
    )
    msg = _one_error(capsys, tmp_path, out)
    assert "missing.obj" in msg
    assert main(["panels", str(good), "-o", str(out), "--gap", "ten"]) == 2
    _one_error(capsys, tmp_path, out)
    # an existing folder that is not a panels output is not replaced
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    assert main(["panels", str(good), "-o", str(other)]) == 2
    assert (other / "keep.txt").exists()


def test_defaults_are_millimetres_whatever_the_units(flat3464, tmp_path, capsys):
    """--units m keeps the 1 mm tolerance, the 10 mm gap and the 2500 x 1250 mm sheet (they were
    read as 1 m, 10 m and 2.5 km)."""
    moved = flat3464.vertices.copy()
    lone = int(np.flatnonzero(flat3464.vertex_face_count == 1)[0])
    moved[lone, 0] += 3e-3  # 3 mm: one more type at a 1 mm tolerance, none at 1 m
    mesh = flat3464.with_vertices(moved)
    r_mm, r_m = panels(mesh, sheet=(5000, 5000)), panels(mesh, units="m", sheet=(5, 5))
    assert r_mm.summary["n_types"] == r_m.summary["n_types"] == 4
    assert r_m.summary["tolerance"] == pytest.approx(0.001)
    assert panels(flat3464, units="cm").summary["sheet"] == pytest.approx([250.0, 125.0])
    src = tmp_path / "p.usda"
    save(src, mesh)
    assert (
        main(
            [
                "panels",
                str(src),
                "-o",
                str(tmp_path / "o"),
                "--units",
                "m",
                "--sheet",
                "5x5",
                "--json",
                "--format",
                "csv",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert (
        doc["n_types"] == 4
        and doc["sheet"] == [5.0, 5.0]
        and doc["tolerance"] == pytest.approx(0.001)
    )


def test_ids_stay_inside_pointed_panels(tmp_path):
    """Obtuse triangles: the ID's text box lies inside its panel (at the centroid with a height from
    the bounding box it crossed the long edge)."""
    import ezdxf
    from shapely.geometry import Polygon

    tri = np.array([[0, 0, 0], [1.0, 0, 0], [0.9, 0.22, 0]])
    V = np.concatenate([tri + [2.0 * i, 0, 0] for i in range(4)])
    mesh = PolyMesh(V, [[3 * i, 3 * i + 1, 3 * i + 2] for i in range(4)])
    r = panels(mesh, sheet=(3000, 3000))
    r.write(tmp_path / "o", ["dxf"])
    for f in (tmp_path / "o").glob("sheet_*.dxf"):
        msp = ezdxf.readfile(f).modelspace()
        polys = [
            Polygon([p[:2] for p in c.get_points()]) for c in msp.query("LWPOLYLINE[layer=='CUT']")
        ]
        for t in msp.query("TEXT[layer=='ID']"):
            pt, h, n = t.dxf.align_point, t.dxf.height, len(t.dxf.text)
            tbox = Polygon.from_bounds(
                pt[0] - 0.3 * h * n, pt[1] - h / 2, pt[0] + 0.3 * h * n, pt[1] + h / 2
            )
            assert sum(p.contains(tbox) for p in polys) == 1, t.dxf.text
            assert h > 10.0  # mm: readable on a 1 m panel

"""Patterns through files and the command line: USD round trip of provenance and tile subsets."""

from __future__ import annotations

import json

import numpy as np
import pytest

import polypat
from polypat import lattice
from polypat.cli import main
from polypat.patterns import generate
from polypat.provenance import SOURCE_INDEX, SOURCE_KIND, TILE_TYPE


def usd_errors(path) -> list[str]:
    from pxr import Usd, UsdValidation

    stage = Usd.Stage.Open(str(path))
    ctx = UsdValidation.ValidationContext(
        UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    )
    return [e.GetMessage() for e in ctx.Validate(stage)]


@pytest.mark.parametrize(
    "pattern, boundary", [("3.4.6.4", "complete"), ("3.12.12", "close"), ("3.3.3.3.6*", "complete")]
)
def test_usd_round_trip_keeps_provenance_and_tile_subsets(tmp_path, pattern, boundary):
    from pxr import Usd, UsdGeom

    out = generate(lattice.planar("hex", 4, 3), pattern, boundary=boundary)
    path = polypat.save(tmp_path / "p.usda", out)
    back = polypat.load(path)
    assert np.allclose(back.vertices, out.vertices)
    assert np.array_equal(back.face_counts, out.face_counts)
    assert np.array_equal(back.face_indices, out.face_indices)
    for data, orig in ((back.vertex_data, out.vertex_data), (back.face_data, out.face_data)):
        for key in (SOURCE_KIND, SOURCE_INDEX):
            assert np.array_equal(
                np.asarray(data[key], dtype=np.int64), np.asarray(orig[key], dtype=np.int64)
            )
    assert np.array_equal(back.face_data[TILE_TYPE], out.face_data[TILE_TYPE])
    for key in ("pattern", "operator", "base_kind"):
        assert back.metadata[key] == out.metadata[key]
    # one UsdGeom.Subset per tile type, partitioning the faces
    stage = Usd.Stage.Open(str(path))
    mesh = next(UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh))
    subsets = UsdGeom.Subset.GetGeomSubsets(mesh, UsdGeom.Tokens.face, "polypat:tileType")
    assert len(subsets) == len(np.unique(out.face_data[TILE_TYPE]))
    faces = np.sort(np.concatenate([np.asarray(s.GetIndicesAttr().Get()) for s in subsets]))
    assert np.array_equal(faces, np.arange(out.n_faces))
    assert usd_errors(path) == []


def test_cli_list_json(capsys):
    assert main(["pattern", "--list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    cairo = next(r for r in rows if r["pattern"] == "3.3.4.3.4*")
    assert cairo["operator"] == "gyro" and cairo["bases"] == ["quad"]


def test_cli_generates_pattern_file(tmp_path, capsys):
    base = tmp_path / "quad.usda"
    polypat.save(base, lattice.planar("quad", 4, 4))
    out = tmp_path / "cairo.usda"
    code = main(
        [
            "pattern",
            str(base),
            "--pattern",
            "cairo",
            "--hand",
            "left",
            "-o",
            str(out),
            "--json",
            "--option",
            'offset={"4": [0.4, 0.1]}',
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["pattern"] == "3.3.4.3.4*" and summary["hand"] == "left"
    assert summary["options"]["offset"] == {"4": [0.4, 0.1]}
    mesh = polypat.load(out)
    assert mesh.n_faces == summary["n_faces"] == 4 * 16
    assert set(mesh.face_counts.tolist()) == {5}


def test_cli_error_is_one_line_exit_2(tmp_path, capsys):
    base = tmp_path / "quad.obj"
    polypat.save(base, lattice.planar("quad", 2, 2))
    code = main(["pattern", str(base), "--pattern", "3.4.6.4", "-o", str(tmp_path / "x.obj")])
    err = capsys.readouterr().err
    assert code == 2 and "polypat: error:" in err and "4.8.8" in err
    assert (
        f"error: {base}: a quad base mesh cannot give pattern 3.4.6.4" in err
    )  # names the base file
    assert not (tmp_path / "x.obj").exists()
    assert main(["pattern", str(base), "-o", str(tmp_path / "x.obj")]) == 2


def test_cli_hand_on_a_pattern_without_chirality_is_reported(tmp_path, capsys):
    base = tmp_path / "quad.usda"
    polypat.save(base, lattice.planar("quad", 3, 3))
    assert (
        main(
            [
                "pattern",
                str(base),
                "--pattern",
                "ambo",
                "--hand",
                "left",
                "-o",
                str(tmp_path / "a.usda"),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "--hand applies to chiral patterns" in err and "ambo is not chiral" in err
    assert (
        main(
            [
                "pattern",
                str(base),
                "--pattern",
                "cairo",
                "--hand",
                "left",
                "-o",
                str(tmp_path / "c.usda"),
            ]
        )
        == 0
    )
    assert "--hand applies" not in capsys.readouterr().err
    assert polypat.load(tmp_path / "c.usda").metadata["hand"] == "left"


def test_cli_invalid_base_that_repair_fixes_says_so(tmp_path, capsys):
    base = tmp_path / "flip.obj"  # the second quad runs the shared edge the same way as the first
    base.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 3 6 5\n")
    assert main(["pattern", str(base), "--pattern", "4.8.8", "-o", str(tmp_path / "p.usda")]) == 2
    err = capsys.readouterr().err
    assert (
        "two faces traverse a shared edge" in err
        and f"polypat convert {base} FIXED --repair" in err
    )
    fixed = tmp_path / "fixed.obj"
    assert main(["convert", str(base), str(fixed), "--repair"]) == 0
    assert polypat.load(fixed).validate().ok


def test_pattern_faces_against_the_reference_are_reported(caplog):
    """Seen: a Cairo pentagon at a sharp boundary corner of a canopy base faced the wrong way, and
    the optimizer later reported the run converged with it."""
    from polypat import PolyMesh
    from polypat.patterns import generate

    base = lattice.planar("quad", 3, 3)  # normals +z
    up = lattice.planar("tri", 10, 10)
    down = PolyMesh(up.vertices, up.face_indices.reshape(-1, 3)[:, ::-1])
    with caplog.at_level("WARNING", logger="polypat"):
        generate(base, "4.8.8", reference=up)
    assert not [r for r in caplog.records if "against the reference" in r.getMessage()]
    with caplog.at_level("WARNING", logger="polypat"):
        p = generate(base, "4.8.8", reference=down)
    (msg,) = [r.getMessage() for r in caplog.records if "against the reference" in r.getMessage()]
    assert msg.startswith(
        f"{p.n_faces} face(s) of the pattern face against the reference surface ("
    )


def test_pattern_coverage_of_the_reference_is_measured_and_warned(caplog):
    import numpy as np

    from polypat import PolyMesh
    from polypat.patterns import generate

    base = lattice.planar("quad", 4, 4)
    base = base.with_vertices(
        (base.vertices - base.vertices.min(axis=0)) / np.ptp(base.vertices, axis=0).max()
    )
    x, y = np.meshgrid(np.linspace(0, 2, 81), np.linspace(0, 2, 81))
    i = (np.arange(80)[:, None] * 81 + np.arange(80)[None, :]).ravel()
    big = PolyMesh(
        np.c_[x.ravel(), y.ravel(), np.zeros(x.size)],
        np.r_[np.c_[i, i + 1, i + 82], np.c_[i, i + 82, i + 81]],
    )
    with caplog.at_level("WARNING", logger="polypat"):
        p = generate(base, "4.4.4.4", reference=big)
    # the unit square within half a base edge (0.125) of [0, 2]^2: 1.2623 of its 4 square units
    assert p.metadata["uncovered_fraction"] == pytest.approx(
        1 - (1.25 + np.pi * 0.125**2 / 4) / 4, abs=0.02
    )
    assert any(
        f"the pattern leaves {100 * p.metadata['uncovered_fraction']:.0f} % of the reference's area uncovered"
        in r.getMessage()
        for r in caplog.records
    )
    caplog.clear()
    small = PolyMesh(big.vertices * 0.5, big.face_indices.reshape(-1, 3))  # the base's own extent
    with caplog.at_level("WARNING", logger="polypat"):
        assert generate(base, "4.4.4.4", reference=small).metadata["uncovered_fraction"] < 0.01
    assert not [r for r in caplog.records if "uncovered" in r.getMessage()]


def test_base_attributes_left_behind_are_noted(tmp_path, capsys):
    import numpy as np

    b = lattice.planar("hex", 3, 3)
    b = b.copy(
        vertex_data={"weight": np.arange(b.n_vertices) * 1.0},
        face_data={"displayColor": np.ones((b.n_faces, 3), np.float32)},
    )
    polypat.save(tmp_path / "b.usda", b)
    assert (
        main(
            [
                "pattern",
                str(tmp_path / "b.usda"),
                "--pattern",
                "3.4.6.4",
                "-o",
                str(tmp_path / "p.usda"),
            ]
        )
        == 0
    )
    assert "the base's attributes displayColor, weight are not carried" in capsys.readouterr().err
    assert (
        main(
            [
                "pattern",
                str(tmp_path / "b.usda"),
                "--pattern",
                "3.4.6.4",
                "--carry",
                "weight",
                "-o",
                str(tmp_path / "p.usda"),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "attributes displayColor are not carried" in err and "weight" not in err
    assert "weight" in polypat.load(tmp_path / "p.usda").vertex_data

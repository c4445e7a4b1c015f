"""Hostile and broken inputs: each a one-line error (exit 2) or a correct result, never a crash,
a hang, a silently wrong mesh or a huge allocation (issue: nothing crashes, nothing is silently
wrong). The broad sweep is tests/test_fuzz_inputs.py; these pin each case down exactly."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import polypat
from polypat import FormatError
from polypat.cli import main

from _fuzz_cases import (
    GOOD_CONFIG,
    GRID_V,
    REFERENCE_OBJ,
    obj_text,
    off_text,
    ply_ascii,
    ply_binary,
    usda_text,
)

BIG = "9" * 40


def run(argv, capfd):
    code = main([str(a) for a in argv])
    out = capfd.readouterr()
    return code, out.out, out.err


def one_error(err: str) -> str:
    """The one error line of ``err`` (asserting there is exactly one and no traceback)."""
    assert "Traceback" not in err and "internal error" not in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith("polypat: error:")]
    assert len(lines) == 1, err
    return lines[0]


CUBE = (
    "v 0.5 0.5 -0.5\nv 1.5 0.5 -0.5\nv 1.5 1.5 -0.5\nv 0.5 1.5 -0.5\n"
    "v 0.5 0.5 0.5\nv 1.5 0.5 0.5\nv 1.5 1.5 0.5\nv 0.5 1.5 0.5\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
)


# ------------------------------------------------------------------ closed pattern, open reference
@pytest.mark.parametrize("boundary", ["edge", "guided"])
def test_closed_pattern_on_open_reference_has_no_boundary_rows(tmp_path, capfd, boundary):
    (tmp_path / "cube.obj").write_text(CUBE)
    (tmp_path / "ref.obj").write_text(REFERENCE_OBJ)
    out = tmp_path / "out.obj"
    code, stdout, err = run(
        [
            "optimize",
            tmp_path / "cube.obj",
            "--reference",
            tmp_path / "ref.obj",
            "-o",
            out,
            "--iterations",
            2,
            "--boundary",
            boundary,
            "--json",
        ],
        capfd,
    )
    assert code == 0, err  # was: internal error, cannot reshape array of size 0
    terms = {t["name"]: t for t in json.loads(stdout)["problem"]["terms"]}
    if boundary == "guided":  # the term is there, with nothing to hold
        assert (
            terms["boundary"]["on_reference_boundary"] == 0
            and terms["boundary"]["on_own_boundary"] == 0
        )
        assert terms["boundary"]["kept_inside"] == 0
    else:  # the edge mode drops a term that holds no vertex
        assert "boundary" not in terms
    assert polypat.load(out).n_faces == 6


# ------------------------------------------------------------------ indices
@pytest.mark.parametrize(
    "name, text, message",
    [
        (
            "huge.obj",
            obj_text(extra=f"f 1 2 {BIG}\n"),
            f"line 14: bad vertex index '{BIG}' \\(beyond the largest",
        ),
        ("neg.obj", obj_text(extra=f"f 1 2 -{BIG}\n"), "line 14: bad vertex index '-9+' \\(beyond"),
        ("uv.obj", obj_text(F=[]) + f"vt 0 0\nf 1/1 2/1 4/{BIG}\n", "line 11: bad vt index"),
        (
            "float.obj",
            obj_text(extra="f 1.5 2 3\n"),
            "line 14: bad vertex index '1.5' \\(not an integer\\)",
        ),
        (
            "huge.off",
            off_text().replace("\n4 0 1 4 3\n", f"\n4 0 1 4 {BIG}\n"),
            "bad face index '9+' \\(beyond",
        ),
        (
            "count.off",
            off_text().replace("\n4 0 1 4 3\n", f"\n{BIG} 0 1 4 3\n"),
            "bad face vertex count '9+'",
        ),
        (
            "float.off",
            off_text().replace("\n4 0 1 4 3\n", "\n4 0 1 4 2.5\n"),
            "bad face index '2.5' \\(not an integer",
        ),
        ("counts.off", off_text().replace("9 4 0", f"{BIG} 4 0"), "bad OFF counts line"),
    ],
)
def test_huge_or_float_indices_are_one_line_errors(tmp_path, capfd, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    for command in (["info"], ["metrics"], ["convert"]):
        argv = [*command, path] + ([tmp_path / "out.usda"] if command == ["convert"] else [])
        code, _, err = run(argv, capfd)
        assert code == 2, err
        line = one_error(err)
        assert str(path) in line
        assert __import__("re").search(message, line), line
    assert not (tmp_path / "out.usda").exists()


@pytest.mark.parametrize(
    "token, message",
    [
        (
            "4294967297",
            "'4294967297' is beyond the range of its type int",
        ),  # read as vertex 1 before
        ("1e20", "'1e20' is not an integer"),  # read as vertex 0 before
        ("0.9", "'0.9' is not an integer"),  # truncated to 0, 1, 2 before
        ("1.9", "'1.9' is not an integer"),
        ("2.99", "'2.99' is not an integer"),
        ("nan", "'nan' is not an integer"),
    ],
)
def test_ascii_ply_indices_do_not_wrap_or_truncate(tmp_path, token, message):
    path = tmp_path / "m.ply"
    path.write_text(ply_ascii(faces=1, body_faces=[f"4 0 1 4 {token}"]))
    with pytest.raises(FormatError, match=message):
        polypat.load(path)


def test_ascii_ply_index_beyond_its_declared_type(tmp_path):
    path = tmp_path / "m.ply"
    path.write_text(ply_ascii(index_type="uchar", faces=1, body_faces=["4 0 1 4 300"]))
    with pytest.raises(
        FormatError, match=r"'300' is beyond the range of its type uchar \(0 .. 255\)"
    ):
        polypat.load(path)
    path.write_text(
        ply_ascii(faces=1, body_faces=["4 0 1 4 3"])
    )  # the same file with a good index reads
    assert polypat.load(path).face_indices.tolist() == [0, 1, 4, 3]


@pytest.mark.parametrize("faces", [10**9, 10**12])
def test_binary_ply_counts_checked_against_the_body_before_allocating(tmp_path, faces):
    import tracemalloc

    path = tmp_path / "m.ply"
    path.write_bytes(ply_binary(n_faces=faces))
    tracemalloc.start()
    try:
        with pytest.raises(
            FormatError,
            match=f"the header announces 9 'vertex' records, {faces} 'face' records, "
            r"which need at least \d+ bytes; the body has 176",
        ):
            polypat.load(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 5e6  # (10^12 faces was a 7.28 TiB MemoryError)


def test_binary_ply_negative_list_count(tmp_path):
    import struct

    path = tmp_path / "m.ply"
    body = b"".join(struct.pack("<3f", *v) for v in [(0, 0, 0)] * 9) + struct.pack("<ii", -5, 0) * 4
    path.write_bytes(ply_binary(count="int", body=body))
    with pytest.raises(FormatError, match="record 0 has a list of -5 values"):
        polypat.load(path)


# ------------------------------------------------------------------ coordinates
def test_coordinates_whose_squares_overflow_are_refused(tmp_path, capfd):
    path = tmp_path / "far.obj"
    path.write_text(obj_text(V=[(1e308, i, 0) for i in range(9)]))
    for argv in (
        ["metrics", path],
        ["convert", path, tmp_path / "o.usda"],
        ["info", path],
        ["pattern", path, "-p", "4.8.8", "-o", tmp_path / "p.usda"],
    ):
        code, _, err = run(argv, capfd)
        assert code == 2, (
            err
        )  # metrics: LinAlgError; convert, pattern: +-inf points and extent, exit 0
        assert "vertex 0 of mesh 'far' has the coordinate 1e+308: beyond +-1e+30" in one_error(err)
    assert not list(tmp_path.glob("*.usda"))
    path.write_text(obj_text(V=[(x * 1e6, y * 1e6, z) for x, y, z in GRID_V]))  # large but fine
    assert run(["convert", path, tmp_path / "o.usda"], capfd)[0] == 0


def test_save_refuses_non_finite_coordinates(tmp_path):
    mesh = polypat.PolyMesh(
        np.array([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], float), [[0, 1, 2]], name="m"
    )
    for ending in ("usda", "obj", "ply"):
        with pytest.raises(
            FormatError, match="vertex 2 of mesh 'm' has the coordinate inf: not a number"
        ):
            polypat.save(tmp_path / f"m.{ending}", mesh)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ degenerate bases
@pytest.mark.parametrize(
    "name, text",
    [
        ("coincident.obj", obj_text(V=[(1, 1, 1)] * 9)),
        (
            "scale0.usda",
            usda_text(
                xform_extra="double3 xformOp:scale = (0, 0, 0)\n    uniform token[] "
                'xformOpOrder = ["xformOp:scale"]'
            ),
        ),
    ],
)
def test_pattern_refuses_a_base_that_is_one_point(tmp_path, capfd, name, text):
    path = tmp_path / name
    path.write_text(text)
    code, _, err = run(["pattern", path, "-p", "4.8.8", "-o", tmp_path / "p.usda"], capfd)
    assert code == 2
    assert f"{path}: degenerate base mesh: its 9 vertices all lie at one point" in one_error(err)
    assert not (tmp_path / "p.usda").exists()


def test_base_kind_contradicting_the_base_is_refused(tmp_path, capfd):
    (tmp_path / "ref.obj").write_text(REFERENCE_OBJ)
    (tmp_path / "hex.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1.5 0.8 0\nv 1 1.6 0\nv 0 1.6 0\nv -0.5 0.8 0\nf 1 2 3 4 5 6\n"
    )
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        GOOD_CONFIG.replace('"base.obj"', '"hex.obj"').replace(
            'name = "4.8.8"', 'name = "4.8.8"\noptions = { base_kind = "quad" }'
        )
    )
    code, _, err = run(["run", cfg, "-o", tmp_path / "out", "-q"], capfd)
    assert code == 2  # wrote a truncated (3,12,12) labelled 4.8.8 before
    line = one_error(err)
    assert (
        f"{cfg}: pattern.options.base_kind = 'quad' contradicts the base mesh {tmp_path / 'hex.obj'}, "
        "which is a hex mesh" in line
    )
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    with pytest.raises(
        polypat.PatternError, match="base_kind 'quad' contradicts the base mesh, which is a hex"
    ):
        polypat.generate(polypat.load(tmp_path / "hex.obj"), "4.8.8", base_kind="quad")


# ------------------------------------------------------------------ USD stage metadata
@pytest.mark.parametrize("value", ["0", "-1", "nan"])
def test_meters_per_unit_must_be_positive(tmp_path, capfd, value):
    path = tmp_path / "m.usda"
    path.write_text(usda_text(layer_meta=f'metersPerUnit = {value}\n    upAxis = "Z"'))
    (tmp_path / "ref.obj").write_text(REFERENCE_OBJ)
    for argv in (
        ["info", path],
        ["metrics", path],
        ["optimize", path, "--reference", tmp_path / "ref.obj", "-o", tmp_path / "o.usda"],
    ):
        code, _, err = run(argv, capfd)
        assert code == 2, err
        assert (
            f"{path}: the stage's metersPerUnit is {float(value):g}: it must be a positive number"
            in one_error(err)
        )
    assert not (tmp_path / "o.usda").exists()


def test_deeply_nested_metadata_json_is_ignored_with_a_warning(tmp_path, caplog):
    path = tmp_path / "m.usda"
    deep = '{"a": ' * 5000 + "1" + "}" * 5000
    path.write_text(usda_text(prim_extra=f"custom string polypat:metadata = '{deep}'"))
    mesh = polypat.load(path)  # was: RecursionError
    assert mesh.n_faces == 4 and "a" not in mesh.metadata
    assert "polypat:metadata is not valid JSON; ignored" in caplog.text


@pytest.mark.parametrize(
    "arc", ["references = @./nowhere.usda@", "payload = @./nowhere.usda@", "sublayer"]
)
def test_missing_usd_arcs_are_errors(tmp_path, capfd, arc):
    path = tmp_path / "m.usda"
    if arc == "sublayer":
        path.write_text(
            usda_text(layer_meta="metersPerUnit = 1\n    subLayers = [@./nowhere.usda@]")
        )
        what = f"Could not load sublayer @{tmp_path / 'nowhere.usda'}@ of layer @m.usda@"
    else:
        path.write_text(
            usda_text().replace('def Xform "World"', f'def Xform "World" (\n    {arc}\n)')
        )
        what = (
            f"Could not open asset @{tmp_path / 'nowhere.usda'}@ for {arc.split()[0].rstrip('s')}"
        )
    code, _, err = run(["info", path], capfd)
    assert code == 2
    assert f"{path}: part of the scene is missing or broken: {what}" in one_error(err)
    assert "Warning: in" not in err and ".cpp" not in err  # USD's own C++ warning is not printed


def test_usd_and_numpy_warnings_in_polypat_words(tmp_path):
    """A real process (fd 2 as a user sees it): every stderr line is polypat's."""
    path = tmp_path / "m.usda"
    path.write_text(
        usda_text(
            xform_extra="double3 xformOp:translate = (nan, 0, 0)\n    uniform token[] "
            'xformOpOrder = ["xformOp:translate"]',
            prim_extra=(
                'float[] primvars:w = [1, 2] (\n interpolation = "vertex"\n)\n'
                "int[] primvars:w:indices = [0, 5, 9, 0, 0, 0, 0, 0, 0]"
            ),
        )
    )
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "info", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 1, out.stderr  # the NaN transform: an invalid mesh, reported
    lines = out.stderr.splitlines()
    assert lines and all(ln.startswith("polypat: ") for ln in lines), out.stderr
    assert any("numerical trouble: invalid value encountered in det" in ln for ln in lines), (
        out.stderr
    )
    assert any(
        "USD: For primvar attribute 'primvars:w'" in ln and "invalid indices" in ln for ln in lines
    ), out.stderr


def test_noff_without_normals_writes_no_empty_normals(tmp_path, capfd, caplog):
    path = tmp_path / "m.off"
    path.write_text(off_text(magic="NOFF"))
    mesh = polypat.load(path)
    assert "normal" not in mesh.vertex_data
    assert (
        "the NOFF header announces vertex normals but the vertex lines have 3 numbers"
        in caplog.text
    )
    code, _, err = run(["convert", path, tmp_path / "m.usda"], capfd)
    assert code == 0, err
    assert "normal" not in polypat.load(tmp_path / "m.usda").vertex_data
    path.write_text(
        "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"
    )  # with normals: kept
    assert polypat.load(path).vertex_data["normal"].tolist() == [[0, 0, 1]] * 3


# ------------------------------------------------------------------ configs
@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda g: g + "x = " + "[" * 5000 + "]" * 5000 + "\n",
            "arrays or inline tables nested too deeply",
        ),
        (
            lambda g: g.replace(
                "[input]", "deep = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n[input]"
            ),
            "arrays or inline tables nested too deeply",
        ),
        (
            lambda g: g.replace("[input]", "deep = " + "[" * 40 + "]" * 40 + "\n[input]"),
            "nested more than 16 levels",
        ),
        (
            lambda g: g.replace('name = "fz"', 'name = "f\\u0000z"'),
            "name: 'f\\x00z' holds a NUL character",
        ),
        (
            lambda g: g.replace('"base.obj"', '"base\\u0000.obj"'),
            "input.base: 'base\\x00.obj' holds a NUL",
        ),
        (
            lambda g: g.replace("iterations = 2", "iterations = " + "9" * 5000),
            "not valid TOML: Exceeds the limit",
        ),
    ],
)
def test_config_nesting_nul_and_long_numbers(tmp_path, capfd, edit, message):
    (tmp_path / "ref.obj").write_text(REFERENCE_OBJ)
    (tmp_path / "base.obj").write_text(obj_text())
    cfg = tmp_path / "c.toml"
    cfg.write_text(edit(GOOD_CONFIG))
    code, _, err = run(["run", cfg, "-o", tmp_path / "out", "-q"], capfd)
    assert code == 2  # were RecursionError / ValueError: embedded null byte (exit 3)
    line = one_error(err)
    assert f"{cfg}: " in line and message in line, line


# ------------------------------------------------------------------ files that are no files
def _info(path, *extra, env=None, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "polypat", *extra, "info", str(path)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def test_fifo_is_never_opened(tmp_path):
    fifo = tmp_path / "pipe.usda"
    os.mkfifo(fifo)
    (tmp_path / "ref.usda").write_text(
        '#usda 1.0\ndef Xform "World" (\n    references = @./pipe.usda@\n)\n{\n}\n'
    )
    (tmp_path / "sub.usda").write_text("#usda 1.0\n(\n    subLayers = [@./pipe.usda@]\n)\n")
    for path, message in (
        (fifo, "not a regular file (a FIFO, device or socket): not read"),
        (tmp_path / "ref.usda", "composes @./pipe.usda@"),
        (tmp_path / "sub.usda", "composes @./pipe.usda@"),
    ):
        out = _info(path, timeout=60)  # was: blocked in Usd.Stage.Open forever
        assert out.returncode == 2, out.stderr
        assert message in out.stderr and out.stderr.count("\n") == 1, out.stderr
    assert "which is not a regular file" in _info(tmp_path / "ref.usda").stderr


GB = 1 << 30
#: the child's peak memory in kB: VmHWM of its own address space (on Linux ru_maxrss of an exec'd child
#: also counts the parent's memory at the fork: after the fuzz suite a 70 MB child showed 461 MB)
PEAK_KB = (
    "def peak_kb():\n"
    "    try:\n"
    "        for line in open('/proc/self/status'):\n"
    "            if line.startswith('VmHWM:'):\n"
    "                return int(line.split()[1])\n"
    "    except OSError:\n"
    "        pass\n"
    "    import resource\n"
    "    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
)
#: a child running ``polypat info ARGV[1]`` that prints its peak memory (kB) and exits with info's status
INFO_AND_PEAK = PEAK_KB + (
    "import sys\nfrom polypat.cli import main\nc = main(['info', sys.argv[1]])\n"
    "print(peak_kb())\nsys.exit(c)"
)


@pytest.mark.parametrize(
    "name, head, message",
    [
        (
            "big.obj",
            obj_text().encode(),
            "not a text OBJ file (binary content: a NUL byte at offset 130)",
        ),
        ("big.off", off_text().encode(), "not a text OFF file"),
        ("big_a.ply", ply_ascii().encode(), "not a text ascii PLY file"),
        (
            "big_b.ply",
            ply_binary(n_faces=10**12),
            "the header announces 9 'vertex' records, 1000000000000 'face'",
        ),
        ("big.usda", usda_text().encode(), "not a text usda file"),
        ("big.stl", b"solid x\n", "not a text ascii STL file"),
    ],
)
def test_sparse_files_are_refused_before_they_are_read(tmp_path, name, head, message):
    """A 1.5 GB file that is mostly a hole (made by truncate: nothing written) is refused in a
    process whose peak memory stays small (1.6-3.2 GB before)."""
    path = tmp_path / name
    path.write_bytes(head)
    os.truncate(path, 3 * GB // 2)
    code = INFO_AND_PEAK
    out = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2, out.stderr
    assert message in out.stderr
    peak_mb = int(out.stdout.split()[-1]) / 1024
    assert peak_mb < 400, peak_mb


def test_sparse_tail_of_a_binary_ply_is_not_read(tmp_path, caplog):
    path = tmp_path / "tail.ply"
    path.write_bytes(ply_binary())
    os.truncate(path, 3 * GB // 2)
    mesh = polypat.load(path)  # mapped: only the records are loaded
    assert mesh.n_faces == 4
    assert "bytes after the last element" in caplog.text


# ------------------------------------------------------------------ confined composition
def _confined_scene(tmp_path):
    inside, outside = tmp_path / "in", tmp_path / "elsewhere"
    inside.mkdir()
    outside.mkdir()
    (outside / "passwd.usda").write_text(usda_text())  # a file the stage should not reach
    scene = inside / "scene.usda"
    scene.write_text(
        usda_text(prim_extra="").replace(
            'def Xform "World"',
            f'def Xform "Other" (\n    references = @{outside / "passwd.usda"}@\n)\n{{\n}}\n'
            'def Xform "World"',
        )
    )
    return inside, outside, scene


def test_confined_usd_composition_refuses_files_outside(tmp_path, capfd, monkeypatch):
    inside, outside, scene = _confined_scene(tmp_path)
    monkeypatch.delenv("POLYPAT_USD_CONFINE", raising=False)
    code, out, err = run(["info", scene], capfd)
    assert code == 0 and "2 meshes" in out, err  # not confined: the reference is composed
    code, _, err = run(["--usd-confine", "info", scene], capfd)
    assert code == 2
    assert (
        f"{scene}: composes @{outside / 'passwd.usda'}@ ({outside / 'passwd.usda'}), outside the input's "
        f"folder {inside}: confined USD composition opens files in that folder only"
    ) in one_error(err)
    assert "POLYPAT_USD_CONFINE" not in os.environ  # the flag sets it for the command only
    monkeypatch.setenv("POLYPAT_USD_CONFINE", "1")
    with pytest.raises(FormatError, match="outside the input's folder"):
        polypat.load_all(scene)
    # a link inside the folder that leads out is outside too; a file in a subfolder is inside
    (inside / "sub").mkdir()
    (inside / "sub" / "part.usda").write_text(usda_text())
    (inside / "link.usda").symlink_to(outside / "passwd.usda")
    for target, ok in (("./sub/part.usda", True), ("./link.usda", False)):
        scene.write_text(
            usda_text().replace(
                'def Xform "World"',
                f'def Xform "P" (\n    references = @{target}@\n)\n{{\n}}\ndef Xform "World"',
            )
        )
        if ok:
            assert len(polypat.load_all(scene)) == 2
        else:
            with pytest.raises(FormatError, match="outside the input's folder"):
                polypat.load_all(scene)
    assert (
        len(polypat.load_all(scene, confine=False)) == 2
    )  # the reader option overrides the environment
    from polypat.io.usd import open_stage

    # open_stage, the public reader of stages, confines only when asked (not by the environment)
    assert open_stage(scene).GetPrimAtPath("/P").GetChildren()
    with pytest.raises(FormatError, match="outside the input's folder"):
        open_stage(scene, confine=True)


def test_corrupt_crate_cannot_allocate_gigabytes(tmp_path):
    """A 1 KB crate (a seeded splice of a valid one) whose size fields made USD allocate 6.4 GB and
    take 20 s: parsed under an address-space budget, it fails at once, in a small process."""
    import shutil
    import tempfile

    from _fuzz_cases import mutated, usdc_bytes

    folder = Path(tempfile.mkdtemp())
    try:
        seed = usdc_bytes(lambda: folder)
    finally:
        shutil.rmtree(folder)
    ((_, _, data),) = [
        c for c in mutated({"usdc": ("m.usdc", seed)}, 12) if c[0] == "usdc-splice-9"
    ]
    path = tmp_path / "m.usdc"
    path.write_bytes(data)
    code = INFO_AND_PEAK
    out = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2, out.stderr
    assert (
        f"{path}: a corrupt USD crate: reading it asks for more memory than a file of {len(data)} bytes"
        in out.stderr
    )
    assert int(out.stdout.split()[-1]) / 1024 < 1024  # MB
    polypat.save(tmp_path / "ok.usdc", polypat.PolyMesh(np.eye(3), [[0, 1, 2]]))
    assert polypat.load(tmp_path / "ok.usdc").n_faces == 1  # a valid crate reads under the budget

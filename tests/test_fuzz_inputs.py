"""Fuzz suite: malformed inputs for every reader and for run configs, each its own test case.

For every input: ``info`` and ``convert`` (meshes) or ``run`` (configs) end with a clean result
-- exit 0 (and the output reads back: ``info`` accepts it) or a one-line error (exit 2; ``info``
may also exit 1, its report of an invalid mesh) -- never exit 3 (an internal error), never a
traceback or a raw library warning on stderr, never a hang (a per-input time limit), never a file
left in the output folder beside the expected outputs. The inputs come from
tests/_fuzz_cases.py: crafted ones plus seeded mutations of valid files. Cases run in-process
through the CLI's ``main`` (fast); a few run through a real ``python -m polypat`` process.
``POLYPAT_FUZZ_LONG=1`` adds many more random mutations (``POLYPAT_FUZZ_SEED`` varies them).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

import pytest

from polypat.cli import main

import _fuzz_cases as fc

LONG = os.environ.get("POLYPAT_FUZZ_LONG", "") not in ("", "0")
SEED = int(os.environ.get("POLYPAT_FUZZ_SEED", "0"))
#: seconds one command may take on one input (a loaded CI machine included)
TIME_LIMIT = 60


def _seeds() -> dict[str, tuple[str, bytes]]:
    folder = Path(tempfile.mkdtemp(prefix="polypat-fuzz-seed-"))
    try:
        usdc = fc.usdc_bytes(lambda: folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "obj": ("m.obj", fc.obj_text(extra="vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 5/1/1\n").encode()),
        "off": ("m.off", fc.off_text().encode()),
        "ply-ascii": ("m.ply", fc.ply_ascii().encode()),
        "ply-binary": ("m.ply", fc.ply_binary()),
        "usda": ("m.usda", fc.usda_text().encode()),
        "usdc": ("m.usdc", usdc),
    }


MESH_CASES = fc.handmade() + fc.mutated(_seeds(), 400 if LONG else 12, seed=SEED)
CONFIG_CASES = fc.configs() + [
    (cid, data.decode("utf-8", "replace"))
    for cid, _, data in fc.mutated(
        {"config": ("c.toml", fc.GOOD_CONFIG.encode())}, 400 if LONG else 30, seed=SEED
    )
]


class _TimeLimit(BaseException):
    """Raised in the test when a command exceeds its time; a BaseException so that the CLI's own
    handlers (``except Exception``) do not turn it into an exit code."""


@contextmanager
def time_limit(seconds: float):
    def alarm(signum, frame):
        raise _TimeLimit(f"no result within {seconds} s: a hang")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def cli(argv, capfd) -> tuple[int, str]:
    """Exit code and stderr of ``polypat ARGV`` run in this process, checked for cleanliness."""
    with time_limit(TIME_LIMIT):
        code = main([str(a) for a in argv])
    err = capfd.readouterr().err
    assert code != 3 and "internal error" not in err, err
    assert "Traceback" not in err, err
    stray = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("polypat")]
    assert not stray, err  # USD's C++ warnings, numpy's source lines, prints of a library
    if code == 2:
        assert len([ln for ln in err.splitlines() if ln.startswith("polypat: error:")]) == 1, err
    return code, err


def _make_input(folder: Path, name: str, content) -> Path:
    if callable(content):
        return content(folder)
    path = folder / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    return path


@pytest.mark.parametrize(
    "name, content", [c[1:] for c in MESH_CASES], ids=[c[0] for c in MESH_CASES]
)
def test_mesh_input(tmp_path, capfd, name, content):
    src = tmp_path / "src"
    src.mkdir()
    path = _make_input(src, name, content)
    before = sorted(p.name for p in src.iterdir())
    code, _ = cli(["info", path], capfd)
    assert code in (0, 1, 2)
    out = tmp_path / "out"
    out.mkdir()
    code, err = cli(["convert", path, out / "m.usda"], capfd)
    assert code in (0, 2), err
    if code == 0:
        assert sorted(p.name for p in out.iterdir()) == ["m.usda"]
        assert cli(["info", out / "m.usda"], capfd)[0] == 0  # what was written reads back valid
    else:
        assert not list(out.iterdir())  # nothing half-written
    assert sorted(p.name for p in src.iterdir()) == before  # nothing written next to the input


@pytest.fixture(scope="module")
def config_folder(tmp_path_factory):
    """The files the fuzzed configs name: a reference, a quad base, a hexagon, a finished pattern,
    a closed cube, a corrupt and a collapsed mesh."""
    import polypat

    d = tmp_path_factory.mktemp("fuzz-configs")
    (d / "ref.obj").write_text(fc.REFERENCE_OBJ)
    (d / "base.obj").write_text(fc.obj_text())
    (d / "hex.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1.5 0.8 0\nv 1 1.6 0\nv 0 1.6 0\nv -0.5 0.8 0\nf 1 2 3 4 5 6\n"
    )
    (d / "corrupt.obj").write_text("v 0 0 0\nf 1 2 " + "9" * 30 + "\n")
    (d / "coincident.obj").write_text(fc.obj_text(V=[(1, 1, 1)] * 9))
    (d / "cube.obj").write_text(
        "v 0.5 0.5 -0.5\nv 1.5 0.5 -0.5\nv 1.5 1.5 -0.5\nv 0.5 1.5 -0.5\nv 0.5 0.5 0.5\nv 1.5 0.5 0.5\n"
        "v 1.5 1.5 0.5\nv 0.5 1.5 0.5\nf 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"
    )
    pattern = polypat.generate(polypat.load(d / "base.obj"), "4.8.8")
    polypat.save(d / "pattern.obj", pattern)
    return d


@pytest.mark.parametrize("text", [c[1] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES])
def test_run_config(tmp_path, capfd, config_folder, text):
    cfg = config_folder / f"case-{os.getpid()}.toml"
    cfg.write_text(text, encoding="utf-8", errors="replace")
    before = sorted(p.name for p in config_folder.iterdir())
    out = tmp_path / "out"
    try:
        code, err = cli(["run", cfg, "-o", out, "-q"], capfd)
    finally:
        cfg.unlink()
    assert code in (0, 2), err
    written = sorted(p.name for p in out.iterdir()) if out.exists() else []
    if code == 0:
        assert written and all(not n.startswith(".") and ".tmp" not in n for n in written), written
        for usd in out.glob("*.usd*"):
            assert cli(["info", usd], capfd)[0] == 0
    else:
        assert not written, written
    assert sorted(p.name for p in config_folder.iterdir()) == [n for n in before if n != cfg.name]


# ------------------------------------------------------------------ a few through a real process
SUBPROCESS_CASES = [
    "obj-huge-index",
    "ply-bin-faces-1e12",
    "usda-missing-reference",
    "usda-primvar-bad-indices",
]


@pytest.mark.parametrize("cid", SUBPROCESS_CASES)
def test_mesh_input_in_a_real_process(tmp_path, cid):
    """stderr as the user's terminal sees it (fd 2: USD's C++ diagnostics would land here)."""
    ((name, content),) = [c[1:] for c in fc.handmade() if c[0] == cid]
    path = _make_input(tmp_path, name, content)
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "convert", str(path), str(tmp_path / "o.usda")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode in (0, 2), out.stderr
    lines = out.stderr.splitlines()
    assert all(ln.startswith("polypat: ") for ln in lines), out.stderr
    assert (tmp_path / "o.usda").exists() == (out.returncode == 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        {name, "o.usda"} if out.returncode == 0 else {name}
    )


def test_fifo_input_in_a_real_process(tmp_path):
    os.mkfifo(tmp_path / "p.obj")
    out = subprocess.run(
        [sys.executable, "-m", "polypat", "info", str(tmp_path / "p.obj")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and "not a regular file" in out.stderr


def test_the_suite_is_large_enough():
    assert len(MESH_CASES) + len(CONFIG_CASES) >= 300
    readers = {Path(c[1]).suffix for c in MESH_CASES}
    assert {".obj", ".off", ".ply", ".usda", ".usdc", ".usdz", ".stl", ".glb"} <= readers

"""A new user's own mesh, end to end, on the default install (issue 23): dependencies, formats
that cannot hold what is asked of them, outputs that say how they were made, the schema against
the files, inputs accepted alike, the batch page, the cache folder."""

from __future__ import annotations

import json
import os
from importlib import metadata

import numpy as np
import pytest

from polypat.cli import main


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ 1. the default install
def test_the_triangle_mesh_base_needs_no_extra():
    """gpytoolbox and pyinstantmeshes (polypat base MESH) and platformdirs are core dependencies."""
    core = {r.split(";")[0].split(">")[0].split("=")[0].strip().lower()
            for r in metadata.requires("polypat") or [] if "extra ==" not in r}
    assert {"gpytoolbox", "pyinstantmeshes", "platformdirs"} <= core, core


# ------------------------------------------------------------------ 7. the cache folder
def test_cache_command_shows_and_clears_only_its_own_files(tmp_path, capsys, monkeypatch):
    from polypat import _disk_cache

    folder = tmp_path / "cache"
    monkeypatch.setenv("POLYPAT_CACHE_DIR", str(folder))
    assert _disk_cache.cached("demo", "k", [], lambda: {"x": [1, 2, 3]}) == {"x": [1, 2, 3]}
    (folder / "notes.txt").write_text("not polypat's")
    code, out, _ = run(["cache", "--json"], capsys)
    info = json.loads(out)
    assert code == 0 and info["folder"] == str(folder) and info["source"] == "POLYPAT_CACHE_DIR"
    own = [p for p in folder.iterdir() if p.name.startswith("demo-")]
    assert info["files"] == 1 and info["bytes"] == own[0].stat().st_size > 0
    code, out, _ = run(["cache"], capsys)
    assert code == 0 and str(folder) in out and "1 file" in out
    code, out, _ = run(["cache", "--clear"], capsys)
    assert code == 0 and "removed 1" in out
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]  # another file in the folder stays
    monkeypatch.setenv("POLYPAT_CACHE_DIR", "")
    code, out, _ = run(["cache", "--json"], capsys)
    assert json.loads(out)["enabled"] is False and json.loads(out)["folder"] is None


def test_cache_folder_is_the_platforms(tmp_path, monkeypatch):
    import platformdirs

    from polypat import _disk_cache

    monkeypatch.delenv("POLYPAT_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert _disk_cache.cache_dir() == platformdirs.user_cache_path("polypat", appauthor=False)
    assert _disk_cache.usage()["source"] == "platform"

"""A small on-disk cache of JSON values computed from code alone (no user input).

Used where a result depends only on polypat's own code and a short key, is costly to compute and is
needed by every process (the section-3 symmetry table behind ``polypat symmetry suggest``: 9-13 s
on (4,6,12) and (3^4,6) per process, a few milliseconds when read back).

* Where: ``$POLYPAT_CACHE_DIR``, else the platform's user cache folder (platformdirs:
  ``~/.cache/polypat`` or ``$XDG_CACHE_HOME/polypat`` on Linux, ``~/Library/Caches/polypat`` on
  macOS, ``%LOCALAPPDATA%\\polypat\\Cache`` on Windows). ``POLYPAT_CACHE_DIR=""`` (empty) switches
  the cache off. ``polypat cache`` shows the folder and its size, ``polypat cache --clear`` empties it
  (:func:`usage`, :func:`clear`).
* Validity: one file per namespace and *fingerprint*, a hash of polypat's version and of the
  source files the value is computed by; changed code reads another file, so nothing stale is used.
* Safety: a file that cannot be read or parsed is ignored (the value is computed), writes go to a
  temporary file renamed over the old one (concurrent processes may each write; the last wins, a
  lost entry is only computed again), and an unwritable directory only means no caching.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterable

import platformdirs

from ._version import __version__

#: environment variable naming the cache folder (empty: no cache)
CACHE_ENV = "POLYPAT_CACHE_DIR"
#: the names of the files this module writes: ``NAMESPACE-FINGERPRINT.json`` and their temporary files
_OWN_FILE = re.compile(r"(?:[\w.-]+-[0-9a-f]{16}\.json|\.[\w.-]+-\w+\.tmp)")


def cache_dir() -> Path | None:
    """The cache folder, or None when caching is switched off."""
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return Path(env).expanduser() if env.strip() else None
    return platformdirs.user_cache_path("polypat", appauthor=False)


def _own_files(folder: Path) -> list[Path]:
    """The files of ``folder`` this cache wrote (nothing else, even in a folder shared with others)."""
    try:
        return sorted(p for p in folder.iterdir() if p.is_file() and _OWN_FILE.fullmatch(p.name))
    except OSError:
        return []


def usage() -> dict:
    """Where the cache is and what it holds.

    Returns
    -------
    dict
        ``folder`` (str, or None when switched off), ``source`` (``"POLYPAT_CACHE_DIR"`` or
        ``"platform"``), ``enabled``, ``exists``, ``files`` (count) and ``bytes`` (their size).
    """
    folder = cache_dir()
    files = _own_files(folder) if folder is not None else []
    size = 0
    for p in files:
        try:
            size += p.stat().st_size
        except OSError:
            pass
    return {
        "folder": None if folder is None else str(folder),
        "source": CACHE_ENV if CACHE_ENV in os.environ else "platform",
        "enabled": folder is not None,
        "exists": folder is not None and folder.is_dir(),
        "files": len(files),
        "bytes": size,
    }


def clear() -> dict:
    """Delete the cache's files (only those it wrote) and the folder if that leaves it empty.

    Returns
    -------
    dict
        :func:`usage` before clearing, plus ``removed`` (files deleted).
    """
    before = usage()
    folder = cache_dir()
    removed = 0
    if folder is not None:
        for p in _own_files(folder):
            try:
                p.unlink()
                removed += 1
            except OSError:
                pass
        try:
            folder.rmdir()  # only when empty
        except OSError:
            pass
    return {**before, "removed": removed}


def fingerprint(sources: Iterable[str | os.PathLike]) -> str:
    """Hash of polypat's version and the contents of ``sources`` (16 hex digits)."""
    h = hashlib.sha256(__version__.encode())
    for src in sorted(str(s) for s in sources):
        h.update(src.encode())
        try:
            h.update(Path(src).read_bytes())
        except OSError:
            h.update(b"?")
    return h.hexdigest()[:16]


def cached(
    namespace: str, key: str, sources: Iterable[str | os.PathLike], compute: Callable[[], Any]
) -> Any:
    """``compute()`` (a JSON-serializable value), read from the cache when it holds ``key``.

    Parameters
    ----------
    namespace : str
        File stem, e.g. ``"symmetry-invariants"``.
    key : str
        Entry within the namespace.
    sources : iterable of paths
        The source files whose contents the value depends on (part of the fingerprint).
    compute : callable
        Called when the entry is missing; its value is stored and returned (as JSON round-trips it:
        tuples come back as lists).
    """
    folder = cache_dir()
    if folder is None:
        return compute()
    path = folder / f"{namespace}-{fingerprint(sources)}.json"
    entries = _read(path)
    if key in entries:
        return entries[key]
    value = json.loads(json.dumps(compute()))
    entries = _read(path)  # another process may have added entries meanwhile
    entries[key] = value
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{namespace}-", suffix=".tmp", dir=folder)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(entries, f, sort_keys=True)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        pass  # read-only or full: no caching
    return value


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}

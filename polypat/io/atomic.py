"""Atomic file writing: write to a temporary file beside the target, then rename.

The guard that refuses outputs over the inputs (which needs the readers) is
:mod:`polypat.io.guard`."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import FormatError

__all__ = ["atomic_path", "atomic_write_text", "atomic_write_bytes", "check_writable"]


def _read_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched.
    ``suffix`` defaults to the target's ending (some writers, like USD, need it).
    """
    target = Path(path)
    suffix = target.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{suffix}", dir=target.parent or ".")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        mode = target.stat().st_mode & 0o7777 if target.exists() else 0o666 & ~_UMASK
        os.chmod(tmp_path, mode)
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def check_writable(path) -> Path:
    """Fail early (before any work) if ``path`` cannot become a file: a missing or read-only
    folder, or an existing folder at that path. Raises :class:`~polypat.errors.FormatError`."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise FormatError("is a folder, not a file", path=path)
    if not parent.is_dir():
        raise FormatError("the folder does not exist", path=path)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FormatError("the folder is not writable", path=path)
    return p

"""Atomic file writing: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write_text", "atomic_write_bytes", "check_writable", "check_outputs"]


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
    from ..errors import FormatError

    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise FormatError("is a folder, not a file", path=path)
    if not parent.is_dir():
        raise FormatError("the folder does not exist", path=path)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FormatError("the folder is not writable", path=path)
    return p


def check_outputs(outputs, inputs=(), *, in_place=(), name=None, every=False) -> None:
    """Refuse, before any work, outputs that would destroy a file the command reads or writes.

    ``outputs`` and ``inputs`` are ``(label, path)`` pairs (a None path is skipped; an input
    that is no file, such as a surface name, too). Two outputs to one file, or an output over an
    input, are a :class:`~polypat.errors.ConfigError` naming the file and both options, except
    the ``(output label, input label)`` pairs of ``in_place`` (``-o`` over ``PATTERN``:
    optimizing a pattern in place reads it whole before writing) -- unless the file holds more
    than the command writes back: the mesh ``name`` chooses (all of them with ``every`` and no
    name), and for USD nothing but meshes, xforms and scopes (a new stage replaces the file:
    a scene's other meshes, materials, cameras and layer data were lost with exit 0).
    """
    from ..errors import ConfigError

    outs = [(label, Path(p)) for label, p in outputs if p]
    ins = [(label, Path(p)) for label, p in inputs if p and Path(p).is_file()]
    for i, (label, path) in enumerate(outs):
        for other, q in outs[i + 1:]:
            if _same_file(path, q):
                raise ConfigError(f"{label} and {other} are the same file: give each output its own", path=path)
        for other, q in ins:
            if not _same_file(path, q):
                continue
            if (label, other) not in in_place:
                raise ConfigError(f"{label} would overwrite the input {other}: write it to another file", path=path)
            lost = _rewrite_losses(q, name, every)
            if lost:
                raise ConfigError(f"{label} over {other} rewrites the whole file, which holds more than is written "
                                  f"back: {'; '.join(lost)} would be lost; write to another file", path=path)


def _rewrite_losses(path: Path, name, every: bool) -> list[str]:
    """What rewriting ``path`` with the mesh ``name`` (all meshes with ``every`` and no name) loses."""
    from . import format_for, load_all, select

    try:
        fmt = format_for(path)
        meshes = load_all(path)
        kept = select(meshes, name, path) if (name is not None or every) else meshes
    except Exception:  # unreadable: the command's own read says why
        return []
    if name is None and not every and len(meshes) > 1:
        return []  # the command refuses to choose (several meshes, no --name)
    if "usd" in fmt.name.lower():
        from .usd import rewrite_losses

        return rewrite_losses(path, [m.metadata.get("prim_path", "") for m in kept])
    others = [m.name or "?" for m in meshes if not any(m is k for k in kept)]
    lost = [f"{len(others)} other mesh(es) ({', '.join(others[:3])})"] if others else []
    if fmt.name == "3dm":
        from .rhino import rewrite_losses

        lost += rewrite_losses(path)
    return lost


def _same_file(a: Path, b: Path) -> bool:
    """One file, also through links or another spelling of the path."""
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False

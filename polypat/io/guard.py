"""The output guard: refuse, before any work, outputs that would destroy a file the command reads.

It reads the inputs (to tell what rewriting one in place would lose), so it sits above the
readers; :mod:`polypat.io.atomic` stays a low-level writer every format uses.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import ConfigError
from . import format_for, load_all, select

__all__ = ["check_outputs"]


def check_outputs(outputs, inputs=(), *, in_place=(), name=None, every=False) -> None:
    """Refuse, before any work, outputs that would destroy a file the command reads or writes.

    ``outputs`` and ``inputs`` are ``(label, path)`` pairs (a None path is skipped; an input
    that is no file, such as a surface name, too). Two outputs to one file, or an output over an
    input, are a :class:`~polypat.errors.ConfigError` naming the file and both options, except
    the ``(output label, input label)`` pairs of ``in_place`` (``-o`` over ``PATTERN``:
    optimizing a pattern in place reads it whole before writing) -- unless the file holds more
    than the command writes back: meshes other than the one ``name`` chooses (all of them with
    ``every`` and no name), or what the format's ``rewrite_losses`` hook reports (USD: prims
    that are no meshes, xforms or scopes, composition arcs, layer data), since a rewrite
    replaces the whole file.
    """
    outs = [(label, Path(p)) for label, p in outputs if p]
    ins = [(label, Path(p)) for label, p in inputs if p and Path(p).is_file()]
    for i, (label, path) in enumerate(outs):
        for other, q in outs[i + 1 :]:
            if _same_file(path, q):
                raise ConfigError(
                    f"{label} and {other} are the same file: give each output its own", path=path
                )
        for other, q in ins:
            if not _same_file(path, q):
                continue
            if (label, other) not in in_place:
                raise ConfigError(
                    f"{label} would overwrite the input {other}: write it to another file",
                    path=path,
                )
            lost = _rewrite_losses(q, name, every)
            if lost:
                raise ConfigError(
                    f"{label} over {other} rewrites the whole file, which holds more than is written "
                    f"back: {'; '.join(lost)} would be lost; write to another file",
                    path=path,
                )


def _rewrite_losses(path: Path, name, every: bool) -> list[str]:
    """What rewriting ``path`` with the mesh ``name`` (all meshes with ``every`` and no name) loses."""
    try:
        fmt = format_for(path)
        meshes = load_all(path)
        kept = select(meshes, name, path) if (name is not None or every) else meshes
    except Exception:  # unreadable: the command's own read says why
        return []
    if name is None and not every and len(meshes) > 1:
        return []  # the command refuses to choose (several meshes, no --name)
    if fmt.rewrite_losses is not None:  # the format knows what else its files hold
        return fmt.rewrite_losses(path, kept)
    others = [m.name or "?" for m in meshes if not any(m is k for k in kept)]
    return [f"{len(others)} other mesh(es) ({', '.join(others[:3])})"] if others else []


def _same_file(a: Path, b: Path) -> bool:
    """One file, also through links or another spelling of the path."""
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False

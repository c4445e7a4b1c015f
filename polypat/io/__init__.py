"""Reading and writing meshes.

:func:`load` and :func:`save` dispatch on the file ending to a
:class:`~polypat.descriptors.FormatDescriptor` from the registry. The core
ships USD (native), polygon OBJ, OFF and PLY, plus any triangle format trimesh
reads (for reference surfaces). Third-party formats register through the
``polypat_register_formats`` hook.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

from ..errors import FormatError, PolypatError
from ..mesh import PolyMesh
from .atomic import atomic_path

__all__ = ["load", "load_all", "save", "format_for", "atomic_path"]


def format_for(path, *, mode: str = "read"):
    """The format descriptor that handles ``path``'s ending (``mode`` is 'read' or 'write')."""
    from ..registry import get_registry

    reg = get_registry()
    name = Path(path).name.lower()
    candidates = []
    for d in reg.all("format"):
        for ext in d.extensions:
            if name.endswith(ext):
                candidates.append((len(ext), d))
    candidates.sort(key=lambda t: -t[0])
    for _, d in candidates:
        if (d.reader if mode == "read" else d.writer) is not None:
            return d
    exts = sorted(
        {e for d in reg.all("format") for e in d.extensions if (d.reader if mode == "read" else d.writer)}
    )
    raise FormatError(f"cannot {mode} this file type; supported: {', '.join(exts)}", path=path)


def load_all(path, **options) -> list[PolyMesh]:
    """Read every mesh in ``path``.

    Raises
    ------
    FormatError
        Missing file, unknown ending, or unreadable content.
    """
    p = Path(path)
    if not p.exists():
        raise FormatError("no such file", path=path)
    if p.is_dir():
        raise FormatError("is a directory, expected a mesh file", path=path)
    if p.stat().st_size == 0:
        raise FormatError("empty file", path=path)
    fmt = format_for(p, mode="read")
    try:
        meshes = fmt.reader(p, **options)
    except PolypatError as exc:
        if exc.path is None:
            raise type(exc)(exc.reason, path=path) from exc
        raise
    except TypeError as exc:
        if "unexpected keyword argument" not in str(exc):
            raise
        raise FormatError(f"{fmt.name} reader: {exc}", path=path) from None
    except (OSError, ValueError, UnicodeDecodeError, IndexError, KeyError) as exc:
        raise FormatError(f"cannot read as {fmt.name}: {exc}", path=path) from exc
    if not meshes:
        raise FormatError("file holds no mesh", path=path)
    return meshes


def load(path, name: str | None = None, *, validate: bool = True, repair: bool = False,
         **options) -> PolyMesh:
    """Read one mesh.

    Parameters
    ----------
    path : str or os.PathLike
    name : str, optional
        Which mesh of a multi-mesh file (USD prim name or path); default: the
        default prim's mesh, else the first.
    validate : bool
        Raise :class:`~polypat.errors.MeshError` naming the file and the first
        problems if the mesh is invalid.
    repair : bool
        Fix what is safe to fix (unused vertices, orientation) before validating.

    Returns
    -------
    PolyMesh
    """
    meshes = load_all(path, **options)
    mesh = meshes[0]
    if name is not None:
        for m in meshes:
            if m.name == name or m.metadata.get("prim_path") == name:
                mesh = m
                break
        else:
            names = ", ".join(str(m.name) for m in meshes)
            raise FormatError(f"no mesh named {name!r}; the file holds: {names}", path=path)
    if repair:
        try:
            mesh = mesh.repaired()
        except PolypatError as exc:
            raise type(exc)(exc.reason, path=path) from exc
    if validate:
        mesh.validate().raise_if_invalid(path=path)
    return mesh


def save(path, meshes: PolyMesh | Sequence[PolyMesh], **options) -> Path:
    """Write one mesh, or several (formats that hold several, like USD), atomically.

    Returns
    -------
    pathlib.Path
        The written path.
    """
    items = [meshes] if isinstance(meshes, PolyMesh) else list(meshes)
    if not items:
        raise FormatError("nothing to write", path=path)
    fmt = format_for(path, mode="write")
    if len(items) > 1 and not fmt.multiple:
        raise FormatError(f"{fmt.name} holds one mesh per file, got {len(items)}", path=path)
    p = Path(path)
    if p.parent and not p.parent.exists():
        raise FormatError("the folder does not exist", path=path)
    try:
        fmt.writer(p, items, **options)
    except PolypatError as exc:
        if exc.path is None:
            raise type(exc)(exc.reason, path=path) from exc
        raise
    except TypeError as exc:
        if "unexpected keyword argument" not in str(exc):
            raise
        raise FormatError(f"{fmt.name} writer: {exc}", path=path) from None
    except OSError as exc:
        raise FormatError(f"cannot write: {exc.strerror or exc}", path=path) from exc
    return p

"""Object File Format (OFF, COFF, NOFF): exact polygons, optional vertex and face colors.

Read: the ``[C][N]OFF`` header (counts on the same or the next line), ``#``
comments, vertex lines (with normals for ``NOFF`` -> ``vertex_data["normal"]``,
colors for ``COFF`` -> ``vertex_data["color"]``), face lines
``k i1 .. ik [r g b [a]]`` (colors -> ``face_data["color"]``).

Write: ``OFF`` (``COFF`` if ``vertex_data["color"]`` exists), face colors from
``face_data["color"]``. Other attributes cannot be stored in OFF.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._version import __version__
from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from ._common import (
    face_rows,
    format_rows,
    index_tokens,
    log,
    number_tokens,
    read_text,
    warn_dropped,
)
from .atomic import atomic_path

__all__ = ["formats", "read_off", "write_off"]


def formats() -> list[FormatDescriptor]:
    return [
        FormatDescriptor(
            name="off",
            description="Object File Format (OFF/COFF), exact n-gons, vertex and face colors",
            factory=read_off,
            extensions=(".off",),
            reader=read_off,
            writer=write_off,
            polygons=True,
            multiple=False,
        )
    ]


def read_off(path) -> list[PolyMesh]:
    """Read the polygon mesh of an OFF file."""
    text = read_text(Path(path), "OFF")
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines:
        raise FormatError("no OFF content", path=path)
    head = lines[0].split()
    magic = head[0].upper()
    if not magic.endswith("OFF") or set(magic[:-3]) - set("CNST4"):
        raise FormatError(f"not an OFF file (header {lines[0][:40]!r})", path=path)
    if "4" in magic[:-3]:
        raise FormatError("4D OFF files are not supported", path=path)
    if magic.startswith("ST") or "ST" in magic[:-3]:
        raise FormatError("texture-coordinate OFF (STOFF) is not supported", path=path)
    rest = head[1:]
    pos = 1
    if not rest:
        if len(lines) < 2:
            raise FormatError("OFF header lacks the vertex/face counts", path=path)
        rest, pos = lines[1].split(), 2
    try:
        nv, nf = (int(t) for t in index_tokens(rest[:2], "OFF count", path))
        if len(rest) < 2:
            raise IndexError
    except (FormatError, IndexError):
        raise FormatError(f"bad OFF counts line {' '.join(rest)!r}", path=path) from None
    if nv < 0 or nf < 0:
        raise FormatError("negative OFF counts", path=path)
    if len(lines) < pos + nv + nf:
        raise FormatError(
            f"truncated: header announces {nv} vertices and {nf} faces, "
            f"the file has {len(lines) - pos} data lines",
            path=path,
        )
    vlines = [ln.split() for ln in lines[pos : pos + nv]]
    widths = {len(t) for t in vlines} or {3}
    if len(widths) != 1 or min(widths) < 3:
        raise FormatError("vertex lines have different or too few numbers", path=path)
    A = number_tokens([x for t in vlines for x in t], "vertex", path).reshape(nv, -1)
    V = A[:, :3].copy()
    vertex_data = {}
    col = 3
    if "N" in magic[:-3]:
        if A.shape[1] < col + 3:  # a NOFF header over plain vertex lines: no normals to read
            log.warning(
                "%s: the NOFF header announces vertex normals but the vertex lines have %d numbers; "
                "read without normals",
                path,
                A.shape[1],
            )
        else:
            vertex_data["normal"] = A[:, col : col + 3].copy()
            col += 3
    if "C" in magic[:-3] and A.shape[1] > col:
        vertex_data["color"] = A[:, col:].copy()
    ftok = [ln.split() for ln in lines[pos + nv : pos + nv + nf]]
    try:
        counts = index_tokens([t[0] for t in ftok], "face vertex count", path)
    except FormatError as exc:
        if "not an integer" not in exc.reason:
            raise
        raise FormatError("a face line does not start with its vertex count", path=path) from None
    if nf and counts.min() < 0:
        raise FormatError(f"face {int(np.argmin(counts))} has a negative vertex count", path=path)
    lens = np.fromiter((len(t) for t in ftok), dtype=np.int64, count=nf)
    short = np.flatnonzero(lens < counts + 1)
    if short.size:
        raise FormatError(f"face {int(short[0])} has fewer indices than its count", path=path)
    flat = index_tokens(
        [x for t, k in zip(ftok, counts.tolist()) for x in t[1 : k + 1]], "face index", path
    )
    face_data = {}
    extra = lens - counts - 1
    if nf and np.all(extra == extra[0]) and extra[0] in (3, 4):
        C = number_tokens(
            [x for t, k in zip(ftok, counts.tolist()) for x in t[k + 1 :]], "face color", path
        )
        face_data["color"] = C.reshape(nf, -1)
    return [
        PolyMesh(
            V,
            face_counts=counts,
            face_indices=flat,
            vertex_data=vertex_data,
            face_data=face_data,
            name=Path(path).stem,
        )
    ]


def write_off(path, meshes, **options) -> None:
    """Write one mesh to an OFF file atomically."""
    if options:
        raise FormatError(f"unknown OFF option(s): {', '.join(options)}", path=path)
    (mesh,) = meshes
    V = mesh.vertices
    color = mesh.vertex_data.get("color")
    vcol = (
        color is not None and np.asarray(color).ndim == 2 and np.asarray(color).shape[1] in (3, 4)
    )
    fcolor = mesh.face_data.get("color")
    fcol = (
        fcolor is not None
        and np.asarray(fcolor).ndim == 2
        and np.asarray(fcolor).shape[1] in (3, 4)
    )
    keep = {("vertex", "color")} if vcol else set()
    if fcol:
        keep.add(("face", "color"))
    warn_dropped(path, "OFF", mesh, keep=keep)
    lines = [
        "COFF" if vcol else "OFF",
        f"# written by polypat {__version__}",
        f"{mesh.n_vertices} {mesh.n_faces} {mesh.n_edges}",
    ]
    lines += format_rows(np.hstack([V, np.asarray(color, np.float64)]) if vcol else V)
    tok = np.asarray(mesh.face_indices).astype(str).astype(object)
    rows = face_rows(mesh.face_counts, tok)
    counts = mesh.face_counts.astype(str)
    if fcol:
        ctext = format_rows(np.asarray(fcolor))
        rows = [f"{k} {r} {c}" for k, r, c in zip(counts, rows, ctext)]
    else:
        rows = [f"{k} {r}" for k, r in zip(counts, rows)]
    lines += rows
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")

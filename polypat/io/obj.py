"""Wavefront OBJ with exact polygons (trimesh triangulates n-gons, so this reader is polypat's own).

Read: ``v`` (optionally ``v x y z r g b`` vertex colors -> ``vertex_data["color"]``),
``vt`` / ``vn`` (-> ``corner_data["uv"]`` / ``corner_data["normal"]`` when every
face has them), ``f`` with the ``v``, ``v/vt``, ``v//vn`` and ``v/vt/vn`` forms and
negative (relative) indices, ``o`` / ``g`` names, comments and line continuations.
Statements polypat does not need (``usemtl``, ``s``, ``l``, ...) are skipped.

``split`` chooses how ``o`` / ``g`` map to meshes: ``"object"`` (default: one
mesh per ``o``), ``"group"`` (one per ``o`` or ``g``) or ``"none"`` (one mesh;
with several groups their names go to ``face_data["polypat:group"]``).

Write: one ``o`` block per mesh, ``v`` with shortest round-trip floats,
``corner_data["uv"]`` / ``["normal"]`` as ``vt`` / ``vn``,
``vertex_data["color"]`` as ``v x y z r g b``,
``face_data["polypat:group"]`` as ``g`` statements. Other attributes cannot be
stored in OBJ and are reported as not written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._version import __version__
from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from ._common import face_rows, format_rows, index_tokens, number_tokens, read_text, warn_dropped
from .atomic import atomic_path

__all__ = ["formats", "read_obj", "write_obj", "GROUP_KEY"]

#: face attribute holding OBJ group names
GROUP_KEY = "polypat:group"


def formats() -> list[FormatDescriptor]:
    return [
        FormatDescriptor(
            name="obj",
            description="Wavefront OBJ, exact n-gons, several objects, uv / normals per corner",
            factory=read_obj,
            extensions=(".obj",),
            reader=read_obj,
            writer=write_obj,
            polygons=True,
            multiple=True,
        )
    ]


def _logical_lines(text: str):
    """(line number, stripped line) with comments removed and ``\\`` continuations joined."""
    pending, start = "", 0
    for no, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].rstrip()
        if line.endswith("\\"):
            if not pending:
                start = no
            pending += line[:-1] + " "
            continue
        if pending:
            line, no, pending = pending + line, start, ""
        line = line.strip()
        if line:
            yield no, line


def read_obj(path, *, split: str = "object") -> list[PolyMesh]:
    """Read the polygon meshes of an OBJ file.

    Parameters
    ----------
    path : str or os.PathLike
    split : {"object", "group", "none"}
        How ``o`` / ``g`` statements split the file into meshes.
    """
    if split not in ("object", "group", "none"):
        raise FormatError(f"split must be 'object', 'group' or 'none', got {split!r}", path=path)
    text = read_text(Path(path), "OBJ")
    v_tok: list[list[str]] = []
    vt_tok: list[str] = []
    vn_tok: list[str] = []
    n_vt = n_vn = 0
    corners: list[str] = []  # one token per corner, e.g. "3/1/2"
    counts: list[int] = []
    face_obj: list[int] = []  # object/group block index per face
    face_group: list[int] = []
    blocks: list[str] = [""]  # names of the mesh blocks (split units)
    groups: list[str] = [""]
    block = group = 0
    f_lines: list[int] = []
    # relative indices refer to the counts at the face's position: remember them per face
    face_nv: list[int] = []
    face_nvt: list[int] = []
    face_nvn: list[int] = []
    seen_statement = False
    for no, line in _logical_lines(text):
        key, *tail = line.split(None, 1)
        rest = tail[0] if tail else ""
        if key == "v":
            v_tok.append(rest.split())
            seen_statement = True
        elif key == "vt":
            parts = rest.split()
            vt_tok.extend((parts + ["0", "0"])[:2])
            n_vt += 1
        elif key == "vn":
            parts = rest.split()
            if len(parts) < 3:
                raise FormatError(f"line {no}: vn needs 3 numbers", path=path)
            vn_tok.extend(parts[:3])
            n_vn += 1
        elif key == "f":
            parts = rest.split()
            if len(parts) < 1:
                raise FormatError(f"line {no}: empty face", path=path)
            corners.extend(parts)
            counts.append(len(parts))
            face_obj.append(block)
            face_group.append(group)
            f_lines.append(no)
            face_nv.append(len(v_tok))
            face_nvt.append(n_vt)
            face_nvn.append(n_vn)
            seen_statement = True
        elif key in ("o", "g"):
            name = rest.strip()
            if key == "g":
                groups.append(name)
                group = len(groups) - 1
            if key == "o" or split == "group":
                blocks.append(name)
                block = len(blocks) - 1
        # everything else (usemtl, mtllib, s, l, p, vp, curves, ...) is not mesh data
    if not seen_statement:
        raise FormatError("no OBJ vertex or face statements (not an OBJ file?)", path=path)

    V, colors = _vertices(v_tok, path)
    counts_a = np.asarray(counts, dtype=np.int64)
    corner_face = np.repeat(np.arange(len(counts_a)), counts_a)
    where = (path, f_lines, corner_face)
    if not any("/" in c for c in corners):  # plain "f 1 2 3": no texture or normal indices
        cols = [corners, (), ()]
    else:  # split every corner token "v/vt/vn" into its three fields
        fields = [c.split("/") for c in corners]
        if any(len(f) > 3 for f in fields):
            bad = next(c for c, f in zip(corners, fields) if len(f) > 3)
            raise FormatError(f"bad face corner {bad!r}", path=path)
        cols = list(zip(*[(f + ["", ""])[:3] for f in fields]))
    vi = _indices(cols[0], np.asarray(face_nv, np.int64)[corner_face], "vertex", *where)
    corner_data = {}
    for key, col, tokens, n_defined, before, width, what in (
        ("uv", cols[1], vt_tok, n_vt, face_nvt, 2, "vt"),
        ("normal", cols[2], vn_tok, n_vn, face_nvn, 3, "vn"),
    ):
        if n_defined and len(col) and all(t != "" for t in col):
            idx = _indices(col, np.asarray(before, np.int64)[corner_face], what, *where)
            values = number_tokens(tokens, what, path).reshape(-1, width)
            _check_range(idx, len(values), what, *where)
            corner_data[key] = values[idx]

    vertex_data = {"color": colors} if colors is not None else {}
    face_block = (
        np.asarray(face_obj, dtype=np.int64)
        if split != "none"
        else np.zeros(len(counts_a), np.int64)
    )
    group_a = np.asarray(face_group, dtype=np.int64)
    whole = PolyMesh(
        V, face_counts=counts_a, face_indices=vi, vertex_data=vertex_data, corner_data=corner_data
    )
    used_blocks = np.unique(face_block) if len(face_block) else np.zeros(1, np.int64)
    stem = Path(path).stem
    if len(used_blocks) == 1:
        mesh = whole
        if split == "none" and len(np.unique(group_a)) > 1:
            mesh.face_data[GROUP_KEY] = np.asarray(groups, dtype=str)[group_a]
        name = blocks[int(used_blocks[0])] if split != "none" else ""
        mesh.name = (
            name or (groups[int(group_a[0])] if split == "group" and len(group_a) else "") or stem
        )
        return [mesh]
    out = []
    for b in used_blocks:
        sub = whole.submesh(face_block == b)
        sub.vertex_data.pop("polypat:source_vertex", None)
        sub.face_data.pop("polypat:source_face", None)
        sub.name = blocks[int(b)] or f"{stem}_{len(out)}"
        out.append(sub)
    return out


def _vertices(v_tok: list[list[str]], path):
    if not v_tok:
        return np.zeros((0, 3)), None
    widths = {len(t) for t in v_tok}
    if min(widths) < 3:
        raise FormatError("a 'v' statement has fewer than 3 coordinates", path=path)
    if widths == {6}:  # x y z r g b
        A = number_tokens([x for t in v_tok for x in t], "vertex", path).reshape(-1, 6)
        return A[:, :3].copy(), A[:, 3:].copy()
    A = number_tokens([x for t in v_tok for x in t[:3]], "vertex", path).reshape(-1, 3)
    return A, None


def _indices(tokens, count_before: np.ndarray, what: str, path, f_lines, corner_face) -> np.ndarray:
    raw = index_tokens(
        tokens, f"{what} index", path, lambda k: f"line {f_lines[int(corner_face[k])]}"
    )
    if np.any(raw == 0):
        k = int(np.argmax(raw == 0))
        raise FormatError(
            f"line {f_lines[int(corner_face[k])]}: {what} index 0 (OBJ counts from 1)", path=path
        )
    # positive: 1-based; negative: relative to the elements defined before the face
    return np.where(raw > 0, raw - 1, count_before + raw)


def _check_range(idx, n, what, path, f_lines, corner_face):
    bad = (idx < 0) | (idx >= n)
    if bad.any():
        k = int(np.argmax(bad))
        raise FormatError(
            f"line {f_lines[int(corner_face[k])]}: {what} index out of range", path=path
        )


def write_obj(path, meshes, **options) -> None:
    """Write ``meshes`` (one ``o`` block each) to an OBJ file atomically."""
    if options:
        raise FormatError(f"unknown OBJ option(s): {', '.join(options)}", path=path)
    lines = [f"# written by polypat {__version__}"]
    base_v = base_vt = base_vn = 0
    for k, mesh in enumerate(meshes):
        keep = {("vertex", "color"), ("corner", "uv"), ("corner", "normal"), ("face", GROUP_KEY)}
        warn_dropped(path, "OBJ", mesh, keep=keep)
        lines.append(f"o {_obj_name(mesh.name or f'mesh_{k}')}")
        V = mesh.vertices
        color = mesh.vertex_data.get("color")
        if color is not None and np.asarray(color).shape == (len(V), 3):
            lines += format_rows(np.hstack([V, np.asarray(color, dtype=np.float64)]), "v ")
        else:
            lines += format_rows(V, "v ")
        tok = (mesh.face_indices + base_v + 1).astype(str).astype(object)
        uv = mesh.corner_data.get("uv")
        nrm = mesh.corner_data.get("normal")
        H = mesh.n_corners
        ids = np.arange(1, H + 1)
        if uv is not None and np.asarray(uv).ndim == 2 and np.asarray(uv).shape[1] >= 2:
            lines += format_rows(np.asarray(uv, dtype=np.float64)[:, :2], "vt ")
            tok = tok + "/" + (ids + base_vt).astype(str).astype(object)
            base_vt += H
        if nrm is not None and np.asarray(nrm).shape == (H, 3):
            lines += format_rows(np.asarray(nrm, dtype=np.float64), "vn ")
            sep = "/" if uv is not None else "//"
            tok = tok + sep + (ids + base_vn).astype(str).astype(object)
            base_vn += H
        rows = face_rows(mesh.face_counts, tok, "f ")
        group = mesh.face_data.get(GROUP_KEY)
        if group is not None and np.asarray(group).dtype.kind in "USO":
            g = np.asarray(group, dtype=str)
            change = np.flatnonzero(np.r_[True, g[1:] != g[:-1]]) if len(g) else []
            for i in reversed(list(change)):
                rows.insert(int(i), f"g {_obj_name(g[i])}")
        lines += rows
        base_v += len(V)
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _obj_name(name: str) -> str:
    return "_".join(str(name).split()) or "unnamed"

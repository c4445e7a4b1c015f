"""Stanford PLY (ascii, binary little and big endian): exact polygons and per-element properties.

Read: the ``vertex`` element (``x y z`` required; ``nx ny nz`` ->
``vertex_data["normal"]``; ``red green blue [alpha]`` -> ``vertex_data["color"]``;
``name_0 .. name_{k-1}`` -> one ``(n, k)`` array ``name``; any other scalar
property -> ``vertex_data[name]``), the ``face`` element (list ``vertex_indices``
or ``vertex_index`` required; scalar properties -> ``face_data``; other list
properties with ``k`` values per corner -> ``corner_data``). Other elements
are skipped.

Write (``binary=True``, the default, little endian; ``binary=False`` ascii):
coordinates as ``double`` (exact), every numeric or bool vertex / face /
corner attribute as properties named as above, in their own type (``int64``
as ``int`` when it fits). String attributes cannot be stored in PLY.
"""

from __future__ import annotations

import mmap
from pathlib import Path

import numpy as np

from .._version import __version__
from ..descriptors import FormatDescriptor
from ..errors import FormatError
from ..mesh import PolyMesh
from ._common import face_rows, log, read_text_bytes, warn_float32_read
from .atomic import atomic_path

__all__ = ["formats", "read_ply", "write_ply"]

_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_NAMES = {
    "i1": "char",
    "u1": "uchar",
    "i2": "short",
    "u2": "ushort",
    "i4": "int",
    "u4": "uint",
    "f4": "float",
    "f8": "double",
}
_INDEX_LISTS = ("vertex_indices", "vertex_index")
_GROUPS = {"normal": ("nx", "ny", "nz"), "color": ("red", "green", "blue", "alpha")}


def formats() -> list[FormatDescriptor]:
    return [
        FormatDescriptor(
            name="ply",
            description="Stanford PLY (ascii / binary), exact n-gons, per-vertex/face/corner properties",
            factory=read_ply,
            extensions=(".ply",),
            reader=read_ply,
            writer=write_ply,
            polygons=True,
            multiple=False,
            attributes=True,
        )
    ]


# ------------------------------------------------------------------- header
class _Prop:
    __slots__ = ("name", "dtype", "count_dtype")

    def __init__(self, name, dtype, count_dtype=None):
        self.name, self.dtype, self.count_dtype = name, dtype, count_dtype

    @property
    def is_list(self) -> bool:
        return self.count_dtype is not None


def _parse_header(data: bytes, path):
    if not data.startswith(b"ply"):
        raise FormatError("not a PLY file (it does not start with 'ply')", path=path)
    end = data.find(b"end_header")
    if end < 0:
        raise FormatError("PLY header has no end_header", path=path)
    nl = data.find(b"\n", end)
    body_start = len(data) if nl < 0 else nl + 1
    try:
        header = data[:end].decode("ascii")
    except UnicodeDecodeError:
        raise FormatError("PLY header is not ascii text", path=path) from None
    fmt = None
    elements: list[tuple[str, int, list[_Prop]]] = []
    for no, line in enumerate(header.splitlines()[1:], 2):
        parts = line.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        try:
            if parts[0] == "format":
                fmt = parts[1]
                if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
                    raise FormatError(f"unknown PLY format {fmt!r}", path=path)
            elif parts[0] == "element":
                elements.append((parts[1], int(parts[2]), []))
                if elements[-1][1] < 0:
                    raise FormatError(
                        f"header line {no}: element {parts[1]!r} has a negative count", path=path
                    )
            elif parts[0] == "property":
                if not elements:
                    raise FormatError(f"header line {no}: property before any element", path=path)
                if parts[1] == "list":
                    elements[-1][2].append(_Prop(parts[4], _TYPES[parts[3]], _TYPES[parts[2]]))
                else:
                    elements[-1][2].append(_Prop(parts[2], _TYPES[parts[1]]))
            else:
                raise FormatError(f"header line {no}: unknown keyword {parts[0]!r}", path=path)
        except (IndexError, KeyError, ValueError):
            raise FormatError(
                f"header line {no}: cannot parse {line.strip()!r}", path=path
            ) from None
    if fmt is None:
        raise FormatError("PLY header has no format line", path=path)
    return fmt, elements, body_start


# -------------------------------------------------------------------- read
#: the longest PLY header read (comments included)
_MAX_HEADER = 1 << 20


def _read_header_bytes(path) -> bytes:
    """The file's first bytes up to and including the line of ``end_header`` (or what there is)."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
        while len(head) < _MAX_HEADER and (
            b"end_header" not in head or b"\n" not in head[head.find(b"end_header") :]
        ):
            more = fh.read(64 * 1024)
            if not more:
                break
            head += more
    return head


def read_ply(path) -> list[PolyMesh]:
    """Read the polygon mesh of a PLY file (ascii or binary).

    The header is read and checked first: the body must be at least as long as the element
    counts it announces need (a record's smallest size: lists empty in binary, one character per
    value in ascii) before anything is allocated. A binary body is mapped, not read, so only the
    records are loaded; an ascii body is read in chunks that must hold no NUL byte.
    """
    fmt, elements, start = _parse_header(_read_header_bytes(path), path)
    size = Path(path).stat().st_size
    body = size - start
    if fmt == "ascii":
        need = sum(
            count * len(props) for _, count, props in elements
        )  # a value and its separator: 2 bytes
        if 2 * need - 1 > body:
            raise FormatError(
                f"truncated: the header announces {_announced(elements)}, which need at least "
                f"{2 * need - 1} bytes of values; the body has {body}",
                path=path,
            )
        values = _read_ascii(_ascii_text(path, start), elements, path)
    else:
        need = sum(count * _min_record(props) for _, count, props in elements)
        if need > body:
            raise FormatError(
                f"truncated: the header announces {_announced(elements)}, which need at least "
                f"{need} bytes; the body has {body}",
                path=path,
            )
        with open(path, "rb") as fh:
            data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        values = _read_binary(
            data, start, elements, "<" if fmt == "binary_little_endian" else ">", path
        )
    return [_to_mesh(values, path)]


def _announced(elements) -> str:
    return ", ".join(f"{count} {name!r} records" for name, count, _ in elements)


def _min_record(props) -> int:
    """The smallest size in bytes of a binary record with ``props`` (lists empty)."""
    return sum(np.dtype(p.count_dtype if p.is_list else p.dtype).itemsize for p in props)


def _ascii_text(path, start: int) -> str:
    return read_text_bytes(path, "ascii PLY", offset=start).decode("ascii", errors="replace")


def _read_ascii(text: str, elements, path) -> dict:
    tokens = text.split()
    pos = 0
    out = {}
    for name, count, props in elements:
        if not any(p.is_list for p in props):
            k = len(props)
            need = count * k
            if pos + need > len(tokens):
                raise FormatError(f"truncated: element {name!r} needs {count} rows", path=path)
            block = np.asarray(tokens[pos : pos + need], dtype=str).reshape(count, k) if k else None
            pos += need
            out[name] = {
                p.name: _convert(block[:, j], p.dtype, name, path) for j, p in enumerate(props)
            }
            continue
        # elements with list properties: walk the records
        idx = {p.name: [] for p in props}
        counts = {p.name: [] for p in props if p.is_list}
        try:
            for _ in range(count):
                for p in props:
                    if p.is_list:
                        k = int(tokens[pos])
                        if k < 0:
                            raise FormatError(f"element {name!r}: a list of {k} values", path=path)
                        counts[p.name].append(k)
                        idx[p.name].extend(tokens[pos + 1 : pos + 1 + k])
                        pos += 1 + k
                    else:
                        idx[p.name].append(tokens[pos])
                        pos += 1
        except (IndexError, ValueError):
            raise FormatError(f"truncated or malformed element {name!r}", path=path) from None
        if pos > len(tokens):
            raise FormatError(f"truncated: element {name!r}", path=path)
        rec = {}
        for p in props:
            arr = _convert(np.asarray(idx[p.name], dtype=str), p.dtype, name, path)
            rec[p.name] = (np.asarray(counts[p.name], dtype=np.int64), arr) if p.is_list else arr
        out[name] = rec
    return out


def _convert(tokens: np.ndarray, dtype: str, element: str, path) -> np.ndarray:
    """Ascii values as ``dtype``; an integer property's values must be integers within its type's
    range (``0.9`` as an index, ``4294967297`` as an ``int``, ``300`` as a ``uchar`` are refused,
    not truncated or wrapped)."""
    if dtype[0] == "f":
        try:
            return tokens.astype(np.float64).astype(dtype)
        except ValueError:
            raise FormatError(f"element {element!r} has a non-numeric value", path=path) from None
    if not tokens.size:
        return np.zeros(0, dtype)
    info = np.iinfo(dtype)
    ok = np.char.isdigit(np.char.lstrip(tokens, "+-"))
    values = None
    if ok.all():
        try:
            values = tokens.astype(np.float64)  # exact for the 32-bit types' range
        except ValueError:
            ok = np.zeros(len(tokens), dtype=bool)
        else:
            ok = (values >= info.min) & (values <= info.max)
            if ok.all():
                return tokens.astype(np.int64).astype(dtype)
    k = int(np.argmin(ok))
    t = str(tokens[k])
    why = (
        f"beyond the range of its type {_NAMES[np.dtype(dtype).str[1:]]} ({info.min} .. {info.max})"
        if values is not None
        else "not an integer"
    )
    raise FormatError(f"element {element!r}: integer property value {t!r} is {why}", path=path)


def _read_binary(data: bytes, start: int, elements, order: str, path) -> dict:
    buf = np.frombuffer(data, dtype=np.uint8)
    pos = start
    out = {}
    for name, count, props in elements:
        if not any(p.is_list for p in props):
            dt = np.dtype([(f"f{j}", order + p.dtype) for j, p in enumerate(props)])
            if pos + dt.itemsize * count > len(data):
                raise FormatError(f"truncated: element {name!r} needs {count} records", path=path)
            recs = np.frombuffer(data, dtype=dt, count=count, offset=pos)
            pos += dt.itemsize * count
            out[name] = {p.name: recs[f"f{j}"].astype(p.dtype) for j, p in enumerate(props)}
            continue
        pos, out[name] = _read_binary_lists(data, buf, pos, count, props, order, name, path)
    if len(data) - pos > 16:  # (some exporters pad a little)
        log.warning(
            "%s: %d bytes after the last element (of %d) ignored: the header's counts may be wrong",
            path,
            len(data) - pos,
            len(data),
        )
    return out


def _read_binary_lists(data, buf, pos, count, props, order, name, path):
    """Records with list properties: find every record's field offsets, then gather vectorized."""
    sizes = [np.dtype(p.dtype).itemsize for p in props]
    csizes = [np.dtype(p.count_dtype).itemsize if p.is_list else 0 for p in props]
    starts = np.zeros((count, len(props)), dtype=np.int64)
    lens = np.zeros((count, len(props)), dtype=np.int64)
    list_cols = [j for j, p in enumerate(props) if p.is_list]
    count_fmt = {j: np.dtype(order + props[j].count_dtype) for j in list_cols}
    n = len(data)
    # fast path: one list property, every record with the same length
    if len(props) == 1 and count and pos + csizes[0] <= n:
        k = int(np.frombuffer(data, count_fmt[0], 1, pos)[0])
        stride = csizes[0] + k * sizes[0]
        if k >= 0 and pos + stride * count <= n:
            heads = (
                np.frombuffer(data, count_fmt[0], count, pos)
                if stride == csizes[0]
                else np.ndarray((count,), count_fmt[0], data, pos, (stride,))
            )
            if np.all(heads == k):
                starts[:, 0] = pos + np.arange(count) * stride
                lens[:, 0] = k
                pos += stride * count
                return pos, _gather(data, buf, starts, lens, props, csizes, order)
    try:
        for i in range(count):
            for j, p in enumerate(props):
                starts[i, j] = pos
                if p.is_list:
                    if pos + csizes[j] > n:
                        raise IndexError
                    k = (
                        int(np.frombuffer(data, count_fmt[j], 1, pos)[0])
                        if csizes[j] > 1
                        else data[pos]
                    )
                    if k < 0:
                        raise FormatError(
                            f"element {name!r}: record {i} has a list of {k} values", path=path
                        )
                    lens[i, j] = k
                    pos += csizes[j] + k * sizes[j]
                else:
                    pos += sizes[j]
    except IndexError:
        raise FormatError(f"truncated: element {name!r}", path=path) from None
    if pos > n:
        raise FormatError(f"truncated: element {name!r}", path=path)
    return pos, _gather(data, buf, starts, lens, props, csizes, order)


def _gather(data, buf, starts, lens, props, csizes, order) -> dict:
    rec = {}
    for j, p in enumerate(props):
        dt = np.dtype(order + p.dtype)
        size = dt.itemsize
        if p.is_list:
            k = lens[:, j]
            total = int(k.sum())
            owner = np.repeat(np.arange(len(k)), k)
            first = np.zeros(len(k) + 1, dtype=np.int64)
            np.cumsum(k, out=first[1:])
            within = np.arange(total) - first[owner]
            at = starts[owner, j] + csizes[j] + within * size
            raw = buf[at[:, None] + np.arange(size)] if total else np.zeros((0, size), np.uint8)
            rec[p.name] = (k.copy(), raw.copy().view(dt).ravel().astype(p.dtype))
        else:
            at = starts[:, j]
            raw = buf[at[:, None] + np.arange(size)]
            rec[p.name] = raw.copy().view(dt).ravel().astype(p.dtype)
    return rec


def _group(props: dict, n: int) -> dict[str, np.ndarray]:
    """Scalar properties -> attribute dict, regrouping nx/ny/nz, red/green/blue and name_0.. columns."""
    out: dict[str, np.ndarray] = {}
    names = list(props)
    used = set()
    for key, members in _GROUPS.items():
        have = [m for m in members if m in props]
        if len(have) >= 3 and have == list(members[: len(have)]):
            out[key] = np.stack([props[m] for m in have], axis=1)
            used.update(have)
    for name in names:
        if name in used:
            continue
        base, _, last = name.rpartition("_")
        if base and last == "0":
            cols = []
            while f"{base}_{len(cols)}" in props and f"{base}_{len(cols)}" not in used:
                cols.append(f"{base}_{len(cols)}")
            if len(cols) >= 2 and base not in props:
                out[base] = np.stack([props[c] for c in cols], axis=1)
                used.update(cols)
                continue
        out[name] = props[name]
        used.add(name)
    return out


def _to_mesh(values: dict, path) -> PolyMesh:
    vert = values.get("vertex")
    if vert is None:
        raise FormatError("PLY file has no vertex element", path=path)
    missing = [c for c in "xyz" if c not in vert]
    if missing:
        raise FormatError(f"PLY vertex element lacks property {', '.join(missing)}", path=path)
    if any(isinstance(vert[c], tuple) for c in "xyz"):
        raise FormatError("PLY vertex coordinates must be scalar properties", path=path)
    V = np.stack([vert[c].astype(np.float64) for c in "xyz"], axis=1)
    n = len(V)
    vscalar = {
        k: v for k, v in vert.items() if k not in ("x", "y", "z") and not isinstance(v, tuple)
    }
    vlists = [k for k, v in vert.items() if isinstance(v, tuple)]
    if vlists:
        log.warning("%s: vertex list properties %s skipped", path, ", ".join(vlists))
    face = values.get("face")
    if face is None:
        raise FormatError("PLY file has no face element (a point cloud?)", path=path)
    key = next((k for k in _INDEX_LISTS if k in face and isinstance(face[k], tuple)), None)
    if key is None:
        key = next(
            (k for k, v in face.items() if isinstance(v, tuple) and k.startswith("vertex_ind")),
            None,
        )
    if key is None:
        raise FormatError("PLY face element lacks the vertex_indices list", path=path)
    counts, flat = face[key]
    fscalar = {k: v for k, v in face.items() if not isinstance(v, tuple)}
    corner = {}
    for k, v in face.items():
        if k == key or not isinstance(v, tuple):
            continue
        lc, items = v
        ratio = lc // np.maximum(counts, 1)
        if len(lc) and np.all(lc == ratio * counts) and np.all(ratio == ratio[0]) and ratio[0] >= 1:
            corner[k] = items if ratio[0] == 1 else items.reshape(-1, int(ratio[0]))
        else:
            log.warning("%s: face list property %r is not per-corner; skipped", path, k)
    if all(vert[c].dtype == np.float32 for c in "xyz"):
        first = (np.cumsum(counts) - counts)[counts >= 2]
        warn_float32_read(
            path, "PLY", V, np.stack([flat[first], flat[first + 1]], axis=1).astype(np.int64)
        )
    return PolyMesh(
        V,
        face_counts=counts,
        face_indices=flat.astype(np.int64),
        vertex_data=_group(vscalar, n),
        face_data=_group(fscalar, len(counts)),
        corner_data=corner,
        name=Path(path).stem,
    )


# ------------------------------------------------------------------- write
def _ply_dtype(arr: np.ndarray, key: str, path) -> np.dtype | None:
    k = arr.dtype.kind
    if k == "b":
        return np.dtype("u1")
    if k in "iu":
        if arr.dtype.itemsize <= 4:
            return arr.dtype.newbyteorder("=")
        lo, hi = (int(arr.min()), int(arr.max())) if arr.size else (0, 0)
        if np.iinfo(np.int32).min <= lo and hi <= np.iinfo(np.int32).max:
            return np.dtype("i4")
        log.warning("%s: attribute %r exceeds 32-bit integers; written as double", path, key)
        return np.dtype("f8")
    if k == "f":
        return np.dtype("f4") if arr.dtype.itemsize <= 4 else np.dtype("f8")
    return None


def _columns(data: dict, n: int, path, what: str) -> list[tuple[str, np.ndarray]]:
    """Attribute dict -> list of (property name, 1-D array), inverse of :func:`_group`."""
    cols = []
    dropped = []
    for key, arr in data.items():
        arr = np.asarray(arr)
        dt = _ply_dtype(arr, key, path)
        if dt is None:
            dropped.append(key)
            continue
        name = "_".join(str(key).split())
        arr = arr.reshape(n, -1).astype(dt)
        k = arr.shape[1]
        if name in _GROUPS and 3 <= k <= len(_GROUPS[name]):
            names = list(_GROUPS[name][:k])
        elif np.asarray(data[key]).ndim == 1:
            names = [name]
        else:
            names = [f"{name}_{i}" for i in range(k)]
        cols += [(nm, arr[:, i]) for i, nm in enumerate(names)]
    if dropped:
        log.warning(
            "%s: PLY cannot hold %s attribute(s) %s; not written", path, what, ", ".join(dropped)
        )
    return cols


def write_ply(path, meshes, *, binary: bool = True) -> None:
    """Write one mesh to a PLY file atomically (binary little endian, or ascii)."""
    (mesh,) = meshes
    n, m, H = mesh.n_vertices, mesh.n_faces, mesh.n_corners
    vcols = [("x", mesh.vertices[:, 0]), ("y", mesh.vertices[:, 1]), ("z", mesh.vertices[:, 2])]
    vcols += _columns(
        {k: v for k, v in mesh.vertex_data.items() if k not in ("x", "y", "z")}, n, path, "vertex"
    )
    fcols = _columns(mesh.face_data, m, path, "face")
    counts = mesh.face_counts
    cdt = np.dtype("u1") if (counts.max() if m else 0) <= 255 else np.dtype("i4")
    lists = [("vertex_indices", np.dtype("i4"), counts, mesh.face_indices.astype(np.int32))]
    dropped = []
    for key, arr in mesh.corner_data.items():
        arr = np.asarray(arr)
        dt = _ply_dtype(arr, key, path)
        if dt is None:
            dropped.append(key)
            continue
        k = int(np.prod(arr.shape[1:])) if arr.ndim > 1 else 1
        lists.append(
            ("_".join(str(key).split()), dt, counts * k, arr.reshape(H, k).astype(dt).ravel())
        )
    if dropped:
        log.warning(
            "%s: PLY cannot hold corner attribute(s) %s; not written", path, ", ".join(dropped)
        )
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        f"comment written by polypat {__version__}",
        f"element vertex {n}",
    ]
    header += [f"property {_NAMES[a.dtype.str[1:]]} {nm}" for nm, a in vcols]
    header.append(f"element face {m}")
    header += [f"property {_NAMES[a.dtype.str[1:]]} {nm}" for nm, a in fcols]
    header += [
        f"property list {_NAMES[cdt.str[1:]]} {_NAMES[dt.str[1:]]} {nm}" for nm, dt, _, _ in lists
    ]
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode("ascii")
    if binary:
        body = _binary_vertices(vcols, n) + _binary_faces(fcols, lists, cdt, m)
    else:
        body = _ascii_body(vcols, fcols, lists, n, m).encode("ascii")
    with atomic_path(path) as tmp:
        tmp.write_bytes(head + body)


def _binary_vertices(vcols, n) -> bytes:
    dt = np.dtype([(nm, "<" + a.dtype.str[1:]) for nm, a in vcols])
    rec = np.empty(n, dtype=dt)
    for nm, a in vcols:
        rec[nm] = a
    return rec.tobytes()


def _binary_faces(fcols, lists, cdt, m) -> bytes:
    """Pack face records (scalars, then lists) vectorized: per-face byte offsets, then scatter."""
    fields = []  # (per-face byte length, writer)
    for _, a in fcols:
        fields.append(np.full(m, a.dtype.itemsize, dtype=np.int64))
    for _, dt, lc, _ in lists:
        fields.append(cdt.itemsize + lc.astype(np.int64) * dt.itemsize)
    L = np.stack(fields, axis=1) if fields else np.zeros((m, 0), np.int64)
    flat_off = np.zeros(L.size + 1, dtype=np.int64)
    np.cumsum(L.ravel(), out=flat_off[1:])
    off = flat_off[:-1].reshape(L.shape)
    buf = np.zeros(int(flat_off[-1]), dtype=np.uint8)
    j = 0
    for _, a in fcols:
        b = a.astype("<" + a.dtype.str[1:]).view(np.uint8).reshape(m, -1)
        buf[off[:, j][:, None] + np.arange(b.shape[1])] = b
        j += 1
    for _, dt, lc, items in lists:
        cb = lc.astype("<" + cdt.str[1:]).view(np.uint8).reshape(m, -1)
        buf[off[:, j][:, None] + np.arange(cdt.itemsize)] = cb
        if items.size:
            owner = np.repeat(np.arange(m), lc)
            first = np.zeros(m + 1, dtype=np.int64)
            np.cumsum(lc, out=first[1:])
            within = np.arange(items.size) - first[owner]
            at = off[owner, j] + cdt.itemsize + within * dt.itemsize
            ib = items.astype("<" + dt.str[1:]).view(np.uint8).reshape(items.size, -1)
            buf[at[:, None] + np.arange(dt.itemsize)] = ib
        j += 1
    return buf.tobytes()


def _tokens(a: np.ndarray) -> np.ndarray:
    if a.dtype.kind == "f":
        return a.astype(np.float64).astype(str).astype(object)
    return a.astype(np.int64).astype(str).astype(object)


def _ascii_body(vcols, fcols, lists, n, m) -> str:
    lines = []
    if n:
        row = _tokens(vcols[0][1])
        for _, a in vcols[1:]:
            row = row + " " + _tokens(a)
        lines += list(row)
    # face records: scalar columns, then each list as "count items..."
    parts = []  # per field: (per-face token counts, tokens in face order)
    for _, a in fcols:
        parts.append((np.ones(m, np.int64), _tokens(a)))
    for _, dt, lc, items in lists:
        lc = lc.astype(np.int64)
        ntok = lc + 1
        tok = np.empty(int(ntok.sum()), dtype=object)
        first = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(ntok, out=first[1:])
        head = first[:-1]
        tok[head] = lc.astype(str).astype(object)
        mask = np.ones(len(tok), dtype=bool)
        mask[head] = False
        tok[mask] = _tokens(items)
        parts.append((ntok, tok))
    if m and parts:
        face_of = np.concatenate([np.repeat(np.arange(m), c) for c, _ in parts])
        field_of = np.concatenate([np.full(int(c.sum()), i) for i, (c, _) in enumerate(parts)])
        toks = np.concatenate([t for _, t in parts])
        order = np.lexsort((np.arange(len(toks)), field_of, face_of))
        per_face = np.sum([c for c, _ in parts], axis=0)
        lines += face_rows(per_face, toks[order])
    return "\n".join(lines) + ("\n" if lines else "")

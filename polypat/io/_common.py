"""Helpers shared by the mesh formats: text and numbers (OBJ, OFF, PLY), up axes and local origins
(USD, glTF)."""

from __future__ import annotations

import logging
import re

import numpy as np

from ..errors import FormatError

log = logging.getLogger("polypat.io")


#: bytes read at a time from text files (each chunk is checked before the next is read)
CHUNK = 1 << 20


def check_text_file(path, fmt: str) -> None:
    """Read the file ``path`` through in chunks (keeping none) and raise :class:`FormatError` at
    its first NUL byte: a text format handed to a library that reads it whole (USD's usda parser,
    trimesh) is checked first, so a sparse or zero-filled file is not read into memory."""
    read_text_bytes(path, fmt, keep=False)


def read_text_bytes(path, fmt: str, offset: int = 0, *, keep: bool = True) -> bytes:
    """The bytes of the text file ``path`` from ``offset``, read in chunks: a NUL byte (binary
    content, or the zeros of a sparse or preallocated file) is a :class:`FormatError` as soon as
    its chunk is read, so a huge hole is not read into memory first."""
    parts = []
    with open(path, "rb") as fh:
        fh.seek(offset)
        at = offset
        while True:
            chunk = fh.read(CHUNK)
            if not chunk:
                break
            nul = chunk.find(b"\x00")
            if nul >= 0:
                raise FormatError(
                    f"not a text {fmt} file (binary content: a NUL byte at offset {at + nul})",
                    path=path,
                )
            if keep:
                parts.append(chunk)
            at += len(chunk)
    return b"".join(parts)


def read_text(path, fmt: str) -> str:
    """The file's text (UTF-8, else latin-1); :class:`FormatError` if it is not text."""
    data = read_text_bytes(path, fmt)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        try:
            return data.decode("latin-1")
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes any byte
            raise FormatError(f"not a text {fmt} file", path=path) from None


def number_tokens(tokens, what: str, path, dtype=float) -> np.ndarray:
    """Convert string tokens to numbers, naming the first bad token on failure."""
    try:
        return np.asarray(tokens, dtype=str).astype(dtype) if len(tokens) else np.zeros(0, dtype)
    except (ValueError, OverflowError):
        for t in tokens:
            try:
                dtype(t)
            except (ValueError, OverflowError):
                raise FormatError(f"bad {what} value {t!r}", path=path) from None
        raise  # pragma: no cover


#: the largest vertex / face index a file may give (the int64 arrays' range is far larger; a
#: mesh with more than 2^31 elements is not one polypat can hold in memory either)
MAX_INDEX = 2**31 - 1


def _is_int(t: str) -> bool:
    try:
        return abs(int(t)) <= MAX_INDEX and t.strip() == t
    except ValueError:
        return False


def index_tokens(tokens, what: str, path, where=None) -> np.ndarray:
    """Integer tokens (vertex indices, counts) as int64, refusing what is no integer ("1.5",
    "1e20") or beyond :data:`MAX_INDEX` in magnitude, naming the first bad token (and
    ``where(k)``, e.g. its line, for the k-th token) in a :class:`FormatError`."""
    arr = np.asarray(tokens, dtype=str)
    if not arr.size:
        return np.zeros(0, np.int64)
    ok = np.char.isdigit(np.char.lstrip(arr, "+-")) & (np.char.str_len(arr) <= 11)
    if ok.all():
        try:
            out = arr.astype(np.int64)
        except ValueError:  # "--1", "+-2": signs isdigit let through
            ok = np.asarray([_is_int(t) for t in arr.tolist()])
        else:
            ok = np.abs(out) <= MAX_INDEX
            if ok.all():
                return out
    k = int(np.argmin(ok))
    at = f"{where(k)}: " if where is not None else ""
    t = str(arr[k])
    reason = (
        "beyond the largest index a mesh can have"
        if re.fullmatch(r"[+-]?\d+", t)
        else "not an integer"
    )
    raise FormatError(f"{at}bad {what} {t!r} ({reason})", path=path)


def format_rows(values: np.ndarray, prefix: str = "") -> list[str]:
    """Each row of a 1- or 2-D numeric array as a line (shortest round-trip float text)."""
    arr = np.asarray(values)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.dtype.kind == "f":
        cols = [_float_strings(c) for c in arr.T]
    else:
        cols = [np.char.mod("%d", c.astype(np.int64)) for c in arr.T]
    if not cols:
        return [prefix.rstrip()] * len(arr)
    out = np.asarray(cols[0], dtype=object)
    for c in cols[1:]:
        out = out + " " + np.asarray(c, dtype=object)
    if prefix:
        out = prefix + out
    return list(out)


def _float_strings(col: np.ndarray) -> np.ndarray:
    # numpy's str() of float64 is the shortest text that reads back exactly
    return np.asarray(col.astype(np.float64).astype(str), dtype=object)


def face_rows(counts: np.ndarray, tokens: np.ndarray, prefix: str = "") -> list[str]:
    """One line per face: ``prefix`` + the face's corner ``tokens`` (strings) joined by spaces."""
    offsets = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    tok = list(np.asarray(tokens, dtype=object))
    return [
        prefix + " ".join(tok[a:b]) for a, b in zip(offsets[:-1].tolist(), offsets[1:].tolist())
    ]


def warn_dropped(path, fmt: str, mesh, kinds=("vertex", "face", "corner"), keep=()) -> None:
    """Log the attributes a format cannot hold (one warning line per file)."""
    dropped = []
    for kind in kinds:
        for key in getattr(mesh, f"{kind}_data"):
            if (kind, key) not in keep:
                dropped.append(f"{kind} {key!r}")
    if dropped:
        log.warning("%s: %s cannot hold %s; not written", path, fmt, ", ".join(dropped))


def to_y_up(V: np.ndarray) -> np.ndarray:
    """Z-up -> Y-up (a rotation about x): ``(x, y, z) -> (x, z, -y)``."""
    return np.stack([V[:, 0], V[:, 2], -V[:, 1]], axis=1)


def from_y_up(V: np.ndarray) -> np.ndarray:
    """Y-up -> Z-up, the inverse of :func:`to_y_up`: ``(x, y, z) -> (x, -z, y)``."""
    return np.stack([V[:, 0], -V[:, 2], V[:, 1]], axis=1)


def turned(mesh, turn):
    """``mesh`` with its points and its ``"normal"`` vertex / corner attributes turned by ``turn``
    (:func:`to_y_up` or :func:`from_y_up`); everything else is kept."""
    out = mesh.with_vertices(turn(mesh.vertices))
    for data in (out.vertex_data, out.corner_data):
        n = data.get("normal")
        if n is not None and np.ndim(n) == 2 and np.shape(n)[1] == 3:
            data["normal"] = turn(np.asarray(n, dtype=np.float64))
    return out


def local_origin(V: np.ndarray) -> np.ndarray | None:
    """Where to put a mesh's own origin for a format with float32 coordinates.

    Parameters
    ----------
    V : (n, 3) ndarray
        Vertex positions.

    Returns
    -------
    ndarray or None
        The bounding-box center, rounded to the mesh's size scale, when it lies
        farther from the origin than the mesh is large (so the float32
        coordinates relative to it keep their precision); else None.
    """
    if not len(V):
        return None
    lo, hi = V.min(axis=0), V.max(axis=0)
    center, size = 0.5 * (lo + hi), float(np.max(hi - lo))
    if float(np.max(np.abs(center))) <= max(size, 1e-300):
        return None
    step = 10.0 ** np.floor(np.log10(max(size, 1e-300)))  # round to the mesh's size scale
    return np.round(center / step) * step


#: float32 step at the coordinates, in mean edge lengths, above which reading a float32 file warns
FLOAT32_READ_STEP = 1e-3


def warn_float32_read(path, fmt: str, V: np.ndarray, edges: np.ndarray) -> None:
    """Warn when ``V``, read from float32 coordinates, is coarse next to the mesh's edges.

    A georeferenced scan (y ~ 5e6 m) in binary STL or float PLY comes in rounded to
    0.5 m steps: its faces collapse or fold before polypat sees them.

    Parameters
    ----------
    path : path-like
        The file, named in the warning.
    fmt : str
        The format's name.
    V : (n, 3) ndarray
        Coordinates as read (float32 values).
    edges : (k, 2) int ndarray
        Some edges (vertex index pairs) to estimate the mean edge length from;
        out-of-range pairs are ignored (validation reports them).
    """
    n = len(V)
    if not n or not len(edges):
        return
    edges = edges[np.all((edges >= 0) & (edges < n), axis=1)]
    edge = (
        float(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1).mean()) if len(edges) else 0.0
    )
    top = float(np.abs(V[np.all(np.isfinite(V), axis=1)]).max(initial=0.0))
    step = float(np.spacing(np.float32(top)))
    if edge > 0 and step > FLOAT32_READ_STEP * edge:
        log.warning(
            "%s: %s coordinates in float32: up to %.3g they are rounded to steps of %.3g (%.2g mean "
            "edges), so the surface has lost that precision; export it in double precision (OBJ, "
            "PLY double) or nearer the origin",
            path,
            fmt,
            top,
            step,
            step / edge,
        )

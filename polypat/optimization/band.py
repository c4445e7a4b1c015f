"""The deviation band (``max_deviation=``): parsing, and where a result fails its bounds.

``max_deviation`` is a number in model units (the pattern's), a string with a unit (``"20mm"``,
``"0.3 m"``, ``"1.5in"``) or a multiple of the input pattern's mean edge (``"0.05e"``), or None /
``"none"`` for no band. :func:`parse_max_deviation` turns it into mean edges (the optimizer's
normalized frame).
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import OptimizationError
from ..mesh import PolyMesh

__all__ = [
    "DEFAULT_MAX_DEVIATION",
    "BAND_MODES",
    "MIN_EDGE",
    "MIN_EDGE_KEEP",
    "parse_max_deviation",
    "regions",
    "describe_regions",
]

#: the band when none is given: 0.05 mean edges of the input pattern (the optimizer's closeness bar)
DEFAULT_MAX_DEVIATION = "0.05e"
#: the health bound on edges: a returned iterate's shortest edge is at least ``MIN_EDGE`` mean edges, or
#: ``MIN_EDGE_KEEP`` times the input's shortest where that is shorter (a base's own short edges)
MIN_EDGE, MIN_EDGE_KEEP = 0.3, 0.75
#: what the band bounds: the vertices, or the vertices and the panel (face) centres
BAND_MODES = ("vertices", "centres")
_BAND_ALIASES = {"vertices": "vertices", "centres": "centres", "centers": "centres"}

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_SPEC = re.compile(rf"^\s*({_NUMBER})\s*([A-Za-z]*)\s*$")


def band_mode(value) -> str:
    """``'vertices'`` or ``'centres'`` (``'centers'`` accepted), else a one-line error."""
    mode = _BAND_ALIASES.get(str(value).strip().lower()) if isinstance(value, str) else None
    if mode is None:
        raise OptimizationError(f"band must be 'vertices' or 'centres', got {value!r}")
    return mode


def parse_max_deviation(value, mesh: PolyMesh, mean_edge: float) -> tuple[float | None, str]:
    """``max_deviation`` as mean edges of the input pattern, and how it reads to a user.

    Parameters
    ----------
    value : float, str or None
        Model units (a number or a numeric string), a length with a unit (``"20mm"``; needs the
        pattern's units: ``mesh.metadata["meters_per_unit"]``), mean edges (``"0.05e"``), or
        None / ``"none"`` / ``"off"`` for no band.
    mesh : PolyMesh
        The pattern (its units).
    mean_edge : float
        The pattern's mean edge length, model units.

    Returns
    -------
    (float or None, str)
        The band in mean edges (None: no band) and a label such as ``"20 mm (0.041 mean edges)"``.

    Raises
    ------
    OptimizationError
        Not a length, negative, or a unit on a pattern that records none.
    """
    from ..io.usd import UNITS

    if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "off", "")):
        return None, "none"
    if isinstance(value, (bool, np.bool_)):
        raise OptimizationError(
            f"max_deviation must be a length (a number in model units, '20mm' or '0.05e'), "
            f"got {value!r}"
        )
    if isinstance(value, (int, float, np.integer, np.floating)):
        number, unit = float(value), ""
    elif isinstance(value, str):
        m = _SPEC.match(value)
        if not m:
            raise OptimizationError(
                f"max_deviation {value!r} is not a length: give a number in model units, a "
                "length with a unit ('20mm', '0.3m') or mean edges ('0.05e')"
            )
        number, unit = float(m.group(1)), m.group(2).lower()
    else:
        raise OptimizationError(
            f"max_deviation must be a number or a string, got {type(value).__name__}"
        )
    if not np.isfinite(number) or number < 0:
        raise OptimizationError(f"max_deviation must be a length >= 0, got {value!r}")
    mpu = mesh.metadata.get("meters_per_unit")
    if unit == "e":
        d = number
    elif unit == "":
        d = number / mean_edge
    elif unit in UNITS:
        if mpu is None:
            raise OptimizationError(
                f"max_deviation {value!r}: the pattern records no units (OBJ, PLY, OFF and STL "
                "carry none): give its units (--units, or polypat.load(..., units=)), or the "
                "band in model units (a plain number) or in mean edges ('0.05e')"
            )
        d = number * UNITS[unit] / float(mpu) / mean_edge
    else:
        raise OptimizationError(
            f"max_deviation {value!r}: unknown unit {unit!r}; use one of "
            f"{', '.join(UNITS)}, 'e' (mean edges) or none (model units)"
        )
    return d, f"{format_length(d * mean_edge, mpu)} ({d:.3g} mean edges)"


def format_length(x: float, mpu) -> str:
    """A model-unit length for messages: in mm when the units are known, else in model units."""
    if mpu is None:
        return f"{x:.4g} model units"
    return f"{x * float(mpu) * 1000:.4g} mm"


def regions(mesh: PolyMesh, faces: np.ndarray) -> list[np.ndarray]:
    """Connected components (across shared edges) of the faces ``faces``, largest first."""
    faces = np.asarray(faces, dtype=np.int64)
    if not len(faces):
        return []
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    sel = np.zeros(mesh.n_faces, dtype=bool)
    sel[faces] = True
    tw = mesh.twin
    h = np.flatnonzero(tw >= 0)
    a, b = mesh.corner_face[h], mesh.corner_face[tw[h]]
    keep = sel[a] & sel[b]
    idx = np.full(mesh.n_faces, -1)
    idx[faces] = np.arange(len(faces))
    n = len(faces)
    g = coo_matrix((np.ones(int(keep.sum())), (idx[a[keep]], idx[b[keep]])), shape=(n, n))
    k, lab = connected_components(g, directed=False)
    comps = [faces[lab == i] for i in range(k)]
    return sorted(comps, key=len, reverse=True)


def describe_regions(
    mesh: PolyMesh, faces: np.ndarray, *, limit: int = 3, ids: int = 8
) -> tuple[list[dict], str]:
    """The regions of ``faces`` (user-frame ``mesh``) as JSON-friendly dicts (``faces``, ``n_faces``,
    ``centroid``) and one line naming the largest ``limit`` of them."""
    comps = regions(mesh, faces)
    C = mesh.face_centroids
    out = [
        {
            "n_faces": int(len(c)),
            "faces": [int(f) for f in np.sort(c)],
            "centroid": [float(v) for v in C[c].mean(axis=0)],
        }
        for c in comps
    ]
    parts = []
    for r in out[:limit]:
        shown = ", ".join(str(f) for f in r["faces"][:ids]) + (
            ", ..." if r["n_faces"] > ids else ""
        )
        parts.append(
            f"{r['n_faces']} face{'s' if r['n_faces'] > 1 else ''} around "
            f"({', '.join(f'{v:.4g}' for v in r['centroid'])}) [faces {shown}]"
        )
    more = f"; {len(out) - limit} more regions" if len(out) > limit else ""
    return out, "; ".join(parts) + more

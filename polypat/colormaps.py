"""Colour maps of per-face quantities: the fixed heat map and palette, and each face's colour.

The renderer (:mod:`polypat.render`, which re-exports these), the viewer and the panel formats
(Rhino .3dm, glTF) colour panels with the same tables, so a panel file shows what a picture
shows. Heat maps show per-face values (planarity, closeness, your own); palettes show categories
(tile types, strips, symmetry classes). The tables are fixed, so output is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import provenance
from .errors import PolypatError
from .mesh import PolyMesh
from .planes import planarity

__all__ = [
    "COLOR_MODES",
    "PLANARITY_TOLERANCE",
    "ColorScale",
    "heat_colors",
    "category_colors",
    "face_colors",
    "short_number",
]

#: the ``color=`` choices
COLOR_MODES = ("planarity", "closeness", "tile-type", "strips", "symmetry", "none")

#: the paper's acceptance threshold for planarity (max PCA-plane distance / mean edge)
PLANARITY_TOLERANCE = 1e-2

# Perceptually ordered sequential map (samples of matplotlib's "viridis", CC0), low -> high.
_HEAT = np.array(
    [
        [68, 1, 84],
        [72, 36, 117],
        [65, 68, 135],
        [53, 95, 141],
        [42, 120, 142],
        [33, 145, 140],
        [34, 168, 132],
        [68, 191, 112],
        [122, 209, 81],
        [189, 223, 38],
        [253, 231, 37],
    ],
    dtype=np.float64,
)

# Categorical palette (Okabe-Ito first, then Tableau-like tints), for tile types, strips, ...
_CATEGORIES = np.array(
    [
        [230, 159, 0],
        [86, 180, 233],
        [0, 158, 115],
        [240, 228, 66],
        [0, 114, 178],
        [213, 94, 0],
        [204, 121, 167],
        [148, 103, 189],
        [140, 86, 75],
        [188, 189, 34],
        [23, 190, 207],
        [255, 152, 150],
        [174, 199, 232],
        [152, 223, 138],
        [197, 176, 213],
        [196, 156, 148],
    ],
    dtype=np.uint8,
)
_NEUTRAL = np.array([178, 180, 186], dtype=np.uint8)


def heat_colors(values, vmin: float, vmax: float) -> np.ndarray:
    """Map values linearly onto the fixed sequential colour map.

    Parameters
    ----------
    values : array_like of float
    vmin, vmax : float
        The values shown as the first and last colour; outside values are clipped.
        Non-finite values get a neutral grey.

    Returns
    -------
    (n, 3) uint8
    """
    v = np.asarray(values, dtype=np.float64)
    span = vmax - vmin
    t = np.zeros_like(v) if span <= 0 else (v - vmin) / span
    t = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0) * (len(_HEAT) - 1)
    i = np.minimum(np.floor(t).astype(np.int64), len(_HEAT) - 2)
    w = (t - i)[..., None]
    rgb = _HEAT[i] * (1 - w) + _HEAT[i + 1] * w
    out = np.rint(rgb).astype(np.uint8)
    out[~np.isfinite(v)] = _NEUTRAL
    return out


def category_colors(codes) -> np.ndarray:
    """Colours of integer category codes (``code % palette size``); negative codes are grey."""
    c = np.asarray(codes, dtype=np.int64)
    out = _CATEGORIES[np.mod(c, len(_CATEGORIES))]
    out[c < 0] = _NEUTRAL
    return out


@dataclass(frozen=True)
class ColorScale:
    """What the colour bar or legend of a picture shows.

    Attributes
    ----------
    label : str
        Quantity name ("planarity", "tile type", ...).
    vmin, vmax : float or None
        Range of a continuous heat map (None for categories).
    categories : tuple of (str, (r, g, b))
        Legend entries of a categorical colouring.
    merit : str
        The figure of merit written into the picture ("max planarity 3.2e-04").
    """

    label: str
    vmin: float | None = None
    vmax: float | None = None
    categories: tuple = ()
    merit: str = ""


def short_number(x: float) -> str:
    """``x`` in at most three significant digits, as the colour bars and figures of merit show it."""
    if x == 0:
        return "0"
    if 1e-2 <= abs(x) < 1e3:
        return f"{x:.3g}"
    return f"{x:.1e}"


def _face_max(mesh: PolyMesh, vertex_values) -> np.ndarray:
    """Each face's largest value of its vertices' (0 for a face without corners)."""
    d = np.asarray(vertex_values, dtype=np.float64)
    out = np.zeros(mesh.n_faces)
    np.maximum.at(out, mesh.corner_face, d[mesh.face_indices])
    return out


def _categorical(mesh: PolyMesh, key: str, label: str):
    """Category codes (-1: no tag), their labels and the legend title of the face attribute ``key``."""
    raw = mesh.face_data.get(key)
    if raw is None:
        if key == provenance.TILE_TYPE:
            # no provenance tags: fall back to the face degree, the visible tile type
            deg = mesh.face_counts
            names, codes = np.unique(deg, return_inverse=True)
            labels = [provenance.POLYGON_NAMES.get(int(d), f"{int(d)}-gon") for d in names]
            return codes, labels, "tile type (face degree)"
        return np.full(mesh.n_faces, -1), [], f"{label} (none)"
    raw = np.asarray(raw)
    if raw.dtype.kind in "iub":
        vals = raw.astype(np.int64)
        uniq = np.unique(vals[vals >= 0])
        codes = np.full(len(vals), -1, dtype=np.int64)
        codes[vals >= 0] = np.searchsorted(uniq, vals[vals >= 0])
        return codes, [str(int(u)) for u in uniq], label
    text = raw.astype(str)
    tagged = text != ""  # "" = no tag (e.g. a face that is no symmetry center): grey
    names, inv = np.unique(text[tagged], return_inverse=True)
    codes = np.full(len(text), -1, dtype=np.int64)
    codes[tagged] = inv
    return codes, [str(n) for n in names], label


def face_colors(
    mesh: PolyMesh,
    color: str = "planarity",
    *,
    closeness=None,
    values=None,
    vmin: float | None = None,
    vmax: float | None = None,
) -> tuple[np.ndarray, ColorScale]:
    """Per-face colours and what their colour bar shows.

    Parameters
    ----------
    mesh : PolyMesh
    color : str
        One of :data:`COLOR_MODES`. Ignored when ``values`` is given.
    closeness : array_like, shape (n_vertices,), optional
        Each vertex's closeness (distance to the reference surface / mean edge length,
        :func:`polypat.metrics.compute`), needed for ``color='closeness'``: a face shows the
        largest of its vertices' values.
    values : array_like, shape (n_faces,), optional
        Your own per-face values, shown as a heat map.
    vmin, vmax : float, optional
        Heat map range. Default: 0 to the largest value; for planarity at least
        the paper's tolerance 1e-2 (so a planar mesh reads as "all low").

    Returns
    -------
    colors : (n_faces, 3) uint8
    scale : ColorScale
    """
    m = mesh.n_faces
    if values is not None:
        vals = np.asarray(values, dtype=np.float64).ravel()
        if vals.shape != (m,):
            raise PolypatError(f"values must have one entry per face ({m}), got {vals.size}")
        label, floor = "value", None
    elif color in ("planarity", "closeness"):
        if color == "closeness" and closeness is None:
            raise PolypatError("color='closeness' needs the vertices' closeness (closeness=...)")
        vals = planarity(mesh) if color == "planarity" else _face_max(mesh, closeness)
        label, floor = color, (PLANARITY_TOLERANCE if color == "planarity" else None)
    elif color in ("tile-type", "strips", "symmetry"):
        key = {
            "tile-type": provenance.TILE_TYPE,
            "strips": provenance.STRIP,
            "symmetry": provenance.SYMMETRY,
        }[color]
        codes, labels, label = _categorical(mesh, key, color.replace("-", " "))
        cats = tuple(
            (lab, tuple(int(c) for c in category_colors([i])[0])) for i, lab in enumerate(labels)
        )
        noun = {"tile-type": "tile type", "strips": "strip", "symmetry": "symmetry class"}[color]
        n = len(labels)
        merit = (
            f"{n} {noun}{'' if n == 1 else ('es' if noun.endswith('s') else 's')}"
            if labels
            else f"no {noun} tags"
        )
        return category_colors(codes), ColorScale(label=label, categories=cats, merit=merit)
    elif color == "none":
        return np.tile(_NEUTRAL, (m, 1)), ColorScale(label="")
    else:
        raise PolypatError(f"unknown color {color!r}; choose one of {', '.join(COLOR_MODES)}")
    finite = vals[np.isfinite(vals)]
    top = float(finite.max()) if finite.size else 0.0
    lo = 0.0 if vmin is None else float(vmin)
    hi = top if vmax is None else float(vmax)
    if vmax is None and floor is not None:
        hi = max(hi, floor)
    if hi <= lo:
        hi = lo + 1.0
    merit = f"max {label} {short_number(top)}"
    return heat_colors(vals, lo, hi), ColorScale(label=label, vmin=lo, vmax=hi, merit=merit)

"""A small built-in renderer: Embree rays, numpy shading, PNG via Pillow.

:func:`render` draws a polygon mesh as flat-shaded panels with their edges,
coloured by a per-face quantity (a planarity or closeness heat map, tile type,
strip, symmetry class, or values you pass), with a colour bar / legend and the
figure of merit written into the picture. It is meant for looking at results,
reports, batch thumbnails and image regression tests.

How it works
------------
* Orthographic camera along a fixed view direction, fitted to the mesh's
  projected bounding box.
* Primary rays through every (super-sampled) pixel and shadow rays towards the
  key light, both cast by Embree (``embreex``) on the ear triangulation
  (:meth:`PolyMesh.triangulate`), so non-convex panels cover only their own area.
* Two-sided shading with the polygon's (Newell) normal, so each planar panel is
  uniformly lit: ambient + Lambert key light close to the view direction (shadowed
  to 45 %) + a sky/ground hemisphere term. Light darkens the panel colour and lifts
  dark colours towards white a little, so the form reads in every colour mode,
  also where the heat map is all its darkest colour (a planar result).
* Header (title, figure of merit) above the mesh and the legend / colour bar at its
  right are measured with the font: they shrink, then get cut with "...", to fit.
* Panel edges: wherever neighbouring samples see different polygons (or the
  background) -- exactly the polygon boundaries, never triangulation diagonals.
* Colour maps are fixed tables (:mod:`polypat.colormaps`), so output is deterministic:
  the same input gives the same PNG bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from . import colormaps
from .colormaps import _NEUTRAL  # noqa: F401  (re-exported: the grey of untagged faces)
from .colormaps import COLOR_MODES, PLANARITY_TOLERANCE, ColorScale, category_colors, heat_colors
from .colormaps import short_number as _fmt
from .errors import PolypatError
from .io import load_reference
from .io.atomic import atomic_path
from .mesh import PolyMesh
from .metrics import compute

__all__ = [
    "render",
    "face_colors",
    "heat_colors",
    "category_colors",
    "ColorScale",
    "project",
    "COLOR_MODES",
    "VIEWS",
    "PLANARITY_TOLERANCE",
]

#: view name -> (direction from the scene towards the camera, screen "up")
VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "iso": ((1.0, -1.0, 0.9), (0.0, 0.0, 1.0)),
    "top": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "front": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "side": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}

_BACKGROUND = np.array([250, 250, 250], dtype=np.float64)
_EDGE = np.array([35, 35, 40], dtype=np.float64)
_TEXT = (20, 20, 20)
_LUMA = np.array([0.299, 0.587, 0.114])
_MIN_FONT_PX = 8  # texts shrink down to this size to fit, then get cut with "..."

# Lighting: light = ambient + diffuse * key (Lambert, times _SHADOW where the key light is
# blocked) + hemisphere * sky (1 facing world up, 0 facing down); it lies in 0.15 .. 1.
_AMBIENT, _DIFFUSE, _HEMI, _SHADOW = 0.15, 0.6, 0.25, 0.45
_KEY_UP, _KEY_LEFT = 0.45, 0.35  # key light offset from the view direction
# Light -> colour: base * (_DARK + (1 - _DARK) * light) + (255 - base) * tint, with
# tint = _TINT * (1 - luminance(base) / 255) * light^1.5. The tint towards white lifts dark
# colours (a multiplicative shade alone turns the dark purple end of the heat map black)
# and leaves bright ones saturated; both terms keep the hue.
_DARK, _TINT = 0.4, 0.45


# --------------------------------------------------------------------------- colours
# the colour maps live in polypat.colormaps (the panel formats below polypat.io use them too)
def _closeness(mesh: PolyMesh, reference) -> np.ndarray:
    """Per-vertex closeness: distance to the reference surface / mean edge length
    (:func:`polypat.metrics.compute`)."""
    if isinstance(reference, (str, Path)):
        reference = load_reference(reference)
    return np.asarray(compute(mesh, reference=reference).closeness, dtype=np.float64)


def face_colors(
    mesh: PolyMesh,
    color: str = "planarity",
    *,
    reference=None,
    values=None,
    vmin: float | None = None,
    vmax: float | None = None,
) -> tuple[np.ndarray, ColorScale]:
    """Per-face colours of a picture and what its colour bar shows.

    As :func:`polypat.colormaps.face_colors` (``color``, ``values``, ``vmin``, ``vmax``), except
    that ``color='closeness'`` takes the ``reference`` surface (a ReferenceSurface, PolyMesh or
    path) and measures the vertices' closeness to it here (:func:`polypat.metrics.compute`).

    Returns
    -------
    colors : (n_faces, 3) uint8
    scale : ColorScale
    """
    closeness = None
    if values is None and color == "closeness":
        if reference is None:
            raise PolypatError("color='closeness' needs a reference surface (reference=...)")
        closeness = _closeness(mesh, reference)
    return colormaps.face_colors(
        mesh, color, closeness=closeness, values=values, vmin=vmin, vmax=vmax
    )


def _shade(base: np.ndarray, light: np.ndarray) -> np.ndarray:
    """Shaded float colours of base colours ``(k, 3)`` under per-sample ``light`` ``(k,)``."""
    L = light[:, None]
    dark = 1.0 - (base @ _LUMA)[:, None] / 255.0
    return base * (_DARK + (1.0 - _DARK) * L) + (255.0 - base) * (_TINT * dark * L**1.5)


# --------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class _Camera:
    center: np.ndarray
    back: np.ndarray
    right: np.ndarray
    up: np.ndarray
    scale: float  # world units per sample
    width: int
    height: int


def _camera(mesh: PolyMesh, view: str, width: int, height: int) -> _Camera:
    """Orthographic camera along ``view`` fitting the mesh into width x height samples."""
    if view not in VIEWS:
        raise PolypatError(f"unknown view {view!r}; choose one of {', '.join(VIEWS)}")
    back, up = (np.asarray(a, dtype=np.float64) for a in VIEWS[view])
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    V = mesh.vertices
    fin = V[np.all(np.isfinite(V), axis=1)]
    center = 0.5 * (fin.min(axis=0) + fin.max(axis=0)) if len(fin) else np.zeros(3)
    X = fin - center
    half_w = max(float(np.abs(X @ right).max(initial=0.0)), 1e-12)
    half_h = max(float(np.abs(X @ up).max(initial=0.0)), 1e-12)
    scale = max(half_w / width, half_h / height) * 2.0 * 1.06  # 3 % margin on each side
    return _Camera(center, back, right, up, scale, width, height)


#: the ``up=`` choices: the axis that points up in the mesh's coordinates
UP_AXES = ("z", "y")


def _z_up(points, up: str) -> np.ndarray:
    """``points`` in Z-up coordinates: a Y-up mesh (x, y, z) is seen as (x, -z, y)."""
    P = np.asarray(points, dtype=np.float64)
    if up == "z":
        return P
    if up == "y":
        return np.stack([P[..., 0], -P[..., 2], P[..., 1]], axis=-1)
    raise PolypatError(f"unknown up axis {up!r}; choose one of {', '.join(UP_AXES)}")


def project(
    mesh: PolyMesh, points, *, view: str = "iso", viewport: Sequence[int], up: str = "z"
) -> np.ndarray:
    """Pixel coordinates (x right, y down, pixel centres at .5) of world ``points`` in the
    mesh viewport of a :func:`render` (``image.info["polypat:viewport"]`` gives its
    offset and size; ``up`` as given to it)."""
    w, h = (int(v) for v in viewport)
    mesh = mesh if up == "z" else mesh.with_vertices(_z_up(mesh.vertices, up))
    cam = _camera(mesh, view, w, h)
    X = _z_up(points, up) - cam.center
    return np.stack([X @ cam.right / cam.scale + w / 2, h / 2 - X @ cam.up / cam.scale], axis=-1)


def _trace(mesh: PolyMesh, view: str, width: int, height: int):
    """Cast primary + shadow rays; return per-sample polygon id (-1: background) and shade."""
    from embreex import rtcore_scene as rtcs  # lazy: embreex: start-up cost
    from embreex.mesh_construction import TriangleMesh  # lazy: embreex: start-up cost

    cam = _camera(mesh, view, width, height)
    back, right, up = cam.back, cam.right, cam.up
    # Embree works in float32: trace in the camera's frame (origin at the mesh's center), so a
    # mesh far from the world origin (georeferenced, x ~ 5e5, y ~ 5e6) keeps its digits
    V = mesh.vertices - cam.center
    tris, tface = mesh.triangulate(method="ear")  # non-convex panels stay inside
    face_id = np.full((height, width), -1, dtype=np.int64)
    shade = np.zeros((height, width))
    if len(tris) == 0 or not np.all(np.isfinite(V)):
        return face_id, shade
    px = (np.arange(width) + 0.5 - width / 2) * cam.scale
    py = (height / 2 - np.arange(height) - 0.5) * cam.scale
    gx, gy = np.meshgrid(px, py)
    sz = V @ back
    depth = float(sz.max()) + 1.0 + float(np.ptp(sz))
    origins = (gx[..., None] * right + gy[..., None] * up + depth * back).reshape(-1, 3)
    dirs = np.broadcast_to(-back, origins.shape)

    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, V.astype(np.float32), tris.astype(np.int32))
    hit = scene.run(
        origins.astype(np.float32), np.ascontiguousarray(dirs, dtype=np.float32), output=1
    )
    prim = hit["primID"].astype(np.int64)
    ok = prim >= 0
    fid = np.full(len(prim), -1, dtype=np.int64)
    fid[ok] = tface[prim[ok]]

    # two-sided Lambert with the polygon normal: a key light near the camera (a little from
    # the upper left, so neighbouring panels differ) plus a sky/ground hemisphere term
    light = back + _KEY_UP * up - _KEY_LEFT * right
    light /= np.linalg.norm(light)
    n = mesh.face_normals[fid[ok]]
    flip = (n @ back) < 0
    n[flip] *= -1.0
    lam = np.clip(n @ light, 0.0, None)
    sky = 0.5 * (1.0 + n[:, 2])  # world Z is up

    # shadow rays from the hit points towards the light; a panel never shadows itself (a
    # slightly non-planar polygon's triangles would otherwise darken each other)
    t = hit["tfar"][ok].astype(np.float64)
    pts = origins[ok] - back * t[:, None]
    eps = 1e-4 * max(float(np.ptp(V, axis=0).max()), 1e-12)
    lit = lam > 0
    occluded = np.zeros(len(lam), dtype=bool)
    if lit.any():
        o = (pts[lit] + n[lit] * eps + light * eps).astype(np.float32)
        d = np.broadcast_to(light, o.shape).astype(np.float32)
        sprim = scene.run(o, np.ascontiguousarray(d), output=1)["primID"].astype(np.int64)
        blocked = sprim >= 0
        occluded[np.flatnonzero(lit)[blocked]] = tface[sprim[blocked]] != fid[ok][lit][blocked]
    key = lam * np.where(occluded, _SHADOW, 1.0)
    s = _AMBIENT + _DIFFUSE * key + _HEMI * sky
    face_id.reshape(-1)[:] = fid
    shade.reshape(-1)[ok] = s
    return face_id, shade


def _edges(face_id: np.ndarray, width: int) -> np.ndarray:
    """Samples within ``width`` samples of a polygon boundary (a change of polygon id)."""
    e = np.zeros(face_id.shape, dtype=bool)
    for axis in (0, 1):
        d = np.diff(face_id, axis=axis) != 0
        sl_lo = [slice(None)] * 2
        sl_hi = [slice(None)] * 2
        sl_lo[axis] = slice(0, -1)
        sl_hi[axis] = slice(1, None)
        e[tuple(sl_lo)] |= d
        e[tuple(sl_hi)] |= d
    for _ in range(max(width - 1, 0)):
        g = e.copy()
        g[1:] |= e[:-1]
        g[:-1] |= e[1:]
        g[:, 1:] |= e[:, :-1]
        g[:, :-1] |= e[:, 1:]
        e = g
    # only edges on the mesh or its silhouette, not the background itself
    return e & ((face_id >= 0) | _dilate(face_id >= 0))


def _dilate(mask: np.ndarray) -> np.ndarray:
    g = mask.copy()
    g[1:] |= mask[:-1]
    g[:-1] |= mask[1:]
    g[:, 1:] |= mask[:, :-1]
    g[:, :-1] |= mask[:, 1:]
    return g


# --------------------------------------------------------------------------- text
def _font(px: int):
    from PIL import ImageFont  # lazy: pillow: start-up cost

    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def _width(font, text: str) -> float:
    return (
        float(font.getlength(text)) if hasattr(font, "getlength") else float(font.getbbox(text)[2])
    )


def _ellipsize(font, text: str, width: float) -> str:
    """``text`` cut (with "...") to at most ``width`` pixels in ``font``."""
    if _width(font, text) <= width:
        return text
    lo, hi = 0, len(text)
    while lo < hi:  # the longest prefix that fits with the dots
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if _width(font, text[:mid].rstrip() + "...") <= width else (lo, mid - 1)
    return text[:lo].rstrip() + "..." if lo else ""


def _fit_font(need, px: int, width: float):
    """The largest font size <= ``px`` (down to :data:`_MIN_FONT_PX`) at which
    ``need(font, size)`` pixels are at most ``width``; returns ``(size, font, need)``."""
    while True:
        font = _font(px)
        w = need(font, px)
        if w <= width or px <= _MIN_FONT_PX:
            return px, font, w
        px -= 1


@dataclass(frozen=True)
class _Layout:
    """Where the header, the mesh viewport and the legend panel go (all in pixels)."""

    header: str
    header_font: object
    header_h: int
    legend_font: object
    legend_px: int
    panel_w: int
    pad: int


def _legend_texts(scale: ColorScale) -> tuple[list[str], float]:
    """Texts of the legend and the width of what precedes them (bar, ticks / swatch), in
    font-size units."""
    if scale.vmin is not None and scale.vmax is not None:
        ticks = [_fmt(scale.vmax - f * (scale.vmax - scale.vmin)) for f in (0.0, 0.5, 1.0)]
        return ticks, 1.0 + 0.6
    return [lab for lab, _ in scale.categories] + [f"+{len(scale.categories)} more"], 1.0 + 0.4


def _layout(W: int, H: int, scale: ColorScale, title: str | None, legend: bool) -> _Layout:
    """Measure the texts with the font: the header fits the image width (smaller font, then
    cut with "..."), and the legend panel is as wide as its widest entry (up to 40 % of
    the image; beyond that the font shrinks, then entries are cut)."""
    px = int(np.clip(round(H / 32), 10, 28))
    pad = max(2, px // 3)
    header = " - ".join(t for t in (title, scale.merit) if t) if legend else ""
    _, header_font, _ = _fit_font(lambda font, _px: _width(font, header), px, W - 2 * pad)
    header = _ellipsize(header_font, header, W - 2 * pad)
    header_h = (2 * pad + header_font.getbbox("Ag")[3]) if header else 0
    show_panel = legend and (scale.vmin is not None or bool(scale.categories))
    if not show_panel:
        return _Layout(header, header_font, header_h, _font(px), px, 0, pad)
    texts, lead = _legend_texts(scale)
    room = 0.4 * W - 3 * pad

    def need(font, size):  # entries after the bar / swatch, and the label above them
        return max(
            lead * size + pad + max(_width(font, t) for t in texts), _width(font, scale.label)
        )

    legend_px, font, need_w = _fit_font(need, px, room)
    panel_w = int(np.ceil(min(need_w, room))) + 3 * pad
    return _Layout(header, header_font, header_h, font, legend_px, panel_w, pad)


def _draw_overlay(img, scale: ColorScale, lay: _Layout) -> None:
    from PIL import Image, ImageDraw  # lazy: pillow: start-up cost

    draw = ImageDraw.Draw(img)
    W, H = img.size
    pad = lay.pad
    if lay.header:
        draw.text((pad, pad), lay.header, fill=_TEXT, font=lay.header_font)
    if not lay.panel_w:
        return
    font, fpx = lay.legend_font, lay.legend_px
    x0, y0, x1, y1 = W - lay.panel_w + 2 * pad, lay.header_h + pad, W - pad, H - pad
    room = x1 - x0

    def mid_y(text: str, y: float) -> float:  # top coordinate that centres text on y
        b = font.getbbox(text)
        return y - 0.5 * (b[1] + b[3])

    draw.text((x0, y0), _ellipsize(font, scale.label, room), fill=_TEXT, font=font)
    top = y0 + font.getbbox("Ag")[3] + 2 * pad
    if scale.vmin is not None and scale.vmax is not None:
        bar_w = max(6, fpx)
        bot = y1 - fpx // 2
        n = max(bot - top, 2)
        ramp = heat_colors(np.linspace(scale.vmax, scale.vmin, n), scale.vmin, scale.vmax)
        img.paste(Image.fromarray(np.repeat(ramp[:, None, :], bar_w, axis=1), "RGB"), (x0, top))
        draw.rectangle([x0 - 1, top - 1, x0 + bar_w, top + n], outline=_TEXT)
        tick = max(2, int(0.6 * fpx) - pad)
        tx = x0 + bar_w + tick + pad
        for frac in (0.0, 0.5, 1.0):
            v = scale.vmax - frac * (scale.vmax - scale.vmin)
            y = top + int(round(frac * (n - 1)))
            draw.line([x0 + bar_w, y, x0 + bar_w + tick, y], fill=_TEXT)
            lab = _ellipsize(font, _fmt(v), x1 - tx)
            draw.text((tx, mid_y(lab, y)), lab, fill=_TEXT, font=font)
        return
    step = fpx + pad
    cats = scale.categories
    max_rows = max((y1 - top) // step, 1)
    shown = cats if len(cats) <= max_rows else cats[: max_rows - 1]
    tx = x0 + int(round(0.4 * fpx)) + fpx
    y = top
    for lab, rgb in shown:
        draw.rectangle([x0, y, x0 + fpx - 1, y + fpx - 1], fill=rgb, outline=_TEXT)
        text = _ellipsize(font, lab, x1 - tx)
        draw.text((tx, mid_y(text, y + fpx / 2)), text, fill=_TEXT, font=font)
        y += step
    if len(shown) < len(cats):
        more = _ellipsize(font, f"+{len(cats) - len(shown)} more", room)
        draw.text((x0, mid_y(more, y + fpx / 2)), more, fill=_TEXT, font=font)


# --------------------------------------------------------------------------- entry point
def render(
    mesh: PolyMesh,
    path=None,
    *,
    color: str = "planarity",
    view: str = "iso",
    size: Sequence[int] = (800, 600),
    reference=None,
    values=None,
    title: str | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    shading: str = "lambert",
    edges: bool = True,
    supersample: int = 2,
    legend: bool = True,
    up: str = "z",
):
    """Render a mesh to an image (and optionally a PNG file).

    Parameters
    ----------
    mesh : PolyMesh
    path : str or os.PathLike, optional
        Write a PNG here (atomically). None: only return the image.
    color : str
        ``'planarity'`` (paper's measure: max vertex distance to the face's PCA
        plane / mean edge length), ``'closeness'`` (needs ``reference``),
        ``'tile-type'`` (face_data ``polypat:tile_type``, else face degree),
        ``'strips'`` (``polypat:strip``), ``'symmetry'`` (``polypat:symmetry``)
        or ``'none'``.
    view : str
        ``'iso'``, ``'top'``, ``'front'`` or ``'side'``, about the ``up`` axis.
    up : {'z', 'y'}
        Which axis of the mesh's coordinates points up (default Z, polypat's convention: Y-up USD
        stages and glTF files are turned to Z-up when read; OBJ, PLY, OFF and STL carry no up
        axis, so a Y-up model from those renders on its side without ``up='y'``).
    size : (int, int)
        Width and height in pixels.
    reference : optional
        Reference surface for closeness.
    values : array_like, optional
        Per-face values to show instead of ``color``.
    title : str, optional
        Written at the top left, before the figure of merit.
    vmin, vmax : float, optional
        Heat map range (see :func:`face_colors`).
    shading : str
        ``'lambert'`` (key light + sky/ground hemisphere + subtle shadows) or ``'flat'``
        (pure face colours; for checking colours exactly).
    edges : bool
        Draw the polygon edges.
    supersample : int
        Samples per pixel along each axis (anti-aliasing); 1 is fastest.
    legend : bool
        Draw the colour bar / legend and the header text.

    Returns
    -------
    PIL.Image.Image
        RGB image of the given size. Same input -> same pixels and same PNG bytes.
        ``image.info["polypat:scale"]`` is the :class:`ColorScale` shown (range, merit),
        ``image.info["polypat:viewport"]`` the mesh area ``(x, y, width, height)``
        (see :func:`project`).
    """
    from PIL import Image  # lazy: pillow: start-up cost

    if not isinstance(mesh, PolyMesh):
        raise PolypatError(f"render() needs a PolyMesh, got {type(mesh).__name__}")
    try:
        W, H = (int(s) for s in size)
    except (TypeError, ValueError):
        raise PolypatError(f"size must be (width, height), got {size!r}") from None
    if W < 16 or H < 16 or W > 8192 or H > 8192:
        raise PolypatError(f"image size must be between 16 and 8192 pixels per side, got {W}x{H}")
    if shading not in ("lambert", "flat"):
        raise PolypatError(f"unknown shading {shading!r}; choose lambert or flat")
    ss = max(1, int(supersample))
    seen = mesh if up == "z" else mesh.with_vertices(_z_up(mesh.vertices, up))  # (checks ``up``)
    colors, scale = face_colors(
        mesh, color, reference=reference, values=values, vmin=vmin, vmax=vmax
    )

    lay = _layout(W, H, scale, title, legend)
    header_h = lay.header_h
    vw, vh = W - lay.panel_w, H - header_h
    fid, shade = _trace(seen, view, vw * ss, vh * ss)

    hit = fid >= 0
    rgb = np.broadcast_to(_BACKGROUND, fid.shape + (3,)).copy()
    base = colors[fid[hit]].astype(np.float64)
    rgb[hit] = base if shading == "flat" else _shade(base, shade[hit])
    if edges:
        # lines 2 px wide from 500 px up, 1 px in thumbnails (dense meshes stay readable)
        e = _edges(fid, max(1, round(ss * min(vw, vh) / 500)))
        rgb[e] = _EDGE
    if ss > 1:
        rgb = rgb.reshape(vh, ss, vw, ss, 3).mean(axis=(1, 3))
    view_img = np.rint(rgb).clip(0, 255).astype(np.uint8)

    canvas = np.broadcast_to(_BACKGROUND.astype(np.uint8), (H, W, 3)).copy()
    canvas[header_h:, :vw] = view_img
    img = Image.fromarray(canvas, "RGB")
    if legend:
        _draw_overlay(img, scale, lay)
    img.info["polypat:scale"] = scale
    img.info["polypat:viewport"] = (0, header_h, vw, vh)
    if path is not None:
        p = Path(path)
        if not p.parent.exists():
            raise PolypatError("the folder does not exist", path=p)
        with atomic_path(p, suffix=".png") as tmp:
            img.save(tmp, format="PNG", optimize=False, compress_level=6)
    return img

"""A picture like the paper's Figs. 8 and 12: top view of the deformed tiling + lifted view.

Drawn with Pillow polygons (painter's algorithm for the lifted view) rather than
:func:`polypat.render.render`: the deformed tiles are non-convex on hyperbolic
paraboloids, and the renderer's fan triangulation would paint outside them.
Colours are the renderer's tile-type palette.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import PolypatError
from ..io.atomic import atomic_path
from ..render import face_colors
from .deformation import Deformation

__all__ = ["figure"]

_BG = (250, 250, 250)
_EDGE = (40, 40, 40)


def _project(X: np.ndarray, view: str) -> tuple[np.ndarray, np.ndarray]:
    """Screen xy (up = +y) and depth (larger = nearer the camera)."""
    if view == "top":
        return X[:, :2].copy(), X[:, 2].copy()
    d = np.array([1.0, -1.0, 0.9])
    d /= np.linalg.norm(d)
    right = np.cross([0.0, 0.0, 1.0], d)
    right /= np.linalg.norm(right)
    up = np.cross(d, right)
    return np.stack([X @ right, X @ up], 1), X @ d


def _panel(mesh, colors, view: str, size, title: str, light=True):
    from PIL import Image, ImageDraw  # lazy: pillow: start-up cost

    W, H = size
    img = Image.new("RGB", (W, H), _BG)
    draw = ImageDraw.Draw(img)
    S, depth = _project(mesh.vertices, view)
    top = 28
    lo, hi = S.min(0), S.max(0)
    span = np.maximum(hi - lo, 1e-12)
    s = 0.92 * min((W - 8) / span[0], (H - top - 8) / span[1])
    off = np.array([W / 2, (H + top) / 2]) - s * (lo + hi) / 2
    px = np.column_stack([off[0] + s * S[:, 0], off[1] + s * (lo[1] + hi[1] - S[:, 1]) * 1.0])
    px[:, 1] = (H + top) / 2 - s * (S[:, 1] - (lo[1] + hi[1]) / 2)
    shade = np.ones(mesh.n_faces)
    if light:
        n = mesh.face_normals
        ld = np.array([0.3, -0.5, 1.0])
        ld /= np.linalg.norm(ld)
        shade = 0.45 + 0.55 * np.abs(n @ ld)
    fdepth = np.zeros(mesh.n_faces)
    np.add.at(fdepth, mesh.corner_face, depth[mesh.face_indices])
    fdepth /= np.maximum(mesh.face_counts, 1)
    for f in np.argsort(fdepth, kind="stable"):
        pts = [tuple(p) for p in px[mesh.face(f)]]
        col = tuple(int(c) for c in np.clip(np.asarray(colors[f], float) * shade[f], 0, 255))
        draw.polygon(pts, fill=col, outline=_EDGE)
    draw.text((6, 6), title, fill=(0, 0, 0))
    return img


def figure(result: Deformation, path=None, *, size=(1200, 560), display_height: float = 0.3):
    """Two panels: the deformed planar tiling from above and the lifted pattern in an
    iso view. For display only, the lifted heights are rescaled so that the patch
    is ``display_height`` times as high as it is wide (the tiling depends only on
    k1 : k2; the written meshes keep the true heights).

    Returns
    -------
    PIL.Image.Image
    """
    from PIL import Image  # lazy: pillow: start-up cost

    W, H = (int(v) for v in size)
    colors, _ = face_colors(result.mesh, "tile-type")
    par = result.paraboloid
    state = "consistent" if result.consistent else "NOT consistent"
    if getattr(result, "strip_direction", None) is None:  # an exact periodic lift (no strips)
        title = f"exact periodic lift (top view), {state}"
    else:
        ang = np.degrees(np.arctan2(result.strip_direction[1], result.strip_direction[0])) % 180
        title = f"deformed tiling (top view), strips at {ang:.0f} deg, {state}"
    left = _panel(result.mesh, colors, "top", (W // 2, H), title, light=False)
    L = result.lifted
    V = L.vertices.copy()
    span = float(np.ptp(V[:, :2], axis=0).max()) or 1.0
    zr = float(np.ptp(V[:, 2])) or 1.0
    V[:, 2] *= display_height * span / zr
    pl = result.info.get("max_lifted_planarity", float("nan"))
    right = _panel(
        L.with_vertices(V),
        colors,
        "iso",
        (W - W // 2, H),
        f"lifted: {par.kind} k=({par.k1:g}, {par.k2:g}), max planarity {pl:.1e} (z scaled)",
    )
    img = Image.new("RGB", (W, H), _BG)
    img.paste(left, (0, 0))
    img.paste(right, (W // 2, 0))
    if path is not None:
        p = Path(path)
        if not p.parent.exists():
            raise PolypatError("the folder does not exist", path=p)
        with atomic_path(p, suffix=".png") as tmp:
            img.save(tmp, format="PNG")
    return img

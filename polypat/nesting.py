"""Nesting flat panels onto sheets.

Two methods, both in display units, every panel turned so that its minimum-area bounding
rectangle is axis-aligned:

``rect``
    bounding-rectangle packing with rectpack (MaxRects, best short side fit, 90-degree turns),
    panels by decreasing area, one sheet after the other.
``shape``
    true-shape shelves: panels by decreasing height go into the first shelf of any sheet with room
    at its right end (first fit, so later, smaller panels fill the shelves and sheets the larger
    ones left), each slid left until its outline touches its neighbours' (the exact horizontal
    contact distance between the polygons), turned by 180 degrees where that slides it further
    (triangles and trapezoids interlock); a new shelf goes on the first sheet with room below its
    last one.

``auto`` runs both and keeps the one with fewer sheets (on a tie, the shorter last sheet's used
height... the less material: the smaller used area of the last sheet). The cut paths keep ``gap``
from each other and from the sheet's edge: each is offset by half the gap (shapely, mitred
corners) before packing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .errors import ConfigError

__all__ = ["Placement", "Sheet", "nest", "METHODS"]

METHODS = ("auto", "rect", "shape")


@dataclass
class Placement:
    """One panel on a sheet: ``sheet_point = R(angle) @ outline_point + offset`` (display units)."""

    panel: int
    angle: float
    offset: np.ndarray
    outline: np.ndarray  # (k, 2) the panel on the sheet
    cut: np.ndarray  # (j, 2) the cut path (the outline offset by half the kerf)
    label: np.ndarray  # (2,) where the ID goes


@dataclass
class Sheet:
    index: int
    width: float
    height: float
    items: list[Placement] = field(default_factory=list)


def _rot(P: np.ndarray, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return P @ np.array([[c, s], [-s, c]])


def _offset(P: np.ndarray, d: float) -> np.ndarray:
    """``P`` offset outwards by ``d`` (mitred corners), as a (j, 2) ring without the closing point."""
    if d <= 0:
        return P
    from shapely.geometry import Polygon

    g = Polygon(P).buffer(d, join_style="mitre", mitre_limit=10.0)
    if g.geom_type != "Polygon":
        g = g.convex_hull
    return np.asarray(g.exterior.coords)[:-1]


def _slide(A: np.ndarray, B: np.ndarray) -> float:
    """How far polygon ``B`` can move in -x before touching polygon ``A`` (inf: it never does)."""
    best = np.inf
    for P, S, sign in ((B, A, 1.0), (A, B, -1.0)):
        T = np.concatenate([S[1:], S[:1]])
        y0, y1 = S[:, 1], T[:, 1]
        dy = y1 - y0
        ok = np.abs(dy) > 1e-12
        lo, hi = np.minimum(y0, y1), np.maximum(y0, y1)
        py = P[:, 1][:, None]
        hit = ok[None, :] & (py >= lo[None, :]) & (py <= hi[None, :])
        if not hit.any():
            continue
        t = np.where(ok, 1.0 / np.where(ok, dy, 1.0), 0.0)[None, :] * (py - y0[None, :])
        xe = S[:, 0][None, :] + t * (T[:, 0] - S[:, 0])[None, :]
        d = sign * (P[:, 0][:, None] - xe)
        d = np.where(hit & (d >= -1e-9), d, np.inf)
        best = min(best, float(d.min()))
    return best


def _prepare(ps, order, scale, kerf, gap):
    """Per panel: outline and cut path turned to their minimum rectangle, the packing shape, its size."""
    items = []
    for f in order:
        P = ps.polygon(int(f)) * scale
        a = -float(ps.rect_angle[f])
        Q = _rot(P, a)
        cut = _offset(Q, kerf / 2)
        pack = _offset(cut, gap / 2)
        lo = pack.min(axis=0)
        items.append(
            {
                "panel": int(f),
                "angle": a,
                "outline": Q - lo,
                "cut": cut - lo,
                "pack": pack - lo,
                "size": pack.max(axis=0) - lo,
            }
        )
    return items


def _label(P: np.ndarray) -> np.ndarray:
    x, y = P[:, 0], P[:, 1]
    xn, yn = np.concatenate([x[1:], x[:1]]), np.concatenate([y[1:], y[:1]])
    cr = x * yn - xn * y
    A = cr.sum() / 2
    if abs(A) < 1e-12:
        return P.mean(axis=0)
    return np.array([((x + xn) * cr).sum(), ((y + yn) * cr).sum()]) / (6 * A)


def _placement(it, turn: float, shift: np.ndarray, size: np.ndarray) -> Placement:
    """``it`` turned by ``turn`` about the origin (then moved back to its bounding box) and shifted."""
    out, cut = it["outline"], it["cut"]
    if turn:
        c = size / 2 if abs(turn - math.pi) < 1e-9 else None
        if c is not None:  # 180 degrees about the box centre
            out, cut = 2 * c - out, 2 * c - cut
        else:  # 90 degrees: (x, y) -> (h - y, x)
            h = size[1]
            out = np.stack([h - out[:, 1], out[:, 0]], axis=1)
            cut = np.stack([h - cut[:, 1], cut[:, 0]], axis=1)
    out, cut = out + shift, cut + shift
    # the rigid map from the panel's own outline: angle and offset
    angle = it["angle"] + turn
    return Placement(
        panel=it["panel"], angle=angle, offset=np.zeros(2), outline=out, cut=cut, label=_label(out)
    )


def _finish(pl: Placement, ps, scale: float) -> Placement:
    P = ps.polygon(pl.panel) * scale
    R = _rot(P, pl.angle)
    pl.offset = (pl.outline - R).mean(axis=0)
    return pl


def _check_fit(items, ps, sw, sh, units, gap):
    for it in items:
        w, h = it["size"]
        if not ((w <= sw + 1e-9 and h <= sh + 1e-9) or (h <= sw + 1e-9 and w <= sh + 1e-9)):
            raise ConfigError(
                f"panel {ps.ids[it['panel']]} ({w - gap:.4g} x {h - gap:.4g} {units} and the gap "
                f"{gap:g}) does not fit on a {sw - gap:g} x {sh - gap:g} {units} sheet "
                "(its usable area inside the gap): give a larger --sheet"
            )


def _nest_rect(items, sw, sh):
    import rectpack

    q = 1000.0  # rectpack works in integers: 1/1000 of a display unit
    packer = rectpack.newPacker(
        mode=rectpack.PackingMode.Online,
        pack_algo=rectpack.MaxRectsBssf,
        bin_algo=rectpack.PackingBin.BNF,
        rotation=True,
    )
    packer.add_bin(int(math.floor(sw * q)), int(math.floor(sh * q)), count=len(items))
    order = sorted(range(len(items)), key=lambda i: -float(np.prod(items[i]["size"])))
    for i in order:
        w, h = items[i]["size"]
        packer.add_rect(int(math.ceil(w * q)), int(math.ceil(h * q)), rid=i)
    sheets: dict[int, list] = {}
    bins = list(packer)
    for b_index, b in enumerate(bins):
        for r in b:
            it = items[r.rid]
            w = int(math.ceil(it["size"][0] * q))
            turned = r.width != w
            sheets.setdefault(b_index, []).append(
                _placement(it, math.pi / 2 if turned else 0.0, np.array([r.x, r.y]) / q, it["size"])
            )
    if sum(len(v) for v in sheets.values()) != len(items):
        raise ConfigError(
            "rectpack left panels unplaced"
        )  # pragma: no cover (it places all or raises)
    return [sheets[k] for k in sorted(sheets)]


def _turn_to_fit(it, sw: float, sh: float):
    """``it`` turned by 90 degrees when it is taller or wider than a sheet (it fits turned: checked)."""
    w, h = it["size"]
    if h <= sh + 1e-9 and w <= sw + 1e-9:
        return it
    it = dict(it)
    for key in ("outline", "cut", "pack"):
        P = it[key]
        it[key] = np.stack([h - P[:, 1], P[:, 0]], axis=1)
    it["size"] = np.array([h, w])
    it["angle"] = it["angle"] + math.pi / 2
    return it


def _slid(shelf, it, sw: float):
    """Where ``it`` goes at the right end of ``shelf``: ``(x, turn, pack)`` slid left until it touches
    the shelf's panels (turned by 180 degrees where that slides it further), None if it does not fit."""
    w = it["size"][0]
    placed = shelf["placed"]
    start = placed[-1][1] if placed else 0.0
    best = None
    for turn in (0.0, math.pi):
        pack = it["pack"] if not turn else it["size"] - it["pack"]
        B = pack + np.array([start, shelf["y"]])
        d = start  # to the sheet's left edge
        for P, prefix in reversed(placed):
            if prefix <= start - d:
                break
            d = min(d, _slide(P, B))
        x = start - d
        if best is None or x < best[0] - 1e-9:
            best = (x, turn, pack)
    return best if best[0] + w <= sw + 1e-9 else None


def _nest_shape(items, sw, sh, progress=None):
    """True-shape shelves, first fit over every sheet: panels by decreasing height go into the first
    shelf (of any sheet) they fit at the right end of, slid left against its panels; else a new shelf
    on the first sheet with room below its last one, else a new sheet."""
    order = sorted(range(len(items)), key=lambda i: (-items[i]["size"][1], -items[i]["size"][0]))
    sheets: list[list] = []
    sheet_top = np.zeros(0)  # per sheet: the height its shelves take
    shelves: list[
        dict
    ] = []  # sheet, y, h, placed: packing shapes with the prefix max of their right ends
    free = np.zeros(0)  # per shelf: width left at its right end (prefix max to the sheet's edge)
    height = np.zeros(0)
    for n, i in enumerate(order):
        it = _turn_to_fit(items[i], sw, sh)
        w, h = it["size"]
        spot = None
        # the first shelf with the panel's width left (it fits there, slid as far as it goes); else the
        # newest shelf, where sliding into the last panel's concavity may make room (every old shelf
        # tried so would make the scan quadratic: 10,000 panels took minutes)
        fits = np.flatnonzero((free >= w - 1e-9) & (height >= h - 1e-9))
        tries = [int(fits[0])] if len(fits) else []
        if (
            shelves
            and (not tries or tries[0] != len(shelves) - 1)
            and height[-1] >= h - 1e-9
            and free[-1] >= 0.5 * w
        ):
            tries.append(len(shelves) - 1)
        for k in tries:
            got = _slid(shelves[k], it, sw)
            if got is not None:
                spot = (k, got)
                break
        if spot is None:
            room = np.flatnonzero(sheet_top + h <= sh + 1e-9)
            if len(room):
                j = int(room[0])
            else:
                sheets.append([])
                sheet_top = np.append(sheet_top, 0.0)
                j = len(sheets) - 1
            shelves.append({"sheet": j, "y": sheet_top[j], "h": h, "placed": []})
            sheet_top[j] += h
            free, height = np.append(free, sw), np.append(height, h)
            spot = (len(shelves) - 1, (0.0, 0.0, it["pack"]))
        k, (x, turn, pack) = spot
        shelf = shelves[k]
        shift = np.array([x, shelf["y"]])
        placed = pack + shift
        prefix = max(shelf["placed"][-1][1] if shelf["placed"] else 0.0, float(placed[:, 0].max()))
        shelf["placed"].append((placed, prefix))
        free[k] = sw - prefix
        sheets[shelf["sheet"]].append(_placement(it, turn, shift, it["size"]))
        if progress is not None and n and n % 2000 == 0:
            progress(f"true-shape nesting: {n} of {len(items)} panels placed")
    return sheets


def _used_area(sheet_items) -> float:
    if not sheet_items:
        return 0.0
    pts = np.concatenate([p.outline for p in sheet_items])
    return float(np.prod(pts.max(axis=0)))


def nest(
    ps,
    order,
    *,
    scale: float,
    sheet: tuple[float, float],
    gap: float,
    kerf: float,
    method: str = "auto",
    units: str = "mm",
    progress: Callable[[str], None] | None = None,
):
    """Nest the panels ``order`` of ``ps`` (a :class:`polypat.fabrication.PanelSet`) onto sheets.

    Returns
    -------
    sheets : list of Sheet
    info : dict
        ``method`` (the one used) and, per method run, its sheet count and material use.
    """
    if method not in METHODS:
        raise ConfigError(f"unknown nesting method {method!r}; choose one of {', '.join(METHODS)}")
    sw, sh = sheet
    if not (gap >= 0 and kerf >= 0):
        raise ConfigError("the gap and the kerf must be >= 0")
    items = _prepare(ps, order, scale, kerf, gap)
    inner = (
        sw - gap,
        sh - gap,
    )  # the packing shapes carry half the gap, the sheet's edge the other half
    if inner[0] <= 0 or inner[1] <= 0:
        raise ConfigError(
            f"the sheet {sw:g} x {sh:g} {units} leaves no room inside the gap {gap:g} {units}"
        )
    _check_fit(items, ps, *inner, units, gap)
    runs = {}
    panel_area = float(np.abs(ps.area[np.asarray(order)]).sum()) * scale * scale
    for name in ("rect", "shape") if method == "auto" else (method,):
        if progress is not None:
            progress(
                f"nesting {len(items)} panels ({'bounding rectangles' if name == 'rect' else 'true shapes'})"
            )
        lists = (
            _nest_rect(items, *inner) if name == "rect" else _nest_shape(items, *inner, progress)
        )
        runs[name] = lists
    info = {
        name: {"sheets": len(v), "material_use": panel_area / (len(v) * sw * sh)}
        for name, v in runs.items()
    }
    chosen = min(runs, key=lambda n: (len(runs[n]), _used_area(runs[n][-1])))
    info["method"] = chosen
    sheets = []
    shift = np.array([gap / 2, gap / 2])
    for s_index, lst in enumerate(runs[chosen]):
        sheet_obj = Sheet(index=s_index, width=sw, height=sh)
        for pl in lst:
            pl.outline, pl.cut, pl.label = pl.outline + shift, pl.cut + shift, pl.label + shift
            sheet_obj.items.append(_finish(pl, ps, scale))
        sheets.append(sheet_obj)
    return sheets, info

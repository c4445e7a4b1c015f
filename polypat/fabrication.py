"""Panels you can build: flat outlines, IDs, a schedule, distinct shapes and cutting sheets.

:func:`panels` turns a planar-faced pattern into what a fabricator needs:

flat outlines and panel IDs
    every face's corners in its least-squares plane, the frame that puts the outline back, the
    flattening error, and the IDs ``<letter><row>-<index>`` (:mod:`polypat.flat_panels`, which
    this module re-exports: the panel formats name panels with it too).
schedule
    per panel: ID, tile type, sides, area, perimeter, largest dimension, minimum-area bounding
    rectangle, shortest edge, smallest / largest corner angle, flattening error, distance to the
    reference (largest of the corners and of the centre) and per edge the neighbouring panel and
    the fold angle between the two panels (degrees; 0 where they are coplanar, positive where the
    edge is convex seen from the side the normals point to).
distinct shapes
    panels congruent up to rotation (and reflection unless ``mirror=False``) within ``tolerance``
    (largest corner distance after the best rigid fit, model units) form one type: a canonical
    cyclic (edge, angle) signature groups candidates, a rigid fit (2D Kabsch) over every cyclic
    correspondence confirms each member against its type's representative.
sheets
    outlines nested onto sheets (:mod:`polypat.nesting`), written by the panel writer plugins
    (``polypat_register_panel_writers``: DXF, SVG, CSV and JSON built in).

Lengths in the arrays of :class:`PanelSet` are in model units (the mesh's own; metres when the
file records none); the schedule and the sheets are in the display ``units``.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import nesting as nest_mod
from .errors import ConfigError, FormatError, MeshError
from .mesh import PolyMesh
from .flat_panels import PanelSet, flatten, mesh_panel_ids, panel_ids
from .flat_panels import tile_types as _tile_types
from .io import as_reference, load
from .io._panels import COLOR_BY
from .provenance import PANEL_ID, PANEL_TYPE
from .reference import ReferenceSurface
from .registry import blaming, get_registry

__all__ = [
    "PANEL_ID",
    "PANEL_TYPE",
    "DISPLAY_UNITS",
    "parse_length",
    "parse_sheet",
    "PanelSet",
    "PanelType",
    "PanelResult",
    "flatten",
    "panel_ids",
    "mesh_panel_ids",
    "distinct_types",
    "panels",
    "write_panels",
]

#: display units: metres per unit
DISPLAY_UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0}


def parse_length(text, units: str, what: str = "length") -> float:
    """A length such as ``"20mm"``, ``"2 cm"``, ``"0.5m"`` or a bare number (in ``units``), in ``units``.

    Raises
    ------
    ConfigError
        If it is no number >= 0 or names unknown units.
    """
    s = str(text).strip().lower()
    m = re.fullmatch(r"([-+0-9.eE]+)\s*([a-z]*)", s)
    try:
        value = float(m.group(1)) if m else float("nan")
    except ValueError:
        value = float("nan")
    unit = (m.group(2) if m else "") or units
    if unit not in DISPLAY_UNITS or not math.isfinite(value) or value < 0:
        raise ConfigError(
            f"{what}: {text!r} is not a length (a number >= 0, optionally with mm, cm or m)"
        )
    return value * DISPLAY_UNITS[unit] / DISPLAY_UNITS[units]


def parse_sheet(text, units: str) -> tuple[float, float]:
    """``"2500x1250"`` (or ``"2.5x1.25m"``) -> (width, height) in ``units``."""
    s = str(text).strip().lower()
    m = re.fullmatch(r"([-+0-9.e]+)\s*[x*]\s*([-+0-9.e]+)\s*([a-z]*)", s)
    if not m:
        raise ConfigError(f"--sheet: {text!r} is not WIDTHxHEIGHT (e.g. 2500x1250 or 2.5x1.25m)")
    w = parse_length(m.group(1) + m.group(3), units, "--sheet")
    h = parse_length(m.group(2) + m.group(3), units, "--sheet")
    return w, h


#: the flatness limit when none is given: the paper's planarity tolerance, in mean edges
DEFAULT_FLATNESS = 1e-2


# ------------------------------------------------------------------ distinct shapes


@dataclass
class PanelType:
    """One distinct panel shape: its index, name, representative panel and members (face indices)."""

    index: int
    name: str
    representative: int
    members: np.ndarray
    sides: int

    @property
    def quantity(self) -> int:
        return int(len(self.members))


def _variants(k: int, mirror: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corner orders of the correspondences tried: (V, k) corner indices, (V,) mirrored flags and (V, k)
    the edge taken after each corner."""
    s = np.arange(k)[:, None]
    i = np.arange(k)[None, :]
    fwd = (s + i) % k
    corners, edges, mir = [fwd], [fwd], [np.zeros(k, bool)]
    if mirror:
        back = (s - i) % k
        corners.append(back)
        edges.append((s - i - 1) % k)
        mir.append(np.ones(k, bool))
    return np.concatenate(corners), np.concatenate(mir), np.concatenate(edges)


def _oriented(Q: np.ndarray, corners: np.ndarray, mirrored: np.ndarray) -> np.ndarray:
    """Outlines ``Q`` (s, k, 2) in the corner order ``corners`` (s, k), mirrored (y -> -y) where flagged."""
    R = np.take_along_axis(Q, corners[:, :, None], axis=1).copy()
    R[..., 1] *= np.where(mirrored, -1.0, 1.0)[:, None]
    return R


def _fit_error(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Largest corner distance after the best proper rigid 2D fit (Kabsch) of each ``A`` (s, k, 2) onto
    ``B`` (s, k, 2) or (k, 2), corners in correspondence."""
    A = A - A.mean(axis=1, keepdims=True)
    B = B - B.mean(axis=-2, keepdims=True)
    B = np.broadcast_to(B, A.shape)
    dot = (A * B).sum(axis=(1, 2))
    crs = (A[..., 0] * B[..., 1] - A[..., 1] * B[..., 0]).sum(axis=1)
    t = np.arctan2(crs, dot)
    c, s = np.cos(t)[:, None], np.sin(t)[:, None]
    Rx = c * A[..., 0] - s * A[..., 1]
    Ry = s * A[..., 0] + c * A[..., 1]
    return np.sqrt((Rx - B[..., 0]) ** 2 + (Ry - B[..., 1]) ** 2).max(axis=1)


def _best_fit(Q: np.ndarray, rep: np.ndarray, mirror: bool) -> tuple[np.ndarray, np.ndarray]:
    """Best fit error of each outline ``Q`` (s, k, 2) onto ``rep`` (k, 2) over every correspondence:
    ``(s,)`` errors and ``(s,)`` the variant that gives them."""
    s, k, _ = Q.shape
    corners, mir, _ = _variants(k, mirror)
    V = len(corners)
    Qv = _oriented(np.repeat(Q, V, axis=0), np.tile(corners, (s, 1)), np.tile(mir, s))
    err = _fit_error(Qv, rep).reshape(s, V)
    best = err.argmin(axis=1)
    return err[np.arange(s), best], best


def distinct_types(
    ps: PanelSet,
    tolerance: float,
    *,
    mirror: bool = True,
    order: np.ndarray | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[np.ndarray, list[PanelType]]:
    """Group panels into distinct shapes.

    Parameters
    ----------
    ps : PanelSet
    tolerance : float
        Largest corner distance (model units) after the best rigid fit onto the type's representative.
    mirror : bool
        Mirror images are the same shape (False: one-sided cladding, they are different panels).
    order : (m,) int, optional
        The panels in the order representatives are chosen (default: face order); the types are numbered
        by their representative's place in it.

    Returns
    -------
    type_of : (m,) int
        Type index of every panel.
    types : list of PanelType
        Numbered 0..T-1, named ``T1``, ``T2``, ...; every member lies within ``tolerance`` of its
        type's representative.
    """
    from scipy.spatial import cKDTree  # lazy: scipy: start-up cost

    tol = float(tolerance)
    if not tol > 0:
        raise ConfigError(f"the congruence tolerance must be positive, got {tolerance}")
    m = ps.n
    order = np.arange(m) if order is None else np.asarray(order)
    rank = np.empty(m, dtype=np.int64)
    rank[order] = np.arange(m)
    type_of = np.full(m, -1, dtype=np.int64)
    reps: list[int] = []
    scale = float(np.median(ps.edge_length)) or 1.0
    qe, qa = 2 * tol, math.degrees(2 * tol / scale)
    for k in np.unique(ps.counts):
        k = int(k)
        sel = np.flatnonzero(ps.counts == k)
        sel = sel[np.argsort(rank[sel], kind="stable")]
        idx = ps.offsets[sel][:, None] + np.arange(k)[None, :]
        Q = ps.outline[idx]
        E, A = ps.edge_length[idx], ps.corner_angle[idx]
        corners, mir, edges = _variants(k, mirror)
        V = len(corners)
        # canonical signature: the smallest quantized (angle, edge) sequence over the correspondences
        sig = np.empty((len(sel), V, 2 * k), dtype=np.int64)
        sig[:, :, 0::2] = np.rint(A[:, corners] / qa)
        sig[:, :, 1::2] = np.rint(E[:, edges] / qe)
        _, rk = np.unique(sig.reshape(-1, 2 * k), axis=0, return_inverse=True)
        rk = rk.reshape(len(sel), V)
        best = rk.argmin(axis=1)
        key = rk[np.arange(len(sel)), best]
        canon = _oriented(Q, corners[best], mir[best])
        pending = np.arange(len(sel))
        while len(pending):
            # one pass: in every signature group the first pending panel is the representative
            kk = key[pending]
            g_order = np.argsort(kk, kind="stable")
            kk_sorted = kk[g_order]
            first = np.r_[True, kk_sorted[1:] != kk_sorted[:-1]]
            rep_rows = pending[g_order[first]]
            rep_of = np.empty(len(pending), dtype=np.int64)
            rep_of[g_order] = rep_rows[np.cumsum(first) - 1]
            ok = _fit_error(canon[pending], canon[rep_of]) <= tol
            ok[rep_of == pending] = True
            tmap = np.full(len(sel), -1, dtype=np.int64)
            tmap[rep_rows] = len(reps) + np.arange(len(rep_rows))
            reps.extend(int(f) for f in sel[rep_rows])
            type_of[sel[pending[ok]]] = tmap[rep_of[ok]]
            pending = pending[~ok]
        # merge types whose signatures fell into neighbouring bins
        ts = sorted({int(type_of[f]) for f in sel})
        if len(ts) > 1:
            rep_faces = np.array([reps[t] for t in ts])
            feat = np.sort(
                ps.edge_length[ps.offsets[rep_faces][:, None] + np.arange(k)[None, :]], axis=1
            )
            pairs = cKDTree(feat).query_pairs(2 * tol * (1 + 1e-9), p=np.inf, output_type="ndarray")
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs
            alive = {t: True for t in ts}
            for a, b in pairs:
                ta, tb = ts[a], ts[b]
                if not (alive[ta] and alive[tb]):
                    continue
                ra = ps.polygon(reps[ta])
                if _best_fit(ps.polygon(reps[tb])[None], ra, mirror)[0][0] > tol:
                    continue
                members = np.flatnonzero(type_of == tb)
                mi = ps.offsets[members][:, None] + np.arange(k)[None, :]
                err, _ = _best_fit(ps.outline[mi], ra, mirror)
                moved = members[err <= tol]
                if len(moved) < len(members):  # the representative stays with those that do not fit
                    moved = moved[moved != reps[tb]]
                type_of[moved] = ta
                if len(moved) == len(members):
                    alive[tb] = False
        if progress is not None:
            progress(f"{k}-gons: {len(sel)} panels grouped")
    # renumber: types in the order of their first member in ``order``, empties dropped
    first_rank = np.full(len(reps), np.iinfo(np.int64).max)
    np.minimum.at(first_rank, type_of, rank)
    used = np.flatnonzero(first_rank < np.iinfo(np.int64).max)
    used = used[np.argsort(first_rank[used])]
    new_index = np.full(len(reps), -1, dtype=np.int64)
    new_index[used] = np.arange(len(used))
    remap = new_index[type_of]
    by_type = np.lexsort((rank, remap))
    bounds = np.searchsorted(remap[by_type], np.arange(len(used) + 1))
    types = [
        PanelType(
            index=i,
            name=f"T{i + 1}",
            representative=int(reps[t]),
            members=by_type[bounds[i] : bounds[i + 1]],
            sides=int(ps.counts[reps[t]]),
        )
        for i, t in enumerate(used)
    ]
    return remap, types


# ------------------------------------------------------------------ the result


@dataclass
class PanelResult:
    """What :func:`panels` returns: the panels, their types, schedule rows and sheets.

    Attributes
    ----------
    mesh : PolyMesh
        The input with ``face_data[PANEL_ID]`` and ``face_data[PANEL_TYPE]`` added.
    panels : PanelSet
    type_of : (m,) int
    types : list of PanelType
    sheets : list of polypat.nesting.Sheet
    units : str
        Display units of :meth:`schedule` and the sheets.
    scale : float
        Display units per model unit.
    summary : dict
    reference : ReferenceSurface or None
        The reference surface the distances were measured to.
    """

    mesh: PolyMesh
    panels: PanelSet
    type_of: np.ndarray
    types: list[PanelType]
    sheets: list
    units: str
    scale: float
    options: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    nesting: dict = field(default_factory=dict)
    reference: object = None

    @property
    def ids(self) -> np.ndarray:
        return self.panels.ids

    def schedule(self) -> list[dict]:
        """One row per panel, lengths in :attr:`units`, areas in its square, angles in degrees."""
        ps, s = self.panels, self.scale
        ids = ps.ids
        short, amin, amax = ps.shortest_edge, ps.min_angle, ps.max_angle
        rows = []
        for f in range(ps.n):
            a, b = ps.offsets[f], ps.offsets[f + 1]
            nb = ps.neighbor[a:b]
            row = {
                "id": str(ids[f]),
                "tile_type": str(ps.tile_type[f]),
                "type": self.types[self.type_of[f]].name,
                "sides": int(ps.counts[f]),
                "area": float(ps.area[f] * s * s),
                "perimeter": float(ps.perimeter[f] * s),
                "largest_dimension": float(ps.diameter[f] * s),
                "rect_width": float(ps.rect[f, 0] * s),
                "rect_height": float(ps.rect[f, 1] * s),
                "shortest_edge": float(short[f] * s),
                "min_angle": float(amin[f]),
                "max_angle": float(amax[f]),
                "flatness": float(ps.flatness[f] * s),
            }
            if ps.ref_vertex is not None:
                row["reference_vertex_max"] = float(ps.ref_vertex[f] * s)
                row["reference_center"] = float(ps.ref_center[f] * s)
            row["edges"] = [
                {
                    "length": float(ps.edge_length[c] * s),
                    "neighbor": None if n < 0 else str(ids[n]),
                    "fold": None if n < 0 else float(ps.fold[c]),
                }
                for c, n in zip(range(a, b), nb)
            ]
            rows.append(row)
        return rows

    def type_table(self) -> list[dict]:
        """Distinct shapes: name, sides, quantity, representative and members (IDs)."""
        ids = self.panels.ids
        return [
            {
                "type": t.name,
                "sides": t.sides,
                "quantity": t.quantity,
                "representative": str(ids[t.representative]),
                "members": [str(ids[i]) for i in t.members],
            }
            for t in self.types
        ]

    def write(self, out_dir, formats: Sequence[str] | None = None) -> list[Path]:
        """Write the panel files into ``out_dir`` (see :func:`write_panels`)."""
        return write_panels(self, out_dir, formats)


def _to_model(value, what: str, display_m: float, mpu: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0:
        raise ConfigError(f"{what} must be a finite number >= 0, got {value!r}")
    return v * display_m / mpu


#: defaults of :func:`panels` in millimetres (converted into its ``units``)
DEFAULT_SHEET_MM, DEFAULT_GAP_MM, DEFAULT_TOLERANCE_MM = (2500.0, 1250.0), 10.0, 1.0


def panels(
    mesh,
    reference=None,
    *,
    units: str = "mm",
    sheet: tuple[float, float] | None = None,
    gap: float | None = None,
    kerf: float = 0.0,
    tolerance: float | None = None,
    mirror: bool = True,
    max_flatness: float | None = None,
    nesting: str = "auto",
    color_by: str = "panel-type",
    progress: Callable[[str], None] | None = None,
) -> PanelResult:
    """Panels of a planar pattern: outlines, IDs, schedule, distinct types and nested sheets.

    Parameters
    ----------
    mesh : PolyMesh or path
        The pattern (model units from its ``metadata["meters_per_unit"]``; metres when it has none).
    reference : path, PolyMesh or ReferenceSurface, optional
        Reference surface: the schedule then gives each panel's distance to it.
    units : {"mm", "cm", "m"}
        Display units of the schedule and the sheets, and of ``sheet``, ``gap``, ``kerf``,
        ``tolerance`` and ``max_flatness``.
    sheet : (width, height), optional
        Sheet size (default 2500 x 1250 mm).
    gap : float, optional
        Smallest distance between two panels' cut paths and from a cut path to the sheet's edge
        (default 10 mm).
    kerf : float
        Cut width: the cut paths are the outlines offset outwards by half of it.
    tolerance : float, optional
        Congruence tolerance of the distinct shapes (largest corner distance after a rigid fit;
        default 1 mm).
    mirror : bool
        Mirror images count as the same shape.
    max_flatness : float, optional
        Refuse panels whose flattening error exceeds this (default: 1 % of the mean edge, the
        paper's planarity tolerance).
    color_by : str
        Colours of the panels in the 3D files (``panels.3dm``, ``panels.glb``): one of
        :data:`polypat.io._panels.COLOR_BY`, default the shape type.
    nesting : {"auto", "rect", "shape"}
        Sheet nesting (:func:`polypat.nesting.nest`): bounding rectangles (rectpack), the
        true-shape shelf method, or both and the one with fewer sheets (less material).
    progress : callable, optional
        Called with one-line progress messages.

    Raises
    ------
    ConfigError
        Bad options, or a panel that does not fit on a sheet.
    MeshError
        A panel flatter than ``max_flatness`` allows is not there: the mesh is not planar enough.
    """
    if not isinstance(mesh, PolyMesh):
        mesh = load(mesh)
    if color_by not in COLOR_BY:
        raise ConfigError(f"unknown color_by {color_by!r}; choose one of {', '.join(COLOR_BY)}")
    if color_by == "closeness" and reference is None:
        raise ConfigError("colouring by closeness needs a reference surface")
    if units not in DISPLAY_UNITS:
        raise ConfigError(f"unknown units {units!r}; choose one of {', '.join(DISPLAY_UNITS)}")
    say = progress or (lambda msg: None)
    mpu = float(mesh.metadata.get("meters_per_unit", 1.0))
    display_m = DISPLAY_UNITS[units]
    per_mm = 0.001 / display_m  # display units per millimetre
    sheet = tuple(x * per_mm for x in DEFAULT_SHEET_MM) if sheet is None else sheet
    gap = DEFAULT_GAP_MM * per_mm if gap is None else gap
    tolerance = DEFAULT_TOLERANCE_MM * per_mm if tolerance is None else tolerance
    scale = mpu / display_m  # display units per model unit
    try:
        sw, sh = (float(x) for x in sheet)
    except (TypeError, ValueError):
        raise ConfigError(
            f"the sheet size must be two numbers, width x height, got {sheet!r}"
        ) from None
    if not (sw > 0 and sh > 0 and math.isfinite(sw) and math.isfinite(sh)):
        raise ConfigError(f"the sheet size must be positive, got {sw:g} x {sh:g}")
    _to_model(
        gap, "the gap", display_m, mpu
    )  # checked here; the nesting takes them in display units
    _to_model(kerf, "the kerf", display_m, mpu)
    tol_m = _to_model(tolerance, "the tolerance", display_m, mpu)
    if not tol_m > 0:
        raise ConfigError(f"the congruence tolerance must be positive, got {tolerance!r}")

    say(f"flattening {mesh.n_faces} panels")
    ps = flatten(mesh)
    mean_edge = float(np.mean(ps.edge_length))
    limit = (
        DEFAULT_FLATNESS * mean_edge
        if max_flatness is None
        else _to_model(max_flatness, "the flatness limit", display_m, mpu)
    )
    ps.tile_type = _tile_types(mesh)
    ps.ids = mesh_panel_ids(mesh, ps)[0]
    bad = np.flatnonzero(ps.flatness > limit)
    if len(bad):
        worst = bad[np.argmax(ps.flatness[bad])]
        how = "1 % of the mean edge" if max_flatness is None else "--max-flatness"
        raise MeshError(
            f"{len(bad)} of {ps.n} faces are not flat panels: flattening error up to "
            f"{ps.flatness[worst] * scale:.4g} {units} ({ps.ids[worst]}) > {limit * scale:.4g} {units} "
            f"({how}); planarize it first (polypat optimize) or allow more with --max-flatness"
        )
    ref = None
    if reference is not None:
        say("measuring the distance to the reference")
        ref = as_reference(reference, mesh)
        ref = ref if isinstance(ref, ReferenceSurface) else ReferenceSurface(ref)
        dv = ref.closest(mesh.vertices, exact=True).distances
        ps.ref_vertex = ps.per_face_max(dv[mesh.face_indices])
        ps.ref_center = ref.closest(ps.centroids, exact=True).distances
    say("grouping distinct shapes")
    order = np.argsort(ps.ids, kind="stable")
    type_of, types = distinct_types(ps, tol_m, mirror=mirror, order=order)
    say(f"{len(types)} distinct shapes; nesting onto {sw:g} x {sh:g} {units} sheets")
    sheets, nest_info = nest_mod.nest(
        ps,
        order,
        scale=scale,
        sheet=(sw, sh),
        gap=gap * 1.0,
        kerf=kerf * 1.0,
        method=nesting,
        units=units,
        progress=say,
    )
    fd = dict(mesh.face_data)
    fd[PANEL_ID] = ps.ids.astype(str)
    fd[PANEL_TYPE] = type_of.astype(np.int32)
    out_mesh = PolyMesh(
        mesh.vertices,
        face_counts=mesh.face_counts,
        face_indices=mesh.face_indices,
        vertex_data=mesh.vertex_data,
        face_data=fd,
        corner_data=mesh.corner_data,
        name=mesh.name,
        metadata=mesh.metadata,
    )
    panel_area = float(np.abs(ps.area).sum()) * scale * scale
    sheet_area = len(sheets) * sw * sh
    summary = {
        "n_panels": ps.n,
        "units": units,
        "model_meters_per_unit": mpu,
        "n_types": len(types),
        "tolerance": float(tolerance),
        "mirror": bool(mirror),
        "n_tile_types": int(len(np.unique(ps.tile_type))),
        "flatness_max": float(ps.flatness.max() * scale),
        "flatness_max_model": float(ps.flatness.max()),
        "flatness_max_ratio": float(ps.flatness.max() / mean_edge),
        "mean_edge": float(mean_edge * scale),
        "shortest_edge": float(ps.edge_length.min() * scale),
        "panel_area": panel_area,
        "n_sheets": len(sheets),
        "sheet": [sw, sh],
        "sheet_area": sheet_area,
        "material_use": panel_area / sheet_area if sheet_area else 0.0,
        "nesting": nest_info,
    }
    if ps.ref_vertex is not None:
        summary["reference_vertex_max"] = float(ps.ref_vertex.max() * scale)
        summary["reference_center_max"] = float(ps.ref_center.max() * scale)
        summary["reference_vertex_max_ratio"] = float(ps.ref_vertex.max() / mean_edge)
    return PanelResult(
        mesh=out_mesh,
        panels=ps,
        type_of=type_of,
        types=types,
        sheets=sheets,
        units=units,
        scale=scale,
        summary=summary,
        nesting=nest_info,
        reference=ref,
        options={
            "sheet": [sw, sh],
            "gap": gap,
            "kerf": kerf,
            "tolerance": tolerance,
            "mirror": mirror,
            "color_by": color_by,
        },
    )


# ------------------------------------------------------------------ writing

#: the file a ``polypat panels`` output folder is recognized by (it may be replaced by a new run)
MARKER = "panels.json"


def write_panels(result: PanelResult, out_dir, formats: Sequence[str] | None = None) -> list[Path]:
    """Write ``result`` into the folder ``out_dir`` with the panel writer plugins (all by default).

    The files are written into a temporary folder beside ``out_dir``, which replaces it only when
    every writer has finished: a failure leaves no partial output. An existing ``out_dir`` must be
    empty or an earlier ``polypat panels`` output (it holds ``panels.json``).

    Returns
    -------
    list of Path
        The files written (in ``out_dir``).
    """
    reg = get_registry()
    writers = (
        reg.all("panel_writer")
        if formats is None
        else [reg.get("panel_writer", f) for f in formats]
    )
    if not writers:
        raise ConfigError("no panel writer is installed (see 'polypat plugins')")
    target = Path(out_dir)
    if target.exists():
        if not target.is_dir():
            raise FormatError("exists and is not a folder", path=target)
        if any(target.iterdir()) and not (target / MARKER).is_file():
            raise FormatError(
                "is a folder that is neither empty nor a 'polypat panels' output: give a new "
                "folder",
                path=target,
            )
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise FormatError("the parent folder does not exist", path=target)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
    try:
        names = []
        for w in writers:
            with blaming("panel_writer", w.name, "panel writer"):
                written = w.factory()(result, tmp) or []
            names.extend(Path(p).name for p in written)
        os.chmod(tmp, 0o777 & ~_umask())
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=parent))
            os.replace(target, old / "d")
            os.replace(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [target / n for n in names]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask

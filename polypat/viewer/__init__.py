"""A self-contained HTML viewer for polypat results.

:func:`view` writes one HTML file that opens from disk with no network: three.js (the pinned npm
release, bundled as package data with its licence, see :mod:`polypat.viewer.vendor`), the viewer's
script and the mesh's data are all inside it. The data is binary (float32 positions relative to the
pattern's centre, uint32 triangles and edges, one RGB triple per panel and colour mode), base64 in
the page. Colours and legends come from :func:`polypat.render.face_colors`, so the page and the
PNG renders agree.

:mod:`polypat.viewer.live` serves the same page on a loopback port during an optimization and
streams the iterates to it (``polypat optimize --watch``).
"""

from __future__ import annotations

import base64
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import provenance
from ..errors import PolypatError
from ..io import as_reference, load
from ..io.atomic import atomic_path
from ..mesh import PolyMesh
from ..metrics import compute, symmetry_defect
from ..metrics import planarity as _planarity
from ..reference import ReferenceSurface
from ..colormaps import _HEAT, PLANARITY_TOLERANCE, category_colors
from ..render import face_colors

__all__ = ["view", "page", "Page", "MAX_FACES", "COLOR_MODES", "display_units"]

#: the most panels a page takes (a browser holds 2 million panels' triangles, but turning them
#: around stops being smooth long before; polypat's patterns have thousands to tens of thousands)
MAX_FACES = 500_000

#: colour modes a page may offer; those without data (no reference, no tags) are left out
COLOR_MODES = ("planarity", "deviation", "symmetry", "tile-type", "panel-type", "strips")

#: face_data keys the panels writers fill (see ``polypat panels``); one source, in provenance
PANEL_ID = provenance.PANEL_ID
PANEL_TYPE = provenance.PANEL_TYPE

_ASSETS = Path(__file__).resolve().parent / "assets"
_UNIT_NAMES = {1.0: "m", 0.01: "cm", 0.001: "mm", 1000.0: "km", 0.0254: "in", 0.3048: "ft"}


@dataclass
class Page:
    """What :func:`page` built: the HTML text and what it shows."""

    html: str
    header: dict
    binary_bytes: int
    modes: list[str] = field(default_factory=list)


def display_units(mesh: PolyMesh) -> tuple[str, float]:
    """The unit lengths are shown in and the factor from model units to it.

    Millimetres when the model's units are known (``metadata['meters_per_unit']``: architects
    read tolerances in mm), else the model's own unnamed units (factor 1).
    """
    mpu = mesh.metadata.get("meters_per_unit")
    try:
        mpu = float(mpu)
    except (TypeError, ValueError):
        return "model units", 1.0
    if not np.isfinite(mpu) or mpu <= 0:
        return "model units", 1.0
    return "mm", mpu * 1000.0


def _model_unit_name(mesh: PolyMesh) -> str:
    mpu = mesh.metadata.get("meters_per_unit")
    try:
        return _UNIT_NAMES.get(float(mpu), f"{float(mpu):g} m")
    except (TypeError, ValueError):
        return "unknown (no units recorded)"


class _Buffers:
    """Arrays packed one after another (4-byte aligned) with their dtype, offset and length."""

    DTYPES = {"f32": np.float32, "u32": np.uint32, "u8": np.uint8, "i32": np.int32}

    def __init__(self):
        self.parts: list[bytes] = []
        self.spec: dict[str, dict] = {}
        self.size = 0

    def add(self, name: str, array, dtype: str) -> str:
        a = np.ascontiguousarray(np.asarray(array).astype(self.DTYPES[dtype], copy=False)).ravel()
        raw = a.tobytes()
        pad = (-len(raw)) % 4
        self.spec[name] = {"dtype": dtype, "offset": self.size, "length": int(a.size)}
        self.parts.append(raw + b"\0" * pad)
        self.size += len(raw) + pad
        return name

    def base64(self) -> str:
        return base64.b64encode(b"".join(self.parts)).decode("ascii")


def _as_mesh(mesh) -> PolyMesh:
    if isinstance(mesh, PolyMesh):
        return mesh
    if isinstance(mesh, (str, Path)):
        return load(mesh)
    raise PolypatError(f"view() needs a PolyMesh or a path, got {type(mesh).__name__}")


def _reference(reference, mesh: PolyMesh):
    if reference is None:
        return None

    ref = as_reference(reference, mesh)
    return ref if isinstance(ref, ReferenceSurface) else ReferenceSurface(ref)


def _mode_entries(mesh: PolyMesh, ref, buf: _Buffers, unit: str, factor: float, closeness):
    modes = []

    def heat(key, label, values, description, unit_label="", vmin=None, vmax=None, floor=None):
        vals = np.asarray(values, dtype=np.float64)
        finite = vals[np.isfinite(vals)]
        hi = float(finite.max()) if finite.size else 0.0
        lo = 0.0 if vmin is None else float(vmin)
        hi = hi if vmax is None else float(vmax)
        if floor is not None:
            hi = max(hi, floor)
        if hi <= lo:
            hi = lo + 1.0
        colors, _ = face_colors(mesh, values=vals, vmin=lo, vmax=hi)
        top = float(finite.max()) if finite.size else float("nan")
        modes.append(
            {
                "key": key,
                "label": label,
                "kind": "heat",
                "vmin": lo,
                "vmax": hi,
                "unit": unit_label,
                "description": description,
                "merit": f"max {_fmt(top)}{' ' + unit_label if unit_label else ''}",
                "buffer": buf.add(f"color_{key}", colors, "u8"),
            }
        )

    p = _planarity(mesh)
    heat(
        "planarity",
        "planarity",
        p,
        "max vertex distance to the panel's best-fit plane / mean edge",
        "mean edges",
        floor=PLANARITY_TOLERANCE,
    )
    if closeness is not None:
        dev = np.zeros(mesh.n_faces)
        np.maximum.at(dev, mesh.corner_face, closeness[mesh.face_indices])
        heat(
            "deviation",
            "deviation",
            dev * mesh.mean_edge_length * factor,
            "largest distance of the panel's corners to the reference surface",
            unit,
        )
    sym = symmetry_defect(mesh)
    if np.isfinite(sym).any():
        heat(
            "symmetry",
            "symmetry defect",
            sym,
            "central-symmetry defect of even panels "
            "(max |v_i + v_(i+n/2) - 2c| / mean edge); odd panels grey",
            "mean edges",
        )
    for key, color in (("tile-type", "tile-type"), ("strips", "strips")):
        if key == "strips" and provenance.STRIP not in mesh.face_data:
            continue
        colors, scale = face_colors(mesh, color)
        modes.append(
            {
                "key": key,
                "label": scale.label,
                "kind": "category",
                "unit": "",
                "categories": [[lab, list(c)] for lab, c in scale.categories],
                "merit": scale.merit,
                "description": scale.label,
                "buffer": buf.add(f"color_{key}", colors, "u8"),
            }
        )
    if PANEL_TYPE in mesh.face_data:
        t = np.asarray(mesh.face_data[PANEL_TYPE]).astype(np.int64)
        names = np.unique(t[t >= 0])
        codes = np.searchsorted(names, np.maximum(t, 0))
        codes[t < 0] = -1
        cats = [
            [f"type {int(n)}", [int(c) for c in category_colors([i])[0]]]
            for i, n in enumerate(names)
        ]
        modes.append(
            {
                "key": "panel-type",
                "label": "panel type",
                "kind": "category",
                "unit": "",
                "categories": cats[:64],
                "merit": f"{len(names)} distinct panel shapes",
                "description": "panels congruent within the tolerance of polypat panels",
                "buffer": buf.add("color_panel-type", category_colors(codes), "u8"),
            }
        )
    return modes


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "-"
    if x == 0:
        return "0"
    if 1e3 <= abs(x) < 1e7:
        return f"{x:,.0f}"  # 12,400 mm
    return f"{x:.3g}" if 1e-2 <= abs(x) < 1e3 else f"{x:.2e}"


def _fields(mesh: PolyMesh, buf: _Buffers, unit: str, factor: float, closeness) -> list[dict]:
    """Per-panel rows of the info box: the metrics, the tags and every numeric face attribute."""
    L = mesh.mean_edge_length
    out = []
    p = _planarity(mesh)
    out.append(
        {"label": "planarity", "unit": "mean edges", "buffer": buf.add("val_planarity", p, "f32")}
    )
    out.append(
        {
            "label": "flatness",
            "unit": unit,
            "buffer": buf.add("val_flatness", p * L * factor, "f32"),
        }
    )
    if closeness is not None:
        dev = np.zeros(mesh.n_faces)
        np.maximum.at(dev, mesh.corner_face, closeness[mesh.face_indices])
        out.append(
            {
                "label": "deviation",
                "unit": unit,
                "buffer": buf.add("val_deviation", dev * L * factor, "f32"),
            }
        )
    out.append(
        {"label": "sides", "unit": "", "buffer": buf.add("val_sides", mesh.face_counts, "f32")}
    )
    shortest, lo, hi = _edges_and_corners(mesh)
    out.append(
        {
            "label": "shortest edge",
            "unit": unit,
            "buffer": buf.add("val_shortest", shortest * factor, "f32"),
        }
    )
    out.append(
        {"label": "smallest corner", "unit": "°", "buffer": buf.add("val_corner_min", lo, "f32")}
    )
    out.append(
        {"label": "largest corner", "unit": "°", "buffer": buf.add("val_corner_max", hi, "f32")}
    )
    if unit == "mm":  # areas in square metres
        out.append(
            {
                "label": "area",
                "unit": "m²",
                "buffer": buf.add("val_area", mesh.face_areas * (factor / 1e3) ** 2, "f32"),
            }
        )
    else:
        out.append(
            {
                "label": "area",
                "unit": f"{unit}²",
                "buffer": buf.add("val_area", mesh.face_areas, "f32"),
            }
        )
    for key, label in ((provenance.TILE_TYPE, "tile type"), (PANEL_TYPE, "panel type")):
        raw = mesh.face_data.get(key)
        if raw is None:
            continue
        names, codes = np.unique(np.asarray(raw).astype(str), return_inverse=True)
        out.append(
            {
                "label": label,
                "strings": names.tolist(),
                "buffer": buf.add(f"code_{label}", codes, "u32"),
            }
        )
    skip = {provenance.TILE_TYPE, PANEL_TYPE, PANEL_ID}
    for key, raw in sorted(mesh.face_data.items()):
        a = np.asarray(raw)
        if key in skip or a.ndim != 1 or a.dtype.kind not in "fiu" or len(out) > 40:
            continue
        label = key.split(":", 1)[-1].replace("_", " ")
        out.append({"label": label, "unit": "", "buffer": buf.add(f"val_{key}", a, "f32")})
    return out


def _edges_and_corners(mesh: PolyMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per panel: the shortest edge (model units) and the smallest / largest interior corner angle
    in degrees (a corner turning against the panel's normal is reflex: over 180)."""
    V = mesh.vertices
    here = V[mesh.face_indices]
    nxt = V[mesh.halfedge_target]
    prv = V[mesh.face_indices[mesh.prev_corner]]
    a, b = nxt - here, prv - here
    length = np.linalg.norm(a, axis=1)
    cross = np.cross(a, b)
    angle = np.degrees(np.arctan2(np.linalg.norm(cross, axis=1), np.einsum("ij,ij->i", a, b)))
    # reflex where the corner turns against the panel's normal (vector area)
    normal = mesh.face_vector_areas[mesh.corner_face]
    reflex = np.einsum("ij,ij->i", cross, normal) < 0
    angle = np.where(reflex, 360.0 - angle, angle)
    F = mesh.n_faces
    shortest = np.full(F, np.inf)
    lo = np.full(F, np.inf)
    hi = np.full(F, -np.inf)
    np.minimum.at(shortest, mesh.corner_face, length)
    np.minimum.at(lo, mesh.corner_face, angle)
    np.maximum.at(hi, mesh.corner_face, angle)
    return shortest, lo, hi


def _panel_ids(mesh: PolyMesh) -> list[str]:
    raw = mesh.face_data.get(PANEL_ID)
    if raw is not None:
        return [str(s) for s in np.asarray(raw).astype(str)]
    width = max(4, len(str(mesh.n_faces - 1)))
    return [f"F{i:0{width}d}" for i in range(mesh.n_faces)]


def page(
    mesh,
    *,
    reference=None,
    title: str | None = None,
    color: str | None = None,
    max_faces: int = MAX_FACES,
    live_events: str | None = None,
) -> Page:
    """Build the viewer page of ``mesh`` (see :func:`view`); returns a :class:`Page`."""
    mesh = _as_mesh(mesh)
    if mesh.n_faces == 0:
        raise PolypatError("the mesh has no faces: nothing to view")
    if mesh.n_faces > max_faces:
        raise PolypatError(
            f"the mesh has {mesh.n_faces:,} faces, more than the viewer's limit of {max_faces:,} "
            "(view a part of it, or raise max_faces / --max-faces)"
        )
    if not np.all(np.isfinite(mesh.vertices)):
        raise PolypatError("the mesh has non-finite vertex coordinates")
    ref = _reference(reference, mesh)
    unit, factor = display_units(mesh)
    closeness = None
    if ref is not None:
        closeness = np.asarray(compute(mesh, reference=ref).closeness, dtype=np.float64)
    V = mesh.vertices
    offset = 0.5 * (V.min(axis=0) + V.max(axis=0))
    tris, tface = mesh.triangulate("ear")
    buf = _Buffers()
    buf.add("positions", V - offset, "f32")
    buf.add("triangles", tris, "u32")
    buf.add("tri_face", tface, "u32")
    buf.add("edges", mesh.edges, "u32")
    reference_info = None
    if ref is not None:
        RV, RF = ref.V, ref.F
        buf.add("ref_positions", np.asarray(RV) - offset, "f32")
        buf.add("ref_triangles", RF, "u32")
        reference_info = {"triangles": int(len(RF))}
    modes = _mode_entries(mesh, ref, buf, unit, factor, closeness)
    keys = [m["key"] for m in modes]
    if color is not None and color not in keys:
        raise PolypatError(
            f"colour mode {color!r} is not available for this mesh; choose one of {', '.join(keys)}"
        )

    L = mesh.mean_edge_length
    summary = (
        f"{mesh.n_faces:,} panels, {mesh.n_vertices:,} vertices, mean edge {_fmt(L * factor)} {unit}; "
        f"model units: {_model_unit_name(mesh)}"
    )
    header = {
        "title": title or mesh.name or "polypat result",
        "summary": summary,
        "n_faces": int(mesh.n_faces),
        "n_vertices": int(mesh.n_vertices),
        "offset": [float(x) for x in offset],
        "units": {"display": unit, "factor": factor, "model": _model_unit_name(mesh)},
        "source_up_axis": str(mesh.metadata.get("source_up_axis", "Z")),
        "mean_edge": float(L),
        "modes": modes,
        "default_mode": color or keys[0],
        "fields": _fields(mesh, buf, unit, factor, closeness),
        "ids": _panel_ids(mesh),
        "heat": _HEAT.astype(int).tolist(),
        "reference": reference_info,
        "live": {"events": live_events} if live_events else None,
        "buffers": buf.spec,
    }
    html = _template().replace("__POLYPAT_HEADER__", _json_for_script(header), 1)
    html = html.replace("__POLYPAT_BINARY__", buf.base64(), 1)
    return Page(html=html, header=header, binary_bytes=buf.size, modes=keys)


def _json_for_script(obj) -> str:
    """JSON that is safe inside a <script> element (no '</script>' can close it early)."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")


_TEMPLATE: str | None = None


def _template() -> str:
    global _TEMPLATE
    if _TEMPLATE is None:
        three = (_ASSETS / "three.bundle.min.js").read_text(encoding="utf-8")
        html = (_ASSETS / "viewer.html").read_text(encoding="utf-8")
        html = html.replace("__THREE_REVISION__", _three_revision(three))
        html = html.replace(
            "__THREE_LICENSE__",
            (_ASSETS / "LICENSE.three.txt").read_text(encoding="utf-8").replace("--", "- -"),
        )
        # the page's own scripts go in last: nothing in them is a placeholder of the template
        html = html.replace("__VIEWER_JS__", (_ASSETS / "viewer.js").read_text(encoding="utf-8"), 1)
        _TEMPLATE = html.replace("__THREE_BUNDLE__", three, 1)
    return _TEMPLATE


def _three_revision(bundle: str) -> str:
    m = re.search(r'"(\d{3})"', bundle)
    return f"r{m.group(1)}" if m else ""


def view(
    mesh,
    path=None,
    *,
    reference=None,
    title: str | None = None,
    color: str | None = None,
    max_faces: int = MAX_FACES,
):
    """Write (or return) a self-contained HTML viewer of a result.

    Parameters
    ----------
    mesh : PolyMesh or path
        The result (any file polypat reads).
    path : str or os.PathLike, optional
        Where to write the HTML (atomically). None: return the HTML text.
    reference : path, PolyMesh, trimesh.Trimesh, (V, F) or ReferenceSurface, optional
        Shown ghosted (toggleable), and enables the deviation colouring.
    title : str, optional
        Page title (default: the mesh's name).
    color : str, optional
        Colour mode shown first: ``planarity`` (default), ``deviation`` (needs ``reference``),
        ``symmetry`` (central-symmetry defect), ``tile-type``, ``panel-type`` (after
        ``polypat panels``), ``strips``. Modes without data are not offered.
    max_faces : int
        Refuse meshes with more faces (default :data:`MAX_FACES`).

    Returns
    -------
    pathlib.Path or str
        The written file, or the HTML text when ``path`` is None.
    """
    pg = page(mesh, reference=reference, title=title, color=color, max_faces=max_faces)
    if path is None:
        return pg.html

    p = Path(path)
    if not p.parent.exists():
        raise PolypatError("the folder does not exist", path=p)
    with atomic_path(p, suffix=".html") as tmp:
        Path(tmp).write_text(pg.html, encoding="utf-8")
    return p

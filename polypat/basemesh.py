"""Base meshes: coarse tri / quad / hex meshes on a reference surface.

Two routes, as in practice (see the paper's Sec. 5, "Pre-processing"):

Parametric surfaces (:func:`parametric_base`)
    A regular lattice from :mod:`polypat.lattice` is laid out in the
    parameter domain (welded across periodic seams, so a torus or cyclide
    gets a closed lattice without singularities), sized from the first
    fundamental form so the cells are close to isotropic in 3D, and lifted
    with ``X(u, v)``. Where the natural chart is far from isometric (the
    Dupin cyclide) each parameter is first reparametrized by mean arc length.
    ``align='curvature'`` turns the lattice so its axes follow the principal
    curvature directions as well as one global rotation can (open surfaces);
    charts made of curvature lines are aligned already. ``align='diagonal'``
    turns a quad lattice by 45 degrees in the chart (the layout for (4,8,8)).

    A lattice without singularities keeps a fixed cell count around every
    closed parameter line, so on the default Dupin cyclide (curvature circles
    of radius 6-14 m and 2.5-5.5 m) the edge lengths vary with the circles:
    CV 0.25 (hex); equal lengths there would need anisotropic cells.

Triangle meshes (:func:`mesh_base`), e.g. a user's scan
    ``tri``: isotropic remeshing (gpytoolbox's Botsch-Kobbelt
    ``remesh_botsch``); ``hex``: the centroid dual of such a triangle mesh
    (hex-dominant: 5- and 7-gons at valence-5/7 vertices); or the
    field-aligned route (Instant Meshes via ``pyinstantmeshes``) for
    ``quad`` and ``hex`` with far fewer singularities. Both packages are
    dependencies of polypat (installed with it).

Every result carries ``metadata['base']``: a :func:`base_report` with the
edge-length coefficient of variation and the singularity count.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from . import _args, lattice
from ._spelling import Option, message
from .coverage import UNCOVERED_WARN, uncovered_fraction
from .errors import ConfigError, MeshError, PolypatError
from .mesh import PolyMesh

__all__ = [
    "KINDS",
    "ArcLengthChart",
    "parametric_base",
    "mesh_base",
    "remesh_isotropic",
    "remesh_field_aligned",
    "centroid_dual",
    "singularities",
    "base_report",
    "make_base",
]

KINDS = lattice.KINDS
_SQ3 = np.sqrt(3.0)
#: regular face degree and interior vertex valence per kind
REGULAR = {"tri": (3, 6), "quad": (4, 4), "hex": (6, 3)}
#: largest base :func:`mesh_base` makes (remeshers need ~5 kB per face; 2M faces ~ 10 GB)
MAX_MESH_BASE_FACES = 2_000_000
#: face area of a regular cell with unit edge
_CELL_AREA = {"tri": _SQ3 / 4, "quad": 1.0, "hex": 1.5 * _SQ3}
#: what to do when a remeshing package is missing (both are core dependencies)
REMESH_HINT = "it is a polypat dependency: reinstall polypat (pip install -e . or pip install polypat)"


def _check_curvature_kind(curvature: bool, kind: str) -> None:
    """Curvature alignment on a mesh is for quad bases (a ConfigError otherwise)."""
    if curvature and kind != "quad":
        raise ConfigError("curvature alignment on a mesh makes quad bases (a 4-fold field can follow both "
                          "principal directions); ask for kind 'quad'")


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ConfigError(f"unknown base kind {kind!r}; choose one of {', '.join(KINDS)}")


# ---------------------------------------------------------------- reports
def singularities(mesh: PolyMesh, kind: str) -> dict[str, Any]:
    """Irregular faces and irregular interior vertices for a ``kind`` base.

    Returns
    -------
    dict
        ``faces`` (faces whose degree is not the kind's), ``vertices``
        (interior vertices whose valence is not the kind's), ``total`` and
        ``face_degrees`` / ``vertex_valences`` histograms of the irregular ones.
    """
    _check_kind(kind)
    fdeg, vval = REGULAR[kind]
    bad_f = mesh.face_counts != fdeg
    interior = ~mesh.boundary_vertex_mask
    used = mesh.vertex_face_count > 0
    bad_v = interior & used & (mesh.vertex_degree != vval)

    def hist(a):
        d, c = np.unique(a, return_counts=True)
        return {int(x): int(y) for x, y in zip(d, c)}

    return {
        "faces": int(bad_f.sum()),
        "vertices": int(bad_v.sum()),
        "total": int(bad_f.sum() + bad_v.sum()),
        "face_degrees": hist(mesh.face_counts[bad_f]),
        "vertex_valences": hist(mesh.vertex_degree[bad_v]),
    }


def base_report(mesh: PolyMesh, kind: str) -> dict[str, Any]:
    """Counts, edge-length statistics (mean, CV = std / mean, min, max), singularities and the faces
    not star-shaped about their barycenter (strongly non-convex: darts at a remeshed boundary's corners)."""
    from .metrics import self_intersections

    el = mesh.edge_lengths
    mean = float(el.mean()) if len(el) else 0.0
    not_star = int(np.count_nonzero(self_intersections(mesh)[0])) if mesh.n_faces else 0
    return {
        "kind": kind,
        "vertices": mesh.n_vertices,
        "faces": mesh.n_faces,
        "edges": mesh.n_edges,
        "closed": bool(not mesh.boundary_edge_mask.any()),
        "euler_characteristic": mesh.euler_characteristic,
        "edge_length_mean": mean,
        "edge_length_cv": float(el.std() / mean) if mean > 0 else 0.0,
        "edge_length_min": float(el.min()) if len(el) else 0.0,
        "edge_length_max": float(el.max()) if len(el) else 0.0,
        "singularities": singularities(mesh, kind),
        "not_star_shaped_faces": not_star,
    }


# ------------------------------------------------------------------ charts
class ArcLengthChart:
    """A chart ``(s, t) in [0, 1]^2 -> (u, v)`` of a parametric surface.

    With ``arc_length=True`` each parameter is reparametrized separately by
    its mean arc length, ``s(u) = int_0^u mean_v |X_u| du / total`` (and the
    same for ``t(v)``): parameter lines stay parameter lines (curvature lines
    stay curvature lines) while the spacing along them becomes uniform on
    average. ``Ls`` and ``Lt`` are the mean 3D lengths of the ``s``- and
    ``t``-lines, so ``(s Ls, t Lt)`` are approximately metric coordinates.
    """

    def __init__(self, surface, *, arc_length: bool = True, samples: int = 513):
        self.surface = surface
        self.arc_length = bool(arc_length)
        (u0, u1), (v0, v1) = surface.domain
        n = int(samples)
        uu = np.linspace(u0, u1, n)
        vv = np.linspace(v0, v1, n)
        U, V = np.meshgrid(uu, vv, indexing="ij")
        E, _, G = surface.first_fundamental_form(U, V)
        su = np.sqrt(E).mean(axis=1)  # mean speed along u, per u
        sv = np.sqrt(G).mean(axis=0)
        self._speed_cv = (float(su.std() / su.mean()), float(sv.std() / sv.mean()))
        self.Ls = float(np.trapezoid(np.sqrt(E), uu, axis=0).mean())
        self.Lt = float(np.trapezoid(np.sqrt(G), vv, axis=1).mean())
        self._u, self._v = uu, vv
        if self.arc_length:
            self._s = _cumulative(su, uu)
            self._t = _cumulative(sv, vv)
        else:
            self._s = (uu - u0) / (u1 - u0)
            self._t = (vv - v0) / (v1 - v0)

    @property
    def speed_cv(self) -> tuple[float, float]:
        """Coefficient of variation of the mean parameter speed along ``u`` and ``v``."""
        return self._speed_cv

    def to_uv(self, s, t) -> tuple[np.ndarray, np.ndarray]:
        """Parameters ``(u, v)`` of chart points ``(s, t)``."""
        return np.interp(s, self._s, self._u), np.interp(t, self._t, self._v)

    def from_uv(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Chart coordinates ``(s, t)`` of parameters ``(u, v)``."""
        return np.interp(u, self._u, self._s), np.interp(v, self._v, self._t)

    def metric_scale(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """``(Ls ds/du, Lt dt/dv)``: metres per parameter unit in metric chart coordinates."""
        dsdu = np.interp(u, self._u, np.gradient(self._s, self._u))
        dtdv = np.interp(v, self._v, np.gradient(self._t, self._v))
        return self.Ls * dsdu, self.Lt * dtdv


def _cumulative(speed: np.ndarray, x: np.ndarray) -> np.ndarray:
    c = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(x))])
    return c / c[-1]


# --------------------------------------------------------------- lattices
def _lattice_counts(kind: str, Lx: float, Ly: float, L: float, periodic) -> tuple[int, int]:
    """Cells per row and rows so that a unit lattice scaled by ``L`` spans ``Lx x Ly``."""
    if kind == "quad":
        fx, fy, ox, oy = 1.0, 1.0, 0.0, 0.0
    elif kind == "tri":
        fx, fy, ox, oy = 1.0, _SQ3 / 2, 0.5, 0.0
    else:
        fx, fy, ox, oy = _SQ3, 1.5, _SQ3 / 2, 0.5
    nx = (Lx / L) / fx if periodic[0] else (Lx / L - ox) / fx
    ny = (Ly / L) / fy if periodic[1] else (Ly / L - oy) / fy
    nx = max(3 if periodic[0] else 1, int(round(nx)))
    ny = max(3 if periodic[1] else 1, int(round(ny)))
    if periodic[1] and kind in ("tri", "hex") and ny % 2:
        ny += 1 if (Ly / L) / fy > ny else -1
        ny = max(ny, 4)
    return nx, ny


def _periods(kind: str, nx: int, ny: int) -> tuple[float, float]:
    if kind == "quad":
        return float(nx), float(ny)
    if kind == "tri":
        return float(nx), ny * _SQ3 / 2
    return nx * _SQ3, ny * 1.5


def _weld(P: np.ndarray, faces: np.ndarray, counts: np.ndarray, period, periodic):
    """Wrap coordinates modulo the periods along periodic axes and merge coincident vertices."""
    Q = P[:, :2].copy()
    for ax in range(2):
        if periodic[ax]:
            Q[:, ax] = np.mod(Q[:, ax] + 1e-7, period[ax]) - 1e-7
    key = np.round(Q * 1e5).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    inv = rank[inv.ravel()]
    return Q[first[order]], inv[faces], counts


def _planar_layout(kind, Lx, Ly, L, periodic, angle=0.0):
    """A lattice in metric chart coordinates ``[0, Lx] x [0, Ly]``.

    Returns ``(xy, counts, indices, (nx, ny))``; periodic axes are welded.
    Without rotation the lattice is scaled per axis to fill the rectangle;
    with a rotation (open surfaces only) a larger lattice is turned and the
    faces lying completely inside are kept.
    """
    if angle and any(periodic):
        raise ConfigError("a rotated lattice needs a surface open in both directions")
    if not angle:
        nx, ny = _lattice_counts(kind, Lx, Ly, L, periodic)
        m = lattice.planar(kind, nx, ny, center=False)
        P = m.vertices[:, :2]
        flat, counts = m.face_indices, m.face_counts
        per = _periods(kind, nx, ny)
        xy, flat, counts = _weld(P, flat, counts, per, periodic)
        lo = P.min(axis=0)
        ext = P.max(axis=0) - lo
        for ax, Lax in enumerate((Lx, Ly)):
            if periodic[ax]:
                xy[:, ax] = xy[:, ax] / per[ax] * Lax
            else:
                xy[:, ax] = (xy[:, ax] - lo[ax]) / ext[ax] * Lax
        return xy, counts, flat, (nx, ny)
    # rotated: cover the rectangle's circumscribed square, rotate about its centre, clip
    D = float(np.hypot(Lx, Ly)) * 1.05
    nx, ny = _lattice_counts(kind, D, D, L, (False, False))
    m = lattice.planar(kind, nx, ny, edge_length=L, center=True)
    c, s = np.cos(angle), np.sin(angle)
    P = m.vertices[:, :2] @ np.array([[c, s], [-s, c]]) + np.array([Lx / 2, Ly / 2])
    tol = 1e-9 * max(Lx, Ly)
    inside = (P[:, 0] >= -tol) & (P[:, 0] <= Lx + tol) & (P[:, 1] >= -tol) & (P[:, 1] <= Ly + tol)
    keep = np.add.reduceat(inside[m.face_indices].astype(np.int64), m.face_offsets[:-1]) == m.face_counts
    if not keep.any():
        raise ConfigError(f"edge length {L:g} is too large for a rotated lattice on this surface")
    sub = m.with_vertices(np.c_[P, np.zeros(len(P))]).submesh(np.flatnonzero(keep))
    sub = _largest_component(sub)
    return sub.vertices[:, :2].copy(), sub.face_counts, sub.face_indices, (nx, ny)


def _diagonal_layout(Lx, Ly, L, periodic):
    """A quad lattice turned by 45 degrees in metric chart coordinates ``[0, Lx] x [0, Ly]``.

    Vertices at the grid points ``(i, j)`` with ``i + j`` even, one square per grid point with
    ``i + j`` odd (corners ``(i +- 1, j)``, ``(i, j +- 1)``): the squares' diagonals follow the
    chart's parameter lines. Periodic axes need an even count and close up without
    singularities; open axes end in a zigzag of complete squares. Returns
    ``(xy, counts, indices, (nx, ny))`` with ``nx, ny`` the grid steps (half diagonals).
    """
    h = L / np.sqrt(2.0)  # half diagonal of a square with edge L
    n = []
    for ext, per in ((Lx, periodic[0]), (Ly, periodic[1])):
        k = max(2, int(round(ext / h)))
        if per:
            k = max(4, 2 * int(round(ext / h / 2)))
        n.append(k)
    nx, ny = n
    mx = nx if periodic[0] else nx + 1  # grid points per axis
    my = ny if periodic[1] else ny + 1
    I, J = np.meshgrid(np.arange(mx), np.arange(my), indexing="ij")
    even = (I + J) % 2 == 0
    vid = np.full((mx, my), -1, dtype=np.int64)
    vid[even] = np.arange(int(even.sum()))
    ci, cj = np.nonzero(~even)
    if not periodic[0]:
        keep = (ci > 0) & (ci < mx - 1)
        ci, cj = ci[keep], cj[keep]
    if not periodic[1]:
        keep = (cj > 0) & (cj < my - 1)
        ci, cj = ci[keep], cj[keep]
    if not len(ci):
        raise ConfigError(f"edge length {L:g} is too large for a diagonal lattice on this surface")
    # counter-clockwise in (x, y): right, top, left, bottom
    corners = [((ci + 1) % mx, cj), (ci, (cj + 1) % my), ((ci - 1) % mx, cj), (ci, (cj - 1) % my)]
    faces = np.stack([vid[a, b] for a, b in corners], axis=1)
    xy = np.stack([I[even] / nx * Lx, J[even] / ny * Ly], axis=1).astype(float)
    used, flat = np.unique(faces.ravel(), return_inverse=True)  # open corners: drop unused points
    return xy[used], np.full(len(faces), 4, dtype=np.int64), flat.ravel(), (nx, ny)


def _largest_component(mesh: PolyMesh) -> PolyMesh:
    from scipy.sparse.csgraph import connected_components

    if mesh.n_faces == 0:
        return mesh
    ncomp, lab = connected_components(mesh.adjacency_matrix, directed=False)
    if ncomp <= 1:
        return mesh
    big = np.argmax(np.bincount(lab))
    fmask = lab[mesh.face_indices[mesh.face_offsets[:-1]]] == big
    return mesh.submesh(np.flatnonzero(fmask))


# ---------------------------------------------------------- alignment
def _principal_angle(surface, chart: ArcLengthChart, samples: int = 48) -> tuple[float, float]:
    """Best global lattice angle in metric chart coordinates for the principal cross field.

    Averages ``exp(4 i phi)`` of the principal direction angle ``phi``,
    weighted by the curvature anisotropy ``|k1 - k2|`` and the area element.
    Returns the angle and the coherence ``|mean| / mean |weight|`` in [0, 1]
    (1: one rotation aligns everywhere).
    """
    (u0, u1), (v0, v1) = surface.domain
    uu = np.linspace(u0, u1, samples + 2)[1:-1]
    vv = np.linspace(v0, v1, samples + 2)[1:-1]
    U, V = np.meshgrid(uu, vv, indexing="ij")
    pc = surface.principal_curvatures(U, V)
    E, F, G = surface.first_fundamental_form(U, V)
    sx, sy = chart.metric_scale(U, V)
    phi = np.arctan2(pc.uv1[..., 1] * sy, pc.uv1[..., 0] * sx)
    w = np.abs(pc.k1 - pc.k2) * np.sqrt(np.maximum(E * G - F * F, 0))
    z = (w * np.exp(4j * phi)).sum()
    tot = w.sum()
    if tot <= 0:
        return 0.0, 0.0
    return float(np.angle(z) / 4), float(abs(z) / tot)


def _alignment_error(surface, chart, uv_points, angle, samples=None) -> float:
    """Anisotropy-weighted mean angle (degrees, 0..45) between the lattice's x axis and the
    nearest principal direction, measured in 3D at the given parameter points."""
    u, v = uv_points[:, 0], uv_points[:, 1]
    Xu, Xv = surface.derivatives(u, v)
    sx, sy = chart.metric_scale(u, v)
    # lattice x axis in metric coords (cos a, sin a) -> parameter direction -> 3D
    du, dv = np.cos(angle) / sx, np.sin(angle) / sy
    d = du[..., None] * Xu + dv[..., None] * Xv if np.ndim(du) else du * Xu + dv * Xv
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    pc = surface.principal_curvatures(u, v)
    c = np.clip(np.abs((d * pc.d1).sum(-1)), 0, 1)
    ang = np.degrees(np.arccos(c))
    ang = np.minimum(ang, 90 - ang)
    w = np.abs(pc.k1 - pc.k2) / (np.abs(pc.k1) + np.abs(pc.k2) + 1e-300)
    return float((ang * w).sum() / max(w.sum(), 1e-300))


# ------------------------------------------------------ parametric bases
def parametric_base(
    surface,
    kind: str = "hex",
    *,
    edge_length: float | None = None,
    faces: int | None = None,
    align: str | None = None,
    reparametrize: str | bool = "auto",
    angle: float | None = None,
) -> PolyMesh:
    """A regular tri / quad / hex base mesh on a parametric surface.

    Parameters
    ----------
    surface : ParametricSurface or str
        The surface (or a registered surface name, default parameters).
    kind : {'hex', 'quad', 'tri'}
    edge_length : float, optional
        Target 3D edge length (metres).
    faces : int, optional
        Target face count instead (from the surface area). Default: about 200 faces.
    align : {None, 'curvature', 'diagonal'}
        ``'curvature'``: follow the principal curvature directions. Charts of
        curvature lines are aligned as they are; open surfaces get the one
        global lattice rotation that best matches the principal cross field.
        ``'diagonal'`` (quad only): the lattice turned by 45 degrees, so the
        squares' *diagonals* follow the parameter lines (curvature lines on a
        curvature chart); periodic directions stay closed without
        singularities. This is the layout for (4,8,8): its square tiles sit on
        the base vertices and face the octagons across the base diagonals; with
        those along the principal (conjugate) directions the tiling stays
        consistent (paper, section 3.1) on negatively curved parts too, where the
        squares of a truncated curvature-line lattice must fold or leave the surface.
    reparametrize : {'auto', True, False}
        Reparametrize by mean arc length (:class:`ArcLengthChart`). ``'auto'``
        does so when the mean parameter speed varies by more than 5 %.
    angle : float, optional
        Explicit lattice rotation in radians (open surfaces); overrides ``align``.

    Returns
    -------
    PolyMesh
        Consistently oriented along the surface normal, ``vertex_data['polypat:uv']``
        the parameters of each vertex, ``metadata['base']`` the :func:`base_report`
        plus the layout (lattice size, chart, rotation, alignment error).
    """
    if isinstance(surface, str):
        from .surfaces import get

        surface = get(surface)
    _check_kind(kind)
    edge_length, faces = _size(edge_length, faces)
    if align not in (None, "none", "curvature", "diagonal"):
        raise ConfigError(f"unknown alignment {align!r}; use 'curvature', 'diagonal' or none")
    if align == "diagonal" and kind != "quad":
        raise ConfigError(f"align='diagonal' turns a quad lattice; got kind {kind!r}")
    periodic = tuple(bool(p) for p in surface.periodic)
    if any(surface.poles):
        raise ConfigError(f"surface {surface.name!r} has poles: a lattice in its chart would "
                          "degenerate there; mesh it and use a triangle-mesh base instead")
    if reparametrize == "auto":
        probe = ArcLengthChart(surface, arc_length=False, samples=129)
        arc = max(probe.speed_cv) > 0.05
    else:
        arc = bool(reparametrize)
    chart = ArcLengthChart(surface, arc_length=arc)
    Lx, Ly = chart.Ls, chart.Lt
    area = surface.area()
    if edge_length is None:
        edge_length = float(np.sqrt(area / ((faces or 200) * _CELL_AREA[kind])))
    L = edge_length
    if L > max(Lx, Ly):
        raise ConfigError(f"edge length {L:g} m exceeds the surface's extent ({max(Lx, Ly):.3g} m)")
    coherence = None
    if angle is None:
        angle = 0.0
        if align == "curvature" and not surface.curvature_chart and not any(periodic):
            angle, coherence = _principal_angle(surface, chart)
    if align == "diagonal":
        xy, counts, flat, (nx, ny) = _diagonal_layout(Lx, Ly, L, periodic)
    else:
        xy, counts, flat, (nx, ny) = _planar_layout(kind, Lx, Ly, L, periodic, angle)
    s, t = xy[:, 0] / Lx, xy[:, 1] / Ly
    if periodic[0]:
        s = np.mod(s, 1.0)
    if periodic[1]:
        t = np.mod(t, 1.0)
    u, v = chart.to_uv(s, t)
    P = surface.evaluate(u, v)
    mesh = PolyMesh(P, face_counts=counts, face_indices=flat,
                    vertex_data={"polypat:uv": np.stack([u, v], 1)},
                    name=f"{kind}_base")
    if surface.orientation < 0:
        mesh = mesh.flipped()
    report = base_report(mesh, kind)
    report.update({
        "route": "parametric",
        "surface": surface.name,
        "surface_params": dict(surface.params),
        "lattice": [int(nx), int(ny)],
        "target_edge_length": L,
        "chart": "arc-length" if arc else "natural",
        "layout": "diagonal" if align == "diagonal" else "axes",
        "rotation_deg": 45.0 if align == "diagonal" else float(np.degrees(angle)),
        # diagonal layout: of the squares' diagonals, which run along the chart's axes
        "alignment_error_deg": _alignment_error(surface, chart, np.stack([u, v], 1),
                                                0.0 if align == "diagonal" else angle),
    })
    if coherence is not None:
        report["cross_field_coherence"] = coherence
    mesh.metadata.update({"base": report, "base_kind": kind,
                          "surface": {"name": surface.name, "params": dict(surface.params)}})
    return mesh


# ------------------------------------------------------- triangle meshes
def _area(mesh: PolyMesh) -> float:
    return float(mesh.face_areas.sum())


def _size(edge_length, faces) -> tuple[float | None, int | None]:
    """The checked size arguments of a base: at most one of a positive edge length and a face count >= 1.

    Raises
    ------
    ConfigError
        Both given, or one that is no positive number (``faces``: no integer >= 1), naming it.
    """
    if edge_length is not None and faces is not None:
        raise ConfigError("give either edge_length or faces, not both")
    if edge_length is not None:
        edge_length = _args.number(edge_length, "edge_length", ConfigError, positive=True)
    if faces is not None:
        faces = _args.integer(faces, "faces", ConfigError, minimum=1)
    return edge_length, faces


def _target_length(mesh: PolyMesh, kind: str, edge_length, faces) -> float:
    edge_length, faces = _size(edge_length, faces)
    if edge_length is None:
        edge_length = float(np.sqrt(_area(mesh) / ((faces or 500) * _CELL_AREA[kind])))
    L = edge_length
    n_est = _area(mesh) / (L * L * _CELL_AREA[kind])
    if n_est > MAX_MESH_BASE_FACES:
        raise ConfigError(f"edge length {L:g} asks for about {n_est:,.0f} {kind} faces on this surface "
                          f"(area {_area(mesh):g}); at most {MAX_MESH_BASE_FACES:,} are made: use a larger edge length")
    extent = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0))) if mesh.n_vertices else 0.0
    if L > extent:
        raise ConfigError(f"edge length {L:g} exceeds the surface's extent ({extent:g}, its bounding box diagonal)")
    return L


def _need(module: str, what: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise PolypatError(f"{what} needs the package {module!r}, which is not installed; {REMESH_HINT}") from None


@contextlib.contextmanager
def _quiet_fds():
    """Silence C/C++ libraries that print to the process's stdout/stderr."""
    import sys

    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError):
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def remesh_isotropic(mesh: PolyMesh, edge_length: float, *, iterations: int = 10) -> PolyMesh:
    """Isotropic triangle remeshing (Botsch-Kobbelt, ``gpytoolbox.remesh_botsch``).

    The input is triangulated first; boundaries are kept. Result vertices
    are projected back onto the input surface.
    """
    gpy = _need("gpytoolbox", "isotropic remeshing")
    tris, _ = mesh.triangulate()
    V = np.array(mesh.vertices, dtype=np.float64, order="C", copy=True)  # the binding needs writeable arrays
    F = np.array(tris, dtype=np.int32, order="C", copy=True)
    with _quiet_fds():
        V2, F2 = gpy.remesh_botsch(V, F, i=int(iterations), h=float(edge_length), project=True)
    out = PolyMesh(np.asarray(V2, float), np.asarray(F2, np.int64), name="tri_base")
    return _consistent(out, mesh)


def remesh_field_aligned(mesh: PolyMesh, kind: str, edge_length: float, *,
                         pure: bool = False, seed_deterministic: bool = True,
                         align_to_boundaries: bool | None = None, curvature: bool = False,
                         reference=None) -> PolyMesh:
    """Field-aligned remeshing with Instant Meshes (``pyinstantmeshes.remesh_file``).

    ``quad``: 4-RoSy / 4-PoSy, quad-dominant (``pure=True``: quads only);
    ``tri``: 6-RoSy / 3-PoSy triangles; ``hex``: the centroid dual of the
    6-RoSy triangle mesh at ``sqrt(3)`` times the edge length (a hexagon's
    edge is the dual triangle edge over sqrt(3)). Polygons are kept (the
    in-memory API would fan-triangulate them).

    ``align_to_boundaries``: Instant Meshes' option to align the field with the
    boundary. ``None`` (default) on an open mesh runs both and keeps the mesh of least cost:
    its singularities (irregular faces and vertices) plus the cells missing where its lattice
    stops short of the boundary (:func:`uncovered_fraction` of the surface, in faces; ties keep the
    aligned one). Aligned to a boundary whose corners and curvature the field's 4- or 6-fold
    symmetry cannot follow, singularities pile up along it; not aligned, the lattice ends in a
    ragged boundary of complete cells that leaves a band uncovered, so both count (the measured
    trade-off is in the base-mesh guide of the documentation).
    ``metadata['boundary_aligned']`` says which was kept and, when both ran,
    ``metadata['boundary_alignment_singularities']`` the singularity count of each (``aligned``,
    ``not_aligned``); :func:`mesh_base` moves both into its report.

    ``curvature`` (quad only): also run Instant Meshes' *extrinsic* field smoothing, which follows
    the surface's principal curvature directions where they are distinct, and keep the version
    whose edges lie closest to them (:func:`principal_alignment`; ties: fewer singularities).
    ``metadata['principal_alignment']`` gives the kept and the tried versions' median angles. The
    closest version is kept even with more singularities, unless another is within
    :data:`ALIGNMENT_SLACK` degrees of it.

    ``reference``: ``mesh``'s :class:`~polypat.reference.ReferenceSurface`, if one is at hand
    (default: built once for all the versions tried).
    """
    _check_kind(kind)
    pim = _need("pyinstantmeshes", "field-aligned remeshing")
    from .io import save

    rosy, posy, L = (4, 4, edge_length) if kind == "quad" else (6, 3, edge_length * (_SQ3 if kind == "hex" else 1.0))
    tris, _ = mesh.triangulate()
    open_mesh = bool(mesh.boundary_edge_mask.any())
    if align_to_boundaries is None:
        choices = (True, False) if open_mesh else (False,)
    else:
        choices = (bool(align_to_boundaries) and open_mesh,)
    _check_curvature_kind(curvature, kind)
    directions = principal_directions(mesh) if curvature else None
    ref = _queries(mesh if reference is None else reference)
    candidates, tried, angles, uncovered = [], {}, {}, {}
    with tempfile.TemporaryDirectory(prefix="polypat-im-") as tmp:
        src = Path(tmp) / "in.obj"
        save(src, PolyMesh(mesh.vertices, tris))
        for extrinsic in ((False, True) if curvature else (False,)):
            for align in choices:
                out = _instant_meshes(pim, src, Path(tmp), kind, edge_length, L, rosy, posy,
                                      pure=bool(pure and kind == "quad"), align=align,
                                      deterministic=bool(seed_deterministic), extrinsic=extrinsic)
                out = _field_aligned_base(out, kind, mesh, ref)
                count = singularities(out, kind)["total"]
                gap = uncovered_fraction(out, mesh) if open_mesh else 0.0
                if not extrinsic:
                    tried["aligned" if align else "not_aligned"] = count
                    if open_mesh:
                        uncovered[align] = gap
                angle = None
                if directions is not None:
                    angle = principal_alignment(out, directions)
                    angles[f"{'extrinsic' if extrinsic else 'intrinsic'}, boundary {'aligned' if align else 'free'}"] = {
                        "angle": angle, "singularities": count}
                # cost: singularities + the cells missing where the lattice stops short of the boundary
                missing = gap / max(1.0 - gap, 1e-3) * out.n_faces
                candidates.append((np.inf if angle is None else angle, count + missing, out, align, extrinsic, angle))
    # the best aligned version; within ALIGNMENT_SLACK degrees of it, the one of least cost (without
    # curvature alignment every angle is inf: least cost, ties the first tried)
    closest = min(c[0] for c in candidates)
    _, _, out, align, extrinsic, angle = min((c for c in candidates if c[0] <= closest + ALIGNMENT_SLACK),
                                             key=lambda c: c[1])
    out.metadata["boundary_aligned"] = align
    if len(tried) > 1:
        out.metadata["boundary_alignment_singularities"] = tried
    if uncovered:
        out.metadata["boundary_alignment_uncovered"] = {("aligned" if a else "not_aligned"): u
                                                        for a, u in uncovered.items()}
    if directions is not None:
        out.metadata["principal_alignment"] = {"kept": angle,
                                               "field": "extrinsic" if extrinsic else "intrinsic", "tried": angles}
    return out


#: curvature-aligned mesh bases: versions this many degrees (median) farther from the principal
#: directions than the closest one still win on fewer singularities
ALIGNMENT_SLACK = 2.0


def principal_directions(mesh: PolyMesh):
    """Per-vertex principal directions of a triangle mesh (libigl's quadric fit) and where they are
    distinct: ``(KD-tree of the vertices, d1, d2, distinct)``, ``distinct`` where ``|k1 - k2|`` exceeds a fifth
    of the larger ``|k|`` and the surface is not flat at its own scale."""
    import igl
    from scipy.spatial import cKDTree

    tris, _ = mesh.triangulate()
    V = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
    d1, d2, k1, k2, _ = igl.principal_curvature(V, np.ascontiguousarray(tris, dtype=np.int64))
    big = np.maximum(np.abs(k1), np.abs(k2))
    scale = float(np.linalg.norm(np.ptp(V, axis=0))) or 1.0
    distinct = (np.abs(k1 - k2) > 0.2 * big) & (big * scale > 1e-3)
    return cKDTree(V), np.asarray(d1), np.asarray(d2), distinct


def principal_alignment(base: PolyMesh, directions) -> float | None:
    """Median angle (degrees, 0-45) of ``base``'s edges to the nearest principal direction of the
    surface (``directions`` from :func:`principal_directions`), over the edges where those are
    distinct; None if they are nowhere distinct (a sphere, a plane). 22.5 is no alignment at all."""
    tree, d1, d2, distinct = directions
    if not base.n_edges or not distinct.any():
        return None
    E, P = base.edges, base.vertices
    _, idx = tree.query(0.5 * (P[E[:, 0]] + P[E[:, 1]]))
    keep = distinct[idx]
    if not keep.any():
        return None
    e = (P[E[:, 1]] - P[E[:, 0]])[keep]
    a = np.degrees(np.arctan2(np.einsum("ij,ij->i", e, d2[idx[keep]]), np.einsum("ij,ij->i", e, d1[idx[keep]]))) % 90.0
    return float(np.median(np.minimum(a, 90.0 - a)))


def _instant_meshes(pim, src: Path, tmp: Path, kind: str, edge_length: float, L: float, rosy: int,
                    posy: int, *, pure: bool, align: bool, deterministic: bool, extrinsic: bool = False) -> PolyMesh:
    """One Instant Meshes run on ``src`` (retried at nearby lengths while its mesh is not manifold)."""
    from .io import load

    for f in _RETRY_LENGTHS:  # Instant Meshes now and then leaves a non-manifold spot: retry nearby
        dst = tmp / f"out{f:g}-{int(align)}{int(extrinsic)}.obj"
        with _quiet_fds():
            pim.remesh_file(str(src), str(dst), target_edge_length=float(L * f), rosy=rosy, posy=posy,
                            pure_quad=pure, align_to_boundaries=align, deterministic=deterministic,
                            extrinsic=extrinsic)
        if not dst.exists() or dst.stat().st_size == 0:
            raise MeshError(f"Instant Meshes produced no mesh at edge length {edge_length:g} "
                            "(too large for this surface, or the surface has no area)")
        out = load(dst, validate=False)
        if out.n_faces == 0:
            raise MeshError(f"Instant Meshes produced no faces at edge length {edge_length:g}")
        report = out.validate()
        bad = [x for x in report.errors if x.code in ("non-manifold-edge", "non-manifold-vertex")]
        if not bad:
            return out.copy(name=f"{kind}_base")
    raise MeshError(f"Instant Meshes gave a non-manifold mesh ({bad[0].message}) at edge lengths "
                    f"{', '.join(f'{edge_length * f:.4g}' for f in _RETRY_LENGTHS)}; ask for another "
                    "edge length or face count")


def _field_aligned_base(out: PolyMesh, kind: str, mesh: PolyMesh, ref) -> PolyMesh:
    """Instant Meshes' output made a ``kind`` base on ``mesh``: cleaned, oriented like it, doublets
    dissolved (quad), dualized (hex) or projected onto it."""
    out = _consistent(_clean(out), mesh)
    if kind == "quad":
        out = dissolve_doublets(out)
    if kind == "hex":
        return centroid_dual(out, reference=ref)
    # Instant Meshes places its vertices near, not on, the surface (measured: up to 0.125 mean
    # edges off on a dome): onto the surface
    return out.with_vertices(ref.closest(out.vertices).points)


#: target edge lengths (x the asked one) Instant Meshes is run with until its mesh is manifold
#: (measured: a torus of 12,838 triangles at 250 hex faces gave an edge of 4 faces at x1, none at x1.03)
_RETRY_LENGTHS = (1.0, 1.03, 0.97, 1.06, 0.94)


def dissolve_doublets(mesh: PolyMesh) -> PolyMesh:
    """Remove interior vertices of valence 2 (a *doublet*: two faces sharing two consecutive edges),
    merging their two faces into one (two quads make a quad).

    Field-aligned quad remeshing can leave a few; the pattern operators need every interior vertex to have >= 3 faces. Repeated
    until none is left (a merge can make another doublet).
    """
    while True:
        bad = np.flatnonzero((mesh.vertex_degree == 2) & ~mesh.boundary_vertex_mask)
        if not len(bad):
            return mesh
        v = int(bad[0])
        f1, f2 = (int(f) for f in mesh.vertex_faces(v))
        faces = [list(map(int, f)) for f in mesh.faces]
        A, B = faces[f1], faces[f2]
        i, j = A.index(v), B.index(v)
        path1 = A[i + 1:] + A[:i]  # around f1 from the vertex after v to the one before it
        path2 = B[j + 1:] + B[:j]
        merged = path1 + path2[1:-1]
        keep = [f for k, f in enumerate(faces) if k not in (f1, f2)]
        if len(set(merged)) != len(merged) or len(merged) < 3:
            return mesh  # not a plain doublet (the two faces share more): left as it is
        mesh = PolyMesh(mesh.vertices, keep + [merged], name=mesh.name).repaired(weld=False)


def _queries(surface):
    """``surface`` as a :class:`~polypat.reference.ReferenceSurface` (a mesh's is built; one given is
    used as it is, so the candidates of one base share its search structures)."""
    from .reference import ReferenceSurface

    return surface if isinstance(surface, ReferenceSurface) else ReferenceSurface(surface)


def _flipped(mesh: PolyMesh, ref) -> np.ndarray:
    """Faces of ``mesh`` whose normal points against ``ref``'s normal at their centroid's closest point."""
    if not mesh.n_faces:
        return np.zeros(0, dtype=bool)
    return np.einsum("ij,ij->i", mesh.face_normals, ref.closest(mesh.face_centroids, exact=True).normals) < 0


def unfold(mesh: PolyMesh, surface, *, rounds: int = 5) -> tuple[PolyMesh, dict]:
    """Repair faces of a remeshed base that fold over (flipped against ``surface``, a mesh or its
    :class:`~polypat.reference.ReferenceSurface`).

    Projecting a remesher's vertices onto the surface can fold a face (typically a boundary
    sliver), and every pattern made from the base would inherit it. A flipped face with all its corners on the boundary is dropped when the mesh
    stays valid without it; the free (interior) corners of the others move to the mean of their
    neighbours, projected back onto the surface, for up to ``rounds`` rounds.

    Returns
    -------
    (PolyMesh, dict)
        The repaired mesh and ``{"flipped_faces": left over, "unfolded_faces": repaired,
        "dropped_faces": removed}``.
    """
    ref = _queries(surface)
    bad = _flipped(mesh, ref)
    info = {"flipped_faces": 0, "unfolded_faces": 0, "dropped_faces": 0}
    n0 = int(bad.sum())
    if not n0:
        return mesh, info
    rim = mesh.boundary_vertex_mask[mesh.face_indices].astype(np.int8)
    on_rim = (np.minimum.reduceat(rim, mesh.face_offsets[:-1]) > 0) & bad if mesh.n_faces else bad
    if on_rim.any():
        trial = mesh.submesh(np.flatnonzero(~on_rim))
        if trial.validate().ok and trial.n_components == mesh.n_components:
            for key, data in (("polypat:source_vertex", trial.vertex_data), ("polypat:source_face", trial.face_data)):
                data.pop(key, None)  # (submesh's bookkeeping; a base carries no such attribute)
            trial.metadata = dict(mesh.metadata)
            mesh, info["dropped_faces"] = trial, int(on_rim.sum())
            bad = _flipped(mesh, ref)
    A = mesh.adjacency_matrix
    deg = np.asarray(A.sum(axis=1)).ravel()
    for _ in range(rounds):
        if not bad.any():
            break
        free = np.zeros(mesh.n_vertices, dtype=bool)
        free[mesh.face_indices[bad[mesh.corner_face]]] = True
        free &= ~mesh.boundary_vertex_mask & (deg > 0)
        if not free.any():
            break
        V = mesh.vertices.copy()
        V[free] = (A @ mesh.vertices)[free] / deg[free, None]
        V[free] = ref.closest(V[free], exact=True).points
        mesh = mesh.with_vertices(V)
        bad = _flipped(mesh, ref)
    info["flipped_faces"] = int(bad.sum())
    info["unfolded_faces"] = max(n0 - info["dropped_faces"] - info["flipped_faces"], 0)
    return mesh, info


def _clean(mesh: PolyMesh) -> PolyMesh:
    """Drop degenerate faces and unused vertices; make orientation consistent."""
    c = mesh.face_counts
    ok = c >= 3
    if not ok.all():
        mesh = mesh.submesh(np.flatnonzero(ok))
    try:
        return mesh.repaired(weld=False)
    except PolypatError:
        return mesh


def _consistent(out: PolyMesh, ref: PolyMesh) -> PolyMesh:
    """Orient ``out`` like ``ref`` (compare normals at the nearest reference vertices)."""
    from scipy.spatial import cKDTree

    if out.n_faces == 0:
        raise MeshError("remeshing produced an empty mesh")
    _, idx = cKDTree(ref.vertices).query(out.face_centroids)
    agree = (out.face_normals * ref.vertex_normals[idx]).sum(1)
    return out.flipped() if agree.sum() < 0 else out


def centroid_dual(mesh: PolyMesh, *, reference=None) -> PolyMesh:
    """The dual: one vertex per face (its centroid), one face per interior vertex.

    Boundary vertices have no complete ring and give no dual face. With
    ``reference`` (a mesh or its ReferenceSurface) the dual vertices are
    projected onto that surface (closest points). A triangle mesh's dual is hex-dominant: valence-``k`` vertices
    become ``k``-gons. Orientation follows the input's.
    """
    prv, twin = mesh.prev_corner, mesh.twin
    # rotate around the corner's vertex: the halfedge entering v in this face, seen from the other side
    rot = twin[prv]
    interior = ~mesh.boundary_vertex_mask & (mesh.vertex_face_count > 0)
    first = np.full(mesh.n_vertices, -1, dtype=np.int64)
    first[mesh.face_indices[::-1]] = np.arange(mesh.n_corners)[::-1]
    verts = np.flatnonzero(interior)
    val = mesh.vertex_face_count[verts]
    ring = np.full((len(verts), int(val.max()) if len(verts) else 0), -1, dtype=np.int64)
    cur = first[verts]
    for k in range(ring.shape[1]):
        live = k < val
        ring[live, k] = cur[live]
        cur = np.where(live, rot[np.maximum(cur, 0)], cur)
    if np.any(ring[np.arange(ring.shape[1])[None, :] < val[:, None]] < 0):
        raise MeshError("cannot take the dual: the mesh is not manifold around some vertex")
    faces_of = mesh.corner_face[np.maximum(ring, 0)]
    sel = np.arange(ring.shape[1])[None, :] < val[:, None]
    # rot = twin(prev) walks counter-clockwise around v for counter-clockwise faces
    flat = faces_of[sel]
    P = mesh.face_centroids
    if reference is not None:
        P = _queries(reference).closest(P).points
    dual = PolyMesh(P, face_counts=val, face_indices=flat, name="hex_base")
    return _clean(dual)


def mesh_base(
    mesh: PolyMesh,
    kind: str = "hex",
    *,
    edge_length: float | None = None,
    faces: int | None = None,
    method: str = "auto",
    pure: bool = False,
    boundary_aligned: bool | None = None,
    align: str | None = None,
) -> PolyMesh:
    """A tri / quad / hex base mesh on an arbitrary triangle mesh (a scan, a CAD export).

    Parameters
    ----------
    mesh : PolyMesh
        The reference surface (any polygons; triangulated first).
    kind : {'hex', 'quad', 'tri'}
    edge_length, faces : optional
        Target edge length or face count (default about 500 faces).
    method : {'auto', 'isotropic', 'field-aligned'}
        ``isotropic``: Botsch-Kobbelt triangles (``tri``) or their centroid
        dual (``hex``); ``field-aligned``: Instant Meshes (``quad``, ``hex``,
        ``tri``). ``auto``: field-aligned for quad and hex, isotropic for tri
        on closed meshes; gpytoolbox's remeshing keeps every boundary vertex,
        so on open meshes its boundary edges stay as short as the input's and
        ``auto`` goes field-aligned there too.
    boundary_aligned : bool, optional
        Field-aligned on an open mesh: align the field with the boundary (``True``), not
        (``False``), or run both and keep the one with fewer singularities (``None``, default;
        see :func:`remesh_field_aligned`).
    align : {None, 'none', 'curvature', 'diagonal'}
        ``'curvature'`` (quad, field-aligned): lay the quads along the principal curvature
        directions as far as Instant Meshes' fields can (:func:`remesh_field_aligned`); the report's
        ``principal_alignment`` gives the median angle of the edges to them. ``'diagonal'`` (quad):
        that base turned by 45 degrees (its ``ambo``), for (4,8,8); the report's ``diagonal_of``
        describes the curvature-aligned base it came from.

    Returns
    -------
    PolyMesh
        ``metadata['base']`` holds the :func:`base_report` (singularity count
        included) and the method used; the reference's ``metadata['meters_per_unit']``
        is kept.
    """
    _check_kind(kind)
    if method not in ("auto", "isotropic", "field-aligned"):
        raise ConfigError(f"unknown remeshing method {method!r}; use auto, isotropic or field-aligned")
    if boundary_aligned not in (None, True, False):
        raise ConfigError(f"boundary_aligned must be True, False or None (both tried), got {boundary_aligned!r}")
    if method == "auto":
        # remesh_botsch keeps every boundary vertex: on open meshes the boundary would stay at
        # the input's resolution (roof, 300 faces asked: CV 0.62), so open meshes go field-aligned
        closed = not mesh.boundary_edge_mask.any()
        method = "isotropic" if kind == "tri" and closed else "field-aligned"
    if method == "isotropic" and boundary_aligned is not None:
        raise ConfigError("boundary_aligned applies to method 'field-aligned' (isotropic remeshing keeps the boundary)")
    if align not in (None, "none", "curvature", "diagonal"):
        raise ConfigError(f"align on a mesh must be 'curvature', 'diagonal' or 'none', got {align!r}")
    if align == "diagonal":
        if kind != "quad":
            raise ConfigError(f"align 'diagonal' turns a quad base by 45 degrees; got kind {kind!r}")
        if method == "isotropic":
            raise ConfigError("align 'diagonal' needs method 'field-aligned' (isotropic remeshing follows no field)")
        return _diagonal_mesh_base(mesh, edge_length, faces, pure=pure, boundary_aligned=boundary_aligned)
    curvature = align == "curvature"
    _check_curvature_kind(curvature, kind)
    if curvature and method == "isotropic":
        raise ConfigError("align 'curvature' needs method 'field-aligned' (isotropic remeshing follows no field)")
    L = _target_length(mesh, kind, edge_length, faces)
    # remeshers work in single precision (Instant Meshes) or lose digits through text files: far
    # from the origin (measured: 1e5 m away, edge-length CV 0.09 -> 0.44; 1e7 m, memory exhausted)
    # they see a noisy surface, so they work on a copy moved to its bounding-box center
    offset = 0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
    mesh = mesh.with_vertices(mesh.vertices - offset)
    if method == "isotropic" and kind == "quad":
        raise ConfigError("isotropic remeshing makes triangles; use method='field-aligned' for quads")
    ref = _queries(mesh)  # one set of search structures for every projection and the fold check
    if method == "isotropic":
        if kind == "tri":
            out = remesh_isotropic(mesh, L)
        else:
            out = centroid_dual(remesh_isotropic(mesh, L * _SQ3), reference=ref)
    else:
        out = remesh_field_aligned(mesh, kind, L, pure=pure, align_to_boundaries=boundary_aligned,
                                   curvature=curvature, reference=ref)
    aligned = out.metadata.pop("boundary_aligned", None)
    principal = out.metadata.pop("principal_alignment", None)
    tried = out.metadata.pop("boundary_alignment_singularities", None)
    tried_uncovered = out.metadata.pop("boundary_alignment_uncovered", None) or {}
    out, unfolded = unfold(out, ref)
    uncovered = uncovered_fraction(out, mesh) if mesh.boundary_edge_mask.any() else 0.0
    out = out.with_vertices(out.vertices + offset).copy(name=f"{kind}_base")
    report = base_report(out, kind)
    report.update({"route": "mesh", "method": method, "target_edge_length": L, "uncovered_fraction": uncovered})
    if faces is not None:
        report["requested_faces"] = int(faces)
    if aligned is not None and mesh.boundary_edge_mask.any():
        report["boundary_aligned"] = aligned
        if tried:
            report["boundary_alignment_singularities"] = tried
    report.update(unfolded)
    if principal is not None:
        report["principal_alignment"] = principal
    warnings = []
    big = int(np.count_nonzero(out.face_counts > 8))
    if method == "isotropic" and big and mesh.boundary_edge_mask.any():
        warnings.append(f"{big} faces of degree > 8 along the open boundary (isotropic remeshing keeps "
                        "every boundary vertex of the input); "
                        + message("{} avoids them", Option("method='field-aligned'", "--method field-aligned")))
    if uncovered > UNCOVERED_WARN:
        other = tried_uncovered.get("not_aligned" if aligned else "aligned")
        better = ""
        if other is not None and other < uncovered - 0.02:
            n_other = (tried or {}).get("not_aligned" if aligned else "aligned")
            better = (f"; the {'not ' if aligned else ''}boundary-aligned field leaves {100 * other:.0f} %"
                      + (f" (with {n_other} singularities)" if n_other is not None else "")
                      + message(": {}", Option(f"boundary_aligned={not aligned}",
                                               f"--boundary-align {'no' if aligned else 'yes'}")))
        if method != "isotropic":
            better += message("; {} follows the boundary itself", Option("method='isotropic'", "--method isotropic"))
        warnings.append(_uncovered_warning(uncovered, better))
    if unfolded["flipped_faces"]:
        warnings.append(f"{unfolded['flipped_faces']} faces are folded over (flipped against the surface) and "
                        "could not be repaired; every pattern made from this base inherits them: ask for "
                        "another edge length or face count")
    if warnings:
        report["warnings"] = warnings
    from .io.usd import frame_metadata

    # written in the reference's units and up axis
    out.metadata.update({**frame_metadata(mesh), "base": report, "base_kind": kind})
    return out


def _uncovered_warning(uncovered: float, remedy: str = "") -> str:
    """The warning of a mesh base that leaves ``uncovered`` of its surface bare (``remedy``: what to try,
    a :class:`~polypat._spelling.Message` naming options)."""
    return (f"the base leaves {100 * uncovered:.0f} % of the surface's area uncovered (farther than half an edge "
            f"from it: its lattice ends inside the boundary; patterns keep less)") + remedy


def _diagonal_mesh_base(mesh: PolyMesh, edge_length, faces, *, pure: bool, boundary_aligned) -> PolyMesh:
    """``mesh_base(..., 'quad', align='diagonal')``: the curvature-aligned quad base turned by 45 degrees,
    its ``ambo`` (a vertex at each edge midpoint, projected onto the surface; partial boundary tiles
    closed), so the squares' diagonals follow the principal directions as far as the field does: the
    base a (4,8,8) pattern needs (its square-octagon edges then run along conjugate directions)."""
    from .patterns import generate

    L = _target_length(mesh, "quad", edge_length, faces)  # of the turned base; the one below is sqrt(2) x
    base = mesh_base(mesh, "quad", edge_length=L * np.sqrt(2.0), method="field-aligned", pure=pure,
                     boundary_aligned=boundary_aligned, align="curvature")
    inner = base.metadata["base"]
    turned = generate(base, "ambo", boundary="close" if base.boundary_edge_mask.any() else "complete")
    ref = _queries(mesh)
    V = ref.closest(turned.vertices, exact=True).points
    out = PolyMesh(V, list(turned.faces), name="quad_base")  # (no pattern bookkeeping: a base)
    out, unfolded = unfold(out, ref)
    uncovered = uncovered_fraction(out, mesh) if mesh.boundary_edge_mask.any() else 0.0
    report = base_report(out, "quad")
    report.update({"route": "mesh", "method": "field-aligned", "align": "diagonal", "target_edge_length": L,
                   "uncovered_fraction": uncovered, **unfolded,
                   "diagonal_of": {k: inner[k] for k in ("faces", "singularities", "principal_alignment",
                                                         "boundary_aligned", "uncovered_fraction") if k in inner}})
    if faces is not None:
        report["requested_faces"] = int(faces)
    warnings = [w for w in inner.get("warnings", []) if "uncovered" not in w]
    if uncovered > UNCOVERED_WARN:
        warnings.append(_uncovered_warning(uncovered))
    if warnings:
        report["warnings"] = warnings
    from .io.usd import frame_metadata

    out.metadata.update({**frame_metadata(mesh), "base": report, "base_kind": "quad"})
    return out


_PARAMETRIC_OPTIONS = ("edge_length", "faces", "align", "reparametrize", "angle")
_MESH_OPTIONS = ("edge_length", "faces", "method", "pure", "boundary_aligned", "align")


def make_base(reference, kind: str = "hex", **options) -> PolyMesh:
    """A base mesh on a parametric surface (:func:`parametric_base`) or a triangle mesh (:func:`mesh_base`).

    Parameters
    ----------
    reference : ParametricSurface, str, os.PathLike, PolyMesh or trimesh.Trimesh
        A surface (``polypat.surface(name, ...)``, or a registered surface name with default
        parameters) gets a regular lattice; a mesh (a PolyMesh, a :class:`trimesh.Trimesh`, or a
        mesh file's path, read with :func:`polypat.load_reference`) is remeshed.
    kind : {'hex', 'quad', 'tri'}, default 'hex'
    **options
        Surfaces: ``edge_length``, ``faces``, ``align``, ``reparametrize``, ``angle``
        (:func:`parametric_base`); meshes: ``edge_length``, ``faces``, ``method``, ``pure``,
        ``boundary_aligned``, ``align`` (``'curvature'`` for quads; :func:`mesh_base`).

    Returns
    -------
    PolyMesh
        The base; ``metadata['base']`` holds its :func:`base_report`.

    Raises
    ------
    ConfigError
        A reference of another type, an option the route does not take (listing those it
        takes), or a bad value (named).
    """
    from .surfaces import ParametricSurface

    from .io import load_reference, surface_named

    options = dict(options)
    if isinstance(reference, str) and surface_named(reference) is not None:
        pass  # a surface name (a file of that name would be read instead)
    elif isinstance(reference, (str, os.PathLike)):
        reference = load_reference(reference)  # a mesh file, as generate and optimize read one
    elif not isinstance(reference, (PolyMesh, ParametricSurface)) and hasattr(reference, "vertices") \
            and hasattr(reference, "faces"):
        reference = PolyMesh.from_trimesh(reference)  # a trimesh.Trimesh
    if isinstance(reference, PolyMesh):
        build, allowed, what = mesh_base, _MESH_OPTIONS, "a mesh"
    elif isinstance(reference, (str, ParametricSurface)):
        build, allowed, what = parametric_base, _PARAMETRIC_OPTIONS, "a parametric surface"
    else:
        raise ConfigError("reference must be a ParametricSurface, a surface name, a mesh file's path, a "
                          f"PolyMesh or a trimesh.Trimesh, got {type(reference).__name__}")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ConfigError(f"make_base on {what} takes no option {', '.join(map(repr, unknown))}; "
                          f"options: {', '.join(allowed)}")
    return build(reference, kind, **options)

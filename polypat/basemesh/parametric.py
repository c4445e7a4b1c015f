"""Regular lattices on parametric surfaces: arc-length charts, planar and diagonal layouts, lifting."""

from __future__ import annotations


import numpy as np

from .. import lattice
from ..errors import ConfigError
from ..mesh import PolyMesh
from .kinds import _SQ3, _CELL_AREA, _check_kind, _size
from .report import base_report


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
    keep = (
        np.add.reduceat(inside[m.face_indices].astype(np.int64), m.face_offsets[:-1])
        == m.face_counts
    )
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
        from ..surfaces import get

        surface = get(surface)
    _check_kind(kind)
    edge_length, faces = _size(edge_length, faces)
    if align not in (None, "none", "curvature", "diagonal"):
        raise ConfigError(f"unknown alignment {align!r}; use 'curvature', 'diagonal' or none")
    if align == "diagonal" and kind != "quad":
        raise ConfigError(f"align='diagonal' turns a quad lattice; got kind {kind!r}")
    periodic = tuple(bool(p) for p in surface.periodic)
    if any(surface.poles):
        raise ConfigError(
            f"surface {surface.name!r} has poles: a lattice in its chart would "
            "degenerate there; mesh it and use a triangle-mesh base instead"
        )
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
    mesh = PolyMesh(
        P,
        face_counts=counts,
        face_indices=flat,
        vertex_data={"polypat:uv": np.stack([u, v], 1)},
        name=f"{kind}_base",
    )
    if surface.orientation < 0:
        mesh = mesh.flipped()
    report = base_report(mesh, kind)
    report.update(
        {
            "route": "parametric",
            "surface": surface.name,
            "surface_params": dict(surface.params),
            "lattice": [int(nx), int(ny)],
            "target_edge_length": L,
            "chart": "arc-length" if arc else "natural",
            "layout": "diagonal" if align == "diagonal" else "axes",
            "rotation_deg": 45.0 if align == "diagonal" else float(np.degrees(angle)),
            # diagonal layout: of the squares' diagonals, which run along the chart's axes
            "alignment_error_deg": _alignment_error(
                surface, chart, np.stack([u, v], 1), 0.0 if align == "diagonal" else angle
            ),
        }
    )
    if coherence is not None:
        report["cross_field_coherence"] = coherence
    mesh.metadata.update(
        {
            "base": report,
            "base_kind": kind,
            "surface": {"name": surface.name, "params": dict(surface.params)},
        }
    )
    return mesh

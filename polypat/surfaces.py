"""Parametric reference surfaces: exact maps, normals, curvature, fine reference meshes.

A :class:`ParametricSurface` is a map ``X(u, v)`` from a rectangular
parameter domain to R^3, possibly periodic in ``u`` and/or ``v`` (closed
surfaces) and possibly collapsing a whole ``v = const`` row to a point (a
pole). Subclasses implement only :meth:`ParametricSurface._map` with numpy
functions that accept complex input; first derivatives then come from the
complex-step method (exact to rounding), second derivatives from central
differences of those (about 1e-9 relative), unless a subclass gives them in
closed form. Normals, fundamental forms, principal curvatures and principal
directions follow from these.

Concrete surfaces live in plugins (kind ``'surface'``); look them up with
:func:`get`::

    >>> from polypat import surfaces
    >>> torus = surfaces.get("torus", R=8.0, r=3.0)
    >>> ref = torus.mesh(64)              # watertight reference triangle mesh
    >>> k = torus.principal_curvatures(0.3, 1.2)

Sign conventions
----------------
``normal(u, v) = orientation * (X_u x X_v) / |X_u x X_v|``; closed surfaces
choose ``orientation`` so that normals point outwards. Curvatures are signed
with respect to that normal, ``kappa = X'' . n`` along a unit-speed curve (a
sphere with outward normals has ``kappa = -1/r``); Gaussian curvature does not
depend on the sign.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .errors import ConfigError, PluginError
from .mesh import PolyMesh
from .registry import blaming, get_registry

__all__ = [
    "ParametricSurface",
    "HeightField",
    "PrincipalCurvatures",
    "get",
    "list_surfaces",
    "surface_info",
]

_CS = 1e-30  # complex-step size


@dataclass
class PrincipalCurvatures:
    """Principal curvatures and directions at parameter points.

    Attributes
    ----------
    k1, k2 : ndarray
        Principal curvatures, ``k1 >= k2`` (signed w.r.t. the surface normal).
    d1, d2 : ndarray, shape (..., 3)
        Unit principal directions in 3D (``d1`` belongs to ``k1``).
    uv1, uv2 : ndarray, shape (..., 2)
        The same directions in the parameter domain (not normalized).
    """

    k1: np.ndarray
    k2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    uv1: np.ndarray
    uv2: np.ndarray

    @property
    def gaussian(self) -> np.ndarray:
        return self.k1 * self.k2

    @property
    def mean(self) -> np.ndarray:
        return 0.5 * (self.k1 + self.k2)


def _normalize(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return a / np.where(n > 0, n, 1.0)


class ParametricSurface:
    """Base class of parametric reference surfaces.

    Subclasses set the class attributes and implement :meth:`_map`.

    Attributes
    ----------
    name : str
        Registry name.
    description : str
        One line for ``polypat surface --list``.
    defaults : dict
        Parameter name -> default value (metres for lengths); the type of the
        default is the type a given value is converted to.
    periodic : (bool, bool)
        Whether the surface closes up in ``u`` / ``v``.
    poles : (bool, bool)
        Whether the row ``v = v0`` / ``v = v1`` collapses to a single point.
    curvature_chart : bool
        True if the parameter lines are principal curvature lines.
    orientation : int
        +1 or -1, the sign that makes :meth:`normal` outward on closed surfaces.
    """

    name: ClassVar[str] = "surface"
    description: ClassVar[str] = ""
    defaults: ClassVar[dict[str, Any]] = {}
    periodic: tuple[bool, bool] = (False, False)
    poles: tuple[bool, bool] = (False, False)
    curvature_chart: bool = False
    orientation: int = 1

    def __init__(self, **params):
        unknown = sorted(set(params) - set(self.defaults))
        if unknown:
            known = ", ".join(sorted(self.defaults)) or "none"
            raise ConfigError(
                f"surface {self.name!r} has no parameter {unknown[0]!r}; parameters: {known}"
            )
        values = {}
        for key, default in self.defaults.items():
            value = params.get(key, default)
            try:
                value = type(default)(value) if not isinstance(default, bool) else _as_bool(value)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"surface {self.name!r}: parameter {key!r} must be {type(default).__name__}, "
                    f"got {value!r}"
                ) from None
            values[key] = value
        self.params: dict[str, Any] = values
        self._setup()

    def _setup(self) -> None:
        """Validate parameters and precompute constants (override)."""

    # ----------------------------------------------------------- the map
    @property
    def domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((u0, u1), (v0, v1)) parameter rectangle."""
        raise NotImplementedError

    def _map(self, u, v):
        """Return (x, y, z) for arrays u, v; must accept complex input (complex-step)."""
        raise NotImplementedError

    def evaluate(self, u, v) -> np.ndarray:
        """Points ``X(u, v)``, shape ``broadcast(u, v).shape + (3,)``."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        x, y, z = self._map(u, v)
        return np.stack(np.broadcast_arrays(x, y, z), axis=-1).real.astype(float)

    __call__ = evaluate

    def derivatives(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """First partial derivatives ``(X_u, X_v)`` (complex step unless overridden)."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        h = _CS
        Xu = np.stack(np.broadcast_arrays(*self._map(u + 1j * h, v)), axis=-1).imag / h
        Xv = np.stack(np.broadcast_arrays(*self._map(u, v + 1j * h)), axis=-1).imag / h
        return Xu.astype(float), Xv.astype(float)

    def _fd_step(self) -> tuple[float, float]:
        (u0, u1), (v0, v1) = self.domain
        return 2e-5 * (u1 - u0), 2e-5 * (v1 - v0)

    def second_derivatives(self, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(X_uu, X_uv, X_vv)``: central differences of :meth:`derivatives` unless overridden."""
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        hu, hv = self._fd_step()
        Xu_p, Xv_p = self.derivatives(u + hu, v)
        Xu_m, Xv_m = self.derivatives(u - hu, v)
        Xuu = (Xu_p - Xu_m) / (2 * hu)
        Xuv_a = (Xv_p - Xv_m) / (2 * hu)
        Xu_p, Xv_p = self.derivatives(u, v + hv)
        Xu_m, Xv_m = self.derivatives(u, v - hv)
        Xvv = (Xv_p - Xv_m) / (2 * hv)
        Xuv_b = (Xu_p - Xu_m) / (2 * hv)
        return Xuu, 0.5 * (Xuv_a + Xuv_b), Xvv

    # ------------------------------------------------------ differential geometry
    def normal(self, u, v) -> np.ndarray:
        """Unit normals ``orientation * X_u x X_v / |X_u x X_v|`` (outward on closed surfaces)."""
        Xu, Xv = self.derivatives(u, v)
        return self.orientation * _normalize(np.cross(Xu, Xv))

    def first_fundamental_form(self, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(E, F, G) = (X_u.X_u, X_u.X_v, X_v.X_v)``."""
        Xu, Xv = self.derivatives(u, v)
        return (Xu * Xu).sum(-1), (Xu * Xv).sum(-1), (Xv * Xv).sum(-1)

    def second_fundamental_form(self, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(L, M, N) = (X_uu.n, X_uv.n, X_vv.n)`` with ``n`` = :meth:`normal`."""
        n = self.normal(u, v)
        Xuu, Xuv, Xvv = self.second_derivatives(u, v)
        return (Xuu * n).sum(-1), (Xuv * n).sum(-1), (Xvv * n).sum(-1)

    def principal_curvatures(self, u, v) -> PrincipalCurvatures:
        """Principal curvatures and directions from the fundamental forms.

        At umbilics (``k1 == k2``) the directions default to ``X_u`` and its
        tangent perpendicular.
        """
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        Xu, Xv = self.derivatives(u, v)
        E, F, G = (Xu * Xu).sum(-1), (Xu * Xv).sum(-1), (Xv * Xv).sum(-1)
        L, M, N = self.second_fundamental_form(u, v)
        det = E * G - F * F
        H = (E * N - 2 * F * M + G * L) / (2 * det)
        K = (L * N - M * M) / det
        disc = np.sqrt(np.maximum(H * H - K, 0.0))
        k1, k2 = H + disc, H - disc
        w1 = _eigvec(E, F, G, L, M, N, k1)
        w2 = _eigvec(E, F, G, L, M, N, k2)
        d1 = w1[..., :1] * Xu + w1[..., 1:] * Xv
        # at umbilics (or for numerically equal k) use X_u; d2 is always n x d1
        scale = np.maximum(np.abs(k1), np.abs(k2)) + 1e-300
        # (second derivatives by differences are good to about 1e-9: treat k1 ~ k2 as umbilic)
        tiny = (
            np.linalg.norm(d1, axis=-1)
            <= 1e-9 * np.linalg.norm(Xu, axis=-1) * (np.abs(E) + np.abs(G)) * scale
        )
        umb = ((disc / scale < 1e-6) | tiny)[..., None]
        d1 = _normalize(np.where(umb, Xu, d1))
        n = self.normal(u, v)
        d2 = np.cross(n, d1)
        w1 = np.where(umb, np.stack([np.ones_like(E), np.zeros_like(E)], -1), w1)
        w2 = np.where(umb, _to_uv(Xu, Xv, d2), w2)
        return PrincipalCurvatures(k1, k2, d1, d2, w1, w2)

    def gaussian_curvature(self, u, v) -> np.ndarray:
        """Gaussian curvature ``K = (LN - M^2) / (EG - F^2)``."""
        E, F, G = self.first_fundamental_form(u, v)
        L, M, N = self.second_fundamental_form(u, v)
        return (L * N - M * M) / (E * G - F * F)

    def mean_curvature(self, u, v) -> np.ndarray:
        """Mean curvature ``H = (k1 + k2) / 2`` (signed w.r.t. :meth:`normal`)."""
        E, F, G = self.first_fundamental_form(u, v)
        L, M, N = self.second_fundamental_form(u, v)
        return (E * N - 2 * F * M + G * L) / (2 * (E * G - F * F))

    # ------------------------------------------------------------- sampling
    def grid(self, nu: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
        """Parameter values of a ``nu x nv``-cell grid: ``(u, v)`` 1-D arrays.

        Periodic directions get ``n`` values (the seam is not repeated), the
        others ``n + 1``.
        """
        (u0, u1), (v0, v1) = self.domain
        u = (
            np.linspace(u0, u1, nu, endpoint=False)
            if self.periodic[0]
            else np.linspace(u0, u1, nu + 1)
        )
        v = (
            np.linspace(v0, v1, nv, endpoint=False)
            if self.periodic[1]
            else np.linspace(v0, v1, nv + 1)
        )
        return u, v

    def line_lengths(self, samples: int = 129) -> tuple[float, float]:
        """Mean 3D length of the ``u``-lines (``v`` const) and of the ``v``-lines."""
        (u0, u1), (v0, v1) = self.domain
        uu = np.linspace(u0, u1, samples)
        vv = np.linspace(v0, v1, samples)
        U, V = np.meshgrid(uu, vv, indexing="ij")
        E, _, G = self.first_fundamental_form(U, V)
        Lu = np.trapezoid(np.sqrt(E), uu, axis=0).mean()
        Lv = np.trapezoid(np.sqrt(G), vv, axis=1).mean()
        return float(Lu), float(Lv)

    def area(self, samples: int = 257) -> float:
        """Surface area by the trapezoid rule on the parameter grid."""
        (u0, u1), (v0, v1) = self.domain
        uu = np.linspace(u0, u1, samples)
        vv = np.linspace(v0, v1, samples)
        U, V = np.meshgrid(uu, vv, indexing="ij")
        E, F, G = self.first_fundamental_form(U, V)
        dA = np.sqrt(np.maximum(E * G - F * F, 0.0))
        return float(np.trapezoid(np.trapezoid(dA, vv, axis=1), uu))

    @property
    def closed(self) -> bool:
        """True if the surface has no boundary."""
        return bool(self.periodic[0] and (self.periodic[1] or all(self.poles)))

    def mesh(self, resolution: int = 128) -> PolyMesh:
        """A fine reference triangle mesh.

        Parameters
        ----------
        resolution : int
            The grid has about ``resolution**2`` cells (``2 * resolution**2``
            triangles), split between the two parameter directions in
            proportion to their 3D line lengths so the cells are near square.

        Returns
        -------
        PolyMesh
            Triangles oriented along :meth:`normal`; periodic seams are welded
            and poles collapsed, so closed surfaces give watertight meshes.
            ``vertex_data['polypat:uv']`` holds the parameters of each vertex.
        """
        resolution = int(resolution)
        if resolution < 3:
            raise ConfigError(f"mesh resolution must be at least 3, got {resolution}")
        Lu, Lv = self.line_lengths(65)
        ratio = np.sqrt(Lu / max(Lv, 1e-300))
        nu = max(3, int(round(resolution * ratio)))
        nv = max(3, int(round(resolution / ratio)))
        return self._grid_mesh(nu, nv)

    def _grid_mesh(self, nu: int, nv: int) -> PolyMesh:
        u, v = self.grid(nu, nv)
        (u0, u1), (v0, v1) = self.domain
        cu, cv = len(u), len(v)
        ids = np.arange(cu * cv).reshape(cv, cu)  # ids[j, i]: row j is v[j]
        U, V = np.meshgrid(u, v)
        uv = np.stack([U.ravel(), V.ravel()], axis=1)
        keep = np.ones(cu * cv, dtype=bool)
        if not self.periodic[1]:
            for end, row in ((0, 0), (1, cv - 1)):
                if self.poles[end]:  # the whole row is one point: keep its first vertex
                    keep[ids[row, 1:]] = False
                    ids[row, :] = ids[row, 0]
        remap = np.cumsum(keep) - 1
        ids = remap[ids]
        uv = uv[keep]
        if self.poles[0] and not self.periodic[1]:
            uv[ids[0, 0], 0] = 0.5 * (u0 + u1)
        if self.poles[1] and not self.periodic[1]:
            uv[ids[-1, 0], 0] = 0.5 * (u0 + u1)
        P = self.evaluate(uv[:, 0], uv[:, 1])
        ci = np.arange(nu)
        cj = np.arange(nv)
        I, J = np.meshgrid(ci, cj)
        I, J = I.ravel(), J.ravel()
        a = ids[J, I % cu]
        b = ids[J, (I + 1) % cu]
        c = ids[(J + 1) % cv, (I + 1) % cu]
        d = ids[(J + 1) % cv, I % cu]
        # split each cell along its shorter 3D diagonal
        short_ac = np.linalg.norm(P[a] - P[c], axis=1) <= np.linalg.norm(P[b] - P[d], axis=1)
        t1 = np.where(short_ac[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
        t2 = np.where(short_ac[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
        T = np.concatenate([t1, t2])
        ok = (T[:, 0] != T[:, 1]) & (T[:, 1] != T[:, 2]) & (T[:, 0] != T[:, 2])
        T = T[ok]
        if self.orientation < 0:
            T = T[:, ::-1]
        return PolyMesh(
            P,
            T,
            name=self.name.replace("-", "_"),
            vertex_data={"polypat:uv": uv},
            metadata={
                "surface": {
                    "name": self.name,
                    "params": dict(self.params),
                    "grid": [int(nu), int(nv)],
                }
            },
        )

    def info(self) -> dict:
        """JSON-friendly description: name, parameters, domain, periodicity."""
        return {
            "name": self.name,
            "description": self.description,
            "params": dict(self.params),
            "domain": [list(map(float, d)) for d in self.domain],
            "periodic": list(self.periodic),
            "poles": list(self.poles),
            "closed": self.closed,
            "curvature_chart": self.curvature_chart,
        }

    def __repr__(self) -> str:
        ps = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"<{type(self).__name__} {self.name}({ps})>"


def _as_bool(value) -> bool:
    if isinstance(value, str):
        low = value.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ValueError(value)
    return bool(value)


def _eigvec(E, F, G, L, M, N, k):
    """A parameter-domain eigenvector of the shape operator for eigenvalue ``k``."""
    # (II - k I) w = 0: rows (L - kE, M - kF) and (M - kF, N - kG)
    a, b, c = L - k * E, M - k * F, N - k * G
    r1 = np.stack([b, -a], -1)  # orthogonal to row 1
    r2 = np.stack([c, -b], -1)  # orthogonal to row 2
    use1 = (a * a + b * b) >= (b * b + c * c)
    return np.where(use1[..., None], r1, r2)


def _to_uv(Xu, Xv, d):
    """Parameter-domain coordinates of tangent vectors ``d``."""
    E, F, G = (Xu * Xu).sum(-1), (Xu * Xv).sum(-1), (Xv * Xv).sum(-1)
    p, q = (d * Xu).sum(-1), (d * Xv).sum(-1)
    det = E * G - F * F
    return np.stack([(G * p - F * q) / det, (E * q - F * p) / det], -1)


class HeightField(ParametricSurface):
    """A surface ``z = h(x, y)`` over a rectangle, charted by ``(u, v) = (x, y)``.

    Subclasses implement :meth:`height` and :meth:`height_derivatives`
    (``h, h_x, h_y, h_xx, h_xy, h_yy``), which makes every derivative exact.
    """

    def height(self, x, y):
        """Height ``h(x, y)``; must accept complex input."""
        raise NotImplementedError

    def height_derivatives(self, x, y):
        """``(h_x, h_y, h_xx, h_xy, h_yy)``."""
        raise NotImplementedError

    def _map(self, u, v):
        return u, v, self.height(u, v)

    def derivatives(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        hx, hy, *_ = (np.broadcast_to(a, u.shape) for a in self.height_derivatives(u, v))
        one, zero = np.ones_like(u), np.zeros_like(u)
        return np.stack([one, zero, hx], -1), np.stack([zero, one, hy], -1)

    def second_derivatives(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        _, _, hxx, hxy, hyy = (np.broadcast_to(a, u.shape) for a in self.height_derivatives(u, v))
        zero = np.zeros_like(u)
        return (
            np.stack([zero, zero, hxx], -1),
            np.stack([zero, zero, hxy], -1),
            np.stack([zero, zero, hyy], -1),
        )


# ------------------------------------------------------------------ registry
def get(name: str, **params) -> ParametricSurface:
    """The registered surface ``name`` built with ``params`` (others keep their defaults).

    Raises
    ------
    PluginError
        Unknown surface name (the message lists the known ones); the factory returned no
        :class:`ParametricSurface`, or one whose domain or map (checked on a 3 x 3 grid) is
        not finite or of other shapes; a third-party surface raised. The message names the
        surface and its plugin.
    ConfigError
        Unknown or ill-typed parameter.
    """
    desc = get_registry().get("surface", name)
    with blaming("surface", desc.name, "surface"):
        surf = desc.factory(**params)
    _check_surface(desc.name, surf)
    return surf


def _check_surface(name: str, surf) -> None:
    """Refuse what a surface factory returned unless it is a :class:`ParametricSurface` with a finite
    domain whose map gives finite ``(x, y, z)`` of the parameters' shape on a 3 x 3 grid over it: a
    one-line :class:`~polypat.errors.PluginError` naming the surface and its plugin."""

    def fail(problem: str):
        return PluginError(
            f"surface {name!r}{get_registry().describe_owner('surface', name)}: {problem}"
        )

    if not isinstance(surf, ParametricSurface):
        raise fail(
            f"the factory returned {type(surf).__name__}, not a ParametricSurface "
            "(subclass polypat.surfaces.ParametricSurface)"
        )
    with blaming("surface", name, "surface"):
        dom = np.asarray(surf.domain, dtype=float)
        if dom.shape != (2, 2) or not np.isfinite(dom).all() or not (dom[:, 0] < dom[:, 1]).all():
            raise fail(
                f"domain is {surf.domain!r}, expected finite ((u0, u1), (v0, v1)) with u0 < u1, v0 < v1"
            )
        u, v = np.meshgrid(np.linspace(*dom[0], 3), np.linspace(*dom[1], 3))
        xyz = surf._map(u, v)
        if not isinstance(xyz, (tuple, list)) or len(xyz) != 3:
            raise fail(
                f"_map(u, v) returned {type(xyz).__name__}"
                f"{f' of {len(xyz)}' if isinstance(xyz, (tuple, list)) else ''}, expected (x, y, z)"
            )
        shapes = {np.shape(c) for c in xyz}
        try:
            fits = np.broadcast_shapes(u.shape, *shapes) == u.shape
        except ValueError:
            fits = False
        if not fits:
            raise fail(
                f"_map(u, v) returned arrays of shapes {sorted(shapes)} for u, v of shape {u.shape}"
            )
        P = surf.evaluate(u, v)
    if not np.isfinite(P).all():
        raise fail("_map(u, v) gives NaN or infinite points on its domain")


def list_surfaces() -> list[dict]:
    """Name, description and default parameters of every registered surface."""
    out = []
    for d in get_registry().all("surface"):
        defaults = dict(getattr(d.factory, "defaults", {}) or {})
        out.append(
            {
                "name": d.name,
                "description": d.description,
                "params": defaults,
                "aliases": list(d.aliases),
            }
        )
    return out


def surface_info(name: str, **params) -> dict:
    """:meth:`ParametricSurface.info` of the named surface."""
    return get(name, **params).info()

"""Paraboloids and the vertical lifting of planar tilings (paper section 3.1).

Convention
----------
polypat uses the Appendix's form of the osculating paraboloid,

    z = k1 * x'^2 + k2 * y'^2,

where (x', y') are coordinates along the principal axes, which may be rotated
by ``axes_angle`` (radians) against the tiling's x axis. The paper's section
3.1 writes ``2 z = k1 x^2 + k2 y^2`` (k1, k2 then being the principal
curvatures at the apex); with polypat's form the principal curvatures at the
apex are ``2 k1`` and ``2 k2``. Everything in section 3 -- conjugacy,
bisection, the deformations -- depends only on the ratio k1 : k2, so the two
forms give the same tilings; only the lifted heights differ by a factor 2.

In the tiling's frame the paraboloid is ``z = p^T Q p`` with the symmetric
matrix ``Q = R diag(k1, k2) R^T``, and the induced (indefinite) metric on the
plane is ``<a, b> = a^T Q b`` (= ``k1 xa xb + k2 ya yb`` in principal axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PolypatError
from ..mesh import PolyMesh

__all__ = ["Paraboloid", "lift", "planar_coordinates", "AnalysisError", "InvalidStripError"]

#: relative size below which a curvature counts as zero
ZERO_CURVATURE = 1e-12


class AnalysisError(PolypatError):
    """A section-3 analysis cannot be carried out with the given inputs."""


class InvalidStripError(AnalysisError):
    """The strip direction is an asymptotic (self-conjugate) direction of the paraboloid."""


def _rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Paraboloid:
    """The paraboloid ``z = k1 x'^2 + k2 y'^2`` with principal axes at ``axes_angle``.

    Parameters
    ----------
    k1, k2 : float
        Coefficients along the first and second principal axis (not both 0).
    axes_angle : float
        Angle of the first principal axis against the tiling's x axis, radians.

    Examples
    --------
    >>> P = Paraboloid(0.0, 1.0)
    >>> P.kind, P.ruling().round(12).tolist()
    ('cylindrical', [1.0, 0.0])
    """

    k1: float
    k2: float
    axes_angle: float = 0.0

    def __post_init__(self):
        k = np.array([self.k1, self.k2], dtype=float)
        if not np.all(np.isfinite(k)) or not np.isfinite(self.axes_angle):
            raise AnalysisError(f"curvatures must be finite numbers, got {self.k1}, {self.k2}")
        if np.abs(k).max() == 0.0:
            raise AnalysisError(
                "k1 = k2 = 0 is a plane: nothing to analyse (section 3.1's trivial case)"
            )

    # ---------------------------------------------------------------- basics
    @property
    def scale(self) -> float:
        """max(|k1|, |k2|): the norm used to make defects dimensionless."""
        return float(max(abs(self.k1), abs(self.k2)))

    @property
    def axes(self) -> np.ndarray:
        """(2, 2) unit principal directions as rows, in the tiling's frame."""
        return _rot(self.axes_angle).T.copy()

    @property
    def Q(self) -> np.ndarray:
        """(2, 2) symmetric matrix of the quadratic form in the tiling's frame."""
        R = _rot(self.axes_angle)
        return R @ np.diag([float(self.k1), float(self.k2)]) @ R.T

    def _zero(self, k: float) -> bool:
        return abs(k) <= ZERO_CURVATURE * self.scale

    @property
    def kind(self) -> str:
        """'elliptic', 'hyperbolic' or 'cylindrical'."""
        if self._zero(self.k1) or self._zero(self.k2):
            return "cylindrical"
        return "elliptic" if self.k1 * self.k2 > 0 else "hyperbolic"

    @property
    def rotational(self) -> bool:
        """k1 == k2: the canonical rotational paraboloid (up to scale)."""
        return abs(self.k1 - self.k2) <= ZERO_CURVATURE * self.scale

    def height(self, xy) -> np.ndarray:
        """z of the points ``xy`` (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        return np.einsum("...i,ij,...j->...", xy, self.Q, xy)

    def metric(self, a, b) -> np.ndarray:
        """The induced form ``<a, b> = a^T Q b`` for (..., 2) arrays."""
        return np.einsum("...i,ij,...j->...", np.asarray(a, float), self.Q, np.asarray(b, float))

    # ------------------------------------------------------------ directions
    def ruling(self) -> np.ndarray | None:
        """Unit ruling direction of a cylindrical paraboloid, else None."""
        if self.kind != "cylindrical":
            return None
        return self.axes[0] if self._zero(self.k1) else self.axes[1]

    def asymptotic_directions(self) -> np.ndarray:
        """(m, 2) unit self-conjugate directions: 2 (hyperbolic), 1 (the ruling), 0 (elliptic)."""
        if self.kind == "elliptic":
            return np.zeros((0, 2))
        if self.kind == "cylindrical":
            return self.ruling()[None, :]
        a = np.arctan(np.sqrt(-self.k1 / self.k2))
        local = np.array([[np.cos(a), np.sin(a)], [np.cos(a), -np.sin(a)]])
        return local @ self.axes

    def is_asymptotic(self, d, tol: float = 1e-9) -> bool:
        """``<d, d>`` vanishes (relative to |d|^2 max|k|)."""
        d = np.asarray(d, float)
        return abs(self.metric(d, d)) <= tol * self.scale * float(d @ d)

    def conjugate(self, d) -> np.ndarray:
        """Unit direction ``n`` with ``<n, d> = 0``.

        For the ruling of a cylinder every direction is conjugate; the Euclidean
        perpendicular is returned (the paper's choice, section 3.2).
        """
        d = np.asarray(d, float)
        d = d / np.linalg.norm(d)
        g = self.Q @ d
        if np.linalg.norm(g) <= 1e-12 * self.scale:
            return np.array([-d[1], d[0]])
        n = np.array([-g[1], g[0]])
        return n / np.linalg.norm(n)

    def principal_direction(self, which: str = "flat") -> np.ndarray:
        """A unit principal direction: 'flat' (smaller |k|; the ruling of a cylinder),
        'curved' (larger |k|), 'first' or 'second'."""
        if which == "first":
            return self.axes[0]
        if which == "second":
            return self.axes[1]
        small_first = abs(self.k1) <= abs(self.k2)
        if which == "flat":
            return self.axes[0] if small_first else self.axes[1]
        if which == "curved":
            return self.axes[1] if small_first else self.axes[0]
        raise AnalysisError(
            f"unknown principal direction {which!r}; choose flat, curved, first or second"
        )

    def blend(self, s: float) -> "Paraboloid":
        """``(1 - s) * lam * (x^2 + y^2) + s * self``: the path from the rotational paraboloid,
        ``lam = +-scale`` with the sign of ``k1 + k2`` (a bowl opening downwards starts from one:
        from the upward one the path would pass through the plane)."""
        lam = self.scale if self.k1 + self.k2 >= 0 else -self.scale
        return Paraboloid((1 - s) * lam + s * self.k1, (1 - s) * lam + s * self.k2, self.axes_angle)

    def to_dict(self) -> dict:
        return {
            "k1": float(self.k1),
            "k2": float(self.k2),
            "axes_angle_deg": float(np.degrees(self.axes_angle)),
            "kind": self.kind,
            "form": "z = k1 x'^2 + k2 y'^2 (principal curvatures at the apex: 2 k1, 2 k2)",
        }


def planar_coordinates(mesh: PolyMesh, *, what: str = "tiling") -> np.ndarray:
    """The (n, 2) xy coordinates of a tiling lying in the plane z = 0.

    Raises
    ------
    AnalysisError
        The mesh is not planar in z (a 3D mesh cannot be lifted).
    """
    V = mesh.vertices
    if len(V) == 0:
        raise AnalysisError(f"the {what} has no vertices")
    span = float(np.ptp(V[:, :2], axis=0).max()) or 1.0
    if np.abs(V[:, 2]).max() > 1e-9 * span:
        raise AnalysisError(
            f"the {what} must lie in the plane z = 0 (max |z| = {np.abs(V[:, 2]).max():.3g})"
        )
    return V[:, :2].copy()


def lift(mesh: PolyMesh, paraboloid: Paraboloid, xy=None) -> PolyMesh:
    """Lift a planar tiling vertically onto the paraboloid: ``(x, y) -> (x, y, p^T Q p)``.

    Parameters
    ----------
    mesh : PolyMesh
        Tiling in the plane z = 0 (its z is ignored if ``xy`` is given).
    paraboloid : Paraboloid
    xy : (n, 2) array, optional
        Planar positions to lift instead of the mesh's own.

    Returns
    -------
    PolyMesh
        Same topology and attributes, vertices on the paraboloid;
        ``metadata['paraboloid']`` records the paraboloid.
    """
    P = planar_coordinates(mesh) if xy is None else np.asarray(xy, dtype=float)
    out = mesh.with_vertices(np.column_stack([P, paraboloid.height(P)]))
    out.metadata["paraboloid"] = paraboloid.to_dict()
    return out

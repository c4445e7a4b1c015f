"""Tube around a (p, q) torus knot: the paper's knot model (Figs. 1 and 30)."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import ParametricSurface


def _curve(t, p, q, R, r):
    """Torus-knot centre curve and its first three derivatives (complex-safe)."""
    ct, st = np.cos(q * t), np.sin(q * t)
    cp, sp = np.cos(p * t), np.sin(p * t)
    w, w1, w2, w3 = R + r * ct, -r * q * st, -r * q * q * ct, r * q**3 * st
    c0 = (w * cp, w * sp, -r * st)
    c1 = (w1 * cp - p * w * sp, w1 * sp + p * w * cp, -r * q * ct)
    c2 = (
        w2 * cp - 2 * p * w1 * sp - p * p * w * cp,
        w2 * sp + 2 * p * w1 * cp - p * p * w * sp,
        r * q * q * st,
    )
    c3 = (
        w3 * cp - 3 * p * w2 * sp - 3 * p * p * w1 * cp + p**3 * w * sp,
        w3 * sp + 3 * p * w2 * cp - 3 * p * p * w1 * sp - p**3 * w * cp,
        r * q**3 * ct,
    )
    return c0, c1, c2, c3


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _unit(a):
    n = np.sqrt(_dot(a, a))  # no abs(): stays complex-analytic
    return tuple(x / n for x in a)


class TorusKnotTube(ParametricSurface):
    """Tube of radius ``tube`` around the (p, q) torus knot on the torus (R, r).

    ``X(u, v) = c(u) + tube (cos(v + theta(u)) N(u) + sin(v + theta(u)) B(u))``.
    With ``frame='rmf'`` (default) ``(N, B)`` is the Darboux frame of the
    knot on its torus (``N`` the torus normal, ``B = T x N``; smooth and
    never degenerate) and ``theta`` undoes its rotation about the tangent
    (``theta' = -N'.B``, integrated exactly from a Fourier series), so the
    frame is rotation-minimizing up to the uniform twist that closes it
    (``self.twist`` radians in all); the parameter lines are then (up to that
    twist) the tube's curvature lines. ``frame='frenet'`` uses the Frenet
    frame and ``theta = 0``. Both directions are periodic.
    """

    name = "torus-knot"
    description = "tube around a (p, q) torus knot (default trefoil, metres); frame rmf or frenet"
    defaults = {"p": 2, "q": 3, "R": 6.0, "r": 2.5, "tube": 1.2, "frame": "rmf"}
    periodic = (True, True)
    orientation = -1

    def _setup(self):
        P = self.params
        p, q, R, r, rho = P["p"], P["q"], P["R"], P["r"], P["tube"]
        if p < 1 or q < 1 or np.gcd(p, q) != 1:
            raise ConfigError(f"torus knot needs coprime p, q >= 1, got p={p}, q={q}")
        if not (0 < r < R) or rho <= 0:
            raise ConfigError("torus knot needs 0 < r < R and tube > 0")
        if P["frame"] not in ("rmf", "frenet"):
            raise ConfigError(f"torus knot frame must be 'rmf' or 'frenet', got {P['frame']!r}")
        self.curvature_chart = P["frame"] == "rmf"
        n_samples = 512
        t = np.linspace(0, 2 * np.pi, n_samples, endpoint=False)
        _, c1, c2, c3 = _curve(t, p, q, R, r)
        b = _cross(c1, c2)
        bb = _dot(b, b)
        speed = np.sqrt(_dot(c1, c1))
        if np.min(np.sqrt(bb) / speed**3) * rho >= 1.0 or np.any(bb == 0):
            raise ConfigError(f"tube radius {rho} exceeds the knot's radius of curvature")
        self._check_clearance(t, rho)
        if P["frame"] == "rmf":
            # theta' = -(n' . b) for the Darboux frame (n torus normal, b = T x n): smooth,
            # unlike the Frenet torsion which spikes where the curvature is small
            n, dn = self._torus_normal(t)
            T = _unit(c1)
            f = _dot(dn, _cross(T, n))
            coef = np.fft.rfft(f) / n_samples
            a0 = coef[0].real
            k = np.arange(1, len(coef))
            ak, bk = 2 * coef[1:].real, -2 * coef[1:].imag
            # the integrand is smooth: its Fourier coefficients decay fast; drop the negligible ones
            keep = np.flatnonzero(np.hypot(ak, bk) / k > 1e-14 * max(1.0, abs(a0)))
            m = keep.max() + 1 if keep.size else 1
            self._ak, self._bk, self._k = ak[:m], bk[:m], k[:m].astype(float)
            self._turns = float(np.round(a0))
            self._rate = a0 - self._turns  # residual uniform twist that closes the frame
        else:
            self._k = None
        self.twist = 0.0 if self._k is None else float(self._rate * 2 * np.pi)

    def _torus_normal(self, t):
        """Unit normal of the torus (R, r) along the knot, and its t-derivative."""
        p, q = self.params["p"], self.params["q"]
        cf, sf, cs, ss = np.cos(p * t), np.sin(p * t), np.cos(q * t), np.sin(q * t)
        n = (cs * cf, cs * sf, -ss)
        dn = (-q * ss * cf - p * cs * sf, -q * ss * sf + p * cs * cf, -q * cs)
        return n, dn

    def _check_clearance(self, t, rho):
        P = self.params
        c0, c1, *_ = _curve(t, P["p"], P["q"], P["R"], P["r"])
        X = np.stack(c0, 1)
        ds = np.sqrt(_dot(c1, c1)) * (t[1] - t[0])
        s = np.concatenate([[0.0], np.cumsum(ds)[:-1]])
        total = ds.sum()
        D = np.linalg.norm(X[:, None] - X[None], axis=-1)
        gap = np.abs(s[:, None] - s[None])
        gap = np.minimum(gap, total - gap)
        far = gap > np.pi * rho * 1.5
        if far.any() and D[far].min() <= 2 * rho:
            raise ConfigError(
                f"tube radius {rho} makes the knot tube intersect itself "
                f"(strands {D[far].min():.3g} m apart)"
            )

    def _theta(self, t):
        if self._k is None:
            return 0.0 * t
        t = np.asarray(t)
        uniq, inv = np.unique(t.ravel(), return_inverse=True)  # grids repeat u along v
        kt = self._k * uniq[:, None]
        periodic = (self._ak / self._k * np.sin(kt) - self._bk / self._k * (np.cos(kt) - 1)).sum(-1)
        # theta_rmf = -(a0 t + periodic); adding (a0 - m) t closes the frame with the least twist
        return -self._turns * t - periodic[inv.ravel()].reshape(t.shape)

    @property
    def domain(self):
        return (0.0, 2 * np.pi), (0.0, 2 * np.pi)

    def _map(self, u, v):
        P = self.params
        c0, c1, c2, _ = _curve(u, P["p"], P["q"], P["R"], P["r"])
        T = _unit(c1)
        if self._k is None:  # Frenet frame
            B = _unit(_cross(c1, c2))
            N = _cross(B, T)
        else:  # Darboux frame of the knot on its torus, turned by theta below
            N, _ = self._torus_normal(u)
            B = _cross(T, N)
        ang = v + self._theta(u)
        ca, sa = np.cos(ang), np.sin(ang)
        rho = P["tube"]
        return tuple(c0[i] + rho * (ca * N[i] + sa * B[i]) for i in range(3))

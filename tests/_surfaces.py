"""Small height-field reference surfaces and lifted lattices for the optimizer tests."""

from __future__ import annotations

import numpy as np

from polypat import lattice

HEIGHTS = {
    # positively curved (elliptic), negatively curved (hyperbolic), mixed (a monkey-saddle-tilted bowl)
    "positive": lambda x, y, R: 0.2 * (x * x + y * y) / R,
    "negative": lambda x, y, R: 0.2 * (x * x - y * y) / R,
    "mixed": lambda x, y, R: 0.15 * (x ** 3 / R - 3 * x * y * y / R + x * x + y * y) / R,
}


def height_grid(f, extent: float, n: int = 80):
    """(V, F) triangulated height field z = f(x, y) over [-extent, extent]^2."""
    t = np.linspace(-extent, extent, n)
    X, Y = np.meshgrid(t, t)
    V = np.c_[X.ravel(), Y.ravel(), f(X.ravel(), Y.ravel())]
    i = np.arange(n - 1)
    I, J = np.meshgrid(i, i)
    a = (J * n + I).ravel()
    F = np.r_[np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]
    return V, F


def lifted(mesh, surface: str, *, grid: int = 80):
    """``mesh`` (planar, z = 0) lifted onto the named height field, and the reference (V, F)."""
    R = float(np.abs(mesh.vertices[:, :2]).max())
    g = HEIGHTS[surface]
    f = lambda x, y: g(x, y, R)  # noqa: E731
    return lattice.lift(mesh, f), height_grid(f, 1.3 * R, grid)

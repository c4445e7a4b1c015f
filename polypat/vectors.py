"""Row-wise 3-vector helpers for the per-iteration hot paths.

``np.cross`` normalizes axes and broadcasts generally, which costs ~0.2 ms per call on small
arrays (measured: 40 ms of a 0.4 s, 400-vertex optimization); these work on ``(..., 3)``
arrays directly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross3", "perpendicular_frame"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of matching rows of ``(..., 3)`` arrays (same result as ``np.cross``)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)



def perpendicular_frame(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors orthogonal to each unit row of ``d`` (n, 3) and to each other.

    ``t1 = d x e`` with ``e`` the x axis (the y axis where ``d`` is within ~25 degrees of x),
    normalized; ``t2 = d x t1``. A tangent basis for a normal, a normal basis for a tangent.
    """
    d = np.asarray(d, dtype=float)
    e = np.where(np.abs(d[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    t1 = cross3(d, e)
    t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-300)
    return t1, cross3(d, t1)

"""Row-wise 3-vector helpers for the per-iteration hot paths.

``np.cross`` normalizes axes and broadcasts generally, a fixed cost per call that dominates on
the small arrays of each iteration; these work on ``(..., 3)`` arrays directly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross3", "perpendicular_frame", "smallest_eigenvectors"]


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


def smallest_eigenvectors(C: np.ndarray) -> np.ndarray:
    """Unit eigenvectors of the smallest eigenvalue of symmetric 3x3 matrices ``C`` (n, 3, 3).

    Closed form: the smallest eigenvalue from the trigonometric solution of the characteristic
    cubic, the eigenvector as the longest cross product of two rows of ``C - lambda I``.
    Matrices whose two smallest eigenvalues (nearly) coincide, where that vector is ill-defined
    (collinear or coincident points), go to ``np.linalg.eigh``. Same vectors as ``eigh`` up to
    sign, in a fraction of its time on the per-face covariances of a pattern.
    """
    C = np.asarray(C, dtype=float)
    a, b, c = C[:, 0, 0], C[:, 1, 1], C[:, 2, 2]
    d, e, f = C[:, 0, 1], C[:, 1, 2], C[:, 0, 2]
    q = (a + b + c) / 3.0
    aq, bq, cq = a - q, b - q, c - q
    p = np.sqrt((aq * aq + bq * bq + cq * cq + 2.0 * (d * d + e * e + f * f)) / 6.0)
    ps = np.where(p > 0, p, 1.0)
    det = aq * (bq * cq - e * e) - d * (d * cq - e * f) + f * (d * e - bq * f)
    phi = np.arccos(np.clip(det / (2.0 * ps**3), -1.0, 1.0)) / 3.0
    lam = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    al, bl, cl = a - lam, b - lam, c - lam
    # cross products of the rows (al, d, f), (d, bl, e), (f, e, cl) of C - lambda I, written out
    x01, y01, z01 = d * e - f * bl, f * d - al * e, al * bl - d * d
    x02, y02, z02 = d * cl - f * e, f * f - al * cl, al * e - d * f
    x12, y12, z12 = bl * cl - e * e, e * f - d * cl, d * e - bl * f
    n01 = x01 * x01 + y01 * y01 + z01 * z01
    n02 = x02 * x02 + y02 * y02 + z02 * z02
    n12 = x12 * x12 + y12 * y12 + z12 * z12
    use01 = (n01 >= n02) & (n01 >= n12)
    use02 = ~use01 & (n02 >= n12)
    v = np.empty((len(a), 3))
    v[:, 0] = np.where(use01, x01, np.where(use02, x02, x12))
    v[:, 1] = np.where(use01, y01, np.where(use02, y02, y12))
    v[:, 2] = np.where(use01, z01, np.where(use02, z02, z12))
    nb = np.sqrt(np.maximum(np.maximum(n01, n02), n12))
    bad = ~(nb > 1e-8 * (3.0 * p) ** 2)  # (lambda_1 - lambda) (lambda_2 - lambda) ~ 0, or NaN
    v = v / np.where(bad, 1.0, nb)[:, None]
    if bad.any():
        v[bad] = np.linalg.eigh(C[bad])[1][:, :, 0]
    return v

"""Row-wise 3-vector helpers for the per-iteration hot paths.

``np.cross`` normalizes axes and broadcasts generally, which costs ~0.2 ms per call on small
arrays (measured: 40 ms of a 0.4 s, 400-vertex optimization); these work on ``(..., 3)``
arrays directly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross3"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of matching rows of ``(..., 3)`` arrays (same result as ``np.cross``)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


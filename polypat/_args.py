"""Checks of arguments of the public functions: one :class:`~polypat.errors.PolypatError` naming
the argument and what it got, instead of a ``ValueError`` or ``IndexError`` from deep inside numpy."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np

from .errors import PolypatError


def brief(value, n: int = 40) -> str:
    """``repr(value)`` cut to ``n`` characters, for messages about a bad argument."""
    r = repr(value)
    return r if len(r) <= n else r[: n - 3] + "..."


def integer(value, name: str, error: type[PolypatError], *, minimum: int | None = None) -> int:
    """``value`` as an int (Python or numpy integer, not bool or float), at least ``minimum``.

    Raises
    ------
    PolypatError
        Of class ``error``, naming ``name``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise error(f"{name} must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise error(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def number(
    value,
    name: str,
    error: type[PolypatError],
    *,
    minimum: float | None = None,
    positive: bool = False,
) -> float:
    """``value`` as a finite float (not bool or str), at least ``minimum`` or > 0 if ``positive``.

    Raises
    ------
    PolypatError
        Of class ``error``, naming ``name``.
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(value)
        or (positive and not value > 0)
    ):
        raise error(
            f"{name} must be a {'positive' if positive else 'finite'} number, got {value!r}"
        )
    if minimum is not None and value < minimum:
        raise error(f"{name} must be >= {minimum:g}, got {value!r}")
    return float(value)


def weights(value, name: str, error: type[PolypatError]) -> dict[str, float]:
    """A mapping of names to finite weights >= 0 (None: empty).

    Raises
    ------
    PolypatError
        Of class ``error``, naming ``name`` and the key.
    """
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise error(
            f"{name} must be a mapping of term names to numbers, got {type(value).__name__}"
        )
    return {str(k): number(v, f"{name}[{str(k)!r}]", error, minimum=0.0) for k, v in value.items()}


def vertex_selection(value, n: int, name: str, error: type[PolypatError]) -> np.ndarray:
    """Vertex indices in ``range(n)`` or a bool mask of length ``n``, as a bool mask.

    Raises
    ------
    PolypatError
        Of class ``error``, naming ``name``: not integers or bools, an index out of range, a mask of
        another length.
    """
    arr = np.asarray(value)
    mask = np.zeros(n, dtype=bool)
    if arr.dtype == bool:
        if arr.shape != (n,):
            raise error(
                f"{name}: a bool mask must have one entry per vertex ({n}), got shape {arr.shape}"
            )
        return arr.copy()
    if arr.size == 0:
        return mask
    if arr.ndim > 1 or not np.issubdtype(arr.dtype, np.integer):
        raise error(
            f"{name} must be vertex indices (integers) or a bool mask, got {arr.dtype} "
            f"of shape {arr.shape}"
        )
    bad = arr[(arr < 0) | (arr >= n)]
    if bad.size:
        raise error(f"{name}: vertex index {int(bad[0])} out of range (the mesh has {n} vertices)")
    mask[arr] = True
    return mask

"""Bounds shared by the degeneracy terms (Eqs. 9-11): option checks and bounds relative to the input."""

from __future__ import annotations

import numpy as np

from polypat.errors import OptimizationError


def _number(value, what: str, bounds: str) -> float:
    """``value`` as a float, or an OptimizationError "``what`` must be a number ``bounds``" (a string
    or a bool is no number, as for the solver's options: ``keep = "0.9"`` in a config is a mistake
    worth a message)."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise OptimizationError(f"{what} must be a number {bounds}, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise OptimizationError(f"{what} must be a number {bounds}, got {value!r}") from None


def fraction(value, what: str) -> float:
    """A number in (0, 1], or an OptimizationError naming the option."""
    v = _number(value, what, "in (0, 1]")
    if not 0 < v <= 1:
        raise OptimizationError(f"{what} must be in (0, 1], got {value}")
    return v


def length(value, what: str) -> float:
    """A finite number >= 0 (a bound in mean edges), or an OptimizationError naming the option (a
    NaN passed every ``< 0`` check and left a bound that no edge or corner meets)."""
    v = _number(value, what, ">= 0")
    if not (np.isfinite(v) and v >= 0):
        raise OptimizationError(f"{what} must be a number >= 0, got {value!r}")
    return v


def flag(value, what: str) -> bool:
    """True or False, or an OptimizationError naming the option (the string "false" is true)."""
    if not isinstance(value, (bool, np.bool_)):
        raise OptimizationError(f"{what} must be true or false, got {value!r}")
    return bool(value)


def relative_floor(start: np.ndarray, bound, keep: float) -> tuple[np.ndarray, int]:
    """Lower bounds that do not fight the input: ``bound`` where the input value ``start`` meets
    it, ``keep * start`` where the input is already below it (0 where ``start`` is negative).

    Shared by Eqs. 9-11 (corner areas, edge ratios, edge lengths). Returns the bounds and how
    many took the relative value.
    """
    low = start < bound
    return np.where(low, keep * np.maximum(start, 0.0), bound), int(np.count_nonzero(low))

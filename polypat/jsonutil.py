"""Conversion of results to plain JSON-serializable Python objects."""

from __future__ import annotations

import math
from pathlib import PurePath

import numpy as np

__all__ = ["to_jsonable"]


def to_jsonable(obj, *, finite: bool = False):
    """Recursively convert numpy arrays and scalars, tuples and paths to JSON-able values.

    Parameters
    ----------
    obj : object
        dicts (keys become str), lists, tuples, numpy arrays / scalars, paths, plain values.
    finite : bool
        Replace NaN and infinities by ``None`` (strict JSON has no NaN).

    Returns
    -------
    object
        Made of dict, list, str, int, float, bool and None only (other objects pass through).
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, finite=finite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, finite=finite) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), finite=finite) if finite else obj.tolist()
    if isinstance(obj, np.generic):
        obj = obj.item()
    if finite and isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, PurePath):
        return str(obj)
    return obj

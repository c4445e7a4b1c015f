"""Strip decomposability (paper section 3.3).

The deformation of section 3.2 needs a strip decomposition: disjoint dual
strings (paths of tiles) covering the pattern. Regular quads, hexagons,
(3^4,6), (3,4,6,4), (4,6,12), (4,8,8) and their duals have infinitely many;
(3,6,3,6), (3,12,12) and their duals have none, so "they cannot comply to
the normal adherence and cannot be made consistent by deformation" (paper).
The combinatorial test and the reasons are :mod:`polypat.strips`'s.
"""

from __future__ import annotations

from .. import strips
from ..mesh import PolyMesh
from ..patterns import canonical_pattern

__all__ = ["strip_decomposability", "NOT_DECOMPOSABLE_NOTE"]

NOT_DECOMPOSABLE_NOTE = (
    "without strips the section-3.2 construction (fixed dual centers, vertices "
    "moving across the strips) has nothing to work with (paper section 3.3)"
)


def strip_decomposability(pattern: str | PolyMesh) -> tuple[bool, str]:
    """Whether a pattern admits a strip decomposition, with the explanation.

    Parameters
    ----------
    pattern : str or PolyMesh
        A pattern name ('3.6.3.6', 'kagome', ...) or a pattern mesh
        (``metadata['pattern']`` is used if present, else the combinatorial
        test of :func:`polypat.strips.feasible`).

    Returns
    -------
    (bool, str)
    """
    if isinstance(pattern, str):
        name = canonical_pattern(pattern) or pattern
        if name in strips.UNDECOMPOSABLE:
            return False, f"{strips.UNDECOMPOSABLE[name]}; {NOT_DECOMPOSABLE_NOTE}"
        return True, f"{name} has strip decompositions (paper section 3.3)"
    name = str(pattern.metadata.get("pattern", ""))
    if name:
        return strip_decomposability(name)
    ok, why = strips.feasible(pattern)
    return ok, why if ok else f"{why}; {NOT_DECOMPOSABLE_NOTE}"

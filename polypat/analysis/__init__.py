"""Section 3 of the paper as a tool: lifting, consistency, deformations, symmetries.

See :mod:`polypat.analysis.lifting` for the paraboloid convention
(``z = k1 x'^2 + k2 y'^2``).
"""

from __future__ import annotations

from .consistency import ConicFit, ConsistencyReport, circumcenters, conic_fit, consistency
from .decomposability import strip_decomposability
from .deformation import Deformation, candidate_strip_directions, deform, strip_vector, tile_classes
from .lifting import AnalysisError, InvalidStripError, Paraboloid, lift

__all__ = [
    "Paraboloid",
    "lift",
    "AnalysisError",
    "InvalidStripError",
    "ConicFit",
    "conic_fit",
    "circumcenters",
    "ConsistencyReport",
    "consistency",
    "Deformation",
    "deform",
    "strip_vector",
    "tile_classes",
    "candidate_strip_directions",
    "strip_decomposability",
]

"""Section 3 of the paper as a tool: lifting, consistency, deformations, symmetries,
exact periodic lifts (:mod:`polypat.analysis.exact`) and the signed-area identity
(:mod:`polypat.analysis.identity`).

See :mod:`polypat.analysis.lifting` for the paraboloid convention
(``z = k1 x'^2 + k2 y'^2``).
"""

from __future__ import annotations

from .consistency import ConicFit, ConsistencyReport, circumcenters, conic_fit, consistency
from .decomposability import strip_decomposability
from .deformation import Deformation, candidate_strip_directions, deform, strip_vector, tile_classes
from .exact import ExactLift, embedding_problems, exact_lift, solve_lift
from .identity import convexity_verdict, signed_area_identity
from .lifting import AnalysisError, InvalidStripError, Paraboloid, lift
from .periodic import PeriodicTiling, periodic_pattern, unroll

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
    "PeriodicTiling",
    "periodic_pattern",
    "unroll",
    "ExactLift",
    "exact_lift",
    "solve_lift",
    "embedding_problems",
    "signed_area_identity",
    "convexity_verdict",
]

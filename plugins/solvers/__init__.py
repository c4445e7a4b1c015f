"""Built-in optimization solvers.

guided-projection  regularized Gauss-Newton (the paper's guided projection) with
                   Levenberg-Marquardt step control, Schur elimination of face normals
                   and a fixed-pattern reduced system (guided_projection.py, assembly.py,
                   backends.py: CHOLMOD via cvxopt by default, qdldl, SuperLU, cholespy).
"""

from __future__ import annotations

from polypat import SolverDescriptor, hookimpl

from .guided_projection import GuidedProjection


@hookimpl
def polypat_register_solvers():
    return [
        SolverDescriptor(
            name="guided-projection",
            description="regularized Gauss-Newton with LM step control and Schur-eliminated normals",
            factory=GuidedProjection,
            aliases=("gauss-newton",),
        )
    ]

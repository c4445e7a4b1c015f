"""Built-in comparison regularizers (paper Figs. 4, 27, 28): the ad-hoc alternatives to affine symmetries.

``fairness`` (polyline fairness, Tang et al. 2014), ``laplacian``,
``edge-length``, ``angles``, ``area`` -- all default weight 0.01, like the
symmetry regularizers.
"""

from polypat import EnergyTermDescriptor, hookimpl

from .angles import AnglePreservation
from .area import AreaPreservation
from .edge_length import EdgeLengthPreservation
from .fairness import PolylineFairness
from .laplacian import LaplacianSmoothness


@hookimpl
def polypat_register_energy_terms():
    return [
        EnergyTermDescriptor(
            "fairness",
            "polyline fairness: second differences along mesh polylines (Tang et al. 2014)",
            PolylineFairness,
            default_weight=0.01,
            aliases=("polyline-fairness",),
        ),
        EnergyTermDescriptor(
            "laplacian",
            "Laplacian smoothness of interior vertices",
            LaplacianSmoothness,
            default_weight=0.01,
            aliases=("laplacian-smoothness",),
        ),
        EnergyTermDescriptor(
            "edge-length",
            "edge-length preservation (initial lengths)",
            EdgeLengthPreservation,
            default_weight=0.01,
            aliases=("edge-length-preservation",),
        ),
        EnergyTermDescriptor(
            "angles",
            "angle preservation (initial face-corner angles)",
            AnglePreservation,
            default_weight=0.01,
            aliases=("angle-preservation",),
        ),
        EnergyTermDescriptor(
            "area",
            "face-area preservation (initial vector areas)",
            AreaPreservation,
            default_weight=0.01,
            aliases=("face-area", "area-preservation"),
        ),
    ]

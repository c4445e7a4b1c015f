"""Built-in energy terms of the optimizer (one module per term).

Registered names and default weights (paper, section 7; normalized frame, mean edge 1):

=======================  ======  ===========  ==========================================
name                     weight  residual     module
=======================  ======  ===========  ==========================================
planarity                1.0     length       planarity.py (Eq. 2, unit normals)
closeness                0.1     length       closeness.py (Eq. 3, vertices)
closeness-barycenter     0.1     length       closeness.py (Eq. 3, face barycenters)
self-intersection        1.0     length^2     self_intersection.py (Eq. 9, slacks)
edge-ratio               0.01    length^2     edge_length.py (Eq. 10, r = 0.8, slacks)
min-edge                 0.01    length^2     edge_length.py (Eq. 11, slacks)
edge-proportion          0.01    length^2     edge_length.py (triangle sides against neighbour tiles' sides, input ratio within 0.6, slacks)
boundary                 1.0     length       boundary.py (boundary slides on the reference's boundary)
deviation-band           10.0    length       deviation.py (|signed distance| <= D, two slacks; max_deviation=)
=======================  ======  ===========  ==========================================
"""

from __future__ import annotations

from polypat import EnergyTermDescriptor, hookimpl

from .boundary import GuidedBoundary
from .closeness import BarycenterCloseness, Closeness
from .deviation import DeviationBand
from .edge_length import EdgeProportion, EdgeRatio, MinEdge
from .planarity import Planarity
from .self_intersection import SelfIntersection


def _descriptor(cls, description: str) -> EnergyTermDescriptor:
    return EnergyTermDescriptor(
        name=cls.name,
        description=description,
        factory=cls,
        default_weight=cls.default_weight,
        role=cls.role,
    )


@hookimpl
def polypat_register_energy_terms():
    return [
        _descriptor(Planarity, "face planarity: edges orthogonal to unit face normals (Eq. 2)"),
        _descriptor(
            Closeness, "vertices on the tangent plane of their closest reference point (Eq. 3)"
        ),
        _descriptor(
            BarycenterCloseness,
            "face barycenters on the reference's tangent planes (Eq. 3 variant)",
        ),
        _descriptor(
            SelfIntersection,
            "corner triangles keep a positive area, margin 0.1 (Eq. 9, slacks; keep 0.95 of thinner input corners)",
        ),
        _descriptor(
            EdgeRatio,
            "neighbouring edge lengths within ratio r = 0.8 (Eq. 10, slacks; keep 0.95 of lower input ratios)",
        ),
        _descriptor(
            MinEdge,
            "edges no shorter than l_min = 0.5 (Eq. 11, slacks; keep 0.95 of shorter input edges)",
        ),
        _descriptor(
            EdgeProportion,
            "triangle sides keep their length ratio to the neighbour tiles' sides "
            "within r = 0.6 of the input's (slacks)",
        ),
        _descriptor(GuidedBoundary, "boundary vertices slide along the reference's boundary curve"),
        _descriptor(
            DeviationBand,
            "vertices (and panel centres) within D of the reference: |signed distance| <= D "
            "(two slacks; optimize(max_deviation=...), --max-deviation)",
        ),
    ]

"""Built-in symmetry plugin: symmetry generators (pairs about centers) and their energy terms.

Generators (registry kind ``"symmetry"``): ``face``, ``vertex``, ``edge-midpoint``
(axial, Eq. 5), ``edge`` and ``strip-mirror`` (plane-reflective, Eq. 6) and ``tangential-face``,
``tangential-vertex``, ``tangential-edge-midpoint`` (Eqs. 7-8).
Energy terms (registry kind ``"energy"``): ``symmetry-axial``,
``symmetry-reflective``, ``symmetry-tangential``, and ``tangential-anchor`` (opt-in: vertices keep
their input position along the reference's tangent planes, against the symmetric patterns' sliding
on open surfaces; see anchor.py).

Default weight 0.01, the paper's. Measured with the optimizer's default terms on open surfaces
(quads on z = 0.08 x y, hexagons on a mixed surface; 150 iterations): at 0.01 and at 0.1 the
symmetric patterns slide and shrink on the surface (mean edge 0.5, extent 0.25-0.73 of the input)
while their faces get planar; tests/test_symmetry.py uses weight 0.1 with l_min = 0.8, and on open
surfaces the anchor ``polypat.symmetry.OPEN_ANCHOR`` (``configure(..., anchor=...)``) with a weight
continuation that leaves the symmetry terms out of the boost.
"""

from polypat import EnergyTermDescriptor, SymmetryDescriptor, hookimpl

from .anchor import TangentialAnchor
from .axial import AxialSymmetry
from .edge import EdgeReflection
from .edge_midpoint import EdgeMidpointSymmetry, TangentialEdgeMidpointSymmetry
from .face import FaceSymmetry, TangentialFaceSymmetry
from .reflective import ReflectiveSymmetry
from .strip_mirror import StripMirror
from .tangential import TangentialSymmetry
from .vertex import TangentialVertexSymmetry, VertexSymmetry


@hookimpl
def polypat_register_symmetries():
    return [
        SymmetryDescriptor(
            "face",
            "half-turn about the axis through each even face's barycenter (Eq. 5)",
            FaceSymmetry,
            center="face",
            aliases=("face-barycenter",),
        ),
        SymmetryDescriptor(
            "vertex",
            "half-turn about the axis through each even-valence vertex (Eq. 5)",
            VertexSymmetry,
            center="vertex",
        ),
        SymmetryDescriptor(
            "edge-midpoint",
            "half-turn about the axis through each edge midpoint (Eq. 5)",
            EdgeMidpointSymmetry,
            center="edge-midpoint",
        ),
        SymmetryDescriptor(
            "edge",
            "reflection in the bisecting plane through each edge (Eq. 6)",
            EdgeReflection,
            center="edge",
            aliases=("edge-plane",),
        ),
        SymmetryDescriptor(
            "strip-mirror",
            "reflection of each strip face in the plane along its strip axis "
            "(section 3.3; needs strips; added to 'face' when strips are given)",
            StripMirror,
            center="face",
        ),
        SymmetryDescriptor(
            "tangential-face",
            "face symmetry in the tangential projection (Eqs. 7-8)",
            TangentialFaceSymmetry,
            center="face",
        ),
        SymmetryDescriptor(
            "tangential-vertex",
            "vertex symmetry in the tangential projection (Eqs. 7-8)",
            TangentialVertexSymmetry,
            center="vertex",
        ),
        SymmetryDescriptor(
            "tangential-edge-midpoint",
            "edge-midpoint symmetry in the tangential projection (Eqs. 7-8)",
            TangentialEdgeMidpointSymmetry,
            center="edge-midpoint",
        ),
    ]


@hookimpl
def polypat_register_energy_terms():
    return [
        EnergyTermDescriptor(
            "symmetry-axial",
            "affine reflection of vertex pairs in axes through vertices, "
            "edge midpoints or face barycenters (Eq. 5)",
            AxialSymmetry,
            default_weight=0.01,
        ),
        EnergyTermDescriptor(
            "symmetry-reflective",
            "affine reflection of vertex pairs in planes through edges (Eq. 6)",
            ReflectiveSymmetry,
            default_weight=0.01,
        ),
        EnergyTermDescriptor(
            "symmetry-tangential",
            "point symmetry of vertex pairs in the tangential projection (Eqs. 7-8)",
            TangentialSymmetry,
            default_weight=0.01,
        ),
        EnergyTermDescriptor(
            TangentialAnchor.name,
            "vertices keep their input position along the reference's "
            "tangent planes (against sliding on the surface)",
            TangentialAnchor,
            default_weight=TangentialAnchor.default_weight,
            role=TangentialAnchor.role,
        ),
    ]

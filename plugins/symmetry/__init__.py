"""Built-in symmetry plugin: symmetry generators (pairs about centers) and their energy terms.

Generators (registry kind ``"symmetry"``): ``face``, ``vertex``, ``edge-midpoint``
(axial, Eq. 5), ``edge`` (plane-reflective, Eq. 6) and ``tangential-face``,
``tangential-vertex``, ``tangential-edge-midpoint`` (Eqs. 7-8).
Energy terms (registry kind ``"energy"``): ``symmetry-axial``,
``symmetry-reflective``, ``symmetry-tangential``.

Default weight 0.1 (the paper's 0.01 is for its own frame and pair counts). Measured with the
optimizer's default terms (planarity 1, closeness 0.1, degeneracy terms, continuation on), 150
iterations: quads along the rulings of z = 0.08 x y with edge-midpoint symmetry reach planarity
9.5e-4 at weight 0.1 vs 2.7e-3 at 0.01; hexagons on a mixed surface with face symmetry keep a
central-symmetry defect of 0.001 at 0.1 vs 0.149 at 0.01 (planarity 5.9e-4 / 5.5e-4).
"""

from polypat import EnergyTermDescriptor, SymmetryDescriptor, hookimpl


@hookimpl
def polypat_register_symmetries():
    from .edge import EdgeReflection
    from .edge_midpoint import EdgeMidpointSymmetry, TangentialEdgeMidpointSymmetry
    from .face import FaceSymmetry, TangentialFaceSymmetry
    from .vertex import TangentialVertexSymmetry, VertexSymmetry

    return [
        SymmetryDescriptor("face", "half-turn about the axis through each even face's barycenter (Eq. 5)",
                           FaceSymmetry, center="face", aliases=("face-barycenter",)),
        SymmetryDescriptor("vertex", "half-turn about the axis through each even-valence vertex (Eq. 5)",
                           VertexSymmetry, center="vertex"),
        SymmetryDescriptor("edge-midpoint", "half-turn about the axis through each edge midpoint (Eq. 5)",
                           EdgeMidpointSymmetry, center="edge-midpoint"),
        SymmetryDescriptor("edge", "reflection in the bisecting plane through each edge (Eq. 6)",
                           EdgeReflection, center="edge", aliases=("edge-plane",)),
        SymmetryDescriptor("tangential-face", "face symmetry in the tangential projection (Eqs. 7-8)",
                           TangentialFaceSymmetry, center="face"),
        SymmetryDescriptor("tangential-vertex", "vertex symmetry in the tangential projection (Eqs. 7-8)",
                           TangentialVertexSymmetry, center="vertex"),
        SymmetryDescriptor("tangential-edge-midpoint", "edge-midpoint symmetry in the tangential projection (Eqs. 7-8)",
                           TangentialEdgeMidpointSymmetry, center="edge-midpoint"),
    ]


@hookimpl
def polypat_register_energy_terms():
    from .axial import AxialSymmetry
    from .reflective import ReflectiveSymmetry
    from .tangential import TangentialSymmetry

    return [
        EnergyTermDescriptor("symmetry-axial", "affine reflection of vertex pairs in axes through vertices, "
                             "edge midpoints or face barycenters (Eq. 5)", AxialSymmetry, default_weight=0.1),
        EnergyTermDescriptor("symmetry-reflective", "affine reflection of vertex pairs in planes through edges (Eq. 6)",
                             ReflectiveSymmetry, default_weight=0.1),
        EnergyTermDescriptor("symmetry-tangential", "point symmetry of vertex pairs in the tangential projection "
                             "(Eqs. 7-8)", TangentialSymmetry, default_weight=0.1),
    ]

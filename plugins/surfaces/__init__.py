"""Built-in surfaces plugin: parametric reference surfaces (see plugins/__init__.py).

One module per surface; each class derives from
:class:`polypat.surfaces.ParametricSurface` and is registered here.
"""

from polypat import SurfaceDescriptor, hookimpl

from .bilinear import BilinearSurface
from .catenoid import Catenoid
from .cyclide import DupinCyclide
from .knot import TorusKnotTube
from .monkey_saddle import MonkeySaddle
from .roof import FreeformRoof
from .six import SixShape
from .sphere import Sphere
from .torus import Torus

SURFACES = (
    DupinCyclide,
    BilinearSurface,
    MonkeySaddle,
    Torus,
    TorusKnotTube,
    Catenoid,
    FreeformRoof,
    SixShape,
    Sphere,
)
ALIASES = {
    "hyperbolic-paraboloid": ("bilinear", "hp"),
    "torus-knot": ("knot",),
    "cyclide": ("dupin-cyclide",),
}


@hookimpl
def polypat_register_surfaces():
    return [
        SurfaceDescriptor(
            name=cls.name,
            description=cls.description,
            factory=cls,
            aliases=ALIASES.get(cls.name, ()),
        )
        for cls in SURFACES
    ]

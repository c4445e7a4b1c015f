"""Built-in strips plugin: strip-decomposition generators (paper section 3.3).

``straight`` (families through a face's edge pairs), ``seed`` (from a user face
and direction), ``canonical`` (along the reference surface's rulings), ``tiles`` (from the
provenance tags: rings of corner tiles, rows of face tiles).
"""

from polypat import StripDescriptor, hookimpl

from .canonical import CanonicalStrips
from .seed import SeedStrips
from .straight import StraightStrips
from .tiles import TileStrips


@hookimpl
def polypat_register_strip_generators():
    return [
        StripDescriptor(
            "canonical",
            "straight strips along the reference surface's ruling (minimum-curvature) directions",
            CanonicalStrips,
        ),
        StripDescriptor(
            "seed",
            "straight strips grown from a seed face and direction, parallel family filled in",
            SeedStrips,
        ),
        StripDescriptor(
            "straight",
            "the straight strip families through the edge pairs of a central face",
            StraightStrips,
            aliases=("family",),
        ),
        StripDescriptor(
            "tiles",
            "strips from the provenance tags: rings of corner/flag tiles around base faces "
            "(duals), or rows of face tiles along straight base strips",
            TileStrips,
        ),
    ]
